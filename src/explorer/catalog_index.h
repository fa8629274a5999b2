/* Library-private: the in-memory index of a catalog. It owns the committed rows (records, minima,
 * impurity rows, the text heap) and what is derived from them: the chains of records by start and
 * of minima by final key (string hash maps), the records of each minimum, the other-method links
 * and the disagreement and Hessian flags. Pure logic: no HDF5, no files (tests/test_catalog.c
 * drives it directly). The file protocol (catalog_file.c) decides when a row is committed. */
#ifndef PUCKER_CATALOG_INDEX_H
#define PUCKER_CATALOG_INDEX_H

#include <stddef.h>
#include <stdint.h>

#include "explorer/catalog_schema.h"

/* Open-addressing map: key (a text offset) -> head of a chain of rows. */
typedef struct {
    int64_t key;  /* offset into the index's text, -1 = empty slot */
    int64_t head; /* first row of the chain */
} cat_slot;

typedef struct {
    cat_slot *s;
    size_t cap, n; /* cap is a power of two */
} cat_strmap;

/* Derived per record. */
typedef struct {
    int64_t next_start;  /* next (older) record of the same start, -1 */
    int64_t next_in_min; /* next record of the same minimum, -1 */
    int64_t other;       /* record of the same start with the other method, -1 */
    int disagrees;       /* flagged against its other-method record */
} cat_rec_links;

/* Derived per minimum. */
typedef struct {
    int64_t first, last; /* its first and latest record */
    int64_t next_key;    /* next minimum with the same final key, -1 */
    size_t count;        /* records that ended in it */
    int flags;           /* PK_MIN_* */
    int seen;            /* Hessian verdicts seen: 1 minimum, 2 not, 3 both */
} cat_min_links;

typedef struct {
    rec_row *rec;      /* n_rec committed rows (room for cap_rec) */
    cat_rec_links *rl; /* one per row of rec */
    size_t n_rec, cap_rec;
    min_row *min;      /* n_min committed rows (room for cap_min) */
    cat_min_links *ml; /* one per row of min */
    size_t n_min, cap_min;
    pk_catalog_impurity *imp; /* per-impurity rows, record r's at its impurity_offset */
    size_t n_imp, cap_imp;
    char *text; /* NUL-terminated strings, n_text bytes committed */
    size_t n_text, cap_text;
    size_t n_failures; /* committed records without a minimum */
    cat_strmap starts, finals;
} cat_index;

/* Free everything an index holds and zero it (a zeroed index is empty and valid). */
void pk_cat_index_free(cat_index *ix);

/* Grow *p (capacity *cap elements of size elem) to hold need elements, doubling. 0 or -1. */
int pk_cat_grow(void **p, size_t *cap, size_t need, size_t elem);

/* Room for need_rec records and need_min minima (rows and links). 0 or -1 (out of memory). */
int pk_cat_index_reserve(cat_index *ix, size_t need_rec, size_t need_min);

/* Put s ("" for NULL) into the text at *len (pending until n_text moves past it) and advance
 * *len. Returns its offset, or -1 on allocation failure. */
int64_t pk_cat_text_put(cat_index *ix, size_t *len, const char *s);
const char *pk_cat_text(const cat_index *ix, int64_t off);

/* Decide where a new row r goes (r's method, status, physics, energy_per_impurity and is_minimum
 * set): r->minimum, new_minimum (the minimum with final key `final_key`, the same physics and an
 * energy per impurity within p's tolerance, else a new one; -1 for failures), other_method (the
 * latest record of start `start` with the same physics and the other method) and disagrees. */
void pk_cat_index_place(const cat_index *ix, rec_row *r, const char *start, const char *final_key,
                        const pk_catalog_params *p);

/* Commit row r as record n_rec (its strings already put at n_text .. text_len, its impurity rows
 * at n_imp .. n_imp + n_impurities; mrow is its minimum row when r->new_minimum) and index it.
 * 0, or -1 (out of memory: the row is committed but the index is incomplete). */
int pk_cat_index_commit(cat_index *ix, const rec_row *r, const min_row *mrow, size_t text_len);

/* Add committed record i (and its minimum, if it is that minimum's first) to the derived
 * structures. 0 or -1 (out of memory). */
int pk_cat_index_add(cat_index *ix, size_t i);

/* Is (start, method) recorded with the physics of ph? */
int pk_cat_index_has(const cat_index *ix, const char *start, const char *method, const rec_row *ph);

#endif
