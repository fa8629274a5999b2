/* Exact sparse Hessian of the energy of energy.h (paper Eq. (discen)) in the variables of model.h
 * (scaled node coordinates and the three cell strains), and what rests on it: the proof that a
 * stationary point is a local minimum (Cholesky factorisation with CHOLMOD), the proved index of
 * saddles and solves with K of any inertia (a Cholesky with a small dense border, Haynsworth's
 * inertia additivity), the lowest eigenvalues and their mode (shift-invert Lanczos), Newton
 * polishing, and the out-of-plane pencil kt*B + S of a flat state whose loss of positive
 * definiteness is the buckling threshold (paper Sec. II.B, III). Method and limits:
 * docs/hessian.md. */
#ifndef PUCKER_HESSIAN_H
#define PUCKER_HESSIAN_H

#include <stddef.h>

#include "pucker/energy.h"
#include "pucker/error.h"
#include "pucker/model.h"
#include "pucker/stop.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Layout of the Hessian K (n_dof x n_dof, n_dof = 3*n_nodes + 3, the x layout of model.h):
 *   K = [ A    Bc ]   A: 3N x 3N sparse node block, node i at rows 3i..3i+2 (sx, sy, z);
 *       [ Bc^T C  ]   Bc: 3N x 3 dense coupling to the strains (e_xx, e_yy, e_xy); C: 3 x 3.
 * Only A is handed to CHOLMOD; the strains are a border eliminated by a Schur complement
 * (docs/hessian.md). The three rigid translations are exact zero modes of K. */

typedef struct pk_hessian pk_hessian; /* opaque: pattern, CHOLMOD state, workspace */

/* Build the sparsity pattern of the node block of model m (borrowed: m must outlive the object).
 * The pattern depends only on the mesh; CHOLMOD's symbolic analyses are done on first use and
 * reused for every state assembled with this object. Returns NULL with err set (PK_ENOMEM,
 * PK_ELIB if CHOLMOD cannot start). One object per thread. */
pk_hessian *pk_hessian_create(const pk_model *m, pk_err *err);
/* Free; NULL is ignored. */
void pk_hessian_destroy(pk_hessian *h);

/* Point h at another model with the same mesh (same lattice and cell: the same sheet at another
 * kappa_tilde or eps, say). The pattern and CHOLMOD's symbolic analyses are kept; m is borrowed.
 * Returns PK_OK, PK_EINVAL (a different mesh) or PK_ENOMEM. */
int pk_hessian_rebind(pk_hessian *h, const pk_model *m, pk_err *err);

/* Number of stored entries of the node block A (upper triangle, including explicit zeros). */
size_t pk_hessian_nnz(const pk_hessian *h);

#define PK_HESSIAN_MAX_EIGEN 8

typedef struct {
    int flat;          /* z frozen: z rows and columns replaced by the identity; default 0 */
    int fix_cell;      /* strains frozen: their rows and columns replaced by the identity; 0 */
    size_t fixed_node; /* node whose coordinates are fixed to remove the translations; 0 */
    int n_eigen;       /* lowest eigenvalues to estimate, 0..PK_HESSIAN_MAX_EIGEN; default 3 */
    int lanczos_steps; /* largest Krylov space of the eigenvalue estimate; default 60 */
    double eig_rtol;   /* a Ritz value of the inverted operator counts as converged when its
                          residual is below eig_rtol times its size; default 1e-8 */
    double sign_floor; /* mode signs: an impurity whose |z| is below sign_floor times the largest
                          impurity |z| of the mode is '0'; default 1e-3 */
    int want_index;    /* count the negative eigenvalues of non-minima (pk_hessian_factor's
                          proof); default 1 */
} pk_hessian_opts;

pk_hessian_opts pk_hessian_opts_default(void);
/* PK_OK or PK_EINVAL naming the bad field (fixed_node is checked against model m). */
int pk_hessian_opts_check(const pk_hessian_opts *o, const pk_model *m, pk_err *err);

/* Assemble K at state x (pk_model_n_dof doubles) with the flat / fix_cell replacements of o
 * (the other fields are not used). Allocates nothing. Returns PK_OK, PK_EINVAL, or PK_ENUMERIC
 * (a non-finite entry, e.g. a degenerate face). */
int pk_hessian_assemble(pk_hessian *h, const double *x, const pk_hessian_opts *o, pk_err *err);

/* Copy the last assembled K into the dense row-major n_dof x n_dof array H (both triangles).
 * For tests and small systems: O(n_dof^2) memory is the caller's. PK_OK or PK_EINVAL (nothing
 * assembled yet). */
int pk_hessian_to_dense(const pk_hessian *h, double *H, pk_err *err);

/* -- any inertia: the bordered factorisation (docs/hessian.md, Exact inertia) -- */

/* Largest number of node dofs in the dense border of pk_hessian_factor (besides the strains). */
#define PK_HESSIAN_MAX_BORDER 16

typedef struct {
    long n_negative;     /* eigenvalues < 0 of K on the complement of the translations and of
                            the frozen variables (flat / fix_cell of the opts) */
    long n_zero;         /* eigenvalues that are zero to within the proof's margin (singular K) */
    int is_exact;        /* 1: counts proved (Cholesky of the reduced node block + dense Schur
                            block, every Schur eigenvalue outside the margin); 0: n_negative
                            is a lower and n_negative + n_zero an upper bound when the Cholesky
                            succeeded (has_border_proof), an LDL^T estimate otherwise */
    long n_border;       /* dofs in the dense border (removed node dofs + strains not frozen) */
    double schur_margin; /* smallest |eigenvalue| of the Schur block relative to its norm */
    double ln_abs_det;   /* ln |product of the non-zero eigenvalues of K| (translations removed;
                            NAN when n_zero > 0 or the count is an estimate) */
    /* added fields */
    int has_border_proof; /* the reduced node block with the border removed is positive definite
                             (its supernodal LL^T succeeded) */
    double schur_tol;     /* the margin: a Schur eigenvalue counts as zero when its |value| is
                             <= schur_tol times the Schur block's norm (round-off model of its
                             computation, docs/hessian.md) */
    long factorizations;  /* numeric factorisations done by this call (one per border tried) */
    long border_dof[PK_HESSIAN_MAX_BORDER]; /* x indices of the removed node dofs */
} pk_hessian_inertia;

/* Assemble K at x (opts as pk_hessian_assemble; fixed_node removes the translations) and factorise
 * it for pk_hessian_solve, whatever its inertia: the node block is factorised with a border S of
 * dofs removed (hint: n_hint vectors of n_dof doubles, e.g. the lowest modes, may be NULL/0, used
 * to choose S) and the border is handled by a dense Schur complement. Fills *in. PK_OK, PK_EINVAL,
 * PK_ENOMEM, PK_ENUMERIC (singular: a zero Schur eigenvalue; *in still filled), PK_ELIB.
 * S starts with the largest node component of each hint; each failed Cholesky adds its failing
 * column, up to PK_HESSIAN_MAX_BORDER dofs (then once more from an empty border). When that is
 * not enough, the counts come from an unpivoted LDL^T (is_exact = 0) and the solves use it.
 * Cost: pass the negative modes as hints when you have them (an index-1 saddle with its mode:
 * typically 1-3 supernodal factorisations); without hints a failed Cholesky is followed by a
 * shift search and a 60-step Lanczos run for them (5-10 factorisations in all). */
int pk_hessian_factor(pk_hessian *h, const double *x, const pk_hessian_opts *o, const double *hint,
                      int n_hint, pk_hessian_inertia *in, pk_err *err);

/* Solve K sol = rhs with the last pk_hessian_factor (n_dof doubles each; may alias). The fixed
 * node's three rows are dropped: sol is 0 there (the translation gauge), rhs there is ignored;
 * frozen variables get sol = 0. PK_OK, PK_EINVAL (nothing factorised). Allocates nothing. */
int pk_hessian_solve(pk_hessian *h, const double *rhs, double *sol, pk_err *err);

/* Kv = K v with the last assembled K (full n_dof, both triangles, border included). Allocates
 * nothing. PK_OK or PK_EINVAL (nothing assembled). */
int pk_hessian_apply(const pk_hessian *h, const double *v, double *Kv, pk_err *err);

typedef struct {
    int is_minimum;          /* the Hessian with one node fixed is positive definite (a proof,
                                together with a zero gradient, of a strict local minimum modulo
                                translations); 0 otherwise */
    long index;              /* number of negative eigenvalues (0 for a minimum), -1 if unknown */
    long n_zero_pivots;      /* eigenvalues zero within the margin of the count (a singular
                                Hessian): n_zero of pk_hessian_inertia; 0 otherwise */
    int index_is_estimate;   /* 1 when the index is not proved (index_exact = 0 and index >= 0) */
    int index_exact;         /* 1: the index is proved (Cholesky of the node block + dense Schur
                                block, pk_hessian_factor; a minimum's Cholesky proof) */
    long n_border;           /* dofs of the dense border of the count (strains included) */
    double schur_margin;     /* smallest |Schur eigenvalue| relative to the Schur block's norm */
    double ln_prod_positive; /* ln of the product of the positive eigenvalues of K on the
                              complement of the translations (and frozen variables): ln|det| of
                              the count minus ln|lambda| of each negative eigenvalue (those must
                              all be among eigen[]); NAN when unknown */
    long failed_dof; /* first x index (model.h layout) where Cholesky failed, n_dof - 3 .. for
                        the strain border, -1 when it did not fail */
    int n_eigen;     /* eigenvalues reported below */
    double eigen[PK_HESSIAN_MAX_EIGEN];       /* lowest eigenvalues of K on the complement of the
                                    translations (and of frozen variables), ascending, energy per
                                    (unit of x)^2 */
    double eigen_resid[PK_HESSIAN_MAX_EIGEN]; /* Lanczos residual bound of each, same units */
    int eigen_converged; /* the lowest eigenvalue met eig_rtol (the others may not have: see
                            their residuals; near-degenerate ones converge slowly) */
    double shift;        /* shift sigma of the shift-invert operator (K - sigma)^-1 */
    int lanczos_steps;   /* Krylov dimension used */
    long factorizations; /* numeric factorisations done by this call */
    double seconds_assemble, seconds_factor, seconds_eigen;
} pk_hessian_result;

/* The local-minimum test of state x (a stationary point: the caller checks the gradient).
 * Assembles K, fixes node o->fixed_node (exact removal of the translations, docs/hessian.md),
 * factorises with CHOLMOD (supernodal LL^T; success proves positive definiteness), estimates the
 * o->n_eigen lowest eigenvalues, and counts the negative eigenvalues of a failure as
 * pk_hessian_factor does, the border started from the Ritz vectors of the negative ones (that
 * bordered factorisation stays usable by pk_hessian_solve). mode (n_dof doubles, may be NULL)
 * receives the unit eigenvector of the lowest one, translations projected out; mode_signs
 * (n_impurities, may be NULL) its sign at each impurity (pk_hessian_mode_signs). Returns PK_OK (a
 * saddle is a result: res->is_minimum = 0), PK_EINVAL, PK_ENOMEM, PK_ENUMERIC or PK_ELIB (CHOLMOD
 * failed otherwise than by a non-positive pivot). */
int pk_hessian_check(pk_hessian *h, const double *x, const pk_hessian_opts *o,
                     pk_hessian_result *res, double *mode, signed char *mode_signs, pk_err *err);

/* Signs of a height field at the impurities of m: z[i*stride] is node i's value. Impurity q gets
 * +1 / -1 by the sign of z at its node minus the mean over all nodes, 0 when that is below floor
 * times the largest impurity value (all 0 when the field vanishes at the impurities). The overall
 * sign is fixed so that the first non-zero entry is +1 (a mode's sign is arbitrary). */
void pk_hessian_mode_signs(const pk_model *m, const double *z, size_t stride, double floor,
                           signed char *signs);

/* -- Newton polishing -- */

typedef struct {
    double grad_tol;   /* stop when max |dE/dx| <= grad_tol (k*a0); default 1e-12 */
    int max_iter;      /* Newton steps; default 50 */
    double max_step;   /* largest change of any variable in one step (a0, or strain); 0.1 */
    double armijo;     /* sufficient-decrease constant of the backtracking line search; 1e-4 */
    int max_halvings;  /* line-search halvings before giving up; 40 */
    double shift0;     /* first trial shift of an indefinite Hessian, relative to the largest
                          diagonal entry of A; 1e-6 */
    int flat;          /* z frozen at 0 (2D relaxation); default 0 */
    int fix_cell;      /* strains frozen; default 0 */
    size_t fixed_node; /* as in pk_hessian_opts; 0 */
} pk_newton_opts;

pk_newton_opts pk_newton_opts_default(void);
int pk_newton_opts_check(const pk_newton_opts *o, const pk_model *m, pk_err *err);

typedef struct {
    pk_stop stop; /* CONVERGED, MAXEVAL (max_iter spent), STALLED (the line search
                     failed, or two steps inside the round-off of the energy did not
                     halve the gradient: its noise floor, docs/hessian.md), NONFINITE */
    int converged;
    int iterations;   /* Newton steps taken */
    int n_shifted;    /* steps on which the Hessian was not positive definite and a shifted
                         (Levenberg-Marquardt) system was solved instead */
    int last_posdef;  /* the Hessian of the last factorised step was positive definite */
    long evaluations; /* energy + gradient evaluations */
    long factorizations;
    double energy;
    pk_energy_parts parts;
    double max_grad, max_grad_nodes, max_grad_cell; /* at the returned state (masked as opts) */
    double seconds;
} pk_newton_result;

/* Newton iteration on x in place (model.h layout) with the exact Hessian: each step solves
 * K p = -g with CHOLMOD (one node fixed), shifting the diagonal until the system is positive
 * definite when K is not (the step is then a descent direction), limits the step to max_step,
 * and backtracks on the energy (accepting steps inside the round-off of the energy only if the
 * gradient decreases). Returns PK_OK (res->stop says why it stopped), PK_EINVAL, PK_ENOMEM,
 * PK_ENUMERIC or PK_ELIB. */
int pk_hessian_newton(pk_hessian *h, double *x, const pk_newton_opts *o, pk_newton_result *res,
                      pk_err *err);

#ifdef __cplusplus
}
#endif
#endif
