/* Shared helpers of the pucker test suite (cmocka). */
#ifndef PUCKER_TESTUTIL_H
#define PUCKER_TESTUTIL_H

#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <sys/types.h>

#include <cmocka.h>
#include <jansson.h>

#include "pucker/pucker.h"

/* |got - want| <= atol + rtol*|want|; fails on NaN and prints both values. */
#define assert_close(got, want, rtol, atol)                                                        \
    do {                                                                                           \
        double g_ = (got), w_ = (want);                                                            \
        if (!(fabs(g_ - w_) <= (atol) + (rtol)*fabs(w_)))                                          \
            fail_msg("%s = %.17g, want %.17g (rtol %g, atol %g)", #got, g_, w_, (double)(rtol),    \
                     (double)(atol));                                                              \
    } while (0)

/* Deterministic uniform numbers in [-1, 1) (xorshift64*), so tests never depend on time. */
double tu_rand(uint64_t *state);

/* Build a model or fail the test with the library's message. */
pk_model *tu_model(pk_lattice_kind kind, pk_cell cell, pk_impurities imp, double eps, double k,
                   double kappa_tilde);

/* A freshly allocated reference state of m with every coordinate perturbed by up to `amp`
 * (z too) and random strains up to `strain`. */
double *tu_perturbed_state(const pk_model *m, double amp, double strain, uint64_t seed);

/* Run the CLI ($PUCKER, default ./pucker) with a shell command line suffix; capture stdout+stderr
 * into out (NUL-terminated, truncated to cap) and return the exit status (-1 if it did not run). */
int tu_run_cli(const char *args, char *out, size_t cap);

/* The same with stderr discarded: out holds stdout only (for output that is parsed). */
int tu_run_cli_stdout(const char *args, char *out, size_t cap);

/* Run the CLI with a formatted argument line; fail the test (with its output) on a non-zero
 * exit. */
__attribute__((format(printf, 1, 2))) void tu_cli_ok(const char *fmt, ...);

/* Run the CLI with a formatted argument line, stderr discarded, into out (cap bytes); fail the
 * test (with its output) unless the exit status is want. Returns out. */
__attribute__((format(printf, 4, 5))) char *tu_cli_stdout(char *out, size_t cap, int want,
                                                          const char *fmt, ...);

/* The same with exit status 0, stdout parsed as JSON (tu_json_parse). The caller json_decref()s. */
__attribute__((format(printf, 3, 4))) json_t *tu_cli_json(char *out, size_t cap, const char *fmt,
                                                          ...);

/* Run the CLI with stdout and stderr together into out; fail the test unless the exit status is
 * want and the output holds pucker's ": error: " and word. */
__attribute__((format(printf, 5, 6))) void tu_cli_fails(char *out, size_t cap, int want,
                                                        const char *word, const char *fmt, ...);

/* -- scratch directories (cmocka group setup and teardown) -- */

/* Make a fresh directory /tmp/pucker-<tag>-XXXXXX and write its name into dir (cap bytes).
 * Returns 0, or -1 when it cannot be made or does not fit. */
int tu_tmpdir_create(char *dir, size_t cap, const char *tag);

/* Remove directory dir and everything in it (rm -rf). Returns 0, or -1. */
int tu_tmpdir_remove(const char *dir);

/* -- parsed output: CSV by fields, JSON by jansson; each fails the test on malformed input -- */

/* Data rows of CSV text: lines starting with '#' are comments, the first other line is the
 * header. */
size_t tu_csv_rows(const char *csv);
/* Field `col` (a header name) of data row `row` (0-based), unquoted, into buf; fails the test
 * when the column or row does not exist. Returns buf. */
const char *tu_csv_str(const char *csv, size_t row, const char *col, char *buf, size_t cap);
/* The same as a number (the whole field must parse; "nan" and "inf" are accepted). */
double tu_csv_num(const char *csv, size_t row, const char *col);

/* Parse JSON text or fail with jansson's message and position. The caller json_decref()s. */
json_t *tu_json_parse(const char *text);
/* Member `key` of object o as a number (integer or real), failing when absent or not a number. */
double tu_json_num(const json_t *o, const char *key);

/* -- files -- */

/* The whole contents of file path (malloc'd, at least one byte; *n bytes), or NULL when it cannot
 * be opened. */
unsigned char *tu_slurp(const char *path, size_t *n);

/* Copy file from to file to (cp); 0 or the shell's status. */
int tu_copy_file(const char *from, const char *to);

/* dst = tmpl with its one "%s" replaced by arg (command templates in tables are data, not format
 * strings). */
void tu_subst(char *dst, size_t cap, const char *tmpl, const char *arg);

/* -- relaxed states and dense Hessians -- */

/* A freshly allocated state of m relaxed (default options but grad_tol) from the reference state
 * with the impurities displaced by spins[i]*dz (spins: one sign per impurity). flat: 0 in 3D,
 * 1 in the plane only, 2 in the plane first and then in 3D from there. Fails the test when a
 * relaxation fails or does not converge; *energy is the final energy. */
double *tu_relaxed(const pk_model *m, const signed char *spins, double dz, int flat,
                   double grad_tol, double *energy);

/* The n eigenvalues (ascending, into w) of the Hessian of m at x restricted to the coordinates
 * idx[0..n), from central differences of the gradient with step h, symmetrised, by LAPACK. x is
 * restored. */
void tu_fd_hessian_eigen(const pk_model *m, double *x, const size_t *idx, int n, double h,
                         double *w);

/* -- networks -- */

/* The small catalog of the network tests: pucker enumerate of the (2,2) array at gamma 60 with up
 * to max_impurities per cell (L-BFGS, Newton polish, one thread) into path. */
void tu_enumerate_22(const char *path, int max_impurities);

/* The networks in files pa and pb have the same saddle rows (at least one; bit for bit, with
 * their coordinates) and the same minima; `what` names the comparison in a failure. */
void tu_assert_same_network(const char *pa, const char *pb, const char *what);

/* -- the paper's Ising states -- */

/* Shell correlations (c1, c2, c3) of the seven candidate states of the triangular superlattice,
 * the table of ISING-STATES.md (paper Sec. IV.A), in its order. */
extern const double tu_ising_state_corr[7][3];

/* The pid of the rank `rank` of an MPI job whose mpirun is `parent` (a child of it with
 * OMPI_COMM_WORLD_RANK=rank in its environment), or -1. */
pid_t tu_rank_pid(pid_t parent, int rank);

/* Start `sh -c cmd` in a process group of its own (e.g. mpirun and its ranks, killed together by
 * kill(-pid, ...)); its pid. */
pid_t tu_start_group(const char *cmd);

/* Whether process p has exited: gone, or a zombie nobody reaped (its files are closed and its
 * locks released). */
int tu_pid_exited(pid_t p);

#endif
