/* Global search for the lowest relaxed state of an impurity array on one large periodic cell
 * (issue 16, item 3): basin hopping in spin space on the relaxed membrane. Each step proposes new
 * spin patterns from the current one (single flips, domain-wall moves along a row, a flipped
 * block, and, once enough minima are known, states of a cluster expansion fitted to them:
 * Metropolis on the model from the current state, the model's lowest periodic patterns and its
 * annealed ground state on the cell); each proposal is relaxed (one pk_relaxer per thread, made
 * once), proved a minimum with the Hessian and appended to a catalog; the Metropolis rule on the
 * relaxed cell energy decides which becomes the current state. The cluster model is refitted as
 * minima accrue (active learning). A run is deterministic for a seed and any thread count, and a
 * resumed run replays the catalog's relaxations, so it continues the same trajectory. */
#ifndef PUCKER_SEARCH_H
#define PUCKER_SEARCH_H

#include <stddef.h>

#include "pucker/catalog.h"
#include "pucker/cluster.h"
#include "pucker/error.h"
#include "pucker/model.h"
#include "pucker/relax.h"
#include "pucker/spins.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    pk_lattice_kind lattice;
    long array_n, array_m; /* the impurity superlattice */
    pk_params params;      /* eps, k, kappa_tilde */
    pk_cell cell;          /* the search cell, host components: a supercell of the array with at
                              least 2 impurities */
    pk_relax_opts relax;   /* relaxation options; method FIRE by default */
    double dz;             /* initial displacement of the impurities, a0; default 0.1 */
    size_t budget;         /* relaxations, counting those replayed from the catalog; default 200 */
    unsigned long seed;    /* default 1 */
    double temperature;    /* Metropolis temperature on the relaxed energy of the whole cell,
                              k*a0^2; default 1e-4 (docs/ground-state.md: a few single-flip
                              excitations of the (4,4) arrays near gamma = 20) */
    size_t batch;          /* proposals made from one current state and relaxed together (in
                              parallel); results do not depend on n_threads; default 2 */
    int n_threads;         /* relaxations in parallel, 1..64; default 1 */
    const char *start;     /* initial pattern (pk_spins_parse text), or NULL: random signs from
                              the seed; borrowed for pk_search_create */
    int named;             /* propose the named states of the lattice that fit the cell first
                              (spins.h: the J1-J3 ground states); default 0 */
    int use_model;         /* propose states of the fitted cluster model; default 1 */
    pk_cluster_spec model_spec; /* candidate clusters of the model (forward selection by LOO);
                                   default pairs=4,quads=2 (docs/cluster.md) */
    pk_cluster_fourier_opts model_fourier; /* the long-range term of the Fourier theory in the
                                              model's pool when enabled (n as in cluster.h);
                                              gamma 0 = the search's own, pk_gamma_of(lattice,
                                              eps, k, kappa_tilde, PK_OMEGA0_LINEAR); default
                                              disabled */
    size_t model_min;                      /* usable minima before the first fit; default 12 */
    size_t refit_every;                    /* refit after this many new usable minima; default 8 */
    size_t model_top; /* lowest periodic patterns of the model (<= 12 sites) proposed after
                         each fit, where they fit the cell; default 4 */
    pk_classify_opts classify;
    /* progress (may be NULL): after each step, from the calling thread */
    void (*progress)(size_t relaxations, size_t budget, double best_e_per_impurity,
                     const char *what, void *data);
    void *progress_data;
} pk_search_opts;

pk_search_opts pk_search_opts_default(void);

/* PK_OK or PK_EINVAL naming the bad field (budget 0, batch 0, threads, parameters, relaxation
 * options, a cell that is not a supercell of the array or holds fewer than 2 impurities). */
int pk_search_opts_check(const pk_search_opts *o, pk_err *err);

/* Catalog parameters of a search (run_kind "search"; settings name the cell, temperature, batch
 * and model switches, so that --resume continues only the same search; the budget is not among
 * them: a resumed run may extend it). */
pk_catalog_params pk_search_catalog_params(const pk_search_opts *o, pk_omega0_conv omega0);

typedef struct pk_search pk_search; /* opaque */

/* Set up a search (model of the cell, relaxers, Hessians, the superlattice). cat (borrowed, may
 * be NULL: nothing stored, no resume) is a catalog opened for writing with parameters from
 * pk_search_catalog_params; its records are replayed by pk_search_run (resume). NULL with err set:
 * PK_EINVAL (bad options, a start pattern that does not fit the cell), PK_ENOMEM, PK_ELIB. */
pk_search *pk_search_create(const pk_search_opts *o, pk_catalog *cat, pk_err *err);
void pk_search_destroy(pk_search *s);

/* Add a known minimum (canonical key, energy per impurity k*a0^2, e.g. from an enumeration
 * catalog) to the model's training data, before pk_search_run. It is not a state of the search.
 * PK_OK or PK_EINVAL (malformed key, non-finite energy); keys with flat impurities are ignored. */
int pk_search_add_training(pk_search *s, const char *key, double e_per_impurity, pk_err *err);

/* Run until the budget of relaxations is spent (a search may also end earlier when every
 * proposal has been relaxed before, e.g. on a cell with few patterns: stats say so). PK_OK,
 * PK_EIO (catalog write failed; what was committed stays), PK_ENOMEM, PK_ELIB. */
int pk_search_run(pk_search *s, pk_err *err);

/* The lowest proved minimum found. Strings are owned by the search. */
typedef struct {
    int found;                  /* 0 when no relaxation has given a proved minimum yet */
    double energy;              /* of the whole cell, k*a0^2 */
    double energy_per_impurity; /* k*a0^2 */
    const char *pattern;        /* '+', '-', '0' per impurity of the cell (model.h order) */
    const char *key;            /* canonical key (supercell.h) */
    const char *state_name;     /* named state (ising.h) or "" */
    size_t found_at;            /* relaxations done when it was first found (1-based) */
    double seconds_at;          /* wall time of this pk_search_run when it was found (a replayed
                                   minimum: when its record was read back) */
} pk_search_best;

typedef struct {
    size_t n_relaxations; /* relaxations done, replayed ones included */
    size_t n_replayed;    /* of them, read back from the catalog (resume) */
    size_t n_failed;      /* relaxations that did not converge (failure records) */
    size_t n_not_minimum; /* converged to stationary points the Hessian did not prove minima */
    size_t n_steps;       /* batches proposed */
    size_t n_proposals;   /* proposals made */
    size_t n_repeats;     /* proposals whose start pattern was relaxed before: no relaxation */
    size_t n_accepted;    /* Metropolis acceptances (the current state changed) */
    size_t n_minima;      /* distinct proved minima found (by canonical key) */
    size_t n_fits;        /* cluster-model fits done */
    size_t n_from_model;  /* relaxations whose start came from the model */
    int exhausted;        /* ended before the budget: no new start left to propose */
    double seconds;       /* wall time of pk_search_run */
    double model_cv_rmse; /* of the last fit, per impurity; NaN before the first */
} pk_search_stats;

void pk_search_get_best(const pk_search *s, pk_search_best *best);
void pk_search_get_stats(const pk_search *s, pk_search_stats *st);

/* The search's cluster model: its candidate set (borrowed, valid until destroy; NULL when the
 * model is off) and, in *fit (may be NULL), its last fit; *has_fit (may be NULL) is 0 before the
 * first fit (then *fit is left alone). */
const pk_cluster_set *pk_search_model(const pk_search *s, pk_cluster_fit *fit, int *has_fit);

/* Distinct proved minima found (training states only once the search found them too), in the
 * order they became known: key and energy per impurity (as the search relaxed it) of minimum i
 * (< n_minima); PK_OK or PK_EINVAL. The key is owned by the search. */
int pk_search_minimum(const pk_search *s, size_t i, const char **key, double *e_per_impurity,
                      pk_err *err);

#ifdef __cplusplus
}
#endif
#endif
