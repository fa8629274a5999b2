/* SVG pictures of a state: a top-down impurity map over the host lattice (periodic copies
 * optional) and a perspective view (painter's algorithm over the triangular faces, shaded by the
 * face normal, coloured by height). Plain text output, no dependencies. */
#include "pucker/render.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "pucker/lattice.h"
#include "util/util_internal.h"

pk_render_opts pk_render_opts_default(void)
{
    pk_render_opts o;
    memset(&o, 0, sizeof o);
    o.kind = PK_RENDER_TOP;
    o.width_px = 800;
    o.tiles = 1;
    o.magnify = 10.0;
    o.elevation_deg = 35.0;
    o.azimuth_deg = -60.0;
    o.flat_height = 1e-3;
    return o;
}

typedef struct {
    double xmin, xmax, ymin, ymax;
} bbox;

static void bb_add(bbox *b, double x, double y)
{
    b->xmin = fmin(b->xmin, x);
    b->xmax = fmax(b->xmax, x);
    b->ymin = fmin(b->ymin, y);
    b->ymax = fmax(b->ymax, y);
}

/* The SVG header with its white background and the title line (with the height magnification
 * when has_magnify), the same for both views. */
static void svg_begin(FILE *f, int W, int H, const char *title, int has_magnify, double magnify)
{
    fprintf(f,
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%d\" height=\"%d\" "
            "viewBox=\"0 0 %d %d\">\n<rect width=\"100%%\" height=\"100%%\" fill=\"white\"/>\n",
            W, H, W, H);
    if (title) {
        fputs("<text x=\"10\" y=\"20\" font-family=\"sans-serif\" font-size=\"14\">", f);
        pk_xml_text(f, title);
        if (has_magnify)
            fprintf(f, " (heights x %g)", magnify);
        fputs("</text>\n", f);
    }
}

/* Deformed cell vectors and Cartesian node positions, wrapped into the parallelogram spanned by
 * the cell vectors (the node numbering's own domain is a skewed strip, poor to look at). */
static void cartesian(const pk_model *m, const double *x, double *r, double FA[2][2])
{
    const pk_mesh *mesh = pk_model_mesh(m);
    size_t nn = pk_model_n_nodes(m);
    double A[2][2];
    pk_mesh_cell_vectors(mesh, A[0], A[1]);
    double exx = x[3 * nn], eyy = x[3 * nn + 1], exy = x[3 * nn + 2];
    for (int v = 0; v < 2; v++) {
        FA[v][0] = (1 + exx) * A[v][0] + exy * A[v][1];
        FA[v][1] = exy * A[v][0] + (1 + eyy) * A[v][1];
    }
    double det = FA[0][0] * FA[1][1] - FA[0][1] * FA[1][0];
    for (size_t i = 0; i < nn; i++) {
        double *p = &r[3 * i];
        pk_model_node_cartesian(m, x, i, p);
        double f1 = (p[0] * FA[1][1] - p[1] * FA[1][0]) / det;
        double f2 = (-p[0] * FA[0][1] + p[1] * FA[0][0]) / det;
        double k1 = floor(f1 + 1e-9), k2 = floor(f2 + 1e-9);
        p[0] -= k1 * FA[0][0] + k2 * FA[1][0];
        p[1] -= k1 * FA[0][1] + k2 * FA[1][1];
    }
}

/* Edge vector from node i to node j across periodic shift s, from the deformed positions. */
static void edge_xy(const pk_model *m, const double *x, size_t i, size_t j, unsigned s,
                    double out[2])
{
    double ri[3], rj[3], v[2];
    pk_model_node_cartesian(m, x, i, ri);
    pk_model_node_cartesian(m, x, j, rj);
    size_t nn = pk_model_n_nodes(m);
    pk_mesh_shift(pk_model_mesh(m), s, v);
    double exx = x[3 * nn], eyy = x[3 * nn + 1], exy = x[3 * nn + 2];
    out[0] = rj[0] - ri[0] + (1 + exx) * v[0] + exy * v[1];
    out[1] = rj[1] - ri[1] + exy * v[0] + (1 + eyy) * v[1];
}

static const char *spin_colour(double h, double flat)
{
    return h > flat ? "#d62728" : h < -flat ? "#1f4fb4" : "#9a9a9a";
}

static int render_top(const pk_model *m, const double *x, const double *h, const pk_render_opts *o,
                      FILE *f)
{
    const pk_mesh *mesh = pk_model_mesh(m);
    size_t nn = pk_model_n_nodes(m), ni = pk_model_n_impurities(m), nb = pk_mesh_n_bonds(mesh);
    double *r = malloc(3 * nn * sizeof *r), FA[2][2];
    if (!r)
        return PK_ENOMEM;
    cartesian(m, x, r, FA);
    int T = o->tiles;
    bbox b = {INFINITY, -INFINITY, INFINITY, -INFINITY};
    for (int ti = 0; ti < T; ti++)
        for (int tj = 0; tj < T; tj++)
            for (size_t i = 0; i < nn; i++)
                bb_add(&b, r[3 * i] + ti * FA[0][0] + tj * FA[1][0],
                       r[3 * i + 1] + ti * FA[0][1] + tj * FA[1][1]);
    double pad = 1.0, w = b.xmax - b.xmin + 2 * pad, hgt = b.ymax - b.ymin + 2 * pad;
    double sc = o->width_px / w;
    int W = o->width_px, H = (int)ceil(hgt * sc) + (o->title ? 30 : 0);
    double hmax = 0.0;
    for (size_t q = 0; q < ni; q++)
        hmax = fmax(hmax, fabs(h[q]));
    svg_begin(f, W, H, o->title, 0, 0.0);
    double y0 = o->title ? 30 : 0;
#define SX(px) (((px)-b.xmin + pad) * sc)
#define SY(py) (y0 + (b.ymax + pad - (py)) * sc)
    double lw = fmax(0.3, 0.04 * sc);
    fprintf(f, "<g stroke=\"#c8c8c8\" stroke-width=\"%.2f\">\n", lw);
    for (int ti = 0; ti < T; ti++)
        for (int tj = 0; tj < T; tj++) {
            double ox = ti * FA[0][0] + tj * FA[1][0], oy = ti * FA[0][1] + tj * FA[1][1];
            for (size_t k = 0; k < nb; k++) {
                pk_bond bd = pk_mesh_bond(mesh, k);
                double e[2];
                edge_xy(m, x, bd.i, bd.j, bd.shift, e);
                double ax = r[3 * bd.i] + ox, ay = r[3 * bd.i + 1] + oy;
                double bx = ax + e[0], by = ay + e[1];
                fprintf(f, "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\"/>\n", SX(ax),
                        SY(ay), SX(bx), SY(by));
            }
        }
    fputs("</g>\n", f);
    double r0 = 0.9 * sc;
    for (int ti = 0; ti < T; ti++)
        for (int tj = 0; tj < T; tj++) {
            double ox = ti * FA[0][0] + tj * FA[1][0], oy = ti * FA[0][1] + tj * FA[1][1];
            for (size_t q = 0; q < ni; q++) {
                size_t n = pk_model_impurity_node(m, q);
                double frac = hmax > 0 ? fabs(h[q]) / hmax : 0.0;
                fprintf(f,
                        "<circle cx=\"%.1f\" cy=\"%.1f\" r=\"%.1f\" fill=\"%s\" stroke=\"black\" "
                        "stroke-width=\"%.2f\"><title>impurity %zu: height %.4g</title></circle>\n",
                        SX(r[3 * n] + ox), SY(r[3 * n + 1] + oy), r0 * (0.45 + 0.55 * frac),
                        spin_colour(h[q], o->flat_height), lw, q, h[q]);
            }
        }
#undef SX
#undef SY
    fputs("</svg>\n", f);
    free(r);
    return ferror(f) ? PK_EIO : PK_OK;
}

typedef struct {
    double depth;
    size_t face;
} face_depth;

static int by_depth(const void *a, const void *b)
{
    double x = ((const face_depth *)a)->depth, y = ((const face_depth *)b)->depth;
    return (x < y) - (x > y); /* far (large depth) first */
}

static int render_perspective(const pk_model *m, const double *x, const pk_render_opts *o, FILE *f)
{
    const pk_mesh *mesh = pk_model_mesh(m);
    size_t nn = pk_model_n_nodes(m), nf = pk_mesh_n_faces(mesh);
    double *r = malloc(3 * nn * sizeof *r), FA[2][2];
    face_depth *fd = malloc(nf * sizeof *fd);
    double *pts = malloc(nf * 9 * sizeof *pts);
    if (!r || !fd || !pts) {
        free(r);
        free(fd);
        free(pts);
        return PK_ENOMEM;
    }
    cartesian(m, x, r, FA);
    double zmean = 0.0, zabs = 0.0;
    for (size_t i = 0; i < nn; i++)
        zmean += r[3 * i + 2] / (double)nn;
    for (size_t i = 0; i < nn; i++)
        zabs = fmax(zabs, fabs(r[3 * i + 2] - zmean));
    double ca = cos(o->azimuth_deg * M_PI / 180), sa = sin(o->azimuth_deg * M_PI / 180);
    double ce = cos(o->elevation_deg * M_PI / 180), se = sin(o->elevation_deg * M_PI / 180);
    bbox b = {INFINITY, -INFINITY, INFINITY, -INFINITY};
    /* -- project the (unwrapped) corners of every face -- */
    for (size_t k = 0; k < nf; k++) {
        pk_face fc = pk_mesh_face(mesh, k);
        double eb[2], ec[2];
        edge_xy(m, x, fc.a, fc.b, fc.shift_b, eb);
        edge_xy(m, x, fc.a, fc.c, fc.shift_c, ec);
        double c[3][3] = {{r[3 * fc.a], r[3 * fc.a + 1], r[3 * fc.a + 2]},
                          {r[3 * fc.a] + eb[0], r[3 * fc.a + 1] + eb[1], r[3 * fc.b + 2]},
                          {r[3 * fc.a] + ec[0], r[3 * fc.a + 1] + ec[1], r[3 * fc.c + 2]}};
        double dsum = 0.0;
        for (int v = 0; v < 3; v++) {
            double X = c[v][0] * ca - c[v][1] * sa, Y = c[v][0] * sa + c[v][1] * ca;
            double Z = (c[v][2] - zmean) * o->magnify;
            double sx = X, sy = Y * se + Z * ce;
            pts[9 * k + 3 * v] = sx;
            pts[9 * k + 3 * v + 1] = sy;
            pts[9 * k + 3 * v + 2] = c[v][2] - zmean;
            dsum += Y * ce - Z * se;
            bb_add(&b, sx, sy);
        }
        fd[k].depth = dsum / 3;
        fd[k].face = k;
    }
    qsort(fd, nf, sizeof *fd, by_depth);
    double pad = 1.0, w = b.xmax - b.xmin + 2 * pad, hh = b.ymax - b.ymin + 2 * pad;
    double sc = o->width_px / w;
    int W = o->width_px, H = (int)ceil(hh * sc) + (o->title ? 30 : 0);
    double y0 = o->title ? 30 : 0;
    svg_begin(f, W, H, o->title, 1, o->magnify);
    /* light from the camera side, slightly above */
    double L[3] = {0.3, -0.5, 0.81};
    for (size_t t = 0; t < nf; t++) {
        size_t k = fd[t].face;
        const double *p = &pts[9 * k];
        /* normal of the magnified face in world space for shading */
        pk_face fc = pk_mesh_face(mesh, k);
        double eb[2], ec[2];
        edge_xy(m, x, fc.a, fc.b, fc.shift_b, eb);
        edge_xy(m, x, fc.a, fc.c, fc.shift_c, ec);
        double e1[3] = {eb[0], eb[1], (r[3 * fc.b + 2] - r[3 * fc.a + 2]) * o->magnify};
        double e2[3] = {ec[0], ec[1], (r[3 * fc.c + 2] - r[3 * fc.a + 2]) * o->magnify};
        double nx = e1[1] * e2[2] - e1[2] * e2[1], ny = e1[2] * e2[0] - e1[0] * e2[2],
               nz = e1[0] * e2[1] - e1[1] * e2[0];
        double nl = sqrt(nx * nx + ny * ny + nz * nz);
        double shade = nl > 0 ? fabs(nx * L[0] + ny * L[1] + nz * L[2]) / nl : 1.0;
        shade = 0.35 + 0.65 * shade;
        /* colour by mean height: blue (down) - white - red (up) */
        double zh = (p[2] + p[5] + p[8]) / 3, u = zabs > 0 ? zh / zabs : 0.0;
        double R = u > 0 ? 1.0 : 1.0 + u * 0.85, G = 1.0 - fabs(u) * 0.8,
               B = u < 0 ? 1.0 : 1.0 - u * 0.85;
        int cr = (int)(255 * R * shade), cg = (int)(255 * G * shade), cb = (int)(255 * B * shade);
        fprintf(f, "<polygon points=\"");
        for (int v = 0; v < 3; v++)
            fprintf(f, "%.1f,%.1f ", (p[3 * v] - b.xmin + pad) * sc,
                    y0 + (b.ymax + pad - p[3 * v + 1]) * sc);
        fprintf(f, "\" fill=\"#%02x%02x%02x\" stroke=\"#%02x%02x%02x\" stroke-width=\"0.3\"/>\n",
                cr, cg, cb, cr, cg, cb);
    }
    fputs("</svg>\n", f);
    free(r);
    free(fd);
    free(pts);
    return ferror(f) ? PK_EIO : PK_OK;
}

int pk_render_svg(const pk_model *m, const double *x, const double *heights,
                  const pk_render_opts *o, FILE *f, pk_err *err)
{
    if (o->width_px < 50 || o->width_px > 20000 || o->tiles < 1 || o->tiles > 8 ||
        !(o->magnify > 0) || !isfinite(o->magnify))
        return pk_err_set(err, PK_EINVAL,
                          "render options: width 50..20000 px, tiles 1..8, magnification > 0");
    size_t ni = pk_model_n_impurities(m), nn = pk_model_n_nodes(m);
    double *h = malloc((ni + 1) * sizeof *h);
    if (!h)
        return pk_err_set(err, PK_ENOMEM, "out of memory rendering");
    if (heights) {
        memcpy(h, heights, ni * sizeof *h);
    } else {
        double zm = 0.0;
        for (size_t i = 0; i < nn; i++)
            zm += x[3 * i + 2] / (double)nn;
        for (size_t q = 0; q < ni; q++)
            h[q] = x[3 * pk_model_impurity_node(m, q) + 2] - zm;
    }
    int rc = o->kind == PK_RENDER_PERSPECTIVE ? render_perspective(m, x, o, f)
                                              : render_top(m, x, h, o, f);
    free(h);
    if (rc == PK_ENOMEM)
        return pk_err_set(err, rc, "out of memory rendering");
    if (rc == PK_EIO)
        return pk_err_set(err, rc, "write error while rendering");
    return PK_OK;
}
