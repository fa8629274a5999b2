/* pucker kinetics: harmonic TST on a catalog's network at temperature T (kinetics.h): per
 * minimum the lowest barrier out and the escape time; a mean first-passage time by the master
 * equation between two minima; the occupation after a linear cooling (--anneal); the export of
 * the network to PATHSAMPLE's files, CSV and JSON (--export-pathsample). */
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "cli.h"
#include "pucker/kinetics.h"

static const cli_spec kinetics_help = {
    .before =
        "usage: pucker kinetics CAT.h5 --T T [--from I --to J [--kmc N]]\n"
        "       [--anneal T0,T1,RATE [--anneal-steps N]] [--export-pathsample DIR] [--json]\n\n"
        "Harmonic transition-state (Vineyard) rates of every saddle stored by pucker\n"
        "connect, at temperature T: per minimum the number of saddles out, the lowest\n"
        "barrier and the escape time 1/sum(rates out). Units: energy k*a0^2, time\n"
        "sqrt(m/k) with unit node mass, T in k*a0^2/k_B. The prefactor uses the Hessian in\n"
        "the model's variables (scaled nodes and cell strains): docs/landscape.md\n"
        "\"Networks\" says what that approximates.\n\n"
        "--anneal T0,T1,RATE: the occupation of the minima after cooling linearly from T0\n"
        "to T1 at RATE (temperature per time unit), from the uniform occupation at T0, by\n"
        "the master equation; printed beside the Boltzmann occupation of the harmonic free\n"
        "energies at T1. --export-pathsample DIR writes min.data, ts.data, points.min,\n"
        "points.ts (PATHSAMPLE, pele's OptimDBConverter), network_minima.csv,\n"
        "network_saddles.csv and network.json (rates at --T) into DIR (made if absent;\n"
        "layout in docs/catalog.md).\n\n",
    .after = "\nExit status: 0 success, 1 the solve failed, 2 bad usage or input (not a catalog,\n"
             "damaged network, T <= 0, unknown minimum, no path between --from and --to).\n",
    .min_args = 1,
    .max_args = 1,
    .args_msg = "a catalog file CAT.h5 is needed"};

int cmd_kinetics(int argc, char **argv)
{
    const char *cmd = "kinetics";
    double T = NAN;
    long from = -1, to = -1;
    int json = 0, first = 0;
    long n_kmc = 0, anneal_steps = 400;
    const char *anneal = NULL, *export_dir = NULL;
    cli_opt table[] = {
        {"T", CLI_DOUBLE, CLI_DEST(T), CLI_OPEN, CLI_UNBOUNDED, 0, 0, .arg = "T",
         .help = "temperature, k*a0^2/k_B (required, > 0)"},
        {"from", CLI_INT, CLI_DEST(from), CLI_CLOSED, CLI_UNBOUNDED, 0, 0, .arg = "I",
         .help = "with --to: mean first-passage time from minimum I ..."},
        {"to", CLI_INT, CLI_DEST(to), CLI_CLOSED, CLI_UNBOUNDED, 0, 0, .arg = "J",
         .help = "... to minimum J (master equation)"},
        {"kmc", CLI_INT, CLI_DEST(n_kmc), CLI_CLOSED, CLI_CLOSED, 2, 1e8, .arg = "N",
         .help = "with --from/--to: also N kinetic Monte Carlo trajectories\n"
                 "(seed 1), their mean and standard error"},
        {"anneal", CLI_STRING, CLI_DEST(anneal), .arg = "T0,T1,RATE",
         .help = "occupation after a linear cooling from T0 to T1 at RATE"},
        {"anneal-steps", CLI_INT, CLI_DEST(anneal_steps), CLI_CLOSED, CLI_CLOSED, 1, 1e7,
         .arg = "N", .help = "time steps of the cooling (default 400)"},
        {"export-pathsample", CLI_STRING, CLI_DEST(export_dir), .arg = "DIR",
         .help = "write the PATHSAMPLE files, CSV and JSON of the network"},
        CLI_ON("json", json, "one JSON object on stdout"),
        {0},
    };
    int rc = cli_parse(cmd, table, argc, argv, &kinetics_help, &first);
    if (rc != CLI_OK)
        return cli_exit_code(rc);
    if (!cli_given(table, "T")) {
        cli_error(cmd, "--T is needed (see pucker kinetics --help)");
        return CLI_USAGE;
    }
    if ((from >= 0) != (to >= 0)) {
        cli_error(cmd, "--from and --to go together");
        return CLI_USAGE;
    }
    double aT0 = NAN, aT1 = NAN, arate = NAN;
    if (anneal) {
        char tail = 0;
        if (sscanf(anneal, "%lf,%lf,%lf%c", &aT0, &aT1, &arate, &tail) != 3 || !(aT1 > 0.0) ||
            !(aT0 > aT1) || !isfinite(aT0) || !(arate > 0.0) || !isfinite(arate)) {
            cli_error(cmd, "--anneal '%s': expected T0,T1,RATE with T0 > T1 > 0 and RATE > 0",
                      anneal);
            return CLI_USAGE;
        }
    }
    const char *path = argv[first];
    if ((rc = cli_catalog_probe(cmd, path)) != CLI_OK)
        return rc;
    pk_err err = {0, ""};
    pk_network *n = pk_network_open_read(path, &err);
    if (!n) {
        cli_error(cmd, "%s", err.msg);
        return err.code == PK_ENOMEM ? CLI_FAILED : CLI_USAGE;
    }
    size_t nm = pk_network_n_minima(n);
    if (from >= 0 && ((size_t)from >= nm || (size_t)to >= nm)) {
        cli_error(cmd, "--%s %ld: no such minimum (the catalog has %zu, 0..%zu)",
                  (size_t)from >= nm ? "from" : "to", (size_t)from >= nm ? from : to, nm,
                  nm ? nm - 1 : 0);
        pk_network_close(n);
        return CLI_USAGE;
    }
    pk_escape *esc = calloc(nm ? nm : 1, sizeof *esc);
    double *occ = calloc(nm ? nm : 1, sizeof *occ), *boltz = calloc(nm ? nm : 1, sizeof *boltz);
    int has_boltz = 0;
    pk_export_summary xs = {0, 0, 0, 0, 0};
    rc = CLI_FAILED;
    if (!esc || !occ || !boltz) {
        cli_error(cmd, "out of memory");
        goto done;
    }
    if (pk_kinetics_escape(n, T, esc, &err) != PK_OK) {
        cli_error(cmd, "%s", err.msg);
        rc = CLI_USAGE;
        goto done;
    }
    double tau = NAN, kmc = NAN, kmc_se = NAN;
    if (n_kmc && from < 0) {
        cli_error(cmd, "--kmc needs --from and --to");
        rc = CLI_USAGE;
        goto done;
    }
    if (from >= 0) {
        int lr = pk_kinetics_mfpt(n, T, (size_t)from, (size_t)to, &tau, &err);
        if (lr == PK_OK && n_kmc)
            lr = pk_kinetics_kmc(n, T, (size_t)from, (size_t)to, (size_t)n_kmc, 100000000L, 1, &kmc,
                                 &kmc_se, &err);
        if (lr != PK_OK) {
            cli_error(cmd, "%s", err.msg);
            rc = lr == PK_ENOMEM ? CLI_FAILED : CLI_USAGE;
            goto done;
        }
    }
    if (anneal) {
        int lr = pk_kinetics_anneal(n, aT0, aT1, arate, (size_t)anneal_steps, NULL, occ, &err);
        if (lr != PK_OK) {
            cli_error(cmd, "%s", err.msg);
            rc = lr == PK_ENOMEM || lr == PK_ENUMERIC ? CLI_FAILED : CLI_USAGE;
            goto done;
        }
        has_boltz = pk_kinetics_boltzmann(n, aT1, boltz, NULL) == PK_OK;
    }
    if (export_dir) {
        if (mkdir(export_dir, 0777) != 0 && errno != EEXIST) {
            cli_error(cmd, "--export-pathsample '%s': cannot make the directory (%s)", export_dir,
                      strerror(errno));
            goto done;
        }
        int lr = pk_kinetics_export(path, T, export_dir, &xs, &err);
        if (lr != PK_OK) {
            cli_error(cmd, "%s", err.msg);
            rc = lr == PK_EIO || lr == PK_ENOMEM ? CLI_FAILED : CLI_USAGE;
            goto done;
        }
    }
    size_t best = 0;
    for (size_t i = 1; anneal && i < nm; i++)
        if (occ[i] > occ[best])
            best = i;
    if (json) {
        cli_json j;
        cli_json_begin(&j, stdout);
        cli_json_str(&j, "catalog", path);
        cli_json_num(&j, "T", T);
        cli_json_str(&j, "units", "energy k*a0^2, time sqrt(m/k), T k*a0^2/k_B");
        cli_json_int(&j, "n_saddles", (long)pk_network_n_saddles(n));
        cli_json_open(&j, "minima", '[');
        for (size_t i = 0; i < nm; i++) {
            pk_minimum_rec mr;
            pk_network_get_minimum(n, i, &mr, NULL);
            cli_json_open(&j, NULL, '{');
            cli_json_int(&j, "minimum", (long)i);
            cli_json_num(&j, "ln_prod_positive", mr.ln_prod_positive);
            cli_json_int(&j, "n_saddles", (long)esc[i].n_saddles);
            cli_json_num(&j, "lowest_barrier", esc[i].lowest_barrier);
            cli_json_int(&j, "lowest_saddle", esc[i].lowest_saddle);
            cli_json_num(&j, "escape_rate", esc[i].escape_rate);
            cli_json_num(&j, "escape_time", esc[i].escape_time); /* null when none */
            cli_json_close(&j);
        }
        cli_json_close(&j);
        if (from >= 0) {
            cli_json_open(&j, "mfpt", '{');
            cli_json_int(&j, "from", from);
            cli_json_int(&j, "to", to);
            cli_json_num(&j, "time", tau);
            if (n_kmc) {
                cli_json_num(&j, "kmc_time", kmc);
                cli_json_num(&j, "kmc_stderr", kmc_se);
                cli_json_int(&j, "kmc_trajectories", n_kmc);
            }
            cli_json_close(&j);
        }
        if (anneal) {
            cli_json_open(&j, "anneal", '{');
            cli_json_num(&j, "T0", aT0);
            cli_json_num(&j, "T1", aT1);
            cli_json_num(&j, "rate", arate);
            cli_json_num(&j, "time", pk_kinetics_anneal_time(aT0, aT1, arate));
            cli_json_int(&j, "steps", anneal_steps);
            cli_json_int(&j, "most_occupied", (long)best);
            cli_json_nums(&j, "occupation", occ, nm);
            if (has_boltz)
                cli_json_nums(&j, "boltzmann", boltz, nm);
            cli_json_close(&j);
        }
        if (export_dir) {
            cli_json_open(&j, "export", '{');
            cli_json_str(&j, "dir", export_dir);
            cli_json_int(&j, "n_minima", (long)xs.n_minima);
            cli_json_int(&j, "n_ts", (long)xs.n_ts);
            cli_json_int(&j, "n_duplicates", (long)xs.n_duplicates);
            cli_json_int(&j, "n_skipped", (long)xs.n_skipped);
            cli_json_int(&j, "record_doubles", (long)xs.record_doubles);
            cli_json_close(&j);
        }
        rc = cli_json_end(&j);
        goto done;
    }
    printf("%s: %zu saddle rows, %zu minima, T = %g k*a0^2/k_B (time unit sqrt(m/k))\n", path,
           pk_network_n_saddles(n), nm, T);
    printf("%8s %8s %16s %8s %16s\n", "minimum", "saddles", "lowest_barrier", "via", "escape_time");
    for (size_t i = 0; i < nm; i++)
        printf("%8zu %8zu %16.9g %8ld %16.9g\n", i, esc[i].n_saddles, esc[i].lowest_barrier,
               esc[i].lowest_saddle, esc[i].escape_time);
    if (from >= 0)
        printf("mean first-passage time %ld -> %ld: %.9g\n", from, to, tau);
    if (n_kmc)
        printf("kinetic Monte Carlo, %ld trajectories: %.9g +- %.3g\n", n_kmc, kmc, kmc_se);
    if (anneal) {
        printf("anneal %g -> %g at rate %g (time %.6g, %ld steps), from the uniform "
               "occupation:\n",
               aT0, aT1, arate, pk_kinetics_anneal_time(aT0, aT1, arate), anneal_steps);
        printf("%8s %16s %16s\n", "minimum", "occupation", "boltzmann_T1");
        for (size_t i = 0; i < nm; i++)
            printf("%8zu %16.9g %16.9g\n", i, occ[i], has_boltz ? boltz[i] : NAN);
        printf("most occupied at T1: minimum %zu (%.6g)\n", best, occ[best]);
    }
    if (export_dir)
        printf("exported to %s: %zu minima, %zu transition states (%zu duplicates, %zu rows "
               "skipped), %zu doubles per point record\n",
               export_dir, xs.n_minima, xs.n_ts, xs.n_duplicates, xs.n_skipped, xs.record_doubles);
    rc = CLI_OK;
done:
    free(occ);
    free(boltz);
    free(esc);
    pk_network_close(n);
    return rc;
}
