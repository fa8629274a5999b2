/* Tests of the dense LAPACK wrappers and of the continuum Fourier theory (paper Sec. III.A-B,
 * IV.B, V.B): the six-mode matrix of Eq. (matrix) and its eigenvalues, gamma_c = (4/3)8pi^2/sqrt3,
 * the extinction rules of Eqs. (striped) and (zigzagstruc) and of the square states, independence
 * of R, the quadratic and quartic forms against a real-space computation, the Landau coefficients
 * of Sec. III.A, the 1/Gmax extrapolations, and the `pucker theory` command. */
#include <complex.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pucker/fourier.h"
#include "pucker/paper.h"
#include "testutil.h"
#include "theory/fourier_internal.h"
#include "util/dense_internal.h"

/* Most tolerances below are 1e-10 to 1e-12 relative: these are dense problems of order <= 300
 * in double precision, so rounding is ~1e-14 times the matrix norm; the margin absorbs LAPACK's
 * backward error times the condition of the quantities checked. */

/* -- dense wrappers -- */

static void test_dense_eig_sym(void **state)
{
    (void)state;
    /* The 1D Laplacian of order 3: eigenvalues 2 - sqrt2, 2, 2 + sqrt2. */
    double a[9] = {2, -1, 0, -1, 2, -1, 0, -1, 2}, w[3], z[9];
    pk_err err;
    assert_int_equal(pk_dense_eig_sym(3, a, w, z, &err), PK_OK);
    assert_close(w[0], 2 - sqrt(2.0), 1e-14, 1e-14);
    assert_close(w[1], 2.0, 1e-14, 1e-14);
    assert_close(w[2], 2 + sqrt(2.0), 1e-14, 1e-14);
    for (int j = 0; j < 3; j++)
        for (int i = 0; i < 3; i++) {
            double az = 0, zz = 0;
            for (int k = 0; k < 3; k++) {
                az += a[i * 3 + k] * z[k * 3 + j];
                zz += z[k * 3 + i] * z[k * 3 + j];
            }
            assert_close(az, w[j] * z[i * 3 + j], 0, 1e-13); /* A z = w z */
            assert_close(zz, i == j ? 1.0 : 0.0, 0, 1e-13);  /* orthonormal */
        }
    /* input untouched, eigenvalues alone work */
    assert_true(a[0] == 2 && a[1] == -1 && a[4] == 2);
    assert_int_equal(pk_dense_eig_sym(3, a, w, NULL, &err), PK_OK);
    assert_close(w[0], 2 - sqrt(2.0), 1e-14, 1e-14);
    /* errors */
    assert_int_equal(pk_dense_eig_sym(0, a, w, NULL, &err), PK_EINVAL);
    a[4] = NAN;
    assert_int_equal(pk_dense_eig_sym(3, a, w, NULL, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "not finite"));
}

static void test_dense_eig_gen(void **state)
{
    (void)state;
    /* a = [[2,1],[1,2]], b = diag(1,2): det(a - l b) = 2l^2 - 6l + 3, l = (3 -+ sqrt3)/2. */
    double a[4] = {2, 1, 1, 2}, b[4] = {1, 0, 0, 2}, w[2], z[4];
    pk_err err;
    assert_int_equal(pk_dense_eig_gen(2, a, b, w, z, &err), PK_OK);
    assert_close(w[0], (3 - sqrt(3.0)) / 2, 1e-14, 0);
    assert_close(w[1], (3 + sqrt(3.0)) / 2, 1e-14, 0);
    for (int i = 0; i < 2; i++)
        for (int j = 0; j < 2; j++) {
            /* z^T b z = I */
            double zbz = z[0 * 2 + i] * b[0] * z[0 * 2 + j] + z[1 * 2 + i] * b[3] * z[1 * 2 + j];
            assert_close(zbz, i == j ? 1.0 : 0.0, 0, 1e-14);
        }
    assert_true(a[1] == 1 && b[3] == 2); /* inputs untouched */
    /* b indefinite: LAPACK's info > n becomes PK_EINVAL naming the leading minor */
    double bad[4] = {1, 0, 0, -1};
    assert_int_equal(pk_dense_eig_gen(2, a, bad, w, NULL, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "not positive definite"));
    assert_non_null(strstr(err.msg, "order 2"));
    assert_int_equal(pk_dense_eig_gen(2, a, NULL, w, NULL, &err), PK_EINVAL);
}

static void test_dense_lstsq(void **state)
{
    (void)state;
    pk_err err;
    pk_dense_lstsq_info info;
    /* exact line y = 3 - 2x through five points */
    double A[10], y[5], x[2], sv[2];
    for (int i = 0; i < 5; i++) {
        A[2 * i] = 1.0;
        A[2 * i + 1] = i;
        y[i] = 3.0 - 2.0 * i;
    }
    assert_int_equal(pk_dense_lstsq(5, 2, A, y, 0, x, sv, &info, &err), PK_OK);
    assert_close(x[0], 3.0, 1e-13, 0);
    assert_close(x[1], -2.0, 1e-13, 0);
    assert_int_equal(info.rank, 2);
    assert_close(info.residual, 0.0, 0, 1e-13);
    assert_true(sv[0] >= sv[1] && sv[1] > 0);
    /* mean of [1, 2, 6] with its residual sqrt(4 + 1 + 9) */
    double ones[3] = {1, 1, 1}, b3[3] = {1, 2, 6}, m;
    assert_int_equal(pk_dense_lstsq(3, 1, ones, b3, 0, &m, NULL, &info, &err), PK_OK);
    assert_close(m, 3.0, 1e-14, 0);
    assert_close(info.residual, sqrt(14.0), 1e-14, 0);
    /* singular values of diag(3, 4) padded with a zero row: 4, 3 */
    double D[6] = {3, 0, 0, 4, 0, 0}, bd[3] = {3, 8, 1};
    assert_int_equal(pk_dense_lstsq(3, 2, D, bd, 0, x, sv, &info, &err), PK_OK);
    assert_close(sv[0], 4.0, 1e-14, 0);
    assert_close(sv[1], 3.0, 1e-14, 0);
    assert_close(x[0], 1.0, 1e-14, 0);
    assert_close(x[1], 2.0, 1e-14, 0);
    assert_close(info.residual, 1.0, 1e-14, 0);
    /* rank deficient: two equal columns, minimum-norm solution splits evenly */
    double R2[4] = {1, 1, 2, 2}, br[2] = {2, 4};
    assert_int_equal(pk_dense_lstsq(2, 2, R2, br, 1e-12, x, NULL, &info, &err), PK_OK);
    assert_int_equal(info.rank, 1);
    assert_close(x[0], 1.0, 1e-12, 0);
    assert_close(x[1], 1.0, 1e-12, 0);
    /* errors */
    assert_int_equal(pk_dense_lstsq(0, 2, A, y, 0, x, NULL, NULL, &err), PK_EINVAL);
    y[2] = INFINITY;
    assert_int_equal(pk_dense_lstsq(5, 2, A, y, 0, x, NULL, NULL, &err), PK_EINVAL);
}

/* -- shared pieces of the tests below -- */

static pk_fourier *make(pk_lattice_kind lat, pk_fourier_pattern pat, int n, double R)
{
    pk_fourier_opts o = pk_fourier_opts_default();
    o.lattice = lat;
    o.pattern = pat;
    o.n = n;
    o.R = R;
    pk_err err;
    pk_fourier *f = pk_fourier_create(&o, &err);
    if (!f)
        fail_msg("pk_fourier_create(%s, %s, n = %d): %s", pk_lattice_name(lat),
                 pk_fourier_pattern_name(pat), n, err.msg);
    return f;
}

typedef struct {
    pk_lattice_kind lat;
    pk_fourier_pattern pat;
    const char *paper; /* the paper's gamma_c(inf), Secs. IV.B and V.B (pucker/paper.h) */
} state_case;

static const state_case cases[] = {
    {PK_LATTICE_TRI, PK_PATTERN_FERRO, "fourier.tri.ferro.gamma_inf"},
    {PK_LATTICE_TRI, PK_PATTERN_STRIPED, "fourier.tri.striped.gamma_inf"},
    {PK_LATTICE_TRI, PK_PATTERN_ZIGZAG, "fourier.tri.zigzag.gamma_inf"},
    {PK_LATTICE_SQUARE, PK_PATTERN_FERRO, "fourier.square.ferro.gamma_inf"},
    {PK_LATTICE_SQUARE, PK_PATTERN_STRIPED, "fourier.square.striped.gamma_inf"},
    {PK_LATTICE_SQUARE, PK_PATTERN_CHECKERBOARD, "fourier.square.checkerboard.gamma_inf"},
};
#define N_CASES (sizeof cases / sizeof cases[0])

/* Inside or on the polygon of radius rho, tested geometrically (not with the library's integer
 * rule): hexagon with corners along x and every 60 degrees, i.e. edge normals at 30, 90, 150
 * degrees at distance rho*sqrt3/2; square of half-side rho. */
static int in_polygon_geom(pk_lattice_kind lat, double qx, double qy, double rho)
{
    const double tol = 1e-9 * rho; /* boundary points are included; rounding is ~1e-15 rho */
    if (lat == PK_LATTICE_SQUARE)
        return fabs(qx) <= rho + tol && fabs(qy) <= rho + tol;
    for (int i = 0; i < 3; i++) {
        double a = M_PI / 6 + i * M_PI / 3;
        if (fabs(qx * cos(a) + qy * sin(a)) > rho * sqrt(3.0) / 2 + tol)
            return 0;
    }
    return 1;
}

/* Is (kx, ky) (or its negative) one of f's modes? */
static int has_mode(const pk_fourier *f, double kx, double ky)
{
    double tol = 1e-9 * pk_fourier_g0(f);
    for (size_t p = 0; p < pk_fourier_n_modes(f) / 2; p++) {
        pk_fourier_vec v;
        pk_fourier_pair(f, p, &v);
        if ((fabs(v.kx - kx) < tol && fabs(v.ky - ky) < tol) ||
            (fabs(v.kx + kx) < tol && fabs(v.ky + ky) < tol))
            return 1;
    }
    return 0;
}

/* The patterns are the intended Ising states: their shell correlations (c1, c2, c3) are those
 * of ISING-STATES.md, computed here from the period cell and the spins alone. */
static int spin_at(const pk_fourier *f, double x, double y)
{
    double A1[2], A2[2];
    pk_fourier_period_cell(f, A1, A2);
    double det = A1[0] * A2[1] - A1[1] * A2[0];
    for (size_t j = 0; j < pk_fourier_n_sites(f); j++) {
        double r[2];
        int spin;
        pk_fourier_site(f, j, r, &spin);
        double dx = x - r[0], dy = y - r[1];
        double u = (dx * A2[1] - dy * A2[0]) / det, w = (A1[0] * dy - A1[1] * dx) / det;
        if (fabs(u - round(u)) < 1e-9 && fabs(w - round(w)) < 1e-9)
            return spin;
    }
    fail_msg("(%g, %g) is not an impurity site", x, y);
    return 0;
}

static void test_patterns_are_ising_states(void **state)
{
    (void)state;
    /* shells: distance (in R) and angle of the first vector; 6 (tri) or 4 (square) vectors */
    const double tri_d[3] = {sqrt(3.0), 3.0, 2 * sqrt(3.0)}, tri_a[3] = {30, 0, 30};
    const double sq_d[3] = {2.0, 2 * sqrt(2.0), 4.0}, sq_a[3] = {0, 45, 0};
    const double want[N_CASES][3] = {
        {1, 1, 1},  {-1.0 / 3, -1.0 / 3, 1}, {-1.0 / 3, 1.0 / 3, -1.0 / 3}, {1, 1, 1}, {0, -1, 1},
        {-1, 1, 1},
    };
    for (size_t c = 0; c < N_CASES; c++) {
        pk_fourier *f = make(cases[c].lat, cases[c].pat, 1, 1.0);
        int tri = cases[c].lat == PK_LATTICE_TRI, nv = tri ? 6 : 4;
        for (int s = 0; s < 3; s++) {
            double sum = 0;
            int cnt = 0;
            for (size_t j = 0; j < pk_fourier_n_sites(f); j++) {
                double r[2];
                int sj;
                pk_fourier_site(f, j, r, &sj);
                for (int v = 0; v < nv; v++) {
                    double a = ((tri ? tri_a[s] : sq_a[s]) + v * 360.0 / nv) * M_PI / 180;
                    double d = tri ? tri_d[s] : sq_d[s];
                    sum += sj * spin_at(f, r[0] + d * cos(a), r[1] + d * sin(a));
                    cnt++;
                }
            }
            assert_close(sum / cnt, want[c][s], 0, 1e-12);
        }
        pk_fourier_destroy(f);
    }
}

/* -- the six-mode ferromagnetic problem of Sec. III.B -- */

static void test_six_mode_matrix(void **state)
{
    (void)state;
    const double R = 2.7; /* arbitrary: the paper's matrix holds for any R */
    pk_fourier *f = make(PK_LATTICE_TRI, PK_PATTERN_FERRO, 1, R);
    assert_int_equal(pk_fourier_n_modes(f), 6);
    assert_int_equal(pk_fourier_n_couplings(f), 6);
    double g0 = 4 * M_PI / (3 * R), v = 1.5 * sqrt(3.0) * R * R;
    assert_close(pk_fourier_g0(f), g0, 1e-15, 0);
    assert_close(pk_fourier_cell_area(f), v, 1e-15, 0);
    /* Locate G1, G2 and -G3 = G1 - G2 (the representative of +-G3) among the pairs. */
    int p1 = -1, p2 = -1, p3 = -1;
    for (size_t p = 0; p < 3; p++) {
        pk_fourier_vec k;
        assert_int_equal(pk_fourier_pair(f, p, &k), PK_OK);
        assert_int_equal(k.denom, 1);
        assert_close(hypot(k.kx, k.ky), g0, 1e-14, 0);
        if (k.h == 1 && k.k == 0)
            p1 = (int)p;
        if (k.h == 0 && k.k == 1)
            p2 = (int)p;
        if (k.h == 1 && k.k == -1)
            p3 = (int)p;
    }
    assert_true(p1 >= 0 && p2 >= 0 && p3 >= 0);
    /* The paper's vector (f1R, f2R, f3R, f1I, f2I, f3I) with f3 = f(G3) = f(-G3)*. */
    int idx[6] = {2 * p1, 2 * p2, 2 * p3, 2 * p1 + 1, 2 * p2 + 1, 2 * p3 + 1};
    double sgn[6] = {1, 1, 1, 1, 1, -1};
    const double gamma = 13.0, kappa = 1.0; /* Y Omega0 = gamma kappa */
    double alpha = kappa * pow(g0, 4), Delta = 3 * gamma * kappa * g0 * g0 / (8 * v);
    const double H[6][6] = {
        {alpha, -Delta, -Delta, 0, 0, 0}, {-Delta, alpha, -Delta, 0, 0, 0},
        {-Delta, -Delta, alpha, 0, 0, 0}, {0, 0, 0, alpha, -Delta, Delta},
        {0, 0, 0, -Delta, alpha, -Delta}, {0, 0, 0, Delta, -Delta, alpha},
    };
    const double *D = pk_fourier_bending(f), *C = pk_fourier_coupling_matrix(f);
    for (int i = 0; i < 6; i++)
        for (int j = 0; j < 6; j++) {
            double m = gamma * C[idx[i] * 6 + idx[j]] + (i == j ? D[idx[i]] : 0.0);
            assert_close(kappa * sgn[i] * sgn[j] * m, H[i][j], 0, 1e-12 * alpha);
        }
    /* Eq. (evals): alpha - 2 Delta, alpha -+ Delta (each twice), alpha + 2 Delta. */
    double w[6], want[6] = {alpha - 2 * Delta, alpha - Delta, alpha - Delta,
                            alpha + Delta,     alpha + Delta, alpha + 2 * Delta};
    pk_err err;
    assert_int_equal(pk_fourier_eigenvalues_at(f, gamma, w, &err), PK_OK);
    for (int i = 0; i < 6; i++)
        assert_close(w[i], want[i], 0, 1e-12 * alpha);
    pk_fourier_destroy(f);
}

static void test_six_mode_threshold(void **state)
{
    (void)state;
    pk_fourier *f = make(PK_LATTICE_TRI, PK_PATTERN_FERRO, 1, 1.0);
    const double gc = 4.0 / 3.0 * 8 * M_PI * M_PI / sqrt(3.0); /* Eq. (gamcfirst), 60.78 */
    assert_close(pk_fourier_threshold(f, 0), gc, 1e-10, 0);
    assert_close(gc, 60.78, 0, 0.005);
    assert_int_equal(pk_fourier_degeneracy(f), 1);
    /* the second eigenvalue (doubly degenerate) crosses zero at 2 gamma_c */
    assert_close(pk_fourier_threshold(f, 1), 2 * gc, 1e-10, 0);
    assert_close(pk_fourier_threshold(f, 2), 2 * gc, 1e-10, 0);
    assert_true(isinf(pk_fourier_threshold(f, 3)));
    double w[6], g4 = pow(pk_fourier_g0(f), 4);
    pk_err err;
    assert_int_equal(pk_fourier_eigenvalues_at(f, gc, w, &err), PK_OK);
    assert_close(w[0], 0.0, 0, 1e-10 * g4);
    assert_true(w[1] > 0.1 * g4);
    assert_int_equal(pk_fourier_eigenvalues_at(f, 2 * gc, w, &err), PK_OK);
    assert_true(w[0] < -0.5 * g4);
    assert_close(w[1], 0.0, 0, 1e-10 * g4);
    assert_close(w[2], 0.0, 0, 1e-10 * g4);
    assert_true(w[3] > 0.5 * g4);
    /* The first mode is (2 m1/sqrt3)[cos G1.r + cos G2.r + cos G3.r]: f(0) = 2 sqrt3 m1 and
     * equal cosine amplitudes m1/sqrt3 in every pair, no sine part. */
    const double *e = pk_fourier_lowest_mode(f);
    for (int p = 0; p < 3; p++) {
        assert_close(e[2 * p], 1 / sqrt(3.0), 1e-12, 0);
        assert_close(e[2 * p + 1], 0.0, 0, 1e-12);
    }
    assert_close(pk_fourier_eval(f, e, 0, 0), 2 * sqrt(3.0), 1e-12, 0);
    pk_fourier_destroy(f);
}

/* Keeping every G (not the paper's reading) gives 8 pi^2/sqrt3 = 45.6 at n = 1. */
static void test_all_couplings_reading(void **state)
{
    (void)state;
    pk_fourier_opts o = pk_fourier_opts_default();
    o.truncate_couplings = 0;
    pk_err err;
    pk_fourier *f = pk_fourier_create(&o, &err);
    assert_non_null(f);
    assert_close(pk_fourier_threshold(f, 0), 8 * M_PI * M_PI / sqrt(3.0), 1e-10, 0);
    /* the six G of the first shell and the six of the second (|G| = sqrt3 g0) */
    assert_int_equal(pk_fourier_n_couplings(f), 12);
    pk_fourier_vec g;
    assert_int_equal(pk_fourier_coupling(f, 11, &g), PK_OK);
    assert_close(hypot(g.kx, g.ky), sqrt(3.0) * pk_fourier_g0(f), 1e-14, 0);
    assert_int_equal(pk_fourier_coupling(f, 12, &g), PK_EINVAL);
    pk_fourier_destroy(f);
}

/* -- extinction rules and allowed wavevector lists -- */

/* Paper Eq. (zigzagstruc) in its (b1, b2) coordinates. */
static double zigzag_S(long b1, long b2)
{
    double complex s = 1.0 - cexp(I * M_PI * (b1 + b2 / 2.0)) - cexp(I * M_PI * b2) +
                       cexp(I * M_PI * (b1 + 1.5 * b2));
    return cabs(s);
}

static void test_extinction_rules(void **state)
{
    (void)state;
    const double R = 1.3;
    for (int n = 1; n <= 4; n++) {
        for (size_t c = 0; c < N_CASES; c++) {
            pk_fourier *f = make(cases[c].lat, cases[c].pat, n, R);
            double g0 = pk_fourier_g0(f), rho = n * g0;
            /* Enumerate each state's allowed vectors in the paper's own coordinates. */
            long count = 0, lim = 8 * n + 4;
            for (long b1 = -lim; b1 <= lim; b1++)
                for (long b2 = -lim; b2 <= lim; b2++) {
                    double kx, ky;
                    int allowed;
                    if (cases[c].lat == PK_LATTICE_TRI) {
                        switch (cases[c].pat) {
                        case PK_PATTERN_STRIPED: /* Eq. (striped): b1 + b2 odd */
                            kx = b1 * 2 * M_PI / (3 * R);
                            ky = b2 * 2 * M_PI / (sqrt(3.0) * R);
                            allowed = labs(b1 + b2) % 2 == 1;
                            break;
                        case PK_PATTERN_ZIGZAG: /* Eq. (zigzagstruc): S != 0 */
                            kx = b1 * 2 * M_PI / (3 * R);
                            ky = b2 * M_PI / (sqrt(3.0) * R);
                            allowed = zigzag_S(b1, b2) > 1e-9;
                            break;
                        default: /* every G = b1 G1 + b2 G2 */
                            kx = (b2 - b1) * g0 / 2;
                            ky = (b1 + b2) * g0 * sqrt(3.0) / 2;
                            allowed = 1;
                        }
                    } else {
                        switch (cases[c].pat) {
                        case PK_PATTERN_CHECKERBOARD: /* Neel: g0 (Z + 1/2)^2 */
                            kx = (b1 + 0.5) * g0;
                            ky = (b2 + 0.5) * g0;
                            break;
                        case PK_PATTERN_STRIPED: /* rows alternate along y: g0 (Z, Z + 1/2) */
                            kx = b1 * g0;
                            ky = (b2 + 0.5) * g0;
                            break;
                        default:
                            kx = b1 * g0;
                            ky = b2 * g0;
                        }
                        allowed = 1;
                    }
                    if (!allowed || hypot(kx, ky) < 1e-9 * g0 ||
                        !in_polygon_geom(cases[c].lat, kx, ky, rho))
                        continue;
                    count++;
                    if (!has_mode(f, kx, ky))
                        fail_msg("%s %s n=%d: allowed K (%g, %g) missing",
                                 pk_lattice_name(cases[c].lat),
                                 pk_fourier_pattern_name(cases[c].pat), n, kx / g0, ky / g0);
                }
            /* every allowed vector is listed, and nothing else */
            assert_int_equal(pk_fourier_n_modes(f), count);
            /* The ferro counts are the polygons' lattice points: 3n(n+1), (2n+1)^2 - 1. */
            if (cases[c].pat == PK_PATTERN_FERRO)
                assert_int_equal(count, cases[c].lat == PK_LATTICE_TRI
                                            ? 3 * n * (n + 1)
                                            : (2 * n + 1) * (2 * n + 1) - 1);
            /* Coupling G: every impurity reciprocal vector != 0 of the polygon. */
            size_t nc = pk_fourier_n_couplings(f);
            assert_int_equal(nc, cases[c].lat == PK_LATTICE_TRI ? 3 * n * (n + 1)
                                                                : (2 * n + 1) * (2 * n + 1) - 1);
            for (size_t i = 0; i < nc; i++) {
                pk_fourier_vec g;
                assert_int_equal(pk_fourier_coupling(f, i, &g), PK_OK);
                assert_int_equal(g.h % g.denom, 0);
                assert_int_equal(g.k % g.denom, 0);
                assert_true(in_polygon_geom(cases[c].lat, g.kx, g.ky, rho));
            }
            pk_fourier_destroy(f);
        }
    }
}

/* -- invariance under R -- */

static void test_R_independence(void **state)
{
    (void)state;
    const double Rs[3] = {1.0, 0.37, 12.5};
    for (size_t c = 0; c < N_CASES; c++) {
        pk_fourier_landau ref;
        memset(&ref, 0, sizeof ref);
        double ref_gc2 = 0;
        size_t ref_modes = 0;
        for (int i = 0; i < 3; i++) {
            pk_fourier *f = make(cases[c].lat, cases[c].pat, 3, Rs[i]);
            pk_fourier_landau l;
            pk_err err;
            assert_int_equal(pk_fourier_landau_get(f, &l, &err), PK_OK);
            if (i == 0) {
                ref = l;
                ref_gc2 = pk_fourier_threshold(f, 1);
                ref_modes = pk_fourier_n_modes(f);
            } else {
                assert_int_equal(pk_fourier_n_modes(f), ref_modes);
                assert_close(l.gamma_c, ref.gamma_c, 1e-10, 0);
                assert_close(pk_fourier_threshold(f, 1), ref_gc2, 1e-10, 0);
                assert_close(l.quad, ref.quad, 1e-10, 0);
                assert_close(l.quartic, ref.quartic, 1e-10, 0);
                assert_close(l.m1_coeff, ref.m1_coeff, 1e-10, 0);
                assert_close(l.height0, ref.height0, 1e-10, 0);
                assert_close(l.height_rel, ref.height_rel, 1e-10, 0);
            }
            pk_fourier_destroy(f);
        }
    }
}

/* -- the forms against a real-space computation -- */

/* E2 coupling and E4 of amplitudes x, computed in real space: sample f's gradient on a grid over
 * the pattern's period cell, take the discrete Fourier transform of A_ab = (1/2) d_a f d_b f
 * (exact: a trigonometric polynomial sampled above its Nyquist rate), Phi = P^T_ab A_ab, then
 * x^T C x = -(1/2v) sum_{G != 0} Phi(G) over impurity G (in the polygon if truncating) and
 * E4/(A Y) = (1/2) sum_{q != 0} |Phi(q)|^2. */
static void real_space_forms(const pk_fourier *f, const double *x, int poly_only, double *quad_c,
                             double *e4_all, double *e4_poly)
{
    pk_fourier_opts o = pk_fourier_get_opts(f);
    double A1[2], A2[2];
    pk_fourier_period_cell(f, A1, A2);
    /* dual basis B_i . A_j = 2 pi delta_ij */
    double det = A1[0] * A2[1] - A1[1] * A2[0];
    double B1[2] = {2 * M_PI * A2[1] / det, -2 * M_PI * A2[0] / det};
    double B2[2] = {-2 * M_PI * A1[1] / det, 2 * M_PI * A1[0] / det};
    size_t np = pk_fourier_n_modes(f) / 2;
    long lmax = 0;
    for (size_t p = 0; p < np; p++) {
        pk_fourier_vec k;
        pk_fourier_pair(f, p, &k);
        long l1 = lround((k.kx * A1[0] + k.ky * A1[1]) / (2 * M_PI));
        long l2 = lround((k.kx * A2[0] + k.ky * A2[1]) / (2 * M_PI));
        lmax = labs(l1) > lmax ? labs(l1) : lmax;
        lmax = labs(l2) > lmax ? labs(l2) : lmax;
    }
    long L = 2 * lmax, M = 2 * L + 2;
    double *s = malloc((size_t)(3 * M * M) * sizeof *s);
    assert_non_null(s);
    for (long a = 0; a < M; a++)
        for (long b = 0; b < M; b++) {
            double r[2] = {(a * A1[0] + b * A2[0]) / M, (a * A1[1] + b * A2[1]) / M};
            double gx = 0, gy = 0;
            for (size_t p = 0; p < np; p++) {
                pk_fourier_vec k;
                pk_fourier_pair(f, p, &k);
                double ph = k.kx * r[0] + k.ky * r[1];
                double d = -2 * (x[2 * p] * sin(ph) + x[2 * p + 1] * cos(ph));
                gx += d * k.kx;
                gy += d * k.ky;
            }
            s[3 * (a * M + b)] = 0.5 * gx * gx;
            s[3 * (a * M + b) + 1] = 0.5 * gx * gy;
            s[3 * (a * M + b) + 2] = 0.5 * gy * gy;
        }
    /* impurity lattice, to recognise the G of c(q) */
    double R = o.R, a1[2], a2[2];
    if (o.lattice == PK_LATTICE_TRI) {
        a1[0] = -1.5 * R, a1[1] = sqrt(3.0) / 2 * R, a2[0] = 1.5 * R, a2[1] = sqrt(3.0) / 2 * R;
    } else {
        a1[0] = 2 * R, a1[1] = 0, a2[0] = 0, a2[1] = 2 * R;
    }
    double rho = o.n * pk_fourier_g0(f);
    double sum_g = 0, sum_all = 0, sum_poly = 0;
    for (long l1 = -L; l1 <= L; l1++)
        for (long l2 = -L; l2 <= L; l2++) {
            if (l1 == 0 && l2 == 0)
                continue;
            double q[2] = {l1 * B1[0] + l2 * B2[0], l1 * B1[1] + l2 * B2[1]};
            double complex A[3] = {0, 0, 0};
            for (long a = 0; a < M; a++)
                for (long b = 0; b < M; b++) {
                    double complex ph = cexp(-2 * M_PI * I * (double)(l1 * a + l2 * b) / M);
                    for (int c = 0; c < 3; c++)
                        A[c] += s[3 * (a * M + b) + c] * ph;
                }
            double qn = hypot(q[0], q[1]), t[2] = {-q[1] / qn, q[0] / qn};
            double complex phi =
                (t[0] * t[0] * A[0] + 2 * t[0] * t[1] * A[1] + t[1] * t[1] * A[2]) / (M * M);
            double mag2 = creal(phi * conj(phi));
            int inside = in_polygon_geom(o.lattice, q[0], q[1], rho);
            sum_all += 0.5 * mag2;
            if (inside)
                sum_poly += 0.5 * mag2;
            double u1 = (q[0] * a1[0] + q[1] * a1[1]) / (2 * M_PI);
            double u2 = (q[0] * a2[0] + q[1] * a2[1]) / (2 * M_PI);
            int is_g = fabs(u1 - lround(u1)) < 1e-9 && fabs(u2 - lround(u2)) < 1e-9;
            if (is_g && (!poly_only || inside))
                sum_g += creal(phi);
        }
    free(s);
    *quad_c = -sum_g / (2 * pk_fourier_cell_area(f));
    *e4_all = sum_all;
    *e4_poly = sum_poly;
}

static void test_forms_real_space(void **state)
{
    (void)state;
    uint64_t seed = 12345;
    for (size_t c = 0; c < N_CASES; c++)
        for (int trunc = 1; trunc >= 0; trunc--) {
            pk_fourier_opts o = pk_fourier_opts_default();
            o.lattice = cases[c].lat;
            o.pattern = cases[c].pat;
            o.n = 2;
            o.R = 1.7;
            o.truncate_couplings = trunc;
            pk_err err;
            pk_fourier *f = pk_fourier_create(&o, &err);
            assert_non_null(f);
            size_t n = pk_fourier_n_modes(f);
            double *x = malloc(n * sizeof *x);
            assert_non_null(x);
            for (size_t i = 0; i < n; i++)
                x[i] = tu_rand(&seed);
            const double *C = pk_fourier_coupling_matrix(f);
            double xcx = 0, scale = 0;
            for (size_t i = 0; i < n; i++)
                for (size_t j = 0; j < n; j++) {
                    xcx += x[i] * C[i * n + j] * x[j];
                    scale += fabs(x[i] * C[i * n + j] * x[j]);
                }
            double rc, r4all, r4poly, e4poly, e4all;
            real_space_forms(f, x, trunc, &rc, &r4all, &r4poly);
            assert_int_equal(pk_fourier_quartic(f, x, &e4poly, &e4all, &err), PK_OK);
            assert_close(xcx, rc, 0, 1e-11 * scale);
            assert_close(e4all, r4all, 1e-10, 0);
            assert_close(e4poly, r4poly, 1e-10, 0);
            free(x);
            pk_fourier_destroy(f);
        }
}

/* -- Landau expansion, Sec. III.A -- */

static void test_landau_six_mode(void **state)
{
    (void)state;
    pk_fourier *f = make(PK_LATTICE_TRI, PK_PATTERN_FERRO, 1, 1.0);
    pk_fourier_landau l;
    pk_err err;
    assert_int_equal(pk_fourier_landau_get(f, &l, &err), PK_OK);
    /* E/A = (kappa g0^4/gamma_c)(gamma_c - gamma) m1^2 + (3 Y g0^4/16) m1^4 */
    assert_close(l.quad, 1.0, 1e-12, 0);
    assert_close(l.quartic, 3.0 / 16.0, 1e-12, 0);
    /* the second shell of phonon wavevectors, outside the hexagon, would add 1/48 */
    assert_close(l.quartic_all_q, 3.0 / 16.0 + 1.0 / 48.0, 1e-12, 0);
    assert_close(l.m1_coeff, 8.0 / 3.0, 1e-12, 0);
    assert_close(l.height0, 2 * sqrt(3.0), 1e-12, 0);
    assert_int_equal(l.degeneracy, 1);
    /* m1 = sqrt((8 Omega0/(3 gamma))(gamma/gamma_c - 1)) */
    double omega0 = 2 * sqrt(3.0) * 0.1, gamma = 70.0;
    assert_close(pk_fourier_landau_m1(&l, gamma, omega0),
                 sqrt(8 * omega0 / (3 * gamma) * (gamma / l.gamma_c - 1)), 1e-12, 0);
    assert_close(pk_fourier_landau_m1(&l, 50.0, omega0), 0.0, 0, 0);
    assert_true(isnan(pk_fourier_landau_m1(&l, NAN, omega0)));
    pk_fourier_destroy(f);
}

/* The lowest mode follows the pattern's spins; the zigzag's eigenspace is two-dimensional and
 * the chosen member (heights = +-const at the four sites) has the smallest quartic term in it. */
static void test_lowest_mode_pattern(void **state)
{
    (void)state;
    for (size_t c = 0; c < N_CASES; c++)
        for (int n = 1; n <= 4; n++) {
            pk_fourier *f = make(cases[c].lat, cases[c].pat, n, 1.0);
            const double *e = pk_fourier_lowest_mode(f);
            double h0 = 0;
            for (size_t i = 0; i < pk_fourier_n_sites(f); i++) {
                double r[2];
                int spin;
                assert_int_equal(pk_fourier_site(f, i, r, &spin), PK_OK);
                double h = pk_fourier_eval(f, e, r[0], r[1]);
                if (i == 0)
                    h0 = h;
                assert_true(h * spin > 0);
                /* equal magnitudes: a translation by an impurity spacing maps the mode onto
                 * itself or its negative (1e-9: rounding of a symmetric eigenvector) */
                assert_close(fabs(h), fabs(h0), 1e-9, 0);
            }
            size_t deg = pk_fourier_degeneracy(f);
            assert_int_equal(deg, cases[c].pat == PK_PATTERN_ZIGZAG ? 2 : 1);
            if (deg == 2) {
                /* e2: the eigenspace direction orthogonal to e (Euclidean) */
                size_t N = pk_fourier_n_modes(f);
                const double *Z = pk_fourier_eigenvectors(f);
                double *e2 = malloc(N * sizeof *e2), *x = malloc(N * sizeof *x);
                assert_non_null(e2);
                assert_non_null(x);
                double best = -1, d = 0, nn = 0;
                for (int col = 0; col < 2 && best < 0; col++) {
                    d = 0, nn = 0;
                    for (size_t i = 0; i < N; i++)
                        d += Z[i * N + col] * e[i];
                    for (size_t i = 0; i < N; i++) {
                        e2[i] = Z[i * N + col] - d * e[i];
                        nn += e2[i] * e2[i];
                    }
                    if (nn > 1e-12)
                        best = nn;
                }
                assert_true(best > 0);
                for (size_t i = 0; i < N; i++)
                    e2[i] /= sqrt(best);
                pk_err err;
                double q0, qt;
                assert_int_equal(pk_fourier_quartic(f, e, &q0, NULL, &err), PK_OK);
                /* Translating the zigzag by one impurity spacing turns it by 90 degrees in its
                 * eigenspace (twice gives -e), so e2 is the translated zigzag: same quartic.
                 * Mixtures in between (half the impurities flat at 45 degrees) cost more. */
                for (int t = 1; t <= 4; t++) {
                    double th = t * M_PI / 8;
                    for (size_t i = 0; i < N; i++)
                        x[i] = cos(th) * e[i] + sin(th) * e2[i];
                    assert_int_equal(pk_fourier_quartic(f, x, &qt, NULL, &err), PK_OK);
                    if (t < 4)
                        assert_true(qt > 1.1 * q0);
                    else
                        assert_close(qt, q0, 1e-9, 0);
                }
                free(e2);
                free(x);
            }
            pk_fourier_destroy(f);
        }
}

/* -- the extrapolation -- */

static void test_fit_synthetic(void **state)
{
    (void)state;
    pk_fourier_row rows[7];
    for (int i = 0; i < 7; i++) {
        int n = 7 - i; /* any order */
        rows[i] = (pk_fourier_row){n, 0, n <= 2 ? 1e3 : 16.0 + 30.0 / n, INFINITY, 1};
    }
    pk_fourier_fit fit;
    pk_err err;
    assert_int_equal(pk_fourier_fit_threshold(rows, 7, 2, &fit, &err), PK_OK);
    assert_close(fit.intercept, 16.0, 1e-12, 0);
    assert_close(fit.slope, 30.0, 1e-12, 0);
    assert_close(fit.residual, 0.0, 0, 1e-11);
    assert_int_equal(fit.n_points, 5);
    assert_int_equal(fit.n_first, 3);
    assert_int_equal(fit.n_last, 7);
    /* without dropping, the two outliers pull it away */
    assert_int_equal(pk_fourier_fit_threshold(rows, 7, 0, &fit, &err), PK_OK);
    assert_true(fabs(fit.intercept - 16.0) > 1.0);
    assert_int_equal(pk_fourier_fit_threshold(rows, 3, 2, &fit, &err), PK_EINVAL);
    rows[1].n = rows[0].n;
    assert_int_equal(pk_fourier_fit_threshold(rows, 7, 2, &fit, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "repeated"));
}

/* Figs. compare and comparesq: the extrapolations agree with the paper's one-decimal values
 * (tolerance: half a unit of the last printed digit, 0.05, from the table), and the order of the
 * states. */
static void test_paper_extrapolations(void **state)
{
    (void)state;
    double got[N_CASES];
    for (size_t c = 0; c < N_CASES; c++) {
        pk_fourier_opts o = pk_fourier_opts_default();
        o.lattice = cases[c].lat;
        o.pattern = cases[c].pat;
        pk_fourier_row rows[7];
        pk_fourier_fit fit;
        pk_err err;
        assert_int_equal(pk_fourier_scan(&o, 7, rows, &err), PK_OK);
        for (int i = 1; i < 7; i++)
            assert_true(rows[i].gamma_c < rows[i - 1].gamma_c); /* decreasing in n */
        assert_int_equal(pk_fourier_fit_threshold(rows, 7, 2, &fit, &err), PK_OK);
        got[c] = fit.intercept;
        const pk_paper_value *pv = pk_paper_value_find(cases[c].paper);
        assert_non_null(pv);
        assert_close(got[c], pv->value, 0, pv->half_unit);
    }
    assert_true(got[2] < got[1] && got[1] < got[0]); /* tri: zigzag < striped < ferro */
    assert_true(got[5] < got[4] && got[4] < got[3]); /* square: checker < striped < ferro */
}

/* -- options and errors -- */

static void test_options(void **state)
{
    (void)state;
    pk_err err;
    pk_fourier_pattern p;
    assert_int_equal(pk_fourier_pattern_parse("zigzag", PK_LATTICE_TRI, &p, &err), PK_OK);
    assert_int_equal(p, PK_PATTERN_ZIGZAG);
    assert_int_equal(pk_fourier_pattern_parse("checkerboard", PK_LATTICE_TRI, &p, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "checkerboard"));
    assert_int_equal(pk_fourier_pattern_parse("zigzag", PK_LATTICE_SQUARE, &p, &err), PK_EINVAL);
    assert_int_equal(pk_fourier_pattern_parse("uud", PK_LATTICE_TRI, &p, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "uud"));
    pk_fourier_opts o = pk_fourier_opts_default();
    assert_int_equal(pk_fourier_opts_check(&o, &err), PK_OK);
    o.n = 0;
    assert_int_equal(pk_fourier_opts_check(&o, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "got 0"));
    o = pk_fourier_opts_default();
    o.R = NAN;
    assert_null(pk_fourier_create(&o, &err));
    assert_int_equal(err.code, PK_EINVAL);
    assert_non_null(strstr(err.msg, "radius"));
    o = pk_fourier_opts_default();
    o.pattern = PK_PATTERN_CHECKERBOARD;
    assert_null(pk_fourier_create(&o, &err));
    assert_non_null(strstr(err.msg, "checkerboard"));
}

/* -- the command -- */

static void test_cli(void **state)
{
    (void)state;
    char out[65536];
    int rc = tu_run_cli("theory --lattice tri --pattern zigzag --nmax 4 --json", out, sizeof out);
    assert_int_equal(rc, 0);
    /* parsed: the first truncation keeps the six innermost modes; as in the paper's Fig. compare
     * the thresholds fall with every ring of modes added and stay above the extrapolated
     * gamma_c(inf) = 16.0 of the zigzag state */
    json_t *j = tu_json_parse(out);
    json_t *rows = json_object_get(j, "rows");
    assert_int_equal(json_array_size(rows), 4);
    assert_int_equal((long)tu_json_num(json_array_get(rows, 0), "n"), 1);
    assert_int_equal((long)tu_json_num(json_array_get(rows, 0), "modes"), 6);
    for (size_t i = 0; i < 4; i++) {
        double g = tu_json_num(json_array_get(rows, i), "gamma_c");
        assert_true(g > 16.0);
        if (i > 0)
            assert_true(g < tu_json_num(json_array_get(rows, i - 1), "gamma_c"));
    }
    assert_true(json_is_number(json_object_get(j, "gamma_c_extrapolated")));
    json_decref(j);
    rc = tu_run_cli("theory --lattice square --pattern checkerboard --nmax 3 --json", out,
                    sizeof out);
    assert_int_equal(rc, 0);
    assert_non_null(strstr(out, "\"gamma_c_extrapolated\":null")); /* one row left after 2 */
    rc = tu_run_cli("theory --lattice tri --pattern checkerboard", out, sizeof out);
    assert_int_equal(rc, 2);
    assert_non_null(strstr(out, "pucker theory: error: --pattern: pattern 'checkerboard'"));
    rc = tu_run_cli("theory --nmax 0", out, sizeof out);
    assert_int_equal(rc, 2);
    assert_non_null(strstr(out, "--nmax"));
    rc = tu_run_cli("theory --bogus", out, sizeof out);
    assert_int_equal(rc, 2);
    rc = tu_run_cli("theory --help", out, sizeof out);
    assert_int_equal(rc, 0);
    assert_non_null(strstr(out, "usage: pucker theory"));
    rc = tu_run_cli("theory --nmax 2", out, sizeof out);
    assert_int_equal(rc, 0);
    assert_non_null(strstr(out, "60.781000"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_dense_eig_sym),
        cmocka_unit_test(test_dense_eig_gen),
        cmocka_unit_test(test_dense_lstsq),
        cmocka_unit_test(test_patterns_are_ising_states),
        cmocka_unit_test(test_six_mode_matrix),
        cmocka_unit_test(test_six_mode_threshold),
        cmocka_unit_test(test_all_couplings_reading),
        cmocka_unit_test(test_extinction_rules),
        cmocka_unit_test(test_R_independence),
        cmocka_unit_test(test_forms_real_space),
        cmocka_unit_test(test_landau_six_mode),
        cmocka_unit_test(test_lowest_mode_pattern),
        cmocka_unit_test(test_fit_synthetic),
        cmocka_unit_test(test_paper_extrapolations),
        cmocka_unit_test(test_options),
        cmocka_unit_test(test_cli),
    };
    return cmocka_run_group_tests_name("fourier", tests, NULL, NULL);
}
