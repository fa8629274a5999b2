/* The network commands through the CLI, success and failure paths: kinetics (escape times, mean
 * first-passage time against kinetic Monte Carlo, annealing, the PATHSAMPLE export), landscape
 * (SVG and PNG graphs) and connect --between, on the (2,2) array of the triangular host at
 * gamma 60 with up to 3 impurities per cell (4 minima; a few seconds in all).
 *
 * Expected values are derived, not copied from the program: escape time = 1 / escape rate; a
 * minimum whose only saddle leads to the target has a mean first-passage time equal to its escape
 * time (the master equation of one exit); kinetic Monte Carlo is a second method for the same
 * time; occupations and Boltzmann weights sum to 1; the PATHSAMPLE files have one line per
 * minimum and per transition state; the NEB saddle of connect --between is the saddle that
 * min-mode following found for the same pair (a second method). */
#include "testutil.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

static char out[1 << 18];
static char dir[256];

static int setup(void **state)
{
    (void)state;
    if (tu_tmpdir_create(dir, sizeof dir, "covnet") != 0)
        return -1;
    char path[300], net[300], args[800];
    snprintf(path, sizeof path, "%s/e3.h5", dir);
    snprintf(net, sizeof net, "%s/n3.h5", dir);
    tu_enumerate_22(path, 3);
    if (tu_copy_file(path, net) != 0)
        return -1;
    snprintf(args, sizeof args, "connect %s --quiet", net);
    return tu_run_cli(args, out, sizeof out) == 0 ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    return tu_tmpdir_remove(dir);
}

/* the shared CLI runners of testutil.c, on this file's output buffer */
#define json_of(...) tu_cli_json(out, sizeof out, __VA_ARGS__)

/* The contents of file path as a NUL-terminated string (fails when it cannot be read); *n its
 * length. The caller frees it. */
static char *slurp_text(const char *path, size_t *n)
{
    unsigned char *b = tu_slurp(path, n);
    if (!b)
        fail_msg("cannot read %s", path);
    char *s = malloc(*n + 1);
    assert_non_null(s);
    memcpy(s, b, *n);
    s[*n] = '\0';
    free(b);
    return s;
}

/* Lines of file path (fails when it cannot be read). */
static size_t n_lines(const char *path)
{
    size_t n = 0;
    unsigned char *b = tu_slurp(path, &n);
    if (!b)
        fail_msg("cannot read %s", path);
    size_t lines = 0;
    for (size_t i = 0; i < n; i++)
        lines += b[i] == '\n';
    free(b);
    return lines;
}

/* Run `pucker ARGS` with stdout discarded and stderr into out; the exit status (-1: none). */
static int stderr_of(const char *args)
{
    const char *bin = getenv("PUCKER");
    char cmd[2048];
    snprintf(cmd, sizeof cmd, "%s %s 2>&1 >/dev/null", bin && *bin ? bin : "./pucker", args);
    FILE *p = popen(cmd, "r");
    assert_non_null(p);
    size_t n = fread(out, 1, sizeof out - 1, p);
    out[n] = '\0';
    int st = pclose(p);
    return st != -1 && WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

/* The number of minima in catalog path, from catalog export --format json. */
static long catalog_minima(const char *path)
{
    json_t *o = json_of("catalog export %s --format json", path);
    long nm = (long)tu_json_num(o, "n_minima");
    json_decref(o);
    return nm;
}

static void test_kinetics_json(void **state)
{
    (void)state;
    char net[300], xdir[300];
    snprintf(net, sizeof net, "%s/n3.h5", dir);
    snprintf(xdir, sizeof xdir, "%s/ps", dir);
    long nm = catalog_minima(net);
    assert_int_equal(nm, 4);
    /* minimum 1's one saddle leads to minimum 0 (the (2,2) network at gamma 60) */
    json_t *o = json_of("kinetics %s --T 0.1 --from 1 --to 0 --kmc 400 --anneal 0.2,0.05,0.01 "
                        "--anneal-steps 50 --export-pathsample %s --json",
                        net, xdir);
    assert_close(tu_json_num(o, "T"), 0.1, 0, 0); /* the value given, read back exactly */
    json_t *mins = json_object_get(o, "minima");
    assert_int_equal(json_array_size(mins), (size_t)nm);
    long n_out = 0;
    for (size_t i = 0; i < json_array_size(mins); i++) {
        json_t *m = json_array_get(mins, i);
        assert_int_equal((long)tu_json_num(m, "minimum"), (long)i);
        n_out += (long)tu_json_num(m, "n_saddles");
        assert_true(tu_json_num(m, "lowest_barrier") > 0);
        /* one division: 1 ulp of each */
        assert_close(tu_json_num(m, "escape_time") * tu_json_num(m, "escape_rate"), 1.0, 1e-15, 0);
    }
    /* each row is an exit of the minimum it was searched from; connect proved all 6 */
    assert_int_equal(n_out, (long)tu_json_num(o, "n_saddles"));
    json_t *m1 = json_array_get(mins, 1);
    assert_int_equal((long)tu_json_num(m1, "n_saddles"), 1);
    json_t *mf = json_object_get(o, "mfpt");
    assert_non_null(mf);
    assert_int_equal((long)tu_json_num(mf, "from"), 1);
    assert_int_equal((long)tu_json_num(mf, "to"), 0);
    /* one exit into the target: the mean first-passage time is the escape time (the linear solve
     * of the master equation; 1e-10 of its rounding) */
    double tau = tu_json_num(mf, "time");
    assert_close(tau, tu_json_num(m1, "escape_time"), 1e-10, 0);
    /* 400 exponential waiting times: mean within 5 standard errors of tau (a false failure has
     * probability < 1e-6); the printed stderr is the sample's, ~tau/20 */
    double kmc = tu_json_num(mf, "kmc_time"), se = tu_json_num(mf, "kmc_stderr");
    assert_int_equal((long)tu_json_num(mf, "kmc_trajectories"), 400);
    assert_true(se > 0 && se < 0.2 * tau);
    assert_close(kmc, tau, 0, 5 * se);
    json_t *an = json_object_get(o, "anneal");
    assert_non_null(an);
    /* linear cooling 0.2 -> 0.05 at 0.01 per time unit takes 15 time units */
    assert_close(tu_json_num(an, "time"), 15.0, 1e-15, 0);
    assert_int_equal((long)tu_json_num(an, "steps"), 50);
    json_t *occ = json_object_get(an, "occupation"), *bz = json_object_get(an, "boltzmann");
    assert_int_equal(json_array_size(occ), (size_t)nm);
    assert_int_equal(json_array_size(bz), (size_t)nm);
    double so = 0, sb = 0, best = -1;
    long ibest = -1;
    for (size_t i = 0; i < (size_t)nm; i++) {
        double v = json_number_value(json_array_get(occ, i));
        assert_true(v >= 0);
        so += v;
        sb += json_number_value(json_array_get(bz, i));
        if (v > best)
            best = v, ibest = (long)i;
    }
    /* probabilities: sums of 4 terms, rounding and the integrator's conservation ~1e-12 */
    assert_close(so, 1.0, 0, 1e-9);
    assert_close(sb, 1.0, 0, 1e-12); /* 4 exponentials normalised: rounding only */
    assert_int_equal((long)tu_json_num(an, "most_occupied"), ibest);
    json_t *x = json_object_get(o, "export");
    assert_non_null(x);
    long n_ts = (long)tu_json_num(x, "n_ts");
    assert_int_equal((long)tu_json_num(x, "n_minima"), nm);
    assert_int_equal(n_ts + (long)tu_json_num(x, "n_duplicates") +
                         (long)tu_json_num(x, "n_skipped"),
                     (long)tu_json_num(o, "n_saddles"));
    json_decref(o);
    /* PATHSAMPLE: min.data one line per minimum, ts.data one per transition state */
    char path[400];
    snprintf(path, sizeof path, "%s/min.data", xdir);
    assert_int_equal(n_lines(path), (size_t)nm);
    snprintf(path, sizeof path, "%s/ts.data", xdir);
    assert_int_equal(n_lines(path), (size_t)n_ts);
    snprintf(path, sizeof path, "%s/network_minima.csv", xdir);
    size_t n_csv = 0;
    char *csv = slurp_text(path, &n_csv);
    assert_int_equal(tu_csv_rows(csv), (size_t)nm);
    free(csv);
}

/* The text report: the table read by fields agrees with the JSON of the same run. */
static void test_kinetics_text(void **state)
{
    (void)state;
    char net[300], xdir[300], args[900];
    snprintf(net, sizeof net, "%s/n3.h5", dir);
    snprintf(xdir, sizeof xdir, "%s/ps-text", dir);
    json_t *o = json_of("kinetics %s --T 0.2 --json", net);
    json_t *mins = json_object_get(o, "minima");
    snprintf(args, sizeof args,
             "kinetics %s --T 0.2 --from 1 --to 0 --kmc 50 --anneal 0.3,0.1,0.05 "
             "--export-pathsample %s",
             net, xdir);
    assert_int_equal(tu_run_cli_stdout(args, out, sizeof out), 0);
    size_t rows = 0, occ_rows = 0;
    int mfpt = 0, kmc = 0, most = 0, exported = 0, section = 0;
    for (char *line = strtok(out, "\n"); line; line = strtok(NULL, "\n")) {
        size_t i, ns;
        long via;
        double barrier, tesc, tau, occ, bz;
        char w1[32], w2[32], tail;
        /* the two tables, each after its header line (minimum saddles ... / minimum occupation) */
        if (sscanf(line, "%31s %31s", w1, w2) == 2 && strcmp(w1, "minimum") == 0) {
            section = strcmp(w2, "saddles") == 0 ? 1 : strcmp(w2, "occupation") == 0 ? 2 : 0;
            continue;
        }
        if (section == 1 &&
            sscanf(line, "%zu %zu %lf %ld %lf %c", &i, &ns, &barrier, &via, &tesc, &tail) == 5) {
            assert_true(i < json_array_size(mins));
            json_t *m = json_array_get(mins, i);
            assert_int_equal(ns, (size_t)tu_json_num(m, "n_saddles"));
            assert_int_equal(via, (long)tu_json_num(m, "lowest_saddle"));
            /* the table prints 9 significant digits */
            assert_close(barrier, tu_json_num(m, "lowest_barrier"), 1e-8, 0);
            assert_close(tesc, tu_json_num(m, "escape_time"), 1e-8, 0);
            rows++;
            continue;
        }
        if (section == 2 && sscanf(line, "%zu %lf %lf %c", &i, &occ, &bz, &tail) == 3) {
            assert_true(occ >= 0 && occ <= 1 && bz >= 0 && bz <= 1);
            occ_rows++;
            continue;
        }
        section = 0;
        if (sscanf(line, "mean first-passage time 1 -> 0: %lf", &tau) == 1) {
            assert_close(tau, tu_json_num(json_array_get(mins, 1), "escape_time"), 1e-8, 0);
            mfpt = 1;
        } else if (strncmp(line, "kinetic Monte Carlo, 50 trajectories:", 37) == 0) {
            kmc = 1;
        } else if (strncmp(line, "most occupied at T1: minimum ", 29) == 0) {
            most = 1;
        } else if (strncmp(line, "exported to ", 12) == 0) {
            exported = 1;
        }
    }
    assert_int_equal(rows, json_array_size(mins));
    assert_int_equal(occ_rows, json_array_size(mins));
    assert_true(mfpt && kmc && most && exported);
    json_decref(o);
}

static void test_kinetics_failures(void **state)
{
    (void)state;
    char args[900], file[300];
    snprintf(file, sizeof file, "%s/a-file", dir);
    FILE *f = fopen(file, "w");
    assert_non_null(f);
    fputs("x\n", f);
    assert_int_equal(fclose(f), 0);
    /* minimum 0 has one exit, into minimum 1, and 1 leads back only to 0: 0 never reaches 2 */
    snprintf(args, sizeof args, "kinetics %s/n3.h5 --T 0.1 --from 0 --to 2", dir);
    assert_int_equal(tu_run_cli(args, out, sizeof out), 2);
    assert_non_null(strstr(out, "pucker kinetics: error: "));
    assert_non_null(strstr(out, "minimum 2"));
    /* the export directory is a file: nothing can be written in it */
    snprintf(args, sizeof args, "kinetics %s/n3.h5 --T 0.1 --export-pathsample %s", dir, file);
    assert_int_equal(tu_run_cli(args, out, sizeof out), 1);
    assert_non_null(strstr(out, "a-file"));
    /* a catalog without saddles: every minimum has no exit (escape time infinite: null) */
    json_t *o = json_of("kinetics %s/e3.h5 --T 0.1 --json", dir);
    assert_int_equal((long)tu_json_num(o, "n_saddles"), 0);
    json_t *mins = json_object_get(o, "minima");
    assert_int_equal(json_array_size(mins), 4);
    for (size_t i = 0; i < 4; i++) {
        json_t *m = json_array_get(mins, i);
        assert_int_equal((long)tu_json_num(m, "n_saddles"), 0);
        assert_true(json_is_null(json_object_get(m, "escape_time")));
        assert_int_equal((long)tu_json_num(m, "lowest_saddle"), -1);
    }
    json_decref(o);
}

/* landscape: SVG with one label per labelled minimum, PNG by its signature, and refusals. */
static void test_landscape(void **state)
{
    (void)state;
    char args[900], path[300];
    snprintf(path, sizeof path, "%s/g.svg", dir);
    snprintf(args, sizeof args, "landscape %s/n3.h5 --out %s --levels 5 --label 2", dir, path);
    assert_int_equal(tu_run_cli(args, out, sizeof out), 0);
    size_t n = 0;
    char *svg = slurp_text(path, &n);
    assert_non_null(strstr(svg, "<svg"));
    assert_non_null(strstr(svg, "</svg>"));
    free(svg);
    snprintf(path, sizeof path, "%s/g.png", dir);
    snprintf(args, sizeof args, "landscape %s/n3.h5 --out %s", dir, path);
    /* fontconfig's caches are still allocated at exit (tests/lsan-fontconfig.supp says why):
     * not pucker's leak; the variable only matters for sanitizer builds */
    const char *old = getenv("LSAN_OPTIONS");
    char *saved = old ? strdup(old) : NULL;
    setenv("LSAN_OPTIONS", "suppressions=tests/lsan-fontconfig.supp:print_suppressions=0", 1);
    int st = tu_run_cli(args, out, sizeof out);
    if (saved)
        setenv("LSAN_OPTIONS", saved, 1);
    else
        unsetenv("LSAN_OPTIONS");
    free(saved);
    assert_int_equal(st, 0);
    unsigned char *png = tu_slurp(path, &n);
    assert_non_null(png);
    assert_true(n > 8);
    assert_memory_equal(png, "\x89PNG\r\n\x1a\n", 8); /* the PNG signature */
    free(png);
    /* a catalog without saddles still draws its minima */
    snprintf(args, sizeof args, "landscape %s/e3.h5 --out %s/g0.svg", dir, dir);
    assert_int_equal(tu_run_cli(args, out, sizeof out), 0);
    snprintf(args, sizeof args, "landscape %s/n3.h5 --out %s/no/such/dir/g.svg", dir, dir);
    assert_int_equal(tu_run_cli(args, out, sizeof out), 1);
    assert_non_null(strstr(out, "pucker landscape: error: "));
    assert_non_null(strstr(out, "g.svg"));
    /* on a full device (a name linking to /dev/full): exit 1 naming the file */
    snprintf(path, sizeof path, "%s/full.svg", dir);
    assert_int_equal(symlink("/dev/full", path), 0);
    snprintf(args, sizeof args, "landscape %s/n3.h5 --out %s", dir, path);
    assert_int_equal(tu_run_cli(args, out, sizeof out), 1);
    assert_non_null(strstr(out, "full.svg"));
    snprintf(args, sizeof args, "connect %s/n3.h5 --moves nope", dir);
    assert_int_equal(tu_run_cli(args, out, sizeof out), 2);
    assert_non_null(strstr(out, "nope"));
    snprintf(args, sizeof args, "landscape %s/n3.h5 --out %s/g.svg --label -1", dir, dir);
    assert_int_equal(tu_run_cli(args, out, sizeof out), 2);
    assert_non_null(strstr(out, "--label"));
}

/* connect --between: a climbing-image NEB between minima 1 and 0 finds the saddle that min-mode
 * following found for the flip that joins them (kinetics on the single-flip network). */
static void test_connect_between(void **state)
{
    (void)state;
    char src[300], cat[300], args[900];
    snprintf(src, sizeof src, "%s/e3.h5", dir);
    snprintf(cat, sizeof cat, "%s/b3.h5", dir);
    assert_int_equal(tu_copy_file(src, cat), 0);
    snprintf(args, sizeof args, "connect %s --between 1,0 --max-bands 4 --quiet", cat);
    assert_int_equal(tu_run_cli_stdout(args, out, sizeof out), 0);
    assert_non_null(strstr(out, "joined"));
    json_t *a = json_of("kinetics %s --T 0.1 --json", cat);
    json_t *b = json_of("kinetics %s/n3.h5 --T 0.1 --json", dir);
    json_t *ma = json_array_get(json_object_get(a, "minima"), 1);
    json_t *mb = json_array_get(json_object_get(b, "minima"), 1);
    assert_true(tu_json_num(ma, "n_saddles") >= 1);
    /* two methods converge the same saddle to |grad| < 1e-9 or so: barriers agree to ~1e-8 of
     * the energy scale (E ~ 0.03) */
    assert_close(tu_json_num(ma, "lowest_barrier"), tu_json_num(mb, "lowest_barrier"), 0, 1e-7);
    json_decref(a);
    json_decref(b);
    /* progress of --between, whose number of bands is not known in advance: every estimate of
     * the time left is >= 0 and bounded (the run takes seconds; an hour would be nonsense, as
     * the unsigned wrap-around of total - done gave: ~6e18 s) */
    snprintf(src, sizeof src, "%s/b3p.h5", dir);
    snprintf(args, sizeof args, "%s/e3.h5", dir);
    assert_int_equal(tu_copy_file(args, src), 0);
    snprintf(args, sizeof args, "connect %s --between 1,0 --progress json", src);
    assert_int_equal(stderr_of(args), 0);
    size_t n_events = 0;
    for (char *line = strtok(out, "\n"); line; line = strtok(NULL, "\n")) {
        json_t *ev = tu_json_parse(line);
        if (strcmp(json_string_value(json_object_get(ev, "event")), "progress") == 0) {
            double eta = tu_json_num(ev, "eta_s");
            assert_true(eta >= 0 && eta < 3600);
            n_events++;
        }
        json_decref(ev);
    }
    assert_true(n_events >= 1);
    /* refusals: negative ids (exit 2, naming the flag), an unknown minimum */
    static const char *const bad[][2] = {
        {"--between -1,0", "--between"},
        {"--between 0,9", "9"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        snprintf(args, sizeof args, "connect %s %s", cat, bad[i][0]);
        assert_int_equal(tu_run_cli(args, out, sizeof out), 2);
        assert_non_null(strstr(out, "pucker connect: error: "));
        if (!strstr(out, bad[i][1]))
            fail_msg("pucker %s: the message does not name '%s':\n%s", args, bad[i][1], out);
    }
    /* text progress of single-flip searches (one search) */
    snprintf(src, sizeof src, "%s/p3.h5", dir);
    snprintf(args, sizeof args, "%s/e3.h5", dir);
    assert_int_equal(tu_copy_file(args, src), 0);
    snprintf(args, sizeof args, "connect %s --max-searches 1", src);
    assert_int_equal(tu_run_cli(args, out, sizeof out), 0);
    assert_non_null(strstr(out, "pucker connect: [1/"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_kinetics_json),     cmocka_unit_test(test_kinetics_text),
        cmocka_unit_test(test_kinetics_failures), cmocka_unit_test(test_landscape),
        cmocka_unit_test(test_connect_between),
    };
    return cmocka_run_group_tests_name("cov_cli_network", tests, setup, teardown);
}
