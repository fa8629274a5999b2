/* Example: one impurity in the paper's hexagonal periodic domain (Sec. II), relaxed with FIRE on
 * a tension-free cell above the buckling threshold, then measured.
 *   cc relax_single.c $(pkg-config --cflags --libs pucker) -o relax_single
 *   ./relax_single [R [gamma]]        (defaults: R = 12, gamma = 30)
 * Prints the energy, the largest gradient component and the impurity's height. */
#include <pucker/pucker.h>
#include <stdio.h>
#include <stdlib.h>

int main(int argc, char **argv)
{
    long R = argc > 1 ? strtol(argv[1], NULL, 10) : 12;
    double gamma = argc > 2 ? strtod(argv[2], NULL) : 30.0;
    pk_err err;
    pk_err_clear(&err);

    /* -- the model: eps = 0.1, k = 1, and the bending rigidity that gives gamma -- */
    pk_params p = {0.1, 1.0, 0.0};
    p.kappa_tilde = pk_kappa_tilde_for_gamma(PK_LATTICE_TRI, p.eps, p.k, gamma, PK_OMEGA0_LINEAR);
    pk_cell cell = pk_cell_hex(R);
    pk_impurities imp = {PK_IMP_SINGLE, 0, 0, 0, NULL};
    pk_model *m = pk_model_create(PK_LATTICE_TRI, &cell, &imp, &p, &err);
    if (!m) {
        fprintf(stderr, "relax_single: %s\n", err.msg);
        return 1;
    }

    /* -- start from the flat reference state with the impurity raised by 0.1 a0 -- */
    double *x = malloc(pk_model_n_dof(m) * sizeof *x);
    double height = 0.0;
    pk_ws_cells *ws = pk_ws_cells_create(m, &err);
    int status = 1;
    if (!x || !ws)
        goto done;
    pk_model_reference_state(m, x);
    x[3 * pk_model_impurity_node(m, 0) + 2] = 0.1;

    /* -- relax nodes and cell together to max |dE/dx| < 1e-10 -- */
    pk_relax_opts o = pk_relax_opts_default();
    o.grad_tol = 1e-10;
    pk_relax_result res;
    if (pk_relax(m, x, &o, &res, &err) != PK_OK)
        goto done;
    pk_observables obs;
    if (pk_observe(m, ws, x, &obs, &height, NULL, NULL, &err) != PK_OK)
        goto done;
    printf("nodes %zu  gamma %g  stop %s  evaluations %ld\n", pk_model_n_nodes(m), gamma,
           pk_stop_name(res.stop), res.evaluations);
    printf("energy %.12g  max_grad %.3g  height %.6f  delta_area %.6f\n", res.energy, res.max_grad,
           height, obs.delta_area);
    status = res.converged ? 0 : 1;
done:
    if (status != 0 && err.code != PK_OK)
        fprintf(stderr, "relax_single: %s\n", err.msg);
    pk_ws_cells_destroy(ws);
    free(x);
    pk_model_destroy(m);
    return status;
}
