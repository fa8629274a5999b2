/* pucker enumerate / pucker candidates: build the work list (every symmetry-inequivalent pattern
 * up to M impurities per cell, or the named candidate states of the lattice), relax each with
 * FIRE and L-BFGS, prove minima with the Hessian, and append everything to an HDF5 catalog
 * (docs/catalog.md), with progress on stderr and --resume after an interruption. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cli.h"
#include "pucker/campaign.h"
#include "pucker/catalog.h"
#include "pucker/distributed.h"
#include "pucker/explore.h"

typedef struct {
    const char *cmd;
    int is_enumerate;
    cli_model_opts mo;
    pk_explore_opts eo;
    const char *catalog, *states, *shard;
    int resume, replace, own_cells;
    cli_progress pg; /* --progress, --quiet */
    long max_imp;
    pk_dist_info dist; /* rank 0 writes; under mpirun the others relax (distributed.h) */
} explore_args;

static const cli_spec enumerate_help = {
    .before = "usage: pucker enumerate --array n,m --catalog FILE.h5 [options]\n\n"
              "Relax every symmetry-inequivalent periodic spin pattern with up to M impurities\n"
              "per cell (each in its minimal supercell; docs/spins.md), prove each result a\n"
              "local minimum, and store every run in the catalog. Prints the pattern counts\n"
              "before and after reduction.\n\n"};

static const cli_spec candidates_help = {
    .before = "usage: pucker candidates --array n,m --catalog FILE.h5 [--hex R | --square R | "
              "--cell ...] "
              "[options]\n\n"
              "Relax the named candidate states of the lattice (tri: the seven J1-J3 ground\n"
              "states of Tanaka; square: ferro, checkerboard, striped and the other J1-J3\n"
              "states), on the given domain where they fit it, else in their own period cell.\n\n"};

static const cli_choice explore_methods[] = {
    {"both", PK_EXPLORE_FIRE | PK_EXPLORE_LBFGS},
    {"fire", PK_EXPLORE_FIRE},
    {"lbfgs", PK_EXPLORE_LBFGS},
    {"plbfgs", PK_EXPLORE_PLBFGS},
    {"fire,plbfgs", PK_EXPLORE_FIRE | PK_EXPLORE_PLBFGS},
    {"lbfgs,plbfgs", PK_EXPLORE_LBFGS | PK_EXPLORE_PLBFGS},
    {"all", PK_EXPLORE_FIRE | PK_EXPLORE_LBFGS | PK_EXPLORE_PLBFGS},
    {NULL, 0},
};

static int check_dz(const char *cmd, const cli_opt *o)
{
    if (!(*(const double *)o->dest != 0.0)) {
        cli_error(cmd, "--dz must not be 0 (the patterns would start flat)");
        return CLI_USAGE;
    }
    return CLI_OK;
}

/* CLI_OK, CLI_HELP (help printed) or CLI_USAGE (message printed). */
static int parse_args(explore_args *a, int argc, char **argv)
{
    cli_relax_flags rf;
    cli_relax_flags_init(&rf, &a->eo.relax);
    cli_opt *method = cli_find(rf.table, "method");
    *method = (cli_opt){"method",
                        CLI_ENUM,
                        CLI_DEST(a->eo.methods),
                        .choices = explore_methods,
                        .arg = "M",
                        .help = "relaxers: fire, lbfgs, plbfgs (preconditioned L-BFGS), both\n"
                                "(= fire,lbfgs, the default), fire,plbfgs, lbfgs,plbfgs or all;\n"
                                "the catalog keeps every verdict and flags disagreements"};
    cli_opt patterns[] = {
        {.kind = CLI_SECTION, .help = "Patterns:"},
        {"max-impurities", CLI_INT, CLI_DEST(a->max_imp), CLI_CLOSED, CLI_CLOSED, 1, 16, .arg = "M",
         .help = "largest cell, impurities (default 8, at most 16)"},
        {0},
    };
    cli_opt states[] = {
        {.kind = CLI_SECTION, .help = "States:"},
        {"states", CLI_STRING, CLI_DEST(a->states), .arg = "a,b,...",
         .help = "only these states (default all)"},
        CLI_ON("own-cells", a->own_cells, "run every state in its own period cell"),
        {0},
    };
    cli_opt table[] = {
        {.kind = CLI_INCLUDE, .sub = a->mo.table},
        {.kind = CLI_INCLUDE, .sub = rf.table},
        {.kind = CLI_INCLUDE, .sub = a->is_enumerate ? patterns : states},
        {.kind = CLI_SECTION, .help = "Run:"},
        {"catalog", CLI_STRING, CLI_DEST(a->catalog), .arg = "FILE.h5",
         .help = "catalog to write (required); an existing file is refused unless\n"
                 "--resume (same parameters: continue, skipping what is done) or\n"
                 "--replace (overwrite)"},
        CLI_ON("resume", a->resume, "continue an interrupted run (see --catalog)"),
        CLI_ON("replace", a->replace, "overwrite an existing catalog"),
        {"threads", CLI_INT, CLI_DEST(a->eo.n_threads), CLI_CLOSED, CLI_CLOSED, 1, 64, .arg = "N",
         .help = "relaxations in parallel (default 2)"},
        {"dz", CLI_DOUBLE, CLI_DEST(a->eo.dz), .arg = "D", .then = check_dz,
         .help = "initial displacement of the impurities (default 0.1)"},
        {"no-hessian", CLI_FLAG, CLI_DEST(a->eo.check_hessian), .set = 0,
         .help = "skip the local-minimum proof (CHOLMOD)"},
        CLI_ON("polish", a->eo.polish, "Newton-polish each converged state before the proof"),
        {.kind = CLI_INCLUDE, .sub = a->pg.table},
        {"shard", CLI_STRING, CLI_DEST(a->shard), .arg = "i/n",
         .help = "run only the i-th of n contiguous slices of the work list into\n"
                 "its own catalog (job arrays; pucker catalog merge joins them)"},
        {0},
    };
    int rc = cli_parse(a->cmd, table, argc, argv,
                       a->is_enumerate ? &enumerate_help : &candidates_help, NULL);
    if (rc != CLI_OK)
        return rc;
    if ((rc = cli_progress_start(&a->pg)) != CLI_OK)
        return rc;
    if (!a->catalog) {
        cli_error(a->cmd, "--catalog FILE.h5 is required");
        return CLI_USAGE;
    }
    if (a->shard) {
        pk_err err;
        if (pk_explore_parse_shard(a->shard, &a->eo.shard_index, &a->eo.shard_count, &err) !=
            PK_OK) {
            cli_error(a->cmd, "%s", err.msg);
            return CLI_USAGE;
        }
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

/* -- work lists (campaign.h) -- */

static int work_list(explore_args *a, pk_campaign *cp)
{
    pk_err err;
    int r;
    if (a->is_enumerate) {
        r = pk_campaign_enumerate(a->mo.lattice, a->mo.imp.n, a->mo.imp.m, (size_t)a->max_imp, cp,
                                  &err);
    } else {
        if (pk_campaign_check_states(a->mo.lattice, a->states, &err) != PK_OK) {
            cli_error(a->cmd, "--states: %s (see pucker patterns)", err.msg);
            return CLI_USAGE;
        }
        const pk_cell *domain = a->mo.has_cell && !a->own_cells ? &a->mo.cell : NULL;
        r = pk_campaign_candidates(a->mo.lattice, a->mo.imp.n, a->mo.imp.m, &a->eo.params, domain,
                                   a->states, cp, &err);
    }
    if (r != PK_OK) {
        cli_error(a->cmd, "%s", err.msg);
        return r == PK_EINVAL ? CLI_USAGE : CLI_FAILED;
    }
    if (!cli_progress_on(&a->pg))
        return CLI_OK;
    if (a->is_enumerate) {
        cli_progress_info(
            &a->pg, "patterns of the (%ld,%ld) array, group %s x translations x flip:", a->mo.imp.n,
            a->mo.imp.m, cp->group);
        for (size_t k = 1; k <= cp->max_sites; k++) {
            const pk_enum_count *ct = &cp->counts[k];
            cli_progress_info(&a->pg,
                              "  N = %2zu: %llu colourings of %zu supercells, %llu primitive, %zu "
                              "unique",
                              k, (unsigned long long)ct->n_colourings, ct->n_hnf,
                              (unsigned long long)ct->n_primitive, ct->n_unique);
        }
    } else if (a->mo.has_cell && !a->own_cells) {
        for (size_t i = 0; i < cp->n_items; i++)
            if (cp->own_cell[i])
                cli_progress_info(&a->pg, "%s does not fit the domain; it runs in its own cell",
                                  cp->items[i].name);
    }
    return CLI_OK;
}

/* -- running -- */

static void progress(size_t done, size_t total, const char *what, void *data)
{
    cli_progress *pg = data;
    cli_progress_count(pg, done, total);
    cli_progress_step(pg, what, strstr(what, ": not run: ") ? "not_run" : "committed",
                      "[%zu/%zu] %s (%.2f runs/s, ETA %.0f s)", done, total, what, pg->rate,
                      pg->eta);
}

static int run(explore_args *a)
{
    pk_campaign cpn;
    memset(&cpn, 0, sizeof cpn);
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
    rc = work_list(a, &cpn);
    if (rc != CLI_OK)
        goto done;
    const pk_work_item *items = cpn.items;
    size_t n_items = cpn.n_items;
    char settings[128];
    if (a->is_enumerate)
        snprintf(settings, sizeof settings, "max_impurities=%ld", a->max_imp);
    else {
        pk_cell c = a->mo.cell;
        snprintf(settings, sizeof settings, "domain=%s%ld,%ld,%ld,%ld states=%.40s",
                 a->mo.has_cell && !a->own_cells ? "" : "own:", c.a11, c.a12, c.a21, c.a22,
                 a->states ? a->states : "all");
    }
    pk_catalog_params cp = pk_explore_catalog_params(
        &a->eo, a->is_enumerate ? "enumerate" : "candidates", settings, a->mo.omega0);
    int is_writer = a->dist.rank == 0;
    pk_catalog_mode mode = a->resume    ? PK_CATALOG_RESUME
                           : a->replace ? PK_CATALOG_REPLACE
                                        : PK_CATALOG_CREATE;
    if (pk_explore_set_shard(&cp, &a->eo, items, n_items, &err) != PK_OK) {
        cli_error(a->cmd, "%s", err.msg);
        rc = CLI_USAGE;
        goto done;
    }
    int go = CLI_OK;
    if (is_writer && mode == PK_CATALOG_RESUME && cli_catalog_probe(a->cmd, a->catalog) != CLI_OK)
        go = CLI_USAGE;
    if (is_writer && go == CLI_OK) {
        cat = pk_catalog_open(a->catalog, &cp, mode, NULL, &err);
        if (!cat) {
            cli_error(a->cmd, "%s", err.msg);
            /* a file to resume that is not a catalog is bad input (docs/robustness.md) */
            go = err.code == PK_EINVAL || err.code == PK_EFORMAT ? CLI_USAGE : CLI_FAILED;
        }
    }
    go = pk_dist_agree(&a->dist, go); /* the workers wait for the writer's catalog */
    if (go == CLI_OK && is_writer && a->dist.size > 1)
        cli_catch_job_end(a->cmd, "record", a->catalog, " with --resume");
    if (go != CLI_OK) {
        rc = is_writer ? go : CLI_FAILED;
        goto done;
    }
    a->eo.resume = a->resume;
    double t0 = cli_wall();
    a->eo.progress = cli_progress_on(&a->pg) ? progress : NULL;
    a->eo.progress_data = &a->pg;
    if (a->dist.size > 1)
        cli_progress_info(
            &a->pg, "%zu starting patterns, gamma %.6g (%s Omega0), %d MPI ranks (1 writer) -> %s",
            n_items, cp.gamma, pk_omega0_name(a->mo.omega0), a->dist.size, a->catalog);
    else
        cli_progress_info(&a->pg, "%zu starting patterns, gamma %.6g (%s Omega0), %d threads -> %s",
                          n_items, cp.gamma, pk_omega0_name(a->mo.omega0), a->eo.n_threads,
                          a->catalog);
    if (cli_progress_on(&a->pg) && a->eo.shard_count > 0) {
        size_t first, n;
        pk_explore_shard_range(n_items, a->eo.shard_index, a->eo.shard_count, &first, &n, NULL);
        cli_progress_info(&a->pg, "shard %ld/%ld of campaign %s: patterns %zu..%zu of %zu",
                          a->eo.shard_index + 1, a->eo.shard_count, cp.campaign, first + 1,
                          first + n, n_items);
    }
    pk_explore_stats st;
    int r = pk_dist_explore_run(&a->dist, &a->eo, items, n_items, cat, &st, &err);
    if (!is_writer) {
        if (r != PK_OK)
            cli_error(a->cmd, "rank %d: %s", a->dist.rank, err.msg);
        rc = r == PK_OK ? CLI_OK : CLI_FAILED;
        goto done;
    }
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
    if (a->dist.size > 1)
        cli_progress_info(
            &a->pg,
            "%d ranks, %.2f s wall; the writer (rank 0) was busy %.3f s (%.2f ms per record)",
            a->dist.size, cli_wall() - t0, st.writer_seconds,
            st.n_done ? 1e3 * st.writer_seconds / (double)st.n_done : 0.0);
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
    pk_campaign_free(&cpn);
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
    cli_progress_init(&a.pg, a.cmd);
    int rc = parse_args(&a, argc, argv);
    if (rc == CLI_HELP)
        rc = CLI_OK;
    else if (rc == CLI_OK) {
        /* under mpirun (Open MPI's or Slurm's launcher variables), the job's ranks share the run */
        int use_mpi = getenv("OMPI_COMM_WORLD_SIZE") || getenv("PMIX_RANK") || getenv("PMI_RANK");
        pk_err err;
        if (pk_dist_init(use_mpi, NULL, NULL, &a.dist, &err) != PK_OK) {
            cli_error(a.cmd, "%s", err.msg);
            rc = CLI_FAILED;
        } else {
            if (a.dist.rank != 0)
                a.pg.mode = CLI_PROGRESS_NONE;
            rc = run(&a);
            pk_dist_finalize(&a.dist);
        }
    }
    cli_model_opts_free(&a.mo);
    return cli_progress_end(&a.pg, rc);
}

int cmd_enumerate(int argc, char **argv)
{
    return explore_main(1, argc, argv);
}

int cmd_candidates(int argc, char **argv)
{
    return explore_main(0, argc, argv);
}
