/* The matrix-level view of the continuum Fourier theory (fourier.h): the coupling vectors, the
 * quadratic form D, C of Eq. (quad), its generalised eigen-decomposition and the quartic energy.
 * Library-private: pucker's tests check them against independent derivations; users work with
 * the thresholds, the lowest mode and the Landau expansion of fourier.h. */
#ifndef PUCKER_FOURIER_INTERNAL_H
#define PUCKER_FOURIER_INTERNAL_H

#include "pucker/fourier.h"

/* Coupling vector i (ordered by |G|, then angle). Returns PK_OK or PK_EINVAL. */
int pk_fourier_coupling(const pk_fourier *f, size_t i, pk_fourier_vec *out);

/* The quadratic form, per unit area and per kappa, in a0^-4: D (n_modes doubles, the diagonal
 * |K|^4 of the bending term) and C (n_modes^2 doubles, row-major, symmetric: the dilation term of
 * Eq. (quad) divided by Y*Omega0). Owned by f. */
const double *pk_fourier_bending(const pk_fourier *f);
const double *pk_fourier_coupling_matrix(const pk_fourier *f);
/* Generalised eigenvalues mu of C x = mu D x, ascending (n_modes doubles, a0^-4 / a0^-4 =
 * dimensionless per gamma). Owned by f. */
const double *pk_fourier_mu(const pk_fourier *f);

/* Eigenvalues of D + gamma C (per kappa, a0^-4) at the given gamma, ascending, into w (n_modes
 * doubles). Returns PK_OK, PK_EINVAL (non-finite gamma, NULL w) or the LAPACK errors. */
int pk_fourier_eigenvalues_at(const pk_fourier *f, double gamma, double *w, pk_err *err);

/* Generalised eigenvectors, n_modes^2 doubles, row-major: column j (Z[i*n_modes + j]) belongs to
 * mu_j and Z^T D Z = I. Owned by f. */
const double *pk_fourier_eigenvectors(const pk_fourier *f);

/* Quartic stretching energy of the amplitudes x (n_modes doubles, a0): E4/(A*Y) in a0^-4 (the
 * paper's E4 of Sec. III.A), with the phonon wavevectors q = K' + K'' != 0 limited to the
 * polygon (*e4_poly) and with every q kept (*e4_all); either pointer may be NULL. Returns PK_OK,
 * PK_EINVAL (NULL x) or PK_ENOMEM. */
int pk_fourier_quartic(const pk_fourier *f, const double *x, double *e4_poly, double *e4_all,
                       pk_err *err);

#endif
