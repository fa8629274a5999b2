/* A finite patch of the triangular host lattice with free edges (paper Sec. II, Fig. cappbc(a):
 * "impurities can more easily buckle near free edges"): the same energy, Eq. (discen), as the
 * periodic model, in plain Cartesian coordinates, with a FIRE 2.0 minimiser, a Langevin
 * simulated-annealing protocol followed by a quench, and observables of the cap-like state of a
 * (1,1) array (heights, a sphere and a paraboloid fit). The energy is the periodic model's kernel
 * on the sheet's own bond, face and hinge lists: an edge on the boundary has one face, is not a
 * hinge and carries no bending term. */
#ifndef PUCKER_FREESHEET_H
#define PUCKER_FREESHEET_H

#include <stddef.h>

#include "pucker/energy.h"
#include "pucker/error.h"
#include "pucker/model.h"
#include "pucker/stop.h"

#ifdef __cplusplus
extern "C" {
#endif

/* -- the sheet --
 * Nodes are the host sites (i, j) at i*a1 + j*a2 (a1 = (1, 0), a2 = (1/2, sqrt(3)/2), a0 = 1)
 * inside the hexagon of radius R about site (0, 0): max(|i|, |j|, |i + j|) <= R, 3R^2 + 3R + 1
 * nodes, numbered row by row (j from -R to R, then i increasing). Bonds join nearest neighbours
 * (rest length a0, a0*(1+eps) with one impurity end, a0*(1+2eps) with two, as in model.h); faces
 * are the lattice triangles, counter-clockwise in the reference plane; hinges are the edges that
 * border two faces (interior edges) and carry kt*|n_a - n_b|^2/2. The 6R boundary edges carry
 * none.
 *
 * State: x has 3*n_nodes doubles, node i at Cartesian (x[3i], x[3i+1], x[3i+2]). No cell and no
 * strain variables: the sheet is free, and its energy is invariant under rigid motions. */
typedef struct pk_freesheet pk_freesheet; /* opaque; holds evaluation workspace: one per thread */

/* Build the hexagonal patch of radius `radius` with impurities imp (kind NONE; SINGLE = site
 * (0, 0) only; ARRAY = the (n, m) superlattice through (0, 0), b1 = n*a1 + m*a2 and b2 = b1
 * turned by 60 degrees, as in model.h; SITES = the listed sites, each inside the patch; copied)
 * and parameters params (checked with pk_params_check). For ARRAY the radius must be at least
 * twice the hexagonal length max(|n|, |m|, |n + m|) of b1, so that the central impurity has at
 * least one full shell of neighbouring impurities inside the patch. radius <= 2000.
 * Returns NULL with err set: PK_EINVAL (parameters, radius, degenerate array, a site outside or
 * duplicated), PK_ENOMEM. */
pk_freesheet *pk_freesheet_create(long radius, const pk_impurities *imp, const pk_params *params,
                                  pk_err *err);
/* Free the sheet; NULL is ignored. */
void pk_freesheet_destroy(pk_freesheet *s);

long pk_freesheet_radius(const pk_freesheet *s);
pk_params pk_freesheet_params(const pk_freesheet *s);
size_t pk_freesheet_n_nodes(const pk_freesheet *s);
size_t pk_freesheet_n_bonds(const pk_freesheet *s);
size_t pk_freesheet_n_faces(const pk_freesheet *s);
/* Interior edges (bonds with two faces): 3R(3R - 1) for radius R (of 9R^2 + 3R bonds). */
size_t pk_freesheet_n_hinges(const pk_freesheet *s);
size_t pk_freesheet_n_impurities(const pk_freesheet *s);
/* Host site (i, j) of node n. */
void pk_freesheet_site(const pk_freesheet *s, size_t n, long *i, long *j);
/* Node of site (i, j), or -1 if the site is outside the patch. */
long pk_freesheet_node_of_site(const pk_freesheet *s, long i, long j);
int pk_freesheet_is_impurity(const pk_freesheet *s, size_t n);
/* Node on the rim: hexagonal distance R from the centre. */
int pk_freesheet_is_boundary(const pk_freesheet *s, size_t n);
/* Node of impurity q (impurities numbered in node order). */
size_t pk_freesheet_impurity_node(const pk_freesheet *s, size_t q);
/* Bond b: end nodes and rest length (a0 units). */
void pk_freesheet_bond(const pk_freesheet *s, size_t b, size_t *i, size_t *j, double *rest);
/* Face f: corner nodes, counter-clockwise in the reference plane. */
void pk_freesheet_face(const pk_freesheet *s, size_t f, size_t corner[3]);
/* Hinge h: its bond and the two faces that share it. */
void pk_freesheet_hinge(const pk_freesheet *s, size_t h, size_t *bond, size_t *face_a,
                        size_t *face_b);

/* The flat reference state (lattice positions, z = 0) into x (3*n_nodes doubles). */
void pk_freesheet_reference_state(const pk_freesheet *s, double *x);

/* Energy of state x; grad (3*n_nodes, may be NULL) receives dE/dx, parts (may be NULL) the
 * split. Allocates nothing (uses the sheet's workspace, hence not const). A non-finite result
 * (NaN coordinates, a degenerate face with kt > 0) is returned as is: callers check isfinite. */
double pk_freesheet_energy(pk_freesheet *s, const double *x, double *grad, pk_energy_parts *parts);

/* -- relaxation: FIRE 2.0 on the node coordinates -- */

typedef struct {
    double grad_tol; /* converged when max |dE/dx| < grad_tol, k*a0; default 1e-9 */
    long max_evals;  /* evaluation budget; default 1000000 */
    int flat;        /* z frozen at 0 (2D relaxation of the flat sheet); default 0 */
    /* FIRE 2.0, defaults and meaning as in relax.h (LAMMPS' fire) */
    double fire_dt;       /* initial step; 0 = auto 0.05/sqrt(k + kt) as relax.h */
    double fire_dt_max;   /* multiple of fire_dt; 10 */
    double fire_dt_min;   /* multiple of fire_dt; 0.02 */
    double fire_alpha0;   /* 0.25 */
    double fire_f_alpha;  /* 0.99 */
    double fire_f_inc;    /* 1.1 */
    double fire_f_dec;    /* 0.5 */
    int fire_n_delay;     /* 20 */
    double fire_max_step; /* largest displacement of one coordinate per step, a0; 0.1 */
} pk_freesheet_relax_opts;

pk_freesheet_relax_opts pk_freesheet_relax_opts_default(void);
/* PK_OK or PK_EINVAL naming the bad field. */
int pk_freesheet_relax_opts_check(const pk_freesheet_relax_opts *o, pk_err *err);

typedef struct {
    pk_stop stop; /* CONVERGED, MAXEVAL or NONFINITE (relax.h) */
    int converged;
    double energy;
    pk_energy_parts parts;
    double max_grad; /* max |dE/dx| at the returned state */
    long iterations;
    long evaluations;
    double seconds;
} pk_freesheet_relax_result;

/* Relax x (3*n_nodes, in/out) with FIRE 2.0. The forces of a rigid-motion-invariant energy have
 * zero sum and zero torque, and FIRE starts at rest and only mixes the velocity with the force,
 * so net momentum stays zero and the rigid modes are not excited (up to round-off); with
 * opts->flat the z coordinates are set to 0 first and kept there. Returns PK_OK (res->stop says
 * why it stopped), PK_EINVAL (options), PK_ENOMEM. */
int pk_freesheet_relax(pk_freesheet *s, double *x, const pk_freesheet_relax_opts *opts,
                       pk_freesheet_relax_result *res, pk_err *err);

/* -- simulated annealing: Langevin dynamics with a falling temperature, then a FIRE quench -- */

typedef enum {
    PK_ANNEAL_LINEAR = 0,    /* T = T0 * (1 - t/steps) */
    PK_ANNEAL_GEOMETRIC = 1, /* T = T0 * (t_ratio)^(t/steps), then the quench */
} pk_anneal_schedule;

int pk_anneal_schedule_parse(const char *name, pk_anneal_schedule *sch, pk_err *err);
const char *pk_anneal_schedule_name(pk_anneal_schedule sch);

/* Called every progress_every steps of the dynamics (library code never prints). */
typedef void (*pk_anneal_progress_fn)(void *ctx, long step, long n_steps, double temperature,
                                      double energy);

typedef struct {
    long steps;                  /* Langevin steps; default 20000 (0 = quench only) */
    double t0;                   /* initial temperature, k*a0^2 (k_B = 1); default 1e-3 */
    pk_anneal_schedule schedule; /* default linear */
    double t_ratio;              /* geometric: T at the last step / T0; default 1e-3 */
    double friction;             /* Langevin friction, 1/time (unit masses); default 0.5 */
    double dt;                   /* time step; 0 = auto 0.1/sqrt(k + kt) (a fifth of the stability
                                    limit ~ 2/omega_max of the stiffest spring mode, omega_max^2 ~ 12k) */
    double dz0;                  /* amplitude of the uniform random initial heights added to z, a0;
                                    default 0.05 */
    unsigned long seed;          /* RNG seed (private xorshift64* stream); default 1 */
    pk_freesheet_relax_opts quench; /* the final FIRE quench (default options) */
    pk_anneal_progress_fn progress; /* may be NULL */
    void *progress_ctx;
    long progress_every; /* default 1000 */
} pk_freesheet_anneal_opts;

pk_freesheet_anneal_opts pk_freesheet_anneal_opts_default(void);
int pk_freesheet_anneal_opts_check(const pk_freesheet_anneal_opts *o, pk_err *err);

typedef struct {
    pk_freesheet_relax_result quench; /* the final FIRE quench (its energy is the result) */
    double energy_dynamics_end;       /* E at the end of the dynamics, before the quench */
    long steps;
    double seconds_dynamics;
    double seconds; /* total */
} pk_freesheet_anneal_result;

/* Anneal x (3*n_nodes, in/out; usually the reference state): add the random heights, run the
 * Langevin dynamics (BAOAB splitting, unit masses) with the temperature schedule, then quench
 * with FIRE, then put the result in the canonical frame (pk_freesheet_align). Rigid-body modes:
 * the random kicks have a net momentum and angular momentum, so after every step the centre-of-
 * mass velocity and the rigid rotation (omega = I^-1 L about the centre of mass) are removed
 * from the velocities; the sheet neither drifts nor spins. Results are identical for a given
 * seed. Returns PK_OK (res->quench.stop says how the quench ended), PK_EINVAL, PK_ENOMEM,
 * PK_ENUMERIC (the dynamics became non-finite: dt too large or T0 too high). */
int pk_freesheet_anneal(pk_freesheet *s, double *x, const pk_freesheet_anneal_opts *opts,
                        pk_freesheet_anneal_result *res, pk_err *err);

/* -- observables -- */

/* Move x rigidly into the canonical frame: centre of mass at the origin, the least-squares plane
 * of all nodes horizontal (its normal turned onto z by the smallest rotation), and oriented so
 * that the central node lies above the mean height of the rim (a cap opens downwards). Energy
 * is unchanged. */
void pk_freesheet_align(const pk_freesheet *s, double *x);

typedef struct {
    pk_energy_parts parts;
    /* heights in the aligned frame, relative to the mean height of the rim nodes */
    double imp_height_mean, imp_height_min, imp_height_max;
    double cap_height; /* central node (site (0, 0)) above the rim mean */
    /* pucker of each impurity: its height minus the mean height of its six neighbours */
    double pucker_mean, pucker_min, pucker_max;
    size_t n_pucker_up, n_pucker_down; /* impurities with pucker > 0 and < 0 */
    /* least-squares paraboloid z = c0 + (kappa/2)*(x^2 + y^2) about the centre of mass (aligned
     * frame; kappa < 0 for a cap): the mean curvature measure, 1/a0 */
    double curvature;
    /* algebraic least-squares sphere |r - c|^2 = rho^2 through all nodes: radius (infinite for
     * a plane) and the RMS of |r - c| - rho */
    double sphere_radius, sphere_rms;
    double rms_z; /* RMS height of all nodes about their mean (aligned frame) */
} pk_freesheet_obs;

/* Observables of x (3*n_nodes; aligned in place with pk_freesheet_align). Returns PK_OK or
 * PK_ENUMERIC (non-finite energy). */
int pk_freesheet_observe(pk_freesheet *s, double *x, pk_freesheet_obs *obs, pk_err *err);

/* Mean height relative to the rim mean in each hexagonal shell d = 0..R about the centre
 * (aligned frame; x must already be aligned). profile has R + 1 doubles. */
void pk_freesheet_shell_profile(const pk_freesheet *s, const double *x, double *profile);

#ifdef __cplusplus
}
#endif
#endif
