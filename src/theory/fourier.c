/* Continuum Fourier theory of the buckling threshold (paper Sec. III.A-B, IV.B, V.B): the
 * quadratic form of Eq. (quad) on the structure-factor-allowed reciprocal vectors of a height
 * pattern, truncated to the polygon of radius n*g0, its threshold as the generalised eigenproblem
 * C x = mu D x (via util/dense_internal.h), the Landau quartic coefficient of the first unstable
 * mode, and the linear extrapolation of gamma_c in 1/Gmax. Wavevectors are exact integer pairs
 * (h, k) on the impurity reciprocal basis over a common denominator, so every truncation test is
 * exact. */
#include "pucker/fourier.h"

#include <complex.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "theory/fourier_internal.h"
#include "util/dense_internal.h"
#include "util/util_internal.h"

/* -- patterns: period cell (rows of P, in impurity-lattice coordinates) and a spin basis -- */

typedef struct {
    long P[2][2];    /* period vectors A_i = P[i][0]*a1 + P[i][1]*a2 */
    size_t n_sites;  /* impurities per period cell = |det P| */
    long site[4][2]; /* site j at site[j][0]*a1 + site[j][1]*a2 */
    int spin[4];
} pattern_def;

/* Triangular host, impurity lattice a1 = (-3R/2, sqrt(3)R/2), a2 = (3R/2, sqrt(3)R/2) (dual to
 * Eqs. recip1-2). The striped and zigzag cells are the paper's: striped a1' = 3R x = a2 - a1,
 * a2' = sqrt(3)R y = a1 + a2, d2 = a2 down; zigzag a2' = 2 sqrt(3)R y = 2(a1 + a2), d2 = a2 and
 * d3 = a1 + a2 down, d4 = a1 + 2 a2 up. Square host: a1 = 2R x, a2 = 2R y. */
static const pattern_def tri_ferro = {{{1, 0}, {0, 1}}, 1, {{0, 0}}, {1}};
static const pattern_def tri_striped = {{{-1, 1}, {1, 1}}, 2, {{0, 0}, {0, 1}}, {1, -1}};
static const pattern_def tri_zigzag = {
    {{-1, 1}, {2, 2}}, 4, {{0, 0}, {0, 1}, {1, 1}, {1, 2}}, {1, -1, -1, 1}};
static const pattern_def sq_ferro = {{{1, 0}, {0, 1}}, 1, {{0, 0}}, {1}};
static const pattern_def sq_striped = {{{1, 0}, {0, 2}}, 2, {{0, 0}, {0, 1}}, {1, -1}};
static const pattern_def sq_checker = {{{1, 1}, {1, -1}}, 2, {{0, 0}, {1, 0}}, {1, -1}};

static const pattern_def *pattern_of(pk_lattice_kind lat, pk_fourier_pattern pat)
{
    if (lat == PK_LATTICE_TRI) {
        switch (pat) {
        case PK_PATTERN_FERRO:
            return &tri_ferro;
        case PK_PATTERN_STRIPED:
            return &tri_striped;
        case PK_PATTERN_ZIGZAG:
            return &tri_zigzag;
        default:
            return NULL;
        }
    }
    if (lat == PK_LATTICE_SQUARE) {
        switch (pat) {
        case PK_PATTERN_FERRO:
            return &sq_ferro;
        case PK_PATTERN_STRIPED:
            return &sq_striped;
        case PK_PATTERN_CHECKERBOARD:
            return &sq_checker;
        default:
            return NULL;
        }
    }
    return NULL;
}

static const char *const pattern_names[] = {"ferro", "striped", "zigzag", "checkerboard"};

const char *pk_fourier_pattern_name(pk_fourier_pattern pattern)
{
    const char *s = pk_name_of(pattern_names, PK_N_NAMES(pattern_names), (long)pattern);
    return s ? s : "unknown";
}

int pk_fourier_pattern_parse(const char *name, pk_lattice_kind lattice, pk_fourier_pattern *pattern,
                             pk_err *err)
{
    const char *states =
        lattice == PK_LATTICE_TRI ? "ferro, striped or zigzag" : "ferro, striped or checkerboard";
    if (!name || !pattern)
        return pk_err_set(err, PK_EINVAL, "pattern name must not be NULL");
    long i = pk_name_index(pattern_names, PK_N_NAMES(pattern_names), name);
    if (i >= 0) {
        if (!pattern_of(lattice, (pk_fourier_pattern)i))
            return pk_err_set(err, PK_EINVAL,
                              "pattern '%s' is not a state of the %s host lattice (use %s)", name,
                              pk_lattice_name(lattice), states);
        *pattern = (pk_fourier_pattern)i;
        return PK_OK;
    }
    return pk_err_set(err, PK_EINVAL, "unknown pattern '%s' (the %s host has %s)", name,
                      pk_lattice_name(lattice), states);
}

/* -- options -- */

pk_fourier_opts pk_fourier_opts_default(void)
{
    pk_fourier_opts o;
    o.lattice = PK_LATTICE_TRI;
    o.pattern = PK_PATTERN_FERRO;
    o.n = 1;
    o.R = 1.0;
    o.truncate_couplings = 1;
    o.degeneracy_rtol = 1e-9;
    return o;
}

/* n <= 64 bounds the integer tables; dense LAPACK is the practical limit long before that (the
 * triangular zigzag has 12 n(n+1) modes; the CLI stops at n = 16, the paper at 7). */
#define MAX_N 64

int pk_fourier_opts_check(const pk_fourier_opts *o, pk_err *err)
{
    if (!o)
        return pk_err_set(err, PK_EINVAL, "fourier options must not be NULL");
    if (o->lattice != PK_LATTICE_TRI && o->lattice != PK_LATTICE_SQUARE)
        return pk_err_set(err, PK_EINVAL, "unknown lattice kind %d", (int)o->lattice);
    if (!pattern_of(o->lattice, o->pattern))
        return pk_err_set(err, PK_EINVAL, "pattern %s (%d) is not a state of the %s host lattice",
                          pk_fourier_pattern_name(o->pattern), (int)o->pattern,
                          pk_lattice_name(o->lattice));
    if (o->n < 1 || o->n > MAX_N)
        return pk_err_set(err, PK_EINVAL, "truncation n must be in [1, %d] (got %d)", MAX_N, o->n);
    if (!(o->R > 0.0) || !isfinite(o->R))
        return pk_err_set(err, PK_EINVAL, "domain radius R must be finite and > 0 (got %g)", o->R);
    if (!(o->degeneracy_rtol >= 0.0) || !isfinite(o->degeneracy_rtol))
        return pk_err_set(err, PK_EINVAL, "degeneracy_rtol must be finite and >= 0 (got %g)",
                          o->degeneracy_rtol);
    return PK_OK;
}

/* -- the object -- */

struct pk_fourier {
    pk_fourier_opts o;
    const pattern_def *pat;
    long denom;   /* = n_sites of the pattern: K = (h G1 + k G2)/denom */
    double g0, v; /* reciprocal spacing, area per impurity */
    double G1[2], G2[2], a1[2], a2[2];
    size_t n_pairs;  /* n_modes/2 */
    long *ph, *pk;   /* pair representatives */
    double *kx, *ky; /* their Cartesian components */
    size_t n_coup;
    long *ch, *ck; /* coupling G (integer coords over denom) */
    double *D, *C, *mu, *Z, *low;
};

void pk_fourier_destroy(pk_fourier *f)
{
    if (!f)
        return;
    free(f->ph);
    free(f->pk);
    free(f->kx);
    free(f->ky);
    free(f->ch);
    free(f->ck);
    free(f->D);
    free(f->C);
    free(f->mu);
    free(f->Z);
    free(f->low);
    free(f);
}

/* Inside or on the polygon of radius n*g0, for integer coordinates over denom. The hexagon has
 * its corners at n*g0 along G3 = G2 - G1 and every 60 degrees, so its edge normals point at 30,
 * 90 and 150 degrees, at distance n*g0*sqrt(3)/2; the components of K = (h G1 + k G2)/denom along
 * them are g0*sqrt(3)/2 * (k, h + k, h)/denom. Hence |h|, |k|, |h + k| <= n*denom. */
static int in_polygon(const pk_fourier *f, long h, long k)
{
    long lim = (long)f->o.n * f->denom;
    if (labs(h) > lim || labs(k) > lim)
        return 0;
    return f->o.lattice == PK_LATTICE_SQUARE || labs(h + k) <= lim;
}

/* K.A_i in units of 2 pi is (h P_i0 + k P_i1)/denom: an integer for the pattern's reciprocal
 * lattice. */
static int in_pattern_lattice(const pk_fourier *f, long h, long k)
{
    for (int i = 0; i < 2; i++)
        if ((h * f->pat->P[i][0] + k * f->pat->P[i][1]) % f->denom != 0)
            return 0;
    return 1;
}

static int is_impurity_vector(const pk_fourier *f, long h, long k)
{
    return h % f->denom == 0 && k % f->denom == 0;
}

/* Geometric structure factor S(K) = sum_j s_j exp(i K.d_j) (paper's Eqs. striped, zigzagstruc);
 * K.d_j = 2 pi (h m_j + k n_j)/denom. */
static double complex structure_factor(const pk_fourier *f, long h, long k)
{
    double complex s = 0.0;
    for (size_t j = 0; j < f->pat->n_sites; j++) {
        long ph = h * f->pat->site[j][0] + k * f->pat->site[j][1];
        s += f->pat->spin[j] * cexp(2.0 * M_PI * I * (double)ph / (double)f->denom);
    }
    return s;
}

static void cart(const pk_fourier *f, long h, long k, double out[2])
{
    out[0] = ((double)h * f->G1[0] + (double)k * f->G2[0]) / (double)f->denom;
    out[1] = ((double)h * f->G1[1] + (double)k * f->G2[1]) / (double)f->denom;
}

/* |K|^2 * denom^2 / g0^2, exact: G1.G1 = G2.G2 = g0^2, G1.G2 = g0^2/2 (tri) or 0 (square). */
static long norm2_int(const pk_fourier *f, long h, long k)
{
    return f->o.lattice == PK_LATTICE_TRI ? h * h + k * k + h * k : h * h + k * k;
}

typedef struct {
    long h, k, n2;
    double ang;
} vec_key;

static int cmp_vec(const void *pa, const void *pb)
{
    const vec_key *a = pa, *b = pb;
    if (a->n2 != b->n2)
        return a->n2 < b->n2 ? -1 : 1;
    if (a->ang != b->ang)
        return a->ang < b->ang ? -1 : 1;
    return 0;
}

/* Collect and sort the vectors of the polygon accepted by keep(); only representatives (h > 0,
 * or h == 0 and k > 0) when reps_only. Returns the count, or SIZE_MAX on allocation failure. */
static size_t collect(const pk_fourier *f, int (*keep)(const pk_fourier *, long, long),
                      int reps_only, long **hs, long **ks)
{
    long lim = (long)f->o.n * f->denom;
    size_t cap = (size_t)(2 * lim + 1) * (size_t)(2 * lim + 1), cnt = 0;
    vec_key *keys = malloc(cap * sizeof *keys);
    if (!keys)
        return SIZE_MAX;
    for (long h = -lim; h <= lim; h++)
        for (long k = -lim; k <= lim; k++) {
            if ((h == 0 && k == 0) || !in_polygon(f, h, k) || !keep(f, h, k))
                continue;
            if (reps_only && !(h > 0 || (h == 0 && k > 0)))
                continue;
            double c[2];
            cart(f, h, k, c);
            keys[cnt++] = (vec_key){h, k, norm2_int(f, h, k), atan2(c[1], c[0])};
        }
    qsort(keys, cnt, sizeof *keys, cmp_vec);
    *hs = malloc((cnt ? cnt : 1) * sizeof **hs);
    *ks = malloc((cnt ? cnt : 1) * sizeof **ks);
    if (!*hs || !*ks) {
        free(keys);
        return SIZE_MAX;
    }
    for (size_t i = 0; i < cnt; i++) {
        (*hs)[i] = keys[i].h;
        (*ks)[i] = keys[i].k;
    }
    free(keys);
    return cnt;
}

/* A mode survives the structure factor: |S| is a sum of at most four denom-th roots of unity
 * with signs, a Gaussian integer here (denom <= 4), so it is either 0 or >= 1; 0.5 separates. */
static int keep_mode(const pk_fourier *f, long h, long k)
{
    return in_pattern_lattice(f, h, k) && cabs(structure_factor(f, h, k)) > 0.5;
}

static int keep_impurity(const pk_fourier *f, long h, long k)
{
    return is_impurity_vector(f, h, k);
}

/* w(K', K'') = |K' x K''|^2 / |K' + K''|^2 = -P^T_ab(K'+K'') K'_a K''_b (2D: P^T = t t). */
static double pair_weight(const double a[2], const double b[2])
{
    double cr = a[0] * b[1] - a[1] * b[0];
    double s0 = a[0] + b[0], s1 = a[1] + b[1];
    return cr * cr / (s0 * s0 + s1 * s1);
}

/* -- assemble D and C of Eq. (quad) -- */

static int assemble(pk_fourier *f, pk_err *err)
{
    size_t n = 2 * f->n_pairs;
    f->D = calloc(n, sizeof *f->D);
    f->C = calloc(n * n, sizeof *f->C);
    if (!f->D || !f->C)
        return pk_err_set(err, PK_ENOMEM, "out of memory for a %zu-mode quadratic form", n);
    for (size_t p = 0; p < f->n_pairs; p++) {
        double k2 = f->kx[p] * f->kx[p] + f->ky[p] * f->ky[p];
        /* (1/2) sum_K kappa K^4 |f(K)|^2 over K and -K: K^4 (a^2 + b^2) per pair. */
        f->D[2 * p] = f->D[2 * p + 1] = k2 * k2;
    }
    /* E2/A coupling = (Y Omega0/(4v)) sum_{K'+K''=-G} P^T K'K'' f(K')f(K'') (Eq. quad, c(q) =
     * (1/v) sum_G delta_{q,G}) = -gamma kappa/(4v) sum w f f. With f(s K_p) = a_p + i s b_p the
     * real part of f(K')f(K'') is a_p a_r - s s' b_p b_r; imaginary parts cancel in the sum. */
    long range = 2 * (long)f->o.n * f->denom; /* |coordinates| of K' + K'' */
    size_t side = (size_t)(2 * range + 1);
    unsigned char *seen = calloc(side * side, 1);
    if (!seen)
        return pk_err_set(err, PK_ENOMEM, "out of memory for the coupling table");
    for (size_t p = 0; p < f->n_pairs; p++)
        for (int s1 = 1; s1 >= -1; s1 -= 2)
            for (size_t r = 0; r < f->n_pairs; r++)
                for (int s2 = 1; s2 >= -1; s2 -= 2) {
                    long qh = s1 * f->ph[p] + s2 * f->ph[r], qk = s1 * f->pk[p] + s2 * f->pk[r];
                    if ((qh == 0 && qk == 0) || !is_impurity_vector(f, qh, qk))
                        continue;
                    if (f->o.truncate_couplings && !in_polygon(f, qh, qk))
                        continue;
                    double a[2] = {s1 * f->kx[p], s1 * f->ky[p]};
                    double b[2] = {s2 * f->kx[r], s2 * f->ky[r]};
                    double w = pair_weight(a, b), c0 = -w / (4.0 * f->v);
                    f->C[(2 * p) * n + 2 * r] += c0;
                    f->C[(2 * p + 1) * n + 2 * r + 1] -= (double)(s1 * s2) * c0;
                    /* collinear pairs (K'' = K', sum 2K') have weight exactly 0: no coupling */
                    if (w != 0.0)
                        seen[(size_t)(qh + range) * side + (size_t)(qk + range)] = 1;
                }
    /* The coupling list: every G of the polygon when truncating, else those that occurred. */
    if (f->o.truncate_couplings) {
        f->n_coup = collect(f, keep_impurity, 0, &f->ch, &f->ck);
    } else {
        size_t cnt = 0;
        for (size_t i = 0; i < side * side; i++)
            cnt += seen[i];
        vec_key *keys = malloc((cnt ? cnt : 1) * sizeof *keys);
        f->ch = malloc((cnt ? cnt : 1) * sizeof *f->ch);
        f->ck = malloc((cnt ? cnt : 1) * sizeof *f->ck);
        if (!keys || !f->ch || !f->ck) {
            free(keys);
            free(seen);
            return pk_err_set(err, PK_ENOMEM, "out of memory for the coupling list");
        }
        size_t j = 0;
        for (long h = -range; h <= range; h++)
            for (long k = -range; k <= range; k++)
                if (seen[(size_t)(h + range) * side + (size_t)(k + range)]) {
                    double c[2];
                    cart(f, h, k, c);
                    keys[j++] = (vec_key){h, k, norm2_int(f, h, k), atan2(c[1], c[0])};
                }
        qsort(keys, cnt, sizeof *keys, cmp_vec);
        for (size_t i = 0; i < cnt; i++) {
            f->ch[i] = keys[i].h;
            f->ck[i] = keys[i].k;
        }
        f->n_coup = cnt;
        free(keys);
    }
    free(seen);
    if (f->n_coup == SIZE_MAX)
        return pk_err_set(err, PK_ENOMEM, "out of memory for the coupling list");
    return PK_OK;
}

/* -- solve C x = mu D x -- */

static int solve(pk_fourier *f, pk_err *err)
{
    size_t n = 2 * f->n_pairs;
    double *Dm = calloc(n * n, sizeof *Dm);
    f->mu = malloc(n * sizeof *f->mu);
    f->Z = malloc(n * n * sizeof *f->Z);
    f->low = malloc(n * sizeof *f->low);
    if (!Dm || !f->mu || !f->Z || !f->low) {
        free(Dm);
        return pk_err_set(err, PK_ENOMEM, "out of memory for a %zu-mode eigenproblem", n);
    }
    for (size_t i = 0; i < n; i++)
        Dm[i * n + i] = f->D[i];
    int rc = pk_dense_eig_gen(n, f->C, Dm, f->mu, f->Z, err);
    free(Dm);
    if (rc != PK_OK)
        return rc;
    /* Lowest mode. In a degenerate lowest eigenspace (the zigzag state: translating it by one
     * impurity spacing gives an independent pattern with the same threshold) take the member
     * whose heights at the pattern's sites best match its spins: coefficients c_j =
     * sum_i s_i z_j(d_i). Any combination is still an eigenvector of mu_min. The same rule fixes
     * the sign of a non-degenerate mode. Then rescale to Euclidean norm 1 (the paper's m1). */
    size_t deg = pk_fourier_degeneracy(f);
    double *zj = malloc(n * sizeof *zj);
    if (!zj)
        return pk_err_set(err, PK_ENOMEM, "out of memory for the lowest mode");
    for (size_t i = 0; i < n; i++)
        f->low[i] = 0.0;
    for (size_t j = 0; j < deg; j++) {
        for (size_t i = 0; i < n; i++)
            zj[i] = f->Z[i * n + j];
        double c = 0.0;
        for (size_t s = 0; s < f->pat->n_sites; s++) {
            double r[2];
            pk_fourier_site(f, s, r, NULL);
            c += f->pat->spin[s] * pk_fourier_eval(f, zj, r[0], r[1]);
        }
        for (size_t i = 0; i < n; i++)
            f->low[i] += c * zj[i];
    }
    double nrm = 0.0;
    for (size_t i = 0; i < n; i++)
        nrm += f->low[i] * f->low[i];
    if (!(nrm > 0.0)) {
        /* The pattern is orthogonal to the whole eigenspace: keep LAPACK's first vector, with
         * its largest component positive. */
        size_t imax = 0;
        for (size_t i = 0; i < n; i++) {
            f->low[i] = f->Z[i * n];
            if (fabs(f->low[i]) > fabs(f->low[imax]))
                imax = i;
        }
        double sg = f->low[imax] > 0 ? 1.0 : -1.0;
        nrm = 0.0;
        for (size_t i = 0; i < n; i++) {
            f->low[i] *= sg;
            nrm += f->low[i] * f->low[i];
        }
    }
    free(zj);
    nrm = sqrt(nrm);
    for (size_t i = 0; i < n; i++)
        f->low[i] /= nrm;
    return PK_OK;
}

pk_fourier *pk_fourier_create(const pk_fourier_opts *o, pk_err *err)
{
    if (pk_fourier_opts_check(o, err) != PK_OK)
        return NULL;
    pk_fourier *f = calloc(1, sizeof *f);
    if (!f) {
        pk_err_set(err, PK_ENOMEM, "out of memory creating the Fourier problem");
        return NULL;
    }
    f->o = *o;
    f->pat = pattern_of(o->lattice, o->pattern);
    f->denom = (long)f->pat->n_sites;
    double R = o->R;
    if (o->lattice == PK_LATTICE_TRI) {
        f->g0 = 4.0 * M_PI / (3.0 * R);
        f->v = 1.5 * sqrt(3.0) * R * R;
        f->G1[0] = -0.5 * f->g0;
        f->G1[1] = 0.5 * sqrt(3.0) * f->g0;
        f->G2[0] = 0.5 * f->g0;
        f->G2[1] = 0.5 * sqrt(3.0) * f->g0;
        f->a1[0] = -1.5 * R;
        f->a1[1] = 0.5 * sqrt(3.0) * R;
        f->a2[0] = 1.5 * R;
        f->a2[1] = 0.5 * sqrt(3.0) * R;
    } else {
        f->g0 = M_PI / R;
        f->v = 4.0 * R * R;
        f->G1[0] = f->g0;
        f->G1[1] = 0.0;
        f->G2[0] = 0.0;
        f->G2[1] = f->g0;
        f->a1[0] = 2.0 * R;
        f->a1[1] = 0.0;
        f->a2[0] = 0.0;
        f->a2[1] = 2.0 * R;
    }
    f->n_pairs = collect(f, keep_mode, 1, &f->ph, &f->pk);
    if (f->n_pairs == SIZE_MAX)
        goto oom;
    if (f->n_pairs == 0 || 2 * f->n_pairs > PK_DENSE_MAX_DIM) {
        pk_err_set(err, PK_EINVAL, "%s %s at n = %d has %zu modes (need 1 to %d)",
                   pk_lattice_name(o->lattice), pk_fourier_pattern_name(o->pattern), o->n,
                   2 * f->n_pairs, PK_DENSE_MAX_DIM);
        goto fail;
    }
    f->kx = malloc(f->n_pairs * sizeof *f->kx);
    f->ky = malloc(f->n_pairs * sizeof *f->ky);
    if (!f->kx || !f->ky)
        goto oom;
    for (size_t p = 0; p < f->n_pairs; p++) {
        double c[2];
        cart(f, f->ph[p], f->pk[p], c);
        f->kx[p] = c[0];
        f->ky[p] = c[1];
    }
    if (assemble(f, err) != PK_OK || solve(f, err) != PK_OK)
        goto fail;
    return f;
oom:
    pk_err_set(err, PK_ENOMEM, "out of memory building the Fourier problem (n = %d)", o->n);
fail:
    pk_fourier_destroy(f);
    return NULL;
}

/* -- accessors -- */

PK_GETTER(pk_fourier_opts, pk_fourier_get_opts, pk_fourier, o)
PK_GETTER(double, pk_fourier_g0, pk_fourier, g0)
PK_GETTER(double, pk_fourier_cell_area, pk_fourier, v)

size_t pk_fourier_n_modes(const pk_fourier *f)
{
    return 2 * f->n_pairs;
}

static void fill_vec(const pk_fourier *f, long h, long k, pk_fourier_vec *out)
{
    double c[2];
    cart(f, h, k, c);
    out->h = h;
    out->k = k;
    out->denom = f->denom;
    out->kx = c[0];
    out->ky = c[1];
}

int pk_fourier_pair(const pk_fourier *f, size_t p, pk_fourier_vec *out)
{
    if (p >= f->n_pairs || !out)
        return PK_EINVAL;
    fill_vec(f, f->ph[p], f->pk[p], out);
    return PK_OK;
}

PK_GETTER(size_t, pk_fourier_n_couplings, pk_fourier, n_coup)

int pk_fourier_coupling(const pk_fourier *f, size_t i, pk_fourier_vec *out)
{
    if (i >= f->n_coup || !out)
        return PK_EINVAL;
    fill_vec(f, f->ch[i], f->ck[i], out);
    return PK_OK;
}

PK_GETTER(const double *, pk_fourier_bending, pk_fourier, D)
PK_GETTER(const double *, pk_fourier_coupling_matrix, pk_fourier, C)
PK_GETTER(const double *, pk_fourier_mu, pk_fourier, mu)

double pk_fourier_threshold(const pk_fourier *f, size_t j)
{
    if (j >= 2 * f->n_pairs || !(f->mu[j] < 0.0))
        return INFINITY;
    return -1.0 / f->mu[j];
}

size_t pk_fourier_degeneracy(const pk_fourier *f)
{
    size_t n = 2 * f->n_pairs, d = 1;
    while (d < n && fabs(f->mu[d] - f->mu[0]) <= f->o.degeneracy_rtol * fabs(f->mu[0]))
        d++;
    return d;
}

int pk_fourier_eigenvalues_at(const pk_fourier *f, double gamma, double *w, pk_err *err)
{
    if (!isfinite(gamma) || !w)
        return pk_err_set(err, PK_EINVAL,
                          "eigenvalues_at: gamma must be finite (got %g) and w "
                          "not NULL",
                          gamma);
    size_t n = 2 * f->n_pairs;
    double *H = malloc(n * n * sizeof *H);
    if (!H)
        return pk_err_set(err, PK_ENOMEM, "out of memory for a %zu x %zu matrix", n, n);
    for (size_t i = 0; i < n * n; i++)
        H[i] = gamma * f->C[i];
    for (size_t i = 0; i < n; i++)
        H[i * n + i] += f->D[i];
    int rc = pk_dense_eig_sym(n, H, w, NULL, err);
    free(H);
    return rc;
}

PK_GETTER(const double *, pk_fourier_eigenvectors, pk_fourier, Z)
PK_GETTER(const double *, pk_fourier_lowest_mode, pk_fourier, low)

double pk_fourier_eval(const pk_fourier *f, const double *x, double rx, double ry)
{
    /* f(r) = sum_p f(K_p) e^{iK_p.r} + c.c. = sum_p 2 (a_p cos K_p.r - b_p sin K_p.r) */
    double s = 0.0;
    for (size_t p = 0; p < f->n_pairs; p++) {
        double ph = f->kx[p] * rx + f->ky[p] * ry;
        s += 2.0 * (x[2 * p] * cos(ph) - x[2 * p + 1] * sin(ph));
    }
    return s;
}

void pk_fourier_period_cell(const pk_fourier *f, double A1[2], double A2[2])
{
    for (int c = 0; c < 2; c++) {
        A1[c] = (double)f->pat->P[0][0] * f->a1[c] + (double)f->pat->P[0][1] * f->a2[c];
        A2[c] = (double)f->pat->P[1][0] * f->a1[c] + (double)f->pat->P[1][1] * f->a2[c];
    }
}

size_t pk_fourier_n_sites(const pk_fourier *f)
{
    return f->pat->n_sites;
}

int pk_fourier_site(const pk_fourier *f, size_t i, double r[2], int *spin)
{
    if (i >= f->pat->n_sites || !r)
        return PK_EINVAL;
    for (int c = 0; c < 2; c++)
        r[c] = (double)f->pat->site[i][0] * f->a1[c] + (double)f->pat->site[i][1] * f->a2[c];
    if (spin)
        *spin = f->pat->spin[i];
    return PK_OK;
}

/* -- Landau expansion (Sec. III.A) -- */

int pk_fourier_quartic(const pk_fourier *f, const double *x, double *e4_poly, double *e4_all,
                       pk_err *err)
{
    if (!x)
        return pk_err_set(err, PK_EINVAL, "quartic: amplitudes must not be NULL");
    /* E4/A = (Y/2) sum_{q != 0} |Phi(q)|^2 with Phi(q) = P^T_ab(q) A_ab(q) = (1/2) sum_{K'+K''=q}
     * w(K', K'') f(K') f(K'') (the paper's E4, with A_ab the transform of (1/2) df df). Phi is
     * accumulated on the exact integer grid of q = K' + K''. */
    long range = 2 * (long)f->o.n * f->denom;
    size_t side = (size_t)(2 * range + 1);
    double complex *phi = calloc(side * side, sizeof *phi);
    if (!phi)
        return pk_err_set(err, PK_ENOMEM, "quartic: out of memory for the phonon table");
    for (size_t p = 0; p < f->n_pairs; p++)
        for (int s1 = 1; s1 >= -1; s1 -= 2)
            for (size_t r = 0; r < f->n_pairs; r++)
                for (int s2 = 1; s2 >= -1; s2 -= 2) {
                    long qh = s1 * f->ph[p] + s2 * f->ph[r], qk = s1 * f->pk[p] + s2 * f->pk[r];
                    if (qh == 0 && qk == 0)
                        continue;
                    double a[2] = {s1 * f->kx[p], s1 * f->ky[p]};
                    double b[2] = {s2 * f->kx[r], s2 * f->ky[r]};
                    double complex fa = x[2 * p] + I * (double)s1 * x[2 * p + 1];
                    double complex fb = x[2 * r] + I * (double)s2 * x[2 * r + 1];
                    phi[(size_t)(qh + range) * side + (size_t)(qk + range)] +=
                        0.5 * pair_weight(a, b) * fa * fb;
                }
    double q_all = 0.0, q_poly = 0.0;
    for (long h = -range; h <= range; h++)
        for (long k = -range; k <= range; k++) {
            double complex ph = phi[(size_t)(h + range) * side + (size_t)(k + range)];
            double t = 0.5 * creal(ph * conj(ph));
            q_all += t;
            if (in_polygon(f, h, k))
                q_poly += t;
        }
    free(phi);
    if (e4_poly)
        *e4_poly = q_poly;
    if (e4_all)
        *e4_all = q_all;
    return PK_OK;
}

int pk_fourier_landau_get(const pk_fourier *f, pk_fourier_landau *out, pk_err *err)
{
    if (!out)
        return pk_err_set(err, PK_EINVAL, "landau: output must not be NULL");
    double gc = pk_fourier_threshold(f, 0);
    if (!isfinite(gc))
        return pk_err_set(err, PK_ENUMERIC, "landau: %s %s at n = %d has no unstable mode",
                          pk_lattice_name(f->o.lattice), pk_fourier_pattern_name(f->o.pattern),
                          f->o.n);
    const double *e = f->low;
    size_t n = 2 * f->n_pairs;
    double g4 = pow(f->g0, 4.0);
    double quad = 0.0;
    for (size_t i = 0; i < n; i++)
        quad += f->D[i] * e[i] * e[i];
    double q_poly, q_all;
    int rc = pk_fourier_quartic(f, e, &q_poly, &q_all, err);
    if (rc != PK_OK)
        return rc;
    out->gamma_c = gc;
    out->quad = quad / g4;
    out->quartic = (f->o.truncate_couplings ? q_poly : q_all) / g4;
    out->quartic_all_q = q_all / g4;
    out->m1_coeff = out->quad / (2.0 * out->quartic);
    out->height0 = pk_fourier_eval(f, e, 0.0, 0.0);
    /* Corners of the impurity's cell: hexagon of radius R (corners along x and every 60
     * degrees, half-way between three impurities), or the square of half-side R. */
    double R = f->o.R, corner = 0.0;
    if (f->o.lattice == PK_LATTICE_TRI) {
        for (int c = 0; c < 6; c++)
            corner += pk_fourier_eval(f, e, R * cos(c * M_PI / 3.0), R * sin(c * M_PI / 3.0));
        corner /= 6.0;
    } else {
        for (int c = 0; c < 4; c++)
            corner += pk_fourier_eval(f, e, (c & 1) ? R : -R, (c & 2) ? R : -R);
        corner /= 4.0;
    }
    out->height_rel = out->height0 - corner;
    out->degeneracy = pk_fourier_degeneracy(f);
    return PK_OK;
}

double pk_fourier_landau_m1(const pk_fourier_landau *l, double gamma, double omega0)
{
    if (!l || !isfinite(gamma) || !isfinite(omega0) || gamma < 0.0 || omega0 < 0.0)
        return NAN;
    if (gamma <= l->gamma_c)
        return 0.0;
    return sqrt(omega0 * l->m1_coeff * (gamma / l->gamma_c - 1.0) / gamma);
}

/* -- scan and extrapolation -- */

int pk_fourier_scan(const pk_fourier_opts *o, int n_max, pk_fourier_row *rows, pk_err *err)
{
    if (!o || !rows || n_max < 1)
        return pk_err_set(err, PK_EINVAL, "scan: need options, rows and n_max >= 1 (got %d)",
                          n_max);
    for (int n = 1; n <= n_max; n++) {
        pk_fourier_opts on = *o;
        on.n = n;
        pk_fourier *f = pk_fourier_create(&on, err);
        if (!f)
            return err ? err->code : PK_EINVAL;
        rows[n - 1].n = n;
        rows[n - 1].n_modes = pk_fourier_n_modes(f);
        rows[n - 1].gamma_c = pk_fourier_threshold(f, 0);
        rows[n - 1].gamma_c2 = pk_fourier_threshold(f, 1);
        rows[n - 1].degeneracy = pk_fourier_degeneracy(f);
        pk_fourier_destroy(f);
    }
    return PK_OK;
}

static int cmp_row_n(const void *pa, const void *pb)
{
    const pk_fourier_row *a = pa, *b = pb;
    return (a->n > b->n) - (a->n < b->n);
}

int pk_fourier_fit_threshold(const pk_fourier_row *rows, size_t n_rows, size_t n_drop,
                             pk_fourier_fit *fit, pk_err *err)
{
    if (!rows || !fit)
        return pk_err_set(err, PK_EINVAL, "fit: rows and fit must not be NULL");
    if (n_rows < n_drop + 2)
        return pk_err_set(err, PK_EINVAL,
                          "fit: %zu rows leave fewer than 2 points after dropping %zu", n_rows,
                          n_drop);
    pk_fourier_row *s = malloc(n_rows * sizeof *s);
    size_t m = n_rows - n_drop;
    double *A = malloc(2 * m * sizeof *A), *y = malloc(m * sizeof *y);
    int rc;
    if (!s || !A || !y) {
        rc = pk_err_set(err, PK_ENOMEM, "fit: out of memory");
        goto done;
    }
    memcpy(s, rows, n_rows * sizeof *s);
    qsort(s, n_rows, sizeof *s, cmp_row_n);
    for (size_t i = 0; i < n_rows; i++) {
        if (s[i].n < 1 || (i > 0 && s[i].n == s[i - 1].n)) {
            rc = pk_err_set(err, PK_EINVAL, "fit: row n = %d is invalid or repeated", s[i].n);
            goto done;
        }
        if (i >= n_drop && !isfinite(s[i].gamma_c)) {
            rc = pk_err_set(err, PK_EINVAL, "fit: gamma_c at n = %d is not finite", s[i].n);
            goto done;
        }
    }
    for (size_t i = 0; i < m; i++) {
        A[2 * i] = 1.0;
        A[2 * i + 1] = 1.0 / (double)s[n_drop + i].n; /* g0/Gmax */
        y[i] = s[n_drop + i].gamma_c;
    }
    double x[2];
    pk_dense_lstsq_info info;
    rc = pk_dense_lstsq(m, 2, A, y, 0.0, x, NULL, &info, err);
    if (rc != PK_OK)
        goto done;
    fit->intercept = x[0];
    fit->slope = x[1];
    fit->residual = info.residual;
    fit->n_points = m;
    fit->n_first = s[n_drop].n;
    fit->n_last = s[n_rows - 1].n;
done:
    free(s);
    free(A);
    free(y);
    return rc;
}
