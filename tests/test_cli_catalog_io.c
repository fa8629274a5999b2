/* `pucker catalog show --coords`, `catalog export -o` and `catalog list --failures` through the
 * CLI, checked against the library's reader of the same catalog (the second method):
 * - the coordinates printed with %.17g read back to the very doubles pk_catalog_read_coords
 *   gives (17 significant digits round-trip a double exactly), node by node, and the strain;
 * - export -o writes the file (CSV parsed by fields: one row per minimum, ids those of the
 *   library) by a temporary and a rename; a directory that does not exist is exit 1 naming the
 *   file, and nothing is left beside it;
 * - list --failures lists exactly the records whose status is not ok (none here, all of them in
 *   a catalog of runs limited to 5 evaluations), by record number;
 * - a file name that is not UTF-8 (Latin-1 e-acute, byte 0xE9) still gives valid JSON, the byte
 *   written as '?' (documented in src/cli/json_out.c). */
#include "testutil.h"

#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static char out[1 << 20];
static char dir[256];
static char cat[300], failcat[300];

static int setup(void **state)
{
    (void)state;
    if (tu_tmpdir_create(dir, sizeof dir, "clicatio") != 0)
        return -1;
    char args[600];
    snprintf(cat, sizeof cat, "%s/c.h5", dir);
    snprintf(failcat, sizeof failcat, "%s/f.h5", dir);
    snprintf(args, sizeof args, "candidates --array 2,2 --hex 4 --gamma 40 --quiet --catalog %s",
             cat);
    if (tu_run_cli(args, out, sizeof out) != 0)
        return -1;
    snprintf(args, sizeof args,
             "candidates --array 2,2 --hex 4 --gamma 40 --max-evals 5 --quiet --catalog %s",
             failcat);
    return tu_run_cli(args, out, sizeof out) == 1 ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    return tu_tmpdir_remove(dir);
}

static void test_show_coords(void **state)
{
    (void)state;
    pk_err err;
    pk_catalog *c = pk_catalog_open_read(cat, &err);
    if (!c)
        fail_msg("%s", err.msg);
    /* the first record of minimum 0: the one whose coordinates are stored */
    pk_catalog_minimum mn;
    assert_int_equal(pk_catalog_get_minimum(c, 0, &mn, &err), PK_OK);
    const size_t rec = mn.record;
    pk_catalog_entry e;
    assert_int_equal(pk_catalog_get_record(c, rec, &e, &err), PK_OK);
    assert_true(e.has_coords);
    double *x = malloc(e.n_dof * sizeof *x);
    assert_non_null(x);
    assert_int_equal(pk_catalog_read_coords(c, rec, x, e.n_dof, &err), PK_OK);
    size_t n_nodes = e.n_nodes;
    pk_catalog_destroy(c);

    char args[400];
    snprintf(args, sizeof args, "catalog show %s %zu --record --coords", cat, rec);
    assert_int_equal(tu_run_cli_stdout(args, out, sizeof out), 0);
    size_t seen = 0;
    int strain = 0, in_coords = 0;
    for (char *line = strtok(out, "\n"); line; line = strtok(NULL, "\n")) {
        if (strstr(line, "coordinates (node: sx sy z)")) {
            in_coords = 1;
            continue;
        }
        if (!in_coords)
            continue;
        size_t n;
        double v[3];
        if (sscanf(line, " %zu: %lf %lf %lf", &n, &v[0], &v[1], &v[2]) == 4) {
            assert_true(n < n_nodes);
            for (int q = 0; q < 3; q++)
                assert_memory_equal(&v[q], &x[3 * n + (size_t)q], sizeof(double));
            seen++;
        } else if (sscanf(line, " strain: %lf %lf %lf", &v[0], &v[1], &v[2]) == 3) {
            for (int q = 0; q < 3; q++)
                assert_memory_equal(&v[q], &x[3 * n_nodes + (size_t)q], sizeof(double));
            strain = 1;
        }
    }
    assert_int_equal(seen, n_nodes);
    assert_true(strain);
    free(x);
}

/* Files in dir whose name starts with prefix. */
static int count_prefixed(const char *d, const char *prefix)
{
    DIR *dp = opendir(d);
    if (!dp)
        return 0;
    int n = 0;
    for (struct dirent *de; (de = readdir(dp));)
        n += strncmp(de->d_name, prefix, strlen(prefix)) == 0;
    closedir(dp);
    return n;
}

static void test_export_to_file(void **state)
{
    (void)state;
    pk_err err;
    pk_catalog *c = pk_catalog_open_read(cat, &err);
    if (!c)
        fail_msg("%s", err.msg);
    size_t n_min = pk_catalog_n_minima(c);
    pk_catalog_destroy(c);
    assert_true(n_min > 0);

    char args[1024], path[400];
    snprintf(path, sizeof path, "%s/minima.csv", dir);
    snprintf(args, sizeof args, "catalog export %s -o %s", cat, path);
    assert_int_equal(tu_run_cli(args, out, sizeof out), 0);
    FILE *f = fopen(path, "r");
    assert_non_null(f);
    size_t len = fread(out, 1, sizeof out - 1, f);
    out[len] = '\0';
    fclose(f);
    assert_int_equal(tu_csv_rows(out), n_min);
    int *seen = calloc(n_min, sizeof *seen);
    assert_non_null(seen);
    for (size_t r = 0; r < n_min; r++) {
        double id = tu_csv_num(out, r, "id");
        assert_true(id >= 0 && id < (double)n_min && !seen[(size_t)id]);
        seen[(size_t)id] = 1;
    }
    free(seen);
    /* only the file itself: no temporary left */
    assert_int_equal(count_prefixed(dir, "minima.csv"), 1);

    snprintf(args, sizeof args, "catalog export %s -o %s/nodir/m.csv", cat, dir);
    assert_int_equal(tu_run_cli(args, out, sizeof out), 1);
    assert_non_null(strstr(out, "pucker catalog: error: "));
    assert_non_null(strstr(out, "m.csv"));
}

/* The record numbers of `catalog list --failures`, checked against the library's statuses. */
static void check_failures(const char *path)
{
    pk_err err;
    pk_catalog *c = pk_catalog_open_read(path, &err);
    if (!c)
        fail_msg("%s", err.msg);
    size_t nr = pk_catalog_n_records(c);
    int *listed = calloc(nr + 1, sizeof *listed);
    assert_non_null(listed);
    char args[400];
    snprintf(args, sizeof args, "catalog list %s --failures", path);
    assert_int_equal(tu_run_cli_stdout(args, out, sizeof out), 0);
    int in_table = 0;
    for (char *line = strtok(out, "\n"); line; line = strtok(NULL, "\n")) {
        char w1[16], w2[16];
        if (sscanf(line, "%15s %15s", w1, w2) == 2 && strcmp(w1, "record") == 0 &&
            strcmp(w2, "method") == 0) {
            in_table = 1;
            continue;
        }
        size_t i;
        char method[16], status[32];
        if (in_table && sscanf(line, " %zu %15s %31s", &i, method, status) == 3) {
            assert_true(i < nr);
            pk_catalog_entry e;
            assert_int_equal(pk_catalog_get_record(c, i, &e, &err), PK_OK);
            assert_string_equal(method, pk_method_name(e.method));
            assert_string_equal(status, pk_rec_status_name(e.status));
            listed[i]++;
        }
    }
    for (size_t i = 0; i < nr; i++) {
        pk_catalog_entry e;
        assert_int_equal(pk_catalog_get_record(c, i, &e, &err), PK_OK);
        assert_int_equal(listed[i], e.status != PK_REC_OK);
    }
    free(listed);
    pk_catalog_destroy(c);
}

static void test_list_failures(void **state)
{
    (void)state;
    check_failures(cat);
    check_failures(failcat);
}

static void test_non_utf8_name(void **state)
{
    (void)state;
    char latin[400], args[1024];
    snprintf(latin, sizeof latin, "%s/caf\xe9.h5", dir);
    snprintf(args, sizeof args, "cp %s '%s'", cat, latin);
    assert_int_equal(system(args), 0);
    snprintf(args, sizeof args, "catalog export '%s' --format json", latin);
    assert_int_equal(tu_run_cli_stdout(args, out, sizeof out), 0);
    json_t *o = tu_json_parse(out);
    const char *file = json_string_value(json_object_get(o, "file"));
    assert_non_null(file);
    char want[400];
    snprintf(want, sizeof want, "%s/caf?.h5", dir);
    assert_string_equal(file, want);
    json_decref(o);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_show_coords),
        cmocka_unit_test(test_export_to_file),
        cmocka_unit_test(test_list_failures),
        cmocka_unit_test(test_non_utf8_name),
    };
    return cmocka_run_group_tests_name("cli_catalog_io", tests, setup, teardown);
}
