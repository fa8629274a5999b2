/* A campaign whose every run fails, through the CLI: `candidates --max-evals 5` cannot reach
 * |grad| < 1e-9 from a start 0.1 a0 off the plane (a FIRE or L-BFGS step changes the gradient
 * by a fraction of itself; five evaluations do not take ~1 to 1e-9). Documented: exit 1 (runs
 * failed), "N runs failed" naming the count, every run kept as a failure record. The catalog is
 * then read back by `catalog export --format json --records` (parsed by jansson): N records,
 * all failures with stop max-evaluations after at most 5 evaluations, no minimum, each start
 * run once by each method (fire and lbfgs) and paired with the other method's record. */
#include "testutil.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static char out[1 << 20];
static char dir[256];

static int setup(void **state)
{
    (void)state;
    return tu_tmpdir_create(dir, sizeof dir, "clirunfail");
}

static int teardown(void **state)
{
    (void)state;
    return tu_tmpdir_remove(dir);
}

static void test_all_runs_fail(void **state)
{
    (void)state;
    char args[600];
    snprintf(args, sizeof args,
             "candidates --array 2,2 --hex 4 --gamma 40 --max-evals 5 --quiet --catalog %s/f.h5",
             dir);
    assert_int_equal(tu_run_cli(args, out, sizeof out), 1);
    const char *msg = strstr(out, "pucker candidates: error: ");
    assert_non_null(msg);
    long n_failed = -1;
    assert_int_equal(sscanf(msg, "pucker candidates: error: %ld runs failed", &n_failed), 1);
    assert_true(n_failed > 0);

    snprintf(args, sizeof args, "catalog export %s/f.h5 --format json --records", dir);
    assert_int_equal(tu_run_cli_stdout(args, out, sizeof out), 0);
    json_t *o = tu_json_parse(out);
    assert_int_equal((long)tu_json_num(o, "n_records"), n_failed);
    assert_int_equal((long)tu_json_num(o, "n_failures"), n_failed);
    assert_int_equal((long)tu_json_num(o, "n_minima"), 0);
    json_t *run = json_object_get(o, "run");
    assert_int_equal((long)tu_json_num(run, "max_evals"), 5);
    json_t *recs = json_object_get(o, "records");
    assert_int_equal((long)json_array_size(recs), n_failed);
    /* two methods per start */
    assert_int_equal(n_failed % 2, 0);
    for (size_t i = 0; i < json_array_size(recs); i++) {
        json_t *r = json_array_get(recs, i);
        assert_string_equal(json_string_value(json_object_get(r, "status")), "not_converged");
        assert_string_equal(json_string_value(json_object_get(r, "stop")), "max-evaluations");
        assert_true(tu_json_num(r, "evaluations") <= 5);
        assert_true(tu_json_num(r, "max_grad") > 1e-9);
        assert_int_equal((long)tu_json_num(r, "minimum"), -1);
        long other = (long)tu_json_num(r, "other_method");
        assert_true(other >= 0 && (size_t)other < json_array_size(recs) && (size_t)other != i);
        json_t *q = json_array_get(recs, (size_t)other);
        assert_string_equal(json_string_value(json_object_get(q, "start_key")),
                            json_string_value(json_object_get(r, "start_key")));
        const char *m = json_string_value(json_object_get(r, "method"));
        const char *mq = json_string_value(json_object_get(q, "method"));
        assert_true((strcmp(m, "fire") == 0 && strcmp(mq, "lbfgs") == 0) ||
                    (strcmp(m, "lbfgs") == 0 && strcmp(mq, "fire") == 0));
        assert_int_equal((long)tu_json_num(q, "other_method"), (long)i);
    }
    json_decref(o);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_all_runs_fail),
    };
    return cmocka_run_group_tests_name("cli_run_failures", tests, setup, teardown);
}
