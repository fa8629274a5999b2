/* The Ising description of relaxed minima (paper Sec. IV.A made quantitative): the shell
 * correlations of a pattern's canonical key, the fit of E/M = E0 + sum_s J_s phi_s (fit.h) to
 * rows of (phi, E/M, weight), and the ground state the fitted model predicts among all periodic
 * patterns up to a cell size (and the named candidate states). Works on arrays only: the rows of
 * a catalog are collected by pk_ising_data_from_catalog (fitdata.h). */
#ifndef PUCKER_ISING_H
#define PUCKER_ISING_H

#include <stddef.h>

#include "pucker/error.h"
#include "pucker/fit.h"
#include "pucker/lattice.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Fit data: one row per usable minimum (filled by pk_ising_data_from_catalog, fitdata.h, or by
 * the caller: then n, n_shells, phi, e and w are what pk_ising_fit reads). */
typedef struct {
    pk_lattice_kind lattice;
    long array_n, array_m;
    double eps, gamma;
    size_t n, n_shells;
    double *phi;       /* n x n_shells: phi_s = (z_s / 2) c_s, pairs per impurity times c_s */
    double *e;         /* energy per impurity */
    double *w;         /* weights */
    size_t *minimum;   /* catalog minimum index */
    size_t *n_reached; /* how many runs ended in it */
    int *is_minimum;   /* Hessian verdict (1, 0, -1 = unchecked) */
    char (*key)[256];  /* canonical final key */
    size_t n_excluded; /* minima left out (not proved minima, flat impurities, no key) */
    double e_flat;     /* opts.from_flat: energy per impurity of the relaxed flat state, already
                          subtracted from e; else 0 */
} pk_ising_data;

/* Free the arrays of d (allocated with malloc) and zero it. NULL is ignored. */
void pk_ising_data_free(pk_ising_data *d);

/* phi_s = (z_s / 2) c_s, s = 1..n_shells (<= PK_FIT_MAX_SHELLS), of the pattern with canonical
 * key `key` (supercell.h) on a host lattice of the given kind: pairs per impurity in shell s
 * times its spin correlation. *has_flat (may be NULL) says whether the pattern has flat ('0')
 * impurities. PK_OK or PK_EINVAL (malformed key, too many shells). */
int pk_ising_key_phi(pk_lattice_kind kind, const char *key, size_t n_shells, double *phi,
                     int *has_flat, pk_err *err);

/* Fit the data (wrapper of pk_fit_couplings); residuals etc. as there (each may be NULL). */
int pk_ising_fit(const pk_ising_data *d, pk_fit_result *res, double *residuals, double *loo,
                 int *outlier, pk_err *err);

/* A pattern and its predicted energy per impurity. */
typedef struct {
    char key[256];
    char name[32]; /* named state ("zigzag", ...) or "" */
    double e_pred;
} pk_ising_prediction;

/* The n_best lowest patterns of the fitted model among every inequivalent periodic pattern with
 * up to max_sites impurities per cell (<= 16) and the named states of the lattice, lowest first.
 * Patterns within 1e-12 of each other in energy are degenerate: all are listed. Returns the number
 * written (<= n_best) or a negative PK_E* code. */
long pk_ising_ground_states(pk_lattice_kind kind, long n, long m, const pk_fit_result *fit,
                            size_t max_sites, pk_ising_prediction *best, size_t n_best,
                            pk_err *err);

/* The named state whose canonical key is `key` on an (n, m) array, or NULL. */
const char *pk_ising_state_name(pk_lattice_kind kind, long n, long m, const char *key);

#ifdef __cplusplus
}
#endif
#endif
