/*  cmd_rig.c - footfall rig template: print a working rig. */
#include "cli.h"
#include "ff_rig.h"

#include <getopt.h>
#include <string.h>

static int
s_template (int argc, char **argv)
{
    static const struct option options[] = {{"scale", required_argument, 0, 's'},
                                            {"output", required_argument, 0, 'o'},
                                            {"help", no_argument, 0, 'h'},
                                            {0, 0, 0, 0}};
    const char *command = "rig template", *output = NULL;
    double scale = 1;
    int c;
    opterr = 0;
    optind = 1;
    while ((c = getopt_long (argc, argv, ":o:h", options, NULL)) != -1) {
        switch (c) {
            case 's':
                if (cli_parse_double (command, "--scale", optarg, &scale))
                    return CLI_USAGE;
                break;
            case 'o':
                output = optarg;
                break;
            case 'h':
                cli_help (command, stdout);
                return CLI_OK;
            case ':':
                return cli_usage (command, "%s needs a value", argv[optind - 1]);
            default:
                return cli_usage (command, "unknown option '%s'", argv[optind - 1]);
        }
    }
    if (optind + 1 != argc)
        return cli_usage (command, "expected one KIND (biped, quadruped, hexapod, spider)");
    ff_rig_template_t kind;
    if (ff_rig_template_from_name (argv[optind], &kind))
        return cli_usage (command, "'%s' is not a template (biped, quadruped, hexapod, spider)",
                          argv[optind]);
    ff_rig_t rig;
    ff_err_t err;
    if (ff_rig_template (&rig, kind, scale, &err))
        return cli_usage (command, "%s", err.message);
    ff_buf_t out;
    ff_buf_init (&out, 0);
    ff_rig_write_json (&rig, &out);
    int rc = cli_write_output (output, &out);
    ff_buf_free (&out);
    return rc;
}

int
cli_cmd_rig (int argc, char **argv)
{
    if (argc < 2 || strcmp (argv[1], "--help") == 0 || strcmp (argv[1], "-h") == 0) {
        cli_help ("rig", argc < 2 ? stderr : stdout);
        return argc < 2 ? CLI_USAGE : CLI_OK;
    }
    if (strcmp (argv[1], "template") == 0)
        return s_template (argc - 1, argv + 1);
    return cli_usage ("rig", "'%s' is not a rig command (template)", argv[1]);
}
