/*  cmd_farm.c - the farm commands: upload, status, batch.

    batch is the farm's bread and butter: one walk job a line, many in
    flight at once, each with a job id derived from its line, so a batch run
    again after a crash finds the broker's recent results, skips the outputs
    already written whole, and never runs a job twice at the same time.
*/
#include "cli.h"
#include "cli_remote.h"
#include "ff_mp.h"
#include "ff_terrain_io.h"

#include <errno.h>
#include <getopt.h>
#include <jansson.h>
#include <limits.h>
#include <sodium.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

//  The farm options every command here takes; 0 when parsed, -1 after
//  --help, CLI_USAGE on error. `extra` handles a command's own options.
typedef int (s_option_fn) (void *arg, int option, const char *value);

typedef struct
{
    const char *command;
    cli_server_t server;
    const char *output;
    bool json;
    long in_flight;
} s_farm_options_t;

enum
{
    O_SERVER = 2000,
    O_TIMEOUT,
    O_RETRIES,
    O_JSON,
    O_IN_FLIGHT,
    O_HELP
};

static int
s_parse (int argc, char **argv, s_farm_options_t *o, const char *allowed)
{
    static const struct option options[] = {{"server", required_argument, 0, O_SERVER},
                                            {"timeout", required_argument, 0, O_TIMEOUT},
                                            {"retries", required_argument, 0, O_RETRIES},
                                            {"json", no_argument, 0, O_JSON},
                                            {"in-flight", required_argument, 0, O_IN_FLIGHT},
                                            {"output", required_argument, 0, 'o'},
                                            CLI_CURVE_OPTIONS,
                                            {"help", no_argument, 0, O_HELP},
                                            {0, 0, 0, 0}};
    int c;
    opterr = 0;
    optind = 1;
    while ((c = getopt_long (argc, argv, ":o:h", options, NULL)) != -1) {
        const char *name = argv[optind - 1];
        if (c == 'h' || c == O_HELP) {
            cli_help (o->command, stdout);
            return -1;
        }
        if (c == ':')
            return cli_usage (o->command, "%s needs a value", name);
        if (cli_server_curve_option (c, optarg, &o->server))
            continue;
        bool ok = (c == O_SERVER || c == O_TIMEOUT || c == O_RETRIES)
                  || (c == O_JSON && strchr (allowed, 'j')) || (c == 'o' && strchr (allowed, 'o'))
                  || (c == O_IN_FLIGHT && strchr (allowed, 'n'));
        if (!ok)
            return cli_unknown_option (o->command, options, name);
        switch (c) {
            case O_SERVER:
                o->server.endpoint = optarg;
                break;
            case O_TIMEOUT:
                if (cli_server_timeout (o->command, optarg, &o->server))
                    return CLI_USAGE;
                break;
            case O_RETRIES:
                if (cli_server_retries (o->command, optarg, &o->server))
                    return CLI_USAGE;
                break;
            case O_JSON:
                o->json = true;
                break;
            case O_IN_FLIGHT:
                if (cli_parse_int (o->command, "--in-flight", optarg, 1, 10000, &o->in_flight))
                    return CLI_USAGE;
                break;
            case 'o':
                o->output = optarg;
                break;
            default:
                break;
        }
    }
    if (!o->server.endpoint)
        return cli_usage (o->command, "--server ENDPOINT is required");
    return 0;
}

//  -------------------------------------------------------------------------
//  footfall upload T --server E

int
cli_cmd_upload (int argc, char **argv)
{
    s_farm_options_t o = {.command = "upload", .server = CLI_SERVER_DEFAULTS};
    int rc = s_parse (argc, argv, &o, "");
    if (rc)
        return rc < 0 ? CLI_OK : rc;
    if (optind + 1 != argc)
        return cli_usage ("upload", "expected one TERRAIN file");
    ff_client_t *client = cli_connect (&o.server, &rc);
    if (!client)
        return rc;
    char id[FF_TERRAIN_ID_HEX];
    bool uploaded = false;
    rc = cli_remote_terrain_uploaded (client, argv[optind], 0, id, &uploaded);
    ff_client_destroy (&client);
    if (rc == CLI_OK)
        printf ("%s %s (%s)\n", id, argv[optind],
                uploaded ? "uploaded" : "already in the farm's store");
    return rc;
}

//  -------------------------------------------------------------------------
//  footfall status --server E [--json]

static json_int_t
s_int (json_t *object, const char *key)
{
    json_t *value = json_object_get (object, key);
    return json_is_integer (value) ? json_integer_value (value) : 0;
}

static void
s_print_status (json_t *status)
{
    json_t *broker = json_object_get (status, "broker"), *jobs = json_object_get (status, "jobs");
    json_t *cache = json_object_get (status, "cache");
    json_t *version = json_object_get (broker, "version");
    json_t *uptime = json_object_get (broker, "uptime_s");
    printf ("broker    %s, up %.0f s, store: %lld terrains, %lld bytes%s\n",
            json_is_string (version) ? json_string_value (version) : "?",
            json_is_number (uptime) ? json_number_value (uptime) : 0.0,
            (long long) s_int (broker, "store_terrains"), (long long) s_int (broker, "store_bytes"),
            json_is_true (json_object_get (broker, "shutting_down")) ? ", shutting down" : "");
    printf ("jobs      %lld queued, %lld running, %lld done, %lld failed, %lld requeued, %lld "
            "refused busy\n",
            (long long) s_int (jobs, "queued"), (long long) s_int (jobs, "running"),
            (long long) s_int (jobs, "done"), (long long) s_int (jobs, "failed"),
            (long long) s_int (jobs, "requeued"), (long long) s_int (jobs, "rejected_busy"));
    json_t *rate = json_object_get (cache, "hit_rate");
    printf ("cache     %lld hits, %lld misses (hit rate %.1f%%)\n",
            (long long) s_int (cache, "hits"), (long long) s_int (cache, "misses"),
            json_is_number (rate) ? 100 * json_number_value (rate) : 0.0);
    json_t *workers = json_object_get (status, "workers");
    printf ("\n%-34s %-16s %-20s %7s %7s %5s %5s %9s %15s  %s\n", "worker", "name", "host", "pid",
            "threads", "conns", "busy", "jobs", "cache MB", "cached terrains");
    size_t i;
    json_t *w;
    json_array_foreach (workers, i, w)
    {
        json_t *id = json_object_get (w, "worker");
        json_t *cached = json_object_get (w, "cached");
        char mb[32];
        snprintf (mb, sizeof mb, "%.1f/%.1f", s_int (w, "cache_bytes") / 1048576.0,
                  s_int (w, "cache_limit") / 1048576.0);
        const char *name = json_is_string (id) ? json_string_value (id) : "";
        //  Who it is: older workers report none of these ("-").
        json_t *label = json_object_get (w, "name"), *host = json_object_get (w, "host");
        char pid[24] = "-";
        if (s_int (w, "pid") > 0)
            snprintf (pid, sizeof pid, "%lld", (long long) s_int (w, "pid"));
        printf ("%-34.34s %-16.16s %-20.20s %7s %7lld %5lld %5lld %9lld %15s  ",
                *name ? name : "(not reported yet)",
                json_is_string (label) ? json_string_value (label) : "-",
                json_is_string (host) ? json_string_value (host) : "-", pid,
                (long long) s_int (w, "threads"), (long long) s_int (w, "connections"),
                (long long) s_int (w, "busy"), (long long) s_int (w, "jobs_done"), mb);
        size_t k;
        json_t *t;
        json_array_foreach (cached, k, t)
        {
            if (k == 3) {
                printf ("+%zu more", json_array_size (cached) - 3);
                break;
            }
            printf ("%s%.12s", k ? " " : "", json_is_string (t) ? json_string_value (t) : "?");
        }
        printf ("\n");
    }
    if (json_array_size (workers) == 0)
        printf ("(no workers)\n");
    json_t *clients = json_object_get (status, "clients");
    if (json_array_size (clients)) {
        printf ("\n%-40s %8s %8s\n", "client", "queued", "running");
        json_t *c;
        json_array_foreach (clients, i, c)
        {
            json_t *name = json_object_get (c, "client");
            printf ("%-40.40s %8lld %8lld\n",
                    json_is_string (name) ? json_string_value (name) : "?",
                    (long long) s_int (c, "queued"), (long long) s_int (c, "running"));
        }
    }
}

int
cli_cmd_status (int argc, char **argv)
{
    s_farm_options_t o = {.command = "status", .server = CLI_SERVER_DEFAULTS};
    //  A look at the farm, not work to get done: one timeout and it says so
    //  (--retries asks for more).
    o.server.attempts = 1;
    int rc = s_parse (argc, argv, &o, "j");
    if (rc)
        return rc < 0 ? CLI_OK : rc;
    if (optind != argc)
        return cli_usage ("status", "unexpected argument '%s'", argv[optind]);
    ff_client_t *client = cli_connect (&o.server, &rc);
    if (!client)
        return rc;
    ff_buf_t body, reply, text;
    ff_buf_init (&body, 0);
    ff_buf_init (&reply, 0);
    ff_buf_init (&text, 0);
    ff_mp_write_map (&body, 1);
    ff_mp_write_str (&body, "v");
    ff_mp_write_int (&body, FF_PROTO_VERSION);
    ff_err_t err;
    bool ok = false;
    ff_proto_failure_t failure;
    if (ff_client_call (client, FF_SERVICE_STATUS, NULL, &body, &reply, &err))
        rc = cli_farm_fail (&err);
    else if (ff_client_reply_status (&reply, &ok, &failure, &err)
             || ff_mp_to_json (reply.data, reply.length, &text, &err))
        rc = cli_fail (CLI_INTERNAL, "the farm's status is malformed: %s", err.message);
    else if (!ok)
        rc = cli_farm_refused (&failure);
    else if (o.json) {
        ff_buf_puts (&text, "\n");
        rc = cli_write_output (NULL, &text);
    } else {
        json_t *status = json_loadb (text.data, text.length, 0, NULL);
        if (status)
            s_print_status (status);
        else
            rc = cli_fail (CLI_INTERNAL, "the farm's status is not readable");
        json_decref (status);
    }
    ff_buf_free (&body);
    ff_buf_free (&reply);
    ff_buf_free (&text);
    ff_client_destroy (&client);
    return rc;
}
