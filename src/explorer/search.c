/* Basin hopping in spin space on one periodic cell of an impurity array (issue 16, item 3; the
 * Monte-Carlo-minimisation of Li & Scheraga and Wales & Doye's basin hopping, with the moves in
 * the space of Ising patterns of paper Sec. IV.A): proposals from the current pattern, each
 * relaxed from the flat sheet with the impurities displaced by s*dz (the explorer's initial
 * state, so the minima are those `enumerate` finds), proved with the Hessian and appended to the
 * catalog; Metropolis acceptance on the relaxed cell energy; a cluster expansion (cluster.h)
 * refitted to the minima found proposes states of its own. docs/ground-state.md. */
#include "pucker/search.h"

#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "explorer/explore_internal.h"
#include "explorer/search_internal.h"
#include "pucker/ising.h"
#include "util/threads_internal.h"
#include "util/util_internal.h"

pk_search_opts pk_search_opts_default(void)
{
    pk_search_opts o;
    memset(&o, 0, sizeof o);
    PK_ARRAY_RUN_DEFAULTS(o);
    o.relax.method = PK_METHOD_FIRE;
    o.budget = 200;
    o.temperature = 1e-4;
    o.batch = 2;
    o.use_model = 1;
    o.model_spec = (pk_cluster_spec){4.0, 2.0};
    o.model_fourier = pk_cluster_fourier_opts_default();
    o.model_min = 12;
    o.refit_every = 8;
    o.model_top = 4;
    return o;
}

/* The model of the cell (NULL with err set); the caller destroys it. */
static pk_model *cell_model(const pk_search_opts *o, pk_err *err)
{
    pk_impurities imp = {PK_IMP_ARRAY, o->array_n, o->array_m, 0, NULL};
    return pk_model_create(o->lattice, &o->cell, &imp, &o->params, err);
}

int pk_search_opts_check(const pk_search_opts *o, pk_err *err)
{
    if (o->budget < 1)
        return pk_err_set(err, PK_EINVAL, "search budget must be at least 1 relaxation (got 0)");
    if (o->batch < 1 || o->batch > 64)
        return pk_err_set(err, PK_EINVAL, "search batch must be 1..64 proposals (got %zu)",
                          o->batch);
    if (o->n_threads < 1 || o->n_threads > 64)
        return pk_err_set(err, PK_EINVAL, "thread count must be 1..64 (got %d)", o->n_threads);
    if (!(o->temperature >= 0.0) || !isfinite(o->temperature))
        return pk_err_set(err, PK_EINVAL, "search temperature must be finite and >= 0 (got %g)",
                          o->temperature);
    if (!(o->dz != 0.0) || !isfinite(o->dz))
        return pk_err_set(err, PK_EINVAL, "dz must be finite and not 0 (got %g)", o->dz);
    if (o->refit_every < 1)
        return pk_err_set(err, PK_EINVAL, "refit interval must be at least 1 minimum (got 0)");
    if (o->model_fourier.enabled &&
        (o->model_fourier.n < 0 || o->model_fourier.n > PK_CLUSTER_MAX_FOURIER_N))
        return pk_err_set(err, PK_EINVAL, "fourier truncation of the model must be 0..%d (got %d)",
                          PK_CLUSTER_MAX_FOURIER_N, o->model_fourier.n);
    if (o->model_fourier.enabled &&
        (!(o->model_fourier.gamma >= 0.0) || !isfinite(o->model_fourier.gamma)))
        return pk_err_set(err, PK_EINVAL,
                          "gamma of the model's fourier term must be finite and >= 0 (0: the "
                          "search's own; got %g)",
                          o->model_fourier.gamma);
    if (pk_relax_opts_check(&o->relax, err) != PK_OK || pk_params_check(&o->params, err) != PK_OK)
        return PK_EINVAL;
    pk_superlattice sl;
    pk_hnf h;
    if (pk_superlattice_init(o->lattice, o->array_n, o->array_m, &sl, err) != PK_OK)
        return PK_EINVAL;
    if (pk_superlattice_hnf_of_cell(&sl, &o->cell, &h, err) != PK_OK)
        return pk_err_set(err, PK_EINVAL,
                          "the search cell (%ld,%ld,%ld,%ld) is not a supercell of the (%ld,%ld) "
                          "array: %.120s",
                          o->cell.a11, o->cell.a12, o->cell.a21, o->cell.a22, o->array_n,
                          o->array_m, err ? err->msg : "");
    if (h.p * h.r < 2)
        return pk_err_set(err, PK_EINVAL,
                          "the search cell (%ld,%ld,%ld,%ld) holds %ld impurity: a search "
                          "needs at least 2",
                          o->cell.a11, o->cell.a12, o->cell.a21, o->cell.a22, h.p * h.r);
    return PK_OK;
}

/* The gamma of the model's fourier term: the option, or (0) the search's own in the linear
 * Omega0 convention. */
static double search_fourier_gamma(const pk_search_opts *o)
{
    return o->model_fourier.gamma > 0.0 ? o->model_fourier.gamma
                                        : pk_gamma_of(o->lattice, o->params.eps, o->params.k,
                                                      o->params.kappa_tilde, PK_OMEGA0_LINEAR);
}

pk_catalog_params pk_search_catalog_params(const pk_search_opts *o, pk_omega0_conv omega0)
{
    pk_catalog_params p = pk_explore_array_params("search", o->lattice, o->array_n, o->array_m,
                                                  &o->params, &o->relax, o->dz, o->seed, omega0);
    snprintf(p.methods, sizeof p.methods, "%s", pk_method_name(o->relax.method));
    snprintf(p.settings, sizeof p.settings,
             "cell=%ld,%ld,%ld,%ld T=%.9g batch=%zu model=%d pairs=%g quads=%g min=%zu "
             "refit=%zu top=%zu named=%d start=%.60s",
             o->cell.a11, o->cell.a12, o->cell.a21, o->cell.a22, o->temperature, o->batch,
             o->use_model, o->model_spec.pair_cutoff, o->model_spec.quad_cutoff, o->model_min,
             o->refit_every, o->model_top, o->named, o->start ? o->start : "random");
    if (o->model_fourier.enabled) { /* appended only then: older catalogs keep their settings */
        size_t len = strlen(p.settings);
        snprintf(p.settings + len, sizeof p.settings - len, " fourier=%d fourier_gamma=%.9g",
                 o->model_fourier.n, search_fourier_gamma(o));
    }
    return p;
}

/* A proposal kind's name, for messages (the P_* of search_internal.h). */
static const char *const kind_names[P_N_KINDS] = {"start", "named",    "flip",      "row",
                                                  "block", "model-mc", "model-top", "model-anneal"};

static void job_free(job *j)
{
    free(j->initial);
    free(j->final);
    free(j->final_key);
    free(j->x);
    free(j->heights);
    free(j->imp_stretch);
    free(j->imp_bend);
    free(j->s1);
    memset(j, 0, sizeof *j);
}

void pk_search_destroy(pk_search *s)
{
    if (!s)
        return;
    if (s->workers)
        for (int t = 0; t < s->o.n_threads; t++) {
            pk_relaxer_destroy(s->workers[t].relaxer);
            pk_hessian_destroy(s->workers[t].hessian);
            pk_ws_cells_destroy(s->workers[t].ws);
        }
    free(s->workers);
    for (size_t i = 0; i < s->n_outs; i++) {
        free(s->outs[i].final);
        free(s->outs[i].final_key);
    }
    free(s->outs);
    srch_map_free(&s->started);
    srch_map_free(&s->replay);
    srch_map_free(&s->minima_seen);
    for (size_t i = 0; i < s->n_min; i++)
        free(s->min_key[i]);
    free(s->min_key);
    free(s->min_e);
    free(s->min_e_found);
    free(s->min_train);
    pk_cluster_set_destroy(s->cs);
    free(s->terms);
    free(s->queue);
    free(s->queue_kind);
    free(s->cur);
    free(s->cur_key);
    free(s->best_pattern);
    free(s->best_key);
    free(s->start_text);
    pk_model_destroy(s->model);
    free(s);
}

pk_search *pk_search_create(const pk_search_opts *o, pk_catalog *cat, pk_err *err)
{
    if (pk_search_opts_check(o, err) != PK_OK)
        return NULL;
    pk_search *s = calloc(1, sizeof *s);
    if (!s)
        goto oom;
    s->o = *o;
    s->o.start = NULL;
    s->cat = cat;
    if (o->start && !(s->start_text = strdup(o->start)))
        goto oom;
    s->model = cell_model(o, err);
    if (!s->model)
        goto fail;
    if (pk_superlattice_of_model(s->model, &s->sl, &s->h, err) != PK_OK)
        goto fail;
    s->n = pk_model_n_impurities(s->model);
    s->key_cap = pk_pattern_key_cap(s->n);
    s->rng = (uint64_t)o->seed * 0x2545F4914F6CDD1DULL + 1; /* distinct streams per seed */
    s->cur = malloc(s->n + 1);
    s->cur_key = malloc(s->key_cap);
    s->best_pattern = calloc(s->n + 1, 1);
    s->best_key = calloc(s->key_cap, 1);
    s->workers = calloc((size_t)o->n_threads, sizeof *s->workers);
    if (!s->cur || !s->cur_key || !s->best_pattern || !s->best_key || !s->workers)
        goto oom;
    for (int t = 0; t < o->n_threads; t++) {
        worker *w = &s->workers[t];
        if (!(w->relaxer = pk_relaxer_create(s->model, &o->relax, err)) ||
            !(w->hessian = pk_hessian_create(s->model, err)) ||
            !(w->ws = pk_ws_cells_create(s->model, err)))
            goto fail;
    }
    if (o->use_model) {
        pk_cluster_fourier_opts fo = o->model_fourier;
        if (fo.enabled)
            fo.gamma = search_fourier_gamma(o);
        if (!(s->cs = pk_cluster_set_create_fourier(&s->sl, &o->model_spec, &fo, err)))
            goto fail;
    }
    if (s->start_text) {
        if (pk_spins_parse(s->model, s->start_text, s->cur, err) != PK_OK)
            goto fail;
        for (size_t i = 0; i < s->n; i++)
            if (s->cur[i] == 0) {
                pk_err_set(err, PK_EINVAL,
                           "start pattern '%.60s' has a flat impurity (%zu): a search starts "
                           "from +- signs",
                           s->start_text, i);
                goto fail;
            }
    } else
        for (size_t i = 0; i < s->n; i++)
            s->cur[i] = (rng_next(&s->rng) >> 63) ? 1 : -1;
    if (o->named) { /* the named states that fit the cell, in the table's order */
        signed char *sp = malloc(s->n + 1);
        if (!sp)
            goto oom;
        for (size_t i = 0; i < pk_spins_n_states(o->lattice); i++)
            if (pk_spins_state_fill(s->model, pk_spins_state(o->lattice, i), sp, NULL, NULL) ==
                    PK_OK &&
                srch_queue_push(s, sp, P_NAMED) != PK_OK) {
                free(sp);
                goto oom;
            }
        free(sp);
    }
    s->cur_key[0] = '\0';
    s->cur_e = INFINITY;
    s->st.model_cv_rmse = NAN;
    return s;
oom:
    pk_err_set(err, PK_ENOMEM, "out of memory creating a search");
fail:
    pk_search_destroy(s);
    return NULL;
}

/* -- relaxing -- */

/* Relax job j with worker w: the explorer's steps (explore.c) with objects made once. */
static void run_job(pk_search *s, worker *w, job *j)
{
    const pk_model *m = s->model;
    size_t ni = s->n, nd = pk_model_n_dof(m);
    pk_err err = {0, ""};
    j->rec = pk_catalog_record_default();
    j->rec.method = s->o.relax.method;
    j->rec.seed = s->o.seed;
    j->initial = malloc(ni + 1);
    j->final = malloc(ni + 1);
    j->final_key = malloc(s->key_cap);
    j->x = malloc(nd * sizeof *j->x);
    j->heights = malloc((ni + 1) * sizeof(double));
    j->imp_stretch = malloc((ni + 1) * sizeof(double));
    j->imp_bend = malloc((ni + 1) * sizeof(double));
    j->s1 = malloc(ni + 1);
    if (!j->initial || !j->final || !j->final_key || !j->x || !j->heights || !j->imp_stretch ||
        !j->imp_bend || !j->s1) {
        j->failed_setup = 1;
        return;
    }
    j->rec.start_key = j->start_key;
    j->rec.initial_pattern = j->initial;
    pk_spins_format(j->spins, ni, j->initial);
    pk_model_reference_state(m, j->x);
    pk_spins_apply(m, j->spins, s->o.dz, j->x);
    j->rec.x = j->x;
    if (pk_relaxer_run(w->relaxer, j->x, &j->rec.relax, &err) != PK_OK) {
        j->rec.status = PK_REC_ERROR;
        goto fail;
    }
    if (j->rec.relax.stop != PK_STOP_CONVERGED) {
        j->rec.status =
            j->rec.relax.stop == PK_STOP_NONFINITE ? PK_REC_NONFINITE : PK_REC_NOT_CONVERGED;
        snprintf(err.msg, sizeof err.msg, "%s after %ld evaluations, max |grad| %.3g",
                 pk_stop_name(j->rec.relax.stop), j->rec.relax.evaluations, j->rec.relax.max_grad);
        goto fail;
    }
    if (pk_observe(m, w->ws, j->x, &j->rec.obs, j->heights, j->imp_stretch, j->imp_bend, &err) !=
        PK_OK) {
        j->rec.status = PK_REC_ERROR;
        goto fail;
    }
    j->rec.heights = j->heights;
    j->rec.imp_stretch = j->imp_stretch;
    j->rec.imp_bend = j->imp_bend;
    pk_classify_result cr;
    if (pk_spins_classify(m, j->heights, j->spins, &s->o.classify, j->s1, NULL, j->final_key,
                          s->key_cap, &cr, &err) != PK_OK) {
        j->rec.status = PK_REC_ERROR;
        goto fail;
    }
    pk_hessian_opts ho = pk_hessian_opts_default();
    pk_hessian_result hr;
    if (pk_hessian_check(w->hessian, j->x, &ho, &hr, NULL, NULL, &err) != PK_OK) {
        j->rec.status = PK_REC_HESSIAN_FAILED;
        goto fail;
    }
    j->rec.is_minimum = hr.is_minimum;
    j->rec.n_negative = hr.index;
    j->rec.lowest_eigenvalue = hr.n_eigen > 0 ? hr.eigen[0] : NAN;
    /* a proven minimum near gamma_c: heights its gradient can leave are flat (spins.h) */
    pk_classify_opts co = s->o.classify;
    co.resid_height = hr.is_minimum && hr.n_eigen > 0
                          ? pk_spins_resid_height(j->rec.relax.max_grad, hr.eigen[0])
                          : 0.0;
    if (co.resid_height > cr.threshold)
        pk_spins_classify(m, j->heights, j->spins, &co, j->s1, NULL, j->final_key, s->key_cap, &cr,
                          &err);
    pk_spins_format(j->s1, ni, j->final);
    j->rec.final_pattern = j->final;
    j->rec.final_key = j->final_key;
    j->rec.status = PK_REC_OK;
    return;
fail:
    snprintf(j->message, sizeof j->message, "%s", err.msg);
    j->rec.message = j->message;
}

typedef struct {
    pk_search *s;
    job *jobs;
    size_t n_jobs;
    int t;
} thread_arg;

static void *thread_main(void *arg)
{
    thread_arg *a = arg;
    for (size_t i = (size_t)a->t; i < a->n_jobs; i += (size_t)a->s->o.n_threads)
        run_job(a->s, &a->s->workers[a->t], &a->jobs[i]);
    return NULL;
}

/* Relax jobs[0 .. n) on the workers; job i goes to worker i mod n_threads. */
static void run_jobs(pk_search *s, job *jobs, size_t n)
{
    if (n == 0)
        return;
    int nt = s->o.n_threads < (int)n ? s->o.n_threads : (int)n;
    nt = nt < 1 ? 1 : nt > 64 ? 64 : nt;
    pthread_t th[64];
    thread_arg args[64];
    int started[64] = {0};
    args[0] = (thread_arg){s, jobs, n, 0};
    for (int t = 1; t < nt; t++)
        args[t] = (thread_arg){s, jobs, n, t};
    for (int t = 1; t < nt; t++)
        started[t] = pthread_create(&th[t], NULL, thread_main, &args[t]) == 0;
    thread_main(&args[0]);
    for (int t = 1; t < nt; t++) {
        if (started[t])
            pthread_join(th[t], NULL);
        else
            thread_main(&args[t]); /* no thread: run its share here */
    }
}

/* -- outcomes -- */

/* Store an outcome for start key `start` (copied); PK_OK or PK_ENOMEM. */
static int add_outcome(pk_search *s, const char *start, int usable, double energy,
                       const signed char *final, const char *final_key)
{
    outcome *outs = pk_grow(s->outs, s->n_outs, &s->cap_outs, sizeof *outs, 64);
    if (!outs)
        return PK_ENOMEM;
    s->outs = outs;
    outcome *o = &s->outs[s->n_outs];
    memset(o, 0, sizeof *o);
    o->usable = usable;
    o->energy = energy;
    if (usable) {
        o->final = malloc(s->n + 1);
        o->final_key = strdup(final_key);
        if (!o->final || !o->final_key) {
            free(o->final);
            free(o->final_key);
            return PK_ENOMEM;
        }
        memcpy(o->final, final, s->n);
    }
    if (srch_map_put(&s->started, start, s->n_outs) != PK_OK) {
        free(o->final);
        free(o->final_key);
        return PK_ENOMEM;
    }
    s->n_outs++;
    if (usable) {
        if (srch_add_minimum(s, final_key, energy / (double)s->n, 0) != PK_OK)
            return PK_ENOMEM;
        if (!s->has_best || energy < s->best_e) {
            s->has_best = 1;
            s->best_e = energy;
            pk_spins_format(final, s->n, s->best_pattern);
            snprintf(s->best_key, s->key_cap, "%s", final_key);
            const char *nm = pk_ising_state_name(s->sl.kind, s->sl.n, s->sl.m, final_key);
            snprintf(s->best_name, sizeof s->best_name, "%s", nm ? nm : "");
            s->best_at = s->st.n_relaxations;
            s->best_seconds = pk_clock_seconds() - s->t0;
        }
    }
    return PK_OK;
}

/* The catalog's records (resume): start key -> record, for the replay. */
static int load_replay(pk_search *s, pk_err *err)
{
    if (!s->cat || s->replay.n > 0)
        return PK_OK;
    size_t nr = pk_catalog_n_records(s->cat);
    for (size_t i = 0; i < nr; i++) {
        pk_catalog_entry en;
        if (pk_catalog_get_record(s->cat, i, &en, err) != PK_OK)
            return err ? err->code : PK_EINVAL;
        if (srch_map_put(&s->replay, en.start_key, i) != PK_OK)
            return pk_err_set(err, PK_ENOMEM, "out of memory reading the catalog");
    }
    return PK_OK;
}

/* Outcome of catalog record i replayed for start key `start`. */
static int replay_outcome(pk_search *s, const char *start, size_t i, pk_err *err)
{
    pk_catalog_entry en;
    if (pk_catalog_get_record(s->cat, i, &en, err) != PK_OK)
        return err ? err->code : PK_EINVAL;
    int usable = en.status == PK_REC_OK && en.is_minimum == 1 && en.final_pattern && en.final_key &&
                 en.n_impurities == s->n;
    signed char *fin = malloc(s->n + 1);
    if (!fin)
        return pk_err_set(err, PK_ENOMEM, "out of memory replaying the catalog");
    for (size_t q = 0; usable && q < s->n; q++)
        fin[q] = en.final_pattern[q] == '+' ? 1 : en.final_pattern[q] == '-' ? -1 : 0;
    s->st.n_relaxations++;
    s->st.n_replayed++;
    if (en.status != PK_REC_OK)
        s->st.n_failed++;
    else if (en.is_minimum == 0)
        s->st.n_not_minimum++;
    int rc = add_outcome(s, start, usable, en.energy, fin, en.final_key);
    free(fin);
    return rc == PK_OK ? PK_OK : pk_err_set(err, PK_ENOMEM, "out of memory replaying the catalog");
}

/* -- the run -- */

typedef struct {
    signed char *spins;
    char *key;
    int kind;
    size_t out; /* outcome index, or (size_t)-1: dropped (budget spent) */
    long i_job; /* index into the step's jobs, or -1 */
} proposal;

int pk_search_run(pk_search *s, pk_err *err)
{
    s->t0 = pk_clock_seconds();
    int rc = load_replay(s, err);
    if (rc != PK_OK)
        return rc;
    size_t B = s->o.batch, n = s->n;
    proposal *props = calloc(B, sizeof *props);
    job *jobs = calloc(B, sizeof *jobs);
    char *what = malloc(2 * s->key_cap + 160);
    if (!props || !jobs || !what)
        rc = pk_err_set(err, PK_ENOMEM, "out of memory for the search");
    for (size_t b = 0; rc == PK_OK && b < B; b++)
        if (!(props[b].spins = malloc(n + 1)) || !(props[b].key = malloc(s->key_cap)))
            rc = pk_err_set(err, PK_ENOMEM, "out of memory for the search");
    /* OpenBLAS (under CHOLMOD and the fit's LAPACK) on one thread: its threaded kernels sum in
     * another order (measured: the model's CV RMSE differed in the 16th digit between --threads 1
     * and 2), and with relaxations in parallel they would oversubscribe the cores. Restored after.
     */
    int blas0 = pk_blas_threads_set(1);
    size_t repeats_in_a_row = 0, repeat_limit = 1000 + 20 * n;
    int first = s->st.n_steps == 0;
    while (rc == PK_OK && s->st.n_relaxations < s->o.budget) {
        /* -- propose (the first step relaxes the start alone) -- */
        size_t nb = first ? 1 : B, n_jobs = 0;
        for (size_t b = 0; b < nb && rc == PK_OK; b++) {
            proposal *p = &props[b];
            p->i_job = -1;
            p->out = (size_t)-1;
            for (int tries = 0;; tries++) {
                if (first) {
                    memcpy(p->spins, s->cur, n);
                    p->kind = P_START;
                } else
                    p->kind = srch_propose(s, p->spins);
                rc = pk_pattern_canonical(&s->sl, s->h, p->spins, NULL, NULL, p->key, s->key_cap,
                                          err);
                if (rc != PK_OK || first || strcmp(p->key, s->cur_key) != 0 || tries >= 20)
                    break;
            }
            if (rc != PK_OK)
                break;
            s->st.n_proposals++;
            size_t o = srch_map_get(&s->started, p->key);
            int dup = 0;
            for (size_t c = 0; c < b && !dup; c++)
                dup = strcmp(props[c].key, p->key) == 0 && props[c].out == (size_t)-1 &&
                      props[c].i_job >= 0;
            if (o != (size_t)-1 || dup) {
                s->st.n_repeats++;
                p->out = o; /* a duplicate within the batch is resolved after the relaxations */
                if (dup)
                    p->i_job = -2;
                continue;
            }
            size_t r = srch_map_get(&s->replay, p->key);
            if (s->st.n_relaxations + n_jobs >= s->o.budget)
                continue; /* budget spent: dropped */
            if (r != (size_t)-1) {
                s->st.n_from_model += p->kind >= P_MODEL_MC;
                rc = replay_outcome(s, p->key, r, err);
                p->out = s->n_outs - 1;
                continue;
            }
            job *j = &jobs[n_jobs];
            memset(j, 0, sizeof *j);
            j->spins = p->spins;
            j->start_key = p->key;
            p->i_job = (long)n_jobs++;
        }
        if (rc != PK_OK)
            break;
        s->st.n_steps++;
        /* -- relax (in parallel) and commit in proposal order -- */
        run_jobs(s, jobs, n_jobs);
        for (size_t b = 0; b < nb; b++) {
            proposal *p = &props[b];
            if (p->i_job < 0)
                continue;
            job *j = &jobs[p->i_job];
            if (rc == PK_OK && j->failed_setup)
                rc = pk_err_set(err, PK_ENOMEM, "out of memory for a relaxation");
            if (rc == PK_OK && s->cat &&
                pk_catalog_append(s->cat, s->model, &j->rec, NULL, err) != PK_OK)
                rc = err && err->code ? err->code : PK_EIO;
            if (rc == PK_OK) {
                s->st.n_relaxations++;
                if (p->kind >= P_MODEL_MC)
                    s->st.n_from_model++;
                if (j->rec.status != PK_REC_OK)
                    s->st.n_failed++;
                else if (j->rec.is_minimum == 0)
                    s->st.n_not_minimum++;
                int usable = j->rec.status == PK_REC_OK && j->rec.is_minimum == 1;
                rc = add_outcome(s, p->key, usable, j->rec.relax.energy, j->s1, j->final_key);
                if (rc != PK_OK)
                    pk_err_set(err, PK_ENOMEM, "out of memory for the search");
                p->out = s->n_outs - 1;
            }
        }
        for (size_t b = 0; b < n_jobs; b++)
            job_free(&jobs[b]);
        if (rc != PK_OK)
            break;
        /* -- accept (Metropolis, in proposal order) -- */
        int any_new = 0;
        for (size_t b = 0; b < nb; b++) {
            proposal *p = &props[b];
            if (p->i_job == -2)
                p->out = srch_map_get(&s->started, p->key);
            else if (p->i_job >= 0)
                any_new = 1;
            if (p->out == (size_t)-1)
                continue;
            const outcome *oc = &s->outs[p->out];
            double u = rng_uniform(&s->rng);
            if (!oc->usable)
                continue;
            double de = oc->energy - s->cur_e;
            if (first || de <= 0.0 || (s->o.temperature > 0.0 && u < exp(-de / s->o.temperature))) {
                for (size_t q = 0; q < n; q++) /* a flat impurity keeps the proposed sign */
                    s->cur[q] = oc->final[q] ? oc->final[q] : p->spins[q];
                snprintf(s->cur_key, s->key_cap, "%s", oc->final_key);
                s->cur_e = oc->energy;
                s->st.n_accepted += !first;
            }
        }
        repeats_in_a_row = any_new ? 0 : repeats_in_a_row + nb;
        if (s->o.progress) {
            const proposal *p = &props[0];
            const outcome *oc = p->out != (size_t)-1 ? &s->outs[p->out] : NULL;
            snprintf(what, 2 * s->key_cap + 160, "%s -> %s%s, current %.10g per impurity",
                     kind_names[p->kind], oc && oc->usable ? oc->final_key : "(no minimum)",
                     p->i_job < 0 ? " (known)" : "", s->cur_e / (double)n);
            s->o.progress(s->st.n_relaxations, s->o.budget,
                          s->has_best ? s->best_e / (double)n : NAN, what, s->o.progress_data);
        }
        first = 0;
        if ((rc = srch_maybe_refit(s)) != PK_OK) {
            pk_err_set(err, PK_ENOMEM, "out of memory fitting the model");
            break;
        }
        if (repeats_in_a_row > repeat_limit) {
            s->st.exhausted = 1;
            break;
        }
    }
    pk_blas_threads_set(blas0);
    for (size_t b = 0; props && b < B; b++) {
        free(props[b].spins);
        free(props[b].key);
    }
    free(props);
    free(jobs);
    free(what);
    s->st.seconds += pk_clock_seconds() - s->t0;
    return rc;
}

void pk_search_get_best(const pk_search *s, pk_search_best *b)
{
    memset(b, 0, sizeof *b);
    b->found = s->has_best;
    b->energy = s->has_best ? s->best_e : NAN;
    b->energy_per_impurity = s->has_best ? s->best_e / (double)s->n : NAN;
    b->pattern = s->best_pattern;
    b->key = s->best_key;
    b->state_name = s->best_name;
    b->found_at = s->best_at;
    b->seconds_at = s->best_seconds;
}

void pk_search_get_stats(const pk_search *s, pk_search_stats *st)
{
    *st = s->st;
}

const pk_cluster_set *pk_search_model(const pk_search *s, pk_cluster_fit *fit, int *has_fit)
{
    if (has_fit)
        *has_fit = s->has_fit;
    if (fit && s->has_fit)
        *fit = s->fit;
    return s->cs;
}

int pk_search_minimum(const pk_search *s, size_t i, const char **key, double *e, pk_err *err)
{
    size_t k = 0;
    for (size_t j = 0; j < s->n_min; j++)
        if (!s->min_train[j] && k++ == i) {
            *key = s->min_key[j];
            *e = s->min_e_found[j];
            return PK_OK;
        }
    return pk_err_set(err, PK_EINVAL, "search minimum %zu out of range (%zu found)", i,
                      s->st.n_minima);
}
