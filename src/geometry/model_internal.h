/* Library-private layout of pk_model (energy, hessian and observables read it directly). */
#ifndef PUCKER_MODEL_INTERNAL_H
#define PUCKER_MODEL_INTERNAL_H

#include "pucker/model.h"

struct pk_model {
    pk_lattice_kind kind;
    pk_cell cell;
    pk_params params;
    pk_impurities imp; /* imp.sites points at `sites` (owned copy) */
    long *sites;
    pk_mesh *mesh;
    size_t n_imp;
    size_t *imp_node;  /* n_imp */
    long *imp_of_node; /* n_nodes, -1 for host nodes */
    double *rest;      /* n_bonds rest lengths */
    long b[4];         /* superlattice basis (ARRAY, SINGLE) */
    long nu, nv;       /* impurity numbering shape (ARRAY, SINGLE) */
};

#endif
