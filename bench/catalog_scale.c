/* Catalogs that scale (docs/scale-out.md): a synthetic catalog of N records (default 10^5; one in
 * ten a new minimum with its coordinates, the others join one) written through the library's
 * append API, then opened, listed (every minimum and record read) and one minimum's coordinates
 * read back, with the times, the file size, bytes per minimum and the peak memory.
 *   catalog_scale [N] [DIR] [keep]   (DIR default /tmp; the file is removed unless "keep") */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include "bench_util.h"

static long peak_rss_kib(void)
{
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    return ru.ru_maxrss;
}

int main(int argc, char **argv)
{
    size_t n_rec = argc > 1 ? (size_t)strtoull(argv[1], NULL, 10) : 100000;
    const char *dir = argc > 2 ? argv[2] : "/tmp";
    char path[512];
    snprintf(path, sizeof path, "%s/pucker-scale-%ld.h5", dir, (long)getpid());
    pk_err err;
    /* the (4,4) array on its primitive cell (4,4; -4,8) of the triangular host: 48 nodes, one
     * impurity */
    pk_cell cell = {4, 4, -4, 8};
    pk_impurities imp = {PK_IMP_ARRAY, 4, 4, 0, NULL};
    pk_params prm = {0.1, 1.0, 0.05};
    pk_model *m = pk_model_create(PK_LATTICE_TRI, &cell, &imp, &prm, &err);
    if (!m) {
        fprintf(stderr, "%s\n", err.msg);
        return 1;
    }
    size_t nd = pk_model_n_dof(m), ni = pk_model_n_impurities(m);
    pk_catalog_params p = pk_catalog_params_default();
    p.lattice = PK_LATTICE_TRI;
    p.imp_kind = PK_IMP_ARRAY;
    p.array_n = p.array_m = 4;
    p.eps = prm.eps;
    p.k = prm.k;
    p.kappa_tilde = prm.kappa_tilde;
    p.gamma = pk_gamma_of(PK_LATTICE_TRI, prm.eps, prm.k, prm.kappa_tilde, PK_OMEGA0_LINEAR);
    pk_catalog_opts co = pk_catalog_opts_default();
    co.sync = 0; /* the append cost without the disk's fsync (docs/catalog.md has both) */
    double *x = malloc(nd * sizeof *x), h[64], es[64], eb[64];
    char pat[64], key[64], start[64];
    if (!x || ni >= 64)
        return 1;
    pk_model_reference_state(m, x);
    uint64_t seed = 1;
    double t0 = now();
    pk_catalog *c = pk_catalog_open(path, &p, PK_CATALOG_CREATE, &co, &err);
    if (!c) {
        fprintf(stderr, "%s\n", err.msg);
        return 1;
    }
    for (size_t i = 0; i < n_rec; i++) {
        size_t j = i / 10; /* records 10j .. 10j+9 end in minimum j */
        for (size_t k = 0; k < ni; k++) {
            pat[k] = ((j >> k) & 1) ? '+' : '-';
            h[k] = 0.1 * (double)(k + 1);
            es[k] = 0.01 * (double)j;
            eb[k] = 0.02;
        }
        pat[ni] = '\0';
        for (size_t q = 0; q < nd && i % 10 == 0; q++) /* relaxed-looking coordinates */
            x[q] += 1e-3 * (((seed = seed * 6364136223846793005ULL + 1) >> 11) * 0x1.0p-53 - 0.5);
        snprintf(key, sizeof key, "min%zu", j);
        snprintf(start, sizeof start, "start%zu", i / 2);
        pk_catalog_record r = pk_catalog_record_default();
        r.start_key = start;
        r.initial_pattern = pat;
        r.final_pattern = pat;
        r.final_key = key;
        r.method = i % 2 ? PK_METHOD_LBFGS : PK_METHOD_FIRE;
        r.relax.energy = -1.0 - 1e-3 * (double)j;
        r.relax.stop = PK_STOP_CONVERGED;
        r.heights = h;
        r.imp_stretch = es;
        r.imp_bend = eb;
        r.x = x;
        r.seconds = 1.0;
        if (pk_catalog_append(c, m, &r, NULL, &err) != PK_OK) {
            fprintf(stderr, "record %zu: %s\n", i, err.msg);
            return 1;
        }
    }
    double t_write = now() - t0;
    t0 = now();
    if (pk_catalog_close(c, &err) != PK_OK) {
        fprintf(stderr, "%s\n", err.msg);
        return 1;
    }
    double t_close = now() - t0;
    long rss_write = peak_rss_kib();
    struct stat sb;
    stat(path, &sb);
    /* -- read: open, every minimum and every record, one minimum's coordinates -- */
    t0 = now();
    c = pk_catalog_open_read(path, &err);
    if (!c) {
        fprintf(stderr, "%s\n", err.msg);
        return 1;
    }
    double t_open = now() - t0;
    t0 = now();
    double sum = 0.0;
    for (size_t j = 0; j < pk_catalog_n_minima(c); j++) {
        pk_catalog_minimum mn;
        pk_catalog_get_minimum(c, j, &mn, NULL);
        sum += mn.energy_per_impurity + (double)mn.n_reached;
    }
    for (size_t i = 0; i < pk_catalog_n_records(c); i++) {
        pk_catalog_entry e;
        pk_catalog_get_record(c, i, &e, NULL);
        sum += e.energy;
    }
    double t_list = now() - t0;
    t0 = now();
    int rc = pk_catalog_read_coords(c, pk_catalog_n_records(c) / 2, x, nd, &err);
    double t_coords = now() - t0;
    size_t n_min = pk_catalog_n_minima(c);
    pk_catalog_destroy(c);
    printf("records %zu, minima %zu, %zu doubles of coordinates per minimum\n", n_rec, n_min, nd);
    printf("write %.2f s (%.1f us/record, no fsync), compact close %.2f s, peak RSS %ld KiB\n",
           t_write, 1e6 * t_write / (double)n_rec, t_close, rss_write);
    printf("file %lld bytes: %.0f bytes/minimum (coordinates alone %zu bytes raw)\n",
           (long long)sb.st_size, (double)sb.st_size / (double)n_min, nd * sizeof(double));
    printf("open %.3f s, list (all minima and records) %.3f s, coords of one record %.4f s "
           "(%s), peak RSS %ld KiB; check %g\n",
           t_open, t_list, t_coords, rc == PK_OK ? "ok" : err.msg, peak_rss_kib(), sum);
    printf("machine load %.2f\n", load_average());
    if (argc > 3 && strcmp(argv[3], "keep") == 0)
        printf("kept %s\n", path);
    else
        unlink(path);
    free(x);
    pk_model_destroy(m);
    return 0;
}
