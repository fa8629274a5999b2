/* The explorer (paper Sec. IV-V): relax a list of spin patterns of an impurity array, each with
 * one or both relaxers, prove each result a local minimum with the Hessian, classify the final
 * pattern (spins that flipped), and append every finished item to a catalog, durable at once.
 * Work is spread over threads, one relaxation per thread; records are committed in work order, so
 * the catalog does not depend on the number of threads. */
#ifndef PUCKER_EXPLORE_H
#define PUCKER_EXPLORE_H

#include <stddef.h>

#include "pucker/catalog.h"
#include "pucker/error.h"
#include "pucker/hessian.h"
#include "pucker/model.h"
#include "pucker/relax.h"
#include "pucker/spins.h"

#ifdef __cplusplus
extern "C" {
#endif

/* One starting point: a pattern on a periodic cell of the array. */
typedef struct {
    char name[48]; /* for messages: a state name ("zigzag") or "" */
    pk_cell cell;  /* the periodic cell, host components */
    char key[256]; /* canonical key of the initial pattern (supercell.h); laid on the cell
                      with pk_spins_parse, so any supercell of the pattern's period works */
} pk_work_item;

/* Relaxers of each pattern (pk_explore_opts.methods, a mask): FIRE, NLopt's L-BFGS, and the
 * preconditioned L-BFGS (precond.h; the flat sheet's Hessian with its default options). */
enum { PK_EXPLORE_FIRE = 1, PK_EXPLORE_LBFGS = 2, PK_EXPLORE_PLBFGS = 4 };

typedef struct {
    pk_lattice_kind lattice;
    long array_n, array_m; /* the impurity superlattice */
    pk_params params;      /* eps, k, kappa_tilde */
    int methods;           /* mask of PK_EXPLORE_*; default PK_EXPLORE_FIRE | PK_EXPLORE_LBFGS */
    pk_relax_opts relax;   /* relaxation options (method is set per run) */
    double dz;             /* initial displacement of the impurities, a0; 0.1 */
    int check_hessian;     /* prove minima with the Hessian (hessian.h); default 1 */
    int polish;            /* Newton-polish converged states before the check; default 0 */
    pk_classify_opts classify;
    int n_threads;      /* >= 1; default 1 */
    int resume;         /* skip (key, method) items the catalog already holds; default 0 */
    unsigned long seed; /* stored with every record; the relaxations draw no random
                           numbers (initial states are the patterns), default 1 */
    long shard_index, shard_count; /* run only shard shard_index (0-based) of shard_count of the
                                      work list (pk_explore_shard_range); 0, 0 (default): all */
    /* progress callback (may be NULL): called after each committed item, in run order, by one
       thread at a time (not under the explorer's queue lock: it may take its time) */
    void (*progress)(size_t done, size_t total, const char *what, void *data);
    void *progress_data;
} pk_explore_opts;

pk_explore_opts pk_explore_opts_default(void);

typedef struct {
    size_t n_runs;         /* (item, method) pairs */
    size_t n_skipped;      /* already in the catalog (resume) */
    size_t n_done;         /* committed now */
    size_t n_failed;       /* failure records among them */
    size_t n_flipped;      /* converged runs whose final pattern differs from the initial one */
    size_t n_not_minimum;  /* converged runs the Hessian did not prove minima */
    size_t n_disagree;     /* FIRE and L-BFGS of the same start disagree */
    double writer_seconds; /* over MPI (distributed.h): wall time rank 0 spent unpacking and
                              committing results (the single writer's load); else 0 */
} pk_explore_stats;

/* Relax every item (of the shard, when opts->shard_count > 0: items is the whole work list) with
 * every selected method and append the results to cat (opened for writing with parameters
 * matching opts). A failing relaxation is a failure record, not an error: the
 * run goes on. Returns PK_OK, PK_EINVAL (bad options), PK_EIO (the catalog could not be written:
 * everything committed before stays), PK_ENOMEM. stats may be NULL. */
int pk_explore_run(const pk_explore_opts *opts, const pk_work_item *items, size_t n_items,
                   pk_catalog *cat, pk_explore_stats *stats, pk_err *err);

/* -- shards (job arrays, docs/scale-out.md) -- */

/* Parse "i/n" (the i-th of n shards, 1 <= i <= n <= 1000000) into *index = i - 1 and *count = n.
 * PK_OK, or PK_EINVAL naming the text (malformed, out of range). */
int pk_explore_parse_shard(const char *text, long *index, long *count, pk_err *err);

/* The items of shard index (0-based) of count of a work list of n_items: the contiguous slice
 * [*first, *first + *n) with *first = floor(n_items * index / count), so that the shards in
 * order are the whole list in order. count 0 is the whole list. PK_OK or PK_EINVAL. */
int pk_explore_shard_range(size_t n_items, long index, long count, size_t *first, size_t *n,
                           pk_err *err);

/* The identity of a work list (a 64-bit FNV-1a hash of its keys and cells, in order, as 16 hex
 * digits into id, capacity >= 17): shards of one campaign share it. */
void pk_explore_campaign_id(const pk_work_item *items, size_t n_items, char *id, size_t cap);

/* Mark p (from pk_explore_catalog_params) as the catalog of shard (o->shard_index,
 * o->shard_count) of the campaign items[0 .. n_items) (the whole list, not the slice); nothing
 * changes when o->shard_count is 0. PK_OK or PK_EINVAL (shard out of range). */
int pk_explore_set_shard(pk_catalog_params *p, const pk_explore_opts *o, const pk_work_item *items,
                         size_t n_items, pk_err *err);

/* Catalog parameters describing such a run (run_kind e.g. "enumerate"; settings free text). */
pk_catalog_params pk_explore_catalog_params(const pk_explore_opts *opts, const char *run_kind,
                                            const char *settings, pk_omega0_conv omega0);

#ifdef __cplusplus
}
#endif
#endif
