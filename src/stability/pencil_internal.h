/* Library-private: the out-of-plane pencil of a flat state (pencil.c), the linear-stability test
 * behind the thresholds (threshold.c) and their tests. */
#ifndef PUCKER_PENCIL_INTERNAL_H
#define PUCKER_PENCIL_INTERNAL_H

#include <stddef.h>

#include "pucker/error.h"
#include "pucker/model.h"

/* At a flat state (all z = 0) the Hessian is block diagonal by z -> -z symmetry, and its z block is
 * H_zz = kt*B + S: B from the bending energy at kt = 1, S from the prestressed springs (a graph
 * Laplacian with weights k*(1 - a_ij/l_ij)). Both depend on the in-plane positions only. */
typedef struct pk_hessian_zz pk_hessian_zz; /* opaque */

/* Assemble B and S at flat state x (z must be exactly 0; m borrowed). fixed_node removes the
 * z translation. NULL with err set on PK_EINVAL (z != 0, bad node), PK_ENOMEM, PK_ENUMERIC,
 * PK_ELIB. */
pk_hessian_zz *pk_hessian_zz_create(const pk_model *m, const double *x, size_t fixed_node,
                                    pk_err *err);
void pk_hessian_zz_destroy(pk_hessian_zz *p);

/* Is kt*B + S (one node fixed) positive definite? *is_posdef receives 1 or 0 (proof by
 * Cholesky). Returns PK_OK, PK_EINVAL (kt not finite), PK_ELIB. */
int pk_hessian_zz_is_posdef(pk_hessian_zz *p, double kappa_tilde, int *is_posdef, pk_err *err);

/* Number of negative eigenvalues of kt*B + S (one node fixed) in *n_negative, eigenvalues within
 * round-off of zero included (they count with the unstable side). Exact as pk_hessian_factor's
 * count (docs/hessian.md, Exact inertia): a Cholesky of the pencil with a border of up to
 * PK_HESSIAN_MAX_BORDER nodes removed proves the rest positive definite, and the border's dense
 * Schur block gives the count; *is_exact (may be NULL) is then 1. With more negative eigenvalues
 * than the border holds, or a zero Schur eigenvalue, the count is the simplicial LDL^T's estimate
 * or includes the zero, and *is_exact is 0. Returns PK_OK, PK_EINVAL (kt not finite), PK_ENOMEM,
 * PK_ENUMERIC (LAPACK), PK_ELIB. */
int pk_hessian_zz_inertia(pk_hessian_zz *p, double kappa_tilde, long *n_negative, int *is_exact,
                          pk_err *err);

/* Lowest eigenvalue of kt*B + S on mean-zero height fields and its unit eigenvector mode
 * (n_nodes doubles, may be NULL), by Lanczos on the inverse; kt*B + S must be positive definite
 * (PK_EINVAL otherwise). n_steps: Krylov dimension (0 = 40). Returns PK_OK, PK_EINVAL, PK_ENOMEM,
 * PK_ELIB. */
int pk_hessian_zz_lowest(pk_hessian_zz *p, double kappa_tilde, int n_steps, double *lambda,
                         double *mode, pk_err *err);

/* Number of numeric factorisations done so far by p. */
long pk_hessian_zz_factorizations(const pk_hessian_zz *p);

#endif
