/* Facts the rest of the suite did not pin, each with its expected value derived here:
 *
 * - the catalog refuses a record relaxed at another bending rigidity kappa_tilde (or another
 *   spring constant k) than the catalog's run: its energy belongs to other physics;
 * - preconditioned L-BFGS on a quadratic with H0 = P^-1 = lambda K^-1: the first step leaves the
 *   error (1 - lambda) e0, and the BFGS update's secant condition H1 y0 = s0 makes the second
 *   step land on the minimum, so the run converges after exactly two iterations (three
 *   evaluations); a two-loop recursion with a wrong sign has no secant property and falls back
 *   on preconditioned steepest descent, which gains only a factor |1 - lambda| per step;
 * - the search's Metropolis rule at T = 0: the current energy never rises, and every downhill
 *   proposal is accepted, so the current state ends as the lowest minimum found;
 * - disconnectivity graphs: a saddle below either of its minima is refused, the top level lies
 *   above every saddle (one superbasin on a connected network), the lowest one above the lowest
 *   minimum, and each node's lowest minimum is the leftmost of its members;
 * - the model refuses a negative bending rigidity and a spring constant <= 0;
 * - the coupling fit's standard errors and weighted RMS residual on a straight line, against the
 *   textbook formulas of weighted least squares;
 * - the mean first-passage time of a three-state network by the master equation and by kinetic
 *   Monte Carlo against its closed form;
 * - the explorer's summary counts (not minima, flipped) against its own records, with a flat
 *   start that must end on the flat saddle above the buckling threshold;
 * - the height structure factor's Parseval sum on heights lifted off z = 0, and spin 0 for the
 *   impurities of the flat state. */
#include "testutil.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pucker/catalog.h"
#include "pucker/disconnectivity.h"
#include "pucker/explore.h"
#include "pucker/fit.h"
#include "pucker/kinetics.h"
#include "pucker/network.h"
#include "pucker/search.h"
#include "pucker/structure.h"

/* -- the catalog's physics check -- */

static char dir[64];

static int setup(void **state)
{
    (void)state;
    return tu_tmpdir_create(dir, sizeof dir, "survivors");
}

static int teardown(void **state)
{
    (void)state;
    return tu_tmpdir_remove(dir);
}

#define CAT_EPS 0.1
#define CAT_GAMMA 200.0

static void test_catalog_refuses_other_physics(void **state)
{
    (void)state;
    char path[128];
    snprintf(path, sizeof path, "%s/kt.h5", dir);
    pk_catalog_params p = pk_catalog_params_default();
    snprintf(p.run_kind, sizeof p.run_kind, "test");
    p.lattice = PK_LATTICE_TRI;
    p.imp_kind = PK_IMP_ARRAY;
    p.array_n = p.array_m = 2;
    p.eps = CAT_EPS;
    p.k = 1.0;
    p.kappa_tilde =
        pk_kappa_tilde_for_gamma(PK_LATTICE_TRI, CAT_EPS, 1.0, CAT_GAMMA, PK_OMEGA0_LINEAR);
    p.gamma = pk_gamma_of(PK_LATTICE_TRI, CAT_EPS, 1.0, p.kappa_tilde, PK_OMEGA0_LINEAR);
    p.seed = 7;
    snprintf(p.settings, sizeof p.settings, "test-suite");
    pk_impurities imp = {PK_IMP_ARRAY, 2, 2, 0, NULL};
    pk_model *own = tu_model(PK_LATTICE_TRI, pk_cell_hex(4), imp, CAT_EPS, 1.0, p.kappa_tilde);
    /* the same lattice, cell, array and eps; only kappa_tilde (doubled) or k differs */
    pk_model *other_kt =
        tu_model(PK_LATTICE_TRI, pk_cell_hex(4), imp, CAT_EPS, 1.0, 2.0 * p.kappa_tilde);
    pk_model *other_k = tu_model(PK_LATTICE_TRI, pk_cell_hex(4), imp, CAT_EPS, 2.0, p.kappa_tilde);

    /* a failure record (no state needed): budget spent at the reference state */
    size_t nd = pk_model_n_dof(own);
    double *x = malloc(nd * sizeof *x);
    assert_non_null(x);
    pk_model_reference_state(own, x);
    pk_catalog_record r = pk_catalog_record_default();
    r.start_key = "hex4/++++";
    r.initial_pattern = "++++";
    r.method = PK_METHOD_FIRE;
    r.status = PK_REC_NOT_CONVERGED;
    r.message = "budget spent";
    r.relax.stop = PK_STOP_MAXEVAL;
    r.relax.energy = 0.0;
    r.x = x;

    pk_err err;
    pk_catalog_opts co = pk_catalog_opts_default();
    pk_catalog *c = pk_catalog_open(path, &p, PK_CATALOG_CREATE, &co, &err);
    if (!c)
        fail_msg("pk_catalog_open: %s", err.msg);
    const pk_model *bad[] = {other_kt, other_k};
    const char *what[] = {"kappa_tilde doubled", "k doubled"};
    for (int i = 0; i < 2; i++) {
        memset(&err, 0, sizeof err);
        int rc = pk_catalog_append(c, bad[i], &r, NULL, &err);
        if (rc != PK_EINVAL)
            fail_msg("%s: append returned %d, want PK_EINVAL (%s)", what[i], rc, err.msg);
        if (!strstr(err.msg, "is not the catalog's run") || !strstr(err.msg, "kappa_tilde"))
            fail_msg("%s: message '%s' does not name the mismatch", what[i], err.msg);
        assert_int_equal(pk_catalog_n_records(c), 0);
    }
    /* the control: the same record with the catalog's own model is taken */
    if (pk_catalog_append(c, own, &r, NULL, &err) != PK_OK)
        fail_msg("own model: %s", err.msg);
    assert_int_equal(pk_catalog_n_records(c), 1);
    assert_int_equal(pk_catalog_close(c, &err), PK_OK);
    free(x);
    pk_model_destroy(own);
    pk_model_destroy(other_kt);
    pk_model_destroy(other_k);
}

/* -- preconditioned L-BFGS on a quadratic -- */

/* P^-1 = lambda (K + T)^-1 on the in-plane node coordinates (T: the two in-plane translations,
 * orthonormal, which the gradient never has), the identity on z and the strains (masked by the
 * relaxer). L is the Cholesky factor of K + T, row-major, dimension nv. */
typedef struct {
    size_t n_nodes, nv;
    double lambda, *L, *w;
} quad_pc;

static int quad_solve(void *ctx, const double *in, double *out, pk_err *err)
{
    (void)err;
    quad_pc *q = ctx;
    size_t nv = q->nv, nn = q->n_nodes;
    for (size_t i = 0; i < 3 * nn + 3; i++)
        out[i] = in[i];
    for (size_t a = 0; a < nn; a++)
        for (int c = 0; c < 2; c++)
            q->w[2 * a + c] = in[3 * a + c];
    for (size_t i = 0; i < nv; i++) { /* L y = b */
        double s = q->w[i];
        for (size_t j = 0; j < i; j++)
            s -= q->L[i * nv + j] * q->w[j];
        q->w[i] = s / q->L[i * nv + i];
    }
    for (size_t i = nv; i-- > 0;) { /* L^T z = y */
        double s = q->w[i];
        for (size_t j = i + 1; j < nv; j++)
            s -= q->L[j * nv + i] * q->w[j];
        q->w[i] = s / q->L[i * nv + i];
    }
    for (size_t a = 0; a < nn; a++)
        for (int c = 0; c < 2; c++)
            out[3 * a + c] = q->lambda * q->w[2 * a + c];
    return PK_OK;
}

/* Run plbfgs from x* + e0 (e0: in-plane, zero mean, up to amp) with P^-1 = lambda K^-1. */
static void plbfgs_on_quadratic(double lambda, pk_relax_result *res, double *err_out)
{
    /* eps = 0: every spring at rest in the reference state, which is then the exact minimum
       x* (energy 0); flat and at fixed cell the energy is the springs' alone (z = 0: no
       bending), and K, its Hessian at x*, has the two in-plane translations as null space */
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(4),
                           (pk_impurities){PK_IMP_ARRAY, 2, 2, 0, NULL}, 0.0, 1.0, 1.0);
    pk_err err;
    size_t nn = pk_model_n_nodes(m), nd = pk_model_n_dof(m), nv = 2 * nn;
    double *xs = malloc(nd * sizeof *xs), *x = malloc(nd * sizeof *x);
    double *gp = malloc(nd * sizeof *gp), *gm = malloc(nd * sizeof *gm);
    double *K = calloc(nv * nv, sizeof *K);
    assert_true(xs && x && gp && gm && K);
    pk_model_reference_state(m, xs);
    pk_evaluator *ev = pk_evaluator_create(m, &err);
    assert_non_null(ev);
    /* K by central differences of the gradient: error h^2 |E''''| / 6 ~ 1e-9 relative at
       h = 1e-4 (unit springs), far below what the derivation below needs */
    const double h = 1e-4;
    for (size_t j = 0; j < nv; j++) {
        size_t dj = 3 * (j / 2) + j % 2;
        memcpy(x, xs, nd * sizeof *x);
        x[dj] = xs[dj] + h;
        pk_energy_eval(ev, x, gp, NULL);
        x[dj] = xs[dj] - h;
        pk_energy_eval(ev, x, gm, NULL);
        for (size_t i = 0; i < nv; i++) {
            size_t di = 3 * (i / 2) + i % 2;
            K[i * nv + j] = (gp[di] - gm[di]) / (2.0 * h);
        }
    }
    for (size_t i = 0; i < nv; i++) /* symmetrise, add T = sum_c t_c t_c^T, t_c = e_c / sqrt(nn) */
        for (size_t j = 0; j < i; j++) {
            double s = 0.5 * (K[i * nv + j] + K[j * nv + i]);
            K[i * nv + j] = K[j * nv + i] = s;
        }
    for (size_t i = 0; i < nv; i++)
        for (size_t j = 0; j < nv; j++)
            if (i % 2 == j % 2)
                K[i * nv + j] += 1.0 / (double)nn;
    /* Cholesky in place (lower triangle) */
    for (size_t j = 0; j < nv; j++) {
        double d = K[j * nv + j];
        for (size_t k = 0; k < j; k++)
            d -= K[j * nv + k] * K[j * nv + k];
        assert_true(d > 0.0);
        K[j * nv + j] = sqrt(d);
        for (size_t i = j + 1; i < nv; i++) {
            double s = K[i * nv + j];
            for (size_t k = 0; k < j; k++)
                s -= K[i * nv + k] * K[j * nv + k];
            K[i * nv + j] = s / K[j * nv + j];
        }
    }
    quad_pc *q = malloc(sizeof *q);
    assert_non_null(q);
    *q = (quad_pc){nn, nv, lambda, K, malloc(nv * sizeof(double))};
    assert_non_null(q->w);

    /* the start: x* plus an in-plane error of zero mean (no translation), 1e-6 a0: the cubic
       terms of the energy then move the gradient by ~1e-12, three orders below grad_tol */
    const double amp = 1e-6;
    uint64_t seed = 12345;
    memcpy(x, xs, nd * sizeof *x);
    double mean[2] = {0, 0};
    for (size_t a = 0; a < nn; a++)
        for (int c = 0; c < 2; c++) {
            double d = amp * tu_rand(&seed);
            x[3 * a + c] += d;
            mean[c] += d / (double)nn;
        }
    for (size_t a = 0; a < nn; a++)
        for (int c = 0; c < 2; c++)
            x[3 * a + c] -= mean[c];

    pk_relax_opts o = pk_relax_opts_default();
    o.method = PK_METHOD_PLBFGS;
    o.flat = 1;
    o.fix_cell = 1;
    pk_relaxer *r = pk_relaxer_create(m, &o, &err);
    if (!r)
        fail_msg("pk_relaxer_create: %s", err.msg);
    pk_precond_ops ops = {quad_solve, NULL, q};
    assert_int_equal(pk_relaxer_set_precond(r, &ops, &err), PK_OK);
    if (pk_relaxer_run(r, x, res, &err) != PK_OK)
        fail_msg("pk_relaxer_run: %s", err.msg);
    double e = 0.0;
    for (size_t i = 0; i < nd; i++)
        e = fmax(e, fabs(x[i] - xs[i]));
    *err_out = e;
    pk_relaxer_destroy(r);
    pk_evaluator_destroy(ev);
    free(q->w);
    free(q);
    free(K);
    free(gp);
    free(gm);
    free(x);
    free(xs);
    pk_model_destroy(m);
}

/* On the quadratic E = 1/2 e^T K e with P^-1 = lambda K^-1, lambda = 1/2: the first direction is
 * -P^-1 g0 = -lambda e0, and its first trial (alpha = 1) passes the weak Wolfe test (the slope
 * ratio 1 - lambda = 0.5 lies between c2 = 0.9 and 0; the decrease is 3/4 of E0, far above c1),
 * so e1 = e0/2, s0 = -e0/2, y0 = K s0 and g1 = K e1 = -y0. The two-loop recursion then gives
 * alpha = rho s0.g1 = -1, q = g1 - alpha y0 = 0, and d1 = -(alpha - 0) s0 = s0 = -e1: the second
 * trial lands on x*, where the gradient is below grad_tol. Two iterations, three evaluations.
 * With the second loop's sign flipped, d1 = -s0 is uphill: the memory is dropped and every step
 * is -P^-1 g, which halves the error: ~13 steps from |g| ~ 1e-6 to 1e-9. */
static void test_plbfgs_quadratic_two_steps(void **state)
{
    (void)state;
    pk_relax_result res;
    double dx;
    plbfgs_on_quadratic(0.5, &res, &dx);
    assert_true(res.converged);
    assert_int_equal(res.iterations, 2);
    assert_int_equal(res.evaluations, 3);
    /* the end point is x*: its error is that of the quadratic model, ~1e-12 a0 (cubic terms at
       |e0| = 1e-6) plus 1e-9 relative of |e0| from K's finite differences; 1e-10 a0 leaves a
       margin of 100 and is 1e4 below |e0| */
    assert_true(dx < 1e-10);
}

/* -- the search's Metropolis rule at T = 0 -- */

/* The current energy per impurity after each step, from the progress line: the first, the
 * last, and the first rise (step, from, to) if any. */
typedef struct {
    size_t n, rose_at;
    double first, last, rose_from, rose_to;
} cur_trace;

static void trace_progress(size_t relaxations, size_t budget, double best, const char *what,
                           void *data)
{
    (void)relaxations;
    (void)budget;
    (void)best;
    cur_trace *t = data;
    const char *s = strstr(what, ", current ");
    if (!s)
        fail_msg("progress line '%s' has no current energy", what);
    double e = strtod(s + strlen(", current "), NULL);
    if (t->n == 0)
        t->first = e;
    else if (e > t->last && !t->rose_at) {
        t->rose_at = t->n;
        t->rose_from = t->last;
        t->rose_to = e;
    }
    t->last = e;
    t->n++;
}

/* At T = 0 Metropolis accepts exactly the proposals with de <= 0, so the current energy is the
 * running minimum of the proved minima relaxed: it never rises, and it ends as the lowest one
 * found (the best). Started from the ferromagnetic pattern on the 8-impurity cell of the (4,4)
 * array at gamma = 20 (test_search's cell), whose ground state is the zigzag: the search must
 * go downhill at least once. */
static void test_search_zero_temperature_downhill(void **state)
{
    (void)state;
    pk_search_opts o = pk_search_opts_default();
    o.lattice = PK_LATTICE_TRI;
    o.array_n = o.array_m = 4;
    o.params.eps = 0.1;
    o.params.k = 1.0;
    o.params.kappa_tilde =
        pk_kappa_tilde_for_gamma(PK_LATTICE_TRI, 0.1, 1.0, 20.0, PK_OMEGA0_LINEAR);
    o.cell = (pk_cell){8, 8, -16, 32};
    o.budget = 10;
    o.temperature = 0.0;
    o.start = "++++++++";
    o.batch = 1; /* one proposal per step: the first progress line is the start's energy */
    o.seed = 3;
    cur_trace t = {0, 0, NAN, NAN, NAN, NAN};
    o.progress = trace_progress;
    o.progress_data = &t;
    pk_err err;
    pk_search *s = pk_search_create(&o, NULL, &err);
    if (!s)
        fail_msg("pk_search_create: %s", err.msg);
    if (pk_search_run(s, &err) != PK_OK)
        fail_msg("pk_search_run: %s", err.msg);
    pk_search_best b;
    pk_search_get_best(s, &b);
    assert_true(b.found);
    assert_true(t.n >= 2);
    /* the progress line prints the current energy per impurity with 10 significant digits:
       equal energies print equal, and 1e-9 relative covers the rounding of one print */
    if (t.rose_at)
        fail_msg("step %zu: the current energy rose from %.10g to %.10g at T = 0", t.rose_at,
                 t.rose_from, t.rose_to);
    assert_true(b.energy_per_impurity < t.first - 1e-9 * fabs(t.first)); /* went downhill */
    assert_close(t.last, b.energy_per_impurity, 1e-9, 0);
    pk_search_destroy(s);
}

/* -- disconnectivity graphs -- */

/* A saddle must lie at or above both of its minima: one above its first minimum but below its
 * second is refused as well as one below the first. The top level lies above every saddle. */
static void test_dgraph_saddle_below_either_end(void **state)
{
    (void)state;
    const double e[3] = {0.0, 1.0, 2.0};
    pk_dgraph_edge ed[2] = {{0, 2, 2.5}, {0, 1, 0.5}}; /* the second is below minimum 1 */
    pk_err err = {0, ""};
    assert_null(pk_dgraph_build(3, e, 2, ed, NULL, &err));
    assert_int_equal(err.code, PK_EINVAL);
    assert_non_null(strstr(err.msg, "saddle 1"));
    ed[1] = (pk_dgraph_edge){1, 0, 0.5}; /* the same saddle, its ends swapped */
    err = (pk_err){0, ""};
    assert_null(pk_dgraph_build(3, e, 2, ed, NULL, &err));
    assert_non_null(strstr(err.msg, "saddle 1"));
    ed[1].e = 1.0; /* at the higher minimum's energy: allowed */
    pk_dgraph *g = pk_dgraph_build(3, e, 2, ed, NULL, &err);
    assert_non_null(g);
    /* the network is connected and its highest saddle (2.5, the only way to minimum 2) is a
     * bridge: the top level, above every saddle, holds one superbasin of all three minima */
    size_t n_top = 0;
    for (size_t v = 0; v < pk_dgraph_n_nodes(g); v++)
        if (pk_dgraph_node_at(g, v)->level == 0) {
            n_top++;
            assert_int_equal(pk_dgraph_node_at(g, v)->n_minima, 3);
        }
    assert_int_equal(n_top, 1);
    assert_true(pk_dgraph_level(g, 0) > 2.5);
    pk_dgraph_destroy(g);
}

/* The node of minimum j at level k: walk up from its deepest node (-1 if it is above level k). */
static long node_at_level(const pk_dgraph *g, size_t j, int k)
{
    long v = pk_dgraph_leaf_node(g, j);
    while (v >= 0 && pk_dgraph_node_at(g, (size_t)v)->level > k)
        v = pk_dgraph_node_at(g, (size_t)v)->parent;
    return v >= 0 && pk_dgraph_node_at(g, (size_t)v)->level == k ? v : -1;
}

/* On a random network of 14 minima and 24 saddles: every level holds a superbasin (the lowest
 * one lies above the lowest minimum, whose deepest node is at the lowest level), and the layout
 * puts each node's items in the order of their lowest minima, so that within every node its
 * lowest minimum is the leftmost of its members (and the global minimum is at x = 0). */
static void test_dgraph_levels_and_order(void **state)
{
    (void)state;
    enum { N = 14, NE = 24 };
    uint64_t seed = 99;
    double e[N];
    pk_dgraph_edge ed[NE];
    size_t jmin = 0;
    for (size_t j = 0; j < N; j++) {
        e[j] = tu_rand(&seed);
        if (e[j] < e[jmin])
            jmin = j;
    }
    for (size_t k = 0; k < NE; k++) {
        size_t a = (size_t)((tu_rand(&seed) + 1.0) * 0.5 * N) % N, b = (a + 1 + k) % N;
        ed[k] = (pk_dgraph_edge){a, b, fmax(e[a], e[b]) + 0.5 * (tu_rand(&seed) + 1.0)};
    }
    pk_dgraph_opts o = pk_dgraph_opts_default();
    o.n_levels = 12;
    pk_err err = {0, ""};
    pk_dgraph *g = pk_dgraph_build(N, e, NE, ed, &o, &err);
    if (!g)
        fail_msg("pk_dgraph_build: %s", err.msg);
    assert_true(pk_dgraph_level(g, o.n_levels - 1) > e[jmin]);
    assert_int_equal(pk_dgraph_node_at(g, (size_t)pk_dgraph_leaf_node(g, jmin))->level,
                     o.n_levels - 1);
    assert_true(pk_dgraph_leaf_x(g, jmin) == 0.0);
    size_t n_checked = 0;
    for (size_t v = 0; v < pk_dgraph_n_nodes(g); v++) {
        const pk_dgraph_node *nd = pk_dgraph_node_at(g, v);
        double xl = pk_dgraph_leaf_x(g, nd->lowest);
        size_t members = 0;
        for (size_t j = 0; j < N; j++)
            if (node_at_level(g, j, nd->level) == (long)v) {
                members++;
                assert_true(e[j] >= e[nd->lowest]);
                if (pk_dgraph_leaf_x(g, j) < xl)
                    fail_msg(
                        "node %zu (level %d): minimum %zu (E %g) left of its lowest %zu (E %g)", v,
                        nd->level, j, e[j], nd->lowest, e[nd->lowest]);
            }
        assert_int_equal(members, nd->n_minima);
        n_checked += members > 2;
    }
    assert_true(n_checked >= 3); /* the test data: several nodes with more than two minima */
    pk_dgraph_destroy(g);
}

/* -- the model's parameter checks -- */

/* A negative or non-finite bending rigidity, or a spring constant <= 0, is refused naming the
 * parameter (model.h: kappa_tilde >= 0, k > 0); kappa_tilde = 0 (no bending) is a valid model. */
static void test_model_refuses_bad_rigidity(void **state)
{
    (void)state;
    pk_cell cell = pk_cell_hex(4);
    pk_impurities imp = {PK_IMP_ARRAY, 2, 2, 0, NULL};
    const struct {
        double k, kt;
        const char *needle;
    } bad[] = {{1.0, -0.1, "kappa_tilde"},
               {1.0, -INFINITY, "kappa_tilde"},
               {1.0, NAN, "kappa_tilde"},
               {0.0, 0.1, "spring constant"},
               {-1.0, 0.1, "spring constant"}};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        pk_params p = {0.1, bad[i].k, bad[i].kt};
        pk_err err = {0, ""};
        pk_model *m = pk_model_create(PK_LATTICE_TRI, &cell, &imp, &p, &err);
        if (m)
            fail_msg("k %g, kappa_tilde %g: model accepted", bad[i].k, bad[i].kt);
        assert_int_equal(err.code, PK_EINVAL);
        if (!strstr(err.msg, bad[i].needle))
            fail_msg("k %g, kappa_tilde %g: message '%s' lacks '%s'", bad[i].k, bad[i].kt, err.msg,
                     bad[i].needle);
    }
    pk_params ok = {0.1, 1.0, 0.0};
    pk_err err = {0, ""};
    pk_model *m = pk_model_create(PK_LATTICE_TRI, &cell, &imp, &ok, &err);
    if (!m)
        fail_msg("kappa_tilde 0: %s", err.msg);
    pk_model_destroy(m);
}

/* -- the coupling fit's error estimates -- */

/* A straight line E = E0 + J phi through 7 noisy points, by the textbook formulas of weighted
 * least squares (weights w_i; w = 1 for the unweighted fit): with means xm = sum w x / sum w,
 * Sxx = sum w (x - xm)^2, the slope J = sum w (x - xm) y / Sxx, E0 = ym - J xm; the residual
 * variance s^2 = sum w r^2 / (n - 2) (two parameters), se(J) = s / sqrt(Sxx),
 * se(E0) = s sqrt(1 / sum w + xm^2 / Sxx); the RMS residual sqrt(sum w r^2 / sum w). */
static void line_fit(size_t n, const double *x, const double *y, const double *w, double *coef,
                     double *se, double *rms)
{
    double sw = 0, sx = 0, sy = 0;
    for (size_t i = 0; i < n; i++) {
        double wi = w ? w[i] : 1.0;
        sw += wi;
        sx += wi * x[i];
        sy += wi * y[i];
    }
    double xm = sx / sw, ym = sy / sw, sxx = 0, sxy = 0;
    for (size_t i = 0; i < n; i++) {
        double wi = w ? w[i] : 1.0;
        sxx += wi * (x[i] - xm) * (x[i] - xm);
        sxy += wi * (x[i] - xm) * y[i];
    }
    coef[1] = sxy / sxx;
    coef[0] = ym - coef[1] * xm;
    double rss = 0;
    for (size_t i = 0; i < n; i++) {
        double r = y[i] - coef[0] - coef[1] * x[i];
        rss += (w ? w[i] : 1.0) * r * r;
    }
    double s2 = rss / (double)(n - 2);
    se[1] = sqrt(s2 / sxx);
    se[0] = sqrt(s2 * (1.0 / sw + xm * xm / sxx));
    *rms = sqrt(rss / sw);
}

static void test_fit_error_estimates(void **state)
{
    (void)state;
    enum { N = 7 };
    const double x[N] = {-1.0, -0.6, -0.1, 0.3, 0.5, 0.9, 1.4};
    const double noise[N] = {0.013, -0.021, 0.008, 0.017, -0.011, -0.004, 0.019};
    const double w[N] = {1.0, 4.0, 0.5, 2.0, 3.0, 1.5, 0.25};
    double y[N];
    for (int i = 0; i < N; i++)
        y[i] = 0.3 - 0.07 * x[i] + noise[i];
    for (int weighted = 0; weighted < 2; weighted++) {
        double coef[2], se[2], rms;
        line_fit(N, x, y, weighted ? w : NULL, coef, se, &rms);
        pk_fit_opts o = pk_fit_opts_default();
        o.n_shells = 1;
        pk_fit_result res;
        pk_err err;
        if (pk_fit_couplings(N, x, y, weighted ? w : NULL, &o, &res, NULL, NULL, NULL, &err) !=
            PK_OK)
            fail_msg("pk_fit_couplings: %s", err.msg);
        /* both are sums of 7 terms of O(1) and a 2x2 solve of condition ~10: ~1e-15 relative;
           1e-11 leaves a wide margin, while the degrees of freedom (7 vs 5) move se by 18 % and
           the weights move the RMS by tens of percent */
        for (int j = 0; j < 2; j++) {
            assert_close(res.coef[j], coef[j], 1e-11, 1e-14);
            assert_close(res.stderr_[j], se[j], 1e-11, 0);
        }
        assert_close(res.rms_residual, rms, 1e-11, 0);
    }
}

/* -- kinetic Monte Carlo on a three-state network -- */

/* Vineyard's rate written out (unit masses): (1/2 pi) exp((ln P_a - ln P_s)/2 - barrier/T). */
static double vineyard(double lp_min, double lp_saddle, double barrier, double T)
{
    return exp(0.5 * (lp_min - lp_saddle) - barrier / T) / (2.0 * M_PI);
}

/* Minimum 0 joined to 1 by a low saddle and to 2 by one higher by T ln 10 (minimum 3 joined to
 * nothing), written into a catalog of the (2,2) array's four minima (their states are not read).
 * From 0 the walk goes to 1 (and back) k01/k02 = 10 times per exit to 2 on average; the mean
 * first-passage time 0 -> 2 solves tau0 = (1 + k01 tau1) / (k01 + k02), tau1 = 1/k10 + tau0:
 * tau0 = (1 + k01/k10) / k02. Picking the next minimum against the cumulative rates the wrong
 * way swaps the odds and gives (1 + k02/k10) / k01, a hundred times shorter. */
static void test_kmc_three_states(void **state)
{
    (void)state;
    char cat[128], args[400], out[4096];
    snprintf(cat, sizeof cat, "%s/kmc.h5", dir);
    snprintf(args, sizeof args,
             "enumerate --array 2,2 --gamma 60 --method lbfgs --threads 1 --quiet "
             "--max-impurities 3 --catalog %s",
             cat);
    if (tu_run_cli(args, out, sizeof out) != 0)
        fail_msg("pucker %s: %s", args, out);
    const double T = 0.005, E[4] = {0.0, 0.004, 0.008, 0.006}, lp[4] = {2.0, 1.0, 3.0, 2.5};
    const double lps = 1.5, es01 = 0.02, es02 = 0.02 + T * log(10.0);
    pk_err err = {0, ""};
    pk_network *n = pk_network_open(cat, 8, 16, &err);
    if (!n)
        fail_msg("pk_network_open: %s", err.msg);
    assert_int_equal(pk_network_n_minima(n), 4);
    for (size_t j = 0; j < 4; j++) {
        pk_minimum_rec mr = {lp[j], E[j], 1, 1};
        assert_int_equal(pk_network_set_minimum(n, j, &mr, &err), PK_OK);
    }
    const size_t pa[2] = {0, 0}, pb[2] = {1, 2};
    const double pes[2] = {es01, es02};
    for (int k = 0; k < 2; k++)
        for (int side = 0; side < 2; side++) { /* each saddle found from both of its minima */
            size_t f = side ? pb[k] : pa[k], o = side ? pa[k] : pb[k];
            pk_saddle_rec r;
            memset(&r, 0, sizeof r);
            r.minimum_from = (int64_t)f;
            r.n_equivalent = 1;
            r.energy = pes[k];
            r.ln_prod_positive = lps;
            r.index = r.index_exact = 1;
            r.min_a = (int64_t)f;
            r.min_b = (int64_t)o;
            r.energy_a = E[f];
            r.energy_b = E[o];
            r.barrier_a = pes[k] - E[f];
            r.barrier_b = pes[k] - E[o];
            r.ln_prod_a = lp[f];
            r.ln_prod_b = lp[o];
            r.index_exact_a = r.index_exact_b = 1;
            snprintf(r.method, sizeof r.method, "synthetic");
            if (pk_network_append(n, &r, NULL, &err) != PK_OK)
                fail_msg("pk_network_append: %s", err.msg);
        }
    pk_network_close(n);
    n = pk_network_open_read(cat, &err);
    if (!n)
        fail_msg("pk_network_open_read: %s", err.msg);
    double k01 = vineyard(lp[0], lps, es01 - E[0], T), k10 = vineyard(lp[1], lps, es01 - E[1], T);
    double k02 = vineyard(lp[0], lps, es02 - E[0], T);
    double want = (1.0 + k01 / k10) / k02;
    double tau, mean, se;
    assert_int_equal(pk_kinetics_mfpt(n, T, 0, 2, &tau, &err), PK_OK);
    /* a dense solve of a 3x3 system of rates within a factor 30: ~1e-15 relative */
    assert_close(tau, want, 1e-10, 0);
    assert_int_equal(pk_kinetics_kmc(n, T, 0, 2, 20000, 100000, 5, &mean, &se, &err), PK_OK);
    /* a fixed seed, so deterministic; 4 standard errors fail a correct sampler with probability
       6e-5; the relative standard error of 2e4 near-exponential times is ~0.7 % */
    if (!(fabs(mean - want) <= 4.0 * se) || !(se < 0.02 * want))
        fail_msg("KMC 0 -> 2: %.8g +- %.3g, exact %.8g", mean, se, want);
    pk_network_close(n);
}

/* -- the explorer's summary -- */

/* The (2,2) array at gamma = 200 (far above its buckling threshold) on the 4-impurity cell: the
 * flat start "0000" has no height to grow from (z -> -z symmetry: dE/dz = 0 at z = 0), so both
 * relaxers stop on the flat state, a stationary point the Hessian must refuse as a minimum;
 * "++++" buckles to a minimum. The summary's counts must match the records: two converged runs
 * not minima, and the flipped runs those whose final pattern differs from the initial one. */
static void test_explore_counts_not_minimum(void **state)
{
    (void)state;
    pk_explore_opts o = pk_explore_opts_default();
    o.lattice = PK_LATTICE_TRI;
    o.array_n = o.array_m = 2;
    o.params.eps = 0.1;
    o.params.k = 1.0;
    o.params.kappa_tilde =
        pk_kappa_tilde_for_gamma(PK_LATTICE_TRI, 0.1, 1.0, 200.0, PK_OMEGA0_LINEAR);
    pk_work_item items[2];
    memset(items, 0, sizeof items);
    const char *keys[2] = {"0000", "++++"};
    for (int i = 0; i < 2; i++) {
        items[i].cell = pk_cell_hex(4);
        snprintf(items[i].key, sizeof items[i].key, "%s", keys[i]);
    }
    pk_catalog_params cp = pk_explore_catalog_params(&o, "test", "", PK_OMEGA0_LINEAR);
    char path[128];
    snprintf(path, sizeof path, "%s/explore.h5", dir);
    pk_err err;
    pk_catalog *c = pk_catalog_open(path, &cp, PK_CATALOG_CREATE, NULL, &err);
    if (!c)
        fail_msg("pk_catalog_open: %s", err.msg);
    pk_explore_stats st;
    if (pk_explore_run(&o, items, 2, c, &st, &err) != PK_OK)
        fail_msg("pk_explore_run: %s", err.msg);
    assert_int_equal(st.n_runs, 4);
    assert_int_equal(st.n_failed, 0);
    size_t not_min = 0, flipped = 0, flat_not_min = 0;
    for (size_t r = 0; r < pk_catalog_n_records(c); r++) {
        pk_catalog_entry e;
        assert_int_equal(pk_catalog_get_record(c, r, &e, &err), PK_OK);
        assert_int_equal(e.status, PK_REC_OK);
        not_min += e.is_minimum == 0;
        flipped += strcmp(e.final_pattern, e.initial_pattern) != 0;
        flat_not_min += strcmp(e.initial_pattern, "0000") == 0 && e.is_minimum == 0;
    }
    assert_int_equal(flat_not_min, 2);
    assert_int_equal(st.n_not_minimum, not_min);
    assert_int_equal(st.n_flipped, flipped);
    assert_int_equal(pk_catalog_close(c, &err), PK_OK);
}

/* -- the height structure factor's normalisation -- */

/* Heights lifted off z = 0 (0.5 a0 plus up to 0.1 a0 of noise): the structure factor is of
 * f = z - mean z, so its Parseval sum is sum_i (z_i - mean z)^2, computed here; keeping the mean
 * would add N mean^2 (~100 times more here). */
static void test_structure_mean_removed(void **state)
{
    (void)state;
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(4),
                           (pk_impurities){PK_IMP_ARRAY, 2, 2, 0, NULL}, 0.1, 1.0, 0.1);
    size_t nn = pk_model_n_nodes(m);
    double *x = malloc(pk_model_n_dof(m) * sizeof *x);
    assert_non_null(x);
    pk_model_reference_state(m, x);
    uint64_t seed = 77;
    double mean = 0.0, ss = 0.0;
    for (size_t i = 0; i < nn; i++) {
        x[3 * i + 2] = 0.5 + 0.1 * tu_rand(&seed);
        mean += x[3 * i + 2] / (double)nn;
    }
    for (size_t i = 0; i < nn; i++)
        ss += (x[3 * i + 2] - mean) * (x[3 * i + 2] - mean);
    pk_structure_opts o = pk_structure_opts_default();
    pk_err err;
    pk_structure *st = pk_structure_create(m, x, &o, &err);
    if (!st)
        fail_msg("pk_structure_create: %s", err.msg);
    pk_structure_summary sm = pk_structure_summarize(st);
    /* sums of ~50 terms of 1e-2: round-off ~1e-16 */
    assert_close(sm.sum_sq, ss, 1e-12, 0);
    pk_structure_destroy(st);
    /* the flat reference state: every impurity at height 0, within flat_height, so spin 0 */
    pk_model_reference_state(m, x);
    st = pk_structure_create(m, x, &o, &err);
    if (!st)
        fail_msg("pk_structure_create: %s", err.msg);
    for (size_t q = 0; q < pk_model_n_impurities(m); q++)
        assert_int_equal(pk_structure_spins(st)[q], 0);
    pk_structure_destroy(st);
    free(x);
    pk_model_destroy(m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_plbfgs_quadratic_two_steps),
        cmocka_unit_test(test_search_zero_temperature_downhill),
        cmocka_unit_test(test_dgraph_saddle_below_either_end),
        cmocka_unit_test(test_dgraph_levels_and_order),
        cmocka_unit_test(test_model_refuses_bad_rigidity),
        cmocka_unit_test(test_fit_error_estimates),
        cmocka_unit_test(test_structure_mean_removed),
        cmocka_unit_test_setup_teardown(test_catalog_refuses_other_physics, setup, teardown),
        cmocka_unit_test_setup_teardown(test_kmc_three_states, setup, teardown),
        cmocka_unit_test_setup_teardown(test_explore_counts_not_minimum, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
