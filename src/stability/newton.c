/* Newton polishing with the exact Hessian (pk_hessian_newton): CHOLMOD solves of K p = -g with
 * one node fixed, a Levenberg-Marquardt shift when K is not positive definite, a step limit and
 * backtracking on the energy. docs/hessian.md. */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "stability/hessian_internal.h"
#include "util/util_internal.h"

/* -- Newton polishing -- */

pk_newton_opts pk_newton_opts_default(void)
{
    pk_newton_opts o;
    memset(&o, 0, sizeof o);
    o.grad_tol = 1e-12;
    o.max_iter = 50;
    o.max_step = 0.1;
    o.armijo = 1e-4;
    o.max_halvings = 40;
    o.shift0 = 1e-6;
    return o;
}

int pk_newton_opts_check(const pk_newton_opts *o, const pk_model *m, pk_err *err)
{
    if (!(o->grad_tol > 0.0) || !isfinite(o->grad_tol))
        return pk_err_set(err, PK_EINVAL, "Newton gradient tolerance must be > 0 (got %g)",
                          o->grad_tol);
    if (o->max_iter < 0)
        return pk_err_set(err, PK_EINVAL, "Newton iteration cap must be >= 0 (got %d)",
                          o->max_iter);
    if (!(o->max_step > 0.0) || !isfinite(o->max_step))
        return pk_err_set(err, PK_EINVAL, "Newton step limit must be > 0 (got %g)", o->max_step);
    if (!(o->armijo > 0.0 && o->armijo < 0.5))
        return pk_err_set(err, PK_EINVAL, "Armijo constant must be in (0, 0.5) (got %g)",
                          o->armijo);
    if (o->max_halvings < 1)
        return pk_err_set(err, PK_EINVAL, "line-search halvings must be >= 1 (got %d)",
                          o->max_halvings);
    if (!(o->shift0 > 0.0) || !isfinite(o->shift0))
        return pk_err_set(err, PK_EINVAL, "initial shift must be > 0 (got %g)", o->shift0);
    if (o->fixed_node >= pk_model_n_nodes(m))
        return pk_err_set(err, PK_EINVAL, "fixed node %zu out of range (model has %zu nodes)",
                          o->fixed_node, pk_model_n_nodes(m));
    return PK_OK;
}

static void mask_grad(const pk_hessian *h, int flat, int fix_cell, double *g)
{
    if (flat)
        for (size_t i = 0; i < h->n_nodes; i++)
            g[3 * i + 2] = 0.0;
    if (fix_cell)
        g[h->n3] = g[h->n3 + 1] = g[h->n3 + 2] = 0.0;
}

static double max_abs(size_t n, const double *v)
{
    double m = 0.0;
    for (size_t i = 0; i < n; i++) {
        double a = fabs(v[i]);
        if (!(a <= m))
            m = a; /* NaN propagates */
    }
    return m;
}

int pk_hessian_newton(pk_hessian *h, double *x, const pk_newton_opts *o, pk_newton_result *res,
                      pk_err *err)
{
    memset(res, 0, sizeof *res);
    if (pk_newton_opts_check(o, h->model, err) != PK_OK)
        return PK_EINVAL;
    double t0 = pk_clock_seconds();
    long f0 = h->factorizations;
    size_t n = h->n_dof;
    double *g = h->gr, *xt = h->xt, *gt = h->gt, *p = h->p;
    if (o->flat)
        for (size_t i = 0; i < h->n_nodes; i++)
            x[3 * i + 2] = 0.0;
    pk_energy_parts parts;
    double e = pk_energy_eval(h->ev, x, g, &parts);
    res->evaluations = 1;
    mask_grad(h, o->flat, o->fix_cell, g);
    double gmax = max_abs(n, g);
    double mu_last = 0.0;
    int rc = PK_OK, no_progress = 0;
    res->stop = PK_STOP_MAXEVAL;
    for (int it = 0;; it++) {
        if (!isfinite(e) || !isfinite(gmax)) {
            res->stop = PK_STOP_NONFINITE;
            break;
        }
        if (gmax <= o->grad_tol) {
            res->stop = PK_STOP_CONVERGED;
            break;
        }
        if (it >= o->max_iter) {
            res->stop = PK_STOP_MAXEVAL;
            break;
        }
        rc = hs_assemble(h, x, o->flat, o->fix_cell, err);
        if (rc == PK_ENUMERIC) {
            rc = PK_OK;
            res->stop = PK_STOP_NONFINITE;
            break;
        }
        if (rc != PK_OK)
            break;
        hs_load_system(h, 1, o->fixed_node);
        fact_info fi;
        rc = hs_factorize(h, 0, 0.0, &fi, err);
        if (rc != PK_OK)
            break;
        res->last_posdef = fi.posdef;
        if (!fi.posdef) {
            /* Levenberg-Marquardt safeguard: the smallest tried shift that makes the system
             * positive definite, starting a little below the last one that worked. Doubling keeps
             * the shift within a factor 2 of -lambda_min, so that a step away from a saddle
             * grows the unstable component by a factor of at least 2 */
            double mu = mu_last > 0.0 ? 0.5 * mu_last : o->shift0 * h->diag_max;
            int ok = 0;
            for (int k = 0; k < 200 && rc == PK_OK; k++, mu *= 2.0) {
                rc = hs_factorize(h, 0, mu, &fi, err);
                if (rc == PK_OK && fi.posdef) {
                    ok = 1;
                    break;
                }
            }
            if (rc != PK_OK)
                break;
            if (!ok) {
                res->stop = PK_STOP_STALLED;
                break;
            }
            mu_last = mu;
            res->n_shifted++;
        } else {
            mu_last = 0.0;
        }
        for (size_t i = 0; i < n; i++)
            p[i] = -g[i];
        for (int a = 0; a < 3; a++)
            p[3 * o->fixed_node + a] = 0.0;
        rc = hs_solve_sys(h, p, p, err);
        if (rc != PK_OK)
            break;
        mask_grad(h, o->flat, o->fix_cell, p);
        double pmax = max_abs(n, p);
        if (pmax > o->max_step)
            for (size_t i = 0; i < n; i++)
                p[i] *= o->max_step / pmax;
        double slope = hs_dot(n, g, p);
        /* -- backtracking; inside the round-off of E, the gradient decides -- */
        double noise = 64.0 * DBL_EPSILON * (fabs(parts.stretch) + fabs(parts.bend));
        double alpha = 1.0, et = 0.0, gtmax = 0.0;
        pk_energy_parts pt;
        int accepted = 0;
        for (int k = 0; k < o->max_halvings; k++, alpha *= 0.5) {
            for (size_t i = 0; i < n; i++)
                xt[i] = x[i] + alpha * p[i];
            et = pk_energy_eval(h->ev, xt, gt, &pt);
            res->evaluations++;
            mask_grad(h, o->flat, o->fix_cell, gt);
            gtmax = max_abs(n, gt);
            if (!isfinite(et) || !isfinite(gtmax))
                continue;
            if (et <= e + o->armijo * alpha * slope || (et <= e + noise && gtmax < gmax)) {
                accepted = 1;
                break;
            }
        }
        if (!accepted) {
            res->stop = PK_STOP_STALLED;
            break;
        }
        /* the round-off floor of the gradient: steps inside the noise of E that no longer
         * halve the gradient; two in a row end the iteration */
        int in_noise = fabs(et - e) <= noise;
        no_progress = (in_noise && gtmax > 0.5 * gmax) ? no_progress + 1 : 0;
        memcpy(x, xt, n * sizeof *x);
        memcpy(g, gt, n * sizeof *g);
        e = et;
        parts = pt;
        gmax = gtmax;
        res->iterations = it + 1;
        if (no_progress >= 2 && !(gmax <= o->grad_tol)) {
            res->stop = PK_STOP_STALLED;
            break;
        }
    }
    res->converged = res->stop == PK_STOP_CONVERGED;
    res->energy = e;
    res->parts = parts;
    pk_grad_max(h->model, g, &res->max_grad_nodes, &res->max_grad_cell);
    res->max_grad = fmax(res->max_grad_nodes, res->max_grad_cell);
    res->factorizations = h->factorizations - f0;
    res->seconds = pk_clock_seconds() - t0;
    return rc;
}
