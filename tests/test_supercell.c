/* Superlattice symmetry, Hermite normal forms, canonical keys and the symmetry-reduced
 * enumeration of spin patterns (supercell.h): derived point groups against hand-written ones,
 * supercell counts against the published sublattice counts, pattern counts and keys against an
 * independent brute force, and the round trip through pk_model_create. */
#include "testutil.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pucker/spins.h"
#include "pucker/supercell.h"

/* -- hand-written point groups in superlattice coordinates, (u,v) -> (o0 u + o1 v, o2 u + o3 v) */

static const long TRI_ROT[6][4] = {{1, 0, 0, 1},   {0, -1, 1, 1},  {-1, -1, 1, 0},
                                   {-1, 0, 0, -1}, {0, 1, -1, -1}, {1, 1, -1, 0}};
/* the six mirrors: (u, v) -> (v, u) after each rotation (rows of the rotation swapped) */
static const long TRI_MIR[6][4] = {{0, 1, 1, 0},   {1, 1, 0, -1},  {1, 0, -1, -1},
                                   {0, -1, -1, 0}, {-1, -1, 0, 1}, {-1, 0, 1, 1}};
static const long SQ_ROT[4][4] = {{1, 0, 0, 1}, {0, -1, 1, 0}, {-1, 0, 0, -1}, {0, 1, -1, 0}};
static const long SQ_MIR[4][4] = {{0, 1, 1, 0}, {1, 0, 0, -1}, {0, -1, -1, 0}, {-1, 0, 0, 1}};

typedef struct {
    long o[PK_SL_MAX_OPS][4];
    size_t n;
} group;

static group hand_group(pk_lattice_kind kind, int with_mirrors)
{
    group g = {{{0}}, 0};
    size_t nr = kind == PK_LATTICE_TRI ? 6 : 4;
    for (size_t k = 0; k < nr; k++)
        memcpy(g.o[g.n++], kind == PK_LATTICE_TRI ? TRI_ROT[k] : SQ_ROT[k], 4 * sizeof(long));
    for (size_t k = 0; with_mirrors && k < nr; k++)
        memcpy(g.o[g.n++], kind == PK_LATTICE_TRI ? TRI_MIR[k] : SQ_MIR[k], 4 * sizeof(long));
    return g;
}

static pk_superlattice make_sl(pk_lattice_kind kind, long n, long m)
{
    pk_superlattice sl;
    pk_err err = {0, ""};
    if (pk_superlattice_init(kind, n, m, &sl, &err) != PK_OK)
        fail_msg("pk_superlattice_init(%ld,%ld): %s", n, m, err.msg);
    return sl;
}

/* The derived groups: D6 for tri (n,n) and (n,0), C6 for chiral tri arrays, D4 for square (0,n)
 * and (n,n), C4 for chiral square arrays; each equal, as a set, to the hand-written group. */
static void test_point_groups(void **state)
{
    (void)state;
    const struct {
        pk_lattice_kind kind;
        long n, m;
        int mirrors;
        const char *name;
    } cases[] = {
        {PK_LATTICE_TRI, 4, 4, 1, "D6"},    {PK_LATTICE_TRI, 2, 2, 1, "D6"},
        {PK_LATTICE_TRI, 3, 0, 1, "D6"},    {PK_LATTICE_TRI, 2, 1, 0, "C6"},
        {PK_LATTICE_TRI, 3, 1, 0, "C6"},    {PK_LATTICE_TRI, -2, 5, 0, "C6"},
        {PK_LATTICE_SQUARE, 0, 2, 1, "D4"}, {PK_LATTICE_SQUARE, 0, 4, 1, "D4"},
        {PK_LATTICE_SQUARE, 2, 2, 1, "D4"}, {PK_LATTICE_SQUARE, 1, 3, 0, "C4"},
        {PK_LATTICE_SQUARE, 4, 2, 0, "C4"},
    };
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        pk_superlattice sl = make_sl(cases[c].kind, cases[c].n, cases[c].m);
        group g = hand_group(cases[c].kind, cases[c].mirrors);
        if (sl.n_ops != g.n || strcmp(sl.group, cases[c].name) != 0)
            fail_msg("(%ld,%ld): derived %s with %zu operations, want %s with %zu", cases[c].n,
                     cases[c].m, sl.group, sl.n_ops, cases[c].name, g.n);
        assert_memory_equal(sl.ops[0].o, TRI_ROT[0], 4 * sizeof(long)); /* identity first */
        for (size_t k = 0; k < g.n; k++) {
            int found = 0;
            for (size_t j = 0; j < sl.n_ops; j++)
                found |= memcmp(sl.ops[j].o, g.o[k], 4 * sizeof(long)) == 0;
            if (!found)
                fail_msg("(%ld,%ld): operation %zu of %s missing", cases[c].n, cases[c].m, k,
                         cases[c].name);
        }
        size_t full = cases[c].kind == PK_LATTICE_TRI ? 12 : 8;
        assert_int_equal(sl.n_lattice_ops, full);
    }
    pk_superlattice sl;
    pk_err err;
    assert_int_equal(pk_superlattice_init(PK_LATTICE_SQUARE, 1, 2, &sl, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "odd"));
    assert_int_equal(pk_superlattice_init(PK_LATTICE_TRI, 0, 0, &sl, &err), PK_EINVAL);
}

/* Inequivalent supercells of index N = inequivalent sublattices of the superlattice, OEIS:
 * A003051 (hexagonal, p6mm), A145394 (p6), A145393 (square, p4mm), A145392 (p4); and the number
 * of all HNFs is sigma(N). */
static void test_supercell_counts(void **state)
{
    (void)state;
    static const size_t d6[16] = {1, 1, 2, 3, 2, 3, 3, 5, 4, 4, 3, 8, 4, 5, 6, 9};
    static const size_t c6[16] = {1, 1, 2, 3, 2, 4, 4, 5, 5, 6, 4, 10, 6, 8, 8, 11};
    static const size_t d4[16] = {1, 2, 2, 4, 3, 5, 3, 7, 5, 7, 4, 11, 5, 8, 8, 12};
    static const size_t c4[16] = {1, 2, 2, 4, 4, 6, 4, 8, 7, 10, 6, 14, 8, 12, 12, 16};
    static const size_t sigma[16] = {1, 3, 4, 7, 6, 12, 8, 15, 13, 18, 12, 28, 14, 24, 24, 31};
    const struct {
        pk_lattice_kind kind;
        long n, m;
        const size_t *want;
    } cases[] = {
        {PK_LATTICE_TRI, 4, 4, d6},
        {PK_LATTICE_TRI, 2, 1, c6},
        {PK_LATTICE_SQUARE, 0, 2, d4},
        {PK_LATTICE_SQUARE, 1, 3, c4},
    };
    for (size_t c = 0; c < 4; c++) {
        pk_superlattice sl = make_sl(cases[c].kind, cases[c].n, cases[c].m);
        pk_err err;
        pk_enum *e = pk_enum_create(&sl, 16, &err);
        assert_non_null(e);
        for (size_t n = 1; n <= 16; n++) {
            pk_enum_count k = pk_enum_counts(e, n);
            assert_int_equal(k.n_sites, n);
            assert_int_equal(k.n_hnf, sigma[n - 1]);
            assert_int_equal(pk_hnf_count(n), sigma[n - 1]);
            if (k.n_hnf_unique != cases[c].want[n - 1])
                fail_msg("(%ld,%ld) N = %zu: %zu inequivalent supercells, want %zu", cases[c].n,
                         cases[c].m, n, k.n_hnf_unique, cases[c].want[n - 1]);
        }
        pk_enum_destroy(e);
    }
}

/* -- an independent brute force: every (supercell, colouring), canonicalised by trying every
 * group element, with its own HNF list and lattice arithmetic -- */

typedef struct {
    long p, q, r;
} bf_hnf;

static long bf_mod(long a, long n)
{
    return ((a % n) + n) % n;
}

/* site index of (u, v) modulo the lattice with rows (p, q), (0, r) */
static long bf_site(bf_hnf h, long u, long v)
{
    long uu = bf_mod(u, h.p);
    long vv = bf_mod(v - ((u - uu) / h.p) * h.q, h.r);
    return uu * h.r + vv;
}

static size_t bf_hnfs(long n, bf_hnf *out)
{
    size_t k = 0;
    for (long p = 1; p <= n; p++)
        for (long q = 0; n % p == 0 && q < n / p; q++)
            out[k++] = (bf_hnf){p, q, n / p};
    return k;
}

/* canonical string "p,q,r:signs" of colouring c (N = n signs) on h, or "" if superperiodic */
static void bf_canonical(const group *g, const bf_hnf *all, size_t n_all, bf_hnf h,
                         const signed char *c, char *out)
{
    long n = h.p * h.r;
    for (long t = 1; t < n; t++) {
        int inv = 1;
        for (long i = 0; i < n && inv; i++)
            inv = c[bf_site(h, i / h.r + t / h.r, i % h.r + t % h.r)] == c[i];
        if (inv) {
            out[0] = '\0';
            return;
        }
    }
    char best[64] = "", cur[64];
    for (size_t k = 0; k < g->n; k++) {
        const long *o = g->o[k];
        long det = o[0] * o[3] - o[1] * o[2];
        long inv[4] = {o[3] * det, -o[1] * det, -o[2] * det, o[0] * det};
        /* the image lattice: the HNF of index n containing g(p, q) and g(0, r) */
        bf_hnf img = {0, 0, 0};
        for (size_t j = 0; j < n_all; j++)
            if (bf_site(all[j], o[0] * h.p + o[1] * h.q, o[2] * h.p + o[3] * h.q) == 0 &&
                bf_site(all[j], o[1] * h.r, o[3] * h.r) == 0)
                img = all[j];
        for (long t = 0; t < n; t++)
            for (int f = 1; f >= -1; f -= 2) {
                int w = sprintf(cur, "%ld,%ld,%ld:", img.p, img.q, img.r);
                for (long y = 0; y < n; y++) {
                    long yu = y / img.r - t / img.r, yv = y % img.r - t % img.r;
                    long xu = inv[0] * yu + inv[1] * yv, xv = inv[2] * yu + inv[3] * yv;
                    cur[w + y] = f * c[bf_site(h, xu, xv)] > 0 ? '+' : '-';
                }
                cur[w + n] = '\0';
                /* order: HNF (p, then q), then the string */
                int less;
                if (!best[0])
                    less = 1;
                else {
                    long bp, bq, br;
                    sscanf(best, "%ld,%ld,%ld:", &bp, &bq, &br);
                    less = img.p != bp   ? img.p < bp
                           : img.q != bq ? img.q < bq
                                         : strcmp(strchr(cur, ':'), strchr(best, ':')) < 0;
                }
                if (less)
                    strcpy(best, cur);
            }
    }
    strcpy(out, best);
}

static int cmp_str(const void *a, const void *b)
{
    return strcmp((const char *)a, (const char *)b);
}

/* The brute force's canonical forms of index N, sorted and unique; returns their number. */
static size_t bf_patterns(const group *g, long n, char (*keys)[64])
{
    bf_hnf all[64];
    size_t n_all = bf_hnfs(n, all), k = 0;
    signed char c[32];
    for (size_t j = 0; j < n_all; j++)
        for (long bits = 0; bits < (1L << n); bits++) {
            for (long i = 0; i < n; i++)
                c[i] = (bits >> i) & 1 ? -1 : 1;
            char can[64];
            bf_canonical(g, all, n_all, all[j], c, can);
            if (can[0])
                sprintf(keys[k++], "%ld:%s", n, can);
        }
    qsort(keys, k, sizeof keys[0], cmp_str);
    size_t u = 0;
    for (size_t i = 0; i < k; i++)
        if (u == 0 || strcmp(keys[i], keys[u - 1]) != 0)
            memmove(keys[u++], keys[i], sizeof keys[0]);
    return u;
}

/* The enumerator's unique patterns are exactly the brute force's canonical forms (same keys),
 * for N up to 9 on the four kinds of symmetry group. */
static void test_enum_vs_brute_force(void **state)
{
    (void)state;
    const struct {
        pk_lattice_kind kind;
        long n, m;
        int mirrors;
        long max_n;
    } cases[] = {
        {PK_LATTICE_TRI, 2, 2, 1, 9},
        {PK_LATTICE_TRI, 2, 1, 0, 9},
        {PK_LATTICE_SQUARE, 0, 2, 1, 9},
        {PK_LATTICE_SQUARE, 1, 3, 0, 8},
    };
    char(*keys)[64] = malloc((size_t)20 * 512 * 13 * sizeof *keys); /* sigma(9) * 2^9 + slack */
    assert_non_null(keys);
    for (size_t c = 0; c < 4; c++) {
        pk_superlattice sl = make_sl(cases[c].kind, cases[c].n, cases[c].m);
        group g = hand_group(cases[c].kind, cases[c].mirrors);
        pk_enum *e = pk_enum_create(&sl, (size_t)cases[c].max_n, NULL);
        assert_non_null(e);
        size_t i_pat = 0;
        for (long n = 1; n <= cases[c].max_n; n++) {
            size_t nk = bf_patterns(&g, n, keys);
            pk_enum_count k = pk_enum_counts(e, (size_t)n);
            if (k.n_unique != nk)
                fail_msg("(%ld,%ld) N = %ld: enumerator %zu patterns, brute force %zu", cases[c].n,
                         cases[c].m, n, k.n_unique, nk);
            /* the enumerator's keys, sorted, equal the brute force's */
            char(*ek)[64] = malloc(nk * sizeof *ek + 1);
            assert_non_null(ek);
            for (size_t i = 0; i < nk; i++, i_pat++) {
                const pk_pattern *p = pk_enum_pattern(e, i_pat);
                assert_int_equal(p->n_sites, (size_t)n);
                strcpy(ek[i], p->key);
            }
            qsort(ek, nk, sizeof ek[0], cmp_str);
            for (size_t i = 0; i < nk; i++)
                if (strcmp(ek[i], keys[i]) != 0)
                    fail_msg("(%ld,%ld) N = %ld: key %zu is %s, brute force %s", cases[c].n,
                             cases[c].m, n, i, ek[i], keys[i]);
            free(ek);
        }
        assert_int_equal(i_pat, pk_enum_n_patterns(e));
        pk_enum_destroy(e);
    }
    free(keys);
}

/* Bookkeeping identities. Every colouring of a supercell L is a primitive pattern on exactly one
 * lattice P containing L, and P of index d contains sigma(N/d) sublattices of index N/d:
 * sigma(N) 2^N = sum_{d | N} sigma(N/d) primitive(d). The multiplicities of the unique patterns
 * of index N add up to primitive(N). */
static void test_enum_bookkeeping(void **state)
{
    (void)state;
    pk_superlattice sls[2] = {make_sl(PK_LATTICE_TRI, 4, 4), make_sl(PK_LATTICE_SQUARE, 1, 3)};
    for (int c = 0; c < 2; c++) {
        pk_enum *e = pk_enum_create(&sls[c], 16, NULL);
        assert_non_null(e);
        uint64_t mult[17] = {0};
        for (size_t i = 0; i < pk_enum_n_patterns(e); i++) {
            const pk_pattern *p = pk_enum_pattern(e, i);
            mult[p->n_sites] += p->multiplicity;
            if (i > 0) { /* ordered by N, then supercell, then key */
                const pk_pattern *o = pk_enum_pattern(e, i - 1);
                assert_true(o->n_sites < p->n_sites ||
                            (o->n_sites == p->n_sites &&
                             (o->hnf.p < p->hnf.p ||
                              (o->hnf.p == p->hnf.p &&
                               (o->hnf.q < p->hnf.q ||
                                (o->hnf.q == p->hnf.q && strcmp(o->key, p->key) < 0))))));
            }
        }
        for (size_t n = 1; n <= 16; n++) {
            pk_enum_count k = pk_enum_counts(e, n);
            uint64_t sum = 0;
            for (size_t d = 1; d <= n; d++)
                if (n % d == 0)
                    sum += (uint64_t)pk_hnf_count(n / d) * pk_enum_counts(e, d).n_primitive;
            assert_true(sum == k.n_colourings);
            assert_true(mult[n] == k.n_primitive);
            assert_true(k.n_colourings == ((uint64_t)pk_hnf_count(n) << n));
        }
        pk_enum_destroy(e);
    }
    pk_err err;
    assert_null(pk_enum_create(&sls[0], 0, &err));
    assert_int_equal(err.code, PK_EINVAL);
    assert_null(pk_enum_create(&sls[0], PK_ENUM_MAX_SITES + 1, &err));
    assert_int_equal(err.code, PK_EINVAL);
}

/* Small counts by hand (triangular, D6 and flip): N = 1 ferro; N = 2 the stripe; N = 3 uud and
 * the ++- stripe; N = 4: one-in-four on the 2x2 cell, +++- and ++-- on the 1x4 chain, +++- and
 * ++-- (zigzag) on the third cell: 5. */
static void test_enum_small_counts(void **state)
{
    (void)state;
    pk_superlattice sl = make_sl(PK_LATTICE_TRI, 2, 2);
    pk_enum *e = pk_enum_create(&sl, 4, NULL);
    assert_non_null(e);
    const size_t want[4] = {1, 1, 2, 5};
    for (size_t n = 1; n <= 4; n++)
        assert_int_equal(pk_enum_counts(e, n).n_unique, want[n - 1]);
    pk_enum_destroy(e);
}

/* M = 16 on the triangular lattice stays fast (the enumeration is linear in the number of
 * colourings). The counts before the symmetry reduction follow from counting alone:
 * - supercells of index 16: sigma(16) = 31; colourings sigma(16) * 2^16;
 * - a supercell L with Z^2/L = Z_d1 x Z_d2 (d1 | d2) is d1 times a supercell of index
 *   16/d1^2 with a cyclic quotient, and there are psi(m) = m prod_{p|m} (1 + 1/p) of those
 *   (Dedekind's psi): 24 with Z_16, 6 with Z_2 x Z_8, 1 with Z_4 x Z_4;
 * - colourings of a group Q fixed by no translation (primitive), by Moebius inversion over the
 *   subgroups H: sum_H mu(H) 2^(|Q|/|H|), where for a 2-group mu(H) = (-1)^k 2^(k(k-1)/2) when
 *   H is elementary abelian of rank k and 0 otherwise. Z_16 has one subgroup of order 2:
 *   2^16 - 2^8; Z_2 x Z_8 and Z_4 x Z_4 have three of order 2 and one Klein group:
 *   2^16 - 3 * 2^8 + 2 * 2^4.
 * The number of inequivalent patterns after the reduction is vouched for by the brute force
 * of the other tests up to N = 9 and is not pinned here. */
static void test_enum_m16(void **state)
{
    (void)state;
    pk_superlattice sl = make_sl(PK_LATTICE_TRI, 4, 4);
    pk_enum *e = pk_enum_create(&sl, 16, NULL);
    assert_non_null(e);
    size_t total = 0;
    for (size_t n = 1; n <= 16; n++)
        total += pk_enum_counts(e, n).n_unique;
    assert_int_equal(total, pk_enum_n_patterns(e));
    pk_enum_count c = pk_enum_counts(e, 16);
    const uint64_t two16 = (uint64_t)1 << 16;
    assert_int_equal(c.n_hnf, 31);
    assert_int_equal(c.n_colourings, 31 * two16);
    assert_int_equal(c.n_primitive, 24 * (two16 - 256) + 7 * (two16 - 3 * 256 + 2 * 16));
    pk_enum_destroy(e);
}

/* Each enumerated pattern runs: the model built from its cell and the array has the impurities
 * of the HNF order at the expected sites, and the key round-trips through pk_pattern_key and
 * pk_spins_parse. */
static void test_round_trip_model(void **state)
{
    (void)state;
    const struct {
        pk_lattice_kind kind;
        long n, m;
        size_t max_n;
    } cases[] = {
        {PK_LATTICE_TRI, 2, 2, 6},
        {PK_LATTICE_TRI, 2, 1, 5},
        {PK_LATTICE_SQUARE, 0, 2, 6},
    };
    for (size_t c = 0; c < 3; c++) {
        pk_superlattice sl = make_sl(cases[c].kind, cases[c].n, cases[c].m);
        pk_enum *e = pk_enum_create(&sl, cases[c].max_n, NULL);
        assert_non_null(e);
        for (size_t i = 0; i < pk_enum_n_patterns(e); i++) {
            const pk_pattern *p = pk_enum_pattern(e, i);
            assert_true(pk_cell_det(&p->cell) > 0);
            pk_model *m =
                tu_model(sl.kind, p->cell, pk_superlattice_impurities(&sl), 0.1, 1.0, 1.0);
            assert_int_equal(pk_model_n_impurities(m), p->n_sites);
            const pk_mesh *mesh = pk_model_mesh(m);
            for (size_t q = 0; q < p->n_sites; q++) {
                long s[2];
                pk_superlattice_site(&sl, p->hnf, q, s);
                assert_int_equal(pk_model_impurity_node(m, q),
                                 pk_mesh_node_of_site(mesh, s[0], s[1]));
            }
            char key[PK_ENUM_KEY_CAP + 80];
            pk_err err;
            assert_int_equal(pk_pattern_key(m, p->spins, key, sizeof key, &err), PK_OK);
            assert_string_equal(key, p->key);
            signed char sp[PK_ENUM_MAX_SITES];
            assert_int_equal(pk_spins_parse(m, p->key, sp, &err), PK_OK);
            assert_memory_equal(sp, p->spins, p->n_sites);
            pk_model_destroy(m);
        }
        pk_enum_destroy(e);
    }
}

/* -- canonical keys under the group -- */

/* transformed copy of pattern (h, s): s'(y) = f s(g^-1 (y - t)) on g(h), then laid on the
 * supercell with rows 2*(first row), 3*(second row) of g(h) */
static pk_hnf transform_pattern(pk_hnf h, const signed char *s, const pk_sl_op *g, long tu, long tv,
                                int f, signed char *out)
{
    pk_hnf gh = pk_hnf_transform(h, g);
    long r1[2] = {2 * gh.p, 2 * gh.q}, r2[2] = {0, 3 * gh.r};
    pk_hnf big;
    assert_int_equal(pk_hnf_of_basis(r1, r2, &big, NULL), PK_OK);
    const long *o = g->o;
    long det = o[0] * o[3] - o[1] * o[2];
    long inv[4] = {o[3] * det, -o[1] * det, -o[2] * det, o[0] * det};
    for (long i = 0; i < big.p * big.r; i++) {
        long yu = i / big.r - tu, yv = i % big.r - tv;
        long xu = inv[0] * yu + inv[1] * yv, xv = inv[2] * yu + inv[3] * yv;
        out[i] = (signed char)(f * s[pk_hnf_index(h, xu, xv)]);
    }
    return big;
}

/* Random patterns with flat sites (-1, 0, +1) keep their key under every operation of the
 * group, translations and the flip, also when laid on a supercell; mirror images on a chiral
 * array are (in general) different states. */
static void test_key_invariance(void **state)
{
    (void)state;
    uint64_t seed = 42;
    pk_superlattice sls[3] = {make_sl(PK_LATTICE_TRI, 4, 4), make_sl(PK_LATTICE_TRI, 2, 1),
                              make_sl(PK_LATTICE_SQUARE, 0, 2)};
    const pk_hnf cells[3] = {{1, 1, 5}, {2, 1, 3}, {3, 2, 4}};
    for (int c = 0; c < 3; c++) {
        const pk_superlattice *sl = &sls[c];
        size_t chiral = 0;
        for (int trial = 0; trial < 40; trial++) {
            pk_hnf h = cells[trial % 3];
            size_t n = (size_t)(h.p * h.r);
            signed char s[64], t[64 * 6];
            for (size_t i = 0; i < n; i++)
                s[i] = (signed char)((int)(1.5 * (tu_rand(&seed) + 1.0)) - 1);
            char k0[200], k1[200];
            assert_int_equal(pk_pattern_canonical(sl, h, s, NULL, NULL, k0, sizeof k0, NULL),
                             PK_OK);
            for (size_t g = 0; g < sl->n_ops; g++) {
                long tu = (long)(5 * tu_rand(&seed)), tv = (long)(5 * tu_rand(&seed));
                int f = tu_rand(&seed) < 0 ? -1 : 1;
                pk_hnf big = transform_pattern(h, s, &sl->ops[g], tu, tv, f, t);
                assert_int_equal(pk_pattern_canonical(sl, big, t, NULL, NULL, k1, sizeof k1, NULL),
                                 PK_OK);
                if (strcmp(k0, k1) != 0)
                    fail_msg("(%ld,%ld): key %s changed to %s under operation %zu", sl->n, sl->m,
                             k0, k1, g);
            }
            /* a mirror that is not a host symmetry */
            for (size_t g = sl->n_ops; g < sl->n_lattice_ops; g++) {
                pk_hnf big = transform_pattern(h, s, &sl->lattice_ops[g], 0, 0, 1, t);
                pk_pattern_canonical(sl, big, t, NULL, NULL, k1, sizeof k1, NULL);
                chiral += strcmp(k0, k1) != 0;
            }
        }
        if (sl->n_ops < sl->n_lattice_ops)
            assert_true(chiral > 0);
    }
}

/* The canonical form itself: minimal period, representative cell, and what pk_pattern_canonical
 * writes. */
static void test_canonical_form(void **state)
{
    (void)state;
    pk_superlattice sl = make_sl(PK_LATTICE_TRI, 4, 4);
    /* a 4x4 supercell of the striped state (-1)^v: period (1,0),(0,2) */
    pk_hnf h = {4, 0, 4}, period;
    signed char s[16], canon[16];
    for (int i = 0; i < 16; i++)
        s[i] = (i % 4) % 2 ? -1 : 1;
    char key[128];
    assert_int_equal(pk_pattern_canonical(&sl, h, s, &period, canon, key, sizeof key, NULL), PK_OK);
    assert_string_equal(key, "2:1,0,2:+-");
    assert_int_equal(period.p * period.r, 2);
    assert_int_equal(canon[0], 1);
    assert_int_equal(canon[1], -1);
    /* all flat and all down reduce to one site */
    memset(s, 0, sizeof s);
    pk_pattern_canonical(&sl, h, s, NULL, NULL, key, sizeof key, NULL);
    assert_string_equal(key, "1:1,0,1:0");
    memset(s, -1, sizeof s);
    pk_pattern_canonical(&sl, h, s, NULL, NULL, key, sizeof key, NULL);
    assert_string_equal(key, "1:1,0,1:+");
    /* errors */
    pk_err err;
    /* the buffer needs room for the minimal period's key only: "1:1,0,1:+" and the NUL */
    assert_int_equal(pk_pattern_canonical(&sl, h, s, NULL, NULL, key, 10, &err), PK_OK);
    assert_int_equal(pk_pattern_canonical(&sl, h, s, NULL, NULL, key, 9, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "too small"));
    s[3] = 2;
    assert_int_equal(pk_pattern_canonical(&sl, h, s, NULL, NULL, key, sizeof key, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "spin 3"));
    pk_hnf bad = {2, 3, 2};
    assert_int_equal(pk_pattern_canonical(&sl, bad, s, NULL, NULL, key, sizeof key, &err),
                     PK_EINVAL);
}

static void test_parse_key(void **state)
{
    (void)state;
    pk_hnf h;
    signed char s[8];
    pk_err err;
    assert_int_equal(pk_pattern_parse_key("4:1,1,4:++-0", &h, s, 8, &err), PK_OK);
    assert_int_equal(h.p, 1);
    assert_int_equal(h.q, 1);
    assert_int_equal(h.r, 4);
    assert_int_equal(s[2], -1);
    assert_int_equal(s[3], 0);
    const char *bad[] = {
        "4:1,1,4",      "4:1,1,4:++-",  "4:2,2,2:++--", "4:1,4,4:++--",
        "3:1,0,4:++--", "4:1,0,4:++-x", "x:1,0,1:+",    "0:4294967296,0,4294967296:"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        err.code = 0;
        if (pk_pattern_parse_key(bad[i], &h, s, 8, &err) != PK_EINVAL)
            fail_msg("key '%s' was accepted", bad[i]);
        assert_non_null(strstr(err.msg, "key"));
    }
    assert_int_equal(pk_pattern_parse_key("4:1,1,4:++--", &h, s, 3, &err), PK_EINVAL);
}

/* HNFs and cells: the reduced cell spans the HNF's lattice, is reduced and positively oriented;
 * model cells of --hex domains are k x k supercells; SINGLE models get their cell's lattice. */
static void test_cells(void **state)
{
    (void)state;
    pk_superlattice sl = make_sl(PK_LATTICE_TRI, 4, 4);
    pk_err err;
    for (long n = 1; n <= 12; n++)
        for (long p = 1; p <= n; p++)
            for (long q = 0; n % p == 0 && q < n / p; q++) {
                pk_hnf h = {p, q, n / p}, back;
                pk_cell c = pk_superlattice_cell_of_hnf(&sl, h);
                assert_true(pk_cell_det(&c) > 0);
                assert_int_equal(pk_superlattice_hnf_of_cell(&sl, &c, &back, &err), PK_OK);
                assert_true(back.p == h.p && back.q == h.q && back.r == h.r);
                /* reduced: |2 A1.A2| <= min(|A1|^2, |A2|^2) (tri metric, times 2) */
                long n1 = 2 * (c.a11 * c.a11 + c.a11 * c.a12 + c.a12 * c.a12);
                long n2 = 2 * (c.a21 * c.a21 + c.a21 * c.a22 + c.a22 * c.a22);
                long d = 2 * c.a11 * c.a21 + c.a11 * c.a22 + c.a12 * c.a21 + 2 * c.a12 * c.a22;
                assert_true(2 * labs(d) <= (n1 < n2 ? n1 : n2));
            }
    pk_cell hex = pk_cell_hex(16), bad = {5, 0, 0, 4};
    pk_hnf h;
    assert_int_equal(pk_superlattice_hnf_of_cell(&sl, &hex, &h, &err), PK_OK);
    assert_true(h.p == 4 && h.q == 0 && h.r == 4);
    assert_int_equal(pk_superlattice_hnf_of_cell(&sl, &bad, &h, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "not a vector"));
    long r1[2] = {2, 4}, r2[2] = {1, 2};
    assert_int_equal(pk_hnf_of_basis(r1, r2, &h, &err), PK_EINVAL);
    /* SINGLE on a hex domain R: the (R, R) superlattice; on a square domain: (2R, 0) */
    pk_impurities single = {PK_IMP_SINGLE, 0, 0, 0, NULL};
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(5), single, 0.1, 1, 1);
    pk_superlattice s2;
    assert_int_equal(pk_superlattice_of_model(m, &s2, &h, &err), PK_OK);
    assert_true(s2.n == 5 && s2.m == 5 && h.p == 1 && h.r == 1);
    assert_string_equal(s2.group, "D6");
    pk_model_destroy(m);
    m = tu_model(PK_LATTICE_SQUARE, pk_cell_square(3), single, 0.1, 1, 1);
    assert_int_equal(pk_superlattice_of_model(m, &s2, &h, &err), PK_OK);
    assert_true(s2.n == 6 && s2.m == 0);
    pk_model_destroy(m);
    /* a rectangular cell has no 60-degree symmetry; explicit sites have no superlattice */
    m = tu_model(PK_LATTICE_TRI, (pk_cell){6, 0, -3, 6}, single, 0.1, 1, 1);
    assert_int_equal(pk_superlattice_of_model(m, &s2, &h, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "not a triangular"));
    pk_model_destroy(m);
    long sites[2] = {0, 0};
    pk_impurities list = {PK_IMP_SITES, 0, 0, 1, sites};
    m = tu_model(PK_LATTICE_TRI, pk_cell_hex(4), list, 0.1, 1, 1);
    assert_int_equal(pk_superlattice_of_model(m, &s2, &h, &err), PK_EINVAL);
    pk_model_destroy(m);
}

/* Shell tables: distances and sizes of the first shells. */
static void test_shells(void **state)
{
    (void)state;
    const double tri_d[8] = {1, sqrt(3.0), 2, sqrt(7.0), 3, sqrt(12.0), sqrt(13.0), 4};
    const size_t tri_n[8] = {6, 6, 6, 12, 6, 6, 12, 6};
    const double sq_d[8] = {1, sqrt(2.0), 2, sqrt(5.0), sqrt(8.0), 3, sqrt(10.0), sqrt(13.0)};
    const size_t sq_n[8] = {4, 4, 4, 8, 4, 4, 8, 8};
    for (int s = 1; s <= 8; s++) {
        double d;
        size_t n;
        assert_true(pk_shell_info(PK_LATTICE_TRI, s, &d, &n));
        assert_close(d, tri_d[s - 1], 1e-14, 0);
        assert_int_equal(n, tri_n[s - 1]);
        assert_true(pk_shell_info(PK_LATTICE_SQUARE, s, &d, &n));
        assert_close(d, sq_d[s - 1], 1e-14, 0);
        assert_int_equal(n, sq_n[s - 1]);
    }
    assert_false(pk_shell_info(PK_LATTICE_TRI, 0, NULL, NULL));
    assert_false(pk_shell_info(PK_LATTICE_TRI, PK_MAX_SHELLS + 1, NULL, NULL));
    double c[9];
    signed char s[1] = {1};
    pk_err err;
    assert_int_equal(pk_pattern_shell_corr(PK_LATTICE_TRI, (pk_hnf){1, 0, 1}, s, 9, c, &err),
                     PK_EINVAL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_point_groups),
        cmocka_unit_test(test_supercell_counts),
        cmocka_unit_test(test_enum_vs_brute_force),
        cmocka_unit_test(test_enum_bookkeeping),
        cmocka_unit_test(test_enum_small_counts),
        cmocka_unit_test(test_enum_m16),
        cmocka_unit_test(test_round_trip_model),
        cmocka_unit_test(test_key_invariance),
        cmocka_unit_test(test_canonical_form),
        cmocka_unit_test(test_parse_key),
        cmocka_unit_test(test_cells),
        cmocka_unit_test(test_shells),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
