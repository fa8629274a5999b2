/* pucker threshold: buckling thresholds (paper Sec. II.B, III.C, IV.B, V). Default: gamma_c of the
 * model's flat state by linear stability (bisection on kappa_tilde with Cholesky factorisations of
 * the out-of-plane Hessian), with the unstable mode's impurity signs; --pattern P: the smallest
 * gamma at which a relaxation from P stays buckled with P; --scan-R R1:R2: gamma_c of a single
 * impurity for each domain radius and the linear extrapolation in 1/R (Figs. vl, vlsq). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "pucker/threshold.h"

static const cli_spec threshold_help = {
    .before =
        "usage: pucker threshold [model flags] [options]\n"
        "       pucker threshold [model flags] --pattern P [options]\n"
        "       pucker threshold --lattice tri|square --scan-R R1:R2 [--step S] [options]\n\n"
        "Buckling thresholds, gamma = Y*Omega0/kappa changed through kappa_tilde at fixed k\n"
        "(--gamma and --kappa-tilde are therefore ignored).\n"
        "  default      gamma_c of the flat state by linear stability: the 2D-relaxed sheet is\n"
        "               stationary in 3D, and its out-of-plane Hessian kt*B + S loses positive\n"
        "               definiteness at kt_c; found by bisection with Cholesky factorisations\n"
        "               (each one a proof), reported with the unstable mode's impurity signs.\n"
        "  --pattern P  the threshold of one spin pattern: the smallest gamma at which a\n"
        "               relaxation from P (FIRE, then Newton) stays buckled with P's signs,\n"
        "               RMS impurity height above --rms-floor; bisection with relaxations.\n"
        "  --scan-R R1:R2  gamma_c of a single impurity in the hexagonal (tri) or square\n"
        "               domain of each radius R1, R1+S, ..., R2, and the least-squares fit\n"
        "               gamma_c = gamma_inf + slope/R with standard errors.\n"
        "Method and limits: docs/hessian.md. The relaxation flags apply to the 2D relaxation of\n"
        "the flat state and to the first stage of each pattern relaxation (defaults there:\n"
        "--tol 1e-7, --max-evals 200000).\n\n"};

typedef struct {
    long r1, r2;
    int given;
} r_range;

static int parse_range(const char *cmd, const cli_opt *o, const char *arg)
{
    r_range *rr = o->ctx;
    long *r1 = &rr->r1, *r2 = &rr->r2;
    rr->given = 1;
    const char *colon = strchr(arg, ':');
    if (!colon || colon == arg || !colon[1]) {
        cli_error(cmd, "--scan-R: expected R1:R2, got '%s'", arg);
        return CLI_USAGE;
    }
    char a[64];
    size_t len = (size_t)(colon - arg);
    if (len >= sizeof a) {
        cli_error(cmd, "--scan-R: '%s' is too long", arg);
        return CLI_USAGE;
    }
    memcpy(a, arg, len);
    a[len] = '\0';
    if (cli_parse_long(cmd, "--scan-R", a, 1, 100000, r1) != CLI_OK ||
        cli_parse_long(cmd, "--scan-R", colon + 1, 1, 100000, r2) != CLI_OK)
        return CLI_USAGE;
    if (*r2 < *r1) {
        cli_error(cmd, "--scan-R: R2 (%ld) must be >= R1 (%ld)", *r2, *r1);
        return CLI_USAGE;
    }
    return CLI_OK;
}

static void json_model(cli_json *j, const pk_model *m, const cli_model_opts *mo)
{
    pk_cell c = pk_mesh_cell(pk_model_mesh(m));
    pk_params p = pk_model_params(m);
    cli_json_str(j, "lattice", pk_lattice_name(mo->lattice));
    cli_json_ints(j, "cell", (long[]){c.a11, c.a12, c.a21, c.a22}, 4);
    long R = mo->has_cell ? (mo->hex_R ? mo->hex_R : mo->square_R) : mo->default_R;
    if (R > 0)
        cli_json_int(j, "R", R);
    else
        cli_json_num(j, "R", NAN);
    cli_json_int(j, "n_nodes", (long)pk_model_n_nodes(m));
    cli_json_int(j, "n_impurities", (long)pk_model_n_impurities(m));
    cli_json_num(j, "eps", p.eps);
    cli_json_num(j, "k", p.k);
    cli_json_str(j, "omega0_convention", pk_omega0_name(mo->omega0));
    cli_json_num(j, "omega0", pk_omega0(mo->lattice, p.eps, mo->omega0));
}

static void json_linear(cli_json *j, const pk_threshold_result *r, const char *signs, double rtol)
{
    cli_json_bool(j, "has_threshold", r->has_threshold);
    cli_json_num(j, "gamma_c", r->gamma_c);
    cli_json_num(j, "gamma_lo", r->gamma_lo);
    cli_json_num(j, "gamma_hi", r->gamma_hi);
    cli_json_num(j, "kappa_tilde_c", r->kappa_tilde_c);
    cli_json_num(j, "kt_lo", r->kt_lo);
    cli_json_num(j, "kt_hi", r->kt_hi);
    cli_json_num(j, "rtol", rtol);
    cli_json_str(j, "mode_signs", signs);
    cli_json_num(j, "mode_eigenvalue", r->mode_eigenvalue);
    cli_json_int(j, "mode_multiplicity", r->mode_multiplicity);
    cli_json_num(j, "flat_energy", r->flat_energy);
    cli_json_num(j, "flat_max_grad", r->flat_max_grad);
    cli_json_str(j, "flat_stop", pk_stop_name(r->flat_stop));
    cli_json_int(j, "factorizations", r->factorizations);
    cli_json_num(j, "seconds", r->seconds);
}

int cmd_threshold(int argc, char **argv)
{
    const char *cmd = "threshold";
    cli_model_opts mo;
    cli_model_opts_init(&mo);
    pk_threshold_opts to = pk_threshold_opts_default();
    pk_pattern_threshold_opts po = pk_pattern_threshold_opts_default();
    cli_relax_flags rf;
    cli_relax_flags_init(&rf, &to.relax);
    const char *pattern = NULL;
    r_range rr = {0, 0, 0};
    long step = 1;
    int json = 0, quiet = 0, rc = CLI_USAGE;
    pk_model *m = NULL;
    signed char *spins = NULL, *signs = NULL;
    char *str = NULL;
    long *Rs = NULL;
    double *Rd = NULL, *gd = NULL;
    pk_threshold_result *res = NULL;
    cli_opt table[] = {
        {.kind = CLI_INCLUDE, .sub = mo.table},
        {.kind = CLI_INCLUDE, .sub = rf.table},
        {.kind = CLI_SECTION, .help = "Threshold options:"},
        {"pattern", CLI_STRING, CLI_DEST(pattern), .arg = "P",
         .help = "the threshold of this spin pattern (see above)"},
        {"scan-R", CLI_CUSTOM, .parse = parse_range, .ctx = &rr, .arg = "R1:R2",
         .help = "gamma_c of a single impurity for each domain radius (see above)"},
        {"rtol", CLI_DOUBLE, CLI_DEST(to.rtol), CLI_OPEN, CLI_OPEN, 0.0, 1.0, .arg = "T",
         .help = "kappa_tilde bracket width of the linear threshold (default\n"
                 "1e-8, so gamma_c is known to better than 1e-6)"},
        {"step", CLI_INT, CLI_DEST(step), CLI_CLOSED, CLI_CLOSED, 1, 100000, .arg = "S",
         .help = "radius step of --scan-R (default 1)"},
        {"rms-floor", CLI_DOUBLE, CLI_DEST(po.rms_floor), .arg = "H",
         .help = "--pattern: buckled means RMS height > H (default 1e-4 a0)"},
        {"pattern-rtol", CLI_DOUBLE, CLI_DEST(po.rtol), .arg = "T",
         .help = "--pattern: relative width of the gamma bracket (default 1e-4)"},
        {"gamma-start", CLI_DOUBLE, CLI_DEST(po.gamma_start), .arg = "G",
         .help = "--pattern: lower end of the search (default 0.999 x the\n"
                 "linear gamma_c of the flat state)"},
        {"gamma-max", CLI_DOUBLE, CLI_DEST(po.gamma_max), .arg = "G",
         .help = "--pattern: give up above G (default 1000)"},
        {"dz", CLI_DOUBLE, CLI_DEST(po.dz), .arg = "D",
         .help = "--pattern: initial impurity displacement (default 0.1)"},
        {.kind = CLI_SECTION, .help = "Output:"},
        CLI_ON("json", json, "one JSON object on stdout"),
        CLI_ON("quiet", quiet, "no progress lines on stderr"),
        {0},
    };
    if ((rc = cli_parse(cmd, table, argc, argv, &threshold_help, NULL)) != CLI_OK) {
        rc = cli_exit_code(rc);
        goto done;
    }
    rc = CLI_USAGE;
    /* relaxation flags go to both the flat relaxation and the pattern relaxations */
    cli_relax_flags_copy_given(&rf, &po.relax);
    int scan = rr.given;
    long r1 = rr.r1, r2 = rr.r2;
    int cell_flags = cli_given(mo.table, "hex") + cli_given(mo.table, "square") +
                         cli_given(mo.table, "cell") + cli_given(mo.table, "array") +
                         cli_given(mo.table, "sites") >
                     0;
    if (scan && (pattern || cell_flags)) {
        cli_error(cmd, "--scan-R builds single-impurity hexagonal (tri) or square domains; it "
                       "cannot be combined with --pattern, --hex, --square, --cell, --array or "
                       "--sites");
        goto done;
    }
    to.omega0 = po.omega0 = mo.omega0;
    pk_err err = {0, ""};
    if (pk_relax_opts_check(&to.relax, &err) != PK_OK) {
        cli_error(cmd, "%s", err.msg);
        goto done;
    }

    /* -- the finite-size scan -- */
    if (scan) {
        size_t n = (size_t)((r2 - r1) / step + 1);
        Rs = malloc(n * sizeof *Rs);
        Rd = malloc(n * sizeof *Rd);
        gd = malloc(n * sizeof *gd);
        res = malloc(n * sizeof *res);
        if (!Rs || !Rd || !gd || !res) {
            cli_error(cmd, "out of memory");
            rc = CLI_FAILED;
            goto done;
        }
        pk_params p = {mo.eps, mo.k, 0.0};
        for (size_t i = 0; i < n; i++) {
            Rs[i] = r1 + (long)i * step;
            Rd[i] = (double)Rs[i];
            if (!quiet)
                cli_info(cmd, "R = %ld...", Rs[i]);
            if (pk_threshold_scan_R(mo.lattice, &p, &Rs[i], 1, &to, &res[i], &err) != PK_OK) {
                cli_error(cmd, "R = %ld: %s", Rs[i], err.msg);
                rc = err.code == PK_EINVAL ? CLI_USAGE : CLI_FAILED;
                goto done;
            }
            if (!res[i].has_threshold) {
                cli_error(cmd,
                          "R = %ld: the flat state is stable for every kappa_tilde (no "
                          "threshold at eps = %g)",
                          Rs[i], mo.eps);
                rc = CLI_FAILED;
                goto done;
            }
            gd[i] = res[i].gamma_c;
        }
        pk_inverse_R_fit fit;
        int have_fit = n >= 2 && pk_threshold_fit_inverse_R(Rd, gd, n, &fit, &err) == PK_OK;
        pk_lattice_kind kind = mo.lattice;
        if (json) {
            cli_json j;
            cli_json_begin(&j, stdout);
            cli_json_str(&j, "mode", "scan-R");
            cli_json_str(&j, "lattice", pk_lattice_name(kind));
            cli_json_str(&j, "domain", kind == PK_LATTICE_TRI ? "hex" : "square");
            cli_json_num(&j, "eps", mo.eps);
            cli_json_num(&j, "k", mo.k);
            cli_json_str(&j, "omega0_convention", pk_omega0_name(mo.omega0));
            cli_json_num(&j, "omega0", pk_omega0(kind, mo.eps, mo.omega0));
            cli_json_open(&j, "points", '[');
            for (size_t i = 0; i < n; i++) {
                cli_json_open(&j, NULL, '{');
                cli_json_int(&j, "R", Rs[i]);
                cli_json_num(&j, "gamma_c", res[i].gamma_c);
                cli_json_num(&j, "gamma_lo", res[i].gamma_lo);
                cli_json_num(&j, "gamma_hi", res[i].gamma_hi);
                cli_json_num(&j, "kappa_tilde_c", res[i].kappa_tilde_c);
                cli_json_num(&j, "seconds", res[i].seconds);
                cli_json_close(&j);
            }
            cli_json_close(&j);
            if (have_fit) {
                cli_json_open(&j, "fit", '{');
                cli_json_str(&j, "model", "gamma_c = gamma_inf + slope / R, least squares");
                cli_json_int(&j, "n", (long)fit.n);
                cli_json_num(&j, "gamma_inf", fit.gamma_inf);
                cli_json_num(&j, "gamma_inf_err", fit.gamma_inf_err);
                cli_json_num(&j, "slope", fit.slope);
                cli_json_num(&j, "slope_err", fit.slope_err);
                cli_json_num(&j, "rms_residual", fit.rms_residual);
                cli_json_close(&j);
                cli_json_num(&j, "gamma_c", fit.gamma_inf);
                cli_json_num(
                    &j, "kappa_tilde_c",
                    pk_kappa_tilde_for_gamma(kind, mo.eps, mo.k, fit.gamma_inf, mo.omega0));
            } else {
                cli_json_num(&j, "gamma_c", res[n - 1].gamma_c);
                cli_json_num(&j, "kappa_tilde_c", res[n - 1].kappa_tilde_c);
            }
            cli_json_str(&j, "mode_signs", "+");
            cli_json_end(&j);
        } else {
            printf("single impurity, %s host, %s domains, eps %g, k %g, Omega0 %s\n",
                   pk_lattice_name(kind), kind == PK_LATTICE_TRI ? "hexagonal" : "square", mo.eps,
                   mo.k, pk_omega0_name(mo.omega0));
            printf("%6s %16s %16s\n", "R", "gamma_c", "kappa_tilde_c");
            for (size_t i = 0; i < n; i++)
                printf("%6ld %16.10f %16.10g\n", Rs[i], res[i].gamma_c, res[i].kappa_tilde_c);
            if (have_fit)
                printf("fit gamma_c = gamma_inf + slope/R over %zu points: gamma_inf = %.6f +- "
                       "%.6f, slope = %.4f +- %.4f (rms residual %.3g)\n",
                       fit.n, fit.gamma_inf, fit.gamma_inf_err, fit.slope, fit.slope_err,
                       fit.rms_residual);
        }
        rc = CLI_OK;
        goto done;
    }

    /* -- one model: linear threshold, and the pattern's -- */
    m = cli_model_build(cmd, &mo);
    if (!m)
        goto done;
    size_t ni = pk_model_n_impurities(m);
    signs = malloc(ni + 1);
    str = malloc(ni + 1);
    if (!signs || !str) {
        cli_error(cmd, "out of memory");
        rc = CLI_FAILED;
        goto done;
    }
    if (pattern && (rc = cli_start_state(cmd, m, pattern, po.dz, 0, NULL, &spins)) != CLI_OK)
        goto done;
    rc = CLI_USAGE;
    if (!quiet)
        cli_info(cmd, "linear stability of the flat state (%zu nodes)...", pk_model_n_nodes(m));
    pk_threshold_result lr;
    if (pk_threshold_linear(m, &to, &lr, NULL, NULL, signs, &err) != PK_OK) {
        cli_error(cmd, "%s", err.msg);
        rc = err.code == PK_EINVAL ? CLI_USAGE : CLI_FAILED;
        goto done;
    }
    pk_spins_format(signs, ni, str);
    pk_pattern_threshold_result pr;
    memset(&pr, 0, sizeof pr);
    if (pattern) {
        if (!quiet)
            cli_info(cmd, "pattern threshold by bisection with relaxations...");
        if (pk_threshold_pattern(m, spins, &po, &pr, &err) != PK_OK) {
            cli_error(cmd, "--pattern: %s", err.msg);
            rc = err.code == PK_EINVAL ? CLI_USAGE : CLI_FAILED;
            goto done;
        }
    }
    char *pat = pattern ? malloc(ni + 1) : NULL;
    if (pat)
        pk_spins_format(spins, ni, pat);
    if (json) {
        cli_json j;
        cli_json_begin(&j, stdout);
        cli_json_str(&j, "mode", pattern ? "pattern" : "linear");
        json_model(&j, m, &mo);
        if (pattern) {
            cli_json_str(&j, "pattern", pat ? pat : "");
            cli_json_bool(&j, "found", pr.found);
            cli_json_num(&j, "gamma_c", pr.gamma_c);
            cli_json_num(&j, "gamma_lo", pr.gamma_lo);
            cli_json_num(&j, "gamma_hi", pr.gamma_hi);
            cli_json_num(&j, "kappa_tilde_c", pr.kappa_tilde_c);
            cli_json_num(&j, "rms_height_hi", pr.rms_hi);
            cli_json_num(&j, "rms_floor", po.rms_floor);
            cli_json_num(&j, "pattern_rtol", po.rtol);
            cli_json_bool(&j, "is_minimum_hi", pr.is_minimum_hi);
            cli_json_int(&j, "relaxations", pr.n_relaxations);
            cli_json_num(&j, "gamma_c_linear", lr.gamma_c);
            cli_json_str(&j, "mode_signs", str);
            cli_json_num(&j, "seconds", pr.seconds);
            cli_json_open(&j, "linear", '{');
            json_linear(&j, &lr, str, to.rtol);
            cli_json_close(&j);
        } else {
            json_linear(&j, &lr, str, to.rtol);
        }
        cli_json_end(&j);
    } else {
        pk_cell cl = pk_mesh_cell(pk_model_mesh(m));
        long R = mo.has_cell ? (mo.hex_R ? mo.hex_R : mo.square_R) : mo.default_R;
        printf("lattice %s, cell (%ld,%ld;%ld,%ld)", pk_lattice_name(mo.lattice), cl.a11, cl.a12,
               cl.a21, cl.a22);
        if (R > 0)
            printf(" (%s R = %ld)", mo.lattice == PK_LATTICE_TRI ? "hexagon" : "square", R);
        printf(": %zu nodes, %zu impurities; eps %g, k %g\n", pk_model_n_nodes(m), ni, mo.eps,
               mo.k);
        printf("flat state: energy %.15g, max |grad| %.3g (%s)\n", lr.flat_energy, lr.flat_max_grad,
               pk_stop_name(lr.flat_stop));
        if (lr.has_threshold) {
            printf("linear stability: gamma_c = %.10g  (bracket %.10g .. %.10g; Omega0 %s = "
                   "%.6g)\n",
                   lr.gamma_c, lr.gamma_lo, lr.gamma_hi, pk_omega0_name(mo.omega0),
                   pk_omega0(mo.lattice, mo.eps, mo.omega0));
            printf("kappa_tilde_c = %.10g; unstable mode at the impurities: %s\n", lr.kappa_tilde_c,
                   str);
            if (lr.mode_multiplicity > 1)
                printf("degenerate: %ld modes go unstable together; the signs are one member of "
                       "their eigenspace\n",
                       lr.mode_multiplicity);
            printf("(%ld Cholesky factorisations, %.3f s)\n", lr.factorizations, lr.seconds);
        } else {
            printf("linear stability: the flat state is stable for every kappa_tilde\n");
        }
        if (pattern) {
            if (pr.found)
                printf("pattern %s: gamma_c = %.6g (bracket %.6g .. %.6g), RMS height %.4g at the "
                       "upper end, %s; %d relaxations, %.1f s\n",
                       pat ? pat : "", pr.gamma_c, pr.gamma_lo, pr.gamma_hi, pr.rms_hi,
                       pr.is_minimum_hi ? "a local minimum" : "not a proved minimum",
                       pr.n_relaxations, pr.seconds);
            else
                printf("pattern %s: not kept buckled up to gamma = %g\n", pat ? pat : "",
                       po.gamma_max);
        }
    }
    free(pat);
    rc = CLI_OK;
done:
    free(Rs);
    free(Rd);
    free(gd);
    free(res);
    free(signs);
    free(spins);
    free(str);
    pk_model_destroy(m);
    cli_model_opts_free(&mo);
    return rc;
}
