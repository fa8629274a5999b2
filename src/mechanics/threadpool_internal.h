/* A small pool of worker threads for loops over a fixed range of items cut into fixed chunks
 * (library-private). Used by the energy evaluator's row kernel and its row passes; usable by any
 * module that repeats the same parallel loop many times (scan, explore). */
#ifndef PUCKER_THREADPOOL_INTERNAL_H
#define PUCKER_THREADPOOL_INTERNAL_H

enum { PK_POOL_MAX_THREADS = 64, PK_POOL_MAX_CHUNKS = 4 * PK_POOL_MAX_THREADS };

typedef struct pk_pool pk_pool;

/* What the pool runs: fn(ctx, i0, i1, thread) on the items i0 .. i1 - 1 of one chunk; thread 0 is
 * the caller of pk_pool_run, 1 .. n_threads - 1 the workers. Which thread runs a chunk may change
 * from run to run: fn must write only memory of its items or of its thread. */
typedef void (*pk_pool_fn)(void *ctx, long i0, long i1, int thread);

/* Start n_threads - 1 workers (2 <= n_threads <= PK_POOL_MAX_THREADS) for items 0 .. n_items - 1
 * cut into n_chunks chunks (1 <= n_chunks <= min(n_items, PK_POOL_MAX_CHUNKS)); chunk c holds
 * items n_items*c/n_chunks .. n_items*(c+1)/n_chunks - 1. Between runs the workers spin for about
 * a millisecond, then sleep. Returns PK_OK with *out set, PK_EINVAL (counts out of range),
 * PK_ENOMEM, or PK_ELIB (a thread could not be started: *failed_thread is its number, and no pool
 * is left behind). */
int pk_pool_create(int n_threads, long n_items, long n_chunks, pk_pool **out, int *failed_thread);
/* Stop and join the workers, free the pool; NULL is ignored. */
void pk_pool_destroy(pk_pool *pl);
/* Run fn on every chunk, on the caller and the workers, and return when all are done. Thread t
 * first runs its own chunks t, t + n_threads, ... and then any that nobody has claimed yet. Not
 * reentrant: one run of a pool at a time. */
void pk_pool_run(pk_pool *pl, pk_pool_fn fn, void *ctx);
int pk_pool_threads(const pk_pool *pl);

#endif
