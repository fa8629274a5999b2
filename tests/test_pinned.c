/* Physics pinned to numbers the program does not produce itself: the paper's extrapolated
 * thresholds, the elastic constants of the spring networks from energies, the Hessian proof
 * against a dense eigen-solve of a finite-difference Hessian on states where the strain border
 * decides, per-impurity energies against the total, the coupling fit against brute-force refits
 * and duplicated rows, and annealing that neither drifts nor spins. */
#include "testutil.h"
#include "util/dense_internal.h"

#include <lapacke.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* -- helpers -- */

/* Eigenvalues (ascending) of the symmetric n x n matrix H (row-major, not modified). */
static void dense_eigenvalues(int n, const double *H, double *w)
{
    double *a = malloc((size_t)n * (size_t)n * sizeof *a);
    assert_non_null(a);
    memcpy(a, H, (size_t)n * (size_t)n * sizeof *a);
    assert_int_equal(LAPACKE_dsyev(LAPACK_ROW_MAJOR, 'N', 'U', n, a, n, w), 0);
    free(a);
}

/* Hessian of the energy at x by central differences of the analytic gradient, symmetrised
 * (n_dof x n_dof, row-major, caller frees). */
static double *fd_hessian(const pk_model *m, double *x, double h)
{
    size_t nd = pk_model_n_dof(m);
    pk_evaluator *ev = pk_evaluator_create(m, NULL);
    assert_non_null(ev);
    double *H = malloc(nd * nd * sizeof *H), *gp = malloc(nd * sizeof *gp);
    double *gm = malloc(nd * sizeof *gm);
    assert_true(H && gp && gm);
    for (size_t j = 0; j < nd; j++) {
        double x0 = x[j];
        x[j] = x0 + h;
        pk_energy_eval(ev, x, gp, NULL);
        x[j] = x0 - h;
        pk_energy_eval(ev, x, gm, NULL);
        x[j] = x0;
        for (size_t i = 0; i < nd; i++)
            H[i * nd + j] = (gp[i] - gm[i]) / (2.0 * h);
    }
    for (size_t i = 0; i < nd; i++)
        for (size_t j = 0; j < i; j++)
            H[i * nd + j] = H[j * nd + i] = 0.5 * (H[i * nd + j] + H[j * nd + i]);
    pk_evaluator_destroy(ev);
    free(gp);
    free(gm);
    return H;
}

/* Least squares y = a + b/R by the normal equations (the paper's extrapolation). */
static double inverse_R_intercept(const double *R, const double *y, size_t n)
{
    double s1 = 0, sx = 0, sxx = 0, sy = 0, sxy = 0;
    for (size_t i = 0; i < n; i++) {
        double u = 1.0 / R[i];
        s1 += 1, sx += u, sxx += u * u, sy += y[i], sxy += u * y[i];
    }
    return (sxx * sy - sx * sxy) / (s1 * sxx - sx * sx);
}

/* -- gamma_c against the paper -- */

/* Figs. vl and vlsq of the paper: a single impurity at eps = 0.05, gamma changed through kappa,
 * R = 5..40 (triangular host, hexagonal domains) and 5..30 (square host), extrapolated linearly
 * in 1/R to 13.3 and 10.4. Each gamma_c must also be the paper's gamma = Y*Omega0/kappa of the
 * reported kappa_tilde_c with Y, kappa and the linearised Omega0 written out here. */
static void test_gamma_c_paper(void **state)
{
    (void)state;
    struct {
        pk_lattice_kind kind;
        long r_max;
        double gamma_inf;
        double young, kappa_per_kt, omega0_per_eps; /* Y/k, kappa/kt, Omega0/eps (a0 = 1) */
    } hosts[] = {
        /* triangular network: Y = 2k/sqrt(3), kappa = sqrt(3)/2 kt, Omega0 = 2 sqrt(3) eps */
        {PK_LATTICE_TRI, 40, 13.3, 2.0 / sqrt(3.0), sqrt(3.0) / 2.0, 2.0 * sqrt(3.0)},
        /* square network with diagonals (Sec. V.A): Y = 4k/3, kappa = kt, Omega0 = 4 eps */
        {PK_LATTICE_SQUARE, 30, 10.4, 4.0 / 3.0, 1.0, 4.0},
    };
    for (size_t hi = 0; hi < 2; hi++) {
        long R[8];
        double Rd[8], g[8];
        size_t n = 0;
        for (long r = 5; r <= hosts[hi].r_max; r += 5, n++)
            R[n] = r, Rd[n] = (double)r;
        pk_params p = {0.05, 1.0, 1.0};
        pk_threshold_opts o = pk_threshold_opts_default();
        pk_threshold_result res[8];
        pk_err err;
        if (pk_threshold_scan_R(hosts[hi].kind, &p, R, n, &o, res, &err) != PK_OK)
            fail_msg("pk_threshold_scan_R: %s", err.msg);
        for (size_t i = 0; i < n; i++) {
            assert_true(res[i].has_threshold);
            double want = hosts[hi].young * p.k * hosts[hi].omega0_per_eps * p.eps /
                          (hosts[hi].kappa_per_kt * res[i].kappa_tilde_c);
            /* the same number through two algebraically equal formulas: round-off only */
            assert_close(res[i].gamma_c, want, 1e-12, 0);
            g[i] = want;
        }
        /* the paper quotes the extrapolations to +-0.1 */
        assert_close(inverse_R_intercept(Rd, g, n), hosts[hi].gamma_inf, 0, 0.1);
    }
}

/* The gamma <-> kappa_tilde maps and the continuum moduli of the model, against the elastic
 * constants measured from the energy of an impurity-free sheet under uniform strain: for an
 * isotropic sheet W = lambda/2 (e0 + e1)^2 + mu (e0^2 + e1^2 + 2 e2^2) per area, so
 * W_00 = lambda + 2 mu, W_01 = lambda and Y = (W_00^2 - W_01^2) / W_00. */
static void test_moduli_and_gamma_maps(void **state)
{
    (void)state;
    struct {
        pk_lattice_kind kind;
        pk_cell cell;
        double site_area; /* a0^2 per node */
    } hosts[] = {{PK_LATTICE_TRI, pk_cell_hex(3), sqrt(3.0) / 2.0},
                 {PK_LATTICE_SQUARE, pk_cell_square(2), 1.0}};
    for (size_t hi = 0; hi < 2; hi++) {
        pk_impurities none = {0};
        none.kind = PK_IMP_NONE;
        double k = 1.7;
        pk_model *m = tu_model(hosts[hi].kind, hosts[hi].cell, none, 0.0, k, 0.0);
        size_t nn = pk_model_n_nodes(m), nd = pk_model_n_dof(m);
        double *x = malloc(nd * sizeof *x);
        assert_non_null(x);
        pk_model_reference_state(m, x);
        pk_evaluator *ev = pk_evaluator_create(m, NULL);
        double area = (double)nn * hosts[hi].site_area, h = 1e-4;
        /* W(e0, e1) at e2 = 0: second differences (exact up to O(h^2) of the quartic terms) */
        double W[3][3];
        for (int a = -1; a <= 1; a++)
            for (int b = -1; b <= 1; b++) {
                x[3 * nn] = a * h, x[3 * nn + 1] = b * h, x[3 * nn + 2] = 0.0;
                W[a + 1][b + 1] = pk_energy_eval(ev, x, NULL, NULL) / area;
            }
        double w00 = (W[2][1] - 2 * W[1][1] + W[0][1]) / (h * h);
        double w01 = (W[2][2] - W[2][0] - W[0][2] + W[0][0]) / (4 * h * h);
        double young = (w00 * w00 - w01 * w01) / w00;
        /* O(h^2) = 1e-8 relative truncation of the differences plus round-off 1e-16/h^2 */
        assert_close(pk_young_modulus(hosts[hi].kind, k), young, 1e-6, 0);
        /* gamma = Y*Omega0/kappa with the linearised Omega0, both ways */
        double eps = 0.07, kt = 0.31;
        double omega0 = hosts[hi].kind == PK_LATTICE_TRI ? 2.0 * sqrt(3.0) * eps : 4.0 * eps;
        double kappa = pk_kappa_continuum(hosts[hi].kind, kt);
        double gamma = young * omega0 / kappa;
        assert_close(pk_gamma_of(hosts[hi].kind, eps, k, kt, PK_OMEGA0_LINEAR), gamma, 1e-6, 0);
        assert_close(pk_kappa_tilde_for_gamma(hosts[hi].kind, eps, k, gamma, PK_OMEGA0_LINEAR), kt,
                     1e-6, 0);
        pk_evaluator_destroy(ev);
        free(x);
        pk_model_destroy(m);
    }
    /* the continuum bending rigidity of the triangular host: kappa = sqrt(3)/2 kt (paper Eq.
     * (discen) and Seung & Nelson) */
    assert_close(pk_kappa_continuum(PK_LATTICE_TRI, 2.0), sqrt(3.0), 1e-15, 0);
    assert_close(pk_kappa_continuum(PK_LATTICE_SQUARE, 2.0), 2.0, 1e-15, 0);
}

/* -- the Hessian proof where the strain border decides -- */

/* A single impurity in the R = 2 hexagonal domain, flat, its nodes relaxed in 2D at a fixed,
 * strongly compressed and sheared cell: the node block (one node fixed) is positive definite
 * but the full in-plane Hessian with the three strains is not (an unstable cell); at an
 * isotropic compression of 30 % the node block itself is unstable while the strain block alone
 * is stable (the reverse); at zero strain everything is stable. The dense eigen-solve of a
 * finite-difference Hessian decides each case independently of CHOLMOD and of the Schur
 * complement of src/stability/hessian.c. */
static void test_hessian_strain_border(void **state)
{
    (void)state;
    struct {
        double e[3];       /* cell strains exx, eyy, exy */
        int node_stable;   /* the node block is positive definite */
        int full_stable;   /* the bordered matrix is */
        int strain_stable; /* the 3x3 strain block alone is */
    } cases[] = {
        {{-0.45, -0.225, 0.05}, 1, 0, 1},
        {{-0.30, -0.30, 0.0}, 0, 0, 1},
        {{0.0, 0.0, 0.0}, 1, 1, 1},
    };
    pk_impurities one = {0};
    one.kind = PK_IMP_SINGLE;
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(2), one, 0.1, 1.0, 1.0);
    size_t nn = pk_model_n_nodes(m), nd = pk_model_n_dof(m);
    double *x = malloc(nd * sizeof *x);
    assert_non_null(x);
    /* in-plane variables without node 0's (the proof fixes node 0), then the strains */
    int n_in = 2 * (int)(nn - 1), n_full = n_in + 3;
    size_t *idx = malloc((size_t)n_full * sizeof *idx);
    double *F = malloc((size_t)n_full * (size_t)n_full * sizeof *F);
    double *A = malloc((size_t)n_in * (size_t)n_in * sizeof *A);
    double *wf = malloc((size_t)n_full * sizeof *wf), *wa = malloc((size_t)n_in * sizeof *wa);
    assert_true(idx && F && A && wf && wa);
    for (size_t i = 1, c = 0; i < nn; i++)
        idx[c++] = 3 * i, idx[c++] = 3 * i + 1;
    for (int c = 0; c < 3; c++)
        idx[n_in + c] = 3 * nn + (size_t)c;
    pk_hessian *h = pk_hessian_create(m, NULL);
    assert_non_null(h);
    for (size_t ci = 0; ci < sizeof cases / sizeof cases[0]; ci++) {
        pk_model_reference_state(m, x);
        for (int c = 0; c < 3; c++)
            x[3 * nn + (size_t)c] = cases[ci].e[c];
        pk_relax_opts ro = pk_relax_opts_default();
        ro.flat = 1;
        ro.fix_cell = 1;
        ro.grad_tol = 1e-10;
        pk_relax_result rr;
        pk_err err;
        if (pk_relax(m, x, &ro, &rr, &err) != PK_OK)
            fail_msg("pk_relax: %s", err.msg);
        assert_true(rr.converged);
        double *H = fd_hessian(m, x, 1e-5);
        for (int i = 0; i < n_full; i++)
            for (int j = 0; j < n_full; j++)
                F[i * n_full + j] = H[idx[i] * nd + idx[j]];
        for (int i = 0; i < n_in; i++)
            for (int j = 0; j < n_in; j++)
                A[i * n_in + j] = F[i * n_full + j];
        double C[9], wc[3];
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++)
                C[3 * i + j] = F[(n_in + i) * n_full + n_in + j];
        free(H);
        dense_eigenvalues(n_full, F, wf);
        dense_eigenvalues(n_in, A, wa);
        dense_eigenvalues(3, C, wc);
        /* the test data first: each case is what it claims, with margins far above the O(h^2)
         * = 1e-10 error of the differences (eigenvalues here are 1e-2..1e1) */
        assert_int_equal(wa[0] > 5e-3, cases[ci].node_stable);
        assert_int_equal(wa[0] < -5e-3, !cases[ci].node_stable);
        assert_int_equal(wf[0] > 5e-3, cases[ci].full_stable);
        assert_int_equal(wf[0] < -5e-3, !cases[ci].full_stable);
        assert_int_equal(wc[0] > 5e-3, cases[ci].strain_stable);
        long n_neg = 0;
        for (int i = 0; i < n_full; i++) {
            if (fabs(wf[i]) < 1e-6)
                fail_msg("case %zu: eigenvalue %g too close to zero to count", ci, wf[i]);
            n_neg += wf[i] < 0;
        }
        /* the library's proof and index, z frozen like the dense problem */
        pk_hessian_opts ho = pk_hessian_opts_default();
        ho.flat = 1;
        ho.n_eigen = 0;
        pk_hessian_result hr;
        if (pk_hessian_check(h, x, &ho, &hr, NULL, NULL, &err) != PK_OK)
            fail_msg("pk_hessian_check: %s", err.msg);
        if (hr.is_minimum != cases[ci].full_stable)
            fail_msg("case %zu: is_minimum %d, the dense Hessian's lowest eigenvalue is %g", ci,
                     hr.is_minimum, wf[0]);
        if (hr.index != n_neg && !(hr.index_is_estimate && !cases[ci].node_stable))
            fail_msg("case %zu: index %ld, the dense Hessian has %ld negative eigenvalues", ci,
                     hr.index, n_neg);
        assert_true(hr.index >= 1 || cases[ci].full_stable);
    }
    pk_hessian_destroy(h);
    free(idx);
    free(F);
    free(A);
    free(wf);
    free(wa);
    free(x);
    pk_model_destroy(m);
}

/* -- per-impurity energies -- */

/* pk_observe's per-impurity energies split each node's energy between the Wigner-Seitz cells
 * that own it, so they must add up to the total, stretching and bending separately, on any
 * state; and in the ferromagnetic (1,1)-symmetric case every impurity is equivalent, so each
 * gets 1/M of the total. */
static void test_impurity_energies_sum(void **state)
{
    (void)state;
    pk_impurities arr = {0};
    arr.kind = PK_IMP_ARRAY;
    arr.n = 4;
    arr.m = 4;
    /* square: (2,0) array in the R = 4 domain, 16 impurities; tri: (4,4) in R = 8, 4 */
    struct {
        pk_lattice_kind kind;
        pk_cell cell;
        long n, m;
    } cases[] = {{PK_LATTICE_TRI, pk_cell_hex(8), 4, 4},
                 {PK_LATTICE_SQUARE, pk_cell_square(4), 2, 0}};
    for (size_t ci = 0; ci < 2; ci++) {
        arr.n = cases[ci].n;
        arr.m = cases[ci].m;
        pk_model *m = tu_model(cases[ci].kind, cases[ci].cell, arr, 0.1, 1.0, 0.05);
        size_t ni = pk_model_n_impurities(m), nn = pk_model_n_nodes(m);
        assert_true(ni >= 4);
        pk_ws_cells *w = pk_ws_cells_create(m, NULL);
        assert_non_null(w);
        pk_evaluator *ev = pk_evaluator_create(m, NULL);
        double *es = malloc(ni * sizeof *es), *eb = malloc(ni * sizeof *eb);
        assert_true(es && eb);
        for (int trial = 0; trial < 2; trial++) {
            /* trial 0: a random state (z included); trial 1: every impurity lifted by the same
             * bump, a state with the array's full translation symmetry */
            double *x =
                tu_perturbed_state(m, trial == 0 ? 0.05 : 0.0, trial == 0 ? 0.02 : 0.0, 7 + ci);
            if (trial == 1) {
                for (size_t q = 0; q < ni; q++)
                    x[3 * pk_model_impurity_node(m, q) + 2] = 0.3;
                x[3 * nn] = 0.01;
            }
            pk_energy_parts parts;
            pk_energy_eval(ev, x, NULL, &parts);
            assert_true(parts.bend > 0.0 && parts.stretch > 0.0);
            pk_observables obs;
            pk_err err;
            if (pk_observe(m, w, x, &obs, NULL, es, eb, &err) != PK_OK)
                fail_msg("pk_observe: %s", err.msg);
            double ss = 0, sb = 0;
            for (size_t q = 0; q < ni; q++)
                ss += es[q], sb += eb[q];
            /* sums of a few hundred positive terms: round-off 1e-13 relative */
            assert_close(ss, parts.stretch, 1e-12, 0);
            assert_close(sb, parts.bend, 1e-12, 0);
            if (trial == 1)
                for (size_t q = 0; q < ni; q++) {
                    assert_close(es[q], parts.stretch / (double)ni, 1e-10, 0);
                    assert_close(eb[q], parts.bend / (double)ni, 1e-10, 0);
                }
            free(x);
        }
        free(es);
        free(eb);
        pk_evaluator_destroy(ev);
        pk_ws_cells_destroy(w);
        pk_model_destroy(m);
    }
}

/* -- the coupling fit -- */

/* Solve the p x p system M c = r (p <= 7) by Gaussian elimination with partial pivoting. */
static void solve_small(int p, double *M, double *r, double *c)
{
    for (int k = 0; k < p; k++) {
        int piv = k;
        for (int i = k + 1; i < p; i++)
            if (fabs(M[i * p + k]) > fabs(M[piv * p + k]))
                piv = i;
        for (int j = 0; j < p; j++) {
            double t = M[k * p + j];
            M[k * p + j] = M[piv * p + j];
            M[piv * p + j] = t;
        }
        double t = r[k];
        r[k] = r[piv];
        r[piv] = t;
        for (int i = k + 1; i < p; i++) {
            double f = M[i * p + k] / M[k * p + k];
            for (int j = k; j < p; j++)
                M[i * p + j] -= f * M[k * p + j];
            r[i] -= f * r[k];
        }
    }
    for (int k = p - 1; k >= 0; k--) {
        double s = r[k];
        for (int j = k + 1; j < p; j++)
            s -= M[k * p + j] * c[j];
        c[k] = s / M[k * p + k];
    }
}

/* Weighted least squares of e on (1, phi) by the normal equations, leaving out point `skip`
 * (-1 = none); w may be NULL. */
static void normal_fit(size_t n, size_t ns, const double *phi, const double *e, const double *w,
                       long skip, double *coef)
{
    int p = (int)ns + 1;
    double M[49] = {0}, r[7] = {0};
    for (size_t i = 0; i < n; i++) {
        if ((long)i == skip)
            continue;
        double row[7] = {1.0};
        for (size_t s = 0; s < ns; s++)
            row[1 + s] = phi[i * ns + s];
        double wi = w ? w[i] : 1.0;
        for (int a = 0; a < p; a++) {
            r[a] += wi * row[a] * e[i];
            for (int b = 0; b < p; b++)
                M[a * p + b] += wi * row[a] * row[b];
        }
    }
    solve_small(p, M, r, coef);
}

/* Leave-one-out residuals on noisy synthetic data against brute-force refits without each
 * point (normal equations, no pucker code), unweighted and weighted. */
static void test_fit_loo_brute_force(void **state)
{
    (void)state;
    enum { N = 25, NS = 3 };
    double phi[N * NS], e[N], w[N];
    uint64_t s = 42;
    for (size_t i = 0; i < N; i++) {
        for (size_t k = 0; k < NS; k++)
            phi[i * NS + k] = 3.0 * tu_rand(&s);
        e[i] = 0.5 - 0.2 * phi[i * NS] + 0.07 * phi[i * NS + 1] - 0.01 * phi[i * NS + 2] +
               0.03 * tu_rand(&s);
        w[i] = 0.5 + 1.5 * (tu_rand(&s) + 1.0);
    }
    pk_fit_opts o = pk_fit_opts_default();
    o.n_shells = NS;
    for (int weighted = 0; weighted < 2; weighted++) {
        const double *wp = weighted ? w : NULL;
        pk_fit_result res;
        double resid[N], loo[N];
        pk_err err;
        if (pk_fit_couplings(N, phi, e, wp, &o, &res, resid, loo, NULL, &err) != PK_OK)
            fail_msg("pk_fit_couplings: %s", err.msg);
        double coef[NS + 1];
        normal_fit(N, NS, phi, e, wp, -1, coef);
        /* SVD against normal equations on a well-conditioned design (cond ~ 10): 1e-12 */
        for (size_t j = 0; j <= NS; j++)
            assert_close(res.coef[j], coef[j], 1e-9, 1e-12);
        double loo2 = 0, wsum = 0;
        for (size_t i = 0; i < N; i++) {
            normal_fit(N, NS, phi, e, wp, (long)i, coef);
            double pred = coef[0];
            for (size_t k = 0; k < NS; k++)
                pred += coef[1 + k] * phi[i * NS + k];
            double want = e[i] - pred;
            /* the hat-matrix identity is exact: round-off of two solves, 1e-10 of ~0.03 */
            assert_close(loo[i], want, 1e-8, 1e-12);
            /* and it differs from the plain residual by far more than that */
            assert_true(fabs(loo[i] - resid[i]) > 1e-6 * fabs(resid[i]));
            double wi = wp ? wp[i] : 1.0;
            loo2 += wi * want * want;
            wsum += wi;
        }
        assert_close(res.loo_rms, sqrt(loo2 / wsum), 1e-8, 0);
    }
}

/* A point of integer weight w is the same as w copies of it: couplings, residual RMS and
 * standard errors' point estimates match the unweighted fit of the duplicated rows. */
static void test_fit_weights_duplicated_rows(void **state)
{
    (void)state;
    enum { N = 12, NS = 2 };
    double phi[N * NS], e[N], w[N];
    double dphi[6 * N * NS], de[6 * N];
    size_t nd = 0;
    uint64_t s = 9;
    for (size_t i = 0; i < N; i++) {
        phi[i * NS] = 2.0 * tu_rand(&s);
        phi[i * NS + 1] = 2.0 * tu_rand(&s);
        e[i] = 1.0 + 0.3 * phi[i * NS] - 0.1 * phi[i * NS + 1] + 0.05 * tu_rand(&s);
        w[i] = (double)(1 + i % 4);
        for (size_t c = 0; c < (size_t)w[i]; c++, nd++) {
            dphi[nd * NS] = phi[i * NS];
            dphi[nd * NS + 1] = phi[i * NS + 1];
            de[nd] = e[i];
        }
    }
    pk_fit_opts o = pk_fit_opts_default();
    o.n_shells = NS;
    pk_fit_result rw, rd;
    pk_err err;
    assert_int_equal(pk_fit_couplings(N, phi, e, w, &o, &rw, NULL, NULL, NULL, &err), PK_OK);
    assert_int_equal(pk_fit_couplings(nd, dphi, de, NULL, &o, &rd, NULL, NULL, NULL, &err), PK_OK);
    /* two least-squares solves of the same normal equations: round-off */
    for (size_t j = 0; j <= NS; j++)
        assert_close(rw.coef[j], rd.coef[j], 1e-10, 1e-13);
    assert_close(rw.rms_residual, rd.rms_residual, 1e-10, 0);
}

/* -- annealing neither drifts nor spins -- */

/* Rotation angle about z that best maps the reference in-plane positions onto those of x
 * (both centred): atan2(sum ref x r, sum ref . r); with flip_y, onto x with y -> -y (the
 * alignment's half-turn about x reflects the in-plane coordinates). */
static double inplane_angle(const double *ref, const double *x, size_t nn, int flip_y)
{
    double c[4] = {0, 0, 0, 0};
    for (size_t i = 0; i < nn; i++) {
        c[0] += ref[3 * i], c[1] += ref[3 * i + 1], c[2] += x[3 * i], c[3] += x[3 * i + 1];
    }
    for (int a = 0; a < 4; a++)
        c[a] /= (double)nn;
    double sc = 0, ss = 0;
    for (size_t i = 0; i < nn; i++) {
        double ax = ref[3 * i] - c[0], ay = ref[3 * i + 1] - c[1];
        double bx = x[3 * i] - c[2], by = (x[3 * i + 1] - c[3]) * (flip_y ? -1.0 : 1.0);
        sc += ax * bx + ay * by;
        ss += ax * by - ay * bx;
    }
    return atan2(ss, sc);
}

/* The Langevin kicks carry net momentum and angular momentum; pk_freesheet_anneal removes both
 * after every step, so the only rotation left at the end is that of the sheet's own shape
 * change (3e-4 rad here). The final alignment fixes the tilt and the centre of mass but not
 * the angle about z, which without the removal random-walks by ~sqrt(2 T t / (I friction))
 * ~ 0.1 rad for these parameters (I ~ 500, T = 1e-2, t ~ 100). The alignment may also turn the
 * sheet over (a half-turn about x, a reflection of the in-plane coordinates): the angle is the
 * smaller of those with and without that reflection. */
static void test_anneal_no_drift_no_spin(void **state)
{
    (void)state;
    pk_impurities one = {0};
    one.kind = PK_IMP_SINGLE;
    pk_params p = {0.1, 1.0, 0.05};
    pk_err err;
    pk_freesheet *s = pk_freesheet_create(4, &one, &p, &err);
    if (!s)
        fail_msg("pk_freesheet_create: %s", err.msg);
    size_t nn = pk_freesheet_n_nodes(s);
    double *ref = malloc(3 * nn * sizeof *ref), *x = malloc(3 * nn * sizeof *x);
    assert_true(ref && x);
    pk_freesheet_reference_state(s, ref);
    memcpy(x, ref, 3 * nn * sizeof *x);
    pk_freesheet_anneal_opts o = pk_freesheet_anneal_opts_default();
    o.steps = 1500;
    o.t0 = 1e-2;
    o.seed = 3;
    pk_freesheet_anneal_result res;
    if (pk_freesheet_anneal(s, x, &o, &res, &err) != PK_OK)
        fail_msg("pk_freesheet_anneal: %s", err.msg);
    double theta = fmin(fabs(inplane_angle(ref, x, nn, 0)), fabs(inplane_angle(ref, x, nn, 1)));
    print_message("annealed sheet turned by %.3g rad about z\n", theta);
    /* a fiftieth of the random walk's typical angle: the shape change alone stays below */
    if (!(theta < 2e-3))
        fail_msg("the annealed sheet turned by %g rad about z", theta);
    double cz[3] = {0, 0, 0};
    for (size_t i = 0; i < nn; i++)
        for (int a = 0; a < 3; a++)
            cz[a] += x[3 * i + a] / (double)nn;
    /* centre of mass at the origin after the alignment: round-off of a mean of O(1) terms */
    for (int a = 0; a < 3; a++)
        assert_close(cz[a], 0.0, 0, 1e-12);
    free(ref);
    free(x);
    pk_freesheet_destroy(s);
}

/* -- small pins: the cell area, an ill-conditioned least-squares solve, equipartition -- */

/* The area of the deformed cell is det(F) times the reference area, F = I + [[exx, exy],
 * [exy, eyy]]; the reference area is the number of nodes times sqrt(3)/2. */
static void test_cell_area(void **state)
{
    (void)state;
    pk_impurities one = {0};
    one.kind = PK_IMP_SINGLE;
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(3), one, 0.1, 1.0, 0.1);
    size_t nn = pk_model_n_nodes(m);
    double *x = tu_perturbed_state(m, 0.01, 0.0, 5);
    x[3 * nn] = 0.03, x[3 * nn + 1] = -0.02, x[3 * nn + 2] = 0.05;
    pk_ws_cells *w = pk_ws_cells_create(m, NULL);
    pk_observables obs;
    assert_int_equal(pk_observe(m, w, x, &obs, NULL, NULL, NULL, NULL), PK_OK);
    double a0 = (double)nn * sqrt(3.0) / 2.0, det = 1.03 * 0.98 - 0.05 * 0.05;
    assert_close(obs.ref_area, a0, 1e-14, 0); /* round-off */
    assert_close(obs.area, det * a0, 1e-14, 0);
    assert_close(obs.delta_area, (det - 1.0) * a0, 1e-12, 0);
    pk_ws_cells_destroy(w);
    free(x);
    pk_model_destroy(m);
}

/* A full-rank but ill-conditioned least-squares problem (condition ~ 1e7: the 8 x 4
 * Vandermonde matrix of t = 1.00 .. 1.07) with an exact solution: the default cut-off (machine
 * epsilon) keeps every singular value and recovers it; a cut-off above 1e-7 would drop one. */
static void test_dense_lstsq_ill_conditioned(void **state)
{
    (void)state;
    double a[32], b[8], want[4] = {1.0, -2.0, 0.5, 3.0}, x[4], sv[4];
    for (int i = 0; i < 8; i++) {
        double t = 1.0 + 0.01 * i, p = 1.0;
        b[i] = 0.0;
        for (int j = 0; j < 4; j++, p *= t) {
            a[4 * i + j] = p;
            b[i] += p * want[j];
        }
    }
    pk_dense_lstsq_info info;
    pk_err err;
    assert_int_equal(pk_dense_lstsq(8, 4, a, b, 0.0, x, sv, &info, &err), PK_OK);
    assert_int_equal(info.rank, 4);
    assert_true(sv[3] / sv[0] < 1e-6 && sv[3] / sv[0] > 1e-12); /* the test data */
    /* error ~ condition x epsilon ~ 1e-9 */
    for (int j = 0; j < 4; j++)
        assert_close(x[j], want[j], 0, 1e-6);
    assert_true(info.residual < 1e-10);
}

typedef struct {
    long n, cap;   /* snapshots kept, room for them */
    double *e, *t; /* energy and temperature of each */
} equi_ctx;

static void equi_progress(void *vctx, long step, long n_steps, double temperature, double energy)
{
    equi_ctx *c = vctx;
    if (c->n < c->cap && step > n_steps / 5 && step <= 4 * n_steps / 5) {
        c->e[c->n] = energy;
        c->t[c->n] = temperature;
        c->n++;
    }
}

/* Equipartition during the Langevin dynamics: in the middle of the schedule the potential energy
 * above the quenched minimum averages (n_dof - 6)/2 T (harmonic modes, the six rigid-body ones
 * carry none); the average over 600 snapshots has a statistical error of a few percent
 * (correlated snapshots of a quantity whose relative spread is sqrt(2/n_dof) ~ 10 %), the
 * anharmonicity at T = 1e-3 a few more: 20 % is a wide margin. A thermostat without noise gives
 * a cold sheet (ratio ~ 0). */
static void test_anneal_equipartition(void **state)
{
    (void)state;
    pk_impurities none = {0};
    none.kind = PK_IMP_NONE;
    pk_params p = {0.1, 1.0, 1.0};
    pk_err err;
    pk_freesheet *s = pk_freesheet_create(4, &none, &p, &err);
    if (!s)
        fail_msg("pk_freesheet_create: %s", err.msg);
    size_t nn = pk_freesheet_n_nodes(s);
    double *x = malloc(3 * nn * sizeof *x);
    assert_non_null(x);
    pk_freesheet_reference_state(s, x);
    pk_freesheet_anneal_opts o = pk_freesheet_anneal_opts_default();
    o.steps = 6000;
    o.t0 = 2e-3;
    o.dz0 = 0.0;
    o.seed = 11;
    o.progress_every = 6;
    equi_ctx c = {0};
    c.cap = 1000;
    c.e = malloc((size_t)c.cap * sizeof *c.e);
    c.t = malloc((size_t)c.cap * sizeof *c.t);
    assert_true(c.e && c.t);
    o.progress = equi_progress;
    o.progress_ctx = &c;
    pk_freesheet_anneal_result res;
    if (pk_freesheet_anneal(s, x, &o, &res, &err) != PK_OK)
        fail_msg("pk_freesheet_anneal: %s", err.msg);
    /* the impurity-free sheet's minimum is the flat sheet, energy 0 */
    assert_close(res.quench.energy, 0.0, 0, 1e-12);
    double ratio = 0.0;
    for (long i = 0; i < c.n; i++)
        ratio += (c.e[i] - res.quench.energy) / (0.5 * (double)(3 * nn - 6) * c.t[i]);
    ratio /= (double)c.n;
    print_message("potential energy / ((n_dof - 6) T / 2) = %.3f over %ld snapshots\n", ratio, c.n);
    assert_true(c.n >= 500);
    assert_close(ratio, 1.0, 0, 0.2);
    free(c.e);
    free(c.t);
    free(x);
    pk_freesheet_destroy(s);
}

/* Rest lengths by the rule of docs/model.md, counted here from the impurity ends of each bond:
 * a0 (1 + eps n) for a host bond with n impurity ends (triangular host, square short bonds),
 * sqrt(l_i^2 + l_j^2) for a square diagonal, l = 1 + eps at an impurity end, else 1. The
 * impurities are neighbours, so bonds with two impurity ends exist. */
static void test_rest_lengths_adjacent_impurities(void **state)
{
    (void)state;
    const long tri_sites[] = {0, 0, 1, 0}, sq_sites[] = {0, 0, 1, 1};
    struct {
        pk_lattice_kind kind;
        pk_cell cell;
        const long *sites;
    } cases[] = {{PK_LATTICE_TRI, pk_cell_hex(3), tri_sites},
                 {PK_LATTICE_SQUARE, pk_cell_square(2), sq_sites}};
    double eps = 0.1;
    for (size_t ci = 0; ci < 2; ci++) {
        pk_impurities imp = {0};
        imp.kind = PK_IMP_SITES;
        imp.n_sites = 2;
        imp.sites = cases[ci].sites;
        pk_model *m = tu_model(cases[ci].kind, cases[ci].cell, imp, eps, 1.0, 0.1);
        const pk_mesh *mesh = pk_model_mesh(m);
        size_t n_two = 0;
        for (size_t b = 0; b < pk_mesh_n_bonds(mesh); b++) {
            pk_bond bd = pk_mesh_bond(mesh, b);
            int ei = pk_model_impurity_of_node(m, bd.i) >= 0;
            int ej = pk_model_impurity_of_node(m, bd.j) >= 0;
            double li = ei ? 1.0 + eps : 1.0, lj = ej ? 1.0 + eps : 1.0;
            double want = bd.is_diagonal ? sqrt(li * li + lj * lj) : 1.0 + eps * (ei + ej);
            assert_close(pk_model_rest_length(m, b), want, 1e-15, 0);
            n_two += ei && ej;
        }
        assert_true(n_two >= 1); /* the test data: a bond joins the two impurities */
        pk_model_destroy(m);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_moduli_and_gamma_maps),
        cmocka_unit_test(test_impurity_energies_sum),
        cmocka_unit_test(test_fit_loo_brute_force),
        cmocka_unit_test(test_fit_weights_duplicated_rows),
        cmocka_unit_test(test_hessian_strain_border),
        cmocka_unit_test(test_anneal_no_drift_no_spin),
        cmocka_unit_test(test_anneal_equipartition),
        cmocka_unit_test(test_cell_area),
        cmocka_unit_test(test_rest_lengths_adjacent_impurities),
        cmocka_unit_test(test_dense_lstsq_ill_conditioned),
        cmocka_unit_test(test_gamma_c_paper),
    };
    return cmocka_run_group_tests_name("pinned", tests, NULL, NULL);
}
