/*  ff_rotation.c - frames, quaternions, Euler angles with continuity. */
#include "ff_rotation.h"

ff_frame_t
ff_frame_make (ff_vec3 up, ff_vec3 forward, ff_vec3 fallback)
{
    ff_frame_t frame;
    frame.up = ff_v3_normalize (up);
    if (ff_v3_len2 (frame.up) < 0.5)
        frame.up = ff_v3 (0, 1, 0);
    ff_vec3 f = ff_v3_normalize (ff_v3_reject (ff_v3_normalize (forward), frame.up));
    if (ff_v3_len2 (f) < 0.5)
        f = ff_v3_normalize (ff_v3_reject (ff_v3_normalize (fallback), frame.up));
    if (ff_v3_len2 (f) < 0.5) {
        //  any direction perpendicular to up
        ff_vec3 axis = fabs (frame.up.x) < 0.9 ? ff_v3 (1, 0, 0) : ff_v3 (0, 0, 1);
        f = ff_v3_normalize (ff_v3_reject (axis, frame.up));
    }
    frame.forward = f;
    frame.side = ff_v3_cross (frame.up, frame.forward);
    return frame;
}

//  The quaternion of a rotation matrix given by its columns (Shepperd's
//  method: pick the largest diagonal term for stability).
static ff_quat_t
s_quat_from_columns (ff_vec3 c0, ff_vec3 c1, ff_vec3 c2)
{
    double m00 = c0.x, m10 = c0.y, m20 = c0.z;
    double m01 = c1.x, m11 = c1.y, m21 = c1.z;
    double m02 = c2.x, m12 = c2.y, m22 = c2.z;
    double trace = m00 + m11 + m22;
    ff_quat_t q;
    if (trace > 0) {
        double s = sqrt (trace + 1.0) * 2;
        q.w = 0.25 * s;
        q.x = (m21 - m12) / s;
        q.y = (m02 - m20) / s;
        q.z = (m10 - m01) / s;
    } else if (m00 > m11 && m00 > m22) {
        double s = sqrt (1.0 + m00 - m11 - m22) * 2;
        q.w = (m21 - m12) / s;
        q.x = 0.25 * s;
        q.y = (m01 + m10) / s;
        q.z = (m02 + m20) / s;
    } else if (m11 > m22) {
        double s = sqrt (1.0 + m11 - m00 - m22) * 2;
        q.w = (m02 - m20) / s;
        q.x = (m01 + m10) / s;
        q.y = 0.25 * s;
        q.z = (m12 + m21) / s;
    } else {
        double s = sqrt (1.0 + m22 - m00 - m11) * 2;
        q.w = (m10 - m01) / s;
        q.x = (m02 + m20) / s;
        q.y = (m12 + m21) / s;
        q.z = 0.25 * s;
    }
    double n = sqrt (q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
    q.w /= n, q.x /= n, q.y /= n, q.z /= n;
    return q;
}

ff_quat_t
ff_frame_rotation (const ff_frame_t *from, const ff_frame_t *to)
{
    //  R = To * From^T: the columns are To's axes weighted by From's.
    ff_vec3 ex = ff_v3 (from->side.x, from->up.x, from->forward.x);
    ff_vec3 ey = ff_v3 (from->side.y, from->up.y, from->forward.y);
    ff_vec3 ez = ff_v3 (from->side.z, from->up.z, from->forward.z);
    //  column j of R = To * (row j of From, as coefficients)
    ff_vec3 c0 = ff_v3_add (ff_v3_add (ff_v3_scale (to->side, ex.x), ff_v3_scale (to->up, ex.y)),
                            ff_v3_scale (to->forward, ex.z));
    ff_vec3 c1 = ff_v3_add (ff_v3_add (ff_v3_scale (to->side, ey.x), ff_v3_scale (to->up, ey.y)),
                            ff_v3_scale (to->forward, ey.z));
    ff_vec3 c2 = ff_v3_add (ff_v3_add (ff_v3_scale (to->side, ez.x), ff_v3_scale (to->up, ez.y)),
                            ff_v3_scale (to->forward, ez.z));
    return s_quat_from_columns (c0, c1, c2);
}

ff_quat_t
ff_quat_slerp (ff_quat_t a, ff_quat_t b, double t)
{
    double dot = a.w * b.w + a.x * b.x + a.y * b.y + a.z * b.z;
    if (dot < 0) {
        b.w = -b.w, b.x = -b.x, b.y = -b.y, b.z = -b.z;
        dot = -dot;
    }
    double wa, wb;
    if (dot > 0.9995) {
        wa = 1 - t;
        wb = t;
    } else {
        double theta = acos (dot), s = sin (theta);
        wa = sin ((1 - t) * theta) / s;
        wb = sin (t * theta) / s;
    }
    ff_quat_t q = {wa * a.w + wb * b.w, wa * a.x + wb * b.x, wa * a.y + wb * b.y,
                   wa * a.z + wb * b.z};
    double n = sqrt (q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
    q.w /= n, q.x /= n, q.y /= n, q.z /= n;
    return q;
}

//  The angle equal to a modulo 360 nearest to reference.
static double
s_nearest_turn (double a, double reference)
{
    //  (within 179 degrees the turn is none: the division and rounding,
    //  run for every key of every track, would give a + 0)
    return fabs (reference - a) < 179 ? a : a + 360.0 * round ((reference - a) / 360.0);
}

//  An unwrapped angle kept within FF_EULER_LIMIT, so that every walk can be
//  read back: a turn back where it passed it. Within it, the angle as it is.
static double
s_within_limit (double a)
{
    if (a > FF_EULER_LIMIT)
        a -= 360;
    else if (a < -FF_EULER_LIMIT)
        a += 360;
    return fabs (a) <= FF_EULER_LIMIT ? a : remainder (a, 360);
}

ff_vec3
ff_quat_to_euler_xyz (ff_quat_t q, const ff_vec3 *previous)
{
    //  R = Rz(c) Ry(b) Rx(a): R20 = -sin b, R21 = cos b sin a, R22 = cos b cos a,
    //  R10 = cos b sin c, R00 = cos b cos c.
    double w = q.w, x = q.x, y = q.y, z = q.z;
    double r00 = 1 - 2 * (y * y + z * z), r10 = 2 * (x * y + w * z);
    double r20 = 2 * (x * z - w * y), r21 = 2 * (y * z + w * x), r22 = 1 - 2 * (x * x + y * y);
    double r01 = 2 * (x * y - w * z), r11 = 1 - 2 * (x * x + z * z);
    double a, b, c;
    if (fabs (r20) < 0.9999999) {
        b = asin (-r20);
        a = atan2 (r21, r22);
        c = atan2 (r10, r00);
    } else {
        //  gimbal lock: only a - c (or a + c) is defined; keep c at zero
        b = r20 < 0 ? FF_PI / 2 : -FF_PI / 2;
        c = 0;
        a = atan2 (r20 < 0 ? r01 : -r01, r11);
    }
    ff_vec3 e = ff_v3 (a / FF_DEG, b / FF_DEG, c / FF_DEG);
    if (!previous)
        return e;
    //  The same rotation is also (a + 180, 180 - b, c + 180); take whichever
    //  lies nearer the previous key, each angle unwrapped towards it.
    ff_vec3 p = *previous;
    ff_vec3 one =
        ff_v3 (s_nearest_turn (e.x, p.x), s_nearest_turn (e.y, p.y), s_nearest_turn (e.z, p.z));
    ff_vec3 two = ff_v3 (s_nearest_turn (e.x + 180, p.x), s_nearest_turn (180 - e.y, p.y),
                         s_nearest_turn (e.z + 180, p.z));
    ff_vec3 r = ff_v3_dist2 (one, p) <= ff_v3_dist2 (two, p) ? one : two;
    return ff_v3 (s_within_limit (r.x), s_within_limit (r.y), s_within_limit (r.z));
}

ff_quat_t
ff_quat_multiply (ff_quat_t a, ff_quat_t b)
{
    ff_quat_t q = {a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
                   a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
                   a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
                   a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
    return q;
}

ff_quat_t
ff_euler_xyz_to_quat (ff_vec3 degrees)
{
    double a = degrees.x * FF_DEG / 2, b = degrees.y * FF_DEG / 2, c = degrees.z * FF_DEG / 2;
    ff_quat_t qx = {cos (a), sin (a), 0, 0};
    ff_quat_t qy = {cos (b), 0, sin (b), 0};
    ff_quat_t qz = {cos (c), 0, 0, sin (c)};
    return ff_quat_multiply (qz, ff_quat_multiply (qy, qx));
}

ff_quat_t
ff_quat_axis_angle (ff_vec3 axis, double radians)
{
    double s = sin (radians / 2);
    ff_quat_t q = {cos (radians / 2), axis.x * s, axis.y * s, axis.z * s};
    return q;
}

double
ff_quat_angle (ff_quat_t a, ff_quat_t b)
{
    double dot = fabs (a.w * b.w + a.x * b.x + a.y * b.y + a.z * b.z);
    return dot >= 1 ? 0 : 2 * acos (dot);
}
