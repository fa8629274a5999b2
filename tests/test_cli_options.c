/* The CLI's option tables: a value out of range is refused (exit 2) with a message that names the
 * flag, the value and the allowed range; flags that exclude each other are refused naming both;
 * every command answers --help with its usage and its options. */
#include "testutil.h"

#include <stdio.h>
#include <string.h>

static char out[1 << 16];

typedef struct {
    const char *args;
    const char *needles[3]; /* each must appear in the output */
} bad_case;

static void test_ranges_named(void **state)
{
    (void)state;
    /* the FIRE ranges are those pk_relax_opts_check accepts (relax.h): dt >= 0 (0 = auto),
     * dt_max >= 1 (a multiple of dt), 0 < alpha0 < 1, max step > 0 */
    const bad_case cases[] = {
        {"relax --fire-dt-max 0.5", {"--fire-dt-max", "0.5", ">= 1"}},
        {"relax --fire-alpha0 1.5", {"--fire-alpha0", "1.5", "(0, 1)"}},
        {"relax --fire-alpha0 0", {"--fire-alpha0", "got 0", "(0, 1)"}},
        {"relax --fire-max-step 0", {"--fire-max-step", "got 0", "> 0"}},
        {"relax --fire-dt -0.1", {"--fire-dt", "-0.1", ">= 0"}},
        {"relax --fire-ndelay -1", {"--fire-ndelay", "-1", "[0, 1000000]"}},
        {"scan --values 20 --fire-dt-max 0.9", {"--fire-dt-max", "0.9", ">= 1"}},
        {"threshold --fire-alpha0 2", {"--fire-alpha0", "2", "(0, 1)"}},
        {"relax --threads 65", {"--threads", "65", "[1, 64]"}},
        {"threshold --rtol 1", {"--rtol", "1", "(0, 1)"}},
        {"hessian --n-eigen 99", {"--n-eigen", "99", "[0, "}},
        {"structure x.h5 --min-rel 2", {"--min-rel", "2", "[0, 1]"}},
        {"theory --nmax 0", {"--nmax", "0", "[1, 16]"}},
        {"anneal --t0 -1", {"--t0", "-1", ">= 0"}},
        {"scan --param beta --values 1", {"--param", "beta", "gamma, eps, kappa-tilde"}},
        {"enumerate --array 2,2 --catalog x.h5 --method newton", {"--method", "fire, lbfgs"}},
        {"catalog export x.h5 --format xml", {"--format", "xml", "csv, json"}},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        int st = tu_run_cli(cases[i].args, out, sizeof out);
        if (st != 2)
            fail_msg("pucker %s: exit %d, want 2: %s", cases[i].args, st, out);
        for (int k = 0; k < 3 && cases[i].needles[k]; k++)
            if (!strstr(out, cases[i].needles[k]))
                fail_msg("pucker %s: the message lacks '%s': %s", cases[i].args,
                         cases[i].needles[k], out);
        if (!strstr(out, "error"))
            fail_msg("pucker %s: no 'error' in the message: %s", cases[i].args, out);
    }
}

/* gamma = Y*Omega0/kappa sets kappa_tilde at fixed k: given both, one would silently win. */
static void test_gamma_with_kappa_tilde(void **state)
{
    (void)state;
    const char *cases[] = {
        "relax --hex 4 --gamma 20 --kappa-tilde 0.1",
        "relax --hex 4 --kappa-tilde 0.1 --gamma 20",
        "scan --hex 4 --values 20 --gamma 20 --kappa-tilde 0.1",
        "hessian --hex 4 --kappa-tilde 0.1 --gamma 20",
        "threshold --hex 4 --gamma 20 --kappa-tilde 0.1",
        "enumerate --array 2,2 --catalog x.h5 --gamma 20 --kappa-tilde 0.1",
        "patterns --array 2,2 --gamma 20 --kappa-tilde 0.1",
        "anneal --gamma 20 --kt 0.1",
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        int st = tu_run_cli(cases[i], out, sizeof out);
        if (st != 2 || !strstr(out, "--gamma") || !strstr(out, "exclude each other"))
            fail_msg("pucker %s: exit %d (want 2, naming both flags): %s", cases[i], st, out);
    }
    assert_int_equal(tu_run_cli("relax --hex 4 --gamma 20 --kappa-tilde 0.1", out, sizeof out), 2);
    assert_non_null(strstr(out, "--kappa-tilde"));
    /* either one alone is fine */
    assert_int_equal(
        tu_run_cli("relax --hex 4 --kappa-tilde 0.1 --max-evals 10 --quiet", out, sizeof out),
        1); /* 10 evaluations do not converge: a failed run, not bad usage */
}

/* --help of every command: exit 0, its usage line, and options from its table. */
static void test_help_from_tables(void **state)
{
    (void)state;
    const struct {
        const char *cmd;
        const char *flags[3];
    } cases[] = {
        {"relax", {"--fire-dt-max", "--kappa-tilde", "--threads"}},
        {"scan", {"--param", "--with-flat", "--lbfgs-m"}},
        {"hessian", {"--state", "--n-eigen", "--omega0"}},
        {"threshold", {"--scan-R", "--gamma-max", "--max-evals"}},
        {"enumerate", {"--max-impurities", "--resume", "--array"}},
        {"candidates", {"--states", "--own-cells", "--catalog"}},
        {"patterns", {"--enumerate", "--draw", "--hex"}},
        {"profile", {"--dir", "--steps", "--impurity"}},
        {"structure", {"--q-max", "--predict", "--min-rel"}},
        {"render", {"--out", "--view", "--tiles"}},
        {"theory", {"--nmax", "--all-couplings", "--grid"}},
        {"cylinder", {"--kind", "--sizes", "--json"}},
        {"fit", {"--shells", "--csv", "--weight"}},
        {"report", {"--out", "--max-sites", "--json"}},
        {"anneal", {"--schedule", "--t-ratio", "--faces"}},
        {"catalog list", {"--failures"}},
        {"catalog show", {"--record", "--coords"}},
        {"catalog export", {"--format", "--records", "-o, --output"}},
        {"catalog merge", {"--force"}},
        {"demo", {NULL}},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char args[64], usage[64];
        snprintf(args, sizeof args, "%s --help", cases[i].cmd);
        snprintf(usage, sizeof usage, "usage: pucker %s", cases[i].cmd);
        int st = tu_run_cli(args, out, sizeof out);
        if (st != 0 || !strstr(out, usage))
            fail_msg("pucker %s: exit %d, want 0 with '%s': %s", args, st, usage, out);
        for (int k = 0; k < 3 && cases[i].flags[k]; k++)
            if (!strstr(out, cases[i].flags[k]))
                fail_msg("pucker %s: no %s in the help", args, cases[i].flags[k]);
    }
}

/* Options of one command are not options of another. */
static void test_foreign_options(void **state)
{
    (void)state;
    const char *cases[] = {
        "candidates --array 2,2 --catalog x.h5 --max-impurities 3",
        "enumerate --array 2,2 --catalog x.h5 --states ferro",
        "catalog list x.h5 --record",
        "report x.h5 --csv",
        "fit x.h5 --out y.md",
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        int st = tu_run_cli(cases[i], out, sizeof out);
        if (st != 2 || !strstr(out, "unknown option") || !strstr(out, "--help"))
            fail_msg("pucker %s: exit %d, want 2 'unknown option': %s", cases[i], st, out);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_ranges_named),
        cmocka_unit_test(test_gamma_with_kappa_tilde),
        cmocka_unit_test(test_help_from_tables),
        cmocka_unit_test(test_foreign_options),
    };
    return cmocka_run_group_tests_name("cli_options", tests, NULL, NULL);
}
