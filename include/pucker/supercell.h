/* The impurity superlattice as an Ising lattice (paper Sec. IV, Appendix C): its symmetry group
 * (the point-group operations that map the host lattice with its impurity array onto itself,
 * plus superlattice translations and the global flip z -> -z), its supercells in Hermite normal
 * form, canonical keys of periodic spin patterns, shell correlations, and the enumeration of every
 * inequivalent periodic pattern with up to M impurities per cell (derivative-structure
 * enumeration after Hart & Forcade, Phys. Rev. B 77, 224115 (2008)). See docs/spins.md.
 * Geometry only: no pk_model here (spins.h has the wrappers that take one). */
#ifndef PUCKER_SUPERCELL_H
#define PUCKER_SUPERCELL_H

#include <stddef.h>
#include <stdint.h>

#include "pucker/error.h"
#include "pucker/lattice.h"

#ifdef __cplusplus
extern "C" {
#endif

/* -- the superlattice and its symmetry -- */

#define PK_SL_MAX_OPS 12 /* order of D6, the largest point group of a 2D lattice */

/* Superlattice coordinates: the impurity at u*b1 + v*b2 has coordinates (u, v). A point-group
 * operation is an integer matrix acting on them as column vectors:
 * (u, v) -> (o[0]*u + o[1]*v, o[2]*u + o[3]*v). */
typedef struct {
    long o[4];
    int angle;     /* rotations: angle in degrees (0, 60, ...); reflections: the direction of the
                      mirror line relative to b1, degrees in [0, 180) */
    int is_mirror; /* 1 for reflections */
} pk_sl_op;

typedef struct {
    pk_lattice_kind kind;
    long n, m; /* the array: b1 = n*a1 + m*a2 (model.h) */
    long b[4]; /* b1 = (b[0], b[1]), b2 = (b[2], b[3]) in host components */
    /* The symmetry of host + array about an impurity: the operations of the superlattice that are
     * also symmetries of the host lattice (tri (n,n) and (n,0): D6; other tri arrays C6; square
     * (0,n), (n,0), (n,n): D4; other square arrays C4). ops[0] is the identity. */
    size_t n_ops;
    pk_sl_op ops[PK_SL_MAX_OPS];
    char group[4]; /* "D6", "C6", "D4", "C4" (or another name if the derivation says so) */
    /* All point-group operations of the superlattice as a lattice (D6 or D4), host symmetries
     * first (the first n_ops entries equal ops[]). Named states may be laid in any of these. */
    size_t n_lattice_ops;
    pk_sl_op lattice_ops[PK_SL_MAX_OPS];
} pk_superlattice;

/* The superlattice of an (n, m) array on the host `kind`: basis, and the point group derived by
 * testing each operation of the lattice's point group against the host lattice (and, on the
 * square host, its even/odd sublattices). PK_OK, or PK_EINVAL for (0, 0) or, on the square host,
 * n + m odd. */
int pk_superlattice_init(pk_lattice_kind kind, long n, long m, pk_superlattice *sl, pk_err *err);

/* A supercell of the superlattice in Hermite normal form: basis rows (p, q) and (0, r) in
 * superlattice coordinates, p, r > 0, 0 <= q < r; it holds N = p*r impurities. Impurity
 * i = u*r + v (0 <= u < p, 0 <= v < r) sits at u*b1 + v*b2: the impurity order of
 * pk_model_create for a cell with this lattice (whatever basis the pk_cell uses). */
typedef struct {
    long p, q, r;
} pk_hnf;

/* HNF of a host cell (pk_cell, host components) in superlattice coordinates. PK_OK, or PK_EINVAL
 * if a cell vector is not a superlattice vector or the cell is degenerate. */
int pk_superlattice_hnf_of_cell(const pk_superlattice *sl, const pk_cell *cell, pk_hnf *h,
                                pk_err *err);
/* A host cell with the lattice of h: a Lagrange-reduced (shortest) basis, positive determinant,
 * the first vector with non-negative host components where the lattice allows it. */
pk_cell pk_superlattice_cell_of_hnf(const pk_superlattice *sl, pk_hnf h);
/* Host site (i, j) of impurity q of supercell h. */
void pk_superlattice_site(const pk_superlattice *sl, pk_hnf h, size_t q, long site[2]);

/* Index in h of the point (u, v) reduced into the cell. */
size_t pk_hnf_index(pk_hnf h, long u, long v);
/* Lattice of the basis rows (r1) and (r2) (superlattice coordinates) in HNF. PK_OK, or PK_EINVAL
 * if they are linearly dependent. */
int pk_hnf_of_basis(const long r1[2], const long r2[2], pk_hnf *h, pk_err *err);
/* Image g(h) of the lattice under operation g, in HNF. */
pk_hnf pk_hnf_transform(pk_hnf h, const pk_sl_op *g);
/* Number of HNFs of index N (sigma(N), the sum of divisors). */
size_t pk_hnf_count(size_t n_sites);

/* -- patterns -- */

/* A spin pattern here is one sign per impurity of a supercell h (+1 up, -1 down, 0 flat), in the
 * order of pk_hnf. Two patterns are equivalent when a superlattice translation, an operation of
 * sl->ops and possibly the global flip map one onto the other.
 *
 * Canonical form: reduce the pattern to its minimal period lattice P; among the images g(P) take
 * the HNF that is smallest by (p, q); among all images of the pattern on that HNF (over every
 * translation, every g with g(P) equal to it, and the flip), the one whose '+'/'-'/'0' string is
 * smallest by strcmp ('+' < '-' < '0'). The key is "N:p,q,r:<string>", e.g. "2:1,0,2:+-". */

/* Bytes that always suffice for the key of a pattern on a supercell of n_sites impurities
 * (including the NUL); the key of its minimal period may be much shorter. */
size_t pk_pattern_key_cap(size_t n_sites);

/* Canonical form of spins (h.p*h.r entries) on supercell h. Outputs (each may be NULL): *period,
 * the HNF of the canonical minimal cell; canon (h.p*h.r entries available, period->p*period->r
 * written), its spins; key (cap bytes; too small a buffer is PK_EINVAL with nothing written to
 * key). PK_OK, PK_EINVAL (cap too small, bad spin value or cell) or PK_ENOMEM. */
int pk_pattern_canonical(const pk_superlattice *sl, pk_hnf h, const signed char *spins,
                         pk_hnf *period, signed char *canon, char *key, size_t cap, pk_err *err);

/* Parse a key "N:p,q,r:<signs>" into its supercell and spins (N entries, cap_spins available).
 * Checks the form (N = p*r, 0 <= q < r, N signs) but not that it is canonical. PK_OK/PK_EINVAL. */
int pk_pattern_parse_key(const char *key, pk_hnf *h, signed char *spins, size_t cap_spins,
                         pk_err *err);

/* Lay a periodic pattern (spins pspins on its period supercell `period`) on supercell `cell`:
 * try the operations ops[0..n_ops) in order and use the first g with cell inside g(period); then
 * impurity x of cell gets pspins at g^-1(x). Returns the index of g, or -1 (out untouched) when
 * no operation fits. out has cell.p*cell.r entries. */
long pk_pattern_lay(pk_hnf period, const signed char *pspins, pk_hnf cell, const pk_sl_op *ops,
                    size_t n_ops, signed char *out);

/* -- shell correlations -- */

#define PK_MAX_SHELLS 8

/* Neighbour shell s (1-based, s <= PK_MAX_SHELLS) of the superlattice: its distance in units of
 * the impurity spacing |b1| (tri 1, sqrt3, 2, sqrt7, 3, ...; square 1, sqrt2, 2, sqrt5, ...) and
 * the number of vectors in it. Returns 0 for s out of range. */
int pk_shell_info(pk_lattice_kind kind, int s, double *distance, size_t *n_vectors);

/* c[s-1] = mean of s_i s_j over the pairs (i, i + d) of shell s, d over all vectors of the shell,
 * i over the impurities of h, neighbours taken in the periodic cell (with images), for
 * s = 1..n_shells. PK_OK, or PK_EINVAL for n_shells outside 1..PK_MAX_SHELLS. */
int pk_pattern_shell_corr(pk_lattice_kind kind, pk_hnf h, const signed char *spins, int n_shells,
                          double *c, pk_err *err);

/* -- enumeration -- */

#define PK_ENUM_MAX_SITES 20
#define PK_ENUM_KEY_CAP 40 /* "20:20,19,20:" + 20 signs + NUL fits */

/* One inequivalent pattern: primitive (its minimal period is its supercell) and in canonical
 * form (key as pk_pattern_canonical gives it). */
typedef struct {
    size_t n_sites;                       /* impurities per cell, N */
    pk_hnf hnf;                           /* its supercell */
    pk_cell cell;                         /* the supercell in host components (reduced basis) */
    signed char spins[PK_ENUM_MAX_SITES]; /* n_sites signs in pk_model impurity order */
    char key[PK_ENUM_KEY_CAP];
    size_t n_up;           /* number of +1 signs */
    uint64_t multiplicity; /* (supercell, colouring) pairs of index N equivalent to it */
} pk_pattern;

/* Counts for one cell size N. */
typedef struct {
    size_t n_sites;
    size_t n_hnf;          /* supercells of index N: sigma(N) */
    size_t n_hnf_unique;   /* supercells inequivalent under sl->ops */
    uint64_t n_colourings; /* all (supercell, colouring) pairs before reduction: sigma(N)*2^N */
    uint64_t n_primitive;  /* pairs whose minimal period is the supercell itself */
    size_t n_unique;       /* inequivalent primitive patterns (after reduction) */
} pk_enum_count;

typedef struct pk_enum pk_enum; /* opaque; immutable after creation */

/* Enumerate every inequivalent periodic +-1 pattern with 1..max_sites impurities per cell
 * (max_sites <= PK_ENUM_MAX_SITES). Only primitive patterns are kept, each once, at its minimal
 * supercell; superperiodic colourings of larger cells are counted in n_colourings only. Patterns
 * come ordered by N, then by supercell (p, q), then by key. NULL with err set on PK_EINVAL or
 * PK_ENOMEM. */
pk_enum *pk_enum_create(const pk_superlattice *sl, size_t max_sites, pk_err *err);
void pk_enum_destroy(pk_enum *e);
size_t pk_enum_n_patterns(const pk_enum *e);
/* Pattern i (borrowed, valid until pk_enum_destroy). */
const pk_pattern *pk_enum_pattern(const pk_enum *e, size_t i);
size_t pk_enum_max_sites(const pk_enum *e);
/* Counts for N = 1..max_sites. */
pk_enum_count pk_enum_counts(const pk_enum *e, size_t n_sites);

#ifdef __cplusplus
}
#endif
#endif
