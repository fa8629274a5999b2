/* Exact Hessian of the energy of Eq. (discen) in the variables of model.h, assembled sparse, and
 * the CHOLMOD work on it: positive-definiteness proofs, LDL^T inertia of saddles, shift-invert
 * Lanczos for the lowest eigenvalues, Newton polishing, and the out-of-plane pencil kt*B + S of
 * the flat state whose singularity is the buckling threshold (Sec. II.B and III of the paper).
 * Every energy term is a function of Cartesian edge vectors q = (F w, dz), w the scaled in-plane
 * edge; the chain rule from edge space to (s, e) is done once, in scatter(). This is the only file
 * of the library that includes cholmod.h. */
#include "pucker/hessian.h"

#include <assert.h>
#include <cholmod.h>
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "geometry/mesh_internal.h"
#include "geometry/model_internal.h"
#include "pucker/dense.h"

typedef SuiteSparse_long sslong;

static double now_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* -- node coupling graph (depends on the mesh only) -- */

/* For each node J the sorted nodes I < J that share an energy term with it: bonds, and the corners
 * of the two faces of each hinge (the node opposite an edge couples to the one across it). */
typedef struct {
    size_t n;
    size_t *start; /* n + 1 */
    size_t *lower; /* start[n] entries */
} node_graph;

static int pair_cmp(const void *pa, const void *pb)
{
    const size_t *a = pa, *b = pb;
    if (a[0] != b[0])
        return a[0] < b[0] ? -1 : 1;
    if (a[1] != b[1])
        return a[1] < b[1] ? -1 : 1;
    return 0;
}

static void graph_free(node_graph *g)
{
    free(g->start);
    free(g->lower);
    g->start = g->lower = NULL;
}

static int graph_build(const pk_mesh *mesh, node_graph *g)
{
    size_t nb = mesh->n_bonds, nf = mesh->n_faces;
    g->n = mesh->n_nodes;
    g->start = NULL;
    g->lower = NULL;
    /* at most one pair per bond, three per face and nine per hinge (= bond) */
    if (nb > SIZE_MAX / (2 * 16 * sizeof(size_t)) || nf > SIZE_MAX / (2 * 16 * sizeof(size_t)))
        return PK_ENOMEM;
    size_t cap = nb + 9 * nb + 3 * nf, np = 0;
    size_t *pairs = malloc(2 * cap * sizeof *pairs);
    g->start = calloc(g->n + 1, sizeof *g->start);
    if (!pairs || !g->start) {
        free(pairs);
        graph_free(g);
        return PK_ENOMEM;
    }
#define ADD_PAIR(u, v)                                                                             \
    do {                                                                                           \
        size_t u_ = (u), v_ = (v);                                                                 \
        if (u_ != v_) {                                                                            \
            pairs[2 * np] = u_ > v_ ? u_ : v_;                                                     \
            pairs[2 * np + 1] = u_ > v_ ? v_ : u_;                                                 \
            np++;                                                                                  \
        }                                                                                          \
    } while (0)
    for (size_t b = 0; b < nb; b++)
        ADD_PAIR(mesh->bonds[b].i, mesh->bonds[b].j);
    for (size_t f = 0; f < nf; f++) {
        const pk_face *fc = &mesh->faces[f];
        ADD_PAIR(fc->a, fc->b);
        ADD_PAIR(fc->a, fc->c);
        ADD_PAIR(fc->b, fc->c);
    }
    for (size_t h = 0; h < nb; h++) {
        const pk_face *fa = &mesh->faces[mesh->hinge_faces[2 * h]];
        const pk_face *fb = &mesh->faces[mesh->hinge_faces[2 * h + 1]];
        size_t ca[3] = {fa->a, fa->b, fa->c}, cb[3] = {fb->a, fb->b, fb->c};
        for (int u = 0; u < 3; u++)
            for (int v = 0; v < 3; v++)
                ADD_PAIR(ca[u], cb[v]);
    }
#undef ADD_PAIR
    qsort(pairs, np, 2 * sizeof *pairs, pair_cmp);
    size_t nu = 0;
    for (size_t k = 0; k < np; k++) {
        if (nu > 0 && pairs[2 * k] == pairs[2 * (nu - 1)] &&
            pairs[2 * k + 1] == pairs[2 * (nu - 1) + 1])
            continue;
        pairs[2 * nu] = pairs[2 * k];
        pairs[2 * nu + 1] = pairs[2 * k + 1];
        nu++;
    }
    g->lower = malloc((nu ? nu : 1) * sizeof *g->lower);
    if (!g->lower) {
        free(pairs);
        graph_free(g);
        return PK_ENOMEM;
    }
    for (size_t k = 0; k < nu; k++) {
        g->start[pairs[2 * k] + 1]++;
        g->lower[k] = pairs[2 * k + 1];
    }
    for (size_t j = 0; j < g->n; j++)
        g->start[j + 1] += g->start[j];
    free(pairs);
    return PK_OK;
}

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

/* -- CHOLMOD plumbing -- */

static void cc_init(cholmod_common *cc)
{
    cholmod_l_start(cc);
    cc->print = 0;            /* the library never prints */
    cc->error_handler = NULL; /* errors come back through cc->status */
}

static int cc_error(const cholmod_common *cc, const char *what, pk_err *err)
{
    if (cc->status == CHOLMOD_OUT_OF_MEMORY)
        return pk_err_set(err, PK_ENOMEM, "out of memory in CHOLMOD (%s)", what);
    return pk_err_set(err, PK_ELIB, "CHOLMOD failed in %s (status %d)", what, cc->status);
}

/* Debian's CHOLMOD (SuiteSparse 5) wraps copies inside its supernodal factorisation (zeroing L,
 * scattering A into each supernode) in OpenMP loops with a compiled-in num_threads(4). On a
 * 2-core machine those regions fork 4 threads per supernode, and their spinning costs more than
 * the copies: on a shared machine the R = 96 factorisation took 1.7-4.3 s with them and
 * 0.9-1.5 s without (OpenBLAS 1 or 2 threads; docs/hessian.md). The parallel work that matters
 * is in the BLAS. So every
 * CHOLMOD call runs with OpenMP parallel regions disabled for the calling thread (libgomp's
 * max-active-levels is a per-thread setting), restored afterwards; the loops are plain copies,
 * so the factors are the same. Declared here to need no omp.h. */
int omp_get_max_active_levels(void);
void omp_set_max_active_levels(int max_levels);

static cholmod_factor *cm_analyze(cholmod_sparse *A, cholmod_common *cc)
{
    int lv = omp_get_max_active_levels();
    omp_set_max_active_levels(0);
    cholmod_factor *L = cholmod_l_analyze(A, cc);
    omp_set_max_active_levels(lv);
    return L;
}

static void cm_factorize(cholmod_sparse *A, double beta[2], cholmod_factor *L, cholmod_common *cc)
{
    int lv = omp_get_max_active_levels();
    omp_set_max_active_levels(0);
    if (beta)
        cholmod_l_factorize_p(A, beta, NULL, 0, L, cc);
    else
        cholmod_l_factorize(A, L, cc);
    omp_set_max_active_levels(lv);
}

static cholmod_dense *cm_solve(int sys, cholmod_factor *L, cholmod_dense *B, cholmod_common *cc)
{
    int lv = omp_get_max_active_levels();
    omp_set_max_active_levels(0);
    cholmod_dense *X = cholmod_l_solve(sys, L, B, cc);
    omp_set_max_active_levels(lv);
    return X;
}

/* The same solve into workspace kept between calls (cholmod_l_solve is this with fresh handles):
 * after the first call with a given shape nothing is allocated. Returns 0 on failure. */
static int cm_solve2(cholmod_factor *L, cholmod_dense *B, cholmod_dense **X, cholmod_dense **Y,
                     cholmod_dense **E, cholmod_common *cc)
{
    int lv = omp_get_max_active_levels();
    omp_set_max_active_levels(0);
    int ok = cholmod_l_solve2(CHOLMOD_A, L, B, NULL, X, NULL, Y, E, cc);
    omp_set_max_active_levels(lv);
    return ok;
}

/* A CHOLMOD view of caller memory (n x ncol, column-major). */
static cholmod_dense dense_view(double *x, size_t n, size_t ncol)
{
    cholmod_dense d;
    memset(&d, 0, sizeof d);
    d.nrow = n;
    d.ncol = ncol;
    d.nzmax = n * ncol;
    d.d = n;
    d.x = x;
    d.z = NULL;
    d.xtype = CHOLMOD_REAL;
    d.dtype = CHOLMOD_DOUBLE;
    return d;
}

/* Upper-triangular CSC pattern of the node graph: scalar (one entry per node, zz pencil) or in
 * 3x3 node blocks. Column 3J+b holds the three rows of each lower neighbour I, then rows 3J..3J+b
 * of the diagonal block. */
static cholmod_sparse *pattern_alloc(const node_graph *g, int blocks, cholmod_common *cc)
{
    size_t n = g->n, bs = blocks ? 3 : 1;
    size_t nnz = 0;
    for (size_t j = 0; j < n; j++)
        nnz += blocks ? 9 * graph_n_lower(g, j) + 6 : graph_n_lower(g, j) + 1;
    cholmod_sparse *A = cholmod_l_allocate_sparse(bs * n, bs * n, nnz, 1, 1, 1, CHOLMOD_REAL, cc);
    if (!A)
        return NULL;
    sslong *p = A->p, *ri = A->i, k = 0;
    for (size_t j = 0; j < n; j++) {
        const size_t *l = g->lower + g->start[j];
        size_t nl = graph_n_lower(g, j);
        for (size_t b = 0; b < bs; b++) {
            p[bs * j + b] = k;
            for (size_t r = 0; r < nl; r++)
                for (size_t a = 0; a < bs; a++)
                    ri[k++] = (sslong)(bs * l[r] + a);
            for (size_t a = 0; a <= b; a++)
                ri[k++] = (sslong)(bs * j + a);
        }
    }
    p[bs * n] = k;
    memset(A->x, 0, nnz * sizeof(double));
    return A;
}

/* -- assembly -- */

/* One edge of an energy term: q = (F w, z_to - z_from), w = s_to - s_from + reference shift. */
typedef struct {
    size_t from, to;
    double w[2];
    double e[3];
} edge;

static inline void make_edge(const pk_mesh *mesh, const double *x, const double F[2][2],
                             size_t from, size_t to, unsigned shift, edge *ed)
{
    const double *v = mesh->shift_xy[shift];
    ed->from = from;
    ed->to = to;
    ed->w[0] = x[3 * to] - x[3 * from] + v[0];
    ed->w[1] = x[3 * to + 1] - x[3 * from + 1] + v[1];
    ed->e[0] = F[0][0] * ed->w[0] + F[0][1] * ed->w[1];
    ed->e[1] = F[1][0] * ed->w[0] + F[1][1] * ed->w[1];
    ed->e[2] = x[3 * to + 2] - x[3 * from + 2];
}

/* Where assembled values go. */
typedef struct {
    const node_graph *g;
    const sslong *colp; /* column pointers of the pattern being filled */
    double *val;
    int zz;        /* scalar z-z pattern (out-of-plane pencil) instead of 3x3 blocks */
    int flat;      /* drop every coupling of z */
    int with_cell; /* accumulate the strain border Bc and C */
    size_t n3;
    double *Bc; /* 3 columns of n3, column-major */
    double C[3][3];
    double F[2][2];
} sink;

/* Add sign*M (M[a][b] = d2E / dx_{I,a} dx_{J,b}) to the upper triangle. Blocks with I > J are
 * skipped: every element visits both orders, and the (J, I) visit carries M^T. */
static inline void add_block(sink *s, size_t I, size_t J, const double M[3][3], double sign)
{
    if (I > J)
        return;
    const node_graph *g = s->g;
    if (s->zz) {
        size_t pos = (size_t)s->colp[J] + (I == J ? graph_n_lower(g, J) : graph_rank(g, J, I));
        s->val[pos] += sign * M[2][2];
        return;
    }
    int na = s->flat ? 2 : 3;
    if (I < J) {
        size_t r3 = 3 * graph_rank(g, J, I);
        for (int b = 0; b < na; b++) {
            double *col = s->val + s->colp[3 * J + b] + r3;
            for (int a = 0; a < na; a++)
                col[a] += sign * M[a][b];
        }
    } else {
        size_t d3 = 3 * graph_n_lower(g, J);
        for (int b = 0; b < na; b++) {
            double *col = s->val + s->colp[3 * J + b] + d3;
            for (int a = 0; a <= b; a++)
                col[a] += sign * M[a][b];
        }
    }
}

/* The chain rule from edge space to (s, e) for one element with m edges: He is its Hessian with
 * respect to the Cartesian edge vectors ((3m) x (3m), row-major), Ge its gradient (NULL when
 * another element carries it), nz[p*m+q] = 0 marks a zero block. With P = diag(F, 1),
 * dq_p/ds_to = P, dq_p/ds_from = -P, dq_p/de_c = (M_c w_p, 0), d2q_p/ds_to de_c = M_c:
 *   node-node      P He_pq P,
 *   node-strain    P He_pq m_cq + M_c Ge_p,
 *   strain-strain  m_cp . He_pq m_dq. */
static void scatter(sink *s, int m, const edge *ed, const double *He, const unsigned char *nz,
                    const double *Ge)
{
    const int m3 = 3 * m;
    const double(*F)[2] = s->F;
    double mc[4][3][3]; /* edge, strain, component */
    if (s->with_cell)
        for (int q = 0; q < m; q++) {
            const double *w = ed[q].w;
            double v[3][3] = {{w[0], 0, 0}, {0, w[1], 0}, {w[1], w[0], 0}};
            memcpy(mc[q], v, sizeof v);
        }
    int nza = s->flat ? 2 : 3;
    for (int p = 0; p < m; p++)
        for (int q = 0; q < m; q++) {
            if (nz && !nz[p * m + q])
                continue;
            double H[3][3];
            for (int a = 0; a < 3; a++)
                for (int b = 0; b < 3; b++)
                    H[a][b] = He[(3 * p + a) * m3 + 3 * q + b];
            double PHP[3][3];
            if (s->zz) {
                PHP[2][2] = H[2][2];
            } else {
                double HP[3][3];
                for (int a = 0; a < 3; a++) {
                    HP[a][0] = H[a][0] * F[0][0] + H[a][1] * F[1][0];
                    HP[a][1] = H[a][0] * F[0][1] + H[a][1] * F[1][1];
                    HP[a][2] = H[a][2];
                }
                for (int b = 0; b < 3; b++) {
                    PHP[0][b] = F[0][0] * HP[0][b] + F[0][1] * HP[1][b];
                    PHP[1][b] = F[1][0] * HP[0][b] + F[1][1] * HP[1][b];
                    PHP[2][b] = HP[2][b];
                }
            }
            add_block(s, ed[p].to, ed[q].to, PHP, 1.0);
            add_block(s, ed[p].from, ed[q].from, PHP, 1.0);
            add_block(s, ed[p].to, ed[q].from, PHP, -1.0);
            add_block(s, ed[p].from, ed[q].to, PHP, -1.0);
            if (!s->with_cell)
                continue;
            double Hm[3][3]; /* He_pq m_dq */
            for (int d = 0; d < 3; d++)
                for (int a = 0; a < 3; a++)
                    Hm[d][a] = H[a][0] * mc[q][d][0] + H[a][1] * mc[q][d][1];
            for (int c = 0; c < 3; c++) {
                double t[3] = {F[0][0] * Hm[c][0] + F[0][1] * Hm[c][1],
                               F[1][0] * Hm[c][0] + F[1][1] * Hm[c][1], Hm[c][2]};
                double *Bcol = s->Bc + (size_t)c * s->n3;
                for (int a = 0; a < nza; a++) {
                    Bcol[3 * ed[p].to + a] += t[a];
                    Bcol[3 * ed[p].from + a] -= t[a];
                }
                for (int d = 0; d < 3; d++)
                    s->C[c][d] += mc[p][c][0] * Hm[d][0] + mc[p][c][1] * Hm[d][1];
            }
        }
    if (Ge && s->with_cell)
        for (int p = 0; p < m; p++) {
            const double *G = Ge + 3 * p;
            double u[3][2] = {{G[0], 0.0}, {0.0, G[1]}, {G[1], G[0]}};
            for (int c = 0; c < 3; c++) {
                double *Bcol = s->Bc + (size_t)c * s->n3;
                for (int a = 0; a < 2; a++) {
                    Bcol[3 * ed[p].to + a] += u[c][a];
                    Bcol[3 * ed[p].from + a] -= u[c][a];
                }
            }
        }
}

/* Per-face workspace of the bending terms. */
typedef struct {
    double *n;         /* 3 per face: unit normal */
    double *r;         /* |e1 x e2| */
    double *J;         /* 18 per face: dn/d(e1, e2), row-major 3 x 6 */
    double *gn;        /* 3 per face: sum over its hinges of +-(n_a - n_b) */
    unsigned char *nh; /* hinges per face */
} face_ws;

static void face_ws_free(face_ws *w)
{
    free(w->n);
    free(w->r);
    free(w->J);
    free(w->gn);
    free(w->nh);
    memset(w, 0, sizeof *w);
}

static int face_ws_alloc(face_ws *w, size_t nf)
{
    memset(w, 0, sizeof *w);
    if (nf > SIZE_MAX / (18 * sizeof(double)))
        return PK_ENOMEM;
    w->n = malloc(3 * nf * sizeof *w->n);
    w->r = malloc(nf * sizeof *w->r);
    w->J = malloc(18 * nf * sizeof *w->J);
    w->gn = malloc(3 * nf * sizeof *w->gn);
    w->nh = malloc(nf ? nf : 1);
    if (!w->n || !w->r || !w->J || !w->gn || !w->nh) {
        face_ws_free(w);
        return PK_ENOMEM;
    }
    return PK_OK;
}

static inline void cross3(const double a[3], const double b[3], double c[3])
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

/* [a]_x, the matrix of v -> a x v. */
static inline void skew3(const double a[3], double S[3][3])
{
    S[0][0] = 0.0, S[0][1] = -a[2], S[0][2] = a[1];
    S[1][0] = a[2], S[1][1] = 0.0, S[1][2] = -a[0];
    S[2][0] = -a[1], S[2][1] = a[0], S[2][2] = 0.0;
}

static void face_edges(const pk_mesh *mesh, const double *x, const double F[2][2], size_t f,
                       edge ed[2])
{
    const pk_face *fc = &mesh->faces[f];
    make_edge(mesh, x, F, fc->a, fc->b, fc->shift_b, &ed[0]);
    make_edge(mesh, x, F, fc->a, fc->c, fc->shift_c, &ed[1]);
}

/* Add the energy of model m (with spring constant k and bending rigidity kt, which may differ from
 * the model's) at state x to the sink. */
static void assemble_terms(const pk_model *md, const double *x, double k, double kt, face_ws *fw,
                           sink *s)
{
    const pk_mesh *mesh = md->mesh;
    size_t nn = mesh->n_nodes, nb = mesh->n_bonds, nf = mesh->n_faces;
    double F[2][2] = {{1.0 + x[3 * nn], x[3 * nn + 2]}, {x[3 * nn + 2], 1.0 + x[3 * nn + 1]}};
    memcpy(s->F, F, sizeof F);

    /* -- stretching: He = k a/l^3 q q^T + k (1 - a/l) I, Ge = k (1 - a/l) q -- */
    if (k != 0.0)
        for (size_t b = 0; b < nb; b++) {
            const pk_bond *bd = &mesh->bonds[b];
            edge ed;
            make_edge(mesh, x, F, bd->i, bd->j, bd->shift, &ed);
            const double *e = ed.e;
            double l = sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]), a0 = md->rest[b];
            double t = k * (1.0 - a0 / l), qq = k * a0 / (l * l * l);
            double He[9], Ge[3];
            for (int a = 0; a < 3; a++) {
                for (int c = 0; c < 3; c++)
                    He[3 * a + c] = qq * e[a] * e[c] + (a == c ? t : 0.0);
                Ge[a] = t * e[a];
            }
            scatter(s, 1, &ed, He, NULL, Ge);
        }
    if (kt == 0.0)
        return;

    /* -- bending, pass 1: normals and their Jacobians dn/d(e1, e2) = P_n D_p / |c| with
     *    c = e1 x e2, D_1 = dc/de1 = -[e2]_x, D_2 = dc/de2 = [e1]_x, P_n = I - n n^T -- */
    for (size_t f = 0; f < nf; f++) {
        edge ed[2];
        face_edges(mesh, x, F, f, ed);
        double c[3];
        cross3(ed[0].e, ed[1].e, c);
        double r = sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
        double *n = fw->n + 3 * f, *J = fw->J + 18 * f;
        for (int a = 0; a < 3; a++)
            n[a] = c[a] / r;
        fw->r[f] = r;
        double D[2][3][3];
        skew3(ed[1].e, D[0]);
        skew3(ed[0].e, D[1]);
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++)
                D[0][a][b] = -D[0][a][b];
        for (int p = 0; p < 2; p++)
            for (int a = 0; a < 3; a++)
                for (int b = 0; b < 3; b++) {
                    double v = 0.0;
                    for (int c2 = 0; c2 < 3; c2++)
                        v += ((a == c2 ? 1.0 : 0.0) - n[a] * n[c2]) * D[p][c2][b];
                    J[6 * a + 3 * p + b] = v / r;
                }
    }
    /* -- pass 2: gn_f = sum of +-(n_a - n_b) over the face's hinges (dE/dn_f = kt gn_f) -- */
    memset(fw->gn, 0, 3 * nf * sizeof *fw->gn);
    memset(fw->nh, 0, nf);
    for (size_t h = 0; h < nb; h++) {
        size_t fa = mesh->hinge_faces[2 * h], fb = mesh->hinge_faces[2 * h + 1];
        for (int a = 0; a < 3; a++) {
            double d = fw->n[3 * fa + a] - fw->n[3 * fb + a];
            fw->gn[3 * fa + a] += d;
            fw->gn[3 * fb + a] -= d;
        }
        fw->nh[fa]++;
        fw->nh[fb]++;
    }
    /* -- pass 3: face elements. E_bend = kt/2 sum_h |n_a - n_b|^2 has the Hessian
     *    kt sum_h (J_a - J_b)^T (J_a - J_b) + sum_f d2(kt gn_f . n_f); the diagonal part of the
     *    first sum is nh_f kt J_f^T J_f, kept here; the cross part is in pass 4. With w = kt gn,
     *    g_c = P_n w / r and H_c = d2(w.n)/dc2 = (-w n^T - n w^T - (w.n) I + 3 (w.n) n n^T) / r^2,
     *    d2(w.n)/de_p de_q = D_p^T H_c D_q + X_pq, X_12 = -[g_c]_x = X_21^T (c is bilinear). -- */
    for (size_t f = 0; f < nf; f++) {
        edge ed[2];
        face_edges(mesh, x, F, f, ed);
        const double *n = fw->n + 3 * f, *J = fw->J + 18 * f;
        double r = fw->r[f];
        double w[3] = {kt * fw->gn[3 * f], kt * fw->gn[3 * f + 1], kt * fw->gn[3 * f + 2]};
        double wn = w[0] * n[0] + w[1] * n[1] + w[2] * n[2];
        double gc[3], Hc[3][3];
        for (int a = 0; a < 3; a++) {
            gc[a] = (w[a] - wn * n[a]) / r;
            for (int b = 0; b < 3; b++)
                Hc[a][b] =
                    (-w[a] * n[b] - n[a] * w[b] - (a == b ? wn : 0.0) + 3.0 * wn * n[a] * n[b]) /
                    (r * r);
        }
        double D[2][3][3];
        skew3(ed[1].e, D[0]);
        skew3(ed[0].e, D[1]);
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++)
                D[0][a][b] = -D[0][a][b];
        double X[3][3];
        skew3(gc, X);
        double He[36];
        double gn_w = (double)fw->nh[f] * kt;
        for (int p = 0; p < 2; p++)
            for (int q = 0; q < 2; q++) {
                double HD[3][3]; /* H_c D_q */
                for (int a = 0; a < 3; a++)
                    for (int b = 0; b < 3; b++)
                        HD[a][b] =
                            Hc[a][0] * D[q][0][b] + Hc[a][1] * D[q][1][b] + Hc[a][2] * D[q][2][b];
                for (int a = 0; a < 3; a++)
                    for (int b = 0; b < 3; b++) {
                        double v =
                            D[p][0][a] * HD[0][b] + D[p][1][a] * HD[1][b] + D[p][2][a] * HD[2][b];
                        if (p == 0 && q == 1)
                            v -= X[a][b];
                        else if (p == 1 && q == 0)
                            v -= X[b][a];
                        double jj = J[3 * p + a] * J[3 * q + b] +
                                    J[6 + 3 * p + a] * J[6 + 3 * q + b] +
                                    J[12 + 3 * p + a] * J[12 + 3 * q + b];
                        He[(3 * p + a) * 6 + 3 * q + b] = v + gn_w * jj;
                    }
            }
        double Ge[6]; /* dE/de1 = e2 x g_c, dE/de2 = g_c x e1 */
        cross3(ed[1].e, gc, Ge);
        cross3(gc, ed[0].e, Ge + 3);
        scatter(s, 2, ed, He, NULL, Ge);
    }
    /* -- pass 4: hinge cross terms -kt J_a^T J_b between the edges of its two faces -- */
    static const unsigned char cross_nz[16] = {0, 0, 1, 1, 0, 0, 1, 1, 1, 1, 0, 0, 1, 1, 0, 0};
    for (size_t h = 0; h < nb; h++) {
        size_t fa = mesh->hinge_faces[2 * h], fb = mesh->hinge_faces[2 * h + 1];
        edge ed[4];
        face_edges(mesh, x, F, fa, ed);
        face_edges(mesh, x, F, fb, ed + 2);
        const double *Ja = fw->J + 18 * fa, *Jb = fw->J + 18 * fb;
        double He[144];
        for (int i = 0; i < 6; i++)
            for (int j = 0; j < 6; j++) {
                double v = -kt * (Ja[i] * Jb[j] + Ja[6 + i] * Jb[6 + j] + Ja[12 + i] * Jb[12 + j]);
                He[i * 12 + 6 + j] = v;
                He[(6 + j) * 12 + i] = v;
            }
        scatter(s, 4, ed, He, cross_nz, NULL);
    }
}

/* -- dense 3x3 and small symmetric eigenproblems (cyclic Jacobi) -- */

/* Eigen-decomposition of the symmetric n x n row-major a (destroyed): w eigenvalues (unsorted),
 * v (may be NULL) eigenvectors in columns, v[i*n + j] component i of vector j. */
static void jacobi_eig(int n, double *a, double *v, double *w)
{
    if (v)
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n; j++)
                v[i * n + j] = i == j ? 1.0 : 0.0;
    for (int sweep = 0; sweep < 100; sweep++) {
        double off = 0.0, diag = 0.0;
        for (int i = 0; i < n; i++) {
            diag += a[i * n + i] * a[i * n + i];
            for (int j = i + 1; j < n; j++)
                off += a[i * n + j] * a[i * n + j];
        }
        /* converged when the off-diagonal part is below round-off of the diagonal */
        if (!(off > 1e-34 * diag))
            break;
        for (int p = 0; p < n; p++)
            for (int q = p + 1; q < n; q++) {
                double apq = a[p * n + q];
                if (apq == 0.0)
                    continue;
                double tau = (a[q * n + q] - a[p * n + p]) / (2.0 * apq);
                double t = (tau >= 0.0 ? 1.0 : -1.0) / (fabs(tau) + sqrt(1.0 + tau * tau));
                double c = 1.0 / sqrt(1.0 + t * t), s = t * c;
                for (int k = 0; k < n; k++) {
                    double akp = a[k * n + p], akq = a[k * n + q];
                    a[k * n + p] = c * akp - s * akq;
                    a[k * n + q] = s * akp + c * akq;
                }
                for (int k = 0; k < n; k++) {
                    double apk = a[p * n + k], aqk = a[q * n + k];
                    a[p * n + k] = c * apk - s * aqk;
                    a[q * n + k] = s * apk + c * aqk;
                }
                if (v)
                    for (int k = 0; k < n; k++) {
                        double vkp = v[k * n + p], vkq = v[k * n + q];
                        v[k * n + p] = c * vkp - s * vkq;
                        v[k * n + q] = s * vkp + c * vkq;
                    }
            }
    }
    for (int i = 0; i < n; i++)
        w[i] = a[i * n + i];
}

/* -- Lanczos on a symmetric operator (full reorthogonalisation) -- */

typedef int (*apply_fn)(void *ctx, const double *in, double *out, pk_err *err);
typedef void (*proj_fn)(void *ctx, double *v);

typedef struct {
    int n_found;
    double theta[PK_HESSIAN_MAX_EIGEN]; /* largest Ritz values, descending */
    double resid[PK_HESSIAN_MAX_EIGEN]; /* |beta_m s_mi| */
    int converged;
    int steps;
} lanczos_out;

static double dot(size_t n, const double *a, const double *b)
{
    double s = 0.0;
    for (size_t i = 0; i < n; i++)
        s += a[i] * b[i];
    return s;
}

/* The n_want largest eigenvalues of op (symmetric on the range of proj), and the eigenvector of
 * the largest in vec (n doubles, may be NULL). */
static int lanczos(size_t n, size_t n_eff, apply_fn op, proj_fn proj, void *ctx, int n_want,
                   int max_steps, double rtol, double *vec, lanczos_out *out, pk_err *err)
{
    memset(out, 0, sizeof *out);
    if (n_eff == 0)
        return PK_OK;
    if ((size_t)max_steps > n_eff)
        max_steps = (int)n_eff;
    if (max_steps < 1)
        max_steps = 1;
    int ms = max_steps;
    if (n > SIZE_MAX / sizeof(double) / (size_t)(ms + 1))
        return pk_err_set(err, PK_ENOMEM, "Lanczos basis too large (%zu x %d)", n, ms + 1);
    double *V = malloc(n * (size_t)(ms + 1) * sizeof *V);
    double *alpha = malloc((size_t)ms * sizeof *alpha), *beta = malloc((size_t)ms * sizeof *beta);
    double *T = malloc((size_t)ms * (size_t)ms * sizeof *T);
    double *S = malloc((size_t)ms * (size_t)ms * sizeof *S);
    double *w = malloc((size_t)ms * sizeof *w);
    int *ord = malloc((size_t)ms * sizeof *ord);
    int rc = PK_OK;
    if (!V || !alpha || !beta || !T || !S || !w || !ord) {
        rc = pk_err_set(err, PK_ENOMEM, "out of memory in the Lanczos iteration");
        goto done;
    }
    /* deterministic start vector (xorshift64*), fixed seed: runs are reproducible */
    uint64_t st = 0x9E3779B97F4A7C15ULL;
    for (size_t i = 0; i < n; i++) {
        st ^= st >> 12;
        st ^= st << 25;
        st ^= st >> 27;
        V[i] = (double)((st * 2685821657736338717ULL) >> 11) / 9007199254740992.0 - 0.5;
    }
    proj(ctx, V);
    double nv = sqrt(dot(n, V, V));
    if (!(nv > 0.0)) {
        rc = pk_err_set(err, PK_ENUMERIC, "Lanczos start vector vanished under the projection");
        goto done;
    }
    for (size_t i = 0; i < n; i++)
        V[i] /= nv;
    int m = 0;
    for (int j = 0; j < ms; j++) {
        double *vj = V + (size_t)j * n, *wv = V + (size_t)(j + 1) * n;
        rc = op(ctx, vj, wv, err);
        if (rc != PK_OK)
            goto done;
        alpha[j] = dot(n, wv, vj);
        for (size_t i = 0; i < n; i++)
            wv[i] -= alpha[j] * vj[i];
        if (j > 0) {
            const double *vp = V + (size_t)(j - 1) * n;
            for (size_t i = 0; i < n; i++)
                wv[i] -= beta[j - 1] * vp[i];
        }
        for (int pass = 0; pass < 2; pass++)
            for (int i = 0; i <= j; i++) {
                double c = dot(n, wv, V + (size_t)i * n);
                const double *vi = V + (size_t)i * n;
                for (size_t k = 0; k < n; k++)
                    wv[k] -= c * vi[k];
            }
        proj(ctx, wv);
        beta[j] = sqrt(dot(n, wv, wv));
        m = j + 1;
        /* Ritz values of the tridiagonal T_m */
        for (int a = 0; a < m; a++)
            for (int b = 0; b < m; b++)
                T[a * m + b] =
                    a == b ? alpha[a] : (b == a + 1 ? beta[a] : (a == b + 1 ? beta[b] : 0.0));
        jacobi_eig(m, T, S, w);
        for (int a = 0; a < m; a++)
            ord[a] = a;
        for (int a = 1; a < m; a++) { /* insertion sort, descending */
            int t = ord[a], b = a;
            while (b > 0 && w[ord[b - 1]] < w[t]) {
                ord[b] = ord[b - 1];
                b--;
            }
            ord[b] = t;
        }
        int nw = n_want < m ? n_want : m;
        int conv = m >= n_want || (size_t)m == n_eff;
        for (int a = 0; a < nw; a++) {
            out->theta[a] = w[ord[a]];
            out->resid[a] = fabs(beta[j] * S[(m - 1) * m + ord[a]]);
            if (!(out->resid[a] <= rtol * fabs(out->theta[a])))
                conv = 0;
        }
        out->n_found = nw;
        out->steps = m;
        /* an invariant subspace (beta ~ 0) is exact */
        int invariant = !(beta[j] > 1e-14 * fabs(out->theta[0]));
        if (invariant) {
            conv = 1;
            for (int a = 0; a < nw; a++)
                out->resid[a] = 0.0;
        }
        out->converged = conv;
        if (conv || j == ms - 1)
            break;
        for (size_t i = 0; i < n; i++)
            wv[i] /= beta[j];
    }
    if (vec) {
        memset(vec, 0, n * sizeof *vec);
        for (int i = 0; i < m; i++) {
            double c = S[i * m + ord[0]];
            const double *vi = V + (size_t)i * n;
            for (size_t k = 0; k < n; k++)
                vec[k] += c * vi[k];
        }
        proj(ctx, vec);
        double nn = sqrt(dot(n, vec, vec));
        if (nn > 0.0)
            for (size_t k = 0; k < n; k++)
                vec[k] /= nn;
    }
done:
    free(V);
    free(alpha);
    free(beta);
    free(T);
    free(S);
    free(w);
    free(ord);
    return rc;
}

/* -- the Hessian object -- */

struct pk_hessian {
    const pk_model *model;
    size_t n_nodes, n3, n_dof;
    node_graph g;
    face_ws fw;
    cholmod_common cc;
    int cc_started;
    cholmod_sparse *A; /* node block handed to CHOLMOD; its values are set per factorisation */
    double *val;       /* assembled node block (same pattern) */
    double *Bc;        /* assembled strain border, 3 columns of n3 */
    double C[3][3];
    int has_assembly, asm_flat, asm_fix_cell;
    double diag_max;       /* largest diagonal entry of the node block */
    cholmod_factor *L_ll;  /* supernodal LL^T (symbolic analysis reused) */
    cholmod_factor *L_ldl; /* simplicial LDL^T for inertia */
    /* the current factorisation of [A Bs; Bs^T Cs] + shift */
    cholmod_factor *cur;
    int cur_ok; /* solves are possible (A and S nonsingular) */
    double *Bs; /* system border (copy of Bc with the replacements) */
    double *X;  /* A^-1 Bs, 3 columns */
    double Sinv[3][3];
    double *tmp;                 /* n_dof workspace */
    cholmod_dense *wX, *wY, *wE; /* workspace of the one-column solves (cholmod_l_solve2) */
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
    double *hint; /* n_dof: the mode handed by pk_hessian_check to the border choice */
    /* Newton workspace */
    pk_evaluator *ev;
    double *gr, *xt, *gt, *p;
};

pk_hessian *pk_hessian_create(const pk_model *m, pk_err *err)
{
    pk_hessian *h = calloc(1, sizeof *h);
    if (!h)
        goto oom;
    h->model = m;
    h->n_nodes = m->mesh->n_nodes;
    h->n3 = 3 * h->n_nodes;
    h->n_dof = h->n3 + 3;
    if (graph_build(m->mesh, &h->g) != PK_OK)
        goto oom;
    if (face_ws_alloc(&h->fw, m->mesh->n_faces) != PK_OK)
        goto oom;
    cc_init(&h->cc);
    h->cc_started = 1;
    h->A = pattern_alloc(&h->g, 1, &h->cc);
    if (!h->A) {
        cc_error(&h->cc, "allocating the Hessian pattern", err);
        pk_hessian_destroy(h);
        return NULL;
    }
    size_t nnz = (size_t)((sslong *)h->A->p)[h->n3];
    h->val = malloc(nnz * sizeof *h->val);
    h->Bc = malloc(3 * h->n3 * sizeof *h->Bc);
    h->Bs = malloc(3 * h->n3 * sizeof *h->Bs);
    h->X = malloc(3 * h->n3 * sizeof *h->X);
    h->tmp = malloc(h->n_dof * sizeof *h->tmp);
    h->gr = malloc(h->n_dof * sizeof *h->gr);
    h->xt = malloc(h->n_dof * sizeof *h->xt);
    h->gt = malloc(h->n_dof * sizeof *h->gt);
    h->p = malloc(h->n_dof * sizeof *h->p);
    h->hint = malloc(h->n_dof * sizeof *h->hint);
    h->ev = pk_evaluator_create(m, err);
    if (!h->ev) {
        pk_hessian_destroy(h);
        return NULL;
    }
    if (!h->val || !h->Bc || !h->Bs || !h->X || !h->tmp || !h->gr || !h->xt || !h->gt || !h->p ||
        !h->hint)
        goto oom;
    return h;
oom:
    pk_err_set(err, PK_ENOMEM, "out of memory creating the Hessian");
    pk_hessian_destroy(h);
    return NULL;
}

void pk_hessian_destroy(pk_hessian *h)
{
    if (!h)
        return;
    if (h->cc_started) {
        cholmod_l_free_dense(&h->wX, &h->cc);
        cholmod_l_free_dense(&h->wY, &h->cc);
        cholmod_l_free_dense(&h->wE, &h->cc);
        cholmod_l_free_factor(&h->L_ll, &h->cc);
        cholmod_l_free_factor(&h->L_ldl, &h->cc);
        cholmod_l_free_sparse(&h->A, &h->cc);
        cholmod_l_finish(&h->cc);
    }
    graph_free(&h->g);
    face_ws_free(&h->fw);
    free(h->val);
    free(h->Bc);
    free(h->Bs);
    free(h->X);
    free(h->tmp);
    free(h->gr);
    free(h->xt);
    free(h->gt);
    free(h->p);
    free(h->b_map);
    free(h->Qb);
    free(h->Xb);
    free(h->rw);
    free(h->hint);
    pk_evaluator_destroy(h->ev);
    free(h);
}

int pk_hessian_rebind(pk_hessian *h, const pk_model *m, pk_err *err)
{
    const pk_mesh *a = h->model->mesh, *b = m->mesh;
    if (a->kind != b->kind || a->cell.a11 != b->cell.a11 || a->cell.a12 != b->cell.a12 ||
        a->cell.a21 != b->cell.a21 || a->cell.a22 != b->cell.a22 || a->n_nodes != b->n_nodes)
        return pk_err_set(err, PK_EINVAL,
                          "cannot rebind the Hessian to a model with another mesh (%s cell "
                          "(%ld,%ld;%ld,%ld))",
                          pk_lattice_name(b->kind), b->cell.a11, b->cell.a12, b->cell.a21,
                          b->cell.a22);
    pk_evaluator *ev = pk_evaluator_create(m, err);
    if (!ev)
        return PK_ENOMEM;
    pk_evaluator_destroy(h->ev);
    h->ev = ev;
    h->model = m;
    h->has_assembly = 0;
    h->cur = NULL;
    h->cur_ok = 0;
    h->bf_state = 0;
    return PK_OK;
}

size_t pk_hessian_nnz(const pk_hessian *h)
{
    return (size_t)((const sslong *)h->A->p)[h->n3];
}

size_t pk_hessian_factor_nnz(const pk_hessian *h)
{
    if (!h->L_ll)
        return 0;
    return h->L_ll->is_super ? h->L_ll->xsize : (size_t)h->L_ll->nzmax;
}

pk_hessian_opts pk_hessian_opts_default(void)
{
    pk_hessian_opts o;
    memset(&o, 0, sizeof o);
    o.n_eigen = 3;
    o.lanczos_steps = 60;
    o.eig_rtol = 1e-8;
    o.sign_floor = 1e-3;
    o.want_index = 1;
    return o;
}

int pk_hessian_opts_check(const pk_hessian_opts *o, const pk_model *m, pk_err *err)
{
    if (o->fixed_node >= pk_model_n_nodes(m))
        return pk_err_set(err, PK_EINVAL, "fixed node %zu out of range (model has %zu nodes)",
                          o->fixed_node, pk_model_n_nodes(m));
    if (o->n_eigen < 0 || o->n_eigen > PK_HESSIAN_MAX_EIGEN)
        return pk_err_set(err, PK_EINVAL, "number of eigenvalues must be 0..%d (got %d)",
                          PK_HESSIAN_MAX_EIGEN, o->n_eigen);
    if (o->n_eigen > 0 && o->lanczos_steps < o->n_eigen)
        return pk_err_set(err, PK_EINVAL, "Lanczos steps (%d) must be >= eigenvalues wanted (%d)",
                          o->lanczos_steps, o->n_eigen);
    if (!(o->eig_rtol > 0.0 && o->eig_rtol < 1.0))
        return pk_err_set(err, PK_EINVAL, "eigenvalue tolerance must be in (0, 1) (got %g)",
                          o->eig_rtol);
    if (!(o->sign_floor >= 0.0 && o->sign_floor < 1.0))
        return pk_err_set(err, PK_EINVAL, "sign floor must be in [0, 1) (got %g)", o->sign_floor);
    return PK_OK;
}

static int assemble(pk_hessian *h, const double *x, int flat, int fix_cell, pk_err *err)
{
    size_t n3 = h->n3, nnz = pk_hessian_nnz(h);
    memset(h->val, 0, nnz * sizeof *h->val);
    memset(h->Bc, 0, 3 * n3 * sizeof *h->Bc);
    sink s;
    memset(&s, 0, sizeof s);
    s.g = &h->g;
    s.colp = h->A->p;
    s.val = h->val;
    s.flat = flat;
    s.with_cell = !fix_cell;
    s.n3 = n3;
    s.Bc = h->Bc;
    pk_params p = h->model->params;
    assemble_terms(h->model, x, p.k, p.kappa_tilde, &h->fw, &s);
    memcpy(h->C, s.C, sizeof h->C);
    const sslong *colp = h->A->p;
    int finite = 1;
    for (size_t i = 0; i < nnz; i++)
        if (!isfinite(h->val[i]))
            finite = 0;
    for (size_t i = 0; i < 3 * n3; i++)
        if (!isfinite(h->Bc[i]))
            finite = 0;
    for (int a = 0; a < 9; a++)
        if (!isfinite(h->C[a / 3][a % 3]))
            finite = 0;
    if (!finite) {
        h->has_assembly = 0;
        return pk_err_set(err, PK_ENUMERIC,
                          "the Hessian has non-finite entries (degenerate bond or face?)");
    }
    double dmax = 0.0;
    for (size_t j = 0; j < n3; j++) {
        double *d = &h->val[colp[j + 1] - 1]; /* the diagonal closes each column */
        if (flat && j % 3 == 2)
            *d = 1.0;
        else if (*d > dmax)
            dmax = *d;
    }
    h->diag_max = dmax > 0.0 ? dmax : 1.0;
    if (fix_cell) {
        memset(h->C, 0, sizeof h->C);
        for (int c = 0; c < 3; c++)
            h->C[c][c] = 1.0;
    }
    h->has_assembly = 1;
    h->asm_flat = flat;
    h->asm_fix_cell = fix_cell;
    return PK_OK;
}

int pk_hessian_assemble(pk_hessian *h, const double *x, const pk_hessian_opts *o, pk_err *err)
{
    if (pk_hessian_opts_check(o, h->model, err) != PK_OK)
        return PK_EINVAL;
    return assemble(h, x, o->flat, o->fix_cell, err);
}

int pk_hessian_to_dense(const pk_hessian *h, double *H, pk_err *err)
{
    if (!h->has_assembly)
        return pk_err_set(err, PK_EINVAL, "no Hessian assembled yet");
    size_t n = h->n_dof, n3 = h->n3;
    memset(H, 0, n * n * sizeof *H);
    const sslong *colp = h->A->p, *ri = h->A->i;
    for (size_t j = 0; j < n3; j++)
        for (sslong k = colp[j]; k < colp[j + 1]; k++) {
            size_t i = (size_t)ri[k];
            H[i * n + j] += h->val[k];
            if (i != j)
                H[j * n + i] += h->val[k];
        }
    for (int c = 0; c < 3; c++) {
        for (size_t i = 0; i < n3; i++) {
            H[i * n + n3 + c] = h->Bc[(size_t)c * n3 + i];
            H[(n3 + c) * n + i] = h->Bc[(size_t)c * n3 + i];
        }
        for (int d = 0; d < 3; d++)
            H[(n3 + c) * n + n3 + d] = h->C[c][d];
    }
    return PK_OK;
}

int pk_hessian_node_block(const pk_hessian *h, int reduced, size_t fixed_node, size_t *colp,
                          size_t *rowi, double *val, pk_err *err)
{
    if (!h->has_assembly)
        return pk_err_set(err, PK_EINVAL, "no Hessian assembled yet");
    if (reduced && fixed_node >= h->n_nodes)
        return pk_err_set(err, PK_EINVAL, "fixed node %zu out of range (model has %zu nodes)",
                          fixed_node, h->n_nodes);
    const sslong *cp = h->A->p, *ri = h->A->i;
    for (size_t j = 0; j <= h->n3; j++)
        colp[j] = (size_t)cp[j];
    for (size_t j = 0; j < h->n3; j++)
        for (sslong k = cp[j]; k < cp[j + 1]; k++) {
            size_t i = (size_t)ri[k];
            rowi[k] = i;
            /* the replacement of load_system: what the proof factorises */
            if (reduced && (i / 3 == fixed_node || j / 3 == fixed_node))
                val[k] = i == j ? 1.0 : 0.0;
            else
                val[k] = h->val[k];
        }
    return PK_OK;
}

/* -- factorisation of the bordered system -- */

typedef struct {
    int posdef; /* A and S positive definite */
    int posdef_A;
    int have_inertia;
    long neg, zero; /* negative / zero eigenvalues of A and S together (have_inertia) */
    long failed_dof;
} fact_info;

/* Load the system values into h->A and h->Bs: the assembled K, with node `fixed`'s rows and
 * columns replaced by the identity when reduced (Sylvester: the inertia of the reduced matrix is
 * that of K on the complement of the translations, plus three +1). */
static void load_system(pk_hessian *h, int reduced, size_t fixed)
{
    size_t n3 = h->n3, nnz = pk_hessian_nnz(h);
    double *ax = h->A->x;
    memcpy(ax, h->val, nnz * sizeof *ax);
    memcpy(h->Bs, h->Bc, 3 * n3 * sizeof *h->Bs);
    if (!reduced)
        return;
    const sslong *colp = h->A->p, *ri = h->A->i;
    /* column blocks of nodes >= fixed can hold rows of the fixed node */
    for (size_t j = 3 * fixed; j < n3; j++)
        for (sslong k = colp[j]; k < colp[j + 1]; k++) {
            size_t i = (size_t)ri[k];
            if (i / 3 == fixed || j / 3 == fixed)
                ax[k] = (i == j) ? 1.0 : 0.0;
        }
    for (int c = 0; c < 3; c++)
        for (int a = 0; a < 3; a++)
            h->Bs[(size_t)c * n3 + 3 * fixed + a] = 0.0;
}

/* First non-positive pivot of the 3x3 Cholesky of S, or -1. */
static int chol3_fail(const double S[3][3])
{
    double L[3][3] = {{0}};
    for (int j = 0; j < 3; j++) {
        double d = S[j][j];
        for (int k = 0; k < j; k++)
            d -= L[j][k] * L[j][k];
        if (!(d > 0.0))
            return j;
        L[j][j] = sqrt(d);
        for (int i = j + 1; i < 3; i++) {
            double v = S[i][j];
            for (int k = 0; k < j; k++)
                v -= L[i][k] * L[j][k];
            L[i][j] = v / L[j][j];
        }
    }
    return -1;
}

/* Factorise A + shift (LL^T supernodal, or LDL^T simplicial for inertia) and eliminate the border:
 * X = (A + shift)^-1 Bs, S = C + shift - Bs^T X. */
static int factorize(pk_hessian *h, int ldl, double shift, fact_info *fi, pk_err *err)
{
    memset(fi, 0, sizeof *fi);
    fi->failed_dof = -1;
    h->cur = NULL;
    h->cur_ok = 0;
    h->bf_state = 0;
    cholmod_factor **L = ldl ? &h->L_ldl : &h->L_ll;
    h->cc.supernodal = ldl ? CHOLMOD_SIMPLICIAL : CHOLMOD_SUPERNODAL;
    h->cc.final_ll = ldl ? 0 : 1;
    if (!*L) {
        *L = cm_analyze(h->A, &h->cc);
        if (!*L)
            return cc_error(&h->cc, "symbolic analysis", err);
    }
    double beta[2] = {shift, 0.0};
    cm_factorize(h->A, beta, *L, &h->cc);
    h->factorizations++;
    size_t n3 = h->n3;
    /* cholmod_factorize returns TRUE on a non-positive pivot: read the status */
    if (h->cc.status < 0)
        return cc_error(&h->cc, "numeric factorisation", err);
    int not_posdef = h->cc.status == CHOLMOD_NOT_POSDEF;
    long neg = 0, zero = 0;
    if (ldl) {
        /* simplicial LDL^T: D(j) is the first entry of column j (permuted order) */
        const sslong *lp = (*L)->p;
        const double *lx = (*L)->x;
        for (size_t j = 0; j < n3; j++) {
            double d = lx[lp[j]];
            if (d < 0.0)
                neg++;
            else if (!(d > 0.0))
                zero++;
        }
        if (not_posdef || (size_t)(*L)->minor < n3)
            zero += zero == 0; /* CHOLMOD stopped at a zero pivot */
        fi->posdef_A = neg == 0 && zero == 0;
        fi->have_inertia = 1;
    } else {
        fi->posdef_A = !not_posdef;
        if (not_posdef) {
            size_t minor = (*L)->minor;
            const sslong *perm = (*L)->Perm;
            fi->failed_dof = minor < n3 ? (perm ? (long)perm[minor] : (long)minor) : -1;
            return PK_OK;
        }
    }
    if (zero > 0) {
        fi->neg = neg;
        fi->zero = zero;
        return PK_OK;
    }
    /* -- the border: three solves -- */
    cholmod_dense bv = dense_view(h->Bs, n3, 3);
    cholmod_dense *Xd = cm_solve(CHOLMOD_A, *L, &bv, &h->cc);
    if (!Xd)
        return cc_error(&h->cc, "solving for the strain border", err);
    memcpy(h->X, Xd->x, 3 * n3 * sizeof *h->X);
    cholmod_l_free_dense(&Xd, &h->cc);
    double S[3][3];
    for (int c = 0; c < 3; c++)
        for (int d = 0; d < 3; d++) {
            double v = h->C[c][d] + (c == d ? shift : 0.0);
            v -= dot(n3, h->Bs + (size_t)c * n3, h->X + (size_t)d * n3);
            S[c][d] = v;
        }
    for (int c = 0; c < 3; c++) /* symmetrise round-off */
        for (int d = c + 1; d < 3; d++)
            S[c][d] = S[d][c] = 0.5 * (S[c][d] + S[d][c]);
    double a[9], v[9], w[3];
    memcpy(a, S, sizeof a);
    jacobi_eig(3, a, v, w);
    long negS = 0, zeroS = 0;
    double wmax = fmax(fabs(w[0]), fmax(fabs(w[1]), fabs(w[2])));
    for (int c = 0; c < 3; c++) {
        if (w[c] < 0.0)
            negS++;
        else if (!(w[c] > 1e-15 * wmax)) /* singular at round-off of the Schur complement */
            zeroS++;
    }
    int f3 = chol3_fail(S);
    if (fi->posdef_A && f3 >= 0 && fi->failed_dof < 0)
        fi->failed_dof = (long)(n3 + (size_t)f3);
    fi->posdef = fi->posdef_A && f3 < 0 && zeroS == 0;
    if (ldl || fi->posdef_A) {
        fi->have_inertia = 1;
        fi->neg = neg + negS;
        fi->zero = zero + zeroS;
    }
    if (zeroS == 0) {
        for (int c = 0; c < 3; c++)
            for (int d = 0; d < 3; d++) {
                double s = 0.0;
                for (int e = 0; e < 3; e++)
                    s += v[c * 3 + e] * v[d * 3 + e] / w[e];
                h->Sinv[c][d] = s;
            }
        h->cur = *L;
        h->cur_ok = 1;
    }
    return PK_OK;
}

/* y = (system)^-1 b with the current factorisation (b, y: n_dof; may alias). */
static int solve_sys(pk_hessian *h, const double *b, double *y, pk_err *err)
{
    size_t n3 = h->n3;
    if (!h->cur_ok)
        return pk_err_set(err, PK_ENUMERIC, "internal: solve without a nonsingular factorisation");
    memcpy(h->tmp, b, h->n_dof * sizeof *h->tmp);
    cholmod_dense bd = dense_view(h->tmp, n3, 1);
    if (!cm_solve2(h->cur, &bd, &h->wX, &h->wY, &h->wE, &h->cc))
        return cc_error(&h->cc, "solve", err);
    const double *y1 = h->wX->x;
    double r[3], y2[3];
    for (int c = 0; c < 3; c++)
        r[c] = h->tmp[n3 + c] - dot(n3, h->Bs + (size_t)c * n3, y1);
    for (int c = 0; c < 3; c++)
        y2[c] = h->Sinv[c][0] * r[0] + h->Sinv[c][1] * r[1] + h->Sinv[c][2] * r[2];
    for (size_t i = 0; i < n3; i++)
        y[i] = y1[i] - h->X[i] * y2[0] - h->X[n3 + i] * y2[1] - h->X[2 * n3 + i] * y2[2];
    for (int c = 0; c < 3; c++)
        y[n3 + c] = y2[c];
    return PK_OK;
}

/* -- the bordered factorisation of any inertia (pk_hessian_factor) -- */

/* ln det of a Cholesky factor: 2 sum ln L_jj (supernodal or simplicial LL^T); for a simplicial
 * LDL^T, sum ln |D_j|. */
static double factor_logdet(const cholmod_factor *L)
{
    double s = 0.0;
    const double *x = L->x;
    if (L->is_super) {
        const sslong *super = L->super, *pi = L->pi, *px = L->px;
        for (size_t k = 0; k < L->nsuper; k++) {
            sslong nscol = super[k + 1] - super[k], nsrow = pi[k + 1] - pi[k];
            for (sslong j = 0; j < nscol; j++)
                s += log(x[px[k] + j * nsrow + j]);
        }
        return 2.0 * s;
    }
    const sslong *lp = L->p;
    for (size_t j = 0; j < L->n; j++)
        s += log(fabs(x[lp[j]]));
    return L->is_ll ? 2.0 * s : s;
}

static int border_alloc(pk_hessian *h, pk_err *err)
{
    if (h->b_map)
        return PK_OK;
    size_t n3 = h->n3, nc = PK_HESSIAN_MAX_BORDER + 3;
    if (n3 > SIZE_MAX / sizeof(double) / nc)
        return pk_err_set(err, PK_ENOMEM, "border columns too large (%zu x %zu)", n3, nc);
    h->Qb = malloc(nc * n3 * sizeof *h->Qb);
    h->Xb = malloc(nc * n3 * sizeof *h->Xb);
    h->rw = malloc(n3 * sizeof *h->rw);
    h->b_map = malloc(n3 * sizeof *h->b_map);
    if (!h->Qb || !h->Xb || !h->rw || !h->b_map) {
        free(h->Qb);
        free(h->Xb);
        free(h->rw);
        free(h->b_map);
        h->Qb = h->Xb = h->rw = NULL;
        h->b_map = NULL;
        return pk_err_set(err, PK_ENOMEM, "out of memory for the border of the Hessian");
    }
    for (size_t i = 0; i < n3; i++)
        h->b_map[i] = -1;
    return PK_OK;
}

/* Can node dof i join the border? Not the fixed node's, not a frozen z, not already in. */
static int border_can_take(const pk_hessian *h, size_t i)
{
    return i < h->n3 && i / 3 != h->bf_fixed && !(h->bf_flat && i % 3 == 2) && h->b_map[i] < 0 &&
           h->n_b < PK_HESSIAN_MAX_BORDER;
}

static void border_add(pk_hessian *h, size_t i)
{
    h->b_map[i] = h->n_b;
    h->b_dof[h->n_b++] = i;
}

static void border_clear(pk_hessian *h)
{
    for (int t = 0; t < h->n_b; t++)
        h->b_map[h->b_dof[t]] = -1;
    h->n_b = 0;
}

/* h->A <- the assembled node block with the fixed node's and the border's rows and columns
 * replaced by the identity (A'). */
static void load_bordered(pk_hessian *h)
{
    size_t n3 = h->n3, nnz = pk_hessian_nnz(h), fixed = h->bf_fixed;
    double *ax = h->A->x;
    memcpy(ax, h->val, nnz * sizeof *ax);
    const sslong *colp = h->A->p, *ri = h->A->i;
    for (size_t j = 0; j < n3; j++)
        for (sslong k = colp[j]; k < colp[j + 1]; k++) {
            size_t i = (size_t)ri[k];
            if (i / 3 == fixed || j / 3 == fixed || h->b_map[i] >= 0 || h->b_map[j] >= 0)
                ax[k] = (i == j) ? 1.0 : 0.0;
        }
}

/* With A' = LL^T proved positive definite: the border columns Qb (K_red on the interior rows),
 * the border block R, X = A'^-1 Qb, the Schur complement R - Qb^T X and its eigenvalues (their
 * signs are the rest of the inertia, Haynsworth), its inverse for the solves, and ln |det|. */
static int border_schur(pk_hessian *h, pk_hessian_inertia *in, pk_err *err)
{
    size_t n3 = h->n3, fixed = h->bf_fixed;
    int nb = h->n_b, nc = h->bf_fix_cell ? 0 : 3, m = nb + nc;
    h->n_bs = m;
    in->n_border = m;
    in->has_border_proof = 1;
    for (int t = 0; t < nb; t++)
        in->border_dof[t] = (long)h->b_dof[t];
    double R[(PK_HESSIAN_MAX_BORDER + 3) * (PK_HESSIAN_MAX_BORDER + 3)];
    memset(R, 0, sizeof R);
    memset(h->Qb, 0, (size_t)m * n3 * sizeof *h->Qb);
    /* -- border columns and block: one pass over the stored upper triangle -- */
    const sslong *colp = h->A->p, *ri = h->A->i;
    double gersh = 0.0; /* ||A'||_2 <= its largest absolute row sum */
    double *rs = h->rw;
    memset(rs, 0, n3 * sizeof *rs);
    for (size_t j = 0; j < n3; j++)
        for (sslong k = colp[j]; k < colp[j + 1]; k++) {
            size_t i = (size_t)ri[k];
            double v = h->val[k];
            if (i / 3 == fixed || j / 3 == fixed)
                continue;
            long bi = h->b_map[i], bj = h->b_map[j];
            if (bi >= 0 && bj >= 0) {
                R[bi * m + bj] = v;
                R[bj * m + bi] = v;
            } else if (bj >= 0) {
                h->Qb[(size_t)bj * n3 + i] += v;
            } else if (bi >= 0) {
                h->Qb[(size_t)bi * n3 + j] += v;
            } else {
                rs[i] += fabs(v);
                if (i != j)
                    rs[j] += fabs(v);
            }
        }
    for (size_t i = 0; i < n3; i++)
        gersh = fmax(gersh, rs[i]);
    gersh = fmax(gersh, 1.0); /* the identity rows */
    for (int c = 0; c < nc; c++) {
        double *q = h->Qb + (size_t)(nb + c) * n3;
        for (size_t i = 0; i < n3; i++) {
            if (i / 3 == fixed)
                continue;
            double v = h->Bc[(size_t)c * n3 + i];
            long bi = h->b_map[i];
            if (bi >= 0) {
                R[bi * m + nb + c] = v;
                R[(nb + c) * m + bi] = v;
            } else {
                q[i] = v;
            }
        }
        for (int d = 0; d < nc; d++)
            R[(nb + c) * m + nb + d] = h->C[c][d];
    }
    /* -- X = A'^-1 Qb: m solves -- */
    double S[(PK_HESSIAN_MAX_BORDER + 3) * (PK_HESSIAN_MAX_BORDER + 3)];
    if (m > 0) {
        cholmod_dense qv = dense_view(h->Qb, n3, (size_t)m);
        cholmod_dense *Xd = cm_solve(CHOLMOD_A, h->L_ll, &qv, &h->cc);
        if (!Xd)
            return cc_error(&h->cc, "solving for the border", err);
        memcpy(h->Xb, Xd->x, (size_t)m * n3 * sizeof *h->Xb);
        cholmod_l_free_dense(&Xd, &h->cc);
    }
    /* -- the Schur block and the round-off model of its entries (docs/hessian.md):
     *    |dS_ab| <= c eps (||A'|| |x_a| |x_b| + |q_a| |x_b|) + eps |R_ab|, c = sqrt(n3) -- */
    double cn = sqrt((double)n3), e2 = 0.0, nR = 0.0;
    double xn[PK_HESSIAN_MAX_BORDER + 3], qn[PK_HESSIAN_MAX_BORDER + 3];
    for (int a = 0; a < m; a++) {
        xn[a] = sqrt(dot(n3, h->Xb + (size_t)a * n3, h->Xb + (size_t)a * n3));
        qn[a] = sqrt(dot(n3, h->Qb + (size_t)a * n3, h->Qb + (size_t)a * n3));
    }
    for (int a = 0; a < m; a++)
        for (int b = 0; b < m; b++) {
            S[a * m + b] = R[a * m + b] - dot(n3, h->Qb + (size_t)a * n3, h->Xb + (size_t)b * n3);
            double e = cn * DBL_EPSILON * (gersh * xn[a] * xn[b] + qn[a] * xn[b]) +
                       DBL_EPSILON * fabs(R[a * m + b]);
            e2 += e * e;
            nR += R[a * m + b] * R[a * m + b];
        }
    for (int a = 0; a < m; a++) /* symmetrise round-off */
        for (int b = a + 1; b < m; b++)
            S[a * m + b] = S[b * m + a] = 0.5 * (S[a * m + b] + S[b * m + a]);
    double w[PK_HESSIAN_MAX_BORDER + 3],
        Z[(PK_HESSIAN_MAX_BORDER + 3) * (PK_HESSIAN_MAX_BORDER + 3)];
    double lnd = factor_logdet(h->L_ll);
    long neg = 0, zero = 0;
    if (m > 0) {
        int rc = pk_dense_eig_sym((size_t)m, S, w, Z, err);
        if (rc != PK_OK)
            return rc;
        double wmax = fmax(fabs(w[0]), fabs(w[m - 1])), wmin = INFINITY;
        /* the eigen solve adds m eps ||S||; a safety factor 10 on the whole model */
        double tol = 10.0 * (sqrt(e2) + (double)m * DBL_EPSILON * wmax);
        for (int a = 0; a < m; a++) {
            wmin = fmin(wmin, fabs(w[a]));
            if (!(fabs(w[a]) > tol))
                zero++;
            else if (w[a] < 0.0)
                neg++;
        }
        in->schur_margin = wmax > 0.0 ? wmin / wmax : 0.0;
        in->schur_tol = wmax > 0.0 ? tol / wmax : INFINITY;
        for (int a = 0; a < m; a++)
            lnd += log(fabs(w[a]));
    } else {
        in->schur_margin = 1.0;
        in->schur_tol = 0.0;
    }
    (void)nR;
    in->n_negative = neg;
    in->n_zero = zero;
    in->is_exact = zero == 0;
    if (zero > 0) {
        in->ln_abs_det = NAN;
        return pk_err_set(err, PK_ENUMERIC,
                          "the Hessian is singular: %ld Schur eigenvalue%s within the round-off "
                          "margin %.3g of zero",
                          zero, zero == 1 ? "" : "s", in->schur_tol);
    }
    /* pdet K = det K_{-f} / det(U_f)^2, det(U_f)^2 = N^-d for the d translations removed */
    double ntr = h->bf_flat ? 2.0 : 3.0;
    in->ln_abs_det = lnd + ntr * log((double)h->n_nodes);
    for (int a = 0; a < m; a++)
        for (int b = 0; b < m; b++) {
            double v = 0.0;
            for (int e = 0; e < m; e++)
                v += Z[a * m + e] * Z[b * m + e] / w[e];
            h->b_inv[a * m + b] = v;
        }
    /* warm up the one-column solve workspace: pk_hessian_solve allocates nothing */
    memset(h->rw, 0, n3 * sizeof *h->rw);
    cholmod_dense bd = dense_view(h->rw, n3, 1);
    if (!cm_solve2(h->L_ll, &bd, &h->wX, &h->wY, &h->wE, &h->cc))
        return cc_error(&h->cc, "solve", err);
    h->bf_state = 1;
    return PK_OK;
}

/* Factorise the assembled K (fixed node removed) with a border: see pk_hessian_factor. */
static int bordered_factor(pk_hessian *h, size_t fixed, const double *hint, int n_hint,
                           pk_hessian_inertia *in, pk_err *err)
{
    memset(in, 0, sizeof *in);
    in->ln_abs_det = NAN;
    long f0 = h->factorizations;
    int rc = border_alloc(h, err);
    if (rc != PK_OK)
        return rc;
    h->cur = NULL;
    h->cur_ok = 0;
    h->bf_state = 0;
    h->bf_fixed = fixed;
    h->bf_flat = h->asm_flat;
    h->bf_fix_cell = h->asm_fix_cell;
    border_clear(h);
    /* -- the first border: the largest node component of each hint -- */
    for (int k = 0; k < n_hint; k++) {
        const double *v = hint + (size_t)k * h->n_dof;
        size_t best = h->n3;
        double vb = 0.0;
        for (size_t i = 0; i < h->n3; i++)
            if (fabs(v[i]) > vb && border_can_take(h, i)) {
                vb = fabs(v[i]);
                best = i;
            }
        if (best < h->n3)
            border_add(h, best);
    }
    /* -- Cholesky of A'; each failure moves its failing column into the border -- */
    h->cc.supernodal = CHOLMOD_SUPERNODAL;
    h->cc.final_ll = 1;
    int proved = 0;
    for (;;) {
        load_bordered(h);
        if (!h->L_ll) {
            h->L_ll = cm_analyze(h->A, &h->cc);
            if (!h->L_ll)
                return cc_error(&h->cc, "symbolic analysis", err);
        }
        cm_factorize(h->A, NULL, h->L_ll, &h->cc);
        h->factorizations++;
        if (h->cc.status < 0)
            return cc_error(&h->cc, "numeric factorisation", err);
        if (h->cc.status != CHOLMOD_NOT_POSDEF) {
            proved = 1;
            break;
        }
        size_t minor = h->L_ll->minor;
        const sslong *perm = h->L_ll->Perm;
        size_t dof = minor < h->n3 ? (perm ? (size_t)perm[minor] : minor) : h->n3;
        if (!border_can_take(h, dof))
            break;
        border_add(h, dof);
    }
    if (proved) {
        rc = border_schur(h, in, err);
        in->factorizations = h->factorizations - f0;
        return rc;
    }
    /* -- the border did not make A' positive definite: the unpivoted LDL^T estimate -- */
    fact_info fi;
    load_system(h, 1, fixed);
    rc = factorize(h, 1, 0.0, &fi, err);
    in->factorizations = h->factorizations - f0;
    if (rc != PK_OK)
        return rc;
    in->n_negative = fi.neg;
    in->n_zero = fi.zero;
    in->is_exact = 0;
    in->n_border = h->asm_fix_cell ? 0 : 3;
    if (h->cur_ok) {
        h->bf_state = 2;
        h->bf_fixed = fixed;
    }
    if (fi.zero > 0)
        return pk_err_set(err, PK_ENUMERIC, "the Hessian is singular (%ld zero pivots of LDL^T)",
                          fi.zero);
    return PK_OK;
}

int pk_hessian_factor(pk_hessian *h, const double *x, const pk_hessian_opts *o, const double *hint,
                      int n_hint, pk_hessian_inertia *in, pk_err *err)
{
    memset(in, 0, sizeof *in);
    in->ln_abs_det = NAN;
    if (pk_hessian_opts_check(o, h->model, err) != PK_OK)
        return PK_EINVAL;
    if (n_hint < 0 || (n_hint > 0 && !hint))
        return pk_err_set(err, PK_EINVAL, "hint count must be >= 0 with non-NULL hints (got %d)",
                          n_hint);
    int rc = assemble(h, x, o->flat, o->fix_cell, err);
    if (rc != PK_OK)
        return rc;
    return bordered_factor(h, o->fixed_node, hint, n_hint, in, err);
}

int pk_hessian_solve(pk_hessian *h, const double *rhs, double *sol, pk_err *err)
{
    size_t n3 = h->n3, fixed = h->bf_fixed;
    if (h->bf_state == 2) { /* the LDL^T fallback */
        memcpy(sol, rhs, h->n_dof * sizeof *sol);
        for (int a = 0; a < 3; a++)
            sol[3 * fixed + a] = 0.0;
        int rc = solve_sys(h, sol, sol, err);
        if (rc != PK_OK)
            return rc;
    } else if (h->bf_state == 1) {
        int nb = h->n_b, m = h->n_bs;
        double t[PK_HESSIAN_MAX_BORDER + 3], yb[PK_HESSIAN_MAX_BORDER + 3];
        for (int a = 0; a < nb; a++)
            t[a] = rhs[h->b_dof[a]];
        for (int c = nb; c < m; c++)
            t[c] = rhs[n3 + (size_t)(c - nb)];
        memcpy(h->rw, rhs, n3 * sizeof *h->rw);
        for (int a = 0; a < 3; a++)
            h->rw[3 * fixed + a] = 0.0;
        for (int a = 0; a < nb; a++)
            h->rw[h->b_dof[a]] = 0.0;
        if (h->bf_flat)
            for (size_t i = 0; i < h->n_nodes; i++)
                h->rw[3 * i + 2] = 0.0;
        cholmod_dense bd = dense_view(h->rw, n3, 1);
        if (!cm_solve2(h->L_ll, &bd, &h->wX, &h->wY, &h->wE, &h->cc))
            return cc_error(&h->cc, "solve", err);
        const double *y = h->wX->x;
        for (int a = 0; a < m; a++)
            t[a] -= dot(n3, h->Qb + (size_t)a * n3, y);
        for (int a = 0; a < m; a++) {
            double v = 0.0;
            for (int b = 0; b < m; b++)
                v += h->b_inv[a * m + b] * t[b];
            yb[a] = v;
        }
        memcpy(sol, y, n3 * sizeof *sol);
        for (int a = 0; a < m; a++) {
            const double *xa = h->Xb + (size_t)a * n3;
            for (size_t i = 0; i < n3; i++)
                sol[i] -= xa[i] * yb[a];
        }
        for (int a = 0; a < nb; a++)
            sol[h->b_dof[a]] = yb[a];
        for (int c = 0; c < 3; c++)
            sol[n3 + c] = h->bf_fix_cell ? 0.0 : yb[nb + c];
    } else {
        return pk_err_set(err, PK_EINVAL,
                          "no usable factorisation (call pk_hessian_factor first; a singular one, "
                          "or any later check or Newton run, leaves none)");
    }
    for (int a = 0; a < 3; a++)
        sol[3 * fixed + a] = 0.0;
    if (h->bf_flat)
        for (size_t i = 0; i < h->n_nodes; i++)
            sol[3 * i + 2] = 0.0;
    if (h->bf_fix_cell)
        sol[n3] = sol[n3 + 1] = sol[n3 + 2] = 0.0;
    return PK_OK;
}

int pk_hessian_apply(const pk_hessian *h, const double *v, double *Kv, pk_err *err)
{
    if (!h->has_assembly)
        return pk_err_set(err, PK_EINVAL, "no Hessian assembled yet");
    size_t n3 = h->n3;
    const sslong *colp = h->A->p, *ri = h->A->i;
    memset(Kv, 0, h->n_dof * sizeof *Kv);
    for (size_t j = 0; j < n3; j++)
        for (sslong k = colp[j]; k < colp[j + 1]; k++) {
            size_t i = (size_t)ri[k];
            double a = h->val[k];
            Kv[i] += a * v[j];
            if (i != j)
                Kv[j] += a * v[i];
        }
    for (int c = 0; c < 3; c++) {
        const double *b = h->Bc + (size_t)c * n3;
        double s = 0.0;
        for (size_t i = 0; i < n3; i++) {
            Kv[i] += b[i] * v[n3 + c];
            s += b[i] * v[i];
        }
        for (int d = 0; d < 3; d++)
            s += h->C[c][d] * v[n3 + d];
        Kv[n3 + c] = s;
    }
    return PK_OK;
}

/* -- eigenvalue estimates -- */

typedef struct {
    pk_hessian *h;
    int flat, fix_cell, reduced;
    size_t fixed;
} op_ctx;

/* Project onto the complement of the translations and of the frozen variables. */
static void proj_full(void *vctx, double *v)
{
    const op_ctx *c = vctx;
    size_t nn = c->h->n_nodes, n3 = c->h->n3;
    double mean[3] = {0, 0, 0};
    for (size_t i = 0; i < nn; i++)
        for (int a = 0; a < 3; a++)
            mean[a] += v[3 * i + a];
    for (int a = 0; a < 3; a++)
        mean[a] /= (double)nn;
    for (size_t i = 0; i < nn; i++)
        for (int a = 0; a < 3; a++)
            v[3 * i + a] = (a == 2 && c->flat) ? 0.0 : v[3 * i + a] - mean[a];
    if (c->fix_cell)
        v[n3] = v[n3 + 1] = v[n3 + 2] = 0.0;
}

/* out = P (K - shift)^-1 P in. With the reduced (fixed-node) factorisation at shift 0, the
 * solution with the fixed node's entries at zero solves K y = b for b orthogonal to the
 * translations, and its projection is the pseudo-inverse applied to b. */
static int op_full(void *vctx, const double *in, double *out, pk_err *err)
{
    op_ctx *c = vctx;
    memcpy(out, in, c->h->n_dof * sizeof *out);
    if (c->reduced)
        for (int a = 0; a < 3; a++)
            out[3 * c->fixed + a] = 0.0;
    int rc = solve_sys(c->h, out, out, err);
    if (rc != PK_OK)
        return rc;
    proj_full(c, out);
    return PK_OK;
}

void pk_hessian_mode_signs(const pk_model *m, const double *z, size_t stride, double floor,
                           signed char *signs)
{
    size_t nn = pk_model_n_nodes(m), ni = pk_model_n_impurities(m);
    double mean = 0.0, zmax = 0.0, all_max = 0.0;
    for (size_t i = 0; i < nn; i++)
        mean += z[i * stride];
    mean /= (double)nn;
    for (size_t i = 0; i < nn; i++)
        all_max = fmax(all_max, fabs(z[i * stride] - mean));
    for (size_t q = 0; q < ni; q++)
        zmax = fmax(zmax, fabs(z[pk_model_impurity_node(m, q) * stride] - mean));
    /* a field that vanishes at the impurities (an in-plane mode) has no signs */
    int none = !(zmax > 1e-6 * all_max);
    int flip = 0, first = 1;
    for (size_t q = 0; q < ni; q++) {
        double v = z[pk_model_impurity_node(m, q) * stride] - mean;
        signed char s = (none || !(fabs(v) > floor * zmax)) ? 0 : (v > 0.0 ? 1 : -1);
        if (s != 0 && first) {
            flip = s < 0;
            first = 0;
        }
        signs[q] = flip ? (signed char)-s : s;
    }
}

static void sort_ascending(int n, double *v, double *w)
{
    for (int a = 1; a < n; a++) {
        double t = v[a], tw = w[a];
        int b = a;
        while (b > 0 && v[b - 1] > t) {
            v[b] = v[b - 1];
            w[b] = w[b - 1];
            b--;
        }
        v[b] = t;
        w[b] = tw;
    }
}

/* Lanczos at shift sigma with the current factorisation; fills the eigenvalue fields of res. */
static int eigen_at(pk_hessian *h, op_ctx *ctx, double sigma, const pk_hessian_opts *o,
                    pk_hessian_result *res, double *mode, pk_err *err)
{
    size_t n_frozen = 3 + (o->flat ? h->n_nodes - 1 : 0) + (o->fix_cell ? 3 : 0);
    size_t n_eff = h->n_dof > n_frozen ? h->n_dof - n_frozen : 0;
    lanczos_out lo;
    int rc = lanczos(h->n_dof, n_eff, op_full, proj_full, ctx, o->n_eigen, o->lanczos_steps,
                     o->eig_rtol, mode, &lo, err);
    if (rc != PK_OK)
        return rc;
    res->n_eigen = lo.n_found;
    res->shift = sigma;
    res->lanczos_steps = lo.steps;
    /* the lowest eigenvalue is the one that matters; the others carry their residual bounds */
    res->eigen_converged =
        lo.n_found > 0 && (lo.converged || lo.resid[0] <= o->eig_rtol * fabs(lo.theta[0]));
    for (int a = 0; a < lo.n_found; a++) {
        double th = lo.theta[a];
        res->eigen[a] = sigma + 1.0 / th;
        /* a residual r of the inverse moves 1/theta by about r/theta^2 */
        res->eigen_resid[a] = lo.resid[a] / (th * th);
    }
    sort_ascending(res->n_eigen, res->eigen, res->eigen_resid);
    return PK_OK;
}

int pk_hessian_check(pk_hessian *h, const double *x, const pk_hessian_opts *o,
                     pk_hessian_result *res, double *mode, signed char *mode_signs, pk_err *err)
{
    memset(res, 0, sizeof *res);
    res->index = -1;
    res->failed_dof = -1;
    if (pk_hessian_opts_check(o, h->model, err) != PK_OK)
        return PK_EINVAL;
    long f0 = h->factorizations;
    double t0 = now_seconds();
    int rc = assemble(h, x, o->flat, o->fix_cell, err);
    if (rc != PK_OK)
        return rc;
    double t1 = now_seconds();
    res->seconds_assemble = t1 - t0;

    /* -- the proof: Cholesky of the reduced Hessian -- */
    fact_info fi;
    load_system(h, 1, o->fixed_node);
    rc = factorize(h, 0, 0.0, &fi, err);
    if (rc != PK_OK)
        return rc;
    res->failed_dof = fi.failed_dof;
    if (fi.posdef) {
        res->is_minimum = 1;
        res->index = 0;
    } else if (o->want_index) {
        if (fi.have_inertia) { /* A positive definite, S not: exact from the 3x3 */
            res->index = fi.neg;
            res->n_zero_pivots = fi.zero;
        } else {
            fact_info fl;
            rc = factorize(h, 1, 0.0, &fl, err);
            if (rc != PK_OK)
                return rc;
            res->index = fl.neg;
            res->n_zero_pivots = fl.zero;
            res->index_is_estimate = 1;
        }
    }
    double t2 = now_seconds();
    res->seconds_factor = t2 - t1;

    /* -- the lowest eigenvalues -- */
    if (o->n_eigen > 0) {
        op_ctx ctx = {h, o->flat, o->fix_cell, 1, o->fixed_node};
        if (res->is_minimum) {
            /* the proof's reduced LL^T at shift 0 is still current: the operator is K^+ on the
             * complement of the translations */
            rc = eigen_at(h, &ctx, 0.0, o, res, mode, err);
        } else {
            /* find sigma < lambda_min: K - sigma positive definite, proved by Cholesky. The
             * first try, 1e-3 of the stiffest diagonal entry, is below the soft (bending) modes
             * of a saddle near threshold; factors of 4 reach any lambda_min in a few tries */
            load_system(h, 0, o->fixed_node);
            ctx.reduced = 0;
            double sigma = -1e-3 * h->diag_max;
            int found = 0;
            for (int k = 0; k < 40 && rc == PK_OK; k++, sigma *= 4.0) {
                rc = factorize(h, 0, -sigma, &fi, err);
                if (rc == PK_OK && fi.posdef) {
                    found = 1;
                    break;
                }
            }
            if (rc != PK_OK)
                return rc;
            if (found)
                rc = eigen_at(h, &ctx, sigma, o, res, mode, err);
            /* closer to lambda_min the inverse separates it better: refine once */
            if (rc == PK_OK && found && res->n_eigen > 0 && !res->eigen_converged) {
                double lam = res->eigen[0];
                double s2 = lam - 0.5 * fabs(lam);
                if (s2 > sigma) {
                    rc = factorize(h, 0, -s2, &fi, err);
                    if (rc == PK_OK && fi.posdef)
                        rc = eigen_at(h, &ctx, s2, o, res, mode, err);
                    else if (rc == PK_OK) { /* back to the proved shift */
                        rc = factorize(h, 0, -sigma, &fi, err);
                    }
                }
            }
        }
        if (rc != PK_OK)
            return rc;
        if (mode && mode_signs && res->n_eigen > 0)
            pk_hessian_mode_signs(h->model, mode + 2, 3, o->sign_floor, mode_signs);
    } else if (mode_signs) {
        memset(mode_signs, 0, pk_model_n_impurities(h->model));
    }
    res->seconds_eigen = now_seconds() - t2;
    res->factorizations = h->factorizations - f0;
    return PK_OK;
}

/* -- Newton polishing -- */

pk_newton_opts pk_newton_opts_default(void)
{
    pk_newton_opts o;
    memset(&o, 0, sizeof o);
    o.grad_tol = 1e-12;
    o.max_iter = 50;
    o.max_step = 0.1;
    o.armijo = 1e-4;
    o.max_halvings = 40;
    o.shift0 = 1e-6;
    return o;
}

int pk_newton_opts_check(const pk_newton_opts *o, const pk_model *m, pk_err *err)
{
    if (!(o->grad_tol > 0.0) || !isfinite(o->grad_tol))
        return pk_err_set(err, PK_EINVAL, "Newton gradient tolerance must be > 0 (got %g)",
                          o->grad_tol);
    if (o->max_iter < 0)
        return pk_err_set(err, PK_EINVAL, "Newton iteration cap must be >= 0 (got %d)",
                          o->max_iter);
    if (!(o->max_step > 0.0) || !isfinite(o->max_step))
        return pk_err_set(err, PK_EINVAL, "Newton step limit must be > 0 (got %g)", o->max_step);
    if (!(o->armijo > 0.0 && o->armijo < 0.5))
        return pk_err_set(err, PK_EINVAL, "Armijo constant must be in (0, 0.5) (got %g)",
                          o->armijo);
    if (o->max_halvings < 1)
        return pk_err_set(err, PK_EINVAL, "line-search halvings must be >= 1 (got %d)",
                          o->max_halvings);
    if (!(o->shift0 > 0.0) || !isfinite(o->shift0))
        return pk_err_set(err, PK_EINVAL, "initial shift must be > 0 (got %g)", o->shift0);
    if (o->fixed_node >= pk_model_n_nodes(m))
        return pk_err_set(err, PK_EINVAL, "fixed node %zu out of range (model has %zu nodes)",
                          o->fixed_node, pk_model_n_nodes(m));
    return PK_OK;
}

static void mask_grad(const pk_hessian *h, int flat, int fix_cell, double *g)
{
    if (flat)
        for (size_t i = 0; i < h->n_nodes; i++)
            g[3 * i + 2] = 0.0;
    if (fix_cell)
        g[h->n3] = g[h->n3 + 1] = g[h->n3 + 2] = 0.0;
}

static double max_abs(size_t n, const double *v)
{
    double m = 0.0;
    for (size_t i = 0; i < n; i++) {
        double a = fabs(v[i]);
        if (!(a <= m))
            m = a; /* NaN propagates */
    }
    return m;
}

int pk_hessian_newton(pk_hessian *h, double *x, const pk_newton_opts *o, pk_newton_result *res,
                      pk_err *err)
{
    memset(res, 0, sizeof *res);
    if (pk_newton_opts_check(o, h->model, err) != PK_OK)
        return PK_EINVAL;
    double t0 = now_seconds();
    long f0 = h->factorizations;
    size_t n = h->n_dof;
    double *g = h->gr, *xt = h->xt, *gt = h->gt, *p = h->p;
    if (o->flat)
        for (size_t i = 0; i < h->n_nodes; i++)
            x[3 * i + 2] = 0.0;
    pk_energy_parts parts;
    double e = pk_energy_eval(h->ev, x, g, &parts);
    res->evaluations = 1;
    mask_grad(h, o->flat, o->fix_cell, g);
    double gmax = max_abs(n, g);
    double mu_last = 0.0;
    int rc = PK_OK, no_progress = 0;
    res->stop = PK_STOP_MAXEVAL;
    for (int it = 0;; it++) {
        if (!isfinite(e) || !isfinite(gmax)) {
            res->stop = PK_STOP_NONFINITE;
            break;
        }
        if (gmax <= o->grad_tol) {
            res->stop = PK_STOP_CONVERGED;
            break;
        }
        if (it >= o->max_iter) {
            res->stop = PK_STOP_MAXEVAL;
            break;
        }
        rc = assemble(h, x, o->flat, o->fix_cell, err);
        if (rc == PK_ENUMERIC) {
            rc = PK_OK;
            res->stop = PK_STOP_NONFINITE;
            break;
        }
        if (rc != PK_OK)
            break;
        load_system(h, 1, o->fixed_node);
        fact_info fi;
        rc = factorize(h, 0, 0.0, &fi, err);
        if (rc != PK_OK)
            break;
        res->last_posdef = fi.posdef;
        if (!fi.posdef) {
            /* Levenberg-Marquardt safeguard: the smallest tried shift that makes the system
             * positive definite, starting a little below the last one that worked. Doubling keeps
             * the shift within a factor 2 of -lambda_min, so that a step away from a saddle
             * grows the unstable component by a factor of at least 2 */
            double mu = mu_last > 0.0 ? 0.5 * mu_last : o->shift0 * h->diag_max;
            int ok = 0;
            for (int k = 0; k < 200 && rc == PK_OK; k++, mu *= 2.0) {
                rc = factorize(h, 0, mu, &fi, err);
                if (rc == PK_OK && fi.posdef) {
                    ok = 1;
                    break;
                }
            }
            if (rc != PK_OK)
                break;
            if (!ok) {
                res->stop = PK_STOP_STALLED;
                break;
            }
            mu_last = mu;
            res->n_shifted++;
        } else {
            mu_last = 0.0;
        }
        for (size_t i = 0; i < n; i++)
            p[i] = -g[i];
        for (int a = 0; a < 3; a++)
            p[3 * o->fixed_node + a] = 0.0;
        rc = solve_sys(h, p, p, err);
        if (rc != PK_OK)
            break;
        mask_grad(h, o->flat, o->fix_cell, p);
        double pmax = max_abs(n, p);
        if (pmax > o->max_step)
            for (size_t i = 0; i < n; i++)
                p[i] *= o->max_step / pmax;
        double slope = dot(n, g, p);
        /* -- backtracking; inside the round-off of E, the gradient decides -- */
        double noise = 64.0 * DBL_EPSILON * (fabs(parts.stretch) + fabs(parts.bend));
        double alpha = 1.0, et = 0.0, gtmax = 0.0;
        pk_energy_parts pt;
        int accepted = 0;
        for (int k = 0; k < o->max_halvings; k++, alpha *= 0.5) {
            for (size_t i = 0; i < n; i++)
                xt[i] = x[i] + alpha * p[i];
            et = pk_energy_eval(h->ev, xt, gt, &pt);
            res->evaluations++;
            mask_grad(h, o->flat, o->fix_cell, gt);
            gtmax = max_abs(n, gt);
            if (!isfinite(et) || !isfinite(gtmax))
                continue;
            if (et <= e + o->armijo * alpha * slope || (et <= e + noise && gtmax < gmax)) {
                accepted = 1;
                break;
            }
        }
        if (!accepted) {
            res->stop = PK_STOP_STALLED;
            break;
        }
        /* the round-off floor of the gradient: steps inside the noise of E that no longer
         * halve the gradient; two in a row end the iteration */
        int in_noise = fabs(et - e) <= noise;
        no_progress = (in_noise && gtmax > 0.5 * gmax) ? no_progress + 1 : 0;
        memcpy(x, xt, n * sizeof *x);
        memcpy(g, gt, n * sizeof *g);
        e = et;
        parts = pt;
        gmax = gtmax;
        res->iterations = it + 1;
        if (no_progress >= 2 && !(gmax <= o->grad_tol)) {
            res->stop = PK_STOP_STALLED;
            break;
        }
    }
    res->converged = res->stop == PK_STOP_CONVERGED;
    res->energy = e;
    res->parts = parts;
    pk_grad_max(h->model, g, &res->max_grad_nodes, &res->max_grad_cell);
    res->max_grad = fmax(res->max_grad_nodes, res->max_grad_cell);
    res->factorizations = h->factorizations - f0;
    res->seconds = now_seconds() - t0;
    return rc;
}

/* -- the out-of-plane pencil kt*B + S of a flat state -- */

struct pk_hessian_zz {
    const pk_model *model;
    size_t n, fixed;
    node_graph g;
    cholmod_common cc;
    int cc_started;
    cholmod_sparse *A;
    double *bend, *stretch;
    cholmod_factor *L;
    cholmod_factor *L_ldl;
    double *tmp;
    long factorizations;
};

pk_hessian_zz *pk_hessian_zz_create(const pk_model *m, const double *x, size_t fixed_node,
                                    pk_err *err)
{
    size_t nn = pk_model_n_nodes(m);
    if (fixed_node >= nn) {
        pk_err_set(err, PK_EINVAL, "fixed node %zu out of range (model has %zu nodes)", fixed_node,
                   nn);
        return NULL;
    }
    for (size_t i = 0; i < nn; i++)
        if (x[3 * i + 2] != 0.0) {
            pk_err_set(err, PK_EINVAL,
                       "the out-of-plane pencil needs a flat state (node %zu has z = %g)", i,
                       x[3 * i + 2]);
            return NULL;
        }
    face_ws fw;
    memset(&fw, 0, sizeof fw);
    pk_hessian_zz *p = calloc(1, sizeof *p);
    if (!p)
        goto oom;
    p->model = m;
    p->n = nn;
    p->fixed = fixed_node;
    if (graph_build(m->mesh, &p->g) != PK_OK || face_ws_alloc(&fw, m->mesh->n_faces) != PK_OK)
        goto oom;
    cc_init(&p->cc);
    p->cc_started = 1;
    p->A = pattern_alloc(&p->g, 0, &p->cc);
    if (!p->A) {
        cc_error(&p->cc, "allocating the pencil pattern", err);
        goto fail;
    }
    size_t nnz = (size_t)((sslong *)p->A->p)[nn];
    p->bend = calloc(nnz, sizeof *p->bend);
    p->stretch = calloc(nnz, sizeof *p->stretch);
    p->tmp = malloc(nn * sizeof *p->tmp);
    if (!p->bend || !p->stretch || !p->tmp)
        goto oom;
    sink s;
    memset(&s, 0, sizeof s);
    s.g = &p->g;
    s.colp = p->A->p;
    s.zz = 1;
    s.val = p->bend;
    pk_params par = m->params;
    assemble_terms(m, x, 0.0, 1.0, &fw, &s);
    s.val = p->stretch;
    assemble_terms(m, x, par.k, 0.0, &fw, &s);
    face_ws_free(&fw);
    for (size_t i = 0; i < nnz; i++)
        if (!isfinite(p->bend[i]) || !isfinite(p->stretch[i])) {
            pk_err_set(err, PK_ENUMERIC, "the out-of-plane pencil has non-finite entries");
            goto fail;
        }
    return p;
oom:
    pk_err_set(err, PK_ENOMEM, "out of memory creating the out-of-plane pencil");
fail:
    face_ws_free(&fw);
    pk_hessian_zz_destroy(p);
    return NULL;
}

void pk_hessian_zz_destroy(pk_hessian_zz *p)
{
    if (!p)
        return;
    if (p->cc_started) {
        cholmod_l_free_factor(&p->L, &p->cc);
        cholmod_l_free_factor(&p->L_ldl, &p->cc);
        cholmod_l_free_sparse(&p->A, &p->cc);
        cholmod_l_finish(&p->cc);
    }
    graph_free(&p->g);
    free(p->bend);
    free(p->stretch);
    free(p->tmp);
    free(p);
}

long pk_hessian_zz_factorizations(const pk_hessian_zz *p)
{
    return p->factorizations;
}

static void zz_load(pk_hessian_zz *p, double kt)
{
    size_t n = p->n;
    const sslong *colp = p->A->p, *ri = p->A->i;
    double *ax = p->A->x;
    for (size_t j = 0; j < n; j++)
        for (sslong k = colp[j]; k < colp[j + 1]; k++) {
            size_t i = (size_t)ri[k];
            if (i == p->fixed || j == p->fixed)
                ax[k] = i == j ? 1.0 : 0.0;
            else
                ax[k] = kt * p->bend[k] + p->stretch[k];
        }
}

/* Factorise kt*B + S with the fixed node's row and column replaced by the identity. */
static int zz_factorize(pk_hessian_zz *p, double kt, int *is_posdef, pk_err *err)
{
    if (!isfinite(kt))
        return pk_err_set(err, PK_EINVAL, "kappa_tilde must be finite (got %g)", kt);
    zz_load(p, kt);
    p->cc.supernodal = CHOLMOD_SUPERNODAL;
    p->cc.final_ll = 1;
    if (!p->L) {
        p->L = cm_analyze(p->A, &p->cc);
        if (!p->L)
            return cc_error(&p->cc, "symbolic analysis of the pencil", err);
    }
    cm_factorize(p->A, NULL, p->L, &p->cc);
    p->factorizations++;
    if (p->cc.status < 0)
        return cc_error(&p->cc, "factorising the pencil", err);
    *is_posdef = p->cc.status != CHOLMOD_NOT_POSDEF;
    return PK_OK;
}

int pk_hessian_zz_is_posdef(pk_hessian_zz *p, double kappa_tilde, int *is_posdef, pk_err *err)
{
    return zz_factorize(p, kappa_tilde, is_posdef, err);
}

int pk_hessian_zz_inertia(pk_hessian_zz *p, double kappa_tilde, long *n_negative, pk_err *err)
{
    if (!isfinite(kappa_tilde))
        return pk_err_set(err, PK_EINVAL, "kappa_tilde must be finite (got %g)", kappa_tilde);
    zz_load(p, kappa_tilde);
    p->cc.supernodal = CHOLMOD_SIMPLICIAL;
    p->cc.final_ll = 0;
    if (!p->L_ldl) {
        p->L_ldl = cm_analyze(p->A, &p->cc);
        if (!p->L_ldl)
            return cc_error(&p->cc, "symbolic analysis of the pencil (LDL^T)", err);
    }
    cm_factorize(p->A, NULL, p->L_ldl, &p->cc);
    p->factorizations++;
    if (p->cc.status < 0)
        return cc_error(&p->cc, "LDL^T of the pencil", err);
    const sslong *lp = p->L_ldl->p;
    const double *lx = p->L_ldl->x;
    long neg = 0;
    for (size_t j = 0; j < p->n; j++)
        neg += !(lx[lp[j]] > 0.0); /* a zero pivot counts with the unstable side */
    *n_negative = neg;
    return PK_OK;
}

typedef struct {
    pk_hessian_zz *p;
} zz_ctx;

static void proj_mean(void *vctx, double *v)
{
    const zz_ctx *c = vctx;
    size_t n = c->p->n;
    double mean = 0.0;
    for (size_t i = 0; i < n; i++)
        mean += v[i];
    mean /= (double)n;
    for (size_t i = 0; i < n; i++)
        v[i] -= mean;
}

static int op_zz(void *vctx, const double *in, double *out, pk_err *err)
{
    zz_ctx *c = vctx;
    pk_hessian_zz *p = c->p;
    memcpy(p->tmp, in, p->n * sizeof *p->tmp);
    p->tmp[p->fixed] = 0.0;
    cholmod_dense bd = dense_view(p->tmp, p->n, 1);
    cholmod_dense *yd = cm_solve(CHOLMOD_A, p->L, &bd, &p->cc);
    if (!yd)
        return cc_error(&p->cc, "solve with the pencil", err);
    memcpy(out, yd->x, p->n * sizeof *out);
    cholmod_l_free_dense(&yd, &p->cc);
    proj_mean(c, out);
    return PK_OK;
}

int pk_hessian_zz_lowest(pk_hessian_zz *p, double kappa_tilde, int n_steps, double *lambda,
                         double *mode, pk_err *err)
{
    int pd = 0;
    int rc = zz_factorize(p, kappa_tilde, &pd, err);
    if (rc != PK_OK)
        return rc;
    if (!pd)
        return pk_err_set(err, PK_EINVAL,
                          "kt*B + S is not positive definite at kappa_tilde = %.10g", kappa_tilde);
    zz_ctx ctx = {p};
    lanczos_out lo;
    /* the residual tolerance of the mode: 1e-10 of the inverse's largest value */
    rc = lanczos(p->n, p->n - 1, op_zz, proj_mean, &ctx, 1, n_steps > 0 ? n_steps : 40, 1e-10, mode,
                 &lo, err);
    if (rc != PK_OK)
        return rc;
    *lambda = lo.n_found > 0 ? 1.0 / lo.theta[0] : NAN;
    return PK_OK;
}
