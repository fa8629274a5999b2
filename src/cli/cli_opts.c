/* The CLI's option tables: one table per command (name, kind, destination, range, help) drives
 * getopt_long, the strict number parsing and range checks (messages name the flag, the value and
 * the allowed range) and the generated --help. Tables may include shared fragments (the model and
 * relaxation flags of cli_util.c). */
#include "cli.h"

#include <getopt.h>
#include <limits.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Entries of t and of the tables it includes, in order, into out (the first cap of them); the
 * count of all of them. */
static size_t flatten(cli_opt *t, cli_opt **out, size_t n, size_t cap)
{
    for (cli_opt *o = t; o && o->kind != CLI_END; o++) {
        if (o->kind == CLI_INCLUDE)
            n = flatten(o->sub, out, n, cap);
        else if (o->kind != CLI_SECTION && n++ < cap)
            out[n - 1] = o;
    }
    return n;
}

/* "[1, 64]", "(0, 1)", "> 0", ">= 0": the range of o for messages. */
static void range_text(const cli_opt *o, char *buf, size_t cap)
{
    if (o->lo && o->hi)
        snprintf(buf, cap, "%c%.17g, %.17g%c", o->lo == CLI_OPEN ? '(' : '[', o->min, o->max,
                 o->hi == CLI_OPEN ? ')' : ']');
    else if (o->lo)
        snprintf(buf, cap, "%s %.17g", o->lo == CLI_OPEN ? ">" : ">=", o->min);
    else if (o->hi)
        snprintf(buf, cap, "%s %.17g", o->hi == CLI_OPEN ? "<" : "<=", o->max);
    else
        snprintf(buf, cap, "any");
}

int cli_in_range(const cli_opt *o, double v)
{
    if (o->lo == CLI_OPEN && !(v > o->min))
        return 0;
    if (o->lo == CLI_CLOSED && !(v >= o->min))
        return 0;
    if (o->hi == CLI_OPEN && !(v < o->max))
        return 0;
    if (o->hi == CLI_CLOSED && !(v <= o->max))
        return 0;
    return 1;
}

/* The range error: "--k must be > 0 (got -1)", "--fire-alpha0 must be in (0, 1) (got 2)", or for
 * integers "--hex: 0 is out of range [1, 100000]"; the entry's note is appended. */
int cli_range_error(const char *cmd, const cli_opt *o, const char *value)
{
    char r[96];
    range_text(o, r, sizeof r);
    const char *sep = o->note ? ": " : "", *note = o->note ? o->note : "";
    if (o->kind == CLI_INT)
        cli_error(cmd, "--%s: %s is out of range %s%s%s", o->name, value, r, sep, note);
    else if (o->lo && o->hi)
        cli_error(cmd, "--%s must be in %s (got %s)%s%s", o->name, r, value, sep, note);
    else
        cli_error(cmd, "--%s must be %s (got %s)%s%s", o->name, r, value, sep, note);
    return CLI_USAGE;
}

/* CLI_INT destinations are int, long or size_t (the same width as long or as int on the usual
 * data models; ranges of size_t destinations start at 0) */
static void store_int(const cli_opt *o, long v)
{
    if (o->dsize == sizeof(int))
        *(int *)o->dest = (int)v;
    else if (o->dsize == sizeof(long))
        *(long *)o->dest = v; /* long, or size_t of the same width (ranges are >= 0 there) */
}

static int parse_one(const char *cmd, cli_opt *o, const char *arg)
{
    char flag[80];
    snprintf(flag, sizeof flag, "--%s", o->name);
    switch (o->kind) {
    case CLI_FLAG:
        if (o->dest)
            *(int *)o->dest = o->set;
        return CLI_OK;
    case CLI_STRING:
        *(const char **)o->dest = arg;
        return CLI_OK;
    case CLI_INT: {
        long v;
        long lo = o->lo ? (long)o->min + (o->lo == CLI_OPEN) : LONG_MIN;
        long hi = o->hi ? (long)o->max - (o->hi == CLI_OPEN) : LONG_MAX;
        if (cli_parse_long(cmd, flag, arg, lo, hi, &v) != CLI_OK)
            return CLI_USAGE;
        store_int(o, v);
        return CLI_OK;
    }
    case CLI_DOUBLE: {
        double v;
        if (cli_parse_double(cmd, flag, arg, &v) != CLI_OK)
            return CLI_USAGE;
        if (!cli_in_range(o, v)) {
            char got[40];
            snprintf(got, sizeof got, "%g", v);
            return cli_range_error(cmd, o, got);
        }
        *(double *)o->dest = v;
        return CLI_OK;
    }
    case CLI_LIST:
        return cli_parse_longs(cmd, flag, arg, (size_t)o->set, (long *)o->dest);
    case CLI_ENUM: {
        char names[256] = "";
        for (const cli_choice *c = o->choices; c->name; c++) {
            if (strcmp(c->name, arg) == 0) {
                *(int *)o->dest = c->value;
                return CLI_OK;
            }
            size_t len = strlen(names);
            snprintf(names + len, sizeof names - len, "%s%s", len ? ", " : "", c->name);
        }
        cli_error(cmd, "%s: unknown value '%s' (one of: %s)", flag, arg, names);
        return CLI_USAGE;
    }
    case CLI_CUSTOM:
        return o->parse(cmd, o, arg);
    default:
        return CLI_USAGE;
    }
}

enum { MAX_OPTS = 96 };

int cli_parse(const char *cmd, cli_opt *table, int argc, char **argv, const cli_spec *help,
              int *first)
{
    cli_opt *flat[MAX_OPTS];
    size_t n = flatten(table, flat, 0, MAX_OPTS);
    if (n > MAX_OPTS) { /* a table of this program, not the user's input */
        cli_error(cmd, "%zu options: the parser holds at most %d", n, MAX_OPTS);
        return CLI_FAILED;
    }
    struct option lo[MAX_OPTS + 2];
    char shorts[2 * MAX_OPTS + 2] = ":";
    size_t ns = 1;
    for (size_t i = 0; i < n; i++) {
        int has_arg = flat[i]->kind == CLI_FLAG ? no_argument : required_argument;
        lo[i] = (struct option){flat[i]->name, has_arg, NULL, (int)(256 + i)};
        flat[i]->n_given = 0;
        if (flat[i]->short_name) {
            shorts[ns++] = flat[i]->short_name;
            if (has_arg == required_argument)
                shorts[ns++] = ':';
        }
    }
    shorts[ns] = '\0';
    lo[n] = (struct option){"help", no_argument, NULL, 1};
    memset(&lo[n + 1], 0, sizeof lo[n + 1]);
    optind = 1;
    opterr = 0;
    int c;
    while ((c = getopt_long(argc, argv, shorts, lo, NULL)) != -1) {
        if (c == 1) {
            cli_print_help(stdout, table, help);
            return CLI_HELP;
        }
        if (c == '?' || c == ':') {
            cli_error(cmd, "%s option '%s' (see pucker %s --help)",
                      c == ':' ? "missing value for" : "unknown", argv[optind - 1],
                      help && help->topic ? help->topic : cmd);
            return CLI_USAGE;
        }
        cli_opt *o = NULL;
        if (c >= 256 && (size_t)(c - 256) < n)
            o = flat[c - 256];
        for (size_t i = 0; !o && i < n; i++)
            if (flat[i]->short_name == c)
                o = flat[i];
        if (!o)
            return CLI_USAGE;
        int r = parse_one(cmd, o, optarg);
        if (r != CLI_OK)
            return r;
        o->n_given++;
        if (o->then && (r = o->then(cmd, o)) != CLI_OK)
            return r;
    }
    int n_args = argc - optind, max = help ? help->max_args : 0;
    if (n_args > max) {
        cli_error(cmd, "unexpected argument '%s'", argv[optind + max]);
        return CLI_USAGE;
    }
    if (help && n_args < help->min_args) {
        cli_error(cmd, "%s", help->args_msg ? help->args_msg : "missing arguments");
        return CLI_USAGE;
    }
    if (first)
        *first = optind;
    return CLI_OK;
}

int cli_given(cli_opt *table, const char *name)
{
    cli_opt *flat[MAX_OPTS];
    size_t n = flatten(table, flat, 0, MAX_OPTS), k = 0;
    n = n < MAX_OPTS ? n : MAX_OPTS;
    for (size_t i = 0; i < n; i++)
        if (!name || strcmp(flat[i]->name, name) == 0)
            k += (size_t)flat[i]->n_given;
    return (int)k;
}

cli_opt *cli_find(cli_opt *table, const char *name)
{
    cli_opt *flat[MAX_OPTS];
    size_t n = flatten(table, flat, 0, MAX_OPTS);
    n = n < MAX_OPTS ? n : MAX_OPTS;
    for (size_t i = 0; i < n; i++)
        if (strcmp(flat[i]->name, name) == 0)
            return flat[i];
    return NULL;
}

/* -- help -- */

/* Help text lines after the first start in column 25 like the first. */
static void print_lines(FILE *f, const char *text, int first_col)
{
    int col = first_col;
    for (const char *p = text; *p;) {
        const char *nl = strchr(p, '\n');
        size_t len = nl ? (size_t)(nl - p) : strlen(p);
        fprintf(f, "%*s%.*s\n", col, "", (int)len, p);
        col = 25;
        p += len + (nl != NULL);
    }
}

/* The option list; a section heading after options gets a blank line before it. */
static void print_table(FILE *f, const cli_opt *t, int *n_printed)
{
    for (const cli_opt *o = t; o && o->kind != CLI_END; o++) {
        if (o->kind == CLI_INCLUDE) {
            print_table(f, o->sub, n_printed);
            continue;
        }
        if (o->kind == CLI_SECTION) {
            fprintf(f, "%s%s\n", *n_printed ? "\n" : "", o->help);
            continue;
        }
        ++*n_printed;
        if (!o->help)
            continue; /* an alias, documented with its main entry */
        char head[80];
        if (o->short_name)
            snprintf(head, sizeof head, "-%c, --%s %s", o->short_name, o->name,
                     o->arg ? o->arg : "");
        else if (o->kind == CLI_FLAG)
            snprintf(head, sizeof head, "--%s", o->name);
        else
            snprintf(head, sizeof head, "--%s %s", o->name, o->arg ? o->arg : "X");
        int w = (int)strlen(head);
        if (w <= 22) {
            fprintf(f, "  %-22s ", head);
            print_lines(f, o->help, 0);
        } else {
            fprintf(f, "  %s\n", head);
            print_lines(f, o->help, 25);
        }
    }
}

void cli_print_help(FILE *f, const cli_opt *table, const cli_spec *help)
{
    if (help && help->before)
        fputs(help->before, f);
    int n_printed = 0;
    print_table(f, table, &n_printed);
    if (help && help->after)
        fputs(help->after, f);
}
