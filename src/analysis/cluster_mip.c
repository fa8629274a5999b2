/* Proved ground states of a fitted cluster expansion on a supercell by mixed-integer programming
 * (cluster.h), after Larsen, Jacobsen & Schiotz, PRL 121, 256101 (2018): with x = (1 + s) / 2 the
 * energy is a polynomial in binary x; each product of two or more x gets a continuous variable y
 * in [0, 1] bounded by the linear inequalities that make y equal the product at the optimum (y <=
 * x_i when its coefficient is negative, y >= sum x_i - (k - 1) when positive). The only module that
 * talks to GLPK. */
#include <glpk.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "cluster_internal.h"

pk_cluster_mip_opts pk_cluster_mip_opts_default(void)
{
    return (pk_cluster_mip_opts){.time_limit = 60};
}

/* A monomial prod_{i in S} x_i with its coefficient. */
typedef struct {
    size_t n;
    size_t site[PK_CLUSTER_MAX_BODY];
    double coef;
} mono;

static int mono_cmp(const void *pa, const void *pb)
{
    const mono *a = pa, *b = pb;
    if (a->n != b->n)
        return a->n < b->n ? -1 : 1;
    for (size_t k = 0; k < a->n; k++)
        if (a->site[k] != b->site[k])
            return a->site[k] < b->site[k] ? -1 : 1;
    return 0;
}

static void sort_sites(size_t *s, size_t n)
{
    for (size_t i = 1; i < n; i++)
        for (size_t k = i; k > 0 && s[k] < s[k - 1]; k--) {
            size_t t = s[k];
            s[k] = s[k - 1];
            s[k - 1] = t;
        }
}

int pk_cluster_mip_ground_state(const pk_cluster_set *cs, const pk_cluster_fit *fit, pk_hnf h,
                                const pk_cluster_mip_opts *opts, signed char *spins,
                                double *e_per_site, int *is_proved, pk_err *err)
{
    if (!(opts->time_limit >= 0))
        return pk_err_set(err, PK_EINVAL, "MIP time limit must be >= 0 s (got %g)",
                          opts->time_limit);
    cluster_term *t;
    size_t nt;
    int rc = cluster_cell_terms(cs, fit, h, &t, &nt, err);
    if (rc != PK_OK)
        return rc;
    size_t n = (size_t)(h.p * h.r);
    /* -- expand prod (2 x_i - 1) over subsets: 2^|S| (-1)^(k - |S|) prod_S x -- */
    mono *m = malloc((nt * (1u << PK_CLUSTER_MAX_BODY) + 1) * sizeof *m);
    if (!m) {
        free(t);
        return pk_err_set(err, PK_ENOMEM, "out of memory for the MIP of %zu terms", nt);
    }
    size_t nm = 0;
    double scale = 0;
    for (size_t i = 0; i < nt; i++)
        scale = fmax(scale, fabs(t[i].coef));
    /* objective scaled to O(1) coefficients so GLPK's absolute tolerances (1e-7) are relative */
    scale = scale > 0 ? 1.0 / scale : 1.0;
    for (size_t i = 0; i < nt; i++) {
        size_t k = t[i].n_body;
        for (unsigned sub = 1; sub < (1u << k); sub++) {
            mono *x = &m[nm];
            x->n = 0;
            for (size_t b = 0; b < k; b++)
                if (sub & (1u << b))
                    x->site[x->n++] = t[i].site[b];
            sort_sites(x->site, x->n);
            x->coef = scale * t[i].coef * ldexp(1.0, (int)x->n) * (((k - x->n) & 1) ? -1 : 1);
            nm++;
        }
    }
    free(t);
    qsort(m, nm, sizeof *m, mono_cmp);
    size_t nu = 0; /* merge equal monomials, drop cancelled ones */
    for (size_t i = 0; i < nm; i++) {
        if (nu > 0 && mono_cmp(&m[nu - 1], &m[i]) == 0)
            m[nu - 1].coef += m[i].coef;
        else
            m[nu++] = m[i];
    }
    /* -- the program: columns x_1..x_n (binary), then one y per product -- */
    int saved = glp_term_out(GLP_OFF);
    glp_prob *lp = glp_create_prob();
    glp_set_obj_dir(lp, GLP_MIN);
    glp_add_cols(lp, (int)n);
    for (size_t j = 0; j < n; j++)
        glp_set_col_kind(lp, (int)j + 1, GLP_BV);
    /* the energy is even under the global flip: fixing impurity 0 up loses no ground state */
    glp_set_col_bnds(lp, 1, GLP_FX, 1, 1);
    int ind[PK_CLUSTER_MAX_BODY + 2];
    double val[PK_CLUSTER_MAX_BODY + 2];
    for (size_t i = 0; i < nu; i++) {
        const mono *x = &m[i];
        /* 1e-12 of the largest coefficient (1 after scaling): cancelled to round-off */
        if (fabs(x->coef) < 1e-12)
            continue;
        if (x->n == 1) {
            glp_set_obj_coef(lp, (int)x->site[0] + 1,
                             glp_get_obj_coef(lp, (int)x->site[0] + 1) + x->coef);
            continue;
        }
        int y = glp_add_cols(lp, 1);
        glp_set_col_bnds(lp, y, GLP_DB, 0, 1);
        glp_set_obj_coef(lp, y, x->coef);
        if (x->coef < 0) { /* y <= x_i: the optimum pushes y up to min x_i = the product */
            for (size_t b = 0; b < x->n; b++) {
                int r = glp_add_rows(lp, 1);
                ind[1] = y, val[1] = 1;
                ind[2] = (int)x->site[b] + 1, val[2] = -1;
                glp_set_mat_row(lp, r, 2, ind, val);
                glp_set_row_bnds(lp, r, GLP_UP, 0, 0);
            }
        } else { /* y >= sum x_i - (k - 1): pushed down to the product */
            int r = glp_add_rows(lp, 1);
            ind[1] = y, val[1] = -1;
            for (size_t b = 0; b < x->n; b++)
                ind[2 + b] = (int)x->site[b] + 1, val[2 + b] = 1;
            glp_set_mat_row(lp, r, (int)x->n + 1, ind, val);
            glp_set_row_bnds(lp, r, GLP_UP, 0, (double)x->n - 1);
        }
    }
    free(m);
    glp_iocp parm;
    glp_init_iocp(&parm);
    parm.presolve = GLP_ON;
    parm.msg_lev = GLP_MSG_OFF;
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
