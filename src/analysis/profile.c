/* Height profiles along lattice lines through an impurity (paper Fig. height(a), Fig.
 * collapse(a)-(c)): the walk to the edge of the impurity's Wigner-Seitz cell and the heights
 * relative to the cell's boundary points (observe.h). */
#include "pucker/profile.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "pucker/observe.h"

/* 1e-9 a0: far below the lattice's smallest distance differences (distances between sites are
 * square roots of integers times a0, or of quarter-integers on the triangular host) */
#define DIST_TOL 1e-9

static double dir_length(const pk_mesh *mesh, long di, long dj)
{
    double a1[2], a2[2];
    pk_lattice_vectors(pk_mesh_lattice(mesh), a1, a2);
    return hypot((double)di * a1[0] + (double)dj * a2[0], (double)di * a1[1] + (double)dj * a2[1]);
}

long pk_profile_ws_steps(const pk_model *m, size_t q, long di, long dj)
{
    const pk_mesh *mesh = pk_model_mesh(m);
    double step = dir_length(mesh, di, dj);
    size_t nq = pk_model_n_impurities(m), n_nodes = pk_model_n_nodes(m);
    size_t imp = pk_model_impurity_node(m, q);
    long i0, j0;
    pk_mesh_site_of_node(mesh, imp, &i0, &j0);
    long t = 0;
    for (long s = 1; s <= (long)n_nodes; s++) {
        size_t node = pk_mesh_node_of_site(mesh, i0 + s * di, j0 + s * dj);
        double d[2];
        pk_mesh_min_image(mesh, imp, node, d);
        double want = (double)s * step, got = hypot(d[0], d[1]);
        if (got < want - DIST_TOL)
            break;
        int closer = 0;
        for (size_t p = 0; p < nq && !closer; p++) {
            if (p == q)
                continue;
            pk_mesh_min_image(mesh, pk_model_impurity_node(m, p), node, d);
            closer = hypot(d[0], d[1]) < want - DIST_TOL;
        }
        if (closer)
            break;
        t = s;
    }
    return t;
}

void pk_profile_free(pk_profile *p)
{
    if (!p)
        return;
    free(p->z);
    memset(p, 0, sizeof *p);
}

int pk_profile_compute(const pk_model *m, const double *x, size_t q, long di, long dj, long steps,
                       pk_profile *out, pk_err *err)
{
    memset(out, 0, sizeof *out);
    size_t nq = pk_model_n_impurities(m);
    if (di == 0 && dj == 0)
        return pk_err_set(err, PK_EINVAL, "profile direction must not be (0, 0)");
    if (q >= nq)
        return pk_err_set(err, PK_EINVAL, "impurity %zu: the model has %zu impurities", q, nq);
    if (steps > 1000000)
        return pk_err_set(err, PK_EINVAL, "profile of %ld steps each way: at most 1000000", steps);
    /* -- the reference height: mean z of the impurity's cell boundary points -- */
    pk_ws_cells *w = pk_ws_cells_create(m, err);
    if (!w)
        return err ? err->code : PK_ENOMEM;
    const size_t *bnd;
    size_t n_bnd = pk_ws_boundary(w, q, &bnd);
    double zb = 0.0;
    for (size_t b = 0; b < n_bnd; b++)
        zb += x[3 * bnd[b] + 2];
    zb = n_bnd ? zb / (double)n_bnd : 0.0;
    pk_ws_cells_destroy(w);
    /* -- the walk -- */
    const pk_mesh *mesh = pk_model_mesh(m);
    size_t imp = pk_model_impurity_node(m, q);
    out->impurity = q;
    pk_mesh_site_of_node(mesh, imp, &out->i0, &out->j0);
    out->di = di;
    out->dj = dj;
    out->steps = steps < 0 ? pk_profile_ws_steps(m, q, di, dj) : steps;
    out->step_length = dir_length(mesh, di, dj);
    out->n_boundary = n_bnd;
    out->z_ref = zb;
    out->z0 = x[3 * imp + 2] - zb;
    out->z = malloc((size_t)(2 * out->steps + 1) * sizeof *out->z);
    if (!out->z) {
        long n = out->steps;
        pk_profile_free(out);
        return pk_err_set(err, PK_ENOMEM, "out of memory for a profile of %ld steps", n);
    }
    for (long t = -out->steps; t <= out->steps; t++) {
        size_t node = pk_mesh_node_of_site(mesh, out->i0 + t * di, out->j0 + t * dj);
        out->z[out->steps + t] = x[3 * node + 2] - zb;
    }
    return PK_OK;
}
