/* Side-by-side benchmark against LAMMPS on the same membrane (paper Eq. (discen)): ferromagnetic,
 * striped and zigzag (4,4) arrays on hexagonal domains, gamma = 18, eps = 0.1. pucker relaxes
 * nodes and cell (FIRE, and the preconditioned plbfgs and pfire) to max gradient 1e-10; this
 * program then writes the same membrane as a
 * LAMMPS data file (one bond type per rest length, bond_style harmonic with K = k/2, one
 * dihedral_style harmonic term per edge with E = kt (1 - n_a.n_b), the periodic cell as a
 * triclinic box) and input scripts, runs LAMMPS to max force 1e-8 three ways: fire and cg in
 * pucker's relaxed cell (LAMMPS' fire cannot relax the box), and the tension-free problem itself
 * by alternating fixed-cell fire with cg box/relax steps, checks that both codes reach the same
 * energy (relative 1e-9) and only then prints the times. A second table: the zigzag array near
 * its buckling threshold (gamma = 1.02 gamma_c, R = 48, gamma_c the pattern threshold measured
 * here), pucker by FIRE + Newton and by FIRE alone against the same three LAMMPS runs, capped.
 * --gamma G runs the first table at gamma = G instead (e.g. 1.02 gamma_c for all three states).
 * Usage: bench_lammps [--quick] [--lmp PATH] [--near-only | --no-near] [--no-box] [--gamma-c G]
 *                     [--gamma G]. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "pucker/pucker.h"

#include "bench_util.h"
#include "lammps_data.h"
#include "util/threads_internal.h" /* OpenBLAS threads: one, for a comparison per core with LAMMPS */

#define WORKDIR "build/lammps"
#define GAMMA 18.0
#define EPS 0.1
#define DZ 0.1             /* initial height of the impurities, +-DZ by the spin pattern */
#define PK_TOL 1e-10       /* pucker: max |dE/dx|, nodes and cell */
#define PK_REPEAT 3        /* pucker runs per case and thread count: the fastest is shown */
#define LMP_TOL 1e-8       /* LAMMPS: max force component (min_modify norm inf) */
#define LMP_BOX_ITER 100   /* tension-free scheme: cg iterations per box/relax step */
#define LMP_MAX_CYCLES 300 /* tension-free scheme: at most this many fire + box cycles */
#define LMP_BOX_MAX_R 48   /* tension-free scheme only up to this R (run time) */
#define MATCH_RTOL 1e-9    /* both must reach the same energy to this relative precision */
#define LMP_DT                                                                                     \
    0.05 /* LAMMPS time step (lj units, unit masses), about pucker's auto FIRE                     \
            step 0.05/sqrt(k + kt) and LAMMPS' best of those tried at R = 48                       \
            (fire evaluations, ferro / zigzag: dt 0.005: 701 / 3545, 0.02:                         \
            521 / 715, 0.05: 287 / 557, 0.1: 943 / 9345) */

typedef enum { ST_FERRO, ST_STRIPED, ST_ZIGZAG } state_kind;
static const char *state_name[3] = {"ferro", "striped", "zigzag"};

static long fmod_pos(long a, long n)
{
    long r = a % n;
    return r < 0 ? r + n : r;
}

/* The initial pattern in the impurity order of model.h (impurity u*nv + v at u*b1 + v*b2):
 * striped s = (-1)^v, zigzag s = (-1)^(u - floor(v/2)) (the states of ISING-STATES.md). */
static void pattern(const pk_model *m, state_kind st, signed char *sp)
{
    long b[4], nu, nv;
    pk_model_array_shape(m, b, &nu, &nv);
    for (long u = 0; u < nu; u++)
        for (long v = 0; v < nv; v++) {
            long e = st == ST_FERRO ? 0 : st == ST_STRIPED ? v : u - (v - fmod_pos(v, 2)) / 2;
            sp[u * nv + v] = fmod_pos(e, 2) == 0 ? 1 : -1;
        }
}

/* -- finding and running LAMMPS -- */

typedef struct {
    int ok;
    double energy, fmax, wmax, seconds, cpu_seconds;
    long iterations, evaluations, cycles;
    int capped; /* the tension-free scheme ran out of cycles or time */
    char stop[128];
} lmp_result;

/* Read what the run printed: our print lines, and the minimisers' statistics and loop times,
 * summed over all the minimisations of the run (one, or the cycles of the tension-free scheme). */
static lmp_result parse_log(const char *log)
{
    lmp_result r;
    memset(&r, 0, sizeof r);
    FILE *f = fopen(log, "r");
    if (!f)
        return r;
    char line[1024];
    int have_e = 0, have_f = 0, have_t = 0, have_n = 0;
    double loop = 0.0, cpu_s = 0.0, pct, w[3];
    long it, ev;
    while (fgets(line, sizeof line, f)) {
        if (sscanf(line, "PUCKER_E %lf", &r.energy) == 1)
            have_e = 1;
        else if (sscanf(line, "PUCKER_F %lf", &r.fmax) == 1)
            have_f = 1;
        else if (sscanf(line, "PUCKER_W %lf %lf %lf", &w[0], &w[1], &w[2]) == 3)
            r.wmax = fmax(w[0], fmax(w[1], w[2])); /* largest |dE/de| of the cell */
        else if (sscanf(line, "PUCKER_CYCLES %ld", &r.cycles) == 1)
            continue;
        else if (strncmp(line, "PUCKER_CAPPED", 13) == 0)
            r.capped = 1;
        else if (sscanf(line, "Loop time of %lf", &loop) == 1) {
            r.seconds += loop;
            have_t = 1;
        } else if (sscanf(line, " Iterations, force evaluations = %ld %ld", &it, &ev) == 2) {
            r.iterations += it;
            r.evaluations += ev;
            have_n = 1;
        } else if (strstr(line, "% CPU use") && sscanf(line, "%lf", &pct) == 1)
            cpu_s += loop * pct / 100.0; /* follows its loop time */
        else if (strstr(line, "Stopping criterion ="))
            sscanf(strstr(line, "=") + 1, " %127[^\n]", r.stop);
    }
    fclose(f);
    r.cpu_seconds = cpu_s;
    r.ok = have_e && have_f && have_t && have_n;
    return r;
}

/* -- the LAMMPS files -- */

static void write_input(const char *path, const char *data, const char *style, int tension_free,
                        int n_types, const double *rest_of, double k, double kt, long timeout_s,
                        int max_cycles)
{
    FILE *f = fopen(path, "w");
    if (!f) {
        fprintf(stderr, "bench_lammps: cannot write %s: %s\n", path, strerror(errno));
        exit(1);
    }
    fprintf(f,
            "# written by pucker's bench/bench_lammps.c\n"
            "units lj\natom_style molecular\nboundary p p p\nbox tilt large\n"
            "read_data %s\n"
            "bond_style harmonic\n",
            data);
    for (int t = 0; t < n_types; t++)
        fprintf(f, "bond_coeff %d %.17g %.17g\n", t + 1, 0.5 * k, rest_of[t]);
    fprintf(f, "dihedral_style harmonic\ndihedral_coeff 1 %.17g 1 1\n", kt);
    /* no pair style: ghost atoms only need to reach across one dihedral */
    fprintf(f,
            "comm_modify cutoff 4.0\nneighbor 0.3 bin\n"
            "thermo_style custom step pe fmax pxx pyy pxy vol\nthermo_modify norm no\n"
            "thermo 100000\ntimestep %g\n",
            LMP_DT);
    /* a cap on the run: minimisations stop with "timeout" once it has passed */
    if (timeout_s > 0)
        fprintf(f, "timer timeout %02ld:%02ld:%02ld\n", timeout_s / 3600, timeout_s / 60 % 60,
                timeout_s % 60);
    /* min_modify comes after each min_style: a new min_style resets it */
    if (!tension_free) {
        fprintf(f, "min_style %s\nmin_modify norm inf\nminimize 0.0 %g 10000000 10000000\n", style,
                LMP_TOL);
    } else {
        /* The tension-free cell as the issue describes it: fixed-cell FIRE, then at most
         * LMP_BOX_ITER cg steps with fix box/relax (in-plane stress, shear included), repeated
         * until the forces and the virial components |p_ab V| (pucker's dE/de) are all below
         * the tolerance. Long box steps stall: with 10,000 cg iterations per box step every box
         * step ran to that limit, and the ferromagnetic R = 48 array took 82,903 evaluations
         * (157 s, measured with LAMMPS' default two-norm criterion); with 100, 5,242. */
        fprintf(f,
                "variable wxx equal abs(pxx*vol)\nvariable wyy equal abs(pyy*vol)\n"
                "variable wxy equal abs(pxy*vol)\n"
                "variable i loop %d\nlabel cycle\n"
                "min_style fire\nmin_modify norm inf\nminimize 0.0 %g 10000000 10000000\n"
                "fix br all box/relax x 0.0 y 0.0 xy 0.0 couple none vmax 0.0001\n"
                "min_style cg\nmin_modify norm inf\nminimize 0.0 %g %d %d\nunfix br\n"
                "variable done equal (fmax<%g)&&(v_wxx<%g)&&(v_wyy<%g)&&(v_wxy<%g)\n"
                "if \"${done}\" then \"print 'PUCKER_CYCLES ${i}'\" \"jump SELF finished\"\n"
                "variable tr equal timeremain\n"
                "if \"(%ld > 0) && (${tr} <= 0)\" then \"jump SELF capped\"\n"
                "next i\njump SELF cycle\n"
                "label capped\nprint \"PUCKER_CAPPED\"\nlabel finished\n",
                max_cycles > 0 ? max_cycles : LMP_MAX_CYCLES, LMP_TOL, LMP_TOL, LMP_BOX_ITER,
                10 * LMP_BOX_ITER, LMP_TOL, LMP_TOL, LMP_TOL, LMP_TOL, timeout_s);
    }
    fprintf(f, "variable e equal pe\nvariable f equal fmax\n"
               "variable w1 equal abs(pxx*vol)\nvariable w2 equal abs(pyy*vol)\n"
               "variable w3 equal abs(pxy*vol)\n"
               "print \"PUCKER_E $(v_e:%%.15g)\"\nprint \"PUCKER_F ${f}\"\n"
               "print \"PUCKER_W ${w1} ${w2} ${w3}\"\n");
    fclose(f);
}

static lmp_result run_lammps(const char *lmp, const char *in, const char *log)
{
    char cmd[2048];
    /* one process, one thread: the comparison is per core */
    snprintf(cmd, sizeof cmd, "OMP_NUM_THREADS=1 %s -in %s -log %s -screen none -nocite", lmp, in,
             log);
    int st = system(cmd);
    lmp_result r = parse_log(log);
    if (st != 0 || !WIFEXITED(st) || WEXITSTATUS(st) != 0)
        r.ok = 0;
    return r;
}

/* -- one case -- */

static int no_box;                /* --no-box: skip the tension-free fire+box runs (minutes each) */
static double gamma_main = GAMMA; /* --gamma: the first table's gamma */

/* pucker's runs of one case: FIRE (also on two threads), and the preconditioned methods */
#define N_PK 3
static const pk_method pk_methods[N_PK] = {PK_METHOD_FIRE, PK_METHOD_PLBFGS, PK_METHOD_PFIRE};
typedef struct {
    pk_method method;
    double wall, cpu, setup, wall2; /* best of PK_REPEAT; setup: making the relaxer (CPU) */
    long evals;
    double grad, energy;
} pk_run;

static int run_case(long R, state_kind st, const char *lmp)
{
    pk_model *m = bench_model(R, EPS, gamma_main);
    size_t n = pk_model_n_dof(m), nn = pk_model_n_nodes(m), ni = pk_model_n_impurities(m);
    double *x0 = malloc(n * sizeof *x0), *x = malloc(n * sizeof *x);
    signed char *sp = malloc(ni);
    pk_model_reference_state(m, x0);
    pattern(m, st, sp);
    pk_spins_apply(m, sp, DZ, x0);
    memcpy(x, x0, n * sizeof *x);
    pk_relax_opts o = pk_relax_opts_default();
    o.method = PK_METHOD_FIRE;
    o.grad_tol = PK_TOL;
    pk_relax_result res;
    memset(&res, 0, sizeof res);
    pk_err err;
    /* pucker's fastest of PK_REPEAT runs, on one thread and with each evaluation split over two
     * (the same bits: checked) */
    double pk_cpu = HUGE_VAL, pk_wall = HUGE_VAL, pk_wall2 = HUGE_VAL;
    double *x2 = malloc(n * sizeof *x2);
    for (int rep = 0; rep < 2 * PK_REPEAT; rep++) {
        pk_relax_result r;
        o.threads = rep < PK_REPEAT ? 1 : 2;
        double *xr = rep < PK_REPEAT ? x : x2;
        memcpy(xr, x0, n * sizeof *x);
        double c0 = cpu_now();
        int rrc = pk_relax(m, xr, &o, &r, &err);
        double cpu = cpu_now() - c0;
        if (rrc != PK_OK || !r.converged) {
            fprintf(stderr, "bench_lammps: pucker did not converge (%s)\n",
                    rrc != PK_OK ? err.msg : pk_stop_name(r.stop));
            exit(1);
        }
        if (rep < PK_REPEAT) {
            res = r;
            pk_cpu = fmin(pk_cpu, cpu);
            pk_wall = fmin(pk_wall, r.seconds);
        } else {
            if (memcmp(x, x2, n * sizeof *x) != 0 || r.evaluations != res.evaluations) {
                fprintf(stderr, "bench_lammps: two threads gave another result\n");
                exit(1);
            }
            pk_wall2 = fmin(pk_wall2, r.seconds);
        }
    }
    free(x2);
    res.seconds = pk_wall;
    /* the preconditioned methods, one thread, the fastest of PK_REPEAT runs of one relaxer (made
     * once: its setup, the preconditioner's factorisation, is shown apart) */
    pk_run pr[N_PK] = {{PK_METHOD_FIRE, pk_wall, pk_cpu, 0.0, pk_wall2, res.evaluations,
                        res.max_grad, res.energy}};
    for (int k = 1; k < N_PK; k++) {
        pk_relax_opts po = o;
        po.method = pk_methods[k];
        po.threads = 1;
        pk_run *q = &pr[k];
        q->method = pk_methods[k];
        q->wall = q->cpu = HUGE_VAL;
        q->wall2 = NAN;
        double c0 = cpu_now();
        pk_relaxer *rx = pk_precond_relaxer_create(m, &po, NULL, &err);
        q->setup = cpu_now() - c0;
        if (!rx) {
            fprintf(stderr, "bench_lammps: %s\n", err.msg);
            exit(1);
        }
        double *xp = malloc(n * sizeof *xp);
        for (int rep = 0; rep < PK_REPEAT; rep++) {
            pk_relax_result r;
            memcpy(xp, x0, n * sizeof *xp);
            double c1 = cpu_now();
            if (pk_relaxer_run(rx, xp, &r, &err) != PK_OK || !r.converged) {
                fprintf(stderr, "bench_lammps: pucker %s did not converge\n",
                        pk_method_name(po.method));
                exit(1);
            }
            q->cpu = fmin(q->cpu, cpu_now() - c1);
            q->wall = fmin(q->wall, r.seconds);
            q->evals = r.evaluations;
            q->grad = r.max_grad;
            q->energy = r.energy;
        }
        free(xp);
        pk_relaxer_destroy(rx);
    }
    int rc = 0;
    if (!lmp) {
        for (int k = 0; k < N_PK; k++)
            printf("| %-7s | %3ld | %6zu | %-6s | %7.3f | %7.3f | %6.3f | %7.3f | %5ld | %7.1e | "
                   "(LAMMPS skipped) | | | | | | | | |\n",
                   state_name[st], R, nn, pk_method_name(pr[k].method), pr[k].wall, pr[k].cpu,
                   pr[k].setup, pr[k].wall2, pr[k].evals, pr[k].grad);
        goto done;
    }
    /* the tension-free scheme starts where pucker did; fire and cg get the same initial nodes
     * placed in pucker's relaxed cell */
    char data[256], data_ref[256], in[256], log[256];
    snprintf(data_ref, sizeof data_ref, WORKDIR "/%s-R%ld-ref.data", state_name[st], R);
    snprintf(data, sizeof data, WORKDIR "/%s-R%ld.data", state_name[st], R);
    double rest_of[16];
    pk_params p = pk_model_params(m);
    int n_types = write_data(m, x0, data_ref, rest_of);
    for (int c = 0; c < 3; c++)
        x0[3 * nn + c] = x[3 * nn + c];
    write_data(m, x0, data, rest_of);
    const char *styles[3] = {"fire", "cg", "fire+box"};
    /* the tension-free scheme takes minutes per state at R = 48 already: R = 48 only */
    int n_styles = R <= LMP_BOX_MAX_R && !no_box ? 3 : 2;
    for (int s = 0; s < n_styles; s++) {
        int tension_free = s == 2;
        snprintf(in, sizeof in, WORKDIR "/%s-R%ld-%d.in", state_name[st], R, s);
        snprintf(log, sizeof log, WORKDIR "/%s-R%ld-%d.log", state_name[st], R, s);
        write_input(in, tension_free ? data_ref : data, tension_free ? "fire" : styles[s],
                    tension_free, n_types, rest_of, p.k, p.kappa_tilde, 0, 0);
        lmp_result lr = run_lammps(lmp, in, log);
        if (!lr.ok) {
            printf("| %-7s | %3ld | LAMMPS %s failed: see %s |\n", state_name[st], R, styles[s],
                   log);
            rc = 1;
            continue;
        }
        double rel = fabs(lr.energy - res.energy) / fabs(res.energy);
        if (!(rel <= MATCH_RTOL) || !(lr.fmax < LMP_TOL) ||
            (tension_free && !(lr.wmax < LMP_TOL))) {
            printf("| %-7s | %3ld | ENERGY MISMATCH: pucker %.15g, LAMMPS %s %.15g (rel %.1e, "
                   "fmax %.1e, %s); no times reported |\n",
                   state_name[st], R, res.energy, styles[s], lr.energy, rel, lr.fmax, lr.stop);
            rc = 1;
            continue;
        }
        double lmp_cpu = lr.cpu_seconds;
        for (int k = 0; k < N_PK; k++) {
            const pk_run *q = &pr[k];
            double relk = fabs(lr.energy - q->energy) / fabs(q->energy);
            printf("| %-7s | %3ld | %6zu | %-6s | %7.3f | %7.3f | %6.3f | %7.3f | %5ld | %7.1e | "
                   "%-8s | %7.2f | %7.2f | %6ld | %7.1e | %5.1f | %5.1f | %5.1f | %5.1f | %.1e |\n",
                   state_name[st], R, nn, pk_method_name(q->method), q->wall, q->cpu, q->setup,
                   q->wall2, q->evals, q->grad, styles[s], lr.seconds, lmp_cpu, lr.evaluations,
                   lr.fmax, lr.seconds / q->wall, lmp_cpu / q->cpu, lmp_cpu / (q->cpu + q->setup),
                   lr.seconds / q->wall2, relk);
        }
    }
done:
    fflush(stdout);
    free(x0);
    free(x);
    free(sp);
    pk_model_destroy(m);
    return rc;
}

/* -- near threshold: the zigzag state at gamma = 1.02 gamma_c (issue 7, target 3) -- */

#define NEAR_R 48
#define NEAR_FACTOR 1.02      /* gamma / gamma_c */
#define NEAR_FIRE_TOL 1e-6    /* FIRE's hand-over to Newton (relax --method newton uses the same) */
#define NEAR_FIRE_MAX 2000000 /* evaluations of the FIRE-only run */
#define NEAR_REP 3            /* pucker's runs are repeated: medians */
#define NEAR_LMP_CAP 300      /* s: LAMMPS' timer timeout for each of its runs */
#define NEAR_LMP_CYCLES 100000 /* fire + box cycles: the time cap decides */

/* RMS impurity height about the mean height of all nodes, and whether the impurity signs are
 * those of sp (or all flipped: z -> -z is a symmetry). */
static double rms_and_signs(const pk_model *m, const double *x, const signed char *sp, int *kept)
{
    size_t nn = pk_model_n_nodes(m), ni = pk_model_n_impurities(m);
    double mean = 0.0, s2 = 0.0;
    for (size_t i = 0; i < nn; i++)
        mean += x[3 * i + 2];
    mean /= (double)nn;
    int same = 1, flipped = 1;
    for (size_t q = 0; q < ni; q++) {
        double z = x[3 * pk_model_impurity_node(m, q) + 2] - mean;
        s2 += z * z;
        same = same && z * sp[q] > 0.0;
        flipped = flipped && z * sp[q] < 0.0;
    }
    *kept = same || flipped;
    return sqrt(s2 / (double)ni);
}

static double median3(double *v)
{
    double a = fmin(v[0], v[1]), b = fmax(v[0], v[1]);
    return fmax(a, fmin(b, v[2]));
}

/* One row; the ratios are this route's times over pucker's FIRE + Newton (N) and FIRE (F). */
static void near_row(const char *route, double s, double cpu, long evals, long facts, double g,
                     double rel, double n_s, double n_cpu, double f_s, double f_cpu,
                     const char *note)
{
    char r[4][32] = {"", "", "", ""};
    if (n_s > 0.0) {
        snprintf(r[0], sizeof r[0], "%.1f", s / n_s);
        snprintf(r[1], sizeof r[1], "%.1f", cpu / n_cpu);
    }
    if (f_s > 0.0) {
        snprintf(r[2], sizeof r[2], "%.1f", s / f_s);
        snprintf(r[3], sizeof r[3], "%.1f", cpu / f_cpu);
    }
    printf("| %-22s | %8.3f | %8.3f | %7ld | %4ld | %8.1e | %8.1e | %6s | %6s | %6s | %6s | %s |\n",
           route, s, cpu, evals, facts, g, rel, r[0], r[1], r[2], r[3], note);
}

static int run_near(const char *lmp, double gamma_c)
{
    pk_err err;
    int rc = 0;
    pk_blas_threads_set(1);
    /* -- gamma_c: the zigzag pattern's threshold at this R (pk_threshold_pattern) -- */
    pk_pattern_threshold_result tr;
    memset(&tr, 0, sizeof tr);
    if (!(gamma_c > 0.0)) {
        pk_model *m0 = bench_model(NEAR_R, EPS, GAMMA); /* kappa_tilde is set by the bisection */
        signed char *sp0 = malloc(pk_model_n_impurities(m0));
        pattern(m0, ST_ZIGZAG, sp0);
        pk_pattern_threshold_opts to = pk_pattern_threshold_opts_default();
        if (pk_threshold_pattern(m0, sp0, &to, &tr, &err) != PK_OK || !tr.found) {
            fprintf(stderr, "bench_lammps: zigzag threshold: %s\n",
                    tr.found ? err.msg : "no bracket");
            exit(1);
        }
        gamma_c = tr.gamma_c;
        free(sp0);
        pk_model_destroy(m0);
    }
    double gamma = NEAR_FACTOR * gamma_c;
    pk_model *m = bench_model(NEAR_R, EPS, gamma);
    size_t n = pk_model_n_dof(m), nn = pk_model_n_nodes(m), ni = pk_model_n_impurities(m);
    double *x0 = malloc(n * sizeof *x0), *x = malloc(n * sizeof *x), *xf = malloc(n * sizeof *xf);
    signed char *sp = malloc(ni);
    pk_hessian *h = NULL;
    pattern(m, ST_ZIGZAG, sp);
    pk_model_reference_state(m, x0);
    pk_spins_apply(m, sp, DZ, x0);
    if (tr.found)
        printf("gamma_c of the zigzag state at R = %d: %.6f (pattern threshold, bracket %.6f .. "
               "%.6f, %d relaxations, %.1f s; the flat state's linear gamma_c is %.6f); gamma = "
               "%.2f gamma_c = %.6f.\n\n",
               NEAR_R, gamma_c, tr.gamma_lo, tr.gamma_hi, tr.n_relaxations, tr.seconds,
               tr.gamma_linear, NEAR_FACTOR, gamma);
    else
        printf("gamma_c of the zigzag state (given): %.6f; gamma = %.2f gamma_c = %.6f.\n\n",
               gamma_c, NEAR_FACTOR, gamma);

    /* -- pucker: FIRE to NEAR_FIRE_TOL, then Newton with CHOLMOD to PK_TOL; each of the
     *    NEAR_REP runs from the start, Hessian object (symbolic analysis) included -- */
    double tw[NEAR_REP], tc[NEAR_REP];
    pk_relax_opts o = pk_relax_opts_default();
    pk_relax_result res;
    pk_newton_result nr;
    for (int k = 0; k < NEAR_REP; k++) {
        pk_hessian_destroy(h);
        memcpy(x, x0, n * sizeof *x);
        double w0 = now(), c0 = cpu_now();
        o.method = PK_METHOD_FIRE;
        o.grad_tol = NEAR_FIRE_TOL;
        if (pk_relax(m, x, &o, &res, &err) != PK_OK || !res.converged) {
            fprintf(stderr, "bench_lammps: near threshold: FIRE did not converge\n");
            exit(1);
        }
        h = pk_hessian_create(m, &err);
        if (!h) {
            fprintf(stderr, "bench_lammps: %s\n", err.msg);
            exit(1);
        }
        pk_newton_opts no = pk_newton_opts_default();
        no.grad_tol = PK_TOL;
        if (pk_hessian_newton(h, x, &no, &nr, &err) != PK_OK) {
            fprintf(stderr, "bench_lammps: near threshold: Newton: %s\n", err.msg);
            exit(1);
        }
        tw[k] = now() - w0;
        tc[k] = cpu_now() - c0;
    }
    double pk_s = median3(tw), pk_cpu = median3(tc);
    int pk_ok = nr.converged && nr.max_grad_nodes <= PK_TOL && nr.max_grad_cell <= PK_TOL;
    /* -- what state it is: heights, signs, and the minimum proof (not timed above) -- */
    int kept;
    double rms = rms_and_signs(m, x, sp, &kept);
    pk_hessian_opts ho = pk_hessian_opts_default();
    ho.n_eigen = 1;
    pk_hessian_result hr;
    if (pk_hessian_check(h, x, &ho, &hr, NULL, NULL, &err) != PK_OK) {
        fprintf(stderr, "bench_lammps: near threshold: check: %s\n", err.msg);
        exit(1);
    }
    printf("pucker's state: energy %.15g, RMS impurity height %.4f, zigzag signs %s, %s (index "
           "%ld), lowest eigenvalue %.3e; minimum test %.2f s (not in the times below). FIRE %ld "
           "evaluations, then %d Newton steps (%d shifted), max gradient nodes %.1e / cell "
           "%.1e.\n\n",
           nr.energy, rms, kept ? "kept" : "LOST",
           hr.is_minimum ? "a local minimum" : "NOT a minimum", hr.index,
           hr.n_eigen > 0 ? hr.eigen[0] : NAN,
           hr.seconds_assemble + hr.seconds_factor + hr.seconds_eigen, res.evaluations,
           nr.iterations, nr.n_shifted, nr.max_grad_nodes, nr.max_grad_cell);
    if (!pk_ok || !kept || !hr.is_minimum || !(rms > 1e-3)) {
        printf("pucker did not reach the zigzag minimum: no times reported.\n");
        rc = 1;
        goto done;
    }

    /* -- pucker, FIRE alone to the same tolerance -- */
    pk_relax_result fr;
    for (int k = 0; k < NEAR_REP; k++) {
        memcpy(xf, x0, n * sizeof *xf);
        o.grad_tol = PK_TOL;
        o.max_evals = NEAR_FIRE_MAX;
        double w0 = now(), c0 = cpu_now();
        if (pk_relax(m, xf, &o, &fr, &err) != PK_OK) {
            fprintf(stderr, "bench_lammps: near threshold: FIRE: %s\n", err.msg);
            exit(1);
        }
        tw[k] = now() - w0;
        tc[k] = cpu_now() - c0;
    }
    double f_s = median3(tw), f_cpu = median3(tc);
    double f_rel = fabs(fr.energy - nr.energy) / fabs(nr.energy);
    int f_kept;
    rms_and_signs(m, xf, sp, &f_kept);
    int f_ok = fr.converged && f_rel <= MATCH_RTOL && f_kept;
    printf("| route                  |   wall s |    CPU s |   evals | fact | max grad | rel dE   "
           "| wall x N | CPU x N | wall x F | CPU x F | note |\n");
    printf("|------------------------|---------:|---------:|--------:|-----:|---------:|---------:|"
           "-------:|------:|------:|------:|------|\n");
    near_row("pucker FIRE + Newton", pk_s, pk_cpu, res.evaluations + nr.evaluations,
             nr.factorizations, nr.max_grad, 0.0, 0.0, 0.0, 0.0, 0.0, "nodes and cell, 1e-10");
    if (f_ok)
        near_row("pucker FIRE only", f_s, f_cpu, fr.evaluations, 0, fr.max_grad, f_rel, pk_s,
                 pk_cpu, 0.0, 0.0, "nodes and cell, 1e-10");
    else
        printf("| pucker FIRE only | did not reach the same state (%s, rel dE %.1e, signs %s) |\n",
               pk_stop_name(fr.stop), f_rel, f_kept ? "kept" : "lost");
    if (!f_ok)
        f_s = f_cpu = 0.0;
    /* -- pucker, plbfgs alone to the same tolerance: one relaxer (its setup, the
     *    preconditioner, in the note) run NEAR_REP times -- */
    {
        pk_relax_opts po = pk_relax_opts_default();
        po.method = PK_METHOD_PLBFGS;
        po.grad_tol = PK_TOL;
        double c0 = cpu_now();
        pk_relaxer *rx = pk_precond_relaxer_create(m, &po, NULL, &err);
        double setup = cpu_now() - c0;
        if (!rx) {
            fprintf(stderr, "bench_lammps: %s\n", err.msg);
            exit(1);
        }
        pk_relax_result pr;
        for (int k = 0; k < NEAR_REP; k++) {
            memcpy(xf, x0, n * sizeof *xf);
            double w0 = now(), c1 = cpu_now();
            if (pk_relaxer_run(rx, xf, &pr, &err) != PK_OK) {
                fprintf(stderr, "bench_lammps: near threshold: plbfgs: %s\n", err.msg);
                exit(1);
            }
            tw[k] = now() - w0;
            tc[k] = cpu_now() - c1;
        }
        pk_relaxer_destroy(rx);
        double p_rel = fabs(pr.energy - nr.energy) / fabs(nr.energy);
        int p_kept;
        rms_and_signs(m, xf, sp, &p_kept);
        char note[96];
        snprintf(note, sizeof note, "nodes and cell, 1e-10; setup %.3f CPU s", setup);
        if (pr.converged && p_rel <= MATCH_RTOL && p_kept)
            near_row("pucker plbfgs", median3(tw), median3(tc), pr.evaluations, 0, pr.max_grad,
                     p_rel, pk_s, pk_cpu, f_s, f_cpu, note);
        else
            printf("| pucker plbfgs | did not reach the same state (%s, rel dE %.1e, signs %s) |\n",
                   pk_stop_name(pr.stop), p_rel, p_kept ? "kept" : "lost");
    }

    if (!lmp)
        goto done;
    /* -- LAMMPS: fixed-cell fire and cg in pucker's cell, and fire+box from pucker's start -- */
    char data[256], data_ref[256], in[256], log[256];
    snprintf(data_ref, sizeof data_ref, WORKDIR "/near-zigzag-R%d-ref.data", NEAR_R);
    snprintf(data, sizeof data, WORKDIR "/near-zigzag-R%d.data", NEAR_R);
    double rest_of[16];
    pk_params p = pk_model_params(m);
    int n_types = write_data(m, x0, data_ref, rest_of);
    memcpy(xf, x0, n * sizeof *xf);
    for (int c = 0; c < 3; c++)
        xf[3 * nn + c] = x[3 * nn + c];
    write_data(m, xf, data, rest_of);
    const char *styles[3] = {"fire", "cg", "fire+box"};
    for (int s = 0; s < 3; s++) {
        int tension_free = s == 2;
        snprintf(in, sizeof in, WORKDIR "/near-zigzag-R%d-%d.in", NEAR_R, s);
        snprintf(log, sizeof log, WORKDIR "/near-zigzag-R%d-%d.log", NEAR_R, s);
        write_input(in, tension_free ? data_ref : data, tension_free ? "fire" : styles[s],
                    tension_free, n_types, rest_of, p.k, p.kappa_tilde, NEAR_LMP_CAP,
                    NEAR_LMP_CYCLES);
        lmp_result lr = run_lammps(lmp, in, log);
        char route[64];
        snprintf(route, sizeof route, "LAMMPS %s", styles[s]);
        if (!lr.ok) {
            printf("| %-22s | failed: see %s |\n", route, log);
            rc = 1;
            continue;
        }
        double rel = fabs(lr.energy - nr.energy) / fabs(nr.energy);
        int capped = lr.capped || strstr(lr.stop, "timeout") != NULL;
        int done_ok = lr.fmax < LMP_TOL && (!tension_free || lr.wmax < LMP_TOL);
        char note[256];
        if (capped && !done_ok) {
            /* a lower bound on its time: the ratios are "at least" */
            snprintf(note, sizeof note,
                     "CAPPED at %d s before max force %g: ratios are lower bounds (|p_ab V| %.1e)",
                     NEAR_LMP_CAP, LMP_TOL, lr.wmax);
            near_row(route, lr.seconds, lr.cpu_seconds, lr.evaluations, 0, lr.fmax, rel, pk_s,
                     pk_cpu, f_s, f_cpu, note);
            continue;
        }
        if (!(rel <= MATCH_RTOL) || !done_ok) {
            printf("| %-22s | ENERGY MISMATCH: pucker %.15g, LAMMPS %.15g (rel %.1e, fmax %.1e, "
                   "%s); no times reported |\n",
                   route, nr.energy, lr.energy, rel, lr.fmax, lr.stop);
            rc = 1;
            continue;
        }
        snprintf(note, sizeof note, "%s%s", tension_free ? "tension-free; " : "pucker's cell; ",
                 lr.stop);
        near_row(route, lr.seconds, lr.cpu_seconds, lr.evaluations, 0, lr.fmax, rel, pk_s, pk_cpu,
                 f_s, f_cpu, note);
    }
done:
    fflush(stdout);
    pk_hessian_destroy(h);
    free(x0);
    free(x);
    free(xf);
    free(sp);
    pk_model_destroy(m);
    return rc;
}

int main(int argc, char **argv)
{
    int quick = 0, near = 1, main_table = 1;
    double gamma_c = 0.0; /* 0: measure it */
    const char *lmp_arg = NULL;
    for (int a = 1; a < argc; a++) {
        if (strcmp(argv[a], "--quick") == 0)
            quick = 1, near = 0;
        else if (strcmp(argv[a], "--lmp") == 0 && a + 1 < argc)
            lmp_arg = argv[++a];
        else if (strcmp(argv[a], "--near-only") == 0)
            main_table = 0;
        else if (strcmp(argv[a], "--no-near") == 0)
            near = 0;
        else if (strcmp(argv[a], "--no-box") == 0)
            no_box = 1;
        else if (strcmp(argv[a], "--gamma-c") == 0 && a + 1 < argc) {
            char *end;
            gamma_c = strtod(argv[++a], &end);
            if (*end || !(gamma_c > 0.0)) {
                fprintf(stderr, "bench_lammps: --gamma-c must be a number > 0\n");
                return 2;
            }
        } else if (strcmp(argv[a], "--gamma") == 0 && a + 1 < argc) {
            char *end;
            gamma_main = strtod(argv[++a], &end);
            if (*end || !(gamma_main > 0.0)) {
                fprintf(stderr, "bench_lammps: --gamma must be a number > 0\n");
                return 2;
            }
        } else {
            fprintf(stderr, "usage: bench_lammps [--quick] [--lmp PATH] [--near-only | --no-near] "
                            "[--no-box] [--gamma-c G] [--gamma G]\n");
            return 2;
        }
    }
    char lmp[1024];
    const char *use = NULL;
    if (lmp_arg)
        use = lmp_arg;
    else if (find_in_path("lmp", lmp, sizeof lmp) || find_in_path("lmp_serial", lmp, sizeof lmp))
        use = lmp;
    if (use)
        mkdir("build", 0777), mkdir(WORKDIR, 0777);
    int rc = 0;
    pk_blas_threads_set(1); /* one core each: also for the preconditioner's CHOLMOD solves */
    if (!main_table)
        goto near_threshold;
    printf("## pucker vs LAMMPS: (4,4) arrays, gamma = %g, eps = %g, one core each\n\n", gamma_main,
           EPS);
    if (use)
        printf(
            "pucker: FIRE, plbfgs, pfire (column pucker; plbfgs and pfire: one relaxer, its setup "
            "CPU apart), nodes and cell, to max |dE/dx| < %g. LAMMPS (%s), to max force < %g: "
            "fire and cg start from the same initial nodes placed in pucker's relaxed cell and "
            "keep that cell; fire+box starts where pucker does and alternates fixed-cell fire "
            "with at most %d cg box/relax steps until forces and |p_ab V| are below %g as well "
            "(the tension-free cell; R = %d only, for run time). Energies agree to the relative "
            "difference in the last "
            "column before any time is shown.\n\n",
            PK_TOL, use, LMP_TOL, LMP_BOX_ITER, LMP_TOL, LMP_BOX_MAX_R);
    else
        printf("LAMMPS was skipped: no lmp or lmp_serial on PATH (make bench-deps installs it). "
               "pucker only.\n\n");
    printf("Seconds are wall-clock (LAMMPS: its minimisation loop time) and CPU (LAMMPS: loop time "
           "times its CPU use); pucker's are the fastest of %d runs, on one thread and (2 thr s) "
           "with each evaluation split over two threads; the ratios are LAMMPS over pucker. Load "
           "average at the start: %.2f on %ld cores.\n\n",
           PK_REPEAT, load_average(), sysconf(_SC_NPROCESSORS_ONLN));
    printf(
        "| state   |   R |  nodes | pucker | pucker s |  CPU s | setup CPU s | 2 thr s | evals | "
        "max grad | LAMMPS   |      s |  CPU s |  evals | max force | wall x | CPU x | CPU x "
        "with setup | wall x 2 thr | rel dE |\n");
    printf("|---------|----:|-------:|--------|---------:|-------:|------:|--------:|------:|------"
           "---:|----------|-------:|-------:|-------:|----------:|-------:|------:|------:|------"
           "-------:|-------:|\n");
    long Rs[2] = {48, 96};
    for (int i = 0; i < (quick ? 1 : 2); i++)
        for (int s = 0; s < 3; s++)
            rc |= run_case(Rs[i], (state_kind)s, use);
    printf("\nLoad average at the end: %.2f.\n", load_average());
near_threshold:
    if (!near)
        return rc;
    printf(
        "\n## Near threshold: the zigzag (4,4) array at gamma = %.2f gamma_c, R = %d, eps = %g\n\n"
        "pucker, from the zigzag pattern at dz = %g, both routes on nodes and cell: (N) FIRE to "
        "max |dE/dx| < %g, then Newton with the exact Hessian (pk_hessian_newton, CHOLMOD; "
        "its symbolic analysis included, OpenBLAS on one thread) to %g; (F) FIRE alone to %g. "
        "Medians of %d runs. "
        "LAMMPS as above to max force < %g, each run capped at %d s (timer timeout; fire+box "
        "at most %d cycles). Ratios: this row's time over pucker's route N and route F. Load "
        "average at the start: %.2f.\n\n",
        NEAR_FACTOR, NEAR_R, EPS, DZ, NEAR_FIRE_TOL, PK_TOL, PK_TOL, NEAR_REP, LMP_TOL,
        NEAR_LMP_CAP, NEAR_LMP_CYCLES, load_average());
    rc |= run_near(use, gamma_c);
    printf("\nLoad average at the end: %.2f.\n", load_average());
    return rc;
}
