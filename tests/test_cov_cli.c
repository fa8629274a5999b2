/* Failure paths of the CLI commands, table-driven: each row is a command line with one bad input
 * (a flag value out of its documented range, a missing or wrong kind of file, flags that exclude
 * each other, an impossible request on a valid catalog), the exit status the command documents
 * for it (2 bad usage or input, 1 a run or I/O failure; see each command's --help) and a word the
 * message must contain: the bad value or the flag that names it, as the user typed it. The
 * expected word comes from the command line of the row, never from the program's output.
 *
 * Fixtures, made once in a scratch directory: a relaxed state file, a catalog of candidate
 * states, a text file named .h5 and a name that does not exist. In the rows '@' stands for the
 * scratch directory. */
#include "testutil.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static char out[1 << 16];
static char dir[256];

typedef struct {
    const char *args; /* command line after "pucker"; '@' is the scratch directory */
    int status;       /* documented exit status */
    const char *word; /* the bad input as given, which the message must name */
} fail_row;

/* args with every '@' replaced by the scratch directory */
static void expand(const char *args, char *buf, size_t cap)
{
    size_t n = 0, dl = strlen(dir);
    for (const char *p = args; *p; p++) {
        if (*p == '@') {
            if (n + dl >= cap)
                fail_msg("command line too long: %s", args);
            memcpy(buf + n, dir, dl);
            n += dl;
        } else {
            if (n + 1 >= cap)
                fail_msg("command line too long: %s", args);
            buf[n++] = *p;
        }
    }
    buf[n] = '\0';
}

/* Run every row; report all mismatches, then fail once. */
static void run_table(const fail_row *rows, size_t n)
{
    int bad = 0;
    char args[1024];
    for (size_t i = 0; i < n; i++) {
        expand(rows[i].args, args, sizeof args);
        int st = tu_run_cli(args, out, sizeof out);
        char cmd[32] = "";
        sscanf(args, "%31s", cmd);
        char prefix[64];
        snprintf(prefix, sizeof prefix, "pucker %s: error: ", cmd);
        if (st != rows[i].status || !strstr(out, prefix) || !strstr(out, rows[i].word)) {
            print_error("pucker %s: exit %d (want %d), message must name '%s':\n%s\n", args, st,
                        rows[i].status, rows[i].word, out);
            bad++;
        }
    }
    if (bad)
        fail_msg("%d of %zu failure rows did not fail as documented", bad, n);
}

static int setup(void **state)
{
    (void)state;
    if (tu_tmpdir_create(dir, sizeof dir, "covcli") != 0)
        return -1;
    char args[512];
    /* (4,4) array in R = 8, four impurities, started +-+- at gamma = 40 */
    snprintf(args, sizeof args,
             "relax --hex 8 --array 4,4 --gamma 40 --pattern +-+- --quiet --save %s/state.h5", dir);
    if (tu_run_cli(args, out, sizeof out) != 0)
        return -1;
    snprintf(args, sizeof args, "candidates --array 2,2 --hex 4 --gamma 40 --catalog %s/cand.h5",
             dir);
    if (tu_run_cli(args, out, sizeof out) != 0)
        return -1;
    char path[300];
    snprintf(path, sizeof path, "%s/junk.h5", dir);
    FILE *f = fopen(path, "w");
    if (!f)
        return -1;
    fputs("not an HDF5 file\n", f);
    return fclose(f) == 0 ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    return tu_tmpdir_remove(dir);
}

/* Commands reading a catalog: kinetics, connect, landscape. */
static void test_catalog_commands(void **state)
{
    (void)state;
    static const fail_row rows[] = {
        {"kinetics @/cand.h5", 2, "--T"},
        {"kinetics @/cand.h5 --T -1", 2, "--T"},
        {"kinetics @/cand.h5 --T 0.1 --from 0", 2, "--from and --to"},
        {"kinetics @/cand.h5 --T 0.1 --from 0 --to 999", 2, "999"},
        {"kinetics @/cand.h5 --T 0.1 --kmc 5", 2, "--kmc"},
        {"kinetics @/missing.h5 --T 0.1", 2, "missing.h5"},
        {"kinetics @/junk.h5 --T 0.1", 2, "junk.h5"},
        {"kinetics @/state.h5 --T 0.1", 2, "state.h5"},
        {"connect @/missing.h5", 2, "missing.h5"},
        {"connect @/junk.h5", 2, "junk.h5"},
        {"connect @/state.h5", 2, "state.h5"},
        {"landscape @/cand.h5", 2, "--out"},
        {"landscape @/cand.h5 --out @/g.txt", 2, "g.txt"},
        {"landscape @/missing.h5 --out @/g.svg", 2, "missing.h5"},
        {"landscape @/junk.h5 --out @/g.svg", 2, "junk.h5"},
        {"landscape @/state.h5 --out @/g.svg", 2, "state.h5"},
        {"landscape @/cand.h5 --out @/g.svg --levels 0", 2, "--levels"},
    };
    run_table(rows, sizeof rows / sizeof rows[0]);
}

/* saddle and path: flags checked before any relaxation. */
static void test_saddle_path(void **state)
{
    (void)state;
    static const fail_row rows[] = {
        {"saddle --hex 8 --array 4,4 --gamma 40 --pattern +-+- --flip x", 2, "'x'"},
        /* four impurities: indices 0..3 */
        {"saddle --hex 8 --array 4,4 --gamma 40 --pattern +-+- --flip 9", 2, "impurity 9"},
        {"saddle --hex 8 --array 4,4 --gamma 40 --pattern +-+- --flip 1,1", 2, "impurity 1"},
        {"saddle --hex 8 --array 4,4 --gamma 40 --pattern +-+- --flip ,", 2, "--flip"},
        {"saddle --hex 8 --array 4,4 --gamma 40 --pattern +-+- --save-path @/a.txt", 2, "a.txt"},
        {"saddle --hex 8 --gamma 40 --pattern @/state.h5", 2, "state file"},
        {"saddle --hex 4 --array 0,0 --gamma 40 --pattern up", 2, "(0,0)"},
        {"saddle --pattern @/missing.h5", 2, "missing.h5"},
        {"saddle --pattern @/junk.h5", 2, "junk.h5"},
        /* three signs for four impurities */
        {"saddle --hex 8 --array 4,4 --gamma 40 --pattern +-+", 2, "3 signs"},
        {"saddle --hex 8 --array 4,4 --gamma 40 --pattern +-+- --tol -1", 2, "-1"},
        {"saddle --hex 8 --array 4,4 --gamma 40 --pattern +-+- --flip-scale nan", 2,
         "--flip-scale"},
        {"path --from +-+-", 2, "--to"},
        {"path --hex 8 --array 4,4 --from +-+- --to -+-+ --save-path @/a.txt", 2, "a.txt"},
        {"path --hex 8 --from @/state.h5 --to @/state.h5", 2, "state file"},
        {"path --from @/missing.h5 --to @/state.h5", 2, "missing.h5"},
        {"path --from @/junk.h5 --to @/state.h5", 2, "junk.h5"},
        {"path --from @/state.h5 --to @/cand.h5", 2, "cand.h5"},
        {"path --hex 8 --array 4,4 --gamma 40 --from +-+ --to -+-+", 2, "3 signs"},
        {"path --hex 8 --array 4,4 --gamma 40 --from +-+- --to -+-+ --images 2", 2, "--images"},
    };
    run_table(rows, sizeof rows / sizeof rows[0]);
}

/* theory, render, anneal, threshold, patterns. */
static void test_other_commands(void **state)
{
    (void)state;
    static const fail_row rows[] = {
        {"theory --pattern nope", 2, "nope"},
        {"theory --lattice square --pattern zigzag", 2, "zigzag"},
        {"theory --grid 1", 2, "--grid"},
        {"theory --grid 100000", 2, "100000"},
        {"theory --nmax 0", 2, "--nmax"},
        {"theory --drop 99", 2, "--drop"},
        {"theory --gamma 40 --eps -2", 2, "-2"},
        {"render @/state.h5", 2, "--out"},
        {"render @/state.h5 --out @/a.txt", 2, "a.txt"},
        {"render @/missing.h5 --out @/a.svg", 2, "missing.h5"},
        {"render @/junk.h5 --out @/a.svg", 2, "junk.h5"},
        {"render @/cand.h5 --out @/a.svg", 2, "cand.h5"},
        {"render @/state.h5 --out @/no/such/dir/a.svg", 1, "a.svg"},
        {"render @/state.h5 --out @/a.svg --view side", 2, "side"},
        {"render @/state.h5 --out @/a.svg --tiles 0", 2, "--tiles"},
        {"anneal --schedule nope", 2, "nope"},
        {"anneal --eps 0 --gamma 10", 2, "--gamma"},
        {"anneal --eps -2", 2, "-2"},
        {"anneal --radius 0", 2, "--radius"},
        /* the (1,1) array needs two impurity spacings: radius >= 4 */
        {"anneal --steps 0 --radius 2", 2, "radius 2"},
        {"anneal --t0 -1", 2, "--t0"},
        {"anneal --dt -1", 2, "-1"},
        {"threshold --scan-R 3", 2, "'3'"},
        {"threshold --scan-R 3:a", 2, "'a'"},
        {"threshold --scan-R 5:3", 2, "--scan-R"},
        {"threshold --scan-R 3:5 --hex 4", 2, "--hex"},
        {"threshold --scan-R 123456789012345678901234567890:3", 2,
         "123456789012345678901234567890"},
        {"threshold --hex 4 --pattern nope", 2, "nope"},
        {"threshold --hex 4 --tol -1", 2, "--tol"},
        {"threshold --hex 4 --array 2,2 --pattern +-+-+", 2, "5 signs"},
        {"patterns --list", 2, "--list"},
        {"patterns --enumerate 0", 2, "--enumerate"},
        {"patterns --enumerate 99", 2, "99"},
        {"patterns --hex 4 --array 0,0", 2, "(0,0)"},
    };
    run_table(rows, sizeof rows / sizeof rows[0]);
}

/* fit, hessian, export, structure, profile, enumerate, candidates, catalog, scan, search and the
 * flags of kinetics and connect that the first table leaves out. */
static void test_more_commands(void **state)
{
    (void)state;
    static const fail_row rows[] = {
        {"kinetics @/cand.h5 --T 0.1 --anneal 1,2,3", 2, "'1,2,3'"}, /* T0 < T1 */
        {"kinetics @/cand.h5 --T 0.1 --anneal x", 2, "'x'"},
        {"kinetics @/cand.h5 --T 0.1 --anneal 2,1,0", 2, "'2,1,0'"}, /* RATE 0 */
        {"kinetics @/cand.h5 --T 0.1 --export-pathsample @/no/such/dir", 1, "no/such/dir"},
        {"kinetics @/cand.h5 --T 0.1 --anneal-steps 0", 2, "--anneal-steps"},
        {"connect @/cand.h5 --progress nope", 2, "--progress"},
        {"connect @/cand.h5 --max-searches -1", 2, "--max-searches"},
        {"connect @/cand.h5 --threads 0", 2, "--threads"},
        {"fit", 2, "catalog"},
        {"fit @/missing.h5", 2, "missing.h5"},
        {"fit @/junk.h5", 2, "junk.h5"},
        {"fit @/state.h5", 2, "state.h5"},
        {"fit @/cand.h5 --shells 0", 2, "--shells"},
        {"fit @/cand.h5 --shells 9", 2, "--shells"},
        {"fit @/cand.h5 --weight nope", 2, "nope"},
        {"fit @/cand.h5 --clusters nope", 2, "nope"},
        {"fit @/cand.h5 --clusters pairs=x", 2, "'x'"},
        {"hessian --state @/missing.h5", 2, "missing.h5"},
        {"hessian --state @/junk.h5", 2, "junk.h5"},
        {"hessian --state @/cand.h5", 2, "cand.h5"},
        {"hessian --hex 8 --state @/state.h5", 2, "--state"},
        {"hessian --hex 4 --pattern nope", 2, "nope"},
        /* R = 4: 3 R^2 = 48 nodes, 0..47 */
        {"hessian --hex 4 --fixed-node 99999", 2, "99999"},
        {"hessian --hex 4 --polish-tol -1", 2, "--polish-tol"},
        {"hessian --hex 4 --lanczos-steps 1", 2, "--lanczos-steps"},
        {"export @/state.h5", 2, "--format"},
        {"export @/state.h5 --format nope", 2, "nope"},
        {"export @/missing.h5 --format xyz", 2, "missing.h5"},
        {"export @/junk.h5 --format xyz", 2, "junk.h5"},
        {"export @/state.h5 --format xyz --minimum 0", 2, "--minimum"},
        {"export @/cand.h5 --format xyz --minimum 99", 2, "99"},
        {"export @/cand.h5 --format vtp", 2, "--out"},
        {"export @/state.h5 --format xyz --out @/no/such/dir/a.xyz", 1, "a.xyz"},
        {"export @/cand.h5 --format xyz --out @/no/such/dir/a.xyz", 1, "a.xyz"},
        {"structure", 2, "state file"},
        {"structure @/missing.h5", 2, "missing.h5"},
        {"structure @/junk.h5", 2, "junk.h5"},
        {"structure @/cand.h5", 2, "cand.h5"},
        {"structure @/state.h5 --q-max -1", 2, "-1"},
        {"structure @/state.h5 --predict nope", 2, "nope"},
        {"structure @/state.h5 --min-rel 2", 2, "--min-rel"},
        {"profile", 2, "state file"},
        {"profile @/missing.h5", 2, "missing.h5"},
        {"profile @/junk.h5", 2, "junk.h5"},
        {"enumerate", 2, "--catalog"},
        {"enumerate --catalog @/x.h5", 2, "--array"},
        {"enumerate --catalog @/x.h5 --array 2,2 --hex 4", 2, "--hex"},
        {"enumerate --catalog @/x.h5 --array 2,2 --resume --replace", 2, "--replace"},
        {"enumerate --catalog @/x.h5 --array 2,2 --dz 0", 2, "--dz"},
        {"candidates", 2, "--catalog"},
        {"candidates --catalog @/x.h5 --array 2,2 --hex 4 --dz 0", 2, "--dz"},
        {"catalog", 2, "subcommand"},
        {"catalog list @/missing.h5", 2, "missing.h5"},
        {"catalog list @/junk.h5", 2, "junk.h5"},
        {"catalog list @/state.h5", 2, "state.h5"},
        {"catalog nope @/cand.h5", 2, "nope"},
        {"catalog show @/cand.h5 99", 2, "99"},
        {"catalog merge", 2, "merge"},
        {"scan --hex 6 --param nope --values 1", 2, "nope"},
        {"demo --nope", 2, "--nope"},
        {"relax --hex 4 --pattern nope", 2, "nope"},
        {"search", 2, "--array"},
        {"search --array 2,2 --hex 4 --budget 0", 2, "--budget"},
        {"search --array 2,2 --hex 4 --start nope", 2, "nope"},
        {"search --array 2,2 --hex 4 --clusters nope", 2, "nope"},
        {"search --array 2,2 --hex 4 --train @/missing.h5", 2, "missing.h5"},
        {"search --array 2,2 --hex 4 --train @/junk.h5", 2, "junk.h5"},
        {"search --array 2,2 --hex 4 --catalog @/x.h5 --resume --replace", 2, "--replace"},
        {"search --array 2,2 --hex 4 --T -1", 2, "--T"},
        {"search --array 2,2 --hex 4 --batch 0", 2, "--batch"},
        /* an existing catalog is refused, not overwritten (last: the fixture stays intact) */
        {"search --array 2,2 --hex 4 --catalog @/cand.h5", 2, "cand.h5"},
    };
    run_table(rows, sizeof rows / sizeof rows[0]);
}

/* theory --grid: the lowest Fourier mode of the ferro state on the triangular host, sampled on
 * an M x M grid over the period cell, must have the symmetry of the impurity superlattice. The
 * cell vectors are equal in length at 120 degrees (a hexagonal cell), and a rotation by 120
 * degrees maps A1 -> A2, A2 -> -A1 - A2, so the point (i/M) A1 + (j/M) A2 goes to grid index
 * (-j, i - j) mod M; inversion maps (i, j) to (-i, -j). The mode of the ferro state is largest
 * at the impurity (the origin, every impurity up). Below every truncation's gamma_c the Landau
 * amplitude m1 is 0 (no buckling), above them it is > 0. */
/* scan: the --range and --values parsers' refusals, and points that fail (exit 1). */
static void test_scan_rows(void **state)
{
    (void)state;
    static const fail_row rows[] = {
        {"scan --hex 4 --range 1:2", 2, "'1:2'"},
        {"scan --hex 4 --range 0:1000000:1", 2, "too many"},
        {"scan --hex 4 --range "
         "1111111111111111111111111111111111111111111111111111111111111111111111111111111111111111"
         "1111111111111111111111111111111111111111111111:2:1",
         2, "--range"},
        {"scan --hex 4 --values ,", 2, "','"},
        {"scan --hex 4 --param k --values 1", 2, "'k'"},
        {"scan --hex 4 --param eps --values -2 --kappa-tilde 0.1 --quiet", 2, "-2"},
        /* 5 evaluations cannot reach |grad| < 1e-9: the points do not converge */
        {"scan --hex 4 --values 10,40 --max-evals 5 --quiet", 1, "did not converge"},
    };
    run_table(rows, sizeof rows / sizeof rows[0]);
}

static void test_theory_grid(void **state)
{
    (void)state;
    enum { M = 6 };
    int st = tu_run_cli_stdout("theory --json --grid 6 --nmax 3", out, sizeof out);
    assert_int_equal(st, 0);
    json_t *root = tu_json_parse(out);
    json_t *grid = json_object_get(root, "grid");
    assert_non_null(grid);
    assert_int_equal((int)tu_json_num(grid, "n"), 3);
    json_t *a1 = json_object_get(grid, "A1"), *a2 = json_object_get(grid, "A2");
    assert_int_equal(json_array_size(a1), 2);
    assert_int_equal(json_array_size(a2), 2);
    double x1 = json_number_value(json_array_get(a1, 0)),
           y1 = json_number_value(json_array_get(a1, 1));
    double x2 = json_number_value(json_array_get(a2, 0)),
           y2 = json_number_value(json_array_get(a2, 1));
    /* equal lengths and cos(angle) = -1/2, to rounding of the printed 17 digits */
    double l1 = hypot(x1, y1), l2 = hypot(x2, y2);
    assert_true(l1 > 0);
    assert_close(l2, l1, 1e-12, 0);
    assert_close((x1 * x2 + y1 * y2) / (l1 * l2), -0.5, 1e-12, 0);
    json_t *v = json_object_get(grid, "values");
    assert_int_equal(json_array_size(v), M);
    double g[M][M];
    for (int i = 0; i < M; i++) {
        json_t *row = json_array_get(v, (size_t)i);
        assert_int_equal(json_array_size(row), M);
        for (int j = 0; j < M; j++)
            g[i][j] = json_number_value(json_array_get(row, (size_t)j));
    }
    /* symmetry images: the mode is evaluated by one sum per point, so images agree to the
     * rounding of that sum (|g| ~ 5, 1e-12 leaves ~1e4 ulps of summation order) */
    double gmax = 0;
    for (int i = 0; i < M; i++)
        for (int j = 0; j < M; j++) {
            int ri = (M - j) % M, rj = (i - j + M) % M;
            assert_close(g[ri][rj], g[i][j], 0, 1e-12 * fabs(g[0][0]));
            assert_close(g[(M - i) % M][(M - j) % M], g[i][j], 0, 1e-12 * fabs(g[0][0]));
            if (i || j)
                gmax = fmax(gmax, fabs(g[i][j]));
        }
    assert_true(fabs(g[0][0]) > gmax);
    json_decref(root);

    /* Landau amplitudes: gamma 1 is below gamma_c of n = 1..3, gamma 1000 above them */
    st = tu_run_cli_stdout("theory --json --nmax 3 --gamma 1", out, sizeof out);
    assert_int_equal(st, 0);
    root = tu_json_parse(out);
    json_t *rows = json_object_get(root, "rows");
    assert_int_equal(json_array_size(rows), 3);
    for (size_t i = 0; i < 3; i++) {
        json_t *r = json_array_get(rows, i);
        assert_true(tu_json_num(r, "gamma_c") > 1.0);
        assert_close(tu_json_num(json_object_get(r, "landau"), "m1"), 0.0, 0, 0);
    }
    json_decref(root);
    st = tu_run_cli_stdout("theory --json --nmax 3 --gamma 1000", out, sizeof out);
    assert_int_equal(st, 0);
    root = tu_json_parse(out);
    rows = json_object_get(root, "rows");
    for (size_t i = 0; i < 3; i++) {
        json_t *r = json_array_get(rows, i);
        assert_true(tu_json_num(r, "gamma_c") < 1000.0);
        assert_true(tu_json_num(json_object_get(r, "landau"), "m1") > 0.0);
    }
    json_decref(root);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_catalog_commands), cmocka_unit_test(test_saddle_path),
        cmocka_unit_test(test_other_commands),   cmocka_unit_test(test_more_commands),
        cmocka_unit_test(test_theory_grid),      cmocka_unit_test(test_scan_rows),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
