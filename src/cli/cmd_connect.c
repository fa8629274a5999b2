/* pucker connect: the saddles of the single spin flips of every minimum of a catalog, stored in
 * the catalog's network (connect.h, network.h; docs/landscape.md "Networks"). */
#include <math.h>
#include <stdlib.h>

#include "cli.h"
#include "pucker/connect.h"

static const cli_spec connect_help = {
    .before =
        "usage: pucker connect CAT.h5 [options]\n\n"
        "For every minimum of the catalog and each of its symmetry-inequivalent single spin\n"
        "flips, search the index-1 saddle by min-mode following (as pucker saddle), prove it,\n"
        "descend to the two minima it joins, identify them with catalog minima, and store one\n"
        "row per search in the catalog (schema 3: /saddles, docs/catalog.md). A schema-1/2\n"
        "catalog is upgraded in place first (on a copy renamed into place). Each row is on\n"
        "disk when it is reported; a run started again skips what is stored.\n\n",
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
    char item[96];
    snprintf(item, sizeof item, "minimum %lld flip %lld", (long long)r->minimum_from,
             (long long)r->move);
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

int cmd_connect(int argc, char **argv)
{
    const char *cmd = "connect";
    pk_connect_opts o = pk_connect_opts_default();
    int first = 0;
    cli_progress pg;
    cli_progress_init(&pg, cmd);
    long max_searches = 0;
    cli_opt table[] = {
        {.kind = CLI_SECTION, .help = "Moves and searches:"},
        CLI_ON("rerun-failures", o.rerun_failures,
               "search again the moves whose stored search failed"),
        {"max-searches", CLI_INT, CLI_DEST(max_searches), CLI_CLOSED, CLI_CLOSED, 0, 1e9,
         .arg = "N", .help = "stop after N new searches (0 = all; default 0)"},
        {"max-evals", CLI_INT, CLI_DEST(o.saddle.max_evals), CLI_CLOSED, CLI_CLOSED, 1,
         2000000000.0, .arg = "N",
         .help = "evaluation budget of each mode following (default 20000)"},
        {"threads", CLI_INT, CLI_DEST(o.saddle.threads), CLI_CLOSED, CLI_CLOSED, 1, 64, .arg = "N",
         .help = "threads per energy evaluation (1..64; the same rows)"},
        {.kind = CLI_INCLUDE, .sub = pg.table},
        {0},
    };
    int rc = cli_parse(cmd, table, argc, argv, &connect_help, &first);
    if (rc != CLI_OK)
        return cli_exit_code(rc);
    if ((rc = cli_progress_start(&pg)) != CLI_OK)
        return rc;
    const char *path = argv[first];
    if ((rc = cli_catalog_probe(cmd, path)) != CLI_OK)
        return cli_progress_end(&pg, rc);
    o.max_searches = (size_t)max_searches;
    pk_connect_stats st;
    pk_err err = {0, ""};
    int lr = pk_connect_run(path, &o, cli_progress_on(&pg) ? on_row : NULL, &pg, &st, &err);
    if (lr != PK_OK) {
        cli_error(cmd, "%s", err.msg);
        return cli_progress_end(&pg, lr == PK_EINVAL || lr == PK_EFORMAT ? CLI_USAGE : CLI_FAILED);
    }
    printf("%s: %zu moves, %zu stored before, %zu searched now (%zu proved saddles, %zu sides "
           "outside the catalog), %.1f s\n",
           path, st.n_items, st.n_done, st.n_searched, st.n_saddles, st.n_unmatched, st.seconds);
    return cli_progress_end(&pg, CLI_OK);
}
