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
} pk_method;

int pk_method_parse(const char *name, pk_method *method, pk_err *err);
const char *pk_method_name(pk_method method);

typedef enum {
    PK_STOP_CONVERGED = 0, /* max gradient below grad_tol */
    PK_STOP_MAXEVAL = 1,   /* evaluation budget spent */
    PK_STOP_STALLED = 2,   /* the method could not make progress (L-BFGS line search, round-off) */
    PK_STOP_NONFINITE = 3, /* the energy or gradient became NaN/inf */
} pk_stop;

const char *pk_stop_name(pk_stop stop);

#ifdef __cplusplus
}
#endif
#endif
