/* Example: the zigzag spin state of a (4,4) impurity array (paper Sec. IV) relaxed with L-BFGS,
 * written to an HDF5 state file, read back, and its energy evaluated again from the file.
 *   cc zigzag_state.c $(pkg-config --cflags --libs pucker) -o zigzag_state
 *   ./zigzag_state STATE.h5
 * The file is the one `pucker relax --save` writes (docs/state-file.md): `pucker render`,
 * `pucker export` and h5py read it. */
#include <pucker/pucker.h>
#include <stdio.h>
#include <stdlib.h>

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: zigzag_state STATE.h5\n");
        return 2;
    }
    pk_err err;
    pk_err_clear(&err);
    pk_params p = {0.1, 1.0, 0.0};
    p.kappa_tilde = pk_kappa_tilde_for_gamma(PK_LATTICE_TRI, p.eps, p.k, 40.0, PK_OMEGA0_LINEAR);
    pk_cell cell = pk_cell_hex(16); /* 4 x 4 impurities of the (4,4) array */
    pk_impurities imp = {PK_IMP_ARRAY, 4, 4, 0, NULL};
    pk_model *m = pk_model_create(PK_LATTICE_TRI, &cell, &imp, &p, &err), *m2 = NULL;
    double *x = NULL, *x2 = NULL;
    signed char *spins = NULL;
    pk_evaluator *ev = NULL;
    int status = 1;
    if (!m)
        goto done;
    size_t n_imp = pk_model_n_impurities(m);
    x = malloc(pk_model_n_dof(m) * sizeof *x);
    spins = malloc(n_imp);
    if (!x || !spins)
        goto done;

    /* -- start: impurities displaced by +-0.1 a0 in the zigzag pattern -- */
    if (pk_spins_parse(m, "zigzag", spins, &err) != PK_OK)
        goto done;
    pk_model_reference_state(m, x);
    pk_spins_apply(m, spins, 0.1, x);
    pk_relax_opts o = pk_relax_opts_default();
    o.method = PK_METHOD_LBFGS;
    pk_relax_result res;
    if (pk_relax(m, x, &o, &res, &err) != PK_OK)
        goto done;
    printf("zigzag (4,4): %zu impurities, stop %s, energy/impurity %.10f\n", n_imp,
           pk_stop_name(res.stop), res.energy / (double)n_imp);

    /* -- save, load, evaluate the loaded state -- */
    pk_state_info info = pk_state_info_default();
    info.gamma = 40.0;
    info.energy = res.parts;
    info.max_grad = res.max_grad;
    info.converged = res.converged;
    snprintf(info.method, sizeof info.method, "%s", pk_method_name(o.method));
    if (pk_state_save(argv[1], m, x, &info, &err) != PK_OK)
        goto done;
    pk_state_info info2;
    if (pk_state_load(argv[1], &m2, &x2, &info2, &err) != PK_OK)
        goto done;
    ev = pk_evaluator_create(m2, &err);
    if (!ev)
        goto done;
    double e = pk_energy_eval(ev, x2, NULL, NULL);
    printf("%s: %zu nodes, stored energy %.12g and evaluated again %.12g\n", argv[1],
           pk_model_n_nodes(m2), info2.energy.total, e);
    status = res.converged ? 0 : 1;
done:
    if (err.code != PK_OK)
        fprintf(stderr, "zigzag_state: %s\n", err.msg);
    pk_evaluator_destroy(ev);
    free(x2);
    pk_model_destroy(m2);
    free(spins);
    free(x);
    pk_model_destroy(m);
    return status;
}
