/*  cmd_query.c - footfall query: batched snap / next / normal queries.

    One JSON object a line in, one answer a line out, in order. A bad line
    gets an {"error": ...} answer naming the line and field, and the batch
    goes on; the exit code is 65 when any line failed.
*/
#include "cli.h"
#include "cli_remote.h"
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

//  Queries asked of the farm in one batch at most (and one at a time when
//  someone at a pipe waits for each answer).
#define S_BATCH 10000

//  A line read and waiting for its answer: ready text (blank lines leave
//  none; a line that does not parse has its error already), or query k of
//  the batch.
typedef struct
{
    size_t number;
    ptrdiff_t query; //  -1: `text` is the answer
    char *text;
} s_pending_t;

static ff_status_t
s_status_of (ff_proto_error_t code)
{
    switch (code) {
        case FF_PROTO_BAD_REQUEST:
            return FF_EINVAL;
        case FF_PROTO_TOO_LARGE:
            return FF_ELIMIT;
        case FF_PROTO_NO_FOOTHOLD:
            return FF_ENOFOOTHOLD;
        default:
            return FF_EINTERNAL;
    }
}

//  Ask the farm the batch's queries and write every pending line's answer in
//  order. Returns a CLI exit code; *failed counts error answers.
static int
s_remote_batch (ff_client_t *client, const char *terrain, s_pending_t *pending, size_t count,
                ff_query_t *queries, size_t query_count, FILE *out, size_t *failed)
{
    ff_proto_query_reply_t answer = {0};
    int rc = CLI_OK;
    if (query_count) {
        ff_proto_query_request_t request = {.count = query_count, .queries = queries};
        ff_client_new_job (request.job);
        snprintf (request.client, sizeof request.client, "%s", ff_client_name (client));
        snprintf (request.terrain, sizeof request.terrain, "%s", terrain);
        ff_buf_t body, reply;
        ff_buf_init (&body, 0);
        ff_buf_init (&reply, 0);
        ff_err_t err;
        ff_proto_limits_t limits = ff_proto_limits_default ();
        if (ff_proto_query_request_encode (&request, &body)
            || ff_client_call (client, FF_SERVICE_QUERY, request.job, &body, &reply, &err))
            rc = cli_farm_fail (&err);
        else if (ff_proto_query_reply_decode (&answer, reply.data, reply.length, &limits, &err))
            rc = cli_fail (CLI_INTERNAL, "the farm's reply is malformed: %s", err.message);
        else if (!answer.ok)
            rc = cli_farm_refused (&answer.failure);
        else if (answer.count != query_count)
            rc = cli_fail (CLI_INTERNAL, "the farm answered %zu of %zu queries", answer.count,
                           query_count);
        ff_buf_free (&body);
        ff_buf_free (&reply);
    }
    ff_buf_t line;
    ff_buf_init (&line, 0);
    for (size_t i = 0; rc == CLI_OK && i < count; i++) {
        line.length = 0;
        if (pending[i].query < 0)
            ff_buf_puts (&line, pending[i].text);
        else {
            const ff_proto_answer_t *a = &answer.answers[pending[i].query];
            if (a->ok)
                ff_query_write_hit (&line, &a->hit);
            else {
                ff_query_error_line (&line, pending[i].number, s_status_of (a->failure.code),
                                     a->failure.message);
                (*failed)++;
            }
        }
        fwrite (line.data, 1, line.length, out);
    }
    fflush (out);
    ff_buf_free (&line);
    ff_proto_query_reply_free (&answer);
    return rc;
}

//  The query loop against a farm: lines in batches, answers in order.
static int
s_remote_loop (ff_client_t *client, const char *terrain, FILE *in, FILE *out, bool interactive,
               char *line, size_t *number, size_t *answered, size_t *failed)
{
    size_t batch = interactive ? 1 : S_BATCH;
    s_pending_t *pending = calloc (batch, sizeof *pending);
    ff_query_t *queries = calloc (batch, sizeof *queries);
    if (!pending || !queries) {
        free (pending);
        free (queries);
        return cli_fail (CLI_INTERNAL, "out of memory");
    }
    int rc = CLI_OK, got = 1;
    size_t length = 0;
    while (rc == CLI_OK && got) {
        size_t count = 0, query_count = 0;
        while (count < batch && (got = s_read_line (in, line, &length)) != 0) {
            (*number)++;
            if (got == 1 && ff_query_line_is_blank (line, length))
                continue;
            s_pending_t *p = &pending[count++];
            p->number = *number;
            p->query = -1;
            ff_err_t err;
            ff_buf_t text;
            ff_buf_init (&text, 0);
            if (got == 2) {
                ff_query_error_line (&text, *number, FF_ELIMIT,
                                     "longer than the 65536-byte line limit");
                (*failed)++;
            } else if (ff_query_parse (line, length, &queries[query_count], &err)) {
                ff_query_error_line (&text, *number, err.code, err.message);
                (*failed)++;
            } else
                p->query = (ptrdiff_t) query_count++;
            p->text = ff_buf_take (&text, NULL);
        }
        *answered += count;
        if (count)
            rc =
                s_remote_batch (client, terrain, pending, count, queries, query_count, out, failed);
        for (size_t i = 0; i < count; i++)
            free (pending[i].text);
    }
    free (pending);
    free (queries);
    return rc;
}

int
cli_cmd_query (int argc, char **argv)
{
    static const struct option options[] = {
        {"terrain", required_argument, 0, 't'}, {"input", required_argument, 0, 'i'},
        {"output", required_argument, 0, 'o'},  {"max-points", required_argument, 0, 'm'},
        {"server", required_argument, 0, 's'},  {"timeout", required_argument, 0, 'T'},
        {"retries", required_argument, 0, 'R'}, CLI_CURVE_OPTIONS,
        {"help", no_argument, 0, 'h'},          {0, 0, 0, 0}};
    const char *terrain = NULL, *input = NULL, *output = NULL;
    long max_points = 0;
    cli_server_t server = CLI_SERVER_DEFAULTS;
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
            case 's':
                server.endpoint = optarg;
                break;
            case 'T':
                if (cli_server_timeout (S_COMMAND, optarg, &server))
                    return CLI_USAGE;
                break;
            case 'R':
                if (cli_server_retries (S_COMMAND, optarg, &server))
                    return CLI_USAGE;
                break;
            case 'h':
                cli_help (S_COMMAND, stdout);
                return CLI_OK;
            case ':':
                return cli_usage (S_COMMAND, "%s needs a value", argv[optind - 1]);
            default:
                if (cli_server_curve_option (c, optarg, &server))
                    break;
                return cli_unknown_option (S_COMMAND, options, argv[optind - 1]);
        }
    }
    if (optind < argc)
        return cli_usage (S_COMMAND, "unexpected argument '%s'", argv[optind]);
    if (!terrain)
        return cli_usage (S_COMMAND, "--terrain is required");

    ff_err_t err;
    ff_grid_t *grid = NULL;
    ff_client_t *client = NULL;
    char terrain_id[FF_TERRAIN_ID_HEX] = "";
    if (server.endpoint) {
        int rc = CLI_OK;
        client = cli_connect (&server, &rc);
        if (client)
            rc = cli_remote_terrain (client, terrain, (size_t) max_points, terrain_id);
        if (rc) {
            ff_client_destroy (&client);
            return rc;
        }
    } else if (!(grid = cli_load_grid (terrain, (size_t) max_points, &err)))
        return cli_fail_err (&err);
    FILE *in = stdin;
    if (input && strcmp (input, "-") != 0 && !(in = fopen (input, "rb"))) {
        ff_grid_destroy (&grid);
        ff_client_destroy (&client);
        return cli_fail (CLI_NOINPUT, "%s: %s", input, strerror (errno));
    }
    struct stat input_info;
    if (fstat (fileno (in), &input_info) == 0 && S_ISDIR (input_info.st_mode)) {
        if (in != stdin)
            fclose (in);
        ff_grid_destroy (&grid);
        ff_client_destroy (&client);
        return cli_fail (CLI_NOINPUT, "%s: is a directory", input ? input : "<stdin>");
    }
    FILE *out = stdout;
    if (output && strcmp (output, "-") != 0 && !(out = fopen (output, "wb"))) {
        if (in != stdin)
            fclose (in);
        ff_grid_destroy (&grid);
        ff_client_destroy (&client);
        return cli_fail (CLI_CANTCREAT, "%s: %s", output, strerror (errno));
    }
    char *line = malloc (FF_QUERY_LINE_MAX + 1);
    ff_buf_t answer;
    ff_buf_init (&answer, 0);
    size_t number = 0, answered = 0, failed = 0, length = 0;
    struct stat info;
    bool interactive = fstat (fileno (in), &info) != 0 || !S_ISREG (info.st_mode);
    int got, remote_rc = CLI_OK;
    if (client && line)
        remote_rc = s_remote_loop (client, terrain_id, in, out, interactive, line, &number,
                                   &answered, &failed);
    while (!client && line && (got = s_read_line (in, line, &length)) != 0) {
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
    ff_client_destroy (&client);
    if (remote_rc)
        return remote_rc;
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
