/* Harmonic transition-state theory on a catalog's network (network.h): the Vineyard rate of every
 * saddle in both directions, the escape rate and lowest barrier out of every minimum, and mean
 * first-passage times by the master equation.
 *
 * Units: energy k*a0^2, time sqrt(m/k) with unit node mass m, temperature T in k*a0^2/k_B, rates
 * per unit time. Rate of leaving minimum a through saddle s (Vineyard, unit masses):
 *     k = (1/2pi) exp((ln_prod_a - ln_prod_s) / 2) exp(-(E_s - E_a) / T),
 * ln_prod the ln of the product of the positive Hessian eigenvalues (the negative one of s left
 * out). Approximation: the eigenvalues are those of the Hessian in the model's variables (scaled
 * node coordinates and the three cell strains, one node fixed), not of the mass-weighted Cartesian
 * Hessian the formula assumes: the scaled coordinates are Cartesian to O(strain), and the strains
 * are given unit mass. The exponent is exact; the prefactor carries this approximation
 * (docs/landscape.md "Networks"). Detailed balance k_ab/k_ba = exp(-(F_b - F_a)/T) with the
 * harmonic F = E + (T/2) ln_prod holds exactly by construction. */
#ifndef PUCKER_KINETICS_H
#define PUCKER_KINETICS_H

#include <stddef.h>

#include "pucker/error.h"
#include "pucker/model.h"
#include "pucker/network.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The rate above for one direction (barrier = E_s - E_a >= 0, T > 0); NAN for bad input. */
double pk_htst_rate(double ln_prod_min, double ln_prod_saddle, double barrier, double T);

/* The harmonic free energy E + (T/2) ln_prod (constants common to all minima dropped). */
double pk_htst_free_energy(double energy, double ln_prod, double T);

/* The escape of one minimum through the saddles found from it (rows with minimum_from = it, each
 * counted n_equivalent times). */
typedef struct {
    size_t n_saddles;      /* proved saddles out of it (rows, not counting equivalents) */
    double lowest_barrier; /* k*a0^2; NAN when none */
    long lowest_saddle;    /* its row, -1 when none */
    double escape_rate;    /* sum of the rates out (1/time units above); 0 when none */
    double escape_time;    /* 1 / escape_rate; INFINITY when none */
} pk_escape;

/* Escape of every minimum at temperature T (> 0): out has pk_network_n_minima entries (caller's).
 * PK_OK, PK_EINVAL (T <= 0 or not finite, NULL out). */
int pk_kinetics_escape(const pk_network *n, double T, pk_escape *out, pk_err *err);

/* The rate matrix of the network at T: rate[a * n_min + b] (a != b) sums the rates a -> b of the
 * saddles found from a (rows with minimum_from = a, each n_equivalent times) whose other side is
 * catalog minimum b; the reverse direction comes from the rows found from b (a single flip is
 * undone by a single flip, so the search from b finds the same saddle). Saddles joining a
 * minimum to itself are left out (they do not change the state). rate: n_min^2 doubles. */
int pk_kinetics_rate_matrix(const pk_network *n, double T, double *rate, pk_err *err);

/* Mean first-passage time from minimum `from` to minimum `to` at T, from the master equation
 * (tau_to = 0, sum_b k_ab (tau_b - tau_a) = -1 for a != to; a dense solve). PK_OK, PK_EINVAL (T,
 * ids), PK_ENUMERIC naming the states when `to` cannot be reached from `from`. */
int pk_kinetics_mfpt(const pk_network *n, double T, size_t from, size_t to, double *tau,
                     pk_err *err);

/* The same first-passage time by kinetic Monte Carlo on the same rate matrix (Gillespie: an
 * exponential waiting time of the total rate out, the next minimum chosen by its rate):
 * n_traj trajectories from `from` until `to`, each at most max_steps hops, the RNG seeded by
 * seed (xorshift64*; the same seed, the same numbers). *mean and *stderr_mean (its standard
 * error) are the caller's. PK_OK, PK_EINVAL (T, ids, n_traj < 2), PK_ENUMERIC when a
 * trajectory reaches a minimum without rates out or runs out of steps (named). */
int pk_kinetics_kmc(const pk_network *n, double T, size_t from, size_t to, size_t n_traj,
                    long max_steps, unsigned long seed, double *mean, double *stderr_mean,
                    pk_err *err);

/* -- export (docs/catalog.md "Export to PATHSAMPLE") -- */

typedef struct {
    size_t n_minima;       /* lines of min.data, records of points.min */
    size_t n_ts;           /* lines of ts.data, records of points.ts */
    size_t n_duplicates;   /* proved rows that are a transition state already written (the same
                              saddle found from its other side) */
    size_t n_skipped;      /* rows not written: failed searches, a side outside the catalog */
    size_t record_doubles; /* D: doubles per record of points.min and points.ts */
} pk_export_summary;

/* Write the network of catalog catalog_path into the existing directory dir: the PATHSAMPLE
 * files min.data, ts.data, points.min, points.ts, and network_minima.csv, network_saddles.csv,
 * network.json with the rates at T (layouts in docs/catalog.md). Every minimum needs its ln prod
 * (pucker connect has searched from it). sum (out) may be NULL. PK_OK, PK_EINVAL (T, a minimum
 * without ln prod), PK_EFORMAT (not a catalog, damaged network), PK_EIO naming the file,
 * PK_ENOMEM. */
int pk_kinetics_export(const char *catalog_path, double T, const char *dir, pk_export_summary *sum,
                       pk_err *err);

/* -- annealing (docs/landscape.md "Annealing") -- */

/* Duration of a linear cooling from T0 to T1 at cooling_rate (temperature per time unit). */
double pk_kinetics_anneal_time(double T0, double T1, double cooling_rate);

/* The Boltzmann occupation p[j] (n_minima, caller's; sums to 1) of the harmonic free energies
 * F_j = E_j + (T/2) ln_prod_j of the network's minima (network.h pk_minimum_rec: energy and ln
 * prod on the cell of each minimum's first record). PK_OK, PK_EINVAL (T, a minimum without ln
 * prod, named). */
int pk_kinetics_boltzmann(const pk_network *n, double T, double *p, pk_err *err);

/* Occupation of the minima after a linear cooling T(t) = T0 - cooling_rate * t from T0 down to
 * T1 (> 0), by the master equation dp_b/dt = sum_a (k_ab p_a - k_ba p_b) with the rate matrix at
 * T(t) (pk_kinetics_rate_matrix): n_steps equal steps in time, each the product of the exact
 * matrix exponentials of half a step's generator at the step's end and at its start temperature
 * (scaling and squaring with a (6,6) Pade approximant): second order in the step, and exact in
 * the quasi-static limit (fast rates end in the equilibrium of the rate matrix at T1). p0: the
 * occupation at T0 (n_minima doubles,
 * >= 0, summing to 1 within 1e-9), or NULL for the uniform one; p (n_minima, out): at T1. Cost
 * (n_steps + 1) * O(n_minima^3). PK_OK, PK_EINVAL (T0 <= T1, T1 <= 0, rate <= 0, steps, p0, more
 * than 2000 minima), PK_ENOMEM, PK_ENUMERIC. */
int pk_kinetics_anneal(const pk_network *n, double T0, double T1, double cooling_rate,
                       size_t n_steps, const double *p0, double *p, pk_err *err);

/* -- the rate theory against Langevin dynamics (docs/landscape.md "Langevin check") -- */

typedef struct {
    double T;           /* temperature, k*a0^2/k_B (required, > 0) */
    double friction;    /* the thermostat's gamma, 1/time; default 0.5 (as pucker anneal) */
    double dt;          /* time step; 0 = 0.1/sqrt(k + kappa_tilde) (as pucker anneal) */
    size_t n_traj;      /* trajectories from the minimum; default 50 */
    long max_steps;     /* steps per trajectory: at most (first passage, then censored), or
                           exactly after the equilibration (stationary); default 1e7 */
    double commit;      /* cores: an impurity is committed to a sign when its height (relative
                           to the mean z of the nodes) is past commit times its height at the
                           minimum, with that sign; default 0.5 */
    unsigned long seed; /* of the random stream (langevin_internal.h); default 1 */
    int stationary;     /* 1 (default): each trajectory first equilibrates in the basin for
                           burn_in steps, then runs max_steps counting every committed
                           transition out of the minimum's pattern or its mirror image (core
                           sets, langevin_internal.h) over the time spent there; 0: first
                           passage from rest in the minimum (each trajectory stops at its first
                           escape: biased low when slow modes have not equilibrated) */
    long burn_in;       /* equilibration steps (stationary); < 0 (default): 5 times the slowest
                           relaxation time of the minimum's modes, max(gamma/lambda_min, 2/gamma),
                           over dt */
} pk_langevin_check_opts;

pk_langevin_check_opts pk_langevin_check_opts_default(void);

#define PK_LV_CHECK_MODES 3 /* soft modes followed by pk_langevin_check */

typedef struct {
    size_t fixed_node;                         /* the pinned node: farthest from impurity 0 */
    double energy_min, energy_saddle, barrier; /* at the fixed cell, refined there */
    double max_grad_min, max_grad_saddle;      /* after the refinement (free variables) */
    long n_negative_min, n_negative_saddle;    /* of the pinned fixed-cell Hessian: 0 and 1 */
    double ln_prod_min, ln_prod_saddle;        /* ln prod of its positive eigenvalues */
    double lambda_neg;                         /* the saddle's negative eigenvalue */
    double rate_htst;         /* n_equivalent x Vineyard (unit masses in the model's variables) */
    double kramers;           /* sqrt(1 + a^2) - a, a = friction / (2 sqrt(-lambda_neg)) */
    double rate_kramers;      /* rate_htst x kramers */
    size_t n_traj, n_escaped; /* escapes: first passages, or transitions counted (stationary) */
    double total_time;        /* of all trajectories (escaped and censored), or the time spent
                                 in the minimum's pattern or its mirror image (stationary) */
    double mean_escape_time;  /* of the escaped ones (first passage; NAN when stationary) */
    double rate, rate_stderr; /* n_escaped / total_time (maximum likelihood for exponential
                                 times censored at max_steps), rate / sqrt(n_escaped) */
    double rate_stderr_traj;  /* the standard error of the rate from the spread of the counts
                                 between trajectories (ratio estimator; stationary, NAN else) */
    double lambda_min;        /* the minimum's lowest eigenvalue */
    /* the minimum's PK_LV_CHECK_MODES lowest eigenvalues, and the measured variance of x - x_min
     * along each eigenvector while in the minimum's core, over its harmonic value T/lambda (1 in
     * a harmonic well; stationary, NAN else) */
    double mode_lambda[PK_LV_CHECK_MODES], mode_var_ratio[PK_LV_CHECK_MODES];
    long burn_in; /* equilibration steps used (stationary) */
    double dt;
    long steps; /* all steps, equilibration included */
    double seconds;
} pk_langevin_check_result;

/* Escape rate of minimum x_min of model m at fixed cell (the strains of x_min) in Langevin
 * dynamics against harmonic TST of the same degrees of freedom. Both states are refined at that
 * cell by Newton on the node coordinates with the pinned node fixed (x_saddle, n_dof doubles,
 * model.h layout, a guess of the saddle: its strains are replaced by x_min's); the pinned,
 * fixed-cell Hessian (3 (n_nodes - 1) rows, dense) gives ln prod and the negative eigenvalue.
 * n_equivalent: saddles of the same energy out of x_min (the escape rate predicted is
 * n_equivalent x Vineyard x Kramers). Then n_traj trajectories of BAOAB (unit masses in the
 * model's variables: scaled node coordinates; strains and the pinned node frozen) start at rest
 * in the minimum; stationary (default): each equilibrates for burn_in steps and then counts the
 * committed transitions out of the minimum's pattern (and its mirror image) in max_steps; else
 * each runs until an impurity has flipped (commit) or max_steps. Deterministic for
 * a given seed. PK_OK, PK_EINVAL, PK_ENOMEM, PK_ENUMERIC (the states are not a minimum and an
 * index-1 saddle at the fixed cell, named with their counts), PK_ELIB. */
int pk_langevin_check(const pk_model *m, const double *x_min, const double *x_saddle,
                      size_t n_equivalent, const pk_langevin_check_opts *o,
                      pk_langevin_check_result *res, pk_err *err);

#ifdef __cplusplus
}
#endif
#endif
