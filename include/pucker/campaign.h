/* Work lists of exploration campaigns (paper Sec. IV-V), for pk_explore_run: every
 * symmetry-inequivalent periodic spin pattern of an impurity array with up to M impurities per
 * cell, each in its minimal supercell (pk_enum, docs/spins.md), or the named candidate states of
 * the lattice (spins.h), on a given periodic domain where they fit it, else in their own period
 * cell. */
#ifndef PUCKER_CAMPAIGN_H
#define PUCKER_CAMPAIGN_H

#include <stddef.h>

#include "pucker/error.h"
#include "pucker/explore.h"
#include "pucker/model.h"
#include "pucker/supercell.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    pk_work_item *items; /* n_items starting points, in run order (owned) */
    size_t n_items;
    unsigned char *own_cell; /* candidates: 1 where the state runs in its own period cell
                                (no domain given, or it does not fit the domain); owned */
    /* enumerate only: */
    char group[8];                               /* point group of the array ("D6", "D4", ...) */
    size_t max_sites;                            /* M */
    pk_enum_count counts[PK_ENUM_MAX_SITES + 1]; /* counts[N] for N = 1..M, before/after
                                                    symmetry reduction */
} pk_campaign;

/* Every inequivalent periodic pattern of the (n, m) array of the lattice kind with 1..max_sites
 * impurities per cell (1 <= max_sites <= PK_ENUM_MAX_SITES), ordered as pk_enum orders them; each
 * item is the pattern's minimal supercell and canonical key. out is overwritten; free it with
 * pk_campaign_free. Returns PK_OK, PK_EINVAL (bad array or max_sites) or PK_ENOMEM. */
int pk_campaign_enumerate(pk_lattice_kind kind, long n, long m, size_t max_sites, pk_campaign *out,
                          pk_err *err);

/* The named candidate states of the lattice kind for the (n, m) array (all of them, in the order
 * of pk_spins_state, or those in the comma-separated list `states`, NULL = all). With a domain
 * (NULL = none) a state that fits it runs on it; otherwise it runs in its own period cell
 * (enlarged up to 3-fold where that cell is too thin for the mesh) and own_cell[i] is 1. params
 * (eps, k, kappa_tilde) only build the models that lay the patterns. Each item's key is the
 * canonical key of the state's pattern, the same on any cell that holds it. Returns PK_OK,
 * PK_EINVAL (a name that is not a state of the lattice, a domain that does not fit the array,
 * bad params; the message names it), or the code of a failure laying a state in its own cell
 * (the message names the state). */
int pk_campaign_candidates(pk_lattice_kind kind, long n, long m, const pk_params *params,
                           const pk_cell *domain, const char *states, pk_campaign *out,
                           pk_err *err);

/* PK_OK if every name of the comma-separated list states (NULL: none) is a named state of the
 * lattice kind (spins.h), else PK_EINVAL naming the first that is not. */
int pk_campaign_check_states(pk_lattice_kind kind, const char *states, pk_err *err);

/* Free what a pk_campaign_* call allocated (c may be zeroed or NULL); c is zeroed. */
void pk_campaign_free(pk_campaign *c);

#ifdef __cplusplus
}
#endif
#endif
