/* --progress json of every long command: stderr is read line by line and every line is parsed
 * with jansson (one object per line, an "event" and the command's name in each), the progress
 * events carry done/total/rate/eta_s/item/status, and the last line is the end event with the
 * exit status. The counts are checked against what the request fixes: the number of scan
 * values, anneal's ten reports of --steps, path's two steps, one saddle search per flip, two
 * events per catalog of fit, and as many events as the enumeration's total for enumerate,
 * candidates and connect. --progress none and --quiet print nothing; --quiet with --progress
 * json is refused. */
#include "testutil.h"

#include <jansson.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

/* the model of tests/test_landscape.c: R = 6 at gamma just above the single-flip saddles' */
#define CLI_R6 "--hex 6 --eps 0.1 --k 1 --kappa-tilde 0.015169399110511"

static char dir[64];
static char err_text[1 << 20];

/* Run `pucker ARGS` with stdout dropped and stderr captured into err_text; the exit status. */
static int run_stderr(const char *args)
{
    const char *bin = getenv("PUCKER");
    if (!bin || !*bin)
        bin = "./pucker";
    char cmd[4096];
    snprintf(cmd, sizeof cmd, "%s %s 2>&1 >/dev/null", bin, args);
    FILE *p = popen(cmd, "r");
    assert_non_null(p);
    size_t n = fread(err_text, 1, sizeof err_text - 1, p);
    err_text[n] = '\0';
    while (fgetc(p) != EOF) {
    }
    int st = pclose(p);
    return st == -1 || !WIFEXITED(st) ? -1 : WEXITSTATUS(st);
}

static const char *str_member(const json_t *o, const char *key, const char *line)
{
    const json_t *v = json_object_get(o, key);
    if (!json_is_string(v))
        fail_msg("member '%s' missing or not a string in: %s", key, line);
    return json_string_value(v);
}

static long int_member(const json_t *o, const char *key, const char *line)
{
    const json_t *v = json_object_get(o, key);
    if (!json_is_integer(v))
        fail_msg("member '%s' missing or not an integer in: %s", key, line);
    return (long)json_integer_value(v);
}

static void num_member(const json_t *o, const char *key, const char *line)
{
    const json_t *v = json_object_get(o, key);
    if (!json_is_number(v) && !json_is_null(v)) /* null: non-finite (docs/cli.md) */
        fail_msg("member '%s' missing or not a number in: %s", key, line);
}

typedef struct {
    size_t n_progress, n_info, n_error;
    long last_done, total; /* of the last progress event */
    char last_status[64];
    long end_done, end_total;
} summary;

/* Run `pucker ARGS --progress json`, require exit status want, parse every stderr line and check
 * the members of each event; the end event must come last, once, with the exit status. */
static summary run_progress(const char *command, const char *args, int want)
{
    char full[4096];
    snprintf(full, sizeof full, "%s --progress json", args);
    int st = run_stderr(full);
    if (st != want)
        fail_msg("pucker %s: exit %d, want %d; stderr:\n%.3000s", full, st, want, err_text);
    summary s;
    memset(&s, 0, sizeof s);
    s.last_done = -1;
    int ended = 0;
    long prev_done = -1;
    char *save = NULL;
    for (char *line = strtok_r(err_text, "\n", &save); line; line = strtok_r(NULL, "\n", &save)) {
        if (ended)
            fail_msg("pucker %s: a line after the end event: %s", full, line);
        json_error_t e;
        json_t *o = json_loads(line, 0, &e);
        if (!o)
            fail_msg("pucker %s: stderr line is not JSON (%s, column %d): %s", full, e.text,
                     e.column, line);
        if (!json_is_object(o))
            fail_msg("pucker %s: stderr line is not an object: %s", full, line);
        assert_string_equal(str_member(o, "command", line), command);
        const char *ev = str_member(o, "event", line);
        if (strcmp(ev, "progress") == 0) {
            long done = int_member(o, "done", line), total = int_member(o, "total", line);
            num_member(o, "rate", line);
            num_member(o, "eta_s", line);
            num_member(o, "elapsed_s", line);
            str_member(o, "item", line);
            snprintf(s.last_status, sizeof s.last_status, "%s", str_member(o, "status", line));
            if (done < 0 || done > total || done < prev_done)
                fail_msg("pucker %s: done %ld of %ld after %ld: %s", full, done, total, prev_done,
                         line);
            prev_done = done;
            s.last_done = done;
            s.total = total;
            s.n_progress++;
        } else if (strcmp(ev, "info") == 0) {
            str_member(o, "message", line);
            s.n_info++;
        } else if (strcmp(ev, "error") == 0) {
            str_member(o, "message", line);
            s.n_error++;
        } else if (strcmp(ev, "end") == 0) {
            static const char *const names[] = {"ok", "failed", "usage"};
            assert_string_equal(str_member(o, "status", line), names[want]);
            assert_int_equal(int_member(o, "exit", line), want);
            s.end_done = int_member(o, "done", line);
            s.end_total = int_member(o, "total", line);
            num_member(o, "elapsed_s", line);
            ended = 1;
        } else {
            fail_msg("pucker %s: unknown event '%s': %s", full, ev, line);
        }
        json_decref(o);
    }
    if (!ended)
        fail_msg("pucker %s: no end event", full);
    return s;
}

static void test_scan(void **state)
{
    (void)state;
    /* three values: three progress events, the last one 3 of 3 */
    summary s = run_progress("scan",
                             "scan --hex 4 --eps 0 --kappa-tilde 1 --param kappa-tilde "
                             "--values 0.5,1,2 --flat --threads 2",
                             0);
    assert_int_equal(s.n_progress, 3);
    assert_int_equal(s.last_done, 3);
    assert_int_equal(s.total, 3);
    assert_int_equal(s.end_done, 3);
    assert_true(s.n_info >= 1);
    /* a bad pattern: the error is an event too, and the end says usage */
    s = run_progress("scan", "scan --hex 4 --values 20 --pattern sideways", 2);
    assert_int_equal(s.n_error, 1);
    assert_int_equal(s.n_progress, 0);
}

static void test_anneal(void **state)
{
    (void)state;
    /* reports every steps/10 steps: ten events, the last at step 100 */
    summary s = run_progress("anneal", "anneal --radius 4 --steps 100", 0);
    assert_int_equal(s.n_progress, 10);
    assert_int_equal(s.last_done, 100);
    assert_int_equal(s.total, 100);
}

static void test_explore_connect_fit(void **state)
{
    (void)state;
    char args[1024];
    snprintf(args, sizeof args,
             "enumerate --array 2,2 --max-impurities 2 --gamma 60 --method lbfgs --polish "
             "--threads 1 --catalog %s/e.h5",
             dir);
    summary s = run_progress("enumerate", args, 0);
    /* up to 2 impurities on the (2,2) array: one pattern with one site (ferro) and one with two
     * (+-: the three index-2 sublattices are one orbit of the point group), one method: two runs,
     * one event each */
    assert_int_equal(s.total, 2);
    assert_int_equal(s.n_progress, s.total);
    assert_int_equal(s.last_done, s.total);
    assert_string_equal(s.last_status, "committed");

    snprintf(args, sizeof args, "candidates --array 2,2 --hex 4 --gamma 40 --catalog %s/c.h5", dir);
    s = run_progress("candidates", args, 0);
    assert_true(s.total > 0);
    assert_int_equal(s.n_progress, s.total);
    assert_int_equal(s.last_done, s.total);

    snprintf(args, sizeof args, "connect %s/e.h5 --threads 1", dir);
    s = run_progress("connect", args, 0);
    assert_true(s.total > 0);
    assert_int_equal(s.n_progress, s.total);
    assert_int_equal(s.last_done, s.total);

    /* fit: a started and a finished event per catalog (two catalogs: four) */
    snprintf(args, sizeof args, "fit %s/e.h5 %s/c.h5 --shells 1", dir, dir);
    s = run_progress("fit", args, 0);
    assert_int_equal(s.n_progress, 4);
    assert_int_equal(s.last_done, 2);
    assert_int_equal(s.total, 2);
    assert_string_equal(s.last_status, "fitted");
    snprintf(args, sizeof args, "%s/e.h5", dir);
    unlink(args);
    snprintf(args, sizeof args, "%s/c.h5", dir);
    unlink(args);
}

static void test_fit_clusters_auto(void **state)
{
    (void)state;
    summary s =
        run_progress("fit", "fit catalog/tri_4_4_g20_enum.h5 --clusters auto --shells 1", 0);
    assert_int_equal(s.n_progress, 2);
    assert_int_equal(s.last_done, 1);
    assert_int_equal(s.total, 1);
}

static void test_path_saddle(void **state)
{
    (void)state;
    /* path: two steps (endpoints, band) */
    summary s = run_progress("path", "path " CLI_R6 " --from up --to down", 0);
    assert_int_equal(s.n_progress, 2);
    assert_int_equal(s.total, 2);
    assert_int_equal(s.end_done, 2);
    /* saddle: one search, started and finished; this flip has a proved saddle (test_landscape) */
    s = run_progress("saddle", "saddle " CLI_R6 " --pattern up --flip 0", 0);
    assert_int_equal(s.n_progress, 2);
    assert_int_equal(s.last_done, 1);
    assert_int_equal(s.total, 1);
}

static void test_modes(void **state)
{
    (void)state;
    const char *scan = "scan --hex 4 --eps 0 --kappa-tilde 1 --param kappa-tilde --values 1 --flat";
    char args[1024];
    /* none and --quiet: nothing on stderr */
    snprintf(args, sizeof args, "%s --progress none", scan);
    assert_int_equal(run_stderr(args), 0);
    assert_string_equal(err_text, "");
    snprintf(args, sizeof args, "%s --quiet", scan);
    assert_int_equal(run_stderr(args), 0);
    assert_string_equal(err_text, "");
    /* text (the default): the lines of before */
    assert_int_equal(run_stderr(scan), 0);
    assert_non_null(strstr(err_text, "pucker scan: 1/1 points, "));
    assert_non_null(strstr(err_text, "points/s, ETA "));
    snprintf(args, sizeof args, "%s --progress text", scan);
    assert_int_equal(run_stderr(args), 0);
    assert_non_null(strstr(err_text, "pucker scan: 1/1 points, "));
    /* --quiet contradicts json and text */
    snprintf(args, sizeof args, "%s --quiet --progress json", scan);
    assert_int_equal(run_stderr(args), 2);
    assert_non_null(strstr(err_text, "--quiet and --progress json exclude each other"));
    snprintf(args, sizeof args, "%s --quiet --progress none", scan);
    assert_int_equal(run_stderr(args), 0);
    assert_string_equal(err_text, "");
    snprintf(args, sizeof args, "%s --progress xml", scan);
    assert_int_equal(run_stderr(args), 2);
    assert_non_null(strstr(err_text, "--progress"));
}

static int setup(void **state)
{
    (void)state;
    return tu_tmpdir_create(dir, sizeof dir, "progress");
}

static int teardown(void **state)
{
    (void)state;
    return tu_tmpdir_remove(dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_scan),
        cmocka_unit_test(test_anneal),
        cmocka_unit_test(test_explore_connect_fit),
        cmocka_unit_test(test_fit_clusters_auto),
        cmocka_unit_test(test_path_saddle),
        cmocka_unit_test(test_modes),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
