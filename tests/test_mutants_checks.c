/* Contracts make mutate showed no other test checking. The threshold's bracket (threshold.h): a
 * wide bracket (rtol 1e-2) proved by a dense eigen-solve of the flat state's height Hessian at
 * both ends, and kappa_tilde_c its geometric mean, gamma_c = 4 Omega0 k / (3 kappa_tilde_c) with
 * the linear Omega0 = 2 sqrt(3) eps written out. The network's row checks (network.h): rows a
 * writer must refuse (n_equivalent < 1, an id or status out of range, a negative barrier) are
 * refused with PK_EINVAL naming the field, and nothing is stored; a valid row next to them is.
 * The cluster expansion's energy with its constant term: the ferromagnetic state of the J1-J3
 * pair model on the (4,4) triangular superlattice has e = e0 + 3 (J1 + J2 + J3) (each impurity
 * has six neighbours in each of the three shells, every pair correlation is 1). The catalog's
 * shard numbering (catalog.h): slice i of n needs 0 <= i < n. The exported height (export.h) is
 * z minus the mean z of the nodes, on a state lifted off z = 0 (mean 0.5 a0). Fit data from a
 * catalog (fitdata.h): measured from the flat state, each energy is the catalog's minus the flat
 * state's relaxed here in the plane; a minimum without the Hessian's proof is left out unless
 * asked for. The candidate states in their own period cells (campaign.h): a cell too thin for
 * the mesh is enlarged up to 3-fold, so every named state of the (1,1) and (2,2) arrays is laid,
 * each on k times its period cell with k = 1, 2 or 3, where a model can be built. */
#include <lapacke.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "pucker/campaign.h"
#include "pucker/catalog.h"
#include "pucker/cluster.h"
#include "pucker/export.h"
#include "pucker/fitdata.h"
#include "pucker/freesheet.h"
#include "pucker/hessian.h"
#include "pucker/network.h"
#include "pucker/store.h"
#include "pucker/threshold.h"
#include "testutil.h"

/* -- the threshold's bracket -- */

/* Lowest eigenvalue of the height block of the Hessian at the flat state x of model m, without
 * the uniform translation (node 0's height fixed), by central differences of the gradient. */
static double lowest_height_eigenvalue(const pk_model *m, double *x)
{
    int n = (int)pk_model_n_nodes(m) - 1;
    double *w = malloc((size_t)n * sizeof *w);
    size_t *idx = malloc((size_t)n * sizeof *idx);
    assert_true(w && idx);
    for (int j = 0; j < n; j++)
        idx[j] = 3 * (size_t)(j + 1) + 2; /* the heights of nodes 1 .. */
    /* h = 1e-5: O(h^2) = 1e-10 truncation error of the differences */
    tu_fd_hessian_eigen(m, x, idx, n, 1e-5, w);
    double lo = w[0];
    free(idx);
    free(w);
    return lo;
}

static void test_threshold_bracket_mean(void **state)
{
    (void)state;
    const double eps = 0.1, k = 1.0;
    pk_impurities one = {PK_IMP_SINGLE, 0, 0, 0, NULL};
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(4), one, eps, k, 1.0);
    pk_threshold_opts o = pk_threshold_opts_default();
    o.rtol = 1e-2; /* a bracket wide enough that its ends and its middle are far apart */
    pk_threshold_result res;
    pk_err err = {0, ""};
    double *x = malloc(pk_model_n_dof(m) * sizeof *x);
    assert_non_null(x);
    if (pk_threshold_linear(m, &o, &res, x, NULL, NULL, &err) != PK_OK)
        fail_msg("pk_threshold_linear: %s", err.msg);
    assert_true(res.has_threshold);
    assert_true(res.kt_lo < res.kt_hi);
    assert_true(res.kt_hi / res.kt_lo - 1.0 <= o.rtol);
    /* both ends proved by the dense solve: the flat state does not bend, so the same x serves
     * every kappa_tilde; eigenvalues here are ~1e-4 and more, the differences' error 1e-10 */
    double ends[2] = {res.kt_lo, res.kt_hi};
    for (int e = 0; e < 2; e++) {
        pk_model *me = tu_model(PK_LATTICE_TRI, pk_cell_hex(4), one, eps, k, ends[e]);
        double lo = lowest_height_eigenvalue(me, x);
        if (e == 0)
            assert_true(lo < -1e-8);
        else
            assert_true(lo > 1e-8);
        pk_model_destroy(me);
    }
    /* the reported threshold: the geometric mean, to round-off */
    assert_close(res.kappa_tilde_c, sqrt(res.kt_lo * res.kt_hi), 1e-15, 0.0);
    double omega0 = 2.0 * sqrt(3.0) * eps; /* the linear convention, docs/model.md */
    assert_close(res.gamma_c, 4.0 * omega0 * k / (3.0 * res.kappa_tilde_c), 1e-14, 0.0);
    assert_close(res.gamma_lo, 4.0 * omega0 * k / (3.0 * res.kt_hi), 1e-14, 0.0);
    assert_close(res.gamma_hi, 4.0 * omega0 * k / (3.0 * res.kt_lo), 1e-14, 0.0);
    free(x);
    pk_model_destroy(m);
}

/* -- the network's row checks -- */

static char dir[256], cat[300], cat_unproved[300];

static int setup(void **state)
{
    (void)state;
    snprintf(dir, sizeof dir, "/tmp/pucker_mutants_XXXXXX");
    if (!mkdtemp(dir))
        return -1;
    snprintf(cat, sizeof cat, "%s/c.h5", dir);
    snprintf(cat_unproved, sizeof cat_unproved, "%s/u.h5", dir);
    char args[700], out[4096];
#define EN_ARGS                                                                                    \
    "enumerate --array 2,2 --gamma 60 --max-impurities 1 --method lbfgs --threads 1 --quiet "      \
    "--catalog %s%s"
    snprintf(args, sizeof args, EN_ARGS, cat, "");
    if (tu_run_cli(args, out, sizeof out) != 0)
        return -1;
    snprintf(args, sizeof args, EN_ARGS, cat_unproved, " --no-hessian");
#undef EN_ARGS
    return tu_run_cli(args, out, sizeof out) == 0 ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    char cmd[400];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    return system(cmd) == 0 ? 0 : -1;
}

/* A failed search of minimum 0's move 0: the least a valid row holds. */
static pk_saddle_rec failed_row(void)
{
    pk_saddle_rec r;
    memset(&r, 0, sizeof r);
    r.minimum_from = 0;
    r.move = 0;
    r.n_equivalent = 1;
    r.status = 2; /* not converged */
    r.energy = r.max_grad = r.lowest_eigenvalue = r.ln_prod_positive = NAN;
    r.energy_a = r.energy_b = r.barrier_a = r.barrier_b = r.ln_prod_a = r.ln_prod_b = NAN;
    r.index = -1;
    r.min_a = r.min_b = -1;
    snprintf(r.method, sizeof r.method, "min-mode");
    return r;
}

static void test_network_refuses_bad_rows(void **state)
{
    (void)state;
    pk_err err = {0, ""};
    pk_network *n = pk_network_open(cat, 8, 0, &err);
    if (!n)
        fail_msg("pk_network_open: %s", err.msg);
    assert_int_equal(pk_network_n_minima(n), 1); /* the test data: one minimum, id 0 */
    struct {
        const char *field; /* a word the message must hold */
        pk_saddle_rec r;
    } bad[5];
    for (int i = 0; i < 5; i++)
        bad[i].r = failed_row();
    bad[0].field = "n_equivalent";
    bad[0].r.n_equivalent = 0;
    bad[1].field = "minimum_from";
    bad[1].r.minimum_from = 1;
    bad[2].field = "status";
    bad[2].r.status = 4;
    bad[3].field = "minimum id";
    bad[3].r.min_b = 1;
    /* a proved saddle whose side a goes uphill but keeps its minimum id */
    bad[4].field = "negative barrier";
    bad[4].r.status = 0;
    bad[4].r.energy = 1.0;
    bad[4].r.max_grad = 1e-12;
    bad[4].r.index = 1;
    bad[4].r.index_exact = 1;
    bad[4].r.min_a = 0;
    bad[4].r.energy_a = 1.5;
    bad[4].r.barrier_a = -0.5;
    for (int i = 0; i < 5; i++) {
        err = (pk_err){0, ""};
        assert_int_equal(pk_network_append(n, &bad[i].r, NULL, &err), PK_EINVAL);
        if (!strstr(err.msg, bad[i].field))
            fail_msg("row %d: the message does not name '%s': %s", i, bad[i].field, err.msg);
        assert_int_equal(pk_network_n_saddles(n), 0);
    }
    pk_saddle_rec ok = failed_row();
    assert_int_equal(pk_network_append(n, &ok, NULL, &err), PK_OK);
    assert_int_equal(pk_network_n_saddles(n), 1);
    pk_network_close(n);
    /* what a reader sees: the one valid row */
    n = pk_network_open_read(cat, &err);
    assert_non_null(n);
    assert_int_equal(pk_network_n_saddles(n), 1);
    pk_saddle_rec got;
    assert_int_equal(pk_network_get_saddle(n, 0, &got, &err), PK_OK);
    assert_int_equal(got.n_equivalent, 1);
    assert_int_equal(got.status, 2);
    pk_network_close(n);
}

/* -- the cluster expansion's constant term -- */

static void test_cluster_energy_constant(void **state)
{
    (void)state;
    pk_superlattice sl;
    assert_int_equal(pk_superlattice_init(PK_LATTICE_TRI, 4, 4, &sl, NULL), PK_OK);
    pk_cluster_spec sp = {2.0, 0}; /* the pair shells at 1, sqrt 3 and 2 */
    pk_err err = {0, ""};
    pk_cluster_set *cs = pk_cluster_set_create(&sl, &sp, &err);
    if (!cs)
        fail_msg("%s", err.msg);
    assert_int_equal(pk_cluster_set_n_orbits(cs), 3);
    pk_cluster_fit f;
    memset(&f, 0, sizeof f);
    f.n_orbits = f.n_selected = 3;
    f.orbit[0] = 0, f.orbit[1] = 1, f.orbit[2] = 2;
    f.e0 = 0.25;
    f.eci[0] = -1.0, f.eci[1] = 0.5, f.eci[2] = -0.125;
    signed char up[16], down[16];
    memset(up, 1, sizeof up);
    memset(down, -1, sizeof down);
    pk_hnf h = {4, 0, 4};
    double e;
    for (int flip = 0; flip < 2; flip++) {
        assert_int_equal(pk_cluster_energy(cs, &f, h, flip ? down : up, &e, &err), PK_OK);
        /* sums of a few binary fractions: exact */
        assert_close(e, 0.25 + 3.0 * (-1.0 + 0.5 - 0.125), 0.0, 1e-15);
    }
    pk_cluster_set_destroy(cs);
}

/* -- the catalog's shard range -- */

static void test_catalog_shard_range(void **state)
{
    (void)state;
    pk_catalog_params p = pk_catalog_params_default();
    pk_err err = {0, ""};
    assert_int_equal(pk_catalog_params_check(&p, &err), PK_OK); /* no shard: 0/0 */
    snprintf(p.campaign, sizeof p.campaign, "0123456789abcdef");
    const struct {
        long i, n;
        int ok;
    } cases[] = {{0, 3, 1}, {2, 3, 1}, {3, 3, 0}, {4, 3, 0}, {-1, 3, 0}, {1, -1, 0}};
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        p.shard_index = cases[c].i;
        p.shard_count = cases[c].n;
        err = (pk_err){0, ""};
        int rc = pk_catalog_params_check(&p, &err);
        if (cases[c].ok) {
            assert_int_equal(rc, PK_OK);
        } else {
            assert_int_equal(rc, PK_EINVAL);
            if (!strstr(err.msg, "shard"))
                fail_msg("shard %ld/%ld: the message does not name the shard: %s", cases[c].i,
                         cases[c].n, err.msg);
        }
    }
}

/* -- exported heights -- */

static void test_export_height_about_mean(void **state)
{
    (void)state;
    pk_impurities one = {PK_IMP_SINGLE, 0, 0, 0, NULL};
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(3), one, 0.1, 1.0, 0.05);
    size_t nn = pk_model_n_nodes(m);
    double *x = tu_perturbed_state(m, 0.1, 0.01, 11);
    for (size_t n = 0; n < nn; n++)
        x[3 * n + 2] += 0.5;
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    assert_non_null(f);
    pk_err err = {0, ""};
    if (pk_export_write(f, PK_EXPORT_CSV, m, x, NULL, &err) != PK_OK)
        fail_msg("pk_export_write: %s", err.msg);
    fclose(f);
    double *z = malloc(nn * sizeof *z), *h = malloc(nn * sizeof *h), mean = 0.0;
    assert_true(z && h);
    for (size_t n = 0; n < nn; n++) {
        z[n] = tu_csv_num(buf, n, "z");
        h[n] = tu_csv_num(buf, n, "height");
        mean += z[n];
    }
    mean /= (double)nn;
    assert_true(mean > 0.4); /* the test data: lifted */
    for (size_t n = 0; n < nn; n++)
        assert_close(h[n], z[n] - mean, 0.0, 1e-15); /* %.17g numbers of size ~1: round-off */
    free(z);
    free(h);
    free(buf);
    free(x);
    pk_model_destroy(m);
}

/* -- fit data from a catalog -- */

static void test_fitdata_flat_and_unproved(void **state)
{
    (void)state;
    pk_err err = {0, ""};
    pk_catalog *c = pk_catalog_open_read(cat, &err);
    if (!c)
        fail_msg("%s", err.msg);
    assert_int_equal(pk_catalog_n_minima(c), 1); /* the test data: one proved minimum */
    pk_catalog_minimum mn;
    assert_int_equal(pk_catalog_get_minimum(c, 0, &mn, &err), PK_OK);
    assert_int_equal(mn.is_minimum, 1);
    /* the flat state of its model, relaxed in the plane */
    pk_model *m = pk_catalog_record_model(c, mn.record, &err);
    assert_non_null(m);
    double *x = malloc(pk_model_n_dof(m) * sizeof *x);
    assert_non_null(x);
    pk_model_reference_state(m, x);
    pk_relax_opts ro = pk_relax_opts_default();
    ro.flat = 1;
    ro.grad_tol = 1e-11; /* energy error ~ g^2 / lambda: far below the 1e-9 asked below */
    pk_relax_result rr;
    assert_int_equal(pk_relax(m, x, &ro, &rr, &err), PK_OK);
    assert_true(rr.converged);
    double e_flat = rr.energy / (double)pk_model_n_impurities(m);
    pk_ising_opts o = pk_ising_opts_default();
    o.n_shells = 1;
    pk_ising_data d;
    assert_int_equal(pk_ising_data_from_catalog(c, &o, &d, &err), PK_OK);
    assert_int_equal(d.n, 1);
    assert_close(d.e[0], mn.energy_per_impurity, 0.0, 0.0); /* copied */
    pk_ising_data_free(&d);
    o.from_flat = 1;
    assert_int_equal(pk_ising_data_from_catalog(c, &o, &d, &err), PK_OK);
    assert_int_equal(d.n, 1);
    assert_close(d.e_flat, e_flat, 1e-9, 0.0);
    /* the buckled minimum lies below the flat state (gamma 60 is far above threshold) */
    assert_true(d.e[0] < 0.0);
    assert_close(d.e[0], mn.energy_per_impurity - e_flat, 1e-9, 1e-12);
    pk_ising_data_free(&d);
    free(x);
    pk_model_destroy(m);
    assert_int_equal(pk_catalog_close(c, &err), PK_OK);

    /* the same minimum without the proof: left out by default */
    c = pk_catalog_open_read(cat_unproved, &err);
    if (!c)
        fail_msg("%s", err.msg);
    assert_int_equal(pk_catalog_get_minimum(c, 0, &mn, &err), PK_OK);
    assert_true(mn.is_minimum != 1);
    o = pk_ising_opts_default();
    o.n_shells = 1;
    assert_int_equal(pk_ising_data_from_catalog(c, &o, &d, &err), PK_OK);
    assert_int_equal(d.n, 0);
    assert_int_equal(d.n_excluded, 1);
    pk_ising_data_free(&d);
    o.include_unproved = 1;
    assert_int_equal(pk_ising_data_from_catalog(c, &o, &d, &err), PK_OK);
    assert_int_equal(d.n, 1);
    assert_int_equal(d.n_excluded, 0);
    pk_ising_data_free(&d);
    assert_int_equal(pk_catalog_close(c, &err), PK_OK);
}

/* -- candidate states in their own cells -- */

static void test_candidates_own_cells(void **state)
{
    (void)state;
    pk_params p = {0.1, 1.0, 0.01};
    pk_err err = {0, ""};
    size_t n_enlarged = 0;
    for (int kind = 0; kind < 4; kind++) {
        pk_lattice_kind lat = kind % 2 ? PK_LATTICE_SQUARE : PK_LATTICE_TRI;
        long a = kind < 2 ? 1 : 2; /* the (1,1) and (2,2) arrays */
        pk_campaign c;
        if (pk_campaign_candidates(lat, a, a, &p, NULL, NULL, &c, &err) != PK_OK)
            fail_msg("%s (%ld,%ld): %s", pk_lattice_name(lat), a, a, err.msg);
        assert_int_equal(c.n_items, pk_spins_n_states(lat));
        pk_impurities imp = {PK_IMP_ARRAY, a, a, 0, NULL};
        for (size_t i = 0; i < c.n_items; i++) {
            assert_int_equal(c.own_cell[i], 1);
            pk_cell own;
            assert_int_equal(pk_spins_state_cell(pk_spins_state(lat, i), a, a, &own, &err), PK_OK);
            const pk_cell *got = &c.items[i].cell;
            assert_true(got->a11 == own.a11 && got->a12 == own.a12 && got->a21 == own.a21 &&
                        got->a22 == own.a22);
            /* the smallest k <= 3 whose k-fold cell holds a mesh (as pk_explore_run lays it) */
            pk_model *m = NULL;
            long k = 0;
            while (!m && ++k <= 3) {
                pk_cell ck = {k * own.a11, k * own.a12, k * own.a21, k * own.a22};
                m = pk_model_create(lat, &ck, &imp, &p, NULL);
            }
            if (!m)
                fail_msg("%s: no mesh on up to 3 times its cell", c.items[i].name);
            n_enlarged += k > 1;
            pk_model_destroy(m);
        }
        pk_campaign_free(&c);
    }
    assert_true(n_enlarged > 0); /* the test data: some period cell is too thin as it is */
}

/* -- the cluster fit on a small design -- */

enum { CF_N = 9, CF_NO = 2 };

static void cf_data(double *f, double *e)
{
    uint64_t st = 2024;
    for (int i = 0; i < CF_N; i++) {
        f[i * CF_NO] = 2.0 * tu_rand(&st) - 1.0;
        f[i * CF_NO + 1] = 2.0 * tu_rand(&st) - 1.0;
        e[i] = 0.3 + 0.2 * f[i * CF_NO] - 0.1 * f[i * CF_NO + 1] + 0.01 * (tu_rand(&st) - 0.5);
    }
}

static pk_cluster_fit cf_fit(size_t n, const double *f, const double *e, const double *w)
{
    pk_cluster_fit_opts o = pk_cluster_fit_opts_default();
    pk_cluster_fit r;
    pk_err err = {0, ""};
    if (pk_cluster_fit_run(n, CF_NO, f, e, w, &o, &r, &err) != PK_OK)
        fail_msg("pk_cluster_fit_run: %s", err.msg);
    return r;
}

static void test_cluster_fit_small(void **state)
{
    (void)state;
    double f[CF_N * CF_NO], e[CF_N], w[CF_N];
    cf_data(f, e);
    for (int i = 0; i < CF_N; i++)
        w[i] = (double)(1 + i % 3);
    /* weights: the unweighted fit of the rows repeated w times */
    double fd[3 * CF_N * CF_NO], ed[3 * CF_N];
    size_t nd = 0;
    for (int i = 0; i < CF_N; i++)
        for (int r = 0; r < (int)w[i]; r++, nd++) {
            fd[nd * CF_NO] = f[i * CF_NO], fd[nd * CF_NO + 1] = f[i * CF_NO + 1];
            ed[nd] = e[i];
        }
    pk_cluster_fit fw = cf_fit(CF_N, f, e, w), fdup = cf_fit(nd, fd, ed, NULL);
    /* 1e-12: least squares of O(1) numbers on a design of condition ~10 */
    assert_close(fw.e0, fdup.e0, 1e-12, 1e-14);
    for (int a = 0; a < CF_NO; a++)
        assert_close(fw.eci[a], fdup.eci[a], 1e-12, 1e-14);
    assert_close(fw.rms_residual, fdup.rms_residual, 1e-10, 1e-16);
    /* leave-one-out, unweighted and weighted: refit without point i, residual at i */
    for (int weighted = 0; weighted < 2; weighted++) {
        double s = 0.0, sw = 0.0;
        for (int i = 0; i < CF_N; i++) {
            double fo[CF_N * CF_NO], eo[CF_N], wo[CF_N];
            size_t n = 0;
            for (int j = 0; j < CF_N; j++)
                if (j != i) {
                    fo[n * CF_NO] = f[j * CF_NO], fo[n * CF_NO + 1] = f[j * CF_NO + 1];
                    eo[n] = e[j], wo[n] = w[j], n++;
                }
            pk_cluster_fit ri = cf_fit(n, fo, eo, weighted ? wo : NULL);
            double pred = ri.e0 + ri.eci[0] * f[i * CF_NO] + ri.eci[1] * f[i * CF_NO + 1];
            double wi = weighted ? w[i] : 1.0;
            s += wi * (e[i] - pred) * (e[i] - pred);
            sw += wi;
        }
        pk_cluster_fit r = cf_fit(CF_N, f, e, weighted ? w : NULL);
        assert_close(r.cv_rmse, sqrt(s / sw), 1e-9, 0.0); /* refits: round-off of 1e-12 fits */
    }
    /* standard errors: sigma^2 (A^T A)^-1 with sigma^2 = RSS / (n - 3), columns 1, f0, f1 */
    double M[3][3] = {{0}}, rss = 0.0;
    pk_cluster_fit r = cf_fit(CF_N, f, e, NULL);
    for (int i = 0; i < CF_N; i++) {
        double row[3] = {1.0, f[i * CF_NO], f[i * CF_NO + 1]};
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++)
                M[a][b] += row[a] * row[b];
        double res = e[i] - (r.e0 + r.eci[0] * row[1] + r.eci[1] * row[2]);
        rss += res * res;
    }
    double det = M[0][0] * (M[1][1] * M[2][2] - M[1][2] * M[2][1]) -
                 M[0][1] * (M[1][0] * M[2][2] - M[1][2] * M[2][0]) +
                 M[0][2] * (M[1][0] * M[2][1] - M[1][1] * M[2][0]);
    double inv00 = (M[1][1] * M[2][2] - M[1][2] * M[2][1]) / det;
    double inv11 = (M[0][0] * M[2][2] - M[0][2] * M[2][0]) / det;
    double inv22 = (M[0][0] * M[1][1] - M[0][1] * M[1][0]) / det;
    double s2 = rss / (double)(CF_N - 3);
    assert_close(r.e0_err, sqrt(s2 * inv00), 1e-9, 0.0); /* cofactors of a 3 x 3: round-off */
    assert_close(r.eci_err[0], sqrt(s2 * inv11), 1e-9, 0.0);
    assert_close(r.eci_err[1], sqrt(s2 * inv22), 1e-9, 0.0);
}

/* LOO RMS of the fit of e on the orbits in subset (k of CF_NO + 1 columns of f3). */
static double subset_cv(const double *f3, const double *e, const size_t *subset, size_t k)
{
    double fs[CF_N * 3];
    for (int i = 0; i < CF_N; i++)
        for (size_t j = 0; j < k; j++)
            fs[(size_t)i * k + j] = f3[i * 3 + (int)subset[j]];
    pk_cluster_fit_opts o = pk_cluster_fit_opts_default();
    pk_cluster_fit r;
    pk_err err = {0, ""};
    if (pk_cluster_fit_run(CF_N, k, fs, e, NULL, &o, &r, &err) != PK_OK)
        fail_msg("pk_cluster_fit_run: %s", err.msg);
    return r.cv_rmse;
}

static void test_cluster_selection_path(void **state)
{
    (void)state;
    /* three candidate orbits: the energy follows the first, the other two are noise */
    double f3[CF_N * 3], e[CF_N];
    uint64_t st = 77;
    for (int i = 0; i < CF_N; i++) {
        for (int a = 0; a < 3; a++)
            f3[i * 3 + a] = 2.0 * tu_rand(&st) - 1.0;
        e[i] = 0.1 + 0.5 * f3[i * 3] + 0.02 * (tu_rand(&st) - 0.5);
    }
    /* the LOO RMS of E0 alone: residuals e_i - mean, each over 1 - 1/n */
    double mean = 0.0, s = 0.0;
    for (int i = 0; i < CF_N; i++)
        mean += e[i] / CF_N;
    for (int i = 0; i < CF_N; i++)
        s += (e[i] - mean) * (e[i] - mean);
    double best = sqrt(s / CF_N) * CF_N / (CF_N - 1.0);
    /* the greedy path: add the orbit whose model has the lowest LOO RMS while it is lower */
    size_t sel[3], ns = 0;
    int used[3] = {0, 0, 0};
    while (ns < 3 && ns + 2 < CF_N) {
        size_t pick = 3;
        double pick_cv = best;
        for (size_t a = 0; a < 3; a++) {
            if (used[a])
                continue;
            size_t trial[3];
            memcpy(trial, sel, ns * sizeof *sel);
            trial[ns] = a;
            double cv = subset_cv(f3, e, trial, ns + 1);
            if (cv < pick_cv)
                pick = a, pick_cv = cv;
        }
        if (pick == 3)
            break;
        sel[ns++] = pick, used[pick] = 1, best = pick_cv;
    }
    assert_true(ns >= 1 && sel[0] == 0); /* the test data: the signal's orbit comes first */
    pk_cluster_fit_opts o = pk_cluster_fit_opts_default();
    o.select = 1;
    pk_cluster_fit r;
    pk_err err = {0, ""};
    assert_int_equal(pk_cluster_fit_run(CF_N, 3, f3, e, NULL, &o, &r, &err), PK_OK);
    assert_int_equal(r.n_selected, ns);
    for (size_t a = 0; a < 3; a++) {
        int in = 0;
        for (size_t k = 0; k < r.n_selected; k++)
            in |= r.orbit[k] == a;
        assert_int_equal(in, used[a]);
    }
    assert_close(r.cv_rmse, best, 1e-9, 0.0); /* the same fit: round-off */
}

/* -- the free sheet's pucker counts -- */

static void test_freesheet_flat_puckers(void **state)
{
    (void)state;
    pk_impurities arr = {PK_IMP_ARRAY, 2, 2, 0, NULL};
    pk_params p = {0.1, 1.0, 0.01};
    pk_err err = {0, ""};
    pk_freesheet *s = pk_freesheet_create(8, &arr, &p, &err);
    if (!s)
        fail_msg("pk_freesheet_create: %s", err.msg);
    size_t nn = pk_freesheet_n_nodes(s), ni = pk_freesheet_n_impurities(s);
    assert_true(ni > 1);
    double *x = malloc(3 * nn * sizeof *x);
    assert_non_null(x);
    pk_freesheet_reference_state(s, x);
    pk_freesheet_obs obs;
    assert_int_equal(pk_freesheet_observe(s, x, &obs, &err), PK_OK);
    assert_int_equal(obs.n_pucker_up, 0);
    assert_int_equal(obs.n_pucker_down, 0);
    assert_true(obs.pucker_min == 0.0 && obs.pucker_max == 0.0); /* exactly: z = 0 everywhere */
    free(x);
    pk_freesheet_destroy(s);
}

/* -- Newton's convergence flag -- */

static void test_newton_converged_flag(void **state)
{
    (void)state;
    pk_impurities one = {PK_IMP_SINGLE, 0, 0, 0, NULL};
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(3), one, 0.1, 1.0, 0.05);
    double *x = tu_perturbed_state(m, 0.2, 0.02, 3);
    pk_hessian *h = pk_hessian_create(m, NULL);
    assert_non_null(h);
    pk_newton_opts o = pk_newton_opts_default();
    o.max_iter = 1;
    pk_newton_result r;
    pk_err err = {0, ""};
    assert_int_equal(pk_hessian_newton(h, x, &o, &r, &err), PK_OK);
    assert_true(r.max_grad > o.grad_tol);      /* the test data: one step does not get there */
    assert_int_equal(r.stop, PK_STOP_MAXEVAL); /* max_iter spent */
    assert_false(r.converged);
    o.max_iter = 200;
    o.grad_tol = 1e-10;
    assert_int_equal(pk_hessian_newton(h, x, &o, &r, &err), PK_OK);
    assert_true(r.converged);
    assert_true(r.max_grad <= o.grad_tol);
    pk_hessian_destroy(h);
    free(x);
    pk_model_destroy(m);
}

/* -- the CLI's default square domain -- */

static void test_cli_square_default_cell(void **state)
{
    (void)state;
    static char out[1 << 16];
    int st = tu_run_cli_stdout("relax --lattice square --json", out, sizeof out);
    if (st != 0)
        fail_msg("relax --lattice square: exit %d: %s", st, out);
    json_t *j = tu_json_parse(out);
    assert_int_equal((long)tu_json_num(j, "n_nodes"), 4 * 12 * 12);
    json_t *cell = json_object_get(j, "cell");
    assert_true(json_is_array(cell) && json_array_size(cell) == 4);
    const long want[4] = {24, 0, 0, 24};
    for (size_t i = 0; i < 4; i++)
        assert_int_equal(json_integer_value(json_array_get(cell, i)), want[i]);
    json_decref(j);
}

/* -- the Ising shell features -- */

static void test_ising_phi_ferro(void **state)
{
    (void)state;
    const struct {
        pk_lattice_kind kind;
        const char *key;
        double z;
    } cases[] = {{PK_LATTICE_TRI, "1:1,0,1:+", 6.0}, {PK_LATTICE_SQUARE, "1:1,0,1:+", 4.0}};
    for (size_t c = 0; c < 2; c++) {
        double phi[3];
        int has_flat = 1;
        pk_err err = {0, ""};
        if (pk_ising_key_phi(cases[c].kind, cases[c].key, 3, phi, &has_flat, &err) != PK_OK)
            fail_msg("%s: %s", cases[c].key, err.msg);
        assert_false(has_flat);
        for (int k = 0; k < 3; k++)
            assert_close(phi[k], cases[c].z / 2.0, 0.0, 1e-15);
    }
}

/* -- a state file that cannot replace its target -- */

static void test_store_rename_fails(void **state)
{
    (void)state;
    char d[] = "/tmp/pucker_mutants_store_XXXXXX", path[128], inner[160];
    assert_non_null(mkdtemp(d));
    snprintf(path, sizeof path, "%s/s.h5", d);
    snprintf(inner, sizeof inner, "%s/keep", path);
    assert_int_equal(mkdir(path, 0700), 0); /* the target is a non-empty directory */
    FILE *f = fopen(inner, "w");
    assert_non_null(f);
    fclose(f);
    pk_impurities one = {PK_IMP_SINGLE, 0, 0, 0, NULL};
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(3), one, 0.1, 1.0, 0.05);
    double *x = malloc(pk_model_n_dof(m) * sizeof *x);
    assert_non_null(x);
    pk_model_reference_state(m, x);
    pk_err err = {0, ""};
    pk_state_info info = pk_state_info_default();
    assert_int_not_equal(pk_state_save(path, m, x, &info, &err), PK_OK);
    if (!strstr(err.msg, path))
        fail_msg("the message does not name '%s': %s", path, err.msg);
    struct stat sb;
    assert_int_equal(stat(inner, &sb), 0); /* the directory is untouched */
    char cmd[200];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", d);
    assert_int_equal(system(cmd), 0);
    free(x);
    pk_model_destroy(m);
}

/* -- the MIP with a four-body term -- */

static void test_cluster_mip_quads(void **state)
{
    (void)state;
    pk_superlattice sl;
    assert_int_equal(pk_superlattice_init(PK_LATTICE_TRI, 4, 4, &sl, NULL), PK_OK);
    pk_cluster_spec sp = {1.0, sqrt(3.0)}; /* the nearest pair and the smallest quads */
    pk_err err = {0, ""};
    pk_cluster_set *cs = pk_cluster_set_create(&sl, &sp, &err);
    if (!cs)
        fail_msg("%s", err.msg);
    size_t no = pk_cluster_set_n_orbits(cs);
    assert_true(no >= 2 && pk_cluster_set_orbit(cs, no - 1)->n_body == 4);
    pk_hnf h = {4, 0, 4};
    const double q_values[2] = {-0.7, 0.7}; /* both signs of the quad term's linearisation */
    for (int qi = 0; qi < 2; qi++) {
        pk_cluster_fit f;
        memset(&f, 0, sizeof f);
        f.n_orbits = f.n_selected = no;
        for (size_t a = 0; a < no; a++) {
            f.orbit[a] = a;
            f.eci[a] = pk_cluster_set_orbit(cs, a)->n_body == 2 ? 0.3 : q_values[qi];
        }
        double brute = INFINITY;
        signed char s[16];
        for (unsigned bits = 0; bits < (1u << 16); bits++) {
            for (int i = 0; i < 16; i++)
                s[i] = (signed char)((bits >> i) & 1 ? 1 : -1);
            double e;
            assert_int_equal(pk_cluster_energy(cs, &f, h, s, &e, &err), PK_OK);
            brute = fmin(brute, e);
        }
        pk_cluster_mip_opts mo = pk_cluster_mip_opts_default();
        double best;
        int proved = 0;
        if (pk_cluster_mip_ground_state(cs, &f, h, &mo, s, &best, &proved, &err) != PK_OK)
            fail_msg("%s", err.msg);
        assert_true(proved);
        assert_close(best, brute, 0.0, 1e-12); /* sums of a few terms: round-off */
    }
    pk_cluster_set_destroy(cs);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_threshold_bracket_mean),
        cmocka_unit_test(test_cluster_energy_constant),
        cmocka_unit_test(test_catalog_shard_range),
        cmocka_unit_test(test_export_height_about_mean),
        cmocka_unit_test(test_candidates_own_cells),
        cmocka_unit_test(test_cluster_fit_small),
        cmocka_unit_test(test_cluster_selection_path),
        cmocka_unit_test(test_freesheet_flat_puckers),
        cmocka_unit_test(test_newton_converged_flag),
        cmocka_unit_test(test_cli_square_default_cell),
        cmocka_unit_test(test_ising_phi_ferro),
        cmocka_unit_test(test_store_rename_fails),
        cmocka_unit_test(test_cluster_mip_quads),
        cmocka_unit_test_setup_teardown(test_network_refuses_bad_rows, setup, teardown),
        cmocka_unit_test_setup_teardown(test_fitdata_flat_and_unproved, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
