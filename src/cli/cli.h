/* Shared pieces of the pucker command-line tool: strict number parsing, error messages, the
 * model flags every physics command shares, and a small JSON writer. The CLI uses only the
 * public library headers. Exit codes: 0 success, 1 a run failed, 2 bad usage or input. */
#ifndef PUCKER_CLI_H
#define PUCKER_CLI_H

#include <getopt.h>
#include <stdio.h>

#include "pucker/pucker.h"

enum { CLI_OK = 0, CLI_FAILED = 1, CLI_USAGE = 2 };

/* Each subcommand: argc/argv start at the subcommand name (argv[0] = "relax"). */
typedef int (*cli_command_fn)(int argc, char **argv);

/* Print "pucker <cmd>: error: <message>" to stderr. */
void cli_error(const char *cmd, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* The message for getopt_long's '?' (unknown option) or ':' (missing value) result c on the
 * argument arg: "unknown option '--x' (see pucker <cmd> --help)". */
void cli_option_error(const char *cmd, int c, const char *arg);
/* Read catalog `path` once in a child process first (cli_isolate.c): CLI_OK when the child
 * survived or there is nothing to probe, else the error is printed and CLI_USAGE returned. */
int cli_catalog_probe(const char *cmd, const char *path);
/* Print "pucker <cmd>: <message>" progress/info lines to stderr. */
void cli_info(const char *cmd, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* Strict parsers: the whole string must be a number (no trailing junk, not empty), finite, and in
 * range. On failure they print an error naming the flag and return CLI_USAGE; else CLI_OK. */
int cli_parse_double(const char *cmd, const char *flag, const char *s, double *out);
int cli_parse_long(const char *cmd, const char *flag, const char *s, long min, long max,
                   long *out);
/* A comma-separated list of exactly n longs ("4,4"). */
int cli_parse_longs(const char *cmd, const char *flag, const char *s, size_t n, long *out);

/* -- model flags shared by relax, hessian, threshold, enumerate, candidates, ... -- */

typedef struct {
    pk_lattice_kind lattice;
    int has_cell;      /* a cell was given (--hex, --square or --cell) */
    pk_cell cell;
    long hex_R, square_R; /* what was given, for messages */
    pk_impurities imp;
    long *sites;       /* owned storage behind imp.sites */
    double eps, k;
    double gamma, kappa_tilde;
    int has_gamma, has_kappa_tilde;
    pk_omega0_conv omega0;
    double default_gamma; /* used when neither --gamma nor --kappa-tilde is given */
    long default_R;       /* default domain radius when no cell is given */
} cli_model_opts;

/* Option ids for getopt_long (values >= 256 so they never collide with short options). */
enum {
    CLI_OPT_LATTICE = 256,
    CLI_OPT_HEX,
    CLI_OPT_SQUARE,
    CLI_OPT_CELL,
    CLI_OPT_ARRAY,
    CLI_OPT_SINGLE,
    CLI_OPT_SITES,
    CLI_OPT_EPS,
    CLI_OPT_GAMMA,
    CLI_OPT_KAPPA_TILDE,
    CLI_OPT_K,
    CLI_OPT_OMEGA0,
    CLI_OPT_MODEL_END,
    /* relaxation flags (cli_relax_options) */
    CLI_OPT_METHOD = CLI_OPT_MODEL_END,
    CLI_OPT_TOL,
    CLI_OPT_MAX_EVALS,
    CLI_OPT_FIRE_DT,
    CLI_OPT_FIRE_DT_MAX,
    CLI_OPT_FIRE_ALPHA0,
    CLI_OPT_FIRE_NDELAY,
    CLI_OPT_FIRE_MAX_STEP,
    CLI_OPT_LBFGS_M,
    CLI_OPT_RELAX_END /* commands number their own options from here */
};

/* The getopt_long entries for the model flags, terminated by a zero entry; commands copy them
 * into their own table with cli_options_join. */
extern const struct option cli_model_options[];
/* Concatenate two zero-terminated option tables into out (capacity cap entries). */
void cli_options_join(struct option *out, size_t cap, const struct option *a,
                      const struct option *b);

void cli_model_opts_init(cli_model_opts *o);
void cli_model_opts_free(cli_model_opts *o);
/* Handle one model option; returns CLI_OK, CLI_USAGE (message printed), or -1 if opt is not a
 * model option. */
int cli_model_opt(const char *cmd, cli_model_opts *o, int opt, const char *arg);
/* The help text of the model flags (for each command's --help). */
extern const char cli_model_help[];
/* Build the model the flags describe (defaults filled in). Prints the error and returns NULL on
 * failure. */
pk_model *cli_model_build(const char *cmd, cli_model_opts *o);
/* gamma and kappa_tilde actually used (after defaults), for reports. */
double cli_model_gamma(const cli_model_opts *o);
double cli_model_kappa_tilde(const cli_model_opts *o);
/* The cell of the options (after defaults). */
pk_cell cli_model_cell(const cli_model_opts *o);

/* -- relaxation flags shared by relax, scan, ... -- */
extern const struct option cli_relax_options[];
extern const char cli_relax_help[];
/* Handle one relaxation option into ro; CLI_OK, CLI_USAGE (message printed), or -1 if opt is not
 * a relaxation option. */
int cli_relax_opt(const char *cmd, pk_relax_opts *ro, int opt, const char *arg);

/* -- JSON output -- */

typedef struct {
    FILE *f;
    int depth;
    int first[32]; /* at each depth: no member written yet */
} cli_json;

void cli_json_begin(cli_json *j, FILE *f);         /* writes "{" */
void cli_json_end(cli_json *j);                    /* closes all open levels, newline */
void cli_json_key(cli_json *j, const char *key);   /* writes "key": (with comma if needed) */
void cli_json_num(cli_json *j, const char *key, double v); /* non-finite values become null */
void cli_json_int(cli_json *j, const char *key, long v);
void cli_json_bool(cli_json *j, const char *key, int v);
void cli_json_str(cli_json *j, const char *key, const char *v);
void cli_json_open(cli_json *j, const char *key, char bracket); /* '{' or '[', key may be NULL */
void cli_json_close(cli_json *j, char bracket);
/* Array elements (inside an open '['). */
void cli_json_elem_num(cli_json *j, double v);
void cli_json_elem_int(cli_json *j, long v);
void cli_json_elem_str(cli_json *j, const char *v);

/* -- Newton polish and local-minimum check (cmd_hessian.c), shared by hessian and relax -- */
typedef struct {
    int ran;
    int as_method; /* relax --method newton (FIRE hand-over, then Newton), not --polish */
    double tol;
    pk_newton_result res;
} cli_polish;

typedef struct {
    int ran;
    pk_hessian_result res;
    char *signs;     /* '+', '-', '0' string of the lowest mode at the impurities (owned) */
    double max_grad; /* max |dE/dx| of the state tested */
    size_t fixed_node, n_dof, nnz;
} cli_check;

/* Newton-polish x in place (flat: z frozen) to max |grad| <= tol (max_iter 0 = default). Prints
 * the error and returns CLI_FAILED on a library error, else CLI_OK (see out->res.stop). */
int cli_polish_run(const char *cmd, const pk_model *m, double *x, int flat, double tol,
                   int max_iter, cli_polish *out);
/* The local-minimum test of x with options o; CLI_OK or CLI_FAILED (error printed). */
int cli_check_run(const char *cmd, const pk_model *m, const double *x, const pk_hessian_opts *o,
                  cli_check *out);
void cli_check_free(cli_check *c);
/* JSON members: an object under key (polish), or under key / inline when key is NULL (check). */
void cli_polish_json(cli_json *j, const char *key, const cli_polish *p);
void cli_check_json(cli_json *j, const char *key, const cli_check *c);
/* Summary lines on stdout. */
void cli_polish_print(const cli_polish *p);
void cli_check_print(const cli_check *c);

/* Subcommands */
int cmd_relax(int argc, char **argv);
int cmd_hessian(int argc, char **argv);
int cmd_threshold(int argc, char **argv);
int cmd_demo(int argc, char **argv);
int cmd_fit(int argc, char **argv);
int cmd_report(int argc, char **argv);
int cmd_enumerate(int argc, char **argv);
int cmd_candidates(int argc, char **argv);
int cmd_cylinder(int argc, char **argv);
int cmd_scan(int argc, char **argv);
int cmd_render(int argc, char **argv);
int cmd_patterns(int argc, char **argv);
int cmd_theory(int argc, char **argv);
int cmd_structure(int argc, char **argv);
int cmd_profile(int argc, char **argv);
int cmd_catalog(int argc, char **argv);
int cmd_anneal(int argc, char **argv);
int cmd_export(int argc, char **argv);

#endif
