/* pucker cylinder: bending energy of host-lattice patches rolled into cylinders (Appendix B,
 * Fig. isobend), against the continuum kappa*pi*L_axis/R. */
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "pucker/cylinder.h"

static const cli_spec cylinder_help = {
    .before = "usage: pucker cylinder [--lattice tri|square] [--kind a|b] [--sizes N1,N2,...] "
              "[--json]\n\n"
              "Wrap a periodic patch of the host lattice into a cylinder (circumference along the\n"
              "first cell vector) and compare its bending energy (kt = 1) with the continuum\n"
              "kappa*pi*L_axis/R (Appendix B; 2*pi^2*kappa for a square patch).\n\n"};

static const cli_choice kinds[] = {{"a", PK_CYLINDER_A}, {"b", PK_CYLINDER_B}, {NULL, 0}};

typedef struct {
    long v[64];
    size_t n;
} size_list;

static int parse_sizes(const char *cmd, const cli_opt *o, const char *arg)
{
    size_list *l = o->ctx;
    size_t n = 1;
    for (const char *p = arg; *p; p++)
        n += *p == ',';
    if (n > 64) {
        cli_error(cmd, "--sizes: at most 64 sizes");
        return CLI_USAGE;
    }
    if (cli_parse_longs(cmd, "--sizes", arg, n, l->v) != CLI_OK)
        return CLI_USAGE;
    l->n = n;
    return CLI_OK;
}

int cmd_cylinder(int argc, char **argv)
{
    const char *cmd = "cylinder";
    pk_lattice_kind lattice = PK_LATTICE_SQUARE;
    pk_cylinder_kind kind = PK_CYLINDER_A;
    size_list sz = {{8, 16, 32, 64, 128}, 5};
    int json = 0;
    pk_err err;
    cli_opt table[] = {
        {"lattice", CLI_CUSTOM, CLI_DEST(lattice), .parse = cli_opt_lattice, .arg = "tri|square",
         .help = "host lattice (default square)"},
        {"kind", CLI_ENUM, CLI_DEST(kind), .choices = kinds, .arg = "a|b",
         .help = "square host: (a) short bonds along the axis, cell N x N;\n"
                 "(b) diagonals along the axis, cell N(a1+a2), N(-a1+a2);\n"
                 "tri: (a) only, cell N a1 x N(a2 - a1/2)  (default a)"},
        {"sizes", CLI_CUSTOM, .parse = parse_sizes, .ctx = &sz, .arg = "N1,N2,...",
         .help = "patch sizes (default 8,16,32,64,128)"},
        CLI_ON("json", json, "JSON instead of CSV"),
        {0},
    };
    int rc = cli_parse(cmd, table, argc, argv, &cylinder_help, NULL);
    if (rc != CLI_OK)
        return cli_exit_code(rc);
    const long *sizes = sz.v;
    size_t n_sizes = sz.n;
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
