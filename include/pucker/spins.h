/* Spin patterns: one Ising sign per impurity (+1 buckled up, -1 down, 0 flat), in the impurity
 * order of model.h, and the initial conditions they define (impurity nodes displaced by s*dz,
 * everything else at z = 0). The named candidate states of paper Sec. IV.A / Appendix C (the
 * seven J1-J3 ground states of the triangular Ising model, Tanaka & Uryu; the J1-J3 square-lattice
 * states, Kassan-Ogly et al.), their shell correlations, and the up/down/flat classification of a
 * relaxed state (docs/spins.md). Superlattice symmetry and canonical keys are in supercell.h, which
 * knows no model; the wrappers that take a pk_model (its superlattice, its pattern's key) are here.
 */
#ifndef PUCKER_SPINS_H
#define PUCKER_SPINS_H

#include <stddef.h>

#include "pucker/error.h"
#include "pucker/model.h"
#include "pucker/supercell.h"

#ifdef __cplusplus
extern "C" {
#endif

/* -- the superlattice of a model (supercell.h) -- */

/* The superlattice of an ARRAY or SINGLE model and the HNF of its cell. For SINGLE, the
 * superlattice is the cell's own lattice, which must be triangular (tri) or square (square)
 * (true for --hex and --square domains); then *cell = (1, 0, 1). PK_OK or PK_EINVAL (other
 * impurity kinds, or a SINGLE cell whose lattice has no 60/90 degree symmetry). cell may be NULL.
 */
int pk_superlattice_of_model(const pk_model *m, pk_superlattice *sl, pk_hnf *cell, pk_err *err);

/* The impurity description {PK_IMP_ARRAY, n, m} that pk_model_create needs for these cells. */
pk_impurities pk_superlattice_impurities(const pk_superlattice *sl);

/* The canonical key of a pattern on an ARRAY or SINGLE model (spins in pk_model order). */
int pk_pattern_key(const pk_model *m, const signed char *spins, char *key, size_t cap, pk_err *err);

/* Parse a pattern for model m into spins (pk_model_n_impurities entries):
 *   - "up" (all +1, also "ferro"), "down" (all -1), "flat" (all 0);
 *   - a named state of the model's lattice (pk_spins_state_find), laid on the impurity
 *     superlattice by pk_spins_state_fill (ARRAY or SINGLE models);
 *   - a canonical key "N:p,q,r:signs" (supercell.h), laid on the cell in an orientation of the
 *     superlattice's symmetry group;
 *   - a string of '+', '-', '0' with exactly one character per impurity.
 * Returns PK_OK or PK_EINVAL with a message naming the problem (wrong length, bad character,
 * unknown name, a state or key that does not fit the cell and which cells would fit). */
int pk_spins_parse(const pk_model *m, const char *text, signed char *spins, pk_err *err);

/* Write spins as a '+'/'-'/'0' string (n + 1 bytes including the NUL). */
void pk_spins_format(const signed char *spins, size_t n, char *out);

/* Displace impurity q's node in x to z = spins[q] * dz (x in model.h layout; other coordinates
 * are left as they are). */
void pk_spins_apply(const pk_model *m, const signed char *spins, double dz, double *x);

/* -- named states -- */

typedef struct {
    const char *name;        /* CLI name, e.g. "zigzag" */
    const char *description; /* one line */
    pk_lattice_kind kind;
    int rule;       /* internal: which spin rule pk_spins_state_spin applies */
    long period[4]; /* a period cell in superlattice coordinates: rows (period[0],
                       period[1]) and (period[2], period[3]), positive determinant */
    double corr[3]; /* (c1, c2, c3) of ISING-STATES.md (checked by the tests) */
} pk_spin_state;

/* Number of named states of a lattice (tri 7, square 6) and state i (borrowed, static). */
size_t pk_spins_n_states(pk_lattice_kind kind);
const pk_spin_state *pk_spins_state(pk_lattice_kind kind, size_t i);
/* The state called name on that lattice, or NULL. */
const pk_spin_state *pk_spins_state_find(pk_lattice_kind kind, const char *name);
/* Sign of the state at superlattice coordinates (u, v), in its reference orientation. */
signed char pk_spins_state_spin(const pk_spin_state *st, long u, long v);
/* Its period cell as an HNF and the spins on it (pk_hnf order; room for N <= 64 entries). */
pk_hnf pk_spins_state_period(const pk_spin_state *st, signed char *spins);
/* Smallest k such that the k x k supercell (k*b1, k*b2) fits the state: the exponent of the
 * quotient of the superlattice by its period lattice (the k of a hexagonal domain R = k*n). */
long pk_spins_state_min_k(const pk_spin_state *st);

/* Lay state st on model m (ARRAY or SINGLE on st's lattice): the first orientation g of the
 * superlattice's point group (sl.lattice_ops: the host symmetries first, the identity first of
 * all) for which the model's cell is a period of the turned state. spins gets one sign per
 * impurity; *i_op (may be NULL) the index of g in sl.lattice_ops. PK_OK, or PK_EINVAL with a
 * message saying which cells would fit. */
int pk_spins_state_fill(const pk_model *m, const pk_spin_state *st, signed char *spins,
                        size_t *i_op, pk_err *err);

/* The state's own period cell for an (n, m) array of its lattice, in host components: the
 * Lagrange-reduced basis of its period lattice (positive determinant), so that it can be run
 * alone: with --array n,m and this --cell the model holds exactly one period. PK_OK or PK_EINVAL
 * (a degenerate or odd square array). */
int pk_spins_state_cell(const pk_spin_state *st, long n, long m, pk_cell *cell, pk_err *err);

/* -- correlations -- */

/* Shell correlations c[0..n_shells) of a pattern on an ARRAY or SINGLE model (pk_model order):
 * c_s = mean of s_i s_j over the pairs of neighbour shell s of the superlattice (tri: 1, sqrt3,
 * 2, ...; square: 1, sqrt2, 2, ... in units of the spacing), counted in the periodic cell with
 * images (pk_pattern_shell_corr). PK_OK or PK_EINVAL. */
int pk_spins_shell_corr(const pk_model *m, const signed char *spins, int n_shells, double *c,
                        pk_err *err);

/* -- classification of a relaxed state -- */

typedef struct {
    /* An impurity counts as flat when |h| < max(abs_flat, resid_height, rel_flat * rms), rms the
     * root mean square of all the impurities' heights (docs/spins.md argues the values). */
    double rel_flat;     /* fraction of the RMS height; default 0.25 */
    double abs_flat;     /* absolute floor, a0; default 1e-3 */
    double resid_height; /* heights the relaxation's remaining gradient can leave along the
                            state's softest mode, a0 (pk_spins_resid_height of this state; set
                            it per state); default 0 (none known) */
} pk_classify_opts;

pk_classify_opts pk_classify_opts_default(void);

/* The largest impurity height (relative to the boundary points) that a relaxed state can owe to
 * its remaining gradient alone: 2 * max_grad / lambda_min, with max_grad the final max |dE/dx|
 * and lambda_min > 0 the lowest eigenvalue of the Hessian of the state, proven a minimum
 * (pk_hessian_check). Near gamma_c the flat state's soft mode makes lambda_min small and a
 * first-order relaxation stops with a residual height of this size, which is not buckling
 * (docs/spins.md, "Just below gamma_c"). Returns 0 when lambda_min is not > 0 or an argument is
 * not finite (no bound: a saddle or an unchecked state keeps the plain thresholds). */
double pk_spins_resid_height(double max_grad, double lambda_min);

typedef struct {
    double rms;       /* RMS of the heights given */
    double threshold; /* the |h| below which an impurity was called flat */
    size_t n_up, n_down, n_flat;
    size_t n_flipped; /* impurities whose final sign differs from the initial one */
    int has_key;      /* 1 when the model has a superlattice and key holds the final key */
    int same_pattern; /* final and initial pattern have the same canonical key (a global flip or
                         a symmetry operation is not a change of state) */
} pk_classify_result;

/* Classify each impurity of a relaxed state from its height h[q] (relative to its cell's
 * boundary points, pk_observe): final[q] = +1 (h > thr), -1 (h < -thr) or 0. With `initial`
 * (may be NULL) also flags flipped[q] = (final[q] != initial[q]) (flipped may be NULL) and
 * compares canonical keys. key (cap bytes, may be NULL) receives the final pattern's canonical
 * key on ARRAY/SINGLE models (pk_pattern_key_cap(n_impurities) suffices) and "" otherwise.
 * PK_OK, PK_EINVAL (bad options, key buffer too small) or PK_ENOMEM. */
int pk_spins_classify(const pk_model *m, const double *heights, const signed char *initial,
                      const pk_classify_opts *opts, signed char *final, unsigned char *flipped,
                      char *key, size_t cap, pk_classify_result *res, pk_err *err);

#ifdef __cplusplus
}
#endif
#endif
