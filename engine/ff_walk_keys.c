/*  ff_walk_keys.c - the key reducer and linear playback (ff_walk_keys.h). */
#include "ff_walk_keys.h"

#include <stdlib.h>

int
ff__track_push (ff_track_t *track, double frame, ff_vec3 pos, ff_vec3 rot)
{
    if (track->count == track->capacity) {
        int capacity = track->capacity ? track->capacity * 2 : 64;
        ff_key_t *keys = realloc (track->keys, (size_t) capacity * sizeof *keys);
        if (!keys)
            return -1;
        track->keys = keys;
        track->capacity = capacity;
    }
    track->keys[track->count++] = (ff_key_t){frame, pos, rot};
    return 0;
}

ff_vec3
ff__track_at (const ff_track_t *track, double frame, int *cursor, ff_vec3 *rot)
{
    int c = *cursor;
    while (c + 1 < track->count && track->keys[c + 1].frame <= frame)
        c++;
    *cursor = c;
    const ff_key_t *a = &track->keys[c];
    if (c + 1 >= track->count || frame <= a->frame) {
        if (rot)
            *rot = a->rot;
        return a->pos;
    }
    const ff_key_t *b = &track->keys[c + 1];
    double t = (frame - a->frame) / (b->frame - a->frame);
    if (rot)
        *rot = ff_v3_lerp (a->rot, b->rot, t);
    return ff_v3_lerp (a->pos, b->pos, t);
}

static double
s_alpha (double a, double b, double frame)
{
    return b > a ? (frame - a) / (b - a) : 0;
}

void
ff__play (const ff_key_t *a, const ff_key_t *b, double frame, ff_vec3 *pos, ff_quat_t *q_euler,
          ff_quat_t *q_slerp)
{
    double t = s_alpha (a->frame, b->frame, frame);
    if (pos)
        *pos = ff_v3_lerp (a->pos, b->pos, t);
    if (q_euler)
        *q_euler = ff_euler_xyz_to_quat (ff_v3_lerp (a->rot, b->rot, t));
    if (q_slerp)
        *q_slerp = ff_quat_slerp (ff_euler_xyz_to_quat (a->rot), ff_euler_xyz_to_quat (b->rot), t);
}

void
ff__play_error (const ff_key_t *a, const ff_key_t *b, const ff__sample_t *s, double *position,
                double *degrees)
{
    ff_vec3 pos;
    ff_quat_t qe, qs;
    ff__play (a, b, s->frame, &pos, &qe, &qs);
    *position = ff_v3_len (ff_v3_sub (pos, s->pos));
    *degrees = fmax (ff_quat_angle (qe, s->q), ff_quat_angle (qs, s->q)) / FF_DEG;
}

//  -------------------------------------------------------------------------
//  The reduction: greedy over time. From each key, the stretch to the next
//  is made as long as it can be while playback from its two ends keeps
//  every sample between within tolerance: found by doubling the stretch
//  until it fails, then halving the gap between the longest that held and
//  the shortest that failed. A dense path (a body keyed every frame) costs
//  one sample's judgement a key, a hold or a line a few passes over it:
//  O(n log n) at worst, where Douglas-Peucker's top-down splits judged
//  every sample at every level of the split for the dense paths a swing
//  or a bobbing body gives.
//
//  How far a sample strays in rotation is bounded cheaply and from above:
//  under Euler interpolation, by the sum of the three angles' differences
//  from the sample's (a rotation composed of three differs from another by
//  at most the sum of its parts); under spherical interpolation it is
//  computed, but compared by its cosine, without an arc cosine.

typedef struct
{
    const ff__sample_t *s;
    ff__tolerance_t tolerance;
    double cos_half; //  cos (tolerance / 2): |q . r| at least this, within tolerance
} s_reducer_t;

//  The spherical interpolation's angle between two keys' rotations, found
//  once a stretch needs it: qj is turned onto qa's side of the sphere.
typedef struct
{
    ff_quat_t qj;
    double theta, sin_theta;
    bool known;
} s_arc_t;

static void
s_arc (s_arc_t *arc, ff_quat_t qa, ff_quat_t qj)
{
    double dot = qa.w * qj.w + qa.x * qj.x + qa.y * qj.y + qa.z * qj.z;
    if (dot < 0) {
        qj.w = -qj.w, qj.x = -qj.x, qj.y = -qj.y, qj.z = -qj.z;
        dot = -dot;
    }
    arc->qj = qj;
    arc->theta = acos (fmin (1, dot));
    arc->sin_theta = sin (arc->theta);
    arc->known = true;
}

//  True when sample k is within tolerance with i and j keys. The position
//  and the Euler angles first, cheap and what fails most; the spherical
//  interpolation (its arc found on first need) only for what passes them.
static bool
s_within (const s_reducer_t *self, int i, int j, int k, s_arc_t *arc)
{
    const ff__sample_t *a = &self->s[i], *b = &self->s[j], *c = &self->s[k];
    double t = s_alpha (a->frame, b->frame, c->frame);
    double d2 = ff_v3_dist2 (ff_v3_lerp (a->pos, b->pos, t), c->pos);
    if (d2 > self->tolerance.position * self->tolerance.position)
        return false; //  (a zero tolerance: any move at all)
    ff_vec3 e = ff_v3_lerp (a->euler, b->euler, t);
    double euler = fabs (e.x - c->euler.x) + fabs (e.y - c->euler.y) + fabs (e.z - c->euler.z);
    if (euler > self->tolerance.degrees)
        return false;
    if (!arc->known)
        s_arc (arc, a->q, b->q);
    double wa, wb;
    if (arc->sin_theta < 1e-9)
        wa = 1 - t, wb = t;
    else
        wa = sin ((1 - t) * arc->theta) / arc->sin_theta,
        wb = sin (t * arc->theta) / arc->sin_theta;
    ff_quat_t qj = arc->qj;
    ff_quat_t q = {wa * a->q.w + wb * qj.w, wa * a->q.x + wb * qj.x, wa * a->q.y + wb * qj.y,
                   wa * a->q.z + wb * qj.z};
    double n = sqrt (q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
    double dot = fabs (q.w * c->q.w + q.x * c->q.x + q.y * c->q.y + q.z * c->q.z) / n;
    return dot >= self->cos_half;
}

//  True when samples i and j as keys play back every sample between within
//  tolerance.
static bool
s_stretch_holds (const s_reducer_t *self, int i, int j)
{
    s_arc_t arc = {.known = false};
    for (int k = i + 1; k < j; k++)
        if (!s_within (self, i, j, k, &arc))
            return false;
    return true;
}

//  The farthest sample after i that can be the next key.
static int
s_next_key (const s_reducer_t *self, int i, int count)
{
    int held = i + 1, failed = count; //  a stretch known to hold, one known to fail
    for (int step = 2; held < count - 1; step *= 2) {
        int probe = step < count - 1 - i ? i + step : count - 1;
        if (!s_stretch_holds (self, i, probe)) {
            failed = probe;
            break;
        }
        held = probe;
    }
    while (failed - held > 1) {
        int mid = held + (failed - held) / 2;
        if (s_stretch_holds (self, i, mid))
            held = mid;
        else
            failed = mid;
    }
    return held;
}

int
ff__keys_reduce (const ff__sample_t *samples, int count, ff__tolerance_t tolerance,
                 ff_track_t *track)
{
    if (count <= 0)
        return 0;
    s_reducer_t self = {samples, tolerance, cos (tolerance.degrees * FF_DEG / 2)};
    int rc = 0;
    for (int k = 0; k < count && rc == 0; k = k == count - 1 ? count : s_next_key (&self, k, count)) {
        if (k == 0 && track->count && track->keys[track->count - 1].frame == samples[0].frame)
            continue; //  the stretch before ended on this very key
        rc = ff__track_push (track, samples[k].frame, samples[k].pos, samples[k].euler);
    }
    return rc;
}
