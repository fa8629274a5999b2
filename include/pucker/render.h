/* Pictures of a state as SVG (paper Figs. lattice, zigzag, checker, isingstates): a top-down map
 * of the impurities (up red, down blue, flat grey; disc area growing with |height|) over the host
 * lattice, and a perspective view of the surface with a chosen vertical magnification. */
#ifndef PUCKER_RENDER_H
#define PUCKER_RENDER_H

#include <stdio.h>

#include "pucker/error.h"
#include "pucker/model.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum {
    PK_RENDER_TOP = 0,         /* top-down map */
    PK_RENDER_PERSPECTIVE = 1, /* shaded 3D view */
} pk_render_kind;

typedef struct {
    pk_render_kind kind;
    int width_px;         /* image width; height follows the aspect ratio; 800 */
    int tiles;            /* periodic copies per direction drawn (top view); 1 */
    double magnify;       /* perspective: vertical magnification; 10 */
    double elevation_deg; /* perspective: camera elevation above the plane; 35 */
    double azimuth_deg;   /* perspective: camera azimuth; -60 */
    double flat_height;   /* |height| below this counts as flat (grey), a0; 1e-3 */
    const char *title;    /* optional caption (copied into the SVG), may be NULL */
} pk_render_opts;

pk_render_opts pk_render_opts_default(void);

/* Write an SVG picture of state x (model.h layout) of model m to f. heights (n_impurities, may be
 * NULL) gives the impurity heights used for colours (default: z minus mean z). Returns PK_OK,
 * PK_EINVAL (bad options), PK_ENOMEM or PK_EIO (write error). */
int pk_render_svg(const pk_model *m, const double *x, const double *heights,
                  const pk_render_opts *opts, FILE *f, pk_err *err);

#ifdef __cplusplus
}
#endif
#endif
