/* Proved ground states of a fitted cluster expansion on a supercell by mixed-integer programming
 * (cluster.h), after Larsen, Jacobsen & Schiotz, PRL 121, 256101 (2018), in the cut form of the
 * Ising model (Barahona et al., Oper. Res. 36, 493 (1988)): binary x_i = (1 + s_i) / 2; for each
 * pair a variable z_ij = |x_i - x_j| (so s_i s_j = 1 - 2 z_ij) fixed by four linear inequalities;
 * a 4-body product s_a s_b s_c s_d = (1 - 2 z_ab)(1 - 2 z_cd) with w = z_ab z_cd linearised on the
 * side its coefficient needs; and the triangle inequalities of the cut polytope on every triangle
 * of pairs, which make the LP relaxation of frustrated (antiferromagnetic triangular) models tight
 * enough for branch and cut. The only module that talks to GLPK. */
#include <glpk.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "cluster_internal.h"

pk_cluster_mip_opts pk_cluster_mip_opts_default(void)
{
    return (pk_cluster_mip_opts){.time_limit = 60};
}

typedef struct {
    size_t i, j; /* i < j */
    double coef; /* coefficient of s_i s_j */
    int col;     /* GLPK column of z_ij */
} pair;

static int pair_cmp(const void *pa, const void *pb)
{
    const pair *a = pa, *b = pb;
    if (a->i != b->i)
        return a->i < b->i ? -1 : 1;
    if (a->j != b->j)
        return a->j < b->j ? -1 : 1;
    return 0;
}

static pair mk(size_t a, size_t b)
{
    return (pair){a < b ? a : b, a < b ? b : a, 0, 0};
}

static pair *find(pair *p, size_t n, size_t a, size_t b)
{
    pair key = mk(a, b);
    return bsearch(&key, p, n, sizeof *p, pair_cmp);
}

static void row(glp_prob *lp, int n, const int *ind, const double *val, int type, double bound)
{
    int r = glp_add_rows(lp, 1);
    glp_set_mat_row(lp, r, n, ind, val);
    glp_set_row_bnds(lp, r, type, type == GLP_LO ? bound : 0, type == GLP_UP ? bound : 0);
}

int pk_cluster_mip_ground_state(const pk_cluster_set *cs, const pk_cluster_fit *fit, pk_hnf h,
                                const pk_cluster_mip_opts *opts, signed char *spins,
                                double *e_per_site, int *is_proved, pk_err *err)
{
    if (!(opts->time_limit >= 0))
        return pk_err_set(err, PK_EINVAL, "MIP time limit must be >= 0 s (got %g)",
                          opts->time_limit);
    cluster_term *t;
    size_t nt, n;
    int rc = cluster_cell_terms(cs, fit, h, &t, &nt, &n, NULL, err);
    if (rc != PK_OK)
        return rc;
    /* -- the pairs: of pair terms and of the two halves of each quad -- */
    pair *p = malloc((2 * nt + 1) * sizeof *p);
    if (!p) {
        free(t);
        return pk_err_set(err, PK_ENOMEM, "out of memory for the MIP of %zu terms", nt);
    }
    size_t np = 0;
    double scale = 0;
    for (size_t k = 0; k < nt; k++) {
        scale = fmax(scale, fabs(t[k].coef));
        p[np++] = mk(t[k].site[0], t[k].site[1]);
        if (t[k].n_body == 4)
            p[np++] = mk(t[k].site[2], t[k].site[3]);
    }
    /* objective scaled to O(1) coefficients so GLPK's absolute tolerances (1e-7) are relative */
    scale = scale > 0 ? 1.0 / scale : 1.0;
    qsort(p, np, sizeof *p, pair_cmp);
    size_t nu = 0;
    for (size_t k = 0; k < np; k++)
        if (nu == 0 || pair_cmp(&p[nu - 1], &p[k]) != 0)
            p[nu++] = p[k];
    np = nu;
    /* -- columns: x_1..x_n binary, then z per pair -- */
    int saved = glp_term_out(GLP_OFF);
    glp_prob *lp = glp_create_prob();
    glp_set_obj_dir(lp, GLP_MIN);
    glp_add_cols(lp, (int)n);
    for (size_t j = 0; j < n; j++)
        glp_set_col_kind(lp, (int)j + 1, GLP_BV);
    /* the energy is even under the global flip: fixing impurity 0 up loses no ground state */
    glp_set_col_bnds(lp, 1, GLP_FX, 1, 1);
    int ind[8];
    double val[8];
    for (size_t k = 0; k < np; k++) {
        p[k].col = glp_add_cols(lp, 1);
        glp_set_col_bnds(lp, p[k].col, GLP_DB, 0, 1);
        int xi = (int)p[k].i + 1, xj = (int)p[k].j + 1, z = p[k].col;
        /* z >= x_i - x_j, z >= x_j - x_i, z <= x_i + x_j, z <= 2 - x_i - x_j */
        ind[1] = z, ind[2] = xi, ind[3] = xj;
        val[1] = 1, val[2] = -1, val[3] = 1;
        row(lp, 3, ind, val, GLP_LO, 0);
        val[2] = 1, val[3] = -1;
        row(lp, 3, ind, val, GLP_LO, 0);
        val[2] = -1, val[3] = -1;
        row(lp, 3, ind, val, GLP_UP, 0);
        val[2] = 1, val[3] = 1;
        row(lp, 3, ind, val, GLP_UP, 2);
    }
    /* -- objective: coef (1 - 2 z) per pair term; coef (1 - 2 z1 - 2 z2 + 4 w) per quad -- */
    for (size_t k = 0; k < nt; k++) {
        double c = scale * t[k].coef;
        pair *a = find(p, np, t[k].site[0], t[k].site[1]);
        glp_set_obj_coef(lp, a->col, glp_get_obj_coef(lp, a->col) - 2 * c);
        if (t[k].n_body == 2)
            continue;
        pair *b = find(p, np, t[k].site[2], t[k].site[3]);
        glp_set_obj_coef(lp, b->col, glp_get_obj_coef(lp, b->col) - 2 * c);
        int w = glp_add_cols(lp, 1);
        glp_set_col_bnds(lp, w, GLP_DB, 0, 1);
        glp_set_obj_coef(lp, w, 4 * c);
        if (c > 0) { /* w >= z_a + z_b - 1: pushed down to the product */
            ind[1] = w, ind[2] = a->col, ind[3] = b->col;
            val[1] = 1, val[2] = -1, val[3] = -1;
            row(lp, 3, ind, val, GLP_LO, -1);
        } else { /* w <= z_a, w <= z_b: pushed up to the product */
            ind[1] = w, ind[2] = a->col;
            val[1] = 1, val[2] = -1;
            row(lp, 2, ind, val, GLP_UP, 0);
            ind[2] = b->col;
            row(lp, 2, ind, val, GLP_UP, 0);
        }
    }
    free(t);
    /* -- triangle inequalities on every triangle of pairs (i < j < k): z_ij + z_jk + z_ik <= 2
     * and each z <= the sum of the other two (valid for every cut) -- */
    for (size_t a = 0; a < np; a++)
        for (size_t b = a + 1; b < np && p[b].i == p[a].i; b++) {
            pair *c = find(p, np, p[a].j, p[b].j);
            if (!c)
                continue;
            int z[3] = {p[a].col, p[b].col, c->col};
            ind[1] = z[0], ind[2] = z[1], ind[3] = z[2];
            val[1] = val[2] = val[3] = 1;
            row(lp, 3, ind, val, GLP_UP, 2);
            for (int q = 0; q < 3; q++) {
                for (int r = 0; r < 3; r++)
                    val[1 + r] = r == q ? 1 : -1;
                row(lp, 3, ind, val, GLP_UP, 0);
            }
        }
    free(p);
    glp_iocp parm;
    glp_init_iocp(&parm);
    parm.presolve = GLP_ON;
    parm.msg_lev = GLP_MSG_OFF;
    parm.gmi_cuts = GLP_ON; /* cuts: measured 2-10x faster proofs on frustrated 8 x 8 cells */
    parm.mir_cuts = GLP_ON;
    parm.clq_cuts = GLP_ON;
    if (opts->time_limit > 0)
        parm.tm_lim = opts->time_limit * 1000 < 2e9 ? (int)(opts->time_limit * 1000) : 2000000000;
    int ret = glp_intopt(lp, &parm);
    int status = glp_mip_status(lp);
    if ((ret != 0 && ret != GLP_ETMLIM) || (status != GLP_OPT && status != GLP_FEAS)) {
        glp_delete_prob(lp);
        glp_term_out(saved);
        return pk_err_set(err, PK_ELIB, "GLPK branch and cut failed (glp_intopt %d, status %d)",
                          ret, status);
    }
    for (size_t j = 0; j < n; j++)
        spins[j] = glp_mip_col_val(lp, (int)j + 1) > 0.5 ? 1 : -1;
    if (is_proved)
        *is_proved = status == GLP_OPT && ret == 0;
    glp_delete_prob(lp);
    glp_term_out(saved);
    /* the energy from the spins, not from GLPK's objective (no scaling round-off) */
    return pk_cluster_energy(cs, fit, h, spins, e_per_site, err);
}
