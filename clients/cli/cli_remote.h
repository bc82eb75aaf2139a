/*  cli_remote.h - the footfall command talking to a farm (--server).

    The same request as in-process, sent to a broker: the terrain is read
    here (its content id names it on the farm) and uploaded only when the
    store lacks it; the rig and the parameters travel in their canonical
    forms, so the farm's output is the same bytes the in-process command
    writes.
*/
#ifndef FF_CLI_REMOTE_H_INCLUDED
#define FF_CLI_REMOTE_H_INCLUDED

#include "ff_client.h"
#include "ff_rig.h"
#include "ff_walk.h"
#include "ff_writers.h"

//  How to reach the farm: the options every farm command takes.
typedef struct
{
    const char *endpoint;   //  --server
    double timeout;         //  --timeout, seconds per attempt (default 10)
    int attempts;           //  --retries + 1 (default 3)
    bool curve;             //  --curve: CURVE to the broker (docs/security.md)
    const char *cert;       //  --cert: this client's certificate (with its secret key)
    const char *server_key; //  --server-key: the broker's public certificate
} cli_server_t;

//  --curve, --cert FILE and --server-key FILE, in every farm command's
//  getopt_long table: CLI_CURVE_OPTIONS among the entries, and
//  cli_server_curve_option in the switch's default.
enum
{
    CLI_O_CURVE = 3100,
    CLI_O_CERT,
    CLI_O_SERVER_KEY
};
#define CLI_CURVE_OPTIONS                                                                          \
    {"curve", no_argument, 0, CLI_O_CURVE}, {"cert", required_argument, 0, CLI_O_CERT},            \
    {                                                                                              \
        "server-key", required_argument, 0, CLI_O_SERVER_KEY                                       \
    }

//  true when option c is one of those (its value stored in *server).
bool cli_server_curve_option (int c, const char *value, cli_server_t *server);

//  The three checked together and the certificates loaded: 0 with the
//  keys in *options (pointing into *cert and server_key), or an exit code
//  after printing the usage error naming the option and the file.
int cli_server_curve (const cli_server_t *server, ff_curve_cert_t *cert,
                      char server_key[FF_CURVE_KEY_TXT], ff_client_options_t *options);

#define CLI_SERVER_DEFAULTS                                                                        \
    {                                                                                              \
        NULL, 10.0, 3, false, NULL, NULL                                                           \
    }

//  A client for the farm, or NULL after printing why (exit code in *rc).
ff_client_t *cli_connect (const cli_server_t *server, int *rc);

//  --timeout (seconds, in (0, 86400]) and --retries (0 to 100), checked
//  and stored in *server: 0, or -1 after printing the usage error.
int cli_server_timeout (const char *command, const char *value, cli_server_t *server);
int cli_server_retries (const char *command, const char *value, cli_server_t *server);

//  --timeout in milliseconds, rounded up: never 0 (which ff_client would
//  read as "the default"), however small the seconds given.
int cli_timeout_ms (const cli_server_t *server);

//  The exit code for a failed farm call, after printing its message:
//  69 when the broker could not be reached, 75 when it was busy, 65 for a
//  refused request, 70 for its internal errors.
int cli_farm_fail (const ff_err_t *err);
int cli_farm_refused (const ff_proto_failure_t *failure);

//  Read the terrain file and make sure the farm's store holds it; *id gets
//  its content id. Returns a CLI exit code (0: done).
int cli_remote_terrain (ff_client_t *client, const char *path, size_t max_points,
                        char id[FF_TERRAIN_ID_HEX]);

//  The same, saying whether it had to upload.
int cli_remote_terrain_uploaded (ff_client_t *client, const char *path, size_t max_points,
                                 char id[FF_TERRAIN_ID_HEX], bool *uploaded);

//  A walk on the farm, its output into *out and its warning count into
//  *warnings. Returns a CLI exit code.
int cli_remote_walk (ff_client_t *client, const char *terrain_path, size_t max_points,
                     const ff_rig_t *rig, const ff_walk_params_t *params, ff_walk_format_t format,
                     ff_buf_t *out, int *warnings);

#endif
