/* The catalog -> Ising fit data adapter (include/pucker/fitdata.h): reads the minima of a
 * catalog, turns each final key into shell features (ising.h), and when asked relaxes the flat
 * (2D) state of the array once to measure energies from it (paper Sec. IV.A). */
#include "pucker/fitdata.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pucker/relax.h"
#include "pucker/supercell.h"

pk_ising_opts pk_ising_opts_default(void)
{
    pk_ising_opts o = {3, 0, 0, 0};
    return o;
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

int pk_ising_data_from_catalog(pk_catalog *c, const pk_ising_opts *o, pk_ising_data *d, pk_err *err)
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
            pk_ising_key_phi(d->lattice, e.final_key, ns, &d->phi[d->n * ns], &has_flat, NULL) !=
                PK_OK ||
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
