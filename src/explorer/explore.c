/* The explorer: (item, method) runs spread over threads. A worker builds the item's model, lays
 * the pattern, relaxes, optionally Newton-polishes, measures, classifies the final pattern and
 * proves the minimum with the Hessian; results are committed to the catalog strictly in run
 * order (a worker may run ahead of the oldest uncommitted run by at most a small window), so the
 * catalog is the same for any thread count and a killed run loses at most that window. */
#include "pucker/explore.h"

#include "explorer/explore_internal.h"

#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pucker/observe.h"
#include "pucker/precond.h"
#include "pucker/supercell.h"
#include "util/threads_internal.h"

/* The relaxers a pattern can be run with, in the order each pattern's runs are made. */
#define PK_EXPLORE_N_METHODS 3
static const struct {
    int bit;
    pk_method method;
} explore_methods[PK_EXPLORE_N_METHODS] = {
    {PK_EXPLORE_FIRE, PK_METHOD_FIRE},
    {PK_EXPLORE_LBFGS, PK_METHOD_LBFGS},
    {PK_EXPLORE_PLBFGS, PK_METHOD_PLBFGS},
};

pk_explore_opts pk_explore_opts_default(void)
{
    pk_explore_opts o;
    memset(&o, 0, sizeof o);
    PK_ARRAY_RUN_DEFAULTS(o);
    o.methods = PK_EXPLORE_FIRE | PK_EXPLORE_LBFGS;
    o.check_hessian = 1;
    return o;
}

pk_catalog_params pk_explore_array_params(const char *run_kind, pk_lattice_kind lattice,
                                          long array_n, long array_m, const pk_params *params,
                                          const pk_relax_opts *relax, double dz, unsigned long seed,
                                          pk_omega0_conv omega0)
{
    pk_catalog_params p = pk_catalog_params_default();
    snprintf(p.run_kind, sizeof p.run_kind, "%s", run_kind);
    p.lattice = lattice;
    p.imp_kind = PK_IMP_ARRAY;
    p.array_n = array_n;
    p.array_m = array_m;
    p.eps = params->eps;
    p.k = params->k;
    p.kappa_tilde = params->kappa_tilde;
    p.gamma = pk_gamma_of(lattice, params->eps, params->k, params->kappa_tilde, omega0);
    p.omega0 = omega0;
    p.grad_tol = relax->grad_tol;
    p.max_evals = relax->max_evals;
    p.dz = dz;
    p.seed = seed;
    return p;
}

pk_catalog_params pk_explore_catalog_params(const pk_explore_opts *o, const char *run_kind,
                                            const char *settings, pk_omega0_conv omega0)
{
    pk_catalog_params p = pk_explore_array_params(run_kind, o->lattice, o->array_n, o->array_m,
                                                  &o->params, &o->relax, o->dz, o->seed, omega0);
    /* the selected methods in run order, comma-separated ("fire,lbfgs" for the default) */
    size_t len = 0;
    p.methods[0] = '\0';
    for (int k = 0; k < PK_EXPLORE_N_METHODS; k++)
        if (o->methods & explore_methods[k].bit) {
            int w = snprintf(p.methods + len, sizeof p.methods - len, "%s%s", len ? "," : "",
                             pk_method_name(explore_methods[k].method));
            len += w > 0 ? (size_t)w : 0;
        }
    snprintf(p.settings, sizeof p.settings, "%s%shessian=%d polish=%d", settings ? settings : "",
             settings && *settings ? " " : "", o->check_hessian, o->polish);
    if (o->methods & PK_EXPLORE_PLBFGS) {
        /* plbfgs runs with the preconditioner's defaults: recorded, so that a resume with
           other defaults is refused as a different campaign */
        pk_precond_opts po = pk_precond_opts_default();
        size_t used = strlen(p.settings);
        snprintf(p.settings + used, sizeof p.settings - used,
                 " plbfgs_m=%d plbfgs_max_step=%.17g precond=%s precond_shift=%.17g"
                 " precond_solver=%s",
                 o->relax.plbfgs_storage, o->relax.plbfgs_max_step, pk_precond_kind_name(po.kind),
                 po.shift, pk_precond_solver_name(po.solver));
    }
    return p;
}

/* -- shards -- */

int pk_explore_parse_shard(const char *text, long *index, long *count, pk_err *err)
{
    char *end = NULL;
    if (!text || !*text)
        return pk_err_set(err, PK_EINVAL, "--shard wants i/n (got nothing)");
    errno = 0;
    long i = strtol(text, &end, 10);
    long n = -1;
    if (errno == 0 && end != text && *end == '/' && end[1] >= '0' && end[1] <= '9') {
        const char *t = end + 1;
        n = strtol(t, &end, 10);
        if (errno != 0 || *end != '\0')
            n = -1;
    }
    if (n < 0)
        return pk_err_set(err, PK_EINVAL, "--shard wants i/n, e.g. 3/8 (got '%.60s')", text);
    if (!(n >= 1 && n <= 1000000 && i >= 1 && i <= n))
        return pk_err_set(err, PK_EINVAL,
                          "--shard %.60s is out of range: it wants 1 <= i <= n <= 1000000", text);
    *index = i - 1;
    *count = n;
    return PK_OK;
}

int pk_explore_shard_range(size_t n_items, long index, long count, size_t *first, size_t *n,
                           pk_err *err)
{
    if (count == 0 && index == 0) {
        *first = 0;
        *n = n_items;
        return PK_OK;
    }
    if (!(count >= 1 && count <= 1000000 && index >= 0 && index < count))
        return pk_err_set(err, PK_EINVAL, "shard %ld of %ld out of range (0 <= index < count)",
                          index, count);
    /* n_items * index fits: n_items < 2^43 for any list in memory, count <= 10^6 < 2^20 */
    unsigned long long a = (unsigned long long)n_items * (unsigned long long)index /
                           (unsigned long long)count,
                       b = (unsigned long long)n_items * (unsigned long long)(index + 1) /
                           (unsigned long long)count;
    *first = (size_t)a;
    *n = (size_t)(b - a);
    return PK_OK;
}

static uint64_t fnv1a(uint64_t h, const void *p, size_t n)
{
    const unsigned char *b = p;
    for (size_t i = 0; i < n; i++) {
        h ^= b[i];
        h *= 1099511628211ULL; /* the 64-bit FNV prime */
    }
    return h;
}

void pk_explore_campaign_id(const pk_work_item *items, size_t n_items, char *id, size_t cap)
{
    uint64_t h = 14695981039346656037ULL; /* the 64-bit FNV offset basis */
    unsigned long long n = n_items;
    h = fnv1a(h, &n, sizeof n);
    for (size_t i = 0; i < n_items; i++) {
        long long c[4] = {items[i].cell.a11, items[i].cell.a12, items[i].cell.a21,
                          items[i].cell.a22};
        h = fnv1a(h, c, sizeof c);
        h = fnv1a(h, items[i].key, strnlen(items[i].key, sizeof items[i].key));
        h = fnv1a(h, "", 1);
    }
    if (cap > 0)
        snprintf(id, cap, "%016llx", (unsigned long long)h);
}

int pk_explore_set_shard(pk_catalog_params *p, const pk_explore_opts *o, const pk_work_item *items,
                         size_t n_items, pk_err *err)
{
    size_t first, n;
    if (o->shard_count == 0 && o->shard_index == 0)
        return PK_OK;
    int rc = pk_explore_shard_range(n_items, o->shard_index, o->shard_count, &first, &n, err);
    if (rc != PK_OK)
        return rc;
    p->shard_index = o->shard_index;
    p->shard_count = o->shard_count;
    pk_explore_campaign_id(items, n_items, p->campaign, sizeof p->campaign);
    return PK_OK;
}

/* -- one run -- */

void pk_explore_result_free(run_result *r)
{
    pk_model_destroy(r->model);
    free(r->initial);
    free(r->final);
    free(r->final_key);
    free(r->start_key);
    free(r->x);
    free(r->heights);
    free(r->imp_stretch);
    free(r->imp_bend);
    memset(r, 0, sizeof *r);
}

/* The item's model; a cell too thin for the mesh (dense arrays) is replaced by its k-fold
 * multiple, on which the pattern's key is laid the same way. */
pk_model *pk_explore_item_model(const pk_explore_opts *o, const pk_work_item *it, pk_err *err)
{
    pk_impurities imp = {PK_IMP_ARRAY, o->array_n, o->array_m, 0, NULL};
    pk_model *m = NULL;
    for (long k = 1; k <= 3 && !m; k++) {
        pk_cell c = {k * it->cell.a11, k * it->cell.a12, k * it->cell.a21, k * it->cell.a22};
        m = pk_model_create(o->lattice, &c, &imp, &o->params, err);
        if (!m && !(err && strstr(err->msg, "too small")))
            break;
    }
    return m;
}

void pk_explore_run_one(const pk_explore_opts *o, const pk_work_item *it, pk_method method,
                        run_result *r)
{
    pk_err err = {0, ""};
    pk_hessian *h = NULL;
    pk_ws_cells *ws = NULL;
    signed char *s0 = NULL, *s1 = NULL;
    r->rec = pk_catalog_record_default();
    r->rec.method = method;
    r->start_key = strdup(it->key);
    r->model = pk_explore_item_model(o, it, &err);
    if (!r->start_key || !r->model) {
        snprintf(r->message, sizeof r->message, "%.100s: %.140s", it->key,
                 r->start_key ? err.msg : "out of memory");
        return;
    }
    const pk_model *m = r->model;
    size_t ni = pk_model_n_impurities(m), n = pk_model_n_dof(m);
    r->initial = malloc(ni + 1);
    r->final = malloc(ni + 1);
    r->final_key = malloc(pk_pattern_key_cap(ni));
    r->x = malloc(n * sizeof *r->x);
    r->heights = malloc((ni + 1) * sizeof(double));
    r->imp_stretch = malloc((ni + 1) * sizeof(double));
    r->imp_bend = malloc((ni + 1) * sizeof(double));
    s0 = malloc(ni + 1);
    s1 = malloc(ni + 1);
    if (!r->initial || !r->final || !r->final_key || !r->x || !r->heights || !r->imp_stretch ||
        !r->imp_bend || !s0 || !s1) {
        snprintf(r->message, sizeof r->message, "out of memory");
        goto done;
    }
    r->has_record = 1;
    r->rec.start_key = r->start_key;
    r->rec.initial_pattern = r->initial;
    r->rec.seed = o->seed;
    if (pk_spins_parse(m, it->key, s0, &err) != PK_OK) {
        memset(r->initial, '0', ni); /* the pattern could not be laid: an error record */
        r->initial[ni] = '\0';
        r->rec.status = PK_REC_ERROR;
        snprintf(r->message, sizeof r->message, "%s", err.msg);
        r->rec.message = r->message;
        goto done;
    }
    pk_spins_format(s0, ni, r->initial);
    pk_model_reference_state(m, r->x);
    pk_spins_apply(m, s0, o->dz, r->x);
    pk_relax_opts ro = o->relax;
    ro.method = method;
    ro.flat = 0;
    /* plbfgs builds its preconditioner (the flat sheet of this item's cell, default options) */
    int relax_rc = method == PK_METHOD_PLBFGS
                       ? pk_relax_precond(m, r->x, &ro, NULL, &r->rec.relax, &err)
                       : pk_relax(m, r->x, &ro, &r->rec.relax, &err);
    if (relax_rc != PK_OK) {
        r->rec.status = PK_REC_ERROR;
        snprintf(r->message, sizeof r->message, "%s", err.msg);
        r->rec.message = r->message;
        goto done;
    }
    r->rec.x = r->x;
    if (r->rec.relax.stop == PK_STOP_NONFINITE || r->rec.relax.stop != PK_STOP_CONVERGED) {
        r->rec.status =
            r->rec.relax.stop == PK_STOP_NONFINITE ? PK_REC_NONFINITE : PK_REC_NOT_CONVERGED;
        snprintf(r->message, sizeof r->message, "%s after %ld evaluations, max |grad| %.3g",
                 pk_stop_name(r->rec.relax.stop), r->rec.relax.evaluations, r->rec.relax.max_grad);
        r->rec.message = r->message;
        goto done;
    }
    if (o->check_hessian || o->polish) {
        h = pk_hessian_create(m, &err);
        if (!h) {
            r->rec.status = PK_REC_HESSIAN_FAILED;
            snprintf(r->message, sizeof r->message, "%s", err.msg);
            r->rec.message = r->message;
            goto done;
        }
    }
    if (o->polish) {
        pk_newton_opts no = pk_newton_opts_default();
        pk_newton_result nr;
        if (pk_hessian_newton(h, r->x, &no, &nr, &err) == PK_OK && nr.converged) {
            r->rec.relax.energy = nr.energy;
            r->rec.relax.parts = nr.parts;
            r->rec.relax.max_grad = nr.max_grad;
            r->rec.relax.max_grad_nodes = nr.max_grad_nodes;
            r->rec.relax.max_grad_cell = nr.max_grad_cell;
            r->rec.relax.evaluations += nr.evaluations;
        }
    }
    ws = pk_ws_cells_create(m, &err);
    if (!ws || pk_observe(m, ws, r->x, &r->rec.obs, r->heights, r->imp_stretch, r->imp_bend,
                          &err) != PK_OK) {
        r->rec.status = PK_REC_ERROR;
        snprintf(r->message, sizeof r->message, "%s", err.msg);
        r->rec.message = r->message;
        goto done;
    }
    r->rec.heights = r->heights;
    r->rec.imp_stretch = r->imp_stretch;
    r->rec.imp_bend = r->imp_bend;
    pk_classify_result cr;
    if (pk_spins_classify(m, r->heights, s0, &o->classify, s1, NULL, r->final_key,
                          pk_pattern_key_cap(ni), &cr, &err) != PK_OK) {
        r->rec.status = PK_REC_ERROR;
        snprintf(r->message, sizeof r->message, "%s", err.msg);
        r->rec.message = r->message;
        goto done;
    }
    pk_spins_format(s1, ni, r->final);
    r->rec.final_pattern = r->final;
    r->rec.final_key = r->final_key;
    r->flipped = !cr.same_pattern;
    if (o->check_hessian) {
        pk_hessian_opts ho = pk_hessian_opts_default();
        pk_hessian_result hr;
        if (pk_hessian_check(h, r->x, &ho, &hr, NULL, NULL, &err) != PK_OK) {
            r->rec.status = PK_REC_HESSIAN_FAILED;
            snprintf(r->message, sizeof r->message, "%s", err.msg);
            r->rec.message = r->message;
            goto done;
        }
        r->rec.is_minimum = hr.is_minimum;
        r->rec.n_negative = hr.index;
        r->rec.lowest_eigenvalue = hr.n_eigen > 0 ? hr.eigen[0] : NAN;
        /* a proven minimum near gamma_c: heights its gradient can leave are flat (spins.h) */
        pk_classify_opts co = o->classify;
        co.resid_height = hr.is_minimum && hr.n_eigen > 0
                              ? pk_spins_resid_height(r->rec.relax.max_grad, hr.eigen[0])
                              : 0.0;
        if (co.resid_height > cr.threshold &&
            pk_spins_classify(m, r->heights, s0, &co, s1, NULL, r->final_key,
                              pk_pattern_key_cap(ni), &cr, &err) == PK_OK) {
            pk_spins_format(s1, ni, r->final);
            r->flipped = !cr.same_pattern;
        }
    }
    r->rec.status = PK_REC_OK;
done:
    pk_ws_cells_destroy(ws);
    pk_hessian_destroy(h);
    free(s0);
    free(s1);
}

/* -- committing -- */

int pk_explore_commit(const pk_explore_opts *o, const pk_work_item *it, run_result *r,
                      pk_catalog *cat, pk_explore_stats *st, size_t i, size_t n_runs, pk_err *e)
{
    char what[640];
    if (r->has_record) {
        pk_catalog_added added;
        if (pk_catalog_append(cat, r->model, &r->rec, &added, e) != PK_OK)
            return e->code ? e->code : PK_EIO;
        st->n_done++;
        if (r->rec.status != PK_REC_OK)
            st->n_failed++;
        else {
            st->n_flipped += (size_t)r->flipped;
            st->n_not_minimum += (size_t)(r->rec.is_minimum == 0);
        }
        st->n_disagree += (size_t)added.disagrees;
        snprintf(what, sizeof what, "%s %s %s: %s%s%s", it->name[0] ? it->name : it->key,
                 pk_method_name(r->rec.method), pk_rec_status_name(r->rec.status),
                 r->rec.status == PK_REC_OK ? (r->flipped ? "flipped to " : "kept ")
                                            : (r->rec.message ? r->rec.message : ""),
                 r->rec.status == PK_REC_OK ? r->final : "",
                 r->rec.status == PK_REC_OK && r->rec.is_minimum == 0 ? " (not a minimum)" : "");
    } else {
        st->n_failed++;
        snprintf(what, sizeof what, "%.255s: not run: %.255s", it->key, r->message);
    }
    pk_explore_result_free(r);
    if (o->progress)
        o->progress(i + 1, n_runs, what, o->progress_data);
    return PK_OK;
}

/* -- the run list -- */

int pk_explore_check_opts(const pk_explore_opts *o, pk_err *err)
{
    if (o->n_threads < 1 || o->n_threads > 64)
        return pk_err_set(err, PK_EINVAL, "thread count must be 1..64 (got %d)", o->n_threads);
    if (!(o->methods & (PK_EXPLORE_FIRE | PK_EXPLORE_LBFGS | PK_EXPLORE_PLBFGS)))
        return pk_err_set(err, PK_EINVAL, "no relaxation method selected");
    if (o->methods & ~(PK_EXPLORE_FIRE | PK_EXPLORE_LBFGS | PK_EXPLORE_PLBFGS))
        return pk_err_set(err, PK_EINVAL, "unknown relaxation method bits 0x%x",
                          (unsigned)o->methods);
    if (pk_relax_opts_check(&o->relax, err) != PK_OK || pk_params_check(&o->params, err) != PK_OK)
        return PK_EINVAL;
    return PK_OK;
}

int pk_explore_run_list(const pk_explore_opts *o, size_t n_items, pk_catalog *cat,
                        const pk_work_item *items, size_t **run_item, pk_method **run_method,
                        size_t *n_runs, pk_explore_stats *st, pk_err *err)
{
    size_t first;
    if (pk_explore_shard_range(n_items, o->shard_index, o->shard_count, &first, &n_items, err) !=
        PK_OK)
        return PK_EINVAL;
    size_t cap = PK_EXPLORE_N_METHODS * n_items + 1;
    *run_item = malloc(cap * sizeof **run_item);
    *run_method = malloc(cap * sizeof **run_method);
    if (!*run_item || !*run_method) {
        free(*run_item);
        free(*run_method);
        *run_item = NULL;
        *run_method = NULL;
        return pk_err_set(err, PK_ENOMEM, "out of memory for the run queue");
    }
    *n_runs = 0;
    for (size_t i = first; i < first + n_items; i++)
        for (int k = 0; k < PK_EXPLORE_N_METHODS; k++) {
            pk_method meth = explore_methods[k].method;
            if (!(o->methods & explore_methods[k].bit))
                continue;
            st->n_runs++;
            if (o->resume && cat && pk_catalog_has(cat, items[i].key, meth)) {
                st->n_skipped++;
                continue;
            }
            (*run_item)[*n_runs] = i;
            (*run_method)[*n_runs] = meth;
            (*n_runs)++;
        }
    return PK_OK;
}

/* -- the run queue -- */

/* Workers take runs in order and fill their slots outside the lock. Finished slots are
 * committed strictly in run order by one worker at a time (the committer, q->committing set),
 * which takes the slot out under the lock and appends and reports it with the lock released:
 * the catalog's fsync and the progress callback never hold up the other workers. */
typedef struct {
    const pk_explore_opts *o;
    const pk_work_item *items;
    const size_t *run_item;
    const pk_method *run_method;
    size_t n_runs, next, commit, window;
    run_result *slots; /* n_runs */
    pk_catalog *cat;
    pk_explore_stats *st; /* written by the committer only */
    int abort, committing;
    pk_err err;
    pthread_mutex_t lock;
    pthread_cond_t cond;
} queue;

/* Append finished run i to the catalog, count it and report it. Called by the committer without
 * the lock: slot i is finished and no other thread touches it. Returns PK_OK or the error. */
static int commit_one(queue *q, size_t i, pk_err *e)
{
    return pk_explore_commit(q->o, &q->items[q->run_item[i]], &q->slots[i], q->cat, q->st, i,
                             q->n_runs, e);
}

/* Called with the lock held after a slot became ready: unless another worker is committing,
 * commit every ready slot in order, releasing the lock around each. Returns with the lock held. */
static void commit_ready(queue *q)
{
    if (q->committing)
        return; /* the committer will see this slot: it re-checks under the lock */
    q->committing = 1;
    while (q->commit < q->n_runs && q->slots[q->commit].ready && !q->abort) {
        size_t i = q->commit;
        pthread_mutex_unlock(&q->lock);
        pk_err e = {0, ""};
        int rc = commit_one(q, i, &e);
        pthread_mutex_lock(&q->lock);
        if (rc != PK_OK) {
            q->abort = 1;
            q->err = e;
            break;
        }
        q->commit++;
        pthread_cond_broadcast(&q->cond); /* room in the window */
    }
    q->committing = 0;
}

static void *worker(void *arg)
{
    queue *q = arg;
    pthread_mutex_lock(&q->lock);
    while (1) {
        while (!q->abort && q->next < q->n_runs && q->next >= q->commit + q->window)
            pthread_cond_wait(&q->cond, &q->lock);
        if (q->abort || q->next >= q->n_runs)
            break;
        size_t i = q->next++;
        pthread_mutex_unlock(&q->lock);
        /* slot i is this worker's alone until it is marked ready (under the lock) */
        pk_explore_run_one(q->o, &q->items[q->run_item[i]], q->run_method[i], &q->slots[i]);
        pthread_mutex_lock(&q->lock);
        q->slots[i].ready = 1;
        commit_ready(q);
        pthread_cond_broadcast(&q->cond);
    }
    pthread_mutex_unlock(&q->lock);
    return NULL;
}

int pk_explore_run(const pk_explore_opts *o, const pk_work_item *items, size_t n_items,
                   pk_catalog *cat, pk_explore_stats *stats, pk_err *err)
{
    pk_explore_stats st_local;
    pk_explore_stats *st = stats ? stats : &st_local;
    memset(st, 0, sizeof *st);
    if (pk_explore_check_opts(o, err) != PK_OK)
        return PK_EINVAL;
    size_t *run_item = NULL, n_runs = 0;
    pk_method *run_method = NULL;
    int rc = pk_explore_run_list(o, n_items, cat, items, &run_item, &run_method, &n_runs, st, err);
    if (rc != PK_OK)
        return rc;
    run_result *slots = calloc(n_runs + 1, sizeof *slots);
    if (!slots) {
        free(run_item);
        free(run_method);
        return pk_err_set(err, PK_ENOMEM, "out of memory for the run queue");
    }
    queue q = {.o = o,
               .items = items,
               .run_item = run_item,
               .run_method = run_method,
               .n_runs = n_runs,
               .window = 2 * (size_t)o->n_threads,
               .slots = slots,
               .cat = cat,
               .st = st};
    pthread_mutex_init(&q.lock, NULL);
    pthread_cond_init(&q.cond, NULL);
    /* OpenBLAS (under CHOLMOD) runs its own threads; with one relaxation per worker they would
     * oversubscribe the cores (measured: 1.26x throughput from 2 threads instead of 1.86x). The
     * caller's count is restored after the run. */
    int blas0 = o->n_threads > 1 ? pk_blas_threads_set(1) : 0;
    pthread_t th[64];
    int started = 0;
    for (int t = 1; t < o->n_threads; t++)
        if (pthread_create(&th[started], NULL, worker, &q) == 0)
            started++;
    worker(&q);
    for (int t = 0; t < started; t++)
        pthread_join(th[t], NULL);
    if (o->n_threads > 1)
        pk_blas_threads_set(blas0);
    pthread_mutex_destroy(&q.lock);
    pthread_cond_destroy(&q.cond);
    for (size_t i = 0; i < n_runs; i++)
        pk_explore_result_free(&slots[i]);
    free(slots);
    free(run_item);
    free(run_method);
    if (q.abort) {
        if (err)
            *err = q.err;
        return q.err.code ? q.err.code : PK_EIO;
    }
    return PK_OK;
}
