/* The common end of both saddle searches (landscape_internal.h): Newton steps with the exact
 * Hessian to a stationary point of any index, its proof (an exact inertia count of the Hessian
 * with one node fixed, pk_hessian_factor; the lowest eigenpair and the HTST log-product from
 * pk_hessian_check), and the lowest mode by Lanczos on Hessian-vector products (the min-mode of
 * saddle.c). docs/landscape.md. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "landscape/landscape_internal.h"
#include "util/dense_internal.h"

static pk_hessian_opts hess_opts(const lsc_core *c, size_t fixed_node)
{
    pk_hessian_opts ho = pk_hessian_opts_default();
    ho.fixed_node = fixed_node;
    ho.n_eigen = 2;
    ho.fix_cell = c->fix_cell;
    return ho;
}

int lsc_refine(lsc_core *c, double *x, const pk_refine_opts *o, int *converged, int *iterations,
               pk_err *err)
{
    return lsc_refine_hint(c, x, o, NULL, converged, iterations, err);
}

int lsc_refine_hint(lsc_core *c, double *x, const pk_refine_opts *o, const double *hint,
                    int *converged, int *iterations, pk_err *err)
{
    size_t n = c->n_dof;
    pk_hessian_opts ho = hess_opts(c, o->fixed_node);
    *converged = 0;
    *iterations = 0;
    double e = lsc_eval(c, x, c->g);
    for (int it = 0;; it++) {
        double gmax = lsc_max_abs(n, c->g);
        if (!isfinite(e) || !isfinite(gmax))
            return PK_OK; /* not converged: reported by the caller's proof */
        if (gmax <= o->grad_tol) {
            *converged = 1;
            return PK_OK;
        }
        if (it >= o->max_iter)
            return PK_OK;
        /* K p = g whatever the inertia of K: the Newton step to the nearest stationary point */
        pk_hessian_inertia in;
        int rc = pk_hessian_factor(c->h, x, &ho, hint, hint != NULL, &in, err);
        c->factorizations += in.factorizations;
        if (rc == PK_ENUMERIC) { /* singular K: no Newton step; not converged */
            pk_err_clear(err);
            return PK_OK;
        }
        if (rc != PK_OK)
            return rc;
        rc = pk_hessian_solve(c->h, c->g, c->p, err);
        if (rc != PK_OK)
            return rc;
        double pmax = lsc_max_abs(n, c->p);
        if (!isfinite(pmax))
            return PK_OK;
        /* -p is a descent direction of |g|^2 / 2 (its derivative is -|g|^2): backtrack on it,
         * from the step capped at max_step, until |g|^2 falls by the Armijo fraction 1e-4 t */
        double t = pmax > o->max_step ? o->max_step / pmax : 1.0;
        double gg = lsc_dot(n, c->g, c->g);
        int accepted = 0;
        for (int half = 0; half < 30 && !accepted; half++, t *= 0.5) {
            for (size_t k = 0; k < n; k++)
                c->xt[k] = x[k] - t * c->p[k];
            double et = lsc_eval(c, c->xt, c->r);
            double gt = lsc_dot(n, c->r, c->r);
            if (isfinite(et) && gt <= (1.0 - 1e-4 * t) * gg) {
                accepted = 1;
                memcpy(x, c->xt, n * sizeof *x);
                memcpy(c->g, c->r, n * sizeof *c->g);
                e = et;
            }
        }
        if (!accepted) /* the round-off floor of |g|, or no progress: stop here */
            return PK_OK;
        *iterations = it + 1;
    }
}

int lsc_refine_ef(lsc_core *c, double *x, const pk_refine_opts *o, int lanczos_steps, double *v,
                  int *converged, int *iterations, pk_err *err)
{
    size_t n = c->n_dof, nn = c->n_nodes;
    pk_hessian_opts ho = hess_opts(c, o->fixed_node);
    double *pp = c->r, *xt = c->xt, *gt = malloc(n * sizeof *gt);
    if (!gt)
        return pk_err_set(err, PK_ENOMEM, "out of memory for the eigenvector-following steps");
    *converged = 0;
    *iterations = 0;
    int rc = PK_OK;
    double e = lsc_eval(c, x, c->g);
    for (int it = 0;; it++) {
        double gmax = lsc_max_abs(n, c->g);
        if (!isfinite(e) || !isfinite(gmax))
            break;
        if (gmax <= o->grad_tol) {
            *converged = 1;
            break;
        }
        if (it >= o->max_iter)
            break;
        /* the negative mode: plain Lanczos on K, warm-started from the last one */
        double lambda;
        rc = lsc_lowest_mode(c, x, lanczos_steps, 0, v, &lambda, NULL, NULL, err);
        if (rc != PK_OK)
            break;
        if (!(lambda < 0.0)) /* no negative mode to climb: not this method's point */
            break;
        pk_hessian_inertia in;
        rc = pk_hessian_factor(c->h, x, &ho, v, 1, &in, err);
        c->factorizations += in.factorizations;
        int singular = rc == PK_ENUMERIC;
        if (singular) {
            /* K singular within the count's margin (a soft mode crossing zero on the way): no
             * Newton step; the complement steepest descent and the Newton step along v */
            pk_err_clear(err);
            rc = PK_OK;
            memcpy(c->p, c->g, n * sizeof *c->p);
        } else if (rc == PK_OK) {
            rc = pk_hessian_solve(c->h, c->g, c->p, err);
        }
        if (rc != PK_OK)
            break;
        /* the Newton step split: uphill along v (its v part), downhill in the complement */
        double gv = lsc_dot(n, c->g, v), pv = singular ? gv / lambda : lsc_dot(n, c->p, v);
        double pvv = lsc_dot(n, c->p, v);
        for (size_t k = 0; k < n; k++)
            pp[k] = c->p[k] - pvv * v[k];
        lsc_remove_mean(nn, pp);
        double gp = lsc_dot(n, c->g, pp) - gv * lsc_dot(n, v, pp);
        double vmax = lsc_max_abs(n, v), pmax = lsc_max_abs(n, pp);
        if (!isfinite(pv) || !isfinite(pmax))
            break;
        double sv = fabs(pv) * vmax > o->max_step ? o->max_step / (fabs(pv) * vmax) : 1.0;
        for (size_t k = 0; k < n; k++)
            x[k] -= sv * pv * v[k];
        double e1 = lsc_eval(c, x, c->g);
        /* the complement: backtrack on the energy from the capped step (Armijo 1e-4); where K is
         * positive on the complement, -pp descends: g.pp = pp.K.pp > 0 */
        double t = pmax > o->max_step ? o->max_step / pmax : 1.0;
        int accepted = 0;
        /* first the capped step on Newton's merit |g|^2 (Armijo 1e-4): near the saddle the
         * energy's changes are below its round-off (R = 48: ~1e-22 against 3e-16 at max |grad|
         * 1e-9) and only the gradient tells a good step */
        double g1 = lsc_dot(n, c->g, c->g);
        for (size_t k = 0; k < n; k++)
            xt[k] = x[k] - t * pp[k];
        double e0 = lsc_eval(c, xt, gt);
        if (isfinite(e0) && lsc_dot(n, gt, gt) <= (1.0 - 1e-4 * t) * g1) {
            accepted = 1;
            memcpy(x, xt, n * sizeof *x);
            memcpy(c->g, gt, n * sizeof *c->g);
            e = e0;
        }
        if (gp > 0.0)
            for (int half = 0; half < 30 && !accepted; half++, t *= 0.5) {
                for (size_t k = 0; k < n; k++)
                    xt[k] = x[k] - t * pp[k];
                double et = lsc_eval(c, xt, gt);
                if (isfinite(et) && et <= e1 - 1e-4 * t * gp) {
                    accepted = 1;
                    memcpy(x, xt, n * sizeof *x);
                    memcpy(c->g, gt, n * sizeof *c->g);
                    e = et;
                }
            }
        if (!accepted) { /* the v step alone; stop when that does not move */
            e = e1;
            if (sv * fabs(pv) * vmax == 0.0)
                break;
        }
        *iterations = it + 1;
    }
    free(gt);
    return rc;
}

int lsc_prove(lsc_core *c, const double *x, size_t fixed_node, pk_point_info *info, double *mode,
              pk_err *err)
{
    size_t n = c->n_dof;
    memset(info, 0, sizeof *info);
    pk_energy_parts parts;
    c->evaluations++;
    info->energy = pk_energy_eval(c->ev, x, c->g, &parts);
    if (c->fix_cell)
        for (int k = 0; k < 3; k++)
            c->g[3 * c->n_nodes + k] = 0.0;
    info->parts = parts;
    info->max_grad = lsc_max_abs(n, c->g);
    info->index = -1;
    info->lowest_eigenvalue = NAN;
    info->ln_prod_positive = NAN;
    /* the lowest eigenpair (shift-invert Lanczos), then the exact count with it as the hint */
    pk_hessian_opts ho = hess_opts(c, fixed_node);
    pk_hessian_result hr;
    double *m = mode ? mode : c->r;
    int rc = pk_hessian_check(c->h, x, &ho, &hr, m, NULL, err);
    c->factorizations += hr.factorizations;
    if (rc != PK_OK)
        return rc;
    if (hr.n_eigen > 0)
        info->lowest_eigenvalue = hr.eigen[0];
    info->ln_prod_positive = hr.ln_prod_positive;
    /* the count with the lowest mode as the hint for the border; if that does not give a proof,
     * without a hint, then with the lowest mode of a longer Lanczos run */
    pk_hessian_inertia in;
    for (int attempt = 0; attempt < 3; attempt++) {
        const double *hint = NULL;
        if (attempt == 0 && hr.n_eigen > 0)
            hint = m;
        if (attempt == 2) {
            double lam;
            memcpy(c->xt, m, n * sizeof *c->xt);
            rc = lsc_lowest_mode(c, x, 60, 0, c->xt, &lam, NULL, NULL, err);
            if (rc != PK_OK)
                return rc;
            hint = c->xt;
        }
        rc = pk_hessian_factor(c->h, x, &ho, hint, hint != NULL, &in, err);
        c->factorizations += in.factorizations;
        if (rc == PK_ENUMERIC) { /* singular within the proof's margin: a result (n_zero > 0) */
            pk_err_clear(err);
            rc = PK_OK;
        }
        if (rc != PK_OK)
            return rc;
        if (in.is_exact)
            break;
    }
    info->index = in.n_negative;
    info->n_zero = in.n_zero;
    info->index_exact = in.is_exact;
    if (!in.is_exact) /* the log-product rests on the same count */
        info->ln_prod_positive = NAN;
    return PK_OK;
}

int lsc_count_negative(lsc_core *c, const double *x, const double *hint, long *n_negative,
                       pk_err *err)
{
    pk_hessian_opts ho = hess_opts(c, 0);
    pk_hessian_inertia in;
    int rc = pk_hessian_factor(c->h, x, &ho, hint, hint != NULL, &in, err);
    c->factorizations += in.factorizations;
    if (rc == PK_ENUMERIC) { /* singular: not a place to hand over to Newton */
        pk_err_clear(err);
        *n_negative = -1;
        return PK_OK;
    }
    *n_negative = in.n_negative;
    return rc;
}

int lsc_check_mode(lsc_core *c, const double *x, double *mode, double *lambda, pk_err *err)
{
    pk_hessian_opts ho = hess_opts(c, 0);
    ho.n_eigen = 1;
    ho.want_index = 0;
    pk_hessian_result hr;
    int rc = pk_hessian_check(c->h, x, &ho, &hr, mode, NULL, err);
    c->factorizations += hr.factorizations;
    if (rc != PK_OK)
        return rc;
    if (hr.n_eigen < 1)
        return pk_err_set(err, PK_ENUMERIC, "no lowest eigenvalue at this point of the search");
    *lambda = hr.eigen[0];
    return PK_OK;
}

/* -- the lowest mode by Lanczos on K v -- */

static int grow_basis(lsc_core *c, int m, pk_err *err)
{
    if (m <= c->q_cap)
        return PK_OK;
    free(c->q);
    free(c->t);
    free(c->tw);
    free(c->tz);
    free(c->tc);
    c->q_cap = 0;
    c->q = malloc((size_t)m * c->n_dof * sizeof *c->q);
    c->t = malloc((size_t)m * (size_t)m * sizeof *c->t);
    c->tw = malloc((size_t)m * sizeof *c->tw);
    c->tz = malloc((size_t)m * (size_t)m * sizeof *c->tz);
    c->tc = malloc((size_t)m * (size_t)m * sizeof *c->tc);
    if (!c->q || !c->t || !c->tw || !c->tz || !c->tc)
        return pk_err_set(err, PK_ENOMEM, "out of memory for a Lanczos basis of %d vectors", m);
    c->q_cap = m;
    return PK_OK;
}

int lsc_lowest_mode(lsc_core *c, const double *x, int n_steps, int inverse, double *v,
                    double *lambda, double *lambda2, double *v2, pk_err *err)
{
    return lsc_lowest_mode_tol(c, x, n_steps, inverse, 0.0, v, lambda, lambda2, v2, NULL, err);
}

/* Whether the lowest Ritz pair of the first k Lanczos vectors has a residual |K y - theta y| =
 * beta_k |z_k| (the last component of its eigenvector of T_k; Parlett, The Symmetric Eigenvalue
 * Problem, section 13.2) below rtol |theta|. T is c->t (leading dimension m); uses c->tc, c->tw,
 * c->tz, which the end of the iteration computes again. */
static int ritz_converged(lsc_core *c, int k, int m, double beta, double rtol, int *converged,
                          pk_err *err)
{
    for (int i = 0; i < k; i++)
        for (int jj = 0; jj < k; jj++)
            c->tc[(size_t)i * (size_t)k + (size_t)jj] = c->t[(size_t)i * (size_t)m + (size_t)jj];
    int rc = pk_dense_eig_sym((size_t)k, c->tc, c->tw, c->tz, err);
    if (rc != PK_OK)
        return rc;
    double z_last = c->tz[(size_t)(k - 1) * (size_t)k]; /* row k - 1, column 0 */
    *converged = fabs(beta * z_last) <= rtol * fabs(c->tw[0]);
    return PK_OK;
}

int lsc_lowest_mode_tol(lsc_core *c, const double *x, int n_steps, int inverse, double rtol,
                        double *v, double *lambda, double *lambda2, double *v2, int *steps_used,
                        pk_err *err)
{
    size_t n = c->n_dof, nn = c->n_nodes;
    int m = n_steps;
    if ((size_t)m > n - 3)
        m = (int)(n - 3);
    int rc = grow_basis(c, m, err);
    if (rc != PK_OK)
        return rc;
    pk_hessian_opts ho = hess_opts(c, 0);
    if (inverse) {
        pk_hessian_inertia in;
        rc = pk_hessian_factor(c->h, x, &ho, NULL, 0, &in, err);
        c->factorizations += in.factorizations;
    } else {
        rc = pk_hessian_assemble(c->h, x, &ho, err);
    }
    if (rc != PK_OK)
        return rc;
    /* start vector: v without its translations, or a fixed pattern if that vanishes */
    double *q0 = c->q;
    memcpy(q0, v, n * sizeof *q0);
    lsc_remove_mean(nn, q0);
    if (c->fix_cell) /* frozen strains: the Krylov space stays on the nodes */
        memset(q0 + 3 * nn, 0, 3 * sizeof *q0);
    double nq = sqrt(lsc_dot(n, q0, q0));
    if (!(nq > 0.0)) {
        for (size_t k = 0; k < n; k++)
            q0[k] = (k % 3 == 2 ? 1.0 : 0.1) * (double)(1 + (k * 7919) % 13);
        lsc_remove_mean(nn, q0);
        if (c->fix_cell)
            memset(q0 + 3 * nn, 0, 3 * sizeof *q0);
        nq = sqrt(lsc_dot(n, q0, q0));
    }
    for (size_t k = 0; k < n; k++)
        q0[k] /= nq;
    memset(c->t, 0, (size_t)m * (size_t)m * sizeof *c->t);
    int k_used = 0;
    for (int j = 0; j < m; j++) {
        double *qj = c->q + (size_t)j * n, *w = c->p;
        /* K q, or K^-1 q in the gauge of the fixed node, then without translations */
        rc = inverse ? pk_hessian_solve(c->h, qj, w, err) : pk_hessian_apply(c->h, qj, w, err);
        if (rc != PK_OK)
            return rc;
        lsc_remove_mean(nn, w);
        k_used = j + 1;
        c->t[(size_t)j * (size_t)m + (size_t)j] = lsc_dot(n, qj, w);
        if (j + 1 == m)
            break;
        /* full reorthogonalisation, twice (Kahan's "twice is enough") */
        double wn0 = sqrt(lsc_dot(n, w, w));
        for (int pass = 0; pass < 2; pass++)
            for (int i = 0; i <= j; i++) {
                const double *qi = c->q + (size_t)i * n;
                double h = lsc_dot(n, qi, w);
                for (size_t k = 0; k < n; k++)
                    w[k] -= h * qi[k];
            }
        double beta = sqrt(lsc_dot(n, w, w));
        if (!(beta > 1e-12 * wn0)) /* an invariant subspace: the Ritz values are exact */
            break;
        /* converged: the lowest Ritz pair's residual below rtol |theta| (tested every
         * LSC_RITZ_CHECK steps: on small cells the tridiagonal problem costs more than a product)
         */
        if (rtol > 0.0 && k_used % LSC_RITZ_CHECK == 0) {
            int conv = 0;
            rc = ritz_converged(c, k_used, m, beta, rtol, &conv, err);
            if (rc != PK_OK)
                return rc;
            if (conv)
                break;
        }
        c->t[(size_t)j * (size_t)m + (size_t)j + 1] = beta;
        c->t[(size_t)(j + 1) * (size_t)m + (size_t)j] = beta;
        double *qn = c->q + (size_t)(j + 1) * n;
        for (size_t k = 0; k < n; k++)
            qn[k] = w[k] / beta;
    }
    /* the k_used x k_used leading block of T */
    int k = k_used;
    for (int i = 0; i < k; i++)
        for (int jj = 0; jj < k; jj++)
            c->tz[(size_t)i * (size_t)k + (size_t)jj] = c->t[(size_t)i * (size_t)m + (size_t)jj];
    memcpy(c->t, c->tz, (size_t)k * (size_t)k * sizeof *c->t);
    rc = pk_dense_eig_sym((size_t)k, c->t, c->tw, c->tz, err);
    if (rc != PK_OK)
        return rc;
    if (steps_used)
        *steps_used = k;
    *lambda = inverse ? 1.0 / c->tw[0] : c->tw[0];
    if (lambda2)
        *lambda2 = k > 1 ? (inverse ? 1.0 / c->tw[1] : c->tw[1]) : INFINITY;
    /* Ritz vectors of the lowest (and second lowest) Ritz value */
    for (int col = 0; col < 2; col++) {
        double *out = col == 0 ? v : v2;
        if (!out)
            continue;
        memset(out, 0, n * sizeof *out);
        if (col >= k)
            continue;
        for (int i = 0; i < k; i++) {
            double z = c->tz[(size_t)i * (size_t)k + (size_t)col];
            const double *qi = c->q + (size_t)i * n;
            for (size_t kk = 0; kk < n; kk++)
                out[kk] += z * qi[kk];
        }
        double nv = sqrt(lsc_dot(n, out, out));
        for (size_t kk = 0; kk < n; kk++)
            out[kk] /= nv;
    }
    return PK_OK;
}
