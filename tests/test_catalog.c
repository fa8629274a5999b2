/* Catalogs of minima (catalog.h): write/read round trip of real relaxations, duplicate merging,
 * FIRE/L-BFGS disagreement flags, failure records, resume and parameter checks, the writer lock,
 * SIGKILL at random moments, a full disk (file-size limit), hostile files, merging, and the
 * `pucker catalog` commands. The bad files are made here with HDF5 directly. */
#include "testutil.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <hdf5.h>
#include <hdf5_hl.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "explorer/catalog_index.h"
#include "pucker/catalog.h"
#include "pucker/store.h"

static char dir[64];
static char out[1 << 17];

static void path_in(char *buf, size_t cap, const char *name)
{
    snprintf(buf, cap, "%s/%s", dir, name);
}

/* -- real relaxations to store -- */

#define GAMMA 200.0 /* well above the (2,2) array's buckling threshold: all patterns buckle */
#define EPS 0.1

typedef struct {
    pk_model *m;
    pk_catalog_record rec;
    char start_key[64], initial[32], final[32], final_key[32];
    double *x, *heights, *is, *ib;
} relaxed;

static pk_catalog_params run_params(double eps)
{
    pk_catalog_params p = pk_catalog_params_default();
    snprintf(p.run_kind, sizeof p.run_kind, "test");
    p.lattice = PK_LATTICE_TRI;
    p.imp_kind = PK_IMP_ARRAY;
    p.array_n = 2;
    p.array_m = 2;
    p.eps = eps;
    p.k = 1.0;
    p.kappa_tilde = pk_kappa_tilde_for_gamma(PK_LATTICE_TRI, EPS, 1.0, GAMMA, PK_OMEGA0_LINEAR);
    p.gamma = pk_gamma_of(PK_LATTICE_TRI, eps, 1.0, p.kappa_tilde, PK_OMEGA0_LINEAR);
    p.seed = 7;
    snprintf(p.settings, sizeof p.settings, "test-suite");
    return p;
}

static pk_model *run_model(double eps)
{
    pk_catalog_params p = run_params(eps);
    return tu_model(PK_LATTICE_TRI, pk_cell_hex(4), (pk_impurities){PK_IMP_ARRAY, 2, 2, 0, NULL},
                    eps, 1.0, p.kappa_tilde);
}

/* A stand-in for the canonical key of the enumeration: the pattern up to the global flip. */
static void flip_key(const char *pat, char *key)
{
    size_t n = strlen(pat);
    int flip = 0;
    for (size_t i = 0; i < n; i++)
        if (pat[i] != '0') {
            flip = pat[i] == '-';
            break;
        }
    for (size_t i = 0; i < n; i++)
        key[i] = !flip ? pat[i] : pat[i] == '+' ? '-' : pat[i] == '-' ? '+' : '0';
    key[n] = '\0';
}

/* Relax `pattern` on m with `method` (max_evals 0 = default budget) and fill a record. */
static void relax_case(relaxed *r, pk_model *m, const char *pattern, pk_method method,
                       long max_evals)
{
    memset(r, 0, sizeof *r);
    r->m = m;
    size_t ni = pk_model_n_impurities(m), nd = pk_model_n_dof(m);
    r->x = malloc(nd * sizeof *r->x);
    r->heights = malloc(ni * sizeof(double));
    r->is = malloc(ni * sizeof(double));
    r->ib = malloc(ni * sizeof(double));
    signed char spins[32];
    pk_err err;
    assert_int_equal(pk_spins_parse(m, pattern, spins, &err), PK_OK);
    pk_model_reference_state(m, r->x);
    pk_spins_apply(m, spins, 0.1, r->x);
    pk_relax_opts ro = pk_relax_opts_default();
    ro.method = method;
    if (max_evals)
        ro.max_evals = max_evals;
    pk_catalog_record *c = &r->rec;
    *c = pk_catalog_record_default();
    if (pk_relax(m, r->x, &ro, &c->relax, &err) != PK_OK)
        fail_msg("pk_relax: %s", err.msg);
    pk_ws_cells *ws = pk_ws_cells_create(m, &err);
    assert_non_null(ws);
    assert_int_equal(pk_observe(m, ws, r->x, &c->obs, r->heights, r->is, r->ib, &err), PK_OK);
    pk_ws_cells_destroy(ws);
    snprintf(r->initial, sizeof r->initial, "%s", pattern);
    for (size_t q = 0; q < ni; q++) /* 1e-3 a0: buckled heights here are ~0.5 a0 */
        r->final[q] = r->heights[q] > 1e-3 ? '+' : r->heights[q] < -1e-3 ? '-' : '0';
    r->final[ni] = '\0';
    flip_key(r->final, r->final_key);
    snprintf(r->start_key, sizeof r->start_key, "hex4/%s", pattern);
    c->start_key = r->start_key;
    c->initial_pattern = r->initial;
    c->final_pattern = r->final;
    c->final_key = r->final_key;
    c->method = method;
    c->status = c->relax.converged ? PK_REC_OK : PK_REC_NOT_CONVERGED;
    c->message = c->relax.converged ? NULL : "budget spent";
    c->heights = r->heights;
    c->imp_stretch = r->is;
    c->imp_bend = r->ib;
    c->seed = 7;
    c->x = r->x;
}

static void relaxed_free(relaxed *r)
{
    free(r->x);
    free(r->heights);
    free(r->is);
    free(r->ib);
}

static pk_catalog *open_or_fail(const char *path, const pk_catalog_params *p, pk_catalog_mode mode,
                                int sync)
{
    pk_catalog_opts o = pk_catalog_opts_default();
    o.sync = sync;
    pk_err err;
    pk_catalog *c = pk_catalog_open(path, p, mode, &o, &err);
    if (!c)
        fail_msg("pk_catalog_open(%s): %s", path, err.msg);
    return c;
}

static pk_catalog_added append_or_fail(pk_catalog *c, const pk_model *m, const pk_catalog_record *r)
{
    pk_catalog_added a;
    pk_err err;
    if (pk_catalog_append(c, m, r, &a, &err) != PK_OK)
        fail_msg("pk_catalog_append: %s", err.msg);
    return a;
}

static void close_or_fail(pk_catalog *c)
{
    pk_err err;
    if (pk_catalog_close(c, &err) != PK_OK)
        fail_msg("pk_catalog_close: %s", err.msg);
}

static pk_catalog *read_or_fail(const char *path)
{
    pk_err err;
    pk_catalog *c = pk_catalog_open_read(path, &err);
    if (!c)
        fail_msg("pk_catalog_open_read(%s): %s", path, err.msg);
    return c;
}

/* Stored record e must hold exactly what r handed over (bit for bit: it is a copy). */
static void expect_entry(const pk_catalog_entry *e, const pk_catalog_record *r, const pk_model *m)
{
    assert_string_equal(e->start_key, r->start_key);
    assert_string_equal(e->initial_pattern, r->initial_pattern);
    assert_string_equal(e->final_pattern, r->final_pattern ? r->final_pattern : "");
    assert_string_equal(e->final_key, r->final_key ? r->final_key : "");
    assert_string_equal(e->message, r->message ? r->message : "");
    assert_int_equal(e->method, r->method);
    assert_int_equal(e->status, r->status);
    assert_int_equal(e->stop, r->relax.stop);
    assert_true(e->energy == r->relax.energy);
    assert_true(e->e_stretch == r->relax.parts.stretch);
    assert_true(e->e_bend == r->relax.parts.bend);
    assert_true(e->max_grad == r->relax.max_grad);
    assert_true(e->rms_height == r->obs.rms_height);
    assert_true(e->area == r->obs.area);
    assert_int_equal(e->iterations, r->relax.iterations);
    assert_int_equal(e->evaluations, r->relax.evaluations);
    assert_int_equal(e->is_minimum, r->is_minimum);
    assert_int_equal(e->seed, r->seed);
    assert_string_equal(e->pucker_version, PUCKER_VERSION);
    size_t ni = pk_model_n_impurities(m);
    assert_int_equal(e->n_impurities, ni);
    assert_int_equal(e->n_nodes, pk_model_n_nodes(m));
    assert_close(e->energy_per_impurity, r->relax.energy / (double)ni, 1e-15, 0);
    for (size_t q = 0; q < ni; q++) {
        assert_true(e->impurities[q].height == r->heights[q]);
        assert_true(e->impurities[q].e_stretch == r->imp_stretch[q]);
        assert_true(e->impurities[q].e_bend == r->imp_bend[q]);
    }
    pk_cell c = pk_mesh_cell(pk_model_mesh(m));
    assert_int_equal(e->cell.a11, c.a11);
    assert_int_equal(e->cell.a22, c.a22);
    pk_params p = pk_model_params(m);
    assert_true(e->eps == p.eps && e->k == p.k && e->kappa_tilde == p.kappa_tilde);
    assert_int_equal(e->array_n, 2);
    assert_int_equal(e->lattice, PK_LATTICE_TRI);
}

/* -- round trip -- */

static const char *patterns[] = {"++++", "----", "+-+-", "-+-+", "+++-"};
#define N_PAT (sizeof patterns / sizeof patterns[0])

static void test_round_trip(void **state)
{
    (void)state;
    char path[128];
    path_in(path, sizeof path, "round.h5");
    pk_catalog_params p = run_params(EPS);
    pk_model *m = run_model(EPS);
    relaxed rs[2 * N_PAT];
    pk_catalog *c = open_or_fail(path, &p, PK_CATALOG_CREATE, 1);
    pk_catalog_added added[2 * N_PAT];
    for (size_t i = 0; i < 2 * N_PAT; i++) {
        relax_case(&rs[i], m, patterns[i / 2], i % 2 ? PK_METHOD_LBFGS : PK_METHOD_FIRE, 0);
        assert_int_equal(rs[i].rec.status, PK_REC_OK);
        rs[i].rec.is_minimum = 1; /* a verdict to carry (the Hessian is another module's) */
        rs[i].rec.lowest_eigenvalue = 0.01 * (double)(i + 1);
        rs[i].rec.n_negative = 0;
        assert_false(pk_catalog_has(c, rs[i].rec.start_key, rs[i].rec.method));
        added[i] = append_or_fail(c, m, &rs[i].rec);
        assert_true(pk_catalog_has(c, rs[i].rec.start_key, rs[i].rec.method));
        assert_int_equal(added[i].record, i);
    }
    /* up to the flip, three final patterns: ferro, stripes, +++- */
    assert_int_equal(pk_catalog_n_minima(c), 3);
    assert_int_equal(added[0].minimum, 0);
    assert_true(added[0].is_new_minimum);
    for (size_t i = 1; i < 4; i++) /* ++++ by both methods and ---- by both: one minimum */
        assert_int_equal(added[i].minimum, 0);
    assert_int_equal(added[4].minimum, 1);
    assert_int_equal(added[8].minimum, 2);
    assert_int_equal(added[1].other_method, 0);
    assert_false(added[1].disagrees);
    close_or_fail(c);

    c = read_or_fail(path);
    assert_int_equal(pk_catalog_n_records(c), 2 * N_PAT);
    assert_int_equal(pk_catalog_n_minima(c), 3);
    assert_int_equal(pk_catalog_n_failures(c), 0);
    const pk_catalog_params *q = pk_catalog_get_params(c);
    assert_int_equal(pk_catalog_params_diff(q, &p, PK_PARAMS_RESUME, NULL, 0), 0);
    assert_string_equal(q->settings, "test-suite");
    for (size_t i = 0; i < 2 * N_PAT; i++) {
        pk_catalog_entry e;
        pk_err err;
        assert_int_equal(pk_catalog_get_record(c, i, &e, &err), PK_OK);
        expect_entry(&e, &rs[i].rec, m);
        assert_true(e.lowest_eigenvalue == rs[i].rec.lowest_eigenvalue);
        /* coordinates: the first record of each minimum keeps its own; the others read the
         * minimum's, which are the same state to relaxation accuracy */
        size_t nd = pk_model_n_dof(m);
        double *x = malloc(nd * sizeof *x);
        assert_int_equal(pk_catalog_read_coords(c, i, x, nd, &err), PK_OK);
        if (e.is_new_minimum) {
            assert_true(e.has_coords);
            assert_memory_equal(x, rs[i].x, nd * sizeof *x);
        }
        pk_model *mm = pk_catalog_record_model(c, i, &err);
        assert_non_null(mm);
        pk_evaluator *ev = pk_evaluator_create(mm, NULL);
        /* the stored coordinates of the minimum reproduce this record's energy: same state,
         * and FIRE/L-BFGS ends agree to ~1e-14 relative (docs/catalog.md) */
        assert_close(pk_energy_eval(ev, x, NULL, NULL), e.energy, 1e-12, 0);
        pk_evaluator_destroy(ev);
        pk_model_destroy(mm);
        free(x);
    }
    pk_catalog_minimum mn;
    pk_err err;
    assert_int_equal(pk_catalog_get_minimum(c, 0, &mn, &err), PK_OK);
    assert_int_equal(mn.n_reached, 4);
    assert_int_equal(mn.record, 0);
    assert_int_equal(mn.flags, 0);
    size_t recs[8];
    assert_int_equal(pk_catalog_minimum_records(c, 0, recs, 8), 4);
    assert_int_equal(recs[3], 3);
    assert_int_equal(pk_catalog_get_minimum(c, 3, &mn, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "no minimum 3"));
    pk_catalog_destroy(c);
    for (size_t i = 0; i < 2 * N_PAT; i++)
        relaxed_free(&rs[i]);
    pk_model_destroy(m);
}

/* -- duplicates, disagreements, failures -- */

static void test_dedup_and_flags(void **state)
{
    (void)state;
    char path[128];
    path_in(path, sizeof path, "dedup.h5");
    pk_catalog_params p = run_params(EPS);
    pk_model *m = run_model(EPS);
    relaxed base;
    relax_case(&base, m, "+-+-", PK_METHOD_FIRE, 0);
    pk_catalog *c = open_or_fail(path, &p, PK_CATALOG_CREATE, 0);
    pk_catalog_record r = base.rec;
    double e0 = base.rec.relax.energy;

    /* energies per impurity within dedup_rtol = 1e-8 join; 1e-6 apart do not */
    r.start_key = "a";
    pk_catalog_added a0 = append_or_fail(c, m, &r);
    r.start_key = "b";
    r.relax.energy = e0 * (1 + 0.5e-8);
    pk_catalog_added a1 = append_or_fail(c, m, &r);
    r.start_key = "c";
    r.relax.energy = e0 * (1 + 1e-6);
    pk_catalog_added a2 = append_or_fail(c, m, &r);
    assert_int_equal(a1.minimum, a0.minimum);
    assert_false(a1.is_new_minimum);
    assert_int_not_equal(a2.minimum, a0.minimum);
    assert_true(a2.is_new_minimum);
    /* same energy, other final key: another minimum */
    r.start_key = "d";
    r.relax.energy = e0;
    r.final_key = "++--";
    pk_catalog_added a3 = append_or_fail(c, m, &r);
    assert_true(a3.is_new_minimum);

    /* start "a" again with L-BFGS ending elsewhere: flagged on both, never resolved */
    r.start_key = "a";
    r.method = PK_METHOD_LBFGS;
    pk_catalog_added a4 = append_or_fail(c, m, &r);
    assert_int_equal(a4.other_method, (long)a0.record);
    assert_true(a4.disagrees);
    /* start "b" with L-BFGS agreeing, but the Hessian says saddle: a disagreement too, and the
     * minimum's Hessian verdicts are mixed */
    r.start_key = "b";
    r.final_key = base.final_key;
    r.relax.energy = e0;
    r.is_minimum = 0;
    r.n_negative = 1;
    r.lowest_eigenvalue = -0.5;
    pk_catalog_added a5 = append_or_fail(c, m, &r);
    assert_int_equal(a5.minimum, a0.minimum);
    assert_false(a5.disagrees); /* record b (FIRE) was not checked: nothing to contradict */

    /* a failure: a real relaxation stopped by its budget */
    relaxed fail;
    relax_case(&fail, m, "+++-", PK_METHOD_FIRE, 5);
    assert_int_equal(fail.rec.status, PK_REC_NOT_CONVERGED);
    fail.rec.start_key = "e";
    fail.rec.final_pattern = NULL;
    fail.rec.final_key = NULL;
    pk_catalog_added a6 = append_or_fail(c, m, &fail.rec);
    assert_int_equal(a6.minimum, -1);
    /* the same start converging with L-BFGS: the verdicts differ */
    relaxed ok2;
    relax_case(&ok2, m, "+++-", PK_METHOD_LBFGS, 0);
    ok2.rec.start_key = "e";
    pk_catalog_added a7 = append_or_fail(c, m, &ok2.rec);
    assert_true(a7.disagrees);
    assert_int_equal(a7.other_method, (long)a6.record);

    /* the saddle verdict on minimum 0 mixes with a checked minimum verdict */
    r.start_key = "f";
    r.method = PK_METHOD_FIRE;
    r.is_minimum = 1;
    r.n_negative = 0;
    r.lowest_eigenvalue = 0.2;
    append_or_fail(c, m, &r);
    close_or_fail(c);

    c = read_or_fail(path);
    assert_int_equal(pk_catalog_n_records(c), 9);
    assert_int_equal(pk_catalog_n_minima(c), 4);
    assert_int_equal(pk_catalog_n_failures(c), 1);
    pk_catalog_entry e;
    pk_err err;
    assert_int_equal(pk_catalog_get_record(c, a0.record, &e, &err), PK_OK);
    assert_true(e.disagrees); /* flagged on the earlier record too */
    assert_int_equal(e.other_method, (long)a4.record);
    assert_int_equal(pk_catalog_get_record(c, a6.record, &e, &err), PK_OK);
    assert_int_equal(e.status, PK_REC_NOT_CONVERGED);
    assert_int_equal(e.stop, PK_STOP_MAXEVAL);
    assert_string_equal(e.message, "budget spent");
    assert_int_equal(e.minimum, -1);
    assert_true(e.has_coords); /* failures keep their last state for inspection */
    assert_true(e.disagrees);
    pk_catalog_minimum mn;
    assert_int_equal(pk_catalog_get_minimum(c, (size_t)a0.minimum, &mn, &err), PK_OK);
    assert_int_equal(mn.n_reached, 4); /* a (FIRE), b (FIRE), b (L-BFGS), f */
    assert_true(mn.flags & PK_MIN_DISAGREE);
    assert_true(mn.flags & PK_MIN_HESSIAN_MIXED);
    assert_int_equal(pk_catalog_get_minimum(c, (size_t)a2.minimum, &mn, &err), PK_OK);
    assert_int_equal(mn.n_reached, 1);
    assert_int_equal(mn.flags, 0);
    assert_true(pk_catalog_has(c, "e", PK_METHOD_FIRE));
    assert_false(pk_catalog_has(c, "c", PK_METHOD_LBFGS));
    pk_catalog_destroy(c);
    relaxed_free(&base);
    relaxed_free(&fail);
    relaxed_free(&ok2);
    pk_model_destroy(m);
}

/* Bad records are refused with a message naming the problem, and nothing is written. */
static void test_bad_records(void **state)
{
    (void)state;
    char path[128];
    path_in(path, sizeof path, "badrec.h5");
    pk_catalog_params p = run_params(EPS);
    pk_model *m = run_model(EPS);
    relaxed base;
    relax_case(&base, m, "++++", PK_METHOD_FIRE, 0);
    pk_catalog *c = open_or_fail(path, &p, PK_CATALOG_CREATE, 0);
    struct {
        const char *what, *needle;
    } cases[] = {
        {"no start key", "start_key is missing"},      {"short pattern", "has 3 signs"},
        {"bad character", "character 2 is 'x'"},       {"nan energy", "not finite"},
        {"no final key", "final_key is missing"},      {"other model", "is not the catalog's run"},
        {"bad hessian verdict", "is_minimum must be"},
    };
    pk_model *m2 = run_model(0.2);
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        pk_catalog_record r = base.rec;
        const pk_model *mm = m;
        switch (i) {
        case 0:
            r.start_key = "";
            break;
        case 1:
            r.initial_pattern = "+++";
            break;
        case 2:
            r.final_pattern = "+x++";
            break;
        case 3:
            r.relax.energy = NAN;
            break;
        case 4:
            r.final_key = NULL;
            break;
        case 5:
            mm = m2;
            break;
        case 6:
            r.is_minimum = 3;
            break;
        }
        pk_err err;
        assert_int_equal(pk_catalog_append(c, mm, &r, NULL, &err), PK_EINVAL);
        if (!strstr(err.msg, cases[i].needle))
            fail_msg("%s: message '%s' lacks '%s'", cases[i].what, err.msg, cases[i].needle);
    }
    assert_int_equal(pk_catalog_n_records(c), 0);
    close_or_fail(c);
    /* a read-only handle refuses appends */
    c = read_or_fail(path);
    pk_err err;
    assert_int_equal(pk_catalog_append(c, m, &base.rec, NULL, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "read-only"));
    pk_catalog_destroy(c);
    relaxed_free(&base);
    pk_model_destroy(m);
    pk_model_destroy(m2);
}

/* -- a host program's HDF5 error handler -- */

static void copy_file(const char *from, const char *to, long len);
static int host_handler_calls;

static herr_t host_handler(hid_t stack, void *data)
{
    (void)stack;
    (void)data;
    host_handler_calls++;
    return 0;
}

/* pucker silences HDF5's automatic error printing only during its own calls: a host program's
 * handler is neither called for pucker's failures nor left switched off afterwards. */
static void test_host_error_handler(void **state)
{
    (void)state;
    H5E_auto2_t saved_func;
    void *saved_data;
    H5Eget_auto2(H5E_DEFAULT, &saved_func, &saved_data);
    int token = 42;
    H5Eset_auto2(H5E_DEFAULT, host_handler, &token);
    host_handler_calls = 0;
    char path[128], junk[128];
    path_in(path, sizeof path, "host.h5");
    path_in(junk, sizeof junk, "host-junk.h5");
    FILE *f = fopen(junk, "wb");
    assert_non_null(f);
    fputs("not hdf5 at all", f);
    fclose(f);
    pk_err err;
    assert_null(pk_catalog_open_read(junk, &err));
    pk_catalog_params p = run_params(EPS);
    pk_catalog *c = open_or_fail(path, &p, PK_CATALOG_CREATE, 0);
    close_or_fail(c);
    /* a truncated catalog: HDF5 recognises the signature, then fails inside H5Fopen */
    char cut[128];
    path_in(cut, sizeof cut, "host-cut.h5");
    copy_file(path, cut, 1024);
    assert_null(pk_catalog_open_read(cut, &err));
    assert_int_equal(err.code, PK_EFORMAT);
    c = read_or_fail(path);
    double x[3];
    assert_int_not_equal(pk_catalog_read_coords(c, 0, x, 3, &err), PK_OK);
    pk_catalog_destroy(c);
    pk_model *m = NULL;
    double *xs = NULL;
    pk_state_info info;
    assert_int_not_equal(pk_state_load(junk, &m, &xs, &info, &err), PK_OK);
    assert_int_equal(host_handler_calls, 0);
    H5E_auto2_t func;
    void *data;
    assert_true(H5Eget_auto2(H5E_DEFAULT, &func, &data) >= 0);
    assert_true(func == host_handler);
    assert_true(data == &token);
    /* and it still works for the host's own failing calls */
    assert_true(H5Fopen(cut, H5F_ACC_RDONLY, H5P_DEFAULT) < 0);
    assert_true(host_handler_calls > 0);
    H5Eset_auto2(H5E_DEFAULT, saved_func, saved_data);
}

/* -- the in-memory index alone, no files (catalog_index.h) -- */

/* Place and commit one row as pk_catalog_append does (rows, text, links), with the physics of p
 * (eps replaced by eps when it is not NaN). Returns the row's minimum (-1 for a failure). */
static long ix_append(cat_index *ix, const pk_catalog_params *p, double eps, const char *start,
                      const char *method, const char *status, const char *final_key, double epi,
                      int is_minimum)
{
    rec_row r;
    memset(&r, 0, sizeof r);
    pk_cat_physics_of_params(p, &r);
    if (!isnan(eps))
        r.eps = eps;
    snprintf(r.method, sizeof r.method, "%s", method);
    snprintf(r.status, sizeof r.status, "%s", status);
    r.energy_per_impurity = epi;
    r.is_minimum = is_minimum;
    assert_int_equal(pk_cat_index_reserve(ix, ix->n_rec + 1, ix->n_min + 1), 0);
    pk_cat_index_place(ix, &r, start, final_key, p);
    size_t len = ix->n_text;
    r.start_key = pk_cat_text_put(ix, &len, start);
    r.initial_pattern = pk_cat_text_put(ix, &len, "++");
    r.final_pattern = pk_cat_text_put(ix, &len, "++");
    r.final_key = pk_cat_text_put(ix, &len, final_key);
    r.message = pk_cat_text_put(ix, &len, NULL);
    assert_true(r.start_key >= 0 && r.message >= 0);
    min_row mr = {(int64_t)ix->n_rec, epi, is_minimum};
    assert_int_equal(pk_cat_index_commit(ix, &r, &mr, len), 0);
    return (long)ix->rec[ix->n_rec - 1].minimum;
}

static void test_index_dedup(void **state)
{
    (void)state;
    cat_index ix;
    memset(&ix, 0, sizeof ix);
    pk_catalog_params p = pk_catalog_params_default(); /* dedup_rtol 1e-8, dedup_atol 1e-12 */
    const double e = -0.25, nan = NAN;
    /* |de| = 2.5e-10 <= 1e-12 + 1e-8 * 0.25 = 2.5e-9: one state */
    assert_int_equal(ix_append(&ix, &p, nan, "s0", "fire", "ok", "K", e, 1), 0);
    assert_int_equal(ix_append(&ix, &p, nan, "s1", "fire", "ok", "K", e * (1 + 1e-9), 1), 0);
    /* |de| = 2.5e-7 > 2.5e-9: another state with the same key */
    assert_int_equal(ix_append(&ix, &p, nan, "s2", "fire", "ok", "K", e * (1 + 1e-6), 1), 1);
    /* the same key and energy but another eps: never the same state */
    assert_int_equal(ix_append(&ix, &p, 0.2, "s3", "fire", "ok", "K", e, 1), 2);
    /* another key at the same energy: another state */
    assert_int_equal(ix_append(&ix, &p, nan, "s4", "fire", "ok", "L", e, 1), 3);
    /* a failure joins no minimum */
    assert_int_equal(ix_append(&ix, &p, nan, "s5", "fire", "not_converged", "", e, -1), -1);
    /* a later record of the second state with the same key is found past the first one */
    assert_int_equal(ix_append(&ix, &p, nan, "s6", "fire", "ok", "K", e * (1 + 1e-6), 0), 1);
    assert_int_equal(ix.n_rec, 7);
    assert_int_equal(ix.n_min, 4);
    assert_int_equal(ix.n_failures, 1);
    size_t want_count[4] = {2, 2, 1, 1};
    int64_t want_first[4] = {0, 2, 3, 4}, want_last[4] = {1, 6, 3, 4};
    for (size_t j = 0; j < 4; j++) {
        assert_int_equal(ix.ml[j].count, want_count[j]);
        assert_int_equal(ix.ml[j].first, want_first[j]);
        assert_int_equal(ix.ml[j].last, want_last[j]);
        assert_int_equal(ix.min[j].record, want_first[j]);
    }
    /* the records of minimum 1, in order: 2 then 6 */
    assert_int_equal(ix.rl[2].next_in_min, 6);
    assert_int_equal(ix.rl[6].next_in_min, -1);
    /* minimum 1 was seen proved (record 2) and not proved (record 6): mixed verdicts */
    assert_int_equal(ix.ml[1].flags, PK_MIN_HESSIAN_MIXED);
    assert_int_equal(ix.ml[0].flags, 0);
    pk_cat_index_free(&ix);
    assert_null(ix.rec);
}

static void test_index_links(void **state)
{
    (void)state;
    cat_index ix;
    memset(&ix, 0, sizeof ix);
    pk_catalog_params p = pk_catalog_params_default();
    const double nan = NAN;
    /* start A: both methods reach the same state with the same verdict: linked, no flag */
    ix_append(&ix, &p, nan, "A", "fire", "ok", "K", -1.0, 1);
    ix_append(&ix, &p, nan, "A", "lbfgs", "ok", "K", -1.0, 1);
    assert_int_equal(ix.rec[1].other_method, 0);
    assert_int_equal(ix.rl[0].other, 1); /* the earlier record learns its partner too */
    assert_int_equal(ix.rl[1].other, 0);
    assert_false(ix.rl[0].disagrees || ix.rl[1].disagrees);
    /* start B: the methods end in different states: both records and both minima flagged */
    long m_fire = ix_append(&ix, &p, nan, "B", "fire", "ok", "K", -1.0, 1);
    long m_lbfgs = ix_append(&ix, &p, nan, "B", "lbfgs", "ok", "L", -2.0, 1);
    assert_int_equal(m_fire, 0);
    assert_int_equal(m_lbfgs, 1);
    assert_true(ix.rl[2].disagrees && ix.rl[3].disagrees);
    assert_true(ix.ml[0].flags & PK_MIN_DISAGREE);
    assert_true(ix.ml[1].flags & PK_MIN_DISAGREE);
    /* start C: one failed, one did not: they disagree; the failure has no minimum to flag */
    ix_append(&ix, &p, nan, "C", "fire", "nonfinite", "", NAN, -1);
    ix_append(&ix, &p, nan, "C", "lbfgs", "ok", "M", -3.0, 0);
    assert_true(ix.rl[4].disagrees && ix.rl[5].disagrees);
    assert_int_equal(ix.ml[2].flags, PK_MIN_DISAGREE);
    /* start D: same state, Hessian verdicts 1 and 0: disagree and mixed */
    ix_append(&ix, &p, nan, "D", "fire", "ok", "N", -4.0, 1);
    ix_append(&ix, &p, nan, "D", "lbfgs", "ok", "N", -4.0, 0);
    assert_true(ix.rl[7].disagrees);
    assert_int_equal(ix.ml[3].flags, PK_MIN_DISAGREE | PK_MIN_HESSIAN_MIXED);
    /* start E: the same method twice is no pair; another physics is no pair either */
    ix_append(&ix, &p, nan, "E", "fire", "ok", "K", -1.0, 1);
    ix_append(&ix, &p, nan, "E", "fire", "ok", "K", -1.0, 1);
    ix_append(&ix, &p, 0.3, "E", "lbfgs", "ok", "K", -1.0, 1);
    assert_int_equal(ix.rec[9].other_method, -1);
    assert_int_equal(ix.rec[10].other_method, -1);
    /* a third record of A with fire pairs with A's latest lbfgs record (1) */
    ix_append(&ix, &p, nan, "A", "fire", "ok", "K", -1.0, 1);
    assert_int_equal(ix.rec[11].other_method, 1);
    assert_int_equal(ix.rl[1].other, 0); /* the first partner stays */

    /* has(): by start, method and physics */
    rec_row ph;
    memset(&ph, 0, sizeof ph);
    pk_cat_physics_of_params(&p, &ph);
    assert_true(pk_cat_index_has(&ix, "E", "fire", &ph));
    assert_false(pk_cat_index_has(&ix, "E", "lbfgs", &ph)); /* only at eps 0.3 */
    assert_false(pk_cat_index_has(&ix, "Z", "fire", &ph));
    ph.eps = 0.3;
    assert_true(pk_cat_index_has(&ix, "E", "lbfgs", &ph));
    pk_cat_index_free(&ix);
}

/* Many distinct starts and keys: the maps rehash (64 slots, doubled at half load) and every
 * start and state is still found. */
static void test_index_growth(void **state)
{
    (void)state;
    cat_index ix;
    memset(&ix, 0, sizeof ix);
    pk_catalog_params p = pk_catalog_params_default();
    rec_row ph;
    memset(&ph, 0, sizeof ph);
    pk_cat_physics_of_params(&p, &ph);
    char start[32], key[32];
    for (int i = 0; i < 1000; i++) {
        snprintf(start, sizeof start, "start-%d", i);
        snprintf(key, sizeof key, "key-%d", i % 300);
        /* energies 1 apart per key: record i joins the minimum of record i % 300 */
        long j = ix_append(&ix, &p, NAN, start, "fire", "ok", key, -(double)(i % 300), 1);
        assert_int_equal(j, i % 300);
    }
    assert_int_equal(ix.n_min, 300);
    assert_true(ix.starts.cap >= 2 * ix.starts.n);
    for (int i = 0; i < 1000; i++) {
        snprintf(start, sizeof start, "start-%d", i);
        assert_true(pk_cat_index_has(&ix, start, "fire", &ph));
    }
    for (size_t j = 0; j < 300; j++) /* records j, j + 300, j + 600 (and j + 900 for j < 100) */
        assert_int_equal(ix.ml[j].count, j < 100 ? 4 : 3);
    pk_cat_index_free(&ix);
}

/* -- resume, parameters, lock -- */

static void test_resume_and_params(void **state)
{
    (void)state;
    char path[128];
    path_in(path, sizeof path, "resume.h5");
    pk_catalog_params p = run_params(EPS);
    pk_model *m = run_model(EPS);
    relaxed r0, r1;
    relax_case(&r0, m, "++++", PK_METHOD_FIRE, 0);
    relax_case(&r1, m, "+-+-", PK_METHOD_FIRE, 0);
    pk_catalog *c = open_or_fail(path, &p, PK_CATALOG_RESUME, 0); /* missing: created */
    append_or_fail(c, m, &r0.rec);
    close_or_fail(c);

    pk_err err;
    assert_null(pk_catalog_open(path, &p, PK_CATALOG_CREATE, NULL, &err));
    assert_int_equal(err.code, PK_EINVAL);
    assert_non_null(strstr(err.msg, "already exists"));

    pk_catalog_params other = run_params(EPS);
    other.eps = 0.2;
    other.seed = 8;
    assert_null(pk_catalog_open(path, &other, PK_CATALOG_RESUME, NULL, &err));
    assert_int_equal(err.code, PK_EINVAL);
    assert_non_null(strstr(err.msg, "eps (0.1 vs 0.2)"));
    assert_non_null(strstr(err.msg, "seed (7 vs 8)"));
    assert_non_null(strstr(err.msg, path));

    /* resuming the same run: the first record is there and counts as done */
    c = open_or_fail(path, &p, PK_CATALOG_RESUME, 0);
    assert_int_equal(pk_catalog_n_records(c), 1);
    assert_true(pk_catalog_has(c, r0.rec.start_key, PK_METHOD_FIRE));
    assert_false(pk_catalog_has(c, r1.rec.start_key, PK_METHOD_FIRE));
    append_or_fail(c, m, &r1.rec);
    /* the catalog can be read while it is being written, up to what is committed */
    pk_catalog *rd = read_or_fail(path);
    assert_int_equal(pk_catalog_n_records(rd), 2);
    pk_catalog_destroy(rd);
    close_or_fail(c);

    /* replace is an explicit overwrite */
    c = open_or_fail(path, &other, PK_CATALOG_REPLACE, 0);
    assert_int_equal(pk_catalog_n_records(c), 0);
    close_or_fail(c);
    c = read_or_fail(path);
    assert_true(pk_catalog_get_params(c)->eps == 0.2);
    pk_catalog_destroy(c);
    relaxed_free(&r0);
    relaxed_free(&r1);
    pk_model_destroy(m);
}

static void test_lock(void **state)
{
    (void)state;
    char path[128], lock[160];
    path_in(path, sizeof path, "lock.h5");
    snprintf(lock, sizeof lock, "%s.lock", path);
    pk_catalog_params p = run_params(EPS);
    pk_catalog *c = open_or_fail(path, &p, PK_CATALOG_RESUME, 0);
    pk_err err;
    char pid[32];
    snprintf(pid, sizeof pid, "pid %ld", (long)getpid());
    /* a second writer in this process */
    assert_null(pk_catalog_open(path, &p, PK_CATALOG_RESUME, NULL, &err));
    assert_int_equal(err.code, PK_EIO);
    assert_non_null(strstr(err.msg, "being written by another process"));
    assert_non_null(strstr(err.msg, pid));
    /* and in another process: the child reports what it got through its exit status */
    pid_t ch = fork();
    if (ch == 0) {
        pk_err e;
        pk_catalog *c2 = pk_catalog_open(path, &p, PK_CATALOG_RESUME, NULL, &e);
        _exit(c2 == NULL && e.code == PK_EIO && strstr(e.msg, pid) ? 0 : 1);
    }
    int st;
    assert_int_equal(waitpid(ch, &st, 0), ch);
    assert_true(WIFEXITED(st) && WEXITSTATUS(st) == 0);
    close_or_fail(c);
    struct stat sb;
    assert_int_not_equal(stat(lock, &sb), 0); /* a finished writer removes its lock file */

    /* a writer killed while holding the lock does not block the next one. The child says through
     * a pipe whether it took the lock; while it holds it this process is refused (naming the
     * child's pid), so the kill is known to land on a holder */
    int fds[2];
    assert_int_equal(pipe(fds), 0);
    ch = fork();
    if (ch == 0) {
        close(fds[0]);
        pk_catalog *c2 = pk_catalog_open(path, &p, PK_CATALOG_RESUME, NULL, NULL);
        char took = c2 ? 'L' : 'F';
        if (write(fds[1], &took, 1) != 1)
            _exit(2);
        if (c2)
            pause();
        _exit(1);
    }
    close(fds[1]);
    char took = 0;
    assert_int_equal(read(fds[0], &took, 1), 1);
    close(fds[0]);
    assert_int_equal(took, 'L');
    char child_pid[32];
    snprintf(child_pid, sizeof child_pid, "pid %ld", (long)ch);
    assert_null(pk_catalog_open(path, &p, PK_CATALOG_RESUME, NULL, &err));
    assert_int_equal(err.code, PK_EIO);
    if (!strstr(err.msg, child_pid))
        fail_msg("while the child holds the lock: %s (want '%s')", err.msg, child_pid);
    assert_int_equal(kill(ch, SIGKILL), 0);
    assert_int_equal(waitpid(ch, &st, 0), ch);
    assert_true(WIFSIGNALED(st) && WTERMSIG(st) == SIGKILL);
    c = open_or_fail(path, &p, PK_CATALOG_RESUME, 0);
    close_or_fail(c);
}

/* -- SIGKILL at random moments -- */

#define N_TEMPLATES 6
static relaxed templates[N_TEMPLATES];
#define N_ITEM_KEYS 10000 /* > 150 rounds x the largest budget (60) of one child */
static char item_keys[N_ITEM_KEYS][16];

static void make_templates(pk_model *m)
{
    const char *pats[N_TEMPLATES] = {"++++", "+-+-", "+++-", "----", "++--", "---+"};
    for (int i = 0; i < N_TEMPLATES; i++)
        relax_case(&templates[i], m, pats[i], i % 2 ? PK_METHOD_LBFGS : PK_METHOD_FIRE, 0);
    for (int i = 0; i < N_ITEM_KEYS; i++)
        snprintf(item_keys[i], sizeof item_keys[i], "item%05d", i);
}

static pk_catalog_record item(size_t i)
{
    pk_catalog_record r = templates[i % N_TEMPLATES].rec;
    r.start_key = item_keys[i];
    r.seed = i;
    return r;
}

/* Child: resume the catalog, append items n, n+1, ... reporting each committed index on fd,
 * closing and reopening now and then so that kills also land in the close and open rewrites.
 * After `budget` commits it waits to be killed: it never ends by itself, so every round is a
 * kill whatever the speed of the disk. */
static void kill_child(const char *path, const pk_model *m, int fd, unsigned budget, int sync)
{
    pk_catalog_params p = run_params(EPS);
    pk_catalog_opts o = pk_catalog_opts_default();
    o.sync = sync;
    o.initial_capacity = 8; /* small: rewrites for more room happen often */
    unsigned done = 0;
    for (;;) {
        pk_catalog *c = pk_catalog_open(path, &p, PK_CATALOG_RESUME, &o, NULL);
        if (!c)
            _exit(3);
        for (int k = 0; k < 40; k++) {
            if (done >= budget)
                for (;;)
                    pause();
            size_t i = pk_catalog_n_records(c);
            if (i >= N_ITEM_KEYS)
                _exit(7);
            pk_catalog_record r = item(i);
            if (pk_catalog_has(c, r.start_key, r.method) ||
                pk_catalog_append(c, m, &r, NULL, NULL) != PK_OK)
                _exit(4);
            unsigned v = (unsigned)i;
            if (write(fd, &v, sizeof v) != sizeof v)
                _exit(5);
            done++;
        }
        if (pk_catalog_close(c, NULL) != PK_OK)
            _exit(6);
    }
}

/* Every record present must be the item of its index, intact. */
static size_t check_items(const char *path, const pk_model *m)
{
    pk_catalog *c = read_or_fail(path);
    size_t n = pk_catalog_n_records(c);
    for (size_t i = 0; i < n; i++) {
        pk_catalog_entry e;
        pk_err err;
        assert_int_equal(pk_catalog_get_record(c, i, &e, &err), PK_OK);
        pk_catalog_record r = item(i);
        expect_entry(&e, &r, m);
    }
    pk_catalog_destroy(c);
    return n;
}

static void test_kill_resume(void **state)
{
    (void)state;
    char path[128], tmp[160];
    path_in(path, sizeof path, "killed.h5");
    snprintf(tmp, sizeof tmp, "%s.tmp-pucker", path);
    pk_model *m = run_model(EPS);
    make_templates(m);
    uint64_t rng = 20240611;
    const int n_rounds = 150;
    int kills = 0;
    size_t last = 0;
    for (int round = 0; round < n_rounds; round++) {
        /* 1..60 commits before it waits (40 per open: some budgets cross a close and reopen) */
        unsigned budget = 1 + (unsigned)(60 * tu_rand(&rng));
        int fds[2];
        assert_int_equal(pipe(fds), 0);
        pid_t ch = fork();
        if (ch == 0) {
            close(fds[0]);
            kill_child(path, m, fds[1], budget, round % 3 == 0);
            _exit(0);
        }
        close(fds[1]);
        /* a random moment: in even rounds 0 to 40 ms into the child's life (opening takes
         * ~10 ms: the open's rewrite is hit too), in odd rounds 0 to 20 ms after its first
         * commit (appends, rewrites for more room, closes) */
        long reported = -1;
        unsigned v;
        if (round % 2) {
            struct pollfd pf = {fds[0], POLLIN, 0};
            if (poll(&pf, 1, 5000) == 1 && read(fds[0], &v, sizeof v) == sizeof v)
                reported = (long)v;
            usleep((useconds_t)(10000 * (1.0 + tu_rand(&rng))));
        } else {
            usleep((useconds_t)(20000 * (1.0 + tu_rand(&rng))));
        }
        kill(ch, SIGKILL);
        int st;
        waitpid(ch, &st, 0);
        while (read(fds[0], &v, sizeof v) == sizeof v)
            reported = (long)v;
        close(fds[0]);
        if (WIFSIGNALED(st) && WTERMSIG(st) == SIGKILL)
            kills++;
        else
            fail_msg("round %d: the child failed (status %d)", round, st);
        struct stat sb;
        /* killed before the catalog was first made: fine, provided nothing was reported */
        if (stat(path, &sb) != 0 && reported < 0)
            continue;
        size_t n = check_items(path, m);
        /* nothing committed is lost: not what earlier rounds left, nor what this child reported;
         * beyond that at most the one append in flight when it was killed */
        size_t lo = reported + 1 > (long)last ? (size_t)(reported + 1) : last;
        if (n < lo || n > lo + 1)
            fail_msg("round %d: %zu records after the kill; %zu before it, %ld reported committed",
                     round, n, last, reported + 1);
        last = n;
    }
    /* finish the run, then compare with an uninterrupted one */
    pk_catalog_params p = run_params(EPS);
    pk_catalog *c = open_or_fail(path, &p, PK_CATALOG_RESUME, 0);
    for (size_t i = pk_catalog_n_records(c); i < 300; i++) {
        pk_catalog_record r = item(i);
        append_or_fail(c, m, &r);
    }
    close_or_fail(c);
    char ref[128];
    path_in(ref, sizeof ref, "uninterrupted.h5");
    c = open_or_fail(ref, &p, PK_CATALOG_CREATE, 0);
    size_t n_total = last > 300 ? last : 300;
    for (size_t i = 0; i < n_total; i++) {
        pk_catalog_record r = item(i);
        append_or_fail(c, m, &r);
    }
    close_or_fail(c);
    pk_catalog *a = read_or_fail(path), *b = read_or_fail(ref);
    assert_int_equal(pk_catalog_n_records(a), pk_catalog_n_records(b));
    assert_int_equal(pk_catalog_n_minima(a), pk_catalog_n_minima(b));
    for (size_t j = 0; j < pk_catalog_n_minima(a); j++) {
        pk_catalog_minimum ma, mb;
        assert_int_equal(pk_catalog_get_minimum(a, j, &ma, NULL), PK_OK);
        assert_int_equal(pk_catalog_get_minimum(b, j, &mb, NULL), PK_OK);
        assert_int_equal(ma.record, mb.record);
        assert_int_equal(ma.n_reached, mb.n_reached);
        assert_true(ma.energy_per_impurity == mb.energy_per_impurity);
    }
    pk_catalog_destroy(a);
    pk_catalog_destroy(b);
    struct stat sb;
    assert_int_not_equal(stat(tmp, &sb), 0);
    print_message("    %d kills survived, %zu records committed before the last kill\n", kills,
                  last);
    assert_int_equal(kills, n_rounds); /* the children never end by themselves */
    pk_model_destroy(m);
}

/* -- a full disk -- */

static void test_full_disk(void **state)
{
    (void)state;
    char path[128], tmp[160];
    path_in(path, sizeof path, "full.h5");
    snprintf(tmp, sizeof tmp, "%s.tmp-pucker", path);
    pk_model *m = run_model(EPS);
    if (!templates[0].x)
        make_templates(m);
    int fds[2];
    assert_int_equal(pipe(fds), 0);
    pid_t ch = fork();
    if (ch == 0) {
        close(fds[0]);
        signal(SIGXFSZ, SIG_IGN);
        pk_catalog_params p = run_params(EPS);
        pk_catalog_opts o = pk_catalog_opts_default();
        o.initial_capacity = 4;
        pk_catalog *c = pk_catalog_open(path, &p, PK_CATALOG_CREATE, &o, NULL);
        if (!c)
            _exit(3);
        struct stat sb;
        stat(path, &sb);
        /* room for what exists and a little more: the next rewrite for more room fails */
        struct rlimit rl = {(rlim_t)sb.st_size + 2048, (rlim_t)sb.st_size + 2048};
        setrlimit(RLIMIT_FSIZE, &rl);
        pk_err err;
        int rc = PK_OK;
        unsigned n = 0;
        for (size_t i = 0; i < 1000 && rc == PK_OK; i++) {
            pk_catalog_record r = item(i);
            rc = pk_catalog_append(c, m, &r, NULL, &err);
            if (rc == PK_OK)
                n++;
        }
        int code = rc;
        if (write(fds[1], &n, sizeof n) != sizeof n || write(fds[1], &code, sizeof code) < 0 ||
            write(fds[1], err.msg, sizeof err.msg) < 0)
            _exit(5);
        pk_catalog_destroy(c);
        _exit(0);
    }
    close(fds[1]);
    unsigned n = 0;
    int code = 0;
    char msg[256] = "";
    assert_int_equal(read(fds[0], &n, sizeof n), sizeof n);
    assert_int_equal(read(fds[0], &code, sizeof code), sizeof code);
    assert_int_equal(read(fds[0], msg, sizeof msg), sizeof msg);
    close(fds[0]);
    int st;
    waitpid(ch, &st, 0);
    assert_true(WIFEXITED(st) && WEXITSTATUS(st) == 0);
    assert_int_equal(code, PK_EIO);
    if (!strstr(msg, "File too large") || !strstr(msg, "unchanged"))
        fail_msg("message: %s", msg);
    assert_true(n >= 4);
    assert_int_equal(check_items(path, m), n); /* everything finished before is there */
    struct stat sb;
    assert_int_not_equal(stat(tmp, &sb), 0); /* no half-written copy left */

    /* a limit too small for even a new catalog: refused, and no file appears */
    char path2[128];
    path_in(path2, sizeof path2, "full2.h5");
    ch = fork();
    if (ch == 0) {
        signal(SIGXFSZ, SIG_IGN);
        struct rlimit rl = {1000, 1000};
        setrlimit(RLIMIT_FSIZE, &rl);
        pk_catalog_params p = run_params(EPS);
        pk_err e;
        pk_catalog *c = pk_catalog_open(path2, &p, PK_CATALOG_CREATE, NULL, &e);
        _exit(c == NULL && e.code == PK_EIO && strstr(e.msg, "File too large") ? 0 : 1);
    }
    waitpid(ch, &st, 0);
    assert_true(WIFEXITED(st) && WEXITSTATUS(st) == 0);
    assert_int_not_equal(stat(path2, &sb), 0);
    pk_model_destroy(m);
}

/* -- a file-size limit met through the CLI -- */

static void copy_file(const char *from, const char *to, long len);

/* Run `pucker args` in a child under RLIMIT_FSIZE = limit bytes, with SIGXFSZ at its default
 * action (as a shell's `ulimit -f` leaves it). Returns the exit status, or 128 + the signal that
 * killed it; stdout and stderr go to buf. */
static int run_cli_limited(const char *args, rlim_t limit, char *buf, size_t cap)
{
    int fds[2];
    assert_int_equal(pipe(fds), 0);
    pid_t ch = fork();
    if (ch == 0) {
        signal(SIGXFSZ, SIG_DFL);
        struct rlimit rl = {limit, limit};
        setrlimit(RLIMIT_FSIZE, &rl);
        dup2(fds[1], 1);
        dup2(fds[1], 2);
        close(fds[0]);
        close(fds[1]);
        const char *bin = getenv("PUCKER");
        char cmd[4096];
        snprintf(cmd, sizeof cmd, "exec %s %s", bin && *bin ? bin : "./pucker", args);
        execl("/bin/sh", "sh", "-c", cmd, (char *)NULL);
        _exit(127);
    }
    close(fds[1]);
    size_t n = 0;
    ssize_t r;
    while ((r = read(fds[0], buf + n, cap - 1 - n)) > 0 && n + (size_t)r < cap - 1)
        n += (size_t)r;
    if (r > 0)
        n += (size_t)r;
    buf[n] = '\0';
    close(fds[0]);
    int st;
    assert_int_equal(waitpid(ch, &st, 0), ch);
    return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

/* Entries of the test directory that start with prefix and are not exactly prefix itself
 * (temporaries "<file>.tmp...", lock files "<file>.lock"). */
static int leftovers(const char *prefix)
{
    DIR *d = opendir(dir);
    assert_non_null(d);
    int n = 0;
    size_t len = strlen(prefix);
    for (struct dirent *e; (e = readdir(d));)
        if (strncmp(e->d_name, prefix, len) == 0 && e->d_name[len] != '\0') {
            print_message("    left behind: %s\n", e->d_name);
            n++;
        }
    closedir(d);
    return n;
}

static int same_bytes(const char *a, const char *b)
{
    FILE *fa = fopen(a, "rb"), *fb = fopen(b, "rb");
    int same = fa && fb;
    while (same) {
        int ca = fgetc(fa), cb = fgetc(fb);
        if (ca != cb)
            same = 0;
        if (ca == EOF || cb == EOF)
            break;
    }
    if (fa)
        fclose(fa);
    if (fb)
        fclose(fb);
    return same;
}

static void test_cli_file_size_limit(void **state)
{
    (void)state;
    char path[128], copy[160], args[600];
    /* relax --save over an existing state file: 4 KiB cannot hold the new one (a (4,4) array on
     * hex 8 has 192 nodes: its coordinates alone are 192 x 3 x 2 doubles = 9 KiB) */
    path_in(path, sizeof path, "limit_state.h5");
    snprintf(copy, sizeof copy, "%s.before", path);
    snprintf(args, sizeof args, "relax --array 4,4 --hex 8 --gamma 40 --save '%s'", path);
    int st = tu_run_cli(args, out, sizeof out);
    if (st != 0)
        fail_msg("pucker %s: exit %d: %s", args, st, out);
    copy_file(path, copy, -1);
    snprintf(args, sizeof args, "relax --array 4,4 --hex 8 --gamma 60 --save '%s'", path);
    st = run_cli_limited(args, 4096, out, sizeof out);
    if (st != 1 || !strstr(out, path) || !strstr(out, "File too large"))
        fail_msg("under a 4 KiB file-size limit, pucker %s: exit %d (want 1): %s", args, st, out);
    assert_int_equal(leftovers("limit_state.h5.tmp"), 0);
    assert_true(same_bytes(path, copy)); /* the previous state is intact */
    pk_model *m = NULL;
    double *x = NULL;
    pk_state_info info;
    pk_err err;
    assert_int_equal(pk_state_load(path, &m, &x, &info, &err), PK_OK);
    pk_model_destroy(m);
    free(x);

    /* enumerate --catalog, new: no catalog, no temporary, no lock file left */
    path_in(path, sizeof path, "limit_cat.h5");
    const char *run = "enumerate --array 4,4 --gamma 40 --max-impurities 2";
    snprintf(args, sizeof args, "%s --catalog '%s'", run, path);
    st = run_cli_limited(args, 8192, out, sizeof out);
    if (st != 1 || !strstr(out, path) || !strstr(out, "File too large"))
        fail_msg("under an 8 KiB file-size limit, pucker %s: exit %d (want 1): %s", args, st, out);
    assert_int_equal(leftovers("limit_cat.h5"), 0);
    struct stat sb;
    assert_int_not_equal(stat(path, &sb), 0);

    /* --resume of a finished catalog: opening rewrites it with room reserved, which a limit at
     * its present size cannot hold; the catalog stays as it was */
    st = tu_run_cli(args, out, sizeof out);
    if (st != 0)
        fail_msg("pucker %s: exit %d: %s", args, st, out);
    assert_int_equal(stat(path, &sb), 0);
    snprintf(copy, sizeof copy, "%s.before", path);
    copy_file(path, copy, -1);
    snprintf(args, sizeof args, "%s --resume --catalog '%s'", run, path);
    st = run_cli_limited(args, (rlim_t)sb.st_size, out, sizeof out);
    if (st != 1 || !strstr(out, path) || !strstr(out, "File too large"))
        fail_msg("resuming under a limit of %lld bytes, pucker %s: exit %d (want 1): %s",
                 (long long)sb.st_size, args, st, out);
    assert_true(same_bytes(path, copy));
    remove(copy);
    assert_int_equal(leftovers("limit_cat.h5"), 0);
    pk_catalog_destroy(read_or_fail(path));
}

/* -- hostile files -- */

static void copy_file(const char *from, const char *to, long len)
{
    FILE *a = fopen(from, "rb"), *b = fopen(to, "wb");
    assert_non_null(a);
    assert_non_null(b);
    char buf[4096];
    long done = 0;
    size_t n;
    while ((n = fread(buf, 1, sizeof buf, a)) > 0) {
        if (len >= 0 && done + (long)n > len)
            n = (size_t)(len - done);
        fwrite(buf, 1, n, b);
        done += (long)n;
        if (len >= 0 && done >= len)
            break;
    }
    fclose(a);
    fclose(b);
}

static void expect_bad(const char *path, int code, const char *needle)
{
    pk_err err;
    pk_catalog *c = pk_catalog_open_read(path, &err);
    if (c)
        fail_msg("%s opened, want error '%s'", path, needle);
    if (err.code != code || !strstr(err.msg, needle))
        fail_msg("%s: code %d '%s', want %d with '%s'", path, err.code, err.msg, code, needle);
    /* the CLI says the same with exit status 2 */
    char args[512];
    snprintf(args, sizeof args, "catalog list '%s'", path);
    int st = tu_run_cli(args, out, sizeof out);
    if (st != 2 || !strstr(out, needle) || !strstr(out, "pucker catalog: error:"))
        fail_msg("pucker %s: exit %d, output %s (want 2 and '%s')", args, st, out, needle);
}

/* Open a copy of the good catalog with HDF5 to damage it. */
static hid_t damage(const char *good, const char *bad)
{
    copy_file(good, bad, -1);
    hid_t f = H5Fopen(bad, H5F_ACC_RDWR, H5P_DEFAULT);
    assert_true(f >= 0);
    return f;
}

static void test_hostile_files(void **state)
{
    (void)state;
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
    char good[128], bad[128];
    path_in(good, sizeof good, "good.h5");
    path_in(bad, sizeof bad, "bad.h5");
    pk_catalog_params p = run_params(EPS);
    pk_model *m = run_model(EPS);
    if (!templates[0].x)
        make_templates(m);
    pk_catalog *c = open_or_fail(good, &p, PK_CATALOG_CREATE, 0);
    for (size_t i = 0; i < 12; i++) {
        pk_catalog_record r = item(i);
        append_or_fail(c, m, &r);
    }
    close_or_fail(c);

    unlink(bad);
    expect_bad(bad, PK_EIO, "cannot read catalog");
    FILE *f = fopen(bad, "wb");
    fclose(f);
    expect_bad(bad, PK_EFORMAT, "empty file");
    f = fopen(bad, "wb");
    fputs("energy,pattern\n1,++\n", f);
    fclose(f);
    expect_bad(bad, PK_EFORMAT, "not an HDF5 file");
    struct stat sb;
    stat(good, &sb);
    for (int q = 1; q < 8; q++) { /* truncated anywhere */
        copy_file(good, bad, sb.st_size * q / 8);
        pk_err err;
        pk_catalog *t = pk_catalog_open_read(bad, &err);
        if (t || (err.code != PK_EFORMAT))
            fail_msg("truncated at %d/8: %s", q, t ? "opened" : err.msg);
    }
    copy_file(good, bad, sb.st_size / 2);
    expect_bad(bad, PK_EFORMAT, "truncated");

    /* HDF5 of other programs: a pucker state file, and a bare HDF5 file */
    pk_state_info info = pk_state_info_default();
    pk_err err;
    assert_int_equal(pk_state_save(bad, m, templates[0].x, &info, &err), PK_OK);
    expect_bad(bad, PK_EFORMAT, "is a 'pucker-state' file, not a pucker catalog");
    hid_t h = H5Fcreate(bad, H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    double v[3] = {1, 2, 3};
    hsize_t d3[1] = {3};
    H5LTmake_dataset_double(h, "/records", 1, d3, v);
    H5Fclose(h);
    expect_bad(bad, PK_EFORMAT, "not a pucker catalog");

    /* newer schema */
    h = damage(good, bad);
    int schema = PK_CATALOG_SCHEMA_NETWORK + 1;
    H5LTset_attribute_int(h, "/", "schema_version", &schema, 1);
    H5Fclose(h);
    char newer[64];
    snprintf(newer, sizeof newer, "newer than the %d this pucker", PK_CATALOG_SCHEMA_NETWORK);
    expect_bad(bad, PK_EFORMAT, newer);

    /* missing and mistyped datasets */
    h = damage(good, bad);
    H5Ldelete(h, "/minima", H5P_DEFAULT);
    H5Fclose(h);
    expect_bad(bad, PK_EFORMAT, "dataset /minima is missing");
    h = damage(good, bad);
    H5Ldelete(h, "/coords", H5P_DEFAULT);
    int iv[4] = {0};
    hsize_t d22[2] = {2, 2};
    H5LTmake_dataset_int(h, "/coords", 2, d22, iv);
    H5Fclose(h);
    expect_bad(bad, PK_EFORMAT, "/coords is not a one-dimensional float dataset");
    h = damage(good, bad);
    H5Ldelete(h, "/records", H5P_DEFAULT);
    H5LTmake_dataset_double(h, "/records", 1, d3, v);
    H5Fclose(h);
    expect_bad(bad, PK_EFORMAT, "/records is not a one-dimensional table");

    /* a records table without the field 'energy', and one with it as a string */
    for (int variant = 0; variant < 2; variant++) {
        h = damage(good, bad);
        hid_t ds = H5Dopen2(h, "/records", H5P_DEFAULT);
        hid_t t = H5Dget_type(ds), nt;
        int idx = H5Tget_member_index(t, "energy");
        size_t sz = 0;
        int n = H5Tget_nmembers(t);
        for (int i = 0; i < n; i++)
            if (i != idx || variant == 1) {
                hid_t mt = H5Tget_member_type(t, (unsigned)i);
                sz += i == idx ? 8 : H5Tget_size(mt);
                H5Tclose(mt);
            }
        nt = H5Tcreate(H5T_COMPOUND, sz);
        size_t off = 0;
        for (int i = 0; i < n; i++) {
            if (i == idx && variant == 0)
                continue;
            char *name = H5Tget_member_name(t, (unsigned)i);
            hid_t mt = i == idx ? H5Tcopy(H5T_C_S1) : H5Tget_member_type(t, (unsigned)i);
            if (i == idx)
                H5Tset_size(mt, 8);
            H5Tinsert(nt, name, off, mt);
            off += H5Tget_size(mt);
            H5Tclose(mt);
            H5free_memory(name);
        }
        H5Dclose(ds);
        H5Ldelete(h, "/records", H5P_DEFAULT);
        hsize_t d1[1] = {1};
        hid_t sp = H5Screate_simple(1, d1, NULL);
        ds = H5Dcreate2(h, "/records", nt, sp, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
        H5Dclose(ds);
        H5Sclose(sp);
        H5Tclose(nt);
        H5Tclose(t);
        H5Fclose(h);
        expect_bad(bad, PK_EFORMAT,
                   variant == 0 ? "field 'energy' of /records is missing"
                                : "field 'energy' of /records is of the wrong type");
    }

    /* counts beyond the tables, a run parameter of the wrong shape, a wild text offset */
    h = damage(good, bad);
    int counts[2] = {1000, 0};
    hid_t ds = H5Dopen2(h, "/committed", H5P_DEFAULT);
    H5Dwrite(ds, H5T_NATIVE_INT, H5S_ALL, H5S_ALL, H5P_DEFAULT, counts);
    H5Dclose(ds);
    H5Fclose(h);
    expect_bad(bad, PK_EFORMAT, "do not fit the tables");
    h = damage(good, bad);
    double five[5] = {0.1, 0.1, 0.1, 0.1, 0.1};
    H5Adelete_by_name(h, "/run", "eps", H5P_DEFAULT);
    H5LTset_attribute_double(h, "/run", "eps", five, 5);
    H5Fclose(h);
    expect_bad(bad, PK_EFORMAT, "/run/eps is missing or mistyped");
    h = damage(good, bad);
    ds = H5Dopen2(h, "/records", H5P_DEFAULT);
    hid_t mt = H5Tcreate(H5T_COMPOUND, sizeof(long long));
    H5Tinsert(mt, "final_key", 0, H5T_NATIVE_LLONG);
    hsize_t one[1] = {1}, at[1] = {3};
    hid_t fs = H5Dget_space(ds), ms = H5Screate_simple(1, one, NULL);
    H5Sselect_hyperslab(fs, H5S_SELECT_SET, at, NULL, one, NULL);
    long long wild = 1LL << 40;
    H5Dwrite(ds, mt, ms, fs, H5P_DEFAULT, &wild);
    H5Sclose(ms);
    H5Sclose(fs);
    H5Tclose(mt);
    H5Dclose(ds);
    H5Fclose(h);
    expect_bad(bad, PK_EFORMAT, "record 3 is inconsistent: a text offset points outside");

    /* resuming a hostile file is refused with the same message, and the file is not touched */
    copy_file(good, bad, sb.st_size / 2);
    c = pk_catalog_open(bad, &p, PK_CATALOG_RESUME, NULL, &err);
    assert_null(c);
    assert_int_equal(err.code, PK_EFORMAT);
    assert_non_null(strstr(err.msg, "cannot resume"));
    struct stat sb2;
    stat(bad, &sb2);
    assert_int_equal(sb2.st_size, sb.st_size / 2);
    pk_model_destroy(m);
}

/* -- merge -- */

static void make_catalog(const char *path, double eps, size_t from, size_t to)
{
    pk_catalog_params p = run_params(eps);
    pk_model *m = run_model(eps);
    pk_catalog *c = open_or_fail(path, &p, PK_CATALOG_REPLACE, 0);
    for (size_t i = from; i < to; i++) {
        relaxed r;
        relax_case(&r, m, patterns[i % N_PAT], i % 2 ? PK_METHOD_LBFGS : PK_METHOD_FIRE, 0);
        snprintf(r.start_key, sizeof r.start_key, "item%zu", i);
        append_or_fail(c, m, &r.rec);
        relaxed_free(&r);
    }
    close_or_fail(c);
    pk_model_destroy(m);
}

static void test_merge(void **state)
{
    (void)state;
    char a[128], b[128], e2[128], o[128], args[600];
    path_in(a, sizeof a, "ma.h5");
    path_in(b, sizeof b, "mb.h5");
    path_in(e2, sizeof e2, "me.h5");
    path_in(o, sizeof o, "merged.h5");
    make_catalog(a, EPS, 0, 6);
    make_catalog(b, EPS, 4, 10); /* items 4 and 5 overlap */
    make_catalog(e2, 0.12, 0, 6);
    unlink(o);
    const char *ins[2] = {a, b};
    pk_catalog_merge_stats st;
    pk_err err;
    if (pk_catalog_merge(o, ins, 2, 0, &st, &err) != PK_OK)
        fail_msg("merge: %s", err.msg);
    assert_int_equal(st.records_read, 12);
    assert_int_equal(st.records_skipped, 2);
    assert_int_equal(st.records_added, 10);
    assert_false(st.mixed);
    pk_catalog *c = read_or_fail(o);
    assert_int_equal(pk_catalog_n_records(c), 10);
    assert_int_equal(pk_catalog_n_minima(c), 3); /* as in the round trip: three final patterns */
    assert_string_equal(pk_catalog_get_params(c)->run_kind, "merge");
    pk_catalog_destroy(c);
    /* the output exists now */
    assert_int_equal(pk_catalog_merge(o, ins, 2, 0, &st, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "exists"));

    /* other parameters: refused, naming the difference, unless forced */
    unlink(o);
    const char *mixed[2] = {a, e2};
    assert_int_equal(pk_catalog_merge(o, mixed, 2, 0, &st, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "eps (0.1 vs 0.12)"));
    assert_non_null(strstr(err.msg, "refusing to mix"));
    struct stat sb;
    assert_int_not_equal(stat(o, &sb), 0);
    if (pk_catalog_merge(o, mixed, 2, 1, &st, &err) != PK_OK)
        fail_msg("forced merge: %s", err.msg);
    assert_true(st.mixed);
    c = read_or_fail(o);
    assert_true(pk_catalog_is_mixed(c));
    assert_int_equal(pk_catalog_n_records(c), 12);
    /* no minimum mixes the two parameter sets: 3 + 3 */
    assert_int_equal(pk_catalog_n_minima(c), 6);
    for (size_t j = 0; j < pk_catalog_n_minima(c); j++) {
        size_t recs[16];
        size_t n = pk_catalog_minimum_records(c, j, recs, 16);
        pk_catalog_entry first, e;
        pk_catalog_get_record(c, recs[0], &first, NULL);
        for (size_t q = 1; q < n; q++) {
            pk_catalog_get_record(c, recs[q], &e, NULL);
            assert_true(e.eps == first.eps);
        }
    }
    pk_catalog_destroy(c);
    /* a mixed catalog cannot be resumed as a run */
    pk_catalog_params p = run_params(EPS);
    snprintf(p.run_kind, sizeof p.run_kind, "merge");
    assert_null(pk_catalog_open(o, &p, PK_CATALOG_RESUME, NULL, &err));
    assert_non_null(strstr(err.msg, "several parameter sets"));

    /* the same through the CLI */
    unlink(o);
    snprintf(args, sizeof args, "catalog merge '%s' '%s' '%s'", o, a, e2);
    int rc = tu_run_cli(args, out, sizeof out);
    if (rc != 2 || !strstr(out, "eps (0.1 vs 0.12)") || !strstr(out, "--force"))
        fail_msg("pucker %s: exit %d: %s", args, rc, out);
    snprintf(args, sizeof args, "catalog merge --force '%s' '%s' '%s'", o, a, e2);
    rc = tu_run_cli(args, out, sizeof out);
    if (rc != 0 || !strstr(out, "12 records"))
        fail_msg("pucker %s: exit %d: %s", args, rc, out);
}

/* -- pucker catalog list / show / export -- */

static size_t count_str(const char *s, const char *needle)
{
    size_t n = 0;
    for (const char *p = strstr(s, needle); p; p = strstr(p + 1, needle))
        n++;
    return n;
}

static void test_cli(void **state)
{
    (void)state;
    char path[128], args[512], csv[128];
    path_in(path, sizeof path, "cli.h5");
    path_in(csv, sizeof csv, "cli.csv");
    make_catalog(path, EPS, 0, 10);
    const char *helps[] = {"catalog --help", "catalog list --help", "catalog show --help",
                           "catalog export --help", "catalog merge --help"};
    for (size_t i = 0; i < sizeof helps / sizeof helps[0]; i++) {
        int st = tu_run_cli(helps[i], out, sizeof out);
        if (st != 0 || !strstr(out, "usage"))
            fail_msg("pucker %s: exit %d: %s", helps[i], st, out);
    }
    /* list: sorted by energy per impurity; the lowest shows 0 */
    snprintf(args, sizeof args, "catalog list '%s'", path);
    int st = tu_run_cli(args, out, sizeof out);
    if (st != 0)
        fail_msg("pucker %s: exit %d: %s", args, st, out);
    assert_non_null(strstr(out, "3 minima from 10 records"));
    pk_catalog *c = read_or_fail(path);
    double lo = INFINITY, hi = -INFINITY;
    for (size_t j = 0; j < 3; j++) {
        pk_catalog_minimum mn;
        pk_catalog_get_minimum(c, j, &mn, NULL);
        lo = fmin(lo, mn.energy_per_impurity);
        hi = fmax(hi, mn.energy_per_impurity);
    }
    pk_catalog_destroy(c);
    /* the stripes are lowest at this gamma (energies measured in the round trip) */
    char *p_stripe = strstr(out, "+-+-"), *p_ferro = strstr(out, "++++");
    assert_non_null(p_stripe);
    assert_non_null(p_ferro);
    assert_true(p_stripe < p_ferro);
    char want[64];
    snprintf(want, sizeof want, "%.6e", hi - lo);
    assert_non_null(strstr(out, want));

    snprintf(args, sizeof args, "catalog show '%s' 0", path);
    st = tu_run_cli(args, out, sizeof out);
    if (st != 0 || !strstr(out, "reached 4 times") || !strstr(out, "item0"))
        fail_msg("pucker %s: exit %d: %s", args, st, out);
    snprintf(args, sizeof args, "catalog show '%s' 7", path);
    st = tu_run_cli(args, out, sizeof out);
    if (st != 2 || !strstr(out, "no minimum 7"))
        fail_msg("pucker %s: exit %d: %s", args, st, out);

    snprintf(args, sizeof args, "catalog export '%s' --format csv -o '%s'", path, csv);
    st = tu_run_cli(args, out, sizeof out);
    assert_int_equal(st, 0);
    FILE *f = fopen(csv, "r");
    assert_non_null(f);
    size_t n = fread(out, 1, sizeof out - 1, f);
    out[n] = '\0';
    fclose(f);
    assert_int_equal(count_str(out, "\n"), 4); /* header and three minima */
    assert_non_null(strstr(out, "energy_per_impurity"));
    snprintf(args, sizeof args, "catalog export '%s' --format csv --records", path);
    st = tu_run_cli(args, out, sizeof out);
    assert_int_equal(st, 0);
    assert_int_equal(count_str(out, "\n"), 11);
    snprintf(args, sizeof args, "catalog export '%s' --format json", path);
    st = tu_run_cli(args, out, sizeof out);
    assert_int_equal(st, 0);
    assert_int_equal(count_str(out, "\"start_key\":"), 10);
    assert_int_equal(count_str(out, "\"n_reached\":"), 3);

    const struct {
        const char *args;
        const char *needle;
    } bad[] = {
        {"catalog", "missing subcommand"},
        {"catalog frobnicate x.h5", "unknown subcommand"},
        {"catalog list", "needs a catalog file"},
        {"catalog export x.h5 --format xml", "--format"},
        {"catalog show x.h5 abc", "not an integer"},
        {"catalog merge out.h5", "at least one input"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        st = tu_run_cli(bad[i].args, out, sizeof out);
        if (st != 2 || !strstr(out, bad[i].needle))
            fail_msg("pucker %s: exit %d: %s (want 2, '%s')", bad[i].args, st, out, bad[i].needle);
    }
}

static int setup(void **state)
{
    (void)state;
    return tu_tmpdir_create(dir, sizeof dir, "catalog");
}

static int teardown(void **state)
{
    (void)state;
    return tu_tmpdir_remove(dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_host_error_handler),
        cmocka_unit_test(test_index_dedup),
        cmocka_unit_test(test_index_links),
        cmocka_unit_test(test_index_growth),
        cmocka_unit_test(test_round_trip),
        cmocka_unit_test(test_dedup_and_flags),
        cmocka_unit_test(test_bad_records),
        cmocka_unit_test(test_resume_and_params),
        cmocka_unit_test(test_lock),
        cmocka_unit_test(test_kill_resume),
        cmocka_unit_test(test_cli_file_size_limit),
        cmocka_unit_test(test_full_disk),
        cmocka_unit_test(test_hostile_files),
        cmocka_unit_test(test_merge),
        cmocka_unit_test(test_cli),
    };
    return cmocka_run_group_tests_name("catalog", tests, setup, teardown);
}
