/* Parameter sets within a catalog (catalog_groups.h): the same-physics rule field by field, and
 * the minima of a forced merge of two runs at different eps ranked within each run's set, checked
 * against a grouping by eps done here. */
#include "testutil.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "pucker/campaign.h"
#include "pucker/catalog_groups.h"

static char dir[64];

static int setup(void **state)
{
    (void)state;
    return tu_tmpdir_create(dir, sizeof dir, "groups");
}

static int teardown(void **state)
{
    (void)state;
    return tu_tmpdir_remove(dir);
}

/* Each of the fields that define the physics makes two records different; fields that do not
 * (the record's energy, its cell) leave them the same. */
static void test_same_physics(void **state)
{
    (void)state;
    pk_catalog_entry a;
    memset(&a, 0, sizeof a);
    a.lattice = PK_LATTICE_TRI;
    a.imp_kind = PK_IMP_ARRAY;
    a.array_n = a.array_m = 2;
    a.eps = 0.1;
    a.k = 1.0;
    a.kappa_tilde = 0.01;
    a.gamma = 34.6;
    a.omega0 = PK_OMEGA0_LINEAR;
    pk_catalog_entry b = a;
    b.energy = 5.0;
    b.cell = pk_cell_hex(8);
    assert_true(pk_catalog_same_physics(&a, &b));
    for (int f = 0; f < 9; f++) {
        b = a;
        switch (f) {
        case 0:
            b.lattice = PK_LATTICE_SQUARE;
            break;
        case 1:
            b.imp_kind = PK_IMP_SINGLE;
            break;
        case 2:
            b.array_n = 3;
            break;
        case 3:
            b.array_m = 3;
            break;
        case 4:
            b.eps = nextafter(0.1, 1.0);
            break; /* stored values: exact comparison */
        case 5:
            b.k = 2.0;
            break;
        case 6:
            b.kappa_tilde = 0.02;
            break;
        case 7:
            b.gamma = 17.3;
            break;
        case 8:
            b.omega0 = PK_OMEGA0_EXACT;
            break;
        }
        if (pk_catalog_same_physics(&a, &b))
            fail_msg("field %d changed, still the same physics", f);
    }
}

/* Relax ferro and striped on the hexagon of radius 4 ((2,2) array) at eps into a catalog. */
static void make_run(const char *path, double eps)
{
    pk_explore_opts eo = pk_explore_opts_default();
    eo.lattice = PK_LATTICE_TRI;
    eo.array_n = eo.array_m = 2;
    eo.params = (pk_params){eps, 1.0, 0.01};
    eo.methods = PK_EXPLORE_FIRE;
    eo.check_hessian = 0;
    pk_campaign cp;
    pk_err err;
    pk_cell dom = pk_cell_hex(4);
    if (pk_campaign_candidates(PK_LATTICE_TRI, 2, 2, &eo.params, &dom, "ferro,striped", &cp,
                               &err) != PK_OK)
        fail_msg("%s", err.msg);
    pk_catalog_params p = pk_explore_catalog_params(&eo, "test", "groups", PK_OMEGA0_LINEAR);
    pk_catalog *c = pk_catalog_open(path, &p, PK_CATALOG_REPLACE, NULL, &err);
    if (!c)
        fail_msg("%s", err.msg);
    if (pk_explore_run(&eo, cp.items, cp.n_items, c, NULL, &err) != PK_OK)
        fail_msg("%s", err.msg);
    assert_int_equal(pk_catalog_close(c, &err), PK_OK);
    pk_campaign_free(&cp);
}

static void test_rank_forced_merge(void **state)
{
    (void)state;
    char a[96], b[96], o[96];
    snprintf(a, sizeof a, "%s/a.h5", dir);
    snprintf(b, sizeof b, "%s/b.h5", dir);
    snprintf(o, sizeof o, "%s/o.h5", dir);
    make_run(a, 0.1);
    make_run(b, 0.12);
    const char *ins[2] = {a, b};
    pk_catalog_merge_stats st;
    pk_err err;
    if (pk_catalog_merge(o, ins, 2, 1, &st, &err) != PK_OK)
        fail_msg("%s", err.msg);
    pk_catalog *c = pk_catalog_open_read(o, &err);
    if (!c)
        fail_msg("%s", err.msg);
    size_t n = pk_catalog_n_minima(c), ng = 0;
    assert_true(n >= 2);
    pk_catalog_ranked *r = pk_catalog_rank_minima(c, &ng, &err);
    assert_non_null(r);
    assert_int_equal(ng, 2); /* eps 0.1 and 0.12 */
    /* the lowest energy per impurity at each eps, found here from the minima directly */
    double lo[2] = {INFINITY, INFINITY};
    for (size_t j = 0; j < n; j++) {
        pk_catalog_minimum mn;
        pk_catalog_entry e;
        pk_catalog_get_minimum(c, j, &mn, NULL);
        pk_catalog_get_record(c, mn.record, &e, NULL);
        int s = e.eps == 0.12;
        lo[s] = fmin(lo[s], mn.energy_per_impurity);
    }
    for (size_t j = 0; j < n; j++) {
        /* the first input's set comes first */
        size_t want_group = r[j].first.eps == 0.12;
        assert_int_equal(r[j].group, want_group);
        assert_true(r[j].e_ref == lo[want_group]);
        assert_true(r[j].minimum.energy_per_impurity >= r[j].e_ref);
        if (j > 0 && r[j].group == r[j - 1].group)
            assert_true(r[j].minimum.energy_per_impurity >= r[j - 1].minimum.energy_per_impurity);
        if (j > 0)
            assert_true(r[j].group >= r[j - 1].group);
    }
    free(r);
    pk_catalog_destroy(c);

    /* one run: one set, led by its lowest minimum */
    c = pk_catalog_open_read(a, &err);
    assert_non_null(c);
    r = pk_catalog_rank_minima(c, &ng, &err);
    assert_int_equal(ng, 1);
    assert_true(r[0].minimum.energy_per_impurity == r[0].e_ref);
    free(r);
    pk_catalog_destroy(c);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_same_physics),
        cmocka_unit_test(test_rank_forced_merge),
    };
    return cmocka_run_group_tests_name("catalog_groups", tests, setup, teardown);
}
