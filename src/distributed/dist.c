/* Campaigns over MPI (include/pucker/distributed.h, docs/scale-out.md): rank 0 writes the catalog
 * and hands out the runs of the work list one at a time to free workers; results come back as one
 * message each and are committed in run order (a window bounds how far the handed-out runs may
 * lead the oldest uncommitted one), so the catalog equals a one-process run for any number of
 * ranks. MPI is used in this file only; without PUCKER_MPI (make MPI=0) there is one process. */
#include "pucker/distributed.h"

#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "explorer/explore_internal.h"
#include "landscape/connect_internal.h"
#include "util/threads_internal.h"
#include "util/util_internal.h"

#ifdef PUCKER_MPI
#include <mpi.h>
#endif

int pk_dist_compiled(void)
{
#ifdef PUCKER_MPI
    return 1;
#else
    return 0;
#endif
}

int pk_dist_init(int use_mpi, int *argc, char ***argv, pk_dist_info *info, pk_err *err)
{
    info->rank = 0;
    info->size = 1;
    info->active = 0;
#ifdef PUCKER_MPI
    if (!use_mpi)
        return PK_OK;
    int provided = 0;
    if (MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS)
        return pk_err_set(err, PK_EIO, "MPI failed to start (MPI_Init_thread)");
    info->active = 1;
    if (provided < MPI_THREAD_FUNNELED) {
        MPI_Finalize();
        info->active = 0;
        return pk_err_set(err, PK_EIO,
                          "MPI granted thread level %d, below MPI_THREAD_FUNNELED that pucker "
                          "needs",
                          provided);
    }
    MPI_Comm_rank(MPI_COMM_WORLD, &info->rank);
    MPI_Comm_size(MPI_COMM_WORLD, &info->size);
    return PK_OK;
#else
    (void)use_mpi;
    (void)argc;
    (void)argv;
    (void)err;
    return PK_OK;
#endif
}

void pk_dist_finalize(const pk_dist_info *info)
{
#ifdef PUCKER_MPI
    if (info && info->active)
        MPI_Finalize();
#else
    (void)info;
#endif
}

void pk_dist_abort(const pk_dist_info *info, int code)
{
#ifdef PUCKER_MPI
    if (info && info->active)
        MPI_Abort(MPI_COMM_WORLD, code);
#else
    (void)info;
    (void)code;
#endif
}

int pk_dist_agree(const pk_dist_info *info, int status)
{
#ifdef PUCKER_MPI
    if (info && info->active && info->size > 1)
        MPI_Bcast(&status, 1, MPI_INT, 0, MPI_COMM_WORLD);
#else
    (void)info;
#endif
    return status;
}

#ifdef PUCKER_MPI

/* -- one result as one message: a byte buffer of fixed fields, strings and arrays -- */

typedef struct {
    unsigned char *p;
    size_t len, cap;
    int oom;
} wbuf;

static void put(wbuf *b, const void *src, size_t n)
{
    if (b->oom)
        return;
    if (b->len + n > b->cap) {
        size_t cap = b->cap ? 2 * b->cap : 4096;
        while (cap < b->len + n)
            cap *= 2;
        unsigned char *q = realloc(b->p, cap);
        if (!q) {
            b->oom = 1;
            return;
        }
        b->p = q;
        b->cap = cap;
    }
    memcpy(b->p + b->len, src, n);
    b->len += n;
}

static void put_i64(wbuf *b, int64_t v)
{
    put(b, &v, sizeof v);
}

/* A string with its length; NULL is length -1. */
static void put_str(wbuf *b, const char *s)
{
    int64_t n = s ? (int64_t)strlen(s) : -1;
    put_i64(b, n);
    if (s)
        put(b, s, (size_t)n);
}

static void put_doubles(wbuf *b, const double *v, size_t n)
{
    put_i64(b, v ? (int64_t)n : -1);
    if (v)
        put(b, v, n * sizeof *v);
}

typedef struct {
    const unsigned char *p;
    size_t len, off;
    int bad;
} rbuf;

static void get(rbuf *b, void *dst, size_t n)
{
    if (b->bad || n > b->len - b->off) {
        b->bad = 1;
        memset(dst, 0, n);
        return;
    }
    memcpy(dst, b->p + b->off, n);
    b->off += n;
}

static int64_t get_i64(rbuf *b)
{
    int64_t v = 0;
    get(b, &v, sizeof v);
    return v;
}

/* A malloc'ed copy of a string (NULL for length -1). */
static char *get_str(rbuf *b)
{
    int64_t n = get_i64(b);
    if (b->bad || n < 0)
        return NULL;
    if ((uint64_t)n > b->len - b->off) {
        b->bad = 1;
        return NULL;
    }
    char *s = malloc((size_t)n + 1);
    if (!s) {
        b->bad = 1;
        return NULL;
    }
    get(b, s, (size_t)n);
    s[n] = '\0';
    return s;
}

/* n doubles into a malloc'ed array (NULL when none were sent); *n_got their number. */
static double *get_doubles(rbuf *b, size_t *n_got)
{
    int64_t n = get_i64(b);
    *n_got = 0;
    if (b->bad || n < 0)
        return NULL;
    if ((uint64_t)n > (b->len - b->off) / sizeof(double)) {
        b->bad = 1;
        return NULL;
    }
    double *v = malloc(((size_t)n + 1) * sizeof *v);
    if (!v) {
        b->bad = 1;
        return NULL;
    }
    get(b, v, (size_t)n * sizeof *v);
    *n_got = (size_t)n;
    return v;
}

/* Run index i and result r as one message. */
static void pack(wbuf *b, int64_t i, const run_result *r)
{
    const pk_catalog_record *c = &r->rec;
    int32_t f[5] = {r->has_record, r->flipped, (int32_t)c->method, (int32_t)c->status,
                    c->is_minimum};
    put_i64(b, i);
    put(b, f, sizeof f);
    put_i64(b, c->n_negative);
    put(b, &c->lowest_eigenvalue, sizeof(double));
    put(b, &c->seconds, sizeof(double));
    put(b, &c->relax, sizeof c->relax); /* plain structs: the ranks run one build of pucker */
    put(b, &c->obs, sizeof c->obs);
    uint64_t seed = c->seed;
    put(b, &seed, sizeof seed);
    put_str(b, r->message);
    put_str(b, c->message ? "" : NULL); /* whether the record carries the message */
    put_str(b, c->initial_pattern);
    put_str(b, c->final_pattern);
    put_str(b, c->final_key);
    size_t ni = r->model ? pk_model_n_impurities(r->model) : 0;
    size_t nd = r->model ? pk_model_n_dof(r->model) : 0;
    put_doubles(b, c->heights, ni);
    put_doubles(b, c->imp_stretch, ni);
    put_doubles(b, c->imp_bend, ni);
    put_doubles(b, c->x, nd);
}

/* Rebuild result r of item it from a message (r zeroed); its model is built anew on this rank
 * (deterministic: the same item gives the same model). 0, or -1 when the message is damaged or
 * memory ran out (r then holds nothing). */
static int unpack(const pk_explore_opts *o, const pk_work_item *it, rbuf *b, run_result *r)
{
    int32_t f[5];
    get(b, f, sizeof f);
    pk_catalog_record *c = &r->rec;
    *c = pk_catalog_record_default();
    r->has_record = f[0];
    r->flipped = f[1];
    c->method = (pk_method)f[2];
    c->status = (pk_rec_status)f[3];
    c->is_minimum = f[4];
    c->n_negative = (long)get_i64(b);
    get(b, &c->lowest_eigenvalue, sizeof(double));
    get(b, &c->seconds, sizeof(double));
    get(b, &c->relax, sizeof c->relax);
    get(b, &c->obs, sizeof c->obs);
    uint64_t seed = 0;
    get(b, &seed, sizeof seed);
    c->seed = (unsigned long)seed;
    char *msg = get_str(b), *has_msg = get_str(b);
    if (msg)
        snprintf(r->message, sizeof r->message, "%s", msg);
    c->message = has_msg ? r->message : NULL;
    free(msg);
    free(has_msg);
    /* each buffer r owns, and the record's pointer to it (NULL where the record had none) */
    c->initial_pattern = r->initial = get_str(b);
    c->final_pattern = r->final = get_str(b);
    c->final_key = r->final_key = get_str(b);
    size_t n1, n2, n3, n4;
    c->heights = r->heights = get_doubles(b, &n1);
    c->imp_stretch = r->imp_stretch = get_doubles(b, &n2);
    c->imp_bend = r->imp_bend = get_doubles(b, &n3);
    c->x = r->x = get_doubles(b, &n4);
    c->start_key = r->start_key = strdup(it->key);
    if (!r->start_key)
        b->bad = 1;
    if (!b->bad && r->has_record) {
        pk_err e;
        r->model = pk_explore_item_model(o, it, &e);
        if (!r->model || (r->x && n4 != pk_model_n_dof(r->model)) ||
            (r->heights && n1 != pk_model_n_impurities(r->model)))
            b->bad = 1;
    }
    if (b->bad) {
        pk_explore_result_free(r);
        return -1;
    }
    (void)n2;
    (void)n3;
    return 0;
}

enum { TAG_TASK = 11, TAG_RESULT = 12 };

/* -- a worker: runs until rank 0 says stop -- */

/* A worker rank runs o->n_threads runs at once: the main thread talks to rank 0 (MPI is used
 * from it only: MPI_THREAD_FUNNELED), compute threads take the slots it fills. Rank 0 never has
 * more than n_threads runs out at one worker, so a received task always finds an empty slot. */
enum { SLOT_EMPTY = 0, SLOT_TODO, SLOT_RUNNING, SLOT_DONE };

typedef struct {
    int state;
    int64_t task[3]; /* run index, item index, method */
    run_result r;
} wslot;

typedef struct {
    const pk_explore_opts *o;
    const pk_work_item *items;
    wslot *slots;
    int n_slots, stop;
    pthread_mutex_t lock;
    pthread_cond_t cond;
} wpool;

static void *compute(void *arg)
{
    wpool *w = arg;
    pthread_mutex_lock(&w->lock);
    while (1) {
        int k = -1;
        for (int q = 0; q < w->n_slots && k < 0; q++)
            if (w->slots[q].state == SLOT_TODO)
                k = q;
        if (k < 0) {
            if (w->stop)
                break;
            pthread_cond_wait(&w->cond, &w->lock);
            continue;
        }
        wslot *sl = &w->slots[k];
        sl->state = SLOT_RUNNING;
        pthread_mutex_unlock(&w->lock);
        memset(&sl->r, 0, sizeof sl->r); /* the slot is this thread's until it is DONE */
        pk_explore_run_one(w->o, &w->items[sl->task[1]], (pk_method)sl->task[2], &sl->r);
        pthread_mutex_lock(&w->lock);
        sl->state = SLOT_DONE;
    }
    pthread_mutex_unlock(&w->lock);
    return NULL;
}

static int worker(const pk_explore_opts *o, const pk_work_item *items, size_t n_items, pk_err *err)
{
    wbuf b = {NULL, 0, 0, 0};
    int rc = PK_OK, stopping = 0;
    wpool w;
    memset(&w, 0, sizeof w);
    w.o = o;
    w.items = items;
    w.n_slots = o->n_threads;
    w.slots = calloc((size_t)w.n_slots, sizeof *w.slots);
    if (!w.slots)
        return pk_err_set(err, PK_ENOMEM, "worker: out of memory");
    pthread_mutex_init(&w.lock, NULL);
    pthread_cond_init(&w.cond, NULL);
    pthread_t th[64];
    int started = 0;
    for (int t = 0; t < w.n_slots; t++)
        if (pthread_create(&th[started], NULL, compute, &w) == 0)
            started++;
    if (started == 0)
        rc = pk_err_set(err, PK_ENOMEM, "worker: cannot start a thread");
    while (rc == PK_OK) {
        int busy = 0, did = 0;
        /* -- send what is done (in any order: rank 0 puts results in run order) -- */
        for (int k = 0; k < w.n_slots && rc == PK_OK; k++) {
            pthread_mutex_lock(&w.lock);
            int st = w.slots[k].state;
            pthread_mutex_unlock(&w.lock);
            if (st != SLOT_DONE) {
                busy += st != SLOT_EMPTY;
                continue;
            }
            b.len = 0;
            pack(&b, w.slots[k].task[0], &w.slots[k].r);
            pk_explore_result_free(&w.slots[k].r);
            if (b.oom)
                rc = pk_err_set(err, PK_ENOMEM, "worker: out of memory packing a result");
            else if (MPI_Send(b.p, (int)b.len, MPI_BYTE, 0, TAG_RESULT, MPI_COMM_WORLD) !=
                     MPI_SUCCESS)
                rc = pk_err_set(err, PK_EIO, "worker: cannot send a result to rank 0");
            pthread_mutex_lock(&w.lock);
            w.slots[k].state = SLOT_EMPTY;
            pthread_mutex_unlock(&w.lock);
            did = 1;
        }
        if (rc != PK_OK || (stopping && busy == 0))
            break;
        /* -- take a task (poll, not spin: an idle worker leaves its core to the busy ones) -- */
        int arrived = 0;
        if (!stopping)
            MPI_Iprobe(0, TAG_TASK, MPI_COMM_WORLD, &arrived, MPI_STATUS_IGNORE);
        if (arrived) {
            int64_t task[3];
            if (MPI_Recv(task, 3, MPI_INT64_T, 0, TAG_TASK, MPI_COMM_WORLD, MPI_STATUS_IGNORE) !=
                MPI_SUCCESS) {
                rc = pk_err_set(err, PK_EIO, "worker: cannot receive a task from rank 0");
                break;
            }
            if (task[0] < 0) {
                stopping = 1;
                continue;
            }
            if (task[1] < 0 || (uint64_t)task[1] >= n_items) {
                rc = pk_err_set(err, PK_EIO, "worker: task for item %lld of %zu",
                                (long long)task[1], n_items);
                break;
            }
            pthread_mutex_lock(&w.lock);
            int k = 0;
            while (k < w.n_slots && w.slots[k].state != SLOT_EMPTY)
                k++;
            if (k < w.n_slots) {
                memcpy(w.slots[k].task, task, sizeof task);
                w.slots[k].state = SLOT_TODO;
                pthread_cond_broadcast(&w.cond);
            }
            pthread_mutex_unlock(&w.lock);
            if (k == w.n_slots) {
                rc = pk_err_set(err, PK_EIO, "worker: more tasks than its %d threads", w.n_slots);
                break;
            }
            did = 1;
        }
        if (!did) {
            struct timespec ts = {0, 1000000};
            nanosleep(&ts, NULL);
        }
    }
    pthread_mutex_lock(&w.lock);
    w.stop = 1;
    pthread_cond_broadcast(&w.cond);
    pthread_mutex_unlock(&w.lock);
    for (int t = 0; t < started; t++)
        pthread_join(th[t], NULL);
    for (int k = 0; k < w.n_slots; k++)
        pk_explore_result_free(&w.slots[k].r);
    pthread_mutex_destroy(&w.lock);
    pthread_cond_destroy(&w.cond);
    free(w.slots);
    free(b.p);
    return rc;
}

/* -- rank 0: hand out, collect, commit in order -- */

/* How far the handed-out tasks may lead the oldest uncommitted one, for `slots` tasks in flight
   at once. A task far above the mean cost holds up the in-order commits while the others go on;
   once the window is used up the free workers wait. The <= 16-impurity campaign of the (4,4)
   array has runs up to 58x its mean (260 s against 4.5 s), and a window of 16 per slot cost 19 %
   of 8 workers and half of 64 in bench/writer_model.py's simulation of it; 64 per slot + 256
   loses nothing at 8 and 5 % at 64 (docs/scale-out.md). Each waiting result holds a few doubles
   per node, so the window stops growing at 8,192 (~140 MB of 720-node results) unless 16 per
   slot is more. */
static size_t commit_window(size_t slots)
{
    size_t wide = 64 * slots + 256, floor = 16 * slots + 16, cap = floor > 8192 ? floor : 8192;
    return wide < cap ? wide : cap;
}

/* Wait for one message with `tag` from any worker, grow *msg (*cap bytes) to hold it and receive
 * it: *count bytes from rank *source. Open MPI's blocking probe spins on a core, which the
 * workers need (ranks share the cores); runs take 0.1-10 s, so a 1 ms poll costs nothing.
 * PK_OK, or PK_ENOMEM when the message cannot even be received: then the job is ended (the
 * catalog holds what was committed). */
static int recv_result(const pk_dist_info *info, int tag, unsigned char **msg, size_t *cap,
                       int *count, int *source, pk_err *err)
{
    MPI_Status ms;
    int arrived = 0;
    while (1) {
        MPI_Iprobe(MPI_ANY_SOURCE, tag, MPI_COMM_WORLD, &arrived, &ms);
        if (arrived)
            break;
        struct timespec ts = {0, 1000000};
        nanosleep(&ts, NULL);
    }
    MPI_Get_count(&ms, MPI_BYTE, count);
    if ((size_t)*count > *cap) {
        unsigned char *q = realloc(*msg, (size_t)*count);
        if (!q) {
            pk_err_set(err, PK_ENOMEM, "out of memory receiving a result");
            pk_dist_abort(info, 1);
            return PK_ENOMEM;
        }
        *msg = q;
        *cap = (size_t)*count;
    }
    MPI_Recv(*msg, *count, MPI_BYTE, ms.MPI_SOURCE, tag, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    *source = ms.MPI_SOURCE;
    return PK_OK;
}

static int writer(const pk_dist_info *info, const pk_explore_opts *o, const pk_work_item *items,
                  size_t n_items, pk_catalog *cat, pk_explore_stats *st, pk_err *err)
{
    size_t *run_item = NULL, n_runs = 0;
    pk_method *run_method = NULL;
    int rc = pk_explore_run_list(o, n_items, cat, items, &run_item, &run_method, &n_runs, st, err);
    int n_workers = info->size - 1;
    run_result *slots = rc == PK_OK ? calloc(n_runs + 1, sizeof *slots) : NULL;
    int *idle = calloc((size_t)info->size, sizeof *idle);
    unsigned char *msg = NULL;
    size_t msg_cap = 0;
    if (rc == PK_OK && (!slots || !idle))
        rc = pk_err_set(err, PK_ENOMEM, "out of memory for the run queue");
    size_t window = commit_window((size_t)n_workers * (size_t)o->n_threads), next = 0, commit = 0,
           outstanding = 0;
    for (int w = 1; w < info->size; w++)
        idle[w] = o->n_threads; /* free threads of worker w */
    int failed = rc != PK_OK;
    while (1) {
        /* hand runs to idle workers */
        for (int w = 1; w < info->size && !failed; w++)
            while (idle[w] > 0 && next < n_runs && next < commit + window) {
                int64_t task[3] = {(int64_t)next, (int64_t)run_item[next],
                                   (int64_t)run_method[next]};
                MPI_Send(task, 3, MPI_INT64_T, w, TAG_TASK, MPI_COMM_WORLD);
                idle[w]--;
                next++;
                outstanding++;
            }
        /* commit what is ready, in order */
        while (!failed && commit < n_runs && slots[commit].ready) {
            pk_err e = {0, ""};
            double t0 = pk_clock_seconds();
            int crc = pk_explore_commit(o, &items[run_item[commit]], &slots[commit], cat, st,
                                        commit, n_runs, &e);
            st->writer_seconds += pk_clock_seconds() - t0;
            if (crc != PK_OK) {
                failed = 1;
                rc = e.code ? e.code : PK_EIO;
                if (err)
                    *err = e;
                break;
            }
            commit++;
        }
        if (outstanding == 0 && (failed || commit >= n_runs))
            break;
        if (outstanding == 0 && !failed && next < n_runs && next < commit + window)
            continue;
        /* wait for one result */
        int count = 0, source = 0;
        if (recv_result(info, TAG_RESULT, &msg, &msg_cap, &count, &source, err) != PK_OK) {
            rc = PK_ENOMEM;
            break;
        }
        outstanding--;
        idle[source]++;
        rbuf b = {msg, (size_t)count, 0, 0};
        int64_t i = get_i64(&b);
        if (b.bad || i < 0 || (uint64_t)i >= next || slots[i].ready) {
            if (!failed)
                rc = pk_err_set(err, PK_EIO, "rank %d sent a damaged result", source);
            failed = 1;
            continue;
        }
        if (failed)
            continue;
        double t0 = pk_clock_seconds();
        int urc = unpack(o, &items[run_item[i]], &b, &slots[i]);
        st->writer_seconds += pk_clock_seconds() - t0;
        if (urc != 0) {
            rc = pk_err_set(err, PK_EIO, "rank %d sent a damaged result for run %lld", source,
                            (long long)i);
            failed = 1;
            continue;
        }
        slots[i].ready = 1;
    }
    /* every worker is idle now: tell them to stop */
    for (int w = 1; w < info->size; w++) {
        int64_t stop[3] = {-1, -1, -1};
        MPI_Send(stop, 3, MPI_INT64_T, w, TAG_TASK, MPI_COMM_WORLD);
    }
    for (size_t i = 0; slots && i < n_runs; i++)
        pk_explore_result_free(&slots[i]);
    free(slots);
    free(idle);
    free(msg);
    free(run_item);
    free(run_method);
    return rc;
}

#endif /* PUCKER_MPI */

int pk_dist_explore_run(const pk_dist_info *info, const pk_explore_opts *o,
                        const pk_work_item *items, size_t n_items, pk_catalog *cat,
                        pk_explore_stats *stats, pk_err *err)
{
    pk_explore_stats st_local;
    pk_explore_stats *st = stats ? stats : &st_local;
    if (!info || !info->active || info->size <= 1)
        return pk_explore_run(o, items, n_items, cat, st, err);
#ifdef PUCKER_MPI
    memset(st, 0, sizeof *st);
    pk_explore_opts one = *o; /* n_threads: runs at once on each worker */
    if (pk_explore_check_opts(&one, err) != PK_OK)
        return PK_EINVAL;
    if (info->rank != 0 || cat) {
        /* ranks share the cores: OpenBLAS (under CHOLMOD) single-threaded on every rank for the
         * run, the caller's setting restored afterwards */
        int blas_before = pk_blas_threads_set(1);
        int rc = info->rank != 0 ? worker(&one, items, n_items, err)
                                 : writer(info, &one, items, n_items, cat, st, err);
        pk_blas_threads_set(blas_before);
        return rc;
    }
    return pk_err_set(err, PK_EINVAL, "rank 0 needs the catalog");
#else
    return pk_err_set(err, PK_EINVAL, "pucker was built without MPI (make MPI=0)");
#endif
}

#ifdef PUCKER_MPI

/* -- pucker connect over MPI: rank 0 commits the rows in item order, the others search -- */

enum { TAG_CTASK = 21, TAG_CRESULT = 22 };

/* One search result as one message: the item, the row (a plain struct: the ranks run one build
 * of pucker), the start's proof, the unmatched count, the saddle's coordinates, and each side
 * outside the catalog the rank read (its proof, state and signs: the writer matches it against
 * the minima added since, or adds it). */
static void cpack(wbuf *b, const pk_connect_job *job, int64_t item, const pk_connect_found *f)
{
    put_i64(b, item);
    put(b, &f->row, sizeof f->row);
    put_i64(b, f->has_start);
    put(b, &f->start, sizeof f->start);
    put_i64(b, f->n_unmatched);
    put_doubles(b, f->x, f->x ? (size_t)f->row.n_dof : 0);
    for (int k = 0; k < 2; k++) {
        const pk_connect_side *sd = &f->side[k];
        put_i64(b, sd->has);
        if (!sd->has)
            continue;
        put(b, &sd->info, sizeof sd->info);
        put_doubles(b, sd->x, (size_t)f->row.n_dof);
        size_t ni = pk_connect_job_n_imp(job, (size_t)item);
        put_i64(b, (int64_t)ni);
        put(b, sd->spins, ni);
    }
}

static int cunpack(rbuf *b, const pk_connect_job *job, size_t item, pk_connect_found *f)
{
    memset(f, 0, sizeof *f);
    get(b, &f->row, sizeof f->row);
    f->has_start = (int)get_i64(b);
    get(b, &f->start, sizeof f->start);
    f->n_unmatched = (int)get_i64(b);
    size_t n = 0;
    f->x = get_doubles(b, &n);
    if (b->bad || (f->x && (n != (size_t)f->row.n_dof || n != pk_connect_job_n_dof(job, item))) ||
        (!f->x && f->row.n_dof != 0)) {
        pk_connect_found_free(f);
        return -1;
    }
    for (int k = 0; k < 2; k++) {
        pk_connect_side *sd = &f->side[k];
        sd->has = (int)get_i64(b);
        if (!sd->has)
            continue;
        get(b, &sd->info, sizeof sd->info);
        size_t nx = 0;
        sd->x = get_doubles(b, &nx);
        int64_t ni = get_i64(b);
        size_t want = pk_connect_job_n_imp(job, item);
        sd->spins = !b->bad && ni >= 0 && (size_t)ni == want ? malloc(want ? want : 1) : NULL;
        if (sd->spins)
            get(b, sd->spins, want);
        if (b->bad || sd->has != 1 || !sd->x || nx != n || !sd->spins) {
            pk_connect_found_free(f);
            return -1;
        }
    }
    return 0;
}

static int cworker(pk_connect_job *job, pk_err *err)
{
    wbuf b = {NULL, 0, 0, 0};
    int rc = PK_OK;
    while (rc == PK_OK) {
        int arrived = 0;
        MPI_Iprobe(0, TAG_CTASK, MPI_COMM_WORLD, &arrived, MPI_STATUS_IGNORE);
        if (!arrived) {
            struct timespec ts = {0, 1000000}; /* poll: an idle rank leaves its core */
            nanosleep(&ts, NULL);
            continue;
        }
        int64_t item = -1;
        if (MPI_Recv(&item, 1, MPI_INT64_T, 0, TAG_CTASK, MPI_COMM_WORLD, MPI_STATUS_IGNORE) !=
            MPI_SUCCESS) {
            rc = pk_err_set(err, PK_EIO, "worker: cannot receive a task from rank 0");
            break;
        }
        if (item < 0)
            break;
        if ((uint64_t)item >= pk_connect_job_n_items(job)) {
            rc = pk_err_set(err, PK_EIO, "worker: task for item %lld of %zu", (long long)item,
                            pk_connect_job_n_items(job));
            break;
        }
        pk_connect_found f;
        rc = pk_connect_job_search(job, (size_t)item, &f, err);
        if (rc != PK_OK)
            break;
        b.len = 0;
        cpack(&b, job, item, &f);
        pk_connect_found_free(&f);
        if (b.oom)
            rc = pk_err_set(err, PK_ENOMEM, "worker: out of memory packing a result");
        else if (MPI_Send(b.p, (int)b.len, MPI_BYTE, 0, TAG_CRESULT, MPI_COMM_WORLD) != MPI_SUCCESS)
            rc = pk_err_set(err, PK_EIO, "worker: cannot send a result to rank 0");
    }
    free(b.p);
    return rc;
}

static int cwriter(const pk_dist_info *info, pk_connect_job *job, const size_t *pending,
                   size_t n_pending, pk_connect_progress cb, void *ctx, pk_err *err)
{
    int n_workers = info->size - 1, rc = PK_OK, failed = 0;
    pk_connect_found *slots = calloc(n_pending + 1, sizeof *slots);
    char *ready = calloc(n_pending + 1, 1);
    int *busy = calloc((size_t)info->size, sizeof *busy);
    unsigned char *msg = NULL;
    size_t msg_cap = 0;
    if (!slots || !ready || !busy) {
        rc = pk_err_set(err, PK_ENOMEM, "out of memory for the search queue");
        failed = 1;
    }
    size_t window = commit_window((size_t)n_workers), next = 0, commit = 0, outstanding = 0;
    while (1) {
        for (int w = 1; w < info->size && !failed; w++)
            if (!busy[w] && next < n_pending && next < commit + window) {
                int64_t item = (int64_t)pending[next];
                MPI_Send(&item, 1, MPI_INT64_T, w, TAG_CTASK, MPI_COMM_WORLD);
                busy[w] = 1;
                next++;
                outstanding++;
            }
        while (!failed && commit < n_pending && ready[commit]) {
            int crc = pk_connect_job_commit(job, pending[commit], &slots[commit], cb, ctx, err);
            pk_connect_found_free(&slots[commit]);
            if (crc != PK_OK) {
                rc = crc;
                failed = 1;
                break;
            }
            commit++;
        }
        if (outstanding == 0 && (failed || commit >= n_pending))
            break;
        if (outstanding == 0)
            continue;
        int count = 0, source = 0;
        if (recv_result(info, TAG_CRESULT, &msg, &msg_cap, &count, &source, err) != PK_OK) {
            rc = PK_ENOMEM;
            break;
        }
        outstanding--;
        busy[source] = 0;
        if (failed)
            continue;
        rbuf b = {msg, (size_t)count, 0, 0};
        int64_t item = get_i64(&b);
        /* the slot of that item: its place in the pending list (handed out in order) */
        size_t k = commit;
        while (k < next && (int64_t)pending[k] != item)
            k++;
        if (b.bad || k >= next || ready[k] || cunpack(&b, job, pending[k], &slots[k]) != 0) {
            rc = pk_err_set(err, PK_EIO, "rank %d sent a damaged result", source);
            failed = 1;
            continue;
        }
        ready[k] = 1;
    }
    for (int w = 1; w < info->size; w++) {
        int64_t stop = -1;
        MPI_Send(&stop, 1, MPI_INT64_T, w, TAG_CTASK, MPI_COMM_WORLD);
    }
    for (size_t k = 0; slots && k < n_pending; k++)
        pk_connect_found_free(&slots[k]);
    free(slots);
    free(ready);
    free(busy);
    free(msg);
    return rc;
}

#endif /* PUCKER_MPI */

#ifdef PUCKER_MPI
static int connect_pass(const pk_dist_info *info, const char *path, const pk_connect_opts *o,
                        pk_connect_progress cb, void *ctx, pk_connect_stats *st, int *all_failed,
                        pk_err *err);
#endif

int pk_dist_connect_run(const pk_dist_info *info, const char *path, const pk_connect_opts *o,
                        pk_connect_progress cb, void *ctx, pk_connect_stats *stats, pk_err *err)
{
    if (!info || !info->active || info->size <= 1)
        return pk_connect_run(path, o, cb, ctx, stats, err);
#ifdef PUCKER_MPI
    if (stats)
        memset(stats, 0, sizeof *stats);
    double t0 = MPI_Wtime();
    pk_connect_stats tot = {0};
    pk_connect_opts cur = *o;
    int rc = PK_OK;
    /* passes as pk_connect_run makes them (follow_new): every rank reads the catalog anew for
       each, so the minima the pass before added are known everywhere */
    for (int first = 1;; first = 0) {
        pk_connect_stats pass = {0};
        int all_failed = 0;
        rc = connect_pass(info, path, &cur, cb, ctx, &pass, &all_failed, err);
        /* a failed worker: the caller ends the job (rank 0 may wait for its result); a catalog
           some rank could not read: every rank failed and returns */
        if (rc != PK_OK && (info->rank != 0 || all_failed))
            break;
        int more = 0;
        if (info->rank == 0) {
            pk_connect_passes_add(&tot, &pass, first);
            more = rc == PK_OK && pk_connect_passes_next(o, &tot, &pass, &cur);
        }
        more = pk_dist_agree(info, more);
        if (!more)
            break;
        cur.rerun_failures = 0; /* the workers' copy (only rank 0 counts the searches) */
    }
    tot.seconds = MPI_Wtime() - t0;
    if (stats && info->rank == 0)
        *stats = tot;
    return rc;
#else
    (void)cb;
    (void)ctx;
    (void)path;
    (void)o;
    (void)stats;
    return pk_err_set(err, PK_EINVAL, "pucker was built without MPI (make MPI=0)");
#endif
}

#ifdef PUCKER_MPI
/* One pass of pk_dist_connect_run; the pass's counts in *st on rank 0; *all_failed when a rank
 * could not read the catalog (then every rank returns an error). */
static int connect_pass(const pk_dist_info *info, const char *path, const pk_connect_opts *o,
                        pk_connect_progress cb, void *ctx, pk_connect_stats *st, int *all_failed,
                        pk_err *err)
{
    /* every rank reads the catalog; then (all have read it) rank 0 opens the network */
    pk_connect_job *job = pk_connect_job_create(path, o, err);
    int bad = job == NULL, any_bad = 0;
    MPI_Allreduce(&bad, &any_bad, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
    *all_failed = any_bad;
    int rc = PK_OK;
    const size_t *pending = NULL;
    size_t n_pending = 0;
    if (any_bad)
        rc = bad ? (err && err->code ? err->code : PK_ENOMEM)
                 : pk_err_set(err, PK_EIO, "another rank could not read the catalog");
    else if (info->rank == 0)
        rc = pk_connect_job_open(job, &pending, &n_pending, err);
    int failed0 = pk_dist_agree(info, any_bad ? 1 : rc != PK_OK);
    /* rank 0 could not open the network: it reports why (bad input: exit 2); the others stop */
    int idle = !any_bad && failed0 && info->rank != 0;
    /* OpenBLAS on one thread, as pk_connect_run sets it: the same bits on every rank */
    if (rc == PK_OK && !idle) {
        int blas_before = pk_blas_threads_set(1);
        rc = info->rank == 0 ? cwriter(info, job, pending, n_pending, cb, ctx, err)
                             : cworker(job, err);
        pk_blas_threads_set(blas_before);
    }
    if (job && info->rank == 0)
        *st = pk_connect_job_stats(job);
    pk_connect_job_destroy(job);
    return rc;
}
#endif
