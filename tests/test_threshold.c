/* Tests of the buckling thresholds (threshold.h): the linear-stability gamma_c against a dense
 * generalised eigenproblem (LAPACKE) on both lattices, against the paper's energy criterion
 * (buckled and flat energies equal below gamma_c, buckled lower above), the mean-field growth of
 * the height as sqrt(gamma/gamma_c - 1), the pattern threshold of a single impurity, the 1/R fit,
 * and the CLI. */
#include <lapacke.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pucker/hessian.h"
#include "pucker/threshold.h"
#include "stability/pencil_internal.h"
#include "testutil.h"

static pk_model *single(pk_lattice_kind kind, long R, double eps)
{
    pk_cell cell = kind == PK_LATTICE_TRI ? pk_cell_hex(R) : pk_cell_square(R);
    pk_impurities imp = {PK_IMP_SINGLE, 0, 0, 0, NULL};
    return tu_model(kind, cell, imp, eps, 1.0, 0.01);
}

/* Dense z-z block of the Hessian of model m (with kappa_tilde kt) at flat state x, node 0 fixed. */
static double *dense_zz(const pk_model *m, double kt, const double *x)
{
    pk_params p = pk_model_params(m);
    p.kappa_tilde = kt;
    pk_err err = {0, ""};
    pk_model *mk = pk_model_with_params(m, &p, &err);
    assert_non_null(mk);
    pk_hessian *h = pk_hessian_create(mk, &err);
    assert_non_null(h);
    pk_hessian_opts o = pk_hessian_opts_default();
    assert_int_equal(pk_hessian_assemble(h, x, &o, &err), PK_OK);
    size_t n = pk_model_n_dof(mk), nn = pk_model_n_nodes(mk), r = nn - 1;
    double *H = malloc(n * n * sizeof *H), *Z = malloc(r * r * sizeof *Z);
    assert_non_null(H);
    assert_non_null(Z);
    assert_int_equal(pk_hessian_to_dense(h, H, &err), PK_OK);
    for (size_t i = 1; i < nn; i++)
        for (size_t j = 1; j < nn; j++)
            Z[(i - 1) * r + (j - 1)] = H[(3 * i + 2) * n + 3 * j + 2];
    /* the flat state decouples z from the in-plane variables */
    for (size_t i = 0; i < nn; i++)
        for (size_t j = 0; j < n; j++)
            if (j % 3 != 2 || j >= 3 * nn)
                assert_close(H[(3 * i + 2) * n + j], 0.0, 0.0, 1e-13);
    free(H);
    pk_hessian_destroy(h);
    pk_model_destroy(mk);
    return Z;
}

/* -- linear stability against a dense generalised eigenproblem -- */

static void test_linear_vs_dense(void **state)
{
    (void)state;
    const pk_lattice_kind kinds[] = {PK_LATTICE_TRI, PK_LATTICE_SQUARE};
    const long radii[] = {5, 4};
    for (int c = 0; c < 2; c++) {
        pk_model *m = single(kinds[c], radii[c], 0.1);
        size_t nn = pk_model_n_nodes(m), r = nn - 1;
        double *x = malloc(pk_model_n_dof(m) * sizeof *x), *mode = malloc(nn * sizeof *mode);
        assert_non_null(x);
        assert_non_null(mode);
        pk_threshold_opts o = pk_threshold_opts_default();
        pk_threshold_result res;
        signed char sg[1];
        pk_err err = {0, ""};
        assert_int_equal(pk_threshold_linear(m, &o, &res, x, mode, sg, &err), PK_OK);
        assert_true(res.has_threshold);
        assert_true(res.flat_max_grad <= 1e-12);
        assert_true(res.kt_hi / res.kt_lo - 1.0 <= o.rtol * (1.0 + 1e-12));
        assert_true(res.gamma_hi / res.gamma_lo - 1.0 < 1e-6); /* the spec's 1e-6 relative */
        assert_int_equal(sg[0], 1);
        /* S = H_zz(kt = 0), B = H_zz(kt = 1) - S; kt_c is the largest eigenvalue of -S v = kt B v
         */
        double *S = dense_zz(m, 0.0, x), *B = dense_zz(m, 1.0, x);
        for (size_t i = 0; i < r * r; i++) {
            B[i] -= S[i];
            S[i] = -S[i];
        }
        double *w = malloc(r * sizeof *w);
        assert_non_null(w);
        assert_int_equal(LAPACKE_dsygv(LAPACK_ROW_MAJOR, 1, 'N', 'U', (lapack_int)r, S,
                                       (lapack_int)r, B, (lapack_int)r, w),
                         0);
        /* the bisection bracket is 1e-8 wide; LAPACK is good to ~1e-13 here */
        assert_close(res.kappa_tilde_c, w[r - 1], 2e-8, 0.0);
        assert_true(res.kt_lo <= w[r - 1] * (1.0 + 1e-12) && w[r - 1] <= res.kt_hi * (1.0 + 1e-12));
        /* the pencil's proofs on either side of the bracket */
        pk_hessian_zz *zz = pk_hessian_zz_create(m, x, 0, &err);
        assert_non_null(zz);
        int pd = -1;
        assert_int_equal(pk_hessian_zz_is_posdef(zz, res.kt_hi, &pd, &err), PK_OK);
        assert_int_equal(pd, 1);
        assert_int_equal(pk_hessian_zz_is_posdef(zz, res.kt_lo, &pd, &err), PK_OK);
        assert_int_equal(pd, 0);
        /* the mode: unit, mean zero, peaked at the impurity */
        double sum = 0.0, nrm = 0.0, zmax = 0.0;
        for (size_t i = 0; i < nn; i++) {
            sum += mode[i];
            nrm += mode[i] * mode[i];
            zmax = fmax(zmax, fabs(mode[i]));
        }
        assert_close(sum, 0.0, 0.0, 1e-12);
        assert_close(nrm, 1.0, 1e-12, 0.0);
        assert_close(fabs(mode[pk_model_impurity_node(m, 0)]), zmax, 1e-12, 0.0);
        assert_true(res.mode_eigenvalue >= 0.0 && res.mode_eigenvalue < 1e-8);
        assert_int_equal(res.mode_multiplicity, 1); /* one impurity: a single unstable mode */
        pk_hessian_zz_destroy(zz);
        free(w);
        free(S);
        free(B);
        free(x);
        free(mode);
        pk_model_destroy(m);
    }
}

/* -- the energy criterion and the mean-field exponent (single impurity, R = 10, eps = 0.1) -- */

/* Relax at gamma from the impurity raised by 0.1: FIRE to 1e-7, then Newton to 1e-12. Returns the
 * energy; *height receives the impurity's z minus the mean z of all nodes. */
static double relax_at(const pk_model *m, double gamma, double *height)
{
    pk_params p = pk_model_params(m);
    p.kappa_tilde = pk_kappa_tilde_for_gamma(PK_LATTICE_TRI, p.eps, p.k, gamma, PK_OMEGA0_LINEAR);
    pk_err err = {0, ""};
    pk_model *mg = pk_model_with_params(m, &p, &err);
    assert_non_null(mg);
    size_t n = pk_model_n_dof(mg), nn = pk_model_n_nodes(mg);
    double *x = malloc(n * sizeof *x);
    assert_non_null(x);
    pk_model_reference_state(mg, x);
    signed char up[1] = {1};
    pk_spins_apply(mg, up, 0.1, x);
    pk_relax_opts ro = pk_relax_opts_default();
    ro.grad_tol = 1e-7;
    pk_relax_result rr;
    assert_int_equal(pk_relax(mg, x, &ro, &rr, &err), PK_OK);
    pk_hessian *h = pk_hessian_create(mg, &err);
    assert_non_null(h);
    pk_newton_opts no = pk_newton_opts_default();
    no.max_iter = 100;
    pk_newton_result nr;
    assert_int_equal(pk_hessian_newton(h, x, &no, &nr, &err), PK_OK);
    assert_true(nr.converged);
    double mean = 0.0;
    for (size_t i = 0; i < nn; i++)
        mean += x[3 * i + 2] / (double)nn;
    *height = x[3 * pk_model_impurity_node(mg, 0) + 2] - mean;
    double e = nr.energy;
    pk_hessian_destroy(h);
    free(x);
    pk_model_destroy(mg);
    return e;
}

static void test_energy_criterion_and_exponent(void **state)
{
    (void)state;
    pk_model *m = single(PK_LATTICE_TRI, 10, 0.1);
    pk_threshold_opts o = pk_threshold_opts_default();
    pk_threshold_result res;
    pk_err err = {0, ""};
    assert_int_equal(pk_threshold_linear(m, &o, &res, NULL, NULL, NULL, &err), PK_OK);
    double gc = res.gamma_c, e_flat = res.flat_energy, h;
    /* below: the relaxation returns to the flat state, at the same energy (to round-off) */
    const double below[] = {1e-2, 1e-3};
    for (int i = 0; i < 2; i++) {
        double e = relax_at(m, gc * (1.0 - below[i]), &h);
        assert_close(e, e_flat, 1e-13, 0.0);
        assert_true(fabs(h) < 1e-8);
    }
    /* above: buckled and lower; E - E_flat ~ -(gamma - gamma_c)^2, here ~1e-8 at 1e-3 */
    const double above[] = {1e-3, 2e-3, 4e-3, 8e-3};
    double lx[4], ly[4];
    for (int i = 0; i < 4; i++) {
        double e = relax_at(m, gc * (1.0 + above[i]), &h);
        assert_true(e < e_flat - 1e-10);
        assert_true(h > 0.01);
        lx[i] = log(above[i]);
        ly[i] = log(h);
    }
    /* fitted exponent of h ~ (gamma/gamma_c - 1)^beta: mean field beta = 1/2 */
    double mx = 0.0, my = 0.0, sxx = 0.0, sxy = 0.0;
    for (int i = 0; i < 4; i++)
        mx += lx[i] / 4.0, my += ly[i] / 4.0;
    for (int i = 0; i < 4; i++) {
        sxx += (lx[i] - mx) * (lx[i] - mx);
        sxy += (lx[i] - mx) * (ly[i] - my);
    }
    assert_close(sxy / sxx, 0.5, 0.0, 0.05);
    pk_model_destroy(m);
}

/* -- pattern threshold: for one impurity it is the flat state's threshold -- */

static void test_pattern_single(void **state)
{
    (void)state;
    pk_model *m = single(PK_LATTICE_SQUARE, 5, 0.1);
    signed char up[1] = {1};
    pk_pattern_threshold_opts o = pk_pattern_threshold_opts_default();
    o.rtol = 1e-3;
    pk_pattern_threshold_result res;
    pk_err err = {0, ""};
    assert_int_equal(pk_threshold_pattern(m, up, &o, &res, &err), PK_OK);
    assert_true(res.found);
    assert_true(res.gamma_hi / res.gamma_lo - 1.0 <= 1e-3);
    /* the bracket holds the linear threshold (up to the 1e-3 bisection width) */
    assert_true(res.gamma_lo <= res.gamma_linear * (1.0 + 1e-3));
    assert_true(res.gamma_hi >= res.gamma_linear * (1.0 - 1e-3));
    assert_true(res.rms_hi > o.rms_floor);
    assert_true(res.is_minimum_hi);
    /* a bad option names itself */
    o.rms_floor = -1.0;
    assert_int_equal(pk_threshold_pattern(m, up, &o, &res, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "floor"));
    pk_model_destroy(m);
}

/* -- the 1/R fit and the scan -- */

static void test_fit_and_scan(void **state)
{
    (void)state;
    const double R[] = {5, 10, 20, 40};
    double y[4];
    for (int i = 0; i < 4; i++)
        y[i] = 13.3 + 11.0 / R[i];
    pk_inverse_R_fit fit;
    pk_err err = {0, ""};
    assert_int_equal(pk_threshold_fit_inverse_R(R, y, 4, &fit, &err), PK_OK);
    assert_close(fit.gamma_inf, 13.3, 1e-13, 0.0);
    assert_close(fit.slope, 11.0, 1e-12, 0.0);
    assert_close(fit.gamma_inf_err, 0.0, 0.0, 1e-12);
    y[1] += 0.01; /* one perturbed point gives a finite error bar */
    assert_int_equal(pk_threshold_fit_inverse_R(R, y, 4, &fit, &err), PK_OK);
    assert_true(fit.gamma_inf_err > 1e-4);
    assert_int_equal(pk_threshold_fit_inverse_R(R, y, 1, &fit, &err), PK_EINVAL);
    /* the scan is the linear threshold of each single-impurity domain */
    const long Rs[] = {4, 6};
    pk_params p = {0.05, 1.0, 0.0};
    pk_threshold_opts o = pk_threshold_opts_default();
    pk_threshold_result res[2], one;
    assert_int_equal(pk_threshold_scan_R(PK_LATTICE_TRI, &p, Rs, 2, &o, res, &err), PK_OK);
    pk_model *m = single(PK_LATTICE_TRI, 6, 0.05);
    assert_int_equal(pk_threshold_linear(m, &o, &one, NULL, NULL, NULL, &err), PK_OK);
    assert_close(res[1].gamma_c, one.gamma_c, 1e-12, 0.0);
    /* smaller domains buckle later (the 1/R correction is positive) */
    assert_true(res[0].gamma_c > res[1].gamma_c);
    pk_model_destroy(m);
}

/* -- the CLI -- */

static void test_cli(void **state)
{
    (void)state;
    char out[16384];
    int st = tu_run_cli("threshold --hex 6 --eps 0.1 --json --quiet", out, sizeof out);
    assert_int_equal(st, 0);
    const char *keys[] = {"\"gamma_c\":", "\"kappa_tilde_c\":", "\"omega0_convention\":\"linear\"",
                          "\"mode_signs\":\"+\"", "\"R\":6"};
    for (size_t i = 0; i < sizeof keys / sizeof keys[0]; i++)
        if (!strstr(out, keys[i]))
            fail_msg("missing %s in %s", keys[i], out);
    st = tu_run_cli("threshold --lattice square --eps 0.05 --scan-R 4:6 --step 2 --json --quiet",
                    out, sizeof out);
    assert_int_equal(st, 0);
    assert_non_null(strstr(out, "\"gamma_inf\":"));
    assert_non_null(strstr(out, "\"points\":[{\"R\":4"));
    assert_int_equal(tu_run_cli("threshold --scan-R 6", out, sizeof out), 2);
    assert_non_null(strstr(out, "pucker threshold: error: --scan-R"));
    assert_int_equal(tu_run_cli("threshold --scan-R 4:6 --hex 5", out, sizeof out), 2);
    assert_int_equal(tu_run_cli("threshold --rtol 2", out, sizeof out), 2);
    assert_int_equal(tu_run_cli("threshold --help", out, sizeof out), 0);
    assert_non_null(strstr(out, "usage: pucker threshold"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_linear_vs_dense),
        cmocka_unit_test(test_energy_criterion_and_exponent),
        cmocka_unit_test(test_pattern_single),
        cmocka_unit_test(test_fit_and_scan),
        cmocka_unit_test(test_cli),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
