/* Preconditioned relaxation (precond.h, relax.h methods plbfgs and pfire): the preconditioner is
 * symmetric positive definite and its blocks are the flat sheet's Hessians (against finite
 * differences of the energy); the preconditioned runs reach FIRE's and L-BFGS's minima; the line
 * search meets its conditions; same bits on any thread count; bad input is named. */
#include "testutil.h"

#include <stdlib.h>
#include <string.h>

#include "landscape/landscape_internal.h"
#include "mechanics/relax_internal.h"
#include "util/threads_internal.h"

static pk_model *array_model(long R, double eps, double gamma)
{
    double kt = pk_kappa_tilde_for_gamma(PK_LATTICE_TRI, eps, 1.0, gamma, PK_OMEGA0_LINEAR);
    return tu_model(PK_LATTICE_TRI, pk_cell_hex(R), (pk_impurities){PK_IMP_ARRAY, 4, 4, 0, NULL},
                    eps, 1.0, kt);
}

static double dotp(const double *a, const double *b, size_t n)
{
    double s = 0.0;
    for (size_t i = 0; i < n; i++)
        s += a[i] * b[i];
    return s;
}

static double max_abs(const double *a, size_t n)
{
    double m = 0.0;
    for (size_t i = 0; i < n; i++)
        m = fmax(m, fabs(a[i]));
    return m;
}

/* P is symmetric (u.Pv = v.Pu), positive (v.Pv > 0, v.P^-1 v > 0) and the solve inverts the
 * matrix (P P^-1 v = v), for both kinds, on random vectors. Tolerances: the sums have ~n = 2e3
 * terms of O(1), round-off ~1e-13 relative; the factorisation's backward error on matrices of
 * condition ~k/(shift k) = 1e3 gives P P^-1 v = v to ~1e-12 of max |v|; 1e-9 leaves a margin. */
static void test_spd(void **state)
{
    (void)state;
    pk_model *m = array_model(16, 0.1, 18.0);
    size_t n = pk_model_n_dof(m);
    double *u = malloc(n * sizeof *u), *v = malloc(n * sizeof *v), *a = malloc(n * sizeof *a),
           *b = malloc(n * sizeof *b);
    uint64_t seed = 7;
    pk_err err;
    for (int kind = 0; kind < 4; kind++) {
        pk_precond_opts po = pk_precond_opts_default();
        po.kind = (pk_precond_kind)(kind % 2);
        po.solver = kind < 2 ? PK_PRECOND_SOLVER_CHOLMOD : PK_PRECOND_SOLVER_FFT;
        pk_precond *p = pk_precond_create(m, &po, &err);
        if (!p)
            fail_msg("pk_precond_create: %s", err.msg);
        assert_int_equal(pk_precond_solver_used(p), po.solver);
        assert_int_equal(pk_precond_factorizations(p), kind < 2 ? 2 : 0);
        for (int t = 0; t < 5; t++) {
            for (size_t i = 0; i < n; i++) {
                u[i] = tu_rand(&seed);
                v[i] = tu_rand(&seed);
            }
            pk_precond_mult(p, v, a);
            pk_precond_mult(p, u, b);
            double uPv = dotp(u, a, n), vPu = dotp(v, b, n);
            assert_close(uPv, vPu, 1e-12, 1e-12 * fabs(dotp(v, a, n)));
            assert_true(dotp(v, a, n) > 0.0);
            assert_int_equal(pk_precond_solve(p, v, a, &err), PK_OK);
            assert_int_equal(pk_precond_solve(p, u, b, &err), PK_OK);
            assert_close(dotp(u, a, n), dotp(v, b, n), 1e-10, 1e-12 * dotp(v, a, n));
            assert_true(dotp(v, a, n) > 0.0);
            pk_precond_mult(p, a, b); /* P (P^-1 v) */
            for (size_t i = 0; i < n; i++)
                b[i] -= v[i];
            assert_true(max_abs(b, n) < 1e-9 * max_abs(v, n));
        }
        pk_precond_destroy(p);
    }
    free(u);
    free(v);
    free(a);
    free(b);
    pk_model_destroy(m);
}

/* The FFT solver applies the same P^-1 as CHOLMOD's factors: on the triangular host (hexagonal
 * cells, whose node groups are twisted grids: R = 16 is 16 rows of 48 nodes twisted by 16, R = 10
 * without impurities 10 rows of 30, radix 2, 3 and the generic radix-5 path) the two solutions of
 * random right-hand sides agree; auto picks the FFT there. The square host's diagonals sit on the
 * even sublattice, so its blocks are not invariant under the unit translations: auto falls back on
 * CHOLMOD and fft is refused. Tolerance: both solves are backward stable, so each solution is
 * exact to ~1e-16 times the blocks' condition number (~1/shift = 1e3) times a few hundred for the
 * sums: ~1e-13 of max |x| (measured 1.2e-13); 1e-10 leaves a margin and still fails for any wrong
 * eigenvalue or index. */
static void test_fft_matches_cholmod(void **state)
{
    (void)state;
    long sizes[2] = {16, 10};
    pk_err err;
    for (int c = 0; c < 3; c++) {
        pk_model *m = c == 0   ? array_model(sizes[c], 0.1, 18.0)
                      : c == 1 ? tu_model(PK_LATTICE_TRI, pk_cell_hex(sizes[c]),
                                          (pk_impurities){PK_IMP_NONE, 0, 0, 0, 0}, 0.0, 1.0, 0.05)
                               : tu_model(PK_LATTICE_SQUARE, pk_cell_square(8),
                                          (pk_impurities){PK_IMP_NONE, 0, 0, 0, 0}, 0.0, 1.0, 0.05);
        size_t n = pk_model_n_dof(m);
        double *v = malloc(n * sizeof *v), *a = malloc(n * sizeof *a), *b = malloc(n * sizeof *b);
        uint64_t seed = 23;
        for (int kind = 0; kind < 2; kind++) {
            pk_precond_opts po = pk_precond_opts_default();
            po.kind = (pk_precond_kind)kind;
            pk_precond *pa = pk_precond_create(m, &po, &err);
            if (!pa)
                fail_msg("pk_precond_create: %s", err.msg);
            if (c == 2) {
                assert_int_equal(pk_precond_solver_used(pa), PK_PRECOND_SOLVER_CHOLMOD);
                po.solver = PK_PRECOND_SOLVER_FFT;
                assert_null(pk_precond_create(m, &po, &err));
                assert_int_equal(err.code, PK_EINVAL);
                assert_non_null(strstr(err.msg, "translations"));
                pk_precond_destroy(pa);
                continue;
            }
            assert_int_equal(pk_precond_solver_used(pa), PK_PRECOND_SOLVER_FFT);
            po.solver = PK_PRECOND_SOLVER_CHOLMOD;
            pk_precond *pc = pk_precond_create(m, &po, &err);
            assert_non_null(pc);
            for (int t = 0; t < 3; t++) {
                for (size_t i = 0; i < n; i++)
                    v[i] = tu_rand(&seed);
                assert_int_equal(pk_precond_solve(pa, v, a, &err), PK_OK);
                assert_int_equal(pk_precond_solve(pc, v, b, &err), PK_OK);
                double scale = max_abs(b, n);
                for (size_t i = 0; i < n; i++)
                    b[i] -= a[i];
                assert_true(max_abs(b, n) < 1e-10 * scale);
            }
            pk_precond_destroy(pa);
            pk_precond_destroy(pc);
        }
        free(v);
        free(a);
        free(b);
        pk_model_destroy(m);
    }
}

/* The z block minus its shift is the bending Hessian of the flat sheet and the strain block minus
 * its shift the lattice's elastic stiffness: on the pure host (eps = 0, every spring at rest, so
 * the flat reference state is a minimum without prestress) central differences of the energy
 * gradient at the reference state along a random z field and along a random strain give the same
 * products. The error of a central difference with h = 1e-4 is ~h^2/6 times the energy's fourth
 * derivatives, O(1) here: ~2e-9 relative, plus the gradient's round-off 1e-16 / h = 1e-12; 1e-6
 * leaves a margin (measured: 2.6e-8 for z, 3.3e-10 for the strains). */
static void test_blocks_are_flat_hessians(void **state)
{
    (void)state;
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(8), (pk_impurities){PK_IMP_NONE, 0, 0, 0, 0},
                           0.0, 1.0, 0.05);
    size_t n = pk_model_n_dof(m), nn = pk_model_n_nodes(m);
    pk_err err;
    pk_precond_opts po = pk_precond_opts_default();
    pk_precond *p = pk_precond_create(m, &po, &err);
    assert_non_null(p);
    pk_evaluator *ev = pk_evaluator_create(m, &err);
    double *x0 = malloc(n * sizeof *x0), *x = malloc(n * sizeof *x), *v = calloc(n, sizeof *v),
           *pv = malloc(n * sizeof *pv), *gp = malloc(n * sizeof *gp), *gm = malloc(n * sizeof *gm);
    pk_model_reference_state(m, x0);
    uint64_t seed = 11;
    const double h = 1e-4;
    for (int which = 0; which < 2; which++) {
        memset(v, 0, n * sizeof *v);
        if (which == 0)
            for (size_t i = 0; i < nn; i++)
                v[3 * i + 2] = tu_rand(&seed);
        else
            for (int c = 0; c < 3; c++)
                v[3 * nn + c] = tu_rand(&seed);
        for (size_t i = 0; i < n; i++)
            x[i] = x0[i] + h * v[i];
        pk_energy_eval(ev, x, gp, NULL);
        for (size_t i = 0; i < n; i++)
            x[i] = x0[i] - h * v[i];
        pk_energy_eval(ev, x, gm, NULL);
        pk_precond_mult(p, v, pv);
        double c = po.shift * 1.0; /* shift * k */
        double scale = 0.0, dmax = 0.0;
        size_t lo = which == 0 ? 0 : 3 * nn, hi = which == 0 ? 3 * nn : n;
        for (size_t i = lo; i < hi; i++) {
            if (which == 0 && i % 3 != 2)
                continue;
            double fd = (gp[i] - gm[i]) / (2 * h), mine = pv[i] - c * v[i];
            scale = fmax(scale, fabs(fd));
            dmax = fmax(dmax, fabs(fd - mine));
        }
        assert_true(scale > 0.0);
        assert_true(dmax < 1e-6 * scale);
    }
    free(x0);
    free(x);
    free(v);
    free(pv);
    free(gp);
    free(gm);
    pk_evaluator_destroy(ev);
    pk_precond_destroy(p);
    pk_model_destroy(m);
}

/* Relax model m from pattern with method to 1e-10 (preconditioner defaults). */
static double relax_tol = 1e-10;

static double *relax_pattern(const pk_model *m, const char *pattern, pk_method method, int threads,
                             pk_relax_result *res)
{
    size_t n = pk_model_n_dof(m), ni = pk_model_n_impurities(m);
    double *x = malloc(n * sizeof *x);
    signed char *s = malloc(ni);
    pk_err err;
    pk_model_reference_state(m, x);
    if (pk_spins_parse(m, pattern, s, &err) != PK_OK)
        fail_msg("pattern %s: %s", pattern, err.msg);
    pk_spins_apply(m, s, 0.1, x);
    free(s);
    pk_relax_opts o = pk_relax_opts_default();
    o.method = method;
    o.grad_tol = relax_tol;
    o.threads = threads;
    if (pk_relax_precond(m, x, &o, NULL, res, &err) != PK_OK)
        fail_msg("pk_relax_precond %s: %s", pk_method_name(method), err.msg);
    if (!res->converged)
        fail_msg("%s on %s: %s after %ld evaluations", pk_method_name(method), pattern,
                 pk_stop_name(res->stop), res->evaluations);
    return x;
}

/* The four methods reach the same minimum from the same start: energies to 1e-12 relative (at
 * max |grad| 1e-10 each state is within ~1e-10 / lambda_min of the minimum, lambda_min >= ~1e-4
 * here, so the energy differs by ~g^2/lambda = 1e-16 of E ~ 1, far below 1e-12) and every node
 * within 1e-5 a0 (g / lambda_min = 1e-6, with a factor 10). Ferro, striped (R = 24) and zigzag
 * (R = 32: the zigzag pattern needs R divisible by 16) at gamma = 18, and near threshold: zigzag
 * at R = 32 and gamma = 1.02 * 15.0556, the zigzag pattern's threshold measured at R = 48
 * (docs/performance.md, Near threshold; pucker threshold --hex 48 --array 4,4 --eps 0.1 --pattern
 * zigzag). */
static void test_same_minimum(void **state)
{
    (void)state;
    struct {
        long R;
        const char *pattern;
        double gamma;
    } cases[] = {{24, "ferro", 18.0},
                 {24, "striped", 18.0},
                 {32, "zigzag", 18.0},
                 {32, "zigzag", 1.02 * 15.0556}};
    pk_method methods[4] = {PK_METHOD_FIRE, PK_METHOD_LBFGS, PK_METHOD_PLBFGS, PK_METHOD_PFIRE};
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        pk_model *m = array_model(cases[c].R, 0.1, cases[c].gamma);
        size_t n = pk_model_n_dof(m), nn = pk_model_n_nodes(m);
        pk_relax_result r0, r;
        double *x0 = relax_pattern(m, cases[c].pattern, methods[0], 1, &r0);
        for (int k = 1; k < 4; k++) {
            double *x = relax_pattern(m, cases[c].pattern, methods[k], 1, &r);
            assert_close(r.energy, r0.energy, 1e-12, 0.0);
            double dz = 0.0;
            for (size_t i = 0; i < 3 * nn; i++)
                dz = fmax(dz, fabs(x[i] - x0[i]));
            if (!(dz < 1e-5))
                fail_msg("%s %s R %ld: states differ by %g", pk_method_name(methods[k]),
                         cases[c].pattern, cases[c].R, dz);
            (void)n;
            free(x);
        }
        free(x0);
        pk_model_destroy(m);
    }
}

/* --threads 1 and 2 give the same bits (the evaluator's sums are per strip in a fixed order; the
 * preconditioned methods' own vector work and CHOLMOD's solves run on the calling thread), and so
 * do one and two OpenBLAS threads (precond.c runs CHOLMOD with one; without that, pfire at R = 96
 * took 201 evaluations with two and 228 with one; at this size OpenBLAS may not thread at all, so
 * here it guards the property rather than reproducing that case). */
/* On the committed catalogs' settings (catalog/README.md: eps = 0.1, k = 1, from dz = 0.1 to max
 * gradient 1e-9 over nodes and cell; the tri (4,4) catalogs at gamma = 20 and 40 in the R = 16
 * domain, the tri (2,2) ones at gamma = 23 in R = 8) plbfgs, whose preconditioner uses the FFT
 * there, reaches FIRE's and L-BFGS's minima: energies to 1e-12 relative (the issue's
 * requirement; an error of the gradient g in a mode of stiffness lambda costs g^2 / lambda, below
 * 1e-14 of these energies at g = 1e-9) and the same verdict of the Hessian test (is_minimum and
 * index), with one and two threads giving the same bits. */
static void test_catalog_settings(void **state)
{
    (void)state;
    struct {
        long R, a;
        const char *pattern;
        double gamma;
    } cases[] = {{16, 4, "ferro", 20.0},  {16, 4, "striped", 20.0}, {16, 4, "zigzag", 20.0},
                 {16, 4, "zigzag", 40.0}, {16, 4, "striped", 40.0}, {8, 2, "ferro", 23.0},
                 {8, 2, "striped", 23.0}};
    pk_method methods[3] = {PK_METHOD_PLBFGS, PK_METHOD_FIRE, PK_METHOD_LBFGS};
    relax_tol = 1e-9;
    pk_err err;
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        double kt =
            pk_kappa_tilde_for_gamma(PK_LATTICE_TRI, 0.1, 1.0, cases[c].gamma, PK_OMEGA0_LINEAR);
        pk_model *m =
            tu_model(PK_LATTICE_TRI, pk_cell_hex(cases[c].R),
                     (pk_impurities){PK_IMP_ARRAY, cases[c].a, cases[c].a, 0, NULL}, 0.1, 1.0, kt);
        size_t n = pk_model_n_dof(m);
        pk_hessian *h = pk_hessian_create(m, &err);
        assert_non_null(h);
        pk_hessian_opts ho = pk_hessian_opts_default();
        double e0 = 0.0;
        int min0 = -1;
        long idx0 = -2;
        for (int k = 0; k < 3; k++) {
            pk_relax_result r;
            double *x = relax_pattern(m, cases[c].pattern, methods[k], 1, &r);
            pk_hessian_result hr;
            assert_int_equal(pk_hessian_check(h, x, &ho, &hr, NULL, NULL, &err), PK_OK);
            if (k == 0) {
                e0 = r.energy;
                min0 = hr.is_minimum;
                idx0 = hr.index;
                pk_relax_result r2;
                double *x2 = relax_pattern(m, cases[c].pattern, methods[k], 2, &r2);
                assert_memory_equal(x, x2, n * sizeof *x);
                free(x2);
            } else {
                if (!(fabs(r.energy - e0) <= 1e-12 * fabs(e0)))
                    fail_msg("%s %s gamma %g: energy %.15g against plbfgs %.15g",
                             pk_method_name(methods[k]), cases[c].pattern, cases[c].gamma, r.energy,
                             e0);
                assert_int_equal(hr.is_minimum, min0);
                assert_int_equal(hr.index, idx0);
            }
            free(x);
        }
        pk_hessian_destroy(h);
        pk_model_destroy(m);
    }
    relax_tol = 1e-10;
}

static void test_threads_same_bits(void **state)
{
    (void)state;
    pk_model *m = array_model(24, 0.1, 18.0);
    size_t n = pk_model_n_dof(m);
    pk_method methods[2] = {PK_METHOD_PLBFGS, PK_METHOD_PFIRE};
    for (int k = 0; k < 2; k++) {
        pk_relax_result r1, r2;
        double *x1 = relax_pattern(m, "striped", methods[k], 1, &r1);
        double *x2 = relax_pattern(m, "striped", methods[k], 2, &r2);
        assert_int_equal(r1.evaluations, r2.evaluations);
        assert_memory_equal(x1, x2, n * sizeof *x1);
        assert_true(r1.energy == r2.energy);
        int prev = pk_blas_threads_set(2);
        double *x3 = relax_pattern(m, "striped", methods[k], 1, &r2);
        pk_blas_threads_set(1);
        double *x4 = relax_pattern(m, "striped", methods[k], 1, &r1);
        pk_blas_threads_set(prev);
        assert_int_equal(r1.evaluations, r2.evaluations);
        assert_memory_equal(x3, x4, n * sizeof *x3);
        assert_memory_equal(x1, x3, n * sizeof *x1);
        free(x1);
        free(x2);
        free(x3);
        free(x4);
    }
    pk_model_destroy(m);
}

/* A reused relaxer gives the same bits as a fresh one (the factor is kept between runs). */
static void test_reuse(void **state)
{
    (void)state;
    pk_model *m = array_model(16, 0.1, 18.0);
    size_t n = pk_model_n_dof(m), ni = pk_model_n_impurities(m);
    pk_relax_opts o = pk_relax_opts_default();
    o.method = PK_METHOD_PLBFGS;
    pk_err err;
    pk_relaxer *r = pk_precond_relaxer_create(m, &o, NULL, &err);
    assert_non_null(r);
    double *x = malloc(n * sizeof *x), *y = malloc(n * sizeof *y);
    signed char *s = malloc(ni);
    const char *pats[3] = {"ferro", "striped", "ferro"};
    pk_relax_result a, b;
    for (int t = 0; t < 3; t++) {
        pk_model_reference_state(m, x);
        assert_int_equal(pk_spins_parse(m, pats[t], s, &err), PK_OK);
        pk_spins_apply(m, s, 0.1, x);
        memcpy(y, x, n * sizeof *x);
        assert_int_equal(pk_relaxer_run(r, x, &a, &err), PK_OK);
        assert_int_equal(pk_relax_precond(m, y, &o, NULL, &b, &err), PK_OK);
        assert_true(a.converged);
        assert_memory_equal(x, y, n * sizeof *x);
        assert_int_equal(a.evaluations, b.evaluations);
    }
    free(x);
    free(y);
    free(s);
    pk_relaxer_destroy(r);
    pk_model_destroy(m);
}

/* The line search's accepted point satisfies its conditions, checked with energies and gradients
 * formed here: weak Wolfe (e(a) - e0 <= c1 a d0, or the approximate form, and g(a).d >= c2 d0),
 * along -P^-1 g from a buckled start, and along steepest descent with a first trial far too long
 * (1e3 times the node displacement limit of FIRE's step: the search must shorten it) and far too
 * short (1e-6: it must lengthen it). */
static void test_line_search(void **state)
{
    (void)state;
    pk_model *m = array_model(16, 0.1, 18.0);
    size_t n = pk_model_n_dof(m);
    pk_relax_opts o = pk_relax_opts_default();
    o.method = PK_METHOD_PLBFGS;
    pk_err err;
    pk_relaxer *r = pk_precond_relaxer_create(m, &o, NULL, &err);
    assert_non_null(r);
    pk_precond *p = pk_precond_create(m, NULL, &err);
    pk_evaluator *ev = pk_evaluator_create(m, &err);
    double *x = tu_perturbed_state(m, 0.05, 0.01, 3);
    double *g = malloc(n * sizeof *g), *d = malloc(n * sizeof *d), *xt = malloc(n * sizeof *xt),
           *gt = malloc(n * sizeof *gt), *g2 = malloc(n * sizeof *g2);
    double e0 = pk_energy_eval(ev, x, g, NULL);
    for (int t = 0; t < 3; t++) {
        double a0 = 1.0;
        if (t == 0) {
            assert_int_equal(pk_precond_solve(p, g, d, &err), PK_OK);
            for (size_t i = 0; i < n; i++)
                d[i] = -d[i];
        } else {
            double gmax = max_abs(g, n);
            for (size_t i = 0; i < n; i++)
                d[i] = -g[i] / gmax;
            a0 = t == 1 ? 100.0 : 1e-6;
        }
        double d0 = dotp(g, d, n), et, alpha;
        assert_true(d0 < 0.0);
        r->evals = 0;
        int ls = relax_line_search(r, x, e0, d, d0, a0, xt, gt, &et, &alpha);
        assert_int_equal(ls, LS_OK);
        for (size_t i = 0; i < n; i++)
            assert_true(xt[i] == x[i] + alpha * d[i]);
        double e = pk_energy_eval(ev, xt, g2, NULL);
        assert_true(e == et);
        double da = dotp(g2, d, n);
        int armijo = e - e0 <= LS_C1 * alpha * d0 ||
                     (e - e0 <= LS_EPS_F * fabs(e0) && da <= (1.0 - 2.0 * LS_C1) * -d0);
        assert_true(armijo);
        assert_true(da >= LS_C2 * d0);
        assert_true(e < e0);
        if (t == 1)
            assert_true(alpha < a0);
        if (t == 2)
            assert_true(alpha > a0);
    }
    free(x);
    free(g);
    free(d);
    free(xt);
    free(gt);
    free(g2);
    pk_evaluator_destroy(ev);
    pk_precond_destroy(p);
    pk_relaxer_destroy(r);
    pk_model_destroy(m);
}

/* A caller's preconditioner through the interface: a failing solve stops the run with its error;
 * a diagonal P (k per node coordinate, the cell's stiffness ~k N per strain) still converges. */
typedef struct {
    int fail;
    size_t nn;
} diag_ctx;

static int diag_solve(void *ctx, const double *in, double *out, pk_err *err)
{
    diag_ctx *c = ctx;
    if (c->fail)
        return pk_err_set(err, PK_ENUMERIC, "test preconditioner failed");
    for (size_t i = 0; i < 3 * c->nn; i++)
        out[i] = in[i];
    for (size_t i = 3 * c->nn; i < 3 * c->nn + 3; i++)
        out[i] = in[i] / (double)c->nn;
    return PK_OK;
}

static void test_interface_and_errors(void **state)
{
    (void)state;
    pk_model *m = array_model(16, 0.1, 18.0);
    size_t n = pk_model_n_dof(m);
    pk_err err;
    pk_relax_opts o = pk_relax_opts_default();
    o.method = PK_METHOD_PLBFGS;
    double *x = tu_perturbed_state(m, 0.05, 0.0, 5);
    pk_relax_result res;
    /* no preconditioner */
    assert_int_equal(pk_relax(m, x, &o, &res, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "needs a preconditioner"));
    pk_relaxer *r = pk_relaxer_create(m, &o, &err);
    assert_non_null(r);
    assert_int_equal(pk_relaxer_set_precond(r, NULL, &err), PK_EINVAL);
    pk_precond_ops bad = {NULL, NULL, NULL};
    assert_int_equal(pk_relaxer_set_precond(r, &bad, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "solve"));
    diag_ctx dc = {1, pk_model_n_nodes(m)};
    pk_precond_ops ops = {diag_solve, NULL, &dc};
    assert_int_equal(pk_relaxer_set_precond(r, &ops, &err), PK_OK);
    assert_int_equal(pk_relaxer_run(r, x, &res, &err), PK_ENUMERIC);
    assert_non_null(strstr(err.msg, "test preconditioner failed"));
    dc.fail = 0;
    assert_int_equal(pk_relaxer_run(r, x, &res, &err), PK_OK);
    assert_true(res.converged);
    assert_true(res.max_grad < 1e-9); /* the default tolerance of the relaxer */
    pk_relaxer_destroy(r);
    /* options */
    pk_precond_opts po = pk_precond_opts_default();
    double shifts[3] = {0.0, -1.0, NAN};
    for (int i = 0; i < 3; i++) {
        po.shift = shifts[i];
        assert_int_equal(pk_precond_opts_check(&po, &err), PK_EINVAL);
        assert_non_null(strstr(err.msg, "shift"));
        assert_null(pk_precond_create(m, &po, &err));
    }
    po = pk_precond_opts_default();
    po.kind = (pk_precond_kind)7;
    assert_int_equal(pk_precond_opts_check(&po, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "kind 7"));
    assert_null(pk_precond_create(NULL, NULL, &err));
    assert_non_null(strstr(err.msg, "NULL model"));
    pk_precond_kind kind;
    assert_int_equal(pk_precond_kind_parse("bogus", &kind, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "'bogus'"));
    assert_int_equal(pk_precond_kind_parse("laplace", &kind, &err), PK_OK);
    assert_int_equal(kind, PK_PRECOND_LAPLACE);
    assert_string_equal(pk_precond_kind_name(PK_PRECOND_FLAT), "flat");
    pk_method meth;
    assert_int_equal(pk_method_parse("pfire", &meth, &err), PK_OK);
    assert_int_equal(meth, PK_METHOD_PFIRE);
    assert_string_equal(pk_method_name(PK_METHOD_PLBFGS), "plbfgs");
    assert_int_equal(pk_method_parse("plbgfs", &meth, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "plbfgs or pfire"));
    o = pk_relax_opts_default();
    o.method = PK_METHOD_PLBFGS;
    o.plbfgs_storage = 0;
    assert_int_equal(pk_relax_opts_check(&o, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "plbfgs_storage"));
    o = pk_relax_opts_default();
    o.method = PK_METHOD_PLBFGS;
    o.plbfgs_max_step = 0.0;
    assert_int_equal(pk_relax_opts_check(&o, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "plbfgs_max_step"));
    o = pk_relax_opts_default();
    o.method = PK_METHOD_PLBFGS;
    o.pfire_dt = -1.0;
    assert_int_equal(pk_relax_opts_check(&o, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "pfire_dt"));
    free(x);
    (void)n;
    pk_model_destroy(m);
}

/* The CLI: --method plbfgs converges and reports its method; a bad --precond is named. */
static void test_cli(void **state)
{
    (void)state;
    char out[65536];
    int rc = tu_run_cli_stdout("relax --hex 16 --array 4,4 --gamma 18 --pattern striped --tol "
                               "1e-10 --method plbfgs --json --quiet",
                               out, sizeof out);
    assert_int_equal(rc, 0);
    json_t *j = tu_json_parse(out);
    assert_string_equal(json_string_value(json_object_get(j, "method")), "plbfgs");
    assert_true(tu_json_num(j, "max_grad") < 1e-10);
    json_decref(j);
    rc = tu_run_cli("relax --hex 16 --array 4,4 --method plbfgs --precond bogus", out, sizeof out);
    assert_int_equal(rc, 2);
    assert_non_null(strstr(out, "--precond: unknown preconditioner 'bogus'"));
    rc =
        tu_run_cli("relax --hex 16 --array 4,4 --method plbfgs --precond-shift 0", out, sizeof out);
    assert_int_equal(rc, 2);
    assert_non_null(strstr(out, "precond-shift"));
}

/* -- the preconditioned band (landscape.h PK_NEB_PFIRE) -- */

/* One band from x_from to x_to with the given method (other options default, fix_cell as
 * given); it must end on a proved index-1 saddle (issue 13's max |grad| 1e-10). The band is the
 * caller's. */
static pk_neb *proved_band(const pk_model *m, const double *x_from, const double *x_to,
                           pk_neb_method method, int fix_cell, pk_neb_result *nr)
{
    pk_err err = {0, ""};
    pk_neb_opts no = pk_neb_opts_default();
    no.method = method;
    no.fix_cell = fix_cell;
    pk_neb *b = pk_neb_create(m, &no, &err);
    if (!b)
        fail_msg("pk_neb_create (%s): %s", pk_neb_method_name(method), err.msg);
    if (pk_neb_run(b, x_from, x_to, nr, &err) != PK_OK)
        fail_msg("neb (%s): %s", pk_neb_method_name(method), err.msg);
    assert_int_equal(nr->status, PK_LANDSCAPE_SADDLE);
    assert_int_equal(nr->saddle.index, 1);
    assert_true(nr->saddle.index_exact);
    assert_true(nr->saddle.max_grad <= 1e-10); /* issue 13's convergence criterion */
    assert_true(nr->band_converged);
    return b;
}

/* The single impurity at R = 6 (test_landscape.c's model): up and down are mirror images and
 * the saddle between them is the flat state by the z -> -z symmetry, so both bands must end on
 * the flat state's energy (relaxed apart, in the plane and then in 3D) and on one point.
 * Tolerances: issue 13's 1e-9 relative on saddle energies; positions to 1e-6 (Newton stops at
 * |g| <= 1e-10 on a point whose softest stiffness is ~1e-3: |dx| ~ 1e-7). */
static void test_neb_pfire_r6(void **state)
{
    (void)state;
    pk_impurities imp = {PK_IMP_SINGLE, 0, 0, 0, NULL};
    /* test_landscape.c's KT_R6 */
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(6), imp, 0.1, 1.0, 0.015169399110511);
    const signed char up = 1;
    double e_up, e_down, e_flat;
    double *x_up = tu_relaxed(m, &up, 0.1, 0, 1e-11, &e_up);
    double *x_down = tu_relaxed(m, &up, -0.1, 0, 1e-11, &e_down);
    double *x_flat = tu_relaxed(m, &up, 0.0, 2, 1e-11, &e_flat);
    assert_true(e_flat > e_up + 1e-3); /* the test data: the flat state lies above */
    pk_neb_result nf, np;
    pk_neb *bf = proved_band(m, x_up, x_down, PK_NEB_FIRE, 0, &nf);
    pk_neb *bp = proved_band(m, x_up, x_down, PK_NEB_PFIRE, 0, &np);
    assert_close(nf.saddle.energy, e_flat, 1e-9, 0.0);
    assert_close(np.saddle.energy, e_flat, 1e-9, 0.0);
    assert_close(np.saddle.energy, nf.saddle.energy, 1e-9, 0.0);
    assert_true(lsc_distance(pk_model_n_nodes(m), pk_neb_saddle(bp), pk_neb_saddle(bf)) < 1e-6);
    /* a rerun of the same object gives the same bits */
    pk_neb_result again;
    pk_err err = {0, ""};
    double *keep = malloc(pk_model_n_dof(m) * sizeof *keep);
    assert_non_null(keep);
    memcpy(keep, pk_neb_saddle(bp), pk_model_n_dof(m) * sizeof *keep);
    assert_int_equal(pk_neb_run(bp, x_up, x_down, &again, &err), PK_OK);
    assert_memory_equal(keep, pk_neb_saddle(bp), pk_model_n_dof(m) * sizeof *keep);
    assert_int_equal(again.band_iterations, np.band_iterations);
    free(keep);
    pk_neb_destroy(bf);
    pk_neb_destroy(bp);
    free(x_up);
    free(x_down);
    free(x_flat);
    pk_model_destroy(m);
}

/* The zigzag (4,4) array on R = 16 at gamma = 40 (test_landscape.c's two-saddle case), fixed
 * cell: from the zigzag minimum to the minimum of its first impurity flipped. The plain band
 * climbs onto the ridge point of index 2 there and leaves it (the escape); both bands must end
 * on the same proved saddle. Tolerances as above. */
static void test_neb_pfire_r16_zigzag(void **state)
{
    (void)state;
    pk_model *m = array_model(16, 0.1, 40.0);
    pk_err err = {0, ""};
    size_t n = pk_model_n_dof(m), ni = pk_model_n_impurities(m);
    double *xa = malloc(n * sizeof *xa), *xb = malloc(n * sizeof *xb);
    signed char *sp = malloc(ni + 1);
    assert_non_null(xa);
    assert_non_null(xb);
    assert_non_null(sp);
    assert_int_equal(pk_spins_parse(m, "zigzag", sp, &err), PK_OK);
    pk_hessian *h = pk_hessian_create(m, &err);
    assert_non_null(h);
    /* the endpoints: FIRE to 1e-9, then Newton (as the path command); the second one in the
     * first one's cell, so that the cell can stay fixed */
    for (int k = 0; k < 2; k++) {
        double *x = k == 0 ? xa : xb;
        pk_model_reference_state(m, x);
        if (k == 1) {
            sp[0] = (signed char)-sp[0];
            size_t nn = pk_model_n_nodes(m);
            for (int c = 0; c < 3; c++)
                x[3 * nn + c] = xa[3 * nn + c];
        }
        pk_spins_apply(m, sp, 0.1, x);
        pk_relax_opts ro = pk_relax_opts_default();
        ro.fix_cell = k == 1;
        pk_relax_result rr;
        assert_int_equal(pk_relax(m, x, &ro, &rr, &err), PK_OK);
        assert_true(rr.converged);
        pk_newton_opts nwo = pk_newton_opts_default();
        nwo.fix_cell = k == 1;
        pk_newton_result nwr;
        assert_int_equal(pk_hessian_newton(h, x, &nwo, &nwr, &err), PK_OK);
        assert_true(nwr.converged);
    }
    pk_hessian_destroy(h);
    pk_neb_result nf, np;
    pk_neb *bf = proved_band(m, xa, xb, PK_NEB_FIRE, 1, &nf);
    pk_neb *bp = proved_band(m, xa, xb, PK_NEB_PFIRE, 1, &np);
    assert_close(np.saddle.energy, nf.saddle.energy, 1e-9, 0.0);
    assert_true(lsc_distance(pk_model_n_nodes(m), pk_neb_saddle(bp), pk_neb_saddle(bf)) < 1e-6);
    assert_true(np.saddle.energy > np.energy_from && np.saddle.energy > np.energy_to);
    pk_neb_destroy(bf);
    pk_neb_destroy(bp);
    free(sp);
    free(xa);
    free(xb);
    pk_model_destroy(m);
}

/* The band method's names and checks. */
static void test_neb_method_errors(void **state)
{
    (void)state;
    pk_err err = {0, ""};
    pk_neb_method mth = PK_NEB_FIRE;
    assert_int_equal(pk_neb_method_parse("pfire", &mth, &err), PK_OK);
    assert_int_equal(mth, PK_NEB_PFIRE);
    assert_string_equal(pk_neb_method_name(PK_NEB_PFIRE), "pfire");
    assert_string_equal(pk_neb_method_name(PK_NEB_FIRE), "fire");
    assert_int_equal(pk_neb_method_parse("plbfgs", &mth, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "'plbfgs'"));
    pk_neb_opts no = pk_neb_opts_default();
    assert_int_equal(no.method, PK_NEB_FIRE); /* the plain band stays the default */
    no.method = (pk_neb_method)7;
    assert_int_equal(pk_neb_opts_check(&no, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "band method 7"));
    no = pk_neb_opts_default();
    no.method = PK_NEB_PFIRE;
    no.pfire_dt = -1.0;
    assert_int_equal(pk_neb_opts_check(&no, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "pfire_dt"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_spd),
        cmocka_unit_test(test_fft_matches_cholmod),
        cmocka_unit_test(test_blocks_are_flat_hessians),
        cmocka_unit_test(test_same_minimum),
        cmocka_unit_test(test_catalog_settings),
        cmocka_unit_test(test_threads_same_bits),
        cmocka_unit_test(test_reuse),
        cmocka_unit_test(test_line_search),
        cmocka_unit_test(test_interface_and_errors),
        cmocka_unit_test(test_cli),
        cmocka_unit_test(test_neb_pfire_r6),
        cmocka_unit_test(test_neb_pfire_r16_zigzag),
        cmocka_unit_test(test_neb_method_errors),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
