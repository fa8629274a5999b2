/* The moves of pucker connect (connect.h): their encoding, and the symmetry-inequivalent single
 * flips, pairs and rows of every minimum of a catalog (connect_set_internal.h), and the rule that
 * identifies a minimum reached from a saddle with a catalog minimum. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "landscape/connect_set_internal.h"
#include "pucker/catalog.h"
#include "pucker/connect.h"
#include "pucker/spins.h"
#include "pucker/supercell.h"

/* -- the encoding of moves (connect.h) -- */

#define MOVE_KIND_SHIFT 40
#define MOVE_PART_SHIFT 20
#define MOVE_PART_MASK ((INT64_C(1) << MOVE_PART_SHIFT) - 1)

int64_t pk_move_encode(pk_move_kind kind, int64_t a, int64_t b)
{
    return ((int64_t)kind << MOVE_KIND_SHIFT) | ((a & MOVE_PART_MASK) << MOVE_PART_SHIFT) |
           (b & MOVE_PART_MASK);
}

int pk_move_decode(int64_t move, pk_move_kind *kind, int64_t *a, int64_t *b, pk_err *err)
{
    int64_t k = move >> MOVE_KIND_SHIFT;
    if (move < 0 || k > PK_MOVE_PATH)
        return pk_err_set(err, PK_EINVAL, "move %lld is not a valid move code", (long long)move);
    *kind = (pk_move_kind)k;
    *a = (move >> MOVE_PART_SHIFT) & MOVE_PART_MASK;
    *b = move & MOVE_PART_MASK;
    if (k == PK_MOVE_SINGLE && *a != 0)
        return pk_err_set(err, PK_EINVAL, "move %lld is not a valid move code", (long long)move);
    return PK_OK;
}

void pk_move_format(int64_t move, char *out, size_t cap)
{
    pk_move_kind k = PK_MOVE_SINGLE;
    int64_t a = 0, b = 0;
    if (pk_move_decode(move, &k, &a, &b, NULL) != PK_OK)
        snprintf(out, cap, "move %lld", (long long)move);
    else if (k == PK_MOVE_SINGLE)
        snprintf(out, cap, "flip %lld", (long long)b);
    else if (k == PK_MOVE_PAIR)
        snprintf(out, cap, "pair %lld,%lld", (long long)a, (long long)b);
    else if (k == PK_MOVE_ROW)
        snprintf(out, cap, "row %lld dir %lld", (long long)b, (long long)a);
    else
        snprintf(out, cap, "path to %lld band %lld", (long long)a, (long long)b);
}

int pk_move_parse_kinds(const char *text, unsigned *mask, pk_err *err)
{
    static const char *names[] = {"single", "pair", "row"};
    unsigned m = 0;
    const char *p = text ? text : "";
    if (!*p)
        return pk_err_set(err, PK_EINVAL, "moves: an empty list (want single, pair and/or row)");
    while (*p) {
        size_t len = strcspn(p, ",");
        size_t k = 0;
        while (k < 3 && !(strlen(names[k]) == len && strncmp(p, names[k], len) == 0))
            k++;
        if (k == 3)
            return pk_err_set(err, PK_EINVAL,
                              "moves: unknown move '%.*s' (want single, pair and/or row)", (int)len,
                              p);
        m |= 1u << k;
        p += len;
        if (*p == ',' && !*++p)
            return pk_err_set(err, PK_EINVAL, "moves: '%s' ends in a comma", text);
    }
    *mask = m;
    return PK_OK;
}

void cnx_set_free(cnx_set *s)
{
    for (size_t j = 0; s->mins && j < s->n_min; j++) {
        pk_model_destroy(s->mins[j].m);
        free(s->mins[j].x);
        free(s->mins[j].spins);
        for (size_t q = 0; s->mins[j].moves && q < s->mins[j].n_moves; q++)
            free(s->mins[j].moves[q].flips);
        free(s->mins[j].moves);
    }
    free(s->mins);
    s->mins = NULL;
}

static void fractions(const signed char *sp, size_t n, double *mag, double *flat)
{
    long up = 0, down = 0, fl = 0;
    for (size_t q = 0; q < n; q++)
        up += sp[q] > 0, down += sp[q] < 0, fl += sp[q] == 0;
    *mag = n ? fabs((double)(up - down)) / (double)n : 0.0;
    *flat = n ? (double)fl / (double)n : 0.0;
}

/* The nearest-neighbour directions of the superlattice (superlattice coordinates): b1, b2 and,
 * on the triangular one (|u b1 + v b2|^2 = u^2 + uv + v^2), b1 - b2. */
static size_t directions(pk_lattice_kind kind, long d[3][2])
{
    d[0][0] = 1, d[0][1] = 0;
    d[1][0] = 0, d[1][1] = 1;
    d[2][0] = 1, d[2][1] = -1;
    return kind == PK_LATTICE_TRI ? 3 : 2;
}

/* The move list being built for one minimum: flip sets seen (as 0/1 masks, so a set reached twice
 * on a small cell counts once) and the flipped keys of the moves kept. */
typedef struct {
    cnx_min *c;
    size_t cap_moves, kind_start; /* moves of the current kind start at kind_start */
    char *keys;                   /* cap_moves keys of key_cap bytes */
    size_t key_cap;
    unsigned char *masks; /* cap_moves masks of n_imp bytes (all kinds) */
    size_t n_masks;
    signed char *s;
} mlist;

/* Add flip set fl[0..nf) as a move of code `code`, unless the same set was seen; a set whose
 * flipped pattern has the key of an earlier move of the same kind adds to its n_equiv. */
static int add_move(mlist *L, int64_t code, const size_t *fl, size_t nf, pk_err *err)
{
    cnx_min *c = L->c;
    size_t n = c->n_imp;
    if (L->n_masks == L->cap_moves) {
        size_t cap = 2 * L->cap_moves + 8;
        cnx_move *mv = realloc(c->moves, cap * sizeof *mv);
        if (mv)
            c->moves = mv;
        char *k = mv ? realloc(L->keys, cap * L->key_cap) : NULL;
        if (k)
            L->keys = k;
        unsigned char *ms = k ? realloc(L->masks, cap * (n ? n : 1)) : NULL;
        if (!ms)
            return pk_err_set(err, PK_ENOMEM, "out of memory listing the moves");
        L->masks = ms;
        L->cap_moves = cap;
    }
    unsigned char *mask = L->masks + L->n_masks * n;
    memset(mask, 0, n);
    for (size_t t = 0; t < nf; t++) {
        if (c->spins[fl[t]] == 0)
            return PK_OK; /* flat impurities are not flipped */
        mask[fl[t]] = 1;
    }
    for (size_t k = 0; k < L->n_masks; k++)
        if (memcmp(L->masks + k * n, mask, n) == 0)
            return PK_OK;
    L->n_masks++;
    memcpy(L->s, c->spins, n);
    for (size_t t = 0; t < nf; t++)
        L->s[fl[t]] = (signed char)-L->s[fl[t]];
    char *key = L->keys + c->n_moves * L->key_cap;
    int rc = pk_pattern_key(c->m, L->s, key, L->key_cap, err);
    if (rc != PK_OK)
        return rc;
    for (size_t k = L->kind_start; k < c->n_moves; k++)
        if (strcmp(L->keys + k * L->key_cap, key) == 0) {
            c->moves[k].n_equiv++;
            return PK_OK;
        }
    cnx_move *mv = &c->moves[c->n_moves];
    mv->flips = malloc(nf * sizeof *mv->flips);
    if (!mv->flips)
        return pk_err_set(err, PK_ENOMEM, "out of memory listing the moves");
    memcpy(mv->flips, fl, nf * sizeof *fl);
    mv->n_flips = nf;
    mv->code = code;
    mv->n_equiv = 1;
    c->n_moves++;
    return PK_OK;
}

/* The inequivalent moves of minimum c of the kinds in mask, in the order singles (by impurity),
 * pairs (by first impurity, then direction), rows (by direction, then lowest impurity): flip sets
 * whose flipped patterns share a canonical key are one move (the first), counted n_equiv times.
 * A pair is an impurity and its neighbour along a direction; a row is the orbit of an impurity
 * under the translation by a direction in the cell, kept when it has more than two impurities
 * (shorter ones are singles and pairs). Flat impurities are not flipped. */
static int moves_of(cnx_min *c, unsigned mask, pk_err *err)
{
    size_t n = c->n_imp;
    mlist L = {c, 0, 0, NULL, pk_pattern_key_cap(n), NULL, 0, malloc(n ? n : 1)};
    size_t *fl = malloc((n ? n : 1) * sizeof *fl);
    c->moves = NULL;
    c->n_moves = 0;
    int rc = L.s && fl ? PK_OK : pk_err_set(err, PK_ENOMEM, "out of memory listing the moves");
    pk_superlattice sl;
    pk_hnf h = {1, 0, 1};
    long d[3][2];
    size_t n_dir = 0;
    if (rc == PK_OK && (mask & (PK_MOVES_PAIR | PK_MOVES_ROW))) {
        rc = pk_superlattice_of_model(c->m, &sl, &h, err);
        n_dir = rc == PK_OK ? directions(sl.kind, d) : 0;
    }
    if (rc == PK_OK && (mask & PK_MOVES_SINGLE))
        for (size_t i = 0; rc == PK_OK && i < n; i++)
            rc = add_move(&L, pk_move_encode(PK_MOVE_SINGLE, 0, (int64_t)i), &i, 1, err);
    L.kind_start = c->n_moves;
    if (rc == PK_OK && (mask & PK_MOVES_PAIR))
        for (size_t i = 0; rc == PK_OK && i < n; i++)
            for (size_t k = 0; rc == PK_OK && k < n_dir; k++) {
                long u = (long)i / h.r, v = (long)i % h.r;
                size_t j = pk_hnf_index(h, u + d[k][0], v + d[k][1]);
                if (j == i)
                    continue;
                fl[0] = i < j ? i : j;
                fl[1] = i < j ? j : i;
                rc = add_move(&L, pk_move_encode(PK_MOVE_PAIR, (int64_t)fl[0], (int64_t)fl[1]), fl,
                              2, err);
            }
    L.kind_start = c->n_moves;
    if (rc == PK_OK && (mask & PK_MOVES_ROW))
        for (size_t k = 0; rc == PK_OK && k < n_dir; k++)
            for (size_t i = 0; rc == PK_OK && i < n; i++) {
                long u = (long)i / h.r, v = (long)i % h.r;
                size_t nf = 0, lowest = i;
                for (size_t j = i; nf == 0 || j != i;) {
                    fl[nf++] = j;
                    lowest = j < lowest ? j : lowest;
                    u += d[k][0], v += d[k][1];
                    j = pk_hnf_index(h, u, v);
                }
                if (lowest != i || nf <= 2)
                    continue; /* each row once, from its lowest impurity */
                rc = add_move(&L, pk_move_encode(PK_MOVE_ROW, (int64_t)k, (int64_t)i), fl, nf, err);
            }
    free(L.keys);
    free(L.masks);
    free(L.s);
    free(fl);
    return rc;
}

int cnx_set_load(const char *path, unsigned mask, size_t max_imp, cnx_set *out, pk_err *err)
{
    pk_catalog *c = pk_catalog_open_read(path, err);
    if (!c)
        return err ? err->code : PK_EFORMAT;
    out->params = *pk_catalog_get_params(c);
    out->n_min = pk_catalog_n_minima(c);
    out->mins = calloc(out->n_min ? out->n_min : 1, sizeof *out->mins);
    int rc = out->mins ? PK_OK : pk_err_set(err, PK_ENOMEM, "out of memory reading '%s'", path);
    if (rc == PK_OK && out->params.imp_kind != PK_IMP_ARRAY &&
        out->params.imp_kind != PK_IMP_SINGLE)
        rc = pk_err_set(err, PK_EINVAL, "'%s' is a catalog without an impurity array", path);
    for (size_t j = 0; rc == PK_OK && j < out->n_min; j++) {
        pk_catalog_minimum mn;
        pk_catalog_entry e;
        cnx_min *cm = &out->mins[j];
        rc = pk_catalog_get_minimum(c, j, &mn, err);
        if (rc == PK_OK)
            rc = pk_catalog_get_record(c, mn.record, &e, err);
        if (rc != PK_OK)
            break;
        cm->m = pk_catalog_record_model(c, mn.record, err);
        if (!cm->m) {
            rc = err ? err->code : PK_EINVAL;
            break;
        }
        cm->n_imp = pk_model_n_impurities(cm->m);
        cm->n_dof = pk_model_n_dof(cm->m);
        cm->e_per_imp = mn.energy_per_impurity;
        cm->x = malloc(cm->n_dof * sizeof *cm->x);
        cm->spins = malloc(cm->n_imp ? cm->n_imp : 1);
        if (!cm->x || !cm->spins) {
            rc = pk_err_set(err, PK_ENOMEM, "out of memory reading minimum %zu", j);
            break;
        }
        if (!e.final_pattern || strlen(e.final_pattern) != cm->n_imp) {
            rc = pk_err_set(err, PK_EFORMAT, "minimum %zu of '%s' has no final pattern", j, path);
            break;
        }
        for (size_t q = 0; q < cm->n_imp; q++)
            cm->spins[q] = e.final_pattern[q] == '+' ? 1 : e.final_pattern[q] == '-' ? -1 : 0;
        fractions(cm->spins, cm->n_imp, &cm->mag, &cm->flat);
        rc = pk_catalog_read_coords(c, mn.record, cm->x, cm->n_dof, err);
        /* a minimum left out has no moves */
        if (rc == PK_OK && !(max_imp && cm->n_imp > max_imp))
            rc = moves_of(cm, mask, err);
    }
    pk_catalog_destroy(c);
    return rc;
}

/* The catalog minimum that side (energy e of its model with n_imp impurities, signs sp) is, or
 * -1. The start j0 is decided by the search itself (is_start). */
long cnx_match(const cnx_set *s, size_t j0, int is_start, double e, size_t n_imp,
               const signed char *sp)
{
    if (is_start)
        return (long)j0;
    if (!sp || n_imp == 0)
        return -1;
    double epi = e / (double)n_imp, mag, flat;
    fractions(sp, n_imp, &mag, &flat);
    const pk_catalog_params *p = &s->params;
    for (size_t k = 0; k < s->n_min; k++) {
        const cnx_min *c = &s->mins[k];
        double tol = p->dedup_atol + p->dedup_rtol * fmax(fabs(epi), fabs(c->e_per_imp));
        /* sign fractions are ratios of small integers: equal ones agree to round-off */
        if (fabs(epi - c->e_per_imp) <= tol && fabs(mag - c->mag) < 1e-12 &&
            fabs(flat - c->flat) < 1e-12)
            return (long)k;
    }
    return -1;
}
