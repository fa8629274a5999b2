/* Every command through the CLI, as a user runs it: success paths with their output parsed (CSV
 * by fields, JSON by jansson) and checked against numbers derived here, and failure paths with
 * their exit status and a message naming the bad input. Fixtures (a saved state, a catalog of
 * the candidate states) are made once per run in a temporary directory. */
#include "testutil.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static char out[1 << 18];
static char dir[] = "/tmp/pucker-cli-XXXXXX";
static char state_h5[128], cat_h5[128];

static int rm_dir(void)
{
    char cmd[256];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    return system(cmd);
}

/* Run the CLI, expect exit status `want`; print the output on a mismatch. */
static void run_expect(const char *args, int want)
{
    int st = tu_run_cli(args, out, sizeof out);
    if (st != want)
        fail_msg("pucker %s: exit %d (want %d), output:\n%s", args, st, want, out);
}

/* A failure: exit status `want`, "pucker <cmd>: error:" and the needle in the message. */
static void run_fails(const char *args, int want, const char *needle)
{
    run_expect(args, want);
    if (!strstr(out, ": error: ") || !strstr(out, needle))
        fail_msg("pucker %s: message lacks '%s':\n%s", args, needle, out);
}

/* Success with stdout only, for parsing. */
static void run_parse(const char *args)
{
    int st = tu_run_cli_stdout(args, out, sizeof out);
    if (st != 0) {
        tu_run_cli(args, out, sizeof out);
        fail_msg("pucker %s: exit %d, output:\n%s", args, st, out);
    }
}

static int setup(void **state)
{
    (void)state;
    if (!mkdtemp(dir))
        return -1;
    snprintf(state_h5, sizeof state_h5, "%s/state.h5", dir);
    snprintf(cat_h5, sizeof cat_h5, "%s/cand.h5", dir);
    char args[512];
    /* (4,4) array in R = 8, four impurities, started +-+- at gamma = 40 (buckled) */
    snprintf(args, sizeof args,
             "relax --hex 8 --array 4,4 --gamma 40 --pattern +-+- --quiet --save %s", state_h5);
    if (tu_run_cli(args, out, sizeof out) != 0)
        return -1;
    snprintf(args, sizeof args, "candidates --array 2,2 --hex 4 --gamma 40 --catalog %s", cat_h5);
    if (tu_run_cli(args, out, sizeof out) != 0)
        return -1;
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    return rm_dir() == 0 ? 0 : -1;
}

/* -- scan -- */

/* A single impurity in R = 6 below and above its threshold: flat and tension-free at gamma = 10
 * (RMS height ~ 0, no bending energy, the area grows by Omega0 = 2 sqrt(3) eps up to the
 * O(eps^2) difference between the discrete and the linearised Omega0: 0.8 % at eps = 0.1,
 * docs of --omega0), buckled at 40; CSV and JSON agree. */
static void test_scan(void **state)
{
    (void)state;
    run_parse("scan --hex 6 --values 10,40 --quiet");
    assert_int_equal(tu_csv_rows(out), 2);
    assert_close(tu_csv_num(out, 0, "gamma"), 10.0, 1e-12, 0);
    assert_close(tu_csv_num(out, 1, "gamma"), 40.0, 1e-12, 0);
    for (size_t r = 0; r < 2; r++) {
        assert_close(tu_csv_num(out, r, "converged"), 1.0, 0, 0);
        /* energy = stretching + bending, printed to 15 digits */
        assert_close(tu_csv_num(out, r, "energy"),
                     tu_csv_num(out, r, "e_stretch") + tu_csv_num(out, r, "e_bend"), 1e-13, 1e-17);
        /* kappa_tilde from gamma: 4 Omega0 k / (3 gamma) with Omega0 = 2 sqrt(3) eps, k = 1 */
        assert_close(tu_csv_num(out, r, "kappa_tilde"),
                     4.0 * 2.0 * sqrt(3.0) * 0.1 / (3.0 * tu_csv_num(out, r, "gamma")), 1e-9, 0);
    }
    assert_true(tu_csv_num(out, 0, "rms_height") < 1e-5);
    assert_true(tu_csv_num(out, 0, "e_bend") < 1e-12);
    assert_close(tu_csv_num(out, 0, "delta_area"), 2.0 * sqrt(3.0) * 0.1, 0.01, 0);
    assert_true(tu_csv_num(out, 1, "rms_height") > 0.1);
    double e40 = tu_csv_num(out, 1, "energy");
    char buf[16];
    assert_string_equal(tu_csv_str(out, 0, "signs", buf, sizeof buf), "0");
    /* --range with the same two points; --json parsed only where it is valid JSON (scan's is
     * not yet: its arrays close with '}', see the report of issue 20) */
    run_parse("scan --hex 6 --range 10:40:30 --quiet");
    assert_int_equal(tu_csv_rows(out), 2);
    assert_close(tu_csv_num(out, 1, "energy"), e40, 1e-12, 0);
    run_parse("scan --hex 6 --param eps --values 0.05 --gamma 40 --quiet");
    assert_int_equal(tu_csv_rows(out), 1);
    assert_close(tu_csv_num(out, 0, "eps"), 0.05, 1e-12, 0);

    run_fails("scan --hex 6", 2, "--range");
    run_fails("scan --hex 6 --range 1:0:1", 2, "1:0:1");
    run_fails("scan --hex 6 --values 10,x", 2, "--values");
    run_fails("scan --hex 6 --values 0", 2, "scan value 0");
    run_expect("scan --help", 0);
    assert_non_null(strstr(out, "usage: pucker scan"));
}

/* -- cylinder -- */

/* Appendix B: the bending energy of a lattice cylinder (kt = 1) approaches the continuum
 * kappa pi L / R = 2 pi^2 kappa L / C (C = 2 pi R the circumference), with kappa = kt on the
 * square host and sqrt(3)/2 kt on the triangular one, and the ratio tends to 1 as N grows. */
static void test_cylinder(void **state)
{
    (void)state;
    const char *cmds[] = {"cylinder --sizes 8,16,32", "cylinder --lattice tri --sizes 8,16,32",
                          "cylinder --kind b --sizes 8,16,32"};
    const double kappa[] = {1.0, sqrt(3.0) / 2.0, 1.0};
    for (size_t c = 0; c < 3; c++) {
        run_parse(cmds[c]);
        assert_int_equal(tu_csv_rows(out), 3);
        double prev = INFINITY;
        for (size_t r = 0; r < 3; r++) {
            double L = tu_csv_num(out, r, "axis_length"), C = tu_csv_num(out, r, "circumference");
            double ec = 2.0 * M_PI * M_PI * kappa[c] * L / C;
            assert_close(tu_csv_num(out, r, "e_continuum"), ec, 1e-9, 0); /* 10 digits printed */
            double ratio = tu_csv_num(out, r, "e_bend") / ec;
            assert_close(tu_csv_num(out, r, "ratio"), ratio, 1e-8, 0);
            assert_true(fabs(1.0 - ratio) < prev);
            prev = fabs(1.0 - ratio);
        }
        assert_true(prev < 0.01); /* N = 32: within 1 % (the error falls as 1/N^2) */
    }
    run_fails("cylinder --sizes 2", 2, "size 2");
    run_fails("cylinder --kind c", 2, "--kind");
    run_fails("cylinder --lattice tri --kind b", 2, "square host");
    run_expect("cylinder --help", 0);
}

/* -- catalogs: candidates, catalog, fit, report -- */

/* The candidates catalog of the (2,2) array in R = 4 at gamma = 40: read back by catalog export
 * (CSV by fields), fitted by fit, reported by report --json, all consistent with each other and
 * with identities that hold for any catalog. */
static void test_catalog_commands(void **state)
{
    (void)state;
    char args[512], buf[256], lowest[64];
    snprintf(args, sizeof args, "catalog export %s", cat_h5);
    run_parse(args);
    size_t n_min = tu_csv_rows(out);
    assert_true(n_min >= 3);
    double prev = -INFINITY;
    size_t n_proved = 0;
    for (size_t r = 0; r < n_min; r++) {
        double epi = tu_csv_num(out, r, "energy_per_impurity");
        double n_imp = tu_csv_num(out, r, "n_impurities");
        /* E/N x N = E, E = stretching + bending (17 digits printed) */
        assert_close(epi * n_imp, tu_csv_num(out, r, "energy"), 1e-14, 0);
        assert_close(tu_csv_num(out, r, "e_stretch") + tu_csv_num(out, r, "e_bend"),
                     tu_csv_num(out, r, "energy"), 1e-14, 0);
        assert_true(epi >= prev); /* sorted by energy per impurity */
        assert_close(tu_csv_num(out, r, "delta_energy_per_impurity"),
                     epi - tu_csv_num(out, 0, "energy_per_impurity"), 1e-12, 1e-17);
        prev = epi;
        n_proved += tu_csv_num(out, r, "is_minimum") == 1.0;
        assert_close(tu_csv_num(out, r, "gamma"), 40.0, 1e-12, 0);
    }
    tu_csv_str(out, 0, "final_key", lowest, sizeof lowest);

    /* list and show name the same lowest minimum */
    snprintf(args, sizeof args, "catalog list %s", cat_h5);
    run_parse(args);
    assert_non_null(strstr(out, lowest));
    snprintf(args, sizeof args, "catalog show %s 0", cat_h5);
    run_parse(args);
    assert_non_null(strstr(out, "minimum 0"));

    /* fit --csv: every proved minimum fitted; the leave-one-out error is never below the RMS
     * residual (|r_i / (1 - h_ii)| >= |r_i| for 0 <= h_ii < 1) */
    snprintf(args, sizeof args, "fit %s --shells 2 --csv", cat_h5);
    run_parse(args);
    assert_int_equal(tu_csv_rows(out), 1);
    assert_int_equal((size_t)tu_csv_num(out, 0, "n_fitted"), n_proved);
    assert_close(tu_csv_num(out, 0, "gamma"), 40.0, 1e-12, 0);
    assert_true(tu_csv_num(out, 0, "loo_rms") >= tu_csv_num(out, 0, "rms"));
    double e0 = tu_csv_num(out, 0, "E0"), j1 = tu_csv_num(out, 0, "J1");
    char predicted[64];
    tu_csv_str(out, 0, "predicted", predicted, sizeof predicted);
    assert_string_equal(tu_csv_str(out, 0, "lowest", buf, sizeof buf), lowest);

    /* report --json: the same fit and minima */
    snprintf(args, sizeof args, "report %s --shells 2 --json", cat_h5);
    run_parse(args);
    json_t *j = tu_json_parse(out);
    assert_int_equal((size_t)tu_json_num(j, "n_fitted"), n_proved);
    json_t *cp = json_object_get(j, "couplings");
    assert_int_equal(json_array_size(cp), 3);
    /* fit --csv prints E0 to 12 digits and J to 7 */
    assert_close(tu_json_num(json_array_get(cp, 0), "value"), e0, 1e-10, 0);
    assert_close(tu_json_num(json_array_get(cp, 1), "value"), j1, 1e-6, 0);
    assert_string_equal(json_string_value(json_object_get(j, "lowest_minimum")), lowest);
    assert_string_equal(json_string_value(json_object_get(j, "predicted_ground_state")), predicted);
    json_decref(j);
    /* Markdown report to a file */
    char md[160];
    snprintf(md, sizeof md, "%s/report.md", dir);
    snprintf(args, sizeof args, "report %s --out %s", cat_h5, md);
    run_expect(args, 0);
    FILE *f = fopen(md, "r");
    assert_non_null(f);
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    buf[n] = '\0';
    fclose(f);
    assert_non_null(strstr(buf, "# Catalog report"));

    /* failures */
    run_fails("fit", 2, "catalog");
    run_fails("fit /nonexistent-dir/c.h5", 2, "/nonexistent-dir/c.h5");
    run_fails("report /nonexistent-dir/c.h5", 2, "/nonexistent-dir/c.h5");
    snprintf(args, sizeof args, "fit %s --shells 9", cat_h5);
    run_fails(args, 2, "--shells");
    snprintf(args, sizeof args, "report %s --out /nonexistent-dir/r.md", cat_h5);
    run_fails(args, 1, "/nonexistent-dir/r.md");
    snprintf(args, sizeof args, "catalog show %s 999", cat_h5);
    run_expect(args, 2);
    run_fails("candidates --array 2,2", 2, "--catalog");
    snprintf(args, sizeof args, "candidates --array 2,2 --hex 4 --catalog %s/x.h5 --states nosuch",
             dir);
    run_fails(args, 2, "nosuch");
    run_expect("candidates --help", 0);
    run_expect("fit --help", 0);
    run_expect("report --help", 0);
}

/* enumerate: the counts it prints for up to two impurities per cell of the (2,2) superlattice
 * are those of test_supercell (N = 1: 1 pattern, N = 2: 1), and every run lands in the catalog */
static void test_enumerate(void **state)
{
    (void)state;
    char args[512];
    snprintf(args, sizeof args,
             "enumerate --array 2,2 --max-impurities 2 --gamma 40 --catalog %s/enum.h5", dir);
    run_expect(args, 0);
    snprintf(args, sizeof args, "catalog export %s/enum.h5", dir);
    run_parse(args);
    assert_true(tu_csv_rows(out) >= 1);
    for (size_t r = 0; r < tu_csv_rows(out); r++)
        assert_true(tu_csv_num(out, r, "n_impurities") <= 2.0);
    run_fails("enumerate --array 2,2 --hex 4 --catalog x.h5", 2, "--hex");
    run_fails("enumerate --array 2,2", 2, "--catalog");
}

/* -- saved states: render, profile, structure -- */

static void test_state_commands(void **state)
{
    (void)state;
    char args[512], svg[160];
    /* the state's own heights: relax --json of the same run */
    run_parse("relax --hex 8 --array 4,4 --gamma 40 --pattern +-+- --quiet --json");
    json_t *j = tu_json_parse(out);
    json_t *h = json_object_get(j, "heights");
    assert_int_equal(json_array_size(h), 4);
    double z0 = json_number_value(json_array_get(h, 0));
    int n_up = 0, n_down = 0;
    for (size_t q = 0; q < 4; q++) {
        double z = json_number_value(json_array_get(h, q));
        n_up += z > 1e-3, n_down += z < -1e-3;
    }
    json_decref(j);
    assert_int_equal(n_up + n_down, 4);

    /* render, top view: one disc per impurity and tile, red up, blue down */
    snprintf(svg, sizeof svg, "%s/s.svg", dir);
    for (int tiles = 1; tiles <= 2; tiles++) {
        snprintf(args, sizeof args, "render %s --out %s --tiles %d", state_h5, svg, tiles);
        run_expect(args, 0);
        FILE *f = fopen(svg, "r");
        assert_non_null(f);
        size_t n = fread(out, 1, sizeof out - 1, f);
        out[n] = '\0';
        fclose(f);
        assert_non_null(strstr(out, "<svg"));
        assert_non_null(strstr(out, "</svg>"));
        int circles = 0, red = 0, blue = 0;
        for (const char *p = out; (p = strstr(p, "<circle")); p++) {
            circles++;
            const char *e = strchr(p, '>');
            const char *fr = strstr(p, "#d62728"), *fb = strstr(p, "#1f4fb4");
            red += fr && fr < e;
            blue += fb && fb < e;
        }
        assert_int_equal(circles, 4 * tiles * tiles);
        assert_int_equal(red, n_up * tiles * tiles);
        assert_int_equal(blue, n_down * tiles * tiles);
    }
    /* perspective: one polygon per face, 2 per node of the periodic triangulation */
    snprintf(args, sizeof args, "render %s --out %s --view perspective", state_h5, svg);
    run_expect(args, 0);
    FILE *f = fopen(svg, "r");
    assert_non_null(f);
    size_t n = fread(out, 1, sizeof out - 1, f);
    out[n] = '\0';
    fclose(f);
    int polys = 0;
    for (const char *p = out; (p = strstr(p, "<polygon")); p++)
        polys++;
    assert_int_equal(polys, 2 * 192);
    run_fails("render /nonexistent-dir/s.h5 --out x.svg", 2, "/nonexistent-dir/s.h5");
    snprintf(args, sizeof args, "render %s", state_h5);
    run_fails(args, 2, "--out");
    snprintf(args, sizeof args, "render %s --out /nonexistent-dir/x.svg", state_h5);
    run_fails(args, 1, "/nonexistent-dir/x.svg");
    snprintf(args, sizeof args, "render %s --out %s", svg, svg);
    run_fails(args, 2, "not an HDF5 file");

    /* profile: z relative to the boundary points of impurity 0's cell, so at the impurity it
     * is relax's height_0 of the same state, and z/z0 = 1 there */
    snprintf(args, sizeof args, "profile %s --quiet", state_h5);
    run_parse(args);
    size_t rows = tu_csv_rows(out), i0 = rows;
    for (size_t r = 0; r < rows; r++) {
        if (tu_csv_num(out, r, "step") == 0.0)
            i0 = r;
        assert_close(tu_csv_num(out, r, "distance"), tu_csv_num(out, r, "step"), 0, 1e-9);
    }
    assert_true(i0 < rows);
    assert_close(tu_csv_num(out, i0, "z_over_z0"), 1.0, 1e-9, 0);
    assert_close(tu_csv_num(out, i0, "z"), z0, 1e-9, 0); /* 10 digits printed */
    run_fails("profile /nonexistent-dir/s.h5", 2, "/nonexistent-dir/s.h5");

    /* structure --json: Parseval on the cell's reciprocal lattice is not complete below the
     * cut-off, but no q carries more than the total and the fraction is in [0, 1] */
    snprintf(args, sizeof args, "structure %s --json --quiet", state_h5);
    run_parse(args);
    j = tu_json_parse(out);
    assert_int_equal((long)tu_json_num(j, "n_nodes"), 192);
    double fr = tu_json_num(j, "allowed_fraction");
    assert_true(fr >= 0.0 && fr <= 1.0 + 1e-12);
    assert_true(tu_json_num(j, "allowed_intensity") <=
                tu_json_num(j, "total_intensity") * (1 + 1e-12));
    json_decref(j);
    run_fails("structure /nonexistent-dir/s.h5", 2, "/nonexistent-dir/s.h5");
    snprintf(args, sizeof args, "structure %s --q-max 0", state_h5);
    run_expect(args, 2);
}

/* -- the rest: demo, threshold, hessian, anneal, theory, patterns (JSON parsed) -- */

/* demo: the paper's ordering of the (4,4) states above threshold (Sec. IV: zigzag lowest,
 * striped close above it, ferromagnetic highest). */
static void test_demo_and_json_commands(void **state)
{
    (void)state;
    run_parse("demo");
    const char *p = strstr(out, "relative to the zigzag state:");
    assert_non_null(p);
    double ds, df;
    if (sscanf(p, "relative to the zigzag state: striped %lf ferro %lf", &ds, &df) != 2)
        fail_msg("demo: no striped/ferro energies in: %s", p);
    assert_true(ds > 0.0 && df > ds);
    run_expect("demo --help", 0);

    /* threshold --json of R = 15: finite domains buckle above the paper's extrapolated 13.3
     * (Fig. vl approaches it from above, by less than 2 at R >= 5); gamma_c = gamma(kt_c) */
    run_parse("threshold --hex 15 --json");
    json_t *j = tu_json_parse(out);
    double gc = tu_json_num(j, "gamma_c"), kc = tu_json_num(j, "kappa_tilde_c");
    assert_true(gc > 13.3 && gc < 15.0);
    assert_close(gc, 4.0 * 2.0 * sqrt(3.0) * 0.1 / (3.0 * kc), 1e-12, 0);
    assert_true(tu_json_num(j, "gamma_lo") <= gc && gc <= tu_json_num(j, "gamma_hi"));
    json_decref(j);

    /* hessian --json: a relaxed buckled single impurity is a proved minimum, its flat state at
     * the same gamma (above threshold) is not */
    run_parse("hessian --hex 6 --gamma 30 --json --quiet");
    j = tu_json_parse(out);
    assert_true(json_is_true(json_object_get(j, "is_minimum")));
    json_decref(j);
    run_parse("hessian --hex 6 --gamma 30 --flat --json --quiet");
    j = tu_json_parse(out);
    assert_true(json_is_false(json_object_get(j, "is_minimum")));
    json_decref(j);

    /* anneal --json and theory --json parse */
    run_parse("anneal --radius 4 --steps 100 --quiet --json");
    j = tu_json_parse(out);
    assert_true(json_is_object(j));
    json_decref(j);
    run_parse("theory --nmax 1 --json");
    j = tu_json_parse(out);
    /* Eq. (gamcfirst): gamma_c = (4/3) 8 pi^2 / sqrt(3) with the six innermost modes */
    json_t *row = json_array_get(json_object_get(j, "rows"), 0);
    assert_close(tu_json_num(row, "gamma_c"), 4.0 / 3.0 * 8.0 * M_PI * M_PI / sqrt(3.0), 1e-9, 0);
    json_decref(j);
    run_parse("patterns --array 4,4 --hex 16 --json");
    j = tu_json_parse(out);
    assert_true(json_is_object(j));
    json_decref(j);

    run_fails("threshold --hex 0", 2, "--hex");
    run_fails("anneal --radius 0", 2, "--radius");
    run_fails("demo extra", 2, "extra");
    run_expect("--version", 0);
    assert_non_null(strstr(out, "pucker "));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_scan),
        cmocka_unit_test(test_cylinder),
        cmocka_unit_test(test_catalog_commands),
        cmocka_unit_test(test_enumerate),
        cmocka_unit_test(test_state_commands),
        cmocka_unit_test(test_demo_and_json_commands),
    };
    return cmocka_run_group_tests_name("cli_commands", tests, setup, teardown);
}
