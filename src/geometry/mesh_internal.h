/* Library-private layout of pk_mesh, shared by the modules whose inner loops walk the mesh
 * (energy, hessian, observables). Everyone else uses the accessors of pucker/lattice.h. */
#ifndef PUCKER_MESH_INTERNAL_H
#define PUCKER_MESH_INTERNAL_H

#include "pucker/lattice.h"

#define PK_MAX_SHIFTS 64 /* distinct periodic images an edge can reach; small cells need ~25 */

struct pk_mesh {
    pk_lattice_kind kind;
    pk_cell cell;
    long hnf_p, hnf_q, hnf_r; /* Hermite basis of the cell lattice: B1 = (p, q), B2 = (0, r) */
    double a1[2], a2[2];      /* host lattice vectors */
    double A1[2], A2[2];      /* reference cell vectors */
    size_t n_nodes, n_bonds, n_faces;
    double *ref_xy;              /* 2*n_nodes reference positions of the canonical sites */
    pk_bond *bonds;              /* n_bonds */
    pk_face *faces;              /* n_faces */
    size_t *hinge_faces;         /* 2*n_bonds: the two faces bordering bond h */
    unsigned char *coordination; /* n_nodes */
    size_t n_shifts;
    long shift_k[PK_MAX_SHIFTS][2];    /* shift s = k0*B1 + k1*B2 (Hermite basis) */
    double shift_xy[PK_MAX_SHIFTS][2]; /* its reference Cartesian vector */
};

#endif
