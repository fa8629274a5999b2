/* The discrete membrane model of the paper, Eq. (discen): a periodic mesh (lattice.h) with
 * harmonic springs of constant k and rest lengths a_ij, dihedral bending kt*(1 - n_a . n_b), and
 * dilational impurities that lengthen the rest lengths of their bonds by a factor (1 + eps).
 * Also the parameter mappings of Sec. II.A and V.A (k, kt <-> Y, kappa, Omega0, gamma).
 *
 * Degrees of freedom (used by energy.h, relax.h, ...): x has n_dof = 3*n_nodes + 3 doubles.
 * x[3*i + 0..2] are node i's scaled coordinates s = (sx, sy, z); its Cartesian position is
 * (F*(sx, sy), z) with the cell deformation F = I + [[e_xx, e_xy], [e_xy, e_yy]], and the
 * periodic cell vectors are F*A1, F*A2. x[3*n_nodes + 0, 1, 2] = (e_xx, e_yy, e_xy).
 * Gradients are with respect to these variables (dE/ds = F^T dE/dr in-plane; dE/de is the cell
 * stress times its area, the virial). */
#ifndef PUCKER_MODEL_H
#define PUCKER_MODEL_H

#include <stddef.h>

#include "pucker/error.h"
#include "pucker/lattice.h"

#ifdef __cplusplus
extern "C" {
#endif

/* -- parameters and conventions -- */

/* How Omega0 (the impurity's extra area, paper Eq. (omega0)) enters gamma. */
typedef enum {
    PK_OMEGA0_LINEAR = 0, /* paper's convention: tri 2*sqrt(3)*eps (= 3.46 eps), square 4*eps */
    PK_OMEGA0_EXACT = 1,  /* tri 3*(sqrt((1+eps)^2 - 1/4) - sqrt(3)/2), square 4*eps */
} pk_omega0_conv;

int pk_omega0_parse(const char *name, pk_omega0_conv *conv, pk_err *err);
const char *pk_omega0_name(pk_omega0_conv conv);

/* Omega0 in units of a0^2 for the lattice, eps and convention. */
double pk_omega0(pk_lattice_kind kind, double eps, pk_omega0_conv conv);
/* Continuum moduli from the discrete ones: tri Y = 2k/sqrt(3), kappa = sqrt(3)/2 kt;
 * square Y = 4k/3, kappa = kt. */
double pk_young_modulus(pk_lattice_kind kind, double k);
double pk_kappa_continuum(pk_lattice_kind kind, double kappa_tilde);
/* gamma = Y*Omega0/kappa = 4*Omega0*k/(3*kt). Infinite if kt == 0. */
double pk_gamma_of(pk_lattice_kind kind, double eps, double k, double kappa_tilde,
                   pk_omega0_conv conv);
/* kt that gives gamma at fixed k: kt = 4*Omega0*k/(3*gamma). */
double pk_kappa_tilde_for_gamma(pk_lattice_kind kind, double eps, double k, double gamma,
                                pk_omega0_conv conv);
/* Height of the prismatic state (gamma -> infinity): the impurity raised by sqrt(2eps + eps^2). */
double pk_prismatic_height(double eps);

typedef struct {
    double eps;         /* dilation: rest length a0*(1+eps) on impurity bonds; must be > -1 */
    double k;           /* spring constant, energy/a0^2, > 0 */
    double kappa_tilde; /* discrete bending rigidity kt, energy, >= 0 */
} pk_params;

/* Validate parameters (finite, eps > -1, k > 0, kt >= 0). PK_OK or PK_EINVAL naming the value. */
int pk_params_check(const pk_params *p, pk_err *err);

/* -- impurities -- */

typedef enum {
    PK_IMP_NONE = 0,   /* pure host lattice */
    PK_IMP_SINGLE = 1, /* one impurity at site (0, 0) (its images form the cell's array) */
    PK_IMP_ARRAY = 2,  /* an (n, m) superlattice through site (0, 0) */
    PK_IMP_SITES = 3,  /* an explicit list of host sites */
} pk_imp_kind;

typedef struct {
    pk_imp_kind kind;
    long n, m;         /* PK_IMP_ARRAY: b1 = n*a1 + m*a2, b2 = b1 turned by 60 (tri) or 90 deg */
    size_t n_sites;    /* PK_IMP_SITES: number of sites */
    const long *sites; /* PK_IMP_SITES: 2*n_sites host coordinates (i, j); copied by the model */
} pk_impurities;

/* "none", "single", "array", "sites" (the names the HDF5 files use); "unknown" otherwise. */
const char *pk_imp_kind_name(pk_imp_kind kind);

/* -- the model -- */

typedef struct pk_model pk_model; /* opaque, immutable, shareable across threads */

/* Build the model: mesh of `kind` on `cell`, impurities placed and rest lengths set.
 * Errors (NULL, err set): invalid parameters; an array not commensurate with the cell; on the
 * square host an impurity on an odd (4-bond) site; duplicate sites; out of memory.
 * Impurity order (used by spin patterns): ARRAY impurities are numbered through the Hermite
 * normal form of the cell in superlattice coordinates (u, v): impurity u*nv + v sits at site
 * u*b1 + v*b2, 0 <= u < nu, 0 <= v < nv (pk_model_array_shape); SITES keep the given order;
 * SINGLE has impurity 0 at (0, 0).
 * Rest lengths: a bond with one impurity end has a0*(1+eps); with two, a0*(1+2eps) (triangular);
 * a square-lattice diagonal has a0*sqrt(l1^2 + l2^2), l = 1 or 1+eps along its two legs. */
pk_model *pk_model_create(pk_lattice_kind kind, const pk_cell *cell, const pk_impurities *imp,
                          const pk_params *params, pk_err *err);
void pk_model_destroy(pk_model *m);

const pk_mesh *pk_model_mesh(const pk_model *m);
pk_params pk_model_params(const pk_model *m);
size_t pk_model_n_nodes(const pk_model *m);
size_t pk_model_n_dof(const pk_model *m);
size_t pk_model_n_impurities(const pk_model *m);
/* Node index of impurity q. */
size_t pk_model_impurity_node(const pk_model *m, size_t q);
/* Impurity index of node n, or -1 when n is not an impurity. */
long pk_model_impurity_of_node(const pk_model *m, size_t n);
/* The superlattice of an ARRAY or SINGLE model: basis b1, b2 in host components (b[0..3] =
 * b1_i, b1_j, b2_i, b2_j) and the (nu, nv) shape of the numbering. Returns 0 for other kinds. */
int pk_model_array_shape(const pk_model *m, long b[4], long *nu, long *nv);
const pk_impurities *pk_model_impurities(const pk_model *m);
/* Rest length of bond b. */
double pk_model_rest_length(const pk_model *m, size_t b);
/* A copy of the model with other parameters (same mesh topology and impurities). Rest lengths
 * are recomputed for the new eps. */
pk_model *pk_model_with_params(const pk_model *m, const pk_params *params, pk_err *err);

/* Initial state: reference positions, z = 0, zero strain. x has pk_model_n_dof doubles. */
void pk_model_reference_state(const pk_model *m, double *x);
/* Cartesian position of node n in state x (applies the cell deformation). */
void pk_model_node_cartesian(const pk_model *m, const double *x, size_t n, double r[3]);

#ifdef __cplusplus
}
#endif
#endif
