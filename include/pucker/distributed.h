/* Campaigns over MPI (docs/scale-out.md): `mpirun -np N pucker enumerate|candidates ...`. Rank 0
 * is the single writer: it owns the catalog (HDF5 stays serial and durable per record), hands the
 * runs out one at a time to whichever worker rank is free (run costs differ ~10x), and commits
 * the results strictly in run order, so the catalog is the one a 1-process run writes, for any N.
 * The other ranks relax and prove. A job killed as a whole is continued with --resume; a rank that
 * dies ends the job (MPI's default), leaving every committed record on disk. Without MPI compiled
 * in (make MPI=0) every call reports a single process. */
#ifndef PUCKER_DISTRIBUTED_H
#define PUCKER_DISTRIBUTED_H

#include <stddef.h>

#include "pucker/catalog.h"
#include "pucker/connect.h"
#include "pucker/error.h"
#include "pucker/explore.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    int rank;   /* this process, 0 = the writer */
    int size;   /* processes of the job (1 = not under mpirun, or MPI not compiled in) */
    int active; /* MPI was initialised by pk_dist_init */
} pk_dist_info;

/* 1 when pucker was built with MPI (make MPI=1, the default), else 0. */
int pk_dist_compiled(void);

/* Start MPI (MPI_Init_thread, MPI_THREAD_FUNNELED: only the calling thread talks to MPI) when
 * use_mpi is set and MPI is compiled in; otherwise (or with use_mpi 0) a single process. argc,
 * argv may be NULL. PK_OK, or PK_EIO (MPI failed to start or granted less than FUNNELED). */
int pk_dist_init(int use_mpi, int *argc, char ***argv, pk_dist_info *info, pk_err *err);

/* Finish MPI if pk_dist_init started it (every rank calls it). */
void pk_dist_finalize(const pk_dist_info *info);

/* End the whole job at once (MPI_Abort with code) when MPI is active; returns otherwise. For a
 * rank that cannot go on while the others wait for it. */
void pk_dist_abort(const pk_dist_info *info, int code);

/* rank 0's status on every rank (a collective call: every rank must make it; status is rank 0's
 * to give, the others' is ignored). With one process it returns status. For go/no-go before a
 * run: rank 0 opened the catalog, or not. */
int pk_dist_agree(const pk_dist_info *info, int status);

/* pk_explore_run over the job's ranks. Every rank calls it with the same opts and items (the
 * whole work list, as pk_explore_run takes it); rank 0 passes the catalog (opened for writing),
 * the others NULL. With one process it is pk_explore_run. Each worker runs opts->n_threads runs
 * at once (compute threads; MPI only from the calling thread). progress is called on rank 0 in run
 * order. Returns on every rank: PK_OK, or the error (rank 0: as pk_explore_run; a worker:
 * PK_EIO when a message could not be sent or read, PK_ENOMEM). stats (may be NULL) are counted
 * on rank 0. */
int pk_dist_explore_run(const pk_dist_info *info, const pk_explore_opts *opts,
                        const pk_work_item *items, size_t n_items, pk_catalog *cat,
                        pk_explore_stats *stats, pk_err *err);

/* pk_connect_run over the job's ranks (`mpirun -np N pucker connect`). Every rank calls it with
 * the same path and options; every rank reads the catalog, then rank 0 opens its network and
 * hands the pending searches out one at a time to free workers, and stores the rows in item
 * order: the network is the one a one-process run writes, for any N. progress is called on rank
 * 0. With one process it is pk_connect_run. Returns on every rank: PK_OK or the error (rank 0:
 * as pk_connect_run; a worker: PK_EIO when a message failed, PK_OK when rank 0 could not open
 * the network: rank 0 reports that). stats are rank 0's. */
int pk_dist_connect_run(const pk_dist_info *info, const char *path, const pk_connect_opts *o,
                        pk_connect_progress cb, void *ctx, pk_connect_stats *stats, pk_err *err);

#ifdef __cplusplus
}
#endif
#endif
