/* pucker catalog list|show|export|merge: read the HDF5 catalogs of minima that enumeration runs
 * write (docs/catalog.md) -- a table of the metastable states sorted by energy per impurity, one
 * entry in full, CSV/JSON export -- and merge catalogs of separate runs of one parameter set. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cli.h"
#include "pucker/catalog.h"
#include "pucker/catalog_groups.h"

static const char *cmd = "catalog";

static void catalog_help(void)
{
    printf("usage: pucker catalog <subcommand> [options]   (pucker catalog <subcommand> --help)\n\n"
           "Read and combine catalogs of minima (HDF5, docs/catalog.md).\n\n"
           "subcommands:\n"
           "  list FILE             the minima, sorted by energy per impurity\n"
           "  show FILE ID          one minimum (or --record one record) in full\n"
           "  export FILE           all minima or records as CSV or JSON\n"
           "  merge OUT IN...       combine catalogs of separate runs of one parameter set\n\n"
           "exit status: 0 success; 1 a file could not be written (disk full, locked); 2 bad\n"
           "usage or input (missing, damaged or foreign file, newer schema, unknown id,\n"
           "catalogs of different parameter sets)\n");
}

/* -- common pieces -- */

static pk_catalog *open_input(const char *path)
{
    if (cli_catalog_probe(cmd, path) != CLI_OK)
        return NULL;
    pk_err err;
    pk_catalog *c = pk_catalog_open_read(path, &err);
    if (!c)
        cli_error(cmd, "%s", err.msg);
    return c;
}

static const char *verdict(int is_minimum)
{
    return is_minimum == 1 ? "yes" : is_minimum == 0 ? "no" : "?";
}

static void flags_text(int flags, char *buf)
{
    size_t n = 0;
    if (flags & PK_MIN_DISAGREE)
        buf[n++] = 'D';
    if (flags & PK_MIN_HESSIAN_MIXED)
        buf[n++] = 'H';
    if (!n)
        buf[n++] = '-';
    buf[n] = '\0';
}

/* Records of different physics (a forced merge) are listed in separate groups: energies are only
 * compared within one parameter set (catalog_groups.h). */
typedef pk_catalog_ranked row;

static row *sorted_minima(pk_catalog *c, size_t *n_groups)
{
    return pk_catalog_rank_minima(c, n_groups, NULL);
}

static void print_physics(FILE *f, const pk_catalog_entry *e)
{
    fprintf(f, "%s lattice, ", pk_lattice_name(e->lattice));
    if (e->imp_kind == PK_IMP_ARRAY)
        fprintf(f, "(%ld,%ld) array", e->array_n, e->array_m);
    else
        fprintf(f, "%s impurity", e->imp_kind == PK_IMP_SINGLE ? "single" : "no");
    fprintf(f, ", eps %g, k %g, kappa_tilde %.10g, gamma %.6g (Omega0 %s)", e->eps, e->k,
            e->kappa_tilde, e->gamma, pk_omega0_name(e->omega0));
}

static void print_run(pk_catalog *c)
{
    const pk_catalog_params *p = pk_catalog_get_params(c);
    printf("catalog %s (run kind '%s', written by pucker %s)%s\n", pk_catalog_path(c), p->run_kind,
           pk_catalog_writer_version(c),
           pk_catalog_is_mixed(c) ? ": MIXED parameter sets (a forced merge)" : "");
    printf("  %s lattice, ", pk_lattice_name(p->lattice));
    if (p->imp_kind == PK_IMP_ARRAY)
        printf("(%ld,%ld) array", p->array_n, p->array_m);
    else
        printf("%s impurity", p->imp_kind == PK_IMP_SINGLE ? "single" : "no");
    printf(", eps %g, k %g, kappa_tilde %.10g, gamma %.6g (Omega0 %s)\n", p->eps, p->k,
           p->kappa_tilde, p->gamma, pk_omega0_name(p->omega0));
    printf("  methods %s, tol %g, max evals %ld, dz %g, seed %lu%s%s\n", p->methods, p->grad_tol,
           p->max_evals, p->dz, p->seed, p->settings[0] ? ", " : "", p->settings);
}

static void shorten(const char *s, size_t width, char *out)
{
    size_t n = strlen(s);
    if (n <= width) {
        memcpy(out, s, n + 1);
    } else {
        memcpy(out, s, width - 3);
        memcpy(out + width - 3, "...", 4);
    }
}

/* -- list -- */

static const cli_spec list_help = {
    .before =
        "usage: pucker catalog list FILE [--failures]\n\n"
        "The minima of a catalog as a table sorted by energy per impurity: id (for show),\n"
        "dE/N (energy per impurity relative to the lowest), E/N, count (records that ended\n"
        "in it), min (Hessian verdict: yes, no = saddle, ? = not checked), flags (D: the\n"
        "FIRE and L-BFGS relaxations of one start disagree; H: its records' Hessian verdicts\n"
        "differ; - none), the final pattern and its canonical key.\n\n",
    .topic = "catalog list",
    .min_args = 1,
    .max_args = 1,
    .args_msg = "list needs a catalog file (pucker catalog list FILE)"};

static int do_list(pk_catalog *c, int failures)
{
    size_t n_rec = pk_catalog_n_records(c), n_min = pk_catalog_n_minima(c);
    size_t n_fail = pk_catalog_n_failures(c), n_dis = 0;
    for (size_t i = 0; i < n_rec; i++) {
        pk_catalog_entry e;
        pk_catalog_get_record(c, i, &e, NULL);
        n_dis += e.disagrees && e.other_method >= 0 && (size_t)e.other_method < i;
    }
    print_run(c);
    printf("%zu minima from %zu records (%zu failures, %zu FIRE/L-BFGS disagreements)\n", n_min,
           n_rec, n_fail, n_dis);
    if (failures) {
        printf("%6s  %-6s  %-14s  %-15s  %-10s  %-18s  %s\n", "record", "method", "status", "stop",
               "max|grad|", "start key", "message");
        for (size_t i = 0; i < n_rec; i++) {
            pk_catalog_entry e;
            pk_catalog_get_record(c, i, &e, NULL);
            if (e.status == PK_REC_OK)
                continue;
            char key[32];
            shorten(e.start_key, 18, key);
            printf("%6zu  %-6s  %-14s  %-15s  %-10.3g  %-18s  %s\n", i, pk_method_name(e.method),
                   pk_rec_status_name(e.status), pk_stop_name(e.stop), e.max_grad, key, e.message);
        }
        return CLI_OK;
    }
    size_t ng = 0;
    row *rows = sorted_minima(c, &ng);
    if (!rows) {
        cli_error(cmd, "out of memory");
        return CLI_FAILED;
    }
    for (size_t j = 0; j < n_min; j++) {
        if (j == 0 || rows[j].group != rows[j - 1].group) {
            if (ng > 1) {
                printf("\nparameter set %zu: ", rows[j].group + 1);
                print_physics(stdout, &rows[j].first);
                printf("\n");
            }
            printf("%5s  %-13s  %-21s  %5s  %-3s  %-5s  %-16s  %s\n", "id", "dE/N", "E/N", "count",
                   "min", "flags", "pattern", "key");
        }
        char fl[4], key[44];
        flags_text(rows[j].minimum.flags, fl);
        shorten(rows[j].first.final_key, 40, key);
        printf("%5zu  %-13.6e  %-21.15e  %5zu  %-3s  %-5s  %-16s  %s\n", rows[j].minimum.index,
               rows[j].minimum.energy_per_impurity - rows[j].e_ref,
               rows[j].minimum.energy_per_impurity, rows[j].minimum.n_reached,
               verdict(rows[j].minimum.is_minimum), fl, rows[j].first.final_pattern, key);
    }
    free(rows);
    return CLI_OK;
}

/* -- show -- */

static const cli_spec show_help = {
    .before =
        "usage: pucker catalog show FILE ID [--record] [--coords]\n\n"
        "One minimum in full: its first record (all stored values, the per-impurity heights\n"
        "and energies) and every record that reached it (start, method, initial pattern).\n\n",
    .topic = "catalog show",
    .min_args = 2,
    .max_args = 2,
    .args_msg = "show needs a catalog file and an id (pucker catalog show FILE ID)"};

static void show_record(pk_catalog *c, const pk_catalog_entry *e)
{
    printf("record %zu\n", e->index);
    printf("  start key          %s\n", e->start_key);
    printf("  initial pattern    %s\n", e->initial_pattern);
    printf("  final pattern      %s\n", e->final_pattern);
    printf("  final key          %s\n", e->final_key);
    printf("  method             %s\n", pk_method_name(e->method));
    printf("  status             %s%s%s\n", pk_rec_status_name(e->status),
           e->message[0] ? ": " : "", e->message);
    printf("  stop               %s after %ld iterations, %ld evaluations, %.3f s\n",
           pk_stop_name(e->stop), e->iterations, e->evaluations, e->seconds);
    printf("  model              ");
    print_physics(stdout, e);
    printf("\n  cell               (%ld,%ld;%ld,%ld): %zu nodes, %zu impurities\n", e->cell.a11,
           e->cell.a12, e->cell.a21, e->cell.a22, e->n_nodes, e->n_impurities);
    printf("  energy             %.17g (stretch %.17g, bend %.17g)\n", e->energy, e->e_stretch,
           e->e_bend);
    printf("  energy/impurity    %.17g\n", e->energy_per_impurity);
    printf("  max |grad|         %.3g\n", e->max_grad);
    printf("  rms height         %.12g\n", e->rms_height);
    printf("  area               %.12g (delta %.12g)\n", e->area, e->delta_area);
    if (e->is_minimum == PK_HESSIAN_UNCHECKED)
        printf("  Hessian            not checked\n");
    else
        printf("  Hessian            %s: lowest eigenvalue %.6g, index %ld\n",
               e->is_minimum ? "minimum" : "not a minimum", e->lowest_eigenvalue, e->n_negative);
    if (e->minimum >= 0)
        printf("  minimum            %ld%s\n", e->minimum,
               e->is_new_minimum ? " (its first record)" : "");
    if (e->other_method >= 0) {
        pk_catalog_entry o;
        pk_catalog_get_record(c, (size_t)e->other_method, &o, NULL);
        printf("  other method       record %ld (%s): %s\n", e->other_method,
               pk_method_name(o.method), e->disagrees ? "DISAGREES" : "agrees");
    }
    printf("  seed               %lu\n", e->seed);
    printf("  pucker version     %s\n", e->pucker_version);
    printf("  %-5s  %-20s  %-20s  %s\n", "imp", "height", "e_stretch", "e_bend");
    for (size_t q = 0; q < e->n_impurities; q++)
        printf("  %-5zu  %-+20.12g  %-20.12g  %.12g\n", q, e->impurities[q].height,
               e->impurities[q].e_stretch, e->impurities[q].e_bend);
}

static int show_coords(pk_catalog *c, const pk_catalog_entry *e)
{
    double *x = malloc(e->n_dof * sizeof *x);
    pk_err err;
    if (!x) {
        cli_error(cmd, "out of memory");
        return CLI_FAILED;
    }
    if (pk_catalog_read_coords(c, e->index, x, e->n_dof, &err) != PK_OK) {
        cli_error(cmd, "%s", err.msg);
        free(x);
        return CLI_USAGE;
    }
    printf("coordinates (node: sx sy z)\n");
    for (size_t n = 0; n < e->n_nodes; n++)
        printf("  %zu: %.17g %.17g %.17g\n", n, x[3 * n], x[3 * n + 1], x[3 * n + 2]);
    printf("strain: %.17g %.17g %.17g\n", x[3 * e->n_nodes], x[3 * e->n_nodes + 1],
           x[3 * e->n_nodes + 2]);
    free(x);
    return CLI_OK;
}

static int do_show(pk_catalog *c, long id, int by_record, int coords)
{
    pk_err err;
    pk_catalog_entry e;
    if (by_record) {
        if (pk_catalog_get_record(c, (size_t)id, &e, &err) != PK_OK) {
            cli_error(cmd, "%s", err.msg);
            return CLI_USAGE;
        }
        show_record(c, &e);
        return coords ? show_coords(c, &e) : CLI_OK;
    }
    pk_catalog_minimum m;
    if (pk_catalog_get_minimum(c, (size_t)id, &m, &err) != PK_OK) {
        cli_error(cmd, "%s", err.msg);
        return CLI_USAGE;
    }
    char fl[4];
    flags_text(m.flags, fl);
    printf("minimum %zu of %s: reached %zu times; Hessian %s; flags %s\n", m.index,
           pk_catalog_path(c), m.n_reached, verdict(m.is_minimum), fl);
    pk_catalog_get_record(c, m.record, &e, NULL);
    show_record(c, &e);
    size_t n = pk_catalog_minimum_records(c, m.index, NULL, 0);
    size_t *recs = malloc((n + 1) * sizeof *recs);
    if (!recs) {
        cli_error(cmd, "out of memory");
        return CLI_FAILED;
    }
    pk_catalog_minimum_records(c, m.index, recs, n);
    printf("reached from:\n  %6s  %-6s  %-16s  %-21s  %-3s  %-9s  %s\n", "record", "method",
           "initial", "E/N", "min", "disagrees", "start key");
    for (size_t q = 0; q < n; q++) {
        pk_catalog_entry r;
        pk_catalog_get_record(c, recs[q], &r, NULL);
        printf("  %6zu  %-6s  %-16s  %-21.15e  %-3s  %-9s  %s\n", recs[q], pk_method_name(r.method),
               r.initial_pattern, r.energy_per_impurity, verdict(r.is_minimum),
               r.disagrees ? "yes" : "no", r.start_key);
    }
    free(recs);
    return coords ? show_coords(c, &e) : CLI_OK;
}

/* -- export -- */

static const cli_spec export_help = {
    .before = "usage: pucker catalog export FILE [--format csv|json] [--records] [-o OUT]\n\n",
    .after =
        "Energies in k*a0^2, heights in a0; non-finite values are empty (CSV) or null (JSON).\n",
    .topic = "catalog export",
    .min_args = 1,
    .max_args = 1,
    .args_msg = "export needs a catalog file (pucker catalog export FILE)"};

static void csv_str(FILE *f, const char *s)
{
    fputc('"', f);
    for (; *s; s++) {
        if (*s == '"')
            fputc('"', f);
        fputc(*s, f);
    }
    fputc('"', f);
}

static void csv_num(FILE *f, double v)
{
    if (isfinite(v))
        fprintf(f, "%.17g", v);
}

static void csv_minima(FILE *f, pk_catalog *c)
{
    size_t ng;
    row *rows = sorted_minima(c, &ng);
    fprintf(f, "id,record,n_reached,energy_per_impurity,delta_energy_per_impurity,energy,"
               "e_stretch,e_bend,n_impurities,final_pattern,final_key,is_minimum,"
               "lowest_eigenvalue,n_negative,rms_height,max_grad,method,flags,lattice,cell,array,"
               "eps,k,kappa_tilde,gamma,initial_patterns\n");
    size_t n = pk_catalog_n_minima(c);
    for (size_t j = 0; rows && j < n; j++) {
        const pk_catalog_entry *e = &rows[j].first;
        char fl[4], cell[96], arr[48];
        flags_text(rows[j].minimum.flags, fl);
        snprintf(cell, sizeof cell, "%ld %ld %ld %ld", e->cell.a11, e->cell.a12, e->cell.a21,
                 e->cell.a22);
        snprintf(arr, sizeof arr, "%ld %ld", e->array_n, e->array_m);
        fprintf(f, "%zu,%zu,%zu,", rows[j].minimum.index, rows[j].minimum.record,
                rows[j].minimum.n_reached);
        csv_num(f, e->energy_per_impurity);
        fputc(',', f);
        csv_num(f, e->energy_per_impurity - rows[j].e_ref);
        fputc(',', f);
        csv_num(f, e->energy);
        fputc(',', f);
        csv_num(f, e->e_stretch);
        fputc(',', f);
        csv_num(f, e->e_bend);
        fprintf(f, ",%zu,", e->n_impurities);
        csv_str(f, e->final_pattern);
        fputc(',', f);
        csv_str(f, e->final_key);
        fprintf(f, ",%d,", e->is_minimum);
        csv_num(f, e->lowest_eigenvalue);
        fprintf(f, ",%ld,", e->n_negative);
        csv_num(f, e->rms_height);
        fputc(',', f);
        csv_num(f, e->max_grad);
        fprintf(f, ",%s,%s,%s,", pk_method_name(e->method), fl, pk_lattice_name(e->lattice));
        csv_str(f, cell);
        fputc(',', f);
        csv_str(f, arr);
        fputc(',', f);
        csv_num(f, e->eps);
        fputc(',', f);
        csv_num(f, e->k);
        fputc(',', f);
        csv_num(f, e->kappa_tilde);
        fputc(',', f);
        csv_num(f, e->gamma);
        fputs(",\"", f);
        size_t nr = pk_catalog_minimum_records(c, rows[j].minimum.index, NULL, 0);
        size_t *recs = malloc((nr + 1) * sizeof *recs);
        if (recs)
            pk_catalog_minimum_records(c, rows[j].minimum.index, recs, nr);
        for (size_t q = 0; recs && q < nr; q++) {
            pk_catalog_entry r;
            pk_catalog_get_record(c, recs[q], &r, NULL);
            fprintf(f, "%s%s", q ? ";" : "", r.initial_pattern);
        }
        free(recs);
        fputs("\"\n", f);
    }
    free(rows);
}

static void csv_records(FILE *f, pk_catalog *c)
{
    fprintf(f, "index,start_key,initial_pattern,final_pattern,final_key,method,status,stop,"
               "minimum,new_minimum,other_method,disagrees,energy,e_stretch,e_bend,"
               "energy_per_impurity,rms_height,area,delta_area,max_grad,iterations,evaluations,"
               "seconds,is_minimum,lowest_eigenvalue,n_negative,seed,pucker_version,lattice,cell,"
               "array,eps,k,kappa_tilde,gamma,omega0_convention,n_impurities,n_nodes,message\n");
    size_t n = pk_catalog_n_records(c);
    for (size_t i = 0; i < n; i++) {
        pk_catalog_entry e;
        pk_catalog_get_record(c, i, &e, NULL);
        fprintf(f, "%zu,", i);
        csv_str(f, e.start_key);
        fputc(',', f);
        csv_str(f, e.initial_pattern);
        fputc(',', f);
        csv_str(f, e.final_pattern);
        fputc(',', f);
        csv_str(f, e.final_key);
        fprintf(f, ",%s,%s,%s,%ld,%d,%ld,%d,", pk_method_name(e.method),
                pk_rec_status_name(e.status), pk_stop_name(e.stop), e.minimum, e.is_new_minimum,
                e.other_method, e.disagrees);
        double nums[] = {e.energy,     e.e_stretch, e.e_bend,     e.energy_per_impurity,
                         e.rms_height, e.area,      e.delta_area, e.max_grad};
        for (size_t q = 0; q < sizeof nums / sizeof nums[0]; q++) {
            csv_num(f, nums[q]);
            fputc(',', f);
        }
        fprintf(f, "%ld,%ld,", e.iterations, e.evaluations);
        csv_num(f, e.seconds);
        fprintf(f, ",%d,", e.is_minimum);
        csv_num(f, e.lowest_eigenvalue);
        fprintf(f, ",%ld,%lu,%s,%s,\"%ld %ld %ld %ld\",\"%ld %ld\",", e.n_negative, e.seed,
                e.pucker_version, pk_lattice_name(e.lattice), e.cell.a11, e.cell.a12, e.cell.a21,
                e.cell.a22, e.array_n, e.array_m);
        csv_num(f, e.eps);
        fputc(',', f);
        csv_num(f, e.k);
        fputc(',', f);
        csv_num(f, e.kappa_tilde);
        fputc(',', f);
        csv_num(f, e.gamma);
        fprintf(f, ",%s,%zu,%zu,", pk_omega0_name(e.omega0), e.n_impurities, e.n_nodes);
        csv_str(f, e.message);
        fputc('\n', f);
    }
}

static void json_record(cli_json *j, const pk_catalog_entry *e)
{
    cli_json_open(j, NULL, '{');
    cli_json_int(j, "index", (long)e->index);
    cli_json_str(j, "start_key", e->start_key);
    cli_json_str(j, "initial_pattern", e->initial_pattern);
    cli_json_str(j, "final_pattern", e->final_pattern);
    cli_json_str(j, "final_key", e->final_key);
    cli_json_str(j, "method", pk_method_name(e->method));
    cli_json_str(j, "status", pk_rec_status_name(e->status));
    cli_json_str(j, "stop", pk_stop_name(e->stop));
    cli_json_str(j, "message", e->message);
    cli_json_int(j, "minimum", e->minimum);
    cli_json_bool(j, "new_minimum", e->is_new_minimum);
    cli_json_int(j, "other_method", e->other_method);
    cli_json_bool(j, "disagrees", e->disagrees);
    cli_json_str(j, "lattice", pk_lattice_name(e->lattice));
    cli_json_ints(j, "cell", (long[]){e->cell.a11, e->cell.a12, e->cell.a21, e->cell.a22}, 4);
    cli_json_ints(j, "array", (long[]){e->array_n, e->array_m}, 2);
    cli_json_num(j, "eps", e->eps);
    cli_json_num(j, "k", e->k);
    cli_json_num(j, "kappa_tilde", e->kappa_tilde);
    cli_json_num(j, "gamma", e->gamma);
    cli_json_str(j, "omega0_convention", pk_omega0_name(e->omega0));
    cli_json_int(j, "n_impurities", (long)e->n_impurities);
    cli_json_int(j, "n_nodes", (long)e->n_nodes);
    cli_json_num(j, "energy", e->energy);
    cli_json_num(j, "e_stretch", e->e_stretch);
    cli_json_num(j, "e_bend", e->e_bend);
    cli_json_num(j, "energy_per_impurity", e->energy_per_impurity);
    cli_json_num(j, "rms_height", e->rms_height);
    cli_json_num(j, "area", e->area);
    cli_json_num(j, "delta_area", e->delta_area);
    cli_json_num(j, "max_grad", e->max_grad);
    cli_json_int(j, "iterations", e->iterations);
    cli_json_int(j, "evaluations", e->evaluations);
    cli_json_num(j, "seconds", e->seconds);
    if (e->is_minimum == PK_HESSIAN_UNCHECKED) {
        cli_json_null(j, "is_minimum");
    } else {
        cli_json_bool(j, "is_minimum", e->is_minimum);
    }
    cli_json_num(j, "lowest_eigenvalue", e->lowest_eigenvalue);
    cli_json_int(j, "n_negative", e->n_negative);
    cli_json_int(j, "seed", (long)e->seed);
    cli_json_str(j, "pucker_version", e->pucker_version);
    const char *names[3] = {"heights", "impurity_e_stretch", "impurity_e_bend"};
    for (int k = 0; k < 3; k++) {
        cli_json_open(j, names[k], '[');
        for (size_t q = 0; q < e->n_impurities; q++)
            cli_json_elem_num(j, k == 0   ? e->impurities[q].height
                                 : k == 1 ? e->impurities[q].e_stretch
                                          : e->impurities[q].e_bend);
        cli_json_close(j);
    }
    cli_json_close(j);
}

static void json_all(FILE *f, pk_catalog *c)
{
    const pk_catalog_params *p = pk_catalog_get_params(c);
    cli_json j;
    cli_json_begin(&j, f);
    cli_json_str(&j, "file", pk_catalog_path(c));
    cli_json_str(&j, "pucker_version", pk_catalog_writer_version(c));
    cli_json_bool(&j, "mixed_parameters", pk_catalog_is_mixed(c));
    cli_json_open(&j, "run", '{');
    cli_json_str(&j, "run_kind", p->run_kind);
    cli_json_str(&j, "lattice", pk_lattice_name(p->lattice));
    cli_json_ints(&j, "array", (long[]){p->array_n, p->array_m}, 2);
    cli_json_num(&j, "eps", p->eps);
    cli_json_num(&j, "k", p->k);
    cli_json_num(&j, "kappa_tilde", p->kappa_tilde);
    cli_json_num(&j, "gamma", p->gamma);
    cli_json_str(&j, "omega0_convention", pk_omega0_name(p->omega0));
    cli_json_num(&j, "grad_tol", p->grad_tol);
    cli_json_int(&j, "max_evals", p->max_evals);
    cli_json_num(&j, "dz", p->dz);
    cli_json_int(&j, "seed", (long)p->seed);
    cli_json_str(&j, "methods", p->methods);
    cli_json_str(&j, "settings", p->settings);
    cli_json_num(&j, "dedup_rtol", p->dedup_rtol);
    cli_json_num(&j, "dedup_atol", p->dedup_atol);
    cli_json_close(&j);
    size_t ng, n_min = pk_catalog_n_minima(c), n_rec = pk_catalog_n_records(c);
    cli_json_int(&j, "n_records", (long)n_rec);
    cli_json_int(&j, "n_minima", (long)n_min);
    cli_json_int(&j, "n_failures", (long)pk_catalog_n_failures(c));
    row *rows = sorted_minima(c, &ng);
    cli_json_open(&j, "minima", '[');
    for (size_t q = 0; rows && q < n_min; q++) {
        cli_json_open(&j, NULL, '{');
        cli_json_int(&j, "id", (long)rows[q].minimum.index);
        cli_json_int(&j, "record", (long)rows[q].minimum.record);
        cli_json_int(&j, "n_reached", (long)rows[q].minimum.n_reached);
        cli_json_num(&j, "energy_per_impurity", rows[q].minimum.energy_per_impurity);
        cli_json_num(&j, "delta_energy_per_impurity",
                     rows[q].minimum.energy_per_impurity - rows[q].e_ref);
        cli_json_str(&j, "final_pattern", rows[q].first.final_pattern);
        cli_json_str(&j, "final_key", rows[q].first.final_key);
        cli_json_bool(&j, "disagreement", rows[q].minimum.flags & PK_MIN_DISAGREE);
        cli_json_bool(&j, "hessian_mixed", rows[q].minimum.flags & PK_MIN_HESSIAN_MIXED);
        size_t nr = pk_catalog_minimum_records(c, rows[q].minimum.index, NULL, 0);
        size_t *recs = malloc((nr + 1) * sizeof *recs);
        cli_json_open(&j, "records", '[');
        if (recs) {
            pk_catalog_minimum_records(c, rows[q].minimum.index, recs, nr);
            for (size_t r = 0; r < nr; r++)
                cli_json_elem_int(&j, (long)recs[r]);
        }
        free(recs);
        cli_json_close(&j);
        cli_json_close(&j);
    }
    free(rows);
    cli_json_close(&j);
    cli_json_open(&j, "records", '[');
    for (size_t i = 0; i < n_rec; i++) {
        pk_catalog_entry e;
        pk_catalog_get_record(c, i, &e, NULL);
        json_record(&j, &e);
    }
    cli_json_close(&j);
    cli_json_end(&j);
}

static int do_export(pk_catalog *c, int json, int records, const char *out_path)
{
    FILE *f = stdout;
    char *tmp = NULL;
    if (out_path) {
        size_t len = strlen(out_path) + 32;
        tmp = malloc(len);
        if (!tmp) {
            cli_error(cmd, "out of memory");
            return CLI_FAILED;
        }
        snprintf(tmp, len, "%s.tmp.%ld", out_path, (long)getpid());
        f = fopen(tmp, "w");
        if (!f) {
            cli_error(cmd, "-o: cannot create '%s'", tmp);
            free(tmp);
            return CLI_FAILED;
        }
    }
    if (json)
        json_all(f, c);
    else if (records)
        csv_records(f, c);
    else
        csv_minima(f, c);
    int bad = fflush(f) != 0 || ferror(f);
    if (out_path) {
        bad |= fclose(f) != 0;
        if (!bad && rename(tmp, out_path) != 0)
            bad = 1;
        if (bad) {
            unlink(tmp);
            cli_error(cmd, "-o: cannot write '%s' (disk full?)", out_path);
        }
        free(tmp);
    } else if (bad) {
        cli_error(cmd, "cannot write the output");
    }
    return bad ? CLI_FAILED : CLI_OK;
}

/* -- merge -- */

static const cli_spec merge_help = {
    .before =
        "usage: pucker catalog merge [--force] OUT IN1 [IN2 ...]\n\n"
        "Write a new catalog OUT with the records of the inputs (in order; a work item found\n"
        "in several inputs is taken once; minima are deduplicated again). Inputs must be runs\n"
        "of one parameter set (physics, tolerances, budget, settings; the seed and the kind\n"
        "of run may differ); otherwise the merge is refused, naming what differs. Shards of\n"
        "a campaign (--shard i/n) are taken in shard order: all of them give the single run.\n\n",
    .topic = "catalog merge",
    .min_args = 2,
    .max_args = 1 << 20,
    .args_msg =
        "merge needs an output and at least one input catalog (pucker catalog merge OUT IN...)"};

static int do_merge(int n, char **paths, int force)
{
    const char *outp = paths[0];
    /* inputs first, so that a bad input is told apart (exit 2) from a failed write (exit 1) */
    for (int k = 1; k < n; k++) {
        pk_catalog *c = open_input(paths[k]);
        if (!c)
            return CLI_USAGE;
        pk_catalog_destroy(c);
    }
    pk_catalog_merge_stats st;
    pk_err err;
    int rc =
        pk_catalog_merge(outp, (const char *const *)(paths + 1), (size_t)(n - 1), force, &st, &err);
    if (rc != PK_OK) {
        /* the library's message can fill err.msg: match its beginning, not its end */
        if (rc == PK_EINVAL && strstr(err.msg, "are runs of different parameter sets"))
            cli_error(cmd, "%s; pass --force to merge them anyway", err.msg);
        else
            cli_error(cmd, "%s", err.msg);
        return rc == PK_EINVAL || rc == PK_EFORMAT ? CLI_USAGE : CLI_FAILED;
    }
    printf("merged %zu catalogs into %s: %zu records (%zu read, %zu already present), %zu "
           "minima%s\n",
           st.n_inputs, outp, st.records_added, st.records_read, st.records_skipped, st.n_minima,
           st.mixed ? "; MIXED parameter sets (forced)" : "");
    if (st.shard_count > 0)
        printf("shards: %zu of %zu%s\n", st.shard_count - st.shards_missing, st.shard_count,
               st.shards_missing ? " (incomplete: the missing shards' runs are not in it)" : "");
    return CLI_OK;
}

/* -- dispatch -- */

static const cli_choice formats[] = {{"csv", 0}, {"json", 1}, {NULL, 0}};

static int check_output(const char *cmd_, const cli_opt *o)
{
    if (!**(const char *const *)o->dest) {
        cli_error(cmd_, "-o needs a file name");
        return CLI_USAGE;
    }
    return CLI_OK;
}

typedef struct {
    const char *name;
    const cli_spec *help;
    cli_opt *table;
} sub;

int cmd_catalog(int argc, char **argv)
{
    if (argc < 2) {
        cli_error(cmd, "missing subcommand: list, show, export or merge (see pucker catalog "
                       "--help)");
        return CLI_USAGE;
    }
    if (strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0 ||
        strcmp(argv[1], "help") == 0) {
        catalog_help();
        return CLI_OK;
    }
    int failures = 0, by_record = 0, coords = 0, json = 0, records = 0, force = 0;
    const char *outp = NULL;
    cli_opt list_opts[] = {
        CLI_ON("failures", failures,
               "list the failure records instead (non-finite energy, no\n"
               "convergence within the budget, Hessian failure)"),
        {0},
    };
    cli_opt show_opts[] = {
        CLI_ON("record", by_record, "ID is a record number, not a minimum id"),
        CLI_ON("coords", coords,
               "also print the relaxed coordinates (model.h layout: scaled node\n"
               "coordinates sx sy z per node, then the strains e_xx e_yy e_xy)"),
        {0},
    };
    cli_opt export_opts[] = {
        {"format", CLI_ENUM, CLI_DEST(json), .choices = formats, .arg = "csv|json",
         .help = "csv (default) or json"},
        CLI_ON("records", records,
               "CSV: one row per record instead of one per minimum (JSON always has\n"
               "both: run parameters, minima with their records, and all records)"),
        {"output", CLI_STRING, CLI_DEST(outp), .short_name = 'o', .arg = "OUT",
         .then = check_output,
         .help = "write to OUT (via a temporary file: no partial output is left)"},
        {0},
    };
    cli_opt merge_opts[] = {
        CLI_ON("force", force,
               "merge different parameter sets anyway: records keep their own\n"
               "parameters, never share a minimum, and OUT is marked mixed"),
        {0},
    };
    const sub subs[] = {
        {"list", &list_help, list_opts},
        {"show", &show_help, show_opts},
        {"export", &export_help, export_opts},
        {"merge", &merge_help, merge_opts},
    };
    const sub *s = NULL;
    for (size_t i = 0; i < sizeof subs / sizeof subs[0]; i++)
        if (strcmp(argv[1], subs[i].name) == 0)
            s = &subs[i];
    if (!s) {
        cli_error(cmd, "unknown subcommand '%s': list, show, export or merge", argv[1]);
        return CLI_USAGE;
    }
    int sargc = argc - 1;
    char **sargv = argv + 1;
    int first, rc = cli_parse(cmd, s->table, sargc, sargv, s->help, &first);
    if (rc != CLI_OK)
        return cli_exit_code(rc);
    int n_args = sargc - first;
    char **args = sargv + first;
    for (int k = 0; k < n_args; k++)
        if (!*args[k]) {
            cli_error(cmd, "%s: empty file name", s->name);
            return CLI_USAGE;
        }
    if (strcmp(s->name, "merge") == 0)
        return do_merge(n_args, args, force);
    long id = 0;
    if (strcmp(s->name, "show") == 0 && cli_parse_long(cmd, by_record ? "record" : "minimum id",
                                                       args[1], 0, 2000000000L, &id) != CLI_OK)
        return CLI_USAGE;
    pk_catalog *cat = open_input(args[0]);
    if (!cat)
        return CLI_USAGE;
    if (strcmp(s->name, "list") == 0)
        rc = do_list(cat, failures);
    else if (strcmp(s->name, "show") == 0)
        rc = do_show(cat, id, by_record, coords);
    else
        rc = do_export(cat, json, records, outp);
    pk_catalog_destroy(cat);
    return rc;
}
