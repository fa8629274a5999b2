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

/* The terms of fit on supercell h (J_a / N for every impurity t and image c: E/M = e0 + sum
 * terms). *terms is malloc'ed (free()). PK_OK, PK_EINVAL (a cluster whose sites coincide in h),
 * PK_ENOMEM. */
int cluster_cell_terms(const pk_cluster_set *cs, const pk_cluster_fit *fit, pk_hnf h,
                       cluster_term **terms, size_t *n_terms, pk_err *err);

/* The superlattice the set was built on (borrowed). */
const pk_superlattice *cluster_set_superlattice(const pk_cluster_set *cs);

#endif
