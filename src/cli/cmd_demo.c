/* pucker demo: the main job on a sensible default, for a first look. Relaxes a single impurity
 * above threshold and a (4,4) impurity array in three candidate states (paper Sec. IV), and
 * prints what was found. */
#include <stdlib.h>
#include <string.h>

#include "cli.h"

/* Relax one state and print it; *e_per_imp (may be NULL) receives the energy per impurity. */
static int relax_and_print(const char *title, pk_lattice_kind kind, pk_cell cell, pk_impurities imp,
                           double eps, double gamma, const char *pattern, double *e_per_imp)
{
    pk_err err;
    pk_params p = {eps, 1.0, pk_kappa_tilde_for_gamma(kind, eps, 1.0, gamma, PK_OMEGA0_LINEAR)};
    pk_model *m = pk_model_create(kind, &cell, &imp, &p, &err);
    if (!m) {
        cli_error("demo", "%s", err.msg);
        return CLI_FAILED;
    }
    size_t ni = pk_model_n_impurities(m), n = pk_model_n_dof(m);
    double *x = malloc(n * sizeof *x), *h = malloc(ni * sizeof *h);
    signed char *s = malloc(ni);
    pk_ws_cells *ws = NULL;
    int rc = CLI_FAILED;
    if (!x || !h || !s)
        goto done;
    if (pk_spins_parse(m, pattern, s, &err) != PK_OK) {
        cli_error("demo", "%s", err.msg);
        goto done;
    }
    pk_model_reference_state(m, x);
    pk_spins_apply(m, s, 0.1, x);
    pk_relax_opts o = pk_relax_opts_default();
    pk_relax_result res;
    cli_info("demo", "%s: relaxing %zu nodes...", title, pk_model_n_nodes(m));
    if (pk_relax(m, x, &o, &res, &err) != PK_OK) {
        cli_error("demo", "%s", err.msg);
        goto done;
    }
    ws = pk_ws_cells_create(m, &err);
    pk_observables obs;
    if (!ws || pk_observe(m, ws, x, &obs, h, NULL, NULL, &err) != PK_OK)
        goto done;
    printf("\n%s\n", title);
    printf("  %zu nodes, %zu impurities, eps %g, gamma %g (linear Omega0), kappa_tilde %.6g\n",
           pk_model_n_nodes(m), ni, eps, gamma, p.kappa_tilde);
    printf("  FIRE: %s in %ld evaluations (%.2f s), max |grad| %.2g\n", pk_stop_name(res.stop),
           res.evaluations, res.seconds, res.max_grad);
    printf("  energy %.12g (stretch %.6g, bend %.6g), energy per impurity %.12g\n", res.energy,
           res.parts.stretch, res.parts.bend, res.energy / (double)ni);
    printf("  rms impurity height %.6g (prismatic limit %.6g), delta area per impurity %.6g\n",
           obs.rms_height, obs.prismatic_height, obs.delta_area / (double)ni);
    printf("  final signs: ");
    for (size_t q = 0; q < ni; q++)
        putchar(h[q] > 0 ? '+' : h[q] < 0 ? '-' : '0');
    printf("\n");
    if (e_per_imp)
        *e_per_imp = res.energy / (double)ni;
    rc = res.converged ? CLI_OK : CLI_FAILED;
done:
    pk_ws_cells_destroy(ws);
    free(x);
    free(h);
    free(s);
    pk_model_destroy(m);
    return rc;
}

int cmd_demo(int argc, char **argv)
{
    static const cli_spec help = {
        .before =
            "usage: pucker demo\n\nRelax a single impurity (triangular host, hexagonal domain "
            "R = 12, eps = 0.1, gamma = 30)\nand a (4,4) impurity array (R = 16, gamma = 40) "
            "started in the zigzag, striped and\nferromagnetic patterns, and print energies, "
            "heights and final spin signs.\n"};
    cli_opt table[] = {{0}}; /* no options */
    int r = cli_parse("demo", table, argc, argv, &help, NULL);
    if (r != CLI_OK)
        return cli_exit_code(r);
    pk_impurities single = {PK_IMP_SINGLE, 0, 0, 0, NULL};
    pk_impurities arr = {PK_IMP_ARRAY, 4, 4, 0, NULL};
    int rc = relax_and_print("single impurity, hexagonal domain R = 12", PK_LATTICE_TRI,
                             pk_cell_hex(12), single, 0.1, 30.0, "up", NULL);
    const char *states[3] = {"zigzag", "striped", "ferro"};
    double e[3];
    for (int i = 0; i < 3 && rc == CLI_OK; i++) {
        char title[96];
        snprintf(title, sizeof title, "(4,4) array, hexagonal domain R = 16, %s start", states[i]);
        rc = relax_and_print(title, PK_LATTICE_TRI, pk_cell_hex(16), arr, 0.1, 40.0, states[i],
                             &e[i]);
    }
    if (rc == CLI_OK) {
        printf("\nenergy per impurity relative to the zigzag state:");
        for (int i = 1; i < 3; i++)
            printf("  %s %+.3e", states[i], e[i] - e[0]);
        printf("\n");
    }
    return rc;
}
