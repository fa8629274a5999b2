/* Climbing-image nudged elastic band between two minima of the model (landscape.h): images on the
 * variables of model.h with the strains weighted by a length J (generalized solid-state NEB,
 * Sheppard et al., J. Chem. Phys. 136, 074103 (2012)), the improved tangent of Henkelman & Jonsson
 * (J. Chem. Phys. 113, 9978 (2000), Eqs. 8-11), FIRE 2.0 on the band, plain or preconditioned
 * (the flat-sheet preconditioner of precond.h on every image, after the preconditioned NEB of
 * Makri, Ortner & Kermode, J. Chem. Phys. 150, 094109 (2019)), then Newton on the climbing image
 * and the proof of its index (refine.c). docs/landscape.md. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "landscape/landscape_internal.h"
#include "mechanics/fire_internal.h"
#include "pucker/precond.h"
#include "util/util_internal.h"

pk_refine_opts pk_refine_opts_default(void)
{
    pk_refine_opts o;
    o.grad_tol = 1e-10;
    o.max_iter = 50;
    o.max_step = 0.05;
    o.fixed_node = 0;
    return o;
}

static int refine_opts_check(const pk_refine_opts *o, pk_err *err)
{
    if (!(o->grad_tol > 0.0))
        return pk_err_set(err, PK_EINVAL, "Newton grad_tol must be > 0 (got %g)", o->grad_tol);
    if (o->max_iter < 1)
        return pk_err_set(err, PK_EINVAL, "Newton max_iter must be >= 1 (got %d)", o->max_iter);
    if (!(o->max_step > 0.0))
        return pk_err_set(err, PK_EINVAL, "Newton max_step must be > 0 (got %g)", o->max_step);
    return PK_OK;
}

const char *pk_landscape_status_name(pk_landscape_status s)
{
    static const char *const names[] = {"saddle", "higher-index", "not-converged", "unproved"};
    return (unsigned)s < sizeof names / sizeof names[0] ? names[s] : "unknown";
}

int pk_neb_method_parse(const char *name, pk_neb_method *method, pk_err *err)
{
    if (name && strcmp(name, "fire") == 0) {
        *method = PK_NEB_FIRE;
        return PK_OK;
    }
    if (name && strcmp(name, "pfire") == 0) {
        *method = PK_NEB_PFIRE;
        return PK_OK;
    }
    return pk_err_set(err, PK_EINVAL, "unknown band method '%s' (expected fire or pfire)",
                      name ? name : "(null)");
}

const char *pk_neb_method_name(pk_neb_method method)
{
    static const char *const names[] = {"fire", "pfire"};
    return (unsigned)method < sizeof names / sizeof names[0] ? names[method] : "unknown";
}

pk_neb_opts pk_neb_opts_default(void)
{
    pk_neb_opts o;
    LSC_SEARCH_OPTS_DEFAULTS(o);
    o.n_images = 9;
    o.spring = 0.05;
    o.strain_weight = 0.0;
    o.climb_tol = 0.02;
    o.tol = 1e-3;
    o.max_evals = 200000;
    o.refine = 1;
    o.method = PK_NEB_FIRE;
    o.pfire_dt = 0.0;
    return o;
}

int pk_neb_opts_check(const pk_neb_opts *o, pk_err *err)
{
    if (o->n_images < 3 || o->n_images > 1000)
        return pk_err_set(err, PK_EINVAL,
                          "images must be in 3..1000 (the two endpoints and at least one movable "
                          "image; got %d)",
                          o->n_images);
    if (!(o->spring >= 0.0) || !isfinite(o->spring))
        return pk_err_set(err, PK_EINVAL, "spring constant must be >= 0 (got %g)", o->spring);
    if (!(o->strain_weight >= 0.0) || !isfinite(o->strain_weight))
        return pk_err_set(err, PK_EINVAL, "strain weight must be >= 0 (got %g)", o->strain_weight);
    if (!(o->tol > 0.0))
        return pk_err_set(err, PK_EINVAL, "band tolerance must be > 0 (got %g)", o->tol);
    if (!(o->climb_tol >= o->tol))
        return pk_err_set(err, PK_EINVAL, "climb_tol (%g) must be >= the band tolerance (%g)",
                          o->climb_tol, o->tol);
    if (o->max_evals < 1)
        return pk_err_set(err, PK_EINVAL, "max_evals must be >= 1 (got %ld)", o->max_evals);
    int rc = lsc_check_fire_tols(o->fire_dt, o->fire_max_step, o->endpoint_tol, o->same_tol, err);
    if (rc != PK_OK)
        return rc;
    if (o->threads < 1 || o->threads > 64)
        return pk_err_set(err, PK_EINVAL, "threads must be in 1..64 (got %d)", o->threads);
    if (o->fix_cell != 0 && o->fix_cell != 1)
        return pk_err_set(err, PK_EINVAL, "fix_cell must be 0 or 1 (got %d)", o->fix_cell);
    if (o->escape != 0 && o->escape != 1)
        return pk_err_set(err, PK_EINVAL, "escape must be 0 or 1 (got %d)", o->escape);
    if (o->method != PK_NEB_FIRE && o->method != PK_NEB_PFIRE)
        return pk_err_set(err, PK_EINVAL, "unknown band method %d", (int)o->method);
    if (!(o->pfire_dt >= 0.0) || !isfinite(o->pfire_dt))
        return pk_err_set(err, PK_EINVAL, "band pfire_dt must be >= 0 (got %g)", o->pfire_dt);
    return refine_opts_check(&o->newton, err);
}

struct pk_neb {
    pk_neb_opts o;
    lsc_core core;
    size_t n_dof, n_nodes;
    int n_img;
    double J;       /* metric length of the strains */
    double *y;      /* n_img * n_dof: images in metric coordinates */
    double *g;      /* n_img * n_dof: gradients with respect to y */
    double *e;      /* n_img energies */
    double *arc;    /* n_img */
    double *f;      /* (n_img - 2) * n_dof: minus the NEB force of the interior (FIRE's "g") */
    double *v;      /* (n_img - 2) * n_dof: FIRE velocities */
    double *x_out;  /* n_img * n_dof: images in model variables (pk_neb_image) */
    double *saddle; /* n_dof */
    double *xt;     /* n_dof */
    const double **yp, **gp; /* n_img pointers into y and g (pk_neb_force's arguments) */
    int ran;
    /* PK_NEB_PFIRE only */
    pk_precond *pc;           /* the flat-sheet preconditioner (owned) */
    double *h;                /* n_img * n_dof: P^-1 g per image (the endpoints' rows unused) */
    const double **hp;        /* n_img pointers into h */
    double *tau, *ptau, *pin; /* n_dof each: a tangent, P tau, P's input in model variables */
};

void pk_neb_destroy(pk_neb *b)
{
    if (!b)
        return;
    lsc_core_free(&b->core);
    free(b->y);
    free(b->g);
    free(b->e);
    free(b->arc);
    free(b->f);
    free(b->v);
    free(b->x_out);
    free(b->saddle);
    free(b->xt);
    free(b->yp);
    free(b->gp);
    pk_precond_destroy(b->pc);
    free(b->h);
    free(b->hp);
    free(b->tau);
    free(b->ptau);
    free(b->pin);
    free(b);
}

pk_neb *pk_neb_create(const pk_model *m, const pk_neb_opts *o, pk_err *err)
{
    if (lsc_check_create(m, o, o ? o->newton.fixed_node : 0, "pk_neb_create", err) != PK_OK ||
        pk_neb_opts_check(o, err) != PK_OK)
        return NULL;
    pk_neb *b = calloc(1, sizeof *b);
    if (!b)
        goto oom;
    b->o = *o;
    int rc = lsc_core_init(&b->core, m, o->threads, err);
    if (rc != PK_OK) {
        pk_neb_destroy(b);
        return NULL;
    }
    b->n_dof = pk_model_n_dof(m);
    b->n_nodes = pk_model_n_nodes(m);
    b->n_img = o->n_images;
    size_t n = b->n_dof, ni = (size_t)b->n_img;
    if (n > SIZE_MAX / sizeof(double) / ni)
        goto oom;
    b->y = malloc(ni * n * sizeof *b->y);
    b->g = malloc(ni * n * sizeof *b->g);
    b->x_out = malloc(ni * n * sizeof *b->x_out);
    b->f = calloc((ni - 2) * n, sizeof *b->f);
    b->v = calloc((ni - 2) * n, sizeof *b->v);
    b->e = calloc(ni, sizeof *b->e);
    b->arc = calloc(ni, sizeof *b->arc);
    b->saddle = malloc(n * sizeof *b->saddle);
    b->xt = malloc(n * sizeof *b->xt);
    b->yp = malloc(ni * sizeof *b->yp);
    b->gp = malloc(ni * sizeof *b->gp);
    if (!b->y || !b->g || !b->x_out || !b->f || !b->v || !b->e || !b->arc || !b->saddle || !b->xt ||
        !b->yp || !b->gp)
        goto oom;
    for (size_t i = 0; i < ni; i++) {
        b->yp[i] = b->y + i * n;
        b->gp[i] = b->g + i * n;
    }
    if (o->method == PK_NEB_PFIRE) {
        b->h = calloc(ni * n, sizeof *b->h);
        b->hp = malloc(ni * sizeof *b->hp);
        b->tau = malloc(n * sizeof *b->tau);
        b->ptau = malloc(n * sizeof *b->ptau);
        b->pin = malloc(n * sizeof *b->pin);
        if (!b->h || !b->hp || !b->tau || !b->ptau || !b->pin)
            goto oom;
        for (size_t i = 0; i < ni; i++)
            b->hp[i] = b->h + i * n;
        pk_precond_opts po = pk_precond_opts_default();
        if (!(b->pc = pk_precond_create(m, &po, err))) {
            pk_neb_destroy(b);
            return NULL;
        }
    }
    if (o->strain_weight > 0.0) {
        b->J = o->strain_weight;
    } else {
        /* Sheppard et al.'s J = V^(1/3) N^(1/6), in two dimensions sqrt(A) N^(1/4) */
        double A = pk_mesh_cell_area(pk_model_mesh(m));
        b->J = sqrt(A) * pow((double)b->n_nodes, 0.25);
    }
    return b;
oom:
    pk_err_set(err, PK_ENOMEM, "out of memory creating the elastic band (%d images)", o->n_images);
    pk_neb_destroy(b);
    return NULL;
}

/* -- the band's force -- */

void pk_neb_force(size_t n_dof, const double *const *y, const double *e, const double *const *g,
                  int i, double spring, int climb, double *f, double *tangent)
{
    const double *yp = y[i + 1], *y0 = y[i], *ym = y[i - 1], *gi = g[i];
    /* tau+ = y[i+1] - y[i], tau- = y[i] - y[i-1]; tau = a tau+ + b tau- (Eqs. 8-11 of
     * Henkelman & Jonsson 2000): the uphill neighbour, or at an extremum an energy-weighted mix */
    double pp = 0.0, mm = 0.0, pm = 0.0, gp = 0.0, gm = 0.0;
    for (size_t k = 0; k < n_dof; k++) {
        double tp = yp[k] - y0[k], tm = y0[k] - ym[k];
        pp += tp * tp;
        mm += tm * tm;
        pm += tp * tm;
        gp += gi[k] * tp;
        gm += gi[k] * tm;
    }
    double ep = e[i + 1], e0 = e[i], em = e[i - 1], a, bb;
    if (ep > e0 && e0 > em) {
        a = 1.0, bb = 0.0;
    } else if (ep < e0 && e0 < em) {
        a = 0.0, bb = 1.0;
    } else {
        double dmax = fmax(fabs(ep - e0), fabs(em - e0)), dmin = fmin(fabs(ep - e0), fabs(em - e0));
        if (ep > em)
            a = dmax, bb = dmin;
        else
            a = dmin, bb = dmax;
        if (!(dmax > 0.0)) /* all three equal: the bisector */
            a = bb = 1.0;
    }
    double tt = a * a * pp + 2.0 * a * bb * pm + bb * bb * mm;
    double norm = tt > 0.0 ? sqrt(tt) : 1.0;
    double gt = (a * gp + bb * gm) / norm; /* g . tau (tau unit) */
    double c = climb ? 2.0 * gt : gt + spring * (sqrt(pp) - sqrt(mm));
    for (size_t k = 0; k < n_dof; k++) {
        double tk = (a * (yp[k] - y0[k]) + bb * (y0[k] - ym[k])) / norm;
        f[k] = -gi[k] + c * tk;
        if (tangent)
            tangent[k] = tk;
    }
}

/* -- metric coordinates: y = x on the nodes, J*e on the strains -- */

static void to_metric(const pk_neb *b, const double *x, double *y)
{
    size_t n3 = 3 * b->n_nodes;
    memcpy(y, x, n3 * sizeof *y);
    for (int c = 0; c < 3; c++)
        y[n3 + c] = b->J * x[n3 + c];
}

static void from_metric(const pk_neb *b, const double *y, double *x)
{
    size_t n3 = 3 * b->n_nodes;
    memcpy(x, y, n3 * sizeof *x);
    for (int c = 0; c < 3; c++)
        x[n3 + c] = y[n3 + c] / b->J;
}

/* Energy and metric gradient of image i; 0 if not finite. */
static int eval_image(pk_neb *b, int i)
{
    size_t n = b->n_dof, n3 = 3 * b->n_nodes;
    double *yi = b->y + (size_t)i * n, *gi = b->g + (size_t)i * n;
    from_metric(b, yi, b->xt);
    double e = lsc_eval(&b->core, b->xt, gi);
    for (int c = 0; c < 3; c++)
        gi[n3 + c] /= b->J; /* dE/d(J e) */
    b->e[i] = e;
    return isfinite(e) && isfinite(lsc_max_abs(n, gi));
}

/* Minus the NEB force of every interior image into b->f (translations removed); returns the
 * largest |component| of the force. */
static double band_forces_plain(pk_neb *b, int climb, int i_climb)
{
    size_t n = b->n_dof;
    int ni = b->n_img;
    double fbig = 0.0;
    for (int i = 1; i < ni - 1; i++) {
        double *fi = b->f + (size_t)(i - 1) * n;
        pk_neb_force(n, b->yp, b->e, b->gp, i, b->o.spring, climb && i == i_climb, fi, NULL);
        lsc_remove_mean(b->n_nodes, fi);
        for (size_t k = 0; k < n; k++)
            fi[k] = -fi[k];
        fbig = fmax(fbig, lsc_max_abs(n, fi));
    }
    return fbig;
}

/* v's strains times scale, in place, for P's input or output: y = T x with T = diag(1, J) on the
 * strains, so P in y is T^-1 P T^-1 and P^-1 in y is T P^-1 T (scale J applies T, 1/J T^-1);
 * the strains are zero when the cell is fixed. */
static void scale_strains(const pk_neb *b, double *v, double scale)
{
    size_t n3 = 3 * b->n_nodes;
    for (int c = 0; c < 3; c++)
        v[n3 + c] = b->o.fix_cell ? 0.0 : scale * v[n3 + c];
}

/* The preconditioned band (PK_NEB_PFIRE): per interior image h = P^-1 g (in the metric y, the
 * translations removed) and the NEB force of pk_neb_force with h in place of g, so that the
 * perpendicular and climbing parts are preconditioned and the springs are not:
 *   f~ = -h + (h.tau + spring (|y+ - y| - |y - y-|)) tau,   climbing: f~ = -h + 2 (h.tau) tau.
 * f~ = 0 at the climbing image only where g = 0 (then tau . f~ = h.tau = 0, so h = 0); elsewhere
 * h is parallel to tau: the path is a minimum energy path in the metric P (Makri et al. 2019).
 * -f~ goes into b->f for FIRE. The convergence measure is P f~ = -g + c P tau (c the tangential
 * coefficient above), a force comparable with the plain band's: its largest |component| is
 * returned (+inf when P^-1 failed: *rc is set). */
static double band_forces_pre(pk_neb *b, int climb, int i_climb, int *rc, pk_err *err)
{
    size_t n = b->n_dof;
    int ni = b->n_img;
    double fbig = 0.0;
    for (int i = 1; i < ni - 1; i++) {
        double *hi = b->h + (size_t)i * n, *fi = b->f + (size_t)(i - 1) * n;
        memcpy(b->pin, b->g + (size_t)i * n, n * sizeof *b->pin);
        scale_strains(b, b->pin, b->J);
        if ((*rc = pk_precond_solve(b->pc, b->pin, hi, err)) != PK_OK)
            return INFINITY;
        scale_strains(b, hi, b->J);
        lsc_remove_mean(b->n_nodes, hi);
        pk_neb_force(n, b->yp, b->e, b->hp, i, b->o.spring, climb && i == i_climb, fi, b->tau);
        lsc_remove_mean(b->n_nodes, fi);
        double c = 0.0; /* f~ = -h + c tau */
        for (size_t k = 0; k < n; k++)
            c += (fi[k] + hi[k]) * b->tau[k];
        memcpy(b->pin, b->tau, n * sizeof *b->pin);
        scale_strains(b, b->pin, 1.0 / b->J);
        pk_precond_mult(b->pc, b->pin, b->ptau);
        scale_strains(b, b->ptau, 1.0 / b->J);
        const double *gi = b->g + (size_t)i * n;
        for (size_t k = 0; k < n; k++) {
            b->pin[k] = -gi[k] + c * b->ptau[k]; /* P f~ */
            fi[k] = -fi[k];
        }
        lsc_remove_mean(b->n_nodes, b->pin);
        fbig = fmax(fbig, lsc_max_abs(n, b->pin));
    }
    return fbig;
}

static double band_forces(pk_neb *b, int climb, int i_climb, int *rc, pk_err *err)
{
    return b->o.method == PK_NEB_PFIRE ? band_forces_pre(b, climb, i_climb, rc, err)
                                       : band_forces_plain(b, climb, i_climb);
}

static int highest_interior(const pk_neb *b)
{
    int best = 1;
    for (int i = 2; i < b->n_img - 1; i++)
        if (b->e[i] > b->e[best])
            best = i;
    return best;
}

/* FIRE 2.0 on the interior images (LAMMPS' parameters, as relax.h's defaults), on the NEB force
 * or (PK_NEB_PFIRE) on the preconditioned one, whose dynamics has frequencies of order 1: initial
 * step pfire_dt (0 = 0.1, as relax.h's pfire). Returns 1 when the band met the tolerance, 0
 * otherwise; *nonfinite on a non-finite image, *rc on a preconditioner error. */
static int band_relax(pk_neb *b, long *iters, int *i_climb, double *fmax_out, int *nonfinite,
                      int *rc, pk_err *err)
{
    size_t n = b->n_dof, nb = (size_t)(b->n_img - 2) * n;
    double *x = b->y + n; /* the interior images are contiguous */
    pk_params p = pk_model_params(b->core.m);
    fire_ctl ctl;
    double dt0 = b->o.method == PK_NEB_PFIRE ? (b->o.pfire_dt > 0.0 ? b->o.pfire_dt : 0.1)
                 : b->o.fire_dt > 0.0        ? b->o.fire_dt
                                             : 0.05 / sqrt(p.k + p.kappa_tilde);
    fire_ctl_init(&ctl, dt0, 10.0, 0.02, 0.25, 0.99, 1.1, 0.5, 20);
    memset(b->v, 0, nb * sizeof *b->v);
    int climb = 0, ic = highest_interior(b), converged = 0;
    *nonfinite = 0;
    *rc = PK_OK;
    double fmax = band_forces(b, climb, ic, rc, err);
    long evals0 = b->core.evaluations;
    while (*rc == PK_OK) {
        if (!climb && fmax < b->o.climb_tol) {
            /* plain band partly converged: switch the climbing image on, restart FIRE */
            climb = 1;
            fire_ctl_init(&ctl, dt0, 10.0, 0.02, 0.25, 0.99, 1.1, 0.5, 20);
            memset(b->v, 0, nb * sizeof *b->v);
            ic = highest_interior(b);
            fmax = band_forces(b, climb, ic, rc, err);
            continue;
        }
        if (climb && fmax < b->o.tol) {
            converged = 1;
            break;
        }
        if (b->core.evaluations - evals0 >= b->o.max_evals)
            break;
        fire_sums s = fire_sum_pass(b->f, b->v, nb);
        if (fire_ctl_power(&ctl, -s.gv)) {
            fire_axpy(x, b->v, -0.5 * ctl.dt, nb);
            memset(b->v, 0, nb * sizeof *b->v);
            s.gv = s.vv = 0.0;
        }
        double cv, cg, dt = ctl.dt;
        fire_ctl_coeffs(&ctl, &s, &cv, &cg);
        double v_max = fire_move_pass(x, b->v, b->f, cv, cg, dt, nb);
        double step = dt * v_max;
        if (step > b->o.fire_max_step && isfinite(step))
            fire_axpy(x, b->v, -(1.0 - b->o.fire_max_step / step) * dt, nb);
        for (int i = 1; i < b->n_img - 1; i++)
            if (!eval_image(b, i)) {
                *nonfinite = 1;
                goto out;
            }
        if (climb)
            ic = highest_interior(b);
        fmax = band_forces(b, climb, ic, rc, err);
    }
out:
    *iters = ctl.steps;
    *i_climb = ic;
    *fmax_out = fmax;
    return converged;
}

/* Relax the band (plain, then climbing) from b->y, copy it out, refine its climbing image into
 * b->saddle and prove it into res->saddle; *newton_ok as lsc_refine's converged. */
static int band_and_refine(pk_neb *b, pk_neb_result *res, int *newton_ok, pk_err *err)
{
    size_t n = b->n_dof;
    int ni = b->n_img, nonfinite = 0;
    int rc = PK_OK;
    res->band_converged = band_relax(b, &res->band_iterations, &res->i_climb, &res->band_max_force,
                                     &nonfinite, &rc, err);
    if (rc != PK_OK)
        return rc;
    if (nonfinite)
        return pk_err_set(err, PK_ENUMERIC, "an image of the band reached a non-finite energy");
    for (int i = 0; i < ni; i++) {
        from_metric(b, b->y + (size_t)i * n, b->x_out + (size_t)i * n);
        b->arc[i] = 0.0;
        if (i > 0) {
            double s = 0.0;
            const double *a = b->y + (size_t)i * n, *c = a - n;
            for (size_t k = 0; k < n; k++)
                s += (a[k] - c[k]) * (a[k] - c[k]);
            b->arc[i] = b->arc[i - 1] + sqrt(s);
        }
    }
    b->ran = 1;
    memcpy(b->saddle, b->x_out + (size_t)res->i_climb * n, n * sizeof *b->saddle);
    *newton_ok = 1;
    res->newton_iterations = 0;
    if (b->o.refine) {
        rc = lsc_refine(&b->core, b->saddle, &b->o.newton, newton_ok, &res->newton_iterations, err);
        if (rc != PK_OK)
            return rc;
    }
    return lsc_prove(&b->core, b->saddle, b->o.newton.fixed_node, &res->saddle, NULL, err);
}

/* -- run -- */

int pk_neb_run(pk_neb *b, const double *x_from, const double *x_to, pk_neb_result *res, pk_err *err)
{
    if (!b || !x_from || !x_to || !res)
        return pk_err_set(err, PK_EINVAL, "pk_neb_run: NULL argument");
    double t0 = pk_clock_seconds();
    memset(res, 0, sizeof *res);
    b->ran = 0;
    b->core.evaluations = 0;
    b->core.factorizations = 0;
    size_t n = b->n_dof;
    int ni = b->n_img;
    size_t fixed = b->o.newton.fixed_node;
    b->core.fix_cell = b->o.fix_cell;
    if (b->o.fix_cell) {
        /* one cell for the whole band: the strains are not path variables */
        size_t n3 = 3 * b->n_nodes;
        for (int k = 0; k < 3; k++)
            if (x_from[n3 + k] != x_to[n3 + k])
                return pk_err_set(err, PK_EINVAL,
                                  "fix_cell: the endpoints have different cells (strain %d: %.17g "
                                  "and %.17g)",
                                  k, x_from[n3 + k], x_to[n3 + k]);
    }
    /* -- endpoints: proved minima, not the same one -- */
    int rc = lsc_check_minimum(&b->core, x_from, b->o.endpoint_tol, fixed, "endpoint 'from'",
                               &res->from, err);
    if (rc != PK_OK)
        return rc;
    rc =
        lsc_check_minimum(&b->core, x_to, b->o.endpoint_tol, fixed, "endpoint 'to'", &res->to, err);
    if (rc != PK_OK)
        return rc;
    double d = lsc_distance(b->n_nodes, x_from, x_to);
    if (!(d >= b->o.same_tol))
        return pk_err_set(err, PK_EINVAL,
                          "the endpoints are the same minimum (max |dx| %.3g < %.3g after removing "
                          "the translation)",
                          d, b->o.same_tol);
    res->energy_from = res->from.energy;
    res->energy_to = res->to.energy;
    /* -- initial band: linear interpolation, x_to aligned on x_from's mean node position -- */
    double *y0 = b->y, *y1 = b->y + (size_t)(ni - 1) * n;
    to_metric(b, x_from, y0);
    memcpy(b->xt, x_to, n * sizeof *b->xt);
    lsc_align(b->n_nodes, x_from, b->xt);
    to_metric(b, b->xt, y1);
    for (int i = 1; i < ni - 1; i++) {
        double t = (double)i / (double)(ni - 1);
        double *yi = b->y + (size_t)i * n;
        for (size_t k = 0; k < n; k++)
            yi[k] = (1.0 - t) * y0[k] + t * y1[k];
    }
    for (int i = 0; i < ni; i++)
        if (!eval_image(b, i)) {
            res->status = PK_LANDSCAPE_NOT_CONVERGED;
            return pk_err_set(err, PK_ENUMERIC,
                              "image %d of the linear interpolation has a non-finite energy "
                              "(degenerate faces): the endpoints are too far apart",
                              i);
        }
    /* -- the band: plain, then climbing; Newton and the proof of its climbing image -- */
    int newton_ok = 1;
    res->escaped_energy = NAN;
    rc = band_and_refine(b, res, &newton_ok, err);
    if (rc != PK_OK)
        return rc;
    /* -- a point of index >= 2: the band sits on a ridge (a symmetric band stays symmetric);
     *    push its interior off the ridge along the negative mode closest to zero, sin(pi t) times
     *    1, then 4 times 0.05 a0 at the middle, + then -, and relax it again. Also when Newton
     *    stalled there (R = 48 zigzag flip: max |grad| 7e-4 after 5 steps, the count 2 not
     *    exact): next to a ridge point with a soft second negative mode K is nearly singular -- */
    if (b->o.escape && b->o.refine && res->saddle.index >= 2) {
        res->escaped_index = res->saddle.index;
        res->escaped_energy = res->saddle.energy;
        double lam, lam2;
        double *mode = b->core.r; /* free until the next proof */
        memset(mode, 0, n * sizeof *mode);
        rc = lsc_lowest_mode(&b->core, b->saddle, 30, 1, mode, &lam, &lam2, NULL, err);
        if (rc == PK_ENUMERIC) {
            /* K singular where Newton stalled (R = 48: one Schur eigenvalue within the margin):
             * the band's climbing image itself, then the second Ritz vector of plain Lanczos */
            pk_err_clear(err);
            memset(mode, 0, n * sizeof *mode);
            rc = lsc_lowest_mode(&b->core, b->x_out + (size_t)res->i_climb * n, 30, 1, mode, &lam,
                                 &lam2, NULL, err);
        }
        if (rc == PK_ENUMERIC) {
            pk_err_clear(err);
            memset(b->xt, 0, n * sizeof *b->xt);
            rc = lsc_lowest_mode(&b->core, b->saddle, 60, 0, b->xt, &lam, &lam2, mode, err);
        }
        if (rc != PK_OK)
            return rc;
        double mmax = lsc_max_abs(n, mode);
        /* the band as it converged, in metric coordinates (the mode's strains times J) */
        size_t nb = (size_t)(ni - 2) * n;
        double *keep = malloc(nb * sizeof *keep), *dy = malloc(n * sizeof *dy);
        if (!keep || !dy) {
            free(keep);
            free(dy);
            return pk_err_set(err, PK_ENOMEM, "out of memory for the band's escape");
        }
        memcpy(keep, b->y + n, nb * sizeof *keep);
        to_metric(b, mode, dy);
        int found = 0;
        for (int k2 = 0; k2 < 2 && !found; k2++)
            for (int sign = 1; sign >= -1 && !found; sign -= 2) {
                double h = sign * 0.05 * (double)(1 << (2 * k2)) / mmax;
                memcpy(b->y + n, keep, nb * sizeof *keep);
                for (int i = 1; i < ni - 1; i++) {
                    double w = h * sin(M_PI * (double)i / (double)(ni - 1));
                    double *yi = b->y + (size_t)i * n;
                    for (size_t k = 0; k < n; k++)
                        yi[k] += w * dy[k];
                }
                for (int i = 1; i < ni - 1; i++)
                    if (!eval_image(b, i)) {
                        free(keep);
                        free(dy);
                        return pk_err_set(err, PK_ENUMERIC,
                                          "image %d of the displaced band has a non-finite energy",
                                          i);
                    }
                long it0 = res->band_iterations;
                int nt0 = res->newton_iterations;
                rc = band_and_refine(b, res, &newton_ok, err);
                res->band_iterations += it0;
                res->newton_iterations += nt0;
                if (rc != PK_OK) {
                    free(keep);
                    free(dy);
                    return rc;
                }
                found = newton_ok && res->saddle.index == 1;
            }
        free(keep);
        free(dy);
    }
    int stationary = b->o.refine ? newton_ok && res->saddle.max_grad <= b->o.newton.grad_tol
                                 : res->band_converged;
    res->status = lsc_status(stationary, &res->saddle);
    res->barrier_forward = res->saddle.energy - res->energy_from;
    res->barrier_backward = res->saddle.energy - res->energy_to;
    res->evaluations = b->core.evaluations;
    res->factorizations = b->core.factorizations;
    res->seconds = pk_clock_seconds() - t0;
    return PK_OK;
}

int pk_neb_n_images(const pk_neb *b)
{
    return b ? b->n_img : 0;
}

const double *pk_neb_image(const pk_neb *b, int i)
{
    if (!b || !b->ran || i < 0 || i >= b->n_img)
        return NULL;
    return b->x_out + (size_t)i * b->n_dof;
}

double pk_neb_image_energy(const pk_neb *b, int i)
{
    if (!b || !b->ran || i < 0 || i >= b->n_img)
        return NAN;
    return b->e[i];
}

double pk_neb_image_arc(const pk_neb *b, int i)
{
    if (!b || !b->ran || i < 0 || i >= b->n_img)
        return NAN;
    return b->arc[i];
}

const double *pk_neb_saddle(const pk_neb *b)
{
    return b && b->ran ? b->saddle : NULL;
}
