/* Tests of the bordered factorisation of any inertia (pk_hessian_factor, pk_hessian_solve,
 * pk_hessian_apply) and of the exact index of pk_hessian_check: counts, ln|det| and solves against
 * dense LAPACKE on small systems (minima, the flat saddle above threshold, flat states of index
 * 2 and more, and the near-singular flat states just below and above gamma_c), and the exact
 * count of the out-of-plane pencil (pk_hessian_zz_inertia) against the dense z block. */
#include <lapacke.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pucker/hessian.h"
#include "pucker/threshold.h"
#include "stability/pencil_internal.h"
#include "testutil.h"

/* -- test data -- */

/* A single impurity, or the (an, am) impurity array when an or am is non-zero. */
static pk_model *array_at(pk_lattice_kind kind, long R, double gamma, long an, long am)
{
    pk_cell cell = kind == PK_LATTICE_TRI ? pk_cell_hex(R) : pk_cell_square(R);
    pk_impurities imp = {(an || am) ? PK_IMP_ARRAY : PK_IMP_SINGLE, an, am, 0, NULL};
    double kt = pk_kappa_tilde_for_gamma(kind, 0.1, 1.0, gamma, PK_OMEGA0_LINEAR);
    return tu_model(kind, cell, imp, 0.1, 1.0, kt);
}

static pk_model *single_at(pk_lattice_kind kind, long R, double gamma)
{
    return array_at(kind, R, gamma, 0, 0);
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
    double ln_err;  /* its round-off: LAPACK eigenvalues carry ~ nr eps ||K|| absolute error, so
                       each ln |w| is off by ~ nr eps ||K|| / |w| */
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
    double wmax = fmax(fabs(d.w[0]), fabs(d.w[d.nr - 1]));
    for (size_t i = 0; i < d.nr; i++)
        d.ln_err += (double)d.nr * 2.2e-16 * wmax / fabs(d.w[i]);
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
 * out (P K P, P = I - U U^T): the three (flat: two) smallest |eigenvalues| are the translations. A
 * second route to ln pdet K, independent of the fixed-node identity. */
static double dense_ln_pdet(const pk_hessian *h, const pk_model *m, int flat, double *ln_positive)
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
            /* with flat, z is frozen (identity rows): only the x and y translations */
            int tr = i < 3 * nn && j < 3 * nn && i % 3 == j % 3 && !(flat && i % 3 == 2);
            double u = tr ? 1.0 / (double)nn : 0.0;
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
    /* drop the three (flat: two) smallest |w| */
    for (int r = 0; r < (flat ? 2 : 3); r++) {
        size_t k = 0;
        for (size_t i = 1; i < n; i++)
            if (fabs(w[i]) < fabs(w[k]))
                k = i;
        w[k] = 1.0; /* ln 1 = 0 */
    }
    double s = 0.0, sp = 0.0;
    for (size_t i = 0; i < n; i++) {
        s += log(fabs(w[i]));
        if (w[i] > 0.0)
            sp += log(w[i]);
    }
    if (ln_positive)
        *ln_positive = sp;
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
    /* ln|det K_red| + d ln N, d translations removed; sums of ~n logarithms, each to the
     * round-off of the dense eigenvalue (d.ln_err), plus 1e-9 for the factor's pivots */
    double ntr = o->flat ? 2.0 : 3.0;
    assert_close(in.ln_abs_det, d.ln_abs + ntr * log((double)nn), 0.0, 1e-9 + d.ln_err);
    /* the identity pdet K = det K_{-f} N^d, by projection (10x: two products) */
    assert_close(in.ln_abs_det, dense_ln_pdet(h, m, o->flat, NULL), 0.0, 1e-8 + 10.0 * d.ln_err);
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
    long an, am;        /* impurity array (0, 0: a single impurity) */
} inertia_case;

static void test_dense_cases(void **state)
{
    (void)state;
    const inertia_case cases[] = {
        {"tri 6 buckled minimum", PK_LATTICE_TRI, 6, 30.0, 0, 0, 0, 0, 0, 0},
        {"square 5 buckled minimum", PK_LATTICE_SQUARE, 5, 30.0, 0, 0, 0, 0, 0, 0},
        {"tri 6 buckled, cell fixed", PK_LATTICE_TRI, 6, 30.0, 0, 0, 1, 0, 0, 0},
        {"tri 6 flat saddle", PK_LATTICE_TRI, 6, 30.0, 1, 0, 0, 1, 0, 0},
        {"square 5 flat saddle", PK_LATTICE_SQUARE, 5, 30.0, 1, 0, 0, 1, 0, 0},
        {"tri 6 flat saddle, cell fixed", PK_LATTICE_TRI, 6, 30.0, 1, 0, 1, 1, 0, 0},
        {"tri 6 flat state in 2D", PK_LATTICE_TRI, 6, 30.0, 1, 1, 0, 0, 0, 0},
        {"tri 6 flat, far above", PK_LATTICE_TRI, 6, 150.0, 1, 0, 0, 2, 0, 0},
        {"square 5 flat, far above", PK_LATTICE_SQUARE, 5, 150.0, 1, 0, 0, 2, 0, 0},
        {"tri 4 (2,2) array flat, far above", PK_LATTICE_TRI, 4, 60.0, 1, 0, 0, 2, 2, 2},
        {"square 4 (0,2) array flat, above", PK_LATTICE_SQUARE, 4, 25.0, 1, 0, 0, 2, 0, 2},
    };
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        const inertia_case *ic = &cases[c];
        pk_model *m = array_at(ic->kind, ic->R, ic->gamma, ic->an, ic->am);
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
        /* pk_hessian_check counts with the same machinery; its ln of the positive part drops
         * ln |lambda| of the negative eigenvalues (Lanczos, to ~1e-10 relative) */
        pk_hessian_result res;
        o.n_eigen = neg + 1 <= PK_HESSIAN_MAX_EIGEN ? (int)neg + 1 : PK_HESSIAN_MAX_EIGEN;
        pk_err err2 = {0, ""};
        assert_int_equal(pk_hessian_check(h, x, &o, &res, NULL, NULL, &err2), PK_OK);
        assert_int_equal(res.index, neg);
        assert_true(res.index_exact);
        assert_false(res.index_is_estimate);
        assert_int_equal(res.is_minimum, neg == 0);
        /* the negative eigenvalues must all be among the Lanczos estimates, which miss copies
         * of degenerate eigenvalues (the hexagonal cell's pairs): NAN then */
        long lz_neg = 0;
        for (int i = 0; i < res.n_eigen; i++)
            lz_neg += res.eigen[i] < 0.0;
        if (lz_neg != res.index || res.n_eigen == lz_neg) {
            assert_true(isnan(res.ln_prod_positive));
        } else {
            /* against the dense spectrum with the translations projected out */
            double lp = 0.0;
            dense_ln_pdet(h, m, o.flat, &lp);
            assert_close(res.ln_prod_positive, lp, 0.0, 1e-8);
        }
        free(x);
        pk_hessian_destroy(h);
        pk_model_destroy(m);
    }
}

/* -- near-singular: the flat state just below and just above gamma_c -- */

/* The 2D-relaxed flat state of m0 (n_dof doubles, malloc'ed) and its linear threshold in *tr. */
static double *flat_at_threshold(const pk_model *m0, pk_threshold_result *tr)
{
    double *x = malloc(pk_model_n_dof(m0) * sizeof *x);
    assert_non_null(x);
    pk_threshold_opts to = pk_threshold_opts_default();
    pk_err err = {0, ""};
    assert_int_equal(pk_threshold_linear(m0, &to, tr, x, NULL, NULL, &err), PK_OK);
    assert_true(tr->has_threshold);
    return x;
}

/* m0 with bending rigidity kt (pk_model_destroy). */
static pk_model *with_kt(const pk_model *m0, double kt)
{
    pk_params p = pk_model_params(m0);
    p.kappa_tilde = kt;
    pk_err err = {0, ""};
    pk_model *m = pk_model_with_params(m0, &p, &err);
    assert_non_null(m);
    return m;
}

static void test_near_threshold(void **state)
{
    (void)state;
    const pk_lattice_kind kinds[2] = {PK_LATTICE_TRI, PK_LATTICE_SQUARE};
    const long Rs[2] = {6, 5};
    for (int c = 0; c < 2; c++) {
        pk_model *m0 = single_at(kinds[c], Rs[c], 30.0);
        pk_threshold_result tr;
        double *x = flat_at_threshold(m0, &tr);
        pk_err err = {0, ""};
        /* kt_hi: flat state stable (gamma just below gamma_c); kt_lo: unstable, just above.
         * At the bracket itself (1e-8 apart) the lowest eigenvalue is ~5e-12, at the round-off
         * of both the dense and the sparse computation; 1e-6 beyond it, ~5e-10, well outside */
        for (int s = 0; s < 4; s++) {
            int above = s % 2;
            double off = s < 2 ? 1e-6 : 0.0;
            pk_model *m = with_kt(m0, above ? tr.kt_lo * (1.0 - off) : tr.kt_hi * (1.0 + off));
            pk_hessian *h = pk_hessian_create(m, &err);
            assert_non_null(h);
            pk_hessian_opts o = pk_hessian_opts_default();
            char name[64];
            snprintf(name, sizeof name, "%s, %s gamma_c by %g", c ? "square 5" : "tri 6",
                     above ? "above" : "below", off);
            long want = above ? tr.mode_multiplicity : 0; /* the test data, checked below */
            if (off > 0.0) {
                long neg = -1;
                check_against_dense(h, m, x, &o, name, &neg);
                assert_int_equal(neg, want);
            } else {
                /* inside the round-off: a proved count or a proved bracket of it */
                pk_hessian_inertia in;
                int rc = pk_hessian_factor(h, x, &o, NULL, 0, &in, &err);
                assert_true(rc == PK_OK || rc == PK_ENUMERIC);
                dense_ref d = dense_reduced(h, m, o.fixed_node, 0, 0);
                printf("# %s: n_neg %ld n_zero %ld exact %d (dense %ld, min |lambda| %.3g)\n", name,
                       in.n_negative, in.n_zero, in.is_exact, d.neg, d.min_abs);
                assert_true(in.has_border_proof);
                assert_int_equal(in.is_exact, in.n_zero == 0);
                assert_true(in.n_negative <= want && want <= in.n_negative + in.n_zero);
                dense_free(&d);
            }
            pk_hessian_destroy(h);
            pk_model_destroy(m);
        }
        free(x);
        pk_model_destroy(m0);
    }
}

/* -- the out-of-plane pencil: pk_hessian_zz_inertia against the dense z block -- */

/* Negative eigenvalues of the z block of the dense K of the last assembly at a flat state (the
 * pencil kt*B + S; node `fixed` deleted), and the smallest |eigenvalue| relative to the largest. */
static long dense_zz_negative(const pk_hessian *h, const pk_model *m, size_t fixed, double *gap)
{
    size_t n = pk_model_n_dof(m), nn = pk_model_n_nodes(m), nr = nn - 1;
    double *H = malloc(n * n * sizeof *H), *a = malloc(nr * nr * sizeof *a);
    double *w = malloc(nr * sizeof *w);
    assert_non_null(H);
    assert_non_null(a);
    assert_non_null(w);
    pk_err err = {0, ""};
    assert_int_equal(pk_hessian_to_dense(h, H, &err), PK_OK);
    for (size_t i = 0, r = 0; i < nn; i++) {
        if (i == fixed)
            continue;
        for (size_t j = 0, c = 0; j < nn; j++)
            if (j != fixed)
                a[r * nr + c++] = H[(3 * i + 2) * n + 3 * j + 2];
        r++;
    }
    assert_int_equal(
        LAPACKE_dsyev(LAPACK_ROW_MAJOR, 'N', 'U', (lapack_int)nr, a, (lapack_int)nr, w), 0);
    long neg = 0;
    double wmin = INFINITY, wmax = fmax(fabs(w[0]), fabs(w[nr - 1]));
    for (size_t i = 0; i < nr; i++) {
        neg += w[i] < 0.0;
        wmin = fmin(wmin, fabs(w[i]));
    }
    *gap = wmin / wmax;
    free(H);
    free(a);
    free(w);
    return neg;
}

static void test_pencil_inertia(void **state)
{
    (void)state;
    /* a single impurity on both hosts, and a (2,0) array whose flat state has several soft modes */
    const struct {
        pk_lattice_kind kind;
        long R, an, am;
    } cases[3] = {
        {PK_LATTICE_TRI, 6, 0, 0}, {PK_LATTICE_SQUARE, 5, 0, 0}, {PK_LATTICE_TRI, 6, 2, 0}};
    /* kt as multiples of the threshold bracket: above (stable), 1e-6 and 1e-5 below it (1e-5 =
     * 1000 rtol: where threshold.c counts the multiplicity when the count at kt_lo itself is
     * inside the round-off), and deeper, where more modes are unstable */
    const double f[6] = {2.0, 1.0 + 1e-6, 1.0 - 1e-6, 1.0 - 1e-5, 0.5, 0.2};
    int n_exact = 0, n_many = 0;
    for (int c = 0; c < 3; c++) {
        pk_model *m0 = array_at(cases[c].kind, cases[c].R, 30.0, cases[c].an, cases[c].am);
        pk_threshold_result tr;
        double *x = flat_at_threshold(m0, &tr);
        pk_err err = {0, ""};
        assert_true(tr.mode_multiplicity_exact);
        pk_hessian_zz *zz = pk_hessian_zz_create(m0, x, 0, &err);
        assert_non_null(zz);
        for (int s = 0; s < 6; s++) {
            double kt = f[s] >= 1.0 ? tr.kt_hi * f[s] : tr.kt_lo * f[s];
            long neg = -1;
            int exact = -1;
            assert_int_equal(pk_hessian_zz_inertia(zz, kt, &neg, &exact, &err), PK_OK);
            pk_model *m = with_kt(m0, kt);
            pk_hessian *h = pk_hessian_create(m, &err);
            assert_non_null(h);
            pk_hessian_opts o = pk_hessian_opts_default();
            assert_int_equal(pk_hessian_assemble(h, x, &o, &err), PK_OK);
            double gap;
            long want = dense_zz_negative(h, m, 0, &gap);
            printf("# pencil case %d, kt = %.6g: %ld negative (exact %d), dense %ld, gap %.3g\n", c,
                   kt, neg, exact, want, gap);
            /* the test data first: 1e-6 from the bracket the smallest eigenvalue is ~5e-10 of the
             * largest (test_near_threshold), far above LAPACK's ~nr eps */
            assert_true(gap > 1e-12);
            if (want <= PK_HESSIAN_MAX_BORDER) {
                assert_int_equal(exact, 1); /* the border holds every negative mode */
                assert_int_equal(neg, want);
                n_exact++;
            } else {
                n_many++; /* the LDL^T estimate: not asserted, it is not a proof */
            }
            if (s == 2 || s == 3) /* what threshold.c reported: no other mode in between */
                assert_int_equal(want, tr.mode_multiplicity);
            pk_hessian_destroy(h);
            pk_model_destroy(m);
        }
        pk_hessian_zz_destroy(zz);
        free(x);
        pk_model_destroy(m0);
    }
    printf("# pencil: %d exact counts, %d beyond the border\n", n_exact, n_many);
    assert_true(n_exact >= 12); /* at least the stable and near-threshold points of each case */
}

/* -- hints, the fallback, errors -- */

/* Unit eigenvectors (full n_dof layout, zero on the deleted dofs) of the negative eigenvalues of
 * the dense reduced K; returns their count. */
static int dense_negative_modes(const dense_ref *d, size_t n, double *modes, int max)
{
    double *a = malloc(d->nr * d->nr * sizeof *a), *w = malloc(d->nr * sizeof *w);
    assert_non_null(a);
    assert_non_null(w);
    memcpy(a, d->Hr, d->nr * d->nr * sizeof *a);
    assert_int_equal(
        LAPACKE_dsyev(LAPACK_ROW_MAJOR, 'V', 'U', (lapack_int)d->nr, a, (lapack_int)d->nr, w), 0);
    int k = 0;
    for (; k < max && k < (int)d->nr && w[k] < 0.0; k++) {
        double *v = modes + (size_t)k * n;
        memset(v, 0, n * sizeof *v);
        for (size_t i = 0; i < d->nr; i++)
            v[d->keep[i]] = a[i * d->nr + k];
    }
    free(a);
    free(w);
    return k;
}

static void test_hints_fallback_errors(void **state)
{
    (void)state;
    pk_model *m = single_at(PK_LATTICE_TRI, 6, 30.0);
    size_t n = pk_model_n_dof(m);
    pk_err err = {0, ""};
    pk_hessian *h = pk_hessian_create(m, &err);
    assert_non_null(h);
    double *v = calloc(n, sizeof *v), *kv = malloc(n * sizeof *kv);
    assert_non_null(v);
    assert_non_null(kv);
    /* nothing assembled, nothing factorised */
    assert_int_equal(pk_hessian_apply(h, v, kv, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "assembled"));
    assert_int_equal(pk_hessian_solve(h, v, kv, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "pk_hessian_factor"));
    double *x = stationary(h, m, 1);
    pk_hessian_opts o = pk_hessian_opts_default();
    pk_hessian_inertia in;
    assert_int_equal(pk_hessian_factor(h, x, &o, NULL, -1, &in, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "hint"));
    assert_int_equal(pk_hessian_factor(h, x, &o, NULL, 2, &in, &err), PK_EINVAL);
    o.fixed_node = pk_model_n_nodes(m);
    assert_int_equal(pk_hessian_factor(h, x, &o, NULL, 0, &in, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "fixed node"));
    o = pk_hessian_opts_default();
    /* hints: the dense negative modes of the flat saddle */
    assert_int_equal(pk_hessian_assemble(h, x, &o, &err), PK_OK);
    dense_ref d = dense_reduced(h, m, o.fixed_node, 0, 0);
    double *modes = malloc(4 * n * sizeof *modes);
    assert_non_null(modes);
    int nm = dense_negative_modes(&d, n, modes, 4);
    assert_int_equal(nm, d.neg);
    assert_int_equal(pk_hessian_factor(h, x, &o, modes, nm, &in, &err), PK_OK);
    assert_true(in.is_exact && in.has_border_proof);
    assert_int_equal(in.n_negative, d.neg);
    assert_true(in.n_border >= 3 + 1);             /* the strains and at least one node dof */
    for (int t = 0; t < (int)in.n_border - 3; t++) /* the border avoids the fixed node */
        assert_true(in.border_dof[t] / 3 != (long)o.fixed_node);
    /* a failed factor call leaves nothing to solve with */
    assert_int_equal(pk_hessian_solve(h, v, kv, &err), PK_OK);
    assert_int_equal(pk_hessian_factor(h, x, &o, NULL, -1, &in, &err), PK_EINVAL);
    assert_int_equal(pk_hessian_solve(h, v, kv, &err), PK_EINVAL);
    assert_int_equal(pk_hessian_factor(h, x, &o, modes, nm, &in, &err), PK_OK);
    /* a check without the index count refactorises otherwise: the factorisation is gone */
    pk_hessian_result res;
    o.want_index = 0;
    assert_int_equal(pk_hessian_check(h, x, &o, &res, NULL, NULL, &err), PK_OK);
    assert_int_equal(pk_hessian_solve(h, v, kv, &err), PK_EINVAL);
    o.want_index = 1;
    dense_free(&d);
    free(x);
    /* the fallback: far above threshold the flat state has more negative eigenvalues than the
     * border can hold; the count is then the LDL^T estimate and says so */
    pk_model *m2 = single_at(PK_LATTICE_TRI, 6, 3000.0);
    pk_hessian *h2 = pk_hessian_create(m2, &err);
    assert_non_null(h2);
    x = stationary(h2, m2, 1);
    int rc = pk_hessian_factor(h2, x, &o, NULL, 0, &in, &err);
    d = dense_reduced(h2, m2, o.fixed_node, 0, 0);
    printf("# tri 6 flat at gamma 3000: rc %d, n_neg %ld (dense %ld), exact %d, proof %d, "
           "border %ld, factorisations %ld\n",
           rc, in.n_negative, d.neg, in.is_exact, in.has_border_proof, in.n_border,
           in.factorizations);
    assert_true(d.neg > PK_HESSIAN_MAX_BORDER); /* the test data */
    assert_int_equal(rc, PK_OK);
    assert_false(in.is_exact);
    assert_false(in.has_border_proof);
    assert_true(isnan(in.ln_abs_det));
    /* the estimate and its solves work on this matrix (exact in exact arithmetic) */
    assert_int_equal(in.n_negative, d.neg);
    assert_int_equal(pk_hessian_solve(h2, v, kv, &err), PK_OK);
    assert_int_equal(pk_hessian_check(h2, x, &o, &res, NULL, NULL, &err), PK_OK);
    assert_false(res.index_exact);
    assert_true(res.index_is_estimate);
    assert_int_equal(res.index, d.neg);
    dense_free(&d);
    free(x);
    free(modes);
    free(v);
    free(kv);
    pk_hessian_destroy(h2);
    pk_model_destroy(m2);
    pk_hessian_destroy(h);
    pk_model_destroy(m);
}

/* -- a larger saddle: the solve's residual through pk_hessian_apply -- */

static void test_solve_residual(void **state)
{
    (void)state;
    pk_model *m = single_at(PK_LATTICE_TRI, 16, 30.0); /* 768 nodes: no dense reference */
    size_t n = pk_model_n_dof(m), fixed = 5;
    pk_err err = {0, ""};
    pk_hessian *h = pk_hessian_create(m, &err);
    assert_non_null(h);
    double *x = stationary(h, m, 1);
    pk_hessian_opts o = pk_hessian_opts_default();
    o.fixed_node = fixed;
    pk_hessian_inertia in;
    assert_int_equal(pk_hessian_factor(h, x, &o, NULL, 0, &in, &err), PK_OK);
    assert_true(in.is_exact);
    assert_true(in.n_negative >= 1); /* the flat state above threshold is a saddle */
    double *rhs = malloc(n * sizeof *rhs), *sol = malloc(n * sizeof *sol);
    double *kv = malloc(n * sizeof *kv);
    assert_non_null(rhs);
    assert_non_null(sol);
    assert_non_null(kv);
    uint64_t s = 5;
    for (size_t i = 0; i < n; i++)
        rhs[i] = tu_rand(&s);
    assert_int_equal(pk_hessian_solve(h, rhs, sol, &err), PK_OK);
    assert_int_equal(pk_hessian_apply(h, sol, kv, &err), PK_OK);
    /* sol is 0 on the fixed node, so K sol = rhs on every other row. A backward-stable solve
     * leaves a residual of a few eps ||K|| ||sol||; ||K|| <= its largest row sum ~ 10, and the
     * allowance is 1e3 eps for the n-term sums */
    double smax = 0.0, rmax = 0.0;
    for (size_t i = 0; i < n; i++)
        smax = fmax(smax, fabs(sol[i]));
    for (size_t i = 0; i < n; i++)
        if (i >= n - 3 || i / 3 != fixed)
            rmax = fmax(rmax, fabs(kv[i] - rhs[i]));
    printf("# tri 16 flat saddle: index %ld, border %ld, max |sol| %.3g, max residual %.3g\n",
           in.n_negative, in.n_border, smax, rmax);
    assert_true(rmax <= 1e3 * 2.2e-16 * 10.0 * smax);
    for (int a = 0; a < 3; a++)
        assert_true(sol[3 * fixed + a] == 0.0);
    free(rhs);
    free(sol);
    free(kv);
    free(x);
    pk_hessian_destroy(h);
    pk_model_destroy(m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_dense_cases),    cmocka_unit_test(test_near_threshold),
        cmocka_unit_test(test_pencil_inertia), cmocka_unit_test(test_hints_fallback_errors),
        cmocka_unit_test(test_solve_residual),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
