/*  ff_walk_upper.c - the natural style's upper body (ff_walk_upper.h). */
#include "ff_walk_upper.h"

#include <stdlib.h>
#include <string.h>

//  What the gait gives each frame.
typedef struct
{
    ff_vec3 pos;       //  the body's pose
    ff_quat_t q;
    ff_vec3 euler;     //  ... q as the body's keys give it (a knee's rotation)
    double stride;     //  hind (or all) feet: +1 left ahead .. -1 right ahead
    double stride_fore; //  fore feet, the same
    double stance;     //  hind (or all) feet standing: +1 left only .. -1 right only
    double stance_fore;
    double landing;    //  1 as a foot lands, 0 half a step away
    double pace;       //  the body's speed over the walk's own, 0 .. 1.5
} s_gait_t;

#define S_STRIDE (sizeof (s_gait_t) / sizeof (double))
_Static_assert (sizeof (s_gait_t) % sizeof (double) == 0, "s_gait_t is a row of doubles");

//  A moving average over 2 half + 1 frames, the ends held.
static void
s_average (double *values, int count, size_t stride, int half, double *work)
{
    if (half < 1 || count < 2)
        return;
    work[0] = 0;
    for (int j = 0; j < count + 2 * half; j++) {
        int k = j - half;
        k = k < 0 ? 0 : k >= count ? count - 1 : k;
        work[j + 1] = work[j] + values[(size_t) k * stride];
    }
    for (int k = 0; k < count; k++)
        values[(size_t) k * stride] = (work[k + 2 * half + 1] - work[k]) / (2 * half + 1);
}

static double
s_clamp (double v, double lo, double hi)
{
    return v < lo ? lo : v > hi ? hi : v;
}

//  The gait's signals at every frame.
static void
s_signals (const ff_walk_t *walk, const ff_frame_t *rest, s_gait_t *g, int count, double *work)
{
    const ff_rig_t *rig = &walk->rig;
    int body_cursor = 0, cursor[FF_RIG_MAX_FEET] = {0}, next[FF_RIG_MAX_FEET] = {0};
    double half_step = rig->step_length / 2;
    //  which feet are fore (their hips ahead of the pivot) and left
    int fore[FF_RIG_MAX_FEET], left[FF_RIG_MAX_FEET];
    bool any_fore = false, any_hind = false;
    for (int i = 0; i < rig->foot_count; i++) {
        ff_vec3 r = ff_v3_sub (rig->feet[i].hip, rig->pivot);
        fore[i] = rig->foot_count > 2 && ff_v3_dot (r, rest->forward) > 0;
        double x = ff_v3_dot (r, rest->side);
        left[i] = x > 0 ? 1 : x < 0 ? -1 : 0;
        any_fore |= fore[i], any_hind |= !fore[i];
    }
    for (int k = 0; k < count; k++) {
        double frame = walk->start_frame + k < walk->end_frame ? walk->start_frame + k
                                                                : walk->end_frame;
        g[k].pos = ff__track_at (&walk->body, frame, &body_cursor, &g[k].euler);
        g[k].q = ff_euler_xyz_to_quat (g[k].euler);
        ff_vec3 forward = ff_quat_apply (g[k].q, rest->forward);
        double ahead[2] = {0, 0}, stand[2] = {0, 0}, feet[2] = {0, 0};
        double lead[2][2] = {{0, 0}, {0, 0}}; //  [fore][left?]: summed forward position
        int counts[2][2] = {{0, 0}, {0, 0}};
        for (int i = 0; i < rig->foot_count; i++) {
            ff_vec3 p = ff__track_at (&walk->feet[i], frame, &cursor[i], NULL);
            //  its first step not yet landed (steps are recorded as they
            //  lift, a foot's swings one after another: one pass in all)
            int *n = &next[i];
            while (*n < walk->step_count
                   && (walk->steps[*n].foot != i || walk->steps[*n].end_frame <= frame))
                (*n)++;
            bool swinging = *n < walk->step_count && walk->steps[*n].start_frame < frame;
            if (!left[i])
                continue;
            int end = fore[i] ? 1 : 0, l = left[i] > 0;
            lead[end][l] += ff_v3_dot (p, forward);
            counts[end][l]++;
            feet[end]++;
            if (!swinging)
                stand[end] += left[i];
        }
        for (int end = 0; end < 2; end++) {
            if (counts[end][0] && counts[end][1])
                ahead[end] = s_clamp ((lead[end][1] / counts[end][1] - lead[end][0] / counts[end][0])
                                          / half_step,
                                      -1, 1);
            if (feet[end])
                stand[end] /= feet[end] / 2;
        }
        g[k].stride = any_hind ? ahead[0] : ahead[1];
        g[k].stride_fore = any_fore ? ahead[1] : ahead[0];
        g[k].stance = s_clamp (any_hind ? stand[0] : stand[1], -1, 1);
        g[k].stance_fore = s_clamp (any_fore ? stand[1] : stand[0], -1, 1);
        g[k].landing = 0;
    }
    //  landings: a cosine a step wide about each
    double width = walk->frames_per_step;
    for (int s = 0; s < walk->step_count; s++) {
        double land = walk->steps[s].end_frame - walk->start_frame;
        for (int k = (int) floor (land - width / 2); k <= (int) ceil (land + width / 2); k++) {
            double x = (k - land) / (width / 2);
            if (k >= 0 && k < count && fabs (x) < 1)
                g[k].landing = fmax (g[k].landing, 0.5 * (1 + cos (FF_PI * x)));
        }
    }
    //  pace: the body's speed over the walk's own
    double own = rig->step_length / rig->group_count / (walk->frames_per_step / walk->fps);
    for (int k = 0; k < count; k++) {
        int a = k > 0 ? k - 1 : k, b = k + 1 < count ? k + 1 : k;
        double speed = b > a ? ff_v3_len (ff_v3_sub (g[b].pos, g[a].pos)) / (b - a) * walk->fps : 0;
        g[k].pace = own > 0 ? s_clamp (speed / own, 0, 1.5) : 0;
    }
    int quarter = (walk->frames_per_step + 3) / 4;
    s_average (&g[0].stance, count, S_STRIDE, quarter, work);
    s_average (&g[0].stance_fore, count, S_STRIDE, quarter, work);
    s_average (&g[0].pace, count, S_STRIDE, 2 * quarter, work);
    s_average (&g[0].pace, count, S_STRIDE, 2 * quarter, work);
}

//  A node's turn about the rest frame's axes: yaw about up, roll about
//  forward, pitch about side (degrees), applied in that order.
static ff_quat_t
s_turn (const ff_frame_t *rest, double yaw, double roll, double pitch)
{
    //  (a turn of none is skipped: an arm only pitches, a chest does not)
    ff_quat_t q = {1, 0, 0, 0};
    if (yaw != 0)
        q = ff_quat_axis_angle (rest->up, yaw * FF_DEG);
    if (roll != 0)
        q = ff_quat_multiply (q, ff_quat_axis_angle (rest->forward, roll * FF_DEG));
    if (pitch != 0)
        q = ff_quat_multiply (q, ff_quat_axis_angle (rest->side, pitch * FF_DEG));
    return q;
}

//  One node's pose at frame k.
static void
s_pose (const ff_walk_t *walk, const ff_rig_node_t *node, const ff_frame_t *rest,
        const s_gait_t *g, ff_vec3 gravity_up, ff_vec3 foot, ff_vec3 *pos, ff_quat_t *q)
{
    const ff_rig_t *rig = &walk->rig;
    double scale = rig->foot_count <= 2 ? 1 : 0.5; //  a multiped's hips turn less
    double pace = fmin (1, g->pace);
    *pos = ff_v3_add (g->pos, ff_quat_apply (g->q, ff_v3_sub (node->rest, rig->pivot)));
    ff_quat_t local = {1, 0, 0, 0};
    switch (node->role) {
        case FF_NODE_PELVIS:
            //  the leading leg's hip forward: a turn about up away from its side
            local = s_turn (rest, -4 * scale * pace * g->stride, 4 * scale * g->stance,
                            2 * scale * pace * (2 * g->landing - 1));
            break;
        case FF_NODE_CHEST:
            local = s_turn (rest, 0.6 * 4 * scale * pace * g->stride, -2 * scale * g->stance, 0);
            break;
        case FF_NODE_SHOULDERS:
            local = s_turn (rest, -4 * scale * pace * g->stride_fore, 4 * scale * g->stance_fore,
                            0);
            break;
        case FF_NODE_TAIL:
            local = s_turn (rest, 6 * pace * g->stride, 0, -3 * pace * (2 * g->landing - 1));
            break;
        case FF_NODE_ARM:
            //  forward when its side's leg is back (stride < 0 for the left):
            //  a turn about side by minus the swing
            local = s_turn (rest, 0, 0, node->side * 15 * g->pace * g->stride);
            break;
        case FF_NODE_HEAD: {
            ff_vec3 up = ff_quat_apply (g->q, rest->up);
            if (ff_v3_dot (up, gravity_up) > 0.5)
                up = gravity_up; //  on floors and slopes: upright; on a wall: the body's
            ff_frame_t look = ff_frame_make (up, ff_quat_apply (g->q, rest->forward), up);
            *q = ff_frame_rotation (rest, &look);
            return;
        }
        case FF_NODE_KNEE: {
            const ff_foot_t *leg = &rig->feet[node->foot];
            ff_vec3 hip = ff_v3_add (g->pos, ff_quat_apply (g->q, ff_v3_sub (leg->hip, rig->pivot)));
            ff_vec3 r = ff_v3_sub (leg->hip, rig->pivot), out;
            if (rig->foot_count <= 2)
                out = rest->forward;
            else if (rig->foot_count <= 4)
                out = ff_v3_scale (rest->forward, ff_v3_dot (r, rest->forward) > 0 ? -1 : 1);
            else
                out = ff_v3_normalize (ff_v3_add (rest->up, ff_v3_normalize (ff_v3_reject (r, rest->up))));
            *pos = ff_v3_madd (ff_v3_lerp (hip, foot, 0.5), ff_quat_apply (g->q, out),
                               0.5 * leg->leg_length);
            *q = g->q;
            return;
        }
        default:
            break;
    }
    *q = ff_quat_multiply (g->q, local);
}

int
ff__upper_solve (ff_walk_t *walk, ff_vec3 gravity_up, ff__tolerance_t tolerance)
{
    const ff_rig_t *rig = &walk->rig;
    walk->node_count = 0;
    if (rig->node_count == 0 || walk->body.count == 0)
        return 0;
    ff_frame_t rest = ff_frame_make (rig->up, rig->forward, rig->forward);
    double span = walk->end_frame - walk->start_frame;
    int count = (int) floor (span) + 1 + (span - floor (span) > 1e-9);
    int half = (walk->frames_per_step + 3) / 4;
    s_gait_t *g = calloc ((size_t) count, sizeof *g);
    double *work = malloc ((size_t) (count + 4 * half + 8) * sizeof *work);
    ff__sample_t *samples = malloc ((size_t) count * sizeof *samples);
    int rc = -1;
    if (!g || !work || !samples)
        goto done;
    s_signals (walk, &rest, g, count, work);
    for (int n = 0; n < rig->node_count; n++) {
        const ff_rig_node_t *node = &rig->nodes[n];
        int cursor = 0;
        for (int k = 0; k < count; k++) {
            double frame = walk->start_frame + k < walk->end_frame ? walk->start_frame + k
                                                                    : walk->end_frame;
            ff_vec3 foot = node->role == FF_NODE_KNEE
                               ? ff__track_at (&walk->feet[node->foot], frame, &cursor, NULL)
                               : ff_v3 (0, 0, 0);
            samples[k].frame = frame;
            s_pose (walk, node, &rest, &g[k], gravity_up, foot, &samples[k].pos, &samples[k].q);
        }
        //  (a knee turns with the body: its angles are the body's keys')
        for (int k = 0; k < count; k++)
            samples[k].euler = node->role == FF_NODE_KNEE
                                   ? g[k].euler
                                   : ff_quat_to_euler_xyz (samples[k].q,
                                                           k ? &samples[k - 1].euler : NULL);
        //  The walk's own tolerance: unlike the body's, whose keys are held
        //  far finer for its acceleration bound, a node's keys only need
        //  to look as the feet's do.
        walk->nodes[n].count = 0;
        if (ff__keys_reduce (samples, count, tolerance, &walk->nodes[n]))
            goto done;
        walk->node_count = n + 1;
    }
    rc = 0;
done:
    free (g);
    free (work);
    free (samples);
    return rc;
}
