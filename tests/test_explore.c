/* The explorer end to end (paper Sec. IV-V): the candidate states relaxed, proved and stored; the
 * zigzag (triangular host) and checkerboard (square host) states lowest; catalogs independent of
 * the thread count; and a run killed with SIGKILL, resumed, equals an uninterrupted one. */
#include "testutil.h"

#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "pucker/catalog.h"
#include "pucker/explore.h"
#include "pucker/fitdata.h"
#include "pucker/ising.h"
#include "pucker/supercell.h"

#include "explorer/explore_internal.h" /* pk_explore_check_opts */

static char dir[64];

static int setup(void **state)
{
    (void)state;
    return tu_tmpdir_create(dir, sizeof dir, "explore");
}

static int teardown(void **state)
{
    (void)state;
    return tu_tmpdir_remove(dir);
}

/* Work items of the named states of the lattice, each in its own period cell. */
static size_t candidate_items(pk_lattice_kind kind, long n, long m, const pk_params *p,
                              pk_work_item *items)
{
    size_t ns = pk_spins_n_states(kind);
    pk_impurities imp = {PK_IMP_ARRAY, n, m, 0, NULL};
    for (size_t i = 0; i < ns; i++) {
        const pk_spin_state *st = pk_spins_state(kind, i);
        pk_err err;
        snprintf(items[i].name, sizeof items[i].name, "%s", st->name);
        assert_int_equal(pk_spins_state_cell(st, n, m, &items[i].cell, &err), PK_OK);
        pk_model *md = pk_model_create(kind, &items[i].cell, &imp, p, &err);
        if (!md)
            fail_msg("%s: %s", st->name, err.msg);
        signed char s[64];
        assert_int_equal(pk_spins_state_fill(md, st, s, NULL, &err), PK_OK);
        assert_int_equal(pk_pattern_key(md, s, items[i].key, sizeof items[i].key, &err), PK_OK);
        pk_model_destroy(md);
    }
    return ns;
}

/* Energy per impurity of the lowest minimum reached from item `name`. */
static double energy_of(pk_catalog *c, const pk_work_item *items, size_t n_items, const char *name,
                        int *is_min)
{
    for (size_t it = 0; it < n_items; it++) {
        if (strcmp(items[it].name, name) != 0)
            continue;
        for (size_t r = 0; r < pk_catalog_n_records(c); r++) {
            pk_catalog_entry e;
            assert_int_equal(pk_catalog_get_record(c, r, &e, NULL), PK_OK);
            if (strcmp(e.start_key, items[it].key) == 0 && e.method == PK_METHOD_FIRE) {
                assert_int_equal(e.status, PK_REC_OK);
                *is_min = e.is_minimum;
                return e.energy_per_impurity;
            }
        }
    }
    fail_msg("no record for %s", name);
    return NAN;
}

/* the relaxers of run_candidates (0: the explorer's default) */
static int run_methods = 0;

static pk_catalog *run_candidates(pk_lattice_kind kind, long n, long m, double gamma,
                                  const char *file, pk_work_item *items, size_t *n_items,
                                  pk_explore_stats *st, int threads)
{
    pk_explore_opts o = pk_explore_opts_default();
    if (run_methods)
        o.methods = run_methods;
    o.lattice = kind;
    o.array_n = n;
    o.array_m = m;
    o.params.kappa_tilde = pk_kappa_tilde_for_gamma(kind, 0.1, 1.0, gamma, PK_OMEGA0_LINEAR);
    o.n_threads = threads;
    *n_items = candidate_items(kind, n, m, &o.params, items);
    pk_catalog_params cp = pk_explore_catalog_params(&o, "candidates", "", PK_OMEGA0_LINEAR);
    char path[128];
    snprintf(path, sizeof path, "%s/%s", dir, file);
    pk_err err;
    pk_catalog *c = pk_catalog_open(path, &cp, PK_CATALOG_CREATE, NULL, &err);
    if (!c)
        fail_msg("open: %s", err.msg);
    if (pk_explore_run(&o, items, *n_items, c, st, &err) != PK_OK)
        fail_msg("explore: %s", err.msg);
    return c;
}

/* J1 of the J1-J3 fit to a catalog's proved minima; the fit must be of full rank. */
static double fitted_j1(pk_catalog *c)
{
    pk_ising_opts io = pk_ising_opts_default();
    pk_ising_data d;
    pk_fit_result f;
    pk_err err;
    assert_int_equal(pk_ising_data_from_catalog(c, &io, &d, &err), PK_OK);
    assert_int_equal(pk_ising_fit(&d, &f, NULL, NULL, NULL, &err), PK_OK);
    assert_int_equal(f.rank, 4);
    pk_ising_data_free(&d);
    /* from the flat state: the same couplings, E0 lowered by the flat energy; the buckled states
     * lie below the flat one (above threshold) */
    io.from_flat = 1;
    pk_fit_result g;
    assert_int_equal(pk_ising_data_from_catalog(c, &io, &d, &err), PK_OK);
    assert_int_equal(pk_ising_fit(&d, &g, NULL, NULL, NULL, &err), PK_OK);
    assert_true(d.e_flat > 0);
    assert_close(g.coef[1], f.coef[1], 1e-6, 1e-15);
    assert_close(g.coef[0], f.coef[0] - d.e_flat, 1e-9, 1e-15);
    for (size_t i = 0; i < d.n; i++)
        assert_true(d.e[i] < 0);
    pk_ising_data_free(&d);
    return f.coef[1];
}

/* Triangular (4,4) array at gamma = 40 (above the zigzag threshold, ~2.3x the infinite-system
 * value; each state in its own cell): zigzag lowest, striped second, every candidate proved a
 * minimum, FIRE and L-BFGS agree. Square (0,4) at gamma = 30: checkerboard lowest, by a margin
 * far larger than the triangular zigzag-striped gap (paper Sec. V.B). */
static void test_candidates(void **state)
{
    (void)state;
    pk_work_item items[16];
    size_t n;
    pk_explore_stats st;
    pk_catalog *c = run_candidates(PK_LATTICE_TRI, 4, 4, 40.0, "tri.h5", items, &n, &st, 2);
    assert_int_equal(st.n_failed, 0);
    assert_int_equal(st.n_flipped, 0);
    assert_int_equal(st.n_disagree, 0);
    assert_int_equal(st.n_not_minimum, 0);
    double e_min = INFINITY, e_second = INFINITY;
    const char *lowest = NULL, *second = NULL;
    for (size_t i = 0; i < n; i++) {
        int is_min;
        double e = energy_of(c, items, n, items[i].name, &is_min);
        assert_int_equal(is_min, 1);
        if (e < e_min) {
            e_second = e_min, second = lowest;
            e_min = e, lowest = items[i].name;
        } else if (e < e_second) {
            e_second = e, second = items[i].name;
        }
    }
    assert_string_equal(lowest, "zigzag");
    assert_string_equal(second, "striped");
    double tri_gap = e_second - e_min;
    assert_true(tri_gap > 0);
    assert_true(fitted_j1(c) > 0); /* antiferromagnetic nearest-neighbour coupling */
    pk_catalog_close(c, NULL);

    c = run_candidates(PK_LATTICE_SQUARE, 0, 4, 30.0, "square.h5", items, &n, &st, 2);
    assert_int_equal(st.n_failed, 0);
    int is_min;
    double e_cb = energy_of(c, items, n, "checkerboard", &is_min);
    assert_int_equal(is_min, 1);
    double next = INFINITY;
    for (size_t i = 0; i < n; i++)
        if (strcmp(items[i].name, "checkerboard") != 0)
            next = fmin(next, energy_of(c, items, n, items[i].name, &is_min));
    assert_true(next - e_cb > 10 * tri_gap); /* measured: 1.8e-4 against 7.6e-6 */
    assert_true(fitted_j1(c) > 0);
    pk_catalog_close(c, NULL);
}

/* The catalog is the same with 1 and 2 threads: records in the same order, energies equal to the
 * bit. */
static void test_threads(void **state)
{
    (void)state;
    pk_work_item items[16];
    size_t n;
    pk_explore_stats st;
    pk_catalog *a = run_candidates(PK_LATTICE_TRI, 2, 2, 60.0, "t1.h5", items, &n, &st, 1);
    pk_catalog *b = run_candidates(PK_LATTICE_TRI, 2, 2, 60.0, "t2.h5", items, &n, &st, 2);
    assert_int_equal(pk_catalog_n_records(a), pk_catalog_n_records(b));
    assert_int_equal(pk_catalog_n_minima(a), pk_catalog_n_minima(b));
    for (size_t r = 0; r < pk_catalog_n_records(a); r++) {
        pk_catalog_entry ea, eb;
        pk_catalog_get_record(a, r, &ea, NULL);
        pk_catalog_get_record(b, r, &eb, NULL);
        assert_string_equal(ea.start_key, eb.start_key);
        assert_int_equal(ea.method, eb.method);
        assert_memory_equal(&ea.energy, &eb.energy, sizeof(double));
        assert_int_equal(ea.minimum, eb.minimum);
    }
    pk_catalog_close(a, NULL);
    pk_catalog_close(b, NULL);
}

/* The preconditioned L-BFGS as a third relaxer of the explorer reaches, from every candidate of
 * the (2,2) array, the minimum NLopt's L-BFGS and FIRE reach: the same catalog minimum, the same
 * proof, the same energy. All three stop at max |grad| < 1e-9; near a minimum the energy error
 * is quadratic in the gradient, |g|^2 / (2 lambda_min) with |g| <= sqrt(n) 1e-9 (n ~ 10^3) and
 * lambda_min ~ 1e-3, ~1e-12 absolute against energies per impurity ~1e-2: 1e-10 relative is a
 * bound, not a fit. The catalog records the three methods and the preconditioner's settings. */
static void test_plbfgs_method(void **state)
{
    (void)state;
    pk_work_item items[16];
    size_t n;
    pk_explore_stats st;
    run_methods = PK_EXPLORE_FIRE | PK_EXPLORE_LBFGS | PK_EXPLORE_PLBFGS;
    pk_catalog *c = run_candidates(PK_LATTICE_TRI, 2, 2, 60.0, "three.h5", items, &n, &st, 2);
    run_methods = 0;
    assert_int_equal(st.n_failed, 0);
    assert_int_equal(st.n_disagree, 0);
    assert_int_equal(st.n_not_minimum, 0);
    assert_int_equal(pk_catalog_n_records(c), 3 * n);
    const pk_catalog_params *cp = pk_catalog_get_params(c);
    assert_string_equal(cp->methods, "fire,lbfgs,plbfgs");
    assert_non_null(strstr(cp->settings, "precond=flat"));
    for (size_t it = 0; it < n; it++) {
        pk_catalog_entry by[3];
        int seen = 0;
        for (size_t r = 0; r < pk_catalog_n_records(c); r++) {
            pk_catalog_entry e;
            assert_int_equal(pk_catalog_get_record(c, r, &e, NULL), PK_OK);
            if (strcmp(e.start_key, items[it].key) != 0)
                continue;
            assert_true(e.method == PK_METHOD_FIRE || e.method == PK_METHOD_LBFGS ||
                        e.method == PK_METHOD_PLBFGS);
            by[e.method] = e;
            seen |= 1 << e.method;
        }
        assert_int_equal(seen, 7);
        for (int k = 0; k < 3; k++) {
            assert_int_equal(by[k].status, PK_REC_OK);
            assert_int_equal(by[k].is_minimum, 1);
        }
        assert_int_equal(by[PK_METHOD_PLBFGS].minimum, by[PK_METHOD_LBFGS].minimum);
        assert_int_equal(by[PK_METHOD_PLBFGS].minimum, by[PK_METHOD_FIRE].minimum);
        assert_close(by[PK_METHOD_PLBFGS].energy_per_impurity,
                     by[PK_METHOD_LBFGS].energy_per_impurity, 1e-10, 0);
    }
    pk_catalog_close(c, NULL);

    pk_explore_opts o = pk_explore_opts_default();
    pk_err err;
    o.methods = 8; /* no such relaxer */
    assert_int_equal(pk_explore_check_opts(&o, &err), PK_EINVAL);
    o.methods = 0;
    assert_int_equal(pk_explore_check_opts(&o, &err), PK_EINVAL);
}

/* `pucker enumerate` killed with SIGKILL at several moments, then --resume'd to the end, gives
 * the same minima with the same energies as an uninterrupted run, and the file is readable after
 * every kill. */
static void test_kill_resume(void **state)
{
    (void)state;
    const char *bin = getenv("PUCKER");
    if (!bin || !*bin)
        bin = "./pucker";
    char ref[128], cut[128], cmd[512], out[4096];
    snprintf(ref, sizeof ref, "%s/ref.h5", dir);
    snprintf(cut, sizeof cut, "%s/cut.h5", dir);
    /* M = 6: 60 runs, ~2.2 s on an idle machine, so the first kill (at most 0.6 s in) always
     * interrupts work in flight */
    const char *args = "enumerate --array 4,4 --gamma 40 --max-impurities 6 --threads 2 --quiet";
    snprintf(cmd, sizeof cmd, "%s --catalog %s", args, ref);
    int st = tu_run_cli(cmd, out, sizeof out);
    if (st != 0)
        fail_msg("reference run failed (%d): %s", st, out);
    uint64_t seed = 7;
    int kills = 0;
    for (int attempt = 0; attempt < 12; attempt++) {
        pid_t pid = fork();
        assert_true(pid >= 0);
        if (pid == 0) {
            int devnull = open("/dev/null", O_WRONLY);
            dup2(devnull, 1);
            dup2(devnull, 2);
            execl(bin, bin, "enumerate", "--array", "4,4", "--gamma", "40", "--max-impurities", "6",
                  "--threads", "2", "--quiet", "--resume", "--catalog", cut, (char *)NULL);
            _exit(127);
        }
        /* kill after 0.05 .. 0.6 s */
        struct timespec ts = {0, (long)(50e6 + 550e6 * (0.5 + 0.5 * tu_rand(&seed)))};
        nanosleep(&ts, NULL);
        kill(pid, SIGKILL);
        int ws;
        waitpid(pid, &ws, 0);
        if (WIFSIGNALED(ws))
            kills++;
        /* the file, if any, is readable after every kill */
        if (access(cut, F_OK) == 0) {
            pk_err err;
            pk_catalog *c = pk_catalog_open_read(cut, &err);
            if (!c)
                fail_msg("after kill %d: %s", attempt, err.msg);
            pk_catalog_destroy(c);
        }
    }
    assert_true(kills > 0);
    snprintf(cmd, sizeof cmd, "%s --resume --catalog %s", args, cut);
    st = tu_run_cli(cmd, out, sizeof out);
    if (st != 0)
        fail_msg("resume failed (%d): %s", st, out);
    pk_err err;
    pk_catalog *a = pk_catalog_open_read(ref, &err), *b = pk_catalog_open_read(cut, &err);
    assert_non_null(a);
    assert_non_null(b);
    /* same set of (start, method) records and the same energy for each */
    assert_int_equal(pk_catalog_n_records(a), pk_catalog_n_records(b));
    assert_int_equal(pk_catalog_n_minima(a), pk_catalog_n_minima(b));
    for (size_t r = 0; r < pk_catalog_n_records(a); r++) {
        pk_catalog_entry ea;
        pk_catalog_get_record(a, r, &ea, NULL);
        int found = 0;
        for (size_t s = 0; s < pk_catalog_n_records(b) && !found; s++) {
            pk_catalog_entry eb;
            pk_catalog_get_record(b, s, &eb, NULL);
            if (strcmp(ea.start_key, eb.start_key) == 0 && ea.method == eb.method) {
                assert_memory_equal(&ea.energy, &eb.energy, sizeof(double));
                assert_string_equal(ea.final_key, eb.final_key);
                found = 1;
            }
        }
        if (!found)
            fail_msg("record %s (%s) missing after resume", ea.start_key,
                     pk_method_name(ea.method));
    }
    pk_catalog_destroy(a);
    pk_catalog_destroy(b);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_candidates),
        cmocka_unit_test(test_threads),
        cmocka_unit_test(test_plbfgs_method),
        cmocka_unit_test(test_kill_resume),
    };
    return cmocka_run_group_tests_name("explore", tests, setup, teardown);
}
