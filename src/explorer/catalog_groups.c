/* Parameter sets within a catalog and the minima ranked within each (catalog_groups.h): the rule
 * that keeps the energies of different physics apart after a forced merge. */
#include "pucker/catalog_groups.h"

#include <math.h>
#include <stdlib.h>

int pk_catalog_same_physics(const pk_catalog_entry *a, const pk_catalog_entry *b)
{
    return a->lattice == b->lattice && a->imp_kind == b->imp_kind && a->array_n == b->array_n &&
           a->array_m == b->array_m && a->eps == b->eps && a->k == b->k &&
           a->kappa_tilde == b->kappa_tilde && a->gamma == b->gamma && a->omega0 == b->omega0;
}

static int ranked_cmp(const void *pa, const void *pb)
{
    const pk_catalog_ranked *a = pa, *b = pb;
    if (a->group != b->group)
        return a->group < b->group ? -1 : 1;
    if (a->minimum.energy_per_impurity != b->minimum.energy_per_impurity)
        return a->minimum.energy_per_impurity < b->minimum.energy_per_impurity ? -1 : 1;
    return a->minimum.index < b->minimum.index ? -1 : a->minimum.index > b->minimum.index;
}

pk_catalog_ranked *pk_catalog_rank_minima(pk_catalog *c, size_t *n_groups, pk_err *err)
{
    size_t n = pk_catalog_n_minima(c);
    pk_catalog_ranked *rows = calloc(n + 1, sizeof *rows);
    pk_catalog_entry *reps = calloc(n + 1, sizeof *reps); /* the first record of each set */
    if (!rows || !reps) {
        free(rows);
        free(reps);
        pk_err_set(err, PK_ENOMEM, "out of memory ranking %zu minima", n);
        return NULL;
    }
    size_t ng = 0;
    for (size_t j = 0; j < n; j++) {
        pk_catalog_get_minimum(c, j, &rows[j].minimum, NULL);
        pk_catalog_get_record(c, rows[j].minimum.record, &rows[j].first, NULL);
        size_t g = 0;
        while (g < ng && !pk_catalog_same_physics(&reps[g], &rows[j].first))
            g++;
        if (g == ng)
            reps[ng++] = rows[j].first;
        rows[j].group = g;
    }
    for (size_t g = 0; g < ng; g++) {
        double lo = INFINITY;
        for (size_t j = 0; j < n; j++)
            if (rows[j].group == g)
                lo = fmin(lo, rows[j].minimum.energy_per_impurity);
        for (size_t j = 0; j < n; j++)
            if (rows[j].group == g)
                rows[j].e_ref = lo;
    }
    qsort(rows, n, sizeof *rows, ranked_cmp);
    free(reps);
    if (n_groups)
        *n_groups = ng;
    return rows;
}
