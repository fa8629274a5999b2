/* Scaling benchmark: how the cost of pucker's building blocks grows with the system size N,
 * hexagonal domains R = 16 .. 384 (--quick: 16 .. 96), triangular host, (4,4) array, gamma = 18,
 * eps = 0.1, a ferromagnetic state relaxed with FIRE to max gradient 1e-6. Per size: one energy +
 * gradient evaluation (row kernel, one thread), one FIRE step, the Hessian assembly, CHOLMOD's
 * symbolic analysis, a numeric factorisation (analysis reused) and a whole Newton step; the
 * factor's entries and the memory per node. Least-squares exponents of cost vs N are fitted over
 * R >= 32. `--csv FILE` writes the table; with gnuplot installed `--plot FILE.png` draws it. */
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "pucker/pucker.h"

#include "bench_util.h"
#include "stability/hessian_internal.h"

static void die(const char *what, const pk_err *err)
{
    fprintf(stderr, "scaling_bench: %s: %s\n", what, err->msg);
    exit(1);
}

typedef struct {
    long R;
    size_t nodes;
    double eval_s;        /* one energy + gradient evaluation (minimum over batches) */
    double fire_step_s;   /* one FIRE step, evaluation included (relaxation time / steps) */
    double assemble_s;    /* Hessian assembly */
    double analyze_s;     /* first factorisation minus a later one: CHOLMOD's symbolic analysis */
    double factor_s;      /* numeric factorisation with the analysis reused */
    double newton_s;      /* one Newton step (assembly, factorisation, solve, line search) */
    double factor_nnz;    /* entries of the Cholesky factor */
    double factor_b_node; /* bytes per node of the factor's values (8 per entry) */
} row;

static double eval_cost(pk_evaluator *ev, const double *x, double *g, size_t nodes)
{
    /* batches of ~2 ms, minimum of 15: the least disturbed by other load */
    int per = (int)fmax(1.0, 2e-3 / (1.5e-8 * (double)nodes));
    double best = HUGE_VAL;
    for (int b = 0; b < 15; b++) {
        double t0 = now();
        for (int k = 0; k < per; k++)
            pk_energy_eval(ev, x, g, NULL);
        best = fmin(best, (now() - t0) / per);
    }
    return best;
}

static row measure(long R)
{
    row r;
    memset(&r, 0, sizeof r);
    r.R = R;
    pk_err err;
    pk_model *m = bench_model(R, 0.1, 18.0);
    pk_evaluator *ev = pk_evaluator_create(m, &err);
    if (!ev)
        die("evaluator", &err);
    size_t n = pk_model_n_dof(m);
    r.nodes = pk_model_n_nodes(m);
    double *x = malloc(n * sizeof *x), *g = malloc(n * sizeof *g);
    if (!x || !g) {
        fprintf(stderr, "scaling_bench: out of memory\n");
        exit(1);
    }
    pk_model_reference_state(m, x);
    for (size_t q = 0; q < pk_model_n_impurities(m); q++)
        x[3 * pk_model_impurity_node(m, q) + 2] = 0.1;
    /* FIRE from the same start three times; the fastest run gives the cost of a step */
    double *x0 = malloc(n * sizeof *x0);
    if (!x0) {
        fprintf(stderr, "scaling_bench: out of memory\n");
        exit(1);
    }
    memcpy(x0, x, n * sizeof *x);
    pk_relax_opts ro = pk_relax_opts_default();
    ro.grad_tol = 1e-6;
    r.fire_step_s = HUGE_VAL;
    for (int rep = 0; rep < 3; rep++) {
        pk_relax_result rr;
        memcpy(x, x0, n * sizeof *x);
        if (pk_relax(m, x, &ro, &rr, &err) != PK_OK || !rr.converged) {
            fprintf(stderr, "scaling_bench: FIRE did not converge at R = %ld\n", R);
            exit(1);
        }
        r.fire_step_s = fmin(r.fire_step_s, rr.seconds / (double)rr.evaluations);
    }
    free(x0);
    r.eval_s = eval_cost(ev, x, g, r.nodes);

    pk_hessian *h = pk_hessian_create(m, &err);
    if (!h)
        die("hessian", &err);
    pk_hessian_opts ho = pk_hessian_opts_default();
    ho.n_eigen = 0;
    ho.want_index = 0;
    pk_hessian_result hr1, hr2;
    if (pk_hessian_check(h, x, &ho, &hr1, NULL, NULL, &err) != PK_OK ||
        pk_hessian_check(h, x, &ho, &hr2, NULL, NULL, &err) != PK_OK)
        die("minimum test", &err);
    if (!hr2.is_minimum) {
        fprintf(stderr, "scaling_bench: the FIRE state at R = %ld is not a minimum\n", R);
        exit(1);
    }
    r.assemble_s = hr2.seconds_assemble;
    r.factor_s = hr2.seconds_factor;
    r.analyze_s = fmax(hr1.seconds_factor - hr2.seconds_factor, 0.0);
    r.factor_nnz = (double)pk_hessian_factor_nnz(h);
    r.factor_b_node = 8.0 * r.factor_nnz / (double)r.nodes;

    pk_newton_opts no = pk_newton_opts_default();
    no.max_iter = 1;
    no.grad_tol = 1e-300; /* take the step whatever the gradient */
    pk_newton_result nr;
    if (pk_hessian_newton(h, x, &no, &nr, &err) != PK_OK)
        die("Newton step", &err);
    r.newton_s = nr.iterations > 0 ? nr.seconds / nr.iterations : NAN;

    pk_hessian_destroy(h);
    pk_evaluator_destroy(ev);
    pk_model_destroy(m);
    free(x);
    free(g);
    return r;
}

/* least-squares slope of log(y) against log(x) over the rows with R >= 32 */
static double exponent(const row *rows, int n_rows, size_t offset)
{
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    int k = 0;
    for (int i = 0; i < n_rows; i++) {
        double y = *(const double *)((const char *)&rows[i] + offset);
        if (rows[i].R < 32 || !(y > 0.0))
            continue;
        double lx = log((double)rows[i].nodes), ly = log(y);
        sx += lx, sy += ly, sxx += lx * lx, sxy += lx * ly;
        k++;
    }
    if (k < 2)
        return NAN;
    return (k * sxy - sx * sy) / (k * sxx - sx * sx);
}

int main(int argc, char **argv)
{
    long sizes_full[] = {16, 24, 32, 48, 64, 96, 128, 192, 256, 384};
    long sizes_quick[] = {16, 24, 32, 48, 64, 96};
    const char *csv = NULL, *plot = NULL;
    int quick = 0;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--quick") == 0)
            quick = 1;
        else if (strcmp(argv[i], "--csv") == 0 && i + 1 < argc)
            csv = argv[++i];
        else if (strcmp(argv[i], "--plot") == 0 && i + 1 < argc)
            plot = argv[++i];
        else if (strcmp(argv[i], "--help") == 0) {
            printf("usage: scaling_bench [--quick] [--csv FILE] [--plot FILE.png]\n");
            return 0;
        } else {
            fprintf(stderr, "scaling_bench: unknown argument '%s' (see --help)\n", argv[i]);
            return 2;
        }
    }
    const long *sizes = quick ? sizes_quick : sizes_full;
    int n_sizes = quick ? (int)(sizeof sizes_quick / sizeof *sizes_quick)
                        : (int)(sizeof sizes_full / sizeof *sizes_full);
    row rows[16];
    printf("Cost vs system size (one thread; CHOLMOD with OpenBLAS). Load average before: %.2f on "
           "%ld cores.\n\n",
           load_average(), sysconf(_SC_NPROCESSORS_ONLN));
    printf("|    R |   nodes | eval ns/node | FIRE step ns/node | assembly s | analysis s | "
           "factor s | Newton step s | nnz(L)/node | factor B/node |\n");
    printf("|-----:|--------:|-----:|-----:|------:|------:|------:|------:|------:|------:|\n");
    for (int i = 0; i < n_sizes; i++) {
        fprintf(stderr, "scaling_bench: R = %ld ...\n", sizes[i]);
        rows[i] = measure(sizes[i]);
        const row *r = &rows[i];
        printf("| %4ld | %7zu | %5.2f | %5.2f | %6.3f | %6.3f | %6.3f | %6.3f | %6.1f | %6.0f |\n",
               r->R, r->nodes, 1e9 * r->eval_s / r->nodes, 1e9 * r->fire_step_s / r->nodes,
               r->assemble_s, r->analyze_s, r->factor_s, r->newton_s, r->factor_nnz / r->nodes,
               r->factor_b_node);
        fflush(stdout);
    }
    printf("\nLoad average after: %.2f. Fitted exponents of cost ~ N^p over R >= 32:\n",
           load_average());
    printf("evaluation %.3f, FIRE step %.3f, assembly %.3f, factorisation %.3f, Newton step %.3f, "
           "factor entries %.3f\n",
           exponent(rows, n_sizes, offsetof(row, eval_s)),
           exponent(rows, n_sizes, offsetof(row, fire_step_s)),
           exponent(rows, n_sizes, offsetof(row, assemble_s)),
           exponent(rows, n_sizes, offsetof(row, factor_s)),
           exponent(rows, n_sizes, offsetof(row, newton_s)),
           exponent(rows, n_sizes, offsetof(row, factor_nnz)));
    if (csv) {
        FILE *f = fopen(csv, "w");
        if (!f) {
            fprintf(stderr, "scaling_bench: cannot write %s\n", csv);
            return 1;
        }
        fprintf(f, "R,nodes,eval_s,fire_step_s,assemble_s,analyze_s,factor_s,newton_s,factor_nnz,"
                   "factor_bytes_per_node\n");
        for (int i = 0; i < n_sizes; i++) {
            const row *r = &rows[i];
            fprintf(f, "%ld,%zu,%.6e,%.6e,%.6e,%.6e,%.6e,%.6e,%.0f,%.1f\n", r->R, r->nodes,
                    r->eval_s, r->fire_step_s, r->assemble_s, r->analyze_s, r->factor_s,
                    r->newton_s, r->factor_nnz, r->factor_b_node);
        }
        fclose(f);
        if (plot) {
            char cmd[2048];
            snprintf(cmd, sizeof cmd,
                     "gnuplot -e \"set terminal pngcairo size 900,600 font ',12'; "
                     "set output '%s'; set logscale xy; set datafile separator ','; "
                     "set title 'pucker: cost vs system size (tri (4,4) array, one thread)'; "
                     "set xlabel 'nodes N'; set ylabel 'seconds'; set key top left; "
                     "set format x '10^{%%L}'; set format y '10^{%%L}'; "
                     "plot '%s' skip 1 u 2:3 w lp pt 7 t 'energy+gradient', "
                     "'' skip 1 u 2:4 w lp pt 5 t 'FIRE step', "
                     "'' skip 1 u 2:5 w lp pt 9 t 'Hessian assembly', "
                     "'' skip 1 u 2:7 w lp pt 11 t 'CHOLMOD factorisation', "
                     "'' skip 1 u 2:8 w lp pt 13 t 'Newton step', "
                     "x*3e-8 w l dt 2 lc 'gray' t 'N^1', x**1.5*2e-8 w l dt 3 lc 'black' "
                     "t 'N^{1.5}'\"",
                     plot, csv);
            if (system(cmd) != 0)
                fprintf(stderr, "scaling_bench: gnuplot failed; no plot\n");
        }
    }
    return 0;
}
