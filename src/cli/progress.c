/* Progress of the long commands on stderr, one module for all of them: --progress text (the
 * "pucker <cmd>: ..." lines, the default), json (one JSON object per line, for workflow tools;
 * docs/cli.md) or none (= --quiet). The JSON lines are made by jansson through json_out.c and
 * written with one fwrite each, so lines from the scan's worker threads (called under the
 * library's lock) never interleave. */
#include "cli.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>

static const cli_choice modes[] = {
    {"text", CLI_PROGRESS_TEXT},
    {"json", CLI_PROGRESS_JSON},
    {"none", CLI_PROGRESS_NONE},
    {NULL, 0},
};

/* The command running with --progress json, if any: its errors become error events. One command
 * runs per process, so this is the CLI's only such state (the library has none). */
static const cli_progress *json_active;

void cli_progress_init(cli_progress *p, const char *cmd)
{
    memset(p, 0, sizeof *p);
    p->cmd = cmd;
    p->mode = CLI_PROGRESS_TEXT;
    p->t0 = cli_wall();
    p->table[0] = (cli_opt){"progress",
                            CLI_ENUM,
                            CLI_DEST(p->mode),
                            .choices = modes,
                            .arg = "text|json|none",
                            .help = "progress on stderr: text lines (default), one JSON object\n"
                                    "per line (docs/cli.md), or none (= --quiet)"};
    p->table[1] = (cli_opt)CLI_ON("quiet", p->quiet, "no progress lines on stderr");
    p->table[2] = (cli_opt){0};
}

/* Begin a JSON line: the event and the command. */
static void json_head(cli_json *j, const cli_progress *p, const char *event)
{
    cli_json_begin(j, stderr);
    cli_json_str(j, "event", event);
    cli_json_str(j, "command", p->cmd);
}

/* cli_error's hook in json mode: an error event. */
static int error_event(const char *cmd, const char *msg)
{
    const cli_progress *p = json_active;
    if (!p || strcmp(cmd, p->cmd) != 0)
        return 0;
    cli_json j;
    json_head(&j, p, "error");
    cli_json_str(&j, "message", msg);
    cli_json_end_line(&j);
    return 1;
}

int cli_progress_start(cli_progress *p)
{
    if (p->quiet && cli_given(p->table, "progress") && p->mode != CLI_PROGRESS_NONE) {
        cli_error(p->cmd,
                  "--quiet and --progress %s exclude each other (--quiet is "
                  "--progress none)",
                  p->mode == CLI_PROGRESS_JSON ? "json" : "text");
        return CLI_USAGE;
    }
    if (p->quiet)
        p->mode = CLI_PROGRESS_NONE;
    p->t0 = cli_wall();
    p->started = 1;
    json_active = p->mode == CLI_PROGRESS_JSON ? p : NULL;
    cli_set_error_hook(json_active ? error_event : NULL);
    return CLI_OK;
}

int cli_progress_on(const cli_progress *p)
{
    return p->mode != CLI_PROGRESS_NONE;
}

__attribute__((format(printf, 2, 0))) static void text_line(const cli_progress *p, const char *fmt,
                                                            va_list ap)
{
    char msg[1024];
    vsnprintf(msg, sizeof msg, fmt, ap);
    cli_info(p->cmd, "%s", msg);
}

void cli_progress_info(cli_progress *p, const char *fmt, ...)
{
    if (p->mode == CLI_PROGRESS_NONE)
        return;
    va_list ap;
    va_start(ap, fmt);
    if (p->mode == CLI_PROGRESS_TEXT) {
        text_line(p, fmt, ap);
    } else {
        char msg[1024];
        vsnprintf(msg, sizeof msg, fmt, ap);
        cli_json j;
        json_head(&j, p, "info");
        cli_json_str(&j, "message", msg);
        cli_json_num(&j, "elapsed_s", cli_wall() - p->t0);
        cli_json_end_line(&j);
    }
    va_end(ap);
}

void cli_progress_count(cli_progress *p, size_t done, size_t total)
{
    p->done = done;
    p->total = total;
    cli_rate(p->t0, done, total, &p->rate, &p->eta);
}

void cli_progress_step(cli_progress *p, const char *item, const char *status, const char *fmt, ...)
{
    if (p->mode == CLI_PROGRESS_NONE)
        return;
    if (p->mode == CLI_PROGRESS_TEXT) {
        if (!fmt) /* a step without a text line */
            return;
        va_list ap;
        va_start(ap, fmt);
        text_line(p, fmt, ap);
        va_end(ap);
        return;
    }
    cli_json j;
    json_head(&j, p, "progress");
    cli_json_int(&j, "done", (long)p->done);
    cli_json_int(&j, "total", (long)p->total);
    cli_json_num(&j, "rate", p->rate);
    cli_json_num(&j, "eta_s", p->eta);
    cli_json_num(&j, "elapsed_s", cli_wall() - p->t0);
    cli_json_str(&j, "item", item ? item : "");
    cli_json_str(&j, "status", status ? status : "");
    cli_json_end_line(&j);
}

int cli_progress_end(cli_progress *p, int rc)
{
    if (json_active == p) {
        json_active = NULL;
        cli_set_error_hook(NULL);
    }
    if (p->mode != CLI_PROGRESS_JSON || !p->started)
        return rc;
    p->started = 0;
    static const char *const names[] = {"ok", "failed", "usage"};
    cli_json j;
    json_head(&j, p, "end");
    cli_json_int(&j, "done", (long)p->done);
    cli_json_int(&j, "total", (long)p->total);
    cli_json_num(&j, "elapsed_s", cli_wall() - p->t0);
    cli_json_str(&j, "status", rc >= 0 && rc <= 2 ? names[rc] : "failed");
    cli_json_int(&j, "exit", rc);
    cli_json_end_line(&j);
    return rc;
}
