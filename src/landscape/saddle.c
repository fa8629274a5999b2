/* Single-ended saddle search from a minimum (landscape.h): a displacement that starts the flip of
 * chosen impurities (their neighbourhood's heights scaled towards the flat state), min-mode
 * following with the lowest eigenvector of the exact Hessian (Lanczos, refine.c) and the
 * modified force of the dimer method (Henkelman & Jonsson, J. Chem. Phys. 111, 7010 (1999)),
 * Newton refinement and the proof of index 1, then the descent along -/+ the negative mode to
 * the two minima the saddle joins, each relaxed, proved and classified by its spins.
 * docs/landscape.md. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "landscape/landscape_internal.h"
#include "mechanics/fire_internal.h"
#include "pucker/observe.h"
#include "pucker/precond.h"
#include "pucker/relax.h"
#include "pucker/spins.h"
#include "util/util_internal.h"

pk_saddle_opts pk_saddle_opts_default(void)
{
    pk_saddle_opts o;
    LSC_SEARCH_OPTS_DEFAULTS(o);
    o.flip_scale = 0.0;
    o.flip_radius = 0.0;
    o.newton_try = 1e-2;
    o.newton_switch = 1e-4;
    o.max_evals = 20000;
    o.lanczos_steps = 30;
    o.descent_step = 0.05;
    o.relax_tol = 1e-6;
    o.climb = PK_SADDLE_CLIMB_LAZY;
    o.mode_tol = 0.1;
    o.mode_refresh = 20;
    o.mode_fd_step = 1e-4;
    o.stall_steps = 1000;
    return o;
}

const char *pk_saddle_climb_name(pk_saddle_climb c)
{
    static const char *const names[] = {"every", "lazy", "precond"};
    return (unsigned)c < sizeof names / sizeof names[0] ? names[c] : "unknown";
}

int pk_saddle_opts_check(const pk_saddle_opts *o, pk_err *err)
{
    if (!isfinite(o->flip_scale) || !(o->flip_scale < 1.0))
        return pk_err_set(err, PK_EINVAL,
                          "flip scale must be finite and < 1 (1 would not move; got %g)",
                          o->flip_scale);
    if (!(o->flip_radius >= 0.0) || !isfinite(o->flip_radius))
        return pk_err_set(err, PK_EINVAL, "flip radius must be >= 0 (got %g)", o->flip_radius);
    if (!(o->newton_try > 0.0))
        return pk_err_set(err, PK_EINVAL, "newton_try must be > 0 (got %g)", o->newton_try);
    if (!(o->newton_switch > 0.0))
        return pk_err_set(err, PK_EINVAL, "newton_switch must be > 0 (got %g)", o->newton_switch);
    if (o->max_evals < 1)
        return pk_err_set(err, PK_EINVAL, "max_evals must be >= 1 (got %ld)", o->max_evals);
    if (o->lanczos_steps < 2 || o->lanczos_steps > 500)
        return pk_err_set(err, PK_EINVAL, "lanczos_steps must be in 2..500 (got %d)",
                          o->lanczos_steps);
    int rc = lsc_check_fire_tols(o->fire_dt, o->fire_max_step, o->endpoint_tol, o->same_tol, err);
    if (rc != PK_OK)
        return rc;
    if (!(o->descent_step > 0.0))
        return pk_err_set(err, PK_EINVAL, "descent_step must be > 0 (got %g)", o->descent_step);
    if (!(o->relax_tol > 0.0))
        return pk_err_set(err, PK_EINVAL, "relax_tol must be > 0 (got %g)", o->relax_tol);
    if (o->threads < 1 || o->threads > 64)
        return pk_err_set(err, PK_EINVAL, "threads must be in 1..64 (got %d)", o->threads);
    if (o->fix_cell != 0 && o->fix_cell != 1)
        return pk_err_set(err, PK_EINVAL, "fix_cell must be 0 or 1 (got %d)", o->fix_cell);
    if (o->climb != PK_SADDLE_CLIMB_EVERY && o->climb != PK_SADDLE_CLIMB_LAZY &&
        o->climb != PK_SADDLE_CLIMB_PRECOND)
        return pk_err_set(err, PK_EINVAL,
                          "climb must be every (0), lazy (1) or precond (2) (got %d)",
                          (int)o->climb);
    if (!(o->mode_tol > 0.0 && o->mode_tol < 1.0))
        return pk_err_set(err, PK_EINVAL, "mode_tol must be in (0, 1) (got %g)", o->mode_tol);
    if (o->mode_refresh < 1)
        return pk_err_set(err, PK_EINVAL, "mode_refresh must be >= 1 (got %d)", o->mode_refresh);
    if (!(o->mode_fd_step > 0.0 && o->mode_fd_step <= 0.1))
        return pk_err_set(err, PK_EINVAL, "mode_fd_step must be in (0, 0.1] a0 (got %g)",
                          o->mode_fd_step);
    if (o->stall_steps < 0)
        return pk_err_set(err, PK_EINVAL, "stall_steps must be >= 0 (got %ld)", o->stall_steps);
    if (!(o->newton.grad_tol > 0.0) || o->newton.max_iter < 1 || !(o->newton.max_step > 0.0))
        return pk_err_set(err, PK_EINVAL, "Newton options: grad_tol %g, max_iter %d, max_step %g",
                          o->newton.grad_tol, o->newton.max_iter, o->newton.max_step);
    return PK_OK;
}

struct pk_saddle {
    pk_saddle_opts o;
    lsc_core core;
    size_t n_dof, n_nodes, n_imp;
    pk_ws_cells *ws;
    double *x, *g, *f, *v, *mode; /* n_dof each: state, gradient, minus modified force, FIRE
                                     velocity, lowest mode */
    double *xs, *xm, *xp;         /* the saddle, the minus and plus minima */
    double *w;                    /* n_nodes: weights of the flip displacement */
    double *heights;              /* n_imp */
    signed char *sp_start, *sp_minus, *sp_plus, *sp_mode;
    unsigned char *is_flip; /* n_imp */
    long evals_follow0;     /* evaluations when the following began */
    double J;               /* metric length of the strains, as pk_neb's default */
    double *w2;             /* n_dof: the plain Lanczos mode before it is accepted */
    double *gp, *gm, *xt;   /* n_dof each: the central differences of the lazy mode test */
    pk_precond *P;          /* PRECOND: the flat sheet's preconditioner (owned), else NULL */
    double *ph, *pv;        /* n_dof each, PRECOND: P^-1 g and P v */
    double *bx, *bm, *be;   /* n_dof each: the lower escape side's saddle and mode, and the
                               escape direction (s->f is the following's workspace) */
    int descended;          /* xm and xp hold the two minima of the last run */
    int ran;
};

/* The searcher's buffers of n_dof doubles: one list for their allocation and their release. */
enum { N_DOF_BUFFERS = 15 };

static void dof_buffers(pk_saddle *s, double **b[N_DOF_BUFFERS])
{
    double **list[N_DOF_BUFFERS] = {&s->x, &s->w2, &s->gp, &s->gm,   &s->xt, &s->bx, &s->bm, &s->be,
                                    &s->g, &s->f,  &s->v,  &s->mode, &s->xs, &s->xm, &s->xp};
    memcpy(b, list, sizeof list);
}

void pk_saddle_destroy(pk_saddle *s)
{
    if (!s)
        return;
    lsc_core_free(&s->core);
    pk_ws_cells_destroy(s->ws);
    double **dof[N_DOF_BUFFERS];
    dof_buffers(s, dof);
    for (size_t i = 0; i < N_DOF_BUFFERS; i++)
        free(*dof[i]);
    pk_precond_destroy(s->P);
    free(s->ph);
    free(s->pv);
    free(s->w);
    free(s->heights);
    free(s->sp_start);
    free(s->sp_minus);
    free(s->sp_plus);
    free(s->sp_mode);
    free(s->is_flip);
    free(s);
}

pk_saddle *pk_saddle_create(const pk_model *m, const pk_saddle_opts *o, pk_err *err)
{
    if (lsc_check_create(m, o, o ? o->newton.fixed_node : 0, "pk_saddle_create", err) != PK_OK ||
        pk_saddle_opts_check(o, err) != PK_OK)
        return NULL;
    pk_saddle *s = calloc(1, sizeof *s);
    if (!s)
        goto oom;
    s->o = *o;
    if (lsc_core_init(&s->core, m, o->threads, err) != PK_OK) {
        pk_saddle_destroy(s);
        return NULL;
    }
    s->ws = pk_ws_cells_create(m, err);
    if (!s->ws) {
        pk_saddle_destroy(s);
        return NULL;
    }
    size_t n = s->n_dof = pk_model_n_dof(m);
    s->n_nodes = pk_model_n_nodes(m);
    size_t ni = s->n_imp = pk_model_n_impurities(m);
    s->J = sqrt(pk_mesh_cell_area(pk_model_mesh(m))) * pow((double)s->n_nodes, 0.25);
    double **dof[N_DOF_BUFFERS];
    dof_buffers(s, dof);
    for (size_t i = 0; i < N_DOF_BUFFERS; i++)
        if (!(*dof[i] = malloc(n * sizeof **dof[i])))
            goto oom;
    if (o->climb == PK_SADDLE_CLIMB_PRECOND) {
        pk_precond_opts po = pk_precond_opts_default();
        s->P = pk_precond_create(m, &po, err);
        if (!s->P) {
            pk_saddle_destroy(s);
            return NULL;
        }
        s->ph = malloc(n * sizeof *s->ph);
        s->pv = malloc(n * sizeof *s->pv);
        if (!s->ph || !s->pv)
            goto oom;
    }
    s->w = malloc(s->n_nodes * sizeof *s->w);
    s->heights = malloc((ni + 1) * sizeof *s->heights);
    s->sp_start = calloc(ni + 1, 1);
    s->sp_minus = calloc(ni + 1, 1);
    s->sp_plus = calloc(ni + 1, 1);
    s->sp_mode = calloc(ni + 1, 1);
    s->is_flip = calloc(ni + 1, 1);
    if (!s->w || !s->heights || !s->sp_start || !s->sp_minus || !s->sp_plus || !s->sp_mode ||
        !s->is_flip)
        goto oom;
    return s;
oom:
    pk_err_set(err, PK_ENOMEM, "out of memory creating the saddle searcher");
    pk_saddle_destroy(s);
    return NULL;
}

/* -- the flip displacement -- */

/* Length of the shortest non-zero vector of the reference cell lattice. */
static double shortest_period(const pk_mesh *mesh)
{
    double A1[2], A2[2], best = INFINITY;
    pk_mesh_cell_vectors(mesh, A1, A2);
    for (int i = -3; i <= 3; i++)
        for (int j = -3; j <= 3; j++) {
            if (i == 0 && j == 0)
                continue;
            double x = i * A1[0] + j * A2[0], y = i * A1[1] + j * A2[1];
            best = fmin(best, sqrt(x * x + y * y));
        }
    return best;
}

/* Scale the heights of x near the flipped impurities towards their local reference (the mean z of
 * the nodes outside every flipped region): z <- z_ref + (z - z_ref) (1 - (1 - f) w), w = 1 within
 * r/2 of a flipped impurity, a cos^2 taper to 0 at r. */
static void flip_displace(pk_saddle *s, double *x)
{
    const pk_model *m = s->core.m;
    const pk_mesh *mesh = pk_model_mesh(m);
    size_t nn = s->n_nodes;
    double r = s->o.flip_radius;
    if (!(r > 0.0)) {
        /* half the distance from a flipped impurity to the nearest other impurity or image */
        double dmin = shortest_period(mesh);
        for (size_t q = 0; q < s->n_imp; q++) {
            if (!s->is_flip[q])
                continue;
            size_t nq = pk_model_impurity_node(m, q);
            for (size_t p = 0; p < s->n_imp; p++) {
                if (p == q)
                    continue;
                double d[2];
                pk_mesh_min_image(mesh, nq, pk_model_impurity_node(m, p), d);
                dmin = fmin(dmin, sqrt(d[0] * d[0] + d[1] * d[1]));
            }
        }
        r = 0.5 * dmin;
    }
    for (size_t j = 0; j < nn; j++)
        s->w[j] = 0.0;
    for (size_t q = 0; q < s->n_imp; q++) {
        if (!s->is_flip[q])
            continue;
        size_t nq = pk_model_impurity_node(m, q);
        for (size_t j = 0; j < nn; j++) {
            double d[2];
            pk_mesh_min_image(mesh, nq, j, d);
            double dist = sqrt(d[0] * d[0] + d[1] * d[1]), w;
            if (dist <= 0.5 * r)
                w = 1.0;
            else if (dist < r) {
                double c = cos(M_PI * (dist - 0.5 * r) / r);
                w = c * c;
            } else
                w = 0.0;
            s->w[j] = fmax(s->w[j], w);
        }
    }
    double zref = 0.0, cnt = 0.0, zall = 0.0;
    for (size_t j = 0; j < nn; j++) {
        zall += x[3 * j + 2];
        if (s->w[j] == 0.0) {
            zref += x[3 * j + 2];
            cnt += 1.0;
        }
    }
    zref = cnt > 0.0 ? zref / cnt : zall / (double)nn;
    double f = s->o.flip_scale;
    for (size_t j = 0; j < nn; j++) {
        double z = x[3 * j + 2];
        x[3 * j + 2] = zref + (z - zref) * (1.0 - (1.0 - f) * s->w[j]);
    }
}

/* -- min-mode following -- */

/* K v at x by central differences of the gradient, (g(x + h v) - g(x - h v)) / 2h (v of unit
 * length; error O(h^2), round-off ~1e-16 |g| / h), translations removed: two evaluations and no
 * Hessian assembly, which costs ~8 products (docs/performance.md). 0, or 1 if not finite. */
static int fd_hv(pk_saddle *s, const double *x, const double *v, double *out)
{
    lsc_core *c = &s->core;
    size_t n = s->n_dof;
    double h = s->o.mode_fd_step;
    for (size_t k = 0; k < n; k++)
        s->xt[k] = x[k] + h * v[k];
    double ep = lsc_eval(c, s->xt, s->gp);
    for (size_t k = 0; k < n; k++)
        s->xt[k] = x[k] - h * v[k];
    double em = lsc_eval(c, s->xt, s->gm);
    for (size_t k = 0; k < n; k++)
        out[k] = (s->gp[k] - s->gm[k]) / (2.0 * h);
    lsc_remove_mean(s->n_nodes, out);
    return !(isfinite(ep) && isfinite(em) && isfinite(lsc_max_abs(n, out)));
}

/* The lowest mode at x into s->mode and *lambda. LAZY with have = 1: the current mode, kept when
 * its residual (fd_hv) is below mode_tol |lambda| and it is younger than mode_refresh steps.
 * Otherwise plain Lanczos on K (lanczos_steps, warm-started) when its Ritz pair is converged
 * (residual below a tenth of |lambda|, LAZY: mode_tol), else shift-invert (pk_hessian_check):
 * plain Lanczos gives an unconverged mix of stiff modes when the lowest one is soft (R = 24 near
 * threshold), and reversing the force along that mix drives the search up stiff directions.
 * *age counts the steps since the last Lanczos. PK_OK (*nonfinite set when a difference is not
 * finite) or a library error. */
static int lowest_mode(pk_saddle *s, const double *x, int have, int *age, double *lambda,
                       pk_saddle_result *res, int *nonfinite, pk_err *err)
{
    lsc_core *c = &s->core;
    size_t n = s->n_dof;
    int lazy = s->o.climb != PK_SADDLE_CLIMB_EVERY;
    if (lazy && have && *age < s->o.mode_refresh) {
        res->hv_products++;
        if (fd_hv(s, x, s->mode, s->f)) {
            *nonfinite = 1;
            return PK_OK;
        }
        double lam = lsc_dot(n, s->mode, s->f), r2 = 0.0;
        for (size_t k = 0; k < n; k++)
            r2 += (s->f[k] - lam * s->mode[k]) * (s->f[k] - lam * s->mode[k]);
        if (sqrt(r2) <= s->o.mode_tol * fabs(lam)) {
            *lambda = lam;
            (*age)++;
            return PK_OK;
        }
    }
    double tol = lazy ? s->o.mode_tol : 0.1, lam;
    int used = 0;
    memcpy(s->w2, s->mode, n * sizeof *s->w2);
    /* all lanczos_steps (rtol 0): stopped at its first converged Ritz pair, a Lanczos warm-started
     * from the followed mode stays on it when another mode has crossed below (measured: the pair
     * flip of the (2,2) "+-" cell then climbs to an index-2 point, tests/test_network.c) */
    int rc =
        lsc_lowest_mode_tol(c, x, s->o.lanczos_steps, 0, 0.0, s->w2, &lam, NULL, NULL, &used, err);
    if (rc == PK_OK)
        rc = pk_hessian_apply(c->h, s->w2, s->f, err);
    if (rc != PK_OK)
        return rc;
    res->lanczos_runs++;
    res->hv_products += used + 1;
    *age = 0;
    double r2 = 0.0;
    for (size_t k = 0; k < n; k++)
        r2 += (s->f[k] - lam * s->w2[k]) * (s->f[k] - lam * s->w2[k]);
    if (sqrt(r2) < tol * fabs(lam)) {
        memcpy(s->mode, s->w2, n * sizeof *s->mode);
    } else {
        rc = lsc_check_mode(c, x, s->mode, &lam, err);
        if (rc != PK_OK)
            return rc;
    }
    *lambda = lam;
    return PK_OK;
}

/* PRECOND: s->ph = minus the preconditioned modified force from s->g and s->mode (gv = g.v):
 * P^-1 g - 2 (g.v / v.P v) v for lambda < 0 (the reflection of P^-1 g along v in P's inner
 * product, zero only where g is), -(g.v / v.P v) v for lambda >= 0 (only up along the mode, as the
 * plain climb); translations removed, strains zero when they are frozen. */
static int precond_force(pk_saddle *s, double lambda, double gv, pk_err *err)
{
    size_t n = s->n_dof, nn = s->n_nodes;
    pk_precond_mult(s->P, s->mode, s->pv);
    double vpv = lsc_dot(n, s->mode, s->pv), c = gv / vpv;
    if (!isfinite(c))
        return pk_err_set(err, PK_ENUMERIC, "the preconditioned climb: v.P v = %g", vpv);
    int rc = PK_OK;
    if (lambda < 0.0) {
        rc = pk_precond_solve(s->P, s->g, s->ph, err);
        if (rc != PK_OK)
            return rc;
        for (size_t k = 0; k < n; k++)
            s->ph[k] -= 2.0 * c * s->mode[k];
    } else {
        for (size_t k = 0; k < n; k++)
            s->ph[k] = -c * s->mode[k];
    }
    lsc_remove_mean(nn, s->ph);
    if (s->core.fix_cell)
        memset(s->ph + 3 * nn, 0, 3 * sizeof *s->ph);
    return PK_OK;
}

/* One FIRE move of the climb along d (FIRE's "gradient": the modified force, or its
 * preconditioned form) with the sums fs of this step, x's step capped at fire_max_step. */
static void climb_move(pk_saddle *s, const fire_ctl *ctl, const fire_sums *fs, const double *d,
                       double *x)
{
    size_t n = s->n_dof;
    double cv, cg, dt = ctl->dt;
    fire_ctl_coeffs(ctl, fs, &cv, &cg);
    double v_max = fire_move_pass(x, s->v, d, cv, cg, dt, n);
    double step = dt * v_max;
    if (step > s->o.fire_max_step && isfinite(step))
        fire_axpy(x, s->v, -(1.0 - s->o.fire_max_step / step) * dt, n);
}

/* Follow the lowest mode up from x: the modified force F = -g + 2 (g.v) v where the lowest
 * eigenvalue is negative, F = (g.v) v where it is positive (only up along the mode), on FIRE.
 * Returns 1 when max |g| < tol with a negative lowest Ritz value (need_index1: and where the
 * Hessian has exactly one negative eigenvalue, lsc_count_negative), 0 when the budget is spent
 * or the stall test (stall_steps: max |g| not halved from its lowest value within that many
 * steps) abandons it (res->stalled); *nonfinite / *rc_out report failures. */
static int follow(pk_saddle *s, double *x, double tol, int need_index1, pk_saddle_result *res,
                  int *nonfinite, pk_err *err, int *rc_out)
{
    lsc_core *c = &s->core;
    size_t n = s->n_dof, nn = s->n_nodes;
    pk_params p = pk_model_params(c->m);
    int pre = s->P != NULL;
    /* the preconditioned step is measured in P's units (P ~ k): pfire's auto dt 0.1 (relax.h) */
    double dt0 = s->o.fire_dt > 0.0 ? s->o.fire_dt : pre ? 0.1 : 0.05 / sqrt(p.k + p.kappa_tilde);
    fire_ctl ctl;
    fire_ctl_init(&ctl, dt0, 10.0, 0.02, 0.25, 0.99, 1.1, 0.5, 20);
    memset(s->v, 0, n * sizeof *s->v);
    int done = 0, age = 0, have = 0;
    double g_best = INFINITY;
    long step_best = 0;
    *nonfinite = 0;
    *rc_out = PK_OK;
    while (1) {
        double e = lsc_eval(c, x, s->g);
        double gmax = lsc_max_abs(n, s->g);
        if (!isfinite(e) || !isfinite(gmax)) {
            *nonfinite = 1;
            break;
        }
        /* the stall test: the lowest max |g| so far must halve within stall_steps steps (the
         * searches that fail climb a soft mode of positive curvature with max |g| growing, or
         * run away to energies 100 times the barrier: docs/landscape.md) */
        if (!(gmax >= 0.5 * g_best))
            step_best = ctl.steps;
        g_best = fmin(g_best, gmax);
        if (s->o.stall_steps > 0 && ctl.steps - step_best >= s->o.stall_steps) {
            res->stalled = 1;
            break;
        }
        double lambda = 0.0;
        int rc = lowest_mode(s, x, have, &age, &lambda, res, nonfinite, err);
        if (rc != PK_OK) {
            *rc_out = rc;
            break;
        }
        if (*nonfinite)
            break;
        have = 1;
        if (lambda < 0.0 && gmax < tol) {
            if (!need_index1) {
                done = 1;
                break;
            }
            /* after an escape: hand over only where K has exactly one negative eigenvalue */
            long nneg;
            rc = lsc_count_negative(c, x, s->mode, &nneg, err);
            if (rc != PK_OK) {
                *rc_out = rc;
                break;
            }
            if (nneg == 1) {
                done = 1;
                break;
            }
        }
        if (c->evaluations - s->evals_follow0 >= s->o.max_evals)
            break;
        double gv = lsc_dot(n, s->g, s->mode);
        /* f = minus the modified force (FIRE's "gradient") */
        if (lambda < 0.0)
            for (size_t k = 0; k < n; k++)
                s->f[k] = s->g[k] - 2.0 * gv * s->mode[k];
        else
            for (size_t k = 0; k < n; k++)
                s->f[k] = -gv * s->mode[k];
        lsc_remove_mean(nn, s->f);
        if (pre) {
            rc = precond_force(s, lambda, gv, err);
            if (rc != PK_OK) {
                *rc_out = rc;
                break;
            }
            /* the power of the modified force decides dt and alpha; kick and mixing use the
             * preconditioned one, s->ph (relax_precond.c's pfire) */
            if (fire_ctl_power(&ctl, -lsc_dot(n, s->f, s->v))) {
                fire_axpy(x, s->v, -0.5 * ctl.dt, n);
                memset(s->v, 0, n * sizeof *s->v);
            }
            fire_sums ps = {lsc_dot(n, s->ph, s->v), lsc_dot(n, s->ph, s->ph),
                            lsc_dot(n, s->v, s->v), 0.0};
            climb_move(s, &ctl, &ps, s->ph, x);
            continue;
        }
        /* the strains move as the coordinates J e of the NEB metric (neb.c): mass J^2, or a
         * cell of area A would move A times too fast (the virial dE/de grows with A) */
        for (int k = 0; k < 3; k++)
            s->f[3 * nn + k] /= s->J * s->J;
        fire_sums fs = fire_sum_pass(s->f, s->v, n);
        if (fire_ctl_power(&ctl, -fs.gv)) {
            fire_axpy(x, s->v, -0.5 * ctl.dt, n);
            memset(s->v, 0, n * sizeof *s->v);
            fs.gv = fs.vv = 0.0;
        }
        climb_move(s, &ctl, &fs, s->f, x);
    }
    res->follow_iterations += ctl.steps;
    return done;
}

/* -- the two minima -- */

/* Newton from x to the refine tolerance, then the proof of where it ended into info;
 * *converged: Newton converged there and it is a minimum (index 0, no zero mode). */
static int refine_minimum(pk_saddle *s, double *x, pk_point_info *info, int *converged, pk_err *err)
{
    lsc_core *c = &s->core;
    int nc = 0, it = 0;
    int rc = lsc_refine(c, x, &s->o.newton, &nc, &it, err);
    if (rc != PK_OK)
        return rc;
    rc = lsc_prove(c, x, s->o.newton.fixed_node, info, NULL, err);
    if (rc != PK_OK)
        return rc;
    *converged = nc && info->index == 0 && info->n_zero == 0;
    return PK_OK;
}

/* Relax x (Newton to the refine tolerance after FIRE), prove it, classify its spins. */
static int descend(pk_saddle *s, double *x, pk_point_info *info, int *converged, signed char *spins,
                   pk_err *err)
{
    lsc_core *c = &s->core;
    pk_relax_opts ro = pk_relax_opts_default();
    ro.grad_tol = s->o.relax_tol;
    ro.threads = s->o.threads;
    ro.fix_cell = s->o.fix_cell;
    pk_relax_result rr;
    int rc = pk_relax(c->m, x, &ro, &rr, err);
    if (rc != PK_OK)
        return rc;
    c->evaluations += rr.evaluations;
    memcpy(s->f, x, s->n_dof * sizeof *s->f); /* FIRE's end (s->f is free after the climb) */
    rc = refine_minimum(s, x, info, converged, err);
    if (rc != PK_OK)
        return rc;
    if (!*converged) {
        /* Newton stalled (R = 48 tension-free: a soft strain-node mode along which |g|^2 falls
         * only in steps of ~1e-2 of Newton's, docs/landscape.md), or went to a stationary point
         * that is not a minimum (handed over far from one, it can return to the saddle):
         * preconditioned L-BFGS, which descends the energy along that valley, to Newton's
         * tolerance, then Newton again -- from where Newton stopped if that is below every
         * negative curvature (index 0), else from FIRE's end. Only this fallback is new: a
         * descent Newton converged is computed as before. */
        if (!(info->index == 0 && info->index_exact))
            memcpy(x, s->f, s->n_dof * sizeof *x);
        ro.method = PK_METHOD_PLBFGS;
        ro.grad_tol = s->o.newton.grad_tol;
        rc = pk_relax_precond(c->m, x, &ro, NULL, &rr, err);
        if (rc != PK_OK)
            return rc;
        c->evaluations += rr.evaluations;
        rc = refine_minimum(s, x, info, converged, err);
        if (rc != PK_OK)
            return rc;
    }
    pk_observables obs;
    rc = pk_observe(c->m, s->ws, x, &obs, s->heights, NULL, NULL, err);
    if (rc != PK_OK)
        return rc;
    pk_classify_opts co = pk_classify_opts_default();
    pk_classify_result cr;
    return pk_spins_classify(c->m, s->heights, NULL, &co, spins, NULL, NULL, 0, &cr, err);
}

/* From s->x: the staged following and Newton into s->xs, proved into res->saddle (mode in
 * s->mode). Newton is tried first at max |grad| < newton_try, then at every tenth of it down to
 * newton_switch; a Newton end that is not a converged index-1 point sends the following on from
 * where it stopped. */
static int climb(pk_saddle *s, pk_saddle_result *res, int need_index1, int *newton_ok, pk_err *err)
{
    lsc_core *c = &s->core;
    size_t n = s->n_dof;
    int nonfinite = 0, rc_f = PK_OK;
    s->evals_follow0 = c->evaluations;
    double tol = fmax(s->o.newton_try, s->o.newton_switch);
    while (1) {
        res->follow_converged = follow(s, s->x, tol, need_index1, res, &nonfinite, err, &rc_f);
        if (rc_f != PK_OK)
            return rc_f;
        if (nonfinite)
            return pk_err_set(err, PK_ENUMERIC, "the mode following reached a non-finite energy");
        memcpy(s->xs, s->x, n * sizeof *s->xs);
        if (res->stalled) {
            /* abandoned: no Newton from where it wandered (tens of factorisations for a
             * stationary point of another move, measured on connect's failures); the proof
             * says what the point is */
            *newton_ok = 0;
            return lsc_prove(c, s->xs, s->o.newton.fixed_node, &res->saddle, s->mode, err);
        }
        int it = 0;
        /* the fast climbs hand Newton the followed mode as the border's hint */
        const double *hint = s->o.climb != PK_SADDLE_CLIMB_EVERY ? s->mode : NULL;
        int rc = lsc_refine_hint(c, s->xs, &s->o.newton, hint, newton_ok, &it, err);
        if (rc != PK_OK)
            return rc;
        res->newton_iterations += it;
        rc = lsc_prove(c, s->xs, s->o.newton.fixed_node, &res->saddle, s->mode, err);
        if (rc != PK_OK)
            return rc;
        if (!*newton_ok && res->saddle.index == 1 && res->saddle.lowest_eigenvalue < 0.0) {
            /* Newton stalled next to an index-1 point (R = 48 tension-free: a soft valley of the
             * strains and the nodes, where |g|^2 only falls along steps of ~1e-2 of Newton's):
             * eigenvector following, the complement's steps on the energy, from where it stopped */
            int ok2 = 0;
            it = 0;
            rc = lsc_refine_ef(c, s->xs, &s->o.newton, s->o.lanczos_steps, s->mode, &ok2, &it, err);
            if (rc != PK_OK)
                return rc;
            res->ef_iterations += it;
            *newton_ok = ok2;
            rc = lsc_prove(c, s->xs, s->o.newton.fixed_node, &res->saddle, s->mode, err);
            if (rc != PK_OK)
                return rc;
        }
        /* done: index 1; or a converged point of higher index (the caller may escape from it) */
        int good = *newton_ok && (res->saddle.index == 1 || res->saddle.index_exact);
        if (good || !res->follow_converged || res->stalled || tol <= s->o.newton_switch)
            return PK_OK;
        tol = fmax(0.1 * tol, s->o.newton_switch);
        res->n_newton_restarts++;
    }
}

int pk_saddle_run(pk_saddle *s, const double *x_min, const size_t *flips, size_t n_flips,
                  pk_saddle_result *res, pk_err *err)
{
    if (!s || !x_min || !res || (n_flips && !flips))
        return pk_err_set(err, PK_EINVAL, "pk_saddle_run: NULL argument");
    double t0 = pk_clock_seconds();
    memset(res, 0, sizeof *res);
    res->escaped_energy = NAN;
    s->ran = 0;
    s->descended = 0;
    lsc_core *c = &s->core;
    c->evaluations = 0;
    c->factorizations = 0;
    c->fix_cell = s->o.fix_cell;
    size_t n = s->n_dof, fixed = s->o.newton.fixed_node;
    /* -- the flips -- */
    if (n_flips == 0)
        return pk_err_set(err, PK_EINVAL, "no impurity to flip");
    memset(s->is_flip, 0, s->n_imp + 1);
    for (size_t i = 0; i < n_flips; i++) {
        if (flips[i] >= s->n_imp)
            return pk_err_set(err, PK_EINVAL,
                              "flip: impurity %zu does not exist (the model has %zu impurities, "
                              "0..%zu)",
                              flips[i], s->n_imp, s->n_imp ? s->n_imp - 1 : 0);
        if (s->is_flip[flips[i]])
            return pk_err_set(err, PK_EINVAL, "flip: impurity %zu is given twice", flips[i]);
        s->is_flip[flips[i]] = 1;
    }
    /* -- the start: a proved minimum -- */
    int rc = lsc_check_minimum(c, x_min, s->o.endpoint_tol, fixed, "the start", &res->start, err);
    if (rc != PK_OK)
        return rc;
    {
        pk_observables obs;
        pk_classify_opts co = pk_classify_opts_default();
        pk_classify_result cr;
        rc = pk_observe(c->m, s->ws, x_min, &obs, s->heights, NULL, NULL, err);
        if (rc == PK_OK)
            rc = pk_spins_classify(c->m, s->heights, NULL, &co, s->sp_start, NULL, NULL, 0, &cr,
                                   err);
        if (rc != PK_OK)
            return rc;
    }
    /* -- displacement, then the mode following from it -- */
    memcpy(s->x, x_min, n * sizeof *s->x);
    flip_displace(s, s->x);
    for (size_t k = 0; k < n; k++)
        s->mode[k] = s->x[k] - x_min[k]; /* the first guess of the mode: the displacement */
    int newton_ok = 0;
    rc = climb(s, res, 0, &newton_ok, err);
    if (rc != PK_OK)
        return rc;
    /* -- an index-2 (or higher) end: leave it along its negative mode closest to zero -- */
    if (s->o.escape && newton_ok && res->saddle.index_exact && res->saddle.index >= 2) {
        res->escaped_index = res->saddle.index;
        res->escaped_energy = res->saddle.energy;
        double lam, lam2;
        memset(s->f, 0, n * sizeof *s->f); /* Lanczos from its fixed generic start */
        rc = lsc_lowest_mode(c, s->xs, s->o.lanczos_steps, 1, s->f, &lam, &lam2, NULL, err);
        if (rc != PK_OK)
            return rc;
        memcpy(s->xm, s->xs, n * sizeof *s->xm); /* the higher-index point */
        memcpy(s->be, s->f, n * sizeof *s->be);  /* climb() overwrites s->f */
        /* the soft negative mode is flat near the higher-index point: step out along it (1, 2,
         * 4, 8 descent steps) to the first place where K has one negative eigenvalue, then climb */
        double fmx = lsc_max_abs(n, s->be);
        /* both sides: a soft negative mode of a ridge point leads down to two saddles of the
         * flip, which the band and this search may reach from either side (R = 16 zigzag, cell
         * fixed: 0.177009302 on +, 0.176846032 on -, both next to the index-2 point at
         * 0.177048382); the lower is kept (the other only when lower by 1e-9 relative, so that a
         * mirror image of equal energy does not replace the first) */
        int have_best = 0;
        pk_point_info best;
        for (int sign = 1; sign >= -1; sign -= 2) {
            int found = 0;
            for (int k2 = 0; k2 < 4 && !found; k2++) {
                double h = s->o.descent_step * (double)(1 << k2) / fmx;
                for (size_t k = 0; k < n; k++)
                    s->x[k] = s->xm[k] + sign * h * s->be[k];
                long nneg;
                /* the fast climbs: the escape direction as the count's hint (it is the soft
                 * negative mode the step leaves along) */
                const double *hint = s->o.climb != PK_SADDLE_CLIMB_EVERY ? s->be : NULL;
                rc = lsc_count_negative(c, s->x, hint, &nneg, err);
                if (rc != PK_OK)
                    return rc;
                if (nneg != 1)
                    continue;
                memcpy(s->mode, s->be, n * sizeof *s->mode);
                rc = climb(s, res, 1, &newton_ok, err);
                if (rc != PK_OK)
                    return rc;
                found = newton_ok && res->saddle.index == 1;
            }
            if (found &&
                (!have_best || res->saddle.energy < best.energy - 1e-9 * fabs(best.energy))) {
                have_best = 1;
                best = res->saddle;
                memcpy(s->bx, s->xs, n * sizeof *s->bx);
                memcpy(s->bm, s->mode, n * sizeof *s->bm);
            }
        }
        if (have_best) { /* the lower side's saddle */
            res->saddle = best;
            newton_ok = 1;
            memcpy(s->xs, s->bx, n * sizeof *s->xs);
            memcpy(s->mode, s->bm, n * sizeof *s->mode);
        }
    }
    s->ran = 1;
    pk_hessian_mode_signs(c->m, s->mode + 2, 3, 1e-3, s->sp_mode);
    res->spins_start = s->sp_start;
    res->spins_minus = s->sp_minus;
    res->spins_plus = s->sp_plus;
    res->mode_signs = s->sp_mode;
    res->energy_from = res->start.energy;
    res->energy_to = NAN;
    int stationary = newton_ok && res->saddle.max_grad <= s->o.newton.grad_tol;
    res->status = lsc_status(stationary, &res->saddle);
    if (res->status == PK_LANDSCAPE_SADDLE) {
        /* -- descend along -/+ the negative mode -- */
        double mmax = lsc_max_abs(n, s->mode), h = s->o.descent_step / mmax;
        for (size_t k = 0; k < n; k++) {
            s->xm[k] = s->xs[k] - h * s->mode[k];
            s->xp[k] = s->xs[k] + h * s->mode[k];
        }
        rc = descend(s, s->xm, &res->minus, &res->minus_converged, s->sp_minus, err);
        if (rc != PK_OK)
            return rc;
        rc = descend(s, s->xp, &res->plus, &res->plus_converged, s->sp_plus, err);
        if (rc != PK_OK)
            return rc;
        s->descended = 1;
        res->minus_is_start = lsc_distance(s->n_nodes, s->xm, x_min) < s->o.same_tol;
        res->plus_is_start = lsc_distance(s->n_nodes, s->xp, x_min) < s->o.same_tol;
        if (res->minus_is_start && !res->plus_is_start) {
            res->energy_to = res->plus.energy;
        } else if (res->plus_is_start && !res->minus_is_start) {
            res->energy_to = res->minus.energy;
        } else {
            res->energy_from = res->minus.energy;
            res->energy_to = res->plus.energy;
        }
    }
    res->barrier_forward = res->saddle.energy - res->energy_from;
    res->barrier_backward = res->saddle.energy - res->energy_to;
    res->evaluations = c->evaluations;
    res->factorizations = c->factorizations;
    res->seconds = pk_clock_seconds() - t0;
    return PK_OK;
}

const double *pk_saddle_state(const pk_saddle *s, int which)
{
    if (!s || !s->ran || (which != 0 && !s->descended))
        return NULL;
    return which < 0 ? s->xm : which > 0 ? s->xp : s->xs;
}
