/* Catalogs of minima (include/pucker/catalog.h, layout in docs/catalog.md): the store of the
 * metastable states an enumeration of spin patterns finds (paper Sec. IV-V). This file checks
 * and appends records and answers the read accessors; the rows and parameters are in
 * catalog_schema.c, the in-memory index in catalog_index.c, the durable file protocol in
 * catalog_file.c, the reader of untrusted files in catalog_read.c and merging in
 * catalog_merge.c. */
#include "explorer/catalog_internal.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pucker/version.h"

/* -- appending -- */

static int check_text(const char *s, const char *what, int required, pk_err *err)
{
    if (!s || !*s) {
        if (required)
            return pk_err_set(err, PK_EINVAL, "catalog record: %s is missing", what);
        return PK_OK;
    }
    if (strlen(s) > MAX_KEY)
        return pk_err_set(err, PK_EINVAL, "catalog record: %s is longer than %d bytes", what,
                          MAX_KEY);
    return PK_OK;
}

static int check_pattern(const char *s, size_t n, const char *what, pk_err *err)
{
    size_t len = strlen(s);
    if (len != n)
        return pk_err_set(err, PK_EINVAL,
                          "catalog record: %s '%.40s' has %zu signs but the cell holds %zu "
                          "impurities",
                          what, s, len, n);
    for (size_t i = 0; i < n; i++)
        if (s[i] != '+' && s[i] != '-' && s[i] != '0')
            return pk_err_set(err, PK_EINVAL,
                              "catalog record: %s: character %zu is '%c' (want +, - or 0)", what,
                              i + 1, s[i]);
    return PK_OK;
}

/* Write row r (with text strs, impurity rows imps, coordinates x) as the next record and commit
 * it. r->minimum etc. are decided here. Caller holds the mutex and validated everything. */
static int fill_row(pk_catalog *c, const pk_model *m, const pk_catalog_record *rec, rec_row *r,
                    pk_catalog_impurity **imps_out, pk_err *err)
{
    const pk_catalog_params *p = &c->params;
    if (!m || !rec)
        return pk_err_set(err, PK_EINVAL, "catalog append: no model or record given");
    const pk_mesh *mesh = pk_model_mesh(m);
    const pk_impurities *im = pk_model_impurities(m);
    pk_params mp = pk_model_params(m);
    rec_row want;
    memset(&want, 0, sizeof want);
    pk_cat_physics_of_params(p, &want);
    if (pk_mesh_lattice(mesh) != p->lattice || im->kind != p->imp_kind ||
        (im->kind == PK_IMP_ARRAY && (im->n != p->array_n || im->m != p->array_m)) ||
        mp.eps != p->eps || mp.k != p->k || mp.kappa_tilde != p->kappa_tilde)
        return pk_err_set(err, PK_EINVAL,
                          "catalog append: the model (%s, %s (%ld,%ld), eps %g, k %g, "
                          "kappa_tilde %g) is not the catalog's run (%s, %s (%ld,%ld), eps %g, "
                          "k %g, kappa_tilde %g)",
                          pk_lattice_name(pk_mesh_lattice(mesh)), pk_imp_kind_name(im->kind), im->n,
                          im->m, mp.eps, mp.k, mp.kappa_tilde, pk_lattice_name(p->lattice),
                          pk_imp_kind_name(p->imp_kind), p->array_n, p->array_m, p->eps, p->k,
                          p->kappa_tilde);
    size_t ni = pk_model_n_impurities(m), nn = pk_model_n_nodes(m), nd = pk_model_n_dof(m);
    int rc;
    if ((rc = check_text(rec->start_key, "start_key", 1, err)) != PK_OK ||
        (rc = check_text(rec->message, "message", 0, err)) != PK_OK ||
        (rc = check_text(rec->final_key, "final_key", rec->status == PK_REC_OK, err)) != PK_OK)
        return rc;
    if (!rec->initial_pattern)
        return pk_err_set(err, PK_EINVAL, "catalog record: initial_pattern is missing");
    if ((rc = check_pattern(rec->initial_pattern, ni, "initial pattern", err)) != PK_OK)
        return rc;
    if (rec->status == PK_REC_OK || (rec->final_pattern && *rec->final_pattern)) {
        if (!rec->final_pattern)
            return pk_err_set(err, PK_EINVAL, "catalog record: final_pattern is missing");
        if ((rc = check_pattern(rec->final_pattern, ni, "final pattern", err)) != PK_OK)
            return rc;
    }
    if (rec->method != PK_METHOD_FIRE && rec->method != PK_METHOD_LBFGS &&
        rec->method != PK_METHOD_PLBFGS)
        return pk_err_set(err, PK_EINVAL, "catalog record: unknown method %d", (int)rec->method);
    if (rec->status < PK_REC_OK || rec->status > PK_REC_ERROR)
        return pk_err_set(err, PK_EINVAL, "catalog record: unknown status %d", (int)rec->status);
    if (rec->relax.stop < PK_STOP_CONVERGED || rec->relax.stop >= PK_STOP_N_REASONS)
        return pk_err_set(err, PK_EINVAL, "catalog record: unknown stop reason %d",
                          (int)rec->relax.stop);
    if (rec->is_minimum < PK_HESSIAN_UNCHECKED || rec->is_minimum > 1)
        return pk_err_set(err, PK_EINVAL, "catalog record: is_minimum must be -1, 0 or 1 (got %d)",
                          rec->is_minimum);
    if (rec->status == PK_REC_OK) {
        double e = rec->relax.energy;
        if (!isfinite(e) || !isfinite(rec->relax.parts.stretch) ||
            !isfinite(rec->relax.parts.bend) || !isfinite(rec->relax.max_grad))
            return pk_err_set(err, PK_EINVAL,
                              "catalog record '%s': status ok but the energy or gradient is not "
                              "finite (record it as nonfinite)",
                              rec->start_key);
        if (!rec->x)
            return pk_err_set(err, PK_EINVAL, "catalog record '%s': status ok needs the state x",
                              rec->start_key);
        for (size_t q = 0; q < nd; q++)
            if (!isfinite(rec->x[q]))
                return pk_err_set(err, PK_EINVAL,
                                  "catalog record '%s': status ok but coordinate %zu is not "
                                  "finite",
                                  rec->start_key, q);
    }
    *r = want;
    pk_cell cell = pk_mesh_cell(mesh);
    r->cell[0] = cell.a11;
    r->cell[1] = cell.a12;
    r->cell[2] = cell.a21;
    r->cell[3] = cell.a22;
    snprintf(r->method, sizeof r->method, "%s", pk_method_name(rec->method));
    snprintf(r->status, sizeof r->status, "%s", pk_rec_status_name(rec->status));
    snprintf(r->stop, sizeof r->stop, "%s", pk_stop_name(rec->relax.stop));
    snprintf(r->pucker_version, sizeof r->pucker_version, "%s", PUCKER_VERSION);
    r->n_impurities = (int64_t)ni;
    r->n_nodes = (int64_t)nn;
    r->energy = rec->relax.energy;
    r->e_stretch = rec->relax.parts.stretch;
    r->e_bend = rec->relax.parts.bend;
    r->energy_per_impurity = ni ? rec->relax.energy / (double)ni : rec->relax.energy;
    r->rms_height = rec->obs.rms_height;
    r->area = rec->obs.area;
    r->delta_area = rec->obs.delta_area;
    r->max_grad = rec->relax.max_grad;
    r->seconds = rec->seconds > 0 ? rec->seconds : rec->relax.seconds;
    r->iterations = rec->relax.iterations;
    r->evaluations = rec->relax.evaluations;
    r->is_minimum = rec->is_minimum;
    r->lowest_eigenvalue = rec->is_minimum == PK_HESSIAN_UNCHECKED ? NAN : rec->lowest_eigenvalue;
    r->n_negative = rec->is_minimum == PK_HESSIAN_UNCHECKED ? -1 : rec->n_negative;
    r->seed = rec->seed;
    pk_catalog_impurity *imps = malloc((ni + 1) * sizeof *imps);
    if (!imps)
        return pk_err_set(err, PK_ENOMEM, "out of memory appending to '%s'", c->path);
    for (size_t q = 0; q < ni; q++) {
        imps[q].height = rec->heights ? rec->heights[q] : NAN;
        imps[q].e_stretch = rec->imp_stretch ? rec->imp_stretch[q] : NAN;
        imps[q].e_bend = rec->imp_bend ? rec->imp_bend[q] : NAN;
    }
    *imps_out = imps;
    return PK_OK;
}

int pk_catalog_append(pk_catalog *c, const pk_model *m, const pk_catalog_record *rec,
                      pk_catalog_added *out, pk_err *err)
{
    if (!c)
        return pk_err_set(err, PK_EINVAL, "catalog append: no catalog");
    pk_h5_quiet_state q = pk_h5_quiet_begin();
    pthread_mutex_lock(&c->mutex);
    int rc;
    pk_catalog_impurity *imps = NULL;
    if (!c->writable) {
        rc = pk_err_set(err, PK_EINVAL, "catalog '%s' is open read-only", c->path);
    } else if (c->broken) {
        rc = pk_err_set(err, PK_EIO,
                        "catalog '%s': an earlier write failed mid-commit; reopen it to go on",
                        c->path);
    } else {
        rec_row r;
        rc = fill_row(c, m, rec, &r, &imps, err);
        if (rc == PK_OK) {
            const char *strs[5] = {rec->start_key, rec->initial_pattern, rec->final_pattern,
                                   rec->final_key, rec->message};
            rc = pk_cat_append_row(c, &r, strs, imps, rec->x, out, err);
        }
    }
    free(imps);
    H5Eclear2(H5E_DEFAULT);
    pthread_mutex_unlock(&c->mutex);
    pk_h5_quiet_end(q);
    return rc;
}

int pk_catalog_has(pk_catalog *c, const char *start_key, pk_method method)
{
    if (!c || !start_key)
        return 0;
    pthread_mutex_lock(&c->mutex);
    rec_row ph;
    memset(&ph, 0, sizeof ph);
    pk_cat_physics_of_params(&c->params, &ph);
    int r = pk_cat_index_has(&c->ix, start_key, pk_method_name(method), &ph);
    pthread_mutex_unlock(&c->mutex);
    return r;
}

/* -- reading -- */

const pk_catalog_params *pk_catalog_get_params(const pk_catalog *c)
{
    return &c->params;
}

int pk_catalog_is_mixed(const pk_catalog *c)
{
    return c->mixed;
}

const char *pk_catalog_path(const pk_catalog *c)
{
    return c->path;
}

const char *pk_catalog_writer_version(const pk_catalog *c)
{
    return c->writer_version;
}

size_t pk_catalog_n_records(pk_catalog *c)
{
    pthread_mutex_lock(&c->mutex);
    size_t n = c->ix.n_rec;
    pthread_mutex_unlock(&c->mutex);
    return n;
}

size_t pk_catalog_n_minima(pk_catalog *c)
{
    pthread_mutex_lock(&c->mutex);
    size_t n = c->ix.n_min;
    pthread_mutex_unlock(&c->mutex);
    return n;
}

size_t pk_catalog_n_failures(pk_catalog *c)
{
    pthread_mutex_lock(&c->mutex);
    size_t n = c->ix.n_failures;
    pthread_mutex_unlock(&c->mutex);
    return n;
}

static void entry_of(const pk_catalog *c, size_t i, pk_catalog_entry *e)
{
    const rec_row *r = &c->ix.rec[i];
    memset(e, 0, sizeof *e);
    e->index = i;
    e->start_key = pk_cat_text(&c->ix, r->start_key);
    e->initial_pattern = pk_cat_text(&c->ix, r->initial_pattern);
    e->final_pattern = pk_cat_text(&c->ix, r->final_pattern);
    e->final_key = pk_cat_text(&c->ix, r->final_key);
    e->message = pk_cat_text(&c->ix, r->message);
    /* parsed when the file was read or the record made: these cannot fail */
    pk_method_parse(r->method, &e->method, NULL);
    pk_cat_parse_status(r->status, &e->status);
    pk_cat_parse_stop(r->stop, &e->stop);
    pk_lattice_parse(r->lattice, &e->lattice, NULL);
    pk_cat_parse_imp_kind(r->imp_kind, &e->imp_kind);
    pk_omega0_parse(r->omega0, &e->omega0, NULL);
    e->array_n = (long)r->array[0];
    e->array_m = (long)r->array[1];
    e->cell = (pk_cell){(long)r->cell[0], (long)r->cell[1], (long)r->cell[2], (long)r->cell[3]};
    e->eps = r->eps;
    e->k = r->k;
    e->kappa_tilde = r->kappa_tilde;
    e->gamma = r->gamma;
    e->n_impurities = (size_t)r->n_impurities;
    e->n_nodes = (size_t)r->n_nodes;
    e->n_dof = 3 * e->n_nodes + 3;
    e->energy = r->energy;
    e->e_stretch = r->e_stretch;
    e->e_bend = r->e_bend;
    e->energy_per_impurity = r->energy_per_impurity;
    e->rms_height = r->rms_height;
    e->area = r->area;
    e->delta_area = r->delta_area;
    e->max_grad = r->max_grad;
    e->seconds = r->seconds;
    e->iterations = (long)r->iterations;
    e->evaluations = (long)r->evaluations;
    e->is_minimum = r->is_minimum;
    e->lowest_eigenvalue = r->lowest_eigenvalue;
    e->n_negative = (long)r->n_negative;
    e->seed = (unsigned long)r->seed;
    e->pucker_version = r->pucker_version;
    e->impurities = c->ix.imp + r->impurity_offset;
    e->minimum = (long)r->minimum;
    e->is_new_minimum = r->new_minimum != 0;
    e->has_coords = r->coords_offset >= 0;
    e->other_method = (long)c->ix.rl[i].other;
    e->disagrees = c->ix.rl[i].disagrees;
}

int pk_catalog_get_record(pk_catalog *c, size_t i, pk_catalog_entry *out, pk_err *err)
{
    pthread_mutex_lock(&c->mutex);
    int rc = PK_OK;
    if (i >= c->ix.n_rec)
        rc = pk_err_set(err, PK_EINVAL, "catalog '%s' has %zu records; there is no record %zu",
                        c->path, c->ix.n_rec, i);
    else
        entry_of(c, i, out);
    pthread_mutex_unlock(&c->mutex);
    return rc;
}

int pk_catalog_get_minimum(pk_catalog *c, size_t j, pk_catalog_minimum *out, pk_err *err)
{
    pthread_mutex_lock(&c->mutex);
    int rc = PK_OK;
    if (j >= c->ix.n_min) {
        rc = pk_err_set(err, PK_EINVAL, "catalog '%s' has %zu minima; there is no minimum %zu",
                        c->path, c->ix.n_min, j);
    } else {
        out->index = j;
        out->record = (size_t)c->ix.min[j].record;
        out->n_reached = c->ix.ml[j].count;
        out->energy_per_impurity = c->ix.rec[out->record].energy_per_impurity;
        out->is_minimum = c->ix.rec[out->record].is_minimum;
        out->flags = c->ix.ml[j].flags;
    }
    pthread_mutex_unlock(&c->mutex);
    return rc;
}

size_t pk_catalog_minimum_records(pk_catalog *c, size_t j, size_t *records, size_t cap)
{
    pthread_mutex_lock(&c->mutex);
    size_t n = 0;
    if (j < c->ix.n_min)
        for (int64_t i = c->ix.ml[j].first; i >= 0; i = c->ix.rl[i].next_in_min) {
            if (n < cap)
                records[n] = (size_t)i;
            n++;
        }
    pthread_mutex_unlock(&c->mutex);
    return n;
}

int pk_catalog_read_coords(pk_catalog *c, size_t i, double *x, size_t n_dof, pk_err *err)
{
    pk_h5_quiet_state q = pk_h5_quiet_begin();
    pthread_mutex_lock(&c->mutex);
    int rc = PK_OK;
    if (i >= c->ix.n_rec) {
        rc = pk_err_set(err, PK_EINVAL, "catalog '%s' has no record %zu", c->path, i);
        goto done;
    }
    const rec_row *r = &c->ix.rec[i];
    size_t nd = 3 * (size_t)r->n_nodes + 3;
    if (n_dof != nd) {
        rc = pk_err_set(err, PK_EINVAL, "record %zu has %zu coordinates, not %zu", i, nd, n_dof);
        goto done;
    }
    const rec_row *src = r;
    if (r->coords_offset < 0 && r->minimum >= 0)
        src = &c->ix.rec[c->ix.min[r->minimum].record];
    if (src->coords_offset < 0 || 3 * (size_t)src->n_nodes + 3 != nd) {
        rc = pk_err_set(err, PK_EINVAL,
                        "catalog '%s': no coordinates stored for record %zu (nor for its "
                        "minimum's first record on the same cell)",
                        c->path, i);
        goto done;
    }
    char d[WHY_LEN] = "no file open";
    if (c->h.coords >= 0)
        d[0] = '\0';
    if (c->h.coords < 0 ||
        pk_cat_read_rows(c->h.coords, H5T_NATIVE_DOUBLE, (size_t)src->coords_offset, nd, x, d))
        rc = pk_err_set(err, PK_EIO, "catalog '%s': cannot read the coordinates of record %zu: %s",
                        c->path, i, d);
done:
    pthread_mutex_unlock(&c->mutex);
    pk_h5_quiet_end(q);
    return rc;
}

pk_model *pk_catalog_record_model(pk_catalog *c, size_t i, pk_err *err)
{
    pk_catalog_entry e;
    if (pk_catalog_get_record(c, i, &e, err) != PK_OK)
        return NULL;
    pk_impurities imp = {e.imp_kind, e.array_n, e.array_m, 0, NULL};
    pk_params p = {e.eps, e.k, e.kappa_tilde};
    return pk_model_create(e.lattice, &e.cell, &imp, &p, err);
}
