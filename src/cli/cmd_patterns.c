/* pucker patterns: the spin patterns of an impurity array (paper Sec. IV, Appendix C). Lists the
 * named candidate states for the model's lattice, array and cell (whether and how each fits,
 * its own period cell, its shell correlations), draws them, and with --enumerate counts (and
 * --list prints) every inequivalent periodic pattern up to M impurities per cell. */
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cli.h"
#include "pucker/supercell.h"

static const cli_spec patterns_help = {
    .before =
        "usage: pucker patterns [model flags] [options]\n\n"
        "Spin patterns of the impurity superlattice (docs/spins.md). Lists the named candidate\n"
        "states of the lattice (tri: the seven J1-J3 ground states; square: six), whether each\n"
        "fits the cell and in which orientation, its own period cell, and its shell\n"
        "correlations (c1, c2, c3, ...). Only --lattice, --array/--single and the cell "
        "matter.\n\n"};

typedef struct {
    const pk_spin_state *st;
    int fits;
    size_t i_op;
    pk_hnf period; /* where the drawing comes from: the model cell or the state's own */
    signed char *spins;
    double corr[PK_MAX_SHELLS];
    pk_cell own;
    char key[PK_ENUM_KEY_CAP + 80];
    char why[256];
} state_report;

static void op_name(const pk_sl_op *g, char *buf, size_t cap)
{
    if (!g->is_mirror && g->angle == 0)
        snprintf(buf, cap, "identity");
    else if (!g->is_mirror)
        snprintf(buf, cap, "rotated %d deg", g->angle);
    else
        snprintf(buf, cap, "mirrored at %d deg", g->angle);
}

/* Top-down picture of a periodic pattern on supercell h: rows v from the top, b1 horizontal;
 * on the triangular lattice row v is shifted by half a spacing per row (x = u + v/2). */
static void draw(FILE *f, pk_lattice_kind kind, pk_hnf h, const signed char *s)
{
    enum { W = 16, H = 8 };
    for (int v = H - 1; v >= 0; v--) {
        char line[2 * W + 1];
        int len = 0;
        for (int col = 0; col < 2 * W; col++) {
            /* triangular: the sites of row v sit at columns 2u + v; square: at 2u */
            int d = kind == PK_LATTICE_TRI ? col - v : col;
            if (d % 2 != 0) {
                line[len++] = ' ';
                continue;
            }
            signed char x = s[pk_hnf_index(h, d / 2, v)];
            line[len++] = x > 0 ? '+' : x < 0 ? '-' : '0';
        }
        while (len > 0 && line[len - 1] == ' ')
            len--;
        line[len] = '\0';
        fprintf(f, "    %s\n", line);
    }
}

static int report_states(const char *cmd, const pk_model *m, const pk_superlattice *sl, pk_hnf cell,
                         int n_shells, state_report *rep, size_t n_states)
{
    size_t ni = pk_model_n_impurities(m);
    for (size_t i = 0; i < n_states; i++) {
        state_report *r = &rep[i];
        r->st = pk_spins_state(sl->kind, i);
        r->spins = malloc(ni > 64 ? ni : 64);
        if (!r->spins) {
            cli_error(cmd, "out of memory");
            return CLI_FAILED;
        }
        pk_err err;
        pk_spins_state_cell(r->st, sl->n, sl->m, &r->own, NULL);
        if (pk_spins_state_fill(m, r->st, r->spins, &r->i_op, &err) == PK_OK) {
            r->fits = 1;
            r->period = cell;
            pk_spins_shell_corr(m, r->spins, n_shells, r->corr, NULL);
        } else {
            r->fits = 0;
            snprintf(r->why, sizeof r->why, "%s", err.msg);
            r->period = pk_spins_state_period(r->st, r->spins);
            pk_pattern_shell_corr(sl->kind, r->period, r->spins, n_shells, r->corr, NULL);
        }
        if (pk_pattern_canonical(sl, r->period, r->spins, NULL, NULL, r->key, sizeof r->key,
                                 &err) != PK_OK) {
            cli_error(cmd, "%s", err.msg);
            return CLI_FAILED;
        }
    }
    return CLI_OK;
}

static void print_states(const pk_model *m, const pk_superlattice *sl, pk_hnf cell, int n_shells,
                         const state_report *rep, size_t n_states, int do_draw)
{
    pk_cell c = pk_mesh_cell(pk_model_mesh(m));
    size_t ni = pk_model_n_impurities(m);
    printf("%s host, (%ld,%ld) impurity superlattice: point group %s (%zu operations)\n",
           pk_lattice_name(sl->kind), sl->n, sl->m, sl->group, sl->n_ops);
    printf("cell (%ld,%ld;%ld,%ld): supercell HNF (%ld,%ld;0,%ld) of the superlattice, %zu "
           "impurities\n\n",
           c.a11, c.a12, c.a21, c.a22, cell.p, cell.q, cell.r, ni);
    printf("%-24s %3s %3s  %-22s", "state", "N", "k", "fits this cell");
    for (int s = 1; s <= n_shells; s++)
        printf("   c%d  ", s);
    printf("  own cell (--cell)     key\n");
    for (size_t i = 0; i < n_states; i++) {
        const state_report *r = &rep[i];
        signed char tmp[64];
        pk_hnf per = pk_spins_state_period(r->st, tmp);
        char how[48] = "no";
        if (r->fits) {
            char on[32];
            op_name(&sl->lattice_ops[r->i_op], on, sizeof on);
            snprintf(how, sizeof how, "yes, %s", on);
        }
        printf("%-24s %3ld %3ld  %-22s", r->st->name, per.p * per.r, pk_spins_state_min_k(r->st),
               how);
        for (int s = 0; s < n_shells; s++)
            printf(" %+6.3f", r->corr[s]);
        char own[48];
        snprintf(own, sizeof own, "%ld,%ld,%ld,%ld", r->own.a11, r->own.a12, r->own.a21,
                 r->own.a22);
        printf("  %-20s  %s\n", own, r->key);
    }
    printf("\nN: impurities in the state's period cell; k: it fits a k x k supercell when k is a\n"
           "multiple of this; correlations on this cell where the state fits, else in its own.\n");
    for (size_t i = 0; i < n_states; i++)
        if (rep[i].fits && ni <= 64) {
            char *p = malloc(ni + 1);
            if (!p)
                break;
            pk_spins_format(rep[i].spins, ni, p);
            printf("  %-24s --pattern %s\n", rep[i].st->name, p);
            free(p);
        }
    if (!do_draw)
        return;
    for (size_t i = 0; i < n_states; i++) {
        printf("\n%s: %s%s\n", rep[i].st->name, rep[i].st->description,
               rep[i].fits ? "" : " (in its own cell: it does not fit this one)");
        draw(stdout, sl->kind, rep[i].period, rep[i].spins);
    }
}

static void json_cell(cli_json *j, const char *key, pk_cell c)
{
    cli_json_open(j, key, '[');
    cli_json_elem_int(j, c.a11);
    cli_json_elem_int(j, c.a12);
    cli_json_elem_int(j, c.a21);
    cli_json_elem_int(j, c.a22);
    cli_json_close(j);
}

static void json_hnf(cli_json *j, const char *key, pk_hnf h)
{
    cli_json_open(j, key, '[');
    cli_json_elem_int(j, h.p);
    cli_json_elem_int(j, h.q);
    cli_json_elem_int(j, h.r);
    cli_json_close(j);
}

static void json_corr(cli_json *j, const char *key, const double *c, int n)
{
    cli_json_open(j, key, '[');
    for (int s = 0; s < n; s++)
        cli_json_elem_num(j, c[s]);
    cli_json_close(j);
}

static int enumerate(const char *cmd, const pk_superlattice *sl, size_t max_n, pk_enum **out,
                     double *seconds)
{
    pk_err err;
    clock_t t0 = clock();
    *out = pk_enum_create(sl, max_n, &err);
    *seconds = (double)(clock() - t0) / CLOCKS_PER_SEC;
    if (!*out) {
        cli_error(cmd, "%s", err.msg);
        return CLI_FAILED;
    }
    return CLI_OK;
}

static void print_enum(const pk_superlattice *sl, const pk_enum *e, int list, int n_shells,
                       double seconds)
{
    size_t max_n = pk_enum_max_sites(e), cum = 0;
    printf(
        "\nenumeration up to %zu impurities per cell (group %s x translations x flip), %.2f s:\n",
        max_n, sl->group, seconds);
    printf("%4s %10s %12s %14s %14s %10s %12s\n", "N", "supercells", "inequivalent", "colourings",
           "primitive", "unique", "cumulative");
    for (size_t n = 1; n <= max_n; n++) {
        pk_enum_count k = pk_enum_counts(e, n);
        cum += k.n_unique;
        printf("%4zu %10zu %12zu %14llu %14llu %10zu %12zu\n", n, k.n_hnf, k.n_hnf_unique,
               (unsigned long long)k.n_colourings, (unsigned long long)k.n_primitive, k.n_unique,
               cum);
    }
    printf("colourings: all (supercell, +-1 colouring) pairs; primitive: those whose period is "
           "the supercell;\nunique: inequivalent primitive patterns, each at its minimal "
           "supercell.\n");
    if (!list)
        return;
    printf("\n%4s  %-32s %-20s %12s", "N", "key", "cell (--cell)", "multiplicity");
    for (int s = 1; s <= n_shells; s++)
        printf("   c%d  ", s);
    printf("\n");
    for (size_t i = 0; i < pk_enum_n_patterns(e); i++) {
        const pk_pattern *p = pk_enum_pattern(e, i);
        double c[PK_MAX_SHELLS];
        pk_pattern_shell_corr(sl->kind, p->hnf, p->spins, n_shells, c, NULL);
        char cs[48];
        snprintf(cs, sizeof cs, "%ld,%ld,%ld,%ld", p->cell.a11, p->cell.a12, p->cell.a21,
                 p->cell.a22);
        printf("%4zu  %-32s %-20s %12llu", p->n_sites, p->key, cs,
               (unsigned long long)p->multiplicity);
        for (int s = 0; s < n_shells; s++)
            printf(" %+6.3f", c[s]);
        printf("\n");
    }
}

static void print_json(const pk_model *m, const pk_superlattice *sl, pk_hnf cell, int n_shells,
                       const state_report *rep, size_t n_states, const pk_enum *e, int list,
                       double seconds)
{
    cli_json j;
    cli_json_begin(&j, stdout);
    cli_json_str(&j, "lattice", pk_lattice_name(sl->kind));
    cli_json_ints(&j, "array", (long[]){sl->n, sl->m}, 2);
    cli_json_str(&j, "group", sl->group);
    cli_json_int(&j, "n_ops", (long)sl->n_ops);
    json_cell(&j, "cell", pk_mesh_cell(pk_model_mesh(m)));
    json_hnf(&j, "cell_hnf", cell);
    cli_json_int(&j, "n_impurities", (long)pk_model_n_impurities(m));
    cli_json_open(&j, "states", '[');
    for (size_t i = 0; i < n_states; i++) {
        const state_report *r = &rep[i];
        signed char tmp[64];
        pk_hnf per = pk_spins_state_period(r->st, tmp);
        cli_json_open(&j, NULL, '{');
        cli_json_str(&j, "name", r->st->name);
        cli_json_str(&j, "description", r->st->description);
        cli_json_int(&j, "n_sites", per.p * per.r);
        cli_json_int(&j, "min_k", pk_spins_state_min_k(r->st));
        cli_json_bool(&j, "fits", r->fits);
        if (r->fits) {
            char on[32];
            op_name(&sl->lattice_ops[r->i_op], on, sizeof on);
            cli_json_str(&j, "orientation", on);
            size_t ni = pk_model_n_impurities(m);
            char *p = malloc(ni + 1);
            if (p) {
                pk_spins_format(r->spins, ni, p);
                cli_json_str(&j, "pattern", p);
                free(p);
            }
        } else {
            cli_json_str(&j, "reason", r->why);
        }
        json_corr(&j, "corr", r->corr, n_shells);
        json_corr(&j, "table_corr", r->st->corr, 3);
        json_cell(&j, "own_cell", r->own);
        cli_json_str(&j, "key", r->key);
        cli_json_close(&j);
    }
    cli_json_close(&j);
    if (e) {
        cli_json_open(&j, "enumeration", '{');
        cli_json_int(&j, "max_sites", (long)pk_enum_max_sites(e));
        cli_json_num(&j, "seconds", seconds);
        cli_json_open(&j, "counts", '[');
        for (size_t n = 1; n <= pk_enum_max_sites(e); n++) {
            pk_enum_count k = pk_enum_counts(e, n);
            cli_json_open(&j, NULL, '{');
            cli_json_int(&j, "n_sites", (long)n);
            cli_json_int(&j, "supercells", (long)k.n_hnf);
            cli_json_int(&j, "supercells_inequivalent", (long)k.n_hnf_unique);
            cli_json_num(&j, "colourings", (double)k.n_colourings);
            cli_json_num(&j, "primitive", (double)k.n_primitive);
            cli_json_int(&j, "unique", (long)k.n_unique);
            cli_json_close(&j);
        }
        cli_json_close(&j);
        if (list) {
            cli_json_open(&j, "patterns", '[');
            for (size_t i = 0; i < pk_enum_n_patterns(e); i++) {
                const pk_pattern *p = pk_enum_pattern(e, i);
                double c[PK_MAX_SHELLS];
                pk_pattern_shell_corr(sl->kind, p->hnf, p->spins, n_shells, c, NULL);
                cli_json_open(&j, NULL, '{');
                cli_json_int(&j, "n_sites", (long)p->n_sites);
                cli_json_str(&j, "key", p->key);
                json_hnf(&j, "hnf", p->hnf);
                json_cell(&j, "cell", p->cell);
                cli_json_num(&j, "multiplicity", (double)p->multiplicity);
                json_corr(&j, "corr", c, n_shells);
                cli_json_close(&j);
            }
            cli_json_close(&j);
        }
        cli_json_close(&j);
    }
    cli_json_end(&j);
}

int cmd_patterns(int argc, char **argv)
{
    const char *cmd = "patterns";
    cli_model_opts mo;
    cli_model_opts_init(&mo);
    long max_n = 0, n_shells = 3;
    int list = 0, json = 0, do_draw = 0, rc = CLI_USAGE;
    pk_model *m = NULL;
    pk_enum *e = NULL;
    state_report rep[16];
    size_t n_states = 0;
    memset(rep, 0, sizeof rep);
    cli_opt table[] = {
        {.kind = CLI_INCLUDE, .sub = mo.table},
        {.kind = CLI_SECTION, .help = "Options:"},
        {"enumerate", CLI_INT, CLI_DEST(max_n), CLI_CLOSED, CLI_CLOSED, 1, PK_ENUM_MAX_SITES,
         .arg = "M",
         .help =
             "count the inequivalent periodic patterns with 1..M impurities\n"
             "per cell (M <= " CLI_STR(PK_ENUM_MAX_SITES) "), before and after symmetry reduction"},
        CLI_ON("list", list,
               "with --enumerate: print every pattern (cell, key, multiplicity,\n"
               "correlations)"),
        CLI_ON("draw", do_draw,
               "top-down pictures of the named states ('+' up, '-' down),\n"
               "b1 drawn horizontal, as laid on the cell (or in their own cell)"),
        {"shells", CLI_INT, CLI_DEST(n_shells), CLI_CLOSED, CLI_CLOSED, 1, PK_MAX_SHELLS,
         .arg = "S",
         .help = "shell correlations to print (1.." CLI_STR(PK_MAX_SHELLS) ", default 3)"},
        CLI_ON("json", json, "one JSON object on stdout"),
        {0},
    };
    if ((rc = cli_parse(cmd, table, argc, argv, &patterns_help, NULL)) != CLI_OK) {
        rc = cli_exit_code(rc);
        goto done;
    }
    rc = CLI_USAGE;
    if (list && !max_n) {
        cli_error(cmd, "--list needs --enumerate M");
        goto done;
    }
    m = cli_model_build(cmd, &mo);
    if (!m)
        goto done;
    pk_superlattice sl;
    pk_hnf cell;
    pk_err err;
    if (pk_superlattice_of_model(m, &sl, &cell, &err) != PK_OK) {
        cli_error(cmd, "%s", err.msg);
        goto done;
    }
    n_states = pk_spins_n_states(sl.kind);
    if ((rc = report_states(cmd, m, &sl, cell, (int)n_shells, rep, n_states)) != CLI_OK)
        goto done;
    double seconds = 0.0;
    if (max_n && (rc = enumerate(cmd, &sl, (size_t)max_n, &e, &seconds)) != CLI_OK)
        goto done;
    if (json) {
        print_json(m, &sl, cell, (int)n_shells, rep, n_states, e, list, seconds);
    } else {
        print_states(m, &sl, cell, (int)n_shells, rep, n_states, do_draw);
        if (e)
            print_enum(&sl, e, list, (int)n_shells, seconds);
    }
    rc = CLI_OK;
done:
    for (size_t i = 0; i < n_states; i++)
        free(rep[i].spins);
    pk_enum_destroy(e);
    pk_model_destroy(m);
    cli_model_opts_free(&mo);
    return rc;
}
