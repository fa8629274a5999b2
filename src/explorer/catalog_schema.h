/* Library-private: the rows of a catalog as stored (docs/catalog.md, schema 1), one struct per
 * compound dataset, and the field tables from which the HDF5 types are made. No HDF5 here: the
 * in-memory index (catalog_index.h) works on these rows without any file. */
#ifndef PUCKER_CATALOG_SCHEMA_H
#define PUCKER_CATALOG_SCHEMA_H

#include <stddef.h>
#include <stdint.h>

#include "pucker/catalog.h"

#define MAX_KEY 4095         /* longest key or message, bytes */
#define MAX_ROWS 2000000000L /* /committed holds int32 counts */
#define MAX_HEAP (1L << 34)  /* longest heap dataset we agree to read (elements) */
#define MIN_HEAP 4096        /* smallest room reserved in a heap dataset */

/* One row of /records. Strings are offsets into the catalog's text. */
typedef struct {
    int64_t start_key, initial_pattern, final_pattern, final_key, message; /* /text offsets */
    char method[8], status[16], stop[24];
    char lattice[8], imp_kind[8], omega0[8];
    int64_t array[2], cell[4];
    double eps, k, kappa_tilde, gamma;
    int64_t n_impurities, n_nodes;
    double energy, e_stretch, e_bend, energy_per_impurity;
    double rms_height, area, delta_area, max_grad, seconds;
    int64_t iterations, evaluations;
    int32_t is_minimum;
    double lowest_eigenvalue;
    int64_t n_negative;
    uint64_t seed;
    char pucker_version[16];
    int64_t impurity_offset, coords_offset;
    int64_t minimum;
    int32_t new_minimum;
    int64_t other_method;
    int32_t disagrees;
} rec_row;

/* One row of /minima. */
typedef struct {
    int64_t record;
    double energy_per_impurity;
    int32_t is_minimum;
} min_row;

typedef enum { F_I64, F_I32, F_U64, F_F64, F_STR, F_I64ARR } fkind;

typedef struct {
    const char *name;
    size_t off;
    fkind kind;
    size_t n; /* F_STR: bytes; F_I64ARR: elements */
} field;

/* The fields of /records, /minima and /impurities in file order (catalog_schema.c). */
extern const field pk_cat_rec_fields[];
extern const size_t pk_cat_n_rec_fields;
extern const field pk_cat_min_fields[];
extern const size_t pk_cat_n_min_fields;
extern const field pk_cat_imp_fields[];
extern const size_t pk_cat_n_imp_fields;

/* Names of stored enums back to values: 0, or -1 for an unknown name. */
int pk_cat_parse_status(const char *s, pk_rec_status *out);
int pk_cat_parse_stop(const char *s, pk_stop *out);
int pk_cat_parse_imp_kind(const char *s, pk_imp_kind *out);

/* Is there a NUL in s[0, cap)? */
int pk_cat_has_nul(const char *s, size_t cap);

/* -- physics of a record: what must agree for two records to be the same state -- */

/* Same lattice, impurity kind and array, Omega0 convention, eps, k, kappa_tilde and gamma. */
int pk_cat_same_physics(const rec_row *a, const rec_row *b);
/* Copy the physics fields of run parameters p into row r. */
void pk_cat_physics_of_params(const pk_catalog_params *p, rec_row *r);
/* Energies per impurity a and b are one state under p's dedup tolerances. */
int pk_cat_within_tol(double a, double b, const pk_catalog_params *p);

#endif
