/*  ff_walk_keys.c - the key reducer and linear playback (ff_walk_keys.h). */
#include "ff_walk_keys.h"

#include <stdlib.h>
#include <string.h>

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
//  The reduction: Douglas-Peucker over time. A stretch [i, j] of samples
//  played back from keys at i and j is good when every sample between is
//  within tolerance; the worst one otherwise becomes a key and each half is
//  judged again. O(n log n) judgements for smooth paths.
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

//  How badly sample k strays when i and j are keys: the larger of position
//  error over its tolerance and rotation error over its (1 or less: fine).
static double
s_badness (const s_reducer_t *self, int i, int j, int k, double theta, double sin_theta,
           ff_quat_t qj)
{
    const ff__sample_t *a = &self->s[i], *b = &self->s[j], *c = &self->s[k];
    double t = s_alpha (a->frame, b->frame, c->frame);
    double worst = 0;
    if (self->tolerance.position > 0) {
        ff_vec3 p = ff_v3_lerp (a->pos, b->pos, t);
        worst = ff_v3_len (ff_v3_sub (p, c->pos)) / self->tolerance.position;
    } else if (ff_v3_dist2 (ff_v3_lerp (a->pos, b->pos, t), c->pos) > 0)
        return INFINITY;
    ff_vec3 e = ff_v3_lerp (a->euler, b->euler, t);
    double euler = fabs (e.x - c->euler.x) + fabs (e.y - c->euler.y) + fabs (e.z - c->euler.z);
    double degrees = self->tolerance.degrees;
    worst = fmax (worst, degrees > 0 ? euler / degrees : (euler > 0 ? INFINITY : 0));
    //  the spherical interpolation of a->q and qj (qj on a's side of the sphere)
    double wa, wb;
    if (sin_theta < 1e-9)
        wa = 1 - t, wb = t;
    else
        wa = sin ((1 - t) * theta) / sin_theta, wb = sin (t * theta) / sin_theta;
    ff_quat_t q = {wa * a->q.w + wb * qj.w, wa * a->q.x + wb * qj.x, wa * a->q.y + wb * qj.y,
                   wa * a->q.z + wb * qj.z};
    double n = sqrt (q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
    double dot = fabs (q.w * c->q.w + q.x * c->q.x + q.y * c->q.y + q.z * c->q.z) / n;
    if (dot < self->cos_half) {
        double off = 2 * acos (fmin (1, dot)) / FF_DEG;
        worst = fmax (worst, degrees > 0 ? off / degrees : INFINITY);
    }
    return worst;
}

//  The sample between i and j that strays most, or -1 when none strays
//  beyond tolerance.
static int
s_worst (const s_reducer_t *self, int i, int j)
{
    ff_quat_t qa = self->s[i].q, qj = self->s[j].q;
    double dot = qa.w * qj.w + qa.x * qj.x + qa.y * qj.y + qa.z * qj.z;
    if (dot < 0) {
        qj.w = -qj.w, qj.x = -qj.x, qj.y = -qj.y, qj.z = -qj.z;
        dot = -dot;
    }
    double theta = acos (fmin (1, dot));
    double sin_theta = sin (theta);
    int worst = -1;
    double most = 1;
    for (int k = i + 1; k < j; k++) {
        double bad = s_badness (self, i, j, k, theta, sin_theta, qj);
        if (bad > most) {
            most = bad;
            worst = k;
        }
    }
    return worst;
}

int
ff__keys_reduce (const ff__sample_t *samples, int count, ff__tolerance_t tolerance,
                 ff_track_t *track)
{
    if (count <= 0)
        return 0;
    bool small_keep[256];
    int small_stack[2 * 256];
    bool *keep = count <= 256 ? small_keep : calloc ((size_t) count, sizeof *keep);
    int *stack = count <= 256 ? small_stack : malloc (2 * (size_t) count * sizeof *stack);
    if (!keep || !stack) {
        if (keep != small_keep)
            free (keep);
        if (stack != small_stack)
            free (stack);
        return -1;
    }
    memset (keep, 0, (size_t) count * sizeof *keep);
    s_reducer_t self = {samples, tolerance, cos (tolerance.degrees * FF_DEG / 2)};
    keep[0] = keep[count - 1] = true;
    int top = 0;
    if (count > 2) {
        stack[top++] = 0;
        stack[top++] = count - 1;
    }
    while (top > 0) {
        int j = stack[--top], i = stack[--top];
        int k = s_worst (&self, i, j);
        if (k < 0)
            continue;
        keep[k] = true;
        //  each split adds at most two stretches; there are fewer than count
        if (k - i > 1) {
            stack[top++] = i;
            stack[top++] = k;
        }
        if (j - k > 1) {
            stack[top++] = k;
            stack[top++] = j;
        }
    }
    int rc = 0;
    for (int k = 0; k < count && rc == 0; k++) {
        if (!keep[k])
            continue;
        if (k == 0 && track->count && track->keys[track->count - 1].frame == samples[0].frame)
            continue; //  the stretch before ended on this very key
        rc = ff__track_push (track, samples[k].frame, samples[k].pos, samples[k].euler);
    }
    if (keep != small_keep)
        free (keep);
    if (stack != small_stack)
        free (stack);
    return rc;
}
