/* The Hessian object (hessian.h): sparse exact Hessian of Eq. (discen) in the variables of
 * model.h, the Cholesky proof of a minimum (CHOLMOD through chol.c), the bordered 3x3 strain
 * elimination, and the lowest eigenvalues by shift-invert Lanczos (Sec. II.B and III of the paper).
 * Pattern, assembly, Lanczos, the bordered factorisation of any inertia, Newton and the pencil are
 * in their own files (hessian_internal.h). */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "stability/hessian_internal.h"
#include "util/util_internal.h"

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

pk_hessian *pk_hessian_create(const pk_model *m, pk_err *err)
{
    pk_hessian *h = calloc(1, sizeof *h);
    if (!h)
        goto oom;
    h->model = m;
    h->n_nodes = m->mesh->n_nodes;
    h->n3 = 3 * h->n_nodes;
    h->n_dof = h->n3 + 3;
    if (hs_graph_build(m->mesh, &h->g) != PK_OK)
        goto oom;
    if (hs_face_ws_alloc(&h->fw, m->mesh->n_faces) != PK_OK)
        goto oom;
    h->ch = hs_chol_create(&h->g, 1, err);
    if (!h->ch) {
        pk_hessian_destroy(h);
        return NULL;
    }
    h->colp = hs_chol_colp(h->ch);
    h->rowi = hs_chol_rowi(h->ch);
    h->ax = hs_chol_values(h->ch);
    size_t nnz = hs_chol_nnz(h->ch);
    h->val = malloc(nnz * sizeof *h->val);
    h->Bc = malloc(3 * h->n3 * sizeof *h->Bc);
    h->Bs = malloc(3 * h->n3 * sizeof *h->Bs);
    h->X = malloc(3 * h->n3 * sizeof *h->X);
    h->tmp = malloc(h->n_dof * sizeof *h->tmp);
    h->gr = malloc(h->n_dof * sizeof *h->gr);
    h->xt = malloc(h->n_dof * sizeof *h->xt);
    h->gt = malloc(h->n_dof * sizeof *h->gt);
    h->p = malloc(h->n_dof * sizeof *h->p);
    h->hint = malloc(BORDER_HINTS * h->n_dof * sizeof *h->hint);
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
    hs_chol_destroy(h->ch);
    hs_graph_free(&h->g);
    hs_face_ws_free(&h->fw);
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
    h->cur_ok = 0;
    h->bf_state = 0;
    return PK_OK;
}

size_t pk_hessian_nnz(const pk_hessian *h)
{
    return hs_chol_nnz(h->ch);
}

size_t pk_hessian_factor_nnz(const pk_hessian *h)
{
    return hs_chol_factor_nnz(h->ch);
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

int hs_assemble(pk_hessian *h, const double *x, int flat, int fix_cell, pk_err *err)
{
    size_t n3 = h->n3, nnz = pk_hessian_nnz(h);
    memset(h->val, 0, nnz * sizeof *h->val);
    memset(h->Bc, 0, 3 * n3 * sizeof *h->Bc);
    sink s;
    memset(&s, 0, sizeof s);
    s.g = &h->g;
    s.colp = h->colp;
    s.val = h->val;
    s.flat = flat;
    s.with_cell = !fix_cell;
    s.n3 = n3;
    s.Bc = h->Bc;
    pk_params p = h->model->params;
    hs_assemble_terms(h->model, x, p.k, p.kappa_tilde, &h->fw, &s);
    memcpy(h->C, s.C, sizeof h->C);
    const long *colp = h->colp;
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
    return hs_assemble(h, x, o->flat, o->fix_cell, err);
}

int pk_hessian_to_dense(const pk_hessian *h, double *H, pk_err *err)
{
    if (!h->has_assembly)
        return pk_err_set(err, PK_EINVAL, "no Hessian assembled yet");
    size_t n = h->n_dof, n3 = h->n3;
    memset(H, 0, n * n * sizeof *H);
    const long *colp = h->colp, *ri = h->rowi;
    for (size_t j = 0; j < n3; j++)
        for (long k = colp[j]; k < colp[j + 1]; k++) {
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
    const long *cp = h->colp, *ri = h->rowi;
    for (size_t j = 0; j <= h->n3; j++)
        colp[j] = (size_t)cp[j];
    for (size_t j = 0; j < h->n3; j++)
        for (long k = cp[j]; k < cp[j + 1]; k++) {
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

/* Load the system values into the CHOLMOD matrix and h->Bs: the assembled K, with node `fixed`'s
 * rows and columns replaced by the identity when reduced (Sylvester: the inertia of the reduced
 * matrix is that of K on the complement of the translations, plus three +1). */
void hs_load_system(pk_hessian *h, int reduced, size_t fixed)
{
    size_t n3 = h->n3, nnz = pk_hessian_nnz(h);
    double *ax = h->ax;
    memcpy(ax, h->val, nnz * sizeof *ax);
    memcpy(h->Bs, h->Bc, 3 * n3 * sizeof *h->Bs);
    if (!reduced)
        return;
    const long *colp = h->colp, *ri = h->rowi;
    /* column blocks of nodes >= fixed can hold rows of the fixed node */
    for (size_t j = 3 * fixed; j < n3; j++)
        for (long k = colp[j]; k < colp[j + 1]; k++) {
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
int hs_factorize(pk_hessian *h, int ldl, double shift, fact_info *fi, pk_err *err)
{
    memset(fi, 0, sizeof *fi);
    fi->failed_dof = -1;
    h->cur_ok = 0;
    h->bf_state = 0;
    int kind = ldl ? HS_LDL : HS_LL;
    hs_chol_info ci;
    int rc = hs_chol_factor(h->ch, kind, shift, &ci, err);
    if (rc != PK_OK)
        return rc;
    h->factorizations++;
    size_t n3 = h->n3;
    long neg = 0, zero = 0;
    if (ldl) {
        int stopped;
        hs_chol_ldl_pivots(h->ch, &neg, &zero, &stopped);
        if (!ci.posdef || stopped)
            zero += zero == 0; /* CHOLMOD stopped at a zero pivot */
        fi->posdef_A = neg == 0 && zero == 0;
        fi->have_inertia = 1;
    } else {
        fi->posdef_A = ci.posdef;
        if (!ci.posdef) {
            fi->failed_dof = ci.minor_dof;
            return PK_OK;
        }
    }
    if (zero > 0) {
        fi->neg = neg;
        fi->zero = zero;
        return PK_OK;
    }
    /* -- the border: three solves -- */
    rc = hs_chol_solve(h->ch, kind, h->Bs, 3, h->X, err);
    if (rc != PK_OK)
        return rc;
    double S[3][3];
    for (int c = 0; c < 3; c++)
        for (int d = 0; d < 3; d++) {
            double v = h->C[c][d] + (c == d ? shift : 0.0);
            v -= hs_dot(n3, h->Bs + (size_t)c * n3, h->X + (size_t)d * n3);
            S[c][d] = v;
        }
    for (int c = 0; c < 3; c++) /* symmetrise round-off */
        for (int d = c + 1; d < 3; d++)
            S[c][d] = S[d][c] = 0.5 * (S[c][d] + S[d][c]);
    double a[9], v[9], w[3];
    memcpy(a, S, sizeof a);
    jacobi_eig(3, a, v, w);
    fi->ln_det_S = log(fabs(w[0])) + log(fabs(w[1])) + log(fabs(w[2]));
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
        h->cur_kind = kind;
        h->cur_ok = 1;
    }
    return PK_OK;
}

/* y = (system)^-1 b with the current factorisation (b, y: n_dof; may alias). */
int hs_solve_sys(pk_hessian *h, const double *b, double *y, pk_err *err)
{
    size_t n3 = h->n3;
    if (!h->cur_ok)
        return pk_err_set(err, PK_ENUMERIC, "internal: solve without a nonsingular factorisation");
    memcpy(h->tmp, b, h->n_dof * sizeof *h->tmp);
    const double *y1;
    int rc = hs_chol_solve1(h->ch, h->cur_kind, h->tmp, &y1, err);
    if (rc != PK_OK)
        return rc;
    double r[3], y2[3];
    for (int c = 0; c < 3; c++)
        r[c] = h->tmp[n3 + c] - hs_dot(n3, h->Bs + (size_t)c * n3, y1);
    for (int c = 0; c < 3; c++)
        y2[c] = h->Sinv[c][0] * r[0] + h->Sinv[c][1] * r[1] + h->Sinv[c][2] * r[2];
    for (size_t i = 0; i < n3; i++)
        y[i] = y1[i] - h->X[i] * y2[0] - h->X[n3 + i] * y2[1] - h->X[2 * n3 + i] * y2[2];
    for (int c = 0; c < 3; c++)
        y[n3 + c] = y2[c];
    return PK_OK;
}

/* -- eigenvalue estimates -- */

/* Project onto the complement of the translations and of the frozen variables. */
void hs_proj_full(void *vctx, double *v)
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
int hs_op_full(void *vctx, const double *in, double *out, pk_err *err)
{
    op_ctx *c = vctx;
    memcpy(out, in, c->h->n_dof * sizeof *out);
    if (c->reduced)
        for (int a = 0; a < 3; a++)
            out[3 * c->fixed + a] = 0.0;
    int rc = hs_solve_sys(c->h, out, out, err);
    if (rc != PK_OK)
        return rc;
    hs_proj_full(c, out);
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
    /* the Ritz vectors of the lowest (up to BORDER_HINTS) go to h->hint: the border of the
     * index count starts from those of negative eigenvalues */
    int n_vec = o->n_eigen < BORDER_HINTS ? o->n_eigen : BORDER_HINTS;
    int rc = hs_lanczos(h->n_dof, n_eff, hs_op_full, hs_proj_full, ctx, o->n_eigen,
                        o->lanczos_steps, o->eig_rtol, h->hint, n_vec, &lo, err);
    if (rc != PK_OK)
        return rc;
    h->n_hint = lo.n_found < n_vec ? lo.n_found : n_vec;
    if (mode)
        memcpy(mode, h->hint, h->n_dof * sizeof *mode);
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
    double t0 = pk_clock_seconds();
    int rc = hs_assemble(h, x, o->flat, o->fix_cell, err);
    if (rc != PK_OK)
        return rc;
    double t1 = pk_clock_seconds();
    res->seconds_assemble = t1 - t0;

    /* -- the proof: Cholesky of the reduced Hessian -- */
    fact_info fi;
    hs_load_system(h, 1, o->fixed_node);
    rc = hs_factorize(h, 0, 0.0, &fi, err);
    if (rc != PK_OK)
        return rc;
    res->failed_dof = fi.failed_dof;
    res->ln_prod_positive = NAN;
    if (fi.posdef) {
        res->is_minimum = 1;
        res->index = 0;
        res->index_exact = 1;
        res->n_border = o->fix_cell ? 0 : 3;
        /* the proof's factor: ln det K_{-f} = 2 sum ln L_jj + ln det S, plus d ln N */
        res->ln_prod_positive = hs_chol_logdet(h->ch, HS_LL) + (o->fix_cell ? 0.0 : fi.ln_det_S) +
                                (o->flat ? 2.0 : 3.0) * log((double)h->n_nodes);
    }
    double t2 = pk_clock_seconds();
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
            hs_load_system(h, 0, o->fixed_node);
            ctx.reduced = 0;
            double sigma = -1e-3 * h->diag_max;
            int found = 0;
            for (int k = 0; k < 40 && rc == PK_OK; k++, sigma *= 4.0) {
                rc = hs_factorize(h, 0, -sigma, &fi, err);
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
                    rc = hs_factorize(h, 0, -s2, &fi, err);
                    if (rc == PK_OK && fi.posdef)
                        rc = eigen_at(h, &ctx, s2, o, res, mode, err);
                    else if (rc == PK_OK) { /* back to the proved shift */
                        rc = hs_factorize(h, 0, -sigma, &fi, err);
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
    double t3 = pk_clock_seconds();
    if (!res->is_minimum && o->want_index) {
        /* -- the index: the count of pk_hessian_factor, a proof unless no border is found; the
         *    border starts from the Ritz vectors of the negative eigenvalues just found -- */
        int nh = 0;
        for (int a = 0; a < h->n_hint && a < res->n_eigen; a++)
            if (res->eigen[a] < 0.0)
                nh = a + 1;
        pk_hessian_inertia in;
        rc = hs_bordered_factor(h, o->fixed_node, nh > 0 ? h->hint : NULL, nh, &in, err);
        if (rc != PK_OK && rc != PK_ENUMERIC)
            return rc;
        res->index = in.n_negative;
        res->n_zero_pivots = in.n_zero;
        res->index_exact = in.is_exact;
        res->index_is_estimate = !in.is_exact;
        res->n_border = in.n_border;
        res->schur_margin = in.schur_margin;
        res->ln_prod_positive = in.ln_abs_det; /* the negative eigenvalues come off below */
    }
    res->seconds_factor += pk_clock_seconds() - t3;
    if (!res->is_minimum && isfinite(res->ln_prod_positive)) {
        /* ln of the positive part: every negative eigenvalue must be among the estimates */
        if (res->index <= res->n_eigen && (res->index == 0 || res->eigen[res->index - 1] < 0.0) &&
            (res->index == res->n_eigen || res->eigen[res->index] > 0.0))
            for (long a = 0; a < res->index; a++)
                res->ln_prod_positive -= log(fabs(res->eigen[a]));
        else
            res->ln_prod_positive = NAN;
    }
    res->seconds_eigen = t3 - t2;
    res->factorizations = h->factorizations - f0;
    return PK_OK;
}
