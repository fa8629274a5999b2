/* Catalog schema (docs/catalog.md): the field tables of the stored rows, the names of stored
 * enums, the run parameters (defaults, checks, differences) and the physics that decides whether
 * two records can be one state (paper Sec. IV-V). No HDF5 and no files here. */
#include "explorer/catalog_schema.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* clang-format off */
#define R(m, k, n) {#m, offsetof(rec_row, m), k, n}
const field pk_cat_rec_fields[] = {
    R(start_key, F_I64, 1),      R(initial_pattern, F_I64, 1),     R(final_pattern, F_I64, 1),
    R(final_key, F_I64, 1),      R(message, F_I64, 1),             R(method, F_STR, 8),
    R(status, F_STR, 16),        R(stop, F_STR, 24),               R(lattice, F_STR, 8),
    R(imp_kind, F_STR, 8),       R(omega0, F_STR, 8),              R(array, F_I64ARR, 2),
    R(cell, F_I64ARR, 4),        R(eps, F_F64, 1),                 R(k, F_F64, 1),
    R(kappa_tilde, F_F64, 1),    R(gamma, F_F64, 1),               R(n_impurities, F_I64, 1),
    R(n_nodes, F_I64, 1),        R(energy, F_F64, 1),              R(e_stretch, F_F64, 1),
    R(e_bend, F_F64, 1),         R(energy_per_impurity, F_F64, 1), R(rms_height, F_F64, 1),
    R(area, F_F64, 1),           R(delta_area, F_F64, 1),          R(max_grad, F_F64, 1),
    R(seconds, F_F64, 1),        R(iterations, F_I64, 1),          R(evaluations, F_I64, 1),
    R(is_minimum, F_I32, 1),     R(lowest_eigenvalue, F_F64, 1),   R(n_negative, F_I64, 1),
    R(seed, F_U64, 1),           R(pucker_version, F_STR, 16),     R(impurity_offset, F_I64, 1),
    R(coords_offset, F_I64, 1),  R(minimum, F_I64, 1),             R(new_minimum, F_I32, 1),
    R(other_method, F_I64, 1),   R(disagrees, F_I32, 1),
};
#undef R
const size_t pk_cat_n_rec_fields = sizeof pk_cat_rec_fields / sizeof pk_cat_rec_fields[0];
#define M(m, k) {#m, offsetof(min_row, m), k, 1}
const field pk_cat_min_fields[] = {M(record, F_I64), M(energy_per_impurity, F_F64),
                                   M(is_minimum, F_I32)};
#undef M
const size_t pk_cat_n_min_fields = sizeof pk_cat_min_fields / sizeof pk_cat_min_fields[0];
#define I(m) {#m, offsetof(pk_catalog_impurity, m), F_F64, 1}
const field pk_cat_imp_fields[] = {I(height), I(e_stretch), I(e_bend)};
#undef I
const size_t pk_cat_n_imp_fields = sizeof pk_cat_imp_fields / sizeof pk_cat_imp_fields[0];
/* clang-format on */

/* -- names of enums -- */

const char *pk_rec_status_name(pk_rec_status s)
{
    switch (s) {
    case PK_REC_OK:
        return "ok";
    case PK_REC_NONFINITE:
        return "nonfinite";
    case PK_REC_NOT_CONVERGED:
        return "not_converged";
    case PK_REC_HESSIAN_FAILED:
        return "hessian_failed";
    case PK_REC_ERROR:
        return "error";
    }
    return "unknown";
}

int pk_cat_parse_status(const char *s, pk_rec_status *out)
{
    for (int i = PK_REC_OK; i <= PK_REC_ERROR; i++)
        if (strcmp(s, pk_rec_status_name((pk_rec_status)i)) == 0) {
            *out = (pk_rec_status)i;
            return 0;
        }
    return -1;
}

int pk_cat_parse_stop(const char *s, pk_stop *out)
{
    for (int i = PK_STOP_CONVERGED; i < PK_STOP_N_REASONS; i++)
        if (strcmp(s, pk_stop_name((pk_stop)i)) == 0) {
            *out = (pk_stop)i;
            return 0;
        }
    return -1;
}

int pk_cat_parse_imp_kind(const char *s, pk_imp_kind *out)
{
    for (int i = PK_IMP_NONE; i <= PK_IMP_ARRAY; i++)
        if (strcmp(s, pk_imp_kind_name((pk_imp_kind)i)) == 0) {
            *out = (pk_imp_kind)i;
            return 0;
        }
    return -1;
}

/* -- parameters -- */

pk_catalog_params pk_catalog_params_default(void)
{
    pk_catalog_params p;
    memset(&p, 0, sizeof p);
    snprintf(p.run_kind, sizeof p.run_kind, "run");
    p.lattice = PK_LATTICE_TRI;
    p.imp_kind = PK_IMP_NONE;
    p.eps = 0.1;
    p.k = 1.0;
    p.omega0 = PK_OMEGA0_LINEAR;
    p.grad_tol = 1e-9;
    p.max_evals = 1000000;
    p.dz = 0.1;
    p.seed = 1;
    snprintf(p.methods, sizeof p.methods, "fire,lbfgs");
    /* docs/catalog.md: FIRE and L-BFGS ends of one minimum agree to ~1e-14 relative; distinct
     * minima of the small arrays measured differ by >= 1e-4 relative */
    p.dedup_rtol = 1e-8;
    p.dedup_atol = 1e-12;
    return p;
}

int pk_cat_has_nul(const char *s, size_t cap)
{
    return memchr(s, '\0', cap) != NULL;
}

int pk_catalog_params_check(const pk_catalog_params *p, pk_err *err)
{
    if (!p)
        return pk_err_set(err, PK_EINVAL, "no catalog parameters given");
    if (!pk_cat_has_nul(p->run_kind, sizeof p->run_kind) ||
        !pk_cat_has_nul(p->methods, sizeof p->methods) ||
        !pk_cat_has_nul(p->settings, sizeof p->settings) ||
        !pk_cat_has_nul(p->campaign, sizeof p->campaign))
        return pk_err_set(err, PK_EINVAL, "catalog parameters: a text field is not terminated");
    if (p->lattice != PK_LATTICE_TRI && p->lattice != PK_LATTICE_SQUARE)
        return pk_err_set(err, PK_EINVAL, "catalog parameters: unknown lattice %d",
                          (int)p->lattice);
    if (p->imp_kind != PK_IMP_NONE && p->imp_kind != PK_IMP_SINGLE && p->imp_kind != PK_IMP_ARRAY)
        return pk_err_set(err, PK_EINVAL,
                          "catalog parameters: impurity kind '%s' cannot be catalogued (arrays, "
                          "single impurities or none)",
                          pk_imp_kind_name(p->imp_kind));
    pk_params mp = {p->eps, p->k, p->kappa_tilde};
    int rc = pk_params_check(&mp, err);
    if (rc != PK_OK)
        return rc;
    if (!(p->gamma >= 0.0) || isnan(p->gamma))
        return pk_err_set(err, PK_EINVAL, "catalog parameters: gamma must be >= 0 (got %g)",
                          p->gamma);
    if (!(p->grad_tol > 0.0) || !isfinite(p->grad_tol) || !isfinite(p->dz) || p->max_evals < 0)
        return pk_err_set(err, PK_EINVAL,
                          "catalog parameters: grad_tol %g, dz %g, max_evals %ld out of range",
                          p->grad_tol, p->dz, p->max_evals);
    if (!(p->dedup_rtol >= 0.0) || !(p->dedup_atol >= 0.0) || !isfinite(p->dedup_rtol) ||
        !isfinite(p->dedup_atol))
        return pk_err_set(err, PK_EINVAL,
                          "catalog parameters: dedup tolerances must be finite and >= 0 (got "
                          "rtol %g, atol %g)",
                          p->dedup_rtol, p->dedup_atol);
    if (p->shard_count < 0 ||
        (p->shard_count > 0 && !(p->shard_index >= 0 && p->shard_index < p->shard_count)) ||
        (p->shard_count == 0 && p->shard_index != 0))
        return pk_err_set(err, PK_EINVAL,
                          "catalog parameters: shard %ld/%ld out of range (0 <= i < n, or 0/0 for "
                          "no shard)",
                          p->shard_index, p->shard_count);
    if (p->shard_count > 0 && !p->campaign[0])
        return pk_err_set(err, PK_EINVAL, "catalog parameters: a shard needs its campaign");
    return PK_OK;
}

typedef struct {
    char *buf;
    size_t cap, len;
    int n;
} diffbuf;

static void diff_add(diffbuf *d, const char *name, const char *a, const char *b)
{
    d->n++;
    if (!d->buf || d->cap == 0 || d->len + 1 >= d->cap)
        return;
    int w = snprintf(d->buf + d->len, d->cap - d->len, "%s%s (%s vs %s)", d->n > 1 ? ", " : "",
                     name, a, b);
    if (w > 0)
        d->len = d->len + (size_t)w < d->cap ? d->len + (size_t)w : d->cap - 1;
}

static void diff_num(diffbuf *d, const char *name, double a, double b)
{
    if (a == b || (isnan(a) && isnan(b)))
        return;
    char sa[32], sb[32];
    snprintf(sa, sizeof sa, "%.10g", a);
    snprintf(sb, sizeof sb, "%.10g", b);
    if (strcmp(sa, sb) == 0) { /* equal to 10 digits: show them all */
        snprintf(sa, sizeof sa, "%.17g", a);
        snprintf(sb, sizeof sb, "%.17g", b);
    }
    diff_add(d, name, sa, sb);
}

static void diff_str(diffbuf *d, const char *name, const char *a, const char *b)
{
    if (strcmp(a, b) != 0) {
        char qa[72], qb[72];
        snprintf(qa, sizeof qa, "'%.64s'", a);
        snprintf(qb, sizeof qb, "'%.64s'", b);
        diff_add(d, name, qa, qb);
    }
}

int pk_catalog_params_diff(const pk_catalog_params *a, const pk_catalog_params *b,
                           pk_params_scope scope, char *what, size_t cap)
{
    diffbuf d = {what, cap, 0, 0};
    if (what && cap)
        what[0] = '\0';
    diff_str(&d, "lattice", pk_lattice_name(a->lattice), pk_lattice_name(b->lattice));
    diff_str(&d, "impurity kind", pk_imp_kind_name(a->imp_kind), pk_imp_kind_name(b->imp_kind));
    if (a->array_n != b->array_n || a->array_m != b->array_m) {
        char sa[48], sb[48];
        snprintf(sa, sizeof sa, "(%ld,%ld)", a->array_n, a->array_m);
        snprintf(sb, sizeof sb, "(%ld,%ld)", b->array_n, b->array_m);
        diff_add(&d, "array", sa, sb);
    }
    diff_num(&d, "eps", a->eps, b->eps);
    diff_num(&d, "k", a->k, b->k);
    diff_num(&d, "kappa_tilde", a->kappa_tilde, b->kappa_tilde);
    diff_num(&d, "gamma", a->gamma, b->gamma);
    diff_str(&d, "omega0 convention", pk_omega0_name(a->omega0), pk_omega0_name(b->omega0));
    diff_num(&d, "grad_tol", a->grad_tol, b->grad_tol);
    diff_num(&d, "max_evals", (double)a->max_evals, (double)b->max_evals);
    diff_num(&d, "dz", a->dz, b->dz);
    diff_str(&d, "settings", a->settings, b->settings);
    diff_num(&d, "dedup_rtol", a->dedup_rtol, b->dedup_rtol);
    diff_num(&d, "dedup_atol", a->dedup_atol, b->dedup_atol);
    if (scope == PK_PARAMS_RESUME) {
        diff_str(&d, "run kind", a->run_kind, b->run_kind);
        diff_str(&d, "methods", a->methods, b->methods);
        if (a->seed != b->seed) {
            char sa[32], sb[32];
            snprintf(sa, sizeof sa, "%lu", a->seed);
            snprintf(sb, sizeof sb, "%lu", b->seed);
            diff_add(&d, "seed", sa, sb);
        }
        if (a->shard_index != b->shard_index || a->shard_count != b->shard_count) {
            char sa[48], sb[48];
            snprintf(sa, sizeof sa, "%ld/%ld", a->shard_index, a->shard_count);
            snprintf(sb, sizeof sb, "%ld/%ld", b->shard_index, b->shard_count);
            diff_add(&d, "shard", sa, sb);
        }
        diff_str(&d, "campaign", a->campaign, b->campaign);
    }
    return d.n;
}

pk_catalog_opts pk_catalog_opts_default(void)
{
    pk_catalog_opts o = {1, 64};
    return o;
}

pk_catalog_record pk_catalog_record_default(void)
{
    pk_catalog_record r;
    memset(&r, 0, sizeof r);
    r.method = PK_METHOD_FIRE;
    r.status = PK_REC_OK;
    r.is_minimum = PK_HESSIAN_UNCHECKED;
    r.lowest_eigenvalue = NAN;
    r.n_negative = -1;
    return r;
}

/* -- physics of a record: what must agree for two records to be the same state -- */

int pk_cat_same_physics(const rec_row *a, const rec_row *b)
{
    return strcmp(a->lattice, b->lattice) == 0 && strcmp(a->imp_kind, b->imp_kind) == 0 &&
           strcmp(a->omega0, b->omega0) == 0 && a->array[0] == b->array[0] &&
           a->array[1] == b->array[1] && a->eps == b->eps && a->k == b->k &&
           a->kappa_tilde == b->kappa_tilde && a->gamma == b->gamma;
}

void pk_cat_physics_of_params(const pk_catalog_params *p, rec_row *r)
{
    snprintf(r->lattice, sizeof r->lattice, "%s", pk_lattice_name(p->lattice));
    snprintf(r->imp_kind, sizeof r->imp_kind, "%s", pk_imp_kind_name(p->imp_kind));
    snprintf(r->omega0, sizeof r->omega0, "%s", pk_omega0_name(p->omega0));
    r->array[0] = p->array_n;
    r->array[1] = p->array_m;
    r->eps = p->eps;
    r->k = p->k;
    r->kappa_tilde = p->kappa_tilde;
    r->gamma = p->gamma;
}

int pk_cat_within_tol(double a, double b, const pk_catalog_params *p)
{
    return fabs(a - b) <= p->dedup_atol + p->dedup_rtol * fmax(fabs(a), fabs(b));
}
