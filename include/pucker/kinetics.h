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

#ifdef __cplusplus
}
#endif
#endif
