/* Disconnectivity graphs (Becker & Karplus, J. Chem. Phys. 106, 1495 (1997)) of a network of
 * minima and saddles: at energy levels spaced evenly from the highest saddle down, the minima
 * below the level that are joined by saddles below it form one superbasin; the graph draws each
 * superbasin as a node, joined to the superbasins it splits into one level lower, and each
 * minimum as a line down to its energy. Works on arrays (energies in any one unit); the CLI
 * (pucker landscape) builds them from a catalog's network. */
#ifndef PUCKER_DISCONNECTIVITY_H
#define PUCKER_DISCONNECTIVITY_H

#include <stddef.h>

#include "pucker/error.h"

#ifdef __cplusplus
extern "C" {
#endif

/* A saddle between minima a and b at energy level e (>= both minima's energies). */
typedef struct {
    size_t a, b;
    double e;
} pk_dgraph_edge;

typedef struct {
    int n_levels;   /* levels from the highest saddle down to the lowest minimum; default 20 */
    int n_labelled; /* lowest minima labelled in the figure; default 5 */
} pk_dgraph_opts;

pk_dgraph_opts pk_dgraph_opts_default(void);

/* One superbasin at one level. */
typedef struct {
    int level;       /* 0 = top */
    long parent;     /* node one level up, -1 for a top node */
    size_t lowest;   /* its lowest minimum */
    size_t n_minima; /* minima in it */
    double x;        /* horizontal position in the layout, in [0, n_minima of the graph) */
} pk_dgraph_node;

typedef struct pk_dgraph pk_dgraph; /* opaque */

/* Build the graph of n_min minima (energies e_min) and n_edges saddles (copied). Edges whose
 * ends are out of range or whose level is below an end's energy are refused (PK_EINVAL naming
 * the edge). NULL with err set on failure (PK_EINVAL, PK_ENOMEM). */
pk_dgraph *pk_dgraph_build(size_t n_min, const double *e_min, size_t n_edges,
                           const pk_dgraph_edge *edges, const pk_dgraph_opts *o, pk_err *err);
void pk_dgraph_destroy(pk_dgraph *g);

size_t pk_dgraph_n_nodes(const pk_dgraph *g);
const pk_dgraph_node *pk_dgraph_node_at(const pk_dgraph *g, size_t i);
/* The energy of level k (0 = top). */
double pk_dgraph_level(const pk_dgraph *g, int k);
/* The deepest node holding minimum j, and j's horizontal position. */
long pk_dgraph_leaf_node(const pk_dgraph *g, size_t j);
double pk_dgraph_leaf_x(const pk_dgraph *g, size_t j);

/* Write the graph as SVG to path: the energy axis (unit text axis_label), the lines, the
 * n_labelled lowest minima labelled with labels[j] (may be NULL: their ids), minima coloured by
 * colour_value[j] in [0, 1] (may be NULL: black). PK_OK or PK_EIO naming the file. */
int pk_dgraph_write_svg(const pk_dgraph *g, const char *path, const char *const *labels,
                        const double *colour_value, const char *axis_label, pk_err *err);

/* The same figure as a PNG image (1800 x 1200 pixels, RGB, white background; cairo's image
 * surface, text in cairo's toy font API). Arguments as pk_dgraph_write_svg. PK_OK, PK_EIO naming
 * the file, PK_ENOMEM. */
int pk_dgraph_write_png(const pk_dgraph *g, const char *path, const char *const *labels,
                        const double *colour_value, const char *axis_label, pk_err *err);

#ifdef __cplusplus
}
#endif
#endif
