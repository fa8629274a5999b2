/* Langevin dynamics (library-private): the one BAOAB integrator (half kick, half drift,
 * Ornstein-Uhlenbeck thermostat, half drift, half kick; unit masses, k_B = 1) shared by the free
 * sheet's annealing (freesheet_anneal.c, which defines it) and the rate check of the periodic
 * membrane (src/landscape/langevin_check.c), with its private xorshift64* stream and Box-Muller
 * normals, so a given seed gives the same bits every time. */
#ifndef PUCKER_LANGEVIN_INTERNAL_H
#define PUCKER_LANGEVIN_INTERNAL_H

#include <stddef.h>
#include <stdint.h>

#include "pucker/error.h"
#include "util/util_internal.h"

/* util_internal.h's xorshift64* stream, private to one run */
typedef pk_rng pk_lv_rng;

/* Seed (0 is replaced by a fixed constant) and decorrelate nearby seeds (8 draws). */
void pk_lv_rng_seed(pk_lv_rng *r, unsigned long seed);
#define pk_lv_rng_next pk_rng_next
#define pk_lv_uniform pk_rng_uniform_open /* in (0, 1): 53 random bits, never 0 */
#define pk_lv_normal pk_rng_normal        /* standard normal, Box-Muller in pairs */

/* The system: energy and gradient g (n doubles) at x; returns the energy. */
typedef double (*pk_lv_energy_fn)(void *ctx, const double *x, double *g);
/* Called after the thermostat on the velocities (e.g. remove rigid motions, pin variables);
 * may be NULL. */
typedef void (*pk_lv_project_fn)(void *ctx, const double *x, double *v);
/* The temperature of step t (0-based). */
typedef double (*pk_lv_temperature_fn)(void *ctx, long t, long n_steps);
/* After step t (its final kick), with the energy e at the new x; a non-zero return stops the
 * run after that step (*steps_done = t + 1). May be NULL. */
typedef int (*pk_lv_observe_fn)(void *ctx, long t, long n_steps, double T, const double *x,
                                double e);

typedef struct {
    size_t n;         /* variables */
    long n_steps;     /* steps at most */
    double dt;        /* time step */
    double friction;  /* the thermostat's friction gamma (1/time): c1 = exp(-gamma dt) */
    const char *what; /* name in the error message, e.g. "annealing" */
    pk_lv_energy_fn energy;
    pk_lv_project_fn project;
    pk_lv_temperature_fn temperature;
    pk_lv_observe_fn observe;
    void *ctx;
} pk_lv_opts;

/* Run BAOAB from x, v (n doubles each, in/out); g (n, in/out) must hold the gradient at x and
 * *e its energy on entry, both are those of the final x on return. *steps_done (may be NULL):
 * steps taken. PK_OK, or PK_ENUMERIC when the energy becomes non-finite (naming the step, T and
 * dt). */
int pk_lv_run(const pk_lv_opts *o, pk_lv_rng *r, double *x, double *v, double *g, double *e,
              long *steps_done, pk_err *err);

#endif
