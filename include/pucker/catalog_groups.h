/* Parameter sets within a catalog: a forced merge (pk_catalog_merge with force) holds records of
 * different physics, whose energies must not be compared. The rule that decides when two records
 * are of one set, and the minima sorted by set and by energy per impurity within each set, as
 * `pucker catalog list` and `catalog export` show them. */
#ifndef PUCKER_CATALOG_GROUPS_H
#define PUCKER_CATALOG_GROUPS_H

#include <stddef.h>

#include "pucker/catalog.h"
#include "pucker/error.h"

#ifdef __cplusplus
extern "C" {
#endif

/* 1 if records a and b are of the same physics: lattice, impurity kind and array, eps, k,
 * kappa_tilde, gamma and the Omega0 convention all equal (exactly: they are stored, not
 * computed); else 0. */
int pk_catalog_same_physics(const pk_catalog_entry *a, const pk_catalog_entry *b);

typedef struct {
    pk_catalog_minimum minimum;
    pk_catalog_entry first; /* the minimum's first record (borrows from the catalog) */
    size_t group;           /* its parameter set, 0-based in order of first appearance */
    double e_ref;           /* the lowest energy per impurity of its set */
} pk_catalog_ranked;

/* The minima of c sorted by parameter set, then energy per impurity, then id: an array of
 * pk_catalog_n_minima(c) entries (free() it; valid while c is open), and in *n_groups (may be
 * NULL) the number of sets. NULL with PK_ENOMEM in err. */
pk_catalog_ranked *pk_catalog_rank_minima(pk_catalog *c, size_t *n_groups, pk_err *err);

#ifdef __cplusplus
}
#endif
#endif
