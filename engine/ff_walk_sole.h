/*  ff_walk_sole.h - fitting the sole: where a whole foot, not a point, can
    stand (the natural style).

    A landing is scored on the sole's footprint about its key point (the
    rig's `sole`: heel behind, ball and toe in front, its width across),
    laid on a candidate sample facing the walk's heading:
    - the samples under the footprint within FF__SOLE_CONTACT of the
      candidate's tangent plane support it, and the sole's plane is fitted
      to them (least squares), then raised onto the highest of them (a rigid
      sole rests on the high points, never through them); the foot stands on
      that plane, oriented by its normal, not by one sample's;
    - a sample under the footprint above the plane by more than the contact
      tolerance is ground the sole would be inside of (the toe in a riser,
      a rock under the arch): the candidate is refused;
    - the ball must be supported (a sample under it near the plane), and
      heel and toe too, unless what overhangs, measured along the sole, is
      at most FF__SOLE_OVERHANG of its length (the toe over a stair's
      nosing going down, the heel off a tread shorter than the foot going
      up).
    Among the candidates near the ideal point that pass, the nearest wins.

    Internal to the engine (ff__).
*/
#ifndef FF_WALK_SOLE_H_INCLUDED
#define FF_WALK_SOLE_H_INCLUDED

#include "ff_grid.h"
#include "ff_rig.h"

//  How near the sole's plane the ground must be to carry it (and how far
//  above it a sample is ground the sole would go into), in the rig's units
//  at a 0.26 m sole: scaled with the sole's length.
#define FF__SOLE_CONTACT 0.01
#define FF__SOLE_CONTACT_LENGTH 0.26
//  The most of the sole's length that may hang over an edge.
#define FF__SOLE_OVERHANG 0.3
//  The foot is its sole and this much of its length above it: ground that
//  high over the sole is the leg's to pass (a stair's nosing above the heel
//  going down), not the foot's.
#define FF__FOOT_HEIGHT 0.5

//  A foot laid on the ground.
typedef struct
{
    ff_hit_t hit;       //  the sample it was laid on (its normal: the fitted plane's)
    ff_vec3 point;      //  the key point, on the fitted plane
    ff_vec3 normal;     //  the fitted plane's normal: the foot's up
    ff_vec3 forward;    //  the foot's forward, in that plane
    double plane_error; //  the supports' RMS distance from the least-squares plane
    double overhang;    //  the part of the sole's length over nothing (0 to 1)
    bool supported;     //  heel and ball carried, nothing inside the sole
} ff__sole_fit_t;

//  The working space of the fits (the samples under a footprint, the
//  candidates), allocated once per walk: a walk may run on any thread.
typedef struct ff__sole_work ff__sole_work_t;
ff__sole_work_t *ff__sole_work_new (void);
void ff__sole_work_destroy (ff__sole_work_t **self_p);

//  Lay the sole on sample `at`, facing `heading` (projected on the plane).
//  Always fills *fit; fit->supported says whether it may stand there.
void ff__sole_fit_at (ff__sole_work_t *work, const ff_grid_t *grid, const ff_sole_t *sole,
                      const ff_hit_t *at, ff_vec3 heading, ff__sole_fit_t *fit);

//  The supported landing nearest `ideal` among the samples within `radius`
//  of it whose normals are within max_angle degrees of `up` (the ground the
//  foot leaves) and within `reach` of `from`: 0 with *fit filled. When none
//  is supported: 1, with *fit the least bad (the fewest things inside the
//  sole, then the least overhang), which the caller may take with a
//  warning. `first` is tried first (the next-foothold answer). `allowed`,
//  when not NULL, may refuse a key point (a landing too near the feet of
//  the other side); a refused one is never the answer.
typedef bool (ff__sole_allowed_fn) (void *arg, ff_vec3 point);
int ff__sole_land (ff__sole_work_t *work, const ff_grid_t *grid, const ff_sole_t *sole,
                   const ff_hit_t *from, const ff_hit_t *first, ff_vec3 ideal, ff_vec3 heading,
                   double radius, double reach, double max_angle, ff__sole_allowed_fn *allowed,
                   void *arg, ff__sole_fit_t *fit);

#endif
