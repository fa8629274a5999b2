/* hessian, theory, scan, cylinder and the JSON writer through the CLI: the outputs and refusals
 * the other CLI tests leave out.
 *
 * Expected values are derived or come from a second method: the energy `hessian --state`
 * reports for a state it does not polish is the energy `relax` reported for that state; a state
 * stopped after 3 evaluations is no stationary point (the command says so, and exits 1 when it
 * relaxed the state itself); the saddle written by `saddle --save-path` has exactly one negative
 * eigenvalue; above the threshold (gamma_c ~ 15.9 for one impurity in R = 4) the buckled state
 * is below the flat one; a file name that is not UTF-8 is still a JSON string; a file on a full
 * device is a failed run (exit 1) whose message names the file. */
#include "testutil.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static char out[1 << 20];
static char dir[200];

static int setup(void **state)
{
    (void)state;
    if (tu_tmpdir_create(dir, sizeof dir, "covmisc") != 0)
        return -1;
    char args[1024];
    snprintf(
        args, sizeof args,
        "relax --hex 4 --method fire --max-evals 3 --quiet --json --save %s/un.h5 > %s/un.json",
        dir, dir);
    /* exit 1: not converged, the state is saved anyway */
    if (tu_run_cli_stdout(args, out, sizeof out) != 1)
        return -1;
    snprintf(args, sizeof args,
             "saddle --hex 4 --array 2,2 --gamma 60 --pattern +-+- --flip 0 --quiet --save-path "
             "%s/sp.h5",
             dir);
    return tu_run_cli(args, out, sizeof out) == 0 ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    return tu_tmpdir_remove(dir);
}

/* the shared CLI runners of testutil.c, on this file's output buffer */
#define stdout_st(want, ...) tu_cli_stdout(out, sizeof out, want, __VA_ARGS__)
#define expect_fail(want, word, ...) tu_cli_fails(out, sizeof out, want, word, __VA_ARGS__)

static void test_hessian(void **state)
{
    (void)state;
    char path[300];
    snprintf(path, sizeof path, "%s/un.json", dir);
    size_t n = 0;
    unsigned char *b = tu_slurp(path, &n);
    assert_non_null(b);
    char *text = malloc(n + 1);
    assert_non_null(text);
    memcpy(text, b, n);
    text[n] = '\0';
    free(b);
    json_t *r = tu_json_parse(text);
    free(text);
    double e_relax = tu_json_num(r, "energy");
    json_decref(r);

    /* the unconverged state, not polished: its own energy, no stationary point */
    json_t *o = tu_json_parse(stdout_st(0, "hessian --state %s/un.h5 --no-polish --json", dir));
    /* the same evaluation of the same coordinates (read back bit for bit) */
    assert_close(tu_json_num(o, "energy"), e_relax, 1e-15, 0);
    assert_true(tu_json_num(o, "max_grad_checked") > 1e-3);
    json_decref(o);
    char *t = stdout_st(0, "hessian --state %s/un.h5 --no-polish", dir);
    assert_non_null(strstr(t, "not a stationary point"));
    /* relaxed here with too small a budget: the same, and exit 1 */
    expect_fail(1, "stationary point", "hessian --hex 4 --max-evals 3 --no-polish");

    /* the saddle: one negative eigenvalue, proved; the text says how many */
    t = stdout_st(0, "hessian --state %s/sp.saddle.h5", dir);
    assert_non_null(strstr(t, "not a minimum: 1 negative eigenvalue"));
    o = tu_json_parse(stdout_st(0, "hessian --state %s/sp.saddle.h5 --n-eigen 2 --json", dir));
    assert_int_equal((long)tu_json_num(o, "index"), 1);
    assert_true(json_is_false(json_object_get(o, "is_minimum")));
    json_t *ev = json_object_get(o, "eigenvalues");
    assert_int_equal(json_array_size(ev), 2);
    assert_true(json_number_value(json_array_get(ev, 0)) < 0);
    assert_true(json_number_value(json_array_get(ev, 1)) > 0);
    json_decref(o);
    expect_fail(2, "--n-eigen", "hessian --hex 4 --n-eigen 9 --lanczos-steps 5");
    expect_fail(2, "--state", "hessian --state %s/sp.saddle.h5 --pattern up", dir);
    expect_fail(2, "--flip", "saddle --hex 4 --array 2,2 --pattern +-+- --flip ''");
}

static void test_theory_text(void **state)
{
    (void)state;
    json_t *o = tu_json_parse(stdout_st(0, "theory --nmax 4 --json"));
    double ext = tu_json_num(o, "gamma_c_extrapolated");
    json_decref(o);
    const char *t = stdout_st(0, "theory --nmax 4");
    const char *l = strstr(t, "gamma_c(inf) = ");
    assert_non_null(l);
    double v = NAN;
    assert_int_equal(sscanf(l, "gamma_c(inf) = %lf", &v), 1);
    assert_close(v, ext, 0, 1e-4); /* printed with 4 decimals */
    /* too few truncations for the fit (n = 3 only, after dropping 1 and 2) */
    t = stdout_st(0, "theory --lattice square --pattern striped --nmax 3");
    assert_non_null(strstr(t, "needs at least 2 rows"));
}

static void test_scan_with_flat(void **state)
{
    (void)state;
    json_t *o =
        tu_json_parse(stdout_st(0, "scan --hex 4 --values 20,40 --with-flat --json --quiet"));
    json_t *pts = json_object_get(o, "points");
    assert_int_equal(json_array_size(pts), 2);
    for (size_t i = 0; i < 2; i++) {
        json_t *p = json_array_get(pts, i);
        /* both above gamma_c = 15.87 of one impurity in R = 4: buckled below flat */
        assert_true(tu_json_num(p, "energy") < tu_json_num(p, "energy_flat"));
        assert_true(tu_json_num(p, "rms_height") > 0.01);
    }
    json_decref(o);
    /* CSV with the flat column */
    const char *csv = stdout_st(0, "scan --hex 4 --values 20 --with-flat --quiet");
    assert_int_equal(tu_csv_rows(csv), 1);
    assert_true(tu_csv_num(csv, 0, "energy") < tu_csv_num(csv, 0, "energy_flat"));
}

static void test_cylinder_and_json_names(void **state)
{
    (void)state;
    /* 65 sizes: at most 64 */
    char sizes[400] = "";
    for (int i = 0; i < 65; i++)
        snprintf(sizes + strlen(sizes), sizeof sizes - strlen(sizes), "%s%d", i ? "," : "", 4 + i);
    expect_fail(2, "--sizes", "cylinder --sizes %s", sizes);
    /* a file name in Latin-1 (byte 0xe9, not UTF-8): the JSON stays valid, the byte becomes '?' */
    char src[300], name[300], args[800];
    snprintf(src, sizeof src, "%s/sp.saddle.h5", dir);
    snprintf(name, sizeof name, "%s/caf\xe9.h5", dir);
    assert_int_equal(tu_copy_file(src, name), 0);
    snprintf(args, sizeof args, "hessian --state '%s' --json", name);
    assert_int_equal(tu_run_cli_stdout(args, out, sizeof out), 0);
    json_t *o = tu_json_parse(out);
    const char *f = json_string_value(json_object_get(o, "state_file"));
    assert_non_null(f);
    assert_non_null(strstr(f, "caf?.h5"));
    json_decref(o);
}

/* Output files on a full device (a name linking to /dev/full: opening works, every write fails
 * with ENOSPC): exit 1 and a message naming the file, as a full disk would give. */
static void test_full_device(void **state)
{
    (void)state;
    static const char *const names[] = {"full.svg", "full.xyz", "full.csv"};
    for (size_t i = 0; i < 3; i++) {
        char link[300];
        snprintf(link, sizeof link, "%s/%s", dir, names[i]);
        unlink(link);
        assert_int_equal(symlink("/dev/full", link), 0);
    }
    char st[300];
    snprintf(st, sizeof st, "%s/sp.saddle.h5", dir);
    expect_fail(1, "full.svg", "render %s --out %s/full.svg", st, dir);
    expect_fail(1, "full.xyz", "export %s --format xyz --out %s/full.xyz", st, dir);
    expect_fail(1, "full.csv", "anneal --radius 4 --steps 10 --quiet --out %s/full.csv", dir);
    expect_fail(1, "full.csv", "anneal --radius 4 --steps 10 --quiet --faces %s/full.csv", dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_hessian),        cmocka_unit_test(test_theory_text),
        cmocka_unit_test(test_scan_with_flat), cmocka_unit_test(test_cylinder_and_json_names),
        cmocka_unit_test(test_full_device),
    };
    return cmocka_run_group_tests_name("cov_cli_misc", tests, setup, teardown);
}
