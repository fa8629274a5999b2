/* Regression inputs from fuzzing the catalog reader: files whose internal HDF5 structures are
 * damaged so that HDF5 1.10.8 itself read out of bounds while parsing them (seen under ASan).
 * - hdf5-damaged-table.h5: a member of the /records type placed outside its row; H5Dread read
 *   past its conversion buffer. pucker now checks member placement first and refuses the file
 *   itself, in this process, in every build.
 * - hdf5-damaged-header.h5: an attribute message of the root group whose dataspace claims 2072
 *   bytes; HDF5 reads past the object header inside H5Aexists_by_name, before pucker can see
 *   anything. The library reads in the calling process (it never forks); the CLI reads such a
 *   file in a child of its own first (src/cli/cli_isolate.c) and exits 2 naming the file. That
 *   case runs through the CLI, and not in sanitizer builds, which read directly so as to see
 *   every defect (there HDF5's over-read would be reported, as it should). */
#include "testutil.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pucker/catalog.h"

#if defined(__SANITIZE_ADDRESS__)
#define SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define SANITIZED 1
#endif
#endif
#ifndef SANITIZED
#define SANITIZED 0
#endif

static void data_path(char *buf, size_t cap, const char *name)
{
    const char *dir = getenv("PUCKER_TEST_DATA");
    snprintf(buf, cap, "%s/%s", dir && *dir ? dir : "tests/data", name);
}

static void test_damaged_table(void **state)
{
    (void)state;
    char path[256];
    data_path(path, sizeof path, "hdf5-damaged-table.h5");
    pk_err err = {0, ""};
    pk_catalog *c = pk_catalog_open_read(path, &err);
    if (c)
        fail_msg("%s was accepted", path);
    assert_int_equal(err.code, PK_EFORMAT);
    if (!strstr(err.msg, "hdf5-damaged-table.h5") || !strstr(err.msg, "outside its row"))
        fail_msg("message: %s", err.msg);
}

static void test_damaged_header_cli(void **state)
{
    (void)state;
    if (SANITIZED)
        skip(); /* HDF5's own over-read: see the file comment */
    char path[256], args[320], out[4096];
    data_path(path, sizeof path, "hdf5-damaged-header.h5");
    snprintf(args, sizeof args, "catalog list '%s'", path);
    int st = tu_run_cli(args, out, sizeof out);
    if (st != 2 || !strstr(out, "hdf5-damaged-header.h5") || !strstr(out, "error"))
        fail_msg("pucker %s: exit %d (want 2): %s", args, st, out);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_damaged_table),
                                       cmocka_unit_test(test_damaged_header_cli)};
    return cmocka_run_group_tests_name("hostile_hdf5", tests, NULL, NULL);
}
