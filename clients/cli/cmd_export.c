/*  cmd_export.c - footfall export: PLACEHOLDER while issue 6 is built (replaced by its owner). */
#include "cli.h"

int
cli_cmd_export (int argc, char **argv)
{
    (void) argc;
    (void) argv;
    return cli_fail (CLI_INTERNAL, "export: not built yet");
}
