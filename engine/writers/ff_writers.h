/*  ff_writers.h - a walk, written for the tools that will read it.

    json  the contract (docs/walk-format.md): steps, per-foot, body and
          upper-body node keys, warnings; what the farm returns byte for byte
    mel   setKeyframe commands for each foot's IK handle, the body and each
          upper-body node, in one undo chunk, after checking every node
          exists (nothing is keyed half-way)
    anim  Maya's ASCII .anim format: a curve set per node
    csv   one row per key, for spreadsheets and game pipelines
    svg   the terrain samples and the footsteps from above and from the side,
          coloured by foot, for a look without Maya (no upper-body nodes)
    usda  a USD ASCII layer: an Xform per foot, the body and each node under
          one root, time-sampled translate and rotateXYZ
          (docs/output-formats.md)
    gltf  glTF 2.0 JSON with its buffer embedded as a base64 data: URI: a node
          per foot, the body and each upper-body node, one animation
          (translation, rotation)
    glb   the same glTF 2.0 as one binary file (a JSON chunk, a BIN chunk)

    The tracks go in one order in every format (ff__walk_track): the feet
    in rig order, the body, then the upper body's nodes (walk->node_count
    of them, in the rig's node order; none in a thesis walk).

    Every writer appends to an ff_buf_t and returns 0, or -1 (the buffer's
    limit reached, or for usda/gltf/glb a walk they cannot write: err says
    why). None allocates anything else it keeps.
*/
#ifndef FF_WRITERS_H_INCLUDED
#define FF_WRITERS_H_INCLUDED

#include "ff_buf.h"
#include "ff_grid.h"
#include "ff_terrain.h"
#include "ff_walk.h"

typedef enum
{
    FF_FORMAT_JSON,
    FF_FORMAT_MEL,
    FF_FORMAT_ANIM,
    FF_FORMAT_CSV,
    FF_FORMAT_SVG,
    FF_FORMAT_USDA,
    FF_FORMAT_GLTF,
    FF_FORMAT_GLB,
    FF_FORMAT_COUNT
} ff_walk_format_t;

//  The format for a name ("json", "mel", "anim", "csv", "svg", "usda", "gltf",
//  "glb"); -1 if none.
int ff_walk_format_from_name (const char *name, ff_walk_format_t *format);
const char *ff_walk_format_name (ff_walk_format_t format);

//  True for the formats that can carry the terrain's samples (usda, gltf,
//  glb: ff_walk_write_with_terrain).
bool ff_walk_format_takes_terrain (ff_walk_format_t format);

//  Write the walk in a format. grid is the terrain the walk was made on; only
//  svg uses it (to draw the samples) and it may be NULL (no terrain drawn).
//  usda, gltf and glb never include the terrain here, so this is the same
//  bytes in-process and on the farm (the worker calls this).
int ff_walk_write (const ff_walk_t *walk, ff_walk_format_t format, const ff_grid_t *grid,
                   ff_buf_t *out, ff_err_t *err);

//  ff_walk_write, and for usda, gltf and glb the terrain's samples with their
//  normals too when terrain is not NULL (a UsdGeomPoints prim; a POINTS
//  primitive with NORMAL), in the terrain's order. A terrain, not a grid:
//  the samples are all a writer reads, and a grid of tens of millions of
//  samples takes longer to build than the export to write. Other formats:
//  as ff_walk_write with no grid.
int ff_walk_write_with_terrain (const ff_walk_t *walk, ff_walk_format_t format,
                                const ff_terrain_t *terrain, ff_buf_t *out, ff_err_t *err);

//  The writers themselves.
int ff_write_json (const ff_walk_t *walk, ff_buf_t *out);
int ff_write_mel (const ff_walk_t *walk, ff_buf_t *out);
int ff_write_anim (const ff_walk_t *walk, ff_buf_t *out);
int ff_write_csv (const ff_walk_t *walk, ff_buf_t *out);
int ff_write_svg (const ff_walk_t *walk, const ff_grid_t *grid, ff_buf_t *out);

//  terrain: the samples to include, or NULL. -1 with err filled when the
//  walk cannot be written (a track's frames go backwards, the output is past
//  its limit).
int ff_write_usda (const ff_walk_t *walk, const ff_terrain_t *terrain, ff_buf_t *out,
                   ff_err_t *err);
int ff_write_gltf (const ff_walk_t *walk, const ff_terrain_t *terrain, bool binary, ff_buf_t *out,
                   ff_err_t *err);

//  Append size bytes as base64 (RFC 4648, padded with '='): the .gltf's
//  data: URI, and the preview page's modules and samples. Nothing it
//  writes is markup (no '<', '&' or quote), so it goes into HTML as it is.
//  0, or -1 past out's limit.
int ff_write_base64 (ff_buf_t *out, const void *data, size_t size);

//  -------------------------------------------------------------------------
//  Shared by the writers (ff_write.c).

//  A walk's tracks, in the order every writer writes them: 0 ..
//  foot_count - 1 the feet, foot_count the body, then the upper body's
//  nodes (walk->node_count, in walk->rig.nodes' order). The count, and
//  track t's keys and node name.
int ff__walk_track_count (const ff_walk_t *walk);
const ff_track_t *ff__walk_track (const ff_walk_t *walk, int t);
const char *ff__walk_track_name (const ff_walk_t *walk, int t);
//  The rig's node of track t, or NULL for a foot or the body.
const ff_rig_node_t *ff__walk_track_node (const ff_walk_t *walk, int t);

//  The nodes an export names: the walk's tracks in that order, then the
//  terrain when there is one.
#define FF__EXPORT_NODES_MAX (FF_RIG_MAX_FEET + 1 + FF_RIG_MAX_NODES + 1)
#define FF__EXPORT_NAME_MAX (FF_RIG_NAME_MAX + 8)

//  The nodes' names, made unique (a name met before gets "_2", "_3", ...
//  appended); with identifiers, each first made a valid USD identifier
//  ([A-Za-z_][A-Za-z0-9_]*: ':' and '|' become '_', a leading digit gets
//  '_' in front). Returns the count of names (tracks + terrain).
//  A name as a USD identifier (the same rule, without the uniqueness).
void ff__export_identifier (const char *name, char id[FF__EXPORT_NAME_MAX]);

int ff__export_names (const ff_walk_t *walk, bool with_terrain, bool identifiers,
                      char names[FF__EXPORT_NODES_MAX][FF__EXPORT_NAME_MAX]);

//  Whether key k of a track is written: a key is dropped when the next key
//  has the same frame (the later key at a frame wins, as a second
//  setKeyframe at a frame replaces the first). -1 with err filled when a
//  key's frame is before the previous one's (name: the node, for the
//  message); else the number of keys kept.
int ff__export_check_track (const ff_track_t *track, const char *name, ff_err_t *err);
bool ff__export_key_kept (const ff_track_t *track, int k);

//  A number as every walk writer writes it: ff_number_snap'd (a magnitude
//  below FF_NUMBER_SNAP is 0), then as ff_buf_number writes it.
void ff__write_number (ff_buf_t *out, double v);

//  Three numbers as ff__write_number writes them, between open and close:
//  "(x, y, z)" for a USD tuple, "[x, y, z]" for a JSON array (the walk
//  JSON's and glTF's).
void ff__write_vec3 (ff_buf_t *out, ff_vec3 v, const char *open, const char *close);

#endif
