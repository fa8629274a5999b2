/* pucker profile: node heights along a lattice line through an impurity of a saved state (paper
 * Fig. height(a): along a1 through the impurity, or the line at 30 degrees, a1 + a2), as CSV of
 * distance and height relative to the impurity's cell boundary points (the height convention of
 * observe.h), for the collapse of Fig. height and the profiles of Fig. collapse(a)-(c). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "pucker/profile.h"

static const cli_spec profile_help = {
    .before = "usage: pucker profile STATE.h5 [options]\n\n"
              "Heights of the nodes on the lattice line through an impurity of a state written by\n"
              "`pucker relax --save`, both ways from the impurity, as CSV:\n"
              "  step, distance (a0, undeformed lattice, signed), z (node height minus the mean\n"
              "  height of the impurity's cell boundary points, as height_0 of relax/scan),\n"
              "  z_over_z0 (z divided by the impurity's own z)\n\n",
    .min_args = 1,
    .max_args = 1,
    .args_msg = "give exactly one state file (pucker profile STATE.h5)"};

static int check_dir(const char *cmd, const cli_opt *o)
{
    const long *d = o->dest;
    if (d[0] == 0 && d[1] == 0) {
        cli_error(cmd, "--dir must not be 0,0");
        return CLI_USAGE;
    }
    return CLI_OK;
}

int cmd_profile(int argc, char **argv)
{
    const char *cmd = "profile";
    long dir[2] = {1, 0}, q_imp = 0, steps = -1;
    int quiet = 0;
    cli_opt table[] = {
        {"dir", CLI_LIST, CLI_DEST(dir), .set = 2, .then = check_dir, .arg = "I,J",
         .help = "direction in host components (default 1,0: along a1, the\n"
                 "paper's dotted line; 1,1 is the line at 30 degrees on the\n"
                 "triangular host, the diagonal on the square host)"},
        {"impurity", CLI_INT, CLI_DEST(q_imp), CLI_CLOSED, CLI_CLOSED, 0, 1000000000.0, .arg = "Q",
         .help = "impurity index (default 0, the one at site (0,0))"},
        {"steps", CLI_INT, CLI_DEST(steps), CLI_CLOSED, CLI_CLOSED, 0, 1000000.0, .arg = "N",
         .help = "nodes on each side (default: up to the edge of the\n"
                 "impurity's Wigner-Seitz cell, boundary included; for a\n"
                 "hexagonal domain of radius R along a1 that is R, the corner)"},
        CLI_ON("quiet", quiet, "no summary on stderr"),
        {0},
    };
    int first, rc = cli_parse(cmd, table, argc, argv, &profile_help, &first);
    if (rc != CLI_OK)
        return cli_exit_code(rc);
    pk_model *m = NULL;
    double *x = NULL;
    if ((rc = cli_load_state(cmd, NULL, argv[first], &m, &x, NULL)) != CLI_OK)
        return rc;
    size_t nq = pk_model_n_impurities(m);
    pk_profile pr;
    pk_err err;
    memset(&pr, 0, sizeof pr);
    if ((size_t)q_imp >= nq) {
        cli_error(cmd, "--impurity %ld: the state has %zu impurities", q_imp, nq);
        rc = CLI_USAGE;
        goto done;
    }
    if (pk_profile_compute(m, x, (size_t)q_imp, dir[0], dir[1], steps, &pr, &err) != PK_OK) {
        cli_error(cmd, "%s", err.msg);
        rc = err.code == PK_EINVAL ? CLI_USAGE : CLI_FAILED;
        goto done;
    }
    printf("step,distance,z,z_over_z0\n");
    for (long t = -pr.steps; t <= pr.steps; t++) {
        double z = pr.z[pr.steps + t];
        printf("%ld,%.10g,%.10g,%.10g\n", t, (double)t * pr.step_length, z,
               pr.z0 != 0.0 ? z / pr.z0 : NAN);
    }
    if (!quiet)
        cli_info(cmd,
                 "impurity %zu at site (%ld,%ld), direction (%ld,%ld), %ld steps each way "
                 "(%.4g a0); impurity height %.8g relative to its %zu boundary points",
                 pr.impurity, pr.i0, pr.j0, dir[0], dir[1], pr.steps,
                 (double)pr.steps * pr.step_length, pr.z0, pr.n_boundary);
    rc = CLI_OK;
done:
    pk_profile_free(&pr);
    free(x);
    pk_model_destroy(m);
    return rc;
}
