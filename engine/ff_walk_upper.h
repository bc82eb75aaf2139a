/*  ff_walk_upper.h - the natural style's upper body: the nodes a rig
    declares (pelvis, chest, head, shoulders, tail, arms, knee targets),
    keyed at every frame from the walk's solved body and feet, locked to
    the gait (issue "A body that walks", point 3).

    Each node rides on the body (its rest place, the rig's `rest`, carried
    by the body's pose) and turns about the body's own axes by the gait's
    signals, measured from the feet as the keys play: the stride (which
    side's feet are ahead, along the body's forward, over half a step), the
    stance (which side's feet stand, averaged over a quarter step) and the
    speed (the body's, over the walk's own pace). So every node comes to
    rest when the walk does.

    - pelvis: yaw with the stride (the leading leg's hip forward, 4 degrees
      a biped), roll with the stance (the swinging side's hip lower, 4),
      tilt with the landings (2); a multiped's at half those, from its hind
      feet;
    - chest: counter-rotates the pelvis (0.6 of its yaw the other way, half
      its roll);
    - head: steady in the world: facing the body's heading, upright along
      gravity's up (a body on a wall or ceiling: along its own up), riding
      the body;
    - shoulders: as the pelvis, from the fore feet; tail: yaws against the
      hind feet's stride (6 degrees);
    - arms: swing about the body's side axis opposite their side's legs,
      15 degrees at the walk's pace, more when faster (at most 1.5 times);
    - knee: a pole target half a leg in front of the knee (the midpoint of
      hip and foot), where the IK knee should point: forward for a biped
      and a quadruped's hind legs, back for its fore legs (elbows), up and
      out for more legs; turned with the body, on walls and ceilings too.

    Internal to the engine (ff__).
*/
#ifndef FF_WALK_UPPER_H_INCLUDED
#define FF_WALK_UPPER_H_INCLUDED

#include "ff_walk.h"
#include "ff_walk_keys.h"

//  Key every node of walk->rig (walk->node_count, walk->nodes) from its
//  feet and body tracks. 0, or -1 when out of memory.
int ff__upper_solve (ff_walk_t *walk, ff_vec3 gravity_up, ff__tolerance_t tolerance);

#endif
