/*  ff_walk_body.c - the natural style's body, solved at every frame from
    the feet (ff_walk_body.h). */
#include "ff_walk_body.h"

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

//  What the solve keeps for each frame.
typedef struct
{
    ff_quat_t plan;   //  the planned rotation, roll drawn back
    ff_quat_t turn;   //  ... and the body's: the plan pitched, leaned and banked (s_orient)
    ff_vec3 centroid; //  of every foot, averaged over a gait cycle
    ff_vec3 shift;    //  multipeds: the move that keeps the centre of mass supported
    double lateral;   //  where the standing feet lie across: -1 (right) to 1 (left)
    double pitch;     //  multipeds: the spine's pitch off the plan, fore up, radians
    double incline;   //  upright bodies: forward into a climb, radians
    double bank;      //  upright bodies: towards the inside of a turn (left +), radians
    double dip;       //  the gait's rhythm: 1 as a foot lands, 0 half a step away
    double target;    //  the highest the pivot may be (along the plan's up, from nominal)
    double height;    //  ... and where it is
    double top;       //  the highest the standing legs allow it, and never above the rest
    double low;       //  the lowest they allow it (-INFINITY: any), so as not to bend
                      //  below reach.min
    double ease;      //  how much rhythm the body has: 0 while it sets off or comes to rest
                      //  and a step beyond, rising to 1 over the next two
    double base;      //  the pivot's height along gravity's up, its own height 0
    double lean;      //  how much of a move along the plan's up is along gravity's (>= 0.5)
    uint64_t standing; //  bit i: foot i on the ground
} s_frame_t;

typedef struct
{
    ff_walk_t *walk;
    const ff_rig_t *rig;
    ff_frame_t rest;   //  the rig's own frame
    int count;         //  frames solved: start_frame + k
    s_frame_t *f;
    double *work;      //  scratch for the filters
    double *gentle;    //  count: the height regularised as the walk's ends want it
    ff_vec3 offset;    //  the pivot from the feet's rest centroid, in the rig's coordinates
    double leg;        //  the mean leg length
    double slack;      //  how far inside its reach a leg is kept: the keys' rounding
    ff_vec3 gravity_up;
    int cursor[FF_RIG_MAX_FEET];
} s_solve_t;

//  -------------------------------------------------------------------------
//  Small helpers

static double
s_frame_at (const s_solve_t *self, int k)
{
    double frame = self->walk->start_frame + k;
    return frame < self->walk->end_frame ? frame : self->walk->end_frame;
}

//  Foot i's key point at frame k as linear playback gives it; frames must
//  come in increasing order between calls to s_rewind.
static ff_vec3
s_foot (s_solve_t *self, int i, int k)
{
    return ff__track_at (&self->walk->feet[i], s_frame_at (self, k), &self->cursor[i], NULL);
}

static void
s_rewind (s_solve_t *self)
{
    for (int i = 0; i < FF_RIG_MAX_FEET; i++)
        self->cursor[i] = 0;
}

//  A moving average of values[0..count) (every `stride` doubles) over
//  2 half + 1 frames: linear in count, by a running sum. Beyond the walk
//  the values are held (`trend` false: a level, as a sway) or carried on
//  by their reflection through the end value (`trend` true: a path, whose
//  average must not pull its ends along it).
static void
s_box (double *values, int count, size_t stride, int half, bool trend, double *work)
{
    if (half < 1 || count < 2)
        return;
    //  work[j]: the sum of the first j values of the held sequence, which
    //  starts `half` frames before the walk
    int total = count + 2 * half;
    work[0] = 0;
    for (int j = 0; j < total; j++) {
        int k = j - half;
        double v;
        if (k >= 0 && k < count)
            v = values[(size_t) k * stride];
        else {
            int edge = k < 0 ? 0 : count - 1;
            int mirror = 2 * edge - k;
            mirror = mirror < 0 ? 0 : mirror >= count ? count - 1 : mirror;
            double e = values[(size_t) edge * stride];
            v = trend ? 2 * e - values[(size_t) mirror * stride] : e;
        }
        work[j + 1] = work[j] + v;
    }
    for (int k = 0; k < count; k++)
        values[(size_t) k * stride] = (work[k + 2 * half + 1] - work[k]) / (2 * half + 1);
}

//  The same three times (a bell of three boxes): its result's slope
//  changes gently, by at most 3/4 of the values' slope change over a box.
static void
s_smooth (double *values, int count, size_t stride, int half, bool trend, double *work)
{
    for (int pass = 0; pass < 3; pass++)
        s_box (values, count, stride, half, trend, work);
}

#define S_FIELD(self, k, member) ((double *) &(self)->f[k].member)
#define S_STRIDE (sizeof (s_frame_t) / sizeof (double))
_Static_assert (sizeof (s_frame_t) % sizeof (double) == 0, "s_frame_t is a row of doubles");

//  The pose of the body at frame k, as solved so far.
static void
s_pose (const s_solve_t *self, int k, ff_vec3 *pos, ff_quat_t *q)
{
    const s_frame_t *f = &self->f[k];
    ff_vec3 side = ff_quat_apply (f->plan, self->rest.side);
    ff_vec3 up = ff_quat_apply (f->plan, self->rest.up);
    *q = f->turn;
    ff_vec3 p = ff_v3_add (f->centroid, ff_quat_apply (f->plan, self->offset));
    p = ff_v3_madd (p, up, f->height);
    p = ff_v3_madd (p, side, self->rig->sway / 2 * f->lateral * (0.5 + 0.5 * f->ease));
    *pos = ff_v3_add (p, f->shift);
}

//  The body's rotation at every frame from its plan, pitch, lean and bank
//  (once they are known: every pose reads it). Pitching fore up is a
//  negative turn about side (side = up x forward), leaning forward a
//  positive one; banking left is a negative turn about forward.
static void
s_orient (s_solve_t *self)
{
    for (int k = 0; k < self->count; k++) {
        s_frame_t *f = &self->f[k];
        if (f->incline == f->pitch && f->bank == 0) {
            f->turn = f->plan;
            continue;
        }
        ff_vec3 side = ff_quat_apply (f->plan, self->rest.side);
        ff_vec3 forward = ff_quat_apply (f->plan, self->rest.forward);
        ff_quat_t turn = ff_quat_multiply (ff_quat_axis_angle (side, f->incline - f->pitch),
                                           ff_quat_axis_angle (forward, -f->bank));
        f->turn = ff_quat_multiply (turn, f->plan);
    }
}

//  How far along `up` a hip may move for its leg to be at most `most` long:
//  d is hip minus foot. Sets *over when no move can do it (the foot too far
//  across), and gives the move that brings the hip level with the foot.
static double
s_reach (ff_vec3 d, ff_vec3 up, double most, bool *over)
{
    double along = ff_v3_dot (d, up);
    double across2 = ff_v3_len2 (d) - along * along;
    if (across2 > most * most) {
        *over = true;
        return -along;
    }
    return -along + sqrt (most * most - across2);
}

//  How far along `up` a hip must move for its leg to be at least `least`
//  long (d as above): -INFINITY when the foot lies that far across already.
static double
s_least (ff_vec3 d, ff_vec3 up, double least)
{
    double along = ff_v3_dot (d, up);
    double across2 = ff_v3_len2 (d) - along * along;
    if (across2 >= least * least)
        return -INFINITY;
    return -along + sqrt (least * least - across2);
}

//  -------------------------------------------------------------------------
//  The stages

//  The plan's rotation at every frame: the body keys' rotations, spherically
//  interpolated on a smooth step between them; an aligned body's roll off
//  gravity's up drawn back (on floors and slopes; a wall's body keeps its).
static void
s_plan (s_solve_t *self, ff_vec3 gravity_up)
{
    const ff_track_t *body = &self->walk->body;
    bool aligned = self->rig->body_mode == FF_BODY_ALIGNED;
    int c = 0;
    for (int k = 0; k < self->count; k++) {
        double frame = s_frame_at (self, k);
        while (c + 1 < body->count && body->keys[c + 1].frame <= frame)
            c++;
        ff_quat_t q = ff_euler_xyz_to_quat (body->keys[c].rot);
        if (c + 1 < body->count && frame > body->keys[c].frame) {
            const ff_key_t *a = &body->keys[c], *b = &body->keys[c + 1];
            double t = (frame - a->frame) / (b->frame - a->frame);
            q = ff_quat_slerp (q, ff_euler_xyz_to_quat (b->rot), t * t * (3 - 2 * t));
        }
        ff_vec3 up = ff_quat_apply (q, self->rest.up);
        ff_vec3 forward = ff_quat_apply (q, self->rest.forward);
        ff_vec3 across = ff_v3_cross (forward, gravity_up);
        if (aligned && ff_v3_dot (up, gravity_up) > 0.5 && ff_v3_len2 (across) > 1e-6) {
            across = ff_v3_normalize (across);
            up = ff_v3_normalize (ff_v3_madd (up, across, -FF__BODY_ROLL_TO_UP
                                                              * ff_v3_dot (up, across)));
            ff_frame_t frame_now = ff_frame_make (up, forward, forward);
            q = ff_frame_rotation (&self->rest, &frame_now);
        }
        self->f[k].plan = q;
    }
}

//  Which feet stand at each frame (not strictly inside one of their swings),
//  and the gait's rhythm: a cosine dip a step wide about each landing.
static void
s_gait (s_solve_t *self, int lead_in, int settle)
{
    ff_walk_t *walk = self->walk;
    uint64_t all = self->rig->foot_count >= 64 ? UINT64_MAX
                                               : ((uint64_t) 1 << self->rig->foot_count) - 1;
    for (int k = 0; k < self->count; k++)
        self->f[k].standing = all, self->f[k].dip = 0;
    double width = walk->frames_per_step;
    for (int k = 0; k < self->count; k++) {
        //  (counted from the end of a lead-in and to the start of a settle:
        //  the body sets off and comes to rest gently)
        int from_start = k - 2 * lead_in, to_end = self->count - 1 - 2 * settle - k;
        int end = from_start < to_end ? from_start : to_end;
        double t = fmax (0, fmin (1, (end - width) / (2 * width)));
        self->f[k].ease = t * t * (3 - 2 * t);
    }
    for (int s = 0; s < walk->step_count; s++) {
        const ff_step_t *step = &walk->steps[s];
        int from = (int) floor (step->start_frame - walk->start_frame) + 1;
        int to = (int) ceil (step->end_frame - walk->start_frame) - 1;
        for (int k = from < 0 ? 0 : from; k <= to && k < self->count; k++)
            self->f[k].standing &= ~((uint64_t) 1 << step->foot);
        int land = (int) lround (step->end_frame - walk->start_frame);
        int reach = (int) ceil (width / 2);
        for (int k = land - reach; k <= land + reach; k++) {
            if (k < 0 || k >= self->count)
                continue;
            double x = (k - land) / (width / 2);
            if (fabs (x) < 1)
                self->f[k].dip = fmax (self->f[k].dip, 0.5 * (1 + cos (FF_PI * x)));
        }
    }
}

//  Carried by the feet: their centroid averaged over a gait cycle; swayed
//  towards the standing ones.
static void
s_carry (s_solve_t *self, int lead_in, int settle)
{
    const ff_rig_t *rig = self->rig;
    s_rewind (self);
    for (int k = 0; k < self->count; k++) {
        s_frame_t *f = &self->f[k];
        ff_vec3 sum = ff_v3 (0, 0, 0);
        double lateral = 0;
        int standing = 0;
        for (int i = 0; i < rig->foot_count; i++) {
            sum = ff_v3_add (sum, s_foot (self, i, k));
            if (f->standing >> i & 1) {
                double x = ff_v3_dot (ff_v3_sub (rig->feet[i].hip, rig->pivot), self->rest.side);
                lateral += x > 0 ? 1 : x < 0 ? -1 : 0;
                standing++;
            }
        }
        f->centroid = ff_v3_scale (sum, 1.0 / rig->foot_count);
        f->lateral = standing ? lateral / standing : 0;
    }
    int cycle = self->walk->frames_per_step * rig->group_count;
    int half = (cycle + 1) / 2;
    //  (the settle's frames are the warp's: the path's average ends before
    //  them, on the feet's centroid itself)
    //  and so are the lead-in's: it starts at the first lift
    int path = self->count - settle - lead_in;
    for (int axis = 0; axis < 3; axis++)
        s_smooth (S_FIELD (self, lead_in, centroid) + axis, path, S_STRIDE, half, true,
                  self->work);
    s_smooth (S_FIELD (self, 0, lateral), self->count, S_STRIDE,
              (self->walk->frames_per_step + 3) / 4, false, self->work);
}

//  With a lead-in: the body's path from the first lift (frame lead_in)
//  played faster and faster over the first 2 x lead_in frames, its rate
//  rising linearly from 0 to 1: frame t reads the path at lead_in + t^2 /
//  (4 lead_in), which reaches frame 2 lead_in at t = 2 lead_in with the
//  path's own pace. So the body sets off from rest over the standing feet
//  (the path's first value, their centroid) and gathers speed evenly.
static void
s_set_off (s_solve_t *self, int lead_in)
{
    if (lead_in < 1)
        return;
    int span = 2 * lead_in;
    double *x = self->gentle, *work = self->work;
    for (int axis = 0; axis < 3; axis++) {
        for (int k = 0; k <= span && k < self->count; k++)
            x[k] = S_FIELD (self, k, centroid)[axis];
        for (int k = 0; k <= span && k < self->count; k++) {
            double at = lead_in + (double) k * k / (4.0 * lead_in);
            int i = (int) floor (at);
            double a = at - i;
            work[k] = i + 1 <= span ? x[i] * (1 - a) + x[i + 1] * a : x[span];
        }
        for (int k = 0; k <= span && k < self->count; k++)
            S_FIELD (self, k, centroid)[axis] = work[k];
    }
}

//  After a closing step: the body's path played slower and slower over the
//  last 2 x settle frames, its rate falling linearly from 1 to 0, so that
//  it covers `settle` frames of the path in twice that time and arrives,
//  at the walk's end, where the path ended (over the feet, standing) with
//  no speed left. The path itself was made `settle` frames shorter.
static void
s_settle (s_solve_t *self, int settle)
{
    if (settle < 1)
        return;
    int n = self->count;
    double span = 2 * settle;
    double from = (n - 1) - span; //  where the slowing starts
    if (from < 0)
        return;
    //  the warped frames read the path as it was: copy it first
    double *x = self->gentle, *work = self->work; //  count each, free until the heights
    for (int axis = 0; axis < 3; axis++) {
        for (int k = 0; k < n; k++)
            x[k] = S_FIELD (self, k, centroid)[axis];
        for (int k = (int) ceil (from); k < n; k++) {
            double t = k - from;
            double at = from + t - t * t / (2 * span);
            int i = (int) floor (at);
            double a = at - i;
            work[k] = i + 1 < n ? x[i] * (1 - a) + x[i + 1] * a : x[n - 1];
        }
        for (int k = (int) ceil (from); k < n; k++)
            S_FIELD (self, k, centroid)[axis] = work[k];
    }
}

//  Upright bodies lean into what they walk: forward into a climb (a third
//  of its steps' slope, as a walker's does), back going down, and towards
//  the inside of a turn as its speed and the turn ask (atan (v w / g)),
//  each at most FF__BODY_MAX_LEAN, smoothed over half a step and changing
//  by at most FF__BODY_LEAN_RATE a frame.
static void
s_lean (s_solve_t *self, ff_vec3 gravity_up)
{
    if (self->rig->body_mode != FF_BODY_UPRIGHT || self->count < 3)
        return;
    ff_walk_t *walk = self->walk;
    int half = (walk->frames_per_step + 1) / 2;
    double most = FF__BODY_MAX_LEAN * FF_DEG, rate = FF__BODY_LEAN_RATE * FF_DEG;
    //  the climb: each step's, from where its foot lifted to where it landed
    //  (both on the ground: the feet's centroid would count their lifting),
    //  from its lift until the next step's
    //  (steps are recorded in the order they lift)
    double climb = 0;
    for (int k = 0, s = 0; k < self->count; k++) {
        for (; s < walk->step_count && walk->steps[s].start_frame - walk->start_frame <= k; s++) {
            const ff_step_t *step = &walk->steps[s];
            ff_vec3 run = ff_v3_sub (step->end, step->start);
            double rise = ff_v3_dot (run, gravity_up);
            double level = ff_v3_len (ff_v3_reject (run, gravity_up));
            if (level >= 0.1 * walk->rig.step_length) //  not a step in place
                climb = fmax (-most, fmin (most, atan (rise / level) / 3));
        }
        self->f[k].incline = climb;
    }
    for (int k = 0; k < self->count; k++) {
        int a = k - half < 0 ? 0 : k - half, b = k + half >= self->count ? self->count - 1 : k + half;
        s_frame_t *f = &self->f[k];
        double level = ff_v3_len (ff_v3_reject (ff_v3_sub (self->f[b].centroid,
                                                            self->f[a].centroid),
                                                 gravity_up));
        //  the turn: the plan's heading from a to b, over the time between
        ff_vec3 fa = ff_quat_apply (self->f[a].plan, self->rest.forward);
        ff_vec3 fb = ff_quat_apply (self->f[b].plan, self->rest.forward);
        double turned = atan2 (ff_v3_dot (ff_v3_cross (fa, fb), gravity_up), ff_v3_dot (fa, fb));
        double seconds = (b - a) / walk->fps;
        double speed = level / fmax (seconds, 1e-9);
        f->bank = b > a ? fmax (-most, fmin (most, atan (speed * turned / seconds / 9.81))) : 0;
    }
    for (int pass = 0; pass < 2; pass++) {
        s_smooth (S_FIELD (self, 0, incline), self->count, S_STRIDE, half, false, self->work);
        s_smooth (S_FIELD (self, 0, bank), self->count, S_STRIDE, half, false, self->work);
    }
    for (int k = 1; k < self->count; k++) { //  the rate, forward then back
        s_frame_t *f = &self->f[k], *e = &self->f[k - 1];
        f->incline = fmax (e->incline - rate, fmin (e->incline + rate, f->incline));
        f->bank = fmax (e->bank - rate, fmin (e->bank + rate, f->bank));
    }
}

//  The most the pivot may rise along the plan's up at frame k, for every
//  standing leg to keep within its reach at the pose solved so far (its
//  height taken as 0). *fore and *hind: the same for the legs ahead of the
//  pivot and behind it alone (INFINITY when none stands). Counts the legs
//  that cannot reach at all in *over.
static double
s_top (s_solve_t *self, int k, double *fore, double *hind, int *over, double *low)
{
    const ff_rig_t *rig = self->rig;
    s_frame_t *f = &self->f[k];
    double height = f->height;
    f->height = 0;
    ff_vec3 pos;
    ff_quat_t q;
    s_pose (self, k, &pos, &q);
    f->height = height;
    ff_vec3 up = ff_quat_apply (f->plan, self->rest.up);
    double top = INFINITY;
    *fore = *hind = INFINITY;
    if (low)
        *low = -INFINITY;
    for (int i = 0; i < rig->foot_count; i++) {
        ff_vec3 foot = s_foot (self, i, k);
        if (!(f->standing >> i & 1))
            continue;
        ff_vec3 local = ff_v3_sub (rig->feet[i].hip, rig->pivot);
        ff_vec3 hip = ff_v3_add (pos, ff_quat_apply (q, local));
        bool cannot = false;
        double most = s_reach (ff_v3_sub (hip, foot), up,
                               rig->reach_max * rig->feet[i].leg_length - self->slack, &cannot);
        *over += cannot;
        top = fmin (top, most);
        if (low)
            *low = fmax (*low, s_least (ff_v3_sub (hip, foot), up,
                                        rig->reach_min * rig->feet[i].leg_length + self->slack));
        double z = ff_v3_dot (local, self->rest.forward);
        if (z > 0)
            *fore = fmin (*fore, most);
        else if (z < 0)
            *hind = fmin (*hind, most);
    }
    return top;
}

//  Multipeds: the spine pitched so that the fore legs and the hind legs each
//  keep their reach; smoothed over a step, held where one end has no leg down.
static void
s_pitch (s_solve_t *self)
{
    const ff_rig_t *rig = self->rig;
    double fore = 0, hind = 0;
    int fores = 0, hinds = 0;
    for (int i = 0; i < rig->foot_count; i++) {
        double z = ff_v3_dot (ff_v3_sub (rig->feet[i].hip, rig->pivot), self->rest.forward);
        if (z > 0)
            fore += z, fores++;
        else if (z < 0)
            hind += z, hinds++;
    }
    if (!fores || !hinds)
        return;
    double span = fore / fores - hind / hinds;
    s_rewind (self);
    int unused = 0;
    double last = 0;
    for (int k = 0; k < self->count; k++) {
        double tf, th;
        s_top (self, k, &tf, &th, &unused, NULL);
        if (isfinite (tf) && isfinite (th))
            last = fmax (-FF__BODY_MAX_PITCH, fmin (FF__BODY_MAX_PITCH, atan ((tf - th) / span)));
        self->f[k].pitch = last;
    }
    s_smooth (S_FIELD (self, 0, pitch), self->count, S_STRIDE,
              (self->walk->frames_per_step + 1) / 2, false, self->work);
}

//  The convex hull's nearest point to p, seen in a plane: pts[0..n), n >= 3.
//  False when p is inside (or the hull is degenerate).
typedef struct
{
    double x, y;
} s_point_t;

static double
s_cross2 (s_point_t o, s_point_t a, s_point_t b)
{
    return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
}

static int
s_by_xy (const void *pa, const void *pb)
{
    const s_point_t *a = pa, *b = pb;
    return a->x < b->x ? -1 : a->x > b->x ? 1 : (a->y < b->y ? -1 : a->y > b->y);
}

static bool
s_outside_hull (s_point_t *pts, int n, s_point_t p, s_point_t *nearest)
{
    qsort (pts, (size_t) n, sizeof *pts, s_by_xy);
    s_point_t hull[2 * FF_RIG_MAX_FEET + 1];
    int h = 0;
    for (int i = 0; i < n; i++) { //  the monotone chain, lower then upper
        while (h >= 2 && s_cross2 (hull[h - 2], hull[h - 1], pts[i]) <= 0)
            h--;
        hull[h++] = pts[i];
    }
    for (int i = n - 2, lower = h + 1; i >= 0; i--) {
        while (h >= lower && s_cross2 (hull[h - 2], hull[h - 1], pts[i]) <= 0)
            h--;
        hull[h++] = pts[i];
    }
    h--; //  the first point closes it
    if (h < 3)
        return false;
    bool inside = true;
    double best = INFINITY;
    for (int i = 0; i < h; i++) {
        s_point_t a = hull[i], b = hull[(i + 1) % h];
        if (s_cross2 (a, b, p) < 0)
            inside = false;
        double dx = b.x - a.x, dy = b.y - a.y, len2 = dx * dx + dy * dy;
        double t = len2 > 0 ? ((p.x - a.x) * dx + (p.y - a.y) * dy) / len2 : 0;
        t = fmax (0, fmin (1, t));
        s_point_t q = {a.x + t * dx, a.y + t * dy};
        double d2 = (q.x - p.x) * (q.x - p.x) + (q.y - p.y) * (q.y - p.y);
        if (d2 < best)
            best = d2, *nearest = q;
    }
    return !inside;
}

//  Multipeds on floors and slopes: the centre of mass, seen along gravity's
//  up, kept inside the standing feet's polygon (by a margin of 4% of the
//  leg) by the least shift across gravity, smoothed; a few rounds, as
//  smoothing gives some of each shift back.
static void
s_balance (s_solve_t *self, ff_vec3 gravity_up)
{
    const ff_rig_t *rig = self->rig;
    if (rig->foot_count < 3)
        return;
    ff_frame_t plane = ff_frame_make (gravity_up, self->rest.forward, self->rest.side);
    ff_vec3 com = ff_v3_sub (rig->com, rig->pivot);
    double margin = 0.04 * self->leg;
    for (int round = 0; round < 8; round++) {
        s_rewind (self);
        for (int k = 0; k < self->count; k++) {
            s_frame_t *f = &self->f[k];
            s_point_t pts[FF_RIG_MAX_FEET];
            int n = 0;
            for (int i = 0; i < rig->foot_count; i++) {
                ff_vec3 foot = s_foot (self, i, k);
                if (f->standing >> i & 1)
                    pts[n++] = (s_point_t){ff_v3_dot (foot, plane.side),
                                           ff_v3_dot (foot, plane.forward)};
            }
            if (n < 3 || ff_v3_dot (ff_quat_apply (f->plan, self->rest.up), gravity_up) < 0.5)
                continue;
            ff_vec3 pos;
            ff_quat_t q;
            s_pose (self, k, &pos, &q);
            ff_vec3 mass = ff_v3_add (pos, ff_quat_apply (q, com));
            s_point_t p = {ff_v3_dot (mass, plane.side), ff_v3_dot (mass, plane.forward)}, near = p;
            if (!s_outside_hull (pts, n, p, &near))
                continue;
            double dx = near.x - p.x, dy = near.y - p.y, d = sqrt (dx * dx + dy * dy);
            if (!(d > 0))
                continue;
            double go = (d + margin) / d;
            f->shift = ff_v3_madd (ff_v3_madd (f->shift, plane.side, dx * go), plane.forward,
                                   dy * go);
        }
        for (int axis = 0; axis < 3; axis++)
            s_smooth (S_FIELD (self, 0, shift) + axis, self->count, S_STRIDE,
                      (self->walk->frames_per_step + 3) / 4, false, self->work);
    }
}

//  The lower envelope of the parabolas c (t - j)^2 + v[j] over every j,
//  at every t: out[t] = min_j (v[j] + c (t - j)^2), in linear time (the
//  distance transform of Felzenszwalb and Huttenlocher). v and out may be
//  the same array; where holds count ints, bounds count + 1 doubles.
static void
s_envelope (const double *v, double *out, int count, double c, int *where, double *bounds)
{
    int hull = 0;
    where[0] = 0;
    bounds[0] = -INFINITY;
    bounds[1] = INFINITY;
    for (int q = 1; q < count; q++) {
        double cross;
        for (;;) { //  bounds[0] is -inf: it ends at the first parabola at the latest
            int p = where[hull];
            cross = ((v[q] + c * (double) q * q) - (v[p] + c * (double) p * p))
                    / (2 * c * (q - p));
            if (cross > bounds[hull])
                break;
            hull--;
        }
        hull++;
        where[hull] = q;
        bounds[hull] = cross;
        bounds[hull + 1] = INFINITY;
    }
    //  read it off left to right (out may alias v: keep what is still read)
    int k = 0;
    for (int t = 0; t < count; t++) {
        while (bounds[k + 1] < t)
            k++;
        int p = where[k];
        double d = t - p;
        bounds[count + 1 + t] = v[p] + c * d * d; //  (scratch beyond the hull's bounds)
    }
    for (int t = 0; t < count; t++)
        out[t] = bounds[count + 1 + t];
}

//  The regularisation of Lasry and Lions on frames: below `values` (every
//  stride doubles) wherever they are, and with a second difference within
//  +-limit. An infimal convolution with the parabola (limit / 4) t^2, then a
//  supremal one with (limit / 2) t^2: the first is below the values and
//  bends up no faster than limit / 2, the second below the first's values
//  bends down no faster than limit and keeps that. Each is a lower
//  envelope of parabolas, linear in count. scratch: 4 count + 2 doubles.
static void
s_regularise (double *values, int count, size_t stride, double limit, double *scratch)
{
    if (!(limit > 0) || count < 3)
        return;
    double *line = scratch, *bounds = scratch + count;
    int *where = (int *) (scratch + 3 * count + 2);
    for (int t = 0; t < count; t++)
        line[t] = values[(size_t) t * stride];
    s_envelope (line, line, count, limit / 4, where, bounds);
    //  max_j (u[j] - c (t - j)^2) = -min_j (-u[j] + c (t - j)^2)
    for (int t = 0; t < count; t++)
        line[t] = -line[t];
    s_envelope (line, line, count, limit / 2, where, bounds);
    for (int t = 0; t < count; t++)
        values[(size_t) t * stride] = -line[t];
}

//  The height: as high as the standing legs allow, never above the rest
//  height, dipped in the gait's rhythm by `bob` below the best the legs
//  allow around it (but never so low that a standing leg bends below
//  reach.min, where the others allow it), then regularised twice: to
//  FF__BODY_ACCELERATION, and gently (FF__BODY_END_ACCELERATION, on the
//  height off the path) for the walk's ends, where the body starts from
//  rest and comes back to it; the two blended by the ease. Then every
//  standing leg is checked at the solved pose (the pitch, the sway and the
//  blend move hips too): where one still overreaches, the target there is
//  lowered, where one is bent below its minimum it is raised, and the
//  height solved again. Regularised as heights along gravity's up, the
//  pivot's whole height (the feet's path over hills and its own dip): that
//  is what accelerates.
static void
s_regularise_blend (s_solve_t *self, double limit, double gentle, double bound)
{
    //  (the gentle one regularises the height off the path, not the path's
    //  own climb: the path sets off and comes to rest by its own warps,
    //  and on a slope it accelerates upward as it gathers speed, which a
    //  bound gentler than that would answer by sinking ever lower under it)
    for (int k = 0; k < self->count; k++) {
        s_frame_t *f = &self->f[k];
        self->gentle[k] = f->lean * f->target;
        f->height = f->base + self->gentle[k];
    }
    s_regularise (S_FIELD (self, 0, height), self->count, S_STRIDE, limit, self->work);
    s_regularise (self->gentle, self->count, 1, gentle, self->work);
    //  blended, and once more to the bound itself: the blend's own bends
    //  (where the ease turns) may pass it
    for (int k = 0; k < self->count; k++) {
        s_frame_t *f = &self->f[k];
        f->height = f->ease * f->height + (1 - f->ease) * (f->base + self->gentle[k]);
    }
    s_regularise (S_FIELD (self, 0, height), self->count, S_STRIDE, bound, self->work);
    for (int k = 0; k < self->count; k++) {
        s_frame_t *f = &self->f[k];
        f->height = (f->height - f->base) / f->lean;
    }
}

static int
s_heights (s_solve_t *self, int *bent)
{
    const ff_rig_t *rig = self->rig;
    ff_walk_t *walk = self->walk;
    double per_frame = self->leg / (walk->fps * walk->fps);
    //  a tenth in hand: the regularisation is exact only between frames' parabolas
    double limit = 0.85 * FF__BODY_ACCELERATION * per_frame;
    double gentle = 0.85 * FF__BODY_END_ACCELERATION * per_frame;
    double bound = 0.92 * FF__BODY_ACCELERATION * per_frame; //  the keys' rounding in hand
    int over = 0;
    double fore, hind;
    s_rewind (self);
    for (int k = 0; k < self->count; k++) {
        s_frame_t *f = &self->f[k];
        f->height = 0;
        ff_vec3 pos;
        ff_quat_t q;
        s_pose (self, k, &pos, &q);
        f->base = ff_v3_dot (pos, self->gravity_up);
        f->lean = fmax (0.5, ff_v3_dot (ff_quat_apply (f->plan, self->rest.up), self->gravity_up));
        f->top = f->height = fmin (0, s_top (self, k, &fore, &hind, &over, &f->low));
    }
    //  the rhythm: a dip by bob below the best the legs allow within half a
    //  step either side
    //  (a sliding maximum: the frames whose heights no later one passes,
    //  in a queue, linear however long a step)
    int half = (walk->frames_per_step + 1) / 2;
    int *queue = (int *) self->gentle, head = 0, tail = 0; //  count ints fit in count doubles
    for (int k = 0, next = 0; k < self->count; k++) {
        for (; next <= k + half && next < self->count; next++) {
            while (tail > head && self->f[queue[tail - 1]].height <= self->f[next].height)
                tail--;
            queue[tail++] = next;
        }
        while (queue[head] < k - half)
            head++;
        double best = self->f[queue[head]].height;
        s_frame_t *f = &self->f[k];
        f->target = fmin (f->height, best - rig->bob * f->dip * f->ease);
        //  the dip never bends a standing leg below its reach's minimum
        //  (where both can be kept: else the longest wins)
        if (f->low <= f->top)
            f->target = fmax (f->target, f->low);
    }
    s_regularise_blend (self, limit, gentle, bound);
    //  Every standing leg checked at the solved pose: where one overreaches
    //  the target is lowered, where one bends below its minimum (the
    //  regularisation pulled the body down there for a neighbour's sake)
    //  raised, if the other legs let it; and the height solved again.
    for (int round = 0; round < 8; round++) {
        bool moved = false;
        s_rewind (self);
        for (int k = 0; k < self->count; k++) {
            s_frame_t *f = &self->f[k];
            double low;
            double top = s_top (self, k, &fore, &hind, &(int){0}, &low);
            if (f->height > top) {
                f->target = fmin (f->target, f->height - (f->height - top) * 1.5 - 1e-6);
                moved = true;
            } else if (f->height < low && low <= fmin (top, f->top)) {
                f->target = fmin (fmin (top, f->top),
                                  f->target + (low - f->height) * 1.5 + 1e-6);
                moved = true;
            }
        }
        if (!moved)
            break;
        s_regularise_blend (self, limit, gentle, bound);
    }
    //  what is left bent: legs the others would not let straighten
    s_rewind (self);
    for (int k = 0; k < self->count; k++) {
        double low;
        s_top (self, k, &fore, &hind, &(int){0}, &low);
        *bent += self->f[k].height < low - self->slack;
    }
    return over;
}

//  -------------------------------------------------------------------------

int
ff__body_solve (ff_walk_t *walk, ff_vec3 gravity_up, int lead_in, int settle,
                ff__tolerance_t tolerance, ff__body_warn_fn *warn, void *arg)
{
    const ff_rig_t *rig = &walk->rig;
    if (walk->body.count < 2 || !(walk->end_frame > walk->start_frame))
        return 0; //  standing still: the plan is the body
    s_solve_t self = {.walk = walk, .rig = rig, .gravity_up = gravity_up};
    self.rest = ff_frame_make (rig->up, rig->forward, rig->forward);
    double span = walk->end_frame - walk->start_frame;
    self.count = (int) floor (span) + 1 + (span - floor (span) > 1e-9);
    int filter = self.count + 2 * walk->frames_per_step * rig->group_count + 8;
    if (filter < 4 * self.count + 2) //  s_regularise's scratch
        filter = 4 * self.count + 2;
    self.f = calloc ((size_t) self.count, sizeof *self.f);
    self.work = malloc ((size_t) filter * sizeof *self.work);
    self.gentle = malloc ((size_t) self.count * sizeof *self.gentle);
    ff__sample_t *samples = malloc ((size_t) self.count * sizeof *samples);
    ff_track_t body = {0};
    int rc = -1;
    if (!self.f || !self.work || !self.gentle || !samples)
        goto done;
    ff_vec3 centre = ff_v3 (0, 0, 0);
    for (int i = 0; i < rig->foot_count; i++) {
        centre = ff_v3_add (centre, rig->feet[i].rest);
        self.leg += rig->feet[i].leg_length / rig->foot_count;
    }
    self.offset = ff_v3_sub (rig->pivot, ff_v3_scale (centre, 1.0 / rig->foot_count));
    self.slack = fmin (tolerance.position / 10, 1e-4 * self.leg) + 1e-6 * self.leg;

    s_plan (&self, gravity_up);
    int settling = settle >= 1 && 3 * settle < self.count ? settle : 0;
    int leading = lead_in >= 1 && 3 * (lead_in + settling) < self.count ? lead_in : 0;
    s_gait (&self, leading, settling);
    s_carry (&self, leading, settling);
    s_set_off (&self, leading);
    s_settle (&self, settling);
    s_lean (&self, gravity_up);
    s_orient (&self);
    if (rig->body_mode == FF_BODY_ALIGNED) {
        s_pitch (&self);
        s_orient (&self);
    }
    s_balance (&self, gravity_up);
    int bent = 0;
    int over = s_heights (&self, &bent);
    if (over && warn) {
        char text[200];
        snprintf (text, sizeof text,
                  "a standing leg could not keep within its reach (the foot too far across for "
                  "the leg's length) %d times: the body was held as low as it goes",
                  over);
        warn (arg, text);
    }
    if (bent && warn) {
        char text[240];
        snprintf (text, sizeof text,
                  "a standing leg bent below reach.min (%g of its length) in %d frames: its foot "
                  "stands too high beside the others' for the body to rise off it (shorter steps "
                  "there would keep it)",
                  rig->reach_min, bent);
        warn (arg, text);
    }
    for (int k = 0; k < self.count; k++) {
        ff__sample_t *s = &samples[k];
        s->frame = s_frame_at (&self, k);
        s_pose (&self, k, &s->pos, &s->q);
        s->euler = ff_quat_to_euler_xyz (s->q, k ? &samples[k - 1].euler : NULL);
    }
    //  a tenth of the walk's tolerance, and at most 0.01% of the leg: a
    //  small rig's body accelerates little, and its keys' rounding must not
    //  add to that
    ff__tolerance_t fine = {fmin (tolerance.position / 10, 1e-4 * self.leg),
                            tolerance.degrees / 2};
    //  (the slack above keeps the legs within reach through this rounding)
    if (ff__keys_reduce (samples, self.count, fine, &body))
        goto done;
    free (walk->body.keys);
    walk->body = body;
    body.keys = NULL;
    rc = 0;
done:
    free (body.keys);
    free (self.f);
    free (self.work);
    free (self.gentle);
    free (samples);
    return rc;
}
