/* Private plumbing of the cluster expansion: the fitted model written out on one supercell as a
 * list of spin products (used by the energy, the MIP and the annealer). */
#ifndef PUCKER_CLUSTER_INTERNAL_H
#define PUCKER_CLUSTER_INTERNAL_H

#include "pucker/cluster.h"

/* One term coef * prod_k s[site[k]] of the energy per impurity. */
typedef struct {
    size_t n_body;
    size_t site[PK_CLUSTER_MAX_BODY];
    double coef;
} cluster_term;

/* The terms of fit on supercell h (J_a / N for every impurity t and image c: E/M = e0 + e_const
 * + sum terms; the fourier term gives one pair term per pair of impurities of h and its diagonal
 * part to *e_const, which may be NULL); *n_sites (may be NULL) is the number of impurities of h,
 * the length of a spin array of the cell. *terms is malloc'ed (free()). PK_OK, PK_EINVAL (a
 * cluster whose sites coincide in h, the fourier term on more than 1024 impurities),
 * PK_ENOMEM. */
int cluster_cell_terms(const pk_cluster_set *cs, const pk_cluster_fit *fit, pk_hnf h,
                       cluster_term **terms, size_t *n_terms, size_t *n_sites, double *e_const,
                       pk_err *err);

/* -- the long-range term of the Fourier theory (cluster_fourier.c) -- */

/* Its kernel: lattice, truncation n (Gmax = n g0) and gamma; tables of
 * Vq(a, b) = sum_{K = q + G in the polygon, K != 0} V(K) / g0^4 at q = (a b1* + b2* b)/N for
 * N = 1..CLUSTER_FOURIER_TABLE_N, a, b in [0, N) (vt[N] has N*N entries, index a*N + b). */
#define CLUSTER_FOURIER_TABLE_N 16
typedef struct {
    pk_lattice_kind kind;
    int n;
    double gamma;
    double *vt[CLUSTER_FOURIER_TABLE_N + 1];
} cluster_fourier;

/* Fill k's tables (kind, n, gamma set by the caller). PK_OK or PK_ENOMEM. */
int cluster_fourier_init(cluster_fourier *k, pk_err *err);
void cluster_fourier_free(cluster_fourier *k);
/* The truncation of the host lattice's Brillouin zone for the array of sl (spec fourier_n = 0). */
int cluster_fourier_default_n(const pk_superlattice *sl);
/* F of the pattern spins (+-1) on supercell h (cluster.h). PK_OK or PK_ENOMEM. */
int cluster_fourier_feature(const cluster_fourier *k, pk_hnf h, const signed char *spins, double *f,
                            pk_err *err);
/* The pair interaction of F on supercell h: F = sum_{i,j} s_i s_j j2[idx(r_j - r_i)] over all
 * ordered pairs of impurities of h (i = j included), idx = pk_hnf_index; j2 has h.p*h.r
 * entries. PK_OK or PK_ENOMEM. */
int cluster_fourier_pairs(const cluster_fourier *k, pk_hnf h, double *j2, pk_err *err);

/* The superlattice the set was built on (borrowed). */
const pk_superlattice *cluster_set_superlattice(const pk_cluster_set *cs);

#endif
