/* `pucker theory` through the CLI, the text and JSON forms parsed (tokens by sscanf, JSON by
 * jansson), against independent numbers:
 * - the square host's checkerboard extrapolation against the paper's 16.1 (Sec. V.B, Fig.
 *   comparesq; one decimal, so +-0.05);
 * - the Landau amplitude at n = 1 (ferro, triangular host), where the paper's closed form holds:
 *   gamma_c = (4/3)(8 pi^2/sqrt 3) and m1 = sqrt((8 Omega0/(3 gamma)) (gamma/gamma_c - 1)) with
 *   Omega0 = 2 sqrt(3) eps (docs/fourier.md, Sec. III.A);
 * - the text grid of the lowest ferro mode: largest at the impurity (grid point 0,0) and
 *   symmetric under the mirror x -> -x, which swaps the period vectors A1 = (-3/2, sqrt3/2) and
 *   A2 = (3/2, sqrt3/2), i.e. g[i][j] = g[j][i];
 * - with too few rows for the fit, the text says so and the command still succeeds. */
#include "testutil.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static char out[1 << 16];

static void test_square_checkerboard_json(void **state)
{
    (void)state;
    assert_int_equal(tu_run_cli_stdout("theory --lattice square --pattern checkerboard --nmax 7 "
                                       "--json",
                                       out, sizeof out),
                     0);
    json_t *o = tu_json_parse(out);
    assert_string_equal(json_string_value(json_object_get(o, "lattice")), "square");
    assert_string_equal(json_string_value(json_object_get(o, "pattern")), "checkerboard");
    assert_int_equal(json_array_size(json_object_get(o, "rows")), 7);
    /* the paper's one-decimal value: +-0.05 */
    assert_close(tu_json_num(o, "gamma_c_extrapolated"), 16.1, 0, 0.05);
    json_decref(o);
}

static void test_text_landau_and_grid(void **state)
{
    (void)state;
    const double gamma = 100.0, eps = 0.1;
    assert_int_equal(
        tu_run_cli_stdout("theory --nmax 2 --drop 2 --gamma 100 --grid 3", out, sizeof out), 0);
    const double gc1 = 4.0 / 3.0 * 8.0 * M_PI * M_PI / sqrt(3.0);
    const double omega0 = 2.0 * sqrt(3.0) * eps;
    const double m1 = sqrt(8.0 * omega0 / (3.0 * gamma) * (gamma / gc1 - 1.0));
    int seen_m1 = 0, seen_nofit = 0, grid_rows = 0;
    double g[3][3];
    int in_grid = 0;
    for (char *line = strtok(out, "\n"); line; line = strtok(NULL, "\n")) {
        int n;
        double v;
        if (sscanf(line, " n = %d: m1 = %lf", &n, &v) == 2 && n == 1) {
            /* printed with 6 significant digits: 1e-5 relative */
            assert_close(v, m1, 1e-5, 0);
            seen_m1 = 1;
        }
        if (strstr(line, "extrapolation") && strstr(line, "at least 2 rows"))
            seen_nofit = 1;
        if (in_grid && grid_rows < 3) {
            int k =
                sscanf(line, "%lf %lf %lf", &g[grid_rows][0], &g[grid_rows][1], &g[grid_rows][2]);
            assert_int_equal(k, 3);
            grid_rows++;
        }
        if (strstr(line, "lowest mode at n = 2 on 3 x 3 points"))
            in_grid = 1;
    }
    assert_true(seen_m1);
    assert_true(seen_nofit);
    assert_int_equal(grid_rows, 3);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            if (i || j)
                assert_true(g[0][0] > g[i][j]);
            /* the mirror; 6 significant digits printed */
            assert_close(g[i][j], g[j][i], 1e-5, 1e-6);
        }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_square_checkerboard_json),
        cmocka_unit_test(test_text_landau_and_grid),
    };
    return cmocka_run_group_tests_name("cli_theory", tests, NULL, NULL);
}
