/* The network tables of a catalog (schema 3, docs/catalog.md "Networks"): /saddles (one row per
 * saddle search), /saddle_coords (the saddles' coordinates), /minima_ln_prod (one row per
 * minimum) and /network_committed (rows and doubles valid). The same durable protocol as the
 * records: the tables are contiguous with their room reserved when they are created, a row and
 * its coordinates are written into that room and flushed, and only then the two committed counts
 * (one aligned 16-byte write). The upgrade from schema 1 or 2 works on a copy renamed into place.
 */
#include <math.h>
#include <sys/file.h>
#include <sys/stat.h>

#include "explorer/catalog_internal.h"
#include "explorer/network_internal.h"
#include "pucker/network.h"

struct pk_network {
    char *path, *lock_path, *tmp_path;
    int writable, lock_fd;
    hid_t file, d_sad, d_coords, d_min, d_comm, t_sad, t_min;
    size_t cap_sad, cap_coords, cap_min, n_min, n_sad, n_coords; /* cap_min: rows of
                                                                      /minima_ln_prod */
    pk_saddle_rec *rows; /* cap_sad (writer) or n_sad rows */
    pk_minimum_rec *mins;
};

/* -- types -- */

static hid_t saddle_type(void)
{
    hid_t t = H5Tcreate(H5T_COMPOUND, sizeof(pk_saddle_rec));
    hid_t s16 = H5Tcopy(H5T_C_S1);
    H5Tset_size(s16, sizeof(((pk_saddle_rec *)0)->method));
    H5Tset_strpad(s16, H5T_STR_NULLTERM);
#define I64(f) H5Tinsert(t, #f, offsetof(pk_saddle_rec, f), H5T_NATIVE_INT64)
#define F64(f) H5Tinsert(t, #f, offsetof(pk_saddle_rec, f), H5T_NATIVE_DOUBLE)
    I64(minimum_from), I64(move), I64(n_equivalent), I64(status);
    F64(energy), F64(max_grad), F64(lowest_eigenvalue), F64(ln_prod_positive);
    I64(index), I64(index_exact), I64(min_a), I64(min_b);
    F64(energy_a), F64(energy_b), F64(barrier_a), F64(barrier_b), F64(ln_prod_a), F64(ln_prod_b);
    I64(index_exact_a), I64(index_exact_b), I64(coords_offset), I64(n_dof);
#undef I64
#undef F64
    H5Tinsert(t, "method", offsetof(pk_saddle_rec, method), s16);
    H5Tclose(s16);
    return t;
}

static hid_t minimum_type(void)
{
    hid_t t = H5Tcreate(H5T_COMPOUND, sizeof(pk_minimum_rec));
    H5Tinsert(t, "ln_prod_positive", offsetof(pk_minimum_rec, ln_prod_positive), H5T_NATIVE_DOUBLE);
    H5Tinsert(t, "energy", offsetof(pk_minimum_rec, energy), H5T_NATIVE_DOUBLE);
    H5Tinsert(t, "index_exact", offsetof(pk_minimum_rec, index_exact), H5T_NATIVE_INT64);
    H5Tinsert(t, "done", offsetof(pk_minimum_rec, done), H5T_NATIVE_INT64);
    return t;
}

/* -- handle -- */

/* Release the n_ids objects of ids that are open (>= 0), then close the file f where it is open;
 * ok, or 0 where closing f failed (HDF5 writes what it buffered when the file closes). */
static int close_file(hid_t f, const hid_t *ids, size_t n_ids, int ok)
{
    for (size_t i = 0; i < n_ids; i++)
        if (ids[i] >= 0)
            H5Idec_ref(ids[i]);
    if (f >= 0 && H5Fclose(f) < 0)
        ok = 0;
    return ok;
}

/* Close the HDF5 objects and drop the tables read (the handle stays usable for a reopen). */
static void close_h5(pk_network *n)
{
    hid_t ids[] = {n->d_sad, n->d_coords, n->d_min, n->d_comm, n->t_sad, n->t_min};
    close_file(n->file, ids, 6, 1);
    n->file = n->d_sad = n->d_coords = n->d_min = n->d_comm = n->t_sad = n->t_min = -1;
    free(n->rows);
    free(n->mins);
    n->rows = NULL;
    n->mins = NULL;
}

void pk_network_close(pk_network *n)
{
    if (!n)
        return;
    pk_h5_quiet_state q = pk_h5_quiet_begin();
    close_h5(n);
    pk_h5_quiet_end(q);
    pk_cat_lock_release(n->lock_path, &n->lock_fd);
    free(n->path);
    free(n->lock_path);
    free(n->tmp_path);
    free(n);
}

/* A handle for the network of catalog path with nothing open yet; NULL (err set) when out of
 * memory. */
static pk_network *net_new(const char *path, pk_err *err)
{
    pk_network *n = calloc(1, sizeof *n);
    if (!n) {
        pk_err_set(err, PK_ENOMEM, "out of memory opening '%s'", path);
        return NULL;
    }
    n->lock_fd = -1;
    n->file = n->d_sad = n->d_coords = n->d_min = n->d_comm = n->t_sad = n->t_min = -1;
    size_t len = strlen(path);
    n->path = strdup(path);
    n->lock_path = malloc(len + 6);
    n->tmp_path = malloc(len + 16);
    if (!n->path || !n->lock_path || !n->tmp_path) {
        pk_network_close(n);
        pk_err_set(err, PK_ENOMEM, "out of memory opening '%s'", path);
        return NULL;
    }
    snprintf(n->lock_path, len + 6, "%s.lock", path);
    snprintf(n->tmp_path, len + 16, "%s.upgrade.tmp", path);
    return n;
}

static int take_lock(pk_network *n, pk_err *err)
{
    return pk_cat_lock_take(n->lock_path, n->path, &n->lock_fd, err);
}

/* -- upgrade from schema 1 or 2: on a copy, renamed into place -- */

static int copy_file(const char *from, const char *to, char *why, size_t cap)
{
    int in = open(from, O_RDONLY | O_CLOEXEC);
    if (in < 0) {
        snprintf(why, cap, "%s", strerror(errno));
        return -1;
    }
    int out = open(to, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
    if (out < 0) {
        snprintf(why, cap, "%s", strerror(errno));
        close(in);
        return -1;
    }
    char buf[1 << 16];
    int rc = 0;
    for (;;) {
        ssize_t r = read(in, buf, sizeof buf);
        if (r == 0)
            break;
        if (r < 0) {
            if (errno == EINTR)
                continue;
            rc = -1;
            break;
        }
        for (ssize_t done = 0; done < r && rc == 0;) {
            ssize_t w = write(out, buf + done, (size_t)(r - done));
            if (w > 0)
                done += w;
            else if (w < 0 && errno != EINTR)
                rc = -1;
            else if (w == 0) {
                errno = ENOSPC;
                rc = -1;
            }
        }
        if (rc != 0)
            break;
    }
    if (rc == 0 && fsync(out) != 0)
        rc = -1;
    if (rc != 0)
        snprintf(why, cap, "%s", strerror(errno));
    if (close(out) != 0 && rc == 0) {
        snprintf(why, cap, "%s", strerror(errno));
        rc = -1;
    }
    close(in);
    return rc;
}

static hid_t reserve(hid_t f, const char *name, hid_t type, size_t n)
{
    hsize_t dims[1] = {n > 0 ? n : 1};
    hid_t sp = H5Screate_simple(1, dims, NULL), dcpl = H5Pcreate(H5P_DATASET_CREATE), ds = -1;
    if (sp >= 0 && dcpl >= 0 && H5Pset_layout(dcpl, H5D_CONTIGUOUS) >= 0 &&
        H5Pset_alloc_time(dcpl, H5D_ALLOC_TIME_EARLY) >= 0 &&
        H5Pset_fill_time(dcpl, H5D_FILL_TIME_ALLOC) >= 0)
        ds = H5Dcreate2(f, name, type, sp, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    if (sp >= 0)
        H5Sclose(sp);
    if (dcpl >= 0)
        H5Pclose(dcpl);
    return ds;
}

/* The copy n->tmp_path, written completely when ok, made durable (fsync) and renamed over the
 * file, its directory synced: a kill leaves the old file or the new one. 1 on success; else the
 * copy is removed (errno says why when ok was 1) and 0 returned. */
static int publish(const pk_network *n, int ok)
{
    if (ok) {
        int fd = open(n->tmp_path, O_RDONLY | O_CLOEXEC);
        ok = fd >= 0 && fsync(fd) == 0;
        if (fd >= 0)
            close(fd);
    }
    if (!ok || rename(n->tmp_path, n->path) != 0) {
        unlink(n->tmp_path);
        return 0;
    }
    pk_sync_dir_of(n->path);
    return 1;
}

static int upgrade(pk_network *n, size_t n_min, size_t cap_sad, size_t cap_coords, pk_err *err)
{
    char why[WHY_LEN] = "";
    if (copy_file(n->path, n->tmp_path, why, sizeof why) != 0) {
        unlink(n->tmp_path);
        return pk_err_set(err, PK_EIO, "cannot copy '%s' to '%s' for the upgrade: %s", n->path,
                          n->tmp_path, why);
    }
    hid_t fapl = pk_cat_file_access_plist();
    hid_t f = fapl >= 0 ? H5Fopen(n->tmp_path, H5F_ACC_RDWR, fapl) : -1;
    if (fapl >= 0)
        H5Pclose(fapl);
    int ok = f >= 0;
    hid_t ts = saddle_type(), tm = minimum_type();
    hid_t ds = ok ? reserve(f, "/saddles", ts, cap_sad) : -1;
    hid_t dc = ok ? reserve(f, "/saddle_coords", H5T_NATIVE_DOUBLE, cap_coords) : -1;
    hid_t dm = ok ? reserve(f, "/minima_ln_prod", tm, n_min) : -1;
    hid_t dk = ok ? reserve(f, "/network_committed", H5T_NATIVE_INT64, 2) : -1;
    ok = ds >= 0 && dc >= 0 && dm >= 0 && dk >= 0;
    pk_minimum_rec *m = ok ? calloc(n_min ? n_min : 1, sizeof *m) : NULL;
    if (ok && m) {
        for (size_t j = 0; j < n_min; j++)
            m[j] = (pk_minimum_rec){NAN, NAN, 0, 0};
        int64_t zero[2] = {0, 0};
        ok = (n_min == 0 || H5Dwrite(dm, tm, H5S_ALL, H5S_ALL, H5P_DEFAULT, m) >= 0) &&
             H5Dwrite(dk, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, zero) >= 0;
        int schema = PK_CATALOG_SCHEMA_NETWORK;
        ok = ok && H5LTset_attribute_int(f, "/", "schema_version", &schema, 1) >= 0;
    } else
        ok = 0;
    if (!ok)
        pk_cat_why_h5(why);
    free(m);
    hid_t ids[] = {ds, dc, dm, dk, ts, tm};
    ok = close_file(f, ids, 6, ok);
    if (!publish(n, ok))
        return pk_err_set(err, PK_EIO, "cannot upgrade '%s' to catalog schema %d: %s", n->path,
                          PK_CATALOG_SCHEMA_NETWORK, why[0] ? why : strerror(errno));
    return PK_OK;
}

/* -- reading and checking the tables -- */

static int load(pk_network *n, pk_err *err);
static int grow(pk_network *n, size_t cap_sad, size_t cap_coords, size_t cap_min, pk_err *err);

/* The length of the 1-D dataset name (any type): 0, or -1 when missing or not 1-D. */
static int dims1(hid_t f, const char *name, hsize_t *len)
{
    if (!pk_h5_path_exists(f, name))
        return -1;
    hid_t d = H5Dopen2(f, name, H5P_DEFAULT);
    hid_t sp = d >= 0 ? H5Dget_space(d) : -1;
    int ok = sp >= 0 && H5Sget_simple_extent_ndims(sp) == 1 &&
             H5Sget_simple_extent_dims(sp, len, NULL) == 1;
    if (sp >= 0)
        H5Sclose(sp);
    if (d >= 0)
        H5Dclose(d);
    return ok ? 0 : -1;
}

static int bad(pk_network *n, pk_err *err, const char *what, size_t i)
{
    return pk_err_set(err, PK_EFORMAT, "'%s': /saddles row %zu is corrupted: %s", n->path, i, what);
}

static int check_row(pk_network *n, const pk_saddle_rec *r, size_t i, pk_err *err)
{
    long nm = (long)n->n_min;
    if (r->minimum_from < 0 || r->minimum_from >= nm)
        return bad(n, err, "minimum_from out of range", i);
    if (r->n_equivalent < 1)
        return bad(n, err, "n_equivalent < 1", i);
    if (r->status < 0 || r->status > 3)
        return bad(n, err, "status out of range", i);
    if (r->min_a < -1 || r->min_a >= nm || r->min_b < -1 || r->min_b >= nm)
        return bad(n, err, "a minimum id out of range", i);
    if (r->n_dof < 0 || r->coords_offset < 0 ||
        (size_t)r->coords_offset + (size_t)r->n_dof > n->n_coords)
        return bad(n, err, "coordinates outside /saddle_coords", i);
    if (r->index_exact < 0 || r->index_exact > 1)
        return bad(n, err, "index_exact not 0 or 1", i);
    if (!pk_cat_has_nul(r->method, sizeof r->method))
        return bad(n, err, "method not terminated", i);
    if (r->status == 0) {
        if (!isfinite(r->energy) || !isfinite(r->max_grad) || r->index != 1 || !r->index_exact)
            return bad(n, err, "a saddle without a finite energy or a proved index 1", i);
        if ((r->min_a >= 0 && !(r->barrier_a >= 0.0)) || (r->min_b >= 0 && !(r->barrier_b >= 0.0)))
            return bad(n, err, "a negative barrier", i);
    }
    return PK_OK;
}

static int load(pk_network *n, pk_err *err)
{
    hsize_t ls, lc, lm, lk;
    hid_t f = n->file;
    if (dims1(f, "/saddles", &ls) != 0 || dims1(f, "/saddle_coords", &lc) != 0 ||
        dims1(f, "/minima_ln_prod", &lm) != 0 || dims1(f, "/network_committed", &lk) != 0 ||
        lk != 2)
        return pk_err_set(err, PK_EFORMAT,
                          "'%s' has a catalog schema with a network but its network tables are "
                          "missing or of the wrong shape",
                          n->path);
    n->t_sad = saddle_type();
    n->t_min = minimum_type();
    n->d_sad = H5Dopen2(f, "/saddles", H5P_DEFAULT);
    n->d_coords = H5Dopen2(f, "/saddle_coords", H5P_DEFAULT);
    n->d_min = H5Dopen2(f, "/minima_ln_prod", H5P_DEFAULT);
    n->d_comm = H5Dopen2(f, "/network_committed", H5P_DEFAULT);
    if (n->d_sad < 0 || n->d_coords < 0 || n->d_min < 0 || n->d_comm < 0)
        return pk_err_set(err, PK_EFORMAT, "'%s': cannot open the network tables", n->path);
    /* schema 4: /minima_ln_prod may hold room beyond the minima (rows not read), or fewer rows
       than minima (minima added by enumerate --resume or by connect before the table grew: not
       done yet) */
    n->cap_min = (size_t)lm;
    size_t n_min_rows = n->cap_min < n->n_min ? n->cap_min : n->n_min;
    int64_t k[2];
    if (H5Dread(n->d_comm, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, k) < 0)
        return pk_err_set(err, PK_EFORMAT, "'%s': cannot read /network_committed", n->path);
    if (k[0] < 0 || k[1] < 0 || (hsize_t)k[0] > ls || (hsize_t)k[1] > lc)
        return pk_err_set(err, PK_EFORMAT,
                          "'%s': /network_committed counts (%lld, %lld) do not fit the tables "
                          "(%llu, %llu)",
                          n->path, (long long)k[0], (long long)k[1], (unsigned long long)ls,
                          (unsigned long long)lc);
    n->cap_sad = (size_t)ls;
    n->cap_coords = (size_t)lc;
    n->n_sad = (size_t)k[0];
    n->n_coords = (size_t)k[1];
    n->rows = calloc(n->cap_sad ? n->cap_sad : 1, sizeof *n->rows);
    n->mins = calloc(n->n_min ? n->n_min : 1, sizeof *n->mins);
    if (!n->rows || !n->mins)
        return pk_err_set(err, PK_ENOMEM, "out of memory reading the network of '%s'", n->path);
    char why[WHY_LEN] = "";
    if ((n->n_sad && pk_cat_read_rows(n->d_sad, n->t_sad, 0, n->n_sad, n->rows, why) != 0) ||
        (n_min_rows && pk_cat_read_rows(n->d_min, n->t_min, 0, n_min_rows, n->mins, why) != 0))
        return pk_err_set(err, PK_EFORMAT, "'%s': cannot read the network tables: %s", n->path,
                          why);
    for (size_t i = 0; i < n->n_sad; i++) {
        int rc = check_row(n, &n->rows[i], i, err);
        if (rc != PK_OK)
            return rc;
    }
    for (size_t j = n_min_rows; j < n->n_min; j++)
        n->mins[j] = (pk_minimum_rec){NAN, NAN, 0, 0};
    for (size_t j = 0; j < n_min_rows; j++) {
        if (n->mins[j].done < 0 || n->mins[j].done > 1)
            return pk_err_set(err, PK_EFORMAT, "'%s': /minima_ln_prod row %zu is corrupted",
                              n->path, j);
        if (!n->mins[j].done) /* a row of reserved room (zeros) reads as not computed */
            n->mins[j] = (pk_minimum_rec){NAN, NAN, 0, 0};
    }
    return PK_OK;
}

/* Read the catalog (validates kind and schema-1 tables), then the network if there is one. */
static int open_common(pk_network *n, int rdwr, int *has_net, pk_err *err)
{
    pk_catalog *c = pk_catalog_open_read(n->path, err);
    if (!c)
        return err ? err->code : PK_EFORMAT;
    n->n_min = pk_catalog_n_minima(c);
    pk_catalog_destroy(c);
    hid_t fapl = pk_cat_file_access_plist();
    n->file = fapl >= 0 ? H5Fopen(n->path, rdwr ? H5F_ACC_RDWR : H5F_ACC_RDONLY, fapl) : -1;
    if (fapl >= 0)
        H5Pclose(fapl);
    if (n->file < 0)
        return pk_err_set(err, PK_EIO, "cannot open '%s'", n->path);
    int schema = 0;
    pk_h5_read_num_attr(n->file, "/", "schema_version", H5T_INTEGER, H5T_NATIVE_INT, &schema, 1);
    *has_net = schema >= PK_CATALOG_SCHEMA_NETWORK_MIN;
    return *has_net ? load(n, err) : PK_OK;
}

pk_network *pk_network_open_read(const char *path, pk_err *err)
{
    pk_network *n = net_new(path, err);
    if (!n)
        return NULL;
    pk_h5_quiet_state q = pk_h5_quiet_begin();
    int has_net = 0;
    int rc = open_common(n, 0, &has_net, err);
    if (rc == PK_OK && !has_net) { /* schema 1 or 2: an empty network */
        n->mins = calloc(n->n_min ? n->n_min : 1, sizeof *n->mins);
        if (!n->mins)
            rc = pk_err_set(err, PK_ENOMEM, "out of memory opening '%s'", path);
        for (size_t j = 0; n->mins && j < n->n_min; j++)
            n->mins[j] = (pk_minimum_rec){NAN, NAN, 0, 0};
    }
    pk_h5_quiet_end(q);
    if (rc != PK_OK) {
        pk_network_close(n);
        return NULL;
    }
    return n;
}

pk_network *pk_network_open(const char *path, size_t cap_saddles, size_t cap_coords, pk_err *err)
{
    pk_network *n = net_new(path, err);
    if (!n)
        return NULL;
    pk_h5_quiet_state q = pk_h5_quiet_begin();
    int has_net = 0;
    int rc = take_lock(n, err);
    if (rc == PK_OK)
        rc = open_common(n, 0, &has_net, err);
    if (rc == PK_OK) {
        close_h5(n);
        if (!has_net)
            rc = upgrade(n, n->n_min, cap_saddles, cap_coords, err);
    }
    if (rc == PK_OK) {
        hid_t fapl = pk_cat_file_access_plist();
        n->file = fapl >= 0 ? H5Fopen(n->path, H5F_ACC_RDWR, fapl) : -1;
        if (fapl >= 0)
            H5Pclose(fapl);
        rc = n->file < 0 ? pk_err_set(err, PK_EIO, "cannot open '%s' for writing", path)
                         : load(n, err);
    }
    if (rc == PK_OK &&
        (n->cap_sad < cap_saddles || n->cap_coords < cap_coords || n->cap_min < n->n_min))
        rc = grow(n, cap_saddles > n->cap_sad ? cap_saddles : n->cap_sad,
                  cap_coords > n->cap_coords ? cap_coords : n->cap_coords,
                  n->cap_min < n->n_min ? n->n_min : n->cap_min, err);
    pk_h5_quiet_end(q);
    if (rc != PK_OK) {
        pk_network_close(n);
        return NULL;
    }
    n->writable = 1;
    return n;
}

/* -- growing the tables: on a copy, renamed into place -- */

/* Give the network of open writer n room for cap_sad rows and cap_coords doubles (more than it
 * has): the valid rows and coordinates are copied into new, larger datasets of a copy of the file
 * (the old datasets are unlinked there), which is fsync'ed and renamed over the file; a kill
 * leaves the old file or the new one, both valid. The lock is kept; n is reopened on the file. */
static int grow(pk_network *n, size_t cap_sad, size_t cap_coords, size_t cap_min, pk_err *err)
{
    char why[WHY_LEN] = "";
    size_t n_sad = n->n_sad, n_coords = n->n_coords, n_min = n->n_min;
    int more_min = cap_min > n->cap_min; /* /minima_ln_prod made anew with room for cap_min */
    pk_saddle_rec *rows = malloc((n_sad ? n_sad : 1) * sizeof *rows);
    double *xc = malloc((n_coords ? n_coords : 1) * sizeof *xc);
    pk_minimum_rec *mins = malloc((n_min ? n_min : 1) * sizeof *mins);
    if (!rows || !xc || !mins) {
        free(rows);
        free(xc);
        free(mins);
        return pk_err_set(err, PK_ENOMEM, "out of memory growing the network of '%s'", n->path);
    }
    memcpy(rows, n->rows, n_sad * sizeof *rows);
    memcpy(mins, n->mins, n_min * sizeof *mins);
    int ok = n_coords == 0 ||
             pk_cat_read_rows(n->d_coords, H5T_NATIVE_DOUBLE, 0, n_coords, xc, why) == 0;
    close_h5(n);
    if (ok && copy_file(n->path, n->tmp_path, why, sizeof why) != 0)
        ok = 0;
    hid_t f = -1;
    if (ok) {
        hid_t fapl = pk_cat_file_access_plist();
        f = fapl >= 0 ? H5Fopen(n->tmp_path, H5F_ACC_RDWR, fapl) : -1;
        if (fapl >= 0)
            H5Pclose(fapl);
        ok = f >= 0 && H5Ldelete(f, "/saddles", H5P_DEFAULT) >= 0 &&
             H5Ldelete(f, "/saddle_coords", H5P_DEFAULT) >= 0 &&
             (!more_min || H5Ldelete(f, "/minima_ln_prod", H5P_DEFAULT) >= 0);
    }
    hid_t ts = saddle_type(), tm = minimum_type();
    hid_t ds = ok ? reserve(f, "/saddles", ts, cap_sad) : -1;
    hid_t dc = ok ? reserve(f, "/saddle_coords", H5T_NATIVE_DOUBLE, cap_coords) : -1;
    hid_t dm = ok && more_min ? reserve(f, "/minima_ln_prod", tm, cap_min) : -1;
    hid_t dk = ok ? H5Dopen2(f, "/network_committed", H5P_DEFAULT) : -1;
    int schema = PK_CATALOG_SCHEMA_NETWORK;
    ok = ok && ds >= 0 && dc >= 0 && dk >= 0 && (!more_min || dm >= 0) &&
         (n_sad == 0 || pk_cat_write_rows(ds, ts, 0, n_sad, rows, why) == 0) &&
         (n_coords == 0 || pk_cat_write_rows(dc, H5T_NATIVE_DOUBLE, 0, n_coords, xc, why) == 0) &&
         (!more_min || pk_cat_write_rows(dm, tm, 0, n_min, mins, why) == 0) &&
         H5LTset_attribute_int(f, "/", "schema_version", &schema, 1) >= 0;
    if (!ok && !why[0])
        pk_cat_why_h5(why);
    hid_t ids[] = {ds, dc, dm, dk, ts, tm};
    ok = close_file(f, ids, 6, ok);
    free(rows);
    free(xc);
    free(mins);
    ok = publish(n, ok);
    if (!ok)
        pk_err_set(err, PK_EIO, "cannot grow the network of '%s' to %zu saddles: %s", n->path,
                   cap_sad, why[0] ? why : strerror(errno));
    /* reopen the file (the old one if the rename failed) */
    hid_t fapl = pk_cat_file_access_plist();
    n->file = fapl >= 0 ? H5Fopen(n->path, H5F_ACC_RDWR, fapl) : -1;
    if (fapl >= 0)
        H5Pclose(fapl);
    int rc = n->file < 0 ? pk_err_set(err, PK_EIO, "cannot reopen '%s' for writing", n->path)
                         : load(n, err);
    return ok ? rc : PK_EIO;
}

/* -- accessors -- */

size_t pk_network_n_saddles(const pk_network *n)
{
    return n ? n->n_sad : 0;
}

size_t pk_network_n_minima(const pk_network *n)
{
    return n ? n->n_min : 0;
}

int pk_network_get_saddle(const pk_network *n, size_t i, pk_saddle_rec *out, pk_err *err)
{
    if (!n || i >= n->n_sad)
        return pk_err_set(err, PK_EINVAL, "saddle %zu out of range (%zu stored)", i,
                          n ? n->n_sad : 0);
    *out = n->rows[i];
    return PK_OK;
}

int pk_network_get_minimum(const pk_network *n, size_t j, pk_minimum_rec *out, pk_err *err)
{
    if (!n || j >= n->n_min)
        return pk_err_set(err, PK_EINVAL, "minimum %zu out of range (%zu in the catalog)", j,
                          n ? n->n_min : 0);
    *out = n->mins[j];
    return PK_OK;
}

int pk_network_read_coords(pk_network *n, size_t i, double *x, size_t n_dof, pk_err *err)
{
    if (!n || i >= n->n_sad)
        return pk_err_set(err, PK_EINVAL, "saddle %zu out of range", i);
    const pk_saddle_rec *r = &n->rows[i];
    if (r->n_dof == 0 || (size_t)r->n_dof != n_dof)
        return pk_err_set(err, PK_EINVAL, "saddle %zu has %lld coordinates stored, not %zu", i,
                          (long long)r->n_dof, n_dof);
    pk_h5_quiet_state q = pk_h5_quiet_begin();
    char why[WHY_LEN] = "";
    int rc =
        pk_cat_read_rows(n->d_coords, H5T_NATIVE_DOUBLE, (size_t)r->coords_offset, n_dof, x, why);
    pk_h5_quiet_end(q);
    return rc == 0 ? PK_OK
                   : pk_err_set(err, PK_EIO, "cannot read saddle %zu of '%s': %s", i, n->path, why);
}

/* -- writing -- */

static int commit(pk_network *n, size_t n_sad, size_t n_coords, char *why)
{
    if (H5Fflush(n->file, H5F_SCOPE_GLOBAL) < 0) {
        pk_cat_why_h5(why);
        return -1;
    }
    int64_t k[2] = {(int64_t)n_sad, (int64_t)n_coords};
    if (pk_cat_write_rows(n->d_comm, H5T_NATIVE_INT64, 0, 2, k, why) != 0 ||
        H5Fflush(n->file, H5F_SCOPE_GLOBAL) < 0)
        return -1;
    return 0;
}

int pk_network_append(pk_network *n, const pk_saddle_rec *r, const double *x, pk_err *err)
{
    if (!n || !n->writable)
        return pk_err_set(err, PK_EINVAL, "the network is not open for writing");
    if (n->n_sad >= n->cap_sad || r->n_dof < 0 || (r->n_dof > 0 && !x) ||
        n->n_coords + (size_t)r->n_dof > n->cap_coords)
        return pk_err_set(err, PK_EINVAL,
                          "the network of '%s' is full (%zu saddles, %zu coordinates reserved)",
                          n->path, n->cap_sad, n->cap_coords);
    pk_saddle_rec row = *r;
    row.coords_offset = (int64_t)n->n_coords;
    row.method[sizeof row.method - 1] = '\0';
    pk_err e = {0, ""};
    size_t used = n->n_coords;
    n->n_coords += (size_t)row.n_dof; /* the row's own coordinates count for its check */
    int rc = check_row(n, &row, n->n_sad, &e);
    n->n_coords = used;
    if (rc != PK_OK)
        return pk_err_set(err, PK_EINVAL, "refusing to store a bad row: %s", e.msg);
    pk_h5_quiet_state q = pk_h5_quiet_begin();
    char why[WHY_LEN] = "";
    int ok = (row.n_dof == 0 || pk_cat_write_rows(n->d_coords, H5T_NATIVE_DOUBLE, n->n_coords,
                                                  (size_t)row.n_dof, x, why) == 0) &&
             pk_cat_write_rows(n->d_sad, n->t_sad, n->n_sad, 1, &row, why) == 0 &&
             commit(n, n->n_sad + 1, n->n_coords + (size_t)row.n_dof, why) == 0;
    pk_h5_quiet_end(q);
    if (!ok)
        return pk_err_set(err, PK_EIO, "cannot write saddle %zu to '%s': %s", n->n_sad, n->path,
                          why);
    n->rows[n->n_sad++] = row;
    n->n_coords += (size_t)row.n_dof;
    return PK_OK;
}

int pk_network_reserve(pk_network *n, size_t more_saddles, size_t more_coords, pk_err *err)
{
    if (!n || !n->writable)
        return pk_err_set(err, PK_EINVAL, "the network is not open for writing");
    if (more_saddles > SIZE_MAX / 2 - n->n_sad || more_coords > SIZE_MAX / 2 - n->n_coords)
        return pk_err_set(err, PK_EINVAL, "network room of %zu saddles is too large", more_saddles);
    size_t need_s = n->n_sad + more_saddles, need_c = n->n_coords + more_coords;
    if (need_s <= n->cap_sad && need_c <= n->cap_coords)
        return PK_OK;
    /* room for the rows asked for, and as many again (one re-run of their failures) */
    size_t cap_s = n->n_sad + 2 * more_saddles, cap_c = n->n_coords + 2 * more_coords;
    pk_h5_quiet_state q = pk_h5_quiet_begin();
    int rc = grow(n, cap_s > n->cap_sad ? cap_s : n->cap_sad,
                  cap_c > n->cap_coords ? cap_c : n->cap_coords, n->cap_min, err);
    pk_h5_quiet_end(q);
    if (rc != PK_OK)
        n->writable = 0; /* the handle may hold no open file now */
    return rc;
}

int pk_network_set_minimum(pk_network *n, size_t j, const pk_minimum_rec *r, pk_err *err)
{
    if (!n || !n->writable)
        return pk_err_set(err, PK_EINVAL, "the network is not open for writing");
    if (j >= n->n_min)
        return pk_err_set(err, PK_EINVAL, "minimum %zu out of range (%zu)", j, n->n_min);
    pk_h5_quiet_state q = pk_h5_quiet_begin();
    char why[WHY_LEN] = "";
    int ok = pk_cat_write_rows(n->d_min, n->t_min, j, 1, r, why) == 0 &&
             H5Fflush(n->file, H5F_SCOPE_GLOBAL) >= 0;
    pk_h5_quiet_end(q);
    if (!ok)
        return pk_err_set(err, PK_EIO, "cannot write minimum %zu to '%s': %s", j, n->path, why);
    n->mins[j] = *r;
    return PK_OK;
}

/* -- minima found by connect (network_internal.h) -- */

int pk_network_add_minima(pk_network *n, const pk_model *m, const pk_catalog_record *recs,
                          size_t n_recs, pk_catalog_added *added, pk_err *err)
{
    if (!n || !n->writable)
        return pk_err_set(err, PK_EINVAL, "the network is not open for writing");
    if (n_recs == 0)
        return PK_OK;
    pk_h5_quiet_state q = pk_h5_quiet_begin();
    /* the run parameters and the mixed flag the writer must find equal */
    pk_catalog *rd = pk_catalog_open_read(n->path, err);
    int rc = rd ? PK_OK : (err && err->code ? err->code : PK_EFORMAT);
    pk_catalog_params p = rd ? *pk_catalog_get_params(rd) : pk_catalog_params_default();
    int mixed = rd ? pk_catalog_is_mixed(rd) : 0;
    pk_catalog_destroy(rd);
    pk_catalog *c = NULL;
    if (rc == PK_OK) {
        /* the network's tables are closed while the catalog's writer rewrites the file (it
           carries them over: catalog_file.c); the lock file stays ours */
        close_h5(n);
        pk_catalog_opts co = pk_catalog_opts_default();
        c = pk_cat_open_writer_held(n->path, &p, &co, mixed, err);
        rc = c ? PK_OK : (err && err->code ? err->code : PK_EIO);
    }
    for (size_t i = 0; rc == PK_OK && i < n_recs; i++)
        rc = pk_catalog_append(c, m, &recs[i], &added[i], err);
    size_t n_min = c ? pk_catalog_n_minima(c) : n->n_min;
    if (c) {
        pk_err e2 = {0, ""};
        int crc = pk_catalog_close(c, rc == PK_OK ? err : &e2);
        if (rc == PK_OK)
            rc = crc;
    }
    /* -- the network again, on the file as it is now (its minima counted anew) -- */
    if (n->file < 0) {
        n->n_min = n_min;
        hid_t fapl = pk_cat_file_access_plist();
        n->file = fapl >= 0 ? H5Fopen(n->path, H5F_ACC_RDWR, fapl) : -1;
        if (fapl >= 0)
            H5Pclose(fapl);
        pk_err e2 = {0, ""};
        pk_err *ep = rc == PK_OK ? err : &e2;
        int orc = n->file < 0 ? pk_err_set(ep, PK_EIO, "cannot reopen '%s' for writing", n->path)
                              : load(n, ep);
        /* room for as many minima again, so that the next ones need no copy */
        if (orc == PK_OK && n->cap_min < n->n_min)
            orc = grow(n, n->cap_sad, n->cap_coords, 2 * n->n_min, ep);
        if (orc != PK_OK)
            n->writable = 0;
        if (rc == PK_OK)
            rc = orc;
    }
    pk_h5_quiet_end(q);
    return rc;
}
