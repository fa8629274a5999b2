/* The reader of catalog files (include/pucker/catalog.h): files are untrusted input. Every HDF5
 * object is checked for existence, class, rank, member types and member placement before it is
 * read; every offset, count and index in the tables is checked against what the file holds
 * before it is used (docs/robustness.md). A refusal is PK_EFORMAT (or PK_EIO) naming the file
 * and what is wrong. */
#include "explorer/catalog_internal.h"
#include "pucker/network.h"

#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "pucker/version.h"

/* -- tables -- */

/* Does every member of compound type t lie inside its row (offset + size <= the type's size)?
 * HDF5 1.10 converts rows by the member offsets the file declares without checking them: a
 * damaged offset makes H5Dread read past its own conversion buffer (found by fuzzing,
 * tests/data/hdf5-damaged-table.h5). Writes the offending member's name into bad (cap bytes). */
static int members_inside(hid_t t, char *bad, size_t cap)
{
    size_t size = H5Tget_size(t);
    int n = H5Tget_nmembers(t);
    if (size == 0 || n < 0)
        return 0;
    for (int q = 0; q < n; q++) {
        hid_t mt = H5Tget_member_type(t, (unsigned)q);
        size_t off = H5Tget_member_offset(t, (unsigned)q), ms = mt >= 0 ? H5Tget_size(mt) : 0;
        if (mt >= 0)
            H5Tclose(mt);
        if (ms == 0 || off > size || ms > size - off) {
            char *name = H5Tget_member_name(t, (unsigned)q);
            snprintf(bad, cap, "%s", name ? name : "?");
            if (name)
                H5free_memory(name);
            return 0;
        }
    }
    return 1;
}

/* Open dataset `name` of file f (read from path): the open dataset, or -1 with err set naming
 * what is missing. */
static hid_t open_dataset(hid_t f, const char *path, const char *name, pk_err *err)
{
    if (!pk_h5_path_exists(f, name)) {
        pk_err_set(err, PK_EFORMAT, "'%s': dataset %s is missing", path, name);
        return -1;
    }
    hid_t d = H5Dopen2(f, name, H5P_DEFAULT);
    if (d < 0)
        pk_err_set(err, PK_EFORMAT, "'%s': %s is not a dataset", path, name);
    return d;
}

/* Check that dataset `name` is rank 1 of a compound type carrying every field with the expected
 * class (extra fields are allowed: later minor additions), every member inside the row. Returns
 * the open dataset or -1 with err set. */
static hid_t open_compound(hid_t f, const char *path, const char *name, const field *fs, size_t n,
                           hsize_t *len, pk_err *err)
{
    hid_t d = open_dataset(f, path, name, err);
    if (d < 0)
        return -1;
    hid_t t = H5Dget_type(d), sp = H5Dget_space(d);
    const char *bad = NULL, *why = NULL;
    char outside[64];
    if (t < 0 || sp < 0 || H5Sget_simple_extent_ndims(sp) != 1 || H5Tget_class(t) != H5T_COMPOUND) {
        why = "not a one-dimensional table of records";
    } else if (!members_inside(t, outside, sizeof outside)) {
        bad = outside;
        why = "placed outside its row (damaged type)";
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
    hid_t d = open_dataset(f, path, name, err);
    if (d < 0)
        return -1;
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
    if (!bad && (pk_cat_parse_imp_kind(s, &p->imp_kind) != 0))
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
    long long sh[2] = {0, 0};
    if (H5Aexists_by_name(f, "/run", "shard", H5P_DEFAULT) > 0) { /* shards (schema 2) */
        NUM("shard", H5T_INTEGER, H5T_NATIVE_LLONG, sh, 2);
        STR("campaign", p->campaign);
    }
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
    p->shard_index = (long)sh[0];
    p->shard_count = (long)sh[1];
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
    return pk_cat_has_nul(s, cap);
}

/* Validate record i of a freshly read file (text of n_text bytes, heaps of the given lengths).
 * Returns NULL or what is wrong. */
static const char *check_record(const pk_catalog *c, size_t i, const char *text, size_t n_text,
                                size_t n_imp_file, size_t n_coords_file)
{
    const rec_row *r = &c->ix.rec[i];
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
    if (pk_cat_parse_status(r->status, &st) || pk_cat_parse_stop(r->stop, &sp))
        return "unknown status or stop reason";
    if (pk_lattice_parse(r->lattice, &lk, NULL) != PK_OK ||
        pk_cat_parse_imp_kind(r->imp_kind, &ik) || pk_omega0_parse(r->omega0, &oc, NULL) != PK_OK)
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
    if (ok != (r->minimum >= 0) || r->minimum >= (int64_t)c->ix.n_min)
        return "minimum index out of range";
    if (r->new_minimum && (!ok || c->ix.min[r->minimum].record != (int64_t)i))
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
        open_compound(f, c->path, "/records", pk_cat_rec_fields, pk_cat_n_rec_fields, &nrec_f, err);
    if (c->h.rec < 0)
        return err ? err->code : PK_EFORMAT;
    c->h.min =
        open_compound(f, c->path, "/minima", pk_cat_min_fields, pk_cat_n_min_fields, &nmin_f, err);
    if (c->h.min < 0)
        return err ? err->code : PK_EFORMAT;
    c->h.imp = open_compound(f, c->path, "/impurities", pk_cat_imp_fields, pk_cat_n_imp_fields,
                             &nimp_f, err);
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
    if (pk_cat_read_rows(c->h.commit, H5T_NATIVE_INT32, 0, 2, counts, NULL))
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
    if (pk_cat_index_reserve(&c->ix, nr + 1, nm + 1))
        return pk_err_set(err, PK_ENOMEM, "out of memory reading '%s'", c->path);
    char *text = malloc(ntext_f + 1);
    if (!text)
        return pk_err_set(err, PK_ENOMEM, "out of memory reading '%s'", c->path);
    char d[WHY_LEN] = "";
    if (pk_cat_read_rows(c->h.rec, c->t_rec_mem, 0, nr, c->ix.rec, d) ||
        pk_cat_read_rows(c->h.min, c->t_min_mem, 0, nm, c->ix.min, d) ||
        pk_cat_read_rows(c->h.text, H5T_NATIVE_UCHAR, 0, (size_t)ntext_f, text, d)) {
        free(text);
        return pk_err_set(err, PK_EFORMAT, "'%s': cannot read the tables: %s", c->path, d);
    }
    c->ix.n_min = nm;
    c->ix.n_rec = nr;
    for (size_t j = 0; j < nm; j++)
        if (c->ix.min[j].record < 0 || c->ix.min[j].record >= (int64_t)nr) {
            free(text);
            return pk_err_set(err, PK_EFORMAT, "'%s': minimum %zu points to record %lld of %zu",
                              c->path, j, (long long)c->ix.min[j].record, nr);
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
        if (c->ix.rec[c->ix.min[j].record].minimum != (int64_t)j ||
            !c->ix.rec[c->ix.min[j].record].new_minimum) {
            free(text);
            return pk_err_set(err, PK_EFORMAT, "'%s': minimum %zu and its record disagree", c->path,
                              j);
        }
    /* re-pack strings and impurity rows in record order (drops anything unreferenced) */
    size_t len = 0;
    size_t total_imp = 0;
    for (size_t i = 0; i < nr; i++)
        total_imp += (size_t)c->ix.rec[i].n_impurities;
    if (pk_cat_grow((void **)&c->ix.imp, &c->ix.cap_imp, total_imp + 1, sizeof *c->ix.imp)) {
        free(text);
        return pk_err_set(err, PK_ENOMEM, "out of memory reading '%s'", c->path);
    }
    size_t n_imp = 0;
    int64_t *file_imp_off = malloc((nr + 1) * sizeof *file_imp_off);
    if (!file_imp_off) {
        free(text);
        return pk_err_set(err, PK_ENOMEM, "out of memory reading '%s'", c->path);
    }
    for (size_t i = 0; i < nr; i++)
        file_imp_off[i] = c->ix.rec[i].impurity_offset;
    for (size_t i = 0; i < nr; i++) {
        rec_row *r = &c->ix.rec[i];
        int64_t *offs[5] = {&r->start_key, &r->initial_pattern, &r->final_pattern, &r->final_key,
                            &r->message};
        for (int q = 0; q < 5; q++) {
            int64_t o = pk_cat_text_put(&c->ix, &len, text + *offs[q]);
            if (o < 0) {
                free(text);
                free(file_imp_off);
                return pk_err_set(err, PK_ENOMEM, "out of memory reading '%s'", c->path);
            }
            *offs[q] = o;
        }
        r->impurity_offset = (int64_t)n_imp; /* its rows' new place; read below */
        n_imp += (size_t)r->n_impurities;
    }
    /* impurity rows: one read per run of records whose rows follow each other in the file
     * (normally one for the whole table: 10^5 reads of a few rows each took seconds) */
    for (size_t i = 0; i < nr;) {
        size_t j = i + 1, from = (size_t)c->ix.rec[i].impurity_offset;
        size_t n = (size_t)c->ix.rec[i].n_impurities;
        int64_t src0 = file_imp_off[i];
        while (j < nr && file_imp_off[j] == src0 + (int64_t)n) {
            n += (size_t)c->ix.rec[j].n_impurities;
            j++;
        }
        if (n > 0 &&
            pk_cat_read_rows(c->h.imp, c->t_imp_mem, (size_t)src0, n, c->ix.imp + from, NULL)) {
            free(text);
            free(file_imp_off);
            return pk_err_set(err, PK_EFORMAT, "'%s': cannot read /impurities", c->path);
        }
        i = j;
    }
    free(file_imp_off);
    free(text);
    c->ix.n_text = len;
    c->ix.n_imp = n_imp;
    c->n_coords = pk_cat_coords_used(c);
    for (size_t i = 0; i < nr; i++)
        if (pk_cat_index_add(&c->ix, i))
            return pk_err_set(err, PK_ENOMEM, "out of memory reading '%s'", c->path);
    return PK_OK;
}

static int read_opened(pk_catalog *c, pk_err *err);

int pk_cat_open_existing(pk_catalog *c, pk_err *err)
{
    struct stat st;
    if (stat(c->path, &st) != 0 || access(c->path, R_OK) != 0)
        return pk_err_set(err, PK_EIO, "cannot read catalog '%s': %s", c->path, strerror(errno));
    if (S_ISDIR(st.st_mode))
        return pk_err_set(err, PK_EIO, "catalog '%s' is a directory", c->path);
    if (st.st_size == 0)
        return pk_err_set(err, PK_EFORMAT, "catalog '%s' is an empty file", c->path);
    if (H5Fis_hdf5(c->path) <= 0) {
        H5Eclear2(H5E_DEFAULT);
        return pk_err_set(err, PK_EFORMAT, "'%s' is not an HDF5 file (nor a pucker catalog)",
                          c->path);
    }
    hid_t fapl = pk_cat_file_access_plist();
    c->h.file = fapl >= 0 ? H5Fopen(c->path, H5F_ACC_RDONLY, fapl) : -1;
    if (fapl >= 0)
        H5Pclose(fapl);
    return read_opened(c, err);
}

/* The checks and reads after c->h.file was opened (or failed to open: -1). */
static int read_opened(pk_catalog *c, pk_err *err)
{
    char detail[160];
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
    if (schema > PK_CATALOG_SCHEMA_NETWORK)
        return pk_err_set(err, PK_EFORMAT,
                          "'%s' has catalog schema %d, newer than the %d this pucker (%s) reads; "
                          "use a newer pucker",
                          c->path, schema, PK_CATALOG_SCHEMA_NETWORK, PUCKER_VERSION);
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

/* The end of both opens for reading: HDF5's error stack cleared and its printing restored (q),
 * then c, or NULL with *err = *e and c destroyed when rc is not PK_OK. */
static pk_catalog *open_done(pk_catalog *c, int rc, const pk_err *e, pk_h5_quiet_state q,
                             pk_err *err)
{
    H5Eclear2(H5E_DEFAULT);
    pk_h5_quiet_end(q);
    if (rc != PK_OK) {
        if (err)
            *err = *e;
        pk_catalog_destroy(c);
        return NULL;
    }
    return c;
}

pk_catalog *pk_catalog_open_read(const char *path, pk_err *err)
{
    if (!path || !*path) {
        pk_err_set(err, PK_EINVAL, "no catalog file name given");
        return NULL;
    }
    pk_catalog *c = pk_cat_new(path);
    if (!c) {
        pk_err_set(err, PK_ENOMEM, "out of memory opening '%s'", path);
        return NULL;
    }
    pk_h5_quiet_state q = pk_h5_quiet_begin();
    pk_err e;
    int rc = pk_cat_open_existing(c, &e);
    return open_done(c, rc, &e, q, err);
}

/* -- a file image in memory (the fuzzer's way in: no file on disk) -- */

/* The superblock's signature, at byte 0 or 512, 1024, 2048, ... (after a user block), where
 * H5Fis_hdf5 looks for it in a file on disk. */
static int image_is_hdf5(const unsigned char *buf, size_t size)
{
    static const unsigned char sig[8] = {0x89, 'H', 'D', 'F', '\r', '\n', 0x1a, '\n'};
    for (size_t off = 0; off < size && size - off >= sizeof sig; off = off ? 2 * off : 512)
        if (memcmp(buf + off, sig, sizeof sig) == 0)
            return 1;
    return 0;
}

pk_catalog *pk_cat_open_image(const void *buf, size_t size, const char *name, pk_err *err)
{
    pk_catalog *c = pk_cat_new(name && *name ? name : "(memory)");
    if (!c) {
        pk_err_set(err, PK_ENOMEM, "out of memory opening a catalog image");
        return NULL;
    }
    pk_h5_quiet_state q = pk_h5_quiet_begin();
    pk_err e;
    int rc;
    if (size == 0) {
        rc = pk_err_set(&e, PK_EFORMAT, "catalog '%s' is an empty file", c->path);
    } else if (!buf || !image_is_hdf5(buf, size)) {
        rc = pk_err_set(&e, PK_EFORMAT, "'%s' is not an HDF5 file (nor a pucker catalog)", c->path);
    } else {
        /* the core driver reads the image (HDF5 keeps its own copy) instead of a file. It refuses
         * a name that exists on disk ("file already exists"), so HDF5 gets one that never can (a
         * path through /dev/null) and pucker's messages the caller's name. */
        hid_t fapl = pk_cat_file_access_plist();
        if (fapl >= 0 && (H5Pset_fapl_core(fapl, (size_t)1 << 16, 0) < 0 ||
                          H5Pset_file_image(fapl, (void *)(uintptr_t)buf, size) < 0)) {
            H5Pclose(fapl);
            fapl = -1;
        }
        c->h.file =
            fapl >= 0 ? H5Fopen("/dev/null/pucker-catalog-image", H5F_ACC_RDONLY, fapl) : -1;
        if (fapl >= 0)
            H5Pclose(fapl);
        rc = read_opened(c, &e);
    }
    return open_done(c, rc, &e, q, err);
}
