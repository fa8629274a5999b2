/* Preconditioners of the relaxation (relax.h methods plbfgs and pfire): sparse symmetric positive
 * definite approximations P of the Hessian in the model variables (node coordinates and cell
 * strains), factorised once by CHOLMOD and applied as P^-1 g. docs/relaxation.md. */
#ifndef PUCKER_PRECOND_H
#define PUCKER_PRECOND_H

#include <stddef.h>

#include "pucker/error.h"
#include "pucker/model.h"
#include "pucker/relax.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum {
    /* The flat sheet at the reference cell, block diagonal: x and y each the spring graph
     * Laplacian with weight k/2 per bond, z the exact bending Hessian of the flat sheet kt*B, the
     * strains the pure lattice's elastic stiffness k sum_b a_b a_b^T; each node block + shift*k*I.
     */
    PK_PRECOND_FLAT = 0,
    /* The same with z also on the spring graph Laplacian (weight kt per bond): the graph
     * Laplacian preconditioner of Packwood et al. (2016) per block. */
    PK_PRECOND_LAPLACE = 1,
} pk_precond_kind;

/* How P^-1 is applied. The node blocks of both kinds commute with the host lattice's translations
 * when the mesh is the full periodic lattice of its cell (every pk_lattice cell): then a discrete
 * Fourier transform on the cell's node group diagonalises them, and a solve is four transforms of
 * N points with no factorisation; otherwise (or on request) CHOLMOD factorises them. */
typedef enum {
    PK_PRECOND_SOLVER_AUTO = 0,    /* FFT when the blocks are translation-invariant, else CHOLMOD */
    PK_PRECOND_SOLVER_CHOLMOD = 1, /* sparse Cholesky factors (supernodal LL^T) */
    PK_PRECOND_SOLVER_FFT = 2,     /* FFT, or PK_EINVAL when the blocks are not invariant */
} pk_precond_solver;

typedef struct {
    pk_precond_kind kind; /* default PK_PRECOND_FLAT */
    double shift;         /* diagonal shift of the node blocks, relative to k: it makes the blocks
                             definite (their null space is the translations) and bounds the
                             longest-wave steps; default 1e-3 */
    pk_precond_solver solver; /* default PK_PRECOND_SOLVER_AUTO */
} pk_precond_opts;

pk_precond_opts pk_precond_opts_default(void);
/* PK_OK or PK_EINVAL naming the bad field. */
int pk_precond_opts_check(const pk_precond_opts *o, pk_err *err);
/* "flat", "laplace" */
int pk_precond_kind_parse(const char *name, pk_precond_kind *kind, pk_err *err);
const char *pk_precond_kind_name(pk_precond_kind kind);

typedef struct pk_precond pk_precond; /* opaque: matrices, CHOLMOD factors, workspace */

/* Build and factorise the preconditioner of model m (borrowed: it must outlive P). NULL with err
 * set: PK_EINVAL (bad options, NULL m), PK_ENOMEM, PK_ENUMERIC (a block not positive definite),
 * PK_ELIB (CHOLMOD). */
pk_precond *pk_precond_create(const pk_model *m, const pk_precond_opts *o, pk_err *err);
void pk_precond_destroy(pk_precond *p);

/* out = P^-1 in over pk_model_n_dof variables (in and out do not overlap). Allocates nothing
 * after the first call. PK_OK, PK_ENOMEM, PK_ELIB. One thread at a time per object. */
int pk_precond_solve(pk_precond *p, const double *in, double *out, pk_err *err);
/* out = P in (the matrix itself, for checks; with the FFT solver the convolution the transforms
 * diagonalise, through a workspace it allocates: out is NAN if that fails). */
void pk_precond_mult(const pk_precond *p, const double *in, double *out);
/* Numeric factorisations done so far, and the stored entries of the factors together (0 and 0
 * with the FFT solver). */
long pk_precond_factorizations(const pk_precond *p);
size_t pk_precond_factor_nnz(const pk_precond *p);
/* The solver P uses: PK_PRECOND_SOLVER_FFT or PK_PRECOND_SOLVER_CHOLMOD (never AUTO). */
pk_precond_solver pk_precond_solver_used(const pk_precond *p);
/* "auto", "cholmod", "fft" */
int pk_precond_solver_parse(const char *name, pk_precond_solver *solver, pk_err *err);
const char *pk_precond_solver_name(pk_precond_solver solver);

/* A relaxer (relax.h) of options ro whose preconditioned methods get a preconditioner of options
 * po (NULL: defaults), built here and owned by the relaxer; for fire and lbfgs the plain relaxer
 * (po unused). NULL with err set as pk_relaxer_create and pk_precond_create. */
pk_relaxer *pk_precond_relaxer_create(const pk_model *m, const pk_relax_opts *ro,
                                      const pk_precond_opts *po, pk_err *err);
/* One relaxation with pk_precond_relaxer_create: as pk_relax. */
int pk_relax_precond(const pk_model *m, double *x, const pk_relax_opts *ro,
                     const pk_precond_opts *po, pk_relax_result *res, pk_err *err);

#ifdef __cplusplus
}
#endif
#endif
