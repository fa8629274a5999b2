/* Shared pieces of the pucker command-line tool: error messages, strict number parsing, the
 * option tables that drive parsing and --help (cli_opts.c), the model and relaxation flags the
 * physics commands share, loading states, and JSON output (json_out.c). The CLI uses only the
 * public library headers. Exit codes: 0 success, 1 a run failed, 2 bad usage or input. */
#ifndef PUCKER_CLI_H
#define PUCKER_CLI_H

#include <stdio.h>

#include "pucker/pucker.h"

enum { CLI_OK = 0, CLI_FAILED = 1, CLI_USAGE = 2 };

/* Each subcommand: argc/argv start at the subcommand name (argv[0] = "relax"). */
typedef int (*cli_command_fn)(int argc, char **argv);

/* Print "pucker <cmd>: error: <message>" to stderr. */
void cli_error(const char *cmd, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* While hook is set (NULL: none), cli_error first offers it the message: when it returns 1 it
 * has reported it (progress.c, --progress json) and nothing else is printed. */
void cli_set_error_hook(int (*hook)(const char *cmd, const char *msg));
/* Read catalog `path` once in a child process first (cli_isolate.c): CLI_OK when the child
 * survived or there is nothing to probe, else the error is printed and CLI_USAGE returned. */
int cli_catalog_probe(const char *cmd, const char *path);
/* Print "pucker <cmd>: <message>" progress/info lines to stderr. */
void cli_info(const char *cmd, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* The writer of an MPI job: when a rank dies, mpirun ends the others with SIGTERM; then say where
 * the run stands before going (exit 1): every committed `what` ("record", "row") is in path (an
 * end at any moment is like a kill), and the same command run`again` (" again", " with
 * --resume") completes it. Installs the SIGTERM handler; the message is kept for it. */
void cli_catch_job_end(const char *cmd, const char *what, const char *path, const char *again);

/* Progress: monotonic wall-clock seconds, and the rate of `done` items since t0 with the
 * estimated seconds left for the rest of `total` (both 0 before the first item). */
double cli_wall(void);
void cli_rate(double t0, size_t done, size_t total, double *rate, double *eta);

/* Strict parsers: the whole string must be a number (no trailing junk, not empty), finite, and in
 * range. On failure they print an error naming the flag and return CLI_USAGE; else CLI_OK. */
int cli_parse_double(const char *cmd, const char *flag, const char *s, double *out);
int cli_parse_long(const char *cmd, const char *flag, const char *s, long min, long max, long *out);
/* A comma-separated list of exactly n longs ("4,4"). */
int cli_parse_longs(const char *cmd, const char *flag, const char *s, size_t n, long *out);

/* -- option tables (cli_opts.c) --
 * Each command describes its options in one table of cli_opt entries, terminated by {0}; the
 * parser drives getopt_long from it, checks every value (strict numbers, ranges, choices: the
 * messages name the flag, the value and the allowed range) and prints --help from it. Tables may
 * include other tables (CLI_INCLUDE: the shared model and relaxation flags). The parser counts in
 * n_given how often each entry was given, so the tables are writable (automatic arrays). */

typedef enum {
    CLI_END = 0, /* terminates a table */
    CLI_SECTION, /* a heading line in --help (help) */
    CLI_INCLUDE, /* the entries of another table (sub) */
    CLI_FLAG,    /* no value: *(int *)dest = set */
    CLI_INT,     /* an integer in the range into a long, int or size_t (dsize = its size) */
    CLI_DOUBLE,  /* a finite double in the range */
    CLI_STRING,  /* *(const char **)dest = the argument */
    CLI_LIST,    /* exactly `set` comma-separated integers (|v| <= 1e6) into (long *)dest */
    CLI_ENUM,    /* one of the names in choices: *(int *)dest = its value */
    CLI_CUSTOM,  /* parse(cmd, o, arg) reads the value */
} cli_kind;

/* The ends of a range: none, or min/max included (closed) or excluded (open). */
enum { CLI_UNBOUNDED = 0, CLI_CLOSED, CLI_OPEN };

typedef struct {
    const char *name;
    int value;
} cli_choice; /* CLI_ENUM choices, terminated by {NULL, 0} */

typedef struct cli_opt cli_opt;
struct cli_opt {
    const char *name; /* long name without "--" */
    cli_kind kind;
    void *dest;
    size_t dsize;     /* CLI_INT: sizeof *dest */
    char lo, hi;      /* CLI_UNBOUNDED, CLI_CLOSED or CLI_OPEN */
    double min, max;  /* CLI_INT, CLI_DOUBLE: the allowed range */
    const char *arg;  /* the value's placeholder in --help ("R", "a11,a12,a21,a22") */
    const char *help; /* --help text, lines separated by '\n'; NULL: an undocumented alias */
    const cli_choice *choices;
    int set;          /* CLI_FLAG: the value stored; CLI_LIST: the count */
    const char *note; /* appended to the range error (why the range) */
    int (*parse)(const char *cmd, const cli_opt *o, const char *arg); /* CLI_CUSTOM */
    int (*then)(const char *cmd, const cli_opt *o); /* after each successful parse, or NULL */
    void *ctx;                                      /* for parse and then */
    cli_opt *sub;                                   /* CLI_INCLUDE */
    char short_name;                                /* e.g. 'o' for -o, else 0 */
    int n_given;                                    /* set by cli_parse */
};

/* CLI_STR(N): the value of the macro N as a string literal, for help texts. */
#define CLI_STR_(x) #x
#define CLI_STR(x) CLI_STR_(x)

/* Entry initialisers: CLI_DEST(x) points dest at x and records its size. */
#define CLI_DEST(x) .dest = &(x), .dsize = sizeof(x)

/* A flag that sets the int var to 1. */
#define CLI_ON(name, var, text)                                                                    \
    {                                                                                              \
        name, CLI_FLAG, CLI_DEST(var), .set = 1, .help = text                                      \
    }

/* A command's --help text around the generated option list, and its positional arguments. */
typedef struct {
    const char *before;   /* usage lines and description, ending in a blank line */
    const char *after;    /* notes after the options, or NULL */
    const char *topic;    /* the command named in "see pucker X --help" (default: cmd) */
    int min_args;         /* positional arguments: at least min_args ... */
    int max_args;         /* ... and at most max_args (0: none) */
    const char *args_msg; /* the error when there are fewer than min_args */
} cli_spec;

enum { CLI_HELP = -1 }; /* cli_parse printed --help: exit 0 */

/* Parse argv[1..] with table (argv[0] is the command name) and check the number of positional
 * arguments against spec ("unexpected argument 'x'" when there are too many). Returns CLI_OK
 * with *first (may be NULL) the index of the first positional argument, CLI_HELP after printing
 * --help, or CLI_USAGE (message printed). */
int cli_parse(const char *cmd, cli_opt *table, int argc, char **argv, const cli_spec *spec,
              int *first);
/* The exit status for a cli_parse result that is not CLI_OK: 0 after --help, else rc. */
static inline int cli_exit_code(int rc)
{
    return rc == CLI_HELP ? CLI_OK : rc;
}
/* Times the entry `name` (every entry when name is NULL) of table was given in the last parse. */
int cli_given(cli_opt *table, const char *name);
/* The entry `name` of table (includes searched), or NULL. */
cli_opt *cli_find(cli_opt *table, const char *name);
/* Print help->before, the option list of table, help->after. */
void cli_print_help(FILE *f, const cli_opt *table, const cli_spec *help);
/* Whether v is in the range of o; the range error naming o, the value text and the range
 * (returns CLI_USAGE). */
int cli_in_range(const cli_opt *o, double v);
int cli_range_error(const char *cmd, const cli_opt *o, const char *value);

/* For a `then` hook of two flags that exclude each other: sets *given, or when *other is set
 * prints "--flag and --other_flag exclude each other (why)" and returns CLI_USAGE. */
int cli_exclusive(const char *cmd, int *given, const int *other, const char *flag,
                  const char *other_flag, const char *why);

/* A CLI_CUSTOM parser for a host lattice (tri|square) into (pk_lattice_kind *)o->dest. */
int cli_opt_lattice(const char *cmd, const cli_opt *o, const char *arg);

/* -- model flags shared by relax, hessian, threshold, enumerate, candidates, ... -- */

typedef struct {
    pk_lattice_kind lattice;
    int has_cell; /* a cell was given (--hex, --square or --cell) */
    pk_cell cell;
    long hex_R, square_R; /* what was given, for messages */
    pk_impurities imp;
    long *sites; /* owned storage behind imp.sites */
    double eps, k;
    double gamma, kappa_tilde;
    int has_gamma, has_kappa_tilde;
    pk_omega0_conv omega0;
    double default_gamma;       /* used when neither --gamma nor --kappa-tilde is given */
    long default_R;             /* default domain radius when no cell is given */
    long cell_v[4], array_v[2]; /* --cell and --array as parsed */
    cli_opt table[16];          /* the model flags (cli_model_opts_init), CLI_INCLUDE it */
} cli_model_opts;

/* The relaxation flags (--method, --tol, --max-evals, FIRE and L-BFGS parameters) writing into
 * *ro: include rf.table in a command's table. */
typedef struct {
    pk_relax_opts *ro;
    cli_opt table[12];
} cli_relax_flags;

void cli_relax_flags_init(cli_relax_flags *rf, pk_relax_opts *ro);
/* Copy the fields whose flags were given in the last parse from *rf->ro into *to (threshold: the
 * flags apply to two relaxations with different defaults). */
void cli_relax_flags_copy_given(cli_relax_flags *rf, pk_relax_opts *to);

void cli_model_opts_init(cli_model_opts *o);
void cli_model_opts_free(cli_model_opts *o);
/* Build the model the flags describe (defaults filled in). Prints the error and returns NULL on
 * failure. */
pk_model *cli_model_build(const char *cmd, const cli_model_opts *o);
/* gamma and kappa_tilde actually used (after defaults), for reports. */
double cli_model_gamma(const cli_model_opts *o);
double cli_model_kappa_tilde(const cli_model_opts *o);
/* The cell of the options (after defaults). */
pk_cell cli_model_cell(const cli_model_opts *o);

/* -- states: the one way every command gets its state -- */

/* Read a state saved by `relax --save` (docs/state-file.md): the model and x (caller frees both)
 * and, when info is not NULL, its record. On failure prints "[flag: ]message" and returns
 * CLI_USAGE: a missing or unreadable input is bad input like an invalid state
 * (docs/robustness.md). */
int cli_load_state(const char *cmd, const char *flag, const char *path, pk_model **m, double **x,
                   pk_state_info *info);
/* The starting state of m from a pattern (a sign string, up|down|flat, a named state or a
 * canonical key: pk_spins_parse): the reference positions with the impurity nodes displaced by
 * dz times their signs (not displaced when flat). *x (n_dof doubles) and *spins (n_impurities + 1
 * signs) are allocated here (caller frees); x may be NULL when only the signs are wanted. CLI_OK,
 * or CLI_USAGE / CLI_FAILED after a message ("--pattern: ..."). */
int cli_start_state(const char *cmd, const pk_model *m, const char *pattern, double dz, int flat,
                    double **x, signed char **spins);
/* The model the flags mo describe (cli_model_build) and its starting state from pattern
 * (cli_start_state): *m, *x and *spins are the caller's to free, also after a failure. CLI_OK,
 * or CLI_USAGE / CLI_FAILED after a message. */
int cli_model_start(const char *cmd, const cli_model_opts *mo, const char *pattern, double dz,
                    int flat, pk_model **m, double **x, signed char **spins);

/* -- JSON output (json_out.c, by jansson) --
 * cli_json_begin opens the top-level object; members go into the innermost open container (under
 * key in an object; key is ignored in an array); cli_json_end writes the whole document on one
 * line to f. Doubles have 17 significant digits (they round-trip); non-finite ones are null. */

enum { CLI_JSON_MAX_DEPTH = 32 };

typedef struct {
    FILE *f;
    void *stack[CLI_JSON_MAX_DEPTH]; /* open containers (json_t *), [0] the top-level object */
    int depth;
    int lost;   /* opens refused (too deep, out of memory): their closes are ignored */
    int failed; /* out of memory somewhere: cli_json_end reports it */
} cli_json;

void cli_json_begin(cli_json *j, FILE *f);
/* Write the document and a newline, free it; CLI_OK, or CLI_FAILED (out of memory, write error). */
int cli_json_end(cli_json *j);
/* The same in one fwrite (progress lines on unbuffered stderr stay whole). */
int cli_json_end_line(cli_json *j);
void cli_json_num(cli_json *j, const char *key, double v); /* non-finite values become null */
void cli_json_int(cli_json *j, const char *key, long v);
void cli_json_bool(cli_json *j, const char *key, int v);
void cli_json_null(cli_json *j, const char *key);
void cli_json_str(cli_json *j, const char *key, const char *v);
void cli_json_open(cli_json *j, const char *key, char bracket); /* '{' or '[' */
void cli_json_close(cli_json *j);                               /* the innermost container */
/* Array elements (inside an open '['). */
void cli_json_elem_num(cli_json *j, double v);
void cli_json_elem_int(cli_json *j, long v);
void cli_json_elem_str(cli_json *j, const char *v);
/* An array of n integers or numbers under key. */
void cli_json_ints(cli_json *j, const char *key, const long *v, size_t n);
void cli_json_nums(cli_json *j, const char *key, const double *v, size_t n);

/* -- progress on stderr (progress.c), one module for every long command --
 * Include p->table in the command's option table (--progress text|json|none and --quiet, which
 * is --progress none), call cli_progress_start after cli_parse, then: info lines, steps (first
 * cli_progress_count, which sets rate and eta for the text), and cli_progress_end with the exit
 * code. Text mode prints "pucker <cmd>: <text>" as before; json mode one object per line
 * ({"event":"info"|"progress"|"error"|"end", "command", ...}, docs/cli.md); none nothing. */
typedef enum { CLI_PROGRESS_TEXT = 0, CLI_PROGRESS_JSON, CLI_PROGRESS_NONE } cli_progress_mode;

typedef struct {
    const char *cmd;
    int mode;           /* cli_progress_mode */
    int quiet;          /* --quiet given */
    int started;        /* cli_progress_start succeeded: cli_progress_end reports */
    double t0;          /* wall clock at cli_progress_start */
    size_t done, total; /* the last count */
    double rate, eta;   /* items per second since t0, seconds left (cli_rate) */
    cli_opt table[3];
} cli_progress;

void cli_progress_init(cli_progress *p, const char *cmd);
/* After cli_parse: resolves --quiet (refused with --progress text|json: CLI_USAGE, message
 * printed) and starts the clock. In json mode cli_error writes error events until the end. */
int cli_progress_start(cli_progress *p);
/* Whether anything is printed (not none). */
int cli_progress_on(const cli_progress *p);
/* An information line: text "pucker <cmd>: <message>", json {"event":"info","message"}. */
void cli_progress_info(cli_progress *p, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* Record done of total items; p->rate and p->eta are then those of cli_rate. */
void cli_progress_count(cli_progress *p, size_t done, size_t total);
/* One step after cli_progress_count: text mode prints the formatted text (nothing when fmt is
 * NULL), json mode
 * {"event":"progress","done","total","rate","eta_s","elapsed_s","item","status"}. */
void cli_progress_step(cli_progress *p, const char *item, const char *status, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
/* json mode: the end event (status ok|failed|usage from rc, and rc as "exit"). Returns rc. */
int cli_progress_end(cli_progress *p, int rc);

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

/* -- saddles and paths (cmd_path.c), shared by path and saddle -- */
struct json_t;
/* spec names a state file (ends in .h5). */
int cli_is_state_file(const char *s);
/* One endpoint or start: a state file (its model becomes *model, or must equal it), or a pattern
 * relaxed on *model (built from mo when NULL) by FIRE and Newton. *x_out is malloc'ed. CLI_OK,
 * CLI_USAGE (bad input, message printed) or CLI_FAILED. */
int cli_landscape_endpoint(const char *cmd, const char *flag, const char *spec, pk_model **model,
                           const cli_model_opts *mo, double dz, int threads, double **x_out);
/* The '+-0' signs of the impurities of x (n_impurities + 1 bytes). CLI_OK or CLI_FAILED. */
int cli_landscape_signs(const char *cmd, const pk_model *m, const double *x, char *out);
/* jansson values: a number (null when not finite), a proved point, the model's members. */
struct json_t *cli_json_number(double v);
struct json_t *cli_landscape_point_json(const pk_point_info *p);
void cli_landscape_model_json(struct json_t *o, const cli_model_opts *mo, const pk_model *m,
                              int from_file);
/* Print o (one line, 17 digits) and release it. CLI_OK or CLI_FAILED. */
int cli_json_print(struct json_t *o);
/* The end of the option tables of path and saddle: the Output section (--json, --save-path
 * FILE.h5 with the command's help texts), the progress flags (pg) and --threads N (1..64), then
 * the table's end: CLI_INCLUDE table as the last entry before {0}. */
typedef struct {
    int json;
    const char *save;
    cli_opt table[6];
} cli_landscape_out;
void cli_landscape_out_init(cli_landscape_out *o, cli_progress *pg, int *threads,
                            const char *json_help, const char *save_help);
/* cli_parse of table, cli_progress_start, and the check that --save-path ends in .h5. CLI_OK,
 * CLI_HELP (--help printed) or CLI_USAGE (message printed): return cli_exit_code of it. */
int cli_landscape_parse(const char *cmd, cli_opt *table, int argc, char **argv,
                        const cli_spec *spec, cli_progress *pg, const cli_landscape_out *o);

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
int cmd_path(int argc, char **argv);
int cmd_saddle(int argc, char **argv);
int cmd_connect(int argc, char **argv);
int cmd_export(int argc, char **argv);
int cmd_kinetics(int argc, char **argv);
int cmd_landscape(int argc, char **argv);
int cmd_search(int argc, char **argv);

#endif
