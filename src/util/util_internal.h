/* Small helpers that several parts of the library need, in one place: a monotonic clock, integer
 * gcd, the 3D cross product, a deterministic random number generator, enum <-> name tables, XML
 * text escaping, the one-field getters of opaque handles and the growth of an array.
 * All static inline and without state; only pk_grow allocates. */
#ifndef PUCKER_UTIL_INTERNAL_H
#define PUCKER_UTIL_INTERNAL_H

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* -- clock -- */

/* Wall-clock seconds from a monotonic origin (CLOCK_MONOTONIC): for durations only. */
static inline double pk_clock_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* -- integers -- */

/* g = gcd(a, b) >= 0 with a*x + b*y = g (extended Euclid; gcd(0, 0) = 0 with x = 1, y = 0). */
static inline long pk_gcd_ext(long a, long b, long *x, long *y)
{
    long x0 = 1, y0 = 0, x1 = 0, y1 = 1;
    while (b != 0) {
        long q = a / b, t;
        t = a - q * b, a = b, b = t;
        t = x0 - q * x1, x0 = x1, x1 = t;
        t = y0 - q * y1, y0 = y1, y1 = t;
    }
    if (a < 0)
        a = -a, x0 = -x0, y0 = -y0;
    *x = x0;
    *y = y0;
    return a;
}

static inline long pk_gcd(long a, long b)
{
    long x, y;
    return pk_gcd_ext(a, b, &x, &y);
}

/* -- vectors -- */

/* c = a x b (c may not alias a or b). */
static inline void pk_cross3(const double a[3], const double b[3], double c[3])
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

/* -- random numbers -- */

/* xorshift64* (Vigna, ACM TOMS 42, 2016: shifts 12, 25, 27, multiplier 2685821657736338717),
 * private to one run and seeded from the options, so that runs are reproducible. The state must
 * not be zero: pk_rng_seed replaces a zero seed by a fixed constant. */
typedef struct {
    uint64_t s;
    int has_spare; /* pk_rng_normal draws in pairs */
    double spare;
} pk_rng;

#define PK_RNG_DEFAULT_SEED 0x9E3779B97F4A7C15ULL /* 2^64 / golden ratio */

static inline pk_rng pk_rng_seed(uint64_t seed)
{
    pk_rng r = {seed ? seed : PK_RNG_DEFAULT_SEED, 0, 0.0};
    return r;
}

static inline uint64_t pk_rng_next(pk_rng *r)
{
    r->s ^= r->s >> 12;
    r->s ^= r->s << 25;
    r->s ^= r->s >> 27;
    return r->s * 2685821657736338717ULL;
}

/* Uniform in [0, 1): the top 53 bits. */
static inline double pk_rng_uniform(pk_rng *r)
{
    return (double)(pk_rng_next(r) >> 11) * (1.0 / 9007199254740992.0);
}

/* Uniform in (0, 1): the top 53 bits plus one half, never 0 (for logarithms). */
static inline double pk_rng_uniform_open(pk_rng *r)
{
    return ((double)(pk_rng_next(r) >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}

/* Standard normal, Box-Muller in pairs (the second of each pair is kept for the next call). */
static inline double pk_rng_normal(pk_rng *r)
{
    if (r->has_spare) {
        r->has_spare = 0;
        return r->spare;
    }
    double u = pk_rng_uniform_open(r), w = pk_rng_uniform_open(r);
    double rad = sqrt(-2.0 * log(u)), ang = 2.0 * M_PI * w;
    r->spare = rad * sin(ang);
    r->has_spare = 1;
    return rad * cos(ang);
}

/* -- enum <-> name tables -- */

/* One table per enum: `static const char *const names[] = {...}` indexed by the enum value
 * (values 0, 1, 2, ... in order), looked up both ways with these two helpers. */
#define PK_N_NAMES(names) (sizeof(names) / sizeof((names)[0]))

/* names[i], or NULL when i is out of range. */
static inline const char *pk_name_of(const char *const *names, size_t n_names, long i)
{
    return i >= 0 && (size_t)i < n_names ? names[i] : NULL;
}

/* The index of name in names[], or -1 (also for name NULL). */
static inline long pk_name_index(const char *const *names, size_t n_names, const char *name)
{
    for (size_t i = 0; name && i < n_names; i++)
        if (strcmp(names[i], name) == 0)
            return (long)i;
    return -1;
}

/* -- getters of opaque handles -- */

/* Defines `type name(const handle *h)` returning h->field: the one-field accessors that the public
 * headers declare and document, one line each in the module's .c file. */
#define PK_GETTER(type, name, handle, field)                                                       \
    type name(const handle *h)                                                                     \
    {                                                                                              \
        return h->field;                                                                           \
    }

/* -- XML text (the SVG pictures) -- */

/* s written to f with the characters that XML text gives a meaning to (<, >, &) escaped. */
static inline void pk_xml_text(FILE *f, const char *s)
{
    for (; *s; s++) {
        if (*s == '<')
            fputs("&lt;", f);
        else if (*s == '>')
            fputs("&gt;", f);
        else if (*s == '&')
            fputs("&amp;", f);
        else
            fputc(*s, f);
    }
}

/* -- growable arrays -- */

/* Room for element n of the array p (*cap elements of `size` bytes): p itself while n < *cap,
 * else p reallocated to twice *cap elements (`first` when *cap is 0) with *cap updated. NULL when
 * memory (or size_t) runs out; then p is still valid and *cap unchanged. */
static inline void *pk_grow(void *p, size_t n, size_t *cap, size_t size, size_t first)
{
    if (n < *cap)
        return p;
    size_t c = *cap ? 2 * *cap : first;
    if (c < *cap || c > SIZE_MAX / size)
        return NULL;
    void *q = realloc(p, c * size);
    if (q)
        *cap = c;
    return q;
}

#endif
