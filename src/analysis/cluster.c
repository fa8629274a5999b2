/* Cluster orbits and correlation functions of the cluster expansion (cluster.h): clusters of 2 and
 * 4 impurities within distance cutoffs, grouped by the superlattice's point group and its
 * translations, and their correlations on periodic patterns (the features of the fit). */
#include "pucker/cluster.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cluster_internal.h"

#define MAX_IMAGES PK_SL_MAX_OPS

typedef long cpts[PK_CLUSTER_MAX_BODY][2];

typedef struct {
    pk_cluster_orbit info;
    size_t n_images;
    cpts images[MAX_IMAGES];
} orbit;

struct pk_cluster_set {
    pk_superlattice sl;
    size_t n_orbits;
    orbit orbits[PK_CLUSTER_MAX_ORBITS];
    int has_fourier; /* the last orbit is the long-range term */
    cluster_fourier kf;
};

/* Squared length of u b1 + v b2 in units of |b1|^2: b1, b2 at 60 degrees (tri) or 90 (square). */
static long norm2(pk_lattice_kind kind, long u, long v)
{
    return kind == PK_LATTICE_TRI ? u * u + u * v + v * v : u * u + v * v;
}

/* -- spec -- */

pk_cluster_fourier_opts pk_cluster_fourier_opts_default(void)
{
    return (pk_cluster_fourier_opts){.enabled = 0, .n = 0, .gamma = 0.0};
}

int pk_cluster_spec_parse(const char *text, pk_cluster_spec *spec, pk_err *err)
{
    return pk_cluster_spec_parse_fourier(text, spec, NULL, err);
}

int pk_cluster_spec_parse_fourier(const char *text, pk_cluster_spec *spec,
                                  pk_cluster_fourier_opts *fourier, pk_err *err)
{
    if (!text || !*text)
        return pk_err_set(err, PK_EINVAL, "empty cluster spec (want pairs=R[,quads=R])");
    pk_cluster_spec s = {0, 0};
    pk_cluster_fourier_opts fo = pk_cluster_fourier_opts_default();
    char buf[128];
    if (strlen(text) >= sizeof buf)
        return pk_err_set(err, PK_EINVAL, "cluster spec too long: '%.40s...'", text);
    strcpy(buf, text);
    int n_items = 0;
    for (char *save = NULL, *it = strtok_r(buf, ",", &save); it; it = strtok_r(NULL, ",", &save)) {
        char *eq = strchr(it, '=');
        if (strcmp(it, "fourier") == 0 || strncmp(it, "fourier=", 8) == 0) {
            if (!fourier)
                return pk_err_set(err, PK_EINVAL,
                                  "cluster spec: the fourier term needs the catalog's gamma and "
                                  "is taken by pucker fit --clusters only");
            fo.enabled = 1;
            fo.n = 0;
            if (eq) {
                char *end;
                long n = strtol(eq + 1, &end, 10);
                if (end == eq + 1 || *end || n < 1 || n > PK_CLUSTER_MAX_FOURIER_N)
                    return pk_err_set(err, PK_EINVAL,
                                      "cluster spec '%s': the fourier truncation must be an "
                                      "integer in 1..%d (Gmax = N g0)",
                                      it, PK_CLUSTER_MAX_FOURIER_N);
                fo.n = (int)n;
            }
            n_items++;
            continue;
        }
        if (!eq)
            return pk_err_set(err, PK_EINVAL, "cluster spec item '%s' is not BODY=CUTOFF", it);
        *eq = '\0';
        char *end;
        double r = strtod(eq + 1, &end);
        if (end == eq + 1 || *end || !(r >= 0 && r <= PK_CLUSTER_MAX_CUTOFF))
            return pk_err_set(err, PK_EINVAL,
                              "cluster spec '%s': cutoff '%s' is not a number in [0, %g] impurity "
                              "spacings",
                              it, eq + 1, PK_CLUSTER_MAX_CUTOFF);
        if (strcmp(it, "pairs") == 0)
            s.pair_cutoff = r;
        else if (strcmp(it, "quads") == 0)
            s.quad_cutoff = r;
        else if (strcmp(it, "triplets") == 0)
            return pk_err_set(err, PK_EINVAL,
                              "cluster spec: triplets have zero ECIs (the energy is even under "
                              "z -> -z, which flips every impurity); use pairs and quads");
        else
            return pk_err_set(err, PK_EINVAL,
                              "cluster spec: unknown body '%s' (pairs, quads, fourier)", it);
        n_items++;
    }
    if (n_items == 0)
        return pk_err_set(err, PK_EINVAL, "empty cluster spec (want pairs=R[,quads=R])");
    *spec = s;
    if (fourier)
        *fourier = fo;
    return PK_OK;
}

/* -- orbits -- */

static int pt_cmp(const long a[2], const long b[2])
{
    if (a[0] != b[0])
        return a[0] < b[0] ? -1 : 1;
    if (a[1] != b[1])
        return a[1] < b[1] ? -1 : 1;
    return 0;
}

/* Sort the points and translate the first to the origin. */
static void canon(cpts c, size_t n)
{
    for (size_t i = 1; i < n; i++)
        for (size_t k = i; k > 0 && pt_cmp(c[k], c[k - 1]) < 0; k--) {
            long t0 = c[k][0], t1 = c[k][1];
            c[k][0] = c[k - 1][0], c[k][1] = c[k - 1][1];
            c[k - 1][0] = t0, c[k - 1][1] = t1;
        }
    long u0 = c[0][0], v0 = c[0][1];
    for (size_t i = 0; i < n; i++)
        c[i][0] -= u0, c[i][1] -= v0;
}

static int same(const cpts a, const cpts b, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (a[i][0] != b[i][0] || a[i][1] != b[i][1])
            return 0;
    return 1;
}

static int orbit_cmp(const void *pa, const void *pb)
{
    const orbit *a = pa, *b = pb;
    if (a->info.n_body != b->info.n_body)
        return a->info.n_body < b->info.n_body ? -1 : 1;
    if (fabs(a->info.diameter - b->info.diameter) > 1e-9)
        return a->info.diameter < b->info.diameter ? -1 : 1;
    for (size_t i = 0; i < a->info.n_body; i++) {
        int c = pt_cmp(a->info.points[i], b->info.points[i]);
        if (c)
            return c;
    }
    return 0;
}

/* Is c (canonical) an image already in one of the orbits? */
static int known(const pk_cluster_set *cs, const cpts c, size_t n)
{
    for (size_t a = 0; a < cs->n_orbits; a++) {
        const orbit *o = &cs->orbits[a];
        if (o->info.n_body != n)
            continue;
        for (size_t k = 0; k < o->n_images; k++)
            if (same(o->images[k], c, n))
                return 1;
    }
    return 0;
}

/* Add the orbit of c (n points) unless known. PK_OK or PK_EINVAL (too many orbits). */
static int add_orbit(pk_cluster_set *cs, const cpts c0, size_t n, pk_err *err)
{
    cpts c;
    memcpy(c, c0, sizeof c);
    canon(c, n);
    if (known(cs, c, n))
        return PK_OK;
    if (cs->n_orbits == PK_CLUSTER_MAX_ORBITS)
        return pk_err_set(err, PK_EINVAL,
                          "more than %d cluster orbits within the cutoffs: use smaller cutoffs",
                          PK_CLUSTER_MAX_ORBITS);
    orbit *o = &cs->orbits[cs->n_orbits++];
    memset(o, 0, sizeof *o);
    o->info.n_body = n;
    long d2 = 0;
    for (size_t i = 0; i < n; i++)
        for (size_t k = i + 1; k < n; k++) {
            long d = norm2(cs->sl.kind, c[k][0] - c[i][0], c[k][1] - c[i][1]);
            if (d > d2)
                d2 = d;
        }
    o->info.diameter = sqrt((double)d2);
    memcpy(o->info.points, c, sizeof c);
    for (size_t g = 0; g < cs->sl.n_ops; g++) {
        const long *m = cs->sl.ops[g].o;
        cpts img;
        for (size_t i = 0; i < n; i++) {
            img[i][0] = m[0] * c[i][0] + m[1] * c[i][1];
            img[i][1] = m[2] * c[i][0] + m[3] * c[i][1];
        }
        canon(img, n);
        int dup = 0;
        for (size_t k = 0; k < o->n_images && !dup; k++)
            dup = same(o->images[k], img, n);
        if (!dup)
            memcpy(o->images[o->n_images++], img, sizeof img);
    }
    o->info.multiplicity = o->n_images;
    return PK_OK;
}

pk_cluster_set *pk_cluster_set_create(const pk_superlattice *sl, const pk_cluster_spec *spec,
                                      pk_err *err)
{
    return pk_cluster_set_create_fourier(sl, spec, NULL, err);
}

pk_cluster_set *pk_cluster_set_create_fourier(const pk_superlattice *sl,
                                              const pk_cluster_spec *spec,
                                              const pk_cluster_fourier_opts *fourier, pk_err *err)
{
    const int with_fourier = fourier && fourier->enabled;
    if (!(spec->pair_cutoff >= 0 && spec->pair_cutoff <= PK_CLUSTER_MAX_CUTOFF) ||
        !(spec->quad_cutoff >= 0 && spec->quad_cutoff <= PK_CLUSTER_MAX_CUTOFF)) {
        pk_err_set(err, PK_EINVAL, "cluster cutoffs must be in [0, %g] (got pairs %g, quads %g)",
                   PK_CLUSTER_MAX_CUTOFF, spec->pair_cutoff, spec->quad_cutoff);
        return NULL;
    }
    if (with_fourier && (!(fourier->gamma > 0 && isfinite(fourier->gamma)) || fourier->n < 0 ||
                         fourier->n > PK_CLUSTER_MAX_FOURIER_N)) {
        pk_err_set(err, PK_EINVAL,
                   "the fourier term needs gamma > 0 (got %g) and a truncation in 0..%d (got %d)",
                   fourier->gamma, PK_CLUSTER_MAX_FOURIER_N, fourier->n);
        return NULL;
    }
    pk_cluster_set *cs = calloc(1, sizeof *cs);
    if (!cs) {
        pk_err_set(err, PK_ENOMEM, "out of memory creating a cluster set");
        return NULL;
    }
    cs->sl = *sl;
    /* every vector within the larger cutoff: |u b1 + v b2| >= |u| sqrt(3)/2 on both lattices */
    double rmax = fmax(spec->pair_cutoff, spec->quad_cutoff);
    long lim = (long)ceil(rmax * 2.0 / sqrt(3.0)) + 1;
    long(*vec)[2] = malloc((size_t)(2 * lim + 1) * (size_t)(2 * lim + 1) * sizeof *vec);
    if (!vec) {
        pk_err_set(err, PK_ENOMEM, "out of memory creating a cluster set");
        goto fail;
    }
    size_t n_vec = 0;
    double r2p = spec->pair_cutoff * spec->pair_cutoff + 1e-9;
    double r2q = spec->quad_cutoff * spec->quad_cutoff + 1e-9;
    for (long u = -lim; u <= lim; u++)
        for (long v = -lim; v <= lim; v++) {
            long d = norm2(sl->kind, u, v);
            if (d > 0 && (double)d <= fmax(r2p, r2q))
                vec[n_vec][0] = u, vec[n_vec][1] = v, n_vec++;
        }
    /* -- pairs -- */
    for (size_t i = 0; i < n_vec; i++)
        if ((double)norm2(sl->kind, vec[i][0], vec[i][1]) <= r2p) {
            cpts c = {{0, 0}, {vec[i][0], vec[i][1]}};
            if (add_orbit(cs, c, 2, err) != PK_OK)
                goto fail;
        }
    /* -- quads: the origin and three more points, all six distances within the cutoff -- */
    for (size_t i = 0; i < n_vec; i++)
        for (size_t j = i + 1; j < n_vec; j++)
            for (size_t k = j + 1; k < n_vec; k++) {
                const long *p[3] = {vec[i], vec[j], vec[k]};
                int ok = 1;
                for (int a = 0; a < 3 && ok; a++) {
                    ok = (double)norm2(sl->kind, p[a][0], p[a][1]) <= r2q;
                    for (int b = a + 1; b < 3 && ok; b++)
                        ok = (double)norm2(sl->kind, p[b][0] - p[a][0], p[b][1] - p[a][1]) <= r2q;
                }
                if (!ok)
                    continue;
                cpts c = {{0, 0}, {p[0][0], p[0][1]}, {p[1][0], p[1][1]}, {p[2][0], p[2][1]}};
                if (add_orbit(cs, c, 4, err) != PK_OK)
                    goto fail;
            }
    free(vec);
    vec = NULL;
    if (cs->n_orbits == 0 && !with_fourier) {
        pk_err_set(err, PK_EINVAL,
                   "no cluster within the cutoffs (pairs %g, quads %g; the nearest pair is at 1, "
                   "the smallest quad at %s)",
                   spec->pair_cutoff, spec->quad_cutoff,
                   sl->kind == PK_LATTICE_TRI ? "sqrt(3)" : "sqrt(2)");
        goto fail;
    }
    qsort(cs->orbits, cs->n_orbits, sizeof *cs->orbits, orbit_cmp);
    size_t n_pair = 0, n_quad = 0;
    for (size_t a = 0; a < cs->n_orbits; a++) {
        orbit *o = &cs->orbits[a];
        snprintf(o->info.name, sizeof o->info.name, "%s%zu", o->info.n_body == 2 ? "pair" : "quad",
                 o->info.n_body == 2 ? ++n_pair : ++n_quad);
    }
    if (with_fourier) {
        if (cs->n_orbits == PK_CLUSTER_MAX_ORBITS) {
            pk_err_set(err, PK_EINVAL,
                       "more than %d cluster orbits with the fourier term: use smaller cutoffs",
                       PK_CLUSTER_MAX_ORBITS);
            goto fail;
        }
        cs->kf.kind = sl->kind;
        cs->kf.n = fourier->n ? fourier->n : cluster_fourier_default_n(sl);
        cs->kf.gamma = fourier->gamma;
        if (cluster_fourier_init(&cs->kf, err) != PK_OK)
            goto fail;
        cs->has_fourier = 1;
        orbit *o = &cs->orbits[cs->n_orbits++];
        memset(o, 0, sizeof *o);
        o->info.n_body = 2;
        o->info.diameter = INFINITY;
        o->info.multiplicity = 1;
        o->info.is_fourier = 1;
        snprintf(o->info.name, sizeof o->info.name, "fourier");
    }
    return cs;
fail:
    free(vec);
    pk_cluster_set_destroy(cs);
    return NULL;
}

void pk_cluster_set_destroy(pk_cluster_set *cs)
{
    if (cs && cs->has_fourier)
        cluster_fourier_free(&cs->kf);
    free(cs);
}

const pk_superlattice *cluster_set_superlattice(const pk_cluster_set *cs)
{
    return &cs->sl;
}

int pk_cluster_set_fourier_n(const pk_cluster_set *cs)
{
    return cs->has_fourier ? cs->kf.n : 0;
}

size_t pk_cluster_set_n_orbits(const pk_cluster_set *cs)
{
    return cs->n_orbits;
}

const pk_cluster_orbit *pk_cluster_set_orbit(const pk_cluster_set *cs, size_t i)
{
    return i < cs->n_orbits ? &cs->orbits[i].info : NULL;
}

size_t pk_cluster_set_members(const pk_cluster_set *cs, size_t i,
                              long (*pts)[PK_CLUSTER_MAX_BODY][2], size_t cap)
{
    if (i >= cs->n_orbits)
        return 0;
    const orbit *o = &cs->orbits[i];
    for (size_t k = 0; k < o->n_images && k < cap; k++)
        memcpy(pts[k], o->images[k], sizeof o->images[k]);
    return o->n_images;
}

/* -- correlations -- */

int pk_cluster_corr(const pk_cluster_set *cs, pk_hnf h, const signed char *spins, double *corr,
                    pk_err *err)
{
    if (h.p < 1 || h.r < 1 || h.q < 0 || h.q >= h.r)
        return pk_err_set(err, PK_EINVAL, "bad supercell (%ld,%ld,%ld)", h.p, h.q, h.r);
    size_t n = (size_t)(h.p * h.r);
    for (size_t i = 0; i < n; i++)
        if (spins[i] != 1 && spins[i] != -1)
            return pk_err_set(err, PK_EINVAL, "spin %zu is %d: correlations need +-1 spins", i,
                              spins[i]);
    for (size_t a = 0; a < cs->n_orbits; a++) {
        const orbit *o = &cs->orbits[a];
        if (o->info.is_fourier) {
            int rc = cluster_fourier_feature(&cs->kf, h, spins, &corr[a], err);
            if (rc != PK_OK)
                return rc;
            continue;
        }
        long sum = 0;
        for (long tu = 0; tu < h.p; tu++)
            for (long tv = 0; tv < h.r; tv++)
                for (size_t k = 0; k < o->n_images; k++) {
                    int prod = 1;
                    for (size_t x = 0; x < o->info.n_body; x++)
                        prod *= spins[pk_hnf_index(h, tu + o->images[k][x][0],
                                                   tv + o->images[k][x][1])];
                    sum += prod;
                }
        corr[a] = (double)sum / ((double)n * (double)o->n_images);
    }
    return PK_OK;
}

int pk_cluster_features_key(const pk_cluster_set *cs, const char *key, double *features,
                            int *has_flat, pk_err *err)
{
    pk_hnf h;
    size_t cap = strlen(key) + 1;
    signed char *s = malloc(cap);
    if (!s)
        return pk_err_set(err, PK_ENOMEM, "out of memory reading key");
    int rc = pk_pattern_parse_key(key, &h, s, cap, err);
    if (rc != PK_OK) {
        free(s);
        return PK_EINVAL;
    }
    int flat = 0;
    for (long q = 0; q < h.p * h.r; q++)
        flat |= s[q] == 0;
    if (has_flat)
        *has_flat = flat;
    if (!flat) {
        rc = pk_cluster_corr(cs, h, s, features, err);
        for (size_t a = 0; rc == PK_OK && a < cs->n_orbits; a++)
            features[a] *= (double)cs->orbits[a].info.multiplicity;
    }
    free(s);
    return rc;
}

/* -- the model on one supercell -- */

/* The fourier pair table j2 of the n sites of h (cluster_fourier_pairs) in a new array *j2, which
 * the caller frees; PK_OK, PK_ENOMEM, or cluster_fourier_pairs' error (then *j2 is NULL). */
static int fourier_pair_table(const pk_cluster_set *cs, pk_hnf h, size_t n, double **j2,
                              pk_err *err)
{
    *j2 = malloc(n * sizeof **j2);
    if (!*j2)
        return pk_err_set(err, PK_ENOMEM, "out of memory for the fourier term of %zu sites", n);
    int rc = cluster_fourier_pairs(&cs->kf, h, *j2, err);
    if (rc != PK_OK) {
        free(*j2);
        *j2 = NULL;
    }
    return rc;
}

/* The fourier term with amplitude eci on h: one pair term per pair of impurities, the diagonal
 * to *e_const. t has room; PK_OK or PK_ENOMEM. */
static int fourier_terms(const pk_cluster_set *cs, double eci, pk_hnf h, cluster_term *t,
                         size_t *nt, double *e_const, pk_err *err)
{
    size_t n = (size_t)(h.p * h.r);
    double *j2;
    int rc = fourier_pair_table(cs, h, n, &j2, err);
    if (rc != PK_OK)
        return rc;
    *e_const += eci * (double)n * j2[0];
    for (size_t i = 0; i < n; i++) {
        long ui = (long)i / h.r, vi = (long)i % h.r;
        for (size_t j = i + 1; j < n; j++) {
            long uj = (long)j / h.r, vj = (long)j % h.r;
            cluster_term *x = &t[(*nt)++];
            x->n_body = 2;
            x->site[0] = i;
            x->site[1] = j;
            x->coef = 2.0 * eci * j2[pk_hnf_index(h, uj - ui, vj - vi)];
        }
    }
    free(j2);
    return PK_OK;
}

#define MAX_FOURIER_CELL 1024 /* the fourier term's N (N - 1) / 2 pair terms on a cell */

int cluster_cell_terms(const pk_cluster_set *cs, const pk_cluster_fit *fit, pk_hnf h,
                       cluster_term **terms, size_t *n_terms, size_t *n_sites, double *e_const,
                       pk_err *err)
{
    *terms = NULL;
    *n_terms = 0;
    if (e_const)
        *e_const = 0.0;
    if (h.p < 1 || h.r < 1 || h.q < 0 || h.q >= h.r)
        return pk_err_set(err, PK_EINVAL, "bad supercell (%ld,%ld,%ld)", h.p, h.q, h.r);
    size_t n = (size_t)(h.p * h.r), per_site = 0, n_fourier = 0;
    if (n_sites)
        *n_sites = n;
    for (size_t k = 0; k < fit->n_selected; k++) {
        if (fit->orbit[k] >= cs->n_orbits)
            return pk_err_set(err, PK_EINVAL, "fit orbit %zu is not in the cluster set",
                              fit->orbit[k]);
        if (cs->orbits[fit->orbit[k]].info.is_fourier) {
            if (n > MAX_FOURIER_CELL)
                return pk_err_set(err, PK_EINVAL,
                                  "the fourier term on a supercell of %zu impurities: at most %d "
                                  "(it couples every pair of the cell)",
                                  n, MAX_FOURIER_CELL);
            n_fourier = n * (n - 1) / 2;
        }
        per_site += cs->orbits[fit->orbit[k]].n_images;
    }
    if (per_site && n > SIZE_MAX / per_site / sizeof **terms)
        return pk_err_set(err, PK_ENOMEM, "supercell of %zu impurities too large", n);
    cluster_term *t = malloc((n * per_site + n_fourier + 1) * sizeof *t);
    if (!t)
        return pk_err_set(err, PK_ENOMEM, "out of memory for %zu cluster terms",
                          n * per_site + n_fourier);
    size_t nt = 0;
    double ec = 0.0;
    for (size_t k = 0; k < fit->n_selected; k++) {
        const orbit *o = &cs->orbits[fit->orbit[k]];
        if (o->info.is_fourier) {
            int rc = fourier_terms(cs, fit->eci[k], h, t, &nt, &ec, err);
            if (rc != PK_OK) {
                free(t);
                return rc;
            }
            continue;
        }
        for (long tu = 0; tu < h.p; tu++)
            for (long tv = 0; tv < h.r; tv++)
                for (size_t c = 0; c < o->n_images; c++) {
                    cluster_term *x = &t[nt++];
                    x->n_body = o->info.n_body;
                    x->coef = fit->eci[k] / (double)n;
                    for (size_t b = 0; b < x->n_body; b++) {
                        x->site[b] =
                            pk_hnf_index(h, tu + o->images[c][b][0], tv + o->images[c][b][1]);
                        for (size_t b2 = 0; b2 < b; b2++)
                            if (x->site[b2] == x->site[b]) {
                                free(t);
                                return pk_err_set(err, PK_EINVAL,
                                                  "cluster %s (diameter %.4g) does not fit the "
                                                  "supercell (%ld,%ld,%ld): two of its sites are "
                                                  "the same impurity; use a larger cell",
                                                  o->info.name, o->info.diameter, h.p, h.q, h.r);
                            }
                    }
                }
    }
    *terms = t;
    *n_terms = nt;
    if (e_const)
        *e_const = ec;
    return PK_OK;
}

int pk_cluster_fourier_flip_couplings(const pk_cluster_set *cs, const pk_cluster_fit *fit, pk_hnf h,
                                      double *w, pk_err *err)
{
    if (h.p < 1 || h.r < 1 || h.q < 0 || h.q >= h.r)
        return pk_err_set(err, PK_EINVAL, "bad supercell (%ld,%ld,%ld)", h.p, h.q, h.r);
    size_t n = (size_t)(h.p * h.r);
    for (size_t i = 0; i < n; i++)
        w[i] = 0.0;
    for (size_t k = 0; k < fit->n_selected; k++) {
        if (fit->orbit[k] >= cs->n_orbits)
            return pk_err_set(err, PK_EINVAL, "fit orbit %zu is not in the cluster set",
                              fit->orbit[k]);
        if (!cs->orbits[fit->orbit[k]].info.is_fourier)
            continue;
        if (n > MAX_FOURIER_CELL)
            return pk_err_set(err, PK_EINVAL,
                              "the fourier term on a supercell of %zu impurities: at most %d "
                              "(it couples every pair of the cell)",
                              n, MAX_FOURIER_CELL);
        double *j2;
        int rc = fourier_pair_table(cs, h, n, &j2, err);
        if (rc != PK_OK)
            return rc;
        /* E/M = eci sum_{i,j} s_i s_j j2(r_j - r_i) over ordered pairs: flipping q changes the
           pairs (q, q + d) and (q + d, q) once each, d != 0, and the cell energy is n E/M */
        for (size_t t = 1; t < n; t++) {
            long du = (long)t / h.r, dv = (long)t % h.r;
            w[t] = (double)n * fit->eci[k] * (j2[t] + j2[pk_hnf_index(h, -du, -dv)]);
        }
        free(j2);
    }
    return PK_OK;
}

int pk_cluster_energy(const pk_cluster_set *cs, const pk_cluster_fit *fit, pk_hnf h,
                      const signed char *spins, double *e_per_site, pk_err *err)
{
    cluster_term *t;
    size_t nt;
    double ec;
    int rc = cluster_cell_terms(cs, fit, h, &t, &nt, NULL, &ec, err);
    if (rc != PK_OK)
        return rc;
    double e = fit->e0 + ec;
    for (size_t i = 0; i < nt; i++) {
        int prod = 1;
        for (size_t b = 0; b < t[i].n_body; b++)
            prod *= spins[t[i].site[b]];
        e += t[i].coef * prod;
    }
    free(t);
    *e_per_site = e;
    return PK_OK;
}
