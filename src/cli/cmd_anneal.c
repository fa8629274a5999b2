/* pucker anneal: a hexagonal patch with free edges (freesheet.h) carrying an (n, m) impurity
 * array, annealed by Langevin dynamics with a falling temperature and quenched with FIRE, next
 * to the relaxed flat sheet; reports the cap-like state of the paper's Fig. cappbc(a) (energies,
 * heights, curvature) as a summary or JSON, and writes the nodes and faces as CSV for plotting. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "pucker/freesheet.h"

enum {
    OPT_RADIUS = 256,
    OPT_ARRAY,
    OPT_SINGLE,
    OPT_PURE,
    OPT_EPS,
    OPT_GAMMA,
    OPT_KT,
    OPT_K,
    OPT_STEPS,
    OPT_T0,
    OPT_SCHEDULE,
    OPT_T_RATIO,
    OPT_FRICTION,
    OPT_DT,
    OPT_DZ0,
    OPT_SEED,
    OPT_TOL,
    OPT_MAX_EVALS,
    OPT_OUT,
    OPT_FACES,
    OPT_JSON,
    OPT_QUIET,
    OPT_HELP,
};

static const struct option anneal_options[] = {
    {"radius", required_argument, NULL, OPT_RADIUS},
    {"array", required_argument, NULL, OPT_ARRAY},
    {"single", no_argument, NULL, OPT_SINGLE},
    {"pure", no_argument, NULL, OPT_PURE},
    {"eps", required_argument, NULL, OPT_EPS},
    {"gamma", required_argument, NULL, OPT_GAMMA},
    {"kt", required_argument, NULL, OPT_KT},
    {"kappa-tilde", required_argument, NULL, OPT_KT},
    {"k", required_argument, NULL, OPT_K},
    {"steps", required_argument, NULL, OPT_STEPS},
    {"t0", required_argument, NULL, OPT_T0},
    {"schedule", required_argument, NULL, OPT_SCHEDULE},
    {"t-ratio", required_argument, NULL, OPT_T_RATIO},
    {"friction", required_argument, NULL, OPT_FRICTION},
    {"dt", required_argument, NULL, OPT_DT},
    {"dz0", required_argument, NULL, OPT_DZ0},
    {"seed", required_argument, NULL, OPT_SEED},
    {"tol", required_argument, NULL, OPT_TOL},
    {"max-evals", required_argument, NULL, OPT_MAX_EVALS},
    {"out", required_argument, NULL, OPT_OUT},
    {"faces", required_argument, NULL, OPT_FACES},
    {"json", no_argument, NULL, OPT_JSON},
    {"quiet", no_argument, NULL, OPT_QUIET},
    {"help", no_argument, NULL, OPT_HELP},
    {NULL, 0, NULL, 0},
};

static void anneal_help(void)
{
    printf(
        "usage: pucker anneal [options]\n\n"
        "A hexagonal patch of the triangular host with free edges (no periodic images; an\n"
        "edge on the boundary has no bending term), annealed by Langevin dynamics with a\n"
        "falling temperature, then quenched with FIRE 2.0; compared with its flat state.\n"
        "The paper's Fig. cappbc(a): a (1,1) array forms a cap (docs/freesheet.md).\n\n"
        "Sheet:\n"
        "  --radius R             hexagon of radius R about site (0,0): 3R^2+3R+1 nodes\n"
        "                         (default 10; an (n,m) array needs R >= 2*max(|n|,|m|,|n+m|))\n"
        "  --array n,m            (n,m) impurity superlattice through (0,0) (default 1,1)\n"
        "  --single               one impurity at (0,0) instead\n"
        "  --pure                 no impurities\n"
        "  --eps E                impurity dilation, rest length a0*(1+E) (default 0.1; E > -1)\n"
        "  --k K                  spring constant (default 1)\n"
        "  --gamma G              Y*Omega0/kappa (linear Omega0), sets kt at fixed k\n"
        "                         (default 20)\n"
        "  --kt KT                discrete bending rigidity instead (alias --kappa-tilde)\n"
        "Annealing (unit masses, k_B = 1):\n"
        "  --steps N              Langevin steps (default 20000; 0 = quench only)\n"
        "  --t0 T                 initial temperature, k*a0^2 (default 0.01)\n"
        "  --schedule S           linear (T0 -> 0) or geometric (T0 -> T0*ratio) (linear)\n"
        "  --t-ratio X            geometric: final/initial temperature (default 1e-3)\n"
        "  --friction G           Langevin friction, 1/time (default 0.5)\n"
        "  --dt DT                time step (default 0.1/sqrt(k + kt))\n"
        "  --dz0 D                amplitude of the random initial heights (default 0.05)\n"
        "  --seed S               RNG seed (default 1; same seed, same result)\n"
        "Quench (FIRE 2.0):\n"
        "  --tol T                stop when max |dE/dx| < T (default 1e-9)\n"
        "  --max-evals N          evaluation budget (default 1000000)\n"
        "Output:\n"
        "  --out FILE.csv         relaxed nodes: x,y,z,is_impurity,is_boundary,i,j\n"
        "                         (canonical frame: centre of mass at 0, best plane\n"
        "                         horizontal, cap opening downwards)\n"
        "  --faces FILE.csv       faces as node indices a,b,c (0-based rows of --out)\n"
        "  --json                 one JSON object on stdout instead of the summary\n"
        "  --quiet                no progress lines on stderr\n");
}

typedef struct {
    const char *cmd;
    int quiet;
} progress_ctx;

static void progress(void *ctx, long step, long n_steps, double T, double e)
{
    const progress_ctx *p = ctx;
    if (!p->quiet)
        cli_info(p->cmd, "step %ld/%ld, T = %.3g, E = %.10g", step, n_steps, T, e);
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

int cmd_anneal(int argc, char **argv)
{
    const char *cmd = "anneal";
    long radius = 10, arr[2] = {1, 1};
    pk_impurities imp = {PK_IMP_ARRAY, 1, 1, 0, NULL};
    double eps = 0.1, k = 1.0, gamma = 20.0, kt = 0.0;
    int has_kt = 0, json = 0, quiet = 0, rc = CLI_USAGE;
    const char *out_path = NULL, *faces_path = NULL;
    pk_freesheet_anneal_opts ao = pk_freesheet_anneal_opts_default();
    ao.t0 =
        1e-2; /* measured: the lowest of the caps found from several seeds (docs/freesheet.md) */
    pk_freesheet *s = NULL;
    double *x = NULL, *xf = NULL, *prof = NULL;
    optind = 1;
    opterr = 0;
    int c;
    while ((c = getopt_long(argc, argv, ":", anneal_options, NULL)) != -1) {
        int r = CLI_OK;
        long lv;
        switch (c) {
        case OPT_HELP:
            anneal_help();
            return CLI_OK;
        case '?':
        case ':':
            cli_option_error(cmd, c, argv[optind - 1]);
            return CLI_USAGE;
        case OPT_RADIUS:
            r = cli_parse_long(cmd, "--radius", optarg, 1, 2000, &radius);
            break;
        case OPT_ARRAY:
            r = cli_parse_longs(cmd, "--array", optarg, 2, arr);
            imp.kind = PK_IMP_ARRAY;
            imp.n = arr[0];
            imp.m = arr[1];
            break;
        case OPT_SINGLE:
            imp.kind = PK_IMP_SINGLE;
            break;
        case OPT_PURE:
            imp.kind = PK_IMP_NONE;
            break;
        case OPT_EPS:
            r = cli_parse_double(cmd, "--eps", optarg, &eps);
            break;
        case OPT_GAMMA:
            r = cli_parse_double(cmd, "--gamma", optarg, &gamma);
            if (r == CLI_OK && !(gamma > 0.0)) {
                cli_error(cmd, "--gamma must be > 0 (got %g)", gamma);
                r = CLI_USAGE;
            }
            has_kt = 0;
            break;
        case OPT_KT:
            r = cli_parse_double(cmd, "--kt", optarg, &kt);
            if (r == CLI_OK && !(kt >= 0.0)) {
                cli_error(cmd, "--kt must be >= 0 (got %g)", kt);
                r = CLI_USAGE;
            }
            has_kt = 1;
            break;
        case OPT_K:
            r = cli_parse_double(cmd, "--k", optarg, &k);
            if (r == CLI_OK && !(k > 0.0)) {
                cli_error(cmd, "--k must be > 0 (got %g)", k);
                r = CLI_USAGE;
            }
            break;
        case OPT_STEPS:
            r = cli_parse_long(cmd, "--steps", optarg, 0, 1000000000L, &ao.steps);
            break;
        case OPT_T0:
            r = cli_parse_double(cmd, "--t0", optarg, &ao.t0);
            if (r == CLI_OK && !(ao.t0 >= 0.0)) {
                cli_error(cmd, "--t0 must be >= 0 (got %g)", ao.t0);
                r = CLI_USAGE;
            }
            break;
        case OPT_SCHEDULE: {
            pk_err err;
            if (pk_anneal_schedule_parse(optarg, &ao.schedule, &err) != PK_OK) {
                cli_error(cmd, "--schedule: %s", err.msg);
                r = CLI_USAGE;
            }
            break;
        }
        case OPT_T_RATIO:
            r = cli_parse_double(cmd, "--t-ratio", optarg, &ao.t_ratio);
            break;
        case OPT_FRICTION:
            r = cli_parse_double(cmd, "--friction", optarg, &ao.friction);
            break;
        case OPT_DT:
            r = cli_parse_double(cmd, "--dt", optarg, &ao.dt);
            break;
        case OPT_DZ0:
            r = cli_parse_double(cmd, "--dz0", optarg, &ao.dz0);
            break;
        case OPT_SEED:
            r = cli_parse_long(cmd, "--seed", optarg, 0, 2147483647L, &lv);
            ao.seed = (unsigned long)lv;
            break;
        case OPT_TOL:
            r = cli_parse_double(cmd, "--tol", optarg, &ao.quench.grad_tol);
            if (r == CLI_OK && !(ao.quench.grad_tol > 0.0)) {
                cli_error(cmd, "--tol must be > 0 (got %g)", ao.quench.grad_tol);
                r = CLI_USAGE;
            }
            break;
        case OPT_MAX_EVALS:
            r = cli_parse_long(cmd, "--max-evals", optarg, 1, 1000000000L, &ao.quench.max_evals);
            break;
        case OPT_OUT:
            out_path = optarg;
            break;
        case OPT_FACES:
            faces_path = optarg;
            break;
        case OPT_JSON:
            json = 1;
            break;
        case OPT_QUIET:
            quiet = 1;
            break;
        }
        if (r != CLI_OK)
            return r;
    }
    if (optind < argc) {
        cli_error(cmd, "unexpected argument '%s'", argv[optind]);
        return CLI_USAGE;
    }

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
    progress_ctx pc = {cmd, quiet};
    ao.progress = progress;
    ao.progress_ctx = &pc;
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
    if (!quiet)
        cli_info(cmd, "radius %ld: %zu nodes, %zu impurities, gamma %.6g (kt %.6g); flat state...",
                 radius, nn, pk_freesheet_n_impurities(s), gamma_used, p.kappa_tilde);
    if (pk_freesheet_relax(s, xf, &fo, &fr, &err) != PK_OK) {
        cli_error(cmd, "%s", err.msg);
        rc = CLI_FAILED;
        goto done;
    }
    if (!quiet)
        cli_info(cmd, "flat E = %.12g (%s); annealing %ld steps from T0 = %g...", fr.energy,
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
        cli_json_open(&j, "array", '[');
        cli_json_elem_int(&j, imp.kind == PK_IMP_ARRAY ? imp.n : 0);
        cli_json_elem_int(&j, imp.kind == PK_IMP_ARRAY ? imp.m : 0);
        cli_json_close(&j);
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
