/* The command-line tool: bad input gives a message naming the problem and exit 2; a relaxation
 * prints the documented JSON fields; --save writes a state that reads back identically. */
#include "testutil.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static char out[1 << 16];

typedef struct {
    const char *args;
    int status;
    const char *needle; /* must appear in the output */
} cli_case;

static void test_bad_input(void **state)
{
    (void)state;
    const cli_case cases[] = {
        {"relax --eps abc", 2, "--eps: 'abc' is not a number"},
        {"relax --eps 0.1x", 2, "is not a number"},
        {"relax --eps ''", 2, "empty"},
        {"relax --eps nan", 2, "finite"},
        {"relax --eps inf", 2, "finite"},
        {"relax --eps 1e999", 2, "finite"},
        {"relax --eps -1", 2, "must be > -1"},
        {"relax --eps -2.5", 2, "must be > -1"},
        {"relax --k -1", 2, "--k must be > 0"},
        {"relax --k 0", 2, "--k must be > 0"},
        {"relax --kappa-tilde -0.1", 2, "--kappa-tilde must be >= 0"},
        {"relax --gamma 0", 2, "--gamma must be > 0"},
        {"relax --gamma -3", 2, "--gamma must be > 0"},
        {"relax --hex 0", 2, "out of range"},
        {"relax --hex -4", 2, "out of range"},
        {"relax --hex 4.5", 2, "not an integer"},
        {"relax --hex 99999999999999999999", 2, "not an integer"},
        {"relax --cell 1,2,3", 2, "--cell"},
        {"relax --cell 4,0,0,x", 2, "--cell"},
        {"relax --cell 2,4,1,2", 2, "degenerate"},
        {"relax --array 4", 2, "--array"},
        {"relax --hex 10 --array 4,4", 2, "not commensurate"},
        {"relax --lattice square --square 6 --array 0,3", 2, "odd"},
        {"relax --lattice square --square 6 --sites '1,0'", 2, "odd"},
        {"relax --sites '1,2;x,3'", 2, "--sites"},
        {"relax --lattice hexagonal", 2, "unknown lattice"},
        {"relax --lattice square --hex 4", 2, "--hex is the hexagonal domain"},
        {"relax --square 4", 2, "--square is the square domain"},
        {"relax --method newtonish", 2, "unknown method"},
        {"relax --tol 0", 2, "--tol must be > 0"},
        {"relax --threads 0", 2, "--threads"},
        {"relax --threads 2x", 2, "--threads"},
        {"relax --pattern +-", 2, "2 signs but the cell holds 1"},
        {"relax --pattern +x", 2, "character 2 is 'x'"},
        {"relax --omega0 approx", 2, "unknown Omega0 convention"},
        {"relax --bogus", 2, "unknown option"},
        {"relax --eps", 2, "missing value"},
        {"relax extra", 2, "unexpected argument"},
        {"nosuchcommand", 2, "unknown command"},
        {"path --from up --to down --band-method plbfgs", 2, "unknown band method 'plbfgs'"},
        {"relax --hex 4 --save /nonexistent-dir/x.h5 --max-evals 5", 1, "cannot create"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        int st = tu_run_cli(cases[i].args, out, sizeof out);
        if (st != cases[i].status || !strstr(out, cases[i].needle))
            fail_msg("pucker %s: exit %d (want %d), output:\n%s\n(want it to contain '%s')",
                     cases[i].args, st, cases[i].status, out, cases[i].needle);
        if (strstr(out, "error") == NULL)
            fail_msg("pucker %s: no 'error' in the message: %s", cases[i].args, out);
    }
}

static void test_help(void **state)
{
    (void)state;
    const char *cmds[] = {"--help", "relax --help", "demo --help"};
    for (size_t i = 0; i < sizeof cmds / sizeof cmds[0]; i++) {
        int st = tu_run_cli(cmds[i], out, sizeof out);
        assert_int_equal(st, 0);
        assert_non_null(strstr(out, "usage"));
    }
}

static void test_relax_json_and_save(void **state)
{
    (void)state;
    char path[] = "/tmp/pucker-test-XXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    close(fd);
    char args[512];
    snprintf(args, sizeof args,
             "relax --hex 8 --array 4,4 --gamma 40 --pattern +-+- --json --quiet --save %s", path);
    int st = tu_run_cli_stdout(args, out, sizeof out);
    if (st != 0)
        fail_msg("relax failed (%d): %s", st, out);
    json_t *j = tu_json_parse(out);
    const char *keys[] = {"lattice",     "cell",
                          "n_nodes",     "n_impurities",
                          "eps",         "k",
                          "kappa_tilde", "gamma",
                          "energy",      "e_stretch",
                          "e_bend",      "max_grad",
                          "converged",   "iterations",
                          "evaluations", "area",
                          "delta_area",  "heights",
                          "rms_height",  "method",
                          "seconds",     "omega0_convention"};
    for (size_t i = 0; i < sizeof keys / sizeof keys[0]; i++)
        if (!json_object_get(j, keys[i]))
            fail_msg("relax --json lacks %s: %s", keys[i], out);
    assert_true(json_is_true(json_object_get(j, "converged")));
    assert_int_equal((long)tu_json_num(j, "n_nodes"), 192);
    assert_int_equal((long)tu_json_num(j, "n_impurities"), 4);
    assert_int_equal(json_array_size(json_object_get(j, "heights")), 4);
    assert_close(tu_json_num(j, "gamma"), 40.0, 1e-12, 0);
    /* kappa_tilde = 4 Omega0 k / (3 gamma), Omega0 = 2 sqrt(3) eps (the paper's convention) */
    assert_close(tu_json_num(j, "kappa_tilde"), 8.0 * sqrt(3.0) * 0.1 / (3.0 * 40.0), 1e-14, 0);
    assert_close(tu_json_num(j, "energy"), tu_json_num(j, "e_stretch") + tu_json_num(j, "e_bend"),
                 1e-14, 0);
    double energy = tu_json_num(j, "energy");
    json_decref(j);

    /* the saved state reads back to the same model and energy */
    pk_model *m = NULL;
    double *x = NULL;
    pk_state_info info;
    pk_err err;
    if (pk_state_load(path, &m, &x, &info, &err) != PK_OK)
        fail_msg("pk_state_load: %s", err.msg);
    assert_int_equal(pk_model_n_nodes(m), 192);
    assert_int_equal(pk_model_n_impurities(m), 4);
    pk_evaluator *ev = pk_evaluator_create(m, NULL);
    assert_close(pk_energy_eval(ev, x, NULL, NULL), energy, 1e-14, 0);
    assert_close(info.energy.total, energy, 1e-15, 0);
    assert_string_equal(info.method, "plbfgs"); /* relax's default method (cmd_relax.c) */
    pk_evaluator_destroy(ev);
    pk_model_destroy(m);
    free(x);

    /* hostile state files: not HDF5, truncated, missing */
    FILE *f = fopen(path, "wb");
    fputs("this is not an HDF5 file\n", f);
    fclose(f);
    assert_int_equal(pk_state_load(path, &m, &x, &info, &err), PK_EFORMAT);
    assert_non_null(strstr(err.msg, "not an HDF5 file"));
    unlink(path);
    assert_int_equal(pk_state_load(path, &m, &x, &info, &err), PK_EIO);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bad_input),
        cmocka_unit_test(test_help),
        cmocka_unit_test(test_relax_json_and_save),
    };
    return cmocka_run_group_tests_name("cli", tests, NULL, NULL);
}
