/*  ff_mesh.h - polygon meshes as terrain: the thesis' chief suggestion.

    ff_mesh_import reads any file assimp reads (OBJ, PLY, STL, glTF/GLB, FBX,
    Collada, ...) and turns its surface into a terrain sampled at the point
    separation S the caller chooses, whatever the mesh's own vertices were:
    extraneous vertices are dropped, points are added where triangles are
    large (the two risks the thesis names).

    What it does, in order (docs/mesh-import.md says it for artists):

    -   Every mesh of the scene, placed in world space by its node's
        transform (instances count once each), triangulated. Points and lines
        are ignored; faces of zero area are skipped.
    -   Vertices are joined by position (to within 1e-6 of the mesh's
        diagonal), since most files repeat a vertex for every face.
    -   Winding is made consistent across each connected piece (across edges
        shared by exactly two triangles, breadth-first); then a closed piece
        (or a shell closed but for small holes: its area-weighted normals
        cancel to under a tenth of its area) is turned to face outward
        (positive signed volume), and an open piece so that its area-weighted
        mean normal points along `up`. The file's own normals are never used.
    -   Normals are smoothed: each corner's normal is the angle-weighted mean
        of the face normals around its vertex that lie within `crease_angle`
        of one another, so a hill is smooth and a stair keeps its edges.
    -   Samples: maximal Poisson-disk sampling with radius S over a dense
        lattice of candidates (spacing S / 8) on every triangle, accepted
        greedily in a fixed pseudo-random order. Guarantees, in the float32
        coordinates stored: no two samples whose normals are within 120
        degrees of each other are closer than S (the two faces of a sheet
        thinner than S are both kept); every point of the surface is within
        FF_MESH_COVERAGE x S of a sample. Expect about
        FF_MESH_DENSITY x area / S^2 samples.
    -   Deterministic: the same file and options give the same samples in the
        same order, byte for byte, on every run, thread and machine: only
        + - * / and sqrt touch the data (libm is asked only for the cosine
        of crease_angle).

    Thread safety: any number of threads may import at once. assimp's C API
    keeps its last error in one process-wide string, so the parse itself is
    serialised by a mutex inside this module; everything after it runs in
    parallel.
*/
#ifndef FF_MESH_H_INCLUDED
#define FF_MESH_H_INCLUDED

#include "ff_error.h"
#include "ff_terrain.h"
#include "ff_vec.h"

#include <stddef.h>

//  Samples per S^2 of surface a maximal Poisson-disk sampling gives (random
//  sequential packing of disks of diameter S saturates near 0.70; measured
//  on the test meshes, see docs/mesh-import.md). The sample estimate checked
//  against max_points before sampling is this times area / S^2.
#define FF_MESH_DENSITY 0.70

//  The coverage guarantee, in units of S: 1 + (1/sqrt 2 + 1/2) / 8, the
//  acceptance radius plus the covering radius of the candidate lattice.
#define FF_MESH_COVERAGE 1.151

//  Default ceiling on the triangles of one scene (counted over instances).
//  Preparing a triangle costs about 200 bytes before sampling starts.
#define FF_MESH_DEFAULT_MAX_TRIANGLES 10000000u

//  Default crease angle, degrees: faces meeting at more than this keep their
//  own normals along the edge between them.
#define FF_MESH_DEFAULT_CREASE_ANGLE 60.0

//  Called now and then with the fraction of the work done, 0 first and 1
//  last, never decreasing, about a hundred times per import at most.
typedef void (ff_mesh_progress_fn) (void *arg, double fraction);

//  Options. Zero-initialise and set `separation`; every other zero field
//  takes its default.
typedef struct
{
    double separation;             //  point separation S, > 0 (required)
    ff_vec3 up;                    //  orients open surfaces (default 0,1,0 when zero)
    size_t max_points;             //  sample ceiling (0: FF_DEFAULT_MAX_POINTS)
    size_t max_triangles;          //  triangle ceiling (0: FF_MESH_DEFAULT_MAX_TRIANGLES)
    double crease_angle;           //  degrees in (0, 180] (0: FF_MESH_DEFAULT_CREASE_ANGLE);
                                   //  180 smooths across every edge
    ff_mesh_progress_fn *progress; //  may be NULL
    void *progress_arg;
} ff_mesh_options_t;

//  Read the mesh file at `path` and sample its surface into a new terrain
//  that the caller owns (free it with ff_terrain_destroy). The terrain's
//  limit is max_points.
//
//  Limits are checked before memory is allocated for what they bound: the
//  triangle count (over all instances) against max_triangles, then the
//  sample estimate (FF_MESH_DENSITY x area / S^2) and the candidate count
//  against max_points; a sampling that still passes max_points stops there.
//  Each is FF_ELIMIT with a message naming the limit.
//
//  On failure returns NULL, allocates nothing that outlives the call, and
//  fills err (when not NULL); every message starts with the path:
//  FF_EINVAL for bad options (naming the option) and for files assimp
//  cannot read (assimp's own message included) or that hold no triangle of
//  non-zero area; FF_EIO when the file cannot be opened; FF_ELIMIT; FF_ENOMEM.
ff_terrain_t *ff_mesh_import (const char *path, const ff_mesh_options_t *options, ff_err_t *err);

#endif
