/* The enums that several modules share: which relaxer ran (pk_method) and why an iteration
 * stopped (pk_stop). Kept apart so that hessian.h, freesheet.h and the landscape modules need not
 * include all of relax.h. */
#ifndef PUCKER_STOP_H
#define PUCKER_STOP_H

#include "pucker/error.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum {
    PK_METHOD_FIRE = 0,
    PK_METHOD_LBFGS = 1,
    PK_METHOD_PLBFGS = 2, /* preconditioned L-BFGS (relax_precond.c; needs a preconditioner) */
    PK_METHOD_PFIRE = 3,  /* preconditioned FIRE (idem) */
} pk_method;

int pk_method_parse(const char *name, pk_method *method, pk_err *err);
const char *pk_method_name(pk_method method);

/* Why a relaxation (or another iteration) stopped. The first four are pucker's own outcomes;
 * the others say how NLopt's L-BFGS (NLOPT_LD_LBFGS) ended when the relaxer gave up on it, one
 * value per nlopt_result, so that a catalog entry keeps the difference between, say, a run limited
 * by round-off and one that ran out of budget. The numbers are stored in catalogs: never renumber,
 * only append. */
typedef enum {
    PK_STOP_CONVERGED = 0,    /* max gradient below grad_tol */
    PK_STOP_MAXEVAL = 1,      /* evaluation budget spent (also NLOPT_MAXEVAL_REACHED) */
    PK_STOP_STALLED = 2,      /* the method could not make progress: L-BFGS restarts used up, Newton
                                 at the gradient's round-off floor */
    PK_STOP_NONFINITE = 3,    /* the energy or gradient became NaN/inf */
    PK_STOP_ROUNDOFF = 4,     /* NLOPT_ROUNDOFF_LIMITED */
    PK_STOP_LINESEARCH = 5,   /* NLOPT_FAILURE: in Luksan's L-BFGS, a line-search breakdown */
    PK_STOP_XTOL = 6,         /* NLOPT_XTOL_REACHED */
    PK_STOP_FTOL = 7,         /* NLOPT_FTOL_REACHED */
    PK_STOP_LIB_GRADIENT = 8, /* NLOPT_SUCCESS: NLopt's own fixed gradient test (not grad_tol) */
    PK_STOP_STOPVAL = 9,      /* NLOPT_STOPVAL_REACHED */
    PK_STOP_MAXTIME = 10,     /* NLOPT_MAXTIME_REACHED */
    PK_STOP_FORCED = 11,      /* NLOPT_FORCED_STOP: stopped by pucker's own criterion or budget */
    PK_STOP_INVALID_ARGS = 12,  /* NLOPT_INVALID_ARGS (pk_relax then returns PK_ELIB) */
    PK_STOP_OUT_OF_MEMORY = 13, /* NLOPT_OUT_OF_MEMORY (pk_relax then returns PK_ENOMEM) */
    PK_STOP_N_REASONS = 14      /* not a reason: the number of reasons */
} pk_stop;

/* The reason's name ("converged", "max-evaluations", ...; "unknown" outside the enum). */
const char *pk_stop_name(pk_stop stop);

#ifdef __cplusplus
}
#endif
#endif
