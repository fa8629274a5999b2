/* Merging catalogs (pk_catalog_merge, include/pucker/catalog.h): the records of several runs of
 * one parameter set into a new catalog, in input order (shards of a campaign in shard order), work
 * items already present skipped and minima deduplicated anew. */
#include "explorer/catalog_internal.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* -- shards -- */

/* Shards are merged in shard order, so that all shards of a campaign give the records of the
 * whole run in run order (a shard is a contiguous slice of the work list, explore.h). Writes the
 * input order into order[n]; PK_OK, or PK_EINVAL naming the files that cannot be merged. */
static int shard_order(pk_catalog *const *in, const char *const *inputs, size_t n, size_t *order,
                       pk_catalog_merge_stats *st, pk_err *err)
{
    size_t n_shards = 0;
    for (size_t k = 0; k < n; k++) {
        order[k] = k;
        n_shards += in[k]->params.shard_count > 0;
    }
    if (n_shards == 0)
        return PK_OK;
    for (size_t k = 0; k < n; k++) {
        const pk_catalog_params *a = &in[0]->params, *b = &in[k]->params;
        if ((a->shard_count > 0) != (b->shard_count > 0))
            return pk_err_set(err, PK_EINVAL,
                              "merge: '%s' is %s and '%s' is %s; shards merge only with the other "
                              "shards of their campaign",
                              inputs[0], a->shard_count > 0 ? "a shard" : "not a shard", inputs[k],
                              b->shard_count > 0 ? "a shard" : "not a shard");
        if (strcmp(a->campaign, b->campaign) != 0 || a->shard_count != b->shard_count)
            return pk_err_set(err, PK_EINVAL,
                              "merge: '%s' (shard %ld/%ld of campaign %s) and '%s' (shard %ld/%ld "
                              "of campaign %s) are shards of different campaigns; refusing to "
                              "merge them",
                              inputs[0], a->shard_index + 1, a->shard_count, a->campaign, inputs[k],
                              b->shard_index + 1, b->shard_count, b->campaign);
        for (size_t q = 0; q < k; q++)
            if (in[q]->params.shard_index == b->shard_index)
                return pk_err_set(
                    err, PK_EINVAL, "merge: '%s' and '%s' are both shard %ld/%ld of campaign %s",
                    inputs[q], inputs[k], b->shard_index + 1, b->shard_count, b->campaign);
    }
    /* insertion sort by shard index (n is small) */
    for (size_t k = 1; k < n; k++)
        for (size_t q = k;
             q > 0 && in[order[q - 1]]->params.shard_index > in[order[q]]->params.shard_index;
             q--) {
            size_t t = order[q];
            order[q] = order[q - 1];
            order[q - 1] = t;
        }
    st->shard_count = (size_t)in[0]->params.shard_count;
    st->shards_missing = st->shard_count - n;
    return PK_OK;
}

/* -- merging -- */

static int merge(const char *out_path, const char *const *inputs, size_t n, int force,
                 pk_catalog_merge_stats *stats, pk_err *err)
{
    pk_catalog_merge_stats st;
    memset(&st, 0, sizeof st);
    st.n_inputs = n;
    if (n == 0)
        return pk_err_set(err, PK_EINVAL, "merge: no input catalogs given");
    pk_catalog **in = calloc(n, sizeof *in);
    size_t *order = calloc(n, sizeof *order);
    if (!in || !order) {
        free(in);
        free(order);
        return pk_err_set(err, PK_ENOMEM, "out of memory merging");
    }
    pk_catalog *out = NULL;
    double *x = NULL;
    size_t cap_x = 0;
    int rc = PK_OK;
    for (size_t k = 0; k < n; k++) {
        for (size_t q = 0; q < k; q++)
            if (strcmp(inputs[q], inputs[k]) == 0) {
                rc = pk_err_set(err, PK_EINVAL, "merge: '%s' is given twice", inputs[k]);
                goto done;
            }
        if (strcmp(inputs[k], out_path) == 0) {
            rc = pk_err_set(err, PK_EINVAL, "merge: the output '%s' is also an input", out_path);
            goto done;
        }
        in[k] = pk_catalog_open_read(inputs[k], err);
        if (!in[k]) {
            rc = err ? err->code : PK_EIO;
            goto done;
        }
        st.mixed |= in[k]->mixed;
        if (k == 0)
            continue;
        char what[200];
        pk_catalog_params *a = &in[0]->params, *b = &in[k]->params;
        if (pk_catalog_params_diff(a, b, PK_PARAMS_MERGE, what, sizeof what) > 0) {
            if (!force) {
                rc = pk_err_set(err, PK_EINVAL,
                                "merge: '%s' and '%s' are runs of different parameter sets: %s; "
                                "refusing to mix them (force to merge anyway)",
                                inputs[0], inputs[k], what);
                goto done;
            }
            rec_row pa, pb;
            memset(&pa, 0, sizeof pa);
            memset(&pb, 0, sizeof pb);
            pk_cat_physics_of_params(a, &pa);
            pk_cat_physics_of_params(b, &pb);
            if (!pk_cat_same_physics(&pa, &pb))
                st.mixed = 1;
        }
    }
    rc = shard_order(in, inputs, n, order, &st, err);
    if (rc != PK_OK)
        goto done;
    {
        struct stat sb;
        if (stat(out_path, &sb) == 0) {
            rc = pk_err_set(err, PK_EINVAL,
                            "merge: the output '%s' exists; refusing to overwrite "
                            "it",
                            out_path);
            goto done;
        }
    }
    pk_catalog_params p = in[order[0]]->params;
    snprintf(p.run_kind, sizeof p.run_kind, "merge");
    p.shard_index = p.shard_count = 0; /* the merge is no shard; it keeps the campaign */
    out = pk_cat_open_writer(out_path, &p, PK_CATALOG_CREATE, NULL, st.mixed, err);
    if (!out) {
        rc = err ? err->code : PK_EIO;
        goto done;
    }
    pthread_mutex_lock(&out->mutex);
    for (size_t k = 0; k < n && rc == PK_OK; k++) {
        pk_catalog *s = in[order[k]];
        for (size_t i = 0; i < s->ix.n_rec && rc == PK_OK; i++) {
            st.records_read++;
            rec_row r = s->ix.rec[i];
            const char *strs[5] = {
                pk_cat_text(&s->ix, r.start_key), pk_cat_text(&s->ix, r.initial_pattern),
                pk_cat_text(&s->ix, r.final_pattern), pk_cat_text(&s->ix, r.final_key),
                pk_cat_text(&s->ix, r.message)};
            if (pk_cat_index_has(&out->ix, strs[0], r.method, &r)) {
                st.records_skipped++;
                continue;
            }
            size_t nd = 3 * (size_t)r.n_nodes + 3;
            const double *xp = NULL;
            const rec_row *src = r.coords_offset >= 0 ? &r
                                 : r.minimum >= 0     ? &s->ix.rec[s->ix.min[r.minimum].record]
                                                      : NULL;
            if (src && src->coords_offset >= 0 && 3 * (size_t)src->n_nodes + 3 == nd) {
                if (pk_cat_grow((void **)&x, &cap_x, nd, sizeof *x)) {
                    rc = pk_err_set(err, PK_ENOMEM, "out of memory merging");
                    break;
                }
                char d[WHY_LEN] = "";
                if (pk_cat_read_rows(s->h.coords, H5T_NATIVE_DOUBLE, (size_t)src->coords_offset, nd,
                                     x, d)) {
                    rc = pk_err_set(err, PK_EIO, "merge: cannot read coordinates from '%s': %s",
                                    s->path, d);
                    break;
                }
                xp = x;
            }
            rc = pk_cat_append_row(out, &r, strs, s->ix.imp + r.impurity_offset, xp, NULL, err);
            if (rc == PK_OK)
                st.records_added++;
        }
    }
    st.n_minima = out->ix.n_min;
    pthread_mutex_unlock(&out->mutex);
    if (rc == PK_OK) {
        rc = pk_catalog_close(out, err);
        out = NULL;
    }
done:
    if (out) { /* a failed merge leaves no output behind */
        pk_catalog_destroy(out);
        unlink(out_path);
    }
    for (size_t k = 0; k < n; k++)
        pk_catalog_destroy(in[k]);
    free(in);
    free(order);
    free(x);
    H5Eclear2(H5E_DEFAULT);
    if (stats)
        *stats = st;
    return rc;
}

int pk_catalog_merge(const char *out_path, const char *const *inputs, size_t n, int force,
                     pk_catalog_merge_stats *stats, pk_err *err)
{
    pk_h5_quiet_state q = pk_h5_quiet_begin();
    int rc = merge(out_path, inputs, n, force, stats, err);
    pk_h5_quiet_end(q);
    return rc;
}
