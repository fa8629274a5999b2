/* Observables of the free sheet's cap-like state (paper Fig. cappbc(a)): the canonical frame
 * (centre of mass, least-squares plane, orientation), heights, puckers, a paraboloid and a sphere
 * fit, and the shell profile. */
#include "mechanics/freesheet_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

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
            pk_fs_cross(u, r, uxr);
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
        profile[pk_fs_hexlen(s->site[2 * n], s->site[2 * n + 1])] += x[3 * n + 2];
    profile[0] -= zr;
    for (long d = 1; d <= R; d++) /* shell d holds 6d nodes */
        profile[d] = profile[d] / (6.0 * (double)d) - zr;
}
