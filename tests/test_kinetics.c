/* Kinetics on a catalog's network beyond the rates (kinetics.h, disconnectivity.h): the PNG
 * disconnectivity graph (signature, IHDR, drawn pixels), the PATHSAMPLE export read back by an
 * independent reader of its documented layout (docs/catalog.md "Export to PATHSAMPLE") and
 * checked against the catalog, and the annealing master equation against the analytic solution
 * of a two-state rate equation and, at slow cooling, the Boltzmann occupation of the harmonic
 * free energies. The real network is the (2,2) array at gamma 60 with up to 3 impurities per
 * cell; the annealing networks are synthetic rows written into copies of a 2- and a 4-minimum
 * catalog. */
#include <cairo.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mechanics/langevin_internal.h"
#include "testutil.h"

static char dir[256], cat2[300], cat3[300], net3[300];

static int setup(void **state)
{
    (void)state;
    if (tu_tmpdir_create(dir, sizeof dir, "kinetics") != 0)
        return -1;
    snprintf(cat2, sizeof cat2, "%s/c2.h5", dir);
    snprintf(cat3, sizeof cat3, "%s/c3.h5", dir);
    snprintf(net3, sizeof net3, "%s/n3.h5", dir);
    tu_enumerate_22(cat2, 2);
    tu_enumerate_22(cat3, 3);
    if (tu_copy_file(cat3, net3) != 0)
        return -1;
    tu_cli_ok("connect %s --quiet", net3);
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    return tu_tmpdir_remove(dir);
}

static uint32_t be32(const unsigned char *p)
{
    return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | p[3];
}

/* pucker landscape --out g.png: the PNG signature, an IHDR of 1800 x 1200 (the documented size),
 * and a drawing: decoded, at least 1000 dark pixels (the graph of 4 minima has 4 vertical lines
 * down to the minima, each longer than a quarter of the 1200-pixel height) and some coloured
 * ones (minima coloured by |magnetisation|, never grey). An unknown ending is refused. */
static void test_png(void **state)
{
    (void)state;
    char png[300], args[700], out[4096];
    snprintf(png, sizeof png, "%s/g.png", dir);
    snprintf(args, sizeof args, "landscape %s --out %s", net3, png);
    /* fontconfig's caches are still allocated at exit: not a leak of pucker's (the file says
     * why); the variable only matters for sanitizer builds */
    const char *old = getenv("LSAN_OPTIONS");
    char *saved = old ? strdup(old) : NULL;
    setenv("LSAN_OPTIONS", "suppressions=tests/lsan-fontconfig.supp:print_suppressions=0", 1);
    int st = tu_run_cli(args, out, sizeof out);
    if (saved)
        setenv("LSAN_OPTIONS", saved, 1);
    else
        unsetenv("LSAN_OPTIONS");
    free(saved);
    if (st != 0)
        fail_msg("'%s': exit %d: %s", args, st, out);
    size_t n = 0;
    unsigned char *b = tu_slurp(png, &n);
    assert_non_null(b);
    static const unsigned char sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    assert_true(n > 33);
    assert_memory_equal(b, sig, 8);
    assert_int_equal(be32(b + 8), 13); /* IHDR length */
    assert_memory_equal(b + 12, "IHDR", 4);
    assert_int_equal(be32(b + 16), 1800);
    assert_int_equal(be32(b + 20), 1200);
    free(b);
    cairo_surface_t *s = cairo_image_surface_create_from_png(png);
    assert_int_equal(cairo_surface_status(s), CAIRO_STATUS_SUCCESS);
    int w = cairo_image_surface_get_width(s), h = cairo_image_surface_get_height(s);
    int stride = cairo_image_surface_get_stride(s);
    const unsigned char *d = cairo_image_surface_get_data(s);
    long dark = 0, coloured = 0;
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            uint32_t p;
            memcpy(&p, d + (size_t)y * (size_t)stride + 4 * (size_t)x, 4);
            int r = (int)(p >> 16 & 255), g = (int)(p >> 8 & 255), bl = (int)(p & 255);
            if (r + g + bl < 3 * 128)
                dark++;
            if (abs(r - g) > 60 || abs(bl - g) > 60)
                coloured++;
        }
    cairo_surface_destroy(s);
    if (dark < 1000 || coloured < 10)
        fail_msg("%ld dark and %ld coloured pixels", dark, coloured);
    snprintf(args, sizeof args, "landscape %s --out %s/g.pdf", net3, dir);
    assert_int_equal(tu_run_cli(args, out, sizeof out), 2);
    assert_non_null(strstr(out, "only SVG or PNG"));
}

/* -- export -- */

/* little-endian binary64 at p */
static double le_double(const unsigned char *p)
{
    uint64_t u = 0;
    for (int k = 7; k >= 0; k--)
        u = u << 8 | p[k];
    double v;
    memcpy(&v, &u, sizeof v);
    return v;
}

/* Lines of a text file split into whitespace-separated numbers: up to 16 per line. */
static size_t read_table(const char *path, double (*rows)[16], size_t cap, int *n_cols)
{
    FILE *f = fopen(path, "r");
    if (!f)
        fail_msg("cannot read %s", path);
    char line[2048];
    size_t n = 0;
    while (fgets(line, sizeof line, f) && n < cap) {
        int c = 0;
        char *p = line, *e;
        for (;;) {
            double v = strtod(p, &e);
            if (e == p || c == 16)
                break;
            rows[n][c++] = v;
            p = e;
        }
        n_cols[n++] = c;
    }
    fclose(f);
    return n;
}

/* Check a record of points.* against a state: the first 3 n_nodes doubles are the Cartesian
 * coordinates of its nodes (bit for bit), the rest zeros; the three moments of inertia of the
 * line sum to the trace 2 sum |r_i - c|^2 (unit masses). */
static void check_record(const unsigned char *rec, size_t D, const pk_model *m, const double *x,
                         const double *mom)
{
    size_t nn = pk_model_n_nodes(m);
    double c[3] = {0, 0, 0}, r[3];
    for (size_t i = 0; i < nn; i++) {
        pk_model_node_cartesian(m, x, i, r);
        for (int a = 0; a < 3; a++) {
            assert_true(le_double(rec + 8 * (3 * i + (size_t)a)) == r[a]);
            c[a] += r[a] / (double)nn;
        }
    }
    for (size_t i = 3 * nn; i < D; i++)
        assert_true(le_double(rec + 8 * i) == 0.0);
    double tr = 0.0;
    for (size_t i = 0; i < nn; i++) {
        pk_model_node_cartesian(m, x, i, r);
        for (int a = 0; a < 3; a++)
            tr += 2.0 * (r[a] - c[a]) * (r[a] - c[a]);
    }
    /* the eigenvalues of a 3x3 tensor of entries ~tr sum to its trace to a few ulps of tr; the
     * file's 17 digits are exact */
    assert_close(mom[0] + mom[1] + mom[2], tr, 1e-12, 0.0);
    assert_true(mom[0] <= mom[1] && mom[1] <= mom[2]);
}

/* pucker kinetics --export-pathsample on the (2,2) M <= 3 network, read back by the layout of
 * docs/catalog.md: min.data (E, ln prod, pg order, 3 moments) against /minima_ln_prod, ts.data
 * (E, ln prod, pg order, min1, min2 1-based, 3 moments) against the proved rows in order,
 * points.min/points.ts of D doubles per record (file sizes, the coordinates), the saddle CSV's
 * rates against the Vineyard formula written out here, the JSON parsed. */
static void test_export(void **state)
{
    (void)state;
    char ex[300], args[800], out[4096], p[400];
    snprintf(ex, sizeof ex, "%s/ex", dir);
    const double T = 0.004;
    snprintf(args, sizeof args, "kinetics %s --T 0.004 --export-pathsample %s", net3, ex);
    assert_int_equal(tu_run_cli(args, out, sizeof out), 0);
    pk_err err = {0, ""};
    pk_network *n = pk_network_open_read(net3, &err);
    pk_catalog *c = pk_catalog_open_read(net3, &err);
    assert_non_null(n);
    assert_non_null(c);
    size_t nm = pk_network_n_minima(n), ns = pk_network_n_saddles(n);
    assert_int_equal(nm, 4);
    static double rows[64][16];
    int cols[64];
    snprintf(p, sizeof p, "%s/min.data", ex);
    assert_int_equal(read_table(p, rows, 64, cols), nm);
    /* D = 3 x the largest node count of the minima's models */
    pk_model **mod = calloc(nm, sizeof *mod);
    size_t D = 0;
    for (size_t j = 0; j < nm; j++) {
        pk_catalog_minimum mn;
        assert_int_equal(pk_catalog_get_minimum(c, j, &mn, &err), PK_OK);
        mod[j] = pk_catalog_record_model(c, mn.record, &err);
        assert_non_null(mod[j]);
        if (3 * pk_model_n_nodes(mod[j]) > D)
            D = 3 * pk_model_n_nodes(mod[j]);
    }
    size_t nb = 0;
    snprintf(p, sizeof p, "%s/points.min", ex);
    unsigned char *pm = tu_slurp(p, &nb);
    assert_non_null(pm);
    assert_int_equal(nb, nm * D * 8);
    for (size_t j = 0; j < nm; j++) {
        pk_minimum_rec mr;
        pk_network_get_minimum(n, j, &mr, NULL);
        assert_int_equal(cols[j], 6);
        assert_true(rows[j][0] == mr.energy); /* %.17g round-trips a double exactly */
        assert_true(rows[j][1] == mr.ln_prod_positive);
        assert_true(rows[j][2] == 1.0);
        pk_catalog_minimum mn;
        pk_catalog_get_minimum(c, j, &mn, &err);
        double *x = malloc(pk_model_n_dof(mod[j]) * sizeof *x);
        assert_int_equal(pk_catalog_read_coords(c, mn.record, x, pk_model_n_dof(mod[j]), &err),
                         PK_OK);
        check_record(pm + j * D * 8, D, mod[j], x, &rows[j][3]);
        free(x);
    }
    free(pm);
    snprintf(p, sizeof p, "%s/ts.data", ex);
    size_t nts = read_table(p, rows, 64, cols);
    snprintf(p, sizeof p, "%s/points.ts", ex);
    unsigned char *pt = tu_slurp(p, &nb);
    assert_non_null(pt);
    assert_int_equal(nb, nts * D * 8);
    /* the rows written: proved, both sides in the catalog; this network has no saddle found
     * from both its sides (the CLI says 0 duplicates), so one line per such row, in order */
    assert_non_null(strstr(out, "0 duplicates"));
    size_t t = 0;
    for (size_t i = 0; i < ns; i++) {
        pk_saddle_rec r;
        pk_network_get_saddle(n, i, &r, NULL);
        if (r.status != 0 || r.min_a < 0 || r.min_b < 0)
            continue;
        assert_true(t < nts);
        assert_int_equal(cols[t], 8);
        assert_true(rows[t][0] == r.energy);
        assert_true(rows[t][1] == r.ln_prod_positive);
        assert_true(rows[t][2] == 1.0);
        assert_true(rows[t][3] == (double)(r.min_a + 1));
        assert_true(rows[t][4] == (double)(r.min_b + 1));
        double *x = malloc((size_t)r.n_dof * sizeof *x);
        assert_int_equal(pk_network_read_coords(n, i, x, (size_t)r.n_dof, &err), PK_OK);
        check_record(pt + t * D * 8, D, mod[r.minimum_from], x, &rows[t][5]);
        free(x);
        t++;
    }
    assert_int_equal(t, nts);
    assert_true(nts >= 6);
    free(pt);
    /* the saddle table's rates: (1/2pi) exp((ln P_a - ln P_s)/2) exp(-barrier_a / T) */
    snprintf(p, sizeof p, "%s/network_saddles.csv", ex);
    size_t len = 0;
    char *csv = (char *)tu_slurp(p, &len);
    assert_non_null(csv);
    csv = realloc(csv, len + 1);
    csv[len] = 0;
    assert_int_equal(tu_csv_rows(csv), ns);
    for (size_t i = 0; i < ns; i++) {
        pk_saddle_rec r;
        pk_network_get_saddle(n, i, &r, NULL);
        double want =
            exp(0.5 * (r.ln_prod_a - r.ln_prod_positive)) * exp(-r.barrier_a / T) / (2.0 * M_PI);
        /* 17 digits printed; exp and the products round in the last few bits */
        assert_close(tu_csv_num(csv, i, "rate_a_to_b"), want, 1e-14, 0.0);
        assert_true(tu_csv_num(csv, i, "min_a") == (double)r.min_a);
    }
    free(csv);
    snprintf(p, sizeof p, "%s/network.json", ex);
    char *js = (char *)tu_slurp(p, &len);
    js = realloc(js, len + 1);
    js[len] = 0;
    json_t *o = tu_json_parse(js);
    assert_non_null(o);
    assert_int_equal(json_array_size(json_object_get(o, "minima")), nm);
    assert_int_equal(json_array_size(json_object_get(o, "saddles")), ns);
    assert_true(tu_json_num(o, "T") == T);
    json_decref(o);
    free(js);
    for (size_t j = 0; j < nm; j++)
        pk_model_destroy(mod[j]);
    free(mod);
    pk_catalog_destroy(c);
    pk_network_close(n);
    /* a catalog without a network: no ln prod, refused naming the minimum */
    snprintf(args, sizeof args, "kinetics %s --T 0.004 --export-pathsample %s/ex2", cat3, dir);
    assert_int_equal(tu_run_cli(args, out, sizeof out), 2);
    assert_non_null(strstr(out, "minimum 0 has no ln prod"));
}

/* -- annealing -- */

/* Write a synthetic network into a copy of catalog src: minima energies E and ln prods lp, and
 * for every pair k the saddle (a[k], b[k]) at energy es[k] with ln prod lps[k], as two rows (one
 * found from each side, n_equivalent 1). */
static pk_network *synth(const char *src, const char *name, size_t nm, const double *E,
                         const double *lp, size_t np, const size_t *a, const size_t *b,
                         const double *es, const double *lps)
{
    char path[400], cmd[1000];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    snprintf(cmd, sizeof cmd, "cp '%s' '%s'", src, path);
    assert_int_equal(system(cmd), 0);
    pk_err err = {0, ""};
    pk_network *n = pk_network_open(path, 2 * np + 2, 16, &err);
    if (!n)
        fail_msg("%s", err.msg);
    assert_int_equal(pk_network_n_minima(n), nm);
    for (size_t j = 0; j < nm; j++) {
        pk_minimum_rec mr = {lp[j], E[j], 1, 1};
        assert_int_equal(pk_network_set_minimum(n, j, &mr, &err), PK_OK);
    }
    for (size_t k = 0; k < np; k++)
        for (int side = 0; side < 2; side++) {
            size_t f = side ? b[k] : a[k], o = side ? a[k] : b[k];
            pk_saddle_rec r;
            memset(&r, 0, sizeof r);
            r.minimum_from = (int64_t)f;
            r.n_equivalent = 1;
            r.energy = es[k];
            r.ln_prod_positive = lps[k];
            r.index = 1;
            r.index_exact = 1;
            r.min_a = (int64_t)f;
            r.min_b = (int64_t)o;
            r.energy_a = E[f];
            r.energy_b = E[o];
            r.barrier_a = es[k] - E[f];
            r.barrier_b = es[k] - E[o];
            r.ln_prod_a = lp[f];
            r.ln_prod_b = lp[o];
            r.index_exact_a = r.index_exact_b = 1;
            snprintf(r.method, sizeof r.method, "synthetic");
            if (pk_network_append(n, &r, NULL, &err) != PK_OK)
                fail_msg("%s", err.msg);
        }
    pk_network_close(n);
    n = pk_network_open_read(path, &err);
    if (!n)
        fail_msg("%s", err.msg);
    return n;
}

/* Vineyard's rate written out (unit masses) */
static double vine(double lp_min, double lp_s, double barrier, double T)
{
    return exp(0.5 * (lp_min - lp_s)) * exp(-barrier / T) / (2.0 * M_PI);
}

/* p1(t_end) of dp1/dt = k01(T(t)) (1 - p1) - k10(T(t)) p1 with T(t) = T0 - r t: the integrating
 * factor solution p1 = exp(-L(t)) (p1(0) + int_0^t k01 exp(L) ds), L = int_0^t (k01 + k10),
 * evaluated by the trapezoidal rule on 400000 intervals (error O(h^2), below 1e-10 here: halving
 * h changes the result by less than that). */
static double two_state_exact(double p10, double T0, double T1, double rate, const double *E,
                              const double *lp, double es, double lps)
{
    const long N = 400000;
    double tend = (T0 - T1) / rate, h = tend / (double)N;
    double L = 0.0, I = 0.0, fprev = 0.0, gprev = 0.0;
    for (long i = 0; i <= N; i++) {
        double T = T0 - rate * h * (double)i;
        double k01 = vine(lp[0], lps, es - E[0], T), k10 = vine(lp[1], lps, es - E[1], T);
        double g = k01 + k10;
        if (i > 0)
            L += 0.5 * h * (g + gprev);
        double f = k01 * exp(L);
        if (i > 0)
            I += 0.5 * h * (f + fprev);
        fprev = f;
        gprev = g;
    }
    return exp(-L) * (p10 + I);
}

/* Two minima and one saddle, cooled from 0.02 to 0.004 at rate 1e-5 (the occupations freeze out
 * on the way): the annealed occupation of minimum 1 against the integrating-factor solution. The
 * split step exp(G(T_end) dt/2) exp(G(T_start) dt/2) is second order in time: with 500 and 1000
 * steps the errors must fall by a factor near 4 (3..5; measured 2.12e-6 and 5.31e-7), and the
 * 1000-step error be below 2e-6 (4x the measured one). Probability is conserved to 1e-12 (each
 * exponential is a stochastic matrix to rounding). */
static void test_anneal_two_state(void **state)
{
    (void)state;
    const double E[2] = {0.0, 0.01}, lp[2] = {2.0, 1.0}, es = 0.03, lps = 1.5;
    const size_t a = 0, b = 1;
    pk_network *n = synth(cat2, "two.h5", 2, E, lp, 1, &a, &b, &es, &lps);
    const double T0 = 0.02, T1 = 0.004, rate = 1e-5;
    double want = two_state_exact(0.5, T0, T1, rate, E, lp, es, lps);
    double p[2], err_n[2];
    pk_err err = {0, ""};
    const size_t steps[2] = {500, 1000};
    for (int s = 0; s < 2; s++) {
        assert_int_equal(pk_kinetics_anneal(n, T0, T1, rate, steps[s], NULL, p, &err), PK_OK);
        assert_close(p[0] + p[1], 1.0, 0.0, 1e-12);
        err_n[s] = fabs(p[1] - want);
    }
    if (!(err_n[1] < 2e-6) || !(err_n[0] / err_n[1] > 3.0 && err_n[0] / err_n[1] < 5.0))
        fail_msg("p1 exact %.12g: errors %.3g (500 steps), %.3g (1000 steps)", want, err_n[0],
                 err_n[1]);
    /* bad input */
    assert_int_equal(pk_kinetics_anneal(n, T1, T0, rate, 10, NULL, p, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "T0 > T1"));
    assert_int_equal(pk_kinetics_anneal(n, T0, T1, 0.0, 10, NULL, p, &err), PK_EINVAL);
    const double bad[2] = {0.7, 0.7};
    assert_int_equal(pk_kinetics_anneal(n, T0, T1, rate, 10, bad, p, &err), PK_EINVAL);
    pk_network_close(n);
}

/* Three minima, three saddles (a cycle), detailed balance by construction: at slow cooling the
 * occupation at T1 approaches the Boltzmann occupation exp(-F/T1)/Z of the harmonic free
 * energies F = E + (T1/2) ln prod (written out here). The lag behind equilibrium is first order
 * in the cooling rate: the deviation must fall by a factor near 10 (6..14) per decade of rate
 * (measured 3.15e-3, 3.38e-4, 3.33e-5 at rates 1e-6, 1e-7, 1e-8), and be below 1e-4 at the
 * slowest. 30000 steps resolve the lag (300 steps give 7.7e-5 at 1e-7: too few steps hold each
 * half step at one temperature long enough to relax further, so the result lies closer to
 * equilibrium than the true lag). pk_kinetics_boltzmann gives the same occupation to
 * rounding. */
static void test_anneal_boltzmann(void **state)
{
    (void)state;
    /* 4 minima in the catalog; minimum 3 is joined to 0 by a high saddle */
    const double E[4] = {0.0, 0.004, 0.008, 0.006}, lp[4] = {2.0, 1.0, 3.0, 2.5};
    const size_t a[4] = {0, 1, 0, 0}, b[4] = {1, 2, 2, 3};
    const double es[4] = {0.02, 0.022, 0.025, 0.024}, lps[4] = {1.5, 1.5, 1.5, 1.0};
    pk_network *n = synth(cat3, "three.h5", 4, E, lp, 4, a, b, es, lps);
    const double T0 = 0.02, T1 = 0.005;
    double pi[4], z = 0.0, fmn = INFINITY;
    for (int j = 0; j < 4; j++)
        fmn = fmin(fmn, E[j] + 0.5 * T1 * lp[j]);
    for (int j = 0; j < 4; j++)
        z += pi[j] = exp(-(E[j] + 0.5 * T1 * lp[j] - fmn) / T1);
    for (int j = 0; j < 4; j++)
        pi[j] /= z;
    pk_err err = {0, ""};
    double bz[4];
    assert_int_equal(pk_kinetics_boltzmann(n, T1, bz, &err), PK_OK);
    for (int j = 0; j < 4; j++)
        assert_close(bz[j], pi[j], 1e-13, 0.0); /* a few exp and divisions */
    const double rates[3] = {1e-6, 1e-7, 1e-8};
    double dev[3];
    for (int r = 0; r < 3; r++) {
        double p[4];
        assert_int_equal(pk_kinetics_anneal(n, T0, T1, rates[r], 30000, NULL, p, &err), PK_OK);
        dev[r] = 0.0;
        for (int j = 0; j < 4; j++)
            dev[r] = fmax(dev[r], fabs(p[j] - pi[j]));
    }
    if (!(dev[2] < 1e-4) || !(dev[0] / dev[1] > 6 && dev[0] / dev[1] < 14) ||
        !(dev[1] / dev[2] > 6 && dev[1] / dev[2] < 14))
        fail_msg("deviations from Boltzmann at rates 1e-6, 1e-7, 1e-8: %.3g %.3g %.3g", dev[0],
                 dev[1], dev[2]);
    pk_network_close(n);
}

/* -- the rate theory against Langevin dynamics -- */

/* The 1-D double well V = (x^2 - 1)^2 (barrier 1, unit mass): minima +-1 with omega_0^2 = 8,
 * barrier top 0 with omega_b^2 = 4. Cores |x| > 0.5 (core 1 for x > 0.5, 0 for x < -0.5, both in
 * the watched class): the rate of one direction is n_out / time_in. */
typedef struct {
    pk_lv_cores cores;
    double dt;
} dw_ctx;

static double dw_energy(void *ctx, const double *x, double *g)
{
    (void)ctx;
    g[0] = 4.0 * x[0] * (x[0] * x[0] - 1.0);
    return (x[0] * x[0] - 1.0) * (x[0] * x[0] - 1.0);
}

static double dw_T;
static double dw_temperature(void *ctx, long t, long n_steps)
{
    (void)ctx;
    (void)t;
    (void)n_steps;
    return dw_T;
}

static int dw_observe(void *ctx, long t, long n_steps, double T, const double *x, double e)
{
    (void)t;
    (void)n_steps;
    (void)T;
    (void)e;
    dw_ctx *c = ctx;
    long core = x[0] > 0.5 ? 1 : x[0] < -0.5 ? 0 : -1;
    pk_lv_cores_step(&c->cores, core, 1, 1, c->dt);
    return 0;
}

/* The expected rate, independent of the integrator: Kramers' spatial-diffusion transmission
 * kappa = sqrt(1 + a^2) - a, a = gamma / (2 omega_b), times the exact 1-D transition-state rate
 * sqrt(T / 2pi) exp(-V(0)/T) / int_{x<0} exp(-V/T) dx (the well's partition function by
 * Simpson's rule on [-3, 0], where exp(-V/T) < exp(-64/T) at the left end). */
static double dw_expected(double T, double gamma, double *harmonic)
{
    size_t nq = 30000;
    double h = 3.0 / (double)nq, zw = 0.0;
    for (size_t i = 0; i <= nq; i++) {
        double x = -3.0 + h * (double)i, v = (x * x - 1.0) * (x * x - 1.0);
        double wgt = (i == 0 || i == nq) ? 1.0 : (i % 2 ? 4.0 : 2.0);
        zw += wgt * exp(-v / T);
    }
    zw *= h / 3.0;
    double a = gamma / (2.0 * 2.0), kappa = sqrt(1.0 + a * a) - a;
    *harmonic = kappa * sqrt(8.0) / (2.0 * M_PI) * exp(-1.0 / T);
    return kappa * sqrt(T / (2.0 * M_PI)) * exp(-1.0 / T) / zw;
}

/* One run of the shared BAOAB integrator (langevin_internal.h) on the double well with the core
 * counting of pk_langevin_check: the measured rate and its Poisson error into *rate, *err. */
static long dw_run(double T, double gamma, double dt, long n_steps, unsigned long seed,
                   double *rate, double *sd)
{
    dw_ctx c;
    c.dt = dt;
    dw_T = T;
    pk_lv_cores_start(&c.cores, 1, 1);
    pk_lv_opts lo = {.n = 1,
                     .n_steps = n_steps,
                     .dt = dt,
                     .friction = gamma,
                     .what = "double well",
                     .energy = dw_energy,
                     .temperature = dw_temperature,
                     .observe = dw_observe,
                     .ctx = &c};
    pk_lv_rng rng;
    pk_lv_rng_seed(&rng, seed);
    double x = 1.0, v = 0.0, g = 0.0, e = dw_energy(NULL, &x, &g);
    pk_err err = {0, ""};
    assert_int_equal(pk_lv_run(&lo, &rng, &x, &v, &g, &e, NULL, &err), PK_OK);
    *rate = (double)c.cores.n_out / c.cores.time_in;
    *sd = *rate / sqrt((double)c.cores.n_out);
    return c.cores.n_out;
}

/* The integrator and the counting of the rate check on a double well of known rate: at
 * barrier/T = 6 and gamma = 2 (a = 0.5, between the energy-diffusion and the overdamped regimes)
 * the counted rate agrees with Kramers' within 4 standard errors of the count (about 1300
 * transitions: 2.8%) plus 3% for the bias of the time step dt = 0.05 (measured at barrier/T 4 with
 * 4600-4800 transitions: ratios 0.971, 0.980, 1.013 +- 0.014 at dt 0.05, 0.025, 0.0125; at dt
 * 0.05 the ratio is 0.956-0.973 from barrier/T 4 to 10, docs/landscape.md). A wrong noise
 * amplitude (T off by 10%) would move the rate by exp(0.6) = 1.8, a missing factor 2pi or kappa
 * by far more, and counting recrossings of x = 0 (no cores) by several times. */
static void test_langevin_double_well(void **state)
{
    (void)state;
    int full = getenv("PK_LANGEVIN_FULL") != NULL;
    const double dt = 0.05, gamma = 2.0;
    const char *dte = getenv("PK_LV_DW_DT");
    if (dte) { /* the time step's effect: one run at barrier/T 4 with dt = PK_LV_DW_DT */
        double dt2 = atof(dte), kh, k = dw_expected(0.25, gamma, &kh), r, sd;
        long nt = dw_run(0.25, gamma, dt2, (long)(1e6 / dt2), 7, &r, &sd);
        printf("double well T 0.25 barrier/T 4 gamma %g dt %g: %ld transitions, rate %.5g +- %.2g; "
               "Kramers x exact 1-D TST %.5g (ratio %.4f +- %.4f)\n",
               gamma, dt2, nt, r, sd, k, r / k, sd / k);
        return;
    }
    if (full) {
        const double Ts[4] = {1.0 / 4, 1.0 / 6, 1.0 / 8, 1.0 / 10};
        const long steps[4] = {20000000, 100000000, 500000000, 2000000000};
        for (int i = 0; i < 4; i++) {
            double kh, k = dw_expected(Ts[i], gamma, &kh), r, sd;
            long nt = dw_run(Ts[i], gamma, dt, steps[i], 7, &r, &sd);
            printf("double well T %.5g barrier/T %.3g gamma %g dt %g: %ld transitions, rate %.5g "
                   "+- %.2g; Kramers x exact 1-D TST %.5g (ratio %.4f +- %.4f), harmonic %.5g\n",
                   Ts[i], 1.0 / Ts[i], gamma, dt, nt, r, sd, k, r / k, sd / k, kh);
        }
    }
    double kh, k = dw_expected(1.0 / 6, gamma, &kh), r, sd;
    long nt = dw_run(1.0 / 6, gamma, dt, 40000000, 7, &r, &sd);
    printf("double well barrier/T 6: %ld transitions, rate %.5g +- %.2g, expected %.5g (ratio "
           "%.4f), harmonic %.5g\n",
           nt, r, sd, k, r / k, kh);
    assert_true(nt > 500);
    if (!(fabs(r - k) <= 4.0 * sd + 0.03 * k))
        fail_msg("double well: rate %.5g +- %.2g, Kramers %.5g", r, sd, k);
}

static void print_check(const char *what, double T, const pk_langevin_check_result *r)
{
    printf("%s T %.5g: barrier %.10g (barrier/T %.3g), lambda_neg %.6g, lambda_min %.4g, ln prod "
           "min %.8g saddle %.8g, HTST %.5g, Kramers factor %.4f -> %.5g; Langevin %zu "
           "transitions in %zu trajectories, time %.4g, rate %.5g +- %.2g (spread %.2g) (ratio "
           "%.3f +- %.3f), burn-in %ld, %ld steps, %.1f s\n",
           what, T, r->barrier, r->barrier / T, r->lambda_neg, r->lambda_min, r->ln_prod_min,
           r->ln_prod_saddle, r->rate_htst, r->kramers, r->rate_kramers, r->n_escaped, r->n_traj,
           r->total_time, r->rate, r->rate_stderr, r->rate_stderr_traj, r->rate / r->rate_kramers,
           r->rate_stderr / r->rate_kramers, r->burn_in, r->steps, r->seconds);
    if (!isnan(r->mode_var_ratio[0]))
        printf(
            "  %s T %.5g lowest modes of the minimum: lambda %.4g %.4g %.4g, measured variance / "
            "(T/lambda) %.3f %.3f %.3f\n",
            what, T, r->mode_lambda[0], r->mode_lambda[1], r->mode_lambda[2], r->mode_var_ratio[0],
            r->mode_var_ratio[1], r->mode_var_ratio[2]);
}

/* What one check asserts about the ratio of the Langevin rate to Vineyard x Kramers. */
enum { CHECK_NONE, CHECK_FACTOR2, CHECK_FAR_BELOW };

/* One check: the states are a minimum and an index-1 saddle at fixed cell (0 and 1 negative
 * eigenvalues, max |grad| <= 1e-9), at least min_count transitions are counted, and the ratio of
 * the Langevin rate to Vineyard x Kramers is
 * - CHECK_FACTOR2: within a factor 2 of 1 (the (2,2) flip at barrier/T 5.6, measured 0.61 +- 0.03
 *   in docs/landscape.md "Langevin check", the harmonic deviation shrinking as T falls; a missing
 *   2pi, a square root of the prefactor, a wrong mass convention or temperature of the shared
 *   integrator, the missing Kramers factor or recrossings counted as flips each move it by more
 *   than 2),
 * - CHECK_FAR_BELOW: below 0.1 (the single impurity at R = 6, measured 0.008-0.02 at barrier/T 5
 *   to 8: the saddle's soft bending modes are far outside their harmonic region there; a check
 *   that there is no hidden agreement to explain away),
 * with the count's standard error added in the direction of passing. PK_LV_EXP="n_traj steps
 * friction stationary burn_in seed dt" with PK_LV_T and PK_LV_SYS (a substring of the system's
 * name) runs one measurement instead and asserts nothing (how the tables were made). */
static void one_check(const char *what, const pk_model *m, const double *xm, const double *xs,
                      size_t n_eq, double T, size_t n_traj, long max_steps, int stationary,
                      size_t min_count, int check)
{
    pk_langevin_check_opts o = pk_langevin_check_opts_default();
    o.T = T;
    o.n_traj = n_traj;
    o.max_steps = max_steps;
    o.stationary = stationary;
    o.seed = 3;
    const char *ex = getenv("PK_LV_EXP");
    if (ex) {
        long st = 0, bi = -1;
        double fr = 0.5;
        unsigned long seed = 3;
        sscanf(ex, "%zu %ld %lg %d %ld %lu %lg", &o.n_traj, &st, &fr, &o.stationary, &bi, &seed,
               &o.dt);
        o.max_steps = st;
        o.friction = fr;
        o.burn_in = bi;
        o.seed = seed;
        const char *te = getenv("PK_LV_T");
        if (te)
            o.T = T = atof(te);
        const char *sy = getenv("PK_LV_SYS");
        if (sy && !strstr(what, sy))
            return;
        check = CHECK_NONE;
        min_count = 0;
    }
    pk_langevin_check_result r;
    pk_err err = {0, ""};
    if (pk_langevin_check(m, xm, xs, n_eq, &o, &r, &err) != PK_OK)
        fail_msg("%s: %s", what, err.msg);
    print_check(what, T, &r);
    assert_int_equal(r.n_negative_min, 0);
    assert_int_equal(r.n_negative_saddle, 1);
    assert_true(r.max_grad_min <= 1e-9 && r.max_grad_saddle <= 1e-9);
    if (r.n_escaped < min_count)
        fail_msg("%s at T %g: %zu transitions counted, want >= %zu", what, T, r.n_escaped,
                 min_count);
    double q = r.rate / r.rate_kramers, sq = r.rate_stderr / r.rate_kramers;
    if ((check == CHECK_FACTOR2 && !(q + sq > 0.5 && q - sq < 2.0)) ||
        (check == CHECK_FAR_BELOW && !(q - sq < 0.1)))
        fail_msg("%s at T %g: Langevin rate %.5g +- %.2g, Vineyard x Kramers %.5g (ratio %.3f)",
                 what, T, r.rate, r.rate_stderr, r.rate_kramers, q);
}

/* The single impurity at R = 6 (docs/landscape.md, gamma 30.45: the flat state is the saddle of
 * the flip) and the single flip of the (2,2) M <= 3 network's minimum 1 (two equivalent flips),
 * at the minimum's fixed cell: the stationary count of committed transitions (each trajectory
 * equilibrated first) against Vineyard x Kramers. make test runs one temperature of each with
 * short runs (about 3 s of CPU each); PK_LANGEVIN_FULL=1 (make landscape) runs the table of
 * docs/landscape.md: three temperatures of each, and the first passage from rest at one. */
static void test_langevin(void **state)
{
    (void)state;
    int full = getenv("PK_LANGEVIN_FULL") != NULL;
    pk_impurities imp = {PK_IMP_SINGLE, 0, 0, 0, NULL};
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(6), imp, 0.1, 1.0, 0.015169399110511);
    size_t n = pk_model_n_dof(m);
    double *xu = malloc(n * sizeof *xu), *xf = malloc(n * sizeof *xf);
    pk_model_reference_state(m, xu);
    pk_model_reference_state(m, xf);
    signed char up = 1;
    pk_spins_apply(m, &up, 0.1, xu);
    pk_relax_opts ro = pk_relax_opts_default();
    ro.grad_tol = 1e-11;
    pk_relax_result rr;
    pk_err err = {0, ""};
    assert_int_equal(pk_relax(m, xu, &ro, &rr, &err), PK_OK);
    ro.flat = 1;
    assert_int_equal(pk_relax(m, xf, &ro, &rr, &err), PK_OK);
    const char *r6 = "single impurity R=6";
    if (full) {
        one_check(r6, m, xu, xf, 1, 0.0011, 2, 150000, 1, 0, CHECK_NONE);
        one_check(r6, m, xu, xf, 1, 0.0008, 4, 500000, 1, 0, CHECK_NONE);
        one_check(r6, m, xu, xf, 1, 0.00065, 8, 1200000, 1, 0, CHECK_NONE);
        one_check(r6, m, xu, xf, 1, 0.0015, 20, 10000000, 0, 0, CHECK_NONE);
    } else {
        one_check(r6, m, xu, xf, 1, 0.0011, 2, 150000, 1, 10, CHECK_FAR_BELOW);
    }
    free(xu);
    free(xf);
    pk_model_destroy(m);
    /* the array: minimum 1 of the (2,2) network and its saddle row */
    pk_network *nw = pk_network_open_read(net3, &err);
    pk_catalog *c = pk_catalog_open_read(net3, &err);
    assert_non_null(nw);
    assert_non_null(c);
    pk_saddle_rec sr;
    int found = 0;
    for (size_t i = 0; i < pk_network_n_saddles(nw) && !found; i++) {
        pk_network_get_saddle(nw, i, &sr, NULL);
        if (sr.minimum_from == 1 && sr.status == 0) {
            found = 1;
            pk_catalog_minimum mn;
            assert_int_equal(pk_catalog_get_minimum(c, 1, &mn, &err), PK_OK);
            m = pk_catalog_record_model(c, mn.record, &err);
            assert_non_null(m);
            n = pk_model_n_dof(m);
            double *xm = malloc(n * sizeof *xm), *xs = malloc(n * sizeof *xs);
            assert_int_equal(pk_catalog_read_coords(c, mn.record, xm, n, &err), PK_OK);
            assert_int_equal(pk_network_read_coords(nw, i, xs, n, &err), PK_OK);
            const char *a22 = "(2,2) gamma 60 minimum 1";
            size_t ne = (size_t)sr.n_equivalent;
            if (full) {
                one_check(a22, m, xm, xs, ne, 0.002, 8, 400000, 1, 0, CHECK_NONE);
                one_check(a22, m, xm, xs, ne, 0.0016, 8, 1000000, 1, 0, CHECK_NONE);
                one_check(a22, m, xm, xs, ne, 0.00125, 10, 5000000, 1, 0, CHECK_NONE);
                one_check(a22, m, xm, xs, ne, 0.002, 40, 10000000, 0, 0, CHECK_NONE);
            } else {
                one_check(a22, m, xm, xs, ne, 0.002, 4, 300000, 1, 50, CHECK_FACTOR2);
            }
            free(xm);
            free(xs);
            pk_model_destroy(m);
        }
    }
    assert_true(found);
    pk_catalog_destroy(c);
    pk_network_close(nw);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_png),
        cmocka_unit_test(test_export),
        cmocka_unit_test(test_anneal_two_state),
        cmocka_unit_test(test_anneal_boltzmann),
        cmocka_unit_test(test_langevin_double_well),
        cmocka_unit_test(test_langevin),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
