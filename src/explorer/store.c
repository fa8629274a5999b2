/* HDF5 state files (docs/state-file.md). With the catalog files the only module that calls HDF5
 * (shared routines in h5_internal.h): HDF5's error printing is quiet during each call and its
 * failures become pucker error codes with the system's reason. Files are written under a unique
 * temporary name, synced and renamed, so an existing file is replaced whole or not at all. */
#include "pucker/store.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "explorer/h5_internal.h"
#include "pucker/version.h"

pk_state_info pk_state_info_default(void)
{
    pk_state_info i;
    memset(&i, 0, sizeof i);
    i.omega0 = PK_OMEGA0_LINEAR;
    snprintf(i.method, sizeof i.method, "none");
    return i;
}

/* -- writing -- */

/* A numeric attribute as an HDF5 scalar (docs/state-file.md: h5py reads it as a number). The
 * H5LTset_attribute_* calls write 1-element arrays instead; the reader accepts both. file_type
 * is the type stored (H5T_IEEE_F64LE, H5T_STD_I32LE), value is in mem_type. Returns 1 or 0. */
static int set_scalar_attr(hid_t f, const char *obj, const char *name, hid_t file_type,
                           hid_t mem_type, const void *value)
{
    hid_t sp = H5Screate(H5S_SCALAR);
    if (sp < 0)
        return 0;
    hid_t a = H5Acreate_by_name(f, obj, name, file_type, sp, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    int ok = a >= 0 && H5Awrite(a, mem_type, value) >= 0;
    if (a >= 0)
        ok &= H5Aclose(a) >= 0;
    H5Sclose(sp);
    return ok;
}

static int set_double(hid_t f, const char *obj, const char *name, double v)
{
    return set_scalar_attr(f, obj, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &v);
}

static int set_int(hid_t f, const char *obj, const char *name, int v)
{
    return set_scalar_attr(f, obj, name, H5T_STD_I32LE, H5T_NATIVE_INT, &v);
}

/* 1 when every part was written, 0 when an HDF5 call failed, -1 out of memory */
static int write_all(hid_t f, const pk_model *m, const double *x, const pk_state_info *info)
{
    const pk_mesh *mesh = pk_model_mesh(m);
    size_t nn = pk_model_n_nodes(m), nb = pk_mesh_n_bonds(mesh), ni = pk_model_n_impurities(m);
    pk_params p = pk_model_params(m);
    pk_cell c = pk_mesh_cell(mesh);
    const pk_impurities *imp = pk_model_impurities(m);
    int ok = 1;
    ok &= H5LTset_attribute_string(f, "/", "format", PK_STATE_FORMAT) >= 0;
    ok &= set_int(f, "/", "schema_version", PK_STATE_SCHEMA);
    ok &= H5LTset_attribute_string(f, "/", "pucker_version", PUCKER_VERSION) >= 0;

    hid_t g = H5Gcreate2(f, "/model", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    ok &= g >= 0;
    H5Gclose(g);
    ok &= H5LTset_attribute_string(f, "/model", "lattice",
                                   pk_lattice_name(pk_mesh_lattice(mesh))) >= 0;
    ok &= set_double(f, "/model", "eps", p.eps);
    ok &= set_double(f, "/model", "k", p.k);
    ok &= set_double(f, "/model", "kappa_tilde", p.kappa_tilde);
    ok &= set_double(f, "/model", "gamma", info->gamma);
    ok &= H5LTset_attribute_string(f, "/model", "omega0_convention",
                                   pk_omega0_name(info->omega0)) >= 0;
    ok &= H5LTset_attribute_string(f, "/model", "impurity_kind", pk_imp_kind_name(imp->kind)) >= 0;
    long long cell[4] = {c.a11, c.a12, c.a21, c.a22};
    hsize_t d4[1] = {4}, d2[1] = {2};
    ok &= H5LTmake_dataset(f, "/model/cell", 1, d4, H5T_NATIVE_LLONG, cell) >= 0;
    long long arr[2] = {imp->n, imp->m};
    ok &= H5LTmake_dataset(f, "/model/array", 1, d2, H5T_NATIVE_LLONG, arr) >= 0;
    long long *buf = malloc((2 * (ni > nb ? ni : nb) + 2) * sizeof *buf);
    double *dbuf = malloc((3 * nn + nb + 3) * sizeof *dbuf);
    if (!buf || !dbuf) {
        free(buf);
        free(dbuf);
        return -1;
    }
    if (imp->kind == PK_IMP_SITES) {
        for (size_t q = 0; q < 2 * imp->n_sites; q++)
            buf[q] = imp->sites[q];
        hsize_t ds[2] = {imp->n_sites, 2};
        ok &= H5LTmake_dataset(f, "/model/sites", 2, ds, H5T_NATIVE_LLONG, buf) >= 0;
    }
    for (size_t q = 0; q < ni; q++)
        buf[q] = (long long)pk_model_impurity_node(m, q);
    hsize_t dn[1] = {ni};
    ok &= H5LTmake_dataset(f, "/model/impurity_nodes", 1, dn, H5T_NATIVE_LLONG, buf) >= 0;

    g = H5Gcreate2(f, "/mesh", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    ok &= g >= 0;
    H5Gclose(g);
    for (size_t b = 0; b < nb; b++) {
        pk_bond bd = pk_mesh_bond(mesh, b);
        buf[2 * b] = (long long)bd.i;
        buf[2 * b + 1] = (long long)bd.j;
        dbuf[b] = pk_model_rest_length(m, b);
    }
    hsize_t db[2] = {nb, 2}, db1[1] = {nb};
    ok &= H5LTmake_dataset(f, "/mesh/bonds", 2, db, H5T_NATIVE_LLONG, buf) >= 0;
    ok &= H5LTmake_dataset_double(f, "/mesh/rest_length", 1, db1, dbuf) >= 0;

    g = H5Gcreate2(f, "/state", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    ok &= g >= 0;
    H5Gclose(g);
    hsize_t dx[2] = {nn, 3}, ds3[1] = {3};
    ok &= H5LTmake_dataset_double(f, "/state/scaled", 2, dx, x) >= 0;
    ok &= H5LTmake_dataset_double(f, "/state/strain", 1, ds3, &x[3 * nn]) >= 0;
    for (size_t n = 0; n < nn; n++)
        pk_model_node_cartesian(m, x, n, &dbuf[3 * n]);
    ok &= H5LTmake_dataset_double(f, "/state/positions", 2, dx, dbuf) >= 0;
    ok &= set_double(f, "/state", "energy", info->energy.total);
    ok &= set_double(f, "/state", "e_stretch", info->energy.stretch);
    ok &= set_double(f, "/state", "e_bend", info->energy.bend);
    ok &= set_double(f, "/state", "max_grad", info->max_grad);
    ok &= H5LTset_attribute_string(f, "/state", "method", info->method) >= 0;
    ok &= set_int(f, "/state", "converged", info->converged);
    free(buf);
    free(dbuf);
    return ok;
}

int pk_state_save(const char *path, const pk_model *m, const double *x, const pk_state_info *info,
                  pk_err *err)
{
    if (!path || !*path)
        return pk_err_set(err, PK_EINVAL, "no state file name given");
    size_t len = strlen(path);
    char *tmp = malloc(len + 32);
    if (!tmp)
        return pk_err_set(err, PK_ENOMEM, "out of memory");
    /* a unique temporary beside the target (same file system, so the rename is atomic) */
    snprintf(tmp, len + 32, "%s.tmp-XXXXXX", path);
    int fd = mkstemp(tmp);
    if (fd < 0) {
        int e = errno;
        pk_err_set(err, PK_EIO, "cannot create a temporary file beside '%s': %s", path,
                   strerror(e));
        free(tmp);
        return PK_EIO;
    }
    close(fd);
    pk_h5_quiet_state q = pk_h5_quiet_begin();
    char detail[160] = "";
    int rc = PK_OK;
    /* built in memory, written by pucker's own calls (h5_internal.h: HDF5 1.10 cannot survive a
     * failed write while closing a file) */
    hid_t fapl = pk_h5_memory_fapl(-1, 0);
    hid_t f = fapl >= 0 ? H5Fcreate(tmp, H5F_ACC_TRUNC, H5P_DEFAULT, fapl) : -1;
    if (fapl >= 0)
        H5Pclose(fapl);
    if (f < 0) {
        rc = pk_err_set(err, PK_EIO, "cannot create '%s': %s", tmp,
                        pk_h5_error_detail(detail, sizeof detail));
        goto done;
    }
    int wrote = write_all(f, m, x, info); /* 1, 0 (an HDF5 call failed) or -1 (out of memory) */
    int ok = wrote > 0 && H5Fflush(f, H5F_SCOPE_LOCAL) >= 0;
    if (!ok)
        pk_h5_error_detail(detail, sizeof detail);
    /* the image is synced before it replaces the old file: a power cut leaves one or the other */
    else {
        int wi = pk_h5_write_image(f, tmp, 1, detail, sizeof detail);
        ok = wi == 0;
        wrote = wi == -2 ? -1 : wrote;
    }
    H5Fclose(f);
    if (wrote < 0) {
        rc = pk_err_set(err, PK_ENOMEM, "out of memory writing the state file '%s'", path);
        goto done;
    }
    if (!ok) {
        rc = pk_err_set(err, PK_EIO, "cannot write '%s': %s (disk full or file size limit?)", path,
                        detail[0] ? detail : "unknown HDF5 error");
        goto done;
    }
    if (rename(tmp, path) != 0) {
        int e = errno;
        rc = pk_err_set(err, PK_EIO, "cannot rename the new state file into '%s': %s", path,
                        strerror(e));
        goto done;
    }
    pk_sync_dir_of(path);
done:
    if (rc != PK_OK)
        unlink(tmp);
    H5Eclear2(H5E_DEFAULT);
    pk_h5_quiet_end(q);
    free(tmp);
    return rc;
}

/* -- reading -- */

static int state_load(const char *path, pk_model **model, double **x, pk_state_info *info,
                      pk_err *err)
{
    *model = NULL;
    *x = NULL;
    *info = pk_state_info_default();
    struct stat st;
    if (access(path, R_OK) != 0 || stat(path, &st) != 0)
        return pk_err_set(err, PK_EIO, "cannot read '%s': %s", path, strerror(errno));
    if (S_ISDIR(st.st_mode))
        return pk_err_set(err, PK_EIO, "'%s' is a directory", path);
    if (H5Fis_hdf5(path) <= 0)
        return pk_err_set(err, PK_EFORMAT, "'%s' is not an HDF5 file (or is truncated)", path);
    hid_t f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
    if (f < 0)
        return pk_err_set(err, PK_EFORMAT, "'%s': HDF5 cannot open it (truncated?)", path);
    int rc = PK_OK;
    char s[64];
    int schema = 0;
    pk_model *m = NULL;
    double *xs = NULL;
    if (!pk_h5_path_exists(f, "/model") || !pk_h5_path_exists(f, "/state") ||
        pk_h5_read_string_attr(f, "/", "format", s, sizeof s) != 0 ||
        strcmp(s, PK_STATE_FORMAT) != 0) {
        rc = pk_err_set(err, PK_EFORMAT, "'%s' is not a pucker state file (no format=%s)", path,
                        PK_STATE_FORMAT);
        goto done;
    }
    if (pk_h5_read_num_attr(f, "/", "schema_version", H5T_INTEGER, H5T_NATIVE_INT, &schema, 1) <
            0 ||
        schema != PK_STATE_SCHEMA) {
        rc = pk_err_set(err, PK_EFORMAT, "'%s' has state schema %d; this pucker reads %d", path,
                        schema, PK_STATE_SCHEMA);
        goto done;
    }
    pk_lattice_kind kind;
    pk_params p;
    char imp_kind[16], conv[16];
    if (pk_h5_read_string_attr(f, "/model", "lattice", s, sizeof s) != 0 ||
        pk_lattice_parse(s, &kind, NULL) != PK_OK ||
        pk_h5_read_num_attr(f, "/model", "eps", H5T_FLOAT, H5T_NATIVE_DOUBLE, &p.eps, 1) < 0 ||
        pk_h5_read_num_attr(f, "/model", "k", H5T_FLOAT, H5T_NATIVE_DOUBLE, &p.k, 1) < 0 ||
        pk_h5_read_num_attr(f, "/model", "kappa_tilde", H5T_FLOAT, H5T_NATIVE_DOUBLE,
                            &p.kappa_tilde, 1) < 0 ||
        pk_h5_read_num_attr(f, "/model", "gamma", H5T_FLOAT, H5T_NATIVE_DOUBLE, &info->gamma, 1) <
            0 ||
        pk_h5_read_string_attr(f, "/model", "omega0_convention", conv, sizeof conv) != 0 ||
        pk_omega0_parse(conv, &info->omega0, NULL) != PK_OK ||
        pk_h5_read_string_attr(f, "/model", "impurity_kind", imp_kind, sizeof imp_kind) != 0) {
        rc = pk_err_set(err, PK_EFORMAT, "'%s': /model attributes missing or mistyped", path);
        goto done;
    }
    hsize_t dims[2];
    long long cell[4], arr[2];
    if (pk_h5_dataset_dims(f, "/model/cell", 1, dims) != 0 || dims[0] != 4 ||
        H5LTread_dataset(f, "/model/cell", H5T_NATIVE_LLONG, cell) < 0 ||
        pk_h5_dataset_dims(f, "/model/array", 1, dims) != 0 || dims[0] != 2 ||
        H5LTread_dataset(f, "/model/array", H5T_NATIVE_LLONG, arr) < 0) {
        rc = pk_err_set(err, PK_EFORMAT, "'%s': /model/cell or /model/array missing", path);
        goto done;
    }
    pk_cell c = {(long)cell[0], (long)cell[1], (long)cell[2], (long)cell[3]};
    pk_impurities imp = {PK_IMP_NONE, (long)arr[0], (long)arr[1], 0, NULL};
    long *sites = NULL;
    if (strcmp(imp_kind, "single") == 0)
        imp.kind = PK_IMP_SINGLE;
    else if (strcmp(imp_kind, "array") == 0)
        imp.kind = PK_IMP_ARRAY;
    else if (strcmp(imp_kind, "sites") == 0) {
        imp.kind = PK_IMP_SITES;
        long long *sl = NULL;
        if (pk_h5_dataset_dims(f, "/model/sites", 2, dims) != 0 || dims[1] != 2 ||
            dims[0] > 10000000 || !(sl = malloc(2 * dims[0] * sizeof *sl)) ||
            !(sites = malloc(2 * dims[0] * sizeof *sites)) ||
            H5LTread_dataset(f, "/model/sites", H5T_NATIVE_LLONG, sl) < 0) {
            free(sl);
            free(sites);
            rc = pk_err_set(err, PK_EFORMAT, "'%s': /model/sites missing or mistyped", path);
            goto done;
        }
        for (size_t q = 0; q < 2 * dims[0]; q++)
            sites[q] = (long)sl[q];
        free(sl);
        imp.n_sites = dims[0];
        imp.sites = sites;
    } else if (strcmp(imp_kind, "none") != 0) {
        rc = pk_err_set(err, PK_EFORMAT, "'%s': unknown impurity kind '%s'", path, imp_kind);
        goto done;
    }
    pk_err e2;
    m = pk_model_create(kind, &c, &imp, &p, &e2);
    free(sites);
    if (!m) {
        if (e2.code == PK_ENOMEM)
            rc = pk_err_set(err, PK_ENOMEM, "'%s': %s", path, e2.msg);
        else
            rc = pk_err_set(err, PK_EINVAL, "'%s': inconsistent model: %s", path, e2.msg);
        goto done;
    }
    size_t nn = pk_model_n_nodes(m);
    if (pk_h5_dataset_dims(f, "/state/scaled", 2, dims) != 0 || dims[0] != nn || dims[1] != 3) {
        rc = pk_err_set(err, PK_EFORMAT, "'%s': /state/scaled missing or not %zu x 3", path, nn);
        goto done;
    }
    xs = malloc(pk_model_n_dof(m) * sizeof *xs);
    if (!xs) {
        rc = pk_err_set(err, PK_ENOMEM, "out of memory");
        goto done;
    }
    if (H5LTread_dataset_double(f, "/state/scaled", xs) < 0 ||
        pk_h5_dataset_dims(f, "/state/strain", 1, dims) != 0 || dims[0] != 3 ||
        H5LTread_dataset_double(f, "/state/strain", &xs[3 * nn]) < 0) {
        rc = pk_err_set(err, PK_EFORMAT, "'%s': cannot read /state", path);
        goto done;
    }
    /* optional metadata */
    pk_h5_read_num_attr(f, "/state", "energy", H5T_FLOAT, H5T_NATIVE_DOUBLE, &info->energy.total,
                        1);
    pk_h5_read_num_attr(f, "/state", "e_stretch", H5T_FLOAT, H5T_NATIVE_DOUBLE,
                        &info->energy.stretch, 1);
    pk_h5_read_num_attr(f, "/state", "e_bend", H5T_FLOAT, H5T_NATIVE_DOUBLE, &info->energy.bend, 1);
    pk_h5_read_num_attr(f, "/state", "max_grad", H5T_FLOAT, H5T_NATIVE_DOUBLE, &info->max_grad, 1);
    pk_h5_read_num_attr(f, "/state", "converged", H5T_INTEGER, H5T_NATIVE_INT, &info->converged, 1);
    pk_h5_read_string_attr(f, "/state", "method", info->method, sizeof info->method);
done:
    H5Fclose(f);
    if (rc != PK_OK) {
        pk_model_destroy(m);
        free(xs);
        return rc;
    }
    *model = m;
    *x = xs;
    return PK_OK;
}

int pk_state_load(const char *path, pk_model **model, double **x, pk_state_info *info, pk_err *err)
{
    pk_h5_quiet_state q = pk_h5_quiet_begin();
    int rc = state_load(path, model, x, info, err);
    H5Eclear2(H5E_DEFAULT);
    pk_h5_quiet_end(q);
    return rc;
}
