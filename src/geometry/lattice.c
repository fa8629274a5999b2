/* Host lattices and periodic cells (paper Sec. II.A and V.A): builds the fixed topology of the
 * periodic triangulated sheet. Nodes are the host sites modulo the cell lattice, numbered through
 * the Hermite normal form of the cell; every bond and face corner records once, as an index into
 * a small shift table, across which periodic image it reaches. */
#include "geometry/mesh_internal.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "util/util_internal.h"

/* -- small integer helpers -- */

static long floor_div(long a, long b) /* b > 0 */
{
    long q = a / b;
    if ((a % b != 0) && (a < 0))
        q--;
    return q;
}

/* -- lattice descriptions -- */

/* Forward bond offsets: each bond is generated once, from its first end. */
static const int tri_offsets[3][2] = {{1, 0}, {0, 1}, {-1, 1}};
static const int sq_offsets[4][2] = {{1, 0}, {0, 1}, {1, 1}, {1, -1}}; /* diagonals: even sites */

static int n_offsets(pk_lattice_kind k)
{
    return k == PK_LATTICE_TRI ? 3 : 4;
}

static const int *offset_of(pk_lattice_kind k, int o)
{
    return k == PK_LATTICE_TRI ? tri_offsets[o] : sq_offsets[o];
}

static int is_even_site(long i, long j)
{
    return ((i + j) % 2 + 2) % 2 == 0;
}

/* Does site (i, j) own a bond along forward offset o? */
static int has_offset(pk_lattice_kind k, long i, long j, int o)
{
    if (k == PK_LATTICE_TRI || o < 2)
        return 1;
    return is_even_site(i, j);
}

static const char *const lattice_names[] = {"tri", "square"}; /* by pk_lattice_kind */

int pk_lattice_parse(const char *name, pk_lattice_kind *kind, pk_err *err)
{
    long i = pk_name_index(lattice_names, PK_N_NAMES(lattice_names), name);
    if (i < 0 && name && strcmp(name, "triangular") == 0)
        i = PK_LATTICE_TRI; /* the long name is accepted too */
    if (i >= 0) {
        *kind = (pk_lattice_kind)i;
        return PK_OK;
    }
    return pk_err_set(err, PK_EINVAL, "unknown lattice '%s' (expected tri or square)",
                      name ? name : "(null)");
}

const char *pk_lattice_name(pk_lattice_kind kind)
{
    const char *s = pk_name_of(lattice_names, PK_N_NAMES(lattice_names), (long)kind);
    return s ? s : "square"; /* as before the table: anything but tri was called square */
}

pk_cell pk_cell_hex(long R)
{
    pk_cell c = {R, R, -R, 2 * R};
    return c;
}

pk_cell pk_cell_square(long R)
{
    pk_cell c = {2 * R, 0, 0, 2 * R};
    return c;
}

long pk_cell_det(const pk_cell *c)
{
    return c->a11 * c->a22 - c->a12 * c->a21;
}

void pk_lattice_vectors(pk_lattice_kind kind, double a1[2], double a2[2])
{
    a1[0] = 1.0;
    a1[1] = 0.0;
    if (kind == PK_LATTICE_TRI) {
        a2[0] = 0.5;
        a2[1] = sqrt(3.0) / 2.0;
    } else {
        a2[0] = 0.0;
        a2[1] = 1.0;
    }
}

/* -- site reduction -- */

/* Reduce site (i, j) into the fundamental domain [0,p) x [0,r); return the node index and the
 * Hermite-basis coefficients (k0, k1) of the image the site lies in. */
static size_t reduce_site(const pk_mesh *m, long i, long j, long *k0, long *k1)
{
    long c0 = floor_div(i, m->hnf_p);
    i -= c0 * m->hnf_p;
    j -= c0 * m->hnf_q;
    long c1 = floor_div(j, m->hnf_r);
    j -= c1 * m->hnf_r;
    if (k0)
        *k0 = c0;
    if (k1)
        *k1 = c1;
    return (size_t)(i * m->hnf_r + j);
}

/* Index of shift (k0, k1) in the table, adding it if new; PK_MAX_SHIFTS if the table is full. */
static unsigned shift_index(pk_mesh *m, long k0, long k1)
{
    for (size_t s = 0; s < m->n_shifts; s++)
        if (m->shift_k[s][0] == k0 && m->shift_k[s][1] == k1)
            return (unsigned)s;
    if (m->n_shifts == PK_MAX_SHIFTS)
        return PK_MAX_SHIFTS;
    size_t s = m->n_shifts++;
    m->shift_k[s][0] = k0;
    m->shift_k[s][1] = k1;
    /* B1 = (p, q), B2 = (0, r) in host components */
    double bi = (double)(k0 * m->hnf_p), bj = (double)(k0 * m->hnf_q + k1 * m->hnf_r);
    m->shift_xy[s][0] = bi * m->a1[0] + bj * m->a2[0];
    m->shift_xy[s][1] = bi * m->a1[1] + bj * m->a2[1];
    return (unsigned)s;
}

/* -- construction -- */

static int build_bonds(pk_mesh *m, long *bond_slot, pk_err *err)
{
    int no = n_offsets(m->kind);
    size_t nb = 0;
    for (size_t n = 0; n < m->n_nodes; n++) {
        long i = (long)n / m->hnf_r, j = (long)n % m->hnf_r;
        for (int o = 0; o < no; o++) {
            bond_slot[(size_t)no * n + (size_t)o] = -1;
            if (!has_offset(m->kind, i, j, o))
                continue;
            const int *d = offset_of(m->kind, o);
            long k0, k1;
            size_t t = reduce_site(m, i + d[0], j + d[1], &k0, &k1);
            unsigned s = shift_index(m, k0, k1);
            if (s == PK_MAX_SHIFTS || t == n)
                return pk_err_set(err, PK_EINVAL,
                                  "cell (%ld,%ld;%ld,%ld) is too small: a bond joins a node to "
                                  "its own image",
                                  m->cell.a11, m->cell.a12, m->cell.a21, m->cell.a22);
            m->bonds[nb].i = n;
            m->bonds[nb].j = t;
            m->bonds[nb].shift = s;
            m->bonds[nb].is_diagonal = (m->kind == PK_LATTICE_SQUARE && o >= 2);
            bond_slot[(size_t)no * n + (size_t)o] = (long)nb;
            nb++;
        }
    }
    m->n_bonds = nb;
    return PK_OK;
}

/* Bond index of the edge between (unreduced) sites u and w, or -1. */
static long edge_bond(const pk_mesh *m, const long *bond_slot, long ui, long uj, long wi, long wj)
{
    int no = n_offsets(m->kind);
    for (int o = 0; o < no; o++) {
        const int *d = offset_of(m->kind, o);
        if (wi - ui == d[0] && wj - uj == d[1])
            return bond_slot[(size_t)no * reduce_site(m, ui, uj, NULL, NULL) + (size_t)o];
        if (ui - wi == d[0] && uj - wj == d[1])
            return bond_slot[(size_t)no * reduce_site(m, wi, wj, NULL, NULL) + (size_t)o];
    }
    return -1;
}

static int build_faces(pk_mesh *m, const long *bond_slot, pk_err *err)
{
    /* corner offsets of the two faces owned by the site at their lower-left corner */
    static const int tri_f[2][3][2] = {{{0, 0}, {1, 0}, {0, 1}}, {{1, 0}, {1, 1}, {0, 1}}};
    static const int sq_even[2][3][2] = {{{0, 0}, {1, 0}, {1, 1}}, {{0, 0}, {1, 1}, {0, 1}}};
    static const int sq_odd[2][3][2] = {{{0, 0}, {1, 0}, {0, 1}}, {{1, 0}, {1, 1}, {0, 1}}};
    size_t *count = calloc(m->n_bonds, sizeof *count);
    if (!count)
        return pk_err_set(err, PK_ENOMEM, "out of memory building faces");
    size_t nf = 0;
    int rc = PK_OK;
    for (size_t n = 0; n < m->n_nodes && rc == PK_OK; n++) {
        long i = (long)n / m->hnf_r, j = (long)n % m->hnf_r;
        const int(*tmpl)[3][2] = m->kind == PK_LATTICE_TRI ? tri_f
                                 : is_even_site(i, j)      ? sq_even
                                                           : sq_odd;
        for (int t = 0; t < 2 && rc == PK_OK; t++) {
            long si[3], sj[3], k0[3], k1[3];
            size_t node[3];
            for (int c = 0; c < 3; c++) {
                si[c] = i + tmpl[t][c][0];
                sj[c] = j + tmpl[t][c][1];
                node[c] = reduce_site(m, si[c], sj[c], &k0[c], &k1[c]);
            }
            pk_face *f = &m->faces[nf];
            f->a = node[0];
            f->b = node[1];
            f->c = node[2];
            f->shift_b = shift_index(m, k0[1] - k0[0], k1[1] - k1[0]);
            f->shift_c = shift_index(m, k0[2] - k0[0], k1[2] - k1[0]);
            if (f->shift_b == PK_MAX_SHIFTS || f->shift_c == PK_MAX_SHIFTS) {
                rc = pk_err_set(err, PK_EINVAL, "cell is too small (too many periodic images)");
                break;
            }
            for (int e = 0; e < 3; e++) {
                int c2 = (e + 1) % 3;
                long b = edge_bond(m, bond_slot, si[e], sj[e], si[c2], sj[c2]);
                if (b < 0 || count[b] >= 2) {
                    rc = pk_err_set(err, PK_EINVAL,
                                    "cell (%ld,%ld;%ld,%ld) is too small to be a periodic "
                                    "triangulation (an edge borders more than two faces)",
                                    m->cell.a11, m->cell.a12, m->cell.a21, m->cell.a22);
                    break;
                }
                m->hinge_faces[2 * (size_t)b + count[b]++] = nf;
            }
            nf++;
        }
    }
    for (size_t b = 0; b < m->n_bonds && rc == PK_OK; b++)
        if (count[b] != 2)
            rc = pk_err_set(err, PK_EINVAL, "cell is too small: an edge borders %zu faces",
                            count[b]);
    m->n_faces = nf;
    free(count);
    return rc;
}

/* Reject duplicate bonds (two springs joining the same pair of nodes across the same image),
 * which appear when the cell is only one or two lattice spacings wide: every node's neighbour
 * list, seen from that node with signed shifts, must have distinct entries. */
static int check_distinct_bonds(const pk_mesh *m, pk_err *err)
{
    enum { MAX_NB = 8 };
    long(*nb)[3] = malloc(m->n_nodes * MAX_NB * sizeof *nb);
    unsigned char *cnt = calloc(m->n_nodes, 1);
    int rc = PK_OK;
    if (!nb || !cnt) {
        rc = pk_err_set(err, PK_ENOMEM, "out of memory checking the mesh");
        goto done;
    }
    for (size_t b = 0; b < m->n_bonds; b++) {
        const pk_bond *x = &m->bonds[b];
        const long *k = m->shift_k[x->shift];
        long *e = nb[x->i * MAX_NB + cnt[x->i]++];
        e[0] = (long)x->j, e[1] = k[0], e[2] = k[1];
        e = nb[x->j * MAX_NB + cnt[x->j]++];
        e[0] = (long)x->i, e[1] = -k[0], e[2] = -k[1];
    }
    for (size_t n = 0; n < m->n_nodes && rc == PK_OK; n++)
        for (unsigned a = 0; a < cnt[n]; a++)
            for (unsigned c = a + 1; c < cnt[n]; c++) {
                const long *u = nb[n * MAX_NB + a], *v = nb[n * MAX_NB + c];
                if (u[0] == v[0] && u[1] == v[1] && u[2] == v[2])
                    rc = pk_err_set(err, PK_EINVAL,
                                    "cell (%ld,%ld;%ld,%ld) is too small: two bonds join the "
                                    "same pair of nodes",
                                    m->cell.a11, m->cell.a12, m->cell.a21, m->cell.a22);
            }
done:
    free(nb);
    free(cnt);
    return rc;
}

pk_mesh *pk_mesh_create(pk_lattice_kind kind, const pk_cell *cell, pk_err *err)
{
    long *bond_slot = NULL;
    if (kind != PK_LATTICE_TRI && kind != PK_LATTICE_SQUARE) {
        pk_err_set(err, PK_EINVAL, "unknown lattice kind %d", (int)kind);
        return NULL;
    }
    long det = pk_cell_det(cell);
    if (det == 0) {
        pk_err_set(err, PK_EINVAL, "cell (%ld,%ld;%ld,%ld) is degenerate (determinant 0)",
                   cell->a11, cell->a12, cell->a21, cell->a22);
        return NULL;
    }
    if (labs(det) > 100000000L) {
        pk_err_set(err, PK_EINVAL, "cell has %ld nodes; at most 1e8 are supported", labs(det));
        return NULL;
    }
    if (kind == PK_LATTICE_SQUARE &&
        (!is_even_site(cell->a11, cell->a12) || !is_even_site(cell->a21, cell->a22))) {
        pk_err_set(err, PK_EINVAL,
                   "square-lattice cell (%ld,%ld;%ld,%ld): both cell vectors must join even "
                   "sites (a11+a12 and a21+a22 even) for the diagonals to be periodic",
                   cell->a11, cell->a12, cell->a21, cell->a22);
        return NULL;
    }
    pk_mesh *m = calloc(1, sizeof *m);
    if (!m)
        goto oom;
    m->kind = kind;
    m->cell = *cell;
    pk_lattice_vectors(kind, m->a1, m->a2);
    m->A1[0] = cell->a11 * m->a1[0] + cell->a12 * m->a2[0];
    m->A1[1] = cell->a11 * m->a1[1] + cell->a12 * m->a2[1];
    m->A2[0] = cell->a21 * m->a1[0] + cell->a22 * m->a2[0];
    m->A2[1] = cell->a21 * m->a1[1] + cell->a22 * m->a2[1];

    /* Hermite basis of the cell lattice: B1 = x*A1 + y*A2 = (g, q), B2 = (0, r). */
    long x, y;
    long g = pk_gcd_ext(cell->a11, cell->a21, &x, &y);
    long q = x * cell->a12 + y * cell->a22;
    long r = (cell->a21 / g) * cell->a12 - (cell->a11 / g) * cell->a22;
    if (r < 0)
        r = -r;
    m->hnf_p = g;
    m->hnf_r = r;
    m->hnf_q = ((q % r) + r) % r;
    m->n_nodes = (size_t)labs(det);

    int no = n_offsets(kind);
    size_t nn = m->n_nodes;
    m->ref_xy = malloc(2 * nn * sizeof *m->ref_xy);
    m->bonds = malloc((size_t)no * nn * sizeof *m->bonds);
    m->faces = malloc(2 * nn * sizeof *m->faces);
    m->hinge_faces = malloc(2 * (size_t)no * nn * sizeof *m->hinge_faces);
    m->coordination = calloc(nn, 1);
    bond_slot = malloc((size_t)no * nn * sizeof *bond_slot);
    if (!m->ref_xy || !m->bonds || !m->faces || !m->hinge_faces || !m->coordination || !bond_slot)
        goto oom;
    for (size_t n = 0; n < nn; n++) {
        long i = (long)n / r, j = (long)n % r;
        m->ref_xy[2 * n] = (double)i * m->a1[0] + (double)j * m->a2[0];
        m->ref_xy[2 * n + 1] = (double)i * m->a1[1] + (double)j * m->a2[1];
    }
    shift_index(m, 0, 0); /* shift 0 is the zero vector */
    if (build_bonds(m, bond_slot, err) != PK_OK || check_distinct_bonds(m, err) != PK_OK ||
        build_faces(m, bond_slot, err) != PK_OK)
        goto fail;
    for (size_t b = 0; b < m->n_bonds; b++) {
        m->coordination[m->bonds[b].i]++;
        m->coordination[m->bonds[b].j]++;
    }
    free(bond_slot);
    return m;
oom:
    pk_err_set(err, PK_ENOMEM, "out of memory creating a mesh of %ld nodes", labs(det));
fail:
    free(bond_slot);
    pk_mesh_destroy(m);
    return NULL;
}

void pk_mesh_destroy(pk_mesh *m)
{
    if (!m)
        return;
    free(m->ref_xy);
    free(m->bonds);
    free(m->faces);
    free(m->hinge_faces);
    free(m->coordination);
    free(m);
}

/* -- accessors -- */

PK_GETTER(pk_lattice_kind, pk_mesh_lattice, pk_mesh, kind)
PK_GETTER(pk_cell, pk_mesh_cell, pk_mesh, cell)
PK_GETTER(size_t, pk_mesh_n_nodes, pk_mesh, n_nodes)
PK_GETTER(size_t, pk_mesh_n_bonds, pk_mesh, n_bonds)
PK_GETTER(size_t, pk_mesh_n_faces, pk_mesh, n_faces)
PK_GETTER(size_t, pk_mesh_n_hinges, pk_mesh, n_bonds)

size_t pk_mesh_node_of_site(const pk_mesh *m, long i, long j)
{
    return reduce_site(m, i, j, NULL, NULL);
}

void pk_mesh_site_of_node(const pk_mesh *m, size_t n, long *i, long *j)
{
    *i = (long)n / m->hnf_r;
    *j = (long)n % m->hnf_r;
}

void pk_mesh_node_position(const pk_mesh *m, size_t n, double xy[2])
{
    xy[0] = m->ref_xy[2 * n];
    xy[1] = m->ref_xy[2 * n + 1];
}

void pk_mesh_cell_vectors(const pk_mesh *m, double A1[2], double A2[2])
{
    memcpy(A1, m->A1, sizeof m->A1);
    memcpy(A2, m->A2, sizeof m->A2);
}

double pk_mesh_cell_area(const pk_mesh *m)
{
    return fabs(m->A1[0] * m->A2[1] - m->A1[1] * m->A2[0]);
}

void pk_mesh_min_image(const pk_mesh *m, size_t from, size_t to, double d[2])
{
    double dx = m->ref_xy[2 * to] - m->ref_xy[2 * from];
    double dy = m->ref_xy[2 * to + 1] - m->ref_xy[2 * from + 1];
    /* fractional coordinates in the cell basis, rounded, then the 3x3 neighbouring images */
    double det = m->A1[0] * m->A2[1] - m->A1[1] * m->A2[0];
    double f1 = (dx * m->A2[1] - dy * m->A2[0]) / det;
    double f2 = (-dx * m->A1[1] + dy * m->A1[0]) / det;
    double r1 = nearbyint(f1), r2 = nearbyint(f2);
    double best = INFINITY;
    for (int u = -1; u <= 1; u++)
        for (int v = -1; v <= 1; v++) {
            double c1 = r1 + u, c2 = r2 + v;
            double ex = dx - c1 * m->A1[0] - c2 * m->A2[0];
            double ey = dy - c1 * m->A1[1] - c2 * m->A2[1];
            double r = ex * ex + ey * ey;
            if (r < best - 1e-12) {
                best = r;
                d[0] = ex;
                d[1] = ey;
            }
        }
}

pk_bond pk_mesh_bond(const pk_mesh *m, size_t b)
{
    return m->bonds[b];
}

pk_face pk_mesh_face(const pk_mesh *m, size_t f)
{
    return m->faces[f];
}

void pk_mesh_hinge(const pk_mesh *m, size_t h, size_t *face_a, size_t *face_b)
{
    *face_a = m->hinge_faces[2 * h];
    *face_b = m->hinge_faces[2 * h + 1];
}

unsigned pk_mesh_coordination(const pk_mesh *m, size_t n)
{
    return m->coordination[n];
}

PK_GETTER(size_t, pk_mesh_n_shifts, pk_mesh, n_shifts)

void pk_mesh_shift(const pk_mesh *m, unsigned s, double v[2])
{
    v[0] = m->shift_xy[s][0];
    v[1] = m->shift_xy[s][1];
}
