/* Library-private: pucker connect cut into its steps, so that the searches can run in other
 * processes (src/distributed/dist.c) while one writer stores the rows in run order: a job holds
 * the catalog's minima and their moves (read-only, on every rank); the writer opens the network
 * and lists the pending items; any rank searches an item into a result; the writer commits the
 * results in item order. A search reads nothing the writer changes, so the rows are the same for
 * any distribution of the searches. */
#ifndef PUCKER_CONNECT_INTERNAL_H
#define PUCKER_CONNECT_INTERNAL_H

#include <stddef.h>

#include "pucker/connect.h"

typedef struct pk_connect_job pk_connect_job;

/* A side of a saddle that is a proved minimum below the saddle but none of the minima the
 * searching process knows (the catalog as it was read when the job was made): its proof, its
 * state (n_dof doubles, owned) and its impurity signs (n_imp, owned). The writer matches it
 * against the minima added since, or adds it to the catalog (pk_connect_job_commit). */
typedef struct {
    int has;
    pk_point_info info;
    double *x;
    signed char *spins;
} pk_connect_side;

/* One search's outcome: the row (its coords_offset is set on append), the saddle's coordinates
 * (row.n_dof doubles, owned, or NULL), and the proof of the start minimum (has_start: stored as
 * its ln prod unless it is stored already), how many sides are not proved minima or outside the
 * catalog the searching process knows, and the sides of min_a (side[0]) and min_b (side[1]) to
 * be matched or added by the writer. */
typedef struct {
    pk_saddle_rec row;
    double *x;
    int has_start;
    pk_minimum_rec start;
    int n_unmatched;
    pk_connect_side side[2];
} pk_connect_found;

void pk_connect_found_free(pk_connect_found *f);

/* Load the catalog and the moves of the options (checked). NULL with err as pk_connect_run. */
pk_connect_job *pk_connect_job_create(const char *path, const pk_connect_opts *o, pk_err *err);
void pk_connect_job_destroy(pk_connect_job *job);
size_t pk_connect_job_n_items(const pk_connect_job *job);
size_t pk_connect_job_n_dof(const pk_connect_job *job, size_t item);
/* Impurities of the minimum of item (0 when out of range). */
size_t pk_connect_job_n_imp(const pk_connect_job *job, size_t item);

/* Writer: open the network (upgrade or grow as needed) and list the items to search now, in
 * order (not stored, or failed with rerun_failures; at most max_searches): *pending (owned by the
 * job) of *n_pending. PK_OK or the errors of pk_network_open. */
int pk_connect_job_open(pk_connect_job *job, const size_t **pending, size_t *n_pending,
                        pk_err *err);
/* Search item (< n_items) into f (zeroed here; free with pk_connect_found_free). PK_OK (a failed
 * search is a result) or PK_ENOMEM. */
int pk_connect_job_search(pk_connect_job *job, size_t item, pk_connect_found *f, pk_err *err);
/* Writer: store f as the row of item, then call cb (may be NULL). A side of f->side is first
 * matched against the minima added to the catalog since the job was made; one that is still no
 * catalog minimum is appended to the catalog (its record: start key "connect:S:a" or
 * "connect:S:b" for row S, docs/catalog.md) before the row, and the row names it. PK_OK or
 * PK_EIO/PK_EINVAL/PK_ENOMEM. */
int pk_connect_job_commit(pk_connect_job *job, size_t item, const pk_connect_found *f,
                          pk_connect_progress cb, void *ctx, pk_err *err);
/* The minima the job knows: those of the catalog when it was made, then those added by its
 * commits (the side minima of its saddles). */
size_t pk_connect_job_n_minima(const pk_connect_job *job);
/* The counts so far (n_items, n_done after open, n_searched, ...; seconds since create). */
pk_connect_stats pk_connect_job_stats(const pk_connect_job *job);

/* Passes of a run (pk_connect_run, pk_dist_connect_run): add the counts of a pass to the total
 * (first: the first pass, whose n_done is the run's); and whether another pass follows (o's
 * follow_new, new minima in the pass, searches left): then 1 with its options in *next, else 0. */
void pk_connect_passes_add(pk_connect_stats *total, const pk_connect_stats *pass, int first);
int pk_connect_passes_next(const pk_connect_opts *o, const pk_connect_stats *total,
                           const pk_connect_stats *pass, pk_connect_opts *next);

#endif
