/* Tests of the saddle searches (landscape.h): the NEB force with the improved tangent against a
 * hand computation of Henkelman & Jonsson's formulas; the single impurity on the triangular host
 * just above threshold (R = 6, eps = 0.1, k = 1, kt = 0.015169399110511), where both the band
 * (up -> down) and the min-mode following (flip 0) must find the flat state, whose energy comes
 * independently from a relaxation in the plane; determinism over thread counts; bad input in the
 * library and through the CLI (exit 2, no file written); the --json output parsed by jansson. */
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "landscape/landscape_internal.h"
#include "pucker/landscape.h"
#include "testutil.h"

#define KT_R6 0.015169399110511
#define CLI_R6 "--hex 6 --eps 0.1 --k 1 --kappa-tilde 0.015169399110511"

/* -- the NEB force on a three-image band in two dimensions, by hand -- */

static void test_neb_force_by_hand(void **state)
{
    (void)state;
    double y0[2] = {0, 0}, y1[2] = {1, 1}, y2[2] = {2, 0};
    double g0[2] = {0, 0}, g1[2] = {0.3, -0.7}, g2[2] = {0, 0};
    const double *y[3] = {y0, y1, y2}, *g[3] = {g0, g1, g2};
    double f[2], t[2];
    /* image 1 a maximum (e = 0, 1, 0.5): dVmax = 1, dVmin = 0.5, V+ > V-, so
     * tau = tau+ * 1 + tau- * 0.5 = (1, -1) + (0.5, 0.5) = (1.5, -0.5), |tau| = sqrt(2.5) */
    double e_max[3] = {0.0, 1.0, 0.5};
    double tn = sqrt(2.5), tx = 1.5 / tn, ty = -0.5 / tn;
    double gt = 0.3 * tx - 0.7 * ty;
    /* equal spacings: the spring term vanishes; f = -g + (g.t) t */
    pk_neb_force(2, y, e_max, g, 1, 2.0, 0, f, t);
    assert_close(t[0], tx, 1e-15, 0.0); /* a few operations on O(1) numbers: round-off */
    assert_close(t[1], ty, 1e-15, 0.0);
    assert_close(f[0], -0.3 + gt * tx, 1e-14, 1e-15);
    assert_close(f[1], 0.7 + gt * ty, 1e-14, 1e-15);
    /* climbing: f = -g + 2 (g.t) t */
    pk_neb_force(2, y, e_max, g, 1, 2.0, 1, f, NULL);
    assert_close(f[0], -0.3 + 2.0 * gt * tx, 1e-14, 1e-15);
    assert_close(f[1], 0.7 + 2.0 * gt * ty, 1e-14, 1e-15);
    /* monotonic uphill (e = 0, 1, 2): tau = tau+ = (2, -2)/|.| with y2 = (3, -1); the spring
     * pulls along tau with k (|tau+| - |tau-|) = k (2 sqrt2 - sqrt2) = k sqrt2 */
    double y2b[2] = {3, -1}, e_up[3] = {0.0, 1.0, 2.0};
    const double *yb[3] = {y0, y1, y2b};
    pk_neb_force(2, yb, e_up, g, 1, 2.0, 0, f, t);
    double ux = 1.0 / sqrt(2.0), uy = -1.0 / sqrt(2.0), gu = 0.3 * ux - 0.7 * uy;
    assert_close(t[0], ux, 1e-15, 0.0);
    assert_close(t[1], uy, 1e-15, 0.0);
    assert_close(f[0], -0.3 + (gu + 2.0 * sqrt(2.0)) * ux, 1e-14, 1e-15);
    assert_close(f[1], 0.7 + (gu + 2.0 * sqrt(2.0)) * uy, 1e-14, 1e-15);
    /* monotonic downhill (e = 2, 1, 0): tau = tau- = (1, 1)/sqrt2 */
    double e_dn[3] = {2.0, 1.0, 0.0};
    pk_neb_force(2, yb, e_dn, g, 1, 0.0, 0, f, t);
    assert_close(t[0], 1.0 / sqrt(2.0), 1e-15, 0.0);
    assert_close(t[1], 1.0 / sqrt(2.0), 1e-15, 0.0);
}

/* A search's result is a proved index-1 saddle: status, exact count 1, issue 13's max |grad|. */
static void assert_proved_saddle(pk_landscape_status status, const pk_point_info *sp)
{
    assert_int_equal(status, PK_LANDSCAPE_SADDLE);
    assert_int_equal(sp->index, 1);
    assert_true(sp->index_exact);
    assert_true(sp->max_grad <= 1e-10); /* issue 13's convergence criterion */
}

/* pk_saddle_run of flip 0 from x (fix_cell as given, default options), which must end on a
 * proved index-1 saddle; the searcher is the caller's. */
static pk_saddle *proved_flip0(const pk_model *m, const double *x, int fix_cell,
                               pk_saddle_result *sr)
{
    pk_err err = {0, ""};
    pk_saddle_opts so = pk_saddle_opts_default();
    so.fix_cell = fix_cell;
    pk_saddle *s = pk_saddle_create(m, &so, &err);
    assert_non_null(s);
    size_t flip = 0;
    if (pk_saddle_run(s, x, &flip, 1, sr, &err) != PK_OK)
        fail_msg("saddle: %s", err.msg);
    assert_proved_saddle(sr->status, &sr->saddle);
    return s;
}

/* -- the single impurity at R = 6 -- */

/* The relaxed states (tu_relaxed): the single impurity up, grad_tol 1e-11: the energy error
 * ~ g^2 / lambda_min ~ 1e-22 / 1e-3 is far below the 1e-9 the tests compare energies to */
static const signed char up = 1;

static pk_model *model_r6(void)
{
    pk_impurities imp = {PK_IMP_SINGLE, 0, 0, 0, NULL};
    return tu_model(PK_LATTICE_TRI, pk_cell_hex(6), imp, 0.1, 1.0, KT_R6);
}

static void test_r6_path_and_saddle(void **state)
{
    (void)state;
    pk_model *m = model_r6();
    pk_err err = {0, ""};
    double e_up, e_down, e_flat;
    double *x_up = tu_relaxed(m, &up, 0.1, 0, 1e-11, &e_up);
    double *x_down = tu_relaxed(m, &up, -0.1, 0, 1e-11, &e_down);
    double *x_flat = tu_relaxed(m, &up, 0.0, 2, 1e-11, &e_flat);
    /* the test data first: up and down are mirror images, the flat state lies above them */
    assert_close(e_down, e_up, 1e-12, 0.0);
    assert_true(e_flat > e_up + 1e-3);

    pk_neb_opts no = pk_neb_opts_default();
    pk_neb *b = pk_neb_create(m, &no, &err);
    assert_non_null(b);
    pk_neb_result nr;
    if (pk_neb_run(b, x_up, x_down, &nr, &err) != PK_OK)
        fail_msg("neb: %s", err.msg);
    assert_proved_saddle(nr.status, &nr.saddle);
    assert_true(nr.saddle.lowest_eigenvalue < 0.0);
    /* the energies to 1e-9 relative (issue 13); the barrier E_flat - E_up likewise */
    assert_close(nr.saddle.energy, e_flat, 1e-9, 0.0);
    assert_close(nr.barrier_forward, e_flat - e_up, 1e-9, 0.0);
    assert_close(nr.barrier_backward, e_flat - e_down, 1e-9, 0.0);
    /* the band's images: endpoints unchanged, the climbing image the highest */
    assert_int_equal(pk_neb_n_images(b), no.n_images);
    assert_close(pk_neb_image_energy(b, 0), e_up, 1e-12, 0.0);
    for (int i = 0; i < no.n_images; i++)
        assert_true(pk_neb_image_energy(b, i) <= pk_neb_image_energy(b, nr.i_climb));

    pk_saddle_opts so = pk_saddle_opts_default();
    pk_saddle *s = pk_saddle_create(m, &so, &err);
    assert_non_null(s);
    size_t flip = 0;
    pk_saddle_result sr;
    if (pk_saddle_run(s, x_up, &flip, 1, &sr, &err) != PK_OK)
        fail_msg("saddle: %s", err.msg);
    assert_proved_saddle(sr.status, &sr.saddle);
    assert_close(sr.saddle.energy, e_flat, 1e-9, 0.0);
    assert_close(sr.saddle.energy, nr.saddle.energy, 1e-9, 0.0); /* path and saddle agree */
    assert_close(sr.barrier_forward, e_flat - e_up, 1e-9, 0.0);
    /* it joins the start and the down state */
    assert_true(sr.minus_is_start != sr.plus_is_start);
    const signed char *other = sr.minus_is_start ? sr.spins_plus : sr.spins_minus;
    assert_int_equal(sr.spins_start[0], 1);
    assert_int_equal(other[0], -1);
    assert_close(sr.energy_to, e_down, 1e-9, 0.0);
    /* the saddle is the flat state: z = 0 at every node, to the Newton tolerance */
    const double *xs = pk_saddle_state(s, 0);
    double zmax = 0.0;
    for (size_t i = 0; i < pk_model_n_nodes(m); i++)
        zmax = fmax(zmax, fabs(xs[3 * i + 2] - xs[2]));
    assert_true(zmax < 1e-6); /* |dz| <= |grad| / lambda_min(z block) ~ 1e-10 / 1e-3 */
    (void)x_flat;

    pk_saddle_destroy(s);
    pk_neb_destroy(b);
    free(x_up);
    free(x_down);
    free(x_flat);
    pk_model_destroy(m);
}

/* -- the fixed-cell problem (fix_cell): the cell of the up minimum kept, as LAMMPS' neb does --
 * The down state on that cell is the mirror image z -> -z of up (the energy is even in z), and
 * the saddle is the flat state relaxed in the plane on that cell, an independent relaxation. */
static void test_r6_fixed_cell(void **state)
{
    (void)state;
    pk_model *m = model_r6();
    pk_err err = {0, ""};
    size_t n = pk_model_n_dof(m), nn = pk_model_n_nodes(m);
    double e_up, e_flat_free;
    double *x_up = tu_relaxed(m, &up, 0.1, 0, 1e-11, &e_up);
    double *x_flat_free = tu_relaxed(m, &up, 0.0, 2, 1e-11, &e_flat_free);
    double *x_down = malloc(n * sizeof *x_down), *x_flat = malloc(n * sizeof *x_flat);
    assert_non_null(x_down);
    assert_non_null(x_flat);
    memcpy(x_down, x_up, n * sizeof *x_down);
    memcpy(x_flat, x_up, n * sizeof *x_flat);
    for (size_t i = 0; i < nn; i++) {
        x_down[3 * i + 2] = -x_up[3 * i + 2];
        x_flat[3 * i + 2] = 0.0;
    }
    pk_relax_opts ro = pk_relax_opts_default();
    ro.flat = 1;
    ro.fix_cell = 1;
    ro.grad_tol = 1e-11; /* as tu_relaxed above: energy error far below 1e-9 */
    pk_relax_result rr;
    assert_int_equal(pk_relax(m, x_flat, &ro, &rr, &err), PK_OK);
    assert_true(rr.converged);
    double e_flat = rr.energy;
    /* the test data: the up cell is not the flat state's tension-free cell, so the fixed-cell
     * barrier differs from the tension-free one (E_flat by 2.6e-2 relative here) */
    assert_true(e_flat > e_flat_free * (1.0 + 1e-3));

    pk_neb_opts no = pk_neb_opts_default();
    no.fix_cell = 1;
    pk_neb *b = pk_neb_create(m, &no, &err);
    assert_non_null(b);
    pk_neb_result nr;
    if (pk_neb_run(b, x_up, x_down, &nr, &err) != PK_OK)
        fail_msg("neb: %s", err.msg);
    assert_proved_saddle(nr.status, &nr.saddle);
    assert_close(nr.saddle.energy, e_flat, 1e-9, 0.0); /* issue 13's 1e-9 */
    assert_close(nr.barrier_forward, e_flat - e_up, 1e-9, 0.0);
    /* the cell is the up state's, bit for bit */
    assert_memory_equal(pk_neb_saddle(b) + 3 * nn, x_up + 3 * nn, 3 * sizeof(double));

    pk_saddle_result sr;
    pk_saddle *s = proved_flip0(m, x_up, 1, &sr);
    assert_close(sr.saddle.energy, e_flat, 1e-9, 0.0);
    assert_close(sr.saddle.energy, nr.saddle.energy, 1e-9, 0.0);
    for (int w = -1; w <= 1; w++)
        assert_memory_equal(pk_saddle_state(s, w) + 3 * nn, x_up + 3 * nn, 3 * sizeof(double));
    /* the other minimum is the mirror image of up: same energy */
    assert_close(sr.energy_to, e_up, 1e-9, 0.0);

    /* endpoints on different cells are refused */
    x_down[3 * nn] += 1e-3;
    assert_int_equal(pk_neb_run(b, x_up, x_down, &nr, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "different cells"));

    pk_saddle_destroy(s);
    pk_neb_destroy(b);
    free(x_up);
    free(x_down);
    free(x_flat);
    free(x_flat_free);
    pk_model_destroy(m);
}

/* -- above gamma* = 46.92 (docs/landscape.md) the flat state has index 2: the band, symmetric
 *    under z -> -z, climbs to it and must leave it (escape) for the index-1 saddle the min-mode
 *    search finds; the two methods must agree (issue 13: 1e-9 relative) -- */
static void test_r6_escape_gamma55(void **state)
{
    (void)state;
    pk_impurities imp = {PK_IMP_SINGLE, 0, 0, 0, NULL};
    double kt = pk_kappa_tilde_for_gamma(PK_LATTICE_TRI, 0.1, 1.0, 55.0, PK_OMEGA0_LINEAR);
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(6), imp, 0.1, 1.0, kt);
    pk_err err = {0, ""};
    double e_up, e_down, e_flat;
    double *x_up = tu_relaxed(m, &up, 0.1, 0, 1e-11, &e_up);
    double *x_down = tu_relaxed(m, &up, -0.1, 0, 1e-11, &e_down);
    double *x_flat = tu_relaxed(m, &up, 0.0, 2, 1e-11, &e_flat);
    pk_neb_opts no = pk_neb_opts_default();
    pk_neb *b = pk_neb_create(m, &no, &err);
    assert_non_null(b);
    pk_neb_result nr;
    if (pk_neb_run(b, x_up, x_down, &nr, &err) != PK_OK)
        fail_msg("neb: %s", err.msg);
    assert_proved_saddle(nr.status, &nr.saddle);
    /* it left the flat state (index 2, the relaxed flat state's energy) */
    assert_int_equal(nr.escaped_index, 2);
    assert_close(nr.escaped_energy, e_flat, 1e-9, 0.0);
    assert_true(nr.saddle.energy < e_flat - 1e-6); /* 5.4e-5 below it (docs/landscape.md) */
    pk_saddle_opts so = pk_saddle_opts_default();
    pk_saddle *s = pk_saddle_create(m, &so, &err);
    assert_non_null(s);
    size_t flip = 0;
    pk_saddle_result sr;
    if (pk_saddle_run(s, x_up, &flip, 1, &sr, &err) != PK_OK)
        fail_msg("saddle: %s", err.msg);
    assert_int_equal(sr.status, PK_LANDSCAPE_SADDLE);
    assert_close(nr.saddle.energy, sr.saddle.energy, 1e-9, 0.0);
    pk_saddle_destroy(s);
    pk_neb_destroy(b);
    free(x_up);
    free(x_down);
    free(x_flat);
    pk_model_destroy(m);
}

/* -- determinism: the same bits for one and two threads -- */

static void test_threads_same_bits(void **state)
{
    (void)state;
    pk_model *m = model_r6();
    pk_err err = {0, ""};
    double e_up, e_down;
    double *x_up = tu_relaxed(m, &up, 0.1, 0, 1e-11, &e_up);
    double *x_down = tu_relaxed(m, &up, -0.1, 0, 1e-11, &e_down);
    size_t n = pk_model_n_dof(m);
    double *keep_s = malloc(n * sizeof *keep_s), *keep_b = malloc(n * sizeof *keep_b);
    assert_non_null(keep_s);
    assert_non_null(keep_b);
    double es[2], eb[2];
    for (int t = 1; t <= 2; t++) {
        pk_saddle_opts so = pk_saddle_opts_default();
        so.threads = t;
        pk_saddle *s = pk_saddle_create(m, &so, &err);
        assert_non_null(s);
        size_t flip = 0;
        pk_saddle_result sr;
        assert_int_equal(pk_saddle_run(s, x_up, &flip, 1, &sr, &err), PK_OK);
        es[t - 1] = sr.saddle.energy;
        pk_neb_opts no = pk_neb_opts_default();
        no.threads = t;
        pk_neb *b = pk_neb_create(m, &no, &err);
        assert_non_null(b);
        pk_neb_result nr;
        assert_int_equal(pk_neb_run(b, x_up, x_down, &nr, &err), PK_OK);
        eb[t - 1] = nr.saddle.energy;
        if (t == 1) {
            memcpy(keep_s, pk_saddle_state(s, 0), n * sizeof *keep_s);
            memcpy(keep_b, pk_neb_saddle(b), n * sizeof *keep_b);
        } else {
            assert_memory_equal(keep_s, pk_saddle_state(s, 0), n * sizeof *keep_s);
            assert_memory_equal(keep_b, pk_neb_saddle(b), n * sizeof *keep_b);
        }
        pk_neb_destroy(b);
        pk_saddle_destroy(s);
    }
    assert_memory_equal(&es[0], &es[1], sizeof es[0]);
    assert_memory_equal(&eb[0], &eb[1], sizeof eb[0]);
    free(keep_s);
    free(keep_b);
    free(x_up);
    free(x_down);
    pk_model_destroy(m);
}

/* -- bad input in the library -- */

static void test_bad_input_library(void **state)
{
    (void)state;
    pk_err err = {0, ""};
    pk_neb_opts no = pk_neb_opts_default();
    no.n_images = 2;
    assert_int_equal(pk_neb_opts_check(&no, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "images"));
    no = pk_neb_opts_default();
    no.spring = -1.0;
    assert_int_equal(pk_neb_opts_check(&no, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "spring"));

    pk_model *m = model_r6();
    double e_up, e_flat;
    double *x_up = tu_relaxed(m, &up, 0.1, 0, 1e-11, &e_up);
    double *x_flat = tu_relaxed(m, &up, 0.0, 2, 1e-11, &e_flat);
    no = pk_neb_opts_default();
    pk_neb *b = pk_neb_create(m, &no, &err);
    assert_non_null(b);
    pk_neb_result nr;
    assert_int_equal(pk_neb_run(b, x_up, x_up, &nr, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "same minimum"));
    assert_int_equal(pk_neb_run(b, x_flat, x_up, &nr, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "not a minimum"));
    pk_saddle_opts so = pk_saddle_opts_default();
    pk_saddle *s = pk_saddle_create(m, &so, &err);
    assert_non_null(s);
    pk_saddle_result sr;
    size_t bad = 1;
    assert_int_equal(pk_saddle_run(s, x_up, &bad, 1, &sr, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "impurity 1"));
    size_t zero = 0;
    assert_int_equal(pk_saddle_run(s, x_flat, &zero, 1, &sr, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "not a minimum"));
    pk_saddle_destroy(s);
    pk_neb_destroy(b);
    free(x_up);
    free(x_flat);
    pk_model_destroy(m);
}

/* -- the CLI -- */

static void test_cli_bad_input(void **state)
{
    (void)state;
    char out[8192], dir[] = "/tmp/pucker-landscape-XXXXXX";
    assert_non_null(mkdtemp(dir));
    char file[256];
    snprintf(file, sizeof file, "%s/p.h5", dir);
    const char *cases[][2] = {
        {"path " CLI_R6 " --from up --to down --images 2", "--images"},
        {"path " CLI_R6 " --from up --to down --spring -1", "--spring"},
        {"path " CLI_R6 " --from up --to up", "same minimum"},
        {"path " CLI_R6 " --from flat --to down", "not a minimum"},
        {"path " CLI_R6 " --from up", "--to"},
        {"path " CLI_R6 " --from up --to sideways", "--to"},
        {"saddle " CLI_R6 " --pattern up --flip 3", "impurity 3"},
        {"saddle " CLI_R6 " --pattern up --flip 0,0", "twice"},
        {"saddle " CLI_R6 " --pattern flat --flip 0", "not a minimum"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char args[1024];
        snprintf(args, sizeof args, "%s --quiet --save-path %s", cases[i][0], file);
        int st = tu_run_cli(args, out, sizeof out);
        if (st != 2 || !strstr(out, cases[i][1]))
            fail_msg("'%s': exit %d, want 2 and a message naming '%s'; got: %s", args, st,
                     cases[i][1], out);
        if (access(file, F_OK) == 0)
            fail_msg("'%s' wrote %s on bad input", args, file);
        char f0[300];
        snprintf(f0, sizeof f0, "%s/p.saddle.h5", dir);
        assert_int_not_equal(access(f0, F_OK), 0);
    }
    /* endpoints from state files of different models (another kappa_tilde) */
    char fa[300], fb[300], args[1024];
    snprintf(fa, sizeof fa, "%s/a.h5", dir);
    snprintf(fb, sizeof fb, "%s/b.h5", dir);
    snprintf(args, sizeof args, "relax " CLI_R6 " --pattern up --quiet --save %s", fa);
    assert_int_equal(tu_run_cli(args, out, sizeof out), 0);
    snprintf(args, sizeof args,
             "relax --hex 6 --eps 0.1 --k 1 --kappa-tilde 0.02 --pattern down --quiet --save %s",
             fb);
    assert_int_equal(tu_run_cli(args, out, sizeof out), 0);
    snprintf(args, sizeof args, "path --from %s --to %s --quiet --save-path %s", fa, fb, file);
    int st = tu_run_cli(args, out, sizeof out);
    if (st != 2 || !strstr(out, "different model"))
        fail_msg("'%s': exit %d, want 2 and 'different model'; got: %s", args, st, out);
    assert_int_not_equal(access(file, F_OK), 0);
    /* the same file twice: the same minimum */
    snprintf(args, sizeof args, "path --from %s --to %s --quiet", fa, fa);
    st = tu_run_cli(args, out, sizeof out);
    if (st != 2 || !strstr(out, "same minimum"))
        fail_msg("'%s': exit %d, want 2 and 'same minimum'; got: %s", args, st, out);
    unlink(fa);
    unlink(fb);
    rmdir(dir);
}

static void test_cli_json(void **state)
{
    (void)state;
    static char out[1 << 16];
    const char *cmds[] = {"path " CLI_R6 " --from up --to down --json --quiet",
                          "saddle " CLI_R6 " --pattern up --flip 0 --json --quiet"};
    double e[2];
    for (int k = 0; k < 2; k++) {
        int st = tu_run_cli(cmds[k], out, sizeof out);
        if (st != 0)
            fail_msg("'%s': exit %d: %s", cmds[k], st, out);
        json_error_t je;
        json_t *o = json_loads(out, 0, &je);
        if (!o)
            fail_msg("'%s': not JSON (%s at %d): %s", cmds[k], je.text, je.position, out);
        const char *keys[] = {"energy_saddle",
                              "energy_from",
                              "energy_to",
                              "barrier_forward",
                              "barrier_backward",
                              "lowest_eigenvalue",
                              "max_grad",
                              "seconds",
                              "ln_prod_positive_saddle",
                              "ln_prod_positive_from",
                              "ln_prod_positive_to"};
        for (size_t i = 0; i < sizeof keys / sizeof keys[0]; i++)
            if (!json_is_number(json_object_get(o, keys[i])))
                fail_msg("'%s': %s is not a number", cmds[k], keys[i]);
        assert_int_equal(json_integer_value(json_object_get(o, "index")), 1);
        assert_true(json_is_true(json_object_get(o, "index_exact")));
        assert_true(json_integer_value(json_object_get(o, "evaluations")) > 0);
        assert_string_equal(json_string_value(json_object_get(o, "pattern_from")), "+");
        assert_string_equal(json_string_value(json_object_get(o, "pattern_to")), "-");
        double es = json_number_value(json_object_get(o, "energy_saddle"));
        double ef = json_number_value(json_object_get(o, "energy_from"));
        double bf = json_number_value(json_object_get(o, "barrier_forward"));
        assert_close(bf, es - ef, 1e-12, 0.0); /* 17 printed digits: round trip exact-ish */
        assert_true(json_number_value(json_object_get(o, "max_grad")) <= 1e-10);
        if (k == 1) {
            /* the single-ended search reports its eigenvector-following steps: none here, where
               Newton converges by itself (the fallback runs only after a Newton stall) */
            json_t *efi = json_object_get(o, "ef_iterations");
            assert_true(json_is_integer(efi));
            assert_int_equal(json_integer_value(efi), 0);
        }
        e[k] = es;
        json_decref(o);
    }
    assert_close(e[0], e[1], 1e-9, 0.0); /* path and saddle agree (issue 13) */
}

/* -- two saddles of one flip (docs/landscape.md): the zigzag (4,4) array on R = 16 with the cell
 *    fixed (bench/bench_lammps_neb.c's problem, its start: FIRE to 1e-9, then Newton). Both
 *    searches climb to the same point of index 2 (the band on a ridge, the min-mode search by
 *    Newton next to it) and leave it along its soft negative mode; its two sides lead down to two
 *    proved saddles. The band took the lower, the min-mode search the first side it tried, the
 *    higher (9.2e-4 relative apart): they disagreed. The min-mode search now tries both sides and
 *    keeps the lower, so path and saddle agree (issue 13: 1e-9 relative) -- */
static void test_r16_zigzag_two_saddles(void **state)
{
    (void)state;
    pk_impurities imp = {PK_IMP_ARRAY, 4, 4, 0, NULL};
    double kt = pk_kappa_tilde_for_gamma(PK_LATTICE_TRI, 0.1, 1.0, 40.0, PK_OMEGA0_LINEAR);
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(16), imp, 0.1, 1.0, kt);
    pk_err err = {0, ""};
    size_t n = pk_model_n_dof(m), ni = pk_model_n_impurities(m);
    double *x0 = malloc(n * sizeof *x0);
    signed char *sp = malloc(ni + 1);
    assert_non_null(x0);
    assert_non_null(sp);
    assert_int_equal(pk_spins_parse(m, "zigzag", sp, &err), PK_OK);
    pk_model_reference_state(m, x0);
    pk_spins_apply(m, sp, 0.1, x0);
    pk_relax_opts ro = pk_relax_opts_default();
    pk_relax_result rr;
    assert_int_equal(pk_relax(m, x0, &ro, &rr, &err), PK_OK);
    assert_true(rr.converged);
    pk_hessian *h = pk_hessian_create(m, &err);
    assert_non_null(h);
    pk_newton_opts nwo = pk_newton_opts_default();
    pk_newton_result nwr;
    assert_int_equal(pk_hessian_newton(h, x0, &nwo, &nwr, &err), PK_OK);
    assert_true(nwr.converged);
    pk_hessian_destroy(h);

    pk_saddle_result sr;
    pk_saddle *s = proved_flip0(m, x0, 1, &sr);
    assert_int_equal(sr.escaped_index, 2); /* it came down from the ridge point */
    assert_true(sr.minus_is_start != sr.plus_is_start);
    const double *x_other = pk_saddle_state(s, sr.minus_is_start ? 1 : -1);

    pk_neb_opts no = pk_neb_opts_default();
    no.fix_cell = 1;
    pk_neb *b = pk_neb_create(m, &no, &err);
    assert_non_null(b);
    pk_neb_result nr;
    if (pk_neb_run(b, x0, x_other, &nr, &err) != PK_OK)
        fail_msg("neb: %s", err.msg);
    assert_proved_saddle(nr.status, &nr.saddle);
    /* the same ridge point left behind (both Newton-converged: 1e-9 is issue 13's tolerance) */
    assert_int_equal(nr.escaped_index, 2);
    assert_close(nr.escaped_energy, sr.escaped_energy, 1e-9, 0.0);
    /* the same saddle below it */
    assert_close(nr.saddle.energy, sr.saddle.energy, 1e-9, 0.0);
    assert_true(sr.saddle.energy < sr.escaped_energy);
    assert_true(lsc_distance(pk_model_n_nodes(m), pk_neb_saddle(b), pk_saddle_state(s, 0)) <
                1e-6); /* Newton's position noise ~1e-12; two saddles are ~0.1 a0 apart */
    pk_neb_destroy(b);
    pk_saddle_destroy(s);
    free(sp);
    free(x0);
    pk_model_destroy(m);
}

/* -- the eigenvector-following refinement (lsc_refine_ef, the fallback after a Newton stall) on
 *    its own: from the R = 6 flat state (the index-1 saddle below gamma*, energy from the
 *    relaxation in the plane) displaced out of the plane and in the cell, it must climb back to
 *    that saddle and prove it -- */
static void test_r6_eigenvector_following(void **state)
{
    (void)state;
    pk_model *m = model_r6();
    pk_err err = {0, ""};
    size_t n = pk_model_n_dof(m), nn = pk_model_n_nodes(m);
    double e_flat;
    /* the flat state: relaxed in the plane, then in 3D from there; grad_tol 1e-11 as the other
       reference states of this file */
    double *x = tu_relaxed(m, &up, 0.0, 2, 1e-11, &e_flat), *v = malloc(n * sizeof *v);
    assert_non_null(v);
    /* a smooth bump of 0.02 a0 centred on the impurity (node 0), a strain of 1e-4: inside the
     * quadratic region of neither mode, so the steps must be globalised */
    for (size_t i = 0; i < nn; i++) {
        double d[2];
        pk_mesh_min_image(pk_model_mesh(m), 0, i, d);
        x[3 * i + 2] += 0.02 * exp(-(d[0] * d[0] + d[1] * d[1]) / 8.0);
    }
    x[3 * nn] += 1e-4;
    memcpy(v, x, n * sizeof *v); /* a start for the mode: the displaced heights */
    for (size_t i = 0; i < nn; i++)
        v[3 * i] = v[3 * i + 1] = 0.0;
    v[3 * nn] = v[3 * nn + 1] = v[3 * nn + 2] = 0.0;
    lsc_core c;
    assert_int_equal(lsc_core_init(&c, m, 1, &err), PK_OK);
    pk_refine_opts o = pk_refine_opts_default();
    int conv = 0, it = 0;
    assert_int_equal(lsc_refine_ef(&c, x, &o, 30, v, &conv, &it, &err), PK_OK);
    assert_true(conv);
    assert_true(it >= 1);
    pk_point_info info;
    assert_int_equal(lsc_prove(&c, x, 0, &info, NULL, &err), PK_OK);
    assert_int_equal(info.index, 1);
    assert_true(info.index_exact);
    assert_true(info.max_grad <= 1e-10);          /* issue 13 */
    assert_close(info.energy, e_flat, 1e-9, 0.0); /* issue 13's 1e-9 */
    lsc_core_free(&c);
    free(v);
    free(x);
    pk_model_destroy(m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_neb_force_by_hand),
        cmocka_unit_test(test_r6_path_and_saddle),
        cmocka_unit_test(test_r6_fixed_cell),
        cmocka_unit_test(test_r6_escape_gamma55),
        cmocka_unit_test(test_threads_same_bits),
        cmocka_unit_test(test_bad_input_library),
        cmocka_unit_test(test_cli_bad_input),
        cmocka_unit_test(test_cli_json),
        cmocka_unit_test(test_r16_zigzag_two_saddles),
        cmocka_unit_test(test_r6_eigenvector_following),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
