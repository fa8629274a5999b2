/* Cylinders (Appendix B): wrap a rectangular periodic patch so that its first cell vector runs
 * around the circumference, (u, v) -> (R sin(u/R), v, R cos(u/R)) with R = |A1|/(2 pi), and
 * evaluate its bending energy. On the cylinder the image across A1 is the same point (a full
 * turn), so the state is evaluated with the cell matrix that maps A1 to 0 and A2 onto the axis. */
#include "pucker/cylinder.h"

#include <math.h>
#include <stdlib.h>

#include "pucker/energy.h"
#include "pucker/model.h"

#include "mechanics/energy_internal.h"

int pk_cylinder_bending(pk_lattice_kind lattice, pk_cylinder_kind kind, long n, pk_cylinder *out,
                        pk_err *err)
{
    if (n < 4 || n > 100000)
        return pk_err_set(err, PK_EINVAL, "cylinder size %ld out of range [4, 100000]", n);
    if (lattice == PK_LATTICE_SQUARE && kind == PK_CYLINDER_A) {
        if (n % 2)
            return pk_err_set(err, PK_EINVAL, "square cylinder (a) needs an even size");
        out->cell = (pk_cell){n, 0, 0, n};
    } else if (lattice == PK_LATTICE_SQUARE && kind == PK_CYLINDER_B) {
        out->cell = (pk_cell){n, n, -n, n};
    } else if (lattice == PK_LATTICE_TRI && kind == PK_CYLINDER_A) {
        if (n % 2)
            return pk_err_set(err, PK_EINVAL, "triangular cylinder needs an even size");
        out->cell = (pk_cell){n, 0, -n / 2, n};
    } else {
        return pk_err_set(err, PK_EINVAL, "cylinder (b) exists only on the square host");
    }
    pk_impurities none = {PK_IMP_NONE, 0, 0, 0, NULL};
    pk_params p = {0.0, 1.0, 1.0};
    pk_model *m = pk_model_create(lattice, &out->cell, &none, &p, err);
    if (!m)
        return err ? err->code : PK_EINVAL;
    const pk_mesh *mesh = pk_model_mesh(m);
    size_t nn = pk_model_n_nodes(m);
    double A1[2], A2[2];
    pk_mesh_cell_vectors(mesh, A1, A2);
    double L = hypot(A1[0], A1[1]), La = hypot(A2[0], A2[1]);
    double R = L / (2 * M_PI), ux = A1[0] / L, uy = A1[1] / L;
    double *r = malloc(3 * nn * sizeof *r);
    pk_evaluator *ev = pk_evaluator_create(m, err);
    if (!r || !ev) {
        free(r);
        pk_evaluator_destroy(ev);
        pk_model_destroy(m);
        return pk_err_set(err, PK_ENOMEM, "out of memory wrapping a cylinder");
    }
    for (size_t i = 0; i < nn; i++) {
        double q[2];
        pk_mesh_node_position(mesh, i, q);
        double u = q[0] * ux + q[1] * uy, v = -q[0] * uy + q[1] * ux;
        r[3 * i] = R * sin(u / R);
        r[3 * i + 1] = v;
        r[3 * i + 2] = R * cos(u / R);
    }
    /* G [A1 A2] = [[0, 0], [0, La]]  =>  G = [[0, 0], [0, La]] inv([A1 A2]); A2 is perpendicular
     * to A1 for every patch above, so v runs along the axis */
    double det = A1[0] * A2[1] - A1[1] * A2[0];
    double G[4] = {0, 0, -La * A1[1] / det, La * A1[0] / det};
    pk_energy_parts parts;
    pk_energy_eval_cartesian(ev, r, G, NULL, &parts);
    out->circumference = L;
    out->axis_length = La;
    out->e_bend = parts.bend;
    out->e_continuum = pk_kappa_continuum(lattice, 1.0) * M_PI * La / R;
    free(r);
    pk_evaluator_destroy(ev);
    pk_model_destroy(m);
    return PK_OK;
}
