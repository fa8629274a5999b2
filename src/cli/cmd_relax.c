/* pucker relax: build a model from the flags, start from a spin pattern, relax (by default with
 * the preconditioned L-BFGS plbfgs; also FIRE, NLopt's L-BFGS, pfire, Newton), and report energies,
 * heights and area (human summary or --json); --save writes the final state to HDF5
 * (docs/state-file.md). */
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "pucker/precond.h"
#include "pucker/store.h"

static const cli_spec relax_help = {
    .before =
        "usage: pucker relax [model flags] [options]\n\n"
        "Relax one state of the membrane (nodes and the tension-free periodic cell together)\n"
        "from an initial spin pattern and report it.\n\n"};

static int parse_precond(const char *cmd, const cli_opt *o, const char *arg)
{
    pk_err err;
    if (pk_precond_kind_parse(arg, (pk_precond_kind *)o->dest, &err) != PK_OK) {
        cli_error(cmd, "--precond: %s", err.msg);
        return CLI_USAGE;
    }
    return CLI_OK;
}

static int parse_precond_solver(const char *cmd, const cli_opt *o, const char *arg)
{
    pk_err err;
    if (pk_precond_solver_parse(arg, (pk_precond_solver *)o->dest, &err) != PK_OK) {
        cli_error(cmd, "--precond-solver: %s", err.msg);
        return CLI_USAGE;
    }
    return CLI_OK;
}

/* --method: the relaxers, and newton (FIRE hand-over, then Newton: cmd_hessian.c), which is not
 * a pk_method */
static int parse_method(const char *cmd, const cli_opt *o, const char *arg)
{
    int *newton = o->ctx;
    *newton = strcmp(arg, "newton") == 0;
    if (*newton)
        return CLI_OK;
    pk_err err;
    if (pk_method_parse(arg, (pk_method *)o->dest, &err) != PK_OK) {
        cli_error(cmd, "--method: %s", err.msg);
        return CLI_USAGE;
    }
    return CLI_OK;
}

/* -- reporting -- */

typedef struct {
    const cli_model_opts *mo;
    const pk_model *model;
    const pk_relax_opts *ro;
    const pk_relax_result *res;
    const pk_observables *obs;
    const double *heights, *imp_bend, *imp_stretch;
    const char *pattern_in;
    const cli_polish *polish;
    const cli_check *check;
} report;

static void print_summary(const report *r)
{
    const pk_model *m = r->model;
    pk_cell c = pk_mesh_cell(pk_model_mesh(m));
    pk_params p = pk_model_params(m);
    size_t ni = pk_model_n_impurities(m);
    printf("lattice %s, cell (%ld,%ld;%ld,%ld): %zu nodes, %zu impurities\n",
           pk_lattice_name(pk_mesh_lattice(pk_model_mesh(m))), c.a11, c.a12, c.a21, c.a22,
           pk_model_n_nodes(m), ni);
    printf("eps %g, k %g, kappa_tilde %.10g, gamma %.6g (Omega0 %s)\n", p.eps, p.k, p.kappa_tilde,
           cli_model_gamma(r->mo), pk_omega0_name(r->mo->omega0));
    printf("method %s%s: %s after %ld evaluations, %.3f s; max |grad| %.3g (nodes %.3g, cell "
           "%.3g)\n",
           pk_method_name(r->ro->method), r->ro->flat ? " (flat)" : "", pk_stop_name(r->res->stop),
           r->res->evaluations, r->res->seconds, r->res->max_grad, r->res->max_grad_nodes,
           r->res->max_grad_cell);
    printf("energy %.15g  (stretch %.15g, bend %.15g)\n", r->res->energy, r->res->parts.stretch,
           r->res->parts.bend);
    printf("area %.12g, delta_area %.12g (%.12g per impurity)\n", r->obs->area, r->obs->delta_area,
           ni ? r->obs->delta_area / (double)ni : 0.0);
    printf("rms impurity height %.10g (prismatic height %.10g)\n", r->obs->rms_height,
           r->obs->prismatic_height);
    if (ni) {
        size_t show = ni < 16 ? ni : 16;
        printf("heights (relative to cell boundary points):");
        for (size_t q = 0; q < show; q++)
            printf(" %+.6g", r->heights[q]);
        printf(ni > show ? " ...\n" : "\n");
    }
    cli_polish_print(r->polish);
    cli_check_print(r->check);
}

static void print_json(const report *r)
{
    const pk_model *m = r->model;
    pk_cell c = pk_mesh_cell(pk_model_mesh(m));
    pk_params p = pk_model_params(m);
    size_t ni = pk_model_n_impurities(m);
    cli_json j;
    cli_json_begin(&j, stdout);
    cli_json_str(&j, "lattice", pk_lattice_name(pk_mesh_lattice(pk_model_mesh(m))));
    cli_json_ints(&j, "cell", (long[]){c.a11, c.a12, c.a21, c.a22}, 4);
    cli_json_int(&j, "n_nodes", (long)pk_model_n_nodes(m));
    cli_json_int(&j, "n_impurities", (long)ni);
    cli_json_num(&j, "eps", p.eps);
    cli_json_num(&j, "k", p.k);
    cli_json_num(&j, "kappa_tilde", p.kappa_tilde);
    cli_json_num(&j, "gamma", cli_model_gamma(r->mo));
    cli_json_str(&j, "omega0_convention", pk_omega0_name(r->mo->omega0));
    cli_json_num(&j, "omega0", pk_omega0(r->mo->lattice, p.eps, r->mo->omega0));
    cli_json_str(&j, "method", r->polish->as_method ? "newton" : pk_method_name(r->ro->method));
    cli_json_bool(&j, "flat", r->ro->flat);
    cli_json_str(&j, "pattern_initial", r->pattern_in);
    cli_json_num(&j, "energy", r->res->energy);
    cli_json_num(&j, "e_stretch", r->res->parts.stretch);
    cli_json_num(&j, "e_bend", r->res->parts.bend);
    cli_json_num(&j, "max_grad", r->res->max_grad);
    cli_json_num(&j, "max_grad_nodes", r->res->max_grad_nodes);
    cli_json_num(&j, "max_grad_cell", r->res->max_grad_cell);
    cli_json_str(&j, "gradient_variables", "scaled node coordinates and cell strains");
    cli_json_num(&j, "tol", r->ro->grad_tol);
    cli_json_bool(&j, "converged", r->res->converged);
    cli_json_str(&j, "stop", pk_stop_name(r->res->stop));
    cli_json_int(&j, "iterations", r->res->iterations);
    cli_json_int(&j, "evaluations", r->res->evaluations);
    cli_json_num(&j, "area", r->obs->area);
    cli_json_num(&j, "ref_area", r->obs->ref_area);
    cli_json_num(&j, "delta_area", r->obs->delta_area);
    cli_json_nums(&j, "heights", r->heights, ni);
    cli_json_nums(&j, "impurity_e_stretch", r->imp_stretch, ni);
    cli_json_nums(&j, "impurity_e_bend", r->imp_bend, ni);
    cli_json_num(&j, "rms_height", r->obs->rms_height);
    cli_json_num(&j, "prismatic_height", r->obs->prismatic_height);
    cli_json_num(&j, "seconds", r->res->seconds);
    cli_polish_json(&j, "polish", r->polish);
    cli_check_json(&j, "check", r->check);
    cli_json_end(&j);
}

int cmd_relax(int argc, char **argv)
{
    const char *cmd = "relax";
    cli_model_opts mo;
    cli_model_opts_init(&mo);
    pk_relax_opts ro = pk_relax_opts_default();
    /* relax's default is the fastest proved route (docs/relaxation.md "The default"): plbfgs
     * with the flat-sheet preconditioner; the library's default (pk_relax, the explorer, scans)
     * stays fire, which needs no preconditioner */
    ro.method = PK_METHOD_PLBFGS;
    cli_relax_flags rf;
    cli_relax_flags_init(&rf, &ro);
    const char *pattern = "up", *save = NULL;
    double dz = 0.1;
    int json = 0, quiet = 0, rc = CLI_USAGE;
    int check = 0, polish = 0, newton = 0;
    cli_polish pol;
    cli_check ck;
    memset(&pol, 0, sizeof pol);
    memset(&ck, 0, sizeof ck);
    pk_model *m = NULL;
    double *x = NULL, *heights = NULL, *ib = NULL, *is = NULL;
    signed char *spins = NULL;
    pk_ws_cells *ws = NULL;
    cli_opt *method = cli_find(rf.table, "method");
    method->parse = parse_method;
    method->ctx = &newton;
    method->arg = "fire|lbfgs|plbfgs|pfire|newton";
    method->help = "plbfgs (default), pfire: L-BFGS and FIRE preconditioned by\n"
                   "the flat sheet's Hessian (--precond; docs/relaxation.md);\n"
                   "fire, lbfgs: FIRE 2.0, NLopt L-BFGS; newton: FIRE to\n"
                   "max |grad| < 1e-6, then Newton steps with the exact Hessian\n"
                   "(CHOLMOD) to --tol (default 1e-12 for newton; docs/hessian.md)";
    pk_precond_opts po = pk_precond_opts_default();
    cli_opt table[] = {
        {.kind = CLI_INCLUDE, .sub = mo.table},
        {.kind = CLI_INCLUDE, .sub = rf.table},
        {.kind = CLI_SECTION, .help = "Preconditioned methods (plbfgs, the default, and pfire):"},
        {"precond", CLI_CUSTOM, CLI_DEST(po.kind), .parse = parse_precond, .arg = "flat|laplace",
         .help = "the preconditioner: the flat sheet's stretching and bending\n"
                 "Hessians (flat, default) or spring graph Laplacians (laplace)"},
        {"precond-shift", CLI_DOUBLE, CLI_DEST(po.shift), CLI_OPEN, 0, 0.0, 0, .arg = "C",
         .help = "diagonal shift of its node blocks, relative to k (default 1e-3)"},
        {"precond-solver", CLI_CUSTOM, CLI_DEST(po.solver), .parse = parse_precond_solver,
         .arg = "auto|cholmod|fft",
         .help = "how P^-1 is applied: FFT on the cell when its blocks are\n"
                 "translation-invariant, else CHOLMOD (auto, default)"},
        {"plbfgs-m", CLI_INT, CLI_DEST(ro.plbfgs_storage), CLI_CLOSED, CLI_CLOSED, 1, 1000,
         .arg = "M", .help = "plbfgs stored corrections (default 5)"},
        {"plbfgs-max-step", CLI_DOUBLE, CLI_DEST(ro.plbfgs_max_step), CLI_OPEN, 0, 0.0, 0,
         .arg = "S",
         .help = "largest node displacement of a first line-search trial, a0\n"
                 "(default 1)"},
        {"pfire-dt", CLI_DOUBLE, CLI_DEST(ro.pfire_dt), CLI_CLOSED, 0, 0.0, 0, .arg = "DT",
         .help = "pfire initial time step (default 0 = auto: 0.1)"},
        {.kind = CLI_SECTION, .help = "Initial state:"},
        {"pattern", CLI_STRING, CLI_DEST(pattern), .arg = "P",
         .help = "initial signs, one '+', '-' or '0' per impurity in the\n"
                 "model's impurity order (docs/cli.md), or up|down|flat\n(default up)"},
        {"dz", CLI_DOUBLE, CLI_DEST(dz), .arg = "D",
         .help = "initial displacement of the impurity nodes (default 0.1)"},
        CLI_ON("flat", ro.flat, "2D relaxation: all z frozen at 0 (the flat reference state)"),
        {.kind = CLI_SECTION, .help = "Newton and the local-minimum test (docs/hessian.md):"},
        CLI_ON("polish", polish, "Newton as the last stage of fire or lbfgs, to 1e-12"),
        CLI_ON("check", check,
               "test the final state with the 3D Hessian: is_minimum, saddle\n"
               "index, lowest eigenvalues and the soft mode's impurity signs"),
        {.kind = CLI_SECTION, .help = "Output:"},
        CLI_ON("json", json, "one JSON object on stdout instead of the summary"),
        {"save", CLI_STRING, CLI_DEST(save), .arg = "FILE.h5",
         .help = "write the final state to HDF5 (docs/state-file.md)"},
        CLI_ON("quiet", quiet, "no progress lines on stderr"),
        {.kind = CLI_SECTION, .help = "Speed:"},
        {"threads", CLI_INT, CLI_DEST(ro.threads), CLI_CLOSED, CLI_CLOSED, 1, 64, .arg = "N",
         .help = "split each energy evaluation over N threads (1..64, default\n"
                 "1; triangular host; the results are the same bits)"},
        {0},
    };
    if ((rc = cli_parse(cmd, table, argc, argv, &relax_help, NULL)) != CLI_OK) {
        rc = cli_exit_code(rc);
        goto done;
    }
    rc = CLI_USAGE;
    int tol_given = cli_given(table, "tol") > 0;
    double polish_tol = 1e-12; /* Newton's target: the round-off floor of small cells */
    if (newton) {
        polish_tol = tol_given ? ro.grad_tol : 1e-12;
        ro.method = PK_METHOD_FIRE;
        ro.grad_tol = polish_tol > 1e-6 ? polish_tol : 1e-6; /* FIRE's hand-over */
        polish = 1;
    }
    pk_err err;
    if (pk_relax_opts_check(&ro, &err) != PK_OK || pk_precond_opts_check(&po, &err) != PK_OK) {
        cli_error(cmd, "%s", err.msg);
        goto done;
    }
    if ((rc = cli_model_start(cmd, &mo, pattern, dz, ro.flat, &m, &x, &spins)) != CLI_OK)
        goto done;
    rc = CLI_USAGE;
    size_t ni = pk_model_n_impurities(m);
    heights = malloc((ni + 1) * sizeof *heights);
    ib = malloc((ni + 1) * sizeof *ib);
    is = malloc((ni + 1) * sizeof *is);
    if (!heights || !ib || !is) {
        cli_error(cmd, "out of memory");
        rc = CLI_FAILED;
        goto done;
    }
    if (!quiet)
        cli_info(cmd, "relaxing %zu nodes, %zu impurities with %s...", pk_model_n_nodes(m), ni,
                 pk_method_name(ro.method));
    pk_relax_result res;
    if (pk_relax_precond(m, x, &ro, &po, &res, &err) != PK_OK) {
        cli_error(cmd, "%s", err.msg);
        rc = CLI_FAILED;
        goto done;
    }
    if (polish) {
        if (cli_polish_run(cmd, m, x, ro.flat, polish_tol, 0, &pol) != CLI_OK) {
            rc = CLI_FAILED;
            goto done;
        }
        pol.as_method = newton;
        /* the report is about the final state; --polish keeps the relaxer's criterion */
        res.converged =
            newton ? pol.res.converged : res.converged && pol.res.max_grad < ro.grad_tol;
        if (newton || !res.converged)
            res.stop = pol.res.stop;
        if (newton)
            ro.grad_tol = polish_tol;
        res.energy = pol.res.energy;
        res.parts = pol.res.parts;
        res.max_grad = pol.res.max_grad;
        res.max_grad_nodes = pol.res.max_grad_nodes;
        res.max_grad_cell = pol.res.max_grad_cell;
        res.evaluations += pol.res.evaluations;
        res.seconds += pol.res.seconds;
    }
    if (check) {
        pk_hessian_opts ho = pk_hessian_opts_default();
        if (cli_check_run(cmd, m, x, &ho, &ck) != CLI_OK) {
            rc = CLI_FAILED;
            goto done;
        }
    }
    ws = pk_ws_cells_create(m, &err);
    pk_observables obs;
    if (!ws || pk_observe(m, ws, x, &obs, heights, is, ib, &err) != PK_OK) {
        cli_error(cmd, "%s", err.msg);
        rc = CLI_FAILED;
        goto done;
    }
    char *pat = malloc(ni + 1);
    if (pat)
        pk_spins_format(spins, ni, pat);
    report rep = {&mo, m, &ro, &res, &obs, heights, ib, is, pat ? pat : "", &pol, &ck};
    if (json)
        print_json(&rep);
    else
        print_summary(&rep);
    free(pat);
    rc = res.converged ? CLI_OK : CLI_FAILED;
    if (!res.converged)
        cli_error(cmd, "not converged (%s; max |grad| %.3g > tol %.3g)", pk_stop_name(res.stop),
                  res.max_grad, ro.grad_tol);
    if (save) {
        pk_state_info info = pk_state_info_default();
        info.gamma = cli_model_gamma(&mo);
        info.omega0 = mo.omega0;
        info.energy = res.parts;
        info.max_grad = res.max_grad;
        snprintf(info.method, sizeof info.method, "%s%s",
                 newton ? "newton" : pk_method_name(ro.method), polish && !newton ? "+newton" : "");
        info.converged = res.converged;
        if (pk_state_save(save, m, x, &info, &err) != PK_OK) {
            cli_error(cmd, "--save: %s", err.msg);
            rc = CLI_FAILED;
        } else if (!quiet) {
            cli_info(cmd, "state written to %s", save);
        }
    }
done:
    cli_check_free(&ck);
    pk_ws_cells_destroy(ws);
    free(x);
    free(spins);
    free(heights);
    free(ib);
    free(is);
    pk_model_destroy(m);
    cli_model_opts_free(&mo);
    return rc;
}
