/* Tests of the free-boundary sheet (freesheet.h, paper Sec. II and Fig. cappbc(a)): mesh counts
 * and the absence of bending on boundary edges (against a brute-force hinge search), the exact
 * gradient, flat and rigid-motion limits, reproducible annealing, the paper's claim that a free
 * (1,1) sheet forms a cap at a gamma where the periodic (1,1) array stays flat, and the CLI. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pucker/freesheet.h"
#include "pucker/threshold.h"
#include "testutil.h"

static pk_freesheet *sheet(long R, pk_impurities imp, double eps, double gamma)
{
    pk_params p = {eps, 1.0, 0.0};
    p.kappa_tilde = pk_kappa_tilde_for_gamma(PK_LATTICE_TRI, eps, 1.0, gamma, PK_OMEGA0_LINEAR);
    pk_err err = {0, ""};
    pk_freesheet *s = pk_freesheet_create(R, &imp, &p, &err);
    if (!s)
        fail_msg("pk_freesheet_create: %s", err.msg);
    return s;
}

static const pk_impurities ARRAY11 = {PK_IMP_ARRAY, 1, 1, 0, NULL};
static const pk_impurities NONE = {PK_IMP_NONE, 0, 0, 0, NULL};

/* A buckled random state: reference, impurities raised by 0.3, every coordinate moved by up
 * to amp. */
static double *random_state(const pk_freesheet *s, double amp, uint64_t seed)
{
    size_t nn = pk_freesheet_n_nodes(s);
    double *x = malloc(3 * nn * sizeof *x);
    assert_non_null(x);
    pk_freesheet_reference_state(s, x);
    for (size_t i = 0; i < nn; i++) {
        if (pk_freesheet_is_impurity(s, i))
            x[3 * i + 2] += 0.3;
        for (int a = 0; a < 3; a++)
            x[3 * i + a] += amp * tu_rand(&seed);
    }
    return x;
}

static double face_normal(const double *x, const size_t c[3], double n[3])
{
    double e1[3], e2[3];
    for (int a = 0; a < 3; a++) {
        e1[a] = x[3 * c[1] + a] - x[3 * c[0] + a];
        e2[a] = x[3 * c[2] + a] - x[3 * c[0] + a];
    }
    n[0] = e1[1] * e2[2] - e1[2] * e2[1];
    n[1] = e1[2] * e2[0] - e1[0] * e2[2];
    n[2] = e1[0] * e2[1] - e1[1] * e2[0];
    double l = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    for (int a = 0; a < 3; a++)
        n[a] /= l;
    return l;
}

/* Counts from Euler's formula, and E of a random state against a brute-force sum: stretching over
 * all node pairs at reference distance a0, bending over all face pairs that share two corners.
 * A boundary edge has one face, so it can contribute no bending term. */
static void test_mesh_and_boundary(void **state)
{
    (void)state;
    for (long R = 1; R <= 5; R++) {
        pk_impurities imp = R >= 4 ? ARRAY11 : NONE;
        pk_freesheet *s = sheet(R, imp, 0.1, 20.0);
        size_t nn = pk_freesheet_n_nodes(s), nf = pk_freesheet_n_faces(s);
        assert_int_equal(nn, 3 * R * R + 3 * R + 1);
        assert_int_equal(nf, 6 * R * R);
        assert_int_equal(pk_freesheet_n_bonds(s), 9 * R * R + 3 * R);
        assert_int_equal(pk_freesheet_n_hinges(s), 3 * R * (3 * R - 1));
        size_t n_rim = 0;
        for (size_t i = 0; i < nn; i++)
            n_rim += pk_freesheet_is_boundary(s, i);
        assert_int_equal(n_rim, 6 * R);
        /* the bonds not in any hinge are the 6R rim edges */
        unsigned char *in_hinge = calloc(pk_freesheet_n_bonds(s), 1);
        for (size_t h = 0; h < pk_freesheet_n_hinges(s); h++) {
            size_t b, fa, fb;
            pk_freesheet_hinge(s, h, &b, &fa, &fb);
            in_hinge[b] = 1;
        }
        size_t n_free = 0;
        for (size_t b = 0; b < pk_freesheet_n_bonds(s); b++) {
            size_t i, j;
            double a;
            pk_freesheet_bond(s, b, &i, &j, &a);
            if (!in_hinge[b]) {
                n_free++;
                assert_true(pk_freesheet_is_boundary(s, i) && pk_freesheet_is_boundary(s, j));
            }
        }
        free(in_hinge);
        assert_int_equal(n_free, 6 * R);

        double *x = random_state(s, 0.1, 11 + (uint64_t)R);
        pk_energy_parts parts;
        pk_freesheet_energy(s, x, NULL, &parts);
        pk_params p = pk_freesheet_params(s);
        double es = 0.0, eb = 0.0;
        double *ref = malloc(3 * nn * sizeof *ref);
        pk_freesheet_reference_state(s, ref);
        for (size_t i = 0; i < nn; i++)
            for (size_t j = i + 1; j < nn; j++) {
                double d0 = hypot(ref[3 * j] - ref[3 * i], ref[3 * j + 1] - ref[3 * i + 1]);
                if (fabs(d0 - 1.0) > 1e-9) /* nearest neighbours only */
                    continue;
                double a =
                    1.0 + p.eps * (pk_freesheet_is_impurity(s, i) + pk_freesheet_is_impurity(s, j));
                double d[3] = {x[3 * j] - x[3 * i], x[3 * j + 1] - x[3 * i + 1],
                               x[3 * j + 2] - x[3 * i + 2]};
                double L = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
                es += 0.5 * p.k * (L - a) * (L - a);
            }
        for (size_t f = 0; f < nf; f++)
            for (size_t g = f + 1; g < nf; g++) {
                size_t cf[3], cg[3];
                pk_freesheet_face(s, f, cf);
                pk_freesheet_face(s, g, cg);
                int shared = 0;
                for (int a = 0; a < 3; a++)
                    for (int b = 0; b < 3; b++)
                        shared += cf[a] == cg[b];
                if (shared != 2)
                    continue;
                double nf_[3], ng[3];
                face_normal(x, cf, nf_);
                face_normal(x, cg, ng);
                double dd = 0.0;
                for (int a = 0; a < 3; a++)
                    dd += (nf_[a] - ng[a]) * (nf_[a] - ng[a]);
                eb += 0.5 * p.kappa_tilde * dd;
            }
        /* the same sums in another order: round-off only */
        assert_close(parts.stretch, es, 1e-12, 1e-15);
        assert_close(parts.bend, eb, 1e-12, 1e-15);
        free(ref);
        free(x);
        pk_freesheet_destroy(s);
    }
}

/* A pure R = 1 sheet with its centre raised by h: a hexagonal pyramid, computed by hand. The six
 * spokes are the only hinges (each between two adjacent pyramid faces) and the only stretched
 * bonds; the six rim edges keep their length and, having one face each, bend nothing. */
static void test_raised_centre(void **state)
{
    (void)state;
    pk_params p = {0.0, 1.0, 0.7};
    pk_impurities imp = NONE;
    pk_err err;
    pk_freesheet *s = pk_freesheet_create(1, &imp, &p, &err);
    assert_non_null(s);
    double x[21];
    pk_freesheet_reference_state(s, x);
    size_t c = (size_t)pk_freesheet_node_of_site(s, 0, 0);
    double h = 0.4;
    x[3 * c + 2] = h;
    pk_energy_parts parts;
    pk_freesheet_energy(s, x, NULL, &parts);
    /* face centre->rim at angles 0 and 60 deg: normal of (h, up) pyramid faces, by hand */
    double r1[3] = {1.0, 0.0, -h}, r2[3] = {0.5, 0.5 * sqrt(3.0), -h},
           r3[3] = {-0.5, 0.5 * sqrt(3.0), -h};
    double na[3] = {r1[1] * r2[2] - r1[2] * r2[1], r1[2] * r2[0] - r1[0] * r2[2],
                    r1[0] * r2[1] - r1[1] * r2[0]};
    double nb[3] = {r2[1] * r3[2] - r2[2] * r3[1], r2[2] * r3[0] - r2[0] * r3[2],
                    r2[0] * r3[1] - r2[1] * r3[0]};
    double la = sqrt(na[0] * na[0] + na[1] * na[1] + na[2] * na[2]);
    double lb = sqrt(nb[0] * nb[0] + nb[1] * nb[1] + nb[2] * nb[2]);
    double dd = 0.0;
    for (int a = 0; a < 3; a++)
        dd += (na[a] / la - nb[a] / lb) * (na[a] / la - nb[a] / lb);
    assert_close(parts.bend, 6.0 * 0.5 * p.kappa_tilde * dd, 1e-12, 0.0);
    /* spokes of length sqrt(1 + h^2), rest length 1 */
    double dl = sqrt(1.0 + h * h) - 1.0;
    assert_close(parts.stretch, 6.0 * 0.5 * p.k * dl * dl, 1e-12, 0.0);
    pk_freesheet_destroy(s);
}

static void test_gradient(void **state)
{
    (void)state;
    pk_freesheet *s = sheet(5, ARRAY11, 0.1, 20.0);
    size_t n = 3 * pk_freesheet_n_nodes(s);
    double *x = random_state(s, 0.15, 3), *g = malloc(n * sizeof *g);
    double e0 = pk_freesheet_energy(s, x, g, NULL);
    assert_true(e0 > 0.1); /* a genuinely deformed state */
    double gmax = 0.0;
    for (size_t i = 0; i < n; i++)
        gmax = fmax(gmax, fabs(g[i]));
    for (size_t i = 0; i < n; i++) {
        /* central differences: truncation ~h^2 * E''' ~ 1e-10 and round-off ~1e-16 * E/h */
        double h = 1e-5, xi = x[i];
        x[i] = xi + h;
        double ep = pk_freesheet_energy(s, x, NULL, NULL);
        x[i] = xi - h;
        double em = pk_freesheet_energy(s, x, NULL, NULL);
        x[i] = xi;
        assert_close(g[i], (ep - em) / (2.0 * h), 1e-6, 1e-8 * gmax);
    }
    free(x);
    free(g);
    pk_freesheet_destroy(s);
}

static void test_flat_pure_and_rigid(void **state)
{
    (void)state;
    /* pure patch, eps irrelevant: E = 0, gradient 0 */
    pk_freesheet *s = sheet(6, NONE, 0.1, 20.0);
    size_t n = 3 * pk_freesheet_n_nodes(s);
    double *x = malloc(n * sizeof *x), *g = malloc(n * sizeof *g);
    pk_freesheet_reference_state(s, x);
    assert_close(pk_freesheet_energy(s, x, g, NULL), 0.0, 0.0, 1e-28);
    for (size_t i = 0; i < n; i++)
        assert_close(g[i], 0.0, 0.0, 1e-14);
    free(x);
    free(g);
    pk_freesheet_destroy(s);

    /* rigid motions of a buckled state with impurities */
    s = sheet(5, ARRAY11, 0.1, 20.0);
    n = 3 * pk_freesheet_n_nodes(s);
    x = random_state(s, 0.1, 5);
    double *y = malloc(n * sizeof *y);
    double e0 = pk_freesheet_energy(s, x, NULL, NULL);
    /* rotation about the unit axis u by angle t (Rodrigues), then a translation */
    double u[3] = {1.0 / sqrt(14.0), 2.0 / sqrt(14.0), 3.0 / sqrt(14.0)}, t = 0.9;
    double shift[3] = {3.5, -2.25, 7.0};
    for (size_t i = 0; i < n / 3; i++) {
        const double *r = &x[3 * i];
        double ur = u[0] * r[0] + u[1] * r[1] + u[2] * r[2];
        double uxr[3] = {u[1] * r[2] - u[2] * r[1], u[2] * r[0] - u[0] * r[2],
                         u[0] * r[1] - u[1] * r[0]};
        for (int a = 0; a < 3; a++)
            y[3 * i + a] = r[a] * cos(t) + uxr[a] * sin(t) + u[a] * ur * (1.0 - cos(t)) + shift[a];
    }
    assert_close(pk_freesheet_energy(s, y, NULL, NULL), e0, 1e-12, 0.0);
    /* the canonical frame is a rigid motion too */
    pk_freesheet_align(s, y);
    assert_close(pk_freesheet_energy(s, y, NULL, NULL), e0, 1e-12, 0.0);
    double c[3] = {0, 0, 0};
    for (size_t i = 0; i < n / 3; i++)
        for (int a = 0; a < 3; a++)
            c[a] += y[3 * i + a];
    for (int a = 0; a < 3; a++)
        assert_close(c[a] / (double)(n / 3), 0.0, 0.0, 1e-12);
    free(x);
    free(y);
    pk_freesheet_destroy(s);
}

static void test_errors(void **state)
{
    (void)state;
    pk_err err;
    pk_params p = {0.1, 1.0, 0.05};
    pk_impurities a = ARRAY11;
    assert_null(pk_freesheet_create(3, &a, &p, &err)); /* (1,1) needs radius >= 4 */
    assert_int_equal(err.code, PK_EINVAL);
    assert_non_null(strstr(err.msg, "too small"));
    assert_null(pk_freesheet_create(0, &a, &p, &err));
    assert_non_null(strstr(err.msg, "radius"));
    pk_impurities deg = {PK_IMP_ARRAY, 0, 0, 0, NULL};
    assert_null(pk_freesheet_create(8, &deg, &p, &err));
    assert_non_null(strstr(err.msg, "degenerate"));
    long out[2] = {5, 0}, dup[4] = {1, 0, 1, 0};
    pk_impurities so = {PK_IMP_SITES, 0, 0, 1, out}, sd = {PK_IMP_SITES, 0, 0, 2, dup};
    assert_null(pk_freesheet_create(4, &so, &p, &err));
    assert_non_null(strstr(err.msg, "outside"));
    assert_null(pk_freesheet_create(4, &sd, &p, &err));
    assert_non_null(strstr(err.msg, "twice"));
    pk_params bad = {-1.0, 1.0, 0.05};
    assert_null(pk_freesheet_create(4, &a, &bad, &err));
    assert_non_null(strstr(err.msg, "eps"));
    pk_freesheet *s = pk_freesheet_create(4, &a, &p, &err);
    assert_non_null(s);
    /* the (1,1) superlattice is the sites with i - j = 0 mod 3: 19 of the 61 for R = 4 */
    assert_int_equal(pk_freesheet_n_impurities(s), 19);
    pk_freesheet_anneal_opts ao = pk_freesheet_anneal_opts_default();
    ao.friction = 0.0;
    pk_freesheet_anneal_result ar;
    double x[3 * 61];
    pk_freesheet_reference_state(s, x);
    assert_int_equal(pk_freesheet_anneal(s, x, &ao, &ar, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "friction"));
    pk_freesheet_destroy(s);
}

static void test_anneal_reproducible(void **state)
{
    (void)state;
    pk_freesheet *s = sheet(5, ARRAY11, 0.1, 20.0);
    size_t n = 3 * pk_freesheet_n_nodes(s);
    pk_freesheet_anneal_opts ao = pk_freesheet_anneal_opts_default();
    ao.steps = 1500;
    double *x[3];
    pk_freesheet_anneal_result r[3];
    pk_err err;
    for (int k = 0; k < 3; k++) {
        ao.seed = k < 2 ? 42 : 43;
        x[k] = malloc(n * sizeof *x[k]);
        pk_freesheet_reference_state(s, x[k]);
        assert_int_equal(pk_freesheet_anneal(s, x[k], &ao, &r[k], &err), PK_OK);
        assert_true(r[k].quench.converged);
    }
    assert_memory_equal(x[0], x[1], n * sizeof *x[0]); /* same seed: the same bits */
    assert_true(r[0].energy_dynamics_end == r[1].energy_dynamics_end);
    assert_true(r[0].energy_dynamics_end != r[2].energy_dynamics_end); /* another stream */
    for (int k = 0; k < 3; k++)
        free(x[k]);
    pk_freesheet_destroy(s);
}

/* The paper's claim (Sec. II): a (1,1) array that stays flat with relaxed periodic boundaries
 * forms a cap with free boundaries. gamma = 20, eps = 0.1. Measured: periodic gamma_c = 25.98
 * (linear stability, independent of the cell size); the free R = 6 sheet anneals to
 * E = 0.343148 against its flat state's 0.343890, cap height 0.57, sphere radius 29. */
static void test_cap_below_periodic_threshold(void **state)
{
    (void)state;
    const double eps = 0.1, gamma = 20.0;
    double kt = pk_kappa_tilde_for_gamma(PK_LATTICE_TRI, eps, 1.0, gamma, PK_OMEGA0_LINEAR);
    pk_err err;

    /* -- periodic: stable flat state, and a perturbed start relaxes back to flat -- */
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(6), ARRAY11, eps, 1.0, kt);
    pk_threshold_opts to = pk_threshold_opts_default();
    pk_threshold_result tr;
    assert_int_equal(pk_threshold_linear(m, &to, &tr, NULL, NULL, NULL, &err), PK_OK);
    assert_true(tr.has_threshold);
    assert_true(tr.gamma_lo > gamma);
    double *xp = tu_perturbed_state(m, 0.05, 0.0, 9);
    pk_relax_opts ro = pk_relax_opts_default();
    ro.grad_tol = 1e-9;
    pk_relax_result rr;
    assert_int_equal(pk_relax(m, xp, &ro, &rr, &err), PK_OK);
    assert_true(rr.converged);
    size_t nn = pk_model_n_nodes(m);
    double zmin = INFINITY, zmax = -INFINITY;
    for (size_t i = 0; i < nn; i++) {
        zmin = fmin(zmin, xp[3 * i + 2]);
        zmax = fmax(zmax, xp[3 * i + 2]);
    }
    /* flat to the accuracy the gradient tolerance allows (the softest z mode is stiff here) */
    assert_true(zmax - zmin < 1e-6);
    assert_close(rr.energy, tr.flat_energy, 1e-9, 0.0);
    free(xp);
    pk_model_destroy(m);

    /* -- free: the flat state, then the annealed cap below it -- */
    pk_freesheet *s = sheet(6, ARRAY11, eps, gamma);
    size_t n = 3 * pk_freesheet_n_nodes(s);
    double *x = malloc(n * sizeof *x);
    pk_freesheet_relax_opts fo = pk_freesheet_relax_opts_default();
    fo.flat = 1;
    pk_freesheet_relax_result fr;
    pk_freesheet_reference_state(s, x);
    assert_int_equal(pk_freesheet_relax(s, x, &fo, &fr, &err), PK_OK);
    assert_true(fr.converged);
    pk_freesheet_anneal_opts ao = pk_freesheet_anneal_opts_default();
    ao.steps = 5000;
    pk_freesheet_anneal_result ar;
    pk_freesheet_reference_state(s, x);
    assert_int_equal(pk_freesheet_anneal(s, x, &ao, &ar, &err), PK_OK);
    assert_true(ar.quench.converged);
    pk_freesheet_obs ob;
    assert_int_equal(pk_freesheet_observe(s, x, &ob, &err), PK_OK);
    /* the gap (7e-4) is ten orders above the energy error at max |grad| < 1e-9 */
    assert_true(ar.quench.energy < fr.energy - 1e-4);
    assert_true(ob.parts.bend > 1e-3); /* really out of plane, not the flat state */
    assert_true(ob.cap_height > 0.1);
    assert_true(ob.curvature < 0.0);
    assert_true(ob.sphere_radius < 100.0);
    free(x);
    pk_freesheet_destroy(s);
}

static char out[1 << 16];

static void test_cli(void **state)
{
    (void)state;
    const struct {
        const char *args;
        int status;
        const char *needle;
    } cases[] = {
        {"anneal --eps -1", 2, "eps"},
        {"anneal --eps -3", 2, "eps"},
        {"anneal --eps -0.5", 2, "--gamma needs eps > 0"},
        {"anneal --k -1", 2, "--k"},
        {"anneal --k 0", 2, "--k"},
        {"anneal --kt -0.5", 2, "--kt"},
        {"anneal --gamma -2", 2, "--gamma"},
        {"anneal --eps 0.1x", 2, "not a number"},
        {"anneal --radius 2.5", 2, "not an integer"},
        {"anneal --radius 3 --array 1,1", 2, "too small"},
        {"anneal --array 1", 2, "--array"},
        {"anneal --array 0,0", 2, "degenerate"},
        {"anneal --steps -5", 2, "--steps"},
        {"anneal --t0 -1", 2, "--t0"},
        {"anneal --tol 0", 2, "--tol"},
        {"anneal --schedule cubic", 2, "unknown schedule"},
        {"anneal --bogus", 2, "unknown option"},
        {"anneal extra", 2, "unexpected argument"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        int st = tu_run_cli(cases[i].args, out, sizeof out);
        if (st != cases[i].status || !strstr(out, cases[i].needle) || !strstr(out, "error"))
            fail_msg("pucker %s: exit %d (want %d), output:\n%s\n(want '%s')", cases[i].args, st,
                     cases[i].status, out, cases[i].needle);
    }
    assert_int_equal(tu_run_cli("anneal --help", out, sizeof out), 0);
    assert_non_null(strstr(out, "usage"));
    /* a short run: JSON summary with the energies */
    int st = tu_run_cli("anneal --radius 4 --steps 200 --quiet --json", out, sizeof out);
    if (st != 0)
        fail_msg("anneal run: exit %d\n%s", st, out);
    assert_non_null(strstr(out, "\"energy\""));
    assert_non_null(strstr(out, "\"flat_energy\""));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_mesh_and_boundary),
        cmocka_unit_test(test_raised_centre),
        cmocka_unit_test(test_gradient),
        cmocka_unit_test(test_flat_pure_and_rigid),
        cmocka_unit_test(test_errors),
        cmocka_unit_test(test_anneal_reproducible),
        cmocka_unit_test(test_cap_below_periodic_threshold),
        cmocka_unit_test(test_cli),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
