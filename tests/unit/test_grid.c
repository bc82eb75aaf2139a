/*  test_grid.c - the grid against a brute-force scan of every sample.

    Each query kind is checked on clouds of every awkward shape: uniform,
    clustered, thin, sparse, huge extents, duplicates, a heightfield. Snap
    queries also start from cells in all 26 neighbour directions around
    samples, at several distances: the thesis' +Z neighbour bug must be
    impossible here, in every direction.
*/
#include "ff_test.h"
#include "ff_grid.h"

#include <pthread.h>

//  -------------------------------------------------------------------------
//  Brute force, written from the query contracts in ff_grid.h

static double
s_d2 (const float *q, ff_vec3 p)
{
    double dx = q[0] - p.x, dy = q[1] - p.y, dz = q[2] - p.z;
    return dx * dx + dy * dy + dz * dz;
}

static long
s_brute_snap (const ff_terrain_t *t, ff_vec3 p)
{
    long best = -1;
    double best_d2 = INFINITY;
    for (size_t i = 0; i < t->count; i++) {
        double d2 = s_d2 (t->xyz + 3 * i, p);
        if (d2 < best_d2) {
            best_d2 = d2;
            best = (long) i;
        }
    }
    return best;
}

//  -1: no foothold, -2: invalid (dir parallel to the normal)
static long
s_brute_next (const ff_terrain_t *t, ff_vec3 from, ff_vec3 dir, double length, double reach,
              double max_angle)
{
    long s = s_brute_snap (t, from);
    ff_vec3 n = ff_v3_normalize (ff_terrain_normal (t, (size_t) s));
    ff_vec3 sn = ff_terrain_normal (t, (size_t) s);
    double dir_length = ff_v3_len (dir);
    ff_vec3 tangent = ff_v3_reject (ff_v3_scale (dir, 1.0 / dir_length), n);
    double tangent_length = ff_v3_len (tangent);
    if (!(tangent_length > 1e-9))
        return -2;
    ff_vec3 ideal = ff_v3_madd (from, tangent, length / tangent_length);
    double cos_min = cos (max_angle * FF_DEG);
    long best = -1;
    double best_d2 = INFINITY;
    for (size_t i = 0; i < t->count; i++) {
        const float *q = t->xyz + 3 * i;
        if (s_d2 (q, from) > reach * reach)
            continue;
        const float *m = t->nrm + 3 * i;
        if (max_angle < 180 && m[0] * sn.x + m[1] * sn.y + m[2] * sn.z < cos_min)
            continue;
        double d2 = s_d2 (q, ideal);
        if (d2 < best_d2) {
            best_d2 = d2;
            best = (long) i;
        }
    }
    return best;
}

static ff_vec3
s_brute_normal (const ff_terrain_t *t, ff_vec3 p, double h)
{
    long s = s_brute_snap (t, p);
    ff_vec3 centre = ff_terrain_point (t, (size_t) s), own = ff_terrain_normal (t, (size_t) s);
    ff_vec3 sum = ff_v3 (0, 0, 0);
    for (size_t i = 0; i < t->count; i++) {
        double d2 = ff_v3_dist2 (ff_terrain_point (t, i), centre);
        ff_vec3 normal = ff_terrain_normal (t, i);
        if (d2 >= h * h || ff_v3_dot (normal, own) <= 0)
            continue;
        double w = 1 - d2 / (h * h);
        sum = ff_v3_madd (sum, normal, w * w);
    }
    ff_vec3 blended = ff_v3_normalize (sum);
    return ff_v3_len2 (blended) > 0.5 ? blended : own;
}

//  -------------------------------------------------------------------------
//  Clouds

typedef enum
{
    CLOUD_UNIFORM,
    CLOUD_CLUSTERED,
    CLOUD_THIN,
    CLOUD_LINE,
    CLOUD_SPARSE,
    CLOUD_HUGE,
    CLOUD_DUPLICATES,
    CLOUD_HEIGHTFIELD,
    CLOUD_COUNT
} s_cloud_t;

static const char *s_cloud_names[] = {"uniform", "clustered", "thin",       "line",
                                      "sparse",  "huge",      "duplicates", "heightfield"};

static ff_vec3
s_random_normal (ff_rng_t *rng)
{
    ff_vec3 n;
    do
        n = ff_v3 (ff_rng_gauss (rng), ff_rng_gauss (rng), ff_rng_gauss (rng));
    while (ff_v3_len (n) < 1e-3);
    return n;
}

static ff_terrain_t *
s_make_cloud (s_cloud_t kind, size_t count, uint64_t seed)
{
    ff_rng_t rng = {seed};
    ff_terrain_t *t = ff_terrain_new (0);
    ff_vec3 centres[20];
    for (int c = 0; c < 20; c++)
        centres[c] = ff_v3 (ff_rng_range (&rng, -100, 100), ff_rng_range (&rng, -100, 100),
                            ff_rng_range (&rng, -100, 100));
    ff_vec3 places[10];
    for (int c = 0; c < 10; c++)
        places[c] = ff_v3 (ff_rng_range (&rng, -1, 1), ff_rng_range (&rng, -1, 1),
                           ff_rng_range (&rng, -1, 1));
    for (size_t i = 0; i < count; i++) {
        ff_vec3 p;
        ff_vec3 n = s_random_normal (&rng);
        switch (kind) {
            case CLOUD_UNIFORM:
                p = ff_v3 (ff_rng_range (&rng, -10, 10), ff_rng_range (&rng, -10, 10),
                           ff_rng_range (&rng, -10, 10));
                break;
            case CLOUD_CLUSTERED: {
                ff_vec3 c = centres[ff_rng_next (&rng) % 20];
                p = ff_v3_add (c, ff_v3 (ff_rng_gauss (&rng) * 0.3, ff_rng_gauss (&rng) * 0.3,
                                         ff_rng_gauss (&rng) * 0.3));
                break;
            }
            case CLOUD_THIN:
                p = ff_v3 (ff_rng_range (&rng, -30, 30), 0, ff_rng_range (&rng, -30, 30));
                n = ff_v3 (0, 1, 0);
                break;
            case CLOUD_LINE:
                p = ff_v3 (ff_rng_range (&rng, -1000, 1000), 2, -7);
                break;
            case CLOUD_SPARSE:
                p = ff_v3 (ff_rng_range (&rng, -1e6, 1e6), ff_rng_range (&rng, -1e6, 1e6),
                           ff_rng_range (&rng, -1e6, 1e6));
                break;
            case CLOUD_HUGE: {
                //  two dense clusters a continent apart, and a few strays
                double side = (i % 2) ? 9e8 : -9e8;
                if (i % 97 == 0)
                    p = ff_v3 (ff_rng_range (&rng, -9e8, 9e8), ff_rng_range (&rng, -9e8, 9e8),
                               ff_rng_range (&rng, -9e8, 9e8));
                else
                    p = ff_v3 (side + ff_rng_gauss (&rng) * 50, ff_rng_gauss (&rng) * 50,
                               -side + ff_rng_gauss (&rng) * 50);
                break;
            }
            case CLOUD_DUPLICATES:
                p = places[ff_rng_next (&rng) % 10];
                break;
            case CLOUD_HEIGHTFIELD:
            default: {
                double x = ff_rng_range (&rng, -20, 20), z = ff_rng_range (&rng, -20, 20);
                double y = sin (x * 0.5) * cos (z * 0.3) * 2;
                p = ff_v3 (x, y, z);
                n = ff_v3 (-cos (x * 0.5) * 0.5 * cos (z * 0.3) * 2, 1,
                           sin (x * 0.5) * sin (z * 0.3) * 0.3 * 2);
                break;
            }
        }
        FF_CHECK (ff_terrain_append (t, p, n, NULL) == 0);
    }
    return t;
}

static ff_terrain_t *
s_copy (const ff_terrain_t *t)
{
    ff_terrain_t *copy = ff_terrain_new (0);
    FF_CHECK (ff_terrain_reserve (copy, t->count, NULL) == 0);
    memcpy (copy->xyz, t->xyz, t->count * 12);
    memcpy (copy->nrm, t->nrm, t->count * 12);
    copy->count = t->count;
    return copy;
}

static ff_grid_t *
s_build (const ff_terrain_t *t)
{
    ff_terrain_t *copy = s_copy (t);
    ff_err_t err;
    ff_grid_t *grid = ff_grid_new (&copy, NULL, &err);
    FF_CHECK_MSG (grid, "build failed: %s", err.message);
    FF_CHECK (copy == NULL);
    return grid;
}

static void
s_check_hit (const ff_terrain_t *t, const ff_hit_t *hit, long expect, const char *what, ff_vec3 p)
{
    FF_CHECK_MSG ((long) hit->index == expect, "%s at (%.9g %.9g %.9g): grid %u, brute force %ld",
                  what, p.x, p.y, p.z, hit->index, expect);
    ff_vec3 point = ff_terrain_point (t, hit->index), normal = ff_terrain_normal (t, hit->index);
    FF_CHECK (hit->point.x == point.x && hit->point.y == point.y && hit->point.z == point.z);
    FF_CHECK (hit->normal.x == normal.x && hit->normal.y == normal.y && hit->normal.z == normal.z);
}

//  -------------------------------------------------------------------------

static size_t
s_size (size_t full)
{
    return ff_test_quick () ? full / 8 : full;
}

static ff_vec3
s_random_query (ff_rng_t *rng, const ff_grid_t *grid)
{
    ff_vec3 lo, hi;
    ff_grid_bounds (grid, &lo, &hi);
    ff_vec3 extent = ff_v3_sub (hi, lo);
    double grow = ff_rng_uniform (rng) < 0.1 ? 20.0 : 0.5;
    ff_vec3 p;
    p.x = ff_rng_range (rng, lo.x - grow * extent.x - 1, hi.x + grow * extent.x + 1);
    p.y = ff_rng_range (rng, lo.y - grow * extent.y - 1, hi.y + grow * extent.y + 1);
    p.z = ff_rng_range (rng, lo.z - grow * extent.z - 1, hi.z + grow * extent.z + 1);
    return p;
}

void
test_grid_snap_equals_brute_force (void)
{
    for (int kind = 0; kind < CLOUD_COUNT; kind++) {
        size_t count = kind == CLOUD_SPARSE ? 60 : s_size (8000);
        ff_terrain_t *t = s_make_cloud ((s_cloud_t) kind, count, 100 + kind);
        ff_grid_t *grid = s_build (t);
        ff_rng_t rng = {kind * 7 + 1};
        size_t queries = s_size (1500);
        for (size_t q = 0; q < queries; q++) {
            ff_vec3 p = s_random_query (&rng, grid);
            if (q % 5 == 0) //  on or just off a sample
                p = ff_v3_madd (ff_terrain_point (t, ff_rng_next (&rng) % t->count),
                                s_random_normal (&rng), q % 10 == 0 ? 0 : 1e-3);
            ff_hit_t hit;
            ff_err_t err;
            FF_CHECK_MSG (ff_grid_snap (grid, p, &hit, &err) == 0, "%s", err.message);
            char what[64];
            snprintf (what, sizeof what, "snap on %s", s_cloud_names[kind]);
            s_check_hit (t, &hit, s_brute_snap (t, p), what, p);
        }
        ff_grid_destroy (&grid);
        FF_CHECK (grid == NULL);
        ff_terrain_destroy (&t);
    }
}

void
test_grid_snap_from_all_26_neighbour_directions (void)
{
    for (int kind = 0; kind < CLOUD_COUNT; kind++) {
        size_t count = kind == CLOUD_SPARSE ? 60 : s_size (6000);
        ff_terrain_t *t = s_make_cloud ((s_cloud_t) kind, count, 200 + kind);
        ff_grid_t *grid = s_build (t);
        double cell = ff_grid_cell_size (grid);
        ff_rng_t rng = {kind + 11};
        static const double distances[] = {0.49, 0.51, 1.0, 1.49, 2.5, 6.0};
        size_t origins = ff_test_quick () ? 4 : 12;
        for (size_t o = 0; o < origins; o++) {
            ff_vec3 base = ff_terrain_point (t, ff_rng_next (&rng) % t->count);
            for (int dx = -1; dx <= 1; dx++)
                for (int dy = -1; dy <= 1; dy++)
                    for (int dz = -1; dz <= 1; dz++) {
                        if (!dx && !dy && !dz)
                            continue;
                        for (size_t k = 0; k < sizeof distances / sizeof distances[0]; k++) {
                            double d = distances[k] * cell;
                            ff_vec3 p = ff_v3 (base.x + dx * d, base.y + dy * d, base.z + dz * d);
                            ff_hit_t hit;
                            FF_CHECK (ff_grid_snap (grid, p, &hit, NULL) == 0);
                            char what[96];
                            snprintf (what, sizeof what, "snap on %s, direction (%d %d %d)",
                                      s_cloud_names[kind], dx, dy, dz);
                            s_check_hit (t, &hit, s_brute_snap (t, p), what, p);
                        }
                    }
        }
        ff_grid_destroy (&grid);
        ff_terrain_destroy (&t);
    }
}

void
test_grid_next_equals_brute_force (void)
{
    static const double angles[] = {30, 90, 120, 180};
    for (int kind = 0; kind < CLOUD_COUNT; kind++) {
        size_t count = kind == CLOUD_SPARSE ? 60 : s_size (6000);
        ff_terrain_t *t = s_make_cloud ((s_cloud_t) kind, count, 300 + kind);
        ff_grid_t *grid = s_build (t);
        double cell = ff_grid_cell_size (grid);
        ff_rng_t rng = {kind + 21};
        size_t queries = s_size (1200);
        size_t found = 0, missing = 0;
        for (size_t q = 0; q < queries; q++) {
            ff_vec3 from = ff_terrain_point (t, ff_rng_next (&rng) % t->count);
            if (q % 3 == 0)
                from = ff_v3_madd (from, s_random_normal (&rng), cell * 0.3);
            ff_vec3 dir = s_random_normal (&rng);
            double length = cell * ff_rng_range (&rng, 0.2, 4);
            ff_next_options_t options = {NAN, NAN};
            double reach = 1.5 * length, max_angle = 120;
            if (q % 2) {
                options.reach = reach = length * ff_rng_range (&rng, 0.3, 3);
                options.max_angle = max_angle = angles[ff_rng_next (&rng) % 4];
            }
            ff_hit_t hit;
            ff_err_t err;
            int rc = ff_grid_next (grid, from, dir, length, &options, &hit, &err);
            long expect = s_brute_next (t, from, dir, length, reach, max_angle);
            if (expect == -2) {
                FF_CHECK (rc == -1 && err.code == FF_EINVAL);
                continue;
            }
            if (expect == -1) {
                FF_CHECK_MSG (rc == -1 && err.code == FF_ENOFOOTHOLD,
                              "next on %s: grid found %u, brute force nothing", s_cloud_names[kind],
                              hit.index);
                FF_CHECK_CONTAINS (err.message, "no foothold within reach");
                missing++;
                continue;
            }
            FF_CHECK_MSG (rc == 0, "next on %s: %s (brute force found %ld)", s_cloud_names[kind],
                          err.message, expect);
            char what[64];
            snprintf (what, sizeof what, "next on %s", s_cloud_names[kind]);
            s_check_hit (t, &hit, expect, what, from);
            found++;
        }
        FF_CHECK (found > 0);
        ff_grid_destroy (&grid);
        ff_terrain_destroy (&t);
    }
}

void
test_grid_next_on_a_wall_keeps_length (void)
{
    //  A vertical wall: the step goes up it at the length asked, never into it.
    ff_terrain_t *t = ff_terrain_new (0);
    for (int i = -50; i <= 50; i++)
        for (int j = 0; j <= 100; j++)
            FF_CHECK (ff_terrain_append (t, ff_v3 (i * 0.02, j * 0.02, 0), ff_v3 (0, 0, -1), NULL)
                      == 0);
    ff_grid_t *grid = ff_grid_new (&t, NULL, NULL);
    FF_CHECK (grid);
    ff_hit_t hit;
    ff_err_t err;
    //  "forward" into the wall and up: projected on the wall it is straight up
    FF_CHECK (ff_grid_next (grid, ff_v3 (0, 0.5, 0), ff_v3 (0, 1, 1), 0.4, NULL, &hit, &err) == 0);
    FF_CHECK_NEAR (hit.point.y, 0.9, 1e-6);
    FF_CHECK_NEAR (hit.point.x, 0, 1e-6);
    //  a dir along the normal has no tangent direction: a clear error
    FF_CHECK (ff_grid_next (grid, ff_v3 (0, 0.5, 0), ff_v3 (0, 0, 1), 0.4, NULL, &hit, &err) == -1);
    FF_CHECK_INT (err.code, FF_EINVAL);
    FF_CHECK_CONTAINS (err.message, "parallel to the surface normal");
    //  bad arguments name themselves
    FF_CHECK (ff_grid_next (grid, ff_v3 (0, 0.5, 0), ff_v3 (0, 1, 0), -1, NULL, &hit, &err) == -1);
    FF_CHECK_CONTAINS (err.message, "length must be positive");
    ff_next_options_t bad = {NAN, 200};
    FF_CHECK (ff_grid_next (grid, ff_v3 (0, 0.5, 0), ff_v3 (0, 1, 0), 1, &bad, &hit, &err) == -1);
    FF_CHECK_CONTAINS (err.message, "max_angle must be between 0 and 180");
    FF_CHECK (ff_grid_snap (grid, ff_v3 (NAN, 0, 0), &hit, &err) == -1);
    FF_CHECK_CONTAINS (err.message, "not finite");
    FF_CHECK (ff_grid_snap (grid, ff_v3 (1e13, 0, 0), &hit, &err) == -1);
    FF_CHECK_CONTAINS (err.message, "beyond the query limit");
    //  off the top of the wall there is nothing: no foothold, never a stale point
    FF_CHECK (ff_grid_next (grid, ff_v3 (0, 2, 0), ff_v3 (0, 1, 0), 0.5,
                            &(ff_next_options_t){0.2, NAN}, &hit, &err)
              == 0);
    FF_CHECK (hit.point.y <= 2.0 + 1e-6);
    ff_next_options_t tiny = {0.001, NAN};
    FF_CHECK (ff_grid_next (grid, ff_v3 (0, 2.5, 0), ff_v3 (0, 1, 0), 0.5, &tiny, &hit, &err)
              == -1);
    FF_CHECK_INT (err.code, FF_ENOFOOTHOLD);
    ff_grid_destroy (&grid);
}

void
test_grid_next_never_lands_on_the_underside (void)
{
    //  A thin sheet: top samples face up, bottom samples face down, 1 mm apart.
    ff_terrain_t *t = ff_terrain_new (0);
    for (int i = -20; i <= 20; i++)
        for (int j = -20; j <= 20; j++) {
            ff_terrain_append (t, ff_v3 (i * 0.05, 0.001, j * 0.05), ff_v3 (0, 1, 0), NULL);
            ff_terrain_append (t, ff_v3 (i * 0.05, -0.001, j * 0.05), ff_v3 (0, -1, 0), NULL);
        }
    ff_grid_t *grid = ff_grid_new (&t, NULL, NULL);
    ff_rng_t rng = {5};
    for (int k = 0; k < 500; k++) {
        ff_vec3 from =
            ff_v3 (ff_rng_range (&rng, -0.5, 0.5), 0.001, ff_rng_range (&rng, -0.5, 0.5));
        ff_vec3 dir = ff_v3 (ff_rng_gauss (&rng), ff_rng_gauss (&rng) - 1, ff_rng_gauss (&rng));
        ff_hit_t hit;
        if (ff_grid_next (grid, from, dir, 0.2, NULL, &hit, NULL) == 0)
            FF_CHECK_MSG (hit.normal.y > 0, "landed on the underside at sample %u", hit.index);
    }
    ff_grid_destroy (&grid);
}

void
test_grid_normal_is_a_smooth_blend (void)
{
    for (int kind = 0; kind < CLOUD_COUNT; kind++) {
        size_t count = kind == CLOUD_SPARSE ? 60 : s_size (5000);
        ff_terrain_t *t = s_make_cloud ((s_cloud_t) kind, count, 400 + kind);
        ff_grid_t *grid = s_build (t);
        double h = 2 * ff_grid_separation (grid);
        if (!(h > 0))
            h = ff_grid_cell_size (grid);
        ff_rng_t rng = {kind + 31};
        for (size_t q = 0; q < s_size (400); q++) {
            ff_vec3 p = s_random_query (&rng, grid);
            ff_hit_t hit;
            FF_CHECK (ff_grid_normal (grid, p, &hit, NULL) == 0);
            FF_CHECK_INT (hit.index, s_brute_snap (t, p));
            ff_vec3 expect = s_brute_normal (t, p, h);
            FF_CHECK_NEAR (ff_v3_len (hit.normal), 1, 1e-9);
            FF_CHECK_MSG (ff_v3_dist2 (hit.normal, expect) < 1e-18,
                          "normal on %s differs: (%g %g %g) vs (%g %g %g)", s_cloud_names[kind],
                          hit.normal.x, hit.normal.y, hit.normal.z, expect.x, expect.y, expect.z);
        }
        ff_grid_destroy (&grid);
        ff_terrain_destroy (&t);
    }
}

void
test_grid_memory_is_linear_in_samples (void)
{
    //  However huge or sparse the extent, no empty cell costs memory.
    static const s_cloud_t kinds[] = {CLOUD_SPARSE, CLOUD_HUGE, CLOUD_LINE, CLOUD_THIN,
                                      CLOUD_HEIGHTFIELD};
    for (size_t k = 0; k < sizeof kinds / sizeof kinds[0]; k++) {
        size_t count = s_size (40000);
        ff_terrain_t *t = s_make_cloud (kinds[k], count, 500 + k);
        ff_grid_t *grid = ff_grid_new (&t, NULL, NULL);
        FF_CHECK (grid);
        double per_point = (double) ff_grid_memory (grid) / (double) count;
        FF_CHECK_MSG (per_point < 48, "%s: %.1f bytes per sample", s_cloud_names[kinds[k]],
                      per_point);
        FF_CHECK (ff_grid_cell_count (grid) <= count);
        ff_grid_destroy (&grid);
    }
}

void
test_grid_keeps_the_terrain_and_its_id (void)
{
    ff_terrain_t *t = s_make_cloud (CLOUD_HEIGHTFIELD, 3000, 9);
    char id[FF_TERRAIN_ID_HEX];
    ff_terrain_id_hex (t, id);
    ff_grid_t *grid = s_build (t);
    FF_CHECK_STR (ff_grid_terrain_id (grid), id);
    FF_CHECK_INT (ff_grid_count (grid), 3000);
    ff_terrain_t *back = ff_grid_terrain (grid);
    FF_CHECK (back && back->count == t->count);
    FF_CHECK (memcmp (back->xyz, t->xyz, t->count * 12) == 0);
    FF_CHECK (memcmp (back->nrm, t->nrm, t->count * 12) == 0);
    double separation = ff_grid_separation (grid);
    FF_CHECK (separation > 0.1 && separation < 1.5); //  3000 samples over 40 x 40 m
    ff_terrain_destroy (&back);
    ff_grid_destroy (&grid);
    ff_terrain_destroy (&t);

    ff_err_t err;
    ff_terrain_t *empty = ff_terrain_new (0);
    FF_CHECK (ff_grid_new (&empty, NULL, &err) == NULL);
    FF_CHECK (empty == NULL);
    FF_CHECK_CONTAINS (err.message, "no samples");
}

typedef struct
{
    const ff_grid_t *grid;
    const ff_terrain_t *terrain;
    uint64_t seed;
    int failures;
} s_worker_t;

static void *
s_query_thread (void *arg)
{
    s_worker_t *worker = arg;
    ff_rng_t rng = {worker->seed};
    for (int q = 0; q < 300; q++) {
        ff_vec3 p = s_random_query (&rng, worker->grid);
        ff_hit_t hit;
        if (ff_grid_snap (worker->grid, p, &hit, NULL) != 0
            || (long) hit.index != s_brute_snap (worker->terrain, p))
            worker->failures++;
    }
    return NULL;
}

void
test_grid_is_shared_by_threads_without_locks (void)
{
    ff_terrain_t *t = s_make_cloud (CLOUD_HEIGHTFIELD, s_size (20000), 77);
    ff_grid_t *grid = s_build (t);
    enum
    {
        THREADS = 8
    };
    pthread_t threads[THREADS];
    s_worker_t workers[THREADS];
    for (int i = 0; i < THREADS; i++) {
        workers[i] = (s_worker_t){grid, t, 1000 + i, 0};
        FF_CHECK (pthread_create (&threads[i], NULL, s_query_thread, &workers[i]) == 0);
    }
    for (int i = 0; i < THREADS; i++) {
        pthread_join (threads[i], NULL);
        FF_CHECK_INT (workers[i].failures, 0);
    }
    ff_grid_destroy (&grid);
    ff_terrain_destroy (&t);
}

static int
s_count_visit (void *arg, const ff_hit_t *sample)
{
    (void) sample;
    (*(size_t *) arg)++;
    return 0;
}

void
test_grid_visit_box_sees_exactly_the_box (void)
{
    ff_terrain_t *t = s_make_cloud (CLOUD_UNIFORM, s_size (8000), 12);
    ff_grid_t *grid = s_build (t);
    ff_rng_t rng = {3};
    for (int k = 0; k < 200; k++) {
        ff_vec3 a = s_random_query (&rng, grid), b = s_random_query (&rng, grid);
        if (k % 3 == 0)
            b = ff_v3_add (a, ff_v3 (0.7, 0.7, 0.7));
        ff_vec3 lo = ff_v3 (fmin (a.x, b.x), fmin (a.y, b.y), fmin (a.z, b.z));
        ff_vec3 hi = ff_v3 (fmax (a.x, b.x), fmax (a.y, b.y), fmax (a.z, b.z));
        size_t expect = 0;
        for (size_t i = 0; i < t->count; i++) {
            const float *q = t->xyz + 3 * i;
            expect += q[0] >= lo.x && q[0] <= hi.x && q[1] >= lo.y && q[1] <= hi.y && q[2] >= lo.z
                      && q[2] <= hi.z;
        }
        size_t seen = 0;
        size_t visited = ff_grid_visit_box (grid, lo, hi, s_count_visit, &seen);
        FF_CHECK_INT (visited, expect);
        FF_CHECK_INT (seen, expect);
    }
    ff_grid_destroy (&grid);
    ff_terrain_destroy (&t);
}
