/* The catalog reader on a file image in memory (pk_cat_open_image, the fuzz harness's way in)
 * against the reader of the same bytes on disk (pk_catalog_open_read), the second method: the
 * same records, minima and coordinates, bit for bit, for a catalog written by `pucker
 * candidates`; the same refusal (code and message) for a damaged table, a text file, an empty
 * file and every truncation of the catalog tried; and no HDF5 object left open by either. */
#include "testutil.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <hdf5.h>

#include "explorer/catalog_internal.h"

static char dir[256];
static char out[1 << 14];

static unsigned char *slurp(const char *path, size_t *size)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        fail_msg("cannot open %s", path);
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    unsigned char *buf = malloc(n > 0 ? (size_t)n : 1);
    assert_non_null(buf);
    if (n > 0 && fread(buf, 1, (size_t)n, f) != (size_t)n)
        fail_msg("short read of %s", path);
    fclose(f);
    *size = (size_t)n;
    return buf;
}

static void spit(const char *path, const unsigned char *buf, size_t size)
{
    FILE *f = fopen(path, "wb");
    if (!f || (size && fwrite(buf, 1, size, f) != size) || fclose(f) != 0)
        fail_msg("cannot write %s", path);
}

static void assert_no_open_hdf5(void)
{
    ssize_t n = H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL);
    if (n != 0)
        fail_msg("%zd HDF5 objects left open", n);
}

/* Both readers on the bytes of path, one after the other: either both refuse with the same code
 * and message (the image is given path as its name), or both read the same numbers of records
 * and minima; returns 1 when they read. */
static int same_verdict(const char *path)
{
    size_t size;
    unsigned char *buf = slurp(path, &size);
    pk_err ef = {0, ""}, em = {0, ""};
    pk_catalog *c = pk_catalog_open_read(path, &ef);
    int read = c != NULL;
    size_t nr = read ? pk_catalog_n_records(c) : 0, nm = read ? pk_catalog_n_minima(c) : 0;
    pk_catalog_destroy(c);
    assert_no_open_hdf5();
    c = pk_cat_open_image(buf, size, path, &em);
    free(buf);
    if (read != (c != NULL))
        fail_msg("%s (%zu bytes): file reader %s (%s), image reader %s (%s)", path, size,
                 read ? "reads" : "refuses", ef.msg, c ? "reads" : "refuses", em.msg);
    if (!read) {
        assert_int_equal(em.code, ef.code);
        assert_string_equal(em.msg, ef.msg);
        assert_true(ef.code != PK_OK && ef.msg[0] != '\0');
    } else {
        assert_int_equal(pk_catalog_n_records(c), nr);
        assert_int_equal(pk_catalog_n_minima(c), nm);
    }
    pk_catalog_destroy(c);
    assert_no_open_hdf5();
    return read;
}

static int setup(void **state)
{
    (void)state;
    if (tu_tmpdir_create(dir, sizeof dir, "catimage") != 0)
        return -1;
    char args[512];
    snprintf(args, sizeof args, "candidates --array 2,2 --hex 4 --gamma 40 --catalog %s/cand.h5",
             dir);
    return tu_run_cli(args, out, sizeof out) == 0 ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    return tu_tmpdir_remove(dir);
}

/* A valid catalog: every record, minimum and stored coordinate equal, bit for bit. */
static void test_same_content(void **state)
{
    (void)state;
    char path[300];
    snprintf(path, sizeof path, "%s/cand.h5", dir);
    size_t size;
    unsigned char *buf = slurp(path, &size);
    pk_err err;
    pk_catalog *cf = pk_catalog_open_read(path, &err);
    if (!cf)
        fail_msg("%s", err.msg);
    pk_catalog *cm = pk_cat_open_image(buf, size, NULL, &err);
    if (!cm)
        fail_msg("%s", err.msg);
    /* the image may be freed at once: HDF5 keeps its own copy */
    memset(buf, 0, size);
    free(buf);
    size_t nr = pk_catalog_n_records(cf);
    assert_true(nr > 0);
    assert_int_equal(pk_catalog_n_records(cm), nr);
    assert_int_equal(pk_catalog_n_minima(cm), pk_catalog_n_minima(cf));
    for (size_t i = 0; i < nr; i++) {
        pk_catalog_entry a, b;
        assert_int_equal(pk_catalog_get_record(cf, i, &a, &err), PK_OK);
        assert_int_equal(pk_catalog_get_record(cm, i, &b, &err), PK_OK);
        assert_string_equal(b.final_pattern, a.final_pattern);
        assert_string_equal(b.start_key, a.start_key);
        assert_int_equal(b.n_dof, a.n_dof);
        assert_int_equal(b.minimum, a.minimum);
        assert_int_equal(b.has_coords, a.has_coords);
        assert_memory_equal(&b.energy, &a.energy, sizeof a.energy);
        assert_memory_equal(&b.gamma, &a.gamma, sizeof a.gamma);
        assert_int_equal(b.n_impurities, a.n_impurities);
        for (size_t q = 0; q < a.n_impurities; q++)
            assert_memory_equal(&b.impurities[q], &a.impurities[q], sizeof a.impurities[q]);
        if (a.has_coords) {
            double *xa = malloc(a.n_dof * sizeof *xa), *xb = malloc(a.n_dof * sizeof *xb);
            assert_non_null(xa);
            assert_non_null(xb);
            assert_int_equal(pk_catalog_read_coords(cf, i, xa, a.n_dof, &err), PK_OK);
            assert_int_equal(pk_catalog_read_coords(cm, i, xb, a.n_dof, &err), PK_OK);
            assert_memory_equal(xb, xa, a.n_dof * sizeof *xa);
            free(xa);
            free(xb);
        }
    }
    for (size_t j = 0; j < pk_catalog_n_minima(cf); j++) {
        pk_catalog_minimum a, b;
        assert_int_equal(pk_catalog_get_minimum(cf, j, &a, &err), PK_OK);
        assert_int_equal(pk_catalog_get_minimum(cm, j, &b, &err), PK_OK);
        assert_int_equal(b.record, a.record);
        assert_int_equal(b.n_reached, a.n_reached);
        assert_memory_equal(&b.energy_per_impurity, &a.energy_per_impurity, sizeof(double));
    }
    /* the image reader is read-only, as the file reader */
    assert_string_equal(pk_catalog_path(cm), "(memory)");
    pk_catalog_destroy(cf);
    pk_catalog_destroy(cm);
    assert_no_open_hdf5();
}

/* Refusals: the same code and message from both readers. */
static void test_same_refusals(void **state)
{
    (void)state;
    char path[300];
    snprintf(path, sizeof path, "%s/text.h5", dir);
    spit(path, (const unsigned char *)"not an HDF5 file\n", 17);
    assert_int_equal(same_verdict(path), 0);
    snprintf(path, sizeof path, "%s/empty.h5", dir);
    spit(path, NULL, 0);
    assert_int_equal(same_verdict(path), 0);
    /* the fuzzer's damaged table (a member placed outside its row), refused by pucker itself */
    const char *data = getenv("PUCKER_TEST_DATA");
    snprintf(path, sizeof path, "%s/hdf5-damaged-table.h5", data && *data ? data : "tests/data");
    assert_int_equal(same_verdict(path), 0);
}

/* Truncations of a valid catalog, every 1/40 of its length and the last bytes: the readers agree
 * on every one (a truncated HDF5 file is refused, whatever the cut). */
static void test_truncations(void **state)
{
    (void)state;
    char path[300], cut[300];
    snprintf(path, sizeof path, "%s/cand.h5", dir);
    snprintf(cut, sizeof cut, "%s/cut.h5", dir);
    size_t size;
    unsigned char *buf = slurp(path, &size);
    assert_int_equal(same_verdict(path), 1);
    for (int q = 1; q <= 41; q++) {
        size_t n = q <= 40 ? size * (size_t)(q - 1) / 40 : size - 1;
        spit(cut, buf, n);
        assert_int_equal(same_verdict(cut), 0);
    }
    free(buf);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_same_content),
        cmocka_unit_test(test_same_refusals),
        cmocka_unit_test(test_truncations),
    };
    return cmocka_run_group_tests_name("catalog_image", tests, setup, teardown);
}
