/* Library-private HDF5 routines shared by the storage modules (store.c: state files, catalog*.c:
 * catalogs of minima). Nothing else in the library includes hdf5.h. These routines keep HDF5's
 * own error printing quiet during pucker's calls and turn what HDF5 knows about a failure into
 * text for pk_err. */
#ifndef PUCKER_H5_INTERNAL_H
#define PUCKER_H5_INTERNAL_H

#include <errno.h>
#include <fcntl.h>
#include <hdf5.h>
#include <hdf5_hl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* HDF5 prints its error stack to stderr by default; a library must not print, nor take that
 * printing away from a host program that uses HDF5 itself. Every public entry point that calls
 * HDF5 saves the caller's handler, silences it, and restores it before returning:
 *     pk_h5_quiet_state q = pk_h5_quiet_begin();  ...  pk_h5_quiet_end(q);
 * Nested pairs are harmless (the inner one saves and restores "off"). */
typedef struct {
    H5E_auto2_t func;
    void *data;
} pk_h5_quiet_state;

static inline pk_h5_quiet_state pk_h5_quiet_begin(void)
{
    pk_h5_quiet_state s = {NULL, NULL};
    if (H5Eget_auto2(H5E_DEFAULT, &s.func, &s.data) < 0)
        s.func = NULL;
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
    return s;
}

static inline void pk_h5_quiet_end(pk_h5_quiet_state s)
{
    H5Eset_auto2(H5E_DEFAULT, s.func, s.data);
}

/* Open attribute `name` of object `obj` if it exists, is of class cls and holds exactly n
 * elements (a scalar counts as one). Returns the attribute id (caller closes) or -1. Checking
 * the shape first matters: H5LTget_attribute_* write as many elements as the file holds. */
static inline hid_t pk_h5_attr_open(hid_t f, const char *obj, const char *name, H5T_class_t cls,
                                    hssize_t n)
{
    if (H5Aexists_by_name(f, obj, name, H5P_DEFAULT) <= 0)
        return -1;
    hid_t a = H5Aopen_by_name(f, obj, name, H5P_DEFAULT, H5P_DEFAULT);
    if (a < 0)
        return -1;
    hid_t t = H5Aget_type(a), sp = H5Aget_space(a);
    int ok = t >= 0 && sp >= 0 && H5Tget_class(t) == cls && H5Sget_simple_extent_npoints(sp) == n;
    if (t >= 0)
        H5Tclose(t);
    if (sp >= 0)
        H5Sclose(sp);
    if (!ok) {
        H5Aclose(a);
        return -1;
    }
    return a;
}

/* Read a numeric attribute of exactly n elements of class cls (H5T_INTEGER or H5T_FLOAT) into
 * out, converted to mem_type (e.g. H5T_NATIVE_DOUBLE). Returns 0 or -1. */
static inline int pk_h5_read_num_attr(hid_t f, const char *obj, const char *name, H5T_class_t cls,
                                      hid_t mem_type, void *out, hssize_t n)
{
    hid_t a = pk_h5_attr_open(f, obj, name, cls, n);
    if (a < 0)
        return -1;
    int rc = H5Aread(a, mem_type, out) < 0 ? -1 : 0;
    H5Aclose(a);
    return rc;
}

/* Read the string attribute `name` of object `obj` into out (capacity cap, NUL-terminated).
 * Fixed-length and variable-length strings (as h5py writes them) are both accepted. Returns 0,
 * or -1 when it is missing, not a single string or too long. */
static inline int pk_h5_read_string_attr(hid_t f, const char *obj, const char *name, char *out,
                                         size_t cap)
{
    if (cap == 0)
        return -1;
    memset(out, 0, cap);
    hid_t a = pk_h5_attr_open(f, obj, name, H5T_STRING, 1);
    if (a < 0)
        return -1;
    hid_t t = H5Aget_type(a), mt = H5Tcopy(H5T_C_S1);
    int rc = -1;
    if (t >= 0 && mt >= 0 && H5Tis_variable_str(t) > 0) {
        char *p = NULL;
        if (H5Tset_size(mt, H5T_VARIABLE) >= 0 && H5Aread(a, mt, &p) >= 0 && p) {
            if (strlen(p) + 1 <= cap) {
                memcpy(out, p, strlen(p) + 1);
                rc = 0;
            }
            H5free_memory(p);
        }
    } else if (t >= 0 && mt >= 0) {
        size_t sz = H5Tget_size(t);
        if (sz > 0 && sz + 1 <= cap && H5Tset_size(mt, sz + 1) >= 0 &&
            H5Tset_strpad(mt, H5T_STR_NULLTERM) >= 0 && H5Aread(a, mt, out) >= 0)
            rc = 0;
    }
    out[cap - 1] = '\0';
    if (mt >= 0)
        H5Tclose(mt);
    if (t >= 0)
        H5Tclose(t);
    H5Aclose(a);
    return rc;
}

/* Does every component of an absolute path exist (H5Lexists needs the parents to exist)? */
static inline int pk_h5_path_exists(hid_t f, const char *path)
{
    char buf[256];
    size_t len = strlen(path);
    if (len >= sizeof buf)
        return 0;
    for (size_t i = 1; i <= len; i++)
        if (path[i] == '/' || path[i] == '\0') {
            memcpy(buf, path, i);
            buf[i] = '\0';
            if (H5Lexists(f, buf, H5P_DEFAULT) <= 0)
                return 0;
        }
    return 1;
}

/* Dimensions of a numeric dataset of rank want_rank. Returns 0, or -1 when it is missing, of
 * another rank or not integer/float. */
static inline int pk_h5_dataset_dims(hid_t f, const char *name, int want_rank, hsize_t *dims)
{
    int rank;
    if (!pk_h5_path_exists(f, name))
        return -1;
    if (H5LTget_dataset_ndims(f, name, &rank) < 0 || rank != want_rank)
        return -1;
    H5T_class_t cls;
    size_t sz;
    if (H5LTget_dataset_info(f, name, dims, &cls, &sz) < 0)
        return -1;
    return (cls == H5T_FLOAT || cls == H5T_INTEGER) ? 0 : -1;
}

/* -- the reason behind the latest HDF5 failure of this thread -- */

typedef struct {
    char *buf;
    size_t cap;
    int done;
} pk_h5_walk;

/* Walking upward, the first entry is the innermost call, the one that saw the cause. The POSIX
 * driver puts the system's message in "error message = '...'"; that is what a user can act on
 * (e.g. "No space left on device", "File too large"). */
static inline herr_t pk_h5_walk_cb(unsigned n, const H5E_error2_t *e, void *data)
{
    (void)n;
    pk_h5_walk *w = data;
    if (w->done || !e->desc)
        return 0;
    const char *s = e->desc, *q = strstr(s, "error message = '");
    size_t len;
    if (q) {
        s = q + strlen("error message = '");
        const char *end = strchr(s, '\'');
        len = end ? (size_t)(end - s) : strlen(s);
    } else {
        len = strlen(s);
    }
    if (len > 120)
        len = 120;
    snprintf(w->buf, w->cap, "%.*s", (int)len, s);
    w->done = 1;
    return 0;
}

/* Copy a short description of the innermost error on this thread's HDF5 error stack into buf
 * ("unknown HDF5 error" when the stack is empty), then clear the stack. Returns buf. */
static inline const char *pk_h5_error_detail(char *buf, size_t cap)
{
    pk_h5_walk w = {buf, cap, 0};
    if (cap)
        buf[0] = '\0';
    H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, pk_h5_walk_cb, &w);
    H5Eclear2(H5E_DEFAULT);
    if (!w.done)
        snprintf(buf, cap, "unknown HDF5 error");
    return buf;
}

/* -- whole files built in memory, written by pucker -- */

/* HDF5 1.10.8 cannot recover from a failed write while closing a file: the failed H5Fclose leaves
 * a half-closed file behind, and the library's own clean-up at exit then crashes on it (seen
 * under `ulimit -f`). So whole files (catalog rewrites, state files) are built in memory with
 * the core driver and their image written here with plain POSIX calls, whose errors (EFBIG,
 * ENOSPC, EIO) pucker reports itself. base: access properties to copy (may be -1);
 * expected_bytes: a guess at the file's size (0 if unknown). */
static inline hid_t pk_h5_memory_fapl(hid_t base, size_t expected_bytes)
{
    /* the memory grows by this much at a time: the expected size avoids repeated copies */
    size_t increment = expected_bytes > ((size_t)1 << 20) ? expected_bytes : (size_t)1 << 20;
    hid_t p = base >= 0 ? H5Pcopy(base) : H5Pcreate(H5P_FILE_ACCESS);
    if (p >= 0 && H5Pset_fapl_core(p, increment, 0) < 0) {
        H5Pclose(p);
        return -1;
    }
    return p;
}

/* Write the image of the in-memory file f to path (created or truncated), fsync'ed when sync.
 * Returns 0, or -1 with the reason in why (cap bytes; -2 when it is a lack of memory); a partial
 * file is left for the caller to remove. f stays open: closing a file in memory cannot fail for
 * want of room. */
static inline int pk_h5_write_image(hid_t f, const char *path, int sync, char *why, size_t cap)
{
    ssize_t n = H5Fget_file_image(f, NULL, 0);
    if (n < 0) {
        pk_h5_error_detail(why, cap);
        return -1;
    }
    unsigned char *buf = malloc(n > 0 ? (size_t)n : 1);
    if (!buf) {
        snprintf(why, cap, "out of memory for a %zd-byte file image", n);
        return -2;
    }
    if (H5Fget_file_image(f, buf, (size_t)n) != n) {
        pk_h5_error_detail(why, cap);
        free(buf);
        return -1;
    }
    int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
    int rc = fd < 0 ? -1 : 0;
    for (size_t done = 0; rc == 0 && done < (size_t)n;) {
        ssize_t w = write(fd, buf + done, (size_t)n - done);
        if (w > 0)
            done += (size_t)w;
        else if (w < 0 && errno != EINTR)
            rc = -1;
        else if (w == 0) { /* no progress and no error: treat as a full device */
            errno = ENOSPC;
            rc = -1;
        }
    }
    if (rc == 0 && sync && fsync(fd) != 0)
        rc = -1;
    if (rc != 0)
        snprintf(why, cap, "%s", strerror(errno));
    if (fd >= 0 && close(fd) != 0 && rc == 0) {
        snprintf(why, cap, "%s", strerror(errno));
        rc = -1;
    }
    free(buf);
    return rc;
}

/* fsync the directory holding path, which makes a rename into it durable; nothing to do if the
 * system refuses. */
static inline void pk_sync_dir_of(const char *path)
{
    const char *slash = strrchr(path, '/');
    char dir[4096];
    if (!slash)
        snprintf(dir, sizeof dir, ".");
    else if (slash == path)
        snprintf(dir, sizeof dir, "/");
    else
        snprintf(dir, sizeof dir, "%.*s", (int)(slash - path), path);
    int fd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd >= 0) {
        fsync(fd);
        close(fd);
    }
}

#endif
