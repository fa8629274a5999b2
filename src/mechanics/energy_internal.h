/* Library-private parts of the energy module (energy.h): the evaluator's layout shared by its
 * files (energy.c: evaluator and precise differences; energy_ref.c: the reference kernel;
 * energy_rows.c: the row kernel), the one reference kernel on a bond/face/hinge list (also the
 * free sheet's, freesheet.c), and the plumbing between the energy and the relaxers. Tests and
 * benchmarks include this header for the reference and Cartesian entry points. */
#ifndef PUCKER_ENERGY_INTERNAL_H
#define PUCKER_ENERGY_INTERNAL_H

#include <stddef.h>

#include "geometry/mesh_internal.h"
#include "geometry/model_internal.h"
#include "mechanics/threadpool_internal.h"
#include "pucker/energy.h"

enum { ROW_MAX_THREADS = PK_POOL_MAX_THREADS }; /* threads of one evaluation */

/* Rows of the evaluator's work split (the relaxers' parallel passes): with the row kernel
 * (pk_evaluator_kernel "rows") node i*r + j is in row i of n_rows = n_nodes / r; otherwise one row
 * holds every node. */
long pk_evaluator_n_rows(const pk_evaluator *ev);
/* Which kernel pk_energy_eval uses for this model: "rows" or "reference" (tests, benchmarks). */
const char *pk_evaluator_kernel(const pk_evaluator *ev);

/* -- the reference kernel's input: a list of bonds, faces and hinges --
 * E = (k/2) sum_bonds (|e_b| - rest_b)^2 + (kt/2) sum_hinges |n_a - n_b|^2, with the edge e of a
 * bond or face side from node i to node j equal to pos_j - pos_i + shift (periodic images). A
 * hinge list without the boundary edges of a free sheet gives its energy; the periodic mesh lists
 * every bond as a hinge (n_hinges = n_bonds, hinge h across bond h). */
typedef struct {
    size_t n_nodes, n_bonds, n_faces, n_hinges;
    const pk_bond *bonds;      /* n_bonds */
    const double *rest;        /* n_bonds rest lengths, a0 */
    const pk_face *faces;      /* n_faces, counter-clockwise in the reference plane */
    const size_t *hinge_faces; /* 2*n_hinges: the two faces of hinge h */
    double k, kt;
} pk_energy_topology;

/* Workspace of the reference kernel: 3*n_faces normals, n_faces 1/|c|, 3*n_faces dE/dn. */
typedef struct {
    double *normal, *inv_c, *gnorm;
} pk_energy_ws;

typedef struct {
    double F[2][2];                 /* cell deformation */
    double shift[PK_MAX_SHIFTS][3]; /* deformed periodic shifts (z = 0) */
    double v[PK_MAX_SHIFTS][2];     /* the reference shifts (x mode) */
    const double *x; /* x mode: edges formed from these scaled coordinates as F (x_to - x_from + v),
                        accurately (pk_kernel_edge); NULL: from Cartesian positions */
} pk_deformation;

typedef struct row_ws row_ws; /* one thread's row buffers (row kernel, energy_rows.c) */

struct pk_evaluator {
    const pk_model *model;
    size_t n_nodes, n_faces;
    pk_energy_topology topo; /* the mesh's bonds, faces and hinges */
    /* reference kernel */
    double *pos;     /* 3*n_nodes Cartesian positions */
    double *gpos;    /* 3*n_nodes dE/dr */
    pk_energy_ws ws; /* normals, 1/|c|, dE/dn */
    double *dpos;    /* 3*n_nodes, pk_energy_delta: r - r_ref */
    double *dnorm;   /* 3*n_faces, pk_energy_delta: n - n_ref */
    /* row kernel */
    int use_rows;      /* it applies to this model */
    long p, r;         /* strips (site rows) and columns of the Hermite grid */
    double *rest_rows; /* (p + 1) strips s = -1..p-1, each AB, AC, BC rest lengths of r columns */
    double *strip_e;   /* 2*p: per strip sum of (L - a)^2 and of |n_a - n_b|^2 */
    double *row_w;     /* 4*p: per row virial W_xx, W_xy, W_yx, W_yy */
    int n_threads;     /* as set by pk_evaluator_set_threads */
    int n_used;        /* threads actually used (at most one per strip) */
    row_ws *rws[ROW_MAX_THREADS]; /* per thread */
    pk_pool *pool;
};

/* -- shared pieces -- */

/* F = I + [[exx, exy], [exy, eyy]] from the strains of x, and the deformed shifts. */
void pk_energy_make_deformation(const pk_mesh *mesh, const double *x, size_t nn, pk_deformation *d);
/* Cartesian positions r = F s of the scaled coordinates s of x. */
void pk_energy_positions(const double *restrict x, size_t nn, const pk_deformation *d,
                         double *restrict pos);

static inline void pk_edge_vec(const double *restrict pos, size_t from, size_t to,
                               const double *restrict shift, double e[3])
{
    e[0] = pos[3 * to] - pos[3 * from] + shift[0];
    e[1] = pos[3 * to + 1] - pos[3 * from + 1] + shift[1];
    e[2] = pos[3 * to + 2] - pos[3 * from + 2];
}

/* (a - b) + v for scaled coordinates a, b and a reference shift v with |a - b + v| ~ a0: for
 * v != 0 (an edge into a periodic image, a - b ~ -v) a - b is split exactly into s + err (Knuth's
 * two-sum), s + v is then exact (Sterbenz), and only the final sum rounds. */
static inline double pk_scaled_diff(double a, double b, double v, int has_shift)
{
    if (!has_shift)
        return a - b;
    double s = a - b, bp = s - a, ap = s - bp;
    double err = (a - ap) + (-b - bp);
    return (s + v) + err;
}

/* Edge from node `from` to node `to` across shift sh: in x mode (xmode = 1, d->x set; a constant
 * at each call, so that the compiler specialises the loops) F (x_to - x_from + v_sh), its
 * rounding ~1e-16 of the edge's length (a difference of Cartesian positions carries ~1e-16 of the
 * positions' size, up to the cell size); else pos_to - pos_from + shift. */
static inline void pk_kernel_edge(const pk_deformation *d, const double *restrict pos, size_t from,
                                  size_t to, unsigned sh, double e[3], int xmode)
{
    if (!xmode) {
        pk_edge_vec(pos, from, to, d->shift[sh], e);
        return;
    }
    const double *x = d->x;
    double dx = pk_scaled_diff(x[3 * to], x[3 * from], d->v[sh][0], sh != 0);
    double dy = pk_scaled_diff(x[3 * to + 1], x[3 * from + 1], d->v[sh][1], sh != 0);
    e[0] = d->F[0][0] * dx + d->F[0][1] * dy;
    e[1] = d->F[1][0] * dx + d->F[1][1] * dy;
    e[2] = x[3 * to + 2] - x[3 * from + 2];
}

/* Face normals n = c/|c|, c = (r_b - r_a) x (r_c - r_a), and 1/|c|. */
void pk_energy_face_normals(const pk_energy_topology *t, const pk_deformation *d,
                            const double *restrict pos, double *restrict normal,
                            double *restrict inv_c);

/* The reference kernel: energy of Cartesian positions pos with deformation d. With want_grad, gp
 * (3*n_nodes) receives dE/dr and V the in-plane Cartesian virial sum over bond and face edges of
 * (dE/de) e^T (V[a][b] = sum (dE/de)_a e_b). Allocates nothing. */
double pk_energy_kernel(const pk_energy_topology *t, pk_energy_ws *ws, const double *restrict pos,
                        const pk_deformation *d, int want_grad, double *restrict gp, double V[2][2],
                        pk_energy_parts *parts);

/* dE/d(exx, eyy, exy) (g[0..2]) from the virial V of the edges deformed by F (energy_ref.c). */
void pk_energy_strain_gradient(const double F[2][2], const double V[2][2], double g[3]);

/* -- test, bench and relaxer entry points -- */

/* The same as pk_energy_eval, always through the reference kernel: a direct walk over the mesh's
 * bonds, faces and hinges on the calling thread. pk_energy_eval uses a faster row-by-row kernel
 * where it applies (triangular host); both agree to round-off (tests/test_energy_rows.c). */
double pk_energy_eval_reference(pk_evaluator *ev, const double *x, double *grad,
                                pk_energy_parts *parts);

/* Energy of arbitrary Cartesian node positions r (3*n_nodes, node i at r[3i..3i+2]) in the
 * periodic cell with vectors G*A1, G*A2 (G a general 2x2 matrix, row-major G[0] G[1] / G[2] G[3];
 * a rotation is allowed here). grad_r and parts (may be NULL) receive dE/dr and the split.
 * For tests, the cylinder module and comparisons with other codes. */
double pk_energy_eval_cartesian(pk_evaluator *ev, const double *r, const double G[4],
                                double *grad_r, pk_energy_parts *parts);

/* E(x) - E(x_ref), computed term by term from directly formed differences of positions, edges,
 * normals, so that its round-off is relative to the size of the change rather than to E (used by
 * the L-BFGS relaxer, whose line search compares energies of nearly equal states). parts (may be
 * NULL) receives the differences of the parts. */
double pk_energy_delta(pk_evaluator *ev, const double *x, const double *x_ref,
                       pk_energy_parts *parts);

/* Run fn(ctx, row0, row1) over row ranges that together cover 0 .. n_rows - 1 once, on this
 * evaluator's threads, the caller included, and return when all are done: the same ranges on the
 * same threads as the evaluation's own work wherever the system schedules the threads in time, so
 * that a pass over the nodes just after an evaluation finds their gradient rows in the cache of
 * the core that wrote them. fn must write only memory of its rows; which thread runs a range may
 * change, so results must not depend on it. With one thread: fn(ctx, 0, n_rows) on the caller.
 * Not concurrently with an evaluation of the same evaluator. (relax.c's FIRE passes.) */
void pk_evaluator_parallel_rows(pk_evaluator *ev, void (*fn)(void *ctx, long row0, long row1),
                                void *ctx);

/* -- the row kernel (energy_rows.c) -- */

/* Set the row kernel up if it applies to ev's model (use_rows = 1), else leave use_rows = 0.
 * PK_OK or PK_ENOMEM. */
int pk_energy_rows_setup(pk_evaluator *ev);
/* pk_energy_eval through the row kernel (ev->use_rows). */
double pk_energy_rows_eval(pk_evaluator *ev, const double *x, double *grad, pk_energy_parts *parts);
/* One thread's row buffers for rows of r columns; NULL on ENOMEM. */
row_ws *pk_energy_row_ws_create(size_t r);
void pk_energy_row_ws_destroy(row_ws *w);

#endif
