/*  ff_walk_keys.h - from a densely sampled path to the fewest keys that play
    it back, and how the formats play keys back.

    The natural style owns its interpolation: every format plays a walk's
    keys back linearly (JSON, USD and the preview interpolate position and
    each Euler angle linearly; glTF position linearly and rotation by
    spherical interpolation; the MEL and .anim outputs set linear tangents).
    So a path the engine designs (a swing, a heel's roll) is sampled at every
    frame, and the reducer keeps as keys only the samples needed for linear
    playback to stay within a tolerance of every sample, in position and in
    rotation, under both kinds of rotation interpolation. Where the motion is
    still or straight, few keys remain; the first and last sample of a
    stretch are always kept, so a planted foot's hold is two identical keys.

    Internal to the engine (ff__): the walk's stages use it.
*/
#ifndef FF_WALK_KEYS_H_INCLUDED
#define FF_WALK_KEYS_H_INCLUDED

#include "ff_rotation.h"
#include "ff_walk.h"

//  One sample of a path: a frame, a position and an orientation (its Euler
//  angles unwrapped against the sample before it, as the keys will be).
typedef struct
{
    double frame;
    ff_vec3 pos;
    ff_quat_t q;
    ff_vec3 euler;
} ff__sample_t;

//  The tolerances a reduction keeps to: position in the walk's units,
//  rotation in degrees.
typedef struct
{
    double position;
    double degrees;
} ff__tolerance_t;

//  The pose linear playback gives between keys a and b at `frame` (a.frame
//  <= frame <= b.frame): position lerped; q_euler, the rotation of the
//  lerped Euler angles (Maya, USD, JSON, the preview); q_slerp, the
//  spherical interpolation of the two keys' rotations (glTF). Either may
//  be NULL.
void ff__play (const ff_key_t *a, const ff_key_t *b, double frame, ff_vec3 *pos,
               ff_quat_t *q_euler, ff_quat_t *q_slerp);

//  How far playback of keys a..b strays from sample s, in position and in
//  degrees (the worse of the two rotation interpolations).
void ff__play_error (const ff_key_t *a, const ff_key_t *b, const ff__sample_t *s,
                     double *position, double *degrees);

//  Append to `track` the keys that play samples[0..count) back within
//  `tolerance`: the first sample (unless the track's last key already is
//  it: same frame), the last, and what lies between as needed. Samples must
//  be in increasing frame order. 0, or -1 when out of memory.
int ff__keys_reduce (const ff__sample_t *samples, int count, ff__tolerance_t tolerance,
                     ff_track_t *track);

//  A track played linearly at `frame` (held before its first key and after
//  its last): its position, and its Euler angles lerped into *rot unless
//  rot is NULL. *cursor is a key index to start from, kept for the next
//  call: frames asked in increasing order cost one pass over the keys.
ff_vec3 ff__track_at (const ff_track_t *track, double frame, int *cursor, ff_vec3 *rot);

//  Append one key to a track (growing it). 0, or -1 when out of memory.
int ff__track_push (ff_track_t *track, double frame, ff_vec3 pos, ff_vec3 rot);

#endif
