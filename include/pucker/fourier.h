/* Continuum Fourier-space theory of the buckling threshold (paper Sec. III.A-B, IV.B, V.B).
 * The Foppl-von Karman energy with point dilations, in-plane phonons integrated out, is expanded
 * in the reciprocal lattice of a height pattern (ferromagnetic, striped, zigzag on the triangular
 * host; ferromagnetic, checkerboard, striped on the square host). Its quadratic part, Eq. (quad),
 * is E2/A = kappa * x^T (D + gamma C) x in the real basis x of Re/Im parts of f(K); the threshold
 * gamma_c is the generalised eigenvalue problem C x = mu D x (gamma_c = -1/mu_min). Also the Landau
 * expansion of Sec. III.A for the first unstable mode, and the 1/Gmax extrapolation of Fig. bz.
 *
 * Geometry (a0 = 1). R is the paper's domain radius: triangular host, (n,n) arrays in a hexagonal
 * domain of radius R, impurity reciprocal vectors G1 = g0(-1/2, sqrt(3)/2), G2 = g0(1/2,
 * sqrt(3)/2), g0 = 4 pi/(3R), cell area v = 3 sqrt(3) R^2/2 (Eqs. recip1-2); square host, square
 * domain of half-side R, G1 = g0(1, 0), G2 = g0(0, 1), g0 = pi/R, v = 4R^2. An impurity sits at
 * the origin. Every wavevector is stored exactly as K = (h G1 + k G2)/denom with integers h, k and
 * denom = the number of impurities in the pattern's period cell.
 *
 * Truncation (docs/fourier.md): the height modes K and the impurity reciprocal vectors G that
 * couple two modes in Eq. (quad) are both limited to the hexagon (triangular: corners at n g0
 * along G3 = g0 x and every 60 degrees) or square (half-side n g0) of radius Gmax = n g0,
 * boundary included. This is the reading that gives the paper's six-mode matrix at n = 1. */
#ifndef PUCKER_FOURIER_H
#define PUCKER_FOURIER_H

#include <stddef.h>

#include "pucker/error.h"
#include "pucker/lattice.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Height pattern of the impurity array (paper Sec. IV.B and V.B; docs/fourier.md). */
typedef enum {
    PK_PATTERN_FERRO = 0,        /* all impurities up; modes: every G != 0 */
    PK_PATTERN_STRIPED = 1,      /* tri: Eq. (striped); square: rows alternate, (-1)^n */
    PK_PATTERN_ZIGZAG = 2,       /* triangular host only: Eq. (zigzagstruc) */
    PK_PATTERN_CHECKERBOARD = 3, /* square host only: Neel state (-1)^(m+n) */
} pk_fourier_pattern;

/* Parse "ferro", "striped", "zigzag", "checkerboard" for the given host lattice. Returns PK_OK or
 * PK_EINVAL (unknown name, or a state that does not exist on that host, e.g. checkerboard on the
 * triangular lattice; the message says which states the host has). */
int pk_fourier_pattern_parse(const char *name, pk_lattice_kind lattice, pk_fourier_pattern *pattern,
                             pk_err *err);
/* "ferro", "striped", "zigzag" or "checkerboard". */
const char *pk_fourier_pattern_name(pk_fourier_pattern pattern);

typedef struct {
    pk_lattice_kind lattice;    /* host lattice (default PK_LATTICE_TRI) */
    pk_fourier_pattern pattern; /* default PK_PATTERN_FERRO */
    int n;                      /* truncation radius Gmax = n*g0, n >= 1 (default 1) */
    double R;                   /* domain radius in a0 (default 1); every result is independent
                                   of it: all factors of R cancel in v*g0^2 */
    int truncate_couplings;     /* 1 (default): coupling G in Eq. (quad), and the phonon
                                   wavevectors of the quartic term, limited to the same polygon
                                   as the modes; 0: every G (gives 45.6 instead of 60.8 at n=1) */
    double degeneracy_rtol;     /* generalised eigenvalues within this relative distance of the
                                   lowest count as degenerate with it (default 1e-9: far above
                                   the ~1e-14 rounding of these small dense problems) */
} pk_fourier_opts;

pk_fourier_opts pk_fourier_opts_default(void);
/* Validate o: lattice and pattern known and compatible, 1 <= n <= 64, R finite and > 0,
 * degeneracy_rtol finite and >= 0. Returns PK_OK or PK_EINVAL naming the bad field. */
int pk_fourier_opts_check(const pk_fourier_opts *o, pk_err *err);

/* A wavevector of the expansion, exactly and in Cartesian components. */
typedef struct {
    long h, k, denom; /* K = (h*G1 + k*G2)/denom */
    double kx, ky;    /* Cartesian components, 1/a0 */
} pk_fourier_vec;

typedef struct pk_fourier pk_fourier; /* opaque; immutable after creation */

/* Build the truncated problem for o (copied) and solve the generalised eigenproblem. The object
 * owns everything below; free it with pk_fourier_destroy. Returns NULL with err set (PK_EINVAL
 * for bad options, PK_ENOMEM, PK_ENUMERIC or PK_ELIB from LAPACK). */
pk_fourier *pk_fourier_create(const pk_fourier_opts *o, pk_err *err);
/* Free f; NULL is ignored. */
void pk_fourier_destroy(pk_fourier *f);

pk_fourier_opts pk_fourier_get_opts(const pk_fourier *f);
double pk_fourier_g0(const pk_fourier *f);        /* impurity reciprocal spacing, 1/a0 */
double pk_fourier_cell_area(const pk_fourier *f); /* v, area per impurity, a0^2 */

/* Number of height modes: wavevectors K != 0 (both K and -K) in the polygon that survive the
 * pattern's structure factor. It is also the dimension of the real basis: variable 2p is
 * Re f(K_p) and 2p+1 is Im f(K_p) for the representative K_p of pair p < n_modes/2 (the one with
 * h > 0, or h == 0 and k > 0); f(-K_p) = f(K_p)*. Pairs are ordered by |K|, then by angle. */
size_t pk_fourier_n_modes(const pk_fourier *f);
/* Representative wavevector of pair p into *out. Returns PK_OK or PK_EINVAL (p out of range). */
int pk_fourier_pair(const pk_fourier *f, size_t p, pk_fourier_vec *out);
/* Number of nonzero impurity reciprocal vectors G that may couple two modes (all G != 0 in the
 * polygon; with truncate_couplings == 0, those that occur as the sum of two non-collinear modes,
 * i.e. with a nonzero weight in Eq. (quad)). */
size_t pk_fourier_n_couplings(const pk_fourier *f);

/* gamma at which the j-th lowest eigenvalue of D + gamma C (Eq. (quad): bending D, dilation C)
 * crosses zero: -1/mu_j (mu: the generalised eigenvalues of C x = mu D x), or INFINITY if
 * mu_j >= 0 or j >= n_modes. j = 0 is gamma_c. */
double pk_fourier_threshold(const pk_fourier *f, size_t j);
/* Number of generalised eigenvalues degenerate with the lowest (>= 1; see degeneracy_rtol). */
size_t pk_fourier_degeneracy(const pk_fourier *f);

/* The first unstable mode in the real basis, n_modes doubles, owned by f, Euclidean norm 1 (so
 * its amplitude is the paper's m1). It is the member of the lowest eigenspace whose heights at the
 * pattern's sites best match the pattern's spins (coefficients sum_i s_i z_j(d_i) over the
 * degenerate eigenvectors z_j); for a non-degenerate mode that only fixes the sign, so that the
 * heights follow the spins. The zigzag state's lowest eigenvalue is doubly degenerate (its
 * translate by one impurity spacing is an independent pattern with the same threshold). */
const double *pk_fourier_lowest_mode(const pk_fourier *f);
/* Height f(r) = sum_K f(K) exp(i K.r) at the Cartesian point (rx, ry) (a0) of the real-basis
 * amplitudes x (n_modes doubles, layout of pk_fourier_n_modes). */
double pk_fourier_eval(const pk_fourier *f, const double *x, double rx, double ry);

/* The pattern's period cell: vectors A1, A2 (Cartesian, a0), and its impurity sites. */
void pk_fourier_period_cell(const pk_fourier *f, double A1[2], double A2[2]);
size_t pk_fourier_n_sites(const pk_fourier *f);
/* Site i (< n_sites) of the period cell: Cartesian position r (a0) and its spin (+1 up, -1 down)
 * in the pattern. Returns PK_OK or PK_EINVAL. */
int pk_fourier_site(const pk_fourier *f, size_t i, double r[2], int *spin);

/* Landau expansion of Sec. III.A for the first unstable mode e (pk_fourier_lowest_mode) with
 * amplitude m1, f = m1*e: E/A = kappa*quad*(1 - gamma/gamma_c)*m1^2 + Y*quartic*m1^4. */
typedef struct {
    double gamma_c;
    double quad;          /* e^T D e in units of g0^4 (the paper: 1 at n = 1, ferro) */
    double quartic;       /* E4/(A Y m1^4) in units of g0^4, phonon wavevectors q = K'+K'' != 0
                             limited as the couplings are (truncate_couplings); the paper's
                             3/16 at n = 1, ferro */
    double quartic_all_q; /* the same with every q != 0 kept */
    double m1_coeff;      /* quad/(2*quartic): m1^2 = Omega0*m1_coeff*(gamma/gamma_c - 1)/gamma
                             (the paper's 8/3 at n = 1, ferro) */
    double height0;       /* f(0) for m1 = 1: height of the impurity at the origin, per m1 */
    double height_rel;    /* f(0) minus the mean of f over the corners of that impurity's cell
                             (hexagon of radius R, square of half-side R), per m1 */
    size_t degeneracy;    /* multiplicity of the lowest eigenvalue (>1: e is not unique) */
} pk_fourier_landau;

/* Fill *out for f's lowest mode. Returns PK_OK, PK_EINVAL (NULL out), PK_ENOMEM, or PK_ENUMERIC
 * if f has no unstable mode (gamma_c infinite). */
int pk_fourier_landau_get(const pk_fourier *f, pk_fourier_landau *out, pk_err *err);
/* Predicted amplitude m1 (a0) at gamma for impurity area Omega0 (a0^2): 0 for gamma <= gamma_c,
 * else sqrt(Omega0*m1_coeff*(gamma/gamma_c - 1)/gamma). NaN for non-finite or negative input. */
double pk_fourier_landau_m1(const pk_fourier_landau *l, double gamma, double omega0);

/* -- the threshold against the truncation (Figs. bz, compare, comparesq) -- */

typedef struct {
    int n;           /* Gmax = n*g0 */
    size_t n_modes;  /* number of height modes */
    double gamma_c;  /* lowest threshold */
    double gamma_c2; /* second threshold (equal to gamma_c if the lowest is degenerate) */
    size_t degeneracy;
} pk_fourier_row;

/* Linear fit gamma_c = intercept + slope*(g0/Gmax) over rows. */
typedef struct {
    double intercept;    /* gamma_c extrapolated to 1/Gmax = 0 */
    double slope;        /* d gamma_c / d(g0/Gmax) = d gamma_c / d(1/n) */
    double residual;     /* ||fit - data||_2 over the fitted rows */
    size_t n_points;     /* rows used */
    int n_first, n_last; /* smallest and largest n used */
} pk_fourier_fit;

/* Fit the rows (any order) by least squares (pk_dense_lstsq) after dropping the n_drop rows with
 * the smallest n (the paper drops two: "the two points with the fewest Fourier modes"). Returns
 * PK_OK, PK_EINVAL (NULL pointers, fewer than 2 rows left, non-finite gamma_c, repeated n), or
 * the LAPACK errors. */
int pk_fourier_fit_threshold(const pk_fourier_row *rows, size_t n_rows, size_t n_drop,
                             pk_fourier_fit *fit, pk_err *err);

/* Solve n = 1..n_max for the options o (o->n ignored) into rows (n_max entries, caller-owned).
 * Returns PK_OK or the first error of pk_fourier_create (the message names n). */
int pk_fourier_scan(const pk_fourier_opts *o, int n_max, pk_fourier_row *rows, pk_err *err);

#ifdef __cplusplus
}
#endif
#endif
