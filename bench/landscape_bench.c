/* Cost of a proved saddle (docs/landscape.md): the single flip of one impurity in the hexagonal
 * domain of radius R (triangular host, eps = 0.1, k = 1, gamma = 1.05 gamma_c(R) with the paper's
 * linear Omega0: just above the threshold, where the flat state is the index-1 saddle),
 * by climbing-image NEB between the up and down minima and by min-mode following from up, each to
 * max |grad| <= 1e-10 with the exact index count. Evaluations, factorisations, wall and CPU
 * seconds per method, and for min-mode the Hessian-vector products and Lanczos runs of each climb
 * (pk_saddle_climb). Arguments: the radii (default 24 48), --methods LIST (any of neb, every,
 * lazy, precond; default all). */
#include <string.h>

#include "bench_util.h"
#include "pucker/landscape.h"

static double *minimum(const pk_model *m, double dz)
{
    size_t n = pk_model_n_dof(m);
    double *x = malloc(n * sizeof *x);
    pk_err err;
    if (!x)
        exit(1);
    pk_model_reference_state(m, x);
    signed char s = 1;
    pk_spins_apply(m, &s, dz, x);
    pk_relax_opts ro = pk_relax_opts_default();
    ro.grad_tol = 1e-9; /* as the CLI endpoints: FIRE to 1e-9, then Newton */
    pk_relax_result rr;
    pk_hessian *h = pk_hessian_create(m, &err);
    pk_newton_opts no = pk_newton_opts_default();
    pk_newton_result nr;
    if (!h || pk_relax(m, x, &ro, &rr, &err) != PK_OK ||
        pk_hessian_newton(h, x, &no, &nr, &err) != PK_OK) {
        fprintf(stderr, "landscape_bench: minimum: %s\n", err.msg);
        exit(1);
    }
    pk_hessian_destroy(h);
    return x;
}

int main(int argc, char **argv)
{
    long radii[16] = {24, 48};
    int n_r = 2, given = 0;
    /* methods: 0 CI-NEB, 1 + climb: min-mode with that pk_saddle_climb */
    int use[4] = {1, 1, 1, 1};
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--methods") == 0 && i + 1 < argc) {
            const char *l = argv[++i];
            use[0] = strstr(l, "neb") != NULL;
            for (int c = 0; c < 3; c++)
                use[1 + c] = strstr(l, pk_saddle_climb_name((pk_saddle_climb)c)) != NULL;
            continue;
        }
        if (!given)
            n_r = 0;
        given = 1;
        if (n_r < 16)
            radii[n_r++] = strtol(argv[i], NULL, 10);
    }
    printf("single flip, eps 0.1, gamma = 1.05 gamma_c(R); load %.2f\n\n", load_average());
    printf(
        "| R | gamma | nodes | method | status | index (exact) | E_saddle | barrier | evaluations "
        "| Hv products (Lanczos runs) | factorisations | wall s | cpu s |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for (int k = 0; k < n_r; k++) {
        long R = radii[k];
        pk_cell c = pk_cell_hex(R);
        pk_impurities imp = {PK_IMP_SINGLE, 0, 0, 0, NULL};
        pk_params p = {0.1, 1.0, 0.01};
        pk_err err;
        pk_model *m0 = pk_model_create(PK_LATTICE_TRI, &c, &imp, &p, &err);
        pk_threshold_opts to = pk_threshold_opts_default();
        pk_threshold_result tr;
        if (!m0 || pk_threshold_linear(m0, &to, &tr, NULL, NULL, NULL, &err) != PK_OK) {
            fprintf(stderr, "landscape_bench: threshold: %s\n", err.msg);
            return 1;
        }
        double gamma = 1.05 * tr.gamma_c;
        p.kappa_tilde = pk_kappa_tilde_for_gamma(PK_LATTICE_TRI, 0.1, 1.0, gamma, PK_OMEGA0_LINEAR);
        pk_model *m = pk_model_with_params(m0, &p, &err);
        pk_model_destroy(m0);
        if (!m) {
            fprintf(stderr, "landscape_bench: %s\n", err.msg);
            return 1;
        }
        double *up = minimum(m, 0.1), *down = minimum(m, -0.1);
        for (int method = 0; method < 4; method++) {
            if (!use[method])
                continue;
            double t0 = now(), c0 = cpu_now();
            long hv = 0, runs = 0;
            pk_landscape_status st;
            pk_point_info sp;
            double barrier;
            long evals, facts;
            int rc;
            if (method == 0) {
                pk_neb_opts o = pk_neb_opts_default();
                pk_neb *b = pk_neb_create(m, &o, &err);
                pk_neb_result r;
                rc = b ? pk_neb_run(b, up, down, &r, &err) : err.code;
                st = r.status, sp = r.saddle, barrier = r.barrier_forward;
                evals = r.evaluations, facts = r.factorizations;
                pk_neb_destroy(b);
            } else {
                pk_saddle_opts o = pk_saddle_opts_default();
                o.climb = (pk_saddle_climb)(method - 1);
                pk_saddle *s = pk_saddle_create(m, &o, &err);
                pk_saddle_result r;
                size_t flip = 0;
                rc = s ? pk_saddle_run(s, up, &flip, 1, &r, &err) : err.code;
                st = r.status, sp = r.saddle, barrier = r.barrier_forward;
                evals = r.evaluations, facts = r.factorizations;
                hv = r.hv_products, runs = r.lanczos_runs;
                pk_saddle_destroy(s);
            }
            if (rc != PK_OK) {
                fprintf(stderr, "landscape_bench: R = %ld: %s\n", R, err.msg);
                return 1;
            }
            char name[64];
            if (method == 0)
                snprintf(name, sizeof name, "CI-NEB, 9 images");
            else
                snprintf(name, sizeof name, "min-mode, %s climb",
                         pk_saddle_climb_name((pk_saddle_climb)(method - 1)));
            printf(
                "| %ld | %.4g | %zu | %s | %s | %ld (%s) | %.13g | %.10g | %ld | %ld (%ld) | %ld "
                "| %.2f | %.2f |\n",
                R, gamma, pk_model_n_nodes(m), name, pk_landscape_status_name(st), sp.index,
                sp.index_exact ? "yes" : "no", sp.energy, barrier, evals, hv, runs, facts,
                now() - t0, cpu_now() - c0);
            fflush(stdout);
        }
        free(up);
        free(down);
        pk_model_destroy(m);
    }
    return 0;
}
