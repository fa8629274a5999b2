/* Shared helpers of the pucker test suite. */
#include "testutil.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>

double tu_rand(uint64_t *s)
{
    *s ^= *s >> 12;
    *s ^= *s << 25;
    *s ^= *s >> 27;
    uint64_t r = *s * 2685821657736338717ULL;
    return (double)(r >> 11) / 9007199254740992.0 * 2.0 - 1.0;
}

pk_model *tu_model(pk_lattice_kind kind, pk_cell cell, pk_impurities imp, double eps, double k,
                   double kappa_tilde)
{
    pk_params p = {eps, k, kappa_tilde};
    pk_err err = {0, ""};
    pk_model *m = pk_model_create(kind, &cell, &imp, &p, &err);
    if (!m)
        fail_msg("pk_model_create: %s", err.msg);
    return m;
}

double *tu_perturbed_state(const pk_model *m, double amp, double strain, uint64_t seed)
{
    size_t n = pk_model_n_dof(m), nn = pk_model_n_nodes(m);
    double *x = malloc(n * sizeof *x);
    assert_non_null(x);
    pk_model_reference_state(m, x);
    uint64_t s = seed ? seed : 1;
    for (size_t i = 0; i < 3 * nn; i++)
        x[i] += amp * tu_rand(&s);
    for (size_t i = 3 * nn; i < n; i++)
        x[i] = strain * tu_rand(&s);
    return x;
}

/* Run $PUCKER with args and the given stderr redirection; stdout (and stderr if redirected
 * there) into out. */
static int run_cli(const char *args, const char *redirect, char *out, size_t cap)
{
    const char *bin = getenv("PUCKER");
    if (!bin || !*bin)
        bin = "./pucker";
    char cmd[4096];
    snprintf(cmd, sizeof cmd, "%s %s %s", bin, args, redirect);
    FILE *p = popen(cmd, "r");
    if (!p)
        return -1;
    size_t n = fread(out, 1, cap - 1, p);
    out[n] = '\0';
    while (fgetc(p) != EOF) {
    }
    int st = pclose(p);
    /* a sanitizer build of the CLI reports undefined behaviour on stderr only: never let a
     * test that expects a failure swallow it */
    if (strstr(out, ": runtime error: ") || strstr(out, "ERROR: AddressSanitizer") ||
        strstr(out, "ERROR: LeakSanitizer"))
        fail_msg("sanitizer report from pucker %s:\n%s", args, out);
    if (st == -1 || !WIFEXITED(st))
        return -1;
    return WEXITSTATUS(st);
}

int tu_run_cli(const char *args, char *out, size_t cap)
{
    return run_cli(args, "2>&1", out, cap);
}

int tu_run_cli_stdout(const char *args, char *out, size_t cap)
{
    return run_cli(args, "2>/dev/null", out, cap);
}

/* -- CSV -- */

/* Start of the header line (the first line not starting with '#'). */
static const char *csv_header(const char *csv)
{
    const char *p = csv;
    while (*p == '#') {
        p = strchr(p, '\n');
        if (!p)
            fail_msg("CSV without a header line:\n%s", csv);
        p++;
    }
    return p;
}

/* Copy field i of the line at p (quotes removed, "" inside quotes is one quote); 0 if the line
 * has fewer fields. */
static int csv_field(const char *p, size_t i, char *buf, size_t cap)
{
    size_t f = 0;
    while (1) {
        size_t n = 0;
        int quoted = *p == '"';
        if (quoted)
            p++;
        while (*p && (quoted || (*p != ',' && *p != '\n'))) {
            if (quoted && *p == '"') {
                if (p[1] == '"')
                    p++;
                else {
                    quoted = 0;
                    p++;
                    continue;
                }
            }
            if (f == i && n + 1 < cap)
                buf[n++] = *p;
            p++;
        }
        if (f == i) {
            buf[n] = '\0';
            return 1;
        }
        if (*p != ',')
            return 0;
        p++;
        f++;
    }
}

size_t tu_csv_rows(const char *csv)
{
    const char *p = strchr(csv_header(csv), '\n');
    size_t n = 0;
    while (p && p[1]) {
        n++;
        p = strchr(p + 1, '\n');
    }
    return n;
}

const char *tu_csv_str(const char *csv, size_t row, const char *col, char *buf, size_t cap)
{
    const char *h = csv_header(csv);
    size_t i = 0;
    char name[128];
    while (1) {
        if (!csv_field(h, i, name, sizeof name))
            fail_msg("CSV has no column '%s':\n%s", col, csv);
        if (strcmp(name, col) == 0)
            break;
        i++;
    }
    const char *p = strchr(h, '\n');
    for (size_t r = 0; p && r < row; r++)
        p = strchr(p + 1, '\n');
    if (!p || !p[1])
        fail_msg("CSV has no data row %zu:\n%s", row, csv);
    if (!csv_field(p + 1, i, buf, cap))
        fail_msg("CSV row %zu has no field '%s':\n%s", row, col, csv);
    return buf;
}

double tu_csv_num(const char *csv, size_t row, const char *col)
{
    char buf[128], *end;
    tu_csv_str(csv, row, col, buf, sizeof buf);
    double v = strtod(buf, &end);
    if (end == buf || *end)
        fail_msg("CSV field '%s' of row %zu is not a number: '%s'", col, row, buf);
    return v;
}

/* -- JSON -- */

json_t *tu_json_parse(const char *text)
{
    json_error_t e;
    json_t *j = json_loads(text, 0, &e);
    if (!j)
        fail_msg("not valid JSON (%s at line %d, column %d):\n%s", e.text, e.line, e.column, text);
    return j;
}

double tu_json_num(const json_t *o, const char *key)
{
    json_t *v = json_object_get(o, key);
    if (!v || !json_is_number(v))
        fail_msg("JSON member '%s' missing or not a number", key);
    return json_number_value(v);
}

int tu_tmpdir_create(char *dir, size_t cap, const char *tag)
{
    int len = snprintf(dir, cap, "/tmp/pucker-%s-XXXXXX", tag);
    if (len < 0 || (size_t)len >= cap)
        return -1;
    return mkdtemp(dir) ? 0 : -1;
}

int tu_tmpdir_remove(const char *dir)
{
    char cmd[300];
    int len = snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    if (len < 0 || (size_t)len >= sizeof cmd)
        return -1;
    return system(cmd) == 0 ? 0 : -1;
}
