/* Simulated annealing of a fitted cluster expansion on a supercell (cluster.h): single-spin
 * Metropolis sweeps with a geometric temperature schedule, restarts from random states, and a
 * local energy change from the terms that hold the flipped impurity. Not a proof (cluster_mip.c
 * is); it reaches cells of thousands of impurities. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "cluster_internal.h"

pk_cluster_anneal_opts pk_cluster_anneal_opts_default(void)
{
    return (pk_cluster_anneal_opts){
        .seed = 1, .n_sweeps = 2000, .n_restarts = 4, .t_start = 0, .t_end = 0};
}

/* splitmix64 (Steele, Lea & Flood 2014): small, seedable, good enough for Metropolis */
static uint64_t next(uint64_t *s)
{
    uint64_t z = (*s += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

static double uniform(uint64_t *s)
{
    return (double)(next(s) >> 11) * 0x1.0p-53;
}

int pk_cluster_anneal(const pk_cluster_set *cs, const pk_cluster_fit *fit, pk_hnf h,
                      const pk_cluster_anneal_opts *opts, signed char *spins, double *e_per_site,
                      pk_err *err)
{
    if (opts->n_sweeps < 1 || opts->n_restarts < 1)
        return pk_err_set(err, PK_EINVAL, "annealing needs >= 1 sweep and restart (got %zu, %zu)",
                          opts->n_sweeps, opts->n_restarts);
    if (!(opts->t_start >= 0 && opts->t_end >= 0 && opts->t_end <= opts->t_start))
        return pk_err_set(err, PK_EINVAL,
                          "annealing temperatures: need 0 <= t_end <= t_start "
                          "(got %g, %g)",
                          opts->t_end, opts->t_start);
    cluster_term *t;
    size_t nt, n;
    int rc = cluster_cell_terms(cs, fit, h, &t, &nt, &n, NULL, err);
    if (rc != PK_OK)
        return rc;
    /* -- terms of each impurity (CSR), couplings in cell-energy units -- */
    size_t *start = calloc(n + 1, sizeof *start), *list = malloc((nt * 4 + 1) * sizeof *list);
    signed char *s = malloc(n), *best = malloc(n);
    double *field = calloc(n, sizeof *field);
    if (!start || !list || !s || !best || !field) {
        rc = pk_err_set(err, PK_ENOMEM, "out of memory annealing %zu impurities", n);
        goto done;
    }
    for (size_t i = 0; i < nt; i++) {
        t[i].coef *= (double)n;
        for (size_t b = 0; b < t[i].n_body; b++)
            start[t[i].site[b] + 1]++;
    }
    for (size_t j = 0; j < n; j++)
        start[j + 1] += start[j];
    size_t *fill = calloc(n, sizeof *fill);
    if (!fill) {
        rc = pk_err_set(err, PK_ENOMEM, "out of memory annealing %zu impurities", n);
        goto done;
    }
    for (size_t i = 0; i < nt; i++)
        for (size_t b = 0; b < t[i].n_body; b++) {
            size_t j = t[i].site[b];
            list[start[j] + fill[j]++] = i;
            field[j] += fabs(t[i].coef);
        }
    free(fill);
    double tmax = 0;
    for (size_t j = 0; j < n; j++)
        tmax = fmax(tmax, field[j]);
    double t0 = opts->t_start > 0 ? opts->t_start : tmax;
    double t1 = opts->t_end > 0 ? opts->t_end : 1e-3 * t0;
    if (!(t0 > 0))
        t0 = t1 = 1; /* no interaction at all: any state is a ground state */
    uint64_t rng = opts->seed;
    double e_best = INFINITY;
    for (size_t run = 0; run < opts->n_restarts; run++) {
        for (size_t j = 0; j < n; j++)
            s[j] = (next(&rng) >> 63) ? 1 : -1;
        double e = 0;
        for (size_t i = 0; i < nt; i++) {
            int prod = 1;
            for (size_t b = 0; b < t[i].n_body; b++)
                prod *= s[t[i].site[b]];
            e += t[i].coef * prod;
        }
        for (size_t sw = 0; sw < opts->n_sweeps; sw++) {
            double temp = opts->n_sweeps > 1
                              ? t0 * pow(t1 / t0, (double)sw / (double)(opts->n_sweeps - 1))
                              : t1;
            for (size_t j = 0; j < n; j++) {
                double local = 0; /* energy of the terms of j; a flip changes it to -local */
                for (size_t k = start[j]; k < start[j + 1]; k++) {
                    const cluster_term *x = &t[list[k]];
                    int prod = 1;
                    for (size_t b = 0; b < x->n_body; b++)
                        prod *= s[x->site[b]];
                    local += x->coef * prod;
                }
                double de = -2 * local;
                if (de <= 0 || uniform(&rng) < exp(-de / temp)) {
                    s[j] = (signed char)-s[j];
                    e += de;
                }
            }
        }
        if (e < e_best) {
            e_best = e;
            memcpy(best, s, n);
        }
    }
    memcpy(spins, best, n);
    free(t);
    t = NULL;
    rc = pk_cluster_energy(cs, fit, h, spins, e_per_site, err);
done:
    free(t);
    free(start);
    free(list);
    free(s);
    free(best);
    free(field);
    return rc;
}
