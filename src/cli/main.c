/* pucker: command-line entry point; dispatches to one subcommand per file (cmd_*.c). */
#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>

#include "cli.h"

typedef struct {
    const char *name;
    cli_command_fn fn;
    const char *summary;
} command;

static const command commands[] = {
    {"catalog", cmd_catalog, "list, show, export and merge catalogs of minima (HDF5)"},
    {"anneal", cmd_anneal, "free-boundary sheet: simulated annealing to the cap (Fig. cappbc(a))"},
    {"candidates", cmd_candidates, "relax the named candidate states into a catalog"},
    {"cylinder", cmd_cylinder, "bending energy of lattice cylinders vs the continuum (App. B)"},
    {"connect", cmd_connect, "saddles of the single spin flips of a catalog's minima (network)"},
    {"demo", cmd_demo, "the main job on a sensible default (single impurity, (4,4) array)"},
    {"enumerate", cmd_enumerate, "relax every inequivalent pattern up to M impurities per cell"},
    {"export", cmd_export, "a state or catalog minima as XYZ (ASE, OVITO), VTP (ParaView), CSV"},
    {"fit", cmd_fit, "fit pairwise Ising couplings J1..Jn to a catalog's minima"},
    {"hessian", cmd_hessian,
     "prove a state is a local minimum (CHOLMOD), saddle index, soft modes"},
    {"kinetics", cmd_kinetics, "HTST rates of a catalog's network: barriers, escape times, MFPT"},
    {"landscape", cmd_landscape, "disconnectivity graph of a catalog's network (SVG)"},
    {"path", cmd_path, "minimum-energy path and proved saddle between two minima (CI-NEB)"},
    {"patterns", cmd_patterns, "named spin states of an array, symmetry-reduced enumeration"},
    {"profile", cmd_profile, "node heights along a lattice line through an impurity"},
    {"relax", cmd_relax, "relax one state (FIRE or L-BFGS) and report it"},
    {"render", cmd_render, "draw a saved state: top-down impurity map or perspective view"},
    {"report", cmd_report, "Markdown/JSON report of a catalog: minima, couplings, ground state"},
    {"saddle", cmd_saddle, "index-1 saddle of a spin flip from a minimum (min-mode following)"},
    {"search", cmd_search, "basin hopping for the lowest relaxed state of a large cell"},
    {"scan", cmd_scan, "relax at a range of gamma (or eps) values, one row per point"},
    {"structure", cmd_structure, "scattering intensity I(q) of a saved state (Eq. verify)"},
    {"threshold", cmd_threshold,
     "buckling threshold gamma_c: linear stability, patterns, 1/R scan"},
    {"theory", cmd_theory, "continuum Fourier theory: gamma_c vs truncation, extrapolated"},
};

static void usage(FILE *f)
{
    fprintf(f, "usage: pucker <command> [options]   (pucker <command> --help for details)\n\n"
               "pucker explores the energy landscape of elastic membranes carrying periodic\n"
               "arrays of dilational impurities (Plummer & Nelson's model).\n\ncommands:\n");
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        fprintf(f, "  %-12s %s\n", commands[i].name, commands[i].summary);
    fprintf(f, "\nexit status: 0 success, 1 a run failed, 2 bad usage or input\n");
}

int main(int argc, char **argv)
{
    /* a file-size limit (ulimit -f) makes write() fail with EFBIG, which the library reports
     * (exit 1, temporaries removed), instead of killing the process with SIGXFSZ */
    signal(SIGXFSZ, SIG_IGN);
    if (argc < 2) {
        usage(stderr);
        return CLI_USAGE;
    }
    if (strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0 ||
        strcmp(argv[1], "help") == 0) {
        usage(stdout);
        return CLI_OK;
    }
    if (strcmp(argv[1], "--version") == 0) {
        printf("pucker %s\n", PUCKER_VERSION);
        return CLI_OK;
    }
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        if (strcmp(argv[1], commands[i].name) == 0) {
            int rc = commands[i].fn(argc - 1, argv + 1);
            /* results go to stdout through its buffer: a full disk shows only when it is
             * flushed, and a run whose results were lost is a failed run (exit 1) */
            errno = 0;
            if ((fflush(stdout) != 0 || ferror(stdout)) && rc == CLI_OK) {
                cli_error(commands[i].name, "cannot write the results to standard output (%s)",
                          errno ? strerror(errno) : "write error");
                rc = CLI_FAILED;
            }
            return rc;
        }
    fprintf(stderr, "pucker: error: unknown command '%s'\n", argv[1]);
    usage(stderr);
    return CLI_USAGE;
}
