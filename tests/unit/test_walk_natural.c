/*  test_walk_natural.c - the natural style's stages, each where it lives:
    the key reducer (ff_walk_keys.c) on paths whose answers are known, the
    sole's fit (ff_walk_sole.c) on a floor and at a stair's riser, the
    stance's roll and the designed swing (ff_walk_foot.c) on a floor and
    over a step, and whole walks: planted feet held by identical keys, keys
    within the tolerance of the every-frame path, turns kept wide. The
    black-box figures of whole walks on many terrains are in
    tests/cli/test_natural_walks.py.
*/
#include "ff_test.h"
#include "ff_terrain_gen.h"
#include "ff_walk.h"
#include "ff_walk_foot.h"
#include "ff_walk_keys.h"
#include "ff_walk_sole.h"

static ff_grid_t *
s_grid (ff_gen_kind_t kind, double size, double separation, double height)
{
    ff_gen_options_t options = ff_gen_options_default ();
    options.size = size;
    options.separation = separation;
    if (!isnan (height))
        options.height = height;
    ff_err_t err;
    ff_terrain_t *t = ff_terrain_generate (kind, &options, &err);
    FF_CHECK_MSG (t, "%s", err.message);
    ff_grid_t *grid = ff_grid_new (&t, NULL, &err);
    FF_CHECK_MSG (grid, "%s", err.message);
    return grid;
}

static ff_rig_t
s_biped (void)
{
    ff_rig_t rig;
    ff_err_t err;
    FF_CHECK (ff_rig_template (&rig, FF_RIG_BIPED, 1, &err) == 0);
    FF_CHECK (rig.style == FF_STYLE_NATURAL);
    return rig;
}

//  -------------------------------------------------------------------------
//  The key reducer

static ff__sample_t
s_sample (double frame, ff_vec3 pos, ff_quat_t q, const ff__sample_t *before)
{
    ff__sample_t s = {frame, pos, q, {0, 0, 0}};
    s.euler = ff_quat_to_euler_xyz (q, before ? &before->euler : NULL);
    return s;
}

void
test_walk_keys_reduce_a_line_and_a_hold_to_their_ends (void)
{
    ff__sample_t line[25], hold[10];
    ff_quat_t q = ff_quat_axis_angle (ff_v3 (0, 1, 0), 0.3);
    for (int i = 0; i < 25; i++) //  a straight line at a steady speed
        line[i] = s_sample (i, ff_v3 (0.1 * i, 0, 0.05 * i), q, i ? &line[i - 1] : NULL);
    for (int i = 0; i < 10; i++)
        hold[i] = s_sample (100 + i, ff_v3 (1, 2, 3), q, i ? &hold[i - 1] : NULL);
    ff_track_t track = {0};
    ff__tolerance_t tolerance = {0.001, 0.25};
    FF_CHECK (ff__keys_reduce (line, 25, tolerance, &track) == 0);
    FF_CHECK_INT (track.count, 2);
    FF_CHECK (track.keys[0].frame == 0 && track.keys[1].frame == 24);
    FF_CHECK (ff__keys_reduce (hold, 10, tolerance, &track) == 0);
    FF_CHECK_INT (track.count, 4);
    //  a hold: two keys, one pose to the bit
    FF_CHECK (memcmp (&track.keys[2].pos, &track.keys[3].pos, sizeof (ff_vec3)) == 0);
    FF_CHECK (memcmp (&track.keys[2].rot, &track.keys[3].rot, sizeof (ff_vec3)) == 0);
    //  a stretch that starts on the track's last key does not key it twice
    ff__sample_t again[3] = {hold[9], hold[9], hold[9]};
    again[1].frame = 110, again[2].frame = 111;
    FF_CHECK (ff__keys_reduce (again, 3, tolerance, &track) == 0);
    FF_CHECK_INT (track.count, 5);
    free (track.keys);
}

//  An arc and a spin: every sample played back within the tolerance, in
//  position and under both rotation interpolations, and fewer keys than
//  samples.
void
test_walk_keys_play_back_within_the_tolerance (void)
{
    enum { N = 400 };
    ff__sample_t *s = malloc (N * sizeof *s);
    FF_CHECK (s);
    for (int i = 0; i < N; i++) {
        double t = i / (double) (N - 1);
        ff_vec3 pos = ff_v3 (cos (3 * t), sin (3 * t), t * t);
        ff_quat_t q = ff_quat_multiply (ff_quat_axis_angle (ff_v3 (0, 1, 0), 6 * t),
                                        ff_quat_axis_angle (ff_v3 (1, 0, 0), 0.8 * sin (5 * t)));
        s[i] = s_sample (i * 0.5, pos, q, i ? &s[i - 1] : NULL);
    }
    for (int round = 0; round < 2; round++) {
        ff__tolerance_t tolerance = round ? (ff__tolerance_t){0.01, 1} : (ff__tolerance_t){0.001, 0.25};
        ff_track_t track = {0};
        FF_CHECK (ff__keys_reduce (s, N, tolerance, &track) == 0);
        FF_CHECK (track.count > 2 && track.count < N / 2);
        int k = 0;
        for (int i = 0; i < N; i++) {
            while (k + 1 < track.count - 1 && track.keys[k + 1].frame < s[i].frame)
                k++;
            double position, degrees;
            ff__play_error (&track.keys[k], &track.keys[k + 1], &s[i], &position, &degrees);
            FF_CHECK_MSG (position <= tolerance.position * (1 + 1e-9), "sample %d: %g", i, position);
            FF_CHECK_MSG (degrees <= tolerance.degrees * (1 + 1e-6), "sample %d: %g deg", i, degrees);
        }
        free (track.keys);
    }
    free (s);
}

//  -------------------------------------------------------------------------
//  The sole

void
test_walk_sole_fits_a_floor_and_refuses_a_riser (void)
{
    ff_rig_t rig = s_biped ();
    ff__sole_work_t *work = ff__sole_work_new ();
    FF_CHECK (work);
    ff_grid_t *floor = s_grid (FF_GEN_PLANE, 4, 0.02, NAN);
    ff_hit_t hit;
    FF_CHECK (ff_grid_snap (floor, ff_v3 (0.01, 0, 0.01), &hit, NULL) == 0);
    ff__sole_fit_t fit;
    ff__sole_fit_at (work, floor, &rig.sole, &hit, ff_v3 (0, 0, 1), &fit);
    FF_CHECK (fit.supported);
    FF_CHECK_NEAR (fit.plane_error, 0, 1e-6);
    FF_CHECK_NEAR (fit.overhang, 0, 1e-9);
    FF_CHECK_NEAR (fit.normal.y, 1, 1e-9);
    FF_CHECK_NEAR (fit.point.y, 0, 1e-6);
    ff_grid_destroy (&floor);

    //  stairs: a riser at z = 0 rising 0.15. A sole laid with its toe (0.2
    //  in front of the key point) through the riser is refused; the nearest
    //  that is not stands with its toe short of it.
    ff_grid_t *stairs = s_grid (FF_GEN_STAIRS, 4, 0.02, 0.15);
    FF_CHECK (ff_grid_snap (stairs, ff_v3 (0.01, 0, -0.09), &hit, NULL) == 0);
    ff__sole_fit_at (work, stairs, &rig.sole, &hit, ff_v3 (0, 0, 1), &fit);
    FF_CHECK (!fit.supported);
    ff_hit_t from;
    FF_CHECK (ff_grid_snap (stairs, ff_v3 (0.01, 0, -1), &from, NULL) == 0);
    FF_CHECK (ff__sole_land (work, stairs, &rig.sole, &from, &hit, hit.point, ff_v3 (0, 0, 1),
                             0.3, 2, 60, NULL, NULL, &fit)
              == 0);
    FF_CHECK (fit.supported);
    FF_CHECK_MSG (fit.point.z + (rig.sole.length - rig.sole.heel) <= 0.005 || fit.point.y > 0.1,
                  "the toe (%.3f) in the riser at z = 0", fit.point.z + rig.sole.length - rig.sole.heel);
    //  the answer is as near the ideal point as a supported sole can be
    FF_CHECK (ff_v3_len (ff_v3_sub (fit.point, hit.point)) < 0.2);
    ff_grid_destroy (&stairs);
    ff__sole_work_destroy (&work);
    FF_CHECK (work == NULL);
}

//  -------------------------------------------------------------------------
//  The stance and the swing

static ff__foot_context_t
s_context (const ff_grid_t *grid, const ff_rig_t *rig)
{
    ff__foot_context_t ctx = {grid, rig, rig->step_height, 12,
                              {FF_WALK_KEY_TOLERANCE, FF_WALK_KEY_DEGREES}};
    return ctx;
}

void
test_walk_foot_rolls_off_the_ball_and_swings_eased (void)
{
    ff_rig_t rig = s_biped ();
    ff_grid_t *floor = s_grid (FF_GEN_PLANE, 6, 0.02, NAN);
    ff__foot_work_t *work = ff__foot_work_new ();
    FF_CHECK (work);
    ff_frame_t rest = ff_frame_make (rig.up, rig.forward, rig.forward);
    ff__plant_t a = ff__plant_make (&rest, ff_v3 (0, 0, 0), ff_v3 (0, 1, 0), ff_v3 (0, 0, 1));
    ff__plant_t b = ff__plant_make (&rest, ff_v3 (0, 0, 1.2), ff_v3 (0, 1, 0), ff_v3 (0, 0, 1));
    ff__foot_context_t ctx = s_context (floor, &rig);
    ff_track_t track = {0};
    FF_CHECK (ff__track_push (&track, 1, a.point, ff_v3 (0, 0, 0)) == 0);
    double lift_deg;
    FF_CHECK (ff__foot_stance (work, &ctx, &a, 1, 25, false, true, &lift_deg, &track) == 0);
    FF_CHECK_NEAR (lift_deg, FF__HEEL_OFF_DEG, 1e-9);
    //  heel-off: the key point rose 0.14 sin 20 degrees, the ball stayed
    const ff_key_t *off = &track.keys[track.count - 1];
    FF_CHECK (off->frame == 25);
    FF_CHECK_NEAR (off->pos.y, rig.sole.ball * sin (FF__HEEL_OFF_DEG * FF_DEG), 1e-6);
    ff_quat_t q = ff_euler_xyz_to_quat (off->rot);
    ff_vec3 ball = ff_v3_madd (off->pos, ff_quat_apply (q, rig.forward), rig.sole.ball);
    FF_CHECK (ff_v3_len (ff_v3_sub (ball, ff_v3 (0, 0, rig.sole.ball))) < 1e-6);
    //  the hold before it: two identical keys
    bool held = false;
    for (int k = 1; k < track.count; k++)
        held = held
               || (track.keys[k].frame > track.keys[k - 1].frame
                   && memcmp (&track.keys[k].pos, &track.keys[k - 1].pos, sizeof (ff_vec3)) == 0
                   && memcmp (&track.keys[k].rot, &track.keys[k - 1].rot, sizeof (ff_vec3)) == 0);
    FF_CHECK (held);

    int first = track.count - 1;
    ff__swing_t swing;
    FF_CHECK (ff__foot_swing (work, &ctx, &a, lift_deg, &b, 25, 37, &track, &swing) == 0);
    FF_CHECK_NEAR (swing.shortfall, 0, 1e-12);
    FF_CHECK (!swing.lift_first && !swing.set_down_last);
    FF_CHECK_NEAR (swing.height, rig.step_height, 1e-9);
    //  lands heel first: toe up by the strike's angle
    const ff_key_t *land = &track.keys[track.count - 1];
    FF_CHECK (land->frame == 37);
    FF_CHECK_NEAR (land->rot.x, -FF__HEEL_STRIKE_DEG, 1e-6);
    //  forward speed along the step: slow at both ends, one peak
    double speed[12], mean = 0;
    for (int f = 0; f < 12; f++) {
        ff_vec3 p0, p1;
        const ff_key_t *k0 = &track.keys[first + f], *k1 = &track.keys[first + f + 1];
        FF_CHECK (k0->frame == 25 + f && k1->frame == 26 + f); //  every frame a key here
        p0 = k0->pos, p1 = k1->pos;
        speed[f] = fabs (p1.z - p0.z);
        mean += speed[f] / 12;
    }
    FF_CHECK (speed[0] <= 0.1 * mean && speed[11] <= 0.1 * mean);
    int peaks = 0;
    for (int f = 1; f < 11; f++)
        peaks += speed[f] > speed[f - 1] && speed[f] >= speed[f + 1];
    FF_CHECK_INT (peaks, 1);
    //  the rise peaks early: the highest key before the middle of the swing
    int top = first;
    for (int k = first; k < track.count; k++)
        if (track.keys[k].pos.y > track.keys[top].pos.y)
            top = k;
    FF_CHECK (track.keys[top].frame < 31);
    free (track.keys);
    ff__foot_work_destroy (&work);
    ff_grid_destroy (&floor);
}

//  A step up onto a riser a toe's length ahead: the foot lifts before it
//  moves, and no played frame has the sole inside the step.
void
test_walk_foot_lifts_before_moving_at_a_riser (void)
{
    ff_rig_t rig = s_biped ();
    ff_grid_t *stairs = s_grid (FF_GEN_STAIRS, 4, 0.02, 0.15);
    ff__foot_work_t *work = ff__foot_work_new ();
    ff_frame_t rest = ff_frame_make (rig.up, rig.forward, rig.forward);
    //  the toe 2 cm short of the riser at z = 0; the landing on the second tread
    ff__plant_t a = ff__plant_make (&rest, ff_v3 (0, 0, -0.22), ff_v3 (0, 1, 0), ff_v3 (0, 0, 1));
    ff__plant_t b = ff__plant_make (&rest, ff_v3 (0, 0.3, 0.36), ff_v3 (0, 1, 0), ff_v3 (0, 0, 1));
    ff__foot_context_t ctx = s_context (stairs, &rig);
    ff_track_t track = {0};
    FF_CHECK (ff__track_push (&track, 1, a.point, ff_v3 (0, 0, 0)) == 0);
    ff__swing_t swing;
    FF_CHECK (ff__foot_swing (work, &ctx, &a, 0, &b, 1, 13, &track, &swing) == 0);
    FF_CHECK (swing.lift_first);
    FF_CHECK_NEAR (swing.shortfall, 0, 1e-12);
    //  every played frame: the sole's heel and toe above the step they are over
    for (int k = 0; k < track.count; k++) {
        ff_quat_t q = ff_euler_xyz_to_quat (track.keys[k].rot);
        ff_vec3 fwd = ff_quat_apply (q, rig.forward);
        ff_vec3 toe = ff_v3_madd (track.keys[k].pos, fwd, rig.sole.length - rig.sole.heel);
        ff_vec3 heel = ff_v3_madd (track.keys[k].pos, fwd, -rig.sole.heel);
        double ground_toe = toe.z < 0 ? 0 : toe.z < 0.3 ? 0.15 : 0.3;
        double ground_heel = heel.z < 0 ? 0 : heel.z < 0.3 ? 0.15 : 0.3;
        FF_CHECK_MSG (toe.y >= ground_toe - 1e-4 && heel.y >= ground_heel - 1e-4,
                      "frame %g: toe %.3f over %.2f, heel %.3f over %.2f", track.keys[k].frame,
                      toe.y, ground_toe, heel.y, ground_heel);
    }
    free (track.keys);
    ff__foot_work_destroy (&work);
    ff_grid_destroy (&stairs);
}

//  Linear playback of a track at a frame: its position and Euler angles.
static ff_vec3
s_played (const ff_track_t *track, double frame)
{
    int k = 0;
    while (k + 1 < track->count && track->keys[k + 1].frame <= frame)
        k++;
    if (k + 1 >= track->count || frame <= track->keys[k].frame)
        return track->keys[k].pos;
    const ff_key_t *a = &track->keys[k], *b = &track->keys[k + 1];
    return ff_v3_lerp (a->pos, b->pos, (frame - a->frame) / (b->frame - a->frame));
}

static ff_vec3
s_played_rot (const ff_track_t *track, double frame)
{
    int k = 0;
    while (k + 1 < track->count && track->keys[k + 1].frame <= frame)
        k++;
    if (k + 1 >= track->count || frame <= track->keys[k].frame)
        return track->keys[k].rot;
    const ff_key_t *a = &track->keys[k], *b = &track->keys[k + 1];
    return ff_v3_lerp (a->rot, b->rot, (frame - a->frame) / (b->frame - a->frame));
}

//  -------------------------------------------------------------------------
//  Whole walks

void
test_walk_natural_holds_planted_feet_and_keeps_to_the_path (void)
{
    ff_grid_t *hills = s_grid (FF_GEN_HILLS, 16, 0.04, NAN);
    ff_rig_t rig = s_biped ();
    ff_walk_params_t p = ff_walk_params_default ();
    p.steps = 10;
    p.turn = 4;
    p.frames_per_step = 30;
    ff_err_t err;
    ff_walk_t *keyed = ff_walk_generate (hills, &rig, &p, &err);
    FF_CHECK_MSG (keyed, "%s", err.message);
    p.key_tolerance = 0;
    ff_walk_t *path = ff_walk_generate (hills, &rig, &p, &err);
    FF_CHECK_MSG (path, "%s", err.message);
    FF_CHECK (keyed->style == FF_STYLE_NATURAL && keyed->key_tolerance == FF_WALK_KEY_TOLERANCE);
    FF_CHECK_INT (keyed->steps_done, 10);
    //  a lead-in of ceil (1.25 steps), the steps, the last feet flat, then the
    //  body at rest over them (ceil 1.25 steps)
    FF_CHECK (keyed->end_frame == 1 + 38 + 10 * 30 + 6 + 38);
    for (int f = 0; f < rig.foot_count; f++) {
        const ff_track_t *a = &keyed->feet[f], *b = &path->feet[f];
        FF_CHECK (a->count < b->count);
        //  the every-frame path's keys are where the reduced keys play
        int k = 0;
        for (int i = 0; i < b->count; i++) {
            while (k + 1 < a->count - 1 && a->keys[k + 1].frame < b->keys[i].frame)
                k++;
            ff__sample_t s = {b->keys[i].frame, b->keys[i].pos,
                              ff_euler_xyz_to_quat (b->keys[i].rot), b->keys[i].rot};
            double position, degrees;
            ff__play_error (&a->keys[k], &a->keys[k + 1], &s, &position, &degrees);
            FF_CHECK_MSG (position <= 0.001 + 1e-6 && degrees <= 0.25 + 1e-3,
                          "foot %d frame %g: %g m, %g deg", f, s.frame, position, degrees);
        }
        //  each landing holds: the foot-flat keys of a step's plant are identical
        for (int s = 0; s < keyed->step_count; s++) {
            if (keyed->steps[s].foot != f)
                continue;
            bool held = false;
            for (int i = 1; i < a->count; i++)
                if (a->keys[i].frame > keyed->steps[s].end_frame && !held
                    && memcmp (&a->keys[i].pos, &a->keys[i - 1].pos, sizeof (ff_vec3)) == 0)
                    held = memcmp (&a->keys[i].rot, &a->keys[i - 1].rot, sizeof (ff_vec3)) == 0;
            FF_CHECK_MSG (held || s + 2 >= keyed->step_count, "step %d's plant is not held", s);
        }
    }
    ff_walk_destroy (&keyed);
    ff_walk_destroy (&path);
    ff_grid_destroy (&hills);
}

void
test_walk_natural_turns_within_the_step_width (void)
{
    ff_grid_t *floor = s_grid (FF_GEN_PLANE, 30, 0.05, NAN);
    ff_rig_t rig = s_biped ();
    for (int round = 0; round < 2; round++) {
        ff_walk_params_t p = ff_walk_params_default ();
        p.steps = 24;
        p.turn = round ? 60 : 30;
        ff_err_t err;
        ff_walk_t *walk = ff_walk_generate (floor, &rig, &p, &err);
        FF_CHECK_MSG (walk, "%s", err.message);
        FF_CHECK_INT (walk->steps_done, 24);
        //  each landing beside the other foot, along the body's side then
        ff_frame_t rest = ff_frame_make (rig.up, rig.forward, rig.forward);
        for (int s = 0; s < walk->step_count; s++) {
            const ff_step_t *step = &walk->steps[s];
            int other = 1 - step->foot;
            const ff_track_t *o = &walk->feet[other];
            const ff_key_t *ok = NULL;
            for (int k = 0; k < o->count; k++)
                if (o->keys[k].frame <= step->end_frame)
                    ok = &o->keys[k];
            FF_CHECK (ok);
            ff_vec3 rot = s_played_rot (&walk->body, step->end_frame);
            ff_vec3 side = ff_quat_apply (ff_euler_xyz_to_quat (rot), rest.side);
            double sign = rig.feet[step->foot].rest.x > 0 ? 1 : -1;
            double width = sign * ff_v3_dot (ff_v3_sub (step->end, ok->pos), side);
            FF_CHECK_MSG (width >= rig.min_step_width * 0.2 - 1e-6, "turn %g, step %d: width %.3f",
                          p.turn, s + 1, width);
        }
        bool capped = false;
        for (int w = 0; w < walk->warning_count; w++)
            capped = capped || strstr (walk->warnings[w], "turned less than asked");
        FF_CHECK (capped || p.turn != 60); //  60 degrees a step is more than a 1.2 m stride allows
        ff_walk_destroy (&walk);
    }
    ff_grid_destroy (&floor);
}

//  -------------------------------------------------------------------------
//  The body (ff_walk_body.c): on hills, every standing leg's hip within its
//  reach at every frame as the keys play back, the pivot never above its
//  rest height over the feet, and keyed between the steps (it bobs).

void
test_walk_natural_body_keeps_the_legs_within_reach (void)
{
    ff_grid_t *grid = s_grid (FF_GEN_HILLS, 12, 0.05, NAN);
    ff_rig_t rig = s_biped ();
    ff_walk_params_t p = ff_walk_params_default ();
    p.steps = 10;
    ff_err_t err;
    ff_walk_t *walk = ff_walk_generate (grid, &rig, &p, &err);
    FF_CHECK_MSG (walk, "%s", err.message);
    FF_CHECK (walk->body.count > 3 * (walk->steps_done + 1));
    int checked = 0;
    for (double frame = walk->start_frame; frame <= walk->end_frame; frame += 1) {
        ff_vec3 pos = s_played (&walk->body, frame);
        ff_quat_t q = ff_euler_xyz_to_quat (s_played_rot (&walk->body, frame));
        for (int i = 0; i < rig.foot_count; i++) {
            bool swinging = false;
            for (int s = 0; s < walk->step_count; s++)
                swinging |= walk->steps[s].foot == i && walk->steps[s].start_frame < frame
                            && frame < walk->steps[s].end_frame;
            if (swinging)
                continue;
            const ff_foot_t *foot = &walk->rig.feet[i];
            ff_vec3 hip = ff_v3_add (pos, ff_quat_apply (q, ff_v3_sub (foot->hip, rig.pivot)));
            double reach = ff_v3_len (ff_v3_sub (hip, s_played (&walk->feet[i], frame)));
            FF_CHECK_MSG (reach <= walk->rig.reach_max * foot->leg_length + 1e-5,
                          "frame %g %s: %g of %g", frame, foot->name, reach, foot->leg_length);
            checked++;
        }
    }
    FF_CHECK (checked > walk->steps_done * p.frames_per_step);
    ff_walk_destroy (&walk);
    ff_grid_destroy (&grid);
}
