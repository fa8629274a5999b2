/* Catalogs of minima (HDF5, schema in docs/catalog.md): every relaxation of a run is one record
 * (start pattern, method, final pattern, energies, heights, Hessian verdict, ...); records that end
 * in the same state (same canonical final key, energy per impurity within a tolerance) share one
 * minimum, which keeps the relaxed coordinates. This is the metastable-state bookkeeping of the
 * paper's Sec. IV-V. A record is durable once pk_catalog_append returns: a killed run loses only
 * the relaxations in flight and leaves a readable file. One writer per file (a lock file). */
#ifndef PUCKER_CATALOG_H
#define PUCKER_CATALOG_H

#include <stddef.h>

#include "pucker/error.h"
#include "pucker/lattice.h"
#include "pucker/model.h"
#include "pucker/observe.h"
#include "pucker/relax.h"

#ifdef __cplusplus
extern "C" {
#endif

#define PK_CATALOG_FORMAT "pucker-catalog"
/* Schema 2 (this pucker): the compact layout's float tables use the shuffle filter before
 * deflate, and a shard's /run carries its shard and campaign. Schema 1 files stay readable. */
#define PK_CATALOG_SCHEMA 2

/* -- run parameters -- */

/* What identifies a run. A catalog stores them once (/run); a run may only continue (resume) a
 * catalog whose parameters are all equal, and `merge` refuses to mix catalogs that differ in the
 * physics or in the settings that change results (see pk_catalog_params_diff). */
typedef struct {
    char run_kind[32]; /* what made it: "enumerate", "candidates", "merge", ... */
    pk_lattice_kind lattice;
    pk_imp_kind imp_kind;  /* PK_IMP_ARRAY, PK_IMP_SINGLE or PK_IMP_NONE (no explicit sites) */
    long array_n, array_m; /* the impurity superlattice (n, m) of PK_IMP_ARRAY; else 0, 0 */
    double eps;            /* dilation (model.h) */
    double k;              /* spring constant, energy/a0^2 */
    double kappa_tilde;    /* discrete bending rigidity, energy */
    double gamma;          /* 4*Omega0*k/(3*kappa_tilde) in the convention below */
    pk_omega0_conv omega0; /* convention behind gamma */
    double grad_tol;       /* relaxation tolerance, k*a0 (relax.h) */
    long max_evals;        /* relaxation budget */
    double dz;             /* initial displacement of the impurities, a0 */
    unsigned long seed;    /* RNG seed of the run */
    char methods[32];      /* "fire", "lbfgs" or "fire,lbfgs" */
    char settings[256];    /* any other result-changing settings as text (e.g. "max_impurities=8"),
                              compared verbatim */
    double dedup_rtol; /* duplicates: |e_a - e_b| <= dedup_atol + dedup_rtol * max(|e_a|, |e_b|) */
    double dedup_atol; /*   on the energy per impurity (k*a0^2); defaults in docs/catalog.md */
    /* shards of a campaign (pk_explore_set_shard): slice shard_index of shard_count of the work
       list whose identity is campaign (16 hex digits); shard_count 0 and campaign "" for a
       catalog that is no shard */
    long shard_index, shard_count;
    char campaign[24];
} pk_catalog_params;

/* Defaults: run_kind "run", triangular, no impurities, eps 0.1, k 1, kappa_tilde 0, gamma 0,
 * linear Omega0, grad_tol 1e-9, max_evals 1000000, dz 0.1, seed 1, methods "fire,lbfgs",
 * settings "", dedup_rtol 1e-8, dedup_atol 1e-12. */
pk_catalog_params pk_catalog_params_default(void);

/* Check parameters (finite, eps > -1, k > 0, kappa_tilde >= 0, tolerances >= 0, no explicit sites,
 * strings NUL-terminated). PK_OK or PK_EINVAL naming the field. */
int pk_catalog_params_check(const pk_catalog_params *p, pk_err *err);

typedef enum {
    PK_PARAMS_RESUME = 0, /* every field counts */
    PK_PARAMS_MERGE = 1,  /* physics and result-changing settings; run_kind, seed, methods and the
                             shard ignored (pk_catalog_merge checks shards itself) */
} pk_params_scope;

/* Compare two parameter sets. Writes "eps (0.1 vs 0.05), gamma (...)" for each difference into
 * what (capacity cap, may be NULL) and returns the number of differing fields (0 = same). */
int pk_catalog_params_diff(const pk_catalog_params *a, const pk_catalog_params *b,
                           pk_params_scope scope, char *what, size_t cap);

/* -- records -- */

typedef enum {
    PK_REC_OK = 0,             /* relaxed to a stationary point (max |grad| < grad_tol) */
    PK_REC_NONFINITE = 1,      /* the energy or gradient became NaN/inf */
    PK_REC_NOT_CONVERGED = 2,  /* budget spent or stalled (relax.stop says which) */
    PK_REC_HESSIAN_FAILED = 3, /* the Hessian factorisation failed (not indefiniteness) */
    PK_REC_ERROR = 4,          /* any other failure of this work item (message says) */
} pk_rec_status;

/* "ok", "nonfinite", "not_converged", "hessian_failed", "error". */
const char *pk_rec_status_name(pk_rec_status s);

enum { PK_HESSIAN_UNCHECKED = -1 }; /* value of is_minimum when no Hessian check was made */

/* One finished work item, as handed to pk_catalog_append. All pointers are borrowed for the call.
 * Impurity arrays have pk_model_n_impurities entries, in the model's impurity order. */
typedef struct {
    const char *start_key;       /* required: the work item, e.g. the canonical key of the initial
                                    pattern (with its supercell); opaque, 1..4095 bytes */
    const char *initial_pattern; /* required: one '+', '-' or '0' per impurity */
    const char *final_pattern;   /* required for PK_REC_OK, else may be NULL */
    const char *final_key;       /* canonical key of the final pattern; required for PK_REC_OK */
    pk_method method;
    pk_rec_status status;
    const char *message;       /* what went wrong (failures), may be NULL */
    pk_relax_result relax;     /* as pk_relax returned it: energy, parts, max_grad, stop, counts */
    pk_observables obs;        /* pk_observe of the final state: rms_height, area, delta_area */
    const double *heights;     /* impurity heights (observe.h); may be NULL for failures */
    const double *imp_stretch; /* per-impurity stretching energy; may be NULL for failures */
    const double *imp_bend;    /* per-impurity bending energy; may be NULL for failures */
    int is_minimum;            /* Hessian verdict: 1 minimum, 0 not (saddle), or
                                  PK_HESSIAN_UNCHECKED */
    double lowest_eigenvalue;  /* lowest non-zero-mode eigenvalue; NaN if unchecked */
    long n_negative;           /* Hessian index (negative eigenvalues); -1 if unchecked */
    double seconds;            /* wall time of the whole work item; 0 = use relax.seconds */
    unsigned long seed;        /* RNG seed of this item (usually the run's) */
    const double *x;           /* final state, pk_model_n_dof doubles (model.h layout); kept for
                                  a new minimum and for failures; may be NULL for failures */
} pk_catalog_record;

/* A record with every field empty: status ok, Hessian unchecked (NaN, -1), NULL pointers. */
pk_catalog_record pk_catalog_record_default(void);

/* Per-impurity results of a record. */
typedef struct {
    double height;    /* relative to the boundary points of its cell, a0 (NaN if not stored) */
    double e_stretch; /* stretching energy of its Wigner-Seitz cell */
    double e_bend;    /* bending energy of its Wigner-Seitz cell */
} pk_catalog_impurity;

/* A stored record as read back. Strings and the impurity array are owned by the catalog and stay
 * valid until the next pk_catalog_append on it or its close. */
typedef struct {
    size_t index; /* record number, 0-based, in the order they were appended */
    const char *start_key, *initial_pattern, *final_pattern, *final_key, *message;
    pk_method method;
    pk_rec_status status;
    pk_stop stop;
    pk_lattice_kind lattice;
    pk_imp_kind imp_kind;
    long array_n, array_m;
    pk_cell cell; /* the periodic cell of this record's model */
    double eps, k, kappa_tilde, gamma;
    pk_omega0_conv omega0;
    size_t n_impurities, n_nodes, n_dof;
    double energy, e_stretch, e_bend, energy_per_impurity;
    double rms_height, area, delta_area, max_grad, seconds;
    long iterations, evaluations;
    int is_minimum; /* 1, 0 or PK_HESSIAN_UNCHECKED */
    double lowest_eigenvalue;
    long n_negative;
    unsigned long seed;
    const char *pucker_version;            /* version that relaxed it */
    const pk_catalog_impurity *impurities; /* n_impurities entries */
    long minimum;                          /* the minimum it ended in, -1 for failures */
    int is_new_minimum;                    /* it was the first record of that minimum */
    int has_coords;    /* its final coordinates are stored (pk_catalog_read_coords) */
    long other_method; /* a record of the same start with the other method, or -1 */
    int disagrees;     /* its verdict (failed or not, minimum, Hessian) differs from
                          other_method's: flagged, never resolved */
} pk_catalog_entry;

/* Flags of a minimum (pk_catalog_minimum.flags). */
enum {
    PK_MIN_DISAGREE = 1,      /* a record in it disagrees with the other method's record of the
                                 same start (either may be the one in this minimum) */
    PK_MIN_HESSIAN_MIXED = 2, /* its records' Hessian verdicts (where checked) differ */
};

typedef struct {
    size_t index;     /* minimum number, 0-based, in order of discovery */
    size_t record;    /* its first record: the one whose coordinates and values it shows */
    size_t n_reached; /* number of records that ended in it */
    double energy_per_impurity; /* of the first record */
    int is_minimum;             /* first record's Hessian verdict (1, 0, PK_HESSIAN_UNCHECKED) */
    int flags;                  /* PK_MIN_* */
} pk_catalog_minimum;

/* What pk_catalog_append did with a record. */
typedef struct {
    size_t record; /* its record number */
    long minimum;  /* the minimum it joined or created, -1 for failures */
    int is_new_minimum;
    long other_method; /* as in pk_catalog_entry */
    int disagrees;
} pk_catalog_added;

/* -- opening -- */

typedef struct pk_catalog pk_catalog; /* opaque; calls on one handle are serialised internally */

typedef enum {
    PK_CATALOG_CREATE = 0,  /* a new catalog; refused (PK_EINVAL) if the file exists */
    PK_CATALOG_RESUME = 1,  /* continue the catalog if it exists (its parameters must equal the
                               given ones, else PK_EINVAL naming what differs); else create it */
    PK_CATALOG_REPLACE = 2, /* an explicit overwrite: any existing file is replaced */
} pk_catalog_mode;

typedef struct {
    int sync;                /* fsync after each record, so it survives a power cut as well as a
                                killed process; default 1 */
    size_t initial_capacity; /* records to make room for at once; default 64 */
} pk_catalog_opts;

pk_catalog_opts pk_catalog_opts_default(void);

/* Open `path` for writing with the run parameters p (copied) and mode; opts may be NULL.
 * Takes the lock file "<path>.lock" (flock; released when the process dies); a second writer is
 * refused with PK_EIO naming the file and the holder's pid. An existing catalog is read
 * completely first (hostile contents are reported as by pk_catalog_open_read).
 * Returns the handle, or NULL with err set: PK_EINVAL (bad parameters, file exists for CREATE,
 * parameters differ for RESUME), PK_EIO (lock held, cannot create/read/write), PK_EFORMAT (not a
 * catalog / damaged / newer schema), PK_ENOMEM. */
pk_catalog *pk_catalog_open(const char *path, const pk_catalog_params *p, pk_catalog_mode mode,
                            const pk_catalog_opts *opts, pk_err *err);

/* Open `path` read-only: everything committed when it is opened (a file being written by a run
 * can be read; records appended later are not seen). No lock is taken. Returns NULL with err:
 * PK_EIO (missing, unreadable), PK_EFORMAT (empty, truncated, not HDF5, HDF5 of another
 * program, missing or mistyped datasets or fields, inconsistent contents, newer schema),
 * PK_ENOMEM. */
pk_catalog *pk_catalog_open_read(const char *path, pk_err *err);

/* Finish and free a catalog. A writer's file is rewritten compactly (coordinates chunked and
 * deflate-compressed) under a temporary name and renamed into place; then the lock is released.
 * c is freed whatever happens. Returns PK_OK, or PK_EIO when the compact rewrite failed (the
 * file then stays as it was, valid, with every record). NULL is ignored. */
int pk_catalog_close(pk_catalog *c, pk_err *err);

/* Free without finishing (a writer's file stays valid, uncompacted). NULL is ignored. */
void pk_catalog_destroy(pk_catalog *c);

/* -- writing -- */

/* Append one finished work item relaxed on model m (whose lattice, impurities and parameters must
 * be the catalog's; its cell may be any). The record is on disk when this returns PK_OK, and
 * *out (may be NULL) says where it went: a PK_REC_OK record joins the minimum with the same
 * final_key and physics whose energy per impurity is within the dedup tolerance, or starts a new
 * one (storing x); a failure is stored without a minimum. If the same start was recorded with the
 * other method, the two are compared and a disagreement is flagged.
 * Returns PK_OK, PK_EINVAL (read-only handle, model of other parameters, bad record: missing
 * key, pattern of the wrong length or with bad characters, non-finite values in an ok record),
 * PK_EIO (write failed: disk full, file size limit; every earlier record stays intact), PK_ENOMEM.
 */
int pk_catalog_append(pk_catalog *c, const pk_model *m, const pk_catalog_record *rec,
                      pk_catalog_added *out, pk_err *err);

/* Is the work item (start_key, method) already recorded (for this run's physics)? For --resume. */
int pk_catalog_has(pk_catalog *c, const char *start_key, pk_method method);

/* -- reading -- */

const pk_catalog_params *pk_catalog_get_params(const pk_catalog *c);
/* 1 when records of different physics were merged into it (merge --force). */
int pk_catalog_is_mixed(const pk_catalog *c);
const char *pk_catalog_path(const pk_catalog *c);
/* Version of pucker that wrote the file. */
const char *pk_catalog_writer_version(const pk_catalog *c);
size_t pk_catalog_n_records(pk_catalog *c);
size_t pk_catalog_n_minima(pk_catalog *c);
/* Number of failure records (status other than ok). */
size_t pk_catalog_n_failures(pk_catalog *c);

/* Record i (< pk_catalog_n_records). PK_OK or PK_EINVAL (out of range). */
int pk_catalog_get_record(pk_catalog *c, size_t i, pk_catalog_entry *out, pk_err *err);
/* Minimum j (< pk_catalog_n_minima). PK_OK or PK_EINVAL. */
int pk_catalog_get_minimum(pk_catalog *c, size_t j, pk_catalog_minimum *out, pk_err *err);
/* The records that ended in minimum j, ascending: writes up to cap of them into records (may be
 * NULL when cap is 0) and returns how many there are (0 if j is out of range). */
size_t pk_catalog_minimum_records(pk_catalog *c, size_t j, size_t *records, size_t cap);
/* Read the stored final coordinates of record i into x (n_dof doubles, model.h layout). For a
 * record without coordinates of its own, those of its minimum's first record are read.
 * PK_OK, PK_EINVAL (out of range, n_dof wrong, none stored), PK_EIO/PK_EFORMAT (read failed). */
int pk_catalog_read_coords(pk_catalog *c, size_t i, double *x, size_t n_dof, pk_err *err);

/* Rebuild the model of record i (lattice, cell, impurities, parameters); caller destroys it.
 * NULL with err set (PK_EINVAL, PK_ENOMEM) on failure. */
pk_model *pk_catalog_record_model(pk_catalog *c, size_t i, pk_err *err);

/* -- merging -- */

typedef struct {
    size_t n_inputs;
    size_t records_read;    /* records in all inputs */
    size_t records_added;   /* appended to the output */
    size_t records_skipped; /* (start, method, physics) already present: overlapping runs */
    size_t n_minima;        /* minima of the output */
    int mixed;              /* physics differed between inputs (only with force) */
    size_t shard_count;     /* the inputs were shards of one campaign in this many slices, or 0 */
    size_t shards_missing;  /* of those slices, how many were not among the inputs */
} pk_catalog_merge_stats;

/* Write a new catalog out_path holding the records of the n inputs (in order, duplicates of the
 * same work item skipped, minima re-deduplicated). Shards (pk_catalog_params.shard_count > 0) are
 * taken in shard order whatever their order in inputs, so the merge of all shards of a campaign
 * holds the records of the whole run in run order; inputs that mix shards with other catalogs,
 * shards of different campaigns or slicings, or one shard twice are refused with PK_EINVAL
 * naming the files (force does not override this). The output is no shard; it keeps the
 * campaign. Inputs whose parameters differ from the first
 * input's (scope PK_PARAMS_MERGE) are refused with PK_EINVAL naming the file and every difference,
 * unless force: then physics are kept per record, records of different physics never share a
 * minimum and the output is marked mixed. out_path must not exist (PK_EINVAL). stats may be NULL.
 * Errors as pk_catalog_open_read for the inputs and pk_catalog_open / append for the output. */
int pk_catalog_merge(const char *out_path, const char *const *inputs, size_t n, int force,
                     pk_catalog_merge_stats *stats, pk_err *err);

#ifdef __cplusplus
}
#endif
#endif
