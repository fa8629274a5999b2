/* pucker connect (connect.h): for every minimum of a catalog and each symmetry-inequivalent move
 * (a single spin flip, a pair of neighbouring spins, a row of spins along a superlattice
 * direction; connect_moves.c), an index-1 saddle by min-mode following (saddle.c), both minima
 * identified with catalog minima, one durable row per search in the catalog's network
 * (network.h). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "landscape/connect_internal.h"
#include "landscape/connect_set_internal.h"
#include "pucker/connect.h"
#include "util/threads_internal.h"
#include "util/util_internal.h"

pk_connect_opts pk_connect_opts_default(void)
{
    pk_connect_opts o;
    o.moves = PK_MOVES_SINGLE;
    o.saddle = pk_saddle_opts_default();
    o.rerun_failures = 0;
    o.max_searches = 0;
    o.max_impurities = 0;
    return o;
}

/* Is item (j, move) stored (its latest row), and is that row a failure? */
static int stored(const pk_network *net, size_t j, int64_t move, int *failed)
{
    int found = 0;
    for (size_t i = 0; i < pk_network_n_saddles(net); i++) {
        pk_saddle_rec r;
        pk_network_get_saddle(net, i, &r, NULL);
        if (r.minimum_from == (int64_t)j && r.move == move) {
            found = 1;
            *failed = r.status != PK_LANDSCAPE_SADDLE;
        }
    }
    return found;
}

/* -- the job (connect_internal.h) -- */

struct pk_connect_job {
    char *path;
    pk_connect_opts o;
    cnx_set cs;
    size_t n_items;
    size_t *item_min, *item_move; /* item -> (minimum, move) */
    size_t *pending, n_pending;
    pk_saddle *sd; /* the engine of minimum sd_min (rebuilt when the minimum changes) */
    size_t sd_min;
    pk_network *net;
    pk_connect_stats st;
    double t0;
};

void pk_connect_found_free(pk_connect_found *f)
{
    if (f) {
        free(f->x);
        f->x = NULL;
    }
}

void pk_connect_job_destroy(pk_connect_job *job)
{
    if (!job)
        return;
    pk_saddle_destroy(job->sd);
    pk_network_close(job->net);
    cnx_set_free(&job->cs);
    free(job->item_min);
    free(job->item_move);
    free(job->pending);
    free(job->path);
    free(job);
}

static int check_opts(const pk_connect_opts *o, pk_err *err)
{
    if (!o)
        return pk_err_set(err, PK_EINVAL, "connect options are NULL");
    if (o->rerun_failures != 0 && o->rerun_failures != 1)
        return pk_err_set(err, PK_EINVAL, "rerun_failures must be 0 or 1 (got %d)",
                          o->rerun_failures);
    if (o->moves == 0 || (o->moves & ~(PK_MOVES_SINGLE | PK_MOVES_PAIR | PK_MOVES_ROW)))
        return pk_err_set(err, PK_EINVAL, "moves must be a non-empty set of PK_MOVES_* (got %#x)",
                          o->moves);
    return pk_saddle_opts_check(&o->saddle, err);
}

pk_connect_job *pk_connect_job_create(const char *path, const pk_connect_opts *o, pk_err *err)
{
    int rc = check_opts(o, err);
    if (rc != PK_OK)
        return NULL;
    pk_connect_job *job = calloc(1, sizeof *job);
    if (!job || !(job->path = strdup(path))) {
        pk_err_set(err, PK_ENOMEM, "out of memory");
        pk_connect_job_destroy(job);
        return NULL;
    }
    job->t0 = pk_clock_seconds();
    job->o = *o;
    rc = cnx_set_load(path, o->moves, o->max_impurities, &job->cs, err);
    for (size_t j = 0; rc == PK_OK && j < job->cs.n_min; j++)
        job->n_items += job->cs.mins[j].n_moves;
    if (rc == PK_OK) {
        size_t n = job->n_items ? job->n_items : 1;
        job->item_min = malloc(n * sizeof *job->item_min);
        job->item_move = malloc(n * sizeof *job->item_move);
        job->pending = malloc(n * sizeof *job->pending);
        if (!job->item_min || !job->item_move || !job->pending)
            rc = pk_err_set(err, PK_ENOMEM, "out of memory listing the moves");
    }
    for (size_t j = 0, k = 0; rc == PK_OK && j < job->cs.n_min; j++)
        for (size_t q = 0; q < job->cs.mins[j].n_moves; q++, k++) {
            job->item_min[k] = j;
            job->item_move[k] = q;
        }
    job->st.n_items = job->n_items;
    if (rc != PK_OK) {
        pk_connect_job_destroy(job);
        return NULL;
    }
    return job;
}

size_t pk_connect_job_n_items(const pk_connect_job *job)
{
    return job ? job->n_items : 0;
}

size_t pk_connect_job_n_dof(const pk_connect_job *job, size_t item)
{
    return job && item < job->n_items ? job->cs.mins[job->item_min[item]].n_dof : 0;
}

pk_connect_stats pk_connect_job_stats(const pk_connect_job *job)
{
    pk_connect_stats st = job->st;
    st.seconds = pk_clock_seconds() - job->t0;
    return st;
}

int pk_connect_job_open(pk_connect_job *job, const size_t **pending, size_t *n_pending, pk_err *err)
{
    cnx_set *cs = &job->cs;
    /* room of a new network: every item twice (one re-run of its failures) */
    size_t cap_rows = 0, cap_coords = 0;
    for (size_t j = 0; j < cs->n_min; j++) {
        cap_rows += 2 * cs->mins[j].n_moves;
        cap_coords += 2 * cs->mins[j].n_moves * cs->mins[j].n_dof;
    }
    job->net = pk_network_open(job->path, cap_rows, cap_coords, err);
    if (!job->net)
        return err ? err->code : PK_EIO;
    /* the items of this run, and room for them (rows of other moves may be stored already) */
    size_t more_coords = 0;
    job->n_pending = 0;
    job->st.n_done = 0;
    for (size_t k = 0; k < job->n_items; k++) {
        const cnx_min *cm = &cs->mins[job->item_min[k]];
        int failed = 0;
        if (stored(job->net, job->item_min[k], cm->moves[job->item_move[k]].code, &failed) &&
            !(failed && job->o.rerun_failures)) {
            job->st.n_done++;
            continue;
        }
        if (job->o.max_searches && job->n_pending >= job->o.max_searches)
            continue;
        job->pending[job->n_pending++] = k;
        more_coords += cm->n_dof;
    }
    int rc = pk_network_reserve(job->net, job->n_pending, more_coords, err);
    *pending = job->pending;
    *n_pending = job->n_pending;
    return rc;
}

int pk_connect_job_search(pk_connect_job *job, size_t item, pk_connect_found *f, pk_err *err)
{
    memset(f, 0, sizeof *f);
    if (item >= job->n_items)
        return pk_err_set(err, PK_EINVAL, "connect item %zu out of range (%zu)", item,
                          job->n_items);
    size_t j = job->item_min[item];
    cnx_min *cm = &job->cs.mins[j];
    const cnx_move *mv = &cm->moves[job->item_move[item]];
    if (job->sd && job->sd_min != j) {
        pk_saddle_destroy(job->sd);
        job->sd = NULL;
    }
    if (!job->sd) {
        job->sd = pk_saddle_create(cm->m, &job->o.saddle, err);
        if (!job->sd)
            return err ? err->code : PK_ENOMEM;
        job->sd_min = j;
    }
    pk_saddle_result res;
    pk_err e2 = {0, ""};
    int lr = pk_saddle_run(job->sd, cm->x, mv->flips, mv->n_flips, &res, &e2);
    if (lr == PK_ENOMEM)
        return pk_err_set(err, lr, "%s", e2.msg);
    pk_saddle_rec *r = &f->row;
    r->minimum_from = (int64_t)j;
    r->move = mv->code;
    r->n_equivalent = (int64_t)mv->n_equiv;
    snprintf(r->method, sizeof r->method, "min-mode");
    r->min_a = r->min_b = -1;
    r->energy = r->max_grad = r->lowest_eigenvalue = r->ln_prod_positive = NAN;
    r->energy_a = r->energy_b = r->barrier_a = r->barrier_b = NAN;
    r->ln_prod_a = r->ln_prod_b = NAN;
    r->index = -1;
    r->status = lr == PK_OK ? (int64_t)res.status : (int64_t)PK_LANDSCAPE_NOT_CONVERGED;
    if (lr == PK_OK) {
        /* the proved start gives the minimum's ln prod (its own cell) */
        if (res.start.index == 0 && res.start.index_exact && isfinite(res.start.ln_prod_positive)) {
            f->has_start = 1;
            f->start = (pk_minimum_rec){res.start.ln_prod_positive, res.start.energy, 1, 1};
        }
        r->energy = res.saddle.energy;
        r->max_grad = res.saddle.max_grad;
        r->lowest_eigenvalue = res.saddle.lowest_eigenvalue;
        r->ln_prod_positive = res.saddle.ln_prod_positive;
        r->index = res.saddle.index;
        r->index_exact = res.saddle.index_exact;
    }
    if (r->status == PK_LANDSCAPE_SADDLE) {
        const pk_point_info *side[2] = {&res.minus, &res.plus};
        int conv[2] = {res.minus_converged, res.plus_converged};
        int is_start[2] = {res.minus_is_start, res.plus_is_start};
        const signed char *sp[2] = {res.spins_minus, res.spins_plus};
        int64_t *id[2] = {&r->min_a, &r->min_b}, *ex[2] = {&r->index_exact_a, &r->index_exact_b};
        double *en[2] = {&r->energy_a, &r->energy_b}, *ba[2] = {&r->barrier_a, &r->barrier_b},
               *lp[2] = {&r->ln_prod_a, &r->ln_prod_b};
        for (int k = 0; k < 2; k++) {
            int proved = conv[k] && side[k]->index == 0 && side[k]->index_exact;
            *ex[k] = proved;
            *en[k] = side[k]->energy;
            *ba[k] = r->energy - side[k]->energy;
            *lp[k] = side[k]->ln_prod_positive;
            *id[k] = proved ? cnx_match(&job->cs, j, is_start[k], side[k]->energy, cm->n_imp, sp[k])
                            : -1;
            if (*id[k] < 0)
                f->n_unmatched++;
            /* a side that is not a proved minimum, or goes uphill, is not a barrier */
            if (!proved || !(*ba[k] >= 0.0)) {
                *id[k] = -1;
                *ba[k] = NAN;
            }
        }
        r->n_dof = (int64_t)cm->n_dof;
        f->x = malloc(cm->n_dof * sizeof *f->x);
        if (!f->x)
            return pk_err_set(err, PK_ENOMEM, "out of memory keeping a saddle");
        memcpy(f->x, pk_saddle_state(job->sd, 0), cm->n_dof * sizeof *f->x);
    }
    return PK_OK;
}

int pk_connect_job_commit(pk_connect_job *job, size_t item, const pk_connect_found *f,
                          pk_connect_progress cb, void *ctx, pk_err *err)
{
    size_t j = job->item_min[item];
    int rc = PK_OK;
    if (f->has_start) {
        pk_minimum_rec mr;
        pk_network_get_minimum(job->net, j, &mr, NULL);
        if (!mr.done)
            rc = pk_network_set_minimum(job->net, j, &f->start, err);
    }
    if (rc == PK_OK)
        rc = pk_network_append(job->net, &f->row, f->row.n_dof > 0 ? f->x : NULL, err);
    if (rc != PK_OK)
        return rc;
    job->st.n_searched++;
    job->st.n_saddles += f->row.status == PK_LANDSCAPE_SADDLE;
    job->st.n_unmatched += (size_t)f->n_unmatched;
    if (cb)
        cb(ctx, item + 1, job->n_items, &f->row);
    return PK_OK;
}

int pk_connect_run(const char *path, const pk_connect_opts *o, pk_connect_progress cb, void *ctx,
                   pk_connect_stats *stats, pk_err *err)
{
    double t0 = pk_clock_seconds();
    pk_connect_job *job = pk_connect_job_create(path, o, err);
    if (!job) {
        if (stats)
            *stats = (pk_connect_stats){0};
        return err && err->code ? err->code : PK_ENOMEM;
    }
    const size_t *pending = NULL;
    size_t n_pending = 0;
    int rc = pk_connect_job_open(job, &pending, &n_pending, err);
    /* OpenBLAS (under CHOLMOD) on one thread, the caller's setting restored: the last bits of a
     * search depend on its thread count (max |grad| ~1e-15), which the default makes depend on
     * the cores a process may use (mpirun binds ranks to cores); so the rows are the same bits in
     * any process, as on the ranks of pk_dist_connect_run */
    int blas_before = pk_blas_threads_set(1);
    for (size_t k = 0; rc == PK_OK && k < n_pending; k++) {
        pk_connect_found f;
        rc = pk_connect_job_search(job, pending[k], &f, err);
        if (rc == PK_OK)
            rc = pk_connect_job_commit(job, pending[k], &f, cb, ctx, err);
        pk_connect_found_free(&f);
    }
    pk_blas_threads_set(blas_before);
    pk_connect_stats st = job->st;
    pk_connect_job_destroy(job);
    st.seconds = pk_clock_seconds() - t0;
    if (stats)
        *stats = st;
    return rc;
}
