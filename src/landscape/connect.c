/* pucker connect (connect.h): for every minimum of a catalog and each symmetry-inequivalent
 * single spin flip, an index-1 saddle by min-mode following (saddle.c), both minima identified
 * with catalog minima, one durable row per search in the catalog's network (network.h). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pucker/catalog.h"
#include "pucker/connect.h"
#include "pucker/spins.h"
#include "pucker/supercell.h"
#include "util/util_internal.h"

pk_connect_opts pk_connect_opts_default(void)
{
    pk_connect_opts o;
    o.saddle = pk_saddle_opts_default();
    o.rerun_failures = 0;
    o.max_searches = 0;
    return o;
}

/* One catalog minimum as the run needs it (the catalog is closed before the network opens). */
typedef struct {
    pk_model *m;
    double *x;
    signed char *spins;
    size_t n_imp, n_dof;
    double e_per_imp;
    double mag, flat; /* |n_up - n_down| / N and n_flat / N */
    size_t *moves, *n_equiv, n_moves;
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
        free(s->mins[j].moves);
        free(s->mins[j].n_equiv);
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

/* The inequivalent single flips of minimum c: flips whose flipped patterns share a canonical key
 * are one move (the first impurity), counted n_equiv times. Flat impurities are not flipped. */
static int moves_of(cmin *c, pk_err *err)
{
    size_t n = c->n_imp, cap = pk_pattern_key_cap(n);
    char *keys = calloc(n ? n : 1, cap);
    signed char *s = malloc(n ? n : 1);
    c->moves = calloc(n ? n : 1, sizeof *c->moves);
    c->n_equiv = calloc(n ? n : 1, sizeof *c->n_equiv);
    int rc = PK_OK;
    if (!keys || !s || !c->moves || !c->n_equiv)
        rc = pk_err_set(err, PK_ENOMEM, "out of memory listing the moves");
    c->n_moves = 0;
    for (size_t i = 0; rc == PK_OK && i < n; i++) {
        if (c->spins[i] == 0)
            continue;
        memcpy(s, c->spins, n);
        s[i] = (signed char)-s[i];
        char *key = keys + c->n_moves * cap;
        rc = pk_pattern_key(c->m, s, key, cap, err);
        if (rc != PK_OK)
            break;
        size_t k = 0;
        while (k < c->n_moves && strcmp(keys + k * cap, key) != 0)
            k++;
        if (k < c->n_moves)
            c->n_equiv[k]++;
        else {
            c->moves[c->n_moves] = i;
            c->n_equiv[c->n_moves++] = 1;
        }
    }
    free(keys);
    free(s);
    return rc;
}

static int load_catalog(const char *path, cset *out, pk_err *err)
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
        if (rc == PK_OK)
            rc = moves_of(cm, err);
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
static int stored(const pk_network *net, size_t j, size_t move, int *failed)
{
    int found = 0;
    for (size_t i = 0; i < pk_network_n_saddles(net); i++) {
        pk_saddle_rec r;
        pk_network_get_saddle(net, i, &r, NULL);
        if (r.minimum_from == (int64_t)j && r.move == (int64_t)move) {
            found = 1;
            *failed = r.status != PK_LANDSCAPE_SADDLE;
        }
    }
    return found;
}

int pk_connect_run(const char *path, const pk_connect_opts *o, pk_connect_progress cb, void *ctx,
                   pk_connect_stats *stats, pk_err *err)
{
    double t0 = pk_clock_seconds();
    pk_connect_stats st = {0};
    if (!o)
        return pk_err_set(err, PK_EINVAL, "connect options are NULL");
    if (o->rerun_failures != 0 && o->rerun_failures != 1)
        return pk_err_set(err, PK_EINVAL, "rerun_failures must be 0 or 1 (got %d)",
                          o->rerun_failures);
    int rc = pk_saddle_opts_check(&o->saddle, err);
    if (rc != PK_OK)
        return rc;
    cset cs = {0};
    pk_network *net = NULL;
    pk_saddle *sd = NULL;
    rc = load_catalog(path, &cs, err);
    /* room: every item twice (one re-run of its failures) */
    size_t cap_rows = 0, cap_coords = 0;
    for (size_t j = 0; rc == PK_OK && j < cs.n_min; j++) {
        st.n_items += cs.mins[j].n_moves;
        cap_rows += 2 * cs.mins[j].n_moves;
        cap_coords += 2 * cs.mins[j].n_moves * cs.mins[j].n_dof;
    }
    if (rc == PK_OK) {
        net = pk_network_open(path, cap_rows, cap_coords, err);
        if (!net)
            rc = err ? err->code : PK_EIO;
    }
    size_t done = 0;
    for (size_t j = 0; rc == PK_OK && j < cs.n_min; j++) {
        cmin *cm = &cs.mins[j];
        for (size_t q = 0; rc == PK_OK && q < cm->n_moves; q++) {
            int failed = 0;
            if (stored(net, j, cm->moves[q], &failed) && !(failed && o->rerun_failures)) {
                st.n_done++;
                done++;
                continue;
            }
            if (o->max_searches && st.n_searched >= o->max_searches)
                goto finish;
            if (!sd) {
                sd = pk_saddle_create(cm->m, &o->saddle, err);
                if (!sd) {
                    rc = err ? err->code : PK_ENOMEM;
                    break;
                }
            }
            pk_saddle_result res;
            pk_err e2 = {0, ""};
            int lr = pk_saddle_run(sd, cm->x, &cm->moves[q], 1, &res, &e2);
            if (lr == PK_ENOMEM) {
                rc = pk_err_set(err, lr, "%s", e2.msg);
                break;
            }
            st.n_searched++;
            pk_saddle_rec r;
            memset(&r, 0, sizeof r);
            r.minimum_from = (int64_t)j;
            r.move = (int64_t)cm->moves[q];
            r.n_equivalent = (int64_t)cm->n_equiv[q];
            snprintf(r.method, sizeof r.method, "min-mode");
            r.min_a = r.min_b = -1;
            r.energy = r.max_grad = r.lowest_eigenvalue = r.ln_prod_positive = NAN;
            r.energy_a = r.energy_b = r.barrier_a = r.barrier_b = NAN;
            r.ln_prod_a = r.ln_prod_b = NAN;
            r.index = -1;
            r.status = lr == PK_OK ? (int64_t)res.status : (int64_t)PK_LANDSCAPE_NOT_CONVERGED;
            const double *xs = NULL;
            if (lr == PK_OK) {
                /* the proved start gives the minimum's ln prod (its own cell) */
                pk_minimum_rec mr;
                pk_network_get_minimum(net, j, &mr, NULL);
                if (!mr.done && res.start.index == 0 && res.start.index_exact &&
                    isfinite(res.start.ln_prod_positive)) {
                    mr = (pk_minimum_rec){res.start.ln_prod_positive, res.start.energy, 1, 1};
                    rc = pk_network_set_minimum(net, j, &mr, err);
                    if (rc != PK_OK)
                        break;
                }
                r.energy = res.saddle.energy;
                r.max_grad = res.saddle.max_grad;
                r.lowest_eigenvalue = res.saddle.lowest_eigenvalue;
                r.ln_prod_positive = res.saddle.ln_prod_positive;
                r.index = res.saddle.index;
                r.index_exact = res.saddle.index_exact;
            }
            if (r.status == PK_LANDSCAPE_SADDLE) {
                const pk_point_info *side[2] = {&res.minus, &res.plus};
                int conv[2] = {res.minus_converged, res.plus_converged};
                int is_start[2] = {res.minus_is_start, res.plus_is_start};
                const signed char *sp[2] = {res.spins_minus, res.spins_plus};
                int64_t *id[2] = {&r.min_a, &r.min_b},
                        *ex[2] = {&r.index_exact_a, &r.index_exact_b};
                double *en[2] = {&r.energy_a, &r.energy_b}, *ba[2] = {&r.barrier_a, &r.barrier_b},
                       *lp[2] = {&r.ln_prod_a, &r.ln_prod_b};
                for (int k = 0; k < 2; k++) {
                    int proved = conv[k] && side[k]->index == 0 && side[k]->index_exact;
                    *ex[k] = proved;
                    *en[k] = side[k]->energy;
                    *ba[k] = r.energy - side[k]->energy;
                    *lp[k] = side[k]->ln_prod_positive;
                    *id[k] =
                        proved ? match(&cs, j, is_start[k], side[k]->energy, cm->n_imp, sp[k]) : -1;
                    if (*id[k] < 0)
                        st.n_unmatched++;
                    /* a side that is not a proved minimum, or goes uphill, is not a barrier */
                    if (!proved || !(*ba[k] >= 0.0)) {
                        *id[k] = -1;
                        *ba[k] = NAN;
                    }
                }
                xs = pk_saddle_state(sd, 0);
                r.n_dof = (int64_t)cm->n_dof;
                st.n_saddles++;
            }
            rc = pk_network_append(net, &r, xs, err);
            done++;
            if (rc == PK_OK && cb)
                cb(ctx, done, st.n_items, &r);
        }
        pk_saddle_destroy(sd);
        sd = NULL;
    }
finish:
    pk_saddle_destroy(sd);
    pk_network_close(net);
    cset_free(&cs);
    st.seconds = pk_clock_seconds() - t0;
    if (stats)
        *stats = st;
    return rc;
}
