/* The one CHOLMOD context of the stability part (chol.c, the only file that includes cholmod.h):
 * a symmetric matrix on the pattern of a node graph (3x3 node blocks for the Hessian, scalar for
 * the out-of-plane pencil), its supernodal LL^T and simplicial LDL^T factors with their symbolic
 * analyses done once, solves, pivots and log-determinants. CHOLMOD's integers, status codes and
 * OpenMP behaviour stop here. */
#ifndef PUCKER_CHOL_INTERNAL_H
#define PUCKER_CHOL_INTERNAL_H

#include <stddef.h>

#include "pucker/error.h"

typedef struct node_graph node_graph;
typedef struct hs_chol hs_chol; /* opaque */

enum { HS_LL = 0, HS_LDL = 1 }; /* supernodal LL^T, simplicial LDL^T */

/* The upper-triangular CSC pattern of graph g (blocks: 3x3 node blocks, else one entry per node;
 * column 3J+b holds the three rows of each lower neighbour I, then rows 3J..3J+b of the diagonal
 * block), values zero. NULL with err set (PK_ENOMEM, PK_ELIB). */
hs_chol *hs_chol_create(const node_graph *g, int blocks, pk_err *err);
void hs_chol_destroy(hs_chol *c);

size_t hs_chol_n(const hs_chol *c);
size_t hs_chol_nnz(const hs_chol *c);
const long *hs_chol_colp(const hs_chol *c); /* n + 1 column pointers */
const long *hs_chol_rowi(const hs_chol *c); /* nnz row indices */
double *hs_chol_values(hs_chol *c);         /* nnz values: the caller loads the matrix here */

typedef struct {
    int posdef;     /* the factorisation ran to the end (LL^T: a proof of positive definiteness) */
    long minor_dof; /* the matrix index of the column where it stopped, -1 when it did not */
} hs_chol_info;

/* Factorise the loaded matrix + shift*I with factor `kind` (symbolic analysis on first use).
 * A non-positive pivot is a result (info->posdef = 0). PK_OK, PK_ENOMEM or PK_ELIB. */
int hs_chol_factor(hs_chol *c, int kind, double shift, hs_chol_info *info, pk_err *err);

/* The pivots of the last LDL^T: *neg entries of D < 0, *zero entries that are neither < 0 nor
 * > 0; *stopped = 1 when the factorisation stopped early at a zero pivot. */
void hs_chol_ldl_pivots(const hs_chol *c, long *neg, long *zero, int *stopped);

/* ln det of factor `kind`: 2 sum ln L_jj (LL^T), sum ln |D_j| (LDL^T). */
double hs_chol_logdet(const hs_chol *c, int kind);

/* Stored entries of the LL^T factor (0 before the first). */
size_t hs_chol_factor_nnz(const hs_chol *c);

/* X = A^-1 B with factor `kind` for ncol columns of n (column-major; X may be B). Allocates
 * CHOLMOD's result. PK_OK, PK_ENOMEM, PK_ELIB. */
int hs_chol_solve(hs_chol *c, int kind, const double *B, size_t ncol, double *X, pk_err *err);

/* One column, into workspace kept in c: *x points to the solution until the next call. After
 * the first call with a factor, nothing is allocated. PK_OK, PK_ENOMEM, PK_ELIB. */
int hs_chol_solve1(hs_chol *c, int kind, double *b, const double **x, pk_err *err);
/* The same for ncol columns of n (column-major); the workspace is reallocated when ncol changes. */
int hs_chol_solve_cols(hs_chol *c, int kind, double *b, size_t ncol, const double **x, pk_err *err);

#endif
