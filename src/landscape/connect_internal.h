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

/* One search's outcome: the row (its coords_offset is set on append), the saddle's coordinates
 * (row.n_dof doubles, owned, or NULL), and the proof of the start minimum (has_start: stored as
 * its ln prod unless it is stored already), and how many sides are outside the catalog. */
typedef struct {
    pk_saddle_rec row;
    double *x;
    int has_start;
    pk_minimum_rec start;
    int n_unmatched;
} pk_connect_found;

void pk_connect_found_free(pk_connect_found *f);

/* Load the catalog and the moves of the options (checked). NULL with err as pk_connect_run. */
pk_connect_job *pk_connect_job_create(const char *path, const pk_connect_opts *o, pk_err *err);
void pk_connect_job_destroy(pk_connect_job *job);
size_t pk_connect_job_n_items(const pk_connect_job *job);
size_t pk_connect_job_n_dof(const pk_connect_job *job, size_t item);

/* Writer: open the network (upgrade or grow as needed) and list the items to search now, in
 * order (not stored, or failed with rerun_failures; at most max_searches): *pending (owned by the
 * job) of *n_pending. PK_OK or the errors of pk_network_open. */
int pk_connect_job_open(pk_connect_job *job, const size_t **pending, size_t *n_pending,
                        pk_err *err);
/* Search item (< n_items) into f (zeroed here; free with pk_connect_found_free). PK_OK (a failed
 * search is a result) or PK_ENOMEM. */
int pk_connect_job_search(pk_connect_job *job, size_t item, pk_connect_found *f, pk_err *err);
/* Writer: store f as the row of item, then call cb (may be NULL). PK_OK or PK_EIO/PK_EINVAL. */
int pk_connect_job_commit(pk_connect_job *job, size_t item, const pk_connect_found *f,
                          pk_connect_progress cb, void *ctx, pk_err *err);
/* The counts so far (n_items, n_done after open, n_searched, ...; seconds since create). */
pk_connect_stats pk_connect_job_stats(const pk_connect_job *job);

#endif
