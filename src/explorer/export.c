/* Exports of a relaxed state (export.h): extended XYZ, VTK XML PolyData and CSV, written from
 * the model and its coordinates. The per-node and per-face quantities are those of the paper's
 * Eq. (discen): heights, impurity spins (pk_spins_classify), the node split of the energy
 * (pk_energy_node_split) and each face's share of the dihedral bending energy. No HDF5 here. */
#include "pucker/export.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "pucker/energy.h"
#include "pucker/observe.h"
#include "pucker/spins.h"

static const char *const format_names[] = {"xyz", "vtp", "csv"};
enum { N_FORMATS = sizeof format_names / sizeof format_names[0] };

int pk_export_format_parse(const char *name, pk_export_format *fmt, pk_err *err)
{
    for (int i = 0; name && i < N_FORMATS; i++)
        if (strcmp(name, format_names[i]) == 0) {
            *fmt = (pk_export_format)i;
            return PK_OK;
        }
    return pk_err_set(err, PK_EINVAL, "unknown export format '%s' (expected xyz, vtp or csv)",
                      name ? name : "(null)");
}

const char *pk_export_format_name(pk_export_format fmt)
{
    return (unsigned)fmt < N_FORMATS ? format_names[fmt] : "unknown";
}

pk_export_info pk_export_info_default(void)
{
    pk_export_info i;
    memset(&i, 0, sizeof i);
    i.gamma = NAN;
    i.csv_header = 1;
    return i;
}

/* -- what is written: computed once per state -- */

typedef struct {
    size_t n_nodes, n_faces;
    double *r;         /* 3*n_nodes Cartesian positions */
    double *height;    /* z - mean z */
    long *impurity;    /* impurity index or -1 */
    signed char *spin; /* +1, -1, 0 (0 for host nodes) */
    double *e_stretch; /* per node */
    double *e_bend;    /* per node */
    double *face_bend; /* per face */
    double F[4];       /* cell deformation, row-major */
    double cell[4];    /* deformed cell vectors: cell[0..1] = F*A1, cell[2..3] = F*A2 */
    double energy, stretch, bend;
} state_data;

static void state_data_free(state_data *d)
{
    free(d->r);
    free(d->height);
    free(d->impurity);
    free(d->spin);
    free(d->e_stretch);
    free(d->e_bend);
    free(d->face_bend);
}

/* F * (reference vector v) */
static void deform(const double F[4], const double v[2], double out[2])
{
    out[0] = F[0] * v[0] + F[1] * v[1];
    out[1] = F[2] * v[0] + F[3] * v[1];
}

/* Corner k (0 = a, 1 = b, 2 = c) of face f in Cartesian coordinates, in the image of corner a. */
static void face_corner(const pk_mesh *mesh, const state_data *d, pk_face fc, int k, double p[3])
{
    size_t n = k == 0 ? fc.a : k == 1 ? fc.b : fc.c;
    unsigned s = k == 0 ? 0 : k == 1 ? fc.shift_b : fc.shift_c;
    double v[2] = {0.0, 0.0}, dv[2];
    if (s != 0)
        pk_mesh_shift(mesh, s, v);
    deform(d->F, v, dv);
    p[0] = d->r[3 * n] + dv[0];
    p[1] = d->r[3 * n + 1] + dv[1];
    p[2] = d->r[3 * n + 2];
}

static void face_normal(const pk_mesh *mesh, const state_data *d, size_t f, double nrm[3])
{
    pk_face fc = pk_mesh_face(mesh, f);
    double a[3], b[3], c[3];
    face_corner(mesh, d, fc, 0, a);
    face_corner(mesh, d, fc, 1, b);
    face_corner(mesh, d, fc, 2, c);
    double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    double w[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    nrm[0] = u[1] * w[2] - u[2] * w[1];
    nrm[1] = u[2] * w[0] - u[0] * w[2];
    nrm[2] = u[0] * w[1] - u[1] * w[0];
    double len = sqrt(nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]);
    for (int k = 0; k < 3; k++)
        nrm[k] = len > 0.0 ? nrm[k] / len : NAN;
}

static int state_data_build(const pk_model *m, const double *x, state_data *d, pk_err *err)
{
    memset(d, 0, sizeof *d);
    const pk_mesh *mesh = pk_model_mesh(m);
    size_t nn = pk_model_n_nodes(m), nf = pk_mesh_n_faces(mesh), ni = pk_model_n_impurities(m);
    d->n_nodes = nn;
    d->n_faces = nf;
    if (nn > SIZE_MAX / (3 * sizeof(double)) || nf > SIZE_MAX / sizeof(double))
        return pk_err_set(err, PK_ENOMEM, "state too large to export (%zu nodes)", nn);
    d->r = malloc(3 * nn * sizeof *d->r);
    d->height = malloc(nn * sizeof *d->height);
    d->impurity = malloc(nn * sizeof *d->impurity);
    d->spin = calloc(nn ? nn : 1, 1);
    d->e_stretch = malloc(nn * sizeof *d->e_stretch);
    d->e_bend = malloc(nn * sizeof *d->e_bend);
    d->face_bend = calloc(nf ? nf : 1, sizeof *d->face_bend);
    double *h_imp = malloc((ni ? ni : 1) * sizeof *h_imp);
    signed char *s_imp = malloc(ni ? ni : 1);
    double *nrm = malloc((nf ? 3 * nf : 1) * sizeof *nrm);
    pk_evaluator *ev = pk_evaluator_create(m, err);
    pk_ws_cells *ws = ni ? pk_ws_cells_create(m, err) : NULL;
    int rc = PK_OK;
    if (!d->r || !d->height || !d->impurity || !d->spin || !d->e_stretch || !d->e_bend ||
        !d->face_bend || !h_imp || !s_imp || !nrm || !ev || (ni && !ws)) {
        rc = pk_err_set(err, PK_ENOMEM, "out of memory exporting a state of %zu nodes", nn);
        goto done;
    }

    /* -- positions, heights, impurity numbers -- */
    const double *e = &x[3 * nn]; /* e_xx, e_yy, e_xy (model.h) */
    d->F[0] = 1.0 + e[0];
    d->F[1] = e[2];
    d->F[2] = e[2];
    d->F[3] = 1.0 + e[1];
    double A1[2], A2[2];
    pk_mesh_cell_vectors(mesh, A1, A2);
    deform(d->F, A1, &d->cell[0]);
    deform(d->F, A2, &d->cell[2]);
    double mean_z = 0.0;
    for (size_t n = 0; n < nn; n++) {
        pk_model_node_cartesian(m, x, n, &d->r[3 * n]);
        mean_z += d->r[3 * n + 2];
        d->impurity[n] = pk_model_impurity_of_node(m, n);
    }
    mean_z = nn ? mean_z / (double)nn : 0.0;
    for (size_t n = 0; n < nn; n++)
        d->height[n] = d->r[3 * n + 2] - mean_z;

    /* -- energies: total, per node, per face -- */
    pk_energy_parts parts;
    d->energy = pk_energy_eval(ev, x, NULL, &parts);
    d->stretch = parts.stretch;
    d->bend = parts.bend;
    pk_energy_node_split(ev, x, d->e_stretch, d->e_bend);
    for (size_t f = 0; f < nf; f++)
        face_normal(mesh, d, f, &nrm[3 * f]);
    double kt = pk_model_params(m).kappa_tilde;
    for (size_t h = 0; h < pk_mesh_n_hinges(mesh); h++) {
        size_t fa, fb;
        pk_mesh_hinge(mesh, h, &fa, &fb);
        /* kt (1 - n_a . n_b) written as kt |n_a - n_b|^2 / 2, as energy.h evaluates it */
        double dn[3] = {nrm[3 * fa] - nrm[3 * fb], nrm[3 * fa + 1] - nrm[3 * fb + 1],
                        nrm[3 * fa + 2] - nrm[3 * fb + 2]};
        double eh = 0.5 * kt * (dn[0] * dn[0] + dn[1] * dn[1] + dn[2] * dn[2]);
        d->face_bend[fa] += 0.5 * eh;
        d->face_bend[fb] += 0.5 * eh;
    }

    /* -- spins of the impurities from their heights -- */
    if (ni) {
        pk_observables obs;
        if ((rc = pk_observe(m, ws, x, &obs, h_imp, NULL, NULL, err)) != PK_OK)
            goto done;
        pk_classify_opts co = pk_classify_opts_default();
        pk_classify_result cr;
        if ((rc = pk_spins_classify(m, h_imp, NULL, &co, s_imp, NULL, NULL, 0, &cr, err)) != PK_OK)
            goto done;
        for (size_t q = 0; q < ni; q++)
            d->spin[pk_model_impurity_node(m, q)] = s_imp[q];
    }
done:
    pk_ws_cells_destroy(ws);
    pk_evaluator_destroy(ev);
    free(nrm);
    free(s_imp);
    free(h_imp);
    if (rc != PK_OK)
        state_data_free(d);
    return rc;
}

/* -- writers -- */

/* Text with '"' turned into '\'' (extended XYZ values are double-quoted). */
static void put_xyz_string(FILE *out, const char *s)
{
    fputc('"', out);
    for (; *s; s++)
        fputc(*s == '"' ? '\'' : (*s == '\n' ? ' ' : *s), out);
    fputc('"', out);
}

static void put_xml_string(FILE *out, const char *s)
{
    for (; *s; s++) {
        switch (*s) {
        case '&':
            fputs("&amp;", out);
            break;
        case '<':
            fputs("&lt;", out);
            break;
        case '>':
            fputs("&gt;", out);
            break;
        case '"':
            fputs("&quot;", out);
            break;
        default:
            fputc(*s, out);
        }
    }
}

static void write_xyz(FILE *out, const pk_model *m, const state_data *d, const pk_export_info *in)
{
    /* the third lattice vector only completes the 3x3 matrix ASE and OVITO expect: z is not
     * periodic (pbc "T T F"); its length is the larger in-plane cell vector */
    double l1 = hypot(d->cell[0], d->cell[1]), l2 = hypot(d->cell[2], d->cell[3]);
    fprintf(out, "%zu\n", d->n_nodes);
    fprintf(out, "Lattice=\"%.17g %.17g 0 %.17g %.17g 0 0 0 %.17g\" ", d->cell[0], d->cell[1],
            d->cell[2], d->cell[3], l1 > l2 ? l1 : l2);
    fprintf(out, "Properties=species:S:1:pos:R:3:height:R:1:impurity:I:1:spin:I:1:"
                 "e_stretch:R:1:e_bend:R:1 pbc=\"T T F\" ");
    fprintf(out, "energy=%.17g e_stretch=%.17g e_bend=%.17g ", d->energy, d->stretch, d->bend);
    pk_params p = pk_model_params(m);
    fprintf(out, "lattice=%s eps=%.17g k=%.17g kappa_tilde=%.17g ",
            pk_lattice_name(pk_mesh_lattice(pk_model_mesh(m))), p.eps, p.k, p.kappa_tilde);
    if (isfinite(in->gamma))
        fprintf(out, "gamma=%.17g ", in->gamma);
    fprintf(out, "frame=%ld", in->frame);
    if (in->label) {
        fputs(" label=", out);
        put_xyz_string(out, in->label);
    }
    fputc('\n', out);
    for (size_t n = 0; n < d->n_nodes; n++)
        fprintf(out, "%s %.17g %.17g %.17g %.17g %ld %d %.17g %.17g\n",
                d->impurity[n] >= 0 ? "N" : "C", d->r[3 * n], d->r[3 * n + 1], d->r[3 * n + 2],
                d->height[n], d->impurity[n], d->spin[n], d->e_stretch[n], d->e_bend[n]);
}

static void write_csv(FILE *out, const state_data *d, const pk_export_info *in)
{
    if (in->csv_header)
        fputs("frame,node,x,y,z,height,impurity,spin,e_stretch,e_bend\n", out);
    for (size_t n = 0; n < d->n_nodes; n++)
        fprintf(out, "%ld,%zu,%.17g,%.17g,%.17g,%.17g,%ld,%d,%.17g,%.17g\n", in->frame, n,
                d->r[3 * n], d->r[3 * n + 1], d->r[3 * n + 2], d->height[n], d->impurity[n],
                d->spin[n], d->e_stretch[n], d->e_bend[n]);
}

static void vtp_field(FILE *out, const char *name, double v)
{
    fprintf(out,
            "      <DataArray type=\"Float64\" Name=\"%s\" NumberOfTuples=\"1\" "
            "format=\"ascii\">%.17g</DataArray>\n",
            name, v);
}

static int write_vtp(FILE *out, const pk_model *m, const state_data *d, const pk_export_info *in,
                     pk_err *err)
{
    const pk_mesh *mesh = pk_model_mesh(m);
    size_t nn = d->n_nodes, nf = d->n_faces;
    /* -- points: the nodes, then a copy of each face corner that lies beyond the boundary -- */
    size_t n_extra = 0;
    for (size_t f = 0; f < nf; f++) {
        pk_face fc = pk_mesh_face(mesh, f);
        n_extra += (fc.shift_b != 0) + (fc.shift_c != 0);
    }
    size_t np = nn + n_extra;
    size_t *node_of = malloc((np ? np : 1) * sizeof *node_of);
    size_t *conn = malloc((nf ? 3 * nf : 1) * sizeof *conn);
    double *pts = malloc((np ? 3 * np : 1) * sizeof *pts);
    if (!node_of || !conn || !pts) {
        free(node_of);
        free(conn);
        free(pts);
        return pk_err_set(err, PK_ENOMEM, "out of memory writing a VTP file of %zu points", np);
    }
    memcpy(pts, d->r, 3 * nn * sizeof *pts);
    for (size_t n = 0; n < nn; n++)
        node_of[n] = n;
    size_t next = nn;
    for (size_t f = 0; f < nf; f++) {
        pk_face fc = pk_mesh_face(mesh, f);
        size_t corner_node[3] = {fc.a, fc.b, fc.c};
        unsigned shift[3] = {0, fc.shift_b, fc.shift_c};
        for (int k = 0; k < 3; k++) {
            if (shift[k] == 0) {
                conn[3 * f + k] = corner_node[k];
                continue;
            }
            face_corner(mesh, d, fc, k, &pts[3 * next]);
            node_of[next] = corner_node[k];
            conn[3 * f + k] = next++;
        }
    }

    fputs("<?xml version=\"1.0\"?>\n"
          "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" "
          "header_type=\"UInt64\">\n  <PolyData>\n    <FieldData>\n",
          out);
    vtp_field(out, "energy", d->energy);
    vtp_field(out, "e_stretch", d->stretch);
    vtp_field(out, "e_bend", d->bend);
    if (isfinite(in->gamma))
        vtp_field(out, "gamma", in->gamma);
    fprintf(out,
            "      <DataArray type=\"Int64\" Name=\"frame\" NumberOfTuples=\"1\" "
            "format=\"ascii\">%ld</DataArray>\n",
            in->frame);
    fprintf(out,
            "      <DataArray type=\"Float64\" Name=\"cell\" NumberOfComponents=\"2\" "
            "NumberOfTuples=\"2\" format=\"ascii\">%.17g %.17g %.17g %.17g</DataArray>\n",
            d->cell[0], d->cell[1], d->cell[2], d->cell[3]);
    if (in->label) {
        /* a string as VTK writes one: its bytes, then a 0 */
        fputs("      <Array type=\"String\" Name=\"label\" NumberOfTuples=\"1\" format=\"ascii\">",
              out);
        for (const unsigned char *s = (const unsigned char *)in->label; *s; s++)
            fprintf(out, "%u ", (unsigned)*s);
        fputs("0</Array>\n", out);
    }
    fprintf(out,
            "    </FieldData>\n    <Piece NumberOfPoints=\"%zu\" NumberOfVerts=\"0\" "
            "NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"%zu\">\n",
            np, nf);
    /* the point arrays, each point p the state's node node_of[p] */
    static const char *const point_array[4][2] = {
        {"Float64", "height"}, {"Int64", "impurity"}, {"Int32", "spin"}, {"Int64", "node"}};
    fputs("      <PointData Scalars=\"height\">\n", out);
    for (int a = 0; a < 4; a++) {
        fprintf(out, "        <DataArray type=\"%s\" Name=\"%s\" format=\"ascii\">\n",
                point_array[a][0], point_array[a][1]);
        for (size_t i = 0; i < np; i++) {
            size_t n = node_of[i];
            if (a == 0)
                fprintf(out, "%.17g\n", d->height[n]);
            else if (a == 1)
                fprintf(out, "%ld\n", d->impurity[n]);
            else if (a == 2)
                fprintf(out, "%d\n", d->spin[n]);
            else
                fprintf(out, "%zu\n", n);
        }
        fputs("        </DataArray>\n", out);
    }
    fputs("      </PointData>\n"
          "      <CellData Scalars=\"bending_energy\">\n"
          "        <DataArray type=\"Float64\" Name=\"bending_energy\" format=\"ascii\">\n",
          out);
    for (size_t f = 0; f < nf; f++)
        fprintf(out, "%.17g\n", d->face_bend[f]);
    fputs("        </DataArray>\n      </CellData>\n      <Points>\n"
          "        <DataArray type=\"Float64\" Name=\"Points\" NumberOfComponents=\"3\" "
          "format=\"ascii\">\n",
          out);
    for (size_t i = 0; i < np; i++)
        fprintf(out, "%.17g %.17g %.17g\n", pts[3 * i], pts[3 * i + 1], pts[3 * i + 2]);
    fputs("        </DataArray>\n      </Points>\n      <Polys>\n"
          "        <DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n",
          out);
    for (size_t f = 0; f < nf; f++)
        fprintf(out, "%zu %zu %zu\n", conn[3 * f], conn[3 * f + 1], conn[3 * f + 2]);
    fputs("        </DataArray>\n"
          "        <DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n",
          out);
    for (size_t f = 0; f < nf; f++)
        fprintf(out, "%zu\n", 3 * (f + 1));
    fputs("        </DataArray>\n      </Polys>\n    </Piece>\n  </PolyData>\n</VTKFile>\n", out);
    free(node_of);
    free(conn);
    free(pts);
    return PK_OK;
}

int pk_export_write(FILE *out, pk_export_format fmt, const pk_model *m, const double *x,
                    const pk_export_info *info, pk_err *err)
{
    if (!out || !m || !x)
        return pk_err_set(err, PK_EINVAL, "pk_export_write: NULL %s",
                          !out ? "stream"
                          : !m ? "model"
                               : "coordinates");
    if ((unsigned)fmt >= N_FORMATS)
        return pk_err_set(err, PK_EINVAL, "pk_export_write: unknown format %d", (int)fmt);
    pk_export_info in = info ? *info : pk_export_info_default();
    state_data d;
    int rc = state_data_build(m, x, &d, err);
    if (rc != PK_OK)
        return rc;
    if (fmt == PK_EXPORT_XYZ)
        write_xyz(out, m, &d, &in);
    else if (fmt == PK_EXPORT_CSV)
        write_csv(out, &d, &in);
    else
        rc = write_vtp(out, m, &d, &in, err);
    state_data_free(&d);
    if (rc == PK_OK && (fflush(out) != 0 || ferror(out)))
        rc =
            pk_err_set(err, PK_EIO, "writing the %s export failed (disk full?)", format_names[fmt]);
    return rc;
}

int pk_export_write_pvd(FILE *out, const char *const *files, const double *times, size_t n,
                        pk_err *err)
{
    if (!out || (n > 0 && !files))
        return pk_err_set(err, PK_EINVAL, "pk_export_write_pvd: NULL %s",
                          !out ? "stream" : "file list");
    fputs("<?xml version=\"1.0\"?>\n"
          "<VTKFile type=\"Collection\" version=\"1.0\" byte_order=\"LittleEndian\">\n"
          "  <Collection>\n",
          out);
    for (size_t i = 0; i < n; i++) {
        if (!files[i])
            return pk_err_set(err, PK_EINVAL, "pk_export_write_pvd: file %zu is NULL", i);
        fprintf(out, "    <DataSet timestep=\"%.17g\" part=\"0\" file=\"",
                times ? times[i] : (double)i);
        put_xml_string(out, files[i]);
        fputs("\"/>\n", out);
    }
    fputs("  </Collection>\n</VTKFile>\n", out);
    if (fflush(out) != 0 || ferror(out))
        return pk_err_set(err, PK_EIO, "writing the .pvd collection failed (disk full?)");
    return PK_OK;
}
