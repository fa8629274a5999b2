/* Every --json output of the command-line tool is parsed with a JSON library (jansson), its
 * member types are checked, and a few values are compared with what is known independently of
 * the program: counts that the request fixes, geometry (node counts of the domains), energies of
 * flat eps = 0 states, and non-finite results written as null. A test that only searched the
 * text for a key could not see a wrongly closed bracket; these parse the whole document. */
#include "testutil.h"

#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

static char dir[64];

/* Run `pucker ARGS` with stdout captured (stderr dropped), require exit status want_status, and
 * parse stdout as one JSON object; the test fails with the text and jansson's message if not. */
static json_t *run_json(const char *args, int want_status)
{
    const char *bin = getenv("PUCKER");
    if (!bin || !*bin)
        bin = "./pucker";
    char cmd[4096];
    snprintf(cmd, sizeof cmd, "%s %s 2>/dev/null", bin, args);
    FILE *p = popen(cmd, "r");
    assert_non_null(p);
    static char out[1 << 22];
    size_t n = fread(out, 1, sizeof out - 1, p);
    out[n] = '\0';
    while (fgetc(p) != EOF) {
    }
    int st = pclose(p);
    if (st == -1 || !WIFEXITED(st) || WEXITSTATUS(st) != want_status)
        fail_msg("pucker %s: exit %d, want %d; output:\n%.2000s", args,
                 st == -1 || !WIFEXITED(st) ? -1 : WEXITSTATUS(st), want_status, out);
    json_error_t e;
    json_t *root = json_loads(out, 0, &e);
    if (!root)
        fail_msg("pucker %s: invalid JSON at line %d, column %d: %s\n%.2000s", args, e.line,
                 e.column, e.text, out);
    if (!json_is_object(root))
        fail_msg("pucker %s: the top level is not an object", args);
    /* one document, one line: scripts read it with line tools */
    const char *nl = strchr(out, '\n');
    if (!nl || nl[1] != '\0')
        fail_msg("pucker %s: the JSON is not exactly one line", args);
    return root;
}

/* Member key of o, required to have type t (JSON_REAL accepts integers too: a number). */
static json_t *member(const json_t *o, const char *key, json_type t)
{
    json_t *v = json_object_get(o, key);
    if (!v)
        fail_msg("member '%s' is missing", key);
    int ok = json_typeof(v) == t || (t == JSON_REAL && json_is_number(v)) ||
             (t == JSON_TRUE && json_is_boolean(v));
    if (!ok)
        fail_msg("member '%s' has JSON type %d, want %d", key, (int)json_typeof(v), (int)t);
    return v;
}

static double num(const json_t *o, const char *key)
{
    return json_number_value(member(o, key, JSON_REAL));
}

static long integer(const json_t *o, const char *key)
{
    return (long)json_integer_value(member(o, key, JSON_INTEGER));
}

static const char *str(const json_t *o, const char *key)
{
    return json_string_value(member(o, key, JSON_STRING));
}

static int boolean(const json_t *o, const char *key)
{
    return json_is_true(member(o, key, JSON_TRUE));
}

static json_t *array(const json_t *o, const char *key, size_t want_len)
{
    json_t *a = member(o, key, JSON_ARRAY);
    if (json_array_size(a) != want_len)
        fail_msg("'%s' has %zu elements, want %zu", key, json_array_size(a), want_len);
    return a;
}

static int setup(void **state)
{
    (void)state;
    return tu_tmpdir_create(dir, sizeof dir, "json");
}

static int teardown(void **state)
{
    (void)state;
    return tu_tmpdir_remove(dir);
}

/* A flat eps = 0 sheet is the undeformed lattice: every bond at rest length, no bending, so its
 * energy is 0 up to the rounding of the bond lengths (|l - a0| ~ 1e-16: E ~ 1e-30; atol 1e-24
 * leaves room for the sums over 144 bonds). The hexagonal domain of radius 4 has 3R^2 = 48 nodes;
 * its variables are 3 per node and 3 cell strains. */
static void test_relax(void **state)
{
    (void)state;
    json_t *r = run_json("relax --hex 4 --eps 0 --kappa-tilde 1 --flat --json --quiet", 0);
    assert_string_equal(str(r, "lattice"), "tri");
    json_t *cell = array(r, "cell", 4);
    long want_cell[4] = {4, 4, -4, 8}; /* pk_cell_hex(4): A1 = R(a1 + a2), A2 = R(-a1 + 2 a2) */
    for (size_t i = 0; i < 4; i++)
        assert_int_equal(json_integer_value(json_array_get(cell, i)), want_cell[i]);
    assert_int_equal(integer(r, "n_nodes"), 48);
    assert_int_equal(integer(r, "n_impurities"), 1);
    assert_close(num(r, "eps"), 0.0, 0, 0);
    assert_close(num(r, "kappa_tilde"), 1.0, 0, 0);
    assert_close(num(r, "energy"), 0.0, 0, 1e-24);
    assert_close(num(r, "e_stretch"), 0.0, 0, 1e-24);
    assert_close(num(r, "e_bend"), 0.0, 0, 1e-24);
    assert_true(boolean(r, "converged"));
    assert_true(boolean(r, "flat"));
    assert_string_equal(str(r, "method"), "plbfgs"); /* relax's default (cmd_relax.c) */
    array(r, "heights", 1);
    array(r, "impurity_e_stretch", 1);
    array(r, "impurity_e_bend", 1);
    num(r, "seconds");
    json_decref(r);

    /* gamma and eps as given come back (17 digits round-trip: equality) */
    r = run_json("relax --hex 4 --gamma 40 --eps 0.1 --json --quiet --max-evals 5", 1);
    assert_true(num(r, "gamma") == 40.0);
    assert_true(num(r, "eps") == 0.1);
    assert_false(boolean(r, "converged"));
    json_decref(r);
}

/* A scan returns one point per requested value, in order; with --param kappa-tilde at eps = 0 and
 * --flat every point is the undeformed sheet (energy 0, as in test_relax). */
static void test_scan(void **state)
{
    (void)state;
    json_t *r =
        run_json("scan --hex 4 --eps 0 --kappa-tilde 1 --param kappa-tilde --values 0.5,1,2 --flat "
                 "--json --quiet",
                 0);
    assert_int_equal(integer(r, "n_nodes"), 48);
    json_t *pts = array(r, "points", 3);
    const double want[3] = {0.5, 1.0, 2.0};
    for (size_t i = 0; i < 3; i++) {
        json_t *p = json_array_get(pts, i);
        assert_true(num(p, "value") == want[i]);
        assert_true(num(p, "kappa_tilde") == want[i]);
        assert_close(num(p, "energy"), 0.0, 0, 1e-24);
        assert_true(boolean(p, "converged"));
        array(p, "heights", 1);
        str(p, "signs");
    }
    json_decref(r);
    /* the issue's reproduction: two gamma points of a buckling sheet */
    r = run_json("scan --hex 6 --values 20,30 --json --quiet", 0);
    pts = array(r, "points", 2);
    assert_true(num(json_array_get(pts, 0), "gamma") == 20.0);
    assert_true(num(json_array_get(pts, 1), "gamma") == 30.0);
    json_decref(r);
}

/* Square host, kind (a): an N x N patch rolled along a1 has circumference and axis length N a0,
 * and the continuum energy kappa*pi*L/R = 2 pi^2 kappa does not depend on N (Appendix B). */
static void test_cylinder(void **state)
{
    (void)state;
    json_t *r = run_json("cylinder --sizes 8,16,32 --json", 0);
    assert_string_equal(str(r, "lattice"), "square");
    assert_string_equal(str(r, "kind"), "a");
    json_t *rows = array(r, "rows", 3);
    double e0 = num(json_array_get(rows, 0), "e_continuum");
    for (size_t i = 0; i < 3; i++) {
        json_t *row = json_array_get(rows, i);
        long n = 8L << i;
        assert_int_equal(integer(row, "n"), n);
        /* lengths are sums of unit bonds: exact to rounding (rtol 1e-12) */
        assert_close(num(row, "circumference"), (double)n, 1e-12, 0);
        assert_close(num(row, "axis_length"), (double)n, 1e-12, 0);
        /* the same closed form for every N: rounding only (rtol 1e-12) */
        assert_close(num(row, "e_continuum"), e0, 1e-12, 0);
        assert_true(num(row, "e_bend") > 0.0);
    }
    json_decref(r);
}

/* The Fourier theory: one row per truncation n = 1..nmax; with nmax 3 and the default two rows
 * dropped, one row is left and there is no extrapolation: the non-finite result is null. The
 * paper's extrapolated value for the triangular ferro pattern is 16.3 (Sec. IV.B). */
static void test_theory(void **state)
{
    (void)state;
    json_t *r = run_json("theory --nmax 3 --json", 0);
    json_t *rows = array(r, "rows", 3);
    for (size_t i = 0; i < 3; i++) {
        json_t *row = json_array_get(rows, i);
        assert_int_equal(integer(row, "n"), (long)i + 1);
        assert_true(num(row, "gamma_c") > 0.0);
        assert_true(integer(row, "modes") > 0);
    }
    assert_true(json_is_null(json_object_get(r, "gamma_c_extrapolated")));
    assert_close(num(r, "paper_gamma_c_extrapolated"), 16.3, 0, 0);
    assert_null(json_object_get(r, "fit"));
    json_decref(r);
    r = run_json("theory --nmax 3 --drop 0 --json", 0);
    json_t *fit = member(r, "fit", JSON_OBJECT);
    assert_int_equal(integer(fit, "n_first"), 1);
    assert_int_equal(integer(fit, "n_last"), 3);
    assert_true(num(r, "gamma_c_extrapolated") == num(fit, "intercept"));
    json_decref(r);
}

/* Linear threshold of one impurity in a hexagon of radius 6 (3R^2 = 108 nodes): gamma_c lies in
 * its bracket. With a general --cell there is no radius: R is null. */
static void test_threshold(void **state)
{
    (void)state;
    json_t *r = run_json("threshold --hex 6 --json --quiet", 0);
    assert_string_equal(str(r, "mode"), "linear");
    assert_int_equal(integer(r, "R"), 6);
    assert_int_equal(integer(r, "n_nodes"), 108);
    assert_true(boolean(r, "has_threshold"));
    double g = num(r, "gamma_c");
    assert_true(num(r, "gamma_lo") <= g && g <= num(r, "gamma_hi"));
    assert_string_equal(str(r, "mode_signs"), "+");
    json_decref(r);
    r = run_json("threshold --cell 6,6,-6,12 --json --quiet", 0);
    assert_true(json_is_null(json_object_get(r, "R")));
    assert_int_equal(integer(r, "n_nodes"), 108);
    json_decref(r);
}

/* Patterns of the (2,2) array on the hexagon of radius 4: R = 2n, so 2^2 = 4 impurities; the
 * triangular host has seven named J1-J3 states (Tanaka) and the point group D6 of 12 operations. */
static void test_patterns(void **state)
{
    (void)state;
    json_t *r = run_json("patterns --array 2,2 --hex 4 --json", 0);
    assert_int_equal(integer(r, "n_impurities"), 4);
    assert_string_equal(str(r, "group"), "D6");
    assert_int_equal(integer(r, "n_ops"), 12);
    json_t *states = array(r, "states", 7);
    for (size_t i = 0; i < 7; i++) {
        str(json_array_get(states, i), "name");
        boolean(json_array_get(states, i), "fits");
    }
    json_decref(r);
}

/* A saved state read by structure and hessian: node and impurity counts of the file, and the
 * Hessian's variables (3 per node + 3 strains). */
static void test_state_commands(void **state)
{
    (void)state;
    char args[1024];
    snprintf(args, sizeof args,
             "relax --hex 4 --array 2,2 --gamma 40 --pattern +-+- --json --quiet --save %s/s.h5",
             dir);
    json_t *r = run_json(args, 0);
    assert_int_equal(integer(r, "n_impurities"), 4);
    json_decref(r);

    snprintf(args, sizeof args, "structure %s/s.h5 --json --quiet", dir);
    r = run_json(args, 0);
    assert_int_equal(integer(r, "n_nodes"), 48);
    assert_int_equal(integer(r, "n_impurities"), 4);
    long n_q = integer(r, "n_q");
    array(r, "peaks", (size_t)n_q); /* --min-rel 0: every wavevector is listed */
    double f = num(r, "allowed_fraction");
    assert_true(f >= 0.0 && f <= 1.0);
    member(r, "strongest", JSON_OBJECT);
    json_decref(r);

    snprintf(args, sizeof args, "hessian --state %s/s.h5 --json --quiet", dir);
    r = run_json(args, 0);
    assert_string_equal(str(r, "source"), "state");
    assert_int_equal(integer(r, "n_dof"), 3 * 48 + 3);
    assert_true(boolean(r, "is_minimum"));
    array(r, "eigenvalues", 3); /* --n-eigen default 3 */
    member(r, "polish", JSON_OBJECT);
    json_decref(r);

    /* the flat eps = 0 state has no heights: no scattering at all */
    snprintf(args, sizeof args,
             "relax --hex 4 --eps 0 --kappa-tilde 1 --flat --quiet --save %s/flat.h5", dir);
    char out[4096];
    assert_int_equal(tu_run_cli(args, out, sizeof out), 0);
    snprintf(args, sizeof args, "structure %s/flat.h5 --json --quiet", dir);
    r = run_json(args, 0);
    assert_close(num(r, "total_intensity"), 0.0, 0, 0);
    assert_close(num(r, "sum_sq_heights"), 0.0, 0, 0);
    json_decref(r);
}

/* A catalog of the (2,2) array with up to 2 impurities per cell: one pattern with one site
 * (ferro) and one with two (+-: the three index-2 sublattices of the triangular lattice are one
 * orbit of the point group), each relaxed by FIRE and L-BFGS: 4 records. Its export, fit and
 * report parse, and their counts agree with each other. */
static void test_catalog_fit_report(void **state)
{
    (void)state;
    char args[1024], out[8192];
    snprintf(args, sizeof args,
             "enumerate --array 2,2 --max-impurities 2 --catalog %s/e.h5 --quiet", dir);
    if (tu_run_cli(args, out, sizeof out) != 0)
        fail_msg("enumerate failed: %s", out);

    snprintf(args, sizeof args, "catalog export %s/e.h5 --format json", dir);
    json_t *r = run_json(args, 0);
    assert_int_equal(integer(r, "n_records"), 4);
    json_t *recs = array(r, "records", 4);
    long n_min = integer(r, "n_minima");
    json_t *mins = array(r, "minima", (size_t)n_min);
    for (size_t i = 0; i < json_array_size(mins); i++)
        member(json_array_get(mins, i), "records", JSON_ARRAY);
    for (size_t i = 0; i < 4; i++) {
        json_t *e = json_array_get(recs, i);
        assert_int_equal(integer(e, "index"), (long)i);
        array(e, "cell", 4);
        array(e, "heights", (size_t)integer(e, "n_impurities"));
        json_t *im = json_object_get(e, "is_minimum");
        assert_true(json_is_boolean(im) || json_is_null(im));
    }
    json_t *run = member(r, "run", JSON_OBJECT);
    assert_string_equal(str(run, "run_kind"), "enumerate");
    json_decref(r);

    snprintf(args, sizeof args, "fit %s/e.h5 %s/e.h5 --json", dir, dir);
    r = run_json(args, 0);
    json_t *fits = array(r, "fits", 2); /* one object per catalog given */
    json_t *f0 = json_array_get(fits, 0);
    assert_string_equal(str(f0, "lattice"), "tri");
    assert_int_equal(integer(f0, "n_fitted") + integer(f0, "n_excluded") >= 1, 1);
    boolean(f0, "fitted");
    json_decref(r);

    snprintf(args, sizeof args, "report %s/e.h5 --json", dir);
    r = run_json(args, 0);
    json_t *arr = array(r, "array", 2);
    assert_int_equal(json_integer_value(json_array_get(arr, 0)), 2);
    assert_int_equal(json_integer_value(json_array_get(arr, 1)), 2);
    boolean(r, "agree");
    json_decref(r);
}

/* fit --clusters on a committed catalog: pairs within distance 2 of the triangular superlattice
 * are its three shells at 1, sqrt(3) and 2 lattice units, 3 bond directions each; that pair model
 * is J1-J3, so its predicted ground state must be the one the Ising fit (other code) predicts. */
static void test_fit_clusters(void **state)
{
    (void)state;
    json_t *r = run_json("fit catalog/tri_4_4_g20_enum.h5 --clusters pairs=2 --json", 0);
    json_t *f = json_array_get(array(r, "fits", 1), 0);
    json_t *cl = array(f, "clusters", 3);
    const double diameter[3] = {1.0, sqrt(3.0), 2.0};
    for (size_t i = 0; i < 3; i++) {
        json_t *c = json_array_get(cl, i);
        assert_int_equal(integer(c, "n_body"), 2);
        assert_int_equal(integer(c, "multiplicity"), 3);
        assert_close(num(c, "diameter"), diameter[i], 1e-12, 0); /* exact lattice distances */
        assert_true(isfinite(num(c, "eci")) && num(c, "eci_err") > 0.0);
    }
    double cv = num(f, "cv_rmse");
    assert_true(isfinite(cv) && cv > 0.0);
    assert_string_equal(str(f, "predicted_ground_state"), str(f, "ising_predicted_ground_state"));
    member(f, "lowest_relaxed", JSON_OBJECT);
    boolean(f, "cv_below_gap");
    json_decref(r);
}

/* fit --clusters with the long-range term: the orbit "fourier" last, with the catalog's gamma
 * and the host-zone truncation (4 on tri (4,4): |b1| = 4 sqrt3 host spacings), no points, a
 * finite ECI and error bar. */
static void test_fit_clusters_fourier(void **state)
{
    (void)state;
    json_t *r = run_json("fit catalog/tri_4_4_g20_enum.h5 --clusters pairs=2,fourier --json", 0);
    json_t *f = json_array_get(array(r, "fits", 1), 0);
    json_t *cl = array(f, "clusters", 4);
    json_t *c = json_array_get(cl, 3);
    assert_string_equal(str(c, "name"), "fourier");
    assert_string_equal(str(c, "kind"), "fourier");
    assert_int_equal(integer(c, "fourier_n"), 4);
    assert_close(num(c, "fourier_gamma"), 20, 0, 0);
    array(c, "points", 0);
    assert_true(json_is_null(json_object_get(c, "diameter")));
    assert_true(isfinite(num(c, "eci")) && num(c, "eci_err") > 0.0);
    assert_true(isfinite(num(f, "cv_rmse")));
    json_decref(r);
}

/* The free sheet: a hexagon of radius 4 has 3R^2 + 3R + 1 = 61 nodes. */
static void test_anneal(void **state)
{
    (void)state;
    json_t *r = run_json("anneal --radius 4 --steps 100 --json --quiet", 0);
    assert_int_equal(integer(r, "radius"), 4);
    assert_int_equal(integer(r, "n_nodes"), 61);
    array(r, "array", 2);
    assert_true(boolean(r, "converged"));
    num(r, "energy");
    json_decref(r);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_relax),          cmocka_unit_test(test_scan),
        cmocka_unit_test(test_cylinder),       cmocka_unit_test(test_theory),
        cmocka_unit_test(test_threshold),      cmocka_unit_test(test_patterns),
        cmocka_unit_test(test_state_commands), cmocka_unit_test(test_catalog_fit_report),
        cmocka_unit_test(test_fit_clusters),   cmocka_unit_test(test_fit_clusters_fourier),
        cmocka_unit_test(test_anneal),
    };
    return cmocka_run_group_tests_name("cli_json", tests, setup, teardown);
}
