/* The kinetic transition network of a catalog of minima (catalog schema 4, docs/catalog.md):
 * the index-1 saddles found from its minima, the two minima each joins, and ln of the product of
 * the positive Hessian eigenvalues of every saddle and minimum (for harmonic transition-state
 * rates, kinetics.h). Stored in the catalog file itself as new datasets beside the schema-1 ones
 * (/saddles, /saddle_coords, /minima_ln_prod, /network_committed); the records and minima of
 * schemas 1 and 2 keep their layout (pucker connect appends the minima its saddles reach to them,
 * connect.h). A saddle is durable once pk_network_append returns. Schema 3 networks (written
 * before connect added minima) are read alike. */
#ifndef PUCKER_NETWORK_H
#define PUCKER_NETWORK_H

#include <stddef.h>
#include <stdint.h>

#include "pucker/error.h"

#ifdef __cplusplus
extern "C" {
#endif

#define PK_CATALOG_SCHEMA_NETWORK 4     /* the catalog schema with a network (written) */
#define PK_CATALOG_SCHEMA_NETWORK_MIN 3 /* the first schema with a network (still read) */

/* One search of the network: a saddle (status 0) or a failed search (its row records that the
 * work item was tried, so a resumed run skips it). Energies in k*a0^2, gradients in k*a0,
 * eigenvalues in k (the Hessian in the variables of model.h: scaled node coordinates and cell
 * strains, one node fixed). */
typedef struct {
    int64_t minimum_from; /* catalog minimum the search started from */
    int64_t move;         /* the impurity flipped (model order of that minimum's record) */
    int64_t n_equivalent; /* single flips of minimum_from equivalent to move by symmetry (the
                             same flipped pattern): each gives an equivalent saddle */
    int64_t status;       /* pk_landscape_status (landscape.h): 0 = a proved index-1 saddle */
    double energy, max_grad, lowest_eigenvalue, ln_prod_positive;
    int64_t index, index_exact;
    int64_t min_a, min_b;                 /* minima on the -/+ sides of the negative mode:
                                             catalog minimum ids; -1 = not a proved minimum
                                             below the saddle (or, in schema 3 and from
                                             pk_connect_between, not in the catalog) */
    double energy_a, energy_b;            /* their energies (the same cell as the saddle) */
    double barrier_a, barrier_b;          /* energy - energy_a, energy - energy_b */
    double ln_prod_a, ln_prod_b;          /* ln prod of their positive eigenvalues */
    int64_t index_exact_a, index_exact_b; /* their proofs (index 0 proved) */
    int64_t coords_offset, n_dof;         /* the saddle in /saddle_coords (n_dof 0: none) */
    char method[16];                      /* "min-mode" */
} pk_saddle_rec;

/* ln prod of the positive eigenvalues of a catalog minimum, at the cell of its first record. */
typedef struct {
    double ln_prod_positive; /* NAN when not computed */
    double energy;           /* k*a0^2, as refined by Newton for the proof */
    int64_t index_exact;     /* 1: proved minimum */
    int64_t done;            /* 1 once computed */
} pk_minimum_rec;

typedef struct pk_network pk_network; /* opaque */

/* Open the network of catalog `path` for writing (one writer: takes "<path>.lock"). A schema-1
 * catalog is upgraded first, safely: the file is copied, the new datasets are added to the copy
 * with room for cap_saddles rows and cap_coords doubles, and the copy is renamed over the file (a
 * kill leaves the old file or the new one, both valid). An existing network with less room is
 * grown to that much the same way (its valid rows copied into larger tables of a copy). NULL
 * with err: PK_EFORMAT (not a catalog, damaged or corrupted tables), PK_EIO, PK_ENOMEM. */
pk_network *pk_network_open(const char *path, size_t cap_saddles, size_t cap_coords, pk_err *err);
/* Open read-only; a schema-1 catalog gives an empty network (n_saddles 0, minima not done). */
pk_network *pk_network_open_read(const char *path, pk_err *err);
void pk_network_close(pk_network *n);

size_t pk_network_n_saddles(const pk_network *n);
size_t pk_network_n_minima(const pk_network *n);
/* Row i (< n_saddles), minimum j (< n_minima). PK_OK or PK_EINVAL. */
int pk_network_get_saddle(const pk_network *n, size_t i, pk_saddle_rec *out, pk_err *err);
int pk_network_get_minimum(const pk_network *n, size_t j, pk_minimum_rec *out, pk_err *err);
/* The coordinates of saddle i (n_dof doubles, model.h layout of its minimum_from's model). */
int pk_network_read_coords(pk_network *n, size_t i, double *x, size_t n_dof, pk_err *err);

/* Append one row (and its coordinates x, r->n_dof doubles, or NULL with n_dof 0); the row's
 * coords_offset is set here. Durable on return. PK_OK, PK_EINVAL (read-only, full, bad ids),
 * PK_EIO. */
int pk_network_append(pk_network *n, const pk_saddle_rec *r, const double *x, pk_err *err);
/* Make room for more_saddles rows and more_coords doubles after the committed ones, growing the
 * tables on a copy renamed into place when they are too small (as pk_network_open; then with room
 * for twice as many). PK_OK, PK_EINVAL (read-only), PK_EIO (the handle is then read-only),
 * PK_ENOMEM. */
int pk_network_reserve(pk_network *n, size_t more_saddles, size_t more_coords, pk_err *err);
/* Store the ln prod of minimum j (durable on return). */
int pk_network_set_minimum(pk_network *n, size_t j, const pk_minimum_rec *r, pk_err *err);

#ifdef __cplusplus
}
#endif
#endif
