/* Dense linear algebra (library-private): thin wrappers over LAPACK (through LAPACKE) for the
 * continuum Fourier
 * theory (Sec. III.B: symmetric and generalised symmetric-definite eigenproblems) and for linear
 * fits (least squares with rank detection). This is the only module that talks to LAPACK; it
 * copies its inputs, so callers keep theirs, and translates LAPACK's info codes into pk_err.
 *
 * Layout: every matrix is row-major, a[i*n_cols + j] is row i, column j. */
#ifndef PUCKER_DENSE_INTERNAL_H
#define PUCKER_DENSE_INTERNAL_H

#include <stddef.h>

#include "pucker/error.h"

/* Largest matrix dimension accepted: LAPACK indexes with a 32-bit int, and n*n must fit too. */
#define PK_DENSE_MAX_DIM 46340

/* All eigenvalues of the real symmetric n x n matrix a (LAPACK dsyevr; only the lower triangle of
 * a is read). a is not modified. w (n doubles, out) receives the eigenvalues in ascending order.
 * z (n*n doubles, out) may be NULL; otherwise column j of z (z[i*n + j]) is the orthonormal
 * eigenvector of w[j]. Returns PK_OK, PK_EINVAL (n == 0 or too large, NULL a or w, non-finite
 * entry), PK_ENOMEM, or PK_ENUMERIC (LAPACK did not converge). */
int pk_dense_eig_sym(size_t n, const double *a, double *w, double *z, pk_err *err);

/* All eigenvalues of the generalised problem a x = w b x with a symmetric and b symmetric positive
 * definite (LAPACK dsygvd, itype 1; lower triangles read). a and b are not modified. w (n doubles,
 * out): eigenvalues ascending. z (n*n doubles, out) may be NULL; otherwise column j is the
 * eigenvector of w[j], normalised so that z^T b z = I. Returns PK_OK, PK_EINVAL (bad size or
 * pointer, non-finite entry, or b not positive definite: the message names the failing leading
 * minor), PK_ENOMEM, or PK_ENUMERIC (LAPACK did not converge). */
int pk_dense_eig_gen(size_t n, const double *a, const double *b, double *w, double *z, pk_err *err);

/* What a least-squares solve reports besides the solution. */
typedef struct {
    size_t rank;     /* effective rank: singular values > rcond * largest one */
    double residual; /* ||a x - b||_2 of the returned x (computed from the inputs) */
    double rcond;    /* the relative threshold actually used */
} pk_dense_lstsq_info;

/* Minimum-norm least-squares solution of a x ~= b (LAPACK dgelsd, SVD based; any m, n, any
 * rank). a: m x n row-major, b: m doubles; neither is modified. x (n doubles, out): the solution.
 * sv (min(m, n) doubles, out) may be NULL; otherwise the singular values of a, descending.
 * rcond: singular values <= rcond * sv[0] count as zero; rcond <= 0 means machine epsilon.
 * info (out) may be NULL. Returns PK_OK, PK_EINVAL (m or n zero or too large, NULL pointer,
 * non-finite entry), PK_ENOMEM, or PK_ENUMERIC (the SVD did not converge). A rank-deficient a is
 * not an error: check info->rank. */
int pk_dense_lstsq(size_t m, size_t n, const double *a, const double *b, double rcond, double *x,
                   double *sv, pk_dense_lstsq_info *info, pk_err *err);

#endif
