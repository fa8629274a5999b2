/* The durable file protocol of catalogs (include/pucker/catalog.h, layout in docs/catalog.md):
 * the writer's lock file, whole-file rewrites under a temporary name (fsync, rename), and appends.
 *
 * Durability: tables have room reserved in advance (contiguous, allocated and filled when the file
 * is made). An append writes only into reserved rows beyond the committed counts, then one
 * aligned 8-byte write of the counts (/committed) commits it; no HDF5 metadata changes. When room
 * runs out, or on close, the whole file is written anew under a temporary name and renamed. */
#include "explorer/catalog_internal.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include "pucker/network.h"
#include "pucker/version.h"

static void h5set_init(h5set *h)
{
    h->file = h->rec = h->min = h->imp = h->coords = h->text = h->commit = -1;
}

void pk_cat_h5set_close(h5set *h)
{
    hid_t *ds[] = {&h->rec, &h->min, &h->imp, &h->coords, &h->text, &h->commit};
    for (size_t i = 0; i < sizeof ds / sizeof ds[0]; i++)
        if (*ds[i] >= 0) {
            H5Dclose(*ds[i]);
            *ds[i] = -1;
        }
    if (h->file >= 0)
        H5Fclose(h->file);
    h->file = -1;
}

/* -- HDF5 types -- */

static hid_t member_type(const field *f, int file)
{
    switch (f->kind) {
    case F_I64:
        return H5Tcopy(file ? H5T_STD_I64LE : H5T_NATIVE_INT64);
    case F_I32:
        return H5Tcopy(file ? H5T_STD_I32LE : H5T_NATIVE_INT32);
    case F_U64:
        return H5Tcopy(file ? H5T_STD_U64LE : H5T_NATIVE_UINT64);
    case F_F64:
        return H5Tcopy(file ? H5T_IEEE_F64LE : H5T_NATIVE_DOUBLE);
    case F_STR: {
        hid_t t = H5Tcopy(H5T_C_S1);
        if (t >= 0 && (H5Tset_size(t, f->n) < 0 || H5Tset_strpad(t, H5T_STR_NULLTERM) < 0)) {
            H5Tclose(t);
            return -1;
        }
        return t;
    }
    case F_I64ARR: {
        hsize_t d[1] = {f->n};
        return H5Tarray_create2(file ? H5T_STD_I64LE : H5T_NATIVE_INT64, 1, d);
    }
    }
    return -1;
}

/* A compound type for the fields: in memory at the struct's offsets, in the file packed. */
static hid_t make_type(const field *fs, size_t n, size_t struct_size, int file)
{
    size_t size = struct_size;
    if (file) {
        size = 0;
        for (size_t i = 0; i < n; i++) {
            hid_t t = member_type(&fs[i], 1);
            if (t < 0)
                return -1;
            size += H5Tget_size(t);
            H5Tclose(t);
        }
    }
    hid_t ct = H5Tcreate(H5T_COMPOUND, size);
    if (ct < 0)
        return -1;
    size_t off = 0;
    for (size_t i = 0; i < n; i++) {
        hid_t t = member_type(&fs[i], file);
        if (t < 0 || H5Tinsert(ct, fs[i].name, file ? off : fs[i].off, t) < 0) {
            if (t >= 0)
                H5Tclose(t);
            H5Tclose(ct);
            return -1;
        }
        off += H5Tget_size(t);
        H5Tclose(t);
    }
    return ct;
}

static int make_types(pk_catalog *c)
{
    c->t_rec_mem = make_type(pk_cat_rec_fields, pk_cat_n_rec_fields, sizeof(rec_row), 0);
    c->t_rec_file = make_type(pk_cat_rec_fields, pk_cat_n_rec_fields, sizeof(rec_row), 1);
    c->t_min_mem = make_type(pk_cat_min_fields, pk_cat_n_min_fields, sizeof(min_row), 0);
    c->t_min_file = make_type(pk_cat_min_fields, pk_cat_n_min_fields, sizeof(min_row), 1);
    c->t_imp_mem =
        make_type(pk_cat_imp_fields, pk_cat_n_imp_fields, sizeof(pk_catalog_impurity), 0);
    c->t_imp_file =
        make_type(pk_cat_imp_fields, pk_cat_n_imp_fields, sizeof(pk_catalog_impurity), 1);
    return c->t_rec_mem >= 0 && c->t_rec_file >= 0 && c->t_min_mem >= 0 && c->t_min_file >= 0 &&
                   c->t_imp_mem >= 0 && c->t_imp_file >= 0
               ? 0
               : -1;
}

/* -- handle life -- */

pk_catalog *pk_cat_new(const char *path)
{
    pk_catalog *c = calloc(1, sizeof *c);
    if (!c)
        return NULL;
    c->lock_fd = -1;
    h5set_init(&c->h);
    c->t_rec_mem = c->t_rec_file = c->t_min_mem = c->t_min_file = c->t_imp_mem = c->t_imp_file = -1;
    size_t len = strlen(path);
    c->path = malloc(len + 1);
    c->lock_path = malloc(len + 8);
    c->tmp_path = malloc(len + 16);
    if (!c->path || !c->lock_path || !c->tmp_path) {
        pk_catalog_destroy(c);
        return NULL;
    }
    memcpy(c->path, path, len + 1);
    snprintf(c->lock_path, len + 8, "%s.lock", path);
    snprintf(c->tmp_path, len + 16, "%s.tmp-pucker", path);
    if (pthread_mutex_init(&c->mutex, NULL) != 0) {
        pk_catalog_destroy(c);
        return NULL;
    }
    c->has_mutex = 1;
    c->params = pk_catalog_params_default();
    c->opts = pk_catalog_opts_default();
    snprintf(c->writer_version, sizeof c->writer_version, "%s", PUCKER_VERSION);
    if (make_types(c) != 0) {
        pk_catalog_destroy(c);
        return NULL;
    }
    return c;
}

/* The lock file is unlinked while still held, so a writer that opened it as we held it notices
 * (the inode check of pk_cat_lock_take) and retries on a new one. */
void pk_cat_lock_release(const char *lock_path, int *fd)
{
    if (*fd >= 0) {
        unlink(lock_path);
        close(*fd);
        *fd = -1;
    }
}

static void lock_release(pk_catalog *c)
{
    pk_cat_lock_release(c->lock_path, &c->lock_fd);
}

void pk_catalog_destroy(pk_catalog *c)
{
    if (!c)
        return;
    pk_h5_quiet_state q = pk_h5_quiet_begin();
    pk_cat_h5set_close(&c->h);
    hid_t ts[] = {c->t_rec_mem,  c->t_rec_file, c->t_min_mem,
                  c->t_min_file, c->t_imp_mem,  c->t_imp_file};
    for (size_t i = 0; i < sizeof ts / sizeof ts[0]; i++)
        if (ts[i] >= 0)
            H5Tclose(ts[i]);
    pk_h5_quiet_end(q);
    lock_release(c);
    if (c->has_mutex)
        pthread_mutex_destroy(&c->mutex);
    pk_cat_index_free(&c->ix);
    free(c->path);
    free(c->lock_path);
    free(c->tmp_path);
    free(c);
}

/* -- locking -- */

int pk_cat_lock_take(const char *lock_path, const char *path, int *fd_out, pk_err *err)
{
    for (int attempt = 0; attempt < 100; attempt++) {
        int fd = open(lock_path, O_RDWR | O_CREAT | O_CLOEXEC, 0644);
        if (fd < 0)
            return pk_err_set(err, PK_EIO, "cannot create the lock file '%s': %s", lock_path,
                              strerror(errno));
        if (flock(fd, LOCK_EX | LOCK_NB) != 0) {
            int e = errno;
            char buf[32];
            ssize_t n = pread(fd, buf, sizeof buf - 1, 0);
            buf[n > 0 ? n : 0] = '\0';
            close(fd);
            if (e != EWOULDBLOCK)
                return pk_err_set(err, PK_EIO, "cannot lock '%s': %s", lock_path, strerror(e));
            long pid = strtol(buf, NULL, 10);
            if (pid > 0)
                return pk_err_set(err, PK_EIO,
                                  "catalog '%s' is being written by another process (pid %ld, "
                                  "lock file '%s'); refusing a second writer",
                                  path, pid, lock_path);
            return pk_err_set(err, PK_EIO,
                              "catalog '%s' is being written by another process (lock file "
                              "'%s'); refusing a second writer",
                              path, lock_path);
        }
        struct stat a, b;
        if (fstat(fd, &a) != 0 || stat(lock_path, &b) != 0 || a.st_ino != b.st_ino ||
            a.st_dev != b.st_dev) {
            close(fd); /* its holder removed it as we waited: take the new one */
            continue;
        }
        char pid[32];
        int n = snprintf(pid, sizeof pid, "%ld\n", (long)getpid());
        /* the pid is only for other writers' messages: failing to write it is not an error */
        ssize_t w = ftruncate(fd, 0) == 0 ? pwrite(fd, pid, (size_t)n, 0) : -1;
        (void)w;
        *fd_out = fd;
        return PK_OK;
    }
    return pk_err_set(err, PK_EIO, "cannot lock '%s': the lock file keeps being replaced",
                      lock_path);
}

static int lock_acquire(pk_catalog *c, pk_err *err)
{
    return pk_cat_lock_take(c->lock_path, c->path, &c->lock_fd, err);
}

/* -- low-level writes -- */

/* HDF5 API calls clear the error stack on entry, so the cause of a failure is copied out at once,
 * into `why` (WHY_LEN bytes, may be NULL; the first failure is kept). */
#define WHY_LEN 160

void pk_cat_why_h5(char *why)
{
    if (why && !why[0])
        pk_h5_error_detail(why, WHY_LEN);
    else
        H5Eclear2(H5E_DEFAULT);
}

static void why_errno(char *why, int e)
{
    if (why && !why[0])
        snprintf(why, WHY_LEN, "%s", strerror(e));
}

hid_t pk_cat_file_access_plist(void)
{
    hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
    if (fapl < 0)
        return -1;
    /* pucker's own lock file decides who writes; HDF5's lock on the .h5 would also stop readers
     * (pucker catalog list, h5py) while a run is writing, which the layout makes safe */
    H5Pset_file_locking(fapl, 0, 1);
    /* raw writes go straight to the file, in the order made (no sieve buffer) */
    H5Pset_sieve_buf_size(fapl, 0);
    /* 8-byte alignment: the /committed counts are one aligned 8-byte write, never split */
    H5Pset_alignment(fapl, 1, 8);
    H5Pset_fclose_degree(fapl, H5F_CLOSE_STRONG);
    return fapl;
}

/* Transfer properties for row reads and writes. HDF5 allocates (and zeroes) its type-conversion
 * buffers at their full default size of 1 MiB on every H5Dwrite/H5Dread that converts, which made
 * a one-row append cost ~10 ms (measured); 64 KiB holds many rows of every table. */
static hid_t xfer_plist(void)
{
    hid_t dx = H5Pcreate(H5P_DATASET_XFER);
    if (dx >= 0 && H5Pset_buffer(dx, (size_t)1 << 16, NULL, NULL) < 0) {
        H5Pclose(dx);
        return -1;
    }
    return dx;
}

/* Write (writing) rows [off, off + n) of the 1-D table d with memory type mtype from wbuf, or
 * read them into rbuf. */
static int rows_io(hid_t d, hid_t mtype, size_t off, size_t n, const void *wbuf, void *rbuf,
                   int writing, char *why)
{
    if (n == 0)
        return 0;
    hsize_t o[1] = {off}, cnt[1] = {n};
    hid_t fs = H5Dget_space(d);
    if (fs < 0) {
        pk_cat_why_h5(why);
        return -1;
    }
    hid_t ms = H5Screate_simple(1, cnt, NULL), dx = xfer_plist();
    int rc = -1;
    if (ms >= 0 && dx >= 0 && H5Sselect_hyperslab(fs, H5S_SELECT_SET, o, NULL, cnt, NULL) >= 0 &&
        (writing ? H5Dwrite(d, mtype, ms, fs, dx, wbuf) : H5Dread(d, mtype, ms, fs, dx, rbuf)) >= 0)
        rc = 0;
    else
        pk_cat_why_h5(why);
    if (dx >= 0)
        H5Pclose(dx);
    if (ms >= 0)
        H5Sclose(ms);
    H5Sclose(fs);
    return rc;
}

int pk_cat_write_rows(hid_t d, hid_t mtype, size_t off, size_t n, const void *buf, char *why)
{
    return rows_io(d, mtype, off, n, buf, NULL, 1, why);
}

int pk_cat_read_rows(hid_t d, hid_t mtype, size_t off, size_t n, void *buf, char *why)
{
    return rows_io(d, mtype, off, n, NULL, buf, 0, why);
}

/* Push everything written so far to the kernel, and with sync to the disk. */
static int flush_file(hid_t f, int sync, char *why)
{
    if (H5Fflush(f, H5F_SCOPE_LOCAL) < 0) {
        pk_cat_why_h5(why);
        return -1;
    }
    if (!sync)
        return 0;
    int *fd = NULL;
    if (H5Fget_vfd_handle(f, H5P_DEFAULT, (void **)&fd) < 0 || !fd) {
        pk_cat_why_h5(why);
        return -1;
    }
    if (fdatasync(*fd) != 0) {
        why_errno(why, errno);
        return -1;
    }
    return 0;
}

/* -- writing a whole file (new catalog, more room, compact close) -- */

typedef struct {
    size_t rec, min, imp, coords, text;
} room;

/* A table of the file: compact (chunked, deflate level 4, with the byte shuffle before it for
 * float tables: docs/catalog.md has the sizes measured) or the working layout (contiguous room). */
static hid_t make_dataset(hid_t f, const char *name, hid_t ftype, size_t n, int compact,
                          size_t chunk, int shuffle, char *why)
{
    hsize_t d[1] = {n}, maxd[1] = {compact ? H5S_UNLIMITED : n}, ch[1] = {chunk};
    hid_t sp = H5Screate_simple(1, d, maxd);
    hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    hid_t ds = -1;
    if (sp < 0 || dcpl < 0)
        goto done;
    H5Pset_obj_track_times(dcpl, 0); /* no timestamps: same content, same bytes */
    if (compact) {
        if (H5Pset_chunk(dcpl, 1, ch) < 0)
            goto done;
        if (shuffle && H5Zfilter_avail(H5Z_FILTER_SHUFFLE) > 0 && H5Pset_shuffle(dcpl) < 0)
            goto done;
        if (H5Zfilter_avail(H5Z_FILTER_DEFLATE) > 0)
            H5Pset_deflate(dcpl, 4);
    } else {
        /* room allocated and zero-filled now, so appends never allocate or change metadata */
        if (H5Pset_layout(dcpl, H5D_CONTIGUOUS) < 0 ||
            H5Pset_alloc_time(dcpl, H5D_ALLOC_TIME_EARLY) < 0 ||
            H5Pset_fill_time(dcpl, H5D_FILL_TIME_ALLOC) < 0)
            goto done;
    }
    ds = H5Dcreate2(f, name, ftype, sp, H5P_DEFAULT, dcpl, H5P_DEFAULT);
done:
    if (ds < 0)
        pk_cat_why_h5(why);
    if (sp >= 0)
        H5Sclose(sp);
    if (dcpl >= 0)
        H5Pclose(dcpl);
    return ds;
}

/* A numeric /run attribute as an HDF5 scalar (docs/catalog.md; h5py reads a number). Catalogs
 * before had 1-element arrays (H5LTset_attribute_*); the reader takes both (pk_h5_attr_open
 * counts a scalar as one element). file_type is stored, value is in mem_type. Returns 1 or 0. */
static int set_run_scalar(hid_t f, const char *name, hid_t file_type, hid_t mem_type,
                          const void *value)
{
    hid_t sp = H5Screate(H5S_SCALAR);
    if (sp < 0)
        return 0;
    hid_t a =
        H5Acreate_by_name(f, "/run", name, file_type, sp, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    int ok = a >= 0 && H5Awrite(a, mem_type, value) >= 0;
    if (a >= 0)
        ok &= H5Aclose(a) >= 0;
    H5Sclose(sp);
    return ok;
}

static int set_run_double(hid_t f, const char *name, double v)
{
    return set_run_scalar(f, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &v);
}

static int write_run_attrs(hid_t f, const pk_catalog *c, char *why)
{
    const pk_catalog_params *p = &c->params;
    int ok = 1, schema = PK_CATALOG_SCHEMA, mixed = c->mixed;
    ok = ok && H5LTset_attribute_string(f, "/", "format", PK_CATALOG_FORMAT) >= 0;
    ok = ok && H5LTset_attribute_int(f, "/", "schema_version", &schema, 1) >= 0;
    ok = ok && H5LTset_attribute_string(f, "/", "pucker_version", PUCKER_VERSION) >= 0;
    hid_t g = H5Gcreate2(f, "/run", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    if (g < 0) {
        pk_cat_why_h5(why);
        return 0;
    }
    H5Gclose(g);
    long long arr[2] = {p->array_n, p->array_m}, me = p->max_evals;
    unsigned long long seed = p->seed;
    ok = ok && H5LTset_attribute_string(f, "/run", "run_kind", p->run_kind) >= 0;
    ok = ok && H5LTset_attribute_string(f, "/run", "lattice", pk_lattice_name(p->lattice)) >= 0;
    ok = ok &&
         H5LTset_attribute_string(f, "/run", "impurity_kind", pk_imp_kind_name(p->imp_kind)) >= 0;
    ok = ok && H5LTset_attribute_long_long(f, "/run", "array", arr, 2) >= 0;
    ok = ok && set_run_double(f, "eps", p->eps);
    ok = ok && set_run_double(f, "k", p->k);
    ok = ok && set_run_double(f, "kappa_tilde", p->kappa_tilde);
    ok = ok && set_run_double(f, "gamma", p->gamma);
    ok = ok &&
         H5LTset_attribute_string(f, "/run", "omega0_convention", pk_omega0_name(p->omega0)) >= 0;
    ok = ok && set_run_double(f, "grad_tol", p->grad_tol);
    ok = ok && set_run_scalar(f, "max_evals", H5T_STD_I64LE, H5T_NATIVE_LLONG, &me);
    ok = ok && set_run_double(f, "dz", p->dz);
    ok = ok && set_run_scalar(f, "seed", H5T_STD_U64LE, H5T_NATIVE_ULLONG, &seed);
    ok = ok && H5LTset_attribute_string(f, "/run", "methods", p->methods) >= 0;
    /* H5LT cannot store an empty string attribute; a single space stands for "" */
    ok = ok &&
         H5LTset_attribute_string(f, "/run", "settings", p->settings[0] ? p->settings : " ") >= 0;
    ok = ok && set_run_double(f, "dedup_rtol", p->dedup_rtol);
    ok = ok && set_run_double(f, "dedup_atol", p->dedup_atol);
    ok = ok && set_run_scalar(f, "mixed_parameters", H5T_STD_I32LE, H5T_NATIVE_INT, &mixed);
    if (p->shard_count > 0 || p->campaign[0]) { /* only shards and their merges carry these */
        long long sh[2] = {p->shard_index, p->shard_count};
        ok = ok && H5LTset_attribute_long_long(f, "/run", "shard", sh, 2) >= 0;
        ok = ok && H5LTset_attribute_string(f, "/run", "campaign", p->campaign) >= 0;
    }
    if (!ok)
        pk_cat_why_h5(why);
    return ok;
}

/* Copy the stored coordinates of every record from c->h.coords into dst, packed in record order;
 * new_off receives each record's new offset (-1 where none). Returns the doubles written or -1. */
static int64_t copy_coords(pk_catalog *c, hid_t dst, int64_t *new_off, char *why)
{
    size_t used = 0, cap = 0;
    double *buf = NULL;
    for (size_t i = 0; i < c->ix.n_rec; i++) {
        new_off[i] = -1;
        if (c->ix.rec[i].coords_offset < 0)
            continue;
        size_t n = 3 * (size_t)c->ix.rec[i].n_nodes + 3;
        if (pk_cat_grow((void **)&buf, &cap, n, sizeof *buf) ||
            pk_cat_read_rows(c->h.coords, H5T_NATIVE_DOUBLE, (size_t)c->ix.rec[i].coords_offset, n,
                             buf, why) ||
            pk_cat_write_rows(dst, H5T_NATIVE_DOUBLE, used, n, buf, why)) {
            free(buf);
            return -1;
        }
        new_off[i] = (int64_t)used;
        used += n;
    }
    free(buf);
    return (int64_t)used;
}

size_t pk_cat_coords_used(const pk_catalog *c)
{
    size_t n = 0;
    for (size_t i = 0; i < c->ix.n_rec; i++)
        if (c->ix.rec[i].coords_offset >= 0)
            n += 3 * (size_t)c->ix.rec[i].n_nodes + 3;
    return n;
}

/* The tables of a network (network.h) in the file being rewritten are copied into the new file
 * dst unchanged (H5Ocopy keeps their contiguous layout and reserved room), and the schema says
 * there is a network; so a catalog writer (enumerate --resume, the new minima of connect) keeps
 * the network. 0, or -1 with why. */
static int carry_network(const pk_catalog *c, hid_t dst, char *why)
{
    static const char *const tables[] = {"/saddles", "/saddle_coords", "/minima_ln_prod",
                                         "/network_committed"};
    if (c->h.file < 0 || !pk_h5_path_exists(c->h.file, "/saddles"))
        return 0;
    for (size_t i = 0; i < sizeof tables / sizeof tables[0]; i++)
        if (!pk_h5_path_exists(c->h.file, tables[i]) ||
            H5Ocopy(c->h.file, tables[i], dst, tables[i], H5P_DEFAULT, H5P_DEFAULT) < 0) {
            pk_cat_why_h5(why);
            if (why && !why[0])
                snprintf(why, WHY_LEN, "cannot copy the network table %s", tables[i]);
            return -1;
        }
    int schema = PK_CATALOG_SCHEMA_NETWORK;
    if (H5LTset_attribute_int(dst, "/", "schema_version", &schema, 1) < 0) {
        pk_cat_why_h5(why);
        return -1;
    }
    return 0;
}

/* Write the committed content into a new file at c->tmp_path with the given room (compact: exact
 * sizes, chunked and compressed), then rename it over c->path and reopen it for writing (or keep
 * nothing open when compact). On failure the old file and c are unchanged. */
static int rewrite(pk_catalog *c, room rm, int compact, pk_err *err)
{
    char detail[WHY_LEN] = "";
    unlink(c->tmp_path);
    int64_t *new_off = malloc((c->ix.n_rec + 1) * sizeof *new_off);
    if (!new_off)
        return pk_err_set(err, PK_ENOMEM, "out of memory rewriting '%s'", c->path);
    hid_t fapl = pk_cat_file_access_plist();
    /* the new file is built in memory; its size is about that of its tables (compact: less) */
    double expect = 65536.0 + (double)rm.rec * (double)H5Tget_size(c->t_rec_file) +
                    (double)rm.min * (double)H5Tget_size(c->t_min_file) +
                    (double)rm.imp * (double)H5Tget_size(c->t_imp_file) +
                    (double)rm.coords * sizeof(double) + (double)rm.text;
    hid_t mfapl = pk_h5_memory_fapl(fapl, expect < 1073741824.0 ? (size_t)expect : (size_t)1 << 30);
    h5set n;
    h5set_init(&n);
    int stage_ok = 0;
    const char *what = "create";
    n.file = mfapl >= 0 ? H5Fcreate(c->tmp_path, H5F_ACC_TRUNC, H5P_DEFAULT, mfapl) : -1;
    if (mfapl >= 0)
        H5Pclose(mfapl);
    if (n.file < 0) {
        pk_cat_why_h5(detail);
        goto fail;
    }
    what = "write";
    if (!write_run_attrs(n.file, c, detail))
        goto fail;
    if ((n.rec = make_dataset(n.file, "/records", c->t_rec_file, rm.rec, compact, 64, 0, detail)) <
            0 ||
        (n.min = make_dataset(n.file, "/minima", c->t_min_file, rm.min, compact, 1024, 0, detail)) <
            0 ||
        (n.imp = make_dataset(n.file, "/impurities", c->t_imp_file, rm.imp, compact, 1024, 1,
                              detail)) < 0 ||
        (n.coords = make_dataset(n.file, "/coords", H5T_IEEE_F64LE, rm.coords, compact, 8192, 1,
                                 detail)) < 0 ||
        (n.text = make_dataset(n.file, "/text", H5T_STD_U8LE, rm.text, compact, 16384, 0, detail)) <
            0 ||
        (n.commit = make_dataset(n.file, "/committed", H5T_STD_I32LE, 2, 0, 2, 0, detail)) < 0)
        goto fail;
    haddr_t caddr = H5Dget_offset(n.commit);
    if (caddr == HADDR_UNDEF || caddr % 8 != 0) {
        snprintf(detail, sizeof detail, "/committed is not 8-byte aligned");
        goto fail;
    }
    int64_t used = copy_coords(c, n.coords, new_off, detail);
    if (used < 0)
        goto fail;
    /* records carry the new coordinate offsets: write a patched copy in blocks */
    rec_row block[64];
    for (size_t i = 0; i < c->ix.n_rec; i += 64) {
        size_t nb = c->ix.n_rec - i < 64 ? c->ix.n_rec - i : 64;
        memcpy(block, &c->ix.rec[i], nb * sizeof *block);
        for (size_t q = 0; q < nb; q++)
            block[q].coords_offset = new_off[i + q];
        if (pk_cat_write_rows(n.rec, c->t_rec_mem, i, nb, block, detail))
            goto fail;
    }
    int32_t counts[2] = {(int32_t)c->ix.n_rec, (int32_t)c->ix.n_min};
    if (pk_cat_write_rows(n.min, c->t_min_mem, 0, c->ix.n_min, c->ix.min, detail) ||
        pk_cat_write_rows(n.imp, c->t_imp_mem, 0, c->ix.n_imp, c->ix.imp, detail) ||
        pk_cat_write_rows(n.text, H5T_NATIVE_UCHAR, 0, c->ix.n_text, c->ix.text, detail) ||
        pk_cat_write_rows(n.commit, H5T_NATIVE_INT32, 0, 2, counts, detail))
        goto fail;
    if (carry_network(c, n.file, detail) != 0)
        goto fail;
    /* -- the image goes to the disk by pucker's own writes (h5_internal.h) -- */
    what = "write";
    hid_t nf = n.file;
    n.file = -1;
    pk_cat_h5set_close(&n);
    int wrote = -1;
    if (H5Fflush(nf, H5F_SCOPE_LOCAL) < 0) /* into the image: H5Fget_file_image does not */
        pk_cat_why_h5(detail);
    else
        wrote = pk_h5_write_image(nf, c->tmp_path, c->opts.sync, detail, sizeof detail);
    H5Fclose(nf);
    if (wrote != 0)
        goto fail;
    stage_ok = 1;
    if (rename(c->tmp_path, c->path) != 0) {
        int e = errno;
        unlink(c->tmp_path);
        free(new_off);
        H5Pclose(fapl);
        return pk_err_set(err, PK_EIO, "cannot rename the rewritten catalog into '%s': %s", c->path,
                          strerror(e));
    }
    if (c->opts.sync)
        pk_sync_dir_of(c->path);
    /* the new file is in place: switch to it */
    for (size_t i = 0; i < c->ix.n_rec; i++)
        c->ix.rec[i].coords_offset = new_off[i];
    c->n_coords = (size_t)used;
    free(new_off);
    pk_cat_h5set_close(&c->h);
    c->f_rec = rm.rec;
    c->f_min = rm.min;
    c->f_imp = rm.imp;
    c->f_coords = rm.coords;
    c->f_text = rm.text;
    if (!compact) {
        h5set h;
        h5set_init(&h);
        h.file = H5Fopen(c->path, H5F_ACC_RDWR, fapl);
        if (h.file >= 0) {
            h.rec = H5Dopen2(h.file, "/records", H5P_DEFAULT);
            h.min = H5Dopen2(h.file, "/minima", H5P_DEFAULT);
            h.imp = H5Dopen2(h.file, "/impurities", H5P_DEFAULT);
            h.coords = H5Dopen2(h.file, "/coords", H5P_DEFAULT);
            h.text = H5Dopen2(h.file, "/text", H5P_DEFAULT);
            h.commit = H5Dopen2(h.file, "/committed", H5P_DEFAULT);
        }
        H5Pclose(fapl);
        if (h.file < 0 || h.rec < 0 || h.min < 0 || h.imp < 0 || h.coords < 0 || h.text < 0 ||
            h.commit < 0) {
            pk_cat_h5set_close(&h);
            c->broken = 1;
            return pk_err_set(err, PK_EIO, "cannot reopen the rewritten catalog '%s': %s", c->path,
                              pk_h5_error_detail(detail, sizeof detail));
        }
        c->h = h;
    } else {
        H5Pclose(fapl);
    }
    return PK_OK;
fail:
    if (!detail[0])
        snprintf(detail, sizeof detail, "unknown HDF5 error");
    pk_cat_h5set_close(&n);
    if (fapl >= 0)
        H5Pclose(fapl);
    if (!stage_ok)
        unlink(c->tmp_path);
    free(new_off);
    return pk_err_set(err, PK_EIO,
                      "cannot %s '%s' (the new copy of catalog '%s'): %s (disk full or file "
                      "size limit?); the catalog is unchanged",
                      what, c->tmp_path, c->path, detail);
}

static size_t room_for(size_t used, size_t want, size_t floor)
{
    size_t r = floor;
    while (r < want || r < 2 * used) {
        if (r > SIZE_MAX / 4)
            return want > used ? want : used;
        r *= 2;
    }
    return r;
}

static pk_catalog *open_writer(const char *path, const pk_catalog_params *p, pk_catalog_mode mode,
                               const pk_catalog_opts *opts, int mixed, int take_lock, pk_err *err)
{
    if (!path || !*path) {
        pk_err_set(err, PK_EINVAL, "no catalog file name given");
        return NULL;
    }
    if (pk_catalog_params_check(p, err) != PK_OK)
        return NULL;
    if (mode != PK_CATALOG_CREATE && mode != PK_CATALOG_RESUME && mode != PK_CATALOG_REPLACE) {
        pk_err_set(err, PK_EINVAL, "unknown catalog open mode %d", (int)mode);
        return NULL;
    }
    pk_catalog *c = pk_cat_new(path);
    if (!c) {
        pk_err_set(err, PK_ENOMEM, "out of memory opening '%s'", path);
        return NULL;
    }
    pk_err e;
    pk_err_clear(&e);
    if (opts)
        c->opts = *opts;
    if (c->opts.initial_capacity < 1)
        c->opts.initial_capacity = 1;
    if (take_lock && lock_acquire(c, &e) != PK_OK)
        goto fail;
    unlink(c->tmp_path); /* a copy left by a writer killed while rewriting */
    struct stat st;
    int exists = stat(path, &st) == 0;
    if (exists && mode == PK_CATALOG_CREATE) {
        pk_err_set(&e, PK_EINVAL,
                   "catalog '%s' already exists; refusing to overwrite it (resume it, replace it "
                   "explicitly, or choose another file)",
                   path);
        goto fail;
    }
    if (exists && mode == PK_CATALOG_RESUME) {
        if (pk_cat_open_existing(c, &e) != PK_OK) {
            char m[256];
            snprintf(m, sizeof m, "%s", e.msg);
            pk_err_set(&e, e.code, "cannot resume: %s", m);
            goto fail;
        }
        /* a network (network.h) is carried over by every rewrite (carry_network); the minima
           added here are minima of the network without saddles yet */
        char what[200];
        if (pk_catalog_params_diff(&c->params, p, PK_PARAMS_RESUME, what, sizeof what) > 0) {
            pk_err_set(&e, PK_EINVAL,
                       "catalog '%s' holds a run with other parameters: %s (file vs now); "
                       "refusing to continue it",
                       path, what);
            goto fail;
        }
        if (c->mixed != mixed) {
            pk_err_set(&e, PK_EINVAL,
                       "catalog '%s' holds records of several parameter sets (a forced merge); "
                       "refusing to continue it",
                       path);
            goto fail;
        }
    }
    c->params = *p;
    c->mixed = mixed;
    c->writable = 1;
    snprintf(c->writer_version, sizeof c->writer_version, "%s", PUCKER_VERSION);
    size_t n0 = c->opts.initial_capacity;
    room rm = {room_for(c->ix.n_rec, n0, n0), room_for(c->ix.n_min, n0, n0),
               room_for(c->ix.n_imp, MIN_HEAP, MIN_HEAP), room_for(c->n_coords, MIN_HEAP, MIN_HEAP),
               room_for(c->ix.n_text, MIN_HEAP, MIN_HEAP)};
    if (rewrite(c, rm, 0, &e) != PK_OK)
        goto fail;
    return c;
fail:
    H5Eclear2(H5E_DEFAULT);
    if (err)
        *err = e;
    pk_catalog_destroy(c);
    return NULL;
}

pk_catalog *pk_cat_open_writer(const char *path, const pk_catalog_params *p, pk_catalog_mode mode,
                               const pk_catalog_opts *opts, int mixed, pk_err *err)
{
    return open_writer(path, p, mode, opts, mixed, 1, err);
}

pk_catalog *pk_cat_open_writer_held(const char *path, const pk_catalog_params *p,
                                    const pk_catalog_opts *opts, int mixed, pk_err *err)
{
    return open_writer(path, p, PK_CATALOG_RESUME, opts, mixed, 0, err);
}

pk_catalog *pk_catalog_open(const char *path, const pk_catalog_params *p, pk_catalog_mode mode,
                            const pk_catalog_opts *opts, pk_err *err)
{
    pk_h5_quiet_state q = pk_h5_quiet_begin();
    pk_catalog *c = pk_cat_open_writer(path, p, mode, opts, 0, err);
    pk_h5_quiet_end(q);
    return c;
}

int pk_catalog_close(pk_catalog *c, pk_err *err)
{
    if (!c)
        return PK_OK;
    pk_h5_quiet_state q = pk_h5_quiet_begin();
    int rc = PK_OK;
    if (c->writable && c->broken) {
        rc = pk_err_set(err, PK_EIO,
                        "catalog '%s' was left uncompacted after an earlier failed write; reopen "
                        "it to check it",
                        c->path);
    } else if (c->writable) {
        room rm = {c->ix.n_rec, c->ix.n_min, c->ix.n_imp, c->n_coords, c->ix.n_text};
        pk_err e;
        rc = rewrite(c, rm, 1, &e);
        if (rc != PK_OK)
            pk_err_set(err, rc, "catalog '%s' stays valid but uncompacted: %s", c->path, e.msg);
    }
    pk_catalog_destroy(c);
    pk_h5_quiet_end(q);
    return rc;
}

int pk_cat_append_row(pk_catalog *c, rec_row *r, const char *const strs[5],
                      const pk_catalog_impurity *imps, const double *x, pk_catalog_added *out,
                      pk_err *err)
{
    char detail[WHY_LEN] = "";
    size_t ni = (size_t)r->n_impurities, nd = 3 * (size_t)r->n_nodes + 3;
    int ok = strcmp(r->status, "ok") == 0;
    if (c->ix.n_rec + 1 > (size_t)MAX_ROWS)
        return pk_err_set(err, PK_EINVAL, "catalog '%s' is full (%ld records)", c->path, MAX_ROWS);
    if (pk_cat_index_reserve(&c->ix, c->ix.n_rec + 1, c->ix.n_min + 1) ||
        pk_cat_grow((void **)&c->ix.imp, &c->ix.cap_imp, c->ix.n_imp + ni + 1, sizeof *c->ix.imp))
        return pk_err_set(err, PK_ENOMEM, "out of memory appending to '%s'", c->path);
    /* -- which minimum, and the same start with the other method (catalog_index.c) -- */
    pk_cat_index_place(&c->ix, r, strs[0], strs[3], &c->params);
    /* -- room in the file -- */
    size_t text_len = c->ix.n_text;
    size_t need_text = 0;
    for (int q = 0; q < 5; q++)
        need_text += strlen(strs[q] ? strs[q] : "") + 1;
    int keep_coords = x && (r->new_minimum || !ok);
    size_t need_coords = keep_coords ? nd : 0;
    if (c->ix.n_rec + 1 > c->f_rec || c->ix.n_min + (size_t)r->new_minimum > c->f_min ||
        c->ix.n_imp + ni > c->f_imp || c->n_coords + need_coords > c->f_coords ||
        c->ix.n_text + need_text > c->f_text) {
        room rm = {
            room_for(c->ix.n_rec, c->ix.n_rec + 1, c->f_rec ? c->f_rec : 1),
            room_for(c->ix.n_min, c->ix.n_min + 1, c->f_min ? c->f_min : 1),
            room_for(c->ix.n_imp, c->ix.n_imp + ni, c->f_imp ? c->f_imp : MIN_HEAP),
            room_for(c->n_coords, c->n_coords + need_coords, c->f_coords ? c->f_coords : MIN_HEAP),
            room_for(c->ix.n_text, c->ix.n_text + need_text, c->f_text ? c->f_text : MIN_HEAP)};
        int rc = rewrite(c, rm, 0, err);
        if (rc != PK_OK)
            return rc;
    }
    /* -- pending rows beyond the committed counts -- */
    int64_t *offs[5] = {&r->start_key, &r->initial_pattern, &r->final_pattern, &r->final_key,
                        &r->message};
    for (int q = 0; q < 5; q++) {
        int64_t o = pk_cat_text_put(&c->ix, &text_len, strs[q]);
        if (o < 0)
            return pk_err_set(err, PK_ENOMEM, "out of memory appending to '%s'", c->path);
        *offs[q] = o;
    }
    r->impurity_offset = (int64_t)c->ix.n_imp;
    r->coords_offset = keep_coords ? (int64_t)c->n_coords : -1;
    memcpy(c->ix.imp + c->ix.n_imp, imps, ni * sizeof *imps);
    min_row mrow = {(int64_t)c->ix.n_rec, r->energy_per_impurity, r->is_minimum};
    const char *what = "write";
    if (pk_cat_write_rows(c->h.rec, c->t_rec_mem, c->ix.n_rec, 1, r, detail) ||
        (r->new_minimum &&
         pk_cat_write_rows(c->h.min, c->t_min_mem, c->ix.n_min, 1, &mrow, detail)) ||
        pk_cat_write_rows(c->h.imp, c->t_imp_mem, c->ix.n_imp, ni, imps, detail) ||
        (keep_coords &&
         pk_cat_write_rows(c->h.coords, H5T_NATIVE_DOUBLE, c->n_coords, nd, x, detail)) ||
        pk_cat_write_rows(c->h.text, H5T_NATIVE_UCHAR, c->ix.n_text, text_len - c->ix.n_text,
                          c->ix.text + c->ix.n_text, detail) ||
        flush_file(c->h.file, c->opts.sync, detail))
        goto fail;
    /* -- commit: one aligned 8-byte write -- */
    int32_t counts[2] = {(int32_t)(c->ix.n_rec + 1),
                         (int32_t)(c->ix.n_min + (size_t)r->new_minimum)};
    what = "commit";
    if (pk_cat_write_rows(c->h.commit, H5T_NATIVE_INT32, 0, 2, counts, detail) ||
        flush_file(c->h.file, c->opts.sync, detail)) {
        c->broken = 1; /* the counts on disk may or may not have moved */
        goto fail;
    }
    size_t i = c->ix.n_rec;
    c->n_coords += need_coords;
    if (pk_cat_index_commit(&c->ix, r, &mrow, text_len))
        return pk_err_set(err, PK_ENOMEM, "out of memory indexing '%s'", c->path);
    if (out) {
        out->record = i;
        out->minimum = r->minimum;
        out->is_new_minimum = r->new_minimum;
        out->other_method = r->other_method;
        out->disagrees = r->disagrees;
    }
    return PK_OK;
fail:
    if (!detail[0])
        snprintf(detail, sizeof detail, "unknown HDF5 error");
    return pk_err_set(err, PK_EIO, "cannot %s record %zu of catalog '%s': %s%s", what, c->ix.n_rec,
                      c->path, detail,
                      c->broken ? " (the catalog must be reopened)"
                                : "; the records before it are intact");
}
