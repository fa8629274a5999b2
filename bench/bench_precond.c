/* Preconditioned relaxation against today's FIRE and L-BFGS, side by side in one run (issue 18):
 * ferro, striped and zigzag (4,4) arrays, eps = 0.1, at gamma = 18 and at 1.02 gamma_c (gamma_c
 * the zigzag pattern's threshold at R = 48, docs/performance.md; --gamma-c G), hexagonal domains
 * of radius R, from the patterns at dz = 0.1, nodes and cell to max |dE/dx| <= 1e-10, one thread.
 * Per run: evaluations, iterations, wall and CPU seconds of the run, the CPU seconds of making
 * the relaxer ("setup": for plbfgs and pfire building and factorising the preconditioner; a
 * relaxer is made once per model and run many times), the final max gradient and the energy
 * relative to FIRE's. Then the exponent p of evaluations ~ N^p per method and
 * state (least squares over the sizes). NLopt's L-BFGS runs up to R = 48 only, pfire up to 96
 * (run time).
 * --neb: the plain and the preconditioned elastic band (landscape.h PK_NEB_FIRE, PK_NEB_PFIRE) on
 * single flips instead (docs/landscape.md "The preconditioned band"); --refine adds Newton, the
 * escape and the proof of the climbing image.
 * Usage: bench_precond [--quick] [--sizes R,R,...] [--gamma-c G] | --small | --neb [--refine]
 *        [--sizes R,R,...]. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pucker/pucker.h"

#include "bench_util.h"
#include "util/threads_internal.h" /* OpenBLAS on one thread: a comparison per core */

#define EPS 0.1
#define DZ 0.1
#define TOL 1e-10
#define LBFGS_MAX_R 48
#define PFIRE_MAX_R 96     /* pfire: a P^-1 solve per step, ~250 steps: run time */
#define GAMMA_C_48 15.0556 /* pucker threshold --hex 48 --array 4,4 --eps 0.1 --pattern zigzag */
#define MAX_SIZES 8

static const char *states[3] = {"ferro", "striped", "zigzag"};
static const pk_method methods[4] = {PK_METHOD_FIRE, PK_METHOD_LBFGS, PK_METHOD_PLBFGS,
                                     PK_METHOD_PFIRE};

typedef struct {
    int ok;
    long evals, iters;
    double wall, cpu, setup, grad, energy;
} run_out;

static run_out run(const pk_model *m, const double *x0, pk_method method)
{
    run_out o;
    memset(&o, 0, sizeof o);
    size_t n = pk_model_n_dof(m);
    double *x = malloc(n * sizeof *x);
    memcpy(x, x0, n * sizeof *x);
    pk_relax_opts ro = pk_relax_opts_default();
    ro.method = method;
    ro.grad_tol = TOL;
    pk_err err;
    pk_relax_result res;
    /* the relaxer is made once and may run many times: its setup (for plbfgs and pfire the
     * preconditioner's assembly, CHOLMOD analysis and factorisation) is timed apart */
    double c0 = cpu_now();
    pk_relaxer *r = pk_precond_relaxer_create(m, &ro, NULL, &err);
    o.setup = cpu_now() - c0;
    int rc = PK_ENOMEM;
    if (r) {
        double c1 = cpu_now(), t1 = now();
        rc = pk_relaxer_run(r, x, &res, &err);
        o.cpu = cpu_now() - c1;
        o.wall = now() - t1;
        pk_relaxer_destroy(r);
    }
    if (rc != PK_OK) {
        fprintf(stderr, "bench_precond: %s: %s\n", pk_method_name(method), err.msg);
    } else {
        o.ok = res.converged;
        o.evals = res.evaluations;
        o.iters = res.iterations;
        o.grad = res.max_grad;
        o.energy = res.energy;
    }
    free(x);
    return o;
}

/* Small cells (--small): R = 8, 12, 16 (192, 432, 768 nodes, 16 impurities; zigzag needs R
 * divisible by 16, striped by 8), gamma = 18, where a
 * relaxation takes ~1 ms: each method's relaxer (made once) runs the same start repeatedly for at
 * least SMALL_CPU CPU seconds; the mean CPU time per relaxation. */
#define SMALL_CPU 0.3
static int small_cells(void)
{
    long Rs[3] = {8, 12, 16};
    const pk_method ms[3] = {PK_METHOD_FIRE, PK_METHOD_LBFGS, PK_METHOD_PLBFGS};
    printf("## Small cells: (4,4) arrays, gamma = 18, eps = %g, to max |dE/dx| <= %g, one thread; "
           "mean CPU per relaxation over >= %.1f CPU s of repeats of one relaxer. Load average "
           "%.2f.\n\n",
           EPS, TOL, SMALL_CPU, load_average());
    printf("| state | R | nodes | method | evals | runs | CPU ms / relaxation | setup CPU ms | "
           "/ lbfgs |\n|---|---:|---:|---|---:|---:|---:|---:|---:|\n");
    for (int ri = 0; ri < 3; ri++)
        for (int st = 0; st < 3; st++) {
            if ((st == 1 && Rs[ri] % 8) || (st == 2 && Rs[ri] % 16)) /* the pattern's period */
                continue;
            pk_model *m = bench_model(Rs[ri], EPS, 18.0);
            size_t n = pk_model_n_dof(m), ni = pk_model_n_impurities(m);
            double *x0 = malloc(n * sizeof *x0), *x = malloc(n * sizeof *x);
            signed char *sp = malloc(ni);
            pk_err err;
            pk_model_reference_state(m, x0);
            if (pk_spins_parse(m, states[st], sp, &err) != PK_OK) {
                fprintf(stderr, "bench_precond: %s\n", err.msg);
                return 1;
            }
            pk_spins_apply(m, sp, DZ, x0);
            double per_lbfgs = 0.0;
            for (int k = 0; k < 3; k++) {
                pk_relax_opts ro = pk_relax_opts_default();
                ro.method = ms[k];
                ro.grad_tol = TOL;
                double c0 = cpu_now();
                pk_relaxer *r = pk_precond_relaxer_create(m, &ro, NULL, &err);
                double setup = cpu_now() - c0;
                if (!r) {
                    fprintf(stderr, "bench_precond: %s\n", err.msg);
                    return 1;
                }
                pk_relax_result res;
                long runs = 0;
                c0 = cpu_now();
                do {
                    memcpy(x, x0, n * sizeof *x);
                    if (pk_relaxer_run(r, x, &res, &err) != PK_OK || !res.converged) {
                        fprintf(stderr, "bench_precond: small: %s did not converge\n",
                                pk_method_name(ms[k]));
                        return 1;
                    }
                    runs++;
                } while (cpu_now() - c0 < SMALL_CPU);
                double per = (cpu_now() - c0) / (double)runs;
                if (k == 1)
                    per_lbfgs = per;
                char ratio[32] = "";
                if (per_lbfgs > 0.0)
                    snprintf(ratio, sizeof ratio, "%.2f", per / per_lbfgs);
                printf("| %s | %ld | %zu | %s | %ld | %ld | %.3f | %.3f | %s |\n", states[st],
                       Rs[ri], pk_model_n_nodes(m), pk_method_name(ms[k]), res.evaluations, runs,
                       1e3 * per, 1e3 * setup, ratio);
                fflush(stdout);
                pk_relaxer_destroy(r);
            }
            free(x0);
            free(x);
            free(sp);
            pk_model_destroy(m);
        }
    return 0;
}

/* -- the band (--neb) -- */

#define NEB_GAMMA 40.0 /* tests/test_landscape.c's two-saddle case */

/* A proved minimum of pattern sp into x: FIRE to 1e-9, then Newton (as pucker path does), the
 * cell fixed when fix_cell. 0 on success. */
static int neb_endpoint(const pk_model *m, pk_hessian *h, const signed char *sp, int fix_cell,
                        double *x)
{
    pk_err err;
    pk_spins_apply(m, sp, DZ, x);
    pk_relax_opts ro = pk_relax_opts_default();
    ro.fix_cell = fix_cell;
    pk_relax_result rr;
    pk_newton_opts nwo = pk_newton_opts_default();
    nwo.fix_cell = fix_cell;
    pk_newton_result nwr;
    return pk_relax(m, x, &ro, &rr, &err) != PK_OK || !rr.converged ||
           pk_hessian_newton(h, x, &nwo, &nwr, &err) != PK_OK || !nwr.converged;
}

/* Fixed-cell bands from the striped and zigzag minima to the minimum with impurity 0 flipped,
 * both methods, one run each: band steps, evaluations, factorisations (the endpoints' proofs,
 * and with refine Newton and the saddle's), CPU of pk_neb_run. */
static int neb_bands(const long *sizes, int n_sizes, int refine)
{
    printf("## Elastic band, fire and pfire: (4,4) arrays, gamma = %g, eps = %g, fixed cell, "
           "impurity 0 flipped; refine %s. Load average at the start: %.2f.\n\n",
           NEB_GAMMA, EPS, refine ? "on" : "off", load_average());
    printf("| state | R | nodes | band | steps | evals | factorisations | CPU s | band max force "
           "| status | index | climbing image E |\n");
    printf("|---|---:|---:|---|---:|---:|---:|---:|---:|---|---:|---:|\n");
    int rc = 0;
    for (int si = 0; si < n_sizes; si++)
        for (int st = 1; st < 3; st++) {
            long R = sizes[si];
            if (st == 2 && R % 16)
                continue; /* zigzag needs R divisible by 16 */
            pk_model *m = bench_model(R, EPS, NEB_GAMMA);
            size_t n = pk_model_n_dof(m), ni = pk_model_n_impurities(m), nn = pk_model_n_nodes(m);
            double *xa = malloc(n * sizeof *xa), *xb = malloc(n * sizeof *xb);
            signed char *sp = malloc(ni + 1);
            pk_err err;
            pk_hessian *h = pk_hessian_create(m, &err);
            int bad = !xa || !xb || !sp || !h || pk_spins_parse(m, states[st], sp, &err) != PK_OK;
            if (!bad) {
                pk_model_reference_state(m, xa);
                bad = neb_endpoint(m, h, sp, 0, xa);
                pk_model_reference_state(m, xb);
                memcpy(xb + 3 * nn, xa + 3 * nn, 3 * sizeof *xb); /* the first one's cell */
                sp[0] = (signed char)-sp[0];
                bad = bad || neb_endpoint(m, h, sp, 1, xb);
            }
            for (int k = 0; k < 2 && !bad; k++) {
                pk_neb_opts no = pk_neb_opts_default();
                no.method = k ? PK_NEB_PFIRE : PK_NEB_FIRE;
                no.fix_cell = 1;
                no.refine = refine;
                pk_neb *b = pk_neb_create(m, &no, &err);
                pk_neb_result r;
                double c0 = cpu_now();
                if (!b || pk_neb_run(b, xa, xb, &r, &err) != PK_OK) {
                    printf("| %s | %ld | %zu | %s | FAILED: %s |\n", states[st], R, nn,
                           pk_neb_method_name(no.method), err.msg);
                    rc = 1;
                } else {
                    printf("| %s | %ld | %zu | %s | %ld | %ld | %ld | %.2f | %.1e | %s | %ld | "
                           "%.15g |\n",
                           states[st], R, nn, pk_neb_method_name(no.method), r.band_iterations,
                           r.evaluations, r.factorizations, cpu_now() - c0, r.band_max_force,
                           pk_landscape_status_name(r.status), r.saddle.index, r.saddle.energy);
                }
                fflush(stdout);
                pk_neb_destroy(b);
            }
            if (bad) {
                printf("| %s | %ld | %zu | endpoints failed |\n", states[st], R, nn);
                rc = 1;
            }
            pk_hessian_destroy(h);
            free(xa);
            free(xb);
            free(sp);
            pk_model_destroy(m);
        }
    printf("\nLoad average at the end: %.2f.\n", load_average());
    return rc;
}

int main(int argc, char **argv)
{
    long sizes[MAX_SIZES] = {32, 48, 96};
    int n_sizes = 3;
    double gamma_c = GAMMA_C_48;
    int neb = 0, refine = 0;
    for (int a = 1; a < argc; a++) {
        if (strcmp(argv[a], "--neb") == 0) {
            neb = 1;
        } else if (strcmp(argv[a], "--refine") == 0) {
            refine = 1;
        } else if (strcmp(argv[a], "--small") == 0) {
            pk_blas_threads_set(1);
            return small_cells();
        } else if (strcmp(argv[a], "--quick") == 0) {
            sizes[0] = 32, sizes[1] = 48, n_sizes = 2;
        } else if (strcmp(argv[a], "--sizes") == 0 && a + 1 < argc) {
            n_sizes = 0;
            for (char *s = argv[++a]; *s && n_sizes < MAX_SIZES;) {
                char *end;
                long R = strtol(s, &end, 10);
                if (end == s || R < 8 || R % 8) {
                    fprintf(stderr, "bench_precond: sizes must be multiples of 8 (zigzag: of "
                                    "16; it is skipped at the others)\n");
                    return 2;
                }
                sizes[n_sizes++] = R;
                s = *end == ',' ? end + 1 : end;
            }
        } else if (strcmp(argv[a], "--gamma-c") == 0 && a + 1 < argc) {
            gamma_c = strtod(argv[++a], NULL);
            if (!(gamma_c > 0.0)) {
                fprintf(stderr, "bench_precond: --gamma-c must be > 0\n");
                return 2;
            }
        } else {
            fprintf(stderr,
                    "usage: bench_precond [--quick] [--sizes R,R,...] [--gamma-c G] | --small "
                    "| --neb [--refine] [--sizes R,R,...]\n");
            return 2;
        }
    }
    pk_blas_threads_set(1);
    if (neb)
        return neb_bands(sizes, n_sizes, refine);
    double gammas[2] = {18.0, 1.02 * gamma_c};
    printf("## Preconditioned relaxation: (4,4) arrays, eps = %g, nodes and cell to max |dE/dx| "
           "<= %g, one thread (OpenBLAS too)\n\n",
           EPS, TOL);
    printf("Load average at the start: %.2f. s, CPU s: the run; setup CPU s: making the relaxer "
           "(plbfgs, pfire: the preconditioner's assembly, analysis and factorisation), once per "
           "model. rel dE: |E - E_fire| / E_fire. / fire: CPU of the run, and of run + setup, "
           "over FIRE's run.\n\n",
           load_average());
    printf("| gamma | state | R | nodes | method | evals | iters | s | CPU s | setup CPU s | max "
           "grad | rel dE | evals / fire | CPU / fire | CPU+setup / fire |\n");
    printf("|---:|---|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    static long evals[2][3][4][MAX_SIZES];
    static double nodes[MAX_SIZES];
    int rc = 0;
    for (int gi = 0; gi < 2; gi++)
        for (int si = 0; si < n_sizes; si++)
            for (int st = 0; st < 3; st++) {
                long R = sizes[si];
                if (st == 2 && R % 16)
                    continue;
                pk_model *m = bench_model(R, EPS, gammas[gi]);
                size_t n = pk_model_n_dof(m), ni = pk_model_n_impurities(m);
                nodes[si] = (double)pk_model_n_nodes(m);
                double *x0 = malloc(n * sizeof *x0);
                signed char *sp = malloc(ni);
                pk_err err;
                pk_model_reference_state(m, x0);
                if (pk_spins_parse(m, states[st], sp, &err) != PK_OK) {
                    fprintf(stderr, "bench_precond: %s\n", err.msg);
                    return 1;
                }
                pk_spins_apply(m, sp, DZ, x0);
                run_out fire = {0};
                for (int k = 0; k < 4; k++) {
                    evals[gi][st][k][si] = 0;
                    if ((methods[k] == PK_METHOD_LBFGS && R > LBFGS_MAX_R) ||
                        (methods[k] == PK_METHOD_PFIRE && R > PFIRE_MAX_R))
                        continue;
                    run_out o = run(m, x0, methods[k]);
                    if (k == 0)
                        fire = o;
                    if (!o.ok) {
                        printf("| %.4g | %s | %ld | %zu | %s | NOT CONVERGED |\n", gammas[gi],
                               states[st], R, pk_model_n_nodes(m), pk_method_name(methods[k]));
                        rc = 1;
                        continue;
                    }
                    evals[gi][st][k][si] = o.evals;
                    double rel = fabs(o.energy - fire.energy) / fabs(fire.energy);
                    printf("| %.4g | %s | %ld | %zu | %s | %ld | %ld | %.3f | %.3f | %.3f | %.1e | "
                           "%.1e | %.3f | %.2f | %.2f |\n",
                           gammas[gi], states[st], R, pk_model_n_nodes(m),
                           pk_method_name(methods[k]), o.evals, o.iters, o.wall, o.cpu, o.setup,
                           o.grad, rel, (double)o.evals / (double)fire.evals, o.cpu / fire.cpu,
                           (o.cpu + o.setup) / fire.cpu);
                    fflush(stdout);
                }
                free(x0);
                free(sp);
                pk_model_destroy(m);
            }
    printf("\nExponent p of evaluations ~ N^p (least squares over R = ");
    for (int si = 0; si < n_sizes; si++)
        printf("%s%ld", si ? ", " : "", sizes[si]);
    printf("):\n\n| gamma | state | fire | plbfgs | pfire |\n|---:|---|---:|---:|---:|\n");
    for (int gi = 0; gi < 2; gi++)
        for (int st = 0; st < 3; st++) {
            printf("| %.4g | %s |", gammas[gi], states[st]);
            int ks[3] = {0, 2, 3};
            for (int q = 0; q < 3; q++) {
                double sx = 0, sy = 0, sxx = 0, sxy = 0;
                int c = 0;
                for (int si = 0; si < n_sizes; si++) {
                    long e = evals[gi][st][ks[q]][si];
                    if (e <= 0)
                        continue;
                    double lx = log(nodes[si]), ly = log((double)e);
                    sx += lx, sy += ly, sxx += lx * lx, sxy += lx * ly, c++;
                }
                if (c >= 2)
                    printf(" %.3f |", (c * sxy - sx * sy) / (c * sxx - sx * sx));
                else
                    printf(" - |");
            }
            printf("\n");
        }
    printf("\nLoad average at the end: %.2f.\n", load_average());
    return rc;
}
