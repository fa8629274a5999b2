/* pucker render: pictures of a relaxed state saved by `relax --save` — a top-down impurity map
 * (up red, down blue) or a perspective view with a vertical magnification — as SVG, or PNG via
 * rsvg-convert (Debian package librsvg2-bin). */
#include <spawn.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "cli.h"
#include "pucker/render.h"

extern char **environ; /* POSIX: the environment handed to rsvg-convert */

static const cli_spec render_help = {
    .before = "usage: pucker render STATE.h5 --out FILE.svg|FILE.png [options]\n\n"
              "Draw a state written by `pucker relax --save`.\n\n",
    .min_args = 1,
    .max_args = 1,
    .args_msg = "give exactly one state file (pucker render STATE.h5 --out FILE)"};

static const cli_choice views[] = {
    {"top", PK_RENDER_TOP},
    {"perspective", PK_RENDER_PERSPECTIVE},
    {NULL, 0},
};

static int ends_with(const char *s, const char *suf)
{
    size_t a = strlen(s), b = strlen(suf);
    return a >= b && strcmp(s + a - b, suf) == 0;
}

int cmd_render(int argc, char **argv)
{
    const char *cmd = "render";
    pk_render_opts ro = pk_render_opts_default();
    const char *out = NULL;
    cli_opt table[] = {
        {"out", CLI_STRING, CLI_DEST(out), .arg = "FILE",
         .help = "output; .svg is written directly, .png is converted with\n"
                 "rsvg-convert (apt-get install librsvg2-bin)"},
        {"view", CLI_ENUM, CLI_DEST(ro.kind), .choices = views, .arg = "top|perspective",
         .help = "top-down impurity map (default) or shaded 3D view"},
        {"magnify", CLI_DOUBLE, CLI_DEST(ro.magnify), .arg = "M",
         .help = "perspective: vertical magnification (default 10)"},
        {"elevation", CLI_DOUBLE, CLI_DEST(ro.elevation_deg), .arg = "DEG",
         .help = "perspective: camera elevation (default 35)"},
        {"azimuth", CLI_DOUBLE, CLI_DEST(ro.azimuth_deg), .arg = "DEG",
         .help = "perspective: camera azimuth (default -60)"},
        {"tiles", CLI_INT, CLI_DEST(ro.tiles), CLI_CLOSED, CLI_CLOSED, 1, 8, .arg = "T",
         .help = "top view: T x T periodic copies (default 1)"},
        {"width", CLI_INT, CLI_DEST(ro.width_px), CLI_CLOSED, CLI_CLOSED, 50, 20000, .arg = "PX",
         .help = "image width (default 800)"},
        {"title", CLI_STRING, CLI_DEST(ro.title), .arg = "TEXT", .help = "caption"},
        {0},
    };
    int first, rc = cli_parse(cmd, table, argc, argv, &render_help, &first);
    if (rc != CLI_OK)
        return cli_exit_code(rc);
    if (!out) {
        cli_error(cmd, "--out FILE.svg or FILE.png is required");
        return CLI_USAGE;
    }
    int png = ends_with(out, ".png");
    if (!png && !ends_with(out, ".svg")) {
        cli_error(cmd, "--out '%s': the name must end in .svg or .png", out);
        return CLI_USAGE;
    }
    pk_model *m = NULL;
    double *x = NULL;
    pk_err err;
    if ((rc = cli_load_state(cmd, NULL, argv[first], &m, &x, NULL)) != CLI_OK)
        return rc;
    size_t len = strlen(out);
    char *svg = malloc(len + 32);
    if (!svg) {
        rc = CLI_FAILED;
        goto done;
    }
    if (png)
        snprintf(svg, len + 32, "%s.tmp.%ld.svg", out, (long)getpid());
    else
        snprintf(svg, len + 32, "%s", out);
    FILE *f = fopen(svg, "w");
    if (!f) {
        cli_error(cmd, "cannot write '%s'", svg);
        rc = CLI_FAILED;
        goto done;
    }
    int r = pk_render_svg(m, x, NULL, &ro, f, &err);
    if (fclose(f) != 0 && r == PK_OK)
        r = pk_err_set(&err, PK_EIO, "write error on '%s'", svg);
    if (r != PK_OK) {
        cli_error(cmd, "'%s': %s", svg, err.msg);
        unlink(svg);
        rc = CLI_FAILED;
        goto done;
    }
    rc = CLI_OK;
    if (png) {
        /* rsvg-convert as a program (posix_spawnp: no fork of this process's threads) */
        char *out_arg = strdup(out); /* posix_spawnp takes char *const argv[] */
        char *args[] = {"rsvg-convert", "-o", out_arg, svg, NULL};
        pid_t pid;
        int st = 0;
        if (!out_arg || posix_spawnp(&pid, "rsvg-convert", NULL, NULL, args, environ) != 0 ||
            waitpid(pid, &st, 0) < 0 || !WIFEXITED(st) || WEXITSTATUS(st) != 0) {
            cli_error(cmd, "PNG output needs rsvg-convert (apt-get install -y librsvg2-bin); "
                           "or write .svg");
            rc = CLI_FAILED;
        }
        free(out_arg);
        unlink(svg);
    }
done:
    free(svg);
    free(x);
    pk_model_destroy(m);
    return rc;
}
