/* The row kernel of pk_energy_eval (triangular host, src/mechanics/energy.c) against the reference
 * kernel (a direct walk over the mesh's bonds, faces and hinges), on cells of every shape the
 * Hermite numbering produces, and its determinism: bit-identical results for any thread count. The
 * energy is paper Eq. (discen); test_energy.c checks the gradient against finite differences. */
#include "testutil.h"

#include "mechanics/energy_internal.h"

#include <stdlib.h>
#include <string.h>

typedef struct {
    const char *name;
    pk_cell cell;
    pk_impurities imp;
} rows_case;

static long two_sites[4] = {0, 0, 3, 1};

/* Hexagonal domains (B1 = (R, R) in Hermite form: q != 0), a rectangular cell (q = 0), skewed
 * cells with one strip (p = 1) and with several, and cells only 2-3 sites across. */
static const rows_case cases[] = {
    {"hex R=4 single", {4, 4, -4, 8}, {PK_IMP_SINGLE, 0, 0, 0, NULL}},
    {"hex R=16 (4,4) array", {16, 16, -16, 32}, {PK_IMP_ARRAY, 4, 4, 0, NULL}},
    {"rectangular 6x6", {6, 0, 0, 6}, {PK_IMP_SINGLE, 0, 0, 0, NULL}},
    {"skew p=1 two sites", {5, 1, -2, 4}, {PK_IMP_SITES, 0, 0, 2, two_sites}},
    {"skew (7,2;-3,5)", {7, 2, -3, 5}, {PK_IMP_SINGLE, 0, 0, 0, NULL}},
    {"small (2,1;-1,3)", {2, 1, -1, 3}, {PK_IMP_SINGLE, 0, 0, 0, NULL}},
    {"small (2,0;0,3)", {2, 0, 0, 3}, {PK_IMP_SINGLE, 0, 0, 0, NULL}},
};

/* Energies agree to round-off of a sum of O(N) terms (1e-13 relative; measured 1e-15). Node
 * gradient components are sums of a dozen terms: 1e-12 of the largest component. The strain
 * components are virial sums over all nodes of g*s with |s| up to the cell size, so their
 * round-off is relative to sum |g||s|: 1e-13 of that. */
static void check_case(const rows_case *c)
{
    pk_model *m = tu_model(PK_LATTICE_TRI, c->cell, c->imp, 0.1, 1.0, 0.3);
    size_t n = pk_model_n_dof(m), nn = pk_model_n_nodes(m);
    double *x = tu_perturbed_state(m, 0.2, 0.02, 11);
    pk_evaluator *ev = pk_evaluator_create(m, NULL);
    assert_non_null(ev);
    if (strcmp(pk_evaluator_kernel(ev), "rows") != 0)
        fail_msg("%s: kernel is %s, want rows", c->name, pk_evaluator_kernel(ev));
    double *g = malloc(n * sizeof *g), *gr = malloc(n * sizeof *gr);
    pk_energy_parts a, b;
    double e = pk_energy_eval(ev, x, g, &a);
    double er = pk_energy_eval_reference(ev, x, gr, &b);
    assert_close(e, er, 1e-13, 0);
    assert_close(a.stretch, b.stretch, 1e-13, 0);
    assert_close(a.bend, b.bend, 1e-13, 0);
    assert_true(a.total == e);
    double gmax = 0.0, vscale = 0.0;
    for (size_t i = 0; i < nn; i++) {
        for (int k = 0; k < 3; k++)
            gmax = fmax(gmax, fabs(gr[3 * i + k]));
        vscale += (fabs(gr[3 * i]) + fabs(gr[3 * i + 1])) * (fabs(x[3 * i]) + fabs(x[3 * i + 1]));
    }
    for (size_t i = 0; i < 3 * nn; i++)
        if (!(fabs(g[i] - gr[i]) <= 1e-12 * gmax))
            fail_msg("%s: component %zu: rows %.17g, reference %.17g", c->name, i, g[i], gr[i]);
    for (size_t i = 3 * nn; i < n; i++)
        if (!(fabs(g[i] - gr[i]) <= 1e-13 * vscale))
            fail_msg("%s: strain component %zu: rows %.17g, reference %.17g (scale %g)", c->name,
                     i - 3 * nn, g[i], gr[i], vscale);
    /* energy only: the same bits as with the gradient (the same terms in the same order) */
    double e0 = pk_energy_eval(ev, x, NULL, &b);
    assert_memory_equal(&e0, &e, sizeof e);
    free(g);
    free(gr);
    free(x);
    pk_evaluator_destroy(ev);
    pk_model_destroy(m);
}

static void test_rows_vs_reference(void **state)
{
    (void)state;
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++)
        check_case(&cases[i]);
}

/* Every thread count gives the same bits: each sum is formed in one fixed order whatever the
 * partition (src/mechanics/energy.c). Exact comparison is the property under test here. */
static void test_threads_bit_identical(void **state)
{
    (void)state;
    const rows_case c[2] = {cases[1], cases[4]};
    for (int ci = 0; ci < 2; ci++) {
        pk_model *m = tu_model(PK_LATTICE_TRI, c[ci].cell, c[ci].imp, 0.1, 1.0, 0.3);
        size_t n = pk_model_n_dof(m);
        double *x = tu_perturbed_state(m, 0.2, 0.02, 5);
        pk_evaluator *ev = pk_evaluator_create(m, NULL);
        double *g1 = malloc(n * sizeof *g1), *g = malloc(n * sizeof *g);
        double e1 = pk_energy_eval(ev, x, g1, NULL);
        const int counts[4] = {2, 3, 5, 64};
        for (int t = 0; t < 4; t++) {
            pk_err err;
            assert_int_equal(pk_evaluator_set_threads(ev, counts[t], &err), PK_OK);
            assert_int_equal(pk_evaluator_threads(ev), counts[t]);
            for (int rep = 0; rep < 3; rep++) { /* repeated runs reuse the sleeping workers */
                memset(g, 0, n * sizeof *g);
                double e = pk_energy_eval(ev, x, g, NULL);
                assert_memory_equal(&e, &e1, sizeof e);
                assert_memory_equal(g, g1, n * sizeof *g);
                double e0 = pk_energy_eval(ev, x, NULL, NULL);
                assert_memory_equal(&e0, &e1, sizeof e);
            }
        }
        free(g1);
        free(g);
        free(x);
        pk_evaluator_destroy(ev);
        pk_model_destroy(m);
    }
}

/* The square host and kt = 0 use the reference kernel; bad thread counts are rejected. */
static void test_kernel_choice_and_errors(void **state)
{
    (void)state;
    pk_model *sq = tu_model(PK_LATTICE_SQUARE, pk_cell_square(3),
                            (pk_impurities){PK_IMP_SINGLE, 0, 0, 0, NULL}, 0.1, 1.0, 0.3);
    pk_model *flat = tu_model(PK_LATTICE_TRI, pk_cell_hex(4),
                              (pk_impurities){PK_IMP_SINGLE, 0, 0, 0, NULL}, 0.1, 1.0, 0.0);
    pk_evaluator *e1 = pk_evaluator_create(sq, NULL), *e2 = pk_evaluator_create(flat, NULL);
    assert_string_equal(pk_evaluator_kernel(e1), "reference");
    assert_string_equal(pk_evaluator_kernel(e2), "reference");
    pk_err err;
    assert_int_equal(pk_evaluator_set_threads(e1, 2, &err), PK_OK); /* accepted, one thread */
    assert_int_equal(pk_evaluator_set_threads(e1, 0, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "thread count"));
    assert_int_equal(pk_evaluator_set_threads(e2, 65, &err), PK_EINVAL);
    pk_evaluator_destroy(e1);
    pk_evaluator_destroy(e2);
    pk_model_destroy(sq);
    pk_model_destroy(flat);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_rows_vs_reference),
        cmocka_unit_test(test_threads_bit_identical),
        cmocka_unit_test(test_kernel_choice_and_errors),
    };
    return cmocka_run_group_tests_name("energy_rows", tests, NULL, NULL);
}
