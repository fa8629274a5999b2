/* The table of the paper's reference values (pucker/paper.h): well-formed, unique names, and the
 * entries that restate an analytic result agree with that result to the printed digits. */
#include "testutil.h"

#include "pucker/paper.h"

#include <string.h>

static void test_table(void **state)
{
    (void)state;
    size_t n = 0;
    const pk_paper_value *v = pk_paper_values(&n);
    assert_true(n >= 14);
    for (size_t i = 0; i < n; i++) {
        assert_non_null(v[i].name);
        assert_true(isfinite(v[i].value));
        assert_true(v[i].half_unit >= 0.0 && v[i].half_unit < fabs(v[i].value));
        assert_true(strlen(v[i].source) > 0 && strlen(v[i].what) > 0);
        assert_ptr_equal(pk_paper_value_find(v[i].name), &v[i]);
        for (size_t j = 0; j < i; j++)
            assert_true(strcmp(v[i].name, v[j].name) != 0);
    }
    assert_null(pk_paper_value_find("no.such.value"));
    assert_null(pk_paper_value_find(NULL));
}

/* Eq. (omega0): the linearised Omega0 is 2 sqrt3 eps a0^2 on the triangular host, 4 eps on the
 * square host (Eq. (sqomega0)); the table's printed values must round to them. */
static void test_analytic_entries(void **state)
{
    (void)state;
    const pk_paper_value *t = pk_paper_value_find("single.tri.delta_area_per_eps");
    const pk_paper_value *s = pk_paper_value_find("single.square.delta_area_per_eps");
    assert_non_null(t);
    assert_non_null(s);
    assert_close(t->value, 2.0 * sqrt(3.0), 0, t->half_unit);
    assert_close(pk_omega0(PK_LATTICE_TRI, 1.0, PK_OMEGA0_LINEAR), t->value, 0, t->half_unit);
    assert_close(pk_omega0(PK_LATTICE_SQUARE, 1.0, PK_OMEGA0_LINEAR), s->value, 0, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_table),
        cmocka_unit_test(test_analytic_entries),
    };
    return cmocka_run_group_tests_name("paper", tests, NULL, NULL);
}
