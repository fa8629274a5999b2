/* Library-private: the minima of a catalog as pucker connect needs them (connect_moves.c): each
 * minimum's model, state and signs, and its symmetry-inequivalent moves (single flips, pairs,
 * rows: connect.h), read once before the network is opened; and the rule that identifies a
 * minimum reached from a saddle with a catalog minimum. Used by the run over moves (connect.c)
 * and the route between two minima (connect_between.c). */
#ifndef PUCKER_CONNECT_SET_INTERNAL_H
#define PUCKER_CONNECT_SET_INTERNAL_H

#include <stddef.h>
#include <stdint.h>

#include "pucker/catalog.h"
#include "pucker/error.h"
#include "pucker/model.h"

/* One inequivalent move of a minimum: its code (connect.h), the impurities it flips, and how many
 * flip sets of its kind give an equivalent flipped pattern. */
typedef struct {
    int64_t code;
    size_t *flips, n_flips;
    size_t n_equiv;
} cnx_move;

/* One catalog minimum as the run needs it (the catalog is closed before the network opens). */
typedef struct {
    pk_model *m;
    double *x;
    signed char *spins;
    size_t n_imp, n_dof;
    double e_per_imp;
    double mag, flat; /* |n_up - n_down| / N and n_flat / N */
    cnx_move *moves;
    size_t n_moves;
} cnx_min;

/* The minima of one catalog, in catalog order, and its run parameters (dedup tolerances, dz). */
typedef struct {
    cnx_min *mins;
    size_t n_min;
    pk_catalog_params params;
} cnx_set;

/* Read catalog `path`: every minimum's model, state and signs, and the moves of the kinds in mask
 * (PK_MOVES_*; 0: none) of the minima with at most max_imp impurities (0: all). out is filled
 * also on failure (free it with cnx_set_free). PK_OK, the errors of pk_catalog_open_read,
 * PK_EINVAL (a catalog without an impurity array), PK_EFORMAT (a minimum without its final
 * pattern), PK_ENOMEM. */
int cnx_set_load(const char *path, unsigned mask, size_t max_imp, cnx_set *out, pk_err *err);
void cnx_set_free(cnx_set *s);

/* The catalog minimum that a side (energy e of a model with n_imp impurities, signs sp) is, or
 * -1: the start j0 when is_start (decided by the search itself), else the first minimum whose
 * energy per impurity agrees within the dedup tolerance and whose sign fractions are equal. */
long cnx_match(const cnx_set *s, size_t j0, int is_start, double e, size_t n_imp,
               const signed char *sp);

#endif
