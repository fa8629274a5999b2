/* The thread pool of threadpool_internal.h: n_threads - 1 workers wait for a generation counter
 * to move (spinning briefly, so that back-to-back runs, such as the evaluations of a relaxation, do
 * not pay for a wake-up, then sleeping on a condition variable). The items are cut into n_chunks
 * fixed chunks. Thread t first runs its own chunks t, t + n_threads, ... and then takes any chunk
 * nobody has claimed yet: a worker that the system does not schedule in time leaves its chunks to
 * the others instead of holding up the run, and otherwise every thread works on the same items
 * every time, which stay in its core's cache (with one shared counter the rows of the energy
 * kernel wandered between the cores at every evaluation). */
#include "mechanics/threadpool_internal.h"

#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>

#include "pucker/error.h"

typedef struct {
    pk_pool *pool;
    int t;
} worker_arg;

struct pk_pool {
    pthread_t th[PK_POOL_MAX_THREADS];
    worker_arg arg[PK_POOL_MAX_THREADS];
    int n_threads; /* the caller included */
    int n_started;
    long n_items, n_chunks;
    atomic_uint claimed[PK_POOL_MAX_CHUNKS]; /* generation in which the chunk was last claimed */
    pk_pool_fn task_fn;                      /* read after claiming a chunk of its generation */
    void *task_ctx;
    pthread_mutex_t mu;
    pthread_cond_t cv;
    atomic_uint gen;
    atomic_uint work; /* the generation whose chunks may be claimed */
    atomic_long chunks_done;
    atomic_int sleepers;
    atomic_int quit;
};

/* Polls of the generation counter before a worker sleeps (about a millisecond). */
enum { POOL_SPINS = 1 << 15 };

static inline void cpu_relax(void)
{
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#endif
}

/* Claim chunk c for generation gen; 0 if another thread has it. Every chunk is claimed in every
 * generation, so an unclaimed chunk holds gen - 1: a thread still looking at the previous
 * generation's chunks cannot take one of the new generation. */
static int claim(pk_pool *pl, long c, unsigned gen)
{
    unsigned expected = gen - 1;
    return atomic_compare_exchange_strong_explicit(&pl->claimed[c], &expected, gen,
                                                   memory_order_acq_rel, memory_order_relaxed);
}

static void run_chunk(pk_pool *pl, long c, int thread)
{
    long n = pl->n_items, nc = pl->n_chunks;
    pl->task_fn(pl->task_ctx, n * c / nc, n * (c + 1) / nc, thread);
    atomic_fetch_add_explicit(&pl->chunks_done, 1, memory_order_release);
}

/* Run thread's own chunks of generation gen, then any that nobody has claimed. */
static void take_chunks(pk_pool *pl, unsigned gen, int thread)
{
    if (atomic_load_explicit(&pl->work, memory_order_acquire) != gen)
        return;
    long nc = pl->n_chunks;
    for (long c = thread; c < nc; c += pl->n_threads)
        if (claim(pl, c, gen))
            run_chunk(pl, c, thread);
    for (long c = 0; c < nc; c++)
        if (claim(pl, c, gen))
            run_chunk(pl, c, thread);
}

static void *worker(void *p)
{
    worker_arg *a = p;
    pk_pool *pl = a->pool;
    unsigned seen = 0;
    for (;;) {
        unsigned g = atomic_load_explicit(&pl->gen, memory_order_acquire);
        for (int spin = 0; g == seen && spin < POOL_SPINS; spin++) {
            cpu_relax();
            g = atomic_load_explicit(&pl->gen, memory_order_acquire);
        }
        if (g == seen) {
            pthread_mutex_lock(&pl->mu);
            atomic_fetch_add(&pl->sleepers, 1);
            while ((g = atomic_load(&pl->gen)) == seen)
                pthread_cond_wait(&pl->cv, &pl->mu);
            atomic_fetch_sub(&pl->sleepers, 1);
            pthread_mutex_unlock(&pl->mu);
        }
        seen = g;
        if (atomic_load(&pl->quit))
            break;
        take_chunks(pl, g, a->t);
    }
    return NULL;
}

static unsigned pool_kick(pk_pool *pl)
{
    unsigned g = atomic_fetch_add(&pl->gen, 1) + 1;
    if (atomic_load(&pl->sleepers) > 0) {
        pthread_mutex_lock(&pl->mu);
        pthread_cond_broadcast(&pl->cv);
        pthread_mutex_unlock(&pl->mu);
    }
    return g;
}

void pk_pool_destroy(pk_pool *pl)
{
    if (!pl)
        return;
    atomic_store(&pl->quit, 1);
    pool_kick(pl);
    for (int t = 0; t < pl->n_started; t++)
        pthread_join(pl->th[t], NULL);
    pthread_mutex_destroy(&pl->mu);
    pthread_cond_destroy(&pl->cv);
    free(pl);
}

int pk_pool_create(int n_threads, long n_items, long n_chunks, pk_pool **out, int *failed_thread)
{
    *out = NULL;
    if (n_threads < 2 || n_threads > PK_POOL_MAX_THREADS || n_chunks < 1 ||
        n_chunks > PK_POOL_MAX_CHUNKS || n_chunks > n_items)
        return PK_EINVAL;
    pk_pool *pl = calloc(1, sizeof *pl);
    if (!pl)
        return PK_ENOMEM;
    pthread_mutex_init(&pl->mu, NULL);
    pthread_cond_init(&pl->cv, NULL);
    atomic_init(&pl->gen, 0);
    atomic_init(&pl->work, 0);
    for (long c = 0; c < PK_POOL_MAX_CHUNKS; c++)
        atomic_init(&pl->claimed[c], 0);
    atomic_init(&pl->chunks_done, 0);
    atomic_init(&pl->sleepers, 0);
    atomic_init(&pl->quit, 0);
    pl->n_threads = n_threads;
    pl->n_items = n_items;
    pl->n_chunks = n_chunks;
    for (int t = 1; t < n_threads; t++) {
        pl->arg[pl->n_started].pool = pl;
        pl->arg[pl->n_started].t = t;
        if (pthread_create(&pl->th[pl->n_started], NULL, worker, &pl->arg[pl->n_started]) != 0) {
            if (failed_thread)
                *failed_thread = t;
            pk_pool_destroy(pl);
            return PK_ELIB;
        }
        pl->n_started++;
    }
    *out = pl;
    return PK_OK;
}

void pk_pool_run(pk_pool *pl, pk_pool_fn fn, void *ctx)
{
    /* every chunk of the previous generation is done, so nobody reads the task now */
    pl->task_fn = fn;
    pl->task_ctx = ctx;
    atomic_store(&pl->chunks_done, 0);
    unsigned g = atomic_load(&pl->gen) + 1; /* only this thread moves gen */
    atomic_store_explicit(&pl->work, g, memory_order_release);
    pool_kick(pl);
    take_chunks(pl, g, 0);
    while (atomic_load_explicit(&pl->chunks_done, memory_order_acquire) < pl->n_chunks)
        cpu_relax();
}

int pk_pool_threads(const pk_pool *pl)
{
    return pl ? pl->n_threads : 1;
}
