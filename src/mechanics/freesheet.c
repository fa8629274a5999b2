/* Free-boundary sheets (paper Sec. II and Fig. cappbc(a)): a hexagonal patch of the triangular
 * host with free edges, the energy of Eq. (discen) and its exact gradient in Cartesian
 * coordinates, a FIRE 2.0 minimiser, Langevin simulated annealing with the rigid-body modes
 * removed, and observables of the cap-like state. Self-contained: the periodic mesh, model and
 * energy modules assume that every edge borders two faces, which is false on a free edge. */
#include "pucker/freesheet.h"

#include "mechanics/fire_internal.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

enum { MAX_RADIUS = 2000 }; /* 12 million nodes: far beyond what the dynamics can afford */

struct pk_freesheet {
    long R;
    pk_params p;
    size_t n_nodes, n_bonds, n_faces, n_hinges, n_imp;
    long *site;            /* 2*n_nodes: (i, j) of each node */
    long *grid;            /* (2R+1)^2: node of site (i, j) at (i+R)*(2R+1) + (j+R), or -1 */
    unsigned char *is_imp; /* n_nodes */
    size_t *imp_node;      /* n_imp */
    size_t *bond;          /* 2*n_bonds */
    double *rest;          /* n_bonds */
    size_t *face;          /* 3*n_faces */
    size_t *hinge;         /* 3*n_hinges: bond, face a, face b */
    size_t *nbr;           /* 6*n_nodes neighbours, nbr_count[n] of them valid */
    unsigned char *n_nbr;  /* n_nodes */
    size_t center;         /* node of site (0, 0) */
    /* evaluation workspace */
    double *normal; /* 3*n_faces unit normals */
    double *inv_c;  /* n_faces 1/|e1 x e2| */
    double *gnorm;  /* 3*n_faces dE/dn / kt */
};

static long hexlen(long i, long j)
{
    long a = labs(i), b = labs(j), c = labs(i + j);
    long m = a > b ? a : b;
    return m > c ? m : c;
}

static double now_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* -- construction -- */

static long grid_index(const pk_freesheet *s, long i, long j)
{
    if (hexlen(i, j) > s->R)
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
        long L = hexlen(n, m);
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
    s->bond = malloc(2 * nb * sizeof *s->bond);
    s->rest = malloc(nb * sizeof *s->rest);
    s->face = malloc(3 * nf * sizeof *s->face);
    s->hinge = malloc(3 * s->n_hinges * sizeof *s->hinge);
    s->nbr = malloc(6 * nn * sizeof *s->nbr);
    s->n_nbr = calloc(nn, 1);
    s->normal = malloc(3 * nf * sizeof *s->normal);
    s->inv_c = malloc(nf * sizeof *s->inv_c);
    s->gnorm = malloc(3 * nf * sizeof *s->gnorm);
    bond_dir = malloc(3 * nn * sizeof *bond_dir);
    n_face_of_bond = calloc(nb, 1);
    face_of_bond = malloc(2 * nb * sizeof *face_of_bond);
    if (!s->site || !s->grid || !s->is_imp || !s->bond || !s->rest || !s->face || !s->hinge ||
        !s->nbr || !s->n_nbr || !s->normal || !s->inv_c || !s->gnorm || !bond_dir ||
        !n_face_of_bond || !face_of_bond)
        goto oom;

    /* -- nodes, row by row -- */
    size_t q = 0;
    for (long k = 0; k < side * side; k++)
        s->grid[k] = -1;
    for (long j = -R; j <= R; j++)
        for (long i = -R; i <= R; i++)
            if (hexlen(i, j) <= R) {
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
            s->bond[2 * b] = n;
            s->bond[2 * b + 1] = (size_t)t;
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
            for (int e = 0; e < 3; e++) {
                size_t u = (size_t)c[t][e], w = (size_t)c[t][(e + 1) % 3];
                s->face[3 * f + e] = u;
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
        s->rest[bb] = 1.0 + params->eps * (double)(s->is_imp[s->bond[2 * bb]] +
                                                   s->is_imp[s->bond[2 * bb + 1]]);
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
    free(s->normal);
    free(s->inv_c);
    free(s->gnorm);
    free(s);
}

long pk_freesheet_radius(const pk_freesheet *s)
{
    return s->R;
}
pk_params pk_freesheet_params(const pk_freesheet *s)
{
    return s->p;
}
size_t pk_freesheet_n_nodes(const pk_freesheet *s)
{
    return s->n_nodes;
}
size_t pk_freesheet_n_bonds(const pk_freesheet *s)
{
    return s->n_bonds;
}
size_t pk_freesheet_n_faces(const pk_freesheet *s)
{
    return s->n_faces;
}
size_t pk_freesheet_n_hinges(const pk_freesheet *s)
{
    return s->n_hinges;
}
size_t pk_freesheet_n_impurities(const pk_freesheet *s)
{
    return s->n_imp;
}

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
    return hexlen(s->site[2 * n], s->site[2 * n + 1]) == s->R;
}

size_t pk_freesheet_impurity_node(const pk_freesheet *s, size_t q)
{
    return s->imp_node[q];
}

void pk_freesheet_bond(const pk_freesheet *s, size_t b, size_t *i, size_t *j, double *rest)
{
    *i = s->bond[2 * b];
    *j = s->bond[2 * b + 1];
    *rest = s->rest[b];
}

void pk_freesheet_face(const pk_freesheet *s, size_t f, size_t corner[3])
{
    for (int k = 0; k < 3; k++)
        corner[k] = s->face[3 * f + k];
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

/* -- energy, Eq. (discen) -- */

static void cross(const double a[3], const double b[3], double c[3])
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

double pk_freesheet_energy(pk_freesheet *s, const double *x, double *grad, pk_energy_parts *parts)
{
    double k = s->p.k, kt = s->p.kappa_tilde;
    size_t nn = s->n_nodes;
    if (grad)
        memset(grad, 0, 3 * nn * sizeof *grad);

    /* -- stretching: (k/2) (|r_j - r_i| - a_ij)^2 -- */
    double e_stretch = 0.0;
    for (size_t b = 0; b < s->n_bonds; b++) {
        size_t i = s->bond[2 * b], j = s->bond[2 * b + 1];
        double d[3] = {x[3 * j] - x[3 * i], x[3 * j + 1] - x[3 * i + 1],
                       x[3 * j + 2] - x[3 * i + 2]};
        double L = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        double dl = L - s->rest[b];
        e_stretch += dl * dl;
        if (grad) {
            double fl = k * dl / L;
            for (int a = 0; a < 3; a++) {
                grad[3 * j + a] += fl * d[a];
                grad[3 * i + a] -= fl * d[a];
            }
        }
    }
    e_stretch *= 0.5 * k;

    /* -- bending on interior edges only: kt |n_a - n_b|^2 / 2 (energy.h) -- */
    double e_bend = 0.0;
    if (kt != 0.0) {
        for (size_t f = 0; f < s->n_faces; f++) {
            const size_t *c = &s->face[3 * f];
            double e1[3], e2[3], cc[3];
            for (int a = 0; a < 3; a++) {
                e1[a] = x[3 * c[1] + a] - x[3 * c[0] + a];
                e2[a] = x[3 * c[2] + a] - x[3 * c[0] + a];
            }
            cross(e1, e2, cc);
            double ic = 1.0 / sqrt(cc[0] * cc[0] + cc[1] * cc[1] + cc[2] * cc[2]);
            s->inv_c[f] = ic;
            for (int a = 0; a < 3; a++) {
                s->normal[3 * f + a] = cc[a] * ic;
                s->gnorm[3 * f + a] = 0.0;
            }
        }
        for (size_t h = 0; h < s->n_hinges; h++) {
            size_t fa = s->hinge[3 * h + 1], fb = s->hinge[3 * h + 2];
            for (int a = 0; a < 3; a++) {
                double dn = s->normal[3 * fa + a] - s->normal[3 * fb + a];
                e_bend += dn * dn;
                s->gnorm[3 * fa + a] += dn;
                s->gnorm[3 * fb + a] -= dn;
            }
        }
        e_bend *= 0.5 * kt;
        if (grad) {
            /* dE/dc = (I - n n^T) dE/dn / |c| for n = c/|c|; c = e1 x e2 gives
             * dE/de1 = e2 x G, dE/de2 = G x e1 */
            for (size_t f = 0; f < s->n_faces; f++) {
                const size_t *c = &s->face[3 * f];
                const double *n = &s->normal[3 * f];
                const double *gn = &s->gnorm[3 * f];
                double ng = n[0] * gn[0] + n[1] * gn[1] + n[2] * gn[2];
                double G[3], e1[3], e2[3], g1[3], g2[3];
                for (int a = 0; a < 3; a++) {
                    G[a] = kt * (gn[a] - n[a] * ng) * s->inv_c[f];
                    e1[a] = x[3 * c[1] + a] - x[3 * c[0] + a];
                    e2[a] = x[3 * c[2] + a] - x[3 * c[0] + a];
                }
                cross(e2, G, g1);
                cross(G, e1, g2);
                for (int a = 0; a < 3; a++) {
                    grad[3 * c[1] + a] += g1[a];
                    grad[3 * c[2] + a] += g2[a];
                    grad[3 * c[0] + a] -= g1[a] + g2[a];
                }
            }
        }
    }
    if (parts) {
        parts->stretch = e_stretch;
        parts->bend = e_bend;
        parts->total = e_stretch + e_bend;
    }
    return e_stretch + e_bend;
}

/* -- FIRE 2.0 -- */

pk_freesheet_relax_opts pk_freesheet_relax_opts_default(void)
{
    pk_freesheet_relax_opts o;
    memset(&o, 0, sizeof o);
    o.grad_tol = 1e-9;
    o.max_evals = 1000000;
    o.fire_dt = 0.0;
    o.fire_dt_max = 10.0;
    o.fire_dt_min = 0.02;
    o.fire_alpha0 = 0.25;
    o.fire_f_alpha = 0.99;
    o.fire_f_inc = 1.1;
    o.fire_f_dec = 0.5;
    o.fire_n_delay = 20;
    o.fire_max_step = 0.1;
    return o;
}

int pk_freesheet_relax_opts_check(const pk_freesheet_relax_opts *o, pk_err *err)
{
    if (!(o->grad_tol > 0.0) || !isfinite(o->grad_tol))
        return pk_err_set(err, PK_EINVAL, "tolerance must be finite and > 0 (got %g)", o->grad_tol);
    if (o->max_evals < 1)
        return pk_err_set(err, PK_EINVAL, "evaluation budget must be >= 1 (got %ld)", o->max_evals);
    if (!(o->fire_dt >= 0.0) || !(o->fire_dt_max >= 1.0) || !(o->fire_dt_min > 0.0) ||
        !(o->fire_dt_min <= 1.0) || !(o->fire_alpha0 > 0.0 && o->fire_alpha0 < 1.0) ||
        !(o->fire_f_alpha > 0.0 && o->fire_f_alpha <= 1.0) || !(o->fire_f_inc >= 1.0) ||
        !(o->fire_f_dec > 0.0 && o->fire_f_dec < 1.0) || o->fire_n_delay < 0 ||
        !(o->fire_max_step > 0.0))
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
    double t_start = now_seconds();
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
    res->seconds = now_seconds() - t_start;
    free(v);
    free(g);
    return PK_OK;
}

/* -- annealing -- */

int pk_anneal_schedule_parse(const char *name, pk_anneal_schedule *sch, pk_err *err)
{
    if (name && strcmp(name, "linear") == 0) {
        *sch = PK_ANNEAL_LINEAR;
        return PK_OK;
    }
    if (name && strcmp(name, "geometric") == 0) {
        *sch = PK_ANNEAL_GEOMETRIC;
        return PK_OK;
    }
    return pk_err_set(err, PK_EINVAL, "unknown schedule '%s' (expected linear or geometric)",
                      name ? name : "(null)");
}

const char *pk_anneal_schedule_name(pk_anneal_schedule sch)
{
    return sch == PK_ANNEAL_GEOMETRIC ? "geometric" : "linear";
}

pk_freesheet_anneal_opts pk_freesheet_anneal_opts_default(void)
{
    pk_freesheet_anneal_opts o;
    memset(&o, 0, sizeof o);
    o.steps = 20000;
    o.t0 = 1e-3;
    o.schedule = PK_ANNEAL_LINEAR;
    o.t_ratio = 1e-3;
    o.friction = 0.5;
    o.dt = 0.0;
    o.dz0 = 0.05;
    o.seed = 1;
    o.quench = pk_freesheet_relax_opts_default();
    o.progress_every = 1000;
    return o;
}

int pk_freesheet_anneal_opts_check(const pk_freesheet_anneal_opts *o, pk_err *err)
{
    if (o->steps < 0)
        return pk_err_set(err, PK_EINVAL, "annealing steps must be >= 0 (got %ld)", o->steps);
    if (!(o->t0 >= 0.0) || !isfinite(o->t0))
        return pk_err_set(err, PK_EINVAL, "initial temperature must be finite and >= 0 (got %g)",
                          o->t0);
    if (!(o->t_ratio > 0.0 && o->t_ratio <= 1.0))
        return pk_err_set(err, PK_EINVAL, "temperature ratio must be in (0, 1] (got %g)",
                          o->t_ratio);
    if (!(o->friction > 0.0) || !isfinite(o->friction))
        return pk_err_set(err, PK_EINVAL, "friction must be finite and > 0 (got %g)", o->friction);
    if (!(o->dt >= 0.0) || !isfinite(o->dt))
        return pk_err_set(err, PK_EINVAL, "time step must be finite and >= 0 (got %g)", o->dt);
    if (!(o->dz0 >= 0.0) || !isfinite(o->dz0))
        return pk_err_set(err, PK_EINVAL,
                          "initial height amplitude must be finite and >= 0 (got %g)", o->dz0);
    if (o->progress && o->progress_every < 1)
        return pk_err_set(err, PK_EINVAL, "progress interval must be >= 1 (got %ld)",
                          o->progress_every);
    return pk_freesheet_relax_opts_check(&o->quench, err);
}

/* xorshift64* (Vigna), private to one run; a zero state is replaced by a fixed constant */
typedef struct {
    uint64_t s;
    int has_spare;
    double spare;
} rng;

static uint64_t rng_next(rng *r)
{
    r->s ^= r->s >> 12;
    r->s ^= r->s << 25;
    r->s ^= r->s >> 27;
    return r->s * 0x2545F4914F6CDD1DULL;
}

/* uniform in (0, 1): 53 random bits, never 0 */
static double rng_uniform(rng *r)
{
    return ((double)(rng_next(r) >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}

/* standard normal, Box-Muller in pairs */
static double rng_normal(rng *r)
{
    if (r->has_spare) {
        r->has_spare = 0;
        return r->spare;
    }
    double u = rng_uniform(r), w = rng_uniform(r);
    double rad = sqrt(-2.0 * log(u)), ang = 2.0 * M_PI * w;
    r->spare = rad * sin(ang);
    r->has_spare = 1;
    return rad * cos(ang);
}

/* Remove the centre-of-mass velocity and the rigid rotation omega = I^-1 L (about the centre of
 * mass, unit masses) from v. */
static void remove_rigid_motion(size_t nn, const double *x, double *v)
{
    double c[3] = {0, 0, 0}, p[3] = {0, 0, 0};
    for (size_t i = 0; i < nn; i++)
        for (int a = 0; a < 3; a++) {
            c[a] += x[3 * i + a];
            p[a] += v[3 * i + a];
        }
    for (int a = 0; a < 3; a++) {
        c[a] /= (double)nn;
        p[a] /= (double)nn;
    }
    double L[3] = {0, 0, 0}, I[3][3] = {{0}};
    for (size_t i = 0; i < nn; i++) {
        double r[3], w[3], l[3];
        for (int a = 0; a < 3; a++) {
            r[a] = x[3 * i + a] - c[a];
            w[a] = v[3 * i + a] - p[a];
        }
        cross(r, w, l);
        double rr = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
        for (int a = 0; a < 3; a++) {
            L[a] += l[a];
            for (int b = 0; b < 3; b++)
                I[a][b] += (a == b ? rr : 0.0) - r[a] * r[b];
        }
    }
    /* omega = I^-1 L by the adjugate; the inertia tensor of a sheet of more than a few nodes is
     * far from singular, but stay safe */
    double A[3][3];
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++)
            A[b][a] = I[(a + 1) % 3][(b + 1) % 3] * I[(a + 2) % 3][(b + 2) % 3] -
                      I[(a + 1) % 3][(b + 2) % 3] * I[(a + 2) % 3][(b + 1) % 3];
    double det = I[0][0] * A[0][0] + I[0][1] * A[1][0] + I[0][2] * A[2][0];
    double om[3] = {0, 0, 0};
    if (fabs(det) > 1e-300)
        for (int a = 0; a < 3; a++)
            om[a] = (A[a][0] * L[0] + A[a][1] * L[1] + A[a][2] * L[2]) / det;
    for (size_t i = 0; i < nn; i++) {
        double r[3], w[3];
        for (int a = 0; a < 3; a++)
            r[a] = x[3 * i + a] - c[a];
        cross(om, r, w);
        for (int a = 0; a < 3; a++)
            v[3 * i + a] -= p[a] + w[a];
    }
}

int pk_freesheet_anneal(pk_freesheet *s, double *x, const pk_freesheet_anneal_opts *o,
                        pk_freesheet_anneal_result *res, pk_err *err)
{
    if (pk_freesheet_anneal_opts_check(o, err) != PK_OK)
        return err ? err->code : PK_EINVAL;
    memset(res, 0, sizeof *res);
    double t_start = now_seconds();
    size_t nn = s->n_nodes, n = 3 * nn;
    double *v = calloc(n, sizeof *v), *g = malloc(n * sizeof *g);
    if (!v || !g) {
        free(v);
        free(g);
        return pk_err_set(err, PK_ENOMEM, "out of memory in the annealing run");
    }
    rng r = {o->seed ? (uint64_t)o->seed : 0x9E3779B97F4A7C15ULL, 0, 0.0};
    for (int k = 0; k < 8; k++) /* decorrelate nearby seeds */
        rng_next(&r);
    /* -- the random initial height field -- */
    for (size_t i = 0; i < nn; i++)
        x[3 * i + 2] += o->dz0 * (2.0 * rng_uniform(&r) - 1.0);

    /* -- Langevin dynamics, BAOAB: kick, drift, thermostat, drift, kick -- */
    double dt = o->dt > 0.0 ? o->dt : 0.1 / sqrt(s->p.k + s->p.kappa_tilde);
    double c1 = exp(-o->friction * dt), c2 = sqrt(1.0 - c1 * c1);
    double e = pk_freesheet_energy(s, x, g, NULL);
    int rc = PK_OK;
    for (long t = 0; t < o->steps; t++) {
        double frac = (double)t / (double)o->steps;
        double T = o->schedule == PK_ANNEAL_GEOMETRIC ? o->t0 * pow(o->t_ratio, frac)
                                                      : o->t0 * (1.0 - frac);
        double sd = c2 * sqrt(T);
        for (size_t i = 0; i < n; i++) {
            v[i] -= 0.5 * dt * g[i];
            x[i] += 0.5 * dt * v[i];
            v[i] = c1 * v[i] + sd * rng_normal(&r);
        }
        remove_rigid_motion(nn, x, v);
        for (size_t i = 0; i < n; i++)
            x[i] += 0.5 * dt * v[i];
        e = pk_freesheet_energy(s, x, g, NULL);
        if (!isfinite(e)) {
            rc = pk_err_set(err, PK_ENUMERIC,
                            "annealing: the energy became non-finite at step %ld (T = %g, dt = "
                            "%g): lower the temperature or the time step",
                            t, T, dt);
            break;
        }
        for (size_t i = 0; i < n; i++)
            v[i] -= 0.5 * dt * g[i];
        if (o->progress && (t + 1) % o->progress_every == 0)
            o->progress(o->progress_ctx, t + 1, o->steps, T, e);
    }
    free(v);
    free(g);
    res->steps = o->steps;
    res->energy_dynamics_end = e;
    res->seconds_dynamics = now_seconds() - t_start;
    if (rc != PK_OK)
        return rc;

    /* -- quench -- */
    rc = pk_freesheet_relax(s, x, &o->quench, &res->quench, err);
    if (rc != PK_OK)
        return rc;
    pk_freesheet_align(s, x);
    res->seconds = now_seconds() - t_start;
    return PK_OK;
}

/* -- observables -- */

/* Eigenvector of the smallest eigenvalue of the symmetric 3x3 matrix A (cyclic Jacobi). */
static void smallest_eigvec(double A[3][3], double out[3])
{
    double V[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    for (int sweep = 0; sweep < 50; sweep++) {
        double off = fabs(A[0][1]) + fabs(A[0][2]) + fabs(A[1][2]);
        double scale = fabs(A[0][0]) + fabs(A[1][1]) + fabs(A[2][2]);
        if (off <= 1e-15 * scale || off == 0.0)
            break;
        for (int p = 0; p < 2; p++)
            for (int q = p + 1; q < 3; q++) {
                if (A[p][q] == 0.0)
                    continue;
                double th = 0.5 * (A[q][q] - A[p][p]) / A[p][q];
                double t = (th >= 0 ? 1.0 : -1.0) / (fabs(th) + sqrt(th * th + 1.0));
                double c = 1.0 / sqrt(t * t + 1.0), sn = t * c;
                for (int k = 0; k < 3; k++) { /* A <- A J */
                    double akp = A[k][p], akq = A[k][q];
                    A[k][p] = c * akp - sn * akq;
                    A[k][q] = sn * akp + c * akq;
                }
                for (int k = 0; k < 3; k++) { /* A <- J^T A */
                    double apk = A[p][k], aqk = A[q][k];
                    A[p][k] = c * apk - sn * aqk;
                    A[q][k] = sn * apk + c * aqk;
                }
                for (int k = 0; k < 3; k++) {
                    double vkp = V[k][p], vkq = V[k][q];
                    V[k][p] = c * vkp - sn * vkq;
                    V[k][q] = sn * vkp + c * vkq;
                }
            }
    }
    int m = 0;
    for (int k = 1; k < 3; k++)
        if (A[k][k] < A[m][m])
            m = k;
    for (int k = 0; k < 3; k++)
        out[k] = V[k][m];
}

static double rim_mean_z(const pk_freesheet *s, const double *x)
{
    double sum = 0.0;
    size_t cnt = 0;
    for (size_t n = 0; n < s->n_nodes; n++)
        if (pk_freesheet_is_boundary(s, n)) {
            sum += x[3 * n + 2];
            cnt++;
        }
    return sum / (double)cnt;
}

void pk_freesheet_align(const pk_freesheet *s, double *x)
{
    size_t nn = s->n_nodes;
    double c[3] = {0, 0, 0};
    for (size_t i = 0; i < nn; i++)
        for (int a = 0; a < 3; a++)
            c[a] += x[3 * i + a];
    for (int a = 0; a < 3; a++)
        c[a] /= (double)nn;
    double C[3][3] = {{0}};
    for (size_t i = 0; i < nn; i++)
        for (int a = 0; a < 3; a++) {
            x[3 * i + a] -= c[a];
        }
    for (size_t i = 0; i < nn; i++)
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++)
                C[a][b] += x[3 * i + a] * x[3 * i + b];
    double nrm[3];
    smallest_eigvec(C, nrm);
    if (nrm[2] < 0.0)
        for (int a = 0; a < 3; a++)
            nrm[a] = -nrm[a];
    /* Rodrigues: the rotation by the smallest angle taking nrm onto z */
    double ax[3] = {nrm[1], -nrm[0], 0.0}; /* nrm x z */
    double sn = sqrt(ax[0] * ax[0] + ax[1] * ax[1]), cs = nrm[2];
    if (sn > 0.0) {
        double u[3] = {ax[0] / sn, ax[1] / sn, 0.0};
        for (size_t i = 0; i < nn; i++) {
            double *r = &x[3 * i], uxr[3];
            cross(u, r, uxr);
            double ur = u[0] * r[0] + u[1] * r[1] + u[2] * r[2], out[3];
            for (int a = 0; a < 3; a++)
                out[a] = r[a] * cs + uxr[a] * sn + u[a] * ur * (1.0 - cs);
            for (int a = 0; a < 3; a++)
                r[a] = out[a];
        }
    }
    /* a cap opens downwards: turn it over (half-turn about x) if the centre is below the rim */
    if (x[3 * s->center + 2] < rim_mean_z(s, x))
        for (size_t i = 0; i < nn; i++) {
            x[3 * i + 1] = -x[3 * i + 1];
            x[3 * i + 2] = -x[3 * i + 2];
        }
}

/* Solve the n x n system A y = b (n <= 4) by Gaussian elimination with partial pivoting; returns
 * 0 when a pivot falls below rel * (largest diagonal of A). */
static int solve_small(int n, double A[4][4], double b[4], double y[4], double rel)
{
    double dmax = 0.0;
    for (int i = 0; i < n; i++)
        dmax = fmax(dmax, fabs(A[i][i]));
    for (int col = 0; col < n; col++) {
        int piv = col;
        for (int r = col + 1; r < n; r++)
            if (fabs(A[r][col]) > fabs(A[piv][col]))
                piv = r;
        if (!(fabs(A[piv][col]) > rel * dmax))
            return 0;
        for (int k = 0; k < n; k++) {
            double t = A[col][k];
            A[col][k] = A[piv][k];
            A[piv][k] = t;
        }
        double t = b[col];
        b[col] = b[piv];
        b[piv] = t;
        for (int r = col + 1; r < n; r++) {
            double f = A[r][col] / A[col][col];
            for (int k = col; k < n; k++)
                A[r][k] -= f * A[col][k];
            b[r] -= f * b[col];
        }
    }
    for (int r = n - 1; r >= 0; r--) {
        double sum = b[r];
        for (int k = r + 1; k < n; k++)
            sum -= A[r][k] * y[k];
        y[r] = sum / A[r][r];
    }
    return 1;
}

int pk_freesheet_observe(pk_freesheet *s, double *x, pk_freesheet_obs *obs, pk_err *err)
{
    memset(obs, 0, sizeof *obs);
    double e = pk_freesheet_energy(s, x, NULL, &obs->parts);
    if (!isfinite(e))
        return pk_err_set(err, PK_ENUMERIC, "free sheet: non-finite energy of the state");
    pk_freesheet_align(s, x);
    size_t nn = s->n_nodes;
    double zr = rim_mean_z(s, x);

    /* -- impurity heights and puckers -- */
    obs->imp_height_min = obs->pucker_min = INFINITY;
    obs->imp_height_max = obs->pucker_max = -INFINITY;
    for (size_t q = 0; q < s->n_imp; q++) {
        size_t i = s->imp_node[q];
        double hgt = x[3 * i + 2] - zr, nb = 0.0;
        for (unsigned k = 0; k < s->n_nbr[i]; k++)
            nb += x[3 * s->nbr[6 * i + k] + 2];
        double pk = x[3 * i + 2] - nb / (double)s->n_nbr[i];
        obs->imp_height_mean += hgt;
        obs->imp_height_min = fmin(obs->imp_height_min, hgt);
        obs->imp_height_max = fmax(obs->imp_height_max, hgt);
        obs->pucker_mean += pk;
        obs->pucker_min = fmin(obs->pucker_min, pk);
        obs->pucker_max = fmax(obs->pucker_max, pk);
        obs->n_pucker_up += pk > 0.0;
        obs->n_pucker_down += pk < 0.0;
    }
    if (s->n_imp) {
        obs->imp_height_mean /= (double)s->n_imp;
        obs->pucker_mean /= (double)s->n_imp;
    } else {
        obs->imp_height_min = obs->imp_height_max = obs->pucker_min = obs->pucker_max = 0.0;
    }
    obs->cap_height = x[3 * s->center + 2] - zr;

    /* -- RMS height and the paraboloid z = c0 + c1 (x^2 + y^2) -- */
    double zm = 0.0;
    for (size_t i = 0; i < nn; i++)
        zm += x[3 * i + 2];
    zm /= (double)nn;
    double s00 = 0, s01 = 0, s11 = 0, b0 = 0, b1 = 0, zz = 0;
    for (size_t i = 0; i < nn; i++) {
        double rho2 = x[3 * i] * x[3 * i] + x[3 * i + 1] * x[3 * i + 1], z = x[3 * i + 2];
        s00 += 1.0;
        s01 += rho2;
        s11 += rho2 * rho2;
        b0 += z;
        b1 += rho2 * z;
        zz += (z - zm) * (z - zm);
    }
    obs->rms_z = sqrt(zz / (double)nn);
    double det = s00 * s11 - s01 * s01;
    obs->curvature = 2.0 * (s00 * b1 - s01 * b0) / det;

    /* -- algebraic sphere: 2 r.c + d = |r|^2, d = rho^2 - |c|^2, in the centred frame -- */
    double A[4][4] = {{0}}, rhs[4] = {0}, y[4];
    for (size_t i = 0; i < nn; i++) {
        const double *r = &x[3 * i];
        double row[4] = {2.0 * r[0], 2.0 * r[1], 2.0 * r[2], 1.0};
        double rr = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
        for (int a = 0; a < 4; a++) {
            rhs[a] += row[a] * rr;
            for (int b = 0; b < 4; b++)
                A[a][b] += row[a] * row[b];
        }
    }
    /* a plane makes the z column vanish; 1e-12 relative is far above round-off of the sums */
    if (solve_small(4, A, rhs, y, 1e-12)) {
        double rho2 = y[3] + y[0] * y[0] + y[1] * y[1] + y[2] * y[2];
        obs->sphere_radius = rho2 > 0.0 ? sqrt(rho2) : INFINITY;
        double ss = 0.0;
        for (size_t i = 0; i < nn && isfinite(obs->sphere_radius); i++) {
            double d[3] = {x[3 * i] - y[0], x[3 * i + 1] - y[1], x[3 * i + 2] - y[2]};
            double dev = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) - obs->sphere_radius;
            ss += dev * dev;
        }
        obs->sphere_rms = isfinite(obs->sphere_radius) ? sqrt(ss / (double)nn) : INFINITY;
    } else {
        obs->sphere_radius = INFINITY;
        obs->sphere_rms = INFINITY;
    }
    return PK_OK;
}

void pk_freesheet_shell_profile(const pk_freesheet *s, const double *x, double *profile)
{
    long R = s->R;
    double zr = rim_mean_z(s, x);
    for (long d = 0; d <= R; d++)
        profile[d] = 0.0;
    for (size_t n = 0; n < s->n_nodes; n++)
        profile[hexlen(s->site[2 * n], s->site[2 * n + 1])] += x[3 * n + 2];
    profile[0] -= zr;
    for (long d = 1; d <= R; d++) /* shell d holds 6d nodes */
        profile[d] = profile[d] / (6.0 * (double)d) - zr;
}
