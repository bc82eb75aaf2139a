/*  cmd_walk.c - footfall walk: generate a walk in-process and write it. */
#include "cli.h"
#include "cli_remote.h"
#include "cli_terrain_load.h"
#include "ff_terrain_io.h"
#include "ff_walk_read.h"
#include "ff_writers.h"

#include <errno.h>
#include <getopt.h>
#include <jansson.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#define S_COMMAND "walk"

typedef struct
{
    const char *terrain;
    const char *rig;
    const char *path;
    const char *output;
    const char *format;
    long max_points;
    bool strict;
    bool steps_given;
    bool with_terrain;
    ff_walk_params_t params;
    cli_server_t server;
} s_options_t;

//  A number option within [lo, hi] (open ends where the flags say), or a
//  usage error naming the option.
static int
s_number_in (const char *option, const char *text, double lo, double hi, bool open_lo,
             double *value)
{
    if (cli_parse_double (S_COMMAND, option, text, value))
        return -1;
    if (*value < lo || *value > hi || (open_lo && *value == lo)) {
        cli_usage (S_COMMAND, "%s: %g is outside %s%g, %g]", option, *value, open_lo ? "(" : "[",
                   lo, hi);
        return -1;
    }
    return 0;
}

//  Waypoints: a JSON array of [x, y, z], or an object {"waypoints": [...]}.
static int
s_load_path (const char *file, ff_vec3 **points, int *count, ff_err_t *err)
{
    struct stat info;
    if (stat (file, &info) != 0)
        return ff_err_set (err, FF_EIO, "%s: %s", file, strerror (errno));
    if (S_ISDIR (info.st_mode))
        return ff_err_set (err, FF_EIO, "%s: is a directory", file);
    json_error_t parse_error;
    json_t *root = json_load_file (file, JSON_REJECT_DUPLICATES, &parse_error);
    if (!root)
        return ff_err_set (err, strstr (parse_error.text, "unable to open") ? FF_EIO : FF_EINVAL,
                           "%s:%d:%d: %s", file, parse_error.line, parse_error.column,
                           parse_error.text);
    json_t *list = json_is_object (root) ? json_object_get (root, "waypoints") : root;
    int rc = -1;
    if (!json_is_array (list) || json_array_size (list) == 0) {
        ff_err_set (err, FF_EINVAL, "%s: expected an array of waypoints [x, y, z]", file);
        goto done;
    }
    if (json_array_size (list) > FF_WALK_MAX_WAYPOINTS) {
        ff_err_set (err, FF_ELIMIT, "%s: %zu waypoints, more than the limit of %d", file,
                    json_array_size (list), FF_WALK_MAX_WAYPOINTS);
        goto done;
    }
    *count = (int) json_array_size (list);
    *points = calloc ((size_t) *count, sizeof **points);
    if (!*points) {
        ff_err_set (err, FF_ENOMEM, "out of memory");
        goto done;
    }
    for (int w = 0; w < *count; w++) {
        json_t *point = json_array_get (list, (size_t) w);
        double v[3];
        for (int a = 0; a < 3; a++) {
            json_t *item = json_is_array (point) && json_array_size (point) == 3
                               ? json_array_get (point, (size_t) a)
                               : NULL;
            if (!json_is_number (item)) {
                ff_err_set (err, FF_EINVAL, "%s: waypoint %d: expected [x, y, z] numbers", file, w);
                goto done;
            }
            v[a] = json_number_value (item);
        }
        (*points)[w] = ff_v3 (v[0], v[1], v[2]);
    }
    rc = 0;
done:
    json_decref (root);
    return rc;
}

static int
s_format_for (const s_options_t *o, ff_walk_format_t *format)
{
    ff_walk_format_t given;
    if (o->format && ff_walk_format_from_name (o->format, &given))
        return cli_usage (S_COMMAND,
                          "--format: '%s' is not one of json, mel, anim, csv, svg, usda, "
                          "gltf, glb",
                          o->format);
    if (cli_output_format (S_COMMAND, o->format ? &given : NULL, o->output, FF_FORMAT_JSON, format))
        return CLI_USAGE;
    if (o->with_terrain && !ff_walk_format_takes_terrain (*format))
        return cli_usage (S_COMMAND,
                          "--with-terrain: only usda, gltf and glb carry the terrain "
                          "(the output is %s)",
                          ff_walk_format_name (*format));
    //  on a farm the terrain is read twice (sent, then its samples added
    //  here): standard input would be empty the second time
    if (o->with_terrain && o->server.endpoint && strcmp (o->terrain, "-") == 0)
        return cli_usage (S_COMMAND, "--with-terrain with --server reads the terrain twice (to "
                                     "send it, then to add its samples): give --terrain a file, "
                                     "not -");
    return 0;
}

static int
s_parse (int argc, char **argv, s_options_t *o)
{
    enum
    {
        O_TERRAIN = 1000,
        O_RIG,
        O_STEPS,
        O_LENGTH,
        O_HEIGHT,
        O_FRAMES,
        O_START,
        O_FPS,
        O_TURN,
        O_PATH,
        O_MAX_TURN,
        O_SLOPE,
        O_AT,
        O_FACING,
        O_UP,
        O_STYLE,
        O_KEY_TOLERANCE,
        O_FORMAT,
        O_MAX_POINTS,
        O_STRICT,
        O_WITH_TERRAIN,
        O_SERVER,
        O_TIMEOUT,
        O_RETRIES,
        O_HELP
    };
    static const struct option options[] = {{"terrain", required_argument, 0, O_TERRAIN},
                                            {"rig", required_argument, 0, O_RIG},
                                            {"steps", required_argument, 0, O_STEPS},
                                            {"step-length", required_argument, 0, O_LENGTH},
                                            {"step-height", required_argument, 0, O_HEIGHT},
                                            {"frames-per-step", required_argument, 0, O_FRAMES},
                                            {"start-frame", required_argument, 0, O_START},
                                            {"fps", required_argument, 0, O_FPS},
                                            {"turn", required_argument, 0, O_TURN},
                                            {"path", required_argument, 0, O_PATH},
                                            {"max-turn", required_argument, 0, O_MAX_TURN},
                                            {"slope-adapt", required_argument, 0, O_SLOPE},
                                            {"at", required_argument, 0, O_AT},
                                            {"facing", required_argument, 0, O_FACING},
                                            {"up", required_argument, 0, O_UP},
                                            {"style", required_argument, 0, O_STYLE},
                                            {"key-tolerance", required_argument, 0,
                                             O_KEY_TOLERANCE},
                                            {"format", required_argument, 0, O_FORMAT},
                                            {"output", required_argument, 0, 'o'},
                                            {"max-points", required_argument, 0, O_MAX_POINTS},
                                            {"strict", no_argument, 0, O_STRICT},
                                            {"with-terrain", no_argument, 0, O_WITH_TERRAIN},
                                            {"server", required_argument, 0, O_SERVER},
                                            {"timeout", required_argument, 0, O_TIMEOUT},
                                            {"retries", required_argument, 0, O_RETRIES},
                                            CLI_CURVE_OPTIONS,
                                            {"help", no_argument, 0, O_HELP},
                                            {0, 0, 0, 0}};
    ff_walk_params_t *p = &o->params;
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
            case O_RIG:
                o->rig = optarg;
                break;
            case O_PATH:
                o->path = optarg;
                break;
            case 'o':
                o->output = optarg;
                break;
            case O_FORMAT:
                o->format = optarg;
                break;
            case O_SERVER:
                o->server.endpoint = optarg;
                break;
            case O_TIMEOUT:
                if (cli_server_timeout (S_COMMAND, optarg, &o->server))
                    return CLI_USAGE;
                break;
            case O_RETRIES:
                if (cli_server_retries (S_COMMAND, optarg, &o->server))
                    return CLI_USAGE;
                break;
            case O_STRICT:
                o->strict = true;
                break;
            case O_WITH_TERRAIN:
                o->with_terrain = true;
                break;
            case O_STEPS:
                if (cli_parse_int (S_COMMAND, "--steps", optarg, 0, FF_WALK_MAX_STEPS, &value))
                    return CLI_USAGE;
                p->steps = (int) value;
                o->steps_given = true;
                break;
            case O_FRAMES:
                if (cli_parse_int (S_COMMAND, "--frames-per-step", optarg, 1, 100000, &value))
                    return CLI_USAGE;
                p->frames_per_step = (int) value;
                break;
            case O_MAX_POINTS:
                if (cli_parse_int (S_COMMAND, "--max-points", optarg, 1, 4000000000L, &value))
                    return CLI_USAGE;
                o->max_points = value;
                break;
            case O_LENGTH:
                if (s_number_in ("--step-length", optarg, 0, 1000, true, &p->step_length))
                    return CLI_USAGE;
                break;
            case O_HEIGHT:
                if (s_number_in ("--step-height", optarg, 0, 1000, false, &p->step_height))
                    return CLI_USAGE;
                break;
            case O_START:
                if (s_number_in ("--start-frame", optarg, -1e6, 1e6, false, &p->start_frame))
                    return CLI_USAGE;
                break;
            case O_FPS:
                if (s_number_in ("--fps", optarg, 1, 1000, false, &p->fps))
                    return CLI_USAGE;
                break;
            case O_TURN:
                if (s_number_in ("--turn", optarg, -180, 180, false, &p->turn))
                    return CLI_USAGE;
                break;
            case O_MAX_TURN:
                if (s_number_in ("--max-turn", optarg, 0, 180, true, &p->max_turn))
                    return CLI_USAGE;
                break;
            case O_SLOPE:
                if (s_number_in ("--slope-adapt", optarg, 0, 10, false, &p->slope_adapt))
                    return CLI_USAGE;
                break;
            case O_AT:
                if (cli_parse_vector (S_COMMAND, "--at", optarg, &p->at))
                    return CLI_USAGE;
                p->has_at = true;
                break;
            case O_FACING:
                if (cli_parse_vector (S_COMMAND, "--facing", optarg, &p->facing))
                    return CLI_USAGE;
                p->has_facing = true;
                break;
            case O_UP:
                if (cli_parse_vector (S_COMMAND, "--up", optarg, &p->up))
                    return CLI_USAGE;
                p->has_up = true;
                break;
            case O_STYLE: {
                ff_style_t style;
                if (ff_style_from_name (optarg, &style))
                    return cli_usage (S_COMMAND, "--style: '%s' is not a style (natural or thesis)",
                                      optarg);
                p->style = (int) style;
                break;
            }
            case O_KEY_TOLERANCE:
                if (s_number_in ("--key-tolerance", optarg, 0, 1000, false, &p->key_tolerance))
                    return CLI_USAGE;
                break;
            case 'h':
            case O_HELP:
                cli_help (S_COMMAND, stdout);
                return -1;
            case ':':
                return cli_usage (S_COMMAND, "%s needs a value", name);
            default:
                if (cli_server_curve_option (c, optarg, &o->server))
                    break;
                return cli_unknown_option (S_COMMAND, options, name);
        }
    }
    if (optind < argc)
        return cli_usage (S_COMMAND, "unexpected argument '%s'", argv[optind]);
    if (!o->terrain)
        return cli_usage (S_COMMAND, "--terrain is required");
    if (!o->rig)
        return cli_usage (S_COMMAND, "--rig is required");
    return 0;
}

//  --with-terrain on a farm: the farm's workers write no terrain (the output
//  is the same bytes as in-process without it), so the walk comes back as
//  JSON and is converted here, with the terrain file read here too. out
//  holds the JSON and is replaced by the format asked. Returns an exit code.
static int
s_with_local_terrain (const s_options_t *o, ff_walk_format_t format, ff_buf_t *out)
{
    ff_err_t err;
    int rc = CLI_OK;
    ff_walk_t *walk =
        ff_walk_read_json (out->data ? out->data : "", out->length, "the farm's walk", &err);
    //  the samples are all the writer reads: no grid is built
    ff_terrain_t *terrain =
        walk ? ff_terrain_read (o->terrain, (size_t) o->max_points, &err) : NULL;
    char id[FF_TERRAIN_ID_HEX] = "";
    if (terrain)
        ff_terrain_id_hex (terrain, id);
    ff_buf_t converted;
    ff_buf_init (&converted, 0);
    if (!walk || !terrain)
        rc = cli_fail_err (&err);
    else if (strcmp (id, walk->terrain) != 0)
        //  read again after it was sent: a file replaced meanwhile is not
        //  the terrain the farm walked on
        rc = cli_fail (CLI_DATA,
                       "%s: its terrain id is now %s, but the farm walked on terrain %s (was "
                       "the file replaced while the walk ran?)",
                       o->terrain, id, walk->terrain);
    else if (ff_walk_write_with_terrain (walk, format, terrain, &converted, &err))
        rc = cli_fail_err (&err);
    else {
        ff_buf_free (out);
        *out = converted;
        ff_buf_init (&converted, 0);
    }
    ff_buf_free (&converted);
    ff_terrain_destroy (&terrain);
    ff_walk_destroy (&walk);
    return rc;
}

//  The walk made here, in its format; with_terrain: the grid's samples in it
//  too (copied out of the grid for the writer). 0, or -1 with err.
static int
s_write_walk (const ff_walk_t *walk, ff_walk_format_t format, const ff_grid_t *grid,
              bool with_terrain, ff_buf_t *out, ff_err_t *err)
{
    if (!with_terrain)
        return ff_walk_write (walk, format, grid, out, err);
    ff_terrain_t *terrain = ff_grid_terrain (grid);
    if (!terrain)
        return ff_err_set (err, FF_ENOMEM, "out of memory copying the terrain's samples");
    int rc = ff_walk_write_with_terrain (walk, format, terrain, out, err);
    ff_terrain_destroy (&terrain);
    return rc;
}

int
cli_cmd_walk (int argc, char **argv)
{
    s_options_t o = {.params = ff_walk_params_default (), .server = CLI_SERVER_DEFAULTS};
    int rc = s_parse (argc, argv, &o);
    if (rc)
        return rc < 0 ? CLI_OK : rc;
    ff_walk_format_t format;
    if ((rc = s_format_for (&o, &format)))
        return rc;

    ff_err_t err;
    ff_rig_t *rig = calloc (1, sizeof *rig);
    ff_vec3 *waypoints = NULL;
    ff_grid_t *grid = NULL;
    ff_walk_t *walk = NULL;
    ff_buf_t out;
    ff_buf_init (&out, 0);
    if (!rig) {
        rc = cli_fail (CLI_INTERNAL, "out of memory");
        goto done;
    }
    if (cli_load_rig (o.rig, rig, &err)) {
        rc = cli_fail_err (&err);
        goto done;
    }
    if (o.path) {
        if (s_load_path (o.path, &waypoints, &o.params.path_count, &err)) {
            rc = cli_fail_err (&err);
            goto done;
        }
        o.params.path = waypoints;
        if (!o.steps_given)
            o.params.steps = 10000; //  with a path, walk until its end (or this many steps)
    }
    if (o.server.endpoint) {
        //  the same walk on the farm: the same bytes come back
        int warnings = 0;
        ff_client_t *client = cli_connect (&o.server, &rc);
        if (client)
            rc = cli_remote_walk (client, o.terrain, (size_t) o.max_points, rig, &o.params,
                                  o.with_terrain ? FF_FORMAT_JSON : format, &out, &warnings);
        ff_client_destroy (&client);
        if (rc == CLI_OK && o.with_terrain)
            rc = s_with_local_terrain (&o, format, &out);
        if (rc == CLI_OK && warnings)
            cli_warn ("the walk has %d warning(s): they are in its output", warnings);
        if (rc == CLI_OK)
            rc = cli_write_output (o.output, &out);
        if (rc == CLI_OK && o.strict && warnings)
            rc = cli_fail (CLI_DATA, "--strict: the walk has %d warning(s)", warnings);
        goto done;
    }
    grid = cli_load_grid (o.terrain, (size_t) o.max_points, &err);
    if (!grid) {
        rc = cli_fail_err (&err);
        goto done;
    }
    walk = ff_walk_generate (grid, rig, &o.params, &err);
    if (!walk) {
        rc = cli_fail_err (&err);
        goto done;
    }
    for (int w = 0; w < walk->warning_count; w++)
        cli_warn ("%s", walk->warnings[w]);
    if (s_write_walk (walk, format, grid, o.with_terrain, &out, &err)) {
        rc = cli_fail_err (&err);
        goto done;
    }
    rc = cli_write_output (o.output, &out);
    if (rc == CLI_OK && o.strict && walk->warning_count)
        rc = cli_fail (CLI_DATA, "--strict: the walk has %d warning(s)", walk->warning_count);
done:
    ff_buf_free (&out);
    ff_walk_destroy (&walk);
    ff_grid_destroy (&grid);
    free (waypoints);
    free (rig);
    return rc;
}
