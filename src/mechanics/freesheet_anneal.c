/* Simulated annealing of the free sheet (paper Sec. II, Fig. cappbc(a)): Langevin dynamics (BAOAB,
 * unit masses) with a falling temperature and the rigid-body modes removed, then a FIRE quench and
 * the canonical frame. The BAOAB integrator and its random stream (langevin_internal.h) are
 * defined here and shared with the rate check of the periodic membrane. */
#include "mechanics/freesheet_internal.h"
#include "mechanics/langevin_internal.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

int pk_anneal_schedule_parse(const char *name, pk_anneal_schedule *sch, pk_err *err)
{
    if (name && strcmp(name, "linear") == 0) {
        *sch = PK_ANNEAL_LINEAR;
        return PK_OK;
    }
    if (name && strcmp(name, "geometric") == 0) {
        *sch = PK_ANNEAL_GEOMETRIC;
        return PK_OK;
    }
    return pk_err_set(err, PK_EINVAL, "unknown schedule '%s' (expected linear or geometric)",
                      name ? name : "(null)");
}

const char *pk_anneal_schedule_name(pk_anneal_schedule sch)
{
    return sch == PK_ANNEAL_GEOMETRIC ? "geometric" : "linear";
}

pk_freesheet_anneal_opts pk_freesheet_anneal_opts_default(void)
{
    pk_freesheet_anneal_opts o;
    memset(&o, 0, sizeof o);
    o.steps = 20000;
    o.t0 = 1e-3;
    o.schedule = PK_ANNEAL_LINEAR;
    o.t_ratio = 1e-3;
    o.friction = 0.5;
    o.dt = 0.0;
    o.dz0 = 0.05;
    o.seed = 1;
    o.quench = pk_freesheet_relax_opts_default();
    o.progress_every = 1000;
    return o;
}

int pk_freesheet_anneal_opts_check(const pk_freesheet_anneal_opts *o, pk_err *err)
{
    if (o->steps < 0)
        return pk_err_set(err, PK_EINVAL, "annealing steps must be >= 0 (got %ld)", o->steps);
    if (!(o->t0 >= 0.0) || !isfinite(o->t0))
        return pk_err_set(err, PK_EINVAL, "initial temperature must be finite and >= 0 (got %g)",
                          o->t0);
    if (!(o->t_ratio > 0.0 && o->t_ratio <= 1.0))
        return pk_err_set(err, PK_EINVAL, "temperature ratio must be in (0, 1] (got %g)",
                          o->t_ratio);
    if (!(o->friction > 0.0) || !isfinite(o->friction))
        return pk_err_set(err, PK_EINVAL, "friction must be finite and > 0 (got %g)", o->friction);
    if (!(o->dt >= 0.0) || !isfinite(o->dt))
        return pk_err_set(err, PK_EINVAL, "time step must be finite and >= 0 (got %g)", o->dt);
    if (!(o->dz0 >= 0.0) || !isfinite(o->dz0))
        return pk_err_set(err, PK_EINVAL,
                          "initial height amplitude must be finite and >= 0 (got %g)", o->dz0);
    if (o->progress && o->progress_every < 1)
        return pk_err_set(err, PK_EINVAL, "progress interval must be >= 1 (got %ld)",
                          o->progress_every);
    return pk_freesheet_relax_opts_check(&o->quench, err);
}

/* The stream is util_internal.h's xorshift64*; the 8 draws after seeding decorrelate nearby
 * seeds (as the annealing always did). */
void pk_lv_rng_seed(pk_lv_rng *r, unsigned long seed)
{
    *r = pk_rng_seed((uint64_t)seed);
    for (int k = 0; k < 8; k++)
        pk_rng_next(r);
}

int pk_lv_run(const pk_lv_opts *o, pk_lv_rng *r, double *x, double *v, double *g, double *e,
              long *steps_done, pk_err *err)
{
    size_t n = o->n;
    double dt = o->dt;
    double c1 = exp(-o->friction * dt), c2 = sqrt(1.0 - c1 * c1);
    int rc = PK_OK;
    long t = 0;
    for (; t < o->n_steps; t++) {
        double T = o->temperature(o->ctx, t, o->n_steps);
        double sd = c2 * sqrt(T);
        for (size_t i = 0; i < n; i++) {
            v[i] -= 0.5 * dt * g[i];
            x[i] += 0.5 * dt * v[i];
            v[i] = c1 * v[i] + sd * pk_lv_normal(r);
        }
        if (o->project)
            o->project(o->ctx, x, v);
        for (size_t i = 0; i < n; i++)
            x[i] += 0.5 * dt * v[i];
        *e = o->energy(o->ctx, x, g);
        if (!isfinite(*e)) {
            rc = pk_err_set(err, PK_ENUMERIC,
                            "%s: the energy became non-finite at step %ld (T = %g, dt = "
                            "%g): lower the temperature or the time step",
                            o->what ? o->what : "Langevin dynamics", t, T, dt);
            break;
        }
        for (size_t i = 0; i < n; i++)
            v[i] -= 0.5 * dt * g[i];
        if (o->observe && o->observe(o->ctx, t, o->n_steps, T, x, *e)) {
            t++;
            break;
        }
    }
    if (steps_done)
        *steps_done = t;
    return rc;
}

/* Remove the centre-of-mass velocity and the rigid rotation omega = I^-1 L (about the centre of
 * mass, unit masses) from v. */
static void remove_rigid_motion(size_t nn, const double *x, double *v)
{
    double c[3] = {0, 0, 0}, p[3] = {0, 0, 0};
    for (size_t i = 0; i < nn; i++)
        for (int a = 0; a < 3; a++) {
            c[a] += x[3 * i + a];
            p[a] += v[3 * i + a];
        }
    for (int a = 0; a < 3; a++) {
        c[a] /= (double)nn;
        p[a] /= (double)nn;
    }
    double L[3] = {0, 0, 0}, I[3][3] = {{0}};
    for (size_t i = 0; i < nn; i++) {
        double r[3], w[3], l[3];
        for (int a = 0; a < 3; a++) {
            r[a] = x[3 * i + a] - c[a];
            w[a] = v[3 * i + a] - p[a];
        }
        pk_fs_cross(r, w, l);
        double rr = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
        for (int a = 0; a < 3; a++) {
            L[a] += l[a];
            for (int b = 0; b < 3; b++)
                I[a][b] += (a == b ? rr : 0.0) - r[a] * r[b];
        }
    }
    /* omega = I^-1 L by the adjugate; the inertia tensor of a sheet of more than a few nodes is
     * far from singular, but stay safe */
    double A[3][3];
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++)
            A[b][a] = I[(a + 1) % 3][(b + 1) % 3] * I[(a + 2) % 3][(b + 2) % 3] -
                      I[(a + 1) % 3][(b + 2) % 3] * I[(a + 2) % 3][(b + 1) % 3];
    double det = I[0][0] * A[0][0] + I[0][1] * A[1][0] + I[0][2] * A[2][0];
    double om[3] = {0, 0, 0};
    if (fabs(det) > 1e-300)
        for (int a = 0; a < 3; a++)
            om[a] = (A[a][0] * L[0] + A[a][1] * L[1] + A[a][2] * L[2]) / det;
    for (size_t i = 0; i < nn; i++) {
        double r[3], w[3];
        for (int a = 0; a < 3; a++)
            r[a] = x[3 * i + a] - c[a];
        pk_fs_cross(om, r, w);
        for (int a = 0; a < 3; a++)
            v[3 * i + a] -= p[a] + w[a];
    }
}

/* the free sheet as a Langevin system */
typedef struct {
    pk_freesheet *s;
    const pk_freesheet_anneal_opts *o;
} fs_lv;

static double fs_energy(void *ctx, const double *x, double *g)
{
    return pk_freesheet_energy(((fs_lv *)ctx)->s, x, g, NULL);
}

static void fs_project(void *ctx, const double *x, double *v)
{
    remove_rigid_motion(((fs_lv *)ctx)->s->n_nodes, x, v);
}

static double fs_temperature(void *ctx, long t, long n_steps)
{
    const pk_freesheet_anneal_opts *o = ((fs_lv *)ctx)->o;
    double frac = (double)t / (double)n_steps;
    return o->schedule == PK_ANNEAL_GEOMETRIC ? o->t0 * pow(o->t_ratio, frac)
                                              : o->t0 * (1.0 - frac);
}

static int fs_observe(void *ctx, long t, long n_steps, double T, const double *x, double e)
{
    (void)x;
    const pk_freesheet_anneal_opts *o = ((fs_lv *)ctx)->o;
    if (o->progress && (t + 1) % o->progress_every == 0)
        o->progress(o->progress_ctx, t + 1, n_steps, T, e);
    return 0;
}

int pk_freesheet_anneal(pk_freesheet *s, double *x, const pk_freesheet_anneal_opts *o,
                        pk_freesheet_anneal_result *res, pk_err *err)
{
    if (pk_freesheet_anneal_opts_check(o, err) != PK_OK)
        return err ? err->code : PK_EINVAL;
    memset(res, 0, sizeof *res);
    double t_start = pk_clock_seconds();
    size_t nn = s->n_nodes, n = 3 * nn;
    double *v = calloc(n, sizeof *v), *g = malloc(n * sizeof *g);
    if (!v || !g) {
        free(v);
        free(g);
        return pk_err_set(err, PK_ENOMEM, "out of memory in the annealing run");
    }
    pk_lv_rng r;
    pk_lv_rng_seed(&r, o->seed);
    /* -- the random initial height field -- */
    for (size_t i = 0; i < nn; i++)
        x[3 * i + 2] += o->dz0 * (2.0 * pk_lv_uniform(&r) - 1.0);

    /* -- Langevin dynamics, BAOAB: kick, drift, thermostat, drift, kick -- */
    fs_lv ctx = {s, o};
    pk_lv_opts lo = {.n = n,
                     .n_steps = o->steps,
                     .dt = o->dt > 0.0 ? o->dt : 0.1 / sqrt(s->p.k + s->p.kappa_tilde),
                     .friction = o->friction,
                     .what = "annealing",
                     .energy = fs_energy,
                     .project = fs_project,
                     .temperature = fs_temperature,
                     .observe = fs_observe,
                     .ctx = &ctx};
    double e = pk_freesheet_energy(s, x, g, NULL);
    int rc = pk_lv_run(&lo, &r, x, v, g, &e, NULL, err);
    free(v);
    free(g);
    res->steps = o->steps;
    res->energy_dynamics_end = e;
    res->seconds_dynamics = pk_clock_seconds() - t_start;
    if (rc != PK_OK)
        return rc;

    /* -- quench -- */
    rc = pk_freesheet_relax(s, x, &o->quench, &res->quench, err);
    if (rc != PK_OK)
        return rc;
    pk_freesheet_align(s, x);
    res->seconds = pk_clock_seconds() - t_start;
    return PK_OK;
}
