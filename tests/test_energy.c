/* Energy and gradient: finite differences, the flat lattice, invariances, and the cylinder
 * bending limit of Appendix B (E_b -> 2*pi^2*kappa for L = 2*pi*R). */
#include "testutil.h"

#include "pucker/cylinder.h"
#include "mechanics/energy_internal.h"

#include <stdlib.h>
#include <string.h>

typedef struct {
    const char *name;
    pk_lattice_kind kind;
    pk_cell cell;
    pk_impurities imp;
} fd_case;

/* Central differences of the analytic energy against the analytic gradient, every component
 * (nodes and strains) of a randomly perturbed, buckled state. Step 1e-6 balances truncation
 * (~h^2 * E''') against round-off (~1e-16 E / h): expected relative agreement ~1e-8, asserted
 * at the 1e-6 the issue asks for. */
static void check_fd(const fd_case *c)
{
    pk_model *m = tu_model(c->kind, c->cell, c->imp, 0.1, 1.0, 0.3);
    double *x = tu_perturbed_state(m, 0.2, 0.02, 7);
    size_t n = pk_model_n_dof(m);
    pk_evaluator *ev = pk_evaluator_create(m, NULL);
    assert_non_null(ev);
    double *g = malloc(n * sizeof *g);
    pk_energy_eval(ev, x, g, NULL);
    double gmax = 0.0;
    for (size_t i = 0; i < n; i++)
        gmax = fmax(gmax, fabs(g[i]));
    const double h = 1e-6;
    for (size_t i = 0; i < n; i++) {
        double xi = x[i];
        x[i] = xi + h;
        double ep = pk_energy_eval(ev, x, NULL, NULL);
        x[i] = xi - h;
        double em = pk_energy_eval(ev, x, NULL, NULL);
        x[i] = xi;
        double fd = (ep - em) / (2 * h);
        /* relative to the component, with a floor at 1e-6 of the largest component */
        if (!(fabs(fd - g[i]) <= 1e-6 * fmax(fabs(g[i]), 1e-3 * gmax)))
            fail_msg("%s: component %zu: analytic %.12g, finite difference %.12g", c->name, i,
                     g[i], fd);
    }
    free(g);
    free(x);
    pk_evaluator_destroy(ev);
    pk_model_destroy(m);
}

static void test_gradient_fd(void **state)
{
    (void)state;
    long sites[4] = {0, 0, 3, 1};
    const fd_case cases[] = {
        {"tri hex R=4 single", PK_LATTICE_TRI, pk_cell_hex(4), {PK_IMP_SINGLE, 0, 0, 0, NULL}},
        {"tri (2,2) array", PK_LATTICE_TRI, pk_cell_hex(4), {PK_IMP_ARRAY, 2, 2, 0, NULL}},
        {"tri skew cell sites", PK_LATTICE_TRI, (pk_cell){5, 1, -2, 4},
         {PK_IMP_SITES, 0, 0, 2, sites}},
        {"square R=3 single", PK_LATTICE_SQUARE, pk_cell_square(3), {PK_IMP_SINGLE, 0, 0, 0, NULL}},
        {"square (0,2) array", PK_LATTICE_SQUARE, pk_cell_square(2), {PK_IMP_ARRAY, 0, 2, 0, NULL}},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++)
        check_fd(&cases[i]);
}

/* The perfect lattice, eps = 0, has E = 0 and zero gradient exactly (up to round-off). */
static void test_flat_lattice_zero(void **state)
{
    (void)state;
    pk_lattice_kind kinds[2] = {PK_LATTICE_TRI, PK_LATTICE_SQUARE};
    pk_cell cells[2] = {pk_cell_hex(5), pk_cell_square(4)};
    for (int l = 0; l < 2; l++) {
        pk_model *m = tu_model(kinds[l], cells[l], (pk_impurities){PK_IMP_NONE, 0, 0, 0, NULL},
                               0.0, 1.0, 1.0);
        size_t n = pk_model_n_dof(m);
        double *x = malloc(n * sizeof *x), *g = malloc(n * sizeof *g);
        pk_model_reference_state(m, x);
        pk_evaluator *ev = pk_evaluator_create(m, NULL);
        double e = pk_energy_eval(ev, x, g, NULL);
        assert_close(e, 0.0, 0, 1e-24);
        for (size_t i = 0; i < n; i++)
            assert_close(g[i], 0.0, 0, 1e-12);
        free(x);
        free(g);
        pk_evaluator_destroy(ev);
        pk_model_destroy(m);
    }
}

/* Rigid translations in x, y, z, and a rotation about z of nodes together with the cell, leave
 * E unchanged (to round-off, 1e-12 relative). */
static void test_invariances(void **state)
{
    (void)state;
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(6), (pk_impurities){PK_IMP_ARRAY, 2, 2, 0,
                                                                            NULL},
                           0.1, 1.0, 0.2);
    size_t nn = pk_model_n_nodes(m), n = pk_model_n_dof(m);
    double *x = tu_perturbed_state(m, 0.1, 0.01, 3);
    pk_evaluator *ev = pk_evaluator_create(m, NULL);
    double e0 = pk_energy_eval(ev, x, NULL, NULL);
    double *y = malloc(n * sizeof *y);
    memcpy(y, x, n * sizeof *y);
    for (size_t i = 0; i < nn; i++) {
        y[3 * i] += 0.37;
        y[3 * i + 1] -= 1.3;
        y[3 * i + 2] += 2.1;
    }
    assert_close(pk_energy_eval(ev, y, NULL, NULL), e0, 1e-12, 0);

    /* rotation: Cartesian positions r = F s, then Q r, with cell matrix Q F */
    double exx = x[3 * nn], eyy = x[3 * nn + 1], exy = x[3 * nn + 2];
    double F[4] = {1 + exx, exy, exy, 1 + eyy};
    double *r = malloc(3 * nn * sizeof *r);
    for (size_t i = 0; i < nn; i++)
        pk_model_node_cartesian(m, x, i, &r[3 * i]);
    assert_close(pk_energy_eval_cartesian(ev, r, F, NULL, NULL), e0, 1e-12, 0);
    double th = 0.7, c = cos(th), s = sin(th);
    for (size_t i = 0; i < nn; i++) {
        double a = r[3 * i], b = r[3 * i + 1];
        r[3 * i] = c * a - s * b;
        r[3 * i + 1] = s * a + c * b;
    }
    double QF[4] = {c * F[0] - s * F[2], c * F[1] - s * F[3], s * F[0] + c * F[2],
                    s * F[1] + c * F[3]};
    assert_close(pk_energy_eval_cartesian(ev, r, QF, NULL, NULL), e0, 1e-12, 0);
    free(r);
    free(y);
    free(x);
    pk_evaluator_destroy(ev);
    pk_model_destroy(m);
}

/* -- cylinders (Appendix B) --
 * Continuum: E_b = kappa pi L_axis / R, = 2 pi^2 kappa when L_axis = L = 2 pi R. Discrete
 * corrections fall as 1/N^2 around the circumference; the issue asks for 1% at the largest size,
 * and the error must shrink with size. */
static void check_cylinder(pk_lattice_kind lattice, pk_cylinder_kind kind, long n_small,
                           long n_large)
{
    pk_cylinder small, large;
    pk_err err;
    assert_int_equal(pk_cylinder_bending(lattice, kind, n_small, &small, &err), PK_OK);
    assert_int_equal(pk_cylinder_bending(lattice, kind, n_large, &large, &err), PK_OK);
    assert_close(large.e_bend, large.e_continuum, 0.01, 0);
    assert_true(fabs(large.e_bend / large.e_continuum - 1) <
                fabs(small.e_bend / small.e_continuum - 1));
}

static void test_cylinder_bending(void **state)
{
    (void)state;
    /* square (a): short bonds along the axis, L_axis = L: E -> 2 pi^2 kappa */
    pk_cylinder c;
    assert_int_equal(pk_cylinder_bending(PK_LATTICE_SQUARE, PK_CYLINDER_A, 80, &c, NULL), PK_OK);
    assert_close(c.e_continuum, 2 * M_PI * M_PI, 1e-12, 0);
    check_cylinder(PK_LATTICE_SQUARE, PK_CYLINDER_A, 10, 80);
    check_cylinder(PK_LATTICE_SQUARE, PK_CYLINDER_B, 8, 56);
    check_cylinder(PK_LATTICE_TRI, PK_CYLINDER_A, 10, 60);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_gradient_fd),
        cmocka_unit_test(test_flat_lattice_zero),
        cmocka_unit_test(test_invariances),
        cmocka_unit_test(test_cylinder_bending),
    };
    return cmocka_run_group_tests_name("energy", tests, NULL, NULL);
}
