/* pucker landscape: the disconnectivity graph of a catalog's network (disconnectivity.h) as SVG
 * or PNG (by the name's ending),
 * energies per impurity, minima coloured by |magnetisation| and the lowest labelled by pattern. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "pucker/disconnectivity.h"

static const cli_spec landscape_help = {
    .before = "usage: pucker landscape CAT.h5 --out GRAPH.svg|GRAPH.png [options]\n\n"
              "Draw the disconnectivity graph (Becker & Karplus) of the network stored by pucker\n"
              "connect: energy per impurity (k*a0^2) of the minima and of the proved saddles\n"
              "joining two catalog minima, superbasins at evenly spaced levels, minima coloured\n"
              "by |n_up - n_down|/N (blue 0, red 1), the lowest labelled by their pattern.\n"
              "The name's ending picks the format: .svg (vector) or .png (1800x1200 image).\n\n",
    .after = "\nExit status: 0 written, 1 the file could not be written, 2 bad usage or input.\n",
    .min_args = 1,
    .max_args = 1,
    .args_msg = "a catalog file CAT.h5 is needed"};

static int ends_with(const char *s, const char *tail)
{
    size_t n = strlen(s), t = strlen(tail);
    return n >= t && strcmp(s + n - t, tail) == 0;
}

int cmd_landscape(int argc, char **argv)
{
    const char *cmd = "landscape", *out = NULL;
    pk_dgraph_opts go = pk_dgraph_opts_default();
    int first = 0;
    cli_opt table[] = {
        {"out", CLI_STRING, CLI_DEST(out), .arg = "GRAPH.svg|png",
         .help = "the figure (required; .svg or .png)"},
        {"levels", CLI_INT, CLI_DEST(go.n_levels), CLI_CLOSED, CLI_CLOSED, 2, 1000, .arg = "N",
         .help = "energy levels (default 20)"},
        {"label", CLI_INT, CLI_DEST(go.n_labelled), CLI_CLOSED, CLI_CLOSED, 0, 1000, .arg = "K",
         .help = "lowest minima labelled (default 5)"},
        {0},
    };
    int rc = cli_parse(cmd, table, argc, argv, &landscape_help, &first);
    if (rc != CLI_OK)
        return cli_exit_code(rc);
    if (!out) {
        cli_error(cmd, "--out GRAPH.svg is needed");
        return CLI_USAGE;
    }
    int png = ends_with(out, ".png");
    if (!png && !ends_with(out, ".svg")) {
        cli_error(cmd, "--out '%s': only SVG or PNG is written (name it .svg or .png)", out);
        return CLI_USAGE;
    }
    const char *path = argv[first];
    if ((rc = cli_catalog_probe(cmd, path)) != CLI_OK)
        return rc;
    pk_err err = {0, ""};
    pk_catalog *c = pk_catalog_open_read(path, &err);
    if (!c) {
        cli_error(cmd, "%s", err.msg);
        return CLI_USAGE;
    }
    size_t nm = pk_catalog_n_minima(c);
    double *e = calloc(nm ? nm : 1, sizeof *e), *mag = calloc(nm ? nm : 1, sizeof *mag);
    size_t *n_imp = calloc(nm ? nm : 1, sizeof *n_imp);
    char **labels = calloc(nm ? nm : 1, sizeof *labels);
    pk_network *n = NULL;
    pk_dgraph_edge *edges = NULL;
    pk_dgraph *g = NULL;
    rc = CLI_FAILED;
    if (!e || !mag || !n_imp || !labels) {
        cli_error(cmd, "out of memory");
        goto done;
    }
    for (size_t j = 0; j < nm; j++) {
        pk_catalog_minimum mn;
        pk_catalog_entry r;
        if (pk_catalog_get_minimum(c, j, &mn, &err) != PK_OK ||
            pk_catalog_get_record(c, mn.record, &r, &err) != PK_OK) {
            cli_error(cmd, "%s", err.msg);
            goto done;
        }
        e[j] = mn.energy_per_impurity;
        n_imp[j] = r.n_impurities;
        long up = 0, down = 0;
        for (const char *s = r.final_pattern ? r.final_pattern : ""; *s; s++)
            up += *s == '+', down += *s == '-';
        mag[j] = r.n_impurities ? fabs((double)(up - down)) / (double)r.n_impurities : 0.0;
        labels[j] = strdup(r.final_pattern ? r.final_pattern : "?");
        if (!labels[j]) {
            cli_error(cmd, "out of memory");
            goto done;
        }
    }
    pk_catalog_destroy(c);
    c = NULL;
    n = pk_network_open_read(path, &err);
    if (!n) {
        cli_error(cmd, "%s", err.msg);
        rc = CLI_USAGE;
        goto done;
    }
    size_t ns = pk_network_n_saddles(n), ne = 0;
    edges = calloc(ns ? ns : 1, sizeof *edges);
    if (!edges) {
        cli_error(cmd, "out of memory");
        goto done;
    }
    for (size_t i = 0; i < ns; i++) {
        pk_saddle_rec r;
        pk_network_get_saddle(n, i, &r, NULL);
        if (r.status != 0 || r.min_a < 0 || r.min_b < 0 || r.min_a == r.min_b)
            continue;
        /* the saddle per impurity of its own cell; never below its ends (round-off of the
           catalog's energies against the saddle cell's) */
        double lv = r.energy / (double)n_imp[r.minimum_from];
        lv = fmax(lv, fmax(e[r.min_a], e[r.min_b]));
        edges[ne++] = (pk_dgraph_edge){(size_t)r.min_a, (size_t)r.min_b, lv};
    }
    g = pk_dgraph_build(nm, e, ne, edges, &go, &err);
    if (!g) {
        cli_error(cmd, "%s", err.msg);
        rc = CLI_USAGE;
        goto done;
    }
    if ((png ? pk_dgraph_write_png : pk_dgraph_write_svg)(g, out, (const char *const *)labels, mag,
                                                          "energy per impurity (k a0^2)",
                                                          &err) != PK_OK) {
        cli_error(cmd, "%s", err.msg);
        goto done;
    }
    printf("%s: %zu minima, %zu saddles between two of them, %zu superbasin nodes -> %s\n", path,
           nm, ne, pk_dgraph_n_nodes(g), out);
    rc = CLI_OK;
done:
    pk_catalog_destroy(c);
    pk_network_close(n);
    pk_dgraph_destroy(g);
    for (size_t j = 0; labels && j < nm; j++)
        free(labels[j]);
    free(labels);
    free(edges);
    free(e);
    free(mag);
    free(n_imp);
    return rc;
}
