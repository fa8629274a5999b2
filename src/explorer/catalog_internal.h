/* Library-private: the catalog handle and the routines its files share. catalog_schema.c (rows,
 * parameters), catalog_index.c (the in-memory index), catalog_file.c (the durable file protocol:
 * lock, reserved room, commit, fsync, rename), catalog_read.c (the reader of untrusted files),
 * catalog.c (appending and the accessors) and catalog_merge.c (merge). */
#ifndef PUCKER_CATALOG_INTERNAL_H
#define PUCKER_CATALOG_INTERNAL_H

#include <pthread.h>

#include "explorer/catalog_index.h"
#include "explorer/h5_internal.h"

/* The open HDF5 objects of a catalog file. */
typedef struct {
    hid_t file, rec, min, imp, coords, text, commit;
} h5set;

struct pk_catalog {
    char *path, *lock_path, *tmp_path;
    int writable, broken, lock_fd, has_mutex, mixed;
    pthread_mutex_t mutex;
    pk_catalog_params params;
    pk_catalog_opts opts;
    char writer_version[32];
    h5set h;
    hid_t t_rec_mem, t_rec_file, t_min_mem, t_min_file, t_imp_mem, t_imp_file;
    cat_index ix;    /* committed content */
    size_t n_coords; /* doubles used in /coords */
    /* reserved room in the file (writer) */
    size_t f_rec, f_min, f_imp, f_coords, f_text;
};

/* HDF5 API calls clear the error stack on entry, so the cause of a failure is copied out at once,
 * into `why` (WHY_LEN bytes, may be NULL; the first failure is kept). */
#define WHY_LEN 160
void pk_cat_why_h5(char *why);

/* -- catalog_file.c -- */

/* A new handle for path (nothing opened, no lock); NULL when out of memory. */
pk_catalog *pk_cat_new(const char *path);
void pk_cat_h5set_close(h5set *h);
/* File access properties of every catalog file (no HDF5 file locking, no sieve buffer, 8-byte
 * alignment); -1 on failure. */
hid_t pk_cat_file_access_plist(void);
/* Read or write rows [off, off + n) of the 1-D dataset d with memory type mtype. 0 or -1. */
int pk_cat_read_rows(hid_t d, hid_t mtype, size_t off, size_t n, void *buf, char *why);
int pk_cat_write_rows(hid_t d, hid_t mtype, size_t off, size_t n, const void *buf, char *why);
/* Doubles of /coords used by the committed records. */
size_t pk_cat_coords_used(const pk_catalog *c);
/* Open path as a writer (mode as pk_catalog_open; mixed marks a forced merge). */
pk_catalog *pk_cat_open_writer(const char *path, const pk_catalog_params *p, pk_catalog_mode mode,
                               const pk_catalog_opts *opts, int mixed, pk_err *err);
/* The one-writer lock of catalog path: lock_path (path + ".lock") created and flock'ed without
 * waiting, holding our pid for a second writer's message; taken again if its holder removed it
 * meanwhile. PK_OK with *fd_out set, or PK_EIO naming the file (and the holder's pid). */
int pk_cat_lock_take(const char *lock_path, const char *path, int *fd_out, pk_err *err);
/* Release a lock taken by pk_cat_lock_take (unlinked, then closed); *fd = -1. No-op if *fd < 0. */
void pk_cat_lock_release(const char *lock_path, int *fd);
/* pk_cat_open_writer in mode PK_CATALOG_RESUME for a caller that holds the lock file of path
 * already (the network's writer, catalog_saddles.c): no lock is taken or released. */
pk_catalog *pk_cat_open_writer_held(const char *path, const pk_catalog_params *p,
                                    const pk_catalog_opts *opts, int mixed, pk_err *err);
/* Write row r (its strings strs: start, initial, final, final key, message; its impurity rows;
 * its coordinates x or NULL) as the next record and commit it. r->minimum etc. are decided here.
 * Caller holds the mutex and validated everything. */
int pk_cat_append_row(pk_catalog *c, rec_row *r, const char *const strs[5],
                      const pk_catalog_impurity *imps, const double *x, pk_catalog_added *out,
                      pk_err *err);

/* -- catalog_read.c -- */

/* Read the existing catalog c->path into c (the untrusted-file reader). */
int pk_cat_open_existing(pk_catalog *c, pk_err *err);
/* Read a catalog from the bytes of a file in memory (size bytes at buf, copied; name for the
 * messages, or NULL), with the checks of pk_catalog_open_read and its errors. Read-only handle;
 * used by the fuzz harness, which so needs no file on disk. */
pk_catalog *pk_cat_open_image(const void *buf, size_t size, const char *name, pk_err *err);

#endif
