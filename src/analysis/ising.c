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

#include "ising_internal.h"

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

/* The canonical key of named spin state st on sl in k (cap bytes); PK_OK or the error of
 * pk_pattern_canonical. */
static int state_key(const pk_superlattice *sl, const pk_spin_state *st, char *k, size_t cap)
{
    signed char s[64];
    pk_hnf h = pk_spins_state_period(st, s);
    return pk_pattern_canonical(sl, h, s, NULL, NULL, k, cap, NULL);
}

const char *pk_ising_state_name(pk_lattice_kind kind, long n, long m, const char *key)
{
    pk_superlattice sl;
    if (pk_superlattice_init(kind, n, m, &sl, NULL) != PK_OK)
        return NULL;
    for (size_t i = 0; i < pk_spins_n_states(kind); i++) {
        const pk_spin_state *st = pk_spins_state(kind, i);
        char k[256];
        if (state_key(&sl, st, k, sizeof k) == PK_OK && strcmp(k, key) == 0)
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

long ising_ground_search(const pk_superlattice *sl, size_t max_sites, ising_predict_fn predict,
                         void *ctx, pk_ising_prediction *best, size_t n_best, pk_err *err)
{
    pk_enum *en = pk_enum_create(sl, max_sites, err);
    if (!en)
        return err ? err->code : PK_ENOMEM;
    size_t nb = 0;
    double e;
    for (size_t i = 0; i < pk_enum_n_patterns(en); i++) {
        const pk_pattern *p = pk_enum_pattern(en, i);
        if (predict(ctx, p->key, &e))
            consider(best, n_best, &nb, p->key, e);
    }
    pk_enum_destroy(en);
    for (size_t i = 0; i < pk_spins_n_states(sl->kind); i++) {
        char k[256];
        if (state_key(sl, pk_spins_state(sl->kind, i), k, sizeof k) == PK_OK && predict(ctx, k, &e))
            consider(best, n_best, &nb, k, e);
    }
    for (size_t i = 0; i < nb; i++) {
        const char *name = pk_ising_state_name(sl->kind, sl->n, sl->m, best[i].key);
        snprintf(best[i].name, sizeof best[i].name, "%s", name ? name : "");
    }
    return (long)nb;
}

/* The pair model's prediction: any key whose shell correlations can be read. */
typedef struct {
    pk_lattice_kind kind;
    const pk_fit_result *fit;
} ising_model;

static int ising_predict(void *ctx, const char *key, double *e)
{
    const ising_model *im = ctx;
    double phi[PK_FIT_MAX_SHELLS];
    int flat;
    if (pk_ising_key_phi(im->kind, key, im->fit->n_params - 1, phi, &flat, NULL) != PK_OK)
        return 0;
    *e = pk_fit_predict(im->fit, phi);
    return 1;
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
    ising_model im = {kind, fit};
    return ising_ground_search(&sl, max_sites, ising_predict, &im, best, n_best, err);
}
