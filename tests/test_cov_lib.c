/* Library paths no other test reached (make mutate's last survivors, make coverage's uncovered
 * branches), each checked against a value derived here: an end point that is not stationary
 * handed to the saddle search and to NEB must be refused before any search; a start the explorer
 * is known to change (one impurity lifted, the others flat, far above threshold) must be counted
 * as flipped; the search's key map against a list searched by brute force, and the shapes of its
 * proposals (docs/ground-state.md) against their definitions. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "explorer/search_internal.h"
#include "landscape/connect_set_internal.h"
#include "pucker/pucker.h"
#include "testutil.h"

static char dir[256];

static int setup(void **state)
{
    (void)state;
    return tu_tmpdir_create(dir, sizeof dir, "covlib");
}

static int teardown(void **state)
{
    (void)state;
    return tu_tmpdir_remove(dir);
}

/* -- end points that are not stationary -- */

/* kt of test_landscape.c's R = 6 single impurity (its up and down minima, a proved saddle) */
#define KT_R6 0.015169399110511

/* The relaxed up state (max |grad| 1e-11) with the impurity's height raised by dz: the gradient
 * there is of order k dz, far above the searches' default endpoint_tol 1e-6, while the Hessian
 * (a smooth function of x) is still that of the minimum, positive definite. Only the gradient
 * check can refuse it. */
static void test_endpoint_not_stationary(void **state)
{
    (void)state;
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(6),
                           (pk_impurities){PK_IMP_SINGLE, 0, 0, 0, NULL}, 0.1, 1.0, KT_R6);
    static const signed char up = 1;
    double e_up, e_down;
    double *x_up = tu_relaxed(m, &up, 0.1, 0, 1e-11, &e_up);
    double *x_down = tu_relaxed(m, &up, -0.1, 0, 1e-11, &e_down);
    size_t nd = pk_model_n_dof(m), q = pk_model_impurity_node(m, 0);
    double *x_off = malloc(nd * sizeof *x_off);
    assert_non_null(x_off);
    memcpy(x_off, x_up, nd * sizeof *x_off);
    x_off[3 * q + 2] += 1e-3;

    /* the test data first: the gradient at x_off is far above the tolerance, and its Hessian is
     * still positive definite (a proved minimum but for the gradient) */
    pk_err err = {0, ""};
    pk_evaluator *ev = pk_evaluator_create(m, &err);
    assert_non_null(ev);
    double *g = malloc(nd * sizeof *g);
    assert_non_null(g);
    pk_energy_eval(ev, x_off, g, NULL);
    double gmax = 0.0;
    for (size_t i = 0; i < nd; i++)
        gmax = fmax(gmax, fabs(g[i]));
    assert_true(gmax > 1e-4); /* 100 times the default endpoint_tol 1e-6 */
    pk_hessian *h = pk_hessian_create(m, &err);
    assert_non_null(h);
    pk_hessian_opts ho = pk_hessian_opts_default();
    pk_hessian_result hr;
    assert_int_equal(pk_hessian_check(h, x_off, &ho, &hr, NULL, NULL, &err), PK_OK);
    assert_true(hr.is_minimum);
    pk_hessian_destroy(h);
    pk_evaluator_destroy(ev);
    free(g);

    /* the saddle search refuses the start */
    pk_saddle_opts so = pk_saddle_opts_default();
    pk_saddle *s = pk_saddle_create(m, &so, &err);
    assert_non_null(s);
    size_t flip = 0;
    pk_saddle_result sr;
    err = (pk_err){0, ""};
    assert_int_equal(pk_saddle_run(s, x_off, &flip, 1, &sr, &err), PK_EINVAL);
    assert_int_equal(err.code, PK_EINVAL);
    assert_non_null(strstr(err.msg, "the start"));
    assert_non_null(strstr(err.msg, "not a stationary point"));
    pk_saddle_destroy(s);

    /* NEB refuses either end */
    pk_neb_opts no = pk_neb_opts_default();
    pk_neb *b = pk_neb_create(m, &no, &err);
    assert_non_null(b);
    pk_neb_result nr;
    err = (pk_err){0, ""};
    assert_int_equal(pk_neb_run(b, x_off, x_down, &nr, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "endpoint 'from'"));
    assert_non_null(strstr(err.msg, "not a stationary point"));
    err = (pk_err){0, ""};
    assert_int_equal(pk_neb_run(b, x_down, x_off, &nr, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "endpoint 'to'"));
    assert_non_null(strstr(err.msg, "not a stationary point"));
    pk_neb_destroy(b);

    free(x_off);
    free(x_up);
    free(x_down);
    pk_model_destroy(m);
}

/* -- a start the explorer changes -- */

/* The (2,2) array on its 4-impurity cell at gamma = 60, over four times its threshold: from
 * "+000" (one impurity lifted by dz, three flat) the three flat impurities do not stay flat, as
 * the lifted one tilts their faces (dE/dz != 0 there), so the final pattern has no '0' and cannot
 * have the canonical key of "+000". Both methods' records must be counted as flipped. */
static void test_explore_start_flips(void **state)
{
    (void)state;
    pk_explore_opts o = pk_explore_opts_default();
    o.lattice = PK_LATTICE_TRI;
    o.array_n = o.array_m = 2;
    o.params.eps = 0.1;
    o.params.k = 1.0;
    o.params.kappa_tilde =
        pk_kappa_tilde_for_gamma(PK_LATTICE_TRI, 0.1, 1.0, 60.0, PK_OMEGA0_LINEAR);
    pk_work_item it;
    memset(&it, 0, sizeof it);
    it.cell = pk_cell_hex(4);
    snprintf(it.key, sizeof it.key, "+000");
    pk_catalog_params cp = pk_explore_catalog_params(&o, "test", "", PK_OMEGA0_LINEAR);
    char path[300];
    snprintf(path, sizeof path, "%s/flip.h5", dir);
    pk_err err = {0, ""};
    pk_catalog *c = pk_catalog_open(path, &cp, PK_CATALOG_CREATE, NULL, &err);
    if (!c)
        fail_msg("pk_catalog_open: %s", err.msg);
    pk_explore_stats st;
    if (pk_explore_run(&o, &it, 1, c, &st, &err) != PK_OK)
        fail_msg("pk_explore_run: %s", err.msg);
    assert_int_equal(st.n_runs, 2);
    assert_int_equal(st.n_failed, 0);
    assert_int_equal(pk_catalog_n_records(c), 2);
    for (size_t r = 0; r < 2; r++) {
        pk_catalog_entry e;
        assert_int_equal(pk_catalog_get_record(c, r, &e, &err), PK_OK);
        assert_int_equal(e.status, PK_REC_OK);
        assert_string_equal(e.initial_pattern, "+000");
        if (strchr(e.final_pattern, '0'))
            fail_msg("record %zu: final pattern %s still has a flat impurity", r, e.final_pattern);
    }
    assert_int_equal(st.n_flipped, 2);
    assert_int_equal(pk_catalog_close(c, &err), PK_OK);
}

/* -- the thresholds' input checks and the bracket search's ends -- */

/* Each bad option of the linear and the pattern threshold, the probe, the 1/R fit and the R scan
 * gives PK_EINVAL with a message that names it. */
static void test_threshold_bad_input(void **state)
{
    (void)state;
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(4),
                           (pk_impurities){PK_IMP_ARRAY, 2, 2, 0, NULL}, 0.1, 1.0, 0.05);
    pk_err err = {0, ""};
    pk_threshold_result tr;
    struct {
        const char *word;
        double rtol, guess, polish;
        size_t fixed;
    } lin[] = {
        {"tolerance", 0.0, 10, 0, 0},          {"tolerance", 1.0, 10, 0, 0},
        {"tolerance", NAN, 10, 0, 0},          {"gamma guess", 1e-6, 0.0, 0, 0},
        {"gamma guess", 1e-6, INFINITY, 0, 0}, {"polish", 1e-6, 10, -1.0, 0},
        {"polish", 1e-6, 10, NAN, 0},          {"fixed node", 1e-6, 10, 0, 48},
    };
    for (size_t i = 0; i < sizeof lin / sizeof lin[0]; i++) {
        pk_threshold_opts o = pk_threshold_opts_default();
        o.rtol = lin[i].rtol;
        o.gamma_guess = lin[i].guess;
        o.polish_tol = lin[i].polish;
        o.fixed_node = lin[i].fixed;
        err = (pk_err){0, ""};
        assert_int_equal(pk_threshold_linear(m, &o, &tr, NULL, NULL, NULL, &err), PK_EINVAL);
        if (!strstr(err.msg, lin[i].word))
            fail_msg("linear case %zu: '%s' does not name %s", i, err.msg, lin[i].word);
    }
    signed char sp[4] = {1, -1, 1, -1};
    pk_pattern_threshold_result pr;
    for (int i = 0; i < 8; i++) {
        pk_pattern_threshold_opts o = pk_pattern_threshold_opts_default();
        const char *word = "";
        switch (i) {
        case 0:
            o.rms_floor = 0.0, word = "RMS height floor";
            break;
        case 1:
            o.rtol = 1.0, word = "tolerance";
            break;
        case 2:
            o.dz = 0.0, word = "displacement";
            break;
        case 3:
            o.dz = NAN, word = "displacement";
            break;
        case 4:
            o.gamma_start = -1.0, word = "gamma start";
            break;
        case 5:
            o.gamma_start = 5.0, o.gamma_max = 5.0, word = "gamma max";
            break;
        case 6:
            o.relax.flat = 1, word = "flat";
            break;
        default:
            o.rms_floor = INFINITY, word = "RMS height floor";
            break;
        }
        err = (pk_err){0, ""};
        assert_int_equal(pk_threshold_pattern(m, sp, &o, &pr, &err), PK_EINVAL);
        if (!strstr(err.msg, word))
            fail_msg("pattern case %d: '%s' does not name %s", i, err.msg, word);
    }
    pk_pattern_threshold_opts po = pk_pattern_threshold_opts_default();
    double x[1], rms;
    int keeps;
    const double bad_g[3] = {0.0, -1.0, NAN};
    for (int i = 0; i < 3; i++) {
        err = (pk_err){0, ""};
        assert_int_equal(pk_threshold_pattern_probe(m, sp, bad_g[i], &po, x, &rms, &keeps, &err),
                         PK_EINVAL);
        assert_non_null(strstr(err.msg, "gamma"));
    }
    pk_inverse_R_fit fit;
    const double R2[2] = {8.0, 8.0}, y2[2] = {14.0, 14.5}, Rbad[2] = {0.0, 8.0},
                 ybad[2] = {14.0, NAN};
    assert_int_equal(pk_threshold_fit_inverse_R(R2, y2, 1, &fit, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "at least 2 points"));
    assert_int_equal(pk_threshold_fit_inverse_R(R2, y2, 2, &fit, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "two different R"));
    assert_int_equal(pk_threshold_fit_inverse_R(Rbad, y2, 2, &fit, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "point 0"));
    assert_int_equal(pk_threshold_fit_inverse_R(R2, ybad, 2, &fit, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "point 1"));
    /* exact data y = 13.3 + 2.5 / R: the line itself, residuals and errors zero (round-off of
     * a few operations on numbers of size 10) */
    const double R3[3] = {5.0, 10.0, 20.0},
                 y3[3] = {13.3 + 2.5 / 5, 13.3 + 2.5 / 10, 13.3 + 2.5 / 20};
    assert_int_equal(pk_threshold_fit_inverse_R(R3, y3, 3, &fit, &err), PK_OK);
    assert_close(fit.gamma_inf, 13.3, 0, 1e-12);
    assert_close(fit.slope, 2.5, 0, 1e-12);
    assert_close(fit.rms_residual, 0, 0, 1e-12);
    assert_close(fit.gamma_inf_err, 0, 0, 1e-12);
    const long Rs[2] = {4, 0};
    pk_threshold_opts to = pk_threshold_opts_default();
    pk_threshold_result trs[2];
    pk_params pp = pk_model_params(m);
    assert_int_equal(pk_threshold_scan_R(PK_LATTICE_TRI, &pp, Rs, 2, &to, trs, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "radius"));
    pk_model_destroy(m);
}

/* The pattern threshold's bracket search at both ends, against the linear threshold gamma_l of
 * the flat state: a bracket [1, 2] far below gamma_l never keeps the pattern (the flat state is
 * a stable minimum there), so the search gives up at gamma_max with found = 0; a start at
 * 10 gamma_l already keeps it, which the search refuses. */
static void test_pattern_threshold_bracket_ends(void **state)
{
    (void)state;
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(4),
                           (pk_impurities){PK_IMP_ARRAY, 2, 2, 0, NULL}, 0.1, 1.0, 0.05);
    pk_err err = {0, ""};
    pk_threshold_opts to = pk_threshold_opts_default();
    pk_threshold_result tr;
    assert_int_equal(pk_threshold_linear(m, &to, &tr, NULL, NULL, NULL, &err), PK_OK);
    assert_true(tr.has_threshold);
    assert_true(tr.gamma_c > 4.0); /* the test data: [1, 2] lies well below it */
    signed char sp[4] = {1, -1, 1, -1};
    pk_pattern_threshold_opts o = pk_pattern_threshold_opts_default();
    o.gamma_start = 1.0;
    o.gamma_max = 2.0;
    pk_pattern_threshold_result pr;
    assert_int_equal(pk_threshold_pattern(m, sp, &o, &pr, &err), PK_OK);
    assert_false(pr.found);
    assert_true(isinf(pr.gamma_c));
    assert_close(pr.gamma_lo, 2.0, 0, 0);
    /* 1, 1.25, 1.5625, 1.953125 and 2: the 25 % steps capped at gamma_max */
    assert_int_equal(pr.n_relaxations, 5);
    assert_close(pr.gamma_linear, tr.gamma_c, 1e-12, 0);
    o.gamma_start = 10.0 * tr.gamma_c;
    o.gamma_max = 20.0 * tr.gamma_c;
    err = (pk_err){0, ""};
    assert_int_equal(pk_threshold_pattern(m, sp, &o, &pr, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "already buckled"));
    pk_model_destroy(m);
}

/* -- Newton's options and scans of eps and kappa_tilde -- */

/* Each bad Newton option is refused naming it. */
static void test_newton_bad_options(void **state)
{
    (void)state;
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(4),
                           (pk_impurities){PK_IMP_ARRAY, 2, 2, 0, NULL}, 0.1, 1.0, 0.05);
    pk_err err = {0, ""};
    for (int i = 0; i < 7; i++) {
        pk_newton_opts o = pk_newton_opts_default();
        const char *word = "";
        switch (i) {
        case 0:
            o.max_iter = -1, word = "iteration cap";
            break;
        case 1:
            o.max_step = 0.0, word = "step limit";
            break;
        case 2:
            o.armijo = 0.0, word = "Armijo";
            break;
        case 3:
            o.armijo = 0.5, word = "Armijo";
            break;
        case 4:
            o.max_halvings = 0, word = "halvings";
            break;
        case 5:
            o.shift0 = 0.0, word = "shift";
            break;
        default:
            o.fixed_node = pk_model_n_nodes(m), word = "fixed node";
            break;
        }
        err = (pk_err){0, ""};
        assert_int_equal(pk_newton_opts_check(&o, m, &err), PK_EINVAL);
        if (!strstr(err.msg, word))
            fail_msg("newton case %d: '%s' does not name %s", i, err.msg, word);
    }
    pk_model_destroy(m);
}

/* Scans of eps and of kappa_tilde on the single impurity at R = 4: each point carries the other
 * parameters of the base model; at eps = 0 the relaxed sheet is the flat reference state with
 * zero energy; the minimum energy min_x [S(x) + kt B(x)] cannot fall as kt grows (B >= 0). Bad
 * scans are refused naming the problem. */
static void test_scan_eps_and_kappa(void **state)
{
    (void)state;
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(4),
                           (pk_impurities){PK_IMP_SINGLE, 0, 0, 0, NULL}, 0.1, 1.0, 0.01);
    pk_err err = {0, ""};
    const signed char up = 1;
    const double eps_v[2] = {0.0, 0.05}, kt_v[3] = {0.002, 0.01, 0.05};
    pk_scan_opts o = pk_scan_opts_default();
    o.spins = &up;
    o.param = PK_SCAN_EPS;
    o.values = eps_v;
    o.n_values = 2;
    pk_scan_result r;
    if (pk_scan(m, &o, &r, &err) != PK_OK)
        fail_msg("pk_scan eps: %s", err.msg);
    assert_int_equal(r.n_points, 2);
    for (size_t i = 0; i < 2; i++) {
        assert_int_equal(r.points[i].status, PK_OK);
        assert_true(r.points[i].eps == eps_v[i]);
        assert_true(r.points[i].k == 1.0 && r.points[i].kappa_tilde == 0.01);
    }
    /* the energy at eps = 0: zero to the relaxation's gradient tolerance squared (~1e-18) */
    assert_close(r.points[0].relax.energy, 0.0, 0, 1e-12);
    assert_true(r.points[1].relax.energy > 0.0);
    pk_scan_result_free(&r);
    o.param = PK_SCAN_KAPPA_TILDE;
    o.values = kt_v;
    o.n_values = 3;
    if (pk_scan(m, &o, &r, &err) != PK_OK)
        fail_msg("pk_scan kappa_tilde: %s", err.msg);
    assert_int_equal(r.n_points, 3);
    for (size_t i = 0; i < 3; i++) {
        assert_int_equal(r.points[i].status, PK_OK);
        assert_true(r.points[i].kappa_tilde == kt_v[i] && r.points[i].eps == 0.1);
        /* a relaxed minimum's energy is within ~1e-12 of the optimum (gradient 1e-9 squared
         * over the softest stiffness): the bound is far below the differences, ~1e-4 */
        if (i > 0)
            assert_true(r.points[i].relax.energy >= r.points[i - 1].relax.energy - 1e-10);
    }
    pk_scan_result_free(&r);
    /* bad scans */
    pk_scan_opts b = o;
    b.n_values = 0;
    assert_int_equal(pk_scan(m, &b, &r, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "at least one parameter value"));
    b = o;
    b.spins = NULL;
    assert_int_equal(pk_scan(m, &b, &r, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "initial spin pattern"));
    b = o;
    b.n_threads = 0;
    assert_int_equal(pk_scan(m, &b, &r, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "thread count"));
    const double bad_eps[1] = {-1.0};
    b = o;
    b.param = PK_SCAN_EPS;
    b.values = bad_eps;
    b.n_values = 1;
    assert_int_equal(pk_scan(m, &b, &r, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "out of range"));
    pk_model_destroy(m);
}

/* -- connect's move lists and its matching rule (connect_set_internal.h) -- */

/* The moves of every minimum of catalog/tri_2_2_g23_cand.h5 (the (2,2) array's candidates,
 * cells of 1 to 4 impurities), checked against the definitions of connect.h: a single flips one
 * impurity, a pair two, a row more than two (shorter orbits are singles and pairs, also when
 * pairs are not asked for) along one direction; no two moves of one kind flip the pattern into
 * the same canonical key (pk_pattern_key), and their n_equiv add up to the flip sets of that
 * kind (every impurity for singles). On a cell whose pattern is uniform (all up) every single
 * flip is equivalent by translation: one single move, n_equiv = N. */
static void check_moves(const cnx_min *c, unsigned mask)
{
    size_t n = c->n_imp, cap = pk_pattern_key_cap(n), n_single_equiv = 0, n_up = 0;
    char *keys = calloc(c->n_moves + 1, cap);
    signed char *sp = malloc(n + 1);
    assert_true(keys && sp);
    pk_err err = {0, ""};
    for (size_t q = 0; q < n; q++)
        n_up += c->spins[q] == 1;
    for (size_t k = 0; k < c->n_moves; k++) {
        const cnx_move *mv = &c->moves[k];
        pk_move_kind kind;
        int64_t a, b;
        assert_int_equal(pk_move_decode(mv->code, &kind, &a, &b, &err), PK_OK);
        assert_true(mask & (1u << kind));
        if (kind == PK_MOVE_SINGLE) {
            assert_int_equal(mv->n_flips, 1);
            n_single_equiv += mv->n_equiv;
        } else if (kind == PK_MOVE_PAIR)
            assert_int_equal(mv->n_flips, 2);
        else if (mv->n_flips <= 2)
            fail_msg("a row move of %zu impurities on a cell of %zu", mv->n_flips, n);
        memcpy(sp, c->spins, n);
        for (size_t t = 0; t < mv->n_flips; t++)
            sp[mv->flips[t]] = (signed char)-sp[mv->flips[t]];
        assert_int_equal(pk_pattern_key(c->m, sp, keys + k * cap, cap, &err), PK_OK);
        for (size_t j = 0; j < k; j++) {
            pk_move_kind kj;
            int64_t aj, bj;
            pk_move_decode(c->moves[j].code, &kj, &aj, &bj, &err);
            if (kj == kind && strcmp(keys + j * cap, keys + k * cap) == 0)
                fail_msg("moves %zu and %zu flip into the same state %s", j, k, keys + k * cap);
        }
    }
    if (mask & PK_MOVES_SINGLE)
        assert_int_equal(n_single_equiv, n); /* no flat impurities in these minima */
    if ((mask & PK_MOVES_SINGLE) && n_up == n) {
        size_t n_single = 0;
        for (size_t k = 0; k < c->n_moves; k++)
            n_single += c->moves[k].n_flips == 1;
        assert_int_equal(n_single, 1);
    }
    free(keys);
    free(sp);
}

/* The pair moves of minimum c stand for every nearest-neighbour pair of its cell: their n_equiv
 * add up to the distinct sets {i, j}, j = i + d, over the superlattice's nearest-neighbour
 * vectors d, found here from the metric (|u b1 + v b2|^2 = u^2 + uv + v^2 on the triangular
 * superlattice, u^2 + v^2 on the square one, equal to 1). */
static void check_pair_count(const cnx_min *c)
{
    pk_superlattice sl;
    pk_hnf h;
    pk_err err = {0, ""};
    assert_int_equal(pk_superlattice_of_model(c->m, &sl, &h, &err), PK_OK);
    size_t n = c->n_imp, n_sets = 0;
    unsigned char *seen = calloc(n * n + 1, 1);
    assert_non_null(seen);
    for (size_t i = 0; i < n; i++)
        for (long du = -1; du <= 1; du++)
            for (long dv = -1; dv <= 1; dv++) {
                long len2 = du * du + dv * dv + (sl.kind == PK_LATTICE_TRI ? du * dv : 0);
                if (len2 != 1)
                    continue;
                long u = (long)i / h.r, v = (long)i % h.r;
                size_t j = pk_hnf_index(h, u + du, v + dv);
                if (j == i)
                    continue;
                size_t a = i < j ? i : j, b = i < j ? j : i;
                n_sets += !seen[a * n + b];
                seen[a * n + b] = 1;
            }
    size_t sum = 0;
    for (size_t k = 0; k < c->n_moves; k++)
        sum += c->moves[k].n_flips == 2 ? c->moves[k].n_equiv : 0;
    if (sum != n_sets)
        fail_msg("a cell of %zu impurities (HNF %ld,%ld,%ld): pair moves stand for %zu pairs, "
                 "want %zu",
                 n, h.p, h.q, h.r, sum, n_sets);
    free(seen);
}

static void test_connect_moves(void **state)
{
    (void)state;
    const unsigned masks[3] = {PK_MOVES_SINGLE | PK_MOVES_ROW,
                               PK_MOVES_SINGLE | PK_MOVES_PAIR | PK_MOVES_ROW, PK_MOVES_PAIR};
    size_t n_rows = 0, n_uniform = 0;
    for (int t = 0; t < 3; t++) {
        cnx_set cs;
        memset(&cs, 0, sizeof cs);
        pk_err err = {0, ""};
        if (cnx_set_load("catalog/tri_2_2_g23_cand.h5", masks[t], 0, &cs, &err) != PK_OK)
            fail_msg("cnx_set_load: %s", err.msg);
        assert_true(cs.n_min >= 4);
        for (size_t j = 0; j < cs.n_min; j++) {
            check_moves(&cs.mins[j], masks[t]);
            if (masks[t] & PK_MOVES_PAIR)
                check_pair_count(&cs.mins[j]);
            for (size_t k = 0; k < cs.mins[j].n_moves; k++)
                n_rows += cs.mins[j].moves[k].n_flips > 2;
            size_t up = 0;
            for (size_t q = 0; q < cs.mins[j].n_imp; q++)
                up += cs.mins[j].spins[q] == 1;
            n_uniform += t == 0 && up == cs.mins[j].n_imp;
        }
        cnx_set_free(&cs);
    }
    assert_true(n_rows > 0);    /* the test data: some cell has a row of 3 or more */
    assert_true(n_uniform > 0); /* and a uniform minimum */
}

/* cnx_match: a side is a catalog minimum when its energy per impurity, |magnetisation| and
 * flat fraction agree. Minimum j's own energy and signs match j (or a minimum equal to it in all
 * three); the same energy with every sign made + (|m| = 1 instead of j's) matches no minimum of
 * that |m| and energy. */
static void test_connect_match(void **state)
{
    (void)state;
    cnx_set cs;
    memset(&cs, 0, sizeof cs);
    pk_err err = {0, ""};
    if (cnx_set_load("catalog/tri_2_2_g23_cand.h5", PK_MOVES_SINGLE, 0, &cs, &err) != PK_OK)
        fail_msg("cnx_set_load: %s", err.msg);
    size_t n_tested = 0;
    for (size_t j = 0; j < cs.n_min; j++) {
        const cnx_min *c = &cs.mins[j];
        double e = c->e_per_imp * (double)c->n_imp;
        long k = cnx_match(&cs, 0, 0, e, c->n_imp, c->spins);
        assert_true(k >= 0);
        assert_close(cs.mins[k].e_per_imp, c->e_per_imp, 1e-6, 1e-9); /* dedup tolerances */
        assert_close(cs.mins[k].mag, c->mag, 0, 1e-12);
        if (c->mag == 1.0)
            continue;
        signed char up[64];
        assert_true(c->n_imp <= sizeof up);
        memset(up, 1, c->n_imp);
        long ku = cnx_match(&cs, 0, 0, e, c->n_imp, up);
        if (ku >= 0 && !(cs.mins[ku].mag == 1.0))
            fail_msg("an all-up side at minimum %zu's energy matched minimum %ld (|m| %g)", j, ku,
                     cs.mins[ku].mag);
        n_tested++;
    }
    assert_true(n_tested > 0);
    assert_int_equal(cnx_match(&cs, 3, 1, 0.0, 0, NULL),
                     3); /* the start is decided by the search */
    cnx_set_free(&cs);
}

/* -- the search's internals (search_internal.h) -- */

/* 1000 keys through the map's growth (64, 128, ... slots): each key gives its own value back, a
 * second put of a key keeps the first value, and keys never put are missing. The expected
 * values are the list the test keeps. */
static void test_search_map(void **state)
{
    (void)state;
    srch_map m = {NULL, NULL, 0, 0};
    enum { N = 1000 };
    char k[32];
    assert_true(srch_map_get(&m, "absent") == (size_t)-1);
    for (size_t i = 0; i < N; i++) {
        snprintf(k, sizeof k, "%zu:%zu", i % 7, i);
        assert_int_equal(srch_map_put(&m, k, 3 * i + 1), PK_OK);
    }
    assert_int_equal(m.n, N);
    for (size_t i = 0; i < N; i++) {
        snprintf(k, sizeof k, "%zu:%zu", i % 7, i);
        assert_int_equal(srch_map_put(&m, k, 5), PK_OK); /* present: kept */
        if (srch_map_get(&m, k) != 3 * i + 1)
            fail_msg("key %s: value %zu, want %zu", k, srch_map_get(&m, k), 3 * i + 1);
        snprintf(k, sizeof k, "%zu:%zu", i % 7 + 7, i);
        assert_true(srch_map_get(&m, k) == (size_t)-1);
    }
    assert_int_equal(m.n, N);
    srch_map_free(&m);
}

/* The proposals of a search without a model on a 16-impurity cell of the triangular (2,2) array
 * (4 x 4 in superlattice coordinates: the 6 neighbours of a site are distinct), each compared
 * with the current state it was made from: a single flip changes one site; a block changes a site
 * and its 6 nearest neighbours (+-b1, +-b2, +-(b2 - b1)); a row changes a segment q, q + d, ...,
 * q + (L - 1) d of 2 .. (row length) sites along one of the three directions. */
static int in_set(const unsigned char *set, size_t i)
{
    return set[i] != 0;
}

static void test_search_proposal_shapes(void **state)
{
    (void)state;
    pk_search_opts o = pk_search_opts_default();
    o.lattice = PK_LATTICE_TRI;
    o.array_n = o.array_m = 2;
    o.params = (pk_params){0.1, 1.0, 0.05};
    o.cell = pk_cell_hex(8);
    o.use_model = 0;
    o.seed = 5;
    pk_err err = {0, ""};
    pk_search *s = pk_search_create(&o, NULL, &err);
    if (!s)
        fail_msg("pk_search_create: %s", err.msg);
    size_t n = s->n;
    assert_int_equal(n, 16);
    assert_int_equal(s->h.p * s->h.r, 16);
    const long dirs[3][2] = {{1, 0}, {0, 1}, {-1, 1}};
    signed char sp[16];
    unsigned char d[16];
    size_t seen[P_N_KINDS] = {0};
    for (int t = 0; t < 600; t++) {
        int kind = srch_propose(s, sp);
        assert_true(kind == P_SINGLE || kind == P_ROW || kind == P_BLOCK);
        seen[kind]++;
        size_t nd = 0;
        for (size_t i = 0; i < n; i++) {
            assert_true(sp[i] == s->cur[i] || sp[i] == -s->cur[i]);
            d[i] = sp[i] != s->cur[i];
            nd += d[i];
        }
        if (kind == P_SINGLE) {
            assert_int_equal(nd, 1);
            continue;
        }
        /* the site q and direction(s) that explain the set */
        int ok = 0;
        for (size_t q = 0; q < n && !ok; q++) {
            if (!in_set(d, q))
                continue;
            long u = (long)q / s->h.r, v = (long)q % s->h.r;
            if (kind == P_BLOCK) {
                size_t cnt = 1;
                int all = 1;
                for (int k = 0; k < 3; k++)
                    for (int sg = -1; sg <= 1; sg += 2) {
                        size_t j = pk_hnf_index(s->h, u + sg * dirs[k][0], v + sg * dirs[k][1]);
                        all &= in_set(d, j);
                        cnt++;
                    }
                ok = all && cnt == nd && nd == 7;
            } else {
                for (int k = 0; k < 3 && !ok; k++) {
                    /* the segment of nd sites from q along dirs[k] must be the set */
                    unsigned char seg[16] = {0};
                    size_t len = 0;
                    long uu = u, vv = v;
                    for (size_t c = 0; c < nd; c++) {
                        size_t j = pk_hnf_index(s->h, uu, vv);
                        len += !seg[j];
                        seg[j] = 1;
                        uu += dirs[k][0], vv += dirs[k][1];
                    }
                    ok = nd >= 2 && len == nd && memcmp(seg, d, n) == 0;
                }
            }
        }
        if (!ok)
            fail_msg("proposal %d (kind %d) changes %zu sites that are not a %s", t, kind, nd,
                     kind == P_BLOCK ? "site and its 6 neighbours" : "row segment of >= 2 sites");
    }
    /* the mix without a model (search_model.c): 40 % single, 35 % row, 25 % block, so 240, 210
     * and 150 of 600 expected, binomial standard deviations 12, 12 and 11; the bounds are over
     * 5 of them below (the seed is fixed, so the counts are too) */
    assert_true(seen[P_SINGLE] > 150 && seen[P_ROW] > 120 && seen[P_BLOCK] > 80);
    pk_search_destroy(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_endpoint_not_stationary),
        cmocka_unit_test(test_explore_start_flips),
        cmocka_unit_test(test_threshold_bad_input),
        cmocka_unit_test(test_pattern_threshold_bracket_ends),
        cmocka_unit_test(test_newton_bad_options),
        cmocka_unit_test(test_scan_eps_and_kappa),
        cmocka_unit_test(test_connect_moves),
        cmocka_unit_test(test_connect_match),
        cmocka_unit_test(test_search_map),
        cmocka_unit_test(test_search_proposal_shapes),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
