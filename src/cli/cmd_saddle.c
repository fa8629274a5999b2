/* pucker saddle: the index-1 saddle that flips chosen impurities of a minimum, by min-mode
 * following from a displacement (landscape.h), refined by Newton and proved; the two minima it
 * joins, barriers both ways, HTST log-products, --json (jansson) and --save-path. */
#include <jansson.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "pucker/landscape.h"
#include "pucker/store.h"

static const cli_spec saddle_help = {
    .before = "usage: pucker saddle [model flags] --pattern P [--flip i[,j...]] [options]\n\n"
              "From a minimum, start flipping the chosen impurities (their neighbourhood's\n"
              "heights scaled towards the flat state), follow the lowest Hessian mode up to a\n"
              "saddle, refine it by Newton steps with the exact Hessian and prove that it has\n"
              "exactly one negative eigenvalue; then descend along -/+ that mode to the two\n"
              "minima it joins (docs/landscape.md).\n\n",
    .after =
        "\nExit status: 0 every run found a proved index-1 saddle, 1 a search failed or found\n"
        "another index (reported), 2 bad usage or input (no file written).\n"};

/* "i,j,k" -> list of distinct indices < n_imp (checked by the library too; here for the flag). */
static int parse_flips(const char *cmd, const char *s, size_t n_imp, size_t *out, size_t *n_out)
{
    size_t k = 0;
    const char *p = s;
    while (*p) {
        char *end;
        long v = strtol(p, &end, 10);
        if (end == p || (*end != ',' && *end != '\0') || v < 0) {
            cli_error(cmd, "--flip: '%s' is not a list of impurity indices i[,j...]", s);
            return CLI_USAGE;
        }
        if ((size_t)v >= n_imp) {
            cli_error(cmd,
                      "--flip: impurity %ld does not exist (the model has %zu impurities, "
                      "0..%zu)",
                      v, n_imp, n_imp - 1);
            return CLI_USAGE;
        }
        for (size_t i = 0; i < k; i++)
            if (out[i] == (size_t)v) {
                cli_error(cmd, "--flip: impurity %ld is given twice", v);
                return CLI_USAGE;
            }
        if (k >= n_imp) {
            cli_error(cmd, "--flip: more indices than impurities");
            return CLI_USAGE;
        }
        out[k++] = (size_t)v;
        p = *end ? end + 1 : end;
    }
    if (k == 0) {
        cli_error(cmd, "--flip: no impurity given");
        return CLI_USAGE;
    }
    *n_out = k;
    return CLI_OK;
}

static char *fmt_signs(const signed char *s, size_t n)
{
    char *o = malloc(n + 1);
    if (o)
        pk_spins_format(s, n, o);
    return o;
}

static json_t *run_json(const pk_saddle_result *r, const size_t *flips, size_t n_flips, size_t ni,
                        pk_saddle_climb climb)
{
    json_t *o = json_object();
    json_t *fl = json_array();
    for (size_t i = 0; i < n_flips; i++)
        json_array_append_new(fl, json_integer((json_int_t)flips[i]));
    json_object_set_new(o, "flip", fl);
    json_object_set_new(o, "status", json_string(pk_landscape_status_name(r->status)));
    char *ps = fmt_signs(r->spins_start, ni), *pm = fmt_signs(r->spins_minus, ni),
         *pp = fmt_signs(r->spins_plus, ni), *md = fmt_signs(r->mode_signs, ni);
    int found = r->status == PK_LANDSCAPE_SADDLE;
    const char *pf = ps, *pt = NULL;
    if (found) {
        if (r->minus_is_start && !r->plus_is_start)
            pt = pp;
        else if (r->plus_is_start && !r->minus_is_start)
            pt = pm;
        else
            pf = pm, pt = pp;
    }
    json_object_set_new(o, "pattern_start", json_string(ps ? ps : ""));
    json_object_set_new(o, "pattern_from", json_string(pf ? pf : ""));
    json_object_set_new(o, "pattern_to", pt ? json_string(pt) : json_null());
    json_object_set_new(o, "energy_saddle", cli_json_number(r->saddle.energy));
    json_object_set_new(o, "energy_from", cli_json_number(r->energy_from));
    json_object_set_new(o, "energy_to", cli_json_number(r->energy_to));
    json_object_set_new(o, "barrier_forward", cli_json_number(r->barrier_forward));
    json_object_set_new(o, "barrier_backward", cli_json_number(r->barrier_backward));
    json_object_set_new(o, "index",
                        r->saddle.index >= 0 ? json_integer(r->saddle.index) : json_null());
    json_object_set_new(o, "index_exact", json_boolean(r->saddle.index_exact));
    json_object_set_new(o, "lowest_eigenvalue", cli_json_number(r->saddle.lowest_eigenvalue));
    json_object_set_new(o, "lowest_mode_signs", json_string(md ? md : ""));
    json_object_set_new(o, "max_grad", cli_json_number(r->saddle.max_grad));
    json_object_set_new(o, "ln_prod_positive_saddle", cli_json_number(r->saddle.ln_prod_positive));
    json_object_set_new(o, "ln_prod_positive_from",
                        cli_json_number(found && !r->minus_is_start && !r->plus_is_start
                                            ? r->minus.ln_prod_positive
                                            : r->start.ln_prod_positive));
    json_object_set_new(
        o, "ln_prod_positive_to",
        cli_json_number(!found                                   ? NAN
                        : r->minus_is_start && !r->plus_is_start ? r->plus.ln_prod_positive
                        : r->plus_is_start && !r->minus_is_start ? r->minus.ln_prod_positive
                                                                 : r->plus.ln_prod_positive));
    json_object_set_new(o, "saddle", cli_landscape_point_json(&r->saddle));
    json_object_set_new(o, "minimum_start", cli_landscape_point_json(&r->start));
    if (found) {
        json_t *mm = cli_landscape_point_json(&r->minus), *mp = cli_landscape_point_json(&r->plus);
        json_object_set_new(mm, "pattern", json_string(pm ? pm : ""));
        json_object_set_new(mm, "converged", json_boolean(r->minus_converged));
        json_object_set_new(mm, "is_start", json_boolean(r->minus_is_start));
        json_object_set_new(mp, "pattern", json_string(pp ? pp : ""));
        json_object_set_new(mp, "converged", json_boolean(r->plus_converged));
        json_object_set_new(mp, "is_start", json_boolean(r->plus_is_start));
        json_object_set_new(o, "minimum_minus", mm);
        json_object_set_new(o, "minimum_plus", mp);
    }
    json_object_set_new(o, "escaped_index", json_integer(r->escaped_index));
    json_object_set_new(o, "escaped_energy", cli_json_number(r->escaped_energy));
    json_object_set_new(o, "follow_converged", json_boolean(r->follow_converged));
    json_object_set_new(o, "follow_iterations", json_integer(r->follow_iterations));
    json_object_set_new(o, "newton_iterations", json_integer(r->newton_iterations));
    json_object_set_new(o, "ef_iterations", json_integer(r->ef_iterations));
    json_object_set_new(o, "climb", json_string(pk_saddle_climb_name(climb)));
    json_object_set_new(o, "stalled", json_boolean(r->stalled));
    json_object_set_new(o, "lanczos_runs", json_integer(r->lanczos_runs));
    json_object_set_new(o, "hv_products", json_integer(r->hv_products));
    json_object_set_new(o, "evaluations", json_integer(r->evaluations));
    json_object_set_new(o, "factorizations", json_integer(r->factorizations));
    json_object_set_new(o, "seconds", cli_json_number(r->seconds));
    free(ps);
    free(pm);
    free(pp);
    free(md);
    return o;
}

static void run_print(const pk_saddle_result *r, const size_t *flips, size_t n_flips, size_t ni,
                      pk_saddle_climb climb)
{
    char *ps = fmt_signs(r->spins_start, ni), *pm = fmt_signs(r->spins_minus, ni),
         *pp = fmt_signs(r->spins_plus, ni), *md = fmt_signs(r->mode_signs, ni);
    printf("flip");
    for (size_t i = 0; i < n_flips; i++)
        printf("%s%zu", i ? "," : " ", flips[i]);
    printf(" of %s: %s; energy %.15g, max |grad| %.3g (%ld following steps, %d Newton)\n",
           ps ? ps : "", pk_landscape_status_name(r->status), r->saddle.energy, r->saddle.max_grad,
           r->follow_iterations, r->newton_iterations);
    printf("  index %ld (%s), lowest eigenvalue %.10g, mode signs %s\n", r->saddle.index,
           r->saddle.index_exact ? "exact inertia count" : "not proved",
           r->saddle.lowest_eigenvalue, md ? md : "");
    printf("  climb %s: %ld Lanczos runs, %ld Hessian-vector products%s\n",
           pk_saddle_climb_name(climb), r->lanczos_runs, r->hv_products,
           r->stalled ? "; abandoned by the stall test (--stall-steps)" : "");
    if (r->ef_iterations)
        printf("  Newton stalled: %d eigenvector-following steps\n", r->ef_iterations);
    if (r->escaped_index)
        printf("  escaped from a stationary point of index %ld (E %.15g) along its softest "
               "negative mode\n",
               r->escaped_index, r->escaped_energy);
    if (r->status == PK_LANDSCAPE_SADDLE)
        printf("  joins %s (E %.15g%s) and %s (E %.15g%s)\n", pm ? pm : "", r->minus.energy,
               r->minus_is_start ? ", the start" : "", pp ? pp : "", r->plus.energy,
               r->plus_is_start ? ", the start" : "");
    printf("  barrier forward %.15g, backward %.15g; %ld evaluations, %ld factorisations, "
           "%.3f s\n",
           r->barrier_forward, r->barrier_backward, r->evaluations, r->factorizations, r->seconds);
    free(ps);
    free(pm);
    free(pp);
    free(md);
}

static int save_states(const char *cmd, const char *base, const pk_model *m, const pk_saddle *s,
                       cli_progress *pg)
{
    static const char *const tags[3] = {"minus", "saddle", "plus"};
    size_t stem = strlen(base) - 3;
    for (int w = -1; w <= 1; w++) {
        const double *x = pk_saddle_state(s, w);
        if (!x)
            continue;
        char *name = malloc(stem + 16);
        if (!name)
            return CLI_FAILED;
        sprintf(name, "%.*s.%s.h5", (int)stem, base, tags[w + 1]);
        pk_state_info info = pk_state_info_default();
        snprintf(info.method, sizeof info.method, "%s", w == 0 ? "saddle" : "newton");
        pk_err err = {0, ""};
        int rc = pk_state_save(name, m, x, &info, &err);
        if (rc != PK_OK) {
            cli_error(cmd, "--save-path %s: %s", name, err.msg);
            free(name);
            return CLI_FAILED;
        }
        cli_progress_info(pg, "wrote %s", name);
        free(name);
    }
    return CLI_OK;
}

static int saddle_main(int argc, char **argv, cli_progress *pg)
{
    const char *cmd = "saddle";
    cli_model_opts mo;
    cli_model_opts_init(&mo);
    pk_saddle_opts so = pk_saddle_opts_default();
    const char *pattern = "up", *flip = NULL;
    double dz = 0.1;
    static const cli_choice climbs[] = {{"every", PK_SADDLE_CLIMB_EVERY},
                                        {"lazy", PK_SADDLE_CLIMB_LAZY},
                                        {"precond", PK_SADDLE_CLIMB_PRECOND},
                                        {NULL, 0}};
    int rc = CLI_USAGE;
    cli_landscape_out out;
    cli_landscape_out_init(&out, pg, &so.threads,
                           "one JSON object on stdout (several flips: the lowest barrier\n"
                           "at the top level, every run under \"saddles\")",
                           "the saddle as FILE.saddle.h5, the minima as FILE.minus.h5\n"
                           "and FILE.plus.h5 (one flip only)");
    pk_model *m = NULL;
    pk_saddle *s = NULL;
    double *x = NULL;
    size_t *flips = NULL, *runs = NULL;
    signed char *sp = NULL;
    char *key = NULL;
    char **keys = NULL;
    size_t n_keys = 0;
    json_t *arr = NULL;
    cli_opt table[] = {
        {.kind = CLI_INCLUDE, .sub = mo.table},
        {.kind = CLI_SECTION, .help = "Start:"},
        {"pattern", CLI_STRING, CLI_DEST(pattern), .arg = "P",
         .help = "a pattern, named state, up|down, or a state file FILE.h5\n"
                 "(relaxed here by FIRE, then Newton; default up)"},
        {"dz", CLI_DOUBLE, CLI_DEST(dz), .arg = "D",
         .help = "initial height of the impurities of a pattern (default 0.1)"},
        {"flip", CLI_STRING, CLI_DEST(flip), .arg = "i[,j...]",
         .help = "impurities to flip together (0-based, model order); default:\n"
                 "each impurity in turn, one run per flipped pattern's\n"
                 "canonical key (docs/landscape.md)"},
        {"flip-scale", CLI_DOUBLE, CLI_DEST(so.flip_scale), .arg = "F",
         .help = "heights near them times F (0 flat, < 0 past it; default 0)"},
        {"flip-radius", CLI_DOUBLE, CLI_DEST(so.flip_radius), .arg = "R",
         .help = "radius of the scaled region (a0; default half the distance\n"
                 "to the nearest other impurity)"},
        {.kind = CLI_SECTION, .help = "Search:"},
        {"switch-tol", CLI_DOUBLE, CLI_DEST(so.newton_switch), .arg = "T",
         .help = "hand over to Newton below this max |grad| (default 1e-4)"},
        {"tol", CLI_DOUBLE, CLI_DEST(so.newton.grad_tol), .arg = "T",
         .help = "Newton target for the saddle: max |grad| (default 1e-10)"},
        {"max-evals", CLI_INT, CLI_DEST(so.max_evals), CLI_CLOSED, CLI_CLOSED, 1, 2000000000.0,
         .arg = "N", .help = "evaluation budget of the mode following (default 20000)"},
        {"climb", CLI_ENUM, CLI_DEST(so.climb), .choices = climbs, .arg = "every|lazy|precond",
         .help = "how the following gets its lowest mode: Lanczos at every step,\n"
                 "the mode kept while its residual stays small (lazy), or lazy's\n"
                 "mode with the flat sheet's preconditioner (default lazy)"},
        {"stall-steps", CLI_INT, CLI_DEST(so.stall_steps), CLI_CLOSED, CLI_CLOSED, 0, 2000000000.0,
         .arg = "N",
         .help = "abandon a search whose max |grad| has not halved from its lowest\n"
                 "value within N following steps (0 = never; default 1000)"},
        {"mode-tol", CLI_DOUBLE, CLI_DEST(so.mode_tol), CLI_OPEN, CLI_OPEN, 0, 1, .arg = "T",
         .help = "lazy/precond: keep the mode while |K v - lambda v| <= T |lambda|\n"
                 "(0 < T < 1; default 0.1)"},
        {"mode-refresh", CLI_INT, CLI_DEST(so.mode_refresh), CLI_CLOSED, CLI_CLOSED, 1,
         2000000000.0, .arg = "N",
         .help = "lazy/precond: Lanczos at least every N steps (default 20)"},
        {"mode-fd-step", CLI_DOUBLE, CLI_DEST(so.mode_fd_step), CLI_OPEN, CLI_CLOSED, 0, 0.1,
         .arg = "H",
         .help = "lazy/precond: central-difference step of K v, a0 (0 < H <= 0.1;\n"
                 "default 1e-4)"},
        CLI_ON("fix-cell", so.fix_cell,
               "keep the start's cell: saddle and minima on the nodes only\n"
               "(the fixed-cell problem; default: tension-free cell)"),
        {.kind = CLI_INCLUDE, .sub = out.table},
        {0},
    };
    if ((rc = cli_landscape_parse(cmd, table, argc, argv, &saddle_help, pg, &out)) != CLI_OK) {
        rc = cli_exit_code(rc);
        goto done;
    }
    rc = CLI_USAGE;
    int model_flags = cli_given(mo.table, NULL) > 0;
    pk_err err = {0, ""};
    if (pk_saddle_opts_check(&so, &err) != PK_OK) {
        cli_error(cmd, "%s", err.msg);
        goto done;
    }
    if (model_flags && cli_is_state_file(pattern)) {
        cli_error(cmd, "a state file carries its model; model flags cannot be combined with it");
        goto done;
    }
    /* the model first (flags or file), so that --flip is checked before any relaxation */
    if (!cli_is_state_file(pattern)) {
        m = cli_model_build(cmd, &mo);
        if (!m)
            goto done;
    }
    if (m && pk_model_n_impurities(m) == 0) {
        cli_error(cmd, "the model has no impurity to flip");
        goto done;
    }
    size_t ni = m ? pk_model_n_impurities(m) : 0;
    if (m && flip) {
        flips = malloc((ni + 1) * sizeof *flips);
        size_t nf;
        if (!flips || parse_flips(cmd, flip, ni, flips, &nf) != CLI_OK)
            goto done;
    }
    cli_progress_info(pg, "relaxing the start '%s'...", pattern);
    int r = cli_landscape_endpoint(cmd, "--pattern", pattern, &m, &mo, dz, so.threads, &x);
    if (r != CLI_OK) {
        rc = r;
        goto done;
    }
    ni = pk_model_n_impurities(m);
    if (ni == 0) {
        cli_error(cmd, "the model has no impurity to flip");
        goto done;
    }
    /* -- which flips: the given set, or each impurity once per canonical flipped key -- */
    size_t n_flip_set = 0, n_runs = 0;
    free(flips);
    flips = malloc((ni + 1) * sizeof *flips);
    runs = malloc((ni + 1) * sizeof *runs);
    sp = malloc(ni + 1);
    keys = calloc(ni + 1, sizeof *keys);
    char *pat = malloc(ni + 1);
    if (!flips || !runs || !sp || !keys || !pat) {
        free(pat);
        cli_error(cmd, "out of memory");
        rc = CLI_FAILED;
        goto done;
    }
    if (cli_landscape_signs(cmd, m, x, pat) != CLI_OK) {
        free(pat);
        rc = CLI_FAILED;
        goto done;
    }
    if (flip) {
        if (parse_flips(cmd, flip, ni, flips, &n_flip_set) != CLI_OK) {
            free(pat);
            goto done;
        }
        n_runs = 1;
    } else {
        size_t cap = pk_pattern_key_cap(ni);
        for (size_t q = 0; q < ni; q++) {
            if (pk_spins_parse(m, pat, sp, &err) != PK_OK) {
                /* a flat impurity ('0') parses; anything else cannot fail here */
                cli_error(cmd, "%s", err.msg);
                free(pat);
                rc = CLI_FAILED;
                goto done;
            }
            sp[q] = (signed char)(sp[q] == 0 ? -1 : -sp[q]);
            free(key);
            key = malloc(cap);
            int has_key = key && pk_pattern_key(m, sp, key, cap, &err) == PK_OK;
            int seen = 0;
            for (size_t k = 0; has_key && k < n_keys; k++)
                seen |= strcmp(keys[k], key) == 0;
            if (seen)
                continue;
            if (has_key) {
                keys[n_keys++] = key;
                key = NULL;
            }
            runs[n_runs++] = q;
        }
    }
    free(pat);
    s = pk_saddle_create(m, &so, &err);
    if (!s) {
        cli_error(cmd, "%s", err.msg);
        rc = err.code == PK_EINVAL ? CLI_USAGE : CLI_FAILED;
        goto done;
    }
    if (out.save && n_runs != 1) {
        cli_error(cmd, "--save-path needs a single --flip (%zu runs)", n_runs);
        goto done;
    }
    arr = json_array();
    int all_found = 1, best = -1;
    double best_barrier = INFINITY;
    json_t *best_obj = NULL;
    for (size_t k = 0; k < n_runs; k++) {
        const size_t *fl = flip ? flips : &runs[k];
        size_t nf = flip ? n_flip_set : 1;
        char item[64];
        snprintf(item, sizeof item, "flip %zu%s", fl[0], nf > 1 ? ", ..." : "");
        cli_progress_count(pg, k, n_runs);
        cli_progress_step(pg, item, "started", "saddle search %zu of %zu (%s)...", k + 1, n_runs,
                          item);
        pk_saddle_result res;
        int lr = pk_saddle_run(s, x, fl, nf, &res, &err);
        if (lr != PK_OK) {
            cli_error(cmd, "%s", err.msg);
            rc = lr == PK_EINVAL ? CLI_USAGE : CLI_FAILED;
            goto done;
        }
        if (res.status != PK_LANDSCAPE_SADDLE) {
            all_found = 0;
            cli_error(cmd,
                      "flip %zu%s: no proved index-1 saddle: %s (index %ld%s, max |grad| "
                      "%.3g)",
                      fl[0], nf > 1 ? ", ..." : "", pk_landscape_status_name(res.status),
                      res.saddle.index, res.saddle.index_exact ? ", exact" : "",
                      res.saddle.max_grad);
        }
        json_t *o = run_json(&res, fl, nf, ni, so.climb);
        json_array_append_new(arr, o);
        if (res.status == PK_LANDSCAPE_SADDLE && res.barrier_forward < best_barrier) {
            best_barrier = res.barrier_forward;
            best = (int)k;
            best_obj = o;
        }
        cli_progress_count(pg, k + 1, n_runs);
        cli_progress_step(pg, item, pk_landscape_status_name(res.status), NULL); /* json only */
        if (!out.json)
            run_print(&res, fl, nf, ni, so.climb);
        if (out.save && save_states(cmd, out.save, m, s, pg) != CLI_OK)
            all_found = 0;
    }
    rc = all_found ? CLI_OK : CLI_FAILED;
    if (out.json) {
        json_t *top = best_obj ? json_deep_copy(best_obj) : json_deep_copy(json_array_get(arr, 0));
        json_object_set_new(top, "command", json_string("saddle"));
        cli_landscape_model_json(top, &mo, m, cli_is_state_file(pattern));
        json_object_set_new(top, "start", json_string(pattern));
        json_object_set_new(top, "n_runs", json_integer((json_int_t)n_runs));
        json_object_set_new(top, "i_lowest", best >= 0 ? json_integer(best) : json_null());
        json_object_set(top, "saddles", arr);
        if (cli_json_print(top) != CLI_OK)
            rc = CLI_FAILED;
    }
done:
    json_decref(arr);
    pk_saddle_destroy(s);
    for (size_t k = 0; keys && k < n_keys; k++)
        free(keys[k]);
    free(keys);
    free(key);
    free(x);
    free(flips);
    free(runs);
    free(sp);
    pk_model_destroy(m);
    cli_model_opts_free(&mo);
    return rc;
}

int cmd_saddle(int argc, char **argv)
{
    cli_progress pg;
    cli_progress_init(&pg, "saddle");
    return cli_progress_end(&pg, saddle_main(argc, argv, &pg));
}
