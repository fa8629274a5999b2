/* Shared helpers of the pucker test suite. */
#include "testutil.h"

#include <dirent.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include <lapacke.h>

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

/* args formatted into buf (cap bytes), or the test fails */
static void format_args(char *buf, size_t cap, const char *fmt, va_list ap)
{
    int n = vsnprintf(buf, cap, fmt, ap);
    if (n < 0 || (size_t)n >= cap)
        fail_msg("command line too long: %s", fmt);
}

char *tu_cli_stdout(char *out, size_t cap, int want, const char *fmt, ...)
{
    char args[2048];
    va_list ap;
    va_start(ap, fmt);
    format_args(args, sizeof args, fmt, ap);
    va_end(ap);
    int st = tu_run_cli_stdout(args, out, cap);
    if (st != want)
        fail_msg("pucker %s: exit %d, want %d\n%.3000s", args, st, want, out);
    return out;
}

json_t *tu_cli_json(char *out, size_t cap, const char *fmt, ...)
{
    char args[2048];
    va_list ap;
    va_start(ap, fmt);
    format_args(args, sizeof args, fmt, ap);
    va_end(ap);
    return tu_json_parse(tu_cli_stdout(out, cap, 0, "%s", args));
}

void tu_cli_fails(char *out, size_t cap, int want, const char *word, const char *fmt, ...)
{
    char args[2048];
    va_list ap;
    va_start(ap, fmt);
    format_args(args, sizeof args, fmt, ap);
    va_end(ap);
    int st = tu_run_cli(args, out, cap);
    if (st != want || !strstr(out, ": error: ") || !strstr(out, word))
        fail_msg("pucker %s: exit %d (want %d), message must name '%s':\n%.3000s", args, st, want,
                 word, out);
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

void tu_cli_ok(const char *fmt, ...)
{
    char args[1024], out[1 << 14];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(args, sizeof args, fmt, ap);
    va_end(ap);
    int st = tu_run_cli(args, out, sizeof out);
    if (st != 0)
        fail_msg("'%s': exit %d: %s", args, st, out);
}

/* -- files -- */

int tu_copy_file(const char *from, const char *to)
{
    char cmd[1024];
    snprintf(cmd, sizeof cmd, "cp '%s' '%s'", from, to);
    return system(cmd);
}

unsigned char *tu_slurp(const char *path, size_t *n)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    fseek(f, 0, SEEK_END);
    long len = ftell(f);
    fseek(f, 0, SEEK_SET);
    unsigned char *b = malloc(len > 0 ? (size_t)len : 1);
    *n = b ? fread(b, 1, (size_t)len, f) : 0;
    fclose(f);
    return b;
}

void tu_subst(char *dst, size_t cap, const char *tmpl, const char *arg)
{
    const char *at = strstr(tmpl, "%s");
    if (!at)
        snprintf(dst, cap, "%s", tmpl);
    else
        snprintf(dst, cap, "%.*s%s%s", (int)(at - tmpl), tmpl, arg, at + 2);
}

/* -- relaxed states and dense Hessians -- */

double *tu_relaxed(const pk_model *m, const signed char *spins, double dz, int flat,
                   double grad_tol, double *energy)
{
    size_t n = pk_model_n_dof(m);
    double *x = malloc(n * sizeof *x);
    assert_non_null(x);
    pk_model_reference_state(m, x);
    pk_spins_apply(m, spins, dz, x);
    pk_err err = {0, ""};
    pk_relax_opts ro = pk_relax_opts_default();
    ro.grad_tol = grad_tol;
    pk_relax_result rr;
    for (int pass = flat == 2 ? 0 : 1; pass < 2; pass++) {
        ro.flat = pass == 0 || flat == 1;
        if (pk_relax(m, x, &ro, &rr, &err) != PK_OK)
            fail_msg("pk_relax: %s", err.msg);
        assert_true(rr.converged);
    }
    *energy = rr.energy;
    return x;
}

void tu_fd_hessian_eigen(const pk_model *m, double *x, const size_t *idx, int n, double h,
                         double *w)
{
    size_t nd = pk_model_n_dof(m);
    double *gp = malloc(nd * sizeof *gp), *gm = malloc(nd * sizeof *gm);
    double *H = malloc((size_t)n * (size_t)n * sizeof *H);
    assert_true(gp && gm && H);
    pk_evaluator *ev = pk_evaluator_create(m, NULL);
    assert_non_null(ev);
    for (int j = 0; j < n; j++) {
        size_t c = idx[j];
        double v = x[c];
        x[c] = v + h;
        pk_energy_eval(ev, x, gp, NULL);
        x[c] = v - h;
        pk_energy_eval(ev, x, gm, NULL);
        x[c] = v;
        for (int i = 0; i < n; i++)
            H[(size_t)i * (size_t)n + (size_t)j] = (gp[idx[i]] - gm[idx[i]]) / (2.0 * h);
    }
    for (int i = 0; i < n; i++)
        for (int j = 0; j < i; j++) {
            size_t a = (size_t)i * (size_t)n + (size_t)j, b = (size_t)j * (size_t)n + (size_t)i;
            H[a] = H[b] = 0.5 * (H[a] + H[b]);
        }
    assert_int_equal(LAPACKE_dsyev(LAPACK_ROW_MAJOR, 'N', 'U', n, H, n, w), 0);
    pk_evaluator_destroy(ev);
    free(gp);
    free(gm);
    free(H);
}

/* -- networks -- */

void tu_enumerate_22(const char *path, int max_impurities)
{
    tu_cli_ok("enumerate --array 2,2 --gamma 60 --max-impurities %d --method lbfgs --polish "
              "--threads 1 --quiet --catalog %s",
              max_impurities, path);
}

static pk_network *open_network(const char *path)
{
    pk_err err = {0, ""};
    pk_network *n = pk_network_open_read(path, &err);
    if (!n)
        fail_msg("%s", err.msg);
    return n;
}

void tu_assert_same_network(const char *pa, const char *pb, const char *what)
{
    pk_network *a = open_network(pa), *b = open_network(pb);
    assert_true(pk_network_n_saddles(a) > 0);
    assert_int_equal(pk_network_n_saddles(a), pk_network_n_saddles(b));
    for (size_t i = 0; i < pk_network_n_saddles(a); i++) {
        pk_saddle_rec ra, rb;
        pk_network_get_saddle(a, i, &ra, NULL);
        pk_network_get_saddle(b, i, &rb, NULL);
        if (memcmp(&ra, &rb, sizeof ra) != 0)
            fail_msg("%s: row %zu differs (energy %.17g vs %.17g)", what, i, ra.energy, rb.energy);
        if (ra.n_dof > 0) {
            size_t nd = (size_t)ra.n_dof;
            double *xa = malloc(nd * sizeof *xa), *xb = malloc(nd * sizeof *xb);
            assert_true(xa && xb);
            assert_int_equal(pk_network_read_coords(a, i, xa, nd, NULL), PK_OK);
            assert_int_equal(pk_network_read_coords(b, i, xb, nd, NULL), PK_OK);
            assert_memory_equal(xa, xb, nd * sizeof *xa);
            free(xa);
            free(xb);
        }
    }
    assert_int_equal(pk_network_n_minima(a), pk_network_n_minima(b));
    for (size_t j = 0; j < pk_network_n_minima(a); j++) {
        pk_minimum_rec ma, mb;
        pk_network_get_minimum(a, j, &ma, NULL);
        pk_network_get_minimum(b, j, &mb, NULL);
        assert_memory_equal(&ma, &mb, sizeof ma);
    }
    pk_network_close(a);
    pk_network_close(b);
}

/* -- the paper's Ising states -- */

const double tu_ising_state_corr[7][3] = {{1, 1, 1},
                                          {-1. / 3, -1. / 3, 1},
                                          {-1. / 3, 1, -1. / 3},
                                          {1. / 3, -1. / 3, -1. / 3},
                                          {-1. / 3, 1. / 3, -1. / 3},
                                          {0, -1. / 3, -1. / 3},
                                          {1. / 3, 0, -1. / 3}};

/* -- MPI jobs -- */

pid_t tu_rank_pid(pid_t parent, int rank)
{
    char want[48];
    snprintf(want, sizeof want, "OMPI_COMM_WORLD_RANK=%d", rank);
    DIR *d = opendir("/proc");
    pid_t found = -1;
    struct dirent *e;
    while (d && found < 0 && (e = readdir(d))) {
        pid_t p = (pid_t)atol(e->d_name);
        if (p <= 0)
            continue;
        char path[64], buf[4096];
        snprintf(path, sizeof path, "/proc/%d/stat", (int)p);
        FILE *f = fopen(path, "r");
        int ppid = -1;
        if (f) {
            if (fgets(buf, sizeof buf, f)) {
                char *rp = strrchr(buf, ')'); /* after the command name */
                if (rp)
                    sscanf(rp + 2, "%*c %d", &ppid);
            }
            fclose(f);
        }
        if (ppid != (int)parent)
            continue;
        snprintf(path, sizeof path, "/proc/%d/environ", (int)p);
        f = fopen(path, "r");
        if (!f)
            continue;
        /* the whole environment: under CI and the sanitizers it is longer than a page, and
         * mpirun puts its OMPI_ variables after the inherited ones */
        size_t cap = 1 << 20, n = 0;
        char *env = malloc(cap + 1);
        if (env) {
            size_t got;
            while (n < cap && (got = fread(env + n, 1, cap - n, f)) > 0)
                n += got;
            env[n] = '\0';
            for (size_t k = 0; k < n; k += strlen(env + k) + 1)
                if (strcmp(env + k, want) == 0)
                    found = p;
            free(env);
        }
        fclose(f);
    }
    if (d)
        closedir(d);
    return found;
}

pid_t tu_start_group(const char *cmd)
{
    pid_t pid = fork();
    assert_true(pid >= 0);
    if (pid == 0) {
        setpgid(0, 0);
        execl("/bin/sh", "sh", "-c", cmd, (char *)NULL);
        _exit(127);
    }
    setpgid(pid, pid);
    return pid;
}

int tu_pid_exited(pid_t p)
{
    char path[64], buf[512];
    snprintf(path, sizeof path, "/proc/%d/stat", (int)p);
    FILE *f = fopen(path, "r");
    if (!f)
        return 1;
    char *rp = NULL;
    if (fgets(buf, sizeof buf, f))
        rp = strrchr(buf, ')');
    fclose(f);
    return rp && rp[1] == ' ' && rp[2] == 'Z';
}
