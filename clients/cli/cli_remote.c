/*  cli_remote.c - walks, queries and uploads on the farm. */
#include "cli_remote.h"
#include "cli.h"
#include "ff_terrain_io.h"

#include <czmq.h>
#include <limits.h>
#include <math.h>
#include <string.h>
#include <unistd.h>

int
cli_server_timeout (const char *command, const char *value, cli_server_t *server)
{
    if (cli_parse_double (command, "--timeout", value, &server->timeout))
        return -1;
    if (!(server->timeout > 0 && server->timeout <= 86400)) {
        cli_usage (command, "--timeout: %g is outside (0, 86400]", server->timeout);
        return -1;
    }
    return 0;
}

int
cli_server_retries (const char *command, const char *value, cli_server_t *server)
{
    long retries;
    if (cli_parse_int (command, "--retries", value, 0, 100, &retries))
        return -1;
    server->attempts = (int) retries + 1;
    return 0;
}

int
cli_timeout_ms (const cli_server_t *server)
{
    double ms = ceil (server->timeout * 1000);
    return ms < 1 ? 1 : ms > INT_MAX ? INT_MAX : (int) ms;
}

bool
cli_server_curve_option (int c, const char *value, cli_server_t *server)
{
    if (c == CLI_O_CURVE)
        server->curve = true;
    else if (c == CLI_O_CERT)
        server->cert = value;
    else if (c == CLI_O_SERVER_KEY)
        server->server_key = value;
    else
        return false;
    return true;
}

int
cli_server_curve (const cli_server_t *server, ff_curve_cert_t *cert,
                  char server_key[FF_CURVE_KEY_TXT], ff_client_options_t *options)
{
    if (!server->curve) {
        if (server->cert || server->server_key)
            return cli_fail (CLI_USAGE, "%s: only with --curve",
                             server->cert ? "--cert" : "--server-key");
        return 0;
    }
    if (!server->cert || !server->server_key)
        return cli_fail (CLI_USAGE, "--curve: needs %s",
                         !server->cert ? "--cert MY_CERT (footfall keygen writes one)"
                                       : "--server-key BROKER_PUBLIC_CERT");
    ff_err_t err;
    if (ff_curve_cert_load (server->cert, true, cert, &err))
        return cli_fail (CLI_USAGE, "--cert %s", err.message);
    ff_curve_cert_t broker;
    if (ff_curve_cert_load (server->server_key, false, &broker, &err))
        return cli_fail (CLI_USAGE, "--server-key %s", err.message);
    snprintf (server_key, FF_CURVE_KEY_TXT, "%s", broker.public_key);
    options->curve_public_key = cert->public_key;
    options->curve_secret_key = cert->secret_key;
    options->curve_server_key = server_key;
    return 0;
}

//  A waiting call's status line on a terminal: one line, rewritten in place
//  every quarter second, cleared when the wait ends.
typedef struct
{
    bool shown;
} s_wait_line_t;

static void
s_wait_line (void *arg, const ff_client_wait_t *wait)
{
    s_wait_line_t *line = arg;
    if (!wait) {
        if (line->shown)
            fprintf (stderr, "\r\033[K");
        line->shown = false;
        return;
    }
    const char *state = wait->state == FF_CLIENT_REFUSED     ? "connection refused"
                        : wait->state == FF_CLIENT_CONNECTED ? "connected, no reply yet"
                                                             : "connecting";
    fprintf (stderr,
             "\rfootfall: waiting for %.200s (%s): attempt %d of %d, %.1f of %.3g s: %s\033[K",
             wait->endpoint, wait->service, wait->attempt, wait->attempts, wait->waited_ms / 1000.0,
             wait->timeout_ms / 1000.0, state);
    fflush (stderr);
    line->shown = true;
}

ff_client_t *
cli_connect (const cli_server_t *server, int *rc)
{
    static s_wait_line_t line;
    //  A command-line client must stay killable with ^C: czmq's default
    //  handler would only set a flag.
    zsys_handler_set (NULL);
    ff_client_options_t options = ff_client_options_default ();
    options.endpoint = server->endpoint;
    options.timeout_ms = cli_timeout_ms (server);
    options.attempts = server->attempts;
    if (isatty (STDERR_FILENO)) {
        options.on_wait = s_wait_line;
        options.wait_arg = &line;
    }
    ff_curve_cert_t cert;
    char server_key[FF_CURVE_KEY_TXT];
    if ((*rc = cli_server_curve (server, &cert, server_key, &options)))
        return NULL;
    ff_err_t err;
    ff_client_t *client = ff_client_new (&options, &err); //  copies the keys
    ff_curve_cert_wipe (&cert);
    if (!client)
        *rc = cli_fail (CLI_USAGE, "--server: %s", err.message);
    return client;
}

int
cli_farm_fail (const ff_err_t *err)
{
    if (err->code == FF_EUNAVAILABLE)
        return cli_fail (CLI_UNAVAILABLE, "%s", err->message);
    if (err->code == FF_EREMOTE)
        return cli_fail (strstr (err->message, "busy:") == err->message ? CLI_TEMPFAIL : CLI_DATA,
                         "the farm refused: %s", err->message);
    return cli_fail_err (err);
}

int
cli_farm_refused (const ff_proto_failure_t *failure)
{
    int code = CLI_DATA;
    if (failure->code == FF_PROTO_BUSY || failure->code == FF_PROTO_SHUTTING_DOWN)
        code = CLI_TEMPFAIL;
    else if (failure->code == FF_PROTO_INTERNAL)
        code = CLI_INTERNAL;
    return cli_fail (code, "the farm refused: %s: %s", ff_proto_error_name (failure->code),
                     failure->message);
}

static void
s_progress (void *arg, double fraction)
{
    cli_progress_update (arg, fraction);
}

int
cli_remote_terrain (ff_client_t *client, const char *path, size_t max_points,
                    char id[FF_TERRAIN_ID_HEX])
{
    bool uploaded;
    return cli_remote_terrain_uploaded (client, path, max_points, id, &uploaded);
}

int
cli_remote_terrain_uploaded (ff_client_t *client, const char *path, size_t max_points,
                             char id[FF_TERRAIN_ID_HEX], bool *uploaded)
{
    ff_err_t err;
    ff_terrain_t *terrain = ff_terrain_read (path, max_points, &err);
    if (!terrain)
        return cli_fail_err (&err);
    ff_terrain_id_hex (terrain, id);
    cli_progress_t progress;
    cli_progress_init (&progress, "uploading");
    int rc = ff_client_ensure_terrain (client, terrain, id, uploaded, s_progress, &progress, &err);
    cli_progress_done (&progress);
    ff_terrain_destroy (&terrain);
    return rc ? cli_farm_fail (&err) : CLI_OK;
}

int
cli_remote_walk (ff_client_t *client, const char *terrain_path, size_t max_points,
                 const ff_rig_t *rig, const ff_walk_params_t *params, ff_walk_format_t format,
                 ff_buf_t *out, int *warnings)
{
    ff_proto_walk_request_t request = {.params = *params, .format = format};
    int rc = cli_remote_terrain (client, terrain_path, max_points, request.terrain);
    if (rc)
        return rc;
    ff_buf_t rig_json, body, reply;
    ff_buf_init (&rig_json, 0);
    ff_buf_init (&body, 0);
    ff_buf_init (&reply, 0);
    ff_rig_write_json (rig, &rig_json);
    request.rig = rig_json.data;
    request.rig_length = rig_json.length;
    request.path = (ff_vec3 *) params->path;
    ff_client_new_job (request.job);
    snprintf (request.client, sizeof request.client, "%s", ff_client_name (client));
    ff_err_t err;
    ff_proto_walk_reply_t answer = {0};
    ff_proto_limits_t limits = ff_proto_limits_default ();
    if (ff_proto_walk_request_encode (&request, &body)
        || ff_client_call (client, FF_SERVICE_WALK, request.job, &body, &reply, &err))
        rc = cli_farm_fail (&err);
    else if (ff_proto_walk_reply_decode (&answer, reply.data, reply.length, &limits, &err))
        rc = cli_fail (CLI_INTERNAL, "the farm's reply is malformed: %s", err.message);
    else if (!answer.ok)
        rc = cli_farm_refused (&answer.failure);
    else {
        ff_buf_append (out, answer.output, answer.output_length);
        *warnings = answer.warnings;
    }
    ff_proto_walk_reply_free (&answer);
    ff_buf_free (&rig_json);
    ff_buf_free (&body);
    ff_buf_free (&reply);
    return rc;
}
