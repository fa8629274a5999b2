/* Parameter scans: the same model relaxed at a list of gamma (or eps) values, each from a fresh
 * initial condition (the paper's protocol: impurity nodes displaced by +-dz, all else flat), one
 * relaxation per thread. Results do not depend on the number of threads: each point is an
 * independent relaxation and results are stored by index. */
#ifndef PUCKER_SCAN_H
#define PUCKER_SCAN_H

#include <stddef.h>

#include "pucker/energy.h"
#include "pucker/error.h"
#include "pucker/model.h"
#include "pucker/relax.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum {
    PK_SCAN_GAMMA = 0, /* values are gamma; kt = 4 Omega0 k / (3 gamma) at fixed k, eps */
    PK_SCAN_EPS = 1,   /* values are eps; k, kt fixed */
    PK_SCAN_KAPPA_TILDE = 2,
} pk_scan_param;

typedef struct {
    pk_scan_param param;
    pk_omega0_conv omega0; /* convention for gamma */
    const double *values;  /* n_values parameter values (borrowed) */
    size_t n_values;
    const signed char *spins; /* initial pattern, pk_model_n_impurities entries (borrowed) */
    double dz;                /* initial displacement, a0 */
    int with_flat;            /* also relax the flat (2D) state at each point */
    pk_relax_opts relax;      /* relaxation options; relax.flat = 1 scans the flat state only */
    int n_threads;            /* >= 1 */
    /* progress callback (may be NULL), called from worker threads under a lock after each point */
    void (*progress)(size_t done, size_t total, void *data);
    void *progress_data;
} pk_scan_opts;

pk_scan_opts pk_scan_opts_default(void);

/* One point of a scan. heights: n_impurities doubles owned by the result set. */
typedef struct {
    double value; /* the scanned parameter */
    double eps, k, kappa_tilde, gamma;
    pk_relax_result relax;
    pk_energy_parts flat; /* with_flat: energy of the relaxed flat state (else zeros) */
    int flat_converged;
    double rms_height, mean_z, delta_area;
    double *heights;
    int status; /* PK_OK, or the error code of this point (message in msg) */
    char msg[256];
} pk_scan_point;

typedef struct {
    size_t n_points, n_impurities;
    pk_scan_point *points;
} pk_scan_result;

/* Run the scan over `base` (its parameters other than the scanned one are kept). Returns PK_OK
 * when the scan ran (individual points may have failed: see points[i].status), PK_EINVAL for
 * bad options, PK_ENOMEM. The caller frees res with pk_scan_result_free. */
int pk_scan(const pk_model *base, const pk_scan_opts *opts, pk_scan_result *res, pk_err *err);
void pk_scan_result_free(pk_scan_result *res);

#ifdef __cplusplus
}
#endif
#endif
