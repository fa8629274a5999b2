/* Clocks and machine load for the benchmark programs (each bench .c file is its own executable). */
#ifndef PUCKER_BENCH_UTIL_H
#define PUCKER_BENCH_UTIL_H

#include <math.h>
#include <stdio.h>
#include <time.h>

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

#endif
