/* pucker connect (connect.h): for every minimum of a catalog and each symmetry-inequivalent move
 * (a single spin flip, a pair of neighbouring spins, a row of spins along a superlattice
 * direction; connect_moves.c), an index-1 saddle by min-mode following (saddle.c), both minima
 * identified with catalog minima or added to the catalog as new minima with their proof, one
 * durable row per search in the catalog's network (network.h). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "explorer/network_internal.h"
#include "landscape/connect_internal.h"
#include "landscape/connect_set_internal.h"
#include "pucker/connect.h"
#include "pucker/observe.h"
#include "pucker/spins.h"
#include "pucker/supercell.h"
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
    o.follow_new = 1;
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
    /* per minimum of cs (grown with it): the /saddles row and side (0 a, 1 b) that found it, -1
       for a minimum of the run that made the catalog (its record's start key, connect.h) */
    int64_t *origin_row;
    int *origin_side;
    size_t cap_min;
    size_t n_loaded; /* minima of cs read from the catalog (the others: added by commits) */
};

void pk_connect_found_free(pk_connect_found *f)
{
    if (f) {
        free(f->x);
        f->x = NULL;
        for (int k = 0; k < 2; k++) {
            free(f->side[k].x);
            free(f->side[k].spins);
            f->side[k].x = NULL;
            f->side[k].spins = NULL;
            f->side[k].has = 0;
        }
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
    free(job->origin_row);
    free(job->origin_side);
    free(job->path);
    free(job);
}

/* -- the minima found by connect -- */

/* Room for n minima in the origin arrays. PK_OK or PK_ENOMEM. */
static int origins_reserve(pk_connect_job *job, size_t n, pk_err *err)
{
    if (n <= job->cap_min)
        return PK_OK;
    size_t cap = job->cap_min ? 2 * job->cap_min : 16;
    while (cap < n)
        cap *= 2;
    int64_t *r = realloc(job->origin_row, cap * sizeof *r);
    if (r)
        job->origin_row = r;
    int *sd = r ? realloc(job->origin_side, cap * sizeof *sd) : NULL;
    if (sd)
        job->origin_side = sd;
    if (!r || !sd)
        return pk_err_set(err, PK_ENOMEM, "out of memory listing the minima");
    job->cap_min = cap;
    return PK_OK;
}

/* "connect:S:a" / "connect:S:b" (connect.h): row S and side 0 / 1; 0, or -1 for another key. */
static int parse_origin(const char *key, int64_t *row, int *side)
{
    long long s = -1;
    char c = 0;
    int used = 0;
    if (!key || sscanf(key, "connect:%lld:%c%n", &s, &c, &used) != 2 || key[used] != '\0' ||
        s < 0 || (c != 'a' && c != 'b'))
        return -1;
    *row = (int64_t)s;
    *side = c == 'b';
    return 0;
}

/* The origin of every minimum of the catalog (its first record's start key). */
static int load_origins(pk_connect_job *job, pk_err *err)
{
    int rc = origins_reserve(job, job->cs.n_min, err);
    pk_catalog *c = rc == PK_OK ? pk_catalog_open_read(job->path, err) : NULL;
    if (rc == PK_OK && !c)
        rc = err && err->code ? err->code : PK_EFORMAT;
    for (size_t j = 0; rc == PK_OK && j < job->cs.n_min; j++) {
        pk_catalog_minimum mn;
        pk_catalog_entry e;
        rc = pk_catalog_get_minimum(c, j, &mn, err);
        if (rc == PK_OK)
            rc = pk_catalog_get_record(c, mn.record, &e, err);
        if (rc == PK_OK && parse_origin(e.start_key, &job->origin_row[j], &job->origin_side[j]))
            job->origin_row[j] = -1, job->origin_side[j] = -1;
    }
    pk_catalog_destroy(c);
    return rc;
}

/* Are the moves of minimum j searched (follow_new, or not found by connect)? */
static int searched(const pk_connect_job *job, size_t j)
{
    return job->o.follow_new || job->origin_row[j] < 0;
}

size_t pk_connect_job_n_minima(const pk_connect_job *job)
{
    return job ? job->cs.n_min : 0;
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
    if (o->follow_new != 0 && o->follow_new != 1)
        return pk_err_set(err, PK_EINVAL, "follow_new must be 0 or 1 (got %d)", o->follow_new);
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
    if (rc == PK_OK)
        rc = load_origins(job, err);
    job->n_loaded = job->cs.n_min;
    for (size_t j = 0; rc == PK_OK && j < job->cs.n_min; j++)
        job->n_items += searched(job, j) ? job->cs.mins[j].n_moves : 0;
    if (rc == PK_OK) {
        size_t n = job->n_items ? job->n_items : 1;
        job->item_min = malloc(n * sizeof *job->item_min);
        job->item_move = malloc(n * sizeof *job->item_move);
        job->pending = malloc(n * sizeof *job->pending);
        if (!job->item_min || !job->item_move || !job->pending)
            rc = pk_err_set(err, PK_ENOMEM, "out of memory listing the moves");
    }
    for (size_t j = 0, k = 0; rc == PK_OK && j < job->cs.n_min; j++)
        for (size_t q = 0; searched(job, j) && q < job->cs.mins[j].n_moves; q++, k++) {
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

size_t pk_connect_job_n_imp(const pk_connect_job *job, size_t item)
{
    return job && item < job->n_items ? job->cs.mins[job->item_min[item]].n_imp : 0;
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
        cnx_set loaded = job->cs;
        loaded.n_min = job->n_loaded;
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
            /* the minima of the catalog as read when the job was made (every rank has them) */
            *id[k] =
                proved ? cnx_match(&loaded, j, is_start[k], side[k]->energy, cm->n_imp, sp[k]) : -1;
            if (*id[k] < 0)
                f->n_unmatched++;
            /* a side that is not a proved minimum, or goes uphill, is not a barrier */
            if (!proved || !(*ba[k] >= 0.0)) {
                *id[k] = -1;
                *ba[k] = NAN;
                continue;
            }
            /* a proved minimum outside the catalog: kept for the writer to match or add */
            const double *xs = pk_saddle_state(job->sd, k ? 1 : -1);
            if (*id[k] >= 0 || !xs || !sp[k] || !isfinite(side[k]->ln_prod_positive))
                continue;
            pk_connect_side *cs = &f->side[k];
            cs->x = malloc(cm->n_dof * sizeof *cs->x);
            cs->spins = malloc(cm->n_imp ? cm->n_imp : 1);
            if (!cs->x || !cs->spins) {
                pk_connect_found_free(f);
                return pk_err_set(err, PK_ENOMEM, "out of memory keeping a saddle's minimum");
            }
            memcpy(cs->x, xs, cm->n_dof * sizeof *cs->x);
            memcpy(cs->spins, sp[k], cm->n_imp);
            cs->info = *side[k];
            cs->has = 1;
        }
        r->n_dof = (int64_t)cm->n_dof;
        f->x = malloc(cm->n_dof * sizeof *f->x);
        if (!f->x)
            return pk_err_set(err, PK_ENOMEM, "out of memory keeping a saddle");
        memcpy(f->x, pk_saddle_state(job->sd, 0), cm->n_dof * sizeof *f->x);
    }
    return PK_OK;
}

/* The record of side k of the saddle of row `row` (a proved minimum on model m, state x, signs
 * sp) for pk_catalog_append, in the buffers of b; the start pattern is that of minimum j. */
typedef struct {
    char *initial, *final, *key, start[48];
    double *heights, *stretch, *bend;
} side_buf;

static void side_buf_free(side_buf *b)
{
    free(b->initial);
    free(b->final);
    free(b->key);
    free(b->heights);
    free(b->stretch);
    free(b->bend);
}

static int side_record(const cnx_min *cm, const pk_connect_side *sd, size_t row, int k,
                       unsigned long seed, side_buf *b, pk_catalog_record *rec, pk_err *err)
{
    size_t ni = cm->n_imp;
    memset(b, 0, sizeof *b);
    b->initial = malloc(ni + 1);
    b->final = malloc(ni + 1);
    b->key = malloc(pk_pattern_key_cap(ni));
    b->heights = malloc((ni + 1) * sizeof(double));
    b->stretch = malloc((ni + 1) * sizeof(double));
    b->bend = malloc((ni + 1) * sizeof(double));
    if (!b->initial || !b->final || !b->key || !b->heights || !b->stretch || !b->bend)
        return pk_err_set(err, PK_ENOMEM, "out of memory recording a new minimum");
    snprintf(b->start, sizeof b->start, "connect:%zu:%c", row, k ? 'b' : 'a');
    pk_spins_format(cm->spins, ni, b->initial);
    pk_spins_format(sd->spins, ni, b->final);
    int rc = pk_pattern_key(cm->m, sd->spins, b->key, pk_pattern_key_cap(ni), err);
    *rec = pk_catalog_record_default();
    pk_ws_cells *ws = rc == PK_OK ? pk_ws_cells_create(cm->m, err) : NULL;
    if (rc == PK_OK && !ws)
        rc = err && err->code ? err->code : PK_ENOMEM;
    if (rc == PK_OK)
        rc = pk_observe(cm->m, ws, sd->x, &rec->obs, b->heights, b->stretch, b->bend, err);
    pk_ws_cells_destroy(ws);
    if (rc != PK_OK)
        return rc;
    rec->start_key = b->start;
    rec->initial_pattern = b->initial;
    rec->final_pattern = b->final;
    rec->final_key = b->key;
    /* the descent: FIRE to relax_tol, then Newton to the saddle options' grad_tol */
    rec->method = PK_METHOD_FIRE;
    rec->status = PK_REC_OK;
    rec->relax.energy = sd->info.energy;
    rec->relax.parts = sd->info.parts;
    rec->relax.max_grad = sd->info.max_grad;
    rec->relax.stop = PK_STOP_CONVERGED;
    rec->heights = b->heights;
    rec->imp_stretch = b->stretch;
    rec->imp_bend = b->bend;
    rec->is_minimum = 1; /* index 0 proved (pk_saddle_run) */
    rec->n_negative = 0;
    rec->lowest_eigenvalue = sd->info.lowest_eigenvalue;
    rec->seed = seed;
    rec->x = sd->x;
    return PK_OK;
}

static void fractions(const signed char *sp, size_t n, double *mag, double *flat)
{
    long up = 0, down = 0, fl = 0;
    for (size_t q = 0; q < n; q++)
        up += sp[q] > 0, down += sp[q] < 0, fl += sp[q] == 0;
    *mag = n ? fabs((double)(up - down)) / (double)n : 0.0;
    *flat = n ? (double)fl / (double)n : 0.0;
}

/* Minimum i of the catalog (just added, from side k of row `row`) known to the job as cnx_load
 * would read it (energy per impurity as the catalog stores it, pk_catalog_append), without moves
 * (they are searched in the next pass, follow_new). */
static int know_minimum(pk_connect_job *job, long i, size_t n_imp, size_t n_dof,
                        const pk_connect_side *sd, size_t row, int k, pk_err *err)
{
    if (i != (long)job->cs.n_min)
        return pk_err_set(err, PK_EINVAL, "connect: the catalog has minimum %ld where %zu was due",
                          i, job->cs.n_min);
    cnx_min *mins = realloc(job->cs.mins, (job->cs.n_min + 1) * sizeof *mins);
    if (!mins)
        return pk_err_set(err, PK_ENOMEM, "out of memory listing the minima");
    job->cs.mins = mins;
    int rc = origins_reserve(job, job->cs.n_min + 1, err);
    if (rc != PK_OK)
        return rc;
    cnx_min *c = &mins[job->cs.n_min];
    memset(c, 0, sizeof *c);
    c->n_imp = n_imp;
    c->n_dof = n_dof;
    c->spins = malloc(c->n_imp ? c->n_imp : 1);
    if (!c->spins)
        return pk_err_set(err, PK_ENOMEM, "out of memory listing the minima");
    job->cs.n_min++;
    memcpy(c->spins, sd->spins, c->n_imp);
    c->e_per_imp = c->n_imp ? sd->info.energy / (double)c->n_imp : sd->info.energy;
    fractions(c->spins, c->n_imp, &c->mag, &c->flat);
    job->origin_row[i] = (int64_t)row;
    job->origin_side[i] = k;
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
    /* -- the sides outside the catalog the search knew: a minimum added since, or a new one -- */
    pk_saddle_rec row = f->row;
    size_t row_i = pk_network_n_saddles(job->net);
    int64_t *id[2] = {&row.min_a, &row.min_b};
    size_t n_new = 0, n_found_later = 0;
    for (int k = 0; rc == PK_OK && k < 2; k++) {
        const pk_connect_side *sd = &f->side[k];
        if (!sd->has)
            continue;
        const cnx_min *cm = &job->cs.mins[j];
        *id[k] = cnx_match(&job->cs, j, 0, sd->info.energy, cm->n_imp, sd->spins);
        if (*id[k] >= 0) {
            n_found_later++;
            continue;
        }
        side_buf b;
        pk_catalog_record rec;
        pk_catalog_added added;
        rc = side_record(cm, sd, row_i, k, job->cs.params.seed, &b, &rec, err);
        if (rc == PK_OK)
            rc = pk_network_add_minima(job->net, cm->m, &rec, 1, &added, err);
        side_buf_free(&b);
        if (rc == PK_OK && added.minimum < 0)
            rc = pk_err_set(err, PK_EINVAL, "connect: the catalog took no minimum for a side");
        if (rc == PK_OK && added.is_new_minimum) {
            rc = know_minimum(job, added.minimum, cm->n_imp, cm->n_dof, sd, row_i, k, err);
            n_new++;
        }
        if (rc == PK_OK)
            *id[k] = added.minimum;
    }
    /* the ln prod of a minimum found by this very side (stored once: a commit killed after the
       minimum was added and run again finds it in the catalog and stores it here) */
    int64_t ids[2] = {row.min_a, row.min_b};
    double lp[2] = {row.ln_prod_a, row.ln_prod_b}, en[2] = {row.energy_a, row.energy_b};
    for (int k = 0; rc == PK_OK && k < 2; k++) {
        if (ids[k] < 0 || (size_t)ids[k] >= job->cs.n_min ||
            job->origin_row[ids[k]] != (int64_t)row_i || job->origin_side[ids[k]] != k)
            continue;
        pk_minimum_rec mr;
        pk_network_get_minimum(job->net, (size_t)ids[k], &mr, NULL);
        if (!mr.done && isfinite(lp[k]))
            rc = pk_network_set_minimum(job->net, (size_t)ids[k],
                                        &(pk_minimum_rec){lp[k], en[k], 1, 1}, err);
    }
    if (rc == PK_OK)
        rc = pk_network_append(job->net, &row, row.n_dof > 0 ? f->x : NULL, err);
    if (rc != PK_OK)
        return rc;
    job->st.n_searched++;
    job->st.n_saddles += row.status == PK_LANDSCAPE_SADDLE;
    job->st.n_unmatched += (size_t)f->n_unmatched - n_found_later;
    job->st.n_new_minima += n_new;
    if (cb)
        cb(ctx, item + 1, job->n_items, &row);
    return PK_OK;
}

/* One pass: the pending items of a job made now (the catalog as it is), searched and committed
 * in order; its counts in *st. */
static int run_pass(const char *path, const pk_connect_opts *o, pk_connect_progress cb, void *ctx,
                    pk_connect_stats *st, pk_err *err)
{
    pk_connect_job *job = pk_connect_job_create(path, o, err);
    if (!job) {
        *st = (pk_connect_stats){0};
        return err && err->code ? err->code : PK_ENOMEM;
    }
    const size_t *pending = NULL;
    size_t n_pending = 0;
    int rc = pk_connect_job_open(job, &pending, &n_pending, err);
    for (size_t k = 0; rc == PK_OK && k < n_pending; k++) {
        pk_connect_found f;
        rc = pk_connect_job_search(job, pending[k], &f, err);
        if (rc == PK_OK)
            rc = pk_connect_job_commit(job, pending[k], &f, cb, ctx, err);
        pk_connect_found_free(&f);
    }
    *st = job->st;
    pk_connect_job_destroy(job);
    return rc;
}

int pk_connect_passes_next(const pk_connect_opts *o, const pk_connect_stats *total,
                           const pk_connect_stats *pass, pk_connect_opts *next)
{
    if (!o->follow_new || pass->n_new_minima == 0)
        return 0;
    if (o->max_searches && total->n_searched >= o->max_searches)
        return 0;
    *next = *o;
    next->rerun_failures = 0; /* the failures were searched again by the first pass */
    if (o->max_searches)
        next->max_searches = o->max_searches - total->n_searched;
    return 1;
}

void pk_connect_passes_add(pk_connect_stats *total, const pk_connect_stats *pass, int first)
{
    if (first) {
        total->n_done = pass->n_done;
    }
    total->n_items = pass->n_items;
    total->n_searched += pass->n_searched;
    total->n_saddles += pass->n_saddles;
    total->n_unmatched += pass->n_unmatched;
    total->n_new_minima += pass->n_new_minima;
    total->n_rounds++;
}

int pk_connect_run(const char *path, const pk_connect_opts *o, pk_connect_progress cb, void *ctx,
                   pk_connect_stats *stats, pk_err *err)
{
    double t0 = pk_clock_seconds();
    pk_connect_stats tot = {0};
    int rc = check_opts(o, err);
    /* OpenBLAS (under CHOLMOD) on one thread, the caller's setting restored: the last bits of a
     * search depend on its thread count (max |grad| ~1e-15), which the default makes depend on
     * the cores a process may use (mpirun binds ranks to cores); so the rows are the same bits in
     * any process, as on the ranks of pk_dist_connect_run */
    int blas_before = pk_blas_threads_set(1);
    /* passes: the first over the catalog's minima, each next one (follow_new) over the moves of
       the minima the pass before added; the items of a minimum come after those of every
       minimum before it, so the rows are in the same order however the run is cut */
    pk_connect_opts cur = rc == PK_OK ? *o : pk_connect_opts_default();
    for (int first = 1; rc == PK_OK; first = 0) {
        pk_connect_stats pass;
        rc = run_pass(path, &cur, cb, ctx, &pass, err);
        pk_connect_passes_add(&tot, &pass, first);
        if (rc != PK_OK || !pk_connect_passes_next(o, &tot, &pass, &cur))
            break;
    }
    pk_blas_threads_set(blas_before);
    tot.seconds = pk_clock_seconds() - t0;
    if (stats)
        *stats = tot;
    return rc;
}
