/* Preconditioners of the relaxation (precond.h): the flat sheet's stretching and bending Hessians
 * at the reference cell as scalar node blocks, factorised once by CHOLMOD (chol.c), and the
 * relaxer that owns one. docs/relaxation.md. */
#include "pucker/precond.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "geometry/mesh_internal.h"
#include "stability/hessian_internal.h"
#include "stability/precond_fft_internal.h"
#include "util/threads_internal.h"
#include "util/util_internal.h"

pk_precond_opts pk_precond_opts_default(void)
{
    pk_precond_opts o;
    memset(&o, 0, sizeof o);
    o.kind = PK_PRECOND_FLAT;
    o.shift = 1e-3;
    return o;
}

int pk_precond_opts_check(const pk_precond_opts *o, pk_err *err)
{
    if (!o)
        return pk_err_set(err, PK_EINVAL, "preconditioner: NULL options");
    if (o->kind != PK_PRECOND_FLAT && o->kind != PK_PRECOND_LAPLACE)
        return pk_err_set(err, PK_EINVAL, "unknown preconditioner kind %d", (int)o->kind);
    if (o->solver != PK_PRECOND_SOLVER_AUTO && o->solver != PK_PRECOND_SOLVER_CHOLMOD &&
        o->solver != PK_PRECOND_SOLVER_FFT)
        return pk_err_set(err, PK_EINVAL, "unknown preconditioner solver %d", (int)o->solver);
    if (!(o->shift > 0.0) || !isfinite(o->shift))
        return pk_err_set(err, PK_EINVAL, "preconditioner shift must be finite and > 0 (got %g)",
                          o->shift);
    return PK_OK;
}

int pk_precond_kind_parse(const char *name, pk_precond_kind *kind, pk_err *err)
{
    if (name && strcmp(name, "flat") == 0) {
        *kind = PK_PRECOND_FLAT;
        return PK_OK;
    }
    if (name && strcmp(name, "laplace") == 0) {
        *kind = PK_PRECOND_LAPLACE;
        return PK_OK;
    }
    return pk_err_set(err, PK_EINVAL, "unknown preconditioner '%s' (expected flat or laplace)",
                      name ? name : "(null)");
}

const char *pk_precond_kind_name(pk_precond_kind kind)
{
    return kind == PK_PRECOND_LAPLACE ? "laplace" : "flat";
}

int pk_precond_solver_parse(const char *name, pk_precond_solver *solver, pk_err *err)
{
    static const char *names[3] = {"auto", "cholmod", "fft"};
    for (int i = 0; i < 3; i++)
        if (name && strcmp(name, names[i]) == 0) {
            *solver = (pk_precond_solver)i;
            return PK_OK;
        }
    return pk_err_set(err, PK_EINVAL,
                      "unknown preconditioner solver '%s' (expected auto, cholmod or fft)",
                      name ? name : "(null)");
}

const char *pk_precond_solver_name(pk_precond_solver solver)
{
    return solver == PK_PRECOND_SOLVER_FFT       ? "fft"
           : solver == PK_PRECOND_SOLVER_CHOLMOD ? "cholmod"
                                                 : "auto";
}

struct pk_precond {
    const pk_model *model;
    pk_precond_opts o;
    size_t nn;
    node_graph gl; /* bonds only: the springs' Laplacian */
    node_graph gb; /* the Hessian's node graph (bonds, faces, hinge corners): bending */
    hs_chol *cl;   /* k/2 L + c I, for x and y (and z with kind laplace: kt L + c I in cz) */
    hs_chol *cz;   /* the z block */
    double C[3][3], Cinv[3][3]; /* strain block and its inverse */
    double *w;                  /* 2 nn workspace */
    long factorizations;
    /* the FFT solver (fft != NULL): node i at grid[i] of the cell's node group, the reciprocals
     * of the blocks' eigenvalues per character, and nn complex values of workspace */
    pc_fft *fft;
    long hnf[3]; /* the cell lattice's Hermite basis (p, q, r) of the node group */
    double *sz;  /* the z block's symbol by group element (NAN: no entry), when kept */
    int keep_sz; /* keep it (the small reference cell of z_symbol_small) */
    size_t *grid;
    double *inv_xy, *inv_z;
    pc_cplx *cw;
};

/* The graph of the bonds alone (the node_graph layout of hessian_internal.h). */
static int bond_graph(const pk_mesh *mesh, node_graph *g)
{
    /* the graph hs_graph_from_pairs makes of the bonds' (max, min) pairs, built in linear time:
     * a counting sort on the larger node, then each node's few lower neighbours sorted in place
     * and their repeats dropped (at R = 96 the generic sort of the 83k pairs was half the
     * preconditioner's setup) */
    size_t nb = mesh->n_bonds, n = mesh->n_nodes;
    g->n = n;
    g->lower = NULL;
    g->start = calloc(n + 1, sizeof *g->start);
    size_t *fill = malloc((n ? n : 1) * sizeof *fill);
    size_t *low = malloc((nb ? nb : 1) * sizeof *low);
    if (!g->start || !fill || !low) {
        free(fill);
        free(low);
        hs_graph_free(g);
        return PK_ENOMEM;
    }
    for (size_t b = 0; b < nb; b++) {
        size_t i = mesh->bonds[b].i, j = mesh->bonds[b].j;
        if (i != j)
            g->start[(i > j ? i : j) + 1]++;
    }
    for (size_t j = 0; j < n; j++)
        g->start[j + 1] += g->start[j];
    memcpy(fill, g->start, n * sizeof *fill);
    for (size_t b = 0; b < nb; b++) {
        size_t i = mesh->bonds[b].i, j = mesh->bonds[b].j;
        if (i != j)
            low[fill[i > j ? i : j]++] = i > j ? j : i;
    }
    /* sort each list (insertion: a node has a handful of lower neighbours), drop repeats, and
     * compact the lists in place */
    size_t nu = 0, from = 0;
    for (size_t j = 0; j < n; j++) {
        size_t to = g->start[j + 1], first = nu;
        for (size_t k = from + 1; k < to; k++) {
            size_t v = low[k], q = k;
            while (q > from && low[q - 1] > v) {
                low[q] = low[q - 1];
                q--;
            }
            low[q] = v;
        }
        for (size_t k = from; k < to; k++)
            if (nu == first || low[nu - 1] != low[k])
                low[nu++] = low[k];
        from = to;
        g->start[j + 1] = nu;
    }
    free(fill);
    g->lower = low;
    return PK_OK;
}

/* The position of entry (i, j), i <= j, in the scalar pattern of graph g (chol_internal.h: the
 * lower neighbours of column j, then its diagonal). */
static size_t entry_pos(const node_graph *g, const long *colp, size_t i, size_t j)
{
    return (size_t)colp[j] + (i == j ? graph_n_lower(g, j) : graph_rank(g, j, i));
}

/* Load w * (graph Laplacian of the bonds) + c I into c's values. */
static void load_laplacian(const pk_model *m, const node_graph *g, hs_chol *ch, double w, double c)
{
    const pk_mesh *mesh = m->mesh;
    const long *colp = hs_chol_colp(ch);
    double *val = hs_chol_values(ch);
    memset(val, 0, hs_chol_nnz(ch) * sizeof *val);
    for (size_t b = 0; b < mesh->n_bonds; b++) {
        size_t i = mesh->bonds[b].i, j = mesh->bonds[b].j;
        if (i == j)
            continue;
        size_t lo = i < j ? i : j, hi = i < j ? j : i;
        val[entry_pos(g, colp, lo, lo)] += w;
        val[entry_pos(g, colp, hi, hi)] += w;
        val[entry_pos(g, colp, lo, hi)] -= w;
    }
    for (size_t j = 0; j < g->n; j++)
        val[entry_pos(g, colp, j, j)] += c;
}

/* OpenBLAS on one thread around CHOLMOD's factorisations and solves: its threaded kernels give
 * other bits with another thread count (pfire at R = 96 took 201 evaluations with two OpenBLAS
 * threads and 228 with one), and a relaxation must not depend on it. The setting is process-wide;
 * it is restored only when it was not one already (the commands that run relaxations in parallel
 * set one thread themselves, and then nothing changes). */
static int blas_one(void)
{
    return pk_blas_threads_set(1);
}

static void blas_restore(int prev)
{
    if (prev != 1)
        pk_blas_threads_set(prev);
}

static int factor(pk_precond *p, hs_chol *ch, const char *what, pk_err *err)
{
    hs_chol_info ci;
    int bl = blas_one();
    int rc = hs_chol_factor(ch, HS_LL, 0.0, &ci, err);
    blas_restore(bl);
    if (rc != PK_OK)
        return rc;
    p->factorizations++;
    if (!ci.posdef)
        return pk_err_set(err, PK_ENUMERIC,
                          "preconditioner: the %s block is not positive definite (column %ld)",
                          what, ci.minor_dof);
    return PK_OK;
}

/* The pure lattice's strain stiffness: E = k/2 sum_b (|F d_b| - |d_b|)^2 has, at F = I, the
 * Hessian k sum_b a_b a_b^T in (e_xx, e_yy, e_xy), a_b = (dx^2, dy^2, 2 dx dy) / |d_b|. */
static int strain_block(pk_precond *p, pk_err *err)
{
    const pk_mesh *mesh = p->model->mesh;
    double k = p->model->params.k, C[3][3] = {{0}};
    for (size_t b = 0; b < mesh->n_bonds; b++) {
        const pk_bond *bd = &mesh->bonds[b];
        const double *v = mesh->shift_xy[bd->shift];
        double dx = mesh->ref_xy[2 * bd->j] - mesh->ref_xy[2 * bd->i] + v[0];
        double dy = mesh->ref_xy[2 * bd->j + 1] - mesh->ref_xy[2 * bd->i + 1] + v[1];
        double l = hypot(dx, dy);
        if (!(l > 0.0))
            continue;
        double a[3] = {dx * dx / l, dy * dy / l, 2.0 * dx * dy / l};
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++)
                C[r][c] += k * a[r] * a[c];
    }
    /* the shift as in the node blocks, per node, keeps a degenerate lattice invertible */
    for (int r = 0; r < 3; r++)
        C[r][r] += p->o.shift * k;
    memcpy(p->C, C, sizeof C);
    double det = C[0][0] * (C[1][1] * C[2][2] - C[1][2] * C[2][1]) -
                 C[0][1] * (C[1][0] * C[2][2] - C[1][2] * C[2][0]) +
                 C[0][2] * (C[1][0] * C[2][1] - C[1][1] * C[2][0]);
    if (!(det > 0.0) || !isfinite(det))
        return pk_err_set(err, PK_ENUMERIC, "preconditioner: strain block singular (det %g)", det);
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) {
            int r1 = (c + 1) % 3, r2 = (c + 2) % 3, c1 = (r + 1) % 3, c2 = (r + 2) % 3;
            p->Cinv[r][c] = (C[r1][c1] * C[r2][c2] - C[r1][c2] * C[r2][c1]) / det;
        }
    return PK_OK;
}

/* -- the FFT solver -- */

/* Entries that agree to 1e-12 of the largest are the same: the blocks' entries are sums of a few
 * O(1) terms added in an order that depends on the node, exact to ~1e-15 of the largest. */
#define FFT_SAME 1e-12

typedef struct {
    long p, q, r; /* the cell lattice's Hermite basis (p, q), (0, r) in host lattice coordinates */
    long *lat;    /* 2 nn integer host lattice coordinates of the nodes */
} node_group;

static long floor_mod(long a, long n)
{
    long m = a % n;
    return m < 0 ? m + n : m;
}

/* The grid index of the group element with host lattice coordinates (m1, m2): m1 = u + t p
 * (0 <= u < p), (m1, m2) = (u, m2 - t q) + t (p, q), and v = (m2 - t q) mod r; T_s = a1, T_f = a2,
 * so T_f^r = 1 and T_s^p = T_f^-q. */
static size_t group_index(const node_group *ng, long m1, long m2)
{
    long u = floor_mod(m1, ng->p), t = (m1 - u) / ng->p;
    long v = floor_mod(m2 - t * ng->q, ng->r);
    return (size_t)u * (size_t)ng->r + (size_t)v;
}

static int symbol_eigs(pk_precond *p, const double *s, double *inv);

/* The Fourier symbol of block ch: its entries as a function of the offset between their nodes
 * (one value per offset, the same for every node: else 0, not translation-invariant), then its
 * transform, whose real part are the eigenvalues (their reciprocals into inv). 1, 0, or PK_ENOMEM.
 */
static int block_symbol(pk_precond *p, const node_group *ng, hs_chol *ch, double *inv)
{
    size_t nn = p->nn;
    const long *colp = hs_chol_colp(ch), *ri = hs_chol_rowi(ch);
    const double *val = hs_chol_values(ch);
    double *s = malloc(nn * sizeof *s);
    size_t *cnt = calloc(nn, sizeof *cnt);
    int ok = 1;
    if (!s || !cnt) {
        free(s);
        free(cnt);
        return PK_ENOMEM;
    }
    double amax = 0.0;
    for (size_t k = 0; k < hs_chol_nnz(ch); k++)
        amax = fmax(amax, fabs(val[k]));
    double tol = FFT_SAME * amax;
    for (size_t g = 0; g < nn; g++)
        s[g] = NAN;
    size_t support = 0;
    for (size_t j = 0; j < nn && ok; j++)
        for (long k = colp[j]; k < colp[j + 1] && ok; k++) {
            size_t i = (size_t)ri[k];
            long d1 = ng->lat[2 * i] - ng->lat[2 * j], d2 = ng->lat[2 * i + 1] - ng->lat[2 * j + 1];
            size_t gs[2] = {group_index(ng, d1, d2), group_index(ng, -d1, -d2)};
            for (int t = 0; t < (i == j ? 1 : 2); t++) {
                if (isnan(s[gs[t]])) {
                    s[gs[t]] = val[k];
                    support++;
                } else if (!(fabs(s[gs[t]] - val[k]) <= tol)) {
                    ok = 0;
                }
            }
            cnt[i]++;
            if (i != j)
                cnt[j]++;
        }
    /* every node has an entry at every offset of the symbol: the matrix is the convolution */
    for (size_t j = 0; j < nn && ok; j++)
        ok = cnt[j] == support;
    free(cnt);
    if (ok && ch == p->cz && p->keep_sz) {
        p->sz = s;
        s = malloc(nn * sizeof *s);
        if (!s)
            return PK_ENOMEM;
        memcpy(s, p->sz, nn * sizeof *s);
    }
    ok = ok && symbol_eigs(p, s, inv);
    free(s);
    return ok;
}

/* The eigenvalues of the convolution by symbol s (NAN: 0) over p's node group, their reciprocals
 * into inv: 1, or 0 when they are not real and positive. */
static int symbol_eigs(pk_precond *p, const double *s, double *inv)
{
    size_t nn = p->nn;
    int ok = 1;
    pc_cplx *c = p->cw;
    for (size_t g = 0; g < nn && ok; g++) {
        c[g].re = isnan(s[g]) ? 0.0 : s[g];
        c[g].im = 0.0;
    }
    if (ok)
        pc_fft_forward(p->fft, c);
    double lmax = 0.0;
    for (size_t g = 0; g < nn && ok; g++)
        lmax = fmax(lmax, fabs(c[g].re));
    /* symmetric: real eigenvalues (to the transform's round-off, ~1e-15 lmax log N; 1e-10 leaves
     * margin), and positive (the shift) */
    for (size_t g = 0; g < nn && ok; g++) {
        ok = c[g].re > 0.0 && fabs(c[g].im) <= 1e-10 * lmax;
        inv[g] = ok ? 1.0 / c[g].re : 0.0;
    }
    return ok;
}

static pk_precond *precond_build(const pk_model *m, const pk_precond_opts *o, int keep_sz,
                                 pk_err *err);

/* The bending block's symbol taken from a small cell: on the triangular host the flat sheet's
 * bending Hessian couples nodes of one hinge (two triangles: offsets up to sqrt(3) a0), and it
 * depends on the positions alone, so on the full lattice of any cell whose nonzero lattice
 * vectors are all longer than twice that it is the convolution by the same symbol. The symbol is
 * formed (and checked to be one, entry by entry) on the hexagonal cell of R = SMALL_R and carried
 * over offset by offset: assembling the whole cell's bending Hessian costs more than the whole
 * relaxation (0.05 s at R = 48, most of it sorting the Hessian's node pairs). */
#define SMALL_R 8
static int z_symbol_small(pk_precond *p, const node_group *ng)
{
    const pk_mesh *mesh = p->model->mesh;
    pk_cell cell = pk_cell_hex(SMALL_R);
    pk_impurities none = {PK_IMP_NONE, 0, 0, 0, NULL};
    pk_params par = pk_model_params(p->model);
    pk_err e2;
    pk_model *sm = pk_model_create(PK_LATTICE_TRI, &cell, &none, &par, &e2);
    if (!sm)
        return e2.code == PK_ENOMEM ? PK_ENOMEM : 0;
    pk_precond_opts so = p->o;
    so.solver = PK_PRECOND_SOLVER_FFT;
    pk_precond *q = precond_build(sm, &so, 1, &e2);
    int rc = 0;
    double *s = malloc(p->nn * sizeof *s);
    if (!q || !q->sz || !s) {
        rc = s && (!q || q->sz) && e2.code != PK_ENOMEM ? 0 : PK_ENOMEM;
        goto done;
    }
    for (size_t g = 0; g < p->nn; g++)
        s[g] = NAN;
    /* the small cell's group element u r + v is (u, v) in host coordinates plus its cell lattice:
     * the offset is the shortest of them (unique: the symbol's offsets are shorter than half
     * the small cell's shortest vector, 8 sqrt(3) a0) */
    long sp = q->hnf[0], sq = q->hnf[1], sr = q->hnf[2];
    rc = 1;
    for (size_t g = 0; g < q->nn && rc == 1; g++) {
        if (isnan(q->sz[g]))
            continue;
        long u = (long)g / sr, v = (long)g % sr, bu = 0, bv = 0;
        double best = INFINITY;
        for (long i = -2; i <= 2; i++)
            for (long j = -2; j <= 2; j++) {
                long m1 = u + i * sp, m2 = v + i * sq + j * sr;
                double x = m1 * mesh->a1[0] + m2 * mesh->a2[0];
                double y = m1 * mesh->a1[1] + m2 * mesh->a2[1];
                double l = hypot(x, y);
                if (l < best)
                    best = l, bu = m1, bv = m2;
            }
        size_t gm = group_index(ng, bu, bv);
        if (!isnan(s[gm])) /* two offsets on one group element: the cell is too small */
            rc = 0;
        s[gm] = q->sz[g];
    }
    if (rc == 1)
        rc = symbol_eigs(p, s, p->inv_z);
done:
    free(s);
    pk_precond_destroy(q);
    pk_model_destroy(sm);
    return rc;
}

/* Whether z_symbol_small applies: the triangular host, more nodes than the small cell has (else
 * the whole assembly is as cheap), and every nonzero cell lattice vector longer than 4 a0 (twice
 * the symbol's reach sqrt(3) a0, with a margin), by the Lagrange-Gauss reduced basis. */
static int z_small_applies(const pk_model *m)
{
    const pk_mesh *mesh = m->mesh;
    if (mesh->kind != PK_LATTICE_TRI || mesh->n_nodes <= 3 * SMALL_R * SMALL_R)
        return 0;
    double b1[2] = {mesh->hnf_p * mesh->a1[0] + mesh->hnf_q * mesh->a2[0],
                    mesh->hnf_p * mesh->a1[1] + mesh->hnf_q * mesh->a2[1]};
    double b2[2] = {mesh->hnf_r * mesh->a2[0], mesh->hnf_r * mesh->a2[1]};
    for (int it = 0; it < 100; it++) {
        double n1 = b1[0] * b1[0] + b1[1] * b1[1], n2 = b2[0] * b2[0] + b2[1] * b2[1];
        if (n2 < n1) {
            double t[2] = {b1[0], b1[1]};
            b1[0] = b2[0], b1[1] = b2[1], b2[0] = t[0], b2[1] = t[1];
            continue;
        }
        double mu = round((b1[0] * b2[0] + b1[1] * b2[1]) / n1);
        if (mu == 0.0)
            break;
        b2[0] -= mu * b1[0];
        b2[1] -= mu * b1[1];
    }
    double a0 = hypot(mesh->a1[0], mesh->a1[1]);
    return hypot(b1[0], b1[1]) > 4.0 * a0;
}

/* The FFT solver for p's loaded blocks when they are translation-invariant: 1 (set up), 0 (not
 * applicable; p unchanged) or PK_ENOMEM. */
static int fft_setup(pk_precond *p)
{
    const pk_mesh *mesh = p->model->mesh;
    size_t nn = p->nn;
    node_group ng = {mesh->hnf_p, mesh->hnf_q, mesh->hnf_r, NULL};
    if (ng.p <= 0 || ng.r <= 0 || (size_t)ng.p * (size_t)ng.r != nn)
        return 0;
    double det = mesh->a1[0] * mesh->a2[1] - mesh->a1[1] * mesh->a2[0];
    if (!(fabs(det) > 0.0))
        return 0;
    int rc = PK_ENOMEM, too_big = 0;
    char *seen = calloc(nn, 1);
    ng.lat = malloc(2 * nn * sizeof *ng.lat);
    p->grid = malloc(nn * sizeof *p->grid);
    p->inv_xy = malloc(nn * sizeof *p->inv_xy);
    p->inv_z = malloc(nn * sizeof *p->inv_z);
    p->cw = malloc(nn * sizeof *p->cw);
    if (!seen || !ng.lat || !p->grid || !p->inv_xy || !p->inv_z || !p->cw)
        goto done;
    /* the nodes' host lattice coordinates: ref = m1 a1 + m2 a2, integers to 1e-9 */
    rc = 0;
    for (size_t i = 0; i < nn; i++) {
        double x = mesh->ref_xy[2 * i], y = mesh->ref_xy[2 * i + 1];
        double c1 = (x * mesh->a2[1] - y * mesh->a2[0]) / det;
        double c2 = (mesh->a1[0] * y - mesh->a1[1] * x) / det;
        double r1 = round(c1), r2 = round(c2);
        if (!(fabs(c1 - r1) < 1e-9 && fabs(c2 - r2) < 1e-9))
            goto done;
        ng.lat[2 * i] = (long)r1;
        ng.lat[2 * i + 1] = (long)r2;
        size_t g = group_index(&ng, ng.lat[2 * i], ng.lat[2 * i + 1]);
        if (seen[g]) /* two nodes on one site of the group */
            goto done;
        seen[g] = 1;
        p->grid[i] = g;
    }
    p->fft = pc_fft_create((size_t)ng.r, (size_t)ng.p, -ng.q, &too_big);
    if (!p->fft) {
        rc = too_big ? 0 : PK_ENOMEM;
        goto done;
    }
    p->hnf[0] = ng.p, p->hnf[1] = ng.q, p->hnf[2] = ng.r;
    rc = block_symbol(p, &ng, p->cl, p->inv_xy);
    if (rc == 1)
        rc = p->cz ? block_symbol(p, &ng, p->cz, p->inv_z) : z_symbol_small(p, &ng);
done:
    if (rc != 1) {
        pc_fft_destroy(p->fft);
        p->fft = NULL;
        free(p->grid);
        free(p->inv_xy);
        free(p->inv_z);
        free(p->cw);
        p->grid = NULL;
        p->inv_xy = p->inv_z = NULL;
        p->cw = NULL;
    }
    free(seen);
    free(ng.lat);
    return rc;
}

/* c (nn grid values) through the symbol inv of one block: the FFT, times inv[g] (inverse) or
 * 1 / inv[g], and back */
static void fft_filter(const pk_precond *p, pc_cplx *c, const double *inv, int inverse)
{
    pc_fft_forward(p->fft, c);
    for (size_t g = 0; g < p->nn; g++) {
        double f = inverse ? inv[g] : 1.0 / inv[g];
        c[g].re *= f;
        c[g].im *= f;
    }
    pc_fft_inverse(p->fft, c);
}

/* out = P^-1 in (inverse) or P in on the node blocks, through workspace c of nn values */
static void fft_apply(const pk_precond *p, const double *in, double *out, pc_cplx *c, int inverse)
{
    size_t nn = p->nn;
    /* x + i y through the one real symbol: the real and imaginary parts stay apart */
    for (size_t i = 0; i < nn; i++) {
        c[p->grid[i]].re = in[3 * i];
        c[p->grid[i]].im = in[3 * i + 1];
    }
    fft_filter(p, c, p->inv_xy, inverse);
    for (size_t i = 0; i < nn; i++) {
        out[3 * i] = c[p->grid[i]].re;
        out[3 * i + 1] = c[p->grid[i]].im;
    }
    for (size_t i = 0; i < nn; i++) {
        c[p->grid[i]].re = in[3 * i + 2];
        c[p->grid[i]].im = 0.0;
    }
    fft_filter(p, c, p->inv_z, inverse);
    for (size_t i = 0; i < nn; i++)
        out[3 * i + 2] = c[p->grid[i]].re;
}

pk_precond *pk_precond_create(const pk_model *m, const pk_precond_opts *o, pk_err *err)
{
    return precond_build(m, o, 0, err);
}

/* kt B into p->cz: the bending Hessian's z block at the flat reference state (as the pencil's),
 * plus c I. */
static int build_bending(pk_precond *p, double c, pk_err *err)
{
    const pk_model *m = p->model;
    pk_params par = pk_model_params(m);
    face_ws fw;
    memset(&fw, 0, sizeof fw);
    double *x = NULL;
    int rc = PK_ENOMEM;
    if (hs_graph_build(m->mesh, &p->gb) != PK_OK ||
        hs_face_ws_alloc(&fw, m->mesh->n_faces) != PK_OK)
        goto oom;
    if (!(p->cz = hs_chol_create(&p->gb, 0, err))) {
        rc = err ? err->code : PK_ENOMEM;
        goto done;
    }
    if (!(x = malloc(pk_model_n_dof(m) * sizeof *x)))
        goto oom;
    pk_model_reference_state(m, x);
    sink s;
    memset(&s, 0, sizeof s);
    s.g = &p->gb;
    s.colp = hs_chol_colp(p->cz);
    s.zz = 1;
    s.val = hs_chol_values(p->cz);
    memset(s.val, 0, hs_chol_nnz(p->cz) * sizeof *s.val);
    hs_assemble_terms(m, x, 0.0, par.kappa_tilde, &fw, &s);
    for (size_t j = 0; j < p->nn; j++)
        s.val[entry_pos(&p->gb, s.colp, j, j)] += c;
    rc = PK_OK;
    for (size_t i = 0; i < hs_chol_nnz(p->cz); i++)
        if (!isfinite(s.val[i])) {
            rc = pk_err_set(err, PK_ENUMERIC, "preconditioner: non-finite bending entries");
            break;
        }
    goto done;
oom:
    rc = pk_err_set(err, PK_ENOMEM, "out of memory creating the preconditioner");
done:
    hs_face_ws_free(&fw);
    free(x);
    return rc;
}

static pk_precond *precond_build(const pk_model *m, const pk_precond_opts *o, int keep_sz,
                                 pk_err *err)
{
    if (!m) {
        pk_err_set(err, PK_EINVAL, "preconditioner: NULL model");
        return NULL;
    }
    pk_precond_opts def = pk_precond_opts_default();
    if (!o)
        o = &def;
    if (pk_precond_opts_check(o, err) != PK_OK)
        return NULL;
    pk_precond *p = calloc(1, sizeof *p);
    if (!p)
        goto oom;
    p->model = m;
    p->o = *o;
    p->keep_sz = keep_sz;
    p->nn = pk_model_n_nodes(m);
    pk_params par = pk_model_params(m);
    double c = o->shift * par.k;
    if (!(p->w = malloc(2 * p->nn * sizeof *p->w)) || bond_graph(m->mesh, &p->gl) != PK_OK)
        goto oom;
    if (!(p->cl = hs_chol_create(&p->gl, 0, err)))
        goto fail;
    load_laplacian(m, &p->gl, p->cl, 0.5 * par.k, c);
    if (o->kind == PK_PRECOND_LAPLACE) {
        if (!(p->cz = hs_chol_create(&p->gl, 0, err)))
            goto fail;
        load_laplacian(m, &p->gl, p->cz, par.kappa_tilde, c);
    } else if (o->solver == PK_PRECOND_SOLVER_CHOLMOD || !z_small_applies(m)) {
        if (build_bending(p, c, err) != PK_OK)
            goto fail;
    }
    if (o->solver != PK_PRECOND_SOLVER_CHOLMOD) {
        int f = fft_setup(p);
        if (f == 0 && !p->cz) { /* the small cell's symbol did not carry over: the whole cell */
            if (build_bending(p, c, err) != PK_OK)
                goto fail;
            f = fft_setup(p);
        }
        if (f == PK_ENOMEM)
            goto oom;
        if (f == 0 && o->solver == PK_PRECOND_SOLVER_FFT) {
            pk_err_set(err, PK_EINVAL,
                       "preconditioner solver fft: the blocks of this mesh are not invariant "
                       "under the lattice translations of its cell (use cholmod or auto)");
            goto fail;
        }
    }
    if (!p->fft && !p->cz && build_bending(p, c, err) != PK_OK)
        goto fail;
    if (!p->fft && (factor(p, p->cl, "in-plane", err) != PK_OK ||
                    factor(p, p->cz, "out-of-plane", err) != PK_OK))
        goto fail;
    if (strain_block(p, err) != PK_OK)
        goto fail;
    return p;
oom:
    pk_err_set(err, PK_ENOMEM, "out of memory creating the preconditioner");
fail:
    pk_precond_destroy(p);
    return NULL;
}

void pk_precond_destroy(pk_precond *p)
{
    if (!p)
        return;
    hs_chol_destroy(p->cl);
    hs_chol_destroy(p->cz);
    hs_graph_free(&p->gl);
    hs_graph_free(&p->gb);
    free(p->w);
    pc_fft_destroy(p->fft);
    free(p->grid);
    free(p->inv_xy);
    free(p->inv_z);
    free(p->cw);
    free(p->sz);
    free(p);
}

int pk_precond_solve(pk_precond *p, const double *in, double *out, pk_err *err)
{
    size_t nn = p->nn;
    if (p->fft) {
        fft_apply(p, in, out, p->cw, 1);
        const double *gc = in + 3 * nn;
        for (int r = 0; r < 3; r++)
            out[3 * nn + r] = p->Cinv[r][0] * gc[0] + p->Cinv[r][1] * gc[1] + p->Cinv[r][2] * gc[2];
        return PK_OK;
    }
    double *w = p->w;
    const double *sol;
    /* x and y: two columns through the one Laplacian factor */
    for (size_t i = 0; i < nn; i++) {
        w[i] = in[3 * i];
        w[nn + i] = in[3 * i + 1];
    }
    int bl = blas_one();
    int rc = hs_chol_solve_cols(p->cl, HS_LL, w, 2, &sol, err);
    if (rc != PK_OK) {
        blas_restore(bl);
        return rc;
    }
    for (size_t i = 0; i < nn; i++) {
        out[3 * i] = sol[i];
        out[3 * i + 1] = sol[nn + i];
    }
    for (size_t i = 0; i < nn; i++)
        w[i] = in[3 * i + 2];
    rc = hs_chol_solve_cols(p->cz, HS_LL, w, 1, &sol, err);
    blas_restore(bl);
    if (rc != PK_OK)
        return rc;
    for (size_t i = 0; i < nn; i++)
        out[3 * i + 2] = sol[i];
    const double *gc = in + 3 * nn;
    for (int r = 0; r < 3; r++)
        out[3 * nn + r] = p->Cinv[r][0] * gc[0] + p->Cinv[r][1] * gc[1] + p->Cinv[r][2] * gc[2];
    return PK_OK;
}

/* y_a = A x_a for one scalar block (upper-triangular CSC, symmetric) on component a */
static void mult_block(hs_chol *ch, const double *in, double *out, int a)
{
    size_t n = hs_chol_n(ch);
    const long *colp = hs_chol_colp(ch), *ri = hs_chol_rowi(ch);
    const double *val = hs_chol_values(ch);
    for (size_t j = 0; j < n; j++)
        out[3 * j + a] = 0.0;
    for (size_t j = 0; j < n; j++)
        for (long k = colp[j]; k < colp[j + 1]; k++) {
            size_t i = (size_t)ri[k];
            out[3 * i + a] += val[k] * in[3 * j + a];
            if (i != j)
                out[3 * j + a] += val[k] * in[3 * i + a];
        }
}

void pk_precond_mult(const pk_precond *p, const double *in, double *out)
{
    size_t nn = p->nn;
    if (p->fft) { /* the matrix the transforms diagonalise (the z block may not be assembled) */
        pc_cplx *c = malloc(nn * sizeof *c);
        if (!c) {
            for (size_t i = 0; i < 3 * nn; i++)
                out[i] = NAN;
        } else {
            fft_apply(p, in, out, c, 0);
            free(c);
        }
    } else {
        for (int a = 0; a < 3; a++)
            mult_block(a < 2 ? p->cl : p->cz, in, out, a);
    }
    const double *xc = in + 3 * nn;
    for (int r = 0; r < 3; r++)
        out[3 * nn + r] = p->C[r][0] * xc[0] + p->C[r][1] * xc[1] + p->C[r][2] * xc[2];
}

long pk_precond_factorizations(const pk_precond *p)
{
    return p->factorizations;
}

size_t pk_precond_factor_nnz(const pk_precond *p)
{
    return p->fft ? 0 : hs_chol_factor_nnz(p->cl) + hs_chol_factor_nnz(p->cz);
}

pk_precond_solver pk_precond_solver_used(const pk_precond *p)
{
    return p->fft ? PK_PRECOND_SOLVER_FFT : PK_PRECOND_SOLVER_CHOLMOD;
}

/* -- the relaxer that owns one -- */

static int pc_solve(void *ctx, const double *in, double *out, pk_err *err)
{
    return pk_precond_solve(ctx, in, out, err);
}

static void pc_destroy(void *ctx)
{
    pk_precond_destroy(ctx);
}

pk_relaxer *pk_precond_relaxer_create(const pk_model *m, const pk_relax_opts *ro,
                                      const pk_precond_opts *po, pk_err *err)
{
    pk_relaxer *r = pk_relaxer_create(m, ro, err);
    if (!r || (ro->method != PK_METHOD_PLBFGS && ro->method != PK_METHOD_PFIRE))
        return r;
    pk_precond *p = pk_precond_create(m, po, err);
    if (!p) {
        pk_relaxer_destroy(r);
        return NULL;
    }
    pk_precond_ops pc = {pc_solve, pc_destroy, p};
    if (pk_relaxer_set_precond(r, &pc, err) != PK_OK) {
        pk_precond_destroy(p);
        pk_relaxer_destroy(r);
        return NULL;
    }
    return r;
}

int pk_relax_precond(const pk_model *m, double *x, const pk_relax_opts *ro,
                     const pk_precond_opts *po, pk_relax_result *res, pk_err *err)
{
    double t0 = pk_clock_seconds();
    pk_err e2;
    pk_err *ep = err ? err : &e2;
    pk_relaxer *r = pk_precond_relaxer_create(m, ro, po, ep);
    if (!r)
        return ep->code;
    int rc = pk_relaxer_run(r, x, res, err);
    pk_relaxer_destroy(r);
    res->seconds = pk_clock_seconds() - t0;
    return rc;
}
