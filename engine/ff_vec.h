/*  ff_vec.h - three-vectors in double precision, by value.

    Samples are stored as float; every computation on them is done in double
    so that results are the same whatever order the compiler chooses.
*/
#ifndef FF_VEC_H_INCLUDED
#define FF_VEC_H_INCLUDED

#include <math.h>
#include <stdbool.h>

typedef struct
{
    double x, y, z;
} ff_vec3;

static inline ff_vec3
ff_v3 (double x, double y, double z)
{
    ff_vec3 v = {x, y, z};
    return v;
}

static inline ff_vec3
ff_v3_add (ff_vec3 a, ff_vec3 b)
{
    return ff_v3 (a.x + b.x, a.y + b.y, a.z + b.z);
}

static inline ff_vec3
ff_v3_sub (ff_vec3 a, ff_vec3 b)
{
    return ff_v3 (a.x - b.x, a.y - b.y, a.z - b.z);
}

static inline ff_vec3
ff_v3_scale (ff_vec3 a, double s)
{
    return ff_v3 (a.x * s, a.y * s, a.z * s);
}

//  a + b * s
static inline ff_vec3
ff_v3_madd (ff_vec3 a, ff_vec3 b, double s)
{
    return ff_v3 (a.x + b.x * s, a.y + b.y * s, a.z + b.z * s);
}

static inline double
ff_v3_dot (ff_vec3 a, ff_vec3 b)
{
    return a.x * b.x + a.y * b.y + a.z * b.z;
}

static inline ff_vec3
ff_v3_cross (ff_vec3 a, ff_vec3 b)
{
    return ff_v3 (a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}

static inline double
ff_v3_len2 (ff_vec3 a)
{
    return ff_v3_dot (a, a);
}

static inline double
ff_v3_len (ff_vec3 a)
{
    return sqrt (ff_v3_dot (a, a));
}

static inline double
ff_v3_dist2 (ff_vec3 a, ff_vec3 b)
{
    return ff_v3_len2 (ff_v3_sub (a, b));
}

static inline ff_vec3
ff_v3_lerp (ff_vec3 a, ff_vec3 b, double t)
{
    return ff_v3 (a.x + (b.x - a.x) * t, a.y + (b.y - a.y) * t, a.z + (b.z - a.z) * t);
}

//  Unit vector along a; the zero vector when a is (nearly) zero, so callers
//  test the length they need rather than trusting a division by zero.
static inline ff_vec3
ff_v3_normalize (ff_vec3 a)
{
    double len = ff_v3_len (a);
    if (!(len > 1e-300))
        return ff_v3 (0, 0, 0);
    return ff_v3_scale (a, 1.0 / len);
}

//  The part of a perpendicular to the unit vector n.
static inline ff_vec3
ff_v3_reject (ff_vec3 a, ff_vec3 n)
{
    return ff_v3_madd (a, n, -ff_v3_dot (a, n));
}

static inline bool
ff_v3_is_finite (ff_vec3 a)
{
    return isfinite (a.x) && isfinite (a.y) && isfinite (a.z);
}

//  Rotate v about the unit axis by angle radians (Rodrigues).
static inline ff_vec3
ff_v3_rotate (ff_vec3 v, ff_vec3 axis, double angle)
{
    double c = cos (angle), s = sin (angle);
    ff_vec3 r = ff_v3_scale (v, c);
    r = ff_v3_madd (r, ff_v3_cross (axis, v), s);
    return ff_v3_madd (r, axis, ff_v3_dot (axis, v) * (1 - c));
}

#define FF_PI 3.14159265358979323846
#define FF_DEG (FF_PI / 180.0)

#endif
