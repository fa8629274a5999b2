/* pucker path: the minimum-energy path between two minima by climbing-image NEB (landscape.h),
 * its climbing image refined by Newton and proved to be an index-1 saddle; barriers both ways,
 * the HTST log-products, --json (jansson) and --save-path (every image as a state file).
 * Also the endpoint loading and JSON pieces that `pucker saddle` shares (cli.h). */
#include <jansson.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "pucker/landscape.h"
#include "pucker/store.h"

/* -- shared with cmd_saddle.c -- */

int cli_is_state_file(const char *s)
{
    size_t n = strlen(s);
    return n > 3 && strcmp(s + n - 3, ".h5") == 0;
}

void cli_landscape_out_init(cli_landscape_out *o, cli_progress *pg, int *threads,
                            const char *json_help, const char *save_help)
{
    o->json = 0;
    o->save = NULL;
    o->table[0] = (cli_opt){.kind = CLI_SECTION, .help = "Output:"};
    o->table[1] = (cli_opt)CLI_ON("json", o->json, json_help);
    o->table[2] =
        (cli_opt){"save-path", CLI_STRING, CLI_DEST(o->save), .arg = "FILE.h5", .help = save_help};
    o->table[3] = (cli_opt){.kind = CLI_INCLUDE, .sub = pg->table};
    o->table[4] = (cli_opt){.name = "threads",
                            .kind = CLI_INT,
                            .dest = threads,
                            .dsize = sizeof *threads,
                            .lo = CLI_CLOSED,
                            .hi = CLI_CLOSED,
                            .min = 1,
                            .max = 64,
                            .arg = "N",
                            .help = "threads per energy evaluation (1..64; same bits)"};
    o->table[5] = (cli_opt){0};
}

int cli_landscape_parse(const char *cmd, cli_opt *table, int argc, char **argv,
                        const cli_spec *spec, cli_progress *pg, const cli_landscape_out *o)
{
    int rc = cli_parse(cmd, table, argc, argv, spec, NULL);
    if (rc != CLI_OK)
        return rc;
    if ((rc = cli_progress_start(pg)) != CLI_OK)
        return rc;
    if (o->save && !cli_is_state_file(o->save)) {
        cli_error(cmd, "--save-path: '%s' must end in .h5", o->save);
        return CLI_USAGE;
    }
    return CLI_OK;
}

/* Same model: lattice, cell, impurity nodes and parameters (bit for bit). */
static int same_model(const pk_model *a, const pk_model *b)
{
    const pk_mesh *ma = pk_model_mesh(a), *mb = pk_model_mesh(b);
    pk_cell ca = pk_mesh_cell(ma), cb = pk_mesh_cell(mb);
    pk_params pa = pk_model_params(a), pb = pk_model_params(b);
    if (pk_mesh_lattice(ma) != pk_mesh_lattice(mb) || ca.a11 != cb.a11 || ca.a12 != cb.a12 ||
        ca.a21 != cb.a21 || ca.a22 != cb.a22)
        return 0;
    if (pa.eps != pb.eps || pa.k != pb.k || pa.kappa_tilde != pb.kappa_tilde)
        return 0;
    size_t ni = pk_model_n_impurities(a);
    if (ni != pk_model_n_impurities(b))
        return 0;
    for (size_t q = 0; q < ni; q++)
        if (pk_model_impurity_node(a, q) != pk_model_impurity_node(b, q))
            return 0;
    return 1;
}

int cli_landscape_endpoint(const char *cmd, const char *flag, const char *spec, pk_model **model,
                           const cli_model_opts *mo, double dz, int threads, double **x_out)
{
    pk_err err = {0, ""};
    *x_out = NULL;
    if (cli_is_state_file(spec)) {
        pk_model *m = NULL;
        double *x = NULL;
        pk_state_info info;
        if (pk_state_load(spec, &m, &x, &info, &err) != PK_OK) {
            cli_error(cmd, "%s %s: %s", flag, spec, err.msg);
            return CLI_USAGE;
        }
        if (*model && !same_model(*model, m)) {
            cli_error(cmd,
                      "%s %s: a different model (lattice, cell, impurities or parameters) "
                      "than the other endpoint",
                      flag, spec);
            pk_model_destroy(m);
            free(x);
            return CLI_USAGE;
        }
        if (*model) {
            pk_model_destroy(m);
        } else {
            *model = m;
        }
        *x_out = x;
        return CLI_OK;
    }
    if (!*model) {
        *model = cli_model_build(cmd, mo);
        if (!*model)
            return CLI_USAGE;
    }
    const pk_model *m = *model;
    size_t n = pk_model_n_dof(m), ni = pk_model_n_impurities(m);
    double *x = malloc(n * sizeof *x);
    signed char *spins = malloc(ni + 1);
    if (!x || !spins) {
        free(x);
        free(spins);
        cli_error(cmd, "out of memory");
        return CLI_FAILED;
    }
    if (pk_spins_parse(m, spec, spins, &err) != PK_OK) {
        cli_error(cmd, "%s: %s", flag, err.msg);
        free(x);
        free(spins);
        return CLI_USAGE;
    }
    pk_model_reference_state(m, x);
    pk_spins_apply(m, spins, dz, x);
    free(spins);
    /* FIRE to 1e-9, then Newton to the round-off floor: the endpoint the band needs */
    pk_relax_opts ro = pk_relax_opts_default();
    ro.threads = threads;
    pk_relax_result rr;
    if (pk_relax(m, x, &ro, &rr, &err) != PK_OK) {
        cli_error(cmd, "%s: relaxing '%s': %s", flag, spec, err.msg);
        free(x);
        return CLI_FAILED;
    }
    pk_hessian *h = pk_hessian_create(m, &err);
    pk_newton_opts no = pk_newton_opts_default();
    pk_newton_result nr;
    if (!h || pk_hessian_newton(h, x, &no, &nr, &err) != PK_OK) {
        cli_error(cmd, "%s: Newton polish of '%s': %s", flag, spec, err.msg);
        pk_hessian_destroy(h);
        free(x);
        return CLI_FAILED;
    }
    pk_hessian_destroy(h);
    *x_out = x;
    return CLI_OK;
}

int cli_landscape_signs(const char *cmd, const pk_model *m, const double *x, char *out)
{
    pk_err err = {0, ""};
    size_t ni = pk_model_n_impurities(m);
    pk_ws_cells *ws = pk_ws_cells_create(m, &err);
    double *h = malloc((ni + 1) * sizeof *h);
    signed char *s = malloc(ni + 1);
    int rc = CLI_FAILED;
    pk_observables obs;
    pk_classify_opts co = pk_classify_opts_default();
    pk_classify_result cr;
    if (!ws || !h || !s || pk_observe(m, ws, x, &obs, h, NULL, NULL, &err) != PK_OK ||
        pk_spins_classify(m, h, NULL, &co, s, NULL, NULL, 0, &cr, &err) != PK_OK)
        cli_error(cmd, "classifying a state: %s", err.msg[0] ? err.msg : "out of memory");
    else {
        pk_spins_format(s, ni, out);
        rc = CLI_OK;
    }
    pk_ws_cells_destroy(ws);
    free(h);
    free(s);
    return rc;
}

struct json_t *cli_json_number(double v)
{
    return isfinite(v) ? json_real(v) : json_null();
}

struct json_t *cli_landscape_point_json(const pk_point_info *p)
{
    json_t *o = json_object();
    json_object_set_new(o, "energy", cli_json_number(p->energy));
    json_object_set_new(o, "e_stretch", cli_json_number(p->parts.stretch));
    json_object_set_new(o, "e_bend", cli_json_number(p->parts.bend));
    json_object_set_new(o, "max_grad", cli_json_number(p->max_grad));
    json_object_set_new(o, "index", p->index >= 0 ? json_integer(p->index) : json_null());
    json_object_set_new(o, "index_exact", json_boolean(p->index_exact));
    json_object_set_new(o, "n_zero", json_integer(p->n_zero));
    json_object_set_new(o, "lowest_eigenvalue", cli_json_number(p->lowest_eigenvalue));
    json_object_set_new(o, "ln_prod_positive", cli_json_number(p->ln_prod_positive));
    return o;
}

void cli_landscape_model_json(struct json_t *o, const cli_model_opts *mo, const pk_model *m,
                              int from_file)
{
    pk_cell c = pk_mesh_cell(pk_model_mesh(m));
    pk_params p = pk_model_params(m);
    json_object_set_new(o, "lattice",
                        json_string(pk_lattice_name(pk_mesh_lattice(pk_model_mesh(m)))));
    json_t *cell = json_array();
    json_array_append_new(cell, json_integer(c.a11));
    json_array_append_new(cell, json_integer(c.a12));
    json_array_append_new(cell, json_integer(c.a21));
    json_array_append_new(cell, json_integer(c.a22));
    json_object_set_new(o, "cell", cell);
    json_object_set_new(o, "n_nodes", json_integer((json_int_t)pk_model_n_nodes(m)));
    json_object_set_new(o, "n_impurities", json_integer((json_int_t)pk_model_n_impurities(m)));
    json_object_set_new(o, "eps", cli_json_number(p.eps));
    json_object_set_new(o, "k", cli_json_number(p.k));
    json_object_set_new(o, "kappa_tilde", cli_json_number(p.kappa_tilde));
    json_object_set_new(o, "gamma",
                        cli_json_number(from_file
                                            ? pk_gamma_of(pk_mesh_lattice(pk_model_mesh(m)), p.eps,
                                                          p.k, p.kappa_tilde, PK_OMEGA0_LINEAR)
                                            : cli_model_gamma(mo)));
}

int cli_json_print(struct json_t *o)
{
    int rc = json_dumpf(o, stdout, JSON_REAL_PRECISION(17) | JSON_PRESERVE_ORDER | JSON_COMPACT);
    fputc('\n', stdout);
    json_decref(o);
    return rc == 0 ? CLI_OK : CLI_FAILED;
}

/* -- pucker path -- */

static const cli_spec path_help = {
    .before = "usage: pucker path [model flags] --from P --to Q [options]\n\n"
              "The minimum-energy path between two minima by climbing-image NEB (improved\n"
              "tangent) on the node coordinates and the cell strains; the climbing image is\n"
              "refined by Newton steps with the exact Hessian and proved to have exactly one\n"
              "negative eigenvalue (docs/landscape.md).\n\n",
    .after = "\nExit status: 0 a proved index-1 saddle, 1 the search failed or found another\n"
             "index (reported), 2 bad usage or input (no file written).\n"};

/* FILE.h5 -> FILE.<tag>.h5 */
static char *path_name(const char *base, const char *tag)
{
    size_t n = strlen(base);
    size_t stem = cli_is_state_file(base) ? n - 3 : n;
    char *s = malloc(stem + strlen(tag) + 6);
    if (s)
        sprintf(s, "%.*s.%s.h5", (int)stem, base, tag);
    return s;
}

static int save_path(const char *cmd, const char *base, const pk_model *m, const pk_neb *b,
                     cli_progress *pg)
{
    pk_err err = {0, ""};
    int ni = pk_neb_n_images(b);
    for (int i = 0; i <= ni; i++) {
        char tag[16];
        const double *x = i < ni ? pk_neb_image(b, i) : pk_neb_saddle(b);
        if (i < ni)
            snprintf(tag, sizeof tag, "%02d", i);
        else
            snprintf(tag, sizeof tag, "saddle");
        char *name = path_name(base, tag);
        if (!name) {
            cli_error(cmd, "out of memory");
            return CLI_FAILED;
        }
        pk_state_info info = pk_state_info_default();
        snprintf(info.method, sizeof info.method, "%s", i < ni ? "neb" : "neb+newton");
        pk_evaluator *ev = pk_evaluator_create(m, &err);
        double *g = malloc(pk_model_n_dof(m) * sizeof *g);
        if (ev && g) {
            pk_energy_eval(ev, x, g, &info.energy);
            double gn, gc;
            pk_grad_max(m, g, &gn, &gc);
            info.max_grad = fmax(gn, gc);
        }
        pk_evaluator_destroy(ev);
        free(g);
        int rc = pk_state_save(name, m, x, &info, &err);
        if (rc != PK_OK) {
            cli_error(cmd, "--save-path %s: %s", name, err.msg);
            free(name);
            return CLI_FAILED;
        }
        free(name);
    }
    cli_progress_info(pg, "%d images and the saddle written to %s.NN.h5 / .saddle.h5", ni, base);
    return CLI_OK;
}

static int parse_band_method(const char *cmd, const cli_opt *o, const char *arg)
{
    pk_err err;
    if (pk_neb_method_parse(arg, (pk_neb_method *)o->dest, &err) != PK_OK) {
        cli_error(cmd, "--band-method: %s", err.msg);
        return CLI_USAGE;
    }
    return CLI_OK;
}

static int path_main(int argc, char **argv, cli_progress *pg)
{
    const char *cmd = "path";
    cli_model_opts mo;
    cli_model_opts_init(&mo);
    pk_neb_opts no = pk_neb_opts_default();
    const char *from = NULL, *to = NULL;
    double dz = 0.1;
    int rc = CLI_USAGE;
    cli_landscape_out out;
    cli_landscape_out_init(&out, pg, &no.threads, "one JSON object on stdout",
                           "every image as a state file FILE.NN.h5 (NN = 00 ..) and\n"
                           "the refined saddle as FILE.saddle.h5");
    pk_model *m = NULL;
    pk_neb *b = NULL;
    double *xa = NULL, *xb = NULL;
    char *pa = NULL, *pb = NULL;
    cli_opt table[] = {
        {.kind = CLI_INCLUDE, .sub = mo.table},
        {.kind = CLI_SECTION, .help = "Endpoints:"},
        {"from", CLI_STRING, CLI_DEST(from), .arg = "P",
         .help = "first minimum: a pattern ('+-0' per impurity), a named state,\n"
                 "up|down|flat (relaxed here: FIRE, then Newton), or a state\n"
                 "file FILE.h5 from relax --save (the model then comes from it)"},
        {"to", CLI_STRING, CLI_DEST(to), .arg = "Q", .help = "second minimum, as --from"},
        {"dz", CLI_DOUBLE, CLI_DEST(dz), .arg = "D",
         .help = "initial height of the impurities of a pattern (default 0.1)"},
        {.kind = CLI_SECTION, .help = "Band:"},
        {"images", CLI_INT, CLI_DEST(no.n_images), CLI_CLOSED, CLI_CLOSED, 3, 1000, .arg = "N",
         .note = "the two endpoints and at least one movable image",
         .help = "images including the endpoints, 3..1000 (default 9)"},
        {"spring", CLI_DOUBLE, CLI_DEST(no.spring), CLI_CLOSED, CLI_UNBOUNDED, 0, 0, .arg = "K",
         .help = "spring constant between images, >= 0 (default 0.05)"},
        {"climb-tol", CLI_DOUBLE, CLI_DEST(no.climb_tol), .arg = "T",
         .help = "climbing image on below this NEB force (default 0.02)"},
        {"band-tol", CLI_DOUBLE, CLI_DEST(no.tol), .arg = "T",
         .help = "band converged below this NEB force (default 1e-3)"},
        {"tol", CLI_DOUBLE, CLI_DEST(no.newton.grad_tol), CLI_OPEN, CLI_UNBOUNDED, 0, 0, .arg = "T",
         .help = "Newton target for the saddle: max |grad| (default 1e-10)"},
        {"max-evals", CLI_INT, CLI_DEST(no.max_evals), CLI_CLOSED, CLI_CLOSED, 1, 2000000000.0,
         .arg = "N", .help = "evaluation budget of the band (default 200000)"},
        {"band-method", CLI_CUSTOM, CLI_DEST(no.method), .parse = parse_band_method,
         .arg = "fire|pfire",
         .help = "the band's optimiser: FIRE 2.0 (default), or FIRE on the force\n"
                 "preconditioned by the flat sheet's Hessian (docs/landscape.md)"},
        {"band-pfire-dt", CLI_DOUBLE, CLI_DEST(no.pfire_dt), CLI_CLOSED, CLI_UNBOUNDED, 0, 0,
         .arg = "DT", .help = "pfire band: initial time step (default 0 = auto: 0.1)"},
        {.kind = CLI_INCLUDE, .sub = out.table},
        {0},
    };
    if ((rc = cli_landscape_parse(cmd, table, argc, argv, &path_help, pg, &out)) != CLI_OK) {
        rc = cli_exit_code(rc);
        goto done;
    }
    rc = CLI_USAGE;
    int model_flags = cli_given(mo.table, NULL) > 0;
    if (!from || !to) {
        cli_error(cmd, "both --from and --to are needed (see pucker path --help)");
        goto done;
    }
    if (model_flags && (cli_is_state_file(from) || cli_is_state_file(to))) {
        cli_error(cmd, "a state file endpoint carries its model; model flags cannot be combined "
                       "with it");
        goto done;
    }
    pk_err err = {0, ""};
    if (pk_neb_opts_check(&no, &err) != PK_OK) {
        cli_error(cmd, "%s", err.msg);
        goto done;
    }
    /* a file endpoint first, so that a pattern on the other side uses its model */
    int swap = !cli_is_state_file(from) && cli_is_state_file(to);
    const char *s1 = swap ? to : from, *s2 = swap ? from : to;
    double **x1 = swap ? &xb : &xa, **x2 = swap ? &xa : &xb;
    /* the run's two steps: the endpoints, then the band */
    cli_progress_count(pg, 0, 2);
    cli_progress_step(pg, "endpoints", "started", "preparing the endpoints...");
    int r = cli_landscape_endpoint(cmd, swap ? "--to" : "--from", s1, &m, &mo, dz, no.threads, x1);
    if (r == CLI_OK)
        r = cli_landscape_endpoint(cmd, swap ? "--from" : "--to", s2, &m, &mo, dz, no.threads, x2);
    if (r != CLI_OK) {
        rc = r;
        goto done;
    }
    size_t ni = pk_model_n_impurities(m);
    pa = malloc(ni + 1);
    pb = malloc(ni + 1);
    if (!pa || !pb) {
        cli_error(cmd, "out of memory");
        rc = CLI_FAILED;
        goto done;
    }
    if (cli_landscape_signs(cmd, m, xa, pa) != CLI_OK ||
        cli_landscape_signs(cmd, m, xb, pb) != CLI_OK) {
        rc = CLI_FAILED;
        goto done;
    }
    b = pk_neb_create(m, &no, &err);
    if (!b) {
        cli_error(cmd, "%s", err.msg);
        rc = err.code == PK_EINVAL ? CLI_USAGE : CLI_FAILED;
        goto done;
    }
    cli_progress_count(pg, 1, 2);
    cli_progress_step(pg, "band", "started", "band of %d images, %zu nodes...", no.n_images,
                      pk_model_n_nodes(m));
    pk_neb_result res;
    int lr = pk_neb_run(b, xa, xb, &res, &err);
    if (lr != PK_OK) {
        cli_error(cmd, "%s", err.msg);
        rc = lr == PK_EINVAL ? CLI_USAGE : CLI_FAILED;
        goto done;
    }
    rc = res.status == PK_LANDSCAPE_SADDLE ? CLI_OK : CLI_FAILED;
    int from_file = cli_is_state_file(from) || cli_is_state_file(to);
    if (out.json) {
        json_t *o = json_object();
        json_object_set_new(o, "command", json_string("path"));
        json_object_set_new(o, "status", json_string(pk_landscape_status_name(res.status)));
        cli_landscape_model_json(o, &mo, m, from_file);
        json_object_set_new(o, "from", json_string(from));
        json_object_set_new(o, "to", json_string(to));
        json_object_set_new(o, "pattern_from", json_string(pa));
        json_object_set_new(o, "pattern_to", json_string(pb));
        json_object_set_new(o, "energy_saddle", cli_json_number(res.saddle.energy));
        json_object_set_new(o, "energy_from", cli_json_number(res.energy_from));
        json_object_set_new(o, "energy_to", cli_json_number(res.energy_to));
        json_object_set_new(o, "barrier_forward", cli_json_number(res.barrier_forward));
        json_object_set_new(o, "barrier_backward", cli_json_number(res.barrier_backward));
        json_object_set_new(o, "index",
                            res.saddle.index >= 0 ? json_integer(res.saddle.index) : json_null());
        json_object_set_new(o, "index_exact", json_boolean(res.saddle.index_exact));
        json_object_set_new(o, "lowest_eigenvalue", cli_json_number(res.saddle.lowest_eigenvalue));
        json_object_set_new(o, "max_grad", cli_json_number(res.saddle.max_grad));
        json_object_set_new(o, "ln_prod_positive_saddle",
                            cli_json_number(res.saddle.ln_prod_positive));
        json_object_set_new(o, "ln_prod_positive_from", cli_json_number(res.from.ln_prod_positive));
        json_object_set_new(o, "ln_prod_positive_to", cli_json_number(res.to.ln_prod_positive));
        json_object_set_new(o, "saddle", cli_landscape_point_json(&res.saddle));
        json_object_set_new(o, "minimum_from", cli_landscape_point_json(&res.from));
        json_object_set_new(o, "minimum_to", cli_landscape_point_json(&res.to));
        json_object_set_new(o, "n_images", json_integer(no.n_images));
        json_object_set_new(o, "spring", cli_json_number(no.spring));
        json_object_set_new(o, "i_climb", json_integer(res.i_climb));
        json_object_set_new(o, "band_converged", json_boolean(res.band_converged));
        json_object_set_new(o, "band_max_force", cli_json_number(res.band_max_force));
        json_object_set_new(o, "band_iterations", json_integer(res.band_iterations));
        json_object_set_new(o, "band_method", json_string(pk_neb_method_name(no.method)));
        json_object_set_new(o, "newton_iterations", json_integer(res.newton_iterations));
        json_object_set_new(o, "escaped_index", json_integer(res.escaped_index));
        json_object_set_new(o, "escaped_energy", cli_json_number(res.escaped_energy));
        json_t *prof = json_array();
        for (int i = 0; i < pk_neb_n_images(b); i++) {
            json_t *im = json_object();
            json_object_set_new(im, "arc", cli_json_number(pk_neb_image_arc(b, i)));
            json_object_set_new(im, "energy", cli_json_number(pk_neb_image_energy(b, i)));
            json_array_append_new(prof, im);
        }
        json_object_set_new(o, "images", prof);
        json_object_set_new(o, "evaluations", json_integer(res.evaluations));
        json_object_set_new(o, "factorizations", json_integer(res.factorizations));
        json_object_set_new(o, "seconds", cli_json_number(res.seconds));
        if (cli_json_print(o) != CLI_OK)
            rc = CLI_FAILED;
    } else {
        printf("path %s -> %s (%s -> %s): %d images, band %s after %ld steps (max force %.3g)\n",
               from, to, pa, pb, no.n_images, res.band_converged ? "converged" : "not converged",
               res.band_iterations, res.band_max_force);
        printf("profile (arc, energy):");
        for (int i = 0; i < pk_neb_n_images(b); i++)
            printf(" (%.4g, %.10g)", pk_neb_image_arc(b, i), pk_neb_image_energy(b, i));
        printf("\nsaddle: %s; energy %.15g, max |grad| %.3g after %d Newton steps\n",
               pk_landscape_status_name(res.status), res.saddle.energy, res.saddle.max_grad,
               res.newton_iterations);
        if (res.escaped_index)
            printf("the band left a stationary point of index %ld (E %.15g) along its softest "
                   "negative mode\n",
                   res.escaped_index, res.escaped_energy);
        printf("index %ld (%s), lowest eigenvalue %.10g\n", res.saddle.index,
               res.saddle.index_exact ? "exact inertia count" : "not proved",
               res.saddle.lowest_eigenvalue);
        printf("barrier forward %.15g (from %.15g), backward %.15g (to %.15g)\n",
               res.barrier_forward, res.energy_from, res.barrier_backward, res.energy_to);
        printf("evaluations %ld, factorisations %ld, %.3f s\n", res.evaluations, res.factorizations,
               res.seconds);
    }
    if (rc != CLI_OK)
        cli_error(cmd, "no proved index-1 saddle: %s (index %ld%s, max |grad| %.3g)",
                  pk_landscape_status_name(res.status), res.saddle.index,
                  res.saddle.index_exact ? ", exact" : "", res.saddle.max_grad);
    cli_progress_count(pg, 2, 2);
    if (out.save && save_path(cmd, out.save, m, b, pg) != CLI_OK)
        rc = CLI_FAILED;
done:
    pk_neb_destroy(b);
    free(xa);
    free(xb);
    free(pa);
    free(pb);
    pk_model_destroy(m);
    cli_model_opts_free(&mo);
    return rc;
}

int cmd_path(int argc, char **argv)
{
    cli_progress pg;
    cli_progress_init(&pg, "path");
    return cli_progress_end(&pg, path_main(argc, argv, &pg));
}
