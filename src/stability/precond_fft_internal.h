/* Discrete Fourier transforms on the node group of a periodic lattice cell (precond_fft.c), for
 * the preconditioner's translation-invariant blocks (precond.c): the nodes of a cell are the group
 * Z^2 / (cell lattice), laid out as a grid of n_slow rows of n_fast entries, node index
 * u * n_fast + v for T_s^u T_f^v (T_f, T_s two host lattice translations), with T_f^n_fast = 1
 * and T_s^n_slow = T_f^twist (the grid is cyclic along v, twisted along u). The characters
 * chi_{k,l}(v, u) = exp(2 pi i (k v / n_fast + (k twist / n_fast + l) u / n_slow)) diagonalise
 * every matrix that commutes with the translations. Library-private. */
#ifndef PUCKER_PRECOND_FFT_INTERNAL_H
#define PUCKER_PRECOND_FFT_INTERNAL_H

#include <stddef.h>

typedef struct {
    double re, im;
} pc_cplx;

typedef struct pc_fft pc_fft; /* opaque: twiddle tables and workspace */

/* The largest prime factor a transform length may have (the generic butterfly's size). */
#define PC_FFT_MAX_PRIME 64

/* A plan for the n_fast x n_slow twisted grid (twist reduced mod n_fast). NULL when out of memory
 * or when a length has a prime factor above PC_FFT_MAX_PRIME (*too_big set then). */
pc_fft *pc_fft_create(size_t n_fast, size_t n_slow, long twist, int *too_big);
void pc_fft_destroy(pc_fft *f);

/* In place on n_fast * n_slow values: forward X(k, l) = sum_{v,u} x(v, u) conj(chi_{k,l}(v, u)),
 * stored at l * n_fast + k; inverse the conjugate sum divided by n_fast * n_slow (inverse of
 * forward). One fixed order of operations on the calling thread. */
void pc_fft_forward(pc_fft *f, pc_cplx *x);
void pc_fft_inverse(pc_fft *f, pc_cplx *x);

#endif
