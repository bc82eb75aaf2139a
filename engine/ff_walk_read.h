/*  ff_walk_read.h - a walk JSON read back into a walk.

    A walk made once (in-process or on the farm) and kept as its JSON can be
    converted later: `footfall export` writes it as USD or glTF, `footfall
    preview` draws it. The JSON is untrusted input like any file, so every
    field is checked before it is used: its type, its range, the names the
    writers will put into MEL or USD, the references between steps and feet,
    and the limits the generator itself keeps (FF_WALK_MAX_STEPS steps,
    FF_RIG_MAX_FEET feet, FF_WALK_LAST_FRAME, angles within FF_EULER_LIMIT:
    every walk the engine writes reads back). A bad field is named with its
    path: "walk.json: feet[1].keys[3].pos[2]: expected a number".

    Read back and written again as JSON, a walk is the same bytes: every
    number in the file is a float32 value printed exactly (ff_number.h), and
    the reader keeps it as that value.
*/
#ifndef FF_WALK_READ_H_INCLUDED
#define FF_WALK_READ_H_INCLUDED

#include "ff_walk.h"

//  The largest walk JSON read (the biggest walk the generator makes is
//  smaller: 100,000 steps of a biped is about 40 MB).
#define FF_WALK_JSON_MAX (64u << 20)

//  Parse walk JSON text (docs/walk-format.md, version 1). source names the
//  input in errors. The walk's rig carries what the JSON has: its name, the
//  body's name, the feet's names (in order) and the gait groups that stepped
//  (in the order they first step; a foot that never stepped is in group 0,
//  with a group named after nothing when none stepped). Returns the walk
//  (ff_walk_destroy) or NULL with err filled.
ff_walk_t *ff_walk_read_json (const char *text, size_t size, const char *source, ff_err_t *err);

//  Read and parse a walk JSON file (at most FF_WALK_JSON_MAX bytes).
ff_walk_t *ff_walk_load_json (const char *path, ff_err_t *err);

#endif
