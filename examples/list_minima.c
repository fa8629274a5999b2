/* Example: the minima of a catalog written by `pucker enumerate` or `pucker candidates`
 * (docs/catalog.md), with the energy per impurity, how often each was reached, its pattern, and
 * the largest height of its stored coordinates.
 *   cc list_minima.c $(pkg-config --cflags --libs pucker) -o list_minima
 *   ./list_minima CATALOG.h5 */
#include <math.h>
#include <pucker/pucker.h>
#include <stdio.h>
#include <stdlib.h>

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: list_minima CATALOG.h5\n");
        return 2;
    }
    pk_err err;
    pk_catalog *c = pk_catalog_open_read(argv[1], &err);
    if (!c) {
        fprintf(stderr, "list_minima: %s\n", err.msg);
        return 1;
    }
    const pk_catalog_params *p = pk_catalog_get_params(c);
    printf("%s: %s lattice, gamma %g, %zu records, %zu minima\n", argv[1],
           pk_lattice_name(p->lattice), p->gamma, pk_catalog_n_records(c), pk_catalog_n_minima(c));
    printf("minimum,energy_per_impurity,n_reached,is_minimum,max_z,pattern\n");
    int status = 0;
    for (size_t j = 0; j < pk_catalog_n_minima(c) && status == 0; j++) {
        pk_catalog_minimum mn;
        pk_catalog_entry rec;
        if (pk_catalog_get_minimum(c, j, &mn, &err) != PK_OK ||
            pk_catalog_get_record(c, mn.record, &rec, &err) != PK_OK) {
            status = 1;
            break;
        }
        /* the stored coordinates, model.h layout: z of node i at x[3*i + 2] */
        double *x = malloc(rec.n_dof * sizeof *x);
        if (!x || pk_catalog_read_coords(c, mn.record, x, rec.n_dof, &err) != PK_OK) {
            free(x);
            status = 1;
            break;
        }
        double max_z = 0.0;
        for (size_t i = 0; i < rec.n_nodes; i++)
            max_z = fmax(max_z, fabs(x[3 * i + 2]));
        printf("%zu,%.10f,%zu,%d,%.6f,%s\n", j, mn.energy_per_impurity, mn.n_reached, mn.is_minimum,
               max_z, rec.final_pattern);
        free(x);
    }
    if (status != 0)
        fprintf(stderr, "list_minima: %s\n", err.msg);
    pk_catalog_destroy(c);
    return status;
}
