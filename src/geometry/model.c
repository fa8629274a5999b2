/* The discrete model (paper Eq. (discen), Sec. II.A and V.A): impurity placement, rest lengths,
 * and the mappings between discrete (k, kt, eps) and continuum (Y, kappa, Omega0, gamma)
 * parameters. */
#include "pucker/model.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "geometry/mesh_internal.h"
#include "geometry/model_internal.h"
#include "util/util_internal.h"

/* -- parameters -- */

static const char *const omega0_names[] = {"linear", "exact"}; /* by pk_omega0_conv */

int pk_omega0_parse(const char *name, pk_omega0_conv *conv, pk_err *err)
{
    long i = pk_name_index(omega0_names, PK_N_NAMES(omega0_names), name);
    if (i >= 0) {
        *conv = (pk_omega0_conv)i;
        return PK_OK;
    }
    return pk_err_set(err, PK_EINVAL, "unknown Omega0 convention '%s' (expected linear or exact)",
                      name ? name : "(null)");
}

const char *pk_omega0_name(pk_omega0_conv conv)
{
    const char *s = pk_name_of(omega0_names, PK_N_NAMES(omega0_names), (long)conv);
    return s ? s : "linear"; /* as before the table: anything but exact was called linear */
}

double pk_omega0(pk_lattice_kind kind, double eps, pk_omega0_conv conv)
{
    if (kind == PK_LATTICE_SQUARE)
        return 4.0 * eps; /* Eq. (sqomega0): exact on the square host */
    if (conv == PK_OMEGA0_LINEAR)
        return 2.0 * sqrt(3.0) * eps; /* the paper's 3.46*eps */
    return 3.0 * (sqrt((1.0 + eps) * (1.0 + eps) - 0.25) - sqrt(3.0) / 2.0);
}

double pk_young_modulus(pk_lattice_kind kind, double k)
{
    return kind == PK_LATTICE_TRI ? 2.0 * k / sqrt(3.0) : 4.0 * k / 3.0;
}

double pk_kappa_continuum(pk_lattice_kind kind, double kappa_tilde)
{
    return kind == PK_LATTICE_TRI ? sqrt(3.0) / 2.0 * kappa_tilde : kappa_tilde;
}

double pk_gamma_of(pk_lattice_kind kind, double eps, double k, double kappa_tilde,
                   pk_omega0_conv conv)
{
    /* Y*Omega0/kappa reduces to 4*Omega0*k/(3*kt) on both hosts */
    return 4.0 * pk_omega0(kind, eps, conv) * k / (3.0 * kappa_tilde);
}

double pk_kappa_tilde_for_gamma(pk_lattice_kind kind, double eps, double k, double gamma,
                                pk_omega0_conv conv)
{
    return 4.0 * pk_omega0(kind, eps, conv) * k / (3.0 * gamma);
}

double pk_prismatic_height(double eps)
{
    return sqrt(2.0 * eps + eps * eps);
}

int pk_params_check(const pk_params *p, pk_err *err)
{
    if (!(p->eps > -1.0) || !isfinite(p->eps))
        return pk_err_set(err, PK_EINVAL, "eps must be a finite number > -1 (got %g)", p->eps);
    if (!(p->k > 0.0) || !isfinite(p->k))
        return pk_err_set(err, PK_EINVAL, "spring constant k must be finite and > 0 (got %g)",
                          p->k);
    if (!(p->kappa_tilde >= 0.0) || !isfinite(p->kappa_tilde))
        return pk_err_set(err, PK_EINVAL,
                          "bending rigidity kappa_tilde must be finite and >= 0 (got %g)",
                          p->kappa_tilde);
    return PK_OK;
}

static const char *const imp_kind_names[] = {"none", "single", "array", "sites"}; /* pk_imp_kind */

const char *pk_imp_kind_name(pk_imp_kind kind)
{
    const char *s = pk_name_of(imp_kind_names, PK_N_NAMES(imp_kind_names), (long)kind);
    return s ? s : "unknown";
}

/* -- impurity placement -- */

static void superlattice_basis(pk_lattice_kind kind, long n, long m, long b[4])
{
    b[0] = n;
    b[1] = m;
    if (kind == PK_LATTICE_TRI) { /* turn by 60 deg: a1 -> a2, a2 -> a2 - a1 */
        b[2] = -m;
        b[3] = n + m;
    } else { /* turn by 90 deg: a1 -> a2, a2 -> -a1 */
        b[2] = -m;
        b[3] = n;
    }
}

static int place_array(pk_model *md, pk_err *err)
{
    const pk_cell *c = &md->cell;
    long *b = md->b;
    superlattice_basis(md->kind, md->imp.n, md->imp.m, b);
    long detb = b[0] * b[3] - b[1] * b[2];
    if (detb == 0)
        return pk_err_set(err, PK_EINVAL, "array (%ld,%ld) is degenerate", md->imp.n, md->imp.m);
    if (md->kind == PK_LATTICE_SQUARE && ((md->imp.n + md->imp.m) % 2 != 0))
        return pk_err_set(err, PK_EINVAL,
                          "square-lattice array (%ld,%ld) puts impurities on odd (4-bond) sites; "
                          "n + m must be even",
                          md->imp.n, md->imp.m);
    /* cell vectors in superlattice coordinates: A = c1*b1 + c2*b2, all integers */
    long A[2][2] = {{c->a11, c->a12}, {c->a21, c->a22}}, C[2][2];
    for (int r = 0; r < 2; r++) {
        long n1 = A[r][0] * b[3] - A[r][1] * b[2];
        long n2 = b[0] * A[r][1] - b[1] * A[r][0];
        if (n1 % detb != 0 || n2 % detb != 0)
            return pk_err_set(err, PK_EINVAL,
                              "array (%ld,%ld) is not commensurate with the cell "
                              "(%ld,%ld;%ld,%ld): cell vector %d is not a superlattice vector",
                              md->imp.n, md->imp.m, c->a11, c->a12, c->a21, c->a22, r + 1);
        C[r][0] = n1 / detb;
        C[r][1] = n2 / detb;
    }
    /* Hermite basis of the cell lattice in superlattice coordinates: (p, q), (0, r) */
    long p = pk_gcd(C[0][0], C[1][0]);
    long rr = (C[1][0] / p) * C[0][1] - (C[0][0] / p) * C[1][1];
    if (rr < 0)
        rr = -rr;
    md->nu = p;
    md->nv = rr;
    md->n_imp = (size_t)(p * rr);
    md->imp_node = malloc(md->n_imp * sizeof *md->imp_node);
    if (!md->imp_node)
        return pk_err_set(err, PK_ENOMEM, "out of memory placing impurities");
    for (long u = 0; u < p; u++)
        for (long v = 0; v < rr; v++) {
            long si = u * b[0] + v * b[2], sj = u * b[1] + v * b[3];
            md->imp_node[u * rr + v] = pk_mesh_node_of_site(md->mesh, si, sj);
        }
    return PK_OK;
}

static int place_sites(pk_model *md, pk_err *err)
{
    md->n_imp = md->imp.n_sites;
    md->imp_node = malloc((md->n_imp ? md->n_imp : 1) * sizeof *md->imp_node);
    if (!md->imp_node)
        return pk_err_set(err, PK_ENOMEM, "out of memory placing impurities");
    for (size_t q = 0; q < md->n_imp; q++) {
        long i = md->sites[2 * q], j = md->sites[2 * q + 1];
        if (md->kind == PK_LATTICE_SQUARE && ((i + j) % 2 != 0))
            return pk_err_set(err, PK_EINVAL,
                              "impurity site (%ld,%ld) is an odd (4-bond) site of the square "
                              "lattice; impurities go on sites with i + j even",
                              i, j);
        md->imp_node[q] = pk_mesh_node_of_site(md->mesh, i, j);
    }
    return PK_OK;
}

/* -- rest lengths -- */

static void set_rest_lengths(pk_model *md)
{
    double eps = md->params.eps;
    for (size_t b = 0; b < md->mesh->n_bonds; b++) {
        const pk_bond *bd = &md->mesh->bonds[b];
        int ei = md->imp_of_node[bd->i] >= 0, ej = md->imp_of_node[bd->j] >= 0;
        if (bd->is_diagonal) {
            /* right triangle through the odd corner: legs 1 or 1+eps (Sec. V.A) */
            double li = ei ? 1.0 + eps : 1.0, lj = ej ? 1.0 + eps : 1.0;
            md->rest[b] = sqrt(li * li + lj * lj);
        } else {
            md->rest[b] = 1.0 + eps * (double)(ei + ej);
        }
    }
}

/* -- construction -- */

pk_model *pk_model_create(pk_lattice_kind kind, const pk_cell *cell, const pk_impurities *imp,
                          const pk_params *params, pk_err *err)
{
    if (pk_params_check(params, err) != PK_OK)
        return NULL;
    pk_model *md = calloc(1, sizeof *md);
    if (!md) {
        pk_err_set(err, PK_ENOMEM, "out of memory creating the model");
        return NULL;
    }
    md->kind = kind;
    md->cell = *cell;
    md->params = *params;
    md->imp = *imp;
    md->imp.sites = NULL;
    md->mesh = pk_mesh_create(kind, cell, err);
    if (!md->mesh)
        goto fail;
    size_t nn = md->mesh->n_nodes;
    int rc = PK_OK;
    switch (imp->kind) {
    case PK_IMP_NONE:
        md->n_imp = 0;
        md->imp_node = malloc(sizeof *md->imp_node);
        if (!md->imp_node)
            rc = pk_err_set(err, PK_ENOMEM, "out of memory");
        break;
    case PK_IMP_SINGLE: {
        /* its images form the lattice of the cell itself: an array with one impurity per cell */
        md->n_imp = 1;
        md->nu = md->nv = 1;
        md->b[0] = cell->a11, md->b[1] = cell->a12, md->b[2] = cell->a21, md->b[3] = cell->a22;
        md->imp_node = malloc(sizeof *md->imp_node);
        if (!md->imp_node)
            rc = pk_err_set(err, PK_ENOMEM, "out of memory");
        else
            md->imp_node[0] = pk_mesh_node_of_site(md->mesh, 0, 0);
        break;
    }
    case PK_IMP_ARRAY:
        rc = place_array(md, err);
        break;
    case PK_IMP_SITES:
        if (imp->n_sites == 0 || !imp->sites) {
            rc = pk_err_set(err, PK_EINVAL, "an explicit impurity list needs at least one site");
            break;
        }
        md->sites = malloc(2 * imp->n_sites * sizeof *md->sites);
        if (!md->sites) {
            rc = pk_err_set(err, PK_ENOMEM, "out of memory");
            break;
        }
        memcpy(md->sites, imp->sites, 2 * imp->n_sites * sizeof *md->sites);
        md->imp.sites = md->sites;
        rc = place_sites(md, err);
        break;
    default:
        rc = pk_err_set(err, PK_EINVAL, "unknown impurity kind %d", (int)imp->kind);
    }
    if (rc != PK_OK)
        goto fail;
    md->imp_of_node = malloc(nn * sizeof *md->imp_of_node);
    md->rest = malloc(md->mesh->n_bonds * sizeof *md->rest);
    if (!md->imp_of_node || !md->rest) {
        pk_err_set(err, PK_ENOMEM, "out of memory creating the model");
        goto fail;
    }
    for (size_t n = 0; n < nn; n++)
        md->imp_of_node[n] = -1;
    for (size_t q = 0; q < md->n_imp; q++) {
        size_t n = md->imp_node[q];
        if (md->imp_of_node[n] >= 0) {
            long i, j;
            pk_mesh_site_of_node(md->mesh, n, &i, &j);
            pk_err_set(err, PK_EINVAL,
                       "impurities %ld and %zu fall on the same node (site %ld,%ld modulo the "
                       "cell)",
                       md->imp_of_node[n], q, i, j);
            goto fail;
        }
        md->imp_of_node[n] = (long)q;
    }
    set_rest_lengths(md);
    return md;
fail:
    pk_model_destroy(md);
    return NULL;
}

void pk_model_destroy(pk_model *m)
{
    if (!m)
        return;
    pk_mesh_destroy(m->mesh);
    free(m->imp_node);
    free(m->imp_of_node);
    free(m->rest);
    free(m->sites);
    free(m);
}

pk_model *pk_model_with_params(const pk_model *m, const pk_params *params, pk_err *err)
{
    return pk_model_create(m->kind, &m->cell, &m->imp, params, err);
}

/* -- accessors -- */

const pk_mesh *pk_model_mesh(const pk_model *m)
{
    return m->mesh;
}
pk_params pk_model_params(const pk_model *m)
{
    return m->params;
}
size_t pk_model_n_nodes(const pk_model *m)
{
    return m->mesh->n_nodes;
}
size_t pk_model_n_dof(const pk_model *m)
{
    return 3 * m->mesh->n_nodes + 3;
}
size_t pk_model_n_impurities(const pk_model *m)
{
    return m->n_imp;
}
size_t pk_model_impurity_node(const pk_model *m, size_t q)
{
    return m->imp_node[q];
}
long pk_model_impurity_of_node(const pk_model *m, size_t n)
{
    return m->imp_of_node[n];
}
const pk_impurities *pk_model_impurities(const pk_model *m)
{
    return &m->imp;
}
double pk_model_rest_length(const pk_model *m, size_t b)
{
    return m->rest[b];
}

int pk_model_array_shape(const pk_model *m, long b[4], long *nu, long *nv)
{
    if (m->imp.kind != PK_IMP_ARRAY && m->imp.kind != PK_IMP_SINGLE)
        return 0;
    memcpy(b, m->b, sizeof m->b);
    *nu = m->nu;
    *nv = m->nv;
    return 1;
}

void pk_model_reference_state(const pk_model *m, double *x)
{
    size_t nn = m->mesh->n_nodes;
    for (size_t n = 0; n < nn; n++) {
        x[3 * n] = m->mesh->ref_xy[2 * n];
        x[3 * n + 1] = m->mesh->ref_xy[2 * n + 1];
        x[3 * n + 2] = 0.0;
    }
    x[3 * nn] = x[3 * nn + 1] = x[3 * nn + 2] = 0.0;
}

void pk_model_node_cartesian(const pk_model *m, const double *x, size_t n, double r[3])
{
    size_t nn = m->mesh->n_nodes;
    double exx = x[3 * nn], eyy = x[3 * nn + 1], exy = x[3 * nn + 2];
    double sx = x[3 * n], sy = x[3 * n + 1];
    r[0] = (1.0 + exx) * sx + exy * sy;
    r[1] = exy * sx + (1.0 + eyy) * sy;
    r[2] = x[3 * n + 2];
}
