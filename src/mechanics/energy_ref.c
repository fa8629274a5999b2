/* The reference kernel of the energy, paper Eq. (discen): a direct walk over a list of bonds,
 * faces and hinges (energy_internal.h), any lattice and cell. Each face normal is formed once,
 * dE/dn accumulated per face and scattered once per face; the virial comes from the node gradients
 * and per-image sums of the edge forces that cross the cell boundary. It serves the periodic
 * model (pk_energy_eval where the row kernel does not apply, and as its check) and the free sheet,
 * whose hinge list leaves out the boundary edges. */
#include "mechanics/energy_internal.h"

#include <math.h>
#include <string.h>

/* -- shared pieces -- */

void pk_energy_make_deformation(const pk_mesh *mesh, const double *x, size_t nn, pk_deformation *d)
{
    double exx = x[3 * nn], eyy = x[3 * nn + 1], exy = x[3 * nn + 2];
    d->F[0][0] = 1.0 + exx;
    d->F[0][1] = exy;
    d->F[1][0] = exy;
    d->F[1][1] = 1.0 + eyy;
    for (size_t s = 0; s < mesh->n_shifts; s++) {
        const double *v = mesh->shift_xy[s];
        d->shift[s][0] = d->F[0][0] * v[0] + d->F[0][1] * v[1];
        d->shift[s][1] = d->F[1][0] * v[0] + d->F[1][1] * v[1];
        d->shift[s][2] = 0.0;
        d->v[s][0] = v[0];
        d->v[s][1] = v[1];
    }
    d->x = NULL;
}

void pk_energy_positions(const double *restrict x, size_t nn, const pk_deformation *d,
                         double *restrict pos)
{
    double f00 = d->F[0][0], f01 = d->F[0][1], f10 = d->F[1][0], f11 = d->F[1][1];
    for (size_t n = 0; n < nn; n++) {
        double sx = x[3 * n], sy = x[3 * n + 1];
        pos[3 * n] = f00 * sx + f01 * sy;
        pos[3 * n + 1] = f10 * sx + f11 * sy;
        pos[3 * n + 2] = x[3 * n + 2];
    }
}

#define ALWAYS_INLINE inline __attribute__((always_inline))

static ALWAYS_INLINE void face_normals_body(const pk_energy_topology *t, const pk_deformation *d,
                                            const double *restrict pos, double *restrict normal,
                                            double *restrict inv_c, const int xmode)
{
    for (size_t f = 0; f < t->n_faces; f++) {
        const pk_face *fc = &t->faces[f];
        double e1[3], e2[3];
        pk_kernel_edge(d, pos, fc->a, fc->b, fc->shift_b, e1, xmode);
        pk_kernel_edge(d, pos, fc->a, fc->c, fc->shift_c, e2, xmode);
        double cx = e1[1] * e2[2] - e1[2] * e2[1];
        double cy = e1[2] * e2[0] - e1[0] * e2[2];
        double cz = e1[0] * e2[1] - e1[1] * e2[0];
        double ic = 1.0 / sqrt(cx * cx + cy * cy + cz * cz);
        inv_c[f] = ic;
        normal[3 * f] = cx * ic;
        normal[3 * f + 1] = cy * ic;
        normal[3 * f + 2] = cz * ic;
    }
}

void pk_energy_face_normals(const pk_energy_topology *t, const pk_deformation *d,
                            const double *restrict pos, double *restrict normal,
                            double *restrict inv_c)
{
    if (d->x)
        face_normals_body(t, d, pos, normal, inv_c, 1);
    else
        face_normals_body(t, d, pos, normal, inv_c, 0);
}

/* The strain gradient from the Cartesian virial V = sum over edges of (dE/de) e^T: every edge e is
 * F times its scaled edge (s_j - s_i + image), so dE/dF = V F^-T, and with the symmetric strain
 * dE/de_xx = W_xx, dE/de_yy = W_yy, dE/de_xy = W_xy + W_yx. Each term of V is an edge force times
 * an edge (~|f| a0); the node form sum_i (dE/dr_i) s_i^T plus image terms, used before, has terms
 * ~|f| L (L the cell size) that cancel to the small stress of a nearly tension-free cell, and was
 * off by up to 4e-12 against an exact derivative at (4,4) zigzags on R = 16 (issue 17). */
void pk_energy_strain_gradient(const double F[2][2], const double V[2][2], double g[3])
{
    double det = F[0][0] * F[1][1] - F[0][1] * F[1][0];
    double inv[2][2] = {{F[1][1] / det, -F[0][1] / det}, {-F[1][0] / det, F[0][0] / det}};
    double W[2][2];
    for (int a = 0; a < 2; a++)
        for (int b = 0; b < 2; b++)
            W[a][b] = V[a][0] * inv[b][0] + V[a][1] * inv[b][1]; /* (V F^-T)_ab */
    g[0] = W[0][0];
    g[1] = W[1][1];
    g[2] = W[0][1] + W[1][0];
}

/* -- evaluation -- */

/* Stretching of every bond, then bending: the normals, the hinges, then back to the corners. */
static ALWAYS_INLINE double kernel_body(const pk_energy_topology *t, pk_energy_ws *ws,
                                        const double *restrict pos, const pk_deformation *dp,
                                        int want_grad, double *restrict gp, double V[2][2],
                                        pk_energy_parts *parts, const int xmode)
{
    size_t nn = t->n_nodes, nf = t->n_faces, nb = t->n_bonds, nh = t->n_hinges;
    double k = t->k, kt = t->kt;
    double *restrict normal = ws->normal, *restrict gn = ws->gnorm;
    const double *restrict rest = t->rest;
    const pk_deformation d_copy = *dp; /* a local copy: the stores to gp cannot alias it */
    const pk_deformation *d = &d_copy;
    if (want_grad) {
        memset(gp, 0, 3 * nn * sizeof *gp);
        V[0][0] = V[0][1] = V[1][0] = V[1][1] = 0.0;
    }

    /* -- stretching -- */
    double e_stretch = 0.0;
    for (size_t b = 0; b < nb; b++) {
        const pk_bond *bd = &t->bonds[b];
        double e[3];
        pk_kernel_edge(d, pos, bd->i, bd->j, bd->shift, e, xmode);
        double len = sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
        double dl = len - rest[b];
        e_stretch += dl * dl;
        if (want_grad) {
            double s = k * dl / len;
            double g0 = s * e[0], g1 = s * e[1], g2 = s * e[2];
            gp[3 * bd->j] += g0;
            gp[3 * bd->j + 1] += g1;
            gp[3 * bd->j + 2] += g2;
            gp[3 * bd->i] -= g0;
            gp[3 * bd->i + 1] -= g1;
            gp[3 * bd->i + 2] -= g2;
            V[0][0] += g0 * e[0];
            V[0][1] += g0 * e[1];
            V[1][0] += g1 * e[0];
            V[1][1] += g1 * e[1];
        }
    }
    e_stretch *= 0.5 * k;

    /* -- bending: normals, hinges, then back to the corners -- */
    double e_bend = 0.0;
    if (kt != 0.0) {
        face_normals_body(t, d, pos, normal, ws->inv_c, xmode);
        if (want_grad)
            memset(gn, 0, 3 * nf * sizeof *gn);
        const size_t *hf = t->hinge_faces;
        for (size_t h = 0; h < nh; h++) {
            size_t fa = hf[2 * h], fb = hf[2 * h + 1];
            double dx = normal[3 * fa] - normal[3 * fb];
            double dy = normal[3 * fa + 1] - normal[3 * fb + 1];
            double dz = normal[3 * fa + 2] - normal[3 * fb + 2];
            e_bend += dx * dx + dy * dy + dz * dz;
            if (want_grad) {
                gn[3 * fa] += dx;
                gn[3 * fa + 1] += dy;
                gn[3 * fa + 2] += dz;
                gn[3 * fb] -= dx;
                gn[3 * fb + 1] -= dy;
                gn[3 * fb + 2] -= dz;
            }
        }
        e_bend *= 0.5 * kt;
        if (want_grad) {
            for (size_t f = 0; f < nf; f++) {
                const pk_face *fc = &t->faces[f];
                const double *n = &normal[3 * f];
                double g[3] = {kt * gn[3 * f], kt * gn[3 * f + 1], kt * gn[3 * f + 2]};
                /* dE/dc = (I - n n^T) dE/dn / |c| */
                double ng = n[0] * g[0] + n[1] * g[1] + n[2] * g[2];
                double ic = ws->inv_c[f];
                double gc0 = (g[0] - ng * n[0]) * ic;
                double gc1 = (g[1] - ng * n[1]) * ic;
                double gc2 = (g[2] - ng * n[2]) * ic;
                double e1[3], e2[3];
                pk_kernel_edge(d, pos, fc->a, fc->b, fc->shift_b, e1, xmode);
                pk_kernel_edge(d, pos, fc->a, fc->c, fc->shift_c, e2, xmode);
                /* c = e1 x e2: dE/de1 = e2 x gc, dE/de2 = gc x e1 */
                double g1x = e2[1] * gc2 - e2[2] * gc1;
                double g1y = e2[2] * gc0 - e2[0] * gc2;
                double g1z = e2[0] * gc1 - e2[1] * gc0;
                double g2x = gc1 * e1[2] - gc2 * e1[1];
                double g2y = gc2 * e1[0] - gc0 * e1[2];
                double g2z = gc0 * e1[1] - gc1 * e1[0];
                gp[3 * fc->b] += g1x;
                gp[3 * fc->b + 1] += g1y;
                gp[3 * fc->b + 2] += g1z;
                gp[3 * fc->c] += g2x;
                gp[3 * fc->c + 1] += g2y;
                gp[3 * fc->c + 2] += g2z;
                gp[3 * fc->a] -= g1x + g2x;
                gp[3 * fc->a + 1] -= g1y + g2y;
                gp[3 * fc->a + 2] -= g1z + g2z;
                V[0][0] += g1x * e1[0] + g2x * e2[0];
                V[0][1] += g1x * e1[1] + g2x * e2[1];
                V[1][0] += g1y * e1[0] + g2y * e2[0];
                V[1][1] += g1y * e1[1] + g2y * e2[1];
            }
        }
    }

    if (parts) {
        parts->stretch = e_stretch;
        parts->bend = e_bend;
        parts->total = e_stretch + e_bend;
    }
    return e_stretch + e_bend;
}

double pk_energy_kernel(const pk_energy_topology *t, pk_energy_ws *ws, const double *restrict pos,
                        const pk_deformation *dp, int want_grad, double *restrict gp,
                        double V[2][2], pk_energy_parts *parts)
{
    if (dp->x)
        return kernel_body(t, ws, pos, dp, want_grad, gp, V, parts, 1);
    return kernel_body(t, ws, pos, dp, want_grad, gp, V, parts, 0);
}

double pk_energy_eval_reference(pk_evaluator *ev, const double *x, double *grad,
                                pk_energy_parts *parts)
{
    const pk_mesh *mesh = ev->model->mesh;
    size_t nn = ev->n_nodes;
    pk_deformation d;
    pk_energy_make_deformation(mesh, x, nn, &d);
    d.x = x;        /* edges from the scaled coordinates (pk_kernel_edge) */
    double V[2][2]; /* Cartesian virial sum_edges (dE/de) e^T */
    double *gp = ev->gpos;
    double e = pk_energy_kernel(&ev->topo, &ev->ws, NULL, &d, grad != NULL, gp, V, parts);
    /* -- chain rule to the scaled coordinates and the cell strain -- */
    if (grad) {
        const double *F0 = d.F[0], *F1 = d.F[1];
        for (size_t n = 0; n < nn; n++) {
            double gx = gp[3 * n], gy = gp[3 * n + 1];
            grad[3 * n] = F0[0] * gx + F1[0] * gy; /* F^T g */
            grad[3 * n + 1] = F0[1] * gx + F1[1] * gy;
            grad[3 * n + 2] = gp[3 * n + 2];
        }
        pk_energy_strain_gradient(d.F, V, grad + 3 * nn);
    }
    return e;
}

double pk_energy_eval_cartesian(pk_evaluator *ev, const double *r, const double G[4],
                                double *grad_r, pk_energy_parts *parts)
{
    const pk_mesh *mesh = ev->model->mesh;
    pk_deformation d;
    d.F[0][0] = G[0], d.F[0][1] = G[1], d.F[1][0] = G[2], d.F[1][1] = G[3];
    for (size_t s = 0; s < mesh->n_shifts; s++) {
        const double *v = mesh->shift_xy[s];
        d.shift[s][0] = G[0] * v[0] + G[1] * v[1];
        d.shift[s][1] = G[2] * v[0] + G[3] * v[1];
        d.shift[s][2] = 0.0;
    }
    d.x = NULL;
    double V[2][2];
    double *gp = grad_r ? grad_r : ev->gpos;
    return pk_energy_kernel(&ev->topo, &ev->ws, r, &d, grad_r != NULL, gp, V, parts);
}
