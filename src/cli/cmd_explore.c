/* pucker enumerate / pucker candidates: build the work list (every symmetry-inequivalent pattern
 * up to M impurities per cell, or the named candidate states of the lattice), relax each with
 * FIRE and L-BFGS, prove minima with the Hessian, and append everything to an HDF5 catalog
 * (docs/catalog.md), with progress on stderr and --resume after an interruption. */
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cli.h"
#include "pucker/catalog.h"
#include "pucker/explore.h"
#include "pucker/supercell.h"

/* OpenBLAS (under CHOLMOD) runs its own threads; with one relaxation per thread they would
 * oversubscribe the cores (measured: 1.26x throughput from 2 threads instead of 1.86x). The
 * process-wide BLAS policy is the command's decision, so it is set here, not in the library. */
void openblas_set_num_threads(int n_threads);

enum {
    OPT_CATALOG = CLI_OPT_RELAX_END,
    OPT_RESUME,
    OPT_REPLACE,
    OPT_THREADS,
    OPT_DZ,
    OPT_NO_HESSIAN,
    OPT_POLISH,
    OPT_MAX_IMP,
    OPT_OWN_CELLS,
    OPT_STATES,
    OPT_QUIET,
    OPT_HELP,
};

static const struct option explore_options[] = {
    {"catalog", required_argument, NULL, OPT_CATALOG},
    {"resume", no_argument, NULL, OPT_RESUME},
    {"replace", no_argument, NULL, OPT_REPLACE},
    {"threads", required_argument, NULL, OPT_THREADS},
    {"dz", required_argument, NULL, OPT_DZ},
    {"no-hessian", no_argument, NULL, OPT_NO_HESSIAN},
    {"polish", no_argument, NULL, OPT_POLISH},
    {"max-impurities", required_argument, NULL, OPT_MAX_IMP},
    {"own-cells", no_argument, NULL, OPT_OWN_CELLS},
    {"states", required_argument, NULL, OPT_STATES},
    {"quiet", no_argument, NULL, OPT_QUIET},
    {"help", no_argument, NULL, OPT_HELP},
    {NULL, 0, NULL, 0},
};

static const char explore_help[] =
    "Run:\n"
    "  --catalog FILE.h5      catalog to write (required); an existing file is refused unless\n"
    "                         --resume (same parameters: continue, skipping what is done) or\n"
    "                         --replace (overwrite)\n"
    "  --method fire|lbfgs|both  relaxers (default both; the catalog keeps both verdicts and\n"
    "                         flags disagreements)\n"
    "  --threads N            relaxations in parallel (default 2)\n"
    "  --dz D                 initial displacement of the impurities (default 0.1)\n"
    "  --no-hessian           skip the local-minimum proof (CHOLMOD)\n"
    "  --polish               Newton-polish each converged state before the proof\n"
    "  --quiet                no progress lines on stderr\n";

typedef struct {
    const char *cmd;
    int is_enumerate;
    cli_model_opts mo;
    pk_explore_opts eo;
    const char *catalog, *states;
    int resume, replace, quiet, own_cells;
    long max_imp;
} explore_args;

static void usage(const explore_args *a)
{
    if (a->is_enumerate)
        printf("usage: pucker enumerate --array n,m --catalog FILE.h5 [options]\n\n"
               "Relax every symmetry-inequivalent periodic spin pattern with up to M impurities\n"
               "per cell (each in its minimal supercell; docs/spins.md), prove each result a\n"
               "local minimum, and store every run in the catalog. Prints the pattern counts\n"
               "before and after reduction.\n\n"
               "  --max-impurities M     largest cell, impurities (default 8, at most 16)\n\n");
    else
        printf("usage: pucker candidates --array n,m --catalog FILE.h5 [--hex R | --square R |"
               " --cell ...] [options]\n\n"
               "Relax the named candidate states of the lattice (tri: the seven J1-J3 ground\n"
               "states of Tanaka; square: ferro, checkerboard, striped and the other J1-J3\n"
               "states), on the given domain where they fit it, else in their own period cell.\n\n"
               "  --states a,b,...       only these states (default all)\n"
               "  --own-cells            run every state in its own period cell\n\n");
    printf("%s\n%s\n%s", cli_model_help, cli_relax_help, explore_help);
}

static int parse_args(explore_args *a, int argc, char **argv)
{
    struct option opts[80], tmp[80];
    cli_options_join(tmp, 80, cli_model_options, cli_relax_options);
    cli_options_join(opts, 80, tmp, explore_options);
    optind = 1;
    opterr = 0;
    int c;
    long v;
    while ((c = getopt_long(argc, argv, ":", opts, NULL)) != -1) {
        if (c == OPT_HELP) {
            usage(a);
            return -1;
        }
        if (c == '?' || c == ':') {
            cli_option_error(a->cmd, c, argv[optind - 1]);
            return CLI_USAGE;
        }
        if (c == CLI_OPT_METHOD) {
            if (strcmp(optarg, "both") == 0)
                a->eo.methods = PK_EXPLORE_FIRE | PK_EXPLORE_LBFGS;
            else if (strcmp(optarg, "fire") == 0)
                a->eo.methods = PK_EXPLORE_FIRE;
            else if (strcmp(optarg, "lbfgs") == 0)
                a->eo.methods = PK_EXPLORE_LBFGS;
            else {
                cli_error(a->cmd, "--method: expected fire, lbfgs or both, got '%s'", optarg);
                return CLI_USAGE;
            }
            continue;
        }
        int r = cli_model_opt(a->cmd, &a->mo, c, optarg);
        if (r == -1)
            r = cli_relax_opt(a->cmd, &a->eo.relax, c, optarg);
        if (r == -1) {
            r = CLI_OK;
            switch (c) {
            case OPT_CATALOG:
                a->catalog = optarg;
                break;
            case OPT_RESUME:
                a->resume = 1;
                break;
            case OPT_REPLACE:
                a->replace = 1;
                break;
            case OPT_THREADS:
                r = cli_parse_long(a->cmd, "--threads", optarg, 1, 64, &v);
                a->eo.n_threads = (int)v;
                break;
            case OPT_DZ:
                r = cli_parse_double(a->cmd, "--dz", optarg, &a->eo.dz);
                if (r == CLI_OK && !(a->eo.dz != 0.0)) {
                    cli_error(a->cmd, "--dz must not be 0 (the patterns would start flat)");
                    r = CLI_USAGE;
                }
                break;
            case OPT_NO_HESSIAN:
                a->eo.check_hessian = 0;
                break;
            case OPT_POLISH:
                a->eo.polish = 1;
                break;
            case OPT_MAX_IMP:
                if (!a->is_enumerate) {
                    cli_error(a->cmd, "--max-impurities belongs to pucker enumerate");
                    return CLI_USAGE;
                }
                r = cli_parse_long(a->cmd, "--max-impurities", optarg, 1, 16, &a->max_imp);
                break;
            case OPT_OWN_CELLS:
                a->own_cells = 1;
                break;
            case OPT_STATES:
                a->states = optarg;
                break;
            case OPT_QUIET:
                a->quiet = 1;
                break;
            default:
                cli_error(a->cmd, "option '%s' does not apply here", argv[optind - 1]);
                r = CLI_USAGE;
            }
        }
        if (r != CLI_OK)
            return CLI_USAGE;
    }
    if (optind < argc) {
        cli_error(a->cmd, "unexpected argument '%s'", argv[optind]);
        return CLI_USAGE;
    }
    if (!a->catalog) {
        cli_error(a->cmd, "--catalog FILE.h5 is required");
        return CLI_USAGE;
    }
    if (a->resume && a->replace) {
        cli_error(a->cmd, "--resume and --replace exclude each other");
        return CLI_USAGE;
    }
    if (a->mo.imp.kind != PK_IMP_ARRAY) {
        cli_error(a->cmd, "give the impurity superlattice with --array n,m");
        return CLI_USAGE;
    }
    if (a->is_enumerate && a->mo.has_cell) {
        cli_error(a->cmd, "enumerate chooses the cells itself (each pattern's minimal "
                          "supercell): drop --hex/--square/--cell");
        return CLI_USAGE;
    }
    return CLI_OK;
}

/* -- work lists -- */

/* A model for cell c, enlarged k-fold (k <= 3) when c is too thin for the mesh: the pattern's
 * key is laid the same way on the multiple (the explorer does the same at run time). */
static pk_model *model_for_cell(pk_lattice_kind kind, const pk_cell *c, const pk_impurities *imp,
                                const pk_params *p, pk_err *err)
{
    pk_model *m = NULL;
    for (long k = 1; k <= 3 && !m; k++) {
        pk_cell ck = {k * c->a11, k * c->a12, k * c->a21, k * c->a22};
        m = pk_model_create(kind, &ck, imp, p, err);
        if (!m && !strstr(err->msg, "too small"))
            break;
    }
    return m;
}

static int enumerate_items(explore_args *a, pk_work_item **items, size_t *n)
{
    pk_err err;
    pk_superlattice sl;
    if (pk_superlattice_init(a->mo.lattice, a->mo.imp.n, a->mo.imp.m, &sl, &err) != PK_OK) {
        cli_error(a->cmd, "%s", err.msg);
        return CLI_USAGE;
    }
    pk_enum *e = pk_enum_create(&sl, (size_t)a->max_imp, &err);
    if (!e) {
        cli_error(a->cmd, "%s", err.msg);
        return CLI_FAILED;
    }
    if (!a->quiet) {
        cli_info(a->cmd, "patterns of the (%ld,%ld) array, group %s x translations x flip:",
                 a->mo.imp.n, a->mo.imp.m, sl.group);
        for (size_t k = 1; k <= (size_t)a->max_imp; k++) {
            pk_enum_count ct = pk_enum_counts(e, k);
            cli_info(a->cmd, "  N = %2zu: %llu colourings of %zu supercells, %llu primitive, %zu "
                             "unique",
                     k, (unsigned long long)ct.n_colourings, ct.n_hnf,
                     (unsigned long long)ct.n_primitive, ct.n_unique);
        }
    }
    *n = pk_enum_n_patterns(e);
    *items = calloc(*n + 1, sizeof **items);
    if (!*items) {
        pk_enum_destroy(e);
        return CLI_FAILED;
    }
    for (size_t i = 0; i < *n; i++) {
        const pk_pattern *p = pk_enum_pattern(e, i);
        (*items)[i].cell = p->cell;
        snprintf((*items)[i].key, sizeof (*items)[i].key, "%s", p->key);
    }
    pk_enum_destroy(e);
    return CLI_OK;
}

static int wanted(const char *list, const char *name)
{
    if (!list)
        return 1;
    size_t len = strlen(name);
    for (const char *p = list; *p;) {
        const char *q = strchr(p, ',');
        size_t l = q ? (size_t)(q - p) : strlen(p);
        if (l == len && strncmp(p, name, len) == 0)
            return 1;
        if (!q)
            break;
        p = q + 1;
    }
    return 0;
}

static int candidate_items(explore_args *a, pk_work_item **items, size_t *n)
{
    pk_err err;
    size_t ns = pk_spins_n_states(a->mo.lattice);
    if (a->states) /* every requested name must exist */
        for (const char *p = a->states; *p;) {
            char name[48];
            const char *q = strchr(p, ',');
            size_t l = q ? (size_t)(q - p) : strlen(p);
            snprintf(name, sizeof name, "%.*s", (int)(l < 47 ? l : 47), p);
            if (!pk_spins_state_find(a->mo.lattice, name)) {
                cli_error(a->cmd, "--states: '%s' is not a state of the %s lattice (see pucker "
                                  "patterns)",
                          name, pk_lattice_name(a->mo.lattice));
                return CLI_USAGE;
            }
            if (!q)
                break;
            p = q + 1;
        }
    *items = calloc(ns + 1, sizeof **items);
    if (!*items)
        return CLI_FAILED;
    *n = 0;
    pk_impurities imp = {PK_IMP_ARRAY, a->mo.imp.n, a->mo.imp.m, 0, NULL};
    pk_params p = {a->mo.eps, a->mo.k, cli_model_kappa_tilde(&a->mo)};
    for (size_t i = 0; i < ns; i++) {
        const pk_spin_state *st = pk_spins_state(a->mo.lattice, i);
        if (!wanted(a->states, st->name))
            continue;
        pk_work_item *it = &(*items)[*n];
        snprintf(it->name, sizeof it->name, "%s", st->name);
        pk_model *m = NULL;
        signed char spins[1024];
        int fits = 0;
        if (a->mo.has_cell && !a->own_cells) {
            pk_cell dom = a->mo.cell;
            m = pk_model_create(a->mo.lattice, &dom, &imp, &p, &err);
            if (!m) {
                cli_error(a->cmd, "%s", err.msg);
                return CLI_USAGE;
            }
            if (pk_model_n_impurities(m) <= sizeof spins &&
                pk_spins_state_fill(m, st, spins, NULL, &err) == PK_OK) {
                fits = 1;
                it->cell = dom;
            } else if (!a->quiet) {
                cli_info(a->cmd, "%s does not fit the domain; it runs in its own cell", st->name);
            }
        }
        if (!fits) {
            pk_model_destroy(m);
            m = NULL;
            if (pk_spins_state_cell(st, a->mo.imp.n, a->mo.imp.m, &it->cell, &err) != PK_OK ||
                !(m = model_for_cell(a->mo.lattice, &it->cell, &imp, &p, &err)) ||
                pk_spins_state_fill(m, st, spins, NULL, &err) != PK_OK) {
                cli_error(a->cmd, "%s: %s", st->name, err.msg);
                pk_model_destroy(m);
                return CLI_FAILED;
            }
        }
        if (pk_pattern_key(m, spins, it->key, sizeof it->key, &err) != PK_OK) {
            cli_error(a->cmd, "%s: %s", st->name, err.msg);
            pk_model_destroy(m);
            return CLI_FAILED;
        }
        pk_model_destroy(m);
        (*n)++;
    }
    return CLI_OK;
}

/* -- running -- */

typedef struct {
    const char *cmd;
    double t0;
    int quiet;
} progress_state;

static double wall(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void progress(size_t done, size_t total, const char *what, void *data)
{
    progress_state *ps = data;
    if (ps->quiet)
        return;
    double el = wall() - ps->t0, rate = el > 0 ? (double)done / el : 0;
    fprintf(stderr, "pucker %s: [%zu/%zu] %s (%.2f runs/s, ETA %.0f s)\n", ps->cmd, done, total,
            what, rate, rate > 0 ? (double)(total - done) / rate : 0.0);
}

static int run(explore_args *a)
{
    pk_work_item *items = NULL;
    size_t n_items = 0;
    pk_catalog *cat = NULL;
    pk_err err;
    int rc;
    a->eo.lattice = a->mo.lattice;
    a->eo.array_n = a->mo.imp.n;
    a->eo.array_m = a->mo.imp.m;
    a->eo.params = (pk_params){a->mo.eps, a->mo.k, cli_model_kappa_tilde(&a->mo)};
    if (pk_params_check(&a->eo.params, &err) != PK_OK) {
        cli_error(a->cmd, "%s", err.msg);
        return CLI_USAGE;
    }
    rc = a->is_enumerate ? enumerate_items(a, &items, &n_items) : candidate_items(a, &items, &n_items);
    if (rc != CLI_OK)
        goto done;
    char settings[128];
    if (a->is_enumerate)
        snprintf(settings, sizeof settings, "max_impurities=%ld", a->max_imp);
    else {
        pk_cell c = a->mo.cell;
        snprintf(settings, sizeof settings, "domain=%s%ld,%ld,%ld,%ld states=%.40s",
                 a->mo.has_cell && !a->own_cells ? "" : "own:", c.a11, c.a12, c.a21, c.a22,
                 a->states ? a->states : "all");
    }
    pk_catalog_params cp =
        pk_explore_catalog_params(&a->eo, a->is_enumerate ? "enumerate" : "candidates", settings,
                                  a->mo.omega0);
    pk_catalog_mode mode = a->resume ? PK_CATALOG_RESUME : a->replace ? PK_CATALOG_REPLACE
                                                                      : PK_CATALOG_CREATE;
    cat = pk_catalog_open(a->catalog, &cp, mode, NULL, &err);
    if (!cat) {
        cli_error(a->cmd, "%s", err.msg);
        rc = err.code == PK_EINVAL ? CLI_USAGE : CLI_FAILED;
        goto done;
    }
    a->eo.resume = a->resume;
    if (a->eo.n_threads > 1)
        openblas_set_num_threads(1);
    progress_state ps = {a->cmd, wall(), a->quiet};
    a->eo.progress = progress;
    a->eo.progress_data = &ps;
    if (!a->quiet)
        cli_info(a->cmd, "%zu starting patterns, gamma %.6g (%s Omega0), %d threads -> %s",
                 n_items, cp.gamma, pk_omega0_name(a->mo.omega0), a->eo.n_threads, a->catalog);
    pk_explore_stats st;
    int r = pk_explore_run(&a->eo, items, n_items, cat, &st, &err);
    if (r != PK_OK) {
        cli_error(a->cmd, "%s (everything finished before is in %s)", err.msg, a->catalog);
        rc = r == PK_EINVAL ? CLI_USAGE : CLI_FAILED;
        pk_catalog_destroy(cat);
        cat = NULL;
        goto done;
    }
    size_t n_min = pk_catalog_n_minima(cat), n_rec = pk_catalog_n_records(cat);
    printf("%s: %zu runs (%zu skipped as done, %zu now), %zu failed, %zu flipped to another "
           "pattern, %zu not proved minima, %zu FIRE/L-BFGS disagreements\n",
           a->catalog, st.n_runs, st.n_skipped, st.n_done, st.n_failed, st.n_flipped,
           st.n_not_minimum, st.n_disagree);
    printf("catalog: %zu records, %zu distinct minima; see pucker catalog list %s\n", n_rec, n_min,
           a->catalog);
    if (pk_catalog_close(cat, &err) != PK_OK) {
        cli_error(a->cmd, "%s", err.msg);
        cat = NULL;
        rc = CLI_FAILED;
        goto done;
    }
    cat = NULL;
    rc = st.n_failed ? CLI_FAILED : CLI_OK;
    if (st.n_failed)
        cli_error(a->cmd, "%zu runs failed (failure records in the catalog)", st.n_failed);
done:
    pk_catalog_destroy(cat);
    free(items);
    return rc;
}

static int explore_main(int is_enumerate, int argc, char **argv)
{
    explore_args a;
    memset(&a, 0, sizeof a);
    a.cmd = is_enumerate ? "enumerate" : "candidates";
    a.is_enumerate = is_enumerate;
    cli_model_opts_init(&a.mo);
    a.mo.imp.kind = PK_IMP_NONE; /* --array is required */
    a.eo = pk_explore_opts_default();
    a.eo.n_threads = 2;
    a.max_imp = 8;
    int rc = parse_args(&a, argc, argv);
    if (rc == -1)
        rc = CLI_OK;
    else if (rc == CLI_OK)
        rc = run(&a);
    cli_model_opts_free(&a.mo);
    return rc;
}

int cmd_enumerate(int argc, char **argv)
{
    return explore_main(1, argc, argv);
}

int cmd_candidates(int argc, char **argv)
{
    return explore_main(0, argc, argv);
}
