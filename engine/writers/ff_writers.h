/*  ff_writers.h - a walk, written for the tools that will read it.

    json  the contract (docs/walk-format.md): steps, per-foot and body keys,
          warnings; what the farm returns byte for byte
    mel   setKeyframe commands for each foot's IK handle and the body, in one
          undo chunk, after checking every node exists (nothing is keyed
          half-way)
    anim  Maya's ASCII .anim format
    csv   one row per key, for spreadsheets and game pipelines
    svg   the terrain samples and the footsteps from above and from the side,
          coloured by foot, for a look without Maya

    Every writer appends to an ff_buf_t and returns 0, or -1 with err filled
    (the buffer's limit reached). None allocates anything else it keeps.
*/
#ifndef FF_WRITERS_H_INCLUDED
#define FF_WRITERS_H_INCLUDED

#include "ff_buf.h"
#include "ff_grid.h"
#include "ff_walk.h"

typedef enum
{
    FF_FORMAT_JSON,
    FF_FORMAT_MEL,
    FF_FORMAT_ANIM,
    FF_FORMAT_CSV,
    FF_FORMAT_SVG,
    FF_FORMAT_COUNT
} ff_walk_format_t;

//  The format for a name ("json", "mel", "anim", "csv", "svg"); -1 if none.
int ff_walk_format_from_name (const char *name, ff_walk_format_t *format);
const char *ff_walk_format_name (ff_walk_format_t format);

//  Write the walk in a format. grid is the terrain the walk was made on; only
//  svg uses it (to draw the samples) and it may be NULL (no terrain drawn).
int ff_walk_write (const ff_walk_t *walk, ff_walk_format_t format, const ff_grid_t *grid,
                   ff_buf_t *out, ff_err_t *err);

//  The writers themselves.
int ff_write_json (const ff_walk_t *walk, ff_buf_t *out);
int ff_write_mel (const ff_walk_t *walk, ff_buf_t *out);
int ff_write_anim (const ff_walk_t *walk, ff_buf_t *out);
int ff_write_csv (const ff_walk_t *walk, ff_buf_t *out);
int ff_write_svg (const ff_walk_t *walk, const ff_grid_t *grid, ff_buf_t *out);

#endif
