/* `pucker hessian`'s text report through the CLI, its lines parsed by tokens (sscanf), against
 * what is known without the program:
 * - the cell (n,n;-n,2n) of the triangular host has det = 3n^2 sites; a state has 3 coordinates
 *   per node and 3 cell strains;
 * - the flat single-impurity state is a proved minimum far below the buckling threshold
 *   (gamma = 5; the paper's gamma_c is 13.3 for the triangular host) and unstable far above it
 *   (gamma = 60, above even the continuum theory's 16.3): at least one negative eigenvalue,
 *   and the printed lowest eigenvalues are negative exactly as many times as the index says
 *   (up to the number printed);
 * - --state reads the model from the file (no relax line), --no-polish skips Newton, and a
 *   --fixed-node past the file's nodes is refused (exit 2) naming the number. */
#include "testutil.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static char out[1 << 16];
static char dir[256];
static char state_h5[300];

static int setup(void **state)
{
    (void)state;
    if (tu_tmpdir_create(dir, sizeof dir, "clihess") != 0)
        return -1;
    snprintf(state_h5, sizeof state_h5, "%s/s.h5", dir);
    char args[512];
    snprintf(args, sizeof args,
             "relax --hex 8 --array 4,4 --gamma 40 --pattern +-+- --quiet --save %s", state_h5);
    return tu_run_cli(args, out, sizeof out) == 0 ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    return tu_tmpdir_remove(dir);
}

typedef struct {
    long nodes, impurities, variables;
    int minimum;   /* 1 "local minimum", 0 "not a minimum", -1 not seen */
    long index;    /* negative eigenvalues, from "not a minimum: K negative eigenvalues" */
    double eig[8]; /* the lowest eigenvalues printed */
    int n_eig;
    int has_relax;  /* a "relax ..." line */
    int has_newton; /* a "newton: ..." line */
} report;

static report parse(char *text)
{
    report r = {-1, -1, -1, -1, -1, {0}, 0, 0, 0};
    for (char *line = strtok(text, "\n"); line; line = strtok(NULL, "\n")) {
        const char *p = strstr(line, "): ");
        if (strncmp(line, "lattice ", 8) == 0 && p)
            sscanf(p, "): %ld nodes, %ld impurities, %ld variables", &r.nodes, &r.impurities,
                   &r.variables);
        if (strncmp(line, "hessian: local minimum", 22) == 0)
            r.minimum = 1;
        if (sscanf(line, "hessian: not a minimum: %ld negative", &r.index) == 1)
            r.minimum = 0;
        if (strncmp(line, "relax ", 6) == 0)
            r.has_relax = 1;
        if (strncmp(line, "newton: ", 8) == 0)
            r.has_newton = 1;
        if (strncmp(line, "lowest eigenvalues:", 19) == 0) {
            char *s = line + 19, *end;
            while (r.n_eig < 8) {
                double v = strtod(s, &end);
                if (end == s)
                    break;
                r.eig[r.n_eig++] = v;
                s = end;
            }
        }
    }
    return r;
}

static void test_flat_below_and_above(void **state)
{
    (void)state;
    assert_int_equal(tu_run_cli_stdout("hessian --hex 6 --gamma 5 --flat --quiet", out, sizeof out),
                     0);
    report r = parse(out);
    assert_int_equal(r.nodes, 3 * 6 * 6);
    assert_int_equal(r.impurities, 1);
    assert_int_equal(r.variables, 3 * r.nodes + 3);
    assert_int_equal(r.minimum, 1);
    assert_true(r.has_relax && r.has_newton);
    assert_true(r.n_eig >= 1);
    for (int i = 0; i < r.n_eig; i++)
        assert_true(r.eig[i] > 0.0);

    assert_int_equal(
        tu_run_cli_stdout("hessian --hex 6 --gamma 60 --flat --quiet", out, sizeof out), 0);
    r = parse(out);
    assert_int_equal(r.minimum, 0);
    assert_true(r.index >= 1);
    assert_true(r.n_eig >= 1);
    int n_neg = 0;
    for (int i = 0; i < r.n_eig; i++)
        n_neg += r.eig[i] < 0.0;
    assert_int_equal(n_neg, r.index < r.n_eig ? r.index : r.n_eig);
}

static void test_state_file(void **state)
{
    (void)state;
    char args[512];
    snprintf(args, sizeof args, "hessian --state %s --no-polish --quiet", state_h5);
    assert_int_equal(tu_run_cli_stdout(args, out, sizeof out), 0);
    report r = parse(out);
    assert_int_equal(r.nodes, 3 * 8 * 8);
    assert_int_equal(r.impurities, 4);
    assert_int_equal(r.variables, 3 * r.nodes + 3);
    assert_false(r.has_relax);
    assert_false(r.has_newton);
    assert_true(r.minimum == 0 || r.minimum == 1);

    snprintf(args, sizeof args, "hessian --state %s --fixed-node 99999 --quiet", state_h5);
    assert_int_equal(tu_run_cli(args, out, sizeof out), 2);
    assert_non_null(strstr(out, "pucker hessian: error: "));
    assert_non_null(strstr(out, "99999"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_flat_below_and_above),
        cmocka_unit_test(test_state_file),
    };
    return cmocka_run_group_tests_name("cli_hessian_text", tests, setup, teardown);
}
