/* Clocks and machine load for the benchmark programs (each bench .c file is its own executable). */
#ifndef PUCKER_BENCH_UTIL_H
#define PUCKER_BENCH_UTIL_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "pucker/pucker.h"

/* Wall-clock seconds (monotonic). */
static inline double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* CPU seconds of the whole process, all threads: immune to time sharing with other jobs. */
static inline double cpu_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* One-minute load average (NaN if unreadable): the tables print it, as the machine is shared. */
static inline double load_average(void)
{
    FILE *f = fopen("/proc/loadavg", "r");
    double l1 = NAN;
    if (f && fscanf(f, "%lf", &l1) != 1)
        l1 = NAN;
    if (f)
        fclose(f);
    return l1;
}

/* The benchmarks' membrane: triangular host, hexagonal domain of radius R, (4,4) impurity array,
 * k = 1, dilation eps, gamma with the paper's linear Omega0. Exits on error. */
static inline pk_model *bench_model(long R, double eps, double gamma)
{
    pk_cell c = pk_cell_hex(R);
    pk_impurities imp = {PK_IMP_ARRAY, 4, 4, 0, NULL};
    pk_params p = {eps, 1.0,
                   pk_kappa_tilde_for_gamma(PK_LATTICE_TRI, eps, 1.0, gamma, PK_OMEGA0_LINEAR)};
    pk_err err;
    pk_model *m = pk_model_create(PK_LATTICE_TRI, &c, &imp, &p, &err);
    if (!m) {
        fprintf(stderr, "bench: %s\n", err.msg);
        exit(1);
    }
    return m;
}

#endif
