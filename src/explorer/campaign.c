/* Work lists of exploration campaigns (paper Sec. IV-V): the inequivalent periodic patterns of an
 * impurity array up to M impurities per cell (pk_enum), or the named candidate states of the
 * lattice laid on a domain or in their own cells. The explorer (explore.c) relaxes them. */
#include "pucker/campaign.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pucker/spins.h"

void pk_campaign_free(pk_campaign *c)
{
    if (!c)
        return;
    free(c->items);
    free(c->own_cell);
    memset(c, 0, sizeof *c);
}

int pk_campaign_enumerate(pk_lattice_kind kind, long n, long m, size_t max_sites, pk_campaign *out,
                          pk_err *err)
{
    memset(out, 0, sizeof *out);
    if (max_sites < 1 || max_sites > PK_ENUM_MAX_SITES)
        return pk_err_set(err, PK_EINVAL, "largest cell must be 1..%d impurities (got %zu)",
                          PK_ENUM_MAX_SITES, max_sites);
    pk_superlattice sl;
    int rc = pk_superlattice_init(kind, n, m, &sl, err);
    if (rc != PK_OK)
        return rc;
    pk_enum *e = pk_enum_create(&sl, max_sites, err);
    if (!e)
        return err ? err->code : PK_ENOMEM;
    snprintf(out->group, sizeof out->group, "%s", sl.group);
    out->max_sites = max_sites;
    for (size_t k = 1; k <= max_sites; k++)
        out->counts[k] = pk_enum_counts(e, k);
    size_t np = pk_enum_n_patterns(e);
    out->items = calloc(np + 1, sizeof *out->items);
    if (!out->items) {
        pk_enum_destroy(e);
        return pk_err_set(err, PK_ENOMEM, "out of memory listing %zu patterns", np);
    }
    for (size_t i = 0; i < np; i++) {
        const pk_pattern *p = pk_enum_pattern(e, i);
        out->items[i].cell = p->cell;
        snprintf(out->items[i].key, sizeof out->items[i].key, "%s", p->key);
    }
    out->n_items = np;
    pk_enum_destroy(e);
    return PK_OK;
}

/* Whether name is one of the comma-separated names of list (NULL: every name is). */
static int wanted(const char *list, const char *name)
{
    if (!list)
        return 1;
    size_t len = strlen(name);
    for (const char *p = list; *p;) {
        const char *q = strchr(p, ',');
        size_t l = q ? (size_t)(q - p) : strlen(p);
        if (l == len && strncmp(p, name, len) == 0)
            return 1;
        if (!q)
            break;
        p = q + 1;
    }
    return 0;
}

int pk_campaign_check_states(pk_lattice_kind kind, const char *states, pk_err *err)
{
    for (const char *p = states; p && *p;) {
        char name[48];
        const char *q = strchr(p, ',');
        size_t l = q ? (size_t)(q - p) : strlen(p);
        snprintf(name, sizeof name, "%.*s", (int)(l < 47 ? l : 47), p);
        if (!pk_spins_state_find(kind, name))
            return pk_err_set(err, PK_EINVAL, "'%s' is not a state of the %s lattice", name,
                              pk_lattice_name(kind));
        if (!q)
            break;
        p = q + 1;
    }
    return PK_OK;
}

/* A model for cell c, enlarged k-fold (k <= 3) when c is too thin for the mesh: the pattern's key
 * is laid the same way on the multiple (the explorer does the same at run time). */
static pk_model *model_for_cell(pk_lattice_kind kind, const pk_cell *c, const pk_impurities *imp,
                                const pk_params *p, pk_err *err)
{
    pk_model *m = NULL;
    for (long k = 1; k <= 3 && !m; k++) {
        pk_cell ck = {k * c->a11, k * c->a12, k * c->a21, k * c->a22};
        m = pk_model_create(kind, &ck, imp, p, err);
        if (!m && !strstr(err->msg, "too small"))
            break;
    }
    return m;
}

/* Lay state st on domain (if it fits) or its own cell; fill it->cell and it->key. */
static int lay_state(pk_lattice_kind kind, long n, long m, const pk_params *p,
                     const pk_cell *domain, const pk_spin_state *st, pk_work_item *it,
                     unsigned char *own, pk_err *err)
{
    pk_impurities imp = {PK_IMP_ARRAY, n, m, 0, NULL};
    pk_model *mod = NULL;
    signed char spins[1024];
    int rc = PK_OK;
    *own = 1;
    if (domain) {
        mod = pk_model_create(kind, domain, &imp, p, err);
        if (!mod)
            return PK_EINVAL;
        if (pk_model_n_impurities(mod) <= sizeof spins &&
            pk_spins_state_fill(mod, st, spins, NULL, NULL) == PK_OK) {
            *own = 0;
            it->cell = *domain;
        }
    }
    if (*own) {
        pk_model_destroy(mod);
        mod = NULL;
        rc = pk_spins_state_cell(st, n, m, &it->cell, err);
        if (rc == PK_OK && !(mod = model_for_cell(kind, &it->cell, &imp, p, err)))
            rc = err->code;
        if (rc == PK_OK)
            rc = pk_spins_state_fill(mod, st, spins, NULL, err);
    }
    if (rc == PK_OK)
        rc = pk_pattern_key(mod, spins, it->key, sizeof it->key, err);
    pk_model_destroy(mod);
    if (rc != PK_OK) { /* name the state in the message */
        char why[sizeof err->msg];
        snprintf(why, sizeof why, "%s", err->msg);
        pk_err_set(err, rc, "%s: %s", st->name, why);
    }
    return rc;
}

int pk_campaign_candidates(pk_lattice_kind kind, long n, long m, const pk_params *params,
                           const pk_cell *domain, const char *states, pk_campaign *out, pk_err *err)
{
    memset(out, 0, sizeof *out);
    pk_err local;
    if (!err)
        err = &local; /* the messages are read here */
    int rc = pk_params_check(params, err);
    if (rc != PK_OK || (rc = pk_campaign_check_states(kind, states, err)) != PK_OK)
        return rc;
    size_t ns = pk_spins_n_states(kind);
    out->items = calloc(ns + 1, sizeof *out->items);
    out->own_cell = calloc(ns + 1, 1);
    if (!out->items || !out->own_cell) {
        pk_campaign_free(out);
        return pk_err_set(err, PK_ENOMEM, "out of memory listing %zu states", ns);
    }
    for (size_t i = 0; i < ns; i++) {
        const pk_spin_state *st = pk_spins_state(kind, i);
        if (!wanted(states, st->name))
            continue;
        pk_work_item *it = &out->items[out->n_items];
        snprintf(it->name, sizeof it->name, "%s", st->name);
        rc = lay_state(kind, n, m, params, domain, st, it, &out->own_cell[out->n_items], err);
        if (rc != PK_OK) {
            pk_campaign_free(out);
            return rc;
        }
        out->n_items++;
    }
    return PK_OK;
}
