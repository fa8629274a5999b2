/* Parameter scans (paper Figs. collapse, scaling, buckle, extarea): independent relaxations at a
 * list of parameter values, spread over threads; each worker takes the next index and writes its
 * result in place, so the output is the same for any thread count. */
#include "pucker/scan.h"

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pucker/observe.h"
#include "pucker/spins.h"

pk_scan_opts pk_scan_opts_default(void)
{
    pk_scan_opts o;
    memset(&o, 0, sizeof o);
    o.param = PK_SCAN_GAMMA;
    o.omega0 = PK_OMEGA0_LINEAR;
    o.dz = 0.1;
    o.relax = pk_relax_opts_default();
    o.n_threads = 1;
    return o;
}

typedef struct {
    const pk_model *base;
    const pk_scan_opts *opts;
    pk_scan_result *res;
    size_t next, done;
    pthread_mutex_t lock;
} scan_ctx;

static void run_point(const scan_ctx *c, pk_scan_point *pt)
{
    const pk_scan_opts *o = c->opts;
    pk_params p = pk_model_params(c->base);
    pk_lattice_kind kind = pk_mesh_lattice(pk_model_mesh(c->base));
    pk_err err;
    pk_model *m = NULL;
    pk_ws_cells *ws = NULL;
    double *x = NULL;
    switch (o->param) {
    case PK_SCAN_GAMMA:
        p.kappa_tilde = pk_kappa_tilde_for_gamma(kind, p.eps, p.k, pt->value, o->omega0);
        break;
    case PK_SCAN_EPS:
        p.eps = pt->value;
        break;
    case PK_SCAN_KAPPA_TILDE:
        p.kappa_tilde = pt->value;
        break;
    }
    pt->eps = p.eps;
    pt->k = p.k;
    pt->kappa_tilde = p.kappa_tilde;
    pt->gamma = pk_gamma_of(kind, p.eps, p.k, p.kappa_tilde, o->omega0);
    m = pk_model_with_params(c->base, &p, &err);
    if (!m)
        goto fail;
    size_t n = pk_model_n_dof(m);
    x = malloc(n * sizeof *x);
    if (!x) {
        pk_err_set(&err, PK_ENOMEM, "out of memory");
        goto fail;
    }
    pk_relax_opts ro = o->relax;
    if (o->with_flat) {
        ro.flat = 1;
        pk_model_reference_state(m, x);
        pk_relax_result fr;
        if (pk_relax(m, x, &ro, &fr, &err) != PK_OK)
            goto fail;
        pt->flat = fr.parts;
        pt->flat_converged = fr.converged;
    }
    ro.flat = o->relax.flat;
    pk_model_reference_state(m, x);
    if (!ro.flat)
        pk_spins_apply(m, o->spins, o->dz, x);
    if (pk_relax(m, x, &ro, &pt->relax, &err) != PK_OK)
        goto fail;
    ws = pk_ws_cells_create(m, &err);
    pk_observables obs;
    if (!ws || pk_observe(m, ws, x, &obs, pt->heights, NULL, NULL, &err) != PK_OK)
        goto fail;
    pt->rms_height = obs.rms_height;
    pt->mean_z = obs.mean_z;
    pt->delta_area = obs.delta_area;
    pt->status = PK_OK;
    goto done;
fail:
    pt->status = err.code;
    snprintf(pt->msg, sizeof pt->msg, "%s", err.msg);
done:
    pk_ws_cells_destroy(ws);
    pk_model_destroy(m);
    free(x);
}

static void *worker(void *arg)
{
    scan_ctx *c = arg;
    while (1) {
        pthread_mutex_lock(&c->lock);
        size_t i = c->next++;
        pthread_mutex_unlock(&c->lock);
        if (i >= c->res->n_points)
            break;
        run_point(c, &c->res->points[i]);
        pthread_mutex_lock(&c->lock);
        c->done++;
        if (c->opts->progress)
            c->opts->progress(c->done, c->res->n_points, c->opts->progress_data);
        pthread_mutex_unlock(&c->lock);
    }
    return NULL;
}

int pk_scan(const pk_model *base, const pk_scan_opts *opts, pk_scan_result *res, pk_err *err)
{
    memset(res, 0, sizeof *res);
    if (opts->n_values == 0 || !opts->values)
        return pk_err_set(err, PK_EINVAL, "a scan needs at least one parameter value");
    if (!opts->spins && pk_model_n_impurities(base) > 0)
        return pk_err_set(err, PK_EINVAL, "a scan needs an initial spin pattern");
    if (opts->n_threads < 1 || opts->n_threads > 256)
        return pk_err_set(err, PK_EINVAL, "thread count must be 1..256 (got %d)", opts->n_threads);
    if (pk_relax_opts_check(&opts->relax, err) != PK_OK)
        return PK_EINVAL;
    for (size_t i = 0; i < opts->n_values; i++) {
        double v = opts->values[i];
        if (!isfinite(v) || (opts->param == PK_SCAN_GAMMA && !(v > 0.0)) ||
            (opts->param == PK_SCAN_EPS && !(v > -1.0)) ||
            (opts->param == PK_SCAN_KAPPA_TILDE && !(v >= 0.0)))
            return pk_err_set(err, PK_EINVAL, "scan value %zu (%g) is out of range", i, v);
    }
    size_t ni = pk_model_n_impurities(base);
    res->n_points = opts->n_values;
    res->n_impurities = ni;
    res->points = calloc(opts->n_values, sizeof *res->points);
    if (!res->points)
        return pk_err_set(err, PK_ENOMEM, "out of memory for the scan");
    for (size_t i = 0; i < opts->n_values; i++) {
        res->points[i].value = opts->values[i];
        res->points[i].heights = calloc(ni + 1, sizeof(double));
        if (!res->points[i].heights) {
            pk_scan_result_free(res);
            return pk_err_set(err, PK_ENOMEM, "out of memory for the scan");
        }
    }
    scan_ctx c = {base, opts, res, 0, 0, PTHREAD_MUTEX_INITIALIZER};
    int nt = opts->n_threads;
    if ((size_t)nt > opts->n_values)
        nt = (int)opts->n_values;
    pthread_t th[256];
    int started = 0;
    for (int t = 1; t < nt; t++)
        if (pthread_create(&th[started], NULL, worker, &c) == 0)
            started++;
    worker(&c); /* the calling thread works too */
    for (int t = 0; t < started; t++)
        pthread_join(th[t], NULL);
    pthread_mutex_destroy(&c.lock);
    return PK_OK;
}

void pk_scan_result_free(pk_scan_result *res)
{
    if (!res || !res->points)
        return;
    for (size_t i = 0; i < res->n_points; i++)
        free(res->points[i].heights);
    free(res->points);
    res->points = NULL;
    res->n_points = 0;
}
