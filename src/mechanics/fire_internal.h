/* FIRE 2.0, library-private: the time-step and mixing control and the vector passes shared by
 * the periodic relaxer (relax.c) and the free sheet's (freesheet.c). One step, given the gradient
 * g and the velocities v (F = -g, unit masses):
 *   s = fire_sum_pass(g, v)                    max |g|, g.v, g.g, v.v in one pass
 *   if fire_ctl_power(c, -s.gv): x -= dt v / 2, v = 0, s.gv = s.vv = 0     (P <= 0: restart)
 *   fire_ctl_coeffs(c, &s, &cv, &cg)
 *   fire_move_pass(x, v, g, cv, cg, c->dt)     v = cv v - cg g, x += dt v
 * which is the semi-implicit Euler kick v += dt F, the mixing v = (1 - alpha) v + alpha |v| F/|F|
 * and the move x += dt v at once. */
#ifndef PUCKER_FIRE_INTERNAL_H
#define PUCKER_FIRE_INTERNAL_H

#include <stddef.h>

typedef struct {
    double dt, dt_max, dt_min;
    double alpha, alpha0, f_alpha, f_inc, f_dec;
    long n_delay;
    long n_pos; /* consecutive steps with P > 0 */
    long steps; /* steps controlled so far */
} fire_ctl;

/* FIRE's sums over the node part, in the one pass that also finds max |g_i|: g.v, g.g and v.v,
 * each in four lanes combined in a fixed order. */
typedef struct {
    double gv, gg, vv, gmax; /* gmax is +inf if some g_i is NaN or infinite */
} fire_sums;

/* dt0 and the factors of relax.h's FIRE options (dt_max = dt0 * dt_max_factor, ...). */
void fire_ctl_init(fire_ctl *c, double dt0, double dt_max_factor, double dt_min_factor,
                   double alpha0, double f_alpha, double f_inc, double f_dec, int n_delay);
/* The control of one step from the power P = F.v: dt and alpha grow after n_delay steps with
 * P > 0; on P <= 0 dt shrinks (not during the first n_delay steps) and alpha is reset. Returns 1
 * when P <= 0: the caller then takes half a step back with the new c->dt and zeroes v. */
int fire_ctl_power(fire_ctl *c, double P);
/* The coefficients of fire_move_pass from the sums of this step (after a restart: gv = vv = 0). */
void fire_ctl_coeffs(const fire_ctl *c, const fire_sums *s, double *cv, double *cg);

/* max |v_i|, or +inf if some v_i is NaN or infinite */
double fire_max_abs(const double *restrict v, size_t n);
/* g.v, g.g, v.v (fixed lanes: the same bits on every machine) and max |g_i| in one pass */
fire_sums fire_sum_pass(const double *restrict g, const double *restrict v, size_t n);
/* v <- cv*v - cg*g, x <- x + dt*v; returns max |v_i| of the new v (+inf for NaN or inf) */
double fire_move_pass(double *restrict x, double *restrict v, const double *restrict g, double cv,
                      double cg, double dt, size_t n);
/* y += c v */
void fire_axpy(double *restrict y, const double *restrict v, double c, size_t n);

/* The FIRE 2.0 defaults and the range check of the fire_* fields that pk_relax_opts (relax.h) and
 * pk_freesheet_relax_opts (freesheet.h) both carry, written once for both (o is the struct, ptr a
 * pointer to it). The values and their reasons are in relax.h. */
#define FIRE_OPTS_SET_DEFAULTS(o)                                                                  \
    do {                                                                                           \
        (o).fire_dt = 0.0; /* auto, see pk_relax_opts */                                           \
        (o).fire_dt_max = 10.0;                                                                    \
        (o).fire_dt_min = 0.02;                                                                    \
        (o).fire_alpha0 = 0.25;                                                                    \
        (o).fire_f_alpha = 0.99;                                                                   \
        (o).fire_f_inc = 1.1;                                                                      \
        (o).fire_f_dec = 0.5;                                                                      \
        (o).fire_n_delay = 20;                                                                     \
        (o).fire_max_step = 0.1;                                                                   \
    } while (0)
#define FIRE_OPTS_VALID(ptr)                                                                       \
    ((ptr)->fire_dt >= 0.0 && (ptr)->fire_dt_max >= 1.0 && (ptr)->fire_dt_min > 0.0 &&             \
     (ptr)->fire_dt_min <= 1.0 && (ptr)->fire_alpha0 > 0.0 && (ptr)->fire_alpha0 < 1.0 &&          \
     (ptr)->fire_f_alpha > 0.0 && (ptr)->fire_f_alpha <= 1.0 && (ptr)->fire_f_inc >= 1.0 &&        \
     (ptr)->fire_f_dec > 0.0 && (ptr)->fire_f_dec < 1.0 && (ptr)->fire_n_delay >= 0 &&             \
     (ptr)->fire_max_step > 0.0)

#endif
