/* Fits of the cluster expansion (cluster.h): weighted least squares of E/M = E0 + sum_a J_a
 * (m_a Phi_a) through dense.h, standard errors from the covariance sigma^2 (A^T A)^-1, exact
 * leave-one-out residuals r_i / (1 - h_ii) from the hat matrix, forward selection by the
 * leave-one-out RMS, and the ground states the fit predicts among enumerated patterns. */
#include "pucker/cluster.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pucker/spins.h"
#include "util/dense_internal.h"

#include "cluster_internal.h"
#include "ising_internal.h"

pk_cluster_fit_opts pk_cluster_fit_opts_default(void)
{
    /* 1e-10: well above the round-off of O(1) correlations (1e-16) and below any real
     * correlation difference of patterns with <= 20 sites (multiples of 1/(20*12)) */
    return (pk_cluster_fit_opts){.select = 0, .rcond = 1e-10};
}

/* Workspace of one fit. */
typedef struct {
    size_t n, k; /* data, candidate orbits */
    const double *x, *y, *w;
    double *a, *b, *ata, *ev, *evec, *coef;
} work;

/* Fit the subset sel[0..ns) into res (when res != NULL). Returns PK_OK with *cv the LOO RMS
 * (INFINITY when a point alone determines a parameter) and *rank; PK_E* on failure. */
static int fit_subset(work *wk, const size_t *sel, size_t ns, double rcond, double *cv,
                      size_t *rank, pk_cluster_fit *res, pk_err *err)
{
    size_t n = wk->n, p = 1 + ns;
    for (size_t i = 0; i < n; i++) {
        double sw = sqrt(wk->w ? wk->w[i] : 1.0);
        wk->a[i * p] = sw;
        for (size_t j = 0; j < ns; j++)
            wk->a[i * p + 1 + j] = sw * wk->x[i * wk->k + sel[j]];
        wk->b[i] = sw * wk->y[i];
    }
    double sv[PK_CLUSTER_MAX_ORBITS + 1];
    pk_dense_lstsq_info li;
    int rc = pk_dense_lstsq(n, p, wk->a, wk->b, rcond, wk->coef, sv, &li, err);
    if (rc != PK_OK)
        return rc;
    *rank = li.rank;
    *cv = INFINITY;
    if (li.rank < p)
        return PK_OK;
    /* (A^T A)^-1 from its eigen-decomposition (P x P, P <= 65) */
    for (size_t r = 0; r < p; r++)
        for (size_t c = 0; c < p; c++) {
            double s = 0;
            for (size_t i = 0; i < n; i++)
                s += wk->a[i * p + r] * wk->a[i * p + c];
            wk->ata[r * p + c] = s;
        }
    rc = pk_dense_eig_sym(p, wk->ata, wk->ev, wk->evec, err);
    if (rc != PK_OK)
        return rc;
    if (!(wk->ev[0] > 0))
        return PK_OK; /* numerically singular despite the SVD rank: treat as undetermined */
    for (size_t r = 0; r < p; r++) /* ata <- inverse */
        for (size_t c = 0; c < p; c++) {
            double s = 0;
            for (size_t l = 0; l < p; l++)
                s += wk->evec[r * p + l] * wk->evec[c * p + l] / wk->ev[l];
            wk->ata[r * p + c] = s;
        }
    double sw = 0, ss = 0, sl = 0;
    int loo_ok = 1;
    for (size_t i = 0; i < n; i++) {
        const double *ai = &wk->a[i * p];
        double fit = 0, hii = 0;
        for (size_t r = 0; r < p; r++) {
            fit += ai[r] * wk->coef[r];
            double t = 0;
            for (size_t c = 0; c < p; c++)
                t += wk->ata[r * p + c] * ai[c];
            hii += ai[r] * t;
        }
        double wi = wk->w ? wk->w[i] : 1.0;
        double ri = (wk->b[i] - fit) / sqrt(wi); /* residual in energy units */
        sw += wi;
        ss += wi * ri * ri;
        /* 1e-10: leverage this close to 1 means the point alone fixes a parameter */
        if (!(hii < 1 - 1e-10))
            loo_ok = 0;
        else
            sl += wi * (ri / (1 - hii)) * (ri / (1 - hii));
    }
    if (loo_ok)
        *cv = sqrt(sl / sw);
    if (res) {
        res->n_selected = ns;
        memcpy(res->orbit, sel, ns * sizeof *sel);
        res->rms_residual = sqrt(ss / sw);
        res->cv_rmse = *cv;
        res->condition = sv[p - 1] > 0 ? sv[0] / sv[p - 1] : INFINITY;
        /* sigma^2 = sum w r^2 / (n - p), errors sqrt(sigma^2 (A^T A)^-1_jj) */
        double s2 = n > p ? ss / (double)(n - p) : NAN;
        res->e0 = wk->coef[0];
        res->e0_err = sqrt(s2 * wk->ata[0]);
        for (size_t j = 0; j < ns; j++) {
            res->eci[j] = wk->coef[1 + j];
            res->eci_err[j] = sqrt(s2 * wk->ata[(1 + j) * p + 1 + j]);
        }
    }
    return PK_OK;
}

static void work_free(work *wk)
{
    free(wk->a);
    free(wk->b);
    free(wk->ata);
    free(wk->ev);
    free(wk->evec);
    free(wk->coef);
}

int pk_cluster_fit_run(size_t n_data, size_t n_orbits, const double *features, const double *e,
                       const double *w, const pk_cluster_fit_opts *opts, pk_cluster_fit *res,
                       pk_err *err)
{
    if (n_orbits < 1 || n_orbits > PK_CLUSTER_MAX_ORBITS)
        return pk_err_set(err, PK_EINVAL, "cluster fit: %zu orbits (want 1..%d)", n_orbits,
                          PK_CLUSTER_MAX_ORBITS);
    if (n_data == 0)
        return pk_err_set(err, PK_EINVAL, "cluster fit: no minima to fit");
    for (size_t i = 0; i < n_data; i++) {
        if (!isfinite(e[i]))
            return pk_err_set(err, PK_EINVAL, "cluster fit: energy %zu is not finite", i);
        if (w && !(w[i] > 0 && isfinite(w[i])))
            return pk_err_set(err, PK_EINVAL, "cluster fit: weight %zu must be > 0 (got %g)", i,
                              w[i]);
        for (size_t a = 0; a < n_orbits; a++)
            if (!isfinite(features[i * n_orbits + a]))
                return pk_err_set(err, PK_EINVAL, "cluster fit: feature %zu of row %zu not finite",
                                  a, i);
    }
    if (!opts->select && n_data <= 1 + n_orbits)
        return pk_err_set(err, PK_EINVAL,
                          "cluster fit underdetermined: %zu parameters (E0 + %zu clusters) but "
                          "only %zu minima; need more minima than parameters, or fewer clusters "
                          "(or --clusters auto)",
                          1 + n_orbits, n_orbits, n_data);
    if (opts->select && n_data < 3)
        return pk_err_set(err, PK_EINVAL,
                          "cluster fit: %zu minima; cross-validated selection needs at least 3",
                          n_data);
    memset(res, 0, sizeof *res);
    res->n_data = n_data;
    res->n_orbits = n_orbits;
    size_t pmax = 1 + n_orbits;
    work wk = {.n = n_data, .k = n_orbits, .x = features, .y = e, .w = w};
    wk.a = malloc(n_data * pmax * sizeof *wk.a);
    wk.b = malloc(n_data * sizeof *wk.b);
    wk.ata = malloc(pmax * pmax * sizeof *wk.ata);
    wk.ev = malloc(pmax * sizeof *wk.ev);
    wk.evec = malloc(pmax * pmax * sizeof *wk.evec);
    wk.coef = malloc(pmax * sizeof *wk.coef);
    int rc = PK_OK;
    if (!wk.a || !wk.b || !wk.ata || !wk.ev || !wk.evec || !wk.coef) {
        rc = pk_err_set(err, PK_ENOMEM, "out of memory in cluster fit (%zu x %zu)", n_data, pmax);
        goto done;
    }
    size_t sel[PK_CLUSTER_MAX_ORBITS] = {0}, ns = 0, rank;
    double cv;
    if (!opts->select) {
        for (size_t a = 0; a < n_orbits; a++)
            sel[a] = a;
        rc = fit_subset(&wk, sel, n_orbits, opts->rcond, &cv, &rank, res, err);
        if (rc == PK_OK && rank < pmax)
            rc = pk_err_set(err, PK_EINVAL,
                            "cluster fit underdetermined: the %zu minima's correlations have rank "
                            "%zu < %zu parameters (the catalog cannot tell these clusters apart); "
                            "use fewer clusters or --clusters auto",
                            n_data, rank, pmax);
        goto done;
    }
    /* -- forward selection: add the orbit that lowers the LOO RMS most, while one does -- */
    double best;
    rc = fit_subset(&wk, sel, 0, opts->rcond, &best, &rank, NULL, err);
    while (rc == PK_OK && ns < n_orbits && ns + 2 < n_data) {
        size_t pick = n_orbits;
        double pick_cv = best;
        for (size_t a = 0; a < n_orbits; a++) {
            int used = 0;
            for (size_t j = 0; j < ns; j++)
                used |= sel[j] == a;
            if (used)
                continue;
            size_t trial[PK_CLUSTER_MAX_ORBITS];
            memcpy(trial, sel, ns * sizeof *sel);
            trial[ns] = a;
            rc = fit_subset(&wk, trial, ns + 1, opts->rcond, &cv, &rank, NULL, err);
            if (rc != PK_OK)
                break;
            if (rank == ns + 2 && cv < pick_cv)
                pick = a, pick_cv = cv;
        }
        if (rc != PK_OK || pick == n_orbits)
            break;
        size_t pos = ns++; /* keep sel ascending */
        while (pos > 0 && sel[pos - 1] > pick)
            sel[pos] = sel[pos - 1], pos--;
        sel[pos] = pick;
        best = pick_cv;
    }
    if (rc == PK_OK && ns == 0)
        rc = pk_err_set(err, PK_EINVAL,
                        "cluster fit: no cluster lowers the leave-one-out error of E0 alone on "
                        "%zu minima",
                        n_data);
    if (rc == PK_OK)
        rc = fit_subset(&wk, sel, ns, opts->rcond, &cv, &rank, res, err);
done:
    work_free(&wk);
    return rc;
}

double pk_cluster_fit_predict(const pk_cluster_fit *fit, const double *features)
{
    double e = fit->e0;
    for (size_t k = 0; k < fit->n_selected; k++)
        e += fit->eci[k] * features[fit->orbit[k]];
    return e;
}

/* -- predicted ground states among enumerated patterns -- */

/* The cluster expansion's prediction: keys of patterns that are not flat. */
typedef struct {
    const pk_cluster_set *cs;
    const pk_cluster_fit *fit;
} cluster_model;

static int cluster_predict(void *ctx, const char *key, double *e)
{
    const cluster_model *cm = ctx;
    double f[PK_CLUSTER_MAX_ORBITS];
    int flat;
    if (pk_cluster_features_key(cm->cs, key, f, &flat, NULL) != PK_OK || flat)
        return 0;
    *e = pk_cluster_fit_predict(cm->fit, f);
    return 1;
}

long pk_cluster_ground_states(const pk_cluster_set *cs, const pk_cluster_fit *fit, size_t max_sites,
                              pk_ising_prediction *best, size_t n_best, pk_err *err)
{
    if (n_best == 0)
        return 0;
    if (max_sites < 1 || max_sites > 16)
        return pk_err_set(err, PK_EINVAL, "ground-state search: 1..16 sites per cell (got %zu)",
                          max_sites);
    const pk_superlattice sl = *cluster_set_superlattice(cs);
    cluster_model cm = {cs, fit};
    return ising_ground_search(&sl, max_sites, cluster_predict, &cm, best, n_best, err);
}
