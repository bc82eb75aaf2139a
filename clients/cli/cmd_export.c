/*  cmd_export.c - footfall export WALK.json: a walk made once (in-process or
    on the farm) and kept as its JSON, written again in any format walk
    writes (a farm's JSON becomes MEL later), with the terrain's samples
    when asked (from the terrain file the walk was made on: its content id
    must be the walk's).
*/
#include "cli.h"
#include "cli_terrain_load.h"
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
    const char *rig;
    long max_points;
    bool with_terrain;
} s_options_t;

//  The formats that can show the terrain: usda, gltf and glb carry its
//  samples, svg draws them (as walk --format svg does).
static bool
s_shows_terrain (ff_walk_format_t format)
{
    return ff_walk_format_takes_terrain (format) || format == FF_FORMAT_SVG;
}

//  --format, else OUT's extension. Returns 0 or CLI_USAGE.
static int
s_format_for (const s_options_t *o, ff_walk_format_t *format)
{
    ff_walk_format_t given;
    if (o->format && ff_walk_format_from_name (o->format, &given))
        return cli_usage (S_COMMAND,
                          "--format: '%s' is not one of json, mel, anim, csv, svg, usda, "
                          "gltf, glb",
                          o->format);
    int rc = cli_output_format (S_COMMAND, o->format ? &given : NULL, o->output, -1, format);
    if (rc != 1)
        return rc;
    return cli_usage (S_COMMAND, "give --format F (json, mel, anim, csv, svg, usda, gltf, glb), or "
                                 "an -o ending in one of " CLI_EXTENSIONS);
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
        O_RIG,
        O_HELP
    };
    static const struct option options[] = {{"terrain", required_argument, 0, O_TERRAIN},
                                            {"format", required_argument, 0, O_FORMAT},
                                            {"output", required_argument, 0, 'o'},
                                            {"with-terrain", no_argument, 0, O_WITH_TERRAIN},
                                            {"max-points", required_argument, 0, O_MAX_POINTS},
                                            {"rig", required_argument, 0, O_RIG},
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
            case O_RIG:
                o->rig = optarg;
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

//  The walk in its format, with the terrain when there is one: usda, gltf
//  and glb take its samples, svg draws them from a grid built here (the
//  svg writer visits a grid, as in footfall walk), which consumes
//  *terrain_p. 0, or -1 with err.
static int
s_write (const ff_walk_t *walk, ff_walk_format_t format, ff_terrain_t **terrain_p, ff_buf_t *out,
         ff_err_t *err)
{
    if (format != FF_FORMAT_SVG || !*terrain_p)
        return ff_walk_write_with_terrain (walk, format, *terrain_p, out, err);
    ff_grid_t *grid = ff_grid_new (terrain_p, walk->terrain, err);
    int rc = grid ? ff_walk_write (walk, format, grid, out, err) : -1;
    ff_grid_destroy (&grid);
    return rc;
}

//  The svg draws a natural walk's soles, turned by the rig's up and
//  forward and scaled by its step, which the walk's JSON does not carry:
//  they come from --rig, else from the template the walk's "rig" names,
//  when its feet are the walk's (then the svg is the bytes walk --format
//  svg wrote). Without one, the feet are drawn as points, said once.
//  Returns 0, or an exit code after saying why (--rig unreadable, or not
//  the walk's feet).
static int
s_svg_rig (const s_options_t *o, ff_walk_t *walk)
{
    ff_rig_t *rig = calloc (1, sizeof *rig);
    if (!rig)
        return cli_fail (CLI_INTERNAL, "out of memory");
    ff_err_t err;
    ff_rig_template_t kind;
    int rc = CLI_OK;
    bool loaded = o->rig ? cli_load_rig (o->rig, rig, &err) == 0
                         : ff_rig_template_from_name (walk->rig.name, &kind) == 0
                               && ff_rig_template (rig, kind, 1.0, &err) == 0;
    bool match = loaded && rig->foot_count == walk->rig.foot_count;
    for (int f = 0; match && f < rig->foot_count; f++)
        match = strcmp (rig->feet[f].name, walk->rig.feet[f].name) == 0;
    if (o->rig && !loaded)
        rc = cli_fail_err (&err);
    else if (o->rig && !match)
        rc = cli_fail (CLI_DATA,
                       "--rig %s: its feet are not the walk's (%s has %d, named from %s): "
                       "give the rig the walk was made with",
                       o->rig, o->walk, walk->rig.foot_count,
                       walk->rig.foot_count ? walk->rig.feet[0].name : "none");
    else if (match) {
        walk->rig.up = rig->up;
        walk->rig.forward = rig->forward;
        walk->rig.step_length = rig->step_length;
        walk->rig.sole = rig->sole;
    } else if (walk->style == FF_STYLE_NATURAL)
        cli_warn ("%s: the walk's rig \"%s\" is not a template with its feet: the svg draws "
                  "them as points (--rig RIG draws its soles)",
                  o->walk, walk->rig.name);
    free (rig);
    return rc;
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
    if (o.with_terrain && !s_shows_terrain (format))
        return cli_usage (S_COMMAND,
                          "--with-terrain: only usda, gltf, glb (the samples) and svg (drawn) "
                          "show the terrain (the output is %s)",
                          ff_walk_format_name (format));

    ff_err_t err;
    ff_terrain_t *terrain = NULL;
    ff_buf_t out;
    ff_buf_init (&out, 0);
    ff_walk_t *walk = ff_walk_load_json (o.walk, &err);
    if (!walk) {
        rc = cli_fail_err (&err);
        goto done;
    }
    if (format == FF_FORMAT_SVG && (rc = s_svg_rig (&o, walk)))
        goto done;
    if (o.rig && format != FF_FORMAT_SVG) {
        rc = cli_usage (S_COMMAND, "--rig is read only for svg (the other formats need no rig)");
        goto done;
    }
    if (o.with_terrain && !(terrain = s_load_terrain (&o, walk, &rc)))
        goto done;
    if (s_write (walk, format, &terrain, &out, &err)) {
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
