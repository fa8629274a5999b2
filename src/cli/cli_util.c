/* Shared CLI helpers: messages, strict number parsing, the model and relaxation flags' tables,
 * building the model, and loading or starting states. */
#include "cli.h"

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

/* "pucker <cmd>: <tag><message>" on stderr */
__attribute__((format(printf, 3, 0))) static void message(const char *cmd, const char *tag,
                                                          const char *fmt, va_list ap)
{
    fprintf(stderr, "pucker %s: %s", cmd, tag);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
}

/* Set by --progress json (progress.c) while a command runs: it writes the errors as events. */
static int (*error_hook)(const char *cmd, const char *msg);

void cli_set_error_hook(int (*hook)(const char *cmd, const char *msg))
{
    error_hook = hook;
}

void cli_error(const char *cmd, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    if (error_hook) {
        char msg[4096];
        vsnprintf(msg, sizeof msg, fmt, ap);
        if (error_hook(cmd, msg)) {
            va_end(ap);
            return;
        }
        va_end(ap);
        va_start(ap, fmt);
    }
    message(cmd, "error: ", fmt, ap);
    va_end(ap);
}

void cli_info(const char *cmd, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    message(cmd, "", fmt, ap);
    va_end(ap);
}

double cli_wall(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

void cli_rate(double t0, size_t done, size_t total, double *rate, double *eta)
{
    double el = cli_wall() - t0;
    *rate = el > 0 ? (double)done / el : 0.0;
    /* total < done when the total is not known in advance (connect --between): no estimate */
    *eta = *rate > 0 && total > done ? (double)(total - done) / *rate : 0.0;
}

int cli_parse_double(const char *cmd, const char *flag, const char *s, double *out)
{
    if (!s || !*s) {
        cli_error(cmd, "%s needs a number, got an empty string", flag);
        return CLI_USAGE;
    }
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (end == s || *end != '\0') {
        cli_error(cmd, "%s: '%s' is not a number", flag, s);
        return CLI_USAGE;
    }
    if (errno == ERANGE || !isfinite(v)) {
        cli_error(cmd, "%s: '%s' is not a finite number in double range", flag, s);
        return CLI_USAGE;
    }
    *out = v;
    return CLI_OK;
}

static int parse_long_quiet(const char *s, long *out)
{
    if (!s || !*s)
        return -1;
    char *end;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (end == s || *end != '\0' || errno == ERANGE)
        return -1;
    *out = v;
    return 0;
}

int cli_parse_long(const char *cmd, const char *flag, const char *s, long min, long max, long *out)
{
    long v;
    if (parse_long_quiet(s, &v) != 0) {
        cli_error(cmd, "%s: '%s' is not an integer", flag, s ? s : "");
        return CLI_USAGE;
    }
    if (v < min || v > max) {
        cli_error(cmd, "%s: %ld is out of range [%ld, %ld]", flag, v, min, max);
        return CLI_USAGE;
    }
    *out = v;
    return CLI_OK;
}

int cli_parse_longs(const char *cmd, const char *flag, const char *s, size_t n, long *out)
{
    char buf[256];
    if (!s || strlen(s) >= sizeof buf) {
        cli_error(cmd, "%s: expected %zu comma-separated integers", flag, n);
        return CLI_USAGE;
    }
    strcpy(buf, s);
    size_t k = 0;
    char *p = buf;
    while (1) {
        char *comma = strchr(p, ',');
        if (comma)
            *comma = '\0';
        if (k >= n || parse_long_quiet(p, &out[k]) != 0 || labs(out[k]) > 1000000L) {
            cli_error(cmd, "%s: '%s' is not %zu comma-separated integers (each |value| <= 1e6)",
                      flag, s, n);
            return CLI_USAGE;
        }
        k++;
        if (!comma)
            break;
        p = comma + 1;
    }
    if (k != n) {
        cli_error(cmd, "%s: '%s' has %zu values, expected %zu", flag, s, k, n);
        return CLI_USAGE;
    }
    return CLI_OK;
}

/* -- model flags -- */

/* -- the model flags' table -- */

int cli_opt_lattice(const char *cmd, const cli_opt *opt, const char *arg)
{
    pk_err err;
    if (pk_lattice_parse(arg, (pk_lattice_kind *)opt->dest, &err) != PK_OK) {
        cli_error(cmd, "--%s: %s", opt->name, err.msg);
        return CLI_USAGE;
    }
    return CLI_OK;
}

static int parse_omega0(const char *cmd, const cli_opt *opt, const char *arg)
{
    pk_err err;
    if (pk_omega0_parse(arg, (pk_omega0_conv *)opt->dest, &err) != PK_OK) {
        cli_error(cmd, "--%s: %s", opt->name, err.msg);
        return CLI_USAGE;
    }
    return CLI_OK;
}

static int parse_sites(const char *cmd, cli_model_opts *o, const char *arg);

static int parse_sites_opt(const char *cmd, const cli_opt *opt, const char *arg)
{
    return parse_sites(cmd, opt->ctx, arg);
}

/* --hex, --square and --cell: the last one given is the cell */
static int set_domain(const char *cmd, const cli_opt *opt)
{
    (void)cmd;
    cli_model_opts *o = opt->ctx;
    o->has_cell = 1;
    if (opt->dest == &o->hex_R)
        o->cell = pk_cell_hex(o->hex_R);
    else if (opt->dest == &o->square_R)
        o->cell = pk_cell_square(o->square_R);
    else
        o->cell = (pk_cell){o->cell_v[0], o->cell_v[1], o->cell_v[2], o->cell_v[3]};
    if (opt->dest != &o->hex_R)
        o->hex_R = 0;
    if (opt->dest != &o->square_R)
        o->square_R = 0;
    return CLI_OK;
}

/* --single and --array: the last one given is the impurity layout */
static int set_impurities(const char *cmd, const cli_opt *opt)
{
    (void)cmd;
    cli_model_opts *o = opt->ctx;
    o->imp.kind = opt->dest ? PK_IMP_ARRAY : PK_IMP_SINGLE;
    o->imp.n = opt->dest ? o->array_v[0] : o->imp.n;
    o->imp.m = opt->dest ? o->array_v[1] : o->imp.m;
    return CLI_OK;
}

int cli_exclusive(const char *cmd, int *given, const int *other, const char *flag,
                  const char *other_flag, const char *why)
{
    if (*other) {
        cli_error(cmd, "--%s and --%s exclude each other (%s): give one of them", flag, other_flag,
                  why);
        return CLI_USAGE;
    }
    *given = 1;
    return CLI_OK;
}

/* gamma sets kappa_tilde (at fixed k and eps): the two cannot both be given. */
static int set_gamma(const char *cmd, const cli_opt *opt)
{
    cli_model_opts *o = opt->ctx;
    const char *why = "gamma = Y*Omega0/kappa sets kappa_tilde";
    if (opt->dest == &o->gamma)
        return cli_exclusive(cmd, &o->has_gamma, &o->has_kappa_tilde, "gamma", "kappa-tilde", why);
    return cli_exclusive(cmd, &o->has_kappa_tilde, &o->has_gamma, "gamma", "kappa-tilde", why);
}

void cli_model_opts_init(cli_model_opts *o)
{
    memset(o, 0, sizeof *o);
    o->lattice = PK_LATTICE_TRI;
    o->imp.kind = PK_IMP_SINGLE;
    o->eps = 0.1;
    o->k = 1.0;
    o->omega0 = PK_OMEGA0_LINEAR;
    o->default_gamma = 30.0;
    o->default_R = 12;
    const cli_opt t[] = {
        {.kind = CLI_SECTION, .help = "Model:"},
        {"lattice", CLI_CUSTOM, CLI_DEST(o->lattice), .parse = cli_opt_lattice, .arg = "tri|square",
         .help = "host lattice (default tri)"},
        {"hex", CLI_INT, CLI_DEST(o->hex_R), CLI_CLOSED, CLI_CLOSED, 1, 100000, .arg = "R",
         .then = set_domain, .ctx = o,
         .help = "hexagonal periodic domain of radius R (triangular host; 3R^2 nodes)"},
        {"square", CLI_INT, CLI_DEST(o->square_R), CLI_CLOSED, CLI_CLOSED, 1, 100000, .arg = "R",
         .then = set_domain, .ctx = o,
         .help = "square periodic domain of half-side R (square host; 4R^2 nodes)"},
        {"cell", CLI_LIST, CLI_DEST(o->cell_v), .set = 4, .arg = "a11,a12,a21,a22",
         .then = set_domain, .ctx = o,
         .help = "general cell: A1 = a11*a1 + a12*a2, A2 = a21*a1 + a22*a2\n"
                 "(default: --hex 12 or --square 12)"},
        {"single", CLI_FLAG, .then = set_impurities, .ctx = o,
         .help = "one impurity at site (0,0) per cell (default)"},
        {"array", CLI_LIST, CLI_DEST(o->array_v), .set = 2, .arg = "n,m", .then = set_impurities,
         .ctx = o,
         .help = "(n,m) impurity superlattice: n steps along a1, turn 60 deg (tri)\n"
                 "or 90 deg (square), m steps"},
        {"sites", CLI_CUSTOM, .parse = parse_sites_opt, .ctx = o, .arg = "'i,j;i,j;...'",
         .help = "explicit impurity sites (host coordinates)"},
        {"eps", CLI_DOUBLE, CLI_DEST(o->eps), CLI_OPEN, 0, -1.0, 0, .arg = "E",
         .note = "the impurity's bonds would have non-positive rest length",
         .help = "impurity dilation, rest length a0*(1+E) (default 0.1; E > -1)"},
        {"k", CLI_DOUBLE, CLI_DEST(o->k), CLI_OPEN, 0, 0.0, 0, .arg = "K",
         .help = "spring constant (default 1)"},
        {"gamma", CLI_DOUBLE, CLI_DEST(o->gamma), CLI_OPEN, 0, 0.0, 0, .arg = "G",
         .then = set_gamma, .ctx = o,
         .help = "dilation Foppl-von Karman number Y*Omega0/kappa; sets kappa_tilde\n"
                 "at fixed k (default 30 when --kappa-tilde is not given)"},
        {"kappa-tilde", CLI_DOUBLE, CLI_DEST(o->kappa_tilde), CLI_CLOSED, 0, 0.0, 0, .arg = "KT",
         .then = set_gamma, .ctx = o, .help = "discrete bending rigidity (instead of --gamma)"},
        {"omega0", CLI_CUSTOM, CLI_DEST(o->omega0), .parse = parse_omega0, .arg = "linear|exact",
         .help = "Omega0 convention for gamma (default linear = the paper's\n"
                 "2*sqrt(3)*eps on tri; square is 4*eps either way)"},
        {0},
    };
    _Static_assert(sizeof t / sizeof t[0] <= sizeof o->table / sizeof o->table[0],
                   "cli_model_opts.table too small");
    memcpy(o->table, t, sizeof t);
}

/* -- the relaxation flags' table -- */

static int parse_method(const char *cmd, const cli_opt *opt, const char *arg)
{
    pk_err err;
    if (pk_method_parse(arg, (pk_method *)opt->dest, &err) != PK_OK) {
        cli_error(cmd, "--%s: %s", opt->name, err.msg);
        return CLI_USAGE;
    }
    return CLI_OK;
}

void cli_relax_flags_init(cli_relax_flags *rf, pk_relax_opts *ro)
{
    memset(rf, 0, sizeof *rf);
    rf->ro = ro;
    /* the ranges are those pk_relax_opts_check accepts, so each bad value is named here */
    const cli_opt t[] = {
        {.kind = CLI_SECTION, .help = "Relaxation:"},
        {"method", CLI_CUSTOM, CLI_DEST(ro->method), .parse = parse_method, .arg = "fire|lbfgs",
         .help = "FIRE 2.0 or NLopt L-BFGS (default fire)"},
        {"tol", CLI_DOUBLE, CLI_DEST(ro->grad_tol), CLI_OPEN, 0, 0.0, 0, .arg = "T",
         .help = "stop when max |dE/dx| over nodes and cell strains < T\n"
                 "(units k*a0; default 1e-9)"},
        {"max-evals", CLI_INT, CLI_DEST(ro->max_evals), CLI_CLOSED, CLI_CLOSED, 1, 2000000000.0,
         .arg = "N", .help = "evaluation budget (default 1000000)"},
        {"fire-dt", CLI_DOUBLE, CLI_DEST(ro->fire_dt), CLI_CLOSED, 0, 0.0, 0, .arg = "DT",
         .help = "FIRE 2.0 initial time step (default 0 = auto: 0.05/sqrt(k+kt))"},
        {"fire-dt-max", CLI_DOUBLE, CLI_DEST(ro->fire_dt_max), CLI_CLOSED, 0, 1.0, 0, .arg = "X",
         .help = "largest FIRE step, a multiple of the initial one (default 10)"},
        {"fire-alpha0", CLI_DOUBLE, CLI_DEST(ro->fire_alpha0), CLI_OPEN, CLI_OPEN, 0.0, 1.0,
         .arg = "A", .help = "initial FIRE velocity mixing (default 0.25)"},
        {"fire-ndelay", CLI_INT, CLI_DEST(ro->fire_n_delay), CLI_CLOSED, CLI_CLOSED, 0, 1000000,
         .arg = "N", .help = "FIRE steps with P > 0 before dt grows (default 20)"},
        {"fire-max-step", CLI_DOUBLE, CLI_DEST(ro->fire_max_step), CLI_OPEN, 0, 0.0, 0, .arg = "S",
         .help = "largest FIRE displacement of a coordinate per step, a0\n"
                 "(default 0.1)"},
        {"lbfgs-m", CLI_INT, CLI_DEST(ro->lbfgs_storage), CLI_CLOSED, CLI_CLOSED, 1, 1000,
         .arg = "M", .help = "L-BFGS stored corrections (default 20)"},
        {0},
    };
    _Static_assert(sizeof t / sizeof t[0] <= sizeof rf->table / sizeof rf->table[0],
                   "cli_relax_flags.table too small");
    memcpy(rf->table, t, sizeof t);
}

void cli_relax_flags_copy_given(cli_relax_flags *rf, pk_relax_opts *to)
{
    for (cli_opt *o = rf->table; o->kind != CLI_END; o++)
        if (o->n_given && o->dest) {
            size_t off = (size_t)((const char *)o->dest - (const char *)rf->ro);
            memcpy((char *)to + off, o->dest, o->dsize);
        }
}

void cli_model_opts_free(cli_model_opts *o)
{
    free(o->sites);
    o->sites = NULL;
}

static int parse_sites(const char *cmd, cli_model_opts *o, const char *arg)
{
    size_t cap = 1;
    for (const char *p = arg; *p; p++)
        cap += (*p == ';');
    if (cap > 100000) {
        cli_error(cmd, "--sites: too many sites");
        return CLI_USAGE;
    }
    long *s = malloc(2 * cap * sizeof *s);
    char *buf = strdup(arg);
    if (!s || !buf) {
        free(s);
        free(buf);
        cli_error(cmd, "out of memory");
        return CLI_FAILED;
    }
    size_t n = 0;
    char *save = NULL;
    for (char *tok = strtok_r(buf, ";", &save); tok; tok = strtok_r(NULL, ";", &save)) {
        if (cli_parse_longs(cmd, "--sites", tok, 2, &s[2 * n]) != CLI_OK) {
            free(s);
            free(buf);
            return CLI_USAGE;
        }
        n++;
    }
    free(buf);
    if (n == 0) {
        free(s);
        cli_error(cmd, "--sites: expected 'i,j;i,j;...', got '%s'", arg);
        return CLI_USAGE;
    }
    free(o->sites);
    o->sites = s;
    o->imp.kind = PK_IMP_SITES;
    o->imp.n_sites = n;
    o->imp.sites = s;
    return CLI_OK;
}

pk_cell cli_model_cell(const cli_model_opts *o)
{
    if (o->has_cell)
        return o->cell;
    return o->lattice == PK_LATTICE_TRI ? pk_cell_hex(o->default_R) : pk_cell_square(o->default_R);
}

double cli_model_kappa_tilde(const cli_model_opts *o)
{
    if (o->has_kappa_tilde)
        return o->kappa_tilde;
    double g = o->has_gamma ? o->gamma : o->default_gamma;
    return pk_kappa_tilde_for_gamma(o->lattice, o->eps, o->k, g, o->omega0);
}

double cli_model_gamma(const cli_model_opts *o)
{
    if (o->has_gamma)
        return o->gamma;
    if (o->has_kappa_tilde)
        return pk_gamma_of(o->lattice, o->eps, o->k, o->kappa_tilde, o->omega0);
    return o->default_gamma;
}

pk_model *cli_model_build(const char *cmd, const cli_model_opts *o)
{
    if (o->hex_R && o->lattice != PK_LATTICE_TRI) {
        cli_error(cmd, "--hex is the hexagonal domain of the triangular host; with --lattice "
                       "square use --square R or --cell");
        return NULL;
    }
    if (o->square_R && o->lattice != PK_LATTICE_SQUARE) {
        cli_error(cmd, "--square is the square domain of the square host; with --lattice tri "
                       "use --hex R or --cell");
        return NULL;
    }
    if (o->eps == 0.0 && !o->has_kappa_tilde && o->imp.kind != PK_IMP_NONE) {
        cli_error(cmd, "--eps 0 with --gamma: gamma = Y*Omega0/kappa is 0 for eps = 0; give "
                       "--kappa-tilde instead");
        return NULL;
    }
    if (!o->has_kappa_tilde && o->eps < 0.0) {
        cli_error(cmd, "--gamma with --eps %g < 0: gamma would be negative; give --kappa-tilde",
                  o->eps);
        return NULL;
    }
    pk_cell cell = cli_model_cell(o);
    pk_params p = {o->eps, o->k, cli_model_kappa_tilde(o)};
    pk_err err;
    pk_model *m = pk_model_create(o->lattice, &cell, &o->imp, &p, &err);
    if (!m)
        cli_error(cmd, "%s", err.msg);
    return m;
}

/* -- states -- */

int cli_load_state(const char *cmd, const char *flag, const char *path, pk_model **m, double **x,
                   pk_state_info *info)
{
    pk_state_info local;
    pk_err err;
    int rc = pk_state_load(path, m, x, info ? info : &local, &err);
    if (rc == PK_OK)
        return CLI_OK;
    cli_error(cmd, "%s%s%s", flag ? flag : "", flag ? ": " : "", err.msg);
    return CLI_USAGE; /* missing, unreadable or not a state: bad input (docs/robustness.md) */
}

int cli_start_state(const char *cmd, const pk_model *m, const char *pattern, double dz, int flat,
                    double **x, signed char **spins)
{
    size_t ni = pk_model_n_impurities(m), n = pk_model_n_dof(m);
    if (x)
        *x = malloc(n * sizeof **x);
    *spins = malloc(ni + 1);
    if ((x && !*x) || !*spins) {
        cli_error(cmd, "out of memory");
        return CLI_FAILED;
    }
    pk_err err;
    if (pk_spins_parse(m, pattern, *spins, &err) != PK_OK) {
        cli_error(cmd, "--pattern: %s", err.msg);
        return CLI_USAGE;
    }
    if (!x)
        return CLI_OK;
    pk_model_reference_state(m, *x);
    if (!flat)
        pk_spins_apply(m, *spins, dz, *x);
    return CLI_OK;
}

int cli_model_start(const char *cmd, const cli_model_opts *mo, const char *pattern, double dz,
                    int flat, pk_model **m, double **x, signed char **spins)
{
    *m = cli_model_build(cmd, mo);
    if (!*m)
        return CLI_USAGE;
    return cli_start_state(cmd, *m, pattern, dz, flat, x, spins);
}

/* -- an MPI job ended from outside (cli.h) -- */

static char term_msg[768];

static void on_term(int sig)
{
    (void)sig;
    ssize_t w = write(2, term_msg, strlen(term_msg)); /* async-signal-safe, unlike stdio */
    (void)w;
    _exit(1);
}

void cli_catch_job_end(const char *cmd, const char *what, const char *path, const char *again)
{
    snprintf(term_msg, sizeof term_msg,
             "pucker %s: error: the MPI job is being ended (a rank died or the job was "
             "cancelled); every committed %s is in %.400s: run the same command%s to complete "
             "it\n",
             cmd, what, path, again);
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_term;
    sigaction(SIGTERM, &sa, NULL);
}
