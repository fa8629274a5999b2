/* Buckling thresholds (paper Sec. II.B, III.C, IV.B, V). The flat 2D-relaxed sheet is stationary
 * in 3D (z -> -z symmetry) and does not depend on kappa_tilde, so its stability is decided by the
 * pencil kt*B + S alone: gamma_c is where it stops being positive definite, bracketed by Cholesky
 * factorisations (hessian.h). Pattern thresholds bisect on gamma with relaxations (FIRE, then
 * Newton); the finite-size scan fits gamma_c = gamma_inf + slope/R. */
#include "pucker/threshold.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "pucker/spins.h"
#include "stability/pencil_internal.h"
#include "util/util_internal.h"

/* -- linear stability of the flat state -- */

/* How far below the bracket, in units of rtol, the multiplicity is counted when the count at
 * kt_lo is not exact: 1000 rtol = 1e-5 by default, where the unstable eigenvalues of the tests'
 * cases are 3e-9..2e-8 of the largest (tests/test_inertia.c, test_pencil_inertia), far outside
 * the Schur block's round-off margin (~1e-13 relative). */
#define MULT_BELOW 1000.0

pk_threshold_opts pk_threshold_opts_default(void)
{
    pk_threshold_opts o;
    memset(&o, 0, sizeof o);
    o.rtol = 1e-8;
    o.gamma_guess = 15.0;
    o.omega0 = PK_OMEGA0_LINEAR;
    o.relax = pk_relax_opts_default();
    o.polish_tol = 1e-12;
    o.fixed_node = 0;
    o.sign_floor = 1e-3;
    return o;
}

static int threshold_opts_check(const pk_threshold_opts *o, const pk_model *m, pk_err *err)
{
    if (!(o->rtol > 0.0 && o->rtol < 1.0))
        return pk_err_set(err, PK_EINVAL, "threshold tolerance must be in (0, 1) (got %g)",
                          o->rtol);
    if (!(o->gamma_guess > 0.0) || !isfinite(o->gamma_guess))
        return pk_err_set(err, PK_EINVAL, "gamma guess must be finite and > 0 (got %g)",
                          o->gamma_guess);
    if (!(o->polish_tol >= 0.0) || !isfinite(o->polish_tol))
        return pk_err_set(err, PK_EINVAL, "polish tolerance must be >= 0 (got %g)", o->polish_tol);
    if (o->fixed_node >= pk_model_n_nodes(m))
        return pk_err_set(err, PK_EINVAL, "fixed node %zu out of range (model has %zu nodes)",
                          o->fixed_node, pk_model_n_nodes(m));
    return pk_relax_opts_check(&o->relax, err);
}

/* The 2D-relaxed flat state in x: FIRE (pk_relax, flat), then Newton in the plane. */
static int flat_state(const pk_model *m, const pk_threshold_opts *o, double *x,
                      pk_threshold_result *res, pk_err *err)
{
    pk_model_reference_state(m, x);
    pk_relax_opts ro = o->relax;
    ro.flat = 1;
    pk_relax_result rr;
    int rc = pk_relax(m, x, &ro, &rr, err);
    if (rc != PK_OK)
        return rc;
    if (rr.stop == PK_STOP_NONFINITE)
        return pk_err_set(err, PK_ENUMERIC, "the 2D relaxation of the flat state diverged");
    res->flat_energy = rr.energy;
    res->flat_max_grad = rr.max_grad;
    res->flat_stop = rr.stop;
    if (o->polish_tol > 0.0) {
        pk_hessian *h = pk_hessian_create(m, err);
        if (!h)
            return err ? err->code : PK_ENOMEM;
        pk_newton_opts no = pk_newton_opts_default();
        no.flat = 1;
        no.fix_cell = ro.fix_cell;
        no.grad_tol = o->polish_tol;
        no.fixed_node = o->fixed_node;
        pk_newton_result nr;
        rc = pk_hessian_newton(h, x, &no, &nr, err);
        pk_hessian_destroy(h);
        if (rc != PK_OK)
            return rc;
        /* a stall at the round-off floor still improves on FIRE; keep the better state */
        res->flat_energy = nr.energy;
        res->flat_max_grad = nr.max_grad;
        res->flat_stop = nr.stop;
    }
    for (size_t i = 0; i < pk_model_n_nodes(m); i++)
        x[3 * i + 2] = 0.0;
    return PK_OK;
}

int pk_threshold_linear(const pk_model *m, const pk_threshold_opts *o, pk_threshold_result *res,
                        double *x_flat, double *mode, signed char *signs, pk_err *err)
{
    memset(res, 0, sizeof *res);
    if (threshold_opts_check(o, m, err) != PK_OK)
        return PK_EINVAL;
    double t0 = pk_clock_seconds();
    pk_params p = pk_model_params(m);
    pk_lattice_kind kind = pk_mesh_lattice(pk_model_mesh(m));
    res->omega0 = pk_omega0(kind, p.eps, o->omega0);
    size_t n = pk_model_n_dof(m);
    double *x = malloc(n * sizeof *x);
    if (!x)
        return pk_err_set(err, PK_ENOMEM, "out of memory for the flat state");
    pk_hessian_zz *zz = NULL;
    int rc = flat_state(m, o, x, res, err);
    if (rc != PK_OK)
        goto done;
    zz = pk_hessian_zz_create(m, x, o->fixed_node, err);
    if (!zz) {
        rc = err ? err->code : PK_ENOMEM;
        goto done;
    }
    /* -- bracket: kt_hi positive definite, kt_lo not, a factor 2 apart -- */
    double kt0 = pk_kappa_tilde_for_gamma(kind, p.eps, p.k, o->gamma_guess, o->omega0);
    if (!(kt0 > 0.0) || !isfinite(kt0))
        kt0 = 0.01 * p.k; /* eps <= 0: no Omega0 to scale by; the search below decides */
    int pd = 0;
    rc = pk_hessian_zz_is_posdef(zz, kt0, &pd, err);
    if (rc != PK_OK)
        goto done;
    double kt_lo, kt_hi;
    if (pd) {
        kt_hi = kt0;
        kt_lo = 0.5 * kt0;
        int k = 0;
        /* 2^-50: far below any physical kt (and below round-off of S relative to B) */
        for (; k < 50; k++) {
            rc = pk_hessian_zz_is_posdef(zz, kt_lo, &pd, err);
            if (rc != PK_OK)
                goto done;
            if (!pd)
                break;
            kt_hi = kt_lo;
            kt_lo *= 0.5;
        }
        if (pd) {
            res->has_threshold = 0;
            res->kappa_tilde_c = res->kt_lo = res->kt_hi = 0.0;
            res->gamma_c = res->gamma_lo = res->gamma_hi = INFINITY;
            res->mode_eigenvalue = NAN;
            if (signs)
                memset(signs, 0, pk_model_n_impurities(m));
            if (mode)
                memset(mode, 0, pk_model_n_nodes(m) * sizeof *mode);
            goto finish;
        }
    } else {
        kt_lo = kt0;
        kt_hi = 2.0 * kt0;
        int k = 0;
        for (; k < 60; k++) {
            rc = pk_hessian_zz_is_posdef(zz, kt_hi, &pd, err);
            if (rc != PK_OK)
                goto done;
            if (pd)
                break;
            kt_lo = kt_hi;
            kt_hi *= 2.0;
        }
        if (!pd) {
            rc = pk_err_set(err, PK_ENUMERIC,
                            "the out-of-plane Hessian of the flat state is not positive definite "
                            "even at kappa_tilde = %g",
                            kt_hi);
            goto done;
        }
    }
    /* -- geometric bisection -- */
    while (kt_hi / kt_lo - 1.0 > o->rtol) {
        double mid = sqrt(kt_lo * kt_hi);
        if (!(mid > kt_lo && mid < kt_hi))
            break; /* the bracket is at round-off */
        rc = pk_hessian_zz_is_posdef(zz, mid, &pd, err);
        if (rc != PK_OK)
            goto done;
        if (pd)
            kt_hi = mid;
        else
            kt_lo = mid;
    }
    res->has_threshold = 1;
    res->kt_lo = kt_lo;
    res->kt_hi = kt_hi;
    res->kappa_tilde_c = sqrt(kt_lo * kt_hi);
    res->gamma_c = pk_gamma_of(kind, p.eps, p.k, res->kappa_tilde_c, o->omega0);
    res->gamma_lo = pk_gamma_of(kind, p.eps, p.k, kt_hi, o->omega0);
    res->gamma_hi = pk_gamma_of(kind, p.eps, p.k, kt_lo, o->omega0);
    /* -- the unstable mode: the near-null vector at the stable end of the bracket -- */
    size_t nn = pk_model_n_nodes(m);
    double *z = mode ? mode : malloc(nn * sizeof *z);
    if (!z) {
        rc = pk_err_set(err, PK_ENOMEM, "out of memory for the unstable mode");
        goto done;
    }
    /* the exact count at kt_lo; the bracket can be narrower than the round-off of the count
     * (rtol 1e-8: an unstable eigenvalue ~1e-14 there, inside the Schur block's margin), and then
     * the count is taken MULT_BELOW * rtol lower */
    rc = pk_hessian_zz_inertia(zz, kt_lo, &res->mode_multiplicity, &res->mode_multiplicity_exact,
                               err);
    if (rc == PK_OK && !res->mode_multiplicity_exact)
        rc = pk_hessian_zz_inertia(zz, kt_lo * (1.0 - MULT_BELOW * o->rtol),
                                   &res->mode_multiplicity, &res->mode_multiplicity_exact, err);
    if (rc == PK_OK)
        rc = pk_hessian_zz_lowest(zz, kt_hi, 0, &res->mode_eigenvalue, z, err);
    if (rc == PK_OK && signs)
        pk_hessian_mode_signs(m, z, 1, o->sign_floor, signs);
    if (z != mode)
        free(z);
    if (rc != PK_OK)
        goto done;
finish:
    res->factorizations = pk_hessian_zz_factorizations(zz);
    if (x_flat)
        memcpy(x_flat, x, n * sizeof *x);
done:
    res->seconds = pk_clock_seconds() - t0;
    pk_hessian_zz_destroy(zz);
    free(x);
    return rc;
}

/* -- pattern thresholds -- */

pk_pattern_threshold_opts pk_pattern_threshold_opts_default(void)
{
    pk_pattern_threshold_opts o;
    memset(&o, 0, sizeof o);
    o.rms_floor = 1e-4;
    o.rtol = 1e-4;
    o.dz = 0.1;
    o.gamma_start = 0.0;
    o.gamma_max = 1000.0;
    o.relax = pk_relax_opts_default();
    o.relax.grad_tol = 1e-7;
    o.relax.max_evals = 200000;
    o.newton = pk_newton_opts_default();
    o.newton.max_iter = 100;
    o.omega0 = PK_OMEGA0_LINEAR;
    return o;
}

static int pattern_opts_check(const pk_pattern_threshold_opts *o, const pk_model *m, pk_err *err)
{
    if (!(o->rms_floor > 0.0) || !isfinite(o->rms_floor))
        return pk_err_set(err, PK_EINVAL, "RMS height floor must be > 0 (got %g)", o->rms_floor);
    if (!(o->rtol > 0.0 && o->rtol < 1.0))
        return pk_err_set(err, PK_EINVAL, "pattern threshold tolerance must be in (0, 1) (got %g)",
                          o->rtol);
    if (!isfinite(o->dz) || o->dz == 0.0)
        return pk_err_set(err, PK_EINVAL,
                          "initial displacement must be finite and non-zero "
                          "(got %g)",
                          o->dz);
    if (!(o->gamma_start >= 0.0) || !isfinite(o->gamma_start))
        return pk_err_set(err, PK_EINVAL, "gamma start must be >= 0 (got %g)", o->gamma_start);
    if (!(o->gamma_max > o->gamma_start) || !isfinite(o->gamma_max))
        return pk_err_set(err, PK_EINVAL, "gamma max must exceed gamma start (got %g)",
                          o->gamma_max);
    if (o->relax.flat)
        return pk_err_set(err, PK_EINVAL, "pattern relaxations cannot be flat");
    if (pk_relax_opts_check(&o->relax, err) != PK_OK)
        return PK_EINVAL;
    return pk_newton_opts_check(&o->newton, m, err);
}

/* RMS impurity height about the mean of all nodes, and whether every non-zero spin has the sign
 * of its impurity's height. */
static void pattern_measure(const pk_model *m, const signed char *spins, const double *x,
                            double floor, double *rms, int *keeps)
{
    size_t nn = pk_model_n_nodes(m), ni = pk_model_n_impurities(m);
    double mean = 0.0, s2 = 0.0;
    for (size_t i = 0; i < nn; i++)
        mean += x[3 * i + 2];
    mean /= (double)nn;
    int match = 1;
    for (size_t q = 0; q < ni; q++) {
        double h = x[3 * pk_model_impurity_node(m, q) + 2] - mean;
        s2 += h * h;
        if (spins[q] != 0 && !(h * (double)spins[q] > 0.0))
            match = 0;
    }
    *rms = ni ? sqrt(s2 / (double)ni) : 0.0;
    *keeps = match && *rms > floor;
}

/* One relaxation at gamma with a Hessian object that may be reused (rebound to the model). */
static int probe(const pk_model *m, const signed char *spins, double gamma,
                 const pk_pattern_threshold_opts *o, pk_hessian **hp, double *x, double *rms,
                 int *keeps, int *is_min, pk_err *err)
{
    pk_params p = pk_model_params(m);
    pk_lattice_kind kind = pk_mesh_lattice(pk_model_mesh(m));
    p.kappa_tilde = pk_kappa_tilde_for_gamma(kind, p.eps, p.k, gamma, o->omega0);
    pk_model *mg = pk_model_with_params(m, &p, err);
    if (!mg)
        return err ? err->code : PK_ENOMEM;
    int rc = PK_OK;
    if (!*hp) {
        *hp = pk_hessian_create(mg, err);
        if (!*hp) {
            rc = err ? err->code : PK_ENOMEM;
            goto done;
        }
    } else if ((rc = pk_hessian_rebind(*hp, mg, err)) != PK_OK) {
        goto done;
    }
    pk_model_reference_state(mg, x);
    pk_spins_apply(mg, spins, o->dz, x);
    pk_relax_result rr;
    rc = pk_relax(mg, x, &o->relax, &rr, err);
    if (rc != PK_OK)
        goto done;
    if (rr.stop == PK_STOP_NONFINITE) {
        rc = pk_err_set(err, PK_ENUMERIC, "relaxation at gamma = %g diverged", gamma);
        goto done;
    }
    pk_newton_opts no = o->newton;
    no.fix_cell = o->relax.fix_cell;
    pk_newton_result nr;
    rc = pk_hessian_newton(*hp, x, &no, &nr, err);
    if (rc != PK_OK)
        goto done;
    pattern_measure(mg, spins, x, o->rms_floor, rms, keeps);
    if (is_min) {
        pk_hessian_opts ho = pk_hessian_opts_default();
        ho.n_eigen = 0;
        ho.fix_cell = o->relax.fix_cell;
        pk_hessian_result hr;
        rc = pk_hessian_check(*hp, x, &ho, &hr, NULL, NULL, err);
        if (rc == PK_OK)
            *is_min = hr.is_minimum;
    }
done:
    /* the Hessian must not keep pointing at the model freed here */
    if (*hp && rc == PK_OK)
        rc = pk_hessian_rebind(*hp, m, err);
    pk_model_destroy(mg);
    return rc;
}

int pk_threshold_pattern_probe(const pk_model *m, const signed char *spins, double gamma,
                               const pk_pattern_threshold_opts *o, double *x, double *rms,
                               int *keeps, pk_err *err)
{
    if (pattern_opts_check(o, m, err) != PK_OK)
        return PK_EINVAL;
    if (!(gamma > 0.0) || !isfinite(gamma))
        return pk_err_set(err, PK_EINVAL, "gamma must be finite and > 0 (got %g)", gamma);
    pk_hessian *h = NULL;
    int rc = probe(m, spins, gamma, o, &h, x, rms, keeps, NULL, err);
    pk_hessian_destroy(h);
    return rc;
}

int pk_threshold_pattern(const pk_model *m, const signed char *spins,
                         const pk_pattern_threshold_opts *o, pk_pattern_threshold_result *res,
                         pk_err *err)
{
    memset(res, 0, sizeof *res);
    if (pattern_opts_check(o, m, err) != PK_OK)
        return PK_EINVAL;
    double t0 = pk_clock_seconds();
    size_t n = pk_model_n_dof(m);
    double *x = malloc(n * sizeof *x);
    if (!x)
        return pk_err_set(err, PK_ENOMEM, "out of memory for the pattern threshold");
    pk_hessian *h = NULL;
    int rc = PK_OK;
    /* the flat state's threshold: below it the flat state is a stable minimum */
    pk_threshold_opts to = pk_threshold_opts_default();
    to.omega0 = o->omega0;
    to.relax.fix_cell = o->relax.fix_cell;
    pk_threshold_result tr;
    rc = pk_threshold_linear(m, &to, &tr, NULL, NULL, NULL, err);
    if (rc != PK_OK)
        goto done;
    res->gamma_linear = tr.gamma_c;
    double g_lo = o->gamma_start > 0.0 ? o->gamma_start
                                       : (tr.has_threshold ? tr.gamma_c * (1.0 - 1e-3) : 1.0);
    double rms = 0.0, rms_hi = 0.0;
    int keeps = 0;
    /* -- the lower end must not keep the pattern -- */
    rc = probe(m, spins, g_lo, o, &h, x, &rms, &keeps, NULL, err);
    res->n_relaxations++;
    if (rc != PK_OK)
        goto done;
    if (keeps) {
        rc = pk_err_set(err, PK_EINVAL,
                        "the pattern is already buckled at the lower end gamma = %g (RMS height "
                        "%g); give a smaller start",
                        g_lo, rms);
        goto done;
    }
    /* -- expand upwards by 25% until it keeps the pattern -- */
    double g_hi = g_lo;
    for (;;) {
        g_hi = fmin(g_hi * 1.25, o->gamma_max);
        rc = probe(m, spins, g_hi, o, &h, x, &rms, &keeps, NULL, err);
        res->n_relaxations++;
        if (rc != PK_OK)
            goto done;
        if (keeps) {
            rms_hi = rms;
            break;
        }
        g_lo = g_hi;
        if (g_hi >= o->gamma_max) {
            res->found = 0;
            res->gamma_lo = g_lo;
            res->gamma_c = res->gamma_hi = INFINITY;
            goto done;
        }
    }
    /* -- geometric bisection -- */
    while (g_hi / g_lo - 1.0 > o->rtol) {
        double mid = sqrt(g_lo * g_hi);
        rc = probe(m, spins, mid, o, &h, x, &rms, &keeps, NULL, err);
        res->n_relaxations++;
        if (rc != PK_OK)
            goto done;
        if (keeps) {
            g_hi = mid;
            rms_hi = rms;
        } else {
            g_lo = mid;
        }
    }
    int is_min = 0;
    rc = probe(m, spins, g_hi, o, &h, x, &rms_hi, &keeps, &is_min, err);
    res->n_relaxations++;
    if (rc != PK_OK)
        goto done;
    pk_params p = pk_model_params(m);
    pk_lattice_kind kind = pk_mesh_lattice(pk_model_mesh(m));
    res->found = 1;
    res->gamma_lo = g_lo;
    res->gamma_hi = g_hi;
    res->gamma_c = sqrt(g_lo * g_hi);
    res->kappa_tilde_c = pk_kappa_tilde_for_gamma(kind, p.eps, p.k, res->gamma_c, o->omega0);
    res->rms_hi = rms_hi;
    res->is_minimum_hi = is_min;
done:
    res->seconds = pk_clock_seconds() - t0;
    pk_hessian_destroy(h);
    free(x);
    return rc;
}

/* -- finite-size scan -- */

int pk_threshold_fit_inverse_R(const double *R, const double *y, size_t n, pk_inverse_R_fit *fit,
                               pk_err *err)
{
    memset(fit, 0, sizeof *fit);
    if (n < 2)
        return pk_err_set(err, PK_EINVAL, "a fit in 1/R needs at least 2 points (got %zu)", n);
    double mx = 0.0, my = 0.0;
    for (size_t i = 0; i < n; i++) {
        if (!(R[i] > 0.0) || !isfinite(R[i]) || !isfinite(y[i]))
            return pk_err_set(err, PK_EINVAL, "fit point %zu is not usable (R = %g, y = %g)", i,
                              R[i], y[i]);
        mx += 1.0 / R[i];
        my += y[i];
    }
    mx /= (double)n;
    my /= (double)n;
    double sxx = 0.0, sxy = 0.0;
    for (size_t i = 0; i < n; i++) {
        double dx = 1.0 / R[i] - mx;
        sxx += dx * dx;
        sxy += dx * (y[i] - my);
    }
    if (!(sxx > 0.0))
        return pk_err_set(err, PK_EINVAL, "a fit in 1/R needs at least two different R");
    fit->n = n;
    fit->slope = sxy / sxx;
    fit->gamma_inf = my - fit->slope * mx;
    double ssr = 0.0;
    for (size_t i = 0; i < n; i++) {
        double r = y[i] - fit->gamma_inf - fit->slope / R[i];
        ssr += r * r;
    }
    fit->rms_residual = sqrt(ssr / (double)n);
    if (n > 2) {
        double s2 = ssr / (double)(n - 2);
        fit->slope_err = sqrt(s2 / sxx);
        fit->gamma_inf_err = sqrt(s2 * (1.0 / (double)n + mx * mx / sxx));
    }
    return PK_OK;
}

int pk_threshold_scan_R(pk_lattice_kind kind, const pk_params *params, const long *R, size_t n,
                        const pk_threshold_opts *o, pk_threshold_result *res, pk_err *err)
{
    pk_impurities imp = {PK_IMP_SINGLE, 0, 0, 0, NULL};
    for (size_t i = 0; i < n; i++) {
        if (R[i] < 1)
            return pk_err_set(err, PK_EINVAL, "domain radius must be >= 1 (got %ld)", R[i]);
        pk_cell cell = kind == PK_LATTICE_TRI ? pk_cell_hex(R[i]) : pk_cell_square(R[i]);
        pk_model *m = pk_model_create(kind, &cell, &imp, params, err);
        if (!m)
            return err ? err->code : PK_EINVAL;
        int rc = pk_threshold_linear(m, o, &res[i], NULL, NULL, NULL, err);
        pk_model_destroy(m);
        if (rc != PK_OK)
            return rc;
    }
    return PK_OK;
}
