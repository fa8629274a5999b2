/* `pucker anneal` through the CLI, its outputs parsed (CSV by fields, JSON by jansson), checked
 * against counts and geometry derived here, not against the program's output:
 * - a hexagon of radius R of the triangular lattice has 3R^2+3R+1 sites, 6R of them on its
 *   boundary, 6R^2 triangles, and (Euler, V - E + F = 1) 3R^2+3R+1 + 6R^2 - 1 edges of which
 *   6R are boundary edges: 9R^2 - 3R interior edges, the hinges;
 * - a pure sheet quenched from random heights is flat, with the nodes at the unstrained lattice
 *   positions (i + j/2, j sqrt(3)/2) a0;
 * - --single puts one impurity at site (0,0); the (1,1) array is the index-3 sublattice
 *   i - j = 0 (mod 3) (spanned by (1,1) and its 60-degree rotation (-1,2));
 * - the geometric schedule multiplies T by t_ratio^(1/steps) per step, so the temperatures of
 *   the progress lines, every 2 of 20 steps, fall by the constant factor t_ratio^(1/10);
 * - failures: --gamma with --kt, --gamma with eps <= 0, an --out that cannot be created. */
#include "testutil.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static char out[1 << 18];
static char csv[1 << 18];
static char dir[256];

static int setup(void **state)
{
    (void)state;
    return tu_tmpdir_create(dir, sizeof dir, "clianneal");
}

static int teardown(void **state)
{
    (void)state;
    return tu_tmpdir_remove(dir);
}

static void read_text(const char *path, char *buf, size_t cap)
{
    FILE *f = fopen(path, "r");
    if (!f)
        fail_msg("cannot read %s", path);
    size_t n = fread(buf, 1, cap - 1, f);
    buf[n] = '\0';
    fclose(f);
}

static long field_long(const char *text, size_t row, const char *col)
{
    return (long)tu_csv_num(text, row, col);
}

static void test_pure_sheet_geometry(void **state)
{
    (void)state;
    const long R = 3;
    char args[768], nodes[300], faces[300];
    snprintf(nodes, sizeof nodes, "%s/nodes.csv", dir);
    snprintf(faces, sizeof faces, "%s/faces.csv", dir);
    snprintf(args, sizeof args,
             "anneal --radius %ld --pure --steps 0 --out %s --faces %s --quiet --json", R, nodes,
             faces);
    assert_int_equal(tu_run_cli_stdout(args, out, sizeof out), 0);
    json_t *o = tu_json_parse(out);
    long n_sites = 3 * R * R + 3 * R + 1;
    assert_int_equal((long)tu_json_num(o, "n_nodes"), n_sites);
    assert_int_equal((long)tu_json_num(o, "n_impurities"), 0);
    assert_int_equal((long)tu_json_num(o, "n_hinges"), 9 * R * R - 3 * R);
    assert_true(json_is_true(json_object_get(o, "converged")));
    json_decref(o);

    read_text(nodes, csv, sizeof csv);
    assert_int_equal(tu_csv_rows(csv), (size_t)n_sites);
    long n_boundary = 0;
    const double s3 = sqrt(3.0) / 2.0;
    for (size_t r = 0; r < (size_t)n_sites; r++) {
        long i = field_long(csv, r, "i"), j = field_long(csv, r, "j");
        long ring = labs(i) > labs(j) ? labs(i) : labs(j);
        ring = labs(i + j) > ring ? labs(i + j) : ring;
        assert_true(ring <= R);
        assert_int_equal(field_long(csv, r, "is_boundary"), ring == R);
        assert_int_equal(field_long(csv, r, "is_impurity"), 0);
        n_boundary += ring == R;
        /* the flat, unstrained lattice: positions to 1e-6 a0 (FIRE stops at |grad| < 1e-9;
         * the softest in-plane and bending stiffnesses are ~kt = 0.023, so the residual
         * displacement is ~1e-7; the CSV has 12 significant digits) */
        assert_close(tu_csv_num(csv, r, "x"), (double)i + 0.5 * (double)j, 0, 1e-6);
        assert_close(tu_csv_num(csv, r, "y"), s3 * (double)j, 0, 1e-6);
        assert_close(tu_csv_num(csv, r, "z"), 0.0, 0, 1e-6);
    }
    assert_int_equal(n_boundary, 6 * R);

    read_text(faces, csv, sizeof csv);
    assert_int_equal(tu_csv_rows(csv), (size_t)(6 * R * R));
    for (size_t r = 0; r < (size_t)(6 * R * R); r++) {
        long a = field_long(csv, r, "a"), b = field_long(csv, r, "b"), c = field_long(csv, r, "c");
        assert_true(a >= 0 && a < n_sites && b >= 0 && b < n_sites && c >= 0 && c < n_sites);
        assert_true(a != b && b != c && a != c);
    }
}

/* Impurity sites of --single and --array 1,1, row by row. */
static void test_impurity_sites(void **state)
{
    (void)state;
    char args[768], nodes[300];
    snprintf(nodes, sizeof nodes, "%s/imp.csv", dir);
    snprintf(args, sizeof args, "anneal --radius 3 --single --steps 0 --out %s --quiet", nodes);
    assert_int_equal(tu_run_cli(args, out, sizeof out), 0);
    read_text(nodes, csv, sizeof csv);
    for (size_t r = 0; r < tu_csv_rows(csv); r++) {
        long i = field_long(csv, r, "i"), j = field_long(csv, r, "j");
        assert_int_equal(field_long(csv, r, "is_impurity"), i == 0 && j == 0);
    }
    /* (1,1) needs R >= 2 max(|n|,|m|,|n+m|) = 4 */
    snprintf(args, sizeof args, "anneal --radius 4 --array 1,1 --steps 0 --out %s --quiet --json",
             nodes);
    assert_int_equal(tu_run_cli_stdout(args, out, sizeof out), 0);
    read_text(nodes, csv, sizeof csv);
    long n_imp = 0;
    for (size_t r = 0; r < tu_csv_rows(csv); r++) {
        long i = field_long(csv, r, "i"), j = field_long(csv, r, "j");
        long want = ((i - j) % 3 + 3) % 3 == 0;
        assert_int_equal(field_long(csv, r, "is_impurity"), want);
        n_imp += want;
    }
    json_t *o = tu_json_parse(out);
    assert_int_equal((long)tu_json_num(o, "n_impurities"), n_imp);
    json_decref(o);
}

/* The geometric schedule, seen in the progress lines (JSON, one per line on stderr). */
static void test_geometric_schedule(void **state)
{
    (void)state;
    const double ratio = 0.01;
    const long steps = 20;
    char args[512];
    snprintf(args, sizeof args,
             "anneal --radius 2 --single --steps %ld --schedule geometric --t-ratio %g "
             "--progress json",
             steps, ratio);
    assert_int_equal(tu_run_cli(args, out, sizeof out), 0);
    double T[16];
    int n = 0;
    /* stdout (the text summary) and stderr (the progress objects) together: the JSON lines */
    for (char *line = strtok(out, "\n"); line; line = strtok(NULL, "\n")) {
        if (line[0] != '{')
            continue;
        json_t *o = tu_json_parse(line);
        const char *ev = json_string_value(json_object_get(o, "event"));
        assert_non_null(ev);
        const char *item = json_string_value(json_object_get(o, "item"));
        if (strcmp(ev, "progress") == 0 && item && n < 16 && sscanf(item, "T = %lf", &T[n]) == 1)
            n++;
        json_decref(o);
    }
    /* progress every steps/10 = 2 steps: at least 5 lines of the 10 */
    assert_true(n >= 5);
    for (int q = 0; q + 1 < n; q++)
        /* T printed with 3 significant digits: each value to 5e-3, a ratio to 1e-2 */
        assert_close(T[q + 1] / T[q], pow(ratio, 2.0 / (double)steps), 1e-2, 0);
}

static void test_failures(void **state)
{
    (void)state;
    char args[512];
    struct {
        const char *args;
        int status;
        const char *word;
    } rows[] = {
        {"anneal --kt 0.1 --gamma 3 --quiet", 2, "--gamma"},
        {"anneal --gamma 3 --kt 0.1 --quiet", 2, "--kt"},
        {"anneal --eps -0.1 --quiet", 2, "-0.1"},
        {"anneal --radius 2 --single --steps 0 --quiet --out @/no/such/dir/n.csv", 1, "n.csv"},
        {"anneal --radius 2 --single --steps 0 --quiet --faces @/no/such/dir/f.csv", 1, "f.csv"},
    };
    for (size_t r = 0; r < sizeof rows / sizeof rows[0]; r++) {
        const char *at = strchr(rows[r].args, '@');
        if (at)
            snprintf(args, sizeof args, "%.*s%s%s", (int)(at - rows[r].args), rows[r].args, dir,
                     at + 1);
        else
            snprintf(args, sizeof args, "%s", rows[r].args);
        int st = tu_run_cli(args, out, sizeof out);
        if (st != rows[r].status || !strstr(out, "pucker anneal: error: ") ||
            !strstr(out, rows[r].word))
            fail_msg("pucker %s: exit %d (want %d), message must name '%s':\n%s", args, st,
                     rows[r].status, rows[r].word, out);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_pure_sheet_geometry),
        cmocka_unit_test(test_impurity_sites),
        cmocka_unit_test(test_geometric_schedule),
        cmocka_unit_test(test_failures),
    };
    return cmocka_run_group_tests_name("cli_anneal", tests, setup, teardown);
}
