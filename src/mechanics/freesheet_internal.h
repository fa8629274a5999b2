/* Library-private layout of the free sheet (freesheet.h), shared by its files: freesheet.c (the
 * patch, its energy through the one energy kernel, FIRE), freesheet_anneal.c (Langevin annealing)
 * and freesheet_observe.c (alignment and observables). */
#ifndef PUCKER_FREESHEET_INTERNAL_H
#define PUCKER_FREESHEET_INTERNAL_H

#include <stdlib.h>

#include "mechanics/energy_internal.h"
#include "pucker/freesheet.h"

struct pk_freesheet {
    long R;
    pk_params p;
    size_t n_nodes, n_bonds, n_faces, n_hinges, n_imp;
    long *site;            /* 2*n_nodes: (i, j) of each node */
    long *grid;            /* (2R+1)^2: node of site (i, j) at (i+R)*(2R+1) + (j+R), or -1 */
    unsigned char *is_imp; /* n_nodes */
    size_t *imp_node;      /* n_imp */
    pk_bond *bond;         /* n_bonds, shift 0 (no periodic images) */
    double *rest;          /* n_bonds */
    pk_face *face;         /* n_faces */
    size_t *hinge;         /* 3*n_hinges: bond, face a, face b */
    size_t *hinge_faces;   /* 2*n_hinges: face a, face b (the kernel's hinge list) */
    size_t *nbr;           /* 6*n_nodes neighbours, nbr_count[n] of them valid */
    unsigned char *n_nbr;  /* n_nodes */
    size_t center;         /* node of site (0, 0) */
    /* the energy kernel (energy_ref.c): bonds, faces and the interior edges as hinges */
    pk_energy_topology topo;
    pk_energy_ws ws;     /* 3*n_faces normals, n_faces 1/|c|, 3*n_faces dE/dn */
    pk_deformation none; /* F = I, every shift zero: Cartesian coordinates */
};

/* Hexagonal distance of site (i, j) from the centre. */
static inline long pk_fs_hexlen(long i, long j)
{
    long a = labs(i), b = labs(j), c = labs(i + j);
    long m = a > b ? a : b;
    return m > c ? m : c;
}

static inline void pk_fs_cross(const double a[3], const double b[3], double c[3])
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

#endif
