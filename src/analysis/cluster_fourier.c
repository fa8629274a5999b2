/* The long-range pair term of the cluster expansion (cluster.h, docs/cluster.md): the quadratic
 * energy of Eq. (quad) (fourier.h) of the height pattern f(K) = s(K), the spins' Fourier
 * components, truncated to the polygon of radius n g0. Because s(K + G) = s(K) for every impurity
 * reciprocal vector G, it is diagonal in the superlattice's Brillouin zone:
 * F = sum_q |s(q)|^2 Vq(q), Vq(q) = sum_{K = q + G in the polygon} V(K), an effective pair
 * interaction of all ranges (on a cell: j2 below).
 *
 * Coordinates: the superlattice b1 = (1, 0), b2 = (1/2, sqrt3/2) (tri) or (0, 1) (square), |b1| =
 * 1; reciprocal vectors b_i* . b_j = 2 pi delta_ij, |b*| = g0 (4 pi/sqrt3 or 2 pi), at 120 degrees
 * on the triangular superlattice. A wavevector is K = (h b1* + k b2*)/N with integers h, k, so
 * K.(u b1 + v b2) = 2 pi (h u + k v)/N, |K|^2 = g0^2 (h^2 + k^2 - h k)/N^2 (tri) or
 * g0^2 (h^2 + k^2)/N^2, and the polygon is |h|, |k|, |h - k| <= n N (the hexagon with corners at
 * n times the first shell of G, as in fourier.c for its basis at 60 degrees) or |h|, |k| <= n N. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "cluster_internal.h"

static int in_polygon(pk_lattice_kind kind, long lim, long h, long k)
{
    if (labs(h) > lim || labs(k) > lim)
        return 0;
    return kind == PK_LATTICE_SQUARE || labs(h - k) <= lim;
}

static long norm2(pk_lattice_kind kind, long h, long k)
{
    return kind == PK_LATTICE_TRI ? h * h + k * k - h * k : h * h + k * k;
}

int cluster_fourier_default_n(const pk_superlattice *sl)
{
    /* host Brillouin zone (corner 4 pi/3 or half-side pi, a0 = 1) over g0 = 4 pi/(sqrt3 |b1|) or
       2 pi/|b1|, |b1| in host spacings */
    double b1 = sl->kind == PK_LATTICE_TRI
                    ? sqrt((double)(sl->n * sl->n + sl->n * sl->m + sl->m * sl->m))
                    : sqrt((double)(sl->n * sl->n + sl->m * sl->m));
    double r = sl->kind == PK_LATTICE_TRI ? b1 / sqrt(3.0) : b1 / 2.0;
    int n = (int)floor(r + 1e-9);
    if (n < 1)
        n = 1;
    return n > PK_CLUSTER_MAX_FOURIER_N ? PK_CLUSTER_MAX_FOURIER_N : n;
}

/* Vq at q = (a b1* + b b2*)/N, in units of g0^4. */
static double vq(const cluster_fourier *kf, long a, long b, long N)
{
    const pk_lattice_kind kind = kf->kind;
    const long n = kf->n, lim = n * N;
    /* v g0^2: (sqrt3/2)(4 pi/sqrt3)^2 = 8 pi^2/sqrt3, or 4 pi^2 (docs/fourier.md) */
    const double vg2 = kind == PK_LATTICE_TRI ? 8.0 * M_PI * M_PI / sqrt(3.0) : 4.0 * M_PI * M_PI;
    /* |b1* x b2*| / g0^2 */
    const double sin_ab = kind == PK_LATTICE_TRI ? sqrt(3.0) / 2.0 : 1.0;
    const double cdil = kf->gamma / (4.0 * vg2);
    const double nn = (double)N;
    long i0 = a % N, j0 = b % N;
    if (i0 < 0)
        i0 += N;
    if (j0 < 0)
        j0 += N;
    double sum = 0.0;
    for (long h = i0 - ((i0 + lim) / N) * N; h <= lim; h += N)
        for (long k = j0 - ((j0 + lim) / N) * N; k <= lim; k += N) {
            if ((h == 0 && k == 0) || !in_polygon(kind, lim, h, k))
                continue;
            double k2 = (double)norm2(kind, h, k) / (nn * nn);
            double v = 0.5 * k2 * k2, c = 0.0;
            for (long gh = -n; gh <= n; gh++)
                for (long gk = -n; gk <= n; gk++) {
                    if ((gh == 0 && gk == 0) || !in_polygon(kind, n, gh, gk))
                        continue;
                    long h2 = -gh * N - h, k2i = -gk * N - k; /* K'' = -G - K */
                    if ((h2 == 0 && k2i == 0) || !in_polygon(kind, lim, h2, k2i))
                        continue;
                    double cr = (double)(h * gk - k * gh) / nn * sin_ab;
                    c += cr * cr / (double)norm2(kind, gh, gk);
                }
            sum += v - cdil * c;
        }
    return sum;
}

void cluster_fourier_free(cluster_fourier *k)
{
    if (!k)
        return;
    for (int N = 0; N <= CLUSTER_FOURIER_TABLE_N; N++) {
        free(k->vt[N]);
        k->vt[N] = NULL;
    }
}

int cluster_fourier_init(cluster_fourier *k, pk_err *err)
{
    memset(k->vt, 0, sizeof k->vt);
    for (long N = 1; N <= CLUSTER_FOURIER_TABLE_N; N++) {
        double *t = malloc((size_t)(N * N) * sizeof *t);
        if (!t) {
            cluster_fourier_free(k);
            return pk_err_set(err, PK_ENOMEM, "out of memory for the fourier kernel tables");
        }
        for (long a = 0; a < N; a++)
            for (long b = 0; b < N; b++)
                t[a * N + b] = vq(k, a, b, N);
        k->vt[N] = t;
    }
    return PK_OK;
}

static double vq_of(const cluster_fourier *k, long a, long b, long N)
{
    return N <= CLUSTER_FOURIER_TABLE_N ? k->vt[N][a * N + b] : vq(k, a, b, N);
}

/* The wavevectors of h's reciprocal lattice modulo the impurity reciprocal lattice: (a, b) in
 * [0, N)^2 with K.A an integer multiple of 2 pi for A = (p, q) and (0, r): (a p + b q) and b r
 * divisible by N. Exactly N of them. Returns their number written to ab (2N longs). */
static size_t cell_q(pk_hnf h, long *ab)
{
    const long N = h.p * h.r;
    size_t m = 0;
    for (long b = 0; b < N; b += h.p) /* b r = 0 mod p r: b a multiple of p */
        for (long a = 0; a < N; a++)
            if ((a * h.p + b * h.q) % N == 0) {
                ab[2 * m] = a;
                ab[2 * m + 1] = b;
                m++;
            }
    return m;
}

int cluster_fourier_feature(const cluster_fourier *k, pk_hnf h, const signed char *spins, double *f,
                            pk_err *err)
{
    const long N = h.p * h.r;
    long *ab = malloc((size_t)(2 * N) * sizeof *ab);
    if (!ab)
        return pk_err_set(err, PK_ENOMEM, "out of memory for the fourier term of %ld sites", N);
    size_t m = cell_q(h, ab);
    double sum = 0.0;
    for (size_t iq = 0; iq < m; iq++) {
        long a = ab[2 * iq], b = ab[2 * iq + 1];
        double re = 0.0, im = 0.0;
        for (long j = 0; j < N; j++) {
            long u = j / h.r, v = j % h.r;
            double ph = 2.0 * M_PI * (double)((a * u + b * v) % N) / (double)N;
            re += spins[j] * cos(ph);
            im -= spins[j] * sin(ph);
        }
        re /= (double)N;
        im /= (double)N;
        sum += (re * re + im * im) * vq_of(k, a, b, N);
    }
    free(ab);
    *f = sum;
    return PK_OK;
}

int cluster_fourier_pairs(const cluster_fourier *k, pk_hnf h, double *j2, pk_err *err)
{
    const long N = h.p * h.r;
    long *ab = malloc((size_t)(2 * N) * sizeof *ab);
    double *v = malloc((size_t)N * sizeof *v);
    if (!ab || !v) {
        free(ab);
        free(v);
        return pk_err_set(err, PK_ENOMEM, "out of memory for the fourier term of %ld sites", N);
    }
    size_t m = cell_q(h, ab);
    for (size_t iq = 0; iq < m; iq++)
        v[iq] = vq_of(k, ab[2 * iq], ab[2 * iq + 1], N);
    for (long t = 0; t < N; t++) {
        long du = t / h.r, dv = t % h.r;
        double s = 0.0;
        for (size_t iq = 0; iq < m; iq++) {
            long ph = (ab[2 * iq] * du + ab[2 * iq + 1] * dv) % N;
            s += v[iq] * cos(2.0 * M_PI * (double)ph / (double)N);
        }
        j2[pk_hnf_index(h, du, dv)] = s / ((double)N * (double)N);
    }
    free(ab);
    free(v);
    return PK_OK;
}
