/* Relaxation: the flat area change Delta A = Omega0 (paper Figs. extarea, 2dsq), the prismatic
 * limit, FIRE against L-BFGS on buckled states, and the relaxers' stop reasons. */
#include "testutil.h"

#include <stdlib.h>
#include <string.h>

typedef struct {
    pk_relax_result res;
    pk_observables obs;
    double heights[64];
} relaxed;

/* Relax model m from pattern (NULL = flat start) with method and tolerance; fail on error. */
static double *relax_model(const pk_model *m, const char *pattern, pk_method method, int flat,
                           double tol, relaxed *out)
{
    size_t n = pk_model_n_dof(m), ni = pk_model_n_impurities(m);
    assert_true(ni <= 64);
    double *x = malloc(n * sizeof *x);
    pk_model_reference_state(m, x);
    if (pattern) {
        signed char s[64];
        pk_err err;
        if (pk_spins_parse(m, pattern, s, &err) != PK_OK)
            fail_msg("pattern: %s", err.msg);
        pk_spins_apply(m, s, 0.1, x);
    }
    pk_relax_opts o = pk_relax_opts_default();
    o.method = method;
    o.flat = flat;
    o.grad_tol = tol;
    pk_err err;
    if (pk_relax(m, x, &o, &out->res, &err) != PK_OK)
        fail_msg("pk_relax: %s", err.msg);
    pk_ws_cells *ws = pk_ws_cells_create(m, &err);
    assert_non_null(ws);
    assert_int_equal(pk_observe(m, ws, x, &out->obs, out->heights, NULL, NULL, &err), PK_OK);
    pk_ws_cells_destroy(ws);
    return x;
}

/* Delta A of a flat single impurity, R = 30: slope 2 sqrt3 = 3.464 (tri) and 4 (square) within
 * 1% at eps = 0.01 (the paper's Eq. (omega0) neglects O(eps^2): 0.17% at this eps), and
 * independent of k (1e-6 relative: both relaxed to gradient 1e-10, area error ~ 1e-9). */
static void test_delta_area(void **state)
{
    (void)state;
    struct {
        pk_lattice_kind kind;
        pk_cell cell;
        double slope;
    } cases[] = {{PK_LATTICE_TRI, pk_cell_hex(30), 2 * sqrt(3.0)},
                 {PK_LATTICE_SQUARE, pk_cell_square(30), 4.0}};
    const double eps = 0.01;
    for (int c = 0; c < 2; c++) {
        double da[2];
        double ks[2] = {1.0, 5.0};
        for (int i = 0; i < 2; i++) {
            pk_model *m = tu_model(cases[c].kind, cases[c].cell,
                                   (pk_impurities){PK_IMP_SINGLE, 0, 0, 0, NULL}, eps, ks[i], 0.1);
            relaxed r;
            double *x = relax_model(m, NULL, PK_METHOD_FIRE, 1, 1e-10, &r);
            assert_true(r.res.converged);
            /* flat mode: every z stays exactly 0 */
            for (size_t n = 0; n < pk_model_n_nodes(m); n++)
                assert_true(x[3 * n + 2] == 0.0);
            da[i] = r.obs.delta_area;
            free(x);
            pk_model_destroy(m);
        }
        assert_close(da[0] / eps, cases[c].slope, 0.01, 0);
        assert_close(da[1], da[0], 1e-6, 0);
    }
}

/* kt = 0: the prismatic state (impurity raised by sqrt(2eps + eps^2), everything else flat) has
 * zero energy and zero gradient, on both hosts. */
static void test_prismatic_state(void **state)
{
    (void)state;
    pk_lattice_kind kinds[2] = {PK_LATTICE_TRI, PK_LATTICE_SQUARE};
    pk_cell cells[2] = {pk_cell_hex(6), pk_cell_square(5)};
    for (int l = 0; l < 2; l++) {
        pk_model *m = tu_model(kinds[l], cells[l], (pk_impurities){PK_IMP_SINGLE, 0, 0, 0, NULL},
                               0.1, 1.0, 0.0);
        size_t n = pk_model_n_dof(m);
        double *x = malloc(n * sizeof *x), *g = malloc(n * sizeof *g);
        pk_model_reference_state(m, x);
        x[3 * pk_model_impurity_node(m, 0) + 2] = pk_prismatic_height(0.1);
        pk_evaluator *ev = pk_evaluator_create(m, NULL);
        assert_close(pk_energy_eval(ev, x, g, NULL), 0.0, 0, 1e-28);
        /* round-off only: sqrt(1 + h^2) = 1 + eps to 1e-16 per bond; the strain components sum
         * that over ~300 bonds times positions up to ~10 a0 */
        for (size_t i = 0; i < n; i++)
            assert_close(g[i], 0.0, 0, i < n - 3 ? 1e-14 : 1e-12);
        pk_evaluator_destroy(ev);
        free(x);
        free(g);
        pk_model_destroy(m);
    }
}

/* Approach to the prismatic limit (paper Fig. collapse): for gamma = 100, 1000, 10000 the height
 * rescaled by the prismatic height decreases toward 1 (stays above it), and E_stretch/E -> 0. */
static void test_prismatic_limit(void **state)
{
    (void)state;
    double gammas[3] = {100, 1000, 10000}, h_prev = INFINITY, f_prev = INFINITY;
    for (int i = 0; i < 3; i++) {
        double kt = pk_kappa_tilde_for_gamma(PK_LATTICE_TRI, 0.1, 1.0, gammas[i], PK_OMEGA0_LINEAR);
        pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(10),
                               (pk_impurities){PK_IMP_SINGLE, 0, 0, 0, NULL}, 0.1, 1.0, kt);
        relaxed r;
        double *x = relax_model(m, "up", PK_METHOD_FIRE, 0, 1e-9, &r);
        assert_true(r.res.converged);
        double h = r.heights[0] / r.obs.prismatic_height;
        double f = r.res.parts.stretch / r.res.energy;
        assert_true(h > 1.0 && h < h_prev);
        assert_true(f < f_prev);
        h_prev = h;
        f_prev = f;
        free(x);
        pk_model_destroy(m);
    }
    assert_true(h_prev < 1.2);  /* measured 1.106 at gamma = 10^4 */
    assert_true(f_prev < 0.05); /* measured 0.018 */
}

/* FIRE and L-BFGS reach the same minimum: energy to 1e-10 relative and heights to 1e-6 a0
 * (both stop at max gradient 1e-10; the softest mode's curvature ~1e-4 then bounds the position
 * error by ~1e-6), for a buckled single impurity at gamma = 30 and arrays started with mixed
 * signs on both hosts. */
static void test_fire_vs_lbfgs(void **state)
{
    (void)state;
    struct {
        const char *name;
        pk_lattice_kind kind;
        pk_cell cell;
        pk_impurities imp;
        double gamma;
        const char *pattern;
    } cases[] = {
        {"single, gamma 30",
         PK_LATTICE_TRI,
         pk_cell_hex(12),
         {PK_IMP_SINGLE, 0, 0, 0, NULL},
         30,
         "up"},
        {"(4,4) array, mixed",
         PK_LATTICE_TRI,
         pk_cell_hex(8),
         {PK_IMP_ARRAY, 4, 4, 0, NULL},
         40,
         "+-+-"},
        {"(3,3) array, mixed",
         PK_LATTICE_TRI,
         pk_cell_hex(9),
         {PK_IMP_ARRAY, 3, 3, 0, NULL},
         50,
         "+-++--+-+"},
        {"square (0,4), mixed",
         PK_LATTICE_SQUARE,
         pk_cell_square(4),
         {PK_IMP_ARRAY, 0, 4, 0, NULL},
         40,
         "+--+"},
    };
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        double kt =
            pk_kappa_tilde_for_gamma(cases[c].kind, 0.1, 1.0, cases[c].gamma, PK_OMEGA0_LINEAR);
        pk_model *m = tu_model(cases[c].kind, cases[c].cell, cases[c].imp, 0.1, 1.0, kt);
        relaxed a, b;
        double *xa = relax_model(m, cases[c].pattern, PK_METHOD_FIRE, 0, 1e-10, &a);
        double *xb = relax_model(m, cases[c].pattern, PK_METHOD_LBFGS, 0, 1e-10, &b);
        if (!a.res.converged || !b.res.converged)
            fail_msg("%s: fire %s, lbfgs %s", cases[c].name, pk_stop_name(a.res.stop),
                     pk_stop_name(b.res.stop));
        assert_true(a.res.max_grad < 1e-10 && b.res.max_grad < 1e-10);
        assert_close(b.res.energy, a.res.energy, 1e-10, 0);
        assert_true(a.obs.rms_height > 0.1); /* buckled, not flat */
        for (size_t q = 0; q < pk_model_n_impurities(m); q++)
            assert_close(b.heights[q], a.heights[q], 0, 1e-6);
        free(xa);
        free(xb);
        pk_model_destroy(m);
    }
}

/* Below threshold a buckled start returns exactly to flat (continuous transition, NOTES.md). */
static void test_below_threshold_flat(void **state)
{
    (void)state;
    double kt = pk_kappa_tilde_for_gamma(PK_LATTICE_TRI, 0.1, 1.0, 8.0, PK_OMEGA0_LINEAR);
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(10),
                           (pk_impurities){PK_IMP_SINGLE, 0, 0, 0, NULL}, 0.1, 1.0, kt);
    relaxed r, f;
    double *x = relax_model(m, "up", PK_METHOD_FIRE, 0, 1e-10, &r);
    double *y = relax_model(m, NULL, PK_METHOD_FIRE, 1, 1e-10, &f);
    assert_true(r.res.converged);
    assert_close(r.heights[0], 0.0, 0, 1e-6);
    assert_close(r.res.energy, f.res.energy, 1e-9, 0);
    free(x);
    free(y);
    pk_model_destroy(m);
}

/* A NaN coordinate stops the run with PK_STOP_NONFINITE (a result, not a crash); bad options are
 * rejected with PK_EINVAL; the evaluation budget is honoured. */
static void test_stop_reasons(void **state)
{
    (void)state;
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(5),
                           (pk_impurities){PK_IMP_SINGLE, 0, 0, 0, NULL}, 0.1, 1.0, 0.02);
    size_t n = pk_model_n_dof(m);
    double *x = malloc(n * sizeof *x);
    pk_relax_opts o = pk_relax_opts_default();
    pk_relax_result res;
    pk_err err;
    for (int meth = 0; meth < 2; meth++) {
        o.method = meth ? PK_METHOD_LBFGS : PK_METHOD_FIRE;
        pk_model_reference_state(m, x);
        x[5] = NAN;
        assert_int_equal(pk_relax(m, x, &o, &res, &err), PK_OK);
        assert_int_equal(res.stop, PK_STOP_NONFINITE);
        pk_model_reference_state(m, x);
        x[3 * pk_model_impurity_node(m, 0) + 2] = 0.1;
        o.max_evals = 10;
        assert_int_equal(pk_relax(m, x, &o, &res, &err), PK_OK);
        assert_int_equal(res.stop, PK_STOP_MAXEVAL);
        assert_true(res.evaluations <= 11); /* NLopt may evaluate once more after a stop */
        o.max_evals = 1000000;
    }
    o.grad_tol = -1;
    assert_int_equal(pk_relax(m, x, &o, &res, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "tolerance"));
    free(x);
    pk_model_destroy(m);
}

/* Splitting the evaluations over threads changes nothing: FIRE and L-BFGS return the same bits
 * with 1 and 3 threads per evaluation (a (4,4) array on R = 12, enough site rows for the
 * evaluation to be cut into chunks); 0 threads is rejected. */
static void test_threads_same_bits(void **state)
{
    (void)state;
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(12),
                           (pk_impurities){PK_IMP_ARRAY, 4, 4, 0, NULL}, 0.1, 1.0, 0.02);
    size_t n = pk_model_n_dof(m);
    double *x1 = malloc(n * sizeof *x1), *x3 = malloc(n * sizeof *x3);
    pk_relax_opts o = pk_relax_opts_default();
    pk_relax_result r1, r3;
    pk_err err;
    for (int meth = 0; meth < 2; meth++) {
        o.method = meth ? PK_METHOD_LBFGS : PK_METHOD_FIRE;
        pk_model_reference_state(m, x1);
        for (size_t q = 0; q < pk_model_n_impurities(m); q++)
            x1[3 * pk_model_impurity_node(m, q) + 2] = (q % 2) ? 0.1 : -0.1;
        memcpy(x3, x1, n * sizeof *x1);
        o.threads = 1;
        assert_int_equal(pk_relax(m, x1, &o, &r1, &err), PK_OK);
        o.threads = 3;
        assert_int_equal(pk_relax(m, x3, &o, &r3, &err), PK_OK);
        assert_true(r1.converged && r3.converged);
        assert_int_equal(r1.evaluations, r3.evaluations);
        assert_memory_equal(x1, x3, n * sizeof *x1);
        assert_true(r1.energy == r3.energy);
    }
    o.threads = 0;
    assert_int_equal(pk_relax(m, x1, &o, &r1, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "threads"));
    free(x1);
    free(x3);
    pk_model_destroy(m);
}

/* The hex-6 single impurity at kt = 0.015 from a 0.1 height (pucker relax --hex 6 --kappa-tilde
 * 0.015), relaxed by L-BFGS at tolerances near 1e-12, buckled and flat: every run converges with
 * max |grad| below the tolerance and reaches the energy FIRE reaches at 1e-12. (Before the
 * objective scaling of run_lbfgs was made exact, the first steepest-descent step at tol 1e-12 was
 * 1e6 times too long and every run ended "non-finite after 12 evaluations".) The energies agree to
 * 1e-12 relative: at max |grad| 1e-12 both states are within ~1e-12 of the minimum in coordinates
 * (curvatures ~ kt), so their energies differ by ~1e-24 plus the sums' round-off (~1e-16 E). */
static void test_lbfgs_tight_tolerance(void **state)
{
    (void)state;
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(6),
                           (pk_impurities){PK_IMP_SINGLE, 0, 0, 0, NULL}, 0.1, 1.0, 0.015);
    size_t n = pk_model_n_dof(m);
    double *x = malloc(n * sizeof *x);
    const double tols[] = {1e-12, 2e-12, 5e-13};
    for (int flat = 0; flat < 2; flat++) {
        pk_relax_opts o = pk_relax_opts_default();
        o.flat = flat;
        o.grad_tol = 1e-12;
        pk_relax_result ref, res;
        pk_err err;
        pk_model_reference_state(m, x);
        x[3 * pk_model_impurity_node(m, 0) + 2] = 0.1;
        assert_int_equal(pk_relax(m, x, &o, &ref, &err), PK_OK);
        assert_true(ref.converged);
        o.method = PK_METHOD_LBFGS;
        for (size_t t = 0; t < sizeof tols / sizeof tols[0]; t++) {
            o.grad_tol = tols[t];
            pk_model_reference_state(m, x);
            x[3 * pk_model_impurity_node(m, 0) + 2] = 0.1;
            assert_int_equal(pk_relax(m, x, &o, &res, &err), PK_OK);
            if (!res.converged || !(res.max_grad < tols[t]))
                fail_msg("flat %d tol %g: %s after %ld evaluations, max |grad| %g", flat, tols[t],
                         pk_stop_name(res.stop), res.evaluations, res.max_grad);
            assert_close(res.energy, ref.energy, 1e-12, 0);
            /* iterations are accepted points: at least one, at most one per evaluation */
            assert_true(res.iterations >= 1 && res.iterations <= res.evaluations);
        }
    }
    free(x);
    pk_model_destroy(m);
}

/* One relaxer created once and run on several states gives the same bits as a fresh pk_relax on
 * each (FIRE and L-BFGS; buckled patterns and a flat start): each run starts from nothing that
 * the previous run left behind. */
static void test_relaxer_reuse(void **state)
{
    (void)state;
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(8),
                           (pk_impurities){PK_IMP_ARRAY, 4, 4, 0, NULL}, 0.1, 1.0, 0.02);
    size_t n = pk_model_n_dof(m), ni = pk_model_n_impurities(m);
    double *xa = malloc(n * sizeof *xa), *xb = malloc(n * sizeof *xb);
    for (int meth = 0; meth < 2; meth++) {
        pk_relax_opts o = pk_relax_opts_default();
        o.method = meth ? PK_METHOD_LBFGS : PK_METHOD_FIRE;
        pk_err err;
        pk_relaxer *r = pk_relaxer_create(m, &o, &err);
        assert_non_null(r);
        for (int k = 0; k < 4; k++) {
            pk_model_reference_state(m, xa);
            for (size_t q = 0; q < ni; q++)
                xa[3 * pk_model_impurity_node(m, q) + 2] =
                    k == 3 ? 0.0 : ((q + k) % 3 ? 0.1 : -0.1);
            memcpy(xb, xa, n * sizeof *xa);
            pk_relax_result ra, rb;
            assert_int_equal(pk_relaxer_run(r, xa, &ra, &err), PK_OK);
            assert_int_equal(pk_relax(m, xb, &o, &rb, &err), PK_OK);
            assert_memory_equal(xa, xb, n * sizeof *xa);
            assert_int_equal(ra.stop, rb.stop);
            assert_int_equal(ra.evaluations, rb.evaluations);
            assert_int_equal(ra.iterations, rb.iterations);
            assert_memory_equal(&ra.energy, &rb.energy, sizeof ra.energy);
            assert_memory_equal(&ra.parts, &rb.parts, sizeof ra.parts);
            assert_memory_equal(&ra.max_grad, &rb.max_grad, sizeof ra.max_grad);
            assert_true(ra.converged);
            if (meth == 0)
                assert_int_equal(ra.iterations, ra.evaluations - 1); /* one evaluation per step */
        }
        pk_relaxer_destroy(r);
    }
    pk_relax_opts bad = pk_relax_opts_default();
    bad.lbfgs_storage = 0;
    pk_err err;
    assert_null(pk_relaxer_create(m, &bad, &err));
    assert_int_equal(err.code, PK_EINVAL);
    pk_relaxer_destroy(NULL);
    free(xa);
    free(xb);
    pk_model_destroy(m);
}

/* Every stop reason has its own name (one table), the first four keep their numbers (stored in
 * catalogs), and values outside the enum are "unknown". */
static void test_stop_names(void **state)
{
    (void)state;
    assert_int_equal(PK_STOP_CONVERGED, 0);
    assert_int_equal(PK_STOP_MAXEVAL, 1);
    assert_int_equal(PK_STOP_STALLED, 2);
    assert_int_equal(PK_STOP_NONFINITE, 3);
    for (int i = 0; i < PK_STOP_N_REASONS; i++) {
        const char *a = pk_stop_name((pk_stop)i);
        assert_string_not_equal(a, "unknown");
        for (int j = 0; j < i; j++)
            assert_string_not_equal(a, pk_stop_name((pk_stop)j));
    }
    assert_string_equal(pk_stop_name(PK_STOP_N_REASONS), "unknown");
    assert_string_equal(pk_stop_name((pk_stop)-1), "unknown");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_delta_area),
        cmocka_unit_test(test_prismatic_state),
        cmocka_unit_test(test_prismatic_limit),
        cmocka_unit_test(test_fire_vs_lbfgs),
        cmocka_unit_test(test_below_threshold_flat),
        cmocka_unit_test(test_stop_reasons),
        cmocka_unit_test(test_lbfgs_tight_tolerance),
        cmocka_unit_test(test_relaxer_reuse),
        cmocka_unit_test(test_stop_names),
        cmocka_unit_test(test_threads_same_bits),
    };
    return cmocka_run_group_tests_name("relax", tests, NULL, NULL);
}
