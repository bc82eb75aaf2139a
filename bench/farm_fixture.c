/*  farm_fixture.c - the farm the benchmark measures, and the calls it times. */
#include "farm_fixture.h"

#include "broker.h"
#include "ff_mp.h"
#include "ff_proto.h"
#include "ff_terrain_gen.h"
#include "ff_writers.h"

#include <dirent.h>
#include <errno.h>
#include <jansson.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

//  The terrain's point separation, metres: the engine benchmark's.
#define S_SEPARATION 0.05
//  How long the first worker may take to register and build the grid.
#define S_WARM_UP_S 20.0

double
farm_now (void)
{
    struct timespec ts;
    clock_gettime (CLOCK_MONOTONIC, &ts);
    return (double) ts.tv_sec + (double) ts.tv_nsec * 1e-9;
}

ff_terrain_t *
farm_hills (size_t points, uint64_t seed, ff_err_t *err)
{
    ff_gen_options_t options = ff_gen_options_default ();
    options.separation = S_SEPARATION;
    options.size = sqrt ((double) points) * S_SEPARATION;
    options.seed = seed;
    return ff_terrain_generate (FF_GEN_HILLS, &options, err);
}

//  -------------------------------------------------------------------------
//  Calls

ff_client_t *
farm_client (const farm_fixture_t *self, const char *name, int timeout_ms, ff_err_t *err)
{
    ff_client_options_t options = ff_client_options_default ();
    options.endpoint = self->endpoint;
    options.timeout_ms = timeout_ms;
    options.attempts = 1;
    options.client = name;
    return ff_client_new (&options, err);
}

//  A walk request on `terrain` with a fresh job id, into body (emptied
//  first). -1 when it cannot be encoded.
static int
s_walk_body (const farm_fixture_t *self, ff_client_t *client, const char *terrain,
             const ff_walk_params_t *params, char job[FF_JOB_ID_MAX], ff_buf_t *body)
{
    ff_proto_walk_request_t request = {.params = *params, .format = FF_FORMAT_JSON};
    snprintf (request.terrain, sizeof request.terrain, "%s", terrain);
    snprintf (request.client, sizeof request.client, "%s", ff_client_name (client));
    request.rig = self->rig_json.data;
    request.rig_length = self->rig_json.length;
    ff_client_new_job (request.job);
    memcpy (job, request.job, FF_JOB_ID_MAX);
    ff_buf_free (body);
    ff_buf_init (body, 0);
    return ff_proto_walk_request_encode (&request, body);
}

int
farm_walk_call (const farm_fixture_t *self, ff_client_t *client, const char *terrain,
                const ff_walk_params_t *params, ff_buf_t *output, ff_err_t *err)
{
    char job[FF_JOB_ID_MAX];
    ff_buf_t body, reply;
    ff_buf_init (&body, 0);
    ff_buf_init (&reply, 0);
    int rc = s_walk_body (self, client, terrain, params, job, &body)
                 ? ff_err_set (err, FF_ENOMEM, "cannot encode the walk request")
                 : ff_client_call (client, FF_SERVICE_WALK, job, &body, &reply, err);
    ff_proto_walk_reply_t answer;
    ff_proto_limits_t limits = ff_proto_limits_default ();
    if (rc == 0 && ff_proto_walk_reply_decode (&answer, reply.data, reply.length, &limits, err))
        rc = ff_err_prefix (err, "the walk's reply: ");
    else if (rc == 0) {
        if (!answer.ok)
            rc = ff_err_set (err, FF_EREMOTE, "the walk was refused: %s: %s",
                             ff_proto_error_name (answer.failure.code), answer.failure.message);
        else if (output)
            ff_buf_append (output, answer.output, answer.output_length);
        ff_proto_walk_reply_free (&answer);
    }
    ff_buf_free (&body);
    ff_buf_free (&reply);
    return rc;
}

int
farm_query_call (const farm_fixture_t *self, ff_client_t *client, const ff_query_t *query,
                 bool *answered, ff_hit_t *hit, ff_err_t *err)
{
    ff_proto_query_request_t request = {.count = 1, .queries = (ff_query_t *) query};
    snprintf (request.terrain, sizeof request.terrain, "%s", self->terrain_id);
    snprintf (request.client, sizeof request.client, "%s", ff_client_name (client));
    ff_client_new_job (request.job);
    ff_buf_t body, reply;
    ff_buf_init (&body, 0);
    ff_buf_init (&reply, 0);
    int rc = ff_proto_query_request_encode (&request, &body)
                 ? ff_err_set (err, FF_ENOMEM, "cannot encode the query")
                 : ff_client_call (client, FF_SERVICE_QUERY, request.job, &body, &reply, err);
    ff_proto_query_reply_t answer;
    ff_proto_limits_t limits = ff_proto_limits_default ();
    if (rc == 0 && ff_proto_query_reply_decode (&answer, reply.data, reply.length, &limits, err))
        rc = ff_err_prefix (err, "the query's reply: ");
    else if (rc == 0) {
        if (!answer.ok)
            rc = ff_err_set (err, FF_EREMOTE, "the query was refused: %s: %s",
                             ff_proto_error_name (answer.failure.code), answer.failure.message);
        else if (answer.count != 1)
            rc = ff_err_set (err, FF_EINVAL, "%zu answers to one query", answer.count);
        else {
            *answered = answer.answers[0].ok;
            *hit = answer.answers[0].hit;
        }
        ff_proto_query_reply_free (&answer);
    }
    ff_buf_free (&body);
    ff_buf_free (&reply);
    return rc;
}

//  True when the status' list of cached terrain ids names `terrain`.
static bool
s_holds (const json_t *cached, const char *terrain)
{
    for (size_t i = 0; i < json_array_size (cached); i++) {
        const char *id = json_string_value (json_array_get (cached, i));
        if (id && strcmp (id, terrain) == 0)
            return true;
    }
    return false;
}

int
farm_status (ff_client_t *client, const char *terrain, int *connections, int *holding,
             ff_err_t *err)
{
    *connections = *holding = 0;
    ff_buf_t body, reply, text;
    ff_buf_init (&body, 0);
    ff_buf_init (&reply, 0);
    ff_buf_init (&text, 0);
    int rc = ff_proto_status_request_encode (&body)
                 ? ff_err_set (err, FF_ENOMEM, "cannot encode the status request")
                 : ff_client_call (client, FF_SERVICE_STATUS, NULL, &body, &reply, err);
    if (rc == 0)
        rc = ff_mp_to_json (reply.data, reply.length, &text, err);
    json_t *root = rc == 0 ? json_loadb (text.data, text.length, 0, NULL) : NULL;
    if (rc == 0 && !json_is_true (json_object_get (root, "ok")))
        rc = ff_err_set (err, FF_EREMOTE, "footfall.status: %.200s", text.data);
    json_t *workers = json_object_get (root, "workers");
    for (size_t w = 0; w < json_array_size (workers); w++) {
        json_t *process = json_array_get (workers, w);
        *connections += (int) json_integer_value (json_object_get (process, "connections"));
        *holding += s_holds (json_object_get (process, "cached"), terrain);
    }
    json_decref (root);
    ff_buf_free (&body);
    ff_buf_free (&reply);
    ff_buf_free (&text);
    return rc;
}

//  -------------------------------------------------------------------------
//  Pipelining

int
farm_pipeline (const farm_fixture_t *self, ff_client_t *client, const farm_batch_t *batch,
               long *answered, double *elapsed, ff_err_t *err)
{
    long sent = 0, done = 0;
    double start = farm_now (), stop = start + batch->seconds;
    ff_buf_t body, reply;
    ff_buf_init (&body, 0);
    ff_buf_init (&reply, 0);
    int rc = 0;
    while (rc == 0 && !zsys_interrupted) {
        while (rc == 0 && sent - done < batch->window && sent < batch->count
               && farm_now () < stop) {
            if (batch->make (self, client, &body))
                rc = ff_err_set (err, FF_ENOMEM, "cannot encode a request");
            else if ((rc = ff_client_send (client, batch->service, &body, err)) == 0)
                sent++;
        }
        if (rc || done == sent)
            break;
        char service[64];
        int got = ff_client_recv (client, FARM_TIMEOUT_MS, &reply, service, err);
        if (got == 1)
            rc = ff_err_set (err, FF_EUNAVAILABLE, "no reply for %d ms with %ld in flight",
                             FARM_TIMEOUT_MS, sent - done);
        else if (got < 0)
            rc = ff_err_set (err, FF_ENOMEM, "out of memory for a reply");
        else if (strcmp (service, batch->service) != 0)
            continue;
        else if ((rc = batch->check (&reply, err)) == 0)
            done++;
    }
    if (rc == 0 && zsys_interrupted)
        rc = ff_err_set (err, FF_EUNAVAILABLE, "interrupted");
    *answered = done;
    *elapsed = farm_now () - start;
    ff_buf_free (&body);
    ff_buf_free (&reply);
    return rc;
}

int
farm_small_walk_body (const farm_fixture_t *self, ff_client_t *client, ff_buf_t *body)
{
    char job[FF_JOB_ID_MAX];
    return s_walk_body (self, client, self->terrain_id, &self->small, job, body);
}

int
farm_reply_ok (const ff_buf_t *reply, ff_err_t *err)
{
    bool ok;
    ff_proto_failure_t failure;
    if (ff_client_reply_status (reply, &ok, &failure, err))
        return ff_err_prefix (err, "a reply: ");
    if (!ok)
        return ff_err_set (err, FF_EREMOTE, "an error reply: %s: %s",
                           ff_proto_error_name (failure.code), failure.message);
    return 0;
}

int
farm_mmi_body (const farm_fixture_t *self, ff_client_t *client, ff_buf_t *body)
{
    (void) self, (void) client;
    ff_buf_free (body);
    ff_buf_init (body, 0);
    return ff_buf_puts (body, FF_SERVICE_WALK);
}

int
farm_mmi_ok (const ff_buf_t *reply, ff_err_t *err)
{
    if (reply->length == 3 && memcmp (reply->data, "200", 3) == 0)
        return 0;
    return ff_err_set (err, FF_EREMOTE, "mmi.service answered '%.16s', not 200",
                       reply->data ? reply->data : "");
}

//  -------------------------------------------------------------------------
//  Workers

int
farm_add_worker (farm_fixture_t *self, ff_err_t *err)
{
    if (self->worker_count == FARM_WORKERS_MAX)
        return ff_err_set (err, FF_ELIMIT, "more than %d workers", FARM_WORKERS_MAX);
    worker_config_t config = worker_config_default ();
    config.endpoint = self->endpoint;
    config.threads = 1;
    config.log_level = WORKER_LOG_QUIET;
    worker_t *worker = worker_new (&config, err);
    if (!worker)
        return -1;
    self->workers[self->worker_count++] = worker;
    return 0;
}

int
farm_wait_workers (const farm_fixture_t *self, ff_client_t *client, int connections, int holding,
                   double seconds, ff_err_t *err)
{
    double deadline = farm_now () + seconds;
    farm_batch_t nudge = {FF_SERVICE_WALK, farm_small_walk_body, farm_reply_ok,
                          2 * connections, 4 * connections,      seconds};
    for (;;) {
        int have = 0, hold = 0;
        if (farm_status (client, self->terrain_id, &have, &hold, err))
            return -1;
        if (have == connections && hold >= holding)
            return 0;
        if (farm_now () > deadline || zsys_interrupted)
            return ff_err_set (err, FF_EUNAVAILABLE,
                               "after %.0f s, %d worker connections of %d, %d of %d workers "
                               "holding the grid",
                               seconds, have, connections, hold, holding);
        long answered;
        double elapsed;
        if (holding > 0 && have == connections) {
            if (farm_pipeline (self, client, &nudge, &answered, &elapsed, err))
                return -1;
        } else
            zclock_sleep (20);
    }
}

//  -------------------------------------------------------------------------
//  Start and stop

ff_walk_t *
farm_engine_walk (const farm_fixture_t *self, const ff_walk_params_t *params, ff_buf_t *output,
                  double *total, double *generate, ff_err_t *err)
{
    ff_rig_t *rig = malloc (sizeof *rig);
    if (!rig) {
        ff_err_set (err, FF_ENOMEM, "out of memory for the rig");
        return NULL;
    }
    double start = farm_now ();
    ff_walk_t *walk = NULL;
    *generate = NAN;
    if (ff_rig_parse (rig, self->rig_json.data, self->rig_json.length, "rig", err) == 0) {
        double made = farm_now ();
        walk = ff_walk_generate (self->grid, rig, params, err);
        *generate = farm_now () - made;
        if (walk && ff_walk_write (walk, FF_FORMAT_JSON, self->grid, output, err))
            ff_walk_destroy (&walk);
    }
    *total = farm_now () - start;
    free (rig);
    return walk;
}

//  The rig and the walks, and the main terrain. -1 with err.
static int
s_start_engine (farm_fixture_t *self, size_t points, int small_steps, ff_terrain_t **terrain_p,
                ff_err_t *err)
{
    if (ff_rig_template (&self->rig, FF_RIG_BIPED, 1, err))
        return ff_err_prefix (err, "the biped: ");
    if (ff_rig_write_json (&self->rig, &self->rig_json))
        return ff_err_set (err, FF_ENOMEM, "cannot write the biped's JSON");
    self->walk = ff_walk_params_default ();
    self->walk.steps = 100;
    self->walk.turn = 3.6;
    self->walk.has_at = true;
    self->walk.at = ff_v3 (0, self->rig.pivot.y, 0);
    self->natural = self->walk;
    self->natural.style = FF_STYLE_NATURAL;
    self->walk.style = FF_STYLE_THESIS;
    self->small = self->walk;
    self->small.steps = small_steps;
    *terrain_p = farm_hills (points, 1, err);
    if (!*terrain_p)
        return -1;
    self->points = (*terrain_p)->count;
    ff_terrain_id_hex (*terrain_p, self->terrain_id);
    return 0;
}

//  The broker on a free loopback port, its store a new temporary directory.
static int
s_start_broker (farm_fixture_t *self, ff_err_t *err)
{
    const char *tmp = getenv ("TMPDIR");
    snprintf (self->store, sizeof self->store, "%s/footfall-farm-bench-XXXXXX",
              tmp && *tmp ? tmp : "/tmp");
    if (!mkdtemp (self->store)) {
        int saved = errno;
        self->store[0] = '\0';
        return ff_err_set (err, FF_EIO, "cannot make the store's directory: %s", strerror (saved));
    }
    broker_config_t config;
    broker_config_defaults (&config);
    snprintf (config.endpoint, sizeof config.endpoint, "tcp://127.0.0.1:*");
    snprintf (config.data_dir, sizeof config.data_dir, "%s", self->store);
    config.drain_timeout_ms = 2000;
    char error[512];
    self->broker = broker_start (&config, error, sizeof error);
    if (!self->broker)
        return ff_err_set (err, FF_EUNAVAILABLE, "the broker cannot start: %s", error);
    zsock_set_rcvtimeo (zactor_sock (self->broker), FARM_TIMEOUT_MS);
    zstr_send (self->broker, "ENDPOINT");
    char *endpoint = zstr_recv (self->broker);
    int rc = 0;
    if (!endpoint || endpoint[0] == '!')
        rc = ff_err_set (err, FF_EUNAVAILABLE, "the broker has no endpoint: %s",
                         endpoint ? endpoint + 1 : "no answer");
    else
        snprintf (self->endpoint, sizeof self->endpoint, "%s", endpoint);
    zstr_free (&endpoint);
    return rc;
}

int
farm_fixture_start (farm_fixture_t *self, size_t points, int small_steps, ff_err_t *err)
{
    memset (self, 0, sizeof *self);
    ff_buf_init (&self->rig_json, 0);
    ff_buf_init (&self->expected, 0);
    ff_terrain_t *terrain = NULL;
    ff_client_t *client = NULL;
    ff_buf_t output;
    ff_buf_init (&output, 0);
    bool uploaded = false;
    double total, generate;
    int rc = -1;
    if (s_start_engine (self, points, small_steps, &terrain, err) || s_start_broker (self, err))
        goto done;
    if (!(client = farm_client (self, "bench-setup", FARM_COLD_TIMEOUT_MS, err))
        || ff_client_ensure_terrain (client, terrain, self->terrain_id, &uploaded, NULL, NULL, err))
        goto done;
    if (!(self->grid = ff_grid_new (&terrain, self->terrain_id, err)))
        goto done;
    self->record = farm_engine_walk (self, &self->walk, &self->expected, &total, &generate, err);
    if (!self->record || farm_add_worker (self, err)
        || farm_wait_workers (self, client, 1, 1, S_WARM_UP_S, err)
        || farm_walk_call (self, client, self->terrain_id, &self->walk, &output, err))
        goto done;
    if (output.length != self->expected.length
        || memcmp (output.data, self->expected.data, output.length) != 0) {
        ff_err_set (err, FF_EINTERNAL,
                    "the farm's walk is not the in-process bytes (%zu bytes, expected %zu)",
                    output.length, self->expected.length);
        goto done;
    }
    rc = 0;
done:
    ff_terrain_destroy (&terrain);
    ff_client_destroy (&client);
    ff_buf_free (&output);
    return rc;
}

//  Remove a directory and everything under it (the store: a few levels).
static void
s_remove_tree (const char *path)
{
    DIR *dir = opendir (path);
    struct dirent *entry;
    while (dir && (entry = readdir (dir))) {
        if (strcmp (entry->d_name, ".") == 0 || strcmp (entry->d_name, "..") == 0)
            continue;
        char child[2048];
        snprintf (child, sizeof child, "%s/%s", path, entry->d_name);
        struct stat info;
        if (lstat (child, &info) == 0 && S_ISDIR (info.st_mode))
            s_remove_tree (child);
        else
            unlink (child);
    }
    if (dir)
        closedir (dir);
    rmdir (path);
}

void
farm_fixture_stop (farm_fixture_t *self)
{
    for (int w = self->worker_count - 1; w >= 0; w--)
        worker_destroy (&self->workers[w]);
    self->worker_count = 0;
    zactor_destroy (&self->broker);
    if (self->store[0])
        s_remove_tree (self->store);
    self->store[0] = '\0';
    ff_walk_destroy (&self->record);
    ff_grid_destroy (&self->grid);
    ff_buf_free (&self->rig_json);
    ff_buf_free (&self->expected);
}

//  -------------------------------------------------------------------------
//  The echo peer

//  Every message that comes to the ROUTER goes back as it came: the
//  routing id, then the body, frame by frame.
static void
s_echo_messages (void *router)
{
    for (bool more = true; more;) {
        zmq_msg_t part;
        zmq_msg_init (&part);
        if (zmq_msg_recv (&part, router, ZMQ_DONTWAIT) < 0) {
            zmq_msg_close (&part);
            return;
        }
        more = zmq_msg_more (&part);
        if (zmq_msg_send (&part, router, more ? ZMQ_SNDMORE : 0) < 0)
            zmq_msg_close (&part);
    }
}

//  The peer's thread: sends its port (or -1) on the pipe after the start
//  signal, echoes until $TERM.
static void
s_echo_actor (zsock_t *pipe, void *args)
{
    (void) args;
    zsock_t *router = zsock_new (ZMQ_ROUTER);
    int port = router ? zsock_bind (router, "tcp://127.0.0.1:*") : -1;
    zsock_signal (pipe, 0);
    zstr_sendf (pipe, "%d", port);
    zmq_pollitem_t items[2] = {{zsock_resolve (pipe), 0, ZMQ_POLLIN, 0},
                               {router ? zsock_resolve (router) : NULL, 0, ZMQ_POLLIN, 0}};
    int count = port > 0 ? 2 : 1;
    for (;;) {
        if (zmq_poll (items, count, -1) < 0) {
            if (errno == EINTR)
                continue;
            break;
        }
        if (items[0].revents & ZMQ_POLLIN) {
            char *command = zstr_recv (pipe);
            bool stop = !command || strcmp (command, "$TERM") == 0;
            zstr_free (&command);
            if (stop)
                break;
        }
        if (count == 2 && (items[1].revents & ZMQ_POLLIN))
            s_echo_messages (items[1].socket);
    }
    zsock_destroy (&router);
}

int
farm_echo_trip (farm_echo_t *self, ff_err_t *err)
{
    void *dealer = zsock_resolve (self->dealer);
    if (zmq_send (dealer, "x", 1, ZMQ_DONTWAIT) != 1)
        return ff_err_set (err, FF_EUNAVAILABLE, "cannot send to the echo peer: %s",
                           zmq_strerror (errno));
    zmq_pollitem_t item = {dealer, 0, ZMQ_POLLIN, 0};
    if (zmq_poll (&item, 1, FARM_TIMEOUT_MS) != 1)
        return ff_err_set (err, FF_EUNAVAILABLE, "no echo within %d ms", FARM_TIMEOUT_MS);
    char byte[8];
    if (zmq_recv (dealer, byte, sizeof byte, ZMQ_DONTWAIT) != 1)
        return ff_err_set (err, FF_EINVAL, "the echo is not the 1-byte body sent");
    return 0;
}

int
farm_echo_open (farm_echo_t *self, ff_err_t *err)
{
    memset (self, 0, sizeof *self);
    self->actor = zactor_new (s_echo_actor, NULL);
    if (!self->actor)
        return ff_err_set (err, FF_EINTERNAL, "cannot start the echo peer");
    zsock_set_rcvtimeo (zactor_sock (self->actor), FARM_TIMEOUT_MS);
    char *port = zstr_recv (self->actor);
    int number = port ? atoi (port) : -1;
    zstr_free (&port);
    if (number <= 0)
        return ff_err_set (err, FF_EUNAVAILABLE, "the echo peer cannot bind");
    self->dealer = zsock_new (ZMQ_DEALER);
    if (!self->dealer || zsock_connect (self->dealer, "tcp://127.0.0.1:%d", number) != 0)
        return ff_err_set (err, FF_EUNAVAILABLE, "cannot connect to the echo peer");
    zsock_set_linger (self->dealer, 0);
    int rc = 0;
    for (int k = 0; k < 200 && rc == 0; k++)
        rc = farm_echo_trip (self, err);
    return rc;
}

void
farm_echo_close (farm_echo_t *self)
{
    zsock_destroy (&self->dealer);
    zactor_destroy (&self->actor);
}
