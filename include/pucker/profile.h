/* Height profiles along lattice lines through an impurity (paper Fig. height(a): along a1 through
 * the impurity, or the line at 30 degrees, a1 + a2), relative to the mean height of the
 * impurity's Wigner-Seitz cell boundary points (the height convention of observe.h), for the
 * collapse of Fig. height and the profiles of Fig. collapse(a)-(c). */
#ifndef PUCKER_PROFILE_H
#define PUCKER_PROFILE_H

#include <stddef.h>

#include "pucker/error.h"
#include "pucker/model.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Steps t >= 0 for which the site t*(di, dj) from impurity q stays in q's Wigner-Seitz cell: its
 * minimum-image distance to q equals t |dir| (the straight path is the shortest) and no other
 * impurity is closer; ties (the cell's edges and corners) count as inside. dir in host
 * components, not (0, 0); q < pk_model_n_impurities(m). For a hexagonal domain of radius R with
 * one impurity that is R along a1 (the corner) and floor(R/2) along a1 + a2 (an edge). */
long pk_profile_ws_steps(const pk_model *m, size_t q, long di, long dj);

typedef struct {
    size_t impurity;    /* q */
    long i0, j0;        /* its site (host components) */
    long di, dj;        /* the direction */
    long steps;         /* nodes on each side */
    double step_length; /* |di a1 + dj a2|, a0 (undeformed lattice) */
    size_t n_boundary;  /* boundary points of q's Wigner-Seitz cell */
    double z_ref;       /* their mean height, a0 */
    double z0;          /* the impurity's height minus z_ref */
    double *z;          /* 2*steps + 1 heights minus z_ref, z[steps + t] at the site
                           (i0 + t di, j0 + t dj), t = -steps..steps (owned) */
} pk_profile;

/* The profile of state x (model.h layout) along (di, dj) through impurity q, `steps` nodes each
 * way (steps < 0: pk_profile_ws_steps, up to the edge of q's Wigner-Seitz cell; at most 1e6).
 * out is overwritten; free it with pk_profile_free. Returns PK_OK, PK_EINVAL (direction (0, 0),
 * q out of range, steps too large) or PK_ENOMEM. */
int pk_profile_compute(const pk_model *m, const double *x, size_t q, long di, long dj, long steps,
                       pk_profile *out, pk_err *err);

void pk_profile_free(pk_profile *p);

#ifdef __cplusplus
}
#endif
#endif
