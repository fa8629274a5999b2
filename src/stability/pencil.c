/* The out-of-plane pencil kt*B + S of a flat state (paper Sec. II.B): at z = 0 the Hessian's
 * z block, whose loss of positive definiteness as kt falls is the buckling threshold; used by
 * threshold.c. */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "stability/hessian_internal.h"
#include "stability/pencil_internal.h"

/* -- the out-of-plane pencil kt*B + S of a flat state -- */

struct pk_hessian_zz {
    const pk_model *model;
    size_t n, fixed;
    node_graph g;
    hs_chol *ch; /* kt*B + S with the fixed node replaced, and its factors */
    double *bend, *stretch;
    double *tmp;
    long factorizations;
    /* the border of the exact inertia (allocated on its first use): b_map[i] = the border index
     * of node i or -1; Qb, Xb: PK_HESSIAN_MAX_BORDER columns of n; rs: n row sums */
    long *b_map;
    size_t b_node[PK_HESSIAN_MAX_BORDER];
    int n_b, use_border;
    double *Qb, *Xb, *rs;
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
    if (hs_graph_build(m->mesh, &p->g) != PK_OK || hs_face_ws_alloc(&fw, m->mesh->n_faces) != PK_OK)
        goto oom;
    p->ch = hs_chol_create(&p->g, 0, err);
    if (!p->ch)
        goto fail;
    size_t nnz = hs_chol_nnz(p->ch);
    p->bend = calloc(nnz, sizeof *p->bend);
    p->stretch = calloc(nnz, sizeof *p->stretch);
    p->tmp = malloc(nn * sizeof *p->tmp);
    if (!p->bend || !p->stretch || !p->tmp)
        goto oom;
    sink s;
    memset(&s, 0, sizeof s);
    s.g = &p->g;
    s.colp = hs_chol_colp(p->ch);
    s.zz = 1;
    s.val = p->bend;
    pk_params par = m->params;
    hs_assemble_terms(m, x, 0.0, 1.0, &fw, &s);
    s.val = p->stretch;
    hs_assemble_terms(m, x, par.k, 0.0, &fw, &s);
    hs_face_ws_free(&fw);
    for (size_t i = 0; i < nnz; i++)
        if (!isfinite(p->bend[i]) || !isfinite(p->stretch[i])) {
            pk_err_set(err, PK_ENUMERIC, "the out-of-plane pencil has non-finite entries");
            goto fail;
        }
    return p;
oom:
    pk_err_set(err, PK_ENOMEM, "out of memory creating the out-of-plane pencil");
fail:
    hs_face_ws_free(&fw);
    pk_hessian_zz_destroy(p);
    return NULL;
}

void pk_hessian_zz_destroy(pk_hessian_zz *p)
{
    if (!p)
        return;
    hs_chol_destroy(p->ch);
    hs_graph_free(&p->g);
    free(p->bend);
    free(p->stretch);
    free(p->tmp);
    free(p->b_map);
    free(p->Qb);
    free(p->Xb);
    free(p->rs);
    free(p);
}

long pk_hessian_zz_factorizations(const pk_hessian_zz *p)
{
    return p->factorizations;
}

/* kt*B + S into the factor's values, the fixed node's (and with use_border the border nodes')
 * rows and columns replaced by the identity. */
static void zz_load(pk_hessian_zz *p, double kt)
{
    size_t n = p->n;
    const long *colp = hs_chol_colp(p->ch), *ri = hs_chol_rowi(p->ch);
    double *ax = hs_chol_values(p->ch);
    for (size_t j = 0; j < n; j++)
        for (long k = colp[j]; k < colp[j + 1]; k++) {
            size_t i = (size_t)ri[k];
            if (i == p->fixed || j == p->fixed ||
                (p->use_border && (p->b_map[i] >= 0 || p->b_map[j] >= 0)))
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
    hs_chol_info ci;
    int rc = hs_chol_factor(p->ch, HS_LL, 0.0, &ci, err);
    if (rc != PK_OK)
        return rc;
    p->factorizations++;
    *is_posdef = ci.posdef;
    return PK_OK;
}

int pk_hessian_zz_is_posdef(pk_hessian_zz *p, double kappa_tilde, int *is_posdef, pk_err *err)
{
    return zz_factorize(p, kappa_tilde, is_posdef, err);
}

/* -- the inertia of kt*B + S -- */

/* The number of negative eigenvalues from the simplicial LDL^T's pivots (a zero pivot counts with
 * the unstable side): an estimate, since the unpivoted LDL^T is not backward stable. */
static int zz_inertia_ldl(pk_hessian_zz *p, double kt, long *n_negative, pk_err *err)
{
    zz_load(p, kt);
    hs_chol_info ci;
    int rc = hs_chol_factor(p->ch, HS_LDL, 0.0, &ci, err);
    if (rc != PK_OK)
        return rc;
    p->factorizations++;
    long neg, zero;
    int stopped;
    hs_chol_ldl_pivots(p->ch, &neg, &zero, &stopped);
    *n_negative = neg + zero;
    return PK_OK;
}

/* The Schur block of the border of the last (positive definite) factorisation and its inertia:
 * the border columns Qb and block R from the stored upper triangle, Xb = A'^-1 Qb, then
 * hs_schur_inertia. */
static int zz_border_schur(pk_hessian_zz *p, double kt, long *neg, long *zero, pk_err *err)
{
    size_t n = p->n;
    int m = p->n_b;
    double R[PK_HESSIAN_MAX_BORDER * PK_HESSIAN_MAX_BORDER] = {0};
    memset(p->Qb, 0, (size_t)m * n * sizeof *p->Qb);
    memset(p->rs, 0, n * sizeof *p->rs);
    const long *colp = hs_chol_colp(p->ch), *ri = hs_chol_rowi(p->ch);
    for (size_t j = 0; j < n; j++)
        for (long k = colp[j]; k < colp[j + 1]; k++) {
            size_t i = (size_t)ri[k];
            if (i == p->fixed || j == p->fixed)
                continue;
            double v = kt * p->bend[k] + p->stretch[k];
            long bi = p->b_map[i], bj = p->b_map[j];
            if (bi >= 0 && bj >= 0) {
                R[bi * m + bj] = v;
                R[bj * m + bi] = v;
            } else if (bj >= 0) {
                p->Qb[(size_t)bj * n + i] += v;
            } else if (bi >= 0) {
                p->Qb[(size_t)bi * n + j] += v;
            } else {
                p->rs[i] += fabs(v);
                if (i != j)
                    p->rs[j] += fabs(v);
            }
        }
    double gersh = 1.0; /* ||A'||_2 <= its largest absolute row sum; 1 for the identity rows */
    for (size_t i = 0; i < n; i++)
        gersh = fmax(gersh, p->rs[i]);
    int rc = hs_chol_solve(p->ch, HS_LL, p->Qb, (size_t)m, p->Xb, err);
    if (rc != PK_OK)
        return rc;
    double S[PK_HESSIAN_MAX_BORDER * PK_HESSIAN_MAX_BORDER], w[PK_HESSIAN_MAX_BORDER],
        Z[PK_HESSIAN_MAX_BORDER * PK_HESSIAN_MAX_BORDER], margin, tol;
    return hs_schur_inertia(n, m, R, p->Qb, p->Xb, gersh, S, w, Z, neg, zero, &margin, &tol, err);
}

int pk_hessian_zz_inertia(pk_hessian_zz *p, double kappa_tilde, long *n_negative, int *is_exact,
                          pk_err *err)
{
    if (!isfinite(kappa_tilde))
        return pk_err_set(err, PK_EINVAL, "kappa_tilde must be finite (got %g)", kappa_tilde);
    if (is_exact)
        *is_exact = 0;
    size_t n = p->n;
    if (!p->b_map) {
        p->b_map = malloc(n * sizeof *p->b_map);
        p->Qb = malloc(PK_HESSIAN_MAX_BORDER * n * sizeof *p->Qb);
        p->Xb = malloc(PK_HESSIAN_MAX_BORDER * n * sizeof *p->Xb);
        p->rs = malloc(n * sizeof *p->rs);
        if (!p->b_map || !p->Qb || !p->Xb || !p->rs) {
            free(p->b_map); /* all allocated again on the next call */
            free(p->Qb);
            free(p->Xb);
            free(p->rs);
            p->b_map = NULL;
            p->Qb = p->Xb = p->rs = NULL;
            return pk_err_set(err, PK_ENOMEM, "out of memory for the pencil's border (%zu nodes)",
                              n);
        }
    }
    for (size_t i = 0; i < n; i++)
        p->b_map[i] = -1;
    p->n_b = 0;
    /* -- Cholesky of the interior block; each failure moves its failing node into the border -- */
    p->use_border = 1;
    int rc = PK_OK, proved = 0;
    for (;;) {
        zz_load(p, kappa_tilde);
        hs_chol_info ci;
        rc = hs_chol_factor(p->ch, HS_LL, 0.0, &ci, err);
        if (rc != PK_OK)
            break;
        p->factorizations++;
        if (ci.posdef) {
            proved = 1;
            break;
        }
        long d = ci.minor_dof;
        if (d < 0 || (size_t)d == p->fixed || p->b_map[d] >= 0 || p->n_b >= PK_HESSIAN_MAX_BORDER)
            break; /* no room: the LDL^T estimate below */
        p->b_map[d] = p->n_b;
        p->b_node[p->n_b++] = (size_t)d;
    }
    long neg = 0, zero = 0;
    if (rc == PK_OK && proved)
        rc = zz_border_schur(p, kappa_tilde, &neg, &zero, err);
    p->use_border = 0; /* the other calls factorise the whole pencil */
    if (rc != PK_OK)
        return rc;
    if (!proved)
        return zz_inertia_ldl(p, kappa_tilde, n_negative, err);
    *n_negative = neg + zero; /* an eigenvalue within round-off of zero counts as unstable */
    if (is_exact)
        *is_exact = zero == 0;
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
    const double *y;
    int rc = hs_chol_solve1(p->ch, HS_LL, p->tmp, &y, err);
    if (rc != PK_OK)
        return rc;
    memcpy(out, y, p->n * sizeof *out);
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
    rc = hs_lanczos(p->n, p->n - 1, op_zz, proj_mean, &ctx, 1, n_steps > 0 ? n_steps : 40, 1e-10,
                    mode, 1, &lo, err);
    if (rc != PK_OK)
        return rc;
    *lambda = lo.n_found > 0 ? 1.0 / lo.theta[0] : NAN;
    return PK_OK;
}
