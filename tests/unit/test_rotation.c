/*  test_rotation.c - frames, quaternions, Euler XYZ and its continuity. */
#include "ff_test.h"
#include "ff_rotation.h"

void
test_rotation_euler_round_trips_and_stays_continuous (void)
{
    ff_rng_t rng = {9};
    for (int i = 0; i < 5000; i++) {
        ff_vec3 e = ff_v3 (ff_rng_range (&rng, -179, 179), ff_rng_range (&rng, -89, 89),
                           ff_rng_range (&rng, -179, 179));
        ff_quat_t q = ff_euler_xyz_to_quat (e);
        ff_vec3 back = ff_quat_to_euler_xyz (q, NULL);
        FF_CHECK_MSG (ff_v3_dist2 (e, back) < 1e-16, "(%g %g %g) came back (%g %g %g)", e.x, e.y,
                      e.z, back.x, back.y, back.z);
    }
    //  Maya's order: X first, then Y, then Z. Rotating X by 90 then Z by 90
    //  takes the Y axis to... Y -> Z (by X), Z stays under Z: (0, 0, 1).
    ff_vec3 y = ff_quat_apply (ff_euler_xyz_to_quat (ff_v3 (90, 0, 90)), ff_v3 (0, 1, 0));
    FF_CHECK (ff_v3_dist2 (y, ff_v3 (0, 0, 1)) < 1e-20);
    ff_vec3 x = ff_quat_apply (ff_euler_xyz_to_quat (ff_v3 (90, 0, 90)), ff_v3 (1, 0, 0));
    FF_CHECK (ff_v3_dist2 (x, ff_v3 (0, 1, 0)) < 1e-20);
    //  A heading turning round and round unwinds: no jump of 360 degrees.
    ff_vec3 previous = ff_v3 (0, 0, 0);
    for (int k = 1; k <= 100; k++) {
        double yaw = k * 10.0;
        ff_quat_t q = ff_euler_xyz_to_quat (ff_v3 (0, yaw, 0));
        ff_vec3 e = ff_quat_to_euler_xyz (q, &previous);
        FF_CHECK_MSG (fabs (e.y - yaw) < 1e-6 && fabs (e.x) < 1e-6 && fabs (e.z) < 1e-6,
                      "yaw %g came out as (%g %g %g)", yaw, e.x, e.y, e.z);
        previous = e;
    }
}

void
test_rotation_frames (void)
{
    ff_frame_t rest = ff_frame_make (ff_v3 (0, 1, 0), ff_v3 (0, 0, 1), ff_v3 (1, 0, 0));
    FF_CHECK (rest.side.x == 1);
    //  forward parallel to up falls back
    ff_frame_t f = ff_frame_make (ff_v3 (0, 1, 0), ff_v3 (0, 5, 0), ff_v3 (1, 0, 0));
    FF_CHECK (ff_v3_dist2 (f.forward, ff_v3 (1, 0, 0)) < 1e-20);
    f = ff_frame_make (ff_v3 (0, 1, 0), ff_v3 (0, 5, 0), ff_v3 (0, 1, 0));
    FF_CHECK_NEAR (ff_v3_len (f.forward), 1, 1e-12);
    FF_CHECK_NEAR (ff_v3_dot (f.forward, f.up), 0, 1e-12);
    //  frame rotation maps one frame onto the other
    ff_frame_t to = ff_frame_make (ff_v3 (0.3, 0.9, 0.1), ff_v3 (-1, 0, 0.2), ff_v3 (1, 0, 0));
    ff_quat_t q = ff_frame_rotation (&rest, &to);
    FF_CHECK (ff_v3_dist2 (ff_quat_apply (q, rest.up), to.up) < 1e-20);
    FF_CHECK (ff_v3_dist2 (ff_quat_apply (q, rest.forward), to.forward) < 1e-20);
    ff_quat_t half = ff_quat_slerp (ff_euler_xyz_to_quat (ff_v3 (0, 0, 0)),
                                    ff_euler_xyz_to_quat (ff_v3 (0, 90, 0)), 0.5);
    ff_vec3 e = ff_quat_to_euler_xyz (half, NULL);
    FF_CHECK_NEAR (e.y, 45, 1e-9);
}

//  A rotation's angles stand for the same rotation as `q`: each axis goes
//  where q takes it.
static bool
s_same_rotation (ff_vec3 e, ff_quat_t q)
{
    ff_quat_t r = ff_euler_xyz_to_quat (e);
    ff_vec3 axes[] = {ff_v3 (1, 0, 0), ff_v3 (0, 1, 0), ff_v3 (0, 0, 1)};
    for (int i = 0; i < 3; i++)
        if (ff_v3_dist2 (ff_quat_apply (r, axes[i]), ff_quat_apply (q, axes[i])) > 1e-12)
            return false;
    return true;
}

//  Unwrapping never takes an angle past FF_EULER_LIMIT, so that every walk
//  reads back: a node rolling on and on steps back one turn where it would
//  pass it, and is continuous everywhere else. Nothing a walk makes gets
//  there (FF_WALK_MAX_STEPS steps unwrap less); this is what holds the
//  bound whatever the keys.
void
test_rotation_euler_stays_within_the_limit (void)
{
    FF_CHECK_INT (FF_EULER_LIMIT, 36000360);
    //  rolling about X by 10 degrees a key, from 100 short of the limit: a
    //  turn back at the tenth key, and on from there (the next in 36 keys)
    ff_vec3 previous = ff_v3 (FF_EULER_LIMIT - 100, 0, 0);
    int jumps = 0;
    for (int k = 1; k <= 40; k++) {
        ff_quat_t q = ff_euler_xyz_to_quat (ff_v3 (FF_EULER_LIMIT - 100 + 10.0 * k, 0, 0));
        ff_vec3 e = ff_quat_to_euler_xyz (q, &previous);
        FF_CHECK_MSG (fabs (e.x) <= FF_EULER_LIMIT && s_same_rotation (e, q),
                      "key %d: (%.17g %g %g)", k, e.x, e.y, e.z);
        double step = e.x - previous.x;
        if (fabs (step + 350) < 1e-6)
            jumps++;
        else
            FF_CHECK_MSG (fabs (step - 10) < 1e-6, "key %d: moved %.17g", k, step);
        previous = e;
    }
    FF_CHECK_INT (jumps, 1);
    //  the same below, on Z
    previous = ff_v3 (0, 0, -FF_EULER_LIMIT + 5);
    ff_quat_t q = ff_euler_xyz_to_quat (ff_v3 (0, 0, -10));
    ff_vec3 e = ff_quat_to_euler_xyz (q, &previous);
    FF_CHECK_MSG (e.z >= -FF_EULER_LIMIT && e.z <= -FF_EULER_LIMIT + 360 && s_same_rotation (e, q),
                  "(%g %g %.17g)", e.x, e.y, e.z);
    //  a previous key far past the limit (no walk has one): the principal angle
    previous = ff_v3 (1e12, -1e15, 3e9);
    q = ff_euler_xyz_to_quat (ff_v3 (30, 20, 10));
    e = ff_quat_to_euler_xyz (q, &previous);
    FF_CHECK_MSG (fabs (e.x) <= 180 && fabs (e.y) <= 180 && fabs (e.z) <= 180
                      && s_same_rotation (e, q),
                  "(%g %g %g)", e.x, e.y, e.z);
}
