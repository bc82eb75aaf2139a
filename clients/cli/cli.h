/*  cli.h - what the footfall command's subcommands share: exit codes,
    messages, option values, output files, the progress bar.

    Exit codes follow sysexits(3), so scripts and farm wrappers can tell a
    bad invocation from bad data from a missing file:
      0  success (warnings may have been printed)
      64 usage: unknown option, missing or malformed argument
      65 data: the input was read but is invalid (terrain, rig, query)
      66 no input: an input file could not be opened or read
      69 unavailable: the server could not be reached
      70 internal error
      73 cannot create: an output file could not be written
      75 temporary failure: the server timed out, try again
*/
#ifndef FF_CLI_H_INCLUDED
#define FF_CLI_H_INCLUDED

#include "ff_buf.h"
#include "ff_error.h"
#include "ff_vec.h"
#include "ff_writers.h"

#include <stdbool.h>
#include <stdio.h>

#define CLI_OK 0
#define CLI_USAGE 64
#define CLI_DATA 65
#define CLI_NOINPUT 66
#define CLI_UNAVAILABLE 69
#define CLI_INTERNAL 70
#define CLI_CANTCREAT 73
#define CLI_TEMPFAIL 75

//  Print "footfall: " + message to stderr. Returns code, so a command can end
//  with `return cli_fail (CLI_DATA, ...)`.
int cli_fail (int code, const char *format, ...) __attribute__ ((format (printf, 2, 3)));

//  The exit code for an engine error, and the message printed.
int cli_fail_err (const ff_err_t *err);

void cli_warn (const char *format, ...) __attribute__ ((format (printf, 1, 2)));

//  Print the help page for a command ("walk", "terrain info", ...) to out.
//  Returns 0 when the page exists.
int cli_help (const char *command, FILE *out);

//  A usage error: the message, then where to read more. Returns CLI_USAGE.
int cli_usage (const char *command, const char *format, ...)
    __attribute__ ((format (printf, 2, 3)));

//  The usage error for an option getopt_long did not take (argument arg,
//  e.g. "--serv"): "ambiguous" naming the options it begins (getopt_long
//  takes a prefix of exactly one), else "unknown", with "did you mean"
//  the nearest option when one is near (cli_nearest). Returns CLI_USAGE.
struct option;
int cli_unknown_option (const char *command, const struct option *table, const char *arg);

//  The edit distance (Damerau-Levenshtein) between a's first a_length characters and b
//  (SIZE_MAX for names past 63 characters), and the name of names nearest
//  word's first length characters when it is near enough to be what was
//  meant (at most a third of its letters wrong, 1 to 3), else NULL: the
//  "did you mean" of a misspelt command or option.
size_t cli_edit_distance (const char *a, size_t a_length, const char *b);
const char *cli_nearest (const char *word, size_t length, const char *const *names, size_t count);

//  Parse option values; each prints a usage error naming the option and
//  returns -1 when the text is not what it should be.
int cli_parse_double (const char *command, const char *option, const char *text, double *value);
int cli_parse_int (const char *command, const char *option, const char *text, long lo, long hi,
                   long *value);
int cli_parse_vector (const char *command, const char *option, const char *text, ff_vec3 *value);

//  The output's format: --format when given (`given`, the format the caller
//  parsed from it, or NULL), else OUT's extension (`.usd` is USD's text form too: USD reads
//  either from it), else, when OUT has no extension (stdout, "walk"),
//  `fallback`. Refused as usage: without --format, an extension that names
//  no format (walk.ma, walk.txt: the message lists CLI_EXTENSIONS), and
//  always `.usdc` and `.usdz` (USD's binary and zip forms, which Footfall
//  does not write). A --format
//  that disagrees with an extension naming another format is obeyed, with a
//  warning. Returns 0, 1 when neither --format nor the extension gave a
//  format and fallback is -1 (the caller says what it wants), or CLI_USAGE.
int cli_output_format (const char *command, const ff_walk_format_t *given, const char *output,
                       int fallback, ff_walk_format_t *format);

//  The format an output name's extension gives, as cli_output_format reads
//  it: 1 (and format) when it names one (.usd: usda), 0 when it names none,
//  -1 for .usdc and .usdz (say CLI_USD_AS_TEXT).
int cli_format_of_output (const char *output, ff_walk_format_t *format);
//  The extensions cli_output_format reads a format from, as its messages
//  list them.
#define CLI_EXTENSIONS ".json, .mel, .anim, .csv, .svg, .usda, .usd, .gltf, .glb"
#define CLI_USD_AS_TEXT                                                                            \
    "Footfall writes USD as text, in a .usda or .usd file (usdcat converts it to .usdc; "          \
    "usdzip packs a .usdz)"

//  A rig from --rig: the file at spec, or the template spec names when
//  nothing is there (at scale 1). A regular file named as a template is
//  read, with a warning saying the template was not; a directory, a
//  device or an unreadable file there is refused by name (FF_EIO, naming
//  the template it shadows). 0, or -1 with err filled (the engine's rig
//  errors: cli_fail_err gives 65 or 66).
int cli_load_rig (const char *spec, ff_rig_t *rig, ff_err_t *err);

//  Write the buffer to path ("-" or NULL: stdout), atomically for files
//  (beside it, then renamed). Returns 0, or CLI_CANTCREAT after printing why.
int cli_write_output (const char *path, const ff_buf_t *buf);

//  A progress bar on stderr, drawn only when stderr is a terminal.
typedef struct
{
    const char *label;
    bool enabled;
    int drawn; //  last percentage drawn
} cli_progress_t;

void cli_progress_init (cli_progress_t *self, const char *label);
void cli_progress_update (cli_progress_t *self, double fraction);
void cli_progress_done (cli_progress_t *self);

//  The subcommands: argc/argv start at the subcommand's name.
int cli_cmd_walk (int argc, char **argv);
int cli_cmd_query (int argc, char **argv);
int cli_cmd_terrain (int argc, char **argv);
int cli_cmd_rig (int argc, char **argv);
int cli_cmd_upload (int argc, char **argv);
int cli_cmd_status (int argc, char **argv);
int cli_cmd_batch (int argc, char **argv);
int cli_cmd_serve (int argc, char **argv);
int cli_cmd_keygen (int argc, char **argv);
int cli_cmd_export (int argc, char **argv);
int cli_cmd_preview (int argc, char **argv);

#endif
