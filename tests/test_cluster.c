/* Cluster expansion: orbits against brute-force symmetry images, correlations of the named states
 * against ISING-STATES.md and hand derivations, agreement with the J1-J3 shell features, a
 * synthetic catalog fitted back within errors, MIP ground states at the corners of the Tanaka
 * phase diagram, annealing against the MIP, and bad input. */
#include "testutil.h"

#include <stdlib.h>
#include <string.h>

#include "pucker/cluster.h"
#include "pucker/fourier.h"
#include "theory/fourier_internal.h"

static pk_superlattice sl_of(pk_lattice_kind kind, long n, long m)
{
    pk_superlattice sl;
    assert_int_equal(pk_superlattice_init(kind, n, m, &sl, NULL), PK_OK);
    return sl;
}

static pk_cluster_set *set_of(const pk_superlattice *sl, double pairs, double quads)
{
    pk_cluster_spec sp = {pairs, quads};
    pk_err err;
    pk_cluster_set *cs = pk_cluster_set_create(sl, &sp, &err);
    if (!cs)
        fail_msg("%s", err.msg);
    return cs;
}

/* -- orbits -- */

typedef long pts4[PK_CLUSTER_MAX_BODY][2];

static long nrm(pk_lattice_kind k, long u, long v)
{
    return k == PK_LATTICE_TRI ? u * u + u * v + v * v : u * u + v * v;
}

/* Is set b (n points, any order) equal to g(a) + t for some op g and translation t? */
static int equivalent(const pk_superlattice *sl, const long (*a)[2], const long (*b)[2], size_t n)
{
    for (size_t g = 0; g < sl->n_ops; g++) {
        const long *o = sl->ops[g].o;
        long ga[PK_CLUSTER_MAX_BODY][2];
        for (size_t i = 0; i < n; i++) {
            ga[i][0] = o[0] * a[i][0] + o[1] * a[i][1];
            ga[i][1] = o[2] * a[i][0] + o[3] * a[i][1];
        }
        for (size_t k = 0; k < n; k++) { /* t maps ga[k] onto b[0] */
            long t0 = b[0][0] - ga[k][0], t1 = b[0][1] - ga[k][1];
            int all = 1;
            for (size_t i = 0; i < n && all; i++) {
                int found = 0;
                for (size_t j = 0; j < n && !found; j++)
                    found = ga[i][0] + t0 == b[j][0] && ga[i][1] + t1 == b[j][1];
                all = found;
            }
            if (all)
                return 1;
        }
    }
    return 0;
}

/* Brute force: every cluster of n points containing the origin with all distances^2 <= r2, as
 * unordered sets (points listed in index order of a box scan); classes under equivalent(). The
 * multiplicity of a class is its number of origin-containing clusters divided by n (each cluster
 * of n distinct points has exactly n translates that contain the origin). */
static void check_orbits(pk_lattice_kind kind, long an, long am, double pairs, double quads)
{
    pk_superlattice sl = sl_of(kind, an, am);
    pk_cluster_set *cs = set_of(&sl, pairs, quads);
    for (size_t nb = 2; nb <= 4; nb += 2) {
        double cut = nb == 2 ? pairs : quads;
        long r2 = (long)floor(cut * cut + 1e-9), lim = (long)ceil(cut) * 2 + 1;
        long box[400][2];
        size_t nbx = 0;
        for (long u = -lim; u <= lim; u++)
            for (long v = -lim; v <= lim; v++)
                if (nrm(kind, u, v) <= r2)
                    box[nbx][0] = u, box[nbx][1] = v, nbx++;
        assert_true(nbx < 400);
        size_t cap = 20000, nc = 0;
        long(*cl)[PK_CLUSTER_MAX_BODY][2] = malloc(cap * sizeof *cl);
        for (size_t i = 0; i < nbx; i++)
            for (size_t j = i + 1; j < nbx; j++)
                for (size_t k = nb == 2 ? nbx : j + 1; k < nbx + (nb == 2); k++)
                    for (size_t l = nb == 2 ? nbx : k + 1; l < nbx + (nb == 2); l++) {
                        size_t id[4] = {i, j, k, l}; /* pairs: one pass with k = l = nbx */
                        size_t use = nb;
                        int has0 = 0, ok = 1;
                        for (size_t x = 0; x < use; x++)
                            has0 |= box[id[x]][0] == 0 && box[id[x]][1] == 0;
                        for (size_t x = 0; x < use && ok; x++)
                            for (size_t y = x + 1; y < use && ok; y++)
                                ok = nrm(kind, box[id[x]][0] - box[id[y]][0],
                                         box[id[x]][1] - box[id[y]][1]) <= r2;
                        if (!has0 || !ok)
                            continue;
                        assert_true(nc < cap);
                        for (size_t x = 0; x < use; x++)
                            cl[nc][x][0] = box[id[x]][0], cl[nc][x][1] = box[id[x]][1];
                        nc++;
                    }
        /* classes */
        int *cls = malloc(nc * sizeof *cls);
        int n_cls = 0;
        for (size_t i = 0; i < nc; i++) {
            cls[i] = -1;
            for (size_t j = 0; j < i && cls[i] < 0; j++)
                if (equivalent(&sl, (const long(*)[2])cl[j], (const long(*)[2])cl[i], nb))
                    cls[i] = cls[j];
            if (cls[i] < 0)
                cls[i] = n_cls++;
        }
        size_t n_orb = 0;
        for (size_t a = 0; a < pk_cluster_set_n_orbits(cs); a++)
            n_orb += pk_cluster_set_orbit(cs, a)->n_body == nb;
        assert_int_equal(n_orb, (size_t)n_cls);
        /* each orbit's representative is in one class with the multiplicity of that class */
        for (size_t a = 0; a < pk_cluster_set_n_orbits(cs); a++) {
            const pk_cluster_orbit *o = pk_cluster_set_orbit(cs, a);
            if (o->n_body != nb)
                continue;
            int c = -1;
            for (size_t i = 0; i < nc && c < 0; i++)
                if (equivalent(&sl, (const long(*)[2])cl[i], (const long(*)[2])o->points, nb))
                    c = cls[i];
            assert_true(c >= 0);
            size_t in = 0;
            for (size_t i = 0; i < nc; i++)
                in += cls[i] == c;
            assert_int_equal(o->multiplicity * nb, in);
            pts4 mem[PK_SL_MAX_OPS];
            assert_int_equal(pk_cluster_set_members(cs, a, mem, PK_SL_MAX_OPS), o->multiplicity);
            for (size_t k = 0; k < o->multiplicity; k++) /* every image is in the class */
                assert_true(
                    equivalent(&sl, (const long(*)[2])mem[k], (const long(*)[2])o->points, nb));
        }
        free(cls);
        free(cl);
    }
    pk_cluster_set_destroy(cs);
}

static void test_orbits_bruteforce(void **state)
{
    (void)state;
    check_orbits(PK_LATTICE_TRI, 4, 4, 3.0, 2.0);    /* D6 */
    check_orbits(PK_LATTICE_TRI, 2, 1, 3.0, 2.0);    /* C6: a chiral array */
    check_orbits(PK_LATTICE_SQUARE, 0, 4, 3.0, 2.0); /* D4 */
}

/* The pair shells by hand: on a triangular superlattice with D6 the shells at 1, sqrt3, 2 have 6
 * vectors (3 pairs per impurity) and the one at sqrt7 has 12 (6 pairs) in one orbit (the mirror
 * maps (2,1) onto (1,2)); with C6 only, it splits into two orbits of 3. */
static void test_pair_shells(void **state)
{
    (void)state;
    const double d[4] = {1, sqrt(3), 2, sqrt(7)};
    pk_superlattice sl = sl_of(PK_LATTICE_TRI, 4, 4);
    assert_int_equal(sl.n_ops, 12);
    pk_cluster_set *cs = set_of(&sl, 2.7, 0);
    assert_int_equal(pk_cluster_set_n_orbits(cs), 4);
    for (size_t a = 0; a < 4; a++) {
        assert_close(pk_cluster_set_orbit(cs, a)->diameter, d[a], 0, 1e-12); /* round-off */
        assert_int_equal(pk_cluster_set_orbit(cs, a)->multiplicity, a == 3 ? 6 : 3);
    }
    assert_string_equal(pk_cluster_set_orbit(cs, 0)->name, "pair1");
    pk_cluster_set_destroy(cs);
    sl = sl_of(PK_LATTICE_TRI, 2, 1);
    assert_int_equal(sl.n_ops, 6);
    cs = set_of(&sl, 2.7, 0);
    assert_int_equal(pk_cluster_set_n_orbits(cs), 5);
    assert_int_equal(pk_cluster_set_orbit(cs, 3)->multiplicity, 3);
    assert_int_equal(pk_cluster_set_orbit(cs, 4)->multiplicity, 3);
    pk_cluster_set_destroy(cs);
}

/* -- correlations of the named states (ISING-STATES.md formulas, m = u, n = v) -- */

static int f4(long i)
{
    long r = ((i % 4) + 4) % 4;
    return r < 2 ? 1 : -1;
}

static long fl2(long n)
{
    return n >= 0 ? n / 2 : -((-n + 1) / 2);
}

static signed char tri_state(int i, long m, long n)
{
    switch (i) {
    case 0:
        return 1;
    case 1:
        return n % 2 ? -1 : 1;
    case 2:
        return ((m - n) % 3 + 3) % 3 == 0 ? -1 : 1;
    case 3:
        return (signed char)f4(n);
    case 4:
        return ((m - fl2(n)) % 2 + 2) % 2 ? -1 : 1;
    case 5:
        return (signed char)f4(m - fl2(n));
    default:
        return (signed char)f4(m + fl2(n));
    }
}

static void test_named_state_corr(void **state)
{
    (void)state;
    const double(*c)[3] = tu_ising_state_corr; /* the table of ISING-STATES.md */
    pk_superlattice sl = sl_of(PK_LATTICE_TRI, 4, 4);
    pk_cluster_set *cs = set_of(&sl, 2.0, sqrt(3.0));
    /* the rhombus of four nearest neighbours (short diagonal 1, long sqrt3) */
    size_t rh = SIZE_MAX;
    for (size_t a = 0; a < pk_cluster_set_n_orbits(cs); a++) {
        pts4 mem[PK_SL_MAX_OPS];
        size_t nm = pk_cluster_set_members(cs, a, mem, PK_SL_MAX_OPS);
        for (size_t k = 0; k < nm; k++)
            if (pk_cluster_set_orbit(cs, a)->n_body == 4 && mem[k][1][0] == 0 &&
                mem[k][1][1] == 1 && mem[k][2][0] == 1 && mem[k][2][1] == 0 && mem[k][3][0] == 1 &&
                mem[k][3][1] == 1)
                rh = a;
    }
    assert_true(rh != SIZE_MAX);
    assert_int_equal(pk_cluster_set_orbit(cs, rh)->multiplicity, 3);
    /* rhombus correlations by hand (three orientations, see the derivation in docs/cluster.md):
     * ferro 1; striped (-1)^n: +1 in every orientation; zigzag: +1, -1, +1 -> 1/3 */
    const double rhombus[7] = {1, 1, NAN, NAN, 1. / 3, NAN, NAN};
    const long k = 24; /* 24 x 24 fits every state (k = 0 mod 8 and mod 3) */
    pk_hnf h = {k, 0, k};
    signed char *s = malloc((size_t)(k * k));
    for (int i = 0; i < 7; i++) {
        for (long u = 0; u < k; u++)
            for (long v = 0; v < k; v++)
                s[u * k + v] = tri_state(i, u, v);
        double corr[PK_CLUSTER_MAX_ORBITS];
        assert_int_equal(pk_cluster_corr(cs, h, s, corr, NULL), PK_OK);
        for (int sh = 0; sh < 3; sh++) /* sums of +-1 over 24^2 * 3 pairs: exact to 1e-15 */
            assert_close(corr[sh], c[i][sh], 0, 1e-14);
        if (!isnan(rhombus[i]))
            assert_close(corr[rh], rhombus[i], 0, 1e-14);
    }
    free(s);
    pk_cluster_set_destroy(cs);
}

/* Features of pairs to distance 2 are the J1-J3 features of ising.h (a second implementation,
 * supercell.c's shell correlations), for every pattern up to 8 sites on tri (4,4) and square
 * (0,4). */
static void test_features_match_ising(void **state)
{
    (void)state;
    const pk_lattice_kind kinds[2] = {PK_LATTICE_TRI, PK_LATTICE_SQUARE};
    const long arr[2][2] = {{4, 4}, {0, 4}};
    for (int t = 0; t < 2; t++) {
        pk_superlattice sl = sl_of(kinds[t], arr[t][0], arr[t][1]);
        pk_cluster_set *cs = set_of(&sl, 2.0, 0);
        assert_int_equal(pk_cluster_set_n_orbits(cs), 3);
        pk_enum *e = pk_enum_create(&sl, 8, NULL);
        assert_non_null(e);
        for (size_t i = 0; i < pk_enum_n_patterns(e); i++) {
            const pk_pattern *p = pk_enum_pattern(e, i);
            double f[PK_CLUSTER_MAX_ORBITS], phi[3];
            int flat = 1;
            assert_int_equal(pk_cluster_features_key(cs, p->key, f, &flat, NULL), PK_OK);
            assert_false(flat);
            assert_int_equal(pk_ising_key_phi(kinds[t], p->key, 3, phi, NULL, NULL), PK_OK);
            for (int sh = 0; sh < 3; sh++) /* both exact rationals: round-off only */
                assert_close(f[sh], phi[sh], 0, 1e-13);
        }
        pk_enum_destroy(e);
        pk_cluster_set_destroy(cs);
    }
}

/* -- fits -- */

/* Gaussian numbers (Box-Muller) from the tests' deterministic uniform generator. */
static double gauss(uint64_t *st)
{
    double u1 = 0.5 * (tu_rand(st) + 1), u2 = 0.5 * (tu_rand(st) + 1);
    if (u1 < 1e-300)
        u1 = 1e-300;
    return sqrt(-2 * log(u1)) * cos(2 * M_PI * u2);
}

/* A synthetic catalog: every pattern up to 10 sites on tri (4,4) with energies from known ECIs
 * (pairs to 3 and the quads to sqrt3) plus Gaussian noise sigma; fitted back, each ECI must lie
 * within 4 of its standard errors of the truth (a 6e-5 chance per ECI to fail by noise; the seed is
 * fixed), the error estimates must be of the size the design implies, and the LOO RMS near sigma.
 */
static void test_synthetic_fit(void **state)
{
    (void)state;
    pk_superlattice sl = sl_of(PK_LATTICE_TRI, 4, 4);
    pk_cluster_set *cs = set_of(&sl, 3.0, sqrt(3.0));
    size_t no = pk_cluster_set_n_orbits(cs);
    assert_true(no >= 6 && no <= 12);
    pk_enum *en = pk_enum_create(&sl, 10, NULL);
    size_t n = pk_enum_n_patterns(en);
    double *f = malloc(n * no * sizeof *f), *e = malloc(n * sizeof *e), *e0 = malloc(n * sizeof *e);
    double truth[PK_CLUSTER_MAX_ORBITS];
    for (size_t a = 0; a < no; a++) /* decaying, alternating: like elastic couplings */
        truth[a] = 1e-3 * (a % 2 ? -1 : 1) / (double)(1 + a * a);
    const double E0 = 0.1691, sigma = 1e-6;
    uint64_t st = 12345;
    for (size_t i = 0; i < n; i++) {
        assert_int_equal(
            pk_cluster_features_key(cs, pk_enum_pattern(en, i)->key, &f[i * no], NULL, NULL),
            PK_OK);
        e0[i] = E0;
        for (size_t a = 0; a < no; a++)
            e0[i] += truth[a] * f[i * no + a];
        e[i] = e0[i] + sigma * gauss(&st);
    }
    pk_cluster_fit_opts o = pk_cluster_fit_opts_default();
    pk_cluster_fit r;
    /* noiseless: exact recovery (round-off of O(1e-3) energies on a well-conditioned design) */
    assert_int_equal(pk_cluster_fit_run(n, no, f, e0, NULL, &o, &r, NULL), PK_OK);
    assert_int_equal(r.n_selected, no);
    assert_close(r.e0, E0, 0, 1e-13);
    for (size_t a = 0; a < no; a++)
        assert_close(r.eci[a], truth[a], 0, 1e-13);
    assert_close(r.cv_rmse, 0, 0, 1e-13);
    /* noisy */
    assert_int_equal(pk_cluster_fit_run(n, no, f, e, NULL, &o, &r, NULL), PK_OK);
    assert_true(fabs(r.e0 - E0) <= 4 * r.e0_err);
    for (size_t a = 0; a < no; a++) {
        if (!(fabs(r.eci[a] - truth[a]) <= 4 * r.eci_err[a]))
            fail_msg("ECI %zu = %g +- %g, truth %g", a, r.eci[a], r.eci_err[a], truth[a]);
        /* an error bar is sigma over sqrt(n) times a design factor: below sigma, above
         * sigma / (10 sqrt n) for correlations of size 1/3 on a few hundred patterns */
        assert_true(r.eci_err[a] < sigma && r.eci_err[a] > sigma / (10 * sqrt((double)n)));
    }
    /* LOO RMS of a correct model with p << n parameters is sigma (1 + O(p/n)); 25% covers the
     * sampling spread of the RMS of n >= 200 Gaussians (1/sqrt(2n) ~ 5%) and p/n */
    assert_true(n >= 200);
    assert_close(r.cv_rmse, sigma, 0.25, 0);
    assert_close(r.rms_residual, sigma, 0.25, 0);
    /* sparse truth: forward selection picks the clusters with ECIs far above the noise and keeps
     * the LOO RMS near sigma */
    double sparse[PK_CLUSTER_MAX_ORBITS] = {0};
    sparse[0] = 2e-4, sparse[2] = -5e-5, sparse[no - 1] = 3e-5;
    for (size_t i = 0; i < n; i++) {
        e[i] = E0 + sigma * gauss(&st);
        for (size_t a = 0; a < no; a++)
            e[i] += sparse[a] * f[i * no + a];
    }
    o.select = 1;
    assert_int_equal(pk_cluster_fit_run(n, no, f, e, NULL, &o, &r, NULL), PK_OK);
    int found[3] = {0, 0, 0};
    for (size_t k = 0; k < r.n_selected; k++) {
        found[0] |= r.orbit[k] == 0;
        found[1] |= r.orbit[k] == 2;
        found[2] |= r.orbit[k] == no - 1;
    }
    assert_true(found[0] && found[1] && found[2]);
    assert_close(r.cv_rmse, sigma, 0.25, 0);
    free(f);
    free(e);
    free(e0);
    pk_enum_destroy(en);
    pk_cluster_set_destroy(cs);
}

/* -- ground states -- */

/* A J1-J3 model as a fit of the pair orbits to distance 2 (pair1..pair3 = J1..J3). */
static pk_cluster_fit j123(double j1, double j2, double j3)
{
    pk_cluster_fit f;
    memset(&f, 0, sizeof f);
    f.n_orbits = 3;
    f.n_selected = 3;
    f.orbit[0] = 0, f.orbit[1] = 1, f.orbit[2] = 2;
    f.eci[0] = j1, f.eci[1] = j2, f.eci[2] = j3;
    return f;
}

/* Canonical key of spins on h. */
static void key_of(const pk_superlattice *sl, pk_hnf h, const signed char *s, char *key, size_t cap)
{
    assert_int_equal(pk_pattern_canonical(sl, h, s, NULL, NULL, key, cap, NULL), PK_OK);
}

/* For a point inside each region of the Tanaka-Uryu phase diagram (chosen where that state is
 * below the six others by ISING-STATES.md's energies e = 3 sum J_s c_s), the proved MIP ground
 * state on a supercell that holds the state (all 2^N patterns of it compete: the 16-site cell of
 * rows (4,0), (2,4) holds states 1, 2, 4-7; uud gets 6 x 6) is that state, with that energy. */
static void test_mip_tanaka(void **state)
{
    (void)state;
    const struct {
        const char *name;
        double j[3], e;
    } pts[7] = {
        {"ferro", {-1, -1, -1}, -9},          {"striped", {0.25, 0.25, -0.25}, -1.25},
        {"uud", {-0.5, -1, 1}, -3.5},         {"double-striped", {-1, 1, 0}, -2},
        {"zigzag", {1, 0.25, 0.25}, -1},      {"rhombic", {0.25, 0.25, 0.25}, -0.5},
        {"double-zigzag", {-1, -0.5, 1}, -2},
    };
    pk_superlattice sl = sl_of(PK_LATTICE_TRI, 4, 4);
    pk_cluster_set *cs = set_of(&sl, 2.0, 0);
    pk_cluster_mip_opts mo = pk_cluster_mip_opts_default();
    for (int i = 0; i < 7; i++) {
        pk_cluster_fit f = j123(pts[i].j[0], pts[i].j[1], pts[i].j[2]);
        /* uud needs 3 | the cell; the others fit the 16-site cell of rows (4,0), (2,4) */
        pk_hnf h = {6, 0, 6};
        const long r1[2] = {4, 0}, r2[2] = {2, 4};
        if (i != 2)
            assert_int_equal(pk_hnf_of_basis(r1, r2, &h, NULL), PK_OK);
        signed char s[64];
        double best;
        int proved = 0;
        pk_err err;
        if (pk_cluster_mip_ground_state(cs, &f, h, &mo, s, &best, &proved, &err) != PK_OK)
            fail_msg("%s", err.msg);
        assert_true(proved);
        char best_key[256];
        key_of(&sl, h, s, best_key, sizeof best_key);
        const char *name = pk_ising_state_name(PK_LATTICE_TRI, 4, 4, best_key);
        if (!name || strcmp(name, pts[i].name) != 0)
            fail_msg("J = (%g, %g, %g): MIP ground state %s (%s), want %s", pts[i].j[0],
                     pts[i].j[1], pts[i].j[2], best_key, name ? name : "unnamed", pts[i].name);
        assert_close(best, pts[i].e, 0, 1e-12); /* sums of +-J/N: round-off */
    }
    pk_cluster_set_destroy(cs);
}

/* Annealing meets the MIP on 8 x 8 and finds zigzag on a 48 x 48 cell (2,304 impurities) at a
 * zigzag point, energy e = 3 (J1 c1 + J2 c2 + J3 c3) of ISING-STATES.md. */
static void test_anneal(void **state)
{
    (void)state;
    pk_superlattice sl = sl_of(PK_LATTICE_TRI, 4, 4);
    pk_cluster_set *cs = set_of(&sl, 2.0, 0);
    pk_cluster_fit f = j123(1, 0.25, 0.25);
    const double e_zz = 3 * (-1. / 3 + 0.25 / 3 - 0.25 / 3);
    pk_cluster_anneal_opts ao = pk_cluster_anneal_opts_default();
    signed char s8[64];
    double e;
    assert_int_equal(pk_cluster_anneal(cs, &f, (pk_hnf){8, 0, 8}, &ao, s8, &e, NULL), PK_OK);
    assert_close(e, e_zz, 0, 1e-12);
    const long k = 48;
    signed char *s = malloc((size_t)(k * k));
    /* domains of the three zigzag orientations coarsen slowly: 3,000 sweeps from t = 9 left walls
     * (E/M -0.957); 20,000 from t = 2 (about the ordering temperature of J1 = 1) anneal them out
     * (measured: 3 s) */
    ao.n_sweeps = 20000;
    ao.n_restarts = 1;
    ao.t_start = 2;
    assert_int_equal(pk_cluster_anneal(cs, &f, (pk_hnf){k, 0, k}, &ao, s, &e, NULL), PK_OK);
    assert_close(e, e_zz, 0, 1e-12);
    char key[64];
    key_of(&sl, (pk_hnf){k, 0, k}, s, key, sizeof key);
    assert_string_equal(pk_ising_state_name(PK_LATTICE_TRI, 4, 4, key), "zigzag");
    free(s);
    pk_cluster_set_destroy(cs);
}

/* -- bad input -- */

static void expect_msg(int rc, const pk_err *err, const char *part)
{
    assert_int_equal(rc, PK_EINVAL);
    if (!strstr(err->msg, part))
        fail_msg("message '%s' lacks '%s'", err->msg, part);
}

static void test_bad_input(void **state)
{
    (void)state;
    pk_err err;
    pk_cluster_spec sp;
    expect_msg(pk_cluster_spec_parse("", &sp, &err), &err, "empty");
    expect_msg(pk_cluster_spec_parse("pairs", &sp, &err), &err, "BODY=CUTOFF");
    expect_msg(pk_cluster_spec_parse("pairs=x", &sp, &err), &err, "'x'");
    expect_msg(pk_cluster_spec_parse("pairs=99", &sp, &err), &err, "'99'");
    expect_msg(pk_cluster_spec_parse("sextets=2", &sp, &err), &err, "sextets");
    expect_msg(pk_cluster_spec_parse("triplets=2", &sp, &err), &err, "z -> -z");
    assert_int_equal(pk_cluster_spec_parse("quads=1.8,pairs=2.5", &sp, &err), PK_OK);
    assert_close(sp.pair_cutoff, 2.5, 0, 0);
    assert_close(sp.quad_cutoff, 1.8, 0, 0);
    pk_superlattice sl = sl_of(PK_LATTICE_TRI, 4, 4);
    pk_cluster_spec none = {0.5, 1.0};
    assert_null(pk_cluster_set_create(&sl, &none, &err));
    expect_msg(err.code, &err, "no cluster");
    /* a cluster that does not fit the cell: the pair at distance 2 = 2 b1 wraps onto itself in
     * the 2 x 2 cell */
    pk_cluster_set *cs = set_of(&sl, 2.0, 0);
    pk_cluster_fit f = j123(1, 0, 0.5);
    signed char s[4] = {1, 1, 1, 1};
    double e;
    expect_msg(pk_cluster_mip_ground_state(cs, &f, (pk_hnf){2, 0, 2}, &(pk_cluster_mip_opts){1}, s,
                                           &e, NULL, &err),
               &err, "does not fit");
    pk_cluster_anneal_opts ao = pk_cluster_anneal_opts_default();
    expect_msg(pk_cluster_anneal(cs, &f, (pk_hnf){2, 0, 2}, &ao, s, &e, &err), &err,
               "does not fit");
    expect_msg(pk_cluster_energy(cs, &f, (pk_hnf){2, 0, 2}, s, &e, &err), &err, "pair3");
    /* underdetermined fits: never more parameters than data */
    pk_cluster_fit_opts o = pk_cluster_fit_opts_default();
    pk_cluster_fit r;
    double x[4 * 3] = {3, 3, 3, -1, -1, 3, -1, 3, -1, 1, -1, -1};
    double en[4] = {1, 2, 3, 4};
    expect_msg(pk_cluster_fit_run(0, 3, x, en, NULL, &o, &r, &err), &err, "no minima");
    expect_msg(pk_cluster_fit_run(1, 3, x, en, NULL, &o, &r, &err), &err, "underdetermined");
    expect_msg(pk_cluster_fit_run(4, 3, x, en, NULL, &o, &r, &err), &err, "4 parameters");
    /* five rows but rank 3 < 4: rows repeat */
    double xr[5 * 3] = {3, 3, 3, -1, -1, 3, 3, 3, 3, -1, -1, 3, -1, -1, 3};
    double er[5] = {1, 2, 1.1, 2.1, 2.05};
    expect_msg(pk_cluster_fit_run(5, 3, xr, er, NULL, &o, &r, &err), &err, "rank");
    o.select = 1;
    expect_msg(pk_cluster_fit_run(2, 3, x, en, NULL, &o, &r, &err), &err, "at least 3");
    pk_cluster_set_destroy(cs);
}

/* -- the long-range term of the Fourier theory -- */

static pk_cluster_set *fourier_set(const pk_superlattice *sl, double pairs, int n, double gamma)
{
    pk_cluster_spec sp = {pairs, 0};
    pk_cluster_fourier_opts fo = pk_cluster_fourier_opts_default();
    fo.enabled = 1;
    fo.n = n;
    fo.gamma = gamma;
    pk_err err;
    pk_cluster_set *cs = pk_cluster_set_create_fourier(sl, &sp, &fo, &err);
    if (!cs)
        fail_msg("%s", err.msg);
    return cs;
}

/* The column against the theory module (fourier.c: its own mode list, structure factors, the
 * matrices D and C of Eq. (quad) and their truncation in its own integer coordinates): for the
 * states fourier.c knows, F g0^4 = x^T (D + gamma C) x with x the real basis of f(K) = s(K),
 * s(K) = (1/N) sum_j s_j exp(-i K.r_j) over the period cell's sites. fourier.c's impurity
 * spacing is sqrt3 R (tri) or 2R (square): R = 1/sqrt3 or 1/2 gives |b1| = 1. The pattern is laid
 * on a 24 x 24 (tri) or 8 x 8 (square) cell here, not its period cell: F is intrinsic. */
static void test_fourier_vs_theory(void **state)
{
    (void)state;
    const struct {
        pk_lattice_kind kind;
        pk_fourier_pattern pat;
        int tri_index; /* tri_state(), or for square: 0 ferro, 1 striped, 2 checkerboard */
    } cases[] = {
        {PK_LATTICE_TRI, PK_PATTERN_FERRO, 0},      {PK_LATTICE_TRI, PK_PATTERN_STRIPED, 1},
        {PK_LATTICE_TRI, PK_PATTERN_ZIGZAG, 4},     {PK_LATTICE_SQUARE, PK_PATTERN_FERRO, 0},
        {PK_LATTICE_SQUARE, PK_PATTERN_STRIPED, 1}, {PK_LATTICE_SQUARE, PK_PATTERN_CHECKERBOARD, 2},
    };
    const double gamma = 20;
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++)
        for (int n = 1; n <= 3; n++) {
            const int tri = cases[c].kind == PK_LATTICE_TRI;
            pk_superlattice sl = sl_of(cases[c].kind, tri ? 4 : 0, 4);
            pk_cluster_set *cs = fourier_set(&sl, 0, n, gamma);
            assert_int_equal(pk_cluster_set_n_orbits(cs), 1);
            assert_true(pk_cluster_set_orbit(cs, 0)->is_fourier);
            const long k = tri ? 24 : 8;
            pk_hnf h = {k, 0, k};
            signed char *sp = malloc((size_t)(k * k));
            for (long u = 0; u < k; u++)
                for (long v = 0; v < k; v++)
                    sp[u * k + v] =
                        tri ? tri_state(cases[c].tri_index, u, v)
                            : (signed char)(cases[c].tri_index == 0   ? 1
                                            : cases[c].tri_index == 1 ? (v % 2 ? -1 : 1)
                                                                      : ((u + v) % 2 ? -1 : 1));
            double F;
            assert_int_equal(pk_cluster_corr(cs, h, sp, &F, NULL), PK_OK);
            free(sp);
            pk_fourier_opts fo = pk_fourier_opts_default();
            fo.lattice = cases[c].kind;
            fo.pattern = cases[c].pat;
            fo.n = n;
            fo.R = tri ? 1 / sqrt(3.0) : 0.5;
            pk_err err;
            pk_fourier *f = pk_fourier_create(&fo, &err);
            if (!f)
                fail_msg("%s", err.msg);
            size_t nm = pk_fourier_n_modes(f), ns = pk_fourier_n_sites(f);
            double *x = calloc(nm, sizeof *x);
            for (size_t p = 0; p < nm / 2; p++) {
                pk_fourier_vec kv;
                assert_int_equal(pk_fourier_pair(f, p, &kv), PK_OK);
                for (size_t j = 0; j < ns; j++) {
                    double r[2];
                    int spin;
                    assert_int_equal(pk_fourier_site(f, j, r, &spin), PK_OK);
                    double ph = kv.kx * r[0] + kv.ky * r[1];
                    x[2 * p] += spin * cos(ph) / (double)ns;
                    x[2 * p + 1] -= spin * sin(ph) / (double)ns;
                }
            }
            const double *D = pk_fourier_bending(f), *C = pk_fourier_coupling_matrix(f);
            double e2 = 0;
            for (size_t i = 0; i < nm; i++) {
                e2 += D[i] * x[i] * x[i];
                for (size_t j = 0; j < nm; j++)
                    e2 += gamma * C[i * nm + j] * x[i] * x[j];
            }
            double g0 = pk_fourier_g0(f), want = e2 / (g0 * g0 * g0 * g0);
            /* sums of <= 10^4 terms of size <= (n g0)^4: round-off ~1e-13 relative; the bending
               part alone is several times F, so an error in either part shows */
            if (fabs(F - want) > 1e-11 * fabs(want))
                fail_msg("%s %s n=%d: column %.15g, theory %.15g", tri ? "tri" : "square",
                         pk_fourier_pattern_name(cases[c].pat), n, F, want);
            free(x);
            pk_fourier_destroy(f);
            pk_cluster_set_destroy(cs);
        }
}

/* The term as a pair interaction on a cell (cluster_cell_terms: j2(d) from the q-sum, one term
 * per pair of impurities, through pk_cluster_energy) against the column (the sum of |s(q)|^2
 * Vq over the cell's wavevectors, through pk_cluster_corr), for random patterns on cells of
 * 16, 18 and 144 impurities and truncations 1 and 4 (a second route to the same number), and the
 * MIP ground state of J1 + the term on a 4 x 4 cell against all 2^15 patterns of that cell. */
static void test_fourier_cell(void **state)
{
    (void)state;
    pk_superlattice sl = sl_of(PK_LATTICE_TRI, 4, 4);
    const pk_hnf cells[] = {{4, 0, 4}, {3, 1, 6}, {12, 0, 12}};
    uint64_t st = 99;
    for (int n = 1; n <= 4; n += 3) {
        pk_cluster_set *cs = fourier_set(&sl, 1.0, n, 20);
        assert_int_equal(pk_cluster_set_n_orbits(cs), 2);
        pk_cluster_fit fit;
        memset(&fit, 0, sizeof fit);
        fit.n_orbits = 2;
        fit.n_selected = 1;
        fit.orbit[0] = 1; /* the fourier term alone, amplitude 1 */
        fit.eci[0] = 1;
        for (size_t c = 0; c < sizeof cells / sizeof cells[0]; c++) {
            pk_hnf h = cells[c];
            size_t N = (size_t)(h.p * h.r);
            signed char *s = malloc(N);
            for (int rep = 0; rep < 3; rep++) {
                for (size_t i = 0; i < N; i++)
                    s[i] = tu_rand(&st) > 0 ? 1 : -1;
                double corr[2], e;
                assert_int_equal(pk_cluster_corr(cs, h, s, corr, NULL), PK_OK);
                assert_int_equal(pk_cluster_energy(cs, &fit, h, s, &e, NULL), PK_OK);
                /* N^2 terms of size <= max |Vq| / N^2: round-off ~1e-14 relative */
                assert_close(e, corr[1], 1e-11, 0);
            }
            free(s);
        }
        /* MIP of J1 = 0.5 (in units of F's amplitude 1e-2) + F on 4 x 4 against brute force */
        fit.n_selected = 2;
        fit.orbit[0] = 0, fit.orbit[1] = 1;
        fit.eci[0] = 0.5, fit.eci[1] = 1e-2;
        pk_hnf h = {4, 0, 4};
        signed char s[16], best_s[16];
        double best = INFINITY;
        for (unsigned bits = 0; bits < (1u << 15); bits++) {
            s[0] = 1;
            for (int q = 1; q < 16; q++)
                s[q] = (bits >> (q - 1)) & 1 ? -1 : 1;
            double corr[2], e;
            assert_int_equal(pk_cluster_corr(cs, h, s, corr, NULL), PK_OK);
            e = fit.eci[0] * corr[0] * (double)pk_cluster_set_orbit(cs, 0)->multiplicity +
                fit.eci[1] * corr[1];
            if (e < best)
                best = e, memcpy(best_s, s, sizeof s);
        }
        pk_cluster_mip_opts mo = pk_cluster_mip_opts_default();
        double e_mip;
        int proved = 0;
        pk_err err;
        if (pk_cluster_mip_ground_state(cs, &fit, h, &mo, s, &e_mip, &proved, &err) != PK_OK)
            fail_msg("%s", err.msg);
        assert_true(proved);
        /* the energy is recomputed from the spins, so a proved optimum is the brute-force
           minimum to round-off; the two lowest brute-force energies differ by 1.6e-3 (n = 1) and
           0.74 (n = 4), so a wrong state cannot pass */
        assert_close(e_mip, best, 0, 1e-9);
        pk_cluster_set_destroy(cs);
    }
}

/* The flip couplings of the term (what pucker search's model moves use) against the change of
 * F itself: F from pk_cluster_corr is the sum over the cell's wavevectors of |s(q)|^2 Vq(q), a
 * second method next to the real-space pair sum behind the couplings. Random patterns on cells
 * of 16, 18 and 144 impurities, every site flipped. */
static void test_fourier_flip_couplings(void **state)
{
    (void)state;
    pk_superlattice sl = sl_of(PK_LATTICE_TRI, 4, 4);
    const pk_hnf cells[] = {{4, 0, 4}, {3, 1, 6}, {12, 0, 12}, {2, 2, 8}};
    uint64_t st = 7;
    pk_cluster_set *cs = fourier_set(&sl, 1.0, 4, 20);
    pk_cluster_fit fit;
    memset(&fit, 0, sizeof fit);
    fit.n_orbits = 2;
    fit.n_selected = 2;
    fit.orbit[0] = 0, fit.orbit[1] = 1; /* J1 and the term: only the term is in w */
    fit.eci[0] = 0.3, fit.eci[1] = 2.5e-4;
    for (size_t c = 0; c < sizeof cells / sizeof cells[0]; c++) {
        pk_hnf h = cells[c];
        size_t N = (size_t)(h.p * h.r);
        signed char *s = malloc(N);
        double *w = malloc(N * sizeof *w);
        for (size_t i = 0; i < N; i++)
            s[i] = tu_rand(&st) > 0 ? 1 : -1;
        pk_err err;
        if (pk_cluster_fourier_flip_couplings(cs, &fit, h, w, &err) != PK_OK)
            fail_msg("%s", err.msg);
        assert_true(w[0] == 0.0);
        double corr[2];
        assert_int_equal(pk_cluster_corr(cs, h, s, corr, NULL), PK_OK);
        double f0 = corr[1];
        for (size_t q = 0; q < N; q++) {
            long u = (long)q / h.r, v = (long)q % h.r;
            double pred = 0.0;
            for (size_t t = 1; t < N; t++)
                pred += w[t] * s[pk_hnf_index(h, u + (long)t / h.r, v + (long)t % h.r)];
            pred *= -2.0 * s[q];
            s[q] = (signed char)-s[q];
            assert_int_equal(pk_cluster_corr(cs, h, s, corr, NULL), PK_OK);
            s[q] = (signed char)-s[q];
            double want = (double)N * fit.eci[1] * (corr[1] - f0);
            /* both are sums of N terms of size <= N eci max|F| / N: round-off ~1e-13 of
               N eci |F| */
            assert_close(pred, want, 0, 1e-10 * (double)N * fit.eci[1] * fabs(f0));
        }
        free(s);
        free(w);
    }
    /* without the term selected the couplings are zero */
    fit.n_selected = 1;
    double w16[16];
    assert_int_equal(pk_cluster_fourier_flip_couplings(cs, &fit, (pk_hnf){4, 0, 4}, w16, NULL),
                     PK_OK);
    for (int i = 0; i < 16; i++)
        assert_true(w16[i] == 0.0);
    pk_err err;
    expect_msg(pk_cluster_fourier_flip_couplings(cs, &fit, (pk_hnf){2, 3, 3}, w16, &err), &err,
               "bad supercell");
    pk_cluster_set_destroy(cs);
}

/* A synthetic catalog from known ECIs (pairs to distance 2, as J1-J3) plus a known amplitude of
 * the long-range term (n = 4, gamma = 20; the size fitted to tri_4_4_g20_enum) and Gaussian noise
 * sigma, every pattern up to 10 sites on tri (4,4): fitted back exactly without noise, and
 * within 4 standard errors with it. */
static void test_fourier_synthetic(void **state)
{
    (void)state;
    pk_superlattice sl = sl_of(PK_LATTICE_TRI, 4, 4);
    pk_cluster_set *cs = fourier_set(&sl, 2.0, 4, 20);
    size_t no = pk_cluster_set_n_orbits(cs);
    assert_int_equal(no, 4);
    pk_enum *en = pk_enum_create(&sl, 10, NULL);
    size_t n = pk_enum_n_patterns(en);
    double *f = malloc(n * no * sizeof *f), *e = malloc(n * sizeof *e), *e0 = malloc(n * sizeof *e);
    const double truth[4] = {2e-4, -3e-5, 1e-5, 2.3e-7}, E0 = 0.0166, sigma = 1e-6;
    uint64_t st = 4242;
    for (size_t i = 0; i < n; i++) {
        assert_int_equal(
            pk_cluster_features_key(cs, pk_enum_pattern(en, i)->key, &f[i * no], NULL, NULL),
            PK_OK);
        e0[i] = E0;
        for (size_t a = 0; a < no; a++)
            e0[i] += truth[a] * f[i * no + a];
        e[i] = e0[i] + sigma * gauss(&st);
    }
    pk_cluster_fit_opts o = pk_cluster_fit_opts_default();
    pk_cluster_fit r;
    assert_int_equal(pk_cluster_fit_run(n, no, f, e0, NULL, &o, &r, NULL), PK_OK);
    /* noiseless: round-off of 1e-2 energies times the design's condition number (measured
       1.9e4: the F column is ~1e3 times the correlations) is ~1e-13, far inside these bounds */
    assert_true(r.condition < 1e6);
    assert_close(r.e0, E0, 0, 1e-12);
    for (size_t a = 0; a < no; a++)
        assert_close(r.eci[a], truth[a], 1e-6, 0);
    assert_int_equal(pk_cluster_fit_run(n, no, f, e, NULL, &o, &r, NULL), PK_OK);
    for (size_t a = 0; a < no; a++)
        if (!(fabs(r.eci[a] - truth[a]) <= 4 * r.eci_err[a]))
            fail_msg("ECI %zu = %g +- %g, truth %g", a, r.eci[a], r.eci_err[a], truth[a]);
    /* the amplitude is resolved: its error bar far below the value (the noise is 1e-6 per
       impurity, F varies by ~10^2 across patterns) */
    assert_true(r.eci_err[3] < 0.05 * truth[3]);
    assert_close(r.cv_rmse, sigma, 0.25, 0); /* as in test_synthetic_fit */
    free(f);
    free(e);
    free(e0);
    pk_enum_destroy(en);
    pk_cluster_set_destroy(cs);
}

static void test_fourier_bad_input(void **state)
{
    (void)state;
    pk_err err;
    pk_cluster_spec sp;
    pk_cluster_fourier_opts fo;
    expect_msg(pk_cluster_spec_parse("pairs=2,fourier", &sp, &err), &err, "fit --clusters");
    expect_msg(pk_cluster_spec_parse_fourier("fourier=0", &sp, &fo, &err), &err, "1..16");
    expect_msg(pk_cluster_spec_parse_fourier("fourier=17", &sp, &fo, &err), &err, "1..16");
    expect_msg(pk_cluster_spec_parse_fourier("fourier=x", &sp, &fo, &err), &err, "truncation");
    assert_int_equal(pk_cluster_spec_parse_fourier("fourier=3,pairs=2", &sp, &fo, &err), PK_OK);
    assert_true(fo.enabled && fo.n == 3 && fo.gamma == 0 && sp.pair_cutoff == 2);
    assert_int_equal(pk_cluster_spec_parse_fourier("pairs=2", &sp, &fo, &err), PK_OK);
    assert_false(fo.enabled);
    pk_superlattice sl = sl_of(PK_LATTICE_TRI, 4, 4);
    fo = pk_cluster_fourier_opts_default();
    fo.enabled = 1; /* gamma left 0 */
    assert_null(pk_cluster_set_create_fourier(&sl, &sp, &fo, &err));
    expect_msg(err.code, &err, "gamma > 0");
    /* the term couples every pair of a cell: refused beyond 1024 impurities */
    pk_cluster_set *cs = fourier_set(&sl, 0, 1, 20);
    assert_int_equal(pk_cluster_set_fourier_n(cs), 1);
    pk_cluster_fit fit;
    memset(&fit, 0, sizeof fit);
    fit.n_orbits = fit.n_selected = 1;
    fit.eci[0] = 1;
    signed char *s = malloc(33 * 33);
    memset(s, 1, 33 * 33);
    double e;
    expect_msg(pk_cluster_energy(cs, &fit, (pk_hnf){33, 0, 33}, s, &e, &err), &err, "1089");
    free(s);
    pk_cluster_set_destroy(cs);
    /* the default truncation is the host Brillouin zone: 4 for tri (4,4), 2 for square (0,4) */
    cs = fourier_set(&sl, 0, 0, 20);
    assert_int_equal(pk_cluster_set_fourier_n(cs), 4);
    pk_cluster_set_destroy(cs);
    pk_superlattice sq = sl_of(PK_LATTICE_SQUARE, 0, 4);
    cs = fourier_set(&sq, 0, 0, 20);
    assert_int_equal(pk_cluster_set_fourier_n(cs), 2);
    pk_cluster_set_destroy(cs);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_orbits_bruteforce),
        cmocka_unit_test(test_pair_shells),
        cmocka_unit_test(test_named_state_corr),
        cmocka_unit_test(test_features_match_ising),
        cmocka_unit_test(test_synthetic_fit),
        cmocka_unit_test(test_mip_tanaka),
        cmocka_unit_test(test_anneal),
        cmocka_unit_test(test_bad_input),
        cmocka_unit_test(test_fourier_vs_theory),
        cmocka_unit_test(test_fourier_cell),
        cmocka_unit_test(test_fourier_synthetic),
        cmocka_unit_test(test_fourier_flip_couplings),
        cmocka_unit_test(test_fourier_bad_input),
    };
    return cmocka_run_group_tests_name("cluster", tests, NULL, NULL);
}
