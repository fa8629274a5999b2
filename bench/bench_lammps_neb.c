/* The single flip of impurity 0 of the zigzag (4,4) array on the hexagonal domain of radius R
 * (triangular host, eps = 0.1, k = 1, gamma = 40), with the cell fixed at pucker's relaxed
 * (tension-free) cell of the zigzag minimum: pucker's proved saddle (pk_saddle, fix_cell, to
 * max |grad| <= 1e-10 with the exact index count; then pk_neb between the same two minima) against
 * LAMMPS' neb + fix neb on the same mesh (lammps_data.h: the data file of bench_lammps.c). LAMMPS
 * runs in two stages, as docs/landscape.md says why: a plain NEB of 8 replicas between the zigzag
 * minimum and pucker's other minimum (the "final" file) to max force LMP_TOL1, then a climbing
 * NEB of 3 (--replicas2) replicas between the two adjacent replicas of stage 1 that bracket the
 * barrier (see write_neb_input) to max force LMP_TOL2; each replica is one MPI rank (mpirun
 * --oversubscribe -np 8 lmp -partition 8x1). At R = 48 that stage 2 does not converge; with
 * --near-saddle it starts next to pucker's saddle instead (a lower bound on LAMMPS' cost, not a
 * search of its own). Energies and barriers are compared before any time is printed. The
 * input files are written to build/lammps-neb/ (run them again by hand with the commands printed).
 * Usage: bench_lammps_neb [--R R] [--lmp PATH] [--mpirun PATH] [--no-lammps] [--quick]
 * [--images N] [--spring K] [--replicas2 N] [--steps2 N] [--near-saddle D] (default and --quick:
 * R = 16; --images and --spring are pucker's band's; --replicas2 (default 3) and --steps2 (default
 * LMP_N2) are stage 2's replicas and step cap; --near-saddle D > 0 skips stage 1 and starts stage
 * 2 between pucker's saddle - D and + 2 D a0 along its negative mode, docs/landscape.md). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include "bench_util.h"
#include "lammps_data.h"
#include "pucker/landscape.h"
#include "util/threads_internal.h" /* OpenBLAS on one thread, as bench_lammps.c */

#define WORKDIR "build/lammps-neb"
#define GAMMA 40.0
#define EPS 0.1
#define DZ 0.1          /* initial impurity heights of the zigzag pattern, as the CLI's --dz */
#define LMP_TOL1 1e-3   /* stage 1 (plain band): max force, as pucker's band tolerance */
#define LMP_TOL2 1e-8   /* stage 2 (climbing): max force, LAMMPS' best in the issue's runs */
#define LMP_KSPRING 1.0 /* fix neb spring constant (force/distance) */
#define LMP_DT 0.05     /* timestep of LAMMPS' fire, as bench_lammps.c */
#define LMP_N1 200000   /* stage 1: at most this many steps */
#define LMP_N2 20000    /* stage 2: default cap of the climbing steps (R = 16: 2141; --steps2) */
#define LMP_EVERY 100   /* NEB output every this many steps (N1, N2 are multiples) */
#define N_REPLICA 8
#define MAX_REPLICA2 15 /* stage 2: at most this many replicas (--replicas2) */
#define MATCH_RTOL 1e-6 /* barrier agreement expected at LAMMPS' tolerance (see the comparison) */

static void die(const char *what, const pk_err *err)
{
    fprintf(stderr, "bench_lammps_neb: %s: %s\n", what, err ? err->msg : "failed");
    exit(1);
}

/* The zigzag minimum: FIRE to 1e-9, then Newton to 1e-12, as the CLI's endpoints. */
static double *zigzag_minimum(const pk_model *m)
{
    size_t n = pk_model_n_dof(m), ni = pk_model_n_impurities(m);
    double *x = malloc(n * sizeof *x);
    signed char *sp = malloc(ni + 1);
    pk_err err;
    if (!x || !sp)
        exit(1);
    if (pk_spins_parse(m, "zigzag", sp, &err) != PK_OK)
        die("zigzag pattern", &err);
    pk_model_reference_state(m, x);
    pk_spins_apply(m, sp, DZ, x);
    pk_relax_opts ro = pk_relax_opts_default();
    pk_relax_result rr;
    if (pk_relax(m, x, &ro, &rr, &err) != PK_OK || !rr.converged)
        die("relaxing the zigzag start", &err);
    pk_hessian *h = pk_hessian_create(m, &err);
    pk_newton_opts no = pk_newton_opts_default();
    pk_newton_result nr;
    if (!h || pk_hessian_newton(h, x, &no, &nr, &err) != PK_OK || !nr.converged)
        die("Newton on the zigzag start", &err);
    pk_hessian_destroy(h);
    free(sp);
    return x;
}

/* -- LAMMPS -- */

/* Stage 1: 8 replicas, the first the data file's state, the last read from `final`, the rest
 * interpolated; plain NEB to LMP_TOL1; every replica written as a dump at timestep 0. Stage 2: 3
 * replicas between the two adjacent replicas of stage 1 that bracket its highest energy (the
 * first read from their dump, the last from `final`, the middle interpolated), the two ends held
 * (setforce 0: LAMMPS minimises its end replicas with the true force, and they slid down to the
 * minima, so that the climbing replica ran away), the middle one climbing from the second step to
 * LMP_TOL2 (N1 = 1, output every step: N1 = 0 crashes LAMMPS 29 Sep 2021; after 100 plain steps it
 * had fallen below its held neighbours at R = 48, and the climbing replica chosen then was an end).
 * Dumps in full precision: with write_dump's default 6 digits the ends of stage 2 were 1e-4 above
 * the replicas of stage 1 at R = 48. */
static void write_neb_input(const char *path, const char *data, int n_types, const double *rest,
                            double k, double kt, int stage, const char *final, const char *dump,
                            int n_rep2, long n_steps2)
{
    FILE *f = fopen(path, "w");
    if (!f) {
        fprintf(stderr, "bench_lammps_neb: cannot write %s\n", path);
        exit(1);
    }
    fprintf(f,
            "# written by pucker's bench/bench_lammps_neb.c: stage %d of the NEB\n"
            "units lj\natom_style molecular\natom_modify map array sort 0 0.0\n"
            "boundary p p p\nbox tilt large\nread_data %s\n",
            stage, data);
    if (stage == 2) {
        if (dump) /* else the data file is stage 2's first replica */
            fprintf(f, "read_dump %s 0 x y z box no\n", dump);
        fprintf(f, "variable e world 1");
        for (int i = 1; i < n_rep2 - 1; i++)
            fprintf(f, " 0");
        fprintf(f, " 1\nif \"${e} == 1\" then \"fix hold all setforce 0.0 0.0 0.0\"\n");
    }
    fprintf(f, "bond_style harmonic\n");
    for (int t = 0; t < n_types; t++)
        fprintf(f, "bond_coeff %d %.17g %.17g\n", t + 1, 0.5 * k, rest[t]);
    fprintf(f,
            "dihedral_style harmonic\ndihedral_coeff 1 %.17g 1 1\n"
            "comm_modify cutoff 4.0\nneighbor 0.3 bin\nthermo_modify norm no\ntimestep %g\n"
            "variable u world",
            kt, LMP_DT);
    for (int i = 1; i <= (stage == 1 ? N_REPLICA : n_rep2); i++) /* the partition, 1-based */
        fprintf(f, " %d", i);
    fprintf(f,
            "\nfix nb all neb %g parallel ideal\n"
            "min_style fire\nmin_modify norm inf\n",
            LMP_KSPRING);
    if (stage == 1)
        fprintf(f,
                "neb 0.0 %g %d 0 %d final %s\nreset_timestep 0\n"
                "write_dump all custom %s/stage1.$u.dump id x y z modify sort id format float "
                "%%.17g\n",
                LMP_TOL1, LMP_N1, LMP_EVERY, final, WORKDIR);
    else
        fprintf(f, "neb 0.0 %g 1 %ld 1 final %s\n", LMP_TOL2, n_steps2, final);
    fclose(f);
}

typedef struct {
    int ok;
    long steps;       /* NEB steps of the last output line (both stages' lines: its own) */
    double max_force; /* MaxReplicaForce of the last line */
    double pe[MAX_REPLICA2];
    int n_pe;
    double seconds;
} neb_log;

/* The last output line of the universe log: Step MaxReplicaForce MaxAtomForce GradV0 GradV1
 * GradVc EBF EBR RDT RD1 PE1 RD2 PE2 ... */
static neb_log parse_universe(const char *path, int n_rep)
{
    neb_log r;
    memset(&r, 0, sizeof r);
    FILE *f = fopen(path, "r");
    if (!f)
        return r;
    char line[8192];
    int header = 0;
    while (fgets(line, sizeof line, f)) {
        if (strncmp(line, "Step MaxReplicaForce", 20) == 0) {
            header = 1;
            continue;
        }
        if (!header)
            continue;
        char *p = line, *end;
        double v[64];
        int nv = 0;
        while (nv < 64) {
            double d = strtod(p, &end);
            if (end == p)
                break;
            v[nv++] = d;
            p = end;
        }
        if (nv != 9 + 2 * n_rep)
            continue;
        r.steps = (long)v[0];
        r.max_force = v[1];
        r.n_pe = n_rep;
        for (int i = 0; i < n_rep; i++)
            r.pe[i] = v[10 + 2 * i];
        r.ok = 1;
    }
    fclose(f);
    return r;
}

/* A replica's own log (the universe log's name + ".N", N the 0-based partition): the final energy
 * and max force component of its last minimisation ("Energy initial, next-to-last, final", "Force
 * max component initial, final": full precision, where the universe log prints 8 digits) and the
 * force evaluations of all its minimisations. */
typedef struct {
    int ok;
    double energy, fmax;
    long evaluations;
} replica_log;

static replica_log parse_replica(const char *universe, int partition)
{
    replica_log r;
    memset(&r, 0, sizeof r);
    char path[300], line[1024];
    snprintf(path, sizeof path, "%s.%d", universe, partition);
    FILE *f = fopen(path, "r");
    if (!f)
        return r;
    int want_e = 0, have_e = 0, have_f = 0;
    long it, ev;
    double a, b, c;
    while (fgets(line, sizeof line, f)) {
        if (strstr(line, "Energy initial, next-to-last, final")) {
            want_e = 1;
            continue;
        }
        if (want_e) {
            if (sscanf(line, "%lf %lf %lf", &a, &b, &c) == 3)
                r.energy = c, have_e = 1;
            want_e = 0;
        } else if (sscanf(line, " Force max component initial, final = %lf %lf", &a, &b) == 2) {
            r.fmax = b;
            have_f = 1;
        } else if (sscanf(line, " Iterations, force evaluations = %ld %ld", &it, &ev) == 2)
            r.evaluations += ev;
    }
    fclose(f);
    r.ok = have_e && have_f;
    return r;
}

/* A write_dump of one replica (id x y z sorted by id) as a neb "final" file. */
static void dump_to_coords(const char *dump, const char *out, size_t nn)
{
    FILE *f = fopen(dump, "r"), *g = fopen(out, "w");
    if (!f || !g) {
        fprintf(stderr, "bench_lammps_neb: cannot convert %s\n", dump);
        exit(1);
    }
    char line[512];
    int in_atoms = 0;
    size_t n = 0;
    fprintf(g, "%zu\n", nn);
    while (fgets(line, sizeof line, f)) {
        if (strncmp(line, "ITEM: ATOMS", 11) == 0) {
            in_atoms = 1;
            continue;
        }
        if (in_atoms) {
            fputs(line, g);
            n++;
        }
    }
    fclose(f);
    fclose(g);
    if (n != nn) {
        fprintf(stderr, "bench_lammps_neb: %s has %zu atoms, not %zu\n", dump, n, nn);
        exit(1);
    }
}

/* CPU seconds of the waited-for children (mpirun and its ranks). */
static double children_cpu(void)
{
    struct rusage ru;
    getrusage(RUSAGE_CHILDREN, &ru);
    return (double)ru.ru_utime.tv_sec + 1e-6 * (double)ru.ru_utime.tv_usec +
           (double)ru.ru_stime.tv_sec + 1e-6 * (double)ru.ru_stime.tv_usec;
}

static double run_cmd(const char *cmd)
{
    double t0 = now();
    int st = system(cmd);
    if (st != 0 || !WIFEXITED(st) || WEXITSTATUS(st) != 0) {
        fprintf(stderr, "bench_lammps_neb: failed (%d): %s\n", st, cmd);
        return -1.0;
    }
    return now() - t0;
}

/* --climb NAME: a pk_saddle_climb by its name (pk_saddle_climb_name); exit 2 if unknown */
static pk_saddle_climb parse_climb(const char *name)
{
    for (int c = PK_SADDLE_CLIMB_EVERY; c <= PK_SADDLE_CLIMB_PRECOND; c++)
        if (strcmp(name, pk_saddle_climb_name((pk_saddle_climb)c)) == 0)
            return (pk_saddle_climb)c;
    fprintf(stderr, "unknown --climb %s (every, lazy, precond)\n", name);
    exit(2);
}

int main(int argc, char **argv)
{
    long R = 16; /* from the minima LAMMPS does not converge at R = 48 (docs/landscape.md) */
    int use_lammps = 1, use_neb = 1, n_images = 9, n_rep2 = 3;
    long n_steps2 = LMP_N2;
    pk_saddle_climb climb = PK_SADDLE_CLIMB_LAZY;
    double newton_try = 0.0;  /* > 0: pk_saddle_opts' newton_try */
    double spring = -1.0;     /* < 0: pk_neb's default */
    double near_saddle = 0.0; /* > 0: stage 2's ends near pucker's saddle, a0 (see below) */
    const char *lmp_arg = NULL, *mpirun_arg = NULL;
    for (int a = 1; a < argc; a++) {
        if (strcmp(argv[a], "--R") == 0 && a + 1 < argc)
            R = strtol(argv[++a], NULL, 10);
        else if (strcmp(argv[a], "--quick") == 0)
            R = 16;
        else if (strcmp(argv[a], "--lmp") == 0 && a + 1 < argc)
            lmp_arg = argv[++a];
        else if (strcmp(argv[a], "--mpirun") == 0 && a + 1 < argc)
            mpirun_arg = argv[++a];
        else if (strcmp(argv[a], "--images") == 0 && a + 1 < argc)
            n_images = (int)strtol(argv[++a], NULL, 10);
        else if (strcmp(argv[a], "--spring") == 0 && a + 1 < argc)
            spring = strtod(argv[++a], NULL);
        else if (strcmp(argv[a], "--replicas2") == 0 && a + 1 < argc)
            n_rep2 = (int)strtol(argv[++a], NULL, 10);
        else if (strcmp(argv[a], "--steps2") == 0 && a + 1 < argc)
            n_steps2 = strtol(argv[++a], NULL, 10);
        else if (strcmp(argv[a], "--near-saddle") == 0 && a + 1 < argc)
            near_saddle = strtod(argv[++a], NULL);
        else if (strcmp(argv[a], "--climb") == 0 && a + 1 < argc)
            climb = parse_climb(argv[++a]);
        else if (strcmp(argv[a], "--newton-try") == 0 && a + 1 < argc)
            newton_try = strtod(argv[++a], NULL);
        else if (strcmp(argv[a], "--no-neb") == 0)
            use_neb = 0;
        else if (strcmp(argv[a], "--no-lammps") == 0)
            use_lammps = 0;
        else {
            fprintf(stderr, "usage: bench_lammps_neb [--R R] [--lmp PATH] [--mpirun PATH] "
                            "[--no-lammps] [--quick] [--images N] [--spring K] [--replicas2 N] "
                            "[--steps2 N] [--near-saddle D] [--climb every|lazy|precond] "
                            "[--newton-try G] [--no-neb]\n");
            return 2;
        }
    }
    if (n_rep2 < 3 || n_rep2 > MAX_REPLICA2 || n_steps2 < 1 || n_steps2 % LMP_EVERY != 0 ||
        !(near_saddle >= 0.0 && near_saddle <= 1.0)) {
        fprintf(stderr,
                "bench_lammps_neb: --replicas2 must be in 3..%d (got %d), --steps2 a "
                "positive multiple of %d (got %ld), --near-saddle in [0, 1] a0 (got %g)\n",
                MAX_REPLICA2, n_rep2, LMP_EVERY, n_steps2, near_saddle);
        return 2;
    }
    if (R < 16 || R % 16 != 0) {
        fprintf(stderr, "bench_lammps_neb: R must be a multiple of 16 (the zigzag state of the "
                        "(4,4) array on a hexagonal domain)\n");
        return 2;
    }
    char lmp[1024], mpirun[1024];
    if (lmp_arg)
        snprintf(lmp, sizeof lmp, "%s", lmp_arg);
    else if (!find_in_path("lmp", lmp, sizeof lmp) && !find_in_path("lmp_serial", lmp, sizeof lmp))
        use_lammps = 0;
    if (mpirun_arg)
        snprintf(mpirun, sizeof mpirun, "%s", mpirun_arg);
    else if (!find_in_path("mpirun", mpirun, sizeof mpirun))
        use_lammps = 0;

    pk_err err;
    pk_blas_threads_set(1); /* one core for pucker, as bench_lammps.c */
    pk_model *m = bench_model(R, EPS, GAMMA);
    size_t nn = pk_model_n_nodes(m);
    double *x0 = zigzag_minimum(m);
    printf("zigzag (4,4) array, R = %ld (%zu nodes, %zu impurities), gamma = %g, eps = %g; cell "
           "fixed at the zigzag minimum's tension-free cell (strains %.6e %.6e %.6e); flip of "
           "impurity 0. Load average at the start: %.2f on %ld cores.\n\n",
           R, nn, pk_model_n_impurities(m), GAMMA, EPS, x0[3 * nn], x0[3 * nn + 1], x0[3 * nn + 2],
           load_average(), sysconf(_SC_NPROCESSORS_ONLN));

    /* -- pucker: min-mode following, Newton, proof, both minima; then NEB between them -- */
    pk_saddle_opts so = pk_saddle_opts_default();
    so.fix_cell = 1;
    so.climb = climb;
    if (newton_try > 0.0)
        so.newton_try = newton_try;
    double w0 = now(), c0 = cpu_now();
    pk_saddle *s = pk_saddle_create(m, &so, &err);
    size_t flip = 0;
    pk_saddle_result sr;
    if (!s || pk_saddle_run(s, x0, &flip, 1, &sr, &err) != PK_OK)
        die("pk_saddle", &err);
    double s_wall = now() - w0, s_cpu = cpu_now() - c0;
    if (sr.status != PK_LANDSCAPE_SADDLE) {
        printf("pucker's saddle search: %s (index %ld, max |grad| %.1e): no comparison.\n",
               pk_landscape_status_name(sr.status), sr.saddle.index, sr.saddle.max_grad);
        return 1;
    }
    const double *x_other = pk_saddle_state(s, sr.minus_is_start ? 1 : -1);
    double e_other = sr.minus_is_start ? sr.plus.energy : sr.minus.energy;
    pk_neb_opts no = pk_neb_opts_default();
    no.fix_cell = 1;
    no.n_images = n_images;
    if (spring >= 0.0)
        no.spring = spring;
    w0 = now(), c0 = cpu_now();
    pk_neb *b = NULL;
    pk_neb_result nr;
    memset(&nr, 0, sizeof nr);
    nr.saddle.energy = sr.saddle.energy; /* --no-neb: no band to compare */
    if (use_neb) {
        b = pk_neb_create(m, &no, &err);
        if (!b || pk_neb_run(b, x0, x_other, &nr, &err) != PK_OK)
            die("pk_neb", &err);
    }
    double b_wall = now() - w0, b_cpu = cpu_now() - c0;
    double rel_ps = fabs(nr.saddle.energy - sr.saddle.energy) / fabs(sr.saddle.energy);
    printf("| code | method | status | index (exact) | E_saddle | barrier forward | barrier "
           "backward | max force | evaluations | wall s | CPU s |\n"
           "|---|---|---|---|---|---|---|---|---|---|---|\n");
    printf("| pucker | min-mode (%s climb: %ld following steps, %ld Lanczos runs, %ld Hv) + Newton "
           "(%d steps, %ld factorisations) | "
           "%s | %ld (%s) | %.15g | %.12g | %.12g | %.1e | %ld | %.2f | %.2f |\n",
           pk_saddle_climb_name(so.climb), sr.follow_iterations, sr.lanczos_runs, sr.hv_products,
           sr.newton_iterations, sr.factorizations, pk_landscape_status_name(sr.status),
           sr.saddle.index, sr.saddle.index_exact ? "yes" : "no", sr.saddle.energy,
           sr.barrier_forward, sr.barrier_backward, sr.saddle.max_grad, sr.evaluations, s_wall,
           s_cpu);
    if (use_neb)
        printf("| pucker | CI-NEB, %d images + Newton (%ld band steps, %d Newton steps) | %s | %ld "
               "(%s) | %.15g | %.12g | %.12g | %.1e | %ld | %.2f | %.2f |\n",
               no.n_images, nr.band_iterations, nr.newton_iterations,
               pk_landscape_status_name(nr.status), nr.saddle.index,
               nr.saddle.index_exact ? "yes" : "no", nr.saddle.energy, nr.barrier_forward,
               nr.barrier_backward, nr.saddle.max_grad, nr.evaluations, b_wall, b_cpu);
    fflush(stdout);
    int rc = 0;
    if (!(rel_ps <= 1e-9)) { /* issue 13: path and saddle agree to 1e-9 relative */
        printf("\npucker's path and saddle DISAGREE: relative %.1e\n", rel_ps);
        rc = 1;
    }
    if (!use_lammps) {
        printf("\nLAMMPS skipped (--no-lammps, or no lmp / mpirun on PATH).\n");
        goto done;
    }

    /* -- LAMMPS: the files -- */
    mkdir("build", 0777);
    mkdir(WORKDIR, 0777);
    char data[256], fin[256], in1[256], in2[256], log1[256], log2[256], cmd[4096];
    snprintf(data, sizeof data, WORKDIR "/zigzag-R%ld.data", R);
    snprintf(fin, sizeof fin, WORKDIR "/zigzag-R%ld.final", R);
    snprintf(in1, sizeof in1, WORKDIR "/zigzag-R%ld-stage1.in", R);
    snprintf(in2, sizeof in2, WORKDIR "/zigzag-R%ld-stage2.in", R);
    snprintf(log1, sizeof log1, WORKDIR "/zigzag-R%ld-stage1.log", R);
    snprintf(log2, sizeof log2, WORKDIR "/zigzag-R%ld-stage2.log", R);
    double rest[16];
    pk_params p = pk_model_params(m);
    int n_types = write_data(m, x0, data, rest);
    /* the other minimum shifted so that its mean node position is the start's, as pk_neb does:
     * a rigid translation between the endpoints (0.3 a0 in z at R = 16) is part of the linear
     * interpolation otherwise, takes most of the band's length, and the flip itself falls between
     * two replicas (measured: the impurity jumped by 0.85 a0 from replica 4 to 5) */
    double *x1 = malloc(pk_model_n_dof(m) * sizeof *x1);
    if (!x1)
        exit(1);
    memcpy(x1, x_other, pk_model_n_dof(m) * sizeof *x1);
    for (int a = 0; a < 3; a++) {
        double sh = 0.0;
        for (size_t i = 0; i < nn; i++)
            sh += x0[3 * i + a] - x1[3 * i + a];
        sh /= (double)nn;
        for (size_t i = 0; i < nn; i++)
            x1[3 * i + a] += sh;
    }
    write_coords(m, x1, fin);
    free(x1);
    write_neb_input(in1, data, n_types, rest, p.k, p.kappa_tilde, 1, fin, NULL, 0, 0);
    const char *env = "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1";
    double lmp_cpu = children_cpu(), t1 = 0.0;
    neb_log l1;
    memset(&l1, 0, sizeof l1);
    replica_log r_start, r_end, r_mid1;
    memset(&r_start, 0, sizeof r_start);
    r_end = r_mid1 = r_start;
    char dump_a[256], fin2[256], data2[256];
    snprintf(fin2, sizeof fin2, WORKDIR "/zigzag-R%ld-stage2.final", R);
    if (near_saddle > 0.0) {
        /* -- stage 2 only, its ends near pucker's saddle: s - h v and s + 2 h v, v its negative
         * mode (the lowest eigenvector, pk_hessian_check with the cell fixed), h = --near-saddle
         * / max |v| (a0, as pk_saddle's descent_step), s shifted to x0's mean node position. The
         * ends lie below the saddle (E ~ E_s - |lambda| h^2 / 2) on either side of its ridge;
         * asymmetric, so that the interpolated middle replica starts at s + h v / 2, not on the
         * saddle itself (symmetric ends put it there: LAMMPS stopped after 2 steps at R = 16). A
         * "best recipe" for LAMMPS that uses pucker's answer: a lower bound on what LAMMPS'
         * climb costs, from next to the saddle and without stage 1. -- */
        size_t nd = pk_model_n_dof(m);
        const double *xs = pk_saddle_state(s, 0);
        double *xa = malloc(nd * sizeof *xa), *xb = malloc(nd * sizeof *xb),
               *v = malloc(nd * sizeof *v);
        if (!xa || !xb || !v)
            exit(1);
        pk_hessian *hs = pk_hessian_create(m, &err);
        pk_hessian_opts ho = pk_hessian_opts_default();
        ho.fix_cell = 1;
        ho.n_eigen = 1;
        pk_hessian_result hr;
        if (!hs || pk_hessian_check(hs, xs, &ho, &hr, v, NULL, &err) != PK_OK)
            die("the saddle's negative mode", &err);
        pk_hessian_destroy(hs);
        double vmax = 0.0, sh[3];
        for (size_t k = 0; k < 3 * nn; k++)
            vmax = fmax(vmax, fabs(v[k]));
        for (int a = 0; a < 3; a++) {
            sh[a] = 0.0;
            for (size_t i = 0; i < nn; i++)
                sh[a] += x0[3 * i + a] - xs[3 * i + a];
            sh[a] /= (double)nn;
        }
        double h = near_saddle / vmax;
        for (size_t k = 0; k < nd; k++) {
            double vs = xs[k] + (k < 3 * nn ? sh[k % 3] : 0.0);
            double dk = k < 3 * nn ? h * v[k] : 0.0; /* the cell stays fixed */
            xa[k] = vs - dk;
            xb[k] = vs + 2.0 * dk;
        }
        printf("\nLAMMPS: no stage 1; stage 2's ends at the saddle - %g and + 2 x %g a0 (max) "
               "along its negative mode (lambda %.6g).\n",
               near_saddle, near_saddle, hr.eigen[0]);
        snprintf(data2, sizeof data2, WORKDIR "/zigzag-R%ld-stage2.data", R);
        write_data(m, xa, data2, rest);
        write_coords(m, xb, fin2);
        free(xa);
        free(xb);
        free(v);
        write_neb_input(in2, data2, n_types, rest, p.k, p.kappa_tilde, 2, fin2, NULL, n_rep2,
                        n_steps2);
        printf("LAMMPS stage 2:");
    } else {
        /* -- stage 1: the plain band of 8 replicas -- */
        snprintf(cmd, sizeof cmd,
                 "%s %s --oversubscribe -np %d %s -partition %dx1 -in %s -log %s -screen none "
                 "-nocite",
                 env, mpirun, N_REPLICA, lmp, N_REPLICA, in1, log1);
        printf("\nLAMMPS stage 1: %s\n", cmd);
        fflush(stdout);
        t1 = run_cmd(cmd);
        l1 = parse_universe(log1, N_REPLICA);
        if (t1 < 0.0 || !l1.ok) {
            printf("LAMMPS stage 1 failed: see %s\n", log1);
            rc = 1;
            goto done;
        }
        r_start = parse_replica(log1, 0);
        r_end = parse_replica(log1, N_REPLICA - 1);
        r_mid1 = parse_replica(log1, 1);
        if (!r_start.ok || !r_end.ok || !r_mid1.ok) {
            printf("LAMMPS replica logs incomplete: see %s.N\n", log1);
            rc = 1;
            goto done;
        }
        /* the adjacent pair (a, a + 1) of replicas (0-based) with the highest lower energy */
        int top = 0;
        for (int i = 1; i < N_REPLICA - 1; i++)
            if (fmin(l1.pe[i], l1.pe[i + 1]) > fmin(l1.pe[top], l1.pe[top + 1]))
                top = i;
        char dump_b[256];
        snprintf(dump_a, sizeof dump_a, WORKDIR "/stage1.%d.dump", top + 1); /* 1-based */
        snprintf(dump_b, sizeof dump_b, WORKDIR "/stage1.%d.dump", top + 2);
        dump_to_coords(dump_b, fin2, nn);
        write_neb_input(in2, data, n_types, rest, p.k, p.kappa_tilde, 2, fin2, dump_a, n_rep2,
                        n_steps2);
        printf("LAMMPS stage 2 between replicas %d and %d of stage 1 (1-based):", top + 1, top + 2);
    }
    snprintf(cmd, sizeof cmd,
             "%s %s --oversubscribe -np %d %s -partition %dx1 -in %s -log %s -screen none -nocite",
             env, mpirun, n_rep2, lmp, n_rep2, in2, log2);
    printf(" %d replicas, at most %ld steps: %s\n", n_rep2, n_steps2, cmd);
    fflush(stdout);
    double t2 = run_cmd(cmd);
    lmp_cpu = children_cpu() - lmp_cpu;
    neb_log l2 = parse_universe(log2, n_rep2);
    if (t2 < 0.0 || !l2.ok) {
        printf("LAMMPS stage 2 failed: see %s\n", log2);
        rc = 1;
        goto done;
    }
    /* the climbing replica: the highest of the last output line (ends held) */
    int i_climb = 1;
    for (int i = 2; i < n_rep2 - 1; i++)
        if (l2.pe[i] > l2.pe[i_climb])
            i_climb = i;
    replica_log r_sad = parse_replica(log2, i_climb);
    if (!r_sad.ok) {
        printf("LAMMPS replica logs incomplete: see %s.N\n", log2);
        rc = 1;
        goto done;
    }
    /* the minima: LAMMPS' own end replicas of stage 1, or pucker's (no stage 1) */
    double e_start = r_start.ok ? r_start.energy : sr.energy_from;
    double e_end = r_end.ok ? r_end.energy : e_other;
    double e_sad = r_sad.energy;
    double bf = e_sad - e_start, bb = e_sad - e_end;
    double rel_e0 = fabs(e_start - sr.energy_from) / fabs(sr.energy_from);
    double rel_e1 = fabs(e_end - e_other) / fabs(e_other);
    /* the pucker saddle LAMMPS' is closest to: the min-mode search's, or the band's where that is
     * a proved saddle too (at R = 16 both are the same; at R = 48 the band fails, docs) */
    int vs_band = nr.status == PK_LANDSCAPE_SADDLE &&
                  fabs(e_sad - nr.saddle.energy) < fabs(e_sad - sr.saddle.energy);
    double e_ref = vs_band ? nr.saddle.energy : sr.saddle.energy;
    double b_ref = vs_band ? nr.barrier_forward : sr.barrier_forward;
    double rel_s = fabs(e_sad - e_ref) / fabs(e_ref);
    double rel_b = fabs(bf - b_ref) / fabs(b_ref);
    int conv = r_sad.fmax < LMP_TOL2;
    long lmp_evals = (r_mid1.ok ? r_mid1.evaluations : 0) + r_sad.evaluations;
    printf("\n| LAMMPS | ");
    if (l1.ok)
        printf("stage 1: plain NEB, %d replicas (%ld steps, max force %.1e); ", N_REPLICA, l1.steps,
               r_mid1.fmax);
    printf("stage 2: climbing, %d replicas (%ld steps, climbing replica %d) | %s | - | %.15g | "
           "%.12g | %.12g | %.1e | %ld per replica | %.1f (%.1f + %.1f; %d, then %d ranks on %ld "
           "cores) | %.1f |\n",
           n_rep2, l2.steps, i_climb + 1, conv ? "converged" : "NOT converged", e_sad, bf, bb,
           r_sad.fmax, lmp_evals, t1 + t2, t1, t2, l1.ok ? N_REPLICA : 0, n_rep2,
           sysconf(_SC_NPROCESSORS_ONLN), lmp_cpu);
    printf("\nAgreement with pucker's %s saddle (relative): zigzag minimum %.1e, other minimum "
           "%.1e%s, saddle %.1e, forward barrier %.1e (LAMMPS' max force component %.1e).\n",
           vs_band ? "band" : "min-mode", rel_e0, rel_e1,
           l1.ok ? "" : " (pucker's minima: no stage 1)", rel_s, rel_b, r_sad.fmax);
    if (!conv || !(rel_b <= MATCH_RTOL) || !(rel_e0 <= 1e-9)) {
        printf("NO TIMES COMPARED: LAMMPS %s, barrier relative difference %.1e (> %g?)\n",
               conv ? "converged" : "did not converge", rel_b, MATCH_RTOL);
        rc = 1;
    } else {
        printf("Time to this saddle: LAMMPS %.1f s wall, %.1f s CPU (all stages, all ranks) vs "
               "pucker's min-mode search + Newton + proof + both minima %.2f s wall, %.2f s CPU "
               "(%.1fx the wall time, %.1fx the CPU time) and pucker's band + Newton + proof "
               "%.2f s wall, %.2f s CPU (%s); pucker's max |grad| %.1e vs LAMMPS' max force "
               "%.1e (%.0fx tighter), its index proved.\n",
               t1 + t2, lmp_cpu, s_wall, s_cpu, (t1 + t2) / s_wall, lmp_cpu / s_cpu, b_wall, b_cpu,
               pk_landscape_status_name(nr.status), sr.saddle.max_grad, r_sad.fmax,
               r_sad.fmax / fmax(sr.saddle.max_grad, 1e-300));
    }
    printf("Load average at the end: %.2f.\n", load_average());
done:
    pk_neb_destroy(b);
    pk_saddle_destroy(s);
    free(x0);
    pk_model_destroy(m);
    return rc;
}
