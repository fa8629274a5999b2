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

/* Counting committed transitions between cores (core sets) along a trajectory: a core is a
 * region deep inside one basin (e.g. every flipped height past half its value at the minimum),
 * labelled by a non-negative id; between cores (id -1) the trajectory still belongs to the last
 * core it visited, so recrossings of the barrier top that fall back are not counted. A class of
 * cores (e.g. a state and its mirror image) is watched: a transition out of it is counted when the
 * trajectory enters a core different from its last one while that last one is in the class, and
 * time_in is the time spent with the last core in the class; the rate out of the class is
 * n_out / time_in (maximum likelihood for a Markov jump process between the cores). */
typedef struct {
    long last;      /* id of the last core visited, -1 for none yet */
    int last_in;    /* whether it is in the watched class */
    long n_out;     /* transitions counted */
    double time_in; /* time counted with the last core in the class */
} pk_lv_cores;

/* Start in core `core` (or -1), in the class or not, with nothing counted. */
static inline void pk_lv_cores_start(pk_lv_cores *c, long core, int in_class)
{
    c->last = core;
    c->last_in = core >= 0 && in_class;
    c->n_out = 0;
    c->time_in = 0.0;
}

/* One step of length dt that ended in core `core` (-1: between cores; in_class: whether that core
 * is in the watched class); counting 0 (e.g. during an equilibration) follows the cores without
 * counting time or transitions. */
static inline void pk_lv_cores_step(pk_lv_cores *c, long core, int in_class, int counting,
                                    double dt)
{
    if (counting && c->last_in)
        c->time_in += dt;
    if (core >= 0 && core != c->last) {
        if (counting && c->last_in)
            c->n_out++;
        c->last = core;
        c->last_in = in_class != 0;
    }
}

#endif
