/*  ff_terrain_gen.h - terrains made to order, for demos and tests.

    Every kind is Y-up (Maya's convention, and glTF's), centred on the origin
    in X and Z, and sampled on a lattice at the asked separation:
      plane    a level floor, size x size
      hills    a rolling heightfield; height = the amplitude
      stairs   a floor, then a flight climbing along +Z; height = the rise,
               tread the depth of a step
      wall     a floor, and a wall slab across it at z = 0 (front, top, back
               faces); height = the wall's height
      sphere   a ball of diameter size, outward normals (area-uniform samples)
      tilted   a plane through the origin facing `normal`
      bridge   a floor, and a deck along Z above it (top, underside, sides);
               height = the deck's height
*/
#ifndef FF_TERRAIN_GEN_H_INCLUDED
#define FF_TERRAIN_GEN_H_INCLUDED

#include "ff_terrain.h"

typedef enum
{
    FF_GEN_PLANE,
    FF_GEN_HILLS,
    FF_GEN_STAIRS,
    FF_GEN_WALL,
    FF_GEN_SPHERE,
    FF_GEN_TILTED,
    FF_GEN_BRIDGE,
    FF_GEN_KIND_COUNT
} ff_gen_kind_t;

typedef struct
{
    double size;       //  extent in metres (default 10)
    double separation; //  distance between samples (default 0.05)
    double height;     //  the kind's height (see above); NAN for its default
    double tread;      //  stairs: a tread's depth (default 0.3)
    ff_vec3 normal;    //  tilted: the plane's normal; zero for the default
    uint64_t seed;     //  hills: chooses the phases
    size_t max_points; //  refuse to generate more (0: FF_DEFAULT_MAX_POINTS)
} ff_gen_options_t;

//  Defaults for every option.
ff_gen_options_t ff_gen_options_default (void);

//  The kind for a name ("plane", "hills", ...); -1 when there is none.
int ff_gen_kind_from_name (const char *name, ff_gen_kind_t *kind);
const char *ff_gen_kind_name (ff_gen_kind_t kind);

//  Generate a terrain. The sample count is estimated and checked against
//  max_points before anything is generated. NULL on error.
ff_terrain_t *ff_terrain_generate (ff_gen_kind_t kind, const ff_gen_options_t *options,
                                   ff_err_t *err);

//  The hills' height at (x, z), and its normal: exact, for tests that check
//  that feet land on the surface.
double ff_gen_hills_height (const ff_gen_options_t *options, double x, double z);

#endif
