/* The numeric /run attributes of a catalog are HDF5 scalars (docs/catalog.md), and catalogs of
 * the older layout (1-element arrays, as the committed ones under catalog/ are) stay readable:
 * a catalog written by `pucker candidates` is checked attribute by attribute with the HDF5 API,
 * then rewritten here into the old layout with H5LT (which stores 1-element arrays), and both
 * read back through the library and the CLI with the same parameters. The expected values are
 * the ones the command line asked for and pk_catalog_params_default's documented defaults. */
#include "testutil.h"

#include <hdf5.h>
#include <hdf5_hl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "pucker/catalog.h"

static char dir[64];

/* the one-valued numeric /run attributes, in the order of docs/catalog.md */
static const char *const one_valued[] = {
    "eps", "k",    "kappa_tilde", "gamma",      "grad_tol",        "max_evals",
    "dz",  "seed", "dedup_rtol",  "dedup_atol", "mixed_parameters"};
enum { N_ONE = sizeof one_valued / sizeof one_valued[0] };

/* The dataspace class of /run/name (H5S_SCALAR or H5S_SIMPLE) and its number of elements. */
static H5S_class_t space_of(hid_t f, const char *name, hssize_t *n)
{
    hid_t a = H5Aopen_by_name(f, "/run", name, H5P_DEFAULT, H5P_DEFAULT);
    if (a < 0)
        fail_msg("/run/%s is missing", name);
    hid_t sp = H5Aget_space(a);
    H5S_class_t c = H5Sget_simple_extent_type(sp);
    *n = H5Sget_simple_extent_npoints(sp);
    H5Sclose(sp);
    H5Aclose(a);
    return c;
}

static pk_catalog_params read_params(const char *path)
{
    pk_err err = {0, ""};
    pk_catalog *c = pk_catalog_open_read(path, &err);
    if (!c)
        fail_msg("%s: %s", path, err.msg);
    pk_catalog_params p = *pk_catalog_get_params(c);
    pk_catalog_destroy(c);
    return p;
}

/* The parameters the run asked for: --gamma 40 on the triangular (2,2) array, defaults else
 * (include/pucker/catalog.h: grad_tol 1e-9, max_evals 1000000, dz 0.1, seed 1, dedup 1e-8 and
 * 1e-12; eps 0.1 and k 1 are the CLI's defaults, docs/cli.md). */
static void check_params(const pk_catalog_params *p)
{
    assert_int_equal(p->array_n, 2);
    assert_int_equal(p->array_m, 2);
    assert_true(p->eps == 0.1);
    assert_true(p->k == 1.0);
    assert_true(p->gamma == 40.0);
    assert_true(p->kappa_tilde > 0.0);
    assert_true(p->grad_tol == 1e-9);
    assert_int_equal(p->max_evals, 1000000);
    assert_true(p->dz == 0.1);
    assert_int_equal(p->seed, 1);
    assert_true(p->dedup_rtol == 1e-8);
    assert_true(p->dedup_atol == 1e-12);
}

static void test_scalars_and_old_layout(void **state)
{
    (void)state;
    char cat[300], args[1024], out[1 << 14];
    snprintf(cat, sizeof cat, "%s/c.h5", dir);
    snprintf(args, sizeof args,
             "candidates --array 2,2 --hex 4 --gamma 40 --states ferro --quiet --catalog %s", cat);
    if (tu_run_cli(args, out, sizeof out) != 0)
        fail_msg("'%s' failed: %s", args, out);

    /* -- the new layout: scalars; array and shard keep their two elements -- */
    hid_t f = H5Fopen(cat, H5F_ACC_RDONLY, H5P_DEFAULT);
    assert_true(f >= 0);
    hssize_t n;
    for (size_t i = 0; i < N_ONE; i++) {
        if (space_of(f, one_valued[i], &n) != H5S_SCALAR)
            fail_msg("/run/%s is not a scalar", one_valued[i]);
        assert_int_equal(n, 1);
    }
    assert_int_equal(space_of(f, "array", &n), H5S_SIMPLE);
    assert_int_equal(n, 2);
    H5Fclose(f);
    pk_catalog_params p_new = read_params(cat);
    check_params(&p_new);

    /* -- the old layout, written as H5LT does (1-element arrays, same types) -- */
    f = H5Fopen(cat, H5F_ACC_RDWR, H5P_DEFAULT);
    assert_true(f >= 0);
    const double dv[] = {p_new.eps, p_new.k, p_new.kappa_tilde, p_new.gamma,     p_new.grad_tol, 0,
                         p_new.dz,  0,       p_new.dedup_rtol,  p_new.dedup_atol};
    for (size_t i = 0; i < N_ONE; i++) {
        const char *name = one_valued[i];
        assert_true(H5Adelete_by_name(f, "/run", name, H5P_DEFAULT) >= 0);
        herr_t r;
        if (strcmp(name, "max_evals") == 0) {
            long long v = p_new.max_evals;
            r = H5LTset_attribute_long_long(f, "/run", name, &v, 1);
        } else if (strcmp(name, "seed") == 0) {
            unsigned long v = p_new.seed;
            r = H5LTset_attribute_ulong(f, "/run", name, &v, 1);
        } else if (strcmp(name, "mixed_parameters") == 0) {
            int v = 0;
            r = H5LTset_attribute_int(f, "/run", name, &v, 1);
        } else {
            r = H5LTset_attribute_double(f, "/run", name, &dv[i], 1);
        }
        assert_true(r >= 0);
        assert_int_equal(space_of(f, name, &n), H5S_SIMPLE);
        assert_int_equal(n, 1);
    }
    H5Fclose(f);
    pk_catalog_params p_old = read_params(cat);
    check_params(&p_old);
    assert_true(p_old.kappa_tilde == p_new.kappa_tilde);
    /* the CLI reads it too, and a resumed run accepts its parameters as the same */
    snprintf(args, sizeof args, "catalog list %s", cat);
    if (tu_run_cli(args, out, sizeof out) != 0)
        fail_msg("'%s' on the old layout failed: %s", args, out);
    snprintf(args, sizeof args,
             "candidates --array 2,2 --hex 4 --gamma 40 --states ferro --quiet --resume "
             "--catalog %s",
             cat);
    if (tu_run_cli(args, out, sizeof out) != 0)
        fail_msg("'%s' on the old layout failed: %s", args, out);
    unlink(cat);
}

/* A committed catalog (written before the change, 1-element arrays) reads without rewriting. */
static void test_committed_catalog(void **state)
{
    (void)state;
    const char *path = "catalog/tri_2_2_g23_cand.h5";
    hid_t f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
    assert_true(f >= 0);
    hssize_t n;
    assert_int_equal(space_of(f, "gamma", &n), H5S_SIMPLE);
    assert_int_equal(n, 1);
    double g;
    assert_true(H5LTget_attribute_double(f, "/run", "gamma", &g) >= 0);
    H5Fclose(f);
    pk_catalog_params p = read_params(path);
    assert_true(p.gamma == g);
    assert_int_equal(p.array_n, 2);
    assert_int_equal(p.array_m, 2);
}

static int setup(void **state)
{
    (void)state;
    return tu_tmpdir_create(dir, sizeof dir, "runattrs");
}

static int teardown(void **state)
{
    (void)state;
    return tu_tmpdir_remove(dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_scalars_and_old_layout),
        cmocka_unit_test(test_committed_catalog),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
