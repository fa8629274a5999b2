/* Assembly of the exact Hessian of Eq. (discen): every energy term is a function of Cartesian
 * edge vectors q = (F w, dz), w the scaled in-plane edge; the chain rule from edge space to
 * (s, e) is done once, in scatter(). Writes into a sink: the node block (3x3 blocks or the scalar
 * z-z pattern of the pencil) and the strain border. No CHOLMOD here. */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "stability/hessian_internal.h"

/* -- assembly -- */

/* One edge of an energy term: q = (F w, z_to - z_from), w = s_to - s_from + reference shift. */
typedef struct {
    size_t from, to;
    double w[2];
    double e[3];
} edge;

static inline void make_edge(const pk_mesh *mesh, const double *x, const double F[2][2],
                             size_t from, size_t to, unsigned shift, edge *ed)
{
    const double *v = mesh->shift_xy[shift];
    ed->from = from;
    ed->to = to;
    ed->w[0] = x[3 * to] - x[3 * from] + v[0];
    ed->w[1] = x[3 * to + 1] - x[3 * from + 1] + v[1];
    ed->e[0] = F[0][0] * ed->w[0] + F[0][1] * ed->w[1];
    ed->e[1] = F[1][0] * ed->w[0] + F[1][1] * ed->w[1];
    ed->e[2] = x[3 * to + 2] - x[3 * from + 2];
}

/* Add sign*M (M[a][b] = d2E / dx_{I,a} dx_{J,b}) to the upper triangle. Blocks with I > J are
 * skipped: every element visits both orders, and the (J, I) visit carries M^T. */
static inline void add_block(sink *s, size_t I, size_t J, const double M[3][3], double sign)
{
    if (I > J)
        return;
    const node_graph *g = s->g;
    if (s->zz) {
        size_t pos = (size_t)s->colp[J] + (I == J ? graph_n_lower(g, J) : graph_rank(g, J, I));
        s->val[pos] += sign * M[2][2];
        return;
    }
    int na = s->flat ? 2 : 3;
    if (I < J) {
        size_t r3 = 3 * graph_rank(g, J, I);
        for (int b = 0; b < na; b++) {
            double *col = s->val + s->colp[3 * J + b] + r3;
            for (int a = 0; a < na; a++)
                col[a] += sign * M[a][b];
        }
    } else {
        size_t d3 = 3 * graph_n_lower(g, J);
        for (int b = 0; b < na; b++) {
            double *col = s->val + s->colp[3 * J + b] + d3;
            for (int a = 0; a <= b; a++)
                col[a] += sign * M[a][b];
        }
    }
}

/* The chain rule from edge space to (s, e) for one element with m edges: He is its Hessian with
 * respect to the Cartesian edge vectors ((3m) x (3m), row-major), Ge its gradient (NULL when
 * another element carries it), nz[p*m+q] = 0 marks a zero block. With P = diag(F, 1),
 * dq_p/ds_to = P, dq_p/ds_from = -P, dq_p/de_c = (M_c w_p, 0), d2q_p/ds_to de_c = M_c:
 *   node-node      P He_pq P,
 *   node-strain    P He_pq m_cq + M_c Ge_p,
 *   strain-strain  m_cp . He_pq m_dq. */
static void scatter(sink *s, int m, const edge *ed, const double *He, const unsigned char *nz,
                    const double *Ge)
{
    const int m3 = 3 * m;
    const double(*F)[2] = s->F;
    double mc[4][3][3]; /* edge, strain, component */
    if (s->with_cell)
        for (int q = 0; q < m; q++) {
            const double *w = ed[q].w;
            double v[3][3] = {{w[0], 0, 0}, {0, w[1], 0}, {w[1], w[0], 0}};
            memcpy(mc[q], v, sizeof v);
        }
    int nza = s->flat ? 2 : 3;
    for (int p = 0; p < m; p++)
        for (int q = 0; q < m; q++) {
            if (nz && !nz[p * m + q])
                continue;
            double H[3][3];
            for (int a = 0; a < 3; a++)
                for (int b = 0; b < 3; b++)
                    H[a][b] = He[(3 * p + a) * m3 + 3 * q + b];
            double PHP[3][3];
            if (s->zz) {
                PHP[2][2] = H[2][2];
            } else {
                double HP[3][3];
                for (int a = 0; a < 3; a++) {
                    HP[a][0] = H[a][0] * F[0][0] + H[a][1] * F[1][0];
                    HP[a][1] = H[a][0] * F[0][1] + H[a][1] * F[1][1];
                    HP[a][2] = H[a][2];
                }
                for (int b = 0; b < 3; b++) {
                    PHP[0][b] = F[0][0] * HP[0][b] + F[0][1] * HP[1][b];
                    PHP[1][b] = F[1][0] * HP[0][b] + F[1][1] * HP[1][b];
                    PHP[2][b] = HP[2][b];
                }
            }
            add_block(s, ed[p].to, ed[q].to, PHP, 1.0);
            add_block(s, ed[p].from, ed[q].from, PHP, 1.0);
            add_block(s, ed[p].to, ed[q].from, PHP, -1.0);
            add_block(s, ed[p].from, ed[q].to, PHP, -1.0);
            if (!s->with_cell)
                continue;
            double Hm[3][3]; /* He_pq m_dq */
            for (int d = 0; d < 3; d++)
                for (int a = 0; a < 3; a++)
                    Hm[d][a] = H[a][0] * mc[q][d][0] + H[a][1] * mc[q][d][1];
            for (int c = 0; c < 3; c++) {
                double t[3] = {F[0][0] * Hm[c][0] + F[0][1] * Hm[c][1],
                               F[1][0] * Hm[c][0] + F[1][1] * Hm[c][1], Hm[c][2]};
                double *Bcol = s->Bc + (size_t)c * s->n3;
                for (int a = 0; a < nza; a++) {
                    Bcol[3 * ed[p].to + a] += t[a];
                    Bcol[3 * ed[p].from + a] -= t[a];
                }
                for (int d = 0; d < 3; d++)
                    s->C[c][d] += mc[p][c][0] * Hm[d][0] + mc[p][c][1] * Hm[d][1];
            }
        }
    if (Ge && s->with_cell)
        for (int p = 0; p < m; p++) {
            const double *G = Ge + 3 * p;
            double u[3][2] = {{G[0], 0.0}, {0.0, G[1]}, {G[1], G[0]}};
            for (int c = 0; c < 3; c++) {
                double *Bcol = s->Bc + (size_t)c * s->n3;
                for (int a = 0; a < 2; a++) {
                    Bcol[3 * ed[p].to + a] += u[c][a];
                    Bcol[3 * ed[p].from + a] -= u[c][a];
                }
            }
        }
}

void hs_face_ws_free(face_ws *w)
{
    free(w->n);
    free(w->r);
    free(w->J);
    free(w->gn);
    free(w->nh);
    memset(w, 0, sizeof *w);
}

int hs_face_ws_alloc(face_ws *w, size_t nf)
{
    memset(w, 0, sizeof *w);
    if (nf > SIZE_MAX / (18 * sizeof(double)))
        return PK_ENOMEM;
    w->n = malloc(3 * nf * sizeof *w->n);
    w->r = malloc(nf * sizeof *w->r);
    w->J = malloc(18 * nf * sizeof *w->J);
    w->gn = malloc(3 * nf * sizeof *w->gn);
    w->nh = malloc(nf ? nf : 1);
    if (!w->n || !w->r || !w->J || !w->gn || !w->nh) {
        hs_face_ws_free(w);
        return PK_ENOMEM;
    }
    return PK_OK;
}

static inline void cross3(const double a[3], const double b[3], double c[3])
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

/* [a]_x, the matrix of v -> a x v. */
static inline void skew3(const double a[3], double S[3][3])
{
    S[0][0] = 0.0, S[0][1] = -a[2], S[0][2] = a[1];
    S[1][0] = a[2], S[1][1] = 0.0, S[1][2] = -a[0];
    S[2][0] = -a[1], S[2][1] = a[0], S[2][2] = 0.0;
}

static void face_edges(const pk_mesh *mesh, const double *x, const double F[2][2], size_t f,
                       edge ed[2])
{
    const pk_face *fc = &mesh->faces[f];
    make_edge(mesh, x, F, fc->a, fc->b, fc->shift_b, &ed[0]);
    make_edge(mesh, x, F, fc->a, fc->c, fc->shift_c, &ed[1]);
}

/* The Jacobians of a face's c = e1 x e2 by its two edges: D[0] = dc/de1 = -[e2]_x,
 * D[1] = dc/de2 = [e1]_x. */
static void normal_edge_jacobians(const edge ed[2], double D[2][3][3])
{
    skew3(ed[1].e, D[0]);
    skew3(ed[0].e, D[1]);
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++)
            D[0][a][b] = -D[0][a][b];
}

/* Add the energy of model m (with spring constant k and bending rigidity kt, which may differ from
 * the model's) at state x to the sink. */
void hs_assemble_terms(const pk_model *md, const double *x, double k, double kt, face_ws *fw,
                       sink *s)
{
    const pk_mesh *mesh = md->mesh;
    size_t nn = mesh->n_nodes, nb = mesh->n_bonds, nf = mesh->n_faces;
    double F[2][2] = {{1.0 + x[3 * nn], x[3 * nn + 2]}, {x[3 * nn + 2], 1.0 + x[3 * nn + 1]}};
    memcpy(s->F, F, sizeof F);

    /* -- stretching: He = k a/l^3 q q^T + k (1 - a/l) I, Ge = k (1 - a/l) q -- */
    if (k != 0.0)
        for (size_t b = 0; b < nb; b++) {
            const pk_bond *bd = &mesh->bonds[b];
            edge ed;
            make_edge(mesh, x, F, bd->i, bd->j, bd->shift, &ed);
            const double *e = ed.e;
            double l = sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]), a0 = md->rest[b];
            double t = k * (1.0 - a0 / l), qq = k * a0 / (l * l * l);
            double He[9], Ge[3];
            for (int a = 0; a < 3; a++) {
                for (int c = 0; c < 3; c++)
                    He[3 * a + c] = qq * e[a] * e[c] + (a == c ? t : 0.0);
                Ge[a] = t * e[a];
            }
            scatter(s, 1, &ed, He, NULL, Ge);
        }
    if (kt == 0.0)
        return;

    /* -- bending, pass 1: normals and their Jacobians dn/d(e1, e2) = P_n D_p / |c| with
     *    c = e1 x e2, D_1 = dc/de1 = -[e2]_x, D_2 = dc/de2 = [e1]_x, P_n = I - n n^T -- */
    for (size_t f = 0; f < nf; f++) {
        edge ed[2];
        face_edges(mesh, x, F, f, ed);
        double c[3];
        cross3(ed[0].e, ed[1].e, c);
        double r = sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
        double *n = fw->n + 3 * f, *J = fw->J + 18 * f;
        for (int a = 0; a < 3; a++)
            n[a] = c[a] / r;
        fw->r[f] = r;
        double D[2][3][3];
        normal_edge_jacobians(ed, D);
        for (int p = 0; p < 2; p++)
            for (int a = 0; a < 3; a++)
                for (int b = 0; b < 3; b++) {
                    double v = 0.0;
                    for (int c2 = 0; c2 < 3; c2++)
                        v += ((a == c2 ? 1.0 : 0.0) - n[a] * n[c2]) * D[p][c2][b];
                    J[6 * a + 3 * p + b] = v / r;
                }
    }
    /* -- pass 2: gn_f = sum of +-(n_a - n_b) over the face's hinges (dE/dn_f = kt gn_f) -- */
    memset(fw->gn, 0, 3 * nf * sizeof *fw->gn);
    memset(fw->nh, 0, nf);
    for (size_t h = 0; h < nb; h++) {
        size_t fa = mesh->hinge_faces[2 * h], fb = mesh->hinge_faces[2 * h + 1];
        for (int a = 0; a < 3; a++) {
            double d = fw->n[3 * fa + a] - fw->n[3 * fb + a];
            fw->gn[3 * fa + a] += d;
            fw->gn[3 * fb + a] -= d;
        }
        fw->nh[fa]++;
        fw->nh[fb]++;
    }
    /* -- pass 3: face elements. E_bend = kt/2 sum_h |n_a - n_b|^2 has the Hessian
     *    kt sum_h (J_a - J_b)^T (J_a - J_b) + sum_f d2(kt gn_f . n_f); the diagonal part of the
     *    first sum is nh_f kt J_f^T J_f, kept here; the cross part is in pass 4. With w = kt gn,
     *    g_c = P_n w / r and H_c = d2(w.n)/dc2 = (-w n^T - n w^T - (w.n) I + 3 (w.n) n n^T) / r^2,
     *    d2(w.n)/de_p de_q = D_p^T H_c D_q + X_pq, X_12 = -[g_c]_x = X_21^T (c is bilinear). -- */
    for (size_t f = 0; f < nf; f++) {
        edge ed[2];
        face_edges(mesh, x, F, f, ed);
        const double *n = fw->n + 3 * f, *J = fw->J + 18 * f;
        double r = fw->r[f];
        double w[3] = {kt * fw->gn[3 * f], kt * fw->gn[3 * f + 1], kt * fw->gn[3 * f + 2]};
        double wn = w[0] * n[0] + w[1] * n[1] + w[2] * n[2];
        double gc[3], Hc[3][3];
        for (int a = 0; a < 3; a++) {
            gc[a] = (w[a] - wn * n[a]) / r;
            for (int b = 0; b < 3; b++)
                Hc[a][b] =
                    (-w[a] * n[b] - n[a] * w[b] - (a == b ? wn : 0.0) + 3.0 * wn * n[a] * n[b]) /
                    (r * r);
        }
        double D[2][3][3];
        normal_edge_jacobians(ed, D);
        double X[3][3];
        skew3(gc, X);
        double He[36];
        double gn_w = (double)fw->nh[f] * kt;
        for (int p = 0; p < 2; p++)
            for (int q = 0; q < 2; q++) {
                double HD[3][3]; /* H_c D_q */
                for (int a = 0; a < 3; a++)
                    for (int b = 0; b < 3; b++)
                        HD[a][b] =
                            Hc[a][0] * D[q][0][b] + Hc[a][1] * D[q][1][b] + Hc[a][2] * D[q][2][b];
                for (int a = 0; a < 3; a++)
                    for (int b = 0; b < 3; b++) {
                        double v =
                            D[p][0][a] * HD[0][b] + D[p][1][a] * HD[1][b] + D[p][2][a] * HD[2][b];
                        if (p == 0 && q == 1)
                            v -= X[a][b];
                        else if (p == 1 && q == 0)
                            v -= X[b][a];
                        double jj = J[3 * p + a] * J[3 * q + b] +
                                    J[6 + 3 * p + a] * J[6 + 3 * q + b] +
                                    J[12 + 3 * p + a] * J[12 + 3 * q + b];
                        He[(3 * p + a) * 6 + 3 * q + b] = v + gn_w * jj;
                    }
            }
        double Ge[6]; /* dE/de1 = e2 x g_c, dE/de2 = g_c x e1 */
        cross3(ed[1].e, gc, Ge);
        cross3(gc, ed[0].e, Ge + 3);
        scatter(s, 2, ed, He, NULL, Ge);
    }
    /* -- pass 4: hinge cross terms -kt J_a^T J_b between the edges of its two faces -- */
    static const unsigned char cross_nz[16] = {0, 0, 1, 1, 0, 0, 1, 1, 1, 1, 0, 0, 1, 1, 0, 0};
    for (size_t h = 0; h < nb; h++) {
        size_t fa = mesh->hinge_faces[2 * h], fb = mesh->hinge_faces[2 * h + 1];
        edge ed[4];
        face_edges(mesh, x, F, fa, ed);
        face_edges(mesh, x, F, fb, ed + 2);
        const double *Ja = fw->J + 18 * fa, *Jb = fw->J + 18 * fb;
        double He[144];
        for (int i = 0; i < 6; i++)
            for (int j = 0; j < 6; j++) {
                double v = -kt * (Ja[i] * Jb[j] + Ja[6 + i] * Jb[6 + j] + Ja[12 + i] * Jb[12 + j]);
                He[i * 12 + 6 + j] = v;
                He[(6 + j) * 12 + i] = v;
            }
        scatter(s, 4, ed, He, cross_nz, NULL);
    }
}
