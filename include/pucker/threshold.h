/* Buckling thresholds (paper Sec. II.B, III.C, IV.B and V): gamma_c of the flat state by linear
 * stability (the kappa_tilde at which the out-of-plane Hessian kt*B + S of the 2D-relaxed sheet
 * stops being positive definite, found by bisection with Cholesky factorisations), the threshold
 * of one spin pattern (the smallest gamma at which a relaxation started from the pattern stays
 * buckled with that pattern, found by bisection with relaxations), and the finite-size scan
 * gamma_c(R) with its linear extrapolation in 1/R (the paper's Figs. vl and vlsq). */
#ifndef PUCKER_THRESHOLD_H
#define PUCKER_THRESHOLD_H

#include <stddef.h>

#include "pucker/error.h"
#include "pucker/hessian.h"
#include "pucker/model.h"
#include "pucker/relax.h"

#ifdef __cplusplus
extern "C" {
#endif

/* -- linear stability of the flat state -- */

typedef struct {
    double rtol;           /* bisection ends when kt_hi/kt_lo - 1 <= rtol; default 1e-8, so that
                              gamma_c is known to better than 1e-6 relative */
    double gamma_guess;    /* first trial gamma of the bracket search; default 15 */
    pk_omega0_conv omega0; /* convention behind the reported gamma; default linear */
    pk_relax_opts relax;   /* the 2D relaxation (flat is forced); default pk_relax_opts_default()
                              with grad_tol 1e-9 */
    double polish_tol;     /* Newton polish of the flat state to this max gradient; 1e-12
                              (0 = no polish) */
    size_t fixed_node;     /* node fixed to remove the z translation; 0 */
    double sign_floor;     /* as in pk_hessian_opts; 1e-3 */
} pk_threshold_opts;

pk_threshold_opts pk_threshold_opts_default(void);

typedef struct {
    int has_threshold;    /* 0 when kt*B + S stays positive definite down to kt ~ 0 (no
                             buckling, e.g. eps <= 0); the fields below are then infinite */
    double kappa_tilde_c; /* geometric mean of the final bracket */
    double kt_lo, kt_hi;  /* kt_hi*B + S positive definite, kt_lo*B + S not (both proved) */
    double gamma_c, gamma_lo, gamma_hi; /* the same in gamma (gamma_lo = gamma(kt_hi)) */
    double omega0;                      /* Omega0 used in gamma, a0^2 */
    double mode_eigenvalue; /* lowest eigenvalue of kt_hi*B + S (>= 0, -> 0 at the threshold) */
    long mode_multiplicity; /* modes that go unstable inside the bracket: the negative
                               eigenvalues of kt_lo*B + S (pk_hessian_zz_inertia). Above 1 the
                               unstable mode is degenerate (symmetry) and its signs are one
                               arbitrary member */
    int mode_multiplicity_exact; /* 1: mode_multiplicity is proved (bordered Cholesky + Schur
                                    block) at kt_lo, or at kt_lo (1 - 1000 rtol) when an unstable
                                    eigenvalue is within round-off of zero at kt_lo; 0: not proved
                                    there either (more than PK_HESSIAN_MAX_BORDER modes: the
                                    LDL^T estimate, or a zero eigenvalue counted as unstable) */
    long factorizations;
    double flat_energy;   /* energy of the 2D-relaxed state */
    double flat_max_grad; /* its max gradient (in-plane and cell) */
    pk_stop flat_stop;    /* how its relaxation ended (FIRE, then Newton when polished) */
    double seconds;
} pk_threshold_result;

/* gamma_c of model m (its kappa_tilde is irrelevant: the flat state does not bend). x_flat
 * (pk_model_n_dof doubles, may be NULL) receives the flat state; mode (pk_model_n_nodes, may be
 * NULL) the unit unstable mode (heights, mean zero); signs (pk_model_n_impurities, may be NULL)
 * its impurity signs (pk_hessian_mode_signs). Returns PK_OK, PK_EINVAL, PK_ENOMEM, PK_ENUMERIC
 * (the flat relaxation failed) or PK_ELIB. */
int pk_threshold_linear(const pk_model *m, const pk_threshold_opts *o, pk_threshold_result *res,
                        double *x_flat, double *mode, signed char *signs, pk_err *err);

/* -- the threshold of a spin pattern -- */

typedef struct {
    double rms_floor;      /* buckled means RMS impurity height (about the mean height of all
                              nodes) above rms_floor, a0; default 1e-4 */
    double rtol;           /* bisection ends when gamma_hi/gamma_lo - 1 <= rtol; 1e-4 */
    double dz;             /* initial displacement of the impurities, a0; 0.1 */
    double gamma_start;    /* lower end of the bracket search; 0 = the linear gamma_c of the flat
                              state times (1 - 1e-3) */
    double gamma_max;      /* give up above this gamma; 1000 */
    pk_relax_opts relax;   /* first stage of each relaxation; default FIRE to 1e-7, at most
                              200000 evaluations */
    pk_newton_opts newton; /* second stage; default pk_newton_opts_default(), 100 steps */
    pk_omega0_conv omega0;
} pk_pattern_threshold_opts;

pk_pattern_threshold_opts pk_pattern_threshold_opts_default(void);

typedef struct {
    int found;       /* a bracket was found below gamma_max */
    double gamma_c;  /* geometric mean of the bracket */
    double gamma_lo; /* relaxation from the pattern does not keep it buckled */
    double gamma_hi; /* it does */
    double kappa_tilde_c;
    double rms_hi;       /* RMS impurity height at gamma_hi */
    int is_minimum_hi;   /* the relaxed state at gamma_hi passed the Hessian test */
    double gamma_linear; /* the flat state's linear-stability threshold (for comparison) */
    int n_relaxations;
    double seconds;
} pk_pattern_threshold_result;

/* Threshold of pattern spins (pk_model_n_impurities entries, +1/-1/0; 0 entries are ignored in
 * the comparison) on model m. Assumes that keeping the pattern is monotonic in gamma. Returns
 * PK_OK (res->found says whether a bracket exists below gamma_max), PK_EINVAL, PK_ENOMEM,
 * PK_ENUMERIC, PK_ELIB. */
int pk_threshold_pattern(const pk_model *m, const signed char *spins,
                         const pk_pattern_threshold_opts *o, pk_pattern_threshold_result *res,
                         pk_err *err);

/* The relaxation behind one step of the bisection (also usable on its own): relax the pattern at
 * gamma (FIRE then Newton, options as in o); x (n_dof, out) the final state, *rms its RMS impurity
 * height, *keeps whether it is buckled with the pattern. */
int pk_threshold_pattern_probe(const pk_model *m, const signed char *spins, double gamma,
                               const pk_pattern_threshold_opts *o, double *x, double *rms,
                               int *keeps, pk_err *err);

/* -- finite-size scan -- */

typedef struct {
    size_t n;             /* points */
    double gamma_inf;     /* intercept of gamma_c = gamma_inf + slope / R */
    double gamma_inf_err; /* its standard error (from the residuals; 0 when n == 2) */
    double slope, slope_err;
    double rms_residual; /* sqrt(mean squared residual) */
} pk_inverse_R_fit;

/* Least-squares fit of y = a + b/R to n >= 2 points. PK_OK or PK_EINVAL. */
int pk_threshold_fit_inverse_R(const double *R, const double *y, size_t n, pk_inverse_R_fit *fit,
                               pk_err *err);

/* gamma_c of a single impurity in the hexagonal (tri) or square domain of each radius R[i], eps and
 * k from params (kappa_tilde ignored). res: n results. Returns the first error. */
int pk_threshold_scan_R(pk_lattice_kind kind, const pk_params *params, const long *R, size_t n,
                        const pk_threshold_opts *o, pk_threshold_result *res, pk_err *err);

#ifdef __cplusplus
}
#endif
#endif
