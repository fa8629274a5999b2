/* Cluster expansion of the relaxed energy per impurity on an impurity superlattice (the Ising
 * analogy of paper Sec. IV.A beyond J1-J3): clusters of 2 and 4 impurities grouped into orbits by
 * the superlattice's symmetry (supercell.h: host point group + translations), their correlation
 * functions on periodic patterns, a least-squares fit of effective cluster interactions (ECIs)
 * with leave-one-out cross-validated forward selection, and ground states of the fitted model on
 * a supercell: proved by mixed-integer programming (GLPK), or by simulated annealing.
 *
 * Energy model: E/M = E0 + sum_a m_a J_a Phi_a, where Phi_a is the mean over the cluster images of
 * orbit a of the product of their spins and m_a the number of images per impurity; for a pair
 * shell m_a = z_s / 2 and J_a is the coupling of one pair (H = sum_pairs J s_i s_j, the J_s of
 * ising.h). The relaxed energy is even under z -> -z (every impurity flipped), so clusters with an
 * odd number of impurities have zero ECIs: only 2- and 4-body clusters exist here. */
#ifndef PUCKER_CLUSTER_H
#define PUCKER_CLUSTER_H

#include <stddef.h>

#include "pucker/error.h"
#include "pucker/ising.h"
#include "pucker/supercell.h"

#ifdef __cplusplus
extern "C" {
#endif

#define PK_CLUSTER_MAX_ORBITS 64
#define PK_CLUSTER_MAX_BODY 4
#define PK_CLUSTER_MAX_CUTOFF 8.0   /* largest cluster diameter accepted, in impurity spacings */
#define PK_CLUSTER_MAX_FOURIER_N 16 /* largest truncation of the long-range term */

/* Which clusters: all pairs with distance <= pair_cutoff and all 4-body clusters whose six
 * distances are all <= quad_cutoff (distances in units of the impurity spacing |b1|; 0 = none). */
typedef struct {
    double pair_cutoff;
    double quad_cutoff;
} pk_cluster_spec;

/* The long-range pair term of the Fourier theory (docs/cluster.md), one more column of the fit:
 * the continuum quadratic energy of the pattern,
 *   F = sum_K |s(K)|^2 V(K) / g0^4,   V(K) = K^4/2 - (gamma/4v) sum_G |K x G|^2/|G|^2,
 * over the wavevectors K != 0 of the pattern's reciprocal lattice in the polygon of radius n*g0
 * (hexagon on the triangular superlattice, square on the square one: the truncation of
 * fourier.h), s(K) = (1/N) sum_j s_j exp(-i K.r_j), and G the nonzero impurity reciprocal
 * vectors in the polygon with -G-K in it and nonzero: Eq. (quad) of fourier.h with the height
 * modes f(K) = s(K), in units of kappa g0^4 per unit area. Since s(K + G) = s(K) it is a pair
 * interaction of all ranges, F = sum_q |s(q)|^2 sum_G V(q + G). */
typedef struct {
    int enabled;  /* 1: add the orbit "fourier"; default 0 */
    int n;        /* truncation (Gmax = n g0), 1..PK_CLUSTER_MAX_FOURIER_N; 0 (default) = the host
                     lattice's Brillouin zone: tri (n,m) arrays sqrt((n^2+nm+m^2)/3), square
                     |b1|/2, rounded down, at least 1 (4 for tri (4,4), 2 for square (0,4)) */
    double gamma; /* gamma = Y Omega0/kappa of the kernel (the catalog's); must be > 0 when
                     enabled; default 0 (the caller sets it) */
} pk_cluster_fourier_opts;

pk_cluster_fourier_opts pk_cluster_fourier_opts_default(void);

/* Parse "pairs=R[,quads=R]" (either order, at least one item; e.g. "pairs=2" is J1-J3 on the
 * triangular superlattice). PK_OK, or PK_EINVAL naming the bad item (unknown body, a cutoff that
 * is not a number in [0, PK_CLUSTER_MAX_CUTOFF], "triplets": zero by the z -> -z symmetry,
 * "fourier": only pk_cluster_spec_parse_fourier takes it). */
int pk_cluster_spec_parse(const char *text, pk_cluster_spec *spec, pk_err *err);
/* The same with the item "fourier[=N]" too (e.g. "pairs=2,fourier": J1-J3 plus the long-range
 * term at the host Brillouin-zone truncation; "fourier" alone: E0 and the term). *fourier gets
 * enabled and n (1..PK_CLUSTER_MAX_FOURIER_N, else PK_EINVAL); its gamma is left 0 for the caller.
 * Both outputs are written only on PK_OK. */
int pk_cluster_spec_parse_fourier(const char *text, pk_cluster_spec *spec,
                                  pk_cluster_fourier_opts *fourier, pk_err *err);

/* One orbit of clusters. Points are superlattice coordinates (u, v) (supercell.h). */
typedef struct {
    size_t n_body;                       /* 2 or 4 */
    double diameter;                     /* largest distance between two of its points, |b1| = 1 */
    size_t multiplicity;                 /* images per impurity, m_a (pairs: z_s / 2) */
    long points[PK_CLUSTER_MAX_BODY][2]; /* a representative, sorted, first point (0, 0) */
    char name[24];  /* "pair1" (nearest) ... "quad1" ... in the set's order; "fourier" */
    int is_fourier; /* 1 for the long-range term (always the last orbit): n_body 2, multiplicity
                       1, diameter INFINITY, no points; its feature is F of pk_cluster_fourier_opts
                       and its "ECI" the amplitude of F in energy per impurity */
} pk_cluster_orbit;

typedef struct pk_cluster_set pk_cluster_set; /* opaque; immutable after creation */

/* The orbits of spec on superlattice sl, ordered by body count, then diameter, then
 * representative. The set copies what it needs from sl. NULL with err set: PK_EINVAL (no
 * cluster within the cutoffs, more than PK_CLUSTER_MAX_ORBITS orbits), PK_ENOMEM. */
pk_cluster_set *pk_cluster_set_create(const pk_superlattice *sl, const pk_cluster_spec *spec,
                                      pk_err *err);
/* The same plus the long-range term when fourier (may be NULL) is enabled: the orbit "fourier",
 * last. NULL with err set also for gamma not > 0 or n out of range (PK_EINVAL). */
pk_cluster_set *pk_cluster_set_create_fourier(const pk_superlattice *sl,
                                              const pk_cluster_spec *spec,
                                              const pk_cluster_fourier_opts *fourier, pk_err *err);
void pk_cluster_set_destroy(pk_cluster_set *cs);
size_t pk_cluster_set_n_orbits(const pk_cluster_set *cs);
/* Orbit i (borrowed, valid until destroy), or NULL if i is out of range. */
const pk_cluster_orbit *pk_cluster_set_orbit(const pk_cluster_set *cs, size_t i);
/* The truncation n of the set's fourier term (Gmax = n g0), or 0 when it has none. */
int pk_cluster_set_fourier_n(const pk_cluster_set *cs);
/* The images of orbit i's representative (all distinct clusters of the orbit, up to translation,
 * each sorted with first point (0, 0)) into pts (cap entries); returns their number (which equals
 * the multiplicity), even if more than cap. */
size_t pk_cluster_set_members(const pk_cluster_set *cs, size_t i,
                              long (*pts)[PK_CLUSTER_MAX_BODY][2], size_t cap);

/* Correlations Phi_a (n_orbits values, in [-1, 1]) of the periodic pattern spins (+-1, h.p*h.r
 * entries in pk_hnf order) on supercell h: the mean over every impurity t of h and every image c
 * of the orbit of prod_{x in c} s(t + x), positions reduced into the cell; for the fourier orbit
 * the value F of pk_cluster_fourier_opts (not bounded by 1). PK_OK, PK_EINVAL (a spin not +-1, a
 * bad cell), PK_ENOMEM. */
int pk_cluster_corr(const pk_cluster_set *cs, pk_hnf h, const signed char *spins, double *corr,
                    pk_err *err);
/* The fit features m_a Phi_a (clusters per impurity times their correlation) of the pattern with
 * canonical key `key`. *has_flat (may be NULL) is set when it has flat impurities: then PK_OK with
 * features left undefined. PK_OK or PK_EINVAL (malformed key). */
int pk_cluster_features_key(const pk_cluster_set *cs, const char *key, double *features,
                            int *has_flat, pk_err *err);

/* -- fitting -- */

typedef struct {
    int select;   /* 0: fit every orbit; 1: forward selection, adding at each step the orbit that
                     lowers the leave-one-out RMS most, until none lowers it; default 0 */
    double rcond; /* singular values <= rcond * largest count as zero (rank); default 1e-10 */
} pk_cluster_fit_opts;

pk_cluster_fit_opts pk_cluster_fit_opts_default(void);

typedef struct {
    size_t n_data, n_orbits;             /* data points and candidate orbits */
    size_t n_selected;                   /* orbits in the model (n_params = 1 + n_selected) */
    size_t orbit[PK_CLUSTER_MAX_ORBITS]; /* their indices in the set, ascending */
    double e0, e0_err;                   /* constant term and its standard error */
    double eci[PK_CLUSTER_MAX_ORBITS];   /* J_a of orbit[k] */
    double eci_err[PK_CLUSTER_MAX_ORBITS];
    double rms_residual; /* sqrt(sum w r^2 / sum w) */
    double cv_rmse;      /* leave-one-out RMS with the same weights (of the selected model; with
                            select = 1 it is optimistic by the selection itself) */
    double condition;    /* 2-norm condition number of the weighted design */
} pk_cluster_fit;

/* Fit e (n_data energies per impurity) to features (n_data x n_orbits row-major, from
 * pk_cluster_features_key) with weights w (n_data > 0 values, NULL = all 1). Never fits more
 * parameters than the data determine: PK_EINVAL when n_data <= 1 + n_orbits for select = 0
 * (underdetermined: no residual left), or when the design is rank-deficient (the catalog cannot
 * tell the clusters apart), or when n_data < 3 for select = 1; messages name the counts and the
 * clusters. Also PK_EINVAL for non-finite input, PK_ENOMEM, PK_ENUMERIC. */
int pk_cluster_fit_run(size_t n_data, size_t n_orbits, const double *features, const double *e,
                       const double *w, const pk_cluster_fit_opts *opts, pk_cluster_fit *res,
                       pk_err *err);

/* Energy per impurity the fit predicts for features (n_orbits values). */
double pk_cluster_fit_predict(const pk_cluster_fit *fit, const double *features);

/* The n_best lowest patterns of the fitted model among all inequivalent periodic patterns with up
 * to max_sites (1..16) impurities per cell and the named states, lowest first, names filled from
 * ising.h. Returns the number written or a negative PK_E* code. */
long pk_cluster_ground_states(const pk_cluster_set *cs, const pk_cluster_fit *fit, size_t max_sites,
                              pk_ising_prediction *best, size_t n_best, pk_err *err);

/* -- ground states on a supercell -- */

/* Energy per impurity of the fitted model for spins (+-1) on supercell h. PK_OK, PK_EINVAL (a
 * selected cluster does not fit h: two of its sites fall on the same impurity of h; the fourier
 * term on a cell of more than 1024 impurities), PK_ENOMEM. The fourier term enters as the pair
 * interaction it is on the cell (every pair of impurities of h), so MIP and annealing see it. */
int pk_cluster_energy(const pk_cluster_set *cs, const pk_cluster_fit *fit, pk_hnf h,
                      const signed char *spins, double *e_per_site, pk_err *err);

/* The flip couplings of the fourier term of fit on supercell h: w (h.p*h.r values, indexed by
 * pk_hnf_index of the offset d; w[0] = 0) such that flipping impurity q of any pattern s changes
 * the term's energy of the cell (h.p*h.r times its part of E/M) by
 * -2 s_q sum_{d != 0} w[d] s(q + d). All zero when fit has not selected the term. PK_OK,
 * PK_EINVAL (a bad cell, the term on more than 1024 impurities), PK_ENOMEM. */
int pk_cluster_fourier_flip_couplings(const pk_cluster_set *cs, const pk_cluster_fit *fit, pk_hnf h,
                                      double *w, pk_err *err);

typedef struct {
    double time_limit; /* seconds of GLPK branch and bound; 0 = none; default 60 */
} pk_cluster_mip_opts;

pk_cluster_mip_opts pk_cluster_mip_opts_default(void);

/* The ground state of the fitted model on supercell h by mixed-integer programming (Larsen,
 * Jacobsen & Schiotz, PRL 121, 256101 (2018)): binary site variables x = (1 + s) / 2, one
 * linearised variable per product of sites, GLPK's branch and cut. spins (h.p*h.r, out),
 * *e_per_site (out), *is_proved (out, may be NULL): 1 when GLPK proved optimality, 0 when the time
 * limit stopped it (then the best state found). PK_OK, PK_EINVAL (a cluster does not fit h),
 * PK_ENOMEM, PK_ELIB (GLPK failed). */
int pk_cluster_mip_ground_state(const pk_cluster_set *cs, const pk_cluster_fit *fit, pk_hnf h,
                                const pk_cluster_mip_opts *opts, signed char *spins,
                                double *e_per_site, int *is_proved, pk_err *err);

typedef struct {
    unsigned long seed;    /* default 1 */
    size_t n_sweeps;       /* Metropolis sweeps per restart; default 2000 */
    size_t n_restarts;     /* independent runs from random states, best kept; default 4 */
    double t_start, t_end; /* geometric temperature schedule in units of the cell's energy (N
                              times E/M, so a flip's energy change); 0 = from the ECIs: t_start =
                              the largest sum of |J| over the clusters of one impurity, t_end =
                              1e-3 of it */
} pk_cluster_anneal_opts;

pk_cluster_anneal_opts pk_cluster_anneal_opts_default(void);

/* The lowest state simulated annealing of the fitted model finds on supercell h (not proved).
 * spins (h.p*h.r, out), *e_per_site (out). PK_OK, PK_EINVAL, PK_ENOMEM. */
int pk_cluster_anneal(const pk_cluster_set *cs, const pk_cluster_fit *fit, pk_hnf h,
                      const pk_cluster_anneal_opts *opts, signed char *spins, double *e_per_site,
                      pk_err *err);

#ifdef __cplusplus
}
#endif
#endif
