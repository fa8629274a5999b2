/* pucker connect on the committed (4,4) catalog at gamma 20, M <= 8 (108 minima, 413 single
 * flips): saddles per second on 1 and 2 threads per evaluation, over a sample of the searches
 * spread evenly over the work list (every k-th item: the list runs from one-impurity cells to
 * eight-impurity ones, so its head alone is cheap), and the cost of connecting the catalog
 * against the cost per minimum of its enumeration (the wall seconds its records store). The
 * catalog is copied: the committed one is never written. Usage: connect_bench [--searches N]
 * (default 12 per thread count). Issue 14 target: a connected catalog costs <= 20x its
 * enumeration. docs/performance.md. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "bench_util.h"
#include "landscape/connect_internal.h"
#include "util/threads_internal.h"

#define CATALOG "catalog/tri_4_4_g20_enum.h5"

static int copy_file(const char *from, const char *to)
{
    char cmd[1024];
    snprintf(cmd, sizeof cmd, "cp '%s' '%s'", from, to);
    return system(cmd);
}

/* --climb NAME: a pk_saddle_climb by its name (pk_saddle_climb_name); exit 2 if unknown */
static pk_saddle_climb parse_climb(const char *name)
{
    for (int c = PK_SADDLE_CLIMB_EVERY; c <= PK_SADDLE_CLIMB_PRECOND; c++)
        if (strcmp(name, pk_saddle_climb_name((pk_saddle_climb)c)) == 0)
            return (pk_saddle_climb)c;
    fprintf(stderr, "unknown --climb %s (every, lazy, precond)\n", name);
    exit(2);
}

int main(int argc, char **argv)
{
    size_t n_sample = 12, items[64], n_items_arg = 0;
    int t_lo = 1, t_hi = 2;
    pk_saddle_climb climb = PK_SADDLE_CLIMB_LAZY;
    long stall = -1; /* >= 0: pk_saddle_opts' stall_steps */
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--searches") == 0 && i + 1 < argc)
            n_sample = (size_t)strtoul(argv[++i], NULL, 10);
        else if (strcmp(argv[i], "--threads") == 0 && i + 1 < argc)
            t_lo = t_hi = (int)strtol(argv[++i], NULL, 10);
        else if (strcmp(argv[i], "--climb") == 0 && i + 1 < argc)
            climb = parse_climb(argv[++i]);
        else if (strcmp(argv[i], "--stall") == 0 && i + 1 < argc)
            stall = strtol(argv[++i], NULL, 10);
        else if (strcmp(argv[i], "--items") == 0 && i + 1 < argc) {
            for (char *q = argv[++i]; *q && n_items_arg < 64;) {
                char *end;
                items[n_items_arg++] = (size_t)strtoul(q, &end, 10);
                q = *end == ',' ? end + 1 : end + strlen(end);
            }
        } else {
            fprintf(stderr, "usage: connect_bench [--searches N] [--items I,J,...] [--threads T] "
                            "[--climb every|lazy|precond] [--stall STEPS]\n");
            return 2;
        }
    }
    if (n_sample == 0)
        n_sample = 1;
    if (access(CATALOG, R_OK) != 0) {
        printf("(%s not found: run from the source tree)\n", CATALOG);
        return 0;
    }
    /* -- the enumeration's cost per minimum, from its records -- */
    pk_err err = {0, ""};
    pk_catalog *c = pk_catalog_open_read(CATALOG, &err);
    if (!c) {
        fprintf(stderr, "connect_bench: %s\n", err.msg);
        return 1;
    }
    double enum_seconds = 0.0;
    size_t n_rec = pk_catalog_n_records(c), n_min = pk_catalog_n_minima(c);
    for (size_t r = 0; r < n_rec; r++) {
        pk_catalog_entry e;
        if (pk_catalog_get_record(c, r, &e, &err) == PK_OK)
            enum_seconds += e.seconds;
    }
    pk_catalog_destroy(c);
    double enum_per_min = enum_seconds / (double)(n_min ? n_min : 1);
    printf("catalog %s: %zu minima from %zu records; enumeration %.1f s of record wall time, "
           "%.3f s per minimum\n\n",
           CATALOG, n_min, n_rec, enum_seconds, enum_per_min);
    printf("| threads | searches | proved saddles | wall s | CPU s | saddles/s (wall) | CPU s per "
           "search | moves per minimum | connect / enumerate per minimum (wall) | (CPU) | load "
           "|\n");
    printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
    /* OpenBLAS on one thread, as pk_connect_run and every MPI rank run the searches */
    int blas_before = pk_blas_threads_set(1);
    char dir[] = "/tmp/pucker_connect_bench_XXXXXX";
    if (!mkdtemp(dir)) {
        perror("mkdtemp");
        return 1;
    }
    int status = 0;
    for (int threads = t_lo; threads <= t_hi; threads++) {
        char path[128];
        snprintf(path, sizeof path, "%s/c%d.h5", dir, threads);
        if (copy_file(CATALOG, path) != 0) {
            status = 1;
            break;
        }
        pk_connect_opts o = pk_connect_opts_default();
        o.saddle.threads = threads;
        o.saddle.climb = climb;
        if (stall >= 0)
            o.saddle.stall_steps = stall;
        pk_connect_job *job = pk_connect_job_create(path, &o, &err);
        const size_t *pending = NULL;
        size_t n_pending = 0;
        if (!job || pk_connect_job_open(job, &pending, &n_pending, &err) != PK_OK) {
            fprintf(stderr, "connect_bench: %s\n", err.msg);
            pk_connect_job_destroy(job);
            status = 1;
            break;
        }
        size_t n_items = pk_connect_job_n_items(job), stride = n_pending / n_sample;
        if (stride == 0)
            stride = 1;
        size_t n_done = 0, n_ok = 0;
        double w0 = now(), c0 = cpu_now(), load = load_average();
        size_t n_run = n_items_arg ? n_items_arg : n_sample;
        for (size_t k = 0, j = 0; j < n_run && (n_items_arg || k < n_pending); j++, k += stride) {
            size_t item = n_items_arg ? items[j] : pending[k];
            if (item >= n_items)
                continue;
            pk_connect_found f;
            double ck = cpu_now();
            int rc = pk_connect_job_search(job, item, &f, &err);
            fprintf(stderr,
                    "connect_bench: threads %d item %zu (minimum %lld, %lld dof): %s, E %.15g, "
                    "%.2f s CPU\n",
                    threads, item, (long long)f.row.minimum_from,
                    (long long)pk_connect_job_n_dof(job, item),
                    pk_landscape_status_name((pk_landscape_status)f.row.status), f.row.energy,
                    cpu_now() - ck);
            if (rc == PK_OK)
                rc = pk_connect_job_commit(job, item, &f, NULL, NULL, &err);
            pk_connect_found_free(&f);
            if (rc != PK_OK) {
                fprintf(stderr, "connect_bench: %s\n", err.msg);
                status = 1;
                break;
            }
            n_done++;
            n_ok += f.row.status == 0;
        }
        double wall = now() - w0, cpu = cpu_now() - c0;
        double per_search = wall / (double)(n_done ? n_done : 1);
        double moves_per_min = (double)n_items / (double)(n_min ? n_min : 1);
        double cpu_per_search = cpu / (double)(n_done ? n_done : 1);
        printf("| %d | %zu | %zu | %.1f | %.1f | %.3f | %.2f | %.2f | %.1fx | %.1fx | %.1f |\n",
               threads, n_done, n_ok, wall, cpu, (double)n_done / wall, cpu_per_search,
               moves_per_min, per_search * moves_per_min / enum_per_min,
               cpu_per_search * moves_per_min / enum_per_min, load);
        pk_connect_job_destroy(job);
        unlink(path);
        char lock[160];
        snprintf(lock, sizeof lock, "%s.lock", path);
        unlink(lock);
    }
    pk_blas_threads_set(blas_before);
    rmdir(dir);
    printf(
        "\n(connect / enumerate: wall per search x moves per minimum over the enumeration's wall "
        "per minimum; both are wall times on a shared machine, see the load column; (CPU): CPU per "
        "search "
        "instead, against the same enumeration wall per minimum: the fairer number on a loaded "
        "machine)\n");
    return status;
}
