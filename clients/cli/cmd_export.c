/*  cmd_export.c - footfall export WALK.json: a walk made once (in-process or
    on the farm) and kept as its JSON, written again as USD or glTF, with the
    terrain's samples when asked (from the terrain file the walk was made on:
    its content id must be the walk's).
*/
#include "cli.h"
#include "ff_terrain_io.h"
#include "ff_walk_read.h"
#include "ff_writers.h"

#include <getopt.h>
#include <stdlib.h>
#include <string.h>

#define S_COMMAND "export"

typedef struct
{
    const char *walk;
    const char *terrain;
    const char *output;
    const char *format;
    long max_points;
    bool with_terrain;
} s_options_t;

//  The formats export writes: the three for other tools, and json (the
//  walk as the reader understood it, for a check).
static bool
s_exported (ff_walk_format_t format)
{
    return ff_walk_format_takes_terrain (format) || format == FF_FORMAT_JSON;
}

//  --format, else OUT's extension. Returns 0 or CLI_USAGE.
static int
s_format_for (const s_options_t *o, ff_walk_format_t *format)
{
    ff_walk_format_t given;
    if (o->format && (ff_walk_format_from_name (o->format, &given) || !s_exported (given)))
        return cli_usage (S_COMMAND, "--format: '%s' is not one of usda, gltf, glb, json",
                          o->format);
    int rc = cli_output_format (S_COMMAND, o->format ? &given : NULL, o->output, -1, format);
    if (rc == CLI_USAGE)
        return rc;
    if (rc == 0 && s_exported (*format))
        return 0;
    return cli_usage (S_COMMAND, "give --format usda|gltf|glb, or an -o ending in .usda, .usd, "
                                 ".gltf or .glb");
}

static int
s_parse (int argc, char **argv, s_options_t *o)
{
    enum
    {
        O_TERRAIN = 1000,
        O_FORMAT,
        O_WITH_TERRAIN,
        O_MAX_POINTS,
        O_HELP
    };
    static const struct option options[] = {{"terrain", required_argument, 0, O_TERRAIN},
                                            {"format", required_argument, 0, O_FORMAT},
                                            {"output", required_argument, 0, 'o'},
                                            {"with-terrain", no_argument, 0, O_WITH_TERRAIN},
                                            {"max-points", required_argument, 0, O_MAX_POINTS},
                                            {"help", no_argument, 0, O_HELP},
                                            {0, 0, 0, 0}};
    long value;
    int c;
    opterr = 0;
    optind = 1;
    while ((c = getopt_long (argc, argv, ":o:h", options, NULL)) != -1) {
        const char *name = optind > 0 && optind <= argc ? argv[optind - 1] : "";
        switch (c) {
            case O_TERRAIN:
                o->terrain = optarg;
                break;
            case O_FORMAT:
                o->format = optarg;
                break;
            case 'o':
                o->output = optarg;
                break;
            case O_WITH_TERRAIN:
                o->with_terrain = true;
                break;
            case O_MAX_POINTS:
                if (cli_parse_int (S_COMMAND, "--max-points", optarg, 1, 4000000000L, &value))
                    return CLI_USAGE;
                o->max_points = value;
                break;
            case 'h':
            case O_HELP:
                cli_help (S_COMMAND, stdout);
                return -1;
            case ':':
                return cli_usage (S_COMMAND, "%s needs a value", name);
            default:
                return cli_unknown_option (S_COMMAND, options, name);
        }
    }
    if (optind >= argc)
        return cli_usage (S_COMMAND, "expected the walk's JSON file (WALK.json)");
    o->walk = argv[optind++];
    if (optind < argc)
        return cli_usage (S_COMMAND, "unexpected argument '%s'", argv[optind]);
    if (o->with_terrain && !o->terrain)
        return cli_usage (S_COMMAND, "--with-terrain needs --terrain T (the walk's terrain file)");
    if (o->terrain && !o->with_terrain)
        return cli_usage (S_COMMAND, "--terrain is read only with --with-terrain");
    if (o->terrain && strcmp (o->walk, "-") == 0 && strcmp (o->terrain, "-") == 0)
        return cli_usage (S_COMMAND, "the walk and --terrain cannot both be standard input (-)");
    return 0;
}

//  The terrain file, which must be the one the walk was made on. Its
//  samples are all the writers read: no grid is built.
static ff_terrain_t *
s_load_terrain (const s_options_t *o, const ff_walk_t *walk, int *rc)
{
    ff_err_t err;
    ff_terrain_t *terrain = ff_terrain_read (o->terrain, (size_t) o->max_points, &err);
    if (!terrain) {
        *rc = cli_fail_err (&err);
        return NULL;
    }
    char id[FF_TERRAIN_ID_HEX];
    ff_terrain_id_hex (terrain, id);
    if (strcmp (id, walk->terrain) != 0) {
        *rc = cli_fail (CLI_DATA,
                        "%s: its terrain id is %s, but %s was made on terrain %s: give the "
                        "walk's own terrain",
                        o->terrain, id, o->walk, walk->terrain);
        ff_terrain_destroy (&terrain);
    }
    return terrain;
}

int
cli_cmd_export (int argc, char **argv)
{
    s_options_t o = {0};
    int rc = s_parse (argc, argv, &o);
    if (rc)
        return rc < 0 ? CLI_OK : rc;
    ff_walk_format_t format;
    if ((rc = s_format_for (&o, &format)))
        return rc;
    if (o.with_terrain && !ff_walk_format_takes_terrain (format))
        return cli_usage (S_COMMAND, "--with-terrain: json does not carry the terrain");

    ff_err_t err;
    ff_terrain_t *terrain = NULL;
    ff_buf_t out;
    ff_buf_init (&out, 0);
    ff_walk_t *walk = ff_walk_load_json (o.walk, &err);
    if (!walk) {
        rc = cli_fail_err (&err);
        goto done;
    }
    if (o.with_terrain && !(terrain = s_load_terrain (&o, walk, &rc)))
        goto done;
    if (ff_walk_write_with_terrain (walk, format, terrain, &out, &err)) {
        rc = cli_fail_err (&err);
        goto done;
    }
    rc = cli_write_output (o.output, &out);
done:
    ff_buf_free (&out);
    ff_terrain_destroy (&terrain);
    ff_walk_destroy (&walk);
    return rc;
}
