/* Tests of the basin-hopping search (search.h): on a small cell it meets the exhaustive answer
 * (every sign pattern of the cell relaxed and proved here, independently of the search), its
 * results do not depend on the thread count, a resumed run replays the catalog and continues the
 * same trajectory, and bad input is refused with messages naming it. */
#include "testutil.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pucker/catalog.h"
#include "pucker/hessian.h"
#include "pucker/search.h"
#include "pucker/spins.h"

static char dir[64];

static int setup(void **state)
{
    (void)state;
    snprintf(dir, sizeof dir, "/tmp/pucker-search-XXXXXX");
    return mkdtemp(dir) ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    return system(cmd) == 0 ? 0 : -1;
}

/* The (4,4) triangular array at gamma = 20 on the 8-impurity cell with HNF (2, 0, 4) (2 b1,
 * 4 b2 in host components): zigzag, striped and double-striped fit it. */
static pk_search_opts small_opts(void)
{
    pk_search_opts o = pk_search_opts_default();
    o.lattice = PK_LATTICE_TRI;
    o.array_n = o.array_m = 4;
    o.params.eps = 0.1;
    o.params.k = 1.0;
    o.params.kappa_tilde =
        pk_kappa_tilde_for_gamma(PK_LATTICE_TRI, 0.1, 1.0, 20.0, PK_OMEGA0_LINEAR);
    /* b1 = 4 a1 + 4 a2, b2 = -4 a1 + 8 a2 (b1 turned by 60 degrees) */
    o.cell = (pk_cell){8, 8, -16, 32};
    o.budget = 14;
    return o;
}

/* The lowest proved minimum over every sign pattern of the cell with impurity 0 up (the flip
 * z -> -z maps the others onto these): each relaxed from the explorer's initial state with the
 * search's relaxation options, proved with the Hessian. Returns the energy per impurity and its
 * canonical key, and the number of distinct start patterns (canonical keys) in *n_distinct. */
static double brute_force(const pk_search_opts *o, char *key, size_t cap, size_t *n_distinct)
{
    pk_err err;
    pk_impurities imp = {PK_IMP_ARRAY, o->array_n, o->array_m, 0, NULL};
    pk_model *m = pk_model_create(o->lattice, &o->cell, &imp, &o->params, &err);
    assert_non_null(m);
    size_t n = pk_model_n_impurities(m), nd = pk_model_n_dof(m);
    assert_int_equal(n, 8);
    pk_hessian *h = pk_hessian_create(m, &err);
    assert_non_null(h);
    double *x = malloc(nd * sizeof *x), *heights = malloc(n * sizeof *heights);
    pk_ws_cells *ws = pk_ws_cells_create(m, &err);
    signed char s[8], fin[8];
    char k[64], seen[128][64];
    size_t n_seen = 0;
    double best = INFINITY;
    for (unsigned bits = 0; bits < (1u << (n - 1)); bits++) {
        s[0] = 1;
        for (size_t q = 1; q < n; q++)
            s[q] = (bits >> (q - 1)) & 1 ? -1 : 1;
        assert_int_equal(pk_pattern_key(m, s, k, sizeof k, &err), PK_OK);
        int dup = 0;
        for (size_t i = 0; i < n_seen && !dup; i++)
            dup = strcmp(seen[i], k) == 0;
        if (dup)
            continue;
        snprintf(seen[n_seen++], sizeof seen[0], "%s", k);
        pk_model_reference_state(m, x);
        pk_spins_apply(m, s, o->dz, x);
        pk_relax_result rr;
        assert_int_equal(pk_relax(m, x, &o->relax, &rr, &err), PK_OK);
        if (rr.stop != PK_STOP_CONVERGED)
            continue;
        pk_hessian_opts ho = pk_hessian_opts_default();
        pk_hessian_result hr;
        assert_int_equal(pk_hessian_check(h, x, &ho, &hr, NULL, NULL, &err), PK_OK);
        if (!hr.is_minimum)
            continue;
        pk_observables ob;
        assert_int_equal(pk_observe(m, ws, x, &ob, heights, NULL, NULL, &err), PK_OK);
        pk_classify_opts co = pk_classify_opts_default();
        pk_classify_result cr;
        char fk[64];
        assert_int_equal(pk_spins_classify(m, heights, s, &co, fin, NULL, fk, sizeof fk, &cr, &err),
                         PK_OK);
        if (rr.energy / (double)n < best) {
            best = rr.energy / (double)n;
            snprintf(key, cap, "%s", fk);
        }
    }
    *n_distinct = n_seen;
    free(x);
    free(heights);
    pk_ws_cells_destroy(ws);
    pk_hessian_destroy(h);
    pk_model_destroy(m);
    return best;
}

static void run_search(const pk_search_opts *o, pk_catalog *cat, pk_search_best *b,
                       pk_search_stats *st, char *key, size_t cap)
{
    pk_err err;
    pk_search *s = pk_search_create(o, cat, &err);
    if (!s)
        fail_msg("pk_search_create: %s", err.msg);
    if (pk_search_run(s, &err) != PK_OK)
        fail_msg("pk_search_run: %s", err.msg);
    pk_search_get_best(s, b);
    pk_search_get_stats(s, st);
    snprintf(key, cap, "%s", b->key);
    /* the strings of b are the search's: keep copies, drop the rest */
    static char name[48];
    snprintf(name, sizeof name, "%s", b->state_name);
    b->state_name = name;
    b->key = b->pattern = NULL;
    pk_search_destroy(s);
}

/* The search on the small cell finds the brute-force ground state for every seed tried, with
 * fewer relaxations than the brute force needs. */
static void test_meets_enumeration(void **state)
{
    (void)state;
    pk_search_opts o = small_opts();
    char want_key[64];
    size_t n_distinct;
    double want = brute_force(&o, want_key, sizeof want_key, &n_distinct);
    assert_true(isfinite(want));
    /* the brute force's answer is the state the paper conjectures, zigzag, here */
    assert_string_equal(want_key, "4:1,1,4:++--");
    for (unsigned long seed = 1; seed <= 3; seed++) {
        o.seed = seed;
        pk_search_best b;
        pk_search_stats st;
        char key[256];
        run_search(&o, NULL, &b, &st, key, sizeof key);
        assert_true(b.found);
        if (strcmp(key, want_key) != 0)
            fail_msg("seed %lu: search found %s (%.17g), brute force %s (%.17g)", seed, key,
                     b.energy_per_impurity, want_key, want);
        /* the same minimum relaxed from two starts: both stop at max |grad| < 1e-9, which moves
           the energy by O(grad^2 / lambda_min), far below 1e-12 per impurity; the gap to the
           runner-up on this cell is ~3e-6 (catalog/tri_4_4_g20_enum) */
        assert_close(b.energy_per_impurity, want, 0, 1e-12);
        assert_true(b.found_at <= st.n_relaxations);
        assert_true(st.n_relaxations <= o.budget);
        assert_true(st.n_relaxations < n_distinct); /* cheaper than the brute force */
        assert_string_equal(b.state_name, "zigzag");
    }
}

/* Training data seed the model but are not results: a training state counts among the search's
 * minima once the search relaxes it itself (then with its own energy). */
static void test_training(void **state)
{
    (void)state;
    pk_err err;
    pk_search_opts o = small_opts();
    o.model_min = 3;
    pk_search *s = pk_search_create(&o, NULL, &err);
    assert_non_null(s);
    /* training inputs only (no expected values): zigzag and +++--- as the committed
       enumeration catalog/tri_4_4_g20_enum.h5 has them, striped as a relaxation gave it, and a
       round number for a 3-site pattern, which cannot be laid on this 8-site cell */
    assert_int_equal(pk_search_add_training(s, "4:1,1,4:++--", 0.01659906189696921, &err), PK_OK);
    assert_int_equal(pk_search_add_training(s, "6:1,2,6:+++---", 0.01660213208016308, &err), PK_OK);
    assert_int_equal(pk_search_add_training(s, "2:1,0,2:+-", 0.0166080099302931, &err), PK_OK);
    assert_int_equal(pk_search_add_training(s, "3:1,0,3:++-", 0.0166, &err), PK_OK);
    assert_int_equal(pk_search_add_training(s, "bad", 0.0166, &err), PK_EINVAL);
    assert_int_equal(pk_search_run(s, &err), PK_OK);
    pk_search_stats st;
    pk_search_best b;
    pk_search_get_stats(s, &st);
    pk_search_get_best(s, &b);
    assert_true(st.n_fits > 0);
    assert_string_equal(b.key, "4:1,1,4:++--");
    int listed = 0;
    for (size_t i = 0; i < st.n_minima; i++) {
        const char *key;
        double e;
        assert_int_equal(pk_search_minimum(s, i, &key, &e, &err), PK_OK);
        if (strcmp(key, b.key) == 0) {
            listed = 1;
            assert_true(e == b.energy_per_impurity);
        }
        assert_string_not_equal(key, "3:1,0,3:++-"); /* uud does not fit the cell */
    }
    assert_true(listed);
    assert_int_equal(pk_search_minimum(s, st.n_minima, NULL, NULL, &err), PK_EINVAL);
    pk_search_destroy(s);
}

/* The long-range term in the search's model: its kernel is at the search's own gamma (20 here,
 * set through kappa_tilde), so its column equals the one `pucker fit` builds from the catalog
 * the search writes (gamma from pk_search_catalog_params) and differs from the column at another
 * gamma; with it the search still meets the brute-force ground state of the cell (zigzag). */
static void test_fourier_model(void **state)
{
    (void)state;
    pk_err err;
    pk_search_opts o = small_opts();
    o.model_min = 3;
    o.model_spec = (pk_cluster_spec){2.0, 0.0};
    o.model_fourier = pk_cluster_fourier_opts_default();
    o.model_fourier.enabled = 1; /* n 0: the host zone; gamma 0: the search's own */
    pk_search *s = pk_search_create(&o, NULL, &err);
    if (!s)
        fail_msg("%s", err.msg);
    int has_fit = 1;
    const pk_cluster_set *cs = pk_search_model(s, NULL, &has_fit);
    assert_non_null(cs);
    assert_int_equal(has_fit, 0);
    size_t no = pk_cluster_set_n_orbits(cs);
    assert_true(pk_cluster_set_orbit(cs, no - 1)->is_fourier);
    assert_int_equal(pk_cluster_set_fourier_n(cs), 4); /* sqrt(48/3): tri (4,4), docs/cluster.md */
    pk_catalog_params cp = pk_search_catalog_params(&o, PK_OMEGA0_LINEAR);
    /* kappa_tilde was made from gamma = 20 (small_opts): the catalog's gamma is 20 to round-off */
    assert_close(cp.gamma, 20.0, 1e-12, 0);
    assert_non_null(strstr(cp.settings, "fourier=0"));
    pk_superlattice sl;
    assert_int_equal(pk_superlattice_init(PK_LATTICE_TRI, 4, 4, &sl, &err), PK_OK);
    pk_cluster_spec sp = {2.0, 0.0};
    pk_cluster_fourier_opts fo = pk_cluster_fourier_opts_default();
    fo.enabled = 1;
    fo.gamma = cp.gamma; /* what pucker fit gives the term: the catalog's gamma */
    pk_cluster_set *fit_cs = pk_cluster_set_create_fourier(&sl, &sp, &fo, &err);
    fo.gamma = 40.0;
    pk_cluster_set *other = pk_cluster_set_create_fourier(&sl, &sp, &fo, &err);
    assert_non_null(fit_cs);
    assert_non_null(other);
    assert_int_equal(pk_cluster_set_n_orbits(fit_cs), no);
    const char *keys[] = {"4:1,1,4:++--", "2:1,0,2:+-", "6:1,2,6:+++---", "8:1,3,8:++++----"};
    for (size_t i = 0; i < sizeof keys / sizeof keys[0]; i++) {
        double f[PK_CLUSTER_MAX_ORBITS], g[PK_CLUSTER_MAX_ORBITS], h[PK_CLUSTER_MAX_ORBITS];
        assert_int_equal(pk_cluster_features_key(cs, keys[i], f, NULL, &err), PK_OK);
        assert_int_equal(pk_cluster_features_key(fit_cs, keys[i], g, NULL, &err), PK_OK);
        assert_int_equal(pk_cluster_features_key(other, keys[i], h, NULL, &err), PK_OK);
        for (size_t k = 0; k < no; k++)
            assert_close(f[k], g[k], 1e-13, 0); /* the same kernel: equal to round-off */
        /* the dilational part of V is linear in gamma and does not vanish on these patterns */
        if (!(fabs(f[no - 1] - h[no - 1]) > 1e-6 * fabs(f[no - 1])))
            fail_msg("%s: the term at gamma 20 (%g) equals the one at 40 (%g)", keys[i], f[no - 1],
                     h[no - 1]);
    }
    pk_cluster_set_destroy(fit_cs);
    pk_cluster_set_destroy(other);
    /* training inputs as in test_training */
    assert_int_equal(pk_search_add_training(s, "4:1,1,4:++--", 0.01659906189696921, &err), PK_OK);
    assert_int_equal(pk_search_add_training(s, "6:1,2,6:+++---", 0.01660213208016308, &err), PK_OK);
    assert_int_equal(pk_search_add_training(s, "2:1,0,2:+-", 0.0166080099302931, &err), PK_OK);
    assert_int_equal(pk_search_run(s, &err), PK_OK);
    pk_search_stats st;
    pk_search_best b;
    pk_search_get_stats(s, &st);
    pk_search_get_best(s, &b);
    assert_true(st.n_fits > 0);
    pk_search_model(s, NULL, &has_fit);
    assert_int_equal(has_fit, 1);
    assert_string_equal(b.key, "4:1,1,4:++--"); /* brute_force's answer (test_meets_enumeration) */
    pk_search_destroy(s);
    /* a bad truncation is refused by the check */
    o.model_fourier.n = PK_CLUSTER_MAX_FOURIER_N + 1;
    assert_int_equal(pk_search_opts_check(&o, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "fourier"));
}

/* One or two threads: the same trajectory (every statistic and the best state). */
static void test_threads(void **state)
{
    (void)state;
    pk_search_opts o = small_opts();
    o.seed = 5;
    o.model_min = 6; /* let the model propose within the small budget */
    pk_search_best b1, b2;
    pk_search_stats s1, s2;
    char k1[256], k2[256];
    run_search(&o, NULL, &b1, &s1, k1, sizeof k1);
    o.n_threads = 2;
    run_search(&o, NULL, &b2, &s2, k2, sizeof k2);
    assert_string_equal(k1, k2);
    assert_true(b1.energy == b2.energy);
    assert_int_equal(b1.found_at, b2.found_at);
    assert_int_equal(s1.n_relaxations, s2.n_relaxations);
    assert_int_equal(s1.n_proposals, s2.n_proposals);
    assert_int_equal(s1.n_accepted, s2.n_accepted);
    assert_int_equal(s1.n_minima, s2.n_minima);
    assert_int_equal(s1.n_fits, s2.n_fits);
    assert_true(s1.n_fits > 0);
    assert_true(s1.model_cv_rmse == s2.model_cv_rmse);
}

/* A run stopped after 6 relaxations and resumed to 14 equals a run of 14: the catalog's records
 * are replayed (no relaxation repeated) and the trajectory continues. */
static void test_resume(void **state)
{
    (void)state;
    pk_err err;
    pk_search_opts o = small_opts();
    o.seed = 2;
    pk_search_best b_full, b_res;
    pk_search_stats s_full, s_res;
    char k_full[256], k_res[256], path[128];
    run_search(&o, NULL, &b_full, &s_full, k_full, sizeof k_full);
    snprintf(path, sizeof path, "%s/s.h5", dir);
    pk_catalog_params p = pk_search_catalog_params(&o, PK_OMEGA0_LINEAR);
    pk_search_opts o6 = o;
    o6.budget = 6;
    pk_catalog *c = pk_catalog_open(path, &p, PK_CATALOG_CREATE, NULL, &err);
    assert_non_null(c);
    run_search(&o6, c, &b_res, &s_res, k_res, sizeof k_res);
    assert_int_equal(pk_catalog_n_records(c), 6);
    assert_int_equal(pk_catalog_close(c, &err), PK_OK);
    c = pk_catalog_open(path, &p, PK_CATALOG_RESUME, NULL, &err);
    assert_non_null(c);
    run_search(&o, c, &b_res, &s_res, k_res, sizeof k_res);
    assert_int_equal(s_res.n_replayed, 6);
    assert_int_equal(pk_catalog_n_records(c), s_full.n_relaxations);
    assert_int_equal(pk_catalog_close(c, &err), PK_OK);
    assert_string_equal(k_full, k_res);
    assert_true(b_full.energy == b_res.energy);
    assert_int_equal(s_full.n_relaxations, s_res.n_relaxations);
    assert_int_equal(s_full.n_accepted, s_res.n_accepted);
    assert_int_equal(s_full.n_proposals, s_res.n_proposals);
}

/* Bad input: messages name it. */
static void test_bad_input(void **state)
{
    (void)state;
    pk_err err;
    pk_search_opts o = small_opts();
    o.budget = 0;
    assert_null(pk_search_create(&o, NULL, &err));
    assert_int_equal(err.code, PK_EINVAL);
    assert_non_null(strstr(err.msg, "budget"));
    o = small_opts();
    o.cell = (pk_cell){5, 0, 0, 5}; /* not a supercell of the (4,4) array */
    assert_null(pk_search_create(&o, NULL, &err));
    assert_int_equal(err.code, PK_EINVAL);
    assert_non_null(strstr(err.msg, "not a supercell"));
    o = small_opts();
    o.cell = (pk_cell){4, 4, -4, 8}; /* one impurity */
    assert_null(pk_search_create(&o, NULL, &err));
    assert_non_null(strstr(err.msg, "at least 2"));
    o = small_opts();
    o.start = "uud"; /* needs 3 | the cell's index */
    assert_null(pk_search_create(&o, NULL, &err));
    assert_int_equal(err.code, PK_EINVAL);
    assert_non_null(strstr(err.msg, "uud"));
    o = small_opts();
    o.temperature = -1.0;
    assert_null(pk_search_create(&o, NULL, &err));
    assert_non_null(strstr(err.msg, "temperature"));
}

/* The command line: --json is valid JSON with the required members, and bad input exits 2 with a
 * message naming it. */
static void test_cli(void **state)
{
    (void)state;
    char out[8192];
    int st = tu_run_cli_stdout("search --array 4,4 --cell 8,8,-16,32 --gamma 20 --budget 3 "
                               "--seed 1 --json --quiet",
                               out, sizeof out);
    assert_int_equal(st, 0);
    json_t *j = tu_json_parse(out);
    assert_non_null(j);
    const char *keys[] = {"energy_per_impurity", "pattern",     "key",
                          "state_name",          "relaxations", "seconds"};
    for (size_t i = 0; i < sizeof keys / sizeof keys[0]; i++)
        if (!json_object_get(j, keys[i]))
            fail_msg("search --json has no %s: %s", keys[i], out);
    assert_int_equal((long)tu_json_num(j, "relaxations"), 3);
    assert_int_equal(strlen(json_string_value(json_object_get(j, "pattern"))), 8);
    json_decref(j);
    /* the long-range term in the model's pool */
    st = tu_run_cli_stdout("search --array 4,4 --cell 8,8,-16,32 --gamma 20 --budget 6 "
                           "--seed 1 --model-min 3 --clusters pairs=2,fourier=1 --json --quiet",
                           out, sizeof out);
    assert_int_equal(st, 0);
    j = tu_json_parse(out);
    assert_non_null(j);
    assert_true(json_is_array(json_object_get(j, "model_clusters")));
    json_decref(j);
    const struct {
        const char *args, *names;
    } bad[] = {
        {"search --array 4,4 --hex 16 --budget 0", "--budget"},
        {"search --array 4,4 --hex 6 --budget 2", "not commensurate"},
        {"search --array 4,4 --budget 2", "--hex"},
        {"search --hex 16 --budget 2", "--array"},
        {"search --array 4,4 --hex 16 --start uud", "uud"},
        {"search --array 4,4 --hex 16 --clusters triplets=2", "--clusters"},
        {"search --array 4,4 --hex 16 --clusters pairs=2,fourier=17", "fourier"},
        {"search --array 4,4 --hex 16 --train /nonexistent/x.h5", "x.h5"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        st = tu_run_cli(bad[i].args, out, sizeof out);
        if (st != 2 || !strstr(out, bad[i].names))
            fail_msg("pucker %s: exit %d, want 2 naming %s: %s", bad[i].args, st, bad[i].names,
                     out);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bad_input),     cmocka_unit_test(test_meets_enumeration),
        cmocka_unit_test(test_training),      cmocka_unit_test(test_threads),
        cmocka_unit_test(test_resume),        cmocka_unit_test(test_cli),
        cmocka_unit_test(test_fourier_model),
    };
    return cmocka_run_group_tests_name("search", tests, setup, teardown);
}
