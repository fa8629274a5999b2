/* Spin patterns: parsing, printing, and the initial conditions of paper Sec. II.B/IV.A (impurity
 * nodes displaced by +-dz, all other nodes flat); the named candidate states of Sec. IV.A and
 * Appendix C laid on an impurity superlattice; shell correlations; and the up/down/flat
 * classification of relaxed impurities. */
#include "pucker/spins.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "geometry/supercell_internal.h"

/* -- the superlattice of a model (supercell.h knows no model) -- */

pk_impurities pk_superlattice_impurities(const pk_superlattice *sl)
{
    pk_impurities imp = {PK_IMP_ARRAY, sl->n, sl->m, 0, NULL};
    return imp;
}

int pk_superlattice_of_model(const pk_model *m, pk_superlattice *sl, pk_hnf *cell, pk_err *err)
{
    const pk_impurities *imp = pk_model_impurities(m);
    const pk_mesh *mesh = pk_model_mesh(m);
    pk_lattice_kind kind = pk_mesh_lattice(mesh);
    pk_cell c = pk_mesh_cell(mesh);
    pk_hnf h = {1, 0, 1};
    int rc;
    if (imp->kind == PK_IMP_ARRAY) {
        if ((rc = pk_superlattice_init(kind, imp->n, imp->m, sl, err)) != PK_OK)
            return rc;
        if ((rc = pk_superlattice_hnf_of_cell(sl, &c, &h, err)) != PK_OK)
            return rc;
        long b[4], nu, nv;
        if (!pk_model_array_shape(m, b, &nu, &nv) || nu != h.p || nv != h.r)
            return pk_err_set(err, PK_EINVAL,
                              "impurity numbering of the model (%ld x %ld) differs from the "
                              "supercell's (%ld x %ld)",
                              nu, nv, h.p, h.r);
    } else if (imp->kind == PK_IMP_SINGLE) {
        long n, mm;
        if (!pk_superlattice_array_of_cell(kind, &c, &n, &mm))
            return pk_err_set(err, PK_EINVAL,
                              "the cell (%ld,%ld;%ld,%ld) of this single impurity is not a %s "
                              "superlattice; spin patterns need an --array or a --%s domain",
                              c.a11, c.a12, c.a21, c.a22,
                              kind == PK_LATTICE_TRI ? "triangular" : "square",
                              kind == PK_LATTICE_TRI ? "hex" : "square");
        if ((rc = pk_superlattice_init(kind, n, mm, sl, err)) != PK_OK)
            return rc;
    } else {
        return pk_err_set(err, PK_EINVAL,
                          "spin patterns on a superlattice need an --array or --single model "
                          "(this one has %s impurities)",
                          imp->kind == PK_IMP_NONE ? "no" : "explicitly listed");
    }
    if (cell)
        *cell = h;
    return PK_OK;
}

int pk_pattern_key(const pk_model *m, const signed char *spins, char *key, size_t cap, pk_err *err)
{
    pk_superlattice sl;
    pk_hnf h;
    int rc = pk_superlattice_of_model(m, &sl, &h, err);
    if (rc != PK_OK)
        return rc;
    return pk_pattern_canonical(&sl, h, spins, NULL, NULL, key, cap, err);
}

/* -- named states (the tables of ISING-STATES.md; the tests recompute every entry) -- */

enum {
    RULE_FERRO,   /* +1 */
    RULE_STRIPE,  /* (-1)^v */
    RULE_UUD,     /* -1 if u - v = 0 mod 3 */
    RULE_F4V,     /* f4(v) */
    RULE_ZIGZAG,  /* (-1)^(u - floor(v/2)) */
    RULE_RHOMBIC, /* f4(u - floor(v/2)) */
    RULE_DZIGZAG, /* f4(u + floor(v/2)) */
    RULE_CHECKER, /* (-1)^(u + v) */
    RULE_F4DIAG,  /* f4(u - v) */
};

#define T3 (1.0 / 3.0)

static const pk_spin_state tri_states[] = {
    {"ferro",
     "ferromagnetic: every impurity up",
     PK_LATTICE_TRI,
     RULE_FERRO,
     {1, 0, 0, 1},
     {1, 1, 1}},
    {"striped",
     "rows along b1 alternately up and down",
     PK_LATTICE_TRI,
     RULE_STRIPE,
     {1, 0, 0, 2},
     {-T3, -T3, 1}},
    {"uud",
     "sqrt3 x sqrt3 up-up-down (ferrimagnetic)",
     PK_LATTICE_TRI,
     RULE_UUD,
     {3, 0, 1, 1},
     {-T3, 1, -T3}},
    {"double-striped",
     "rows along b1 up, up, down, down",
     PK_LATTICE_TRI,
     RULE_F4V,
     {1, 0, 0, 4},
     {T3, -T3, -T3}},
    {"zigzag",
     "up and down zigzag chains alternating (the paper's conjectured ground state)",
     PK_LATTICE_TRI,
     RULE_ZIGZAG,
     {2, 0, 1, 2},
     {-T3, T3, -T3}},
    {"rhombic",
     "rhombic-block checkerboard",
     PK_LATTICE_TRI,
     RULE_RHOMBIC,
     {4, 0, 1, 2},
     {0, -T3, -T3}},
    {"double-zigzag",
     "zigzag chains up, up, down, down",
     PK_LATTICE_TRI,
     RULE_DZIGZAG,
     {4, 0, -1, 2},
     {T3, 0, -T3}},
};

static const pk_spin_state square_states[] = {
    {"ferro",
     "ferromagnetic: every impurity up",
     PK_LATTICE_SQUARE,
     RULE_FERRO,
     {1, 0, 0, 1},
     {1, 1, 1}},
    {"checkerboard",
     "Neel checkerboard: nearest neighbours opposite",
     PK_LATTICE_SQUARE,
     RULE_CHECKER,
     {1, 1, -1, 1},
     {-1, 1, 1}},
    {"striped",
     "rows along b1 alternately up and down (2x1)",
     PK_LATTICE_SQUARE,
     RULE_STRIPE,
     {1, 0, 0, 2},
     {0, -1, 1}},
    {"double-striped",
     "rows along b1 up, up, down, down",
     PK_LATTICE_SQUARE,
     RULE_F4V,
     {1, 0, 0, 4},
     {0.5, 0, 0}},
    {"mixed",
     "up-down along b1, up-up-down-down along b2",
     PK_LATTICE_SQUARE,
     RULE_ZIGZAG,
     {2, 0, 1, 2},
     {-0.5, 0, 0}},
    {"diagonal-double-striped",
     "diagonal rows up, up, down, down",
     PK_LATTICE_SQUARE,
     RULE_F4DIAG,
     {4, 0, 1, 1},
     {0, 0, -1}},
};

static long fmod_pos(long a, long n)
{
    long r = a % n;
    return r < 0 ? r + n : r;
}

static long floor_half(long v)
{
    return (v - fmod_pos(v, 2)) / 2;
}

static signed char f4(long i)
{
    return fmod_pos(i, 4) < 2 ? 1 : -1;
}

static signed char parity_sign(long i)
{
    return fmod_pos(i, 2) == 0 ? 1 : -1;
}

size_t pk_spins_n_states(pk_lattice_kind kind)
{
    return kind == PK_LATTICE_TRI ? sizeof tri_states / sizeof tri_states[0]
                                  : sizeof square_states / sizeof square_states[0];
}

const pk_spin_state *pk_spins_state(pk_lattice_kind kind, size_t i)
{
    if (i >= pk_spins_n_states(kind))
        return NULL;
    return kind == PK_LATTICE_TRI ? &tri_states[i] : &square_states[i];
}

const pk_spin_state *pk_spins_state_find(pk_lattice_kind kind, const char *name)
{
    for (size_t i = 0; name && i < pk_spins_n_states(kind); i++)
        if (strcmp(pk_spins_state(kind, i)->name, name) == 0)
            return pk_spins_state(kind, i);
    return NULL;
}

signed char pk_spins_state_spin(const pk_spin_state *st, long u, long v)
{
    switch (st->rule) {
    case RULE_STRIPE:
        return parity_sign(v);
    case RULE_UUD:
        return fmod_pos(u - v, 3) == 0 ? -1 : 1;
    case RULE_F4V:
        return f4(v);
    case RULE_ZIGZAG:
        return parity_sign(u - floor_half(v));
    case RULE_RHOMBIC:
        return f4(u - floor_half(v));
    case RULE_DZIGZAG:
        return f4(u + floor_half(v));
    case RULE_CHECKER:
        return parity_sign(u + v);
    case RULE_F4DIAG:
        return f4(u - v);
    default:
        return 1;
    }
}

pk_hnf pk_spins_state_period(const pk_spin_state *st, signed char *spins)
{
    pk_hnf h = {1, 0, 1};
    pk_hnf_of_basis(&st->period[0], &st->period[2], &h, NULL); /* table bases are regular */
    size_t n = (size_t)(h.p * h.r);
    for (size_t i = 0; spins && i < n; i++)
        spins[i] = pk_spins_state_spin(st, (long)i / h.r, (long)i % h.r);
    return h;
}

long pk_spins_state_min_k(const pk_spin_state *st)
{
    /* Z^2 / P has invariant factors d1 | d2 with d1 = gcd of the entries, d1*d2 = |det| */
    const long *p = st->period;
    long det = labs(p[0] * p[3] - p[1] * p[2]);
    long g = 0;
    for (int k = 0; k < 4; k++) {
        long a = labs(p[k]), b = g;
        while (b) {
            long t = a % b;
            a = b;
            b = t;
        }
        g = a;
    }
    return det / g;
}

int pk_spins_state_cell(const pk_spin_state *st, long n, long m, pk_cell *cell, pk_err *err)
{
    pk_superlattice sl;
    int rc = pk_superlattice_init(st->kind, n, m, &sl, err);
    if (rc != PK_OK)
        return rc;
    /* the reduced basis of the period lattice: the most compact cell for the mesh */
    *cell = pk_superlattice_cell_of_hnf(&sl, pk_spins_state_period(st, NULL));
    return PK_OK;
}

/* The "does not fit" message: which domains and cells would take the state. */
static int no_fit(const pk_spin_state *st, const pk_superlattice *sl, pk_err *err)
{
    long k = pk_spins_state_min_k(st);
    pk_cell own;
    pk_spins_state_cell(st, sl->n, sl->m, &own, NULL);
    signed char tmp[64];
    pk_hnf ph = pk_spins_state_period(st, tmp);
    long nsites = ph.p * ph.r;
    char hint[96];
    if (sl->kind == PK_LATTICE_TRI && sl->n == sl->m)
        snprintf(hint, sizeof hint,
                 "in a hexagonal domain of R = k*n, e.g. --hex %ld with --array %ld,%ld", k * sl->n,
                 sl->n, sl->m);
    else if (sl->kind == PK_LATTICE_SQUARE && (sl->n == 0 || sl->m == 0) &&
             (k * labs(sl->n + sl->m)) % 2 == 0)
        snprintf(hint, sizeof hint,
                 "in a square domain of 2R = k*n, e.g. --square %ld with --array %ld,%ld",
                 k * labs(sl->n + sl->m) / 2, sl->n, sl->m);
    else
        snprintf(hint, sizeof hint, "for the supercell k*b1, k*b2, e.g. --cell %ld,%ld,%ld,%ld",
                 k * sl->b[0], k * sl->b[1], k * sl->b[2], k * sl->b[3]);
    return pk_err_set(err, PK_EINVAL,
                      "%s does not fit this cell in any orientation: it needs k divisible by %ld "
                      "%s; or its own %ld-impurity cell: --array %ld,%ld --cell %ld,%ld,%ld,%ld",
                      st->name, k, hint, nsites, sl->n, sl->m, own.a11, own.a12, own.a21, own.a22);
}

int pk_spins_state_fill(const pk_model *m, const pk_spin_state *st, signed char *spins,
                        size_t *i_op, pk_err *err)
{
    pk_superlattice sl;
    pk_hnf cell;
    int rc = pk_superlattice_of_model(m, &sl, &cell, err);
    if (rc != PK_OK)
        return rc;
    if (sl.kind != st->kind)
        return pk_err_set(err, PK_EINVAL, "%s is a state of the %s lattice, the model is %s",
                          st->name, pk_lattice_name(st->kind), pk_lattice_name(sl.kind));
    signed char ps[64];
    pk_hnf period = pk_spins_state_period(st, ps);
    long k = pk_pattern_lay(period, ps, cell, sl.lattice_ops, sl.n_lattice_ops, spins);
    if (k < 0)
        return no_fit(st, &sl, err);
    if (i_op)
        *i_op = (size_t)k;
    return PK_OK;
}

/* -- parsing and printing -- */

static int parse_key(const pk_model *m, const char *text, signed char *spins, pk_err *err)
{
    pk_superlattice sl;
    pk_hnf cell;
    int rc = pk_superlattice_of_model(m, &sl, &cell, err);
    if (rc != PK_OK)
        return rc;
    size_t cap = strlen(text) + 1;
    signed char *ps = malloc(cap);
    if (!ps)
        return pk_err_set(err, PK_ENOMEM, "out of memory parsing a pattern key");
    pk_hnf period;
    rc = pk_pattern_parse_key(text, &period, ps, cap, err);
    /* host symmetries only: the laid pattern then has the key it was given */
    if (rc == PK_OK && pk_pattern_lay(period, ps, cell, sl.ops, sl.n_ops, spins) < 0) {
        pk_cell c = pk_superlattice_cell_of_hnf(&sl, period);
        rc = pk_err_set(err, PK_EINVAL,
                        "pattern key '%.40s' does not fit this cell: the cell must be a "
                        "supercell of the key's, e.g. --array %ld,%ld --cell %ld,%ld,%ld,%ld",
                        text, sl.n, sl.m, c.a11, c.a12, c.a21, c.a22);
    }
    free(ps);
    return rc;
}

static void state_names(pk_lattice_kind kind, char *buf, size_t cap)
{
    size_t w = 0;
    buf[0] = '\0';
    for (size_t i = 0; i < pk_spins_n_states(kind) && w < cap; i++)
        w += (size_t)snprintf(buf + w, cap - w, "%s%s", i ? ", " : "",
                              pk_spins_state(kind, i)->name);
}

int pk_spins_parse(const pk_model *m, const char *text, signed char *spins, pk_err *err)
{
    size_t n = pk_model_n_impurities(m);
    if (!text || !*text)
        return pk_err_set(err, PK_EINVAL, "empty spin pattern");
    signed char all = 2;
    if (strcmp(text, "up") == 0 || strcmp(text, "ferro") == 0)
        all = 1;
    else if (strcmp(text, "down") == 0)
        all = -1;
    else if (strcmp(text, "flat") == 0)
        all = 0;
    if (all != 2) {
        for (size_t q = 0; q < n; q++)
            spins[q] = all;
        return PK_OK;
    }
    pk_lattice_kind kind = pk_mesh_lattice(pk_model_mesh(m));
    const pk_spin_state *st = pk_spins_state_find(kind, text);
    if (st)
        return pk_spins_state_fill(m, st, spins, NULL, err);
    if (strchr(text, ':'))
        return parse_key(m, text, spins, err);
    size_t len = strlen(text);
    for (size_t q = 0; q < len; q++)
        if (text[q] != '+' && text[q] != '-' && text[q] != '0') {
            char names[160];
            state_names(kind, names, sizeof names);
            return pk_err_set(err, PK_EINVAL,
                              "spin pattern '%.30s': character %zu is '%c'; expected '+', '-', "
                              "'0', a key N:p,q,r:signs, or a name: up, down, flat, %s",
                              text, q + 1, text[q], names);
        }
    if (len != n)
        return pk_err_set(err, PK_EINVAL,
                          "spin pattern has %zu signs but the cell holds %zu impurities", len, n);
    for (size_t q = 0; q < n; q++)
        spins[q] = text[q] == '+' ? 1 : text[q] == '-' ? -1 : 0;
    return PK_OK;
}

void pk_spins_format(const signed char *spins, size_t n, char *out)
{
    for (size_t q = 0; q < n; q++)
        out[q] = spins[q] > 0 ? '+' : spins[q] < 0 ? '-' : '0';
    out[n] = '\0';
}

void pk_spins_apply(const pk_model *m, const signed char *spins, double dz, double *x)
{
    size_t n = pk_model_n_impurities(m);
    for (size_t q = 0; q < n; q++)
        x[3 * pk_model_impurity_node(m, q) + 2] = spins[q] * dz;
}

/* -- correlations -- */

int pk_spins_shell_corr(const pk_model *m, const signed char *spins, int n_shells, double *c,
                        pk_err *err)
{
    pk_superlattice sl;
    pk_hnf cell;
    int rc = pk_superlattice_of_model(m, &sl, &cell, err);
    if (rc != PK_OK)
        return rc;
    return pk_pattern_shell_corr(sl.kind, cell, spins, n_shells, c, err);
}

/* -- classification -- */

pk_classify_opts pk_classify_opts_default(void)
{
    pk_classify_opts o = {0.25, 1e-3, 0.0};
    return o;
}

/* Near a minimum x* with Hessian H, x - x* = H^-1 g. At the end of a first-order relaxation
 * near gamma_c the remaining gradient lies along the softest mode phi (|phi| = 1, eigenvalue
 * lambda): g = lambda * a * phi, so max|g| = lambda * |a| * max|phi_i|, and the impurity height
 * a * (phi_imp - mean phi_boundary) is at most 2 |a| max|phi_i| = 2 max|g| / lambda. */
double pk_spins_resid_height(double max_grad, double lambda_min)
{
    if (!(lambda_min > 0.0) || !isfinite(lambda_min) || !(max_grad >= 0.0) || !isfinite(max_grad))
        return 0.0;
    return 2.0 * max_grad / lambda_min;
}

int pk_spins_classify(const pk_model *m, const double *heights, const signed char *initial,
                      const pk_classify_opts *opts, signed char *final, unsigned char *flipped,
                      char *key, size_t cap, pk_classify_result *res, pk_err *err)
{
    pk_classify_opts o = opts ? *opts : pk_classify_opts_default();
    if (!(o.rel_flat >= 0.0) || !isfinite(o.rel_flat))
        return pk_err_set(err, PK_EINVAL, "rel_flat must be finite and >= 0 (got %g)", o.rel_flat);
    if (!(o.abs_flat >= 0.0) || !isfinite(o.abs_flat))
        return pk_err_set(err, PK_EINVAL, "abs_flat must be finite and >= 0 (got %g)", o.abs_flat);
    if (!(o.resid_height >= 0.0) || !isfinite(o.resid_height))
        return pk_err_set(err, PK_EINVAL, "resid_height must be finite and >= 0 (got %g)",
                          o.resid_height);
    size_t n = pk_model_n_impurities(m);
    memset(res, 0, sizeof *res);
    double ss = 0.0;
    for (size_t q = 0; q < n; q++) {
        if (!isfinite(heights[q]))
            return pk_err_set(err, PK_EINVAL, "height of impurity %zu is not finite (%g)", q,
                              heights[q]);
        ss += heights[q] * heights[q];
    }
    res->rms = n ? sqrt(ss / (double)n) : 0.0;
    res->threshold = fmax(fmax(o.abs_flat, o.resid_height), o.rel_flat * res->rms);
    for (size_t q = 0; q < n; q++) {
        double h = heights[q];
        final[q] = h > res->threshold ? 1 : h < -res->threshold ? -1 : 0;
        res->n_up += final[q] > 0;
        res->n_down += final[q] < 0;
        res->n_flat += final[q] == 0;
        int fl = initial ? final[q] != initial[q] : 0;
        res->n_flipped += (size_t)fl;
        if (flipped)
            flipped[q] = (unsigned char)fl;
    }
    if (key && cap)
        key[0] = '\0';
    pk_superlattice sl;
    pk_hnf cell;
    if (pk_superlattice_of_model(m, &sl, &cell, NULL) != PK_OK)
        return PK_OK; /* explicit site lists have no superlattice: no key */
    size_t kcap = pk_pattern_key_cap(n);
    char *kf = malloc(kcap), *ki = malloc(kcap);
    int rc = PK_OK;
    if (!kf || !ki) {
        rc = pk_err_set(err, PK_ENOMEM, "out of memory classifying spins");
        goto done;
    }
    if ((rc = pk_pattern_canonical(&sl, cell, final, NULL, NULL, kf, kcap, err)) != PK_OK)
        goto done;
    if (key) {
        if (cap < strlen(kf) + 1) {
            rc = pk_err_set(err, PK_EINVAL, "key buffer of %zu bytes is too small (need %zu)", cap,
                            strlen(kf) + 1);
            goto done;
        }
        memcpy(key, kf, strlen(kf) + 1);
    }
    res->has_key = 1;
    if (initial) {
        if ((rc = pk_pattern_canonical(&sl, cell, initial, NULL, NULL, ki, kcap, err)) != PK_OK)
            goto done;
        res->same_pattern = strcmp(ki, kf) == 0;
    }
done:
    free(kf);
    free(ki);
    return rc;
}
