/* Library-private: the minima that pucker connect finds (connect.c) appended to the catalog
 * whose network is open for writing, through the catalog's own writer under the network's lock
 * (catalog_saddles.c). */
#ifndef PUCKER_NETWORK_INTERNAL_H
#define PUCKER_NETWORK_INTERNAL_H

#include <stddef.h>

#include "pucker/catalog.h"
#include "pucker/network.h"

/* Append records recs[0..n_recs) (relaxed on model m, whose physics are the catalog's) to the
 * catalog of writer n with pk_catalog_append, which deduplicates them against the minima by the
 * catalog's rule and makes each durable; added[i] says where record i went. The network's tables
 * are carried over unchanged and n is reopened on the rewritten file, its n_minima counted anew,
 * with /minima_ln_prod grown (on a copy) when it has no row for a new minimum. PK_OK, PK_EINVAL
 * (read-only n, a bad record), the errors of pk_catalog_open and pk_catalog_append; after a
 * failure to reopen, n is read-only. */
int pk_network_add_minima(pk_network *n, const pk_model *m, const pk_catalog_record *recs,
                          size_t n_recs, pk_catalog_added *added, pk_err *err);

#endif
