/* Thread control of the libraries pucker calls: OpenBLAS's thread count (process-wide) and
 * OpenMP's max-active-levels of the calling thread, the switch that CHOLMOD's OpenMP loops see.
 * The only place that names these foreign symbols (src/util/threads.c); every setter returns the
 * previous value so that the caller can restore it (no global switch is left flipped). */
#ifndef PUCKER_THREADS_INTERNAL_H
#define PUCKER_THREADS_INTERNAL_H

/* Set the number of OpenBLAS threads to n_threads (>= 1) and return the previous number. The
 * setting is process-wide: restore it with pk_blas_threads_set(previous) when done. */
int pk_blas_threads_set(int n_threads);

/* Disable OpenMP parallel regions for the calling thread (max-active-levels 0) and return the
 * previous max-active-levels, to be given to pk_omp_levels_restore afterwards. */
int pk_omp_levels_off(void);
void pk_omp_levels_restore(int saved);

#endif
