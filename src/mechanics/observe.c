/* Observables (paper Sec. II): area change, impurity heights relative to the boundary points of
 * their Wigner-Seitz cells (for the hexagonal domain: its corners), RMS height, per-impurity
 * energies. The Wigner-Seitz cells are those of the impurity positions in the undeformed sheet. */
#include "pucker/observe.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "geometry/mesh_internal.h"
#include "geometry/model_internal.h"
#include "pucker/energy.h"

#define MAX_OWNERS 8 /* impurities whose cells meet at one node (corners: 3 or 4) */
#define TIE_TOL 1e-9 /* distances equal within this (a0) are ties: lattice geometry */

struct pk_ws_cells {
    size_t n_nodes, n_imp;
    unsigned char *n_owner; /* n_nodes */
    size_t *owner;          /* n_nodes * MAX_OWNERS impurity indices */
    size_t *bnd_start;      /* n_imp + 1 */
    size_t *bnd_nodes;      /* boundary nodes, grouped by impurity */
};

void pk_ws_cells_destroy(pk_ws_cells *w)
{
    if (!w)
        return;
    free(w->n_owner);
    free(w->owner);
    free(w->bnd_start);
    free(w->bnd_nodes);
    free(w);
}

static void add_owner(pk_ws_cells *w, size_t node, size_t q)
{
    unsigned char *c = &w->n_owner[node];
    for (unsigned k = 0; k < *c; k++)
        if (w->owner[node * MAX_OWNERS + k] == q)
            return;
    if (*c < MAX_OWNERS)
        w->owner[node * MAX_OWNERS + (*c)++] = q;
}

/* Owners of every node when the impurities form a superlattice through site (0,0). */
static void owners_superlattice(const pk_model *m, pk_ws_cells *w, double *dist)
{
    const pk_mesh *mesh = m->mesh;
    const long *b = m->b;
    double B1[2] = {b[0] * mesh->a1[0] + b[1] * mesh->a2[0],
                    b[0] * mesh->a1[1] + b[1] * mesh->a2[1]};
    double B2[2] = {b[2] * mesh->a1[0] + b[3] * mesh->a2[0],
                    b[2] * mesh->a1[1] + b[3] * mesh->a2[1]};
    double det = B1[0] * B2[1] - B1[1] * B2[0];
    for (size_t n = 0; n < w->n_nodes; n++) {
        const double *r = &mesh->ref_xy[2 * n];
        double f1 = (r[0] * B2[1] - r[1] * B2[0]) / det;
        double f2 = (-r[0] * B1[1] + r[1] * B1[0]) / det;
        long u0 = (long)floor(f1), v0 = (long)floor(f2);
        double best = INFINITY, d[16];
        long cu[16], cv[16];
        int nc = 0;
        for (long du = -1; du <= 2; du++)
            for (long dv = -1; dv <= 2; dv++, nc++) {
                long u = u0 + du, v = v0 + dv;
                double ex = r[0] - u * B1[0] - v * B2[0], ey = r[1] - u * B1[1] - v * B2[1];
                d[nc] = sqrt(ex * ex + ey * ey);
                cu[nc] = u;
                cv[nc] = v;
                best = fmin(best, d[nc]);
            }
        dist[n] = best;
        for (int c = 0; c < nc; c++)
            if (d[c] <= best + TIE_TOL) {
                size_t site_node = pk_mesh_node_of_site(mesh, cu[c] * b[0] + cv[c] * b[2],
                                                        cu[c] * b[1] + cv[c] * b[3]);
                add_owner(w, n, (size_t)m->imp_of_node[site_node]);
            }
    }
}

/* Owners of every node for an explicit list: nearest impurities by minimum image. */
static void owners_sites(const pk_model *m, pk_ws_cells *w, double *dist)
{
    for (size_t n = 0; n < w->n_nodes; n++) {
        double best = INFINITY;
        for (size_t q = 0; q < m->n_imp; q++) {
            double d[2];
            pk_mesh_min_image(m->mesh, m->imp_node[q], n, d);
            best = fmin(best, hypot(d[0], d[1]));
        }
        dist[n] = best;
        for (size_t q = 0; q < m->n_imp; q++) {
            double d[2];
            pk_mesh_min_image(m->mesh, m->imp_node[q], n, d);
            if (hypot(d[0], d[1]) <= best + TIE_TOL)
                add_owner(w, n, q);
        }
    }
}

pk_ws_cells *pk_ws_cells_create(const pk_model *m, pk_err *err)
{
    pk_ws_cells *w = calloc(1, sizeof *w);
    double *dist = NULL, *dmax = NULL;
    size_t *count = NULL;
    if (!w)
        goto oom;
    w->n_nodes = m->mesh->n_nodes;
    w->n_imp = m->n_imp;
    w->n_owner = calloc(w->n_nodes, 1);
    w->owner = malloc(w->n_nodes * MAX_OWNERS * sizeof *w->owner);
    w->bnd_start = calloc(w->n_imp + 1, sizeof *w->bnd_start);
    dist = malloc(w->n_nodes * sizeof *dist);
    dmax = calloc(w->n_imp + 1, sizeof *dmax);
    count = calloc(w->n_imp + 1, sizeof *count);
    if (!w->n_owner || !w->owner || !w->bnd_start || !dist || !dmax || !count)
        goto oom;
    if (w->n_imp == 0)
        goto done;
    if (m->imp.kind == PK_IMP_ARRAY || m->imp.kind == PK_IMP_SINGLE)
        owners_superlattice(m, w, dist);
    else
        owners_sites(m, w, dist);
    /* boundary points: the nodes of each cell at its largest distance */
    for (size_t n = 0; n < w->n_nodes; n++)
        for (unsigned k = 0; k < w->n_owner[n]; k++) {
            size_t q = w->owner[n * MAX_OWNERS + k];
            dmax[q] = fmax(dmax[q], dist[n]);
        }
    for (size_t n = 0; n < w->n_nodes; n++)
        for (unsigned k = 0; k < w->n_owner[n]; k++) {
            size_t q = w->owner[n * MAX_OWNERS + k];
            if (dist[n] >= dmax[q] - TIE_TOL)
                count[q]++;
        }
    for (size_t q = 0; q < w->n_imp; q++)
        w->bnd_start[q + 1] = w->bnd_start[q] + count[q];
    w->bnd_nodes = malloc((w->bnd_start[w->n_imp] + 1) * sizeof *w->bnd_nodes);
    if (!w->bnd_nodes)
        goto oom;
    memset(count, 0, (w->n_imp + 1) * sizeof *count);
    for (size_t n = 0; n < w->n_nodes; n++)
        for (unsigned k = 0; k < w->n_owner[n]; k++) {
            size_t q = w->owner[n * MAX_OWNERS + k];
            if (dist[n] >= dmax[q] - TIE_TOL)
                w->bnd_nodes[w->bnd_start[q] + count[q]++] = n;
        }
done:
    free(dist);
    free(dmax);
    free(count);
    return w;
oom:
    pk_err_set(err, PK_ENOMEM, "out of memory building Wigner-Seitz cells");
    free(dist);
    free(dmax);
    free(count);
    pk_ws_cells_destroy(w);
    return NULL;
}

size_t pk_ws_boundary(const pk_ws_cells *w, size_t q, const size_t **nodes)
{
    *nodes = &w->bnd_nodes[w->bnd_start[q]];
    return w->bnd_start[q + 1] - w->bnd_start[q];
}

int pk_observe(const pk_model *m, const pk_ws_cells *w, const double *x, pk_observables *obs,
               double *heights, double *imp_stretch, double *imp_bend, pk_err *err)
{
    size_t nn = m->mesh->n_nodes;
    double exx = x[3 * nn], eyy = x[3 * nn + 1], exy = x[3 * nn + 2];
    double detF = (1.0 + exx) * (1.0 + eyy) - exy * exy;
    obs->ref_area = pk_mesh_cell_area(m->mesh);
    obs->area = detF * obs->ref_area;
    obs->delta_area = obs->area - obs->ref_area;
    obs->prismatic_height = pk_prismatic_height(m->params.eps);
    double zsum = 0.0;
    for (size_t n = 0; n < nn; n++)
        zsum += x[3 * n + 2];
    obs->mean_z = zsum / (double)nn;
    double s2 = 0.0;
    for (size_t q = 0; q < m->n_imp; q++) {
        double dz = x[3 * m->imp_node[q] + 2] - obs->mean_z;
        s2 += dz * dz;
    }
    obs->rms_height = m->n_imp ? sqrt(s2 / (double)m->n_imp) : 0.0;
    if (heights)
        for (size_t q = 0; q < m->n_imp; q++) {
            const size_t *b;
            size_t nb = pk_ws_boundary(w, q, &b);
            double zb = 0.0;
            for (size_t k = 0; k < nb; k++)
                zb += x[3 * b[k] + 2];
            heights[q] = x[3 * m->imp_node[q] + 2] - (nb ? zb / (double)nb : 0.0);
        }
    if (imp_stretch || imp_bend) {
        pk_evaluator *ev = pk_evaluator_create(m, err);
        double *es = malloc(nn * sizeof *es), *eb = malloc(nn * sizeof *eb);
        if (!ev || !es || !eb) {
            pk_evaluator_destroy(ev);
            free(es);
            free(eb);
            return pk_err_set(err, PK_ENOMEM, "out of memory computing per-impurity energies");
        }
        pk_energy_node_split(ev, x, es, eb);
        if (imp_stretch)
            memset(imp_stretch, 0, m->n_imp * sizeof *imp_stretch);
        if (imp_bend)
            memset(imp_bend, 0, m->n_imp * sizeof *imp_bend);
        for (size_t n = 0; n < nn; n++) {
            unsigned c = w->n_owner[n];
            for (unsigned k = 0; k < c; k++) {
                size_t q = w->owner[n * MAX_OWNERS + k];
                if (imp_stretch)
                    imp_stretch[q] += es[n] / c;
                if (imp_bend)
                    imp_bend[q] += eb[n] / c;
            }
        }
        pk_evaluator_destroy(ev);
        free(es);
        free(eb);
    }
    return PK_OK;
}
