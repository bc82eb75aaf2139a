/*  cmd_preview.c - footfall preview: a walk and its terrain as one HTML page.

    The walk is read back from its JSON (ff_walk_read.h: a bad file is named
    with its field), the terrain from its file; the terrain must be the one
    the walk was made on (the same content id), since a walk drawn over
    another terrain would show feet in the air or underground. The walk JSON
    does not carry its rig, so the sole the page draws each foot as comes
    from --rig (the walk's rig file, or a template's name), or for a natural
    walk from the template its "rig" names; without one the feet are boxes,
    as a thesis walk's always were. The rig must have the walk's feet. The
    page itself is assembled by preview_page.c.
*/
#include "cli.h"
#include "ff_terrain_io.h"
#include "ff_walk_read.h"
#include "preview_page.h"

#include <getopt.h>
#include <stdlib.h>
#include <string.h>

#define S_COMMAND "preview"

typedef struct
{
    const char *walk;
    const char *terrain;
    const char *rig;
    const char *output;
    long max_samples;
    long max_points;
    cli_colour_t colour;
    bool force;
} s_options_t;

//  0 to go on, CLI_USAGE after a usage error, -1 after --help.
static int
s_parse (int argc, char **argv, s_options_t *o)
{
    enum
    {
        O_TERRAIN = 1000,
        O_RIG,
        O_MAX_SAMPLES,
        O_MAX_POINTS,
        O_COLOUR,
        O_FORCE,
        O_HELP
    };
    static const struct option options[] = {{"terrain", required_argument, 0, O_TERRAIN},
                                            {"rig", required_argument, 0, O_RIG},
                                            {"output", required_argument, 0, 'o'},
                                            {"max-samples", required_argument, 0, O_MAX_SAMPLES},
                                            {"max-points", required_argument, 0, O_MAX_POINTS},
                                            {"colour", required_argument, 0, O_COLOUR},
                                            {"color", required_argument, 0, O_COLOUR},
                                            {"force", no_argument, 0, O_FORCE},
                                            {"help", no_argument, 0, O_HELP},
                                            {0, 0, 0, 0}};
    int c;
    opterr = 0;
    optind = 1;
    while ((c = getopt_long (argc, argv, ":o:h", options, NULL)) != -1) {
        const char *name = optind > 0 && optind <= argc ? argv[optind - 1] : "";
        switch (c) {
            case O_TERRAIN:
                o->terrain = optarg;
                break;
            case O_RIG:
                o->rig = optarg;
                break;
            case 'o':
                o->output = optarg;
                break;
            case O_MAX_SAMPLES:
                if (cli_parse_int (S_COMMAND, "--max-samples", optarg, 1, CLI_PREVIEW_MAX_SAMPLES,
                                   &o->max_samples))
                    return CLI_USAGE;
                break;
            case O_MAX_POINTS:
                if (cli_parse_int (S_COMMAND, "--max-points", optarg, 1, 4000000000L,
                                   &o->max_points))
                    return CLI_USAGE;
                break;
            case O_COLOUR:
                if (cli_colour_from_name (optarg, &o->colour))
                    return cli_usage (S_COMMAND, "--colour: '%s' is not one of height, normal",
                                      optarg);
                break;
            case O_FORCE:
                o->force = true;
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
    if (optind < argc)
        o->walk = argv[optind++];
    if (optind < argc)
        return cli_usage (S_COMMAND, "unexpected argument '%s'", argv[optind]);
    if (!o->walk)
        return cli_usage (S_COMMAND,
                          "a walk JSON file is required (footfall walk ... -o walk.json)");
    if (!o->terrain)
        return cli_usage (S_COMMAND, "--terrain is required (the terrain the walk was made on)");
    if (strcmp (o->walk, "-") == 0 && strcmp (o->terrain, "-") == 0)
        return cli_usage (S_COMMAND, "the walk and --terrain cannot both be standard input (-)");
    return 0;
}

//  Whether the rig's feet are the walk's: the same names in the same order.
static bool
s_feet_match (const ff_rig_t *rig, const ff_walk_t *walk)
{
    if (rig->foot_count != walk->rig.foot_count)
        return false;
    for (int f = 0; f < rig->foot_count; f++)
        if (strcmp (rig->feet[f].name, walk->rig.feet[f].name) != 0)
            return false;
    return true;
}

//  The feet's names, for a message: "L_foot, R_foot".
static void
s_feet_names (const ff_rig_t *rig, char *text, size_t size)
{
    size_t used = 0;
    text[0] = '\0';
    for (int f = 0; f < rig->foot_count && used < size; f++)
        used +=
            (size_t) snprintf (text + used, size - used, "%s%s", f ? ", " : "", rig->feet[f].name);
}

//  The rig whose sole the page draws: --rig, else for a natural walk the
//  template its "rig" names (a rig of the walk's feet: a rig file of a
//  template's name with other feet is not taken; a natural walk without a
//  rig to draw is warned about). 0
//  with *rig_p set (NULL: none, the feet drawn as boxes), or an exit code
//  after saying why (--rig unreadable, or not the walk's feet).
static int
s_page_rig (const s_options_t *o, const ff_walk_t *walk, ff_rig_t *rig, const ff_rig_t **rig_p)
{
    *rig_p = NULL;
    ff_err_t err;
    ff_rig_template_t kind;
    char have[512], want[512];
    if (o->rig) {
        if (cli_load_rig (o->rig, rig, &err))
            return cli_fail_err (&err);
        if (!s_feet_match (rig, walk)) {
            s_feet_names (rig, have, sizeof have);
            s_feet_names (&walk->rig, want, sizeof want);
            return cli_fail (CLI_DATA,
                             "--rig %s: its feet (%s) are not the walk's (%s): give the rig the "
                             "walk was made with",
                             o->rig, have, want);
        }
        *rig_p = rig;
        return 0;
    }
    if (walk->style != FF_STYLE_NATURAL)
        return 0;
    if (ff_rig_template_from_name (walk->rig.name, &kind)
        || ff_rig_template (rig, kind, 1.0, &err)) {
        cli_warn ("%s: the walk's rig \"%s\" is not a template: its feet are drawn as boxes "
                  "(--rig RIG draws them as its soles)",
                  o->walk, walk->rig.name);
        return 0;
    }
    if (!s_feet_match (rig, walk)) {
        cli_warn ("%s: the walk's rig \"%s\" has other feet than the %s template: its feet are "
                  "drawn as boxes (--rig RIG draws them as its soles)",
                  o->walk, walk->rig.name, walk->rig.name);
        return 0;
    }
    *rig_p = rig;
    return 0;
}

int
cli_cmd_preview (int argc, char **argv)
{
    s_options_t o = {.max_samples = CLI_PREVIEW_DEFAULT_SAMPLES,
                     .max_points = FF_DEFAULT_MAX_POINTS,
                     .colour = CLI_COLOUR_HEIGHT};
    int rc = s_parse (argc, argv, &o);
    if (rc)
        return rc < 0 ? CLI_OK : rc;

    ff_err_t err;
    ff_terrain_t *terrain = NULL;
    ff_buf_t page;
    ff_buf_init (&page, 0);
    ff_rig_t *rig = calloc (1, sizeof *rig);
    const ff_rig_t *page_rig = NULL;
    ff_walk_t *walk = ff_walk_load_json (o.walk, &err);
    if (!walk || !rig) {
        rc = walk ? cli_fail (CLI_INTERNAL, "out of memory") : cli_fail_err (&err);
        goto done;
    }
    rc = s_page_rig (&o, walk, rig, &page_rig);
    if (rc)
        goto done;
    terrain = ff_terrain_read (o.terrain, (size_t) o.max_points, &err);
    if (!terrain) {
        rc = cli_fail_err (&err);
        goto done;
    }
    char id[FF_TERRAIN_ID_HEX];
    ff_terrain_id_hex (terrain, id);
    if (strcmp (id, walk->terrain) != 0) {
        if (!o.force) {
            rc = cli_fail (CLI_DATA,
                           "%s: the walk was made on terrain %s but %s is terrain %s (--force "
                           "draws it anyway)",
                           o.walk, walk->terrain, o.terrain, id);
            goto done;
        }
        cli_warn ("%s was made on terrain %s, not %s's %s: drawn anyway (--force)", o.walk,
                  walk->terrain, o.terrain, id);
    }
    if (cli_preview_page (walk, terrain, strcmp (o.terrain, "-") ? o.terrain : NULL, page_rig,
                          (size_t) o.max_samples, o.colour, &page, &err)) {
        rc = cli_fail_err (&err);
        goto done;
    }
    rc = cli_write_output (o.output, &page);
done:
    free (rig);
    ff_buf_free (&page);
    ff_terrain_destroy (&terrain);
    ff_walk_destroy (&walk);
    return rc;
}
