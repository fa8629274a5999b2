/* The basin-hopping search (search.h, docs/ground-state.md) against exhaustive enumeration and on
 * a large cell:
 *   1. validation: on cells of 4..16 impurities of an enumerated array, the success rate of the
 *      search over seeds (found the lowest enumerated minimum that fits the cell, or lower) and
 *      its cost (relaxations until the ground state was found) against the exhaustive count of
 *      the cell (its distinct sign patterns, each one relaxation);
 *   2. the cluster model fitted to the enumeration catalog: how many of its predicted 10 lowest
 *      periodic patterns (<= 8 sites) are the 10 lowest relaxed minima;
 *   3. performance: relaxations per accepted state and wall time to the ground state on the
 *      144-impurity cell of the triangular (4,4) array (hexagon R = 48) at gamma = 20.
 *   4. the bound of every pair model (any range) on a catalog (pairbound, docs/cluster.md);
 *   5. held-out test of cluster expansions (heldout, docs/cluster.md): fitted to the minima of
 *      at most MAX_TRAIN impurities per cell of a complete enumeration, judged on the others
 *      (RMSE, rank correlation, top 10), and fitted to all with their leave-one-out CV RMSE.
 * Usage: search_bench [validate CATALOG...] [large BUDGET] [pairbound CATALOG QUADS]
 * [heldout CATALOG MAX_TRAIN [SPEC...]] (heldout takes the rest of the arguments); default:
 * 1-3 on the committed catalogs (the four catalog/ enumerations), budget 40, and 4 on them with
 * QUADS = 0 and 2. */
#include <string.h>

#include "bench_util.h"

/* -- cells -- */

/* The k1 x k2 supercell (k1 b1, k2 b2) of the array, host components. */
static pk_cell supercell(const pk_superlattice *sl, long k1, long k2)
{
    return (pk_cell){k1 * sl->b[0], k1 * sl->b[1], k2 * sl->b[2], k2 * sl->b[3]};
}

/* Distinct sign patterns of the cell up to symmetry (the exhaustive cost of the cell). */
static size_t n_distinct(const pk_superlattice *sl, pk_hnf h)
{
    size_t n = (size_t)(h.p * h.r), cap = pk_pattern_key_cap(n), n_keys = 0, cap_keys = 1024;
    char **keys = malloc(cap_keys * sizeof *keys);
    signed char s[64];
    char *k = malloc(cap);
    for (unsigned long bits = 0; bits < (1ul << (n - 1)); bits++) {
        s[0] = 1;
        for (size_t q = 1; q < n; q++)
            s[q] = (bits >> (q - 1)) & 1 ? -1 : 1;
        pk_pattern_canonical(sl, h, s, NULL, NULL, k, cap, NULL);
        size_t i = 0;
        while (i < n_keys && strcmp(keys[i], k) != 0)
            i++;
        if (i < n_keys)
            continue;
        if (n_keys == cap_keys)
            keys = realloc(keys, (cap_keys *= 2) * sizeof *keys);
        keys[n_keys++] = strdup(k);
    }
    for (size_t i = 0; i < n_keys; i++)
        free(keys[i]);
    free(keys);
    free(k);
    return n_keys;
}

/* The lowest minimum of d whose pattern can be laid on cell h (index into d, or -1). */
static long target(const pk_superlattice *sl, pk_hnf h, const pk_ising_data *d)
{
    long best = -1;
    signed char ps[64], out[64];
    for (size_t i = 0; i < d->n; i++) {
        pk_hnf ph;
        if (pk_pattern_parse_key(d->key[i], &ph, ps, sizeof ps, NULL) != PK_OK)
            continue;
        if (pk_pattern_lay(ph, ps, h, sl->ops, sl->n_ops, out) < 0)
            continue;
        if (best < 0 || d->e[i] < d->e[best])
            best = (long)i;
    }
    return best;
}

/* The catalog at path (exits naming it when it cannot be read), its proved minima as Ising data
 * and its impurity superlattice. */
static pk_catalog *open_minima(const char *path, pk_ising_data *d, pk_superlattice *sl)
{
    pk_err err;
    pk_catalog *c = pk_catalog_open_read(path, &err);
    if (!c) {
        fprintf(stderr, "search_bench: %s\n", err.msg);
        exit(1);
    }
    const pk_catalog_params *p = pk_catalog_get_params(c);
    pk_ising_opts io = pk_ising_opts_default();
    if (pk_ising_data_from_catalog(c, &io, d, &err) != PK_OK) {
        fprintf(stderr, "search_bench: %s: %s\n", path, err.msg);
        exit(1);
    }
    pk_superlattice_init(p->lattice, p->array_n, p->array_m, sl, NULL);
    return c;
}

/* -- 1 and 2: validation on one enumeration catalog -- */

static void validate(const char *path, int n_seeds)
{
    pk_err err;
    pk_ising_data d;
    pk_superlattice sl;
    pk_catalog *c = open_minima(path, &d, &sl);
    const pk_catalog_params *p = pk_catalog_get_params(c);
    printf("#### %s: %s (%ld,%ld), gamma %.4g, %zu minima from %zu relaxations\n\n", path,
           p->lattice == PK_LATTICE_TRI ? "tri" : "square", p->array_n, p->array_m, p->gamma, d.n,
           pk_catalog_n_records(c));
    printf("| cell | impurities | distinct patterns | enumerated ground state | found | "
           "relaxations to it (mean, max) | budget |\n|---|---|---|---|---|---|---|\n");
    const long cells[][2] = {{2, 2}, {2, 4}, {4, 4}};
    for (size_t ci = 0; ci < sizeof cells / sizeof cells[0]; ci++) {
        pk_search_opts o = pk_search_opts_default();
        o.lattice = p->lattice;
        o.array_n = p->array_n;
        o.array_m = p->array_m;
        o.params = (pk_params){p->eps, p->k, p->kappa_tilde};
        o.cell = supercell(&sl, cells[ci][0], cells[ci][1]);
        pk_hnf h;
        pk_superlattice_hnf_of_cell(&sl, &o.cell, &h, NULL);
        size_t nd = n_distinct(&sl, h);
        long t = target(&sl, h, &d);
        /* the budget: the exhaustive count, at most 40 (the search skips starts it relaxed
           before, so it could try them all; the cost is when it found the ground state) */
        o.budget = nd < 40 ? nd : 40;
        int ok = 0;
        double sum_at = 0, max_at = 0;
        for (int seed = 1; seed <= n_seeds; seed++) {
            o.seed = (unsigned long)seed;
            pk_search *s = pk_search_create(&o, NULL, &err);
            if (!s || pk_search_run(s, &err) != PK_OK) {
                fprintf(stderr, "search_bench: %s\n", err.msg);
                exit(1);
            }
            pk_search_best b;
            pk_search_get_best(s, &b);
            /* the same minimum relaxed from two starts agrees to ~1e-15 per impurity (test_search);
               1e-12 is far below the gaps (>= 1e-7) */
            if (b.found && t >= 0 && b.energy_per_impurity <= d.e[t] + 1e-12) {
                ok++;
                sum_at += (double)b.found_at;
                max_at = (double)b.found_at > max_at ? (double)b.found_at : max_at;
            }
            pk_search_destroy(s);
        }
        const char *nm =
            t >= 0 ? pk_ising_state_name(p->lattice, p->array_n, p->array_m, d.key[t]) : NULL;
        printf("| %ldx%ld | %ld | %zu | %s | %d/%d | %.1f, %.0f | %zu |\n", cells[ci][0],
               cells[ci][1], h.p * h.r, nd,
               nm       ? nm
               : t >= 0 ? d.key[t]
                        : "-",
               ok, n_seeds, ok ? sum_at / ok : NAN, max_at, o.budget);
        fflush(stdout);
    }
    /* -- the model's top 10 against the relaxed top 10 -- */
    pk_cluster_spec spec = {4.0, 2.0};
    pk_cluster_set *cs = pk_cluster_set_create(&sl, &spec, &err);
    size_t no = pk_cluster_set_n_orbits(cs);
    double *f = malloc(d.n * no * sizeof *f);
    for (size_t i = 0; i < d.n; i++)
        pk_cluster_features_key(cs, d.key[i], &f[i * no], NULL, NULL);
    pk_cluster_fit_opts fo = pk_cluster_fit_opts_default();
    fo.select = 1;
    pk_cluster_fit fit;
    if (pk_cluster_fit_run(d.n, no, f, d.e, NULL, &fo, &fit, &err) == PK_OK) {
        pk_ising_prediction pred[10];
        long np = pk_cluster_ground_states(cs, &fit, 8, pred, 10, NULL);
        size_t order[10], nr = 0;
        for (size_t i = 0; i < d.n; i++) { /* the 10 lowest relaxed, insertion */
            size_t pos = nr < 10 ? nr : 10;
            while (pos > 0 && d.e[order[pos - 1]] > d.e[i])
                pos--;
            if (pos >= 10)
                continue;
            size_t end = nr < 10 ? nr : 9;
            memmove(order + pos + 1, order + pos, (end - pos) * sizeof *order);
            order[pos] = i;
            if (nr < 10)
                nr++;
        }
        int match = 0;
        for (long k = 0; k < np; k++)
            for (size_t r = 0; r < nr; r++)
                match += strcmp(pred[k].key, d.key[order[r]]) == 0;
        printf("\nmodel (auto from pairs=4,quads=2: %zu clusters, CV RMSE %.3g): %d of its 10 "
               "lowest patterns are among the 10 lowest relaxed; predicted lowest %s, relaxed "
               "lowest %s\n\n",
               fit.n_selected, fit.cv_rmse, match, pred[0].name[0] ? pred[0].name : pred[0].key,
               d.key[order[0]]);
    }
    free(f);
    pk_cluster_set_destroy(cs);
    pk_ising_data_free(&d);
    pk_catalog_destroy(c);
}

/* -- the bound of every pair model on a catalog -- */

/* Every pair interaction of any range at once: on a periodic pattern a pair model is
 * E0 + sum_q |s(q)|^2 V(q) over the pattern's wavevectors q (modulo the impurity reciprocal
 * lattice), with V the same on q's related by the point group and by q -> -q. So the columns
 * |s(q)|^2 summed over each such class of q span every pair model the catalog can see (the
 * classes sum to 1, so the q = 0 class is dropped for E0), and their least-squares residual is
 * the smallest any pair model (short shells, the fourier term, power-law tails) can reach on it.
 * With quad_cutoff > 0 the quad orbits of that cutoff are added. q is stored as integer
 * coordinates over QDEN (all N <= 8 and 10, 12 divide it). */
#define QDEN 840
static long qmod(long a)
{
    a %= QDEN;
    return a < 0 ? a + QDEN : a;
}

static void pair_bound(const char *path, double quad_cutoff)
{
    pk_err err;
    pk_ising_data d;
    pk_superlattice sl;
    pk_catalog *c = open_minima(path, &d, &sl);
    enum { MAX_CLS = PK_CLUSTER_MAX_ORBITS };
    long cls[MAX_CLS][2];
    size_t n_cls = 0;
    double *x = calloc(d.n * MAX_CLS, sizeof *x);
    for (size_t i = 0; i < d.n; i++) {
        pk_hnf h;
        signed char s[64];
        if (pk_pattern_parse_key(d.key[i], &h, s, sizeof s, NULL) != PK_OK || QDEN % (h.p * h.r)) {
            fprintf(stderr, "search_bench: %s: key %s not handled\n", path, d.key[i]);
            exit(1);
        }
        long N = h.p * h.r;
        for (long b = 0; b < N; b += h.p)
            for (long a = 0; a < N; a++) {
                if ((a * h.p + b * h.q) % N)
                    continue; /* not a wavevector of the cell */
                double re = 0, im = 0;
                for (long j = 0; j < N; j++) {
                    double ph = 2 * M_PI * (double)((a * (j / h.r) + b * (j % h.r)) % N) / N;
                    re += s[j] * cos(ph);
                    im -= s[j] * sin(ph);
                }
                long k0 = a * (QDEN / N), k1 = b * (QDEN / N), best[2] = {QDEN, QDEN};
                for (size_t g = 0; g < sl.n_ops; g++) { /* k -> +-O^-T k, O^-1 = adj(O)/det */
                    const long *o = sl.ops[g].o, det = o[0] * o[3] - o[1] * o[2];
                    for (long sg = -1; sg <= 1; sg += 2) {
                        long u = qmod(sg * det * (o[3] * k0 - o[2] * k1));
                        long v = qmod(sg * det * (-o[1] * k0 + o[0] * k1));
                        if (u < best[0] || (u == best[0] && v < best[1]))
                            best[0] = u, best[1] = v;
                    }
                }
                size_t ci = 0;
                while (ci < n_cls && (cls[ci][0] != best[0] || cls[ci][1] != best[1]))
                    ci++;
                if (ci == n_cls) {
                    if (n_cls == MAX_CLS) {
                        fprintf(stderr, "search_bench: more than %d q classes\n", MAX_CLS);
                        exit(1);
                    }
                    cls[n_cls][0] = best[0], cls[n_cls][1] = best[1], n_cls++;
                }
                x[i * MAX_CLS + ci] += (re * re + im * im) / (double)(N * N);
            }
    }
    pk_cluster_set *cs = NULL;
    size_t nq = 0;
    if (quad_cutoff > 0) {
        pk_cluster_spec sp = {0, quad_cutoff};
        cs = pk_cluster_set_create(&sl, &sp, &err);
        nq = cs ? pk_cluster_set_n_orbits(cs) : 0;
    }
    size_t k = n_cls - 1 + nq; /* class 0 is q = 0 (first pattern: the ferromagnet or any) */
    double *f = malloc(d.n * (k + 1) * sizeof *f), fq[PK_CLUSTER_MAX_ORBITS];
    for (size_t i = 0; i < d.n; i++) {
        for (size_t a = 1; a < n_cls; a++)
            f[i * k + a - 1] = x[i * MAX_CLS + a];
        if (cs)
            pk_cluster_features_key(cs, d.key[i], fq, NULL, NULL);
        for (size_t a = 0; a < nq; a++)
            f[i * k + n_cls - 1 + a] = fq[a];
    }
    pk_cluster_fit_opts fo = pk_cluster_fit_opts_default();
    pk_cluster_fit r;
    printf("%s: %zu minima, %zu classes of q", path, d.n, n_cls);
    if (cs)
        printf(" + %zu quad orbits (quads=%g)", nq, quad_cutoff);
    if (k > PK_CLUSTER_MAX_ORBITS || pk_cluster_fit_run(d.n, k, f, d.e, NULL, &fo, &r, &err))
        printf(": %s\n", k > PK_CLUSTER_MAX_ORBITS ? "too many columns" : err.msg);
    else
        printf(": every pair model: RMS residual %.3e, CV RMSE %.3e per impurity\n", r.rms_residual,
               r.cv_rmse);
    free(x);
    free(f);
    pk_cluster_set_destroy(cs);
    pk_ising_data_free(&d);
    pk_catalog_destroy(c);
}

/* -- 3: the 144-impurity cell -- */

static void large(size_t budget, const char *train)
{
    pk_err err;
    pk_search_opts o = pk_search_opts_default();
    o.params.kappa_tilde =
        pk_kappa_tilde_for_gamma(PK_LATTICE_TRI, 0.1, 1.0, 20.0, PK_OMEGA0_LINEAR);
    pk_superlattice sl;
    pk_superlattice_init(PK_LATTICE_TRI, 4, 4, &sl, NULL);
    o.cell = supercell(&sl, 12, 12); /* the hexagon R = 48 */
    o.budget = budget;
    o.named = 0; /* from random signs: the named states are not handed to it */
    double t0 = now(), c0 = cpu_now();
    pk_search *s = pk_search_create(&o, NULL, &err);
    if (!s) {
        fprintf(stderr, "search_bench: %s\n", err.msg);
        exit(1);
    }
    pk_catalog *c = train ? pk_catalog_open_read(train, &err) : NULL;
    for (size_t j = 0; c && j < pk_catalog_n_minima(c); j++) {
        pk_catalog_minimum mn;
        pk_catalog_entry en;
        if (pk_catalog_get_minimum(c, j, &mn, NULL) == PK_OK && mn.is_minimum == 1 &&
            pk_catalog_get_record(c, mn.record, &en, NULL) == PK_OK && en.final_key)
            pk_search_add_training(s, en.final_key, mn.energy_per_impurity, NULL);
    }
    pk_catalog_destroy(c);
    if (pk_search_run(s, &err) != PK_OK) {
        fprintf(stderr, "search_bench: %s\n", err.msg);
        exit(1);
    }
    pk_search_best b;
    pk_search_stats st;
    pk_search_get_best(s, &b);
    pk_search_get_stats(s, &st);
    printf("| cell | training | budget | lowest found | E/N | found at | wall to it, s | "
           "relaxations per accepted | wall, s | CPU, s | load |\n"
           "|---|---|---|---|---|---|---|---|---|---|---|\n");
    printf("| tri (4,4) hexagon R = 48, 144 impurities, gamma 20 | %s | %zu | %s | %.12g | %zu | "
           "%.1f | %.2f | %.1f | %.1f | %.1f |\n\n",
           train ? "<= 8 enumeration" : "none", budget, b.state_name[0] ? b.state_name : b.key,
           b.energy_per_impurity, b.found_at, b.seconds_at,
           st.n_accepted ? (double)st.n_relaxations / (double)st.n_accepted : NAN, now() - t0,
           cpu_now() - c0, load_average());
    pk_search_destroy(s);
}

/* -- 5: held-out test of the cluster expansion on a complete enumeration -- */

/* Impurities per cell of a canonical key "N:p,q,r:...". */
static long key_sites(const char *key)
{
    return strtol(key, NULL, 10);
}

/* Ascending order of v (n values) into idx: qsort through a file-scope pointer (the bench is
 * single-threaded). */
static const double *sort_key;
static int cmp_idx(const void *a, const void *b)
{
    double x = sort_key[*(const size_t *)a], y = sort_key[*(const size_t *)b];
    return (x > y) - (x < y);
}
static void order_of(const double *v, size_t n, size_t *idx)
{
    for (size_t i = 0; i < n; i++)
        idx[i] = i;
    sort_key = v;
    qsort(idx, n, sizeof *idx, cmp_idx);
}

/* Spearman's rank correlation of a and b (n values; the energies have no exact ties). */
static double spearman(const double *a, const double *b, size_t n)
{
    size_t *ia = malloc(n * sizeof *ia), *ib = malloc(n * sizeof *ib);
    double *ra = malloc(n * sizeof *ra), *rb = malloc(n * sizeof *rb);
    order_of(a, n, ia);
    order_of(b, n, ib);
    for (size_t i = 0; i < n; i++) {
        ra[ia[i]] = (double)i;
        rb[ib[i]] = (double)i;
    }
    double d2 = 0;
    for (size_t i = 0; i < n; i++)
        d2 += (ra[i] - rb[i]) * (ra[i] - rb[i]);
    free(ia);
    free(ib);
    free(ra);
    free(rb);
    double nn = (double)n;
    return 1.0 - 6.0 * d2 / (nn * (nn * nn - 1.0));
}

/* How many of the 10 lowest of pred (over the rows sel, n_sel of them) are among the 10 lowest
 * of e; *lowest_pred, *lowest_e: the row each ranks first. */
static int top10_overlap(const double *pred, const double *e, const size_t *sel, size_t n_sel,
                         size_t *lowest_pred, size_t *lowest_e)
{
    double *p = malloc(n_sel * sizeof *p), *r = malloc(n_sel * sizeof *r);
    size_t *ip = malloc(n_sel * sizeof *ip), *ir = malloc(n_sel * sizeof *ir);
    for (size_t i = 0; i < n_sel; i++) {
        p[i] = pred[sel[i]];
        r[i] = e[sel[i]];
    }
    order_of(p, n_sel, ip);
    order_of(r, n_sel, ir);
    size_t k = n_sel < 10 ? n_sel : 10;
    int m = 0;
    for (size_t a = 0; a < k; a++)
        for (size_t b = 0; b < k; b++)
            m += ip[a] == ir[b];
    *lowest_pred = sel[ip[0]];
    *lowest_e = sel[ir[0]];
    free(p);
    free(r);
    free(ip);
    free(ir);
    return m;
}

/* One model SPEC ("pairs=R[,quads=R][,fourier[=N]]" or "auto[,ITEMS]": forward selection from
 * ITEMS, default pairs=4,quads=2) fitted to the minima with at most max_train impurities per
 * cell and judged on the others (held out); then fitted to all, with its leave-one-out CV RMSE
 * against the gap between the two lowest minima. */
static void heldout_row(const pk_ising_data *d, const pk_superlattice *sl, double gamma,
                        const char *spec_text, long max_train, double gap)
{
    pk_err err;
    int sel = strncmp(spec_text, "auto", 4) == 0;
    const char *items = sel ? (spec_text[4] == ',' ? spec_text + 5 : "pairs=4,quads=2") : spec_text;
    pk_cluster_spec spec = {0, 0};
    pk_cluster_fourier_opts fo = pk_cluster_fourier_opts_default();
    if (pk_cluster_spec_parse_fourier(items, &spec, &fo, &err) != PK_OK) {
        fprintf(stderr, "search_bench: %s: %s\n", spec_text, err.msg);
        exit(2);
    }
    fo.gamma = gamma; /* as pucker fit: the catalog's gamma */
    pk_cluster_set *cs = pk_cluster_set_create_fourier(sl, &spec, &fo, &err);
    if (!cs) {
        fprintf(stderr, "search_bench: %s: %s\n", spec_text, err.msg);
        exit(2);
    }
    size_t no = pk_cluster_set_n_orbits(cs), n = d->n, n_tr = 0, n_te = 0;
    double *f = malloc(n * no * sizeof *f), *pred = malloc(n * sizeof *pred);
    double *ftr = malloc(n * no * sizeof *ftr), *etr = malloc(n * sizeof *etr);
    size_t *te = malloc(n * sizeof *te), *all = malloc(n * sizeof *all);
    for (size_t i = 0; i < n; i++) {
        all[i] = i;
        pk_cluster_features_key(cs, d->key[i], &f[i * no], NULL, NULL);
        if (key_sites(d->key[i]) <= max_train) {
            memcpy(&ftr[n_tr * no], &f[i * no], no * sizeof *f);
            etr[n_tr++] = d->e[i];
        } else
            te[n_te++] = i;
    }
    pk_cluster_fit_opts fopt = pk_cluster_fit_opts_default();
    fopt.select = sel;
    pk_cluster_fit fit;
    printf("| `%s` | ", spec_text);
    if (pk_cluster_fit_run(n_tr, no, ftr, etr, NULL, &fopt, &fit, &err) != PK_OK) {
        printf("refused: %s |\n", err.msg);
    } else {
        double ss = 0, *pte = malloc((n_te + 1) * sizeof *pte),
               *ete = malloc((n_te + 1) * sizeof *ete);
        for (size_t i = 0; i < n; i++)
            pred[i] = pk_cluster_fit_predict(&fit, &f[i * no]);
        for (size_t k = 0; k < n_te; k++) {
            double r = pred[te[k]] - d->e[te[k]];
            ss += r * r;
            pte[k] = pred[te[k]];
            ete[k] = d->e[te[k]];
        }
        size_t lp, le, lpa, lea;
        int m_te = top10_overlap(pred, d->e, te, n_te, &lp, &le);
        int m_all = top10_overlap(pred, d->e, all, n, &lpa, &lea);
        printf("%zu | %zu / %zu | %.3g | %.3g | %.3f | %d | %s | %d | %s |", 1 + fit.n_selected,
               n_tr, n_te, fit.cv_rmse, sqrt(ss / (double)n_te), spearman(pte, ete, n_te), m_te,
               lp == le ? "yes" : d->key[lp], m_all, lpa == lea ? "yes" : d->key[lpa]);
        free(pte);
        free(ete);
    }
    /* the same model on every minimum: exact leave-one-out */
    if (pk_cluster_fit_run(n, no, f, d->e, NULL, &fopt, &fit, &err) != PK_OK)
        printf(" refused |\n");
    else
        printf(" %zu, %.3g (%.2g x gap) |\n", 1 + fit.n_selected, fit.cv_rmse, fit.cv_rmse / gap);
    fflush(stdout);
    free(f);
    free(pred);
    free(ftr);
    free(etr);
    free(te);
    free(all);
    pk_cluster_set_destroy(cs);
}

static void heldout(const char *path, long max_train, int n_specs, char **specs)
{
    pk_ising_data d;
    pk_superlattice sl;
    pk_catalog *c = open_minima(path, &d, &sl);
    const pk_catalog_params *p = pk_catalog_get_params(c);
    size_t *o = malloc(d.n * sizeof *o);
    order_of(d.e, d.n, o);
    double gap = d.e[o[1]] - d.e[o[0]];
    long max_sites = 0;
    for (size_t i = 0; i < d.n; i++)
        max_sites = key_sites(d.key[i]) > max_sites ? key_sites(d.key[i]) : max_sites;
    printf("#### held out: %s (%ld,%ld), gamma %.4g, %zu minima (<= %ld sites), train on <= %ld "
           "sites; lowest %s, gap to the runner-up %s %.4g per impurity\n\n",
           p->lattice == PK_LATTICE_TRI ? "tri" : "square", p->array_n, p->array_m, p->gamma, d.n,
           max_sites, max_train, d.key[o[0]], d.key[o[1]], gap);
    printf("| model | parameters | train / test minima | train CV RMSE | held-out RMSE | "
           "held-out rank corr. | held-out top 10 in relaxed top 10 | predicts the held-out "
           "lowest | all: top 10 in relaxed top 10 | predicts the lowest of all | fit to all: "
           "parameters, CV RMSE |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
    const char *def[] = {"pairs=2",
                         "pairs=2,fourier=1",
                         "pairs=4,quads=2",
                         "pairs=4,quads=2,fourier=1",
                         "pairs=6,quads=2",
                         "pairs=6,quads=2,fourier=1",
                         "pairs=6,quads=2.7",
                         "pairs=6,quads=2.7,fourier=1",
                         "pairs=8,quads=2.7,fourier=1",
                         "auto",
                         "auto,pairs=6,quads=2.7,fourier=1"};
    if (n_specs == 0)
        for (size_t i = 0; i < sizeof def / sizeof def[0]; i++)
            heldout_row(&d, &sl, p->gamma, def[i], max_train, gap);
    for (int i = 0; i < n_specs; i++)
        heldout_row(&d, &sl, p->gamma, specs[i], max_train, gap);
    printf("\n");
    free(o);
    pk_ising_data_free(&d);
    pk_catalog_destroy(c);
}

int main(int argc, char **argv)
{
    int did = 0;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "validate") == 0) {
            for (i++; i < argc && strcmp(argv[i], "large") != 0; i++)
                validate(argv[i], 5);
            i--;
            did = 1;
        } else if (strcmp(argv[i], "pairbound") == 0 && i + 2 < argc) {
            pair_bound(argv[i + 1], atof(argv[i + 2])); /* pairbound CATALOG QUADS */
            i += 2;
            did = 1;
        } else if (strcmp(argv[i], "heldout") == 0 && i + 2 < argc) {
            /* heldout CATALOG MAX_TRAIN [SPEC...]: the rest of the arguments are specs */
            heldout(argv[i + 1], atol(argv[i + 2]), argc - i - 3, argv + i + 3);
            i = argc;
            did = 1;
        } else if (strcmp(argv[i], "large") == 0 && i + 1 < argc) {
            large((size_t)atol(argv[++i]), "catalog/tri_4_4_g20_enum.h5");
            did = 1;
        }
    }
    if (!did) {
        const char *cats[] = {"catalog/tri_4_4_g20_enum.h5", "catalog/tri_4_4_g40_enum.h5",
                              "catalog/square_0_4_g19_enum.h5", "catalog/square_0_4_g38_enum.h5"};
        for (size_t i = 0; i < 4; i++)
            validate(cats[i], 5);
        large(40, "catalog/tri_4_4_g20_enum.h5");
        for (size_t i = 0; i < 4; i++) {
            pair_bound(cats[i], 0);
            pair_bound(cats[i], 2);
        }
    }
    return 0;
}
