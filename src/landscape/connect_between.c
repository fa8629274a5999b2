/* pucker connect --between (connect.h): two catalog minima joined the way OPTIM connects a pair,
 * by climbing-image NEB bands (neb.c), each band's top refined to a proved saddle and descended
 * to both sides, recursively through the minima met between them. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "landscape/connect_set_internal.h"
#include "landscape/landscape_internal.h"
#include "pucker/connect.h"
#include "pucker/observe.h"
#include "pucker/relax.h"
#include "pucker/spins.h"
#include "pucker/supercell.h"
#include "util/util_internal.h"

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
    const cnx_set *cs;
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
 * its catalog id by cnx_match(). Returns the entry, or -1 (out of memory). */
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
    e->id = classify(b, x, err) == PK_OK
                ? cnx_match(b->cs, b->i_from, 0, energy, b->n_imp, b->spins)
                : -1;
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
static int onto_cell(bctx *b, const cnx_set *cs, size_t i, size_t j, double *x, pk_err *err)
{
    const cnx_min *ci = &cs->mins[i], *cj = &cs->mins[j];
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
    cnx_set cs = {0};
    rc = cnx_set_load(path, 0, 0, &cs, err);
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
        const cnx_min *ci = &cs.mins[i];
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
    cnx_set_free(&cs);
    st.seconds = pk_clock_seconds() - t0;
    if (stats)
        *stats = st;
    return rc;
}
