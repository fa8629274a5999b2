/* The row kernel of the energy, paper Eq. (discen), on the triangular host: the lattice walked row
 * by row as contiguous vector loops, optionally on the evaluator's threads (threadpool.c). It is
 * pk_energy_eval's default where it applies and is checked against the reference kernel
 * (energy_ref.c) by tests/test_energy_rows.c. Built with -fopenmp-simd -fno-math-errno (Makefile).
 */
#include "mechanics/energy_internal.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

/* The row loops are compiled for plain x86-64 (SSE2) and again for AVX2 and AVX-512, chosen at
 * load time. Floating-point contraction is off in ISO C mode and no reassociation is allowed, so
 * every version gives the same bits. */
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && __GNUC__ >= 12
#define ROW_CLONES __attribute__((target_clones("default", "arch=x86-64-v3", "arch=x86-64-v4")))
#else
#define ROW_CLONES
#endif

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

/* Small vector algebra of the row loops (inlined: each loop stays one vector loop; the operations
 * and their order are those written out component by component). */
typedef struct {
    double x, y, z;
} v3;

static inline v3 v3_cross(v3 a, v3 b)
{
    return (v3){a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

static inline double v3_dot(v3 a, v3 b)
{
    return a.x * b.x + a.y * b.y + a.z * b.z;
}

/* The bending energy of a column's three hinges, sum of |n_a - n_b|^2 over their differences. */
static inline double hinge_sum(v3 h1, v3 h2, v3 h3)
{
    return v3_dot(h1, h1) + v3_dot(h2, h2) + v3_dot(h3, h3);
}

/* dE/de1 and dE/de2 of a face with sides e1, e2 (normal c = e1 x e2, unit normal n, ic = 1/|c|)
 * from g = dE/dn: dE/dc = gc = (g - (n.g) n) ic, dE/de1 = e2 x gc, dE/de2 = gc x e1. */
static inline void face_side_grads(v3 n, double ic, v3 g, v3 e1, v3 e2, v3 *d1, v3 *d2)
{
    double ng = v3_dot(n, g);
    v3 gc = {(g.x - ng * n.x) * ic, (g.y - ng * n.y) * ic, (g.z - ng * n.z) * ic};
    *d1 = v3_cross(e2, gc);
    *d2 = v3_cross(gc, e1);
}

struct row_ws {
    double *mem;
    soa3 pos[3];          /* ring of site rows */
    strip_normals nrm[3]; /* ring of strips */
    soa3 cA, cB, cC, cD;  /* per-column gradient contributions of one strip to its corners */
    soa3 carry;           /* top contribution of the previous strip to the current row, r + 1 */
    double *es, *eb;      /* per-column energies of one strip */
    double *vir[4];       /* per-column virial V_xx, V_xy, V_yx, V_yy of one strip */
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

void pk_energy_row_ws_destroy(row_ws *w)
{
    if (!w)
        return;
    free(w->mem);
    free(w);
}

row_ws *pk_energy_row_ws_create(size_t r)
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

/* -- accurate edges --
 * Each edge is formed as (P_to - P_from) + F c, where P = F u is the Cartesian displacement of a
 * site from a reference position R that is exact in binary (R(i, j) = i a1' + j a2', a' the host
 * vectors rounded to 26 bits, so that i a1' + j a2' and its differences are exact for the cell
 * sizes used) and c = R_to - R_from is one of three exact lattice vectors a1', a2', a2' - a1'. The
 * displacements are small (~0.1-1), so an edge carries a rounding error ~1e-16 of its own length;
 * edges formed as differences of Cartesian positions (up to the cell size L from the origin)
 * carried ~1e-16 L each, which made the strain gradient's virial sums off by up to 4e-12
 * (issue 17). In real arithmetic both forms are the same edge, F (x_to + image - x_from). */

typedef struct {
    double ab[2], ac[2], bc[2]; /* F a1', F a2', F (a2' - a1'): edges AB, AC (and BD), BC */
} edge_ref;

/* v rounded to 26 significant bits (exact products with integers below 2^27). */
static double round26(double v)
{
    if (v == 0.0)
        return 0.0;
    int ex;
    frexp(v, &ex);
    double u = ldexp(1.0, ex - 26);
    return nearbyint(v / u) * u;
}

/* The reference host vectors a1', a2'. */
static void ref_vectors(const pk_mesh *mesh, double a1[2], double a2[2])
{
    for (int c = 0; c < 2; c++) {
        a1[c] = round26(mesh->a1[c]);
        a2[c] = round26(mesh->a2[c]);
    }
}

static void make_edge_ref(const pk_mesh *mesh, const double F[2][2], edge_ref *q)
{
    double a1[2], a2[2];
    ref_vectors(mesh, a1, a2);
    double d[2] = {a2[0] - a1[0], a2[1] - a1[1]}; /* exact */
    for (int c = 0; c < 2; c++) {
        q->ab[c] = F[c][0] * a1[0] + F[c][1] * a1[1];
        q->ac[c] = F[c][0] * a2[0] + F[c][1] * a2[1];
        q->bc[c] = F[c][0] * d[0] + F[c][1] * d[1];
    }
}

/* Displacements P = F u of site row k (any integer), columns 0..r, images included: site (k, j) is
 * node n = (i, start) = (k - m p, j - m q - c1 r) plus the image v = m B1 + c1 B2, for the m and
 * c1 that reduce it, and u = x_n + v - R(k, j) = (x_n - R(i, start)) + (v - (R(k, j) - R(i,
 * start))): both brackets are differences of nearby numbers, exact or nearly so. */
ROW_CLONES static void site_row(const pk_mesh *mesh, const double *restrict x, const double F[2][2],
                                long k, soa3 out)
{
    long p = mesh->hnf_p, q = mesh->hnf_q, r = mesh->hnf_r;
    long m = floor_div_l(k, p), i = k - m * p;
    double f00 = F[0][0], f01 = F[0][1], f10 = F[1][0], f11 = F[1][1];
    double a1[2], a2[2];
    ref_vectors(mesh, a1, a2);
    double *restrict ox = out.x, *restrict oy = out.y, *restrict oz = out.z;
    long j = 0;
    while (j <= r) {
        long jj = j - m * q, c1 = floor_div_l(jj, r), start = jj - c1 * r;
        long len = r - start < r + 1 - j ? r - start : r + 1 - j;
        double v[2];
        image_vector(mesh, m, c1, v);
        /* R(k, j) - R(i, start) = (k - i) a1' + (j - start) a2', exact */
        double di = (double)(k - i), dj = (double)(j - start);
        double dvx = v[0] - (di * a1[0] + dj * a2[0]), dvy = v[1] - (di * a1[1] + dj * a2[1]);
        double rx0 = (double)i * a1[0] + (double)start * a2[0];
        double ry0 = (double)i * a1[1] + (double)start * a2[1];
        const double *restrict xs = x + 3 * (size_t)(i * r + start);
        double *restrict px = ox + j, *restrict py = oy + j, *restrict pz = oz + j;
        double a2x = a2[0], a2y = a2[1];
#pragma omp simd
        for (long t = 0; t < len; t++) {
            double rx = rx0 + (double)t * a2x, ry = ry0 + (double)t * a2y; /* R(i, start + t) */
            double ux = (xs[3 * t] - rx) + dvx, uy = (xs[3 * t + 1] - ry) + dvy;
            px[t] = f00 * ux + f01 * uy;
            py[t] = f10 * ux + f11 * uy;
            pz[t] = xs[3 * t + 2];
        }
        j += len;
    }
}

/* The locals of every strip loop: the in-plane periodic offsets of the sides AB, AC, BC (q) and
 * the coordinates of the strip's bottom (a, site row P0) and top (b, site row P1) rows. */
#define STRIP_ROWS(q, P0, P1)                                                                      \
    const double qabx = (q)->ab[0], qaby = (q)->ab[1], qacx = (q)->ac[0], qacy = (q)->ac[1];       \
    const double qbcx = (q)->bc[0], qbcy = (q)->bc[1];                                             \
    const double *restrict ax = (P0)->x, *restrict ay = (P0)->y, *restrict az = (P0)->z;           \
    const double *restrict bx = (P1)->x, *restrict by = (P1)->y, *restrict bz = (P1)->z

/* Normals of the faces L and U of the strip between site rows P0 (bottom) and P1 (top). */
ROW_CLONES static void strip_face_normals(size_t r, const edge_ref *q, const soa3 *P0,
                                          const soa3 *P1, strip_normals *N)
{
    STRIP_ROWS(q, P0, P1);
    double *restrict lx = N->nL.x, *restrict ly = N->nL.y, *restrict lz = N->nL.z;
    double *restrict ux = N->nU.x, *restrict uy = N->nU.y, *restrict uz = N->nU.z;
    double *restrict il = N->icL, *restrict iu = N->icU;
#pragma omp simd
    for (size_t j = 0; j < r; j++) {
        /* L = (A, B, C): e1 = B - A, e2 = C - A */
        v3 e1 = {(bx[j] - ax[j]) + qabx, (by[j] - ay[j]) + qaby, bz[j] - az[j]};
        v3 e2 = {(ax[j + 1] - ax[j]) + qacx, (ay[j + 1] - ay[j]) + qacy, az[j + 1] - az[j]};
        v3 c = v3_cross(e1, e2);
        double ic = 1.0 / sqrt(v3_dot(c, c));
        il[j] = ic;
        lx[j] = c.x * ic, ly[j] = c.y * ic, lz[j] = c.z * ic;
        /* U = (B, D, C): e1 = D - B, e2 = C - B */
        v3 f1 = {(bx[j + 1] - bx[j]) + qacx, (by[j + 1] - by[j]) + qacy, bz[j + 1] - bz[j]};
        v3 f2 = {(ax[j + 1] - bx[j]) + qbcx, (ay[j + 1] - by[j]) + qbcy, az[j + 1] - bz[j]};
        v3 d = v3_cross(f1, f2);
        double id = 1.0 / sqrt(v3_dot(d, d));
        iu[j] = id;
        ux[j] = d.x * id, uy[j] = d.y * id, uz[j] = d.z * id;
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
ROW_CLONES static void strip_energy(size_t r, const edge_ref *q, const soa3 *P0, const soa3 *P1,
                                    const strip_normals *Np, const strip_normals *Nc,
                                    const double *restrict rAB, const double *restrict rAC,
                                    const double *restrict rBC, row_ws *w)
{
    STRIP_ROWS(q, P0, P1);
    const double *restrict lx = Nc->nL.x, *restrict ly = Nc->nL.y, *restrict lz = Nc->nL.z;
    const double *restrict ux = Nc->nU.x, *restrict uy = Nc->nU.y, *restrict uz = Nc->nU.z;
    const double *restrict px = Np->nU.x, *restrict py = Np->nU.y, *restrict pz = Np->nU.z;
    double *restrict es = w->es, *restrict eb = w->eb;
#pragma omp simd
    for (size_t j = 0; j < r; j++) {
        v3 e1 = {(bx[j] - ax[j]) + qabx, (by[j] - ay[j]) + qaby, bz[j] - az[j]};
        v3 e2 = {(ax[j + 1] - ax[j]) + qacx, (ay[j + 1] - ay[j]) + qacy, az[j + 1] - az[j]};
        v3 f2 = {(ax[j + 1] - bx[j]) + qbcx, (ay[j + 1] - by[j]) + qbcy, az[j + 1] - bz[j]};
        double d1 = sqrt(v3_dot(e1, e1)) - rAB[j];
        double d2 = sqrt(v3_dot(e2, e2)) - rAC[j];
        double d3 = sqrt(v3_dot(f2, f2)) - rBC[j];
        es[j] = d1 * d1 + d2 * d2 + d3 * d3;
        v3 h1 = {lx[j] - ux[j], ly[j] - uy[j], lz[j] - uz[j]};
        v3 h2 = {lx[j + 1] - ux[j], ly[j + 1] - uy[j], lz[j + 1] - uz[j]};
        v3 h3 = {lx[j] - px[j], ly[j] - py[j], lz[j] - pz[j]};
        eb[j] = hinge_sum(h1, h2, h3);
    }
}

/* Energy terms and gradient contributions of strip s: as strip_energy, and cA..cD receive
 * dE/dr of the corners A, B, C, D of each column (C and D of column j are A and B of column
 * j + 1). Np, Nc, Nn: normals of strips s - 1, s, s + 1. */
ROW_CLONES static void strip_full(size_t r, double k, double kt, const edge_ref *q, const soa3 *P0,
                                  const soa3 *P1, const strip_normals *Np, const strip_normals *Nc,
                                  const strip_normals *Nn, const double *restrict rAB,
                                  const double *restrict rAC, const double *restrict rBC, row_ws *w)
{
    STRIP_ROWS(q, P0, P1);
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
    double *restrict vxx = w->vir[0], *restrict vxy = w->vir[1], *restrict vyx = w->vir[2],
                     *restrict vyy = w->vir[3];
#pragma omp simd
    for (size_t j = 0; j < r; j++) {
        /* -- hinges: BC (L, U), CD (L of column j + 1, U), AC (L, U of strip s - 1); the
         * hinge across AB is the CD hinge of column j - 1, needed here for dE/dn_L -- */
        v3 h1 = {lx[j] - ux[j], ly[j] - uy[j], lz[j] - uz[j]};
        v3 h2 = {lx[j + 1] - ux[j], ly[j + 1] - uy[j], lz[j + 1] - uz[j]};
        v3 h3 = {lx[j] - px[j], ly[j] - py[j], lz[j] - pz[j]};
        v3 h0 = {lx[j] - (ux - 1)[j], ly[j] - (uy - 1)[j], lz[j] - (uz - 1)[j]};
        v3 h4 = {qx[j] - ux[j], qy[j] - uy[j], qz[j] - uz[j]}; /* BD (strip s+1) */
        eb[j] = hinge_sum(h1, h2, h3);
        /* dE/dn = kt (n - n_other) summed over each face's three hinges */
        v3 gL = {kt * ((h1.x + h0.x) + h3.x), kt * ((h1.y + h0.y) + h3.y),
                 kt * ((h1.z + h0.z) + h3.z)};
        v3 gU = {-kt * ((h1.x + h2.x) + h4.x), -kt * ((h1.y + h2.y) + h4.y),
                 -kt * ((h1.z + h2.z) + h4.z)};
        /* -- face L = (A, B, C): g1 = dE/d(AB), g2 = dE/d(AC) -- */
        v3 e1 = {(bx[j] - ax[j]) + qabx, (by[j] - ay[j]) + qaby, bz[j] - az[j]}; /* AB */
        v3 e2 = {(ax[j + 1] - ax[j]) + qacx, (ay[j + 1] - ay[j]) + qacy,
                 az[j + 1] - az[j]}; /* AC */
        v3 g1, g2;
        face_side_grads((v3){lx[j], ly[j], lz[j]}, il[j], gL, e1, e2, &g1, &g2);
        /* -- face U = (B, D, C): k1 = dE/d(BD), k2 = dE/d(BC) -- */
        v3 f1 = {(bx[j + 1] - bx[j]) + qacx, (by[j + 1] - by[j]) + qacy,
                 bz[j + 1] - bz[j]}; /* BD */
        v3 f2 = {(ax[j + 1] - bx[j]) + qbcx, (ay[j + 1] - by[j]) + qbcy,
                 az[j + 1] - bz[j]}; /* BC */
        v3 k1, k2;
        face_side_grads((v3){ux[j], uy[j], uz[j]}, iu[j], gU, f1, f2, &k1, &k2);
        /* -- springs AB, AC, BC: dE/d(edge) = k (L - a)/L edge -- */
        double l1 = sqrt(e1.x * e1.x + e1.y * e1.y + e1.z * e1.z), d1 = l1 - rAB[j];
        double l2 = sqrt(e2.x * e2.x + e2.y * e2.y + e2.z * e2.z), d2 = l2 - rAC[j];
        double l3 = sqrt(f2.x * f2.x + f2.y * f2.y + f2.z * f2.z), d3 = l3 - rBC[j];
        es[j] = d1 * d1 + d2 * d2 + d3 * d3;
        double s1 = k * d1 / l1, s2 = k * d2 / l2, s3 = k * d3 / l3;
        double b1x = s1 * e1.x, b1y = s1 * e1.y, b1z = s1 * e1.z;
        double b2x = s2 * e2.x, b2y = s2 * e2.y, b2z = s2 * e2.z;
        double b3x = s3 * f2.x, b3y = s3 * f2.y, b3z = s3 * f2.z;
        /* -- to the corners -- */
        Ax[j] = -((g1.x + g2.x) + (b1x + b2x));
        Ay[j] = -((g1.y + g2.y) + (b1y + b2y));
        Az[j] = -((g1.z + g2.z) + (b1z + b2z));
        Bx[j] = (g1.x + b1x) - ((k1.x + k2.x) + b3x);
        By[j] = (g1.y + b1y) - ((k1.y + k2.y) + b3y);
        Bz[j] = (g1.z + b1z) - ((k1.z + k2.z) + b3z);
        Cx[j] = (g2.x + k2.x) + (b2x + b3x);
        Cy[j] = (g2.y + k2.y) + (b2y + b3y);
        Cz[j] = (g2.z + k2.z) + (b2z + b3z);
        Dx[j] = k1.x, Dy[j] = k1.y, Dz[j] = k1.z;
        /* -- the strip's virial sum over its edges of (dE/de) e^T (in-plane part): AB, AC, BC
         * carry springs and face sides, BD only a side of U (energy_ref.c says why this form) */
        double p1x = b1x + g1.x, p1y = b1y + g1.y, p2x = b2x + g2.x, p2y = b2y + g2.y;
        double p3x = b3x + k2.x, p3y = b3y + k2.y;
        vxx[j] = ((p1x * e1.x + p2x * e2.x) + p3x * f2.x) + k1.x * f1.x;
        vxy[j] = ((p1x * e1.y + p2x * e2.y) + p3x * f2.y) + k1.x * f1.y;
        vyx[j] = ((p1y * e1.x + p2y * e2.x) + p3y * f2.x) + k1.y * f1.x;
        vyy[j] = ((p1y * e1.y + p2y * e2.y) + p3y * f2.y) + k1.y * f1.y;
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
    edge_ref q;
} row_job;

/* Row s of the gradient: dE/dr = carry + bottom contribution of strip s (corners A of column j,
 * C of column j - 1, ghost column folded onto column 0), then dE/ds = F^T dE/dr into grad; the
 * carry then becomes strip s's top contribution (as strip_carry). */
ROW_CLONES static void finish_row(const pk_evaluator *ev, const row_job *jb, long s, row_ws *w)
{
    size_t r = (size_t)ev->r;
    const double *restrict Ax = w->cA.x, *restrict Ay = w->cA.y, *restrict Az = w->cA.z;
    const double *restrict Bx = w->cB.x, *restrict By = w->cB.y, *restrict Bz = w->cB.z;
    const double *restrict Cx = w->cC.x, *restrict Cy = w->cC.y, *restrict Cz = w->cC.z;
    const double *restrict Dx = w->cD.x, *restrict Dy = w->cD.y, *restrict Dz = w->cD.z;
    double *restrict tx = w->carry.x, *restrict ty = w->carry.y, *restrict tz = w->carry.z;
    double hx = tx[r] + Cx[r - 1], hy = ty[r] + Cy[r - 1], hz = tz[r] + Cz[r - 1]; /* ghost */
    double g0x = (tx[0] + Ax[0]) + hx, g0y = (ty[0] + Ay[0]) + hy, g0z = (tz[0] + Az[0]) + hz;
    double *restrict gr = jb->grad + 3 * (size_t)s * r;
    double f00 = jb->F[0][0], f01 = jb->F[0][1], f10 = jb->F[1][0], f11 = jb->F[1][1];
    /* one pass: the row's gradient (dE/ds = F^T dE/dr into grad) and the carry of strip s into
     * row s + 1, which replaces the old carry column by column */
#pragma omp simd
    for (size_t j = 1; j < r; j++) {
        double a = tx[j] + (Ax[j] + (Cx - 1)[j]);
        double b = ty[j] + (Ay[j] + (Cy - 1)[j]);
        double c = tz[j] + (Az[j] + (Cz - 1)[j]);
        gr[3 * j] = f00 * a + f10 * b;
        gr[3 * j + 1] = f01 * a + f11 * b;
        gr[3 * j + 2] = c;
        tx[j] = Bx[j] + (Dx - 1)[j];
        ty[j] = By[j] + (Dy - 1)[j];
        tz[j] = Bz[j] + (Dz - 1)[j];
    }
    gr[0] = f00 * g0x + f10 * g0y;
    gr[1] = f01 * g0x + f11 * g0y;
    gr[2] = g0z;
    tx[0] = Bx[0], ty[0] = By[0], tz[0] = Bz[0];
    tx[r] = Dx[r - 1], ty[r] = Dy[r - 1], tz[r] = Dz[r - 1];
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
    strip_face_normals(r, &jb->q, POS(first), POS(first + 1), NRM(first));
    for (long row = first + 2; row <= s0 + 1; row++) {
        site_row(mesh, jb->x, jb->F, row, *POS(row));
        strip_face_normals(r, &jb->q, POS(row - 1), POS(row), NRM(row - 1));
    }
    if (want_grad) {
        const double *ra = strip_rest(ev, s0 - 1);
        strip_full(r, k, kt, &jb->q, POS(s0 - 1), POS(s0), NRM(s0 - 2), NRM(s0 - 1), NRM(s0), ra,
                   ra + r, ra + 2 * r, w);
        strip_carry(r, w);
    }
    /* -- the strips: next row and normals first, then strip s and row s -- */
    for (long s = s0; s < s1; s++) {
        if (want_grad || s + 1 < s1) {
            site_row(mesh, jb->x, jb->F, s + 2, *POS(s + 2));
            strip_face_normals(r, &jb->q, POS(s + 1), POS(s + 2), NRM(s + 1));
        }
        const double *ra = strip_rest(ev, s);
        if (want_grad) {
            strip_full(r, k, kt, &jb->q, POS(s), POS(s + 1), NRM(s - 1), NRM(s), NRM(s + 1), ra,
                       ra + r, ra + 2 * r, w);
            for (int c = 0; c < 4; c++)
                ev->row_w[4 * (size_t)s + c] = sum_fixed(w->vir[c], r);
            finish_row(ev, jb, s, w); /* and the next carry */
        } else {
            strip_energy(r, &jb->q, POS(s), POS(s + 1), NRM(s - 1), NRM(s), ra, ra + r, ra + 2 * r,
                         w);
        }
        ev->strip_e[2 * (size_t)s] = sum_fixed(w->es, r);
        ev->strip_e[2 * (size_t)s + 1] = sum_fixed(w->eb, r);
    }
#undef POS
#undef NRM
}

static void rows_task(void *ctx, long s0, long s1, int thread)
{
    const row_job *jb = ctx;
    rows_chunk(jb->ev, jb, jb->ev->rws[thread], s0, s1);
}

/* Run every strip of job: on the caller alone, or shared with the pool's workers. */
static void rows_run(pk_evaluator *ev, row_job *jb)
{
    if (!ev->pool || ev->n_used == 1) {
        rows_chunk(ev, jb, ev->rws[0], 0, ev->p);
        return;
    }
    pk_pool_run(ev->pool, rows_task, jb);
}

/* -- set-up of the row kernel: rest lengths of each strip's bonds in column order -- */

int pk_energy_rows_setup(pk_evaluator *ev)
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
    ev->rws[0] = pk_energy_row_ws_create(R);
    if (!ev->rest_rows || !ev->strip_e || !ev->row_w || !ev->rws[0])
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

double pk_energy_rows_eval(pk_evaluator *ev, const double *x, double *grad, pk_energy_parts *parts)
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
    make_edge_ref(ev->model->mesh, jb.F, &jb.q);
    rows_run(ev, &jb);
    /* -- fixed-order sums over strips and rows -- */
    double es = 0.0, eb = 0.0, V[2][2] = {{0, 0}, {0, 0}};
    for (long s = 0; s < ev->p; s++) {
        es += ev->strip_e[2 * s];
        eb += ev->strip_e[2 * s + 1];
    }
    es *= 0.5 * ev->model->params.k;
    eb *= 0.5 * ev->model->params.kappa_tilde;
    if (grad) {
        for (long s = 0; s < ev->p; s++)
            for (int c = 0; c < 4; c++)
                V[c / 2][c % 2] += ev->row_w[4 * s + c];
        pk_energy_strain_gradient(jb.F, V, grad + 3 * nn);
    }
    if (parts) {
        parts->stretch = es;
        parts->bend = eb;
        parts->total = es + eb;
    }
    return es + eb;
}
