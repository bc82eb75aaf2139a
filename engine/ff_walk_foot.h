/*  ff_walk_foot.h - a foot's motion in the natural style: its stance rolls
    and its swing is a designed curve, sampled every frame and reduced to
    keys (ff_walk_keys.h), the swing checked clear of the ground as every
    format plays it back.

    Stance, on a plant (the fitted sole's pose):
    - heel strike: the foot arrives toe up by FF__HEEL_STRIKE_DEG and rolls
      down about its heel to flat over the first FF__STRIKE_SLOTS of a slot;
    - foot flat: two identical keys, whatever the hold;
    - heel-off: over the last FF__HEEL_OFF_SLOTS of a slot before it lifts,
      the foot pitches about the ball, heel up by FF__HEEL_OFF_DEG (the
      ball's point still, the key point rising by ball x sin of that);
    - toe-off: the swing leaves from that pose.
    Swing, from the heel-off pose to the heel-strike pose of the next plant:
    - forward along the chord on an eased profile (the septic smooth step:
      speed, acceleration and jerk zero at lift and landing, one peak),
      after a lift-only start and before a set-down-only end when ground
      lies within a sole's length of either end (the foot lifts before it
      moves);
    - up along the lift direction on a bump that peaks at 40% of the swing
      (an early rise), its height the least that keeps the whole sole (heel
      to toe, its width across) the rig's clearance above every sample
      between, and never less than the step height: the height comes from
      the terrain between the feet, not from a fixed arc;
    - the foot pitches from heel up to toe up on a smooth step, so it lands
      heel first.
    The check runs at every frame of the swing, its first and last frames
    too, on the keys as played back (linear position; both the Euler and
    the spherical interpolation of rotation), against the samples within
    the sole's width of the swing's plane; the ground the foot leaves and
    lands on may touch the sole, never be inside it.

    Internal to the engine (ff__).
*/
#ifndef FF_WALK_FOOT_H_INCLUDED
#define FF_WALK_FOOT_H_INCLUDED

#include "ff_grid.h"
#include "ff_rig.h"
#include "ff_rotation.h"
#include "ff_walk_keys.h"

#define FF__HEEL_STRIKE_DEG 15.0
#define FF__HEEL_OFF_DEG 20.0
#define FF__STRIKE_SLOTS 0.2
#define FF__HEEL_OFF_SLOTS 0.35
//  Where the swing's rise peaks, as a fraction of the swing.
#define FF__SWING_PEAK 0.4

//  A foot standing flat: its key point on the fitted sole plane, the
//  plane's normal, the foot's forward in it, and its orientation (the
//  rotation from the rig's rest frame).
typedef struct
{
    ff_vec3 point, normal, forward;
    ff_quat_t q;
} ff__plant_t;

//  What every foot motion of one walk shares.
typedef struct
{
    const ff_grid_t *grid;
    const ff_rig_t *rig;
    double step_height;
    double slot;                 //  frames a step takes (frames_per_step)
    ff__tolerance_t tolerance;   //  the key reducer's
} ff__foot_context_t;

//  A swing as it was made.
typedef struct
{
    ff_vec3 apex;       //  the key point at its highest above the chord
    double height;      //  the bump's height (the step height, or more)
    double shortfall;   //  how far inside the clearance it still comes (0: clear)
    bool lift_first;    //  it rose before moving (ground near the lift)
    bool set_down_last; //  it came down after moving (ground near the landing)
} ff__swing_t;

typedef struct ff__foot_work ff__foot_work_t;
ff__foot_work_t *ff__foot_work_new (void);
void ff__foot_work_destroy (ff__foot_work_t **self_p);

//  A plant's pose facing `forward` on the plane of normal `normal` at
//  `point`; rest_frame is the rig as authored.
ff__plant_t ff__plant_make (const ff_frame_t *rest_frame, ff_vec3 point, ff_vec3 normal,
                            ff_vec3 forward);

//  Key the stance on `plant` from the track's last key (at frame `from`,
//  the heel strike's start when `strike`) to frame `to`, ending in the
//  heel-off when `heel_off` (the foot lifts at `to`). A stance too short for
//  the whole roll rolls less: *heel_off_deg says how far the heel rose (0
//  without a heel-off), for the swing to leave from. The track must end at
//  `from`. 0, or -1 when out of memory.
int ff__foot_stance (ff__foot_work_t *work, const ff__foot_context_t *ctx,
                     const ff__plant_t *plant, double from, double to, bool strike,
                     bool heel_off, double *heel_off_deg, ff_track_t *track);

//  Key the swing from plant a, heel up by lift_deg, at frame `lift` to plant
//  b's heel strike at frame `land`. The track must end at `lift`. 0 with
//  *swing filled, -1 when out of memory.
int ff__foot_swing (ff__foot_work_t *work, const ff__foot_context_t *ctx, const ff__plant_t *a,
                    double lift_deg, const ff__plant_t *b, double lift, double land,
                    ff_track_t *track, ff__swing_t *swing);

//  The poses the stance starts and ends with, as the swing meets them: the
//  heel-strike pose on a plant (toe up about the heel) and the heel-off
//  pose (heel up about the ball).
void ff__foot_strike_pose (const ff_sole_t *sole, const ff__plant_t *plant, double degrees,
                           ff_vec3 *pos, ff_quat_t *q);
void ff__foot_heel_off_pose (const ff_sole_t *sole, const ff__plant_t *plant, double degrees,
                             ff_vec3 *pos, ff_quat_t *q);

#endif
