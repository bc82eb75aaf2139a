/*  test_walk.c - walks on generated terrains, checked against the geometry
    the generators know exactly: every landing on the surface, every swing
    clear of it, steps as long as asked (or a warning saying why), planted
    feet that never slide, a gait that keeps its order, a body that follows.
*/
#include "ff_test.h"
#include "ff_terrain_gen.h"
#include "ff_walk.h"
#include "ff_writers.h"

typedef struct
{
    ff_gen_kind_t kind;
    ff_gen_options_t options;
    ff_grid_t *grid;
} s_world_t;

static s_world_t
s_world (ff_gen_kind_t kind, double size, double separation)
{
    s_world_t world = {kind, ff_gen_options_default (), NULL};
    world.options.size = size;
    world.options.separation = separation;
    ff_err_t err;
    ff_terrain_t *t = ff_terrain_generate (kind, &world.options, &err);
    FF_CHECK_MSG (t, "%s", err.message);
    world.grid = ff_grid_new (&t, NULL, &err);
    FF_CHECK_MSG (world.grid, "%s", err.message);
    return world;
}

static ff_rig_t
s_rig (ff_rig_template_t kind, double scale)
{
    ff_rig_t rig;
    ff_err_t err;
    FF_CHECK_MSG (ff_rig_template (&rig, kind, scale, &err) == 0, "%s", err.message);
    //  these tests hold the thesis style to its behaviour (the natural style's
    //  are in test_walk_natural.c)
    rig.style = FF_STYLE_THESIS;
    return rig;
}

static ff_walk_t *
s_walk (const s_world_t *world, const ff_rig_t *rig, const ff_walk_params_t *params)
{
    ff_err_t err;
    ff_walk_t *walk = ff_walk_generate (world->grid, rig, params, &err);
    FF_CHECK_MSG (walk, "walk failed: %s", err.message);
    return walk;
}

//  Height of a point above the generated surface, along the surface normal,
//  from the sample nearest it (exact for these lattices to a sample's size).
static double
s_height_above (const s_world_t *world, ff_vec3 p)
{
    ff_hit_t hit;
    FF_CHECK (ff_grid_snap (world->grid, p, &hit, NULL) == 0);
    return ff_v3_dot (ff_v3_sub (p, hit.point), hit.normal);
}

static bool
s_step_warned (const ff_walk_t *walk, int step_number)
{
    char prefix[32];
    snprintf (prefix, sizeof prefix, "step %d:", step_number);
    for (int w = 0; w < walk->warning_count; w++)
        if (strncmp (walk->warnings[w], prefix, strlen (prefix)) == 0)
            return true;
    return false;
}

//  The checks every walk must pass, on any terrain.
static void
s_check_walk (const s_world_t *world, const ff_walk_t *walk, double step_length)
{
    const ff_rig_t *rig = &walk->rig;
    double separation = ff_grid_separation (world->grid);
    int groups = rig->group_count;
    for (int s = 0; s < walk->step_count; s++) {
        const ff_step_t *step = &walk->steps[s];
        //  landings are samples of the terrain
        ff_hit_t hit;
        FF_CHECK (ff_grid_snap (world->grid, step->end, &hit, NULL) == 0);
        FF_CHECK_MSG (ff_v3_dist2 (hit.point, step->end) == 0,
                      "step record %d lands off the "
                      "terrain",
                      s);
        //  the mid point is clear of the ground under it
        double clear = s_height_above (world, step->mid);
        FF_CHECK_MSG (clear > 0.5 * rig->clearance || ff_v3_dist2 (step->start, step->end) == 0,
                      "step record %d: the swing's mid point is %.4g above the ground", s, clear);
        //  the arc through lift, mid and land stays above the ground
        for (int k = 2; k <= 8; k++) {
            double t = k / 10.0;
            ff_vec3 chord = ff_v3_lerp (step->start, step->end, t);
            ff_vec3 middle = ff_v3_lerp (step->start, step->end, 0.5);
            ff_vec3 arc = ff_v3_madd (chord, ff_v3_sub (step->mid, middle), 4 * t * (1 - t));
            FF_CHECK_MSG (s_height_above (world, arc) > -0.5 * separation,
                          "step record %d: the swing passes through the ground at t=%.1f", s, t);
        }
    }
    //  group moves follow the gait's order
    int move = -1, last_frame = -1;
    for (int s = 0; s < walk->step_count; s++) {
        if ((int) walk->steps[s].start_frame != last_frame) {
            move++;
            last_frame = (int) walk->steps[s].start_frame;
        }
        FF_CHECK_INT (walk->steps[s].group, move % groups);
        //  after the first cycle a stride is as long as asked, or a warning says why
        if (move >= groups) {
            double got = ff_v3_len (ff_v3_sub (walk->steps[s].end, walk->steps[s].start));
            bool as_asked = fabs (got - step_length) <= fmax (0.25 * step_length, 1.5 * separation);
            FF_CHECK_MSG (as_asked || s_step_warned (walk, move + 1),
                          "step %d: a stride of %.4g where %.4g was asked, with no warning",
                          move + 1, got, step_length);
        }
    }
    //  a planted foot's keys are identical from landing to lift, and every
    //  track is in frame order, ending on the last frame
    for (int f = 0; f < rig->foot_count; f++) {
        const ff_track_t *track = &walk->feet[f];
        FF_CHECK (track->count >= 1);
        for (int k = 1; k < track->count; k++)
            FF_CHECK (track->keys[k].frame > track->keys[k - 1].frame);
        FF_CHECK (track->keys[track->count - 1].frame == walk->end_frame);
        for (int s = 0; s < walk->step_count; s++) {
            const ff_step_t *step = &walk->steps[s];
            if (step->foot != f)
                continue;
            //  the key at the step's lift is the previous landing, unchanged
            for (int k = 1; k < track->count; k++)
                if (track->keys[k].frame == step->start_frame) {
                    const ff_key_t *lift = &track->keys[k], *held = &track->keys[k - 1];
                    FF_CHECK_MSG (memcmp (&lift->pos, &held->pos, sizeof lift->pos) == 0
                                      && memcmp (&lift->rot, &held->rot, sizeof lift->rot) == 0,
                                  "foot %s slides between frames %g and %g", rig->feet[f].name,
                                  held->frame, lift->frame);
                }
        }
    }
    FF_CHECK_INT (walk->body.count, walk->steps_done + 1);
}

static ff_walk_params_t
s_params (int steps)
{
    ff_walk_params_t p = ff_walk_params_default ();
    p.steps = steps;
    return p;
}

void
test_walk_biped_on_hills (void)
{
    s_world_t world = s_world (FF_GEN_HILLS, 20, 0.05);
    ff_rig_t rig = s_rig (FF_RIG_BIPED, 1);
    ff_walk_params_t p = s_params (14);
    p.has_at = true;
    p.at = ff_v3 (0, 1, -7);
    ff_walk_t *walk = s_walk (&world, &rig, &p);
    FF_CHECK_INT (walk->steps_done, 14);
    FF_CHECK_INT (walk->step_count, 14);
    s_check_walk (&world, walk, rig.step_length);
    //  landings lie on the analytic surface
    for (int s = 0; s < walk->step_count; s++) {
        ff_vec3 e = walk->steps[s].end;
        FF_CHECK_NEAR (e.y, ff_gen_hills_height (&world.options, e.x, e.z), 1e-5);
    }
    //  the walk goes forward (+Z) and keeps to its line
    FF_CHECK (walk->steps[13].end.z > -7 + 6);
    for (int s = 0; s < walk->step_count; s++)
        FF_CHECK_MSG (fabs (walk->steps[s].end.x) < 0.35, "strayed to x = %g",
                      walk->steps[s].end.x);
    //  an upright body stays upright: no roll, no pitch
    for (int k = 0; k < walk->body.count; k++) {
        FF_CHECK_NEAR (walk->body.keys[k].rot.x, 0, 1e-6);
        FF_CHECK_NEAR (walk->body.keys[k].rot.z, 0, 1e-6);
    }
    ff_walk_destroy (&walk);
    FF_CHECK (walk == NULL);
    ff_grid_destroy (&world.grid);
}

void
test_walk_biped_up_stairs_lands_on_treads (void)
{
    s_world_t world = s_world (FF_GEN_STAIRS, 10, 0.05);
    ff_rig_t rig = s_rig (FF_RIG_BIPED, 1);
    ff_walk_params_t p = s_params (12);
    p.has_at = true;
    p.at = ff_v3 (0, 1, -2);
    ff_walk_t *walk = s_walk (&world, &rig, &p);
    s_check_walk (&world, walk, rig.step_length);
    double top = 0;
    for (int s = 0; s < walk->step_count; s++) {
        const ff_step_t *step = &walk->steps[s];
        //  a tread's normal is up: no foot stands on a riser
        FF_CHECK_MSG (step->normal_end.y > 0.99, "landed on a riser at (%g %g %g)", step->end.x,
                      step->end.y, step->end.z);
        double rise = step->end.y / 0.15;
        FF_CHECK_NEAR (rise, round (rise), 1e-4);
        top = fmax (top, step->end.y);
    }
    FF_CHECK (top >= 1.0); //  it climbed
    ff_walk_destroy (&walk);
    ff_grid_destroy (&world.grid);
}

void
test_walk_biped_stays_on_the_bridge (void)
{
    s_world_t world = s_world (FF_GEN_BRIDGE, 20, 0.05);
    ff_rig_t rig = s_rig (FF_RIG_BIPED, 1);
    ff_walk_params_t p = s_params (24);
    p.has_at = true;
    p.at = ff_v3 (0, 1.4, -8); //  standing on the deck, 0.4 up
    ff_walk_t *walk = s_walk (&world, &rig, &p);
    s_check_walk (&world, walk, rig.step_length);
    FF_CHECK_INT (walk->steps_done, 24);
    for (int s = 0; s < walk->step_count; s++)
        FF_CHECK_MSG (fabs (walk->steps[s].end.y - 0.4) < 1e-6, "left the deck at step record %d",
                      s);
    for (int f = 0; f < 2; f++)
        FF_CHECK_NEAR (walk->feet[f].keys[0].pos.y, 0.4,
                       1e-6); //  snapped to the deck, not the floor
    ff_walk_destroy (&walk);
    ff_grid_destroy (&world.grid);
}

void
test_walk_spider_climbs_the_wall (void)
{
    s_world_t world = s_world (FF_GEN_WALL, 20, 0.02);
    ff_rig_t rig = s_rig (FF_RIG_SPIDER, 3);
    ff_walk_params_t p = s_params (ff_test_quick () ? 40 : 60);
    p.has_at = true;
    p.at = ff_v3 (0, rig.pivot.y, -2);
    ff_walk_t *walk = s_walk (&world, &rig, &p);
    s_check_walk (&world, walk, rig.step_length);
    FF_CHECK_INT (walk->steps_done, p.steps);
    //  every landing is on a face of the terrain: floor, wall front, top, back
    double thickness = 1.0, height = 5.0, highest = 0;
    for (int s = 0; s < walk->step_count; s++) {
        ff_vec3 e = walk->steps[s].end;
        bool floor = fabs (e.y) < 1e-6 && (e.z < 0 || e.z > thickness);
        bool front = fabs (e.z) < 1e-6 && e.y >= 0 && e.y <= height;
        bool top = fabs (e.y - height) < 1e-6 && e.z >= 0 && e.z <= thickness;
        bool back = fabs (e.z - thickness) < 1e-6;
        FF_CHECK_MSG (floor || front || top || back, "landed in the air at (%g %g %g)", e.x, e.y,
                      e.z);
        highest = fmax (highest, e.y);
    }
    FF_CHECK_MSG (highest > 2, "climbed only to %g", highest);
    //  while all eight feet were on the wall's face, the aligned body faced up
    //  it, its up along the wall's normal (-Z), and hung off the wall
    bool seen = false;
    for (int k = 1; k < walk->body.count; k++) {
        double frame = walk->body.keys[k].frame;
        bool all_on_face = true;
        for (int f = 0; f < rig.foot_count && all_on_face; f++) {
            const ff_track_t *track = &walk->feet[f];
            int i = 0;
            while (i + 1 < track->count && track->keys[i + 1].frame <= frame)
                i++;
            all_on_face = fabs (track->keys[i].pos.z) < 1e-6 && track->keys[i].pos.y > 0.1;
        }
        if (!all_on_face)
            continue;
        seen = true;
        ff_quat_t q = ff_euler_xyz_to_quat (walk->body.keys[k].rot);
        ff_vec3 up = ff_quat_apply (q, ff_v3 (0, 1, 0));
        FF_CHECK_MSG (up.z < -0.99, "frame %g: the body's up is (%g %g %g)", frame, up.x, up.y,
                      up.z);
        FF_CHECK (walk->body.keys[k].pos.z < 0);
    }
    FF_CHECK_MSG (seen, "the spider never had all its feet on the wall");
    ff_walk_destroy (&walk);
    ff_grid_destroy (&world.grid);
}

void
test_walk_spider_round_the_sphere (void)
{
    s_world_t world = s_world (FF_GEN_SPHERE, 6, 0.02);
    ff_rig_t rig = s_rig (FF_RIG_SPIDER, 2);
    ff_walk_params_t p = s_params (ff_test_quick () ? 40 : 80);
    p.has_at = true;
    p.at = ff_v3 (0, 3 + rig.pivot.y, 0);
    ff_walk_t *walk = s_walk (&world, &rig, &p);
    s_check_walk (&world, walk, rig.step_length);
    FF_CHECK_INT (walk->steps_done, p.steps);
    double lowest = 3;
    for (int s = 0; s < walk->step_count; s++) {
        FF_CHECK_NEAR (ff_v3_len (walk->steps[s].end), 3, 1e-5);
        lowest = fmin (lowest, walk->steps[s].end.y);
    }
    FF_CHECK_MSG (lowest < 1.5, "went only down to y = %g: it did not go round", lowest);
    //  the body hangs at its height along the feet's mean normal: outside the ball
    for (int k = 0; k < walk->body.count; k++)
        FF_CHECK (ff_v3_len (walk->body.keys[k].pos) > 3);
    ff_walk_destroy (&walk);
    ff_grid_destroy (&world.grid);
}

void
test_walk_spider_hangs_below_a_ceiling (void)
{
    s_world_t world = {FF_GEN_TILTED, ff_gen_options_default (), NULL};
    world.options.size = 6;
    world.options.separation = 0.02;
    world.options.normal = ff_v3 (0, -1, 0); //  a ceiling at y = 0
    ff_terrain_t *t = ff_terrain_generate (FF_GEN_TILTED, &world.options, NULL);
    world.grid = ff_grid_new (&t, NULL, NULL);
    ff_rig_t rig = s_rig (FF_RIG_SPIDER, 2);
    ff_walk_params_t p = s_params (20);
    p.has_up = true;
    p.up = ff_v3 (0, -1, 0);
    p.has_at = true;
    p.at = ff_v3 (0, -rig.pivot.y, -1);
    ff_walk_t *walk = s_walk (&world, &rig, &p);
    s_check_walk (&world, walk, rig.step_length);
    for (int k = 0; k < walk->body.count; k++)
        FF_CHECK_NEAR (walk->body.keys[k].pos.y, -rig.pivot.y, 1e-5);
    for (int s = 0; s < walk->step_count; s++)
        FF_CHECK (walk->steps[s].mid.y < -0.5 * rig.clearance); //  swings hang down
    ff_walk_destroy (&walk);
    ff_grid_destroy (&world.grid);
}

void
test_walk_hexapod_tripods_and_quadruped (void)
{
    s_world_t world = s_world (FF_GEN_HILLS, 12, 0.02);
    ff_rig_t hexapod = s_rig (FF_RIG_HEXAPOD, 2);
    ff_walk_params_t p = s_params (31); //  odd: honoured, not rounded up
    ff_walk_t *walk = s_walk (&world, &hexapod, &p);
    s_check_walk (&world, walk, hexapod.step_length);
    FF_CHECK_INT (walk->steps_done, 31);
    FF_CHECK_INT (walk->step_count, 31 * 3); //  three legs a step
    FF_CHECK (walk->end_frame == 1 + 31 * 12);
    ff_walk_destroy (&walk);

    ff_rig_t dog = s_rig (FF_RIG_QUADRUPED, 1);
    p = s_params (24);
    walk = s_walk (&world, &dog, &p);
    s_check_walk (&world, walk, dog.step_length);
    FF_CHECK_INT (walk->step_count, 24);
    ff_walk_destroy (&walk);
    ff_grid_destroy (&world.grid);
}

//  The foot's place in the body's frame, from the body key at a frame.
static ff_vec3
s_in_body (const ff_key_t *body, ff_vec3 p, const ff_rig_t *rig)
{
    ff_quat_t q = ff_euler_xyz_to_quat (body->rot);
    ff_frame_t rest = ff_frame_make (rig->up, rig->forward, rig->forward);
    ff_frame_t now = {ff_quat_apply (q, rest.side), ff_quat_apply (q, rest.up),
                      ff_quat_apply (q, rest.forward)};
    ff_vec3 r = ff_v3_sub (p, body->pos);
    return ff_v3 (ff_v3_dot (r, now.side), ff_v3_dot (r, now.up), ff_v3_dot (r, now.forward));
}

void
test_walk_keeps_its_rhythm_for_ten_thousand_steps (void)
{
    //  Round and round a plane: after 10,000 steps the groups still alternate
    //  in order and no foot has drifted from its place under the body.
    s_world_t world = s_world (FF_GEN_PLANE, 12, 0.05);
    ff_rig_t rig = s_rig (FF_RIG_BIPED, 1);
    ff_walk_params_t p = s_params (ff_test_quick () ? 2000 : 10000);
    p.turn = 7.5; //  a circle of radius 0.6 / (2 sin 3.75 deg) = 4.6 m about the origin
    p.has_at = true;
    p.at = ff_v3 (-4.59, 1, 0);
    ff_walk_t *walk = s_walk (&world, &rig, &p);
    FF_CHECK_INT (walk->steps_done, p.steps);
    FF_CHECK_INT (walk->warning_count, 0);
    for (int s = 0; s < walk->step_count; s++)
        FF_CHECK_INT (walk->steps[s].group, s % 2);
    for (int k = 0; k < walk->body.count; k += 7) {
        const ff_key_t *body = &walk->body.keys[k];
        for (int f = 0; f < 2; f++) {
            //  where the foot is at the body key's frame: its last key at or before it
            const ff_track_t *track = &walk->feet[f];
            int i = 0;
            while (i + 1 < track->count && track->keys[i + 1].frame <= body->frame)
                i++;
            ff_vec3 place = s_in_body (body, track->keys[i].pos, &rig);
            ff_vec3 rest = ff_v3_sub (rig.feet[f].rest, rig.pivot);
            double off = ff_v3_len (ff_v3_sub (place, rest));
            FF_CHECK_MSG (off <= rig.step_length, "frame %g: foot %s is %.3g from its rest place",
                          body->frame, rig.feet[f].name, off);
        }
    }
    ff_walk_destroy (&walk);
    ff_grid_destroy (&world.grid);
}

void
test_walk_turns_and_follows_a_path (void)
{
    s_world_t world = s_world (FF_GEN_PLANE, 30, 0.05);
    ff_rig_t rig = s_rig (FF_RIG_BIPED, 1);
    ff_walk_params_t p = s_params (20);
    p.turn = 9;
    ff_walk_t *walk = s_walk (&world, &rig, &p);
    s_check_walk (&world, walk, rig.step_length);
    //  the heading turns 9 degrees a step: the body's yaw after 20 steps is 180
    FF_CHECK_NEAR (walk->body.keys[walk->body.count - 1].rot.y, 180, 1e-3);
    ff_walk_destroy (&walk);

    ff_vec3 path[3] = {ff_v3 (0, 0, 5), ff_v3 (5, 0, 8), ff_v3 (8, 0, 3)};
    p = s_params (200);
    p.path = path;
    p.path_count = 3;
    walk = s_walk (&world, &rig, &p);
    s_check_walk (&world, walk, rig.step_length);
    FF_CHECK_MSG (walk->steps_done < 200, "never finished the path");
    FF_CHECK_INT (walk->warning_count, 0);
    const ff_key_t *end = &walk->body.keys[walk->body.count - 1];
    double away = hypot (end->pos.x - 8, end->pos.z - 3);
    FF_CHECK_MSG (away < rig.step_length, "ended %.3g from the last waypoint", away);
    ff_walk_destroy (&walk);
    ff_grid_destroy (&world.grid);
}

void
test_walk_slope_adaptation_shortens_steps_uphill (void)
{
    //  A ramp rising 30 degrees along +Z: adapted steps are shorter, by the
    //  gradient, and never by more than half.
    s_world_t world = {FF_GEN_TILTED, ff_gen_options_default (), NULL};
    world.options.size = 16;
    world.options.separation = 0.04;
    world.options.normal = ff_v3 (0, cos (30 * FF_DEG), -sin (30 * FF_DEG));
    ff_terrain_t *t = ff_terrain_generate (FF_GEN_TILTED, &world.options, NULL);
    world.grid = ff_grid_new (&t, NULL, NULL);
    ff_rig_t rig = s_rig (FF_RIG_BIPED, 1);
    ff_walk_params_t p = s_params (10);
    p.has_at = true;
    p.at = ff_v3 (0, 1 - 4 * tan (30 * FF_DEG), -4);
    ff_walk_t *plain = s_walk (&world, &rig, &p);
    p.slope_adapt = 1;
    ff_walk_t *adapted = s_walk (&world, &rig, &p);
    FF_CHECK_INT (adapted->warning_count, 0);
    double plain_run = 0, adapted_run = 0;
    for (int s = 2; s < 10; s++) {
        plain_run += ff_v3_len (ff_v3_sub (plain->steps[s].end, plain->steps[s].start));
        adapted_run += ff_v3_len (ff_v3_sub (adapted->steps[s].end, adapted->steps[s].start));
    }
    //  grade along the walk: sin 30 = 0.5 of the travel is rise, so each
    //  step is aimed at half its target; the body, following the feet, then
    //  asks a little less again: about 0.43 in all
    FF_CHECK_MSG (adapted_run < 0.6 * plain_run && adapted_run > 0.3 * plain_run,
                  "adapted %.3g against %.3g", adapted_run, plain_run);
    ff_walk_destroy (&plain);
    ff_walk_destroy (&adapted);
    ff_grid_destroy (&world.grid);
}

void
test_walk_ends_at_the_edge_with_a_warning (void)
{
    s_world_t world = s_world (FF_GEN_PLANE, 6, 0.05);
    ff_rig_t rig = s_rig (FF_RIG_BIPED, 1);
    ff_walk_params_t p = s_params (40);
    ff_walk_t *walk = s_walk (&world, &rig, &p);
    FF_CHECK (walk->steps_done < 40);
    FF_CHECK (walk->steps_done > 2);
    FF_CHECK (walk->warning_count >= 1);
    const char *last = walk->warnings[walk->warning_count - 1];
    char expect[64];
    snprintf (expect, sizeof expect, "step %d: foot ", walk->steps_done + 1);
    FF_CHECK_CONTAINS (last, expect);
    FF_CHECK_CONTAINS (last, "found no foothold");
    FF_CHECK (walk->end_frame == 1 + walk->steps_done * 12);
    s_check_walk (&world, walk, rig.step_length);
    for (int s = 0; s < walk->step_count; s++)
        FF_CHECK (fabs (walk->steps[s].end.z) <= 3);
    ff_walk_destroy (&walk);
    ff_grid_destroy (&world.grid);
}

void
test_walk_is_deterministic_and_placeable (void)
{
    s_world_t world = s_world (FF_GEN_HILLS, 20, 0.05);
    ff_rig_t rig = s_rig (FF_RIG_BIPED, 1);
    ff_walk_params_t p = s_params (9);
    p.has_at = true;
    p.at = ff_v3 (4, 1.5, 2);
    p.has_facing = true;
    p.facing = ff_v3 (-1, 0, 0);
    ff_buf_t a, b;
    ff_buf_init (&a, 0);
    ff_buf_init (&b, 0);
    ff_walk_t *one = s_walk (&world, &rig, &p), *two = s_walk (&world, &rig, &p);
    FF_CHECK (ff_write_json (one, &a) == 0 && ff_write_json (two, &b) == 0);
    FF_CHECK (a.length == b.length && memcmp (a.data, b.data, a.length) == 0);
    //  placed at x = 4 facing -X: it starts there and walks towards -X
    FF_CHECK (fabs (one->feet[0].keys[0].pos.x - 4) < 0.2);
    FF_CHECK (one->steps[8].end.x < 4 - 3);
    FF_CHECK (fabs (one->steps[8].end.z - 2) < 0.35);
    s_check_walk (&world, one, rig.step_length);
    ff_buf_free (&a);
    ff_buf_free (&b);
    ff_walk_destroy (&one);
    ff_walk_destroy (&two);
    ff_grid_destroy (&world.grid);
}

void
test_walk_rejects_bad_parameters (void)
{
    s_world_t world = s_world (FF_GEN_PLANE, 4, 0.1);
    ff_rig_t rig = s_rig (FF_RIG_BIPED, 1);
    ff_walk_params_t p;
    ff_err_t err;
#define S_BAD(field_assignment, fragment)                                                          \
    p = s_params (4);                                                                              \
    field_assignment;                                                                              \
    FF_CHECK (ff_walk_generate (world.grid, &rig, &p, &err) == NULL);                              \
    FF_CHECK_CONTAINS (err.message, fragment)
    S_BAD (p.steps = -1, "steps: -1");
    S_BAD (p.steps = FF_WALK_MAX_STEPS + 1, "steps");
    S_BAD (p.frames_per_step = 0, "frames_per_step");
    S_BAD (p.fps = 0, "fps");
    S_BAD (p.fps = NAN, "fps");
    S_BAD (p.turn = 400, "turn");
    S_BAD (p.step_length = -2, "step_length");
    S_BAD (p.step_height = INFINITY, "step_height");
    S_BAD ((p.has_at = true, p.at = ff_v3 (NAN, 0, 0)), "at");
    S_BAD ((p.has_facing = true, p.facing = ff_v3 (0, 0, 0)), "facing");
    S_BAD ((p.has_facing = true, p.facing = ff_v3 (0, 2, 0)), "parallel to up");
    S_BAD ((p.path = &p.at, p.path_count = FF_WALK_MAX_WAYPOINTS + 1), "path");
#undef S_BAD
    //  zero steps: just the snapped pose
    p = s_params (0);
    ff_walk_t *walk = s_walk (&world, &rig, &p);
    FF_CHECK_INT (walk->steps_done, 0);
    FF_CHECK_INT (walk->feet[0].count, 1);
    ff_walk_destroy (&walk);
    ff_grid_destroy (&world.grid);
}
