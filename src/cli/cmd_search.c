/* pucker search: basin hopping in spin space for the lowest relaxed state of an impurity array on
 * one large periodic cell (search.h, docs/ground-state.md): the flags are parsed and checked
 * here, the search runs in the library, and the lowest proved minimum is printed (or --json). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "pucker/search.h"

typedef struct {
    const char *cmd;
    cli_model_opts mo;
    pk_search_opts so;
    const char *catalog, *train, *start, *clusters;
    int resume, replace, quiet, json, no_model;
    long budget, batch, seed;
} search_args;

static const cli_spec search_help = {
    .before = "usage: pucker search --array n,m (--hex R | --square R | --cell ...) [options]\n\n"
              "Basin hopping in spin space on the relaxed membrane: from the current spin\n"
              "pattern of the cell, propose new ones (single flips, flipped row segments and\n"
              "blocks, and states of a cluster expansion refitted to the minima found: Metropolis\n"
              "on the model, its lowest periodic patterns, its annealed state), relax each from\n"
              "the flat sheet with the impurities displaced by dz, prove it a minimum with the\n"
              "Hessian and store it in the catalog; the Metropolis rule at --T on the relaxed\n"
              "cell energy picks the next current state. Prints the lowest proved minimum.\n"
              "Deterministic for a seed and any --threads; --resume replays the catalog's\n"
              "relaxations and continues the same run (a larger --budget extends it).\n\n",
    .after = "\nexit status: 0 a minimum was found, 1 the run failed or found no proved minimum,\n"
             "2 bad usage or input (a cell that is not a supercell of the array, --budget 0,\n"
             "a --train catalog without minima or of another array).\n"};

static int parse_args(search_args *a, int argc, char **argv)
{
    cli_relax_flags rf;
    cli_relax_flags_init(&rf, &a->so.relax);
    cli_opt table[] = {
        {.kind = CLI_INCLUDE, .sub = a->mo.table},
        {.kind = CLI_INCLUDE, .sub = rf.table},
        {.kind = CLI_SECTION, .help = "Search:"},
        {"budget", CLI_INT, CLI_DEST(a->budget), CLI_CLOSED, CLI_CLOSED, 1, 100000000, .arg = "N",
         .note = "the number of relaxations",
         .help = "relaxations in all (replayed ones of --resume included; default 200)"},
        {"seed", CLI_INT, CLI_DEST(a->seed), CLI_CLOSED, CLI_CLOSED, 0, 2147483647, .arg = "S",
         .help = "random seed (default 1)"},
        {"T", CLI_DOUBLE, CLI_DEST(a->so.temperature), CLI_CLOSED, 0, 0.0, 0, .arg = "T",
         .help = "Metropolis temperature on the relaxed cell energy, k*a0^2\n"
                 "(default 1e-4; 0: accept only states that are not higher)"},
        {"batch", CLI_INT, CLI_DEST(a->batch), CLI_CLOSED, CLI_CLOSED, 1, 64, .arg = "B",
         .help = "proposals relaxed together from one current state (default 2)"},
        {"start", CLI_STRING, CLI_DEST(a->start), .arg = "P",
         .help = "initial pattern (a state name, a canonical key or one sign per\n"
                 "impurity; default random signs from the seed)"},
        CLI_ON("named", a->so.named,
               "propose the named states that fit the cell first (pucker patterns)"),
        {"dz", CLI_DOUBLE, CLI_DEST(a->so.dz), .arg = "D",
         .help = "initial displacement of the impurities (default 0.1)"},
        {"threads", CLI_INT, CLI_DEST(a->so.n_threads), CLI_CLOSED, CLI_CLOSED, 1, 64, .arg = "N",
         .help = "relaxations in parallel (default 1; the results do not depend on it)"},
        {.kind = CLI_SECTION, .help = "Cluster model (docs/cluster.md):"},
        CLI_ON("no-model", a->no_model, "no model proposals (flips and moves only)"),
        {"clusters", CLI_STRING, CLI_DEST(a->clusters), .arg = "SPEC",
         .help = "candidate clusters of the model, pairs=R[,quads=R][,fourier[=N]]\n"
                 "(default pairs=4,quads=2; selected by leave-one-out; fourier: the\n"
                 "long-range term at the search's gamma)"},
        {"model-min", CLI_INT, CLI_DEST(a->so.model_min), CLI_CLOSED, CLI_CLOSED, 3, 100000,
         .arg = "N", .help = "minima before the first fit (default 12)"},
        {"train", CLI_STRING, CLI_DEST(a->train), .arg = "FILE.h5",
         .help = "also fit the model to the proved minima of this catalog (e.g. an\n"
                 "enumeration of the same array and parameters)"},
        {.kind = CLI_SECTION, .help = "Output:"},
        {"catalog", CLI_STRING, CLI_DEST(a->catalog), .arg = "FILE.h5",
         .help = "store every relaxation (an existing file is refused unless\n"
                 "--resume or --replace)"},
        CLI_ON("resume", a->resume, "continue the search of --catalog (same parameters)"),
        CLI_ON("replace", a->replace, "overwrite an existing catalog"),
        CLI_ON("json", a->json, "one JSON object on stdout"),
        CLI_ON("quiet", a->quiet, "no progress lines on stderr"),
        {0},
    };
    int rc = cli_parse(a->cmd, table, argc, argv, &search_help, NULL);
    if (rc != CLI_OK)
        return rc;
    if (a->mo.imp.kind != PK_IMP_ARRAY) {
        cli_error(a->cmd, "give the impurity superlattice with --array n,m");
        return CLI_USAGE;
    }
    if (!a->mo.has_cell) {
        cli_error(a->cmd, "give the search cell with --hex R, --square R or --cell");
        return CLI_USAGE;
    }
    if ((a->resume || a->replace) && !a->catalog) {
        cli_error(a->cmd, "--%s needs --catalog FILE.h5", a->resume ? "resume" : "replace");
        return CLI_USAGE;
    }
    if (a->resume && a->replace) {
        cli_error(a->cmd, "--resume and --replace exclude each other");
        return CLI_USAGE;
    }
    if (!(a->so.dz != 0.0)) {
        cli_error(a->cmd, "--dz must not be 0 (the patterns would start flat)");
        return CLI_USAGE;
    }
    return CLI_OK;
}

/* -- progress -- */

typedef struct {
    const char *cmd;
    double t0;
    size_t done0; /* relaxations before this run's first new one (replayed ones) */
    int quiet;
} progress_state;

static void progress(size_t done, size_t total, double best, const char *what, void *data)
{
    progress_state *ps = data;
    if (ps->quiet)
        return;
    double rate, eta;
    cli_rate(ps->t0, done, total, &rate, &eta);
    fprintf(stderr, "pucker %s: [%zu/%zu] best %.12g: %.200s (%.2f relaxations/s, ETA %.0f s)\n",
            ps->cmd, done, total, best, what, rate, eta);
}

/* -- training data -- */

static int load_training(search_args *a, pk_search *s)
{
    pk_err err;
    if (cli_catalog_probe(a->cmd, a->train) != CLI_OK)
        return CLI_USAGE;
    pk_catalog *c = pk_catalog_open_read(a->train, &err);
    if (!c) {
        cli_error(a->cmd, "--train: %s", err.msg);
        return CLI_USAGE; /* a missing or unreadable input is bad input, as in pucker catalog */
    }
    const pk_catalog_params *p = pk_catalog_get_params(c);
    int rc = CLI_OK;
    if (p->lattice != a->so.lattice || p->imp_kind != PK_IMP_ARRAY || p->array_n != a->so.array_n ||
        p->array_m != a->so.array_m || fabs(p->eps - a->so.params.eps) > 1e-12 ||
        fabs(p->k - a->so.params.k) > 1e-12 ||
        fabs(p->kappa_tilde - a->so.params.kappa_tilde) > 1e-12 * a->so.params.kappa_tilde) {
        cli_error(a->cmd,
                  "--train: %s is of another array or other parameters ((%ld,%ld), eps %g, k %g, "
                  "kappa_tilde %.10g; the search has (%ld,%ld), eps %g, k %g, kappa_tilde %.10g)",
                  a->train, p->array_n, p->array_m, p->eps, p->k, p->kappa_tilde, a->so.array_n,
                  a->so.array_m, a->so.params.eps, a->so.params.k, a->so.params.kappa_tilde);
        rc = CLI_USAGE;
    }
    size_t n_min = pk_catalog_n_minima(c), used = 0;
    for (size_t j = 0; rc == CLI_OK && j < n_min; j++) {
        pk_catalog_minimum mn;
        pk_catalog_entry en;
        if (pk_catalog_get_minimum(c, j, &mn, &err) != PK_OK ||
            pk_catalog_get_record(c, mn.record, &en, &err) != PK_OK) {
            cli_error(a->cmd, "--train: %s", err.msg);
            rc = CLI_FAILED;
            break;
        }
        if (mn.is_minimum != 1 || !en.final_key)
            continue;
        if (pk_search_add_training(s, en.final_key, mn.energy_per_impurity, &err) != PK_OK) {
            cli_error(a->cmd, "--train: minimum %zu: %s", j, err.msg);
            rc = CLI_USAGE;
            break;
        }
        used++;
    }
    if (rc == CLI_OK && used == 0) {
        cli_error(a->cmd, "--train: %s has no proved minima", a->train);
        rc = CLI_USAGE;
    }
    if (rc == CLI_OK && !a->quiet)
        cli_info(a->cmd, "model training data: %zu proved minima of %s", used, a->train);
    pk_catalog_destroy(c);
    return rc;
}

/* -- output -- */

/* Indices of the search's minima by energy, lowest first (at most cap). */
static size_t lowest_minima(const pk_search *s, size_t n, size_t *idx, size_t cap)
{
    size_t k = 0;
    for (size_t i = 0; i < n; i++) {
        const char *key;
        double e, ej;
        pk_search_minimum(s, i, &key, &e, NULL);
        size_t pos = k;
        while (pos > 0) {
            pk_search_minimum(s, idx[pos - 1], &key, &ej, NULL);
            if (ej <= e)
                break;
            pos--;
        }
        if (pos >= cap)
            continue;
        size_t end = k < cap ? k : cap - 1;
        memmove(idx + pos + 1, idx + pos, (end - pos) * sizeof *idx);
        idx[pos] = i;
        if (k < cap)
            k++;
    }
    return k;
}

static int report(search_args *a, const pk_search *s, double gamma, size_t n_imp)
{
    pk_search_best b;
    pk_search_stats st;
    pk_search_get_best(s, &b);
    pk_search_get_stats(s, &st);
    size_t idx[10], nl = lowest_minima(s, st.n_minima, idx, 10);
    if (a->json) {
        cli_json j;
        cli_json_begin(&j, stdout);
        cli_json_num(&j, "gamma", gamma);
        cli_json_int(&j, "n_impurities", (long)n_imp);
        cli_json_ints(&j, "cell",
                      (long[]){a->so.cell.a11, a->so.cell.a12, a->so.cell.a21, a->so.cell.a22}, 4);
        cli_json_int(&j, "seed", a->seed);
        cli_json_int(&j, "budget", a->budget);
        cli_json_bool(&j, "found", b.found);
        cli_json_num(&j, "energy", b.energy);
        cli_json_num(&j, "energy_per_impurity", b.energy_per_impurity);
        cli_json_str(&j, "pattern", b.pattern);
        cli_json_str(&j, "key", b.key);
        cli_json_str(&j, "state_name", b.state_name);
        cli_json_int(&j, "found_at", (long)b.found_at);
        cli_json_num(&j, "seconds_to_best", b.seconds_at);
        cli_json_int(&j, "relaxations", (long)st.n_relaxations);
        cli_json_int(&j, "replayed", (long)st.n_replayed);
        cli_json_int(&j, "failed", (long)st.n_failed);
        cli_json_int(&j, "not_minimum", (long)st.n_not_minimum);
        cli_json_int(&j, "steps", (long)st.n_steps);
        cli_json_int(&j, "proposals", (long)st.n_proposals);
        cli_json_int(&j, "repeats", (long)st.n_repeats);
        cli_json_int(&j, "accepted", (long)st.n_accepted);
        cli_json_int(&j, "n_minima", (long)st.n_minima);
        cli_json_int(&j, "model_fits", (long)st.n_fits);
        cli_json_int(&j, "from_model", (long)st.n_from_model);
        cli_json_num(&j, "model_cv_rmse", st.model_cv_rmse);
        pk_cluster_fit fit;
        int has_fit = 0;
        const pk_cluster_set *cs = pk_search_model(s, &fit, &has_fit);
        cli_json_open(&j, "model_clusters", '[');
        for (size_t k = 0; cs && has_fit && k < fit.n_selected; k++)
            cli_json_str(&j, NULL, pk_cluster_set_orbit(cs, fit.orbit[k])->name);
        cli_json_close(&j);
        cli_json_bool(&j, "exhausted", st.exhausted);
        cli_json_num(&j, "seconds", st.seconds);
        cli_json_num(&j, "relaxations_per_accepted",
                     st.n_accepted ? (double)st.n_relaxations / (double)st.n_accepted : NAN);
        cli_json_open(&j, "lowest", '[');
        for (size_t i = 0; i < nl; i++) {
            const char *key;
            double e;
            pk_search_minimum(s, idx[i], &key, &e, NULL);
            cli_json_open(&j, NULL, '{');
            const char *nm = pk_ising_state_name(a->so.lattice, a->so.array_n, a->so.array_m, key);
            cli_json_str(&j, "key", key);
            cli_json_str(&j, "state_name", nm ? nm : "");
            cli_json_num(&j, "energy_per_impurity", e);
            cli_json_close(&j);
        }
        cli_json_close(&j);
        if (cli_json_end(&j) != CLI_OK)
            return CLI_FAILED;
    } else {
        if (b.found) {
            printf("lowest state: %.15g per impurity (%s%s%s)\n", b.energy_per_impurity, b.key,
                   b.state_name[0] ? ", " : "", b.state_name);
            printf("  pattern on the cell: %s\n", b.pattern);
            printf("  found after %zu relaxations, %.1f s\n", b.found_at, b.seconds_at);
        } else
            printf("no proved minimum found\n");
        printf("%zu relaxations (%zu replayed, %zu failed, %zu not minima), %zu proposals (%zu "
               "repeats), %zu accepted, %zu distinct minima, %zu model fits (CV RMSE %.3g), "
               "%.1f s%s\n",
               st.n_relaxations, st.n_replayed, st.n_failed, st.n_not_minimum, st.n_proposals,
               st.n_repeats, st.n_accepted, st.n_minima, st.n_fits, st.model_cv_rmse, st.seconds,
               st.exhausted ? "; ended early: no new start left to propose" : "");
        for (size_t i = 0; i < nl && i < 5; i++) {
            const char *key;
            double e;
            pk_search_minimum(s, idx[i], &key, &e, NULL);
            printf("  %zu. %.15g  %.120s\n", i + 1, e, key);
        }
    }
    return b.found ? CLI_OK : CLI_FAILED;
}

static int run(search_args *a)
{
    pk_err err;
    pk_model *m = cli_model_build(a->cmd, &a->mo);
    if (!m)
        return CLI_USAGE;
    size_t n_imp = pk_model_n_impurities(m);
    pk_model_destroy(m);
    a->so.lattice = a->mo.lattice;
    a->so.array_n = a->mo.imp.n;
    a->so.array_m = a->mo.imp.m;
    a->so.params = (pk_params){a->mo.eps, a->mo.k, cli_model_kappa_tilde(&a->mo)};
    a->so.cell = cli_model_cell(&a->mo);
    a->so.budget = (size_t)a->budget;
    a->so.batch = (size_t)a->batch;
    a->so.seed = (unsigned long)a->seed;
    a->so.start = a->start;
    a->so.use_model = !a->no_model;
    if (a->clusters && pk_cluster_spec_parse_fourier(a->clusters, &a->so.model_spec,
                                                     &a->so.model_fourier, &err) != PK_OK) {
        cli_error(a->cmd, "--clusters: %s", err.msg);
        return CLI_USAGE;
    }
    double gamma = pk_gamma_of(a->so.lattice, a->so.params.eps, a->so.params.k,
                               a->so.params.kappa_tilde, a->mo.omega0);
    if (a->so.model_fourier.enabled)
        a->so.model_fourier.gamma = gamma; /* the term's kernel at the search's gamma, in the
                                              convention its catalog records */
    if (pk_search_opts_check(&a->so, &err) != PK_OK) {
        cli_error(a->cmd, "%s", err.msg);
        return CLI_USAGE;
    }
    pk_catalog *cat = NULL;
    pk_search *s = NULL;
    int rc = CLI_OK;
    if (a->catalog) {
        pk_catalog_params cp = pk_search_catalog_params(&a->so, a->mo.omega0);
        pk_catalog_mode mode = a->resume    ? PK_CATALOG_RESUME
                               : a->replace ? PK_CATALOG_REPLACE
                                            : PK_CATALOG_CREATE;
        if (mode == PK_CATALOG_RESUME && cli_catalog_probe(a->cmd, a->catalog) != CLI_OK)
            return CLI_USAGE;
        if (!(cat = pk_catalog_open(a->catalog, &cp, mode, NULL, &err))) {
            cli_error(a->cmd, "%s", err.msg);
            return err.code == PK_EINVAL ? CLI_USAGE : CLI_FAILED;
        }
    }
    progress_state ps = {a->cmd, cli_wall(), 0, a->quiet};
    a->so.progress = progress;
    a->so.progress_data = &ps;
    if (!(s = pk_search_create(&a->so, cat, &err))) {
        cli_error(a->cmd, "%s", err.msg);
        rc = err.code == PK_EINVAL ? CLI_USAGE : CLI_FAILED;
        goto done;
    }
    if (a->train && (rc = load_training(a, s)) != CLI_OK)
        goto done;
    if (!a->quiet)
        cli_info(a->cmd,
                 "%zu impurities, gamma %.6g (%s Omega0), budget %ld relaxations, seed %ld, T "
                 "%g, %d threads%s%s",
                 n_imp, gamma, pk_omega0_name(a->mo.omega0), a->budget, a->seed, a->so.temperature,
                 a->so.n_threads, a->catalog ? " -> " : "", a->catalog ? a->catalog : "");
    if (pk_search_run(s, &err) != PK_OK) {
        cli_error(a->cmd, "%s%s%s", err.msg, cat ? "; every committed record is in " : "",
                  cat ? a->catalog : "");
        rc = CLI_FAILED;
        pk_catalog_destroy(cat);
        cat = NULL;
        goto done;
    }
    rc = report(a, s, gamma, n_imp);
    if (cat && pk_catalog_close(cat, &err) != PK_OK) {
        cli_error(a->cmd, "%s", err.msg);
        rc = CLI_FAILED;
    }
    cat = NULL;
done:
    pk_search_destroy(s);
    pk_catalog_destroy(cat);
    return rc;
}

int cmd_search(int argc, char **argv)
{
    search_args a;
    memset(&a, 0, sizeof a);
    a.cmd = "search";
    cli_model_opts_init(&a.mo);
    a.mo.imp.kind = PK_IMP_NONE; /* --array is required */
    a.so = pk_search_opts_default();
    a.budget = 200;
    a.batch = 2;
    a.seed = 1;
    int rc = parse_args(&a, argc, argv);
    if (rc == CLI_OK)
        rc = run(&a);
    cli_model_opts_free(&a.mo);
    return cli_exit_code(rc);
}
