/* Harmonic TST rates (Vineyard) on a catalog's network, escapes, and mean first-passage times by
 * the master equation (kinetics.h; units and the approximation there). */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "pucker/kinetics.h"
#include "util/dense_internal.h"
#include "util/util_internal.h"

double pk_htst_rate(double ln_prod_min, double ln_prod_saddle, double barrier, double T)
{
    if (!(T > 0.0) || !isfinite(T) || !isfinite(ln_prod_min) || !isfinite(ln_prod_saddle) ||
        !(barrier >= 0.0))
        return NAN;
    return exp(0.5 * (ln_prod_min - ln_prod_saddle) - barrier / T) / (2.0 * M_PI);
}

double pk_htst_free_energy(double energy, double ln_prod, double T)
{
    return energy + 0.5 * T * ln_prod;
}

static int check_T(double T, pk_err *err)
{
    if (!(T > 0.0) || !isfinite(T))
        return pk_err_set(err, PK_EINVAL, "temperature T must be > 0 and finite (got %g)", T);
    return PK_OK;
}

/* check_T, then *nm = the number of minima of n, and from and to both in 0..*nm-1. */
static int check_T_pair(const pk_network *n, double T, size_t from, size_t to, size_t *nm,
                        pk_err *err)
{
    int rc = check_T(T, err);
    if (rc != PK_OK)
        return rc;
    *nm = pk_network_n_minima(n);
    if (from >= *nm || to >= *nm)
        return pk_err_set(err, PK_EINVAL, "minimum %zu out of range (%zu minima)",
                          from >= *nm ? from : to, *nm);
    return PK_OK;
}

/* The start side of row r: 0 (a) or 1 (b). */
static int start_side(const pk_saddle_rec *r)
{
    return r->min_a == r->minimum_from ? 0 : 1;
}

int pk_kinetics_escape(const pk_network *n, double T, pk_escape *out, pk_err *err)
{
    int rc = check_T(T, err);
    if (rc != PK_OK)
        return rc;
    if (!n || !out)
        return pk_err_set(err, PK_EINVAL, "network or output is NULL");
    size_t nm = pk_network_n_minima(n);
    for (size_t j = 0; j < nm; j++)
        out[j] = (pk_escape){0, NAN, -1, 0.0, INFINITY};
    for (size_t i = 0; i < pk_network_n_saddles(n); i++) {
        pk_saddle_rec r;
        pk_network_get_saddle(n, i, &r, NULL);
        if (r.status != 0)
            continue;
        int s = start_side(&r);
        double bar = s ? r.barrier_b : r.barrier_a, lp = s ? r.ln_prod_b : r.ln_prod_a;
        double k = pk_htst_rate(lp, r.ln_prod_positive, bar, T);
        if (!isfinite(k))
            continue;
        pk_escape *e = &out[r.minimum_from];
        e->n_saddles++;
        e->escape_rate += (double)r.n_equivalent * k;
        if (!(bar >= e->lowest_barrier)) {
            e->lowest_barrier = bar;
            e->lowest_saddle = (long)i;
        }
    }
    for (size_t j = 0; j < nm; j++)
        if (out[j].escape_rate > 0.0)
            out[j].escape_time = 1.0 / out[j].escape_rate;
    return PK_OK;
}

int pk_kinetics_rate_matrix(const pk_network *n, double T, double *rate, pk_err *err)
{
    int rc = check_T(T, err);
    if (rc != PK_OK)
        return rc;
    if (!n || !rate)
        return pk_err_set(err, PK_EINVAL, "network or output is NULL");
    size_t nm = pk_network_n_minima(n);
    memset(rate, 0, nm * nm * sizeof *rate);
    for (size_t i = 0; i < pk_network_n_saddles(n); i++) {
        pk_saddle_rec r;
        pk_network_get_saddle(n, i, &r, NULL);
        if (r.status != 0 || r.min_a < 0 || r.min_b < 0 || r.min_a == r.min_b)
            continue;
        int s = start_side(&r);
        long from = s ? r.min_b : r.min_a, other = s ? r.min_a : r.min_b;
        double k = pk_htst_rate(s ? r.ln_prod_b : r.ln_prod_a, r.ln_prod_positive,
                                s ? r.barrier_b : r.barrier_a, T);
        if (isfinite(k))
            rate[(size_t)from * nm + (size_t)other] += (double)r.n_equivalent * k;
    }
    return PK_OK;
}

int pk_kinetics_mfpt(const pk_network *n, double T, size_t from, size_t to, double *tau,
                     pk_err *err)
{
    size_t nm;
    int rc = check_T_pair(n, T, from, to, &nm, err);
    if (rc != PK_OK)
        return rc;
    if (from == to) {
        *tau = 0.0;
        return PK_OK;
    }
    if (nm > 20000)
        return pk_err_set(err, PK_EINVAL, "%zu minima: too many for the dense solve", nm);
    double *k = malloc(nm * nm * sizeof *k), *a = NULL, *b = NULL, *x = NULL;
    size_t *idx = malloc(nm * sizeof *idx); /* unknown number of each minimum, or SIZE_MAX */
    unsigned char *fwd = calloc(nm, 1), *back = calloc(nm, 1);
    size_t *stack = malloc(nm * sizeof *stack);
    if (!k || !idx || !fwd || !back || !stack) {
        rc = pk_err_set(err, PK_ENOMEM, "out of memory for the master equation");
        goto done;
    }
    rc = pk_kinetics_rate_matrix(n, T, k, err);
    if (rc != PK_OK)
        goto done;
    /* -- reachability: the minima reachable from `from` (stopping at `to`), and those that reach
     * `to`; a minimum of the first set outside the second makes the passage time infinite -- */
    size_t top = 0;
    fwd[from] = 1;
    stack[top++] = from;
    while (top) {
        size_t p = stack[--top];
        if (p == to)
            continue;
        for (size_t q = 0; q < nm; q++)
            if (k[p * nm + q] > 0.0 && !fwd[q]) {
                fwd[q] = 1;
                stack[top++] = q;
            }
    }
    back[to] = 1;
    stack[top++] = to;
    while (top) {
        size_t q = stack[--top];
        for (size_t p = 0; p < nm; p++)
            if (k[p * nm + q] > 0.0 && !back[p]) {
                back[p] = 1;
                stack[top++] = p;
            }
    }
    size_t m = 0; /* unknowns: the minima reachable from `from`, but `to` */
    for (size_t p = 0; p < nm; p++) {
        idx[p] = (size_t)-1;
        if (fwd[p] && !back[p]) {
            rc = pk_err_set(err, PK_ENUMERIC,
                            "no path from minimum %zu to minimum %zu in the network at T = %g "
                            "(minimum %zu is reached and cannot reach it)",
                            from, to, T, p);
            goto done;
        }
        if (fwd[p] && p != to)
            idx[p] = m++;
    }
    a = calloc(m * m, sizeof *a);
    b = malloc(m * sizeof *b);
    x = malloc(m * sizeof *x);
    if (!a || !b || !x) {
        rc = pk_err_set(err, PK_ENOMEM, "out of memory for the master equation");
        goto done;
    }
    /* row of minimum p: (sum_q k_pq) tau_p - sum_{q != to} k_pq tau_q = 1, scaled by 1/(sum_q
     * k_pq) so that rows of very different time scales weigh alike (every row has rates out:
     * p reaches `to`) */
    for (size_t p = 0; p < nm; p++) {
        if (idx[p] == (size_t)-1)
            continue;
        double out = 0.0;
        for (size_t q = 0; q < nm; q++)
            out += q != p ? k[p * nm + q] : 0.0;
        for (size_t q = 0; q < nm; q++)
            if (q != p && idx[q] != (size_t)-1)
                a[idx[p] * m + idx[q]] = -k[p * nm + q] / out;
        a[idx[p] * m + idx[p]] = 1.0;
        b[idx[p]] = 1.0 / out;
    }
    pk_dense_lstsq_info info;
    rc = pk_dense_lstsq(m, m, a, b, 0.0, x, NULL, &info, err);
    if (rc != PK_OK)
        goto done;
    if (info.rank < m || !(x[idx[from]] > 0.0) || !isfinite(x[idx[from]])) {
        rc = pk_err_set(err, PK_ENUMERIC,
                        "the master equation from minimum %zu to %zu at T = %g is singular to "
                        "working precision (rank %zu of %zu)",
                        from, to, T, info.rank, m);
        goto done;
    }
    *tau = x[idx[from]];
done:
    free(k);
    free(idx);
    free(fwd);
    free(back);
    free(stack);
    free(a);
    free(b);
    free(x);
    return rc;
}

/* -- kinetic Monte Carlo -- */

int pk_kinetics_kmc(const pk_network *n, double T, size_t from, size_t to, size_t n_traj,
                    long max_steps, unsigned long seed, double *mean, double *stderr_mean,
                    pk_err *err)
{
    size_t nm;
    int rc = check_T_pair(n, T, from, to, &nm, err);
    if (rc != PK_OK)
        return rc;
    if (n_traj < 2 || max_steps < 1)
        return pk_err_set(err, PK_EINVAL, "n_traj must be >= 2 and max_steps >= 1 (got %zu, %ld)",
                          n_traj, max_steps);
    double *k = malloc(nm * nm * sizeof *k), *out = malloc(nm * sizeof *out);
    if (!k || !out) {
        free(k);
        free(out);
        return pk_err_set(err, PK_ENOMEM, "out of memory for kinetic Monte Carlo");
    }
    rc = pk_kinetics_rate_matrix(n, T, k, err);
    for (size_t p = 0; rc == PK_OK && p < nm; p++) {
        out[p] = 0.0;
        for (size_t q = 0; q < nm; q++)
            out[p] += q != p ? k[p * nm + q] : 0.0;
    }
    pk_rng s = pk_rng_seed((uint64_t)seed * 0x9E3779B97F4A7C15ULL + 1);
    double sum = 0.0, sum2 = 0.0;
    for (size_t t = 0; rc == PK_OK && t < n_traj; t++) {
        size_t p = from;
        double time = 0.0;
        long step = 0;
        while (p != to) {
            if (!(out[p] > 0.0)) {
                rc = pk_err_set(err, PK_ENUMERIC,
                                "kinetic Monte Carlo from minimum %zu reached minimum %zu, which "
                                "has no rates out: no path to minimum %zu",
                                from, p, to);
                break;
            }
            if (++step > max_steps) {
                rc = pk_err_set(err, PK_ENUMERIC,
                                "kinetic Monte Carlo from minimum %zu did not reach %zu in %ld "
                                "hops",
                                from, to, max_steps);
                break;
            }
            time += -log(pk_rng_uniform_open(&s)) / out[p];
            double r = pk_rng_uniform_open(&s) * out[p], acc = 0.0;
            size_t next = p;
            for (size_t q = 0; q < nm; q++) {
                if (q == p || !(k[p * nm + q] > 0.0))
                    continue;
                acc += k[p * nm + q];
                next = q;
                if (r < acc)
                    break;
            }
            p = next;
        }
        sum += time;
        sum2 += time * time;
    }
    if (rc == PK_OK) {
        double mu = sum / (double)n_traj;
        double var = (sum2 - (double)n_traj * mu * mu) / (double)(n_traj - 1);
        *mean = mu;
        *stderr_mean = sqrt(fmax(var, 0.0) / (double)n_traj);
    }
    free(k);
    free(out);
    return rc;
}

/* -- annealing: the master equation under linear cooling -- */

double pk_kinetics_anneal_time(double T0, double T1, double cooling_rate)
{
    return (T0 - T1) / cooling_rate;
}

int pk_kinetics_boltzmann(const pk_network *n, double T, double *p, pk_err *err)
{
    int rc = check_T(T, err);
    if (rc != PK_OK)
        return rc;
    if (!n || !p)
        return pk_err_set(err, PK_EINVAL, "network or output is NULL");
    size_t nm = pk_network_n_minima(n);
    double fmin = INFINITY;
    for (size_t j = 0; j < nm; j++) {
        pk_minimum_rec mr;
        pk_network_get_minimum(n, j, &mr, NULL);
        if (!mr.done || !isfinite(mr.ln_prod_positive) || !isfinite(mr.energy))
            return pk_err_set(err, PK_EINVAL,
                              "minimum %zu has no ln prod of its eigenvalues (pucker connect has "
                              "not searched from it): no harmonic free energy",
                              j);
        p[j] = pk_htst_free_energy(mr.energy, mr.ln_prod_positive, T);
        fmin = fmin < p[j] ? fmin : p[j];
    }
    double z = 0.0;
    for (size_t j = 0; j < nm; j++)
        z += p[j] = exp(-(p[j] - fmin) / T);
    for (size_t j = 0; j < nm; j++)
        p[j] /= z;
    return PK_OK;
}

/* c = a b, n x n row-major */
static void matmul(size_t n, const double *a, const double *b, double *c)
{
    for (size_t i = 0; i < n; i++) {
        double *ci = c + i * n;
        for (size_t j = 0; j < n; j++)
            ci[j] = 0.0;
        for (size_t k = 0; k < n; k++) {
            double aik = a[i * n + k];
            if (aik == 0.0)
                continue;
            const double *bk = b + k * n;
            for (size_t j = 0; j < n; j++)
                ci[j] += aik * bk[j];
        }
    }
}

/* Solve d x = r for x in place of r (n x n d, n right-hand-side columns in r), Gaussian
 * elimination with partial pivoting; d is destroyed. 0, or -1 when a pivot is zero. */
static int solve_square(size_t n, double *d, double *r)
{
    for (size_t k = 0; k < n; k++) {
        size_t piv = k;
        for (size_t i = k + 1; i < n; i++)
            if (fabs(d[i * n + k]) > fabs(d[piv * n + k]))
                piv = i;
        if (!(d[piv * n + k] != 0.0))
            return -1;
        if (piv != k)
            for (size_t j = 0; j < n; j++) {
                double t = d[k * n + j];
                d[k * n + j] = d[piv * n + j];
                d[piv * n + j] = t;
                t = r[k * n + j];
                r[k * n + j] = r[piv * n + j];
                r[piv * n + j] = t;
            }
        for (size_t i = k + 1; i < n; i++) {
            double f = d[i * n + k] / d[k * n + k];
            if (f == 0.0)
                continue;
            for (size_t j = k; j < n; j++)
                d[i * n + j] -= f * d[k * n + j];
            for (size_t j = 0; j < n; j++)
                r[i * n + j] -= f * r[k * n + j];
        }
    }
    for (size_t k = n; k-- > 0;)
        for (size_t j = 0; j < n; j++) {
            double s = r[k * n + j];
            for (size_t i = k + 1; i < n; i++)
                s -= d[k * n + i] * r[i * n + j];
            r[k * n + j] = s / d[k * n + k];
        }
    return 0;
}

/* e = exp(m) for an n x n matrix: scaling and squaring with the (6,6) Pade approximant (Moler &
 * Van Loan, "Nineteen dubious ways", method 3): m / 2^s with ||m / 2^s||_1 <= 1/2, where the
 * approximant's relative error is below 1e-16 (their bound 2^(3-2q) (q!)^2 / ((2q)! (2q+1)!) for
 * q = 6 and norm 1/2 is 3.4e-16). w: 4 n^2 doubles of scratch. 0 or -1 (singular denominator). */
static int expm(size_t n, const double *m, double *e, double *w)
{
    double norm = 0.0;
    for (size_t j = 0; j < n; j++) {
        double s = 0.0;
        for (size_t i = 0; i < n; i++)
            s += fabs(m[i * n + j]);
        norm = s > norm ? s : norm;
    }
    int s = 0;
    if (norm > 0.5)
        s = (int)ceil(log2(norm / 0.5));
    double scale = ldexp(1.0, -s);
    double *x = w, *xp = w + n * n, *num = w + 2 * n * n, *den = w + 3 * n * n;
    size_t nn = n * n;
    for (size_t i = 0; i < nn; i++)
        x[i] = m[i] * scale;
    const int q = 6;
    double c = 1.0;
    for (size_t i = 0; i < nn; i++)
        num[i] = den[i] = 0.0;
    for (size_t i = 0; i < n; i++)
        num[i * n + i] = den[i * n + i] = 1.0;
    memcpy(xp, x, nn * sizeof *xp); /* X^j */
    for (int j = 1; j <= q; j++) {
        c *= (double)(q - j + 1) / (double)(j * (2 * q - j + 1));
        double sg = j % 2 ? -1.0 : 1.0;
        for (size_t i = 0; i < nn; i++) {
            num[i] += c * xp[i];
            den[i] += sg * c * xp[i];
        }
        if (j < q) {
            matmul(n, xp, x, e);
            memcpy(xp, e, nn * sizeof *xp);
        }
    }
    if (solve_square(n, den, num) != 0)
        return -1;
    memcpy(e, num, nn * sizeof *e);
    for (int k = 0; k < s; k++) {
        matmul(n, e, e, x);
        memcpy(e, x, nn * sizeof *e);
    }
    return 0;
}

int pk_kinetics_anneal(const pk_network *n, double T0, double T1, double cooling_rate,
                       size_t n_steps, const double *p0, double *p, pk_err *err)
{
    if (!n || !p)
        return pk_err_set(err, PK_EINVAL, "network or output is NULL");
    if (!(T1 > 0.0) || !isfinite(T0) || !(T0 > T1))
        return pk_err_set(err, PK_EINVAL,
                          "annealing needs T0 > T1 > 0, both finite (got T0 = %g, T1 = %g)", T0,
                          T1);
    if (!(cooling_rate > 0.0) || !isfinite(cooling_rate))
        return pk_err_set(err, PK_EINVAL, "cooling rate must be > 0 and finite (got %g)",
                          cooling_rate);
    if (n_steps < 1 || n_steps > 10000000)
        return pk_err_set(err, PK_EINVAL, "annealing steps must be in 1..1e7 (got %zu)", n_steps);
    size_t nm = pk_network_n_minima(n);
    if (nm == 0)
        return pk_err_set(err, PK_EINVAL, "the network has no minima");
    if (nm > 2000)
        return pk_err_set(err, PK_EINVAL, "%zu minima: too many for the dense annealing", nm);
    double sum = 0.0;
    for (size_t j = 0; j < nm; j++) {
        double v = p0 ? p0[j] : 1.0 / (double)nm;
        if (!(v >= 0.0) || !isfinite(v))
            return pk_err_set(err, PK_EINVAL, "initial occupation of minimum %zu is %g", j, v);
        sum += v;
    }
    if (!(fabs(sum - 1.0) <= 1e-9)) /* a probability vector, to well above its rounding */
        return pk_err_set(err, PK_EINVAL, "initial occupations sum to %.17g, not 1", sum);
    size_t nn = nm * nm;
    double *k = malloc(nn * sizeof *k), *g = malloc(nn * sizeof *g), *e = malloc(nn * sizeof *e);
    double *w = malloc(4 * nn * sizeof *w), *q = malloc(nm * sizeof *q);
    int rc = PK_OK;
    if (!k || !g || !e || !w || !q) {
        rc = pk_err_set(err, PK_ENOMEM, "out of memory for the annealing of %zu minima", nm);
        goto done;
    }
    for (size_t j = 0; j < nm; j++)
        p[j] = p0 ? p0[j] : 1.0 / (double)nm;
    double dt = pk_kinetics_anneal_time(T0, T1, cooling_rate) / (double)n_steps;
    /* Each step from T_s to T_{s+1} is exp(G(T_{s+1}) dt/2) exp(G(T_s) dt/2): second order in dt
     * (its expansion matches the time-ordered exponential to O(dt^2)), and when the rates are
     * fast the last factor relaxes to the equilibrium of T1 itself. Neighbouring steps share
     * their factor, so the chain is E_0, then E_1 twice, ..., E_{n-1} twice, E_n once, with E_k
     * = exp(G(T_k) dt/2): n_steps + 1 exponentials. */
    for (size_t s = 0; s <= n_steps; s++) {
        double T = s == n_steps ? T1 : T0 - (T0 - T1) * (double)s / (double)n_steps;
        rc = pk_kinetics_rate_matrix(n, T, k, err);
        if (rc != PK_OK)
            goto done;
        /* generator of dp/dt = G p: G[b][a] = k_ab (a != b), G[a][a] = -sum_b k_ab */
        for (size_t a = 0; a < nm; a++) {
            double out = 0.0;
            for (size_t b = 0; b < nm; b++)
                if (b != a) {
                    g[b * nm + a] = k[a * nm + b] * 0.5 * dt;
                    out += k[a * nm + b];
                }
            g[a * nm + a] = -out * 0.5 * dt;
        }
        if (expm(nm, g, e, w) != 0) {
            rc = pk_err_set(err, PK_ENUMERIC,
                            "annealing: the matrix exponential at T = %g is singular", T);
            goto done;
        }
        for (int rep = 0; rep < (s == 0 || s == n_steps ? 1 : 2); rep++) {
            for (size_t b = 0; b < nm; b++) {
                double v = 0.0;
                for (size_t a = 0; a < nm; a++)
                    v += e[b * nm + a] * p[a];
                q[b] = v;
            }
            memcpy(p, q, nm * sizeof *p);
        }
    }
    sum = 0.0;
    for (size_t j = 0; j < nm; j++) {
        if (!isfinite(p[j])) {
            rc =
                pk_err_set(err, PK_ENUMERIC, "annealing: occupation of minimum %zu is %g", j, p[j]);
            goto done;
        }
        sum += p[j];
    }
done:
    free(k);
    free(g);
    free(e);
    free(w);
    free(q);
    return rc;
}
