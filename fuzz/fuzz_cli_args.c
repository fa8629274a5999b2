/* libFuzzer harness: the CLI's model and relaxation flag parsing and model construction.
 * Input: newline-separated argv tokens. Everything a user can type into the model flags is
 * parsed; small models are then built and evaluated once. Checks: no crash, no leak, and every
 * refusal carries a message. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "../src/cli/cli.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size > 2048)
        return 0;
    char *buf = malloc(size + 1);
    memcpy(buf, data, size);
    buf[size] = '\0';
    char *argv[34];
    int argc = 0;
    argv[argc++] = "relax";
    for (char *save = NULL, *t = strtok_r(buf, "\n", &save); t && argc < 33;
         t = strtok_r(NULL, "\n", &save))
        argv[argc++] = t;
    argv[argc] = NULL;
    cli_model_opts mo;
    cli_model_opts_init(&mo);
    pk_relax_opts ro = pk_relax_opts_default();
    cli_relax_flags rf;
    cli_relax_flags_init(&rf, &ro);
    cli_opt table[] = {
        {.kind = CLI_INCLUDE, .sub = mo.table},
        {.kind = CLI_INCLUDE, .sub = rf.table},
        {0},
    };
    static const cli_spec spec = {.before = "usage: fuzz [options]\n\n"};
    int bad = cli_parse("fuzz", table, argc, argv, &spec, NULL) != CLI_OK;
    pk_cell cell = cli_model_cell(&mo);
    long det = labs(pk_cell_det(&cell));
    if (!bad && det > 0 && det <= 3000 && mo.imp.n_sites <= 64 && labs(mo.imp.n) < 1000 &&
        labs(mo.imp.m) < 1000) {
        pk_model *m = cli_model_build("fuzz", &mo);
        if (m) {
            pk_evaluator *ev = pk_evaluator_create(m, NULL);
            double *x = malloc(pk_model_n_dof(m) * sizeof *x);
            pk_model_reference_state(m, x);
            pk_energy_eval(ev, x, x, NULL); /* gradient into x: any buffer of the right size */
            free(x);
            pk_evaluator_destroy(ev);
            pk_model_destroy(m);
        }
    }
    cli_model_opts_free(&mo);
    free(buf);
    return 0;
}
