/* The rate theory against dynamics (kinetics.h pk_langevin_check): escapes of a minimum of the
 * periodic membrane at fixed cell in Langevin dynamics (the BAOAB integrator of the free sheet's
 * annealing, langevin_internal.h) against the Vineyard rate of the same degrees of freedom (the
 * nodes, one pinned, cell fixed; minimum and saddle refined at that cell) with Kramers'
 * friction factor. Stationary counting (the default): each trajectory equilibrates in the basin,
 * then every committed transition between cores (sign patterns of the impurity heights, each
 * past a fraction of its height at the minimum) out of the minimum's pattern or its mirror image
 * is counted over the time spent there; or the first passage from rest. */
#include <limits.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "mechanics/langevin_internal.h"
#include "pucker/energy.h"
#include "pucker/hessian.h"
#include "pucker/kinetics.h"
#include "util/dense_internal.h"

pk_langevin_check_opts pk_langevin_check_opts_default(void)
{
    pk_langevin_check_opts o;
    memset(&o, 0, sizeof o);
    o.T = NAN;
    o.friction = 0.5;
    o.dt = 0.0;
    o.n_traj = 50;
    o.max_steps = 10000000;
    o.commit = 0.5;
    o.seed = 1;
    o.stationary = 1;
    o.burn_in = -1;
    return o;
}

typedef struct {
    const pk_model *m;
    pk_evaluator *ev;
    size_t nn, n_dof, fixed;
    double T;
    /* escape detection */
    size_t n_imp;
    const double *h0; /* impurity heights at the minimum (relative to the mean z) */
    double commit;
    int escaped;
    /* stationary counting: the cores are the sign patterns of the non-flat impurities with
     * every one committed (bit q set for up), the watched class the minimum's pattern p0 and its
     * mirror image (z -> -z, a symmetry of the energy) */
    uint64_t p0, p0_mirror;
    long burn_in;
    double dt;
    pk_lv_cores cores;
    /* the minimum's lowest modes (reduced dofs, pinned node left out) and the sums of the squared
     * projections of x - x_min on them while in the minimum's own core */
    const double *xmin, *modes;
    double mode_sum[PK_LV_CHECK_MODES];
    double mode_count;
} lc_ctx;

/* gradient with the frozen variables (strains, the pinned node) zeroed */
static void mask(const lc_ctx *c, double *g)
{
    for (size_t i = 3 * c->nn; i < c->n_dof; i++)
        g[i] = 0.0;
    for (int a = 0; a < 3; a++)
        g[3 * c->fixed + (size_t)a] = 0.0;
}

static double lc_energy(void *ctx, const double *x, double *g)
{
    lc_ctx *c = ctx;
    double e = pk_energy_eval(c->ev, x, g, NULL);
    mask(c, g);
    return e;
}

static void lc_project(void *ctx, const double *x, double *v)
{
    (void)x;
    mask(ctx, v);
}

static double lc_temperature(void *ctx, long t, long n_steps)
{
    (void)t;
    (void)n_steps;
    return ((lc_ctx *)ctx)->T;
}

static void heights(const lc_ctx *c, const double *x, double *h)
{
    double zm = 0.0;
    for (size_t i = 0; i < c->nn; i++)
        zm += x[3 * i + 2];
    zm /= (double)c->nn;
    for (size_t q = 0; q < c->n_imp; q++)
        h[q] = x[3 * pk_model_impurity_node(c->m, q) + 2] - zm;
}

static int lc_observe(void *ctx, long t, long n_steps, double T, const double *x, double e)
{
    (void)t;
    (void)n_steps;
    (void)T;
    (void)e;
    lc_ctx *c = ctx;
    double zm = 0.0;
    for (size_t i = 0; i < c->nn; i++)
        zm += x[3 * i + 2];
    zm /= (double)c->nn;
    for (size_t q = 0; q < c->n_imp; q++) {
        double h0 = c->h0[q];
        if (h0 == 0.0)
            continue;
        double h = x[3 * pk_model_impurity_node(c->m, q) + 2] - zm;
        if (h * (h0 > 0 ? 1.0 : -1.0) < -c->commit * fabs(h0)) {
            c->escaped = 1;
            return 1;
        }
    }
    return 0;
}

/* The core of x: the sign pattern when every non-flat impurity is committed, else -1. */
static long core_of(const lc_ctx *c, const double *x)
{
    double zm = 0.0;
    for (size_t i = 0; i < c->nn; i++)
        zm += x[3 * i + 2];
    zm /= (double)c->nn;
    uint64_t p = 0;
    for (size_t q = 0; q < c->n_imp; q++) {
        double h0 = fabs(c->h0[q]);
        if (h0 == 0.0)
            continue;
        double h = x[3 * pk_model_impurity_node(c->m, q) + 2] - zm;
        if (h > c->commit * h0)
            p |= (uint64_t)1 << q;
        else if (!(h < -c->commit * h0))
            return -1;
    }
    return (long)p;
}

static int lc_observe_stationary(void *ctx, long t, long n_steps, double T, const double *x,
                                 double e)
{
    (void)n_steps;
    (void)T;
    (void)e;
    lc_ctx *c = ctx;
    long core = core_of(c, x);
    int in = core >= 0 && ((uint64_t)core == c->p0 || (uint64_t)core == c->p0_mirror);
    pk_lv_cores_step(&c->cores, core, in, t >= c->burn_in, c->dt);
    if (t >= c->burn_in && core >= 0 && (uint64_t)core == c->p0) {
        size_t nr = 3 * (c->nn - 1);
        for (int k = 0; k < PK_LV_CHECK_MODES; k++) {
            const double *zk = c->modes + (size_t)k * nr;
            double d = 0.0;
            size_t i2 = 0;
            for (size_t i = 0; i < 3 * c->nn; i++)
                if (i / 3 != c->fixed)
                    d += zk[i2++] * (x[i] - c->xmin[i]);
            c->mode_sum[k] += d * d;
        }
        c->mode_count += 1.0;
    }
    return 0;
}

/* The dense Hessian of the pinned, fixed-cell system at x: 3 (nn - 1) rows (node dofs without
 * the pinned node), row-major into r; its eigenvalues into w (ascending), eigenvectors into z. */
static int reduced_spectrum(pk_hessian *hs, const lc_ctx *c, const double *x, double *full,
                            double *r, double *w, double *z, pk_err *err)
{
    pk_hessian_opts ho = pk_hessian_opts_default();
    ho.fix_cell = 1;
    int rc = pk_hessian_assemble(hs, x, &ho, err);
    if (rc == PK_OK)
        rc = pk_hessian_to_dense(hs, full, err);
    if (rc != PK_OK)
        return rc;
    size_t nr = 3 * (c->nn - 1), n = c->n_dof, i2 = 0;
    for (size_t i = 0; i < 3 * c->nn; i++) {
        if (i / 3 == c->fixed)
            continue;
        size_t j2 = 0;
        for (size_t j = 0; j < 3 * c->nn; j++) {
            if (j / 3 == c->fixed)
                continue;
            r[i2 * nr + j2++] = full[i * n + j];
        }
        i2++;
    }
    return pk_dense_eig_sym(nr, r, w, z, err);
}

/* Newton at fixed cell with the pinned node: x <- x - K^-1 g on the reduced dofs (an
 * eigendecomposition solve, so saddles converge too), each step at most 0.05 a0 per variable,
 * until max |g| <= 1e-11 (30 steps at most). *max_grad: the final max |g|. */
static int refine(pk_hessian *hs, lc_ctx *c, double *x, double *g, double *full, double *r,
                  double *w, double *z, double *max_grad, pk_err *err)
{
    size_t nr = 3 * (c->nn - 1);
    double *p = malloc(nr * sizeof *p);
    if (!p)
        return pk_err_set(err, PK_ENOMEM, "out of memory refining at fixed cell");
    int rc = PK_OK;
    for (int it = 0; it <= 30; it++) {
        lc_energy(c, x, g);
        double mg = 0.0;
        for (size_t i = 0; i < c->n_dof; i++)
            mg = fmax(mg, fabs(g[i]));
        *max_grad = mg;
        if (mg <= 1e-11 || it == 30)
            break;
        if ((rc = reduced_spectrum(hs, c, x, full, r, w, z, err)) != PK_OK)
            break;
        /* p = -sum_k z_k (z_k . g_r) / w_k */
        double *gr = r; /* r's storage is free after the decomposition */
        size_t k2 = 0;
        for (size_t i = 0; i < 3 * c->nn; i++)
            if (i / 3 != c->fixed)
                gr[k2++] = g[i];
        for (size_t i = 0; i < nr; i++)
            p[i] = 0.0;
        for (size_t k = 0; k < nr; k++) {
            if (fabs(w[k]) < 1e-14)
                continue;
            double d = 0.0;
            for (size_t i = 0; i < nr; i++)
                d += z[i * nr + k] * gr[i];
            d /= w[k];
            for (size_t i = 0; i < nr; i++)
                p[i] -= d * z[i * nr + k];
        }
        double big = 0.0;
        for (size_t i = 0; i < nr; i++)
            big = fmax(big, fabs(p[i]));
        double s = big > 0.05 ? 0.05 / big : 1.0;
        k2 = 0;
        for (size_t i = 0; i < 3 * c->nn; i++)
            if (i / 3 != c->fixed)
                x[i] += s * p[k2++];
    }
    free(p);
    return rc;
}

int pk_langevin_check(const pk_model *m, const double *x_min, const double *x_saddle,
                      size_t n_equivalent, const pk_langevin_check_opts *o,
                      pk_langevin_check_result *res, pk_err *err)
{
    if (!m || !x_min || !x_saddle || !o || !res)
        return pk_err_set(err, PK_EINVAL, "a NULL argument to pk_langevin_check");
    if (!(o->T > 0.0) || !isfinite(o->T))
        return pk_err_set(err, PK_EINVAL, "temperature T must be > 0 and finite (got %g)", o->T);
    if (!(o->friction > 0.0) || !isfinite(o->friction) || !(o->dt >= 0.0) || !isfinite(o->dt))
        return pk_err_set(err, PK_EINVAL, "friction must be > 0 and dt >= 0 (got %g, %g)",
                          o->friction, o->dt);
    if (o->n_traj < 1 || o->max_steps < 1 || !(o->commit > 0.0 && o->commit < 1.0) ||
        n_equivalent < 1 || (o->stationary && o->burn_in > LONG_MAX - o->max_steps))
        return pk_err_set(err, PK_EINVAL,
                          "n_traj, max_steps and n_equivalent must be >= 1 and commit in (0, 1) "
                          "(got %zu, %ld, %zu, %g; burn_in %ld)",
                          o->n_traj, o->max_steps, n_equivalent, o->commit, o->burn_in);
    memset(res, 0, sizeof *res);
    struct timespec t0;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    lc_ctx c;
    memset(&c, 0, sizeof c);
    c.m = m;
    c.nn = pk_model_n_nodes(m);
    c.n_dof = pk_model_n_dof(m);
    c.n_imp = pk_model_n_impurities(m);
    c.T = o->T;
    c.commit = o->commit;
    size_t nr = 3 * (c.nn - 1), n = c.n_dof;
    if (c.n_imp == 0 || c.nn < 2 || nr > 6000 || (o->stationary && c.n_imp > 62))
        return pk_err_set(err, PK_EINVAL,
                          "the rate check needs impurities (at most 62 when stationary) and "
                          "2..2001 nodes (got %zu, %zu)",
                          c.n_imp, c.nn);
    /* the pinned node: the one farthest from impurity 0 in the reference state */
    double *xs = malloc(n * sizeof *xs), *xm = malloc(n * sizeof *xm), *g = malloc(n * sizeof *g);
    double *v = malloc(n * sizeof *v), *x = malloc(n * sizeof *x);
    double *full = malloc(n * n * sizeof *full), *r = malloc(nr * nr * sizeof *r);
    double *w = malloc(nr * sizeof *w), *z = malloc(nr * nr * sizeof *z);
    double *h0 = malloc(c.n_imp * sizeof *h0);
    double *modes = calloc(PK_LV_CHECK_MODES * nr, sizeof *modes);
    pk_hessian *hs = NULL;
    int rc = PK_OK;
    if (!xs || !xm || !g || !v || !x || !full || !r || !w || !z || !h0 || !modes) {
        rc = pk_err_set(err, PK_ENOMEM, "out of memory for the rate check (%zu dofs)", n);
        goto done;
    }
    pk_model_reference_state(m, x);
    {
        double r0[3], ri[3], best = -1.0;
        pk_model_node_cartesian(m, x, pk_model_impurity_node(m, 0), r0);
        for (size_t i = 0; i < c.nn; i++) {
            pk_model_node_cartesian(m, x, i, ri);
            double d = hypot(ri[0] - r0[0], ri[1] - r0[1]);
            if (d > best) {
                best = d;
                c.fixed = i;
            }
        }
    }
    res->fixed_node = c.fixed;
    c.ev = pk_evaluator_create(m, err);
    hs = pk_hessian_create(m, err);
    if (!c.ev || !hs) {
        rc = err ? err->code : PK_ENOMEM;
        goto done;
    }
    /* -- minimum and saddle at the minimum's cell -- */
    memcpy(xm, x_min, n * sizeof *xm);
    memcpy(xs, x_saddle, n * sizeof *xs);
    if ((rc = refine(hs, &c, xm, g, full, r, w, z, &res->max_grad_min, err)) != PK_OK ||
        (rc = reduced_spectrum(hs, &c, xm, full, r, w, z, err)) != PK_OK)
        goto done;
    res->energy_min = pk_energy_eval(c.ev, xm, g, NULL);
    res->ln_prod_min = 0.0;
    res->lambda_min = w[0];
    for (int k = 0; k < PK_LV_CHECK_MODES && (size_t)k < nr; k++) {
        res->mode_lambda[k] = w[k];
        for (size_t i = 0; i < nr; i++)
            modes[(size_t)k * nr + i] = z[i * nr + (size_t)k];
    }
    for (size_t k = 0; k < nr; k++) {
        if (w[k] < 0)
            res->n_negative_min++;
        else
            res->ln_prod_min += log(w[k]);
    }
    /* the saddle followed from its own cell to the minimum's in 10 equal strain steps, Newton
     * at each (a saddle's basin of Newton convergence is small; one jump of the cell can land in
     * another stationary point) */
    double e0[3];
    for (int a = 0; a < 3; a++)
        e0[a] = x_saddle[3 * c.nn + (size_t)a];
    for (int stage = 1; stage <= 10; stage++) {
        for (int a = 0; a < 3; a++)
            xs[3 * c.nn + (size_t)a] = e0[a] + (xm[3 * c.nn + (size_t)a] - e0[a]) * stage / 10.0;
        if ((rc = refine(hs, &c, xs, g, full, r, w, z, &res->max_grad_saddle, err)) != PK_OK)
            goto done;
    }
    if ((rc = reduced_spectrum(hs, &c, xs, full, r, w, z, err)) != PK_OK)
        goto done;
    res->energy_saddle = pk_energy_eval(c.ev, xs, g, NULL);
    res->ln_prod_saddle = 0.0;
    res->lambda_neg = w[0];
    for (size_t k = 0; k < nr; k++) {
        if (w[k] < 0)
            res->n_negative_saddle++;
        else
            res->ln_prod_saddle += log(w[k]);
    }
    res->barrier = res->energy_saddle - res->energy_min;
    if (res->n_negative_min != 0 || res->n_negative_saddle != 1 || !(res->barrier > 0.0) ||
        res->max_grad_min > 1e-9 || res->max_grad_saddle > 1e-9) {
        rc = pk_err_set(err, PK_ENUMERIC,
                        "at fixed cell the minimum has %ld and the saddle %ld negative "
                        "eigenvalues (want 0 and 1), barrier %g, max |grad| %g and %g",
                        res->n_negative_min, res->n_negative_saddle, res->barrier,
                        res->max_grad_min, res->max_grad_saddle);
        goto done;
    }
    res->rate_htst = (double)n_equivalent *
                     pk_htst_rate(res->ln_prod_min, res->ln_prod_saddle, res->barrier, o->T);
    double wb = sqrt(-res->lambda_neg), a = o->friction / (2.0 * wb);
    res->kramers = sqrt(1.0 + a * a) - a;
    res->rate_kramers = res->rate_htst * res->kramers;
    /* -- escapes -- */
    heights(&c, xm, h0);
    double hmax = 0.0;
    for (size_t q = 0; q < c.n_imp; q++)
        hmax = fmax(hmax, fabs(h0[q]));
    for (size_t q = 0; q < c.n_imp; q++)
        if (fabs(h0[q]) < 1e-3 * hmax) /* flat impurities do not flip */
            h0[q] = 0.0;
    c.h0 = h0;
    for (size_t q = 0; q < c.n_imp; q++)
        if (h0[q] != 0.0) {
            if (h0[q] > 0.0)
                c.p0 |= (uint64_t)1 << q;
            else
                c.p0_mirror |= (uint64_t)1 << q;
        }
    pk_params pp = pk_model_params(m);
    double dt = o->dt > 0.0 ? o->dt : 0.1 / sqrt(pp.k + pp.kappa_tilde);
    res->dt = dt;
    c.dt = dt;
    c.xmin = xm;
    c.modes = modes;
    if (o->stationary && nr < PK_LV_CHECK_MODES) {
        rc = pk_err_set(err, PK_EINVAL, "the stationary check needs at least %d node dofs",
                        PK_LV_CHECK_MODES);
        goto done;
    }
    if (o->stationary) {
        /* the slowest relaxation of a harmonic mode lambda under friction gamma: gamma/lambda
         * (overdamped, the position) or 2/gamma (underdamped, the energy) */
        double tau = fmax(o->friction / res->lambda_min, 2.0 / o->friction);
        double b = o->burn_in >= 0 ? (double)o->burn_in : ceil(5.0 * tau / dt);
        if (!(b <= (double)(LONG_MAX - o->max_steps))) {
            rc = pk_err_set(err, PK_EINVAL, "the equilibration of %g steps is too long", b);
            goto done;
        }
        c.burn_in = (long)b;
        res->burn_in = c.burn_in;
    }
    pk_lv_rng rng;
    pk_lv_rng_seed(&rng, o->seed);
    pk_lv_opts lo = {.n = n,
                     .n_steps = o->max_steps,
                     .dt = dt,
                     .friction = o->friction,
                     .what = "rate check",
                     .energy = lc_energy,
                     .project = lc_project,
                     .temperature = lc_temperature,
                     .observe = lc_observe,
                     .ctx = &c};
    double total = 0.0, sum_t = 0.0;
    if (o->stationary) {
        lo.n_steps = c.burn_in + o->max_steps;
        lo.observe = lc_observe_stationary;
        double *cnt = malloc(2 * o->n_traj * sizeof *cnt);
        if (!cnt) {
            rc = pk_err_set(err, PK_ENOMEM, "out of memory for %zu trajectories", o->n_traj);
            goto done;
        }
        for (size_t k = 0; k < o->n_traj && rc == PK_OK; k++) {
            memcpy(x, xm, n * sizeof *x);
            memset(v, 0, n * sizeof *v);
            double e = lc_energy(&c, x, g);
            long steps = 0;
            pk_lv_cores_start(&c.cores, (long)c.p0, 1);
            rc = pk_lv_run(&lo, &rng, x, v, g, &e, &steps, err);
            res->steps += steps;
            cnt[2 * k] = (double)c.cores.n_out;
            cnt[2 * k + 1] = c.cores.time_in;
            res->n_escaped += (size_t)c.cores.n_out;
            total += c.cores.time_in;
        }
        res->n_traj = o->n_traj;
        res->total_time = total;
        res->mean_escape_time = NAN;
        for (int k = 0; k < PK_LV_CHECK_MODES; k++)
            res->mode_var_ratio[k] =
                c.mode_count > 0.0 ? c.mode_sum[k] / c.mode_count / (o->T / res->mode_lambda[k])
                                   : NAN;
        res->rate = total > 0.0 ? (double)res->n_escaped / total : 0.0;
        res->rate_stderr = res->n_escaped > 0 ? res->rate / sqrt((double)res->n_escaped) : NAN;
        /* the ratio estimator's standard error (delta method) from the per-trajectory counts */
        res->rate_stderr_traj = NAN;
        if (o->n_traj > 1 && total > 0.0) {
            double ss = 0.0;
            for (size_t k = 0; k < o->n_traj; k++) {
                double d = cnt[2 * k] - res->rate * cnt[2 * k + 1];
                ss += d * d;
            }
            res->rate_stderr_traj = sqrt(ss * (double)o->n_traj / (double)(o->n_traj - 1)) / total;
        }
        free(cnt);
        goto done;
    }
    res->rate_stderr_traj = NAN;
    for (int k = 0; k < PK_LV_CHECK_MODES; k++)
        res->mode_var_ratio[k] = NAN;
    for (size_t k = 0; k < o->n_traj; k++) {
        memcpy(x, xm, n * sizeof *x);
        memset(v, 0, n * sizeof *v);
        double e = lc_energy(&c, x, g);
        long steps = 0;
        c.escaped = 0;
        if ((rc = pk_lv_run(&lo, &rng, x, v, g, &e, &steps, err)) != PK_OK)
            goto done;
        double t = (double)steps * dt;
        res->steps += steps;
        total += t;
        if (c.escaped) {
            res->n_escaped++;
            sum_t += t;
        }
    }
    res->n_traj = o->n_traj;
    res->total_time = total;
    /* exponential escape times, right-censored at max_steps: the maximum-likelihood rate is
     * escapes / total time, its standard error rate / sqrt(escapes) */
    if (res->n_escaped > 0) {
        res->rate = (double)res->n_escaped / total;
        res->rate_stderr = res->rate / sqrt((double)res->n_escaped);
        res->mean_escape_time = sum_t / (double)res->n_escaped;
    } else {
        res->rate = 0.0;
        res->rate_stderr = NAN;
        res->mean_escape_time = NAN;
    }
done:;
    struct timespec t1;
    clock_gettime(CLOCK_MONOTONIC, &t1);
    res->seconds = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
    pk_hessian_destroy(hs);
    pk_evaluator_destroy(c.ev);
    free(xs);
    free(xm);
    free(g);
    free(v);
    free(x);
    free(full);
    free(r);
    free(w);
    free(z);
    free(h0);
    free(modes);
    return rc;
}
