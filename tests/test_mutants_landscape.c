/* Stationary points of index 2 in the saddle search (landscape.h), the cases make mutate showed no
 * other test reaching: the single impurity on the triangular host far above threshold (R = 6,
 * eps = 0.1, k = 1, kt = 0.007, about twice the threshold's gamma), whose flat state has two
 * unstable bending modes. The index is counted independently: the eigenvalues of a dense
 * finite-difference Hessian (central differences of the analytic gradient, node 0 fixed, strains
 * included) by LAPACK. Without the escape the search must stop on the flat state with status
 * HIGHER_INDEX and that index; with it, it must leave the flat state and end on a point whose
 * dense count is 1. */
#include <lapacke.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pucker/landscape.h"
#include "testutil.h"

#define KT_FAR 0.007

/* The relaxed states (tu_relaxed): the single impurity up, grad_tol 1e-11 as in
 * test_landscape.c (the energy error ~ g^2 / lambda is ~1e-18) */
static const signed char up = 1;

static pk_model *model_far(void)
{
    pk_impurities imp = {PK_IMP_SINGLE, 0, 0, 0, NULL};
    return tu_model(PK_LATTICE_TRI, pk_cell_hex(6), imp, 0.1, 1.0, KT_FAR);
}

/* The number of negative eigenvalues of the Hessian at x with node 0 fixed (its three coordinates
 * removed: the translations), strains included, from a dense finite-difference Hessian. Fails
 * when an eigenvalue is too close to zero to be counted. */
static long dense_index(const pk_model *m, const double *x0, double *lowest)
{
    size_t nd = pk_model_n_dof(m);
    int n = (int)nd - 3;
    double *x = malloc(nd * sizeof *x), *w = malloc((size_t)n * sizeof *w);
    size_t *idx = malloc((size_t)n * sizeof *idx);
    assert_true(x && w && idx);
    memcpy(x, x0, nd * sizeof *x);
    for (int j = 0; j < n; j++)
        idx[j] = (size_t)j + 3; /* all but node 0's coordinates */
    /* h = 1e-5: O(h^2) = 1e-10 truncation, round-off ~1e-16 / h = 1e-11 */
    tu_fd_hessian_eigen(m, x, idx, n, 1e-5, w);
    long neg = 0;
    for (int i = 0; i < n; i++) {
        /* 1e-7: a thousand times the 1e-10 error of the differences; the smallest |eigenvalue|
         * of these states is ~1e-5 (measured), so nothing is lost to the margin */
        if (fabs(w[i]) < 1e-7)
            fail_msg("eigenvalue %d = %g is too close to zero to count", i, w[i]);
        neg += w[i] < 0.0;
    }
    *lowest = w[0];
    free(x);
    free(idx);
    free(w);
    return neg;
}

static void test_index_two_flat_state(void **state)
{
    (void)state;
    pk_model *m = model_far();
    pk_err err = {0, ""};
    double e_up, e_flat, lam;
    double *x_up = tu_relaxed(m, &up, 0.1, 0, 1e-11, &e_up);
    double *x_flat = tu_relaxed(m, &up, 0.0, 1, 1e-11, &e_flat);
    /* the test data first: the flat state is stationary with two negative modes, the up state
     * a minimum below it */
    long n_flat = dense_index(m, x_flat, &lam);
    assert_int_equal(n_flat, 2);
    assert_int_equal(dense_index(m, x_up, &lam), 0);
    assert_true(e_up < e_flat - 1e-3);

    /* -- no escape: the search stops on the flat state and says it is not a saddle -- */
    pk_saddle_opts so = pk_saddle_opts_default();
    so.escape = 0;
    pk_saddle *s = pk_saddle_create(m, &so, &err);
    assert_non_null(s);
    size_t flip = 0;
    pk_saddle_result sr;
    if (pk_saddle_run(s, x_up, &flip, 1, &sr, &err) != PK_OK)
        fail_msg("saddle: %s", err.msg);
    assert_int_equal(sr.status, PK_LANDSCAPE_HIGHER_INDEX);
    assert_int_equal(sr.saddle.index, n_flat);
    assert_true(sr.saddle.index_exact);
    assert_true(sr.saddle.max_grad <= 1e-10);          /* issue 13's convergence criterion */
    assert_close(sr.saddle.energy, e_flat, 1e-9, 0.0); /* issue 13's energy accuracy */
    assert_int_equal(dense_index(m, pk_saddle_state(s, 0), &lam), n_flat);
    assert_int_equal(sr.escaped_index, 0);
    assert_null(pk_saddle_state(s, 1)); /* no descent from a point that is not a saddle */
    pk_saddle_destroy(s);

    /* -- with the escape: from the flat state along its softer negative mode to an index-1 point
     * below it -- */
    so.escape = 1;
    s = pk_saddle_create(m, &so, &err);
    assert_non_null(s);
    if (pk_saddle_run(s, x_up, &flip, 1, &sr, &err) != PK_OK)
        fail_msg("saddle: %s", err.msg);
    assert_int_equal(sr.escaped_index, n_flat);
    assert_close(sr.escaped_energy, e_flat, 1e-9, 0.0);
    assert_int_equal(sr.status, PK_LANDSCAPE_SADDLE);
    assert_int_equal(sr.saddle.index, 1);
    assert_true(sr.saddle.index_exact);
    assert_true(sr.saddle.max_grad <= 1e-10);
    const double *xs = pk_saddle_state(s, 0);
    assert_non_null(xs);
    assert_int_equal(dense_index(m, xs, &lam), 1);
    /* a different stationary point than the flat state: below it, above the minimum */
    assert_true(sr.saddle.energy < e_flat - 1e-6);
    assert_true(sr.saddle.energy > e_up);
    assert_true(sr.saddle.lowest_eigenvalue < 0.0);
    pk_saddle_destroy(s);
    free(x_up);
    free(x_flat);
    pk_model_destroy(m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_index_two_flat_state),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
