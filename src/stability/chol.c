/* The one CHOLMOD context of the stability part: matrix on a node-graph pattern, supernodal LL^T
 * and simplicial LDL^T with reused symbolic analyses, solves, pivots, log-determinants
 * (chol_internal.h). The only file of the library that includes cholmod.h. */
#include "stability/chol_internal.h"

#include <cholmod.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "stability/hessian_internal.h"
#include "util/threads_internal.h"

typedef SuiteSparse_long sslong;
/* the pattern is handed out as long: the same type */
_Static_assert(sizeof(SuiteSparse_long) == sizeof(long), "SuiteSparse_long is long");

struct hs_chol {
    cholmod_common cc;
    int cc_started;
    cholmod_sparse *A;
    cholmod_factor *L[2];        /* HS_LL, HS_LDL */
    cholmod_dense *wX, *wY, *wE; /* workspace of the one-column solves */
};

/* Debian's CHOLMOD (SuiteSparse 5) wraps copies inside its supernodal factorisation (zeroing L,
 * scattering A into each supernode) in OpenMP loops with a compiled-in num_threads(4). On a
 * 2-core machine those regions fork 4 threads per supernode, and their spinning costs more than
 * the copies: on a shared machine the R = 96 factorisation took 1.7-4.3 s with them and
 * 0.9-1.5 s without (OpenBLAS 1 or 2 threads; docs/hessian.md). The parallel work that matters
 * is in the BLAS. So every CHOLMOD call runs with OpenMP parallel regions disabled for the
 * calling thread (libgomp's max-active-levels is a per-thread setting), restored afterwards; the
 * loops are plain copies, so the factors are the same (the switch: src/util/threads.c). */

static int cc_error(const cholmod_common *cc, const char *what, pk_err *err)
{
    if (cc->status == CHOLMOD_OUT_OF_MEMORY)
        return pk_err_set(err, PK_ENOMEM, "out of memory in CHOLMOD (%s)", what);
    return pk_err_set(err, PK_ELIB, "CHOLMOD failed in %s (status %d)", what, cc->status);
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

hs_chol *hs_chol_create(const node_graph *g, int blocks, pk_err *err)
{
    hs_chol *c = calloc(1, sizeof *c);
    if (!c) {
        pk_err_set(err, PK_ENOMEM, "out of memory creating the CHOLMOD context");
        return NULL;
    }
    cholmod_l_start(&c->cc);
    c->cc_started = 1;
    c->cc.print = 0;            /* the library never prints */
    c->cc.error_handler = NULL; /* errors come back through cc.status */
    size_t n = g->n, bs = blocks ? 3 : 1;
    size_t nnz = 0;
    for (size_t j = 0; j < n; j++)
        nnz += blocks ? 9 * graph_n_lower(g, j) + 6 : graph_n_lower(g, j) + 1;
    c->A = cholmod_l_allocate_sparse(bs * n, bs * n, nnz, 1, 1, 1, CHOLMOD_REAL, &c->cc);
    if (!c->A) {
        cc_error(&c->cc, "allocating the matrix pattern", err);
        hs_chol_destroy(c);
        return NULL;
    }
    sslong *p = c->A->p, *ri = c->A->i, k = 0;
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
    memset(c->A->x, 0, nnz * sizeof(double));
    return c;
}

void hs_chol_destroy(hs_chol *c)
{
    if (!c)
        return;
    if (c->cc_started) {
        cholmod_l_free_dense(&c->wX, &c->cc);
        cholmod_l_free_dense(&c->wY, &c->cc);
        cholmod_l_free_dense(&c->wE, &c->cc);
        cholmod_l_free_factor(&c->L[HS_LL], &c->cc);
        cholmod_l_free_factor(&c->L[HS_LDL], &c->cc);
        cholmod_l_free_sparse(&c->A, &c->cc);
        cholmod_l_finish(&c->cc);
    }
    free(c);
}

size_t hs_chol_n(const hs_chol *c)
{
    return c->A->nrow;
}

size_t hs_chol_nnz(const hs_chol *c)
{
    return (size_t)((const sslong *)c->A->p)[c->A->ncol];
}

const long *hs_chol_colp(const hs_chol *c)
{
    return c->A->p;
}

const long *hs_chol_rowi(const hs_chol *c)
{
    return c->A->i;
}

double *hs_chol_values(hs_chol *c)
{
    return c->A->x;
}

int hs_chol_factor(hs_chol *c, int kind, double shift, hs_chol_info *info, pk_err *err)
{
    info->posdef = 0;
    info->minor_dof = -1;
    cholmod_factor **L = &c->L[kind];
    c->cc.supernodal = kind == HS_LDL ? CHOLMOD_SIMPLICIAL : CHOLMOD_SUPERNODAL;
    c->cc.final_ll = kind == HS_LDL ? 0 : 1;
    int lv = pk_omp_levels_off();
    if (!*L)
        *L = cholmod_l_analyze(c->A, &c->cc);
    if (*L) {
        /* cholmod_l_factorize is this with beta = 0 */
        double beta[2] = {shift, 0.0};
        cholmod_l_factorize_p(c->A, beta, NULL, 0, *L, &c->cc);
    }
    pk_omp_levels_restore(lv);
    if (!*L)
        return cc_error(&c->cc, "symbolic analysis", err);
    /* cholmod_factorize returns TRUE on a non-positive pivot: read the status */
    if (c->cc.status < 0)
        return cc_error(&c->cc, "numeric factorisation", err);
    int not_posdef = c->cc.status == CHOLMOD_NOT_POSDEF;
    info->posdef = !not_posdef;
    size_t n = c->A->nrow, minor = (*L)->minor;
    if (minor < n) {
        const sslong *perm = (*L)->Perm;
        info->minor_dof = perm ? (long)perm[minor] : (long)minor;
    }
    return PK_OK;
}

void hs_chol_ldl_pivots(const hs_chol *c, long *neg, long *zero, int *stopped)
{
    const cholmod_factor *L = c->L[HS_LDL];
    *neg = *zero = 0;
    *stopped = 0;
    if (!L)
        return;
    /* simplicial LDL^T: D(j) is the first entry of column j (permuted order) */
    const sslong *lp = L->p;
    const double *lx = L->x;
    for (size_t j = 0; j < L->n; j++) {
        double d = lx[lp[j]];
        if (d < 0.0)
            (*neg)++;
        else if (!(d > 0.0))
            (*zero)++;
    }
    *stopped = L->minor < L->n;
}

double hs_chol_logdet(const hs_chol *c, int kind)
{
    const cholmod_factor *L = c->L[kind];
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

size_t hs_chol_factor_nnz(const hs_chol *c)
{
    const cholmod_factor *L = c->L[HS_LL];
    if (!L)
        return 0;
    return L->is_super ? L->xsize : (size_t)L->nzmax;
}

int hs_chol_solve(hs_chol *c, int kind, const double *B, size_t ncol, double *X, pk_err *err)
{
    size_t n = c->A->nrow;
    /* read only: cholmod_l_solve takes a non-const view (through uintptr_t, as -Wcast-qual asks) */
    cholmod_dense bv = dense_view((double *)(uintptr_t)B, n, ncol);
    int lv = pk_omp_levels_off();
    cholmod_dense *Xd = cholmod_l_solve(CHOLMOD_A, c->L[kind], &bv, &c->cc);
    pk_omp_levels_restore(lv);
    if (!Xd)
        return cc_error(&c->cc, "solve", err);
    memcpy(X, Xd->x, n * ncol * sizeof *X);
    cholmod_l_free_dense(&Xd, &c->cc);
    return PK_OK;
}

int hs_chol_solve_cols(hs_chol *c, int kind, double *b, size_t ncol, const double **x, pk_err *err)
{
    cholmod_dense bv = dense_view(b, c->A->nrow, ncol);
    int lv = pk_omp_levels_off();
    /* cholmod_l_solve is this with fresh handles */
    int ok =
        cholmod_l_solve2(CHOLMOD_A, c->L[kind], &bv, NULL, &c->wX, NULL, &c->wY, &c->wE, &c->cc);
    pk_omp_levels_restore(lv);
    if (!ok)
        return cc_error(&c->cc, "solve", err);
    *x = c->wX->x;
    return PK_OK;
}

int hs_chol_solve1(hs_chol *c, int kind, double *b, const double **x, pk_err *err)
{
    return hs_chol_solve_cols(c, kind, b, 1, x, err);
}
