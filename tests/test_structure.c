/* Structure factor (paper Eq. (verify), Fig. ft): a pure cosine height field gives one pair of
 * peaks of weight A^2 N/4; relaxed striped, zigzag and checkerboard states carry intensity only on
 * the wavevectors their spin patterns allow (Eqs. (striped), (zigzagstruc)), and that set is the
 * one the Fourier theory lists, turned onto the array; bad input; the structure and profile
 * commands. */
#include "testutil.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "pucker/structure.h"

static const pk_impurities single = {PK_IMP_SINGLE, 0, 0, 0, NULL};

static pk_structure *make(const pk_model *m, const double *x, double q_max)
{
    pk_structure_opts o = pk_structure_opts_default();
    o.q_max = q_max;
    pk_err err;
    pk_structure *s = pk_structure_create(m, x, &o, &err);
    if (!s)
        fail_msg("pk_structure_create: %s", err.msg);
    return s;
}

static void test_cosine(void **state)
{
    (void)state;
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(6), single, 0.1, 1.0, 0.1);
    size_t n = pk_model_n_nodes(m);
    double *x = calloc(pk_model_n_dof(m), sizeof *x);
    assert_non_null(x);
    pk_model_reference_state(m, x);
    /* q0 = 2 B1 + B2 of the cell, phase offset 0.3: z = A cos(q0.r + 0.3) */
    double A1[2], A2[2];
    pk_mesh_cell_vectors(pk_model_mesh(m), A1, A2);
    double det = A1[0] * A2[1] - A1[1] * A2[0];
    double B1[2] = {2 * M_PI * A2[1] / det, -2 * M_PI * A2[0] / det};
    double B2[2] = {-2 * M_PI * A1[1] / det, 2 * M_PI * A1[0] / det};
    double q0[2] = {2 * B1[0] + B2[0], 2 * B1[1] + B2[1]}, amp = 0.7;
    for (size_t i = 0; i < n; i++) {
        double r[2];
        pk_mesh_node_position(pk_model_mesh(m), i, r);
        x[3 * i + 2] = amp * cos(q0[0] * r[0] + q0[1] * r[1] + 0.3);
    }
    pk_structure *s = make(m, x, 3.0);
    /* g0 of a single impurity in a hexagon of radius R: 4 pi/(3R) (fourier.h) */
    assert_close(pk_structure_g0(s), 4 * M_PI / 18.0, 1e-14, 0);
    const pk_structure_peak *p = pk_structure_peaks(s);
    size_t n_q = pk_structure_n_q(s), hits = 0;
    double rest = 0;
    for (size_t i = 0; i < n_q; i++) {
        if ((p[i].h == 2 && p[i].k == 1) || (p[i].h == -2 && p[i].k == -1)) {
            /* |sum A cos(q0.r + phi) e^{-i q0.r}| = A N/2, so I = A^2 N/4 */
            assert_close(p[i].intensity, amp * amp * (double)n / 4.0, 1e-11, 0);
            hits++;
        } else {
            rest += p[i].intensity;
        }
        if (i > 0)
            assert_true(p[i].q >= p[i - 1].q * (1 - 1e-9)); /* ordered by |q| */
    }
    assert_int_equal(hits, 2);
    /* other q of the cell are orthogonal to q0 on the lattice sum: rounding only */
    assert_true(rest < 1e-20);
    pk_structure_summary sum = pk_structure_summarize(s);
    assert_close(sum.sum_sq, amp * amp * (double)n / 2.0, 1e-12, 0);
    assert_close(sum.total, sum.sum_sq, 1e-11, 0); /* Parseval: all the weight is in +-q0 */

    /* at the reference state the relaxed positions are the lattice sites (s stays alive: p
     * points into it) */
    pk_structure_opts o = pk_structure_opts_default();
    o.q_max = 3.0;
    o.relaxed_positions = 1;
    pk_err err;
    pk_structure *s2 = pk_structure_create(m, x, &o, &err);
    assert_non_null(s2);
    for (size_t i = 0; i < pk_structure_n_q(s2); i++)
        assert_close(pk_structure_peaks(s2)[i].intensity, p[i].intensity, 1e-9, 1e-20);
    pk_structure_destroy(s2);
    pk_structure_destroy(s);
    free(x);
    pk_model_destroy(m);
}

/* Relax `pattern` on an array and check: no intensity off the allowed set, and the theory's
 * allowed set (fourier.h) for `theory` is the same set, while `other` shares no vector. */
static void check_state(pk_lattice_kind lat, pk_cell cell, long n, long mm, const char *pattern,
                        pk_fourier_pattern theory, pk_fourier_pattern other)
{
    pk_impurities imp = {PK_IMP_ARRAY, n, mm, 0, NULL};
    double gamma = 30.0; /* well above every threshold of these arrays (~17-20) */
    pk_model *m0 = tu_model(lat, cell, imp, 0.1, 1.0, 1.0);
    pk_params pp = pk_model_params(m0);
    pp.kappa_tilde = pk_kappa_tilde_for_gamma(lat, 0.1, 1.0, gamma, PK_OMEGA0_LINEAR);
    pk_err err;
    pk_model *m = pk_model_with_params(m0, &pp, &err);
    assert_non_null(m);
    size_t n_imp = pk_model_n_impurities(m);
    signed char *spins = calloc(n_imp, 1);
    double *x = calloc(pk_model_n_dof(m), sizeof *x);
    assert_true(spins && x);
    assert_int_equal(pk_spins_parse(m, pattern, spins, &err), PK_OK);
    pk_model_reference_state(m, x);
    pk_spins_apply(m, spins, 0.1, x);
    pk_relax_opts ro = pk_relax_opts_default();
    pk_relax_result rr;
    assert_int_equal(pk_relax(m, x, &ro, &rr, &err), PK_OK);
    assert_true(rr.converged);

    pk_structure *s = make(m, x, 4.0);
    /* the relaxed signs are the pattern's: it stayed in its state */
    assert_memory_equal(pk_structure_spins(s), spins, n_imp);
    pk_structure_summary sum = pk_structure_summarize(s);
    assert_true(sum.total > 0.0);
    /* extinct q: symmetry makes them vanish up to the rounding of the relaxation */
    assert_true(sum.total - sum.on_allowed < 1e-12 * sum.total);
    assert_true(pk_structure_peaks(s)[sum.i_max].allowed);

    size_t n_q = pk_structure_n_q(s);
    unsigned char *pred = calloc(n_q, 1);
    assert_non_null(pred);
    pk_structure_prediction pr;
    assert_int_equal(pk_structure_predict(s, theory, pred, &pr, &err), PK_OK);
    assert_true(pr.agrees);
    assert_true(pr.n_predicted > 10);
    for (size_t i = 0; i < n_q; i++)
        assert_int_equal(pred[i], pk_structure_peaks(s)[i].allowed);
    assert_int_equal(pk_structure_predict(s, other, NULL, &pr, &err), PK_OK);
    assert_false(pr.agrees);
    assert_int_equal(pr.n_common, 0);
    free(pred);
    pk_structure_destroy(s);
    free(x);
    free(spins);
    pk_model_destroy(m);
    pk_model_destroy(m0);
}

static void test_striped(void **state)
{
    (void)state;
    check_state(PK_LATTICE_TRI, pk_cell_hex(8), 4, 4, "striped", PK_PATTERN_STRIPED,
                PK_PATTERN_ZIGZAG);
}

static void test_zigzag(void **state)
{
    (void)state;
    check_state(PK_LATTICE_TRI, pk_cell_hex(16), 4, 4, "zigzag", PK_PATTERN_ZIGZAG,
                PK_PATTERN_STRIPED);
}

static void test_checkerboard(void **state)
{
    (void)state;
    check_state(PK_LATTICE_SQUARE, pk_cell_square(8), 0, 4, "checkerboard", PK_PATTERN_CHECKERBOARD,
                PK_PATTERN_STRIPED);
}

static void test_errors(void **state)
{
    (void)state;
    pk_err err;
    pk_structure_opts o = pk_structure_opts_default();
    o.q_max = 0.0;
    assert_int_equal(pk_structure_opts_check(&o, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "q_max"));
    o.q_max = NAN;
    assert_int_equal(pk_structure_opts_check(&o, &err), PK_EINVAL);
    o = pk_structure_opts_default();
    o.allowed_tol = -1.0;
    assert_int_equal(pk_structure_opts_check(&o, &err), PK_EINVAL);

    /* explicit sites have no superlattice: no theory to compare with */
    long sites[] = {0, 0, 3, 0};
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(6),
                           (pk_impurities){PK_IMP_SITES, 0, 0, 2, sites}, 0.1, 1.0, 0.1);
    double *x = calloc(pk_model_n_dof(m), sizeof *x);
    assert_non_null(x);
    pk_model_reference_state(m, x);
    assert_null(pk_structure_create(m, NULL, &o, &err));
    assert_int_equal(err.code, PK_EINVAL);
    pk_structure *s = make(m, x, 2.0);
    pk_structure_prediction pr;
    assert_int_equal(pk_structure_predict(s, PK_PATTERN_FERRO, NULL, &pr, &err), PK_EINVAL);
    pk_structure_destroy(s);
    free(x);
    pk_model_destroy(m);

    /* the checkerboard does not exist on the triangular host */
    m = tu_model(PK_LATTICE_TRI, pk_cell_hex(6), single, 0.1, 1.0, 0.1);
    x = calloc(pk_model_n_dof(m), sizeof *x);
    assert_non_null(x);
    pk_model_reference_state(m, x);
    s = make(m, x, 2.0);
    assert_int_equal(pk_structure_predict(s, PK_PATTERN_CHECKERBOARD, NULL, &pr, &err), PK_EINVAL);
    pk_structure_destroy(s);
    free(x);
    pk_model_destroy(m);
}

static void test_cli(void **state)
{
    (void)state;
    char path[] = "/tmp/pucker-structure-XXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    close(fd);
    char h5[64], args[256], out[16384];
    snprintf(h5, sizeof h5, "%s.h5", path);
    snprintf(args, sizeof args,
             "relax --hex 8 --array 4,4 --gamma 30 --pattern striped --quiet --save %s", h5);
    assert_int_equal(tu_run_cli(args, out, sizeof out), 0);
    snprintf(args, sizeof args, "structure %s --predict striped --q-max 1 --json --quiet", h5);
    assert_int_equal(tu_run_cli(args, out, sizeof out), 0);
    assert_non_null(strstr(out, "\"agrees\":true"));
    assert_non_null(strstr(out, "\"peaks\":["));
    snprintf(args, sizeof args, "structure %s --q-max 1 --min-rel 0.5 --quiet", h5);
    assert_int_equal(tu_run_cli(args, out, sizeof out), 0);
    /* the strongest pair of the striped state is at |q| = g0/2 (half an impurity reciprocal
     * vector: the doubled period); parsed by fields, every printed row has I >= I_max / 2 */
    size_t n_rows = tu_csv_rows(out);
    assert_true(n_rows >= 2);
    int n_max = 0;
    for (size_t r = 0; r < n_rows; r++) {
        double rel = tu_csv_num(out, r, "rel_intensity");
        assert_true(rel >= 0.5 && rel <= 1.0);
        if (rel == 1.0) {
            n_max++;
            /* q is printed with 10 significant digits */
            assert_close(tu_csv_num(out, r, "q"), 0.5, 1e-9, 0);
        }
    }
    assert_true(n_max >= 1);

    /* profile along a1 through impurity 0: 4 steps to the corner of a (4,4) array's cell */
    snprintf(args, sizeof args, "profile %s --quiet", h5);
    assert_int_equal(tu_run_cli(args, out, sizeof out), 0);
    assert_non_null(strstr(out, "step,distance,z,z_over_z0\n-4,-4,"));
    assert_non_null(strstr(out, "\n0,0,"));
    assert_non_null(strstr(out, ",1\n1,1,"));
    assert_non_null(strstr(out, "\n4,4,"));
    assert_null(strstr(out, "\n5,"));
    snprintf(args, sizeof args, "profile %s --dir 1,1 --quiet", h5);
    assert_int_equal(tu_run_cli(args, out, sizeof out), 0);
    assert_non_null(strstr(out, "\n2,3.464101615,")); /* half-way to the next impurity */
    assert_null(strstr(out, "\n3,"));

    struct {
        const char *args;
        int status;
        const char *msg;
    } bad[] = {
        {"profile --help", 0, "usage: pucker profile"},
        {"profile %s --dir 0,0", 2, "--dir"},
        {"profile %s --impurity 99", 2, "4 impurities"},
        {"profile /nonexistent.h5", 2, "nonexistent.h5"}, /* missing input: 2 */
        {"structure --help", 0, "usage: pucker structure"},
        {"structure", 2, "exactly one state file"},
        {"structure /nonexistent.h5", 2, "nonexistent.h5"}, /* missing input: 2 */
        {"structure %s --q-max 0", 2, "q_max"},
        {"structure %s --q-max x", 2, "--q-max"},
        {"structure %s --predict checkerboard", 2, "--predict"},
        {"structure %s --min-rel 2", 2, "--min-rel"},
        {"structure %s --bogus", 2, "unknown option"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        tu_subst(args, sizeof args, bad[i].args, h5);
        int st = tu_run_cli(args, out, sizeof out);
        if (st != bad[i].status || !strstr(out, bad[i].msg))
            fail_msg("'%s': status %d, output '%s'", args, st, out);
    }
    unlink(h5);
    unlink(path);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_cosine), cmocka_unit_test(test_striped),
        cmocka_unit_test(test_zigzag), cmocka_unit_test(test_checkerboard),
        cmocka_unit_test(test_errors), cmocka_unit_test(test_cli),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
