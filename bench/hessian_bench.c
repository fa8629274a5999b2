/* Hessian benchmark (docs/hessian.md, minimum proof of paper Sec. III): for hexagonal domains of
 * radius R = 48 and 96 (--quick: 16 and 48), triangular host, (4,4) array, gamma = 18, eps = 0.1
 * (the systems of bench_core.c). Part 1: FIRE to 1e-9, one Hessian assembly, CHOLMOD's symbolic
 * analysis and numeric factorisation, the minimum test and a Newton polish. Part 2: the cost of
 * the minimum proof (pk_hessian_check without eigenvalues, analysis reused from a previous state
 * of the same cell) against a bare CHOLMOD analysis + factorisation of the same matrix. Part 3
 * (--saddle: only this part): the proved index of the flat saddle of the same cell and the cost of
 * pk_hessian_factor / pk_hessian_solve on it (docs/hessian.md, Exact inertia). */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <cholmod.h>

#include "pucker/pucker.h"
#include "stability/hessian_internal.h"
#include "util/threads_internal.h"

#include "bench_util.h"

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static void die(const char *what, const pk_err *err)
{
    fprintf(stderr, "hessian_bench: %s: %s\n", what, err->msg);
    exit(1);
}

static void bench(long R)
{
    pk_err err = {0, ""};
    pk_model *m = bench_model(R, 0.1, 18.0);
    size_t n = pk_model_n_dof(m), ni = pk_model_n_impurities(m);
    double *x = malloc(n * sizeof *x), *x0 = malloc(n * sizeof *x0);
    signed char *up = malloc(ni);
    if (!x || !x0 || !up)
        exit(1);
    memset(up, 1, ni);
    pk_model_reference_state(m, x);
    pk_spins_apply(m, up, 0.1, x);
    pk_relax_opts ro = pk_relax_opts_default();
    pk_relax_result rr;
    if (pk_relax(m, x, &ro, &rr, &err) != PK_OK)
        die("relax", &err);
    memcpy(x0, x, n * sizeof *x);

    double t0 = now();
    pk_hessian *h = pk_hessian_create(m, &err);
    if (!h)
        die("hessian", &err);
    double t_create = now() - t0;
    pk_hessian_opts o = pk_hessian_opts_default();
    enum { REP = 5 };
    double ta[REP];
    for (int k = 0; k < REP; k++) {
        t0 = now();
        if (pk_hessian_assemble(h, x, &o, &err) != PK_OK)
            die("assemble", &err);
        ta[k] = now() - t0;
    }
    qsort(ta, REP, sizeof *ta, cmp_double);
    /* the first check includes the symbolic analysis; later ones factorise only */
    o.n_eigen = 0;
    pk_hessian_result hr;
    if (pk_hessian_check(h, x, &o, &hr, NULL, NULL, &err) != PK_OK)
        die("check", &err);
    double t_first = hr.seconds_factor;
    double tf[3];
    for (int k = 0; k < 3; k++) {
        if (pk_hessian_check(h, x, &o, &hr, NULL, NULL, &err) != PK_OK)
            die("check", &err);
        tf[k] = hr.seconds_factor;
    }
    qsort(tf, 3, sizeof *tf, cmp_double);
    o = pk_hessian_opts_default();
    t0 = now();
    if (pk_hessian_check(h, x, &o, &hr, NULL, NULL, &err) != PK_OK)
        die("check", &err);
    double t_check = now() - t0;

    pk_newton_opts no = pk_newton_opts_default();
    pk_newton_result nr;
    if (pk_hessian_newton(h, x, &no, &nr, &err) != PK_OK)
        die("newton", &err);

    printf("| %4ld | %6zu | %7zu | %8zu | %9zu | %7.3f | %6.3f | %6.3f | %6.3f | %6.3f | %s, %ld "
           "| %5.2f | %d | %s | %5.2f | %.1e / %.1e |\n",
           R, pk_model_n_nodes(m), n, pk_hessian_nnz(h), pk_hessian_factor_nnz(h), rr.seconds,
           t_create, ta[REP / 2], t_first, tf[1], hr.is_minimum ? "min" : "saddle", hr.index,
           t_check, nr.iterations, pk_stop_name(nr.stop), nr.seconds, nr.max_grad_nodes,
           nr.max_grad_cell);
    fflush(stdout);
    pk_hessian_destroy(h);
    pk_model_destroy(m);
    free(x);
    free(x0);
    free(up);
}

/* -- part 2: the minimum proof against a bare CHOLMOD factorisation of the same matrix -- */

static const char *ordering_name(int o)
{
    switch (o) {
    case CHOLMOD_NATURAL:
        return "natural";
    case CHOLMOD_AMD:
        return "AMD";
    case CHOLMOD_METIS:
        return "METIS";
    case CHOLMOD_NESDIS:
        return "NESDIS";
    case CHOLMOD_COLAMD:
        return "COLAMD";
    default:
        return "?";
    }
}

typedef struct {
    cholmod_common cc;
    cholmod_factor *L;
    double t_analyze, fl, lnz;
    int ordering, is_super;
} bare_solver;

/* CHOLMOD at its defaults except the ordering (-1: its default strategy); the analysis once. */
static void bare_start(bare_solver *b, cholmod_sparse *A, int ordering)
{
    memset(b, 0, sizeof *b);
    cholmod_l_start(&b->cc);
    b->cc.print = 0;
    if (ordering >= 0) {
        b->cc.nmethods = 1;
        b->cc.method[0].ordering = ordering;
    }
    double t0 = now();
    b->L = cholmod_l_analyze(A, &b->cc);
    b->t_analyze = now() - t0;
    if (!b->L) {
        fprintf(stderr, "hessian_bench: cholmod_l_analyze failed (status %d)\n", b->cc.status);
        exit(1);
    }
    b->fl = b->cc.fl;
    b->lnz = b->cc.lnz;
    b->ordering = b->L->ordering;
    b->is_super = b->L->is_super;
}

/* One numeric factorisation; omp_off: CHOLMOD's OpenMP loops disabled as src/stability/chol.c
 * does. */
static void bare_factor(bare_solver *b, cholmod_sparse *A, int omp_off, double *wall, double *cpu)
{
    int lv = omp_off ? pk_omp_levels_off() : 0;
    double t0 = now(), c0 = cpu_now();
    cholmod_l_factorize(A, b->L, &b->cc);
    *cpu = cpu_now() - c0;
    *wall = now() - t0;
    if (omp_off)
        pk_omp_levels_restore(lv);
    if (b->cc.status != CHOLMOD_OK) {
        fprintf(stderr, "hessian_bench: bare factorisation: status %d\n", b->cc.status);
        exit(1);
    }
}

static void bare_finish(bare_solver *b)
{
    cholmod_l_free_factor(&b->L, &b->cc);
    cholmod_l_finish(&b->cc);
}

static double median(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

static double minimum(const double *v, int n)
{
    double m = v[0];
    for (int k = 1; k < n; k++)
        m = fmin(m, v[k]);
    return m;
}

static void relax_pattern(const pk_model *m, const char *pattern, double tol, double *x)
{
    pk_err err = {0, ""};
    size_t ni = pk_model_n_impurities(m);
    signed char *sp = malloc(ni);
    if (!sp || pk_spins_parse(m, pattern, sp, &err) != PK_OK)
        die("pattern", &err);
    pk_model_reference_state(m, x);
    pk_spins_apply(m, sp, 0.1, x);
    pk_relax_opts ro = pk_relax_opts_default();
    ro.grad_tol = tol;
    pk_relax_result rr;
    if (pk_relax(m, x, &ro, &rr, &err) != PK_OK || !rr.converged)
        die("relax", &err);
    free(sp);
}

static void proof_cost(long R, const int *threads, int n_threads)
{
    enum { REP = 3 };
    pk_err err = {0, ""};
    pk_model *m = bench_model(R, 0.1, 18.0);
    size_t n = pk_model_n_dof(m), n3 = 3 * pk_model_n_nodes(m);
    double *x1 = malloc(n * sizeof *x1), *x2 = malloc(n * sizeof *x2);
    if (!x1 || !x2)
        exit(1);
    /* two states of the same cell: the analysis done for the first serves the second */
    relax_pattern(m, "up", 1e-9, x1);
    relax_pattern(m, "striped", 1e-9, x2);
    pk_hessian *h = pk_hessian_create(m, &err);
    if (!h)
        die("hessian", &err);
    pk_hessian_opts o = pk_hessian_opts_default();
    o.n_eigen = 0; /* the proof: Cholesky of the reduced Hessian and its strain border */
    pk_hessian_result hr;
    char orderings[4][128] = {"", "", "", ""};
    double t0 = now();
    if (pk_hessian_check(h, x1, &o, &hr, NULL, NULL, &err) != PK_OK)
        die("check", &err);
    double t_first = now() - t0;
    int min1 = hr.is_minimum;

    /* the same matrix for the bare runs */
    size_t nnz = pk_hessian_nnz(h);
    if (pk_hessian_check(h, x2, &o, &hr, NULL, NULL, &err) != PK_OK)
        die("check", &err);
    cholmod_common cc;
    cholmod_l_start(&cc);
    cc.print = 0;
    cholmod_sparse *A = cholmod_l_allocate_sparse(n3, n3, nnz, 1, 1, 1, CHOLMOD_REAL, &cc);
    size_t *colp = malloc((n3 + 1) * sizeof *colp), *rowi = malloc(nnz * sizeof *rowi);
    if (!A || !colp || !rowi)
        exit(1);
    if (pk_hessian_node_block(h, 1, o.fixed_node, colp, rowi, A->x, &err) != PK_OK)
        die("node block", &err);
    SuiteSparse_long *ap = A->p, *ai = A->i;
    for (size_t j = 0; j <= n3; j++)
        ap[j] = (SuiteSparse_long)colp[j];
    for (size_t k = 0; k < nnz; k++)
        ai[k] = (SuiteSparse_long)rowi[k];

    bare_solver bd;
    bare_start(&bd, A, -1);
    enum { R5 = 5 };
    for (int t = 0; t < n_threads; t++) {
        pk_blas_threads_set(threads[t]);
        /* interleaved rounds, so that all three see the same load */
        double pw[R5], pc[R5], pa[R5], dw[R5], dc[R5], sw[R5], sc[R5];
        int min2 = 1;
        for (int k = 0; k < R5; k++) {
            t0 = now();
            double c0 = cpu_now();
            if (pk_hessian_check(h, x2, &o, &hr, NULL, NULL, &err) != PK_OK)
                die("check", &err);
            pc[k] = cpu_now() - c0;
            pw[k] = now() - t0;
            pa[k] = hr.seconds_assemble;
            min2 = min2 && hr.is_minimum;
            bare_factor(&bd, A, 0, &dw[k], &dc[k]);
            bare_factor(&bd, A, 1, &sw[k], &sc[k]);
        }
        double pw_min = minimum(pw, R5), dw_min = minimum(dw, R5), sw_min = minimum(sw, R5);
        double mp = median(pw, R5), mpc = median(pc, R5), md = median(dw, R5), mdc = median(dc, R5),
               ms = median(sw, R5), msc = median(sc, R5);
        printf(
            "| %3ld | %d | %s/%s | %5.2f | %5.3f | %5.2f (%5.2f) | %5.2f | %5.2f (%5.2f) | %5.2f "
            "| %5.2f (%5.2f) | %5.2f | %4.2f | %4.2f | %4.2f |\n",
            R, threads[t], min1 ? "min" : "saddle", min2 ? "min" : "saddle", t_first,
            median(pa, R5), mp, pw_min, mpc, md, dw_min, mdc, ms, sw_min, msc, mp / md, mp / ms,
            mpc / msc);
        fflush(stdout);
        t_first = NAN; /* the first check's analysis happened once */
    }
    /* the orderings CHOLMOD can choose from, on the same matrix (OpenBLAS 1 thread, OpenMP
     * off; one factorisation each, after the analysis) */
    pk_blas_threads_set(1);
    static const int ord[3] = {CHOLMOD_METIS, CHOLMOD_AMD, CHOLMOD_NESDIS};
    for (int v = 0; v < 4; v++) {
        bare_solver bv;
        double w, cpu;
        bare_start(&bv, A, v == 0 ? -1 : ord[v - 1]);
        bare_factor(&bv, A, 1, &w, &cpu);
        snprintf(orderings[v] + strlen(orderings[v]), sizeof orderings[v] - strlen(orderings[v]),
                 " %s%s: %.2f / %.2f / %.1fM / %.1f |", v == 0 ? "default = " : "",
                 ordering_name(bv.ordering), bv.t_analyze, w, bv.lnz / 1e6, bv.fl / 1e9);
        bare_finish(&bv);
    }
    printf(
        "|  |  | orderings, R = %ld: analysis s / first factorisation s (allocates L) / nnz(L) / "
        "GFlop: |%s%s%s%s\n",
        R, orderings[0], orderings[1], orderings[2], orderings[3]);
    bare_finish(&bd);
    pk_blas_threads_set(2);
    free(colp);
    free(rowi);
    cholmod_l_free_sparse(&A, &cc);
    cholmod_l_finish(&cc);
    pk_hessian_destroy(h);
    pk_model_destroy(m);
    free(x1);
    free(x2);
}

/* -- part 3: a proved saddle, and the factorisation a saddle search uses -- */

static void saddle_cost(long R)
{
    pk_err err = {0, ""};
    pk_model *m = bench_model(R, 0.1, 18.0);
    size_t n = pk_model_n_dof(m);
    double *x = malloc(n * sizeof *x), *mode = malloc(n * sizeof *mode);
    double *rhs = malloc(n * sizeof *rhs), *sol = malloc(n * sizeof *sol);
    if (!x || !mode || !rhs || !sol)
        exit(1);
    /* the flat state, stationary in 3D by symmetry, above its threshold (15.02 at R = 48) */
    pk_model_reference_state(m, x);
    pk_relax_opts ro = pk_relax_opts_default();
    ro.flat = 1;
    pk_relax_result rr;
    if (pk_relax(m, x, &ro, &rr, &err) != PK_OK)
        die("relax", &err);
    pk_hessian *h = pk_hessian_create(m, &err);
    if (!h)
        die("hessian", &err);
    pk_newton_opts no = pk_newton_opts_default();
    no.flat = 1;
    pk_newton_result nr;
    if (pk_hessian_newton(h, x, &no, &nr, &err) != PK_OK)
        die("newton", &err);
    pk_hessian_opts o = pk_hessian_opts_default();
    pk_hessian_result hr;
    double t0 = now();
    if (pk_hessian_check(h, x, &o, &hr, mode, NULL, &err) != PK_OK)
        die("check", &err);
    double t_check = now() - t0;
    /* the factorisation of a saddle search: the lowest mode as the hint, then without hints */
    pk_hessian_inertia in1, in0;
    t0 = now();
    int rc = pk_hessian_factor(h, x, &o, mode, 1, &in1, &err);
    double t_hint = now() - t0;
    if (rc != PK_OK && rc != PK_ENUMERIC)
        die("factor", &err);
    uint64_t st = 0x2545F4914F6CDD1DULL;
    for (size_t i = 0; i < n; i++) {
        st ^= st << 13;
        st ^= st >> 7;
        st ^= st << 17;
        rhs[i] = (double)(st >> 11) / 9007199254740992.0 - 0.5;
    }
    enum { RS = 5 };
    double ts[RS];
    for (int k = 0; k < RS; k++) {
        t0 = now();
        if (pk_hessian_solve(h, rhs, sol, &err) != PK_OK)
            die("solve", &err);
        ts[k] = now() - t0;
    }
    qsort(ts, RS, sizeof *ts, cmp_double);
    t0 = now();
    rc = pk_hessian_factor(h, x, &o, NULL, 0, &in0, &err);
    double t_nohint = now() - t0;
    if (rc != PK_OK && rc != PK_ENUMERIC)
        die("factor", &err);
    printf("| %3ld | %6zu | %ld%s | %ld | %.3g | %5.2f (%ld) | %ld%s, %ld | %5.2f (%ld) | %5.3f | "
           "%ld%s, %ld | %5.2f (%ld) |\n",
           R, pk_model_n_nodes(m), hr.index, hr.index_exact ? " proved" : " estimate",
           hr.n_eigen > 0 ? (long)(hr.eigen[0] < 0) : 0L, hr.n_eigen > 0 ? hr.eigen[0] : NAN,
           t_check, hr.factorizations, in1.n_negative, in1.is_exact ? " proved" : " estimate",
           in1.n_border, t_hint, in1.factorizations, ts[RS / 2], in0.n_negative,
           in0.is_exact ? " proved" : " estimate", in0.n_border, t_nohint, in0.factorizations);
    fflush(stdout);
    pk_hessian_destroy(h);
    pk_model_destroy(m);
    free(x);
    free(mode);
    free(rhs);
    free(sol);
}

static void saddle_table(const long *radii, int n_radii)
{
    printf("\nThe flat state of the same cells (a saddle above the threshold): pk_hessian_check "
           "(proof attempt, 3 eigenvalues, the index by the bordered factorisation), then "
           "pk_hessian_factor with the check's lowest mode as the hint, pk_hessian_solve (median "
           "of 5) and pk_hessian_factor without hints. Seconds (factorisations).\n\n");
    printf("|   R |  nodes | index | negative among the Lanczos values | lowest eigenvalue | "
           "check s | factor with hint: index, border | its s | solve s | factor without "
           "hints: index, border | its s |\n");
    printf("|---:|---:|---|---:|---:|---:|---|---:|---:|---|---:|\n");
    for (int i = 0; i < n_radii; i++)
        saddle_cost(radii[i]);
}

int main(int argc, char **argv)
{
    int quick = 0, saddle_only = 0;
    for (int a = 1; a < argc; a++) {
        if (strcmp(argv[a], "--quick") == 0)
            quick = 1;
        else if (strcmp(argv[a], "--saddle") == 0)
            saddle_only = 1;
    }
    long radii[2] = {48, 96};
    if (quick)
        radii[0] = 16, radii[1] = 48;
    if (saddle_only) {
        saddle_table(radii, 2);
        return 0;
    }
    printf(
        "Triangular host, (4,4) array, ferromagnetic state, gamma = 18, eps = 0.1; FIRE to 1e-9,\n"
        "then the Hessian of the FIRE state and a Newton polish of it to 1e-12.\n\n");
    printf("|    R |  nodes |   n_dof | nnz(A) | nnz(L) | FIRE s | create s | assembly s | "
           "analysis+factor s | factor s | test | test s (3 eigen) | Newton steps | stop | Newton "
           "s | max grad nodes / cell |\n");
    printf("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|---|---:|---|\n");
    for (int i = 0; i < 2; i++)
        bench(radii[i]);

    printf(
        "\nThe minimum proof: pk_hessian_check without eigenvalues (assembly, fixed node, "
        "supernodal LL^T of the node block, strain border by a Schur complement) of the striped "
        "state, after a first check of the ferromagnetic state of the same cell did the symbolic "
        "analysis; against a bare cholmod_l_factorize of the same reduced node block, analysed "
        "once with CHOLMOD's defaults, run as compiled (OpenMP loops on) and with its OpenMP loops "
        "off as pucker runs it. Five interleaved rounds: median (minimum); CPU is process CPU "
        "time, all threads. Load average %.2f at the start.\n\n",
        load_average());
    printf("|   R | BLAS thr | states | 1st check s | assembly s | proof s | proof CPU s | bare s "
           "| bare CPU s | bare, OpenMP off s | its CPU s | proof / bare | proof / bare (OpenMP "
           "off) | CPU ratio (off) |\n");
    printf("|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    static const int threads[2] = {1, 2};
    for (int i = 0; i < 2; i++)
        proof_cost(radii[i], threads, 2);
    saddle_table(radii, 2);
    printf("\nLoad average %.2f at the end.\n", load_average());
    return 0;
}
