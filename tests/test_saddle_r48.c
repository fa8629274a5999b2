/* The descent from a saddle to the two minima it joins (pk_saddle_run, saddle.c's descend):
 * both minima converged to max |grad| <= 1e-10 and proved, the one that is the start recognised
 * as it (docs/landscape.md, "The descents to the two minima"). Tension-free R = 48 showed the
 * defect (FIRE, then Newton, stopped at max |grad| 1.8e-6 and 5.0e-6 on a soft strain-node mode);
 * the smallest case found that shows it is the striped (4,4) array on R = 16, whose flipped
 * minimum Newton left at 5.2e-6. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "pucker/landscape.h"
#include "testutil.h"

/* The (4,4) triangular array at gamma = 40, eps = 0.1, k = 1 (the landscape tables' model). */
static pk_model *array44(pk_cell cell)
{
    pk_impurities imp = {PK_IMP_ARRAY, 4, 4, 0, NULL};
    double kt = pk_kappa_tilde_for_gamma(PK_LATTICE_TRI, 0.1, 1.0, 40.0, PK_OMEGA0_LINEAR);
    return tu_model(PK_LATTICE_TRI, cell, imp, 0.1, 1.0, kt);
}

/* A minimum of pattern `pattern` as the CLI's endpoints get it and independently of the descent:
 * from the reference state with the impurities at +-0.1, FIRE to 1e-9 (pk_relax's default), then
 * pk_hessian_newton (the stability module's Newton, not the landscape's lsc_refine). Fails the
 * test unless both converge. Returns the state (caller frees) and its energy in *e. */
static double *endpoint(const pk_model *m, const char *pattern, double *e)
{
    pk_err err = {0, ""};
    size_t n = pk_model_n_dof(m), ni = pk_model_n_impurities(m);
    double *x = malloc(n * sizeof *x);
    signed char *sp = malloc(ni + 1);
    assert_non_null(x);
    assert_non_null(sp);
    if (pk_spins_parse(m, pattern, sp, &err) != PK_OK)
        fail_msg("pattern %s: %s", pattern, err.msg);
    pk_model_reference_state(m, x);
    pk_spins_apply(m, sp, 0.1, x);
    pk_relax_opts ro = pk_relax_opts_default();
    pk_relax_result rr;
    assert_int_equal(pk_relax(m, x, &ro, &rr, &err), PK_OK);
    assert_true(rr.converged);
    pk_hessian *h = pk_hessian_create(m, &err);
    assert_non_null(h);
    pk_newton_opts no = pk_newton_opts_default();
    pk_newton_result nr;
    assert_int_equal(pk_hessian_newton(h, x, &no, &nr, &err), PK_OK);
    assert_true(nr.converged);
    pk_hessian_destroy(h);
    free(sp);
    *e = nr.energy;
    return x;
}

static void assert_proved_minimum(const pk_point_info *p, int converged, const char *what)
{
    if (!converged)
        fail_msg("%s: not converged (max |grad| %.3g, index %ld, n_zero %ld)", what, p->max_grad,
                 p->index, p->n_zero);
    assert_true(p->max_grad <= 1e-10); /* issue 13's proof tolerance */
    assert_int_equal(p->index, 0);
    assert_true(p->index_exact);
    assert_int_equal(p->n_zero, 0);
}

/* pk_saddle_run with options o from the start x0 flipping impurity 0, which must end on a proved
 * saddle; the plus minimum is the start and the minus minimum has energy e_other (both to 1e-12
 * relative: minima converged to max |grad| 1e-10 differ in energy by ~g^2 / lambda_min, with
 * lambda_min ~5e-5 here 2e-16 absolute, ~1e-15 relative; the unconverged minus minimum of the
 * old descent was 3.4e-7 relative above its minimum at R = 16). */
static void check_descent(const pk_model *m, const double *x0, double e0, double e_other,
                          const pk_saddle_opts *o, const char *what)
{
    pk_err err = {0, ""};
    pk_saddle *s = pk_saddle_create(m, o, &err);
    if (!s)
        fail_msg("%s: pk_saddle_create: %s", what, err.msg);
    size_t flip = 0;
    pk_saddle_result r;
    if (pk_saddle_run(s, x0, &flip, 1, &r, &err) != PK_OK)
        fail_msg("%s: pk_saddle_run: %s", what, err.msg);
    assert_int_equal(r.status, PK_LANDSCAPE_SADDLE);
    assert_int_equal(r.saddle.index, 1);
    assert_true(r.saddle.index_exact);
    assert_proved_minimum(&r.minus, r.minus_converged, "minus minimum");
    assert_proved_minimum(&r.plus, r.plus_converged, "plus minimum");
    /* the start recognised (same point to same_tol 1e-4 a0) on exactly one side */
    assert_true(r.plus_is_start);
    assert_false(r.minus_is_start);
    assert_close(r.plus.energy, e0, 1e-12, 0.0);
    assert_close(r.minus.energy, e_other, 1e-12, 0.0);
    assert_close(r.energy_from, e0, 1e-12, 0.0);
    assert_close(r.energy_to, e_other, 1e-12, 0.0);
    assert_close(r.barrier_backward, r.saddle.energy - e_other, 1e-12, 0.0);
    pk_saddle_destroy(s);
}

/* -- the defect itself at R = 16, tension-free: the striped state's flip of impurity 0 descends
 *    on one side into the state with impurities 0 and 1 down (the pattern of the flipped
 *    impurity, then striped). FIRE to relax_tol 1e-6, then 50 Newton steps, left it at max |grad|
 *    5.2e-6 (each step backtracked to a few per cent of Newton's along the soft strain-node
 *    mode); the descent now finishes with preconditioned L-BFGS and converges it. Its energy is
 *    that of the same pattern relaxed from scratch (endpoint()). -- */
static void test_r16_striped_descent(void **state)
{
    (void)state;
    pk_model *m = array44(pk_cell_hex(16));
    double e0, e1;
    double *x0 = endpoint(m, "striped", &e0);
    double *x1 = endpoint(m, "--+-+-+-+-+-+-+-", &e1);
    pk_saddle_opts o = pk_saddle_opts_default();
    check_descent(m, x0, e0, e1, &o, "R = 16 striped");
    free(x1);
    free(x0);
    pk_model_destroy(m);
}

/* -- the other way Newton fails in a descent: handed over far from the minimum (relax_tol 1e-2,
 *    so FIRE stops at once: the descent's start has max |grad| ~9e-3), Newton goes to the nearest
 *    stationary point, which is the saddle (index 1). The fallback starts from FIRE's end, not
 *    from the saddle, and reaches both minima: those of the default descent, which converges by
 *    FIRE and Newton alone. The zigzag on its own 4-impurity cell (fast). -- */
static void test_zigzag_cell_handover_far(void **state)
{
    (void)state;
    pk_cell cell = {8, 8, -12, 12};
    pk_model *m = array44(cell);
    double e0, e1;
    double *x0 = endpoint(m, "zigzag", &e0);
    double *x1 = endpoint(m, "-+--", &e1); /* the flip's other minimum (docs/landscape.md) */
    pk_saddle_opts o = pk_saddle_opts_default();
    check_descent(m, x0, e0, e1, &o, "zigzag cell, default descent");
    o.relax_tol = 1e-2;
    check_descent(m, x0, e0, e1, &o, "zigzag cell, relax_tol 1e-2");
    free(x1);
    free(x0);
    pk_model_destroy(m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_zigzag_cell_handover_far),
        cmocka_unit_test(test_r16_striped_descent),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
