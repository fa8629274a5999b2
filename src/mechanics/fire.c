/* FIRE 2.0 (Guenole et al., Comput. Mater. Sci. 175, 109584 (2020)), the parts shared by the
 * relaxers of the periodic model (relax.c) and of the free sheet (freesheet.c): the time-step and
 * mixing control, and the vector passes over a state. */
#include "mechanics/fire_internal.h"

#include <math.h>
#include <stdint.h>
#include <string.h>
#if defined(__SSE2__)
#include <emmintrin.h> /* _mm_max_pd, see vmax2 */
#endif

/* -- the control -- */

void fire_ctl_init(fire_ctl *c, double dt0, double dt_max_factor, double dt_min_factor,
                   double alpha0, double f_alpha, double f_inc, double f_dec, int n_delay)
{
    memset(c, 0, sizeof *c);
    c->dt = dt0;
    c->dt_max = dt0 * dt_max_factor;
    c->dt_min = dt0 * dt_min_factor;
    c->alpha = c->alpha0 = alpha0;
    c->f_alpha = f_alpha;
    c->f_inc = f_inc;
    c->f_dec = f_dec;
    c->n_delay = n_delay;
}

int fire_ctl_power(fire_ctl *c, double P)
{
    int restart = 0;
    if (P > 0.0) {
        c->n_pos++;
        if (c->n_pos > c->n_delay) {
            c->dt = fmin(c->dt * c->f_inc, c->dt_max);
            c->alpha *= c->f_alpha;
        }
    } else {
        c->n_pos = 0;
        if (c->steps >= c->n_delay) /* FIRE 2.0 initial delay: no shrinking at first */
            c->dt = fmax(c->dt * c->f_dec, c->dt_min);
        c->alpha = c->alpha0;
        restart = 1;
    }
    c->steps++;
    return restart;
}

void fire_ctl_coeffs(const fire_ctl *c, const fire_sums *s, double *cv, double *cg)
{
    /* v' = v + dt F, mixed toward F: v'' = (1 - alpha) v' + m F with m = alpha |v'| / |F|;
     * |v'|^2 = v.v - 2 dt g.v + dt^2 g.g */
    double dt = c->dt;
    double vv = fmax(s->vv - 2.0 * dt * s->gv + dt * dt * s->gg, 0.0);
    double mix = s->gg > 0.0 ? c->alpha * sqrt(vv / s->gg) : 0.0;
    *cv = 1.0 - c->alpha;
    *cg = *cv * dt + mix;
}

/* -- sums over state vectors --
 * Four lanes of partial results (two pairs in SSE2 registers) combined in a fixed order at the
 * end: a single running sum is bound by the latency of one addition per element, and fixed lanes
 * keep runs deterministic and the same on every machine. */

typedef double vec2 __attribute__((vector_size(16)));
typedef long long lvec2 __attribute__((vector_size(16)));

static inline void load2(vec2 *v, const double *p)
{
    memcpy(v, p, sizeof *v); /* vectors are passed by pointer: vector arguments change the ABI */
}

/* Lane-wise maximum: MAXPD where there is SSE2 (the compare-and-select chain is slower). Both
 * forms agree on non-NaN input; NaN is detected separately. */
#if defined(__SSE2__)
static inline void vmax2(vec2 *m, const vec2 *a)
{
    *m = (vec2)_mm_max_pd((__m128d)*m, (__m128d)*a);
}
#else
static inline void vmax2(vec2 *m, const vec2 *a)
{
    for (int c = 0; c < 2; c++)
        (*m)[c] = (*a)[c] > (*m)[c] ? (*a)[c] : (*m)[c];
}
#endif

/* max |v_i| over four lane pairs, and z = sum of v_i * 0, which is NaN if some v_i is NaN or
 * infinite; the caller finishes with max_abs_end. */
typedef struct {
    vec2 m0, m1, z;
} absmax;

static inline void absmax_add(absmax *am, const vec2 *a, const vec2 *b)
{
    const lvec2 nosign = {INT64_MAX, INT64_MAX};
    vec2 x = (vec2)((lvec2)*a & nosign), y = (vec2)((lvec2)*b & nosign);
    vmax2(&am->m0, &x);
    vmax2(&am->m1, &y);
    am->z += *a * 0.0 + *b * 0.0;
}

static double absmax_end(const absmax *am, const double *restrict v, size_t i, size_t n)
{
    double r = 0.0, zs = am->z[0] + am->z[1];
    double l[4] = {am->m0[0], am->m0[1], am->m1[0], am->m1[1]};
    for (int u = 0; u < 4; u++)
        r = l[u] > r ? l[u] : r;
    for (; i < n; i++) {
        double a = fabs(v[i]);
        zs += a * 0.0;
        r = a > r ? a : r;
    }
    return isnan(zs) ? INFINITY : r;
}

/* max |v_i|, or +inf if some v_i is NaN or infinite */
double fire_max_abs(const double *restrict v, size_t n)
{
    absmax am = {{0, 0}, {0, 0}, {0, 0}};
    vec2 a0, a1;
    size_t i = 0;
    for (; i + 4 <= n; i += 4) {
        load2(&a0, v + i), load2(&a1, v + i + 2);
        absmax_add(&am, &a0, &a1);
    }
    return absmax_end(&am, v, i, n);
}

fire_sums fire_sum_pass(const double *restrict g, const double *restrict v, size_t n)
{
    absmax am = {{0, 0}, {0, 0}, {0, 0}};
    vec2 gv0 = {0, 0}, gv1 = {0, 0}, gg0 = {0, 0}, gg1 = {0, 0}, vv0 = {0, 0}, vv1 = {0, 0};
    vec2 g0, g1, v0, v1;
    size_t i = 0;
    for (; i + 4 <= n; i += 4) {
        load2(&g0, g + i), load2(&g1, g + i + 2), load2(&v0, v + i), load2(&v1, v + i + 2);
        gv0 += g0 * v0, gv1 += g1 * v1;
        gg0 += g0 * g0, gg1 += g1 * g1;
        vv0 += v0 * v0, vv1 += v1 * v1;
        absmax_add(&am, &g0, &g1);
    }
    double lgv[4] = {gv0[0], gv0[1], gv1[0], gv1[1]};
    double lgg[4] = {gg0[0], gg0[1], gg1[0], gg1[1]};
    double lvv[4] = {vv0[0], vv0[1], vv1[0], vv1[1]};
    for (size_t k = i, u = 0; k < n; k++, u++) {
        lgv[u] += g[k] * v[k];
        lgg[u] += g[k] * g[k];
        lvv[u] += v[k] * v[k];
    }
    fire_sums s;
    s.gv = (lgv[0] + lgv[1]) + (lgv[2] + lgv[3]);
    s.gg = (lgg[0] + lgg[1]) + (lgg[2] + lgg[3]);
    s.vv = (lvv[0] + lvv[1]) + (lvv[2] + lvv[3]);
    s.gmax = absmax_end(&am, g, i, n);
    return s;
}

/* FIRE's kick, velocity mixing and move fused into one pass over the node part:
 *   v <- cv*v - cg*g,  x <- x + dt*v.
 * Returns max |v_i| of the new v (+inf for NaN or inf). */
double fire_move_pass(double *restrict x, double *restrict v, const double *restrict g, double cv,
                      double cg, double dt, size_t n)
{
    absmax am = {{0, 0}, {0, 0}, {0, 0}};
    vec2 v0, v1, g0, g1, x0, x1;
    size_t i = 0;
    for (; i + 4 <= n; i += 4) {
        load2(&v0, v + i), load2(&v1, v + i + 2), load2(&g0, g + i), load2(&g1, g + i + 2);
        load2(&x0, x + i), load2(&x1, x + i + 2);
        v0 = cv * v0 - cg * g0, v1 = cv * v1 - cg * g1;
        x0 += dt * v0, x1 += dt * v1;
        memcpy(v + i, &v0, sizeof v0), memcpy(v + i + 2, &v1, sizeof v1);
        memcpy(x + i, &x0, sizeof x0), memcpy(x + i + 2, &x1, sizeof x1);
        absmax_add(&am, &v0, &v1);
    }
    for (size_t k = i; k < n; k++) {
        v[k] = cv * v[k] - cg * g[k];
        x[k] += dt * v[k];
    }
    return absmax_end(&am, v, i, n);
}

/* y += c v */
void fire_axpy(double *restrict y, const double *restrict v, double c, size_t n)
{
    vec2 y0, y1, v0, v1;
    size_t i = 0;
    for (; i + 4 <= n; i += 4) {
        load2(&y0, y + i), load2(&y1, y + i + 2), load2(&v0, v + i), load2(&v1, v + i + 2);
        y0 += c * v0, y1 += c * v1;
        memcpy(y + i, &y0, sizeof y0), memcpy(y + i + 2, &y1, sizeof y1);
    }
    for (; i < n; i++)
        y[i] += c * v[i];
}
