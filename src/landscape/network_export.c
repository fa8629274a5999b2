/* Export of a catalog's network (kinetics.h pk_kinetics_export): the PATHSAMPLE file set
 * (min.data, ts.data, points.min, points.ts; the layout in docs/catalog.md "Export to
 * PATHSAMPLE") and CSV/JSON tables of the minima and saddles with their rates at T. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pucker/catalog.h"
#include "pucker/kinetics.h"
#include "pucker/model.h"
#include "util/dense_internal.h"

/* Two rows found from the two sides of one saddle are one transition state when they join the
 * same pair and their energies agree to this relative tolerance: both are Newton-refined to max
 * |grad| <= 1e-10 at the same cell, so one saddle's energies agree to ~1e-13 relative, while
 * distinct saddles of a pair differ by far more than 1e-9. */
#define SAME_SADDLE_RTOL 1e-9

typedef struct {
    pk_model *m;
    size_t record;
} min_model;

/* Principal moments of inertia (ascending) of the nodes of state x, unit masses, about their
 * centre of mass; pos receives the 3 n_nodes Cartesian coordinates. */
static int moments(const pk_model *m, const double *x, double *pos, double mom[3], pk_err *err)
{
    size_t nn = pk_model_n_nodes(m);
    double c[3] = {0, 0, 0};
    for (size_t i = 0; i < nn; i++) {
        pk_model_node_cartesian(m, x, i, pos + 3 * i);
        for (int a = 0; a < 3; a++)
            c[a] += pos[3 * i + a] / (double)nn;
    }
    double I[9] = {0};
    for (size_t i = 0; i < nn; i++) {
        double r[3], rr = 0.0;
        for (int a = 0; a < 3; a++) {
            r[a] = pos[3 * i + a] - c[a];
            rr += r[a] * r[a];
        }
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++)
                I[3 * a + b] += (a == b ? rr : 0.0) - r[a] * r[b];
    }
    return pk_dense_eig_sym(3, I, mom, NULL, err);
}

/* One record of D doubles, little-endian IEEE 754 binary64, the state's values first and zeros
 * after them. */
static int put_record(FILE *f, const double *v, size_t n, size_t D)
{
    for (size_t i = 0; i < D; i++) {
        double d = i < n ? v[i] : 0.0;
        uint64_t u;
        memcpy(&u, &d, sizeof u);
        unsigned char b[8];
        for (int k = 0; k < 8; k++)
            b[k] = (unsigned char)(u >> (8 * k));
        if (fwrite(b, 1, 8, f) != 8)
            return -1;
    }
    return 0;
}

static FILE *open_in(const char *dir, const char *name, const char *mode, char *path, size_t cap)
{
    snprintf(path, cap, "%s/%s", dir, name);
    return fopen(path, mode);
}

/* JSON number or null */
static void jnum(FILE *f, const char *key, double v, int comma)
{
    if (isfinite(v))
        fprintf(f, "\"%s\": %.17g%s", key, v, comma ? ", " : "");
    else
        fprintf(f, "\"%s\": null%s", key, comma ? ", " : "");
}

int pk_kinetics_export(const char *catalog_path, double T, const char *dir, pk_export_summary *sum,
                       pk_err *err)
{
    if (!catalog_path || !dir)
        return pk_err_set(err, PK_EINVAL, "catalog path or directory is NULL");
    if (!(T > 0.0) || !isfinite(T))
        return pk_err_set(err, PK_EINVAL, "temperature T must be > 0 and finite (got %g)", T);
    pk_export_summary s;
    memset(&s, 0, sizeof s);
    int rc = PK_OK;
    pk_catalog *c = pk_catalog_open_read(catalog_path, err);
    if (!c)
        return err ? err->code : PK_EFORMAT;
    pk_network *n = pk_network_open_read(catalog_path, err);
    if (!n) {
        pk_catalog_destroy(c);
        return err ? err->code : PK_EFORMAT;
    }
    size_t nm = pk_network_n_minima(n), ns = pk_network_n_saddles(n);
    min_model *mm = calloc(nm ? nm : 1, sizeof *mm);
    long *ts_of_row = malloc((ns ? ns : 1) * sizeof *ts_of_row); /* 1-based line, 0 none */
    pk_escape *esc = calloc(nm ? nm : 1, sizeof *esc);
    char **pattern = calloc(nm ? nm : 1, sizeof *pattern);
    size_t *n_imp = calloc(nm ? nm : 1, sizeof *n_imp);
    double *x = NULL, *pos = NULL;
    FILE *fm = NULL, *ft = NULL, *fpm = NULL, *fpt = NULL, *fcm = NULL, *fcs = NULL, *fj = NULL;
    char path[4200];
    if (!mm || !ts_of_row || !esc || !pattern || !n_imp) {
        rc = pk_err_set(err, PK_ENOMEM, "out of memory exporting %zu minima", nm);
        goto done;
    }
    /* -- the minima: models, patterns, ln prod; the record length D -- */
    size_t max_dof = 0, D = 0;
    for (size_t j = 0; j < nm; j++) {
        pk_catalog_minimum mn;
        pk_catalog_entry r;
        if ((rc = pk_catalog_get_minimum(c, j, &mn, err)) != PK_OK ||
            (rc = pk_catalog_get_record(c, mn.record, &r, err)) != PK_OK)
            goto done;
        pk_minimum_rec mr;
        pk_network_get_minimum(n, j, &mr, NULL);
        if (!mr.done || !isfinite(mr.ln_prod_positive)) {
            rc = pk_err_set(err, PK_EINVAL,
                            "minimum %zu has no ln prod of its eigenvalues (pucker connect has "
                            "not searched from it): PATHSAMPLE needs it for every minimum",
                            j);
            goto done;
        }
        mm[j].record = mn.record;
        mm[j].m = pk_catalog_record_model(c, mn.record, err);
        if (!mm[j].m) {
            rc = err ? err->code : PK_EFORMAT;
            goto done;
        }
        n_imp[j] = r.n_impurities;
        pattern[j] = strdup(r.final_pattern ? r.final_pattern : "");
        if (!pattern[j]) {
            rc = pk_err_set(err, PK_ENOMEM, "out of memory exporting %zu minima", nm);
            goto done;
        }
        size_t nd = pk_model_n_dof(mm[j].m), n3 = 3 * pk_model_n_nodes(mm[j].m);
        max_dof = nd > max_dof ? nd : max_dof;
        D = n3 > D ? n3 : D;
    }
    x = malloc((max_dof ? max_dof : 1) * sizeof *x);
    pos = malloc((D ? D : 1) * sizeof *pos);
    if (!x || !pos) {
        rc = pk_err_set(err, PK_ENOMEM, "out of memory exporting %zu minima", nm);
        goto done;
    }
    if ((rc = pk_kinetics_escape(n, T, esc, err)) != PK_OK)
        goto done;
    /* the files, in this order: the first that cannot be opened is named */
    const struct {
        FILE **f;
        const char *name, *mode;
    } files[] = {{&fm, "min.data", "w"},
                 {&fpm, "points.min", "wb"},
                 {&ft, "ts.data", "w"},
                 {&fpt, "points.ts", "wb"},
                 {&fcm, "network_minima.csv", "w"},
                 {&fcs, "network_saddles.csv", "w"},
                 {&fj, "network.json", "w"}};
    for (size_t k = 0; k < sizeof files / sizeof files[0]; k++)
        if (!(*files[k].f = open_in(dir, files[k].name, files[k].mode, path, sizeof path)))
            break;
    if (!fj) {
        rc = pk_err_set(err, PK_EIO, "cannot write '%s'", path);
        goto done;
    }
    fprintf(fcm, "minimum,pattern,n_impurities,energy,ln_prod_positive,free_energy,"
                 "n_saddles,lowest_barrier,lowest_saddle,escape_rate,escape_time\n");
    fprintf(fj, "{\"catalog\": \"");
    for (const char *p = catalog_path; *p; p++)
        fprintf(fj, *p == '"' || *p == '\\' ? "\\%c" : "%c", *p);
    fprintf(fj,
            "\", \"T\": %.17g, \"units\": \"energy k*a0^2, time sqrt(m/k), T k*a0^2/k_B\",\n"
            "\"minima\": [\n",
            T);
    for (size_t j = 0; j < nm; j++) {
        pk_minimum_rec mr;
        pk_network_get_minimum(n, j, &mr, NULL);
        pk_catalog_entry r;
        double mom[3];
        if ((rc = pk_catalog_get_record(c, mm[j].record, &r, err)) != PK_OK ||
            (rc = pk_catalog_read_coords(c, mm[j].record, x, pk_model_n_dof(mm[j].m), err)) !=
                PK_OK ||
            (rc = moments(mm[j].m, x, pos, mom, err)) != PK_OK)
            goto done;
        fprintf(fm, "%.17g %.17g %d %.17g %.17g %.17g\n", mr.energy, mr.ln_prod_positive, 1, mom[0],
                mom[1], mom[2]);
        if (put_record(fpm, pos, 3 * pk_model_n_nodes(mm[j].m), D) != 0) {
            rc = pk_err_set(err, PK_EIO, "cannot write '%s/points.min'", dir);
            goto done;
        }
        double F = pk_htst_free_energy(mr.energy, mr.ln_prod_positive, T);
        fprintf(fcm, "%zu,%s,%zu,%.17g,%.17g,%.17g,%zu,%.17g,%ld,%.17g,%.17g\n", j, pattern[j],
                n_imp[j], mr.energy, mr.ln_prod_positive, F, esc[j].n_saddles,
                esc[j].lowest_barrier, esc[j].lowest_saddle, esc[j].escape_rate,
                esc[j].escape_time);
        fprintf(fj, "  {\"minimum\": %zu, \"pattern\": \"%s\", \"n_impurities\": %zu, ", j,
                pattern[j], n_imp[j]);
        jnum(fj, "energy", mr.energy, 1);
        jnum(fj, "ln_prod_positive", mr.ln_prod_positive, 1);
        jnum(fj, "free_energy", F, 1);
        fprintf(fj, "\"n_saddles\": %zu, ", esc[j].n_saddles);
        jnum(fj, "lowest_barrier", esc[j].lowest_barrier, 1);
        fprintf(fj, "\"lowest_saddle\": %ld, ", esc[j].lowest_saddle);
        jnum(fj, "escape_rate", esc[j].escape_rate, 1);
        jnum(fj, "escape_time", esc[j].escape_time, 0);
        fprintf(fj, "}%s\n", j + 1 < nm ? "," : "");
        s.n_minima++;
    }
    s.record_doubles = D;
    /* -- the saddles -- */
    fprintf(fcs, "row,ts,minimum_from,move,n_equivalent,min_a,min_b,energy,ln_prod_positive,"
                 "barrier_a,barrier_b,ln_prod_a,ln_prod_b,rate_a_to_b,rate_b_to_a\n");
    fprintf(fj, "],\n\"saddles\": [\n");
    int first = 1;
    for (size_t i = 0; i < ns; i++) {
        pk_saddle_rec r;
        ts_of_row[i] = 0;
        pk_network_get_saddle(n, i, &r, NULL);
        if (r.status != 0 || r.min_a < 0 || r.min_b < 0) {
            s.n_skipped++;
            continue;
        }
        long same = 0;
        for (size_t k = 0; k < i && !same; k++) {
            pk_saddle_rec q;
            if (!ts_of_row[k])
                continue;
            pk_network_get_saddle(n, k, &q, NULL);
            int pair = (q.min_a == r.min_a && q.min_b == r.min_b) ||
                       (q.min_a == r.min_b && q.min_b == r.min_a);
            if (pair && fabs(q.energy - r.energy) <=
                            SAME_SADDLE_RTOL * fmax(1.0, fmax(fabs(q.energy), fabs(r.energy))))
                same = ts_of_row[k];
        }
        /* one rate per single saddle and direction (not times n_equivalent) */
        double kab = pk_htst_rate(r.ln_prod_a, r.ln_prod_positive, r.barrier_a, T);
        double kba = pk_htst_rate(r.ln_prod_b, r.ln_prod_positive, r.barrier_b, T);
        if (same) {
            ts_of_row[i] = same;
            s.n_duplicates++;
        } else {
            const pk_model *m = mm[r.minimum_from].m;
            size_t nd = pk_model_n_dof(m);
            double mom[3];
            if ((size_t)r.n_dof != nd) {
                rc = pk_err_set(err, PK_EFORMAT,
                                "/saddles row %zu has %lld coordinates, its model %zu", i,
                                (long long)r.n_dof, nd);
                goto done;
            }
            if ((rc = pk_network_read_coords(n, i, x, nd, err)) != PK_OK ||
                (rc = moments(m, x, pos, mom, err)) != PK_OK)
                goto done;
            fprintf(ft, "%.17g %.17g %d %lld %lld %.17g %.17g %.17g\n", r.energy,
                    r.ln_prod_positive, 1, (long long)r.min_a + 1, (long long)r.min_b + 1, mom[0],
                    mom[1], mom[2]);
            if (put_record(fpt, pos, 3 * pk_model_n_nodes(m), D) != 0) {
                rc = pk_err_set(err, PK_EIO, "cannot write '%s/points.ts'", dir);
                goto done;
            }
            ts_of_row[i] = (long)++s.n_ts;
        }
        fprintf(fcs,
                "%zu,%ld,%lld,%lld,%lld,%lld,%lld,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,"
                "%.17g\n",
                i, ts_of_row[i], (long long)r.minimum_from, (long long)r.move,
                (long long)r.n_equivalent, (long long)r.min_a, (long long)r.min_b, r.energy,
                r.ln_prod_positive, r.barrier_a, r.barrier_b, r.ln_prod_a, r.ln_prod_b, kab, kba);
        fprintf(fj, "%s  {\"row\": %zu, \"ts\": %ld, \"minimum_from\": %lld, \"move\": %lld, ",
                first ? "" : ",\n", i, ts_of_row[i], (long long)r.minimum_from, (long long)r.move);
        fprintf(fj, "\"n_equivalent\": %lld, \"min_a\": %lld, \"min_b\": %lld, ",
                (long long)r.n_equivalent, (long long)r.min_a, (long long)r.min_b);
        jnum(fj, "energy", r.energy, 1);
        jnum(fj, "ln_prod_positive", r.ln_prod_positive, 1);
        jnum(fj, "barrier_a", r.barrier_a, 1);
        jnum(fj, "barrier_b", r.barrier_b, 1);
        jnum(fj, "rate_a_to_b", kab, 1);
        jnum(fj, "rate_b_to_a", kba, 0);
        fprintf(fj, "}");
        first = 0;
    }
    fprintf(fj, "%s]}\n", first ? "" : "\n");
done:;
    FILE *fs[] = {fm, ft, fpm, fpt, fcm, fcs, fj};
    for (int k = 0; k < 7; k++)
        if (fs[k]) {
            int bad = ferror(fs[k]);
            if ((fclose(fs[k]) != 0 || bad) && rc == PK_OK)
                rc = pk_err_set(err, PK_EIO, "cannot write the export in '%s' (disk full?)", dir);
        }
    for (size_t j = 0; mm && j < nm; j++)
        pk_model_destroy(mm[j].m);
    for (size_t j = 0; pattern && j < nm; j++)
        free(pattern[j]);
    free(pattern);
    free(mm);
    free(ts_of_row);
    free(esc);
    free(n_imp);
    free(x);
    free(pos);
    pk_network_close(n);
    pk_catalog_destroy(c);
    if (rc == PK_OK && sum)
        *sum = s;
    return rc;
}
