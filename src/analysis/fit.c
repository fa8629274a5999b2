/* Coupling fits: weighted least squares E/M = E0 + sum_s J_s phi_s solved by SVD
 * (util/dense_internal.h), the covariance from the eigen-decomposition of the small normal matrix,
 * and leave-one-out residuals from the hat matrix, r_i / (1 - h_ii), exact for linear least
 * squares. */
#include "pucker/fit.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "util/dense_internal.h"

pk_fit_opts pk_fit_opts_default(void)
{
    pk_fit_opts o = {3, 3.0};
    return o;
}

double pk_fit_predict(const pk_fit_result *res, const double *phi)
{
    double v = res->coef[0];
    for (size_t s = 1; s < res->n_params; s++)
        v += res->coef[s] * phi[s - 1];
    return v;
}

int pk_fit_couplings(size_t n_data, const double *phi, const double *e, const double *weights,
                     const pk_fit_opts *opts, pk_fit_result *res, double *residuals,
                     double *loo_residuals, int *is_outlier, pk_err *err)
{
    memset(res, 0, sizeof *res);
    size_t ns = opts->n_shells, p = ns + 1;
    if (ns < 1 || ns > PK_FIT_MAX_SHELLS)
        return pk_err_set(err, PK_EINVAL, "number of shells must be 1..%d (got %zu)",
                          PK_FIT_MAX_SHELLS, ns);
    if (n_data < 1)
        return pk_err_set(err, PK_EINVAL, "a fit needs at least one data point");
    for (size_t i = 0; i < n_data; i++) {
        if (!isfinite(e[i]))
            return pk_err_set(err, PK_EINVAL, "energy of data point %zu is not finite", i);
        if (weights && !(weights[i] > 0.0 && isfinite(weights[i])))
            return pk_err_set(err, PK_EINVAL, "weight of data point %zu must be > 0", i);
        for (size_t s = 0; s < ns; s++)
            if (!isfinite(phi[i * ns + s]))
                return pk_err_set(err, PK_EINVAL, "correlation of data point %zu is not finite", i);
    }
    double *a = malloc(n_data * p * sizeof *a), *b = malloc(n_data * sizeof *b);
    double *sv = malloc(p * sizeof *sv), *h = malloc(n_data * sizeof *h);
    double ata[(1 + PK_FIT_MAX_SHELLS) * (1 + PK_FIT_MAX_SHELLS)], w[1 + PK_FIT_MAX_SHELLS];
    double z[(1 + PK_FIT_MAX_SHELLS) * (1 + PK_FIT_MAX_SHELLS)];
    double inv[(1 + PK_FIT_MAX_SHELLS) * (1 + PK_FIT_MAX_SHELLS)];
    int rc = PK_OK;
    if (!a || !b || !sv || !h) {
        rc = pk_err_set(err, PK_ENOMEM, "out of memory in the coupling fit");
        goto done;
    }
    /* -- weighted design: rows scaled by sqrt(w) -- */
    double wsum = 0.0;
    for (size_t i = 0; i < n_data; i++) {
        double sw = weights ? sqrt(weights[i]) : 1.0;
        wsum += weights ? weights[i] : 1.0;
        a[i * p] = sw;
        for (size_t s = 0; s < ns; s++)
            a[i * p + 1 + s] = sw * phi[i * ns + s];
        b[i] = sw * e[i];
    }
    pk_dense_lstsq_info li;
    size_t k = n_data < p ? n_data : p;
    if ((rc = pk_dense_lstsq(n_data, p, a, b, 0.0, res->coef, sv, &li, err)) != PK_OK)
        goto done;
    res->n_data = n_data;
    res->n_params = p;
    res->rank = li.rank;
    res->condition = (li.rank == p && k == p && sv[p - 1] > 0.0) ? sv[0] / sv[p - 1] : INFINITY;

    /* -- residuals -- */
    double rss = 0.0;
    for (size_t i = 0; i < n_data; i++) {
        double fit = res->coef[0];
        for (size_t s = 0; s < ns; s++)
            fit += res->coef[1 + s] * phi[i * ns + s];
        double r = e[i] - fit;
        if (residuals)
            residuals[i] = r;
        rss += (weights ? weights[i] : 1.0) * r * r;
    }
    res->rms_residual = sqrt(rss / wsum);

    /* -- (A^T A)^-1 from its eigen-decomposition; standard errors and the hat matrix -- */
    for (size_t r = 0; r < p; r++)
        for (size_t c = 0; c < p; c++) {
            double s = 0.0;
            for (size_t i = 0; i < n_data; i++)
                s += a[i * p + r] * a[i * p + c];
            ata[r * p + c] = s;
        }
    int full = li.rank == p;
    if (full && (rc = pk_dense_eig_sym(p, ata, w, z, err)) != PK_OK)
        goto done;
    if (full && !(w[0] > 0.0))
        full = 0;
    for (size_t r = 0; r < p && full; r++)
        for (size_t c = 0; c < p; c++) {
            double s = 0.0;
            for (size_t j = 0; j < p; j++)
                s += z[r * p + j] * z[c * p + j] / w[j];
            inv[r * p + c] = s;
        }
    double dof = (double)n_data - (double)p;
    for (size_t j = 0; j < p; j++)
        res->stderr_[j] = (full && dof > 0) ? sqrt(rss / dof * inv[j * p + j]) : NAN;
    double loo2 = 0.0;
    int loo_ok = full;
    for (size_t i = 0; i < n_data && full; i++) {
        double hi = 0.0;
        for (size_t r = 0; r < p; r++)
            for (size_t c = 0; c < p; c++)
                hi += a[i * p + r] * inv[r * p + c] * a[i * p + c];
        h[i] = hi;
        if (!(1.0 - hi > 1e-12)) /* the point alone determines a parameter: LOO undefined */
            loo_ok = 0;
    }
    for (size_t i = 0; i < n_data; i++) {
        double r = e[i] - pk_fit_predict(res, &phi[i * ns]);
        double lr = loo_ok ? r / (1.0 - h[i]) : NAN;
        if (loo_residuals)
            loo_residuals[i] = lr;
        loo2 += (weights ? weights[i] : 1.0) * lr * lr;
    }
    res->loo_rms = loo_ok ? sqrt(loo2 / wsum) : NAN;
    for (size_t i = 0; i < n_data; i++) {
        double lr = loo_ok ? (e[i] - pk_fit_predict(res, &phi[i * ns])) / (1.0 - h[i]) : NAN;
        int out = loo_ok && res->loo_rms > 0 && fabs(lr) > opts->outlier_sigma * res->loo_rms;
        if (is_outlier)
            is_outlier[i] = out;
        res->n_outliers += (size_t)out;
    }
done:
    free(a);
    free(b);
    free(sv);
    free(h);
    return rc;
}
