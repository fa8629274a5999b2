/* pucker scan: relax the same model at a list of gamma (or eps, or kappa_tilde) values, each from
 * a fresh initial pattern, one relaxation per thread; prints one CSV row (or JSON object) per
 * point: energies, flat-state energy, heights, area change. Used by `make reproduce`. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "pucker/scan.h"

static const cli_spec scan_help = {
    .before = "usage: pucker scan [model flags] [relaxation flags] --range FROM:TO:STEP | --values "
              "V1,V2,...\n\n"
              "Relax the model at each value of one parameter, every point from a fresh initial\n"
              "pattern (impurities displaced by +-dz, all else flat), one relaxation per thread.\n"
              "Prints CSV (header line first) or, with --json, one JSON object.\n\n",
    .after =
        "\nCSV columns: value, gamma, eps, kappa_tilde, converged, stop, evaluations, energy,\n"
        "e_stretch, e_bend, energy_flat, rms_height, height_0 (first impurity, relative to its\n"
        "cell's boundary points), height_0_rescaled (by sqrt(2 eps + eps^2)), delta_area,\n"
        "signs (the sign of each impurity's height, 0 below 1e-4 a0).\n"};

static const cli_choice scan_params[] = {
    {"gamma", PK_SCAN_GAMMA},
    {"eps", PK_SCAN_EPS},
    {"kappa-tilde", PK_SCAN_KAPPA_TILDE},
    {NULL, 0},
};

/* The scanned values: --range and --values replace each other. */
typedef struct {
    double *v;
    size_t n;
} value_list;

static int parse_range(const char *cmd, const char *arg, double **vals, size_t *n)
{
    double a, b, s;
    char buf[128];
    if (strlen(arg) >= sizeof buf) {
        cli_error(cmd, "--range: too long");
        return CLI_USAGE;
    }
    strcpy(buf, arg);
    char *p1 = strchr(buf, ':'), *p2 = p1 ? strchr(p1 + 1, ':') : NULL;
    if (!p1 || !p2) {
        cli_error(cmd, "--range: expected FROM:TO:STEP, got '%s'", arg);
        return CLI_USAGE;
    }
    *p1 = *p2 = '\0';
    if (cli_parse_double(cmd, "--range FROM", buf, &a) ||
        cli_parse_double(cmd, "--range TO", p1 + 1, &b) ||
        cli_parse_double(cmd, "--range STEP", p2 + 1, &s))
        return CLI_USAGE;
    if (!(s > 0.0) || !(b >= a)) {
        cli_error(cmd, "--range: need TO >= FROM and STEP > 0 (got %g:%g:%g)", a, b, s);
        return CLI_USAGE;
    }
    double count = floor((b - a) / s + 1e-9) + 1;
    if (count > 100000) {
        cli_error(cmd, "--range: %g points is too many (at most 100000)", count);
        return CLI_USAGE;
    }
    *n = (size_t)count;
    *vals = malloc(*n * sizeof **vals);
    if (!*vals)
        return CLI_FAILED;
    for (size_t i = 0; i < *n; i++)
        (*vals)[i] = a + (double)i * s;
    return CLI_OK;
}

static int parse_values(const char *cmd, const char *arg, double **vals, size_t *n)
{
    size_t cap = 1;
    for (const char *p = arg; *p; p++)
        cap += *p == ',';
    if (cap > 100000) {
        cli_error(cmd, "--values: too many values");
        return CLI_USAGE;
    }
    *vals = malloc(cap * sizeof **vals);
    char *buf = strdup(arg);
    if (!*vals || !buf) {
        free(buf);
        return CLI_FAILED;
    }
    *n = 0;
    char *save = NULL;
    for (char *t = strtok_r(buf, ",", &save); t; t = strtok_r(NULL, ",", &save))
        if (cli_parse_double(cmd, "--values", t, &(*vals)[(*n)++]) != CLI_OK) {
            free(buf);
            return CLI_USAGE;
        }
    free(buf);
    if (*n == 0) {
        cli_error(cmd, "--values: no values in '%s'", arg);
        return CLI_USAGE;
    }
    return CLI_OK;
}

/* --range and --values: the last one given is the list */
static int set_values(const char *cmd, const cli_opt *o, const char *arg)
{
    value_list *vl = o->ctx;
    free(vl->v);
    vl->v = NULL;
    if (strcmp(o->name, "range") == 0)
        return parse_range(cmd, arg, &vl->v, &vl->n);
    return parse_values(cmd, arg, &vl->v, &vl->n);
}

static void progress(size_t done, size_t total, void *data)
{
    cli_progress *pg = data;
    cli_progress_count(pg, done, total);
    cli_progress_step(pg, "point", "done", "%zu/%zu points, %.2f points/s, ETA %.0f s", done, total,
                      pg->rate, pg->eta);
}

static void signs_of(const double *h, size_t n, char *out)
{
    for (size_t q = 0; q < n; q++)
        out[q] = h[q] > 1e-4 ? '+' : h[q] < -1e-4 ? '-' : '0';
    out[n] = '\0';
}

int cmd_scan(int argc, char **argv)
{
    const char *cmd = "scan";
    cli_model_opts mo;
    cli_model_opts_init(&mo);
    pk_scan_opts so = pk_scan_opts_default();
    so.n_threads = 2;
    cli_relax_flags rf;
    cli_relax_flags_init(&rf, &so.relax);
    const char *pattern = "up";
    int json = 0, rc = CLI_USAGE;
    cli_progress pg;
    cli_progress_init(&pg, cmd);
    value_list vl = {NULL, 0};
    signed char *spins = NULL;
    char *signs = NULL;
    pk_model *m = NULL;
    pk_scan_result res = {0, 0, NULL};
    cli_opt table[] = {
        {.kind = CLI_INCLUDE, .sub = mo.table},
        {.kind = CLI_INCLUDE, .sub = rf.table},
        {.kind = CLI_SECTION, .help = "Scan:"},
        {"param", CLI_ENUM, CLI_DEST(so.param), .choices = scan_params,
         .arg = "gamma|eps|kappa-tilde",
         .help = "the scanned parameter (default gamma; gamma sets\n"
                 "kappa_tilde at fixed k and eps with the --omega0 convention)"},
        {"range", CLI_CUSTOM, .parse = set_values, .ctx = &vl, .arg = "FROM:TO:STEP",
         .help = "values FROM, FROM+STEP, ... up to TO (inclusive)"},
        {"values", CLI_CUSTOM, .parse = set_values, .ctx = &vl, .arg = "V1,V2,...",
         .help = "explicit values"},
        {"pattern", CLI_STRING, CLI_DEST(pattern), .arg = "P",
         .help = "initial signs (as in relax; default up)"},
        {"dz", CLI_DOUBLE, CLI_DEST(so.dz), .arg = "D",
         .help = "initial displacement (default 0.1)"},
        CLI_ON("with-flat", so.with_flat,
               "also relax the flat (2D) state at each point (energy_flat)"),
        CLI_ON("flat", so.relax.flat, "relax only the flat (2D) state (e.g. Delta A vs eps)"),
        {"threads", CLI_INT, CLI_DEST(so.n_threads), CLI_CLOSED, CLI_CLOSED, 1, 256, .arg = "N",
         .help = "worker threads (default 2)"},
        CLI_ON("json", json, "JSON instead of CSV"),
        {.kind = CLI_INCLUDE, .sub = pg.table},
        {0},
    };
    if ((rc = cli_parse(cmd, table, argc, argv, &scan_help, NULL)) != CLI_OK) {
        rc = cli_exit_code(rc);
        goto done;
    }
    if ((rc = cli_progress_start(&pg)) != CLI_OK)
        goto done;
    rc = CLI_USAGE;
    double *vals = vl.v;
    size_t n_vals = vl.n;
    if (!vals) {
        cli_error(cmd, "give the values to scan with --range FROM:TO:STEP or --values V1,V2,...");
        goto done;
    }
    m = cli_model_build(cmd, &mo);
    if (!m)
        goto done;
    size_t ni = pk_model_n_impurities(m);
    if ((rc = cli_start_state(cmd, m, pattern, so.dz, 0, NULL, &spins)) != CLI_OK)
        goto done;
    rc = CLI_USAGE;
    signs = malloc(ni + 1);
    if (!signs) {
        rc = CLI_FAILED;
        goto done;
    }
    pk_err err;
    so.values = vals;
    so.n_values = n_vals;
    so.spins = spins;
    so.omega0 = mo.omega0;
    if (cli_progress_on(&pg)) {
        so.progress = progress;
        so.progress_data = &pg;
        cli_progress_info(&pg, "%zu points, %zu nodes, %zu impurities, %d threads", n_vals,
                          pk_model_n_nodes(m), ni, so.n_threads);
    }
    if (pk_scan(m, &so, &res, &err) != PK_OK) {
        cli_error(cmd, "%s", err.msg);
        rc = err.code == PK_EINVAL ? CLI_USAGE : CLI_FAILED;
        goto done;
    }
    double hp = 0;
    int failed = 0;
    cli_json j;
    if (json) {
        cli_json_begin(&j, stdout);
        cli_json_str(&j, "lattice", pk_lattice_name(mo.lattice));
        cli_json_str(&j, "omega0_convention", pk_omega0_name(mo.omega0));
        cli_json_int(&j, "n_nodes", (long)pk_model_n_nodes(m));
        cli_json_int(&j, "n_impurities", (long)ni);
        cli_json_open(&j, "points", '[');
    } else {
        printf("# lattice %s, %zu nodes, %zu impurities, gamma with %s Omega0\n",
               pk_lattice_name(mo.lattice), pk_model_n_nodes(m), ni, pk_omega0_name(mo.omega0));
        printf("value,gamma,eps,kappa_tilde,converged,stop,evaluations,energy,e_stretch,e_bend,"
               "energy_flat,rms_height,height_0,height_0_rescaled,delta_area,signs\n");
    }
    for (size_t i = 0; i < res.n_points; i++) {
        const pk_scan_point *p = &res.points[i];
        if (p->status != PK_OK) {
            cli_error(cmd, "point %zu (%g): %s", i, p->value, p->msg);
            failed = 1;
            continue;
        }
        if (!p->relax.converged)
            failed = 1;
        hp = pk_prismatic_height(p->eps);
        double h0 = ni ? p->heights[0] : 0.0;
        signs_of(p->heights, ni, signs);
        if (json) {
            cli_json_open(&j, NULL, '{');
            cli_json_num(&j, "value", p->value);
            cli_json_num(&j, "gamma", p->gamma);
            cli_json_num(&j, "eps", p->eps);
            cli_json_num(&j, "kappa_tilde", p->kappa_tilde);
            cli_json_bool(&j, "converged", p->relax.converged);
            cli_json_str(&j, "stop", pk_stop_name(p->relax.stop));
            cli_json_int(&j, "evaluations", p->relax.evaluations);
            cli_json_num(&j, "energy", p->relax.energy);
            cli_json_num(&j, "e_stretch", p->relax.parts.stretch);
            cli_json_num(&j, "e_bend", p->relax.parts.bend);
            if (so.with_flat)
                cli_json_num(&j, "energy_flat", p->flat.total);
            cli_json_num(&j, "rms_height", p->rms_height);
            cli_json_nums(&j, "heights", p->heights, ni);
            cli_json_num(&j, "delta_area", p->delta_area);
            cli_json_str(&j, "signs", signs);
            cli_json_close(&j);
        } else {
            printf("%.10g,%.10g,%.10g,%.10g,%d,%s,%ld,%.15g,%.15g,%.15g,%.15g,%.10g,%.10g,%.10g,"
                   "%.12g,%s\n",
                   p->value, p->gamma, p->eps, p->kappa_tilde, p->relax.converged,
                   pk_stop_name(p->relax.stop), p->relax.evaluations, p->relax.energy,
                   p->relax.parts.stretch, p->relax.parts.bend, so.with_flat ? p->flat.total : NAN,
                   p->rms_height, h0, h0 / hp, p->delta_area, signs);
        }
    }
    if (json)
        cli_json_end(&j);
    rc = failed ? CLI_FAILED : CLI_OK;
    if (failed)
        cli_error(cmd, "some points failed or did not converge (see the converged column)");
done:
    pk_scan_result_free(&res);
    pk_model_destroy(m);
    free(vl.v);
    free(spins);
    free(signs);
    cli_model_opts_free(&mo);
    return cli_progress_end(&pg, rc);
}
