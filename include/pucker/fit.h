/* Pairwise Ising couplings fitted to relaxed energies (paper Sec. IV.A's Ising analogy made
 * quantitative): E/M = E0 + sum_s J_s phi_s, where phi_s = (z_s / 2) c_s is the number of pairs
 * per impurity in neighbour shell s (z_s neighbours) times that shell's mean correlation c_s, so
 * J_s is the coupling of one pair (H = sum_pairs J s_i s_j; J > 0 antiferromagnetic).
 * Least squares through src/util/dense_internal.h (SVD, rank-revealing), with standard errors,
 * leave-one-out cross-validation, the design's condition number and outliers. */
#ifndef PUCKER_FIT_H
#define PUCKER_FIT_H

#include <stddef.h>

#include "pucker/error.h"

#ifdef __cplusplus
extern "C" {
#endif

#define PK_FIT_MAX_SHELLS 6

typedef struct {
    size_t n_shells;      /* couplings J_1..J_n_shells to fit (1..PK_FIT_MAX_SHELLS) */
    double outlier_sigma; /* a point is an outlier when |LOO residual| > this * LOO RMS; 3 */
} pk_fit_opts;

pk_fit_opts pk_fit_opts_default(void);

typedef struct {
    size_t n_data, n_params;               /* n_params = 1 + n_shells (E0 first) */
    size_t rank;                           /* rank of the (weighted) design */
    double coef[1 + PK_FIT_MAX_SHELLS];    /* E0, J_1, ..., J_n */
    double stderr_[1 + PK_FIT_MAX_SHELLS]; /* standard errors (NaN when n_data <= n_params) */
    double rms_residual;                   /* sqrt(sum w r^2 / sum w) */
    double loo_rms;   /* leave-one-out CV error, same weighting (NaN if undefined) */
    double condition; /* 2-norm condition number of the weighted design */
    size_t n_outliers;
} pk_fit_result;

/* Fit energies e (n_data values, energy per impurity) to phi (n_data x n_shells, row-major:
 * phi[i*n_shells + s] is shell s+1 of data point i). weights (n_data, may be NULL = all 1) must be
 * > 0. residuals, loo_residuals (n_data each, may be NULL) receive e_i - fit_i and the LOO
 * residuals; is_outlier (n_data, may be NULL) flags outliers. Returns PK_OK, PK_EINVAL (sizes,
 * non-finite input, n_data < 1), PK_ENOMEM, PK_ENUMERIC. A rank-deficient design is not an error:
 * res->rank < n_params says the couplings are not all determined (minimum-norm solution). */
int pk_fit_couplings(size_t n_data, const double *phi, const double *e, const double *weights,
                     const pk_fit_opts *opts, pk_fit_result *res, double *residuals,
                     double *loo_residuals, int *is_outlier, pk_err *err);

/* Energy per impurity the fitted model predicts for correlations phi (n_shells values). */
double pk_fit_predict(const pk_fit_result *res, const double *phi);

#ifdef __cplusplus
}
#endif
#endif
