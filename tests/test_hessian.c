/* Tests of the sparse Hessian (hessian.h): the analytic Hessian against central differences of the
 * analytic gradient on both lattices (strain rows and columns included), the Cholesky proof of a
 * relaxed buckled minimum, the saddle index of a flat state above threshold, the lowest eigenvalue
 * against a dense LAPACKE solve, and Newton polishing of a FIRE result to max gradient 1e-12. */
#include <lapacke.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "pucker/hessian.h"
#include "stability/hessian_internal.h" /* pk_hessian_node_block */
#include "stability/pencil_internal.h"  /* pk_hessian_zz_create */
#include "testutil.h"

/* -- helpers -- */

static double *dense_hessian(pk_hessian *h, const pk_model *m, const double *x, int flat,
                             int fix_cell)
{
    size_t n = pk_model_n_dof(m);
    double *H = malloc(n * n * sizeof *H);
    assert_non_null(H);
    pk_hessian_opts o = pk_hessian_opts_default();
    o.flat = flat;
    o.fix_cell = fix_cell;
    pk_err err = {0, ""};
    if (pk_hessian_assemble(h, x, &o, &err) != PK_OK)
        fail_msg("assemble: %s", err.msg);
    assert_int_equal(pk_hessian_to_dense(h, H, &err), PK_OK);
    return H;
}

/* Largest |H_ij - FD_ij| over a block, relative to the block's largest |H_ij|. */
typedef struct {
    double err[3], scale[3]; /* node-node, node-strain, strain-strain */
} fd_report;

static fd_report fd_compare(const pk_model *m, const double *H, const double *x0, double step)
{
    size_t n = pk_model_n_dof(m), n3 = n - 3;
    pk_err err = {0, ""};
    pk_evaluator *ev = pk_evaluator_create(m, &err);
    assert_non_null(ev);
    double *x = malloc(n * sizeof *x), *gp = malloc(n * sizeof *gp), *gm = malloc(n * sizeof *gm);
    assert_non_null(x);
    assert_non_null(gp);
    assert_non_null(gm);
    fd_report r = {{0, 0, 0}, {0, 0, 0}};
    for (size_t j = 0; j < n; j++) {
        memcpy(x, x0, n * sizeof *x);
        x[j] = x0[j] + step;
        pk_energy_eval(ev, x, gp, NULL);
        x[j] = x0[j] - step;
        pk_energy_eval(ev, x, gm, NULL);
        for (size_t i = 0; i < n; i++) {
            double fd = (gp[i] - gm[i]) / (2.0 * step), an = H[i * n + j];
            int blk = (i < n3 && j < n3) ? 0 : (i >= n3 && j >= n3) ? 2 : 1;
            r.err[blk] = fmax(r.err[blk], fabs(fd - an));
            r.scale[blk] = fmax(r.scale[blk], fabs(an));
        }
    }
    free(x);
    free(gp);
    free(gm);
    pk_evaluator_destroy(ev);
    return r;
}

/* -- Hessian vs central differences -- */

typedef struct {
    const char *name;
    pk_lattice_kind kind;
    pk_cell cell;
    pk_impurities imp;
    double kt;
    double z_amp;  /* random heights: a strongly buckled, non-stationary configuration */
    double strain; /* random cell strains */
} fd_case;

static void test_fd_cases(void **state)
{
    (void)state;
    pk_impurities single = {PK_IMP_SINGLE, 0, 0, 0, NULL};
    pk_impurities arr22 = {PK_IMP_ARRAY, 2, 2, 0, NULL};
    pk_impurities arr02 = {PK_IMP_ARRAY, 0, 2, 0, NULL};
    const fd_case cases[] = {
        {"tri hex 3 single", PK_LATTICE_TRI, pk_cell_hex(3), single, 0.05, 0.3, 0.03},
        {"tri hex 4 (2,2) array", PK_LATTICE_TRI, pk_cell_hex(4), arr22, 0.02, 0.2, 0.02},
        {"tri small cell", PK_LATTICE_TRI, {3, 0, 0, 3}, single, 0.1, 0.3, 0.05},
        {"square 2 single", PK_LATTICE_SQUARE, pk_cell_square(2), single, 0.05, 0.3, 0.03},
        {"square 4 (0,2) array", PK_LATTICE_SQUARE, pk_cell_square(4), arr02, 0.03, 0.2, 0.02},
        /* bending-dominated: the dihedral terms are not hidden under the springs */
        {"tri hex 3 stiff bending", PK_LATTICE_TRI, pk_cell_hex(3), single, 20.0, 0.3, 0.03},
        {"square 2 stiff bending", PK_LATTICE_SQUARE, pk_cell_square(2), single, 20.0, 0.3, 0.03},
    };
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        const fd_case *fc = &cases[c];
        pk_model *m = tu_model(fc->kind, fc->cell, fc->imp, 0.1, 1.0, fc->kt);
        double *x = tu_perturbed_state(m, 0.05, fc->strain, 1234 + c);
        uint64_t s = 99 + c;
        for (size_t i = 0; i < pk_model_n_nodes(m); i++)
            x[3 * i + 2] = fc->z_amp * tu_rand(&s);
        pk_err err = {0, ""};
        pk_hessian *h = pk_hessian_create(m, &err);
        assert_non_null(h);
        double *H = dense_hessian(h, m, x, 0, 0);
        /* step 1e-5: truncation ~ step^2 * (third derivative) ~ 1e-10, round-off ~ 1e-16/1e-5 */
        fd_report r = fd_compare(m, H, x, 1e-5);
        for (int b = 0; b < 3; b++) {
            if (!(r.err[b] <= 1e-6 * r.scale[b]))
                fail_msg("%s: block %d: FD error %.3g vs scale %.3g", fc->name, b, r.err[b],
                         r.scale[b]);
            assert_true(r.scale[b] > 0.0);
        }
        /* symmetry of the assembled matrix: both triangles come from the same upper-triangle
         * storage, except the strain border and C, which are summed in different orders */
        size_t n = pk_model_n_dof(m);
        for (size_t i = 0; i < n; i++)
            for (size_t j = 0; j < i; j++)
                assert_close(H[i * n + j], H[j * n + i], 1e-12, 1e-14);
        free(H);
        free(x);
        pk_hessian_destroy(h);
        pk_model_destroy(m);
    }
}

/* -- relaxed states -- */

static pk_model *single_model(pk_lattice_kind kind, long R, double gamma)
{
    pk_cell cell = kind == PK_LATTICE_TRI ? pk_cell_hex(R) : pk_cell_square(R);
    pk_impurities imp = {PK_IMP_SINGLE, 0, 0, 0, NULL};
    double kt = pk_kappa_tilde_for_gamma(kind, 0.1, 1.0, gamma, PK_OMEGA0_LINEAR);
    return tu_model(kind, cell, imp, 0.1, 1.0, kt);
}

/* FIRE with default options from the impurity raised by 0.1 (or flat). */
static double *fire_state(const pk_model *m, int flat)
{
    size_t n = pk_model_n_dof(m);
    double *x = malloc(n * sizeof *x);
    assert_non_null(x);
    pk_model_reference_state(m, x);
    signed char up[1] = {1};
    if (!flat)
        pk_spins_apply(m, up, 0.1, x);
    pk_relax_opts ro = pk_relax_opts_default();
    ro.flat = flat;
    pk_relax_result rr;
    pk_err err = {0, ""};
    assert_int_equal(pk_relax(m, x, &ro, &rr, &err), PK_OK);
    assert_true(rr.converged);
    return x;
}

/* Eigenvalues of the dense K + mu*T T^T (T the normalised translations, mu = 1e3 far above the
 * spectrum of interest, so the three zero modes move out of the way), ascending. */
static double *dense_spectrum(const pk_model *m, double *H)
{
    size_t n = pk_model_n_dof(m), nn = pk_model_n_nodes(m);
    for (int a = 0; a < 3; a++)
        for (size_t i = 0; i < nn; i++)
            for (size_t j = 0; j < nn; j++)
                H[(3 * i + a) * n + 3 * j + a] += 1e3 / (double)nn;
    double *w = malloc(n * sizeof *w);
    assert_non_null(w);
    assert_int_equal(LAPACKE_dsyev(LAPACK_ROW_MAJOR, 'N', 'U', (lapack_int)n, H, (lapack_int)n, w),
                     0);
    return w;
}

typedef struct {
    pk_lattice_kind kind;
    long R;
} small_case;

static const small_case small_cases[] = {{PK_LATTICE_TRI, 6}, {PK_LATTICE_SQUARE, 5}};

static void test_buckled_minimum(void **state)
{
    (void)state;
    for (size_t c = 0; c < sizeof small_cases / sizeof small_cases[0]; c++) {
        pk_model *m = single_model(small_cases[c].kind, small_cases[c].R, 30.0);
        double *x = fire_state(m, 0);
        size_t n = pk_model_n_dof(m);
        pk_err err = {0, ""};
        pk_hessian *h = pk_hessian_create(m, &err);
        assert_non_null(h);
        pk_newton_opts no = pk_newton_opts_default();
        pk_newton_result nr;
        assert_int_equal(pk_hessian_newton(h, x, &no, &nr, &err), PK_OK);
        assert_true(nr.converged);
        /* the test data: a buckled stationary point */
        assert_true(fabs(x[3 * pk_model_impurity_node(m, 0) + 2]) > 0.1);
        pk_hessian_opts o = pk_hessian_opts_default();
        pk_hessian_result res;
        double *mode = malloc(n * sizeof *mode);
        signed char sg[1];
        assert_non_null(mode);
        assert_int_equal(pk_hessian_check(h, x, &o, &res, mode, sg, &err), PK_OK);
        assert_true(res.is_minimum);
        assert_int_equal(res.index, 0);
        assert_int_equal(res.failed_dof, -1);
        assert_true(res.n_eigen == 3 && res.eigen_converged);
        /* against LAPACK on the dense matrix */
        double *H = dense_hessian(h, m, x, 0, 0);
        double *w = dense_spectrum(m, H);
        assert_true(w[0] > 0.0);
        /* Lanczos residual 1e-8 of the inverse: the lowest eigenvalue to ~1e-10 relative */
        assert_close(res.eigen[0], w[0], 1e-8, 0.0);
        for (int i = 1; i < res.n_eigen; i++)
            assert_true(res.eigen[i] >= res.eigen[i - 1]);
        /* the eigenvector is orthogonal to the translations and normalised */
        double sum[3] = {0, 0, 0}, nrm = 0.0;
        for (size_t i = 0; i < n; i++) {
            if (i < n - 3)
                sum[i % 3] += mode[i];
            nrm += mode[i] * mode[i];
        }
        /* round-off of a projection and a normalisation of ~1000 O(1) entries */
        for (int a = 0; a < 3; a++)
            assert_close(sum[a], 0.0, 0.0, 1e-12);
        assert_close(nrm, 1.0, 1e-12, 0.0);
        free(w);
        free(H);
        free(mode);
        free(x);
        pk_hessian_destroy(h);
        pk_model_destroy(m);
    }
}

static void test_flat_saddle(void **state)
{
    (void)state;
    for (size_t c = 0; c < sizeof small_cases / sizeof small_cases[0]; c++) {
        /* gamma 30 is twice the threshold of these cells: the flat state is unstable */
        pk_model *m = single_model(small_cases[c].kind, small_cases[c].R, 30.0);
        double *x = fire_state(m, 1);
        pk_err err = {0, ""};
        pk_hessian *h = pk_hessian_create(m, &err);
        assert_non_null(h);
        pk_newton_opts no = pk_newton_opts_default();
        no.flat = 1;
        pk_newton_result nr;
        assert_int_equal(pk_hessian_newton(h, x, &no, &nr, &err), PK_OK);
        assert_true(nr.converged);
        pk_hessian_opts o = pk_hessian_opts_default();
        pk_hessian_result res;
        signed char sg[1];
        double *mode = malloc(pk_model_n_dof(m) * sizeof *mode);
        assert_non_null(mode);
        assert_int_equal(pk_hessian_check(h, x, &o, &res, mode, sg, &err), PK_OK);
        assert_false(res.is_minimum);
        assert_true(res.index >= 1);
        assert_true(res.failed_dof >= 0);
        assert_true(res.eigen_converged);
        assert_true(res.eigen[0] < 0.0);
        /* the unstable mode lifts the impurity */
        assert_int_equal(sg[0], 1);
        double *H = dense_hessian(h, m, x, 0, 0);
        double *w = dense_spectrum(m, H);
        assert_close(res.eigen[0], w[0], 1e-8, 0.0);
        long neg = 0;
        for (size_t i = 0; i < pk_model_n_dof(m); i++)
            neg += w[i] < 0.0;
        assert_int_equal(res.index, neg);
        free(w);
        free(H);
        free(mode);
        free(x);
        pk_hessian_destroy(h);
        pk_model_destroy(m);
    }
}

/* -- Newton -- */

static void test_newton_polish(void **state)
{
    (void)state;
    const small_case cases[] = {{PK_LATTICE_TRI, 8}, {PK_LATTICE_SQUARE, 7}};
    for (size_t c = 0; c < 2; c++) {
        pk_model *m = single_model(cases[c].kind, cases[c].R, 30.0);
        double *x = fire_state(m, 0);
        pk_err err = {0, ""};
        pk_evaluator *ev = pk_evaluator_create(m, &err);
        assert_non_null(ev);
        double e_fire = pk_energy_eval(ev, x, NULL, NULL);
        pk_hessian *h = pk_hessian_create(m, &err);
        assert_non_null(h);
        pk_newton_opts no = pk_newton_opts_default();
        pk_newton_result nr;
        assert_int_equal(pk_hessian_newton(h, x, &no, &nr, &err), PK_OK);
        assert_true(nr.converged);
        assert_true(nr.max_grad <= 1e-12);
        assert_true(nr.iterations >= 1 && nr.iterations <= 5); /* quadratic convergence */
        assert_int_equal(nr.n_shifted, 0);
        assert_true(nr.last_posdef);
        /* the reported gradient is the evaluator's */
        double *g = malloc(pk_model_n_dof(m) * sizeof *g);
        assert_non_null(g);
        double e = pk_energy_eval(ev, x, g, NULL);
        double gn, gc;
        pk_grad_max(m, g, &gn, &gc);
        assert_close(fmax(gn, gc), nr.max_grad, 0.0, 1e-15);
        assert_close(e, nr.energy, 1e-15, 0.0);
        assert_true(e <= e_fire + 1e-15);
        free(g);
        free(x);
        pk_evaluator_destroy(ev);
        pk_hessian_destroy(h);
        pk_model_destroy(m);
    }
}

/* From the flat saddle nudged upwards, Newton must leave the saddle (shifted steps) and end in the
 * buckled minimum. */
static void test_newton_leaves_saddle(void **state)
{
    (void)state;
    pk_model *m = single_model(PK_LATTICE_TRI, 6, 30.0);
    double *x = fire_state(m, 1);
    x[3 * pk_model_impurity_node(m, 0) + 2] = 1e-3;
    pk_err err = {0, ""};
    pk_hessian *h = pk_hessian_create(m, &err);
    assert_non_null(h);
    pk_newton_opts no = pk_newton_opts_default();
    pk_newton_result nr;
    assert_int_equal(pk_hessian_newton(h, x, &no, &nr, &err), PK_OK);
    assert_true(nr.converged);
    assert_true(nr.n_shifted >= 1);
    double mean = 0.0;
    for (size_t i = 0; i < pk_model_n_nodes(m); i++)
        mean += x[3 * i + 2] / (double)pk_model_n_nodes(m);
    assert_true(x[3 * pk_model_impurity_node(m, 0) + 2] - mean > 0.1);
    pk_hessian_opts o = pk_hessian_opts_default();
    o.n_eigen = 0;
    pk_hessian_result res;
    assert_int_equal(pk_hessian_check(h, x, &o, &res, NULL, NULL, &err), PK_OK);
    assert_true(res.is_minimum);
    free(x);
    pk_hessian_destroy(h);
    pk_model_destroy(m);
}

/* The symbolic analysis is reused: a rebound Hessian gives what a fresh one gives. */
static void test_rebind(void **state)
{
    (void)state;
    pk_model *m1 = single_model(PK_LATTICE_TRI, 5, 20.0);
    pk_model *m2 = single_model(PK_LATTICE_TRI, 5, 40.0);
    pk_model *m3 = single_model(PK_LATTICE_TRI, 6, 40.0);
    double *x = tu_perturbed_state(m2, 0.05, 0.01, 7);
    pk_err err = {0, ""};
    pk_hessian *h = pk_hessian_create(m1, &err), *h2 = pk_hessian_create(m2, &err);
    assert_non_null(h);
    assert_non_null(h2);
    assert_int_equal(pk_hessian_rebind(h, m2, &err), PK_OK);
    double *A = dense_hessian(h, m2, x, 0, 0), *B = dense_hessian(h2, m2, x, 0, 0);
    size_t n = pk_model_n_dof(m2);
    for (size_t i = 0; i < n * n; i++)
        assert_close(A[i], B[i], 0.0, 0.0);
    err.code = 0;
    assert_int_equal(pk_hessian_rebind(h, m3, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "another mesh"));
    free(A);
    free(B);
    free(x);
    pk_hessian_destroy(h);
    pk_hessian_destroy(h2);
    pk_model_destroy(m1);
    pk_model_destroy(m2);
    pk_model_destroy(m3);
}

/* libgomp's per-thread switch, which the CHOLMOD calls of hessian.c set and restore */
int omp_get_max_active_levels(void);
void omp_set_max_active_levels(int max_levels);

/* pk_hessian_node_block: the node block as the dense copy has it (upper triangle, each entry
 * once), the fixed node's rows and columns replaced by the identity when reduced, and the
 * caller's OpenMP setting untouched by a check. */
static void test_node_block(void **state)
{
    (void)state;
    pk_model *m = single_model(PK_LATTICE_TRI, 5, 40.0);
    double *x = tu_perturbed_state(m, 0.05, 0.01, 11);
    size_t n = pk_model_n_dof(m), n3 = n - 3, fixed = 7;
    pk_err err = {0, ""};
    pk_hessian *h = pk_hessian_create(m, &err);
    assert_non_null(h);
    size_t nnz = pk_hessian_nnz(h);
    size_t *colp = malloc((n3 + 1) * sizeof *colp), *rowi = malloc(nnz * sizeof *rowi);
    double *val = malloc(nnz * sizeof *val);
    assert_non_null(colp);
    assert_non_null(rowi);
    assert_non_null(val);
    err.code = 0;
    assert_int_equal(pk_hessian_node_block(h, 0, 0, colp, rowi, val, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "assembled"));
    double *H = dense_hessian(h, m, x, 0, 0);
    assert_int_equal(pk_hessian_node_block(h, 1, pk_model_n_nodes(m), colp, rowi, val, &err),
                     PK_EINVAL);
    for (int reduced = 0; reduced < 2; reduced++) {
        assert_int_equal(pk_hessian_node_block(h, reduced, fixed, colp, rowi, val, &err), PK_OK);
        assert_int_equal(colp[0], 0);
        assert_int_equal(colp[n3], nnz);
        double *D = calloc(n3 * n3, sizeof *D);
        assert_non_null(D);
        for (size_t j = 0; j < n3; j++)
            for (size_t k = colp[j]; k < colp[j + 1]; k++) {
                assert_true(rowi[k] <= j); /* upper triangle */
                assert_true(D[rowi[k] * n3 + j] == 0.0);
                D[rowi[k] * n3 + j] = val[k];
            }
        for (size_t i = 0; i < n3; i++)
            for (size_t j = i; j < n3; j++) {
                int on_fixed = reduced && (i / 3 == fixed || j / 3 == fixed);
                double want = on_fixed ? (i == j ? 1.0 : 0.0) : H[i * n + j];
                assert_close(D[i * n3 + j], want, 0.0, 0.0);
            }
        free(D);
    }
    /* the caller's OpenMP setting survives the CHOLMOD calls */
    int lv0 = omp_get_max_active_levels();
    omp_set_max_active_levels(3);
    pk_hessian_opts o = pk_hessian_opts_default();
    pk_hessian_result res;
    assert_int_equal(pk_hessian_check(h, x, &o, &res, NULL, NULL, &err), PK_OK);
    assert_int_equal(omp_get_max_active_levels(), 3);
    omp_set_max_active_levels(lv0);
    free(H);
    free(colp);
    free(rowi);
    free(val);
    free(x);
    pk_hessian_destroy(h);
    pk_model_destroy(m);
}

static void test_errors(void **state)
{
    (void)state;
    pk_model *m = single_model(PK_LATTICE_TRI, 4, 20.0);
    double *x = tu_perturbed_state(m, 0.05, 0.01, 3);
    pk_err err = {0, ""};
    pk_hessian *h = pk_hessian_create(m, &err);
    assert_non_null(h);
    size_t n = pk_model_n_dof(m);
    double *H = malloc(n * n * sizeof *H);
    assert_non_null(H);
    assert_int_equal(pk_hessian_to_dense(h, H, &err), PK_EINVAL);
    pk_hessian_opts o = pk_hessian_opts_default();
    o.fixed_node = pk_model_n_nodes(m);
    pk_hessian_result res;
    assert_int_equal(pk_hessian_check(h, x, &o, &res, NULL, NULL, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "fixed node"));
    o = pk_hessian_opts_default();
    o.n_eigen = PK_HESSIAN_MAX_EIGEN + 1;
    assert_int_equal(pk_hessian_check(h, x, &o, &res, NULL, NULL, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "eigenvalues"));
    pk_newton_opts no = pk_newton_opts_default();
    no.grad_tol = -1.0;
    pk_newton_result nr;
    assert_int_equal(pk_hessian_newton(h, x, &no, &nr, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "tolerance"));
    /* the out-of-plane pencil is for flat states only */
    assert_null(pk_hessian_zz_create(m, x, 0, &err));
    assert_int_equal(err.code, PK_EINVAL);
    assert_non_null(strstr(err.msg, "flat"));
    /* a degenerate configuration: all nodes on one point */
    for (size_t i = 0; i < 3 * pk_model_n_nodes(m); i++)
        x[i] = 0.0;
    o = pk_hessian_opts_default();
    assert_int_equal(pk_hessian_assemble(h, x, &o, &err), PK_ENUMERIC);
    free(H);
    free(x);
    pk_hessian_destroy(h);
    pk_model_destroy(m);
}

/* -- the CLI -- */

static void test_cli(void **state)
{
    (void)state;
    char out[16384];
    int st = tu_run_cli("hessian --hex 6 --gamma 30 --json --quiet", out, sizeof out);
    assert_int_equal(st, 0);
    assert_non_null(strstr(out, "\"is_minimum\":true"));
    assert_non_null(strstr(out, "\"index\":0"));
    assert_non_null(strstr(out, "\"lowest_eigenvalue\":"));
    assert_non_null(strstr(out, "\"lowest_mode_signs\":"));
    st = tu_run_cli("hessian --hex 6 --gamma 30 --flat --json --quiet", out, sizeof out);
    assert_int_equal(st, 0);
    assert_non_null(strstr(out, "\"is_minimum\":false"));
    assert_non_null(strstr(out, "\"lowest_mode_signs\":\"+\""));
    /* a saved state, checked from the file */
    char path[] = "/tmp/pucker_test_hessian_XXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    close(fd);
    char cmd[512];
    snprintf(cmd, sizeof cmd, "relax --hex 6 --gamma 30 --quiet --save %s.h5", path);
    assert_int_equal(tu_run_cli(cmd, out, sizeof out), 0);
    snprintf(cmd, sizeof cmd, "hessian --state %s.h5 --json --quiet", path);
    st = tu_run_cli(cmd, out, sizeof out);
    assert_int_equal(st, 0);
    assert_non_null(strstr(out, "\"source\":\"state\""));
    assert_non_null(strstr(out, "\"is_minimum\":true"));
    snprintf(cmd, sizeof cmd, "hessian --state %s.h5 --hex 6", path);
    assert_int_equal(tu_run_cli(cmd, out, sizeof out), 2);
    assert_non_null(strstr(out, "pucker hessian: error:"));
    snprintf(cmd, sizeof cmd, "%s.h5", path);
    remove(cmd);
    remove(path);
    /* relax --check, --polish and --method newton */
    st = tu_run_cli("relax --hex 6 --gamma 30 --polish --check --json --quiet", out, sizeof out);
    assert_int_equal(st, 0);
    assert_non_null(strstr(out, "\"method\":\"plbfgs\"")); /* relax's default */
    assert_non_null(strstr(out, "\"polish\":{\"method\":\"newton\""));
    assert_non_null(strstr(out, "\"check\":{\"is_minimum\":true,\"index\":0"));
    st = tu_run_cli("relax --lattice square --square 5 --gamma 30 --method newton --json --quiet",
                    out, sizeof out);
    assert_int_equal(st, 0);
    assert_non_null(strstr(out, "\"method\":\"newton\""));
    assert_non_null(strstr(out, "\"tol\":9.9999999999999998e-13"));
    assert_non_null(strstr(out, "\"converged\":true"));
    st = tu_run_cli("relax --hex 6 --gamma 30 --flat --check", out, sizeof out);
    assert_int_equal(st, 0);
    assert_non_null(strstr(out, "not a minimum: 1 negative eigenvalue"));
    assert_int_equal(tu_run_cli("relax --method newtonian", out, sizeof out), 2);
    assert_int_equal(tu_run_cli("hessian --n-eigen 99", out, sizeof out), 2);
    assert_int_equal(tu_run_cli("hessian --help", out, sizeof out), 0);
    assert_non_null(strstr(out, "usage: pucker hessian"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_fd_cases),
        cmocka_unit_test(test_buckled_minimum),
        cmocka_unit_test(test_flat_saddle),
        cmocka_unit_test(test_newton_polish),
        cmocka_unit_test(test_newton_leaves_saddle),
        cmocka_unit_test(test_rebind),
        cmocka_unit_test(test_node_block),
        cmocka_unit_test(test_errors),
        cmocka_unit_test(test_cli),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
