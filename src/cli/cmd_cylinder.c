/* pucker cylinder: bending energy of host-lattice patches rolled into cylinders (Appendix B,
 * Fig. isobend), against the continuum kappa*pi*L_axis/R. */
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "pucker/cylinder.h"

static void cylinder_help(void)
{
    printf("usage: pucker cylinder [--lattice tri|square] [--kind a|b] [--sizes N1,N2,...] "
           "[--json]\n\n"
           "Wrap a periodic patch of the host lattice into a cylinder (circumference along the\n"
           "first cell vector) and compare its bending energy (kt = 1) with the continuum\n"
           "kappa*pi*L_axis/R (Appendix B; 2*pi^2*kappa for a square patch).\n\n"
           "  --lattice tri|square   host lattice (default square)\n"
           "  --kind a|b             square host: (a) short bonds along the axis, cell N x N;\n"
           "                         (b) diagonals along the axis, cell N(a1+a2), N(-a1+a2);\n"
           "                         tri: (a) only, cell N a1 x N(a2 - a1/2)  (default a)\n"
           "  --sizes N1,N2,...      patch sizes (default 8,16,32,64,128)\n"
           "  --json                 JSON instead of CSV\n");
}

int cmd_cylinder(int argc, char **argv)
{
    const char *cmd = "cylinder";
    static const struct option opts[] = {
        {"lattice", required_argument, NULL, 'l'}, {"kind", required_argument, NULL, 'k'},
        {"sizes", required_argument, NULL, 's'},   {"json", no_argument, NULL, 'j'},
        {"help", no_argument, NULL, 'h'},          {NULL, 0, NULL, 0},
    };
    pk_lattice_kind lattice = PK_LATTICE_SQUARE;
    pk_cylinder_kind kind = PK_CYLINDER_A;
    long sizes[64] = {8, 16, 32, 64, 128};
    size_t n_sizes = 5;
    int json = 0;
    pk_err err;
    optind = 1;
    opterr = 0;
    int c;
    while ((c = getopt_long(argc, argv, ":", opts, NULL)) != -1) {
        switch (c) {
        case 'h':
            cylinder_help();
            return CLI_OK;
        case 'l':
            if (pk_lattice_parse(optarg, &lattice, &err) != PK_OK) {
                cli_error(cmd, "--lattice: %s", err.msg);
                return CLI_USAGE;
            }
            break;
        case 'k':
            if (strcmp(optarg, "a") == 0)
                kind = PK_CYLINDER_A;
            else if (strcmp(optarg, "b") == 0)
                kind = PK_CYLINDER_B;
            else {
                cli_error(cmd, "--kind: expected a or b, got '%s'", optarg);
                return CLI_USAGE;
            }
            break;
        case 's': {
            n_sizes = 1;
            for (const char *p = optarg; *p; p++)
                n_sizes += *p == ',';
            if (n_sizes > 64) {
                cli_error(cmd, "--sizes: at most 64 sizes");
                return CLI_USAGE;
            }
            if (cli_parse_longs(cmd, "--sizes", optarg, n_sizes, sizes) != CLI_OK)
                return CLI_USAGE;
            break;
        }
        case 'j':
            json = 1;
            break;
        default:
            cli_option_error(cmd, c, argv[optind - 1]);
            return CLI_USAGE;
        }
    }
    if (optind < argc) {
        cli_error(cmd, "unexpected argument '%s'", argv[optind]);
        return CLI_USAGE;
    }
    cli_json j;
    if (json) {
        cli_json_begin(&j, stdout);
        cli_json_str(&j, "lattice", pk_lattice_name(lattice));
        cli_json_str(&j, "kind", kind == PK_CYLINDER_A ? "a" : "b");
        cli_json_open(&j, "rows", '[');
    } else {
        printf("n,circumference,axis_length,e_bend,e_continuum,ratio\n");
    }
    for (size_t i = 0; i < n_sizes; i++) {
        pk_cylinder cy;
        if (pk_cylinder_bending(lattice, kind, sizes[i], &cy, &err) != PK_OK) {
            cli_error(cmd, "size %ld: %s", sizes[i], err.msg);
            return err.code == PK_EINVAL ? CLI_USAGE : CLI_FAILED;
        }
        if (json) {
            cli_json_open(&j, NULL, '{');
            cli_json_int(&j, "n", sizes[i]);
            cli_json_num(&j, "circumference", cy.circumference);
            cli_json_num(&j, "axis_length", cy.axis_length);
            cli_json_num(&j, "e_bend", cy.e_bend);
            cli_json_num(&j, "e_continuum", cy.e_continuum);
            cli_json_close(&j);
        } else {
            printf("%ld,%.10g,%.10g,%.12g,%.12g,%.10f\n", sizes[i], cy.circumference,
                   cy.axis_length, cy.e_bend, cy.e_continuum, cy.e_bend / cy.e_continuum);
        }
    }
    if (json)
        cli_json_end(&j);
    return CLI_OK;
}
