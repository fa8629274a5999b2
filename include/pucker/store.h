/* HDF5 state files of pucker: single relaxed states written by `pucker relax --save`. HDF5 is
 * used only by the storage layer (src/explorer/: store.c, catalog*.c, h5_internal.h).
 * Layout in docs/state-file.md; readable with h5py without pucker. */
#ifndef PUCKER_STORE_H
#define PUCKER_STORE_H

#include "pucker/energy.h"
#include "pucker/error.h"
#include "pucker/model.h"

#ifdef __cplusplus
extern "C" {
#endif

#define PK_STATE_FORMAT "pucker-state"
#define PK_STATE_SCHEMA 1

/* What is known about a state beyond the model and coordinates. */
typedef struct {
    double gamma;          /* as reported (convention below) */
    pk_omega0_conv omega0; /* convention behind gamma */
    pk_energy_parts energy;
    double max_grad;
    char method[16]; /* "fire", "lbfgs", ... */
    int converged;
} pk_state_info;

pk_state_info pk_state_info_default(void);

/* Write model m and state x (model.h layout) to `path`. The file is written under a unique
 * temporary name in the same directory ("<path>.tmp-XXXXXX"), synced and renamed into place, so
 * an existing file is never left half written; on failure the temporary is removed. Returns
 * PK_OK, PK_EINVAL (no path), PK_EIO (cannot create, write, sync or rename: the message gives the
 * system's reason, e.g. "File too large" under a file-size limit, "No space left on device") or
 * PK_ENOMEM. */
int pk_state_save(const char *path, const pk_model *m, const double *x, const pk_state_info *info,
                  pk_err *err);

/* Read a state file: rebuilds the model (*model, owned by the caller, pk_model_destroy) and the
 * coordinates (*x, malloc'ed, caller frees), and fills *info. Returns PK_OK, PK_EIO
 * (missing/unreadable), PK_EFORMAT (not a pucker state file, other schema, missing or mistyped
 * datasets) or PK_EINVAL (inconsistent contents). */
int pk_state_load(const char *path, pk_model **model, double **x, pk_state_info *info, pk_err *err);

#ifdef __cplusplus
}
#endif
#endif
