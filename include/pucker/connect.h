/* pucker connect: the saddles of the elementary moves of every minimum of a catalog (issue 14,
 * first floor: single spin flips), found by min-mode following (landscape.h), both minima of
 * each identified with catalog minima, stored in the catalog's network (network.h). Resumable:
 * a work item (minimum, flip) already stored is skipped; durable per saddle; the same rows for
 * any thread count (threads only split each energy evaluation, and the items run in order). */
#ifndef PUCKER_CONNECT_H
#define PUCKER_CONNECT_H

#include <stddef.h>

#include "pucker/error.h"
#include "pucker/landscape.h"
#include "pucker/network.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    pk_saddle_opts saddle; /* every search (pk_saddle_opts_default; threads per evaluation) */
    int rerun_failures;    /* search again the items whose stored row is a failure; default 0 */
    size_t max_searches;   /* stop after this many new searches, 0 = no limit; default 0 */
} pk_connect_opts;

/* A minimum reached from a saddle is catalog minimum k when it is the start, or when their
 * energies per impurity agree within the catalog's dedup tolerance (pk_catalog_params) and their
 * sign fractions |n_up - n_down|/N and n_flat/N are equal (a pattern and its global flip, or
 * one tiled on a larger cell, are the same state). */

pk_connect_opts pk_connect_opts_default(void);

typedef struct {
    size_t n_items;     /* work items (minimum, inequivalent single flip) of the catalog */
    size_t n_done;      /* items stored before this run */
    size_t n_searched;  /* searches made by this run */
    size_t n_saddles;   /* of which proved index-1 saddles */
    size_t n_unmatched; /* saddle sides that lead to a minimum not in the catalog */
    double seconds;
} pk_connect_stats;

/* Called after each stored row (may be NULL): items done so far (stored ones included), of
 * total, and the row. */
typedef void (*pk_connect_progress)(void *ctx, size_t done, size_t total, const pk_saddle_rec *r);

/* Connect catalog `path` (schema 1 is upgraded, network.h). Returns PK_OK (failed searches are
 * rows, not errors), PK_EINVAL (bad options; the message names the field), the errors of
 * pk_network_open and pk_catalog_open_read, PK_ENOMEM. stats may be NULL. */
int pk_connect_run(const char *path, const pk_connect_opts *o, pk_connect_progress cb, void *ctx,
                   pk_connect_stats *stats, pk_err *err);

#ifdef __cplusplus
}
#endif
#endif
