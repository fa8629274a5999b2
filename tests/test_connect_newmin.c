/* New minima found by pucker connect (issue 14): a proved minimum on a side of a saddle that is
 * no catalog minimum is appended to the catalog with its record and proof, named by its origin
 * (start key "connect:S:a|b"), and later searches match it. The catalog: the zigzag state of the
 * triangular (2,2) array at gamma 40 alone (pucker candidates --states zigzag --own-cells, one
 * minimum on its 4-impurity cell), whose single flips lead to states outside it (~2 s of CPU for
 * the whole run). Every check works on copies in a temporary directory. */
#include "testutil.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <hdf5.h>
#include <hdf5_hl.h>

#include "explorer/network_internal.h"
#include "pucker/catalog.h"
#include "pucker/energy.h"
#include "pucker/hessian.h"
#include "pucker/network.h"
#include "pucker/spins.h"
#include "pucker/supercell.h"

static char dir[256], zz[300], follow[300], nofollow[300];

static int setup(void **state)
{
    (void)state;
    if (tu_tmpdir_create(dir, sizeof dir, "newmin") != 0)
        return -1;
    snprintf(zz, sizeof zz, "%s/zigzag.h5", dir);
    snprintf(follow, sizeof follow, "%s/follow.h5", dir);
    snprintf(nofollow, sizeof nofollow, "%s/nofollow.h5", dir);
    tu_cli_ok("candidates --array 2,2 --gamma 40 --states zigzag --own-cells --threads 1 "
              "--quiet --catalog %s",
              zz);
    if (tu_copy_file(zz, follow) != 0 || tu_copy_file(zz, nofollow) != 0)
        return -1;
    tu_cli_ok("connect %s --quiet%s", follow, "");
    tu_cli_ok("connect %s --quiet%s", nofollow, " --no-follow");
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    return tu_tmpdir_remove(dir);
}

static pk_catalog *open_cat(const char *path)
{
    pk_err err = {0, ""};
    pk_catalog *c = pk_catalog_open_read(path, &err);
    if (!c)
        fail_msg("%s: %s", path, err.msg);
    return c;
}

static pk_network *open_net(const char *path)
{
    pk_err err = {0, ""};
    pk_network *n = pk_network_open_read(path, &err);
    if (!n)
        fail_msg("%s: %s", path, err.msg);
    return n;
}

/* The origin of minimum j: its first record's start key "connect:S:a|b" (row S, side 0/1), or
 * row -1 for a minimum of the run that made the catalog. */
static long origin(pk_catalog *c, size_t j, int *side)
{
    pk_catalog_minimum mn;
    pk_catalog_entry e;
    assert_int_equal(pk_catalog_get_minimum(c, j, &mn, NULL), PK_OK);
    assert_int_equal(pk_catalog_get_record(c, mn.record, &e, NULL), PK_OK);
    long s = -1;
    char k = 0;
    if (strncmp(e.start_key, "connect:", 8) != 0)
        return -1;
    assert_int_equal(sscanf(e.start_key, "connect:%ld:%c", &s, &k), 2);
    assert_true(k == 'a' || k == 'b');
    *side = k == 'b';
    return s;
}

/* Every minimum added by connect: found by the side its key names, a proved minimum of its own
 * (energy, gradient and Hessian recomputed here from its stored coordinates), its pattern's key,
 * and its ln prod; no two minima of the catalog one state by the catalog's rule; and every
 * proved side below its saddle is a catalog minimum now. Returns the number added. */
static size_t check_new_minima(const char *path)
{
    pk_catalog *c = open_cat(path);
    pk_network *n = open_net(path);
    const pk_catalog_params *p = pk_catalog_get_params(c);
    size_t n_min = pk_catalog_n_minima(c), n_added = 0;
    assert_int_equal(pk_network_n_minima(n), n_min);
    for (size_t j = 0; j < n_min; j++) {
        int side = -1;
        long s = origin(c, j, &side);
        if (s < 0)
            continue;
        n_added++;
        /* -- the row that found it names it on that side -- */
        assert_true((size_t)s < pk_network_n_saddles(n));
        pk_saddle_rec r;
        assert_int_equal(pk_network_get_saddle(n, (size_t)s, &r, NULL), PK_OK);
        assert_int_equal(r.status, 0);
        assert_int_equal(side ? r.min_b : r.min_a, (int64_t)j);
        assert_int_equal(side ? r.index_exact_b : r.index_exact_a, 1);
        /* -- its record -- */
        pk_catalog_minimum mn;
        pk_catalog_entry e;
        assert_int_equal(pk_catalog_get_minimum(c, j, &mn, NULL), PK_OK);
        assert_int_equal(pk_catalog_get_record(c, mn.record, &e, NULL), PK_OK);
        assert_int_equal(e.status, PK_REC_OK);
        assert_int_equal(e.is_minimum, 1);
        assert_int_equal(e.n_negative, 0);
        /* the side's energy as the row stored it, per impurity (the same double: exact) */
        double e_side = side ? r.energy_b : r.energy_a;
        assert_true(e.energy == e_side);
        pk_model *m = pk_catalog_record_model(c, mn.record, NULL);
        assert_non_null(m);
        size_t nd = pk_model_n_dof(m), ni = pk_model_n_impurities(m);
        assert_int_equal(e.n_dof, nd);
        double *x = malloc(nd * sizeof *x), *g = malloc(nd * sizeof *g);
        assert_true(x && g);
        assert_int_equal(pk_catalog_read_coords(c, mn.record, x, nd, NULL), PK_OK);
        /* -- the proof again, from the stored state -- */
        pk_evaluator *ev = pk_evaluator_create(m, NULL);
        assert_non_null(ev);
        double en = pk_energy_eval(ev, x, g, NULL), gmax = 0;
        for (size_t i = 0; i < nd; i++)
            gmax = fmax(gmax, fabs(g[i]));
        /* the same function of the same doubles: round-off of the sum only */
        assert_close(en, e.energy, 1e-12, 0);
        /* an ok record is a stationary point at the catalog's relaxation tolerance (its
           grad_tol, 1e-9); the descent's Newton stops at 1e-10 */
        if (!(gmax <= p->grad_tol))
            fail_msg("minimum %zu: max |grad| %.3g > %.3g", j, gmax, p->grad_tol);
        pk_hessian *h = pk_hessian_create(m, NULL);
        assert_non_null(h);
        pk_hessian_opts ho = pk_hessian_opts_default();
        pk_hessian_result hr;
        assert_int_equal(pk_hessian_check(h, x, &ho, &hr, NULL, NULL, NULL), PK_OK);
        assert_int_equal(hr.is_minimum, 1);
        /* -- its key is its pattern's -- */
        signed char *sp = malloc(ni + 1);
        char *key = malloc(pk_pattern_key_cap(ni));
        assert_true(sp && key);
        assert_int_equal(strlen(e.final_pattern), ni);
        for (size_t q = 0; q < ni; q++)
            sp[q] = e.final_pattern[q] == '+' ? 1 : e.final_pattern[q] == '-' ? -1 : 0;
        assert_int_equal(pk_pattern_key(m, sp, key, pk_pattern_key_cap(ni), NULL), PK_OK);
        assert_string_equal(key, e.final_key);
        /* -- its ln prod: the side's, stored once -- */
        pk_minimum_rec mr;
        assert_int_equal(pk_network_get_minimum(n, j, &mr, NULL), PK_OK);
        assert_int_equal(mr.done, 1);
        assert_true(mr.ln_prod_positive == (side ? r.ln_prod_b : r.ln_prod_a));
        free(sp);
        free(key);
        pk_hessian_destroy(h);
        pk_evaluator_destroy(ev);
        pk_model_destroy(m);
        free(x);
        free(g);
    }
    /* -- no two minima one state by the catalog's own rule (key, energy per impurity) -- */
    for (size_t a = 0; a < n_min; a++)
        for (size_t b = a + 1; b < n_min; b++) {
            pk_catalog_minimum ma, mb;
            pk_catalog_entry ea, eb;
            pk_catalog_get_minimum(c, a, &ma, NULL);
            pk_catalog_get_minimum(c, b, &mb, NULL);
            pk_catalog_get_record(c, ma.record, &ea, NULL);
            pk_catalog_get_record(c, mb.record, &eb, NULL);
            double tol = p->dedup_atol + p->dedup_rtol * fmax(fabs(ma.energy_per_impurity),
                                                              fabs(mb.energy_per_impurity));
            if (strcmp(ea.final_key, eb.final_key) == 0 &&
                fabs(ma.energy_per_impurity - mb.energy_per_impurity) <= tol)
                fail_msg("minima %zu and %zu are one state (%s)", a, b, ea.final_key);
        }
    /* -- every proved side below its saddle is named -- */
    for (size_t i = 0; i < pk_network_n_saddles(n); i++) {
        pk_saddle_rec r;
        pk_network_get_saddle(n, i, &r, NULL);
        if (r.status != 0)
            continue;
        if (r.index_exact_a && r.barrier_a >= 0)
            assert_true(r.min_a >= 0);
        if (r.index_exact_b && r.barrier_b >= 0)
            assert_true(r.min_b >= 0);
    }
    pk_network_close(n);
    pk_catalog_destroy(c);
    return n_added;
}

/* The run with its new minima followed: the zigzag cell's flips reach states outside the
 * one-minimum catalog, each added with its proof; the moves of every minimum (added ones
 * included) are searched. */
static void test_follow(void **state)
{
    (void)state;
    size_t added = check_new_minima(follow);
    assert_true(added >= 1);
    pk_catalog *c = open_cat(follow);
    pk_network *n = open_net(follow);
    size_t n_min = pk_catalog_n_minima(c);
    assert_int_equal(n_min, 1 + added);
    /* the moves of every minimum are searched: each has rows (each has an impurity to flip, none
       of these states is flat) */
    for (size_t j = 0; j < n_min; j++) {
        int has = 0;
        for (size_t i = 0; i < pk_network_n_saddles(n); i++) {
            pk_saddle_rec r;
            pk_network_get_saddle(n, i, &r, NULL);
            has |= r.minimum_from == (int64_t)j;
        }
        if (!has)
            fail_msg("minimum %zu (of %zu) was not searched from", j, n_min);
    }
    pk_network_close(n);
    pk_catalog_destroy(c);
}

/* --no-follow: the rows of the start minimum alone, the same bits as the first pass of the
 * followed run, and the same minima added by them. */
static void test_no_follow(void **state)
{
    (void)state;
    size_t added = check_new_minima(nofollow);
    assert_true(added >= 1);
    pk_network *a = open_net(nofollow), *b = open_net(follow);
    assert_true(pk_network_n_saddles(a) < pk_network_n_saddles(b));
    for (size_t i = 0; i < pk_network_n_saddles(a); i++) {
        pk_saddle_rec ra, rb;
        pk_network_get_saddle(a, i, &ra, NULL);
        pk_network_get_saddle(b, i, &rb, NULL);
        assert_int_equal(ra.minimum_from, 0);
        assert_memory_equal(&ra, &rb, sizeof ra);
    }
    pk_network_close(a);
    pk_network_close(b);
    pk_catalog *ca = open_cat(nofollow), *cb = open_cat(follow);
    for (size_t j = 0; j < pk_catalog_n_minima(ca); j++) {
        pk_catalog_minimum ma, mb;
        assert_int_equal(pk_catalog_get_minimum(ca, j, &ma, NULL), PK_OK);
        assert_int_equal(pk_catalog_get_minimum(cb, j, &mb, NULL), PK_OK);
        assert_true(ma.energy_per_impurity == mb.energy_per_impurity);
    }
    pk_catalog_destroy(ca);
    pk_catalog_destroy(cb);
}

/* Later searches match an added minimum: connect run again on the followed catalog searches
 * nothing and adds nothing; on the --no-follow one it searches the added minima's moves and
 * ends on the followed run's network, minima and ln prod (matched, not added twice). */
static void test_later_runs(void **state)
{
    (void)state;
    char again[300], out[4096], args[512];
    snprintf(again, sizeof again, "%s/again.h5", dir);
    assert_int_equal(tu_copy_file(nofollow, again), 0);
    snprintf(args, sizeof args, "connect %s --quiet", again);
    assert_int_equal(tu_run_cli_stdout(args, out, sizeof out), 0);
    tu_assert_same_network(again, follow, "the --no-follow run continued");
    pk_catalog *ca = open_cat(again), *cb = open_cat(follow);
    assert_int_equal(pk_catalog_n_minima(ca), pk_catalog_n_minima(cb));
    assert_int_equal(pk_catalog_n_records(ca), pk_catalog_n_records(cb));
    pk_catalog_destroy(ca);
    pk_catalog_destroy(cb);
    snprintf(args, sizeof args, "connect %s --quiet", follow);
    assert_int_equal(tu_run_cli_stdout(args, out, sizeof out), 0);
    if (!strstr(out, "0 searched now") || !strstr(out, "0 new minima added"))
        fail_msg("a second run searched or added: %s", out);
}

/* --threads 2 splits each evaluation: the same rows and the same catalog minima. */
static void test_threads(void **state)
{
    (void)state;
    char t2[300];
    snprintf(t2, sizeof t2, "%s/t2.h5", dir);
    assert_int_equal(tu_copy_file(zz, t2), 0);
    tu_cli_ok("connect %s --quiet --threads 2%s", t2, "");
    tu_assert_same_network(t2, follow, "--threads 2");
    pk_catalog *ca = open_cat(t2), *cb = open_cat(follow);
    assert_int_equal(pk_catalog_n_minima(ca), pk_catalog_n_minima(cb));
    for (size_t j = 0; j < pk_catalog_n_minima(ca); j++) {
        pk_catalog_minimum ma, mb;
        pk_catalog_get_minimum(ca, j, &ma, NULL);
        pk_catalog_get_minimum(cb, j, &mb, NULL);
        assert_true(ma.energy_per_impurity == mb.energy_per_impurity);
    }
    pk_catalog_destroy(ca);
    pk_catalog_destroy(cb);
}

/* A network of schema 3 (before minima could be added: /minima_ln_prod has exactly one row per
 * minimum) still reads, and connect continues it to the network of an uninterrupted run; and
 * enumerate --resume on a connected catalog (refused before) keeps its network. The catalog: the
 * (2,2) array at gamma 60 with up to 2 impurities per cell (2 moves). */
static void test_old_networks(void **state)
{
    (void)state;
    char full[300], part[300], ref[300];
    snprintf(full, sizeof full, "%s/en_full.h5", dir);
    snprintf(part, sizeof part, "%s/en_part.h5", dir);
    snprintf(ref, sizeof ref, "%s/en_ref.h5", dir);
    tu_enumerate_22(full, 2);
    assert_int_equal(tu_copy_file(full, part), 0);
    tu_cli_ok("connect %s --quiet%s", full, "");
    tu_cli_ok("connect %s --quiet%s", part, " --max-searches 1");
    hid_t f = H5Fopen(part, H5F_ACC_RDWR, H5P_DEFAULT);
    assert_true(f >= 0);
    int three = PK_CATALOG_SCHEMA_NETWORK_MIN;
    assert_true(H5LTset_attribute_int(f, "/", "schema_version", &three, 1) >= 0);
    hsize_t lm = 0;
    hid_t d = H5Dopen2(f, "/minima_ln_prod", H5P_DEFAULT), sp = H5Dget_space(d);
    H5Sget_simple_extent_dims(sp, &lm, NULL);
    H5Sclose(sp);
    H5Dclose(d);
    H5Fclose(f);
    pk_network *n = open_net(part);
    assert_int_equal(pk_network_n_saddles(n), 1);
    assert_int_equal(lm, pk_network_n_minima(n)); /* the layout schema 3 wrote */
    pk_network_close(n);
    tu_cli_ok("connect %s --quiet%s", part, "");
    tu_assert_same_network(part, full, "a schema-3 network continued");
    /* enumerate --resume with the catalog's own parameters: nothing to relax; the catalog is
       rewritten on close with its network */
    assert_int_equal(tu_copy_file(full, ref), 0);
    tu_cli_ok("enumerate --array 2,2 --gamma 60 --max-impurities 2 --method lbfgs --polish "
              "--threads 1 --quiet --resume --catalog %s",
              full);
    tu_assert_same_network(full, ref, "enumerate --resume on a connected catalog");
}

/* A run killed between the two writes of a commit that adds a minimum (the catalog's record is
 * durable, the saddle row that found it is not, nor the minimum's ln prod), made exactly: a run
 * stopped after S searches, then the minimum that row S of the uninterrupted run added appended
 * as connect appends it. Run again, the search of row S finds it in the catalog (not added
 * twice), stores its ln prod, and the run ends on the uninterrupted run's network and minima.
 * With --no-follow, so that no search from the minimum stores its ln prod instead. */
static void test_commit_window(void **state)
{
    (void)state;
    pk_catalog *ref = open_cat(nofollow);
    long s_row = -1;
    size_t m_new = 0;
    for (size_t j = 0; j < pk_catalog_n_minima(ref) && s_row < 0; j++) {
        int side;
        s_row = origin(ref, j, &side);
        m_new = j;
    }
    assert_true(s_row >= 0);
    char win[300];
    snprintf(win, sizeof win, "%s/window.h5", dir);
    assert_int_equal(tu_copy_file(zz, win), 0);
    if (s_row > 0)
        tu_cli_ok("connect %s --quiet --no-follow --max-searches %ld", win, s_row);
    /* -- minimum m_new as the commit of row s_row appended it -- */
    pk_catalog_minimum mn;
    pk_catalog_entry e;
    assert_int_equal(pk_catalog_get_minimum(ref, m_new, &mn, NULL), PK_OK);
    assert_int_equal(pk_catalog_get_record(ref, mn.record, &e, NULL), PK_OK);
    pk_model *m = pk_catalog_record_model(ref, mn.record, NULL);
    assert_non_null(m);
    size_t ni = e.n_impurities, nd = e.n_dof;
    double *x = malloc(nd * sizeof *x), *hz = malloc(3 * ni * sizeof *hz);
    assert_true(x && hz);
    assert_int_equal(pk_catalog_read_coords(ref, mn.record, x, nd, NULL), PK_OK);
    for (size_t q = 0; q < ni; q++) {
        hz[q] = e.impurities[q].height;
        hz[ni + q] = e.impurities[q].e_stretch;
        hz[2 * ni + q] = e.impurities[q].e_bend;
    }
    pk_catalog_record rec = pk_catalog_record_default();
    rec.start_key = e.start_key;
    rec.initial_pattern = e.initial_pattern;
    rec.final_pattern = e.final_pattern;
    rec.final_key = e.final_key;
    rec.method = e.method;
    rec.status = PK_REC_OK;
    rec.relax.energy = e.energy;
    rec.relax.parts.stretch = e.e_stretch;
    rec.relax.parts.bend = e.e_bend;
    rec.relax.max_grad = e.max_grad;
    rec.relax.stop = PK_STOP_CONVERGED;
    rec.obs.rms_height = e.rms_height;
    rec.obs.area = e.area;
    rec.obs.delta_area = e.delta_area;
    rec.heights = hz;
    rec.imp_stretch = hz + ni;
    rec.imp_bend = hz + 2 * ni;
    rec.is_minimum = e.is_minimum;
    rec.lowest_eigenvalue = e.lowest_eigenvalue;
    rec.n_negative = e.n_negative;
    rec.seed = e.seed;
    rec.x = x;
    pk_err err = {0, ""};
    pk_network *n = pk_network_open(win, 0, 0, &err);
    if (!n)
        fail_msg("%s", err.msg);
    assert_int_equal(pk_network_n_saddles(n), (size_t)s_row);
    pk_catalog_added added;
    if (pk_network_add_minima(n, m, &rec, 1, &added, &err) != PK_OK)
        fail_msg("%s", err.msg);
    assert_int_equal(added.minimum, (long)m_new);
    assert_int_equal(added.is_new_minimum, 1);
    pk_minimum_rec mr;
    assert_int_equal(pk_network_get_minimum(n, m_new, &mr, NULL), PK_OK);
    assert_int_equal(mr.done, 0); /* the ln prod comes with the row */
    pk_network_close(n);
    pk_catalog_destroy(ref);
    pk_model_destroy(m);
    free(x);
    free(hz);
    /* -- run again -- */
    tu_cli_ok("connect %s --quiet%s", win, " --no-follow");
    tu_assert_same_network(win, nofollow, "the run after a kill inside a commit");
    pk_catalog *a = open_cat(win), *b = open_cat(nofollow);
    assert_int_equal(pk_catalog_n_records(a), pk_catalog_n_records(b));
    assert_int_equal(pk_catalog_n_minima(a), pk_catalog_n_minima(b));
    pk_catalog_destroy(a);
    pk_catalog_destroy(b);
    check_new_minima(win);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_follow),       cmocka_unit_test(test_no_follow),
        cmocka_unit_test(test_later_runs),   cmocka_unit_test(test_threads),
        cmocka_unit_test(test_old_networks), cmocka_unit_test(test_commit_window),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
