/* Spin patterns (spins.h): parsing and printing, the named candidate states of ISING-STATES.md
 * (their rules, period cells and shell correlations, recomputed here; that they are the J1-J3
 * ground states, rechecked against the enumeration), laying them on model cells, and the
 * up/down/flat classification of relaxed heights. */
#include "testutil.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pucker/spins.h"
#include "pucker/supercell.h"

static const pk_impurities SINGLE = {PK_IMP_SINGLE, 0, 0, 0, NULL};

static pk_impurities array(long n, long m)
{
    pk_impurities imp = {PK_IMP_ARRAY, n, m, 0, NULL};
    return imp;
}

/* -- the tables of ISING-STATES.md, written out again -- */

typedef struct {
    const char *name;
    double c[3];
    size_t n_sites; /* of the period cell */
    long k;         /* smallest k x k supercell that fits */
} state_row;

static const state_row TRI_ROWS[] = {
    {"ferro", {1, 1, 1}, 1, 1},
    {"striped", {-1.0 / 3, -1.0 / 3, 1}, 2, 2},
    {"uud", {-1.0 / 3, 1, -1.0 / 3}, 3, 3},
    {"double-striped", {1.0 / 3, -1.0 / 3, -1.0 / 3}, 4, 4},
    {"zigzag", {-1.0 / 3, 1.0 / 3, -1.0 / 3}, 4, 4},
    {"rhombic", {0, -1.0 / 3, -1.0 / 3}, 8, 8},
    {"double-zigzag", {1.0 / 3, 0, -1.0 / 3}, 8, 8},
};

static const state_row SQ_ROWS[] = {
    {"ferro", {1, 1, 1}, 1, 1},    {"checkerboard", {-1, 1, 1}, 2, 2},
    {"striped", {0, -1, 1}, 2, 2}, {"double-striped", {0.5, 0, 0}, 4, 4},
    {"mixed", {-0.5, 0, 0}, 4, 4}, {"diagonal-double-striped", {0, 0, -1}, 4, 4},
};

static const state_row *rows(pk_lattice_kind kind, size_t *n)
{
    *n = kind == PK_LATTICE_TRI ? 7 : 6;
    return kind == PK_LATTICE_TRI ? TRI_ROWS : SQ_ROWS;
}

/* Every named state: name, size of its period cell, the k of the domains it fits, its (c1, c2,
 * c3) both in the library's table and recomputed from its spin rule; the period really is one. */
static void test_state_tables(void **state)
{
    (void)state;
    for (int kind = 0; kind < 2; kind++) {
        size_t nr;
        const state_row *want = rows((pk_lattice_kind)kind, &nr);
        assert_int_equal(pk_spins_n_states((pk_lattice_kind)kind), nr);
        assert_null(pk_spins_state((pk_lattice_kind)kind, nr));
        for (size_t i = 0; i < nr; i++) {
            const pk_spin_state *st = pk_spins_state((pk_lattice_kind)kind, i);
            assert_string_equal(st->name, want[i].name);
            assert_ptr_equal(pk_spins_state_find((pk_lattice_kind)kind, want[i].name), st);
            signed char s[64];
            pk_hnf h = pk_spins_state_period(st, s);
            assert_int_equal((size_t)(h.p * h.r), want[i].n_sites);
            assert_int_equal(pk_spins_state_min_k(st), want[i].k);
            double c[3];
            assert_int_equal(pk_pattern_shell_corr((pk_lattice_kind)kind, h, s, 3, c, NULL), PK_OK);
            for (int k = 0; k < 3; k++) {
                assert_close(c[k], want[i].c[k], 0, 1e-14);
                assert_close(st->corr[k], want[i].c[k], 0, 1e-14);
            }
            /* the rule is periodic under both period vectors, on a patch of the plane */
            const long *p = st->period;
            for (long u = -6; u <= 6; u++)
                for (long v = -6; v <= 6; v++) {
                    signed char s0 = pk_spins_state_spin(st, u, v);
                    assert_int_equal(pk_spins_state_spin(st, u + p[0], v + p[1]), s0);
                    assert_int_equal(pk_spins_state_spin(st, u + p[2], v + p[3]), s0);
                }
            /* and the cell is minimal: the canonical form keeps all its sites */
            pk_superlattice sl;
            pk_superlattice_init((pk_lattice_kind)kind, kind ? 0 : 2, 2, &sl, NULL);
            pk_hnf per;
            assert_int_equal(pk_pattern_canonical(&sl, h, s, &per, NULL, NULL, 0, NULL), PK_OK);
            assert_int_equal(per.p * per.r, h.p * h.r);
        }
        assert_null(pk_spins_state_find((pk_lattice_kind)kind, "nonesuch"));
    }
    assert_null(pk_spins_state_find(PK_LATTICE_TRI, "checkerboard"));
    assert_null(pk_spins_state_find(PK_LATTICE_SQUARE, "zigzag"));
}

/* The named states are the ground states of the J1-J3 Ising model on the superlattice: over
 * 20000 coupling directions (fixed seed), the lowest e = J . c among all patterns with up to 16
 * sites per cell always has the (c1, c2, c3) of a named state, and every named state is lowest
 * for some direction. (The 2x2-block checkerboard of the square lattice shares the diagonal
 * double stripe's correlations.) */
static void test_states_are_ground_states(void **state)
{
    (void)state;
    for (int kind = 0; kind < 2; kind++) {
        pk_superlattice sl;
        pk_superlattice_init((pk_lattice_kind)kind, kind ? 0 : 2, 2, &sl, NULL);
        pk_enum *e = pk_enum_create(&sl, 16, NULL);
        assert_non_null(e);
        /* distinct correlation vectors */
        size_t np = pk_enum_n_patterns(e), nv = 0;
        double(*cv)[3] = malloc(np * sizeof *cv);
        assert_non_null(cv);
        for (size_t i = 0; i < np; i++) {
            const pk_pattern *p = pk_enum_pattern(e, i);
            double c[3];
            pk_pattern_shell_corr(sl.kind, p->hnf, p->spins, 3, c, NULL);
            size_t j = 0;
            while (j < nv && !(fabs(cv[j][0] - c[0]) < 1e-9 && fabs(cv[j][1] - c[1]) < 1e-9 &&
                               fabs(cv[j][2] - c[2]) < 1e-9))
                j++;
            if (j == nv)
                memcpy(cv[nv++], c, sizeof c);
        }
        size_t nr;
        const state_row *want = rows((pk_lattice_kind)kind, &nr);
        int found[8] = {0};
        uint64_t seed = 2024;
        for (int d = 0; d < 20000; d++) {
            double J[3], nn;
            do {
                nn = 0;
                for (int k = 0; k < 3; k++) {
                    J[k] = tu_rand(&seed);
                    nn += J[k] * J[k];
                }
            } while (nn > 1.0 || nn < 1e-6);
            size_t best = 0;
            double be = INFINITY;
            for (size_t j = 0; j < nv; j++) {
                double en = J[0] * cv[j][0] + J[1] * cv[j][1] + J[2] * cv[j][2];
                if (en < be) {
                    be = en;
                    best = j;
                }
            }
            size_t r = 0;
            while (r < nr && !(fabs(cv[best][0] - want[r].c[0]) < 1e-9 &&
                               fabs(cv[best][1] - want[r].c[1]) < 1e-9 &&
                               fabs(cv[best][2] - want[r].c[2]) < 1e-9))
                r++;
            if (r == nr)
                fail_msg("%s: J = (%g, %g, %g): ground state has c = (%g, %g, %g), not a named "
                         "state",
                         pk_lattice_name((pk_lattice_kind)kind), J[0], J[1], J[2], cv[best][0],
                         cv[best][1], cv[best][2]);
            found[r] = 1;
        }
        for (size_t r = 0; r < nr; r++)
            if (!found[r])
                fail_msg("%s: %s is never the ground state", pk_lattice_name((pk_lattice_kind)kind),
                         want[r].name);
        free(cv);
        pk_enum_destroy(e);
    }
}

/* Laying the states on model cells: each fits its own period cell (in the identity orientation,
 * with one period of impurities) and every k x k domain with k a multiple of its k; the
 * correlations on the model equal the table; where it does not fit, the message names the
 * domains that would. */
static void test_state_fill(void **state)
{
    (void)state;
    const struct {
        pk_lattice_kind kind;
        long n, m;
    } arrays[] = {{PK_LATTICE_TRI, 4, 4},
                  {PK_LATTICE_TRI, 2, 2},
                  {PK_LATTICE_TRI, 2, 1},
                  {PK_LATTICE_SQUARE, 0, 2},
                  {PK_LATTICE_SQUARE, 0, 4}};
    for (size_t a = 0; a < sizeof arrays / sizeof arrays[0]; a++) {
        pk_lattice_kind kind = arrays[a].kind;
        pk_superlattice sl;
        pk_superlattice_init(kind, arrays[a].n, arrays[a].m, &sl, NULL);
        size_t nr;
        const state_row *want = rows(kind, &nr);
        for (size_t i = 0; i < nr; i++) {
            const pk_spin_state *st = pk_spins_state(kind, i);
            pk_err err;
            /* its own cell */
            pk_cell own;
            assert_int_equal(pk_spins_state_cell(st, sl.n, sl.m, &own, &err), PK_OK);
            assert_true(pk_cell_det(&own) > 0);
            pk_model *m = tu_model(kind, own, array(sl.n, sl.m), 0.1, 1, 1);
            assert_int_equal(pk_model_n_impurities(m), want[i].n_sites);
            signed char s[64 * 64];
            size_t op = 99;
            assert_int_equal(pk_spins_state_fill(m, st, s, &op, &err), PK_OK);
            double c[3];
            assert_int_equal(pk_spins_shell_corr(m, s, 3, c, &err), PK_OK);
            for (int k = 0; k < 3; k++)
                assert_close(c[k], want[i].c[k], 0, 1e-14);
            pk_model_destroy(m);
            /* k x k supercells k*b1, k*b2 for k = 1..8 */
            for (long k = 1; k <= 8; k++) {
                pk_cell ck = {k * sl.b[0], k * sl.b[1], k * sl.b[2], k * sl.b[3]};
                m = tu_model(kind, ck, array(sl.n, sl.m), 0.1, 1, 1);
                int rc = pk_spins_state_fill(m, st, s, &op, &err);
                if (k % want[i].k == 0) {
                    assert_int_equal(rc, PK_OK);
                    assert_int_equal(op, 0); /* the identity fits a k x k cell */
                    assert_int_equal(pk_spins_shell_corr(m, s, 3, c, &err), PK_OK);
                    for (int j = 0; j < 3; j++)
                        assert_close(c[j], want[i].c[j], 0, 1e-14);
                    /* the pattern is the rule itself at each impurity's coordinates */
                    long nu, nv, b[4];
                    assert_true(pk_model_array_shape(m, b, &nu, &nv));
                    for (long q = 0; q < nu * nv; q++)
                        assert_int_equal(s[q], pk_spins_state_spin(st, q / nv, q % nv));
                } else {
                    assert_int_equal(rc, PK_EINVAL);
                    char hint[64];
                    snprintf(hint, sizeof hint, "k divisible by %ld", want[i].k);
                    assert_non_null(strstr(err.msg, hint));
                    assert_non_null(strstr(err.msg, st->name));
                    assert_non_null(strstr(err.msg, "--cell"));
                }
                pk_model_destroy(m);
            }
        }
    }
}

/* The message of the issue: zigzag on a hexagonal domain that is not a multiple of 4 spacings. */
static void test_state_no_fit_message(void **state)
{
    (void)state;
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(12), array(4, 4), 0.1, 1, 1);
    signed char s[16];
    pk_err err;
    assert_int_equal(pk_spins_parse(m, "zigzag", s, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "hexagonal domain of R = k*n, e.g. --hex 16 with --array 4,4"));
    assert_non_null(strstr(err.msg, "--cell 8,8,-12,12"));
    pk_model_destroy(m);
    m = tu_model(PK_LATTICE_SQUARE, pk_cell_square(2), array(0, 2), 0.1, 1, 1);
    assert_int_equal(pk_spins_parse(m, "mixed", s, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "--square 4 with --array 0,2"));
    assert_int_equal(pk_spins_parse(m, "checkerboard", s, &err), PK_OK);
    assert_int_equal(s[0] * s[1], -1);
    pk_model_destroy(m);
    /* a turned state fits where only its turned period lattice contains the cell: the cell
     * (2, 0), (0, 1) is not inside the stripes' period lattice {v even}, but inside the stripes
     * turned by 60 degrees, {u even} */
    pk_superlattice sl;
    pk_superlattice_init(PK_LATTICE_TRI, 2, 2, &sl, NULL);
    pk_hnf h = {2, 0, 1};
    pk_cell c = pk_superlattice_cell_of_hnf(&sl, h);
    m = tu_model(PK_LATTICE_TRI, c, array(2, 2), 0.1, 1, 1);
    size_t op;
    assert_int_equal(
        pk_spins_state_fill(m, pk_spins_state_find(PK_LATTICE_TRI, "striped"), s, &op, &err),
        PK_OK);
    assert_true(op > 0);
    assert_int_equal(s[0] * s[1], -1);
    pk_model_destroy(m);
    /* explicit sites have no superlattice */
    long sites[2] = {0, 0};
    pk_impurities list = {PK_IMP_SITES, 0, 0, 1, sites};
    m = tu_model(PK_LATTICE_TRI, pk_cell_hex(4), list, 0.1, 1, 1);
    assert_int_equal(pk_spins_parse(m, "zigzag", s, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "--array"));
    assert_int_equal(pk_spins_parse(m, "ferro", s, &err), PK_OK); /* all up needs no lattice */
    pk_model_destroy(m);
}

/* Parsing: the old forms keep working, names and keys are accepted, errors name the problem. */
static void test_parse(void **state)
{
    (void)state;
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(8), array(2, 2), 0.1, 1, 1);
    assert_int_equal(pk_model_n_impurities(m), 16);
    signed char s[16];
    char out[17];
    pk_err err;
    const struct {
        const char *in, *want;
    } ok[] = {
        {"up", "++++++++++++++++"},
        {"ferro", "++++++++++++++++"},
        {"down", "----------------"},
        {"flat", "0000000000000000"},
        {"+-0++-0++-0++-0+", "+-0++-0++-0++-0+"},
        {"striped", "+-+-+-+-+-+-+-+-"},
        {"zigzag", "++----++++----++"},
        {"double-striped", "++--++--++--++--"},
        {"2:1,0,2:+-", "+-+-+-+-+-+-+-+-"},
        {"4:1,1,4:++--", NULL}, /* the zigzag key: some orientation of zigzag */
    };
    for (size_t i = 0; i < sizeof ok / sizeof ok[0]; i++) {
        if (pk_spins_parse(m, ok[i].in, s, &err) != PK_OK)
            fail_msg("'%s': %s", ok[i].in, err.msg);
        pk_spins_format(s, 16, out);
        if (ok[i].want)
            assert_string_equal(out, ok[i].want);
    }
    /* a key laid on a supercell gives back the same key */
    char key[128];
    assert_int_equal(pk_spins_parse(m, "4:1,1,4:++--", s, &err), PK_OK);
    assert_int_equal(pk_pattern_key(m, s, key, sizeof key, &err), PK_OK);
    assert_string_equal(key, "4:1,1,4:++--");
    assert_int_equal(pk_spins_parse(m, "zigzag", s, &err), PK_OK);
    assert_int_equal(pk_pattern_key(m, s, key, sizeof key, &err), PK_OK);
    assert_string_equal(key, "4:1,1,4:++--");
    /* errors */
    const struct {
        const char *in, *msg;
    } bad[] = {
        {"", "empty"},
        {"+-+", "3 signs but the cell holds 16"},
        {"+-x+", "character 3 is 'x'"},
        {"zigzga", "zigzag"}, /* the list of names */
        {"rhombic", "k divisible by 8"},
        {"3:1,1,3:++-", "does not fit"},
        {"3:1,1,3:++", "signs for 3 sites"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        err.msg[0] = '\0';
        if (pk_spins_parse(m, bad[i].in, s, &err) != PK_EINVAL)
            fail_msg("'%s' was accepted", bad[i].in);
        if (!strstr(err.msg, bad[i].msg))
            fail_msg("'%s': message '%s' lacks '%s'", bad[i].in, err.msg, bad[i].msg);
    }
    pk_model_destroy(m);
}

/* pk_spins_apply puts the signs on the impurity nodes and nothing else. */
static void test_apply(void **state)
{
    (void)state;
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(4), array(2, 2), 0.1, 1, 1);
    size_t n = pk_model_n_dof(m), ni = pk_model_n_impurities(m);
    double *x = malloc(n * sizeof *x);
    signed char s[4] = {1, -1, 0, 1};
    assert_int_equal(ni, 4);
    pk_model_reference_state(m, x);
    pk_spins_apply(m, s, 0.25, x);
    double sum = 0;
    for (size_t i = 0; i < pk_model_n_nodes(m); i++)
        sum += fabs(x[3 * i + 2]);
    assert_close(sum, 0.75, 0, 1e-15);
    for (size_t q = 0; q < ni; q++)
        assert_close(x[3 * pk_model_impurity_node(m, q) + 2], 0.25 * s[q], 0, 1e-15);
    free(x);
    pk_model_destroy(m);
}

/* Shell correlations on models: SINGLE cells, the errors. */
static void test_shell_corr_models(void **state)
{
    (void)state;
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(4), SINGLE, 0.1, 1, 1);
    signed char s[1] = {-1};
    double c[4];
    pk_err err;
    assert_int_equal(pk_spins_shell_corr(m, s, 4, c, &err), PK_OK);
    for (int k = 0; k < 4; k++)
        assert_close(c[k], 1.0, 0, 0); /* every neighbour is an image of the impurity */
    s[0] = 0;
    assert_int_equal(pk_spins_shell_corr(m, s, 3, c, &err), PK_OK);
    assert_close(c[0], 0.0, 0, 0);
    assert_int_equal(pk_spins_shell_corr(m, s, 0, c, &err), PK_EINVAL);
    pk_model_destroy(m);
}

/* -- classification -- */

static void test_classify(void **state)
{
    (void)state;
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(8), array(2, 2), 0.1, 1, 1);
    size_t n = pk_model_n_impurities(m);
    signed char init[16], fin[16];
    unsigned char flipped[16];
    double h[16];
    pk_err err;
    char key[128];
    pk_classify_result res;
    pk_classify_opts o = pk_classify_opts_default();
    assert_close(o.rel_flat, 0.25, 0, 0);
    assert_close(o.abs_flat, 1e-3, 0, 0);
    /* zigzag initial; final heights: zigzag with impurity 5 reversed and impurity 6 near zero */
    assert_int_equal(pk_spins_parse(m, "zigzag", init, &err), PK_OK);
    for (size_t q = 0; q < n; q++)
        h[q] = 0.3 * init[q] + 0.01 * (double)q / (double)n;
    h[5] = -h[5];
    h[6] = 0.02; /* below 0.25 * rms (~0.3) */
    assert_int_equal(pk_spins_classify(m, h, init, &o, fin, flipped, key, sizeof key, &res, &err),
                     PK_OK);
    assert_int_equal(res.n_flipped, 2);
    assert_true(flipped[5] && flipped[6]);
    assert_int_equal(fin[5], -init[5]);
    assert_int_equal(fin[6], 0);
    assert_int_equal(res.n_flat, 1);
    assert_int_equal(res.n_up + res.n_down + res.n_flat, n);
    assert_true(res.has_key);
    assert_false(res.same_pattern);
    char want[128];
    assert_int_equal(pk_pattern_key(m, fin, want, sizeof want, &err), PK_OK);
    assert_string_equal(key, want);
    assert_close(res.threshold, 0.25 * res.rms, 1e-15, 0);
    /* a global flip flips every site but is the same state */
    for (size_t q = 0; q < n; q++)
        h[q] = -0.3 * init[q];
    assert_int_equal(pk_spins_classify(m, h, init, NULL, fin, flipped, key, sizeof key, &res, &err),
                     PK_OK);
    assert_int_equal(res.n_flipped, n);
    assert_true(res.same_pattern);
    assert_string_equal(key, "4:1,1,4:++--");
    /* a state that relaxed back to flat: the absolute floor decides */
    for (size_t q = 0; q < n; q++)
        h[q] = 1e-9 * init[q];
    assert_int_equal(pk_spins_classify(m, h, init, NULL, fin, NULL, key, sizeof key, &res, &err),
                     PK_OK);
    assert_int_equal(res.n_flat, n);
    assert_close(res.threshold, 1e-3, 0, 0);
    assert_string_equal(key, "1:1,0,1:0");
    /* errors */
    o.rel_flat = -1;
    assert_int_equal(pk_spins_classify(m, h, init, &o, fin, NULL, NULL, 0, &res, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "rel_flat"));
    h[2] = NAN;
    assert_int_equal(pk_spins_classify(m, h, init, NULL, fin, NULL, NULL, 0, &res, &err),
                     PK_EINVAL);
    assert_non_null(strstr(err.msg, "impurity 2"));
    h[2] = 0.1;
    assert_int_equal(pk_spins_classify(m, h, init, NULL, fin, NULL, key, 5, &res, &err), PK_EINVAL);
    pk_model_destroy(m);
    /* explicit sites: classification without a key */
    long sites[4] = {0, 0, 2, 1};
    pk_impurities list = {PK_IMP_SITES, 0, 0, 2, sites};
    m = tu_model(PK_LATTICE_TRI, pk_cell_hex(4), list, 0.1, 1, 1);
    double h2[2] = {0.2, -0.2};
    assert_int_equal(pk_spins_classify(m, h2, NULL, NULL, fin, NULL, key, sizeof key, &res, &err),
                     PK_OK);
    assert_false(res.has_key);
    assert_string_equal(key, "");
    assert_int_equal(fin[0], 1);
    assert_int_equal(fin[1], -1);
    pk_model_destroy(m);
}

/* Issue 17 item 4: just below gamma_c a FIRE relaxation to the default max |grad| < 1e-9 stops
 * on the flat state's soft mode with a residual height (4e-3 at gamma = 13.745 < gamma_c =
 * 13.747, R = 15, exact Omega0), above the 1e-3 floor, so the plain rule called it buckled. With
 * the residual bound of the proven minimum (pk_spins_resid_height) it is flat; above gamma_c the
 * buckled state keeps its sign. Heights, gradient and eigenvalue come from the library's own
 * relaxation, observation and Hessian test, as the explorer has them. */
static void test_classify_near_threshold(void **state)
{
    (void)state;
    const double eps = 0.1;
    pk_err err;
    pk_model *m0 = tu_model(PK_LATTICE_TRI, pk_cell_hex(15), SINGLE, eps, 1.0, 0.0);
    pk_threshold_opts to = pk_threshold_opts_default();
    to.omega0 = PK_OMEGA0_EXACT;
    pk_threshold_result tr;
    assert_int_equal(pk_threshold_linear(m0, &to, &tr, NULL, NULL, NULL, &err), PK_OK);
    pk_model_destroy(m0);
    /* the test data: one gamma 2e-4 relative below the linear-stability gamma_c, one above */
    const struct {
        double gamma;
        int want; /* final sign of the single impurity */
    } cases[] = {{13.745, 0}, {14.2, 1}};
    assert_true(cases[0].gamma < tr.gamma_lo && tr.gamma_hi < cases[1].gamma);
    for (size_t c = 0; c < 2; c++) {
        double kt =
            pk_kappa_tilde_for_gamma(PK_LATTICE_TRI, eps, 1.0, cases[c].gamma, PK_OMEGA0_EXACT);
        pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(15), SINGLE, eps, 1.0, kt);
        double *x = malloc(pk_model_n_dof(m) * sizeof *x);
        assert_non_null(x);
        signed char init[1] = {1}, fin[1];
        pk_model_reference_state(m, x);
        pk_spins_apply(m, init, 0.1, x);
        pk_relax_opts ro = pk_relax_opts_default(); /* FIRE, grad_tol 1e-9: the explorer's */
        pk_relax_result rr;
        assert_int_equal(pk_relax(m, x, &ro, &rr, &err), PK_OK);
        assert_true(rr.converged);
        pk_ws_cells *ws = pk_ws_cells_create(m, &err);
        assert_non_null(ws);
        pk_observables obs;
        double h[1];
        assert_int_equal(pk_observe(m, ws, x, &obs, h, NULL, NULL, &err), PK_OK);
        pk_hessian *hs = pk_hessian_create(m, &err);
        assert_non_null(hs);
        pk_hessian_opts ho = pk_hessian_opts_default();
        pk_hessian_result hr;
        assert_int_equal(pk_hessian_check(hs, x, &ho, &hr, NULL, NULL, &err), PK_OK);
        assert_true(hr.is_minimum);
        pk_classify_result res;
        pk_classify_opts co = pk_classify_opts_default();
        assert_int_equal(pk_spins_classify(m, h, init, &co, fin, NULL, NULL, 0, &res, &err), PK_OK);
        assert_int_equal(fin[0], 1); /* the plain rule: a sign in both cases */
        co.resid_height = pk_spins_resid_height(rr.max_grad, hr.eigen[0]);
        assert_int_equal(pk_spins_classify(m, h, init, &co, fin, NULL, NULL, 0, &res, &err), PK_OK);
        if (cases[c].want == 0)
            assert_true(fabs(h[0]) > 1e-3 && fabs(h[0]) < co.resid_height);
        else
            assert_true(fabs(h[0]) > 0.05 && co.resid_height < 1e-3 * fabs(h[0]));
        assert_int_equal(fin[0], cases[c].want);
        pk_hessian_destroy(hs);
        pk_ws_cells_destroy(ws);
        free(x);
        pk_model_destroy(m);
    }
    /* the bound itself: 2 max|g| / lambda, nothing for a saddle or bad input */
    assert_close(pk_spins_resid_height(1e-9, 2.5e-7), 8e-3, 1e-15, 0);
    assert_close(pk_spins_resid_height(1e-9, -1e-7), 0.0, 0, 0);
    assert_close(pk_spins_resid_height(1e-9, 0.0), 0.0, 0, 0);
    assert_close(pk_spins_resid_height(NAN, 1.0), 0.0, 0, 0);
    pk_classify_opts bad = pk_classify_opts_default();
    bad.resid_height = -1;
    signed char s0[1] = {1}, s1[1];
    double h0[1] = {0.1};
    pk_classify_result res;
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(4), SINGLE, eps, 1.0, 1.0);
    assert_int_equal(pk_spins_classify(m, h0, s0, &bad, s1, NULL, NULL, 0, &res, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "resid_height"));
    pk_model_destroy(m);
}

/* A real relaxation above threshold, started in the zigzag state, classified from pk_observe's
 * heights: every impurity buckles (none flat) and the state keeps its key. */
static void test_classify_relaxed(void **state)
{
    (void)state;
    double eps = 0.1,
           kt = pk_kappa_tilde_for_gamma(PK_LATTICE_TRI, eps, 1.0, 60.0, PK_OMEGA0_LINEAR);
    pk_model *m = tu_model(PK_LATTICE_TRI, (pk_cell){8, 8, -4, 20}, array(4, 4), eps, 1.0, kt);
    size_t n = pk_model_n_impurities(m);
    assert_int_equal(n, 4);
    signed char init[4], fin[4];
    pk_err err;
    assert_int_equal(pk_spins_parse(m, "zigzag", init, &err), PK_OK);
    double *x = malloc(pk_model_n_dof(m) * sizeof *x);
    pk_model_reference_state(m, x);
    pk_spins_apply(m, init, 0.1, x);
    pk_relax_opts ro = pk_relax_opts_default();
    ro.grad_tol = 1e-7; /* enough to fix the signs; the classification needs no more */
    pk_relax_result rr;
    assert_int_equal(pk_relax(m, x, &ro, &rr, &err), PK_OK);
    assert_true(rr.converged);
    pk_ws_cells *ws = pk_ws_cells_create(m, &err);
    assert_non_null(ws);
    pk_observables obs;
    double h[4];
    assert_int_equal(pk_observe(m, ws, x, &obs, h, NULL, NULL, &err), PK_OK);
    pk_classify_result res;
    char key[128];
    assert_int_equal(pk_spins_classify(m, h, init, NULL, fin, NULL, key, sizeof key, &res, &err),
                     PK_OK);
    assert_int_equal(res.n_flat, 0);
    assert_true(res.rms > 0.05);
    /* in its own cell zigzag is a minimum at this gamma (heights +-0.67): it stays zigzag */
    assert_string_equal(key, "4:1,1,4:++--");
    assert_true(res.same_pattern);
    assert_int_equal(res.n_flipped, 0);
    pk_ws_cells_destroy(ws);
    free(x);
    pk_model_destroy(m);
}

/* The counts table of `patterns --enumerate 4` on the square (0,2) superlattice, read by fields
 * (whitespace-separated numbers after the "N supercells ..." header). Expected values by
 * counting: sigma(N) supercells of index N (1, 3, 4, 7), sigma(N) * 2^N colourings; primitive
 * (no translation of the supercell fixes them) by Moebius inversion over the quotient's
 * subgroups: Z_N for N = 1..3 gives 2^N - 2 (2 for N = 1), index 4 has 6 supercells with Z_4
 * (16 - 4 = 12 each) and one with Z_2 x Z_2 (16 - 3*4 + 2*2 = 8): 80. Unique patterns: one per
 * supercell class for N = 2, 3 (translations and the flip make the primitive colourings of Z_2
 * and Z_3 one orbit; 2 classes each), and at least the three named N = 4 states (double-striped,
 * mixed, diagonal-double-striped) at N = 4; the cumulative column adds them up. */
static void check_enumeration_table(const char *out)
{
    const char *p = strstr(out, "N supercells");
    assert_non_null(p);
    const long sigma[5] = {0, 1, 3, 4, 7}, primitive[5] = {0, 2, 6, 24, 80};
    const long unique[4] = {0, 1, 2, 2};
    long cumulative = 0;
    for (long n = 1; n <= 4; n++) {
        p = strchr(p, '\n');
        assert_non_null(p);
        long v[7];
        if (sscanf(p + 1, "%ld %ld %ld %ld %ld %ld %ld", &v[0], &v[1], &v[2], &v[3], &v[4], &v[5],
                   &v[6]) != 7)
            fail_msg("row %ld of the counts table does not hold 7 numbers: %.80s", n, p + 1);
        p++;
        assert_int_equal(v[0], n);
        assert_int_equal(v[1], sigma[n]);
        /* inequivalent supercells: for N = 2 the checkerboard's and the two stripes' (one
         * class), for N = 3 the two along the axes and the two skew ones (sheared by one step) */
        if (n == 1)
            assert_int_equal(v[2], 1);
        else if (n < 4)
            assert_int_equal(v[2], 2);
        else
            assert_true(v[2] >= 2 && v[2] <= v[1]);
        assert_int_equal(v[3], sigma[n] << n);
        assert_int_equal(v[4], primitive[n]);
        if (n < 4)
            assert_int_equal(v[5], unique[n]);
        else
            assert_true(v[5] >= 3);
        cumulative += v[5];
        assert_int_equal(v[6], cumulative);
    }
}

/* The CLI: pucker patterns lists the states with their fit and correlations, --enumerate prints
 * the counts, bad input exits 2; relax accepts a state name or refuses it with the fitting
 * cells. */
static void test_cli(void **state)
{
    (void)state;
    static char out[1 << 16];
    assert_int_equal(tu_run_cli("patterns --array 4,4 --hex 16 --json", out, sizeof out), 0);
    assert_non_null(strstr(out, "\"group\":\"D6\""));
    assert_non_null(strstr(out, "\"name\":\"zigzag\",\"description\""));
    assert_non_null(strstr(out, "\"pattern\":\"++----++++----++\""));
    assert_non_null(strstr(out, "\"name\":\"rhombic\""));
    assert_non_null(strstr(out, "k divisible by 8"));
    assert_int_equal(tu_run_cli("patterns --lattice square --array 0,2 --square 4 --enumerate 4",
                                out, sizeof out),
                     0);
    assert_non_null(strstr(out, "point group D4"));
    check_enumeration_table(out);
    assert_int_equal(
        tu_run_cli("patterns --enumerate 3 --list --array 2,2 --hex 4", out, sizeof out), 0);
    assert_non_null(strstr(out, "3:1,1,3:++-"));
    assert_int_equal(tu_run_cli("patterns --list", out, sizeof out), 2);
    assert_non_null(strstr(out, "pucker patterns: error: --list needs --enumerate"));
    assert_int_equal(tu_run_cli("patterns --enumerate 0", out, sizeof out), 2);
    assert_int_equal(tu_run_cli("patterns --sites '0,0;2,1'", out, sizeof out), 2);
    assert_int_equal(tu_run_cli("patterns --help", out, sizeof out), 0);
    assert_non_null(strstr(out, "--enumerate M"));
    assert_int_equal(
        tu_run_cli("relax --array 4,4 --hex 12 --pattern zigzag --quiet", out, sizeof out), 2);
    assert_non_null(strstr(out, "--hex 16 with --array 4,4"));
    /* a named state in its own cell: the parse succeeds (one evaluation, so not converged) */
    assert_int_equal(tu_run_cli("relax --array 4,4 --cell 8,8,-12,12 --pattern zigzag "
                                "--max-evals 1 --quiet --json",
                                out, sizeof out),
                     1);
    assert_non_null(strstr(out, "\"pattern_initial\":\"++--\""));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_state_tables),
        cmocka_unit_test(test_states_are_ground_states),
        cmocka_unit_test(test_state_fill),
        cmocka_unit_test(test_state_no_fit_message),
        cmocka_unit_test(test_parse),
        cmocka_unit_test(test_apply),
        cmocka_unit_test(test_shell_corr_models),
        cmocka_unit_test(test_classify),
        cmocka_unit_test(test_classify_relaxed),
        cmocka_unit_test(test_classify_near_threshold),
        cmocka_unit_test(test_cli),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
