/* Library-private: the explorer's pieces that the distributed runner (src/distributed/) shares
 * with the threaded one (explore.c): one (item, method) run into a result, the run list of a
 * campaign (shard and resume applied), and the in-order commit of a result to the catalog. */
#ifndef PUCKER_EXPLORE_INTERNAL_H
#define PUCKER_EXPLORE_INTERNAL_H

#include "pucker/explore.h"

/* The outcome of one run: the record to append (its pointers point into the buffers below) and
 * the model it was relaxed on. */
typedef struct {
    int ready;
    int has_record; /* a record to append (else: an error without a model, message only) */
    pk_model *model;
    pk_catalog_record rec;
    char *initial, *final, *final_key, *start_key, message[256];
    double *x, *heights, *imp_stretch, *imp_bend;
    int flipped;
} run_result;

/* The defaults pk_explore_opts_default and pk_search_opts_default share, on either options
 * struct: the triangular host, a 4 x 4 array, eps 0.1, k 1, kappa_tilde 0, the relaxation's
 * defaults, impurities displaced by dz = 0.1, the classification's defaults, one thread, seed 1. */
#define PK_ARRAY_RUN_DEFAULTS(o)                                                                   \
    do {                                                                                           \
        (o).lattice = PK_LATTICE_TRI;                                                              \
        (o).array_n = (o).array_m = 4;                                                             \
        (o).params = (pk_params){0.1, 1.0, 0.0};                                                   \
        (o).relax = pk_relax_opts_default();                                                       \
        (o).dz = 0.1;                                                                              \
        (o).classify = pk_classify_opts_default();                                                 \
        (o).n_threads = 1;                                                                         \
        (o).seed = 1;                                                                              \
    } while (0)

/* The catalog parameters of a run over the (array_n, array_m) array (enumerate, candidates,
 * search): run kind, lattice, the model's parameters, gamma in the omega0 convention, the
 * relaxation's tolerance and budget, dz and seed. Methods and settings are left at their
 * defaults for the caller. */
pk_catalog_params pk_explore_array_params(const char *run_kind, pk_lattice_kind lattice,
                                          long array_n, long array_m, const pk_params *params,
                                          const pk_relax_opts *relax, double dz, unsigned long seed,
                                          pk_omega0_conv omega0);

/* Free what r holds and zero it. */
void pk_explore_result_free(run_result *r);

/* The model of item it (its cell, or a 2- or 3-fold multiple where the cell is too thin for the
 * mesh); NULL with err set. */
pk_model *pk_explore_item_model(const pk_explore_opts *o, const pk_work_item *it, pk_err *err);

/* Run item it with method into r (zeroed before): relax, polish, observe, classify, prove. */
void pk_explore_run_one(const pk_explore_opts *o, const pk_work_item *it, pk_method method,
                        run_result *r);

/* PK_OK or PK_EINVAL naming the bad option (threads, methods, relaxation, parameters). */
int pk_explore_check_opts(const pk_explore_opts *o, pk_err *err);

/* The runs of the campaign items[0 .. n_items): the shard's items (o->shard_*), each with the
 * selected methods, without those cat already holds when o->resume (cat may be NULL: nothing
 * skipped). *run_item (indices into items) and *run_method are malloc'ed, *n_runs long; st's
 * n_runs and n_skipped are counted. PK_OK, PK_EINVAL (shard), PK_ENOMEM. */
int pk_explore_run_list(const pk_explore_opts *o, size_t n_items, pk_catalog *cat,
                        const pk_work_item *items, size_t **run_item, pk_method **run_method,
                        size_t *n_runs, pk_explore_stats *st, pk_err *err);

/* Append finished run i (of n_runs) of item it to cat, count it in st, call o->progress, free r.
 * PK_OK or the append's error. */
int pk_explore_commit(const pk_explore_opts *o, const pk_work_item *it, run_result *r,
                      pk_catalog *cat, pk_explore_stats *st, size_t i, size_t n_runs, pk_err *e);

#endif
