/*  cmd_terrain.c - footfall terrain info | gen | import | convert. */
#include "cli.h"
#include "cli_terrain_load.h"
#include "ff_mesh.h"
#include "ff_terrain_gen.h"

#include <getopt.h>
#include <string.h>

//  Options every terrain subcommand may take.
typedef struct
{
    const char *output;
    const char *format;
    long max_points;
    double size, separation, height, tread;
    bool has_size, has_separation, has_height, has_normal, has_up, has_tread;
    ff_vec3 normal, up;
    long seed;
} s_options_t;

enum
{
    O_FORMAT = 1000,
    O_MAX_POINTS,
    O_SIZE,
    O_SEPARATION,
    O_HEIGHT,
    O_NORMAL,
    O_UP,
    O_SEED,
    O_TREAD,
    O_HELP
};

static const struct option s_long_options[] = {{"output", required_argument, 0, 'o'},
                                               {"format", required_argument, 0, O_FORMAT},
                                               {"max-points", required_argument, 0, O_MAX_POINTS},
                                               {"size", required_argument, 0, O_SIZE},
                                               {"separation", required_argument, 0, O_SEPARATION},
                                               {"height", required_argument, 0, O_HEIGHT},
                                               {"normal", required_argument, 0, O_NORMAL},
                                               {"up", required_argument, 0, O_UP},
                                               {"seed", required_argument, 0, O_SEED},
                                               {"tread", required_argument, 0, O_TREAD},
                                               {"help", no_argument, 0, O_HELP},
                                               {0, 0, 0, 0}};

//  A number in (0, most], or a usage error naming the option.
static int
s_positive (const char *command, const char *option, const char *text, double most, double *value)
{
    if (cli_parse_double (command, option, text, value))
        return -1;
    if (!(*value > 0 && *value <= most)) {
        cli_usage (command, "%s: %g is outside (0, %.10g]", option, *value, most);
        return -1;
    }
    return 0;
}

//  Parse the options; `allowed` lists the long options this subcommand takes
//  (by value). Returns 0, -1 after --help, or CLI_USAGE.
static int
s_parse (const char *command, int argc, char **argv, const int *allowed, s_options_t *o)
{
    int c;
    opterr = 0;
    optind = 1;
    while ((c = getopt_long (argc, argv, ":o:h", s_long_options, NULL)) != -1) {
        const char *name = argv[optind - 1];
        if (c == 'h' || c == O_HELP) {
            cli_help (command, stdout);
            return -1;
        }
        if (c == ':')
            return cli_usage (command, "%s needs a value", name);
        bool ok = c != '?';
        if (ok && c != 'o') {
            ok = false;
            for (int i = 0; allowed[i]; i++)
                ok = ok || allowed[i] == c;
        }
        if (!ok)
            return cli_usage (command, "unknown option '%s'", name);
        switch (c) {
            case 'o':
                o->output = optarg;
                break;
            case O_FORMAT:
                o->format = optarg;
                break;
            case O_MAX_POINTS:
                if (cli_parse_int (command, "--max-points", optarg, 1, 4000000000L, &o->max_points))
                    return CLI_USAGE;
                break;
            case O_SIZE:
                if (s_positive (command, "--size", optarg, 1e6, &o->size))
                    return CLI_USAGE;
                o->has_size = true;
                break;
            case O_SEPARATION:
                if (s_positive (command, "--separation", optarg, 1e6, &o->separation))
                    return CLI_USAGE;
                o->has_separation = true;
                break;
            case O_HEIGHT:
                if (cli_parse_double (command, "--height", optarg, &o->height))
                    return CLI_USAGE;
                if (o->height < 0 || o->height > 1e6)
                    return cli_usage (command, "--height: %g is outside [0, 1000000]", o->height);
                o->has_height = true;
                break;
            case O_NORMAL:
                if (cli_parse_vector (command, "--normal", optarg, &o->normal))
                    return CLI_USAGE;
                o->has_normal = true;
                break;
            case O_UP:
                if (cli_parse_vector (command, "--up", optarg, &o->up))
                    return CLI_USAGE;
                o->has_up = true;
                break;
            case O_SEED:
                if (cli_parse_int (command, "--seed", optarg, 0, 2147483647L, &o->seed))
                    return CLI_USAGE;
                break;
            case O_TREAD:
                if (s_positive (command, "--tread", optarg, 1e6, &o->tread))
                    return CLI_USAGE;
                o->has_tread = true;
                break;
            default:
                break;
        }
    }
    return 0;
}

//  The output format: --format, else the output file's extension.
static int
s_output_format (const char *command, const s_options_t *o, ff_terrain_format_t *format)
{
    if (!o->format) {
        *format = ff_terrain_format_for_path (o->output);
        return 0;
    }
    if (strcmp (o->format, "ascii") == 0)
        *format = FF_TERRAIN_ASCII;
    else if (strcmp (o->format, "binary") == 0)
        *format = FF_TERRAIN_BINARY;
    else
        return cli_usage (command, "--format: '%s' is not ascii or binary", o->format);
    return 0;
}

static int
s_write_terrain (const char *command, const s_options_t *o, const ff_terrain_t *terrain)
{
    ff_terrain_format_t format = FF_TERRAIN_ASCII;
    int rc = s_output_format (command, o, &format);
    if (rc)
        return rc;
    ff_err_t err;
    if (ff_terrain_write (terrain, o->output, format, &err))
        return cli_fail (CLI_CANTCREAT, "%s", err.message);
    return CLI_OK;
}

static void
s_vector_json (ff_buf_t *out, ff_vec3 v)
{
    ff_buf_puts (out, "[");
    ff_buf_number (out, v.x);
    ff_buf_puts (out, ", ");
    ff_buf_number (out, v.y);
    ff_buf_puts (out, ", ");
    ff_buf_number (out, v.z);
    ff_buf_puts (out, "]");
}

//  -------------------------------------------------------------------------

static int
s_info (int argc, char **argv)
{
    static const int allowed[] = {O_MAX_POINTS, 0};
    s_options_t o = {0};
    int rc = s_parse ("terrain info", argc, argv, allowed, &o);
    if (rc)
        return rc < 0 ? CLI_OK : rc;
    if (optind + 1 != argc)
        return cli_usage ("terrain info", "expected one FILE");
    const char *path = argv[optind];
    ff_err_t err;
    ff_grid_t *grid = cli_load_grid (path, (size_t) o.max_points, &err);
    if (!grid)
        return cli_fail_err (&err);
    ff_vec3 lo, hi;
    ff_grid_bounds (grid, &lo, &hi);
    ff_buf_t out;
    ff_buf_init (&out, 0);
    ff_buf_puts (&out, "{\"id\": ");
    ff_buf_json_string (&out, ff_grid_terrain_id (grid));
    ff_buf_printf (&out, ", \"points\": %zu, \"bounds\": {\"min\": ", ff_grid_count (grid));
    s_vector_json (&out, lo);
    ff_buf_puts (&out, ", \"max\": ");
    s_vector_json (&out, hi);
    ff_buf_puts (&out, "}, \"separation\": ");
    ff_buf_number (&out, ff_grid_separation (grid));
    ff_buf_puts (&out, "}\n");
    rc = cli_write_output (o.output, &out);
    ff_buf_free (&out);
    ff_grid_destroy (&grid);
    return rc;
}

static int
s_gen (int argc, char **argv)
{
    static const int allowed[] = {O_FORMAT, O_MAX_POINTS, O_SIZE, O_SEPARATION,
                                  O_HEIGHT, O_NORMAL,     O_SEED,       O_TREAD, 0};
    s_options_t o = {0};
    int rc = s_parse ("terrain gen", argc, argv, allowed, &o);
    if (rc)
        return rc < 0 ? CLI_OK : rc;
    if (optind + 1 != argc)
        return cli_usage ("terrain gen", "expected one KIND (plane, hills, stairs, wall, sphere, "
                                         "tilted, bridge)");
    ff_gen_kind_t kind;
    if (ff_gen_kind_from_name (argv[optind], &kind))
        return cli_usage ("terrain gen",
                          "'%s' is not a kind (plane, hills, stairs, wall, sphere, "
                          "tilted, bridge)",
                          argv[optind]);
    if (!o.output)
        return cli_usage ("terrain gen", "-o OUT is required");
    ff_gen_options_t options = ff_gen_options_default ();
    if (o.has_size)
        options.size = o.size;
    if (o.has_separation)
        options.separation = o.separation;
    if (o.has_height)
        options.height = o.height;
    if (o.has_tread) {
        if (kind != FF_GEN_STAIRS)
            return cli_usage ("terrain gen", "--tread: only for stairs");
        options.tread = o.tread;
    }
    if (o.has_normal) {
        if (ff_v3_len (o.normal) < 1e-12)
            return cli_usage ("terrain gen", "--normal: the zero vector has no direction");
        options.normal = o.normal;
    }
    options.seed = (uint64_t) o.seed;
    options.max_points = (size_t) o.max_points;
    ff_err_t err;
    ff_terrain_t *terrain = ff_terrain_generate (kind, &options, &err);
    if (!terrain)
        return cli_fail_err (&err);
    rc = s_write_terrain ("terrain gen", &o, terrain);
    ff_terrain_destroy (&terrain);
    return rc;
}

static void
s_progress (void *arg, double fraction)
{
    cli_progress_update (arg, fraction);
}

static int
s_import (int argc, char **argv)
{
    static const int allowed[] = {O_FORMAT, O_MAX_POINTS, O_SEPARATION, O_UP, 0};
    s_options_t o = {0};
    int rc = s_parse ("terrain import", argc, argv, allowed, &o);
    if (rc)
        return rc < 0 ? CLI_OK : rc;
    if (optind + 1 != argc)
        return cli_usage ("terrain import", "expected one MESH file");
    if (!o.has_separation)
        return cli_usage ("terrain import", "--separation S is required");
    if (!o.output)
        return cli_usage ("terrain import", "-o OUT is required");
    if (o.has_up && ff_v3_len (o.up) < 1e-12)
        return cli_usage ("terrain import", "--up: the zero vector has no direction");
    cli_progress_t progress;
    cli_progress_init (&progress, "importing");
    ff_mesh_options_t options = {.separation = o.separation,
                                 .up = o.has_up ? o.up : ff_v3 (0, 0, 0),
                                 .max_points = (size_t) o.max_points,
                                 .progress = s_progress,
                                 .progress_arg = &progress};
    ff_err_t err;
    ff_terrain_t *terrain = ff_mesh_import (argv[optind], &options, &err);
    cli_progress_done (&progress);
    if (!terrain)
        return cli_fail_err (&err);
    rc = s_write_terrain ("terrain import", &o, terrain);
    if (rc == CLI_OK)
        fprintf (stderr, "footfall: %zu samples written to %s\n", terrain->count, o.output);
    ff_terrain_destroy (&terrain);
    return rc;
}

static int
s_convert (int argc, char **argv)
{
    static const int allowed[] = {O_FORMAT, O_MAX_POINTS, 0};
    s_options_t o = {0};
    int rc = s_parse ("terrain convert", argc, argv, allowed, &o);
    if (rc)
        return rc < 0 ? CLI_OK : rc;
    if (optind + 2 != argc)
        return cli_usage ("terrain convert", "expected IN and OUT");
    o.output = argv[optind + 1];
    ff_err_t err;
    ff_terrain_t *terrain = ff_terrain_read (argv[optind], (size_t) o.max_points, &err);
    if (!terrain)
        return cli_fail_err (&err);
    rc = s_write_terrain ("terrain convert", &o, terrain);
    ff_terrain_destroy (&terrain);
    return rc;
}

int
cli_cmd_terrain (int argc, char **argv)
{
    static const struct
    {
        const char *name;
        int (*run) (int, char **);
    } subcommands[] = {
        {"info", s_info}, {"gen", s_gen}, {"import", s_import}, {"convert", s_convert}};
    if (argc < 2 || strcmp (argv[1], "--help") == 0 || strcmp (argv[1], "-h") == 0) {
        cli_help ("terrain", argc < 2 ? stderr : stdout);
        return argc < 2 ? CLI_USAGE : CLI_OK;
    }
    for (size_t i = 0; i < sizeof subcommands / sizeof subcommands[0]; i++)
        if (strcmp (argv[1], subcommands[i].name) == 0)
            return subcommands[i].run (argc - 1, argv + 1);
    return cli_usage ("terrain", "'%s' is not a terrain command (info, gen, import, convert)",
                      argv[1]);
}
