/* JSON output of the CLI, built with jansson and written in one piece (the only file that uses
 * jansson). The writer keeps a stack of open containers: members go into the innermost one, so a
 * container is always closed with its own bracket. Doubles are written with 17 significant digits
 * (they read back to the same bits); non-finite numbers, which JSON cannot express, become null. */
#include "cli.h"

#include <jansson.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* JSON_REAL_PRECISION(17): %.17g, enough digits to round-trip every double. */
#define DUMP_FLAGS (JSON_COMPACT | JSON_REAL_PRECISION(17))

static json_t *top(const cli_json *j)
{
    return j->depth > 0 ? (json_t *)j->stack[j->depth - 1] : NULL;
}

/* Add v (a new reference, may be NULL after an allocation failure) to the innermost container:
 * under key in an object, appended in an array. */
static void add(cli_json *j, const char *key, json_t *v)
{
    json_t *t = top(j);
    if (!v || !t) {
        j->failed = 1;
        json_decref(v);
        return;
    }
    int bad =
        json_is_object(t) ? json_object_set_new(t, key ? key : "", v) : json_array_append_new(t, v);
    if (bad)
        j->failed = 1;
}

/* A JSON string of s; bytes that are not valid UTF-8 (a file name in another encoding) are
 * written as '?' rather than dropping the member. */
static json_t *string_of(const char *s)
{
    json_t *v = json_string(s ? s : "");
    if (v)
        return v;
    char *copy = strdup(s);
    if (!copy)
        return NULL;
    for (char *p = copy; *p; p++)
        if ((unsigned char)*p >= 0x80)
            *p = '?';
    v = json_string(copy);
    free(copy);
    return v;
}

static json_t *number_of(double v)
{
    return isfinite(v) ? json_real(v) : json_null();
}

void cli_json_begin(cli_json *j, FILE *f)
{
    memset(j, 0, sizeof *j);
    j->f = f;
    json_t *root = json_object();
    if (!root) {
        j->failed = 1;
        return;
    }
    j->stack[0] = root;
    j->depth = 1;
}

/* Free the document (also the containers still open). */
static void release(cli_json *j)
{
    json_t *root = j->depth > 0 ? (json_t *)j->stack[0] : NULL;
    j->lost = 0;
    while (j->depth > 1) /* containers still open hold a reference each */
        cli_json_close(j);
    json_decref(root);
    memset(j->stack, 0, sizeof j->stack);
    j->depth = 0;
}

int cli_json_end(cli_json *j)
{
    json_t *root = j->depth > 0 ? (json_t *)j->stack[0] : NULL;
    int bad =
        j->failed || !root || json_dumpf(root, j->f, DUMP_FLAGS) != 0 || fputc('\n', j->f) == EOF;
    release(j);
    return bad ? CLI_FAILED : CLI_OK;
}

int cli_json_end_line(cli_json *j)
{
    json_t *root = j->depth > 0 ? (json_t *)j->stack[0] : NULL;
    size_t n = !j->failed && root ? json_dumpb(root, NULL, 0, DUMP_FLAGS) : 0;
    char *line = n ? malloc(n + 1) : NULL;
    int bad = !line || json_dumpb(root, line, n, DUMP_FLAGS) != n;
    if (!bad) {
        line[n] = '\n';
        bad = fwrite(line, 1, n + 1, j->f) != n + 1;
    }
    free(line);
    release(j);
    return bad ? CLI_FAILED : CLI_OK;
}

void cli_json_num(cli_json *j, const char *key, double v)
{
    add(j, key, number_of(v));
}

void cli_json_int(cli_json *j, const char *key, long v)
{
    add(j, key, json_integer((json_int_t)v));
}

void cli_json_bool(cli_json *j, const char *key, int v)
{
    add(j, key, json_boolean(v));
}

void cli_json_null(cli_json *j, const char *key)
{
    add(j, key, json_null());
}

void cli_json_str(cli_json *j, const char *key, const char *v)
{
    add(j, key, string_of(v));
}

void cli_json_open(cli_json *j, const char *key, char bracket)
{
    json_t *c = bracket == '[' ? json_array() : json_object();
    if (!c || j->depth >= CLI_JSON_MAX_DEPTH) {
        /* too deep or out of memory: members go to the current container, the output is
         * reported as failed at the end */
        j->failed = 1;
        json_decref(c);
        j->lost++;
        return;
    }
    json_incref(c); /* one reference for the parent, one while it is open */
    add(j, key, c);
    j->stack[j->depth++] = c;
}

void cli_json_close(cli_json *j)
{
    if (j->lost > 0) {
        j->lost--;
        return;
    }
    if (j->depth > 1) {
        json_decref((json_t *)j->stack[--j->depth]);
        j->stack[j->depth] = NULL;
    }
}

void cli_json_elem_num(cli_json *j, double v)
{
    add(j, NULL, number_of(v));
}

void cli_json_elem_int(cli_json *j, long v)
{
    add(j, NULL, json_integer((json_int_t)v));
}

void cli_json_elem_str(cli_json *j, const char *v)
{
    add(j, NULL, string_of(v));
}

void cli_json_ints(cli_json *j, const char *key, const long *v, size_t n)
{
    cli_json_open(j, key, '[');
    for (size_t i = 0; i < n; i++)
        cli_json_elem_int(j, v[i]);
    cli_json_close(j);
}

void cli_json_nums(cli_json *j, const char *key, const double *v, size_t n)
{
    cli_json_open(j, key, '[');
    for (size_t i = 0; i < n; i++)
        cli_json_elem_num(j, v[i]);
    cli_json_close(j);
}
