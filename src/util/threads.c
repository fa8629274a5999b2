/* Thread control of OpenBLAS and OpenMP (src/util/threads_internal.h). OpenBLAS and libgomp
 * (CHOLMOD's OpenMP runtime, linked by the Makefile) export these functions; they are declared
 * here rather than through cblas.h/omp.h so that no other header of theirs is needed. */
#include "util/threads_internal.h"

int openblas_get_num_threads(void);
void openblas_set_num_threads(int n_threads);
int omp_get_max_active_levels(void);
void omp_set_max_active_levels(int max_levels);

int pk_blas_threads_set(int n_threads)
{
    int previous = openblas_get_num_threads();
    openblas_set_num_threads(n_threads);
    return previous;
}

int pk_omp_levels_off(void)
{
    int saved = omp_get_max_active_levels();
    omp_set_max_active_levels(0);
    return saved;
}

void pk_omp_levels_restore(int saved)
{
    omp_set_max_active_levels(saved);
}
