/* pucker connect (connect.h): for every minimum of a catalog and each symmetry-inequivalent move
 * (a single spin flip, a pair of neighbouring spins, a row of spins along a superlattice
 * direction), an index-1 saddle by min-mode following (saddle.c), both minima identified with
 * catalog minima, one durable row per search in the catalog's network (network.h). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "landscape/connect_internal.h"
#include "landscape/landscape_internal.h"
#include "pucker/catalog.h"
#include "pucker/connect.h"
#include "pucker/observe.h"
#include "pucker/relax.h"
#include "pucker/spins.h"
#include "pucker/supercell.h"
#include "util/threads_internal.h"
#include "util/util_internal.h"

/* -- the encoding of moves (connect.h) -- */

#define MOVE_KIND_SHIFT 40
#define MOVE_PART_SHIFT 20
#define MOVE_PART_MASK ((INT64_C(1) << MOVE_PART_SHIFT) - 1)

int64_t pk_move_encode(pk_move_kind kind, int64_t a, int64_t b)
{
    return ((int64_t)kind << MOVE_KIND_SHIFT) | ((a & MOVE_PART_MASK) << MOVE_PART_SHIFT) |
           (b & MOVE_PART_MASK);
}

int pk_move_decode(int64_t move, pk_move_kind *kind, int64_t *a, int64_t *b, pk_err *err)
{
    int64_t k = move >> MOVE_KIND_SHIFT;
    if (move < 0 || k > PK_MOVE_PATH)
        return pk_err_set(err, PK_EINVAL, "move %lld is not a valid move code", (long long)move);
    *kind = (pk_move_kind)k;
    *a = (move >> MOVE_PART_SHIFT) & MOVE_PART_MASK;
    *b = move & MOVE_PART_MASK;
    if (k == PK_MOVE_SINGLE && *a != 0)
        return pk_err_set(err, PK_EINVAL, "move %lld is not a valid move code", (long long)move);
    return PK_OK;
}

void pk_move_format(int64_t move, char *out, size_t cap)
{
    pk_move_kind k = PK_MOVE_SINGLE;
    int64_t a = 0, b = 0;
    if (pk_move_decode(move, &k, &a, &b, NULL) != PK_OK)
        snprintf(out, cap, "move %lld", (long long)move);
    else if (k == PK_MOVE_SINGLE)
        snprintf(out, cap, "flip %lld", (long long)b);
    else if (k == PK_MOVE_PAIR)
        snprintf(out, cap, "pair %lld,%lld", (long long)a, (long long)b);
    else if (k == PK_MOVE_ROW)
        snprintf(out, cap, "row %lld dir %lld", (long long)b, (long long)a);
    else
        snprintf(out, cap, "path to %lld band %lld", (long long)a, (long long)b);
}

int pk_move_parse_kinds(const char *text, unsigned *mask, pk_err *err)
{
    static const char *names[] = {"single", "pair", "row"};
    unsigned m = 0;
    const char *p = text ? text : "";
    if (!*p)
        return pk_err_set(err, PK_EINVAL, "moves: an empty list (want single, pair and/or row)");
    while (*p) {
        size_t len = strcspn(p, ",");
        size_t k = 0;
        while (k < 3 && !(strlen(names[k]) == len && strncmp(p, names[k], len) == 0))
            k++;
        if (k == 3)
            return pk_err_set(err, PK_EINVAL,
                              "moves: unknown move '%.*s' (want single, pair and/or row)", (int)len,
                              p);
        m |= 1u << k;
        p += len;
        if (*p == ',' && !*++p)
            return pk_err_set(err, PK_EINVAL, "moves: '%s' ends in a comma", text);
    }
    *mask = m;
    return PK_OK;
}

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

/* One inequivalent move of a minimum: its code (connect.h), the impurities it flips, and how many
 * flip sets of its kind give an equivalent flipped pattern. */
typedef struct {
    int64_t code;
    size_t *flips, n_flips;
    size_t n_equiv;
} cmove;

/* One catalog minimum as the run needs it (the catalog is closed before the network opens). */
typedef struct {
    pk_model *m;
    double *x;
    signed char *spins;
    size_t n_imp, n_dof;
    double e_per_imp;
    double mag, flat; /* |n_up - n_down| / N and n_flat / N */
    cmove *moves;
    size_t n_moves;
} cmin;

typedef struct {
    cmin *mins;
    size_t n_min;
    pk_catalog_params params;
} cset;

static void cset_free(cset *s)
{
    for (size_t j = 0; s->mins && j < s->n_min; j++) {
        pk_model_destroy(s->mins[j].m);
        free(s->mins[j].x);
        free(s->mins[j].spins);
        for (size_t q = 0; s->mins[j].moves && q < s->mins[j].n_moves; q++)
            free(s->mins[j].moves[q].flips);
        free(s->mins[j].moves);
    }
    free(s->mins);
    s->mins = NULL;
}

static void fractions(const signed char *sp, size_t n, double *mag, double *flat)
{
    long up = 0, down = 0, fl = 0;
    for (size_t q = 0; q < n; q++)
        up += sp[q] > 0, down += sp[q] < 0, fl += sp[q] == 0;
    *mag = n ? fabs((double)(up - down)) / (double)n : 0.0;
    *flat = n ? (double)fl / (double)n : 0.0;
}

/* The nearest-neighbour directions of the superlattice (superlattice coordinates): b1, b2 and,
 * on the triangular one (|u b1 + v b2|^2 = u^2 + uv + v^2), b1 - b2. */
static size_t directions(pk_lattice_kind kind, long d[3][2])
{
    d[0][0] = 1, d[0][1] = 0;
    d[1][0] = 0, d[1][1] = 1;
    d[2][0] = 1, d[2][1] = -1;
    return kind == PK_LATTICE_TRI ? 3 : 2;
}

/* The move list being built for one minimum: flip sets seen (as 0/1 masks, so a set reached twice
 * on a small cell counts once) and the flipped keys of the moves kept. */
typedef struct {
    cmin *c;
    size_t cap_moves, kind_start; /* moves of the current kind start at kind_start */
    char *keys;                   /* cap_moves keys of key_cap bytes */
    size_t key_cap;
    unsigned char *masks; /* cap_moves masks of n_imp bytes (all kinds) */
    size_t n_masks;
    signed char *s;
} mlist;

/* Add flip set fl[0..nf) as a move of code `code`, unless the same set was seen; a set whose
 * flipped pattern has the key of an earlier move of the same kind adds to its n_equiv. */
static int add_move(mlist *L, int64_t code, const size_t *fl, size_t nf, pk_err *err)
{
    cmin *c = L->c;
    size_t n = c->n_imp;
    if (L->n_masks == L->cap_moves) {
        size_t cap = 2 * L->cap_moves + 8;
        cmove *mv = realloc(c->moves, cap * sizeof *mv);
        if (mv)
            c->moves = mv;
        char *k = mv ? realloc(L->keys, cap * L->key_cap) : NULL;
        if (k)
            L->keys = k;
        unsigned char *ms = k ? realloc(L->masks, cap * (n ? n : 1)) : NULL;
        if (!ms)
            return pk_err_set(err, PK_ENOMEM, "out of memory listing the moves");
        L->masks = ms;
        L->cap_moves = cap;
    }
    unsigned char *mask = L->masks + L->n_masks * n;
    memset(mask, 0, n);
    for (size_t t = 0; t < nf; t++) {
        if (c->spins[fl[t]] == 0)
            return PK_OK; /* flat impurities are not flipped */
        mask[fl[t]] = 1;
    }
    for (size_t k = 0; k < L->n_masks; k++)
        if (memcmp(L->masks + k * n, mask, n) == 0)
            return PK_OK;
    L->n_masks++;
    memcpy(L->s, c->spins, n);
    for (size_t t = 0; t < nf; t++)
        L->s[fl[t]] = (signed char)-L->s[fl[t]];
    char *key = L->keys + c->n_moves * L->key_cap;
    int rc = pk_pattern_key(c->m, L->s, key, L->key_cap, err);
    if (rc != PK_OK)
        return rc;
    for (size_t k = L->kind_start; k < c->n_moves; k++)
        if (strcmp(L->keys + k * L->key_cap, key) == 0) {
            c->moves[k].n_equiv++;
            return PK_OK;
        }
    cmove *mv = &c->moves[c->n_moves];
    mv->flips = malloc(nf * sizeof *mv->flips);
    if (!mv->flips)
        return pk_err_set(err, PK_ENOMEM, "out of memory listing the moves");
    memcpy(mv->flips, fl, nf * sizeof *fl);
    mv->n_flips = nf;
    mv->code = code;
    mv->n_equiv = 1;
    c->n_moves++;
    return PK_OK;
}

/* The inequivalent moves of minimum c of the kinds in mask, in the order singles (by impurity),
 * pairs (by first impurity, then direction), rows (by direction, then lowest impurity): flip sets
 * whose flipped patterns share a canonical key are one move (the first), counted n_equiv times.
 * A pair is an impurity and its neighbour along a direction; a row is the orbit of an impurity
 * under the translation by a direction in the cell, kept when it has more than two impurities
 * (shorter ones are singles and pairs). Flat impurities are not flipped. */
static int moves_of(cmin *c, unsigned mask, pk_err *err)
{
    size_t n = c->n_imp;
    mlist L = {c, 0, 0, NULL, pk_pattern_key_cap(n), NULL, 0, malloc(n ? n : 1)};
    size_t *fl = malloc((n ? n : 1) * sizeof *fl);
    c->moves = NULL;
    c->n_moves = 0;
    int rc = L.s && fl ? PK_OK : pk_err_set(err, PK_ENOMEM, "out of memory listing the moves");
    pk_superlattice sl;
    pk_hnf h = {1, 0, 1};
    long d[3][2];
    size_t n_dir = 0;
    if (rc == PK_OK && (mask & (PK_MOVES_PAIR | PK_MOVES_ROW))) {
        rc = pk_superlattice_of_model(c->m, &sl, &h, err);
        n_dir = rc == PK_OK ? directions(sl.kind, d) : 0;
    }
    if (rc == PK_OK && (mask & PK_MOVES_SINGLE))
        for (size_t i = 0; rc == PK_OK && i < n; i++)
            rc = add_move(&L, pk_move_encode(PK_MOVE_SINGLE, 0, (int64_t)i), &i, 1, err);
    L.kind_start = c->n_moves;
    if (rc == PK_OK && (mask & PK_MOVES_PAIR))
        for (size_t i = 0; rc == PK_OK && i < n; i++)
            for (size_t k = 0; rc == PK_OK && k < n_dir; k++) {
                long u = (long)i / h.r, v = (long)i % h.r;
                size_t j = pk_hnf_index(h, u + d[k][0], v + d[k][1]);
                if (j == i)
                    continue;
                fl[0] = i < j ? i : j;
                fl[1] = i < j ? j : i;
                rc = add_move(&L, pk_move_encode(PK_MOVE_PAIR, (int64_t)fl[0], (int64_t)fl[1]), fl,
                              2, err);
            }
    L.kind_start = c->n_moves;
    if (rc == PK_OK && (mask & PK_MOVES_ROW))
        for (size_t k = 0; rc == PK_OK && k < n_dir; k++)
            for (size_t i = 0; rc == PK_OK && i < n; i++) {
                long u = (long)i / h.r, v = (long)i % h.r;
                size_t nf = 0, lowest = i;
                for (size_t j = i; nf == 0 || j != i;) {
                    fl[nf++] = j;
                    lowest = j < lowest ? j : lowest;
                    u += d[k][0], v += d[k][1];
                    j = pk_hnf_index(h, u, v);
                }
                if (lowest != i || nf <= 2)
                    continue; /* each row once, from its lowest impurity */
                rc = add_move(&L, pk_move_encode(PK_MOVE_ROW, (int64_t)k, (int64_t)i), fl, nf, err);
            }
    free(L.keys);
    free(L.masks);
    free(L.s);
    free(fl);
    return rc;
}

static int load_catalog(const char *path, unsigned mask, size_t max_imp, cset *out, pk_err *err)
{
    pk_catalog *c = pk_catalog_open_read(path, err);
    if (!c)
        return err ? err->code : PK_EFORMAT;
    out->params = *pk_catalog_get_params(c);
    out->n_min = pk_catalog_n_minima(c);
    out->mins = calloc(out->n_min ? out->n_min : 1, sizeof *out->mins);
    int rc = out->mins ? PK_OK : pk_err_set(err, PK_ENOMEM, "out of memory reading '%s'", path);
    if (rc == PK_OK && out->params.imp_kind != PK_IMP_ARRAY &&
        out->params.imp_kind != PK_IMP_SINGLE)
        rc = pk_err_set(err, PK_EINVAL, "'%s' is a catalog without an impurity array", path);
    for (size_t j = 0; rc == PK_OK && j < out->n_min; j++) {
        pk_catalog_minimum mn;
        pk_catalog_entry e;
        cmin *cm = &out->mins[j];
        rc = pk_catalog_get_minimum(c, j, &mn, err);
        if (rc == PK_OK)
            rc = pk_catalog_get_record(c, mn.record, &e, err);
        if (rc != PK_OK)
            break;
        cm->m = pk_catalog_record_model(c, mn.record, err);
        if (!cm->m) {
            rc = err ? err->code : PK_EINVAL;
            break;
        }
        cm->n_imp = pk_model_n_impurities(cm->m);
        cm->n_dof = pk_model_n_dof(cm->m);
        cm->e_per_imp = mn.energy_per_impurity;
        cm->x = malloc(cm->n_dof * sizeof *cm->x);
        cm->spins = malloc(cm->n_imp ? cm->n_imp : 1);
        if (!cm->x || !cm->spins) {
            rc = pk_err_set(err, PK_ENOMEM, "out of memory reading minimum %zu", j);
            break;
        }
        if (!e.final_pattern || strlen(e.final_pattern) != cm->n_imp) {
            rc = pk_err_set(err, PK_EFORMAT, "minimum %zu of '%s' has no final pattern", j, path);
            break;
        }
        for (size_t q = 0; q < cm->n_imp; q++)
            cm->spins[q] = e.final_pattern[q] == '+' ? 1 : e.final_pattern[q] == '-' ? -1 : 0;
        fractions(cm->spins, cm->n_imp, &cm->mag, &cm->flat);
        rc = pk_catalog_read_coords(c, mn.record, cm->x, cm->n_dof, err);
        /* a minimum left out has no moves */
        if (rc == PK_OK && !(max_imp && cm->n_imp > max_imp))
            rc = moves_of(cm, mask, err);
    }
    pk_catalog_destroy(c);
    return rc;
}

/* The catalog minimum that side (energy e of its model with n_imp impurities, signs sp) is, or
 * -1. The start j0 is decided by the search itself (is_start). */
static long match(const cset *s, size_t j0, int is_start, double e, size_t n_imp,
                  const signed char *sp)
{
    if (is_start)
        return (long)j0;
    if (!sp || n_imp == 0)
        return -1;
    double epi = e / (double)n_imp, mag, flat;
    fractions(sp, n_imp, &mag, &flat);
    const pk_catalog_params *p = &s->params;
    for (size_t k = 0; k < s->n_min; k++) {
        const cmin *c = &s->mins[k];
        double tol = p->dedup_atol + p->dedup_rtol * fmax(fabs(epi), fabs(c->e_per_imp));
        /* sign fractions are ratios of small integers: equal ones agree to round-off */
        if (fabs(epi - c->e_per_imp) <= tol && fabs(mag - c->mag) < 1e-12 &&
            fabs(flat - c->flat) < 1e-12)
            return (long)k;
    }
    return -1;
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
    cset cs;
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
    cset_free(&job->cs);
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
    rc = load_catalog(path, o->moves, o->max_impurities, &job->cs, err);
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
    cset *cs = &job->cs;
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
        const cmin *cm = &cs->mins[job->item_min[k]];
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
    cmin *cm = &job->cs.mins[j];
    const cmove *mv = &cm->moves[job->item_move[item]];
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
            *id[k] =
                proved ? match(&job->cs, j, is_start[k], side[k]->energy, cm->n_imp, sp[k]) : -1;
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

/* -- between two given minima: CI-NEB, refined, descended, recursively (connect.h) -- */

pk_connect_between_opts pk_connect_between_opts_default(void)
{
    pk_connect_between_opts o;
    o.neb = pk_neb_opts_default();
    /* --between leaves an index-2 band end itself (along its lowest mode, then through the
     * band's images, recursively): the band's own escape would hide that point from it */
    o.neb.escape = 0;
    o.saddle = pk_saddle_opts_default();
    o.max_bands = 8;
    return o;
}

/* A minimum known to one --between run: on the common cell, its catalog id (or -1). */
typedef struct {
    double *x;
    long id;
    double energy;
} kmin;

typedef struct {
    const cset *cs;
    size_t i_from, j_to, n_imp, n_dof, n_nodes;
    const pk_model *m;
    const pk_connect_between_opts *o;
    lsc_core core;
    pk_neb *neb;
    pk_ws_cells *ws;
    double *mode, *heights;
    signed char *spins;
    kmin *k;
    size_t n_k, cap_k;
    int n_bands;
    size_t seq, n_stored; /* rows of this run so far; rows stored before (skipped) */
    pk_network *net;
    pk_connect_progress cb;
    void *ctx;
    pk_connect_between_stats *st;
} bctx;

/* Relax x to a minimum (pk_relax, then Newton), prove it. *ok: a converged proved minimum. */
static int settle(bctx *b, double *x, pk_point_info *info, int *ok, pk_err *err)
{
    lsc_core *c = &b->core;
    pk_relax_opts ro = pk_relax_opts_default();
    ro.grad_tol = b->o->saddle.relax_tol;
    ro.threads = b->o->saddle.threads;
    pk_relax_result rr;
    int rc = pk_relax(c->m, x, &ro, &rr, err);
    int nc = 0, it = 0;
    if (rc == PK_OK)
        rc = lsc_refine(c, x, &b->o->saddle.newton, &nc, &it, err);
    if (rc == PK_OK)
        rc = lsc_prove(c, x, b->o->saddle.newton.fixed_node, info, NULL, err);
    *ok = rc == PK_OK && nc && info->index == 0 && info->index_exact && info->n_zero == 0;
    return rc;
}

/* The signs of the impurities of state x (pk_spins_classify) into b->spins. */
static int classify(bctx *b, const double *x, pk_err *err)
{
    pk_observables obs;
    pk_classify_opts co = pk_classify_opts_default();
    pk_classify_result cr;
    int rc = pk_observe(b->m, b->ws, x, &obs, b->heights, NULL, NULL, err);
    return rc == PK_OK
               ? pk_spins_classify(b->m, b->heights, NULL, &co, b->spins, NULL, NULL, 0, &cr, err)
               : rc;
}

/* The known minimum x is (max |dx| < same_tol after removing the translation), or a new entry:
 * its catalog id by match(). Returns the entry, or -1 (out of memory). */
static long known(bctx *b, const double *x, double energy, pk_err *err)
{
    for (size_t q = 0; q < b->n_k; q++)
        if (lsc_distance(b->n_nodes, b->k[q].x, x) < b->o->saddle.same_tol)
            return (long)q;
    if (b->n_k == b->cap_k) {
        size_t cap = 2 * b->cap_k + 4;
        kmin *k = realloc(b->k, cap * sizeof *k);
        if (!k)
            return pk_err_set(err, PK_ENOMEM, "out of memory"), -1;
        b->k = k;
        b->cap_k = cap;
    }
    kmin *e = &b->k[b->n_k];
    e->x = malloc(b->n_dof * sizeof *e->x);
    if (!e->x)
        return pk_err_set(err, PK_ENOMEM, "out of memory"), -1;
    memcpy(e->x, x, b->n_dof * sizeof *x);
    e->energy = energy;
    e->id =
        classify(b, x, err) == PK_OK ? match(b->cs, b->i_from, 0, energy, b->n_imp, b->spins) : -1;
    return (long)b->n_k++;
}

/* Store row r (with coordinates xs or NULL) unless an earlier run stored it (the same row: the
 * run is deterministic). */
static int put_row(bctx *b, pk_saddle_rec *r, const double *xs, pk_err *err)
{
    r->move = pk_move_encode(PK_MOVE_PATH, (int64_t)b->j_to, (int64_t)b->seq);
    size_t s = b->seq++;
    if (s < b->n_stored)
        return PK_OK;
    int rc = pk_network_append(b->net, r, xs, err);
    if (rc == PK_OK && b->cb)
        b->cb(b->ctx, b->seq, 0, r);
    return rc;
}

static int join(bctx *b, size_t ka, size_t kb, int *joined, pk_err *err);

/* A band that found no index-1 saddle (a concerted move over a higher-index point): its interior
 * images relaxed downhill, from the highest outwards (i_top, i_top - 1, i_top + 1, ...), until
 * one gives a minimum that is neither end; then ka is joined to it and it to kb. */
static int via_top(bctx *b, size_t ka, size_t kb, int i_top, int *joined, pk_err *err)
{
    double *x = malloc(b->n_dof * sizeof *x);
    if (!x)
        return pk_err_set(err, PK_ENOMEM, "out of memory");
    int n_img = pk_neb_n_images(b->neb), rc = PK_OK;
    long km = -2;
    /* first the point the band's top was refined to, left along -/+ its lowest mode (at a
     * symmetric higher-index point the band cannot leave by itself), then the images */
    const double *xt = pk_neb_saddle(b->neb);
    pk_point_info ti;
    int has_mode =
        xt && lsc_prove(&b->core, xt, b->o->saddle.newton.fixed_node, &ti, b->mode, err) == PK_OK &&
        ti.lowest_eigenvalue < 0.0;
    double h = has_mode ? b->o->saddle.descent_step / lsc_max_abs(b->n_dof, b->mode) : 0.0;
    for (int t = has_mode ? -2 : 0; rc == PK_OK && km < 0 && t < 2 * n_img; t++) {
        int i = i_top + (t % 2 ? -(t + 1) / 2 : t / 2);
        if (t < 0) {
            for (size_t q = 0; q < b->n_dof; q++)
                x[q] = xt[q] + (t == -2 ? -h : h) * b->mode[q];
        } else if (i <= 0 || i >= n_img - 1)
            continue;
        else
            memcpy(x, pk_neb_image(b->neb, i), b->n_dof * sizeof *x);
        pk_point_info info;
        int ok = 0;
        rc = settle(b, x, &info, &ok, err);
        if (rc == PK_OK && ok) {
            km = known(b, x, info.energy, err);
            if (km == -1)
                rc = err ? err->code : PK_ENOMEM;
            else if ((size_t)km == ka || (size_t)km == kb)
                km = -2;
        }
    }
    free(x);
    if (rc != PK_OK || km < 0)
        return rc;
    int ja = 0, jb = 0;
    rc = join(b, ka, (size_t)km, &ja, err);
    if (rc == PK_OK && ja)
        rc = join(b, (size_t)km, kb, &jb, err);
    *joined = ja && jb;
    return rc;
}

/* Join known minima ka and kb: one band, its climbing image refined and proved, descended to
 * both sides; sides that are not ka and kb are joined to them in turn. *joined on success. */
static int join(bctx *b, size_t ka, size_t kb, int *joined, pk_err *err)
{
    *joined = 0;
    if (b->n_bands >= b->o->max_bands)
        return PK_OK;
    b->n_bands++;
    b->st->n_bands++;
    pk_neb_result nr;
    pk_err e2 = {0, ""};
    int rc = pk_neb_run(b->neb, b->k[ka].x, b->k[kb].x, &nr, &e2);
    if (rc == PK_ENOMEM || rc == PK_ELIB)
        return pk_err_set(err, rc, "%s", e2.msg);
    pk_saddle_rec r;
    memset(&r, 0, sizeof r);
    r.minimum_from = (int64_t)b->i_from;
    r.n_equivalent = 1;
    snprintf(r.method, sizeof r.method, "neb");
    r.min_a = r.min_b = -1;
    r.energy = r.max_grad = r.lowest_eigenvalue = r.ln_prod_positive = NAN;
    r.energy_a = r.energy_b = r.barrier_a = r.barrier_b = r.ln_prod_a = r.ln_prod_b = NAN;
    r.index = -1;
    r.status = rc == PK_OK ? (int64_t)nr.status : (int64_t)PK_LANDSCAPE_NOT_CONVERGED;
    if (r.status != PK_LANDSCAPE_SADDLE) {
        if (rc == PK_OK) {
            r.energy = nr.saddle.energy;
            r.max_grad = nr.saddle.max_grad;
            r.index = nr.saddle.index;
            r.index_exact = nr.saddle.index_exact;
        }
        rc = put_row(b, &r, NULL, err);
        if (rc != PK_OK || nr.i_climb <= 0 || nr.i_climb >= pk_neb_n_images(b->neb) - 1)
            return rc;
        return via_top(b, ka, kb, nr.i_climb, joined, err);
    }
    /* -- the saddle, its mode, the two sides -- */
    const double *xs = pk_neb_saddle(b->neb);
    pk_point_info si;
    rc = lsc_prove(&b->core, xs, b->o->saddle.newton.fixed_node, &si, b->mode, err);
    if (rc != PK_OK)
        return rc;
    r.energy = si.energy;
    r.max_grad = si.max_grad;
    r.lowest_eigenvalue = si.lowest_eigenvalue;
    r.ln_prod_positive = si.ln_prod_positive;
    r.index = si.index;
    r.index_exact = si.index_exact;
    double *side[2] = {malloc(b->n_dof * sizeof(double)), malloc(b->n_dof * sizeof(double))};
    long ks[2] = {-1, -1};
    int proved[2] = {0, 0};
    pk_point_info inf[2];
    double h = b->o->saddle.descent_step / lsc_max_abs(b->n_dof, b->mode);
    if (!side[0] || !side[1])
        rc = pk_err_set(err, PK_ENOMEM, "out of memory");
    for (int s = 0; rc == PK_OK && s < 2; s++) {
        for (size_t q = 0; q < b->n_dof; q++)
            side[s][q] = xs[q] + (s ? h : -h) * b->mode[q];
        rc = settle(b, side[s], &inf[s], &proved[s], err);
        if (rc == PK_OK && proved[s] && !(si.energy - inf[s].energy >= 0.0))
            proved[s] = 0;
        if (rc == PK_OK && proved[s]) {
            ks[s] = known(b, side[s], inf[s].energy, err);
            if (ks[s] < 0)
                rc = err ? err->code : PK_ENOMEM;
        }
    }
    if (rc == PK_OK) {
        int64_t *id[2] = {&r.min_a, &r.min_b}, *ex[2] = {&r.index_exact_a, &r.index_exact_b};
        double *en[2] = {&r.energy_a, &r.energy_b}, *ba[2] = {&r.barrier_a, &r.barrier_b},
               *lp[2] = {&r.ln_prod_a, &r.ln_prod_b};
        for (int s = 0; s < 2; s++) {
            *ex[s] = proved[s];
            *en[s] = inf[s].energy;
            *lp[s] = inf[s].ln_prod_positive;
            *ba[s] = proved[s] ? si.energy - inf[s].energy : NAN;
            *id[s] = proved[s] ? b->k[ks[s]].id : -1;
            if (proved[s] && *id[s] < 0)
                b->st->n_unmatched++;
        }
        r.n_dof = (int64_t)b->n_dof;
        b->st->n_saddles++;
        rc = put_row(b, &r, xs, err);
    }
    free(side[0]);
    free(side[1]);
    if (rc != PK_OK || !proved[0] || !proved[1])
        return rc;
    /* -- the sides in the order of the ends they are nearer to -- */
    size_t p = (size_t)ks[0], q = (size_t)ks[1];
    double straight = lsc_distance(b->n_nodes, b->k[p].x, b->k[ka].x) +
                      lsc_distance(b->n_nodes, b->k[q].x, b->k[kb].x),
           crossed = lsc_distance(b->n_nodes, b->k[q].x, b->k[ka].x) +
                     lsc_distance(b->n_nodes, b->k[p].x, b->k[kb].x);
    if (crossed < straight) {
        size_t t = p;
        p = q;
        q = t;
    }
    if (p == q)
        return PK_OK; /* the saddle joins a minimum to itself: this band does not join them */
    int ja = p == ka, jb = q == kb;
    if (!ja && (rc = join(b, ka, p, &ja, err)) != PK_OK)
        return rc;
    if (ja && !jb && (rc = join(b, q, kb, &jb, err)) != PK_OK)
        return rc;
    *joined = ja && jb;
    return PK_OK;
}

/* Bring minimum j onto the cell of minimum i: its stored state when the cells are the same,
 * otherwise its pattern laid on i's cell (pk_pattern_lay), displaced by dz, relaxed and proved;
 * it must come back to j's energy per impurity and signs. x: n_dof of i's model. */
static int onto_cell(bctx *b, const cset *cs, size_t i, size_t j, double *x, pk_err *err)
{
    const cmin *ci = &cs->mins[i], *cj = &cs->mins[j];
    pk_superlattice sl;
    pk_hnf hi, hj;
    int rc = pk_superlattice_of_model(ci->m, &sl, &hi, err);
    if (rc == PK_OK)
        rc = pk_superlattice_of_model(cj->m, &sl, &hj, err);
    if (rc != PK_OK)
        return rc;
    if (hi.p == hj.p && hi.q == hj.q && hi.r == hj.r && ci->n_dof == cj->n_dof) {
        memcpy(x, cj->x, ci->n_dof * sizeof *x);
    } else {
        if (pk_pattern_lay(hj, cj->spins, hi, sl.lattice_ops, sl.n_lattice_ops, b->spins) < 0)
            return pk_err_set(err, PK_EINVAL,
                              "minimum %zu (cell %ld,%ld,%ld) cannot be laid on the cell "
                              "%ld,%ld,%ld of minimum %zu",
                              j, hj.p, hj.q, hj.r, hi.p, hi.q, hi.r, i);
        pk_model_reference_state(ci->m, x);
        pk_spins_apply(ci->m, b->spins, cs->params.dz, x);
    }
    pk_point_info info;
    int ok = 0;
    rc = settle(b, x, &info, &ok, err);
    if (rc != PK_OK)
        return rc;
    double epi = info.energy / (double)ci->n_imp;
    double tol =
        cs->params.dedup_atol + cs->params.dedup_rtol * fmax(fabs(epi), fabs(cj->e_per_imp));
    if (!ok || !(fabs(epi - cj->e_per_imp) <= tol))
        return pk_err_set(err, PK_EINVAL,
                          "minimum %zu laid on the cell of minimum %zu does not relax back to "
                          "itself (energy per impurity %.12g, want %.12g)",
                          j, i, epi, cj->e_per_imp);
    return PK_OK;
}

int pk_connect_between(const char *path, size_t i, size_t j, const pk_connect_between_opts *o,
                       pk_connect_progress cb, void *ctx, pk_connect_between_stats *stats,
                       pk_err *err)
{
    double t0 = pk_clock_seconds();
    pk_connect_between_stats st = {0};
    if (!o)
        return pk_err_set(err, PK_EINVAL, "connect options are NULL");
    if (o->max_bands < 1)
        return pk_err_set(err, PK_EINVAL, "max_bands must be >= 1 (got %d)", o->max_bands);
    int rc = pk_neb_opts_check(&o->neb, err);
    if (rc == PK_OK)
        rc = pk_saddle_opts_check(&o->saddle, err);
    if (rc != PK_OK)
        return rc;
    cset cs = {0};
    rc = load_catalog(path, 0, 0, &cs, err);
    if (rc == PK_OK && (i >= cs.n_min || j >= cs.n_min))
        rc = pk_err_set(err, PK_EINVAL,
                        "--between %zu,%zu: no minimum %zu (the catalog has %zu, "
                        "0..%zu)",
                        i, j, i >= cs.n_min ? i : j, cs.n_min, cs.n_min ? cs.n_min - 1 : 0);
    if (rc == PK_OK && i == j)
        rc = pk_err_set(err, PK_EINVAL, "--between %zu,%zu: the two minima are the same", i, j);
    bctx b;
    memset(&b, 0, sizeof b);
    b.o = o;
    b.st = &st;
    b.cb = cb;
    b.ctx = ctx;
    b.cs = &cs;
    b.i_from = i;
    b.j_to = j;
    double *xj = NULL;
    int core_ok = 0;
    if (rc == PK_OK) {
        const cmin *ci = &cs.mins[i];
        b.m = ci->m;
        b.n_imp = ci->n_imp;
        b.n_dof = ci->n_dof;
        b.n_nodes = pk_model_n_nodes(ci->m);
        rc = lsc_core_init(&b.core, ci->m, o->saddle.threads, err);
        core_ok = rc == PK_OK;
    }
    if (rc == PK_OK) {
        b.ws = pk_ws_cells_create(b.m, err);
        b.neb = b.ws ? pk_neb_create(b.m, &o->neb, err) : NULL;
        b.mode = malloc(b.n_dof * sizeof *b.mode);
        b.heights = malloc((b.n_imp ? b.n_imp : 1) * sizeof *b.heights);
        b.spins = malloc(b.n_imp ? b.n_imp : 1);
        xj = malloc(b.n_dof * sizeof *xj);
        if (!b.ws || !b.neb)
            rc = err ? err->code : PK_ENOMEM;
        else if (!b.mode || !b.heights || !b.spins || !xj)
            rc = pk_err_set(err, PK_ENOMEM, "out of memory");
    }
    if (rc == PK_OK)
        rc = onto_cell(&b, &cs, i, j, xj, err);
    /* -- the network: only now, so that bad input leaves the file untouched -- */
    if (rc == PK_OK) {
        b.net = pk_network_open(path, 2 * (size_t)o->max_bands, 2 * (size_t)o->max_bands * b.n_dof,
                                err);
        if (!b.net)
            rc = err ? err->code : PK_EIO;
    }
    if (rc == PK_OK) {
        for (size_t r = 0; r < pk_network_n_saddles(b.net); r++) {
            pk_saddle_rec row;
            pk_network_get_saddle(b.net, r, &row, NULL);
            pk_move_kind k;
            int64_t a, bb;
            if (row.minimum_from == (int64_t)i &&
                pk_move_decode(row.move, &k, &a, &bb, NULL) == PK_OK && k == PK_MOVE_PATH &&
                a == (int64_t)j)
                b.n_stored++;
        }
        st.n_done = b.n_stored;
        rc = pk_network_reserve(b.net, (size_t)o->max_bands, (size_t)o->max_bands * b.n_dof, err);
    }
    long ka = -1, kb = -1;
    if (rc == PK_OK) {
        ka = known(&b, cs.mins[i].x, cs.mins[i].e_per_imp * (double)b.n_imp, err);
        kb = ka >= 0 ? known(&b, xj, cs.mins[j].e_per_imp * (double)b.n_imp, err) : -1;
        if (ka < 0 || kb < 0)
            rc = err ? err->code : PK_ENOMEM;
        else if (ka == kb)
            rc = pk_err_set(err, PK_EINVAL,
                            "--between %zu,%zu: minimum %zu on the cell of %zu is the same "
                            "state as %zu",
                            i, j, j, i, i);
    }
    if (rc == PK_OK) {
        b.k[ka].id = (long)i; /* the ends are the catalog minima asked for */
        b.k[kb].id = (long)j;
        int joined = 0;
        rc = join(&b, (size_t)ka, (size_t)kb, &joined, err);
        st.joined = joined;
        st.n_minima_found = b.n_k - 2;
    }
    st.n_rows = b.seq;
    pk_network_close(b.net);
    pk_neb_destroy(b.neb);
    pk_ws_cells_destroy(b.ws);
    if (core_ok)
        lsc_core_free(&b.core);
    for (size_t q = 0; q < b.n_k; q++)
        free(b.k[q].x);
    free(b.k);
    free(b.mode);
    free(b.heights);
    free(b.spins);
    free(xj);
    cset_free(&cs);
    st.seconds = pk_clock_seconds() - t0;
    if (stats)
        *stats = st;
    return rc;
}
