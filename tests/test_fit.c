/* Coupling fits: exact recovery from a pure Ising model, standard errors that match the scatter,
 * outliers, rank deficiency, and input errors. */
#include "testutil.h"

#include <stdlib.h>
#include <string.h>

#include "pucker/fit.h"

/* Ising energies per site on the triangular superlattice from the shell correlations of the
 * seven candidate states (ISING-STATES.md): phi_s = 3 c_s. A pure J1-J3 model must be recovered
 * to round-off, with zero residual and zero LOO error. */
static void test_exact_recovery(void **state)
{
    (void)state;
    const double(*c)[3] = tu_ising_state_corr;         /* the table of ISING-STATES.md */
    const double J[4] = {-0.25, 0.013, 0.004, 0.0021}; /* E0, J1, J2, J3 */
    double phi[7 * 3], e[7];
    for (int i = 0; i < 7; i++) {
        e[i] = J[0];
        for (int s = 0; s < 3; s++) {
            phi[i * 3 + s] = 3 * c[i][s];
            e[i] += J[1 + s] * phi[i * 3 + s];
        }
    }
    pk_fit_opts o = pk_fit_opts_default();
    pk_fit_result r;
    double loo[7];
    assert_int_equal(pk_fit_couplings(7, phi, e, NULL, &o, &r, NULL, loo, NULL, NULL), PK_OK);
    assert_int_equal(r.rank, 4);
    for (int j = 0; j < 4; j++)
        assert_close(r.coef[j], J[j], 0, 1e-14);
    assert_close(r.rms_residual, 0, 0, 1e-15);
    assert_close(r.loo_rms, 0, 0, 1e-14);
    assert_true(r.condition > 1 && isfinite(r.condition));
    assert_int_equal(r.n_outliers, 0);
}

/* Noisy data: the standard errors describe the scatter of the estimates (checked over repeated
 * fits: the spread of J1 over 400 noisy fits agrees with the mean reported error to 15%), and
 * one gross outlier is flagged. */
static void test_errors_and_outliers(void **state)
{
    (void)state;
    uint64_t seed = 42;
    const size_t n = 40;
    double phi[40 * 2], e[40];
    double sum = 0, sum2 = 0, se = 0;
    const int reps = 400;
    pk_fit_opts o = pk_fit_opts_default();
    o.n_shells = 2;
    for (int rep = 0; rep < reps; rep++) {
        for (size_t i = 0; i < n; i++) {
            phi[2 * i] = 3 * tu_rand(&seed);
            phi[2 * i + 1] = 3 * tu_rand(&seed);
            /* uniform noise of half-width 1e-3: standard deviation 1e-3/sqrt(3) */
            e[i] = 1.0 + 0.02 * phi[2 * i] - 0.005 * phi[2 * i + 1] + 1e-3 * tu_rand(&seed);
        }
        pk_fit_result r;
        assert_int_equal(pk_fit_couplings(n, phi, e, NULL, &o, &r, NULL, NULL, NULL, NULL), PK_OK);
        sum += r.coef[1];
        sum2 += r.coef[1] * r.coef[1];
        se += r.stderr_[1];
    }
    double mean = sum / reps, sd = sqrt(sum2 / reps - mean * mean);
    assert_close(mean, 0.02, 0, 3 * sd / sqrt(reps) + 1e-12);
    assert_close(se / reps, sd, 0.15, 0);
    e[7] += 0.05;
    pk_fit_result r;
    int out[40];
    assert_int_equal(pk_fit_couplings(n, phi, e, NULL, &o, &r, NULL, NULL, out, NULL), PK_OK);
    assert_int_equal(r.n_outliers, 1);
    assert_true(out[7]);
}

static void test_degenerate_and_bad(void **state)
{
    (void)state;
    /* J2 column identical to J1: rank 2 of 3, no standard errors, no LOO */
    double phi[4 * 2] = {1, 1, -1, -1, 0.5, 0.5, 2, 2}, e[4] = {1, 2, 3, 4};
    pk_fit_opts o = pk_fit_opts_default();
    o.n_shells = 2;
    pk_fit_result r;
    assert_int_equal(pk_fit_couplings(4, phi, e, NULL, &o, &r, NULL, NULL, NULL, NULL), PK_OK);
    assert_int_equal(r.rank, 2);
    assert_true(isnan(r.stderr_[1]));
    assert_true(isinf(r.condition));
    pk_err err;
    e[2] = NAN;
    assert_int_equal(pk_fit_couplings(4, phi, e, NULL, &o, &r, NULL, NULL, NULL, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "not finite"));
    e[2] = 3;
    double w[4] = {1, 1, 0, 1};
    assert_int_equal(pk_fit_couplings(4, phi, e, w, &o, &r, NULL, NULL, NULL, &err), PK_EINVAL);
    o.n_shells = 0;
    assert_int_equal(pk_fit_couplings(4, phi, e, NULL, &o, &r, NULL, NULL, NULL, &err), PK_EINVAL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_exact_recovery),
        cmocka_unit_test(test_errors_and_outliers),
        cmocka_unit_test(test_degenerate_and_bad),
    };
    return cmocka_run_group_tests_name("fit", tests, NULL, NULL);
}
