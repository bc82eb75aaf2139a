/*  ff_rotation.h - frames, quaternions and Euler angles.

    A frame is an orthonormal basis given by its side, up and forward axes
    (side = up x forward). Rotations written to animation files are Euler
    angles in degrees in Maya's default rotate order "xyz": X is applied
    first, then Y, then Z, i.e. R = Rz * Ry * Rx acting on column vectors.
*/
#ifndef FF_ROTATION_H_INCLUDED
#define FF_ROTATION_H_INCLUDED

#include "ff_vec.h"

typedef struct
{
    ff_vec3 side, up, forward;
} ff_frame_t;

typedef struct
{
    double w, x, y, z;
} ff_quat_t;

//  The frame whose up is `up` and whose forward is `forward` made
//  perpendicular to it. When forward is (nearly) parallel to up, `fallback`
//  is used instead, and when that fails too, any perpendicular.
ff_frame_t ff_frame_make (ff_vec3 up, ff_vec3 forward, ff_vec3 fallback);

//  The rotation taking frame `from` onto frame `to`, as a quaternion.
ff_quat_t ff_frame_rotation (const ff_frame_t *from, const ff_frame_t *to);

//  Spherical interpolation, shortest way round.
ff_quat_t ff_quat_slerp (ff_quat_t a, ff_quat_t b, double t);

//  Rotate v by q. (Inline: the walk's every frame rotates dozens of vectors.)
static inline ff_vec3
ff_quat_apply (ff_quat_t q, ff_vec3 v)
{
    ff_vec3 u = ff_v3 (q.x, q.y, q.z);
    ff_vec3 t = ff_v3_scale (ff_v3_cross (u, v), 2);
    return ff_v3_add (ff_v3_madd (v, t, q.w), ff_v3_cross (u, t));
}

//  The largest Euler angle ff_quat_to_euler_xyz returns, in degrees, and so
//  the largest in any walk: readers of walks accept every angle within it
//  (ff_walk_read.c, and footfall.walk.EULER_LIMIT in Python, which must
//  equal it). Unwrapped angles grow as a node keeps turning or rolling, and
//  this is more than the longest walk can unwrap: a track's first key is
//  within 180 of zero and each later one within 180 of the key before; a
//  step computes two keys of a foot (mid-swing, landing: the lift copies
//  the landing before it) and one of the body, so FF_WALK_MAX_STEPS steps
//  reach at most 180 + 360 x FF_WALK_MAX_STEPS. It is 360 x
//  (FF_WALK_MAX_STEPS + 1): the spare half turn covers rounding to float32
//  when written (4 degrees apart at this size), and it is a float32 itself,
//  so an angle within it stays within it once rounded.
#define FF_EULER_LIMIT 36000360

//  Euler XYZ in degrees. `previous` (may be NULL) picks, among the angle
//  triples giving this rotation, the one nearest the previous key's, so that
//  curves never jump by 360 degrees or flip (Maya's Euler filter). No angle
//  is ever past ±FF_EULER_LIMIT: one that unwrapping would take past it is
//  taken a turn back towards zero instead (the curve's one jump of 360, and
//  one more each turn it goes on, at a size no walk reaches; an angle still
//  past it, after a previous key past it, is given as its principal value).
ff_vec3 ff_quat_to_euler_xyz (ff_quat_t q, const ff_vec3 *previous);

//  The rotation b followed by a (a * b, as for matrices acting on columns).
ff_quat_t ff_quat_multiply (ff_quat_t a, ff_quat_t b);

//  The rotation by `radians` about the unit `axis` (right-handed).
ff_quat_t ff_quat_axis_angle (ff_vec3 axis, double radians);

//  The angle, in radians, of the rotation taking a to b (0 to pi).
double ff_quat_angle (ff_quat_t a, ff_quat_t b);

//  The quaternion for Euler XYZ angles in degrees.
ff_quat_t ff_euler_xyz_to_quat (ff_vec3 degrees);

#endif
