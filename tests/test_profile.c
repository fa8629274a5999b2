/* Height profiles through an impurity (profile.h): the walk to the edge of the Wigner-Seitz cell
 * against the geometry of the hexagonal and square domains, the heights relative to the cell's
 * boundary points on states with known heights, and the error paths. */
#include "testutil.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "pucker/profile.h"

static pk_model *single(pk_lattice_kind kind, pk_cell cell)
{
    pk_impurities imp = {PK_IMP_SINGLE, 0, 0, 0, NULL};
    return tu_model(kind, cell, imp, 0.1, 1.0, 0.01);
}

/* One impurity per hexagonal domain of radius R: the Wigner-Seitz cell is the hexagon of the
 * neighbouring images at R(a1 + a2) and its rotations. Along a1 the walk reaches its corner at
 * R a1 (equidistant from three impurities: a tie, inside); along a1 + a2 (steps of sqrt 3) the
 * edge's midpoint R(a1 + a2)/2, i.e. floor(R/2) steps. A square domain of half-side R: its edge
 * at R a1 and its corner at R(a1 + a2), R steps both ways. */
static void test_ws_steps(void **state)
{
    (void)state;
    for (long R = 3; R <= 6; R++) {
        pk_model *m = single(PK_LATTICE_TRI, pk_cell_hex(R));
        assert_int_equal(pk_profile_ws_steps(m, 0, 1, 0), R);
        assert_int_equal(pk_profile_ws_steps(m, 0, 0, 1), R);
        assert_int_equal(pk_profile_ws_steps(m, 0, 1, 1), R / 2);
        pk_model_destroy(m);
        m = single(PK_LATTICE_SQUARE, pk_cell_square(R));
        assert_int_equal(pk_profile_ws_steps(m, 0, 1, 0), R);
        assert_int_equal(pk_profile_ws_steps(m, 0, 1, 1), R);
        pk_model_destroy(m);
    }
    /* a (2,2) array on the hexagon of radius 4: neighbours at 2(a1 + a2) and rotations, so the
     * corner along a1 is 2 steps away */
    pk_impurities arr = {PK_IMP_ARRAY, 2, 2, 0, NULL};
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(4), arr, 0.1, 1.0, 0.01);
    for (size_t q = 0; q < pk_model_n_impurities(m); q++)
        assert_int_equal(pk_profile_ws_steps(m, q, 1, 0), 2);
    pk_model_destroy(m);
}

/* A state with the impurity raised by h above a sheet at height c: z0 = h, every other node of
 * the line at 0 relative to the boundary mean c; distances are t |dir|. */
static void test_heights(void **state)
{
    (void)state;
    pk_model *m = single(PK_LATTICE_TRI, pk_cell_hex(5));
    size_t n = pk_model_n_dof(m), nn = pk_model_n_nodes(m);
    double *x = malloc(n * sizeof *x);
    assert_non_null(x);
    pk_model_reference_state(m, x);
    const double c = 0.25, h = 0.5;
    for (size_t i = 0; i < nn; i++)
        x[3 * i + 2] = c;
    x[3 * pk_model_impurity_node(m, 0) + 2] = c + h;
    pk_profile p;
    pk_err err;
    if (pk_profile_compute(m, x, 0, 1, 1, -1, &p, &err) != PK_OK)
        fail_msg("%s", err.msg);
    assert_int_equal(p.steps, 2); /* floor(5/2), as in test_ws_steps */
    /* sums of a few equal heights: rounding only (atol 1e-15 a0) */
    assert_close(p.z_ref, c, 0, 1e-15);
    assert_close(p.z0, h, 0, 1e-15);
    assert_close(p.step_length, sqrt(3.0), 1e-15, 0);
    assert_true(p.n_boundary > 0);
    for (long t = -p.steps; t <= p.steps; t++)
        assert_close(p.z[p.steps + t], t == 0 ? h : 0.0, 0, 1e-15);
    pk_profile_free(&p);
    assert_null(p.z);

    /* a given number of steps wraps around the periodic cell: 3R^2 = 75 nodes, 10 each way */
    if (pk_profile_compute(m, x, 0, 1, 0, 10, &p, &err) != PK_OK)
        fail_msg("%s", err.msg);
    assert_int_equal(p.steps, 10);
    assert_close(p.step_length, 1.0, 1e-15, 0);
    pk_profile_free(&p);
    free(x);
    pk_model_destroy(m);
}

static void test_errors(void **state)
{
    (void)state;
    pk_model *m = single(PK_LATTICE_TRI, pk_cell_hex(4));
    double *x = calloc(pk_model_n_dof(m), sizeof *x);
    pk_profile p;
    pk_err err;
    assert_int_equal(pk_profile_compute(m, x, 0, 0, 0, -1, &p, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "(0, 0)"));
    assert_int_equal(pk_profile_compute(m, x, 1, 1, 0, -1, &p, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "impurity 1"));
    assert_int_equal(pk_profile_compute(m, x, 0, 1, 0, 2000000, &p, &err), PK_EINVAL);
    assert_null(p.z);
    free(x);
    pk_model_destroy(m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_ws_steps),
        cmocka_unit_test(test_heights),
        cmocka_unit_test(test_errors),
    };
    return cmocka_run_group_tests_name("profile", tests, NULL, NULL);
}
