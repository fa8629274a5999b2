/* Energy and gradient: finite differences, the flat lattice, invariances, and the cylinder
 * bending limit of Appendix B (E_b -> 2*pi^2*kappa for L = 2*pi*R). */
#include "testutil.h"

#include "mechanics/energy_internal.h"
#include "pucker/cylinder.h"

#include <complex.h>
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
            fail_msg("%s: component %zu: analytic %.12g, finite difference %.12g", c->name, i, g[i],
                     fd);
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
        {"tri skew cell sites",
         PK_LATTICE_TRI,
         (pk_cell){5, 1, -2, 4},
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
        pk_model *m = tu_model(kinds[l], cells[l], (pk_impurities){PK_IMP_NONE, 0, 0, 0, NULL}, 0.0,
                               1.0, 1.0);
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
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(6),
                           (pk_impurities){PK_IMP_ARRAY, 2, 2, 0, NULL}, 0.1, 1.0, 0.2);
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

/* -- the cell-strain gradient against an exact derivative --
 * An independent energy of Eq. (discen) straight from the mesh accessors (bond and face edges with
 * their periodic shifts, hinges), in long double complex arithmetic, differentiated by the complex
 * step: dE/de_c = Im E(x + i h u_c) / h with h = 1e-60. The complex step has no subtraction, and
 * long double carries 64 bits, so the derivative's own round-off is ~1e-19 of the sum of the
 * |terms| (~1e2 here): 1e-17, far below the 1e-13 the test asks of pk_energy_eval. Every function
 * used is analytic (sqrt of a complex, products without conjugates). */
typedef long double complex cld;

static void cstep_edge(const pk_mesh *mesh, const cld F[2][2], const double *x, size_t from,
                       size_t to, unsigned shift, cld e[3])
{
    double v[2];
    pk_mesh_shift(mesh, shift, v);
    /* the scaled difference in long double: s_j - s_i + shift, then F times it */
    long double dx = (long double)x[3 * to] - x[3 * from] + v[0];
    long double dy = (long double)x[3 * to + 1] - x[3 * from + 1] + v[1];
    e[0] = F[0][0] * dx + F[0][1] * dy;
    e[1] = F[1][0] * dx + F[1][1] * dy;
    e[2] = (long double)x[3 * to + 2] - x[3 * from + 2];
}

static long double cstep_strain_derivative(const pk_model *m, const double *x, int c)
{
    const pk_mesh *mesh = pk_model_mesh(m);
    pk_params p = pk_model_params(m);
    size_t nn = pk_model_n_nodes(m), nf = pk_mesh_n_faces(mesh);
    const long double h = 1e-60L;
    cld e_s[3] = {x[3 * nn], x[3 * nn + 1], x[3 * nn + 2]};
    e_s[c] += h * I;
    cld F[2][2] = {{1.0L + e_s[0], e_s[2]}, {e_s[2], 1.0L + e_s[1]}};
    cld E = 0.0L;
    for (size_t b = 0; b < pk_mesh_n_bonds(mesh); b++) {
        pk_bond bd = pk_mesh_bond(mesh, b);
        cld e[3];
        cstep_edge(mesh, F, x, bd.i, bd.j, bd.shift, e);
        cld dl = csqrtl(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]) - pk_model_rest_length(m, b);
        E += 0.5L * p.k * dl * dl;
    }
    cld(*nrm)[3] = malloc(nf * sizeof *nrm);
    assert_non_null(nrm);
    for (size_t f = 0; f < nf; f++) {
        pk_face fc = pk_mesh_face(mesh, f);
        cld e1[3], e2[3];
        cstep_edge(mesh, F, x, fc.a, fc.b, fc.shift_b, e1);
        cstep_edge(mesh, F, x, fc.a, fc.c, fc.shift_c, e2);
        cld cr[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                     e1[0] * e2[1] - e1[1] * e2[0]};
        cld len = csqrtl(cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]);
        for (int a = 0; a < 3; a++)
            nrm[f][a] = cr[a] / len;
    }
    for (size_t hg = 0; hg < pk_mesh_n_hinges(mesh); hg++) {
        size_t fa, fb;
        pk_mesh_hinge(mesh, hg, &fa, &fb);
        for (int a = 0; a < 3; a++) {
            cld d = nrm[fa][a] - nrm[fb][a];
            E += 0.5L * p.kappa_tilde * d * d;
        }
    }
    free(nrm);
    return cimagl(E) / h;
}

/* The issue-17 cases: the (4,4) zigzag on the R = 16 hexagon at gamma = 20 and the same array on
 * the skewed cell (24,0;-16,32), relaxed by FIRE to 1e-11. At such states the three strain
 * components are ~1e-11 while the virial sums that form them have terms up to ~1; pucker's
 * reported components must agree with the exact derivative to 1e-13 absolute (the issue's
 * requirement, so that tol 1e-12 means what it says), with both kernels. */
static void test_strain_gradient_exact(void **state)
{
    (void)state;
    const pk_cell cells[2] = {pk_cell_hex(16), {24, 0, -16, 32}};
    for (int ci = 0; ci < 2; ci++) {
        double kt = pk_kappa_tilde_for_gamma(PK_LATTICE_TRI, 0.1, 1.0, 20.0, PK_OMEGA0_LINEAR);
        pk_model *m = tu_model(PK_LATTICE_TRI, cells[ci],
                               (pk_impurities){PK_IMP_ARRAY, 4, 4, 0, NULL}, 0.1, 1.0, kt);
        size_t n = pk_model_n_dof(m), nn = pk_model_n_nodes(m);
        double *x = malloc(n * sizeof *x), *g = malloc(n * sizeof *g);
        pk_model_reference_state(m, x);
        signed char sp[64];
        pk_err err;
        if (pk_spins_parse(m, "zigzag", sp, &err) != PK_OK)
            fail_msg("zigzag: %s", err.msg);
        pk_spins_apply(m, sp, 0.1, x);
        pk_relax_opts o = pk_relax_opts_default();
        o.grad_tol = 1e-11;
        pk_relax_result res;
        assert_int_equal(pk_relax(m, x, &o, &res, &err), PK_OK);
        assert_true(res.converged);
        pk_evaluator *ev = pk_evaluator_create(m, NULL);
        assert_non_null(ev);
        for (int kernel = 0; kernel < 2; kernel++) {
            if (kernel == 0)
                pk_energy_eval(ev, x, g, NULL);
            else
                pk_energy_eval_reference(ev, x, g, NULL);
            for (int c = 0; c < 3; c++) {
                long double exact = cstep_strain_derivative(m, x, c);
                if (!(fabsl((long double)g[3 * nn + c] - exact) <= 1e-13L))
                    fail_msg("cell %d, %s kernel, strain %d: pucker %.6e, exact %.6Le (diff %.2Le)",
                             ci, kernel ? "reference" : "default", c, g[3 * nn + c], exact,
                             (long double)g[3 * nn + c] - exact);
            }
        }
        pk_evaluator_destroy(ev);
        free(x);
        free(g);
        pk_model_destroy(m);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_gradient_fd),           cmocka_unit_test(test_flat_lattice_zero),
        cmocka_unit_test(test_invariances),           cmocka_unit_test(test_cylinder_bending),
        cmocka_unit_test(test_strain_gradient_exact),
    };
    return cmocka_run_group_tests_name("energy", tests, NULL, NULL);
}
