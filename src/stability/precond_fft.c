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
    pc_cplx *tw; /* tw[t] = exp(-2 pi i t / n) */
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
    if (!p->tw)
        return -1;
    for (size_t t = 0; t < n; t++) {
        double ang = -2.0 * M_PI * (double)t / (double)n;
        p->tw[t].re = cos(ang);
        p->tw[t].im = sin(ang);
    }
    return 1;
}

/* out[0..n) = DFT of in[0], in[is], ..., in[(n-1) is]; the plan's table has length N = n * ts;
 * inv: the conjugate transform (unnormalised). */
static void fft1(const pc_cplx *in, size_t is, pc_cplx *out, size_t n, const int *fac,
                 const pc_cplx *tw, size_t ts, int inv)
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
            fft1(in + (size_t)r * is, is * (size_t)p, out + (size_t)r * m, m, fac + 1, tw,
                 ts * (size_t)p, inv);
    pc_cplx t[PC_FFT_MAX_PRIME];
    for (size_t k = 0; k < m; k++) {
        t[0] = out[k];
        for (int r = 1; r < p; r++) {
            pc_cplx w = tw[(size_t)r * k * ts];
            t[r] = cmul(out[(size_t)r * m + k], inv ? cconj(w) : w);
        }
        if (p == 2) {
            out[k].re = t[0].re + t[1].re;
            out[k].im = t[0].im + t[1].im;
            out[m + k].re = t[0].re - t[1].re;
            out[m + k].im = t[0].im - t[1].im;
        } else if (p == 4) {
            pc_cplx a = {t[0].re + t[2].re, t[0].im + t[2].im};
            pc_cplx b = {t[0].re - t[2].re, t[0].im - t[2].im};
            pc_cplx c = {t[1].re + t[3].re, t[1].im + t[3].im};
            pc_cplx d = {t[1].re - t[3].re, t[1].im - t[3].im};
            /* -i d forward, +i d inverse */
            pc_cplx md = inv ? (pc_cplx){-d.im, d.re} : (pc_cplx){d.im, -d.re};
            out[k].re = a.re + c.re;
            out[k].im = a.im + c.im;
            out[2 * m + k].re = a.re - c.re;
            out[2 * m + k].im = a.im - c.im;
            out[m + k].re = b.re + md.re;
            out[m + k].im = b.im + md.im;
            out[3 * m + k].re = b.re - md.re;
            out[3 * m + k].im = b.im - md.im;
        } else if (p == 3) {
            const double h = 0.86602540378443864676; /* sqrt(3) / 2 */
            pc_cplx s = {t[1].re + t[2].re, t[1].im + t[2].im};
            pc_cplx d = {t[1].re - t[2].re, t[1].im - t[2].im};
            pc_cplx c = {t[0].re - 0.5 * s.re, t[0].im - 0.5 * s.im};
            /* X1 = c - i h d forward, c + i h d inverse; X2 the other sign */
            pc_cplx e = inv ? (pc_cplx){-h * d.im, h * d.re} : (pc_cplx){h * d.im, -h * d.re};
            out[k].re = t[0].re + s.re;
            out[k].im = t[0].im + s.im;
            out[m + k].re = c.re + e.re;
            out[m + k].im = c.im + e.im;
            out[2 * m + k].re = c.re - e.re;
            out[2 * m + k].im = c.im - e.im;
        } else {
            size_t wp = ts * m; /* w_p^a = tw[a * wp] */
            for (int q = 0; q < p; q++) {
                pc_cplx acc = t[0];
                for (int r = 1; r < p; r++) {
                    pc_cplx w = tw[(size_t)((r * q) % p) * wp];
                    pc_cplx y = cmul(t[r], inv ? cconj(w) : w);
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
    int a = plan1_init(&f->pf, n_fast), b = a > 0 ? plan1_init(&f->ps, n_slow) : 0;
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
        fft1(f->a, 1, row, nf, f->pf.fac, f->pf.tw, 1, inv);
    }
}

static void cols(pc_fft *f, pc_cplx *x, int inv)
{
    size_t nf = f->nf, ns = f->ns;
    for (size_t k = 0; k < nf; k++) {
        for (size_t u = 0; u < ns; u++)
            f->a[u] = x[u * nf + k];
        fft1(f->a, 1, f->b, ns, f->ps.fac, f->ps.tw, 1, inv);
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
