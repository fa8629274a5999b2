/* The kinetic transition network of a catalog (network.h, connect.h, kinetics.h): every stored
 * saddle checked against an independent energy evaluation, detailed balance of the HTST rates, the
 * two-state reduction, a SIGKILLed connect resumed equals an uninterrupted one (threads 1 vs 2),
 * and bad input (T, foreign and newer files, a corrupted /saddles table) leaving the file as it
 * was. The catalogs are the (2,2) array at gamma 60 with up to 2 and 3 impurities per cell. */
#include <hdf5.h>
#include <hdf5_hl.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "testutil.h"

static char dir[256], cat2[300], cat3[300], net3[300], netm[300];

static int setup(void **state)
{
    (void)state;
    if (tu_tmpdir_create(dir, sizeof dir, "network") != 0)
        return -1;
    snprintf(cat2, sizeof cat2, "%s/c2.h5", dir);
    snprintf(cat3, sizeof cat3, "%s/c3.h5", dir);
    snprintf(net3, sizeof net3, "%s/n3.h5", dir);
    snprintf(netm, sizeof netm, "%s/m3.h5", dir);
    tu_enumerate_22(cat2, 2);
    tu_enumerate_22(cat3, 3);
    if (tu_copy_file(cat3, net3) != 0 || tu_copy_file(cat3, netm) != 0)
        return -1;
    tu_cli_ok("connect %s --threads 2 --quiet%s", net3, "");
    tu_cli_ok("connect %s --threads 2 --quiet --moves %s", netm, "single,pair,row");
    tu_cli_ok("connect %s --quiet%s", cat2, ""); /* cat2 is connected in place */
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    return tu_tmpdir_remove(dir);
}

static pk_network *open_net(const char *path)
{
    pk_err err = {0, ""};
    pk_network *n = pk_network_open_read(path, &err);
    if (!n)
        fail_msg("%s: %s", path, err.msg);
    return n;
}

/* Every saddle of network `path`: max |grad| <= 1e-10 and its energy, recomputed from the stored
 * coordinates on the model of its starting minimum; a proved index 1; both minima proved;
 * barriers >= 0. Returns the number of proved saddles. */
static size_t check_saddles(const char *path)
{
    pk_network *n = open_net(path);
    pk_err err = {0, ""};
    pk_catalog *c = pk_catalog_open_read(path, &err);
    assert_non_null(c);
    size_t n_ok = 0;
    for (size_t i = 0; i < pk_network_n_saddles(n); i++) {
        pk_saddle_rec r;
        assert_int_equal(pk_network_get_saddle(n, i, &r, &err), PK_OK);
        if (r.status != 0)
            continue;
        n_ok++;
        assert_int_equal(r.index, 1);
        assert_int_equal(r.index_exact, 1);
        assert_int_equal(r.index_exact_a, 1);
        assert_int_equal(r.index_exact_b, 1);
        assert_true(r.min_a >= 0 && r.min_b >= 0);
        assert_true(r.barrier_a >= 0.0 && r.barrier_b >= 0.0);
        assert_true(r.lowest_eigenvalue < 0.0);
        pk_catalog_minimum mn;
        assert_int_equal(pk_catalog_get_minimum(c, (size_t)r.minimum_from, &mn, &err), PK_OK);
        pk_model *m = pk_catalog_record_model(c, mn.record, &err);
        assert_non_null(m);
        size_t nd = pk_model_n_dof(m);
        assert_int_equal((size_t)r.n_dof, nd);
        double *x = malloc(nd * sizeof *x), *g = malloc(nd * sizeof *g);
        assert_int_equal(pk_network_read_coords(n, i, x, nd, &err), PK_OK);
        pk_evaluator *ev = pk_evaluator_create(m, &err);
        assert_non_null(ev);
        double e = pk_energy_eval(ev, x, g, NULL), gn, gc;
        pk_grad_max(m, g, &gn, &gc);
        assert_true(fmax(gn, gc) <= 1e-10); /* the saddle engine's Newton target (issue 13) */
        /* the same coordinates and kernel: equal to round-off of the sum, ~1e-15 relative */
        assert_close(e, r.energy, 1e-13, 0.0);
        assert_close(r.barrier_a, r.energy - r.energy_a, 0.0, 0.0);
        pk_evaluator_destroy(ev);
        pk_model_destroy(m);
        free(x);
        free(g);
    }
    for (size_t j = 0; j < pk_network_n_minima(n); j++) {
        pk_minimum_rec mr;
        assert_int_equal(pk_network_get_minimum(n, j, &mr, &err), PK_OK);
        assert_int_equal(mr.done, 1);
        assert_int_equal(mr.index_exact, 1);
        assert_true(isfinite(mr.ln_prod_positive));
    }
    pk_catalog_destroy(c);
    pk_network_close(n);
    return n_ok;
}

static void test_saddles_valid(void **state)
{
    (void)state;
    pk_network *n = open_net(net3);
    assert_int_equal(pk_network_n_saddles(n), 6); /* the 6 inequivalent flips of 4 minima */
    pk_network_close(n);
    assert_int_equal(check_saddles(net3), 6); /* every flip of this small array has a saddle */
}

/* The move codes of connect.h round-trip, print, and parse. */
static void test_move_codes(void **state)
{
    (void)state;
    pk_err err = {0, ""};
    struct {
        pk_move_kind kind;
        int64_t a, b;
        const char *text;
    } cases[] = {{PK_MOVE_SINGLE, 0, 5, "flip 5"},
                 {PK_MOVE_PAIR, 3, 17, "pair 3,17"},
                 {PK_MOVE_ROW, 2, 1048575, "row 1048575 dir 2"},
                 {PK_MOVE_PATH, 5, 0, "path to 5 band 0"}};
    for (size_t i = 0; i < 4; i++) {
        int64_t m = pk_move_encode(cases[i].kind, cases[i].a, cases[i].b);
        pk_move_kind k;
        int64_t a, b;
        assert_int_equal(pk_move_decode(m, &k, &a, &b, &err), PK_OK);
        assert_int_equal(k, cases[i].kind);
        assert_int_equal(a, cases[i].a);
        assert_int_equal(b, cases[i].b);
        char out[64];
        pk_move_format(m, out, sizeof out);
        assert_string_equal(out, cases[i].text);
    }
    /* a single flip is the impurity number itself (the schema-3 rows before pairs and rows) */
    assert_int_equal(pk_move_encode(PK_MOVE_SINGLE, 0, 7), 7);
    /* kind 4 is not a move; nor is a negative code */
    pk_move_kind k;
    int64_t a, b;
    assert_int_equal(pk_move_decode(INT64_C(4) << 40, &k, &a, &b, &err), PK_EINVAL);
    assert_int_equal(pk_move_decode(-1, &k, &a, &b, &err), PK_EINVAL);
    unsigned mask = 0;
    assert_int_equal(pk_move_parse_kinds("row,single", &mask, &err), PK_OK);
    assert_int_equal(mask, PK_MOVES_ROW | PK_MOVES_SINGLE);
    const char *bad[] = {"", "pairs", "single,", "single,,pair"};
    for (size_t i = 0; i < 4; i++) {
        assert_int_equal(pk_move_parse_kinds(bad[i], &mask, &err), PK_EINVAL);
        assert_non_null(strstr(err.msg, "moves"));
    }
}

/* The index in catalog `path` of the minimum whose first record has final key `key`, or -1. */
static long minimum_with_key(pk_catalog *c, const char *key)
{
    for (size_t j = 0; j < pk_catalog_n_minima(c); j++) {
        pk_catalog_minimum mn;
        pk_catalog_entry e;
        if (pk_catalog_get_minimum(c, j, &mn, NULL) == PK_OK &&
            pk_catalog_get_record(c, mn.record, &e, NULL) == PK_OK && e.final_key &&
            strcmp(e.final_key, key) == 0)
            return (long)j;
    }
    return -1;
}

/* Pairs and rows (connect --moves single,pair,row) on the (2,2) array with <= 3 impurities per
 * cell. The moves, counted by hand: singles 1 + 1 + 2 + 2 (as above); pairs: none on the
 * one-impurity cell (its neighbours are itself), {0,1} on the two-impurity cell (every
 * direction gives that set), on each three-impurity row cell the sets {0,1}, {1,2}, {0,2} of
 * which {1,2} and {0,2} flip "++-" into translates of each other: 2 moves each; rows: the
 * three-impurity cells hold one row of 3 (the other directions give it again or length 1):
 * 6 + 5 + 2 = 13 rows. Every proved saddle passes the checks of check_saddles. The pair move of
 * the "+-" cell flips both spins into "-+", the same state translated by one impurity (a domain
 * wall moved by one site): one side of its saddle is that pattern exactly and the row names the
 * "+-" minimum on that side; the other side is the ferro cell (one of the two flipped), found by
 * the search. */
static void test_pair_row_moves(void **state)
{
    (void)state;
    pk_network *n = open_net(netm);
    assert_int_equal(pk_network_n_saddles(n), 13);
    size_t n_pair = 0, n_row = 0, n_pair_ok = 0;
    pk_err err = {0, ""};
    pk_catalog *c = pk_catalog_open_read(netm, &err);
    assert_non_null(c);
    long j_pm = minimum_with_key(c, "2:1,0,2:+-"), j_up = minimum_with_key(c, "1:1,0,1:+");
    assert_true(j_pm >= 0 && j_up >= 0);
    int seen_pm = 0;
    for (size_t i = 0; i < pk_network_n_saddles(n); i++) {
        pk_saddle_rec r;
        pk_network_get_saddle(n, i, &r, NULL);
        pk_move_kind k;
        int64_t a, b;
        assert_int_equal(pk_move_decode(r.move, &k, &a, &b, &err), PK_OK);
        n_pair += k == PK_MOVE_PAIR;
        n_row += k == PK_MOVE_ROW;
        n_pair_ok += k == PK_MOVE_PAIR && r.status == 0;
        if (k == PK_MOVE_PAIR && r.minimum_from == j_pm) {
            seen_pm = 1;
            assert_int_equal(a, 0);
            assert_int_equal(b, 1);
            assert_int_equal(r.status, 0);
            assert_true((r.min_a == j_pm && r.min_b == j_up) ||
                        (r.min_a == j_up && r.min_b == j_pm));
        }
    }
    assert_int_equal(n_pair, 5);
    assert_int_equal(n_row, 2);
    assert_true(n_pair_ok >= 1);
    assert_true(seen_pm);
    pk_network_close(n);
    size_t n_ok = check_saddles(netm);
    assert_true(n_ok >= 6 + n_pair_ok);
    /* the same search by hand: one side is "+-" with both spins flipped, exactly */
    pk_catalog_minimum mn;
    assert_int_equal(pk_catalog_get_minimum(c, (size_t)j_pm, &mn, &err), PK_OK);
    pk_model *m = pk_catalog_record_model(c, mn.record, &err);
    assert_non_null(m);
    size_t nd = pk_model_n_dof(m);
    double *x = malloc(nd * sizeof *x);
    assert_int_equal(pk_catalog_read_coords(c, mn.record, x, nd, &err), PK_OK);
    pk_saddle_opts so = pk_saddle_opts_default();
    pk_saddle *sd = pk_saddle_create(m, &so, &err);
    assert_non_null(sd);
    pk_saddle_result res;
    size_t flips[2] = {0, 1};
    assert_int_equal(pk_saddle_run(sd, x, flips, 2, &res, &err), PK_OK);
    assert_int_equal(res.status, PK_LANDSCAPE_SADDLE);
    assert_int_equal(res.spins_start[0], 1);
    assert_int_equal(res.spins_start[1], -1);
    const signed char *sp[2] = {res.spins_minus, res.spins_plus};
    int both = 0;
    for (int s = 0; s < 2; s++)
        both += sp[s][0] == -1 && sp[s][1] == 1;
    assert_int_equal(both, 1);
    pk_saddle_destroy(sd);
    pk_model_destroy(m);
    free(x);
    pk_catalog_destroy(c);
}

/* The Vineyard formula by hand, and detailed balance on the stored numbers: k_ab / k_ba =
 * exp(-(F_b - F_a)/T) with F = E + (T/2) ln prod. An identity of the formula: both sides are
 * products of the same exponentials, so they agree to a few ulps (1e-10 is the bound). */
static void test_detailed_balance(void **state)
{
    (void)state;
    /* (1/2pi) sqrt(P_min / P_saddle) exp(-dE/T) with P = e^3 and e^1, dE 0.02, T 0.01 */
    double want = sqrt(exp(3.0) / exp(1.0)) * exp(-2.0) / (2.0 * M_PI);
    assert_close(pk_htst_rate(3.0, 1.0, 0.02, 0.01), want, 1e-15, 0.0); /* a few operations */
    assert_true(isnan(pk_htst_rate(3.0, 1.0, 0.02, 0.0)));
    assert_true(isnan(pk_htst_rate(3.0, 1.0, -0.02, 0.01)));
    pk_network *n = open_net(net3);
    const double Ts[] = {0.002, 0.01, 0.05};
    size_t n_checked = 0;
    for (size_t i = 0; i < pk_network_n_saddles(n); i++) {
        pk_saddle_rec r;
        pk_network_get_saddle(n, i, &r, NULL);
        if (r.status != 0)
            continue;
        for (size_t t = 0; t < 3; t++) {
            double T = Ts[t];
            double kab = pk_htst_rate(r.ln_prod_a, r.ln_prod_positive, r.barrier_a, T);
            double kba = pk_htst_rate(r.ln_prod_b, r.ln_prod_positive, r.barrier_b, T);
            double fa = pk_htst_free_energy(r.energy_a, r.ln_prod_a, T);
            double fb = pk_htst_free_energy(r.energy_b, r.ln_prod_b, T);
            assert_close(kab / kba, exp(-(fb - fa) / T), 1e-10, 0.0);
            n_checked++;
        }
    }
    assert_true(n_checked >= 18);
    pk_network_close(n);
}

/* The (2,2) array with M <= 2 has two minima (ferro on one impurity, +- on two); the flip of
 * minimum 1 joins it to the ferro state. The network's first-passage time 1 -> 0 and the escape
 * time of 1 equal 1 / (n_equivalent * k) of that single saddle, computed here by hand. */
static void test_two_state(void **state)
{
    (void)state;
    pk_network *n = open_net(cat2);
    assert_int_equal(pk_network_n_minima(n), 2);
    pk_saddle_rec r;
    int found = 0;
    for (size_t i = 0; i < pk_network_n_saddles(n); i++) {
        pk_network_get_saddle(n, i, &r, NULL);
        if (r.minimum_from == 1 && r.status == 0) {
            found = 1;
            break;
        }
    }
    assert_true(found);
    long other = r.min_a == 1 ? r.min_b : r.min_a;
    assert_int_equal(other, 0);
    double lp = r.min_a == 1 ? r.ln_prod_a : r.ln_prod_b;
    double bar = r.min_a == 1 ? r.barrier_a : r.barrier_b;
    const double T = 0.004;
    double k = (double)r.n_equivalent * exp(0.5 * (lp - r.ln_prod_positive)) * exp(-bar / T) /
               (2.0 * M_PI);
    double tau = 0.0;
    pk_err err = {0, ""};
    assert_int_equal(pk_kinetics_mfpt(n, T, 1, 0, &tau, &err), PK_OK);
    /* a 1x1 system solved by an SVD: exact up to a few roundings */
    assert_close(tau, 1.0 / k, 1e-13, 0.0);
    pk_escape esc[2];
    assert_int_equal(pk_kinetics_escape(n, T, esc, &err), PK_OK);
    assert_close(esc[1].escape_time, 1.0 / k, 1e-13, 0.0);
    assert_close(esc[1].lowest_barrier, bar, 0.0, 0.0);
    /* the ferro state's only saddle joins it to itself: no way to minimum 1 */
    assert_int_equal(pk_kinetics_mfpt(n, T, 0, 1, &tau, &err), PK_ENUMERIC);
    assert_non_null(strstr(err.msg, "no path from minimum 0 to minimum 1"));
    assert_int_equal(pk_kinetics_mfpt(n, 0.0, 1, 0, &tau, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "temperature"));
    pk_network_close(n);
}

/* Master equation against kinetic Monte Carlo on the (2,2) M <= 3 network: 1 -> 0 and 3 -> 0 at
 * two temperatures, 20000 trajectories each; agreement within 4 standard errors (a fixed seed: the
 * statistical test is deterministic; 4 sigma fails for a correct solver with probability 6e-5). */
static void test_mfpt_vs_kmc(void **state)
{
    (void)state;
    pk_network *n = open_net(net3);
    const double Ts[] = {0.002, 0.004};
    const size_t from[] = {1, 3};
    pk_err err = {0, ""};
    for (int t = 0; t < 2; t++)
        for (int f = 0; f < 2; f++) {
            double tau, mean, se;
            assert_int_equal(pk_kinetics_mfpt(n, Ts[t], from[f], 0, &tau, &err), PK_OK);
            assert_int_equal(
                pk_kinetics_kmc(n, Ts[t], from[f], 0, 20000, 100000, 11, &mean, &se, &err), PK_OK);
            if (!(fabs(tau - mean) <= 4.0 * se))
                fail_msg("T %g, %zu -> 0: master equation %.10g, KMC %.10g +- %.3g", Ts[t], from[f],
                         tau, mean, se);
            assert_true(se < 0.05 * mean); /* the test has power: a 5% error would be seen */
        }
    /* minimum 0 is a sink (its only flip leads to its own global flip): no way out of it */
    double tau, mean, se;
    assert_int_equal(pk_kinetics_mfpt(n, 0.002, 0, 1, &tau, &err), PK_ENUMERIC);
    assert_non_null(strstr(err.msg, "no path"));
    assert_int_equal(pk_kinetics_kmc(n, 0.002, 0, 1, 10, 1000, 1, &mean, &se, &err), PK_ENUMERIC);
    assert_non_null(strstr(err.msg, "no rates out"));
    pk_network_close(n);
}

/* A network connected with single flips (room for 12 rows) and then with pairs and rows: the
 * tables grow on a copy renamed into place, the 6 stored rows stay as they were (bit for bit, with
 * their coordinates), the 7 new moves are appended after them, and the file reads cleanly. */
static void test_grow(void **state)
{
    (void)state;
    char path[300];
    snprintf(path, sizeof path, "%s/g3.h5", dir);
    assert_int_equal(tu_copy_file(net3, path), 0);
    tu_cli_ok("connect %s --quiet --moves %s", path, "pair,row");
    pk_network *a = open_net(path), *b = open_net(net3);
    assert_int_equal(pk_network_n_saddles(a), 13);
    for (size_t i = 0; i < 6; i++) {
        pk_saddle_rec ra, rb;
        pk_network_get_saddle(a, i, &ra, NULL);
        pk_network_get_saddle(b, i, &rb, NULL);
        assert_memory_equal(&ra, &rb, sizeof ra);
        size_t nd = (size_t)ra.n_dof;
        double *xa = malloc(nd * sizeof *xa), *xb = malloc(nd * sizeof *xb);
        assert_int_equal(pk_network_read_coords(a, i, xa, nd, NULL), PK_OK);
        assert_int_equal(pk_network_read_coords(b, i, xb, nd, NULL), PK_OK);
        assert_memory_equal(xa, xb, nd * sizeof *xa);
        free(xa);
        free(xb);
    }
    for (size_t i = 6; i < 13; i++) {
        pk_saddle_rec r;
        pk_network_get_saddle(a, i, &r, NULL);
        pk_move_kind k;
        int64_t u, v;
        assert_int_equal(pk_move_decode(r.move, &k, &u, &v, NULL), PK_OK);
        assert_true(k == PK_MOVE_PAIR || k == PK_MOVE_ROW);
    }
    pk_network_close(a);
    pk_network_close(b);
    check_saddles(path);
}

/* connect --between I,J on the (2,2) array with <= 4 impurities per cell, I = "++--" and J = the
 * "+-" cell laid on I's cell ("+-+-"). By hand the route is two single flips through "+++-"
 * ("++--" -> "+++-" -> "+-+-"); the straight band flips two spins at once and ends on a point of
 * index 2, so the run must find the intermediate itself. Checked: joined; the proved rows of the
 * run chain I to J through the catalog minimum "+++-" of I's cell; each of their saddles is also
 * found by min-mode following from a single flip (a second method: the same stationary point,
 * both refined to max |grad| <= 1e-10, so their energies agree to round-off, 1e-10 relative is
 * far above it); every saddle passes check_saddles; a second run stores nothing new. */
static void test_between(void **state)
{
    (void)state;
    char c4[300], b4[300], out[1 << 14], args[1024];
    snprintf(c4, sizeof c4, "%s/c4.h5", dir);
    snprintf(b4, sizeof b4, "%s/b4.h5", dir);
    tu_enumerate_22(c4, 4);
    assert_int_equal(tu_copy_file(c4, b4), 0);
    pk_err err = {0, ""};
    pk_catalog *c = pk_catalog_open_read(c4, &err);
    assert_non_null(c);
    long ji = minimum_with_key(c, "4:1,0,4:++--"), jj = minimum_with_key(c, "2:1,0,2:+-"),
         jm = minimum_with_key(c, "4:1,0,4:+++-");
    pk_catalog_destroy(c);
    assert_true(ji >= 0 && jj >= 0 && jm >= 0);
    snprintf(args, sizeof args, "connect %s --quiet --between %ld,%ld", b4, ji, jj);
    int st = tu_run_cli(args, out, sizeof out);
    if (st != 0 || !strstr(out, " joined"))
        fail_msg("'%s': exit %d: %s", args, st, out);
    pk_network *n = open_net(b4);
    size_t n_path = pk_network_n_saddles(n);
    assert_true(n_path >= 2);
    /* the proved rows as edges: I reaches J, and through the intermediate */
    int reach[64] = {0};
    reach[ji] = 1;
    int used_m = 0;
    for (int pass = 0; pass < 8; pass++)
        for (size_t i = 0; i < n_path; i++) {
            pk_saddle_rec r;
            pk_network_get_saddle(n, i, &r, NULL);
            pk_move_kind k;
            int64_t a, b;
            assert_int_equal(pk_move_decode(r.move, &k, &a, &b, NULL), PK_OK);
            assert_int_equal(k, PK_MOVE_PATH);
            assert_int_equal(a, jj);
            assert_int_equal(r.minimum_from, ji);
            assert_string_equal(r.method, "neb");
            if (r.status != 0 || r.min_a < 0 || r.min_b < 0)
                continue;
            if (reach[r.min_a] || reach[r.min_b])
                reach[r.min_a] = reach[r.min_b] = 1;
            used_m |= r.min_a == jm || r.min_b == jm;
        }
    assert_true(reach[jj]);
    assert_true(used_m);
    pk_network_close(n);
    /* the second method: min-mode following from every single flip of the catalog */
    tu_cli_ok("connect %s --quiet%s", b4, "");
    check_saddles(b4); /* every minimum has its ln prod now (the single flips prove them) */
    n = open_net(b4);
    for (size_t i = 0; i < n_path; i++) {
        pk_saddle_rec r;
        pk_network_get_saddle(n, i, &r, NULL);
        if (r.status != 0)
            continue;
        int found = 0;
        for (size_t q = n_path; q < pk_network_n_saddles(n); q++) {
            pk_saddle_rec s2;
            pk_network_get_saddle(n, q, &s2, NULL);
            found |= s2.status == 0 && fabs(s2.energy - r.energy) <= 1e-10 * fabs(r.energy) &&
                     ((s2.min_a == r.min_a && s2.min_b == r.min_b) ||
                      (s2.min_a == r.min_b && s2.min_b == r.min_a));
        }
        if (!found)
            fail_msg("the band's saddle %zu (E %.15g, minima %lld and %lld) is not a single-flip "
                     "saddle",
                     i, r.energy, (long long)r.min_a, (long long)r.min_b);
    }
    size_t n_all = pk_network_n_saddles(n);
    pk_network_close(n);
    snprintf(args, sizeof args, "connect %s --quiet --between %ld,%ld", b4, ji, jj);
    assert_int_equal(tu_run_cli(args, out, sizeof out), 0);
    n = open_net(b4);
    assert_int_equal(pk_network_n_saddles(n), n_all); /* resumed: the same rows, none new */
    pk_network_close(n);
}

/* connect --moves single,pair,row killed by SIGKILL after its second row, then run again, stores
 * the same rows, bit for bit, as the uninterrupted run with 2 threads per evaluation. */
static void test_kill_resume(void **state)
{
    (void)state;
    char path[300];
    snprintf(path, sizeof path, "%s/k3.h5", dir);
    assert_int_equal(tu_copy_file(cat3, path), 0);
    const char *bin = getenv("PUCKER") ? getenv("PUCKER") : "./pucker";
    pid_t pid = fork();
    assert_true(pid >= 0);
    if (pid == 0) {
        execl(bin, bin, "connect", path, "--quiet", "--moves", "single,pair,row", (char *)NULL);
        _exit(127);
    }
    int killed = 0;
    for (int t = 0; t < 6000 && !killed; t++) { /* up to 60 s */
        struct timespec ts = {0, 10000000};
        nanosleep(&ts, NULL);
        pk_err err = {0, ""};
        pk_network *n = pk_network_open_read(path, &err);
        if (n && pk_network_n_saddles(n) >= 2) {
            kill(pid, SIGKILL);
            killed = 1;
        }
        pk_network_close(n);
        int st;
        if (!killed && waitpid(pid, &st, WNOHANG) == pid)
            fail_msg("connect ended before it could be killed");
    }
    assert_true(killed);
    int st;
    waitpid(pid, &st, 0);
    assert_true(WIFSIGNALED(st));
    pk_network *part = open_net(path);
    size_t n_part = pk_network_n_saddles(part);
    assert_true(n_part >= 2 && n_part < 13);
    pk_network_close(part);
    /* the killed writer's lock file stays (its flock died with it); the next writer takes it
     * over and removes it when it closes */
    char lock[320];
    snprintf(lock, sizeof lock, "%s.lock", path);
    assert_int_equal(access(lock, F_OK), 0);
    tu_cli_ok("connect %s --quiet --moves %s", path, "single,pair,row");
    assert_int_not_equal(access(lock, F_OK), 0);
    tu_assert_same_network(path, netm, "the network after the kill and resume");
}

/* A connect that ends removes its lock file, as the catalog's writer does (docs/robustness.md). */
static void test_lock_released(void **state)
{
    (void)state;
    const char *paths[] = {net3, netm, cat2};
    for (size_t i = 0; i < sizeof paths / sizeof paths[0]; i++) {
        char lock[320];
        snprintf(lock, sizeof lock, "%s.lock", paths[i]);
        if (access(lock, F_OK) == 0)
            fail_msg("%s left behind after connect ended", lock);
    }
}

/* Bad input: exit 2 with a message naming it, and the file byte for byte as it was. */
static void test_bad_input(void **state)
{
    (void)state;
    char bad[300], state_file[300], newer[300], out[1 << 14], args[1024];
    snprintf(bad, sizeof bad, "%s/bad.h5", dir);
    snprintf(newer, sizeof newer, "%s/newer.h5", dir);
    snprintf(state_file, sizeof state_file, "%s/state.h5", dir);
    /* a corrupted /saddles table: row 0 names minimum 99 of 4 */
    assert_int_equal(tu_copy_file(net3, bad), 0);
    hid_t f = H5Fopen(bad, H5F_ACC_RDWR, H5P_DEFAULT);
    assert_true(f >= 0);
    hid_t d = H5Dopen2(f, "/saddles", H5P_DEFAULT);
    hid_t t = H5Tcreate(H5T_COMPOUND, sizeof(int64_t));
    H5Tinsert(t, "min_a", 0, H5T_NATIVE_INT64);
    hsize_t off = 0, cnt = 1;
    hid_t fs = H5Dget_space(d), ms = H5Screate_simple(1, &cnt, NULL);
    H5Sselect_hyperslab(fs, H5S_SELECT_SET, &off, NULL, &cnt, NULL);
    int64_t v = 99;
    assert_true(H5Dwrite(d, t, ms, fs, H5P_DEFAULT, &v) >= 0);
    H5Sclose(fs);
    H5Sclose(ms);
    H5Tclose(t);
    H5Dclose(d);
    H5Fclose(f);
    /* a newer schema */
    assert_int_equal(tu_copy_file(cat3, newer), 0);
    f = H5Fopen(newer, H5F_ACC_RDWR, H5P_DEFAULT);
    int newer_schema = PK_CATALOG_SCHEMA_NETWORK + 1;
    assert_true(H5LTset_attribute_int(f, "/", "schema_version", &newer_schema, 1) >= 0);
    H5Fclose(f);
    /* a file of another kind: a relaxed state */
    snprintf(args, sizeof args, "relax --array 2,2 --hex 4 --quiet --save %s", state_file);
    assert_int_equal(tu_run_cli(args, out, sizeof out), 0);
    struct {
        const char *cmd, *file, *msg;
    } cases[] = {
        {"kinetics %s --T 0", net3, "--T"},
        {"kinetics %s --T -1", net3, "--T"},
        {"kinetics %s", net3, "--T is needed"},
        {"kinetics %s --T 0.01 --from 0 --to 9", net3, "no such minimum"},
        {"kinetics %s --T 0.01", bad, "row 0 is corrupted"},
        {"connect %s --quiet", bad, "row 0 is corrupted"},
        {"kinetics %s --T 0.01", newer, "newer"},
        {"connect %s --quiet", newer, "newer"},
        {"kinetics %s --T 0.01", state_file, "not a pucker catalog"},
        {"connect %s --quiet", state_file, "not a pucker catalog"},
        {"connect %s --quiet --moves single,wall", net3, "unknown move 'wall'"},
        {"connect %s --quiet --between 0,9", net3, "no minimum 9"},
        {"connect %s --quiet --between 2,2", net3, "the two minima are the same"},
        {"connect %s --quiet --between 0,1", state_file, "not a pucker catalog"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        size_t n0 = 0, n1 = 0;
        unsigned char *before = tu_slurp(cases[i].file, &n0);
        tu_subst(args, sizeof args, cases[i].cmd, cases[i].file);
        int st = tu_run_cli(args, out, sizeof out);
        if (st != 2 || !strstr(out, cases[i].msg))
            fail_msg("'%s': exit %d, want 2 and '%s'; got: %s", args, st, cases[i].msg, out);
        unsigned char *after = tu_slurp(cases[i].file, &n1);
        if (!before || !after || n0 != n1 || memcmp(before, after, n0) != 0)
            fail_msg("'%s' changed %s", args, cases[i].file);
        free(before);
        free(after);
    }
}

/* Schema 1 stays readable (an empty network), the upgrade keeps the schema-1 tables: pucker
 * catalog list prints the same before and after, and kinetics --json parses. */
static void test_schema(void **state)
{
    (void)state;
    pk_network *n = open_net(cat3);
    assert_int_equal(pk_network_n_saddles(n), 0);
    assert_int_equal(pk_network_n_minima(n), 4);
    pk_network_close(n);
    static char a[1 << 15], b[1 << 15];
    char args[600];
    snprintf(args, sizeof args, "catalog list %s | tail -n +2", cat3);
    assert_int_equal(tu_run_cli(args, a, sizeof a), 0);
    snprintf(args, sizeof args, "catalog list %s | tail -n +2", net3);
    assert_int_equal(tu_run_cli(args, b, sizeof b), 0);
    assert_string_equal(a, b);
    snprintf(args, sizeof args, "kinetics %s --T 0.01 --json", net3);
    assert_int_equal(tu_run_cli(args, a, sizeof a), 0);
    assert_non_null(strstr(a, "\"escape_time\""));
}

/* Disconnectivity graph of a random network of 12 minima and 20 saddles: two minima share a node at
 * level L exactly when the minimax path between them (the lowest possible highest saddle, brute
 * force by Floyd-Warshall) is below L; every node's minima are contiguous in x (a planar layout);
 * the leaves' x are a permutation of 0..n-1. Then pucker landscape on the (2,2) network. */
static void test_disconnectivity(void **state)
{
    (void)state;
    enum { N = 12, NE = 20 };
    uint64_t seed = 7;
    double e[N], mm[N][N];
    pk_dgraph_edge ed[NE];
    for (int j = 0; j < N; j++)
        e[j] = tu_rand(&seed);
    for (int i = 0; i < N; i++)
        for (int j = 0; j < N; j++)
            mm[i][j] = i == j ? e[i] : INFINITY;
    for (int k = 0; k < NE; k++) {
        size_t a = (size_t)((tu_rand(&seed) + 1.0) * 0.5 * N) % N, b = (a + 1 + (size_t)k) % N;
        double lv = fmax(e[a], e[b]) + 0.5 * (tu_rand(&seed) + 1.0);
        ed[k] = (pk_dgraph_edge){a, b, lv};
        mm[a][b] = mm[b][a] = fmin(mm[a][b], lv);
    }
    for (int k = 0; k < N; k++)
        for (int i = 0; i < N; i++)
            for (int j = 0; j < N; j++)
                mm[i][j] = fmin(mm[i][j], fmax(mm[i][k], mm[k][j]));
    pk_dgraph_opts o = pk_dgraph_opts_default();
    o.n_levels = 15;
    pk_err err = {0, ""};
    pk_dgraph *g = pk_dgraph_build(N, e, NE, ed, &o, &err);
    assert_non_null(g);
    int seen[N] = {0};
    for (int j = 0; j < N; j++) {
        double x = pk_dgraph_leaf_x(g, (size_t)j);
        assert_true(x >= 0 && x < N && x == floor(x));
        seen[(int)x]++;
    }
    for (int j = 0; j < N; j++)
        assert_int_equal(seen[j], 1);
    for (size_t v = 0; v < pk_dgraph_n_nodes(g); v++) {
        const pk_dgraph_node *nd = pk_dgraph_node_at(g, v);
        double L = pk_dgraph_level(g, nd->level);
        /* members: minima below L whose minimax to the lowest member is below L */
        size_t cnt = 0;
        double lo = INFINITY, hi = -INFINITY;
        for (int j = 0; j < N; j++)
            if (e[j] < L && mm[nd->lowest][j] < L) {
                cnt++;
                lo = fmin(lo, pk_dgraph_leaf_x(g, (size_t)j));
                hi = fmax(hi, pk_dgraph_leaf_x(g, (size_t)j));
            }
        assert_int_equal(cnt, nd->n_minima);
        assert_true(hi - lo + 1.0 == (double)cnt); /* contiguous: a planar drawing */
        if (nd->parent >= 0)
            assert_int_equal(pk_dgraph_node_at(g, (size_t)nd->parent)->level, nd->level - 1);
    }
    pk_dgraph_destroy(g);
    ed[0].e = e[ed[0].a] - 1.0; /* a saddle below its minimum */
    assert_null(pk_dgraph_build(N, e, NE, ed, &o, &err));
    assert_int_equal(err.code, PK_EINVAL);
    assert_non_null(strstr(err.msg, "saddle 0"));
    char svg[300], args[700], out[4096];
    snprintf(svg, sizeof svg, "%s/g.svg", dir);
    snprintf(args, sizeof args, "landscape %s --out %s", net3, svg);
    assert_int_equal(tu_run_cli(args, out, sizeof out), 0);
    size_t n = 0;
    unsigned char *b = tu_slurp(svg, &n);
    assert_non_null(b);
    assert_true(n > 100 && memcmp(b, "<svg", 4) == 0 && strstr((char *)b, "</svg>"));
    free(b);
    snprintf(args, sizeof args, "landscape %s --out %s/g.pdf", net3, dir);
    assert_int_equal(tu_run_cli(args, out, sizeof out), 2);
    assert_non_null(strstr(out, "only SVG or PNG"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_saddles_valid),
        cmocka_unit_test(test_detailed_balance),
        cmocka_unit_test(test_two_state),
        cmocka_unit_test(test_kill_resume),
        cmocka_unit_test(test_bad_input),
        cmocka_unit_test(test_schema),
        cmocka_unit_test(test_disconnectivity),
        cmocka_unit_test(test_mfpt_vs_kmc),
        cmocka_unit_test(test_move_codes),
        cmocka_unit_test(test_pair_row_moves),
        cmocka_unit_test(test_grow),
        cmocka_unit_test(test_between),
        cmocka_unit_test(test_lock_released),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
