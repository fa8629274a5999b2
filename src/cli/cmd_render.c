/* pucker render: pictures of a relaxed state saved by `relax --save` — a top-down impurity map
 * (up red, down blue) or a perspective view with a vertical magnification — as SVG, or PNG via
 * rsvg-convert (Debian package librsvg2-bin). */
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "cli.h"
#include "pucker/render.h"

static void render_help(void)
{
    printf("usage: pucker render STATE.h5 --out FILE.svg|FILE.png [options]\n\n"
           "Draw a state written by `pucker relax --save`.\n\n"
           "  --out FILE             output; .svg is written directly, .png is converted with\n"
           "                         rsvg-convert (apt-get install librsvg2-bin)\n"
           "  --view top|perspective top-down impurity map (default) or shaded 3D view\n"
           "  --magnify M            perspective: vertical magnification (default 10)\n"
           "  --elevation DEG        perspective: camera elevation (default 35)\n"
           "  --azimuth DEG          perspective: camera azimuth (default -60)\n"
           "  --tiles T              top view: T x T periodic copies (default 1)\n"
           "  --width PX             image width (default 800)\n"
           "  --title TEXT           caption\n");
}

static int ends_with(const char *s, const char *suf)
{
    size_t a = strlen(s), b = strlen(suf);
    return a >= b && strcmp(s + a - b, suf) == 0;
}

int cmd_render(int argc, char **argv)
{
    const char *cmd = "render";
    static const struct option opts[] = {
        {"out", required_argument, NULL, 'o'},     {"view", required_argument, NULL, 'v'},
        {"magnify", required_argument, NULL, 'm'}, {"elevation", required_argument, NULL, 'e'},
        {"azimuth", required_argument, NULL, 'a'}, {"tiles", required_argument, NULL, 't'},
        {"width", required_argument, NULL, 'w'},   {"title", required_argument, NULL, 'T'},
        {"help", no_argument, NULL, 'h'},          {NULL, 0, NULL, 0},
    };
    pk_render_opts ro = pk_render_opts_default();
    const char *out = NULL;
    long v;
    optind = 1;
    opterr = 0;
    int c;
    while ((c = getopt_long(argc, argv, ":", opts, NULL)) != -1) {
        int r = CLI_OK;
        switch (c) {
        case 'h':
            render_help();
            return CLI_OK;
        case 'o':
            out = optarg;
            break;
        case 'v':
            if (strcmp(optarg, "top") == 0)
                ro.kind = PK_RENDER_TOP;
            else if (strcmp(optarg, "perspective") == 0)
                ro.kind = PK_RENDER_PERSPECTIVE;
            else {
                cli_error(cmd, "--view: expected top or perspective, got '%s'", optarg);
                return CLI_USAGE;
            }
            break;
        case 'm':
            r = cli_parse_double(cmd, "--magnify", optarg, &ro.magnify);
            break;
        case 'e':
            r = cli_parse_double(cmd, "--elevation", optarg, &ro.elevation_deg);
            break;
        case 'a':
            r = cli_parse_double(cmd, "--azimuth", optarg, &ro.azimuth_deg);
            break;
        case 't':
            r = cli_parse_long(cmd, "--tiles", optarg, 1, 8, &v);
            ro.tiles = (int)v;
            break;
        case 'w':
            r = cli_parse_long(cmd, "--width", optarg, 50, 20000, &v);
            ro.width_px = (int)v;
            break;
        case 'T':
            ro.title = optarg;
            break;
        default:
            cli_option_error(cmd, c, argv[optind - 1]);
            return CLI_USAGE;
        }
        if (r != CLI_OK)
            return CLI_USAGE;
    }
    if (optind != argc - 1) {
        cli_error(cmd, "give exactly one state file (pucker render STATE.h5 --out FILE)");
        return CLI_USAGE;
    }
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
    pk_state_info info;
    pk_err err;
    int rc = pk_state_load(argv[optind], &m, &x, &info, &err);
    if (rc != PK_OK) {
        cli_error(cmd, "%s", err.msg);
        return rc == PK_EIO ? CLI_FAILED : CLI_USAGE;
    }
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
        cli_error(cmd, "%s", err.msg);
        unlink(svg);
        rc = CLI_FAILED;
        goto done;
    }
    rc = CLI_OK;
    if (png) {
        pid_t pid = fork();
        if (pid == 0) {
            execlp("rsvg-convert", "rsvg-convert", "-o", out, svg, (char *)NULL);
            _exit(127);
        }
        int st = 0;
        if (pid < 0 || waitpid(pid, &st, 0) < 0 || !WIFEXITED(st) || WEXITSTATUS(st) != 0) {
            cli_error(cmd, "PNG output needs rsvg-convert (apt-get install -y librsvg2-bin); "
                           "or write .svg");
            rc = CLI_FAILED;
        }
        unlink(svg);
    }
done:
    free(svg);
    free(x);
    pk_model_destroy(m);
    return rc;
}
