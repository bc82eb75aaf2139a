/*  ff_walk.c - walk generation. The shape of the algorithm is described in
    ff_walk.h; the reasons for its details are given where they are made.
*/
#include "ff_walk.h"
#include "ff_walk_body.h"
#include "ff_walk_foot.h"
#include "ff_walk_keys.h"
#include "ff_walk_sole.h"
#include "ff_walk_upper.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

//  Swing samples this near either end of the chord (as a fraction of it) are
//  the ground the foot leaves from or lands on, not an obstacle to clear.
#define S_SWING_END_BAND 0.1
//  Samples a swing's scan keeps for after it; past this many (a very dense
//  terrain) a second pass streams them instead.
#define S_SWING_SAMPLES_MAX 4096

typedef struct
{
    ff_hit_t hit;     //  the sample the foot stands on
    ff_quat_t orient; //  its orientation relative to the rig's rest frame
    ff_vec3 rest;     //  rest offset from the feet's rest centroid (side, up, forward)
    //  the natural style: the sole's pose, since when it stands there, and
    //  whether it got there by a swing (then its stance opens with a heel strike)
    ff__plant_t plant;
    double landed;
    bool struck;
    //  (natural) where the walk's plan put it: the target it was aimed at,
    //  held within S_PLAN_SLACK of where it landed. The track's centre is
    //  set across by these, not by the landings, so a landing's error (a
    //  sample's rounding, the ground's pull) is not handed on to the next
    //  foot as its aim.
    ff_vec3 planned;
} s_foot_t;

//  How far, across the track, a foot's planned place may lie from where it
//  landed, in rest spacings of the feet (0.5: 10 cm for the biped): farther
//  than that the ground moved the foot (an obstacle, a narrowing), and the
//  plan follows it.
#define S_PLAN_SLACK 0.5

typedef struct
{
    const ff_grid_t *grid;
    const ff_rig_t *rig;
    ff_walk_params_t params;
    ff_walk_t *walk;
    ff_frame_t rest_frame; //  the rig as authored
    ff_vec3 world_up;      //  the placed rig's up: an upright body keeps it
    double length, height; //  step length and height
    s_foot_t feet[FF_RIG_MAX_FEET];
    int group_size[FF_RIG_MAX_FEET];
    ff_vec3 body_offset;   //  pivot from the rest centroid (side, up, forward)
    ff_vec3 up;            //  the body's up now
    ff_vec3 heading;       //  the body's forward now, perpendicular to up
    struct s_swing *swing; //  the clearance scan's working space (big: not on the stack)
    double drift;          //  where the planned track lies across the ground, from the centroid
    int waypoint;          //  the next waypoint of a path
    bool stop;             //  the walk ends after the current step
    bool natural;          //  the natural style (else the thesis')
    int capped;                            //  steps whose turn was held back
    int capped_steps[8];                   //  ...the first of them
    double capped_most;                    //  ...by this much at most (degrees)
    int settle; //  (natural) frames the body takes to come to rest after the closing step
    int lead_in; //  (natural) frames the body takes to set off before the first lift
    ff__sole_work_t *sole_work;
    ff__foot_work_t *foot_work;
    ff__foot_context_t foot;
} s_walker_t;

ff_walk_params_t
ff_walk_params_default (void)
{
    ff_walk_params_t params = {.steps = 8,
                               .step_length = NAN,
                               .step_height = NAN,
                               .frames_per_step = 12,
                               .start_frame = 1,
                               .fps = 24,
                               .max_turn = 30,
                               .style = -1,
                               .key_tolerance = NAN};
    return params;
}

void
ff_walk_destroy (ff_walk_t **self_p)
{
    if (self_p && *self_p) {
        ff_walk_t *self = *self_p;
        for (int f = 0; f < FF_RIG_MAX_FEET; f++)
            free (self->feet[f].keys);
        free (self->body.keys);
        for (int n = 0; n < FF_RIG_MAX_NODES; n++)
            free (self->nodes[n].keys);
        free (self->steps);
        free (self);
        *self_p = NULL;
    }
}

//  -------------------------------------------------------------------------
//  Small helpers

static void s_warn (s_walker_t *self, const char *format, ...)
    __attribute__ ((format (printf, 2, 3)));

static void
s_warn (s_walker_t *self, const char *format, ...)
{
    ff_walk_t *walk = self->walk;
    if (walk->warning_count >= FF_WALK_MAX_WARNINGS)
        return;
    char *text = walk->warnings[walk->warning_count++];
    if (walk->warning_count == FF_WALK_MAX_WARNINGS) {
        snprintf (text, sizeof walk->warnings[0], "more warnings were left out");
        return;
    }
    va_list args;
    va_start (args, format);
    vsnprintf (text, sizeof walk->warnings[0], format, args);
    va_end (args);
}

//  The body stage's warnings, as the walk's.
static void
s_warn_text (void *arg, const char *text)
{
    s_warn (arg, "%s", text);
}

static int
s_push_step (ff_walk_t *walk, const ff_step_t *step)
{
    if (walk->step_count == walk->step_capacity) {
        int capacity = walk->step_capacity ? walk->step_capacity * 2 : 64;
        ff_step_t *steps = realloc (walk->steps, (size_t) capacity * sizeof *steps);
        if (!steps)
            return -1;
        walk->steps = steps;
        walk->step_capacity = capacity;
    }
    walk->steps[walk->step_count++] = *step;
    return 0;
}

//  A vector's components in a frame, and back.
static ff_vec3
s_in_frame (const ff_frame_t *frame, ff_vec3 v)
{
    return ff_v3 (ff_v3_dot (v, frame->side), ff_v3_dot (v, frame->up),
                  ff_v3_dot (v, frame->forward));
}

static ff_vec3
s_from_frame (const ff_frame_t *frame, ff_vec3 c)
{
    return ff_v3_add (ff_v3_add (ff_v3_scale (frame->side, c.x), ff_v3_scale (frame->up, c.y)),
                      ff_v3_scale (frame->forward, c.z));
}

static ff_vec3
s_centroid (const s_walker_t *self)
{
    ff_vec3 sum = ff_v3 (0, 0, 0);
    for (int i = 0; i < self->rig->foot_count; i++)
        sum = ff_v3_add (sum, self->feet[i].hit.point);
    return ff_v3_scale (sum, 1.0 / self->rig->foot_count);
}

//  The feet's mean normal, or `fallback` where they cancel out (legs braced
//  on opposite walls).
static ff_vec3
s_mean_normal (const s_walker_t *self, ff_vec3 fallback)
{
    ff_vec3 sum = ff_v3 (0, 0, 0);
    for (int i = 0; i < self->rig->foot_count; i++)
        sum = ff_v3_add (sum, self->feet[i].hit.normal);
    ff_vec3 n = ff_v3_normalize (sum);
    return ff_v3_len2 (n) > 0.5 && ff_v3_len (sum) > 0.1 * self->rig->foot_count ? n : fallback;
}

//  A foot standing on its sample, facing along the heading.
static ff_quat_t
s_foot_orientation (const s_walker_t *self, ff_vec3 normal, ff_vec3 heading)
{
    ff_frame_t frame = ff_frame_make (normal, heading, self->up);
    return ff_frame_rotation (&self->rest_frame, &frame);
}

static ff_vec3
s_next_euler (ff_quat_t q, const ff_track_t *track)
{
    const ff_vec3 *previous = track->count ? &track->keys[track->count - 1].rot : NULL;
    return ff_quat_to_euler_xyz (q, previous);
}

//  -------------------------------------------------------------------------
//  The body

static ff_frame_t
s_body_frame (const s_walker_t *self)
{
    return ff_frame_make (self->up, self->heading, self->rest_frame.forward);
}

static int
s_key_body (s_walker_t *self, double frame)
{
    ff_frame_t body = s_body_frame (self);
    ff_vec3 pos = ff_v3_add (s_centroid (self), s_from_frame (&body, self->body_offset));
    ff_quat_t q = ff_frame_rotation (&self->rest_frame, &body);
    return ff__track_push (&self->walk->body, frame, pos, s_next_euler (q, &self->walk->body));
}

//  After feet moved: the body's up (upright keeps the world's; aligned takes
//  the feet's mean normal) and its heading carried onto the new up.
static void
s_update_body (s_walker_t *self, ff_vec3 heading)
{
    if (self->rig->body_mode == FF_BODY_ALIGNED)
        self->up = s_mean_normal (self, self->up);
    ff_vec3 h = ff_v3_normalize (ff_v3_reject (heading, self->up));
    if (ff_v3_len2 (h) < 0.5)
        h = ff_v3_normalize (ff_v3_reject (self->heading, self->up));
    if (ff_v3_len2 (h) < 0.5)
        h = ff_frame_make (self->up, self->heading, self->rest_frame.forward).forward;
    self->heading = h;
}

//  -------------------------------------------------------------------------
//  The swing: how high the mid point must be

typedef struct s_swing
{
    ff_vec3 start, e1, e2, e3, lift;
    double chord, foot_radius, margin, b;
    uint32_t skip_a, skip_b;
    double ceiling_v; //  the lowest thing overhead, above the chord (infinite: none)
    double allow;     //  the highest the mid may rise without meeting it
    double need;      //  (second pass) the lowest the mid may be to clear the ground
    bool second_pass; //  ceiling_v is known: fold obstacles into `need` directly
    int count;        //  obstacles kept for after the scan, when ceiling_v is known
    double t[S_SWING_SAMPLES_MAX], v[S_SWING_SAMPLES_MAX];
    bool overflow;
} s_swing_t;

//  The arc rises env (t) = 4 t (1 - t) of its height above the chord at t.
static inline double
s_envelope (double t)
{
    return 4 * t * (1 - t);
}

static int
s_swing_visit (void *arg, const float box[6], const float *xyz, const float *nrm,
               const uint32_t *index, uint32_t count)
{
    s_swing_t *swing = arg;
    //  Skip the cell at once when its samples' box misses the slab: beside the
    //  swing's plane, before or after the chord, or wholly under the ground
    //  the foot could touch.
    ff_vec3 centre =
        ff_v3 ((box[0] + box[3]) * 0.5 - swing->start.x, (box[1] + box[4]) * 0.5 - swing->start.y,
               (box[2] + box[5]) * 0.5 - swing->start.z);
    ff_vec3 half =
        ff_v3 ((box[3] - box[0]) * 0.5, (box[4] - box[1]) * 0.5, (box[5] - box[2]) * 0.5);
    const ff_vec3 *axes[3] = {&swing->e1, &swing->e2, &swing->e3};
    double mid[3], spread[3];
    for (int k = 0; k < 3; k++) {
        mid[k] = ff_v3_dot (centre, *axes[k]);
        spread[k] =
            fabs (axes[k]->x) * half.x + fabs (axes[k]->y) * half.y + fabs (axes[k]->z) * half.z;
    }
    double t_lo = S_SWING_END_BAND * swing->chord, t_hi = (1 - S_SWING_END_BAND) * swing->chord;
    if (mid[0] + spread[0] < t_lo || mid[0] - spread[0] > t_hi
        || fabs (mid[2]) - spread[2] > swing->foot_radius || mid[1] + spread[1] < -swing->margin)
        return 0;
    for (uint32_t k = 0; k < count; k++, xyz += 3, nrm += 3) {
        ff_vec3 r =
            ff_v3 (xyz[0] - swing->start.x, xyz[1] - swing->start.y, xyz[2] - swing->start.z);
        double t = ff_v3_dot (r, swing->e1) / swing->chord;
        if (t <= S_SWING_END_BAND || t >= 1 - S_SWING_END_BAND)
            continue;
        if (fabs (ff_v3_dot (r, swing->e3)) > swing->foot_radius)
            continue;
        if (index[k] == swing->skip_a || index[k] == swing->skip_b)
            continue;
        double v = ff_v3_dot (r, swing->e2);
        bool ceiling =
            nrm[0] * swing->lift.x + nrm[1] * swing->lift.y + nrm[2] * swing->lift.z < -0.3;
        double envelope = s_envelope (t) * swing->b;
        if (ceiling) {
            //  facing down and above the chord: the swing must pass beneath it
            if (v > 0 && !swing->second_pass) {
                swing->ceiling_v = fmin (swing->ceiling_v, v);
                swing->allow = fmin (swing->allow, (v - swing->margin) / envelope);
            }
            continue;
        }
        if (v + swing->margin <= 0)
            continue; //  well under the chord: it cannot touch the swing
        if (swing->second_pass) {
            if (v < swing->ceiling_v)
                swing->need = fmax (swing->need, (v + swing->margin) / envelope);
        } else if (swing->count < S_SWING_SAMPLES_MAX) {
            swing->t[swing->count] = t;
            swing->v[swing->count] = v;
            swing->count++;
        } else
            swing->overflow = true;
    }
    return 0;
}

//  The mid point of a swing from `from` to `to`: the chord's midpoint raised
//  along the mean of the two normals by the step height, and further where
//  something between them (within the foot's radius of the swing's plane)
//  would come within the clearance of the arc lift-mid-land (taken as the
//  parabola through the three keys). Samples facing down, above the chord
//  (the underside of something overhead), hide whatever lies beyond them and
//  bound the arc from above: the step height gives way to them, the ground
//  does not.
static ff_vec3
s_swing_mid (s_walker_t *self, int step, int foot, const ff_hit_t *from, const ff_hit_t *to,
             ff_vec3 ground_up)
{
    const ff_rig_t *rig = self->rig;
    ff_vec3 chord = ff_v3_sub (to->point, from->point);
    ff_vec3 middle = ff_v3_lerp (from->point, to->point, 0.5);
    ff_vec3 lift = ff_v3_normalize (ff_v3_add (from->normal, to->normal));
    if (ff_v3_len2 (lift) < 0.5)
        lift = ground_up;
    double length = ff_v3_len (chord);
    if (length < 1e-9)
        return ff_v3_madd (middle, lift, self->height);

    s_swing_t *swing = self->swing;
    swing->start = from->point;
    swing->chord = length;
    swing->e1 = ff_v3_scale (chord, 1.0 / length);
    swing->e2 = ff_v3_normalize (ff_v3_reject (lift, swing->e1));
    if (ff_v3_len2 (swing->e2) < 0.5)
        swing->e2 = ff_frame_make (swing->e1, ground_up, self->up).forward;
    swing->b = ff_v3_dot (lift, swing->e2);
    if (swing->b < 0.3) {
        //  the normals point along the step (a step straight up a wall): lift
        //  square to the chord instead, or the arc would not rise at all
        lift = swing->e2;
        swing->b = 1;
    }
    swing->e3 = ff_v3_cross (swing->e1, swing->e2);
    swing->lift = lift;
    swing->foot_radius = rig->foot_radius;
    swing->margin = rig->clearance;
    swing->skip_a = from->index;
    swing->skip_b = to->index;

    double cap = self->height + 2 * length + 10 * swing->margin;
    double height = self->height, need = 0, allow = INFINITY;
    for (int round = 0; round < 4; round++) {
        //  Only what lies over the chord, under the arc's top and within the
        //  foot's radius of its plane can need clearing: the box of that slab.
        double top = height * swing->b + swing->margin, r = rig->foot_radius;
        ff_vec3 lo = ff_v3 (INFINITY, INFINITY, INFINITY);
        ff_vec3 hi = ff_v3 (-INFINITY, -INFINITY, -INFINITY);
        for (int corner = 0; corner < 8; corner++) {
            double u = (corner & 1 ? 1 - S_SWING_END_BAND : S_SWING_END_BAND) * length;
            double v = corner & 2 ? top : -swing->margin;
            double w = corner & 4 ? r : -r;
            ff_vec3 c =
                ff_v3_add (ff_v3_madd (ff_v3_madd (from->point, swing->e1, u), swing->e2, v),
                           ff_v3_scale (swing->e3, w));
            lo = ff_v3 (fmin (lo.x, c.x), fmin (lo.y, c.y), fmin (lo.z, c.z));
            hi = ff_v3 (fmax (hi.x, c.x), fmax (hi.y, c.y), fmax (hi.z, c.z));
        }
        swing->count = 0;
        swing->overflow = false;
        swing->second_pass = false;
        swing->ceiling_v = swing->allow = INFINITY;
        ff_grid_visit_cells (self->grid, lo, hi, s_swing_visit, swing);
        need = 0;
        for (int k = 0; k < swing->count; k++)
            if (swing->v[k] < swing->ceiling_v)
                need = fmax (need,
                             (swing->v[k] + swing->margin) / (s_envelope (swing->t[k]) * swing->b));
        if (swing->overflow) {
            //  more samples than kept: go over them again, now that the lowest
            //  thing overhead is known
            swing->second_pass = true;
            swing->need = need;
            ff_grid_visit_cells (self->grid, lo, hi, s_swing_visit, swing);
            need = swing->need;
        }
        allow = swing->allow;
        double wanted = fmax (need, fmin (self->height, allow));
        if (wanted > cap) {
            s_warn (self,
                    "step %d: foot %s: the swing would need to rise %.3g to clear the "
                    "terrain; it was held to %.3g",
                    step + 1, rig->feet[foot].name, wanted, cap);
            wanted = cap;
        }
        bool settled = wanted <= height * 1.0000001 || wanted >= cap;
        height = round == 0 ? wanted : fmax (height, wanted);
        if (settled)
            break;
    }
    if (need > allow)
        s_warn (self,
                "step %d: foot %s: the swing cannot clear the ground without meeting the "
                "surface above it",
                step + 1, rig->feet[foot].name);
    return ff_v3_madd (middle, lift, height);
}

//  -------------------------------------------------------------------------
//  One step

typedef struct
{
    int foot;
    ff_hit_t landing;
    double shortened;   //  what slope adaptation left of the stride (1: all of it)
    ff_vec3 ideal;      //  where the step would land on ground that went on (aim along it)
    double aim;         //  the step length aimed for
    bool has_ideal;
    ff__sole_fit_t fit; //  (natural) the sole laid there
} s_move_t;

//  Whether a landing at `point` (normal `normal`) is as far from the ideal
//  point of a step aimed `aim` long as to say nothing lies ahead: not
//  because the ideal lies behind the surface found (a wall met at its foot,
//  a concave corner, where the foot goes to the wall) nor because the
//  ground turns over an edge (over a convex edge the nearest foothold is on
//  the other face, facing another way).
static bool
s_nothing_ahead (const s_walker_t *self, const ff_hit_t *from, ff_vec3 ideal, double aim,
                 ff_vec3 point, ff_vec3 normal)
{
    ff_vec3 miss = ff_v3_sub (ideal, point);
    double distance = ff_v3_len (miss);
    //  (landings are samples: a sample or two from the ideal is not far)
    double far = fmax (0.9 * aim, 2 * ff_grid_separation (self->grid));
    bool turns = ff_v3_dot (normal, from->normal) < cos (30 * FF_DEG);
    return distance > far && !turns && ff_v3_dot (miss, normal) > -0.25 * distance;
}

//  The heading change for this step, in degrees: the constant turn, or the
//  turn towards the path's next waypoint (the path is finished when the
//  body is within half a step of its last waypoint).
static double
s_turn_for_step (s_walker_t *self, int step)
{
    const ff_walk_params_t *p = &self->params;
    if (!p->path)
        return p->turn;
    ff_frame_t body = s_body_frame (self);
    ff_vec3 position = ff_v3_add (s_centroid (self), s_from_frame (&body, self->body_offset));
    while (self->waypoint < p->path_count) {
        ff_vec3 away = ff_v3_reject (ff_v3_sub (p->path[self->waypoint], position), self->up);
        if (ff_v3_len (away) > 0.5 * self->length)
            break;
        self->waypoint++;
    }
    if (self->waypoint >= p->path_count) {
        self->stop = true;
        return 0;
    }
    (void) step;
    ff_vec3 desired =
        ff_v3_normalize (ff_v3_reject (ff_v3_sub (p->path[self->waypoint], position), self->up));
    double angle = atan2 (ff_v3_dot (ff_v3_cross (self->heading, desired), self->up),
                          ff_v3_dot (self->heading, desired))
                   / FF_DEG;
    return fmax (-p->max_turn, fmin (p->max_turn, angle));
}

//  A natural biped's step is shortened where landing its full length would
//  put the foot higher or lower than the standing one by more than its
//  legs can span: S_REACH_RISE of the range between reach.min and
//  reach.max, in leg lengths. Up or down a steep slope a walker shortens
//  its steps so, and its standing legs then stay within their reach both
//  ways (the body's solve keeps them there; it cannot when the feet stand
//  too far apart in height).
#define S_REACH_RISE 0.6

static bool
s_keeps_reach (const s_walker_t *self)
{
    return self->natural && self->rig->foot_count == 2 && self->rig->group_count == 2;
}

//  The landing shortened as above, in up to three rounds (the rise falls
//  as the foot lands nearer the standing one: in proportion, on an even
//  slope). *wanted and *shortened say what it was shortened to.
static int
s_within_reach (s_walker_t *self, int foot, const s_foot_t *f, ff_vec3 dir, double length,
                const ff_next_options_t *options, ff_hit_t *landing, double *wanted,
                double *shortened, ff_err_t *err)
{
    const ff_rig_t *rig = self->rig;
    const s_foot_t *other = &self->feet[1 - foot];
    double allowed = S_REACH_RISE * (rig->reach_max - rig->reach_min) * rig->feet[foot].leg_length;
    ff_vec3 heading = ff_v3_normalize (dir);
    for (int round = 0; round < 3; round++) {
        ff_vec3 from_other = ff_v3_sub (landing->point, other->hit.point);
        double rise = fabs (ff_v3_dot (from_other, self->world_up));
        double ahead = ff_v3_dot (from_other, heading);
        if (rise <= allowed || ahead <= 0)
            return 0;
        double less = fmax (0.5 * length, *wanted - ahead * (1 - allowed / rise));
        if (less >= *wanted - 1e-9 * length)
            return 0;
        ff_hit_t nearer;
        if (ff_grid_next_from (self->grid, &f->hit, dir, less, options, &nearer, err) != 0)
            return 0; //  (keep the full step)
        *landing = nearer;
        *wanted = less;
        *shortened = fmin (*shortened, less / length);
    }
    return 0;
}

//  Where one foot lands this step, for a stride of `stride`. 0 with *landing
//  filled, -1 when there is no foothold (a warning is left): none within
//  reach, or only ones as far from where the step should land as the step
//  is long (the terrain ends or drops away there).
static int
s_place_foot (s_walker_t *self, int step, int foot, ff_vec3 target, s_move_t *move)
{
    const s_foot_t *f = &self->feet[foot];
    ff_vec3 dir = ff_v3_sub (target, f->hit.point);
    double length = ff_v3_len (dir);
    ff_hit_t *landing = &move->landing;
    double *shortened = &move->shortened;
    *landing = f->hit;
    *shortened = 1;
    move->has_ideal = false;
    if (length < 1e-6 * self->length)
        return 0; //  already where it should be: it steps in place
    //  A target almost straight along the foot's normal (up a wall, from the
    //  floor at its foot) lies off the surface the foot is on: the next query
    //  would stretch the little of dir left along that surface to the full
    //  length and send the foot sideways. Go for the target itself instead.
    double along =
        ff_v3_len (ff_v3_reject (ff_v3_scale (dir, 1.0 / length), ff_v3_normalize (f->hit.normal)));
    if (along < 0.5) {
        ff_next_options_t near = {FF_NEXT_DEFAULT_REACH_FACTOR * length, self->rig->max_angle};
        ff_err_t err;
        int rc = ff_grid_foothold_near (self->grid, &f->hit, target, &near, landing, &err);
        if (rc == 0)
            return 0;
        s_warn (self,
                "step %d: foot %s found no foothold within reach %.3g of (%.4g %.4g %.4g); "
                "the walk ends after %d steps",
                step + 1, self->rig->feet[foot].name, near.reach, f->hit.point.x, f->hit.point.y,
                f->hit.point.z, step);
        return -1;
    }
    ff_next_options_t options = {NAN, self->rig->max_angle};
    ff_err_t err;
    int rc = ff_grid_next_from (self->grid, &f->hit, dir, length, &options, landing, &err);
    double wanted = length;
    if (rc == 0 && self->params.slope_adapt > 0) {
        ff_vec3 travel = ff_v3_sub (landing->point, f->hit.point);
        double run = ff_v3_len (travel);
        if (run > 0) {
            double grade = fabs (ff_v3_dot (travel, self->world_up)) / run;
            double factor = fmax (0.5, 1 - self->params.slope_adapt * grade);
            if (factor < 1 - 1e-9) {
                wanted = length * factor;
                *shortened = factor;
                rc = ff_grid_next_from (self->grid, &f->hit, dir, wanted, &options, landing, &err);
            }
        }
    }
    if (rc == 0 && s_keeps_reach (self))
        rc = s_within_reach (self, foot, f, dir, length, &options, landing, &wanted, shortened,
                             &err);
    //  Over a crest or into a hollow, the sample nearest the ideal point lies
    //  short of it or beyond it along the ground. Aim again, further or
    //  nearer in proportion, so the step keeps the length it was asked for.
    double aim = wanted;
    for (int round = 0; rc == 0 && round < 2; round++) {
        double got = ff_v3_len (ff_v3_sub (landing->point, f->hit.point));
        if (!(got > 0) || fabs (got - wanted) <= 0.05 * wanted)
            break;
        double again = fmax (0.5 * wanted, fmin (2 * wanted, aim * wanted / got));
        ff_hit_t retry;
        if (ff_grid_next_from (self->grid, &f->hit, dir, again, &options, &retry, &err) != 0)
            break;
        double now = ff_v3_len (ff_v3_sub (retry.point, f->hit.point));
        if (fabs (now - wanted) >= fabs (got - wanted))
            break;
        *landing = retry;
        aim = again;
    }
    //  Far from the ideal point: nothing lies ahead.
    ff_vec3 ideal;
    if (rc == 0 && ff_grid_next_ideal (&f->hit, dir, aim, &ideal, NULL) == 0) {
        move->ideal = ideal;
        move->aim = aim;
        move->has_ideal = true;
        if (s_nothing_ahead (self, &f->hit, ideal, aim, landing->point, landing->normal))
            rc = 1;
    }
    if (rc == 1) {
        s_warn (self,
                "step %d: foot %s found no foothold near where it should land (%.4g %.4g "
                "%.4g): the terrain ends or drops away; the walk ends after %d steps",
                step + 1, self->rig->feet[foot].name, ideal.x, ideal.y, ideal.z, step);
        return -1;
    }
    if (rc == 0)
        return 0;
    if (err.code == FF_EINVAL) {
        *landing = f->hit; //  the target is straight above or below: nothing to step along
        return 0;
    }
    s_warn (self,
            "step %d: foot %s found no foothold within reach %.3g of (%.4g %.4g %.4g); the "
            "walk ends after %d steps",
            step + 1, self->rig->feet[foot].name, FF_NEXT_DEFAULT_REACH_FACTOR * aim,
            f->hit.point.x, f->hit.point.y, f->hit.point.z, step);
    return -1;
}

//  Steps keep the stride asked for, within a quarter (a turn lets the
//  outside feet travel further and the inside ones less, by the turn times
//  their distance from the track), unless the ground forbids it (a corner,
//  a rise, an edge): say so, once per step.
static void
s_report_odd_strides (s_walker_t *self, int step, const s_move_t *moves, int count, double stride,
                      double turn)
{
    char list[240] = "";
    size_t used = 0;
    int odd = 0;
    double sweep = fabs (turn) * FF_DEG * self->rig->group_count;
    for (int m = 0; m < count; m++) {
        const s_foot_t *f = &self->feet[moves[m].foot];
        double got = ff_v3_len (ff_v3_sub (moves[m].landing.point, f->hit.point));
        double asked = stride * moves[m].shortened; //  slope adaptation asked for less
        //  Landings are samples: within a sample or two of the plan is the plan.
        double tolerance =
            fmax (0.25 * asked, 1.5 * ff_grid_separation (self->grid)) + sweep * fabs (f->rest.x);
        if (!(asked > 0) || fabs (got - asked) <= tolerance)
            continue;
        int n = snprintf (list + used, sizeof list - used, "%s%s %.3g", odd ? ", " : "",
                          self->rig->feet[moves[m].foot].name, got);
        if (n > 0 && (size_t) n < sizeof list - used)
            used += (size_t) n;
        odd++;
    }
    if (odd)
        s_warn (self,
                "step %d: a stride of %.3g was asked but %s travelled: the ground "
                "turns, rises or narrows here",
                step + 1, stride, list);
}

//  Key one foot's swing and record the step.
static int
s_key_swing (s_walker_t *self, int step, const s_move_t *move, ff_vec3 heading, ff_vec3 ground_up)
{
    s_foot_t *f = &self->feet[move->foot];
    ff_walk_t *walk = self->walk;
    ff_track_t *track = &walk->feet[move->foot];
    double f0 = self->params.start_frame + (double) step * self->params.frames_per_step;
    double f1 = f0 + self->params.frames_per_step;
    ff_vec3 mid = s_swing_mid (self, step, move->foot, &f->hit, &move->landing, ground_up);
    ff_quat_t land = s_foot_orientation (self, move->landing.normal, heading);

    const ff_key_t *last = &track->keys[track->count - 1];
    if (last->frame < f0 && ff__track_push (track, f0, last->pos, last->rot))
        return -1; //  the lift: the same as the landing before it
    ff_quat_t apex = ff_quat_slerp (f->orient, land, 0.5);
    if (ff__track_push (track, (f0 + f1) / 2, mid, s_next_euler (apex, track))
        || ff__track_push (track, f1, move->landing.point, s_next_euler (land, track)))
        return -1;
    ff_step_t record = {move->foot,
                        self->rig->feet[move->foot].group,
                        f->hit.point,
                        mid,
                        move->landing.point,
                        f->hit.normal,
                        move->landing.normal,
                        f0,
                        f1};
    if (s_push_step (walk, &record))
        return -1;
    f->hit = move->landing;
    f->orient = land;
    return 0;
}

//  -------------------------------------------------------------------------
//  The natural style's feet

//  A landing keeps the least step width from the planted feet of the other
//  side (s_width_shortfall's measure), to rounding.
typedef struct
{
    const s_walker_t *self;
    int foot;
    ff_vec3 side; //  the body's side axis as the foot lands
} s_width_check_t;

static bool
s_wide_enough (void *arg, ff_vec3 point)
{
    const s_width_check_t *check = arg;
    const s_walker_t *self = check->self;
    const ff_rig_t *rig = self->rig;
    int i = check->foot;
    for (int j = 0; j < rig->foot_count; j++) {
        double spacing = self->feet[i].rest.x - self->feet[j].rest.x;
        if (rig->feet[j].group == rig->feet[i].group || fabs (spacing) < 1e-9
            || self->feet[i].rest.x * self->feet[j].rest.x > 0)
            continue;
        double width = (spacing > 0 ? 1 : -1)
                       * ff_v3_dot (ff_v3_sub (point, self->feet[j].hit.point), check->side);
        if (width < rig->min_step_width * fabs (spacing) - 1e-9)
            return false;
    }
    return true;
}

//  Lay the moving foot's sole near its landing (the supported footprint
//  nearest it that keeps the step width), facing the heading it lands
//  with. True when no supported footprint is near: the fit is then the
//  least bad one, which the caller takes with a warning (or ends the walk
//  on, at the end of the ground).
static bool
s_fit_landing (s_walker_t *self, s_move_t *move, ff_vec3 heading)
{
    const ff_rig_t *rig = self->rig;
    const s_foot_t *f = &self->feet[move->foot];
    double separation = ff_grid_separation (self->grid);
    double radius = rig->sole.length + 2 * separation;
    double reach = FF_NEXT_DEFAULT_REACH_FACTOR * self->length + radius;
    s_width_check_t check = {self, move->foot, ff_frame_make (self->up, heading, heading).side};
    return ff__sole_land (self->sole_work, self->grid, &rig->sole, &f->hit, &move->landing,
                          move->landing.point, heading, radius, reach, rig->max_angle,
                          s_wide_enough, &check, &move->fit)
           != 0;
}

static int
s_any_sample (void *arg, const ff_hit_t *sample)
{
    (void) sample;
    *(bool *) arg = true;
    return 1; //  one is enough
}

//  Whether any ground lies within a sole's length beyond the toe of a fit:
//  a sole that overhangs with nothing beyond it is at the end of the ground.
static bool
s_ground_beyond (const s_walker_t *self, const ff__sole_fit_t *fit)
{
    const ff_sole_t *sole = &self->rig->sole;
    double half = 0.5 * sole->length + ff_grid_separation (self->grid);
    ff_vec3 at = ff_v3_madd (fit->point, fit->forward, sole->length - sole->heel + 0.5 * sole->length);
    ff_vec3 r = ff_v3 (half, half, half);
    bool found = false;
    ff_grid_visit_box (self->grid, ff_v3_sub (at, r), ff_v3_add (at, r), s_any_sample, &found);
    return found;
}

//  Key one foot's natural step: the stance it leaves (to its heel-off), the
//  swing to its new plant, and the step's record.
static int
s_natural_swing (s_walker_t *self, int step, const s_move_t *move)
{
    s_foot_t *f = &self->feet[move->foot];
    ff_walk_t *walk = self->walk;
    ff_track_t *track = &walk->feet[move->foot];
    double f0 = self->params.start_frame + self->lead_in
                + (double) step * self->params.frames_per_step;
    double f1 = f0 + self->params.frames_per_step;
    //  The duty factor: a foot stands that part of a gait cycle, so its swing
    //  is the rest of it, centred in the step's slot; the slots keep the
    //  rhythm (a biped's 0.6: the swing is 0.8 of its slot, and both feet
    //  stand a tenth of the cycle either side of it)
    const ff_rig_t *rig = self->rig;
    double swing_frames = (1 - rig->duty_factor) * rig->group_count * self->params.frames_per_step;
    //  (to a thousandth of a frame: the duty factor is a float32, and 0.6
    //  should lift at 2.2, not 2.2000003)
    double inset = fmax (0, round ((self->params.frames_per_step - swing_frames) * 500) / 1000);
    f0 += inset;
    f1 -= inset;
    double lift_deg;
    if (ff__foot_stance (self->foot_work, &self->foot, &f->plant, f->landed, f0, f->struck, true,
                         &lift_deg, track))
        return -1;
    ff__plant_t to =
        ff__plant_make (&self->rest_frame, move->fit.point, move->fit.normal, move->fit.forward);
    ff__swing_t swing;
    if (ff__foot_swing (self->foot_work, &self->foot, &f->plant, lift_deg, &to, f0, f1, track,
                        &swing))
        return -1;
    if (swing.shortfall > 0)
        s_warn (self,
                "step %d: foot %s: the swing comes %.3g inside its clearance of the ground "
                "(it was held to a height of %.3g)",
                step + 1, self->rig->feet[move->foot].name, swing.shortfall, swing.height);
    ff_step_t record = {move->foot,       self->rig->feet[move->foot].group,
                        f->plant.point,   swing.apex,
                        to.point,         f->plant.normal,
                        to.normal,        f0,
                        f1};
    if (s_push_step (walk, &record))
        return -1;
    f->plant = to;
    f->landed = f1;
    f->struck = true;
    f->hit = move->fit.hit;
    f->orient = to.q;
    return 0;
}

//  -------------------------------------------------------------------------
//  Turns that never cross the feet (natural style)

//  Where the moving group's feet are aimed for a turn of `turn` degrees:
//  their rest places about the track's centre, advanced by the stride, in
//  the ground's frame turned half way.
typedef struct
{
    int group;
    double body_advance, lead;
    ff_vec3 centre, ground_up;
} s_aim_t;

//  In the natural style the track's centre is set across by the planted
//  feet, not by their centroid: on a turn the centroid lags the heading
//  (the foot ahead lies to the inside of a heading turned since it landed),
//  and aiming from it puts the outside foot onto the inside foot's line.
//  Each planted foot says where the centre lies across the heading (its
//  planned place less its rest offset); their mean is it. Planned, not
//  landed: from the landings, each landing's error would become the next
//  foot's aim, and on a side slope, where every landing is pulled
//  downhill, the step width would swing wider and narrower a step at a
//  time (0.10 to 0.35 m for the biped over hills).
static void
s_targets (const s_walker_t *self, const s_aim_t *aim, double turn, ff_vec3 targets[])
{
    ff_vec3 heading_mid = ff_v3_rotate (self->heading, self->up, turn * FF_DEG / 2);
    ff_frame_t ground = ff_frame_make (aim->ground_up, heading_mid, self->up);
    ff_vec3 centre = aim->centre;
    if (self->natural) {
        ff_vec3 side = ff_frame_make (self->up, heading_mid, heading_mid).side;
        //  The ground's forward, climbing with the slope (so strides keep
        //  their length), but square to the body's side: on ground that
        //  slopes both along and across, the heading laid on the ground
        //  leans downhill, and every foot aimed along it would land that
        //  much aside (2.7 cm a step on the bench's hills), which the
        //  planted feet then hand on as the track: the step width swung
        //  from 0.09 to 0.35 m and gentle turns were capped.
        ff_vec3 forward = ff_v3_normalize (ff_v3_reject (ground.forward, side));
        if (ff_v3_len2 (forward) > 0.5) {
            ground.forward = forward;
            ground.side = side;
            ground.up = ff_v3_cross (forward, side);
        }
        double across = 0;
        int planted = 0;
        for (int j = 0; j < self->rig->foot_count; j++) {
            if (self->rig->feet[j].group == aim->group)
                continue;
            across += ff_v3_dot (ff_v3_sub (self->feet[j].planned, centre), side)
                      - self->feet[j].rest.x;
            planted++;
        }
        if (planted)
            centre = ff_v3_madd (centre, side, across / planted);
    }
    for (int i = 0; i < self->rig->foot_count; i++) {
        if (self->rig->feet[i].group != aim->group)
            continue;
        ff_vec3 rest = self->feet[i].rest;
        ff_vec3 offset = ff_v3 (rest.x, rest.y, rest.z + aim->body_advance / 2 + aim->lead);
        targets[i] = ff_v3_add (centre, s_from_frame (&ground, offset));
    }
}

//  How far the targets come inside the least step width: the most, over
//  each moving foot and each planted foot of the other side, of the width
//  wanted (min_step_width of their rest spacing) less the width they would
//  have: the step width, square to the heading the body has when the foot
//  lands (the body's side axis then), from the planted foot. 0 or less:
//  none does.
static double
s_width_shortfall (const s_walker_t *self, int group, double turn, const ff_vec3 targets[],
                   int *foot, ff_vec3 *push)
{
    const ff_rig_t *rig = self->rig;
    ff_vec3 heading = ff_v3_rotate (self->heading, self->up, turn * FF_DEG);
    ff_vec3 side = ff_frame_make (self->up, heading, heading).side;
    double worst = -INFINITY;
    for (int i = 0; i < rig->foot_count; i++) {
        if (rig->feet[i].group != group)
            continue;
        for (int j = 0; j < rig->foot_count; j++) {
            double spacing = self->feet[i].rest.x - self->feet[j].rest.x;
            if (rig->feet[j].group == group || fabs (spacing) < 1e-9
                || self->feet[i].rest.x * self->feet[j].rest.x > 0)
                continue; //  moving with it, or on the same side
            double sign = spacing > 0 ? 1 : -1;
            double width = sign * ff_v3_dot (ff_v3_sub (targets[i], self->feet[j].hit.point), side);
            double short_by = rig->min_step_width * fabs (spacing) - width;
            if (short_by > worst) {
                worst = short_by;
                *foot = i;
                *push = ff_v3_scale (side, sign);
            }
        }
    }
    return worst;
}

//  The turn this step may make and its targets: the turn asked, or the
//  largest part of it that keeps the step width, with every target pushed
//  out to it when even no turn would not. Returns the turn taken.
static double
s_turn_within_width (s_walker_t *self, const s_aim_t *aim, double turn, ff_vec3 targets[])
{
    s_targets (self, aim, turn, targets);
    int foot = 0;
    ff_vec3 push;
    if (!self->natural || turn == 0
        || s_width_shortfall (self, aim->group, turn, targets, &foot, &push) <= 0)
        goto push_out;
    double lo = 0, hi = turn;
    for (int round = 0; round < 20; round++) {
        double mid = (lo + hi) / 2;
        s_targets (self, aim, mid, targets);
        if (s_width_shortfall (self, aim->group, mid, targets, &foot, &push) <= 0)
            lo = mid;
        else
            hi = mid;
    }
    turn = lo;
    s_targets (self, aim, turn, targets);
push_out:
    if (self->natural) {
        //  even straight on, a foot may be aimed too near (a landing rounded
        //  inwards last step): aim it out to the width
        for (int round = 0; round < self->rig->foot_count; round++) {
            double short_by = s_width_shortfall (self, aim->group, turn, targets, &foot, &push);
            if (short_by <= 1e-9)
                break;
            targets[foot] = ff_v3_madd (targets[foot], push, short_by);
        }
    }
    return turn;
}

//  The capped turns, said once at the end: which steps, by how much at most.
static void
s_note_capped (s_walker_t *self, int step, double asked, double taken)
{
    if (fabs (asked - taken) < 1e-6)
        return;
    if (self->capped < 8)
        self->capped_steps[self->capped] = step + 1;
    self->capped++;
    self->capped_most = fmax (self->capped_most, fabs (asked - taken));
}

//  After a closing step, the frames the body takes to come to rest over the
//  feet (its speed falls to 0 over twice this, evenly): 1.25 steps, so a
//  biped at 1.2 m/s and 12 frames a step slows by 0.04 m/s a frame.
#define S_SETTLE_FRAMES(frames_per_step) ((int) ceil (1.25 * (frames_per_step)))

//  Whether a walk sets off with a lead-in: a natural walk's, in which its
//  body starts from rest over its feet and gathers speed before the first
//  foot lifts (S_SETTLE_FRAMES of them).
static bool
s_leads_in (const s_walker_t *self)
{
    return self->natural;
}

static bool
s_is_biped (const s_walker_t *self)
{
    return self->rig->group_count == 2 && self->rig->foot_count == 2;
}

//  Whether step `step` is one of a natural walk's closing steps (a path's
//  walk ends where its waypoints do, which no step knows before): a
//  biped's last, after at least a cycle; a multiped's last G - 1, for its G
//  gait groups, after at least two cycles: each brings the group furthest
//  behind level with the group ahead, so that the feet stop in their rest
//  places about one centre. Not on terrain coarse for the steps (the
//  walk warns): there the groups' places are rounded to samples, and a
//  closing stride of a fraction of a step would be one of millimetres.
static bool
s_closing (const s_walker_t *self, int step)
{
    if (!self->natural || self->params.path)
        return false;
    int steps = self->params.steps, groups = self->rig->group_count;
    if (s_is_biped (self))
        return step == steps - 1 && step >= 2;
    return groups >= 2 && steps >= 3 * groups && step >= steps - (groups - 1) && step < steps
           && ff_grid_separation (self->grid) <= self->length / 3;
}

//  A multiped's closing step for `group`: how far along the heading its
//  feet lie behind the group furthest ahead (each foot measured from its
//  rest place about the feet's centroid, by the plan): the stride, and
//  where that group stands (*front).
static double
s_closing_stride (const s_walker_t *self, int group, double *front)
{
    ff_vec3 centre = s_centroid (self);
    double own = 0, ahead = -INFINITY;
    int n = 0;
    for (int i = 0; i < self->rig->foot_count; i++) {
        double a = ff_v3_dot (ff_v3_sub (self->feet[i].planned, centre), self->heading)
                   - self->feet[i].rest.z;
        if (self->rig->feet[i].group == group)
            own += a, n++;
        else
            ahead = fmax (ahead, a);
    }
    if (!n || !isfinite (ahead))
        return *front = 0;
    *front = ahead;
    return fmax (0, ahead - own / n);
}

//  Whether step `step` is a natural multiped walk's last, after which its
//  body settles over its feet as a biped's does after its closing step.
static bool
s_multiped_ends (const s_walker_t *self, int step)
{
    return self->natural && !(self->rig->group_count == 2 && self->rig->foot_count == 2)
           && !self->params.path && step == self->params.steps - 1
           && step >= 2 * self->rig->group_count - 1;
}

//  Step `step`: move one gait group. Returns 0, 1 when the walk ends here
//  (no foothold: nothing of this step is kept), -1 when out of memory.
static int
s_take_step (s_walker_t *self, int step)
{
    const ff_rig_t *rig = self->rig;
    int groups = rig->group_count, group = step % groups;
    double turn = s_turn_for_step (self, step);
    if (self->stop)
        return 1;
    //  The first cycle starts from standing: group j of G moves j/G of a
    //  stride, after which the feet are staggered as a steady walk has them.
    int j = step + 1 < groups ? step + 1 : groups;
    double stride = self->length * j / groups;
    double lead = stride * (1 - j / (2.0 * groups));
    //  Natural biped: the last step closes, half a stride that brings
    //  the group beside the other (it lands half a stride past the centroid
    //  of feet half a stride apart: its rest place about the final centre)
    //  rather than a stride ahead of it, and the walk stops standing
    //  Multipeds: each closing step lands the group level with the group
    //  ahead (lead: from the centroid, less the half advance the aim adds)
    double front = NAN;
    if (s_closing (self, step)) {
        if (s_is_biped (self)) {
            stride = self->length / 2;
            lead = stride / 4;
        } else
            stride = s_closing_stride (self, group, &front);
    }
    double body_advance = stride * self->group_size[group] / rig->foot_count;
    if (!isnan (front))
        lead = front - body_advance / 2;

    ff_vec3 ground_up = s_mean_normal (self, self->up);
    //  Steer across the ground by the planned track, not by where the feet
    //  happen to be: each landing is rounded to a sample and pulled by the
    //  slope, and without this the walk would wander (uphill, mostly).
    //  Across is measured square to the body's up and heading: on a slope
    //  the ground's own side axis tilts, and climbing would pass for drift.
    ff_vec3 across = s_body_frame (self).side;
    ff_vec3 centre = ff_v3_madd (s_centroid (self), across, self->natural ? 0 : self->drift);
    s_aim_t aim = {group, body_advance, lead, centre, ground_up};
    ff_vec3 targets[FF_RIG_MAX_FEET];
    double asked = turn;
    turn = s_turn_within_width (self, &aim, turn, targets);
    s_note_capped (self, step, asked, turn);
    ff_vec3 heading_end = ff_v3_rotate (self->heading, self->up, turn * FF_DEG);

    s_move_t moves[FF_RIG_MAX_FEET];
    int count = 0;
    for (int i = 0; i < rig->foot_count; i++) {
        if (rig->feet[i].group != group)
            continue;
        moves[count].foot = i;
        if (s_place_foot (self, step, i, targets[i], &moves[count]))
            return 1;
        count++;
    }
    s_report_odd_strides (self, step, moves, count, stride, turn);
    //  A sole laid back from an edge it would hang over may land no nearer
    //  the ideal than it stands: at the end of the ground a natural walk
    //  ends where the thesis walk does, not stepping in place. Every
    //  landing is fitted before any swing is keyed, so a walk that ends
    //  here keeps nothing of the step.
    //  So too when no footprint carries the sole and the least bad one
    //  hangs over an edge with nothing beyond it (a tread at the end of the
    //  ground), rather than stand 60% over the void.
    if (self->natural)
        for (int m = 0; m < count; m++) {
            bool least_bad = s_fit_landing (self, &moves[m], heading_end);
            const s_foot_t *f = &self->feet[moves[m].foot];
            const ff__sole_fit_t *fit = &moves[m].fit;
            if ((moves[m].has_ideal
                 && s_nothing_ahead (self, &f->hit, moves[m].ideal, moves[m].aim, fit->point,
                                     fit->normal))
                || (least_bad && fit->overhang > FF__SOLE_OVERHANG
                    && !s_ground_beyond (self, fit))) {
                ff_vec3 where = moves[m].has_ideal ? moves[m].ideal : moves[m].landing.point;
                s_warn (self,
                        "step %d: foot %s found no foothold for its sole near where it should "
                        "land (%.4g %.4g %.4g): the terrain ends or drops away; the walk ends "
                        "after %d steps",
                        step + 1, rig->feet[moves[m].foot].name, where.x, where.y, where.z,
                        step);
                return 1;
            }
            if (least_bad)
                s_warn (self,
                        "step %d: foot %s: no footprint near (%.4g %.4g %.4g) carries the whole "
                        "sole; it lands with %.0f%% of it over nothing or ground inside it",
                        step + 1, rig->feet[moves[m].foot].name, moves[m].landing.point.x,
                        moves[m].landing.point.y, moves[m].landing.point.z, 100 * fit->overhang);
        }
    ff_vec3 before = s_centroid (self);
    ff_vec3 side_end = ff_frame_make (self->up, heading_end, heading_end).side;
    for (int m = 0; m < count; m++) {
        if (self->natural) {
            if (s_natural_swing (self, step, &moves[m]))
                return -1;
            s_foot_t *f = &self->feet[moves[m].foot];
            double off = ff_v3_dot (ff_v3_sub (targets[moves[m].foot], f->hit.point), side_end);
            double slack = S_PLAN_SLACK * 2 * fabs (f->rest.x);
            f->planned = ff_v3_madd (f->hit.point, side_end, fmax (-slack, fmin (slack, off)));
        } else if (s_key_swing (self, step, &moves[m], heading_end, ground_up))
            return -1;
    }
    //  The planned track runs straight along the heading: whatever the
    //  centroid moved across it is the next step's correction, held within
    //  half a step so that an obstacle cannot wind it up.
    ff_vec3 actual = ff_v3_sub (s_centroid (self), before);
    double limit = self->length / 2;
    self->drift = fmax (-limit, fmin (limit, self->drift - ff_v3_dot (actual, across)));
    s_update_body (self, heading_end);
    self->walk->steps_done = step + 1;
    //  the body comes to rest after the last step: a closing one, or a
    //  multiped's last on terrain too coarse for closing steps (its feet
    //  stay staggered)
    if (step == self->params.steps - 1 && (s_closing (self, step) || s_multiped_ends (self, step)))
        self->settle = S_SETTLE_FRAMES (self->params.frames_per_step);
    double end = self->params.start_frame + self->lead_in
                 + (double) (step + 1) * self->params.frames_per_step;
    return s_key_body (self, end) ? -1 : 0;
}

//  -------------------------------------------------------------------------
//  Setting out

static int
s_check_params (const ff_walk_params_t *p, ff_err_t *err)
{
    if (p->steps < 0 || p->steps > FF_WALK_MAX_STEPS)
        return ff_err_set (err, FF_ELIMIT, "steps: %d is outside [0, %d]", p->steps,
                           FF_WALK_MAX_STEPS);
    if (p->frames_per_step < 1 || p->frames_per_step > 100000)
        return ff_err_set (err, FF_EINVAL, "frames_per_step: %d is outside [1, 100000]",
                           p->frames_per_step);
    if (!(p->fps >= 1 && p->fps <= 1000))
        return ff_err_set (err, FF_EINVAL, "fps: %g is outside [1, 1000]", p->fps);
    if (!(fabs (p->start_frame) <= 1e6))
        return ff_err_set (err, FF_EINVAL, "start_frame: %g is outside [-1e6, 1e6]",
                           p->start_frame);
    //  Frames are written at float32 precision, exact for halves up to 2^23.
    double last = p->start_frame + (double) p->steps * p->frames_per_step;
    if (last > FF_WALK_LAST_FRAME)
        return ff_err_set (err, FF_ELIMIT,
                           "the walk would end at frame %.0f, past the last frame "
                           "a walk may reach (%d): fewer steps or frames per step",
                           last, FF_WALK_LAST_FRAME);
    if (!(fabs (p->turn) <= 180))
        return ff_err_set (err, FF_EINVAL, "turn: %g degrees per step is outside [-180, 180]",
                           p->turn);
    if (!isnan (p->step_length) && !(p->step_length > 0 && p->step_length <= 1000))
        return ff_err_set (err, FF_EINVAL, "step_length: %g is outside (0, 1000]", p->step_length);
    if (!isnan (p->step_height) && !(p->step_height >= 0 && p->step_height <= 1000))
        return ff_err_set (err, FF_EINVAL, "step_height: %g is outside [0, 1000]", p->step_height);
    if (!(p->slope_adapt >= 0 && p->slope_adapt <= 10))
        return ff_err_set (err, FF_EINVAL, "slope_adapt: %g is outside [0, 10]", p->slope_adapt);
    if (!(p->max_turn > 0 && p->max_turn <= 180))
        return ff_err_set (err, FF_EINVAL, "max_turn: %g is outside (0, 180]", p->max_turn);
    if (p->path_count < 0 || p->path_count > FF_WALK_MAX_WAYPOINTS
        || (p->path_count > 0 && !p->path))
        return ff_err_set (err, FF_ELIMIT, "path: %d waypoints, outside [1, %d]", p->path_count,
                           FF_WALK_MAX_WAYPOINTS);
    for (int w = 0; w < p->path_count; w++)
        if (!ff_v3_is_finite (p->path[w]) || fabs (p->path[w].x) > FF_COORD_LIMIT
            || fabs (p->path[w].y) > FF_COORD_LIMIT || fabs (p->path[w].z) > FF_COORD_LIMIT)
            return ff_err_set (err, FF_EINVAL, "path[%d]: not a finite point in range", w);
    if (p->has_at
        && (!ff_v3_is_finite (p->at) || fabs (p->at.x) > FF_COORD_LIMIT
            || fabs (p->at.y) > FF_COORD_LIMIT || fabs (p->at.z) > FF_COORD_LIMIT))
        return ff_err_set (err, FF_EINVAL, "at: not a finite point in range");
    if (p->has_facing && !(ff_v3_is_finite (p->facing) && ff_v3_len (p->facing) > 1e-9))
        return ff_err_set (err, FF_EINVAL, "facing: must be a finite, non-zero vector");
    if (p->has_up && !(ff_v3_is_finite (p->up) && ff_v3_len (p->up) > 1e-9))
        return ff_err_set (err, FF_EINVAL, "up: must be a finite, non-zero vector");
    if (p->style != -1 && p->style != FF_STYLE_NATURAL && p->style != FF_STYLE_THESIS)
        return ff_err_set (err, FF_EINVAL, "style: %d is not a style", p->style);
    if (!isnan (p->key_tolerance) && !(p->key_tolerance >= 0 && p->key_tolerance <= 1000))
        return ff_err_set (err, FF_EINVAL, "key_tolerance: %g is outside [0, 1000]",
                           p->key_tolerance);
    return 0;
}

//  Snapping a foot: like a game engine's trace under the foot, the sample
//  straight below or above the rest position (within 1.5 separations of the
//  line along up through it) nearest in height, so a character placed over a
//  bridge lands on the deck and one placed a little high lands beneath
//  itself, not on the nearest slope beside it. Only samples facing the rig's
//  up count (never the underside of a deck). Off the terrain's edge, where
//  nothing lies on the line, the nearest sample.
typedef struct
{
    ff_vec3 origin, axis;
    double radius2;
    double best_along, best_perp2;
    uint32_t best_index;
    ff_hit_t best;
    bool found;
} s_trace_t;

static int
s_trace_visit (void *arg, const ff_hit_t *sample)
{
    s_trace_t *trace = arg;
    ff_vec3 r = ff_v3_sub (sample->point, trace->origin);
    double along = ff_v3_dot (r, trace->axis);
    double perp2 = ff_v3_len2 (r) - along * along;
    if (perp2 > trace->radius2 || ff_v3_dot (sample->normal, trace->axis) <= 0)
        return 0; //  off the line, or the underside of something: not to stand on
    along = fabs (along);
    bool better = !trace->found || along < trace->best_along
                  || (along == trace->best_along
                      && (perp2 < trace->best_perp2
                          || (perp2 == trace->best_perp2 && sample->index < trace->best_index)));
    if (better) {
        trace->found = true;
        trace->best_along = along;
        trace->best_perp2 = perp2;
        trace->best_index = sample->index;
        trace->best = *sample;
    }
    return 0;
}

static int
s_snap_foot (const s_walker_t *self, ff_vec3 rest, ff_vec3 up, ff_hit_t *hit, ff_err_t *err)
{
    if (ff_grid_snap (self->grid, rest, hit, err))
        return -1;
    ff_vec3 lo, hi;
    ff_grid_bounds (self->grid, &lo, &hi);
    double reach = ff_v3_len (ff_v3_sub (hi, lo)) + ff_v3_len (ff_v3_sub (hit->point, rest));
    double radius = 1.5 * fmax (ff_grid_separation (self->grid), 1e-9);
    s_trace_t trace = {.origin = rest, .axis = up, .radius2 = radius * radius};
    ff_vec3 a = ff_v3_madd (rest, up, -reach), b = ff_v3_madd (rest, up, reach);
    ff_vec3 box_lo =
        ff_v3 (fmin (a.x, b.x) - radius, fmin (a.y, b.y) - radius, fmin (a.z, b.z) - radius);
    ff_vec3 box_hi =
        ff_v3 (fmax (a.x, b.x) + radius, fmax (a.y, b.y) + radius, fmax (a.z, b.z) + radius);
    ff_grid_visit_box (self->grid, box_lo, box_hi, s_trace_visit, &trace);
    if (trace.found)
        *hit = trace.best;
    return 0;
}

//  Place the rig (--at, --facing, --up), snap its feet to the terrain, and key
//  the starting pose.
static int
s_set_out (s_walker_t *self, ff_err_t *err)
{
    const ff_rig_t *rig = self->rig;
    const ff_walk_params_t *p = &self->params;
    self->rest_frame = ff_frame_make (rig->up, rig->forward, rig->forward);
    ff_vec3 up = p->has_up ? p->up : rig->up;
    ff_vec3 facing = p->has_facing ? p->facing : rig->forward;
    ff_vec3 facing_up = ff_v3_reject (ff_v3_normalize (facing), ff_v3_normalize (up));
    if (ff_v3_len (facing_up) < 1e-6)
        return ff_err_set (err, FF_EINVAL, "facing: (%g %g %g) is parallel to up (%g %g %g)",
                           facing.x, facing.y, facing.z, up.x, up.y, up.z);
    ff_frame_t placed = ff_frame_make (up, facing, facing);
    ff_vec3 pivot = p->has_at ? p->at : rig->pivot;
    self->world_up = placed.up;

    ff_vec3 rest_centre = ff_v3 (0, 0, 0);
    for (int i = 0; i < rig->foot_count; i++)
        rest_centre = ff_v3_add (rest_centre, rig->feet[i].rest);
    rest_centre = ff_v3_scale (rest_centre, 1.0 / rig->foot_count);
    self->body_offset = s_in_frame (&self->rest_frame, ff_v3_sub (rig->pivot, rest_centre));

    for (int i = 0; i < rig->foot_count; i++) {
        s_foot_t *f = &self->feet[i];
        ff_vec3 local = s_in_frame (&self->rest_frame, ff_v3_sub (rig->feet[i].rest, rig->pivot));
        ff_vec3 world = ff_v3_add (pivot, s_from_frame (&placed, local));
        if (s_snap_foot (self, world, placed.up, &f->hit, err))
            return ff_err_prefix (err, "feet[%d] (%s): ", i, rig->feet[i].name);
        f->rest = s_in_frame (&self->rest_frame, ff_v3_sub (rig->feet[i].rest, rest_centre));
        self->group_size[rig->feet[i].group]++;
    }
    self->up = rig->body_mode == FF_BODY_ALIGNED ? s_mean_normal (self, placed.up) : placed.up;
    self->heading = ff_frame_make (self->up, placed.forward, placed.forward).forward;
    for (int i = 0; i < rig->foot_count; i++) {
        s_foot_t *f = &self->feet[i];
        ff_track_t *track = &self->walk->feet[i];
        if (self->natural) {
            //  the sole laid on the sample the foot was snapped to
            ff__sole_fit_t fit;
            ff__sole_fit_at (self->sole_work, self->grid, &rig->sole, &f->hit, self->heading,
                             &fit);
            f->plant = ff__plant_make (&self->rest_frame, fit.point, fit.normal, fit.forward);
            f->hit = fit.hit;
            f->planned = f->hit.point;
            f->orient = f->plant.q;
            f->landed = p->start_frame;
            f->struck = false;
            if (ff__track_push (track, p->start_frame, f->plant.point, s_next_euler (f->orient, track)))
                return ff_err_set (err, FF_ENOMEM, "out of memory");
            continue;
        }
        f->orient = s_foot_orientation (self, f->hit.normal, self->heading);
        if (ff__track_push (track, p->start_frame, f->hit.point, s_next_euler (f->orient, track)))
            return ff_err_set (err, FF_ENOMEM, "out of memory");
    }
    if (s_key_body (self, p->start_frame))
        return ff_err_set (err, FF_ENOMEM, "out of memory");
    return 0;
}

//  Every foot ends with a key on the last frame: a planted foot holds (in
//  the natural style after its heel strike, which the last frames leave
//  room for), and so does the body: every track spans the walk.
static int
s_hold_to_end (s_walker_t *self)
{
    ff_walk_t *walk = self->walk;
    const ff_key_t *body = &walk->body.keys[walk->body.count - 1];
    if (body->frame < walk->end_frame
        && ff__track_push (&walk->body, walk->end_frame, body->pos, body->rot))
        return -1;
    for (int i = 0; i < self->rig->foot_count; i++) {
        ff_track_t *track = &walk->feet[i];
        if (self->natural) {
            s_foot_t *f = &self->feet[i];
            double unused;
            if (ff__foot_stance (self->foot_work, &self->foot, &f->plant, f->landed,
                                 fmax (f->landed, walk->end_frame), f->struck, false, &unused,
                                 track))
                return -1;
            continue;
        }
        const ff_key_t *last = &track->keys[track->count - 1];
        if (last->frame < walk->end_frame
            && ff__track_push (track, walk->end_frame, last->pos, last->rot))
            return -1;
    }
    return 0;
}

ff_walk_t *
ff_walk_generate (const ff_grid_t *grid, const ff_rig_t *rig, const ff_walk_params_t *params,
                  ff_err_t *err)
{
    ff_walk_params_t p = params ? *params : ff_walk_params_default ();
    if (s_check_params (&p, err))
        return NULL;
    ff_rig_t checked = *rig;
    if (ff_rig_validate (&checked, "rig", err))
        return NULL;
    ff_walk_t *walk = calloc (1, sizeof *walk);
    s_walker_t *self = calloc (1, sizeof *self);
    s_swing_t *swing = malloc (sizeof *swing);
    if (!walk || !self || !swing) {
        free (walk);
        free (self);
        free (swing);
        ff_err_set (err, FF_ENOMEM, "out of memory");
        return NULL;
    }
    walk->rig = checked;
    snprintf (walk->terrain, sizeof walk->terrain, "%s", ff_grid_terrain_id (grid));
    walk->fps = p.fps;
    walk->start_frame = p.start_frame;
    walk->frames_per_step = p.frames_per_step;
    self->grid = grid;
    self->swing = swing;
    self->rig = &walk->rig;
    self->params = p;
    self->walk = walk;
    self->length = isnan (p.step_length) ? checked.step_length : p.step_length;
    self->height = isnan (p.step_height) ? checked.step_height : p.step_height;
    walk->style = p.style < 0 ? checked.style : (ff_style_t) p.style;
    walk->key_tolerance = isnan (p.key_tolerance) ? FF_WALK_KEY_TOLERANCE : p.key_tolerance;
    self->natural = walk->style == FF_STYLE_NATURAL;
    double last = p.start_frame + (double) p.steps * p.frames_per_step
                  + ceil (FF__STRIKE_SLOTS * p.frames_per_step)
                  + 2 * S_SETTLE_FRAMES (p.frames_per_step);
    if (self->natural && p.steps > 0 && last > FF_WALK_LAST_FRAME) {
        ff_err_set (err, FF_ELIMIT,
                    "the walk would end at frame %.0f (its last feet flat), past the last "
                    "frame a walk may reach (%d): fewer steps or frames per step",
                    last, FF_WALK_LAST_FRAME);
        free (self->swing);
        free (self);
        ff_walk_destroy (&walk);
        return NULL;
    }
    if (self->natural) {
        self->sole_work = ff__sole_work_new ();
        self->foot_work = ff__foot_work_new ();
        self->foot = (ff__foot_context_t){grid, self->rig, self->height, p.frames_per_step,
                                          {walk->key_tolerance, FF_WALK_KEY_DEGREES}};
        if (!self->sole_work || !self->foot_work) {
            ff__sole_work_destroy (&self->sole_work);
            ff__foot_work_destroy (&self->foot_work);
            free (self->swing);
            free (self);
            ff_walk_destroy (&walk);
            ff_err_set (err, FF_ENOMEM, "out of memory");
            return NULL;
        }
    }

    if (s_leads_in (self))
        self->lead_in = S_SETTLE_FRAMES (p.frames_per_step);
    int rc = s_set_out (self, err);
    double separation = ff_grid_separation (grid);
    if (rc == 0 && p.steps > 0 && separation > self->length / 3)
        s_warn (self,
                "the terrain's samples are %.3g apart, coarse for steps of %.3g: landings are "
                "rounded to the nearest sample (sample the terrain at %.3g or finer)",
                separation, self->length, self->length / 4);
    //  ... and against the stance: a landing rounded to a sample moves by up
    //  to half the separation, so past half the feet's spacing across the
    //  body the feet land in line, or cross (a biped turning 7 degrees a
    //  step at 0.2 m)
    double across = INFINITY;
    for (int i = 0; i < self->rig->foot_count; i++)
        for (int j = 0; j < self->rig->foot_count; j++)
            if (self->feet[i].rest.x * self->feet[j].rest.x < 0)
                across = fmin (across, fabs (self->feet[i].rest.x - self->feet[j].rest.x));
    //  (5% in hand: the separation is the samples' estimated spacing, which
    //  a mesh imported at exactly half the feet's spacing puts a few per
    //  cent above it: 0.103 for 0.1)
    if (rc == 0 && p.steps > 0 && separation > 1.05 * across / 2)
        s_warn (self,
                "the terrain's samples are %.3g apart, coarse for feet %.3g apart across the "
                "body: landings are rounded to the nearest sample, and the feet may land in line "
                "or cross (sample the terrain at %.3g or finer: half the feet's spacing)",
                separation, across, across / 2);
    for (int step = 0; rc == 0 && step < p.steps; step++) {
        int taken = s_take_step (self, step);
        if (taken < 0)
            rc = ff_err_set (err, FF_ENOMEM, "out of memory at step %d", step + 1);
        if (taken != 0)
            break;
    }
    if (rc == 0 && self->capped) {
        char list[96] = "";
        size_t used = 0;
        for (int k = 0; k < self->capped && k < 8; k++) {
            int n = snprintf (list + used, sizeof list - used, "%s%d", k ? ", " : "",
                              self->capped_steps[k]);
            if (n > 0 && (size_t) n < sizeof list - used)
                used += (size_t) n;
        }
        char more[48] = "";
        if (self->capped > 8)
            snprintf (more, sizeof more, " and %d more", self->capped - 8);
        s_warn (self,
                "step%s %s%s turned less than asked (by up to %.3g degrees): the feet would "
                "have crossed or come nearer than min_step_width (%g of their spacing)",
                self->capped == 1 ? "" : "s", list, more, self->capped_most,
                self->rig->min_step_width);
    }
    if (rc == 0 && p.path && !self->stop && self->waypoint < p.path_count)
        s_warn (self,
                "the path's last waypoint was not reached in %d steps (next: waypoint %d of "
                "%d)",
                walk->steps_done, self->waypoint + 1, p.path_count);
    walk->end_frame = p.start_frame + (double) walk->steps_done * p.frames_per_step;
    //  natural: the last feet to land roll flat before the walk ends
    if (self->natural && walk->steps_done > 0)
        walk->end_frame +=
            self->lead_in + ceil (FF__STRIKE_SLOTS * p.frames_per_step) + self->settle;
    if (rc == 0 && s_hold_to_end (self))
        rc = ff_err_set (err, FF_ENOMEM, "out of memory");
    //  natural: the body keyed a step at a time is the plan of one that walks
    if (rc == 0 && self->natural
        && ff__body_solve (walk, self->world_up, walk->steps_done ? self->lead_in : 0,
                           self->settle,
                           (ff__tolerance_t){walk->key_tolerance, FF_WALK_KEY_DEGREES},
                           s_warn_text, self))
        rc = ff_err_set (err, FF_ENOMEM, "out of memory");
    //  ... and the upper body the rig declares rides on it
    if (rc == 0 && self->natural
        && ff__upper_solve (walk, self->world_up,
                            (ff__tolerance_t){walk->key_tolerance, FF_WALK_KEY_DEGREES}))
        rc = ff_err_set (err, FF_ENOMEM, "out of memory");
    ff__sole_work_destroy (&self->sole_work);
    ff__foot_work_destroy (&self->foot_work);
    free (self->swing);
    free (self);
    if (rc) {
        ff_walk_destroy (&walk);
        return NULL;
    }
    return walk;
}
