/* Out-of-memory behaviour of the library's main entry points. This executable is linked with
 * -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc,--wrap=strdup,--wrap=aligned_alloc (Makefile),
 * so every allocation made by libpucker.a (and by this file and testutil.c) goes through the
 * wrappers below; allocations inside the shared libraries (HDF5, CHOLMOD, NLopt, libc) do not.
 * For each entry point the k-th allocation is made to fail, k = 1, 2, ..., until the call makes
 * fewer than k allocations: every failing run must return an error code with a message (never
 * crash), and free everything it allocated (the wrappers keep the set of live blocks of the run,
 * so a leak fails here without LeakSanitizer, naming the entry point and k). Calls that write
 * files must leave no temporary or half-written file. */
#include <dirent.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "pucker/pucker.h"
#include "testutil.h"

/* -- the wrappers -- */

void *__real_malloc(size_t n);
void *__real_calloc(size_t n, size_t size);
void *__real_realloc(void *p, size_t n);
char *__real_strdup(const char *s);
void *__real_aligned_alloc(size_t align, size_t n);
void __real_free(void *p);
void *__wrap_malloc(size_t n);
void *__wrap_calloc(size_t n, size_t size);
void *__wrap_realloc(void *p, size_t n);
char *__wrap_strdup(const char *s);
void *__wrap_aligned_alloc(size_t align, size_t n);
void __wrap_free(void *p);

/* The live blocks of a run: an open-addressing set of pointers (deleted slots are tombstones;
 * the table is cleared between runs). 2^18 slots: the largest run here keeps a few thousand
 * blocks live. */
#define LIVE_BITS 18
#define LIVE_CAP ((size_t)1 << LIVE_BITS)
static void *live[LIVE_CAP];
static char tomb[LIVE_CAP];
static size_t n_live, n_used; /* live blocks; slots used (live + tombstones) */
static int live_overflow;

static pthread_mutex_t mu = PTHREAD_MUTEX_INITIALIZER;
static int armed;    /* count and track allocations */
static long n_calls; /* allocations seen since arming */
static long fail_at; /* the allocation number to fail (1-based), 0 = none */
static int failed;   /* fail_at was reached (and that allocation failed) */

static size_t slot_of(const void *p)
{
    uintptr_t h = (uintptr_t)p;
    h ^= h >> 17;
    h *= (uintptr_t)0x9E3779B97F4A7C15ull;
    return (size_t)(h >> (8 * sizeof h - LIVE_BITS)) & (LIVE_CAP - 1);
}

static void live_add(void *p)
{
    if (n_used >= LIVE_CAP / 2) {
        live_overflow = 1;
        return;
    }
    size_t s = slot_of(p);
    while (live[s] || tomb[s])
        s = (s + 1) & (LIVE_CAP - 1);
    live[s] = p;
    n_live++;
    n_used++;
}

static void live_remove(void *p)
{
    size_t s = slot_of(p);
    while (live[s] || tomb[s]) {
        if (live[s] == p) {
            live[s] = NULL;
            tomb[s] = 1;
            n_live--;
            return;
        }
        s = (s + 1) & (LIVE_CAP - 1);
    }
    /* not allocated during the run (e.g. by the test before arming): not ours to count */
}

/* One more allocation: 1 when it must fail. Called with mu held. */
static int next_fails(void)
{
    if (!armed)
        return 0;
    n_calls++;
    if (fail_at > 0 && n_calls == fail_at) {
        failed = 1;
        return 1;
    }
    return 0;
}

static void *track(void *p)
{
    if (p && armed)
        live_add(p);
    return p;
}

void *__wrap_malloc(size_t n)
{
    pthread_mutex_lock(&mu);
    void *p = next_fails() ? NULL : track(__real_malloc(n));
    pthread_mutex_unlock(&mu);
    return p;
}

void *__wrap_calloc(size_t n, size_t size)
{
    pthread_mutex_lock(&mu);
    void *p = next_fails() ? NULL : track(__real_calloc(n, size));
    pthread_mutex_unlock(&mu);
    return p;
}

void *__wrap_aligned_alloc(size_t align, size_t n)
{
    pthread_mutex_lock(&mu);
    void *p = next_fails() ? NULL : track(__real_aligned_alloc(align, n));
    pthread_mutex_unlock(&mu);
    return p;
}

char *__wrap_strdup(const char *s)
{
    pthread_mutex_lock(&mu);
    char *p = next_fails() ? NULL : track(__real_strdup(s));
    pthread_mutex_unlock(&mu);
    return p;
}

void *__wrap_realloc(void *p, size_t n)
{
    pthread_mutex_lock(&mu);
    void *q = NULL;
    if (!next_fails()) {
        q = __real_realloc(p, n);
        if (q && armed) {
            if (p)
                live_remove(p);
            live_add(q);
        }
    }
    pthread_mutex_unlock(&mu);
    return q;
}

void __wrap_free(void *p)
{
    if (!p)
        return;
    pthread_mutex_lock(&mu);
    if (armed)
        live_remove(p);
    __real_free(p);
    pthread_mutex_unlock(&mu);
}

static void arm(long k)
{
    pthread_mutex_lock(&mu);
    memset(live, 0, sizeof live);
    memset(tomb, 0, sizeof tomb);
    n_live = n_used = 0;
    live_overflow = 0;
    n_calls = 0;
    fail_at = k;
    failed = 0;
    armed = 1;
    pthread_mutex_unlock(&mu);
}

static void disarm(void)
{
    pthread_mutex_lock(&mu);
    armed = 0;
    pthread_mutex_unlock(&mu);
}

/* Stop and restart counting inside a run (the checks a scenario makes on its own output); the
 * blocks of the run stay tracked. */
static void pause_counting(void)
{
    pthread_mutex_lock(&mu);
    armed = 0;
    pthread_mutex_unlock(&mu);
}

static void resume_counting(void)
{
    pthread_mutex_lock(&mu);
    armed = 1;
    pthread_mutex_unlock(&mu);
}

/* -- the sweep -- */

/* A call under test: returns PK_OK or an error code (with err set); must free everything it
 * allocated whatever happens (the sweep checks). */
typedef int (*scenario_fn)(void *ctx, pk_err *err);

/* Run f with no failure (it must succeed; its allocation count n is measured), then with the
 * k-th allocation failing for k = 1 .. n (every k when n <= cap, else cap values spread evenly
 * with the first and the last). A failing run must return an error code equal to err.code with
 * a message; PK_ENOMEM, or another code in also_ok (0-terminated, may be NULL) where the
 * entry point documents one, with a message saying that memory ran out. A run that succeeds
 * although its allocation failed is accepted (the library has a fallback) and counted. No run may
 * leave a block allocated. */
static void sweep(const char *name, scenario_fn f, void *ctx, long cap, const int *also_ok)
{
    pk_err err = {0, ""};
    arm(0);
    int rc = f(ctx, &err);
    long n = n_calls;
    size_t leaked = n_live;
    disarm();
    if (rc != PK_OK)
        fail_msg("%s: the unfailed run returned %d: %s", name, rc, err.msg);
    if (leaked)
        fail_msg("%s: the unfailed run left %zu blocks allocated", name, leaked);
    assert_true(n > 0);
    long step = n <= cap ? 1 : (n + cap - 2) / (cap - 1);
    long n_runs = 0, n_fallback = 0;
    for (long k = 1; k <= n; k = (k < n && k + step > n) ? n : k + step) {
        err = (pk_err){0, ""};
        arm(k);
        rc = f(ctx, &err);
        int hit = failed, over = live_overflow;
        leaked = n_live;
        disarm();
        n_runs++;
        if (over)
            fail_msg("%s, allocation %ld failing: too many live blocks to track", name, k);
        if (leaked)
            fail_msg("%s, allocation %ld of %ld failing: %zu blocks left allocated (rc %d: %s)",
                     name, k, n, leaked, rc, err.msg);
        if (!hit)
            fail_msg("%s: allocation %ld of %ld was never made (the count is not deterministic)",
                     name, k, n);
        if (rc == PK_OK) {
            if (n_fallback++ < 8)
                print_message("%s: allocation %ld of %ld failed, the call succeeded\n", name, k, n);
            continue;
        }
        int ok = rc == PK_ENOMEM;
        for (const int *c = also_ok; c && *c && !ok; c++)
            ok = rc == *c;
        if (!ok)
            fail_msg("%s, allocation %ld of %ld failing: code %d, want PK_ENOMEM (%s)", name, k, n,
                     rc, err.msg);
        if (rc != PK_ENOMEM && !strstr(err.msg, "memory"))
            fail_msg("%s, allocation %ld failing: code %d without saying memory ran out (%s)", name,
                     k, rc, err.msg);
        if (err.code != rc || !err.msg[0])
            fail_msg("%s, allocation %ld failing: returned %d but err holds %d '%s'", name, k, rc,
                     err.code, err.msg);
    }
    print_message("%s: %ld allocations, %ld failing runs, %ld recovered\n", name, n, n_runs,
                  n_fallback);
}

/* -- shared inputs, made before any sweep (not counted) -- */

static char dir[256];
static pk_model *m_arr;               /* tri (2,2) array on hex(4), eps 0.1, gamma 60 */
static pk_model *m_r6;                /* the single impurity at R = 6 (test_landscape.c) */
static double *x_arr, *x_up, *x_down; /* relaxed states */
static double *x_start;               /* a perturbed state of m_arr */
static char cat_path[300], net_path[300];

static pk_model *model_arr(void)
{
    double kt = pk_kappa_tilde_for_gamma(PK_LATTICE_TRI, 0.1, 1.0, 60.0, PK_OMEGA0_LINEAR);
    return tu_model(PK_LATTICE_TRI, pk_cell_hex(4), (pk_impurities){PK_IMP_ARRAY, 2, 2, 0, NULL},
                    0.1, 1.0, kt);
}

static int setup(void **state)
{
    (void)state;
    if (tu_tmpdir_create(dir, sizeof dir, "oom") != 0)
        return -1;
    m_arr = model_arr();
    /* KT_R6 of test_landscape.c: the single impurity at R = 6 buckles (up and down minima) */
    m_r6 = tu_model(PK_LATTICE_TRI, pk_cell_hex(6), (pk_impurities){PK_IMP_SINGLE, 0, 0, 0, NULL},
                    0.1, 1.0, 0.02);
    static const signed char up = 1, spins[4] = {1, -1, 1, -1};
    double e;
    x_arr = tu_relaxed(m_arr, spins, 0.1, 0, 1e-10, &e);
    x_up = tu_relaxed(m_r6, &up, 0.1, 0, 1e-11, &e);
    x_down = tu_relaxed(m_r6, &up, -0.1, 0, 1e-11, &e);
    x_start = tu_perturbed_state(m_arr, 0.05, 0.01, 7);
    /* a copy of a committed catalog, and a network in another copy: minimum 0 joined to 1 and to
     * 2 by synthetic saddles (the network's rows only are read by the kinetics) */
    snprintf(cat_path, sizeof cat_path, "%s/cat.h5", dir);
    snprintf(net_path, sizeof net_path, "%s/net.h5", dir);
    if (tu_copy_file("catalog/tri_2_2_g23_cand.h5", cat_path) != 0 ||
        tu_copy_file("catalog/tri_2_2_g23_cand.h5", net_path) != 0)
        return -1;
    pk_err err = {0, ""};
    pk_network *n = pk_network_open(net_path, 8, 16, &err);
    if (!n) {
        print_error("pk_network_open: %s\n", err.msg);
        return -1;
    }
    size_t nm = pk_network_n_minima(n);
    if (nm < 3)
        return -1;
    for (size_t j = 0; j < nm; j++) {
        pk_minimum_rec mr = {2.0 + 0.1 * (double)j, 0.001 * (double)j, 1, 1};
        if (pk_network_set_minimum(n, j, &mr, &err) != PK_OK)
            return -1;
    }
    const size_t pa[2] = {0, 0}, pb[2] = {1, 2};
    for (int q = 0; q < 4; q++) { /* each saddle found from both of its minima */
        int s = q / 2;
        size_t a = q % 2 ? pb[s] : pa[s], b = q % 2 ? pa[s] : pb[s];
        pk_saddle_rec r;
        memset(&r, 0, sizeof r);
        r.minimum_from = (int64_t)a;
        r.n_equivalent = 1;
        r.energy = 0.02 + 0.01 * s;
        r.ln_prod_positive = 1.5;
        r.index = r.index_exact = 1;
        r.min_a = (int64_t)a;
        r.min_b = (int64_t)b;
        r.energy_a = 0.001 * (double)a;
        r.energy_b = 0.001 * (double)b;
        r.barrier_a = r.energy - r.energy_a;
        r.barrier_b = r.energy - r.energy_b;
        r.ln_prod_a = 2.0 + 0.1 * (double)a;
        r.ln_prod_b = 2.0 + 0.1 * (double)b;
        r.index_exact_a = r.index_exact_b = 1;
        snprintf(r.method, sizeof r.method, "synthetic");
        if (pk_network_append(n, &r, NULL, &err) != PK_OK) {
            print_error("pk_network_append: %s\n", err.msg);
            return -1;
        }
    }
    pk_network_close(n);
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    free(x_arr);
    free(x_up);
    free(x_down);
    free(x_start);
    pk_model_destroy(m_arr);
    pk_model_destroy(m_r6);
    return tu_tmpdir_remove(dir);
}

/* Whether dir holds a file whose name starts with prefix (the target or a temporary beside it);
 * the files found are printed. */
static int dir_has_file(const char *prefix)
{
    DIR *d = opendir(dir);
    assert_non_null(d);
    struct dirent *de;
    int found = 0;
    while ((de = readdir(d)))
        if (!strncmp(de->d_name, prefix, strlen(prefix))) {
            print_message("left in %s: %s\n", dir, de->d_name);
            found = 1;
        }
    closedir(d);
    return found;
}

/* -- the scenarios -- */

static int sc_model(void *ctx, pk_err *err)
{
    (void)ctx;
    pk_params p = {0.1, 1.0, 0.05};
    pk_cell c = pk_cell_hex(4);
    pk_mesh *mesh = pk_mesh_create(PK_LATTICE_TRI, &c, err);
    if (!mesh)
        return err->code;
    pk_mesh_destroy(mesh);
    pk_impurities arr = {PK_IMP_ARRAY, 2, 2, 0, NULL};
    pk_model *m = pk_model_create(PK_LATTICE_TRI, &c, &arr, &p, err);
    if (!m)
        return err->code;
    pk_model_destroy(m);
    const long sites[4] = {0, 0, 2, 0};
    pk_impurities ls = {PK_IMP_SITES, 0, 0, 2, sites};
    pk_cell cs = pk_cell_square(4);
    m = pk_model_create(PK_LATTICE_SQUARE, &cs, &ls, &p, err);
    if (!m)
        return err->code;
    pk_params p2 = {0.05, 1.0, 0.1};
    pk_model *m2 = pk_model_with_params(m, &p2, err);
    pk_model_destroy(m);
    if (!m2)
        return err->code;
    pk_model_destroy(m2);
    return PK_OK;
}

/* pk_relax from the same perturbed start with the given method */
static int relax_with(pk_method method, pk_err *err)
{
    size_t nd = pk_model_n_dof(m_arr);
    double *x = malloc(nd * sizeof *x);
    if (!x)
        return pk_err_set(err, PK_ENOMEM, "test: no memory");
    memcpy(x, x_start, nd * sizeof *x);
    pk_relax_opts o = pk_relax_opts_default();
    o.method = method;
    o.grad_tol = 1e-6; /* a short run: the allocations are made before the first step */
    pk_relax_result r;
    pk_precond_opts po = pk_precond_opts_default();
    int rc = method == PK_METHOD_PLBFGS ? pk_relax_precond(m_arr, x, &o, &po, &r, err)
                                        : pk_relax(m_arr, x, &o, &r, err);
    free(x);
    return rc;
}

static int sc_relax_fire(void *ctx, pk_err *err)
{
    (void)ctx;
    return relax_with(PK_METHOD_FIRE, err);
}

static int sc_relax_lbfgs(void *ctx, pk_err *err)
{
    (void)ctx;
    return relax_with(PK_METHOD_LBFGS, err);
}

static int sc_relax_plbfgs(void *ctx, pk_err *err)
{
    (void)ctx;
    return relax_with(PK_METHOD_PLBFGS, err);
}

static int sc_hessian(void *ctx, pk_err *err)
{
    (void)ctx;
    pk_hessian *h = pk_hessian_create(m_arr, err);
    if (!h)
        return err->code;
    pk_hessian_opts o = pk_hessian_opts_default();
    pk_hessian_result r;
    size_t nd = pk_model_n_dof(m_arr);
    double *mode = malloc(nd * sizeof *mode);
    signed char signs[4];
    int rc = mode ? pk_hessian_check(h, x_arr, &o, &r, mode, signs, err)
                  : pk_err_set(err, PK_ENOMEM, "test: no memory");
    if (rc == PK_OK && !r.is_minimum)
        rc = pk_err_set(err, PK_ENUMERIC, "the relaxed state is not proved a minimum");
    free(mode);
    pk_hessian_destroy(h);
    return rc;
}

static int sc_newton(void *ctx, pk_err *err)
{
    (void)ctx;
    size_t nd = pk_model_n_dof(m_arr);
    double *x = malloc(nd * sizeof *x);
    pk_hessian *h = pk_hessian_create(m_arr, err);
    int rc = PK_OK;
    if (!x)
        rc = pk_err_set(err, PK_ENOMEM, "test: no memory");
    else if (!h)
        rc = err->code;
    else {
        memcpy(x, x_arr, nd * sizeof *x);
        pk_newton_opts o = pk_newton_opts_default();
        pk_newton_result r;
        rc = pk_hessian_newton(h, x, &o, &r, err);
    }
    pk_hessian_destroy(h);
    free(x);
    return rc;
}

static int sc_threshold(void *ctx, pk_err *err)
{
    (void)ctx;
    pk_threshold_opts o = pk_threshold_opts_default();
    pk_threshold_result r;
    size_t nd = pk_model_n_dof(m_arr);
    double *x = malloc(nd * sizeof *x), *mode = malloc(nd * sizeof *mode);
    signed char signs[4];
    int rc = x && mode ? pk_threshold_linear(m_arr, &o, &r, x, mode, signs, err)
                       : pk_err_set(err, PK_ENOMEM, "test: no memory");
    free(x);
    free(mode);
    return rc;
}

static int sc_enum(void *ctx, pk_err *err)
{
    (void)ctx;
    const pk_lattice_kind kinds[2] = {PK_LATTICE_TRI, PK_LATTICE_SQUARE};
    const long arr[2][2] = {{2, 2}, {0, 2}};
    for (int t = 0; t < 2; t++) {
        pk_superlattice sl;
        int rc = pk_superlattice_init(kinds[t], arr[t][0], arr[t][1], &sl, err);
        if (rc != PK_OK)
            return rc;
        pk_enum *e = pk_enum_create(&sl, 6, err);
        if (!e)
            return err->code;
        pk_enum_destroy(e);
    }
    return PK_OK;
}

static int sc_spins(void *ctx, pk_err *err)
{
    (void)ctx;
    signed char s0[4], s1[4];
    int rc = pk_spins_parse(m_arr, "striped", s0, err);
    if (rc != PK_OK)
        return rc;
    const double h[4] = {0.1, -0.1, 0.1, 0.1};
    char key[128];
    pk_classify_opts o = pk_classify_opts_default();
    pk_classify_result r;
    assert_true(pk_pattern_key_cap(4) <= sizeof key);
    rc = pk_spins_classify(m_arr, h, s0, &o, s1, NULL, key, sizeof key, &r, err);
    if (rc != PK_OK)
        return rc;
    return pk_spins_parse(m_arr, key, s0, err); /* the canonical key laid back on the cell */
}

static int sc_fit(void *ctx, pk_err *err)
{
    (void)ctx;
    enum { N = 12 };
    double phi[N * 3], e[N], w[N], res[N], loo[N];
    int out[N];
    uint64_t st = 3;
    for (int i = 0; i < N; i++) {
        for (int s = 0; s < 3; s++)
            phi[3 * i + s] = 3 * tu_rand(&st);
        e[i] = 1 + 0.1 * phi[3 * i] - 0.02 * phi[3 * i + 1] + 1e-4 * tu_rand(&st);
        w[i] = 1 + i % 3;
    }
    pk_fit_opts o = pk_fit_opts_default();
    pk_fit_result r;
    int rc = pk_fit_couplings(N, phi, e, NULL, &o, &r, res, loo, out, err);
    if (rc != PK_OK)
        return rc;
    return pk_fit_couplings(N, phi, e, w, &o, &r, res, loo, out, err);
}

static int sc_catalog_read(void *ctx, pk_err *err)
{
    (void)ctx;
    pk_catalog *c = pk_catalog_open_read(cat_path, err);
    if (!c)
        return err->code;
    int rc = PK_OK;
    double *x = NULL;
    size_t nr = pk_catalog_n_records(c), nm = pk_catalog_n_minima(c);
    for (size_t i = 0; i < nr && rc == PK_OK; i++) {
        pk_catalog_entry en;
        rc = pk_catalog_get_record(c, i, &en, err);
    }
    for (size_t j = 0; j < nm && rc == PK_OK; j++) {
        pk_catalog_minimum mn;
        rc = pk_catalog_get_minimum(c, j, &mn, err);
    }
    if (rc == PK_OK) {
        pk_model *m = pk_catalog_record_model(c, 0, err);
        if (!m)
            rc = err->code;
        else {
            size_t nd = pk_model_n_dof(m);
            x = malloc(nd * sizeof *x);
            rc = x ? pk_catalog_read_coords(c, 0, x, nd, err)
                   : pk_err_set(err, PK_ENOMEM, "test: no memory");
            pk_model_destroy(m);
        }
    }
    if (rc == PK_OK) {
        size_t ng;
        pk_catalog_ranked *rk = pk_catalog_rank_minima(c, &ng, err);
        if (!rk)
            rc = err->code;
        free(rk);
    }
    free(x);
    pk_catalog_destroy(c);
    return rc;
}

/* pk_state_save: a failed save leaves no file (nor a temporary one) behind */
static int sc_state_save(void *ctx, pk_err *err)
{
    (void)ctx;
    char path[400];
    snprintf(path, sizeof path, "%s/state.h5", dir);
    pk_state_info info = pk_state_info_default();
    int rc = pk_state_save(path, m_arr, x_arr, &info, err);
    if (rc != PK_OK) {
        if (dir_has_file("state.h5"))
            fail_msg("failed pk_state_save (%s) left a file in %s", err->msg, dir);
        return rc;
    }
    pk_model *m = NULL;
    double *x = NULL;
    rc = pk_state_load(path, &m, &x, &info, err);
    pk_model_destroy(m);
    free(x);
    remove(path);
    return rc;
}

/* A catalog written by the explorer (one start, L-BFGS, Hessian proof) and closed (its compact
 * rewrite): a failing run leaves either no catalog or one that opens, and no temporary or lock
 * file. A relaxation that fails inside the explorer is a failure record, not an error of the run
 * (explore.h), so such runs count as recovered. */
static int sc_catalog_write(void *ctx, pk_err *err)
{
    (void)ctx;
    char path[400];
    snprintf(path, sizeof path, "%s/new.h5", dir);
    pk_explore_opts o = pk_explore_opts_default();
    o.lattice = PK_LATTICE_TRI;
    o.array_n = o.array_m = 2;
    o.params = pk_model_params(m_arr);
    o.methods = PK_EXPLORE_LBFGS;
    pk_work_item it;
    memset(&it, 0, sizeof it);
    it.cell = pk_cell_hex(4);
    snprintf(it.key, sizeof it.key, "+-+-");
    pk_catalog_params cp = pk_explore_catalog_params(&o, "test", "", PK_OMEGA0_LINEAR);
    pk_catalog *c = pk_catalog_open(path, &cp, PK_CATALOG_CREATE, NULL, err);
    int rc = c ? PK_OK : err->code;
    pk_explore_stats st;
    memset(&st, 0, sizeof st);
    if (c) {
        rc = pk_explore_run(&o, &it, 1, c, &st, err);
        pk_err e2 = {0, ""};
        int rc2 = pk_catalog_close(c, &e2);
        if (rc == PK_OK && rc2 != PK_OK) {
            rc = rc2;
            *err = e2;
        }
    }
    pause_counting();
    struct stat sb;
    if (stat(path, &sb) == 0) {
        pk_err e3 = {0, ""};
        pk_catalog *r = pk_catalog_open_read(path, &e3);
        if (!r)
            fail_msg("the catalog left by a run that returned %d (%s) does not open: %s", rc,
                     err->msg, e3.msg);
        /* a run that survived its failed allocation must count it as failed: a failure record,
         * or an item that could not be run (explore.h) */
        if (rc == PK_OK && failed &&
            (st.n_failed != 1 || pk_catalog_n_failures(r) != 1 - (st.n_done == 0)))
            fail_msg("allocation %ld failed, the explorer returned PK_OK, but it counts %zu "
                     "failed runs of %zu done and the catalog %zu failure records",
                     fail_at, st.n_failed, st.n_done, pk_catalog_n_failures(r));
        pk_catalog_destroy(r);
        remove(path);
    }
    if (dir_has_file("new.h5"))
        fail_msg("a catalog run that returned %d (%s) left files beside the catalog", rc, err->msg);
    resume_counting();
    return rc;
}

static int sc_saddle(void *ctx, pk_err *err)
{
    (void)ctx;
    pk_saddle_opts o = pk_saddle_opts_default();
    pk_saddle *s = pk_saddle_create(m_r6, &o, err);
    if (!s)
        return err->code;
    size_t flip = 0;
    pk_saddle_result r;
    int rc = pk_saddle_run(s, x_up, &flip, 1, &r, err);
    pk_saddle_destroy(s);
    return rc;
}

static int sc_neb(void *ctx, pk_err *err)
{
    (void)ctx;
    pk_neb_opts o = pk_neb_opts_default();
    pk_neb *b = pk_neb_create(m_r6, &o, err);
    if (!b)
        return err->code;
    pk_neb_result r;
    int rc = pk_neb_run(b, x_up, x_down, &r, err);
    pk_neb_destroy(b);
    return rc;
}

static int sc_kinetics(void *ctx, pk_err *err)
{
    (void)ctx;
    pk_network *n = pk_network_open_read(net_path, err);
    if (!n)
        return err->code;
    size_t nm = pk_network_n_minima(n);
    double T = 0.005, tau, mean, se;
    pk_escape *esc = malloc(nm * sizeof *esc);
    double *p = malloc(nm * sizeof *p), *rate = malloc(nm * nm * sizeof *rate);
    int rc = esc && p && rate ? PK_OK : pk_err_set(err, PK_ENOMEM, "test: no memory");
    if (rc == PK_OK)
        rc = pk_kinetics_escape(n, T, esc, err);
    if (rc == PK_OK)
        rc = pk_kinetics_rate_matrix(n, T, rate, err);
    if (rc == PK_OK)
        rc = pk_kinetics_boltzmann(n, T, p, err);
    if (rc == PK_OK)
        rc = pk_kinetics_mfpt(n, T, 0, 2, &tau, err);
    if (rc == PK_OK)
        rc = pk_kinetics_kmc(n, T, 0, 2, 50, 10000, 5, &mean, &se, err);
    free(esc);
    free(p);
    free(rate);
    pk_network_close(n);
    return rc;
}

static int sc_dgraph(void *ctx, pk_err *err)
{
    (void)ctx;
    const double e[5] = {0.0, 1.0, 2.0, 0.5, 1.5};
    const pk_dgraph_edge ed[4] = {{0, 1, 2.5}, {1, 2, 3.0}, {0, 3, 1.2}, {3, 4, 2.0}};
    pk_dgraph *g = pk_dgraph_build(5, e, 4, ed, NULL, err);
    if (!g)
        return err->code;
    char path[400];
    snprintf(path, sizeof path, "%s/tree.svg", dir);
    int rc = pk_dgraph_write_svg(g, path, NULL, NULL, "E", err);
    pk_dgraph_destroy(g);
    remove(path);
    return rc;
}

static int sc_cluster(void *ctx, pk_err *err)
{
    (void)ctx;
    pk_superlattice sl;
    int rc = pk_superlattice_init(PK_LATTICE_TRI, 2, 2, &sl, err);
    if (rc != PK_OK)
        return rc;
    pk_cluster_spec sp = {2.0, 0.0};
    pk_cluster_set *cs = pk_cluster_set_create(&sl, &sp, err);
    if (!cs)
        return err->code;
    pk_enum *en = pk_enum_create(&sl, 8, err);
    size_t no = pk_cluster_set_n_orbits(cs);
    size_t n = en ? pk_enum_n_patterns(en) : 0;
    double *f = n ? malloc(n * no * sizeof *f) : NULL, *e = n ? malloc(n * sizeof *e) : NULL;
    if (!en)
        rc = err->code;
    else if (!f || !e)
        rc = pk_err_set(err, PK_ENOMEM, "test: no memory");
    for (size_t i = 0; i < n && rc == PK_OK; i++) {
        rc = pk_cluster_features_key(cs, pk_enum_pattern(en, i)->key, &f[i * no], NULL, err);
        e[i] = 0.1;
        for (size_t a = 0; a < no; a++)
            e[i] += 1e-3 / (double)(1 + a) * f[i * no + a];
        e[i] += 1e-6 * (double)(i % 5);
    }
    if (rc == PK_OK) {
        pk_cluster_fit_opts o = pk_cluster_fit_opts_default();
        pk_cluster_fit r;
        rc = pk_cluster_fit_run(n, no, f, e, NULL, &o, &r, err);
    }
    free(f);
    free(e);
    pk_enum_destroy(en);
    pk_cluster_set_destroy(cs);
    return rc;
}

static int sc_fourier(void *ctx, pk_err *err)
{
    (void)ctx;
    pk_fourier_opts o = pk_fourier_opts_default();
    o.pattern = PK_PATTERN_ZIGZAG;
    o.n = 2;
    o.R = 8;
    pk_fourier *f = pk_fourier_create(&o, err);
    if (!f)
        return err->code;
    pk_fourier_landau l;
    int rc = pk_fourier_landau_get(f, &l, err);
    pk_fourier_destroy(f);
    if (rc != PK_OK)
        return rc;
    pk_fourier_row rows[3];
    o.pattern = PK_PATTERN_FERRO;
    return pk_fourier_scan(&o, 3, rows, err);
}

/* -- the tests: one per entry point, so that a failure names it -- */

/* Caps on the failing runs per entry point: every allocation where the count is small; the
 * saddle search and the band relax to convergence after a late failure, so they are sampled. */
#define CAP_ALL 100000
#define CAP_SLOW 40

#define OOM_TEST(NAME, FN, CAP, ALSO)                                                              \
    static void test_oom_##NAME(void **state)                                                      \
    {                                                                                              \
        (void)state;                                                                               \
        sweep(#NAME, FN, NULL, CAP, ALSO);                                                         \
    }

OOM_TEST(model, sc_model, CAP_ALL, NULL)
OOM_TEST(relax_fire, sc_relax_fire, CAP_ALL, NULL)
OOM_TEST(relax_lbfgs, sc_relax_lbfgs, CAP_ALL, NULL)
OOM_TEST(relax_plbfgs, sc_relax_plbfgs, CAP_ALL, NULL)
OOM_TEST(hessian, sc_hessian, CAP_ALL, NULL)
OOM_TEST(newton, sc_newton, CAP_ALL, NULL)
OOM_TEST(threshold, sc_threshold, CAP_ALL, NULL)
OOM_TEST(enum, sc_enum, CAP_ALL, NULL)
OOM_TEST(spins, sc_spins, CAP_ALL, NULL)
OOM_TEST(fit, sc_fit, CAP_ALL, NULL)
OOM_TEST(catalog_read, sc_catalog_read, CAP_ALL, NULL)
OOM_TEST(state_save, sc_state_save, CAP_ALL, NULL)
/* pk_catalog_close documents PK_EIO for a failed compact rewrite (the catalog stays valid) */
static const int close_codes[] = {PK_EIO, 0};
OOM_TEST(catalog_write, sc_catalog_write, CAP_SLOW, close_codes)
OOM_TEST(saddle, sc_saddle, CAP_SLOW, NULL)
OOM_TEST(neb, sc_neb, CAP_SLOW, NULL)
OOM_TEST(kinetics, sc_kinetics, CAP_ALL, NULL)
OOM_TEST(dgraph, sc_dgraph, CAP_ALL, NULL)
OOM_TEST(cluster, sc_cluster, CAP_ALL, NULL)
OOM_TEST(fourier, sc_fourier, CAP_ALL, NULL)

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_oom_model),         cmocka_unit_test(test_oom_relax_fire),
        cmocka_unit_test(test_oom_relax_lbfgs),   cmocka_unit_test(test_oom_relax_plbfgs),
        cmocka_unit_test(test_oom_hessian),       cmocka_unit_test(test_oom_newton),
        cmocka_unit_test(test_oom_threshold),     cmocka_unit_test(test_oom_enum),
        cmocka_unit_test(test_oom_spins),         cmocka_unit_test(test_oom_fit),
        cmocka_unit_test(test_oom_catalog_read),  cmocka_unit_test(test_oom_state_save),
        cmocka_unit_test(test_oom_catalog_write), cmocka_unit_test(test_oom_saddle),
        cmocka_unit_test(test_oom_neb),           cmocka_unit_test(test_oom_kinetics),
        cmocka_unit_test(test_oom_dgraph),        cmocka_unit_test(test_oom_cluster),
        cmocka_unit_test(test_oom_fourier),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
