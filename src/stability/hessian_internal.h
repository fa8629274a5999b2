/* Private interface of the stability part (src/stability/): the Hessian object, its sparsity
 * pattern (pattern.c), the assembly by the chain rule (assemble.c), the one CHOLMOD context
 * (chol.c, chol_internal.h), the minimum proof (hessian.c), the bordered factorisation of any
 * inertia (inertia.c), the generic Lanczos (lanczos.c), Newton (newton.c) and the out-of-plane
 * pencil (pencil.c). Method: docs/hessian.md. Not installed; bench/ and tests/ include it for
 * pk_hessian_node_block. */
#ifndef PUCKER_HESSIAN_INTERNAL_H
#define PUCKER_HESSIAN_INTERNAL_H

#include <assert.h>
#include <stddef.h>
#include <time.h>

#include "geometry/mesh_internal.h"
#include "geometry/model_internal.h"
#include "pucker/hessian.h"
#include "stability/chol_internal.h"

/* Lowest modes computed as border hints when pk_hessian_factor gets none. */
#define BORDER_HINTS 4

/* -- node coupling graph (pattern.c) -- */

/* For each node J the sorted nodes I < J that share an energy term with it: bonds, and the corners
 * of the two faces of each hinge (the node opposite an edge couples to the one across it). */
struct node_graph {
    size_t n;
    size_t *start; /* n + 1 */
    size_t *lower; /* start[n] entries */
};

static inline size_t graph_n_lower(const node_graph *g, size_t j)
{
    return g->start[j + 1] - g->start[j];
}

/* Rank of node i among the lower neighbours of j (binary search in the sorted list). */
static inline size_t graph_rank(const node_graph *g, size_t j, size_t i)
{
    const size_t *l = g->lower + g->start[j];
    size_t lo = 0, hi = graph_n_lower(g, j);
    while (lo < hi) {
        size_t mid = (lo + hi) / 2;
        if (l[mid] < i)
            lo = mid + 1;
        else
            hi = mid;
    }
    assert(lo < graph_n_lower(g, j) && l[lo] == i); /* the graph covers every energy term */
    return lo;
}

void hs_graph_free(node_graph *g);
int hs_graph_build(const pk_mesh *mesh, node_graph *g);
/* g->n and g->start (calloc'ed, n + 1 zeros) set: sorts the np (i >= j) pairs, drops repeats and
 * fills g's lower-triangle lists. Takes pairs (frees it); on failure frees g too. */
int hs_graph_from_pairs(node_graph *g, size_t *pairs, size_t np);

/* -- assembly (assemble.c) -- */

/* Where assembled values go. */
typedef struct {
    const node_graph *g;
    const long *colp; /* column pointers of the pattern being filled */
    double *val;
    int zz;        /* scalar z-z pattern (out-of-plane pencil) instead of 3x3 blocks */
    int flat;      /* drop every coupling of z */
    int with_cell; /* accumulate the strain border Bc and C */
    size_t n3;
    double *Bc; /* 3 columns of n3, column-major */
    double C[3][3];
    double F[2][2];
} sink;

/* Per-face workspace of the bending terms. */
typedef struct {
    double *n;         /* 3 per face: unit normal */
    double *r;         /* |e1 x e2| */
    double *J;         /* 18 per face: dn/d(e1, e2), row-major 3 x 6 */
    double *gn;        /* 3 per face: sum over its hinges of +-(n_a - n_b) */
    unsigned char *nh; /* hinges per face */
} face_ws;

void hs_face_ws_free(face_ws *w);
int hs_face_ws_alloc(face_ws *w, size_t nf);
void hs_assemble_terms(const pk_model *md, const double *x, double k, double kt, face_ws *fw,
                       sink *s);

/* -- Lanczos (lanczos.c) -- */

typedef int (*apply_fn)(void *ctx, const double *in, double *out, pk_err *err);
typedef void (*proj_fn)(void *ctx, double *v);

typedef struct {
    int n_found;
    double theta[PK_HESSIAN_MAX_EIGEN]; /* largest Ritz values, descending */
    double resid[PK_HESSIAN_MAX_EIGEN]; /* |beta_m s_mi| */
    int converged;
    int steps;
} lanczos_out;

double hs_dot(size_t n, const double *a, const double *b);
int hs_lanczos(size_t n, size_t n_eff, apply_fn op, proj_fn proj, void *ctx, int n_want,
               int max_steps, double rtol, double *vec, int n_vec, lanczos_out *out, pk_err *err);

/* -- the Hessian object (hessian.c) -- */

struct pk_hessian {
    const pk_model *model;
    size_t n_nodes, n3, n_dof;
    node_graph g;
    face_ws fw;
    hs_chol *ch;             /* the node block handed to CHOLMOD (values set per factorisation) and
                                its factors */
    const long *colp, *rowi; /* its pattern (upper triangle, CSC) */
    double *ax;              /* its values */
    double *val;             /* assembled node block (same pattern) */
    double *Bc;              /* assembled strain border, 3 columns of n3 */
    double C[3][3];
    int has_assembly, asm_flat, asm_fix_cell;
    double diag_max; /* largest diagonal entry of the node block */
    /* the current factorisation of [A Bs; Bs^T Cs] + shift */
    int cur_kind; /* HS_LL or HS_LDL */
    int cur_ok;   /* solves are possible (A and S nonsingular) */
    double *Bs;   /* system border (copy of Bc with the replacements) */
    double *X;    /* A^-1 Bs, 3 columns */
    double Sinv[3][3];
    double *tmp; /* n_dof workspace */
    long factorizations;
    /* the bordered factorisation of pk_hessian_factor, solved by pk_hessian_solve */
    int bf_state; /* 0 none, 1 bordered LL^T + dense Schur block, 2 LDL^T fallback (cur) */
    size_t bf_fixed;
    int bf_flat, bf_fix_cell;
    int n_b, n_bs; /* border node dofs; border size with the strains not frozen */
    size_t b_dof[PK_HESSIAN_MAX_BORDER];
    long *b_map; /* n3: index of a node dof in the border, or -1 */
    double *Qb;  /* border columns on the interior rows, (MAX_BORDER + 3) columns of n3 */
    double *Xb;  /* A'^-1 Qb, same layout */
    double b_inv[(PK_HESSIAN_MAX_BORDER + 3) * (PK_HESSIAN_MAX_BORDER + 3)]; /* Schur^-1 */
    double *rw;   /* n3 workspace of pk_hessian_solve */
    double *hint; /* BORDER_HINTS vectors of n_dof: the last Lanczos's lowest Ritz vectors (or
                     the border's own), the first border of the index count */
    int n_hint;   /* vectors in hint */
    /* Newton workspace */
    pk_evaluator *ev;
    double *gr, *xt, *gt, *p;
};

typedef struct {
    int posdef; /* A and S positive definite */
    int posdef_A;
    int have_inertia;
    long neg, zero; /* negative / zero eigenvalues of A and S together (have_inertia) */
    long failed_dof;
    double ln_det_S; /* ln |det| of the 3x3 strain Schur complement (when formed) */
} fact_info;

typedef struct {
    pk_hessian *h;
    int flat, fix_cell, reduced;
    size_t fixed;
} op_ctx;

/* the object's systems */
int hs_assemble(pk_hessian *h, const double *x, int flat, int fix_cell, pk_err *err);
void hs_load_system(pk_hessian *h, int reduced, size_t fixed);
int hs_factorize(pk_hessian *h, int ldl, double shift, fact_info *fi, pk_err *err);
int hs_solve_sys(pk_hessian *h, const double *b, double *y, pk_err *err);
void hs_proj_full(void *vctx, double *v);
int hs_op_full(void *vctx, const double *in, double *out, pk_err *err);

/* Copy the node block A of the last assembly out as an upper-triangular CSC matrix of 3*n_nodes
 * columns: colp (3*n_nodes + 1 entries), rowi and val (pk_hessian_nnz entries each), all the
 * caller's. reduced: node fixed_node's rows and columns replaced by the identity, the matrix that
 * pk_hessian_check factorises. For comparisons with other sparse solvers (bench/hessian_bench.c).
 * PK_OK or PK_EINVAL (nothing assembled yet, fixed_node out of range). */
int pk_hessian_node_block(const pk_hessian *h, int reduced, size_t fixed_node, size_t *colp,
                          size_t *rowi, double *val, pk_err *err);

/* Number of stored entries of the last supernodal Cholesky factor (0 before the first): the
 * benchmarks' fill-in figure. */
size_t pk_hessian_factor_nnz(const pk_hessian *h);

/* -- the bordered factorisation (inertia.c) -- */

int hs_bordered_factor(pk_hessian *h, size_t fixed, const double *hint, int n_hint,
                       pk_hessian_inertia *in, pk_err *err);

/* The inertia of the Schur block S = R - Q^T X of an m-dof border (m <= PK_HESSIAN_MAX_BORDER + 3)
 * of an n x n symmetric matrix whose interior block A' is proved positive definite: Q holds the m
 * border columns restricted to the interior (column-major, n each, zero on border and fixed rows),
 * X = A'^-1 Q, R the m x m border block (row-major), gersh >= ||A'||_2. Fills S (m*m), w (its m
 * eigenvalues, ascending) and Z (eigenvectors, as pk_dense_eig_sym), *neg and *zero (eigenvalues
 * below zero and within the round-off margin of zero: docs/hessian.md, Exact inertia), *margin
 * (smallest over largest |eigenvalue|) and *tol (the margin relative to the largest). Used by the
 * Hessian's bordered factorisation and the out-of-plane pencil. PK_OK, or the error of
 * pk_dense_eig_sym. */
int hs_schur_inertia(size_t n, int m, const double *R, const double *Q, const double *X,
                     double gersh, double *S, double *w, double *Z, long *neg, long *zero,
                     double *margin, double *tol, pk_err *err);

#endif
