/* Energy and exact analytic gradient of the discrete model, paper Eq. (discen):
 *   E = (k/2) sum_bonds (|r_i - r_j| - a_ij)^2 + kt sum_hinges (1 - n_a . n_b),
 * as a function of the 3N node coordinates and the 3 cell strains (layout in model.h).
 * The bending term is evaluated as kt*|n_a - n_b|^2/2, equal to kt*(1 - n_a.n_b) for unit
 * normals but free of cancellation for nearly flat sheets. */
#ifndef PUCKER_ENERGY_H
#define PUCKER_ENERGY_H

#include <stddef.h>

#include "pucker/error.h"
#include "pucker/model.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    double total;   /* stretch + bend */
    double stretch; /* spring part */
    double bend;    /* dihedral part */
} pk_energy_parts;

/* An evaluator holds the workspace for one model; evaluation allocates nothing. One evaluator per
 * thread: evaluators of the same model may run concurrently. */
typedef struct pk_evaluator pk_evaluator;

/* Create an evaluator for model m (borrowed: m must outlive the evaluator). NULL on ENOMEM. */
pk_evaluator *pk_evaluator_create(const pk_model *m, pk_err *err);
void pk_evaluator_destroy(pk_evaluator *ev);
const pk_model *pk_evaluator_model(const pk_evaluator *ev);

/* Energy of state x (pk_model_n_dof doubles). If grad is not NULL it receives dE/dx (same
 * layout). If parts is not NULL it receives the split. Returns the total energy; a non-finite
 * result (NaN or inf coordinates, degenerate faces) is returned as is: callers check isfinite. */
double pk_energy_eval(pk_evaluator *ev, const double *x, double *grad, pk_energy_parts *parts);

/* Split each pk_energy_eval of this evaluator over n_threads threads (1 = the calling thread
 * only, the default). Results are bit-identical for every thread count. Threads are started here
 * and kept until the evaluator is destroyed or this is called again; between evaluations they
 * spin for about a millisecond, then sleep. Only the row kernel uses them (energy_internal.h);
 * at most one thread per lattice row is used. Returns PK_OK, PK_EINVAL (n_threads outside
 * 1..64), PK_ENOMEM, or PK_ELIB (a thread could not be started; the evaluator then runs on one
 * thread). */
int pk_evaluator_set_threads(pk_evaluator *ev, int n_threads, pk_err *err);
/* The thread count last set (1 by default). */
int pk_evaluator_threads(const pk_evaluator *ev);

/* Per-node split of the energy of x (not for hot loops): a bond's energy goes half to each end,
 * a hinge's energy one sixth to each of the six corners of its two faces. e_stretch and e_bend
 * have n_nodes doubles each; either may be NULL. */
void pk_energy_node_split(pk_evaluator *ev, const double *x, double *e_stretch, double *e_bend);

/* Largest |component| of a gradient over the node part and over the cell part. */
void pk_grad_max(const pk_model *m, const double *grad, double *max_nodes, double *max_cell);

#ifdef __cplusplus
}
#endif
#endif
