/* Ising view of a catalog: shell correlations of each minimum's final pattern (from its canonical
 * key: the correlations depend on the pattern only, not on the cell it was relaxed in), the coupling
 * fit, and the fitted model's ground states over the enumerated patterns and named states. */
#include "pucker/ising.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pucker/relax.h"
#include "pucker/spins.h"
#include "pucker/supercell.h"

pk_ising_opts pk_ising_opts_default(void)
{
    pk_ising_opts o = {3, 0, 0, 0};
    return o;
}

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

/* phi_s = (z_s / 2) c_s of a canonical key; PK_OK or PK_EINVAL. */
static int key_phi(pk_lattice_kind kind, const char *key, size_t n_shells, double *phi,
                   int *has_flat, pk_err *err)
{
    signed char s[PK_ENUM_MAX_SITES + 44];
    pk_hnf h;
    if (pk_pattern_parse_key(key, &h, s, sizeof s, err) != PK_OK)
        return PK_EINVAL;
    *has_flat = 0;
    for (long q = 0; q < h.p * h.r; q++)
        if (s[q] == 0)
            *has_flat = 1;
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

/* Energy per impurity of the flat (2D-relaxed) state of record i's model. */
static int flat_energy(pk_catalog *c, size_t i, double *e_flat, pk_err *err)
{
    pk_model *m = pk_catalog_record_model(c, i, err);
    if (!m)
        return err ? err->code : PK_EINVAL;
    double *x = malloc(pk_model_n_dof(m) * sizeof *x);
    if (!x) {
        pk_model_destroy(m);
        return pk_err_set(err, PK_ENOMEM, "out of memory relaxing the flat state");
    }
    pk_model_reference_state(m, x);
    pk_relax_opts ro = pk_relax_opts_default();
    ro.flat = 1;
    pk_relax_result rr;
    int rc = pk_relax(m, x, &ro, &rr, err);
    if (rc == PK_OK && !rr.converged)
        rc = pk_err_set(err, PK_ENUMERIC, "the flat state did not converge (%s)",
                        pk_stop_name(rr.stop));
    if (rc == PK_OK)
        *e_flat = rr.energy / (double)pk_model_n_impurities(m);
    free(x);
    pk_model_destroy(m);
    return rc;
}

int pk_ising_data_from_catalog(pk_catalog *c, const pk_ising_opts *o, pk_ising_data *d,
                               pk_err *err)
{
    memset(d, 0, sizeof *d);
    const pk_catalog_params *p = pk_catalog_get_params(c);
    if (pk_catalog_is_mixed(c))
        return pk_err_set(err, PK_EINVAL, "catalog '%s' mixes parameter sets: fit them apart",
                          pk_catalog_path(c));
    if (p->imp_kind != PK_IMP_ARRAY)
        return pk_err_set(err, PK_EINVAL, "catalog '%s' is not of an impurity array",
                          pk_catalog_path(c));
    if (o->n_shells < 1 || o->n_shells > PK_FIT_MAX_SHELLS || o->n_shells > PK_MAX_SHELLS)
        return pk_err_set(err, PK_EINVAL, "number of shells must be 1..%d", PK_FIT_MAX_SHELLS);
    size_t nm = pk_catalog_n_minima(c), ns = o->n_shells;
    d->lattice = p->lattice;
    d->array_n = p->array_n;
    d->array_m = p->array_m;
    d->eps = p->eps;
    d->gamma = p->gamma;
    d->n_shells = ns;
    d->phi = malloc((nm + 1) * ns * sizeof *d->phi);
    d->e = malloc((nm + 1) * sizeof *d->e);
    d->w = malloc((nm + 1) * sizeof *d->w);
    d->minimum = malloc((nm + 1) * sizeof *d->minimum);
    d->n_reached = malloc((nm + 1) * sizeof *d->n_reached);
    d->is_minimum = malloc((nm + 1) * sizeof *d->is_minimum);
    d->key = malloc((nm + 1) * sizeof *d->key);
    if (!d->phi || !d->e || !d->w || !d->minimum || !d->n_reached || !d->is_minimum || !d->key) {
        pk_ising_data_free(d);
        return pk_err_set(err, PK_ENOMEM, "out of memory reading the catalog");
    }
    for (size_t j = 0; j < nm; j++) {
        pk_catalog_minimum mn;
        pk_catalog_entry e;
        if (pk_catalog_get_minimum(c, j, &mn, err) != PK_OK ||
            pk_catalog_get_record(c, mn.record, &e, err) != PK_OK) {
            pk_ising_data_free(d);
            return err ? err->code : PK_EINVAL;
        }
        int has_flat = 0;
        if (!e.final_key || !*e.final_key ||
            key_phi(d->lattice, e.final_key, ns, &d->phi[d->n * ns], &has_flat, NULL) != PK_OK ||
            has_flat || (!o->include_unproved && mn.is_minimum != 1)) {
            d->n_excluded++;
            continue;
        }
        if (o->from_flat && d->n == 0) {
            int rc = flat_energy(c, mn.record, &d->e_flat, err);
            if (rc != PK_OK) {
                pk_ising_data_free(d);
                return rc;
            }
        }
        size_t i = d->n++;
        d->e[i] = mn.energy_per_impurity - d->e_flat;
        d->w[i] = o->weight_by_count ? (double)mn.n_reached : 1.0;
        d->minimum[i] = j;
        d->n_reached[i] = mn.n_reached;
        d->is_minimum[i] = mn.is_minimum;
        snprintf(d->key[i], sizeof d->key[i], "%s", e.final_key);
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
static void consider(pk_ising_prediction *best, size_t cap, size_t *nb, const char *key,
                     double e)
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
                            size_t max_sites, pk_ising_prediction *best, size_t n_best,
                            pk_err *err)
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
        if (key_phi(kind, p->key, ns, phi, &flat, NULL) == PK_OK)
            consider(best, n_best, &nb, p->key, pk_fit_predict(fit, phi));
    }
    pk_enum_destroy(e);
    for (size_t i = 0; i < pk_spins_n_states(kind); i++) {
        const pk_spin_state *st = pk_spins_state(kind, i);
        signed char s[64];
        char k[256];
        pk_hnf h = pk_spins_state_period(st, s);
        if (pk_pattern_canonical(&sl, h, s, NULL, NULL, k, sizeof k, NULL) == PK_OK &&
            key_phi(kind, k, ns, phi, &flat, NULL) == PK_OK)
            consider(best, n_best, &nb, k, pk_fit_predict(fit, phi));
    }
    for (size_t i = 0; i < nb; i++) {
        const char *name = pk_ising_state_name(kind, n, m, best[i].key);
        snprintf(best[i].name, sizeof best[i].name, "%s", name ? name : "");
    }
    return (long)nb;
}
