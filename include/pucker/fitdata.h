/* From a catalog to Ising fit data (the adapter between the explorer's storage and ising.h): the
 * usable minima of a catalog as rows (shell features phi of the final pattern, energy per
 * impurity, weight), optionally measured from the relaxed flat state of the array. ising.h itself
 * works on arrays and knows no catalog. */
#ifndef PUCKER_FITDATA_H
#define PUCKER_FITDATA_H

#include <stddef.h>

#include "pucker/catalog.h"
#include "pucker/error.h"
#include "pucker/ising.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    size_t n_shells;      /* 1..PK_FIT_MAX_SHELLS; default 3 */
    int weight_by_count;  /* weight each minimum by how often it was reached; default 0 */
    int include_unproved; /* also minima the Hessian did not prove (or not checked); default 0 */
    int from_flat;        /* measure energies from the flat state (relaxed here once, in 2D, on
                             the first minimum's cell: the same per impurity on every cell);
                             default 0 */
} pk_ising_opts;

pk_ising_opts pk_ising_opts_default(void);

/* Collect the minima of catalog c into d (one row per usable minimum, arrays malloc'ed: free with
 * pk_ising_data_free). Minima whose final pattern has flat impurities or that the Hessian did not
 * prove are left out (counted in n_excluded) unless opts say otherwise. PK_OK, PK_EINVAL (mixed
 * catalog, no array, shells out of range), PK_ENUMERIC (the flat state did not converge),
 * PK_ENOMEM. */
int pk_ising_data_from_catalog(pk_catalog *c, const pk_ising_opts *opts, pk_ising_data *d,
                               pk_err *err);

#ifdef __cplusplus
}
#endif
#endif
