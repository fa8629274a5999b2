/* pucker anneal: a hexagonal patch with free edges (freesheet.h) carrying an (n, m) impurity
 * array, annealed by Langevin dynamics with a falling temperature and quenched with FIRE, next
 * to the relaxed flat sheet; reports the cap-like state of the paper's Fig. cappbc(a) (energies,
 * heights, curvature) as a summary or JSON, and writes the nodes and faces as CSV for plotting. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "pucker/freesheet.h"

static const cli_spec anneal_help = {
    .before = "usage: pucker anneal [options]\n\n"
              "A hexagonal patch of the triangular host with free edges (no periodic images; an\n"
              "edge on the boundary has no bending term), annealed by Langevin dynamics with a\n"
              "falling temperature, then quenched with FIRE 2.0; compared with its flat state.\n"
              "The paper's Fig. cappbc(a): a (1,1) array forms a cap (docs/freesheet.md).\n\n"};

typedef struct {
    pk_impurities *imp;
    long arr[2];
    int has_gamma, has_kt;
} sheet_flags;

static int set_array(const char *cmd, const cli_opt *o)
{
    (void)cmd;
    sheet_flags *sf = o->ctx;
    sf->imp->kind = PK_IMP_ARRAY;
    sf->imp->n = sf->arr[0];
    sf->imp->m = sf->arr[1];
    return CLI_OK;
}

static int set_single(const char *cmd, const cli_opt *o)
{
    (void)cmd;
    ((sheet_flags *)o->ctx)->imp->kind = PK_IMP_SINGLE;
    return CLI_OK;
}

static int set_pure(const char *cmd, const cli_opt *o)
{
    (void)cmd;
    ((sheet_flags *)o->ctx)->imp->kind = PK_IMP_NONE;
    return CLI_OK;
}

/* --gamma fixes kt at fixed k: it cannot be given with --kt (--kappa-tilde) */
static int set_rigidity(const char *cmd, const cli_opt *o)
{
    sheet_flags *sf = o->ctx;
    const char *why = "gamma = Y*Omega0/kappa sets kt";
    if (strcmp(o->name, "gamma") == 0)
        return cli_exclusive(cmd, &sf->has_gamma, &sf->has_kt, "gamma", "kt", why);
    return cli_exclusive(cmd, &sf->has_kt, &sf->has_gamma, "gamma", o->name, why);
}

static int parse_schedule(const char *cmd, const cli_opt *o, const char *arg)
{
    pk_err err;
    if (pk_anneal_schedule_parse(arg, (pk_anneal_schedule *)o->dest, &err) != PK_OK) {
        cli_error(cmd, "--schedule: %s", err.msg);
        return CLI_USAGE;
    }
    return CLI_OK;
}

static void progress(void *ctx, long step, long n_steps, double T, double e)
{
    cli_progress *p = ctx;
    cli_progress_count(p, (size_t)step, (size_t)n_steps);
    char item[96];
    snprintf(item, sizeof item, "T = %.3g, E = %.10g", T, e);
    cli_progress_step(p, item, "running", "step %ld/%ld, %s", step, n_steps, item);
}

static int write_csv(const char *cmd, const pk_freesheet *s, const double *x, const char *path,
                     int faces)
{
    FILE *f = fopen(path, "w");
    if (!f) {
        cli_error(cmd, "cannot create '%s'", path);
        return CLI_FAILED;
    }
    if (faces) {
        fprintf(f, "a,b,c\n");
        for (size_t k = 0; k < pk_freesheet_n_faces(s); k++) {
            size_t c[3];
            pk_freesheet_face(s, k, c);
            fprintf(f, "%zu,%zu,%zu\n", c[0], c[1], c[2]);
        }
    } else {
        fprintf(f, "x,y,z,is_impurity,is_boundary,i,j\n");
        for (size_t n = 0; n < pk_freesheet_n_nodes(s); n++) {
            long i, j;
            pk_freesheet_site(s, n, &i, &j);
            fprintf(f, "%.12g,%.12g,%.12g,%d,%d,%ld,%ld\n", x[3 * n], x[3 * n + 1], x[3 * n + 2],
                    pk_freesheet_is_impurity(s, n), pk_freesheet_is_boundary(s, n), i, j);
        }
    }
    if (fclose(f) != 0) {
        cli_error(cmd, "error writing '%s'", path);
        return CLI_FAILED;
    }
    return CLI_OK;
}

static int anneal_main(int argc, char **argv, cli_progress *pg)
{
    const char *cmd = "anneal";
    long radius = 10;
    pk_impurities imp = {PK_IMP_ARRAY, 1, 1, 0, NULL};
    double eps = 0.1, k = 1.0, gamma = 20.0, kt = 0.0;
    int json = 0, rc = CLI_USAGE;
    const char *out_path = NULL, *faces_path = NULL;
    pk_freesheet_anneal_opts ao = pk_freesheet_anneal_opts_default();
    ao.t0 =
        1e-2; /* measured: the lowest of the caps found from several seeds (docs/freesheet.md) */
    pk_freesheet *s = NULL;
    double *x = NULL, *xf = NULL, *prof = NULL;
    sheet_flags sf = {&imp, {1, 1}, 0, 0};
    cli_opt table[] = {
        {.kind = CLI_SECTION, .help = "Sheet:"},
        {"radius", CLI_INT, CLI_DEST(radius), CLI_CLOSED, CLI_CLOSED, 1, 2000, .arg = "R",
         .help = "hexagon of radius R about site (0,0): 3R^2+3R+1 nodes\n"
                 "(default 10; an (n,m) array needs R >= 2*max(|n|,|m|,|n+m|))"},
        {"array", CLI_LIST, CLI_DEST(sf.arr), .set = 2, .then = set_array, .ctx = &sf, .arg = "n,m",
         .help = "(n,m) impurity superlattice through (0,0) (default 1,1)"},
        {"single", CLI_FLAG, .then = set_single, .ctx = &sf,
         .help = "one impurity at (0,0) instead"},
        {"pure", CLI_FLAG, .then = set_pure, .ctx = &sf, .help = "no impurities"},
        {"eps", CLI_DOUBLE, CLI_DEST(eps), .arg = "E",
         .help = "impurity dilation, rest length a0*(1+E) (default 0.1; E > -1)"},
        {"k", CLI_DOUBLE, CLI_DEST(k), CLI_OPEN, 0, 0.0, 0, .arg = "K",
         .help = "spring constant (default 1)"},
        {"gamma", CLI_DOUBLE, CLI_DEST(gamma), CLI_OPEN, 0, 0.0, 0, .arg = "G",
         .then = set_rigidity, .ctx = &sf,
         .help = "Y*Omega0/kappa (linear Omega0), sets kt at fixed k\n(default 20)"},
        {"kt", CLI_DOUBLE, CLI_DEST(kt), CLI_CLOSED, 0, 0.0, 0, .arg = "KT", .then = set_rigidity,
         .ctx = &sf, .help = "discrete bending rigidity instead (alias --kappa-tilde)"},
        {"kappa-tilde", CLI_DOUBLE, CLI_DEST(kt), CLI_CLOSED, 0, 0.0, 0, .arg = "KT",
         .then = set_rigidity, .ctx = &sf},
        {.kind = CLI_SECTION, .help = "Annealing (unit masses, k_B = 1):"},
        {"steps", CLI_INT, CLI_DEST(ao.steps), CLI_CLOSED, CLI_CLOSED, 0, 1000000000.0, .arg = "N",
         .help = "Langevin steps (default 20000; 0 = quench only)"},
        {"t0", CLI_DOUBLE, CLI_DEST(ao.t0), CLI_CLOSED, 0, 0.0, 0, .arg = "T",
         .help = "initial temperature, k*a0^2 (default 0.01)"},
        {"schedule", CLI_CUSTOM, CLI_DEST(ao.schedule), .parse = parse_schedule, .arg = "S",
         .help = "linear (T0 -> 0) or geometric (T0 -> T0*ratio) (linear)"},
        {"t-ratio", CLI_DOUBLE, CLI_DEST(ao.t_ratio), .arg = "X",
         .help = "geometric: final/initial temperature (default 1e-3)"},
        {"friction", CLI_DOUBLE, CLI_DEST(ao.friction), .arg = "G",
         .help = "Langevin friction, 1/time (default 0.5)"},
        {"dt", CLI_DOUBLE, CLI_DEST(ao.dt), .arg = "DT",
         .help = "time step (default 0.1/sqrt(k + kt))"},
        {"dz0", CLI_DOUBLE, CLI_DEST(ao.dz0), .arg = "D",
         .help = "amplitude of the random initial heights (default 0.05)"},
        {"seed", CLI_INT, CLI_DEST(ao.seed), CLI_CLOSED, CLI_CLOSED, 0, 2147483647.0, .arg = "S",
         .help = "RNG seed (default 1; same seed, same result)"},
        {.kind = CLI_SECTION, .help = "Quench (FIRE 2.0):"},
        {"tol", CLI_DOUBLE, CLI_DEST(ao.quench.grad_tol), CLI_OPEN, 0, 0.0, 0, .arg = "T",
         .help = "stop when max |dE/dx| < T (default 1e-9)"},
        {"max-evals", CLI_INT, CLI_DEST(ao.quench.max_evals), CLI_CLOSED, CLI_CLOSED, 1,
         1000000000.0, .arg = "N", .help = "evaluation budget (default 1000000)"},
        {.kind = CLI_SECTION, .help = "Output:"},
        {"out", CLI_STRING, CLI_DEST(out_path), .arg = "FILE.csv",
         .help = "relaxed nodes: x,y,z,is_impurity,is_boundary,i,j\n"
                 "(canonical frame: centre of mass at 0, best plane\n"
                 "horizontal, cap opening downwards)"},
        {"faces", CLI_STRING, CLI_DEST(faces_path), .arg = "FILE.csv",
         .help = "faces as node indices a,b,c (0-based rows of --out)"},
        CLI_ON("json", json, "one JSON object on stdout instead of the summary"),
        {.kind = CLI_INCLUDE, .sub = pg->table},
        {0},
    };
    if ((rc = cli_parse(cmd, table, argc, argv, &anneal_help, NULL)) != CLI_OK)
        return cli_exit_code(rc);
    if ((rc = cli_progress_start(pg)) != CLI_OK)
        return rc;
    rc = CLI_USAGE;
    int has_kt = sf.has_kt;

    /* -- validate through the library -- */
    pk_err err;
    pk_params p = {eps, k, has_kt ? kt : 0.0};
    if (pk_params_check(&p, &err) != PK_OK) {
        cli_error(cmd, "%s", err.msg);
        return CLI_USAGE;
    }
    if (!has_kt) { /* gamma = Y Omega0 / kappa fixes kt only for a positive Omega0 */
        if (!(eps > 0.0)) {
            cli_error(cmd, "--gamma needs eps > 0 (got eps %g); give --kt instead", eps);
            return CLI_USAGE;
        }
        p.kappa_tilde = pk_kappa_tilde_for_gamma(PK_LATTICE_TRI, eps, k, gamma, PK_OMEGA0_LINEAR);
    }
    ao.progress = cli_progress_on(pg) ? progress : NULL;
    ao.progress_ctx = pg;
    ao.progress_every = ao.steps >= 10 ? ao.steps / 10 : 1;
    if (pk_freesheet_anneal_opts_check(&ao, &err) != PK_OK) {
        cli_error(cmd, "%s", err.msg);
        return CLI_USAGE;
    }
    s = pk_freesheet_create(radius, &imp, &p, &err);
    if (!s) {
        cli_error(cmd, "%s", err.msg);
        return err.code == PK_ENOMEM ? CLI_FAILED : CLI_USAGE;
    }
    double gamma_used = pk_gamma_of(PK_LATTICE_TRI, eps, k, p.kappa_tilde, PK_OMEGA0_LINEAR);
    size_t nn = pk_freesheet_n_nodes(s);
    x = malloc(3 * nn * sizeof *x);
    xf = malloc(3 * nn * sizeof *xf);
    prof = malloc((size_t)(radius + 1) * sizeof *prof);
    if (!x || !xf || !prof) {
        cli_error(cmd, "out of memory");
        rc = CLI_FAILED;
        goto done;
    }

    /* -- the flat free sheet (2D relaxation), then the annealed state -- */
    pk_freesheet_relax_opts fo = ao.quench;
    fo.flat = 1;
    pk_freesheet_relax_result fr;
    pk_freesheet_reference_state(s, xf);
    cli_progress_info(pg,
                      "radius %ld: %zu nodes, %zu impurities, gamma %.6g (kt %.6g); flat state...",
                      radius, nn, pk_freesheet_n_impurities(s), gamma_used, p.kappa_tilde);
    if (pk_freesheet_relax(s, xf, &fo, &fr, &err) != PK_OK) {
        cli_error(cmd, "%s", err.msg);
        rc = CLI_FAILED;
        goto done;
    }
    cli_progress_info(pg, "flat E = %.12g (%s); annealing %ld steps from T0 = %g...", fr.energy,
                      pk_stop_name(fr.stop), ao.steps, ao.t0);
    pk_freesheet_anneal_result ar;
    pk_freesheet_reference_state(s, x);
    if (pk_freesheet_anneal(s, x, &ao, &ar, &err) != PK_OK) {
        cli_error(cmd, "%s", err.msg);
        rc = CLI_FAILED;
        goto done;
    }
    pk_freesheet_obs ob;
    if (pk_freesheet_observe(s, x, &ob, &err) != PK_OK) {
        cli_error(cmd, "%s", err.msg);
        rc = CLI_FAILED;
        goto done;
    }
    pk_freesheet_shell_profile(s, x, prof);
    const pk_freesheet_relax_result *q = &ar.quench;

    /* -- report -- */
    if (json) {
        cli_json j;
        cli_json_begin(&j, stdout);
        cli_json_int(&j, "radius", radius);
        cli_json_str(&j, "impurities", pk_imp_kind_name(imp.kind));
        cli_json_ints(
            &j, "array",
            (long[]){imp.kind == PK_IMP_ARRAY ? imp.n : 0, imp.kind == PK_IMP_ARRAY ? imp.m : 0},
            2);
        cli_json_int(&j, "n_nodes", (long)nn);
        cli_json_int(&j, "n_impurities", (long)pk_freesheet_n_impurities(s));
        cli_json_int(&j, "n_hinges", (long)pk_freesheet_n_hinges(s));
        cli_json_num(&j, "eps", eps);
        cli_json_num(&j, "k", k);
        cli_json_num(&j, "kappa_tilde", p.kappa_tilde);
        cli_json_num(&j, "gamma", gamma_used);
        cli_json_str(&j, "omega0_convention", "linear");
        cli_json_int(&j, "steps", ao.steps);
        cli_json_num(&j, "t0", ao.t0);
        cli_json_str(&j, "schedule", pk_anneal_schedule_name(ao.schedule));
        cli_json_num(&j, "friction", ao.friction);
        cli_json_num(&j, "dt", ao.dt > 0.0 ? ao.dt : 0.1 / sqrt(k + p.kappa_tilde));
        cli_json_num(&j, "dz0", ao.dz0);
        cli_json_int(&j, "seed", (long)ao.seed);
        cli_json_num(&j, "tol", ao.quench.grad_tol);
        cli_json_num(&j, "energy", q->energy);
        cli_json_num(&j, "e_stretch", q->parts.stretch);
        cli_json_num(&j, "e_bend", q->parts.bend);
        cli_json_num(&j, "flat_energy", fr.energy);
        cli_json_bool(&j, "flat_converged", fr.converged);
        cli_json_num(&j, "energy_below_flat", fr.energy - q->energy);
        cli_json_num(&j, "energy_dynamics_end", ar.energy_dynamics_end);
        cli_json_bool(&j, "converged", q->converged);
        cli_json_str(&j, "stop", pk_stop_name(q->stop));
        cli_json_num(&j, "max_grad", q->max_grad);
        cli_json_int(&j, "quench_evaluations", q->evaluations);
        cli_json_num(&j, "imp_height_mean", ob.imp_height_mean);
        cli_json_num(&j, "imp_height_min", ob.imp_height_min);
        cli_json_num(&j, "imp_height_max", ob.imp_height_max);
        cli_json_num(&j, "cap_height", ob.cap_height);
        cli_json_num(&j, "pucker_mean", ob.pucker_mean);
        cli_json_num(&j, "pucker_min", ob.pucker_min);
        cli_json_num(&j, "pucker_max", ob.pucker_max);
        cli_json_int(&j, "n_pucker_up", (long)ob.n_pucker_up);
        cli_json_int(&j, "n_pucker_down", (long)ob.n_pucker_down);
        cli_json_num(&j, "curvature", ob.curvature);
        cli_json_num(&j, "sphere_radius", ob.sphere_radius);
        cli_json_num(&j, "sphere_rms", ob.sphere_rms);
        cli_json_num(&j, "rms_z", ob.rms_z);
        cli_json_open(&j, "shell_profile", '[');
        for (long d = 0; d <= radius; d++)
            cli_json_elem_num(&j, prof[d]);
        cli_json_close(&j);
        cli_json_num(&j, "seconds_flat", fr.seconds);
        cli_json_num(&j, "seconds_dynamics", ar.seconds_dynamics);
        cli_json_num(&j, "seconds_quench", q->seconds);
        cli_json_num(&j, "seconds", ar.seconds + fr.seconds);
        cli_json_end(&j);
    } else {
        printf("free hexagon R = %ld: %zu nodes, %zu impurities (%s), %zu hinges\n", radius, nn,
               pk_freesheet_n_impurities(s), pk_imp_kind_name(imp.kind), pk_freesheet_n_hinges(s));
        printf("eps %g, k %g, kappa_tilde %.10g, gamma %.6g (Omega0 linear)\n", eps, k,
               p.kappa_tilde, gamma_used);
        printf("annealed (%ld steps, T0 %g %s, seed %lu), quench %s after %ld evaluations, "
               "max |grad| %.3g\n",
               ao.steps, ao.t0, pk_anneal_schedule_name(ao.schedule), ao.seed,
               pk_stop_name(q->stop), q->evaluations, q->max_grad);
        printf("energy %.15g  (stretch %.15g, bend %.15g)\n", q->energy, q->parts.stretch,
               q->parts.bend);
        printf("flat sheet energy %.15g: annealed state %.6g below it\n", fr.energy,
               fr.energy - q->energy);
        printf("cap height %.6g; impurity heights (above rim) mean %.6g, min %.6g, max %.6g\n",
               ob.cap_height, ob.imp_height_mean, ob.imp_height_min, ob.imp_height_max);
        printf("puckers (impurity minus its neighbours) mean %.4g, min %.4g, max %.4g; %zu up, "
               "%zu down\n",
               ob.pucker_mean, ob.pucker_min, ob.pucker_max, ob.n_pucker_up, ob.n_pucker_down);
        printf("paraboloid curvature %.6g (radius %.6g); sphere fit radius %.6g, rms %.3g\n",
               ob.curvature, ob.curvature != 0.0 ? -1.0 / ob.curvature : INFINITY, ob.sphere_radius,
               ob.sphere_rms);
        printf("time: flat %.3f s, dynamics %.3f s, quench %.3f s\n", fr.seconds,
               ar.seconds_dynamics, q->seconds);
    }
    rc = CLI_OK;
    if (out_path && write_csv(cmd, s, x, out_path, 0) != CLI_OK)
        rc = CLI_FAILED;
    if (faces_path && write_csv(cmd, s, x, faces_path, 1) != CLI_OK)
        rc = CLI_FAILED;
    if (!q->converged) {
        cli_error(cmd, "quench not converged (%s; max |grad| %.3g > tol %.3g)",
                  pk_stop_name(q->stop), q->max_grad, ao.quench.grad_tol);
        rc = CLI_FAILED;
    }
done:
    free(x);
    free(xf);
    free(prof);
    pk_freesheet_destroy(s);
    return rc;
}

int cmd_anneal(int argc, char **argv)
{
    cli_progress pg;
    cli_progress_init(&pg, "anneal");
    return cli_progress_end(&pg, anneal_main(argc, argv, &pg));
}
