/* Library-private pieces shared by the two saddle searches (neb.c, saddle.c) and their common
 * end, refine.c: evaluation with counting, removal of the translations, Newton refinement of a
 * stationary point of any index and its proof (docs/landscape.md). */
#ifndef PUCKER_LANDSCAPE_INTERNAL_H
#define PUCKER_LANDSCAPE_INTERNAL_H

#include <stddef.h>

#include "pucker/energy.h"
#include "pucker/hessian.h"
#include "pucker/landscape.h"
#include "pucker/model.h"

typedef struct {
    const pk_model *m;
    pk_evaluator *ev; /* owned */
    pk_hessian *h;    /* owned */
    size_t n_dof, n_nodes;
    double *g, *p, *r, *xt; /* n_dof each: workspace of refine.c */
    double *q;              /* q_cap * n_dof: Lanczos basis (lsc_lowest_mode), grown on demand */
    int q_cap;
    double *t, *tw, *tz; /* q_cap^2, q_cap, q_cap^2: the tridiagonal problem */
    double *tc;          /* q_cap^2: its leading block for the convergence test */
    long evaluations;
    long factorizations;
    int fix_cell; /* strains frozen: lsc_eval zeroes their gradient, every Hessian operation
                     uses pk_hessian_opts' fix_cell; set by the run functions */
} lsc_core;

/* Set up evaluator (threads), Hessian and workspace. PK_OK, PK_ENOMEM, PK_EINVAL, PK_ELIB. */
int lsc_core_init(lsc_core *c, const pk_model *m, int threads, pk_err *err);
void lsc_core_free(lsc_core *c);
/* The checks shared by pk_neb_create and pk_saddle_create: model and options given, and the
 * fixed node (the translation gauge of the Newton refinement) inside the model. PK_OK or
 * PK_EINVAL naming what is wrong (who: the calling function, for the message). */
int lsc_check_create(const pk_model *m, const void *opts, size_t fixed_node, const char *who,
                     pk_err *err);

/* Energy and gradient (g may be NULL; its strain components are 0 when c->fix_cell), counted
 * in c->evaluations. */
double lsc_eval(lsc_core *c, const double *x, double *g);

/* max |v_i| over n entries (+inf if one is not finite). */
double lsc_max_abs(size_t n, const double *v);
double lsc_dot(size_t n, const double *a, const double *b);

/* The defaults shared by pk_neb_opts_default and pk_saddle_opts_default, on either options struct:
 * the FIRE step (0 = auto) and its cap, the endpoint and same-minimum tolerances (the fields
 * lsc_check_fire_tols checks), the Newton refinement, one thread, the escape from a ridge point
 * on, the cell relaxed. */
#define LSC_SEARCH_OPTS_DEFAULTS(o)                                                                \
    do {                                                                                           \
        (o).fire_dt = 0.0;                                                                         \
        (o).fire_max_step = 0.05;                                                                  \
        (o).endpoint_tol = 1e-6;                                                                   \
        (o).same_tol = 1e-4;                                                                       \
        (o).newton = pk_refine_opts_default();                                                     \
        (o).threads = 1;                                                                           \
        (o).escape = 1;                                                                            \
        (o).fix_cell = 0;                                                                          \
    } while (0)

/* The option checks shared by pk_neb_opts_check and pk_saddle_opts_check: the FIRE step and its
 * cap, the endpoint and same-minimum tolerances. PK_OK or PK_EINVAL naming the field. */
int lsc_check_fire_tols(double fire_dt, double fire_max_step, double endpoint_tol, double same_tol,
                        pk_err *err);

/* The outcome of a search whose refined point sp was (stationary = 1) or was not brought to a
 * stationary point: not converged, a proved index-1 saddle, unproved, or of higher index. */
pk_landscape_status lsc_status(int stationary, const pk_point_info *sp);

/* Subtract from the node part of v (3 * n_nodes entries) its mean per component: removes the
 * rigid translations from a direction or force (the strains are left alone). */
void lsc_remove_mean(size_t n_nodes, double *v);
/* Shift the nodes of x by a constant so that their mean equals that of ref. */
void lsc_align(size_t n_nodes, const double *ref, double *x);
/* max |a_i - b_i| after removing the mean node translation between them. */
double lsc_distance(size_t n_nodes, const double *a, const double *b);

/* Newton steps x <- x - K^-1 g with the exact Hessian (pk_hessian_factor / solve, node
 * o->fixed_node fixed), whatever the inertia of K, each step capped at o->max_step; stops at
 * max |g| <= o->grad_tol. *converged and *iterations are set. PK_OK or a library error. */
int lsc_refine(lsc_core *c, double *x, const pk_refine_opts *o, int *converged, int *iterations,
               pk_err *err);
/* lsc_refine with a hint for the factorisations' border (pk_hessian_factor; n_dof doubles, may be
 * NULL: then exactly lsc_refine): the negative mode of a saddle, so that each Newton step costs one
 * factorisation instead of the failed Cholesky attempts that find it (~9 per step at R = 16 and
 * 48 without it, docs/landscape.md). */
int lsc_refine_hint(lsc_core *c, double *x, const pk_refine_opts *o, const double *hint,
                    int *converged, int *iterations, pk_err *err);

/* Eigenvector-following Newton steps to an index-1 saddle (the hybrid eigenvector-following of
 * OPTIM, with exact Newton in the complement): at each step the negative mode v (plain Lanczos,
 * lanczos_steps, warm-started from v, n_dof doubles, updated) and the Newton step p = K^-1 g; its
 * part along v is taken whole (up to the maximum), the rest -p_perp is backtracked on the energy
 * (Armijo 1e-4), which descends along a soft valley where |g|^2 would not (docs/landscape.md).
 * Both capped at o->max_step; stops at max |g| <= o->grad_tol, after o->max_iter steps, or where
 * the lowest eigenvalue is not negative. PK_OK or a library error. */
int lsc_refine_ef(lsc_core *c, double *x, const pk_refine_opts *o, int lanczos_steps, double *v,
                  int *converged, int *iterations, pk_err *err);

/* The proof at a stationary point x: energy, max |grad|, exact inertia (pk_hessian_factor),
 * lowest eigenvalue and mode (n_dof doubles, may be NULL; translations projected out, unit
 * length), ln of the product of the positive eigenvalues. PK_OK or a library error. */
int lsc_prove(lsc_core *c, const double *x, size_t fixed_node, pk_point_info *info, double *mode,
              pk_err *err);

/* Check that x is a proved minimum, stationary to tol: PK_OK with info filled, or PK_EINVAL
 * naming `what` ("--from", "the start", ...) and why. */
int lsc_check_minimum(lsc_core *c, const double *x, double tol, size_t fixed_node, const char *what,
                      pk_point_info *info, pk_err *err);

/* Number of negative eigenvalues of K at x (pk_hessian_factor, hint: one vector or NULL); -1 when
 * K is singular within the count's margin. PK_OK or a library error. */
int lsc_count_negative(lsc_core *c, const double *x, const double *hint, long *n_negative,
                       pk_err *err);

/* The lowest eigenvalue and its unit mode (translations removed) at x by pk_hessian_check's
 * shift-invert Lanczos: converged where plain Lanczos on K is not (a soft lowest mode under a
 * spectrum a thousand times wider). PK_OK or a library error. */
int lsc_check_mode(lsc_core *c, const double *x, double *mode, double *lambda, pk_err *err);

/* The lowest eigenpair of the Hessian at x on the complement of the translations, by Lanczos with
 * full reorthogonalisation (inverse = 1: of K^-1, factorised here, so that lambda is the negative
 * eigenvalue closest to zero when there is one) from the start vector v (n_dof, unit length on
 * exit: the Ritz vector). lambda2 and v2 (may be NULL) receive the second Ritz value and vector.
 * n_steps: Krylov dimension. PK_OK or a library error. */
int lsc_lowest_mode(lsc_core *c, const double *x, int n_steps, int inverse, double *v,
                    double *lambda, double *lambda2, double *v2, pk_err *err);

/* Lanczos steps between two convergence tests of lsc_lowest_mode_tol. */
#define LSC_RITZ_CHECK 4

/* lsc_lowest_mode that stops early, at the first multiple of LSC_RITZ_CHECK steps where the
 * lowest Ritz pair's residual |K v - lambda v| is below rtol |lambda| (rtol = 0: never, exactly
 * lsc_lowest_mode); *steps_used (may be NULL) receives the Krylov dimension used. */
int lsc_lowest_mode_tol(lsc_core *c, const double *x, int n_steps, int inverse, double rtol,
                        double *v, double *lambda, double *lambda2, double *v2, int *steps_used,
                        pk_err *err);

/* The NEB force on interior image i of a band of n images y[0..n-1] (each n_dof doubles, the
 * metric coordinates: nodes as x, strains times J), from their energies e and gradients g (with
 * respect to y): the improved tangent, the spring force along it, the true force across it;
 * climb = 1 gives the climbing-image force -g + 2 (g.t) t instead. f and tangent (n_dof doubles,
 * tangent may be NULL) are the caller's. Defined in neb.c; the tests check it term by term. */
void pk_neb_force(size_t n_dof, const double *const *y, const double *e, const double *const *g,
                  int i, double spring, int climb, double *f, double *tangent);

#endif
