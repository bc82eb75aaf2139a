/*  ff_walk.h - walk generation: the thesis' MEL loop, in the engine, and the
    natural style past it.

    Given a grid, a rig and parameters, ff_walk_generate puts every foot on
    the terrain step after step and keys it, and carries the body along. In
    the thesis style (`--style thesis`, the 2005 tool's walk):
    - the starting feet are snapped to the terrain (the thesis' "Snap
      Character To Terrain");
    - a step moves one gait group. A foot's target is its rest position
      carried half a step ahead in the body's frame at mid-step, the frame's
      forward kept tangent to the terrain (the thesis' target and central
      locators), so no foot lags and steps do not shrink on slopes. The
      first cycle ramps up from standing (group j of G moves j/G of a step),
      after which every foot travels step_length each time it steps (at
      once when the groups are the same size, within a few cycles if not);
    - the landing is the terrain's next-foothold answer (ff_grid_next_from);
    - the swing is keyed lift, mid, land; the mid point is the midpoint
      raised along the mean of the two normals by the step height, and
      higher where the terrain between would otherwise come within the
      clearance of the arc;
    - each foot key carries the foot's orientation: up along the surface
      normal where it stands, forward along the heading; a planted foot's
      keys are identical until it lifts;
    - the body is the centroid of the feet plus its rest offset (so moving k
      of n feet moves it by the sum of their displacements over n), upright
      or aligned to the feet's mean normal;
    - turns per step, or a polyline path to follow; optional slope
      adaptation shortens steps by the gradient.
    The natural style (the default) plans the footholds the same way and
    then makes a foot of them (docs/how-walks-are-made.md):
    - the landing is the supported sole nearest the ideal point
      (ff_walk_sole.h): heel, ball and toe carried, nothing inside the sole,
      the foot on the plane fitted to the ground under it;
    - the stance rolls (heel strike, foot flat, heel-off about the ball) and
      the swing is a designed curve, checked clear of the ground as it plays
      back (ff_walk_foot.h);
    - both are sampled every frame and reduced to the keys linear playback
      needs (ff_walk_keys.h, key_tolerance), which every writer plays
      linearly; planted feet hold with identical keys;
    - a turn never crosses the feet: no landing comes nearer the feet of the
      other side than the rig's min_step_width, and a step whose turn would
      is turned less, with a warning.
    A walk is a pure function of (terrain, rig, parameters): the same inputs
    give the same keys, in-process or on the farm.
*/
#ifndef FF_WALK_H_INCLUDED
#define FF_WALK_H_INCLUDED

#include "ff_grid.h"
#include "ff_rig.h"
#include "ff_rotation.h"

#define FF_WALK_MAX_STEPS 100000
#define FF_WALK_MAX_WAYPOINTS 10000
#define FF_WALK_MAX_WARNINGS 100
#define FF_WALK_LAST_FRAME 4000000
//  The natural style's key tolerance by default (the walk's units: metres
//  for the templates), and its rotation tolerance (degrees).
#define FF_WALK_KEY_TOLERANCE 0.001
#define FF_WALK_KEY_DEGREES 0.25

typedef struct
{
    int steps;           //  group moves to make (default 8); with a path, the most
    double step_length;  //  NAN: the rig's
    double step_height;  //  NAN: the rig's
    int frames_per_step; //  default 12
    double start_frame;  //  default 1
    double fps;          //  default 24
    double turn;         //  degrees per step, about the body's up (default 0)
    const ff_vec3 *path; //  waypoints to follow (not owned), or NULL
    int path_count;
    double max_turn;    //  with a path: the most the heading turns a step (default 30)
    double slope_adapt; //  0 off; k shortens a step by k x its gradient (at most by half)
    bool has_at, has_facing, has_up;
    ff_vec3 at;     //  put the rig's body pivot here
    ff_vec3 facing; //  turn the rig to face this way
    ff_vec3 up;     //  ... with this up
    int style;           //  -1: the rig's; else an ff_style_t
    double key_tolerance; //  NAN: FF_WALK_KEY_TOLERANCE (natural style)
} ff_walk_params_t;

//  One key: a frame, a position, and Euler XYZ rotation in degrees.
typedef struct
{
    double frame;
    ff_vec3 pos;
    ff_vec3 rot;
} ff_key_t;

typedef struct
{
    int count, capacity;
    ff_key_t *keys;
} ff_track_t;

//  One foot's step: where it lifted, its swing's mid point, where it landed.
typedef struct
{
    int foot;  //  index into the rig's feet
    int group; //  index into the rig's groups
    ff_vec3 start, mid, end;
    ff_vec3 normal_start, normal_end;
    double start_frame, end_frame;
} ff_step_t;

typedef struct
{
    char terrain[FF_TERRAIN_ID_HEX];
    ff_rig_t rig; //  a copy: the walk's names come from it
    ff_style_t style;     //  how it was made (natural keys play back linearly)
    double key_tolerance; //  (natural) the most linear playback strays from the path
    double fps, start_frame, end_frame;
    int frames_per_step;
    int steps_done; //  group moves made (fewer than asked when it ended early)
    int step_count; //  ff_step_t records: one per foot moved
    int step_capacity;
    ff_step_t *steps;
    ff_track_t feet[FF_RIG_MAX_FEET];
    ff_track_t body;
    //  (natural) the upper body's tracks, one per node of the rig's, in its order
    int node_count;
    ff_track_t nodes[FF_RIG_MAX_NODES];
    int warning_count;
    char warnings[FF_WALK_MAX_WARNINGS][256];
} ff_walk_t;

//  Defaults for every parameter.
ff_walk_params_t ff_walk_params_default (void);

//  Generate a walk. Returns the walk (free it with ff_walk_destroy) or NULL
//  with err filled for invalid parameters. A step that cannot find a foothold
//  is not an error: the walk ends early with a warning naming the step and
//  the foot, and never keys a foot below or inside the surface.
ff_walk_t *ff_walk_generate (const ff_grid_t *grid, const ff_rig_t *rig,
                             const ff_walk_params_t *params, ff_err_t *err);

void ff_walk_destroy (ff_walk_t **self_p);

#endif
