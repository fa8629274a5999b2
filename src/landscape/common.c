/* Pieces shared by the saddle searches (landscape_internal.h): the evaluator and Hessian they
 * own, counting of evaluations, and the removal of the three rigid translations (exact zero
 * modes on the periodic cell) from directions, forces and distances. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "landscape/landscape_internal.h"

int lsc_core_init(lsc_core *c, const pk_model *m, int threads, pk_err *err)
{
    memset(c, 0, sizeof *c);
    c->m = m;
    c->n_dof = pk_model_n_dof(m);
    c->n_nodes = pk_model_n_nodes(m);
    c->ev = pk_evaluator_create(m, err);
    if (!c->ev)
        return err ? err->code : PK_ENOMEM;
    if (threads > 1) {
        int rc = pk_evaluator_set_threads(c->ev, threads, err);
        if (rc != PK_OK)
            return rc;
    }
    c->h = pk_hessian_create(m, err);
    if (!c->h)
        return err ? err->code : PK_ENOMEM;
    size_t n = c->n_dof;
    c->g = malloc(n * sizeof *c->g);
    c->p = malloc(n * sizeof *c->p);
    c->r = malloc(n * sizeof *c->r);
    c->xt = malloc(n * sizeof *c->xt);
    if (!c->g || !c->p || !c->r || !c->xt)
        return pk_err_set(err, PK_ENOMEM, "out of memory for the saddle search workspace");
    return PK_OK;
}

void lsc_core_free(lsc_core *c)
{
    pk_hessian_destroy(c->h);
    pk_evaluator_destroy(c->ev);
    free(c->g);
    free(c->p);
    free(c->r);
    free(c->xt);
    free(c->q);
    free(c->t);
    free(c->tw);
    free(c->tz);
    free(c->tc);
    memset(c, 0, sizeof *c);
}

double lsc_eval(lsc_core *c, const double *x, double *g)
{
    c->evaluations++;
    double e = pk_energy_eval(c->ev, x, g, NULL);
    if (g && c->fix_cell)
        for (int k = 0; k < 3; k++)
            g[3 * c->n_nodes + k] = 0.0;
    return e;
}

double lsc_max_abs(size_t n, const double *v)
{
    double m = 0.0;
    for (size_t i = 0; i < n; i++) {
        double a = fabs(v[i]);
        if (!(a <= m))
            m = isfinite(a) ? a : INFINITY;
    }
    return m;
}

double lsc_dot(size_t n, const double *a, const double *b)
{
    double s = 0.0;
    for (size_t i = 0; i < n; i++)
        s += a[i] * b[i];
    return s;
}

void lsc_remove_mean(size_t n_nodes, double *v)
{
    double mean[3] = {0.0, 0.0, 0.0};
    for (size_t i = 0; i < n_nodes; i++)
        for (int a = 0; a < 3; a++)
            mean[a] += v[3 * i + a];
    for (int a = 0; a < 3; a++)
        mean[a] /= (double)n_nodes;
    for (size_t i = 0; i < n_nodes; i++)
        for (int a = 0; a < 3; a++)
            v[3 * i + a] -= mean[a];
}

void lsc_align(size_t n_nodes, const double *ref, double *x)
{
    double shift[3] = {0.0, 0.0, 0.0};
    for (size_t i = 0; i < n_nodes; i++)
        for (int a = 0; a < 3; a++)
            shift[a] += ref[3 * i + a] - x[3 * i + a];
    for (int a = 0; a < 3; a++)
        shift[a] /= (double)n_nodes;
    for (size_t i = 0; i < n_nodes; i++)
        for (int a = 0; a < 3; a++)
            x[3 * i + a] += shift[a];
}

double lsc_distance(size_t n_nodes, const double *a, const double *b)
{
    double mean[3] = {0.0, 0.0, 0.0};
    for (size_t i = 0; i < n_nodes; i++)
        for (int k = 0; k < 3; k++)
            mean[k] += a[3 * i + k] - b[3 * i + k];
    for (int k = 0; k < 3; k++)
        mean[k] /= (double)n_nodes;
    double d = 0.0;
    for (size_t i = 0; i < n_nodes; i++)
        for (int k = 0; k < 3; k++)
            d = fmax(d, fabs(a[3 * i + k] - b[3 * i + k] - mean[k]));
    for (int k = 0; k < 3; k++)
        d = fmax(d, fabs(a[3 * n_nodes + k] - b[3 * n_nodes + k]));
    return d;
}

int lsc_check_minimum(lsc_core *c, const double *x, double tol, size_t fixed_node, const char *what,
                      pk_point_info *info, pk_err *err)
{
    double e = lsc_eval(c, x, c->g);
    double gmax = lsc_max_abs(c->n_dof, c->g);
    if (!isfinite(e) || !(gmax <= tol))
        return pk_err_set(err, PK_EINVAL,
                          "%s is not a stationary point: max |grad| %.3g > %.3g (relax it first)",
                          what, gmax, tol);
    int rc = lsc_prove(c, x, fixed_node, info, NULL, err);
    if (rc != PK_OK)
        return rc;
    if (info->index != 0 || info->n_zero != 0)
        return pk_err_set(err, PK_EINVAL,
                          "%s is not a minimum: its Hessian has %ld negative and %ld zero "
                          "eigenvalues beyond the translations (lowest %.6g)",
                          what, info->index, info->n_zero, info->lowest_eigenvalue);
    return PK_OK;
}

int lsc_check_fire_tols(double fire_dt, double fire_max_step, double endpoint_tol, double same_tol,
                        pk_err *err)
{
    if (!(fire_dt >= 0.0) || !isfinite(fire_dt))
        return pk_err_set(err, PK_EINVAL, "fire_dt must be >= 0 (got %g)", fire_dt);
    if (!(fire_max_step > 0.0))
        return pk_err_set(err, PK_EINVAL, "fire_max_step must be > 0 (got %g)", fire_max_step);
    if (!(endpoint_tol > 0.0))
        return pk_err_set(err, PK_EINVAL, "endpoint_tol must be > 0 (got %g)", endpoint_tol);
    if (!(same_tol > 0.0))
        return pk_err_set(err, PK_EINVAL, "same_tol must be > 0 (got %g)", same_tol);
    return PK_OK;
}

pk_landscape_status lsc_status(int stationary, const pk_point_info *sp)
{
    if (!stationary)
        return PK_LANDSCAPE_NOT_CONVERGED;
    if (sp->index != 1)
        return PK_LANDSCAPE_HIGHER_INDEX;
    if (!sp->index_exact)
        return PK_LANDSCAPE_UNPROVED;
    return PK_LANDSCAPE_SADDLE;
}

int lsc_check_create(const pk_model *m, const void *opts, size_t fixed_node, const char *who,
                     pk_err *err)
{
    if (!m || !opts)
        return pk_err_set(err, PK_EINVAL, "%s: model and options must not be NULL", who);
    if (fixed_node >= pk_model_n_nodes(m))
        return pk_err_set(err, PK_EINVAL,
                          "fixed node %zu is out of range (the model has %zu nodes)", fixed_node,
                          pk_model_n_nodes(m));
    return PK_OK;
}
