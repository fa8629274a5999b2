/* Harmonic TST rates (Vineyard) on a catalog's network, escapes, and mean first-passage times by
 * the master equation (kinetics.h; units and the approximation there). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "pucker/dense.h"
#include "pucker/kinetics.h"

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
    int rc = check_T(T, err);
    if (rc != PK_OK)
        return rc;
    size_t nm = pk_network_n_minima(n);
    if (from >= nm || to >= nm)
        return pk_err_set(err, PK_EINVAL, "minimum %zu out of range (%zu minima)",
                          from >= nm ? from : to, nm);
    if (from == to) {
        *tau = 0.0;
        return PK_OK;
    }
    if (nm > 20000)
        return pk_err_set(err, PK_EINVAL, "%zu minima: too many for the dense solve", nm);
    double *k = malloc(nm * nm * sizeof *k);
    size_t m = nm - 1; /* unknowns: every minimum but `to` */
    double *a = calloc(m * m, sizeof *a), *b = malloc(m * sizeof *b), *x = malloc(m * sizeof *x);
    if (!k || !a || !b || !x) {
        rc = pk_err_set(err, PK_ENOMEM, "out of memory for the master equation");
        goto done;
    }
    rc = pk_kinetics_rate_matrix(n, T, k, err);
    if (rc != PK_OK)
        goto done;
    /* row of minimum p (p != to): (sum_q k_pq) tau_p - sum_{q != to} k_pq tau_q = 1; each row is
     * scaled by its total rate so that rows of very different time scales are equally weighted */
    for (size_t p = 0, ip = 0; p < nm; p++) {
        if (p == to)
            continue;
        double out = 0.0;
        for (size_t q = 0; q < nm; q++)
            out += q != p ? k[p * nm + q] : 0.0;
        double w = out > 0.0 ? 1.0 / out : 1.0;
        for (size_t q = 0, iq = 0; q < nm; q++) {
            if (q == to)
                continue;
            a[ip * m + iq] = q == p ? out * w : -k[p * nm + q] * w;
            iq++;
        }
        b[ip] = w;
        ip++;
    }
    pk_dense_lstsq_info info;
    rc = pk_dense_lstsq(m, m, a, b, 0.0, x, NULL, &info, err);
    if (rc != PK_OK)
        goto done;
    size_t ifrom = from < to ? from : from - 1;
    /* a set of minima without any path to `to` makes the system singular */
    if (info.rank < m || !(x[ifrom] > 0.0) || !isfinite(x[ifrom])) {
        rc = pk_err_set(err, PK_ENUMERIC,
                        "no path from minimum %zu to minimum %zu in the network at T = %g (or "
                        "a part of the network that cannot reach it)",
                        from, to, T);
        goto done;
    }
    *tau = x[ifrom];
done:
    free(k);
    free(a);
    free(b);
    free(x);
    return rc;
}
