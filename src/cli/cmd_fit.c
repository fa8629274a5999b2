/* pucker fit / pucker report: pairwise Ising couplings J1..Jn fitted to the minima of catalogs
 * (ising.h, fit.h), the ground state the fitted model predicts against the lowest relaxed
 * minimum, and a Markdown (or JSON) report of a catalog. fit --clusters adds a cluster
 * expansion (cluster.h, docs/cluster.md) with its CV RMSE against the relaxed gap. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "pucker/catalog.h"
#include "pucker/cluster.h"
#include "pucker/ising.h"

typedef struct {
    const char *cmd;
    pk_ising_opts io;
    long max_sites;
    int json, csv;
    const char *out;
    const char *clusters; /* --clusters SPEC|auto, or NULL */
    cli_progress *pg;     /* fit: --progress json reports each catalog (text mode prints none) */
} fit_args;

static const cli_spec fit_help = {
    .before = "usage: pucker fit CATALOG.h5 [CATALOG.h5 ...] [options]\n\n"
              "Fit E/M = E0 + sum_s J_s phi_s to the minima of each catalog (phi_s: pairs\n"
              "per impurity in neighbour shell s times their mean spin correlation; J > 0\n"
              "antiferromagnetic) and report the couplings with standard errors, RMS and\n"
              "leave-one-out errors, the design's condition number, outliers, and the\n"
              "ground state of the fitted model. Several catalogs (e.g. one per gamma)\n"
              "give the couplings' gamma dependence (--csv: one row per catalog).\n\n",
    .min_args = 1,
    .max_args = 1 << 20,
    .args_msg = "give at least one catalog file"};

static const cli_spec report_help = {
    .before = "usage: pucker report CATALOG.h5 [--out FILE.md] [--json] [fit options]\n\n"
              "A Markdown report of a catalog: run parameters, the lowest minima (name,\n"
              "energy per impurity relative to the lowest, RMS height, Hessian verdict,\n"
              "how often reached, flips), the fitted couplings with errors and the\n"
              "cross-validation score, and the predicted against the observed ground\n"
              "state.\n\n",
    .min_args = 1,
    .max_args = 1,
    .args_msg = "give one catalog file"};

static const cli_choice weights[] = {{"uniform", 0}, {"count", 1}, {NULL, 0}};

/* CLI_OK with *first the first catalog argument, CLI_HELP or CLI_USAGE. */
static int parse(fit_args *a, int argc, char **argv, int is_report, int *first)
{
    cli_opt fit_only[] = {
        CLI_ON("csv", a->csv, "one CSV row per catalog"),
        {"clusters", CLI_STRING, CLI_DEST(a->clusters), .arg = "SPEC|auto",
         .help = "also fit a cluster expansion: pairs=R[,quads=R]\n"
                 "(cutoffs in impurity spacings) [,fourier[=N]] (the\n"
                 "long-range term of the Fourier theory at the catalog's\n"
                 "gamma, truncation N g0; default the host zone), or\n"
                 "auto[,ITEMS]: forward selection by leave-one-out error\n"
                 "from pairs=4,quads=2 (ITEMS: fourier, another pool)"},
        {.kind = CLI_INCLUDE, .sub = a->pg ? a->pg->table : NULL},
        {0},
    };
    cli_opt report_only[] = {
        {"out", CLI_STRING, CLI_DEST(a->out), .arg = "FILE.md",
         .help = "write the report there (default stdout)"},
        {0},
    };
    cli_opt table[] = {
        {"shells", CLI_INT, CLI_DEST(a->io.n_shells), CLI_CLOSED, CLI_CLOSED, 1, 6, .arg = "N",
         .help = "couplings J1..JN (default 3, at most 6)"},
        {"weight", CLI_ENUM, CLI_DEST(a->io.weight_by_count), .choices = weights,
         .arg = "uniform|count",
         .help = "weight minima equally (default) or by how often\nthey were reached"},
        CLI_ON("include-unproved", a->io.include_unproved, "also minima the Hessian did not prove"),
        CLI_ON("from-flat", a->io.from_flat,
               "energies measured from the flat state (relaxed once)"),
        {"max-sites", CLI_INT, CLI_DEST(a->max_sites), CLI_CLOSED, CLI_CLOSED, 1, 16, .arg = "M",
         .help = "ground-state search over patterns up to M sites per\n"
                 "cell (default 12, at most 16) and the named states"},
        CLI_ON("json", a->json, "JSON output"),
        {.kind = CLI_INCLUDE, .sub = is_report ? report_only : fit_only},
        {0},
    };
    return cli_parse(a->cmd, table, argc, argv, is_report ? &report_help : &fit_help, first);
}

/* Everything derived from one catalog. */
typedef struct {
    pk_catalog *cat;
    pk_ising_data d;
    pk_fit_result fit;
    int fitted;
    double *res, *loo;
    int *outlier;
    pk_ising_prediction pred[8];
    long n_pred;
    size_t lowest; /* row of the lowest relaxed minimum in d */
    char fit_msg[256];
    /* --clusters */
    pk_cluster_set *cs;
    pk_cluster_fit cf;
    pk_ising_prediction cpred[8];
    long n_cpred;
    long runner_up; /* row of the second-lowest relaxed minimum, or -1 */
    const char *spec;
} analysis;

static void analysis_free(analysis *an)
{
    pk_ising_data_free(&an->d);
    pk_cluster_set_destroy(an->cs);
    free(an->res);
    free(an->loo);
    free(an->outlier);
    pk_catalog_destroy(an->cat);
    memset(an, 0, sizeof *an);
}

/* The cluster expansion of --clusters on the rows of an->d: CLI_OK, or CLI_USAGE with the
 * message printed (bad spec, too few minima, underdetermined fit). */
static int analyse_clusters(const fit_args *a, analysis *an)
{
    pk_err err;
    const pk_ising_data *d = &an->d;
    pk_cluster_spec spec = {4.0, 2.0}; /* auto: the candidate pool */
    pk_cluster_fourier_opts fourier = pk_cluster_fourier_opts_default();
    pk_cluster_fit_opts fo = pk_cluster_fit_opts_default();
    /* "auto" or "auto,ITEMS": forward selection; ITEMS (e.g. fourier) replace or extend the pool */
    fo.select =
        strncmp(a->clusters, "auto", 4) == 0 && (a->clusters[4] == '\0' || a->clusters[4] == ',');
    const char *items = fo.select ? (a->clusters[4] ? a->clusters + 5 : NULL) : a->clusters;
    if (items) {
        pk_cluster_spec given;
        if (pk_cluster_spec_parse_fourier(items, &given, &fourier, &err) != PK_OK) {
            cli_error(a->cmd, "--clusters: %s", err.msg);
            return CLI_USAGE;
        }
        if (!fo.select || given.pair_cutoff > 0 || given.quad_cutoff > 0)
            spec.pair_cutoff = given.pair_cutoff, spec.quad_cutoff = given.quad_cutoff;
    }
    fourier.gamma = d->gamma; /* the kernel of the long-range term is at the catalog's gamma */
    pk_superlattice sl;
    if (pk_superlattice_init(d->lattice, d->array_n, d->array_m, &sl, &err) != PK_OK ||
        !(an->cs = pk_cluster_set_create_fourier(&sl, &spec, &fourier, &err))) {
        cli_error(a->cmd, "--clusters: %s", err.msg);
        return CLI_USAGE;
    }
    size_t no = pk_cluster_set_n_orbits(an->cs);
    double *f = malloc((d->n * no + 1) * sizeof *f);
    if (!f)
        return CLI_FAILED;
    for (size_t i = 0; i < d->n; i++) {
        int flat = 0;
        if (pk_cluster_features_key(an->cs, d->key[i], &f[i * no], &flat, &err) != PK_OK || flat) {
            cli_error(a->cmd, "--clusters: minimum %zu (%s): %s", d->minimum[i], d->key[i],
                      flat ? "has flat impurities" : err.msg);
            free(f);
            return CLI_USAGE;
        }
    }
    int rc = pk_cluster_fit_run(d->n, no, f, d->e, d->w, &fo, &an->cf, &err);
    free(f);
    if (rc != PK_OK) {
        cli_error(a->cmd, "--clusters: %s", err.msg);
        return rc == PK_EINVAL ? CLI_USAGE : CLI_FAILED;
    }
    an->n_cpred =
        pk_cluster_ground_states(an->cs, &an->cf, (size_t)a->max_sites, an->cpred, 8, &err);
    if (an->n_cpred < 0) {
        cli_error(a->cmd, "%s", err.msg);
        return CLI_FAILED;
    }
    return CLI_OK;
}

static int analyse(const fit_args *a, const char *path, analysis *an)
{
    pk_err err;
    memset(an, 0, sizeof *an);
    if (cli_catalog_probe(a->cmd, path) != CLI_OK)
        return CLI_USAGE;
    an->cat = pk_catalog_open_read(path, &err);
    if (!an->cat) {
        cli_error(a->cmd, "%s", err.msg);
        return CLI_USAGE; /* missing, unreadable or damaged input (docs/robustness.md) */
    }
    if (pk_ising_data_from_catalog(an->cat, &a->io, &an->d, &err) != PK_OK) {
        cli_error(a->cmd, "%s", err.msg);
        return CLI_USAGE;
    }
    size_t n = an->d.n;
    an->res = calloc(n + 1, sizeof *an->res);
    an->loo = calloc(n + 1, sizeof *an->loo);
    an->outlier = calloc(n + 1, sizeof *an->outlier);
    if (!an->res || !an->loo || !an->outlier)
        return CLI_FAILED;
    for (size_t i = 1; i < n; i++)
        if (an->d.e[i] < an->d.e[an->lowest])
            an->lowest = i;
    an->runner_up = -1;
    for (size_t i = 0; i < n; i++)
        if (i != an->lowest && (an->runner_up < 0 || an->d.e[i] < an->d.e[an->runner_up]))
            an->runner_up = (long)i;
    if (a->clusters) {
        if (n < 2) {
            cli_error(a->cmd,
                      "--clusters: %s has %zu usable minima; a cluster fit needs more minima than "
                      "parameters (at least 3)",
                      path, n);
            return CLI_USAGE;
        }
        an->spec = a->clusters;
        int rc = analyse_clusters(a, an);
        if (rc != CLI_OK)
            return rc;
    }
    if (n == 0) {
        snprintf(an->fit_msg, sizeof an->fit_msg, "no usable minima");
        return CLI_OK;
    }
    if (pk_ising_fit(&an->d, &an->fit, an->res, an->loo, an->outlier, &err) != PK_OK) {
        snprintf(an->fit_msg, sizeof an->fit_msg, "%s", err.msg);
        return CLI_OK;
    }
    an->fitted = 1;
    if (an->fit.rank < an->fit.n_params)
        snprintf(an->fit_msg, sizeof an->fit_msg,
                 "design of rank %zu < %zu parameters: couplings not all determined (minimum-norm "
                 "solution); add minima or use fewer shells",
                 an->fit.rank, an->fit.n_params);
    an->n_pred = pk_ising_ground_states(an->d.lattice, an->d.array_n, an->d.array_m, &an->fit,
                                        (size_t)a->max_sites, an->pred, 8, &err);
    if (an->n_pred < 0) {
        cli_error(a->cmd, "%s", err.msg);
        return CLI_FAILED;
    }
    return CLI_OK;
}

static const char *name_of(const analysis *an, size_t row)
{
    const char *s =
        pk_ising_state_name(an->d.lattice, an->d.array_n, an->d.array_m, an->d.key[row]);
    return s ? s : "";
}

static int agree(const analysis *an)
{
    return an->fitted && an->n_pred > 0 && an->d.n > 0 &&
           strcmp(an->pred[0].key, an->d.key[an->lowest]) == 0;
}

static double relaxed_gap(const analysis *an)
{
    return an->runner_up >= 0 ? an->d.e[an->runner_up] - an->d.e[an->lowest] : NAN;
}

static void print_clusters(const analysis *an)
{
    const pk_cluster_fit *f = &an->cf;
    printf("  cluster expansion: %zu of %zu candidate orbits, E0 = %.10g +- %.2g\n", f->n_selected,
           f->n_orbits, f->e0, f->e0_err);
    for (size_t k = 0; k < f->n_selected; k++) {
        const pk_cluster_orbit *o = pk_cluster_set_orbit(an->cs, f->orbit[k]);
        printf("    %-6s d = %.4f  m = %zu  J = %+.6e +- %.2e\n", o->name, o->diameter,
               o->multiplicity, f->eci[k], f->eci_err[k]);
    }
    double gap = relaxed_gap(an);
    printf("    RMS residual %.3e, CV (leave-one-out) RMSE %.3e per impurity, condition %.3g\n",
           f->rms_residual, f->cv_rmse, f->condition);
    printf("    gap between the two lowest relaxed minima %.3e: CV RMSE is %s it (ratio %.3g)\n",
           gap, f->cv_rmse < gap ? "below" : "NOT below", f->cv_rmse / gap);
    if (an->n_cpred > 0)
        printf("    predicted ground state: %s %s (E/M = %.10g); lowest relaxed: %s\n",
               an->cpred[0].name[0] ? an->cpred[0].name : "pattern", an->cpred[0].key,
               an->cpred[0].e_pred,
               strcmp(an->cpred[0].key, an->d.key[an->lowest]) == 0 ? "the same" : "DIFFERENT");
}

static void print_text(const analysis *an, const char *path)
{
    const pk_ising_data *d = &an->d;
    printf("%s: %s (%ld,%ld), eps %g, gamma %.6g: %zu minima fitted, %zu left out\n", path,
           pk_lattice_name(d->lattice), d->array_n, d->array_m, d->eps, d->gamma, d->n,
           d->n_excluded);
    if (!an->fitted) {
        printf("  no fit: %s\n", an->fit_msg);
        return;
    }
    const pk_fit_result *f = &an->fit;
    if (d->e_flat != 0.0)
        printf("  energies from the flat state (E_flat/M = %.12g)\n", d->e_flat);
    printf("  E0 = %.10g +- %.2g\n", f->coef[0], f->stderr_[0]);
    for (size_t s = 1; s < f->n_params; s++)
        printf("  J%zu = %+.6e +- %.2e  (%s)\n", s, f->coef[s], f->stderr_[s],
               f->coef[s] > 0 ? "antiferromagnetic" : "ferromagnetic");
    printf("  RMS residual %.3e, leave-one-out RMS %.3e, condition %.3g, rank %zu/%zu, %zu "
           "outliers\n",
           f->rms_residual, f->loo_rms, f->condition, f->rank, f->n_params, f->n_outliers);
    if (an->fit_msg[0])
        printf("  note: %s\n", an->fit_msg);
    for (size_t i = 0; i < d->n; i++)
        if (an->outlier[i])
            printf("  outlier: %s (residual %.3e, LOO %.3e)\n", d->key[i], an->res[i], an->loo[i]);
    if (an->n_pred > 0)
        printf("  predicted ground state: %s %s (E/M = %.10g); runner-up %s %s (+%.3e)\n",
               an->pred[0].name[0] ? an->pred[0].name : "pattern", an->pred[0].key,
               an->pred[0].e_pred,
               an->n_pred > 1 ? (an->pred[1].name[0] ? an->pred[1].name : "pattern") : "-",
               an->n_pred > 1 ? an->pred[1].key : "",
               an->n_pred > 1 ? an->pred[1].e_pred - an->pred[0].e_pred : 0.0);
    printf("  lowest relaxed minimum: %s %s (E/M = %.10g)\n",
           name_of(an, an->lowest)[0] ? name_of(an, an->lowest) : "pattern", d->key[an->lowest],
           d->e[an->lowest]);
    printf("  %s\n", agree(an) ? "the fitted model's ground state is the lowest relaxed minimum"
                               : "DISAGREEMENT: the fitted model's ground state is not the lowest "
                                 "relaxed minimum (it may lie outside the relaxed set)");
    if (an->cs)
        print_clusters(an);
}

static void json_state(cli_json *j, const char *key, const char *k, const char *name, double e)
{
    cli_json_open(j, key, '{');
    cli_json_str(j, "key", k);
    cli_json_str(j, "name", name);
    cli_json_num(j, "energy_per_impurity", e);
    cli_json_close(j);
}

static void json_clusters(cli_json *j, const analysis *an)
{
    const pk_cluster_fit *f = &an->cf;
    cli_json_str(j, "cluster_spec", an->spec);
    cli_json_num(j, "cv_rmse", f->cv_rmse);
    cli_json_num(j, "cluster_rms_residual", f->rms_residual);
    cli_json_num(j, "cluster_condition", f->condition);
    cli_json_int(j, "n_candidate_clusters", (long)f->n_orbits);
    cli_json_num(j, "e0", f->e0);
    cli_json_num(j, "e0_err", f->e0_err);
    cli_json_open(j, "clusters", '[');
    for (size_t k = 0; k < f->n_selected; k++) {
        const pk_cluster_orbit *o = pk_cluster_set_orbit(an->cs, f->orbit[k]);
        cli_json_open(j, NULL, '{');
        cli_json_str(j, "name", o->name);
        cli_json_int(j, "n_body", (long)o->n_body);
        cli_json_num(j, "diameter", o->diameter);
        cli_json_int(j, "multiplicity", (long)o->multiplicity);
        if (o->is_fourier) {
            cli_json_str(j, "kind", "fourier");
            cli_json_int(j, "fourier_n", pk_cluster_set_fourier_n(an->cs));
            cli_json_num(j, "fourier_gamma", an->d.gamma);
        }
        cli_json_open(j, "points", '[');
        for (size_t b = 0; !o->is_fourier && b < o->n_body; b++) {
            cli_json_open(j, NULL, '[');
            cli_json_elem_int(j, o->points[b][0]);
            cli_json_elem_int(j, o->points[b][1]);
            cli_json_close(j);
        }
        cli_json_close(j);
        cli_json_num(j, "eci", f->eci[k]);
        cli_json_num(j, "eci_err", f->eci_err[k]);
        cli_json_close(j);
    }
    cli_json_close(j);
    if (an->n_cpred > 0) {
        cli_json_str(j, "predicted_ground_state", an->cpred[0].key);
        cli_json_str(j, "predicted_ground_state_name", an->cpred[0].name);
        cli_json_num(j, "predicted_energy", an->cpred[0].e_pred);
        if (an->n_cpred > 1)
            json_state(j, "predicted_runner_up", an->cpred[1].key, an->cpred[1].name,
                       an->cpred[1].e_pred);
    }
    json_state(j, "lowest_relaxed", an->d.key[an->lowest], name_of(an, an->lowest),
               an->d.e[an->lowest]);
    if (an->runner_up >= 0)
        json_state(j, "runner_up_relaxed", an->d.key[an->runner_up],
                   name_of(an, (size_t)an->runner_up), an->d.e[an->runner_up]);
    cli_json_num(j, "relaxed_gap", relaxed_gap(an));
    cli_json_bool(j, "cv_below_gap", f->cv_rmse < relaxed_gap(an));
    cli_json_bool(j, "cluster_agree",
                  an->n_cpred > 0 && strcmp(an->cpred[0].key, an->d.key[an->lowest]) == 0);
}

static void json_analysis(cli_json *j, const analysis *an, const char *path)
{
    const pk_ising_data *d = &an->d;
    cli_json_str(j, "catalog", path);
    cli_json_str(j, "lattice", pk_lattice_name(d->lattice));
    cli_json_ints(j, "array", (long[]){d->array_n, d->array_m}, 2);
    cli_json_num(j, "eps", d->eps);
    cli_json_num(j, "gamma", d->gamma);
    cli_json_int(j, "n_fitted", (long)d->n);
    cli_json_int(j, "n_excluded", (long)d->n_excluded);
    cli_json_bool(j, "fitted", an->fitted);
    cli_json_num(j, "e_flat", d->e_flat);
    if (an->fitted) {
        cli_json_open(j, "couplings", '[');
        for (size_t s = 0; s < an->fit.n_params; s++) {
            cli_json_open(j, NULL, '{');
            char nm[8];
            snprintf(nm, sizeof nm, s ? "J%zu" : "E0", s);
            cli_json_str(j, "name", nm);
            cli_json_num(j, "value", an->fit.coef[s]);
            cli_json_num(j, "stderr", an->fit.stderr_[s]);
            cli_json_close(j);
        }
        cli_json_close(j);
        cli_json_num(j, "rms_residual", an->fit.rms_residual);
        cli_json_num(j, "loo_rms", an->fit.loo_rms);
        cli_json_num(j, "condition", an->fit.condition);
        cli_json_int(j, "rank", (long)an->fit.rank);
        cli_json_int(j, "n_outliers", (long)an->fit.n_outliers);
        if (an->n_pred > 0) {
            /* with --clusters the predicted_* keys are the cluster expansion's (below) */
            const char *pre = an->cs ? "ising_" : "";
            char k1[64], k2[64], k3[64];
            snprintf(k1, sizeof k1, "%spredicted_ground_state", pre);
            snprintf(k2, sizeof k2, "%spredicted_ground_state_name", pre);
            snprintf(k3, sizeof k3, "%spredicted_energy", pre);
            cli_json_str(j, k1, an->pred[0].key);
            cli_json_str(j, k2, an->pred[0].name);
            cli_json_num(j, k3, an->pred[0].e_pred);
        }
    } else {
        cli_json_str(j, "fit_error", an->fit_msg);
    }
    if (d->n) {
        cli_json_str(j, "lowest_minimum", d->key[an->lowest]);
        cli_json_str(j, "lowest_minimum_name", name_of(an, an->lowest));
        cli_json_num(j, "lowest_energy", d->e[an->lowest]);
    }
    cli_json_bool(j, "agree", agree(an));
    if (an->cs)
        json_clusters(j, an);
}

int cmd_fit(int argc, char **argv)
{
    cli_progress pg;
    cli_progress_init(&pg, "fit");
    fit_args a = {"fit", pk_ising_opts_default(), 12, 0, 0, NULL, NULL, &pg};
    int first, rc = parse(&a, argc, argv, 0, &first);
    if (rc != CLI_OK)
        return cli_exit_code(rc);
    if ((rc = cli_progress_start(&pg)) != CLI_OK)
        return rc;
    size_t n_cat = (size_t)(argc - first);
    cli_json j;
    if (a.json) {
        cli_json_begin(&j, stdout);
        cli_json_open(&j, "fits", '[');
    }
    if (a.csv) {
        printf("catalog,gamma,eps,n_fitted,E0");
        for (size_t s = 1; s <= a.io.n_shells; s++)
            printf(",J%zu,J%zu_err", s, s);
        printf(",rms,loo_rms,predicted,lowest,agree\n");
    }
    int worst = CLI_OK;
    for (int i = first; i < argc; i++) {
        analysis an;
        /* json lines only: fit printed no progress before --progress */
        cli_progress_count(&pg, (size_t)(i - first), n_cat);
        cli_progress_step(&pg, argv[i], a.clusters ? "fitting with clusters" : "fitting", NULL);
        int r = analyse(&a, argv[i], &an);
        cli_progress_count(&pg, (size_t)(i - first + 1), n_cat);
        cli_progress_step(&pg, argv[i],
                          r != CLI_OK ? "failed"
                          : an.fitted ? "fitted"
                                      : "not fitted",
                          NULL);
        if (r != CLI_OK) {
            worst = r;
            analysis_free(&an);
            continue;
        }
        if (a.json) {
            cli_json_open(&j, NULL, '{');
            json_analysis(&j, &an, argv[i]);
            cli_json_close(&j);
        } else if (a.csv) {
            printf("\"%s\",%.10g,%.6g,%zu,%.12g", argv[i], an.d.gamma, an.d.eps, an.d.n,
                   an.fitted ? an.fit.coef[0] : NAN);
            for (size_t s = 1; s <= a.io.n_shells; s++)
                printf(",%.6e,%.2e", an.fitted ? an.fit.coef[s] : NAN,
                       an.fitted ? an.fit.stderr_[s] : NAN);
            /* keys contain commas: quoted */
            printf(",%.3e,%.3e,\"%s\",\"%s\",%d\n", an.fitted ? an.fit.rms_residual : NAN,
                   an.fitted ? an.fit.loo_rms : NAN, an.n_pred > 0 ? an.pred[0].key : "",
                   an.d.n ? an.d.key[an.lowest] : "", agree(&an));
        } else {
            print_text(&an, argv[i]);
        }
        if (!an.fitted && worst == CLI_OK)
            worst = CLI_FAILED;
        analysis_free(&an);
    }
    if (a.json)
        cli_json_end(&j);
    return cli_progress_end(&pg, worst);
}

/* -- report -- */

static void report_md(FILE *f, const analysis *an, const char *path)
{
    const pk_catalog_params *p = pk_catalog_get_params(an->cat);
    const pk_ising_data *d = &an->d;
    fprintf(f, "# Catalog report: `%s`\n\n", path);
    fprintf(f, "| parameter | value |\n|---|---|\n");
    fprintf(f, "| run | %s (pucker %s) |\n", p->run_kind, pk_catalog_writer_version(an->cat));
    fprintf(f, "| lattice, array | %s, (%ld,%ld) |\n", pk_lattice_name(p->lattice), p->array_n,
            p->array_m);
    fprintf(f, "| eps, k, kappa_tilde | %g, %g, %.10g |\n", p->eps, p->k, p->kappa_tilde);
    fprintf(f, "| gamma | %.6g (%s Omega0) |\n", p->gamma, pk_omega0_name(p->omega0));
    fprintf(f, "| relaxation | %s, max gradient < %g, budget %ld evaluations, dz %g |\n",
            p->methods, p->grad_tol, p->max_evals, p->dz);
    fprintf(f, "| settings | %s |\n", p->settings);
    fprintf(f, "| records, minima, failures | %zu, %zu, %zu |\n\n", pk_catalog_n_records(an->cat),
            pk_catalog_n_minima(an->cat), pk_catalog_n_failures(an->cat));

    /* lowest minima, from all minima (not only fitted ones) */
    size_t nm = pk_catalog_n_minima(an->cat);
    size_t *order = malloc((nm + 1) * sizeof *order);
    double *e = malloc((nm + 1) * sizeof *e);
    if (!order || !e) {
        free(order);
        free(e);
        return;
    }
    for (size_t i = 0; i < nm; i++) {
        pk_catalog_minimum mn;
        pk_catalog_get_minimum(an->cat, i, &mn, NULL);
        order[i] = i;
        e[i] = mn.energy_per_impurity;
    }
    for (size_t i = 1; i < nm; i++) /* insertion sort by energy */
        for (size_t k = i; k > 0 && e[order[k]] < e[order[k - 1]]; k--) {
            size_t t = order[k];
            order[k] = order[k - 1];
            order[k - 1] = t;
        }
    size_t show = nm < 20 ? nm : 20;
    fprintf(f, "## Lowest minima (%zu of %zu)\n\n", show, nm);
    fprintf(f,
            "| # | state | key | E/M − lowest | RMS height | Hessian | reached | flipped starts |\n"
            "|---|---|---|---|---|---|---|---|\n");
    for (size_t t = 0; t < show; t++) {
        pk_catalog_minimum mn;
        pk_catalog_entry en;
        pk_catalog_get_minimum(an->cat, order[t], &mn, NULL);
        pk_catalog_get_record(an->cat, mn.record, &en, NULL);
        const char *nmn = pk_ising_state_name(p->lattice, p->array_n, p->array_m, en.final_key);
        size_t recs[256], nr = pk_catalog_minimum_records(an->cat, order[t], recs, 256), flips = 0;
        for (size_t r = 0; r < nr && r < 256; r++) {
            pk_catalog_entry er;
            pk_catalog_get_record(an->cat, recs[r], &er, NULL);
            /* a start is the canonical key of its initial pattern: a different final key is a
             * start whose spins flipped into this state */
            if (er.final_key && er.start_key && strcmp(er.start_key, er.final_key) != 0)
                flips++;
        }
        fprintf(f, "| %zu | %s | `%s` | %.4e | %.4f | %s | %zu | %zu |\n", t + 1, nmn ? nmn : "",
                en.final_key, e[order[t]] - e[order[0]], en.rms_height,
                mn.is_minimum == 1   ? "minimum"
                : mn.is_minimum == 0 ? "saddle"
                                     : "unchecked",
                mn.n_reached, flips);
    }
    free(order);
    free(e);
    fprintf(f, "\n## Fitted Ising couplings\n\n");
    if (!an->fitted) {
        fprintf(f, "No fit: %s.\n", an->fit_msg);
        return;
    }
    const pk_fit_result *fr = &an->fit;
    fprintf(f,
            "E/M = E0 + Σ_s J_s φ_s over %zu minima (%zu left out: unproved or with flat "
            "impurities); J > 0 is antiferromagnetic.\n\n",
            d->n, d->n_excluded);
    fprintf(f, "| coupling | value | standard error |\n|---|---|---|\n");
    for (size_t s = 0; s < fr->n_params; s++) {
        char name[8];
        snprintf(name, sizeof name, s ? "J%zu" : "E0", s);
        fprintf(f, "| %s | %.6e | %.2e |\n", name, fr->coef[s], fr->stderr_[s]);
    }
    fprintf(f,
            "\nRMS residual %.3e, leave-one-out RMS %.3e, condition number %.3g, rank %zu of "
            "%zu, %zu outliers.\n",
            fr->rms_residual, fr->loo_rms, fr->condition, fr->rank, fr->n_params, fr->n_outliers);
    if (an->fit_msg[0])
        fprintf(f, "\nNote: %s.\n", an->fit_msg);
    fprintf(f, "\n## Ground state\n\n");
    if (an->n_pred > 0)
        fprintf(f,
                "- predicted by the fitted model (all patterns up to the search size and the "
                "named states): %s `%s`, E/M = %.10g\n",
                an->pred[0].name[0] ? an->pred[0].name : "pattern", an->pred[0].key,
                an->pred[0].e_pred);
    fprintf(f, "- lowest relaxed minimum: %s `%s`, E/M = %.10g\n",
            name_of(an, an->lowest)[0] ? name_of(an, an->lowest) : "pattern", d->key[an->lowest],
            d->e[an->lowest]);
    fprintf(f, "- %s\n",
            agree(an) ? "they agree"
                      : "**they disagree** (reported, not resolved: the predicted "
                        "state may not have been relaxed, or pairwise couplings do "
                        "not describe the array well enough)");
}

int cmd_report(int argc, char **argv)
{
    fit_args a = {"report", pk_ising_opts_default(), 12, 0, 0, NULL, NULL, NULL};
    int first, rc = parse(&a, argc, argv, 1, &first);
    if (rc != CLI_OK)
        return cli_exit_code(rc);
    analysis an;
    rc = analyse(&a, argv[first], &an);
    if (rc != CLI_OK) {
        analysis_free(&an);
        return rc;
    }
    if (a.json) {
        cli_json j;
        cli_json_begin(&j, stdout);
        json_analysis(&j, &an, argv[first]);
        cli_json_end(&j);
    } else {
        FILE *f = stdout;
        if (a.out && !(f = fopen(a.out, "w"))) {
            cli_error(a.cmd, "cannot write '%s'", a.out);
            analysis_free(&an);
            return CLI_FAILED;
        }
        report_md(f, &an, argv[first]);
        if (f != stdout && fclose(f) != 0) {
            cli_error(a.cmd, "write error on '%s'", a.out);
            rc = CLI_FAILED;
        }
    }
    analysis_free(&an);
    return rc;
}
