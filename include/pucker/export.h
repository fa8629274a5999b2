/* Exports of relaxed states for other programs: extended XYZ (ASE, OVITO), VTK XML PolyData .vtp
 * of the triangulated sheet (ParaView) with a .pvd index for a series, and CSV. A state is a
 * model and its coordinates (model.h layout), as pk_state_load (store.h) or a catalog
 * (catalog.h) give them; this module reads no files. Formats in docs/cli.md ("pucker export"). */
#ifndef PUCKER_EXPORT_H
#define PUCKER_EXPORT_H

#include <stddef.h>
#include <stdio.h>

#include "pucker/error.h"
#include "pucker/model.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum {
    PK_EXPORT_XYZ = 0, /* extended XYZ: one frame per state, frames concatenated */
    PK_EXPORT_VTP = 1, /* VTK XML PolyData (ASCII), one file per state */
    PK_EXPORT_CSV = 2, /* one row per node, a header line before the first frame */
} pk_export_format;

/* "xyz", "vtp", "csv" into *fmt. PK_OK or PK_EINVAL naming the bad name. */
int pk_export_format_parse(const char *name, pk_export_format *fmt, pk_err *err);
/* "xyz", "vtp" or "csv"; "unknown" otherwise. */
const char *pk_export_format_name(pk_export_format fmt);

/* What is written besides the geometry. */
typedef struct {
    double gamma;      /* as reported with the state; NaN = not written */
    const char *label; /* free text (e.g. "minimum 3 ++--"); NULL = none. Written quoted in
                          XYZ (a '"' becomes '\''), as a string field in VTP, not in CSV */
    long frame;        /* frame number in a series (CSV column, XYZ/VTP field); default 0 */
    int csv_header;    /* CSV: write the header line (the first frame of a file); default 1 */
} pk_export_info;

/* gamma NaN, no label, frame 0, csv_header 1. */
pk_export_info pk_export_info_default(void);

/* Write state x of model m to out in format fmt. Per node: Cartesian position (a0), height
 * z - mean z (a0), impurity index (-1 for host nodes), spin (+1, -1, 0 from pk_spins_classify
 * with default options on the impurity heights of pk_observe; 0 for host nodes), and the node's
 * share of the stretching and bending energy (pk_energy_node_split). Per face (VTP): the bending
 * energy kt (1 - n_a . n_b) of each hinge split half to each of its two faces, so that the faces
 * sum to the bending energy. Per state: total energy, cell vectors F*A1, F*A2 (periodic in x, y).
 * VTP: a face that crosses the periodic boundary gets its own copies of the corners beyond it
 * (point array "node" gives each point's node), so the sheet is drawn without wrap-around
 * triangles. info may be NULL (defaults). Returns PK_OK, PK_EINVAL (NULL argument, unknown
 * format), PK_ENOMEM, or PK_EIO when the stream reports a write error. */
int pk_export_write(FILE *out, pk_export_format fmt, const pk_model *m, const double *x,
                    const pk_export_info *info, pk_err *err);

/* Write a ParaView collection (.pvd) listing n VTP files (names as given, relative to the .pvd's
 * directory) with times[i] as their time steps (NULL: 0, 1, 2, ...). PK_OK, PK_EINVAL, PK_EIO. */
int pk_export_write_pvd(FILE *out, const char *const *files, const double *times, size_t n,
                        pk_err *err);

#ifdef __cplusplus
}
#endif
#endif
