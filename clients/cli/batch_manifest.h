/*  batch_manifest.h - what made each output of a `footfall batch` directory.

    DIR/.footfall-batch.jsonl holds one JSON object a line, appended as each
    output is written:

      {"out":"a.mel","request":"{...}","terrain":"<id>","engine":"0.1.0"}

    out is the output's file name in DIR; request the job's canonical
    request (cli_manifest_request); terrain the terrain's content id; engine
    the farm's version. The last line naming an output is the one that
    counts. A run again skips a job only when its output is there and its
    entry matches all three, so a changed line, terrain or engine is made
    again. The Python batch (clients/python/footfall/cli_farm.py) reads and
    writes the same file the same way.
*/
#ifndef FF_BATCH_MANIFEST_H_INCLUDED
#define FF_BATCH_MANIFEST_H_INCLUDED

#include <jansson.h>
#include <stdbool.h>
#include <stddef.h>

#define CLI_MANIFEST_NAME ".footfall-batch.jsonl"

typedef struct cli_manifest cli_manifest_t;

//  DIR's manifest, its entries read (a missing file: none). A line that is
//  not an entry is skipped, after one warning on stderr naming the file and
//  the line (its output is only made again). NULL after printing why the
//  file could not be read (exit code in *rc).
cli_manifest_t *cli_manifest_new (const char *directory, int *rc);

//  Frees the manifest and nulls *self_p; safe on NULL and twice.
void cli_manifest_destroy (cli_manifest_t **self_p);

//  true when out's last entry is this request, terrain and engine.
bool cli_manifest_matches (cli_manifest_t *self, const char *out, const char *request,
                           const char *terrain, const char *engine);

//  Append out's entry (the file is opened, for appending, the first time)
//  and flush it. 0, or -1 after filling error (FF_ERR_MESSAGE_MAX bytes)
//  naming the file.
int cli_manifest_record (cli_manifest_t *self, const char *out, const char *request,
                         const char *terrain, const char *engine, char *error);

//  The canonical request of a job line (a JSON object already read and
//  checked): its keys but out, job, terrain, rig and format, with format
//  (the one the job asks for), rig (the BLAKE2b-128 of the rig's canonical
//  JSON, in hex) and terrain (its id), sorted by key, without spaces;
//  integers as written, other numbers as the engine writes them
//  (ff_format_number). Owned by the caller; NULL when out of memory.
char *cli_manifest_request (json_t *line, const char *format, const char *terrain,
                            const char *rig_json, size_t rig_length);

#endif
