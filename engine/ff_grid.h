/*  ff_grid.h - the thesis' fixed grid over the samples, done right, and the
    queries it answers: snap, next foothold, smoothed normal.

    Build: the samples are sorted by grid cell (cells in Morton order) into one
    compact block: float32 point, normal and original index per sample, one
    key and one offset per *occupied* cell, and a hash from cell to offset.
    Nothing is allocated for empty cells, so memory is O(samples) however thin,
    sparse or huge the terrain's extent. The cell size comes from the sample
    density alone, so one built grid serves every character.

    Queries: a built grid is read-only. Any number of threads may query one
    grid at once; the query path takes no locks and allocates nothing.
    Near queries look at the few cells around the target; far ones descend
    the implicit octree that Morton order makes of the sorted cells, so a
    query from anywhere costs about a logarithm, not a widening shell.

    Every answer names the sample: its index in the terrain as given, its
    point and its normal, together (the thesis needed two round trips).
    Ties in distance go to the lower index, so answers are deterministic.
*/
#ifndef FF_GRID_H_INCLUDED
#define FF_GRID_H_INCLUDED

#include "ff_error.h"
#include "ff_terrain.h"
#include "ff_vec.h"

#include <stdint.h>

typedef struct ff_grid ff_grid_t;

//  One answer: a sample of the terrain.
typedef struct
{
    uint32_t index; //  the sample's 0-based place in the terrain as given
    ff_vec3 point;
    ff_vec3 normal;
    uint32_t slot; //  internal: where the sample sits inside the grid
} ff_hit_t;

//  Options of a next-foothold query. Fields left NAN take the defaults.
typedef struct
{
    double reach;     //  samples farther than this from `from` are out (default 1.5 x length)
    double max_angle; //  degrees between a sample's normal and the start normal (default 120)
} ff_next_options_t;

#define FF_NEXT_DEFAULT_REACH_FACTOR 1.5
#define FF_NEXT_DEFAULT_MAX_ANGLE 120.0

//  Query points beyond this magnitude are refused: distances stay finite.
#define FF_QUERY_COORD_LIMIT 1e12

//  Build a grid from the terrain, taking ownership of it: *terrain_p is
//  consumed (freed and set to NULL) whether the build succeeds or fails.
//  id_hex is the terrain's content id when the caller already knows it, or
//  NULL to have it computed. The terrain must hold at least one sample and
//  fewer than 2^32. Returns NULL on failure with err filled.
ff_grid_t *ff_grid_new (ff_terrain_t **terrain_p, const char *id_hex, ff_err_t *err);

//  Free the grid and set *self_p to NULL. Safe on NULL and twice.
void ff_grid_destroy (ff_grid_t **self_p);

//  The samples held, the terrain's content id, its bounds.
size_t ff_grid_count (const ff_grid_t *self);
const char *ff_grid_terrain_id (const ff_grid_t *self);
void ff_grid_bounds (const ff_grid_t *self, ff_vec3 *min, ff_vec3 *max);

//  The median distance from a sample to its nearest neighbour, estimated on
//  up to 1024 samples at build: the terrain's point separation.
double ff_grid_separation (const ff_grid_t *self);

//  The grid's cell edge and occupied cell count (for diagnostics, tests).
double ff_grid_cell_size (const ff_grid_t *self);
size_t ff_grid_cell_count (const ff_grid_t *self);

//  Bytes the grid holds, index included.
size_t ff_grid_memory (const ff_grid_t *self);

//  A copy of the terrain in its original order (to save or send it).
//  NULL when out of memory.
ff_terrain_t *ff_grid_terrain (const ff_grid_t *self);

//  The sample nearest to p, however far away p is. -1 with FF_EINVAL when p
//  is not finite or beyond FF_QUERY_COORD_LIMIT.
int ff_grid_snap (const ff_grid_t *self, ff_vec3 p, ff_hit_t *hit, ff_err_t *err);

//  The next foothold, the thesis' query generalised to any orientation.
//  Let s be the sample nearest `from` and n its normal. dir is projected on
//  the tangent plane, t = normalise (dir - (dir.n) n), so a step keeps its
//  length on steep and vertical ground; the ideal point is from + length t.
//  The answer is, among the samples within `reach` of `from` whose normal is
//  within `max_angle` of n, the one nearest the ideal point.
//  -1 with FF_ENOFOOTHOLD when no sample is eligible; -1 with FF_EINVAL for
//  bad arguments, including a dir parallel to n. options may be NULL.
int ff_grid_next (const ff_grid_t *self, ff_vec3 from, ff_vec3 dir, double length,
                  const ff_next_options_t *options, ff_hit_t *hit, ff_err_t *err);

//  The foothold nearest a given point: among the samples within `reach` of
//  start->point whose normal is within `max_angle` of start->normal, the one
//  nearest `ideal`. ff_grid_next_from is this with its ideal point; a walk
//  uses it directly where the target lies off the surface the foot is on
//  (at the foot of a wall, the target is up the wall). options may be NULL;
//  reach has no default here and must be given (NAN is an error).
int ff_grid_foothold_near (const ff_grid_t *self, const ff_hit_t *start, ff_vec3 ideal,
                           const ff_next_options_t *options, ff_hit_t *hit, ff_err_t *err);

//  The ideal point of a next-foothold query from `start` (the point the
//  answer is nearest to): start->point + length along dir projected on the
//  tangent plane of start->normal. -1 with FF_EINVAL when dir is zero or
//  parallel to the normal.
int ff_grid_next_ideal (const ff_hit_t *start, ff_vec3 dir, double length, ff_vec3 *ideal,
                        ff_err_t *err);

//  ff_grid_next from a sample already in hand (a previous answer), without
//  snapping `from` again: from is start->point and n is start->normal.
int ff_grid_next_from (const ff_grid_t *self, const ff_hit_t *start, ff_vec3 dir, double length,
                       const ff_next_options_t *options, ff_hit_t *hit, ff_err_t *err);

//  The smoothed normal at p: the normals of the samples within two point
//  separations of the sample nearest p, blended with a smooth kernel that
//  falls to zero at that radius; samples facing away (the far side of a thin
//  sheet) are left out. hit's index and point are the nearest sample's.
int ff_grid_normal (const ff_grid_t *self, ff_vec3 p, ff_hit_t *hit, ff_err_t *err);

//  Visit the samples whose points lie inside the axis-aligned box [lo, hi],
//  in grid order. The visitor returns 0 to go on, non-zero to stop.
//  Returns the number of samples visited.
typedef int (ff_grid_visit_fn) (void *arg, const ff_hit_t *sample);
size_t ff_grid_visit_box (const ff_grid_t *self, ff_vec3 lo, ff_vec3 hi, ff_grid_visit_fn *visit,
                          void *arg);

//  Visit the runs of samples in the grid cells that overlap the box [lo, hi]:
//  for each occupied cell, the box its samples lie in (6 floats, lo xyz then
//  hi xyz, rounded outwards), then its `count` samples as raw float32 arrays
//  (xyz and nrm, 3 floats each) and their indices in the terrain. Some may
//  lie outside [lo, hi]: the visitor tests what it needs, and can skip a cell
//  by its box alone. This is the fast path for scans that look at many
//  samples (a swing's clearance); ff_grid_visit_box is the convenient one.
//  The visitor returns 0 to go on, non-zero to stop.
typedef int (ff_grid_cells_fn) (void *arg, const float box[6], const float *xyz, const float *nrm,
                                const uint32_t *index, uint32_t count);
void ff_grid_visit_cells (const ff_grid_t *self, ff_vec3 lo, ff_vec3 hi, ff_grid_cells_fn *visit,
                          void *arg);

#endif
