/* The energy landscape between minima: index-1 saddles and minimum-energy paths of the model of
 * energy.h, on exactly the variables of the minima (model.h: scaled node coordinates and the
 * three tension-free cell strains). Two searches and one proof:
 *   - pk_neb: double-ended, climbing-image nudged elastic band with the improved tangent
 *     (Henkelman & Jonsson, J. Chem. Phys. 113, 9978 (2000)); the strains are path coordinates
 *     weighted as in the generalized solid-state NEB (Sheppard et al., J. Chem. Phys. 136,
 *     074103 (2012));
 *   - pk_saddle: single-ended, from a minimum and a displacement that starts a spin flip, by
 *     min-mode following with the lowest eigenvector of the exact Hessian (Lanczos);
 *   - both end in Newton steps with the exact Hessian to max |grad| <= 1e-10 and an exact count
 *     of the negative eigenvalues (pk_hessian_factor): a saddle is reported only with its proof.
 * Method, metric and tolerances: docs/landscape.md. */
#ifndef PUCKER_LANDSCAPE_H
#define PUCKER_LANDSCAPE_H

#include <stddef.h>

#include "pucker/energy.h"
#include "pucker/error.h"
#include "pucker/model.h"
#include "pucker/stop.h"

#ifdef __cplusplus
extern "C" {
#endif

/* -- a proved stationary point -- */

/* What the Newton refinement and the proof found at one stationary point. */
typedef struct {
    double energy; /* k*a0^2 */
    pk_energy_parts parts;
    double max_grad;          /* max |dE/dx| over nodes and strains, k*a0 */
    long index;               /* number of negative Hessian eigenvalues (translations removed by
                                 fixing one node; the strain border included); -1 if unknown */
    long n_zero;              /* zero pivots beyond the translations (a singular Hessian) */
    int index_exact;          /* 1 when index is a proof (pk_hessian_factor's is_exact) */
    double lowest_eigenvalue; /* lowest eigenvalue on the complement of the translations,
                                 k (energy per unit of x squared); NAN if not computed */
    double ln_prod_positive;  /* ln of the product of the positive eigenvalues (HTST), NAN if not
                                 available; docs/landscape.md says which modes are left out */
} pk_point_info;

/* Newton refinement of a stationary point of any index (shared by both searches). */
typedef struct {
    double grad_tol;   /* stop when max |dE/dx| <= grad_tol, k*a0; default 1e-10 (issue 13) */
    int max_iter;      /* Newton steps; default 50 */
    double max_step;   /* largest change of one variable per step (a0, or strain); default 0.05 */
    size_t fixed_node; /* node whose coordinates are fixed to remove the translations; 0 */
} pk_refine_opts;

pk_refine_opts pk_refine_opts_default(void);

/* -- double-ended: climbing-image NEB -- */

/* The band's optimiser. */
typedef enum {
    PK_NEB_FIRE = 0,  /* FIRE 2.0 on the NEB force of all interior images together */
    PK_NEB_PFIRE = 1, /* FIRE 2.0 on the preconditioned NEB force: h = P^-1 g per image with the
                         flat-sheet preconditioner (precond.h) in place of g in the perpendicular
                         and climbing parts, the springs as they are; converged on P times that
                         force (docs/landscape.md "The preconditioned band") */
} pk_neb_method;

/* "fire", "pfire" */
int pk_neb_method_parse(const char *name, pk_neb_method *method, pk_err *err);
const char *pk_neb_method_name(pk_neb_method method);

typedef struct {
    int n_images;         /* images including the two endpoints, >= 3; default 9 */
    double spring;        /* spring constant between images, k (energy per a0^2); default 0.05 */
    double strain_weight; /* metric length J: a strain e counts as a displacement J*e; 0 = auto,
                            J = sqrt(A) * n_nodes^(1/4), A the reference cell area (the 2D
                            analogue of Sheppard et al.'s V^(1/3) N^(1/6)); default 0 */
    double climb_tol;     /* the climbing image is switched on when the max NEB force is below
                             climb_tol, k*a0; default 0.02 */
    double tol;           /* the band is converged when the max NEB force (climbing image
                             included) is below tol, k*a0; default 1e-3 (Newton goes on) */
    long max_evals;       /* energy + gradient evaluations of the band (all images); default
                             200000 */
    double fire_dt;       /* FIRE time step of the band; 0 = auto 0.05/sqrt(k + kt) as relax.h */
    double fire_max_step; /* largest move of one coordinate per step, a0; default 0.05 */
    double endpoint_tol;  /* an endpoint must have max |grad| <= endpoint_tol (k*a0) and be a
                             proved minimum; default 1e-6 */
    double same_tol;      /* endpoints closer than same_tol (max |dx|, after removing the mean
                             translation) are the same minimum; default 1e-4 */
    int refine;           /* refine the climbing image with Newton and prove it; default 1 */
    pk_refine_opts newton;
    int threads;  /* threads per energy evaluation (pk_evaluator_set_threads); 1 */
    int escape;   /* when the refined climbing image is a proved point of index >= 2 (a
                     symmetric band on a ridge), displace the interior images along its negative
                     mode closest to zero (+, then -, times sin(pi t) along the band), relax the
                     band again and refine its climbing image; default 1 */
    int fix_cell; /* 1: the strains stay at the endpoints' (which must be equal): the fixed-cell
                     problem (LAMMPS' neb), every gradient, step and proof on the nodes only
                     (pk_hessian_opts' fix_cell); default 0 (tension-free cell) */
    pk_neb_method method; /* the band's optimiser; default PK_NEB_FIRE */
    double pfire_dt;      /* PK_NEB_PFIRE: initial FIRE step (the preconditioned dynamics has
                             frequencies of order 1); 0 = auto 0.1, as relax.h's pfire */
} pk_neb_opts;

pk_neb_opts pk_neb_opts_default(void);
/* PK_OK or PK_EINVAL naming the bad field. */
int pk_neb_opts_check(const pk_neb_opts *o, pk_err *err);

typedef enum {
    PK_LANDSCAPE_SADDLE = 0,        /* a proved index-1 saddle */
    PK_LANDSCAPE_HIGHER_INDEX = 1,  /* converged to a stationary point of index != 1 */
    PK_LANDSCAPE_NOT_CONVERGED = 2, /* the band, the mode following or Newton did not converge */
    PK_LANDSCAPE_UNPROVED = 3,      /* converged, index 1 but the count is not exact */
} pk_landscape_status;

/* "saddle", "higher-index", "not-converged", "unproved". */
const char *pk_landscape_status_name(pk_landscape_status s);

typedef struct {
    pk_landscape_status status;
    int band_converged;    /* the NEB force met tol */
    long band_iterations;  /* FIRE steps of the band */
    int i_climb;           /* index of the climbing image (its highest-energy image) */
    double band_max_force; /* max NEB force at the end, k*a0 */
    pk_point_info saddle;  /* the refined climbing image (refine = 1) or the image as is */
    int newton_iterations;
    double energy_from, energy_to;            /* the endpoints */
    double barrier_forward, barrier_backward; /* saddle.energy - energy_from, - energy_to */
    pk_point_info from, to;                   /* proofs of the endpoints */
    long evaluations;                         /* energy + gradient evaluations, band and Newton */
    long factorizations;                      /* Hessian factorisations (Newton, proofs) */
    double seconds;
    long escaped_index;    /* 0, or the index of the climbing image's point the band left */
    double escaped_energy; /* its energy (NAN when escaped_index is 0) */
} pk_neb_result;

typedef struct pk_neb pk_neb; /* opaque: band, evaluator, Hessian, workspace */

/* Create a band for model m (borrowed: m must outlive the object) with options o (copied).
 * NULL with err set: PK_EINVAL (bad options), PK_ENOMEM, PK_ELIB. */
pk_neb *pk_neb_create(const pk_model *m, const pk_neb_opts *o, pk_err *err);
void pk_neb_destroy(pk_neb *b);

/* Run the band from minimum x_from to minimum x_to (pk_model_n_dof doubles each, model.h
 * layout; not modified): check the endpoints (stationary to endpoint_tol, proved minima, not the
 * same), align x_to's mean node position with x_from's, interpolate linearly, relax the plain
 * band to climb_tol, climb to tol, then refine the climbing image with Newton and prove its
 * index. Returns PK_OK (res->status says what was found: not converging is a result),
 * PK_EINVAL (bad endpoints: the message names which and why), PK_ENOMEM, PK_ENUMERIC, PK_ELIB. */
int pk_neb_run(pk_neb *b, const double *x_from, const double *x_to, pk_neb_result *res,
               pk_err *err);

/* After pk_neb_run: the number of images, image i (n_dof doubles, borrowed, valid until the next
 * run or destroy; the climbing image is the band's, before Newton), its energy, and its distance
 * along the path in the metric above (0 at x_from). */
int pk_neb_n_images(const pk_neb *b);
const double *pk_neb_image(const pk_neb *b, int i);
double pk_neb_image_energy(const pk_neb *b, int i);
double pk_neb_image_arc(const pk_neb *b, int i);
/* The refined saddle (n_dof doubles, borrowed as above). */
const double *pk_neb_saddle(const pk_neb *b);

/* -- single-ended: min-mode following from a minimum -- */

/* How the mode following gets its lowest mode at each step (docs/landscape.md, "The fast climb").
 */
typedef enum {
    /* Lanczos of lanczos_steps on the assembled Hessian at every FIRE step (shift-invert
     * pk_hessian_check where its residual exceeds |lambda|/10): the original climb */
    PK_SADDLE_CLIMB_EVERY = 0,
    /* the mode is kept while its residual |K v - lambda v|, K v by central differences of the
     * gradient (two evaluations), stays below mode_tol |lambda| and for at most mode_refresh
     * steps; otherwise the same Lanczos (all lanczos_steps, warm-started) */
    PK_SADDLE_CLIMB_LAZY = 1,
    /* LAZY's mode, and the translation preconditioned by the flat sheet's P (precond.h,
     * PK_PRECOND_FLAT): FIRE kicked by P^-1 g reflected P-orthogonally along the mode,
     * -P^-1 g + 2 (g.v / v.P v) v, the power from the modified force (as relax.h's pfire;
     * Packwood et al., J. Chem. Phys. 144, 164109 (2016), for the preconditioned dimer) */
    PK_SADDLE_CLIMB_PRECOND = 2,
} pk_saddle_climb;

/* "every", "lazy", "precond" */
const char *pk_saddle_climb_name(pk_saddle_climb c);

typedef struct {
    double flip_scale;    /* heights near the flipped impurities are multiplied by flip_scale to
                             start the flip (0 = to the flat state, < 0 past it); default 0 */
    double flip_radius;   /* radius of the scaled region, a0; 0 = auto: half the distance from
                             the flipped impurity to the nearest other impurity image; default 0 */
    double newton_try;    /* first Newton attempt when max |grad| < newton_try (k*a0) with a
                             negative lowest eigenvalue (after an escape: where the exact count is
                             1); if Newton does not end on a converged index-1 point, the following
                             goes on to a tenth of it, and so on; default 1e-2 */
    double newton_switch; /* the last such attempt, k*a0; default 1e-4 */
    long max_evals;       /* energy + gradient evaluations of the mode following; default 20000 */
    int lanczos_steps;    /* Krylov dimension of the warm-started Lanczos for the lowest mode
                             (shift-invert pk_hessian_check when its residual exceeds |lambda|/10);
                             default 30 */
    double fire_dt;       /* FIRE step of the mode following; 0 = auto as relax.h */
    double fire_max_step; /* a0; default 0.05 */
    double endpoint_tol;  /* the start must have max |grad| <= endpoint_tol and be a proved
                             minimum; default 1e-6 */
    double same_tol;      /* a minimum reached from the saddle is the start when max |dx| < same_tol
                             (translation removed); default 1e-4 */
    double descent_step;  /* the saddle is left along +/- its negative mode by this much (max
                             |dx|, a0) before relaxing to the two minima; default 0.05 */
    double relax_tol;     /* FIRE hands the two minima to Newton at this max |grad|; default 1e-6
                             (as relax --method newton: FIRE slows down near a soft mode) */
    int escape;           /* when the search ends on a proved point of index >= 2, restart it from
                             there displaced by descent_step along +, then -, its negative mode
                             closest to zero; default 1 */
    pk_refine_opts newton;
    int threads;  /* threads per energy evaluation; 1. The strains move with mass J^2, J as
                     pk_neb_opts' automatic strain_weight */
    int fix_cell; /* 1: the strains stay at the start's (the fixed-cell problem), the saddle and
                     both minima on the nodes only, as pk_neb_opts' fix_cell; default 0 */
    pk_saddle_climb climb; /* default PK_SADDLE_CLIMB_LAZY */
    double mode_tol;       /* LAZY: keep the mode while |K v - lambda v| <= mode_tol |lambda|; also
                              the residual at which its Lanczos mode is accepted; in (0, 1),
                              default 0.1 (the residual at
                              which EVERY accepts plain Lanczos' mode) */
    int mode_refresh;      /* LAZY: Lanczos at least every mode_refresh FIRE steps (a mode of
                              another branch may cross below the one followed); default 20 */
    double mode_fd_step; /* LAZY: central-difference step h of K v = (g(x + h v) - g(x - h v)) / 2h,
                            v of unit length, a0; default 1e-4 */
    long stall_steps;    /* abandon the search when the following's max |grad| has not fallen
                            below half its lowest value so far within stall_steps FIRE steps (a
                            search that climbs a soft positive mode or runs away; no Newton then:
                            status not-converged, stalled = 1; docs/landscape.md); 0 = never;
                            default 1000 */
} pk_saddle_opts;

pk_saddle_opts pk_saddle_opts_default(void);
int pk_saddle_opts_check(const pk_saddle_opts *o, pk_err *err);

typedef struct {
    pk_landscape_status status;
    int follow_converged; /* the mode following reached newton_switch */
    long follow_iterations;
    int newton_iterations;
    int n_newton_restarts; /* Newton attempts that did not end on an index-1 point */
    int stalled;           /* the search was abandoned by the stall test (stall_steps) */
    long lanczos_runs;     /* Lanczos runs for the lowest mode during the following */
    long hv_products;      /* Hessian-vector products of the following: Lanczos steps and the
                              central-difference products of the lazy test (each also 2
                              evaluations) */
    int ef_iterations;     /* eigenvector-following steps after a Newton run stalled next to an
                              index-1 point (docs/landscape.md); 0 when Newton converged */
    long escaped_index;    /* 0, or the index of the point the search escaped from */
    double escaped_energy; /* its energy (NAN when escaped_index is 0) */
    pk_point_info saddle;
    pk_point_info start;       /* the proved starting minimum */
    pk_point_info minus, plus; /* the minima reached along -/+ the negative mode */
    int minus_converged, plus_converged;
    int minus_is_start, plus_is_start; /* that minimum is the starting one (same state within
                                          same_tol after removing translations) */
    const signed char *spins_start, *spins_minus, *spins_plus; /* impurity signs of the three
                                          minima (pk_spins_classify), borrowed like the states */
    const signed char *mode_signs; /* signs of the negative mode at the impurities */
    double energy_from, energy_to; /* the start and the other minimum the saddle joins (if
                                      neither side is the start: the minus and plus minima) */
    double barrier_forward, barrier_backward;
    long evaluations;
    long factorizations;
    double seconds;
} pk_saddle_result;

typedef struct pk_saddle pk_saddle; /* opaque */

pk_saddle *pk_saddle_create(const pk_model *m, const pk_saddle_opts *o, pk_err *err);
void pk_saddle_destroy(pk_saddle *s);

/* Search an index-1 saddle from minimum x_min (n_dof doubles, not modified) that starts flipping
 * impurities flips[0..n_flips) (distinct, < n_impurities): scale the heights near them, follow
 * the lowest mode up, refine with Newton, prove the index, descend along -/+ the negative mode
 * and relax to the two minima it joins, prove and classify them. Returns PK_OK (res->status),
 * PK_EINVAL (x_min not a minimum, impossible flips: named in the message), PK_ENOMEM,
 * PK_ENUMERIC, PK_ELIB. */
int pk_saddle_run(pk_saddle *s, const double *x_min, const size_t *flips, size_t n_flips,
                  pk_saddle_result *res, pk_err *err);

/* After pk_saddle_run: the saddle and the two minima (n_dof doubles each, borrowed, valid until
 * the next run or destroy). which: 0 saddle (the point the search ended on), -1 minus side, +1
 * plus side (NULL unless the run found a proved saddle and descended from it). */
const double *pk_saddle_state(const pk_saddle *s, int which);

#ifdef __cplusplus
}
#endif
#endif
