/* Energy and gradient of the discrete membrane, paper Eq. (discen), with tension-free periodic
 * boundaries: nodes and the affine cell deformation F are variables together. Two kernels compute
 * the same sums. The reference kernel walks the mesh's bond, face and hinge arrays (any lattice
 * and cell): each face normal once, dE/dn accumulated per face and scattered once per face, the
 * virial from node gradients and per-image sums of the edge forces that cross the cell boundary.
 * The row kernel (triangular host) walks the lattice row by row as contiguous vector loops, with
 * optional threads; it is the default where it applies, and it is checked against the reference. */
#include "pucker/energy.h"

#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "geometry/mesh_internal.h"
#include "geometry/model_internal.h"

enum { ROW_MAX_THREADS = 64 }; /* threads of one evaluation */

/* The row loops are compiled for plain x86-64 (SSE2) and again for AVX2 and AVX-512, chosen at
 * load time. Floating-point contraction is off in ISO C mode and no reassociation is allowed, so
 * every version gives the same bits. */
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && __GNUC__ >= 12
#define ROW_CLONES __attribute__((target_clones("default", "arch=x86-64-v3", "arch=x86-64-v4")))
#else
#define ROW_CLONES
#endif

typedef struct row_ws row_ws;     /* one thread's row buffers (row kernel) */
typedef struct row_pool row_pool; /* worker threads of one evaluator */

typedef struct {
    pk_evaluator *ev;
    int t;
} worker_arg;

struct pk_evaluator {
    const pk_model *model;
    size_t n_nodes, n_faces;
    /* reference kernel */
    double *pos;    /* 3*n_nodes Cartesian positions */
    double *gpos;   /* 3*n_nodes dE/dr */
    double *normal; /* 3*n_faces unit normals */
    double *inv_c;  /* n_faces 1/|e1 x e2| */
    double *gnorm;  /* 3*n_faces dE/dn */
    double *dpos;   /* 3*n_nodes, pk_energy_delta: r - r_ref */
    double *dnorm;  /* 3*n_faces, pk_energy_delta: n - n_ref */
    /* row kernel */
    int use_rows;      /* it applies to this model */
    long p, r;         /* strips (site rows) and columns of the Hermite grid */
    double *rest_rows; /* (p + 1) strips s = -1..p-1, each AB, AC, BC rest lengths of r columns */
    double *strip_e;   /* 2*p: per strip sum of (L - a)^2 and of |n_a - n_b|^2 */
    double *row_w;     /* 4*p: per row virial W_xx, W_xy, W_yx, W_yy */
    int n_threads;     /* as set by pk_evaluator_set_threads */
    int n_used;        /* threads actually used (at most one per strip) */
    row_ws *ws[ROW_MAX_THREADS]; /* per thread */
    row_pool *pool;
};

/* -- shared pieces -- */

typedef struct {
    double F[2][2];                 /* cell deformation */
    double shift[PK_MAX_SHIFTS][3]; /* deformed periodic shifts (z = 0) */
} deformation;

static void make_deformation(const pk_mesh *mesh, const double *x, size_t nn, deformation *d)
{
    double exx = x[3 * nn], eyy = x[3 * nn + 1], exy = x[3 * nn + 2];
    d->F[0][0] = 1.0 + exx;
    d->F[0][1] = exy;
    d->F[1][0] = exy;
    d->F[1][1] = 1.0 + eyy;
    for (size_t s = 0; s < mesh->n_shifts; s++) {
        const double *v = mesh->shift_xy[s];
        d->shift[s][0] = d->F[0][0] * v[0] + d->F[0][1] * v[1];
        d->shift[s][1] = d->F[1][0] * v[0] + d->F[1][1] * v[1];
        d->shift[s][2] = 0.0;
    }
}

static void positions(const double *restrict x, size_t nn, const deformation *d,
                      double *restrict pos)
{
    double f00 = d->F[0][0], f01 = d->F[0][1], f10 = d->F[1][0], f11 = d->F[1][1];
    for (size_t n = 0; n < nn; n++) {
        double sx = x[3 * n], sy = x[3 * n + 1];
        pos[3 * n] = f00 * sx + f01 * sy;
        pos[3 * n + 1] = f10 * sx + f11 * sy;
        pos[3 * n + 2] = x[3 * n + 2];
    }
}

static inline void edge_vec(const double *restrict pos, size_t from, size_t to,
                            const double *restrict shift, double e[3])
{
    e[0] = pos[3 * to] - pos[3 * from] + shift[0];
    e[1] = pos[3 * to + 1] - pos[3 * from + 1] + shift[1];
    e[2] = pos[3 * to + 2] - pos[3 * from + 2];
}

/* Face normals n = c/|c|, c = (r_b - r_a) x (r_c - r_a). */
static void face_normals(const pk_mesh *mesh, const deformation *d, const double *restrict pos,
                         double *restrict normal, double *restrict inv_c)
{
    for (size_t f = 0; f < mesh->n_faces; f++) {
        const pk_face *fc = &mesh->faces[f];
        double e1[3], e2[3];
        edge_vec(pos, fc->a, fc->b, d->shift[fc->shift_b], e1);
        edge_vec(pos, fc->a, fc->c, d->shift[fc->shift_c], e2);
        double cx = e1[1] * e2[2] - e1[2] * e2[1];
        double cy = e1[2] * e2[0] - e1[0] * e2[2];
        double cz = e1[0] * e2[1] - e1[1] * e2[0];
        double ic = 1.0 / sqrt(cx * cx + cy * cy + cz * cz);
        inv_c[f] = ic;
        normal[3 * f] = cx * ic;
        normal[3 * f + 1] = cy * ic;
        normal[3 * f + 2] = cz * ic;
    }
}

/* -- evaluation -- */

/* The kernel: energy of Cartesian positions pos with deformation d. With want_grad, gp receives
 * dE/dr and gshift the sum of dE/d(edge) over the edges crossing into each periodic image. */
static double kernel(pk_evaluator *ev, const double *restrict pos, const deformation *dp,
                     int want_grad, double *restrict gp, double gshift[][2], pk_energy_parts *parts)
{
    const pk_model *md = ev->model;
    const pk_mesh *mesh = md->mesh;
    size_t nn = ev->n_nodes, nf = ev->n_faces, nb = mesh->n_bonds;
    double k = md->params.k, kt = md->params.kappa_tilde;
    double *restrict normal = ev->normal, *restrict gn = ev->gnorm;
    const double *restrict rest = md->rest;
    const deformation d = *dp;
    if (want_grad) {
        memset(gp, 0, 3 * nn * sizeof *gp);
        memset(gshift, 0, PK_MAX_SHIFTS * sizeof *gshift);
    }

    /* -- stretching -- */
    double e_stretch = 0.0;
    for (size_t b = 0; b < nb; b++) {
        const pk_bond *bd = &mesh->bonds[b];
        double e[3];
        edge_vec(pos, bd->i, bd->j, d.shift[bd->shift], e);
        double len = sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
        double dl = len - rest[b];
        e_stretch += dl * dl;
        if (want_grad) {
            double s = k * dl / len;
            double g0 = s * e[0], g1 = s * e[1], g2 = s * e[2];
            gp[3 * bd->j] += g0;
            gp[3 * bd->j + 1] += g1;
            gp[3 * bd->j + 2] += g2;
            gp[3 * bd->i] -= g0;
            gp[3 * bd->i + 1] -= g1;
            gp[3 * bd->i + 2] -= g2;
            gshift[bd->shift][0] += g0;
            gshift[bd->shift][1] += g1;
        }
    }
    e_stretch *= 0.5 * k;

    /* -- bending: normals, hinges, then back to the corners -- */
    double e_bend = 0.0;
    if (kt != 0.0) {
        face_normals(mesh, &d, pos, normal, ev->inv_c);
        if (want_grad)
            memset(gn, 0, 3 * nf * sizeof *gn);
        const size_t *hf = mesh->hinge_faces;
        for (size_t h = 0; h < nb; h++) {
            size_t fa = hf[2 * h], fb = hf[2 * h + 1];
            double dx = normal[3 * fa] - normal[3 * fb];
            double dy = normal[3 * fa + 1] - normal[3 * fb + 1];
            double dz = normal[3 * fa + 2] - normal[3 * fb + 2];
            e_bend += dx * dx + dy * dy + dz * dz;
            if (want_grad) {
                gn[3 * fa] += dx;
                gn[3 * fa + 1] += dy;
                gn[3 * fa + 2] += dz;
                gn[3 * fb] -= dx;
                gn[3 * fb + 1] -= dy;
                gn[3 * fb + 2] -= dz;
            }
        }
        e_bend *= 0.5 * kt;
        if (want_grad) {
            for (size_t f = 0; f < nf; f++) {
                const pk_face *fc = &mesh->faces[f];
                const double *n = &normal[3 * f];
                double g[3] = {kt * gn[3 * f], kt * gn[3 * f + 1], kt * gn[3 * f + 2]};
                /* dE/dc = (I - n n^T) dE/dn / |c| */
                double ng = n[0] * g[0] + n[1] * g[1] + n[2] * g[2];
                double ic = ev->inv_c[f];
                double gc0 = (g[0] - ng * n[0]) * ic;
                double gc1 = (g[1] - ng * n[1]) * ic;
                double gc2 = (g[2] - ng * n[2]) * ic;
                double e1[3], e2[3];
                edge_vec(pos, fc->a, fc->b, d.shift[fc->shift_b], e1);
                edge_vec(pos, fc->a, fc->c, d.shift[fc->shift_c], e2);
                /* c = e1 x e2: dE/de1 = e2 x gc, dE/de2 = gc x e1 */
                double g1x = e2[1] * gc2 - e2[2] * gc1;
                double g1y = e2[2] * gc0 - e2[0] * gc2;
                double g1z = e2[0] * gc1 - e2[1] * gc0;
                double g2x = gc1 * e1[2] - gc2 * e1[1];
                double g2y = gc2 * e1[0] - gc0 * e1[2];
                double g2z = gc0 * e1[1] - gc1 * e1[0];
                gp[3 * fc->b] += g1x;
                gp[3 * fc->b + 1] += g1y;
                gp[3 * fc->b + 2] += g1z;
                gp[3 * fc->c] += g2x;
                gp[3 * fc->c + 1] += g2y;
                gp[3 * fc->c + 2] += g2z;
                gp[3 * fc->a] -= g1x + g2x;
                gp[3 * fc->a + 1] -= g1y + g2y;
                gp[3 * fc->a + 2] -= g1z + g2z;
                gshift[fc->shift_b][0] += g1x;
                gshift[fc->shift_b][1] += g1y;
                gshift[fc->shift_c][0] += g2x;
                gshift[fc->shift_c][1] += g2y;
            }
        }
    }

    if (parts) {
        parts->stretch = e_stretch;
        parts->bend = e_bend;
        parts->total = e_stretch + e_bend;
    }
    return e_stretch + e_bend;
}

double pk_energy_eval_reference(pk_evaluator *ev, const double *x, double *grad,
                                pk_energy_parts *parts)
{
    const pk_mesh *mesh = ev->model->mesh;
    size_t nn = ev->n_nodes;
    deformation d;
    make_deformation(mesh, x, nn, &d);
    positions(x, nn, &d, ev->pos);
    double gshift[PK_MAX_SHIFTS][2]; /* sum of dE/d(edge) per periodic image, for the virial */
    double *gp = ev->gpos;
    double e = kernel(ev, ev->pos, &d, grad != NULL, gp, gshift, parts);
    /* -- chain rule to the scaled coordinates and the cell strain -- */
    if (grad) {
        /* dE/dF_ab = sum_nodes (dE/dr_i)_a (s_i)_b + sum_images (dE/d edge)_a (shift_ref)_b */
        double W[2][2] = {{0, 0}, {0, 0}};
        const double *F0 = d.F[0], *F1 = d.F[1];
        for (size_t n = 0; n < nn; n++) {
            double gx = gp[3 * n], gy = gp[3 * n + 1];
            double sx = x[3 * n], sy = x[3 * n + 1];
            W[0][0] += gx * sx;
            W[0][1] += gx * sy;
            W[1][0] += gy * sx;
            W[1][1] += gy * sy;
            grad[3 * n] = F0[0] * gx + F1[0] * gy; /* F^T g */
            grad[3 * n + 1] = F0[1] * gx + F1[1] * gy;
            grad[3 * n + 2] = gp[3 * n + 2];
        }
        for (size_t s = 1; s < mesh->n_shifts; s++) {
            const double *v = mesh->shift_xy[s];
            W[0][0] += gshift[s][0] * v[0];
            W[0][1] += gshift[s][0] * v[1];
            W[1][0] += gshift[s][1] * v[0];
            W[1][1] += gshift[s][1] * v[1];
        }
        grad[3 * nn] = W[0][0];
        grad[3 * nn + 1] = W[1][1];
        grad[3 * nn + 2] = W[0][1] + W[1][0];
    }
    return e;
}

double pk_energy_eval_cartesian(pk_evaluator *ev, const double *r, const double G[4],
                                double *grad_r, pk_energy_parts *parts)
{
    const pk_mesh *mesh = ev->model->mesh;
    deformation d;
    d.F[0][0] = G[0], d.F[0][1] = G[1], d.F[1][0] = G[2], d.F[1][1] = G[3];
    for (size_t s = 0; s < mesh->n_shifts; s++) {
        const double *v = mesh->shift_xy[s];
        d.shift[s][0] = G[0] * v[0] + G[1] * v[1];
        d.shift[s][1] = G[2] * v[0] + G[3] * v[1];
        d.shift[s][2] = 0.0;
    }
    double gshift[PK_MAX_SHIFTS][2];
    double *gp = grad_r ? grad_r : ev->gpos;
    return kernel(ev, r, &d, grad_r != NULL, gp, gshift, parts);
}

/* -- the row kernel (triangular host) --
 * The Hermite numbering makes the nodes a p x r grid: node i*r + j is site (i, j); site (i, j + r)
 * is node (i, j) shifted by B2, and site (i + p, j + q) is node (i, j) shifted by B1. Strip s is
 * the band of lattice between site rows s and s + 1; at column j its corners are A = (s, j),
 * B = (s + 1, j), C = (s, j + 1), D = (s + 1, j + 1), and it owns the bonds AB, AC, BC, the faces
 * L = (A, B, C) and U = (B, D, C), the hinges across BC and CD inside the strip and the hinge
 * across AC between L and the face U of strip s - 1 below. Positions of whole site rows are formed
 * with their periodic images already added (ghosts), so every loop below is a plain loop over j
 * on contiguous arrays that the compiler vectorises; there is no indexing and no scatter.
 * Gradients are gathered per strip into its two rows: row s of the final gradient is the top
 * contribution of strip s - 1 plus the bottom contribution of strip s, each computed in one fixed
 * order. Strips are computed in chunks [s0, s1); a chunk recomputes strip s0 - 1 for its top
 * contribution (the "carry" into row s0), so chunks never write the same memory, and every sum is
 * formed in the same order whatever the chunks and threads: the results are bit-identical. */

typedef struct {
    double *x, *y, *z;
} soa3;

typedef struct {
    soa3 nL, nU;       /* unit normals; nL[r] = nL[0] and nU[-1] = nU[r-1] (periodic ghosts) */
    double *icL, *icU; /* 1/|c| of each face */
} strip_normals;

struct row_ws {
    double *mem;
    soa3 pos[3];          /* ring of site rows */
    strip_normals nrm[3]; /* ring of strips */
    soa3 cA, cB, cC, cD;  /* per-column gradient contributions of one strip to its corners */
    soa3 carry;           /* top contribution of the previous strip to the current row, r + 1 */
    double *es, *eb;      /* per-column energies of one strip */
    double *vir[4];       /* per-column virial products of one row */
    double tail[2];       /* strip -1: its top corner gradients at columns j >= r - q (virial) */
};

static long floor_div_l(long a, long b) /* b > 0 */
{
    long q = a / b;
    if ((a % b != 0) && (a < 0))
        q--;
    return q;
}

/* Row stride: r + 1 entries plus a leading ghost, rounded so that every array starts 64-byte
 * aligned. */
static size_t row_stride(size_t r)
{
    return 8 + ((r + 1 + 7) / 8) * 8;
}

static void row_ws_destroy(row_ws *w)
{
    if (!w)
        return;
    free(w->mem);
    free(w);
}

static row_ws *row_ws_create(size_t r)
{
    row_ws *w = calloc(1, sizeof *w);
    if (!w)
        return NULL;
    size_t S = row_stride(r), n_arrays = 9 + 24 + 12 + 3 + 2 + 4;
    if (S > SIZE_MAX / sizeof(double) / n_arrays) {
        free(w);
        return NULL;
    }
    w->mem = aligned_alloc(64, n_arrays * S * sizeof(double));
    if (!w->mem) {
        free(w);
        return NULL;
    }
    memset(w->mem, 0, n_arrays * S * sizeof(double));
    double *p = w->mem + 8; /* index -1 stays inside the block */
#define NEXT(ptr) ((ptr) = p, p += S)
    for (int k = 0; k < 3; k++) {
        NEXT(w->pos[k].x), NEXT(w->pos[k].y), NEXT(w->pos[k].z);
        strip_normals *N = &w->nrm[k];
        NEXT(N->nL.x), NEXT(N->nL.y), NEXT(N->nL.z), NEXT(N->icL);
        NEXT(N->nU.x), NEXT(N->nU.y), NEXT(N->nU.z), NEXT(N->icU);
    }
    soa3 *c[5] = {&w->cA, &w->cB, &w->cC, &w->cD, &w->carry};
    for (int k = 0; k < 5; k++)
        NEXT(c[k]->x), NEXT(c[k]->y), NEXT(c[k]->z);
    NEXT(w->es), NEXT(w->eb);
    for (int k = 0; k < 4; k++)
        NEXT(w->vir[k]);
#undef NEXT
    return w;
}

/* Reference Cartesian vector of the periodic image m*B1 + c1*B2 (as the mesh's shift table). */
static void image_vector(const pk_mesh *mesh, long m, long c1, double v[2])
{
    double bi = (double)(m * mesh->hnf_p), bj = (double)(m * mesh->hnf_q + c1 * mesh->hnf_r);
    v[0] = bi * mesh->a1[0] + bj * mesh->a2[0];
    v[1] = bi * mesh->a1[1] + bj * mesh->a2[1];
}

/* Positions of site row k (any integer), columns 0..r, images included: site (k, j) is node
 * (k - m p, j - m q - c1 r) plus the image m B1 + c1 B2, for the m and c1 that reduce it. */
ROW_CLONES static void site_row(const pk_mesh *mesh, const double *restrict x, const double F[2][2],
                                long k, soa3 out)
{
    long p = mesh->hnf_p, q = mesh->hnf_q, r = mesh->hnf_r;
    long m = floor_div_l(k, p), i = k - m * p;
    double f00 = F[0][0], f01 = F[0][1], f10 = F[1][0], f11 = F[1][1];
    double *restrict ox = out.x, *restrict oy = out.y, *restrict oz = out.z;
    long j = 0;
    while (j <= r) {
        long jj = j - m * q, c1 = floor_div_l(jj, r), start = jj - c1 * r;
        long len = r - start < r + 1 - j ? r - start : r + 1 - j;
        double v[2];
        image_vector(mesh, m, c1, v);
        double fvx = f00 * v[0] + f01 * v[1], fvy = f10 * v[0] + f11 * v[1];
        const double *restrict xs = x + 3 * (size_t)(i * r + start);
        double *restrict px = ox + j, *restrict py = oy + j, *restrict pz = oz + j;
#pragma omp simd
        for (long t = 0; t < len; t++) {
            double sx = xs[3 * t], sy = xs[3 * t + 1];
            px[t] = (f00 * sx + f01 * sy) + fvx;
            py[t] = (f10 * sx + f11 * sy) + fvy;
            pz[t] = xs[3 * t + 2];
        }
        j += len;
    }
}

/* Normals of the faces L and U of the strip between site rows P0 (bottom) and P1 (top). */
ROW_CLONES static void strip_face_normals(size_t r, const soa3 *P0, const soa3 *P1,
                                          strip_normals *N)
{
    const double *restrict ax = P0->x, *restrict ay = P0->y, *restrict az = P0->z;
    const double *restrict bx = P1->x, *restrict by = P1->y, *restrict bz = P1->z;
    double *restrict lx = N->nL.x, *restrict ly = N->nL.y, *restrict lz = N->nL.z;
    double *restrict ux = N->nU.x, *restrict uy = N->nU.y, *restrict uz = N->nU.z;
    double *restrict il = N->icL, *restrict iu = N->icU;
#pragma omp simd
    for (size_t j = 0; j < r; j++) {
        /* L = (A, B, C): e1 = B - A, e2 = C - A */
        double e1x = bx[j] - ax[j], e1y = by[j] - ay[j], e1z = bz[j] - az[j];
        double e2x = ax[j + 1] - ax[j], e2y = ay[j + 1] - ay[j], e2z = az[j + 1] - az[j];
        double cx = e1y * e2z - e1z * e2y, cy = e1z * e2x - e1x * e2z, cz = e1x * e2y - e1y * e2x;
        double ic = 1.0 / sqrt(cx * cx + cy * cy + cz * cz);
        il[j] = ic;
        lx[j] = cx * ic, ly[j] = cy * ic, lz[j] = cz * ic;
        /* U = (B, D, C): e1 = D - B, e2 = C - B */
        double f1x = bx[j + 1] - bx[j], f1y = by[j + 1] - by[j], f1z = bz[j + 1] - bz[j];
        double f2x = ax[j + 1] - bx[j], f2y = ay[j + 1] - by[j], f2z = az[j + 1] - bz[j];
        double dx = f1y * f2z - f1z * f2y, dy = f1z * f2x - f1x * f2z, dz = f1x * f2y - f1y * f2x;
        double id = 1.0 / sqrt(dx * dx + dy * dy + dz * dz);
        iu[j] = id;
        ux[j] = dx * id, uy[j] = dy * id, uz[j] = dz * id;
    }
    lx[r] = lx[0], ly[r] = ly[0], lz[r] = lz[0];
    ux[-1] = ux[r - 1], uy[-1] = uy[r - 1], uz[-1] = uz[r - 1];
}

/* Sum in a fixed order: element j goes to partial sum j mod 8 (of each full block of eight, then
 * the tail from lane 0), the eight combined pairwise; the same on every machine. The lanes are
 * four named pairs so that they stay in registers. */
typedef double lane2 __attribute__((vector_size(16)));

static double sum_fixed(const double *restrict v, size_t n)
{
    lane2 s0 = {0, 0}, s1 = {0, 0}, s2 = {0, 0}, s3 = {0, 0}, a0, a1, a2, a3;
    size_t j = 0;
    for (; j + 8 <= n; j += 8) {
        memcpy(&a0, v + j, sizeof a0), memcpy(&a1, v + j + 2, sizeof a1);
        memcpy(&a2, v + j + 4, sizeof a2), memcpy(&a3, v + j + 6, sizeof a3);
        s0 += a0, s1 += a1, s2 += a2, s3 += a3;
    }
    double acc[8] = {s0[0], s0[1], s1[0], s1[1], s2[0], s2[1], s3[0], s3[1]};
    for (int u = 0; j < n; j++, u++)
        acc[u] += v[j];
    return ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]));
}

/* Energy terms of strip s per column: es = sum over its bonds of (L - a)^2, eb = sum over its
 * hinges of |n_a - n_b|^2 (prefactors applied by the caller). */
ROW_CLONES static void strip_energy(size_t r, const soa3 *P0, const soa3 *P1,
                                    const strip_normals *Np, const strip_normals *Nc,
                                    const double *restrict rAB, const double *restrict rAC,
                                    const double *restrict rBC, row_ws *w)
{
    const double *restrict ax = P0->x, *restrict ay = P0->y, *restrict az = P0->z;
    const double *restrict bx = P1->x, *restrict by = P1->y, *restrict bz = P1->z;
    const double *restrict lx = Nc->nL.x, *restrict ly = Nc->nL.y, *restrict lz = Nc->nL.z;
    const double *restrict ux = Nc->nU.x, *restrict uy = Nc->nU.y, *restrict uz = Nc->nU.z;
    const double *restrict px = Np->nU.x, *restrict py = Np->nU.y, *restrict pz = Np->nU.z;
    double *restrict es = w->es, *restrict eb = w->eb;
#pragma omp simd
    for (size_t j = 0; j < r; j++) {
        double e1x = bx[j] - ax[j], e1y = by[j] - ay[j], e1z = bz[j] - az[j];
        double e2x = ax[j + 1] - ax[j], e2y = ay[j + 1] - ay[j], e2z = az[j + 1] - az[j];
        double f2x = ax[j + 1] - bx[j], f2y = ay[j + 1] - by[j], f2z = az[j + 1] - bz[j];
        double d1 = sqrt(e1x * e1x + e1y * e1y + e1z * e1z) - rAB[j];
        double d2 = sqrt(e2x * e2x + e2y * e2y + e2z * e2z) - rAC[j];
        double d3 = sqrt(f2x * f2x + f2y * f2y + f2z * f2z) - rBC[j];
        es[j] = d1 * d1 + d2 * d2 + d3 * d3;
        double h1x = lx[j] - ux[j], h1y = ly[j] - uy[j], h1z = lz[j] - uz[j];
        double h2x = lx[j + 1] - ux[j], h2y = ly[j + 1] - uy[j], h2z = lz[j + 1] - uz[j];
        double h3x = lx[j] - px[j], h3y = ly[j] - py[j], h3z = lz[j] - pz[j];
        eb[j] = (h1x * h1x + h1y * h1y + h1z * h1z) + (h2x * h2x + h2y * h2y + h2z * h2z) +
                (h3x * h3x + h3y * h3y + h3z * h3z);
    }
}

/* Energy terms and gradient contributions of strip s: as strip_energy, and cA..cD receive
 * dE/dr of the corners A, B, C, D of each column (C and D of column j are A and B of column
 * j + 1). Np, Nc, Nn: normals of strips s - 1, s, s + 1. */
ROW_CLONES static void strip_full(size_t r, double k, double kt, const soa3 *P0, const soa3 *P1,
                                  const strip_normals *Np, const strip_normals *Nc,
                                  const strip_normals *Nn, const double *restrict rAB,
                                  const double *restrict rAC, const double *restrict rBC, row_ws *w)
{
    const double *restrict ax = P0->x, *restrict ay = P0->y, *restrict az = P0->z;
    const double *restrict bx = P1->x, *restrict by = P1->y, *restrict bz = P1->z;
    const double *restrict lx = Nc->nL.x, *restrict ly = Nc->nL.y, *restrict lz = Nc->nL.z;
    const double *restrict ux = Nc->nU.x, *restrict uy = Nc->nU.y, *restrict uz = Nc->nU.z;
    const double *restrict il = Nc->icL, *restrict iu = Nc->icU;
    const double *restrict px = Np->nU.x, *restrict py = Np->nU.y, *restrict pz = Np->nU.z;
    const double *restrict qx = Nn->nL.x, *restrict qy = Nn->nL.y, *restrict qz = Nn->nL.z;
    double *restrict Ax = w->cA.x, *restrict Ay = w->cA.y, *restrict Az = w->cA.z;
    double *restrict Bx = w->cB.x, *restrict By = w->cB.y, *restrict Bz = w->cB.z;
    double *restrict Cx = w->cC.x, *restrict Cy = w->cC.y, *restrict Cz = w->cC.z;
    double *restrict Dx = w->cD.x, *restrict Dy = w->cD.y, *restrict Dz = w->cD.z;
    double *restrict es = w->es, *restrict eb = w->eb;
#pragma omp simd
    for (size_t j = 0; j < r; j++) {
        /* -- hinges: BC (L, U), CD (L of column j + 1, U), AC (L, U of strip s - 1); the
         * hinge across AB is the CD hinge of column j - 1, needed here for dE/dn_L -- */
        double h1x = lx[j] - ux[j], h1y = ly[j] - uy[j], h1z = lz[j] - uz[j];
        double h2x = lx[j + 1] - ux[j], h2y = ly[j + 1] - uy[j], h2z = lz[j + 1] - uz[j];
        double h3x = lx[j] - px[j], h3y = ly[j] - py[j], h3z = lz[j] - pz[j];
        double h0x = lx[j] - (ux - 1)[j], h0y = ly[j] - (uy - 1)[j], h0z = lz[j] - (uz - 1)[j];
        double h4x = qx[j] - ux[j], h4y = qy[j] - uy[j], h4z = qz[j] - uz[j]; /* BD (strip s+1) */
        eb[j] = (h1x * h1x + h1y * h1y + h1z * h1z) + (h2x * h2x + h2y * h2y + h2z * h2z) +
                (h3x * h3x + h3y * h3y + h3z * h3z);
        /* dE/dn = kt (n - n_other) summed over each face's three hinges */
        double gLx = kt * ((h1x + h0x) + h3x), gLy = kt * ((h1y + h0y) + h3y),
               gLz = kt * ((h1z + h0z) + h3z);
        double gUx = -kt * ((h1x + h2x) + h4x), gUy = -kt * ((h1y + h2y) + h4y),
               gUz = -kt * ((h1z + h2z) + h4z);
        /* -- face L = (A, B, C): dE/dc = (g - (n.g) n)/|c|, dE/de1 = e2 x gc, dE/de2 = gc x e1 */
        double e1x = bx[j] - ax[j], e1y = by[j] - ay[j], e1z = bz[j] - az[j];             /* AB */
        double e2x = ax[j + 1] - ax[j], e2y = ay[j + 1] - ay[j], e2z = az[j + 1] - az[j]; /* AC */
        double ng = lx[j] * gLx + ly[j] * gLy + lz[j] * gLz;
        double gcx = (gLx - ng * lx[j]) * il[j], gcy = (gLy - ng * ly[j]) * il[j],
               gcz = (gLz - ng * lz[j]) * il[j];
        double g1x = e2y * gcz - e2z * gcy, g1y = e2z * gcx - e2x * gcz,
               g1z = e2x * gcy - e2y * gcx;
        double g2x = gcy * e1z - gcz * e1y, g2y = gcz * e1x - gcx * e1z,
               g2z = gcx * e1y - gcy * e1x;
        /* -- face U = (B, D, C) -- */
        double f1x = bx[j + 1] - bx[j], f1y = by[j + 1] - by[j], f1z = bz[j + 1] - bz[j]; /* BD */
        double f2x = ax[j + 1] - bx[j], f2y = ay[j + 1] - by[j], f2z = az[j + 1] - bz[j]; /* BC */
        double mg = ux[j] * gUx + uy[j] * gUy + uz[j] * gUz;
        double hcx = (gUx - mg * ux[j]) * iu[j], hcy = (gUy - mg * uy[j]) * iu[j],
               hcz = (gUz - mg * uz[j]) * iu[j];
        double k1x = f2y * hcz - f2z * hcy, k1y = f2z * hcx - f2x * hcz,
               k1z = f2x * hcy - f2y * hcx;
        double k2x = hcy * f1z - hcz * f1y, k2y = hcz * f1x - hcx * f1z,
               k2z = hcx * f1y - hcy * f1x;
        /* -- springs AB, AC, BC: dE/d(edge) = k (L - a)/L edge -- */
        double l1 = sqrt(e1x * e1x + e1y * e1y + e1z * e1z), d1 = l1 - rAB[j];
        double l2 = sqrt(e2x * e2x + e2y * e2y + e2z * e2z), d2 = l2 - rAC[j];
        double l3 = sqrt(f2x * f2x + f2y * f2y + f2z * f2z), d3 = l3 - rBC[j];
        es[j] = d1 * d1 + d2 * d2 + d3 * d3;
        double s1 = k * d1 / l1, s2 = k * d2 / l2, s3 = k * d3 / l3;
        double b1x = s1 * e1x, b1y = s1 * e1y, b1z = s1 * e1z;
        double b2x = s2 * e2x, b2y = s2 * e2y, b2z = s2 * e2z;
        double b3x = s3 * f2x, b3y = s3 * f2y, b3z = s3 * f2z;
        /* -- to the corners -- */
        Ax[j] = -((g1x + g2x) + (b1x + b2x));
        Ay[j] = -((g1y + g2y) + (b1y + b2y));
        Az[j] = -((g1z + g2z) + (b1z + b2z));
        Bx[j] = (g1x + b1x) - ((k1x + k2x) + b3x);
        By[j] = (g1y + b1y) - ((k1y + k2y) + b3y);
        Bz[j] = (g1z + b1z) - ((k1z + k2z) + b3z);
        Cx[j] = (g2x + k2x) + (b2x + b3x);
        Cy[j] = (g2y + k2y) + (b2y + b3y);
        Cz[j] = (g2z + k2z) + (b2z + b3z);
        Dx[j] = k1x, Dy[j] = k1y, Dz[j] = k1z;
    }
}

/* The carry of strip s into row s + 1: top corners B of column j and D of column j - 1; column
 * r is the ghost of column 0 (the image across B2). */
ROW_CLONES static void strip_carry(size_t r, row_ws *w)
{
    double *restrict tx = w->carry.x, *restrict ty = w->carry.y, *restrict tz = w->carry.z;
    const double *restrict Bx = w->cB.x, *restrict By = w->cB.y, *restrict Bz = w->cB.z;
    const double *restrict Dx = w->cD.x, *restrict Dy = w->cD.y, *restrict Dz = w->cD.z;
    tx[0] = Bx[0], ty[0] = By[0], tz[0] = Bz[0];
#pragma omp simd
    for (size_t j = 1; j < r; j++) {
        tx[j] = Bx[j] + (Dx - 1)[j];
        ty[j] = By[j] + (Dy - 1)[j];
        tz[j] = Bz[j] + (Dz - 1)[j];
    }
    tx[r] = Dx[r - 1], ty[r] = Dy[r - 1], tz[r] = Dz[r - 1];
}

typedef struct {
    pk_evaluator *ev;
    const double *x;
    double *grad; /* NULL: energy only */
    double F[2][2];
} row_job;

/* Row s of the gradient: dE/dr = carry + bottom contribution of strip s (corners A of column j,
 * C of column j - 1, ghost column folded onto column 0), then dE/ds = F^T dE/dr into grad, and
 * the row's share of the virial W_ab = sum (dE/dr)_a (s + image)_b into W; the carry then
 * becomes strip s's top contribution (as strip_carry). */
ROW_CLONES static void finish_row(const pk_evaluator *ev, const row_job *jb, long s, row_ws *w,
                                  double W[4])
{
    size_t r = (size_t)ev->r;
    const double *restrict Ax = w->cA.x, *restrict Ay = w->cA.y, *restrict Az = w->cA.z;
    const double *restrict Bx = w->cB.x, *restrict By = w->cB.y, *restrict Bz = w->cB.z;
    const double *restrict Cx = w->cC.x, *restrict Cy = w->cC.y, *restrict Cz = w->cC.z;
    const double *restrict Dx = w->cD.x, *restrict Dy = w->cD.y, *restrict Dz = w->cD.z;
    double *restrict tx = w->carry.x, *restrict ty = w->carry.y, *restrict tz = w->carry.z;
    /* virial: nodes, the ghost column (image B2), and for row 0 the carry of strip -1. That
     * strip is strip p - 1 seen one image B1 lower, column j there being column j + q here, or
     * j + q - r one image B2 to the left when j + q >= r; its top corners therefore count with the
     * image B1, and those of columns j >= r - q with B1 - B2. */
    double v2[2], v1[2];
    image_vector(ev->model->mesh, 0, 1, v2);
    image_vector(ev->model->mesh, 1, 0, v1);
    double c1x = 0.0, c1y = 0.0;
    if (s == 0)
        c1x = sum_fixed(tx, r + 1), c1y = sum_fixed(ty, r + 1);
    double hx = tx[r] + Cx[r - 1], hy = ty[r] + Cy[r - 1], hz = tz[r] + Cz[r - 1]; /* ghost */
    double g0x = (tx[0] + Ax[0]) + hx, g0y = (ty[0] + Ay[0]) + hy, g0z = (tz[0] + Az[0]) + hz;
    const double *restrict xs = jb->x + 3 * (size_t)s * r;
    double *restrict gr = jb->grad + 3 * (size_t)s * r;
    double *restrict pxx = w->vir[0], *restrict pxy = w->vir[1], *restrict pyx = w->vir[2],
                     *restrict pyy = w->vir[3];
    double f00 = jb->F[0][0], f01 = jb->F[0][1], f10 = jb->F[1][0], f11 = jb->F[1][1];
    /* one pass: the row's gradient (dE/ds = F^T dE/dr into grad), its virial products, and the
     * carry of strip s into row s + 1, which replaces the old carry column by column */
#pragma omp simd
    for (size_t j = 1; j < r; j++) {
        double a = tx[j] + (Ax[j] + (Cx - 1)[j]);
        double b = ty[j] + (Ay[j] + (Cy - 1)[j]);
        double c = tz[j] + (Az[j] + (Cz - 1)[j]);
        double sx = xs[3 * j], sy = xs[3 * j + 1];
        pxx[j] = a * sx, pxy[j] = a * sy, pyx[j] = b * sx, pyy[j] = b * sy;
        gr[3 * j] = f00 * a + f10 * b;
        gr[3 * j + 1] = f01 * a + f11 * b;
        gr[3 * j + 2] = c;
        tx[j] = Bx[j] + (Dx - 1)[j];
        ty[j] = By[j] + (Dy - 1)[j];
        tz[j] = Bz[j] + (Dz - 1)[j];
    }
    pxx[0] = g0x * xs[0], pxy[0] = g0x * xs[1], pyx[0] = g0y * xs[0], pyy[0] = g0y * xs[1];
    gr[0] = f00 * g0x + f10 * g0y;
    gr[1] = f01 * g0x + f11 * g0y;
    gr[2] = g0z;
    tx[0] = Bx[0], ty[0] = By[0], tz[0] = Bz[0];
    tx[r] = Dx[r - 1], ty[r] = Dy[r - 1], tz[r] = Dz[r - 1];
    for (int c = 0; c < 4; c++)
        W[c] = sum_fixed(w->vir[c], r);
    W[0] += hx * v2[0], W[1] += hx * v2[1], W[2] += hy * v2[0], W[3] += hy * v2[1];
    if (s == 0) {
        W[0] += c1x * v1[0], W[1] += c1x * v1[1], W[2] += c1y * v1[0], W[3] += c1y * v1[1];
        W[0] -= w->tail[0] * v2[0], W[1] -= w->tail[0] * v2[1];
        W[2] -= w->tail[1] * v2[0], W[3] -= w->tail[1] * v2[1];
    }
}

/* Rest lengths of strip s (-1 <= s < p): AB, AC, BC rows of r each. */
static const double *strip_rest(const pk_evaluator *ev, long s)
{
    return ev->rest_rows + 3 * (size_t)(s + 1) * (size_t)ev->r;
}

/* Strips [s0, s1) of job, in workspace w (rows s0..s1-1 of the gradient, energies of those
 * strips, virials of those rows). */
static void rows_chunk(pk_evaluator *ev, const row_job *jb, row_ws *w, long s0, long s1)
{
    const pk_mesh *mesh = ev->model->mesh;
    size_t r = (size_t)ev->r;
    double k = ev->model->params.k, kt = ev->model->params.kappa_tilde;
    int want_grad = jb->grad != NULL;
#define POS(row) (&w->pos[((row)-s0 + 3) % 3])
#define NRM(strip) (&w->nrm[((strip)-s0 + 3) % 3])
    /* -- prologue: rows s0 - 2 .. s0 + 1, normals of strips s0 - 2 .. s0 -- */
    long first = want_grad ? s0 - 2 : s0 - 1;
    site_row(mesh, jb->x, jb->F, first, *POS(first));
    site_row(mesh, jb->x, jb->F, first + 1, *POS(first + 1));
    strip_face_normals(r, POS(first), POS(first + 1), NRM(first));
    for (long row = first + 2; row <= s0 + 1; row++) {
        site_row(mesh, jb->x, jb->F, row, *POS(row));
        strip_face_normals(r, POS(row - 1), POS(row), NRM(row - 1));
    }
    if (want_grad) {
        const double *ra = strip_rest(ev, s0 - 1);
        strip_full(r, k, kt, POS(s0 - 1), POS(s0), NRM(s0 - 2), NRM(s0 - 1), NRM(s0), ra, ra + r,
                   ra + 2 * r, w);
        if (s0 == 0) {
            size_t q = (size_t)mesh->hnf_q, j0 = r - q;
            w->tail[0] = sum_fixed(w->cB.x + j0, q) + sum_fixed(w->cD.x + j0, q);
            w->tail[1] = sum_fixed(w->cB.y + j0, q) + sum_fixed(w->cD.y + j0, q);
        }
        strip_carry(r, w);
    }
    /* -- the strips: next row and normals first, then strip s and row s -- */
    for (long s = s0; s < s1; s++) {
        if (want_grad || s + 1 < s1) {
            site_row(mesh, jb->x, jb->F, s + 2, *POS(s + 2));
            strip_face_normals(r, POS(s + 1), POS(s + 2), NRM(s + 1));
        }
        const double *ra = strip_rest(ev, s);
        if (want_grad) {
            strip_full(r, k, kt, POS(s), POS(s + 1), NRM(s - 1), NRM(s), NRM(s + 1), ra, ra + r,
                       ra + 2 * r, w);
            finish_row(ev, jb, s, w, &ev->row_w[4 * (size_t)s]); /* and the next carry */
        } else {
            strip_energy(r, POS(s), POS(s + 1), NRM(s - 1), NRM(s), ra, ra + r, ra + 2 * r, w);
        }
        ev->strip_e[2 * (size_t)s] = sum_fixed(w->es, r);
        ev->strip_e[2 * (size_t)s + 1] = sum_fixed(w->eb, r);
    }
#undef POS
#undef NRM
}

/* -- threads inside one evaluation --
 * A small pool owned by the evaluator: n_used - 1 workers wait for a generation counter to move
 * (spinning briefly, so that the back-to-back evaluations of a relaxation do not pay for a
 * wake-up, then sleeping on a condition variable). The strips are cut into n_chunks fixed chunks.
 * Thread t first runs its own chunks t, t + n_used, ... and then takes any chunk nobody has
 * claimed yet: a worker that the system does not schedule in time leaves its chunks to the others
 * instead of holding up the evaluation, and otherwise every thread works on the same rows of x and
 * of the gradient every time, which stay in its core's cache (with one shared counter the rows
 * wandered between the cores at every evaluation). Which thread computes a chunk does not change a
 * bit of the result. The same chunks serve the callers' row passes (pk_evaluator_parallel_rows). */

enum { POOL_MAX_CHUNKS = 4 * ROW_MAX_THREADS };

/* What the pool runs: fn(ev, ctx, s0, s1, thread) on the strips s0 .. s1 - 1 of each chunk
 * (thread 0 is the caller). */
typedef void (*pool_fn)(pk_evaluator *ev, const void *ctx, long s0, long s1, int thread);

struct row_pool {
    pthread_t th[ROW_MAX_THREADS];
    worker_arg arg[ROW_MAX_THREADS];
    int n_started;
    long n_chunks;
    atomic_uint claimed[POOL_MAX_CHUNKS]; /* generation in which the chunk was last claimed */
    pool_fn task_fn;                      /* read after claiming a chunk of its generation */
    const void *task_ctx;
    pthread_mutex_t mu;
    pthread_cond_t cv;
    atomic_uint gen;
    atomic_uint work; /* the generation whose chunks may be claimed */
    atomic_long chunks_done;
    atomic_int sleepers;
    atomic_int quit;
};

/* Polls of the generation counter before a worker sleeps (about a millisecond). */
enum { POOL_SPINS = 1 << 15 };

static inline void cpu_relax(void)
{
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#endif
}

/* Claim chunk c for generation gen; 0 if another thread has it. Every chunk is claimed in every
 * generation, so an unclaimed chunk holds gen - 1: a thread still looking at the previous
 * generation's chunks cannot take one of the new generation. */
static int claim(row_pool *pl, long c, unsigned gen)
{
    unsigned expected = gen - 1;
    return atomic_compare_exchange_strong_explicit(&pl->claimed[c], &expected, gen,
                                                   memory_order_acq_rel, memory_order_relaxed);
}

static void run_chunk(pk_evaluator *ev, row_pool *pl, long c, int thread)
{
    long p = ev->p, nc = pl->n_chunks;
    pl->task_fn(ev, pl->task_ctx, p * c / nc, p * (c + 1) / nc, thread);
    atomic_fetch_add_explicit(&pl->chunks_done, 1, memory_order_release);
}

/* Run thread's own chunks of generation gen, then any that nobody has claimed. */
static void take_chunks(pk_evaluator *ev, row_pool *pl, unsigned gen, int thread)
{
    if (atomic_load_explicit(&pl->work, memory_order_acquire) != gen)
        return;
    long nc = pl->n_chunks;
    for (long c = thread; c < nc; c += ev->n_used)
        if (claim(pl, c, gen))
            run_chunk(ev, pl, c, thread);
    for (long c = 0; c < nc; c++)
        if (claim(pl, c, gen))
            run_chunk(ev, pl, c, thread);
}

static void *row_worker(void *p)
{
    worker_arg *a = p;
    row_pool *pl = a->ev->pool;
    unsigned seen = 0;
    for (;;) {
        unsigned g = atomic_load_explicit(&pl->gen, memory_order_acquire);
        for (int spin = 0; g == seen && spin < POOL_SPINS; spin++) {
            cpu_relax();
            g = atomic_load_explicit(&pl->gen, memory_order_acquire);
        }
        if (g == seen) {
            pthread_mutex_lock(&pl->mu);
            atomic_fetch_add(&pl->sleepers, 1);
            while ((g = atomic_load(&pl->gen)) == seen)
                pthread_cond_wait(&pl->cv, &pl->mu);
            atomic_fetch_sub(&pl->sleepers, 1);
            pthread_mutex_unlock(&pl->mu);
        }
        seen = g;
        if (atomic_load(&pl->quit))
            break;
        take_chunks(a->ev, pl, g, a->t);
    }
    return NULL;
}

static unsigned pool_kick(row_pool *pl)
{
    unsigned g = atomic_fetch_add(&pl->gen, 1) + 1;
    if (atomic_load(&pl->sleepers) > 0) {
        pthread_mutex_lock(&pl->mu);
        pthread_cond_broadcast(&pl->cv);
        pthread_mutex_unlock(&pl->mu);
    }
    return g;
}

static void pool_destroy(row_pool *pl)
{
    if (!pl)
        return;
    atomic_store(&pl->quit, 1);
    pool_kick(pl);
    for (int t = 0; t < pl->n_started; t++)
        pthread_join(pl->th[t], NULL);
    pthread_mutex_destroy(&pl->mu);
    pthread_cond_destroy(&pl->cv);
    free(pl);
}

/* Run task fn on every chunk, on the caller and the pool's workers; returns when all are done. */
static void pool_run(pk_evaluator *ev, pool_fn fn, const void *ctx)
{
    row_pool *pl = ev->pool;
    /* every chunk of the previous generation is done, so nobody reads the task now */
    pl->task_fn = fn;
    pl->task_ctx = ctx;
    atomic_store(&pl->chunks_done, 0);
    unsigned g = atomic_load(&pl->gen) + 1; /* only this thread moves gen */
    atomic_store_explicit(&pl->work, g, memory_order_release);
    pool_kick(pl);
    take_chunks(ev, pl, g, 0);
    while (atomic_load_explicit(&pl->chunks_done, memory_order_acquire) < pl->n_chunks)
        cpu_relax();
}

static void rows_task(pk_evaluator *ev, const void *ctx, long s0, long s1, int thread)
{
    rows_chunk(ev, ctx, ev->ws[thread], s0, s1);
}

/* Run every strip of job: on the caller alone, or shared with the pool's workers. */
static void rows_run(pk_evaluator *ev, const row_job *jb)
{
    row_pool *pl = ev->pool;
    if (!pl || ev->n_used == 1) {
        rows_chunk(ev, jb, ev->ws[0], 0, ev->p);
        return;
    }
    pool_run(ev, rows_task, jb);
}

long pk_evaluator_n_rows(const pk_evaluator *ev)
{
    return ev->use_rows ? ev->p : 1;
}

typedef struct {
    void (*fn)(void *ctx, long row0, long row1);
    void *ctx;
} user_task;

static void user_task_run(pk_evaluator *ev, const void *ctx, long s0, long s1, int thread)
{
    (void)ev, (void)thread;
    const user_task *u = ctx;
    u->fn(u->ctx, s0, s1);
}

void pk_evaluator_parallel_rows(pk_evaluator *ev, void (*fn)(void *ctx, long row0, long row1),
                                void *ctx)
{
    if (!ev->pool || ev->n_used == 1) {
        fn(ctx, 0, pk_evaluator_n_rows(ev));
        return;
    }
    user_task u = {fn, ctx};
    pool_run(ev, user_task_run, &u);
}

int pk_evaluator_set_threads(pk_evaluator *ev, int n_threads, pk_err *err)
{
    if (n_threads < 1 || n_threads > ROW_MAX_THREADS)
        return pk_err_set(err, PK_EINVAL, "thread count must be 1..%d (got %d)", ROW_MAX_THREADS,
                          n_threads);
    ev->n_threads = n_threads;
    if (!ev->use_rows)
        return PK_OK; /* the reference kernel runs on the calling thread */
    pool_destroy(ev->pool);
    ev->pool = NULL;
    int n_used = n_threads < ev->p ? n_threads : (int)ev->p;
    ev->n_used = 1;
    for (int t = 1; t < n_used; t++)
        if (!ev->ws[t] && !(ev->ws[t] = row_ws_create((size_t)ev->r)))
            return pk_err_set(err, PK_ENOMEM, "out of memory for %d evaluation threads", n_threads);
    if (n_used == 1)
        return PK_OK;
    row_pool *pl = calloc(1, sizeof *pl);
    if (!pl)
        return pk_err_set(err, PK_ENOMEM, "out of memory for %d evaluation threads", n_threads);
    pthread_mutex_init(&pl->mu, NULL);
    pthread_cond_init(&pl->cv, NULL);
    atomic_init(&pl->gen, 0);
    atomic_init(&pl->work, 0);
    for (long c = 0; c < POOL_MAX_CHUNKS; c++)
        atomic_init(&pl->claimed[c], 0);
    atomic_init(&pl->chunks_done, 0);
    /* two to four chunks per thread, of at least 12 strips where the cell allows: each chunk
     * costs about 1.4 extra strips (its carry and the normals below it), so more chunks add work,
     * fewer leave a descheduled thread's share for the others to wait for */
    long nc = ev->p / 12;
    nc = nc < 2 * (long)n_used ? 2 * (long)n_used : nc > 4 * (long)n_used ? 4 * (long)n_used : nc;
    pl->n_chunks = nc < ev->p ? nc : ev->p;
    atomic_init(&pl->sleepers, 0);
    atomic_init(&pl->quit, 0);
    ev->pool = pl;
    for (int t = 1; t < n_used; t++) {
        pl->arg[pl->n_started].ev = ev;
        pl->arg[pl->n_started].t = t;
        if (pthread_create(&pl->th[pl->n_started], NULL, row_worker, &pl->arg[pl->n_started]) !=
            0) {
            pool_destroy(pl);
            ev->pool = NULL;
            return pk_err_set(err, PK_ELIB, "could not start evaluation thread %d of %d", t + 1,
                              n_threads);
        }
        pl->n_started++;
    }
    ev->n_used = n_used;
    return PK_OK;
}

int pk_evaluator_threads(const pk_evaluator *ev)
{
    return ev->n_threads;
}

const char *pk_evaluator_kernel(const pk_evaluator *ev)
{
    return ev->use_rows ? "rows" : "reference";
}

/* -- set-up of the row kernel: rest lengths of each strip's bonds in column order -- */

static int rows_setup(pk_evaluator *ev)
{
    const pk_model *md = ev->model;
    const pk_mesh *mesh = md->mesh;
    long p = mesh->hnf_p, r = mesh->hnf_r;
    if (mesh->kind != PK_LATTICE_TRI || !(md->params.kappa_tilde != 0.0) || p < 1 || r < 2 ||
        mesh->n_bonds != 3 * mesh->n_nodes)
        return PK_OK; /* the reference kernel handles these */
    size_t R = (size_t)r;
    ev->rest_rows = malloc(3 * (size_t)(p + 1) * R * sizeof *ev->rest_rows);
    ev->strip_e = malloc(2 * (size_t)p * sizeof *ev->strip_e);
    ev->row_w = malloc(4 * (size_t)p * sizeof *ev->row_w);
    ev->ws[0] = row_ws_create(R);
    if (!ev->rest_rows || !ev->strip_e || !ev->row_w || !ev->ws[0])
        return PK_ENOMEM;
    /* bond 3n + o leaves node n along forward offset o = (1,0), (0,1), (-1,1) (lattice.c);
     * checked here, so that a change of numbering there falls back instead of breaking */
    for (long s = -1; s < p; s++)
        for (long j = 0; j < r; j++) {
            size_t nA = pk_mesh_node_of_site(mesh, s, j), nB = pk_mesh_node_of_site(mesh, s + 1, j);
            size_t nC = pk_mesh_node_of_site(mesh, s, j + 1);
            const pk_bond *ab = &mesh->bonds[3 * nA], *ac = &mesh->bonds[3 * nA + 1];
            const pk_bond *bc = &mesh->bonds[3 * nB + 2];
            if (ab->i != nA || ab->j != nB || ac->i != nA || ac->j != nC || bc->i != nB ||
                bc->j != nC)
                return PK_OK;
            double *ra = ev->rest_rows + 3 * (size_t)(s + 1) * R;
            ra[j] = md->rest[3 * nA];
            ra[R + (size_t)j] = md->rest[3 * nA + 1];
            ra[2 * R + (size_t)j] = md->rest[3 * nB + 2];
        }
    ev->p = p;
    ev->r = r;
    ev->use_rows = 1;
    ev->n_used = 1;
    return PK_OK;
}

static double eval_rows(pk_evaluator *ev, const double *x, double *grad, pk_energy_parts *parts)
{
    size_t nn = ev->n_nodes;
    row_job jb;
    jb.ev = ev;
    jb.x = x;
    jb.grad = grad;
    double exx = x[3 * nn], eyy = x[3 * nn + 1], exy = x[3 * nn + 2];
    jb.F[0][0] = 1.0 + exx;
    jb.F[0][1] = exy;
    jb.F[1][0] = exy;
    jb.F[1][1] = 1.0 + eyy;
    rows_run(ev, &jb);
    /* -- fixed-order sums over strips and rows -- */
    double es = 0.0, eb = 0.0, W[4] = {0, 0, 0, 0};
    for (long s = 0; s < ev->p; s++) {
        es += ev->strip_e[2 * s];
        eb += ev->strip_e[2 * s + 1];
    }
    es *= 0.5 * ev->model->params.k;
    eb *= 0.5 * ev->model->params.kappa_tilde;
    if (grad) {
        for (long s = 0; s < ev->p; s++)
            for (int c = 0; c < 4; c++)
                W[c] += ev->row_w[4 * s + c];
        grad[3 * nn] = W[0];
        grad[3 * nn + 1] = W[3];
        grad[3 * nn + 2] = W[1] + W[2];
    }
    if (parts) {
        parts->stretch = es;
        parts->bend = eb;
        parts->total = es + eb;
    }
    return es + eb;
}

/* -- evaluator -- */

pk_evaluator *pk_evaluator_create(const pk_model *m, pk_err *err)
{
    pk_evaluator *ev = calloc(1, sizeof *ev);
    if (!ev)
        goto oom;
    ev->model = m;
    ev->n_nodes = m->mesh->n_nodes;
    ev->n_faces = m->mesh->n_faces;
    ev->pos = malloc(3 * ev->n_nodes * sizeof *ev->pos);
    ev->gpos = malloc(3 * ev->n_nodes * sizeof *ev->gpos);
    ev->normal = malloc(3 * ev->n_faces * sizeof *ev->normal);
    ev->inv_c = malloc(ev->n_faces * sizeof *ev->inv_c);
    ev->gnorm = malloc(3 * ev->n_faces * sizeof *ev->gnorm);
    ev->dpos = malloc(3 * ev->n_nodes * sizeof *ev->dpos);
    ev->dnorm = malloc(3 * ev->n_faces * sizeof *ev->dnorm);
    if (!ev->pos || !ev->gpos || !ev->normal || !ev->inv_c || !ev->gnorm || !ev->dpos || !ev->dnorm)
        goto oom;
    ev->n_threads = 1;
    if (rows_setup(ev) != PK_OK)
        goto oom;
    return ev;
oom:
    pk_err_set(err, PK_ENOMEM, "out of memory creating an energy evaluator");
    pk_evaluator_destroy(ev);
    return NULL;
}

void pk_evaluator_destroy(pk_evaluator *ev)
{
    if (!ev)
        return;
    free(ev->pos);
    free(ev->gpos);
    free(ev->normal);
    free(ev->inv_c);
    free(ev->gnorm);
    free(ev->dpos);
    free(ev->dnorm);
    pool_destroy(ev->pool);
    for (int t = 0; t < ROW_MAX_THREADS; t++)
        row_ws_destroy(ev->ws[t]);
    free(ev->rest_rows);
    free(ev->strip_e);
    free(ev->row_w);
    free(ev);
}

const pk_model *pk_evaluator_model(const pk_evaluator *ev)
{
    return ev->model;
}

/* -- public entry -- */

double pk_energy_eval(pk_evaluator *ev, const double *x, double *grad, pk_energy_parts *parts)
{
    if (ev->use_rows)
        return eval_rows(ev, x, grad, parts);
    return pk_energy_eval_reference(ev, x, grad, parts);
}

/* -- precise energy differences --
 * E(x) - E(x_ref) summed term by term from differences that are formed directly: r - r_ref =
 * F (s - s_ref) + (F - F_ref) s_ref, then for a bond |d|^2 - |d_ref|^2 = dd.(2d - dd) and for a
 * face c - c_ref = de1 x e2 + e1 x de2 - de1 x de2, n - n_ref from it, and for a hinge
 * |u|^2 - |u_ref|^2 = du.(2u - du). The round-off is relative to the size of the changes, not to
 * E itself, so a minimiser comparing energies near convergence sees real decreases of 1e-20 where
 * plain sums are noisy at 1e-13. */
static inline void sub3(const double *a, const double *b, double *o)
{
    o[0] = a[0] - b[0];
    o[1] = a[1] - b[1];
    o[2] = a[2] - b[2];
}

static inline double dot3(const double *a, const double *b)
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static inline void cross3(const double *a, const double *b, double *o)
{
    o[0] = a[1] * b[2] - a[2] * b[1];
    o[1] = a[2] * b[0] - a[0] * b[2];
    o[2] = a[0] * b[1] - a[1] * b[0];
}

double pk_energy_delta(pk_evaluator *ev, const double *x, const double *x_ref,
                       pk_energy_parts *parts)
{
    const pk_model *md = ev->model;
    const pk_mesh *mesh = md->mesh;
    size_t nn = ev->n_nodes, nf = ev->n_faces, nb = mesh->n_bonds;
    double k = md->params.k, kt = md->params.kappa_tilde;
    deformation d, d0;
    make_deformation(mesh, x, nn, &d);
    make_deformation(mesh, x_ref, nn, &d0);
    double dF[2][2] = {{x[3 * nn] - x_ref[3 * nn], x[3 * nn + 2] - x_ref[3 * nn + 2]},
                       {x[3 * nn + 2] - x_ref[3 * nn + 2], x[3 * nn + 1] - x_ref[3 * nn + 1]}};
    double dshift[PK_MAX_SHIFTS][3];
    for (size_t s = 0; s < mesh->n_shifts; s++) {
        const double *v = mesh->shift_xy[s];
        dshift[s][0] = dF[0][0] * v[0] + dF[0][1] * v[1];
        dshift[s][1] = dF[1][0] * v[0] + dF[1][1] * v[1];
        dshift[s][2] = 0.0;
    }
    double *pos = ev->pos, *dpos = ev->dpos;
    positions(x, nn, &d, pos);
    for (size_t n = 0; n < nn; n++) {
        double ds0 = x[3 * n] - x_ref[3 * n], ds1 = x[3 * n + 1] - x_ref[3 * n + 1];
        double s0 = x_ref[3 * n], s1 = x_ref[3 * n + 1];
        dpos[3 * n] = d.F[0][0] * ds0 + d.F[0][1] * ds1 + dF[0][0] * s0 + dF[0][1] * s1;
        dpos[3 * n + 1] = d.F[1][0] * ds0 + d.F[1][1] * ds1 + dF[1][0] * s0 + dF[1][1] * s1;
        dpos[3 * n + 2] = x[3 * n + 2] - x_ref[3 * n + 2];
    }
    /* springs: dE_b = k/2 (L - L0)(L + L0 - 2a), L - L0 = dd.(2d - dd)/(L + L0) */
    double de_stretch = 0.0;
    for (size_t b = 0; b < nb; b++) {
        const pk_bond *bd = &mesh->bonds[b];
        double e[3], de[3], e0[3];
        edge_vec(pos, bd->i, bd->j, d.shift[bd->shift], e);
        edge_vec(dpos, bd->i, bd->j, dshift[bd->shift], de);
        sub3(e, de, e0);
        double L = sqrt(dot3(e, e)), L0 = sqrt(dot3(e0, e0));
        double w[3] = {2 * e[0] - de[0], 2 * e[1] - de[1], 2 * e[2] - de[2]};
        double dL = dot3(de, w) / (L + L0);
        de_stretch += dL * (2.0 * (L - md->rest[b]) - dL);
    }
    de_stretch *= 0.5 * k;
    /* bending */
    double de_bend = 0.0;
    if (kt != 0.0) {
        double *normal = ev->normal, *dn = ev->dnorm;
        for (size_t f = 0; f < nf; f++) {
            const pk_face *fc = &mesh->faces[f];
            double e1[3], e2[3], de1[3], de2[3], c[3], t[3], dc[3], c0[3];
            edge_vec(pos, fc->a, fc->b, d.shift[fc->shift_b], e1);
            edge_vec(pos, fc->a, fc->c, d.shift[fc->shift_c], e2);
            edge_vec(dpos, fc->a, fc->b, dshift[fc->shift_b], de1);
            edge_vec(dpos, fc->a, fc->c, dshift[fc->shift_c], de2);
            cross3(e1, e2, c);
            cross3(de1, e2, dc);
            cross3(e1, de2, t);
            dc[0] += t[0], dc[1] += t[1], dc[2] += t[2];
            cross3(de1, de2, t);
            dc[0] -= t[0], dc[1] -= t[1], dc[2] -= t[2];
            sub3(c, dc, c0);
            double cl = sqrt(dot3(c, c)), cl0 = sqrt(dot3(c0, c0));
            double w[3] = {2 * c[0] - dc[0], 2 * c[1] - dc[1], 2 * c[2] - dc[2]};
            double dcl = dot3(dc, w) / (cl + cl0); /* |c| - |c0| */
            double dinv = -dcl / (cl * cl0);       /* 1/|c| - 1/|c0| */
            for (int a = 0; a < 3; a++) {
                normal[3 * f + a] = c[a] / cl;
                dn[3 * f + a] = dc[a] / cl + c0[a] * dinv;
            }
        }
        const size_t *hf = mesh->hinge_faces;
        for (size_t h = 0; h < nb; h++) {
            size_t fa = hf[2 * h], fb = hf[2 * h + 1];
            double u[3], du[3];
            sub3(&normal[3 * fa], &normal[3 * fb], u);
            sub3(&dn[3 * fa], &dn[3 * fb], du);
            double w[3] = {2 * u[0] - du[0], 2 * u[1] - du[1], 2 * u[2] - du[2]};
            de_bend += dot3(du, w);
        }
        de_bend *= 0.5 * kt;
    }
    if (parts) {
        parts->stretch = de_stretch;
        parts->bend = de_bend;
        parts->total = de_stretch + de_bend;
    }
    return de_stretch + de_bend;
}

void pk_energy_node_split(pk_evaluator *ev, const double *x, double *e_stretch, double *e_bend)
{
    const pk_model *md = ev->model;
    const pk_mesh *mesh = md->mesh;
    size_t nn = ev->n_nodes;
    deformation d;
    make_deformation(mesh, x, nn, &d);
    positions(x, nn, &d, ev->pos);
    if (e_stretch) {
        memset(e_stretch, 0, nn * sizeof *e_stretch);
        for (size_t b = 0; b < mesh->n_bonds; b++) {
            const pk_bond *bd = &mesh->bonds[b];
            double e[3];
            edge_vec(ev->pos, bd->i, bd->j, d.shift[bd->shift], e);
            double dl = sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]) - md->rest[b];
            double eb = 0.5 * md->params.k * dl * dl;
            e_stretch[bd->i] += 0.5 * eb;
            e_stretch[bd->j] += 0.5 * eb;
        }
    }
    if (e_bend) {
        memset(e_bend, 0, nn * sizeof *e_bend);
        face_normals(mesh, &d, ev->pos, ev->normal, ev->inv_c);
        for (size_t h = 0; h < mesh->n_bonds; h++) {
            size_t f2[2] = {mesh->hinge_faces[2 * h], mesh->hinge_faces[2 * h + 1]};
            const double *na = &ev->normal[3 * f2[0]], *nb = &ev->normal[3 * f2[1]];
            double dx = na[0] - nb[0], dy = na[1] - nb[1], dz = na[2] - nb[2];
            double eh = 0.5 * md->params.kappa_tilde * (dx * dx + dy * dy + dz * dz);
            for (int s = 0; s < 2; s++) {
                const pk_face *fc = &mesh->faces[f2[s]];
                e_bend[fc->a] += eh / 6.0;
                e_bend[fc->b] += eh / 6.0;
                e_bend[fc->c] += eh / 6.0;
            }
        }
    }
}

void pk_grad_max(const pk_model *m, const double *grad, double *max_nodes, double *max_cell)
{
    size_t nn = m->mesh->n_nodes;
    double gn = 0.0, gc = 0.0;
    for (size_t i = 0; i < 3 * nn; i++) {
        double a = fabs(grad[i]);
        if (a > gn || isnan(a))
            gn = isnan(a) ? NAN : a;
        if (isnan(gn))
            break;
    }
    for (size_t i = 3 * nn; i < 3 * nn + 3; i++) {
        double a = fabs(grad[i]);
        if (a > gc || isnan(a))
            gc = a;
    }
    if (max_nodes)
        *max_nodes = gn;
    if (max_cell)
        *max_cell = gc;
}
