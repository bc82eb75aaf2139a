/*  ff_terrain.h - the terrain: a cloud of surface samples, point + normal.

    A terrain is what the thesis' server held: points on the surface with the
    surface normal at each. Samples keep the order they were given in, and a
    sample's 0-based place in that order is its `index` in every answer.

    Storage is float32, the canonical precision: the content id is the
    BLAKE2b-256 of the canonical binary encoding (see docs/terrain-format.md),
    so the same cloud has the same id whichever file format it came from.
    Normals are canonical once unit to within 1e-6; any other normal is
    normalised (in double, then rounded) when it is appended.
*/
#ifndef FF_TERRAIN_H_INCLUDED
#define FF_TERRAIN_H_INCLUDED

#include "ff_error.h"
#include "ff_vec.h"

#include <stdint.h>
#include <stddef.h>

//  Coordinates beyond this magnitude are rejected: float32 has no useful
//  resolution left there, and bounding every value keeps all arithmetic on
//  distances finite.
#define FF_COORD_LIMIT 1e9

//  The default ceiling on samples in one terrain (1.2 GB at 24 bytes each).
#define FF_DEFAULT_MAX_POINTS 50000000u

#define FF_TERRAIN_ID_SIZE 32
#define FF_TERRAIN_ID_HEX 65 //  64 hex digits and the terminator

typedef struct
{
    size_t count;    //  samples held
    size_t capacity; //  samples allocated
    size_t limit;    //  most samples this terrain may hold
    float *xyz;      //  count * 3: x y z of each sample
    float *nrm;      //  count * 3: unit normal of each sample
} ff_terrain_t;

//  A new, empty terrain that will refuse to grow past max_points samples
//  (0 means FF_DEFAULT_MAX_POINTS). Returns NULL when out of memory.
ff_terrain_t *ff_terrain_new (size_t max_points);

//  Free the terrain and set *self_p to NULL. Safe on NULL and twice.
void ff_terrain_destroy (ff_terrain_t **self_p);

//  Make room for at least `count` samples in all. -1 with FF_ELIMIT past the
//  terrain's limit, FF_ENOMEM when the allocation fails.
int ff_terrain_reserve (ff_terrain_t *self, size_t count, ff_err_t *err);

//  Append one sample after validating it: every coordinate finite and within
//  FF_COORD_LIMIT, the normal finite and of non-zero length (normalised when
//  it is not already unit). The error message names the bad value; callers
//  put the file and line in front of it with ff_err_prefix.
int ff_terrain_append (ff_terrain_t *self, ff_vec3 point, ff_vec3 normal, ff_err_t *err);

//  Sample i's point and normal, in double. i must be < count.
ff_vec3 ff_terrain_point (const ff_terrain_t *self, size_t i);
ff_vec3 ff_terrain_normal (const ff_terrain_t *self, size_t i);

//  The axis-aligned bounds of the points. Zero vectors for an empty terrain.
void ff_terrain_bounds (const ff_terrain_t *self, ff_vec3 *min, ff_vec3 *max);

//  The content id: BLAKE2b-256 of the canonical encoding.
void ff_terrain_id (const ff_terrain_t *self, uint8_t id[FF_TERRAIN_ID_SIZE]);

//  The content id as 64 lowercase hex digits.
void ff_terrain_id_hex (const ff_terrain_t *self, char hex[FF_TERRAIN_ID_HEX]);

//  True when text is a well-formed id: exactly 64 lowercase hex digits.
//  Used before an id is ever turned into a file name.
bool ff_terrain_id_is_valid (const char *text);

#endif
