/* Library-private parts of the basin-hopping search (search.h), shared by search.c (the object,
 * the relaxations, the outcomes and the run) and search_model.c (the minima, the fitted cluster
 * model and the proposals): the search object, its small tools (random numbers, a string map)
 * and the steps one file calls in the other. */
#ifndef PUCKER_SEARCH_INTERNAL_H
#define PUCKER_SEARCH_INTERNAL_H

#include <stddef.h>
#include <stdint.h>

#include "pucker/hessian.h"
#include "pucker/observe.h"
#include "pucker/search.h"
#include "pucker/supercell.h"

/* -- small tools: random numbers, a string map -- */

/* splitmix64 (Steele, Lea & Flood, OOPSLA 2014): a fixed, portable generator */
static inline uint64_t rng_next(uint64_t *s)
{
    uint64_t z = (*s += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

static inline double rng_uniform(uint64_t *s) /* [0, 1) with 53 random bits */
{
    return (double)(rng_next(s) >> 11) * (1.0 / 9007199254740992.0);
}

static inline size_t rng_below(uint64_t *s, size_t n) /* 0..n-1 (n >= 1); the bias is below 2^-40 */
{
    return (size_t)(rng_next(s) % (uint64_t)n);
}

/* Open-addressing map from owned strings to size_t values. */
typedef struct {
    char **keys;
    size_t *vals;
    size_t cap, n;
} srch_map;

/* Free the keys and the tables; m is left empty. */
void srch_map_free(srch_map *m);
/* Value of k, or (size_t)-1. */
size_t srch_map_get(const srch_map *m, const char *k);
/* Insert (k, v) unless k is present; PK_OK or PK_ENOMEM. */
int srch_map_put(srch_map *m, const char *k, size_t v);

/* -- the search object -- */

/* Where a relaxation ended (for every start relaxed or replayed). */
typedef struct {
    int usable;         /* converged, proved a minimum */
    double energy;      /* of the cell */
    signed char *final; /* N signs (usable only) */
    char *final_key;    /* (usable only) */
} outcome;

/* A proposal kind, for messages and the statistics. */
enum {
    P_START,
    P_NAMED,
    P_SINGLE,
    P_ROW,
    P_BLOCK,
    P_MODEL_MC,
    P_MODEL_TOP,
    P_MODEL_ANNEAL,
    P_N_KINDS
};

/* One relaxation slot of a worker thread: objects made once. */
typedef struct {
    pk_relaxer *relaxer;
    pk_hessian *hessian;
    pk_ws_cells *ws;
} worker;

/* One relaxation to do: the start and everything the catalog record points to. */
typedef struct {
    const signed char *spins; /* the start (borrowed from the proposal) */
    const char *start_key;
    pk_catalog_record rec;
    char *initial, *final, *final_key, message[256];
    double *x, *heights, *imp_stretch, *imp_bend;
    signed char *s1;
    int failed_setup; /* out of memory before a record could be made */
} job;

/* One term of a site's model energy: J times the product of the spins at the offsets. */
typedef struct {
    double j;
    int n_off;
    long off[PK_CLUSTER_MAX_BODY - 1][2];
} mterm;

struct pk_search {
    pk_search_opts o;
    char *start_text;
    pk_catalog *cat;
    pk_model *model;
    pk_superlattice sl;
    pk_hnf h;
    size_t n;        /* impurities of the cell */
    size_t key_cap;  /* pk_pattern_key_cap(n) */
    worker *workers; /* o.n_threads */
    uint64_t rng;
    /* starts relaxed (or replayed): canonical key of the start -> outcome index */
    srch_map started;
    outcome *outs;
    size_t n_outs, cap_outs;
    srch_map replay; /* start key -> catalog record (resume) */
    /* distinct proved minima (and training data) for the model */
    srch_map minima_seen;
    char **min_key;
    double *min_e;       /* energy per impurity for the fit (the training value if a training
                            state) */
    double *min_e_found; /* as the search relaxed it */
    int *min_train;      /* 1: training datum, not found by the search */
    size_t n_min, cap_min, n_usable_at_fit;
    /* the model */
    pk_cluster_set *cs;
    pk_cluster_fit fit;
    int has_fit, has_terms;
    mterm *terms;
    size_t n_terms;
    /* pending model proposals (spins, N each) */
    signed char *queue;
    int *queue_kind;
    size_t n_queue, cap_queue;
    /* the current state */
    signed char *cur;
    char *cur_key;
    double cur_e;
    /* the best */
    int has_best;
    double best_e;
    char *best_pattern, *best_key, best_name[48];
    size_t best_at;
    double best_seconds;
    pk_search_stats st;
    double t0;
};

/* -- search_model.c: minima, the model, proposals -- */

/* Record a distinct minimum (training or found); PK_OK or PK_ENOMEM. */
int srch_add_minimum(pk_search *s, const char *key, double e, int train);
/* Queue a model proposal (copied); PK_OK or PK_ENOMEM. */
int srch_queue_push(pk_search *s, const signed char *sp, int kind);
/* Refit the cluster model when enough new minima accrued and queue its proposals; PK_OK or
 * PK_ENOMEM (a fit the data do not determine is skipped). */
int srch_maybe_refit(pk_search *s);
/* A new proposal from the current state into sp (N signs); returns its kind (P_*). */
int srch_propose(pk_search *s, signed char *sp);

#endif
