/* Core benchmark: cost of one energy+gradient evaluation per node for hexagonal domains of radius
 * R = 16 .. 384 (triangular host, (4,4) array, a buckled state) with the reference kernel and the
 * row kernel on one and two threads, the fitted exponent of cost vs N, the kernel's flop rate,
 * memory per node, and the time and evaluation count to relax a ferromagnetic (4,4) array at
 * gamma = 18, eps = 0.1 to max gradient 1e-10 with FIRE and with L-BFGS. Times are wall-clock
 * minima of repeated batches (the least disturbed by other load on the machine). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "pucker/pucker.h"

#include "bench_util.h"
#include "mechanics/energy_internal.h"

static void print_load(const char *when)
{
    printf("Load average %s: %.2f on %ld cores (other processes compete for the cores when this "
           "exceeds 1).\n\n",
           when, load_average(), sysconf(_SC_NPROCESSORS_ONLN));
}

static long rss_kib(void)
{
    FILE *f = fopen("/proc/self/status", "r");
    char line[256];
    long v = -1;
    while (f && fgets(line, sizeof line, f))
        if (strncmp(line, "VmRSS:", 6) == 0)
            v = strtol(line + 6, NULL, 10);
    if (f)
        fclose(f);
    return v;
}

/* Arithmetic of the row kernel per node (src/mechanics/energy_rows.c; three bonds, two faces, three
 * hinges per node): displacements 14, face normals 54, strip terms 233 (the edge virial included),
 * carries and row sums 21 flops, plus five square roots and five divisions (counted as one flop
 * each). */
#define ROW_FLOPS_PER_NODE 332.0
/* Main-memory traffic per node once the mesh is larger than the caches: x read (24 B), gradient
 * written (24 B, plus 24 B read for ownership), rest lengths read (24 B); row buffers stay in L2.
 */
#define ROW_BYTES_PER_NODE 96.0

typedef double (*eval_fn)(pk_evaluator *, const double *, double *, pk_energy_parts *);

/* Minimum over 40 batches of about 2 ms each of the wall time per evaluation: on a shared machine
 * short batches are the likeliest to run undisturbed. *cpu receives the same minimum of the
 * process CPU time per evaluation (meaningful for one-thread runs: immune to time sharing). */
static double time_eval(pk_evaluator *ev, eval_fn f, const double *x, double *g, size_t nn,
                        double ns_guess, double *cpu)
{
    int reps = (int)(2e6 / (ns_guess * (double)nn)) + 1;
    double best = INFINITY, best_cpu = INFINITY;
    f(ev, x, g, NULL); /* warm up: page faults, thread start */
    for (int k = 0; k < 40; k++) {
        double t0 = now(), c0 = cpu_now();
        for (int r = 0; r < reps; r++)
            f(ev, x, g, NULL);
        double t = (now() - t0) / reps, c = (cpu_now() - c0) / reps;
        best = t < best ? t : best;
        best_cpu = c < best_cpu ? c : best_cpu;
    }
    if (cpu)
        *cpu = best_cpu;
    return best;
}

static double fit_n[8], fit_t[8], fit_c[8];
static int n_fit;

static void bench_eval(long R)
{
    long rss0 = rss_kib();
    pk_model *m = bench_model(R, 0.1, 18.0);
    size_t n = pk_model_n_dof(m), nn = pk_model_n_nodes(m);
    double *x = malloc(n * sizeof *x), *g = malloc(n * sizeof *g);
    pk_model_reference_state(m, x);
    unsigned long s = 12345;
    for (size_t i = 0; i < nn; i++) { /* a rough, buckled state */
        s = s * 6364136223846793005UL + 1442695040888963407UL;
        x[3 * i + 2] = 0.3 * ((double)(s >> 11) / 9007199254740992.0 - 0.5);
    }
    pk_err err;
    pk_evaluator *ev = pk_evaluator_create(m, &err);
    if (!ev) {
        fprintf(stderr, "bench: %s\n", err.msg);
        exit(1);
    }
    memset(g, 0, n * sizeof *g);
    long rss1 = rss_kib();
    double c1;
    double t_ref = time_eval(ev, pk_energy_eval_reference, x, g, nn, 60.0, NULL);
    double t1 = time_eval(ev, pk_energy_eval, x, g, nn, 10.0, &c1);
    double t2 = NAN;
    if (pk_evaluator_set_threads(ev, 2, &err) == PK_OK)
        t2 = time_eval(ev, pk_energy_eval, x, g, nn, 6.0, NULL);
    double ns1 = t1 * 1e9 / (double)nn;
    printf("| %4ld | %7zu | %9s | %7.1f | %7.2f | %7.2f | %9.2f | %7.2f | %5.1f | %7.1f | %5.1f | "
           "%6.0f |\n",
           R, nn, pk_evaluator_kernel(ev), t1 * 1e6, t_ref * 1e9 / (double)nn, ns1,
           c1 * 1e9 / (double)nn, t2 * 1e9 / (double)nn, t_ref / t1, ROW_FLOPS_PER_NODE / ns1,
           ROW_BYTES_PER_NODE / ns1,
           rss1 >= 0 && rss0 >= 0 ? (double)(rss1 - rss0) * 1024.0 / (double)nn : NAN);
    fflush(stdout);
    fit_n[n_fit] = (double)nn;
    fit_c[n_fit] = c1;
    fit_t[n_fit++] = t1;
    pk_evaluator_destroy(ev);
    pk_model_destroy(m);
    free(x);
    free(g);
}

/* Least-squares slope of log t against log N. */
static double fit_exponent(const double *fit_y)
{
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (int i = 0; i < n_fit; i++) {
        double a = log(fit_n[i]), b = log(fit_y[i]);
        sx += a, sy += b, sxx += a * a, sxy += a * b;
    }
    return (n_fit * sxy - sx * sy) / (n_fit * sxx - sx * sx);
}

static void bench_relax(long R, pk_method method)
{
    pk_model *m = bench_model(R, 0.1, 18.0);
    size_t n = pk_model_n_dof(m), ni = pk_model_n_impurities(m);
    double *x = malloc(n * sizeof *x);
    signed char *sp = malloc(ni);
    memset(sp, 1, ni);
    pk_model_reference_state(m, x);
    pk_spins_apply(m, sp, 0.1, x);
    pk_relax_opts o = pk_relax_opts_default();
    o.method = method;
    o.grad_tol = 1e-10;
    pk_relax_result res;
    pk_err err;
    if (pk_relax(m, x, &o, &res, &err) != PK_OK) {
        fprintf(stderr, "bench: %s\n", err.msg);
        exit(1);
    }
    pk_ws_cells *ws = pk_ws_cells_create(m, &err);
    pk_observables obs;
    pk_observe(m, ws, x, &obs, NULL, NULL, NULL, &err);
    printf("| %4ld | %-6s | %-10s | %7ld | %8.3f | %9.2e | %.12f | %.4f |\n", R,
           pk_method_name(method), pk_stop_name(res.stop), res.evaluations, res.seconds,
           res.max_grad, res.energy, obs.rms_height);
    pk_ws_cells_destroy(ws);
    pk_model_destroy(m);
    free(x);
    free(sp);
}

int main(int argc, char **argv)
{
    int quick = argc > 1 && strcmp(argv[1], "--quick") == 0;
    long sizes[5] = {16, 48, 96, 192, 384};
    int n_sizes = quick ? 2 : 5;
    printf("## Energy + gradient evaluation (triangular host, (4,4) array, buckled state)\n\n");
    printf("ns/node: reference kernel (mesh walk), row kernel on 1 and 2 threads; GFlop/s and "
           "GB/s of the 1-thread row kernel at %.0f flops and %.0f bytes per node.\n\n",
           ROW_FLOPS_PER_NODE, ROW_BYTES_PER_NODE);
    printf("Wall-clock minima over 40 short batches; \"1 thr CPU\" is the process CPU time per "
           "evaluation.\n\n");
    print_load("at the start");
    printf("|    R |   nodes | kernel    | us/eval | ref     | 1 thr   | 1 thr CPU | 2 thr   | "
           "x ref | GFlop/s | GB/s | B/node |\n");
    printf("|-----:|--------:|-----------|--------:|--------:|--------:|----------:|--------:|"
           "------:|--------:|-----:|-------:|\n");
    for (int i = 0; i < n_sizes; i++)
        bench_eval(sizes[i]);
    printf("\n");
    print_load("after the evaluations");
    printf("Cost per evaluation ~ N^%.3f (wall), N^%.3f (CPU) (1 thread, least squares over R = "
           "%ld..%ld)\n",
           fit_exponent(fit_t), fit_exponent(fit_c), sizes[0], sizes[n_sizes - 1]);
    printf("\n## Relax a ferromagnetic (4,4) array, gamma = 18, eps = 0.1, to max gradient "
           "1e-10\n\n");
    printf(
        "|    R | method | stop       |   evals |  seconds |  max grad | energy | rms height |\n");
    printf(
        "|-----:|--------|------------|--------:|---------:|----------:|-------:|-----------:|\n");
    for (int i = 0; i < (quick ? 2 : 4); i++) {
        bench_relax(sizes[i], PK_METHOD_FIRE);
        if (sizes[i] <= 96)
            bench_relax(sizes[i], PK_METHOD_LBFGS);
    }
    return 0;
}
