/* saddle, path and search through the CLI, success and failure paths, on the (2,2) array of the
 * triangular host in R = 4 (48 nodes, 4 impurities) at gamma 60 and in R = 6 at gamma 40; about
 * ten seconds in all.
 *
 * Expected values are derived or come from a second method: barriers are energy differences of
 * the reported states; the index-1 saddle of `saddle` (min-mode following) is the climbing
 * image of `path` (NEB) between the same minima, to the tolerance of both Newton polishes; the
 * states written by --save-path are judged again by `pucker hessian` (its own factorisation):
 * the saddle has index 1, the minima index 0; the lowest state of `search` is the lowest minimum
 * of the catalog of every candidate state (`pucker candidates`); a resumed search replays the
 * relaxations its catalog holds. The three climbs of `saddle --climb` (docs/landscape.md "The fast
 * climb") prove the same saddle of the R = 6 single impurity as the original one (`every`), and
 * --stall-steps reaches the search's stall test. */
#include "testutil.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static char out[1 << 20];
static char dir[200];

static const char *const model = "--hex 4 --array 2,2 --gamma 60";

static int setup(void **state)
{
    (void)state;
    return tu_tmpdir_create(dir, sizeof dir, "covsad");
}

static int teardown(void **state)
{
    (void)state;
    return tu_tmpdir_remove(dir);
}

/* the shared CLI runners of testutil.c, on this file's output buffer */
#define json_of(...) tu_cli_json(out, sizeof out, __VA_ARGS__)
#define expect_fail(want, word, ...) tu_cli_fails(out, sizeof out, want, word, __VA_ARGS__)

/* The Hessian verdict of a saved state by `pucker hessian --state` (its own factorisation). */
static long hessian_index(const char *path)
{
    json_t *o = json_of("hessian --state %s --json", path);
    long idx = (long)tu_json_num(o, "index");
    int is_min = json_is_true(json_object_get(o, "is_minimum"));
    json_decref(o);
    assert_true(is_min == (idx == 0));
    return idx;
}

/* energy_saddle - energy_from and - energy_to, both ~0.01: rounding of differences of ~0.04 */
static void check_barriers(const json_t *o)
{
    double es = tu_json_num(o, "energy_saddle");
    assert_close(tu_json_num(o, "barrier_forward"), es - tu_json_num(o, "energy_from"), 0, 1e-15);
    assert_close(tu_json_num(o, "barrier_backward"), es - tu_json_num(o, "energy_to"), 0, 1e-15);
    assert_true(tu_json_num(o, "barrier_forward") > 0 && tu_json_num(o, "barrier_backward") > 0);
    assert_int_equal((long)tu_json_num(o, "index"), 1);
    assert_true(tu_json_num(o, "lowest_eigenvalue") < 0);
}

static void test_saddle_and_path(void **state)
{
    (void)state;
    char base[300], name[320];
    snprintf(base, sizeof base, "%s/sp.h5", dir);
    json_t *s =
        json_of("saddle %s --pattern +-+- --flip 0 --json --quiet --save-path %s", model, base);
    assert_string_equal(json_string_value(json_object_get(s, "status")), "saddle");
    check_barriers(s);
    /* flipping impurity 0 of +-+- */
    assert_string_equal(json_string_value(json_object_get(s, "pattern_to")), "--+-");
    /* the written states, judged by the hessian command */
    snprintf(name, sizeof name, "%s/sp.saddle.h5", dir);
    assert_int_equal(hessian_index(name), 1);
    snprintf(name, sizeof name, "%s/sp.minus.h5", dir);
    assert_int_equal(hessian_index(name), 0);
    snprintf(name, sizeof name, "%s/sp.plus.h5", dir);
    assert_int_equal(hessian_index(name), 0);

    /* NEB between the same minima: the same saddle (both polished by Newton to 1e-10 in the
     * gradient; energies then agree to ~grad^2 / curvature, far below 1e-12) */
    char pbase[300];
    snprintf(pbase, sizeof pbase, "%s/pa.h5", dir);
    json_t *p = json_of("path %s --from +-+- --to --+- --images 5 --json --quiet --save-path %s",
                        model, pbase);
    assert_string_equal(json_string_value(json_object_get(p, "status")), "saddle");
    check_barriers(p);
    assert_close(tu_json_num(p, "energy_saddle"), tu_json_num(s, "energy_saddle"), 0, 1e-12);
    assert_close(tu_json_num(p, "energy_from"), tu_json_num(s, "energy_from"), 0, 1e-12);
    assert_close(tu_json_num(p, "energy_to"), tu_json_num(s, "energy_to"), 0, 1e-12);
    assert_string_equal(json_string_value(json_object_get(p, "band_method")), "fire");
    /* the preconditioned band between the same minima ends on the same polished saddle */
    json_t *pp = json_of("path %s --from +-+- --to --+- --images 5 --band-method pfire --json "
                         "--quiet",
                         model);
    assert_string_equal(json_string_value(json_object_get(pp, "band_method")), "pfire");
    assert_string_equal(json_string_value(json_object_get(pp, "status")), "saddle");
    assert_close(tu_json_num(pp, "energy_saddle"), tu_json_num(s, "energy_saddle"), 0, 1e-12);
    json_decref(pp);
    assert_int_equal((long)tu_json_num(p, "n_nodes"), 48);
    json_decref(p);
    /* five images 00..04 and the saddle */
    for (int i = 0; i < 5; i++) {
        snprintf(name, sizeof name, "%s/pa.%02d.h5", dir, i);
        size_t n = 0;
        unsigned char *b = tu_slurp(name, &n);
        assert_non_null(b);
        free(b);
    }
    snprintf(name, sizeof name, "%s/pa.saddle.h5", dir);
    assert_int_equal(hessian_index(name), 1);

    /* endpoints given as state files: the model comes from the files */
    char from[320], to[320];
    snprintf(from, sizeof from, "%s/sp.plus.h5", dir);
    snprintf(to, sizeof to, "%s/sp.minus.h5", dir);
    p = json_of("path --from %s --to %s --images 5 --json --quiet", from, to);
    assert_close(tu_json_num(p, "energy_saddle"), tu_json_num(s, "energy_saddle"), 0, 1e-12);
    json_decref(p);
    /* a saddle search started from a state file, text output read by fields */
    char line[800];
    snprintf(line, sizeof line, "saddle --pattern %s --flip 0 --quiet", from);
    assert_int_equal(tu_run_cli_stdout(line, out, sizeof out), 0);
    const char *b = strstr(out, "barrier forward ");
    assert_non_null(b);
    double fw = NAN, bw = NAN;
    assert_int_equal(sscanf(b, "barrier forward %lf, backward %lf", &fw, &bw), 2);
    /* printed with 15 significant digits */
    assert_close(fw, tu_json_num(s, "barrier_forward"), 1e-10, 0);
    json_decref(s);

    /* text of path */
    snprintf(name, sizeof name, "path %s --from +-+- --to --+- --images 5 --quiet", model);
    assert_int_equal(tu_run_cli_stdout(name, out, sizeof out), 0);
    assert_non_null(strstr(out, "saddle"));
}

/* every inequivalent single flip of ++-+: the up spins next to the down one and the down one;
 * --json reports the lowest barrier, the text one block per search */
static void test_saddle_all_flips(void **state)
{
    (void)state;
    json_t *o = json_of("saddle %s --pattern ++-+ --json --quiet", model);
    check_barriers(o);
    json_decref(o);
    char args[300];
    snprintf(args, sizeof args, "saddle %s --pattern ++-+ --progress json", model);
    assert_int_equal(tu_run_cli(args, out, sizeof out), 0);
    size_t n_flip = 0;
    for (const char *p = strstr(out, "\nflip "); p; p = strstr(p + 1, "\nflip "))
        n_flip++;
    if (strncmp(out, "flip ", 5) == 0)
        n_flip++;
    assert_true(n_flip >= 2);
    assert_non_null(strstr(out, "\"event\":\"end\""));
}

static void test_saddle_path_failures(void **state)
{
    (void)state;
    expect_fail(2, "--save-path", "saddle %s --pattern ++-+ --save-path %s/x.h5", model, dir);
    expect_fail(1, "no/x.", "saddle %s --pattern +-+- --flip 0 --save-path %s/no/x.h5 --quiet",
                model, dir);
    expect_fail(2, "--flip", "saddle %s --pattern +-+- --flip 0,1,2,3,0", model);
    expect_fail(2, "impurity", "saddle --hex 4 --array 2,2 --gamma 60 --pattern +-+- --flip 4");
    expect_fail(1, "no/x.",
                "path %s --from +-+- --to --+- --images 3 --save-path %s/no/x.h5 --quiet", model,
                dir);
    char a[320], b[320];
    snprintf(a, sizeof a, "%.200s/sp.plus.h5", dir);
    snprintf(b, sizeof b, "%.200s/r6.h5", dir);
    char args[800];
    snprintf(args, sizeof args, "relax --hex 6 --array 2,2 --gamma 60 --quiet --save %s", b);
    assert_int_equal(tu_run_cli(args, out, sizeof out), 0);
    /* endpoints of different models */
    expect_fail(2, "r6.h5", "path --from %s --to %s --quiet", a, b);
}

/* -- search -- */

static void test_search(void **state)
{
    (void)state;
    char cand[300], cat[300], args[1200];
    snprintf(cand, sizeof cand, "%s/cand.h5", dir);
    snprintf(cat, sizeof cat, "%s/s.h5", dir);
    snprintf(args, sizeof args, "candidates --array 2,2 --hex 6 --gamma 40 --quiet --catalog %s",
             cand);
    assert_int_equal(tu_run_cli(args, out, sizeof out), 0);
    /* the lowest candidate among the named states that fit this cell (pucker patterns) */
    json_t *pt = json_of("patterns --hex 6 --array 2,2 --json");
    json_t *c = json_of("catalog export %s --format json", cand);
    json_t *mins = json_object_get(c, "minima"), *states = json_object_get(pt, "states");
    double best_cand = INFINITY;
    for (size_t k = 0; k < json_array_size(states); k++) {
        json_t *st = json_array_get(states, k);
        if (!json_is_true(json_object_get(st, "fits")))
            continue;
        const char *key = json_string_value(json_object_get(st, "key"));
        for (size_t i = 0; i < json_array_size(mins); i++) {
            json_t *m = json_array_get(mins, i);
            if (strcmp(json_string_value(json_object_get(m, "final_key")), key) == 0)
                best_cand = fmin(best_cand, tu_json_num(m, "energy_per_impurity"));
        }
    }
    assert_true(isfinite(best_cand));
    json_decref(c);
    json_decref(pt);

    json_t *o = json_of("search --array 2,2 --hex 6 --gamma 40 --budget 30 --catalog %s --json "
                        "--quiet",
                        cat);
    assert_true(json_is_true(json_object_get(o, "found")));
    long n_relax = (long)tu_json_num(o, "relaxations");
    assert_true(n_relax > 0 && n_relax <= 30);
    double e = tu_json_num(o, "energy_per_impurity");
    /* the search proposes the named states too: at least as low as the fitting candidates (to
     * the relaxations' tolerance, 1e-9 in the gradient: far less in the energy) */
    assert_true(e <= best_cand + 1e-9);
    /* E = (E/N) N: one multiplication and one division, a few ulps */
    assert_close(tu_json_num(o, "energy"), e * tu_json_num(o, "n_impurities"), 1e-14, 0);
    json_t *low = json_object_get(o, "lowest");
    assert_true(json_array_size(low) >= 2 && json_array_size(low) <= 10);
    for (size_t i = 1; i < json_array_size(low); i++)
        assert_true(tu_json_num(json_array_get(low, i - 1), "energy_per_impurity") <=
                    tu_json_num(json_array_get(low, i), "energy_per_impurity"));
    /* the best is the first of the list: the same double */
    assert_close(tu_json_num(json_array_get(low, 0), "energy_per_impurity"), e, 0, 0);
    json_decref(o);
    /* the catalog holds every relaxation; a resumed search replays them */
    c = json_of("catalog export %s --format json", cat);
    assert_int_equal((long)tu_json_num(c, "n_records"), n_relax);
    json_decref(c);
    o = json_of("search --array 2,2 --hex 6 --gamma 40 --budget 30 --catalog %s --resume --json "
                "--quiet",
                cat);
    assert_int_equal((long)tu_json_num(o, "replayed"), n_relax);
    assert_close(tu_json_num(o, "energy_per_impurity"), e, 0, 0); /* replayed: the same bits */
    json_decref(o);

    /* the model trained on the candidates' minima, the named states first; text output */
    snprintf(args, sizeof args,
             "search --array 2,2 --hex 6 --gamma 40 --budget 20 --named --train %s --model-min 3 "
             "--clusters pairs=2",
             cand);
    assert_int_equal(tu_run_cli(args, out, sizeof out), 0);
    assert_non_null(strstr(out, "model training data: "));
    const char *l = strstr(out, "lowest state: ");
    assert_non_null(l);
    double et = NAN;
    assert_int_equal(sscanf(l, "lowest state: %lf", &et), 1);
    assert_close(et, e, 1e-12, 0); /* 15 significant digits */
    assert_non_null(strstr(out, "pucker search: ["));

    /* refusals */
    expect_fail(2, "--hex", "search --array 2,2 --gamma 40");
    expect_fail(2, "--catalog", "search --array 2,2 --hex 4 --resume");
    expect_fail(2, "--dz", "search --array 2,2 --hex 4 --dz 0");
    /* training data of another model (gamma 40 here, the catalog's R = 6 cell is the same) */
    expect_fail(2, "cand.h5", "search --array 2,2 --hex 6 --gamma 50 --train %s --quiet", cand);
}

/* -- the climbs and the stall test (R = 6 single impurity, default gamma 30: a few 0.1 s) -- */

static const char *const single = "--hex 6 --pattern up --flip 0 --quiet";

static void test_saddle_climbs(void **state)
{
    (void)state;
    static const char *const climbs[3] = {"every", "lazy", "precond"};
    double e[3];
    long runs[3], steps[3];
    for (int c = 0; c < 3; c++) {
        json_t *o = json_of("saddle %s --climb %s --json", single, climbs[c]);
        assert_string_equal(json_string_value(json_object_get(o, "status")), "saddle");
        assert_string_equal(json_string_value(json_object_get(o, "climb")), climbs[c]);
        check_barriers(o);
        assert_true(json_is_true(json_object_get(o, "index_exact")));
        assert_true(json_is_false(json_object_get(o, "stalled")));
        e[c] = tu_json_num(o, "energy_saddle");
        runs[c] = (long)tu_json_num(o, "lanczos_runs");
        steps[c] = (long)tu_json_num(o, "follow_iterations");
        /* each Lanczos run takes at least one Hessian-vector product */
        assert_true(runs[c] >= 1 && (long)tu_json_num(o, "hv_products") >= runs[c]);
        json_decref(o);
    }
    /* the same proved saddle whatever the climb: Newton polishes each to max |grad| 1e-10, so the
     * energies agree to ~grad^2 / curvature; 1e-9 relative is the library's own bound
     * (tests/test_saddle_speed.c, docs/landscape.md "The fast climb") */
    assert_close(e[1], e[0], 1e-9, 0);
    assert_close(e[2], e[0], 1e-9, 0);
    /* every runs Lanczos at each following step; lazy keeps the mode between runs */
    assert_true(runs[0] >= steps[0]);
    assert_true(runs[1] < runs[0]);

    /* --stall-steps 0 turns the test off: a search that succeeds is unchanged (same bits) */
    json_t *o = json_of("saddle %s --stall-steps 0 --json", single);
    assert_string_equal(json_string_value(json_object_get(o, "climb")), "lazy"); /* default */
    assert_close(tu_json_num(o, "energy_saddle"), e[1], 0, 0);
    json_decref(o);

    /* the text output reports the climb and its counts, as the JSON of the same run */
    char args[400];
    snprintf(args, sizeof args, "saddle %s --climb precond", single);
    assert_int_equal(tu_run_cli_stdout(args, out, sizeof out), 0);
    const char *l = strstr(out, "climb precond: ");
    assert_non_null(l);
    long tr = -1, th = -1;
    assert_int_equal(
        sscanf(l, "climb precond: %ld Lanczos runs, %ld Hessian-vector products", &tr, &th), 2);
    assert_int_equal(tr, runs[2]);
    assert_true(th >= tr);
}

/* with --stall-steps 1, any following step that does not halve max |grad| abandons the search
 * (saddle.c's stall test; the flipped start's first step does not): stalled, no Newton, exit 1 */
static void test_saddle_stall(void **state)
{
    (void)state;
    char args[400];
    snprintf(args, sizeof args, "saddle %s --stall-steps 1 --json", single);
    assert_int_equal(tu_run_cli_stdout(args, out, sizeof out), 1);
    json_t *o = tu_json_parse(out);
    assert_true(json_is_true(json_object_get(o, "stalled")));
    assert_string_equal(json_string_value(json_object_get(o, "status")), "not-converged");
    assert_true(json_is_false(json_object_get(o, "follow_converged")));
    assert_int_equal((long)tu_json_num(o, "newton_iterations"), 0);
    assert_true((long)tu_json_num(o, "follow_iterations") <= 1);
    json_decref(o);
    snprintf(args, sizeof args, "saddle %s --stall-steps 1", single);
    assert_int_equal(tu_run_cli_stdout(args, out, sizeof out), 1);
    assert_non_null(strstr(out, "abandoned by the stall test (--stall-steps)"));
}

/* a bad value of each new flag: exit 2, the message names the flag */
static void test_saddle_climb_flags_bad(void **state)
{
    (void)state;
    static const char *const bad[][2] = {
        {"--climb", "fast"},       {"--climb", "''"},           {"--stall-steps", "-1"},
        {"--stall-steps", "1.5"},  {"--mode-tol", "0"},         {"--mode-tol", "1"},
        {"--mode-tol", "nan"},     {"--mode-refresh", "0"},     {"--mode-fd-step", "0"},
        {"--mode-fd-step", "0.2"}, {"--mode-fd-step", "-1e-4"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof *bad; i++)
        expect_fail(2, bad[i][0], "saddle %s %s %s", single, bad[i][0], bad[i][1]);
    /* connect parses its options before it opens the catalog */
    expect_fail(2, "--climb", "connect %s/none.h5 --climb every,lazy", dir);
    expect_fail(2, "--stall-steps", "connect %s/none.h5 --stall-steps -5", dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_saddle_and_path),        cmocka_unit_test(test_saddle_all_flips),
        cmocka_unit_test(test_saddle_path_failures),   cmocka_unit_test(test_search),
        cmocka_unit_test(test_saddle_climbs),          cmocka_unit_test(test_saddle_stall),
        cmocka_unit_test(test_saddle_climb_flags_bad),
    };
    return cmocka_run_group_tests_name("cov_cli_saddles", tests, setup, teardown);
}
