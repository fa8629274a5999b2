/* The in-memory index of a catalog (catalog_index.h): rows, text heap, chains by start and by
 * final key, minima with their records and flags. Duplicates: records that end in the same
 * canonical final key with the same physics and an energy per impurity within the dedup
 * tolerance share one minimum (docs/catalog.md). */
#include "explorer/catalog_index.h"

#include <stdlib.h>
#include <string.h>

void pk_cat_index_free(cat_index *ix)
{
    free(ix->rec);
    free(ix->rl);
    free(ix->min);
    free(ix->ml);
    free(ix->imp);
    free(ix->text);
    free(ix->starts.s);
    free(ix->finals.s);
    memset(ix, 0, sizeof *ix);
}

int pk_cat_grow(void **p, size_t *cap, size_t need, size_t elem)
{
    if (need <= *cap)
        return 0;
    size_t n = *cap ? *cap : 16;
    while (n < need) {
        if (n > SIZE_MAX / 2 / elem)
            return -1;
        n *= 2;
    }
    void *q = realloc(*p, n * elem);
    if (!q)
        return -1;
    *p = q;
    *cap = n;
    return 0;
}

/* Grow rows and their links together: the links array always has the rows' capacity. */
static int grow_pair(void **rows, void **links, size_t *cap, size_t need, size_t row_size,
                     size_t link_size)
{
    size_t old = *cap;
    if (pk_cat_grow(rows, cap, need, row_size))
        return -1;
    if (*cap == old)
        return 0;
    void *l = realloc(*links, *cap * link_size);
    if (!l) {
        *cap = old; /* the rows' buffer is larger than that: still consistent */
        return -1;
    }
    *links = l;
    return 0;
}

int pk_cat_index_reserve(cat_index *ix, size_t need_rec, size_t need_min)
{
    if (grow_pair((void **)&ix->rec, (void **)&ix->rl, &ix->cap_rec, need_rec, sizeof *ix->rec,
                  sizeof *ix->rl))
        return -1;
    return grow_pair((void **)&ix->min, (void **)&ix->ml, &ix->cap_min, need_min, sizeof *ix->min,
                     sizeof *ix->ml);
}

int64_t pk_cat_text_put(cat_index *ix, size_t *len, const char *s)
{
    if (!s)
        s = "";
    size_t n = strlen(s) + 1;
    if (pk_cat_grow((void **)&ix->text, &ix->cap_text, *len + n, 1))
        return -1;
    memcpy(ix->text + *len, s, n);
    int64_t off = (int64_t)*len;
    *len += n;
    return off;
}

const char *pk_cat_text(const cat_index *ix, int64_t off)
{
    return ix->text + off;
}

/* -- string maps -- */

static uint64_t hash_str(const char *s)
{
    uint64_t h = 1469598103934665603ULL; /* FNV-1a */
    for (; *s; s++)
        h = (h ^ (unsigned char)*s) * 1099511628211ULL;
    return h;
}

static int64_t *map_find(const cat_index *ix, const cat_strmap *m, const char *key)
{
    if (!m->cap)
        return NULL;
    size_t i = hash_str(key) & (m->cap - 1);
    while (m->s[i].key >= 0) {
        if (strcmp(pk_cat_text(ix, m->s[i].key), key) == 0)
            return &m->s[i].head;
        i = (i + 1) & (m->cap - 1);
    }
    return NULL;
}

static int map_insert(const cat_index *ix, cat_strmap *m, int64_t key, int64_t head)
{
    if (2 * (m->n + 1) > m->cap) {
        size_t ncap = m->cap ? 2 * m->cap : 64;
        cat_slot *ns = malloc(ncap * sizeof *ns);
        if (!ns)
            return -1;
        for (size_t i = 0; i < ncap; i++)
            ns[i].key = -1;
        for (size_t i = 0; i < m->cap; i++)
            if (m->s[i].key >= 0) {
                size_t j = hash_str(pk_cat_text(ix, m->s[i].key)) & (ncap - 1);
                while (ns[j].key >= 0)
                    j = (j + 1) & (ncap - 1);
                ns[j] = m->s[i];
            }
        free(m->s);
        m->s = ns;
        m->cap = ncap;
    }
    size_t i = hash_str(pk_cat_text(ix, key)) & (m->cap - 1);
    while (m->s[i].key >= 0)
        i = (i + 1) & (m->cap - 1);
    m->s[i].key = key;
    m->s[i].head = head;
    m->n++;
    return 0;
}

/* -- placing a new row -- */

/* Failed or not, the minimum reached, and the Hessian verdict where both were checked. */
static int verdicts_differ(const rec_row *a, const rec_row *b)
{
    int oka = strcmp(a->status, "ok") == 0, okb = strcmp(b->status, "ok") == 0;
    if (oka != okb)
        return 1;
    if (!oka)
        return 0;
    if (a->minimum != b->minimum)
        return 1;
    return a->is_minimum >= 0 && b->is_minimum >= 0 && a->is_minimum != b->is_minimum;
}

/* The latest record with the same start and physics and the other method. */
static int64_t find_other_method(const cat_index *ix, const rec_row *r, const char *start)
{
    const int64_t *head = map_find(ix, &ix->starts, start);
    int64_t best = -1;
    for (int64_t i = head ? *head : -1; i >= 0; i = ix->rl[i].next_start)
        if (strcmp(ix->rec[i].method, r->method) != 0 && pk_cat_same_physics(&ix->rec[i], r))
            best = i > best ? i : best;
    return best;
}

void pk_cat_index_place(const cat_index *ix, rec_row *r, const char *start, const char *final_key,
                        const pk_catalog_params *p)
{
    r->minimum = -1;
    r->new_minimum = 0;
    if (strcmp(r->status, "ok") == 0) {
        const int64_t *h = map_find(ix, &ix->finals, final_key);
        for (int64_t j = h ? *h : -1; j >= 0 && r->minimum < 0; j = ix->ml[j].next_key) {
            const rec_row *first = &ix->rec[ix->min[j].record];
            if (pk_cat_same_physics(first, r) &&
                pk_cat_within_tol(first->energy_per_impurity, r->energy_per_impurity, p))
                r->minimum = j;
        }
        if (r->minimum < 0) {
            r->minimum = (int64_t)ix->n_min;
            r->new_minimum = 1;
        }
    }
    r->other_method = find_other_method(ix, r, start);
    r->disagrees = r->other_method >= 0 && verdicts_differ(r, &ix->rec[r->other_method]);
}

/* -- derived structures -- */

static void mark_disagree(cat_index *ix, int64_t i)
{
    ix->rl[i].disagrees = 1;
    if (ix->rec[i].minimum >= 0)
        ix->ml[ix->rec[i].minimum].flags |= PK_MIN_DISAGREE;
}

int pk_cat_index_add(cat_index *ix, size_t i)
{
    rec_row *r = &ix->rec[i];
    cat_rec_links *l = &ix->rl[i];
    l->next_in_min = -1;
    l->other = r->other_method;
    l->disagrees = 0;
    int64_t *h = map_find(ix, &ix->starts, pk_cat_text(ix, r->start_key));
    if (h) { /* chains keep the newest record first */
        l->next_start = *h;
        *h = (int64_t)i;
    } else {
        l->next_start = -1;
        if (map_insert(ix, &ix->starts, r->start_key, (int64_t)i))
            return -1;
    }
    if (r->minimum >= 0) {
        int64_t j = r->minimum;
        cat_min_links *ml = &ix->ml[j];
        if (r->new_minimum) {
            ml->first = (int64_t)i;
            ml->last = (int64_t)i;
            ml->count = 1;
            ml->flags = 0;
            ml->seen = 0;
            int64_t *hk = map_find(ix, &ix->finals, pk_cat_text(ix, r->final_key));
            if (hk) {
                ml->next_key = *hk;
                *hk = j;
            } else {
                ml->next_key = -1;
                if (map_insert(ix, &ix->finals, r->final_key, j))
                    return -1;
            }
        } else {
            ix->rl[ml->last].next_in_min = (int64_t)i;
            ml->last = (int64_t)i;
            ml->count++;
        }
        if (r->is_minimum >= 0)
            ml->seen |= r->is_minimum ? 1 : 2;
        if (ml->seen == 3)
            ml->flags |= PK_MIN_HESSIAN_MIXED;
    } else {
        ix->n_failures++;
    }
    if (r->other_method >= 0) {
        if (ix->rl[r->other_method].other < 0)
            ix->rl[r->other_method].other = (int64_t)i;
        if (r->disagrees) {
            mark_disagree(ix, (int64_t)i);
            mark_disagree(ix, r->other_method);
        }
    }
    return 0;
}

int pk_cat_index_commit(cat_index *ix, const rec_row *r, const min_row *mrow, size_t text_len)
{
    size_t i = ix->n_rec;
    ix->rec[i] = *r;
    if (r->new_minimum)
        ix->min[ix->n_min] = *mrow;
    ix->n_rec++;
    ix->n_min += (size_t)r->new_minimum;
    ix->n_imp += (size_t)r->n_impurities;
    ix->n_text = text_len;
    return pk_cat_index_add(ix, i);
}

int pk_cat_index_has(const cat_index *ix, const char *start, const char *method, const rec_row *ph)
{
    const int64_t *h = map_find(ix, &ix->starts, start);
    for (int64_t i = h ? *h : -1; i >= 0; i = ix->rl[i].next_start)
        if (strcmp(ix->rec[i].method, method) == 0 && pk_cat_same_physics(&ix->rec[i], ph))
            return 1;
    return 0;
}
