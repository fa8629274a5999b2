/* Structure factor of a relaxed height field (paper Sec. IV.B, Eq. (verify), Fig. ft): I(q) on
 * the reciprocal lattice of the periodic cell, the impurity spin structure factor whose zeros are
 * the extinctions of Eqs. (striped) and (zigzagstruc), and the Fourier theory's allowed set
 * (fourier.h) turned onto the model's superlattice. Phases are 2 pi (h t1 + k t2) with t the
 * fractional coordinates of a node in the cell, advanced one k at a time by a complex factor, so
 * the cost is one complex multiply-add per node and wavevector. */
#include "pucker/structure.h"

#include <complex.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "pucker/observe.h"
#include "util/util_internal.h"

struct pk_structure {
    pk_structure_opts opts;
    pk_lattice_kind lattice;
    int has_superlattice;
    double b1[2], b2[2]; /* superlattice basis, Cartesian (when has_superlattice) */
    double A1[2], A2[2]; /* reference cell vectors */
    double B1[2], B2[2]; /* reciprocal cell vectors, A_i . B_j = 2 pi delta_ij */
    double g0;
    size_t n_nodes, n_imp;
    signed char *spins;
    size_t n_q;
    pk_structure_peak *peaks;
    double sum_sq;
    long h_max, k_max; /* index box of the q kept */
    long *index;       /* (2 h_max + 1) x (2 k_max + 1): position in peaks of (h, k), or -1 */
};

pk_structure_opts pk_structure_opts_default(void)
{
    pk_structure_opts o = {
        .q_max = 4.0, .relaxed_positions = 0, .flat_height = 1e-4, .allowed_tol = 1e-9};
    return o;
}

int pk_structure_opts_check(const pk_structure_opts *o, pk_err *err)
{
    if (!o)
        return pk_err_set(err, PK_EINVAL, "structure options are NULL");
    if (!(o->q_max > 0.0 && o->q_max <= 64.0))
        return pk_err_set(err, PK_EINVAL, "q_max must be in (0, 64] (units of g0; got %g)",
                          o->q_max);
    if (o->relaxed_positions != 0 && o->relaxed_positions != 1)
        return pk_err_set(err, PK_EINVAL, "relaxed_positions must be 0 or 1 (got %d)",
                          o->relaxed_positions);
    if (!(o->flat_height >= 0.0 && isfinite(o->flat_height)))
        return pk_err_set(err, PK_EINVAL, "flat_height must be finite and >= 0 (got %g)",
                          o->flat_height);
    if (!(o->allowed_tol >= 0.0 && o->allowed_tol < 1.0))
        return pk_err_set(err, PK_EINVAL, "allowed_tol must be in [0, 1) (got %g)", o->allowed_tol);
    return PK_OK;
}

void pk_structure_destroy(pk_structure *s)
{
    if (!s)
        return;
    free(s->spins);
    free(s->peaks);
    free(s->index);
    free(s);
}

PK_GETTER(double, pk_structure_g0, pk_structure, g0)
PK_GETTER(size_t, pk_structure_n_nodes, pk_structure, n_nodes)
PK_GETTER(size_t, pk_structure_n_q, pk_structure, n_q)
PK_GETTER(const pk_structure_peak *, pk_structure_peaks, pk_structure, peaks)
PK_GETTER(const signed char *, pk_structure_spins, pk_structure, spins)

/* -- geometry -- */

static double norm2(const double v[2])
{
    return v[0] * v[0] + v[1] * v[1];
}

/* Lagrange-Gauss reduction of the basis (u, v): u becomes a shortest nonzero lattice vector. */
static void reduce_basis(double u[2], double v[2])
{
    if (norm2(u) > norm2(v)) {
        double t[2] = {u[0], u[1]};
        u[0] = v[0], u[1] = v[1], v[0] = t[0], v[1] = t[1];
    }
    for (int it = 0; it < 200; it++) {
        double mu = round((u[0] * v[0] + u[1] * v[1]) / norm2(u));
        v[0] -= mu * u[0];
        v[1] -= mu * u[1];
        if (norm2(v) >= norm2(u))
            return;
        double t[2] = {u[0], u[1]};
        u[0] = v[0], u[1] = v[1], v[0] = t[0], v[1] = t[1];
    }
}

static void host_cartesian(pk_lattice_kind kind, long i, long j, double out[2])
{
    double a1[2], a2[2];
    pk_lattice_vectors(kind, a1, a2);
    out[0] = (double)i * a1[0] + (double)j * a2[0];
    out[1] = (double)i * a1[1] + (double)j * a2[1];
}

static double q_angle(double qx, double qy)
{
    double a = atan2(qy, qx);
    return a < 0.0 ? a + 2.0 * M_PI : a;
}

static int peak_cmp(const void *pa, const void *pb)
{
    const pk_structure_peak *a = pa, *b = pb;
    /* |q| ties within rounding (1e-9 relative, far below the spacing of distinct shells of
     * these lattices) are broken by angle */
    if (fabs(a->q - b->q) > 1e-9 * (a->q + b->q))
        return a->q < b->q ? -1 : 1;
    double ta = q_angle(a->qx, a->qy), tb = q_angle(b->qx, b->qy);
    return (ta > tb) - (ta < tb);
}

/* -- construction -- */

static int fill_spins(pk_structure *s, const pk_model *m, const double *x, pk_err *err)
{
    s->spins = calloc(s->n_imp ? s->n_imp : 1, sizeof *s->spins);
    double *h = calloc(s->n_imp ? s->n_imp : 1, sizeof *h);
    if (!s->spins || !h) {
        free(h);
        return pk_err_set(err, PK_ENOMEM, "out of memory for %zu impurity heights", s->n_imp);
    }
    int rc = PK_OK;
    if (s->n_imp > 0) {
        pk_err e2;
        pk_ws_cells *w = pk_ws_cells_create(m, &e2);
        pk_observables obs;
        rc = w ? pk_observe(m, w, x, &obs, h, NULL, NULL, &e2) : e2.code;
        if (rc != PK_OK)
            pk_err_set(err, rc, "%s", e2.msg);
        pk_ws_cells_destroy(w);
    }
    for (size_t q = 0; rc == PK_OK && q < s->n_imp; q++)
        s->spins[q] = h[q] > s->opts.flat_height ? 1 : (h[q] < -s->opts.flat_height ? -1 : 0);
    free(h);
    return rc;
}

static void set_geometry(pk_structure *s, const pk_model *m)
{
    const pk_mesh *mesh = pk_model_mesh(m);
    s->lattice = pk_mesh_lattice(mesh);
    pk_mesh_cell_vectors(mesh, s->A1, s->A2);
    double det = s->A1[0] * s->A2[1] - s->A1[1] * s->A2[0];
    s->B1[0] = 2.0 * M_PI * s->A2[1] / det;
    s->B1[1] = -2.0 * M_PI * s->A2[0] / det;
    s->B2[0] = -2.0 * M_PI * s->A1[1] / det;
    s->B2[1] = 2.0 * M_PI * s->A1[0] / det;

    long b[4], nu, nv;
    s->has_superlattice = pk_model_array_shape(m, b, &nu, &nv);
    if (s->has_superlattice) {
        host_cartesian(s->lattice, b[0], b[1], s->b1);
        host_cartesian(s->lattice, b[2], b[3], s->b2);
        double u[2] = {s->b1[0], s->b1[1]}, v[2] = {s->b2[0], s->b2[1]};
        reduce_basis(u, v);
        double d = sqrt(norm2(u));
        /* the first reciprocal shell of a triangular lattice of spacing d is 4 pi/(sqrt(3) d),
         * of a square one 2 pi/d (fourier.h: g0 = 4 pi/(3R), pi/R) */
        s->g0 = s->lattice == PK_LATTICE_TRI ? 4.0 * M_PI / (sqrt(3.0) * d) : 2.0 * M_PI / d;
    } else {
        double u[2] = {s->B1[0], s->B1[1]}, v[2] = {s->B2[0], s->B2[1]};
        reduce_basis(u, v);
        s->g0 = sqrt(norm2(u));
    }
}

pk_structure *pk_structure_create(const pk_model *m, const double *x, const pk_structure_opts *o,
                                  pk_err *err)
{
    if (!m || !x) {
        pk_err_set(err, PK_EINVAL, "structure factor: model or state is NULL");
        return NULL;
    }
    if (pk_structure_opts_check(o, err) != PK_OK)
        return NULL;
    pk_structure *s = calloc(1, sizeof *s);
    double *t1 = NULL, *t2 = NULL, *f = NULL;
    double complex *cur = NULL, *step = NULL;
    if (!s)
        goto oom;
    s->opts = *o;
    s->n_nodes = pk_model_n_nodes(m);
    s->n_imp = pk_model_n_impurities(m);
    set_geometry(s, m);
    if (fill_spins(s, m, x, err) != PK_OK)
        goto fail;

    /* -- the wavevectors: |h| <= |q| |A1| / 2 pi, |k| <= |q| |A2| / 2 pi -- */
    double qcut = s->opts.q_max * s->g0;
    s->h_max = (long)floor(qcut * sqrt(norm2(s->A1)) / (2.0 * M_PI));
    s->k_max = (long)floor(qcut * sqrt(norm2(s->A2)) / (2.0 * M_PI));
    size_t nh = (size_t)(2 * s->h_max + 1), nk = (size_t)(2 * s->k_max + 1);
    if (nh > SIZE_MAX / nk / sizeof(pk_structure_peak))
        goto oom;
    s->peaks = malloc(nh * nk * sizeof *s->peaks);
    if (!s->peaks)
        goto oom;
    for (long h = -s->h_max; h <= s->h_max; h++)
        for (long k = -s->k_max; k <= s->k_max; k++) {
            double qx = (double)h * s->B1[0] + (double)k * s->B2[0];
            double qy = (double)h * s->B1[1] + (double)k * s->B2[1];
            double q = sqrt(qx * qx + qy * qy);
            /* boundary included, up to rounding */
            if ((h == 0 && k == 0) || q > qcut * (1.0 + 1e-9))
                continue;
            pk_structure_peak *p = &s->peaks[s->n_q++];
            memset(p, 0, sizeof *p);
            p->h = h;
            p->k = k;
            p->qx = qx / s->g0;
            p->qy = qy / s->g0;
            p->q = q / s->g0;
        }
    qsort(s->peaks, s->n_q, sizeof *s->peaks, peak_cmp);
    s->index = malloc(nh * nk * sizeof *s->index);
    if (!s->index)
        goto oom;
    for (size_t i = 0; i < nh * nk; i++)
        s->index[i] = -1;
    for (size_t i = 0; i < s->n_q; i++)
        s->index[(size_t)(s->peaks[i].h + s->h_max) * nk + (size_t)(s->peaks[i].k + s->k_max)] =
            (long)i;

    /* -- fractional coordinates and heights (mean removed, so q = 0 carries nothing) -- */
    size_t n = s->n_nodes;
    t1 = malloc(n * sizeof *t1);
    t2 = malloc(n * sizeof *t2);
    f = malloc(n * sizeof *f);
    cur = malloc(n * sizeof *cur);
    step = malloc(n * sizeof *step);
    if (!t1 || !t2 || !f || !cur || !step)
        goto oom;
    const pk_mesh *mesh = pk_model_mesh(m);
    double mean = 0.0;
    for (size_t i = 0; i < n; i++)
        mean += x[3 * i + 2];
    mean /= (double)n;
    for (size_t i = 0; i < n; i++) {
        double r[2];
        if (s->opts.relaxed_positions) {
            /* scaled coordinates: q_ref . s = (F^-T q_ref) . (F s), the phase in the relaxed
             * cell's own frame */
            r[0] = x[3 * i];
            r[1] = x[3 * i + 1];
        } else {
            pk_mesh_node_position(mesh, i, r);
        }
        t1[i] = (r[0] * s->B1[0] + r[1] * s->B1[1]) / (2.0 * M_PI);
        t2[i] = (r[0] * s->B2[0] + r[1] * s->B2[1]) / (2.0 * M_PI);
        f[i] = x[3 * i + 2] - mean;
        s->sum_sq += f[i] * f[i];
        step[i] = cexp(-2.0 * M_PI * I * t2[i]);
    }

    /* -- I(q): per h, start each node at k = -k_max and advance by exp(-2 pi i t2) -- */
    for (long h = -s->h_max; h <= s->h_max; h++) {
        long row = (h + s->h_max) * (long)nk;
        int any = 0;
        for (long k = -s->k_max; k <= s->k_max && !any; k++)
            any = s->index[row + k + s->k_max] >= 0;
        if (!any)
            continue;
        for (size_t i = 0; i < n; i++)
            cur[i] = cexp(-2.0 * M_PI * I * ((double)h * t1[i] - (double)s->k_max * t2[i]));
        for (long k = -s->k_max; k <= s->k_max; k++) {
            long ip = s->index[row + k + s->k_max];
            if (ip >= 0) {
                double re = 0.0, im = 0.0;
                for (size_t i = 0; i < n; i++) {
                    re += f[i] * creal(cur[i]);
                    im += f[i] * cimag(cur[i]);
                }
                s->peaks[ip].intensity = (re * re + im * im) / (double)n;
            }
            /* every 64 steps the phase is recomputed exactly, so rounding cannot build up */
            if (((k + s->k_max + 1) & 63) == 0)
                for (size_t i = 0; i < n; i++)
                    cur[i] = cexp(-2.0 * M_PI * I * ((double)h * t1[i] + (double)(k + 1) * t2[i]));
            else
                for (size_t i = 0; i < n; i++)
                    cur[i] *= step[i];
        }
    }

    /* -- impurity structure factor at the lattice sites of the impurities -- */
    for (size_t ip = 0; ip < s->n_q; ip++) {
        pk_structure_peak *p = &s->peaks[ip];
        double re = 0.0, im = 0.0;
        for (size_t q = 0; q < s->n_imp; q++) {
            if (!s->spins[q])
                continue;
            double r[2];
            pk_mesh_node_position(mesh, pk_model_impurity_node(m, q), r);
            double ph = (p->qx * r[0] + p->qy * r[1]) * s->g0;
            re += s->spins[q] * cos(ph);
            im -= s->spins[q] * sin(ph);
        }
        p->spin_weight =
            s->n_imp ? (re * re + im * im) / ((double)s->n_imp * (double)s->n_imp) : 0.0;
        p->allowed = p->spin_weight > s->opts.allowed_tol;
    }
    free(t1);
    free(t2);
    free(f);
    free(cur);
    free(step);
    return s;
oom:
    pk_err_set(err, PK_ENOMEM, "out of memory computing the structure factor");
fail:
    free(t1);
    free(t2);
    free(f);
    free(cur);
    free(step);
    pk_structure_destroy(s);
    return NULL;
}

pk_structure_summary pk_structure_summarize(const pk_structure *s)
{
    pk_structure_summary r = {0};
    r.sum_sq = s->sum_sq;
    for (size_t i = 0; i < s->n_q; i++) {
        const pk_structure_peak *p = &s->peaks[i];
        r.total += p->intensity;
        if (p->allowed) {
            r.on_allowed += p->intensity;
            r.n_allowed++;
        }
        /* equal peaks (symmetry, or the aliases q + host reciprocal vectors of an exact lattice
         * sum) keep the first, smallest |q| one */
        if (p->intensity > r.max * (1.0 + 1e-9)) {
            r.max = p->intensity;
            r.i_max = i;
        }
    }
    return r;
}

/* -- the theory's allowed set -- */

/* Index of the q of s at Cartesian (qx, qy) in g0 units, or -1 when it is not on the cell's
 * reciprocal lattice within 1e-6 of an index (the lattice's own spacing is >= 1/(2 q_max h_max)
 * of it) or outside the q kept. */
static long lookup(const pk_structure *s, double qx, double qy)
{
    double cx = qx * s->g0, cy = qy * s->g0;
    double fh = (cx * s->A1[0] + cy * s->A1[1]) / (2.0 * M_PI);
    double fk = (cx * s->A2[0] + cy * s->A2[1]) / (2.0 * M_PI);
    double h = round(fh), k = round(fk);
    if (fabs(fh - h) > 1e-6 || fabs(fk - k) > 1e-6)
        return -1;
    if (fabs(h) > (double)s->h_max || fabs(k) > (double)s->k_max)
        return -1;
    size_t nk = (size_t)(2 * s->k_max + 1);
    return s->index[(size_t)((long)h + s->h_max) * nk + (size_t)((long)k + s->k_max)];
}

int pk_structure_predict(const pk_structure *s, pk_fourier_pattern pattern,
                         unsigned char *predicted, pk_structure_prediction *res, pk_err *err)
{
    if (!s || !res)
        return pk_err_set(err, PK_EINVAL, "structure prediction: NULL argument");
    memset(res, 0, sizeof *res);
    if (!s->has_superlattice)
        return pk_err_set(err, PK_EINVAL,
                          "the Fourier theory's wavevectors need an --array or --single model");
    pk_fourier_opts fo = pk_fourier_opts_default();
    fo.lattice = s->lattice;
    fo.pattern = pattern;
    /* the theory's modes fill a hexagon with corners at n g0 (inradius n sqrt(3)/2 g0) or a
     * square of half-side n g0: take the smallest n whose polygon holds the disk q_max */
    double need = s->lattice == PK_LATTICE_TRI ? 2.0 * s->opts.q_max / sqrt(3.0) : s->opts.q_max;
    fo.n = (int)ceil(need - 1e-9);
    if (fo.n < 1)
        fo.n = 1;
    if (fo.n > 64)
        return pk_err_set(err, PK_EINVAL,
                          "q_max %g g0 is beyond the Fourier theory's truncation (n <= 64)",
                          s->opts.q_max);
    if (pk_fourier_opts_check(&fo, err) != PK_OK)
        return err ? err->code : PK_EINVAL;
    pk_fourier *f = pk_fourier_create(&fo, err);
    if (!f)
        return err ? err->code : PK_ENOMEM;
    double g0f = pk_fourier_g0(f);
    size_t n_pairs = pk_fourier_n_modes(f) / 2;
    double *v = malloc((2 * n_pairs + 1) * 2 * sizeof *v);
    if (!v) {
        pk_fourier_destroy(f);
        return pk_err_set(err, PK_ENOMEM, "out of memory for %zu wavevectors", 2 * n_pairs);
    }
    size_t n_v = 0;
    for (size_t p = 0; p < n_pairs; p++) {
        pk_fourier_vec K;
        pk_fourier_pair(f, p, &K);
        double kx = K.kx / g0f, ky = K.ky / g0f;
        if (sqrt(kx * kx + ky * ky) > s->opts.q_max * (1.0 + 1e-9))
            continue;
        v[2 * n_v] = kx, v[2 * n_v + 1] = ky, n_v++;
        v[2 * n_v] = -kx, v[2 * n_v + 1] = -ky, n_v++;
    }
    pk_fourier_destroy(f);

    /* The theory's impurity lattice has a vector at 30 degrees (tri: (3R/2, sqrt(3)R/2)) or at
     * 0 degrees (square: 2R x); turn it onto the model's b1, then try the point group: rotations
     * by multiples of 60 (90) degrees, each with and without the mirror y -> -y, which maps the
     * theory's lattice onto itself. */
    double base = atan2(s->b1[1], s->b1[0]) - (s->lattice == PK_LATTICE_TRI ? M_PI / 6.0 : 0.0);
    int n_rot = s->lattice == PK_LATTICE_TRI ? 6 : 4;
    size_t n_allowed = 0;
    for (size_t i = 0; i < s->n_q; i++)
        n_allowed += (size_t)s->peaks[i].allowed;
    long best_score = -1;
    for (int mir = 0; mir < 2; mir++)
        for (int r = 0; r < n_rot; r++) {
            double th = base + 2.0 * M_PI * r / n_rot, c = cos(th), sn = sin(th);
            size_t on = 0, common = 0;
            for (size_t j = 0; j < n_v; j++) {
                double x0 = v[2 * j], y0 = mir ? -v[2 * j + 1] : v[2 * j + 1];
                long ip = lookup(s, c * x0 - sn * y0, sn * x0 + c * y0);
                if (ip >= 0) {
                    on++;
                    common += (size_t)s->peaks[ip].allowed;
                }
            }
            long score = (long)(on + 2 * common);
            if (score > best_score) {
                best_score = score;
                res->op_mirror = mir;
                double deg = fmod(th * 180.0 / M_PI, 360.0);
                res->op_angle_deg = deg < 0.0 ? deg + 360.0 : deg;
                res->n_on_lattice = on;
                res->n_common = common;
            }
        }
    res->n_predicted = n_v;
    res->n_allowed = n_allowed;
    res->agrees = res->n_on_lattice == n_v && n_v == n_allowed && res->n_common == n_allowed;
    if (predicted) {
        memset(predicted, 0, s->n_q);
        double th = res->op_angle_deg * M_PI / 180.0, c = cos(th), sn = sin(th);
        for (size_t j = 0; j < n_v; j++) {
            double x0 = v[2 * j], y0 = res->op_mirror ? -v[2 * j + 1] : v[2 * j + 1];
            long ip = lookup(s, c * x0 - sn * y0, sn * x0 + c * y0);
            if (ip >= 0)
                predicted[ip] = 1;
        }
    }
    free(v);
    return PK_OK;
}
