/*  cmd_preview.c - footfall preview: PLACEHOLDER while issue 6 is built (replaced by its owner). */
#include "cli.h"

int
cli_cmd_preview (int argc, char **argv)
{
    (void) argc;
    (void) argv;
    return cli_fail (CLI_INTERNAL, "preview: not built yet");
}
