/* Sparsity pattern of the Hessian's node block: which nodes share an energy term (bonds, the
 * faces, the four corners of each hinge). Depends on the mesh only; built once per object. */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "stability/hessian_internal.h"

/* -- node coupling graph (depends on the mesh only) -- */

static int pair_cmp(const void *pa, const void *pb)
{
    const size_t *a = pa, *b = pb;
    if (a[0] != b[0])
        return a[0] < b[0] ? -1 : 1;
    if (a[1] != b[1])
        return a[1] < b[1] ? -1 : 1;
    return 0;
}

void hs_graph_free(node_graph *g)
{
    free(g->start);
    free(g->lower);
    g->start = g->lower = NULL;
}

int hs_graph_from_pairs(node_graph *g, size_t *pairs, size_t np)
{
    qsort(pairs, np, 2 * sizeof *pairs, pair_cmp);
    size_t nu = 0;
    for (size_t k = 0; k < np; k++) {
        if (nu > 0 && pairs[2 * k] == pairs[2 * (nu - 1)] &&
            pairs[2 * k + 1] == pairs[2 * (nu - 1) + 1])
            continue;
        pairs[2 * nu] = pairs[2 * k];
        pairs[2 * nu + 1] = pairs[2 * k + 1];
        nu++;
    }
    g->lower = malloc((nu ? nu : 1) * sizeof *g->lower);
    if (!g->lower) {
        free(pairs);
        hs_graph_free(g);
        return PK_ENOMEM;
    }
    for (size_t k = 0; k < nu; k++) {
        g->start[pairs[2 * k] + 1]++;
        g->lower[k] = pairs[2 * k + 1];
    }
    for (size_t j = 0; j < g->n; j++)
        g->start[j + 1] += g->start[j];
    free(pairs);
    return PK_OK;
}

int hs_graph_build(const pk_mesh *mesh, node_graph *g)
{
    size_t nb = mesh->n_bonds, nf = mesh->n_faces;
    g->n = mesh->n_nodes;
    g->start = NULL;
    g->lower = NULL;
    /* at most one pair per bond, three per face and nine per hinge (= bond) */
    if (nb > SIZE_MAX / (2 * 16 * sizeof(size_t)) || nf > SIZE_MAX / (2 * 16 * sizeof(size_t)))
        return PK_ENOMEM;
    size_t cap = nb + 9 * nb + 3 * nf, np = 0;
    size_t *pairs = malloc(2 * cap * sizeof *pairs);
    g->start = calloc(g->n + 1, sizeof *g->start);
    if (!pairs || !g->start) {
        free(pairs);
        hs_graph_free(g);
        return PK_ENOMEM;
    }
#define ADD_PAIR(u, v)                                                                             \
    do {                                                                                           \
        size_t u_ = (u), v_ = (v);                                                                 \
        if (u_ != v_) {                                                                            \
            pairs[2 * np] = u_ > v_ ? u_ : v_;                                                     \
            pairs[2 * np + 1] = u_ > v_ ? v_ : u_;                                                 \
            np++;                                                                                  \
        }                                                                                          \
    } while (0)
    for (size_t b = 0; b < nb; b++)
        ADD_PAIR(mesh->bonds[b].i, mesh->bonds[b].j);
    for (size_t f = 0; f < nf; f++) {
        const pk_face *fc = &mesh->faces[f];
        ADD_PAIR(fc->a, fc->b);
        ADD_PAIR(fc->a, fc->c);
        ADD_PAIR(fc->b, fc->c);
    }
    for (size_t h = 0; h < nb; h++) {
        const pk_face *fa = &mesh->faces[mesh->hinge_faces[2 * h]];
        const pk_face *fb = &mesh->faces[mesh->hinge_faces[2 * h + 1]];
        size_t ca[3] = {fa->a, fa->b, fa->c}, cb[3] = {fb->a, fb->b, fb->c};
        for (int u = 0; u < 3; u++)
            for (int v = 0; v < 3; v++)
                ADD_PAIR(ca[u], cb[v]);
    }
#undef ADD_PAIR
    return hs_graph_from_pairs(g, pairs, np);
}
