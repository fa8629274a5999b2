/* pucker connect killed with SIGKILL and run again equals an uninterrupted run (issue 14): the
 * /saddles rows, their coordinates and /minima_ln_prod bit for bit, for a one-process run resumed
 * under mpirun -np 3, and for mpirun -np 3 killed as a whole (mpirun and every rank) resumed by
 * mpirun -np 3 and then by one process. The catalog: the (2,2) array at gamma 40 with up to 4
 * impurities per cell, its single, pair and row moves (35 searches, ~3 s of CPU). And a run that
 * adds new minima to its catalog (the zigzag state of the same array alone, whose flips reach
 * three states outside it; ~1 s of CPU): killed and resumed, and under mpirun -np 3, the same
 * network and the same catalog minima as one uninterrupted process. The MPI cases are skipped
 * when pucker is built without MPI or mpirun is missing. */
#include "testutil.h"

#include <dirent.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "pucker/catalog.h"
#include "pucker/distributed.h"
#include "pucker/network.h"

static char dir[64], cat[128], ref[128], zcat[128], zref[128];

#define MOVES "single,pair,row"
#define N_ITEMS 35 /* the moves of the catalog, counted by the uninterrupted run (setup) */

/* Open MPI refuses to run as root without the two variables; 3 ranks on 2 cores need
 * --oversubscribe; under the sanitizers Open MPI's own leaks are suppressed (as in
 * test_distributed.c). */
#define MPIENV                                                                                     \
    "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 "                                   \
    "ASAN_OPTIONS=fast_unwind_on_malloc=0 "                                                        \
    "LSAN_OPTIONS=suppressions=tests/lsan-mpi.supp:fast_unwind_on_malloc=0 "

static int have_mpi(void)
{
    return pk_dist_compiled() && system("command -v mpirun >/dev/null 2>&1") == 0;
}

static const char *pucker_bin(void)
{
    const char *bin = getenv("PUCKER");
    return bin && *bin ? bin : "./pucker";
}

static void sh_ok(const char *cmd)
{
    int st = system(cmd);
    if (st != 0)
        fail_msg("'%s': status %d", cmd, st);
}

/* Rows committed so far in path (0 while it cannot be read). */
static size_t n_rows(const char *path)
{
    pk_network *n = pk_network_open_read(path, NULL);
    size_t k = n ? pk_network_n_saddles(n) : 0;
    pk_network_close(n);
    return k;
}

static int setup(void **state)
{
    (void)state;
    if (tu_tmpdir_create(dir, sizeof dir, "connkill") != 0)
        return -1;
    snprintf(cat, sizeof cat, "%s/cat.h5", dir);
    snprintf(ref, sizeof ref, "%s/ref.h5", dir);
    char args[512], cmd[512], out[8192];
    snprintf(args, sizeof args,
             "enumerate --array 2,2 --gamma 40 --max-impurities 4 --threads 2 --quiet "
             "--catalog %s",
             cat);
    if (tu_run_cli(args, out, sizeof out) != 0)
        return -1;
    snprintf(cmd, sizeof cmd, "cp '%s' '%s'", cat, ref);
    if (system(cmd) != 0)
        return -1;
    snprintf(args, sizeof args, "connect %s --moves " MOVES " --quiet", ref);
    if (tu_run_cli(args, out, sizeof out) != 0)
        return -1;
    if (n_rows(ref) != N_ITEMS)
        return -1;
    /* the catalog that gains minima, and its uninterrupted run in one process */
    snprintf(zcat, sizeof zcat, "%s/zigzag.h5", dir);
    snprintf(zref, sizeof zref, "%s/zigzag_ref.h5", dir);
    snprintf(args, sizeof args,
             "candidates --array 2,2 --gamma 40 --states zigzag --own-cells --threads 1 --quiet "
             "--catalog %s",
             zcat);
    if (tu_run_cli(args, out, sizeof out) != 0 || tu_copy_file(zcat, zref) != 0)
        return -1;
    snprintf(args, sizeof args, "connect %s --quiet", zref);
    if (tu_run_cli(args, out, sizeof out) != 0)
        return -1;
    return n_rows(zref) > 2 ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    return tu_tmpdir_remove(dir);
}

/* -- processes -- */

static void nap(void)
{
    struct timespec ts = {0, 20000000}; /* 20 ms */
    nanosleep(&ts, NULL);
}

/* Wait (at most 3 minutes: the machine may be loaded) until path holds at least n rows; fails if
 * the run ends first. */
static void wait_rows(pid_t pid, const char *path, size_t n)
{
    for (int t = 0; t < 9000; t++) {
        if (n_rows(path) >= n)
            return;
        nap();
        int ws;
        if (waitpid(pid, &ws, WNOHANG) == pid)
            fail_msg("the run ended before it was killed (%zu rows)", n_rows(path));
    }
    fail_msg("no %zu rows in %s within 3 minutes", n, path);
}

/* The children of parent (pids into out, at most cap): mpirun's ranks. */
static size_t children(pid_t parent, pid_t *out, size_t cap)
{
    DIR *d = opendir("/proc");
    size_t n = 0;
    struct dirent *e;
    while (d && n < cap && (e = readdir(d))) {
        pid_t p = (pid_t)atol(e->d_name);
        if (p <= 0)
            continue;
        char path[64], buf[1024];
        snprintf(path, sizeof path, "/proc/%d/stat", (int)p);
        FILE *f = fopen(path, "r");
        int ppid = -1;
        if (f) {
            char *rp = fgets(buf, sizeof buf, f) ? strrchr(buf, ')') : NULL;
            if (rp)
                sscanf(rp + 2, "%*c %d", &ppid);
            fclose(f);
        }
        if (ppid == (int)parent)
            out[n++] = p;
    }
    if (d)
        closedir(d);
    return n;
}

/* SIGKILL to the run started by tu_start_group and, as Open MPI puts each rank in a process group
 * of its own, to every child of it (the ranks); waits until all of them have exited. */
static void kill_run(pid_t pid)
{
    pid_t kids[16];
    size_t n_kids = children(pid, kids, 16);
    for (size_t k = 0; k < n_kids; k++)
        kill(kids[k], SIGKILL);
    kill(-pid, SIGKILL);
    int ws;
    waitpid(pid, &ws, 0);
    assert_true(WIFSIGNALED(ws));
    for (int t = 0; t < 1000 && kill(-pid, 0) == 0; t++)
        nap();
    for (size_t k = 0; k < n_kids; k++)
        for (int t = 0; t < 1000 && !tu_pid_exited(kids[k]); t++)
            nap();
}

/* The command line of a connect of path in one process (np 0) or under mpirun -np np. */
static void connect_cmd(char *cmd, size_t cap, int np, const char *path)
{
    if (np)
        snprintf(cmd, cap,
                 MPIENV "exec mpirun --oversubscribe -np %d %s connect %s --moves " MOVES
                        " --quiet >/dev/null 2>&1",
                 np, pucker_bin(), path);
    else
        snprintf(cmd, cap, "exec %s connect %s --moves " MOVES " --quiet >/dev/null 2>&1",
                 pucker_bin(), path);
}

/* A copy of the catalog (its path into cut) connected as connect_cmd(np) and killed once it holds
 * at least n rows; fewer than all are kept. */
static void killed_run(const char *name, int np, size_t n, char *cut, size_t cap)
{
    char cmd[1024];
    snprintf(cut, cap, "%s/%s.h5", dir, name);
    snprintf(cmd, sizeof cmd, "cp '%s' '%s'", cat, cut);
    sh_ok(cmd);
    connect_cmd(cmd, sizeof cmd, np, cut);
    pid_t pid = tu_start_group(cmd);
    wait_rows(pid, cut, n);
    kill_run(pid);
    size_t kept = n_rows(cut);
    if (!(kept >= n && kept < N_ITEMS))
        fail_msg("killed with %zu of %d rows committed: not in the middle", kept, N_ITEMS);
}

/* One process killed; the rest by mpirun -np 3 (1 writer, 2 searching ranks). */
static void test_kill_one_resume_mpi(void **state)
{
    (void)state;
    if (!have_mpi())
        skip();
    char cut[160], cmd[1024];
    killed_run("one", 0, 2, cut, sizeof cut);
    connect_cmd(cmd, sizeof cmd, 3, cut);
    sh_ok(cmd);
    tu_assert_same_network(ref, cut, cut);
}

/* mpirun -np 3 killed as a whole; resumed by mpirun -np 3 and killed again once it has stored
 * rows of its own; then completed by one process. */
static void test_kill_mpi_resume(void **state)
{
    (void)state;
    if (!have_mpi())
        skip();
    char cut[160], cmd[1024];
    killed_run("mpi", 3, 2, cut, sizeof cut);
    size_t first = n_rows(cut);
    connect_cmd(cmd, sizeof cmd, 3, cut);
    pid_t pid = tu_start_group(cmd);
    wait_rows(pid, cut, first + 1);
    kill_run(pid);
    assert_true(n_rows(cut) > first && n_rows(cut) < N_ITEMS);
    connect_cmd(cmd, sizeof cmd, 0, cut);
    sh_ok(cmd);
    tu_assert_same_network(ref, cut, cut);
}

/* One searching rank SIGKILLed mid-run under mpirun -np 3: the job ends (non-zero exit) with the
 * writer's message naming the catalog, and one process run again completes it to the network of
 * the uninterrupted run. Each rank writes its stderr to a file of its own (rank 0's is the
 * writer's): mpirun forwards a rank's output through its own I/O channel, which it may already
 * have shut while it ends the job, so the writer's last line can be missing from mpirun's output
 * (seen about once in six runs) although the writer wrote it. */
static void test_dead_worker(void **state)
{
    (void)state;
    if (!have_mpi())
        skip();
    char cut[160], cmd[1024], log[160], log0[180];
    snprintf(cut, sizeof cut, "%s/dead.h5", dir);
    snprintf(log, sizeof log, "%s/dead.log", dir);
    snprintf(log0, sizeof log0, "%s.0", log);
    snprintf(cmd, sizeof cmd, "cp '%s' '%s'", cat, cut);
    sh_ok(cmd);
    snprintf(cmd, sizeof cmd,
             MPIENV "exec mpirun --oversubscribe -np 3 sh -c "
                    "'exec \"$0\" \"$@\" 2>%s.$OMPI_COMM_WORLD_RANK' %s connect %s --moves " MOVES
                    " --quiet >%s 2>&1",
             log, pucker_bin(), cut, log);
    pid_t pid = tu_start_group(cmd);
    wait_rows(pid, cut, 1);
    pid_t w = tu_rank_pid(pid, 1);
    if (w <= 0) {
        kill_run(pid);
        fail_msg("rank 1 of mpirun %d not found", (int)pid);
    }
    kill(w, SIGKILL);
    int ws = 0, ended = 0;
    for (int t = 0; t < 3000 && !ended; t++) { /* mpirun ends the job: at most a minute */
        nap();
        ended = waitpid(pid, &ws, WNOHANG) == pid;
    }
    if (!ended) {
        kill_run(pid);
        fail_msg("the job did not end within a minute of its worker's death");
    }
    assert_true(WIFEXITED(ws) && WEXITSTATUS(ws) != 0);
    for (int t = 0; t < 1000 && kill(-pid, 0) == 0; t++)
        nap();
    FILE *f = fopen(log0, "r");
    assert_non_null(f);
    char out[8192];
    size_t n = fread(out, 1, sizeof out - 1, f);
    out[n] = '\0';
    fclose(f);
    if (!strstr(out, "every committed row is in") || !strstr(out, cut))
        fail_msg("no message from the writer naming the network: '%s'", out);
    assert_true(n_rows(cut) < N_ITEMS);
    connect_cmd(cmd, sizeof cmd, 0, cut);
    sh_ok(cmd);
    tu_assert_same_network(ref, cut, cut);
}

/* -- a run that adds minima to its catalog -- */

/* The catalogs of a and b hold the same minima (energy per impurity bit for bit, final key, the
 * start key that names their origin) and as many records. */
static void assert_same_minima(const char *pa, const char *pb, const char *what)
{
    pk_err err = {0, ""};
    pk_catalog *a = pk_catalog_open_read(pa, &err), *b = pk_catalog_open_read(pb, &err);
    if (!a || !b)
        fail_msg("%s: %s", what, err.msg);
    assert_int_equal(pk_catalog_n_records(a), pk_catalog_n_records(b));
    assert_int_equal(pk_catalog_n_minima(a), pk_catalog_n_minima(b));
    for (size_t j = 0; j < pk_catalog_n_minima(a); j++) {
        pk_catalog_minimum ma, mb;
        pk_catalog_entry ea, eb;
        pk_catalog_get_minimum(a, j, &ma, NULL);
        pk_catalog_get_minimum(b, j, &mb, NULL);
        assert_int_equal(pk_catalog_get_record(a, ma.record, &ea, NULL), PK_OK);
        assert_int_equal(pk_catalog_get_record(b, mb.record, &eb, NULL), PK_OK);
        if (ma.energy_per_impurity != mb.energy_per_impurity ||
            strcmp(ea.final_key, eb.final_key) != 0 || strcmp(ea.start_key, eb.start_key) != 0)
            fail_msg("%s: minimum %zu differs (%s %s %.17g vs %s %s %.17g)", what, j, ea.start_key,
                     ea.final_key, ma.energy_per_impurity, eb.start_key, eb.final_key,
                     mb.energy_per_impurity);
    }
    pk_catalog_destroy(a);
    pk_catalog_destroy(b);
}

static void zconnect_cmd(char *cmd, size_t cap, int np, const char *path)
{
    if (np)
        snprintf(cmd, cap,
                 MPIENV "exec mpirun --oversubscribe -np %d %s connect %s --quiet >/dev/null 2>&1",
                 np, pucker_bin(), path);
    else
        snprintf(cmd, cap, "exec %s connect %s --quiet >/dev/null 2>&1", pucker_bin(), path);
}

/* A copy of the zigzag catalog connected as zconnect_cmd(np), killed once it holds n rows (0: at
 * once), then completed by zconnect_cmd(np_resume); its network and minima against the
 * uninterrupted run's. */
static void zkill_resume(const char *name, int np, size_t n, int np_resume)
{
    char cut[160], cmd[1024];
    snprintf(cut, sizeof cut, "%s/%s.h5", dir, name);
    assert_int_equal(tu_copy_file(zcat, cut), 0);
    zconnect_cmd(cmd, sizeof cmd, np, cut);
    pid_t pid = tu_start_group(cmd);
    if (n)
        wait_rows(pid, cut, n);
    kill_run(pid);
    assert_true(n_rows(cut) < n_rows(zref));
    zconnect_cmd(cmd, sizeof cmd, np_resume, cut);
    sh_ok(cmd);
    tu_assert_same_network(zref, cut, cut);
    assert_same_minima(zref, cut, cut);
}

/* One process killed after 1, 2 and 3 rows (the first adds a minimum, the next search starts
 * from it or adds more), resumed by one process. */
static void test_newmin_kill(void **state)
{
    (void)state;
    zkill_resume("z1", 0, 1, 0);
    zkill_resume("z2", 0, 2, 0);
    zkill_resume("z3", 0, 3, 0);
}

/* mpirun -np 3 (1 writer, 2 searching ranks): the one-process network and minima; killed after
 * 2 rows and resumed under mpirun -np 3. */
static void test_newmin_mpi(void **state)
{
    (void)state;
    if (!have_mpi())
        skip();
    char cut[160], cmd[1024];
    snprintf(cut, sizeof cut, "%s/zmpi.h5", dir);
    assert_int_equal(tu_copy_file(zcat, cut), 0);
    zconnect_cmd(cmd, sizeof cmd, 3, cut);
    sh_ok(cmd);
    tu_assert_same_network(zref, cut, "mpirun -np 3");
    assert_same_minima(zref, cut, "mpirun -np 3");
    zkill_resume("zmpik", 3, 2, 3);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_kill_one_resume_mpi), cmocka_unit_test(test_kill_mpi_resume),
        cmocka_unit_test(test_dead_worker),         cmocka_unit_test(test_newmin_kill),
        cmocka_unit_test(test_newmin_mpi),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
