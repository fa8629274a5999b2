/* Cylinders (paper Appendix B, Fig. isobend): a periodic patch of the host lattice wrapped into a
 * cylinder whose circumference is one cell vector; its discrete bending energy approaches the
 * continuum kappa*pi*L_axis/R (= 2*pi^2*kappa when L_axis = 2*pi*R). */
#ifndef PUCKER_CYLINDER_H
#define PUCKER_CYLINDER_H

#include "pucker/error.h"
#include "pucker/lattice.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum {
    PK_CYLINDER_A = 0, /* square host: short bonds along the axis (Fig. cylinder(a)); tri: a1 */
    PK_CYLINDER_B = 1, /* square host: diagonals along the axis (Fig. cylinder(b)) */
} pk_cylinder_kind;

typedef struct {
    pk_cell cell;         /* the patch: A1 around the circumference, A2 along the axis */
    double circumference; /* |A1| = 2 pi R */
    double axis_length;   /* |A2| */
    double e_bend;        /* discrete bending energy with kt = 1 */
    double e_continuum;   /* kappa pi L_axis / R with kappa from kt = 1 (tri: sqrt(3)/2) */
} pk_cylinder;

/* Wrap an n-sized patch: square A: cell (n,0;0,n) (n even); square B: (n,n;-n,n), side n*sqrt2;
 * tri: (n,0;-n/2,n) (n even), a rectangle n x n*sqrt(3)/2. PK_EINVAL for other combinations or
 * n too small; PK_ENOMEM. */
int pk_cylinder_bending(pk_lattice_kind lattice, pk_cylinder_kind kind, long n, pk_cylinder *out,
                        pk_err *err);

#ifdef __cplusplus
}
#endif
#endif
