/* LAMMPS files of a pucker membrane, shared by the LAMMPS benchmarks (bench_lammps.c,
 * bench_lammps_neb.c): finding the executable, and the data file (atoms, one bond type per rest
 * length, one harmonic dihedral per hinge, the periodic cell as a triclinic box). */
#ifndef PUCKER_BENCH_LAMMPS_DATA_H
#define PUCKER_BENCH_LAMMPS_DATA_H

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "pucker/pucker.h"

static inline int find_in_path(const char *name, char *out, size_t cap)
{
    const char *path = getenv("PATH");
    if (!path)
        path = "/usr/bin:/bin";
    while (*path) {
        size_t n = strcspn(path, ":");
        snprintf(out, cap, "%.*s/%s", (int)n, path, name);
        if (n > 0 && access(out, X_OK) == 0)
            return 1;
        path += n + (path[n] == ':');
    }
    return 0;
}

/* Write the membrane in state x (pucker variables) as a LAMMPS data file, rotated so that the
 * first cell vector lies along x (the triclinic convention). Returns the number of bond types. */
static inline int write_data(const pk_model *m, const double *x, const char *path,
                             double rest_of[16])
{
    const pk_mesh *mesh = pk_model_mesh(m);
    size_t nn = pk_model_n_nodes(m), nb = pk_mesh_n_bonds(mesh);
    double e0 = x[3 * nn], e1 = x[3 * nn + 1], e2 = x[3 * nn + 2];
    double F[2][2] = {{1 + e0, e2}, {e2, 1 + e1}};
    double A1[2], A2[2];
    pk_mesh_cell_vectors(mesh, A1, A2);
    double a1[2] = {F[0][0] * A1[0] + F[0][1] * A1[1], F[1][0] * A1[0] + F[1][1] * A1[1]};
    double a2[2] = {F[0][0] * A2[0] + F[0][1] * A2[1], F[1][0] * A2[0] + F[1][1] * A2[1]};
    double L = hypot(a1[0], a1[1]), c = a1[0] / L, s = a1[1] / L;
    double lx = L, xy = c * a2[0] + s * a2[1], ly = -s * a2[0] + c * a2[1];
    /* bond types: one per distinct rest length */
    int n_types = 0;
    int *btype = malloc(nb * sizeof *btype);
    for (size_t b = 0; b < nb; b++) {
        double a = pk_model_rest_length(m, b);
        int t = 0;
        while (t < n_types && rest_of[t] != a)
            t++;
        if (t == n_types) {
            if (n_types == 16) {
                fprintf(stderr, "bench_lammps: more than 16 rest lengths\n");
                exit(1);
            }
            rest_of[n_types++] = a;
        }
        btype[b] = t + 1;
    }
    double zmax = 0.0;
    for (size_t i = 0; i < nn; i++)
        zmax = fmax(zmax, fabs(x[3 * i + 2]));
    double lz = 2.0 * (zmax + 50.0);
    FILE *f = fopen(path, "w");
    if (!f) {
        fprintf(stderr, "bench_lammps: cannot write %s: %s\n", path, strerror(errno));
        exit(1);
    }
    size_t nh = pk_mesh_n_hinges(mesh);
    fprintf(f, "pucker membrane: %zu nodes, tension-free cell of the pucker relaxation\n\n", nn);
    fprintf(f,
            "%zu atoms\n%zu bonds\n%zu dihedrals\n1 atom types\n%d bond types\n"
            "1 dihedral types\n\n",
            nn, nb, nh, n_types);
    fprintf(f, "0 %.17g xlo xhi\n0 %.17g ylo yhi\n%.17g %.17g zlo zhi\n%.17g 0 0 xy xz yz\n\n", lx,
            ly, -lz / 2, lz / 2, xy);
    fprintf(f, "Masses\n\n1 1.0\n\nAtoms # molecular\n\n");
    for (size_t i = 0; i < nn; i++) {
        double r[3];
        pk_model_node_cartesian(m, x, i, r);
        double px = c * r[0] + s * r[1], py = -s * r[0] + c * r[1];
        /* wrap into the box through fractional coordinates */
        double fy = py / ly, fx = (px - fy * xy) / lx;
        fy -= floor(fy);
        fx -= floor(fx);
        fprintf(f, "%zu 1 1 %.17g %.17g %.17g\n", i + 1, fx * lx + fy * xy, fy * ly, r[2]);
    }
    fprintf(f, "\nBonds\n\n");
    for (size_t b = 0; b < nb; b++) {
        pk_bond bd = pk_mesh_bond(mesh, b);
        fprintf(f, "%zu %d %zu %zu\n", b + 1, btype[b], bd.i + 1, bd.j + 1);
    }
    /* Dihedral i-j-k-l with j->k the shared edge as directed in the counter-clockwise face
     * (j, k, i), i.e. i on its left and l on its right: LAMMPS' cos(phi) is then -n_a.n_b and
     * K (1 + cos phi) = kt (1 - n_a.n_b). */
    fprintf(f, "\nDihedrals\n\n");
    for (size_t h = 0; h < nh; h++) {
        size_t fa, fb;
        pk_mesh_hinge(mesh, h, &fa, &fb);
        pk_bond bd = pk_mesh_bond(mesh, h);
        pk_face A = pk_mesh_face(mesh, fa), B = pk_mesh_face(mesh, fb);
        size_t ca[3] = {A.a, A.b, A.c}, cb[3] = {B.a, B.b, B.c};
        int e = 0;
        while (e < 3 && !((ca[e] == bd.i && ca[(e + 1) % 3] == bd.j) ||
                          (ca[e] == bd.j && ca[(e + 1) % 3] == bd.i)))
            e++;
        int o = 0;
        while (o < 3 && (cb[o] == bd.i || cb[o] == bd.j))
            o++;
        if (e == 3 || o == 3) {
            fprintf(stderr, "bench_lammps: hinge %zu: faces do not share its bond\n", h);
            exit(1);
        }
        fprintf(f, "%zu 1 %zu %zu %zu %zu\n", h + 1, ca[(e + 2) % 3] + 1, ca[e] + 1,
                ca[(e + 1) % 3] + 1, cb[o] + 1);
    }
    fclose(f);
    free(btype);
    return n_types;
}

/* Node coordinates of state x in the frame of write_data (the first cell vector along x, positions
 * wrapped into the box) as LAMMPS' neb reads a replica ("final" or "each" files): the number of
 * atoms, then "id x y z" per atom. x's strains must be those of the data file's state. */
static inline void write_coords(const pk_model *m, const double *x, const char *path)
{
    const pk_mesh *mesh = pk_model_mesh(m);
    size_t nn = pk_model_n_nodes(m);
    double e0 = x[3 * nn], e1 = x[3 * nn + 1], e2 = x[3 * nn + 2];
    double F[2][2] = {{1 + e0, e2}, {e2, 1 + e1}};
    double A1[2], A2[2];
    pk_mesh_cell_vectors(mesh, A1, A2);
    double a1[2] = {F[0][0] * A1[0] + F[0][1] * A1[1], F[1][0] * A1[0] + F[1][1] * A1[1]};
    double a2[2] = {F[0][0] * A2[0] + F[0][1] * A2[1], F[1][0] * A2[0] + F[1][1] * A2[1]};
    double L = hypot(a1[0], a1[1]), c = a1[0] / L, s = a1[1] / L;
    double lx = L, xy = c * a2[0] + s * a2[1], ly = -s * a2[0] + c * a2[1];
    FILE *f = fopen(path, "w");
    if (!f) {
        fprintf(stderr, "lammps_data: cannot write %s: %s\n", path, strerror(errno));
        exit(1);
    }
    fprintf(f, "%zu\n", nn);
    for (size_t i = 0; i < nn; i++) {
        double r[3];
        pk_model_node_cartesian(m, x, i, r);
        double px = c * r[0] + s * r[1], py = -s * r[0] + c * r[1];
        double fy = py / ly, fx = (px - fy * xy) / lx;
        fy -= floor(fy);
        fx -= floor(fx);
        fprintf(f, "%zu %.17g %.17g %.17g\n", i + 1, fx * lx + fy * xy, fy * ly, r[2]);
    }
    fclose(f);
}

#endif
