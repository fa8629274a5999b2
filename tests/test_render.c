/* Pictures: the SVG is well formed enough to count its parts — one disc per impurity and tile,
 * coloured by the sign of the height; one polygon per face in the perspective view. */
#include "testutil.h"

#include <stdlib.h>
#include <string.h>

#include "pucker/render.h"

static size_t count(const char *hay, const char *needle)
{
    size_t n = 0;
    for (const char *p = hay; (p = strstr(p, needle)); p++)
        n++;
    return n;
}

static void test_svg(void **state)
{
    (void)state;
    pk_model *m = tu_model(PK_LATTICE_TRI, pk_cell_hex(8),
                           (pk_impurities){PK_IMP_ARRAY, 4, 4, 0, NULL}, 0.1, 1.0, 0.01);
    size_t n = pk_model_n_dof(m);
    double *x = malloc(n * sizeof *x);
    pk_model_reference_state(m, x);
    signed char s[4] = {1, -1, 1, 0};
    pk_spins_apply(m, s, 0.2, x);
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    pk_render_opts o = pk_render_opts_default();
    o.tiles = 2;
    o.title = "a <test> & more";
    double h[4] = {0.2, -0.2, 0.2, 0.0}; /* explicit heights: one impurity exactly flat */
    assert_int_equal(pk_render_svg(m, x, h, &o, f, NULL), PK_OK);
    fclose(f);
    assert_non_null(strstr(buf, "<svg"));
    assert_non_null(strstr(buf, "</svg>"));
    assert_non_null(strstr(buf, "a &lt;test&gt; &amp; more"));
    assert_int_equal(count(buf, "<circle"), 4 * 4);
    assert_int_equal(count(buf, "#d62728"), 2 * 4); /* up: red */
    assert_int_equal(count(buf, "#1f4fb4"), 1 * 4); /* down: blue */
    assert_int_equal(count(buf, "#9a9a9a"), 1 * 4); /* flat: grey */
    free(buf);
    f = open_memstream(&buf, &len);
    o.kind = PK_RENDER_PERSPECTIVE;
    assert_int_equal(pk_render_svg(m, x, NULL, &o, f, NULL), PK_OK);
    fclose(f);
    assert_int_equal(count(buf, "<polygon"), pk_mesh_n_faces(pk_model_mesh(m)));
    free(buf);
    o.width_px = 1;
    assert_int_equal(pk_render_svg(m, x, NULL, &o, stdout, NULL), PK_EINVAL);
    free(x);
    pk_model_destroy(m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_svg)};
    return cmocka_run_group_tests_name("render", tests, NULL, NULL);
}
