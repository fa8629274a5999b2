/* Tests of the fast climb of the single-ended saddle search (landscape.h, pk_saddle_climb): the
 * lazy mode update and the preconditioned translation must prove the same saddle as the original
 * climb (Lanczos at every step) on the R = 6 single impurity (free and fixed cell) and on a flip of
 * the (2,2) array; Lanczos stopped at convergence must meet its residual, checked with an
 * independent Hessian-vector product, and with rtol = 0 must be the fixed-step Lanczos bit for bit;
 * the stall test must abandon a search that wanders and leave the successful ones alone; every
 * climb must give the same bits for one and two threads. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "landscape/landscape_internal.h"
#include "pucker/catalog.h"
#include "pucker/landscape.h"
#include "testutil.h"

#define KT_R6 0.015169399110511

static const pk_saddle_climb climbs[] = {PK_SADDLE_CLIMB_EVERY, PK_SADDLE_CLIMB_LAZY,
                                         PK_SADDLE_CLIMB_PRECOND};
#define N_CLIMBS (sizeof climbs / sizeof climbs[0])

static pk_model *model_r6(void)
{
    pk_impurities imp = {PK_IMP_SINGLE, 0, 0, 0, NULL};
    return tu_model(PK_LATTICE_TRI, pk_cell_hex(6), imp, 0.1, 1.0, KT_R6);
}

/* The (2,2) array on the hexagonal cell of radius 8 at gamma 40, all impurities up. */
static pk_model *model_22(void)
{
    pk_impurities imp = {PK_IMP_ARRAY, 2, 2, 0, NULL};
    double kt = pk_kappa_tilde_for_gamma(PK_LATTICE_TRI, 0.1, 1.0, 40.0, PK_OMEGA0_LINEAR);
    return tu_model(PK_LATTICE_TRI, pk_cell_hex(8), imp, 0.1, 1.0, kt);
}

/* Run flip 0 from x with climb c (fix_cell, threads as given), require a proved index-1 saddle;
 * the saddle's state is copied into xs (n_dof doubles). */
static void run_flip0(const pk_model *m, const double *x, pk_saddle_climb c, int fix_cell,
                      int threads, pk_saddle_result *sr, double *xs)
{
    pk_err err = {0, ""};
    pk_saddle_opts so = pk_saddle_opts_default();
    so.climb = c;
    so.fix_cell = fix_cell;
    so.threads = threads;
    pk_saddle *s = pk_saddle_create(m, &so, &err);
    if (!s)
        fail_msg("create (%s): %s", pk_saddle_climb_name(c), err.msg);
    size_t flip = 0;
    if (pk_saddle_run(s, x, &flip, 1, sr, &err) != PK_OK)
        fail_msg("saddle (%s): %s", pk_saddle_climb_name(c), err.msg);
    if (sr->status != PK_LANDSCAPE_SADDLE)
        fail_msg("climb %s: status %s", pk_saddle_climb_name(c),
                 pk_landscape_status_name(sr->status));
    assert_int_equal(sr->saddle.index, 1);
    assert_true(sr->saddle.index_exact);
    assert_true(sr->saddle.max_grad <= 1e-10); /* issue 13's convergence criterion */
    memcpy(xs, pk_saddle_state(s, 0), pk_model_n_dof(m) * sizeof *xs);
    pk_saddle_destroy(s);
}

/* Every climb on the same start: the same proved saddle as the original climb (issue 13: energy
 * to 1e-9 relative; positions to 1e-6 a0, where Newton's noise is ~1e-12 and two distinct saddles
 * of a flip are ~0.1 a0 apart), the lazy ones with fewer Lanczos runs than following steps. */
static void agree_with_every(const pk_model *m, const double *x, int fix_cell)
{
    size_t n = pk_model_n_dof(m), nn = pk_model_n_nodes(m);
    double *ref = malloc(n * sizeof *ref), *xs = malloc(n * sizeof *xs);
    assert_non_null(ref);
    assert_non_null(xs);
    pk_saddle_result r0, r;
    run_flip0(m, x, PK_SADDLE_CLIMB_EVERY, fix_cell, 1, &r0, ref);
    /* the original climb runs Lanczos at every evaluation of the following */
    assert_true(r0.lanczos_runs >= r0.follow_iterations);
    for (size_t k = 1; k < N_CLIMBS; k++) {
        run_flip0(m, x, climbs[k], fix_cell, 1, &r, xs);
        assert_close(r.saddle.energy, r0.saddle.energy, 1e-9, 0.0);
        if (!(lsc_distance(nn, xs, ref) < 1e-6))
            fail_msg("climb %s: saddle %.3g a0 from the original's",
                     pk_saddle_climb_name(climbs[k]), lsc_distance(nn, xs, ref));
        assert_true(r.lanczos_runs <= r0.lanczos_runs);
        assert_int_equal(r.stalled, 0);
    }
    free(ref);
    free(xs);
}

static const signed char up = 1;

static void test_agree_r6(void **state)
{
    (void)state;
    pk_model *m = model_r6();
    double e_up;
    /* grad_tol 1e-11 as test_landscape's reference states */
    double *x = tu_relaxed(m, &up, 0.1, 0, 1e-11, &e_up);
    agree_with_every(m, x, 0);
    agree_with_every(m, x, 1);
    free(x);
    pk_model_destroy(m);
}

static void test_agree_22(void **state)
{
    (void)state;
    pk_model *m = model_22();
    size_t ni = pk_model_n_impurities(m);
    signed char *sp = malloc(ni);
    assert_non_null(sp);
    for (size_t i = 0; i < ni; i++)
        sp[i] = 1;
    double e;
    double *x = tu_relaxed(m, sp, 0.1, 0, 1e-11, &e);
    agree_with_every(m, x, 0);
    free(sp);
    free(x);
    pk_model_destroy(m);
}

/* -- Lanczos stopped at convergence -- */

static void test_lanczos_tol(void **state)
{
    (void)state;
    pk_model *m = model_22();
    pk_err err = {0, ""};
    size_t n = pk_model_n_dof(m), nn = pk_model_n_nodes(m);
    /* a perturbed state: no symmetry to make the lowest mode special */
    double *x = tu_perturbed_state(m, 0.05, 1e-3, 7);
    double *v = malloc(n * sizeof *v), *v0 = malloc(n * sizeof *v0), *w = malloc(n * sizeof *w);
    assert_non_null(v);
    assert_non_null(v0);
    assert_non_null(w);
    lsc_core c;
    assert_int_equal(lsc_core_init(&c, m, 1, &err), PK_OK);
    uint64_t st = 11;
    for (size_t k = 0; k < n; k++)
        v0[k] = tu_rand(&st);
    /* rtol 0: exactly lsc_lowest_mode */
    double l1, l2;
    int used = 0;
    memcpy(v, v0, n * sizeof *v);
    assert_int_equal(lsc_lowest_mode(&c, x, 40, 0, v, &l1, NULL, NULL, &err), PK_OK);
    memcpy(w, v, n * sizeof *w);
    memcpy(v, v0, n * sizeof *v);
    assert_int_equal(lsc_lowest_mode_tol(&c, x, 40, 0, 0.0, v, &l2, NULL, NULL, &used, &err),
                     PK_OK);
    assert_memory_equal(&l1, &l2, sizeof l1);
    assert_memory_equal(v, w, n * sizeof *v);
    assert_int_equal(used, 40);
    /* rtol 0.1 from a random start: stopped early, at a multiple of the test interval */
    memcpy(v, v0, n * sizeof *v);
    assert_int_equal(lsc_lowest_mode_tol(&c, x, 200, 0, 0.1, v, &l2, NULL, NULL, &used, &err),
                     PK_OK);
    assert_true(used < 200);
    assert_int_equal(used % LSC_RITZ_CHECK, 0);
    /* rtol 0.1 from a mode converged by 200 steps: stops at the first test, and its residual,
     * by an independent product of the assembled Hessian, is below 0.1 |lambda| */
    assert_int_equal(lsc_lowest_mode(&c, x, 200, 0, v, &l1, NULL, NULL, &err), PK_OK);
    assert_int_equal(lsc_lowest_mode_tol(&c, x, 40, 0, 0.1, v, &l2, NULL, NULL, &used, &err),
                     PK_OK);
    /* (before the first test when the start is an eigenvector to 1e-12: an invariant subspace) */
    assert_true(used >= 1 && used <= LSC_RITZ_CHECK);
    pk_hessian_opts ho = pk_hessian_opts_default();
    assert_int_equal(pk_hessian_assemble(c.h, x, &ho, &err), PK_OK);
    assert_int_equal(pk_hessian_apply(c.h, v, w, &err), PK_OK);
    lsc_remove_mean(nn, w);
    double r2 = 0.0;
    for (size_t k = 0; k < n; k++)
        r2 += (w[k] - l2 * v[k]) * (w[k] - l2 * v[k]);
    /* the Ritz residual beta |z| is the true residual up to the round-off of the basis' ~1e-14 */
    assert_true(sqrt(r2) <= 0.1 * fabs(l2) + 1e-12);
    lsc_core_free(&c);
    free(v);
    free(v0);
    free(w);
    free(x);
    pk_model_destroy(m);
}

/* -- determinism for any thread count, every climb -- */

static void test_threads_same_bits(void **state)
{
    (void)state;
    pk_model *m = model_r6();
    size_t n = pk_model_n_dof(m);
    double e_up;
    double *x = tu_relaxed(m, &up, 0.1, 0, 1e-11, &e_up);
    double *a = malloc(n * sizeof *a), *b = malloc(n * sizeof *b);
    assert_non_null(a);
    assert_non_null(b);
    for (size_t k = 0; k < N_CLIMBS; k++) {
        pk_saddle_result r1, r2;
        run_flip0(m, x, climbs[k], 0, 1, &r1, a);
        run_flip0(m, x, climbs[k], 0, 2, &r2, b);
        assert_memory_equal(a, b, n * sizeof *a);
        assert_memory_equal(&r1.saddle.energy, &r2.saddle.energy, sizeof(double));
        assert_int_equal(r1.evaluations, r2.evaluations);
        assert_int_equal(r1.hv_products, r2.hv_products);
    }
    free(a);
    free(b);
    free(x);
    pk_model_destroy(m);
}

/* -- early abandonment: minimum 9 of the committed (4,4) catalog at gamma 20 (5 impurities, 723
 *    dof), whose single flips include searches that fail with or without the stall test (they
 *    climb a soft mode of positive curvature and run away to energies ~100 times the start's:
 *    docs/landscape.md). Each flip must prove a saddle or be abandoned; an abandoned one must
 *    still fail with the stall test off (so the test did not kill a search that would succeed),
 *    after the whole budget, while abandoned it stopped within a third of it -- */
static void test_stall_abandons_failures(void **state)
{
    (void)state;
    pk_err err = {0, ""};
    pk_catalog *cat = pk_catalog_open_read("catalog/tri_4_4_g20_enum.h5", &err);
    if (!cat)
        fail_msg("%s", err.msg);
    pk_catalog_minimum mn;
    assert_int_equal(pk_catalog_get_minimum(cat, 9, &mn, &err), PK_OK);
    pk_model *m = pk_catalog_record_model(cat, mn.record, &err);
    assert_non_null(m);
    size_t n = pk_model_n_dof(m), ni = pk_model_n_impurities(m);
    assert_int_equal(ni, 5);
    double *x = malloc(n * sizeof *x);
    assert_non_null(x);
    assert_int_equal(pk_catalog_read_coords(cat, mn.record, x, n, &err), PK_OK);
    pk_catalog_destroy(cat);
    pk_saddle_opts so = pk_saddle_opts_default(), off = so;
    off.stall_steps = 0;
    pk_saddle *s = pk_saddle_create(m, &so, &err), *s_off = pk_saddle_create(m, &off, &err);
    assert_non_null(s);
    assert_non_null(s_off);
    int n_proved = 0, n_stalled = 0;
    for (size_t q = 0; q < ni; q++) {
        pk_saddle_result r;
        assert_int_equal(pk_saddle_run(s, x, &q, 1, &r, &err), PK_OK);
        if (r.status == PK_LANDSCAPE_SADDLE) {
            n_proved++;
            assert_int_equal(r.stalled, 0);
            continue;
        }
        assert_int_equal(r.stalled, 1);
        assert_int_equal(r.status, PK_LANDSCAPE_NOT_CONVERGED);
        assert_int_equal(r.newton_iterations, 0); /* no Newton after the abandonment */
        n_stalled++;
        pk_saddle_result r2;
        assert_int_equal(pk_saddle_run(s_off, x, &q, 1, &r2, &err), PK_OK);
        assert_int_not_equal(r2.status, PK_LANDSCAPE_SADDLE);
        assert_int_equal(r2.stalled, 0);
        assert_true(r2.evaluations >= off.max_evals);
        assert_true(3 * r.evaluations < r2.evaluations);
    }
    /* items 16-18 of connect's work list are this minimum's 3 inequivalent flips: 16 and 17
     * prove a saddle, 18 fails with either climb, with or without the stall test (measured with
     * bench/connect_bench --items 16,17,18) */
    assert_true(n_proved >= 1);
    assert_true(n_stalled >= 1);
    pk_saddle_destroy(s);
    pk_saddle_destroy(s_off);
    free(x);
    pk_model_destroy(m);
}

/* -- bad options -- */

static void test_bad_options(void **state)
{
    (void)state;
    pk_err err = {0, ""};
    pk_saddle_opts o = pk_saddle_opts_default();
    o.climb = (pk_saddle_climb)7;
    assert_int_equal(pk_saddle_opts_check(&o, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "climb"));
    o = pk_saddle_opts_default();
    o.mode_tol = 1.0;
    assert_int_equal(pk_saddle_opts_check(&o, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "mode_tol"));
    o = pk_saddle_opts_default();
    o.mode_refresh = 0;
    assert_int_equal(pk_saddle_opts_check(&o, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "mode_refresh"));
    o = pk_saddle_opts_default();
    o.mode_fd_step = 0.0;
    assert_int_equal(pk_saddle_opts_check(&o, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "mode_fd_step"));
    o = pk_saddle_opts_default();
    o.stall_steps = -1;
    assert_int_equal(pk_saddle_opts_check(&o, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "stall_steps"));
    assert_string_equal(pk_saddle_climb_name(PK_SADDLE_CLIMB_PRECOND), "precond");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bad_options),       cmocka_unit_test(test_lanczos_tol),
        cmocka_unit_test(test_agree_r6),          cmocka_unit_test(test_agree_22),
        cmocka_unit_test(test_threads_same_bits), cmocka_unit_test(test_stall_abandons_failures),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
