/* Library-private part of the superlattice module (supercell.h) that spins.c needs to find the
 * superlattice of a SINGLE model: the cell itself is then one period of the impurity array. */
#ifndef PUCKER_SUPERCELL_INTERNAL_H
#define PUCKER_SUPERCELL_INTERNAL_H

#include "pucker/supercell.h"

/* The (n, m), n > 0, m >= 0, of the array of `kind` whose superlattice is the lattice of cell c
 * (a single impurity per cell c). Returns 1 and sets *n, *m, or 0 when the cell's lattice has no
 * 60 (tri) or 90 degree (square) symmetry. */
int pk_superlattice_array_of_cell(pk_lattice_kind kind, const pk_cell *c, long *n, long *m);

#endif
