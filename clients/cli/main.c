/*  main.c - the footfall command: walk animation over arbitrary terrain.

    The engine runs in-process (the embedded default: no server to start).
    Each subcommand lives in its own file; this one only dispatches.
*/
#include "cli.h"
#include "ff_version.h"

#include <string.h>

typedef struct
{
    const char *name;
    int (*run) (int argc, char **argv);
} s_command_t;

static const s_command_t s_commands[] = {
    {"walk", cli_cmd_walk},     {"query", cli_cmd_query},     {"terrain", cli_cmd_terrain},
    {"rig", cli_cmd_rig},       {"upload", cli_cmd_upload},   {"status", cli_cmd_status},
    {"batch", cli_cmd_batch},   {"serve", cli_cmd_serve},     {"keygen", cli_cmd_keygen},
    {"export", cli_cmd_export}, {"preview", cli_cmd_preview},
};

static int s_run (int argc, char **argv);

//  Everything a command printed must reach its destination: a full disk or a
//  closed pipe is an error (73), even for --help.
int
main (int argc, char **argv)
{
    int rc = s_run (argc, argv);
    if (fflush (stdout) != 0 || ferror (stdout)) {
        fprintf (stderr, "footfall: cannot write to stdout\n");
        if (rc == CLI_OK)
            rc = CLI_CANTCREAT;
    }
    return rc;
}

static int
s_run (int argc, char **argv)
{
    if (argc < 2) {
        cli_help ("footfall", stderr);
        return CLI_USAGE;
    }
    const char *name = argv[1];
    if (strcmp (name, "--help") == 0 || strcmp (name, "-h") == 0 || strcmp (name, "help") == 0) {
        if (argc > 2 && strcmp (name, "help") == 0) {
            //  "footfall help terrain info" reads the page "terrain info"
            char page[128] = "";
            for (int i = 2; i < argc && i < 4; i++) {
                if (i > 2)
                    strncat (page, " ", sizeof page - strlen (page) - 1);
                strncat (page, argv[i], sizeof page - strlen (page) - 1);
            }
            if (cli_help (page, stdout) == 0)
                return CLI_OK;
            //  "help terrain-gen" is the page "terrain gen", as the help
            //  files are named
            for (char *dash = strchr (page, '-'); dash; dash = strchr (dash, '-'))
                *dash = ' ';
            if (cli_help (page, stdout) == 0)
                return CLI_OK;
            return cli_fail (CLI_USAGE, "no help page for '%s'", page);
        }
        cli_help ("footfall", stdout);
        return CLI_OK;
    }
    if (strcmp (name, "--version") == 0 || strcmp (name, "version") == 0) {
        printf ("footfall %s\n", FF_VERSION);
        return CLI_OK;
    }
    for (size_t i = 0; i < sizeof s_commands / sizeof s_commands[0]; i++)
        if (strcmp (name, s_commands[i].name) == 0)
            return s_commands[i].run (argc - 1, argv + 1);
    const char *names[sizeof s_commands / sizeof s_commands[0] + 1];
    size_t count = 0;
    for (; count < sizeof s_commands / sizeof s_commands[0]; count++)
        names[count] = s_commands[count].name;
    names[count++] = "help";
    const char *nearest = cli_nearest (name, strlen (name), names, count);
    if (nearest)
        fprintf (stderr,
                 "footfall: '%s' is not a command: did you mean '%s'? Run 'footfall --help' for "
                 "the list.\n",
                 name, nearest);
    else
        fprintf (stderr, "footfall: '%s' is not a command. Run 'footfall --help' for the list.\n",
                 name);
    return CLI_USAGE;
}
