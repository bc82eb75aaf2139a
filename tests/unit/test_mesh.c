/*  test_mesh.c - mesh import: formats, world space, sampling guarantees,
    normals and their orientation, determinism, errors and limits.

    The meshes are in tests/data/meshes (make-meshes.py there says how each
    was made). Coverage is measured by brute force from random points on the
    surface as the test knows it, spacing over every pair of samples; both
    against the guarantees ff_mesh.h states, nothing looser.
*/
#include "ff_test.h"
#include "ff_mesh.h"

#include <pthread.h>

#define S_SEPARATION 0.5

//  -------------------------------------------------------------------------
//  Helpers

static ff_terrain_t *
s_import (const char *name, double separation, ff_err_t *err)
{
    ff_mesh_options_t options = {.separation = separation};
    return ff_mesh_import (ff_test_data (name), &options, err);
}

static ff_terrain_t *
s_import_path (const char *path, ff_err_t *err)
{
    ff_mesh_options_t options = {.separation = S_SEPARATION};
    return ff_mesh_import (path, &options, err);
}

static ff_terrain_t *
s_import_ok (const char *name, const ff_mesh_options_t *options)
{
    ff_err_t err;
    ff_terrain_t *t = ff_mesh_import (ff_test_data (name), options, &err);
    FF_CHECK_MSG (t, "import of %s failed: %s", name, err.message);
    return t;
}

static void
s_write_file (const char *path, const char *text)
{
    FILE *file = fopen (path, "wb");
    FF_CHECK (file);
    fputs (text, file);
    fclose (file);
}

//  A point drawn uniformly from the surface the test knows.
typedef ff_vec3 (s_surface_fn) (ff_rng_t *rng);

//  The farthest, over `count` random surface points, from a point to its
//  nearest sample, in units of S; *beyond* counts the points farther than S.
static double
s_coverage (const ff_terrain_t *t, s_surface_fn *surface, int count, double separation, int *beyond)
{
    ff_rng_t rng = {20050601};
    double worst = 0;
    *beyond = 0;
    for (int i = 0; i < count; i++) {
        ff_vec3 p = surface (&rng);
        double best = INFINITY;
        for (size_t j = 0; j < t->count; j++)
            best = fmin (best, ff_v3_dist2 (p, ff_terrain_point (t, j)));
        worst = fmax (worst, sqrt (best) / separation);
        *beyond += sqrt (best) > separation;
    }
    return worst;
}

//  The least distance between two samples whose normals are within 120
//  degrees of each other, in units of S (the spacing ff_mesh.h promises).
static double
s_spacing (const ff_terrain_t *t, double separation)
{
    double least = INFINITY;
    for (size_t i = 0; i < t->count; i++)
        for (size_t j = i + 1; j < t->count; j++) {
            double cosine = ff_v3_dot (ff_terrain_normal (t, i), ff_terrain_normal (t, j));
            if (cosine > -0.5)
                least =
                    fmin (least, ff_v3_dist2 (ff_terrain_point (t, i), ff_terrain_point (t, j)));
        }
    return sqrt (least) / separation;
}

//  Checks coverage and spacing against the guarantees, and that points
//  beyond S (allowed, up to the guarantee) stay rare: docs/mesh-import.md
//  measures 0.005%; a coarser candidate lattice would show here first.
static void
s_check_cover_and_space (const ff_terrain_t *t, s_surface_fn *surface, double separation)
{
    int points = ff_test_quick () ? 1500 : 20000, beyond;
    double coverage = s_coverage (t, surface, points, separation, &beyond);
    FF_CHECK_MSG (coverage <= FF_MESH_COVERAGE, "a surface point is %.4f S from every sample",
                  coverage);
    FF_CHECK_MSG (beyond <= points / 100, "%d of %d surface points are farther than S", beyond,
                  points);
    double spacing = s_spacing (t, separation);
    FF_CHECK_MSG (spacing >= 1 - 1e-9, "two samples are only %.9f S apart", spacing);
}

//  Checks coverage, spacing and count for a surface of the given area.
static void
s_check_sampling (const ff_terrain_t *t, s_surface_fn *surface, double area, double separation)
{
    s_check_cover_and_space (t, surface, separation);
    //  The count, against the density ff_mesh.h states: small meshes run a
    //  few percent over it, from the extra samples along their borders.
    double expected = FF_MESH_DENSITY * area / (separation * separation);
    FF_CHECK_MSG (t->count >= 0.90 * expected && t->count <= 1.15 * expected,
                  "%zu samples where about %.0f were expected", t->count, expected);
}

static void
s_check_unit_normals (const ff_terrain_t *t)
{
    for (size_t i = 0; i < t->count; i++)
        FF_CHECK_NEAR (ff_v3_len (ff_terrain_normal (t, i)), 1, 1e-6);
}

//  -------------------------------------------------------------------------
//  Surfaces of the test meshes

static ff_vec3
s_plane_point (ff_rng_t *rng)
{
    return ff_v3 (ff_rng_range (rng, 0, 10), 0, ff_rng_range (rng, 0, 10));
}

//  A point on the surface of the cube of side 4 centred on (0, 2, 0).
static ff_vec3
s_cube_point (ff_rng_t *rng)
{
    int face = (int) (ff_rng_uniform (rng) * 6);
    double u = ff_rng_range (rng, -2, 2), v = ff_rng_range (rng, -2, 2);
    double side = face % 2 ? 2 : -2;
    switch (face / 2) {
        case 0:
            return ff_v3 (side, 2 + u, v);
        case 1:
            return ff_v3 (u, 2 + side, v);
        default:
            return ff_v3 (u, 2 + v, side);
    }
}

static double
s_height (double x, double z)
{
    return 0.3 * sin (x) * cos (z);
}

//  A point of the bumpy heightfield as meshed: the height interpolated on
//  the triangle of its cell that the point falls in.
static ff_vec3
s_bumps_point (ff_rng_t *rng)
{
    double x = ff_rng_range (rng, 0, 6), z = ff_rng_range (rng, 0, 6);
    double i = floor (x), j = floor (z);
    i = i > 5 ? 5 : i;
    j = j > 5 ? 5 : j;
    double u = x - i, v = z - j;
    //  Every cell of winding_mixed.obj is split on the diagonal from (i, j)
    //  to (i + 1, j + 1).
    double h00 = s_height (i, j), h11 = s_height (i + 1, j + 1);
    double h = v > u ? h00 + (s_height (i, j + 1) - h00) * (v - u) + (h11 - h00) * u
                     : h00 + (s_height (i + 1, j) - h00) * (u - v) + (h11 - h00) * v;
    return ff_v3 (x, h, z);
}

static ff_vec3
s_tilted_point (ff_rng_t *rng)
{
    double x = ff_rng_range (rng, -3, 3), w = ff_rng_range (rng, -3, 3);
    return ff_v3 (x, w * sin (30 * FF_DEG), w * cos (30 * FF_DEG));
}

//  A point of the sliver of test_mesh_long_slivers_stay_bounded.
static ff_vec3
s_sliver_point (ff_rng_t *rng)
{
    double x = ff_rng_range (rng, 0, 1000);
    return ff_v3 (x, 0, ff_rng_uniform (rng) * 0.001 * (x < 500 ? x : 1000 - x) / 500);
}

//  -------------------------------------------------------------------------

void
test_mesh_plane_is_covered_and_spaced (void)
{
    ff_err_t err;
    ff_terrain_t *t = s_import ("meshes/plane_2tri.obj", S_SEPARATION, &err);
    FF_CHECK_MSG (t, "%s", err.message);
    s_check_sampling (t, s_plane_point, 100, S_SEPARATION);
    s_check_unit_normals (t);
    for (size_t i = 0; i < t->count; i++) {
        ff_vec3 p = ff_terrain_point (t, i), n = ff_terrain_normal (t, i);
        FF_CHECK (p.y == 0 && p.x >= 0 && p.x <= 10 && p.z >= 0 && p.z <= 10);
        FF_CHECK (n.x == 0 && n.y == 1 && n.z == 0);
    }
    ff_terrain_destroy (&t);
}

//  The thesis' two risks: too few points where triangles are large, too many
//  where the mesh is dense. The count follows the area, not the vertices.
void
test_mesh_samples_follow_area_not_vertices (void)
{
    ff_err_t err;
    ff_terrain_t *coarse = s_import ("meshes/plane_2tri.obj", S_SEPARATION, &err);
    FF_CHECK_MSG (coarse, "%s", err.message);
    ff_terrain_t *fine = s_import ("meshes/plane_fine.obj", S_SEPARATION, &err);
    FF_CHECK_MSG (fine, "%s", err.message);
    s_check_sampling (fine, s_plane_point, 100, S_SEPARATION);
    double ratio = (double) fine->count / (double) coarse->count;
    FF_CHECK_MSG (ratio > 0.95 && ratio < 1.05, "4 vertices gave %zu samples, 384 gave %zu",
                  coarse->count, fine->count);
    FF_CHECK (coarse->count > 50 * 4); //  points added inside the two big triangles
    ff_terrain_destroy (&coarse);
    ff_terrain_destroy (&fine);

    //  At a separation of 2, far fewer samples than the 81 distinct vertices
    //  (384 as written): extraneous vertices are dropped.
    fine = s_import ("meshes/plane_fine.obj", 2, &err);
    FF_CHECK_MSG (fine, "%s", err.message);
    FF_CHECK_MSG (fine->count < 40, "%zu samples at separation 2", fine->count);
    s_check_cover_and_space (fine, s_plane_point, 2);
    ff_terrain_destroy (&fine);
}

//  Every facet of cube_inward.stl is wound inward and says so in its
//  stored normal: orientation must come from the closed shape alone.
void
test_mesh_closed_cube_faces_outward (void)
{
    ff_err_t err;
    ff_terrain_t *t = s_import ("meshes/cube_inward.stl", S_SEPARATION, &err);
    FF_CHECK_MSG (t, "%s", err.message);
    s_check_sampling (t, s_cube_point, 96, S_SEPARATION);
    s_check_unit_normals (t);
    for (size_t i = 0; i < t->count; i++) {
        ff_vec3 d = ff_v3_sub (ff_terrain_point (t, i), ff_v3 (0, 2, 0));
        ff_vec3 n = ff_terrain_normal (t, i);
        //  On the surface; the normal is the face's own (faces meet at 90
        //  degrees, beyond the default crease), pointing away from the centre.
        double ax = fabs (d.x), ay = fabs (d.y), az = fabs (d.z);
        double m = fmax (ax, fmax (ay, az));
        FF_CHECK_NEAR (m, 2, 1e-5);
        ff_vec3 face = ax == m   ? ff_v3 (d.x > 0 ? 1 : -1, 0, 0)
                       : ay == m ? ff_v3 (0, d.y > 0 ? 1 : -1, 0)
                                 : ff_v3 (0, 0, d.z > 0 ? 1 : -1);
        FF_CHECK_MSG (ff_v3_dot (n, face) > 0.999999,
                      "sample %zu at (%g %g %g): normal (%g %g "
                      "%g)",
                      i, d.x, d.y + 2, d.z, n.x, n.y, n.z);
    }
    ff_terrain_destroy (&t);
}

//  A shell with a hole is not a terrain to face up: cube_holed.obj is the
//  cube wound inward with one small triangle missing from its top, so the
//  rest's mean normal points down; it must still face outward.
void
test_mesh_shell_with_a_hole_faces_outward (void)
{
    ff_mesh_options_t options = {.separation = S_SEPARATION};
    ff_terrain_t *t = s_import_ok ("meshes/cube_holed.obj", &options);
    FF_CHECK (t->count > 200);
    for (size_t i = 0; i < t->count; i++) {
        ff_vec3 d = ff_v3_sub (ff_terrain_point (t, i), ff_v3 (0, 2, 0));
        FF_CHECK_MSG (ff_v3_dot (ff_terrain_normal (t, i), d) > 0, "sample %zu faces inward", i);
    }
    ff_terrain_destroy (&t);
}

//  With the crease at 180 degrees the cube is smoothed all over: normals
//  lean toward the corners, and still point outward.
void
test_mesh_crease_angle_controls_smoothing (void)
{
    ff_mesh_options_t options = {.separation = S_SEPARATION, .crease_angle = 180};
    ff_terrain_t *t = s_import_ok ("meshes/cube_inward.stl", &options);
    size_t leaning = 0;
    for (size_t i = 0; i < t->count; i++) {
        ff_vec3 d = ff_v3_sub (ff_terrain_point (t, i), ff_v3 (0, 2, 0));
        ff_vec3 n = ff_terrain_normal (t, i);
        FF_CHECK (ff_v3_dot (n, d) > 0);
        if (fmax (fabs (n.x), fmax (fabs (n.y), fabs (n.z))) < 0.99)
            leaning++;
    }
    FF_CHECK_MSG (leaning > t->count / 2, "only %zu of %zu normals lean", leaning, t->count);
    ff_terrain_destroy (&t);
}

//  Half the faces of winding_mixed.obj are wound downward, some are quads:
//  after import every normal points up and follows the bumps.
void
test_mesh_inconsistent_winding_is_made_consistent (void)
{
    ff_mesh_options_t options = {.separation = S_SEPARATION};
    ff_terrain_t *t = s_import_ok ("meshes/winding_mixed.obj", &options);
    s_check_unit_normals (t);
    for (size_t i = 0; i < t->count; i++) {
        ff_vec3 p = ff_terrain_point (t, i), n = ff_terrain_normal (t, i);
        //  The smooth surface's own normal: (-dh/dx, 1, -dh/dz), normalised.
        ff_vec3 exact =
            ff_v3_normalize (ff_v3 (-0.3 * cos (p.x) * cos (p.z), 1, 0.3 * sin (p.x) * sin (p.z)));
        FF_CHECK_MSG (ff_v3_dot (n, exact) > 0.95, "sample %zu at (%g %g %g): normal (%g %g %g)", i,
                      p.x, p.y, p.z, n.x, n.y, n.z);
    }
    //  The bumps add about 2% to the area of the 6 x 6 square.
    s_check_sampling (t, s_bumps_point, 36 * 1.02, S_SEPARATION);
    ff_terrain_destroy (&t);

    //  The same surface ordered to face down faces down.
    options.up = ff_v3 (0, -3, 0);
    t = s_import_ok ("meshes/winding_mixed.obj", &options);
    for (size_t i = 0; i < t->count; i++)
        FF_CHECK (ff_terrain_normal (t, i).y < -0.9);
    ff_terrain_destroy (&t);
}

//  A PLY hill of quads wound downward: open, so it is turned to face up.
void
test_mesh_ply_hill_faces_up (void)
{
    ff_mesh_options_t options = {.separation = S_SEPARATION};
    ff_terrain_t *t = s_import_ok ("meshes/hill_down.ply", &options);
    FF_CHECK (t->count > 100);
    s_check_unit_normals (t);
    for (size_t i = 0; i < t->count; i++) {
        ff_vec3 p = ff_terrain_point (t, i), n = ff_terrain_normal (t, i);
        FF_CHECK (n.y > 0.5);
        //  On the hill's flanks the normal leans away from the summit.
        if (hypot (p.x, p.z) > 2)
            FF_CHECK (n.x * p.x + n.z * p.z > 0);
    }
    FF_CHECK (s_spacing (t, S_SEPARATION) >= 1 - 1e-9);
    ff_terrain_destroy (&t);
}

void
test_mesh_gltf_tilted_quad (void)
{
    ff_mesh_options_t options = {.separation = S_SEPARATION};
    ff_terrain_t *t = s_import_ok ("meshes/quad_tilted.gltf", &options);
    ff_vec3 plane = ff_v3 (0, cos (30 * FF_DEG), -sin (30 * FF_DEG));
    for (size_t i = 0; i < t->count; i++) {
        FF_CHECK_NEAR (ff_v3_dot (ff_terrain_point (t, i), plane), 0, 1e-6);
        FF_CHECK (ff_v3_dot (ff_terrain_normal (t, i), plane) > 1 - 1e-6);
    }
    s_check_sampling (t, s_tilted_point, 36, S_SEPARATION);
    ff_terrain_destroy (&t);
}

//  quad_nodes.gltf holds one 4 x 4 quad and two nodes using it: one as is,
//  one under a parent moving it to (100, 5, -20) and a child turning it 30
//  degrees about z and doubling it. Every sample must lie on one of the
//  two instances in world space.
void
test_mesh_gltf_nodes_place_samples_in_world_space (void)
{
    ff_mesh_options_t options = {.separation = S_SEPARATION};
    ff_terrain_t *t = s_import_ok ("meshes/quad_nodes.gltf", &options);
    ff_vec3 offset = ff_v3 (100, 5, -20), axis = ff_v3 (0, 0, 1);
    ff_vec3 turned_up = ff_v3_rotate (ff_v3 (0, 1, 0), axis, 30 * FF_DEG);
    size_t plain = 0, moved = 0;
    for (size_t i = 0; i < t->count; i++) {
        ff_vec3 p = ff_terrain_point (t, i), n = ff_terrain_normal (t, i);
        if (p.x < 50) {
            FF_CHECK (p.y == 0 && fabs (p.x) <= 2 && fabs (p.z) <= 2);
            FF_CHECK (n.y == 1);
            plain++;
            continue;
        }
        //  Back to the mesh's own space: undo the move, the turn, the scale.
        ff_vec3 local = ff_v3_scale (ff_v3_rotate (ff_v3_sub (p, offset), axis, -30 * FF_DEG), 0.5);
        FF_CHECK_NEAR (local.y, 0, 1e-5);
        FF_CHECK (fabs (local.x) <= 2 + 1e-5 && fabs (local.z) <= 2 + 1e-5);
        FF_CHECK (ff_v3_dot (n, turned_up) > 1 - 1e-6);
        moved++;
    }
    //  Areas 16 and 64.
    FF_CHECK_MSG (plain > 40 && moved > 3.5 * plain && moved < 4.5 * plain,
                  "%zu samples on the plain quad, %zu on the moved one", plain, moved);
    FF_CHECK (s_spacing (t, S_SEPARATION) >= 1 - 1e-9);
    ff_terrain_destroy (&t);
}

//  Binary glTF and Collada: the GLB holds the same floats as the .gltf and
//  must give the same samples; the Collada quad lies where its node moved it.
void
test_mesh_glb_and_collada (void)
{
    ff_mesh_options_t options = {.separation = S_SEPARATION};
    ff_terrain_t *text = s_import_ok ("meshes/quad_tilted.gltf", &options);
    ff_terrain_t *binary = s_import_ok ("meshes/quad_tilted.glb", &options);
    FF_CHECK (text->count == binary->count && text->count > 80);
    FF_CHECK (memcmp (text->xyz, binary->xyz, text->count * 3 * sizeof (float)) == 0);
    FF_CHECK (memcmp (text->nrm, binary->nrm, text->count * 3 * sizeof (float)) == 0);
    ff_terrain_destroy (&text);
    ff_terrain_destroy (&binary);

    ff_terrain_t *t = s_import_ok ("meshes/quad_moved.dae", &options);
    FF_CHECK (t->count > 40);
    for (size_t i = 0; i < t->count; i++) {
        ff_vec3 p = ff_terrain_point (t, i), n = ff_terrain_normal (t, i);
        FF_CHECK_MSG (p.y == 3 && fabs (p.x - 10) <= 2 && fabs (p.z + 5) <= 2, "(%g %g %g)", p.x,
                      p.y, p.z);
        FF_CHECK (n.x == 0 && n.y == 1 && n.z == 0); //  wound down in the file, faces up
    }
    ff_terrain_destroy (&t);
}

//  A closed slab thinner than S: its top and its underside are both
//  sampled in full, since samples facing more than 120 degrees apart do not
//  exclude each other. (Near the rim a side sample may cover the top: it
//  faces 90 degrees away, so it counts.)
void
test_mesh_thin_sheet_keeps_both_faces (void)
{
    ff_mesh_options_t options = {.separation = S_SEPARATION};
    ff_terrain_t *t = s_import_ok ("meshes/slab.obj", &options);
    ff_terrain_t *top = ff_terrain_new (0);
    size_t up = 0, under = 0;
    ff_err_t err;
    for (size_t i = 0; i < t->count; i++) {
        ff_vec3 n = ff_terrain_normal (t, i);
        if (n.y > -0.5)
            FF_CHECK (ff_terrain_append (top, ff_terrain_point (t, i), n, &err) == 0);
        up += n.y > 0.999;
        under += n.y < -0.999;
    }
    //  Without the underside, the top (y = 0.1, 4 x 4) is covered as a
    //  plane would be.
    double worst = 0;
    ff_rng_t rng = {7};
    for (int i = 0; i < (ff_test_quick () ? 500 : 5000); i++) {
        ff_vec3 p = ff_v3 (ff_rng_range (&rng, -2, 2), 0.1, ff_rng_range (&rng, -2, 2));
        double best = INFINITY;
        for (size_t j = 0; j < top->count; j++)
            best = fmin (best, ff_v3_dist2 (p, ff_terrain_point (top, j)));
        worst = fmax (worst, sqrt (best) / S_SEPARATION);
    }
    FF_CHECK_MSG (worst <= FF_MESH_COVERAGE, "the top is %.3f S from its samples", worst);
    FF_CHECK_MSG (up > 35 && under + 5 > up && up + 5 > under, "%zu on top, %zu under", up, under);
    FF_CHECK (s_spacing (t, S_SEPARATION) >= 1 - 1e-9);
    ff_terrain_destroy (&top);
    ff_terrain_destroy (&t);
}

//  -------------------------------------------------------------------------
//  Determinism

static bool
s_same_terrain (const ff_terrain_t *a, const ff_terrain_t *b)
{
    return a->count == b->count && memcmp (a->xyz, b->xyz, a->count * 3 * sizeof (float)) == 0
           && memcmp (a->nrm, b->nrm, a->count * 3 * sizeof (float)) == 0;
}

static void
s_count_progress (void *arg, double fraction)
{
    (void) fraction;
    (*(int *) arg)++;
}

void
test_mesh_import_is_deterministic (void)
{
    static const char *names[] = {"meshes/winding_mixed.obj", "meshes/cube_inward.stl",
                                  "meshes/quad_nodes.gltf"};
    for (size_t i = 0; i < 3; i++) {
        int calls = 0;
        ff_mesh_options_t plain = {.separation = 0.3};
        ff_mesh_options_t watched = {
            .separation = 0.3, .progress = s_count_progress, .progress_arg = &calls};
        ff_terrain_t *a = s_import_ok (names[i], &plain);
        ff_terrain_t *b = s_import_ok (names[i], &watched);
        FF_CHECK_MSG (s_same_terrain (a, b), "%s: two imports differ", names[i]);
        FF_CHECK (calls >= 2);
        char id_a[FF_TERRAIN_ID_HEX], id_b[FF_TERRAIN_ID_HEX];
        ff_terrain_id_hex (a, id_a);
        ff_terrain_id_hex (b, id_b);
        FF_CHECK_STR (id_a, id_b);
        ff_terrain_destroy (&a);
        ff_terrain_destroy (&b);
    }
}

//  The content ids of four imports, recorded when the method was last
//  changed on purpose: the same on every machine, compiler and flag set
//  (-O0, -O2, -O3 -march=native, ASan checked). A change here is a change
//  of every imported terrain's id: make it knowingly.
void
test_mesh_import_matches_its_golden_ids (void)
{
    static const char *golden[][2] = {
        {"meshes/winding_mixed.obj",
         "521fb647b1d50e984285591942aab2bef85141f971a73171cd227c085cff17d3"},
        {"meshes/cube_inward.stl",
         "5b8d7ce053f4fba0a78c408e35d89f95f5cf763cfa5239228f70947fe8f3317d"},
        {"meshes/quad_nodes.gltf",
         "3214b7a16e7cb6d516666febac4e3826b13ed59e9988a9f7008a3a5d1bf8638a"},
        {"meshes/hill_down.ply",
         "5440815e73d01cfe5718bf32cd3c20314b6030589a2d078522909178ef5c7338"},
    };
    for (size_t i = 0; i < sizeof golden / sizeof golden[0]; i++) {
        ff_mesh_options_t options = {.separation = 0.3};
        ff_terrain_t *t = s_import_ok (golden[i][0], &options);
        char id[FF_TERRAIN_ID_HEX];
        ff_terrain_id_hex (t, id);
        FF_CHECK_MSG (strcmp (id, golden[i][1]) == 0, "%s: id %s", golden[i][0], id);
        ff_terrain_destroy (&t);
    }
}

typedef struct
{
    const char *name;
    ff_terrain_t *terrain;
} s_job_t;

static void *
s_import_job (void *arg)
{
    s_job_t *job = arg;
    ff_mesh_options_t options = {.separation = 0.3};
    job->terrain = ff_mesh_import (ff_test_data (job->name), &options, NULL);
    return NULL;
}

//  Threads importing at once (good files and bad, so assimp's error string
//  is in play) get what one thread alone gets.
void
test_mesh_import_from_threads_at_once (void)
{
    static const char *names[] = {"meshes/winding_mixed.obj", "meshes/broken.gltf",
                                  "meshes/cube_inward.stl",   "meshes/broken.dae",
                                  "meshes/hill_down.ply",     "meshes/quad_tilted.gltf"};
    enum
    {
        JOBS = 6
    };
    s_job_t jobs[JOBS];
    pthread_t threads[JOBS];
    for (int i = 0; i < JOBS; i++) {
        jobs[i].name = names[i];
        FF_CHECK (pthread_create (&threads[i], NULL, s_import_job, &jobs[i]) == 0);
    }
    for (int i = 0; i < JOBS; i++)
        pthread_join (threads[i], NULL);
    for (int i = 0; i < JOBS; i++) {
        s_job_t alone = {names[i], NULL};
        s_import_job (&alone);
        FF_CHECK_MSG (!alone.terrain == !jobs[i].terrain, "%s", names[i]);
        if (alone.terrain)
            FF_CHECK_MSG (s_same_terrain (alone.terrain, jobs[i].terrain), "%s", names[i]);
        ff_terrain_destroy (&alone.terrain);
        ff_terrain_destroy (&jobs[i].terrain);
    }
}

typedef struct
{
    int calls;
    double first, last;
    bool monotone, in_range;
} s_progress_log_t;

static void
s_log_progress (void *arg, double fraction)
{
    s_progress_log_t *log = arg;
    if (log->calls == 0)
        log->first = fraction;
    else if (fraction < log->last)
        log->monotone = false;
    if (!(fraction >= 0 && fraction <= 1))
        log->in_range = false;
    log->last = fraction;
    log->calls++;
}

void
test_mesh_progress_is_bounded_and_monotone (void)
{
    s_progress_log_t log = {.monotone = true, .in_range = true};
    ff_mesh_options_t options = {.separation = ff_test_quick () ? 0.1 : 0.03,
                                 .progress = s_log_progress,
                                 .progress_arg = &log};
    ff_terrain_t *t = s_import_ok ("meshes/plane_fine.obj", &options);
    FF_CHECK (log.monotone && log.in_range);
    FF_CHECK (log.first == 0 && log.last == 1);
    FF_CHECK_MSG (log.calls >= 20 && log.calls <= 105, "%d progress calls", log.calls);
    ff_terrain_destroy (&t);

    //  A failed import does not claim to have finished.
    log = (s_progress_log_t){.monotone = true, .in_range = true};
    options.max_points = 10;
    ff_err_t err;
    FF_CHECK (!ff_mesh_import (ff_test_data ("meshes/plane_fine.obj"), &options, &err));
    FF_CHECK (log.calls == 0 || log.last < 1);
}

//  -------------------------------------------------------------------------
//  Errors

typedef struct
{
    const char *name;
    ff_status_t code;
    const char *expect;
} s_bad_file_t;

void
test_mesh_bad_files_are_named (void)
{
    static const s_bad_file_t cases[] = {
        {"meshes/no-such-file.obj", FF_EIO, "cannot open: No such file or directory"},
        {"meshes", FF_EIO, "not a regular file"},
        {"meshes/broken.gltf", FF_EINVAL, "not a mesh assimp can read: "},
        {"meshes/broken.dae", FF_EINVAL, "not a mesh assimp can read: "},
        {"meshes/shortbuf.gltf", FF_EINVAL, "not a mesh assimp can read: "},
        {"meshes/badindex.ply", FF_EINVAL, "not a mesh assimp can read: "},
        {"meshes/empty.obj", FF_EINVAL, "not a mesh assimp can read: "},
        {"meshes/lines_points.obj", FF_EINVAL, "holds no triangles (points and lines are ignored)"},
        {"meshes/degenerate.obj", FF_EINVAL, "holds no triangles of non-zero area"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        ff_err_t err;
        ff_terrain_t *t = s_import (cases[i].name, S_SEPARATION, &err);
        FF_CHECK_MSG (!t, "%s was accepted", cases[i].name);
        FF_CHECK_INT (err.code, cases[i].code);
        FF_CHECK_CONTAINS (err.message, ff_test_data (cases[i].name));
        FF_CHECK_CONTAINS (err.message, cases[i].expect);
    }
    //  assimp's own reason comes after ours (its wording is its own).
    ff_err_t err;
    FF_CHECK (!s_import ("meshes/badindex.ply", S_SEPARATION, &err));
    FF_CHECK_CONTAINS (err.message, "out of range");
    FF_CHECK (!s_import ("meshes/empty.obj", S_SEPARATION, &err));
    FF_CHECK_MSG (strlen (strstr (err.message, "can read: ")) > strlen ("can read: ") + 5, "%s",
                  err.message);
    //  A PLY header that never ends sends assimp 5.2 into an endless loop;
    //  it must be refused first, whatever the file is called.
    static const char *unended[][2] = {
        {"unended.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n0 0 0\n"},
        {"unended.dat", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n0 0 0\n"},
        {"joined.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float xend_header\n0\n"},
        {"tiny.ply", "p"},
    };
    for (int i = 0; i < 4; i++) {
        const char *path = ff_test_path (unended[i][0]);
        s_write_file (path, unended[i][1]);
        FF_CHECK (!s_import_path (path, &err));
        FF_CHECK_INT (err.code, FF_EINVAL);
        FF_CHECK_CONTAINS (err.message, path);
        FF_CHECK_CONTAINS (err.message, "no end_header line");
    }
    //  Random bytes under a mesh's name.
    const char *junk = ff_test_path ("junk.stl");
    FILE *file = fopen (junk, "wb");
    FF_CHECK (file);
    ff_rng_t rng = {99};
    for (int i = 0; i < 3000; i++)
        fputc ((int) (ff_rng_next (&rng) & 0xff), file);
    fclose (file);
    ff_mesh_options_t options = {.separation = S_SEPARATION};
    FF_CHECK (!ff_mesh_import (junk, &options, &err));
    FF_CHECK_INT (err.code, FF_EINVAL);
    FF_CHECK_CONTAINS (err.message, junk);
}

void
test_mesh_bad_options_are_refused (void)
{
    static const double separations[] = {0, -0.5, NAN, INFINITY, -INFINITY};
    const char *plane = ff_test_data ("meshes/plane_2tri.obj");
    ff_err_t err;
    for (size_t i = 0; i < sizeof separations / sizeof separations[0]; i++) {
        ff_mesh_options_t options = {.separation = separations[i]};
        FF_CHECK (!ff_mesh_import (plane, &options, &err));
        FF_CHECK_INT (err.code, FF_EINVAL);
        FF_CHECK_CONTAINS (err.message, "separation");
        FF_CHECK_CONTAINS (err.message, plane);
    }
    ff_mesh_options_t options = {.separation = 1, .up = ff_v3 (0, NAN, 0)};
    FF_CHECK (!ff_mesh_import (plane, &options, &err));
    FF_CHECK_CONTAINS (err.message, "up");
    options = (ff_mesh_options_t){.separation = 1, .crease_angle = 181};
    FF_CHECK (!ff_mesh_import (plane, &options, &err));
    FF_CHECK_CONTAINS (err.message, "crease_angle 181");
    options.crease_angle = -10;
    FF_CHECK (!ff_mesh_import (plane, &options, &err));
    FF_CHECK_CONTAINS (err.message, "crease_angle");
    options = (ff_mesh_options_t){.separation = 1};
    FF_CHECK (!ff_mesh_import (NULL, &options, &err));
    FF_CHECK_INT (err.code, FF_EINVAL);
    FF_CHECK (!ff_mesh_import (plane, NULL, &err));
    FF_CHECK_INT (err.code, FF_EINVAL);
    FF_CHECK (!ff_mesh_import (plane, NULL, NULL)); //  err may be NULL
}

void
test_mesh_limits_are_checked_before_sampling (void)
{
    ff_err_t err;
    //  The estimate: about 0.7 x 100 / 0.25 = 280 samples.
    ff_mesh_options_t options = {.separation = S_SEPARATION, .max_points = 100};
    FF_CHECK (!ff_mesh_import (ff_test_data ("meshes/plane_2tri.obj"), &options, &err));
    FF_CHECK_INT (err.code, FF_ELIMIT);
    FF_CHECK_CONTAINS (err.message, "needs about 280 samples, more than the max_points limit "
                                    "of 100");
    //  Triangles are counted (over instances) before anything is kept.
    options = (ff_mesh_options_t){.separation = S_SEPARATION, .max_triangles = 127};
    FF_CHECK (!ff_mesh_import (ff_test_data ("meshes/plane_fine.obj"), &options, &err));
    FF_CHECK_INT (err.code, FF_ELIMIT);
    FF_CHECK_CONTAINS (err.message, "more than 127 triangles (the max_triangles limit)");
    options.max_triangles = 128;
    ff_terrain_t *t = ff_mesh_import (ff_test_data ("meshes/plane_fine.obj"), &options, &err);
    FF_CHECK_MSG (t, "%s", err.message);
    ff_terrain_destroy (&t);
    options = (ff_mesh_options_t){.separation = S_SEPARATION, .max_triangles = 3};
    FF_CHECK (!ff_mesh_import (ff_test_data ("meshes/quad_nodes.gltf"), &options, &err));
    FF_CHECK_CONTAINS (err.message, "more than 3 triangles");
}

//  A sliver 1000 long and 0.001 wide has almost no area, so the area
//  estimate is low; the candidate count and the terrain's own limit still
//  bound the work.
void
test_mesh_long_slivers_stay_bounded (void)
{
    const char *path = ff_test_path ("sliver.obj");
    s_write_file (path, "v 0 0 0\nv 1000 0 0\nv 500 0 0.001\nf 1 3 2\n");
    ff_err_t err;
    ff_mesh_options_t options = {.separation = 0.01, .max_points = 5000};
    FF_CHECK (!ff_mesh_import (path, &options, &err));
    FF_CHECK_INT (err.code, FF_ELIMIT);
    FF_CHECK_CONTAINS (err.message, "candidate points");
    FF_CHECK_CONTAINS (err.message, "max_points limit of 5000");
    //  Past the candidate check, the sampling stops at the limit.
    options.max_points = 20000;
    FF_CHECK (!ff_mesh_import (path, &options, &err));
    FF_CHECK_INT (err.code, FF_ELIMIT);
    FF_CHECK_CONTAINS (err.message, "more than 20000 samples");
    //  With room, the sliver is covered from end to end.
    options = (ff_mesh_options_t){.separation = 1};
    ff_terrain_t *t = ff_mesh_import (path, &options, &err);
    FF_CHECK_MSG (t, "%s", err.message);
    FF_CHECK_MSG (t->count >= 700 && t->count <= 1001, "%zu samples", t->count);
    s_check_cover_and_space (t, s_sliver_point, 1);
    ff_terrain_destroy (&t);
}
