/* Relaxers: FIRE 2.0 and NLopt L-BFGS on the energy of energy.h, nodes and cell together, in a
 * pk_relaxer that owns the evaluator, the buffers and the NLopt object and runs many times.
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

#include "mechanics/energy_internal.h"
#include "mechanics/fire_internal.h"
#include "mechanics/relax_internal.h"
#include "util/util_internal.h"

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
    if (name && strcmp(name, "plbfgs") == 0) {
        *method = PK_METHOD_PLBFGS;
        return PK_OK;
    }
    if (name && strcmp(name, "pfire") == 0) {
        *method = PK_METHOD_PFIRE;
        return PK_OK;
    }
    return pk_err_set(err, PK_EINVAL, "unknown method '%s' (expected fire, lbfgs, plbfgs or pfire)",
                      name ? name : "(null)");
}

const char *pk_method_name(pk_method method)
{
    switch (method) {
    case PK_METHOD_LBFGS:
        return "lbfgs";
    case PK_METHOD_PLBFGS:
        return "plbfgs";
    case PK_METHOD_PFIRE:
        return "pfire";
    default:
        return "fire";
    }
}

static const char *const stop_names[PK_STOP_N_REASONS] = {
    [PK_STOP_CONVERGED] = "converged",
    [PK_STOP_MAXEVAL] = "max-evaluations",
    [PK_STOP_STALLED] = "stalled",
    [PK_STOP_NONFINITE] = "non-finite",
    [PK_STOP_ROUNDOFF] = "roundoff-limited",
    [PK_STOP_LINESEARCH] = "line-search-failed",
    [PK_STOP_XTOL] = "xtol-reached",
    [PK_STOP_FTOL] = "ftol-reached",
    [PK_STOP_LIB_GRADIENT] = "library-gradient-test",
    [PK_STOP_STOPVAL] = "stopval-reached",
    [PK_STOP_MAXTIME] = "max-time",
    [PK_STOP_FORCED] = "forced",
    [PK_STOP_INVALID_ARGS] = "invalid-arguments",
    [PK_STOP_OUT_OF_MEMORY] = "out-of-memory",
};

const char *pk_stop_name(pk_stop stop)
{
    if ((int)stop < 0 || (int)stop >= PK_STOP_N_REASONS || !stop_names[stop])
        return "unknown";
    return stop_names[stop];
}

/* Each nlopt_result as its own stop reason (relax.h). */
static pk_stop stop_of_nlopt(nlopt_result r)
{
    switch (r) {
    case NLOPT_FAILURE:
        return PK_STOP_LINESEARCH;
    case NLOPT_INVALID_ARGS:
        return PK_STOP_INVALID_ARGS;
    case NLOPT_OUT_OF_MEMORY:
        return PK_STOP_OUT_OF_MEMORY;
    case NLOPT_ROUNDOFF_LIMITED:
        return PK_STOP_ROUNDOFF;
    case NLOPT_FORCED_STOP:
        return PK_STOP_FORCED;
    case NLOPT_SUCCESS:
        return PK_STOP_LIB_GRADIENT;
    case NLOPT_STOPVAL_REACHED:
        return PK_STOP_STOPVAL;
    case NLOPT_FTOL_REACHED:
        return PK_STOP_FTOL;
    case NLOPT_XTOL_REACHED:
        return PK_STOP_XTOL;
    case NLOPT_MAXEVAL_REACHED:
        return PK_STOP_MAXEVAL;
    case NLOPT_MAXTIME_REACHED:
        return PK_STOP_MAXTIME;
    default:
        return PK_STOP_LINESEARCH; /* a code newer than this NLopt: a failure of the run */
    }
}

pk_relax_opts pk_relax_opts_default(void)
{
    pk_relax_opts o;
    memset(&o, 0, sizeof o);
    o.method = PK_METHOD_FIRE;
    o.grad_tol = 1e-9;
    o.max_evals = 1000000;
    o.threads = 1;
    FIRE_OPTS_SET_DEFAULTS(o);
    o.lbfgs_storage = 20;
    o.lbfgs_restarts = 50;
    o.plbfgs_storage = 5;
    o.plbfgs_max_step = 1.0;
    o.pfire_dt = 0.0; /* auto: 0.1 */
    return o;
}

int pk_relax_opts_check(const pk_relax_opts *o, pk_err *err)
{
    if (o->method != PK_METHOD_FIRE && o->method != PK_METHOD_LBFGS &&
        o->method != PK_METHOD_PLBFGS && o->method != PK_METHOD_PFIRE)
        return pk_err_set(err, PK_EINVAL, "unknown relaxation method %d", (int)o->method);
    if (!(o->grad_tol > 0.0) || !isfinite(o->grad_tol))
        return pk_err_set(err, PK_EINVAL, "gradient tolerance must be finite and > 0 (got %g)",
                          o->grad_tol);
    if (o->max_evals <= 0)
        return pk_err_set(err, PK_EINVAL, "evaluation budget must be > 0 (got %ld)", o->max_evals);
    if (!FIRE_OPTS_VALID(o))
        return pk_err_set(err, PK_EINVAL, "invalid FIRE parameters");
    if (o->threads < 1 || o->threads > 64)
        return pk_err_set(err, PK_EINVAL, "threads per evaluation must be 1..64 (got %d)",
                          o->threads);
    if (o->lbfgs_storage < 1 || o->lbfgs_restarts < 0)
        return pk_err_set(err, PK_EINVAL, "invalid L-BFGS parameters");
    /* the preconditioned methods' parameters are checked only for them, so that options filled
     * in before these fields existed keep working with fire and lbfgs */
    if (o->method != PK_METHOD_PLBFGS && o->method != PK_METHOD_PFIRE)
        return PK_OK;
    if (o->plbfgs_storage < 1 || o->plbfgs_storage > 1000)
        return pk_err_set(err, PK_EINVAL, "plbfgs_storage must be 1..1000 (got %d)",
                          o->plbfgs_storage);
    if (!(o->plbfgs_max_step > 0.0) || !isfinite(o->plbfgs_max_step))
        return pk_err_set(err, PK_EINVAL, "plbfgs_max_step must be finite and > 0 (got %g)",
                          o->plbfgs_max_step);
    if (!(o->pfire_dt >= 0.0) || !isfinite(o->pfire_dt))
        return pk_err_set(err, PK_EINVAL, "pfire_dt must be finite and >= 0 (got %g)", o->pfire_dt);
    return PK_OK;
}

/* -- the relaxer: the objective in internal variables, and everything a run needs -- */

/* struct pk_relaxer: relax_internal.h (shared with the preconditioned methods, relax_precond.c) */

static void y_to_x(const pk_relaxer *ob, const double *y, double *x)
{
    size_t nn3 = 3 * ob->n_nodes;
    memcpy(x, y, nn3 * sizeof *x);
    for (int c = 0; c < 3; c++)
        x[nn3 + c] = ob->opts->fix_cell ? ob->x[nn3 + c] : y[nn3 + c] / ob->cell_scale;
    if (ob->opts->flat)
        for (size_t n = 0; n < ob->n_nodes; n++)
            x[3 * n + 2] = 0.0;
}

static void x_to_y(const pk_relaxer *ob, const double *x, double *y)
{
    size_t nn3 = 3 * ob->n_nodes;
    memcpy(y, x, nn3 * sizeof *y);
    for (int c = 0; c < 3; c++)
        y[nn3 + c] = x[nn3 + c] * ob->cell_scale;
}

/* Evaluate at y; gy receives the gradient in internal variables (masked as the options say).
 * Returns the energy relative to x_ref (pk_energy_delta); records convergence and the best
 * point. A non-finite value sets nonfinite and *max_g = inf. */
static double eval_y(pk_relaxer *ob, const double *y, double *gy, double *max_g)
{
    size_t nn3 = 3 * ob->n_nodes;
    double *x = ob->x;
    y_to_x(ob, y, x);
    /* the gradient goes straight into gy (dE/dx for now; the cell entries are scaled below) */
    double e = pk_energy_eval(ob->ev, x, gy, NULL);
    if (isfinite(e))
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
static double fire_eval(pk_relaxer *ob, fire_rows *fr, long n_rows, const double *x, double *g,
                        double *v, fire_sums *s)
{
    size_t nn3 = 3 * ob->n_nodes;
    double e = pk_energy_eval(ob->ev, x, g, NULL);
    ob->evals++;
    if (ob->opts->fix_cell)
        g[nn3] = g[nn3 + 1] = g[nn3 + 2] = 0.0;
    fr->g = g;
    fr->v = v;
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
static void fire_shift(pk_relaxer *ob, double *x, const double *v, double h)
{
    size_t nn3 = 3 * ob->n_nodes;
    fire_axpy(x, v, h, nn3);
    for (int c = 0; c < 3; c++)
        x[nn3 + c] += h * v[nn3 + c] / ob->cell_scale;
}

/* A copy of the state every this many steps: what a run that meets a non-finite value returns
 * (a copy per step would cost a pass over the state). */
enum { FIRE_CHECKPOINT_STEPS = 64 };

static pk_stop run_fire(pk_relaxer *ob, double *x, long *iterations)
{
    const pk_relax_opts *o = ob->opts;
    size_t n = ob->n_dof, nn3 = 3 * ob->n_nodes;
    double *v = ob->v, *g = ob->g, *checkpoint = ob->checkpoint;
    long n_rows = ob->n_rows;
    fire_rows fr = {x, v, g, nn3 / (size_t)n_rows, 0, 0, 0, ob->part, ob->v_max, o->flat};
    memset(v, 0, n * sizeof *v);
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
    return stop;
}

/* -- L-BFGS through NLopt --
 * NLopt's L-BFGS (Luksan's PLIS) stops by itself once max|grad| < 1e-8, a fixed absolute test, and
 * its first step of every run is the steepest-descent step -grad at unit length, so it depends on
 * the scale of the objective. NLopt works here on z = S y with the objective S^2 (E - E_ref):
 * its gradient is S dE/dy, which moves the fixed test to max|dE/dy| < 1e-8/S, and its first step
 * is the unscaled -dE/dy in y. S is the power of two at or above max(1, 1e-6/grad_tol), so that
 * the test sits at least a factor 100 below pucker's tolerance and the scaling is exact: NLopt's
 * iterates are those of the unscaled problem, except for its absolute tests. (Scaling only the
 * objective by 1e6 at grad_tol 1e-12 made the first step 1e6 times too long: ten halvings of the
 * line search were not enough, and the run ended non-finite or stalled.)
 *
 * Iterations: the line search tries points start + r*dir along one direction; the point it
 * accepts is where the next direction starts. A new direction is a trial not on the line of the
 * current one; its start is the previous trial if that one lowered the energy (accepted), else the
 * old start (a failed search that NLopt undid). Distinct accepted points are counted. */

/* Record NLopt's trial y with energy f (relative to x_ref) for the iteration count. */
static void count_iteration(pk_relaxer *ob, const double *y, double f)
{
    size_t n = ob->n_dof;
    if (ob->ls_state == 0) {
        memcpy(ob->ls_start, y, n * sizeof *y);
        ob->f_start = f;
        ob->ls_state = 1;
    } else if (ob->ls_state == 1) {
        for (size_t i = 0; i < n; i++)
            ob->ls_dir[i] = y[i] - ob->ls_start[i];
        ob->ls_state = 2;
    } else {
        /* on the line: |u - c dir| within 1e-3 |u| (directions of successive iterations are
         * never that close) plus the rounding of start + r*dir, a few ulp of the coordinates */
        double uu = 0.0, ud = 0.0, dd = 0.0, ymax = 0.0;
        for (size_t i = 0; i < n; i++) {
            double u = y[i] - ob->ls_start[i];
            uu += u * u;
            ud += u * ob->ls_dir[i];
            dd += ob->ls_dir[i] * ob->ls_dir[i];
            ymax = fmax(ymax, fabs(y[i]));
        }
        double res2 = dd > 0.0 ? uu - ud * ud / dd : uu;
        double tol_abs = 8.0 * DBL_EPSILON * ymax * sqrt((double)n);
        if (!(res2 <= 1e-6 * uu + tol_abs * tol_abs)) {
            if (ob->f_last < ob->f_start) {
                memcpy(ob->ls_start, ob->ls_last, n * sizeof *y);
                ob->f_start = ob->f_last;
                ob->accepted++;
            }
            for (size_t i = 0; i < n; i++)
                ob->ls_dir[i] = y[i] - ob->ls_start[i];
        }
    }
    memcpy(ob->ls_last, y, n * sizeof *y);
    ob->f_last = f;
}

/* NLopt's LBFGS always passes a gradient. Once pucker's criterion is met (or the budget is spent,
 * or the starting value is not finite) the run is stopped from here; NLopt may call once more after
 * a forced stop, which is harmless. A non-finite value at a trial point is returned as +inf, so
 * that the line search shortens the step. */
static double nlopt_objective(unsigned n, const double *z, double *grad, void *data)
{
    (void)n;
    pk_relaxer *ob = data;
    double S = ob->z_scale, *y = ob->y;
    for (size_t i = 0; i < ob->n_dof; i++)
        y[i] = z[i] / S; /* exact: S is a power of two */
    double gmax;
    double e = eval_y(ob, y, grad ? grad : ob->gx, &gmax);
    ob->run_evals++;
    if (grad)
        for (size_t i = 0; i < ob->n_dof; i++)
            grad[i] *= S;
    if (ob->nonfinite && ob->run_evals > 1)
        ob->nonfinite = 0; /* a trial point, not the state: the line search steps back */
    int finite = isfinite(e) && isfinite(gmax);
    if (finite)
        count_iteration(ob, y, e);
    if (ob->nonfinite || ob->converged || ob->evals >= ob->opts->max_evals)
        nlopt_force_stop(ob->opt);
    return finite ? e * (S * S) : HUGE_VAL;
}

static pk_stop run_lbfgs(pk_relaxer *ob, long *iterations, int *rc, pk_err *err)
{
    const pk_relax_opts *o = ob->opts;
    double *y = ob->y, *z = ob->z;
    *rc = PK_OK;
    nlopt_opt opt = ob->opt;
    pk_stop stop = PK_STOP_STALLED, last = PK_STOP_STALLED;
    int stalls = 0;
    ob->accepted = 0;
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
        ob->run_evals = 0;
        ob->ls_state = 0;
        for (size_t i = 0; i < ob->n_dof; i++)
            z[i] = y[i] * ob->z_scale;
        nlopt_set_maxeval(opt, (int)(budget > 2000000000L ? 2000000000L : budget));
        double fmin_val;
        nlopt_result r = nlopt_optimize(opt, z, &fmin_val);
        last = stop_of_nlopt(r);
        if (r == NLOPT_OUT_OF_MEMORY) {
            *rc = pk_err_set(err, PK_ENOMEM, "NLopt ran out of memory");
            stop = last;
            break;
        }
        if (r == NLOPT_INVALID_ARGS) {
            *rc = pk_err_set(err, PK_ELIB, "NLopt rejected its arguments");
            stop = last;
            break;
        }
        if (ob->nonfinite) {
            stop = PK_STOP_NONFINITE;
            break;
        }
        if (ob->converged) {
            stop = PK_STOP_CONVERGED;
            if (ob->ls_state > 0 && ob->f_last < ob->f_start)
                ob->accepted++; /* the converged point itself */
            break;
        }
        if (ob->evals >= o->max_evals || r == NLOPT_MAXEVAL_REACHED) {
            stop = PK_STOP_MAXEVAL;
            break;
        }
        /* NLopt stopped early (SUCCESS on its own test, ROUNDOFF_LIMITED, XTOL/FTOL, or FAILURE
         * from a line search breakdown): restart from the best point with a fresh L-BFGS memory,
         * and give up after three restarts in a row that gain nothing, with NLopt's reason. */
        x_to_y(ob, ob->x_best, y);
        if (!(ob->e_best < 0.0)) {
            if (++stalls >= 3) {
                stop = last;
                break;
            }
        } else {
            stalls = 0;
        }
    }
    *iterations = ob->accepted;
    return stop;
}

/* -- create, run, destroy -- */

void pk_relaxer_destroy(pk_relaxer *r)
{
    if (!r)
        return;
    pk_evaluator_destroy(r->ev);
    relax_precond_free(r);
    if (r->has_pc && r->pc.destroy)
        r->pc.destroy(r->pc.ctx);
    if (r->opt)
        nlopt_destroy(r->opt);
    double *bufs[] = {r->x,      r->gx,    r->v, r->g, r->checkpoint, r->v_max,  r->x_conv,
                      r->x_best, r->x_ref, r->y, r->z, r->ls_start,   r->ls_dir, r->ls_last};
    for (size_t i = 0; i < sizeof bufs / sizeof bufs[0]; i++)
        free(bufs[i]);
    free(r->part);
    free(r);
}

/* pk_relaxer_create, with the error code in *rc (err may be NULL) */
static pk_relaxer *relaxer_new(const pk_model *m, const pk_relax_opts *opts, int *rc, pk_err *err)
{
    *rc = PK_EINVAL;
    if (!m || !opts) {
        pk_err_set(err, PK_EINVAL, "relaxer: NULL model or options");
        return NULL;
    }
    if (pk_relax_opts_check(opts, err) != PK_OK)
        return NULL;
    pk_relaxer *r = calloc(1, sizeof *r);
    if (!r)
        goto oom;
    r->model = m;
    r->opts_copy = *opts; /* copied: the caller may free opts */
    r->opts = &r->opts_copy;
    r->n_nodes = pk_model_n_nodes(m);
    r->n_dof = pk_model_n_dof(m);
    r->cell_scale = sqrt((double)r->n_nodes);
    size_t n = r->n_dof;
    if (n > SIZE_MAX / sizeof(double))
        goto oom;
    r->ev = pk_evaluator_create(m, err);
    if (!r->ev)
        goto oom;
    r->gx = malloc(n * sizeof *r->gx);
    if (!r->gx)
        goto oom;
    if (opts->threads > 1) {
        pk_err terr;
        int trc = pk_evaluator_set_threads(r->ev, opts->threads, &terr);
        /* a thread that cannot be started leaves the evaluator on one thread: same results */
        if (trc != PK_OK && trc != PK_ELIB) {
            *rc = pk_err_set(err, trc, "%s", terr.msg);
            goto fail;
        }
    }
    if (opts->method == PK_METHOD_FIRE) {
        /* FIRE works on x in place: velocities, gradient, a checkpoint, per-row sums */
        r->n_rows = pk_evaluator_n_rows(r->ev);
        r->v = malloc(n * sizeof *r->v);
        r->g = malloc(n * sizeof *r->g);
        r->checkpoint = malloc(n * sizeof *r->checkpoint);
        r->part = malloc((size_t)r->n_rows * sizeof *r->part);
        r->v_max = malloc((size_t)r->n_rows * sizeof *r->v_max);
        if (!r->v || !r->g || !r->checkpoint || !r->part || !r->v_max)
            goto oom;
        *rc = PK_OK;
        return r;
    }
    if (opts->method == PK_METHOD_PLBFGS || opts->method == PK_METHOD_PFIRE) {
        if (relax_precond_alloc(r) != PK_OK)
            goto oom;
        *rc = PK_OK;
        return r;
    }
    /* L-BFGS works on its own variables and keeps the converged, best and reference states */
    double **lb[] = {&r->x, &r->x_conv,   &r->x_best, &r->x_ref,  &r->y,
                     &r->z, &r->ls_start, &r->ls_dir, &r->ls_last};
    for (size_t i = 0; i < sizeof lb / sizeof lb[0]; i++)
        if (!(*lb[i] = malloc(n * sizeof(double))))
            goto oom;
    /* z_scale: the power of two at or above max(1, 1e-6/grad_tol) (see run_lbfgs) */
    int ex;
    double want = fmax(1.0, 1e-6 / opts->grad_tol), mant = frexp(want, &ex);
    r->z_scale = ldexp(1.0, mant == 0.5 ? ex - 1 : ex);
    r->opt = nlopt_create(NLOPT_LD_LBFGS, (unsigned)n);
    if (!r->opt) {
        *rc = pk_err_set(err, PK_ELIB, "NLopt could not create an L-BFGS optimiser");
        goto fail;
    }
    if (nlopt_set_min_objective(r->opt, nlopt_objective, r) < 0 ||
        nlopt_set_vector_storage(r->opt, (unsigned)opts->lbfgs_storage) < 0 ||
        nlopt_set_ftol_rel(r->opt, 0.0) < 0 || nlopt_set_ftol_abs(r->opt, 0.0) < 0 ||
        nlopt_set_xtol_rel(r->opt, 0.0) < 0) {
        *rc = pk_err_set(err, PK_ELIB, "NLopt rejected the L-BFGS settings");
        goto fail;
    }
    *rc = PK_OK;
    return r;
oom:
    *rc = pk_err_set(err, PK_ENOMEM, "out of memory in relaxation (%zu variables)",
                     pk_model_n_dof(m));
fail:
    pk_relaxer_destroy(r);
    return NULL;
}

int pk_relaxer_set_precond(pk_relaxer *r, const pk_precond_ops *p, pk_err *err)
{
    if (!r || !p || !p->solve)
        return pk_err_set(err, PK_EINVAL,
                          "relaxer preconditioner: NULL relaxer, preconditioner or "
                          "solve function");
    if (r->has_pc && r->pc.destroy && r->pc.ctx != p->ctx)
        r->pc.destroy(r->pc.ctx);
    r->pc = *p;
    r->has_pc = 1;
    return PK_OK;
}

pk_relaxer *pk_relaxer_create(const pk_model *m, const pk_relax_opts *opts, pk_err *err)
{
    int rc;
    return relaxer_new(m, opts, &rc, err);
}

int pk_relaxer_run(pk_relaxer *r, double *x, pk_relax_result *res, pk_err *err)
{
    double t0 = pk_clock_seconds();
    const pk_relax_opts *opts = r->opts;
    int rc = PK_OK;
    memset(res, 0, sizeof *res);
    r->evals = 0;
    r->converged = r->nonfinite = 0;
    r->e_best = HUGE_VAL;
    if (opts->flat)
        for (size_t n = 0; n < r->n_nodes; n++)
            x[3 * n + 2] = 0.0;
    long iterations = 0;
    pk_stop stop = PK_STOP_STALLED;
    int lbfgs = opts->method == PK_METHOD_LBFGS;
    int precond = opts->method == PK_METHOD_PLBFGS || opts->method == PK_METHOD_PFIRE;
    if (precond && !r->has_pc) {
        rc = pk_err_set(err, PK_EINVAL,
                        "method %s needs a preconditioner (pk_relaxer_set_precond; "
                        "pk_precond_relaxer_create builds one)",
                        pk_method_name(opts->method));
        res->stop = PK_STOP_INVALID_ARGS;
        goto done;
    }
    if (precond) {
        stop = opts->method == PK_METHOD_PLBFGS ? relax_run_plbfgs(r, x, &iterations, &rc, err)
                                                : relax_run_pfire(r, x, &iterations, &rc, err);
        if (rc != PK_OK) {
            res->stop = stop;
            goto done;
        }
    } else if (!lbfgs) {
        stop = run_fire(r, x, &iterations);
    } else {
        memcpy(r->x, x, r->n_dof * sizeof *x); /* fix_cell reads the fixed strain from here */
        memcpy(r->x_best, x, r->n_dof * sizeof *x);
        x_to_y(r, x, r->y);
        stop = run_lbfgs(r, &iterations, &rc, err);
        if (rc != PK_OK) {
            res->stop = stop;
            goto done;
        }
    }
    /* the returned state: FIRE leaves its last (or, after a non-finite value, its last
     * checkpointed) state in x; L-BFGS returns the converged state, else the best one */
    if (lbfgs)
        memcpy(x, r->converged ? r->x_conv : r->x_best, r->n_dof * sizeof *x);
    double e = pk_energy_eval(r->ev, x, r->gx, &res->parts);
    if (opts->flat)
        for (size_t n = 0; n < r->n_nodes; n++)
            r->gx[3 * n + 2] = 0.0;
    if (opts->fix_cell)
        r->gx[3 * r->n_nodes] = r->gx[3 * r->n_nodes + 1] = r->gx[3 * r->n_nodes + 2] = 0.0;
    pk_grad_max(r->model, r->gx, &res->max_grad_nodes, &res->max_grad_cell);
    res->max_grad = fmax(res->max_grad_nodes, res->max_grad_cell);
    res->energy = e;
    res->stop = stop;
    res->converged = (stop == PK_STOP_CONVERGED);
    res->iterations = iterations;
    res->evaluations = r->evals;
done:
    res->seconds = pk_clock_seconds() - t0;
    return rc;
}

int pk_relax(const pk_model *m, double *x, const pk_relax_opts *opts, pk_relax_result *res,
             pk_err *err)
{
    double t0 = pk_clock_seconds();
    int rc;
    pk_relaxer *r = relaxer_new(m, opts, &rc, err);
    if (!r) {
        if (rc != PK_EINVAL) { /* bad options leave res untouched, as before */
            memset(res, 0, sizeof *res);
            res->seconds = pk_clock_seconds() - t0;
        }
        return rc;
    }
    rc = pk_relaxer_run(r, x, res, err);
    pk_relaxer_destroy(r);
    res->seconds = pk_clock_seconds() - t0;
    return rc;
}
