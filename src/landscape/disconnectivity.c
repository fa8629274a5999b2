/* Disconnectivity graphs (disconnectivity.h; Becker & Karplus, J. Chem. Phys. 106, 1495 (1997)):
 * superbasins by union-find at each energy level, a planar layout (children ordered by their
 * lowest minimum), and a drawing as SVG or as PNG (cairo's image surface, the same layout). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cairo.h>

#include "pucker/disconnectivity.h"
#include "util/util_internal.h"

struct pk_dgraph {
    size_t n_min, n_nodes;
    int n_levels, n_labelled;
    double *e_min, *levels, *leaf_x;
    long *leaf_node;
    pk_dgraph_node *nodes;
};

pk_dgraph_opts pk_dgraph_opts_default(void)
{
    pk_dgraph_opts o = {20, 5};
    return o;
}

void pk_dgraph_destroy(pk_dgraph *g)
{
    if (!g)
        return;
    free(g->e_min);
    free(g->levels);
    free(g->leaf_x);
    free(g->leaf_node);
    free(g->nodes);
    free(g);
}

static size_t find(size_t *p, size_t i)
{
    while (p[i] != i)
        i = p[i] = p[p[i]];
    return i;
}

/* -- layout: depth-first, the items of a node (children and minima ending there) by energy -- */

typedef struct {
    double e;
    long node; /* >= 0: a child node; else -1 - minimum */
} item;

static int by_energy(const void *a, const void *b)
{
    const item *x = a, *y = b;
    if (x->e != y->e)
        return x->e < y->e ? -1 : 1;
    return x->node < y->node ? -1 : x->node > y->node;
}

/* 0, or -1 out of memory (the layout is then incomplete) */
static int place(pk_dgraph *g, long v, double *next, item *buf)
{
    size_t n = 0;
    for (size_t i = 0; i < g->n_nodes; i++)
        if (g->nodes[i].parent == v)
            buf[n++] = (item){g->e_min[g->nodes[i].lowest], (long)i};
    for (size_t j = 0; j < g->n_min; j++)
        if (g->leaf_node[j] == v)
            buf[n++] = (item){g->e_min[j], -1 - (long)j};
    qsort(buf, n, sizeof *buf, by_energy);
    item *mine = malloc((n ? n : 1) * sizeof *mine); /* buf is reused by the recursion */
    if (!mine)
        return -1;
    memcpy(mine, buf, n * sizeof *mine);
    int rc = 0;
    for (size_t i = 0; i < n && rc == 0; i++) {
        if (mine[i].node >= 0)
            rc = place(g, mine[i].node, next, buf);
        else
            g->leaf_x[-1 - mine[i].node] = (*next)++;
    }
    free(mine);
    return rc;
}

pk_dgraph *pk_dgraph_build(size_t n_min, const double *e_min, size_t n_edges,
                           const pk_dgraph_edge *edges, const pk_dgraph_opts *o, pk_err *err)
{
    pk_dgraph_opts d = pk_dgraph_opts_default();
    if (!o)
        o = &d;
    if (n_min == 0 || !e_min || (n_edges && !edges)) {
        pk_err_set(err, PK_EINVAL, "a disconnectivity graph needs minima (got %zu)", n_min);
        return NULL;
    }
    if (o->n_levels < 2 || o->n_levels > 1000 || o->n_labelled < 0) {
        pk_err_set(err, PK_EINVAL, "n_levels must be in 2..1000 and n_labelled >= 0 (got %d, %d)",
                   o->n_levels, o->n_labelled);
        return NULL;
    }
    double top = -INFINITY, bot = INFINITY;
    for (size_t j = 0; j < n_min; j++) {
        if (!isfinite(e_min[j])) {
            pk_err_set(err, PK_EINVAL, "minimum %zu has a non-finite energy", j);
            return NULL;
        }
        top = fmax(top, e_min[j]);
        bot = fmin(bot, e_min[j]);
    }
    for (size_t i = 0; i < n_edges; i++) {
        const pk_dgraph_edge *s = &edges[i];
        if (s->a >= n_min || s->b >= n_min || !isfinite(s->e) || s->e < e_min[s->a] ||
            s->e < e_min[s->b]) {
            pk_err_set(err, PK_EINVAL,
                       "saddle %zu (minima %zu, %zu at %g) is out of range or below a minimum", i,
                       s->a, s->b, s->e);
            return NULL;
        }
        top = fmax(top, s->e);
    }
    pk_dgraph *g = calloc(1, sizeof *g);
    size_t nl = (size_t)o->n_levels;
    size_t *par = malloc(n_min * sizeof *par);
    long *node_of = malloc(nl * n_min * sizeof *node_of); /* node of minimum j at level k */
    item *buf = malloc((n_min * (nl + 1) + 1) * sizeof *buf);
    if (!g || !par || !node_of || !buf)
        goto oom;
    g->n_min = n_min;
    g->n_levels = o->n_levels;
    g->n_labelled = o->n_labelled;
    g->e_min = malloc(n_min * sizeof *g->e_min);
    g->levels = malloc(nl * sizeof *g->levels);
    g->leaf_x = malloc(n_min * sizeof *g->leaf_x);
    g->leaf_node = malloc(n_min * sizeof *g->leaf_node);
    g->nodes = malloc(nl * n_min * sizeof *g->nodes);
    if (!g->e_min || !g->levels || !g->leaf_x || !g->leaf_node || !g->nodes)
        goto oom;
    memcpy(g->e_min, e_min, n_min * sizeof *e_min);
    /* the top level just above everything, the lowest one just above the lowest minimum */
    double range = top - bot > 0.0 ? top - bot : 1.0;
    double hi = top + 1e-3 * range, step = (hi - bot) / (double)nl;
    for (size_t k = 0; k < nl; k++)
        g->levels[k] = hi - (double)k * step;
    /* -- superbasins per level -- */
    for (size_t k = 0; k < nl; k++) {
        double L = g->levels[k];
        for (size_t j = 0; j < n_min; j++)
            par[j] = j;
        for (size_t i = 0; i < n_edges; i++)
            if (edges[i].e < L) {
                size_t ra = find(par, edges[i].a), rb = find(par, edges[i].b);
                if (ra != rb)
                    par[ra > rb ? ra : rb] = ra < rb ? ra : rb;
            }
        long *root_node = (long *)buf; /* n_min longs of scratch (buf is larger) */
        for (size_t j = 0; j < n_min; j++)
            root_node[j] = -1;
        for (size_t j = 0; j < n_min; j++) {
            node_of[k * n_min + j] = -1;
            if (!(e_min[j] < L))
                continue;
            size_t r = find(par, j);
            if (root_node[r] < 0) {
                /* components only split going down, so the first member's node one level up
                 * is the parent of the whole component */
                root_node[r] = (long)g->n_nodes++;
                g->nodes[root_node[r]] =
                    (pk_dgraph_node){(int)k, k > 0 ? node_of[(k - 1) * n_min + j] : -1, j, 0, 0.0};
            }
            long v = root_node[r];
            node_of[k * n_min + j] = v;
            pk_dgraph_node *nd = &g->nodes[v];
            nd->n_minima++;
            if (e_min[j] < e_min[nd->lowest])
                nd->lowest = j;
            g->leaf_node[j] = v;
        }
    }
    /* -- layout -- */
    double next = 0.0;
    size_t n_roots = 0;
    item *roots = malloc((g->n_nodes ? g->n_nodes : 1) * sizeof *roots);
    if (!roots)
        goto oom;
    for (size_t i = 0; i < g->n_nodes; i++)
        if (g->nodes[i].parent < 0)
            roots[n_roots++] = (item){e_min[g->nodes[i].lowest], (long)i};
    qsort(roots, n_roots, sizeof *roots, by_energy);
    int placed = 0;
    for (size_t i = 0; i < n_roots && placed == 0; i++)
        placed = place(g, roots[i].node, &next, buf);
    free(roots);
    if (placed != 0)
        goto oom;
    for (size_t i = 0; i < g->n_nodes; i++) {
        double lo = INFINITY, up = -INFINITY;
        size_t k = (size_t)g->nodes[i].level;
        for (size_t j = 0; j < n_min; j++)
            if (node_of[k * n_min + j] == (long)i) {
                lo = fmin(lo, g->leaf_x[j]);
                up = fmax(up, g->leaf_x[j]);
            }
        g->nodes[i].x = 0.5 * (lo + up);
    }
    free(par);
    free(node_of);
    free(buf);
    return g;
oom:
    pk_err_set(err, PK_ENOMEM, "out of memory building a disconnectivity graph of %zu minima",
               n_min);
    free(par);
    free(node_of);
    free(buf);
    pk_dgraph_destroy(g);
    return NULL;
}

size_t pk_dgraph_n_nodes(const pk_dgraph *g)
{
    return g ? g->n_nodes : 0;
}

const pk_dgraph_node *pk_dgraph_node_at(const pk_dgraph *g, size_t i)
{
    return g && i < g->n_nodes ? &g->nodes[i] : NULL;
}

double pk_dgraph_level(const pk_dgraph *g, int k)
{
    return g && k >= 0 && k < g->n_levels ? g->levels[k] : NAN;
}

long pk_dgraph_leaf_node(const pk_dgraph *g, size_t j)
{
    return g && j < g->n_min ? g->leaf_node[j] : -1;
}

double pk_dgraph_leaf_x(const pk_dgraph *g, size_t j)
{
    return g && j < g->n_min ? g->leaf_x[j] : NAN;
}

/* -- drawing, both formats -- */

/* The bottom of the energy axis: the lowest minimum less 2 % of the span up to the top level. */
static double energy_bottom(const pk_dgraph *g)
{
    double etop = g->levels[0], ebot = INFINITY;
    for (size_t j = 0; j < g->n_min; j++)
        ebot = fmin(ebot, g->e_min[j]);
    double span = etop - ebot > 0 ? etop - ebot : 1.0;
    return ebot - 0.02 * span;
}

/* Colour value of leaf j clamped to [0, 1], or -1 (black) when there is none. */
static double leaf_colour(const double *colour_value, size_t j)
{
    return colour_value && isfinite(colour_value[j]) ? fmin(1, fmax(0, colour_value[j])) : -1;
}

/* The minima in an order whose first n_labelled are the lowest, lowest first (a selection), for
 * the labels; malloc'd, or NULL out of memory (then no labels are drawn). */
static size_t *label_order(const pk_dgraph *g)
{
    size_t *order = malloc(g->n_min * sizeof *order);
    if (!order)
        return NULL;
    for (size_t j = 0; j < g->n_min; j++)
        order[j] = j;
    for (size_t a = 0; a < g->n_min; a++)
        for (size_t b = a + 1; b < g->n_min && a < (size_t)g->n_labelled; b++)
            if (g->e_min[order[b]] < g->e_min[order[a]]) {
                size_t t = order[a];
                order[a] = order[b];
                order[b] = t;
            }
    return order;
}

/* -- SVG -- */

int pk_dgraph_write_svg(const pk_dgraph *g, const char *path, const char *const *labels,
                        const double *colour_value, const char *axis_label, pk_err *err)
{
    if (!g || !path)
        return pk_err_set(err, PK_EINVAL, "graph or path is NULL");
    FILE *f = fopen(path, "w");
    if (!f)
        return pk_err_set(err, PK_EIO, "cannot write '%s'", path);
    const double W = 900, H = 600, ml = 110, mr = 30, mt = 30, mb = 60;
    double etop = g->levels[0], ebot = energy_bottom(g);
#define XS(x) (ml + ((x) + 0.5) * (W - ml - mr) / (double)g->n_min)
#define YS(e) (mt + (etop - (e)) * (H - mt - mb) / (etop - ebot))
    fprintf(f,
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%g\" height=\"%g\" "
            "font-family=\"sans-serif\" font-size=\"11\">\n<rect width=\"100%%\" height=\"100%%\" "
            "fill=\"white\"/>\n",
            W, H);
    /* energy axis with five ticks */
    fprintf(f, "<line x1=\"%g\" y1=\"%g\" x2=\"%g\" y2=\"%g\" stroke=\"black\"/>\n", ml - 20,
            YS(etop), ml - 20, YS(ebot));
    for (int t = 0; t <= 4; t++) {
        double e = ebot + (etop - ebot) * t / 4.0;
        fprintf(f,
                "<line x1=\"%g\" y1=\"%g\" x2=\"%g\" y2=\"%g\" stroke=\"black\"/>"
                "<text x=\"%g\" y=\"%g\" text-anchor=\"end\">%.6g</text>\n",
                ml - 25, YS(e), ml - 20, YS(e), ml - 28, YS(e) + 4, e);
    }
    fprintf(f,
            "<text x=\"14\" y=\"%g\" transform=\"rotate(-90 14 %g)\" "
            "text-anchor=\"middle\">%s</text>\n",
            H / 2, H / 2, axis_label ? axis_label : "energy");
    fprintf(f, "<g stroke=\"black\" stroke-width=\"1\">\n");
    for (size_t i = 0; i < g->n_nodes; i++) {
        const pk_dgraph_node *v = &g->nodes[i];
        double y = YS(g->levels[v->level]);
        if (v->parent >= 0) {
            const pk_dgraph_node *p = &g->nodes[v->parent];
            fprintf(f, "<line x1=\"%.2f\" y1=\"%.2f\" x2=\"%.2f\" y2=\"%.2f\"/>\n", XS(p->x),
                    YS(g->levels[p->level]), XS(v->x), y);
        } else
            fprintf(f, "<line x1=\"%.2f\" y1=\"%.2f\" x2=\"%.2f\" y2=\"%.2f\"/>\n", XS(v->x),
                    y - 10, XS(v->x), y);
    }
    fprintf(f, "</g>\n");
    for (size_t j = 0; j < g->n_min; j++) {
        const pk_dgraph_node *v = &g->nodes[g->leaf_node[j]];
        double c = leaf_colour(colour_value, j);
        char col[32];
        if (c < 0)
            snprintf(col, sizeof col, "black");
        else
            snprintf(col, sizeof col, "rgb(%d,40,%d)", (int)(255 * c), (int)(255 * (1 - c)));
        fprintf(f, "<line x1=\"%.2f\" y1=\"%.2f\" x2=\"%.2f\" y2=\"%.2f\" stroke=\"%s\"/>\n",
                XS(v->x), YS(g->levels[v->level]), XS(g->leaf_x[j]), YS(g->e_min[j]), col);
    }
    /* labels of the lowest minima */
    size_t *order = label_order(g);
    if (order) {
        for (size_t a = 0; a < g->n_min && a < (size_t)g->n_labelled; a++) {
            size_t j = order[a];
            fprintf(f, "<text x=\"%.2f\" y=\"%.2f\" text-anchor=\"middle\">", XS(g->leaf_x[j]),
                    YS(g->e_min[j]) + 14);
            if (labels && labels[j])
                pk_xml_text(f, labels[j]);
            else
                fprintf(f, "%zu", j);
            fprintf(f, "</text>\n");
        }
        free(order);
    }
    fprintf(f, "</svg>\n");
#undef XS
#undef YS
    int bad = ferror(f);
    if (fclose(f) != 0 || bad)
        return pk_err_set(err, PK_EIO, "cannot write '%s' (disk full?)", path);
    return PK_OK;
}

/* -- PNG: the SVG's layout drawn with cairo on an RGB image surface (2 pixels per SVG unit) -- */

/* Text with cairo's toy font API, anchored like SVG's text-anchor (-1 start, 0 middle, 1 end). */
static void png_text(cairo_t *cr, double x, double y, int anchor, const char *s)
{
    cairo_text_extents_t te;
    cairo_text_extents(cr, s, &te);
    double dx = anchor < 0 ? 0.0 : anchor == 0 ? -0.5 * te.x_advance : -te.x_advance;
    cairo_move_to(cr, x + dx, y);
    cairo_show_text(cr, s);
}

static void png_line(cairo_t *cr, double x1, double y1, double x2, double y2)
{
    cairo_move_to(cr, x1, y1);
    cairo_line_to(cr, x2, y2);
    cairo_stroke(cr);
}

int pk_dgraph_write_png(const pk_dgraph *g, const char *path, const char *const *labels,
                        const double *colour_value, const char *axis_label, pk_err *err)
{
    if (!g || !path)
        return pk_err_set(err, PK_EINVAL, "graph or path is NULL");
    const double W = 900, H = 600, ml = 110, mr = 30, mt = 30, mb = 60, scale = 2.0;
    cairo_surface_t *sf =
        cairo_image_surface_create(CAIRO_FORMAT_RGB24, (int)(W * scale), (int)(H * scale));
    if (cairo_surface_status(sf) != CAIRO_STATUS_SUCCESS) {
        cairo_surface_destroy(sf);
        return pk_err_set(err, PK_ENOMEM, "cannot create a %gx%g image for '%s'", W * scale,
                          H * scale, path);
    }
    cairo_t *cr = cairo_create(sf);
    cairo_scale(cr, scale, scale);
    cairo_set_source_rgb(cr, 1, 1, 1);
    cairo_paint(cr);
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_set_line_width(cr, 1.0);
    cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_font_size(cr, 11.0);
    double etop = g->levels[0], ebot = energy_bottom(g);
#define XS(x) (ml + ((x) + 0.5) * (W - ml - mr) / (double)g->n_min)
#define YS(e) (mt + (etop - (e)) * (H - mt - mb) / (etop - ebot))
    png_line(cr, ml - 20, YS(etop), ml - 20, YS(ebot));
    for (int t = 0; t <= 4; t++) {
        double e = ebot + (etop - ebot) * t / 4.0;
        char num[32];
        snprintf(num, sizeof num, "%.6g", e);
        png_line(cr, ml - 25, YS(e), ml - 20, YS(e));
        png_text(cr, ml - 28, YS(e) + 4, 1, num);
    }
    cairo_save(cr);
    cairo_translate(cr, 14, H / 2);
    cairo_rotate(cr, -M_PI / 2);
    png_text(cr, 0, 0, 0, axis_label ? axis_label : "energy");
    cairo_restore(cr);
    for (size_t i = 0; i < g->n_nodes; i++) {
        const pk_dgraph_node *v = &g->nodes[i];
        double y = YS(g->levels[v->level]);
        if (v->parent >= 0) {
            const pk_dgraph_node *p = &g->nodes[v->parent];
            png_line(cr, XS(p->x), YS(g->levels[p->level]), XS(v->x), y);
        } else
            png_line(cr, XS(v->x), y - 10, XS(v->x), y);
    }
    for (size_t j = 0; j < g->n_min; j++) {
        const pk_dgraph_node *v = &g->nodes[g->leaf_node[j]];
        double c = leaf_colour(colour_value, j);
        if (c < 0)
            cairo_set_source_rgb(cr, 0, 0, 0);
        else /* the SVG's rgb(255 c, 40, 255 (1 - c)) */
            cairo_set_source_rgb(cr, (double)(int)(255 * c) / 255.0, 40.0 / 255.0,
                                 (double)(int)(255 * (1 - c)) / 255.0);
        png_line(cr, XS(v->x), YS(g->levels[v->level]), XS(g->leaf_x[j]), YS(g->e_min[j]));
    }
    cairo_set_source_rgb(cr, 0, 0, 0);
    size_t *order = label_order(g);
    if (order) {
        for (size_t a = 0; a < g->n_min && a < (size_t)g->n_labelled; a++) {
            size_t j = order[a];
            char id[32];
            snprintf(id, sizeof id, "%zu", j);
            png_text(cr, XS(g->leaf_x[j]), YS(g->e_min[j]) + 14, 0,
                     labels && labels[j] ? labels[j] : id);
        }
        free(order);
    }
#undef XS
#undef YS
    cairo_destroy(cr);
    cairo_surface_flush(sf);
    cairo_status_t st = cairo_surface_write_to_png(sf, path);
    cairo_surface_destroy(sf);
    if (st != CAIRO_STATUS_SUCCESS)
        return pk_err_set(err, PK_EIO, "cannot write '%s' (%s)", path, cairo_status_to_string(st));
    return PK_OK;
}
