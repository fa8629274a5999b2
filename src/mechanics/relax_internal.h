/* The relaxer object (relax.c), library-private: shared by FIRE and L-BFGS (relax.c) and the
 * preconditioned methods plbfgs and pfire (relax_precond.c). */
#ifndef PUCKER_RELAX_INTERNAL_H
#define PUCKER_RELAX_INTERNAL_H

#include <nlopt.h>

#include "mechanics/fire_internal.h"
#include "pucker/relax.h"

struct pk_relaxer {
    const pk_model *model;
    pk_relax_opts opts_copy;
    const pk_relax_opts *opts; /* &opts_copy */
    pk_evaluator *ev;
    size_t n_dof, n_nodes;
    double cell_scale; /* y_cell = e * cell_scale */
    double *x, *gx;    /* workspace in model variables */
    long evals;
    int converged, nonfinite;
    /* FIRE */
    double *v, *g, *checkpoint;
    fire_sums *part; /* per row */
    double *v_max;   /* per row */
    long n_rows;
    /* L-BFGS */
    nlopt_opt opt;
    double *x_conv;   /* first state found with max|gx| < tol */
    double *x_best;   /* lowest-energy state seen (L-BFGS fallback) */
    double e_best;    /* its energy, relative to x_ref */
    double *x_ref;    /* start of the current NLopt run (pk_energy_delta) */
    double *y, *z;    /* internal variables, and NLopt's: z = y * z_scale */
    double z_scale;   /* a power of two (see run_lbfgs) */
    double *ls_start; /* iteration count: start of the current line search (y) */
    double *ls_dir;   /* its first trial minus its start */
    double *ls_last;  /* the last point evaluated */
    double f_start, f_last;
    int ls_state;   /* 0: no point yet in this run, 1: start only, 2: start and direction */
    long run_evals; /* evaluations of the current NLopt run */
    long accepted;  /* points NLopt accepted so far: the L-BFGS iterations */
    /* preconditioned methods (relax_precond.c) */
    pk_precond_ops pc;
    int has_pc;
    int m_store;                      /* plbfgs: stored pairs */
    double *pS, *pY;                  /* plbfgs: m_store pairs s, y (n_dof each) */
    double *prho, *palf;              /* plbfgs: 1/(y.s) and the two-loop coefficients */
    double *pd, *pg, *pxt, *pgt, *pq; /* direction, gradient, trial state and gradient, work */
};

/* The preconditioned methods (relax_precond.c): buffers (PK_OK or PK_ENOMEM), and one run on x in
 * place. *rc receives PK_OK or the preconditioner's error code (err set). */
int relax_precond_alloc(pk_relaxer *r);
void relax_precond_free(pk_relaxer *r);
pk_stop relax_run_plbfgs(pk_relaxer *r, double *x, long *iterations, int *rc, pk_err *err);
/* Line-search constants: sufficient decrease c1 and curvature c2 (the usual quasi-Newton values,
 * Nocedal & Wright Sec. 3.1), the relative energy change below which the approximate Wolfe test
 * is used (a sum of 1e4-1e6 energy terms of O(1) is exact to ~1e-13 relative; 1e-10 leaves a
 * margin of 1000), and the evaluations one search may take. */
#define LS_C1 1e-4
#define LS_C2 0.9
#define LS_EPS_F 1e-10
#define LS_MAX_EVALS 30

enum { LS_OK, LS_CONVERGED, LS_MAXEVAL, LS_NONFINITE, LS_FAIL };

/* plbfgs's line search along d from x (energy e0, masked gradient slope d0 = g.d < 0), first
 * trial alpha0: weak Wolfe, e(a) - e0 <= c1 a d0 and g(a).d >= c2 d0, where the sufficient
 * decrease may instead be the approximate Wolfe condition of Hager and Zhang,
 * e(a) - e0 <= LS_EPS_F |e0| and g(a).d <= (1 - 2 c1) |d0| (the trapezoidal estimate of the
 * decrease, free of the energy's round-off). LS_OK or LS_CONVERGED (max |g| < grad_tol there):
 * xt, gt, *et, *alpha hold the point; LS_MAXEVAL, LS_FAIL. */
int relax_line_search(pk_relaxer *r, const double *x, double e0, const double *d, double d0,
                      double alpha0, double *xt, double *gt, double *et, double *alpha);
pk_stop relax_run_pfire(pk_relaxer *r, double *x, long *iterations, int *rc, pk_err *err);

#endif
