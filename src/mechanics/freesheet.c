/* Free-boundary sheets (paper Sec. II and Fig. cappbc(a)): a hexagonal patch of the triangular
 * host with free edges, its energy, Eq. (discen), and exact gradient in Cartesian coordinates
 * through the one energy kernel (energy_ref.c) on a hinge list without the boundary edges (a rim
 * edge borders one face and carries no bending term), and a FIRE 2.0 minimiser. Annealing is in
 * freesheet_anneal.c, the observables of the cap-like state in freesheet_observe.c. */
#include "mechanics/freesheet_internal.h"

#include "mechanics/fire_internal.h"
#include "util/util_internal.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

enum { MAX_RADIUS = 2000 }; /* 12 million nodes: far beyond what the dynamics can afford */

/* -- construction -- */

static long grid_index(const pk_freesheet *s, long i, long j)
{
    if (pk_fs_hexlen(i, j) > s->R)
        return -1;
    return s->grid[(i + s->R) * (2 * s->R + 1) + (j + s->R)];
}

static int place_impurities(pk_freesheet *s, const pk_impurities *imp, pk_err *err)
{
    switch (imp->kind) {
    case PK_IMP_NONE:
        return PK_OK;
    case PK_IMP_SINGLE:
        s->is_imp[s->center] = 1;
        return PK_OK;
    case PK_IMP_ARRAY: {
        long n = imp->n, m = imp->m;
        /* b1 = (n, m), b2 = b1 turned by 60 deg = (-m, n + m) (model.h) */
        long det = n * (n + m) + m * m;
        if (labs(n) > 1000000 || labs(m) > 1000000 || det == 0)
            return pk_err_set(err, PK_EINVAL, "array (%ld,%ld) is degenerate or too large", n, m);
        long L = pk_fs_hexlen(n, m);
        if (s->R < 2 * L)
            return pk_err_set(err, PK_EINVAL,
                              "radius %ld is too small for the (%ld,%ld) array: need radius >= "
                              "%ld (two impurity spacings)",
                              s->R, n, m, 2 * L);
        for (size_t q = 0; q < s->n_nodes; q++) {
            long i = s->site[2 * q], j = s->site[2 * q + 1];
            /* (i, j) = u*b1 + v*b2 with integer u, v (Cramer's rule) */
            long nu = i * (n + m) + j * m, nv = n * j - m * i;
            if (nu % det == 0 && nv % det == 0)
                s->is_imp[q] = 1;
        }
        return PK_OK;
    }
    case PK_IMP_SITES:
        if (imp->n_sites > 0 && !imp->sites)
            return pk_err_set(err, PK_EINVAL, "impurity site list is NULL");
        for (size_t k = 0; k < imp->n_sites; k++) {
            long i = imp->sites[2 * k], j = imp->sites[2 * k + 1];
            long q = (labs(i) <= s->R && labs(j) <= s->R) ? grid_index(s, i, j) : -1;
            if (q < 0)
                return pk_err_set(err, PK_EINVAL,
                                  "impurity site (%ld,%ld) is outside the patch of radius %ld", i,
                                  j, s->R);
            if (s->is_imp[q])
                return pk_err_set(err, PK_EINVAL, "impurity site (%ld,%ld) is listed twice", i, j);
            s->is_imp[q] = 1;
        }
        return PK_OK;
    }
    return pk_err_set(err, PK_EINVAL, "unknown impurity kind %d", (int)imp->kind);
}

/* Forward neighbour directions: a1, a2, a2 - a1. */
static const long DIR[3][2] = {{1, 0}, {0, 1}, {-1, 1}};

pk_freesheet *pk_freesheet_create(long radius, const pk_impurities *imp, const pk_params *params,
                                  pk_err *err)
{
    if (!params || !imp) {
        pk_err_set(err, PK_EINVAL, "free sheet: NULL parameters or impurities");
        return NULL;
    }
    if (pk_params_check(params, err) != PK_OK)
        return NULL;
    if (radius < 1 || radius > MAX_RADIUS) {
        pk_err_set(err, PK_EINVAL, "free sheet radius must be in [1, %d] (got %ld)", MAX_RADIUS,
                   radius);
        return NULL;
    }
    size_t *bond_dir = NULL;
    unsigned char *n_face_of_bond = NULL;
    size_t *face_of_bond = NULL;
    pk_freesheet *s = calloc(1, sizeof *s);
    if (!s)
        goto oom;
    s->R = radius;
    s->p = *params;
    long R = radius, side = 2 * R + 1;
    s->n_nodes = (size_t)(3 * R * R + 3 * R + 1);
    s->n_faces = (size_t)(6 * R * R);
    s->n_bonds = (size_t)(9 * R * R + 3 * R);
    s->n_hinges = (size_t)(3 * R * (3 * R - 1));
    size_t nn = s->n_nodes, nf = s->n_faces, nb = s->n_bonds;
    s->site = malloc(2 * nn * sizeof *s->site);
    s->grid = malloc((size_t)(side * side) * sizeof *s->grid);
    s->is_imp = calloc(nn, 1);
    s->bond = malloc(nb * sizeof *s->bond);
    s->rest = malloc(nb * sizeof *s->rest);
    s->face = malloc(nf * sizeof *s->face);
    s->hinge = malloc(3 * s->n_hinges * sizeof *s->hinge);
    s->nbr = malloc(6 * nn * sizeof *s->nbr);
    s->n_nbr = calloc(nn, 1);
    s->hinge_faces = malloc(2 * s->n_hinges * sizeof *s->hinge_faces);
    s->ws.normal = malloc(3 * nf * sizeof *s->ws.normal);
    s->ws.inv_c = malloc(nf * sizeof *s->ws.inv_c);
    s->ws.gnorm = malloc(3 * nf * sizeof *s->ws.gnorm);
    bond_dir = malloc(3 * nn * sizeof *bond_dir);
    n_face_of_bond = calloc(nb, 1);
    face_of_bond = malloc(2 * nb * sizeof *face_of_bond);
    if (!s->site || !s->grid || !s->is_imp || !s->bond || !s->rest || !s->face || !s->hinge ||
        !s->nbr || !s->n_nbr || !s->hinge_faces || !s->ws.normal || !s->ws.inv_c || !s->ws.gnorm ||
        !bond_dir || !n_face_of_bond || !face_of_bond)
        goto oom;

    /* -- nodes, row by row -- */
    size_t q = 0;
    for (long k = 0; k < side * side; k++)
        s->grid[k] = -1;
    for (long j = -R; j <= R; j++)
        for (long i = -R; i <= R; i++)
            if (pk_fs_hexlen(i, j) <= R) {
                s->site[2 * q] = i;
                s->site[2 * q + 1] = j;
                s->grid[(i + R) * side + (j + R)] = (long)q;
                q++;
            }
    s->center = (size_t)grid_index(s, 0, 0);

    /* -- bonds along the three forward directions -- */
    size_t b = 0;
    for (size_t n = 0; n < nn; n++)
        for (int d = 0; d < 3; d++) {
            long t = grid_index(s, s->site[2 * n] + DIR[d][0], s->site[2 * n + 1] + DIR[d][1]);
            bond_dir[3 * n + d] = SIZE_MAX;
            if (t < 0)
                continue;
            s->bond[b] = (pk_bond){n, (size_t)t, 0, 0};
            s->nbr[6 * n + s->n_nbr[n]++] = (size_t)t;
            s->nbr[6 * (size_t)t + s->n_nbr[t]++] = n;
            bond_dir[3 * n + d] = b++;
        }

    /* -- faces: the up triangle (i,j),(i+1,j),(i,j+1) and the down triangle
     *    (i,j),(i,j+1),(i-1,j+1), both counter-clockwise and anchored at a corner -- */
    size_t f = 0;
    for (size_t n = 0; n < nn; n++) {
        long i = s->site[2 * n], j = s->site[2 * n + 1];
        long c[2][3] = {{(long)n, grid_index(s, i + 1, j), grid_index(s, i, j + 1)},
                        {(long)n, grid_index(s, i, j + 1), grid_index(s, i - 1, j + 1)}};
        for (int t = 0; t < 2; t++) {
            if (c[t][0] < 0 || c[t][1] < 0 || c[t][2] < 0)
                continue;
            s->face[f] = (pk_face){(size_t)c[t][0], (size_t)c[t][1], (size_t)c[t][2], 0, 0};
            for (int e = 0; e < 3; e++) {
                size_t u = (size_t)c[t][e], w = (size_t)c[t][(e + 1) % 3];
                long di = s->site[2 * w] - s->site[2 * u],
                     dj = s->site[2 * w + 1] - s->site[2 * u + 1];
                size_t from = u;
                if (!((di == 1 && dj == 0) || (di == 0 && dj == 1) || (di == -1 && dj == 1))) {
                    from = w; /* a backward direction: the bond is stored at the other end */
                    di = -di;
                    dj = -dj;
                }
                int d = di == 1 ? 0 : (di == 0 ? 1 : 2);
                size_t bb = bond_dir[3 * from + d];
                face_of_bond[2 * bb + n_face_of_bond[bb]++] = f;
            }
            f++;
        }
    }
    /* -- hinges: the bonds with two faces -- */
    size_t h = 0;
    for (size_t bb = 0; bb < nb; bb++)
        if (n_face_of_bond[bb] == 2) {
            s->hinge[3 * h] = bb;
            s->hinge[3 * h + 1] = face_of_bond[2 * bb];
            s->hinge[3 * h + 2] = face_of_bond[2 * bb + 1];
            s->hinge_faces[2 * h] = face_of_bond[2 * bb];
            s->hinge_faces[2 * h + 1] = face_of_bond[2 * bb + 1];
            h++;
        }
    /* the counts follow from Euler's formula for a disc; a mismatch is a bug here */
    if (q != nn || b != nb || f != nf || h != s->n_hinges) {
        pk_err_set(err, PK_ENUMERIC,
                   "free sheet: inconsistent mesh (%zu nodes, %zu bonds, %zu "
                   "faces, %zu hinges)",
                   q, b, f, h);
        goto fail;
    }

    /* -- impurities and rest lengths -- */
    if (place_impurities(s, imp, err) != PK_OK)
        goto fail;
    for (size_t n = 0; n < nn; n++)
        s->n_imp += s->is_imp[n];
    s->imp_node = malloc((s->n_imp ? s->n_imp : 1) * sizeof *s->imp_node);
    if (!s->imp_node)
        goto oom;
    for (size_t n = 0, k = 0; n < nn; n++)
        if (s->is_imp[n])
            s->imp_node[k++] = n;
    for (size_t bb = 0; bb < nb; bb++) /* a0*(1 + eps*(impurity ends)), model.h */
        s->rest[bb] =
            1.0 + params->eps * (double)(s->is_imp[s->bond[bb].i] + s->is_imp[s->bond[bb].j]);
    /* the energy kernel's input: every bond, every face, and as hinges only the interior edges
     * (a boundary edge borders one face and carries no bending term); Cartesian coordinates */
    s->topo = (pk_energy_topology){nn,        nb,
                                   nf,        s->n_hinges,
                                   s->bond,   s->rest,
                                   s->face,   s->hinge_faces,
                                   params->k, params->kappa_tilde};
    memset(&s->none, 0, sizeof s->none);
    s->none.F[0][0] = s->none.F[1][1] = 1.0;
    free(bond_dir);
    free(n_face_of_bond);
    free(face_of_bond);
    return s;
oom:
    pk_err_set(err, PK_ENOMEM, "out of memory creating a free sheet of radius %ld", radius);
fail:
    free(bond_dir);
    free(n_face_of_bond);
    free(face_of_bond);
    pk_freesheet_destroy(s);
    return NULL;
}

void pk_freesheet_destroy(pk_freesheet *s)
{
    if (!s)
        return;
    free(s->site);
    free(s->grid);
    free(s->is_imp);
    free(s->imp_node);
    free(s->bond);
    free(s->rest);
    free(s->face);
    free(s->hinge);
    free(s->nbr);
    free(s->n_nbr);
    free(s->hinge_faces);
    free(s->ws.normal);
    free(s->ws.inv_c);
    free(s->ws.gnorm);
    free(s);
}

PK_GETTER(long, pk_freesheet_radius, pk_freesheet, R)
PK_GETTER(pk_params, pk_freesheet_params, pk_freesheet, p)
PK_GETTER(size_t, pk_freesheet_n_nodes, pk_freesheet, n_nodes)
PK_GETTER(size_t, pk_freesheet_n_bonds, pk_freesheet, n_bonds)
PK_GETTER(size_t, pk_freesheet_n_faces, pk_freesheet, n_faces)
PK_GETTER(size_t, pk_freesheet_n_hinges, pk_freesheet, n_hinges)
PK_GETTER(size_t, pk_freesheet_n_impurities, pk_freesheet, n_imp)

void pk_freesheet_site(const pk_freesheet *s, size_t n, long *i, long *j)
{
    *i = s->site[2 * n];
    *j = s->site[2 * n + 1];
}

long pk_freesheet_node_of_site(const pk_freesheet *s, long i, long j)
{
    if (labs(i) > s->R || labs(j) > s->R)
        return -1;
    return grid_index(s, i, j);
}

int pk_freesheet_is_impurity(const pk_freesheet *s, size_t n)
{
    return s->is_imp[n];
}

int pk_freesheet_is_boundary(const pk_freesheet *s, size_t n)
{
    return pk_fs_hexlen(s->site[2 * n], s->site[2 * n + 1]) == s->R;
}

size_t pk_freesheet_impurity_node(const pk_freesheet *s, size_t q)
{
    return s->imp_node[q];
}

void pk_freesheet_bond(const pk_freesheet *s, size_t b, size_t *i, size_t *j, double *rest)
{
    *i = s->bond[b].i;
    *j = s->bond[b].j;
    *rest = s->rest[b];
}

void pk_freesheet_face(const pk_freesheet *s, size_t f, size_t corner[3])
{
    corner[0] = s->face[f].a;
    corner[1] = s->face[f].b;
    corner[2] = s->face[f].c;
}

void pk_freesheet_hinge(const pk_freesheet *s, size_t h, size_t *bond, size_t *face_a,
                        size_t *face_b)
{
    *bond = s->hinge[3 * h];
    *face_a = s->hinge[3 * h + 1];
    *face_b = s->hinge[3 * h + 2];
}

void pk_freesheet_reference_state(const pk_freesheet *s, double *x)
{
    for (size_t n = 0; n < s->n_nodes; n++) {
        double i = (double)s->site[2 * n], j = (double)s->site[2 * n + 1];
        x[3 * n] = i + 0.5 * j;
        x[3 * n + 1] = 0.5 * sqrt(3.0) * j;
        x[3 * n + 2] = 0.0;
    }
}

/* -- energy, Eq. (discen): the one energy kernel on the sheet's bonds, faces and interior edges --
 */

double pk_freesheet_energy(pk_freesheet *s, const double *x, double *grad, pk_energy_parts *parts)
{
    double V[2][2]; /* the virial: unused here (no cell) */
    return pk_energy_kernel(&s->topo, &s->ws, x, &s->none, grad != NULL, grad, V, parts);
}

/* -- FIRE 2.0 -- */

pk_freesheet_relax_opts pk_freesheet_relax_opts_default(void)
{
    pk_freesheet_relax_opts o;
    memset(&o, 0, sizeof o);
    o.grad_tol = 1e-9;
    o.max_evals = 1000000;
    FIRE_OPTS_SET_DEFAULTS(o);
    return o;
}

int pk_freesheet_relax_opts_check(const pk_freesheet_relax_opts *o, pk_err *err)
{
    if (!(o->grad_tol > 0.0) || !isfinite(o->grad_tol))
        return pk_err_set(err, PK_EINVAL, "tolerance must be finite and > 0 (got %g)", o->grad_tol);
    if (o->max_evals < 1)
        return pk_err_set(err, PK_EINVAL, "evaluation budget must be >= 1 (got %ld)", o->max_evals);
    if (!FIRE_OPTS_VALID(o))
        return pk_err_set(err, PK_EINVAL, "invalid FIRE parameters");
    return PK_OK;
}

/* E and grad at x (the z components of the gradient dropped with flat), and FIRE's sums of g and
 * v; s->gmax is the largest |component| of g, +inf if one is NaN or infinite. */
static double eval_fs(pk_freesheet *sh, const double *x, double *g, const double *v, int flat,
                      fire_sums *s, pk_energy_parts *parts)
{
    double e = pk_freesheet_energy(sh, x, g, parts);
    size_t n = 3 * sh->n_nodes;
    if (flat)
        for (size_t i = 2; i < n; i += 3)
            g[i] = 0.0;
    *s = fire_sum_pass(g, v, n);
    return e;
}

int pk_freesheet_relax(pk_freesheet *s, double *x, const pk_freesheet_relax_opts *o,
                       pk_freesheet_relax_result *res, pk_err *err)
{
    if (pk_freesheet_relax_opts_check(o, err) != PK_OK)
        return err ? err->code : PK_EINVAL;
    double t_start = pk_clock_seconds();
    size_t n = 3 * s->n_nodes;
    double *v = calloc(n, sizeof *v), *g = malloc(n * sizeof *g);
    if (!v || !g) {
        free(v);
        free(g);
        return pk_err_set(err, PK_ENOMEM, "out of memory in the free-sheet FIRE");
    }
    if (o->flat)
        for (size_t i = 2; i < n; i += 3)
            x[i] = 0.0;
    /* the FIRE 2.0 of relax.c (fire_internal.h) on the Cartesian coordinates */
    fire_ctl ctl;
    fire_ctl_init(&ctl, o->fire_dt > 0.0 ? o->fire_dt : 0.05 / sqrt(s->p.k + s->p.kappa_tilde),
                  o->fire_dt_max, o->fire_dt_min, o->fire_alpha0, o->fire_f_alpha, o->fire_f_inc,
                  o->fire_f_dec, o->fire_n_delay);
    long evals = 1;
    pk_energy_parts parts;
    fire_sums sm;
    double e = eval_fs(s, x, g, v, o->flat, &sm, &parts);
    pk_stop stop = PK_STOP_MAXEVAL;
    while (1) {
        if (!isfinite(e) || !isfinite(sm.gmax)) {
            stop = PK_STOP_NONFINITE;
            break;
        }
        if (sm.gmax < o->grad_tol) {
            stop = PK_STOP_CONVERGED;
            break;
        }
        if (evals >= o->max_evals)
            break;
        if (fire_ctl_power(&ctl, -sm.gv)) { /* half a step back, then stop */
            fire_axpy(x, v, -0.5 * ctl.dt, n);
            memset(v, 0, n * sizeof *v);
            sm.gv = sm.vv = 0.0;
        }
        double cv, cg;
        fire_ctl_coeffs(&ctl, &sm, &cv, &cg);
        double step_max = ctl.dt * fire_move_pass(x, v, g, cv, cg, ctl.dt, n);
        /* no coordinate moves more than fire_max_step: take back the excess */
        if (step_max > o->fire_max_step && isfinite(step_max))
            fire_axpy(x, v, -(1.0 - o->fire_max_step / step_max) * ctl.dt, n);
        e = eval_fs(s, x, g, v, o->flat, &sm, &parts);
        evals++;
    }
    res->stop = stop;
    res->converged = stop == PK_STOP_CONVERGED;
    res->energy = e;
    res->parts = parts;
    res->max_grad = sm.gmax;
    res->iterations = ctl.steps;
    res->evaluations = evals;
    res->seconds = pk_clock_seconds() - t_start;
    free(v);
    free(g);
    return PK_OK;
}
