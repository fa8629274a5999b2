/* Mixed-radix discrete Fourier transforms on the twisted node grid of a periodic cell
 * (precond_fft_internal.h): recursive decimation in time (Cooley-Tukey) with radix-4, 2 and 3
 * butterflies and a generic one for the other primes, rows then a twist then columns. */
#include "stability/precond_fft_internal.h"

#include <math.h>
#include <stdlib.h>

#define MAX_FACTORS 64

typedef struct {
    size_t n;
    int n_fac;
    int fac[MAX_FACTORS];
    pc_cplx *tw, *twc; /* tw[t] = exp(-2 pi i t / n), twc its conjugate */
} plan1;

struct pc_fft {
    size_t nf, ns;
    plan1 pf, ps;
    pc_cplx *twist; /* ns * nf: exp(-2 pi i k twist u / (nf ns)) at u * nf + k */
    pc_cplx *a, *b; /* max(nf, ns) each */
};

static pc_cplx cmul(pc_cplx x, pc_cplx y)
{
    pc_cplx r = {x.re * y.re - x.im * y.im, x.re * y.im + x.im * y.re};
    return r;
}

static pc_cplx cconj(pc_cplx x)
{
    pc_cplx r = {x.re, -x.im};
    return r;
}

/* Factor n into 4s first, then 2, 3, 5, ...; 0 when a prime factor exceeds PC_FFT_MAX_PRIME. */
static int plan1_init(plan1 *p, size_t n)
{
    p->n = n;
    p->n_fac = 0;
    size_t m = n;
    while (m % 4 == 0 && p->n_fac < MAX_FACTORS) {
        p->fac[p->n_fac++] = 4;
        m /= 4;
    }
    for (size_t f = 2; m > 1 && p->n_fac < MAX_FACTORS;) {
        if (m % f == 0) {
            if (f > PC_FFT_MAX_PRIME)
                return 0;
            p->fac[p->n_fac++] = (int)f;
            m /= f;
        } else {
            f++;
        }
    }
    if (m > 1)
        return 0;
    p->tw = malloc((n ? n : 1) * sizeof *p->tw);
    p->twc = malloc((n ? n : 1) * sizeof *p->twc);
    if (!p->tw || !p->twc)
        return -1;
    for (size_t t = 0; t < n; t++) {
        double ang = -2.0 * M_PI * (double)t / (double)n;
        p->tw[t].re = cos(ang);
        p->tw[t].im = sin(ang);
        p->twc[t] = cconj(p->tw[t]);
    }
    return 1;
}

/* out[0..n) = DFT of in[0], in[is], ..., in[(n-1) is]; W is the plan's table of length
 * N = n * ts, conjugated for the inverse (inv = 1: the conjugate transform, unnormalised). */
static void fft1(const pc_cplx *in, size_t is, pc_cplx *out, size_t n, const int *fac,
                 const pc_cplx *W, size_t ts, int inv)
{
    if (n == 1) {
        out[0] = in[0];
        return;
    }
    int p = fac[0];
    size_t m = n / (size_t)p;
    if (m == 1) /* the last factor: its sub-transforms of length 1 are copies */
        for (int r = 0; r < p; r++)
            out[r] = in[(size_t)r * is];
    else
        for (int r = 0; r < p; r++)
            fft1(in + (size_t)r * is, is * (size_t)p, out + (size_t)r * m, m, fac + 1, W,
                 ts * (size_t)p, inv);
    if (p == 2) {
        for (size_t k = 0; k < m; k++) {
            pc_cplx t0 = out[k], t1 = cmul(out[m + k], W[k * ts]);
            out[k].re = t0.re + t1.re;
            out[k].im = t0.im + t1.im;
            out[m + k].re = t0.re - t1.re;
            out[m + k].im = t0.im - t1.im;
        }
    } else if (p == 4) {
        /* -i d forward, +i d inverse */
        double sg = inv ? -1.0 : 1.0;
        for (size_t k = 0; k < m; k++) {
            pc_cplx t0 = out[k], t1 = cmul(out[m + k], W[k * ts]),
                    t2 = cmul(out[2 * m + k], W[2 * k * ts]),
                    t3 = cmul(out[3 * m + k], W[3 * k * ts]);
            double are = t0.re + t2.re, aim = t0.im + t2.im;
            double bre = t0.re - t2.re, bim = t0.im - t2.im;
            double cre = t1.re + t3.re, cim = t1.im + t3.im;
            double dre = sg * (t1.im - t3.im), dim = -sg * (t1.re - t3.re);
            out[k].re = are + cre;
            out[k].im = aim + cim;
            out[2 * m + k].re = are - cre;
            out[2 * m + k].im = aim - cim;
            out[m + k].re = bre + dre;
            out[m + k].im = bim + dim;
            out[3 * m + k].re = bre - dre;
            out[3 * m + k].im = bim - dim;
        }
    } else if (p == 3) {
        /* X1 = c - i h d forward, c + i h d inverse; X2 the other sign */
        const double h = (inv ? -1.0 : 1.0) * 0.86602540378443864676; /* sqrt(3) / 2 */
        for (size_t k = 0; k < m; k++) {
            pc_cplx t0 = out[k], t1 = cmul(out[m + k], W[k * ts]),
                    t2 = cmul(out[2 * m + k], W[2 * k * ts]);
            double sre = t1.re + t2.re, sim = t1.im + t2.im;
            double dre = t1.re - t2.re, dim = t1.im - t2.im;
            double cre = t0.re - 0.5 * sre, cim = t0.im - 0.5 * sim;
            double ere = h * dim, eim = -h * dre;
            out[k].re = t0.re + sre;
            out[k].im = t0.im + sim;
            out[m + k].re = cre + ere;
            out[m + k].im = cim + eim;
            out[2 * m + k].re = cre - ere;
            out[2 * m + k].im = cim - eim;
        }
    } else {
        pc_cplx t[PC_FFT_MAX_PRIME];
        size_t wp = ts * m; /* w_p^a = W[a * wp] */
        for (size_t k = 0; k < m; k++) {
            t[0] = out[k];
            for (int r = 1; r < p; r++)
                t[r] = cmul(out[(size_t)r * m + k], W[(size_t)r * k * ts]);
            for (int q = 0; q < p; q++) {
                pc_cplx acc = t[0];
                for (int r = 1; r < p; r++) {
                    pc_cplx y = cmul(t[r], W[(size_t)((r * q) % p) * wp]);
                    acc.re += y.re;
                    acc.im += y.im;
                }
                out[(size_t)q * m + k] = acc;
            }
        }
    }
}

pc_fft *pc_fft_create(size_t n_fast, size_t n_slow, long twist, int *too_big)
{
    *too_big = 0;
    if (n_fast == 0 || n_slow == 0)
        return NULL;
    pc_fft *f = calloc(1, sizeof *f);
    if (!f)
        return NULL;
    f->nf = n_fast;
    f->ns = n_slow;
    int a = plan1_init(&f->pf, n_fast), b = a > 0 ? plan1_init(&f->ps, n_slow) : a;
    if (a <= 0 || b <= 0) {
        *too_big = a == 0 || b == 0;
        pc_fft_destroy(f);
        return NULL;
    }
    size_t big = n_fast > n_slow ? n_fast : n_slow;
    f->twist = malloc(n_fast * n_slow * sizeof *f->twist);
    f->a = malloc(big * sizeof *f->a);
    f->b = malloc(big * sizeof *f->b);
    if (!f->twist || !f->a || !f->b) {
        pc_fft_destroy(f);
        return NULL;
    }
    long nf = (long)n_fast, s = ((twist % nf) + nf) % nf;
    /* exponent k s u / (nf ns), k s reduced mod nf ns to keep the angle's argument small */
    unsigned long long period = (unsigned long long)n_fast * n_slow;
    for (size_t u = 0; u < n_slow; u++)
        for (size_t k = 0; k < n_fast; k++) {
            unsigned long long e =
                ((unsigned long long)k * (unsigned long long)s % period) * u % period;
            double ang = -2.0 * M_PI * (double)e / (double)period;
            f->twist[u * n_fast + k].re = cos(ang);
            f->twist[u * n_fast + k].im = sin(ang);
        }
    return f;
}

void pc_fft_destroy(pc_fft *f)
{
    if (!f)
        return;
    free(f->pf.tw);
    free(f->ps.tw);
    free(f->pf.twc);
    free(f->ps.twc);
    free(f->twist);
    free(f->a);
    free(f->b);
    free(f);
}

static void rows(pc_fft *f, pc_cplx *x, int inv)
{
    size_t nf = f->nf;
    for (size_t u = 0; u < f->ns; u++) {
        pc_cplx *row = x + u * nf;
        for (size_t v = 0; v < nf; v++)
            f->a[v] = row[v];
        fft1(f->a, 1, row, nf, f->pf.fac, inv ? f->pf.twc : f->pf.tw, 1, inv);
    }
}

static void cols(pc_fft *f, pc_cplx *x, int inv)
{
    size_t nf = f->nf, ns = f->ns;
    for (size_t k = 0; k < nf; k++) {
        for (size_t u = 0; u < ns; u++)
            f->a[u] = x[u * nf + k];
        fft1(f->a, 1, f->b, ns, f->ps.fac, inv ? f->ps.twc : f->ps.tw, 1, inv);
        for (size_t l = 0; l < ns; l++)
            x[l * nf + k] = f->b[l];
    }
}

void pc_fft_forward(pc_fft *f, pc_cplx *x)
{
    size_t n = f->nf * f->ns;
    rows(f, x, 0);
    for (size_t i = 0; i < n; i++)
        x[i] = cmul(x[i], f->twist[i]);
    cols(f, x, 0);
}

void pc_fft_inverse(pc_fft *f, pc_cplx *x)
{
    size_t n = f->nf * f->ns;
    cols(f, x, 1);
    for (size_t i = 0; i < n; i++)
        x[i] = cmul(x[i], cconj(f->twist[i]));
    rows(f, x, 1);
    double s = 1.0 / (double)n;
    for (size_t i = 0; i < n; i++) {
        x[i].re *= s;
        x[i].im *= s;
    }
}
