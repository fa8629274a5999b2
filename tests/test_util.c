/* The library's internal utilities (src/util/util_internal.h, src/util/threads_internal.h): gcd,
 * cross product, the random number generator, enum <-> name tables, array growth, and the thread
 * controls that must give the caller's settings back. */
#include "testutil.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "util/threads_internal.h"
#include "util/util_internal.h"

/* pk_gcd_ext against a brute-force gcd on a grid of signs and sizes, with the Bezout identity. */
static void test_gcd(void **state)
{
    (void)state;
    for (long a = -30; a <= 30; a++)
        for (long b = -30; b <= 30; b++) {
            long g = 0; /* gcd(0, 0) = 0 */
            for (long d = 1; d <= 30 && (a || b); d++)
                if (a % d == 0 && b % d == 0)
                    g = d;
            long x, y, got = pk_gcd_ext(a, b, &x, &y);
            assert_int_equal(got, g);
            assert_int_equal(a * x + b * y, g);
            assert_int_equal(pk_gcd(a, b), g);
        }
}

/* e_x cross e_y = e_z, and a x b is orthogonal to both (exact in integers). */
static void test_cross(void **state)
{
    (void)state;
    const double ex[3] = {1, 0, 0}, ey[3] = {0, 1, 0};
    double c[3];
    pk_cross3(ex, ey, c);
    assert_true(c[0] == 0 && c[1] == 0 && c[2] == 1);
    const double a[3] = {2, -3, 5}, b[3] = {-7, 11, 13};
    pk_cross3(a, b, c);
    assert_true(a[0] * c[0] + a[1] * c[1] + a[2] * c[2] == 0);
    assert_true(b[0] * c[0] + b[1] * c[1] + b[2] * c[2] == 0);
    assert_true(c[0] == -94 && c[1] == -61 && c[2] == 1);
}

/* xorshift64* from seed 1: the first outputs as computed by an independent implementation of
 * the published recurrence (Python integers mod 2^64); uniform numbers are the top 53 bits. */
static void test_rng(void **state)
{
    (void)state;
    pk_rng r = pk_rng_seed(1);
    assert_true(pk_rng_next(&r) == 0x47e4ce4b896cdd1dULL);
    assert_true(pk_rng_next(&r) == 0xabcfa6a8e079651dULL);
    assert_close(pk_rng_uniform(&r), 0.7258461452833668, 0, 0); /* exact: 53 bits / 2^53 */
    pk_rng z = pk_rng_seed(0);
    assert_true(z.s == PK_RNG_DEFAULT_SEED);
    /* normal draws: mean and variance of 2e4 draws within 5 standard errors (sd of the mean
     * 1/sqrt(n) = 0.0071, of the variance sqrt(2/n) = 0.01) */
    pk_rng g = pk_rng_seed(12345);
    double s1 = 0, s2 = 0;
    const int n = 20000;
    for (int i = 0; i < n; i++) {
        double u = pk_rng_uniform_open(&g);
        assert_true(u > 0.0 && u < 1.0);
        double v = pk_rng_normal(&g);
        s1 += v;
        s2 += v * v;
    }
    assert_close(s1 / n, 0.0, 0, 5 * 0.0071);
    assert_close(s2 / n, 1.0, 0, 5 * 0.01);
}

/* one table, both directions; out-of-range values and unknown names are refused */
static void test_names(void **state)
{
    (void)state;
    static const char *const names[] = {"alpha", "beta", "gamma"};
    assert_int_equal(PK_N_NAMES(names), 3);
    for (long i = 0; i < 3; i++) {
        assert_string_equal(pk_name_of(names, 3, i), names[i]);
        assert_int_equal(pk_name_index(names, 3, names[i]), i);
    }
    assert_null(pk_name_of(names, 3, 3));
    assert_null(pk_name_of(names, 3, -1));
    assert_int_equal(pk_name_index(names, 3, "delta"), -1);
    assert_int_equal(pk_name_index(names, 3, NULL), -1);
    /* the public lookups built on it keep their documented names and fallbacks */
    assert_string_equal(pk_err_name(PK_OK), "ok");
    assert_string_equal(pk_err_name(PK_EINVAL), "invalid argument");
    assert_string_equal(pk_err_name(PK_ELIB), "library failure");
    assert_string_equal(pk_err_name(-7), "unknown error");
    assert_string_equal(pk_err_name(1), "unknown error");
    assert_string_equal(pk_lattice_name(PK_LATTICE_TRI), "tri");
    assert_string_equal(pk_lattice_name(PK_LATTICE_SQUARE), "square");
    pk_lattice_kind k;
    assert_int_equal(pk_lattice_parse("triangular", &k, NULL), PK_OK);
    assert_int_equal(k, PK_LATTICE_TRI);
    assert_int_equal(pk_lattice_parse("hex", &k, NULL), PK_EINVAL);
    assert_string_equal(pk_omega0_name(PK_OMEGA0_EXACT), "exact");
    pk_omega0_conv c;
    assert_int_equal(pk_omega0_parse("linear", &c, NULL), PK_OK);
    assert_int_equal(c, PK_OMEGA0_LINEAR);
    assert_string_equal(pk_imp_kind_name(PK_IMP_SITES), "sites");
    assert_string_equal(pk_imp_kind_name((pk_imp_kind)9), "unknown");
}

/* each setter returns the previous value, so that a caller can give it back */
/* pk_grow: no reallocation while there is room, the first capacity from empty, doubling after,
 * the elements kept, and NULL (the array and its capacity untouched) when the size overflows. */
static void test_grow(void **state)
{
    (void)state;
    size_t cap = 0, n = 0;
    long *a = NULL;
    for (long v = 0; v < 100; v++) {
        size_t cap0 = cap;
        long *q = pk_grow(a, n, &cap, sizeof *a, 4);
        assert_non_null(q);
        if (n < cap0) {
            assert_ptr_equal(q, a); /* room left: the same array */
            assert_int_equal(cap, cap0);
        } else
            assert_int_equal(cap, cap0 ? 2 * cap0 : 4); /* 4, 8, 16, ... */
        a = q;
        a[n++] = 3 * v;
    }
    assert_int_equal(cap, 128); /* 100 elements from 4 by doubling */
    for (size_t i = 0; i < n; i++)
        assert_int_equal(a[i], 3 * (long)i);
    size_t big = SIZE_MAX / 16 + 1; /* twice that many 8-byte elements overflow size_t */
    assert_null(pk_grow(a, big, &big, sizeof *a, 4));
    assert_int_equal(big, SIZE_MAX / 16 + 1);
    free(a);
}

static void test_threads(void **state)
{
    (void)state;
    int b0 = pk_blas_threads_set(1);
    assert_true(b0 >= 1);
    assert_int_equal(pk_blas_threads_set(2), 1);
    assert_int_equal(pk_blas_threads_set(b0), 2);
    pk_omp_levels_restore(3);
    assert_int_equal(pk_omp_levels_off(), 3);
    assert_int_equal(pk_omp_levels_off(), 0);
    pk_omp_levels_restore(3);
    assert_int_equal(pk_omp_levels_off(), 3);
}

/* The BLAS thread count seen from inside a run (the progress callback): read by setting and
 * setting back. */
static void blas_seen(size_t done, size_t total, const char *what, void *data)
{
    (void)done;
    (void)total;
    (void)what;
    int n = pk_blas_threads_set(1);
    pk_blas_threads_set(n);
    *(int *)data = n;
}

/* A multi-threaded explorer run uses one BLAS thread per worker (seen is 3 if the run leaves
 * the caller's count in place) and gives the caller's count back. */
static void test_explore_restores_blas(void **state)
{
    (void)state;
    char dir[] = "/tmp/pucker-util-XXXXXX", path[64];
    assert_non_null(mkdtemp(dir));
    snprintf(path, sizeof path, "%s/c.h5", dir);
    pk_explore_opts eo = pk_explore_opts_default();
    eo.n_threads = 2;
    eo.methods = PK_EXPLORE_FIRE;
    eo.params.kappa_tilde = pk_kappa_tilde_for_gamma(PK_LATTICE_TRI, eo.params.eps, eo.params.k,
                                                     30.0, PK_OMEGA0_LINEAR);
    pk_work_item item = {"ferro", {4, 4, -8, 4}, "1:1,0,1:+"}; /* the (4,4) array's own cell */
    pk_catalog_params cp = pk_explore_catalog_params(&eo, "candidates", "", PK_OMEGA0_LINEAR);
    pk_err err;
    pk_catalog *cat = pk_catalog_open(path, &cp, PK_CATALOG_CREATE, NULL, &err);
    if (!cat)
        fail_msg("pk_catalog_open: %s", err.msg);
    int seen = 0;
    eo.progress = blas_seen;
    eo.progress_data = &seen;
    int b0 = pk_blas_threads_set(3);
    pk_explore_stats st;
    assert_int_equal(pk_explore_run(&eo, &item, 1, cat, &st, &err), PK_OK);
    assert_int_equal(st.n_failed, 0);
    assert_int_equal(seen, 1);
    assert_int_equal(pk_blas_threads_set(b0), 3);
    assert_int_equal(pk_catalog_close(cat, &err), PK_OK);
    assert_int_equal(remove(path), 0);
    assert_int_equal(rmdir(dir), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_gcd),
        cmocka_unit_test(test_cross),
        cmocka_unit_test(test_rng),
        cmocka_unit_test(test_names),
        cmocka_unit_test(test_grow),
        cmocka_unit_test(test_threads),
        cmocka_unit_test(test_explore_restores_blas),
    };
    return cmocka_run_group_tests_name("util", tests, NULL, NULL);
}
