/* Catalogs of minima in HDF5 (include/pucker/catalog.h, layout in docs/catalog.md): the store of
 * the metastable states an enumeration of spin patterns finds (paper Sec. IV-V).
 *
 * Durability: tables have room reserved in advance (contiguous, allocated and filled when the file
 * is made). An append writes only into reserved rows beyond the committed counts, then one
 * aligned 8-byte write of the counts (/committed) commits it; no HDF5 metadata changes. When room
 * runs out, or on close, the whole file is written anew under a temporary name and renamed. */
#include "pucker/catalog.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <pthread.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "explorer/h5_internal.h"
#include "pucker/version.h"

#define MAX_KEY 4095         /* longest key or message, bytes */
#define MAX_ROWS 2000000000L /* /committed holds int32 counts */
#define MAX_HEAP (1L << 34)  /* longest heap dataset we agree to read (elements) */
#define MIN_HEAP 4096        /* smallest room reserved in a heap dataset */

/* -- rows as stored (one struct per compound dataset; field tables below) -- */

typedef struct {
    int64_t start_key, initial_pattern, final_pattern, final_key, message; /* /text offsets */
    char method[8], status[16], stop[24];
    char lattice[8], imp_kind[8], omega0[8];
    int64_t array[2], cell[4];
    double eps, k, kappa_tilde, gamma;
    int64_t n_impurities, n_nodes;
    double energy, e_stretch, e_bend, energy_per_impurity;
    double rms_height, area, delta_area, max_grad, seconds;
    int64_t iterations, evaluations;
    int32_t is_minimum;
    double lowest_eigenvalue;
    int64_t n_negative;
    uint64_t seed;
    char pucker_version[16];
    int64_t impurity_offset, coords_offset;
    int64_t minimum;
    int32_t new_minimum;
    int64_t other_method;
    int32_t disagrees;
} rec_row;

typedef struct {
    int64_t record;
    double energy_per_impurity;
    int32_t is_minimum;
} min_row;

typedef enum { F_I64, F_I32, F_U64, F_F64, F_STR, F_I64ARR } fkind;

typedef struct {
    const char *name;
    size_t off;
    fkind kind;
    size_t n; /* F_STR: bytes; F_I64ARR: elements */
} field;

/* clang-format off */
#define R(m, k, n) {#m, offsetof(rec_row, m), k, n}
static const field rec_fields[] = {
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
#define M(m, k) {#m, offsetof(min_row, m), k, 1}
static const field min_fields[] = {M(record, F_I64), M(energy_per_impurity, F_F64),
                                   M(is_minimum, F_I32)};
#undef M
#define I(m) {#m, offsetof(pk_catalog_impurity, m), F_F64, 1}
static const field imp_fields[] = {I(height), I(e_stretch), I(e_bend)};
#undef I
/* clang-format on */
#define N_FIELDS(a) (sizeof(a) / sizeof(a[0]))

/* -- string hash map: key (a /text offset) -> head of a chain of rows -- */

typedef struct {
    int64_t key;  /* offset into the catalog's text, -1 = empty slot */
    int64_t head; /* first row of the chain */
} slot;

typedef struct {
    slot *s;
    size_t cap, n; /* cap is a power of two */
} strmap;

static uint64_t hash_str(const char *s)
{
    uint64_t h = 1469598103934665603ULL; /* FNV-1a */
    for (; *s; s++)
        h = (h ^ (unsigned char)*s) * 1099511628211ULL;
    return h;
}

/* -- the catalog -- */

typedef struct {
    hid_t file, rec, min, imp, coords, text, commit;
} h5set;

struct pk_catalog {
    char *path, *lock_path, *tmp_path;
    int writable, broken, lock_fd, has_mutex, mixed;
    pthread_mutex_t mutex;
    pk_catalog_params params;
    pk_catalog_opts opts;
    char writer_version[32];
    h5set h;
    hid_t t_rec_mem, t_rec_file, t_min_mem, t_min_file, t_imp_mem, t_imp_file;
    /* committed content (n_*) and in-memory room (cap_*) */
    rec_row *rec;
    size_t n_rec, cap_rec;
    min_row *min;
    size_t n_min, cap_min;
    pk_catalog_impurity *imp;
    size_t n_imp, cap_imp;
    char *text;
    size_t n_text, cap_text;
    size_t n_coords; /* doubles used in /coords */
    /* reserved room in the file (writer) */
    size_t f_rec, f_min, f_imp, f_coords, f_text;
    /* derived: chains and flags */
    int64_t *rec_next_start, *rec_next_in_min, *rec_other; /* per record */
    int *rec_dis;
    int64_t *min_first_rec, *min_last_rec, *min_next_key; /* per minimum */
    size_t *min_count;
    int *min_flags, *min_seen;
    size_t n_failures;
    strmap starts, finals;
};

static void h5set_init(h5set *h)
{
    h->file = h->rec = h->min = h->imp = h->coords = h->text = h->commit = -1;
}

static void h5set_close(h5set *h)
{
    hid_t *ds[] = {&h->rec, &h->min, &h->imp, &h->coords, &h->text, &h->commit};
    for (size_t i = 0; i < sizeof ds / sizeof ds[0]; i++)
        if (*ds[i] >= 0) {
            H5Dclose(*ds[i]);
            *ds[i] = -1;
        }
    if (h->file >= 0)
        H5Fclose(h->file);
    h->file = -1;
}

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

static int parse_status(const char *s, pk_rec_status *out)
{
    for (int i = PK_REC_OK; i <= PK_REC_ERROR; i++)
        if (strcmp(s, pk_rec_status_name((pk_rec_status)i)) == 0) {
            *out = (pk_rec_status)i;
            return 0;
        }
    return -1;
}

static int parse_stop(const char *s, pk_stop *out)
{
    for (int i = PK_STOP_CONVERGED; i < PK_STOP_N_REASONS; i++)
        if (strcmp(s, pk_stop_name((pk_stop)i)) == 0) {
            *out = (pk_stop)i;
            return 0;
        }
    return -1;
}

static int parse_imp_kind(const char *s, pk_imp_kind *out)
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

static int has_nul(const char *s, size_t cap)
{
    return memchr(s, '\0', cap) != NULL;
}

int pk_catalog_params_check(const pk_catalog_params *p, pk_err *err)
{
    if (!p)
        return pk_err_set(err, PK_EINVAL, "no catalog parameters given");
    if (!has_nul(p->run_kind, sizeof p->run_kind) || !has_nul(p->methods, sizeof p->methods) ||
        !has_nul(p->settings, sizeof p->settings))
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

static int same_physics(const rec_row *a, const rec_row *b)
{
    return strcmp(a->lattice, b->lattice) == 0 && strcmp(a->imp_kind, b->imp_kind) == 0 &&
           strcmp(a->omega0, b->omega0) == 0 && a->array[0] == b->array[0] &&
           a->array[1] == b->array[1] && a->eps == b->eps && a->k == b->k &&
           a->kappa_tilde == b->kappa_tilde && a->gamma == b->gamma;
}

static void physics_of_params(const pk_catalog_params *p, rec_row *r)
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

static int within_tol(double a, double b, const pk_catalog_params *p)
{
    return fabs(a - b) <= p->dedup_atol + p->dedup_rtol * fmax(fabs(a), fabs(b));
}

/* -- memory -- */

static int grow(void **p, size_t *cap, size_t need, size_t elem)
{
    if (need <= *cap)
        return 0;
    size_t n = *cap ? *cap : 16;
    while (n < need) {
        if (n > SIZE_MAX / 2 / elem)
            return -1;
        n *= 2;
    }
    void *q = realloc(*p, n * elem);
    if (!q)
        return -1;
    *p = q;
    *cap = n;
    return 0;
}

/* Room for `need` records and minima in the derived per-row arrays. */
static int grow_derived(pk_catalog *c, size_t need_rec, size_t need_min)
{
    size_t cr = c->cap_rec, cm = c->cap_min;
    if (grow((void **)&c->rec, &c->cap_rec, need_rec, sizeof *c->rec))
        return -1;
    if (c->cap_rec != cr) {
        size_t n = c->cap_rec;
        int64_t *a = realloc(c->rec_next_start, n * sizeof *a);
        if (a)
            c->rec_next_start = a;
        int64_t *b = realloc(c->rec_next_in_min, n * sizeof *b);
        if (b)
            c->rec_next_in_min = b;
        int64_t *o = realloc(c->rec_other, n * sizeof *o);
        if (o)
            c->rec_other = o;
        int *d = realloc(c->rec_dis, n * sizeof *d);
        if (d)
            c->rec_dis = d;
        if (!a || !b || !o || !d)
            return -1;
    }
    if (grow((void **)&c->min, &c->cap_min, need_min, sizeof *c->min))
        return -1;
    if (c->cap_min != cm) {
        size_t n = c->cap_min;
        int64_t *f = realloc(c->min_first_rec, n * sizeof *f);
        if (f)
            c->min_first_rec = f;
        int64_t *l = realloc(c->min_last_rec, n * sizeof *l);
        if (l)
            c->min_last_rec = l;
        int64_t *k = realloc(c->min_next_key, n * sizeof *k);
        if (k)
            c->min_next_key = k;
        size_t *cnt = realloc(c->min_count, n * sizeof *cnt);
        if (cnt)
            c->min_count = cnt;
        int *fl = realloc(c->min_flags, n * sizeof *fl);
        if (fl)
            c->min_flags = fl;
        int *s = realloc(c->min_seen, n * sizeof *s);
        if (s)
            c->min_seen = s;
        if (!f || !l || !k || !cnt || !fl || !s)
            return -1;
    }
    return 0;
}

/* Put s into the text after `*len` (uncommitted until n_text is moved). Returns its offset or -1
 * on allocation failure. */
static int64_t text_put(pk_catalog *c, size_t *len, const char *s)
{
    if (!s)
        s = "";
    size_t n = strlen(s) + 1;
    if (grow((void **)&c->text, &c->cap_text, *len + n, 1))
        return -1;
    memcpy(c->text + *len, s, n);
    int64_t off = (int64_t)*len;
    *len += n;
    return off;
}

static const char *text_at(const pk_catalog *c, int64_t off)
{
    return c->text + off;
}

/* -- string maps -- */

static int64_t *map_find(const pk_catalog *c, const strmap *m, const char *key)
{
    if (!m->cap)
        return NULL;
    size_t i = hash_str(key) & (m->cap - 1);
    while (m->s[i].key >= 0) {
        if (strcmp(text_at(c, m->s[i].key), key) == 0)
            return &m->s[i].head;
        i = (i + 1) & (m->cap - 1);
    }
    return NULL;
}

static int map_insert(const pk_catalog *c, strmap *m, int64_t key, int64_t head)
{
    if (2 * (m->n + 1) > m->cap) {
        size_t ncap = m->cap ? 2 * m->cap : 64;
        slot *ns = malloc(ncap * sizeof *ns);
        if (!ns)
            return -1;
        for (size_t i = 0; i < ncap; i++)
            ns[i].key = -1;
        for (size_t i = 0; i < m->cap; i++)
            if (m->s[i].key >= 0) {
                size_t j = hash_str(text_at(c, m->s[i].key)) & (ncap - 1);
                while (ns[j].key >= 0)
                    j = (j + 1) & (ncap - 1);
                ns[j] = m->s[i];
            }
        free(m->s);
        m->s = ns;
        m->cap = ncap;
    }
    size_t i = hash_str(text_at(c, key)) & (m->cap - 1);
    while (m->s[i].key >= 0)
        i = (i + 1) & (m->cap - 1);
    m->s[i].key = key;
    m->s[i].head = head;
    m->n++;
    return 0;
}

/* -- derived structures: chains by start and by final key, counts, flags -- */

static int verdicts_differ(const rec_row *a, const rec_row *b)
{
    int oka = strcmp(a->status, "ok") == 0, okb = strcmp(b->status, "ok") == 0;
    if (oka != okb)
        return 1;
    if (!oka)
        return 0;
    if (a->minimum != b->minimum)
        return 1;
    return a->is_minimum >= 0 && b->is_minimum >= 0 && a->is_minimum != b->is_minimum;
}

/* The latest record before `upto` with the same start and physics and the other method. */
static int64_t find_other_method(const pk_catalog *c, const rec_row *r, const char *start)
{
    const int64_t *head = map_find(c, &c->starts, start);
    int64_t best = -1;
    for (int64_t i = head ? *head : -1; i >= 0; i = c->rec_next_start[i])
        if (strcmp(c->rec[i].method, r->method) != 0 && same_physics(&c->rec[i], r))
            best = i > best ? i : best;
    return best;
}

static void mark_disagree(pk_catalog *c, int64_t i)
{
    c->rec_dis[i] = 1;
    if (c->rec[i].minimum >= 0)
        c->min_flags[c->rec[i].minimum] |= PK_MIN_DISAGREE;
}

/* Add committed record i (and its minimum, if new) to the derived structures. Rows must already
 * be in c->rec / c->min and grow_derived done. Returns 0 or -1 (out of memory). */
static int index_record(pk_catalog *c, size_t i)
{
    rec_row *r = &c->rec[i];
    c->rec_next_in_min[i] = -1;
    c->rec_other[i] = r->other_method;
    c->rec_dis[i] = 0;
    int64_t *h = map_find(c, &c->starts, text_at(c, r->start_key));
    if (h) { /* chains keep the newest record first */
        c->rec_next_start[i] = *h;
        *h = (int64_t)i;
    } else {
        c->rec_next_start[i] = -1;
        if (map_insert(c, &c->starts, r->start_key, (int64_t)i))
            return -1;
    }
    if (r->minimum >= 0) {
        int64_t j = r->minimum;
        if (r->new_minimum) {
            c->min_first_rec[j] = (int64_t)i;
            c->min_last_rec[j] = (int64_t)i;
            c->min_count[j] = 1;
            c->min_flags[j] = 0;
            c->min_seen[j] = 0;
            int64_t *hk = map_find(c, &c->finals, text_at(c, r->final_key));
            if (hk) {
                c->min_next_key[j] = *hk;
                *hk = j;
            } else {
                c->min_next_key[j] = -1;
                if (map_insert(c, &c->finals, r->final_key, j))
                    return -1;
            }
        } else {
            c->rec_next_in_min[c->min_last_rec[j]] = (int64_t)i;
            c->min_last_rec[j] = (int64_t)i;
            c->min_count[j]++;
        }
        if (r->is_minimum >= 0)
            c->min_seen[j] |= r->is_minimum ? 1 : 2;
        if (c->min_seen[j] == 3)
            c->min_flags[j] |= PK_MIN_HESSIAN_MIXED;
    } else {
        c->n_failures++;
    }
    if (r->other_method >= 0) {
        if (c->rec_other[r->other_method] < 0)
            c->rec_other[r->other_method] = (int64_t)i;
        if (r->disagrees) {
            mark_disagree(c, (int64_t)i);
            mark_disagree(c, r->other_method);
        }
    }
    return 0;
}

/* -- HDF5 types -- */

static hid_t member_type(const field *f, int file)
{
    switch (f->kind) {
    case F_I64:
        return H5Tcopy(file ? H5T_STD_I64LE : H5T_NATIVE_INT64);
    case F_I32:
        return H5Tcopy(file ? H5T_STD_I32LE : H5T_NATIVE_INT32);
    case F_U64:
        return H5Tcopy(file ? H5T_STD_U64LE : H5T_NATIVE_UINT64);
    case F_F64:
        return H5Tcopy(file ? H5T_IEEE_F64LE : H5T_NATIVE_DOUBLE);
    case F_STR: {
        hid_t t = H5Tcopy(H5T_C_S1);
        if (t >= 0 && (H5Tset_size(t, f->n) < 0 || H5Tset_strpad(t, H5T_STR_NULLTERM) < 0)) {
            H5Tclose(t);
            return -1;
        }
        return t;
    }
    case F_I64ARR: {
        hsize_t d[1] = {f->n};
        return H5Tarray_create2(file ? H5T_STD_I64LE : H5T_NATIVE_INT64, 1, d);
    }
    }
    return -1;
}

/* A compound type for the fields: in memory at the struct's offsets, in the file packed. */
static hid_t make_type(const field *fs, size_t n, size_t struct_size, int file)
{
    size_t size = struct_size;
    if (file) {
        size = 0;
        for (size_t i = 0; i < n; i++) {
            hid_t t = member_type(&fs[i], 1);
            if (t < 0)
                return -1;
            size += H5Tget_size(t);
            H5Tclose(t);
        }
    }
    hid_t ct = H5Tcreate(H5T_COMPOUND, size);
    if (ct < 0)
        return -1;
    size_t off = 0;
    for (size_t i = 0; i < n; i++) {
        hid_t t = member_type(&fs[i], file);
        if (t < 0 || H5Tinsert(ct, fs[i].name, file ? off : fs[i].off, t) < 0) {
            if (t >= 0)
                H5Tclose(t);
            H5Tclose(ct);
            return -1;
        }
        off += H5Tget_size(t);
        H5Tclose(t);
    }
    return ct;
}

static int make_types(pk_catalog *c)
{
    c->t_rec_mem = make_type(rec_fields, N_FIELDS(rec_fields), sizeof(rec_row), 0);
    c->t_rec_file = make_type(rec_fields, N_FIELDS(rec_fields), sizeof(rec_row), 1);
    c->t_min_mem = make_type(min_fields, N_FIELDS(min_fields), sizeof(min_row), 0);
    c->t_min_file = make_type(min_fields, N_FIELDS(min_fields), sizeof(min_row), 1);
    c->t_imp_mem = make_type(imp_fields, N_FIELDS(imp_fields), sizeof(pk_catalog_impurity), 0);
    c->t_imp_file = make_type(imp_fields, N_FIELDS(imp_fields), sizeof(pk_catalog_impurity), 1);
    return c->t_rec_mem >= 0 && c->t_rec_file >= 0 && c->t_min_mem >= 0 && c->t_min_file >= 0 &&
                   c->t_imp_mem >= 0 && c->t_imp_file >= 0
               ? 0
               : -1;
}

/* -- handle life -- */

static pk_catalog *catalog_new(const char *path)
{
    pk_catalog *c = calloc(1, sizeof *c);
    if (!c)
        return NULL;
    c->lock_fd = -1;
    h5set_init(&c->h);
    c->t_rec_mem = c->t_rec_file = c->t_min_mem = c->t_min_file = c->t_imp_mem = c->t_imp_file = -1;
    size_t len = strlen(path);
    c->path = malloc(len + 1);
    c->lock_path = malloc(len + 8);
    c->tmp_path = malloc(len + 16);
    if (!c->path || !c->lock_path || !c->tmp_path) {
        pk_catalog_destroy(c);
        return NULL;
    }
    memcpy(c->path, path, len + 1);
    snprintf(c->lock_path, len + 8, "%s.lock", path);
    snprintf(c->tmp_path, len + 16, "%s.tmp-pucker", path);
    if (pthread_mutex_init(&c->mutex, NULL) != 0) {
        pk_catalog_destroy(c);
        return NULL;
    }
    c->has_mutex = 1;
    c->params = pk_catalog_params_default();
    c->opts = pk_catalog_opts_default();
    snprintf(c->writer_version, sizeof c->writer_version, "%s", PUCKER_VERSION);
    if (make_types(c) != 0) {
        pk_catalog_destroy(c);
        return NULL;
    }
    return c;
}

static void lock_release(pk_catalog *c)
{
    if (c->lock_fd >= 0) {
        /* unlinked while still held, so a waiting writer notices (inode check) and retries */
        unlink(c->lock_path);
        close(c->lock_fd);
        c->lock_fd = -1;
    }
}

void pk_catalog_destroy(pk_catalog *c)
{
    if (!c)
        return;
    pk_h5_quiet();
    h5set_close(&c->h);
    hid_t ts[] = {c->t_rec_mem,  c->t_rec_file, c->t_min_mem,
                  c->t_min_file, c->t_imp_mem,  c->t_imp_file};
    for (size_t i = 0; i < sizeof ts / sizeof ts[0]; i++)
        if (ts[i] >= 0)
            H5Tclose(ts[i]);
    lock_release(c);
    if (c->has_mutex)
        pthread_mutex_destroy(&c->mutex);
    free(c->rec);
    free(c->min);
    free(c->imp);
    free(c->text);
    free(c->rec_next_start);
    free(c->rec_next_in_min);
    free(c->rec_other);
    free(c->rec_dis);
    free(c->min_first_rec);
    free(c->min_last_rec);
    free(c->min_next_key);
    free(c->min_count);
    free(c->min_flags);
    free(c->min_seen);
    free(c->starts.s);
    free(c->finals.s);
    free(c->path);
    free(c->lock_path);
    free(c->tmp_path);
    free(c);
}

/* -- locking -- */

static int lock_acquire(pk_catalog *c, pk_err *err)
{
    for (int attempt = 0; attempt < 100; attempt++) {
        int fd = open(c->lock_path, O_RDWR | O_CREAT | O_CLOEXEC, 0644);
        if (fd < 0)
            return pk_err_set(err, PK_EIO, "cannot create the lock file '%s': %s", c->lock_path,
                              strerror(errno));
        if (flock(fd, LOCK_EX | LOCK_NB) != 0) {
            int e = errno;
            char buf[32];
            ssize_t n = pread(fd, buf, sizeof buf - 1, 0);
            buf[n > 0 ? n : 0] = '\0';
            close(fd);
            if (e != EWOULDBLOCK)
                return pk_err_set(err, PK_EIO, "cannot lock '%s': %s", c->lock_path, strerror(e));
            long pid = strtol(buf, NULL, 10);
            if (pid > 0)
                return pk_err_set(err, PK_EIO,
                                  "catalog '%s' is being written by another process (pid %ld, "
                                  "lock file '%s'); refusing a second writer",
                                  c->path, pid, c->lock_path);
            return pk_err_set(err, PK_EIO,
                              "catalog '%s' is being written by another process (lock file "
                              "'%s'); refusing a second writer",
                              c->path, c->lock_path);
        }
        struct stat a, b;
        if (fstat(fd, &a) != 0 || stat(c->lock_path, &b) != 0 || a.st_ino != b.st_ino ||
            a.st_dev != b.st_dev) {
            close(fd); /* its holder removed it as we waited: take the new one */
            continue;
        }
        char pid[32];
        int n = snprintf(pid, sizeof pid, "%ld\n", (long)getpid());
        /* the pid is only for other writers' messages: failing to write it is not an error */
        ssize_t w = ftruncate(fd, 0) == 0 ? pwrite(fd, pid, (size_t)n, 0) : -1;
        (void)w;
        c->lock_fd = fd;
        return PK_OK;
    }
    return pk_err_set(err, PK_EIO, "cannot lock '%s': the lock file keeps being replaced",
                      c->lock_path);
}

/* -- low-level writes -- */

/* HDF5 API calls clear the error stack on entry, so the cause of a failure is copied out at once,
 * into `why` (WHY_LEN bytes, may be NULL; the first failure is kept). */
#define WHY_LEN 160

static void why_h5(char *why)
{
    if (why && !why[0])
        pk_h5_error_detail(why, WHY_LEN);
    else
        H5Eclear2(H5E_DEFAULT);
}

static void why_errno(char *why, int e)
{
    if (why && !why[0])
        snprintf(why, WHY_LEN, "%s", strerror(e));
}

static hid_t file_access_plist(void)
{
    hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
    if (fapl < 0)
        return -1;
    /* pucker's own lock file decides who writes; HDF5's lock on the .h5 would also stop readers
     * (pucker catalog list, h5py) while a run is writing, which the layout makes safe */
    H5Pset_file_locking(fapl, 0, 1);
    /* raw writes go straight to the file, in the order made (no sieve buffer) */
    H5Pset_sieve_buf_size(fapl, 0);
    /* 8-byte alignment: the /committed counts are one aligned 8-byte write, never split */
    H5Pset_alignment(fapl, 1, 8);
    H5Pset_fclose_degree(fapl, H5F_CLOSE_STRONG);
    return fapl;
}

/* Transfer properties for row reads and writes. HDF5 allocates (and zeroes) its type-conversion
 * buffers at their full default size of 1 MiB on every H5Dwrite/H5Dread that converts, which made
 * a one-row append cost ~10 ms (measured); 64 KiB holds many rows of every table. */
static hid_t xfer_plist(void)
{
    hid_t dx = H5Pcreate(H5P_DATASET_XFER);
    if (dx >= 0 && H5Pset_buffer(dx, (size_t)1 << 16, NULL, NULL) < 0) {
        H5Pclose(dx);
        return -1;
    }
    return dx;
}

/* Read or write rows [off, off + n) of the 1-D table d with memory type mtype. */
static int rows_io(hid_t d, hid_t mtype, size_t off, size_t n, void *buf, int writing, char *why)
{
    if (n == 0)
        return 0;
    hsize_t o[1] = {off}, cnt[1] = {n};
    hid_t fs = H5Dget_space(d);
    if (fs < 0) {
        why_h5(why);
        return -1;
    }
    hid_t ms = H5Screate_simple(1, cnt, NULL), dx = xfer_plist();
    int rc = -1;
    if (ms >= 0 && dx >= 0 && H5Sselect_hyperslab(fs, H5S_SELECT_SET, o, NULL, cnt, NULL) >= 0 &&
        (writing ? H5Dwrite(d, mtype, ms, fs, dx, buf) : H5Dread(d, mtype, ms, fs, dx, buf)) >= 0)
        rc = 0;
    else
        why_h5(why);
    if (dx >= 0)
        H5Pclose(dx);
    if (ms >= 0)
        H5Sclose(ms);
    H5Sclose(fs);
    return rc;
}

static int write_rows(hid_t d, hid_t mtype, size_t off, size_t n, const void *buf, char *why)
{
    return rows_io(d, mtype, off, n, (void *)buf, 1, why); /* H5Dwrite does not modify buf */
}

static int read_rows(hid_t d, hid_t mtype, size_t off, size_t n, void *buf, char *why)
{
    return rows_io(d, mtype, off, n, buf, 0, why);
}

/* Push everything written so far to the kernel, and with sync to the disk. */
static int flush_file(hid_t f, int sync, char *why)
{
    if (H5Fflush(f, H5F_SCOPE_LOCAL) < 0) {
        why_h5(why);
        return -1;
    }
    if (!sync)
        return 0;
    int *fd = NULL;
    if (H5Fget_vfd_handle(f, H5P_DEFAULT, (void **)&fd) < 0 || !fd) {
        why_h5(why);
        return -1;
    }
    if (fdatasync(*fd) != 0) {
        why_errno(why, errno);
        return -1;
    }
    return 0;
}

static void sync_dir_of(const char *path)
{
    const char *slash = strrchr(path, '/');
    char dir[4096];
    if (!slash)
        snprintf(dir, sizeof dir, ".");
    else if (slash == path)
        snprintf(dir, sizeof dir, "/");
    else
        snprintf(dir, sizeof dir, "%.*s", (int)(slash - path), path);
    int fd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd >= 0) {
        fsync(fd); /* makes the rename durable; nothing to do if the system refuses */
        close(fd);
    }
}

/* -- writing a whole file (new catalog, more room, compact close) -- */

typedef struct {
    size_t rec, min, imp, coords, text;
} room;

static hid_t make_dataset(hid_t f, const char *name, hid_t ftype, size_t n, int compact,
                          size_t chunk, char *why)
{
    hsize_t d[1] = {n}, maxd[1] = {compact ? H5S_UNLIMITED : n}, ch[1] = {chunk};
    hid_t sp = H5Screate_simple(1, d, maxd);
    hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    hid_t ds = -1;
    if (sp < 0 || dcpl < 0)
        goto done;
    H5Pset_obj_track_times(dcpl, 0); /* no timestamps: same content, same bytes */
    if (compact) {
        if (H5Pset_chunk(dcpl, 1, ch) < 0)
            goto done;
        if (H5Zfilter_avail(H5Z_FILTER_DEFLATE) > 0)
            H5Pset_deflate(dcpl, 4);
    } else {
        /* room allocated and zero-filled now, so appends never allocate or change metadata */
        if (H5Pset_layout(dcpl, H5D_CONTIGUOUS) < 0 ||
            H5Pset_alloc_time(dcpl, H5D_ALLOC_TIME_EARLY) < 0 ||
            H5Pset_fill_time(dcpl, H5D_FILL_TIME_ALLOC) < 0)
            goto done;
    }
    ds = H5Dcreate2(f, name, ftype, sp, H5P_DEFAULT, dcpl, H5P_DEFAULT);
done:
    if (ds < 0)
        why_h5(why);
    if (sp >= 0)
        H5Sclose(sp);
    if (dcpl >= 0)
        H5Pclose(dcpl);
    return ds;
}

static int write_run_attrs(hid_t f, const pk_catalog *c, char *why)
{
    const pk_catalog_params *p = &c->params;
    int ok = 1, schema = PK_CATALOG_SCHEMA, mixed = c->mixed;
    ok = ok && H5LTset_attribute_string(f, "/", "format", PK_CATALOG_FORMAT) >= 0;
    ok = ok && H5LTset_attribute_int(f, "/", "schema_version", &schema, 1) >= 0;
    ok = ok && H5LTset_attribute_string(f, "/", "pucker_version", PUCKER_VERSION) >= 0;
    hid_t g = H5Gcreate2(f, "/run", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    if (g < 0) {
        why_h5(why);
        return 0;
    }
    H5Gclose(g);
    long long arr[2] = {p->array_n, p->array_m}, me = p->max_evals;
    unsigned long seed = p->seed;
    ok = ok && H5LTset_attribute_string(f, "/run", "run_kind", p->run_kind) >= 0;
    ok = ok && H5LTset_attribute_string(f, "/run", "lattice", pk_lattice_name(p->lattice)) >= 0;
    ok =
        ok && H5LTset_attribute_string(f, "/run", "impurity_kind", pk_imp_kind_name(p->imp_kind)) >= 0;
    ok = ok && H5LTset_attribute_long_long(f, "/run", "array", arr, 2) >= 0;
    ok = ok && H5LTset_attribute_double(f, "/run", "eps", &p->eps, 1) >= 0;
    ok = ok && H5LTset_attribute_double(f, "/run", "k", &p->k, 1) >= 0;
    ok = ok && H5LTset_attribute_double(f, "/run", "kappa_tilde", &p->kappa_tilde, 1) >= 0;
    ok = ok && H5LTset_attribute_double(f, "/run", "gamma", &p->gamma, 1) >= 0;
    ok = ok &&
         H5LTset_attribute_string(f, "/run", "omega0_convention", pk_omega0_name(p->omega0)) >= 0;
    ok = ok && H5LTset_attribute_double(f, "/run", "grad_tol", &p->grad_tol, 1) >= 0;
    ok = ok && H5LTset_attribute_long_long(f, "/run", "max_evals", &me, 1) >= 0;
    ok = ok && H5LTset_attribute_double(f, "/run", "dz", &p->dz, 1) >= 0;
    ok = ok && H5LTset_attribute_ulong(f, "/run", "seed", &seed, 1) >= 0;
    ok = ok && H5LTset_attribute_string(f, "/run", "methods", p->methods) >= 0;
    /* H5LT cannot store an empty string attribute; a single space stands for "" */
    ok = ok &&
         H5LTset_attribute_string(f, "/run", "settings", p->settings[0] ? p->settings : " ") >= 0;
    ok = ok && H5LTset_attribute_double(f, "/run", "dedup_rtol", &p->dedup_rtol, 1) >= 0;
    ok = ok && H5LTset_attribute_double(f, "/run", "dedup_atol", &p->dedup_atol, 1) >= 0;
    ok = ok && H5LTset_attribute_int(f, "/run", "mixed_parameters", &mixed, 1) >= 0;
    if (!ok)
        why_h5(why);
    return ok;
}

/* Copy the stored coordinates of every record from c->h.coords into dst, packed in record order;
 * new_off receives each record's new offset (-1 where none). Returns the doubles written or -1. */
static int64_t copy_coords(pk_catalog *c, hid_t dst, int64_t *new_off, char *why)
{
    size_t used = 0, cap = 0;
    double *buf = NULL;
    for (size_t i = 0; i < c->n_rec; i++) {
        new_off[i] = -1;
        if (c->rec[i].coords_offset < 0)
            continue;
        size_t n = 3 * (size_t)c->rec[i].n_nodes + 3;
        if (grow((void **)&buf, &cap, n, sizeof *buf) ||
            read_rows(c->h.coords, H5T_NATIVE_DOUBLE, (size_t)c->rec[i].coords_offset, n, buf,
                      why) ||
            write_rows(dst, H5T_NATIVE_DOUBLE, used, n, buf, why)) {
            free(buf);
            return -1;
        }
        new_off[i] = (int64_t)used;
        used += n;
    }
    free(buf);
    return (int64_t)used;
}

static size_t coords_used(const pk_catalog *c)
{
    size_t n = 0;
    for (size_t i = 0; i < c->n_rec; i++)
        if (c->rec[i].coords_offset >= 0)
            n += 3 * (size_t)c->rec[i].n_nodes + 3;
    return n;
}

/* Write the committed content into a new file at c->tmp_path with the given room (compact: exact
 * sizes, chunked and compressed), then rename it over c->path and reopen it for writing (or keep
 * nothing open when compact). On failure the old file and c are unchanged. */
static int rewrite(pk_catalog *c, room rm, int compact, pk_err *err)
{
    char detail[WHY_LEN] = "";
    unlink(c->tmp_path);
    int64_t *new_off = malloc((c->n_rec + 1) * sizeof *new_off);
    if (!new_off)
        return pk_err_set(err, PK_ENOMEM, "out of memory rewriting '%s'", c->path);
    hid_t fapl = file_access_plist();
    h5set n;
    h5set_init(&n);
    int stage_ok = 0;
    const char *what = "create";
    n.file = fapl >= 0 ? H5Fcreate(c->tmp_path, H5F_ACC_TRUNC, H5P_DEFAULT, fapl) : -1;
    if (n.file < 0) {
        why_h5(detail);
        goto fail;
    }
    what = "write";
    if (!write_run_attrs(n.file, c, detail))
        goto fail;
    if ((n.rec = make_dataset(n.file, "/records", c->t_rec_file, rm.rec, compact, 64, detail)) <
            0 ||
        (n.min = make_dataset(n.file, "/minima", c->t_min_file, rm.min, compact, 1024, detail)) <
            0 ||
        (n.imp = make_dataset(n.file, "/impurities", c->t_imp_file, rm.imp, compact, 1024,
                              detail)) < 0 ||
        (n.coords = make_dataset(n.file, "/coords", H5T_IEEE_F64LE, rm.coords, compact, 8192,
                                 detail)) < 0 ||
        (n.text = make_dataset(n.file, "/text", H5T_STD_U8LE, rm.text, compact, 16384, detail)) <
            0 ||
        (n.commit = make_dataset(n.file, "/committed", H5T_STD_I32LE, 2, 0, 2, detail)) < 0)
        goto fail;
    haddr_t caddr = H5Dget_offset(n.commit);
    if (caddr == HADDR_UNDEF || caddr % 8 != 0) {
        snprintf(detail, sizeof detail, "/committed is not 8-byte aligned");
        goto fail;
    }
    int64_t used = copy_coords(c, n.coords, new_off, detail);
    if (used < 0)
        goto fail;
    /* records carry the new coordinate offsets: write a patched copy in blocks */
    rec_row block[64];
    for (size_t i = 0; i < c->n_rec; i += 64) {
        size_t nb = c->n_rec - i < 64 ? c->n_rec - i : 64;
        memcpy(block, &c->rec[i], nb * sizeof *block);
        for (size_t q = 0; q < nb; q++)
            block[q].coords_offset = new_off[i + q];
        if (write_rows(n.rec, c->t_rec_mem, i, nb, block, detail))
            goto fail;
    }
    int32_t counts[2] = {(int32_t)c->n_rec, (int32_t)c->n_min};
    if (write_rows(n.min, c->t_min_mem, 0, c->n_min, c->min, detail) ||
        write_rows(n.imp, c->t_imp_mem, 0, c->n_imp, c->imp, detail) ||
        write_rows(n.text, H5T_NATIVE_UCHAR, 0, c->n_text, c->text, detail) ||
        write_rows(n.commit, H5T_NATIVE_INT32, 0, 2, counts, detail))
        goto fail;
    what = "finish";
    if (flush_file(n.file, 0, detail))
        goto fail;
    hid_t nf = n.file;
    n.file = -1;
    h5set_close(&n);
    if (H5Fclose(nf) < 0) { /* writes the superblock: can still fail on a full disk */
        why_h5(detail);
        goto fail;
    }
    if (c->opts.sync) {
        int fd = open(c->tmp_path, O_RDONLY | O_CLOEXEC);
        int bad = fd < 0 || fsync(fd) != 0;
        if (bad)
            why_errno(detail, errno);
        if (fd >= 0)
            close(fd);
        if (bad)
            goto fail;
    }
    stage_ok = 1;
    if (rename(c->tmp_path, c->path) != 0) {
        int e = errno;
        unlink(c->tmp_path);
        free(new_off);
        H5Pclose(fapl);
        return pk_err_set(err, PK_EIO, "cannot rename the rewritten catalog into '%s': %s", c->path,
                          strerror(e));
    }
    if (c->opts.sync)
        sync_dir_of(c->path);
    /* the new file is in place: switch to it */
    for (size_t i = 0; i < c->n_rec; i++)
        c->rec[i].coords_offset = new_off[i];
    c->n_coords = (size_t)used;
    free(new_off);
    h5set_close(&c->h);
    c->f_rec = rm.rec;
    c->f_min = rm.min;
    c->f_imp = rm.imp;
    c->f_coords = rm.coords;
    c->f_text = rm.text;
    if (!compact) {
        h5set h;
        h5set_init(&h);
        h.file = H5Fopen(c->path, H5F_ACC_RDWR, fapl);
        if (h.file >= 0) {
            h.rec = H5Dopen2(h.file, "/records", H5P_DEFAULT);
            h.min = H5Dopen2(h.file, "/minima", H5P_DEFAULT);
            h.imp = H5Dopen2(h.file, "/impurities", H5P_DEFAULT);
            h.coords = H5Dopen2(h.file, "/coords", H5P_DEFAULT);
            h.text = H5Dopen2(h.file, "/text", H5P_DEFAULT);
            h.commit = H5Dopen2(h.file, "/committed", H5P_DEFAULT);
        }
        H5Pclose(fapl);
        if (h.file < 0 || h.rec < 0 || h.min < 0 || h.imp < 0 || h.coords < 0 || h.text < 0 ||
            h.commit < 0) {
            h5set_close(&h);
            c->broken = 1;
            return pk_err_set(err, PK_EIO, "cannot reopen the rewritten catalog '%s': %s", c->path,
                              pk_h5_error_detail(detail, sizeof detail));
        }
        c->h = h;
    } else {
        H5Pclose(fapl);
    }
    return PK_OK;
fail:
    if (!detail[0])
        snprintf(detail, sizeof detail, "unknown HDF5 error");
    h5set_close(&n);
    if (fapl >= 0)
        H5Pclose(fapl);
    if (!stage_ok)
        unlink(c->tmp_path);
    free(new_off);
    return pk_err_set(err, PK_EIO,
                      "cannot %s '%s' (the new copy of catalog '%s'): %s (disk full or file "
                      "size limit?); the catalog is unchanged",
                      what, c->tmp_path, c->path, detail);
}

static size_t room_for(size_t used, size_t want, size_t floor)
{
    size_t r = floor;
    while (r < want || r < 2 * used) {
        if (r > SIZE_MAX / 4)
            return want > used ? want : used;
        r *= 2;
    }
    return r;
}

/* -- reading a file -- */

typedef struct {
    const char *name;
    const field *fs;
    size_t n;
} table_desc;

/* Check that dataset `name` is rank 1 of a compound type carrying every field with the expected
 * class (extra fields are allowed: later minor additions). Returns the open dataset or -1 with
 * err set. */
static hid_t open_compound(hid_t f, const char *path, const char *name, const field *fs, size_t n,
                           hsize_t *len, pk_err *err)
{
    if (!pk_h5_path_exists(f, name)) {
        pk_err_set(err, PK_EFORMAT, "'%s': dataset %s is missing", path, name);
        return -1;
    }
    hid_t d = H5Dopen2(f, name, H5P_DEFAULT);
    if (d < 0) {
        pk_err_set(err, PK_EFORMAT, "'%s': %s is not a dataset", path, name);
        return -1;
    }
    hid_t t = H5Dget_type(d), sp = H5Dget_space(d);
    const char *bad = NULL, *why = NULL;
    if (t < 0 || sp < 0 || H5Sget_simple_extent_ndims(sp) != 1 || H5Tget_class(t) != H5T_COMPOUND) {
        why = "not a one-dimensional table of records";
    } else {
        H5Sget_simple_extent_dims(sp, len, NULL);
        for (size_t i = 0; i < n && !why; i++) {
            int idx = H5Tget_member_index(t, fs[i].name);
            if (idx < 0) {
                bad = fs[i].name;
                why = "missing";
                break;
            }
            H5T_class_t cls = H5Tget_member_class(t, (unsigned)idx);
            H5T_class_t want = fs[i].kind == F_F64      ? H5T_FLOAT
                               : fs[i].kind == F_STR    ? H5T_STRING
                               : fs[i].kind == F_I64ARR ? H5T_ARRAY
                                                        : H5T_INTEGER;
            if (cls != want) {
                bad = fs[i].name;
                why = "of the wrong type";
            } else if (want == H5T_ARRAY) {
                hid_t mt = H5Tget_member_type(t, (unsigned)idx);
                hsize_t ad[4] = {0};
                if (mt < 0 || H5Tget_array_ndims(mt) != 1 || H5Tget_array_dims2(mt, ad) < 0 ||
                    ad[0] != fs[i].n) {
                    bad = fs[i].name;
                    why = "of the wrong shape";
                }
                if (mt >= 0)
                    H5Tclose(mt);
            } else if (want == H5T_STRING) {
                hid_t mt = H5Tget_member_type(t, (unsigned)idx);
                if (mt < 0 || H5Tis_variable_str(mt) != 0) {
                    bad = fs[i].name;
                    why = "not a fixed-length string";
                }
                if (mt >= 0)
                    H5Tclose(mt);
            }
        }
    }
    if (t >= 0)
        H5Tclose(t);
    if (sp >= 0)
        H5Sclose(sp);
    if (why) {
        H5Dclose(d);
        if (bad)
            pk_err_set(err, PK_EFORMAT, "'%s': field '%s' of %s is %s", path, bad, name, why);
        else
            pk_err_set(err, PK_EFORMAT, "'%s': %s is %s", path, name, why);
        return -1;
    }
    return d;
}

static hid_t open_numeric(hid_t f, const char *path, const char *name, H5T_class_t cls,
                          size_t elem_size, hsize_t *len, pk_err *err)
{
    if (!pk_h5_path_exists(f, name)) {
        pk_err_set(err, PK_EFORMAT, "'%s': dataset %s is missing", path, name);
        return -1;
    }
    hid_t d = H5Dopen2(f, name, H5P_DEFAULT);
    if (d < 0) {
        pk_err_set(err, PK_EFORMAT, "'%s': %s is not a dataset", path, name);
        return -1;
    }
    hid_t t = H5Dget_type(d), sp = H5Dget_space(d);
    int ok = t >= 0 && sp >= 0 && H5Sget_simple_extent_ndims(sp) == 1 && H5Tget_class(t) == cls &&
             (elem_size == 0 || H5Tget_size(t) == elem_size);
    if (ok)
        H5Sget_simple_extent_dims(sp, len, NULL);
    if (t >= 0)
        H5Tclose(t);
    if (sp >= 0)
        H5Sclose(sp);
    if (!ok) {
        H5Dclose(d);
        pk_err_set(err, PK_EFORMAT, "'%s': %s is not a one-dimensional %s dataset", path, name,
                   cls == H5T_FLOAT ? "float"
                   : elem_size == 1 ? "byte"
                                    : "integer");
        return -1;
    }
    return d;
}

static int read_run_attrs(hid_t f, pk_catalog *c, pk_err *err)
{
    pk_catalog_params *p = &c->params;
    char s[64];
    const char *bad = NULL;
    long long arr[2], me;
    unsigned long long seed;
    int mixed = 0;
    if (!pk_h5_path_exists(f, "/run"))
        return pk_err_set(err, PK_EFORMAT, "'%s': group /run (the run parameters) is missing",
                          c->path);
#define NUM(name, cls, mt, ptr, n)                                                                 \
    if (!bad && pk_h5_read_num_attr(f, "/run", name, cls, mt, ptr, n) < 0)                         \
    bad = name
#define STR(name, buf)                                                                             \
    if (!bad && pk_h5_read_string_attr(f, "/run", name, buf, sizeof buf) < 0)                      \
    bad = name
    STR("run_kind", p->run_kind);
    STR("lattice", s);
    if (!bad && pk_lattice_parse(s, &p->lattice, NULL) != PK_OK)
        bad = "lattice";
    STR("impurity_kind", s);
    if (!bad && (parse_imp_kind(s, &p->imp_kind) != 0))
        bad = "impurity_kind";
    NUM("array", H5T_INTEGER, H5T_NATIVE_LLONG, arr, 2);
    NUM("eps", H5T_FLOAT, H5T_NATIVE_DOUBLE, &p->eps, 1);
    NUM("k", H5T_FLOAT, H5T_NATIVE_DOUBLE, &p->k, 1);
    NUM("kappa_tilde", H5T_FLOAT, H5T_NATIVE_DOUBLE, &p->kappa_tilde, 1);
    NUM("gamma", H5T_FLOAT, H5T_NATIVE_DOUBLE, &p->gamma, 1);
    STR("omega0_convention", s);
    if (!bad && pk_omega0_parse(s, &p->omega0, NULL) != PK_OK)
        bad = "omega0_convention";
    NUM("grad_tol", H5T_FLOAT, H5T_NATIVE_DOUBLE, &p->grad_tol, 1);
    NUM("max_evals", H5T_INTEGER, H5T_NATIVE_LLONG, &me, 1);
    NUM("dz", H5T_FLOAT, H5T_NATIVE_DOUBLE, &p->dz, 1);
    NUM("seed", H5T_INTEGER, H5T_NATIVE_ULLONG, &seed, 1);
    STR("methods", p->methods);
    STR("settings", p->settings);
    NUM("dedup_rtol", H5T_FLOAT, H5T_NATIVE_DOUBLE, &p->dedup_rtol, 1);
    NUM("dedup_atol", H5T_FLOAT, H5T_NATIVE_DOUBLE, &p->dedup_atol, 1);
    NUM("mixed_parameters", H5T_INTEGER, H5T_NATIVE_INT, &mixed, 1);
#undef NUM
#undef STR
    if (bad)
        return pk_err_set(err, PK_EFORMAT, "'%s': run parameter /run/%s is missing or mistyped",
                          c->path, bad);
    if (strcmp(p->settings, " ") == 0)
        p->settings[0] = '\0';
    p->array_n = (long)arr[0];
    p->array_m = (long)arr[1];
    p->max_evals = (long)me;
    p->seed = (unsigned long)seed;
    c->mixed = mixed != 0;
    pk_err e;
    if (pk_catalog_params_check(p, &e) != PK_OK)
        return pk_err_set(err, PK_EFORMAT, "'%s': invalid run parameters: %s", c->path, e.msg);
    return PK_OK;
}

/* Is off a valid start of a NUL-terminated string inside text[0, n)? */
static int text_ok(const char *text, size_t n, int64_t off)
{
    return off >= 0 && (uint64_t)off < n && memchr(text + off, '\0', n - (size_t)off) != NULL;
}

static int pattern_ok(const char *s, size_t n)
{
    if (strlen(s) != n)
        return 0;
    for (size_t i = 0; i < n; i++)
        if (s[i] != '+' && s[i] != '-' && s[i] != '0')
            return 0;
    return 1;
}

static int fixed_ok(const char *s, size_t cap)
{
    return has_nul(s, cap);
}

/* Validate record i of a freshly read file (text of n_text bytes, heaps of the given lengths).
 * Returns NULL or what is wrong. */
static const char *check_record(const pk_catalog *c, size_t i, const char *text, size_t n_text,
                                size_t n_imp_file, size_t n_coords_file)
{
    const rec_row *r = &c->rec[i];
    pk_method m;
    pk_rec_status st;
    pk_stop sp;
    pk_lattice_kind lk;
    pk_imp_kind ik;
    pk_omega0_conv oc;
    if (!fixed_ok(r->method, sizeof r->method) || !fixed_ok(r->status, sizeof r->status) ||
        !fixed_ok(r->stop, sizeof r->stop) || !fixed_ok(r->lattice, sizeof r->lattice) ||
        !fixed_ok(r->imp_kind, sizeof r->imp_kind) || !fixed_ok(r->omega0, sizeof r->omega0) ||
        !fixed_ok(r->pucker_version, sizeof r->pucker_version))
        return "a name field is not terminated";
    if (pk_method_parse(r->method, &m, NULL) != PK_OK)
        return "unknown method";
    if (parse_status(r->status, &st) || parse_stop(r->stop, &sp))
        return "unknown status or stop reason";
    if (pk_lattice_parse(r->lattice, &lk, NULL) != PK_OK || parse_imp_kind(r->imp_kind, &ik) ||
        pk_omega0_parse(r->omega0, &oc, NULL) != PK_OK)
        return "unknown lattice, impurity kind or Omega0 convention";
    if (r->n_impurities < 0 || r->n_impurities > 10000000 || r->n_nodes < 1 ||
        r->n_nodes > 100000000)
        return "implausible numbers of impurities or nodes";
    int64_t offs[5] = {r->start_key, r->initial_pattern, r->final_pattern, r->final_key,
                       r->message};
    for (int q = 0; q < 5; q++)
        if (!text_ok(text, n_text, offs[q]))
            return "a text offset points outside /text";
    size_t ni = (size_t)r->n_impurities;
    if (!pattern_ok(text + r->initial_pattern, ni))
        return "initial pattern of the wrong length or with bad characters";
    int ok = st == PK_REC_OK;
    if (ok && !pattern_ok(text + r->final_pattern, ni))
        return "final pattern of the wrong length or with bad characters";
    if (text[r->start_key] == '\0' || (ok && text[r->final_key] == '\0'))
        return "empty start or final key";
    if (r->impurity_offset < 0 || (uint64_t)r->impurity_offset + ni > n_imp_file)
        return "impurity rows outside /impurities";
    size_t nd = 3 * (size_t)r->n_nodes + 3;
    if (r->coords_offset < -1 ||
        (r->coords_offset >= 0 && (uint64_t)r->coords_offset + nd > n_coords_file))
        return "coordinates outside /coords";
    if (ok != (r->minimum >= 0) || r->minimum >= (int64_t)c->n_min)
        return "minimum index out of range";
    if (r->new_minimum && (!ok || c->min[r->minimum].record != (int64_t)i))
        return "first record of a minimum without its minimum row";
    if (r->other_method < -1 || r->other_method >= (int64_t)i)
        return "other-method record out of range";
    if (r->is_minimum < -1 || r->is_minimum > 1)
        return "Hessian verdict out of range";
    return NULL;
}

/* Read the committed content of c->path (already opened as c->h.file): tables into memory with
 * strings and impurity rows re-packed, datasets left open. */
static int load_tables(pk_catalog *c, pk_err *err)
{
    hid_t f = c->h.file;
    hsize_t nrec_f = 0, nmin_f = 0, nimp_f = 0, ncoords_f = 0, ntext_f = 0, ncommit = 0;
    c->h.rec =
        open_compound(f, c->path, "/records", rec_fields, N_FIELDS(rec_fields), &nrec_f, err);
    if (c->h.rec < 0)
        return err ? err->code : PK_EFORMAT;
    c->h.min = open_compound(f, c->path, "/minima", min_fields, N_FIELDS(min_fields), &nmin_f, err);
    if (c->h.min < 0)
        return err ? err->code : PK_EFORMAT;
    c->h.imp =
        open_compound(f, c->path, "/impurities", imp_fields, N_FIELDS(imp_fields), &nimp_f, err);
    if (c->h.imp < 0)
        return err ? err->code : PK_EFORMAT;
    c->h.coords = open_numeric(f, c->path, "/coords", H5T_FLOAT, 0, &ncoords_f, err);
    if (c->h.coords < 0)
        return err ? err->code : PK_EFORMAT;
    c->h.text = open_numeric(f, c->path, "/text", H5T_INTEGER, 1, &ntext_f, err);
    if (c->h.text < 0)
        return err ? err->code : PK_EFORMAT;
    c->h.commit = open_numeric(f, c->path, "/committed", H5T_INTEGER, 0, &ncommit, err);
    if (c->h.commit < 0)
        return err ? err->code : PK_EFORMAT;
    if (ncommit != 2)
        return pk_err_set(err, PK_EFORMAT, "'%s': /committed must hold 2 counts (has %llu)",
                          c->path, (unsigned long long)ncommit);
    int32_t counts[2];
    if (read_rows(c->h.commit, H5T_NATIVE_INT32, 0, 2, counts, NULL))
        return pk_err_set(err, PK_EFORMAT, "'%s': cannot read /committed", c->path);
    if (counts[0] < 0 || counts[1] < 0 || (hsize_t)counts[0] > nrec_f ||
        (hsize_t)counts[1] > nmin_f || counts[1] > counts[0])
        return pk_err_set(err, PK_EFORMAT,
                          "'%s': /committed counts (%d records, %d minima) do not fit the tables "
                          "(%llu, %llu rows)",
                          c->path, counts[0], counts[1], (unsigned long long)nrec_f,
                          (unsigned long long)nmin_f);
    if (ntext_f > (hsize_t)MAX_HEAP || nimp_f > (hsize_t)MAX_HEAP)
        return pk_err_set(err, PK_EFORMAT, "'%s': /text or /impurities implausibly large", c->path);
    size_t nr = (size_t)counts[0], nm = (size_t)counts[1];
    if (grow_derived(c, nr + 1, nm + 1))
        return pk_err_set(err, PK_ENOMEM, "out of memory reading '%s'", c->path);
    char *text = malloc(ntext_f + 1);
    if (!text)
        return pk_err_set(err, PK_ENOMEM, "out of memory reading '%s'", c->path);
    char d[WHY_LEN] = "";
    if (read_rows(c->h.rec, c->t_rec_mem, 0, nr, c->rec, d) ||
        read_rows(c->h.min, c->t_min_mem, 0, nm, c->min, d) ||
        read_rows(c->h.text, H5T_NATIVE_UCHAR, 0, (size_t)ntext_f, text, d)) {
        free(text);
        return pk_err_set(err, PK_EFORMAT, "'%s': cannot read the tables: %s", c->path, d);
    }
    c->n_min = nm;
    c->n_rec = nr;
    for (size_t j = 0; j < nm; j++)
        if (c->min[j].record < 0 || c->min[j].record >= (int64_t)nr) {
            free(text);
            return pk_err_set(err, PK_EFORMAT, "'%s': minimum %zu points to record %lld of %zu",
                              c->path, j, (long long)c->min[j].record, nr);
        }
    for (size_t i = 0; i < nr; i++) {
        const char *why =
            check_record(c, i, text, (size_t)ntext_f, (size_t)nimp_f, (size_t)ncoords_f);
        if (why) {
            free(text);
            return pk_err_set(err, PK_EFORMAT, "'%s': record %zu is inconsistent: %s", c->path, i,
                              why);
        }
    }
    for (size_t j = 0; j < nm; j++)
        if (c->rec[c->min[j].record].minimum != (int64_t)j ||
            !c->rec[c->min[j].record].new_minimum) {
            free(text);
            return pk_err_set(err, PK_EFORMAT, "'%s': minimum %zu and its record disagree", c->path,
                              j);
        }
    /* re-pack strings and impurity rows in record order (drops anything unreferenced) */
    size_t len = 0;
    size_t total_imp = 0;
    for (size_t i = 0; i < nr; i++)
        total_imp += (size_t)c->rec[i].n_impurities;
    if (grow((void **)&c->imp, &c->cap_imp, total_imp + 1, sizeof *c->imp)) {
        free(text);
        return pk_err_set(err, PK_ENOMEM, "out of memory reading '%s'", c->path);
    }
    size_t n_imp = 0;
    for (size_t i = 0; i < nr; i++) {
        rec_row *r = &c->rec[i];
        int64_t *offs[5] = {&r->start_key, &r->initial_pattern, &r->final_pattern, &r->final_key,
                            &r->message};
        for (int q = 0; q < 5; q++) {
            int64_t o = text_put(c, &len, text + *offs[q]);
            if (o < 0) {
                free(text);
                return pk_err_set(err, PK_ENOMEM, "out of memory reading '%s'", c->path);
            }
            *offs[q] = o;
        }
        size_t ni = (size_t)r->n_impurities;
        if (read_rows(c->h.imp, c->t_imp_mem, (size_t)r->impurity_offset, ni, c->imp + n_imp,
                      NULL)) {
            free(text);
            return pk_err_set(err, PK_EFORMAT, "'%s': cannot read /impurities", c->path);
        }
        r->impurity_offset = (int64_t)n_imp;
        n_imp += ni;
    }
    free(text);
    c->n_text = len;
    c->n_imp = n_imp;
    c->n_coords = coords_used(c);
    for (size_t i = 0; i < nr; i++)
        if (index_record(c, i))
            return pk_err_set(err, PK_ENOMEM, "out of memory reading '%s'", c->path);
    return PK_OK;
}

static int open_existing_direct(pk_catalog *c, pk_err *err);

/* HDF5 1.10.8 can crash (out-of-bounds reads found by fuzzing, docs/robustness.md) on files whose
 * internal HDF5 structures are damaged, before pucker sees any data. The file is therefore read
 * once in a child process first: if HDF5 dies there, the parent refuses the file instead of
 * crashing. A child that cannot be forked just means the file is read directly. */
static int open_existing(pk_catalog *c, pk_err *err)
{
    fflush(NULL);
    pid_t pid = fork();
    if (pid == 0) {
        /* the probe must not keep a writer's lock alive, nor outlive its parent */
        if (c->lock_fd >= 0)
            close(c->lock_fd);
        prctl(PR_SET_PDEATHSIG, SIGKILL);
        pk_catalog *probe = catalog_new(c->path);
        pk_err e;
        if (probe)
            open_existing_direct(probe, &e); /* a refusal is fine: only a crash matters */
        _exit(0);                           /* no clean-up: the parent owns every resource */
    }
    if (pid > 0) {
        int st = 0;
        while (waitpid(pid, &st, 0) < 0 && errno == EINTR) {
        }
        if (!WIFEXITED(st) || WEXITSTATUS(st) != 0)
            return pk_err_set(err, PK_EFORMAT,
                              "'%s': HDF5 failed reading it (its internal HDF5 structures are "
                              "damaged)",
                              c->path);
    }
    return open_existing_direct(c, err);
}

static int open_existing_direct(pk_catalog *c, pk_err *err)
{
    struct stat st;
    if (stat(c->path, &st) != 0 || access(c->path, R_OK) != 0)
        return pk_err_set(err, PK_EIO, "cannot read catalog '%s': %s", c->path, strerror(errno));
    if (S_ISDIR(st.st_mode))
        return pk_err_set(err, PK_EIO, "catalog '%s' is a directory", c->path);
    if (st.st_size == 0)
        return pk_err_set(err, PK_EFORMAT, "catalog '%s' is an empty file", c->path);
    char detail[160];
    if (H5Fis_hdf5(c->path) <= 0) {
        H5Eclear2(H5E_DEFAULT);
        return pk_err_set(err, PK_EFORMAT, "'%s' is not an HDF5 file (nor a pucker catalog)",
                          c->path);
    }
    hid_t fapl = file_access_plist();
    c->h.file = fapl >= 0 ? H5Fopen(c->path, H5F_ACC_RDONLY, fapl) : -1;
    if (fapl >= 0)
        H5Pclose(fapl);
    if (c->h.file < 0)
        return pk_err_set(err, PK_EFORMAT, "'%s': HDF5 cannot open it (truncated or damaged?): %s",
                          c->path, pk_h5_error_detail(detail, sizeof detail));
    char fmt[64];
    if (pk_h5_read_string_attr(c->h.file, "/", "format", fmt, sizeof fmt) != 0)
        return pk_err_set(err, PK_EFORMAT,
                          "'%s' is an HDF5 file but not a pucker catalog (no format = \"%s\")",
                          c->path, PK_CATALOG_FORMAT);
    if (strcmp(fmt, PK_CATALOG_FORMAT) != 0)
        return pk_err_set(err, PK_EFORMAT, "'%s' is a '%s' file, not a pucker catalog", c->path,
                          fmt);
    int schema = 0;
    if (pk_h5_read_num_attr(c->h.file, "/", "schema_version", H5T_INTEGER, H5T_NATIVE_INT, &schema,
                            1) < 0)
        return pk_err_set(err, PK_EFORMAT, "'%s': schema_version is missing or mistyped", c->path);
    if (schema > PK_CATALOG_SCHEMA)
        return pk_err_set(err, PK_EFORMAT,
                          "'%s' has catalog schema %d, newer than the %d this pucker (%s) reads; "
                          "use a newer pucker",
                          c->path, schema, PK_CATALOG_SCHEMA, PUCKER_VERSION);
    if (schema < 1)
        return pk_err_set(err, PK_EFORMAT, "'%s': invalid catalog schema %d", c->path, schema);
    if (pk_h5_read_string_attr(c->h.file, "/", "pucker_version", c->writer_version,
                               sizeof c->writer_version) != 0)
        snprintf(c->writer_version, sizeof c->writer_version, "unknown");
    int rc = read_run_attrs(c->h.file, c, err);
    if (rc != PK_OK)
        return rc;
    return load_tables(c, err);
}

pk_catalog *pk_catalog_open_read(const char *path, pk_err *err)
{
    pk_h5_quiet();
    if (!path || !*path) {
        pk_err_set(err, PK_EINVAL, "no catalog file name given");
        return NULL;
    }
    pk_catalog *c = catalog_new(path);
    if (!c) {
        pk_err_set(err, PK_ENOMEM, "out of memory opening '%s'", path);
        return NULL;
    }
    pk_err e;
    if (open_existing(c, &e) != PK_OK) {
        H5Eclear2(H5E_DEFAULT);
        if (err)
            *err = e;
        pk_catalog_destroy(c);
        return NULL;
    }
    return c;
}

static pk_catalog *open_writer(const char *path, const pk_catalog_params *p, pk_catalog_mode mode,
                               const pk_catalog_opts *opts, int mixed, pk_err *err)
{
    pk_h5_quiet();
    if (!path || !*path) {
        pk_err_set(err, PK_EINVAL, "no catalog file name given");
        return NULL;
    }
    if (pk_catalog_params_check(p, err) != PK_OK)
        return NULL;
    if (mode != PK_CATALOG_CREATE && mode != PK_CATALOG_RESUME && mode != PK_CATALOG_REPLACE) {
        pk_err_set(err, PK_EINVAL, "unknown catalog open mode %d", (int)mode);
        return NULL;
    }
    pk_catalog *c = catalog_new(path);
    if (!c) {
        pk_err_set(err, PK_ENOMEM, "out of memory opening '%s'", path);
        return NULL;
    }
    pk_err e;
    pk_err_clear(&e);
    if (opts)
        c->opts = *opts;
    if (c->opts.initial_capacity < 1)
        c->opts.initial_capacity = 1;
    if (lock_acquire(c, &e) != PK_OK)
        goto fail;
    unlink(c->tmp_path); /* a copy left by a writer killed while rewriting */
    struct stat st;
    int exists = stat(path, &st) == 0;
    if (exists && mode == PK_CATALOG_CREATE) {
        pk_err_set(&e, PK_EINVAL,
                   "catalog '%s' already exists; refusing to overwrite it (resume it, replace it "
                   "explicitly, or choose another file)",
                   path);
        goto fail;
    }
    if (exists && mode == PK_CATALOG_RESUME) {
        if (open_existing(c, &e) != PK_OK) {
            char m[256];
            snprintf(m, sizeof m, "%s", e.msg);
            pk_err_set(&e, e.code, "cannot resume: %s", m);
            goto fail;
        }
        char what[200];
        if (pk_catalog_params_diff(&c->params, p, PK_PARAMS_RESUME, what, sizeof what) > 0) {
            pk_err_set(&e, PK_EINVAL,
                       "catalog '%s' holds a run with other parameters: %s (file vs now); "
                       "refusing to continue it",
                       path, what);
            goto fail;
        }
        if (c->mixed != mixed) {
            pk_err_set(&e, PK_EINVAL,
                       "catalog '%s' holds records of several parameter sets (a forced merge); "
                       "refusing to continue it",
                       path);
            goto fail;
        }
    }
    c->params = *p;
    c->mixed = mixed;
    c->writable = 1;
    snprintf(c->writer_version, sizeof c->writer_version, "%s", PUCKER_VERSION);
    size_t n0 = c->opts.initial_capacity;
    room rm = {room_for(c->n_rec, n0, n0), room_for(c->n_min, n0, n0),
               room_for(c->n_imp, MIN_HEAP, MIN_HEAP), room_for(c->n_coords, MIN_HEAP, MIN_HEAP),
               room_for(c->n_text, MIN_HEAP, MIN_HEAP)};
    if (rewrite(c, rm, 0, &e) != PK_OK)
        goto fail;
    return c;
fail:
    H5Eclear2(H5E_DEFAULT);
    if (err)
        *err = e;
    pk_catalog_destroy(c);
    return NULL;
}

pk_catalog *pk_catalog_open(const char *path, const pk_catalog_params *p, pk_catalog_mode mode,
                            const pk_catalog_opts *opts, pk_err *err)
{
    return open_writer(path, p, mode, opts, 0, err);
}

int pk_catalog_close(pk_catalog *c, pk_err *err)
{
    if (!c)
        return PK_OK;
    pk_h5_quiet();
    int rc = PK_OK;
    if (c->writable && c->broken) {
        rc = pk_err_set(err, PK_EIO,
                        "catalog '%s' was left uncompacted after an earlier failed write; reopen "
                        "it to check it",
                        c->path);
    } else if (c->writable) {
        room rm = {c->n_rec, c->n_min, c->n_imp, c->n_coords, c->n_text};
        pk_err e;
        rc = rewrite(c, rm, 1, &e);
        if (rc != PK_OK)
            pk_err_set(err, rc, "catalog '%s' stays valid but uncompacted: %s", c->path, e.msg);
    }
    pk_catalog_destroy(c);
    return rc;
}

/* -- appending -- */

static int check_text(const char *s, const char *what, int required, pk_err *err)
{
    if (!s || !*s) {
        if (required)
            return pk_err_set(err, PK_EINVAL, "catalog record: %s is missing", what);
        return PK_OK;
    }
    if (strlen(s) > MAX_KEY)
        return pk_err_set(err, PK_EINVAL, "catalog record: %s is longer than %d bytes", what,
                          MAX_KEY);
    return PK_OK;
}

static int check_pattern(const char *s, size_t n, const char *what, pk_err *err)
{
    size_t len = strlen(s);
    if (len != n)
        return pk_err_set(err, PK_EINVAL,
                          "catalog record: %s '%.40s' has %zu signs but the cell holds %zu "
                          "impurities",
                          what, s, len, n);
    for (size_t i = 0; i < n; i++)
        if (s[i] != '+' && s[i] != '-' && s[i] != '0')
            return pk_err_set(err, PK_EINVAL,
                              "catalog record: %s: character %zu is '%c' (want +, - or 0)", what,
                              i + 1, s[i]);
    return PK_OK;
}

/* Write row r (with text strs, impurity rows imps, coordinates x) as the next record and commit
 * it. r->minimum etc. are decided here. Caller holds the mutex and validated everything. */
static int append_row(pk_catalog *c, rec_row *r, const char *const strs[5],
                      const pk_catalog_impurity *imps, const double *x, pk_catalog_added *out,
                      pk_err *err)
{
    char detail[WHY_LEN] = "";
    size_t ni = (size_t)r->n_impurities, nd = 3 * (size_t)r->n_nodes + 3;
    int ok = strcmp(r->status, "ok") == 0;
    if (c->n_rec + 1 > (size_t)MAX_ROWS)
        return pk_err_set(err, PK_EINVAL, "catalog '%s' is full (%ld records)", c->path, MAX_ROWS);
    if (grow_derived(c, c->n_rec + 1, c->n_min + 1) ||
        grow((void **)&c->imp, &c->cap_imp, c->n_imp + ni + 1, sizeof *c->imp))
        return pk_err_set(err, PK_ENOMEM, "out of memory appending to '%s'", c->path);
    /* -- which minimum: same final key and physics, energy per impurity within tolerance -- */
    r->minimum = -1;
    r->new_minimum = 0;
    if (ok) {
        const int64_t *h = map_find(c, &c->finals, strs[3]);
        for (int64_t j = h ? *h : -1; j >= 0 && r->minimum < 0; j = c->min_next_key[j]) {
            const rec_row *first = &c->rec[c->min[j].record];
            if (same_physics(first, r) &&
                within_tol(first->energy_per_impurity, r->energy_per_impurity, &c->params))
                r->minimum = j;
        }
        if (r->minimum < 0) {
            r->minimum = (int64_t)c->n_min;
            r->new_minimum = 1;
        }
    }
    /* -- the same start with the other method: compare verdicts -- */
    r->other_method = find_other_method(c, r, strs[0]);
    r->disagrees = r->other_method >= 0 && verdicts_differ(r, &c->rec[r->other_method]);
    /* -- room in the file -- */
    size_t text_len = c->n_text;
    size_t need_text = 0;
    for (int q = 0; q < 5; q++)
        need_text += strlen(strs[q] ? strs[q] : "") + 1;
    int keep_coords = x && (r->new_minimum || !ok);
    size_t need_coords = keep_coords ? nd : 0;
    if (c->n_rec + 1 > c->f_rec || c->n_min + (size_t)r->new_minimum > c->f_min ||
        c->n_imp + ni > c->f_imp || c->n_coords + need_coords > c->f_coords ||
        c->n_text + need_text > c->f_text) {
        room rm = {
            room_for(c->n_rec, c->n_rec + 1, c->f_rec ? c->f_rec : 1),
            room_for(c->n_min, c->n_min + 1, c->f_min ? c->f_min : 1),
            room_for(c->n_imp, c->n_imp + ni, c->f_imp ? c->f_imp : MIN_HEAP),
            room_for(c->n_coords, c->n_coords + need_coords, c->f_coords ? c->f_coords : MIN_HEAP),
            room_for(c->n_text, c->n_text + need_text, c->f_text ? c->f_text : MIN_HEAP)};
        int rc = rewrite(c, rm, 0, err);
        if (rc != PK_OK)
            return rc;
    }
    /* -- pending rows beyond the committed counts -- */
    int64_t *offs[5] = {&r->start_key, &r->initial_pattern, &r->final_pattern, &r->final_key,
                        &r->message};
    for (int q = 0; q < 5; q++) {
        int64_t o = text_put(c, &text_len, strs[q]);
        if (o < 0)
            return pk_err_set(err, PK_ENOMEM, "out of memory appending to '%s'", c->path);
        *offs[q] = o;
    }
    r->impurity_offset = (int64_t)c->n_imp;
    r->coords_offset = keep_coords ? (int64_t)c->n_coords : -1;
    memcpy(c->imp + c->n_imp, imps, ni * sizeof *imps);
    min_row mrow = {(int64_t)c->n_rec, r->energy_per_impurity, r->is_minimum};
    const char *what = "write";
    if (write_rows(c->h.rec, c->t_rec_mem, c->n_rec, 1, r, detail) ||
        (r->new_minimum && write_rows(c->h.min, c->t_min_mem, c->n_min, 1, &mrow, detail)) ||
        write_rows(c->h.imp, c->t_imp_mem, c->n_imp, ni, imps, detail) ||
        (keep_coords && write_rows(c->h.coords, H5T_NATIVE_DOUBLE, c->n_coords, nd, x, detail)) ||
        write_rows(c->h.text, H5T_NATIVE_UCHAR, c->n_text, text_len - c->n_text,
                   c->text + c->n_text, detail) ||
        flush_file(c->h.file, c->opts.sync, detail))
        goto fail;
    /* -- commit: one aligned 8-byte write -- */
    int32_t counts[2] = {(int32_t)(c->n_rec + 1), (int32_t)(c->n_min + (size_t)r->new_minimum)};
    what = "commit";
    if (write_rows(c->h.commit, H5T_NATIVE_INT32, 0, 2, counts, detail) ||
        flush_file(c->h.file, c->opts.sync, detail)) {
        c->broken = 1; /* the counts on disk may or may not have moved */
        goto fail;
    }
    size_t i = c->n_rec;
    c->rec[i] = *r;
    if (r->new_minimum)
        c->min[c->n_min] = mrow;
    c->n_rec++;
    c->n_min += (size_t)r->new_minimum;
    c->n_imp += ni;
    c->n_text = text_len;
    c->n_coords += need_coords;
    if (index_record(c, i))
        return pk_err_set(err, PK_ENOMEM, "out of memory indexing '%s'", c->path);
    if (out) {
        out->record = i;
        out->minimum = r->minimum;
        out->is_new_minimum = r->new_minimum;
        out->other_method = r->other_method;
        out->disagrees = r->disagrees;
    }
    return PK_OK;
fail:
    if (!detail[0])
        snprintf(detail, sizeof detail, "unknown HDF5 error");
    return pk_err_set(
        err, PK_EIO, "cannot %s record %zu of catalog '%s': %s%s", what, c->n_rec, c->path, detail,
        c->broken ? " (the catalog must be reopened)" : "; the records before it are intact");
}

static int fill_row(pk_catalog *c, const pk_model *m, const pk_catalog_record *rec, rec_row *r,
                    pk_catalog_impurity **imps_out, pk_err *err)
{
    const pk_catalog_params *p = &c->params;
    if (!m || !rec)
        return pk_err_set(err, PK_EINVAL, "catalog append: no model or record given");
    const pk_mesh *mesh = pk_model_mesh(m);
    const pk_impurities *im = pk_model_impurities(m);
    pk_params mp = pk_model_params(m);
    rec_row want;
    memset(&want, 0, sizeof want);
    physics_of_params(p, &want);
    if (pk_mesh_lattice(mesh) != p->lattice || im->kind != p->imp_kind ||
        (im->kind == PK_IMP_ARRAY && (im->n != p->array_n || im->m != p->array_m)) ||
        mp.eps != p->eps || mp.k != p->k || mp.kappa_tilde != p->kappa_tilde)
        return pk_err_set(err, PK_EINVAL,
                          "catalog append: the model (%s, %s (%ld,%ld), eps %g, k %g, "
                          "kappa_tilde %g) is not the catalog's run (%s, %s (%ld,%ld), eps %g, "
                          "k %g, kappa_tilde %g)",
                          pk_lattice_name(pk_mesh_lattice(mesh)), pk_imp_kind_name(im->kind), im->n,
                          im->m, mp.eps, mp.k, mp.kappa_tilde, pk_lattice_name(p->lattice),
                          pk_imp_kind_name(p->imp_kind), p->array_n, p->array_m, p->eps, p->k,
                          p->kappa_tilde);
    size_t ni = pk_model_n_impurities(m), nn = pk_model_n_nodes(m), nd = pk_model_n_dof(m);
    int rc;
    if ((rc = check_text(rec->start_key, "start_key", 1, err)) != PK_OK ||
        (rc = check_text(rec->message, "message", 0, err)) != PK_OK ||
        (rc = check_text(rec->final_key, "final_key", rec->status == PK_REC_OK, err)) != PK_OK)
        return rc;
    if (!rec->initial_pattern)
        return pk_err_set(err, PK_EINVAL, "catalog record: initial_pattern is missing");
    if ((rc = check_pattern(rec->initial_pattern, ni, "initial pattern", err)) != PK_OK)
        return rc;
    if (rec->status == PK_REC_OK || (rec->final_pattern && *rec->final_pattern)) {
        if (!rec->final_pattern)
            return pk_err_set(err, PK_EINVAL, "catalog record: final_pattern is missing");
        if ((rc = check_pattern(rec->final_pattern, ni, "final pattern", err)) != PK_OK)
            return rc;
    }
    if (rec->method != PK_METHOD_FIRE && rec->method != PK_METHOD_LBFGS)
        return pk_err_set(err, PK_EINVAL, "catalog record: unknown method %d", (int)rec->method);
    if (rec->status < PK_REC_OK || rec->status > PK_REC_ERROR)
        return pk_err_set(err, PK_EINVAL, "catalog record: unknown status %d", (int)rec->status);
    if (rec->relax.stop < PK_STOP_CONVERGED || rec->relax.stop >= PK_STOP_N_REASONS)
        return pk_err_set(err, PK_EINVAL, "catalog record: unknown stop reason %d",
                          (int)rec->relax.stop);
    if (rec->is_minimum < PK_HESSIAN_UNCHECKED || rec->is_minimum > 1)
        return pk_err_set(err, PK_EINVAL, "catalog record: is_minimum must be -1, 0 or 1 (got %d)",
                          rec->is_minimum);
    if (rec->status == PK_REC_OK) {
        double e = rec->relax.energy;
        if (!isfinite(e) || !isfinite(rec->relax.parts.stretch) ||
            !isfinite(rec->relax.parts.bend) || !isfinite(rec->relax.max_grad))
            return pk_err_set(err, PK_EINVAL,
                              "catalog record '%s': status ok but the energy or gradient is not "
                              "finite (record it as nonfinite)",
                              rec->start_key);
        if (!rec->x)
            return pk_err_set(err, PK_EINVAL, "catalog record '%s': status ok needs the state x",
                              rec->start_key);
        for (size_t q = 0; q < nd; q++)
            if (!isfinite(rec->x[q]))
                return pk_err_set(err, PK_EINVAL,
                                  "catalog record '%s': status ok but coordinate %zu is not "
                                  "finite",
                                  rec->start_key, q);
    }
    *r = want;
    pk_cell cell = pk_mesh_cell(mesh);
    r->cell[0] = cell.a11;
    r->cell[1] = cell.a12;
    r->cell[2] = cell.a21;
    r->cell[3] = cell.a22;
    snprintf(r->method, sizeof r->method, "%s", pk_method_name(rec->method));
    snprintf(r->status, sizeof r->status, "%s", pk_rec_status_name(rec->status));
    snprintf(r->stop, sizeof r->stop, "%s", pk_stop_name(rec->relax.stop));
    snprintf(r->pucker_version, sizeof r->pucker_version, "%s", PUCKER_VERSION);
    r->n_impurities = (int64_t)ni;
    r->n_nodes = (int64_t)nn;
    r->energy = rec->relax.energy;
    r->e_stretch = rec->relax.parts.stretch;
    r->e_bend = rec->relax.parts.bend;
    r->energy_per_impurity = ni ? rec->relax.energy / (double)ni : rec->relax.energy;
    r->rms_height = rec->obs.rms_height;
    r->area = rec->obs.area;
    r->delta_area = rec->obs.delta_area;
    r->max_grad = rec->relax.max_grad;
    r->seconds = rec->seconds > 0 ? rec->seconds : rec->relax.seconds;
    r->iterations = rec->relax.iterations;
    r->evaluations = rec->relax.evaluations;
    r->is_minimum = rec->is_minimum;
    r->lowest_eigenvalue = rec->is_minimum == PK_HESSIAN_UNCHECKED ? NAN : rec->lowest_eigenvalue;
    r->n_negative = rec->is_minimum == PK_HESSIAN_UNCHECKED ? -1 : rec->n_negative;
    r->seed = rec->seed;
    pk_catalog_impurity *imps = malloc((ni + 1) * sizeof *imps);
    if (!imps)
        return pk_err_set(err, PK_ENOMEM, "out of memory appending to '%s'", c->path);
    for (size_t q = 0; q < ni; q++) {
        imps[q].height = rec->heights ? rec->heights[q] : NAN;
        imps[q].e_stretch = rec->imp_stretch ? rec->imp_stretch[q] : NAN;
        imps[q].e_bend = rec->imp_bend ? rec->imp_bend[q] : NAN;
    }
    *imps_out = imps;
    return PK_OK;
}

int pk_catalog_append(pk_catalog *c, const pk_model *m, const pk_catalog_record *rec,
                      pk_catalog_added *out, pk_err *err)
{
    if (!c)
        return pk_err_set(err, PK_EINVAL, "catalog append: no catalog");
    pk_h5_quiet();
    pthread_mutex_lock(&c->mutex);
    int rc;
    pk_catalog_impurity *imps = NULL;
    if (!c->writable) {
        rc = pk_err_set(err, PK_EINVAL, "catalog '%s' is open read-only", c->path);
    } else if (c->broken) {
        rc = pk_err_set(err, PK_EIO,
                        "catalog '%s': an earlier write failed mid-commit; reopen it to go on",
                        c->path);
    } else {
        rec_row r;
        rc = fill_row(c, m, rec, &r, &imps, err);
        if (rc == PK_OK) {
            const char *strs[5] = {rec->start_key, rec->initial_pattern, rec->final_pattern,
                                   rec->final_key, rec->message};
            rc = append_row(c, &r, strs, imps, rec->x, out, err);
        }
    }
    free(imps);
    H5Eclear2(H5E_DEFAULT);
    pthread_mutex_unlock(&c->mutex);
    return rc;
}

/* Is (start, method) recorded with physics `ph`? Caller holds the mutex. */
static int has_locked(const pk_catalog *c, const char *start, const char *method, const rec_row *ph)
{
    const int64_t *h = map_find(c, &c->starts, start);
    for (int64_t i = h ? *h : -1; i >= 0; i = c->rec_next_start[i])
        if (strcmp(c->rec[i].method, method) == 0 && same_physics(&c->rec[i], ph))
            return 1;
    return 0;
}

int pk_catalog_has(pk_catalog *c, const char *start_key, pk_method method)
{
    if (!c || !start_key)
        return 0;
    pthread_mutex_lock(&c->mutex);
    rec_row ph;
    memset(&ph, 0, sizeof ph);
    physics_of_params(&c->params, &ph);
    int r = has_locked(c, start_key, pk_method_name(method), &ph);
    pthread_mutex_unlock(&c->mutex);
    return r;
}

/* -- reading -- */

const pk_catalog_params *pk_catalog_get_params(const pk_catalog *c)
{
    return &c->params;
}

int pk_catalog_is_mixed(const pk_catalog *c)
{
    return c->mixed;
}

const char *pk_catalog_path(const pk_catalog *c)
{
    return c->path;
}

const char *pk_catalog_writer_version(const pk_catalog *c)
{
    return c->writer_version;
}

size_t pk_catalog_n_records(pk_catalog *c)
{
    pthread_mutex_lock(&c->mutex);
    size_t n = c->n_rec;
    pthread_mutex_unlock(&c->mutex);
    return n;
}

size_t pk_catalog_n_minima(pk_catalog *c)
{
    pthread_mutex_lock(&c->mutex);
    size_t n = c->n_min;
    pthread_mutex_unlock(&c->mutex);
    return n;
}

size_t pk_catalog_n_failures(pk_catalog *c)
{
    pthread_mutex_lock(&c->mutex);
    size_t n = c->n_failures;
    pthread_mutex_unlock(&c->mutex);
    return n;
}

static void entry_of(const pk_catalog *c, size_t i, pk_catalog_entry *e)
{
    const rec_row *r = &c->rec[i];
    memset(e, 0, sizeof *e);
    e->index = i;
    e->start_key = text_at(c, r->start_key);
    e->initial_pattern = text_at(c, r->initial_pattern);
    e->final_pattern = text_at(c, r->final_pattern);
    e->final_key = text_at(c, r->final_key);
    e->message = text_at(c, r->message);
    /* parsed when the file was read or the record made: these cannot fail */
    pk_method_parse(r->method, &e->method, NULL);
    parse_status(r->status, &e->status);
    parse_stop(r->stop, &e->stop);
    pk_lattice_parse(r->lattice, &e->lattice, NULL);
    parse_imp_kind(r->imp_kind, &e->imp_kind);
    pk_omega0_parse(r->omega0, &e->omega0, NULL);
    e->array_n = (long)r->array[0];
    e->array_m = (long)r->array[1];
    e->cell = (pk_cell){(long)r->cell[0], (long)r->cell[1], (long)r->cell[2], (long)r->cell[3]};
    e->eps = r->eps;
    e->k = r->k;
    e->kappa_tilde = r->kappa_tilde;
    e->gamma = r->gamma;
    e->n_impurities = (size_t)r->n_impurities;
    e->n_nodes = (size_t)r->n_nodes;
    e->n_dof = 3 * e->n_nodes + 3;
    e->energy = r->energy;
    e->e_stretch = r->e_stretch;
    e->e_bend = r->e_bend;
    e->energy_per_impurity = r->energy_per_impurity;
    e->rms_height = r->rms_height;
    e->area = r->area;
    e->delta_area = r->delta_area;
    e->max_grad = r->max_grad;
    e->seconds = r->seconds;
    e->iterations = (long)r->iterations;
    e->evaluations = (long)r->evaluations;
    e->is_minimum = r->is_minimum;
    e->lowest_eigenvalue = r->lowest_eigenvalue;
    e->n_negative = (long)r->n_negative;
    e->seed = (unsigned long)r->seed;
    e->pucker_version = r->pucker_version;
    e->impurities = c->imp + r->impurity_offset;
    e->minimum = (long)r->minimum;
    e->is_new_minimum = r->new_minimum != 0;
    e->has_coords = r->coords_offset >= 0;
    e->other_method = (long)c->rec_other[i];
    e->disagrees = c->rec_dis[i];
}

int pk_catalog_get_record(pk_catalog *c, size_t i, pk_catalog_entry *out, pk_err *err)
{
    pthread_mutex_lock(&c->mutex);
    int rc = PK_OK;
    if (i >= c->n_rec)
        rc = pk_err_set(err, PK_EINVAL, "catalog '%s' has %zu records; there is no record %zu",
                        c->path, c->n_rec, i);
    else
        entry_of(c, i, out);
    pthread_mutex_unlock(&c->mutex);
    return rc;
}

int pk_catalog_get_minimum(pk_catalog *c, size_t j, pk_catalog_minimum *out, pk_err *err)
{
    pthread_mutex_lock(&c->mutex);
    int rc = PK_OK;
    if (j >= c->n_min) {
        rc = pk_err_set(err, PK_EINVAL, "catalog '%s' has %zu minima; there is no minimum %zu",
                        c->path, c->n_min, j);
    } else {
        out->index = j;
        out->record = (size_t)c->min[j].record;
        out->n_reached = c->min_count[j];
        out->energy_per_impurity = c->rec[out->record].energy_per_impurity;
        out->is_minimum = c->rec[out->record].is_minimum;
        out->flags = c->min_flags[j];
    }
    pthread_mutex_unlock(&c->mutex);
    return rc;
}

size_t pk_catalog_minimum_records(pk_catalog *c, size_t j, size_t *records, size_t cap)
{
    pthread_mutex_lock(&c->mutex);
    size_t n = 0;
    if (j < c->n_min)
        for (int64_t i = c->min_first_rec[j]; i >= 0; i = c->rec_next_in_min[i]) {
            if (n < cap)
                records[n] = (size_t)i;
            n++;
        }
    pthread_mutex_unlock(&c->mutex);
    return n;
}

int pk_catalog_read_coords(pk_catalog *c, size_t i, double *x, size_t n_dof, pk_err *err)
{
    pk_h5_quiet();
    pthread_mutex_lock(&c->mutex);
    int rc = PK_OK;
    if (i >= c->n_rec) {
        rc = pk_err_set(err, PK_EINVAL, "catalog '%s' has no record %zu", c->path, i);
        goto done;
    }
    const rec_row *r = &c->rec[i];
    size_t nd = 3 * (size_t)r->n_nodes + 3;
    if (n_dof != nd) {
        rc = pk_err_set(err, PK_EINVAL, "record %zu has %zu coordinates, not %zu", i, nd, n_dof);
        goto done;
    }
    const rec_row *src = r;
    if (r->coords_offset < 0 && r->minimum >= 0)
        src = &c->rec[c->min[r->minimum].record];
    if (src->coords_offset < 0 || 3 * (size_t)src->n_nodes + 3 != nd) {
        rc = pk_err_set(err, PK_EINVAL,
                        "catalog '%s': no coordinates stored for record %zu (nor for its "
                        "minimum's first record on the same cell)",
                        c->path, i);
        goto done;
    }
    char d[WHY_LEN] = "no file open";
    if (c->h.coords >= 0)
        d[0] = '\0';
    if (c->h.coords < 0 ||
        read_rows(c->h.coords, H5T_NATIVE_DOUBLE, (size_t)src->coords_offset, nd, x, d))
        rc = pk_err_set(err, PK_EIO, "catalog '%s': cannot read the coordinates of record %zu: %s",
                        c->path, i, d);
done:
    pthread_mutex_unlock(&c->mutex);
    return rc;
}

pk_model *pk_catalog_record_model(pk_catalog *c, size_t i, pk_err *err)
{
    pk_catalog_entry e;
    if (pk_catalog_get_record(c, i, &e, err) != PK_OK)
        return NULL;
    pk_impurities imp = {e.imp_kind, e.array_n, e.array_m, 0, NULL};
    pk_params p = {e.eps, e.k, e.kappa_tilde};
    return pk_model_create(e.lattice, &e.cell, &imp, &p, err);
}

/* -- merging -- */

int pk_catalog_merge(const char *out_path, const char *const *inputs, size_t n, int force,
                     pk_catalog_merge_stats *stats, pk_err *err)
{
    pk_catalog_merge_stats st;
    memset(&st, 0, sizeof st);
    st.n_inputs = n;
    if (n == 0)
        return pk_err_set(err, PK_EINVAL, "merge: no input catalogs given");
    pk_catalog **in = calloc(n, sizeof *in);
    if (!in)
        return pk_err_set(err, PK_ENOMEM, "out of memory merging");
    pk_catalog *out = NULL;
    double *x = NULL;
    size_t cap_x = 0;
    int rc = PK_OK;
    for (size_t k = 0; k < n; k++) {
        for (size_t q = 0; q < k; q++)
            if (strcmp(inputs[q], inputs[k]) == 0) {
                rc = pk_err_set(err, PK_EINVAL, "merge: '%s' is given twice", inputs[k]);
                goto done;
            }
        if (strcmp(inputs[k], out_path) == 0) {
            rc = pk_err_set(err, PK_EINVAL, "merge: the output '%s' is also an input", out_path);
            goto done;
        }
        in[k] = pk_catalog_open_read(inputs[k], err);
        if (!in[k]) {
            rc = err ? err->code : PK_EIO;
            goto done;
        }
        st.mixed |= in[k]->mixed;
        if (k == 0)
            continue;
        char what[200];
        pk_catalog_params *a = &in[0]->params, *b = &in[k]->params;
        if (pk_catalog_params_diff(a, b, PK_PARAMS_MERGE, what, sizeof what) > 0) {
            if (!force) {
                rc = pk_err_set(err, PK_EINVAL,
                                "merge: '%s' and '%s' are runs of different parameter sets: %s; "
                                "refusing to mix them (force to merge anyway)",
                                inputs[0], inputs[k], what);
                goto done;
            }
            rec_row pa, pb;
            memset(&pa, 0, sizeof pa);
            memset(&pb, 0, sizeof pb);
            physics_of_params(a, &pa);
            physics_of_params(b, &pb);
            if (!same_physics(&pa, &pb))
                st.mixed = 1;
        }
    }
    {
        struct stat sb;
        if (stat(out_path, &sb) == 0) {
            rc = pk_err_set(err, PK_EINVAL,
                            "merge: the output '%s' exists; refusing to overwrite "
                            "it",
                            out_path);
            goto done;
        }
    }
    pk_catalog_params p = in[0]->params;
    snprintf(p.run_kind, sizeof p.run_kind, "merge");
    out = open_writer(out_path, &p, PK_CATALOG_CREATE, NULL, st.mixed, err);
    if (!out) {
        rc = err ? err->code : PK_EIO;
        goto done;
    }
    pthread_mutex_lock(&out->mutex);
    for (size_t k = 0; k < n && rc == PK_OK; k++) {
        pk_catalog *s = in[k];
        for (size_t i = 0; i < s->n_rec && rc == PK_OK; i++) {
            st.records_read++;
            rec_row r = s->rec[i];
            const char *strs[5] = {text_at(s, r.start_key), text_at(s, r.initial_pattern),
                                   text_at(s, r.final_pattern), text_at(s, r.final_key),
                                   text_at(s, r.message)};
            if (has_locked(out, strs[0], r.method, &r)) {
                st.records_skipped++;
                continue;
            }
            size_t nd = 3 * (size_t)r.n_nodes + 3;
            const double *xp = NULL;
            const rec_row *src = r.coords_offset >= 0 ? &r
                                 : r.minimum >= 0     ? &s->rec[s->min[r.minimum].record]
                                                      : NULL;
            if (src && src->coords_offset >= 0 && 3 * (size_t)src->n_nodes + 3 == nd) {
                if (grow((void **)&x, &cap_x, nd, sizeof *x)) {
                    rc = pk_err_set(err, PK_ENOMEM, "out of memory merging");
                    break;
                }
                char d[WHY_LEN] = "";
                if (read_rows(s->h.coords, H5T_NATIVE_DOUBLE, (size_t)src->coords_offset, nd, x,
                              d)) {
                    rc = pk_err_set(err, PK_EIO, "merge: cannot read coordinates from '%s': %s",
                                    s->path, d);
                    break;
                }
                xp = x;
            }
            rc = append_row(out, &r, strs, s->imp + r.impurity_offset, xp, NULL, err);
            if (rc == PK_OK)
                st.records_added++;
        }
    }
    st.n_minima = out->n_min;
    pthread_mutex_unlock(&out->mutex);
    if (rc == PK_OK) {
        rc = pk_catalog_close(out, err);
        out = NULL;
    }
done:
    if (out) { /* a failed merge leaves no output behind */
        pk_catalog_destroy(out);
        unlink(out_path);
    }
    for (size_t k = 0; k < n; k++)
        pk_catalog_destroy(in[k]);
    free(in);
    free(x);
    H5Eclear2(H5E_DEFAULT);
    if (stats)
        *stats = st;
    return rc;
}
