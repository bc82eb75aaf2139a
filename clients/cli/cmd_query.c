/*  cmd_query.c - footfall query: batched snap / next / normal queries.

    One JSON object a line in, one answer a line out, in order. A bad line
    gets an {"error": ...} answer naming the line and field, and the batch
    goes on; the exit code is 65 when any line failed.
*/
#include "cli.h"
#include "cli_terrain_load.h"
#include "ff_query_line.h"

#include <errno.h>
#include <getopt.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#define S_COMMAND "query"

//  Read one line of at most FF_QUERY_LINE_MAX bytes. 1: a line; 0: end;
//  2: the line was too long (the rest of it is skipped).
static int
s_read_line (FILE *in, char *line, size_t *length)
{
    size_t n = 0;
    int c;
    bool any = false, too_long = false;
    while ((c = getc (in)) != EOF) {
        any = true;
        if (c == '\n')
            break;
        if (n < FF_QUERY_LINE_MAX)
            line[n++] = (char) c;
        else
            too_long = true;
    }
    if (!any)
        return 0;
    line[n] = '\0';
    *length = n;
    return too_long ? 2 : 1;
}

int
cli_cmd_query (int argc, char **argv)
{
    static const struct option options[] = {
        {"terrain", required_argument, 0, 't'}, {"input", required_argument, 0, 'i'},
        {"output", required_argument, 0, 'o'},  {"max-points", required_argument, 0, 'm'},
        {"help", no_argument, 0, 'h'},          {0, 0, 0, 0}};
    const char *terrain = NULL, *input = NULL, *output = NULL;
    long max_points = 0;
    int c;
    opterr = 0;
    optind = 1;
    while ((c = getopt_long (argc, argv, ":o:h", options, NULL)) != -1) {
        switch (c) {
            case 't':
                terrain = optarg;
                break;
            case 'i':
                input = optarg;
                break;
            case 'o':
                output = optarg;
                break;
            case 'm':
                if (cli_parse_int (S_COMMAND, "--max-points", optarg, 1, 4000000000L, &max_points))
                    return CLI_USAGE;
                break;
            case 'h':
                cli_help (S_COMMAND, stdout);
                return CLI_OK;
            case ':':
                return cli_usage (S_COMMAND, "%s needs a value", argv[optind - 1]);
            default:
                return cli_usage (S_COMMAND, "unknown option '%s'", argv[optind - 1]);
        }
    }
    if (optind < argc)
        return cli_usage (S_COMMAND, "unexpected argument '%s'", argv[optind]);
    if (!terrain)
        return cli_usage (S_COMMAND, "--terrain is required");

    ff_err_t err;
    ff_grid_t *grid = cli_load_grid (terrain, (size_t) max_points, &err);
    if (!grid)
        return cli_fail_err (&err);
    FILE *in = stdin;
    if (input && strcmp (input, "-") != 0 && !(in = fopen (input, "rb"))) {
        ff_grid_destroy (&grid);
        return cli_fail (CLI_NOINPUT, "%s: %s", input, strerror (errno));
    }
    struct stat input_info;
    if (fstat (fileno (in), &input_info) == 0 && S_ISDIR (input_info.st_mode)) {
        if (in != stdin)
            fclose (in);
        ff_grid_destroy (&grid);
        return cli_fail (CLI_NOINPUT, "%s: is a directory", input ? input : "<stdin>");
    }
    FILE *out = stdout;
    if (output && strcmp (output, "-") != 0 && !(out = fopen (output, "wb"))) {
        if (in != stdin)
            fclose (in);
        ff_grid_destroy (&grid);
        return cli_fail (CLI_CANTCREAT, "%s: %s", output, strerror (errno));
    }
    char *line = malloc (FF_QUERY_LINE_MAX + 1);
    ff_buf_t answer;
    ff_buf_init (&answer, 0);
    size_t number = 0, answered = 0, failed = 0, length = 0;
    struct stat info;
    bool interactive = fstat (fileno (in), &info) != 0 || !S_ISREG (info.st_mode);
    int got;
    while (line && (got = s_read_line (in, line, &length)) != 0) {
        number++;
        answer.length = 0;
        answer.failed = false;
        if (got == 2) {
            ff_query_error_line (&answer, number, FF_ELIMIT,
                                 "longer than the 65536-byte line limit");
            failed++;
        } else if (ff_query_line_is_blank (line, length))
            continue;
        else if (ff_query_line_answer (grid, line, length, number, &answer))
            failed++;
        answered++;
        fwrite (answer.data, 1, answer.length, out);
        //  Someone at the other end of a pipe may be waiting for this answer
        //  before asking the next question: do not sit on it.
        if (interactive)
            fflush (out);
    }
    bool read_failed = ferror (in);
    int read_errno = errno;
    bool write_failed = fflush (out) != 0 || ferror (out);
    if (out != stdout)
        write_failed = fclose (out) != 0 || write_failed;
    if (in != stdin)
        fclose (in);
    ff_buf_free (&answer);
    free (line);
    ff_grid_destroy (&grid);
    if (write_failed)
        return cli_fail (CLI_CANTCREAT, "writing the answers failed: %s", strerror (errno));
    if (read_failed)
        return cli_fail (CLI_NOINPUT, "%s: read error after %zu lines: %s",
                         input ? input : "<stdin>", number, strerror (read_errno));
    if (failed)
        return cli_fail (CLI_DATA, "%zu of %zu queries failed (see their error answers)", failed,
                         answered);
    return CLI_OK;
}
