/* Relaxers: FIRE 2.0 and NLopt L-BFGS on the energy of energy.h, nodes and cell together.
 * Both work on internal variables y: node coordinates as they are and the cell strains scaled by
 * sqrt(n_nodes), which gives the strain directions a curvature of order k like the node ones
 * (the cell's stiffness grows with its area). Convergence is always judged on dE/dx. */
#include "pucker/relax.h"

#include <float.h>
#include <math.h>
#include <nlopt.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "mechanics/energy_internal.h"
#include "mechanics/fire_internal.h"

int pk_method_parse(const char *name, pk_method *method, pk_err *err)
{
    if (name && strcmp(name, "fire") == 0) {
        *method = PK_METHOD_FIRE;
        return PK_OK;
    }
    if (name && strcmp(name, "lbfgs") == 0) {
        *method = PK_METHOD_LBFGS;
        return PK_OK;
    }
    return pk_err_set(err, PK_EINVAL, "unknown method '%s' (expected fire or lbfgs)",
                      name ? name : "(null)");
}

const char *pk_method_name(pk_method method)
{
    return method == PK_METHOD_LBFGS ? "lbfgs" : "fire";
}

const char *pk_stop_name(pk_stop stop)
{
    switch (stop) {
    case PK_STOP_CONVERGED:
        return "converged";
    case PK_STOP_MAXEVAL:
        return "max-evaluations";
    case PK_STOP_STALLED:
        return "stalled";
    case PK_STOP_NONFINITE:
        return "non-finite";
    }
    return "unknown";
}

pk_relax_opts pk_relax_opts_default(void)
{
    pk_relax_opts o;
    memset(&o, 0, sizeof o);
    o.method = PK_METHOD_FIRE;
    o.grad_tol = 1e-9;
    o.max_evals = 1000000;
    o.threads = 1;
    o.fire_dt = 0.0; /* auto, see pk_relax_opts */
    o.fire_dt_max = 10.0;
    o.fire_dt_min = 0.02;
    o.fire_alpha0 = 0.25;
    o.fire_f_alpha = 0.99;
    o.fire_f_inc = 1.1;
    o.fire_f_dec = 0.5;
    o.fire_n_delay = 20;
    o.fire_max_step = 0.1;
    o.lbfgs_storage = 20;
    o.lbfgs_restarts = 50;
    return o;
}

int pk_relax_opts_check(const pk_relax_opts *o, pk_err *err)
{
    if (o->method != PK_METHOD_FIRE && o->method != PK_METHOD_LBFGS)
        return pk_err_set(err, PK_EINVAL, "unknown relaxation method %d", (int)o->method);
    if (!(o->grad_tol > 0.0) || !isfinite(o->grad_tol))
        return pk_err_set(err, PK_EINVAL, "gradient tolerance must be finite and > 0 (got %g)",
                          o->grad_tol);
    if (o->max_evals <= 0)
        return pk_err_set(err, PK_EINVAL, "evaluation budget must be > 0 (got %ld)", o->max_evals);
    if (!(o->fire_dt >= 0.0) || !(o->fire_dt_max >= 1.0) || !(o->fire_dt_min > 0.0) ||
        !(o->fire_dt_min <= 1.0) || !(o->fire_alpha0 > 0.0 && o->fire_alpha0 < 1.0) ||
        !(o->fire_f_alpha > 0.0 && o->fire_f_alpha <= 1.0) || !(o->fire_f_inc >= 1.0) ||
        !(o->fire_f_dec > 0.0 && o->fire_f_dec < 1.0) || o->fire_n_delay < 0 ||
        !(o->fire_max_step > 0.0))
        return pk_err_set(err, PK_EINVAL, "invalid FIRE parameters");
    if (o->threads < 1 || o->threads > 64)
        return pk_err_set(err, PK_EINVAL, "threads per evaluation must be 1..64 (got %d)",
                          o->threads);
    if (o->lbfgs_storage < 1 || o->lbfgs_restarts < 0)
        return pk_err_set(err, PK_EINVAL, "invalid L-BFGS parameters");
    return PK_OK;
}

/* -- the objective in internal variables -- */

typedef struct {
    pk_evaluator *ev;
    const pk_model *model;
    const pk_relax_opts *opts;
    size_t n_dof, n_nodes;
    double cell_scale; /* y_cell = e * cell_scale */
    double *x, *gx;    /* workspace in model variables */
    long evals;
    int converged, nonfinite;
    double *x_conv; /* first state found with max|gx| < tol */
    double *x_best; /* lowest-energy state seen (L-BFGS fallback) */
    double e_best;  /* its energy (L-BFGS: relative to x_ref) */
    int use_delta;  /* L-BFGS: compare energies as E(x) - E(x_ref) (pk_energy_delta) */
    double *x_ref;
    double obj_scale; /* L-BFGS: objective multiplied by this (see run_lbfgs) */
} objective;

static void y_to_x(const objective *ob, const double *y, double *x)
{
    size_t nn3 = 3 * ob->n_nodes;
    memcpy(x, y, nn3 * sizeof *x);
    for (int c = 0; c < 3; c++)
        x[nn3 + c] = ob->opts->fix_cell ? ob->x[nn3 + c] : y[nn3 + c] / ob->cell_scale;
    if (ob->opts->flat)
        for (size_t n = 0; n < ob->n_nodes; n++)
            x[3 * n + 2] = 0.0;
}

static void x_to_y(const objective *ob, const double *x, double *y)
{
    size_t nn3 = 3 * ob->n_nodes;
    memcpy(y, x, nn3 * sizeof *y);
    for (int c = 0; c < 3; c++)
        y[nn3 + c] = x[nn3 + c] * ob->cell_scale;
}

/* Evaluate at y; gy receives the gradient in internal variables (masked as the options say).
 * Returns the energy (with use_delta: relative to x_ref); records convergence and the best
 * point. */
static double eval_y(objective *ob, const double *y, double *gy, double *max_g)
{
    size_t nn3 = 3 * ob->n_nodes;
    double *x = ob->x;
    y_to_x(ob, y, x);
    /* the gradient goes straight into gy (dE/dx for now; the cell entries are scaled below) */
    double e = pk_energy_eval(ob->ev, x, gy, NULL);
    if (ob->use_delta && isfinite(e))
        e = pk_energy_delta(ob->ev, x, ob->x_ref, NULL);
    ob->evals++;
    if (ob->opts->flat)
        for (size_t n = 0; n < ob->n_nodes; n++)
            gy[3 * n + 2] = 0.0;
    if (ob->opts->fix_cell)
        gy[nn3] = gy[nn3 + 1] = gy[nn3 + 2] = 0.0;
    double g = fire_max_abs(gy, ob->n_dof);
    int finite = isfinite(e) && isfinite(g);
    for (int c = 0; c < 3; c++)
        gy[nn3 + c] /= ob->cell_scale;
    if (!finite) {
        ob->nonfinite = 1;
        *max_g = INFINITY;
        return e;
    }
    if (e < ob->e_best) {
        /* x becomes the best state by exchanging buffers instead of copying (both hold the
         * same fixed strain, which y_to_x reads from ob->x) */
        ob->e_best = e;
        ob->x = ob->x_best;
        ob->x_best = x;
    }
    if (g < ob->opts->grad_tol && !ob->converged) {
        ob->converged = 1;
        memcpy(ob->x_conv, x, ob->n_dof * sizeof *x);
    }
    *max_g = g;
    return e;
}

/* -- FIRE 2.0 --
 * FIRE works on the model variables x in place; its velocities v and gradients g hold the cell
 * entries in the internal (scaled) variables y_cell = e * cell_scale. One step is two passes over
 * the state besides the evaluation: fire_sum_pass (max |g|, g.v, g.g, v.v) and fire_move_pass
 * (kick, mixing and move at once; |v - dt g|^2 is formed from the sums instead of a pass of its
 * own). */

/* FIRE's node passes run on the evaluator's threads over its rows (pk_evaluator_parallel_rows),
 * each row's partial results kept apart and combined in row order: the same bits for every thread
 * count. */
typedef struct {
    double *x, *v;
    double *g;         /* the sum pass also applies the flat mask to it */
    size_t row_dofs;   /* 3 * nodes per row */
    double cv, cg, dt; /* the move pass's coefficients */
    fire_sums *part;   /* per row */
    double *v_max;     /* per row */
    int flat;
} fire_rows;

static void fire_sum_rows(void *ctx, long r0, long r1)
{
    fire_rows *fr = ctx;
    size_t n = fr->row_dofs;
    for (long r = r0; r < r1; r++) {
        double *g = fr->g + n * (size_t)r;
        if (fr->flat)
            for (size_t k = 2; k < n; k += 3)
                g[k] = 0.0;
        fr->part[r] = fire_sum_pass(g, fr->v + n * (size_t)r, n);
    }
}

static void fire_move_rows(void *ctx, long r0, long r1)
{
    fire_rows *fr = ctx;
    size_t n = fr->row_dofs;
    for (long r = r0; r < r1; r++) {
        size_t o = n * (size_t)r;
        fr->v_max[r] = fire_move_pass(fr->x + o, fr->v + o, fr->g + o, fr->cv, fr->cg, fr->dt, n);
    }
}

/* Evaluate at x into g, mask g as the options say, scale its cell part, and form FIRE's sums. */
static double fire_eval(objective *ob, fire_rows *fr, long n_rows, const double *x, double *g,
                        const double *v, fire_sums *s)
{
    size_t nn3 = 3 * ob->n_nodes;
    double e = pk_energy_eval(ob->ev, x, g, NULL);
    ob->evals++;
    if (ob->opts->fix_cell)
        g[nn3] = g[nn3 + 1] = g[nn3 + 2] = 0.0;
    fr->g = g;
    fr->v = (double *)v;
    pk_evaluator_parallel_rows(ob->ev, fire_sum_rows, fr);
    *s = fr->part[0];
    for (long r = 1; r < n_rows; r++) {
        s->gv += fr->part[r].gv;
        s->gg += fr->part[r].gg;
        s->vv += fr->part[r].vv;
        s->gmax = fmax(s->gmax, fr->part[r].gmax);
    }
    for (int c = 0; c < 3; c++) {
        double gc = g[nn3 + c];
        /* convergence is judged on dE/dx; NaN makes gmax +inf */
        s->gmax = isnan(gc) ? INFINITY : fmax(s->gmax, fabs(gc));
        gc /= ob->cell_scale;
        g[nn3 + c] = gc;
        s->gv += gc * v[nn3 + c];
        s->gg += gc * gc;
        s->vv += v[nn3 + c] * v[nn3 + c];
    }
    if (!isfinite(e) || !isfinite(s->gmax))
        ob->nonfinite = 1;
    else if (s->gmax < ob->opts->grad_tol)
        ob->converged = 1;
    return e;
}

/* x += h v over nodes and cell (cell velocities are in scaled variables) */
static void fire_shift(objective *ob, double *x, const double *v, double h)
{
    size_t nn3 = 3 * ob->n_nodes;
    fire_axpy(x, v, h, nn3);
    for (int c = 0; c < 3; c++)
        x[nn3 + c] += h * v[nn3 + c] / ob->cell_scale;
}

/* A copy of the state every this many steps: what a run that meets a non-finite value returns
 * (a copy per step would cost a pass over the state). */
enum { FIRE_CHECKPOINT_STEPS = 64 };

static int run_fire(objective *ob, double *x, long *iterations, pk_stop *stop_out, pk_err *err)
{
    const pk_relax_opts *o = ob->opts;
    size_t n = ob->n_dof, nn3 = 3 * ob->n_nodes;
    double *v = calloc(n, sizeof *v), *g = malloc(n * sizeof *g);
    double *checkpoint = malloc(n * sizeof *checkpoint);
    long n_rows = pk_evaluator_n_rows(ob->ev);
    fire_rows fr = {x, v, g, nn3 / (size_t)n_rows, 0, 0, 0, malloc((size_t)n_rows * sizeof(fire_sums)),
                    malloc((size_t)n_rows * sizeof(double)), o->flat};
    if (!v || !g || !checkpoint || !fr.part || !fr.v_max) {
        free(v);
        free(g);
        free(checkpoint);
        free(fr.part);
        free(fr.v_max);
        return pk_err_set(err, PK_ENOMEM, "out of memory in FIRE");
    }
    memcpy(checkpoint, x, n * sizeof *x);
    pk_params p = pk_model_params(ob->model);
    fire_ctl ctl;
    fire_ctl_init(&ctl, o->fire_dt > 0.0 ? o->fire_dt : 0.05 / sqrt(p.k + p.kappa_tilde),
                  o->fire_dt_max, o->fire_dt_min, o->fire_alpha0, o->fire_f_alpha, o->fire_f_inc,
                  o->fire_f_dec, o->fire_n_delay);
    fire_sums s;
    fire_eval(ob, &fr, n_rows, x, g, v, &s);
    pk_stop stop = PK_STOP_MAXEVAL;
    while (1) {
        if (ob->nonfinite) {
            memcpy(x, checkpoint, n * sizeof *x);
            stop = PK_STOP_NONFINITE;
            break;
        }
        if (ob->converged) {
            stop = PK_STOP_CONVERGED;
            break;
        }
        if (ob->evals >= o->max_evals)
            break;
        if (ctl.steps % FIRE_CHECKPOINT_STEPS == 0)
            memcpy(checkpoint, x, n * sizeof *x);
        /* the power P = F . v with F = -g decides dt and alpha (fire_internal.h) */
        if (fire_ctl_power(&ctl, -s.gv)) {
            fire_shift(ob, x, v, -0.5 * ctl.dt);
            memset(v, 0, n * sizeof *v);
            s.gv = s.vv = 0.0;
        }
        double cv, cg, dt = ctl.dt;
        fire_ctl_coeffs(&ctl, &s, &cv, &cg);
        fr.cv = cv, fr.cg = cg, fr.dt = dt;
        pk_evaluator_parallel_rows(ob->ev, fire_move_rows, &fr);
        double v_max = fr.v_max[0];
        for (long r = 1; r < n_rows; r++)
            v_max = fmax(v_max, fr.v_max[r]);
        for (int c = 0; c < 3; c++) {
            v[nn3 + c] = cv * v[nn3 + c] - cg * g[nn3 + c];
            x[nn3 + c] += dt * v[nn3 + c] / ob->cell_scale;
            v_max = fmax(v_max, fabs(v[nn3 + c]));
        }
        /* no coordinate moves more than fire_max_step: take back the excess (rare) */
        double step_max = dt * v_max;
        if (step_max > o->fire_max_step && isfinite(step_max))
            fire_shift(ob, x, v, -(1.0 - o->fire_max_step / step_max) * dt);
        fire_eval(ob, &fr, n_rows, x, g, v, &s);
    }
    *iterations = ctl.steps;
    *stop_out = stop;
    free(v);
    free(g);
    free(checkpoint);
    free(fr.part);
    free(fr.v_max);
    return PK_OK;
}

/* -- L-BFGS through NLopt -- */

typedef struct {
    objective *ob;
    nlopt_opt opt;
} nlopt_ctx;

/* NLopt's LBFGS always passes a gradient; the objective is scaled by ob->obj_scale. Once pucker's
 * criterion is met (or the budget is spent, or a value is not finite) the run is stopped from
 * here; NLopt may call once more after a forced stop, which is harmless. */
static double nlopt_objective(unsigned n, const double *y, double *grad, void *data)
{
    (void)n;
    nlopt_ctx *c = data;
    objective *ob = c->ob;
    double gmax;
    double e = eval_y(ob, y, grad ? grad : ob->gx, &gmax);
    if (grad)
        for (size_t i = 0; i < ob->n_dof; i++)
            grad[i] *= ob->obj_scale;
    if (ob->nonfinite || ob->converged || ob->evals >= ob->opts->max_evals)
        nlopt_force_stop(c->opt);
    return isfinite(e) ? e * ob->obj_scale : HUGE_VAL;
}

static pk_stop run_lbfgs(objective *ob, double *y, long *iterations, int *last, pk_err *err,
                         int *rc)
{
    const pk_relax_opts *o = ob->opts;
    *rc = PK_OK;
    /* NLopt's L-BFGS stops by itself once max|grad| < 1e-8 (a fixed absolute test). Scaling the
     * objective by 1e-6/grad_tol moves that test a factor 100 below pucker's tolerance, so it is
     * pucker's criterion that ends the run; the iterates do not depend on the scale. */
    ob->obj_scale = fmax(1.0, 1e-6 / o->grad_tol);
    nlopt_opt opt = nlopt_create(NLOPT_LD_LBFGS, (unsigned)ob->n_dof);
    if (!opt) {
        *rc = pk_err_set(err, PK_ELIB, "NLopt could not create an L-BFGS optimiser");
        return PK_STOP_STALLED;
    }
    nlopt_ctx ctx = {ob, opt};
    nlopt_set_min_objective(opt, nlopt_objective, &ctx);
    nlopt_set_vector_storage(opt, (unsigned)o->lbfgs_storage);
    nlopt_set_ftol_rel(opt, 0.0);
    nlopt_set_ftol_abs(opt, 0.0);
    nlopt_set_xtol_rel(opt, 0.0);
    pk_stop stop = PK_STOP_STALLED;
    int stalls = 0;
    ob->use_delta = 1;
    for (int attempt = 0; attempt <= o->lbfgs_restarts; attempt++) {
        long budget = o->max_evals - ob->evals;
        if (budget <= 0) {
            stop = PK_STOP_MAXEVAL;
            break;
        }
        /* each run measures energies from its starting point (see pk_energy_delta) */
        y_to_x(ob, y, ob->x_ref);
        memcpy(ob->x_best, ob->x_ref, ob->n_dof * sizeof *ob->x_best);
        ob->e_best = 0.0;
        nlopt_set_maxeval(opt, (int)(budget > 2000000000L ? 2000000000L : budget));
        double fmin_val;
        nlopt_result r = nlopt_optimize(opt, y, &fmin_val);
        *last = (int)r;
        if (r == NLOPT_OUT_OF_MEMORY) {
            *rc = pk_err_set(err, PK_ENOMEM, "NLopt ran out of memory");
            break;
        }
        if (r == NLOPT_INVALID_ARGS) {
            *rc = pk_err_set(err, PK_ELIB, "NLopt rejected its arguments");
            break;
        }
        if (ob->nonfinite) {
            stop = PK_STOP_NONFINITE;
            break;
        }
        if (ob->converged) {
            stop = PK_STOP_CONVERGED;
            break;
        }
        if (ob->evals >= o->max_evals || r == NLOPT_MAXEVAL_REACHED) {
            stop = PK_STOP_MAXEVAL;
            break;
        }
        /* NLopt stopped early (SUCCESS on its own test, ROUNDOFF_LIMITED, or FAILURE from a line
         * search breakdown): restart from the best point with a fresh L-BFGS memory, and give
         * up after three restarts in a row that gain nothing. */
        x_to_y(ob, ob->x_best, y);
        if (!(ob->e_best < 0.0)) {
            if (++stalls >= 3)
                break;
        } else {
            stalls = 0;
        }
    }
    *iterations = ob->evals;
    nlopt_destroy(opt);
    return stop;
}

/* -- driver -- */

static double now_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int pk_relax(const pk_model *m, double *x, const pk_relax_opts *opts, pk_relax_result *res,
             pk_err *err)
{
    if (pk_relax_opts_check(opts, err) != PK_OK)
        return PK_EINVAL;
    double t0 = now_seconds();
    int rc = PK_OK;
    objective ob;
    memset(&ob, 0, sizeof ob);
    memset(res, 0, sizeof *res);
    ob.model = m;
    ob.opts = opts;
    ob.n_nodes = pk_model_n_nodes(m);
    ob.n_dof = pk_model_n_dof(m);
    ob.cell_scale = sqrt((double)ob.n_nodes);
    ob.e_best = HUGE_VAL;
    ob.obj_scale = 1.0;
    ob.ev = pk_evaluator_create(m, err);
    ob.gx = malloc(ob.n_dof * sizeof *ob.gx);
    /* L-BFGS works on its own variables y and keeps the converged, best and reference states;
     * FIRE works on x in place */
    int lbfgs = opts->method == PK_METHOD_LBFGS;
    double *y = NULL;
    if (lbfgs) {
        ob.x = malloc(ob.n_dof * sizeof *ob.x);
        ob.x_conv = malloc(ob.n_dof * sizeof *ob.x_conv);
        ob.x_best = malloc(ob.n_dof * sizeof *ob.x_best);
        ob.x_ref = malloc(ob.n_dof * sizeof *ob.x_ref);
        y = malloc(ob.n_dof * sizeof *y);
    }
    if (!ob.ev || !ob.gx || (lbfgs && (!ob.x || !ob.x_conv || !ob.x_best || !ob.x_ref || !y))) {
        rc = pk_err_set(err, PK_ENOMEM, "out of memory in relaxation");
        goto done;
    }
    if (opts->threads > 1) {
        pk_err terr;
        int trc = pk_evaluator_set_threads(ob.ev, opts->threads, &terr);
        /* a thread that cannot be started leaves the evaluator on one thread: same results */
        if (trc != PK_OK && trc != PK_ELIB) {
            rc = pk_err_set(err, trc, "%s", terr.msg);
            goto done;
        }
    }
    if (opts->flat)
        for (size_t n = 0; n < ob.n_nodes; n++)
            x[3 * n + 2] = 0.0;
    long iterations = 0;
    int last = 0;
    pk_stop stop = PK_STOP_STALLED;
    if (!lbfgs) {
        rc = run_fire(&ob, x, &iterations, &stop, err);
        if (rc != PK_OK)
            goto done;
    } else {
        memcpy(ob.x, x, ob.n_dof * sizeof *x); /* fix_cell reads the fixed strain from here */
        memcpy(ob.x_best, x, ob.n_dof * sizeof *x);
        x_to_y(&ob, x, y);
        stop = run_lbfgs(&ob, y, &iterations, &last, err, &rc);
        if (rc != PK_OK)
            goto done;
    }
    /* the returned state: FIRE leaves its last (or, after a non-finite value, its last checkpointed)
     * state in x; L-BFGS returns the converged state, else the best one */
    if (lbfgs)
        memcpy(x, ob.converged ? ob.x_conv : ob.x_best, ob.n_dof * sizeof *x);
    double e = pk_energy_eval(ob.ev, x, ob.gx, &res->parts);
    if (opts->flat)
        for (size_t n = 0; n < ob.n_nodes; n++)
            ob.gx[3 * n + 2] = 0.0;
    if (opts->fix_cell)
        ob.gx[3 * ob.n_nodes] = ob.gx[3 * ob.n_nodes + 1] = ob.gx[3 * ob.n_nodes + 2] = 0.0;
    pk_grad_max(m, ob.gx, &res->max_grad_nodes, &res->max_grad_cell);
    res->max_grad = fmax(res->max_grad_nodes, res->max_grad_cell);
    res->energy = e;
    res->stop = stop;
    res->converged = (stop == PK_STOP_CONVERGED);
    res->nlopt_last = last;
    res->iterations = iterations;
    res->evaluations = ob.evals;
done:
    res->seconds = now_seconds() - t0;
    pk_evaluator_destroy(ob.ev);
    free(ob.x);
    free(ob.gx);
    free(ob.x_conv);
    free(ob.x_best);
    free(ob.x_ref);
    free(y);
    return rc;
}
