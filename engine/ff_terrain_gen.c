/*  ff_terrain_gen.c - generated terrains. */
#include "ff_terrain_gen.h"

#include <string.h>

static const char *s_names[FF_GEN_KIND_COUNT] = {"plane",  "hills",  "stairs", "wall",
                                                 "sphere", "tilted", "bridge"};

//  The stair tread depth by default: a real staircase's, whatever the
//  terrain's size.
#define S_TREAD 0.3

ff_gen_options_t
ff_gen_options_default (void)
{
    ff_gen_options_t options = {.size = 10, .separation = 0.05, .height = NAN, .tread = S_TREAD};
    return options;
}

int
ff_gen_kind_from_name (const char *name, ff_gen_kind_t *kind)
{
    for (int k = 0; k < FF_GEN_KIND_COUNT; k++)
        if (strcmp (name, s_names[k]) == 0) {
            *kind = (ff_gen_kind_t) k;
            return 0;
        }
    return -1;
}

const char *
ff_gen_kind_name (ff_gen_kind_t kind)
{
    return (unsigned) kind < FF_GEN_KIND_COUNT ? s_names[kind] : "unknown";
}

static double
s_height (const ff_gen_options_t *options, ff_gen_kind_t kind)
{
    if (!isnan (options->height))
        return options->height;
    switch (kind) {
        case FF_GEN_HILLS:
            return options->size * 0.04;
        case FF_GEN_STAIRS:
            return 0.15;
        case FF_GEN_WALL:
            return options->size * 0.25;
        case FF_GEN_BRIDGE:
            return 0.4;
        default:
            return 0;
    }
}

//  -------------------------------------------------------------------------
//  Hills: three crossed waves, phases from the seed, scaled to the amplitude.

typedef struct
{
    double kx[3], kz[3], phase[3], weight[3], amplitude;
} s_hills_t;

static s_hills_t
s_hills (const ff_gen_options_t *options)
{
    s_hills_t h;
    uint64_t state = options->seed * 0x9E3779B97F4A7C15ULL + 12345;
    static const double wavelengths[3] = {0.37, 0.23, 0.13};
    static const double angles[3] = {0.3, 1.9, 4.1};
    static const double weights[3] = {0.6, 0.3, 0.1};
    for (int i = 0; i < 3; i++) {
        state = state * 6364136223846793005ULL + 1442695040888963407ULL;
        double k = 2 * FF_PI / (wavelengths[i] * options->size);
        h.kx[i] = k * cos (angles[i]);
        h.kz[i] = k * sin (angles[i]);
        h.phase[i] = (double) (state >> 11) * 0x1.0p-53 * 2 * FF_PI;
        h.weight[i] = weights[i];
    }
    h.amplitude = s_height (options, FF_GEN_HILLS);
    return h;
}

static void
s_hills_sample (const s_hills_t *h, double x, double z, double *y, ff_vec3 *normal)
{
    double value = 0, dx = 0, dz = 0;
    for (int i = 0; i < 3; i++) {
        double arg = h->kx[i] * x + h->kz[i] * z + h->phase[i];
        value += h->weight[i] * sin (arg);
        dx += h->weight[i] * cos (arg) * h->kx[i];
        dz += h->weight[i] * cos (arg) * h->kz[i];
    }
    *y = h->amplitude * value;
    *normal = ff_v3 (-h->amplitude * dx, 1, -h->amplitude * dz);
}

double
ff_gen_hills_height (const ff_gen_options_t *options, double x, double z)
{
    s_hills_t h = s_hills (options);
    double y;
    ff_vec3 n;
    s_hills_sample (&h, x, z, &y, &n);
    return y;
}

//  -------------------------------------------------------------------------
//  Sampling helpers

//  Samples at separation s across [a, b): the count, and the first offset
//  that centres them.
static long
s_steps (double a, double b, double s)
{
    double n = floor ((b - a) / s + 1e-9);
    return n < 1 ? 1 : (long) n;
}

//  A rectangle: origin + i*s*u + j*s*v for the lattice covering lengths
//  (lu, lv), all samples facing `normal`. Lattice points are centred in their
//  cells, so two rectangles sharing an edge never duplicate samples.
static int
s_rectangle (ff_terrain_t *t, ff_vec3 origin, ff_vec3 u, double lu, ff_vec3 v, double lv, double s,
             ff_vec3 normal, ff_err_t *err)
{
    long nu = s_steps (0, lu, s), nv = s_steps (0, lv, s);
    double su = lu / (double) nu, sv = lv / (double) nv;
    for (long j = 0; j < nv; j++)
        for (long i = 0; i < nu; i++) {
            ff_vec3 p = ff_v3_madd (ff_v3_madd (origin, u, (i + 0.5) * su), v, (j + 0.5) * sv);
            if (ff_terrain_append (t, p, normal, err))
                return -1;
        }
    return 0;
}

static const ff_vec3 s_x = {1, 0, 0}, s_y = {0, 1, 0}, s_z = {0, 0, 1};

static int
s_floor (ff_terrain_t *t, double x0, double x1, double z0, double z1, double y, double s,
         ff_err_t *err)
{
    if (x1 <= x0 || z1 <= z0)
        return 0;
    return s_rectangle (t, ff_v3 (x0, y, z0), s_x, x1 - x0, s_z, z1 - z0, s, s_y, err);
}

//  -------------------------------------------------------------------------

static double
s_estimate (ff_gen_kind_t kind, const ff_gen_options_t *o, double height)
{
    double per_area = 1.0 / (o->separation * o->separation);
    double area = o->size * o->size;
    switch (kind) {
        case FF_GEN_SPHERE:
            return FF_PI * area * per_area;
        case FF_GEN_WALL:
        case FF_GEN_BRIDGE:
            return (area + 2 * o->size * (height + 1)) * per_area * 1.2;
        case FF_GEN_STAIRS:
            return area * per_area * 1.6;
        default:
            return area * per_area * 1.1;
    }
}

static int
s_generate (ff_terrain_t *t, ff_gen_kind_t kind, const ff_gen_options_t *o, double height,
            ff_err_t *err)
{
    double half = o->size / 2, s = o->separation;
    switch (kind) {
        case FF_GEN_PLANE:
            return s_floor (t, -half, half, -half, half, 0, s, err);

        case FF_GEN_HILLS: {
            s_hills_t h = s_hills (o);
            long n = s_steps (-half, half, s);
            double step = o->size / (double) n;
            for (long j = 0; j < n; j++)
                for (long i = 0; i < n; i++) {
                    double x = -half + (i + 0.5) * step, z = -half + (j + 0.5) * step, y;
                    ff_vec3 normal;
                    s_hills_sample (&h, x, z, &y, &normal);
                    if (ff_terrain_append (t, ff_v3 (x, y, z), normal, err))
                        return -1;
                }
            return 0;
        }

        case FF_GEN_STAIRS: {
            //  floor for z < 0, then treads of S_TREAD rising `height` each
            if (s_floor (t, -half, half, -half, 0, 0, s, err))
                return -1;
            double depth = o->tread;
            long treads = (long) floor (half / depth);
            for (long k = 0; k < treads; k++) {
                double z0 = k * depth, y0 = k * height, y1 = (k + 1) * height;
                if (s_rectangle (t, ff_v3 (-half, y0, z0), s_x, o->size, s_y, y1 - y0, s,
                                 ff_v3 (0, 0, -1), err))
                    return -1;
                double z1 = k == treads - 1 ? half : z0 + depth;
                if (s_floor (t, -half, half, z0, z1, y1, s, err))
                    return -1;
            }
            return 0;
        }

        case FF_GEN_WALL: {
            double thickness = fmax (0.2, o->size / 20);
            if (s_floor (t, -half, half, -half, 0, 0, s, err)
                || s_floor (t, -half, half, thickness, half, 0, s, err))
                return -1;
            if (s_rectangle (t, ff_v3 (-half, 0, 0), s_x, o->size, s_y, height, s, ff_v3 (0, 0, -1),
                             err)
                || s_floor (t, -half, half, 0, thickness, height, s, err)
                || s_rectangle (t, ff_v3 (-half, 0, thickness), s_x, o->size, s_y, height, s,
                                ff_v3 (0, 0, 1), err))
                return -1;
            return 0;
        }

        case FF_GEN_SPHERE: {
            //  A Fibonacci lattice: area-uniform, no clustering at the poles.
            double radius = half;
            long n = (long) ceil (4 * FF_PI * radius * radius / (s * s));
            double golden = FF_PI * (3 - sqrt (5.0));
            for (long i = 0; i < n; i++) {
                double y = 1 - 2 * (i + 0.5) / (double) n;
                double r = sqrt (fmax (0, 1 - y * y));
                double theta = golden * (double) i;
                ff_vec3 normal = ff_v3 (r * cos (theta), y, r * sin (theta));
                if (ff_terrain_append (t, ff_v3_scale (normal, radius), normal, err))
                    return -1;
            }
            return 0;
        }

        case FF_GEN_TILTED: {
            ff_vec3 n = ff_v3_len2 (o->normal) > 0 ? ff_v3_normalize (o->normal)
                                                   : ff_v3_normalize (ff_v3 (0.35, 0.8, -0.45));
            //  u: the world X direction in the plane (or Z when X is the normal)
            ff_vec3 u = ff_v3_reject (s_x, n);
            if (ff_v3_len (u) < 1e-6)
                u = ff_v3_reject (s_z, n);
            u = ff_v3_normalize (u);
            ff_vec3 v = ff_v3_cross (n, u);
            ff_vec3 origin = ff_v3_madd (ff_v3_scale (u, -half), v, -half);
            return s_rectangle (t, origin, u, o->size, v, o->size, s, n, err);
        }

        case FF_GEN_BRIDGE: {
            double width = fmax (1.0, o->size / 6), deck = fmin (0.1, height / 2);
            double w = width / 2;
            if (s_floor (t, -half, half, -half, half, 0, s, err))
                return -1;
            if (s_floor (t, -w, w, -half, half, height, s, err)
                || s_rectangle (t, ff_v3 (-w, height - deck, -half), s_x, width, s_z, o->size, s,
                                ff_v3 (0, -1, 0), err)
                || s_rectangle (t, ff_v3 (-w, height - deck, -half), s_y, deck, s_z, o->size, s,
                                ff_v3 (-1, 0, 0), err)
                || s_rectangle (t, ff_v3 (w, height - deck, -half), s_y, deck, s_z, o->size, s,
                                ff_v3 (1, 0, 0), err))
                return -1;
            return 0;
        }

        default:
            return ff_err_set (err, FF_EINVAL, "unknown terrain kind %d", (int) kind);
    }
}

ff_terrain_t *
ff_terrain_generate (ff_gen_kind_t kind, const ff_gen_options_t *options, ff_err_t *err)
{
    ff_gen_options_t o = options ? *options : ff_gen_options_default ();
    if (!(isfinite (o.size) && o.size > 0 && o.size <= 1e6)) {
        ff_err_set (err, FF_EINVAL, "--size must be positive and at most 1e6 (got %g)", o.size);
        return NULL;
    }
    if (!(isfinite (o.separation) && o.separation > 0 && o.separation <= o.size)) {
        ff_err_set (err, FF_EINVAL, "--separation must be positive and at most the size (got %g)",
                    o.separation);
        return NULL;
    }
    //  Only stairs have treads: a coarse hill must not be refused for a
    //  default tread finer than its samples
    if (kind == FF_GEN_STAIRS
        && !(isfinite (o.tread) && o.tread >= o.separation && o.tread <= o.size)) {
        ff_err_set (err, FF_EINVAL,
                    "--tread must be at least the separation and at most the size (got %g)",
                    o.tread);
        return NULL;
    }
    double height = s_height (&o, kind);
    if (!(isfinite (height) && height >= 0 && height <= 1e6)) {
        ff_err_set (err, FF_EINVAL, "--height must be between 0 and 1e6 (got %g)", height);
        return NULL;
    }
    if ((kind == FF_GEN_STAIRS || kind == FF_GEN_WALL || kind == FF_GEN_BRIDGE) && height <= 0) {
        ff_err_set (err, FF_EINVAL, "--height must be positive for %s (got %g)",
                    ff_gen_kind_name (kind), height);
        return NULL;
    }
    size_t limit = o.max_points ? o.max_points : FF_DEFAULT_MAX_POINTS;
    //  The estimate is a fast refusal of the hopeless; the terrain's own
    //  limit stops a generation that passes it by a little.
    double estimate = s_estimate (kind, &o, height);
    if (estimate > (double) limit * 2) {
        ff_err_set (err, FF_ELIMIT,
                    "%s of size %g at separation %g would need about %.0f samples, "
                    "more than the limit of %zu",
                    ff_gen_kind_name (kind), o.size, o.separation, estimate, limit);
        return NULL;
    }
    ff_terrain_t *t = ff_terrain_new (limit);
    if (!t) {
        ff_err_set (err, FF_ENOMEM, "out of memory");
        return NULL;
    }
    if (estimate < (double) limit)
        ff_terrain_reserve (t, (size_t) estimate + 16, NULL); //  a hint: growth still works
    if (s_generate (t, kind, &o, height, err)) {
        ff_err_prefix (err, "%s of size %g at separation %g: ", ff_gen_kind_name (kind), o.size,
                       o.separation);
        ff_terrain_destroy (&t);
        return NULL;
    }
    return t;
}
