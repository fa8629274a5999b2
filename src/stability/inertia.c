/* The bordered factorisation of a Hessian of any inertia (pk_hessian_factor): the node block
 * with a border of dofs removed is proved positive definite by a supernodal Cholesky, and the
 * border (with the strains) is a dense Schur complement whose eigenvalues give the rest of the
 * inertia (Haynsworth); ln |det|, solves and products with K. docs/hessian.md, Exact inertia. */
#include "util/dense_internal.h"
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "stability/hessian_internal.h"

/* -- the bordered factorisation of any inertia (pk_hessian_factor) -- */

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

/* The CHOLMOD matrix <- the assembled node block with the fixed node's and the border's rows and
 * columns replaced by the identity (A'). */
static void load_bordered(pk_hessian *h)
{
    size_t n3 = h->n3, nnz = pk_hessian_nnz(h), fixed = h->bf_fixed;
    double *ax = h->ax;
    memcpy(ax, h->val, nnz * sizeof *ax);
    const long *colp = h->colp, *ri = h->rowi;
    for (size_t j = 0; j < n3; j++)
        for (long k = colp[j]; k < colp[j + 1]; k++) {
            size_t i = (size_t)ri[k];
            if (i / 3 == fixed || j / 3 == fixed || h->b_map[i] >= 0 || h->b_map[j] >= 0)
                ax[k] = (i == j) ? 1.0 : 0.0;
        }
}

/* With A' = LL^T proved positive definite: the border columns Qb (K_red on the interior rows),
 * the border block R, X = A'^-1 Qb, the Schur complement R - Qb^T X and its eigenvalues (their
 * signs are the rest of the inertia, Haynsworth), its inverse for the solves, and ln |det|. */
/* -- the Schur block of a border and its inertia (Haynsworth: with A' proved positive definite,
 *    the negative and zero eigenvalues of the whole matrix are those of S) -- */

int hs_schur_inertia(size_t n, int m, const double *R, const double *Q, const double *X,
                     double gersh, double *S, double *w, double *Z, long *neg, long *zero,
                     double *margin, double *tol, pk_err *err)
{
    /* the Schur block and the round-off model of its entries (docs/hessian.md):
     * |dS_ab| <= c eps (||A'|| |x_a| |x_b| + |q_a| |x_b|) + eps |R_ab|, c = sqrt(n) */
    double cn = sqrt((double)n), e2 = 0.0;
    double xn[PK_HESSIAN_MAX_BORDER + 3], qn[PK_HESSIAN_MAX_BORDER + 3];
    for (int a = 0; a < m; a++) {
        xn[a] = sqrt(hs_dot(n, X + (size_t)a * n, X + (size_t)a * n));
        qn[a] = sqrt(hs_dot(n, Q + (size_t)a * n, Q + (size_t)a * n));
    }
    for (int a = 0; a < m; a++)
        for (int b = 0; b < m; b++) {
            S[a * m + b] = R[a * m + b] - hs_dot(n, Q + (size_t)a * n, X + (size_t)b * n);
            double e = cn * DBL_EPSILON * (gersh * xn[a] * xn[b] + qn[a] * xn[b]) +
                       DBL_EPSILON * fabs(R[a * m + b]);
            e2 += e * e;
        }
    for (int a = 0; a < m; a++) /* symmetrise round-off */
        for (int b = a + 1; b < m; b++)
            S[a * m + b] = S[b * m + a] = 0.5 * (S[a * m + b] + S[b * m + a]);
    *neg = *zero = 0;
    if (m == 0) {
        *margin = 1.0;
        *tol = 0.0;
        return PK_OK;
    }
    int rc = pk_dense_eig_sym((size_t)m, S, w, Z, err);
    if (rc != PK_OK)
        return rc;
    double wmax = fmax(fabs(w[0]), fabs(w[m - 1])), wmin = INFINITY;
    /* the eigen solve adds m eps ||S||; a safety factor 10 on the whole model */
    double t = 10.0 * (sqrt(e2) + (double)m * DBL_EPSILON * wmax);
    for (int a = 0; a < m; a++) {
        wmin = fmin(wmin, fabs(w[a]));
        if (!(fabs(w[a]) > t))
            (*zero)++;
        else if (w[a] < 0.0)
            (*neg)++;
    }
    *margin = wmax > 0.0 ? wmin / wmax : 0.0;
    *tol = wmax > 0.0 ? t / wmax : INFINITY;
    return PK_OK;
}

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
    const long *colp = h->colp, *ri = h->rowi;
    double gersh = 0.0; /* ||A'||_2 <= its largest absolute row sum */
    double *rs = h->rw;
    memset(rs, 0, n3 * sizeof *rs);
    for (size_t j = 0; j < n3; j++)
        for (long k = colp[j]; k < colp[j + 1]; k++) {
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
        int rc = hs_chol_solve(h->ch, HS_LL, h->Qb, (size_t)m, h->Xb, err);
        if (rc != PK_OK)
            return rc;
    }
    double w[PK_HESSIAN_MAX_BORDER + 3],
        Z[(PK_HESSIAN_MAX_BORDER + 3) * (PK_HESSIAN_MAX_BORDER + 3)];
    double lnd = hs_chol_logdet(h->ch, HS_LL);
    long neg = 0, zero = 0;
    int rc = hs_schur_inertia(n3, m, R, h->Qb, h->Xb, gersh, S, w, Z, &neg, &zero,
                              &in->schur_margin, &in->schur_tol, err);
    if (rc != PK_OK)
        return rc;
    /* a Schur eigenvalue within the margin, with the strains in the border: their entries scale
     * with the cell area (the strain stiffness) and the margin is relative to the largest, so try
     * the congruence D S D, D_aa = |S_aa|^-1/2 (Sylvester: same inertia; the round-off model
     * scales with it), which equilibrates the border (R = 48 tension-free saddle: margin 3.985e-7
     * against 4.027e-7 unscaled, docs/landscape.md) */
    double dsc[PK_HESSIAN_MAX_BORDER + 3];
    int scaled = 0;
    if (zero > 0 && nc > 0) {
        for (int a = 0; a < m; a++) {
            double saa = R[a * m + a] - hs_dot(n3, h->Qb + (size_t)a * n3, h->Xb + (size_t)a * n3);
            dsc[a] = fabs(saa) > 0.0 ? 1.0 / sqrt(fabs(saa)) : 1.0;
        }
        for (int a = 0; a < m; a++) {
            for (int b = 0; b < m; b++)
                R[a * m + b] *= dsc[a] * dsc[b];
            double *qa = h->Qb + (size_t)a * n3, *xa = h->Xb + (size_t)a * n3;
            for (size_t i = 0; i < n3; i++) {
                qa[i] *= dsc[a];
                xa[i] *= dsc[a];
            }
        }
        rc = hs_schur_inertia(n3, m, R, h->Qb, h->Xb, gersh, S, w, Z, &neg, &zero,
                              &in->schur_margin, &in->schur_tol, err);
        for (int a = 0; a < m; a++) { /* the solves use the unscaled columns */
            double *qa = h->Qb + (size_t)a * n3, *xa = h->Xb + (size_t)a * n3;
            for (size_t i = 0; i < n3; i++) {
                qa[i] /= dsc[a];
                xa[i] /= dsc[a];
            }
        }
        if (rc != PK_OK)
            return rc;
        scaled = 1;
        for (int a = 0; a < m; a++)
            lnd -= 2.0 * log(dsc[a]); /* det S = det(D S D) / det(D)^2 */
    }
    for (int a = 0; a < m; a++)
        lnd += log(fabs(w[a]));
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
            h->b_inv[a * m + b] = scaled ? v * dsc[a] * dsc[b] : v; /* S^-1 = D (D S D)^-1 D */
        }
    /* warm up the one-column solve workspace: pk_hessian_solve allocates nothing */
    memset(h->rw, 0, n3 * sizeof *h->rw);
    const double *y0;
    rc = hs_chol_solve1(h->ch, HS_LL, h->rw, &y0, err);
    if (rc != PK_OK)
        return rc;
    h->bf_state = 1;
    return PK_OK;
}

/* The first border from hint vectors: of each, the largest node components (allowed ones) until
 * they carry 97% of its weight on the node dofs, at most BORDER_FROM_HINTS / n_hint of them (at
 * least 2), so that failing Cholesky columns still find room. Borders chosen this way keep the
 * interior block well conditioned; failing columns alone leave it nearly singular (Schur margins
 * 1e-13 against 5e-9 relative on the flat saddles of tests/test_inertia.c). */
#define BORDER_FROM_HINTS 12
static void border_from_hints(pk_hessian *h, const double *hint, int n_hint)
{
    int cap = n_hint > 0 ? BORDER_FROM_HINTS / n_hint : 0;
    if (cap < 2)
        cap = 2;
    for (int k = 0; k < n_hint; k++) {
        const double *v = hint + (size_t)k * h->n_dof;
        double tot = hs_dot(h->n3, v, v), got = 0.0;
        for (int r = 0; r < cap && got < 0.97 * tot; r++) {
            size_t best = h->n3;
            double vb = 0.0;
            for (size_t i = 0; i < h->n3; i++)
                if (fabs(v[i]) > vb && border_can_take(h, i)) {
                    vb = fabs(v[i]);
                    best = i;
                }
            if (best == h->n3)
                break;
            border_add(h, best);
            got += vb * vb;
        }
    }
}

/* Hints for the border when none are given: the Ritz vectors of the negative eigenvalues among
 * the BORDER_HINTS lowest of K, by shift-invert Lanczos at a shift proved (Cholesky) to lie below
 * the spectrum, as in pk_hessian_check. Leaves the count in *n_out (0 if no shift was found). */
static int internal_hints(pk_hessian *h, size_t fixed, int *n_out, pk_err *err)
{
    *n_out = 0;
    op_ctx ctx = {h, h->asm_flat, h->asm_fix_cell, 0, fixed};
    hs_load_system(h, 0, fixed);
    double sigma = -1e-3 * h->diag_max;
    int found = 0, rc = PK_OK;
    fact_info fi;
    for (int k = 0; k < 40 && rc == PK_OK; k++, sigma *= 4.0) {
        rc = hs_factorize(h, 0, -sigma, &fi, err);
        if (rc == PK_OK && fi.posdef) {
            found = 1;
            break;
        }
    }
    if (rc != PK_OK || !found)
        return rc;
    size_t n_frozen = 3 + (h->asm_flat ? h->n_nodes - 1 : 0) + (h->asm_fix_cell ? 3 : 0);
    size_t n_eff = h->n_dof > n_frozen ? h->n_dof - n_frozen : 0;
    lanczos_out lo;
    /* hints need no accuracy: 1e-6 residual, 60 steps */
    rc = hs_lanczos(h->n_dof, n_eff, hs_op_full, hs_proj_full, &ctx, BORDER_HINTS, 60, 1e-6,
                    h->hint, BORDER_HINTS, &lo, err);
    if (rc != PK_OK)
        return rc;
    int nh = 0;
    for (int a = 0; a < lo.n_found && a < BORDER_HINTS; a++)
        if (sigma + 1.0 / lo.theta[a] < 0.0)
            nh = a + 1; /* theta descending: eigenvalues ascending */
    *n_out = nh;
    return PK_OK;
}

/* Failed Cholesky factorisations of A' before the LDL^T estimate says whether to go on. */
#define ESTIMATE_AFTER 6

/* Factorise the assembled K (fixed node removed) with a border: see pk_hessian_factor. */
int hs_bordered_factor(pk_hessian *h, size_t fixed, const double *hint, int n_hint,
                       pk_hessian_inertia *in, pk_err *err)
{
    memset(in, 0, sizeof *in);
    in->ln_abs_det = NAN;
    long f0 = h->factorizations;
    int rc = border_alloc(h, err);
    if (rc != PK_OK)
        return rc;
    h->cur_ok = 0;
    h->bf_state = 0;
    h->bf_fixed = fixed;
    h->bf_flat = h->asm_flat;
    h->bf_fix_cell = h->asm_fix_cell;
    border_clear(h);
    border_from_hints(h, hint, n_hint);
    /* -- Cholesky of A'; each failure moves its failing column into the border -- */
    int proved = 0, restarted = 0, estimated = 0, have_ldl = 0, n_failed = 0;
    fact_info fi;
    for (;;) {
        load_bordered(h);
        hs_chol_info ci;
        rc = hs_chol_factor(h->ch, HS_LL, 0.0, &ci, err);
        if (rc != PK_OK)
            return rc;
        h->factorizations++;
        if (ci.posdef) {
            proved = 1;
            break;
        }
        if (!estimated && ++n_failed >= ESTIMATE_AFTER) {
            /* is a proof within reach? The unpivoted LDL^T's count (one simplicial
             * factorisation, 5-20 times a supernodal one, so not at once): with more negative
             * eigenvalues than PK_HESSIAN_MAX_BORDER no border can hold them (the flat state of
             * an array has one per impurity) */
            estimated = 1;
            hs_load_system(h, 1, fixed);
            rc = hs_factorize(h, 1, 0.0, &fi, err);
            if (rc != PK_OK)
                return rc;
            if (fi.neg > PK_HESSIAN_MAX_BORDER) {
                have_ldl = 1;
                break;
            }
            h->cur_ok = 0; /* the next pass reloads A' (ci still describes its failure) */
        }
        if (n_hint == 0 && h->n_b == 0) {
            /* no hints given: the lowest modes of K (each costs a few factorisations) */
            int nh = 0;
            rc = internal_hints(h, fixed, &nh, err);
            if (rc != PK_OK)
                return rc;
            n_hint = -1; /* computed once */
            if (nh > 0) {
                border_from_hints(h, h->hint, nh);
                if (h->n_b > 0)
                    continue;
            }
        }
        size_t dof = ci.minor_dof >= 0 ? (size_t)ci.minor_dof : h->n3;
        if (!border_can_take(h, dof)) {
            /* the hints spent the border on too few modes (fewer hints than negative
             * eigenvalues, say): once more from an empty border, failing columns only */
            if (restarted || h->n_b == 0)
                break;
            restarted = 1;
            n_hint = -1;
            border_clear(h);
            continue;
        }
        border_add(h, dof);
    }
    if (proved) {
        rc = border_schur(h, in, err);
        in->factorizations = h->factorizations - f0;
        return rc;
    }
    /* -- the border did not make A' positive definite: the unpivoted LDL^T estimate -- */
    if (!have_ldl) {
        hs_load_system(h, 1, fixed);
        rc = hs_factorize(h, 1, 0.0, &fi, err);
        if (rc != PK_OK)
            return rc;
    }
    in->factorizations = h->factorizations - f0;
    in->n_negative = fi.neg;
    in->n_zero = fi.zero;
    in->is_exact = 0;
    in->n_border = h->asm_fix_cell ? 0 : 3;
    if (h->cur_ok) {
        h->bf_state = 2;
        h->bf_fixed = fixed;
        /* warm up the one-column solve workspace for this factor: solves allocate nothing */
        memset(h->tmp, 0, h->n_dof * sizeof *h->tmp);
        rc = hs_solve_sys(h, h->tmp, h->tmp, err);
        if (rc != PK_OK)
            return rc;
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
    h->bf_state = 0; /* a failed call leaves nothing to solve with */
    if (pk_hessian_opts_check(o, h->model, err) != PK_OK)
        return PK_EINVAL;
    if (n_hint < 0 || (n_hint > 0 && !hint))
        return pk_err_set(err, PK_EINVAL, "hint count must be >= 0 with non-NULL hints (got %d)",
                          n_hint);
    int rc = hs_assemble(h, x, o->flat, o->fix_cell, err);
    if (rc != PK_OK)
        return rc;
    return hs_bordered_factor(h, o->fixed_node, hint, n_hint, in, err);
}

int pk_hessian_solve(pk_hessian *h, const double *rhs, double *sol, pk_err *err)
{
    size_t n3 = h->n3, fixed = h->bf_fixed;
    if (h->bf_state == 2) { /* the LDL^T fallback */
        memcpy(sol, rhs, h->n_dof * sizeof *sol);
        for (int a = 0; a < 3; a++)
            sol[3 * fixed + a] = 0.0;
        int rc = hs_solve_sys(h, sol, sol, err);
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
        const double *y;
        int rc = hs_chol_solve1(h->ch, HS_LL, h->rw, &y, err);
        if (rc != PK_OK)
            return rc;
        for (int a = 0; a < m; a++)
            t[a] -= hs_dot(n3, h->Qb + (size_t)a * n3, y);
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
    const long *colp = h->colp, *ri = h->rowi;
    memset(Kv, 0, h->n_dof * sizeof *Kv);
    for (size_t j = 0; j < n3; j++)
        for (long k = colp[j]; k < colp[j + 1]; k++) {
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
