/* Relaxation of a state to a stationary point of the energy (energy.h), nodes and periodic cell
 * together: FIRE 2.0 (Guenole et al., Comput. Mater. Sci. 175, 109584 (2020)), NLopt's
 * L-BFGS (NLOPT_LD_LBFGS), and preconditioned L-BFGS and FIRE (methods plbfgs and pfire), which
 * take a preconditioner through pk_relaxer_set_precond (precond.h builds one). All stop on pucker's
 * own criterion: the largest |component| of dE/dx over all node coordinates and the three cell
 * strains (model.h layout) below grad_tol. */
#ifndef PUCKER_RELAX_H
#define PUCKER_RELAX_H

#include "pucker/energy.h"
#include "pucker/error.h"
#include "pucker/model.h"
#include "pucker/stop.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    pk_method method;
    double grad_tol; /* converged when max |dE/dx| < grad_tol, units k*a0; default 1e-9 */
    long max_evals;  /* evaluation budget; default 1000000 */
    int flat;        /* 2D mode: z frozen at 0 (the flat reference state); default 0 */
    int fix_cell;    /* keep the cell strain fixed; default 0 (tension-free cell) */
    int threads;     /* threads per energy evaluation (pk_evaluator_set_threads), 1..64; default 1.
                        Results are the same bits for every count. */
    /* FIRE 2.0 parameters (defaults as in LAMMPS' fire, see docs/relaxation.md) */
    double fire_dt;       /* initial time step (unit masses); 0 = auto: 0.05/sqrt(k + kt), which
                             keeps dt_max = 10 dt below the stability limit of the stiffest
                             spring and hinge modes (measured: dt_max = 1 at k = 1 oscillates) */
    double fire_dt_max;   /* largest step, multiple of fire_dt; 10 */
    double fire_dt_min;   /* smallest step, multiple of fire_dt; 0.02 */
    double fire_alpha0;   /* initial velocity mixing; 0.25 */
    double fire_f_alpha;  /* alpha shrink factor; 0.99 */
    double fire_f_inc;    /* dt growth factor; 1.1 */
    double fire_f_dec;    /* dt shrink factor; 0.5 */
    int fire_n_delay;     /* steps with P > 0 before dt grows; 20 */
    double fire_max_step; /* largest displacement of one coordinate per step, a0; 0.1 */
    /* L-BFGS */
    int lbfgs_storage;  /* stored correction pairs; 20 */
    int lbfgs_restarts; /* restarts from the best point after NLopt stops early; 50 */
    /* preconditioned methods (plbfgs, pfire; docs/relaxation.md) */
    int plbfgs_storage;     /* stored correction pairs of plbfgs; 5 (each pair costs two passes
                               over the state per iteration; the preconditioner does the rest) */
    double plbfgs_max_step; /* largest node displacement of a line search's first trial, a0; 1 */
    double pfire_dt;        /* initial time step of pfire (the preconditioned dynamics has
                               frequencies of order 1); 0 = auto: 0.1 */
} pk_relax_opts;

pk_relax_opts pk_relax_opts_default(void);

typedef struct {
    pk_stop stop;  /* why it stopped: CONVERGED, MAXEVAL, NONFINITE; L-BFGS also STALLED
                      (restarts used up) or, when three restarts in a row gained nothing,
                      the reason NLopt's last run gave (ROUNDOFF, LINESEARCH, XTOL, FTOL,
                      LIB_GRADIENT, ...; stop.h) */
    int converged; /* stop == PK_STOP_CONVERGED */
    double energy;
    pk_energy_parts parts;
    double max_grad; /* max over nodes and cell of |dE/dx| at the returned state */
    double max_grad_nodes;
    double max_grad_cell;
    long iterations;  /* FIRE steps, or L-BFGS iterations: the distinct points NLopt's line
                         searches accepted (counted by pucker, relax.c) */
    long evaluations; /* energy+gradient evaluations */
    double seconds;   /* wall time */
} pk_relax_result;

/* A relaxer: the evaluator (with its threads), the buffers and, for L-BFGS, the NLopt object of
 * one model and one set of options, created once and run on many states (as NLopt's nlopt_opt).
 * Each run is independent: a reused relaxer gives the same bits as a fresh one (and as pk_relax).
 * One relaxer per thread. */
typedef struct pk_relaxer pk_relaxer;

/* Create a relaxer for model m (borrowed: it must outlive the relaxer) with options opts (checked
 * with pk_relax_opts_check, then copied). Returns NULL with err set: PK_EINVAL (bad options),
 * PK_ENOMEM, PK_ELIB (NLopt could not be set up). */
pk_relaxer *pk_relaxer_create(const pk_model *m, const pk_relax_opts *opts, pk_err *err);
/* Relax x in place (pk_model_n_dof doubles, layout in model.h). With the flat option the z
 * coordinates are set to 0 and kept there. The caller owns x and res. Returns PK_OK (then
 * res->stop says why it stopped: not converging is a result, not an error), PK_ENOMEM or PK_ELIB
 * (NLopt failed: res->stop is PK_STOP_OUT_OF_MEMORY or PK_STOP_INVALID_ARGS). Allocates nothing
 * itself (NLopt allocates its L-BFGS memory per run). */
int pk_relaxer_run(pk_relaxer *r, double *x, pk_relax_result *res, pk_err *err);
/* Free the relaxer (and a preconditioner it owns); NULL is ignored. */
void pk_relaxer_destroy(pk_relaxer *r);

/* A preconditioner of the methods plbfgs and pfire: a symmetric positive definite P close to the
 * Hessian, applied as out = P^-1 in over all pk_model_n_dof variables (model layout; in and out
 * do not overlap). solve returns PK_OK, or an error code with err set (the run then stops with
 * that code). The masks of the options (flat, fix_cell) are applied by the relaxer, before and
 * after the solve. precond.h builds one from the model (CHOLMOD). */
typedef struct {
    int (*solve)(void *ctx, const double *in, double *out, pk_err *err);
    void (*destroy)(void *ctx); /* non-NULL: the relaxer owns ctx and frees it with this */
    void *ctx;
} pk_precond_ops;

/* Give relaxer r the preconditioner p (copied; replaces, and frees if owned, an earlier one).
 * PK_OK, or PK_EINVAL (NULL r, p or p->solve). A relaxer of method plbfgs or pfire refuses to run
 * without one. */
int pk_relaxer_set_precond(pk_relaxer *r, const pk_precond_ops *p, pk_err *err);

/* One relaxation: pk_relaxer_create, pk_relaxer_run, pk_relaxer_destroy. Returns PK_OK (then
 * res->stop says why it stopped), PK_EINVAL (bad options; res untouched), PK_ENOMEM, or PK_ELIB
 * (NLopt could not be set up). */
int pk_relax(const pk_model *m, double *x, const pk_relax_opts *opts, pk_relax_result *res,
             pk_err *err);

/* Check relaxation options; PK_OK or PK_EINVAL naming the bad field. */
int pk_relax_opts_check(const pk_relax_opts *opts, pk_err *err);

#ifdef __cplusplus
}
#endif
#endif
