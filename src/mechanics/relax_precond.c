/* Preconditioned relaxers on the model variables x (nodes and strains), with a preconditioner P
 * handed in through pk_relaxer_set_precond (precond.h builds one with CHOLMOD):
 *   plbfgs  L-BFGS (two-loop recursion, Nocedal & Wright Alg. 7.4) with P^-1 as the initial
 *           inverse Hessian and a weak-Wolfe line search whose sufficient-decrease test falls back
 *           on the approximate Wolfe condition of Hager & Zhang (SIAM J. Optim. 16, 170 (2005))
 *           when the decrease is inside the round-off of the energy;
 *   pfire   FIRE 2.0 with the preconditioned force -P^-1 g in the kick and the mixing (P as the
 *           mass matrix: the idea of ASE's PreconFIRE, Packwood et al., J. Chem. Phys. 144,
 *           164109 (2016)), the power from the true force.
 * Both stop on pucker's criterion (max |dE/dx| < grad_tol, masked as the options say) and work in
 * one fixed order on the calling thread besides the evaluation: the same bits for every thread
 * count. docs/relaxation.md. */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "mechanics/fire_internal.h"
#include "mechanics/relax_internal.h"

int relax_precond_alloc(pk_relaxer *r)
{
    size_t n = r->n_dof;
    int m = r->opts->method == PK_METHOD_PLBFGS ? r->opts->plbfgs_storage : 0;
    r->m_store = m;
    if (m > 0) {
        if ((size_t)m > SIZE_MAX / sizeof(double) / n)
            return PK_ENOMEM;
        r->pS = malloc((size_t)m * n * sizeof(double));
        r->pY = malloc((size_t)m * n * sizeof(double));
        r->prho = malloc((size_t)m * sizeof(double));
        r->palf = malloc((size_t)m * sizeof(double));
        if (!r->pS || !r->pY || !r->prho || !r->palf)
            return PK_ENOMEM;
    }
    double **b[] = {&r->pd, &r->pg, &r->pxt, &r->pgt, &r->pq};
    for (size_t i = 0; i < sizeof b / sizeof b[0]; i++)
        if (!(*b[i] = malloc(n * sizeof(double))))
            return PK_ENOMEM;
    return PK_OK;
}

void relax_precond_free(pk_relaxer *r)
{
    double *b[] = {r->pS, r->pY, r->prho, r->palf, r->pd, r->pg, r->pxt, r->pgt, r->pq};
    for (size_t i = 0; i < sizeof b / sizeof b[0]; i++)
        free(b[i]);
}

/* -- shared pieces -- */

static void mask(const pk_relaxer *r, double *v)
{
    size_t nn = r->n_nodes;
    if (r->opts->flat)
        for (size_t i = 0; i < nn; i++)
            v[3 * i + 2] = 0.0;
    if (r->opts->fix_cell)
        v[3 * nn] = v[3 * nn + 1] = v[3 * nn + 2] = 0.0;
}

/* Energy and masked gradient at x; *gmax = max |g_i| (+inf when something is not finite). */
static double peval(pk_relaxer *r, const double *x, double *g, double *gmax)
{
    double e = pk_energy_eval(r->ev, x, g, NULL);
    r->evals++;
    mask(r, g);
    double gm = fire_max_abs(g, r->n_dof);
    *gmax = isfinite(e) ? gm : INFINITY;
    return e;
}

/* out = P^-1 in, masked */
static int papply(pk_relaxer *r, const double *in, double *out, pk_err *err)
{
    int rc = r->pc.solve(r->pc.ctx, in, out, err);
    if (rc != PK_OK)
        return rc;
    mask(r, out);
    return PK_OK;
}

/* Sums in four lanes combined in a fixed order (deterministic, and not bound by the latency of
 * one running sum). */
static double dot(const double *a, const double *b, size_t n)
{
    double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
    size_t i = 0;
    for (; i + 4 <= n; i += 4) {
        s0 += a[i] * b[i];
        s1 += a[i + 1] * b[i + 1];
        s2 += a[i + 2] * b[i + 2];
        s3 += a[i + 3] * b[i + 3];
    }
    for (; i < n; i++)
        s0 += a[i] * b[i];
    return (s0 + s1) + (s2 + s3);
}

static void axpy(double *y, const double *x, double a, size_t n)
{
    for (size_t i = 0; i < n; i++)
        y[i] += a * x[i];
}

/* largest |v| over the node coordinates (the strains are not displacements) */
static double node_max_abs(const pk_relaxer *r, const double *v)
{
    return fire_max_abs(v, 3 * r->n_nodes);
}

/* -- plbfgs -- */

/* Line-search constants: sufficient decrease c1 and curvature c2 (the usual quasi-Newton values,
 * Nocedal & Wright Sec. 3.1), the relative energy noise below which the approximate Wolfe test
 * is used (a sum of 1e4-1e6 terms of O(1) is exact to ~1e-13 relative; 1e-10 leaves a margin of
 * 1000), and the evaluations one search may take. */

int relax_line_search(pk_relaxer *r, const double *x, double e0, const double *d, double d0,
                      double alpha0, double *xt, double *gt, double *et, double *alpha)
{
    size_t n = r->n_dof;
    double lo = 0.0, dlo = d0, hi = INFINITY, dhi = NAN;
    double a = alpha0, eps_f = LS_EPS_F * fabs(e0);
    for (int it = 0; it < LS_MAX_EVALS; it++) {
        if (r->evals >= r->opts->max_evals)
            return LS_MAXEVAL;
        for (size_t i = 0; i < n; i++)
            xt[i] = x[i] + a * d[i];
        double gm, e = peval(r, xt, gt, &gm);
        *et = e;
        *alpha = a;
        int finite = isfinite(e) && isfinite(gm);
        if (finite && gm < r->opts->grad_tol)
            return LS_CONVERGED;
        double da = finite ? dot(gt, d, n) : NAN;
        if (!finite || !isfinite(da)) {
            hi = a;
            dhi = NAN;
        } else {
            double de = e - e0;
            int decrease = de <= LS_C1 * a * d0 || (de <= eps_f && da <= (1.0 - 2.0 * LS_C1) * -d0);
            if (!decrease) {
                hi = a;
                dhi = da;
            } else if (da < LS_C2 * d0) {
                /* still descending steeply: longer */
                double a_prev = lo, d_prev = dlo;
                lo = a;
                dlo = da;
                if (!isfinite(hi)) {
                    /* secant on the slope from the last two points, within [2a, 8a] */
                    double an = da > d_prev ? a - da * (a - a_prev) / (da - d_prev) : 8.0 * a;
                    a = fmin(fmax(an, 2.0 * a), 8.0 * a);
                    continue;
                }
            } else {
                return LS_OK;
            }
        }
        /* zoom in (lo, hi): secant on the slope when it brackets a zero, else bisection, kept
         * away from the ends */
        double w = hi - lo;
        if (!(w > 1e-14 * hi))
            return LS_FAIL;
        double an = isfinite(dhi) && dhi > dlo ? lo - dlo * w / (dhi - dlo) : lo + 0.5 * w;
        a = fmin(fmax(an, lo + 0.1 * w), hi - 0.1 * w);
    }
    return LS_FAIL;
}

pk_stop relax_run_plbfgs(pk_relaxer *r, double *x, long *iterations, int *rc, pk_err *err)
{
    const pk_relax_opts *o = r->opts;
    size_t n = r->n_dof;
    int m = r->m_store, np = 0, head = 0; /* pairs stored; the next slot */
    double *g = r->pg, *d = r->pd, *xt = r->pxt, *gt = r->pgt, *q = r->pq;
    *rc = PK_OK;
    *iterations = 0;
    double gm, e = peval(r, x, g, &gm);
    if (!isfinite(e) || !isfinite(gm))
        return PK_STOP_NONFINITE;
    if (gm < o->grad_tol)
        return PK_STOP_CONVERGED;
    int fails = 0;
    while (1) {
        if (r->evals >= o->max_evals)
            return PK_STOP_MAXEVAL;
        /* d = -H g by the two-loop recursion with H0 = P^-1 */
        memcpy(q, g, n * sizeof *q);
        for (int k = 0; k < np; k++) {
            int i = (head - 1 - k + m) % m;
            r->palf[i] = r->prho[i] * dot(r->pS + (size_t)i * n, q, n);
            axpy(q, r->pY + (size_t)i * n, -r->palf[i], n);
        }
        if ((*rc = papply(r, q, d, err)) != PK_OK)
            return PK_STOP_INVALID_ARGS;
        for (int k = np - 1; k >= 0; k--) {
            int i = (head - 1 - k + m) % m;
            double b = r->prho[i] * dot(r->pY + (size_t)i * n, d, n);
            axpy(d, r->pS + (size_t)i * n, r->palf[i] - b, n);
        }
        for (size_t i = 0; i < n; i++)
            d[i] = -d[i];
        double d0 = dot(g, d, n);
        if (!(d0 < 0.0)) {
            if (np > 0) { /* the memory made an ascent direction: forget it */
                np = 0;
                continue;
            }
            return PK_STOP_STALLED; /* -P^-1 g is no descent direction: round-off */
        }
        double dmax = node_max_abs(r, d);
        double a0 = dmax > o->plbfgs_max_step ? o->plbfgs_max_step / dmax : 1.0;
        double et, alpha;
        int ls = relax_line_search(r, x, e, d, d0, a0, xt, gt, &et, &alpha);
        if (ls == LS_CONVERGED) {
            memcpy(x, xt, n * sizeof *x);
            (*iterations)++;
            return PK_STOP_CONVERGED;
        }
        if (ls == LS_MAXEVAL)
            return PK_STOP_MAXEVAL;
        if (ls != LS_OK) {
            /* no acceptable point: restart from x with an empty memory; twice in a row with an
             * empty memory is the end */
            if (np == 0 && ++fails >= 2)
                return PK_STOP_STALLED;
            np = 0;
            continue;
        }
        fails = 0;
        /* the pair s = xt - x, y = gt - g (stored when its curvature is positive: weak Wolfe
         * guarantees it but for round-off) */
        double *s = r->pS + (size_t)head * n, *y = r->pY + (size_t)head * n;
        for (size_t i = 0; i < n; i++) {
            s[i] = xt[i] - x[i];
            y[i] = gt[i] - g[i];
        }
        double sy = dot(s, y, n);
        if (sy > 0.0 && isfinite(sy)) {
            r->prho[head] = 1.0 / sy;
            head = (head + 1) % m;
            if (np < m)
                np++;
        }
        memcpy(x, xt, n * sizeof *x);
        memcpy(g, gt, n * sizeof *g);
        e = et;
        (*iterations)++;
    }
}

/* -- pfire -- */

pk_stop relax_run_pfire(pk_relaxer *r, double *x, long *iterations, int *rc, pk_err *err)
{
    const pk_relax_opts *o = r->opts;
    size_t n = r->n_dof;
    double *g = r->pg, *h = r->pd, *v = r->pq, *xprev = r->pxt;
    *rc = PK_OK;
    memset(v, 0, n * sizeof *v);
    fire_ctl ctl;
    fire_ctl_init(&ctl, o->pfire_dt > 0.0 ? o->pfire_dt : 0.1, o->fire_dt_max, o->fire_dt_min,
                  o->fire_alpha0, o->fire_f_alpha, o->fire_f_inc, o->fire_f_dec, o->fire_n_delay);
    double gm, e = peval(r, x, g, &gm);
    pk_stop stop = PK_STOP_MAXEVAL;
    while (1) {
        if (!isfinite(e) || !isfinite(gm)) {
            if (ctl.steps > 0)
                memcpy(x, xprev, n * sizeof *x); /* the last finite state */
            stop = PK_STOP_NONFINITE;
            break;
        }
        if (gm < o->grad_tol) {
            stop = PK_STOP_CONVERGED;
            break;
        }
        if (r->evals >= o->max_evals)
            break;
        if ((*rc = papply(r, g, h, err)) != PK_OK) {
            stop = PK_STOP_INVALID_ARGS;
            break;
        }
        memcpy(xprev, x, n * sizeof *x);
        /* the power of the true force decides dt and alpha; kick and mixing use F~ = -P^-1 g */
        if (fire_ctl_power(&ctl, -dot(g, v, n))) {
            axpy(x, v, -0.5 * ctl.dt, n);
            memset(v, 0, n * sizeof *v);
        }
        fire_sums s = {dot(h, v, n), dot(h, h, n), dot(v, v, n), 0.0};
        double cv, cg, dt = ctl.dt;
        fire_ctl_coeffs(&ctl, &s, &cv, &cg);
        double vmax = 0.0;
        for (size_t i = 0; i < n; i++) {
            v[i] = cv * v[i] - cg * h[i];
            x[i] += dt * v[i];
        }
        vmax = node_max_abs(r, v);
        double step_max = dt * vmax;
        if (step_max > o->fire_max_step && isfinite(step_max))
            axpy(x, v, -(1.0 - o->fire_max_step / step_max) * dt, n);
        e = peval(r, x, g, &gm);
    }
    *iterations = ctl.steps;
    return stop;
}
