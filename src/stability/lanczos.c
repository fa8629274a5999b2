/* Lanczos with full reorthogonalisation on a symmetric operator (the shift-inverted Hessian or
 * pencil): the largest Ritz values and their vectors; the tridiagonal eigenproblem of each step is
 * solved by LAPACK (pk_dense_eig_sym). */
#include "pucker/dense.h"
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "stability/hessian_internal.h"

/* -- Lanczos on a symmetric operator (full reorthogonalisation) -- */

double hs_dot(size_t n, const double *a, const double *b)
{
    double s = 0.0;
    for (size_t i = 0; i < n; i++)
        s += a[i] * b[i];
    return s;
}

/* The n_want largest eigenvalues of op (symmetric on the range of proj), and the eigenvector of
 * the largest in vec (n doubles, may be NULL). */
int hs_lanczos(size_t n, size_t n_eff, apply_fn op, proj_fn proj, void *ctx, int n_want,
               int max_steps, double rtol, double *vec, int n_vec, lanczos_out *out, pk_err *err)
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
    double nv = sqrt(hs_dot(n, V, V));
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
        alpha[j] = hs_dot(n, wv, vj);
        for (size_t i = 0; i < n; i++)
            wv[i] -= alpha[j] * vj[i];
        if (j > 0) {
            const double *vp = V + (size_t)(j - 1) * n;
            for (size_t i = 0; i < n; i++)
                wv[i] -= beta[j - 1] * vp[i];
        }
        for (int pass = 0; pass < 2; pass++)
            for (int i = 0; i <= j; i++) {
                double c = hs_dot(n, wv, V + (size_t)i * n);
                const double *vi = V + (size_t)i * n;
                for (size_t k = 0; k < n; k++)
                    wv[k] -= c * vi[k];
            }
        proj(ctx, wv);
        beta[j] = sqrt(hs_dot(n, wv, wv));
        m = j + 1;
        /* Ritz values and vectors of the tridiagonal T_m (LAPACK; S[i*m + k] is component i of
         * the vector of w[k]) */
        for (int a = 0; a < m; a++)
            for (int b = 0; b < m; b++)
                T[a * m + b] =
                    a == b ? alpha[a] : (b == a + 1 ? beta[a] : (a == b + 1 ? beta[b] : 0.0));
        rc = pk_dense_eig_sym((size_t)m, T, w, S, err);
        if (rc != PK_OK)
            goto done;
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
    for (int r = 0; vec && r < n_vec && r < m; r++) {
        double *vr = vec + (size_t)r * n;
        memset(vr, 0, n * sizeof *vr);
        for (int i = 0; i < m; i++) {
            double c = S[i * m + ord[r]];
            const double *vi = V + (size_t)i * n;
            for (size_t k = 0; k < n; k++)
                vr[k] += c * vi[k];
        }
        proj(ctx, vr);
        double nn = sqrt(hs_dot(n, vr, vr));
        if (nn > 0.0)
            for (size_t k = 0; k < n; k++)
                vr[k] /= nn;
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
