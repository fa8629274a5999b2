/* Energy and gradient of the discrete membrane, paper Eq. (discen), with tension-free periodic
 * boundaries: nodes and the affine cell deformation F are variables together. This file holds the
 * evaluator (workspace, threads, the choice of kernel), the precise energy differences of the
 * L-BFGS relaxer and the per-node split. The two kernels that compute the same sums are in their
 * own files: the reference kernel (energy_ref.c: a walk over the mesh's bond, face and hinge
 * arrays, any lattice and cell) and the row kernel (energy_rows.c: triangular host, row by row as
 * vector loops, optional threads; the default where it applies, checked against the reference). */
#include "mechanics/energy_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

long pk_evaluator_n_rows(const pk_evaluator *ev)
{
    return ev->use_rows ? ev->p : 1;
}

typedef struct {
    void (*fn)(void *ctx, long row0, long row1);
    void *ctx;
} user_task;

static void user_task_run(void *ctx, long s0, long s1, int thread)
{
    (void)thread;
    const user_task *u = ctx;
    u->fn(u->ctx, s0, s1);
}

void pk_evaluator_parallel_rows(pk_evaluator *ev, void (*fn)(void *ctx, long row0, long row1),
                                void *ctx)
{
    if (!ev->pool || ev->n_used == 1) {
        fn(ctx, 0, pk_evaluator_n_rows(ev));
        return;
    }
    user_task u = {fn, ctx};
    pk_pool_run(ev->pool, user_task_run, &u);
}

int pk_evaluator_set_threads(pk_evaluator *ev, int n_threads, pk_err *err)
{
    if (n_threads < 1 || n_threads > ROW_MAX_THREADS)
        return pk_err_set(err, PK_EINVAL, "thread count must be 1..%d (got %d)", ROW_MAX_THREADS,
                          n_threads);
    ev->n_threads = n_threads;
    if (!ev->use_rows)
        return PK_OK; /* the reference kernel runs on the calling thread */
    pk_pool_destroy(ev->pool);
    ev->pool = NULL;
    int n_used = n_threads < ev->p ? n_threads : (int)ev->p;
    ev->n_used = 1;
    for (int t = 1; t < n_used; t++)
        if (!ev->rws[t] && !(ev->rws[t] = pk_energy_row_ws_create((size_t)ev->r)))
            return pk_err_set(err, PK_ENOMEM, "out of memory for %d evaluation threads", n_threads);
    if (n_used == 1)
        return PK_OK;
    /* two to four chunks per thread, of at least 12 strips where the cell allows: each chunk
     * costs about 1.4 extra strips (its carry and the normals below it), so more chunks add work,
     * fewer leave a descheduled thread's share for the others to wait for */
    long nc = ev->p / 12;
    nc = nc < 2 * (long)n_used ? 2 * (long)n_used : nc > 4 * (long)n_used ? 4 * (long)n_used : nc;
    nc = nc < ev->p ? nc : ev->p;
    int failed = 0;
    int rc = pk_pool_create(n_used, ev->p, nc, &ev->pool, &failed);
    if (rc == PK_ELIB)
        return pk_err_set(err, PK_ELIB, "could not start evaluation thread %d of %d", failed + 1,
                          n_threads);
    if (rc != PK_OK)
        return pk_err_set(err, PK_ENOMEM, "out of memory for %d evaluation threads", n_threads);
    ev->n_used = n_used;
    return PK_OK;
}

int pk_evaluator_threads(const pk_evaluator *ev)
{
    return ev->n_threads;
}

const char *pk_evaluator_kernel(const pk_evaluator *ev)
{
    return ev->use_rows ? "rows" : "reference";
}

/* -- evaluator -- */

pk_evaluator *pk_evaluator_create(const pk_model *m, pk_err *err)
{
    pk_evaluator *ev = calloc(1, sizeof *ev);
    if (!ev)
        goto oom;
    ev->model = m;
    ev->n_nodes = m->mesh->n_nodes;
    ev->n_faces = m->mesh->n_faces;
    ev->pos = malloc(3 * ev->n_nodes * sizeof *ev->pos);
    ev->gpos = malloc(3 * ev->n_nodes * sizeof *ev->gpos);
    ev->ws.normal = malloc(3 * ev->n_faces * sizeof *ev->ws.normal);
    ev->ws.inv_c = malloc(ev->n_faces * sizeof *ev->ws.inv_c);
    ev->ws.gnorm = malloc(3 * ev->n_faces * sizeof *ev->ws.gnorm);
    ev->dpos = malloc(3 * ev->n_nodes * sizeof *ev->dpos);
    ev->dnorm = malloc(3 * ev->n_faces * sizeof *ev->dnorm);
    if (!ev->pos || !ev->gpos || !ev->ws.normal || !ev->ws.inv_c || !ev->ws.gnorm || !ev->dpos ||
        !ev->dnorm)
        goto oom;
    ev->n_threads = 1;
    /* the mesh as the reference kernel's bond, face and hinge list: every bond is a hinge */
    const pk_mesh *mesh = m->mesh;
    ev->topo = (pk_energy_topology){
        mesh->n_nodes, mesh->n_bonds, mesh->n_faces,     mesh->n_bonds, mesh->bonds,
        m->rest,       mesh->faces,   mesh->hinge_faces, m->params.k,   m->params.kappa_tilde};
    if (pk_energy_rows_setup(ev) != PK_OK)
        goto oom;
    return ev;
oom:
    pk_err_set(err, PK_ENOMEM, "out of memory creating an energy evaluator");
    pk_evaluator_destroy(ev);
    return NULL;
}

void pk_evaluator_destroy(pk_evaluator *ev)
{
    if (!ev)
        return;
    free(ev->pos);
    free(ev->gpos);
    free(ev->ws.normal);
    free(ev->ws.inv_c);
    free(ev->ws.gnorm);
    free(ev->dpos);
    free(ev->dnorm);
    pk_pool_destroy(ev->pool);
    for (int t = 0; t < ROW_MAX_THREADS; t++)
        pk_energy_row_ws_destroy(ev->rws[t]);
    free(ev->rest_rows);
    free(ev->strip_e);
    free(ev->row_w);
    free(ev);
}

const pk_model *pk_evaluator_model(const pk_evaluator *ev)
{
    return ev->model;
}

/* -- public entry -- */

double pk_energy_eval(pk_evaluator *ev, const double *x, double *grad, pk_energy_parts *parts)
{
    if (ev->use_rows)
        return pk_energy_rows_eval(ev, x, grad, parts);
    return pk_energy_eval_reference(ev, x, grad, parts);
}

/* -- precise energy differences --
 * E(x) - E(x_ref) summed term by term from differences that are formed directly: r - r_ref =
 * F (s - s_ref) + (F - F_ref) s_ref, then for a bond |d|^2 - |d_ref|^2 = dd.(2d - dd) and for a
 * face c - c_ref = de1 x e2 + e1 x de2 - de1 x de2, n - n_ref from it, and for a hinge
 * |u|^2 - |u_ref|^2 = du.(2u - du). The round-off is relative to the size of the changes, not to
 * E itself, so a minimiser comparing energies near convergence sees real decreases of 1e-20 where
 * plain sums are noisy at 1e-13. */
static inline void sub3(const double *a, const double *b, double *o)
{
    o[0] = a[0] - b[0];
    o[1] = a[1] - b[1];
    o[2] = a[2] - b[2];
}

static inline double dot3(const double *a, const double *b)
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static inline void cross3(const double *a, const double *b, double *o)
{
    o[0] = a[1] * b[2] - a[2] * b[1];
    o[1] = a[2] * b[0] - a[0] * b[2];
    o[2] = a[0] * b[1] - a[1] * b[0];
}

double pk_energy_delta(pk_evaluator *ev, const double *x, const double *x_ref,
                       pk_energy_parts *parts)
{
    const pk_model *md = ev->model;
    const pk_mesh *mesh = md->mesh;
    size_t nn = ev->n_nodes, nf = ev->n_faces, nb = mesh->n_bonds;
    double k = md->params.k, kt = md->params.kappa_tilde;
    pk_deformation d, d0;
    pk_energy_make_deformation(mesh, x, nn, &d);
    pk_energy_make_deformation(mesh, x_ref, nn, &d0);
    double dF[2][2] = {{x[3 * nn] - x_ref[3 * nn], x[3 * nn + 2] - x_ref[3 * nn + 2]},
                       {x[3 * nn + 2] - x_ref[3 * nn + 2], x[3 * nn + 1] - x_ref[3 * nn + 1]}};
    double dshift[PK_MAX_SHIFTS][3];
    for (size_t s = 0; s < mesh->n_shifts; s++) {
        const double *v = mesh->shift_xy[s];
        dshift[s][0] = dF[0][0] * v[0] + dF[0][1] * v[1];
        dshift[s][1] = dF[1][0] * v[0] + dF[1][1] * v[1];
        dshift[s][2] = 0.0;
    }
    double *pos = ev->pos, *dpos = ev->dpos;
    pk_energy_positions(x, nn, &d, pos);
    for (size_t n = 0; n < nn; n++) {
        double ds0 = x[3 * n] - x_ref[3 * n], ds1 = x[3 * n + 1] - x_ref[3 * n + 1];
        double s0 = x_ref[3 * n], s1 = x_ref[3 * n + 1];
        dpos[3 * n] = d.F[0][0] * ds0 + d.F[0][1] * ds1 + dF[0][0] * s0 + dF[0][1] * s1;
        dpos[3 * n + 1] = d.F[1][0] * ds0 + d.F[1][1] * ds1 + dF[1][0] * s0 + dF[1][1] * s1;
        dpos[3 * n + 2] = x[3 * n + 2] - x_ref[3 * n + 2];
    }
    /* springs: dE_b = k/2 (L - L0)(L + L0 - 2a), L - L0 = dd.(2d - dd)/(L + L0) */
    double de_stretch = 0.0;
    for (size_t b = 0; b < nb; b++) {
        const pk_bond *bd = &mesh->bonds[b];
        double e[3], de[3], e0[3];
        pk_edge_vec(pos, bd->i, bd->j, d.shift[bd->shift], e);
        pk_edge_vec(dpos, bd->i, bd->j, dshift[bd->shift], de);
        sub3(e, de, e0);
        double L = sqrt(dot3(e, e)), L0 = sqrt(dot3(e0, e0));
        double w[3] = {2 * e[0] - de[0], 2 * e[1] - de[1], 2 * e[2] - de[2]};
        double dL = dot3(de, w) / (L + L0);
        de_stretch += dL * (2.0 * (L - md->rest[b]) - dL);
    }
    de_stretch *= 0.5 * k;
    /* bending */
    double de_bend = 0.0;
    if (kt != 0.0) {
        double *normal = ev->ws.normal, *dn = ev->dnorm;
        for (size_t f = 0; f < nf; f++) {
            const pk_face *fc = &mesh->faces[f];
            double e1[3], e2[3], de1[3], de2[3], c[3], t[3], dc[3], c0[3];
            pk_edge_vec(pos, fc->a, fc->b, d.shift[fc->shift_b], e1);
            pk_edge_vec(pos, fc->a, fc->c, d.shift[fc->shift_c], e2);
            pk_edge_vec(dpos, fc->a, fc->b, dshift[fc->shift_b], de1);
            pk_edge_vec(dpos, fc->a, fc->c, dshift[fc->shift_c], de2);
            cross3(e1, e2, c);
            cross3(de1, e2, dc);
            cross3(e1, de2, t);
            dc[0] += t[0], dc[1] += t[1], dc[2] += t[2];
            cross3(de1, de2, t);
            dc[0] -= t[0], dc[1] -= t[1], dc[2] -= t[2];
            sub3(c, dc, c0);
            double cl = sqrt(dot3(c, c)), cl0 = sqrt(dot3(c0, c0));
            double w[3] = {2 * c[0] - dc[0], 2 * c[1] - dc[1], 2 * c[2] - dc[2]};
            double dcl = dot3(dc, w) / (cl + cl0); /* |c| - |c0| */
            double dinv = -dcl / (cl * cl0);       /* 1/|c| - 1/|c0| */
            for (int a = 0; a < 3; a++) {
                normal[3 * f + a] = c[a] / cl;
                dn[3 * f + a] = dc[a] / cl + c0[a] * dinv;
            }
        }
        const size_t *hf = mesh->hinge_faces;
        for (size_t h = 0; h < nb; h++) {
            size_t fa = hf[2 * h], fb = hf[2 * h + 1];
            double u[3], du[3];
            sub3(&normal[3 * fa], &normal[3 * fb], u);
            sub3(&dn[3 * fa], &dn[3 * fb], du);
            double w[3] = {2 * u[0] - du[0], 2 * u[1] - du[1], 2 * u[2] - du[2]};
            de_bend += dot3(du, w);
        }
        de_bend *= 0.5 * kt;
    }
    if (parts) {
        parts->stretch = de_stretch;
        parts->bend = de_bend;
        parts->total = de_stretch + de_bend;
    }
    return de_stretch + de_bend;
}

void pk_energy_node_split(pk_evaluator *ev, const double *x, double *e_stretch, double *e_bend)
{
    const pk_model *md = ev->model;
    const pk_mesh *mesh = md->mesh;
    size_t nn = ev->n_nodes;
    pk_deformation d;
    pk_energy_make_deformation(mesh, x, nn, &d);
    pk_energy_positions(x, nn, &d, ev->pos);
    if (e_stretch) {
        memset(e_stretch, 0, nn * sizeof *e_stretch);
        for (size_t b = 0; b < mesh->n_bonds; b++) {
            const pk_bond *bd = &mesh->bonds[b];
            double e[3];
            pk_edge_vec(ev->pos, bd->i, bd->j, d.shift[bd->shift], e);
            double dl = sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]) - md->rest[b];
            double eb = 0.5 * md->params.k * dl * dl;
            e_stretch[bd->i] += 0.5 * eb;
            e_stretch[bd->j] += 0.5 * eb;
        }
    }
    if (e_bend) {
        memset(e_bend, 0, nn * sizeof *e_bend);
        pk_energy_face_normals(&ev->topo, &d, ev->pos, ev->ws.normal, ev->ws.inv_c);
        for (size_t h = 0; h < mesh->n_bonds; h++) {
            size_t f2[2] = {mesh->hinge_faces[2 * h], mesh->hinge_faces[2 * h + 1]};
            const double *na = &ev->ws.normal[3 * f2[0]], *nb = &ev->ws.normal[3 * f2[1]];
            double dx = na[0] - nb[0], dy = na[1] - nb[1], dz = na[2] - nb[2];
            double eh = 0.5 * md->params.kappa_tilde * (dx * dx + dy * dy + dz * dz);
            for (int s = 0; s < 2; s++) {
                const pk_face *fc = &mesh->faces[f2[s]];
                e_bend[fc->a] += eh / 6.0;
                e_bend[fc->b] += eh / 6.0;
                e_bend[fc->c] += eh / 6.0;
            }
        }
    }
}

void pk_grad_max(const pk_model *m, const double *grad, double *max_nodes, double *max_cell)
{
    size_t nn = m->mesh->n_nodes;
    double gn = 0.0, gc = 0.0;
    for (size_t i = 0; i < 3 * nn; i++) {
        double a = fabs(grad[i]);
        if (a > gn || isnan(a))
            gn = isnan(a) ? NAN : a;
        if (isnan(gn))
            break;
    }
    for (size_t i = 3 * nn; i < 3 * nn + 3; i++) {
        double a = fabs(grad[i]);
        if (a > gc || isnan(a))
            gc = a;
    }
    if (max_nodes)
        *max_nodes = gn;
    if (max_cell)
        *max_cell = gc;
}
