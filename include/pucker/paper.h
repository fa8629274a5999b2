/* The paper's reference values: the numbers it prints (thresholds, extrapolations, slopes) that
 * pucker's results are compared with, in one table (src/analysis/paper_values.c). Tests, the CLI
 * and docs/reproduction.md take them from here instead of writing them again. */
#ifndef PUCKER_PAPER_H
#define PUCKER_PAPER_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    const char *name;   /* lookup key, "<part>.<lattice>[.<state>].<quantity>" */
    double value;       /* as the paper prints it */
    double half_unit;   /* half a unit of its last printed digit: how far a number that rounds to
                           it may lie (0 for exact statements) */
    const char *source; /* where: section, equation or figure of the paper */
    const char *what;   /* one line: the quantity and its conditions */
} pk_paper_value;

/* The whole table (static, n entries in *n), in the order of the paper. */
const pk_paper_value *pk_paper_values(size_t *n);
/* The entry called name, or NULL. */
const pk_paper_value *pk_paper_value_find(const char *name);

#ifdef __cplusplus
}
#endif
#endif
