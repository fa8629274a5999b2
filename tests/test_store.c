/* State files (store.h, docs/state-file.md): every numeric attribute is an HDF5 scalar, as the
 * schema table says (h5py then reads f.attrs["energy"] as a number, not a 1-element array); the
 * values are the ones given; files of earlier versions, which wrote 1-element arrays, still load.
 * The file is inspected with HDF5 itself, not through pucker's reader. */
#include <hdf5.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "testutil.h"

typedef struct {
    const char *obj, *name;
    int is_int;
    double want; /* the value written (integers exactly representable) */
} num_attr;

static pk_model *small_model(void)
{
    pk_impurities imp = {PK_IMP_SINGLE, 0, 0, 0, NULL};
    return tu_model(PK_LATTICE_TRI, pk_cell_hex(4), imp, 0.1, 1.0, 0.02);
}

static pk_state_info sample_info(void)
{
    pk_state_info info = pk_state_info_default();
    info.gamma = 17.3205080756887729;
    info.omega0 = PK_OMEGA0_EXACT;
    info.energy.total = 0.375;
    info.energy.stretch = 0.125;
    info.energy.bend = 0.25;
    info.max_grad = 3.5e-11;
    info.converged = 1;
    snprintf(info.method, sizeof info.method, "lbfgs");
    return info;
}

static void save_sample(const char *path)
{
    pk_model *m = small_model();
    double *x = tu_perturbed_state(m, 0.05, 0.01, 7);
    pk_state_info info = sample_info();
    pk_err err;
    if (pk_state_save(path, m, x, &info, &err) != PK_OK)
        fail_msg("pk_state_save: %s", err.msg);
    free(x);
    pk_model_destroy(m);
}

/* the attributes the schema (docs/state-file.md) gives as numbers, with sample_info's values */
static const num_attr numeric[] = {
    {"/", "schema_version", 1, PK_STATE_SCHEMA},
    {"/model", "eps", 0, 0.1},
    {"/model", "k", 0, 1.0},
    {"/model", "kappa_tilde", 0, 0.02},
    {"/model", "gamma", 0, 17.3205080756887729},
    {"/state", "energy", 0, 0.375},
    {"/state", "e_stretch", 0, 0.125},
    {"/state", "e_bend", 0, 0.25},
    {"/state", "max_grad", 0, 3.5e-11},
    {"/state", "converged", 1, 1},
};

static void test_numeric_attributes_are_scalars(void **state)
{
    (void)state;
    char path[] = "/tmp/pucker-test-store-XXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    close(fd);
    save_sample(path);
    hid_t f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
    assert_true(f >= 0);
    for (size_t i = 0; i < sizeof numeric / sizeof numeric[0]; i++) {
        const num_attr *a = &numeric[i];
        hid_t at = H5Aopen_by_name(f, a->obj, a->name, H5P_DEFAULT, H5P_DEFAULT);
        if (at < 0)
            fail_msg("%s attribute %s missing", a->obj, a->name);
        hid_t sp = H5Aget_space(at), ty = H5Aget_type(at);
        H5S_class_t cls = H5Sget_simple_extent_type(sp);
        if (cls != H5S_SCALAR)
            fail_msg("%s attribute %s: dataspace class %d, want H5S_SCALAR (%d): %d dims", a->obj,
                     a->name, (int)cls, (int)H5S_SCALAR, H5Sget_simple_extent_ndims(sp));
        assert_int_equal(H5Tget_class(ty), a->is_int ? H5T_INTEGER : H5T_FLOAT);
        double v = 0.0;
        assert_true(H5Aread(at, H5T_NATIVE_DOUBLE, &v) >= 0);
        /* written and read as doubles (or small integers): the same bits */
        assert_close(v, a->want, 0.0, 0.0);
        H5Tclose(ty);
        H5Sclose(sp);
        H5Aclose(at);
    }
    H5Fclose(f);
    unlink(path);
}

/* Replace attribute obj/name by a 1-element array of the same value, as pucker <= 0.1 wrote it. */
static void rewrite_as_array(hid_t f, const char *obj, const char *name, int is_int)
{
    double v;
    hid_t at = H5Aopen_by_name(f, obj, name, H5P_DEFAULT, H5P_DEFAULT);
    assert_true(at >= 0);
    assert_true(H5Aread(at, H5T_NATIVE_DOUBLE, &v) >= 0);
    H5Aclose(at);
    assert_true(H5Adelete_by_name(f, obj, name, H5P_DEFAULT) >= 0);
    hsize_t one = 1;
    hid_t sp = H5Screate_simple(1, &one, NULL);
    at = H5Acreate_by_name(f, obj, name, is_int ? H5T_STD_I32LE : H5T_IEEE_F64LE, sp, H5P_DEFAULT,
                           H5P_DEFAULT, H5P_DEFAULT);
    assert_true(at >= 0);
    assert_true(H5Awrite(at, H5T_NATIVE_DOUBLE, &v) >= 0);
    H5Aclose(at);
    H5Sclose(sp);
}

static void test_files_with_array_attributes_still_load(void **state)
{
    (void)state;
    char path[] = "/tmp/pucker-test-store-XXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    close(fd);
    save_sample(path);
    hid_t f = H5Fopen(path, H5F_ACC_RDWR, H5P_DEFAULT);
    assert_true(f >= 0);
    for (size_t i = 0; i < sizeof numeric / sizeof numeric[0]; i++)
        rewrite_as_array(f, numeric[i].obj, numeric[i].name, numeric[i].is_int);
    H5Fclose(f);

    pk_model *m = NULL;
    double *x = NULL;
    pk_state_info info;
    pk_err err;
    if (pk_state_load(path, &m, &x, &info, &err) != PK_OK)
        fail_msg("pk_state_load of a file with array attributes: %s", err.msg);
    pk_state_info want = sample_info();
    pk_params p = pk_model_params(m);
    assert_close(p.eps, 0.1, 0.0, 0.0);
    assert_close(p.kappa_tilde, 0.02, 0.0, 0.0);
    assert_close(info.gamma, want.gamma, 0.0, 0.0);
    assert_close(info.energy.total, want.energy.total, 0.0, 0.0);
    assert_close(info.energy.bend, want.energy.bend, 0.0, 0.0);
    assert_close(info.max_grad, want.max_grad, 0.0, 0.0);
    assert_int_equal(info.converged, 1);
    assert_int_equal(info.omega0, PK_OMEGA0_EXACT);
    assert_string_equal(info.method, "lbfgs");
    free(x);
    pk_model_destroy(m);
    unlink(path);
}

/* The scalar file reads back through pucker to the values written. */
static void test_round_trip(void **state)
{
    (void)state;
    char path[] = "/tmp/pucker-test-store-XXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    close(fd);
    save_sample(path);
    pk_model *m = NULL;
    double *x = NULL;
    pk_state_info info;
    pk_err err;
    assert_int_equal(pk_state_load(path, &m, &x, &info, &err), PK_OK);
    pk_state_info want = sample_info();
    assert_close(info.gamma, want.gamma, 0.0, 0.0);
    assert_close(info.energy.stretch, want.energy.stretch, 0.0, 0.0);
    assert_close(info.max_grad, want.max_grad, 0.0, 0.0);
    assert_int_equal(info.converged, 1);
    pk_model *m0 = small_model();
    double *x0 = tu_perturbed_state(m0, 0.05, 0.01, 7);
    assert_int_equal(pk_model_n_dof(m), pk_model_n_dof(m0));
    /* coordinates are stored as doubles: bit for bit */
    assert_memory_equal(x, x0, pk_model_n_dof(m0) * sizeof *x0);
    free(x0);
    pk_model_destroy(m0);
    free(x);
    pk_model_destroy(m);
    unlink(path);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_numeric_attributes_are_scalars),
        cmocka_unit_test(test_files_with_array_attributes_still_load),
        cmocka_unit_test(test_round_trip),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
