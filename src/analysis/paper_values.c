/* The paper's printed reference values (include/pucker/paper.h), each with its place in the paper
 * and the rounding of its last digit. Analytic statements (2 sqrt3 eps, exponent 1/2) are here
 * too when the paper states them as a number to compare with. */
#include "pucker/paper.h"

#include <string.h>

static const pk_paper_value table[] = {
    /* -- single impurity, discrete model -- */
    {"single.tri.delta_area_per_eps", 3.46, 0.005, "Sec. II.A, Eq. (omega0), Fig. extarea",
     "area added per unit eps by a flat impurity, triangular host (2 sqrt3 a0^2 = 3.46)"},
    {"single.square.delta_area_per_eps", 4.0, 0.0, "Sec. V.A, Eq. (sqomega0), Fig. 2dsq",
     "area added per unit eps by a flat impurity, square host (exact)"},
    {"single.tri.gamma_c", 14.0, 0.5, "Sec. II.B, Fig. collapse",
     "gamma_c of a single impurity (hexagonal domain, 'gamma_c ~ 14')"},
    {"single.tri.gamma_height_max", 40.0, 5.0, "Sec. II.B, Fig. collapse",
     "gamma at which the rescaled impurity height is largest ('gamma ~ 40')"},
    {"single.height_exponent", 0.5, 0.0, "Sec. III.B, Fig. scaling",
     "height grows as (gamma - gamma_c)^(1/2) above threshold"},
    {"single.gamma_resolution", 0.1, 0.0, "Sec. III.C, Fig. vl",
     "step in gamma of the paper's threshold scans"},
    {"single.tri.gamma_inf", 13.3, 0.05, "Sec. III.C, Fig. vl",
     "gamma_c(R) extrapolated linearly in 1/R to R -> infinity, triangular, eps = 0.05"},
    {"single.square.gamma_inf", 10.4, 0.05, "Sec. V, Fig. vlsq",
     "gamma_c(R) extrapolated linearly in 1/R to R -> infinity, square, eps = 0.05"},
    /* -- continuum Fourier theory: extrapolations in 1/Gmax without the two smallest n -- */
    {"fourier.tri.ferro.gamma_inf", 16.3, 0.05, "Sec. III.B and IV.B, Figs. bz and compare",
     "Fourier-theory gamma_c(inf), triangular host, ferromagnetic"},
    {"fourier.tri.striped.gamma_inf", 16.2, 0.05, "Sec. IV.B, Fig. compare",
     "Fourier-theory gamma_c(inf), triangular host, striped"},
    {"fourier.tri.zigzag.gamma_inf", 16.0, 0.05, "Sec. IV.B, Fig. compare",
     "Fourier-theory gamma_c(inf), triangular host, zigzag"},
    {"fourier.square.ferro.gamma_inf", 16.4, 0.05, "Sec. V.B, Fig. comparesq",
     "Fourier-theory gamma_c(inf), square host, ferromagnetic"},
    {"fourier.square.striped.gamma_inf", 16.2, 0.05, "Sec. V.B, Fig. comparesq",
     "Fourier-theory gamma_c(inf), square host, striped"},
    {"fourier.square.checkerboard.gamma_inf", 16.1, 0.05, "Sec. V.B, Fig. comparesq",
     "Fourier-theory gamma_c(inf), square host, checkerboard"},
};

const pk_paper_value *pk_paper_values(size_t *n)
{
    if (n)
        *n = sizeof table / sizeof table[0];
    return table;
}

const pk_paper_value *pk_paper_value_find(const char *name)
{
    for (size_t i = 0; name && i < sizeof table / sizeof table[0]; i++)
        if (strcmp(table[i].name, name) == 0)
            return &table[i];
    return NULL;
}
