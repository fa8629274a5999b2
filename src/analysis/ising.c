/* Ising view of relaxed minima: shell correlations of a final pattern (from its canonical key:
 * they depend on the pattern only, not on the cell it was relaxed in), the coupling fit, and the
 * fitted model's ground states over the enumerated patterns and named states. Arrays in, arrays
 * out: collecting the rows from a catalog is src/explorer/fitdata.c's job. */
#include "pucker/ising.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pucker/spins.h"
#include "pucker/supercell.h"

void pk_ising_data_free(pk_ising_data *d)
{
    if (!d)
        return;
    free(d->phi);
    free(d->e);
    free(d->w);
    free(d->minimum);
    free(d->n_reached);
    free(d->is_minimum);
    free(d->key);
    memset(d, 0, sizeof *d);
}

int pk_ising_key_phi(pk_lattice_kind kind, const char *key, size_t n_shells, double *phi,
                     int *has_flat, pk_err *err)
{
    if (n_shells < 1 || n_shells > PK_FIT_MAX_SHELLS || n_shells > PK_MAX_SHELLS)
        return pk_err_set(err, PK_EINVAL, "number of shells must be 1..%d (got %zu)",
                          PK_FIT_MAX_SHELLS < PK_MAX_SHELLS ? PK_FIT_MAX_SHELLS : PK_MAX_SHELLS,
                          n_shells);
    signed char s[PK_ENUM_MAX_SITES + 44];
    pk_hnf h;
    if (pk_pattern_parse_key(key, &h, s, sizeof s, err) != PK_OK)
        return PK_EINVAL;
    int flat = 0;
    for (long q = 0; q < h.p * h.r; q++)
        if (s[q] == 0)
            flat = 1;
    if (has_flat)
        *has_flat = flat;
    double c[PK_MAX_SHELLS];
    if (pk_pattern_shell_corr(kind, h, s, (int)n_shells, c, err) != PK_OK)
        return PK_EINVAL;
    for (size_t k = 0; k < n_shells; k++) {
        double dist;
        size_t z;
        pk_shell_info(kind, (int)k + 1, &dist, &z);
        phi[k] = 0.5 * (double)z * c[k];
    }
    return PK_OK;
}

int pk_ising_fit(const pk_ising_data *d, pk_fit_result *res, double *residuals, double *loo,
                 int *outlier, pk_err *err)
{
    pk_fit_opts fo = pk_fit_opts_default();
    fo.n_shells = d->n_shells;
    if (d->n == 0)
        return pk_err_set(err, PK_EINVAL, "no usable minima to fit");
    return pk_fit_couplings(d->n, d->phi, d->e, d->w, &fo, res, residuals, loo, outlier, err);
}

const char *pk_ising_state_name(pk_lattice_kind kind, long n, long m, const char *key)
{
    pk_superlattice sl;
    if (pk_superlattice_init(kind, n, m, &sl, NULL) != PK_OK)
        return NULL;
    for (size_t i = 0; i < pk_spins_n_states(kind); i++) {
        const pk_spin_state *st = pk_spins_state(kind, i);
        signed char s[64];
        char k[256];
        pk_hnf h = pk_spins_state_period(st, s);
        if (pk_pattern_canonical(&sl, h, s, NULL, NULL, k, sizeof k, NULL) == PK_OK &&
            strcmp(k, key) == 0)
            return st->name;
    }
    return NULL;
}

/* Insert (key, e) into the sorted list best[0..*nb) of capacity cap. */
static void consider(pk_ising_prediction *best, size_t cap, size_t *nb, const char *key, double e)
{
    for (size_t i = 0; i < *nb; i++)
        if (strcmp(best[i].key, key) == 0)
            return;
    size_t pos = *nb;
    while (pos > 0 && e < best[pos - 1].e_pred)
        pos--;
    if (pos >= cap)
        return;
    size_t last = *nb < cap ? *nb : cap - 1;
    memmove(&best[pos + 1], &best[pos], (last - pos) * sizeof *best);
    snprintf(best[pos].key, sizeof best[pos].key, "%s", key);
    best[pos].name[0] = '\0';
    best[pos].e_pred = e;
    if (*nb < cap)
        (*nb)++;
}

long pk_ising_ground_states(pk_lattice_kind kind, long n, long m, const pk_fit_result *fit,
                            size_t max_sites, pk_ising_prediction *best, size_t n_best, pk_err *err)
{
    if (n_best == 0)
        return 0;
    pk_superlattice sl;
    int rc = pk_superlattice_init(kind, n, m, &sl, err);
    if (rc != PK_OK)
        return rc;
    if (max_sites < 1 || max_sites > 16)
        return pk_err_set(err, PK_EINVAL, "ground-state search: 1..16 sites per cell");
    pk_enum *e = pk_enum_create(&sl, max_sites, err);
    if (!e)
        return err ? err->code : PK_ENOMEM;
    size_t ns = fit->n_params - 1, nb = 0;
    double phi[PK_FIT_MAX_SHELLS];
    int flat;
    for (size_t i = 0; i < pk_enum_n_patterns(e); i++) {
        const pk_pattern *p = pk_enum_pattern(e, i);
        if (pk_ising_key_phi(kind, p->key, ns, phi, &flat, NULL) == PK_OK)
            consider(best, n_best, &nb, p->key, pk_fit_predict(fit, phi));
    }
    pk_enum_destroy(e);
    for (size_t i = 0; i < pk_spins_n_states(kind); i++) {
        const pk_spin_state *st = pk_spins_state(kind, i);
        signed char s[64];
        char k[256];
        pk_hnf h = pk_spins_state_period(st, s);
        if (pk_pattern_canonical(&sl, h, s, NULL, NULL, k, sizeof k, NULL) == PK_OK &&
            pk_ising_key_phi(kind, k, ns, phi, &flat, NULL) == PK_OK)
            consider(best, n_best, &nb, k, pk_fit_predict(fit, phi));
    }
    for (size_t i = 0; i < nb; i++) {
        const char *name = pk_ising_state_name(kind, n, m, best[i].key);
        snprintf(best[i].name, sizeof best[i].name, "%s", name ? name : "");
    }
    return (long)nb;
}
