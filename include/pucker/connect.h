/* pucker connect: the saddles of the elementary moves of every minimum of a catalog (issue 14:
 * single spin flips, and domain-wall moves: pairs of neighbouring spins and rows of spins along a
 * direction of the impurity superlattice), found by min-mode following (landscape.h), both
 * minima of each identified with catalog minima, stored in the catalog's network (network.h).
 * Resumable: a work item (minimum, move) already stored is skipped; durable per saddle; the same
 * rows for any thread count (threads only split each energy evaluation, and the items run in
 * order). */
#ifndef PUCKER_CONNECT_H
#define PUCKER_CONNECT_H

#include <stddef.h>
#include <stdint.h>

#include "pucker/error.h"
#include "pucker/landscape.h"
#include "pucker/network.h"

#ifdef __cplusplus
extern "C" {
#endif

/* -- moves -- */

/* The kinds of move, as bits of pk_connect_opts.moves and as the kind of an encoded move. */
typedef enum {
    PK_MOVE_SINGLE = 0, /* one impurity flipped */
    PK_MOVE_PAIR = 1,   /* two nearest-neighbour impurities of the superlattice flipped */
    PK_MOVE_ROW = 2,    /* every impurity of a row along a nearest-neighbour direction of the
                           superlattice (the periodic line through one impurity) flipped */
    PK_MOVE_PATH = 3,   /* a band of pk_connect_between (not a kind of pk_connect_opts.moves) */
} pk_move_kind;

#define PK_MOVES_SINGLE (1u << PK_MOVE_SINGLE)
#define PK_MOVES_PAIR (1u << PK_MOVE_PAIR)
#define PK_MOVES_ROW (1u << PK_MOVE_ROW)

/* The `move` field of a /saddles row (docs/catalog.md): kind * 2^40 + a * 2^20 + b, with
 *   single: a = 0, b = the impurity (so a single flip is the impurity number, as in schema 3);
 *   pair:   a < b, the two impurities;
 *   row:    a = the direction (0: b1, 1: b2, 2: b1 - b2 on the triangular superlattice; b1 and b2
 *           in superlattice coordinates, supercell.h), b = the lowest impurity of the row;
 *   path:   a = the minimum J of --between I,J (minimum_from is I), b = the band's number in the
 *           run (0, 1, ...: the order of the recursion).
 * Impurities in model order of the record of minimum_from; a, b < 2^20. */
int64_t pk_move_encode(pk_move_kind kind, int64_t a, int64_t b);
/* The parts of an encoded move; PK_OK or PK_EINVAL (negative, or an unknown kind). */
int pk_move_decode(int64_t move, pk_move_kind *kind, int64_t *a, int64_t *b, pk_err *err);
/* "flip 3", "pair 1,2", "row 0 dir 1", "path to 5 band 0" (cap >= 64 always suffices). */
void pk_move_format(int64_t move, char *out, size_t cap);
/* Parse "single,pair,row" (any non-empty subset, comma-separated) into a mask of PK_MOVES_*.
 * PK_OK or PK_EINVAL naming the bad word. */
int pk_move_parse_kinds(const char *text, unsigned *mask, pk_err *err);

typedef struct {
    unsigned moves;        /* PK_MOVES_* of the moves searched; default PK_MOVES_SINGLE */
    pk_saddle_opts saddle; /* every search (pk_saddle_opts_default; threads per evaluation) */
    int rerun_failures;    /* search again the items whose stored row is a failure; default 0 */
    size_t max_searches;   /* stop after this many new searches, 0 = no limit; default 0 */
    size_t max_impurities; /* only the minima whose cell holds at most this many impurities, 0 =
                              all; default 0 */
    int follow_new;        /* 1: the moves of the minima that connect added to the catalog are
                              searched in turn (after every item of the minima before them), so
                              the network closes over the states its saddles reach; 0: they are
                              matched against but not searched from; default 1 */
} pk_connect_opts;

/* A minimum reached from a saddle is catalog minimum k when it is the start, or when their
 * energies per impurity agree within the catalog's dedup tolerance (pk_catalog_params) and their
 * sign fractions |n_up - n_down|/N and n_flat/N are equal (a pattern and its global flip, or
 * one tiled on a larger cell, are the same state). A proved minimum below its saddle that is no
 * catalog minimum is appended to the catalog (pk_catalog_append, deduplicated by the catalog's
 * own rule) in the commit of its saddle, with its proof and its ln prod; its record's start key
 * "connect:S:a" (or ":b") names the /saddles row S and the side that found it. */

pk_connect_opts pk_connect_opts_default(void);

typedef struct {
    size_t n_items;      /* work items (minimum, inequivalent move) of the catalog */
    size_t n_done;       /* items stored before this run */
    size_t n_searched;   /* searches made by this run */
    size_t n_saddles;    /* of which proved index-1 saddles */
    size_t n_unmatched;  /* saddle sides that are no proved minimum or lead to a minimum not in
                            the catalog as it was when their search was committed */
    size_t n_new_minima; /* of those, the proved minima below their saddle that were added to the
                            catalog as new minima (found by connect) */
    size_t n_rounds;     /* passes over the pending moves (follow_new: a pass for the moves of
                            the minima added by the pass before) */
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

/* -- between two given minima -- */

typedef struct {
    pk_neb_opts neb;       /* every band (pk_neb_opts_default) */
    pk_saddle_opts saddle; /* the descent from each saddle: descent_step, relax_tol, same_tol,
                              newton, threads (pk_saddle_opts_default) */
    int max_bands;         /* budget: bands run in all, >= 1; default 8 */
} pk_connect_between_opts;

pk_connect_between_opts pk_connect_between_opts_default(void);

typedef struct {
    int joined;            /* the two minima are joined by a chain of proved saddles */
    size_t n_bands;        /* bands run */
    size_t n_rows;         /* rows of the run (stored before included) */
    size_t n_done;         /* rows stored before this run (recomputed, not stored again) */
    size_t n_saddles;      /* proved index-1 saddles */
    size_t n_minima_found; /* minima met between the two (on the cell of I) */
    size_t n_unmatched;    /* saddle sides that are no catalog minimum */
    double seconds;
} pk_connect_between_stats;

/* Connect catalog minima i and j the way OPTIM connects a pair: a climbing-image NEB (pk_neb)
 * between them on the cell of i (j's state as stored when the cells are the same, else j's
 * pattern laid on i's cell and relaxed, which must come back to j's energy per impurity), its
 * climbing image refined to a proved saddle, the saddle descended along -/+ its negative mode to
 * two proved minima; each side that is not an end is joined to the nearer end by a band of its
 * own, recursively, until the two are joined or max_bands bands have run. One row per band
 * (minimum_from i, move kind PK_MOVE_PATH, method "neb"), failures included; sides identified
 * with catalog minima by pk_connect_run's rule (-1: not in the catalog; unlike pk_connect_run,
 * this route does not add minima to the catalog). Deterministic: a run
 * started again recomputes the route and stores only the rows not stored yet. The progress
 * callback gets total 0. PK_OK (not joined is a result: stats->joined), PK_EINVAL (i or j out
 * of range, i = j, j not representable on i's cell, bad options: the file is not touched), and
 * the errors of pk_connect_run. */
int pk_connect_between(const char *path, size_t i, size_t j, const pk_connect_between_opts *o,
                       pk_connect_progress cb, void *ctx, pk_connect_between_stats *stats,
                       pk_err *err);

#ifdef __cplusplus
}
#endif
#endif
