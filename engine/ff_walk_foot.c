/*  ff_walk_foot.c - the natural style's stance roll and designed swing
    (ff_walk_foot.h). */
#include "ff_walk_foot.h"
#include "ff_walk_sole.h"

#include <stdlib.h>
#include <string.h>

//  Ground samples a swing keeps for its check; past this many (a terrain
//  far denser than the foot) every other one is kept.
#define S_SLAB_MAX (1 << 18)

typedef struct
{
    ff_vec3 p;
    double u;  //  along the swing's chord, from the lift: the ground is sorted by it
    bool rest; //  ground the foot stands on at lift or landing: it may touch, not enter
} s_ground_t;

struct ff__foot_work
{
    ff__sample_t *samples;
    double *toe_up; //  each sample's pitch, toe up, in degrees (the toes flex at the ball)
    int sample_count, sample_capacity;
    s_ground_t *ground, *scratch; //  (scratch: the sort's other half)
    int ground_count, ground_capacity, ground_stride, ground_seen, scratch_capacity;
};

ff__foot_work_t *
ff__foot_work_new (void)
{
    return calloc (1, sizeof (ff__foot_work_t));
}

void
ff__foot_work_destroy (ff__foot_work_t **self_p)
{
    if (self_p && *self_p) {
        free ((*self_p)->samples);
        free ((*self_p)->toe_up);
        free ((*self_p)->ground);
        free ((*self_p)->scratch);
        free (*self_p);
        *self_p = NULL;
    }
}

//  -------------------------------------------------------------------------
//  Poses

ff__plant_t
ff__plant_make (const ff_frame_t *rest_frame, ff_vec3 point, ff_vec3 normal, ff_vec3 forward)
{
    ff_frame_t frame = ff_frame_make (normal, forward, forward);
    ff__plant_t plant = {point, frame.up, frame.forward, ff_frame_rotation (rest_frame, &frame)};
    return plant;
}

//  The plant pitched toe up by `degrees` (toe down when negative) about the
//  point `along` the foot from its key point.
static void
s_pitched (const ff__plant_t *plant, double along, double degrees, ff_vec3 *pos, ff_quat_t *q)
{
    //  side = up x forward; a right-handed turn about it takes the toe down
    ff_vec3 side = ff_v3_normalize (ff_v3_cross (plant->normal, plant->forward));
    ff_quat_t r = ff_quat_axis_angle (side, -degrees * FF_DEG);
    ff_vec3 pivot = ff_v3_madd (plant->point, plant->forward, along);
    *pos = ff_v3_add (pivot, ff_quat_apply (r, ff_v3_sub (plant->point, pivot)));
    *q = ff_quat_multiply (r, plant->q);
}

void
ff__foot_strike_pose (const ff_sole_t *sole, const ff__plant_t *plant, double degrees,
                      ff_vec3 *pos, ff_quat_t *q)
{
    s_pitched (plant, -sole->heel, degrees, pos, q);
}

void
ff__foot_heel_off_pose (const ff_sole_t *sole, const ff__plant_t *plant, double degrees,
                        ff_vec3 *pos, ff_quat_t *q)
{
    s_pitched (plant, sole->ball, -degrees, pos, q);
}

//  Smooth step: 0 to 1 with zero slope at both ends.
static double
s_smooth (double t)
{
    t = fmax (0, fmin (1, t));
    return t * t * (3 - 2 * t);
}

//  The swing's forward progress: 0 to 1 with zero speed, acceleration and
//  jerk at both ends (the septic smooth step, one speed peak at the middle).
//  Gentler at the ends than minimum jerk's quintic, so that a swing whose
//  motion is squeezed between a lift-only start and a set-down-only end
//  still leaves and meets the ground at under a tenth of its mean speed.
static double
s_ease (double t)
{
    t = fmax (0, fmin (1, t));
    double t2 = t * t;
    return t2 * t2 * (35 + t * (-84 + t * (70 - 20 * t)));
}

//  -------------------------------------------------------------------------
//  Samples

static int
s_begin (ff__foot_work_t *work)
{
    work->sample_count = 0;
    return 0;
}

//  Append a sample, its Euler angles unwrapped against the one before (or
//  against `previous` for the first).
static int
s_sample (ff__foot_work_t *work, double frame, ff_vec3 pos, ff_quat_t q, double toe_up,
          const ff_vec3 *previous)
{
    if (work->sample_count == work->sample_capacity) {
        int capacity = work->sample_capacity ? 2 * work->sample_capacity : 64;
        ff__sample_t *samples = realloc (work->samples, (size_t) capacity * sizeof *samples);
        if (samples)
            work->samples = samples;
        double *pitch = samples ? realloc (work->toe_up, (size_t) capacity * sizeof *pitch) : NULL;
        if (!pitch)
            return -1;
        work->toe_up = pitch;
        work->sample_capacity = capacity;
    }
    work->toe_up[work->sample_count] = toe_up;
    const ff_vec3 *before =
        work->sample_count ? &work->samples[work->sample_count - 1].euler : previous;
    ff__sample_t *s = &work->samples[work->sample_count++];
    s->frame = frame;
    s->pos = pos;
    s->q = q;
    s->euler = ff_quat_to_euler_xyz (q, before);
    return 0;
}

//  The frames a stretch [from, to] is sampled at: its ends and every whole
//  frame between.
typedef double (s_pose_fn) (void *arg, double frame, ff_vec3 *pos, ff_quat_t *q);

static int
s_sample_stretch (ff__foot_work_t *work, double from, double to, s_pose_fn *pose, void *arg,
                  const ff_vec3 *previous)
{
    ff_vec3 pos;
    ff_quat_t q;
    double toe_up = pose (arg, from, &pos, &q);
    if (s_sample (work, from, pos, q, toe_up, previous))
        return -1;
    for (double f = floor (from) + 1; f < to; f += 1) {
        toe_up = pose (arg, f, &pos, &q);
        if (s_sample (work, f, pos, q, toe_up, previous))
            return -1;
    }
    if (to > from) {
        toe_up = pose (arg, to, &pos, &q);
        if (s_sample (work, to, pos, q, toe_up, previous))
            return -1;
    }
    return 0;
}

static const ff_vec3 *
s_last_rot (const ff_track_t *track)
{
    return track->count ? &track->keys[track->count - 1].rot : NULL;
}

//  -------------------------------------------------------------------------
//  Stance

typedef struct
{
    const ff_sole_t *sole;
    const ff__plant_t *plant;
    double from, to;   //  the roll's frames
    double a, b;       //  its pitch from a to b degrees toe up
    double along;      //  about this point along the foot
} s_roll_t;

//  (each pose function returns the pose's pitch, toe up, in degrees)
static double
s_roll_pose (void *arg, double frame, ff_vec3 *pos, ff_quat_t *q)
{
    const s_roll_t *roll = arg;
    double t = roll->to > roll->from ? (frame - roll->from) / (roll->to - roll->from) : 1;
    double toe_up = roll->a + (roll->b - roll->a) * s_smooth (t);
    s_pitched (roll->plant, roll->along, toe_up, pos, q);
    return toe_up;
}

static int
s_roll (ff__foot_work_t *work, const ff__foot_context_t *ctx, s_roll_t *roll, ff_track_t *track)
{
    s_begin (work);
    if (s_sample_stretch (work, roll->from, roll->to, s_roll_pose, roll, s_last_rot (track)))
        return -1;
    return ff__keys_reduce (work->samples, work->sample_count, ctx->tolerance, track);
}

int
ff__foot_stance (ff__foot_work_t *work, const ff__foot_context_t *ctx, const ff__plant_t *plant,
                 double from, double to, bool strike, bool heel_off, double *heel_off_deg,
                 ff_track_t *track)
{
    const ff_sole_t *sole = &ctx->rig->sole;
    double span = fmax (0, to - from);
    double strike_len = strike ? fmin (FF__STRIKE_SLOTS * ctx->slot, 0.4 * span) : 0;
    double off_full = FF__HEEL_OFF_SLOTS * ctx->slot;
    double off_len = heel_off ? fmin (off_full, span - strike_len) : 0;
    double off_deg = heel_off && off_full > 0 ? FF__HEEL_OFF_DEG * fmin (1, off_len / off_full) : 0;
    *heel_off_deg = off_deg;
    if (strike_len > 0) {
        s_roll_t roll = {sole, plant, from, from + strike_len, FF__HEEL_STRIKE_DEG, 0, -sole->heel};
        if (s_roll (work, ctx, &roll, track))
            return -1;
    }
    //  foot flat: the hold's keys are one pose, to the bit
    double flat_from = from + strike_len, flat_to = to - off_len;
    ff_vec3 flat_rot = ff_quat_to_euler_xyz (plant->q, s_last_rot (track));
    const ff_key_t *last = track->count ? &track->keys[track->count - 1] : NULL;
    if (!last || last->frame < flat_from) {
        if (ff__track_push (track, flat_from, plant->point, flat_rot))
            return -1;
    } else if (last->frame == flat_from)
        flat_rot = last->rot; //  the strike's last key is this pose already
    if (flat_to > flat_from && ff__track_push (track, flat_to, plant->point, flat_rot))
        return -1;
    if (off_len > 0 && off_deg > 0) {
        s_roll_t roll = {sole, plant, flat_to, to, 0, -off_deg, sole->ball};
        if (s_roll (work, ctx, &roll, track))
            return -1;
    } else if (to > flat_to && ff__track_push (track, to, plant->point, flat_rot))
        return -1;
    return 0;
}

//  -------------------------------------------------------------------------
//  Swing

typedef struct
{
    const ff__foot_context_t *ctx;
    const ff__plant_t *a, *b;
    ff_vec3 ka, kb;       //  the key point at heel-off and at heel strike
    double lift_deg;      //  the heel's height at lift (degrees)
    double lift, land;    //  frames
    ff_vec3 e1;           //  along the chord, lift to landing
    ff_vec3 e2;           //  the lift direction
    double height;        //  the bump's height
    double d0, d1;        //  lift-only start and set-down-only end (fractions of the swing)
    ff_vec3 rest_side;
} s_swing_t;

//  The rise's shape: 0 at both ends with zero slope, 1 at its peak.
static double
s_bump (double t)
{
    const double p = FF__SWING_PEAK; //  t^2 (1 - t)^3 peaks at 2/5
    const double top = p * p * (1 - p) * (1 - p) * (1 - p);
    t = fmax (0, fmin (1, t));
    return t * t * (1 - t) * (1 - t) * (1 - t) / top;
}

static double
s_progress (const s_swing_t *self, double t)
{
    double span = 1 - self->d0 - self->d1;
    return s_ease ((t - self->d0) / span);
}

static double
s_swing_pose (void *arg, double frame, ff_vec3 *pos, ff_quat_t *q)
{
    const s_swing_t *self = arg;
    double t = (frame - self->lift) / (self->land - self->lift);
    double s = s_progress (self, t);
    ff_quat_t base = ff_quat_slerp (self->a->q, self->b->q, s);
    ff_vec3 side = ff_v3_normalize (ff_quat_apply (base, self->rest_side));
    double toe_up = -self->lift_deg + (self->lift_deg + FF__HEEL_STRIKE_DEG) * s_smooth (t);
    *q = ff_quat_multiply (ff_quat_axis_angle (side, -toe_up * FF_DEG), base);
    *pos = ff_v3_madd (ff_v3_lerp (self->ka, self->kb, s), self->e2, self->height * s_bump (t));
    return toe_up;
}

//  The ground near the swing: the samples in a slab about the chord that
//  holds every pose the sole may take (the sole's radius about the key
//  point's path, up to `top` along the rise), sorted along the chord so
//  that each pose looks only at the samples within its reach.
typedef struct
{
    ff__foot_work_t *work;
    const ff_sole_t *sole;
    const ff__plant_t *a, *b;
    double contact, margin;
    ff_vec3 origin, e1, e2, e3; //  the slab's frame
    double u_lo, u_hi, v_lo, v_hi, w_half;
    ff_vec3 side[2];            //  each plant's side axis
    double u_plant[2], reach;   //  where the plants lie along the chord, the sole's reach
} s_gather_t;

//  True when p (u along the chord) lies under plant k's sole, on its plane.
static bool
s_under_plant (const s_gather_t *g, int k, ff_vec3 p, double u)
{
    if (fabs (u - g->u_plant[k]) > g->reach)
        return false; //  (most samples: far along the chord from it)
    const ff__plant_t *plant = k ? g->b : g->a;
    ff_vec3 r = ff_v3_sub (p, plant->point);
    if (ff_v3_len2 (r) > g->reach * g->reach)
        return false;
    double a = ff_v3_dot (r, plant->forward), c = ff_v3_dot (r, g->side[k]);
    double d = ff_v3_dot (r, plant->normal);
    return a >= -g->sole->heel - g->margin && a <= g->sole->length - g->sole->heel + g->margin
           && fabs (c) <= g->sole->width / 2 + g->margin && fabs (d) <= g->contact;
}

static int
s_keep_ground (s_gather_t *g, ff_vec3 p, double u)
{
    ff__foot_work_t *work = g->work;
    if (work->ground_seen++ % work->ground_stride)
        return 0;
    if (work->ground_count == work->ground_capacity) {
        if (work->ground_capacity >= S_SLAB_MAX) {
            int kept = 0;
            for (int k = 0; k < work->ground_count; k += 2)
                work->ground[kept++] = work->ground[k];
            work->ground_count = kept;
            work->ground_stride *= 2;
        } else {
            int capacity = work->ground_capacity ? 2 * work->ground_capacity : 256;
            s_ground_t *ground = realloc (work->ground, (size_t) capacity * sizeof *ground);
            if (!ground)
                return 1; //  out of memory: stop, the caller sees the count short
            work->ground = ground;
            work->ground_capacity = capacity;
        }
    }
    bool rest = s_under_plant (g, 0, p, u) || s_under_plant (g, 1, p, u);
    work->ground[work->ground_count++] = (s_ground_t){p, u, rest};
    return 0;
}

static int
s_gather_cells (void *arg, const float box[6], const float *xyz, const float *nrm,
                const uint32_t *index, uint32_t count)
{
    (void) nrm, (void) index;
    s_gather_t *g = arg;
    //  the cell at once when its box misses the slab
    ff_vec3 centre = ff_v3 ((box[0] + box[3]) * 0.5 - g->origin.x, (box[1] + box[4]) * 0.5 - g->origin.y,
                            (box[2] + box[5]) * 0.5 - g->origin.z);
    ff_vec3 half = ff_v3 ((box[3] - box[0]) * 0.5, (box[4] - box[1]) * 0.5, (box[5] - box[2]) * 0.5);
    const ff_vec3 *axes[3] = {&g->e1, &g->e2, &g->e3};
    double mid[3], spread[3];
    for (int k = 0; k < 3; k++) {
        mid[k] = ff_v3_dot (centre, *axes[k]);
        spread[k] = fabs (axes[k]->x) * half.x + fabs (axes[k]->y) * half.y + fabs (axes[k]->z) * half.z;
    }
    if (mid[0] + spread[0] < g->u_lo || mid[0] - spread[0] > g->u_hi
        || mid[1] + spread[1] < g->v_lo || mid[1] - spread[1] > g->v_hi
        || fabs (mid[2]) - spread[2] > g->w_half)
        return 0;
    for (uint32_t k = 0; k < count; k++, xyz += 3) {
        ff_vec3 p = ff_v3 (xyz[0], xyz[1], xyz[2]);
        ff_vec3 r = ff_v3_sub (p, g->origin);
        double u = ff_v3_dot (r, g->e1), v = ff_v3_dot (r, g->e2), w = ff_v3_dot (r, g->e3);
        if (u < g->u_lo || u > g->u_hi || v < g->v_lo || v > g->v_hi || fabs (w) > g->w_half)
            continue;
        if (s_keep_ground (g, p, u))
            return 1;
    }
    return 0;
}

static int
s_by_u (const void *x, const void *y)
{
    double a = ((const s_ground_t *) x)->u, b = ((const s_ground_t *) y)->u;
    return a < b ? -1 : a > b;
}

//  The ground in order along the chord: bucketed by u over [lo, hi] (the
//  slab's length), then each bucket put in order where it lies. Linear for
//  the even spread a surface gives; qsort's worst case otherwise.
#define S_BUCKETS 64
static void
s_sort_by_u (ff__foot_work_t *work, double lo, double hi)
{
    int n = work->ground_count;
    if (n < 2)
        return;
    if (work->scratch_capacity < n) {
        s_ground_t *scratch = realloc (work->scratch, (size_t) n * sizeof *scratch);
        if (!scratch) {
            qsort (work->ground, (size_t) n, sizeof *work->ground, s_by_u);
            return;
        }
        work->scratch = scratch;
        work->scratch_capacity = n;
    }
    int start[S_BUCKETS + 1] = {0};
    double scale = hi > lo ? S_BUCKETS / (hi - lo) : 0;
    for (int k = 0; k < n; k++) {
        int b = (int) ((work->ground[k].u - lo) * scale);
        start[(b < 0 ? 0 : b >= S_BUCKETS ? S_BUCKETS - 1 : b) + 1]++;
    }
    for (int b = 0; b < S_BUCKETS; b++)
        start[b + 1] += start[b];
    int fill[S_BUCKETS];
    memcpy (fill, start, sizeof fill);
    for (int k = 0; k < n; k++) {
        int b = (int) ((work->ground[k].u - lo) * scale);
        b = b < 0 ? 0 : b >= S_BUCKETS ? S_BUCKETS - 1 : b;
        work->scratch[fill[b]++] = work->ground[k];
    }
    //  each bucket in order: insertion sort, buckets being small
    for (int b = 0; b < S_BUCKETS; b++)
        for (int i = start[b] + 1; i < start[b + 1]; i++) {
            s_ground_t g = work->scratch[i];
            int j = i;
            while (j > start[b] && work->scratch[j - 1].u > g.u) {
                work->scratch[j] = work->scratch[j - 1];
                j--;
            }
            work->scratch[j] = g;
        }
    s_ground_t *swap = work->ground;
    int capacity = work->ground_capacity;
    work->ground = work->scratch;
    work->ground_capacity = work->scratch_capacity;
    work->scratch = swap;
    work->scratch_capacity = capacity;
}

//  The sole's reach about its key point, whatever its turn.
static double
s_sole_radius (const ff_sole_t *sole)
{
    return hypot (fmax (sole->heel, sole->length - sole->heel), sole->width / 2);
}

static void
s_gather (ff__foot_work_t *work, const s_swing_t *self, double top)
{
    const ff_sole_t *sole = &self->ctx->rig->sole;
    double radius = s_sole_radius (sole);
    double separation = ff_grid_separation (self->ctx->grid);
    ff_vec3 chord = ff_v3_sub (self->b->point, self->a->point);
    double length = ff_v3_len (chord);
    s_gather_t g = {.work = work,
                    .sole = sole,
                    .a = self->a,
                    .b = self->b,
                    .contact = FF__SOLE_CONTACT * sole->length / FF__SOLE_CONTACT_LENGTH,
                    .margin = 0.5 * separation};
    g.origin = self->a->point;
    g.e1 = self->e1;
    g.e2 = ff_v3_normalize (ff_v3_reject (self->e2, g.e1));
    if (ff_v3_len2 (g.e2) < 0.5)
        g.e2 = ff_frame_make (g.e1, self->e2, self->a->normal).forward;
    g.e3 = ff_v3_cross (g.e1, g.e2);
    g.side[0] = ff_v3_cross (self->a->normal, self->a->forward);
    g.side[1] = ff_v3_cross (self->b->normal, self->b->forward);
    g.u_plant[0] = 0;
    g.u_plant[1] = ff_v3_dot (chord, g.e1);
    g.reach = sole->length + g.margin;
    //  the rise (along e2) carries the key point up to top, and e2 may lean
    //  along the chord: the slab holds both
    double lean = fabs (ff_v3_dot (self->e2, g.e1)) * top;
    g.u_lo = -radius - lean;
    g.u_hi = length + radius + lean;
    //  Up to the rise's top and the sole's reach above it; below the chord,
    //  as far as a pitched sole dips (a quarter of its reach) and the
    //  clearance: ground lower than that cannot meet it.
    double rise_v = ff_v3_dot (self->e2, g.e2) * top, chord_v = ff_v3_dot (chord, g.e2);
    double pitch = 0.5 * radius; //  what a pitched sole's ends rise or dip by, at most
    g.v_lo = fmin (0, chord_v) - pitch - self->ctx->rig->clearance;
    g.v_hi = fmax (0, chord_v) + fmax (0, rise_v) + pitch;
    //  Across the chord the sole reaches half its width, and more as it
    //  turns away from the chord (the most either plant faces off it, plus
    //  the turn between them): its farther end swings out by its length
    //  times the sine of that.
    double off = 0;
    const ff__plant_t *plants[2] = {self->a, self->b};
    for (int k = 0; k < 2; k++) {
        double along = ff_v3_dot (plants[k]->forward, g.e1);
        off = fmax (off, sqrt (fmax (0, 1 - along * along)));
    }
    double turn = sqrt (fmax (0, 1 - pow (ff_v3_dot (self->a->forward, self->b->forward), 2)));
    double swing_out = fmin (1, off + turn) * fmax (sole->heel, sole->length - sole->heel);
    g.w_half = sole->width / 2 + swing_out + fabs (ff_v3_dot (chord, g.e3)) + 1e-9;
    g.u_lo = -sole->heel - lean - swing_out;
    g.u_hi = length + sole->length - sole->heel + lean + swing_out;
    ff_vec3 lo = ff_v3 (INFINITY, INFINITY, INFINITY), hi = ff_v3 (-INFINITY, -INFINITY, -INFINITY);
    for (int corner = 0; corner < 8; corner++) {
        ff_vec3 c = ff_v3_madd (g.origin, g.e1, corner & 1 ? g.u_hi : g.u_lo);
        c = ff_v3_madd (c, g.e2, corner & 2 ? g.v_hi : g.v_lo);
        c = ff_v3_madd (c, g.e3, corner & 4 ? g.w_half : -g.w_half);
        lo = ff_v3 (fmin (lo.x, c.x), fmin (lo.y, c.y), fmin (lo.z, c.z));
        hi = ff_v3 (fmax (hi.x, c.x), fmax (hi.y, c.y), fmax (hi.z, c.z));
    }
    work->ground_count = 0;
    work->ground_stride = 1;
    work->ground_seen = 0;
    ff_grid_visit_cells (self->ctx->grid, lo, hi, s_gather_cells, &g);
    s_sort_by_u (work, g.u_lo, g.u_hi);
}

//  How a path fails its clearance: the worst shortfall (how far inside its
//  clearance, plus a margin, the ground comes; 0 or less: clear), the
//  height that would clear every shortfall that height can clear, and
//  whether some shortfall lies where rising barely helps (near the lift or
//  the landing, where the rise's shape is nearly flat): those want the foot
//  to rise before moving, or to come down after.
typedef struct
{
    double deficit;
    double more;      //  height needed by the shortfalls height can clear
    bool near_lift;   //  shortfalls rising cannot clear, in the swing's first half
    bool near_land;   //  ...in its second half
} s_verdict_t;

//  Below this much rise per unit of height, a shortfall is not height's to clear.
#define S_GAIN_MIN 0.3

//  The rig's rest frame axes carried by q: forward, up and side.
typedef struct
{
    ff_vec3 forward, up, side;
} s_axes_t;

static s_axes_t
s_axes (const ff_frame_t *rest, ff_quat_t q)
{
    s_axes_t axes = {ff_quat_apply (q, rest->forward), ff_quat_apply (q, rest->up),
                     ff_quat_apply (q, rest->side)};
    return axes;
}

//  Judge one pose: pos and q, pitched toe up by toe_up degrees. The sole is
//  rigid from heel to ball; beyond the ball the toes flex, so a foot pitched
//  heel up (toe_up < 0) keeps them along the ball's unpitched plane.
static void
s_judge (const s_swing_t *self, const ff__foot_work_t *work, const ff_frame_t *rest, ff_vec3 pos,
         ff_quat_t q, double toe_up, double t, double margin, s_verdict_t *verdict)
{
    const ff_rig_t *rig = self->ctx->rig;
    const ff_sole_t *sole = &rig->sole;
    s_axes_t axes = s_axes (rest, q);
    s_axes_t toes = axes;
    ff_vec3 ball = ff_v3_madd (pos, axes.forward, sole->ball);
    if (toe_up < 0) {
        toes.forward = ff_v3_rotate (axes.forward, axes.side, toe_up * FF_DEG);
        toes.up = ff_v3_rotate (axes.up, axes.side, toe_up * FF_DEG);
    }
    double toe = sole->length - sole->heel, half = sole->width / 2;
    //  At the very ends the foot stands: nothing may be inside it, that is
    //  all. Between, the clearance it keeps follows its rise: the rig's
    //  wherever the rise is above half its height, less towards either end
    //  as the rise falls to nothing (a foot leaving or reaching the ground
    //  is near it); nothing is ever inside the sole.
    bool end = t <= 0 || t >= 1;
    double contact = FF__SOLE_CONTACT * sole->length / FF__SOLE_CONTACT_LENGTH + 1e-5;
    double clear = rig->clearance * fmin (1, s_bump (t) / 0.5);
    double gain = s_bump (t) * ff_v3_dot (self->e2, axes.up);
    //  only the ground within the sole's reach along the chord
    double u = ff_v3_dot (ff_v3_sub (pos, self->a->point), self->e1);
    double reach = s_sole_radius (sole) + 1e-9;
    int lo = 0, hi = work->ground_count;
    while (lo < hi) {
        int mid = (lo + hi) / 2;
        if (work->ground[mid].u < u - reach)
            lo = mid + 1;
        else
            hi = mid;
    }
    for (int k = lo; k < work->ground_count && work->ground[k].u <= u + reach; k++) {
        ff_vec3 r = ff_v3_sub (work->ground[k].p, pos);
        double a = ff_v3_dot (r, axes.forward);
        if (a < -sole->heel || a > toe + sole->length)
            continue;
        double c = ff_v3_dot (r, axes.side);
        if (fabs (c) > half)
            continue;
        //  d: the sample's height above the sole (negative: below it)
        double d;
        if (a <= sole->ball)
            d = ff_v3_dot (r, axes.up);
        else {
            ff_vec3 rb = ff_v3_sub (work->ground[k].p, ball);
            double along = ff_v3_dot (rb, toes.forward);
            if (along > toe - sole->ball)
                continue;
            d = ff_v3_dot (rb, toes.up);
        }
        if (d > FF__FOOT_HEIGHT * sole->length)
            continue; //  over the foot: the leg's to pass
        //  The ground the foot stands on at either end touches the sole as
        //  the landing judged it (ff_walk_sole.h): up to the contact
        //  tolerance above its plane, where the plane raised onto the
        //  highest support leaves a sample that was just too high to
        //  support it (on a hollow's far side, 1.25 cm under a 0.43 m sole
        //  whose tolerance is 1.67). Between, it may not be above the sole.
        double need = work->ground[k].rest ? (end ? -contact : 0) : end ? 0 : clear + margin;
        double deficit = d + need;
        if (deficit <= 0)
            continue;
        verdict->deficit = fmax (verdict->deficit, deficit);
        if (!end && gain >= S_GAIN_MIN)
            verdict->more = fmax (verdict->more, deficit / gain);
        else if (t < 0.5)
            verdict->near_lift = true;
        else
            verdict->near_land = true;

    }
}

//  The dense path in work->samples, judged.
static s_verdict_t
s_judge_samples (const s_swing_t *self, const ff__foot_work_t *work, const ff_frame_t *rest,
                 double margin)
{
    s_verdict_t verdict = {0, 0, false, false};
    for (int i = 0; i < work->sample_count; i++) {
        const ff__sample_t *s = &work->samples[i];
        double t = (s->frame - self->lift) / (self->land - self->lift);
        s_judge (self, work, rest, s->pos, s->q, work->toe_up[i], t, margin, &verdict);
    }
    return verdict;
}

//  The played-back path of the keys from index `first` on, at every frame
//  the dense path was sampled at, judged as the formats play it: Euler and
//  spherical interpolation both.
static s_verdict_t
s_judge_played (const s_swing_t *self, const ff__foot_work_t *work, const ff_frame_t *rest,
                const ff_track_t *track, int first)
{
    s_verdict_t verdict = {0, 0, false, false};
    int k = first;
    for (int i = 0; i < work->sample_count; i++) {
        double frame = work->samples[i].frame;
        while (k + 1 < track->count - 1 && track->keys[k + 1].frame < frame)
            k++;
        const ff_key_t *a = &track->keys[k], *b = &track->keys[k + 1 < track->count ? k + 1 : k];
        ff_vec3 pos;
        ff_quat_t qe, qs;
        ff__play (a, b, frame, &pos, &qe, &qs);
        double t = (frame - self->lift) / (self->land - self->lift);
        s_judge (self, work, rest, pos, qe, work->toe_up[i], t, 0, &verdict);
        s_judge (self, work, rest, pos, qs, work->toe_up[i], t, 0, &verdict);
    }
    return verdict;
}

//  Ground that rises within a sole's length beyond the toe at lift (or
//  behind the heel at landing): the foot must lift first (set down last).
static bool
s_ground_near (const s_swing_t *self, const ff__foot_work_t *work, const ff__plant_t *plant,
               bool ahead)
{
    const ff_rig_t *rig = self->ctx->rig;
    const ff_sole_t *sole = &rig->sole;
    ff_vec3 side = ff_v3_cross (plant->normal, plant->forward);
    for (int k = 0; k < work->ground_count; k++) {
        if (work->ground[k].rest)
            continue;
        ff_vec3 r = ff_v3_sub (work->ground[k].p, plant->point);
        double a = ff_v3_dot (r, plant->forward);
        bool near = ahead ? a >= sole->length - sole->heel - sole->length * 0.1
                                && a <= 2 * sole->length - sole->heel
                          : a <= -sole->heel + sole->length * 0.1 && a >= -sole->heel - sole->length;
        if (near && fabs (ff_v3_dot (r, side)) <= sole->width / 2
            && ff_v3_dot (r, plant->normal) > rig->clearance)
            return true;
    }
    return false;
}

static int
s_swing_samples (ff__foot_work_t *work, s_swing_t *self, const ff_track_t *track)
{
    s_begin (work);
    return s_sample_stretch (work, self->lift, self->land, s_swing_pose, self, s_last_rot (track));
}

int
ff__foot_swing (ff__foot_work_t *work, const ff__foot_context_t *ctx, const ff__plant_t *a,
                double lift_deg, const ff__plant_t *b, double lift, double land, ff_track_t *track,
                ff__swing_t *swing)
{
    const ff_rig_t *rig = ctx->rig;
    const ff_sole_t *sole = &rig->sole;
    ff_frame_t rest = ff_frame_make (rig->up, rig->forward, rig->forward);
    s_swing_t self = {.ctx = ctx,
                      .a = a,
                      .b = b,
                      .lift_deg = lift_deg,
                      .lift = lift,
                      .land = land,
                      .height = ctx->step_height,
                      .rest_side = rest.side};
    ff_quat_t q;
    ff__foot_heel_off_pose (sole, a, lift_deg, &self.ka, &q);
    ff__foot_strike_pose (sole, b, FF__HEEL_STRIKE_DEG, &self.kb, &q);
    //  the lift: the normals' mean, square to the chord (as the thesis' mid
    //  point rises), or square to the chord in the feet's plane up a wall
    ff_vec3 chord = ff_v3_sub (b->point, a->point);
    ff_vec3 e1 = ff_v3_len (chord) > 1e-9 ? ff_v3_normalize (chord) : a->forward;
    ff_vec3 lift_dir = ff_v3_normalize (ff_v3_add (a->normal, b->normal));
    if (ff_v3_len2 (lift_dir) < 0.5)
        lift_dir = a->normal;
    //  The foot rises along the ground's up (on stairs, straight up; a rise
    //  square to a climbing chord would carry it backwards), unless that lies
    //  along the step (a step straight up a wall): then square to the chord.
    ff_vec3 e2 = lift_dir;
    if (fabs (ff_v3_dot (lift_dir, e1)) > 0.95) {
        e2 = ff_v3_normalize (ff_v3_reject (lift_dir, e1));
        if (ff_v3_len2 (e2) < 0.5)
            e2 = ff_frame_make (e1, lift_dir, a->normal).forward;
        if (ff_v3_dot (e2, a->normal) + ff_v3_dot (e2, b->normal) < 0)
            e2 = ff_v3_scale (e2, -1);
    }
    self.e2 = e2;
    self.e1 = e1;

    double cap = ctx->step_height + 2 * ff_v3_len (chord) + 10 * rig->clearance;
    double top = ctx->step_height * 1.5;
    s_gather (work, &self, top);
    if (s_ground_near (&self, work, a, true))
        self.d0 = 0.2;
    if (s_ground_near (&self, work, b, false))
        self.d1 = 0.2;
    //  The played path lies within the reducer's tolerance of the dense
    //  one: judge the dense path that much stricter, then the keys exactly.
    //  (the default tolerance's margin, whatever the walk's: a walk made
    //  with key_tolerance 0, every frame a key, is then the very path the
    //  default walk's keys stray from, which is how the tests measure them)
    double margin = FF_WALK_KEY_TOLERANCE + sole->length * FF_WALK_KEY_DEGREES * FF_DEG;
    s_verdict_t verdict = {0, 0, false, false};
    for (int round = 0; round < 12; round++) {
        if (s_swing_samples (work, &self, track))
            return -1;
        verdict = s_judge_samples (&self, work, &rest, margin);
        if (verdict.deficit <= 0)
            break;
        //  near an end, rise before moving or come down after; elsewhere, rise higher
        bool changed = false;
        if (verdict.near_lift && self.d0 < 0.4)
            self.d0 += 0.1, changed = true;
        if (verdict.near_land && self.d1 < 0.4)
            self.d1 += 0.1, changed = true;
        if (verdict.more > 0 && self.height < cap) {
            self.height = fmin (cap, self.height + verdict.more * 1.02 + 1e-6);
            changed = true;
            if (self.height > top) {
                top = self.height * 1.5;
                s_gather (work, &self, top);
            }
        }
        if (!changed)
            break;
    }
    int first = track->count - 1;
    for (int round = 0;; round++) {
        if (ff__keys_reduce (work->samples, work->sample_count, ctx->tolerance, track))
            return -1;
        //  Every sample a key (a swing of few frames): the keys play the
        //  samples themselves at every frame, so judging them exactly is
        //  judging the playback, under either interpolation; when the
        //  stricter judgement above passed, so does this one.
        if (track->count - first == work->sample_count) {
            if (round > 0 || verdict.deficit > 0)
                verdict = s_judge_samples (&self, work, &rest, 0);
        } else
            verdict = s_judge_played (&self, work, &rest, track, first);
        if (verdict.deficit <= 0 || round == 3 || !(verdict.more > 0) || self.height >= cap)
            break;
        self.height = fmin (cap, self.height + verdict.more * 1.02 + 1e-6);
        track->count = first + 1;
        if (s_swing_samples (work, &self, track))
            return -1;
    }
    memset (swing, 0, sizeof *swing);
    swing->height = self.height;
    swing->shortfall = fmax (0, verdict.deficit);
    swing->lift_first = self.d0 > 0;
    swing->set_down_last = self.d1 > 0;
    double best = -INFINITY;
    for (int i = 0; i < work->sample_count; i++) {
        double h = ff_v3_dot (ff_v3_sub (work->samples[i].pos, a->point), e2);
        double along = ff_v3_dot (ff_v3_sub (work->samples[i].pos, a->point), e1);
        double base = ff_v3_len (chord) > 1e-9 ? along / ff_v3_len (chord) : 0;
        h -= ff_v3_dot (chord, e2) * fmax (0, fmin (1, base));
        if (h > best) {
            best = h;
            swing->apex = work->samples[i].pos;
        }
    }
    return 0;
}
