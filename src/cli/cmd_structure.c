/* pucker structure: the scattering intensity I(q) of Eq. (verify) (paper Sec. IV.B, Fig. ft) of a
 * state saved by `relax --save`, on the reciprocal lattice of its periodic cell up to a cutoff,
 * with the impurity spin structure factor (the extinctions of Eqs. (striped), (zigzagstruc)) and,
 * with --predict, the Fourier theory's allowed wavevectors turned onto the state's superlattice. */
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "pucker/structure.h"

static const cli_spec structure_help = {
    .before =
        "usage: pucker structure STATE.h5 [options]\n\n"
        "Scattering intensity I(q) = (1/N)|sum_i f(r_i) exp(-i q.r_i)|^2 (paper Eq. (verify))\n"
        "of the heights f = z - mean z of all N nodes of a saved state, at every q != 0 of the\n"
        "periodic cell's reciprocal lattice with |q| <= q_max g0; g0 = impurity reciprocal\n"
        "spacing (4 pi/(sqrt(3) d) triangular, 2 pi/d square, d the impurity spacing). Prints CSV\n"
        "(or --json) and a summary on stderr.\n\n",
    .after =
        "\nCSV columns: h, k (q = h B1 + k B2, A_i.B_j = 2 pi delta_ij), qx, qy, q (units g0),\n"
        "intensity (a0^2), rel_intensity (I / max I), spin_weight (|S(q)/N_imp|^2 of the\n"
        "relaxed impurity signs: 0 at an extinction of Eqs. (striped), (zigzagstruc)), allowed\n"
        "(spin_weight > 1e-9), and with --predict: predicted.\n",
    .min_args = 1,
    .max_args = 1,
    .args_msg = "give exactly one state file (pucker structure STATE.h5)"};

int cmd_structure(int argc, char **argv)
{
    const char *cmd = "structure";
    pk_structure_opts so = pk_structure_opts_default();
    const char *predict = NULL;
    double min_rel = 0.0;
    int json = 0, quiet = 0;
    cli_opt table[] = {
        {"q-max", CLI_DOUBLE, CLI_DEST(so.q_max), .arg = "Q",
         .help = "cutoff in units of g0 (default 4)"},
        CLI_ON("relaxed-positions", so.relaxed_positions,
               "phases from the relaxed in-plane node positions (default: the\n"
               "lattice sites, an exact lattice Fourier sum)"),
        {"predict", CLI_STRING, CLI_DEST(predict), .arg = "P",
         .help = "also mark the wavevectors the Fourier theory allows for the\n"
                 "named pattern (ferro, striped, zigzag; square: checkerboard),\n"
                 "turned onto the state's superlattice (docs/cli.md)"},
        {"min-rel", CLI_DOUBLE, CLI_DEST(min_rel), CLI_CLOSED, CLI_CLOSED, 0.0, 1.0, .arg = "R",
         .help = "print only q with I >= R * max I (default 0: all)"},
        CLI_ON("json", json, "one JSON object instead of CSV"),
        CLI_ON("quiet", quiet, "no summary on stderr"),
        {0},
    };
    int first, rc = cli_parse(cmd, table, argc, argv, &structure_help, &first);
    if (rc != CLI_OK)
        return cli_exit_code(rc);
    pk_err err;
    if (pk_structure_opts_check(&so, &err) != PK_OK) {
        cli_error(cmd, "%s", err.msg);
        return CLI_USAGE;
    }
    pk_model *m = NULL;
    double *x = NULL;
    pk_state_info info;
    if ((rc = cli_load_state(cmd, NULL, argv[first], &m, &x, &info)) != CLI_OK)
        return rc;
    pk_structure *s = NULL;
    unsigned char *pred = NULL;
    pk_fourier_pattern pattern = PK_PATTERN_FERRO;
    pk_structure_prediction pr;
    if (predict && pk_fourier_pattern_parse(predict, pk_mesh_lattice(pk_model_mesh(m)), &pattern,
                                            &err) != PK_OK) {
        cli_error(cmd, "--predict: %s", err.msg);
        rc = CLI_USAGE;
        goto done;
    }
    s = pk_structure_create(m, x, &so, &err);
    if (!s) {
        cli_error(cmd, "%s", err.msg);
        rc = err.code == PK_EINVAL ? CLI_USAGE : CLI_FAILED;
        goto done;
    }
    size_t n_q = pk_structure_n_q(s);
    if (predict) {
        pred = calloc(n_q ? n_q : 1, 1);
        if (!pred) {
            cli_error(cmd, "out of memory");
            rc = CLI_FAILED;
            goto done;
        }
        if (pk_structure_predict(s, pattern, pred, &pr, &err) != PK_OK) {
            cli_error(cmd, "--predict: %s", err.msg);
            rc = err.code == PK_EINVAL ? CLI_USAGE : CLI_FAILED;
            goto done;
        }
    }
    const pk_structure_peak *pk = pk_structure_peaks(s);
    pk_structure_summary sum = pk_structure_summarize(s);
    double frac = sum.total > 0.0 ? sum.on_allowed / sum.total : 0.0;
    double cut = min_rel * sum.max;

    if (json) {
        cli_json j;
        cli_json_begin(&j, stdout);
        cli_json_str(&j, "state", argv[first]);
        cli_json_str(&j, "lattice", pk_lattice_name(pk_mesh_lattice(pk_model_mesh(m))));
        cli_json_int(&j, "n_nodes", (long)pk_structure_n_nodes(s));
        cli_json_int(&j, "n_impurities", (long)pk_model_n_impurities(m));
        cli_json_num(&j, "gamma", info.gamma);
        cli_json_num(&j, "g0", pk_structure_g0(s));
        cli_json_num(&j, "q_max", so.q_max);
        cli_json_bool(&j, "relaxed_positions", so.relaxed_positions);
        cli_json_int(&j, "n_q", (long)n_q);
        cli_json_int(&j, "n_allowed", (long)sum.n_allowed);
        cli_json_num(&j, "total_intensity", sum.total);
        cli_json_num(&j, "allowed_intensity", sum.on_allowed);
        cli_json_num(&j, "allowed_fraction", frac);
        cli_json_num(&j, "sum_sq_heights", sum.sum_sq);
        if (n_q > 0) {
            cli_json_open(&j, "strongest", '{');
            cli_json_int(&j, "h", pk[sum.i_max].h);
            cli_json_int(&j, "k", pk[sum.i_max].k);
            cli_json_num(&j, "qx", pk[sum.i_max].qx);
            cli_json_num(&j, "qy", pk[sum.i_max].qy);
            cli_json_num(&j, "q", pk[sum.i_max].q);
            cli_json_num(&j, "intensity", pk[sum.i_max].intensity);
            cli_json_close(&j);
        }
        if (predict) {
            cli_json_open(&j, "prediction", '{');
            cli_json_str(&j, "pattern", pk_fourier_pattern_name(pattern));
            cli_json_num(&j, "rotation_deg", pr.op_angle_deg);
            cli_json_bool(&j, "mirror", pr.op_mirror);
            cli_json_int(&j, "n_predicted", (long)pr.n_predicted);
            cli_json_int(&j, "n_on_lattice", (long)pr.n_on_lattice);
            cli_json_int(&j, "n_allowed", (long)pr.n_allowed);
            cli_json_int(&j, "n_common", (long)pr.n_common);
            cli_json_bool(&j, "agrees", pr.agrees);
            cli_json_close(&j);
        }
        cli_json_open(&j, "peaks", '[');
        for (size_t i = 0; i < n_q; i++) {
            if (pk[i].intensity < cut)
                continue;
            cli_json_open(&j, NULL, '{');
            cli_json_int(&j, "h", pk[i].h);
            cli_json_int(&j, "k", pk[i].k);
            cli_json_num(&j, "qx", pk[i].qx);
            cli_json_num(&j, "qy", pk[i].qy);
            cli_json_num(&j, "q", pk[i].q);
            cli_json_num(&j, "intensity", pk[i].intensity);
            cli_json_num(&j, "spin_weight", pk[i].spin_weight);
            cli_json_bool(&j, "allowed", pk[i].allowed);
            if (pred)
                cli_json_bool(&j, "predicted", pred[i]);
            cli_json_close(&j);
        }
        cli_json_close(&j);
        cli_json_end(&j);
    } else {
        printf("h,k,qx,qy,q,intensity,rel_intensity,spin_weight,allowed%s\n",
               pred ? ",predicted" : "");
        for (size_t i = 0; i < n_q; i++) {
            if (pk[i].intensity < cut)
                continue;
            printf("%ld,%ld,%.10g,%.10g,%.10g,%.10g,%.6g,%.6g,%d", pk[i].h, pk[i].k, pk[i].qx,
                   pk[i].qy, pk[i].q, pk[i].intensity,
                   sum.max > 0.0 ? pk[i].intensity / sum.max : 0.0, pk[i].spin_weight,
                   pk[i].allowed);
            if (pred)
                printf(",%d", pred[i]);
            printf("\n");
        }
    }
    if (!quiet) {
        cli_info(cmd, "%zu nodes, %zu wavevectors with |q| <= %g g0 (g0 = %.6g/a0)",
                 pk_structure_n_nodes(s), n_q, so.q_max, pk_structure_g0(s));
        if (n_q > 0)
            cli_info(cmd,
                     "strongest I = %.6g at q = (%.4f, %.4f) g0, |q| = %.4f g0; fraction of "
                     "I on the %zu allowed q: %.12f",
                     sum.max, pk[sum.i_max].qx, pk[sum.i_max].qy, pk[sum.i_max].q, sum.n_allowed,
                     frac);
        if (predict)
            cli_info(cmd,
                     "theory (%s): %zu vectors, %zu on the cell's lattice, %zu in common with the "
                     "%zu allowed (rotation %.1f deg%s): %s",
                     pk_fourier_pattern_name(pattern), pr.n_predicted, pr.n_on_lattice, pr.n_common,
                     pr.n_allowed, pr.op_angle_deg, pr.op_mirror ? ", mirrored" : "",
                     pr.agrees ? "same set" : "different sets");
    }
    rc = CLI_OK;
done:
    free(pred);
    pk_structure_destroy(s);
    free(x);
    pk_model_destroy(m);
    return rc;
}
