/* pucker theory: the continuum Fourier-space buckling threshold (paper Sec. III.B, IV.B, V.B;
 * Figs. bz, compare, comparesq). For n = 1..nmax it prints the number of height modes, gamma_c,
 * the lowest mode's heights at the pattern's sites and its Landau coefficients (Sec. III.A), then
 * the linear extrapolation of gamma_c in 1/Gmax that drops the smallest n (docs/fourier.md). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "pucker/fourier.h"

/* Largest nmax: the triangular zigzag problem has 12 n(n+1) modes, dense matrices of that order
 * squared (n = 16: 3264 modes, 85 MB per matrix, tens of seconds). */
#define NMAX_LIMIT 16

static const cli_spec theory_help = {
    .before =
        "usage: pucker theory [options]\n\n"
        "Buckling threshold gamma_c of the continuum Fourier-space theory (paper Sec. III.B,\n"
        "IV.B, V.B): the quadratic energy of Eq. (quad) on the reciprocal vectors of the height\n"
        "pattern inside the hexagon (square) of radius Gmax = n g0, solved exactly as a\n"
        "generalised eigenproblem for n = 1..nmax, then extrapolated linearly in 1/Gmax.\n\n",
    .after =
        "\nHeights are those of the lowest mode at the pattern's impurity sites, scaled so the\n"
        "largest is 1; 'deg' is the multiplicity of the lowest eigenvalue. Landau columns: quad\n"
        "and quartic in units of g0^4, m1_coeff with m1^2 = Omega0 m1_coeff (gamma/gamma_c -\n"
        "1)/gamma. See docs/fourier.md.\n"};

/* The paper's extrapolations (Sec. IV.B and V.B), for the comparison line: from the one table of
 * the paper's numbers (pucker/paper.h). */
static double paper_value(pk_lattice_kind lat, pk_fourier_pattern pat)
{
    const char *state = pat == PK_PATTERN_FERRO     ? "ferro"
                        : pat == PK_PATTERN_STRIPED ? "striped"
                        : lat == PK_LATTICE_TRI     ? "zigzag"
                                                    : "checkerboard";
    char name[64];
    snprintf(name, sizeof name, "fourier.%s.%s.gamma_inf", lat == PK_LATTICE_TRI ? "tri" : "square",
             state);
    const pk_paper_value *v = pk_paper_value_find(name);
    return v ? v->value : NAN;
}

typedef struct {
    pk_fourier_row row;
    size_t n_couplings;
    pk_fourier_landau landau;
    int has_landau;
    double heights[4]; /* at the pattern's sites, scaled to max |h| = 1 */
    size_t n_sites;
    int pattern_match; /* every site height has its spin's sign */
    double m1, height_pred;
} theory_row;

static int solve_row(const char *cmd, const pk_fourier_opts *o, theory_row *t, double gamma,
                     double omega0)
{
    pk_err err;
    pk_fourier *f = pk_fourier_create(o, &err);
    if (!f) {
        cli_error(cmd, "n = %d: %s", o->n, err.msg);
        return CLI_FAILED;
    }
    t->row.n = o->n;
    t->row.n_modes = pk_fourier_n_modes(f);
    t->row.gamma_c = pk_fourier_threshold(f, 0);
    t->row.gamma_c2 = pk_fourier_threshold(f, 1);
    t->row.degeneracy = pk_fourier_degeneracy(f);
    t->n_couplings = pk_fourier_n_couplings(f);
    t->n_sites = pk_fourier_n_sites(f);
    double hmax = 0.0;
    t->pattern_match = 1;
    for (size_t i = 0; i < t->n_sites && i < 4; i++) {
        double r[2];
        int spin;
        pk_fourier_site(f, i, r, &spin);
        t->heights[i] = pk_fourier_eval(f, pk_fourier_lowest_mode(f), r[0], r[1]);
        if (fabs(t->heights[i]) > hmax)
            hmax = fabs(t->heights[i]);
        if (!(t->heights[i] * spin > 0.0))
            t->pattern_match = 0;
    }
    for (size_t i = 0; i < t->n_sites && i < 4; i++)
        t->heights[i] = hmax > 0.0 ? t->heights[i] / hmax : 0.0;
    t->has_landau = pk_fourier_landau_get(f, &t->landau, &err) == PK_OK;
    t->m1 = t->height_pred = NAN;
    if (t->has_landau && isfinite(gamma)) {
        t->m1 = pk_fourier_landau_m1(&t->landau, gamma, omega0);
        t->height_pred = t->m1 * t->landau.height_rel;
    }
    pk_fourier_destroy(f);
    return CLI_OK;
}

/* The lowest mode at opts->n on an M x M grid over the period cell, row-major, owned by caller. */
static double *sample_grid(const char *cmd, const pk_fourier_opts *o, long M, double A1[2],
                           double A2[2])
{
    pk_err err;
    pk_fourier *f = pk_fourier_create(o, &err);
    if (!f) {
        cli_error(cmd, "grid: %s", err.msg);
        return NULL;
    }
    double *g = malloc((size_t)(M * M) * sizeof *g);
    if (!g) {
        cli_error(cmd, "grid: out of memory");
        pk_fourier_destroy(f);
        return NULL;
    }
    pk_fourier_period_cell(f, A1, A2);
    for (long i = 0; i < M; i++)
        for (long j = 0; j < M; j++) {
            double u = (double)i / (double)M, w = (double)j / (double)M;
            g[i * M + j] = pk_fourier_eval(f, pk_fourier_lowest_mode(f), u * A1[0] + w * A2[0],
                                           u * A1[1] + w * A2[1]);
        }
    pk_fourier_destroy(f);
    return g;
}

static void print_text(const pk_fourier_opts *o, const theory_row *t, int nmax,
                       const pk_fourier_fit *fit, int has_fit, double gamma)
{
    printf("%s host, %s pattern; modes and coupling G inside the %s of radius n g0%s\n",
           pk_lattice_name(o->lattice), pk_fourier_pattern_name(o->pattern),
           o->lattice == PK_LATTICE_TRI ? "hexagon" : "square",
           o->truncate_couplings ? "" : " (modes only: every coupling G kept)");
    printf("%3s %6s %14s %14s %4s %9s %9s %9s  %s\n", "n", "modes", "gamma_c", "gamma_c2", "deg",
           "quad", "quartic", "m1_coeff", "site heights");
    for (int i = 0; i < nmax; i++) {
        const theory_row *r = &t[i];
        printf("%3d %6zu %14.8f %14.8f %4zu", r->row.n, r->row.n_modes, r->row.gamma_c,
               r->row.gamma_c2, r->row.degeneracy);
        if (r->has_landau)
            printf(" %9.5f %9.5f %9.5f ", r->landau.quad, r->landau.quartic, r->landau.m1_coeff);
        else
            printf(" %9s %9s %9s ", "-", "-", "-");
        for (size_t s = 0; s < r->n_sites; s++)
            printf(" %+.4f", r->heights[s]);
        printf("%s\n", r->pattern_match ? "" : "  (does not follow the spins)");
    }
    if (isfinite(gamma)) {
        printf("Landau prediction at gamma = %g:\n", gamma);
        for (int i = 0; i < nmax; i++)
            printf("  n = %d: m1 = %.6g a0, impurity height above its cell corners %.6g a0\n",
                   t[i].row.n, t[i].m1, t[i].height_pred);
    }
    if (has_fit)
        printf("extrapolation, gamma_c linear in 1/Gmax over n = %d..%d: gamma_c(inf) = %.4f "
               "(slope %.4f, residual %.3g); paper: %.1f\n",
               fit->n_first, fit->n_last, fit->intercept, fit->slope, fit->residual,
               paper_value(o->lattice, o->pattern));
    else
        printf("extrapolation: needs at least 2 rows after dropping the smallest n\n");
}

static void print_json(const pk_fourier_opts *o, const theory_row *t, int nmax, size_t drop,
                       const pk_fourier_fit *fit, int has_fit, double gamma, double eps,
                       double omega0, long grid_m, const double *grid, const double A1[2],
                       const double A2[2])
{
    cli_json j;
    cli_json_begin(&j, stdout);
    cli_json_str(&j, "lattice", pk_lattice_name(o->lattice));
    cli_json_str(&j, "pattern", pk_fourier_pattern_name(o->pattern));
    cli_json_bool(&j, "truncate_couplings", o->truncate_couplings);
    cli_json_num(&j, "R", o->R);
    cli_json_int(&j, "nmax", nmax);
    cli_json_open(&j, "rows", '[');
    for (int i = 0; i < nmax; i++) {
        const theory_row *r = &t[i];
        cli_json_open(&j, NULL, '{');
        cli_json_int(&j, "n", r->row.n);
        cli_json_int(&j, "modes", (long)r->row.n_modes);
        cli_json_int(&j, "couplings", (long)r->n_couplings);
        cli_json_num(&j, "gamma_c", r->row.gamma_c);
        cli_json_num(&j, "gamma_c2", r->row.gamma_c2);
        cli_json_int(&j, "degeneracy", (long)r->row.degeneracy);
        cli_json_nums(&j, "site_heights", r->heights, r->n_sites);
        cli_json_bool(&j, "pattern_match", r->pattern_match);
        if (r->has_landau) {
            cli_json_open(&j, "landau", '{');
            cli_json_num(&j, "quad", r->landau.quad);
            cli_json_num(&j, "quartic", r->landau.quartic);
            cli_json_num(&j, "quartic_all_q", r->landau.quartic_all_q);
            cli_json_num(&j, "m1_coeff", r->landau.m1_coeff);
            cli_json_num(&j, "height0", r->landau.height0);
            cli_json_num(&j, "height_rel", r->landau.height_rel);
            if (isfinite(gamma)) {
                cli_json_num(&j, "m1", r->m1);
                cli_json_num(&j, "height_pred", r->height_pred);
            }
            cli_json_close(&j);
        }
        cli_json_close(&j);
    }
    cli_json_close(&j);
    if (isfinite(gamma)) {
        cli_json_num(&j, "gamma", gamma);
        cli_json_num(&j, "eps", eps);
        cli_json_num(&j, "omega0", omega0);
    }
    cli_json_int(&j, "fit_dropped", (long)drop);
    if (has_fit) {
        cli_json_open(&j, "fit", '{');
        cli_json_num(&j, "intercept", fit->intercept);
        cli_json_num(&j, "slope", fit->slope);
        cli_json_num(&j, "residual", fit->residual);
        cli_json_int(&j, "n_first", fit->n_first);
        cli_json_int(&j, "n_last", fit->n_last);
        cli_json_close(&j);
    }
    cli_json_num(&j, "gamma_c_extrapolated", has_fit ? fit->intercept : NAN);
    cli_json_num(&j, "paper_gamma_c_extrapolated", paper_value(o->lattice, o->pattern));
    if (grid) {
        cli_json_open(&j, "grid", '{');
        cli_json_int(&j, "n", nmax);
        cli_json_open(&j, "A1", '[');
        cli_json_elem_num(&j, A1[0]);
        cli_json_elem_num(&j, A1[1]);
        cli_json_close(&j);
        cli_json_open(&j, "A2", '[');
        cli_json_elem_num(&j, A2[0]);
        cli_json_elem_num(&j, A2[1]);
        cli_json_close(&j);
        cli_json_str(&j, "layout", "values[i][j] at (i/M) A1 + (j/M) A2");
        cli_json_open(&j, "values", '[');
        for (long a = 0; a < grid_m; a++) {
            cli_json_open(&j, NULL, '[');
            for (long b = 0; b < grid_m; b++)
                cli_json_elem_num(&j, grid[a * grid_m + b]);
            cli_json_close(&j);
        }
        cli_json_close(&j);
        cli_json_close(&j);
    }
    cli_json_end(&j);
}

int cmd_theory(int argc, char **argv)
{
    const char *cmd = "theory";
    pk_fourier_opts o = pk_fourier_opts_default();
    const char *pattern_name = "ferro";
    long nmax = 7, drop = 2, grid_m = 0;
    double gamma = NAN, eps = 0.1;
    int json = 0, rc = CLI_USAGE;
    theory_row *t = NULL;
    double *grid = NULL;
    pk_err err;
    cli_opt table[] = {
        {"lattice", CLI_CUSTOM, CLI_DEST(o.lattice), .parse = cli_opt_lattice, .arg = "tri|square",
         .help = "host lattice (default tri)"},
        {"pattern", CLI_STRING, CLI_DEST(pattern_name), .arg = "P",
         .help = "tri: ferro, striped, zigzag; square: ferro, striped,\n"
                 "checkerboard (default ferro)"},
        {"nmax", CLI_INT, CLI_DEST(nmax), CLI_CLOSED, CLI_CLOSED, 1, NMAX_LIMIT, .arg = "N",
         .help = "largest truncation n, 1.." CLI_STR(NMAX_LIMIT) " (default 7)"},
        {"drop", CLI_INT, CLI_DEST(drop), CLI_CLOSED, CLI_CLOSED, 0, NMAX_LIMIT, .arg = "K",
         .help = "smallest n left out of the fit (default 2, as in the paper)"},
        {"R", CLI_DOUBLE, CLI_DEST(o.R), CLI_OPEN, 0, 0.0, 0, .arg = "r",
         .help = "domain radius in a0 (default 1; the results do not depend\non it)"},
        {"all-couplings", CLI_FLAG, CLI_DEST(o.truncate_couplings), .set = 0,
         .help = "keep every impurity G in Eq. (quad), not only those inside\n"
                 "the polygon (not the paper's reading; 45.6 at n = 1, ferro)"},
        {"gamma", CLI_DOUBLE, CLI_DEST(gamma), CLI_OPEN, 0, 0.0, 0, .arg = "G",
         .help = "also predict the first mode's amplitude m1 and impurity\n"
                 "height at gamma = G from the Landau expansion (Sec. III.A)"},
        {"eps", CLI_DOUBLE, CLI_DEST(eps), CLI_OPEN, 0, 0.0, 0, .arg = "E",
         .help = "impurity dilation for that prediction (default 0.1;\n"
                 "Omega0 = 2 sqrt(3) eps a0^2 tri, 4 eps a0^2 square)"},
        {"grid", CLI_INT, CLI_DEST(grid_m), CLI_CLOSED, CLI_CLOSED, 2, 1000, .arg = "M",
         .help = "also sample the lowest mode at n = nmax on an M x M grid of\n"
                 "the pattern's period cell (JSON \"grid\", or text rows)"},
        CLI_ON("json", json,
               "one JSON object on stdout: rows (n, modes, gamma_c, ...),\n"
               "fit and gamma_c_extrapolated"),
        {0},
    };
    if ((rc = cli_parse(cmd, table, argc, argv, &theory_help, NULL)) != CLI_OK)
        return cli_exit_code(rc);
    rc = CLI_USAGE;
    if (pk_fourier_pattern_parse(pattern_name, o.lattice, &o.pattern, &err) != PK_OK) {
        cli_error(cmd, "--pattern: %s", err.msg);
        return CLI_USAGE;
    }
    /* The paper's linearised Omega0 (docs/model.md): the convention its gamma values use. */
    double omega0 = pk_omega0(o.lattice, eps, PK_OMEGA0_LINEAR);

    t = calloc((size_t)nmax, sizeof *t);
    pk_fourier_row *rows = malloc((size_t)nmax * sizeof *rows);
    if (!t || !rows) {
        cli_error(cmd, "out of memory");
        rc = CLI_FAILED;
        goto done_rows;
    }
    for (long n = 1; n <= nmax; n++) {
        o.n = (int)n;
        if (solve_row(cmd, &o, &t[n - 1], gamma, omega0) != CLI_OK) {
            rc = CLI_FAILED;
            goto done_rows;
        }
        rows[n - 1] = t[n - 1].row;
    }
    pk_fourier_fit fit;
    memset(&fit, 0, sizeof fit);
    int has_fit = 0;
    if ((size_t)nmax >= (size_t)drop + 2) {
        if (pk_fourier_fit_threshold(rows, (size_t)nmax, (size_t)drop, &fit, &err) != PK_OK) {
            cli_error(cmd, "fit: %s", err.msg);
            rc = CLI_FAILED;
            goto done_rows;
        }
        has_fit = 1;
    } else if (!json) {
        cli_info(cmd, "no extrapolation: %ld rows after dropping %ld (need 2)", nmax - drop, drop);
    }
    double A1[2] = {0, 0}, A2[2] = {0, 0};
    if (grid_m > 0) {
        o.n = (int)nmax;
        grid = sample_grid(cmd, &o, grid_m, A1, A2);
        if (!grid) {
            rc = CLI_FAILED;
            goto done_rows;
        }
    }
    o.n = (int)nmax;
    if (json) {
        print_json(&o, t, (int)nmax, (size_t)drop, &fit, has_fit, gamma, eps, omega0, grid_m, grid,
                   A1, A2);
    } else {
        print_text(&o, t, (int)nmax, &fit, has_fit, gamma);
        if (grid) {
            printf("lowest mode at n = %ld on %ld x %ld points (i/M) A1 + (j/M) A2, A1 = (%g, %g), "
                   "A2 = (%g, %g); one row per i:\n",
                   nmax, grid_m, grid_m, A1[0], A1[1], A2[0], A2[1]);
            for (long a = 0; a < grid_m; a++) {
                for (long b = 0; b < grid_m; b++)
                    printf("%s%.6g", b ? " " : "", grid[a * grid_m + b]);
                printf("\n");
            }
        }
    }
    rc = CLI_OK;
done_rows:
    free(rows);
    free(t);
    free(grid);
    return rc;
}
