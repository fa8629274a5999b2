/* Dense linear algebra over LAPACKE: symmetric eigenvalues (dsyevr), the generalised
 * symmetric-definite eigenproblem (dsygvd) and SVD least squares (dgelsd). See
 * src/util/dense_internal.h. This is the only file of the library that includes lapacke.h: LAPACK's
 * integer type, its info codes and its in-place conventions stop here. */
#include "util/dense_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <lapacke.h>

/* LAPACKE's own failures (workspace or transposition buffer) are allocation failures. */
static int lapacke_fail(pk_err *err, const char *routine, lapack_int info)
{
    if (info == LAPACK_WORK_MEMORY_ERROR || info == LAPACK_TRANSPOSE_MEMORY_ERROR)
        return pk_err_set(err, PK_ENOMEM, "%s: out of memory for LAPACK workspace", routine);
    /* A negative info names an argument LAPACK rejected: a bug in this wrapper, not user input. */
    return pk_err_set(err, PK_ELIB, "%s: LAPACK rejected argument %d", routine, (int)-info);
}

static int check_dim(size_t n, const char *what, const char *routine, pk_err *err)
{
    if (n == 0 || n > PK_DENSE_MAX_DIM)
        return pk_err_set(err, PK_EINVAL, "%s: %s must be in [1, %d] (got %zu)", routine, what,
                          PK_DENSE_MAX_DIM, n);
    return PK_OK;
}

static int check_finite(const double *a, size_t count, const char *what, const char *routine,
                        pk_err *err)
{
    for (size_t i = 0; i < count; i++)
        if (!isfinite(a[i]))
            return pk_err_set(err, PK_EINVAL, "%s: %s[%zu] is not finite (%g)", routine, what, i,
                              a[i]);
    return PK_OK;
}

static double *dup(const double *a, size_t count)
{
    double *c = malloc(count * sizeof *c);
    if (c)
        memcpy(c, a, count * sizeof *c);
    return c;
}

/* -- symmetric eigenproblem -- */

int pk_dense_eig_sym(size_t n, const double *a, double *w, double *z, pk_err *err)
{
    const char *fn = "dsyevr";
    int rc = check_dim(n, "matrix dimension", fn, err);
    if (rc != PK_OK)
        return rc;
    if (!a || !w)
        return pk_err_set(err, PK_EINVAL, "%s: matrix and eigenvalue array must not be NULL", fn);
    if ((rc = check_finite(a, n * n, "a", fn, err)) != PK_OK)
        return rc;
    double *ac = dup(a, n * n);
    lapack_int *isuppz = malloc(2 * n * sizeof *isuppz);
    /* z is not referenced without vectors, but LAPACKE still wants a pointer and ldz >= n. */
    double zdummy = 0.0;
    if (!ac || !isuppz) {
        rc = pk_err_set(err, PK_ENOMEM, "%s: out of memory copying a %zu x %zu matrix", fn, n, n);
        goto done;
    }
    lapack_int ln = (lapack_int)n, found = 0;
    /* abstol = safe minimum: LAPACK's documented choice for the most accurate eigenvalues. */
    lapack_int info =
        LAPACKE_dsyevr(LAPACK_ROW_MAJOR, z ? 'V' : 'N', 'A', 'L', ln, ac, ln, 0.0, 0.0, 0, 0,
                       LAPACKE_dlamch('S'), &found, w, z ? z : &zdummy, ln, isuppz);
    if (info < 0)
        rc = lapacke_fail(err, fn, info);
    else if (info > 0)
        rc = pk_err_set(err, PK_ENUMERIC, "%s: internal error %d (no convergence), n = %zu", fn,
                        (int)info, n);
    else if ((size_t)found != n)
        rc = pk_err_set(err, PK_ENUMERIC, "%s: found %d of %zu eigenvalues", fn, (int)found, n);
    else
        rc = PK_OK;
done:
    free(ac);
    free(isuppz);
    return rc;
}

/* -- generalised symmetric-definite eigenproblem -- */

int pk_dense_eig_gen(size_t n, const double *a, const double *b, double *w, double *z, pk_err *err)
{
    const char *fn = "dsygvd";
    int rc = check_dim(n, "matrix dimension", fn, err);
    if (rc != PK_OK)
        return rc;
    if (!a || !b || !w)
        return pk_err_set(err, PK_EINVAL, "%s: matrices and eigenvalue array must not be NULL", fn);
    if ((rc = check_finite(a, n * n, "a", fn, err)) != PK_OK ||
        (rc = check_finite(b, n * n, "b", fn, err)) != PK_OK)
        return rc;
    /* dsygvd overwrites a with the eigenvectors: work in z when the caller wants them. */
    double *ac = z ? z : malloc(n * n * sizeof *ac);
    double *bc = dup(b, n * n);
    if (!ac || !bc) {
        rc = pk_err_set(err, PK_ENOMEM, "%s: out of memory copying %zu x %zu matrices", fn, n, n);
        goto done;
    }
    memcpy(ac, a, n * n * sizeof *ac);
    lapack_int ln = (lapack_int)n;
    lapack_int info =
        LAPACKE_dsygvd(LAPACK_ROW_MAJOR, 1, z ? 'V' : 'N', 'L', ln, ac, ln, bc, ln, w);
    if (info < 0)
        rc = lapacke_fail(err, fn, info);
    else if (info > ln)
        rc = pk_err_set(err, PK_EINVAL,
                        "%s: b is not positive definite (leading minor of order %d fails)", fn,
                        (int)(info - ln));
    else if (info > 0)
        rc = pk_err_set(err, PK_ENUMERIC, "%s: eigensolver did not converge (info %d), n = %zu", fn,
                        (int)info, n);
    else
        rc = PK_OK;
done:
    if (ac != z)
        free(ac);
    free(bc);
    return rc;
}

/* -- least squares -- */

int pk_dense_lstsq(size_t m, size_t n, const double *a, const double *b, double rcond, double *x,
                   double *sv, pk_dense_lstsq_info *info, pk_err *err)
{
    const char *fn = "dgelsd";
    int rc;
    if ((rc = check_dim(m, "number of rows", fn, err)) != PK_OK ||
        (rc = check_dim(n, "number of columns", fn, err)) != PK_OK)
        return rc;
    if (!a || !b || !x)
        return pk_err_set(err, PK_EINVAL, "%s: a, b and x must not be NULL", fn);
    if ((rc = check_finite(a, m * n, "a", fn, err)) != PK_OK ||
        (rc = check_finite(b, m, "b", fn, err)) != PK_OK)
        return rc;
    if (!(rcond > 0.0))
        rcond = LAPACKE_dlamch('E');
    size_t mn = m < n ? m : n, mx = m > n ? m : n;
    /* One workspace (m, n <= PK_DENSE_MAX_DIM: the size cannot overflow): the copy of a, the copy
     * of b with room for max(m, n) rows (dgelsd returns the n-vector x in its leading rows; the
     * rows past m are zero) and the min(m, n) singular values. */
    double *ac = malloc((m * n + mx + mn) * sizeof *ac);
    if (!ac)
        return pk_err_set(err, PK_ENOMEM, "%s: out of memory for a %zu x %zu problem", fn, m, n);
    double *bc = ac + m * n, *s = bc + mx;
    memcpy(ac, a, m * n * sizeof *ac);
    memcpy(bc, b, m * sizeof *bc);
    memset(bc + m, 0, (mx - m) * sizeof *bc);
    lapack_int rank = 0;
    lapack_int linfo = LAPACKE_dgelsd(LAPACK_ROW_MAJOR, (lapack_int)m, (lapack_int)n, 1, ac,
                                      (lapack_int)n, bc, 1, s, rcond, &rank);
    if (linfo < 0) {
        rc = lapacke_fail(err, fn, linfo);
        goto done;
    }
    if (linfo > 0) {
        rc = pk_err_set(err, PK_ENUMERIC, "%s: SVD did not converge (%d superdiagonals left)", fn,
                        (int)linfo);
        goto done;
    }
    memcpy(x, bc, n * sizeof *x);
    if (sv)
        memcpy(sv, s, mn * sizeof *sv);
    if (info) {
        /* The residual from the untouched inputs: dgelsd only leaves it behind for full rank. */
        double r2 = 0.0;
        for (size_t i = 0; i < m; i++) {
            double ri = -b[i];
            for (size_t j = 0; j < n; j++)
                ri += a[i * n + j] * x[j];
            r2 += ri * ri;
        }
        info->rank = (size_t)rank;
        info->residual = sqrt(r2);
        info->rcond = rcond;
    }
    rc = PK_OK;
done:
    free(ac);
    return rc;
}
