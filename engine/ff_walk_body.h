/*  ff_walk_body.h - the natural style's body: solved at every frame from
    the feet the earlier stages keyed (issue "A body that walks").

    The step-by-step planner keys the body once a step (where the thesis
    puts it: the feet's centroid plus the rest offset, turned to the
    planned heading and up). That track is the plan; this stage replaces it
    with a body that walks, frame by frame:

    - carried along by the feet's centroid averaged over a gait cycle (three
      passes of a moving average, the path's ends reflected through
      themselves so that it starts and ends on the feet: no lurch at each
      step), and turned by the plan's rotations interpolated smoothly
      between steps;
    - aligned bodies (multipeds) have their roll off the world's up drawn
      back by FF__BODY_ROLL_TO_UP, and pitch so that the fore and the hind
      legs each keep their reach: the spine follows the ground;
    - swayed across towards the standing feet by the rig's `sway`;
    - upright bodies lean forward into a climb (a third of its slope) and
      towards the inside of a turn (atan (v w / g)), at most
      FF__BODY_MAX_LEAN and changing by FF__BODY_LEAN_RATE a frame at most;
    - as high as the standing legs allow: every standing leg's hip (the
      rig's `feet[i].hip`, carried by the body) within reach.max x its
      `leg_length` of its foot's key point and, where the other legs allow
      it, no nearer than reach.min x it (a warning counts the frames where
      they do not), never above the rest height,
      dipped in the gait's rhythm by the rig's `bob` (lowest as a foot
      lands), and its vertical acceleration at most FF__BODY_ACCELERATION x
      the mean leg length (m/s^2), by a Lasry-Lions regularisation that
      stays below the reach limit;
    - setting off from rest over the feet, when the walk has a lead-in: its
      path (from the first lift) played faster and faster over the first
      2 x lead_in frames, its rate rising linearly from 0 to 1, so it
      leaves with no speed and is on the path, at its pace, from there;
    - after a closing step, slowed to rest over the feet in the walk's last
      `settle` frames: its path is played slower and slower (a time warp
      whose rate falls linearly to 0 over 2 x settle frames), so it arrives
      over the feet as they stand with no speed left, its speed falling by
      at most 1/(2 x settle) of it a frame;
    - multipeds: the centre of mass (the rig's `com`) kept over the polygon
      of the standing feet, seen along the world's up, by the least shift
      that does it (not on walls and ceilings, where the feet hold on).

    The result is sampled at every frame and reduced to keys as the feet
    are (ff_walk_keys.h), within a tenth of the walk's tolerance and at most
    0.01% of the mean leg: the body's curves are gentle, and its velocity
    under linear playback must not jump (the legs are kept that much inside
    their reach, so the keys' rounding cannot take them past it).

    Internal to the engine (ff__).
*/
#ifndef FF_WALK_BODY_H_INCLUDED
#define FF_WALK_BODY_H_INCLUDED

#include "ff_walk.h"
#include "ff_walk_keys.h"

//  The most the body's height accelerates, per metre of mean leg length, in
//  m/s^2 (4 m/s^2 for the biped template's 1 m legs). A person walking at two
//  steps a second bobs 4 to 5 cm, which is 3.2 to 4 m/s^2 at the bottom of
//  each dip: a bound of 3 would flatten a walker's bob to under 3 cm.
#define FF__BODY_ACCELERATION 4.0
//  ... and at the walk's ends, while it sets off and comes to rest and a
//  step beyond, fading to the above over the next two: the body starts
//  from rest and comes back to it without a jolt (0.35 m/s^2 is 0.015 m/s
//  a frame at 24 fps; the path's own warps at the ends add their 0.04). It
//  bounds the height off the path, not the path's climb on a slope.
#define FF__BODY_END_ACCELERATION 0.35
//  How much of an aligned body's roll off the world's up is drawn back (0:
//  the ground's roll, 1: none).
#define FF__BODY_ROLL_TO_UP 0.5
//  The most a multiped's spine pitches off the plan to keep its legs'
//  reach, in radians.
#define FF__BODY_MAX_PITCH 0.5
//  The most an upright body leans into a climb or a turn (degrees), and how
//  fast its lean may change (degrees a frame).
#define FF__BODY_MAX_LEAN 8.0
#define FF__BODY_LEAN_RATE 0.5

//  A message for the walk's warnings.
typedef void (ff__body_warn_fn) (void *arg, const char *text);

//  Solve the body of a walk whose feet are keyed and whose body track holds
//  the plan (a key at the start and after each step): walk->body is
//  replaced. gravity_up is the placed rig's up. Warnings (legs that could
//  not keep their reach) go to warn (arg, text). 0, or -1 when out of
//  memory (walk->body is then unchanged).
//  settle (an int): the frames at the walk's end (after its closing step) in which
//  the feet stand and the body comes to rest over them; 0 for none.
//  lead_in: the frames at its start in which the feet stand and the body
//  sets off from rest over them, before the first lift; 0 for none.
int ff__body_solve (ff_walk_t *walk, ff_vec3 gravity_up, int lead_in, int settle,
                    ff__tolerance_t tolerance, ff__body_warn_fn *warn, void *arg);

#endif
