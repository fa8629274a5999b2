/* Work lists of exploration campaigns (campaign.h): the enumeration's counts against the
 * combinatorics of periodic colourings, the named candidate states with their known period sizes,
 * the canonical key of a state independent of the cell it is laid on, and the error paths. */
#include "testutil.h"

#include <string.h>

#include "pucker/campaign.h"

static const pk_params params = {0.1, 1.0, 0.01};

/* Sublattices of index N of a 2D lattice: sigma(N), the sum of the divisors of N (Hermite normal
 * forms), whatever the lattice; each carries 2^N colourings. A colouring of an index-2 cell is
 * primitive unless it is constant (2 of 4). On the triangular lattice the three index-2
 * sublattices are one orbit of D6 and +- is its own flip: one inequivalent pattern of 2 sites; on
 * the square lattice the rows and columns (one orbit of D4) and the checkerboard make two. Of one
 * site there is one pattern (+, the flip of -). */
static void test_enumerate_counts(void **state)
{
    (void)state;
    const size_t sigma[5] = {0, 1, 3, 4, 7};
    const pk_lattice_kind kinds[2] = {PK_LATTICE_TRI, PK_LATTICE_SQUARE};
    const char *groups[2] = {"D6", "D4"};
    const size_t unique2[2] = {1, 2};
    for (int k = 0; k < 2; k++) {
        pk_campaign c;
        pk_err err;
        if (pk_campaign_enumerate(kinds[k], 2, 2, 4, &c, &err) != PK_OK)
            fail_msg("%s", err.msg);
        assert_string_equal(c.group, groups[k]);
        assert_int_equal(c.max_sites, 4);
        for (size_t n = 1; n <= 4; n++) {
            assert_int_equal(c.counts[n].n_hnf, sigma[n]);
            assert_int_equal(c.counts[n].n_colourings, sigma[n] << n);
        }
        assert_int_equal(c.counts[1].n_unique, 1);
        assert_int_equal(c.counts[2].n_primitive, 3 * 2);
        assert_int_equal(c.counts[2].n_unique, unique2[k]);
        size_t total = 0;
        for (size_t n = 1; n <= 4; n++)
            total += c.counts[n].n_unique;
        assert_int_equal(c.n_items, total);
        /* ordered by N: the one-site pattern first, then the two-site one */
        assert_string_equal(c.items[0].key, "1:1,0,1:+");
        assert_int_equal(strncmp(c.items[1].key, "2:", 2), 0);
        assert_non_null(strstr(c.items[1].key, "+-"));
        assert_null(c.own_cell);
        pk_campaign_free(&c);
        assert_null(c.items);
    }
}

static void test_enumerate_errors(void **state)
{
    (void)state;
    pk_campaign c;
    pk_err err;
    assert_int_equal(pk_campaign_enumerate(PK_LATTICE_TRI, 2, 2, 0, &c, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "got 0"));
    assert_int_equal(pk_campaign_enumerate(PK_LATTICE_TRI, 2, 2, PK_ENUM_MAX_SITES + 1, &c, &err),
                     PK_EINVAL);
    assert_int_equal(pk_campaign_enumerate(PK_LATTICE_TRI, 0, 0, 2, &c, &err), PK_EINVAL);
    assert_int_equal(c.n_items, 0);
    assert_null(c.items);
}

/* The triangular host's seven J1-J3 ground states (Tanaka) and their period cells: ferro 1 site,
 * striped 2, uud 3 (sqrt3 x sqrt3), double-striped and zigzag 4, rhombic and double-zigzag 8. The
 * canonical key starts with that size. */
static void test_candidates_own_cells(void **state)
{
    (void)state;
    const char *names[7] = {"ferro",  "striped", "uud",          "double-striped",
                            "zigzag", "rhombic", "double-zigzag"};
    const char *sizes[7] = {"1:", "2:", "3:", "4:", "4:", "8:", "8:"};
    pk_campaign c;
    pk_err err;
    if (pk_campaign_candidates(PK_LATTICE_TRI, 2, 2, &params, NULL, NULL, &c, &err) != PK_OK)
        fail_msg("%s", err.msg);
    assert_int_equal(c.n_items, 7);
    for (size_t i = 0; i < 7; i++) {
        assert_string_equal(c.items[i].name, names[i]);
        assert_int_equal(strncmp(c.items[i].key, sizes[i], 2), 0);
        assert_int_equal(c.own_cell[i], 1);
    }
    assert_string_equal(c.items[4].key, "4:1,1,4:++--"); /* zigzag: rows ++ and -- */

    /* on the hexagon of radius 4 (4 impurities, a 2 x 2 supercell of the array) only the states
     * of 1 and 2 sites fit; the key is the same wherever the state is laid */
    pk_campaign d;
    pk_cell dom = pk_cell_hex(4);
    if (pk_campaign_candidates(PK_LATTICE_TRI, 2, 2, &params, &dom, NULL, &d, &err) != PK_OK)
        fail_msg("%s", err.msg);
    assert_int_equal(d.n_items, 7);
    for (size_t i = 0; i < 7; i++) {
        assert_string_equal(d.items[i].key, c.items[i].key);
        int fits = i < 2;
        assert_int_equal(d.own_cell[i], !fits);
        if (fits) {
            pk_cell got = d.items[i].cell;
            assert_true(got.a11 == dom.a11 && got.a12 == dom.a12 && got.a21 == dom.a21 &&
                        got.a22 == dom.a22);
        }
    }
    pk_campaign_free(&c);
    pk_campaign_free(&d);
}

/* --states keeps the lattice's order, whatever the order of the list. */
static void test_candidates_subset(void **state)
{
    (void)state;
    pk_campaign c;
    pk_err err;
    if (pk_campaign_candidates(PK_LATTICE_TRI, 2, 2, &params, NULL, "zigzag,ferro", &c, &err) !=
        PK_OK)
        fail_msg("%s", err.msg);
    assert_int_equal(c.n_items, 2);
    assert_string_equal(c.items[0].name, "ferro");
    assert_string_equal(c.items[1].name, "zigzag");
    pk_campaign_free(&c);
    if (pk_campaign_candidates(PK_LATTICE_SQUARE, 2, 2, &params, NULL, "checkerboard", &c, &err) !=
        PK_OK)
        fail_msg("%s", err.msg);
    assert_int_equal(c.n_items, 1);
    assert_int_equal(strncmp(c.items[0].key, "2:", 2), 0); /* two sites, + and - */
    pk_campaign_free(&c);
}

static void test_candidates_errors(void **state)
{
    (void)state;
    pk_campaign c;
    pk_err err;
    assert_int_equal(pk_campaign_check_states(PK_LATTICE_TRI, "ferro,bogus", &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "'bogus'"));
    assert_int_equal(pk_campaign_check_states(PK_LATTICE_TRI, NULL, &err), PK_OK);
    /* the checkerboard is a state of the square host only */
    assert_int_equal(
        pk_campaign_candidates(PK_LATTICE_TRI, 2, 2, &params, NULL, "checkerboard", &c, &err),
        PK_EINVAL);
    assert_non_null(strstr(err.msg, "checkerboard"));
    assert_null(c.items);
    /* a hexagon of radius 5 does not hold the (2,2) array */
    pk_cell dom = pk_cell_hex(5);
    assert_int_equal(pk_campaign_candidates(PK_LATTICE_TRI, 2, 2, &params, &dom, NULL, &c, &err),
                     PK_EINVAL);
    pk_params bad = {-2.0, 1.0, 0.01};
    assert_int_equal(pk_campaign_candidates(PK_LATTICE_TRI, 2, 2, &bad, NULL, NULL, &c, &err),
                     PK_EINVAL);
    assert_non_null(strstr(err.msg, "-2"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_enumerate_counts),     cmocka_unit_test(test_enumerate_errors),
        cmocka_unit_test(test_candidates_own_cells), cmocka_unit_test(test_candidates_subset),
        cmocka_unit_test(test_candidates_errors),
    };
    return cmocka_run_group_tests_name("campaign", tests, NULL, NULL);
}
