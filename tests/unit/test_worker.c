/*  test_worker.c - footfall-worker, in-process, against a fake broker.

    The fake broker is a ROUTER bound on loopback that this thread drives:
    it answers the worker's heartbeats, serves its footfall.terrain gets from
    terrains the test gives it (in chunks, late when asked), and records
    every other worker command as an event the test expects, each with a
    deadline. Nothing sleeps and hopes: every wait polls until what it waits
    for has come, or fails the test when its deadline passes.
*/
#include "ff_test.h"

#include "ff_mp.h"
#include "ff_proto.h"
#include "ff_rig.h"
#include "ff_terrain_gen.h"
#include "ff_terrain_io.h"
#include "worker.h"
#include "worker_cache.h"

#include <czmq.h>
#include <pthread.h>
#include <stdatomic.h>

#define S_LIVENESS 5
#define S_WAIT_MS 20000 //  the longest any one expectation may take, valgrind included
#define S_MAX_PEERS 64
#define S_MAX_EVENTS 1024
#define S_MAX_DELAYED 256
#define S_MAX_TERRAINS 8

//  Heartbeats are fast here, so liveness shows in a fraction of a second;
//  slower under valgrind, whose threads take turns.
static int
s_heartbeat (void)
{
    return ff_test_quick () ? 200 : 100;
}

//  -------------------------------------------------------------------------
//  The fake broker

typedef struct
{
    zframe_t *identity;
    int64_t last_heard;
    int64_t max_gap; //  the longest silence between two of its messages
    int heartbeats;
} s_peer_t;

typedef struct
{
    zframe_t *identity;
    byte command;
    zmsg_t *frames; //  after the command
    bool taken;
} s_event_t;

typedef struct
{
    int64_t due;
    zmsg_t *msg;
} s_delayed_t;

typedef struct
{
    char id[FF_TERRAIN_ID_HEX];
    uint8_t *bytes;
    size_t size;
    int fetches; //  gets at offset 0
} s_stored_t;

typedef struct
{
    zsock_t *router;
    char endpoint[64];
    bool heartbeats; //  send them (turn off to play a dead broker)
    int64_t heartbeat_at;
    size_t chunk;     //  the most bytes a get answers with
    size_t max_get;   //  gets asking for more are refused (too_large); 0: none
    int get_delay_ms; //  how late a get is answered
    int gets;
    int refused_gets;
    s_stored_t terrains[S_MAX_TERRAINS];
    int terrain_count;
    s_peer_t peers[S_MAX_PEERS];
    int peer_count;
    s_event_t events[S_MAX_EVENTS];
    int event_count;
    s_delayed_t delayed[S_MAX_DELAYED];
    int delayed_count;
} s_broker_t;

static s_broker_t *
s_broker_new (void)
{
    s_broker_t *self = calloc (1, sizeof *self);
    FF_CHECK (self);
    self->router = zsock_new (ZMQ_ROUTER);
    FF_CHECK (self->router);
    int port = zsock_bind (self->router, "tcp://127.0.0.1:*");
    FF_CHECK (port > 0);
    snprintf (self->endpoint, sizeof self->endpoint, "tcp://127.0.0.1:%d", port);
    self->heartbeats = true;
    self->chunk = 4 << 20;
    return self;
}

static void
s_broker_destroy (s_broker_t **self_p)
{
    s_broker_t *self = *self_p;
    for (int i = 0; i < self->peer_count; i++)
        zframe_destroy (&self->peers[i].identity);
    for (int i = 0; i < self->event_count; i++) {
        zframe_destroy (&self->events[i].identity);
        zmsg_destroy (&self->events[i].frames);
    }
    for (int i = 0; i < self->delayed_count; i++)
        zmsg_destroy (&self->delayed[i].msg);
    for (int i = 0; i < self->terrain_count; i++)
        free (self->terrains[i].bytes);
    zsock_destroy (&self->router);
    free (self);
    *self_p = NULL;
}

//  Put a terrain in the store; its id into id (may be NULL).
static s_stored_t *
s_broker_store (s_broker_t *self, const ff_terrain_t *terrain, char id[FF_TERRAIN_ID_HEX])
{
    FF_CHECK (self->terrain_count < S_MAX_TERRAINS);
    s_stored_t *stored = &self->terrains[self->terrain_count++];
    ff_terrain_id_hex (terrain, stored->id);
    stored->bytes = ff_terrain_encode_binary (terrain, &stored->size);
    FF_CHECK (stored->bytes);
    if (id)
        memcpy (id, stored->id, FF_TERRAIN_ID_HEX);
    return stored;
}

static s_stored_t *
s_broker_find (s_broker_t *self, const char *id)
{
    for (int i = 0; i < self->terrain_count; i++)
        if (strcmp (self->terrains[i].id, id) == 0)
            return &self->terrains[i];
    return NULL;
}

static s_peer_t *
s_peer (s_broker_t *self, zframe_t *identity)
{
    for (int i = 0; i < self->peer_count; i++)
        if (zframe_eq (self->peers[i].identity, identity))
            return &self->peers[i];
    return NULL;
}

static void
s_forget_peer (s_broker_t *self, zframe_t *identity)
{
    s_peer_t *peer = s_peer (self, identity);
    if (!peer)
        return;
    zframe_destroy (&peer->identity);
    *peer = self->peers[--self->peer_count];
}

//  Send [identity, header, command, frames...], now or after delay_ms.
static void
s_broker_send (s_broker_t *self, zframe_t *identity, const char *header, byte command,
               zmsg_t **frames_p, int delay_ms)
{
    zmsg_t *msg = frames_p && *frames_p ? *frames_p : zmsg_new ();
    if (frames_p)
        *frames_p = NULL;
    zmsg_pushmem (msg, &command, 1);
    zmsg_pushstr (msg, header);
    zframe_t *copy = zframe_dup (identity);
    zmsg_prepend (msg, &copy);
    if (delay_ms <= 0) {
        FF_CHECK (zmsg_send (&msg, self->router) == 0);
        return;
    }
    FF_CHECK (self->delayed_count < S_MAX_DELAYED);
    self->delayed[self->delayed_count++] = (s_delayed_t){zclock_mono () + delay_ms, msg};
}

//  Answer a footfall.terrain get from the store, a chunk at a time.
static void
s_serve_terrain (s_broker_t *self, zframe_t *identity, zmsg_t *frames)
{
    zframe_t *service = zmsg_first (frames);
    zframe_t *body = zmsg_next (frames);
    FF_CHECK (zmsg_size (frames) == 2 && zframe_streq (service, FF_SERVICE_TERRAIN));
    ff_proto_terrain_request_t request;
    ff_err_t err;
    FF_CHECK_MSG (ff_proto_terrain_request_decode (&request, zframe_data (body), zframe_size (body),
                                                   NULL, &err)
                      == 0,
                  "the worker's terrain request: %s", err.message);
    FF_CHECK (request.op == FF_TERRAIN_OP_GET);
    self->gets++;
    s_stored_t *stored = s_broker_find (self, request.terrain);
    ff_buf_t reply;
    ff_buf_init (&reply, 0);
    if (self->max_get && request.length > self->max_get) {
        self->refused_gets++;
        ff_proto_error_encode ("", FF_PROTO_TOO_LARGE, "length: exceeds --max-chunk", &reply);
    } else if (!stored)
        ff_proto_error_encode ("", FF_PROTO_UNKNOWN_TERRAIN, "the store has no such terrain",
                               &reply);
    else {
        stored->fetches += request.offset == 0;
        FF_CHECK (request.offset < stored->size);
        size_t length = stored->size - request.offset;
        length = length < request.length ? length : request.length;
        length = length < self->chunk ? length : self->chunk;
        ff_proto_terrain_reply_t answer = {.ok = true,
                                           .op = FF_TERRAIN_OP_GET,
                                           .size = stored->size,
                                           .data = stored->bytes + request.offset,
                                           .data_length = length};
        FF_CHECK (ff_proto_terrain_reply_encode (&answer, &reply) == 0);
    }
    zmsg_t *out = zmsg_new ();
    zmsg_addstr (out, FF_SERVICE_TERRAIN);
    zmsg_addmem (out, reply.data, reply.length);
    ff_buf_free (&reply);
    s_broker_send (self, identity, FF_MDP_CLIENT, FF_MDPC_FINAL, &out, self->get_delay_ms);
}

static void
s_on_worker (s_broker_t *self, zframe_t **identity_p, byte command, zmsg_t **frames_p)
{
    int64_t now = zclock_mono ();
    s_peer_t *peer = s_peer (self, *identity_p);
    if (command == FF_MDPW_READY && !peer && self->peer_count < S_MAX_PEERS) {
        peer = &self->peers[self->peer_count++];
        *peer = (s_peer_t){zframe_dup (*identity_p), now, 0, 0};
    }
    if (peer) {
        if (now - peer->last_heard > peer->max_gap)
            peer->max_gap = now - peer->last_heard;
        peer->last_heard = now;
        peer->heartbeats += command == FF_MDPW_HEARTBEAT;
    }
    if (command == FF_MDPW_HEARTBEAT)
        return;
    if (command == FF_MDPW_DISCONNECT)
        s_forget_peer (self, *identity_p);
    FF_CHECK (self->event_count < S_MAX_EVENTS);
    self->events[self->event_count++] = (s_event_t){*identity_p, command, *frames_p, false};
    *identity_p = NULL;
    *frames_p = NULL;
}

static void
s_on_message (s_broker_t *self)
{
    zmsg_t *msg = zmsg_recv (self->router);
    FF_CHECK (msg && zmsg_size (msg) >= 3);
    zframe_t *identity = zmsg_pop (msg);
    zframe_t *header = zmsg_pop (msg);
    zframe_t *command = zmsg_pop (msg);
    FF_CHECK (zframe_size (command) == 1);
    if (zframe_streq (header, FF_MDP_CLIENT))
        s_serve_terrain (self, identity, msg);
    else {
        FF_CHECK_MSG (zframe_streq (header, FF_MDP_WORKER), "a message that is not MDP/0.2");
        s_on_worker (self, &identity, zframe_data (command)[0], &msg);
    }
    zframe_destroy (&identity);
    zframe_destroy (&header);
    zframe_destroy (&command);
    zmsg_destroy (&msg);
}

//  Send what is due: late replies, heartbeats. The next time anything is due.
static int64_t
s_send_due (s_broker_t *self)
{
    int64_t now = zclock_mono (), next = now + 1000;
    for (int i = 0; i < self->delayed_count; i++) {
        if (self->delayed[i].due <= now) {
            FF_CHECK (zmsg_send (&self->delayed[i].msg, self->router) == 0);
            self->delayed[i--] = self->delayed[--self->delayed_count];
        } else if (self->delayed[i].due < next)
            next = self->delayed[i].due;
    }
    if (self->heartbeats && now >= self->heartbeat_at) {
        for (int i = 0; i < self->peer_count; i++)
            s_broker_send (self, self->peers[i].identity, FF_MDP_WORKER, FF_MDPW_HEARTBEAT, NULL,
                           0);
        self->heartbeat_at = now + s_heartbeat ();
    }
    if (self->heartbeats && self->heartbeat_at < next)
        next = self->heartbeat_at;
    return next;
}

//  Be the broker until `until` (zclock_mono).
static void
s_pump_until (s_broker_t *self, int64_t until)
{
    zmq_pollitem_t item = {zsock_resolve (self->router), 0, ZMQ_POLLIN, 0};
    for (int64_t now = zclock_mono (); now < until; now = zclock_mono ()) {
        int64_t next = s_send_due (self);
        int64_t wait = (next < until ? next : until) - now;
        if (zmq_poll (&item, 1, wait > 0 ? (long) wait : 0) > 0)
            s_on_message (self);
    }
    s_send_due (self);
}

static void
s_pump (s_broker_t *self, int ms)
{
    s_pump_until (self, zclock_mono () + ms);
}

//  The first event with this command not yet taken, waiting for it as long
//  as S_WAIT_MS; the test fails without it.
static s_event_t *
s_expect (s_broker_t *self, byte command)
{
    int64_t deadline = zclock_mono () + S_WAIT_MS;
    while (true) {
        for (int i = 0; i < self->event_count; i++)
            if (!self->events[i].taken && self->events[i].command == command) {
                self->events[i].taken = true;
                return &self->events[i];
            }
        FF_CHECK_MSG (zclock_mono () < deadline, "no command 0x%02x from the worker within %d ms",
                      command, S_WAIT_MS);
        s_pump (self, 10);
    }
}

//  Events of this command not taken yet.
static int
s_pending (const s_broker_t *self, byte command)
{
    int count = 0;
    for (int i = 0; i < self->event_count; i++)
        count += !self->events[i].taken && self->events[i].command == command;
    return count;
}

//  Wait until the store has had this many gets.
static void
s_expect_gets (s_broker_t *self, int gets)
{
    int64_t deadline = zclock_mono () + S_WAIT_MS;
    while (self->gets < gets) {
        FF_CHECK_MSG (zclock_mono () < deadline, "%d gets, not %d, within %d ms", self->gets, gets,
                      S_WAIT_MS);
        s_pump (self, 10);
    }
}

//  REQUEST [address, empty, service, body] to a worker connection.
static void
s_request (s_broker_t *self, zframe_t *identity, const char *address, const char *service,
           const void *body, size_t size)
{
    zmsg_t *frames = zmsg_new ();
    zmsg_addstr (frames, address);
    zmsg_addmem (frames, "", 0);
    zmsg_addstr (frames, service);
    zmsg_addmem (frames, body, size);
    s_broker_send (self, identity, FF_MDP_WORKER, FF_MDPW_REQUEST, &frames, 0);
}

//  A FINAL's frames: address, empty, reply body, worker report.
static zframe_t *
s_final_frame (s_event_t *final, int which)
{
    FF_CHECK_INT (zmsg_size (final->frames), 4);
    zframe_t *frame = zmsg_first (final->frames);
    for (int i = 0; i < which; i++)
        frame = zmsg_next (final->frames);
    return frame;
}

//  The FINAL for this address (FINALs may come in any order).
static s_event_t *
s_expect_final (s_broker_t *self, const char *address)
{
    int64_t deadline = zclock_mono () + S_WAIT_MS;
    while (true) {
        for (int i = 0; i < self->event_count; i++) {
            s_event_t *event = &self->events[i];
            if (!event->taken && event->command == FF_MDPW_FINAL
                && zframe_streq (s_final_frame (event, 0), address)) {
                FF_CHECK_INT (zframe_size (s_final_frame (event, 1)), 0);
                event->taken = true;
                return event;
            }
        }
        FF_CHECK_MSG (zclock_mono () < deadline, "no FINAL for %s within %d ms", address,
                      S_WAIT_MS);
        s_pump (self, 10);
    }
}

//  -------------------------------------------------------------------------
//  Bodies and replies

static ff_terrain_t *
s_terrain (ff_gen_kind_t kind, double size, double separation)
{
    ff_gen_options_t options = ff_gen_options_default ();
    options.size = size;
    options.separation = separation;
    ff_err_t err;
    ff_terrain_t *terrain = ff_terrain_generate (kind, &options, &err);
    FF_CHECK_MSG (terrain, "%s", err.message);
    return terrain;
}

static ff_grid_t *
s_grid (const ff_terrain_t *terrain)
{
    ff_terrain_t *copy = ff_terrain_new (terrain->count);
    FF_CHECK (copy && ff_terrain_reserve (copy, terrain->count, NULL) == 0);
    for (size_t i = 0; i < terrain->count; i++)
        FF_CHECK (ff_terrain_append (copy, ff_terrain_point (terrain, i),
                                     ff_terrain_normal (terrain, i), NULL)
                  == 0);
    ff_err_t err;
    ff_grid_t *grid = ff_grid_new (&copy, NULL, &err);
    FF_CHECK_MSG (grid, "%s", err.message);
    return grid;
}

static void
s_walk_body (const char *job, const char *terrain, const char *rig, ff_walk_format_t format,
             const ff_walk_params_t *params, ff_buf_t *body)
{
    ff_proto_walk_request_t request = {
        .rig = (char *) rig, .rig_length = strlen (rig), .params = *params, .format = format};
    snprintf (request.job, sizeof request.job, "%s", job);
    snprintf (request.terrain, sizeof request.terrain, "%s", terrain);
    ff_buf_init (body, 0);
    FF_CHECK (ff_proto_walk_request_encode (&request, body) == 0);
}

static void
s_query_body (const char *job, const char *terrain, ff_query_t *queries, size_t count,
              ff_buf_t *body)
{
    ff_proto_query_request_t request = {.count = count, .queries = queries};
    snprintf (request.job, sizeof request.job, "%s", job);
    snprintf (request.terrain, sizeof request.terrain, "%s", terrain);
    ff_buf_init (body, 0);
    FF_CHECK (ff_proto_query_request_encode (&request, body) == 0);
}

static ff_query_t
s_snap (double x, double y, double z)
{
    return (ff_query_t){.op = FF_QUERY_SNAP, .p = ff_v3 (x, y, z), .options = {NAN, NAN}};
}

//  Send one snap query on a terrain and return its FINAL.
static s_event_t *
s_snap_job (s_broker_t *broker, zframe_t *identity, const char *address, const char *terrain)
{
    ff_query_t query = s_snap (0, 1, 0);
    ff_buf_t body;
    s_query_body (address, terrain, &query, 1, &body);
    s_request (broker, identity, address, FF_SERVICE_QUERY, body.data, body.length);
    ff_buf_free (&body);
    return s_expect_final (broker, address);
}

//  A FINAL's reply must be an error with this code; its message returned.
static const char *
s_expect_error (s_event_t *final, ff_proto_error_t code)
{
    static _Thread_local ff_proto_failure_t failure;
    zframe_t *reply = s_final_frame (final, 2);
    bool ok = true;
    ff_err_t err;
    FF_CHECK_MSG (
        ff_proto_reply_peek (zframe_data (reply), zframe_size (reply), &ok, &failure, &err) == 0,
        "the reply: %s", err.message);
    FF_CHECK_MSG (!ok, "the reply is not an error");
    FF_CHECK_MSG (failure.code == code, "code %s (%s), not %s", ff_proto_error_name (failure.code),
                  failure.message, ff_proto_error_name (code));
    return failure.message;
}

//  A FINAL's reply must be a success.
static void
s_expect_ok (s_event_t *final)
{
    zframe_t *reply = s_final_frame (final, 2);
    bool ok = false;
    ff_proto_failure_t failure = {.code = FF_PROTO_OK};
    ff_err_t err;
    FF_CHECK_MSG (
        ff_proto_reply_peek (zframe_data (reply), zframe_size (reply), &ok, &failure, &err) == 0,
        "the reply: %s", err.message);
    FF_CHECK_MSG (ok, "an error: %s: %s", ff_proto_error_name (failure.code), failure.message);
}

//  The "job" of a reply body, "" when there is none.
static void
s_reply_job (s_event_t *final, char job[FF_JOB_ID_MAX])
{
    zframe_t *reply = s_final_frame (final, 2);
    ff_mp_reader_t reader;
    ff_mp_reader_init (&reader, zframe_data (reply), zframe_size (reply));
    size_t count;
    job[0] = 0;
    FF_CHECK (ff_mp_read_map (&reader, 16, &count, "reply", NULL) == 0);
    for (size_t i = 0; i < count; i++) {
        const char *key;
        size_t length;
        FF_CHECK (ff_mp_read_str (&reader, 64, &key, &length, "key", NULL) == 0);
        if (length == 3 && memcmp (key, "job", 3) == 0) {
            FF_CHECK (ff_mp_read_cstr (&reader, job, FF_JOB_ID_MAX, "job", NULL) == 0);
            return;
        }
        FF_CHECK (ff_mp_skip (&reader, NULL) == 0);
    }
}

static void
s_report (s_event_t *final, ff_proto_worker_report_t *report)
{
    zframe_t *frame = s_final_frame (final, 3);
    ff_err_t err;
    FF_CHECK_MSG (
        ff_proto_worker_report_decode (report, zframe_data (frame), zframe_size (frame), NULL, &err)
            == 0,
        "the report: %s", err.message);
}

//  The report lists exactly these ids, in this order (most recent first).
static void
s_check_cached (s_event_t *final, const char *const *ids, size_t count, uint64_t bytes)
{
    ff_proto_worker_report_t report;
    s_report (final, &report);
    FF_CHECK_INT (report.cached_count, count);
    for (size_t i = 0; i < count; i++)
        FF_CHECK_STR (report.cached[i], ids[i]);
    FF_CHECK_INT (report.cache_bytes, bytes);
    ff_proto_worker_report_free (&report);
}

//  -------------------------------------------------------------------------
//  The worker

static worker_t *
s_worker (s_broker_t *broker, int threads, size_t cache_limit)
{
    worker_config_t config = worker_config_default ();
    config.endpoint = broker->endpoint;
    config.threads = threads;
    config.cache_limit = cache_limit;
    config.heartbeat_ms = s_heartbeat ();
    config.liveness = S_LIVENESS;
    config.fetch_timeout_ms = S_WAIT_MS / 2;
    config.log_level = WORKER_LOG_QUIET;
    ff_err_t err;
    worker_t *worker = worker_new (&config, &err);
    FF_CHECK_MSG (worker, "%s", err.message);
    return worker;
}

//  Start a worker and take the READY of each of its connections; their
//  identities into identities (threads of them).
static worker_t *
s_worker_ready (s_broker_t *broker, int threads, size_t cache_limit, zframe_t **identities)
{
    worker_t *worker = s_worker (broker, threads, cache_limit);
    for (int i = 0; i < threads; i++) {
        s_event_t *ready = s_expect (broker, FF_MDPW_READY);
        FF_CHECK_INT (zmsg_size (ready->frames), 2);
        FF_CHECK (zframe_streq (zmsg_first (ready->frames), FF_SERVICE_WORKER));
        //  The report after the service: the process and its threads, known
        //  to the broker before any job.
        zframe_t *frame = zmsg_next (ready->frames);
        ff_proto_limits_t limits = ff_proto_limits_default ();
        ff_proto_worker_report_t report;
        ff_err_t err;
        FF_CHECK_MSG (ff_proto_worker_report_decode (&report, zframe_data (frame),
                                                     zframe_size (frame), &limits, &err)
                          == 0,
                      "%s", err.message);
        FF_CHECK_INT (report.threads, threads);
        if (cache_limit)
            FF_CHECK_INT ((long long) report.cache_limit, (long long) cache_limit);
        FF_CHECK (strlen (report.worker) == 32);
        ff_proto_worker_report_free (&report);
        identities[i] = ready->identity;
    }
    return worker;
}

//  The end of every worker test: the worker, the broker, then CZMQ itself,
//  so that valgrind sees every thread joined and every byte freed.
static void
s_finish (worker_t **worker_p, s_broker_t **broker_p)
{
    worker_destroy (worker_p);
    s_broker_destroy (broker_p);
    zsys_shutdown ();
}

static const char *
s_biped_json (ff_buf_t *json)
{
    ff_rig_t rig;
    FF_CHECK (ff_rig_template (&rig, FF_RIG_BIPED, 0.5, NULL) == 0);
    ff_buf_init (json, 0);
    FF_CHECK (ff_rig_write_json (&rig, json) == 0);
    return json->data;
}

//  What `footfall walk` writes: parse the rig, generate, write.
static void
s_walk_in_process (const ff_grid_t *grid, const char *rig_json, const ff_walk_params_t *params,
                   ff_walk_format_t format, ff_buf_t *out)
{
    ff_rig_t rig;
    ff_err_t err;
    FF_CHECK (ff_rig_parse (&rig, rig_json, strlen (rig_json), "rig", &err) == 0);
    ff_walk_t *walk = ff_walk_generate (grid, &rig, params, &err);
    FF_CHECK_MSG (walk, "%s", err.message);
    ff_buf_init (out, 0);
    FF_CHECK (ff_walk_write (walk, format, grid, out, &err) == 0);
    ff_walk_destroy (&walk);
}

//  -------------------------------------------------------------------------
//  The tests

void
test_worker_config_is_checked (void)
{
    worker_config_t config = worker_config_default ();
    ff_err_t err;
    config.threads = WORKER_MAX_THREADS + 1;
    FF_CHECK (!worker_new (&config, &err));
    FF_CHECK_CONTAINS (err.message, "threads");
    config = worker_config_default ();
    config.heartbeat_ms = 0;
    FF_CHECK (!worker_new (&config, &err));
    FF_CHECK_CONTAINS (err.message, "heartbeat");
    config = worker_config_default ();
    config.liveness = 0;
    FF_CHECK (!worker_new (&config, &err));
    FF_CHECK_CONTAINS (err.message, "liveness");
    config = worker_config_default ();
    config.cache_limit = 0;
    FF_CHECK (!worker_new (&config, &err));
    FF_CHECK_CONTAINS (err.message, "cache");
    config = worker_config_default ();
    config.endpoint = "nonsense://here";
    FF_CHECK (!worker_new (&config, &err));
    FF_CHECK_CONTAINS (err.message, "endpoint");
    zsys_shutdown ();
}

//  docs/worker.md quotes the help page whole, so the two cannot drift.
void
test_worker_help_is_the_documented_page (void)
{
    FILE *file = fopen (ff_test_data ("../../docs/worker.md"), "rb");
    FF_CHECK (file);
    static char doc[1 << 16];
    size_t size = fread (doc, 1, sizeof doc - 1, file);
    fclose (file);
    doc[size] = 0;
    FF_CHECK (size > 0 && size < sizeof doc - 1);
    FF_CHECK_MSG (strstr (doc, worker_help ()), "docs/worker.md does not quote --help");
    FF_CHECK_CONTAINS (worker_help (), "--cache-mb");
}

void
test_worker_sends_ready_from_each_thread_and_heartbeats (void)
{
    s_broker_t *broker = s_broker_new ();
    zframe_t *identities[3];
    worker_t *worker = s_worker_ready (broker, 3, 1 << 20, identities);
    FF_CHECK_INT (worker_threads (worker), 3);
    FF_CHECK_INT (strlen (worker_id (worker)), 32);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < i; j++)
            FF_CHECK (!zframe_eq (identities[i], identities[j]));
    //  Each connection heartbeats, every interval: at least 3 each, and no
    //  silence near the broker's liveness.
    int64_t deadline = zclock_mono () + S_WAIT_MS;
    bool enough = false;
    while (!enough && zclock_mono () < deadline) {
        s_pump (broker, s_heartbeat ());
        enough = broker->peer_count == 3;
        for (int i = 0; i < broker->peer_count; i++)
            enough = enough && broker->peers[i].heartbeats >= 3;
    }
    FF_CHECK_MSG (enough, "fewer than 3 heartbeats from each connection");
    for (int i = 0; i < broker->peer_count; i++)
        FF_CHECK (broker->peers[i].max_gap < s_heartbeat () * S_LIVENESS);
    FF_CHECK_INT (s_pending (broker, FF_MDPW_READY), 0); //  no reconnection
    s_finish (&worker, &broker);
}

void
test_worker_walk_equals_in_process_bytes (void)
{
    s_broker_t *broker = s_broker_new ();
    ff_terrain_t *terrain = s_terrain (FF_GEN_HILLS, 8, 0.1);
    char id[FF_TERRAIN_ID_HEX];
    s_stored_t *stored = s_broker_store (broker, terrain, id);
    broker->chunk = stored->size / 5 + 1; //  five chunks, the last one short
    ff_grid_t *grid = s_grid (terrain);
    ff_buf_t rig;
    s_biped_json (&rig);
    ff_walk_params_t params = ff_walk_params_default ();
    params.steps = 6;
    params.turn = 5;
    zframe_t *identity;
    worker_t *worker = s_worker_ready (broker, 1, 64 << 20, &identity);

    const ff_walk_format_t formats[] = {FF_FORMAT_JSON, FF_FORMAT_MEL, FF_FORMAT_SVG};
    for (int f = 0; f < 3; f++) {
        char job[32];
        snprintf (job, sizeof job, "walk-%d", f);
        ff_buf_t body, expected;
        s_walk_body (job, id, rig.data, formats[f], &params, &body);
        s_request (broker, identity, job, FF_SERVICE_WALK, body.data, body.length);
        s_event_t *final = s_expect_final (broker, job);
        zframe_t *frame = s_final_frame (final, 2);
        ff_proto_walk_reply_t reply;
        ff_err_t err;
        FF_CHECK_MSG (ff_proto_walk_reply_decode (&reply, zframe_data (frame), zframe_size (frame),
                                                  NULL, &err)
                          == 0,
                      "%s", err.message);
        FF_CHECK_MSG (reply.ok, "%s", reply.failure.message);
        FF_CHECK_STR (reply.job, job);
        s_walk_in_process (grid, rig.data, &params, formats[f], &expected);
        FF_CHECK_INT (reply.output_length, expected.length);
        FF_CHECK (memcmp (reply.output, expected.data, expected.length) == 0);
        const char *held[] = {id};
        s_check_cached (final, held, 1, ff_grid_memory (grid));
        ff_proto_worker_report_t report;
        s_report (final, &report);
        FF_CHECK_STR (report.worker, worker_id (worker));
        FF_CHECK_INT (report.threads, 1);
        FF_CHECK_INT (report.cache_limit, 64 << 20);
        ff_proto_worker_report_free (&report);
        ff_proto_walk_reply_free (&reply);
        ff_buf_free (&body);
        ff_buf_free (&expected);
    }
    FF_CHECK_INT (stored->fetches, 1); //  one fetch, then the cache
    FF_CHECK_INT (broker->gets, 5);
    ff_buf_free (&rig);
    ff_grid_destroy (&grid);
    ff_terrain_destroy (&terrain);
    s_finish (&worker, &broker);
}

void
test_worker_query_batch_answers_each_query (void)
{
    s_broker_t *broker = s_broker_new ();
    ff_terrain_t *terrain = s_terrain (FF_GEN_PLANE, 4, 0.1);
    char id[FF_TERRAIN_ID_HEX];
    s_broker_store (broker, terrain, id);
    ff_grid_t *grid = s_grid (terrain);
    zframe_t *identity;
    worker_t *worker = s_worker_ready (broker, 1, 64 << 20, &identity);

    ff_query_t queries[6] = {
        s_snap (0.33, 2, -0.71),
        {.op = FF_QUERY_NEXT,
         .p = ff_v3 (0, 0, 0),
         .dir = ff_v3 (1, 0, 0.2),
         .length = 0.4,
         .options = {NAN, NAN}},
        {.op = FF_QUERY_NORMAL, .p = ff_v3 (1, 0.1, 1), .options = {NAN, NAN}},
        //  a step straight up on level ground: the engine's bad_request
        {.op = FF_QUERY_NEXT,
         .p = ff_v3 (0, 0, 0),
         .dir = ff_v3 (0, 1, 0),
         .length = 0.4,
         .options = {NAN, NAN}},
        //  from far above, nothing within reach: no_foothold
        {.op = FF_QUERY_NEXT,
         .p = ff_v3 (0, 1000, 0),
         .dir = ff_v3 (1, 0, 0),
         .length = 0.4,
         .options = {1, NAN}},
        s_snap (1e13, 0, 0), //  beyond the engine's coordinate range
    };
    ff_buf_t body;
    s_query_body ("batch-1", id, queries, 6, &body);
    s_request (broker, identity, "batch-1", FF_SERVICE_QUERY, body.data, body.length);
    s_event_t *final = s_expect_final (broker, "batch-1");
    zframe_t *frame = s_final_frame (final, 2);
    ff_proto_query_reply_t reply;
    ff_err_t err;
    FF_CHECK_MSG (
        ff_proto_query_reply_decode (&reply, zframe_data (frame), zframe_size (frame), NULL, &err)
            == 0,
        "%s", err.message);
    FF_CHECK (reply.ok);
    FF_CHECK_STR (reply.job, "batch-1");
    FF_CHECK_INT (reply.count, 6);
    for (int i = 0; i < 6; i++) {
        ff_hit_t hit;
        bool ok = ff_query_run (grid, &queries[i], &hit, &err) == 0;
        FF_CHECK_MSG (reply.answers[i].ok == ok, "answer %d", i);
        if (ok) {
            FF_CHECK_INT (reply.answers[i].hit.index, hit.index);
            FF_CHECK (reply.answers[i].hit.point.x == (float) hit.point.x);
            FF_CHECK (reply.answers[i].hit.point.y == (float) hit.point.y);
            FF_CHECK (reply.answers[i].hit.point.z == (float) hit.point.z);
            FF_CHECK (reply.answers[i].hit.normal.x == (float) hit.normal.x);
            FF_CHECK (reply.answers[i].hit.normal.y == (float) hit.normal.y);
            FF_CHECK (reply.answers[i].hit.normal.z == (float) hit.normal.z);
        } else {
            FF_CHECK_INT (reply.answers[i].failure.code, ff_proto_error_from_status (err.code));
            FF_CHECK_STR (reply.answers[i].failure.message, err.message);
        }
    }
    FF_CHECK (reply.answers[0].ok && reply.answers[1].ok && reply.answers[2].ok);
    FF_CHECK_INT (reply.answers[3].failure.code, FF_PROTO_BAD_REQUEST);
    FF_CHECK_INT (reply.answers[4].failure.code, FF_PROTO_NO_FOOTHOLD);
    FF_CHECK_INT (reply.answers[5].failure.code, FF_PROTO_BAD_REQUEST);
    ff_proto_query_reply_free (&reply);
    ff_buf_free (&body);
    ff_grid_destroy (&grid);
    ff_terrain_destroy (&terrain);
    s_finish (&worker, &broker);
}

void
test_worker_fetches_a_new_terrain_once_for_concurrent_jobs (void)
{
    s_broker_t *broker = s_broker_new ();
    ff_terrain_t *terrain = s_terrain (FF_GEN_PLANE, 6, 0.1);
    char id[FF_TERRAIN_ID_HEX];
    s_stored_t *stored = s_broker_store (broker, terrain, id);
    broker->chunk = stored->size / 3 + 1;
    broker->get_delay_ms = 2 * s_heartbeat (); //  so the other jobs arrive mid-fetch
    zframe_t *identities[3];
    worker_t *worker = s_worker_ready (broker, 3, 64 << 20, identities);
    ff_query_t query = s_snap (0.5, 1, 0.5);
    const char *jobs[] = {"together-0", "together-1", "together-2"};
    for (int i = 0; i < 3; i++) {
        ff_buf_t body;
        s_query_body (jobs[i], id, &query, 1, &body);
        s_request (broker, identities[i], jobs[i], FF_SERVICE_QUERY, body.data, body.length);
        ff_buf_free (&body);
    }
    for (int i = 0; i < 3; i++) {
        s_event_t *final = s_expect_final (broker, jobs[i]);
        FF_CHECK (final->identity && zframe_eq (final->identity, identities[i]));
        zframe_t *frame = s_final_frame (final, 2);
        ff_proto_query_reply_t reply;
        FF_CHECK (ff_proto_query_reply_decode (&reply, zframe_data (frame), zframe_size (frame),
                                               NULL, NULL)
                  == 0);
        FF_CHECK (reply.ok && reply.count == 1 && reply.answers[0].ok);
        ff_proto_query_reply_free (&reply);
    }
    FF_CHECK_INT (stored->fetches, 1);
    FF_CHECK_INT (broker->gets, 3);
    ff_terrain_destroy (&terrain);
    s_finish (&worker, &broker);
}

void
test_worker_fetch_asks_less_of_a_store_with_smaller_chunks (void)
{
    s_broker_t *broker = s_broker_new ();
    ff_terrain_t *terrain = s_terrain (FF_GEN_PLANE, 10, 0.05);
    char id[FF_TERRAIN_ID_HEX];
    s_stored_t *stored = s_broker_store (broker, terrain, id);
    broker->max_get = 300 * 1024; //  as a broker run with --max-chunk 300K
    FF_CHECK (stored->size > 2 * broker->max_get);
    zframe_t *identity;
    worker_t *worker = s_worker_ready (broker, 1, 64 << 20, &identity);
    s_expect_ok (s_snap_job (broker, identity, "small-chunks", id));
    //  4 MiB, 2 MiB, 1 MiB and 512 KiB refused; then 256 KiB chunks.
    FF_CHECK_INT (broker->refused_gets, 4);
    FF_CHECK_INT (broker->gets - broker->refused_gets,
                  (stored->size + 256 * 1024 - 1) / (256 * 1024));
    FF_CHECK_INT (stored->fetches, 1);
    //  A store that refuses even the smallest chunk is an error, not a loop.
    broker->max_get = 1024;
    ff_terrain_t *other = s_terrain (FF_GEN_PLANE, 2, 0.1);
    char other_id[FF_TERRAIN_ID_HEX];
    s_broker_store (broker, other, other_id);
    int refused = broker->refused_gets;
    FF_CHECK_CONTAINS (
        s_expect_error (s_snap_job (broker, identity, "tiny", other_id), FF_PROTO_TOO_LARGE),
        "--max-chunk");
    FF_CHECK_INT (broker->refused_gets - refused, 7); //  4 MiB down to 64 KiB
    ff_terrain_destroy (&other);
    ff_terrain_destroy (&terrain);
    s_finish (&worker, &broker);
}

void
test_worker_cache_evicts_least_recently_used (void)
{
    s_broker_t *broker = s_broker_new ();
    char ids[3][FF_TERRAIN_ID_HEX];
    size_t bytes[3];
    s_stored_t *stored[3];
    for (int i = 0; i < 3; i++) {
        ff_terrain_t *terrain = s_terrain (FF_GEN_PLANE, 3 + 0.2 * i, 0.1);
        stored[i] = s_broker_store (broker, terrain, ids[i]);
        ff_grid_t *grid = s_grid (terrain);
        bytes[i] = ff_grid_memory (grid);
        ff_grid_destroy (&grid);
        ff_terrain_destroy (&terrain);
    }
    //  Room for any two of them, never for three.
    size_t limit = bytes[1] + bytes[2];
    FF_CHECK (bytes[0] + bytes[1] + bytes[2] > limit);
    zframe_t *identity;
    worker_t *worker = s_worker_ready (broker, 1, limit, &identity);

    s_check_cached (s_snap_job (broker, identity, "a", ids[0]), (const char *[]){ids[0]}, 1,
                    bytes[0]);
    s_check_cached (s_snap_job (broker, identity, "b", ids[1]), (const char *[]){ids[1], ids[0]}, 2,
                    bytes[0] + bytes[1]);
    //  Touch the first: the second is now the least recently used...
    s_check_cached (s_snap_job (broker, identity, "a-again", ids[0]),
                    (const char *[]){ids[0], ids[1]}, 2, bytes[0] + bytes[1]);
    //  ...and the one the third pushes out.
    s_check_cached (s_snap_job (broker, identity, "c", ids[2]), (const char *[]){ids[2], ids[0]}, 2,
                    bytes[0] + bytes[2]);
    FF_CHECK_INT (stored[0]->fetches + stored[1]->fetches + stored[2]->fetches, 3);
    //  Asking for the second again fetches it again, and the first goes.
    s_check_cached (s_snap_job (broker, identity, "b-again", ids[1]),
                    (const char *[]){ids[1], ids[2]}, 2, bytes[1] + bytes[2]);
    FF_CHECK_INT (stored[1]->fetches, 2);
    FF_CHECK_INT (stored[0]->fetches, 1);
    s_finish (&worker, &broker);
}

void
test_worker_terrain_larger_than_cache_is_too_large (void)
{
    s_broker_t *broker = s_broker_new ();
    ff_terrain_t *small = s_terrain (FF_GEN_PLANE, 1, 0.1);
    ff_terrain_t *large = s_terrain (FF_GEN_PLANE, 6, 0.1);
    char small_id[FF_TERRAIN_ID_HEX], large_id[FF_TERRAIN_ID_HEX];
    s_broker_store (broker, small, small_id);
    s_stored_t *stored = s_broker_store (broker, large, large_id);
    broker->chunk = stored->size / 4 + 1;
    ff_grid_t *grid = s_grid (large);
    size_t floor = 28 * large->count, bytes = ff_grid_memory (grid);
    FF_CHECK (floor < bytes);
    ff_grid_destroy (&grid);
    //  Two caches: one the file's size already rules out (refused after one
    //  chunk, before the rest is fetched), one only the built grid exceeds.
    size_t limits[2] = {floor / 2, floor + (bytes - floor) / 2};
    for (int c = 0; c < 2; c++) {
        zframe_t *identity;
        worker_t *worker = s_worker_ready (broker, 1, limits[c], &identity);
        int gets = broker->gets;
        const char *message =
            s_expect_error (s_snap_job (broker, identity, "big", large_id), FF_PROTO_TOO_LARGE);
        FF_CHECK_CONTAINS (message, large_id);
        FF_CHECK_CONTAINS (message, c == 0 ? "needs at least" : "needs");
        FF_CHECK_CONTAINS (message, "MB, the cache holds");
        FF_CHECK_INT (broker->gets - gets, c == 0 ? 1 : 4);
        //  Still serving, and the small terrain fits.
        s_event_t *final = s_snap_job (broker, identity, "small", small_id);
        ff_proto_worker_report_t report;
        s_report (final, &report);
        FF_CHECK_INT (report.cached_count, 1);
        FF_CHECK_STR (report.cached[0], small_id);
        ff_proto_worker_report_free (&report);
        worker_destroy (&worker);
    }
    ff_terrain_destroy (&small);
    ff_terrain_destroy (&large);
    s_finish (NULL, &broker);
}

void
test_worker_unknown_terrain_is_an_error (void)
{
    s_broker_t *broker = s_broker_new ();
    zframe_t *identity;
    worker_t *worker = s_worker_ready (broker, 1, 1 << 20, &identity);
    const char *missing = "00112233445566778899aabbccddeeff00112233445566778899aabbccddeeff";
    s_event_t *final = s_snap_job (broker, identity, "lost", missing);
    FF_CHECK_CONTAINS (s_expect_error (final, FF_PROTO_UNKNOWN_TERRAIN), missing);
    char job[FF_JOB_ID_MAX];
    s_reply_job (final, job);
    FF_CHECK_STR (job, "lost");
    //  Not remembered: uploaded since, it is found.
    ff_terrain_t *terrain = s_terrain (FF_GEN_PLANE, 1, 0.1);
    char id[FF_TERRAIN_ID_HEX];
    s_broker_store (broker, terrain, id);
    s_expect_ok (s_snap_job (broker, identity, "found", id));
    ff_terrain_destroy (&terrain);
    s_finish (&worker, &broker);
}

//  A request body from msgpack written by hand: what the codec's encoders
//  would never write.
static void
s_map_header (ff_buf_t *body, size_t count, int version, const char *job)
{
    ff_buf_init (body, 0);
    ff_mp_write_map (body, count);
    ff_mp_write_str (body, "v");
    ff_mp_write_int (body, version);
    ff_mp_write_str (body, "job");
    ff_mp_write_str (body, job);
}

typedef struct
{
    const char *service;
    ff_buf_t body;
    ff_proto_error_t code;
    const char *names; //  what the message must name
    const char *job;   //  the job id the error must carry
} s_bad_t;

static int
s_bad_requests (s_bad_t *bad, const char *terrain, const char *rig)
{
    int n = 0;
    ff_walk_params_t params = ff_walk_params_default ();
    bad[n] = (s_bad_t){FF_SERVICE_WALK, {0}, FF_PROTO_BAD_REQUEST, "", ""};
    ff_buf_init (&bad[n].body, 0);
    ff_buf_puts (&bad[n++].body, "\xc1 this is not msgpack");

    bad[n] = (s_bad_t){FF_SERVICE_QUERY, {0}, FF_PROTO_UNSUPPORTED_VERSION, "v", "j-v2"};
    s_map_header (&bad[n++].body, 3, 2, "j-v2");
    ff_mp_write_str (&bad[n - 1].body, "terrain");
    ff_mp_write_str (&bad[n - 1].body, terrain);

    bad[n] = (s_bad_t){"footfall.nope", {0}, FF_PROTO_UNKNOWN_SERVICE, "footfall.nope", "j-svc"};
    s_map_header (&bad[n++].body, 2, 1, "j-svc");

    bad[n] = (s_bad_t){FF_SERVICE_QUERY, {0}, FF_PROTO_BAD_REQUEST, "terrain", "j-id"};
    ff_query_t query = s_snap (0, 0, 0);
    s_query_body ("j-id", "NOT-A-TERRAIN-ID", &query, 1, &bad[n++].body);

    //  A batch declaring four billion queries, with none behind it.
    bad[n] = (s_bad_t){FF_SERVICE_QUERY, {0}, FF_PROTO_TOO_LARGE, "queries", "j-count"};
    s_map_header (&bad[n].body, 4, 1, "j-count");
    ff_mp_write_str (&bad[n].body, "terrain");
    ff_mp_write_str (&bad[n].body, terrain);
    ff_mp_write_str (&bad[n].body, "queries");
    ff_mp_write_array (&bad[n++].body, 0xffffffffu);

    //  A body declaring four billion keys.
    bad[n] = (s_bad_t){FF_SERVICE_WALK, {0}, FF_PROTO_TOO_LARGE, "the body", ""};
    ff_buf_init (&bad[n].body, 0);
    ff_mp_write_map (&bad[n++].body, 0xffffffffu);

    bad[n] = (s_bad_t){FF_SERVICE_WALK, {0}, FF_PROTO_TOO_LARGE, "steps", "j-steps"};
    params.steps = 1000000000;
    s_walk_body ("j-steps", terrain, rig, FF_FORMAT_JSON, &params, &bad[n++].body);

    bad[n] = (s_bad_t){FF_SERVICE_WALK, {0}, FF_PROTO_BAD_REQUEST, "rig", "j-rig"};
    params = ff_walk_params_default ();
    s_walk_body ("j-rig", terrain, "{\"feet\": 7}", FF_FORMAT_JSON, &params, &bad[n++].body);

    bad[n] = (s_bad_t){FF_SERVICE_WALK, {0}, FF_PROTO_BAD_REQUEST, "fps", "j-fps"};
    params.fps = -3;
    s_walk_body ("j-fps", terrain, rig, FF_FORMAT_JSON, &params, &bad[n++].body);
    return n;
}

void
test_worker_malformed_requests_get_errors (void)
{
    s_broker_t *broker = s_broker_new ();
    ff_terrain_t *terrain = s_terrain (FF_GEN_PLANE, 3, 0.1);
    char id[FF_TERRAIN_ID_HEX];
    s_broker_store (broker, terrain, id);
    ff_buf_t rig;
    s_biped_json (&rig);
    zframe_t *identity;
    worker_t *worker = s_worker_ready (broker, 1, 64 << 20, &identity);

    s_bad_t bad[16];
    int count = s_bad_requests (bad, id, rig.data);
    for (int i = 0; i < count; i++) {
        char address[16];
        snprintf (address, sizeof address, "bad-%d", i);
        s_request (broker, identity, address, bad[i].service, bad[i].body.data, bad[i].body.length);
        s_event_t *final = s_expect_final (broker, address);
        FF_CHECK_CONTAINS (s_expect_error (final, bad[i].code), bad[i].names);
        char job[FF_JOB_ID_MAX];
        s_reply_job (final, job);
        FF_CHECK_STR (job, bad[i].job);
        ff_buf_free (&bad[i].body);
    }
    //  MDP framing that is wrong gets no reply (there is no one to send it
    //  to) and does not disturb the connection.
    zmsg_t *frames = zmsg_new ();
    zmsg_addstr (frames, "only-an-address");
    s_broker_send (broker, identity, FF_MDP_WORKER, FF_MDPW_REQUEST, &frames, 0);
    frames = zmsg_new ();
    zmsg_addstr (frames, "nonsense");
    s_broker_send (broker, identity, "MDPW99", FF_MDPW_REQUEST, &frames, 0);
    s_broker_send (broker, identity, FF_MDP_WORKER, 0x7f, NULL, 0);
    //  And it still serves.
    s_expect_ok (s_snap_job (broker, identity, "good", id));
    FF_CHECK_INT (s_pending (broker, FF_MDPW_FINAL), 0);
    FF_CHECK_INT (s_pending (broker, FF_MDPW_READY), 0);
    ff_buf_free (&rig);
    ff_terrain_destroy (&terrain);
    s_finish (&worker, &broker);
}

void
test_worker_heartbeats_during_a_slow_fetch (void)
{
    s_broker_t *broker = s_broker_new ();
    ff_terrain_t *terrain = s_terrain (FF_GEN_PLANE, 4, 0.1);
    char id[FF_TERRAIN_ID_HEX];
    s_stored_t *stored = s_broker_store (broker, terrain, id);
    broker->chunk = stored->size / 2 + 1;
    //  Each of the two chunks takes longer than the broker's whole liveness
    //  window: a worker that did not heartbeat meanwhile would be dead.
    broker->get_delay_ms = s_heartbeat () * S_LIVENESS * 3 / 2;
    zframe_t *identity;
    worker_t *worker = s_worker_ready (broker, 1, 64 << 20, &identity);
    s_peer_t *peer = s_peer (broker, identity);
    FF_CHECK (peer);
    int64_t start = zclock_mono ();
    peer->max_gap = 0;
    int heartbeats = peer->heartbeats;
    s_event_t *final = s_snap_job (broker, identity, "slow", id);
    int64_t took = zclock_mono () - start;
    s_expect_ok (final);
    FF_CHECK (took >= 2 * broker->get_delay_ms);
    FF_CHECK_MSG (peer->max_gap < s_heartbeat () * S_LIVENESS,
                  "silent for %lld ms during the fetch", (long long) peer->max_gap);
    FF_CHECK (peer->heartbeats - heartbeats >= (int) (took / s_heartbeat ()) / 2);
    FF_CHECK_INT (s_pending (broker, FF_MDPW_READY), 0); //  it never reconnected
    ff_terrain_destroy (&terrain);
    s_finish (&worker, &broker);
}

void
test_worker_reconnects_when_the_broker_is_silent (void)
{
    s_broker_t *broker = s_broker_new ();
    zframe_t *identities[2];
    worker_t *worker = s_worker_ready (broker, 2, 1 << 20, identities);
    s_pump (broker, 2 * s_heartbeat ());
    FF_CHECK_INT (s_pending (broker, FF_MDPW_READY), 0);
    broker->heartbeats = false; //  play dead
    int64_t start = zclock_mono ();
    for (int i = 0; i < 2; i++) {
        s_event_t *ready = s_expect (broker, FF_MDPW_READY);
        FF_CHECK (!zframe_eq (ready->identity, identities[0]));
        FF_CHECK (!zframe_eq (ready->identity, identities[1]));
    }
    //  The worker counts its liveness from the last heartbeat it heard,
    //  which may have come up to an interval before `start`.
    FF_CHECK (zclock_mono () - start >= (s_heartbeat () * (S_LIVENESS - 1)) * 9 / 10);
    //  The new connections work.
    broker->heartbeats = true;
    ff_terrain_t *terrain = s_terrain (FF_GEN_PLANE, 1, 0.1);
    char id[FF_TERRAIN_ID_HEX];
    s_broker_store (broker, terrain, id);
    s_event_t *ready = &broker->events[broker->event_count - 1];
    s_expect_ok (s_snap_job (broker, ready->identity, "after", id));
    ff_terrain_destroy (&terrain);
    s_finish (&worker, &broker);
}

void
test_worker_reconnects_on_disconnect_and_drops_stale_results (void)
{
    s_broker_t *broker = s_broker_new ();
    zframe_t *identity;
    worker_t *worker = s_worker_ready (broker, 1, 64 << 20, &identity);
    //  An idle connection told DISCONNECT comes back with a new READY.
    s_forget_peer (broker, identity);
    s_broker_send (broker, identity, FF_MDP_WORKER, FF_MDPW_DISCONNECT, NULL, 0);
    s_event_t *ready = s_expect (broker, FF_MDPW_READY);
    FF_CHECK (!zframe_eq (ready->identity, identity));
    identity = ready->identity;

    //  A busy one drops the result of the job it had (the broker requeued
    //  it), and says READY again only once it is free to take work.
    ff_terrain_t *terrain = s_terrain (FF_GEN_PLANE, 3, 0.1);
    char id[FF_TERRAIN_ID_HEX];
    s_broker_store (broker, terrain, id);
    broker->get_delay_ms = 3 * s_heartbeat ();
    ff_query_t query = s_snap (0, 0, 0);
    ff_buf_t body;
    s_query_body ("stale", id, &query, 1, &body);
    s_request (broker, identity, "stale", FF_SERVICE_QUERY, body.data, body.length);
    ff_buf_free (&body);
    s_expect_gets (broker, 1); //  the job has started: its fetch is waiting
    s_forget_peer (broker, identity);
    s_broker_send (broker, identity, FF_MDP_WORKER, FF_MDPW_DISCONNECT, NULL, 0);
    ready = s_expect (broker, FF_MDPW_READY);
    FF_CHECK (!zframe_eq (ready->identity, identity));
    FF_CHECK_INT (s_pending (broker, FF_MDPW_FINAL), 0);
    FF_CHECK_INT (broker->delayed_count, 0); //  the fetch had finished first
    //  The grid it built is kept, and the new connection serves from it.
    s_event_t *final = s_snap_job (broker, ready->identity, "fresh", id);
    const char *held[] = {id};
    ff_grid_t *grid = s_grid (terrain);
    s_check_cached (final, held, 1, ff_grid_memory (grid));
    FF_CHECK_INT (broker->terrains[0].fetches, 1);
    ff_grid_destroy (&grid);
    ff_terrain_destroy (&terrain);
    s_finish (&worker, &broker);
}

void
test_worker_destroy_sends_disconnect (void)
{
    s_broker_t *broker = s_broker_new ();
    zframe_t *identities[3];
    worker_t *worker = s_worker_ready (broker, 3, 1 << 20, identities);
    s_pump (broker, s_heartbeat ());
    worker_destroy (&worker);
    FF_CHECK (!worker);
    for (int i = 0; i < 3; i++) {
        s_event_t *disconnect = s_expect (broker, FF_MDPW_DISCONNECT);
        bool known = false;
        for (int j = 0; j < 3; j++)
            known = known || zframe_eq (disconnect->identity, identities[j]);
        FF_CHECK (known);
    }
    FF_CHECK_INT (broker->peer_count, 0);
    worker_destroy (&worker); //  twice is safe
    s_finish (NULL, &broker);
}

void
test_worker_heartbeats_during_a_job_after_reconnecting (void)
{
    s_broker_t *broker = s_broker_new ();
    zframe_t *identity;
    worker_t *worker = s_worker_ready (broker, 1, 64 << 20, &identity);
    ff_terrain_t *first = s_terrain (FF_GEN_PLANE, 3, 0.1);
    ff_terrain_t *second = s_terrain (FF_GEN_PLANE, 4, 0.1);
    char first_id[FF_TERRAIN_ID_HEX], second_id[FF_TERRAIN_ID_HEX];
    s_broker_store (broker, first, first_id);
    s_stored_t *stored = s_broker_store (broker, second, second_id);

    //  The broker drops the connection while its job runs (a restart).
    broker->get_delay_ms = 3 * s_heartbeat ();
    ff_query_t query = s_snap (0, 0, 0);
    ff_buf_t body;
    s_query_body ("dropped", first_id, &query, 1, &body);
    s_request (broker, identity, "dropped", FF_SERVICE_QUERY, body.data, body.length);
    ff_buf_free (&body);
    s_expect_gets (broker, 1);
    s_forget_peer (broker, identity);
    s_broker_send (broker, identity, FF_MDP_WORKER, FF_MDPW_DISCONNECT, NULL, 0);
    s_event_t *ready = s_expect (broker, FF_MDPW_READY);

    //  A job on the new connection that outlasts the liveness window twice
    //  over still has its heartbeats.
    broker->chunk = stored->size / 2 + 1;
    broker->get_delay_ms = s_heartbeat () * S_LIVENESS * 3 / 2;
    s_peer_t *peer = s_peer (broker, ready->identity);
    FF_CHECK (peer);
    peer->max_gap = 0;
    int64_t start = zclock_mono ();
    s_event_t *final = s_snap_job (broker, ready->identity, "long", second_id);
    s_expect_ok (final);
    FF_CHECK (zclock_mono () - start >= 2 * broker->get_delay_ms);
    FF_CHECK_MSG (peer->max_gap < s_heartbeat () * S_LIVENESS, "silent for %lld ms during the job",
                  (long long) peer->max_gap);
    FF_CHECK_INT (s_pending (broker, FF_MDPW_READY), 0); //  it never reconnected
    FF_CHECK_INT (s_pending (broker, FF_MDPW_FINAL), 0); //  the dropped job's result was dropped
    ff_terrain_destroy (&first);
    ff_terrain_destroy (&second);
    s_finish (&worker, &broker);
}

static void *
s_destroy_worker (void *arg)
{
    worker_destroy ((worker_t **) arg);
    return NULL;
}

void
test_worker_stopped_during_a_job_says_disconnect_and_no_final (void)
{
    s_broker_t *broker = s_broker_new ();
    zframe_t *identity;
    worker_t *worker = s_worker_ready (broker, 1, 64 << 20, &identity);
    ff_terrain_t *terrain = s_terrain (FF_GEN_PLANE, 3, 0.1);
    char id[FF_TERRAIN_ID_HEX];
    s_broker_store (broker, terrain, id);
    broker->get_delay_ms = S_WAIT_MS; //  the fetch would wait past every deadline here
    ff_query_t query = s_snap (0, 0, 0);
    ff_buf_t body;
    s_query_body ("cut", id, &query, 1, &body);
    s_request (broker, identity, "cut", FF_SERVICE_QUERY, body.data, body.length);
    ff_buf_free (&body);
    s_expect_gets (broker, 1); //  the job is waiting on its fetch
    //  worker_destroy waits for the job, so another thread calls it while
    //  this one plays the broker.
    pthread_t destroyer;
    FF_CHECK (pthread_create (&destroyer, NULL, s_destroy_worker, &worker) == 0);
    s_event_t *disconnect = s_expect (broker, FF_MDPW_DISCONNECT);
    FF_CHECK (zframe_eq (disconnect->identity, identity));
    FF_CHECK (pthread_join (destroyer, NULL) == 0);
    FF_CHECK (!worker);
    s_pump (broker, 2 * s_heartbeat ());
    //  The job the stop cut short is the broker's to requeue: no FINAL for
    //  it (a shutting_down error would reach the client).
    FF_CHECK_INT (s_pending (broker, FF_MDPW_FINAL), 0);
    ff_terrain_destroy (&terrain);
    s_finish (NULL, &broker);
}

//  -------------------------------------------------------------------------
//  The cache alone, with a loader that builds planes and counts its calls

typedef struct
{
    atomic_int loads;
    atomic_int fail_next; //  the next load fails (unknown_terrain)
} s_loader_t;

static ff_grid_t *
s_load_plane (void *arg, const char *id, ff_proto_failure_t *failure)
{
    s_loader_t *loader = arg;
    atomic_fetch_add (&loader->loads, 1);
    if (atomic_exchange (&loader->fail_next, 0)) {
        failure->code = FF_PROTO_UNKNOWN_TERRAIN;
        snprintf (failure->message, sizeof failure->message, "no %s", id);
        return NULL;
    }
    ff_terrain_t *terrain = s_terrain (FF_GEN_PLANE, 1 + (id[0] - 'a') * 0.1, 0.1);
    return ff_grid_new (&terrain, NULL, NULL);
}

static const char *
s_fake_id (char letter)
{
    static _Thread_local char ids[4][FF_TERRAIN_ID_HEX];
    static _Thread_local int next;
    char *id = ids[next++ % 4];
    memset (id, letter, FF_TERRAIN_ID_HEX - 1);
    id[FF_TERRAIN_ID_HEX - 1] = 0;
    return id;
}

typedef struct
{
    worker_cache_t *cache;
    const ff_grid_t *grid;
} s_acquirer_t;

static void *
s_acquire_thread (void *arg)
{
    s_acquirer_t *self = arg;
    ff_proto_failure_t failure;
    self->grid = worker_cache_acquire (self->cache, s_fake_id ('a'), &failure);
    return NULL;
}

void
test_worker_cache_shares_counts_and_sheds (void)
{
    s_loader_t loader = {0};
    worker_cache_hooks_t hooks = {.load = s_load_plane, .arg = &loader};
    ff_terrain_t *probe = s_terrain (FF_GEN_PLANE, 1, 0.1);
    ff_grid_t *grid = ff_grid_new (&probe, NULL, NULL);
    size_t one = ff_grid_memory (grid);
    ff_grid_destroy (&grid);
    worker_cache_t *cache = worker_cache_new (one + one / 2, &hooks);

    //  Eight threads at once on one terrain: one load, one grid for all.
    s_acquirer_t acquirers[8];
    pthread_t threads[8];
    for (int i = 0; i < 8; i++) {
        acquirers[i] = (s_acquirer_t){cache, NULL};
        FF_CHECK (pthread_create (&threads[i], NULL, s_acquire_thread, &acquirers[i]) == 0);
    }
    for (int i = 0; i < 8; i++)
        pthread_join (threads[i], NULL);
    FF_CHECK_INT (atomic_load (&loader.loads), 1);
    for (int i = 0; i < 8; i++)
        FF_CHECK (acquirers[i].grid && acquirers[i].grid == acquirers[0].grid);

    //  A held grid is never freed: a second grid takes the cache over its
    //  limit until the first is let go, and then the first goes.
    ff_proto_failure_t failure;
    const ff_grid_t *b = worker_cache_acquire (cache, s_fake_id ('b'), &failure);
    FF_CHECK (b);
    char (*ids)[FF_TERRAIN_ID_HEX] = NULL;
    size_t count = 0;
    uint64_t bytes = 0;
    FF_CHECK (worker_cache_held (cache, 10, &ids, &count, &bytes) == 0);
    FF_CHECK_INT (count, 2);
    FF_CHECK_STR (ids[0], s_fake_id ('b'));
    FF_CHECK (bytes > worker_cache_limit (cache));
    free (ids);
    for (int i = 0; i < 8; i++)
        worker_cache_release (cache, acquirers[i].grid);
    FF_CHECK (worker_cache_held (cache, 10, &ids, &count, &bytes) == 0);
    FF_CHECK_INT (count, 1);
    FF_CHECK_STR (ids[0], s_fake_id ('b'));
    FF_CHECK (bytes <= worker_cache_limit (cache));
    free (ids);
    worker_cache_release (cache, b);

    //  A failed load is the failure of that job, and not remembered.
    atomic_store (&loader.fail_next, 1);
    FF_CHECK (!worker_cache_acquire (cache, s_fake_id ('c'), &failure));
    FF_CHECK_INT (failure.code, FF_PROTO_UNKNOWN_TERRAIN);
    const ff_grid_t *c = worker_cache_acquire (cache, s_fake_id ('c'), &failure);
    FF_CHECK (c);
    FF_CHECK_INT (atomic_load (&loader.loads), 4);
    FF_CHECK_INT (worker_cache_loads (cache), 4);
    worker_cache_release (cache, c);

    //  A grid larger than the whole cache is refused without evicting.
    worker_cache_t *tiny = worker_cache_new (one / 2, &hooks);
    FF_CHECK (!worker_cache_acquire (tiny, s_fake_id ('a'), &failure));
    FF_CHECK_INT (failure.code, FF_PROTO_TOO_LARGE);
    FF_CHECK_CONTAINS (failure.message, "the cache holds");
    worker_cache_destroy (&tiny);
    worker_cache_destroy (&cache);
    worker_cache_destroy (&cache);
}
