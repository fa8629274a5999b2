/* The catalog commands through the CLI, success and failure paths: candidates and enumerate with
 * --shard, --resume and --states, catalog merge (shards, mixed parameter sets, --force), list
 * (--failures, several parameter sets), show (--record, --coords), export (--records, -o), and
 * the shared model flags' refusals. The (2,2) array of the triangular host in R = 4; a few
 * seconds in all.
 *
 * Expected values are derived: two shards of a work list hold, merged, the records of the
 * unsharded run; a resumed complete run does nothing; a merge of a catalog with itself adds
 * nothing; CSV rows are counted against the JSON of the same catalog; --coords prints 3 numbers
 * per node (48 nodes) and 3 strains; -o leaves no partial or temporary file on failure. */
#include "testutil.h"

#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static char out[1 << 20];
static char dir[200];

static const char *const cand_args = "--array 2,2 --hex 4 --gamma 40 --threads 1 --quiet";

static int setup(void **state)
{
    (void)state;
    if (tu_tmpdir_create(dir, sizeof dir, "covcat") != 0)
        return -1;
    char args[1024];
    snprintf(args, sizeof args, "candidates %s --catalog %s/c.h5", cand_args, dir);
    return tu_run_cli(args, out, sizeof out) == 0 ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    return tu_tmpdir_remove(dir);
}

/* the shared CLI runners of testutil.c, on this file's output buffer */
#define stdout_of(...) tu_cli_stdout(out, sizeof out, 0, __VA_ARGS__)
#define expect_fail(want, word, ...) tu_cli_fails(out, sizeof out, want, word, __VA_ARGS__)

static json_t *catalog_json(const char *name)
{
    return tu_json_parse(stdout_of("catalog export %s/%s --format json", dir, name));
}

/* files in the scratch directory whose name contains part */
static int files_with(const char *part)
{
    DIR *d = opendir(dir);
    assert_non_null(d);
    int n = 0;
    for (struct dirent *e = readdir(d); e; e = readdir(d))
        n += strstr(e->d_name, part) != NULL;
    closedir(d);
    return n;
}

static void test_shards_and_merge(void **state)
{
    (void)state;
    json_t *c = catalog_json("c.h5");
    long n_rec = (long)tu_json_num(c, "n_records"), n_min = (long)tu_json_num(c, "n_minima");
    json_decref(c);
    assert_true(n_rec > 2);
    /* two shards, merged: the records of the unsharded run */
    stdout_of("candidates %s --shard 1/2 --catalog %s/s1.h5", cand_args, dir);
    stdout_of("candidates --array 2,2 --hex 4 --gamma 40 --threads 1 --shard 2/2 --progress text "
              "--catalog %s/s2.h5",
              dir);
    json_t *a = catalog_json("s1.h5"), *b = catalog_json("s2.h5");
    assert_int_equal((long)tu_json_num(a, "n_records") + (long)tu_json_num(b, "n_records"), n_rec);
    json_decref(a);
    json_decref(b);
    char *t = stdout_of("catalog merge %s/m.h5 %s/s1.h5 %s/s2.h5", dir, dir, dir);
    assert_non_null(strstr(t, "shards: 2 of 2"));
    c = catalog_json("m.h5");
    assert_int_equal((long)tu_json_num(c, "n_records"), n_rec);
    assert_int_equal((long)tu_json_num(c, "n_minima"), n_min);
    json_decref(c);
    /* one shard only: the merge says the run is incomplete */
    t = stdout_of("catalog merge %s/m1.h5 %s/s1.h5", dir, dir);
    assert_non_null(strstr(t, "shards: 1 of 2"));
    assert_non_null(strstr(t, "incomplete"));
    /* a catalog merged with a copy of itself: every record of the copy is already present */
    expect_fail(2, "twice", "catalog merge %s/mm.h5 %s/c.h5 %s/c.h5", dir, dir, dir);
    char src[300], copy[300];
    snprintf(src, sizeof src, "%s/c.h5", dir);
    snprintf(copy, sizeof copy, "%s/c-copy.h5", dir);
    assert_int_equal(tu_copy_file(src, copy), 0);
    t = stdout_of("catalog merge %s/mm.h5 %s %s", dir, src, copy);
    long added = -1, read = -1, present = -1;
    const char *p = strstr(t, "records (");
    assert_non_null(p);
    assert_int_equal(sscanf(t, "merged %*d catalogs into %*s %ld records (%ld read, %ld already",
                            &added, &read, &present),
                     3);
    assert_int_equal(added, n_rec);
    assert_int_equal(read, 2 * n_rec);
    assert_int_equal(present, n_rec);
    /* a resumed complete run relaxes nothing */
    t = stdout_of("candidates %s --resume --catalog %s/c.h5", cand_args, dir);
    long runs = -1, skipped = -1, now = -1;
    assert_int_equal(sscanf(strstr(t, ": ") + 2, "%ld runs (%ld skipped as done, %ld now)", &runs,
                            &skipped, &now),
                     3);
    assert_int_equal(skipped, runs);
    assert_int_equal(now, 0);
    /* refusals: a file to resume that is not a catalog (exit 2, as any input that is not what
     * it should be), a catalog of other parameters, a bad --eps, an unknown state, shards */
    char junk[300];
    snprintf(junk, sizeof junk, "%s/junk.h5", dir);
    FILE *f = fopen(junk, "w");
    assert_non_null(f);
    fputs("not an HDF5 file\n", f);
    assert_int_equal(fclose(f), 0);
    expect_fail(2, "junk.h5", "candidates %s --resume --catalog %s", cand_args, junk);
    expect_fail(2, "gamma",
                "candidates --array 2,2 --hex 4 --gamma 50 --quiet --resume --catalog "
                "%s/c.h5",
                dir);
    expect_fail(2, "--eps",
                "candidates --array 2,2 --hex 4 --eps -2 --kappa-tilde 0.01 --catalog "
                "%s/x.h5",
                dir);
    expect_fail(2, "nope", "candidates %s --states nope --catalog %s/x.h5", cand_args, dir);
    expect_fail(2, "3/2", "candidates %s --shard 3/2 --catalog %s/x.h5", cand_args, dir);
    expect_fail(2, "x/2", "enumerate --array 2,2 --shard x/2 --catalog %s/x.h5", dir);
    expect_fail(1, "m.h5", "catalog merge %s/no/such/m.h5 %s/c.h5", dir, dir);
    expect_fail(2, "missing.h5", "catalog merge %s/m2.h5 %s/missing.h5", dir, dir);
}

static void test_mixed_parameter_sets(void **state)
{
    (void)state;
    stdout_of(
        "candidates --array 2,2 --hex 4 --gamma 50 --threads 1 --quiet --states ferro,striped "
        "--catalog %s/g50.h5",
        dir);
    json_t *g = catalog_json("g50.h5");
    /* two states, each relaxed by FIRE and L-BFGS */
    assert_int_equal((long)tu_json_num(g, "n_records"), 4);
    long n50 = (long)tu_json_num(g, "n_minima");
    json_decref(g);
    expect_fail(2, "--force", "catalog merge %s/mix.h5 %s/c.h5 %s/g50.h5", dir, dir, dir);
    char *t = stdout_of("catalog merge --force %s/mix.h5 %s/c.h5 %s/g50.h5", dir, dir, dir);
    assert_non_null(strstr(t, "MIXED"));
    json_t *c = catalog_json("c.h5");
    long nc = (long)tu_json_num(c, "n_minima");
    json_decref(c);
    /* records of different sets never share a minimum */
    json_t *m = catalog_json("mix.h5");
    assert_int_equal((long)tu_json_num(m, "n_minima"), nc + n50);
    json_decref(m);
    t = stdout_of("catalog list %s/mix.h5", dir);
    assert_non_null(strstr(t, "parameter set 1"));
    assert_non_null(strstr(t, "parameter set 2"));
}

static void test_list_show_export(void **state)
{
    (void)state;
    json_t *c = catalog_json("c.h5");
    long n_rec = (long)tu_json_num(c, "n_records"), n_min = (long)tu_json_num(c, "n_minima");
    json_decref(c);
    /* CSV: one row per record with --records, one per minimum without */
    char *csv = stdout_of("catalog export %s/c.h5 --records", dir);
    assert_int_equal(tu_csv_rows(csv), (size_t)n_rec);
    for (size_t i = 0; i < (size_t)n_rec; i++)
        assert_close(tu_csv_num(csv, i, "index"), (double)i, 0, 0); /* integer indices, exact */
    char path[300];
    snprintf(path, sizeof path, "%s/minima.csv", dir);
    stdout_of("catalog export %s/c.h5 -o %s", dir, path);
    size_t n = 0;
    unsigned char *b = tu_slurp(path, &n);
    assert_non_null(b);
    char *text = malloc(n + 1);
    assert_non_null(text);
    memcpy(text, b, n);
    text[n] = '\0';
    free(b);
    assert_int_equal(tu_csv_rows(text), (size_t)n_min);
    free(text);
    expect_fail(2, "-o", "catalog export %s/c.h5 -o ''", dir);
    expect_fail(1, "no/such/out.csv", "catalog export %s/c.h5 -o %s/no/such/out.csv", dir, dir);
    assert_int_equal(files_with(".tmp"), 0);

    /* show --record --coords: sx sy z per node (48) and the three strains */
    char *t = stdout_of("catalog show %s/c.h5 0 --record --coords", dir);
    assert_non_null(strstr(t, "record 0"));
    size_t n_nodes = 0, n_strain = 0;
    for (char *line = strtok(t, "\n"); line; line = strtok(NULL, "\n")) {
        double v[3];
        size_t i;
        char tail;
        if (sscanf(line, " %zu: %lf %lf %lf %c", &i, &v[0], &v[1], &v[2], &tail) == 4) {
            assert_int_equal(i, n_nodes);
            n_nodes++;
        } else if (sscanf(line, "strain: %lf %lf %lf %c", &v[0], &v[1], &v[2], &tail) == 3) {
            n_strain++;
        }
    }
    assert_int_equal(n_nodes, 48); /* 3 R^2 */
    assert_int_equal(n_strain, 1);
    expect_fail(2, "empty file name", "catalog show '' 0");
    expect_fail(2, "minimum id", "catalog show %s/c.h5 x", dir);

    /* the failures of a run that cannot converge, listed */
    expect_fail(1, "runs failed", "candidates %s --max-evals 5 --states ferro --catalog %s/f.h5",
                cand_args, dir);
    t = stdout_of("catalog list %s/f.h5 --failures", dir);
    assert_non_null(strstr(t, "max-evaluations"));

    /* catalog --help */
    t = stdout_of("catalog --help");
    assert_non_null(strstr(t, "merge"));
}

/* the model flags shared by the physics commands: refusals naming the flag */
static void test_model_flags(void **state)
{
    (void)state;
    expect_fail(2, "--cell", "relax --cell 1,2,3");
    expect_fail(2, "--sites", "relax --sites '1,2;x'");
    expect_fail(2, "--eps 0", "threshold --hex 4 --eps 0 --gamma 30");
    expect_fail(2, "--kappa-tilde", "relax --hex 4 --eps -0.1 --gamma 30");
    expect_fail(2, "--method", "threshold --hex 4 --method nope");
    /* the relaxation flags of threshold apply to its flat relaxation: same threshold */
    char *t = stdout_of("threshold --hex 4 --quiet --json");
    json_t *a = tu_json_parse(t);
    t = stdout_of("threshold --hex 4 --method lbfgs --tol 1e-10 --quiet --json");
    json_t *b = tu_json_parse(t);
    /* the bisection's bracket is 1e-8 wide (rtol) */
    assert_close(tu_json_num(b, "gamma_c"), tu_json_num(a, "gamma_c"), 1e-7, 0);
    assert_true(tu_json_num(b, "flat_max_grad") < 1e-10);
    json_decref(a);
    json_decref(b);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_shards_and_merge),
        cmocka_unit_test(test_mixed_parameter_sets),
        cmocka_unit_test(test_list_show_export),
        cmocka_unit_test(test_model_flags),
    };
    return cmocka_run_group_tests_name("cov_cli_catalog", tests, setup, teardown);
}
