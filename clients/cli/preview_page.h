/*  preview_page.h - the self-contained HTML page `footfall preview` writes.

    One file carries everything the page needs: three.js and its orbit
    controls (from the npm package, compiled into the program by
    tools/embed-files.sh) as data: modules in an import map, the viewer
    (clients/preview/viewer.js), the walk as its JSON (docs/walk-format.md,
    written again from the walk read), and the terrain samples shown as
    base64 float32 positions and RGB colours, and in the page's facts the
    rig's rest axes, sole, body pivot and each leg's hip and length when
    they are known (the walk JSON does not carry them: `footfall preview
    --rig`, or the template a natural walk's "rig" names), so the page draws
    each foot as its sole and each leg from its hip. Nothing is
    fetched when the page is viewed. docs/preview.md describes the page.
*/
#ifndef FF_PREVIEW_PAGE_H_INCLUDED
#define FF_PREVIEW_PAGE_H_INCLUDED

#include "ff_buf.h"
#include "ff_terrain.h"
#include "ff_walk.h"

#define CLI_PREVIEW_DEFAULT_SAMPLES 200000
#define CLI_PREVIEW_MAX_SAMPLES 5000000

typedef enum
{
    CLI_COLOUR_HEIGHT, //  by the sample's y (the walk's up), low blue to high yellow
    CLI_COLOUR_NORMAL  //  the normal's x y z as red green blue
} cli_colour_t;

//  The colouring for a name ("height", "normal"); -1 if none.
int cli_colour_from_name (const char *name, cli_colour_t *colour);

//  Which samples a page of at most max_samples shows, of count: the index of
//  the i-th shown sample (i < shown), evenly spaced through the file's order
//  and always the first sample. *shown is min (count, max_samples).
size_t cli_preview_pick (size_t count, size_t max_samples, size_t i);

//  Append the page for walk over terrain to out. The terrain must be the
//  walk's (the caller checks the id); rig, when not NULL, is the rig the
//  walk was made with (its feet the walk's: the caller checks), whose
//  forward, up and sole the page draws the feet by, and whose pivot, hips
//  and leg lengths it draws the legs by. terrain_name, when not NULL, is
//  the terrain's file as the user named it: the title shows its base name
//  beside the terrain's id. Returns 0, or -1 with err filled: the buffer's
//  limit reached, or an embedded asset that could not be inlined safely (a
//  build error, named).
int cli_preview_page (const ff_walk_t *walk, const ff_terrain_t *terrain,
                      const char *terrain_name, const ff_rig_t *rig, size_t max_samples,
                      cli_colour_t colour, ff_buf_t *out, ff_err_t *err);

#endif
