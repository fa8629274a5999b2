/* pucker connect: the saddles of the moves (single flips, pairs, rows) of every minimum of a
 * catalog, stored in the catalog's network (connect.h, network.h; docs/landscape.md "Networks"). */
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <stdio.h>
#include <sys/stat.h>
#include <unistd.h>

#include "cli.h"
#include "pucker/connect.h"
#include "pucker/distributed.h"

static const cli_spec connect_help = {
    .before =
        "usage: pucker connect CAT.h5 [options]\n\n"
        "For every minimum of the catalog and each of its symmetry-inequivalent moves (single\n"
        "spin flips; with --moves also pairs and rows of spins: domain-wall moves), search the\n"
        "index-1 saddle by min-mode following (as pucker saddle), prove it,\n"
        "descend to the two minima it joins, identify them with catalog minima, and store one\n"
        "row per search in the catalog (schema 4: /saddles, docs/catalog.md). A proved\n"
        "minimum outside the catalog is added to it (start key connect:S:a or :b, S the\n"
        "row) in the same commit as its saddle, and its moves are searched in a next pass\n"
        "(unless --no-follow). A schema-1/2 catalog is upgraded in place first (on a copy\n"
        "renamed into place). Each row is on disk when it is reported; a run started again\n"
        "skips what is stored.\n\n",
    .after = "\nExit status: 0 the run finished (failed searches are rows, reported), 1 the run\n"
             "failed (file not writable, out of memory), 2 bad usage or input (not a catalog,\n"
             "damaged, locked by a writer).\n",
    .min_args = 1,
    .max_args = 1,
    .args_msg = "a catalog file CAT.h5 is needed"};

static void on_row(void *ctx, size_t done, size_t total, const pk_saddle_rec *r)
{
    cli_progress *p = ctx;
    cli_progress_count(p, done, total);
    char mv[64], item[112];
    pk_move_format(r->move, mv, sizeof mv);
    snprintf(item, sizeof item, "minimum %lld %s", (long long)r->minimum_from, mv);
    const char *status = pk_landscape_status_name((pk_landscape_status)r->status);
    if (r->status == 0)
        cli_progress_step(p, item, status,
                          "[%zu/%zu] %s: saddle E %.12g, joins %lld and %lld, barriers "
                          "%.6g / %.6g (ETA %.0f s)",
                          done, total, item, r->energy, (long long)r->min_a, (long long)r->min_b,
                          r->barrier_a, r->barrier_b, p->eta);
    else
        cli_progress_step(p, item, status, "[%zu/%zu] %s: %s (ETA %.0f s)", done, total, item,
                          status, p->eta);
}

/* The moves over the ranks of an MPI job (or in this process). */
static int run_moves(const char *cmd, const char *path, const pk_connect_opts *o, cli_progress *pg)
{
    /* under mpirun (Open MPI's or Slurm's launcher variables), the job's ranks share the run */
    int use_mpi = getenv("OMPI_COMM_WORLD_SIZE") || getenv("PMIX_RANK") || getenv("PMI_RANK");
    pk_dist_info dist;
    pk_err err = {0, ""};
    if (pk_dist_init(use_mpi, NULL, NULL, &dist, &err) != PK_OK) {
        cli_error(cmd, "%s", err.msg);
        return CLI_FAILED;
    }
    if (dist.size > 1 && dist.rank == 0)
        cli_catch_job_end(cmd, "row", path, " again");
    if (dist.rank != 0)
        pg->mode = CLI_PROGRESS_NONE; /* rank 0 reports for the job */
    pk_connect_stats st;
    int lr =
        pk_dist_connect_run(&dist, path, o, cli_progress_on(pg) ? on_row : NULL, pg, &st, &err);
    int rc = CLI_OK;
    if (lr != PK_OK) {
        if (dist.rank == 0)
            cli_error(cmd, "%s", err.msg);
        else {
            cli_error(cmd, "rank %d: %s", dist.rank, err.msg);
            pk_dist_abort(&dist, 1); /* rank 0 would wait for this rank's result */
        }
        rc = lr == PK_EINVAL || lr == PK_EFORMAT ? CLI_USAGE : CLI_FAILED;
    } else if (dist.rank == 0)
        printf("%s: %zu moves, %zu stored before, %zu searched now (%zu proved saddles, %zu "
               "sides outside the catalog, %zu new minima added), %zu passes, %.1f s\n",
               path, st.n_items, st.n_done, st.n_searched, st.n_saddles, st.n_unmatched,
               st.n_new_minima, st.n_rounds, st.seconds);
    if (dist.size > 1 && dist.rank == 0)
        cli_progress_info(pg, "%d ranks (1 writer, %d searching)", dist.size, dist.size - 1);
    pk_dist_finalize(&dist);
    return rc;
}

int cmd_connect(int argc, char **argv)
{
    const char *cmd = "connect";
    pk_connect_opts o = pk_connect_opts_default();
    int first = 0;
    cli_progress pg;
    cli_progress_init(&pg, cmd);
    long max_searches = 0, max_imp = 0, between[2] = {0, 0}, max_bands = 8;
    int no_follow = 0;
    const char *moves = "single";
    static const cli_choice climbs[] = {{"every", PK_SADDLE_CLIMB_EVERY},
                                        {"lazy", PK_SADDLE_CLIMB_LAZY},
                                        {"precond", PK_SADDLE_CLIMB_PRECOND},
                                        {NULL, 0}};
    cli_opt table[] = {
        {.kind = CLI_SECTION, .help = "Moves and searches:"},
        {"moves", CLI_STRING, CLI_DEST(moves), .arg = "LIST",
         .help = "the moves searched: single, pair (two neighbouring spins), row (a row of\n"
                 "spins along a superlattice direction), comma-separated (default single)"},
        CLI_ON("rerun-failures", o.rerun_failures,
               "search again the moves whose stored search failed"),
        CLI_ON("no-follow", no_follow,
               "do not search the moves of the minima that connect adds to the catalog (they\n"
               "are still matched against); by default they are searched in a next pass"),
        {"max-searches", CLI_INT, CLI_DEST(max_searches), CLI_CLOSED, CLI_CLOSED, 0, 1e9,
         .arg = "N", .help = "stop after N new searches (0 = all; default 0)"},
        {"max-impurities", CLI_INT, CLI_DEST(max_imp), CLI_CLOSED, CLI_CLOSED, 0, 1e6, .arg = "M",
         .help = "only the minima with at most M impurities per cell (0 = all; default 0)"},
        {"max-evals", CLI_INT, CLI_DEST(o.saddle.max_evals), CLI_CLOSED, CLI_CLOSED, 1,
         2000000000.0, .arg = "N",
         .help = "evaluation budget of each mode following (default 20000)"},
        {"climb", CLI_ENUM, CLI_DEST(o.saddle.climb), .choices = climbs,
         .arg = "every|lazy|precond",
         .help = "how each mode following gets its lowest mode (as pucker saddle;\n"
                 "default lazy)"},
        {"stall-steps", CLI_INT, CLI_DEST(o.saddle.stall_steps), CLI_CLOSED, CLI_CLOSED, 0,
         2000000000.0, .arg = "N",
         .help = "abandon a search whose max |grad| has not halved from its lowest value\n"
                 "within N following steps (0 = never; default 1000)"},
        {"threads", CLI_INT, CLI_DEST(o.saddle.threads), CLI_CLOSED, CLI_CLOSED, 1, 64, .arg = "N",
         .help = "threads per energy evaluation (1..64; the same rows)"},
        {.kind = CLI_SECTION, .help = "Between two minima:"},
        {"between", CLI_LIST, CLI_DEST(between), .set = 2, .arg = "I,J",
         .help = "connect minima I and J by climbing-image NEB, recursively through the minima\n"
                 "found between them (the moves above are not searched)"},
        {"max-bands", CLI_INT, CLI_DEST(max_bands), CLI_CLOSED, CLI_CLOSED, 1, 1000, .arg = "N",
         .help = "budget of --between: bands in all (default 8)"},
        {.kind = CLI_INCLUDE, .sub = pg.table},
        {0},
    };
    int rc = cli_parse(cmd, table, argc, argv, &connect_help, &first);
    if (rc != CLI_OK)
        return cli_exit_code(rc);
    if ((rc = cli_progress_start(&pg)) != CLI_OK)
        return rc;
    const char *path = argv[first];
    pk_err err = {0, ""};
    if (pk_move_parse_kinds(moves, &o.moves, &err) != PK_OK) {
        cli_error(cmd, "%s", err.msg);
        return cli_progress_end(&pg, CLI_USAGE);
    }
    /* a catalog that cannot be read is bad input (exit 2, docs/robustness.md); an I/O error
       once the network is being written is a failed run (exit 1) */
    struct stat sb;
    const char *why = NULL;
    if (stat(path, &sb) != 0 || access(path, R_OK) != 0)
        why = strerror(errno);
    else if (S_ISDIR(sb.st_mode))
        why = "is a directory";
    if (why) {
        cli_error(cmd, "cannot read the catalog '%s': %s", path, why);
        return cli_progress_end(&pg, CLI_USAGE);
    }
    if ((rc = cli_catalog_probe(cmd, path)) != CLI_OK)
        return cli_progress_end(&pg, rc);
    if (cli_given(table, "between")) {
        if (between[0] < 0 || between[1] < 0) {
            cli_error(cmd, "--between %ld,%ld: minimum ids are >= 0", between[0], between[1]);
            return cli_progress_end(&pg, CLI_USAGE);
        }
        pk_connect_between_opts bo = pk_connect_between_opts_default();
        bo.max_bands = (int)max_bands;
        bo.neb.threads = bo.saddle.threads = o.saddle.threads;
        pk_connect_between_stats bs;
        int lr = pk_connect_between(path, (size_t)between[0], (size_t)between[1], &bo,
                                    cli_progress_on(&pg) ? on_row : NULL, &pg, &bs, &err);
        if (lr != PK_OK) {
            cli_error(cmd, "%s", err.msg);
            return cli_progress_end(&pg,
                                    lr == PK_EINVAL || lr == PK_EFORMAT ? CLI_USAGE : CLI_FAILED);
        }
        printf("%s: minima %ld and %ld %s: %zu bands, %zu rows (%zu stored before), %zu proved "
               "saddles, %zu minima between them (%zu outside the catalog), %.1f s\n",
               path, between[0], between[1], bs.joined ? "joined" : "NOT joined", bs.n_bands,
               bs.n_rows, bs.n_done, bs.n_saddles, bs.n_minima_found, bs.n_unmatched, bs.seconds);
        return cli_progress_end(&pg, bs.joined ? CLI_OK : CLI_FAILED);
    }
    o.max_searches = (size_t)max_searches;
    o.max_impurities = (size_t)max_imp;
    o.follow_new = !no_follow;
    return cli_progress_end(&pg, run_moves(cmd, path, &o, &pg));
}
