/* Private plumbing of the Ising and cluster-expansion ground-state searches: the one search over
 * enumerated patterns and named spin states that both models' predictions plug into. */
#ifndef PUCKER_ISING_INTERNAL_H
#define PUCKER_ISING_INTERNAL_H

#include "pucker/ising.h"
#include "pucker/supercell.h"

/* The energy per impurity a fitted model predicts for the pattern of canonical key `key`: returns
 * 1 and sets *e, or 0 when the model makes no prediction for it (a key it cannot read, a flat
 * pattern it leaves out). ctx is the caller's model. */
typedef int (*ising_predict_fn)(void *ctx, const char *key, double *e);

/* The n_best lowest predictions over the patterns of up to max_sites impurities per cell of sl
 * (pk_enum) and over the named spin states, each canonical key once, sorted by energy, named
 * (pk_ising_state_name; "" for an unnamed pattern) in best[0..return). Returns how many, or
 * PK_ENOMEM / the error of pk_enum_create. max_sites is checked by the caller. */
long ising_ground_search(const pk_superlattice *sl, size_t max_sites, ising_predict_fn predict,
                         void *ctx, pk_ising_prediction *best, size_t n_best, pk_err *err);

#endif
