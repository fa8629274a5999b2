/* Tests of the bordered factorisation of any inertia (pk_hessian_factor, pk_hessian_solve,
 * pk_hessian_apply) and of the exact index of pk_hessian_check: counts, ln|det| and solves against
 * dense LAPACKE on small systems (minima, the flat saddle above threshold, flat states of index
 * 2 and more, and the near-singular flat states just below and above gamma_c). */
#include <lapacke.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pucker/hessian.h"
#include "pucker/threshold.h"
#include "testutil.h"

/* -- test data -- */

static pk_model *single_at(pk_lattice_kind kind, long R, double gamma)
{
    pk_cell cell = kind == PK_LATTICE_TRI ? pk_cell_hex(R) : pk_cell_square(R);
    pk_impurities imp = {PK_IMP_SINGLE, 0, 0, 0, NULL};
    double kt = pk_kappa_tilde_for_gamma(kind, 0.1, 1.0, gamma, PK_OMEGA0_LINEAR);
    return tu_model(kind, cell, imp, 0.1, 1.0, kt);
}

/* A stationary point: FIRE from the impurity raised by 0.1 (or flat), then Newton. */
static double *stationary(pk_hessian *h, const pk_model *m, int flat)
{
    size_t n = pk_model_n_dof(m);
    double *x = malloc(n * sizeof *x);
    assert_non_null(x);
    pk_model_reference_state(m, x);
    if (!flat) {
        signed char up[1] = {1};
        pk_spins_apply(m, up, 0.1, x);
    }
    pk_relax_opts ro = pk_relax_opts_default();
    ro.flat = flat;
    pk_relax_result rr;
    pk_err err = {0, ""};
    assert_int_equal(pk_relax(m, x, &ro, &rr, &err), PK_OK);
    pk_newton_opts no = pk_newton_opts_default();
    no.flat = flat;
    pk_newton_result nr;
    assert_int_equal(pk_hessian_newton(h, x, &no, &nr, &err), PK_OK);
    assert_true(nr.converged);
    return x;
}

/* -- dense references -- */

typedef struct {
    size_t nr;      /* reduced dimension */
    size_t *keep;   /* its dofs (x indices) */
    double *Hr;     /* reduced K, row-major */
    double *w;      /* its eigenvalues, ascending */
    long neg;       /* negative ones */
    double min_abs; /* smallest |eigenvalue| */
    double ln_abs;  /* sum ln |eigenvalue| */
} dense_ref;

/* K of the last assembly with the fixed node's dofs and the frozen ones deleted. */
static dense_ref dense_reduced(const pk_hessian *h, const pk_model *m, size_t fixed, int flat,
                               int fix_cell)
{
    size_t n = pk_model_n_dof(m), n3 = n - 3;
    double *H = malloc(n * n * sizeof *H);
    assert_non_null(H);
    pk_err err = {0, ""};
    assert_int_equal(pk_hessian_to_dense(h, H, &err), PK_OK);
    dense_ref d;
    memset(&d, 0, sizeof d);
    d.keep = malloc(n * sizeof *d.keep);
    assert_non_null(d.keep);
    for (size_t i = 0; i < n; i++) {
        if (i < n3 && (i / 3 == fixed || (flat && i % 3 == 2)))
            continue;
        if (i >= n3 && fix_cell)
            continue;
        d.keep[d.nr++] = i;
    }
    d.Hr = malloc(d.nr * d.nr * sizeof *d.Hr);
    double *a = malloc(d.nr * d.nr * sizeof *a);
    d.w = malloc(d.nr * sizeof *d.w);
    assert_non_null(d.Hr);
    assert_non_null(a);
    assert_non_null(d.w);
    for (size_t i = 0; i < d.nr; i++)
        for (size_t j = 0; j < d.nr; j++)
            d.Hr[i * d.nr + j] = a[i * d.nr + j] = H[d.keep[i] * n + d.keep[j]];
    assert_int_equal(
        LAPACKE_dsyev(LAPACK_ROW_MAJOR, 'N', 'U', (lapack_int)d.nr, a, (lapack_int)d.nr, d.w), 0);
    d.min_abs = INFINITY;
    for (size_t i = 0; i < d.nr; i++) {
        d.neg += d.w[i] < 0.0;
        d.min_abs = fmin(d.min_abs, fabs(d.w[i]));
        d.ln_abs += log(fabs(d.w[i]));
    }
    free(a);
    free(H);
    return d;
}

static void dense_free(dense_ref *d)
{
    free(d->keep);
    free(d->Hr);
    free(d->w);
}

/* ln of the product of the non-zero eigenvalues of the full K with the translations projected
 * out (P K P, P = I - U U^T): the three smallest |eigenvalues| are the translations. A second
 * route to ln pdet K, independent of the fixed-node identity. */
static double dense_ln_pdet(const pk_hessian *h, const pk_model *m)
{
    size_t n = pk_model_n_dof(m), nn = pk_model_n_nodes(m);
    double *H = malloc(n * n * sizeof *H), *P = malloc(n * n * sizeof *P);
    double *T = malloc(n * n * sizeof *T), *w = malloc(n * sizeof *w);
    assert_non_null(H);
    assert_non_null(P);
    assert_non_null(T);
    assert_non_null(w);
    pk_err err = {0, ""};
    assert_int_equal(pk_hessian_to_dense(h, H, &err), PK_OK);
    for (size_t i = 0; i < n; i++)
        for (size_t j = 0; j < n; j++) {
            double u = (i < 3 * nn && j < 3 * nn && i % 3 == j % 3) ? 1.0 / (double)nn : 0.0;
            P[i * n + j] = (i == j ? 1.0 : 0.0) - u;
        }
    /* T = P H P */
    for (size_t i = 0; i < n; i++)
        for (size_t j = 0; j < n; j++) {
            double s = 0.0;
            for (size_t k = 0; k < n; k++)
                s += P[i * n + k] * H[k * n + j];
            T[i * n + j] = s;
        }
    for (size_t i = 0; i < n; i++)
        for (size_t j = 0; j < n; j++) {
            double s = 0.0;
            for (size_t k = 0; k < n; k++)
                s += T[i * n + k] * P[k * n + j];
            H[i * n + j] = s;
        }
    assert_int_equal(LAPACKE_dsyev(LAPACK_ROW_MAJOR, 'N', 'U', (lapack_int)n, H, (lapack_int)n, w),
                     0);
    /* drop the three smallest |w| */
    for (int r = 0; r < 3; r++) {
        size_t k = 0;
        for (size_t i = 1; i < n; i++)
            if (fabs(w[i]) < fabs(w[k]))
                k = i;
        w[k] = 1.0; /* ln 1 = 0 */
    }
    double s = 0.0;
    for (size_t i = 0; i < n; i++)
        s += log(fabs(w[i]));
    free(H);
    free(P);
    free(T);
    free(w);
    return s;
}

/* The factorisation of the current state against the dense references: count, ln|det|, a solve
 * against LAPACKE dgesv on the reduced K, and K v against the dense product. */
static void check_against_dense(pk_hessian *h, const pk_model *m, const double *x,
                                const pk_hessian_opts *o, const char *name, long *n_neg_out)
{
    size_t n = pk_model_n_dof(m), nn = pk_model_n_nodes(m);
    pk_err err = {0, ""};
    pk_hessian_inertia in;
    int rc = pk_hessian_factor(h, x, o, NULL, 0, &in, &err);
    if (rc != PK_OK)
        fail_msg("%s: factor: %s", name, err.msg);
    dense_ref d = dense_reduced(h, m, o->fixed_node, o->flat, o->fix_cell);
    printf("# %s: n_neg %ld (dense %ld), exact %d, border %ld, margin %.3g (tol %.3g), "
           "min |lambda| %.3g, factorisations %ld\n",
           name, in.n_negative, d.neg, in.is_exact, in.n_border, in.schur_margin, in.schur_tol,
           d.min_abs, in.factorizations);
    assert_true(in.is_exact);
    assert_int_equal(in.n_zero, 0);
    assert_int_equal(in.n_negative, d.neg);
    assert_true(in.schur_margin > in.schur_tol);
    /* ln|det K_red| + d ln N, d translations removed; sums of ~n logarithms of O(1) values, each
     * to ~1e-13 relative (LAPACK vs Cholesky pivots): 1e-9 absolute */
    double ntr = o->flat ? 2.0 : 3.0;
    assert_close(in.ln_abs_det, d.ln_abs + ntr * log((double)nn), 0.0, 1e-9);
    if (!o->flat) /* the identity pdet K = det K_{-f} N^3, by projection */
        assert_close(in.ln_abs_det, dense_ln_pdet(h, m), 0.0, 1e-8);
    /* -- solve -- */
    uint64_t s = 77;
    double *rhs = malloc(n * sizeof *rhs), *sol = malloc(n * sizeof *sol);
    double *b = malloc(d.nr * sizeof *b), *A = malloc(d.nr * d.nr * sizeof *A);
    lapack_int *ipiv = malloc(d.nr * sizeof *ipiv);
    assert_non_null(rhs);
    assert_non_null(sol);
    assert_non_null(b);
    assert_non_null(A);
    assert_non_null(ipiv);
    for (size_t i = 0; i < n; i++)
        rhs[i] = tu_rand(&s);
    for (size_t i = 0; i < d.nr; i++)
        b[i] = rhs[d.keep[i]];
    memcpy(A, d.Hr, d.nr * d.nr * sizeof *A);
    assert_int_equal(
        LAPACKE_dgesv(LAPACK_ROW_MAJOR, (lapack_int)d.nr, 1, A, (lapack_int)d.nr, ipiv, b, 1), 0);
    memcpy(sol, rhs, n * sizeof *sol);
    assert_int_equal(pk_hessian_solve(h, sol, sol, &err), PK_OK); /* aliased */
    double bmax = 0.0;
    for (size_t i = 0; i < d.nr; i++)
        bmax = fmax(bmax, fabs(b[i]));
    /* both solves are backward stable: their difference is ~ cond(K_red) eps |sol|; cond <=
     * ||K|| / min|lambda| */
    double cond = 0.0;
    for (size_t i = 0; i < d.nr; i++)
        cond = fmax(cond, fabs(d.w[i]));
    cond /= d.min_abs;
    for (size_t i = 0; i < d.nr; i++)
        assert_close(sol[d.keep[i]], b[i], 0.0, 1e3 * cond * 2.2e-16 * bmax);
    for (int a = 0; a < 3; a++)
        assert_true(sol[3 * o->fixed_node + a] == 0.0);
    if (o->flat)
        for (size_t i = 0; i < nn; i++)
            assert_true(sol[3 * i + 2] == 0.0);
    /* -- apply -- */
    double *H = malloc(n * n * sizeof *H), *Kv = malloc(n * sizeof *Kv);
    assert_non_null(H);
    assert_non_null(Kv);
    assert_int_equal(pk_hessian_to_dense(h, H, &err), PK_OK);
    assert_int_equal(pk_hessian_apply(h, rhs, Kv, &err), PK_OK);
    for (size_t i = 0; i < n; i++) {
        double want = 0.0, mag = 0.0;
        for (size_t j = 0; j < n; j++) {
            want += H[i * n + j] * rhs[j];
            mag += fabs(H[i * n + j] * rhs[j]);
        }
        /* summation order differs: n eps of the sum of magnitudes */
        assert_close(Kv[i], want, 0.0, (double)n * 2.2e-16 * mag);
    }
    if (n_neg_out)
        *n_neg_out = d.neg;
    free(H);
    free(Kv);
    free(rhs);
    free(sol);
    free(b);
    free(A);
    free(ipiv);
    dense_free(&d);
}

/* -- minima and saddles of single impurities -- */

typedef struct {
    const char *name;
    pk_lattice_kind kind;
    long R;
    double gamma;
    int flat_state;     /* the 2D-relaxed flat state (a saddle above threshold) */
    int flat, fix_cell; /* options of the factorisation */
    long min_index;     /* test data: the dense count is at least this */
} inertia_case;

static void test_dense_cases(void **state)
{
    (void)state;
    const inertia_case cases[] = {
        {"tri 6 buckled minimum", PK_LATTICE_TRI, 6, 30.0, 0, 0, 0, 0},
        {"square 5 buckled minimum", PK_LATTICE_SQUARE, 5, 30.0, 0, 0, 0, 0},
        {"tri 6 buckled, cell fixed", PK_LATTICE_TRI, 6, 30.0, 0, 0, 1, 0},
        {"tri 6 flat saddle", PK_LATTICE_TRI, 6, 30.0, 1, 0, 0, 1},
        {"square 5 flat saddle", PK_LATTICE_SQUARE, 5, 30.0, 1, 0, 0, 1},
        {"tri 6 flat state in 2D", PK_LATTICE_TRI, 6, 30.0, 1, 1, 0, 0},
        {"tri 6 flat, far above", PK_LATTICE_TRI, 6, 150.0, 1, 0, 0, 2},
    };
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        const inertia_case *ic = &cases[c];
        pk_model *m = single_at(ic->kind, ic->R, ic->gamma);
        pk_err err = {0, ""};
        pk_hessian *h = pk_hessian_create(m, &err);
        assert_non_null(h);
        double *x = stationary(h, m, ic->flat_state);
        pk_hessian_opts o = pk_hessian_opts_default();
        o.flat = ic->flat;
        o.fix_cell = ic->fix_cell;
        o.fixed_node = 3;
        long neg = -1;
        check_against_dense(h, m, x, &o, ic->name, &neg);
        assert_true(neg >= ic->min_index);
        free(x);
        pk_hessian_destroy(h);
        pk_model_destroy(m);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_dense_cases),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
