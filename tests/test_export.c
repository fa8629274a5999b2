/* Exports (export.h): what the XYZ, VTP and CSV files hold, checked against the library's other
 * routes to the same numbers (the energy kernel's bending sum, pk_model_node_cartesian) and
 * against geometry (a flat sheet's faces all have the lattice's triangle area, so no face wraps
 * around the periodic cell). The real readers (ASE, VTK) are in tests/test_export.sh. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "testutil.h"

/* Export into a malloc'ed string. */
static char *export_text(pk_export_format fmt, const pk_model *m, const double *x,
                         const pk_export_info *info)
{
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    assert_non_null(f);
    pk_err err;
    if (pk_export_write(f, fmt, m, x, info, &err) != PK_OK)
        fail_msg("pk_export_write: %s", err.msg);
    fclose(f);
    return buf;
}

/* The numbers of the VTK DataArray named `name` (at most cap); returns how many. */
static size_t vtp_array(const char *text, const char *name, double *out, size_t cap)
{
    char key[64];
    snprintf(key, sizeof key, "Name=\"%s\"", name);
    const char *p = strstr(text, key);
    if (!p)
        fail_msg("no DataArray %s", name);
    p = strchr(p, '>') + 1;
    size_t n = 0;
    for (;;) {
        char *end;
        double v = strtod(p, &end);
        if (end == p)
            break;
        if (n < cap)
            out[n] = v;
        n++;
        p = end;
    }
    return n;
}

static pk_model *tri_array(void)
{
    pk_impurities imp = {PK_IMP_ARRAY, 2, 2, 0, NULL};
    return tu_model(PK_LATTICE_TRI, pk_cell_hex(4), imp, 0.1, 1.0, 0.05);
}

static pk_model *square_single(void)
{
    pk_impurities imp = {PK_IMP_SINGLE, 0, 0, 0, NULL};
    return tu_model(PK_LATTICE_SQUARE, pk_cell_square(3), imp, 0.1, 1.0, 0.05);
}

/* The faces' bending energies sum to the kernel's bending energy (every hinge split half to
 * each of its faces) on a random, strained state of each lattice. rtol 1e-12: two summation
 * orders of ~10^2 terms of one sign, each of round-off ~1e-16 relative. */
static void test_face_bending_sums_to_kernel(void **state)
{
    (void)state;
    pk_model *models[2] = {tri_array(), square_single()};
    for (int k = 0; k < 2; k++) {
        pk_model *m = models[k];
        double *x = tu_perturbed_state(m, 0.2, 0.02, 11 + k);
        pk_evaluator *ev = pk_evaluator_create(m, NULL);
        pk_energy_parts parts;
        pk_energy_eval(ev, x, NULL, &parts);
        char *t = export_text(PK_EXPORT_VTP, m, x, NULL);
        size_t nf = pk_mesh_n_faces(pk_model_mesh(m));
        double *fb = malloc(nf * sizeof *fb);
        assert_int_equal(vtp_array(t, "bending_energy", fb, nf), nf);
        double sum = 0.0;
        for (size_t f = 0; f < nf; f++) {
            assert_true(fb[f] >= 0.0);
            sum += fb[f];
        }
        assert_true(parts.bend > 1e-3); /* the check means something: the state is bent */
        assert_close(sum, parts.bend, 1e-12, 0.0);
        double e_field;
        assert_int_equal(vtp_array(t, "energy", &e_field, 1), 1);
        assert_close(e_field, parts.total, 0.0, 0.0); /* printed with 17 digits: exact */
        free(fb);
        free(t);
        pk_evaluator_destroy(ev);
        free(x);
        pk_model_destroy(m);
    }
}

/* The flat reference sheet: every VTP triangle is a lattice triangle with counter-clockwise
 * area sqrt(3)/4 (tri) or 1/2 (square), including the faces across the periodic boundary, whose
 * corners beyond it are copies. 1e-12: coordinates are O(10) with 17 printed digits. */
static void test_vtp_faces_do_not_wrap(void **state)
{
    (void)state;
    pk_model *models[2] = {tri_array(), square_single()};
    const double want[2] = {sqrt(3.0) / 4.0, 0.5};
    for (int k = 0; k < 2; k++) {
        pk_model *m = models[k];
        const pk_mesh *mesh = pk_model_mesh(m);
        double *x = malloc(pk_model_n_dof(m) * sizeof *x);
        pk_model_reference_state(m, x);
        char *t = export_text(PK_EXPORT_VTP, m, x, NULL);
        size_t nn = pk_model_n_nodes(m), nf = pk_mesh_n_faces(mesh), cap = 3 * (nn + 2 * nf);
        double *pts = malloc(cap * sizeof *pts), *conn = malloc(3 * nf * sizeof *conn);
        size_t n3 = vtp_array(t, "Points", pts, cap);
        assert_true(n3 % 3 == 0 && n3 >= 3 * nn && n3 <= cap);
        assert_int_equal(vtp_array(t, "connectivity", conn, 3 * nf), 3 * nf);
        for (size_t f = 0; f < nf; f++) {
            const double *a = &pts[3 * (size_t)conn[3 * f]], *b = &pts[3 * (size_t)conn[3 * f + 1]],
                         *c = &pts[3 * (size_t)conn[3 * f + 2]];
            double area = 0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]));
            assert_close(area, want[k], 0.0, 1e-12);
        }
        free(pts);
        free(conn);
        free(t);
        free(x);
        pk_model_destroy(m);
    }
}

/* XYZ: the header, one line per node with the Cartesian position of pk_model_node_cartesian,
 * the height about the mean, the impurity number and the spin of each impurity's displacement
 * sign (0.3 a0 up or down: far above the classification's 1e-3 floor). */
static void test_xyz_columns(void **state)
{
    (void)state;
    pk_model *m = tri_array();
    size_t nn = pk_model_n_nodes(m), ni = pk_model_n_impurities(m);
    double *x = malloc(pk_model_n_dof(m) * sizeof *x);
    pk_model_reference_state(m, x);
    x[3 * nn + 0] = 0.01; /* a strained cell: positions are F s */
    x[3 * nn + 2] = -0.005;
    for (size_t q = 0; q < ni; q++)
        x[3 * pk_model_impurity_node(m, q) + 2] = q % 2 ? -0.3 : 0.3;
    pk_export_info info = pk_export_info_default();
    info.gamma = 25.0;
    info.label = "a \"quoted\" label";
    char *t = export_text(PK_EXPORT_XYZ, m, x, &info);
    char *line = strtok(t, "\n");
    assert_int_equal(strtoul(line, NULL, 10), nn);
    char *hdr = strtok(NULL, "\n");
    assert_non_null(strstr(hdr, "Properties=species:S:1:pos:R:3:height:R:1:impurity:I:1:spin:I:1"));
    assert_non_null(strstr(hdr, "pbc=\"T T F\""));
    assert_non_null(strstr(hdr, "gamma=25 "));
    assert_non_null(strstr(hdr, "label=\"a 'quoted' label\""));
    double mean_z = 0.0;
    for (size_t q = 0; q < ni; q++)
        mean_z += q % 2 ? -0.3 : 0.3;
    mean_z /= (double)nn;
    for (size_t n = 0; n < nn; n++) {
        char *l = strtok(NULL, "\n");
        assert_non_null(l);
        char sp[8];
        double r[3], h, es, eb;
        long imp;
        int spin;
        assert_int_equal(sscanf(l, "%7s %lf %lf %lf %lf %ld %d %lf %lf", sp, &r[0], &r[1], &r[2],
                                &h, &imp, &spin, &es, &eb),
                         9);
        double want[3];
        pk_model_node_cartesian(m, x, n, want);
        for (int k = 0; k < 3; k++)
            assert_close(r[k], want[k], 0.0, 0.0); /* %.17g round-trips doubles */
        assert_close(h, want[2] - mean_z, 1e-15, 1e-16);
        long q = pk_model_impurity_of_node(m, n);
        assert_int_equal(imp, q);
        assert_string_equal(sp, q >= 0 ? "N" : "C");
        assert_int_equal(spin, q < 0 ? 0 : (q % 2 ? -1 : 1));
    }
    assert_null(strtok(NULL, "\n"));
    free(t);
    free(x);
    pk_model_destroy(m);
}

/* CSV: a header once (csv_header), then frame,node,... rows; the node energies sum to the
 * kernel's parts (pk_energy_node_split splits every term completely; rtol as above). */
static void test_csv_rows_and_energies(void **state)
{
    (void)state;
    pk_model *m = square_single();
    size_t nn = pk_model_n_nodes(m);
    double *x = tu_perturbed_state(m, 0.1, 0.01, 5);
    pk_export_info info = pk_export_info_default();
    info.frame = 3;
    char *t = export_text(PK_EXPORT_CSV, m, x, &info);
    assert_memory_equal(t, "frame,node,x,y,z,height,impurity,spin,e_stretch,e_bend\n", 55);
    double s_st = 0.0, s_b = 0.0;
    size_t rows = 0;
    for (char *l = strtok(t + 55, "\n"); l; l = strtok(NULL, "\n"), rows++) {
        long frame, node, imp;
        int spin;
        double v[5], es, eb;
        assert_int_equal(sscanf(l, "%ld,%ld,%lf,%lf,%lf,%lf,%ld,%d,%lf,%lf", &frame, &node, &v[0],
                                &v[1], &v[2], &v[3], &imp, &spin, &es, &eb),
                         10);
        assert_int_equal(frame, 3);
        assert_int_equal(node, (long)rows);
        s_st += es;
        s_b += eb;
    }
    assert_int_equal(rows, nn);
    pk_evaluator *ev = pk_evaluator_create(m, NULL);
    pk_energy_parts parts;
    pk_energy_eval(ev, x, NULL, &parts);
    assert_close(s_st, parts.stretch, 1e-12, 0.0);
    assert_close(s_b, parts.bend, 1e-12, 0.0);
    info.csv_header = 0;
    char *t2 = export_text(PK_EXPORT_CSV, m, x, &info);
    assert_memory_equal(t2, "3,0,", 4);
    free(t2);
    free(t);
    pk_evaluator_destroy(ev);
    free(x);
    pk_model_destroy(m);
}

static void test_errors_and_pvd(void **state)
{
    (void)state;
    pk_export_format fmt;
    pk_err err;
    assert_int_equal(pk_export_format_parse("pdb", &fmt, &err), PK_EINVAL);
    assert_non_null(strstr(err.msg, "'pdb'"));
    assert_int_equal(pk_export_format_parse("vtp", &fmt, &err), PK_OK);
    assert_int_equal(fmt, PK_EXPORT_VTP);
    assert_string_equal(pk_export_format_name(PK_EXPORT_CSV), "csv");
    pk_model *m = square_single();
    assert_int_equal(pk_export_write(NULL, PK_EXPORT_XYZ, m, NULL, NULL, &err), PK_EINVAL);
    double *x = malloc(pk_model_n_dof(m) * sizeof *x);
    pk_model_reference_state(m, x);
    assert_int_equal(pk_export_write(stdout, (pk_export_format)7, m, x, NULL, &err), PK_EINVAL);
    /* a stream that cannot be written: the error is reported, not lost */
    FILE *ro = fopen("/dev/null", "r");
    assert_non_null(ro);
    assert_int_equal(pk_export_write(ro, PK_EXPORT_CSV, m, x, NULL, &err), PK_EIO);
    fclose(ro);

    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    const char *files[2] = {"a_0000.vtp", "b&<\".vtp"};
    const double times[2] = {0.0, 2.5};
    assert_int_equal(pk_export_write_pvd(f, files, times, 2, &err), PK_OK);
    fclose(f);
    assert_non_null(strstr(buf, "<DataSet timestep=\"0\" part=\"0\" file=\"a_0000.vtp\"/>"));
    assert_non_null(strstr(buf, "timestep=\"2.5\" part=\"0\" file=\"b&amp;&lt;&quot;.vtp\""));
    free(buf);
    free(x);
    pk_model_destroy(m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_face_bending_sums_to_kernel),
        cmocka_unit_test(test_vtp_faces_do_not_wrap),
        cmocka_unit_test(test_xyz_columns),
        cmocka_unit_test(test_csv_rows_and_energies),
        cmocka_unit_test(test_errors_and_pvd),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
