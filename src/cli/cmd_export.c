/* pucker export: a saved state (relax --save) or the minima of a catalog as extended XYZ (ASE,
 * OVITO), VTK PolyData .vtp with a .pvd index for a series (ParaView), or CSV (export.h). */
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "pucker/export.h"

static const cli_spec export_help = {
    .before = "usage: pucker export STATE.h5|CATALOG.h5 --format xyz|vtp|csv [options]\n\n"
              "Write a state saved by `pucker relax --save`, or the minima of a catalog (one\n"
              "frame per minimum, in the catalog's order), for other programs. Per node:\n"
              "position, height z - mean z, impurity index (-1 host), spin (+1/-1/0) and its\n"
              "share of the stretching and bending energy; per face (vtp): bending energy.\n\n",
    .after = "\nExit status: 0 success; 1 a file could not be written; 2 bad usage or input.\n",
    .min_args = 1,
    .max_args = 1,
    .args_msg = "give exactly one state file or catalog (pucker export FILE.h5 --format F)"};

static int ends_with(const char *s, const char *suf)
{
    size_t a = strlen(s), b = strlen(suf);
    return a >= b && strcmp(s + a - b, suf) == 0;
}

/* Open out (NULL = stdout). */
static FILE *open_out(const char *cmd, const char *path)
{
    if (!path)
        return stdout;
    FILE *f = fopen(path, "w");
    if (!f)
        cli_error(cmd, "cannot write '%s'", path);
    return f;
}

/* out's name in messages (NULL = stdout) */
static const char *out_name(const char *path)
{
    return path ? path : "standard output";
}

static int close_out(const char *cmd, FILE *f, const char *path)
{
    if (f == stdout)
        return fflush(f) == 0 ? CLI_OK : CLI_FAILED;
    if (fclose(f) != 0) {
        cli_error(cmd, "cannot finish writing '%s'", path);
        return CLI_FAILED;
    }
    return CLI_OK;
}

static int export_state(const char *cmd, const char *in, const pk_model *m, const double *x,
                        const pk_state_info *info, pk_export_format fmt, const char *out)
{
    FILE *f = open_out(cmd, out);
    if (!f)
        return CLI_FAILED;
    pk_export_info ei = pk_export_info_default();
    ei.gamma = info->gamma;
    ei.label = in;
    pk_err err;
    int rc = CLI_OK;
    if (pk_export_write(f, fmt, m, x, &ei, &err) != PK_OK) {
        cli_error(cmd, "'%s': %s", out_name(out), err.msg);
        rc = CLI_FAILED;
    }
    if (close_out(cmd, f, out) != CLI_OK)
        rc = CLI_FAILED;
    return rc;
}

/* One frame per minimum (all, or only `only` when >= 0). */
static int export_catalog(const char *cmd, const char *in, pk_export_format fmt, const char *out,
                          long only)
{
    if (cli_catalog_probe(cmd, in) != CLI_OK)
        return CLI_USAGE;
    pk_err err;
    pk_catalog *c = pk_catalog_open_read(in, &err);
    if (!c) {
        cli_error(cmd, "%s", err.msg);
        return CLI_USAGE; /* missing, unreadable or damaged input (docs/robustness.md) */
    }
    size_t n_min = pk_catalog_n_minima(c);
    if (only >= 0 && (size_t)only >= n_min) {
        cli_error(cmd, "--minimum %ld: '%s' has %zu minima (ids 0..%zu)", only, in, n_min,
                  n_min ? n_min - 1 : 0);
        pk_catalog_destroy(c);
        return CLI_USAGE;
    }
    size_t j0 = only >= 0 ? (size_t)only : 0, j1 = only >= 0 ? (size_t)only + 1 : n_min;
    int series_vtp = fmt == PK_EXPORT_VTP && only < 0;
    char *base = NULL;
    char **names = NULL;
    double *times = NULL;
    FILE *f = NULL;
    int rc = CLI_FAILED;
    if (series_vtp) {
        if (!out || !ends_with(out, ".pvd")) {
            cli_error(cmd, "--format vtp of a catalog writes one file per minimum: give "
                           "--out NAME.pvd (or --minimum J for one)");
            pk_catalog_destroy(c);
            return CLI_USAGE;
        }
        base = strdup(out);
        names = calloc(n_min ? n_min : 1, sizeof *names);
        times = calloc(n_min ? n_min : 1, sizeof *times);
        if (!base || !names || !times) {
            cli_error(cmd, "out of memory");
            goto done;
        }
        base[strlen(base) - 4] = '\0';
    } else if (!(f = open_out(cmd, out))) {
        goto done;
    }
    for (size_t j = j0; j < j1; j++) {
        pk_catalog_minimum mn;
        pk_catalog_entry rec;
        if (pk_catalog_get_minimum(c, j, &mn, &err) != PK_OK ||
            pk_catalog_get_record(c, mn.record, &rec, &err) != PK_OK) {
            cli_error(cmd, "%s", err.msg);
            goto done;
        }
        pk_model *m = pk_catalog_record_model(c, mn.record, &err);
        double *x = m ? malloc(pk_model_n_dof(m) * sizeof *x) : NULL;
        int ok =
            m && x && pk_catalog_read_coords(c, mn.record, x, pk_model_n_dof(m), &err) == PK_OK;
        char label[256];
        snprintf(label, sizeof label, "minimum %zu %s", j,
                 rec.final_pattern ? rec.final_pattern : "");
        pk_export_info ei = pk_export_info_default();
        ei.gamma = rec.gamma;
        ei.label = label;
        ei.frame = (long)j;
        ei.csv_header = j == j0;
        if (ok && series_vtp) {
            size_t len = strlen(base) + 32;
            names[j] = malloc(len);
            if (names[j])
                snprintf(names[j], len, "%s_%04zu.vtp", base, j);
            times[j] = (double)j;
            FILE *g = names[j] ? open_out(cmd, names[j]) : NULL;
            ok = g && pk_export_write(g, fmt, m, x, &ei, &err) == PK_OK;
            if (!ok && g)
                cli_error(cmd, "'%s': %s", names[j], err.msg);
            if (g && close_out(cmd, g, names[j]) != CLI_OK)
                ok = 0;
            if (!g)
                err.msg[0] = '\0';
        } else if (ok) {
            ok = pk_export_write(f, fmt, m, x, &ei, &err) == PK_OK;
            if (!ok)
                cli_error(cmd, "'%s': %s", out_name(out), err.msg);
        } else {
            cli_error(cmd, "minimum %zu: %s", j, m ? err.msg : "cannot rebuild its model");
        }
        free(x);
        pk_model_destroy(m);
        if (!ok)
            goto done;
    }
    if (series_vtp) {
        /* the index names its frames relative to its own directory */
        const char **rel = calloc(n_min ? n_min : 1, sizeof *rel);
        if (!rel) {
            cli_error(cmd, "out of memory");
            goto done;
        }
        for (size_t j = 0; j < n_min; j++) {
            const char *slash = strrchr(names[j], '/');
            rel[j] = slash ? slash + 1 : names[j];
        }
        FILE *g = open_out(cmd, out);
        int ok = g && pk_export_write_pvd(g, rel, times, n_min, &err) == PK_OK;
        if (!ok && g)
            cli_error(cmd, "'%s': %s", out, err.msg);
        if (g && close_out(cmd, g, out) != CLI_OK)
            ok = 0;
        free(rel);
        if (!ok)
            goto done;
        cli_info(cmd, "%zu minima: %s and %s_0000.vtp ...", n_min, out, base);
    }
    rc = CLI_OK;
done:
    if (f && close_out(cmd, f, out) != CLI_OK)
        rc = CLI_FAILED;
    for (size_t j = 0; names && j < n_min; j++)
        free(names[j]);
    free(names);
    free(times);
    free(base);
    pk_catalog_destroy(c);
    return rc;
}

int cmd_export(int argc, char **argv)
{
    const char *cmd = "export";
    const char *format = NULL, *out = NULL;
    long only = -1;
    cli_opt table[] = {
        {"format", CLI_STRING, CLI_DEST(format), .arg = "F",
         .help = "xyz: extended XYZ (ASE, OVITO), frames concatenated\n"
                 "vtp: VTK XML PolyData (ParaView); a catalog gives one .vtp\n"
                 "per minimum and a .pvd index (--out NAME.pvd)\n"
                 "csv: one row per node, a frame column"},
        {"out", CLI_STRING, CLI_DEST(out), .arg = "FILE",
         .help = "output (default: standard output; required for a\n"
                 "catalog as vtp: NAME.pvd, frames NAME_0000.vtp, ...)"},
        {"minimum", CLI_INT, CLI_DEST(only), CLI_CLOSED, CLI_CLOSED, 0, 1000000000.0, .arg = "J",
         .help = "a catalog's minimum J only (pucker catalog list ids)"},
        {0},
    };
    int first = 0;
    int prc = cli_parse(cmd, table, argc, argv, &export_help, &first);
    if (prc != CLI_OK)
        return cli_exit_code(prc);
    pk_export_format fmt;
    pk_err err;
    if (!format) {
        cli_error(cmd, "--format xyz, vtp or csv is required");
        return CLI_USAGE;
    }
    if (pk_export_format_parse(format, &fmt, &err) != PK_OK) {
        cli_error(cmd, "--format: %s", err.msg);
        return CLI_USAGE;
    }
    const char *in = argv[first];
    /* a state file or a catalog: the state reader says which by the format attribute */
    pk_model *m = NULL;
    double *x = NULL;
    pk_state_info info;
    int rc = pk_state_load(in, &m, &x, &info, &err);
    if (rc == PK_OK) {
        if (only >= 0) {
            cli_error(cmd, "--minimum is for catalogs; '%s' is a state file", in);
            rc = CLI_USAGE;
        } else {
            rc = export_state(cmd, in, m, x, &info, fmt, out);
        }
        free(x);
        pk_model_destroy(m);
        return rc;
    }
    if (rc == PK_EIO) { /* missing or unreadable input: bad input (docs/robustness.md) */
        cli_error(cmd, "%s", err.msg);
        return CLI_USAGE;
    }
    return export_catalog(cmd, in, fmt, out, only);
}
