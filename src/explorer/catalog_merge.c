/* Merging catalogs (pk_catalog_merge, include/pucker/catalog.h): the records of several runs of
 * one parameter set into a new catalog, in input order, work items already present skipped and
 * minima deduplicated anew. */
#include "explorer/catalog_internal.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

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
    if (!in)
        return pk_err_set(err, PK_ENOMEM, "out of memory merging");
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
    pk_catalog_params p = in[0]->params;
    snprintf(p.run_kind, sizeof p.run_kind, "merge");
    out = pk_cat_open_writer(out_path, &p, PK_CATALOG_CREATE, NULL, st.mixed, err);
    if (!out) {
        rc = err ? err->code : PK_EIO;
        goto done;
    }
    pthread_mutex_lock(&out->mutex);
    for (size_t k = 0; k < n && rc == PK_OK; k++) {
        pk_catalog *s = in[k];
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
