/* Outputs of the state and pattern commands through the CLI, --json and text, read by jansson
 * and by fields: patterns, threshold, structure, profile, render, export and relax; and results
 * that cannot be written (standard output on a full device) as a user meets them: exit 1 and a
 * message, never exit 0 with the results lost.
 *
 * Expected values are derived: the counts of supercells sigma(N) and colourings sigma(N) 2^N
 * (Hermite normal forms of index N), correlations +1 of the ferro state and -1 (nearest
 * neighbours) of the square checkerboard, the least-squares line through the scan's points
 * computed here, kappa_tilde = 4 Omega0 k / (3 gamma) on the triangular host, I(q) = I(-q) for
 * real heights, distances along a lattice direction |i a1 + j a2|, 3 R^2 nodes and 2 triangles
 * per node in the periodic hexagon, per-node energies adding up to the relaxed energy. */
#include "testutil.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>

static char out[1 << 20];
static char dir[200];

static int setup(void **state)
{
    (void)state;
    if (tu_tmpdir_create(dir, sizeof dir, "covout") != 0)
        return -1;
    char args[1024];
    /* (4,4) array in R = 8: 192 nodes, four impurities, started +-+- at gamma = 40 */
    snprintf(args, sizeof args,
             "relax --hex 8 --array 4,4 --gamma 40 --pattern +-+- --quiet --json --save %s/st.h5 "
             "> %s/st.json",
             dir, dir);
    if (tu_run_cli(args, out, sizeof out) != 0)
        return -1;
    snprintf(args, sizeof args,
             "candidates --array 2,2 --hex 4 --gamma 40 --quiet --catalog %s/c.h5", dir);
    return tu_run_cli(args, out, sizeof out) == 0 ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    return tu_tmpdir_remove(dir);
}

/* the shared CLI runners of testutil.c, on this file's output buffer */
#define stdout_of(...) tu_cli_stdout(out, sizeof out, 0, __VA_ARGS__)
#define json_of(...) tu_cli_json(out, sizeof out, __VA_ARGS__)
#define expect_fail(want, word, ...) tu_cli_fails(out, sizeof out, want, word, __VA_ARGS__)

/* The whole file as a NUL-terminated string (caller frees). */
static char *slurp_text(const char *path)
{
    size_t n = 0;
    unsigned char *b = tu_slurp(path, &n);
    if (!b)
        fail_msg("cannot read %s", path);
    char *s = malloc(n + 1);
    assert_non_null(s);
    memcpy(s, b, n);
    s[n] = '\0';
    free(b);
    return s;
}

static size_t count_of(const char *s, const char *what)
{
    size_t n = 0;
    for (const char *p = strstr(s, what); p; p = strstr(p + 1, what))
        n++;
    return n;
}

/* sum of the divisors of n: the Hermite normal forms (supercells) of index n */
static long sigma(long n)
{
    long s = 0;
    for (long d = 1; d <= n; d++)
        if (n % d == 0)
            s += d;
    return s;
}

/* -- results on a full device: exit 1 naming standard output -- */

/* `pucker ARGS` with standard output on /dev/full (every write fails: ENOSPC) and stderr read:
 * exit 1 and a message naming word. */
static void full_fails(const char *args, const char *word)
{
    const char *bin = getenv("PUCKER");
    char cmd[2048];
    /* stderr to the pipe first, then stdout to /dev/full */
    snprintf(cmd, sizeof cmd, "%s %s 2>&1 >/dev/full", bin && *bin ? bin : "./pucker", args);
    FILE *p = popen(cmd, "r");
    assert_non_null(p);
    size_t n = fread(out, 1, sizeof out - 1, p);
    out[n] = '\0';
    int st = pclose(p);
    assert_true(WIFEXITED(st));
    if (WEXITSTATUS(st) != 1 || !strstr(out, ": error: ") || !strstr(out, word))
        fail_msg("pucker %s >/dev/full: exit %d, want 1 naming '%s':\n%s", args, WEXITSTATUS(st),
                 word, out);
}

static void test_stdout_full(void **state)
{
    (void)state;
    static const char *const cmds[] = {
        "relax --hex 4 --quiet --json",
        "relax --hex 4 --quiet",
        "patterns --hex 4 --array 2,2 --json",
        "patterns --hex 4 --array 2,2 --draw",
        "theory --nmax 2 --json",
        "threshold --scan-R 3:3 --quiet --json",
    };
    for (size_t i = 0; i < sizeof cmds / sizeof cmds[0]; i++)
        full_fails(cmds[i], "standard output");
    /* export writes its own stream: the same on standard output */
    char args[600];
    snprintf(args, sizeof args, "export %s/st.h5 --format csv", dir);
    full_fails(args, "csv");
}

/* -- patterns -- */

static void test_patterns_json(void **state)
{
    (void)state;
    /* square host, (2,0) array in a half-side 4 domain: 16 impurities */
    json_t *o = json_of("patterns --lattice square --square 4 --array 2,0 --json --enumerate 4 "
                        "--list --shells 2");
    assert_string_equal(json_string_value(json_object_get(o, "lattice")), "square");
    size_t ni = (size_t)tu_json_num(o, "n_impurities");
    assert_int_equal(ni, 16);
    json_t *states = json_object_get(o, "states");
    assert_true(json_array_size(states) >= 2);
    int seen_ferro = 0, seen_checker = 0;
    for (size_t i = 0; i < json_array_size(states); i++) {
        json_t *s = json_array_get(states, i);
        const char *name = json_string_value(json_object_get(s, "name"));
        json_t *corr = json_object_get(s, "corr");
        assert_int_equal(json_array_size(corr), 2);
        if (json_is_true(json_object_get(s, "fits"))) {
            const char *pat = json_string_value(json_object_get(s, "pattern"));
            assert_non_null(pat);
            assert_int_equal(strlen(pat), ni);
        } else {
            assert_non_null(json_string_value(json_object_get(s, "reason")));
        }
        double c1 = json_number_value(json_array_get(corr, 0));
        if (strcmp(name, "ferro") == 0) {
            seen_ferro = 1;
            assert_close(c1, 1.0, 0, 1e-15); /* a mean of +1 products: exact up to rounding */
        } else if (strcmp(name, "checkerboard") == 0) {
            seen_checker = 1;
            assert_close(c1, -1.0, 0, 1e-15); /* every neighbour opposite: -1, rounding */
        }
    }
    assert_true(seen_ferro && seen_checker);
    json_t *e = json_object_get(o, "enumeration");
    assert_non_null(e);
    json_t *counts = json_object_get(e, "counts");
    assert_int_equal(json_array_size(counts), 4);
    long unique[5] = {0};
    for (size_t i = 0; i < 4; i++) {
        json_t *k = json_array_get(counts, i);
        long n = (long)tu_json_num(k, "n_sites");
        assert_int_equal(n, (long)i + 1);
        assert_int_equal((long)tu_json_num(k, "supercells"), sigma(n));
        /* counts: integers, exact */
        assert_close(tu_json_num(k, "colourings"), (double)(sigma(n) << n), 0, 0);
        unique[n] = (long)tu_json_num(k, "unique");
    }
    /* --list: every unique pattern once, at its own number of sites */
    json_t *pats = json_object_get(e, "patterns");
    long listed[5] = {0};
    for (size_t i = 0; i < json_array_size(pats); i++) {
        json_t *p = json_array_get(pats, i);
        long n = (long)tu_json_num(p, "n_sites");
        assert_true(n >= 1 && n <= 4);
        listed[n]++;
        assert_int_equal(json_array_size(json_object_get(p, "hnf")), 3);
        assert_int_equal(json_array_size(json_object_get(p, "corr")), 2);
    }
    for (int n = 1; n <= 4; n++)
        assert_int_equal(listed[n], unique[n]);
    json_decref(o);
}

static void test_patterns_text(void **state)
{
    (void)state;
    char *t = stdout_of("patterns --hex 4 --array 2,2 --draw --enumerate 3 --list --shells 4");
    /* the state table: name, N, k, "yes, <orientation>" or "no", then 4 correlations */
    int ferro_row = 0, in_ferro_drawing = 0, ferro_lines = 0;
    long enum_rows = 0, list_rows = 0;
    for (char *line = strtok(t, "\n"); line; line = strtok(NULL, "\n")) {
        char name[64], fits[16];
        long n, k, hnf_n;
        double c[4];
        if (sscanf(line, "ferro %ld %ld %15s", &n, &k, fits) == 3) {
            ferro_row = 1;
            assert_int_equal(n, 1);
            assert_string_equal(fits, "yes,");
            const char *p = strstr(line, "identity");
            assert_non_null(p);
            assert_int_equal(sscanf(p + 8, "%lf %lf %lf %lf", &c[0], &c[1], &c[2], &c[3]), 4);
            for (int s = 0; s < 4; s++)
                assert_close(c[s], 1.0, 0, 1e-12); /* printed %+6.3f: +1.000 */
            continue;
        }
        if (strncmp(line, "ferro: ", 7) == 0) {
            in_ferro_drawing = 1;
            continue;
        }
        if (in_ferro_drawing) {
            if (line[0] != ' ') {
                in_ferro_drawing = 0;
            } else {
                /* every drawn impurity of the ferro state is up */
                assert_int_equal(count_of(line, "-"), 0);
                assert_true(count_of(line, "+") > 0);
                ferro_lines++;
                continue;
            }
        }
        unsigned long long col, prim;
        size_t sc, ineq, uniq, cum;
        char tail;
        if (sscanf(line, "%ld %zu %zu %llu %llu %zu %zu %c", &hnf_n, &sc, &ineq, &col, &prim, &uniq,
                   &cum, &tail) == 7) {
            assert_int_equal((long)sc, sigma(hnf_n));
            assert_int_equal((long long)col, (long long)sigma(hnf_n) << hnf_n);
            enum_rows++;
            continue;
        }
        char key[64], cell[64];
        unsigned long long mult;
        if (sscanf(line, "%ld %63s %63s %llu", &hnf_n, key, cell, &mult) == 4 && strchr(key, ':') &&
            mult > 0)
            list_rows++;
        (void)name;
    }
    assert_true(ferro_row);
    assert_int_equal(ferro_lines, 8); /* the drawing has 8 rows */
    assert_int_equal(enum_rows, 3);
    assert_true(list_rows >= 3); /* at least one pattern per N */
}

/* -- threshold -- */

static void test_threshold_scan(void **state)
{
    (void)state;
    json_t *o = json_of("threshold --scan-R 3:6 --quiet --json");
    json_t *pts = json_object_get(o, "points");
    size_t n = json_array_size(pts);
    assert_int_equal(n, 4);
    double omega0 = tu_json_num(o, "omega0"), k = tu_json_num(o, "k");
    /* the least-squares line gamma_c = a + b / R through the points, by the normal equations */
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (size_t i = 0; i < n; i++) {
        json_t *p = json_array_get(pts, i);
        double R = tu_json_num(p, "R"), g = tu_json_num(p, "gamma_c");
        assert_close(R, 3.0 + (double)i, 0, 0); /* integer radii, exact */
        assert_true(tu_json_num(p, "gamma_lo") <= g && g <= tu_json_num(p, "gamma_hi"));
        /* the triangular host: kappa_tilde = 4 Omega0 k / (3 gamma) (a few ulps) */
        assert_close(tu_json_num(p, "kappa_tilde_c"), 4 * omega0 * k / (3 * g), 1e-13, 0);
        double x = 1.0 / R;
        sx += x, sy += g, sxx += x * x, sxy += x * g;
    }
    double b = (n * sxy - sx * sy) / (n * sxx - sx * sx), a = (sy - b * sx) / n;
    json_t *fit = json_object_get(o, "fit");
    assert_non_null(fit);
    /* 4 points, condition ~1e2: 1e-10 is far above the rounding of either solution */
    assert_close(tu_json_num(fit, "gamma_inf"), a, 1e-10, 0);
    assert_close(tu_json_num(fit, "slope"), b, 1e-10, 0);
    assert_close(tu_json_num(o, "gamma_c"), a, 1e-10, 0);
    assert_int_equal((long)tu_json_num(fit, "n"), 4);
    json_decref(o);

    /* one radius: no fit, gamma_c is that point's */
    o = json_of("threshold --scan-R 4:4 --quiet --json");
    assert_null(json_object_get(o, "fit"));
    json_t *p = json_array_get(json_object_get(o, "points"), 0);
    assert_close(tu_json_num(o, "gamma_c"), tu_json_num(p, "gamma_c"), 0, 0); /* the same double */
    json_decref(o);

    /* square host, text, R = 3 and 5: the line through two points exactly */
    char *t = stdout_of("threshold --lattice square --scan-R 3:5 --step 2 --quiet");
    double R[2], g[2], kt, ginf = NAN, slope = NAN;
    size_t rows = 0;
    for (char *line = strtok(t, "\n"); line; line = strtok(NULL, "\n")) {
        double r, gc;
        char tail;
        if (sscanf(line, "%lf %lf %lf %c", &r, &gc, &kt, &tail) == 3 && rows < 2) {
            R[rows] = r, g[rows] = gc;
            rows++;
        }
        const char *f = strstr(line, "gamma_inf = ");
        if (f)
            assert_int_equal(sscanf(f, "gamma_inf = %lf +- %*f, slope = %lf", &ginf, &slope), 2);
    }
    assert_int_equal(rows, 2);
    assert_close(R[0], 3, 0, 0); /* integer radii, exact */
    assert_close(R[1], 5, 0, 0);
    double bb = (g[0] - g[1]) / (1 / R[0] - 1 / R[1]), aa = g[0] - bb / R[0];
    /* printed with 10 decimals (points) and 6 (gamma_inf) or 4 (slope) */
    assert_close(ginf, aa, 0, 2e-6);
    assert_close(slope, bb, 0, 2e-4);
}

static void test_threshold_pattern(void **state)
{
    (void)state;
    json_t *o = json_of("threshold --hex 4 --array 2,2 --pattern +-+- --quiet --json");
    assert_string_equal(json_string_value(json_object_get(o, "mode")), "pattern");
    assert_int_equal((long)tu_json_num(o, "n_nodes"), 48); /* 3 R^2 */
    assert_int_equal((long)tu_json_num(o, "n_impurities"), 4);
    assert_true(json_is_true(json_object_get(o, "found")));
    double g = tu_json_num(o, "gamma_c"), lo = tu_json_num(o, "gamma_lo"),
           hi = tu_json_num(o, "gamma_hi");
    assert_true(lo <= g && g <= hi);
    /* the bisection stops when the bracket is narrower than pattern_rtol (1e-4) of gamma */
    assert_true(hi - lo <= 1e-4 * hi * 1.0000001);
    assert_true(tu_json_num(o, "rms_height_hi") > tu_json_num(o, "rms_floor"));
    json_t *lin = json_object_get(o, "linear");
    assert_non_null(lin);
    double gl = tu_json_num(lin, "gamma_c");
    assert_close(tu_json_num(o, "gamma_c_linear"), gl, 0, 0); /* the same double twice */
    assert_close(tu_json_num(lin, "kappa_tilde_c"),
                 4 * tu_json_num(o, "omega0") * tu_json_num(o, "k") / (3 * gl), 1e-12, 0);
    json_decref(o);

    /* text: the linear threshold line and the pattern line, read by fields */
    char *t = stdout_of("threshold --hex 4 --array 2,2 --pattern +-+- --dz 0.2 --rms-floor 1e-3");
    double gt = NAN, gp = NAN;
    for (char *line = strtok(t, "\n"); line; line = strtok(NULL, "\n")) {
        sscanf(line, "linear stability: gamma_c = %lf", &gt);
        sscanf(line, "pattern +-+-: gamma_c = %lf", &gp);
    }
    assert_close(gt, gl, 1e-9, 0); /* 10 significant digits */
    assert_true(gp >= gt * 0.99 && gp <= gt * 1.01);

    /* not buckled below --gamma-max: found false (JSON) and said so (text) */
    o = json_of("threshold --hex 4 --array 2,2 --pattern +-+- --gamma-start 5 --gamma-max 10 "
                "--quiet --json");
    assert_true(json_is_false(json_object_get(o, "found")));
    json_decref(o);
    t = stdout_of("threshold --hex 4 --array 2,2 --pattern +-+- --gamma-start 5 --gamma-max 10 "
                  "--quiet");
    assert_non_null(strstr(t, "not kept buckled up to gamma = 10"));
    /* eps < 0: a compressing impurity on the square host, linear only, text */
    t = stdout_of("threshold --lattice square --square 4 --quiet");
    assert_non_null(strstr(t, "linear stability: "));
}

static void test_threshold_failures(void **state)
{
    (void)state;
    expect_fail(2, "--scan-R", "threshold --scan-R 3:4 --pattern +");
    expect_fail(2, "--scan-R",
                "threshold --scan-R 1234567890123456789012345678901234567890"
                "123456789012345678901234567890:3");
    expect_fail(2, "--pattern", "threshold --hex 4 --array 2,2 --pattern ++ --quiet");
    expect_fail(2, "--max-evals", "threshold --hex 4 --max-evals -3");
}

/* -- structure, profile, render, export -- */

static void test_structure(void **state)
{
    (void)state;
    json_t *o = json_of("structure %s/st.h5 --predict striped --q-max 2 --json --quiet", dir);
    assert_int_equal((long)tu_json_num(o, "n_nodes"), 192);
    json_t *peaks = json_object_get(o, "peaks");
    size_t n = json_array_size(peaks);
    assert_int_equal(n, (size_t)tu_json_num(o, "n_q"));
    assert_true(n > 0);
    json_t *pr = json_object_get(o, "prediction");
    assert_non_null(pr);
    assert_string_equal(json_string_value(json_object_get(pr, "pattern")), "striped");
    assert_true(json_is_boolean(json_object_get(pr, "agrees")));
    /* real heights: I(q) = I(-q) (the sum of the same terms conjugated: rounding only) */
    for (size_t i = 0; i < n; i++) {
        json_t *p = json_array_get(peaks, i);
        long h = (long)tu_json_num(p, "h"), k = (long)tu_json_num(p, "k");
        int found = 0;
        for (size_t j = 0; j < n && !found; j++) {
            json_t *q = json_array_get(peaks, j);
            if ((long)tu_json_num(q, "h") == -h && (long)tu_json_num(q, "k") == -k) {
                assert_close(tu_json_num(q, "intensity"), tu_json_num(p, "intensity"), 1e-10,
                             1e-20);
                found = 1;
            }
        }
        assert_true(found);
        assert_true(json_is_boolean(json_object_get(p, "predicted")));
    }
    json_decref(o);
    /* CSV, relaxed positions, only the peaks above 10 % of the strongest */
    char *csv =
        stdout_of("structure %s/st.h5 --relaxed-positions --min-rel 0.1 --predict zigzag", dir);
    size_t rows = tu_csv_rows(csv);
    assert_true(rows >= 2);
    double top = 0;
    for (size_t i = 0; i < rows; i++) {
        assert_true(tu_csv_num(csv, i, "rel_intensity") >= 0.1);
        top = fmax(top, tu_csv_num(csv, i, "rel_intensity"));
        double pred = tu_csv_num(csv, i, "predicted");
        assert_true(pred == 0 || pred == 1);
    }
    assert_close(top, 1.0, 1e-6, 0); /* the strongest itself, printed with 6 digits */
}

static void test_profile(void **state)
{
    (void)state;
    char *csv = stdout_of("profile %s/st.h5 --dir 1,1 --steps 3 --impurity 1", dir);
    assert_int_equal(tu_csv_rows(csv), 7); /* -3..3 */
    for (size_t i = 0; i < 7; i++) {
        double step = tu_csv_num(csv, i, "step");
        assert_close(step, (double)i - 3, 0, 0); /* integer steps, exact */
        /* |a1 + a2| = sqrt(3) on the triangular lattice */
        assert_close(tu_csv_num(csv, i, "distance"), step * sqrt(3.0), 1e-9, 0);
        if (step == 0)
            assert_close(tu_csv_num(csv, i, "z_over_z0"), 1.0, 1e-9, 0); /* z0 / z0, 10 digits */
    }
    expect_fail(2, "--dir", "profile %s/st.h5 --dir 0,0", dir);
    expect_fail(2, "--impurity 9", "profile %s/st.h5 --impurity 9", dir);
}

static void test_render(void **state)
{
    (void)state;
    char args[1024];
    snprintf(args, sizeof args,
             "render %s/st.h5 --out %s/p.svg --view perspective --magnify 5 --elevation 20 "
             "--azimuth 30 --width 300 --title 'R 8'",
             dir, dir);
    assert_int_equal(tu_run_cli(args, out, sizeof out), 0);
    snprintf(args, sizeof args, "%s/p.svg", dir);
    char *svg = slurp_text(args);
    /* a periodic triangular mesh has two triangles per node: 2 x 192 faces */
    assert_int_equal(count_of(svg, "<polygon"), 2 * 192);
    assert_non_null(strstr(svg, "width=\"300\""));
    assert_non_null(strstr(svg, "R 8"));
    free(svg);
    /* PNG: converted by rsvg-convert when installed, else exit 1 saying what to install; no
     * temporary SVG is left either way */
    snprintf(args, sizeof args, "render %s/st.h5 --out %s/p.png", dir, dir);
    int st = tu_run_cli(args, out, sizeof out);
    if (st == 0) {
        snprintf(args, sizeof args, "%s/p.png", dir);
        size_t n = 0;
        unsigned char *png = tu_slurp(args, &n);
        assert_non_null(png);
        assert_true(n > 8 && memcmp(png, "\x89PNG", 4) == 0);
        free(png);
    } else {
        assert_int_equal(st, 1);
        assert_non_null(strstr(out, "rsvg-convert"));
    }
    snprintf(args, sizeof args, "ls %s | grep -c tmp", dir);
    FILE *p = popen(args, "r");
    assert_non_null(p);
    int n_tmp = -1;
    assert_int_equal(fscanf(p, "%d", &n_tmp), 1);
    pclose(p);
    assert_int_equal(n_tmp, 0);
}

static void test_export(void **state)
{
    (void)state;
    char path[400];
    snprintf(path, sizeof path, "%s/st.json", dir);
    char *js = slurp_text(path);
    json_t *st = tu_json_parse(js);
    free(js);
    double energy = tu_json_num(st, "energy");
    json_decref(st);
    /* CSV on stdout: one row per node, per-node energies adding up to the relaxed energy */
    char *csv = stdout_of("export %s/st.h5 --format csv", dir);
    size_t rows = tu_csv_rows(csv);
    assert_int_equal(rows, 192);
    double sum = 0;
    for (size_t i = 0; i < rows; i++)
        sum += tu_csv_num(csv, i, "e_stretch") + tu_csv_num(csv, i, "e_bend");
    /* 192 terms printed with 17 digits: the sum's rounding ~1e-15 relative */
    assert_close(sum, energy, 1e-12, 0);
    /* XYZ into a file: the first line is the number of atoms */
    snprintf(path, sizeof path, "%s/st.xyz", dir);
    stdout_of("export %s/st.h5 --format xyz --out %s", dir, path);
    char *xyz = slurp_text(path);
    assert_int_equal(atol(xyz), 192);
    free(xyz);
    /* a catalog as a VTP series: one file per minimum and a .pvd naming each */
    json_t *c = json_of("catalog export %s/c.h5 --format json", dir);
    long nm = (long)tu_json_num(c, "n_minima");
    json_decref(c);
    assert_true(nm >= 2);
    snprintf(path, sizeof path, "%s/series.pvd", dir);
    stdout_of("export %s/c.h5 --format vtp --out %s", dir, path);
    char *pvd = slurp_text(path);
    assert_int_equal((long)count_of(pvd, "<DataSet"), nm);
    free(pvd);
    for (long j = 0; j < nm; j++) {
        snprintf(path, sizeof path, "%s/series_%04ld.vtp", dir, j);
        char *v = slurp_text(path);
        assert_non_null(strstr(v, "<VTKFile"));
        free(v);
    }
    /* one minimum as CSV: its frame number is its id */
    csv = stdout_of("export %s/c.h5 --format csv --minimum 1", dir);
    assert_true(tu_csv_rows(csv) > 0);
    assert_close(tu_csv_num(csv, 0, "frame"), 1, 0, 0); /* an integer id, exact */
    /* all minima as XYZ on stdout: nm frames */
    char *x = stdout_of("export %s/c.h5 --format xyz", dir);
    assert_int_equal((long)count_of(x, "Lattice="), nm);
    expect_fail(1, "no/such/series", "export %s/c.h5 --format vtp --out %s/no/such/series.pvd", dir,
                dir);
}

/* -- relax: Newton as the method, the Hessian check, preconditioners, --save -- */

static void test_relax(void **state)
{
    (void)state;
    json_t *o =
        json_of("relax --hex 6 --array 3,3 --gamma 40 --pattern +-+- --method newton --check "
                "--quiet --json");
    assert_true(json_is_true(json_object_get(o, "converged")));
    /* Newton's default tolerance 1e-12 */
    assert_true(tu_json_num(o, "max_grad") < 1e-12);
    json_t *ck = json_object_get(o, "check");
    assert_non_null(ck);
    assert_true(json_is_object(ck));
    json_decref(o);
    o = json_of("relax --hex 6 --method plbfgs --precond laplace --precond-solver fft --quiet "
                "--json");
    assert_true(json_is_true(json_object_get(o, "converged")));
    json_decref(o);
    char args[600];
    snprintf(args, sizeof args, "relax --hex 4 --save %s/r.h5", dir);
    assert_int_equal(tu_run_cli(args, out, sizeof out), 0);
    assert_non_null(strstr(out, "state written to"));
    expect_fail(2, "--precond", "relax --hex 4 --precond nope");
    expect_fail(2, "--precond-solver", "relax --hex 4 --precond-solver nope");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_stdout_full),
        cmocka_unit_test(test_patterns_json),
        cmocka_unit_test(test_patterns_text),
        cmocka_unit_test(test_threshold_scan),
        cmocka_unit_test(test_threshold_pattern),
        cmocka_unit_test(test_threshold_failures),
        cmocka_unit_test(test_structure),
        cmocka_unit_test(test_profile),
        cmocka_unit_test(test_render),
        cmocka_unit_test(test_export),
        cmocka_unit_test(test_relax),
    };
    return cmocka_run_group_tests_name("cov_cli_outputs", tests, setup, teardown);
}
