/* Host lattices, periodic cells, impurity placement and the parameter mappings. */
#include "testutil.h"

#include <stdlib.h>
#include <string.h>

/* Every node of the triangular host has 6 bonds and 6 faces; bonds = 3N, faces = 2N; the square
 * host has 4 or 8 bonds per node alternating with parity, bonds = 3N, faces = 2N. Every face is
 * counter-clockwise: positive area from the reference positions and shifts. */
static void check_topology(pk_lattice_kind kind, pk_cell c)
{
    pk_err err;
    pk_mesh *m = pk_mesh_create(kind, &c, &err);
    if (!m)
        fail_msg("pk_mesh_create: %s", err.msg);
    size_t n = pk_mesh_n_nodes(m);
    assert_int_equal(n, (size_t)labs(pk_cell_det(&c)));
    assert_int_equal(pk_mesh_n_bonds(m), 3 * n);
    assert_int_equal(pk_mesh_n_faces(m), 2 * n);
    for (size_t i = 0; i < n; i++) {
        long si, sj;
        pk_mesh_site_of_node(m, i, &si, &sj);
        assert_int_equal(pk_mesh_node_of_site(m, si, sj), i);
        unsigned z = pk_mesh_coordination(m, i);
        if (kind == PK_LATTICE_TRI)
            assert_int_equal(z, 6);
        else
            assert_int_equal(z, ((si + sj) % 2 == 0) ? 8 : 4);
    }
    for (size_t f = 0; f < pk_mesh_n_faces(m); f++) {
        pk_face fc = pk_mesh_face(m, f);
        double ra[2], rb[2], rc[2], sb[2], sc[2];
        pk_mesh_node_position(m, fc.a, ra);
        pk_mesh_node_position(m, fc.b, rb);
        pk_mesh_node_position(m, fc.c, rc);
        pk_mesh_shift(m, fc.shift_b, sb);
        pk_mesh_shift(m, fc.shift_c, sc);
        double e1[2] = {rb[0] + sb[0] - ra[0], rb[1] + sb[1] - ra[1]};
        double e2[2] = {rc[0] + sc[0] - ra[0], rc[1] + sc[1] - ra[1]};
        double area = 0.5 * (e1[0] * e2[1] - e1[1] * e2[0]);
        double want = kind == PK_LATTICE_TRI ? sqrt(3.0) / 4.0 : 0.5;
        assert_close(area, want, 1e-12, 0);
    }
    /* every bond has unit length (or sqrt 2 for diagonals) in the reference cell */
    for (size_t b = 0; b < pk_mesh_n_bonds(m); b++) {
        pk_bond bd = pk_mesh_bond(m, b);
        double ri[2], rj[2], s[2];
        pk_mesh_node_position(m, bd.i, ri);
        pk_mesh_node_position(m, bd.j, rj);
        pk_mesh_shift(m, bd.shift, s);
        double len = hypot(rj[0] + s[0] - ri[0], rj[1] + s[1] - ri[1]);
        assert_close(len, bd.is_diagonal ? sqrt(2.0) : 1.0, 1e-12, 0);
    }
    pk_mesh_destroy(m);
}

static void test_topology(void **state)
{
    (void)state;
    check_topology(PK_LATTICE_TRI, pk_cell_hex(3));
    check_topology(PK_LATTICE_TRI, pk_cell_hex(10));
    check_topology(PK_LATTICE_TRI, (pk_cell){7, 2, -3, 5});
    check_topology(PK_LATTICE_TRI, (pk_cell){4, 0, 0, 4});
    check_topology(PK_LATTICE_SQUARE, pk_cell_square(2));
    check_topology(PK_LATTICE_SQUARE, pk_cell_square(7));
    check_topology(PK_LATTICE_SQUARE, (pk_cell){6, 2, -1, 5});
}

static void test_named_cells(void **state)
{
    (void)state;
    pk_cell h = pk_cell_hex(5), s = pk_cell_square(5);
    assert_int_equal(pk_cell_det(&h), 75);  /* 3R^2 */
    assert_int_equal(pk_cell_det(&s), 100); /* 4R^2 */
}

static void expect_mesh_error(pk_lattice_kind kind, pk_cell c, const char *needle)
{
    pk_err err = {0, ""};
    pk_mesh *m = pk_mesh_create(kind, &c, &err);
    assert_null(m);
    assert_int_equal(err.code, PK_EINVAL);
    if (!strstr(err.msg, needle))
        fail_msg("message '%s' does not mention '%s'", err.msg, needle);
}

static void test_bad_cells(void **state)
{
    (void)state;
    expect_mesh_error(PK_LATTICE_TRI, (pk_cell){1, 2, 2, 4}, "degenerate");
    expect_mesh_error(PK_LATTICE_TRI, (pk_cell){1, 0, 0, 1}, "too small");
    expect_mesh_error(PK_LATTICE_SQUARE, (pk_cell){3, 0, 0, 4}, "even");
    expect_mesh_error(PK_LATTICE_SQUARE, (pk_cell){1, 1, -1, 1}, "too small");
}

static void expect_model_error(pk_lattice_kind kind, pk_cell c, pk_impurities imp, double eps,
                               const char *needle)
{
    pk_params p = {eps, 1.0, 0.1};
    pk_err err = {0, ""};
    pk_model *m = pk_model_create(kind, &c, &imp, &p, &err);
    assert_null(m);
    assert_int_equal(err.code, PK_EINVAL);
    if (!strstr(err.msg, needle))
        fail_msg("message '%s' does not mention '%s'", err.msg, needle);
}

static void test_impurity_placement(void **state)
{
    (void)state;
    /* (n,n) array in the hexagonal domain of R = k n holds k^2 impurities */
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(12),
                           (pk_impurities){PK_IMP_ARRAY, 4, 4, 0, NULL}, 0.1, 1, 0.1);
    assert_int_equal(pk_model_n_impurities(m), 9);
    long b[4], nu, nv;
    assert_true(pk_model_array_shape(m, b, &nu, &nv));
    assert_int_equal(nu * nv, 9);
    /* impurity u*nv + v sits at site u*b1 + v*b2 */
    for (long u = 0; u < nu; u++)
        for (long v = 0; v < nv; v++)
            assert_int_equal(
                pk_model_impurity_node(m, (size_t)(u * nv + v)),
                pk_mesh_node_of_site(pk_model_mesh(m), u * b[0] + v * b[2], u * b[1] + v * b[3]));
    /* rest lengths: 6*9 impurity bonds of 1+eps, the rest 1 */
    size_t n_long = 0;
    for (size_t i = 0; i < pk_mesh_n_bonds(pk_model_mesh(m)); i++) {
        double a = pk_model_rest_length(m, i);
        if (fabs(a - 1.1) < 1e-12)
            n_long++;
        else
            assert_close(a, 1.0, 1e-15, 0);
    }
    assert_int_equal(n_long, 54);
    pk_model_destroy(m);

    /* square (0,4) in the square domain R = 8: 16 impurities, diagonals sqrt(2+2eps+eps^2) */
    m = tu_model(PK_LATTICE_SQUARE, pk_cell_square(8), (pk_impurities){PK_IMP_ARRAY, 0, 4, 0, NULL},
                 0.1, 1, 0.1);
    assert_int_equal(pk_model_n_impurities(m), 16);
    const pk_mesh *mesh = pk_model_mesh(m);
    size_t n_diag = 0;
    for (size_t i = 0; i < pk_mesh_n_bonds(mesh); i++) {
        pk_bond bd = pk_mesh_bond(mesh, i);
        int imp =
            pk_model_impurity_of_node(m, bd.i) >= 0 || pk_model_impurity_of_node(m, bd.j) >= 0;
        if (bd.is_diagonal && imp) {
            assert_close(pk_model_rest_length(m, i), sqrt(2 + 0.2 + 0.01), 1e-14, 0);
            n_diag++;
        }
    }
    assert_int_equal(n_diag, 64);
    pk_model_destroy(m);

    long odd[2] = {1, 0}, dup[4] = {0, 0, 6, 0};
    expect_model_error(PK_LATTICE_TRI, pk_cell_hex(10),
                       (pk_impurities){PK_IMP_ARRAY, 4, 4, 0, NULL}, 0.1, "commensurate");
    expect_model_error(PK_LATTICE_SQUARE, pk_cell_square(6),
                       (pk_impurities){PK_IMP_ARRAY, 0, 3, 0, NULL}, 0.1, "odd");
    expect_model_error(PK_LATTICE_SQUARE, pk_cell_square(6),
                       (pk_impurities){PK_IMP_SITES, 0, 0, 1, odd}, 0.1, "odd");
    expect_model_error(PK_LATTICE_SQUARE, pk_cell_square(3),
                       (pk_impurities){PK_IMP_SITES, 0, 0, 2, dup}, 0.1, "same node");
    expect_model_error(PK_LATTICE_TRI, pk_cell_hex(4),
                       (pk_impurities){PK_IMP_SINGLE, 0, 0, 0, NULL}, -1.0, "eps");
    expect_model_error(PK_LATTICE_TRI, pk_cell_hex(4),
                       (pk_impurities){PK_IMP_SINGLE, 0, 0, 0, NULL}, NAN, "eps");
}

/* The paper's mappings: tri k = (sqrt3/2) Y, kt = (2/sqrt3) kappa, square k = (3/4) Y, kt = kappa;
 * gamma = Y Omega0 / kappa = 4 Omega0 k / (3 kt). */
static void test_parameter_mappings(void **state)
{
    (void)state;
    double k = 1.3, kt = 0.07, eps = 0.1;
    for (int l = 0; l < 2; l++) {
        pk_lattice_kind kind = l ? PK_LATTICE_SQUARE : PK_LATTICE_TRI;
        for (int c = 0; c < 2; c++) {
            pk_omega0_conv conv = c ? PK_OMEGA0_EXACT : PK_OMEGA0_LINEAR;
            double g = pk_gamma_of(kind, eps, k, kt, conv);
            double Y = pk_young_modulus(kind, k), kap = pk_kappa_continuum(kind, kt);
            assert_close(g, Y * pk_omega0(kind, eps, conv) / kap, 1e-14, 0);
            assert_close(pk_kappa_tilde_for_gamma(kind, eps, k, g, conv), kt, 1e-14, 0);
        }
    }
    assert_close(pk_omega0(PK_LATTICE_TRI, 0.1, PK_OMEGA0_LINEAR), 0.34641016151377546, 1e-15, 0);
    /* Eq. (omega0): 2 sqrt3 eps - eps^2/sqrt3 + O(eps^3); the cubic term is 0.72 eps^3 */
    assert_close(pk_omega0(PK_LATTICE_TRI, 0.01, PK_OMEGA0_EXACT),
                 2 * sqrt(3.0) * 0.01 - 1e-4 / sqrt(3.0), 0, 1e-6);
    assert_close(pk_omega0(PK_LATTICE_SQUARE, 0.1, PK_OMEGA0_EXACT), 0.4, 1e-15, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_topology),           cmocka_unit_test(test_named_cells),
        cmocka_unit_test(test_bad_cells),          cmocka_unit_test(test_impurity_placement),
        cmocka_unit_test(test_parameter_mappings),
    };
    return cmocka_run_group_tests_name("lattice", tests, NULL, NULL);
}
