/* The minima and the cluster model of the basin-hopping search (search.h, search_internal.h):
 * the distinct minima found (and training data), the cluster expansion refitted to them and the
 * per-site terms of its flip energy, the queue of the model's proposals, and the moves that make a
 * proposal from the current spin pattern (paper Sec. IV.A: Ising patterns of the impurities).
 * docs/ground-state.md. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "explorer/search_internal.h"
#include "pucker/ising.h"

/* -- the string map (open addressing, FNV-1a) -- */

static uint64_t str_hash(const char *k)
{
    uint64_t h = 14695981039346656037ULL; /* FNV-1a 64 */
    for (; *k; k++) {
        h ^= (unsigned char)*k;
        h *= 1099511628211ULL;
    }
    return h;
}

void srch_map_free(srch_map *m)
{
    for (size_t i = 0; i < m->cap; i++)
        free(m->keys[i]);
    free(m->keys);
    free(m->vals);
    memset(m, 0, sizeof *m);
}

size_t srch_map_get(const srch_map *m, const char *k)
{
    if (!m->cap)
        return (size_t)-1;
    for (size_t i = str_hash(k) & (m->cap - 1);; i = (i + 1) & (m->cap - 1)) {
        if (!m->keys[i])
            return (size_t)-1;
        if (strcmp(m->keys[i], k) == 0)
            return m->vals[i];
    }
}

int srch_map_put(srch_map *m, const char *k, size_t v)
{
    if (2 * (m->n + 1) > m->cap) {
        size_t cap = m->cap ? 2 * m->cap : 64;
        srch_map g = {calloc(cap, sizeof(char *)), calloc(cap, sizeof(size_t)), cap, 0};
        if (!g.keys || !g.vals) {
            free(g.keys);
            free(g.vals);
            return PK_ENOMEM;
        }
        for (size_t i = 0; i < m->cap; i++)
            if (m->keys[i]) {
                size_t j = str_hash(m->keys[i]) & (cap - 1);
                while (g.keys[j])
                    j = (j + 1) & (cap - 1);
                g.keys[j] = m->keys[i];
                g.vals[j] = m->vals[i];
                g.n++;
            }
        free(m->keys);
        free(m->vals);
        *m = g;
    }
    size_t i = str_hash(k) & (m->cap - 1);
    for (; m->keys[i]; i = (i + 1) & (m->cap - 1))
        if (strcmp(m->keys[i], k) == 0)
            return PK_OK;
    if (!(m->keys[i] = strdup(k)))
        return PK_ENOMEM;
    m->vals[i] = v;
    m->n++;
    return PK_OK;
}

/* -- minima and the model -- */

int srch_add_minimum(pk_search *s, const char *key, double e, int train)
{
    size_t i = srch_map_get(&s->minima_seen, key);
    if (i != (size_t)-1) {
        if (s->min_train[i] && !train) { /* a training state found by the search itself: the
                                              fit keeps the training energy, the list shows the
                                              search's own */
            s->min_train[i] = 0;
            s->min_e_found[i] = e;
            s->st.n_minima++;
        }
        return PK_OK;
    }
    if (s->n_min == s->cap_min) {
        size_t cap = s->cap_min ? 2 * s->cap_min : 64;
        char **k = realloc(s->min_key, cap * sizeof *k);
        if (!k)
            return PK_ENOMEM;
        s->min_key = k;
        double *ee = realloc(s->min_e, cap * sizeof *ee);
        if (!ee)
            return PK_ENOMEM;
        s->min_e = ee;
        int *tr = realloc(s->min_train, cap * sizeof *tr);
        if (!tr)
            return PK_ENOMEM;
        s->min_train = tr;
        double *ef = realloc(s->min_e_found, cap * sizeof *ef);
        if (!ef)
            return PK_ENOMEM;
        s->min_e_found = ef;
        s->cap_min = cap;
    }
    if (!(s->min_key[s->n_min] = strdup(key)))
        return PK_ENOMEM;
    if (srch_map_put(&s->minima_seen, key, s->n_min) != PK_OK) {
        free(s->min_key[s->n_min]);
        return PK_ENOMEM;
    }
    s->min_e[s->n_min] = e;
    s->min_e_found[s->n_min] = e;
    s->min_train[s->n_min] = train;
    s->n_min++;
    if (!train)
        s->st.n_minima++;
    return PK_OK;
}

int pk_search_add_training(pk_search *s, const char *key, double e_per_impurity, pk_err *err)
{
    if (!isfinite(e_per_impurity))
        return pk_err_set(err, PK_EINVAL, "training energy of %.60s is not finite", key);
    if (!s->cs)
        return PK_OK; /* no model: nothing to train */
    double f[PK_CLUSTER_MAX_ORBITS];
    int flat = 0;
    if (pk_cluster_features_key(s->cs, key, f, &flat, err) != PK_OK)
        return PK_EINVAL;
    if (flat)
        return PK_OK;
    return srch_add_minimum(s, key, e_per_impurity, 1) == PK_OK
               ? PK_OK
               : pk_err_set(err, PK_ENOMEM, "out of memory adding training data");
}

/* Site (u, v) of impurity i of the cell and the index of (u, v) + d. */
static size_t site_plus(pk_hnf h, size_t i, long du, long dv)
{
    long u = (long)i / h.r, v = (long)i % h.r;
    return pk_hnf_index(h, u + du, v + dv);
}

/* The per-site terms of the fitted model: for each selected orbit, each image c and each point
 * x_k of c, the offsets x_j - x_k of the other points. A flip of site q changes the cell's model
 * energy by -2 s_q sum_terms J prod_j s(q + off_j). PK_OK, PK_ENOMEM. */
static int build_terms(pk_search *s)
{
    free(s->terms);
    s->terms = NULL;
    s->n_terms = 0;
    size_t cap = 0;
    int has_fourier = 0;
    for (size_t k = 0; k < s->fit.n_selected; k++) {
        const pk_cluster_orbit *orb = pk_cluster_set_orbit(s->cs, s->fit.orbit[k]);
        if (orb->is_fourier)
            has_fourier = 1;
        else
            cap += orb->multiplicity * orb->n_body;
    }
    if (has_fourier)
        cap += s->n - 1; /* one pair term per offset d != 0 of the cell */
    s->terms = calloc(cap + 1, sizeof *s->terms);
    if (!s->terms)
        return PK_ENOMEM;
    for (size_t k = 0; k < s->fit.n_selected; k++) {
        const pk_cluster_orbit *orb = pk_cluster_set_orbit(s->cs, s->fit.orbit[k]);
        if (orb->is_fourier)
            continue;
        size_t nm = orb->multiplicity;
        long(*pts)[PK_CLUSTER_MAX_BODY][2] = malloc((nm + 1) * sizeof *pts);
        if (!pts)
            return PK_ENOMEM;
        nm = pk_cluster_set_members(s->cs, s->fit.orbit[k], pts, nm);
        for (size_t c = 0; c < nm; c++)
            for (size_t a = 0; a < orb->n_body; a++) {
                mterm *t = &s->terms[s->n_terms++];
                t->j = s->fit.eci[k];
                for (size_t b = 0; b < orb->n_body; b++)
                    if (b != a) {
                        t->off[t->n_off][0] = pts[c][b][0] - pts[c][a][0];
                        t->off[t->n_off][1] = pts[c][b][1] - pts[c][a][1];
                        t->n_off++;
                    }
            }
        free(pts);
    }
    if (has_fourier) { /* the long-range term: a pair interaction with every impurity of the cell
                          (cluster.h, pk_cluster_fourier_flip_couplings) */
        double *w = malloc(s->n * sizeof *w);
        if (!w)
            return PK_ENOMEM;
        int rc = pk_cluster_fourier_flip_couplings(s->cs, &s->fit, s->h, w, NULL);
        for (size_t t = 1; rc == PK_OK && t < s->n; t++) {
            mterm *m = &s->terms[s->n_terms++];
            m->j = w[t];
            m->n_off = 1;
            m->off[0][0] = (long)t / s->h.r;
            m->off[0][1] = (long)t % s->h.r;
        }
        free(w);
        if (rc != PK_OK)
            return rc == PK_ENOMEM ? PK_ENOMEM : PK_OK;
    }
    return PK_OK;
}

/* Change of the model's cell energy when site q of sp flips. */
static double model_delta(const pk_search *s, const signed char *sp, size_t q)
{
    double sum = 0.0;
    for (size_t t = 0; t < s->n_terms; t++) {
        const mterm *m = &s->terms[t];
        double p = m->j;
        for (int k = 0; k < m->n_off; k++)
            p *= sp[site_plus(s->h, q, m->off[k][0], m->off[k][1])];
        sum += p;
    }
    return -2.0 * sp[q] * sum;
}

int srch_queue_push(pk_search *s, const signed char *sp, int kind)
{
    if (s->n_queue == s->cap_queue) {
        size_t cap = s->cap_queue ? 2 * s->cap_queue : 16;
        signed char *q = realloc(s->queue, cap * s->n);
        if (!q)
            return PK_ENOMEM;
        s->queue = q;
        int *k = realloc(s->queue_kind, cap * sizeof *k);
        if (!k)
            return PK_ENOMEM;
        s->queue_kind = k;
        s->cap_queue = cap;
    }
    memcpy(s->queue + s->n_queue * s->n, sp, s->n);
    s->queue_kind[s->n_queue++] = kind;
    return PK_OK;
}

/* Fit the model to the usable minima when enough new ones accrued, and queue its proposals: its
 * lowest periodic patterns (<= 12 sites) that fit the cell and its annealed state on the cell. A
 * fit that the data do not determine is skipped (the search goes on without it). */
int srch_maybe_refit(pk_search *s)
{
    if (!s->cs || s->n_min < s->o.model_min ||
        (s->has_fit && s->n_min < s->n_usable_at_fit + s->o.refit_every))
        return PK_OK;
    size_t no = pk_cluster_set_n_orbits(s->cs), nd = s->n_min;
    double *f = malloc((nd * no + 1) * sizeof *f), *e = malloc((nd + 1) * sizeof *e);
    if (!f || !e) {
        free(f);
        free(e);
        return PK_ENOMEM;
    }
    size_t m = 0;
    for (size_t i = 0; i < nd; i++) {
        int flat = 0;
        if (pk_cluster_features_key(s->cs, s->min_key[i], &f[m * no], &flat, NULL) == PK_OK &&
            !flat)
            e[m++] = s->min_e[i];
    }
    s->n_usable_at_fit = s->n_min;
    pk_cluster_fit_opts fo = pk_cluster_fit_opts_default();
    fo.select = 1;
    pk_cluster_fit fit;
    int rc = pk_cluster_fit_run(m, no, f, e, NULL, &fo, &fit, NULL);
    free(f);
    free(e);
    if (rc != PK_OK)
        return rc == PK_ENOMEM ? PK_ENOMEM : PK_OK;
    s->fit = fit;
    s->has_fit = 1;
    s->st.n_fits++;
    s->st.model_cv_rmse = fit.cv_rmse;
    /* the selected clusters must fit the cell for the site terms and the anneal */
    double e_cell;
    s->has_terms = pk_cluster_energy(s->cs, &s->fit, s->h, s->cur, &e_cell, NULL) == PK_OK;
    if (s->has_terms && build_terms(s) != PK_OK)
        return PK_ENOMEM;
    if (s->o.model_top > 0) {
        size_t want = 4 * s->o.model_top;
        pk_ising_prediction *pred = calloc(want, sizeof *pred);
        signed char *sp = malloc(s->n + 1), *ps = malloc(PK_ENUM_MAX_SITES + 1);
        if (!pred || !sp || !ps) {
            free(pred);
            free(sp);
            free(ps);
            return PK_ENOMEM;
        }
        size_t max_sites = s->n < 12 ? s->n : 12;
        long np = pk_cluster_ground_states(s->cs, &s->fit, max_sites, pred, want, NULL);
        size_t queued = 0;
        for (long i = 0; i < np && queued < s->o.model_top; i++) {
            pk_hnf ph;
            if (pk_pattern_parse_key(pred[i].key, &ph, ps, PK_ENUM_MAX_SITES, NULL) != PK_OK)
                continue;
            if (pk_pattern_lay(ph, ps, s->h, s->sl.ops, s->sl.n_ops, sp) < 0)
                continue;
            if (srch_queue_push(s, sp, P_MODEL_TOP) != PK_OK) {
                rc = PK_ENOMEM;
                break;
            }
            queued++;
        }
        if (rc == PK_OK && s->has_terms) {
            pk_cluster_anneal_opts ao = pk_cluster_anneal_opts_default();
            ao.seed = (unsigned long)(rng_next(&s->rng) >> 1);
            double ea;
            if (pk_cluster_anneal(s->cs, &s->fit, s->h, &ao, sp, &ea, NULL) == PK_OK &&
                srch_queue_push(s, sp, P_MODEL_ANNEAL) != PK_OK)
                rc = PK_ENOMEM;
        }
        free(pred);
        free(sp);
        free(ps);
    }
    return rc;
}

/* -- proposals -- */

static const long tri_nn[3][2] = {{1, 0}, {0, 1}, {-1, 1}};
static const long sq_nn[2][2] = {{1, 0}, {0, 1}};

static size_t n_dirs(const pk_search *s)
{
    return s->sl.kind == PK_LATTICE_TRI ? 3 : 2;
}

static const long *dir(const pk_search *s, size_t k)
{
    return s->sl.kind == PK_LATTICE_TRI ? tri_nn[k] : sq_nn[k];
}

/* Metropolis on the fitted model from sp at a temperature drawn around the mean |flip change|,
 * a few sweeps, then a zero-temperature quench to a local minimum of the model. */
static void model_mc(pk_search *s, signed char *sp)
{
    double scale = 0.0;
    for (size_t q = 0; q < s->n; q++)
        scale += fabs(model_delta(s, sp, q));
    scale /= (double)s->n;
    double t = (0.2 + 0.8 * rng_uniform(&s->rng)) * scale;
    size_t sweeps = 1 + rng_below(&s->rng, 3);
    for (size_t k = 0; k < sweeps * s->n; k++) {
        size_t q = rng_below(&s->rng, s->n);
        double d = model_delta(s, sp, q);
        if (d <= 0.0 || (t > 0.0 && rng_uniform(&s->rng) < exp(-d / t)))
            sp[q] = (signed char)-sp[q];
    }
    for (int pass = 0, changed = 1; changed && pass < 100; pass++) {
        changed = 0;
        for (size_t q = 0; q < s->n; q++)
            if (model_delta(s, sp, q) < -1e-14 * (scale > 0 ? scale : 1.0)) {
                sp[q] = (signed char)-sp[q];
                changed = 1;
            }
    }
}

/* A new proposal from the current state into sp; returns its kind. */
int srch_propose(pk_search *s, signed char *sp)
{
    if (s->n_queue > 0) { /* model proposals first, oldest first */
        memcpy(sp, s->queue, s->n);
        int kind = s->queue_kind[0];
        memmove(s->queue, s->queue + s->n, (s->n_queue - 1) * s->n);
        memmove(s->queue_kind, s->queue_kind + 1, (s->n_queue - 1) * sizeof *s->queue_kind);
        s->n_queue--;
        return kind;
    }
    memcpy(sp, s->cur, s->n);
    double u = rng_uniform(&s->rng);
    int with_model = s->has_fit && s->has_terms;
    /* the mix: single flips, domain-wall moves along a row, flipped blocks, and with a model
       Metropolis on it (a third of the proposals) */
    int kind = with_model ? (u < 0.25   ? P_SINGLE
                             : u < 0.5  ? P_ROW
                             : u < 0.65 ? P_BLOCK
                                        : P_MODEL_MC)
                          : (u < 0.4    ? P_SINGLE
                             : u < 0.75 ? P_ROW
                                        : P_BLOCK);
    size_t q = rng_below(&s->rng, s->n);
    switch (kind) {
    case P_SINGLE:
        sp[q] = (signed char)-sp[q];
        break;
    case P_ROW: { /* flip a segment of 2 .. L sites of the closed row through q */
        const long *d = dir(s, rng_below(&s->rng, n_dirs(s)));
        size_t len = 1;
        for (size_t i = site_plus(s->h, q, d[0], d[1]); i != q && len <= s->n; len++)
            i = site_plus(s->h, i, d[0], d[1]);
        size_t L = len < 2 ? 1 : 2 + rng_below(&s->rng, len - 1);
        for (size_t k = 0, i = q; k < L; k++, i = site_plus(s->h, i, d[0], d[1]))
            sp[i] = (signed char)-s->cur[i];
        break;
    }
    case P_BLOCK: /* q and its nearest neighbours */
        sp[q] = (signed char)-s->cur[q];
        for (size_t k = 0; k < n_dirs(s); k++)
            for (int sg = -1; sg <= 1; sg += 2) {
                size_t i = site_plus(s->h, q, sg * dir(s, k)[0], sg * dir(s, k)[1]);
                sp[i] = (signed char)-s->cur[i];
            }
        break;
    default:
        model_mc(s, sp);
        break;
    }
    return kind;
}
