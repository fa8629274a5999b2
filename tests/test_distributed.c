/* Scale-out (docs/scale-out.md): shards of a campaign merged equal the single run record for
 * record; bad --shard input and merges of shards of different campaigns are refused with exit 2
 * and nothing written; the shard slices cover the work list exactly once, in order. Under mpirun
 * (1, 2 and 3 ranks, oversubscribed) the catalog equals the one-process run, and a job killed
 * as a whole (SIGKILL to mpirun and every rank) is completed by --resume to the same catalog. */
#include "testutil.h"

#include <dirent.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "pucker/catalog.h"
#include "pucker/distributed.h"
#include "pucker/explore.h"

static char dir[64];

static int setup(void **state)
{
    (void)state;
    return tu_tmpdir_create(dir, sizeof dir, "dist");
}

static int teardown(void **state)
{
    (void)state;
    return tu_tmpdir_remove(dir);
}

static int exists(const char *path)
{
    struct stat sb;
    return stat(path, &sb) == 0;
}

static void same_double(const char *what, size_t r, double a, double b)
{
    if (memcmp(&a, &b, sizeof a) != 0)
        fail_msg("record %zu: %s %.17g vs %.17g", r, what, a, b);
}

/* Everything of the records and minima of a and b that follows from the inputs (all but the wall
 * time and the version), bit for bit: strings, verdicts, energies, per-impurity values, the
 * minimum each record joined, the other-method links, and the stored coordinates. */
static void assert_same_catalog(const char *pa, const char *pb)
{
    pk_err err;
    pk_catalog *a = pk_catalog_open_read(pa, &err);
    if (!a)
        fail_msg("%s", err.msg);
    pk_catalog *b = pk_catalog_open_read(pb, &err);
    if (!b)
        fail_msg("%s", err.msg);
    assert_int_equal(pk_catalog_n_records(a), pk_catalog_n_records(b));
    assert_int_equal(pk_catalog_n_minima(a), pk_catalog_n_minima(b));
    assert_true(pk_catalog_n_records(a) > 0);
    for (size_t r = 0; r < pk_catalog_n_records(a); r++) {
        pk_catalog_entry x, y;
        assert_int_equal(pk_catalog_get_record(a, r, &x, NULL), PK_OK);
        assert_int_equal(pk_catalog_get_record(b, r, &y, NULL), PK_OK);
        assert_string_equal(x.start_key, y.start_key);
        assert_string_equal(x.initial_pattern, y.initial_pattern);
        assert_string_equal(x.final_pattern, y.final_pattern);
        assert_string_equal(x.final_key, y.final_key);
        assert_string_equal(x.message, y.message);
        assert_int_equal(x.method, y.method);
        assert_int_equal(x.status, y.status);
        assert_int_equal(x.stop, y.stop);
        assert_memory_equal(&x.cell, &y.cell, sizeof x.cell);
        same_double("energy", r, x.energy, y.energy);
        same_double("e_stretch", r, x.e_stretch, y.e_stretch);
        same_double("e_bend", r, x.e_bend, y.e_bend);
        same_double("rms_height", r, x.rms_height, y.rms_height);
        same_double("delta_area", r, x.delta_area, y.delta_area);
        same_double("max_grad", r, x.max_grad, y.max_grad);
        same_double("lowest_eigenvalue", r, x.lowest_eigenvalue, y.lowest_eigenvalue);
        assert_int_equal(x.iterations, y.iterations);
        assert_int_equal(x.evaluations, y.evaluations);
        assert_int_equal(x.is_minimum, y.is_minimum);
        assert_int_equal(x.n_negative, y.n_negative);
        assert_int_equal(x.minimum, y.minimum);
        assert_int_equal(x.is_new_minimum, y.is_new_minimum);
        assert_int_equal(x.has_coords, y.has_coords);
        assert_int_equal(x.other_method, y.other_method);
        assert_int_equal(x.disagrees, y.disagrees);
        assert_int_equal(x.n_impurities, y.n_impurities);
        for (size_t k = 0; k < x.n_impurities; k++) {
            same_double("height", r, x.impurities[k].height, y.impurities[k].height);
            same_double("e_stretch of an impurity", r, x.impurities[k].e_stretch,
                        y.impurities[k].e_stretch);
            same_double("e_bend of an impurity", r, x.impurities[k].e_bend, y.impurities[k].e_bend);
        }
        if (x.has_coords) {
            double *ca = malloc(x.n_dof * sizeof *ca), *cb = malloc(x.n_dof * sizeof *cb);
            assert_non_null(ca);
            assert_non_null(cb);
            assert_int_equal(pk_catalog_read_coords(a, r, ca, x.n_dof, NULL), PK_OK);
            assert_int_equal(pk_catalog_read_coords(b, r, cb, y.n_dof, NULL), PK_OK);
            assert_memory_equal(ca, cb, x.n_dof * sizeof *ca);
            free(ca);
            free(cb);
        }
    }
    for (size_t j = 0; j < pk_catalog_n_minima(a); j++) {
        pk_catalog_minimum x, y;
        assert_int_equal(pk_catalog_get_minimum(a, j, &x, NULL), PK_OK);
        assert_int_equal(pk_catalog_get_minimum(b, j, &y, NULL), PK_OK);
        assert_int_equal(x.record, y.record);
        assert_int_equal(x.n_reached, y.n_reached);
        assert_int_equal(x.flags, y.flags);
    }
    pk_catalog_destroy(a);
    pk_catalog_destroy(b);
}

static void run_ok(const char *args)
{
    char out[8192];
    int st = tu_run_cli(args, out, sizeof out);
    if (st != 0)
        fail_msg("pucker %s: exit %d: %s", args, st, out);
}

/* Exit 2 and a message containing want. */
static void run_refused(const char *args, const char *want)
{
    char out[8192];
    int st = tu_run_cli(args, out, sizeof out);
    if (st != 2 || !strstr(out, want))
        fail_msg("pucker %s: exit %d (want 2), output '%s' (want '%s')", args, st, out, want);
}

/* The (2,2) array with up to 4 impurities per cell: 9 patterns, 18 runs, about a second. */
#define CAMPAIGN "enumerate --array 2,2 --gamma 40 --max-impurities 4 --threads 1 --quiet"

/* Slices cover 0..n_items exactly once, in order, and differ in size by at most one. */
static void test_shard_range(void **state)
{
    (void)state;
    size_t sizes[] = {0, 1, 2, 9, 10, 1237, 14292};
    long counts[] = {1, 2, 3, 7, 64};
    for (size_t s = 0; s < sizeof sizes / sizeof *sizes; s++)
        for (size_t c = 0; c < sizeof counts / sizeof *counts; c++) {
            size_t next = 0, lo = (size_t)-1, hi = 0;
            for (long i = 0; i < counts[c]; i++) {
                size_t first, n;
                assert_int_equal(pk_explore_shard_range(sizes[s], i, counts[c], &first, &n, NULL),
                                 PK_OK);
                assert_int_equal(first, next);
                next = first + n;
                lo = n < lo ? n : lo;
                hi = n > hi ? n : hi;
            }
            assert_int_equal(next, sizes[s]);
            assert_true(hi - lo <= 1);
        }
    size_t first, n;
    pk_err err;
    assert_int_equal(pk_explore_shard_range(10, 3, 3, &first, &n, &err), PK_EINVAL);
    assert_int_equal(pk_explore_shard_range(10, -1, 3, &first, &n, &err), PK_EINVAL);
    long i, k;
    assert_int_equal(pk_explore_parse_shard("3/8", &i, &k, &err), PK_OK);
    assert_int_equal(i, 2);
    assert_int_equal(k, 8);
    const char *bad[] = {"", "3", "3/", "/8", "0/8", "9/8", "3/0", "-1/8", "3/8x", "a/b", "1/2/3"};
    for (size_t b = 0; b < sizeof bad / sizeof *bad; b++) {
        err.msg[0] = '\0';
        if (pk_explore_parse_shard(bad[b], &i, &k, &err) != PK_EINVAL)
            fail_msg("'%s' accepted as a shard", bad[b]);
        assert_non_null(strstr(err.msg, "--shard"));
    }
}

/* Three shards, merged in scrambled order, equal the single run record for record. */
static void test_shards_merge(void **state)
{
    (void)state;
    char cmd[1024], full[128], s[3][128], merged[128];
    snprintf(full, sizeof full, "%s/full.h5", dir);
    snprintf(merged, sizeof merged, "%s/merged.h5", dir);
    snprintf(cmd, sizeof cmd, CAMPAIGN " --catalog %s", full);
    run_ok(cmd);
    for (int i = 0; i < 3; i++) {
        snprintf(s[i], sizeof s[i], "%s/shard%d.h5", dir, i + 1);
        snprintf(cmd, sizeof cmd, CAMPAIGN " --shard %d/3 --catalog %s", i + 1, s[i]);
        run_ok(cmd);
        pk_catalog *c = pk_catalog_open_read(s[i], NULL);
        assert_non_null(c);
        const pk_catalog_params *p = pk_catalog_get_params(c);
        assert_int_equal(p->shard_index, i);
        assert_int_equal(p->shard_count, 3);
        assert_int_equal(strlen(p->campaign), 16);
        /* 9 patterns in slices of 3, two methods each */
        assert_int_equal(pk_catalog_n_records(c), 6);
        pk_catalog_destroy(c);
    }
    snprintf(cmd, sizeof cmd, "catalog merge %s %s %s %s", merged, s[2], s[0], s[1]);
    run_ok(cmd);
    assert_same_catalog(full, merged);
    pk_catalog *c = pk_catalog_open_read(merged, NULL);
    assert_non_null(c);
    assert_int_equal(pk_catalog_get_params(c)->shard_count, 0);
    pk_catalog_destroy(c);
    /* a resumed shard is the same shard: nothing to do */
    snprintf(cmd, sizeof cmd, CAMPAIGN " --shard 2/3 --resume --catalog %s", s[1]);
    run_ok(cmd);
    /* ... and another slicing is refused */
    snprintf(cmd, sizeof cmd, CAMPAIGN " --shard 2/4 --resume --catalog %s", s[1]);
    run_refused(cmd, "shard (1/3 vs 1/4)");
}

/* Bad input: exit 2, a message naming it, nothing written or overwritten. */
static void test_shard_bad_input(void **state)
{
    (void)state;
    char cmd[1024], out[128], a[128], b[128], full[128];
    snprintf(out, sizeof out, "%s/never.h5", dir);
    const char *bad[] = {"0/3", "4/3", "1/0", "1-3", "x/3", "2/3/4", ""};
    const char *want[] = {"out of range", "out of range", "out of range", "wants i/n",
                          "wants i/n",    "wants i/n",    "wants i/n"};
    for (size_t k = 0; k < sizeof bad / sizeof *bad; k++) {
        snprintf(cmd, sizeof cmd, CAMPAIGN " --shard '%s' --catalog %s", bad[k], out);
        run_refused(cmd, want[k]);
        assert_false(exists(out));
    }
    /* shards of two slicings of one campaign, and of two campaigns (M = 3 vs 4, forced) */
    snprintf(a, sizeof a, "%s/a.h5", dir);
    snprintf(b, sizeof b, "%s/b.h5", dir);
    snprintf(full, sizeof full, "%s/whole.h5", dir);
    snprintf(cmd, sizeof cmd, CAMPAIGN " --shard 1/2 --catalog %s", a);
    run_ok(cmd);
    snprintf(cmd, sizeof cmd, CAMPAIGN " --shard 2/3 --catalog %s", b);
    run_ok(cmd);
    snprintf(cmd, sizeof cmd, "catalog merge %s %s %s", out, a, b);
    run_refused(cmd, "are shards of different campaigns");
    assert_false(exists(out));
    snprintf(cmd, sizeof cmd,
             "enumerate --array 2,2 --gamma 40 --max-impurities 3 --threads 1 --quiet "
             "--shard 2/2 --catalog %s",
             full);
    run_ok(cmd);
    snprintf(cmd, sizeof cmd, "catalog merge --force %s %s %s", out, a, full);
    run_refused(cmd, "are shards of different campaigns");
    assert_false(exists(out));
    /* one shard twice (two files), and a shard with a whole run */
    char a2[160];
    snprintf(a2, sizeof a2, "%s/a-copy.h5", dir);
    snprintf(cmd, sizeof cmd, "cp %s %s", a, a2);
    assert_int_equal(system(cmd), 0);
    snprintf(cmd, sizeof cmd, "catalog merge %s %s %s", out, a, a2);
    run_refused(cmd, "are both shard 1/2");
    assert_false(exists(out));
    /* the whole run of the same parameters */
    char whole_cmd[1024];
    snprintf(whole_cmd, sizeof whole_cmd, "rm -f %s", full);
    assert_int_equal(system(whole_cmd), 0);
    snprintf(cmd, sizeof cmd, CAMPAIGN " --catalog %s", full);
    run_ok(cmd);
    snprintf(cmd, sizeof cmd, "catalog merge %s %s %s", out, full, a);
    run_refused(cmd, "shards merge only with the other shards");
    assert_false(exists(out));
    /* an existing output is not overwritten */
    snprintf(cmd, sizeof cmd, "catalog merge %s %s", a2, a);
    run_refused(cmd, "exists");
}

/* A schema-1 catalog (committed under catalog/, written before shards and the shuffle filter)
 * opens, is no shard, and gives its minima's coordinates. */
static void test_schema1_readable(void **state)
{
    (void)state;
    pk_err err;
    pk_catalog *c = pk_catalog_open_read("catalog/tri_2_2_g23_cand.h5", &err);
    if (!c)
        fail_msg("%s", err.msg);
    assert_int_equal(pk_catalog_get_params(c)->shard_count, 0);
    assert_string_equal(pk_catalog_get_params(c)->campaign, "");
    assert_true(pk_catalog_n_minima(c) > 0);
    pk_catalog_minimum mn;
    assert_int_equal(pk_catalog_get_minimum(c, 0, &mn, NULL), PK_OK);
    pk_catalog_entry e;
    assert_int_equal(pk_catalog_get_record(c, mn.record, &e, NULL), PK_OK);
    double *x = malloc(e.n_dof * sizeof *x);
    assert_non_null(x);
    assert_int_equal(pk_catalog_read_coords(c, mn.record, x, e.n_dof, NULL), PK_OK);
    free(x);
    pk_catalog_destroy(c);
}

/* -- MPI -- */

/* mpirun of this machine, with the flags every test run needs: as root Open MPI refuses to start
 * without the two variables, and 3 ranks on 2 cores need --oversubscribe. */
/* Under AddressSanitizer (make check-asan) Open MPI's own allocations that outlive MPI_Finalize
 * are suppressed (tests/lsan-mpi.supp names its libraries only); the full unwinder is needed for
 * their stacks to reach those libraries. No effect on a build without sanitizers. */
#define MPIENV                                                                                     \
    "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 "                                   \
    "ASAN_OPTIONS=fast_unwind_on_malloc=0 "                                                        \
    "LSAN_OPTIONS=suppressions=tests/lsan-mpi.supp:fast_unwind_on_malloc=0 "
#define MPIRUN MPIENV "mpirun --oversubscribe "

static int have_mpi(void)
{
    return pk_dist_compiled() && system("command -v mpirun >/dev/null 2>&1") == 0;
}

static const char *pucker_bin(void)
{
    const char *bin = getenv("PUCKER");
    return bin && *bin ? bin : "./pucker";
}

/* The catalog of 1, 2 and 3 ranks (2 threads per worker, and 1) equals the one-process run
 * record for record. The reference uses --threads 2: then OpenBLAS runs single-threaded, as it
 * does on every rank of an MPI job (the last bits of the Hessian's lowest eigenvalue depend on
 * OpenBLAS's thread count). */
static void test_mpi_ranks(void **state)
{
    (void)state;
    if (!have_mpi())
        skip();
    char cmd[1024], ref[128], out[8192], cat[128];
    snprintf(ref, sizeof ref, "%s/mpi-ref.h5", dir);
    snprintf(cmd, sizeof cmd,
             "enumerate --array 2,2 --gamma 40 --max-impurities 4 --threads 2 --quiet "
             "--catalog %s",
             ref);
    run_ok(cmd);
    /* ranks x threads per worker: 1 x 2 is the threaded run; 3 x 1 one run per worker */
    const int np[] = {1, 2, 3, 3}, nt[] = {2, 2, 2, 1};
    for (int k = 0; k < 4; k++) {
        snprintf(cat, sizeof cat, "%s/mpi-%d-%d.h5", dir, np[k], nt[k]);
        snprintf(cmd, sizeof cmd,
                 MPIRUN "-np %d %s enumerate --array 2,2 --gamma 40 --max-impurities 4 "
                        "--threads %d --quiet --catalog %s 2>&1",
                 np[k], pucker_bin(), nt[k], cat);
        FILE *p = popen(cmd, "r");
        assert_non_null(p);
        size_t n = fread(out, 1, sizeof out - 1, p);
        out[n] = '\0';
        int st = pclose(p);
        if (!WIFEXITED(st) || WEXITSTATUS(st) != 0)
            fail_msg("%s: status %d: %s", cmd, st, out);
        assert_same_catalog(ref, cat);
    }
}

/* mpirun -np 1, 2, 3 pucker connect (single flips and pairs) on the (2,2) array at gamma 40 with
 * <= 3 impurities per cell: the /saddles table, coordinates and /minima_ln_prod equal the
 * one-process run's bit for bit (connect runs OpenBLAS on one thread in every process). */
static void test_mpi_connect(void **state)
{
    (void)state;
    if (!have_mpi())
        skip();
    char cmd[1024], cat[128], ref[128], out[8192], net[128];
    snprintf(cat, sizeof cat, "%s/conn-cat.h5", dir);
    snprintf(ref, sizeof ref, "%s/conn-ref.h5", dir);
    snprintf(cmd, sizeof cmd,
             "enumerate --array 2,2 --gamma 40 --max-impurities 3 --threads 2 --quiet "
             "--catalog %s",
             cat);
    run_ok(cmd);
    snprintf(cmd, sizeof cmd, "cp '%s' '%s'", cat, ref);
    assert_int_equal(system(cmd), 0);
    snprintf(cmd, sizeof cmd, "connect %s --moves single,pair --quiet", ref);
    run_ok(cmd);
    for (int np = 1; np <= 3; np++) {
        snprintf(net, sizeof net, "%s/conn-%d.h5", dir, np);
        snprintf(cmd, sizeof cmd, "cp '%s' '%s'", cat, net);
        assert_int_equal(system(cmd), 0);
        snprintf(cmd, sizeof cmd, MPIRUN "-np %d %s connect %s --moves single,pair --quiet 2>&1",
                 np, pucker_bin(), net);
        FILE *p = popen(cmd, "r");
        assert_non_null(p);
        size_t n = fread(out, 1, sizeof out - 1, p);
        out[n] = '\0';
        int st = pclose(p);
        if (!WIFEXITED(st) || WEXITSTATUS(st) != 0)
            fail_msg("%s: status %d: %s", cmd, st, out);
        tu_assert_same_network(ref, net, net);
    }
}

/* Records committed so far in path (0 if it cannot be read yet). */
static size_t n_committed(const char *path)
{
    pk_catalog *c = access(path, F_OK) == 0 ? pk_catalog_open_read(path, NULL) : NULL;
    size_t n = c ? pk_catalog_n_records(c) : 0;
    pk_catalog_destroy(c);
    return n;
}

/* (4,4) array, M = 6: 60 runs, several seconds on the loaded machine, so the kills land in the
 * middle of the run */
#define KILL_ARGS "enumerate --array 4,4 --gamma 40 --max-impurities 6 --threads 2 --quiet"

/* The one-process catalog of KILL_ARGS, made once for the kill tests. */
static const char *kill_ref(void)
{
    static char ref[128];
    if (!ref[0]) {
        char cmd[1024];
        snprintf(ref, sizeof ref, "%s/kill-ref.h5", dir);
        snprintf(cmd, sizeof cmd, KILL_ARGS " --catalog %s", ref);
        run_ok(cmd);
        assert_int_equal(n_committed(ref), 60);
    }
    return ref;
}

/* Wait (50 ms polls, at most a minute) until path holds at least n records; fails if the job
 * ends first. */
static void wait_records(pid_t pid, const char *path, size_t n)
{
    for (int t = 0; t < 1200; t++) {
        if (n_committed(path) >= n)
            return;
        struct timespec ts = {0, 50000000};
        nanosleep(&ts, NULL);
        int ws;
        if (waitpid(pid, &ws, WNOHANG) == pid)
            fail_msg("the job ended before it was killed (%zu records)", n_committed(path));
    }
    fail_msg("no %zu records in %s within a minute", n, path);
}

/* After mpirun itself was reaped, wait (up to 20 s) until no process of its group is left: a rank
 * killed inside an fsync dies late and holds the catalog's lock until then. */
static void wait_group_gone(pid_t pgid)
{
    for (int t = 0; t < 400 && kill(-pgid, 0) == 0; t++) {
        struct timespec ts = {0, 50000000};
        nanosleep(&ts, NULL);
    }
}

/* mpirun -np 3 killed as a whole (its process group: mpirun and every rank) once some records are
 * committed, then --resume'd on 2 ranks: the catalog equals the one-process run. */
static void test_mpi_kill_resume(void **state)
{
    (void)state;
    if (!have_mpi())
        skip();
    const char *ref = kill_ref();
    char cmd[1024], cut[128];
    snprintf(cut, sizeof cut, "%s/kill-cut.h5", dir);
    snprintf(cmd, sizeof cmd,
             MPIENV "exec mpirun --oversubscribe -np 3 %s " KILL_ARGS
                    " --catalog %s >/dev/null 2>&1",
             pucker_bin(), cut);
    pid_t pid = tu_start_group(cmd);
    wait_records(pid, cut, 4);
    /* Open MPI's mpirun puts every rank in a process group of its own: killing mpirun's group
     * leaves the ranks running (the writer keeps the catalog's lock), so each rank is killed */
    pid_t ranks[3];
    for (int r = 0; r < 3; r++)
        ranks[r] = tu_rank_pid(pid, r);
    for (int r = 0; r < 3; r++)
        if (ranks[r] > 0)
            kill(ranks[r], SIGKILL);
    kill(-pid, SIGKILL);
    int ws;
    waitpid(pid, &ws, 0);
    assert_true(WIFSIGNALED(ws));
    wait_group_gone(pid);
    for (int r = 0; r < 3; r++)
        for (int t = 0; ranks[r] > 0 && t < 400 && !tu_pid_exited(ranks[r]); t++) {
            struct timespec ts = {0, 50000000};
            nanosleep(&ts, NULL);
        }
    size_t kept = n_committed(cut);
    if (!(kept >= 4 && kept < 60))
        fail_msg("killed with %zu of 60 records committed: not in the middle", kept);
    char log[160];
    snprintf(log, sizeof log, "%s/kill-resume.log", dir);
    snprintf(cmd, sizeof cmd, MPIRUN "-np 2 %s " KILL_ARGS " --resume --catalog %s >%s 2>&1",
             pucker_bin(), cut, log);
    int rc = system(cmd);
    if (rc != 0) {
        char out[4096] = "";
        FILE *f = fopen(log, "r");
        if (f) {
            size_t n = fread(out, 1, sizeof out - 1, f);
            out[n] = '\0';
            fclose(f);
        }
        fail_msg("mpirun --resume exited with status %d: %s", rc, out);
    }
    assert_same_catalog(ref, cut);
}

/* One worker rank SIGKILLed mid-run: the job ends (non-zero exit) with the writer's message
 * naming the catalog and --resume, and a one-process --resume completes it to the same catalog. */
static void test_mpi_dead_worker(void **state)
{
    (void)state;
    if (!have_mpi())
        skip();
    const char *ref = kill_ref();
    char cmd[1024], cut[128], log[128], log0[148];
    snprintf(cut, sizeof cut, "%s/dead-cut.h5", dir);
    snprintf(log, sizeof log, "%s/dead.log", dir);
    snprintf(log0, sizeof log0, "%s.0", log);
    /* each rank's stderr to a file of its own, as test_connect_kill's test_dead_worker (there,
     * why: mpirun may drop a rank's last output while it ends the job) */
    snprintf(cmd, sizeof cmd,
             MPIENV "exec mpirun --oversubscribe -np 3 sh -c "
                    "'exec \"$0\" \"$@\" 2>%s.$OMPI_COMM_WORLD_RANK' %s " KILL_ARGS
                    " --catalog %s >%s 2>&1",
             log, pucker_bin(), cut, log);
    pid_t pid = tu_start_group(cmd);
    wait_records(pid, cut, 2);
    pid_t w = tu_rank_pid(pid, 1);
    if (w <= 0) {
        kill(-pid, SIGKILL);
        waitpid(pid, NULL, 0);
        fail_msg("rank 1 of mpirun %d not found", (int)pid);
    }
    kill(w, SIGKILL);
    int ws = 0, ended = 0;
    for (int t = 0; t < 1200 && !ended; t++) { /* mpirun ends the job: at most a minute */
        struct timespec ts = {0, 50000000};
        nanosleep(&ts, NULL);
        ended = waitpid(pid, &ws, WNOHANG) == pid;
    }
    if (!ended) {
        kill(-pid, SIGKILL);
        waitpid(pid, NULL, 0);
        fail_msg("the job did not end within a minute of its worker's death");
    }
    assert_true(WIFEXITED(ws) && WEXITSTATUS(ws) != 0);
    wait_group_gone(pid);
    FILE *f = fopen(log0, "r");
    assert_non_null(f);
    char out[8192];
    size_t n = fread(out, 1, sizeof out - 1, f);
    out[n] = '\0';
    fclose(f);
    if (!strstr(out, "every committed record is in") || !strstr(out, "--resume"))
        fail_msg("no message from the writer: '%s'", out);
    assert_true(n_committed(cut) < 60);
    snprintf(cmd, sizeof cmd, KILL_ARGS " --resume --catalog %s", cut);
    run_ok(cmd);
    assert_same_catalog(ref, cut);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_shard_range),     cmocka_unit_test(test_shards_merge),
        cmocka_unit_test(test_shard_bad_input), cmocka_unit_test(test_schema1_readable),
        cmocka_unit_test(test_mpi_ranks),       cmocka_unit_test(test_mpi_kill_resume),
        cmocka_unit_test(test_mpi_dead_worker), cmocka_unit_test(test_mpi_connect),
    };
    return cmocka_run_group_tests_name("distributed", tests, setup, teardown);
}
