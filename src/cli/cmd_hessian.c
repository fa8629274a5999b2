/* pucker hessian: the local-minimum test of a state (relaxed here like `pucker relax`, or read
 * with --state from `relax --save`): Newton polish, Cholesky proof of positive definiteness,
 * saddle index, lowest eigenvalues and the impurity signs of the softest mode (docs/hessian.md).
 * Also the Newton and check stages that `pucker relax --polish/--check/--method newton` use. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "pucker/hessian.h"
#include "pucker/store.h"

/* -- stages shared with relax -- */

int cli_polish_run(const char *cmd, const pk_model *m, double *x, int flat, double tol,
                   int max_iter, cli_polish *out)
{
    memset(out, 0, sizeof *out);
    pk_err err = {0, ""};
    pk_hessian *h = pk_hessian_create(m, &err);
    if (!h) {
        cli_error(cmd, "%s", err.msg);
        return CLI_FAILED;
    }
    pk_newton_opts no = pk_newton_opts_default();
    no.flat = flat;
    no.grad_tol = tol;
    if (max_iter > 0)
        no.max_iter = max_iter;
    int rc = pk_hessian_newton(h, x, &no, &out->res, &err);
    pk_hessian_destroy(h);
    if (rc != PK_OK) {
        cli_error(cmd, "Newton: %s", err.msg);
        return CLI_FAILED;
    }
    out->ran = 1;
    out->tol = tol;
    return CLI_OK;
}

int cli_check_run(const char *cmd, const pk_model *m, const double *x, const pk_hessian_opts *o,
                  cli_check *out)
{
    memset(out, 0, sizeof *out);
    size_t ni = pk_model_n_impurities(m), n = pk_model_n_dof(m);
    out->signs = malloc(ni + 1);
    signed char *s = malloc(ni + 1);
    double *mode = malloc(n * sizeof *mode), *g = malloc(n * sizeof *g);
    pk_err err = {0, ""};
    pk_hessian *h = NULL;
    pk_evaluator *ev = NULL;
    int rc = CLI_FAILED;
    if (!out->signs || !s || !mode || !g) {
        cli_error(cmd, "out of memory");
        goto done;
    }
    ev = pk_evaluator_create(m, &err);
    h = ev ? pk_hessian_create(m, &err) : NULL;
    if (!h) {
        cli_error(cmd, "%s", err.msg);
        goto done;
    }
    pk_energy_eval(ev, x, g, NULL);
    double gn, gc;
    pk_grad_max(m, g, &gn, &gc);
    out->max_grad = gn > gc ? gn : gc;
    if (pk_hessian_check(h, x, o, &out->res, mode, s, &err) != PK_OK) {
        cli_error(cmd, "Hessian check: %s", err.msg);
        goto done;
    }
    pk_spins_format(s, ni, out->signs);
    out->ran = 1;
    out->fixed_node = o->fixed_node;
    out->nnz = pk_hessian_nnz(h);
    out->n_dof = n;
    rc = CLI_OK;
done:
    pk_hessian_destroy(h);
    pk_evaluator_destroy(ev);
    free(s);
    free(mode);
    free(g);
    return rc;
}

void cli_check_free(cli_check *c)
{
    free(c->signs);
    c->signs = NULL;
}

void cli_polish_json(cli_json *j, const char *key, const cli_polish *p)
{
    if (!p->ran)
        return;
    const pk_newton_result *r = &p->res;
    cli_json_open(j, key, '{');
    cli_json_str(j, "method", "newton");
    cli_json_num(j, "tol", p->tol);
    cli_json_bool(j, "converged", r->converged);
    cli_json_str(j, "stop", pk_stop_name(r->stop));
    cli_json_int(j, "iterations", r->iterations);
    cli_json_int(j, "shifted_steps", r->n_shifted);
    cli_json_int(j, "evaluations", r->evaluations);
    cli_json_int(j, "factorizations", r->factorizations);
    cli_json_num(j, "energy", r->energy);
    cli_json_num(j, "max_grad", r->max_grad);
    cli_json_num(j, "max_grad_nodes", r->max_grad_nodes);
    cli_json_num(j, "max_grad_cell", r->max_grad_cell);
    cli_json_num(j, "seconds", r->seconds);
    cli_json_close(j);
}

void cli_check_json(cli_json *j, const char *key, const cli_check *c)
{
    if (!c->ran)
        return;
    const pk_hessian_result *r = &c->res;
    if (key)
        cli_json_open(j, key, '{');
    cli_json_bool(j, "is_minimum", r->is_minimum);
    if (r->index >= 0)
        cli_json_int(j, "index", r->index);
    else
        cli_json_num(j, "index", NAN);
    cli_json_bool(j, "index_is_estimate", r->index_is_estimate);
    cli_json_bool(j, "index_exact", r->index_exact);
    cli_json_int(j, "n_zero_pivots", r->n_zero_pivots);
    cli_json_int(j, "n_border", r->n_border);
    cli_json_num(j, "ln_prod_positive", r->ln_prod_positive);
    cli_json_int(j, "failed_dof", r->failed_dof);
    cli_json_num(j, "lowest_eigenvalue", r->n_eigen > 0 ? r->eigen[0] : NAN);
    cli_json_open(j, "eigenvalues", '[');
    for (int i = 0; i < r->n_eigen; i++)
        cli_json_elem_num(j, r->eigen[i]);
    cli_json_close(j);
    cli_json_open(j, "eigen_residuals", '[');
    for (int i = 0; i < r->n_eigen; i++)
        cli_json_elem_num(j, r->eigen_resid[i]);
    cli_json_close(j);
    cli_json_bool(j, "eigen_converged", r->eigen_converged);
    cli_json_num(j, "eigen_shift", r->shift);
    cli_json_int(j, "lanczos_steps", r->lanczos_steps);
    cli_json_str(j, "lowest_mode_signs", r->n_eigen > 0 ? c->signs : "");
    cli_json_num(j, "max_grad_checked", c->max_grad);
    cli_json_str(j, "variables", "scaled node coordinates and cell strains (model.h)");
    cli_json_int(j, "fixed_node", (long)c->fixed_node);
    cli_json_int(j, "n_dof", (long)c->n_dof);
    cli_json_int(j, "nnz_node_block", (long)c->nnz);
    cli_json_int(j, "factorizations", r->factorizations);
    cli_json_num(j, "seconds_assemble", r->seconds_assemble);
    cli_json_num(j, "seconds_factor", r->seconds_factor);
    cli_json_num(j, "seconds_eigen", r->seconds_eigen);
    if (key)
        cli_json_close(j);
}

void cli_polish_print(const cli_polish *p)
{
    if (!p->ran)
        return;
    const pk_newton_result *r = &p->res;
    printf("newton: %s after %d steps (%d shifted), %ld factorisations, %.3f s; max |grad| %.3g "
           "(nodes %.3g, cell %.3g)\n",
           pk_stop_name(r->stop), r->iterations, r->n_shifted, r->factorizations, r->seconds,
           r->max_grad, r->max_grad_nodes, r->max_grad_cell);
}

void cli_check_print(const cli_check *c)
{
    if (!c->ran)
        return;
    const pk_hessian_result *r = &c->res;
    if (r->is_minimum)
        printf("hessian: local minimum (Cholesky of the Hessian with node %zu fixed succeeded)\n",
               c->fixed_node);
    else if (r->index >= 0)
        printf("hessian: not a minimum: %ld negative eigenvalue%s%s%s\n", r->index,
               r->index == 1 ? "" : "s", r->index_is_estimate ? " (LDL^T estimate)" : " (proved)",
               r->n_zero_pivots ? ", singular" : "");
    else
        printf("hessian: not a minimum (Cholesky failed at x[%ld])\n", r->failed_dof);
    if (r->n_eigen > 0) {
        printf("lowest eigenvalues:");
        for (int i = 0; i < r->n_eigen; i++)
            printf(" %.10g", r->eigen[i]);
        printf("%s\nlowest mode at the impurities: %s\n",
               r->eigen_converged ? "" : " (not all converged)", c->signs);
    }
    if (c->max_grad > 1e-6)
        printf("warning: max |grad| %.3g: the state is not a stationary point\n", c->max_grad);
}

/* -- pucker hessian -- */

static const cli_spec hessian_help = {
    .before =
        "usage: pucker hessian [model flags] [relaxation flags] [options]\n"
        "       pucker hessian --state FILE.h5 [options]\n\n"
        "Relax a state as `pucker relax` does (or read one saved by `relax --save`), polish it\n"
        "with Newton steps, and test whether it is a local minimum: the Hessian in the\n"
        "variables of the gradient (scaled node coordinates and the three cell strains), with\n"
        "one node fixed to remove the rigid translations, is factorised by Cholesky (CHOLMOD);\n"
        "success proves positive definiteness. A failure is classified by its number of\n"
        "negative eigenvalues, proved by a Cholesky with a few dofs moved to a dense Schur\n"
        "block (an LDL^T estimate, said so, when 16 dofs do not suffice), and\n"
        "ln_prod_positive, ln of the product of the positive eigenvalues, is reported. The\n"
        "lowest eigenvalues come from shift-invert Lanczos, with the impurity signs of the\n"
        "softest mode. Method: docs/hessian.md.\n\n",
    .after = "\nExit status: 0 when the test ran (a saddle is a result), 1 when the relaxation or\n"
             "polish did not converge or the test failed, 2 for bad usage or input (a missing,\n"
             "unreadable or invalid --state file).\n"};

int cmd_hessian(int argc, char **argv)
{
    const char *cmd = "hessian";
    cli_model_opts mo;
    cli_model_opts_init(&mo);
    pk_relax_opts ro = pk_relax_opts_default();
    cli_relax_flags rf;
    cli_relax_flags_init(&rf, &ro);
    pk_hessian_opts ho = pk_hessian_opts_default();
    const char *pattern = "up", *state = NULL;
    double dz = 0.1, polish_tol = 1e-12;
    int json = 0, quiet = 0, polish = 1, rc = CLI_USAGE;
    pk_model *m = NULL;
    double *x = NULL;
    signed char *spins = NULL;
    cli_check ck;
    memset(&ck, 0, sizeof ck);
    cli_polish pol;
    memset(&pol, 0, sizeof pol);
    /* the initial state's flags: they describe a relaxation, as the relaxation flags do */
    cli_opt start[] = {
        {.kind = CLI_SECTION, .help = "Initial state (without --state):"},
        {"pattern", CLI_STRING, CLI_DEST(pattern), .arg = "P",
         .help = "initial signs or a named state (default up)"},
        {"dz", CLI_DOUBLE, CLI_DEST(dz), .arg = "D",
         .help = "initial displacement of the impurity nodes (default 0.1)"},
        CLI_ON("flat", ro.flat, "relax in 2D (z = 0); the check is still the 3D Hessian"),
        {0},
    };
    cli_opt table[] = {
        {.kind = CLI_INCLUDE, .sub = mo.table},
        {.kind = CLI_INCLUDE, .sub = rf.table},
        {.kind = CLI_INCLUDE, .sub = start},
        {.kind = CLI_SECTION, .help = "State file:"},
        {"state", CLI_STRING, CLI_DEST(state), .arg = "FILE.h5",
         .help = "test this state (model flags are then not allowed)"},
        {.kind = CLI_SECTION, .help = "Check:"},
        {"no-polish", CLI_FLAG, CLI_DEST(polish), .set = 0,
         .help = "skip the Newton polish before the check"},
        {"polish-tol", CLI_DOUBLE, CLI_DEST(polish_tol), CLI_OPEN, 0, 0.0, 0, .arg = "T",
         .help = "Newton stops at max |grad| <= T (default 1e-12)"},
        {"n-eigen", CLI_INT, CLI_DEST(ho.n_eigen), CLI_CLOSED, CLI_CLOSED, 0, PK_HESSIAN_MAX_EIGEN,
         .arg = "K", .help = "lowest eigenvalues to estimate (default 3)"},
        {"lanczos-steps", CLI_INT, CLI_DEST(ho.lanczos_steps), CLI_CLOSED, CLI_CLOSED, 1, 10000,
         .arg = "N", .help = "largest Krylov space (default 60)"},
        {"fixed-node", CLI_INT, CLI_DEST(ho.fixed_node), CLI_CLOSED, CLI_CLOSED, 0, 2000000000.0,
         .arg = "I", .help = "node fixed to remove the translations (default 0)"},
        {.kind = CLI_SECTION, .help = "Output:"},
        CLI_ON("json", json, "one JSON object on stdout"),
        CLI_ON("quiet", quiet, "no progress lines on stderr"),
        {0},
    };
    if ((rc = cli_parse(cmd, table, argc, argv, &hessian_help, NULL)) != CLI_OK) {
        rc = cli_exit_code(rc);
        goto done;
    }
    rc = CLI_USAGE;
    int model_flags = cli_given(mo.table, NULL) > 0;
    int relax_flags = cli_given(rf.table, NULL) + cli_given(start, NULL) > 0;
    if (state && (model_flags || relax_flags)) {
        cli_error(cmd, "--state reads the model and the state from the file; model, relaxation "
                       "and initial-state flags cannot be combined with it");
        goto done;
    }
    if (ho.n_eigen > ho.lanczos_steps) {
        cli_error(cmd, "--lanczos-steps (%d) must be >= --n-eigen (%d)", ho.lanczos_steps,
                  ho.n_eigen);
        goto done;
    }
    pk_err err = {0, ""};
    if (pk_relax_opts_check(&ro, &err) != PK_OK) {
        cli_error(cmd, "%s", err.msg);
        goto done;
    }
    pk_relax_result res;
    memset(&res, 0, sizeof res);
    int converged = 1;
    pk_omega0_conv conv = mo.omega0;
    if (state) {
        pk_state_info info;
        if ((rc = cli_load_state(cmd, "--state", state, &m, &x, &info)) != CLI_OK)
            goto done;
        rc = CLI_USAGE;
        conv = info.omega0;
        /* the energy reported without --polish is the state's own */
        pk_evaluator *ev = pk_evaluator_create(m, &err);
        if (!ev) {
            cli_error(cmd, "%s", err.msg);
            rc = CLI_FAILED;
            goto done;
        }
        res.energy = pk_energy_eval(ev, x, NULL, NULL);
        pk_evaluator_destroy(ev);
    } else {
        if ((rc = cli_model_start(cmd, &mo, pattern, dz, ro.flat, &m, &x, &spins)) != CLI_OK)
            goto done;
        rc = CLI_USAGE;
        if (!quiet)
            cli_info(cmd, "relaxing %zu nodes with %s...", pk_model_n_nodes(m),
                     pk_method_name(ro.method));
        if (pk_relax(m, x, &ro, &res, &err) != PK_OK) {
            cli_error(cmd, "%s", err.msg);
            rc = CLI_FAILED;
            goto done;
        }
        converged = res.converged;
    }
    if (ho.fixed_node >= pk_model_n_nodes(m)) {
        cli_error(cmd, "--fixed-node %zu: the model has %zu nodes", ho.fixed_node,
                  pk_model_n_nodes(m));
        goto done;
    }
    if (polish) {
        if (!quiet)
            cli_info(cmd, "Newton polish to max |grad| <= %g...", polish_tol);
        if (cli_polish_run(cmd, m, x, ro.flat, polish_tol, 0, &pol) != CLI_OK) {
            rc = CLI_FAILED;
            goto done;
        }
        /* a stall at the gradient's round-off floor is reported, not failed */
        converged = pol.res.converged || pol.res.stop == PK_STOP_STALLED;
    }
    if (!quiet)
        cli_info(cmd, "factorising the Hessian (%zu variables)...", pk_model_n_dof(m));
    if (cli_check_run(cmd, m, x, &ho, &ck) != CLI_OK) {
        rc = CLI_FAILED;
        goto done;
    }
    pk_params p = pk_model_params(m);
    pk_lattice_kind kind = pk_mesh_lattice(pk_model_mesh(m));
    pk_cell cell = pk_mesh_cell(pk_model_mesh(m));
    if (json) {
        cli_json j;
        cli_json_begin(&j, stdout);
        cli_json_str(&j, "source", state ? "state" : "relax");
        if (state)
            cli_json_str(&j, "state_file", state);
        cli_json_str(&j, "lattice", pk_lattice_name(kind));
        cli_json_ints(&j, "cell", (long[]){cell.a11, cell.a12, cell.a21, cell.a22}, 4);
        cli_json_int(&j, "n_nodes", (long)pk_model_n_nodes(m));
        cli_json_int(&j, "n_impurities", (long)pk_model_n_impurities(m));
        cli_json_num(&j, "eps", p.eps);
        cli_json_num(&j, "k", p.k);
        cli_json_num(&j, "kappa_tilde", p.kappa_tilde);
        cli_json_num(&j, "gamma", pk_gamma_of(kind, p.eps, p.k, p.kappa_tilde, conv));
        cli_json_str(&j, "omega0_convention", pk_omega0_name(conv));
        if (!state) {
            cli_json_open(&j, "relax", '{');
            cli_json_str(&j, "method", pk_method_name(ro.method));
            cli_json_bool(&j, "flat", ro.flat);
            cli_json_bool(&j, "converged", res.converged);
            cli_json_num(&j, "max_grad", res.max_grad);
            cli_json_int(&j, "evaluations", res.evaluations);
            cli_json_num(&j, "seconds", res.seconds);
            cli_json_close(&j);
        }
        cli_polish_json(&j, "polish", &pol);
        cli_json_num(&j, "energy", pol.ran ? pol.res.energy : res.energy);
        cli_check_json(&j, NULL, &ck);
        cli_json_end(&j);
    } else {
        printf("lattice %s, cell (%ld,%ld;%ld,%ld): %zu nodes, %zu impurities, %zu variables\n",
               pk_lattice_name(kind), cell.a11, cell.a12, cell.a21, cell.a22, pk_model_n_nodes(m),
               pk_model_n_impurities(m), pk_model_n_dof(m));
        printf("eps %g, k %g, kappa_tilde %.10g\n", p.eps, p.k, p.kappa_tilde);
        if (!state)
            printf("relax %s%s: %s after %ld evaluations, %.3f s; max |grad| %.3g\n",
                   pk_method_name(ro.method), ro.flat ? " (flat)" : "", pk_stop_name(res.stop),
                   res.evaluations, res.seconds, res.max_grad);
        cli_polish_print(&pol);
        cli_check_print(&ck);
        printf("Hessian: %zu stored entries in the node block; assembly %.3f s, factorisation "
               "%.3f s, eigenvalues %.3f s\n",
               ck.nnz, ck.res.seconds_assemble, ck.res.seconds_factor, ck.res.seconds_eigen);
    }
    rc = converged ? CLI_OK : CLI_FAILED;
    if (!converged)
        cli_error(cmd, "the state did not converge to a stationary point (see max |grad|)");
done:
    cli_check_free(&ck);
    free(x);
    free(spins);
    pk_model_destroy(m);
    cli_model_opts_free(&mo);
    return rc;
}
