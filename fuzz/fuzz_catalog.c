/* libFuzzer harness: the catalog reader on hostile files. Input: the bytes of a file, read from
 * memory as an HDF5 file image (the core driver: no file on disk, ~100x the executions per second
 * of writing each input to /tmp) by the same checks as pk_catalog_open_read. Every reader entry
 * point must either refuse the file with a message (PK_EFORMAT) or read it consistently;
 * nothing may crash, read out of bounds, or leave an HDF5 object open. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include <hdf5.h>

#include "explorer/catalog_internal.h"
#include "pucker/catalog.h"

int LLVMFuzzerInitialize(int *argc, char ***argv);

/* HDF5's free lists keep at most 64 KiB per list by default, so its ~0.6 MB metadata-cache
 * struct was given back and allocated (fresh pages, zeroed) on every file open: the largest cost
 * per input. Without limits the blocks are reused (1.6 ms per input instead of 2.9 ms, measured).
 * This only changes how HDF5 recycles its own blocks; pucker's allocations are ASan's as ever. */
int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    H5set_free_list_limits(-1, -1, -1, -1, -1, -1);
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    pk_err err;
    pk_catalog *c = pk_cat_open_image(data, size, "fuzz.h5", &err);
    if (!c) {
        if (err.code == PK_OK || err.msg[0] == '\0')
            abort(); /* a refusal must say why */
    } else {
        size_t nr = pk_catalog_n_records(c), nm = pk_catalog_n_minima(c);
        for (size_t i = 0; i < nr && i < 64; i++) {
            pk_catalog_entry e;
            if (pk_catalog_get_record(c, i, &e, &err) == PK_OK && e.n_dof > 0 && e.n_dof < 100000) {
                double *x = malloc(e.n_dof * sizeof *x);
                pk_catalog_read_coords(c, i, x, e.n_dof, &err);
                free(x);
            }
        }
        for (size_t j = 0; j < nm && j < 64; j++) {
            pk_catalog_minimum mn;
            size_t recs[8];
            pk_catalog_get_minimum(c, j, &mn, &err);
            pk_catalog_minimum_records(c, j, recs, 8);
        }
        pk_catalog_destroy(c);
    }
    /* every HDF5 object pucker opened is closed again, refused or not */
    if (H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL) != 0)
        abort();
    return 0;
}
