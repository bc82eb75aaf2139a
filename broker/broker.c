/*  broker.c - the broker actor: start, the poll loop, ticks, the pipe's
    commands, and the drain that ends it. */
#include "broker_internal.h"
#include "broker_log.h"
#include "broker_status.h"

#include "ff_version.h"

#include <errno.h>
#include <poll.h>
#include <string.h>

//  Per-peer queue bounds on the ROUTER, in messages. Replies to a client
//  that reads slowly wait here until it reads (or the peer vanishes); a
//  send past the bound fails at once (EAGAIN) rather than blocking.
#define S_SEND_HWM 10000
#define S_RECEIVE_HWM 1000
//  How long the DISCONNECTs of a drain may take to leave after the end.
#define S_LINGER_MS 1000
//  Messages handled between two looks at the clock and the pipe.
#define S_BURST 256
//  The most --max-queries may be.
#define S_MAX_QUERIES 10000000

_Static_assert(sizeof ((broker_config_t *) 0)->http == BROKER_HTTP_ADDRESS_MAX,
               "broker_config_t.http holds an --http value");

void
broker_config_defaults (broker_config_t *config)
{
    memset (config, 0, sizeof *config);
    ff_proto_limits_t limits = ff_proto_limits_default ();
    broker_jobs_config_t jobs = broker_jobs_config_default ();
    broker_store_config_t store = broker_store_config_default ();
    snprintf (config->endpoint, sizeof config->endpoint, "%s", BROKER_DEFAULT_ENDPOINT);
    config->heartbeat_ms = FF_HEARTBEAT_INTERVAL_MS;
    config->liveness = FF_HEARTBEAT_LIVENESS;
    config->max_queue = jobs.max_queue;
    config->max_per_client = jobs.max_per_client;
    config->max_message = limits.max_message;
    config->max_chunk = limits.max_chunk;
    config->max_points = store.max_points;
    config->store_limit = store.limit;
    config->drain_timeout_ms = 30000;
    config->results_cache = jobs.max_results;
    config->max_queue_bytes = jobs.max_queue_bytes;
    config->max_workers = 4096;
    config->max_unsent = (uint64_t) 64 << 20;
    config->max_unsent_total = (uint64_t) 1 << 30;
    config->upload_timeout_ms = store.upload_timeout_ms;
    config->max_steps = limits.max_steps;
    config->max_queries = limits.max_queries;
}

int
broker_config_check (const broker_config_t *config, char *error, size_t error_size)
{
    const char *why = NULL;
    if (!config->endpoint[0])
        why = "--bind: an endpoint is needed";
    else if (!config->data_dir[0])
        why = "--data: a directory is needed";
    else if (config->heartbeat_ms < 10 || config->heartbeat_ms > 3600000)
        why = "--heartbeat: from 10 to 3600000 ms";
    else if (config->liveness < 1 || config->liveness > 1000)
        why = "--liveness: from 1 to 1000 intervals";
    else if (config->max_queue < 1 || config->max_per_client < 1)
        why = "--max-queue, --max-per-client: at least 1";
    else if (config->max_message < 1024 || config->max_message > ((size_t) 1 << 40))
        why = "--max-message: from 1024 bytes to 1 TiB";
    else if (config->max_chunk < 1 || config->max_chunk >= config->max_message
             || config->max_message - config->max_chunk < 4096)
        why = "--max-chunk: at least 1, and 4 KiB less than --max-message";
    else if (config->max_points < 1)
        why = "--max-points: at least 1";
    else if (config->drain_timeout_ms < 0)
        why = "--drain-timeout: 0 or more ms";
    else if (config->max_workers < 1)
        why = "--max-workers: at least 1";
    else if (config->max_unsent < config->max_chunk + 4096
             || config->max_unsent_total < config->max_unsent)
        why = "--max-unsent: at least --max-chunk and 4 KiB; --max-unsent-total: at least "
              "--max-unsent";
    else if (config->upload_timeout_ms < 1)
        why = "the upload timeout: at least 1 ms";
    else if (config->max_steps < 1 || config->max_steps > FF_WALK_MAX_STEPS)
        why = "--max-steps: from 1 to 100000 (the engine's limit)";
    else if (config->max_queries < 1 || config->max_queries > S_MAX_QUERIES)
        why = "--max-queries: from 1 to 10000000";
    if (why) {
        snprintf (error, error_size, "%s", why);
        return -1;
    }
    if (config->http[0] && broker_http_address_check (config->http, NULL, error, error_size))
        return -1;
    return broker_curve_check (config, NULL, error, error_size);
}

//  -------------------------------------------------------------------------
//  Start and stop

static void s_broker_destroy (broker_t **self_p);

//  Bind the ROUTER with the options that keep a vanished or hostile peer
//  from blocking or bloating the broker.
static int
s_bind (broker_t *self, char *error, size_t error_size)
{
    self->router = zsock_new (ZMQ_ROUTER);
    if (!self->router) {
        snprintf (error, error_size, "cannot make a ROUTER socket");
        return -1;
    }
    zsock_set_router_mandatory (self->router, 1);
    zsock_set_sndtimeo (self->router, 0);
    zsock_set_sndhwm (self->router, S_SEND_HWM);
    zsock_set_rcvhwm (self->router, S_RECEIVE_HWM);
    zsock_set_linger (self->router, S_LINGER_MS);
    int64_t max_message = (int64_t) self->config.max_message;
    zmq_setsockopt (zsock_resolve (self->router), ZMQ_MAXMSGSIZE, &max_message, sizeof max_message);
    if (self->config.curve && broker_curve_setup (self, error, error_size))
        return -1;
    if (zsock_bind (self->router, "%s", self->config.endpoint) < 0) {
        snprintf (error, error_size, "--bind %s: %s", self->config.endpoint,
                  zmq_strerror (zmq_errno ()));
        return -1;
    }
    char *endpoint = zsock_last_endpoint (self->router);
    snprintf (self->endpoint, sizeof self->endpoint, "%s",
              endpoint ? endpoint : self->config.endpoint);
    free (endpoint);
    if (!self->config.curve && !broker_endpoint_is_local (self->endpoint))
        broker_log ("warning: --bind %s is reachable from other hosts, and without --curve its "
                    "traffic is neither encrypted nor authenticated: use --curve "
                    "(docs/security.md)",
                    self->config.endpoint);
    return 0;
}

//  --http: start the dashboard, warning when it is reachable from other
//  hosts (it has no authentication). 0, or -1 with error.
static int
s_http_start (broker_t *self, char *error, size_t error_size)
{
    if (!self->config.http[0])
        return 0;
    self->http = broker_http_new (self->config.http, error, error_size);
    if (!self->http)
        return -1;
    if (!broker_http_is_local (self->http))
        broker_log ("warning: --http %s is reachable from other hosts, and the dashboard has no "
                    "authentication: anyone who reaches it reads the farm's status (workers, "
                    "clients, terrain ids); bind it to loopback (docs/broker.md)",
                    self->config.http);
    return 0;
}

//  The broker's state from a checked configuration: the store opened and
//  indexed, the tables made, the ROUTER bound. NULL with error saying why.
static broker_t *
s_broker_new (const broker_config_t *config, char *error, size_t error_size)
{
    if (broker_config_check (config, error, error_size))
        return NULL;
    broker_t *self = calloc (1, sizeof *self);
    if (!self) {
        snprintf (error, error_size, "out of memory");
        return NULL;
    }
    self->config = *config;
    self->limits = ff_proto_limits_default ();
    self->limits.max_message = config->max_message;
    self->limits.max_chunk = config->max_chunk;
    self->limits.max_steps = config->max_steps;
    self->limits.max_queries = config->max_queries;

    broker_store_config_t store = broker_store_config_default ();
    store.limit = config->store_limit;
    store.max_points = config->max_points;
    store.max_chunk = config->max_chunk;
    store.upload_timeout_ms = config->upload_timeout_ms;
    store.verbose = config->verbose;
    ff_err_t err;
    ff_err_clear (&err);
    self->store = broker_store_new (config->data_dir, &store, &err);
    if (!self->store) {
        snprintf (error, error_size, "--data %.200s: %.280s", config->data_dir, err.message);
        s_broker_destroy (&self);
        return NULL;
    }
    broker_jobs_config_t jobs = {config->max_queue, config->max_per_client, config->max_queue_bytes,
                                 64, config->results_cache};
    self->jobs = broker_jobs_new (&jobs);
    self->workers = broker_workers_new (config->max_workers);
    self->unsent = broker_unsent_new ();
    if (!self->jobs || !self->workers || !self->unsent) {
        snprintf (error, error_size, "out of memory");
        s_broker_destroy (&self);
        return NULL;
    }
    if (s_bind (self, error, error_size) || s_http_start (self, error, error_size)) {
        s_broker_destroy (&self);
        return NULL;
    }
    self->started = zclock_mono ();
    self->next_publish = self->started;
    self->next_tick = self->started + config->heartbeat_ms;
    return self;
}

static void
s_broker_destroy (broker_t **self_p)
{
    if (self_p && *self_p) {
        broker_t *self = *self_p;
        broker_http_destroy (&self->http); //  first: its thread ends before anything else does
        broker_curve_stop (self);
        zsock_destroy (&self->router);
        zactor_destroy (&self->zap); //  after the ROUTER, never left without it
        broker_workers_destroy (&self->workers);
        broker_jobs_destroy (&self->jobs);
        broker_store_destroy (&self->store);
        broker_unsent_destroy (&self->unsent); //  after the ROUTER: its queued replies are freed
        free (self);
        *self_p = NULL;
    }
}

//  -------------------------------------------------------------------------
//  The status, for clients and for the dashboard

int
broker_status_reply (broker_t *self, ff_buf_t *out)
{
    broker_status_source_t source = {
        .endpoint = self->endpoint,
        .uptime_s = (double) (zclock_mono () - self->started) / 1000.0,
        .shutting_down = self->draining,
        .cache_hits = self->cache_hits,
        .cache_misses = self->cache_misses,
        .unsent_bytes = broker_unsent_total (self->unsent),
        .jobs = self->jobs,
        .workers = self->workers,
        .store = self->store,
    };
    ff_buf_init (out, self->config.max_message);
    return broker_status_encode (&source, out);
}

//  Hand the dashboard the status as it is now. A status that does not fit
//  (or no memory) leaves the dashboard its previous one, with a log line
//  when that starts and when it ends. The next publication is due in
//  BROKER_HTTP_PUBLISH_MS, or in ten times what this one took when that is
//  longer: a farm whose status is large spends at most a tenth of its
//  loop on the dashboard.
static void
s_publish (broker_t *self, int64_t now)
{
    int64_t start = zclock_usecs ();
    ff_buf_t out;
    bool failed =
        broker_status_reply (self, &out) || broker_http_publish (self->http, out.data, out.length);
    ff_buf_free (&out);
    if (failed != self->publish_failed)
        broker_log (failed ? "dashboard: the status could not be published (larger than "
                             "--max-message, or out of memory): it shows the last one until it can"
                           : "dashboard: the status is published again");
    self->publish_failed = failed;
    int64_t took_ms = (zclock_usecs () - start) / 1000;
    self->next_publish =
        now + (10 * took_ms > BROKER_HTTP_PUBLISH_MS ? 10 * took_ms : BROKER_HTTP_PUBLISH_MS);
}

//  -------------------------------------------------------------------------
//  Draining

static size_t
s_running (broker_t *self)
{
    broker_jobs_stats_t stats;
    broker_jobs_stats (self->jobs, &stats);
    return stats.running;
}

//  $TERM: take no more work. Queued jobs will not run: their waiters are
//  told at once, so they can retry elsewhere; running jobs may finish.
static void
s_begin_drain (broker_t *self)
{
    self->draining = true;
    self->drain_deadline = zclock_mono () + self->config.drain_timeout_ms;
    size_t queued = 0;
    broker_job_t *job;
    while ((job = broker_jobs_next (self->jobs))) {
        broker_fail_waiters (self, job, FF_PROTO_SHUTTING_DOWN,
                             "the broker is stopping: retry on another, or later");
        broker_jobs_abandon (self->jobs, &job);
        queued++;
    }
    broker_log ("stopping: %zu jobs running may finish (at most %d ms), %zu queued refused",
                s_running (self), self->config.drain_timeout_ms, queued);
}

//  The end of a drain: what still runs is answered shutting_down, every
//  worker gets DISCONNECT.
static void
s_end_drain (broker_t *self)
{
    size_t running = s_running (self), workers = broker_workers_count (self->workers);
    broker_disconnect_all (self);
    broker_log ("stopped: %zu workers disconnected, %zu jobs cut short", workers, running);
}

//  -------------------------------------------------------------------------
//  The loop

//  One message from the ROUTER: routing id, then a client's or a worker's
//  MDP frames. Anything else is dropped with a log line.
static void
s_router_message (broker_t *self, broker_msg_t *msg)
{
    zframe_t *from = zframe_new (broker_msg_data (msg, 0), broker_msg_size (msg, 0));
    if (!from)
        return;
    if (msg->total >= 2 && broker_msg_is (msg, 1, FF_MDP_CLIENT))
        broker_client_message (self, from, msg);
    else if (msg->total >= 2 && broker_msg_is (msg, 1, FF_MDP_WORKER))
        broker_worker_message (self, from, msg);
    else
        broker_note (self, from, "message dropped: no MDPC02 or MDPW02 header");
    zframe_destroy (&from);
}

//  Read and handle what the ROUTER holds, at most S_BURST messages. 1 when
//  it may hold more (the burst ran out, or a signal cut a read short), 0
//  when a read came up empty, -1 when the socket failed (the context is
//  gone).
static int
s_router_burst (broker_t *self)
{
    broker_msg_t msg;
    for (int i = 0; i < S_BURST; i++) {
        if (broker_msg_recv (&msg, self->router) != 0)
            return errno == EAGAIN ? 0 : errno == EINTR ? 1 : -1;
        s_router_message (self, &msg);
        broker_msg_close (&msg);
    }
    return 1;
}

//  A command on the pipe. Returns true for $TERM.
static bool
s_pipe_command (broker_t *self, zsock_t *pipe)
{
    zmsg_t *msg = zmsg_recv (pipe);
    char *command = msg ? zmsg_popstr (msg) : NULL;
    bool term = !msg || (command && streq (command, "$TERM"));
    if (command && streq (command, "ENDPOINT"))
        zstr_send (pipe, self->endpoint);
    else if (command && streq (command, "HTTP_PORT"))
        zstr_sendf (pipe, "%u", self->http ? (unsigned) broker_http_port (self->http) : 0u);
    else if (command && streq (command, "PORT")) {
        const char *colon = strrchr (self->endpoint, ':');
        zstr_send (pipe, colon && strncmp (self->endpoint, "tcp://", 6) == 0 ? colon + 1 : "0");
    } else if (!term)
        broker_log ("unknown actor command '%.40s'", command ? command : "");
    zstr_free (&command);
    zmsg_destroy (&msg);
    return term;
}

static void
s_tick (broker_t *self, int64_t now)
{
    broker_tick_workers (self, now);
    broker_store_expire (self->store, now);
    broker_unsent_sweep (self->unsent);
    self->next_tick = now + self->config.heartbeat_ms;
}

//  The commands waiting on the pipe, until a look at it (ZMQ_EVENTS) finds
//  none, or $TERM. 0, or -1 when the pipe failed (the context is gone).
static int
s_pipe_commands (broker_t *self, zsock_t *pipe)
{
    while (!self->draining) {
        int events = 0;
        size_t size = sizeof events;
        if (zmq_getsockopt (zsock_resolve (pipe), ZMQ_EVENTS, &events, &size))
            return -1;
        if (!(events & ZMQ_POLLIN))
            break;
        if (s_pipe_command (self, pipe))
            s_begin_drain (self);
    }
    return 0;
}

//  The poll loop: ROUTER traffic, the pipe's commands and the heartbeat
//  tick, until a drain ends (no job running, or its deadline passed) or the
//  context goes. The poll never waits past the next tick or the deadline.
//
//  It waits with poll(2) on the sockets' ZMQ_FD descriptors, not with
//  zmq_poll, which asks every socket for ZMQ_EVENTS once before it waits
//  and again after, whether or not it has anything: a system call or two a
//  socket each time, measured as a third of the broker's calls a job. What
//  keeps it correct (zmq_getsockopt(3), ZMQ_FD): a socket's descriptor
//  signals only what changed since the socket was last used, so before each
//  wait every socket was last used by a look that found nothing: a receive
//  that failed (the ROUTER, read last, after the tick's sends) or a
//  ZMQ_EVENTS without ZMQ_POLLIN (the pipe).
static void
s_run (broker_t *self, zsock_t *pipe)
{
    int router_more = 1;   //  unknown at the start: look
    bool pipe_more = true; //  likewise
    while (true) {
        int64_t now = zclock_mono ();
        if (self->draining && (s_running (self) == 0 || now >= self->drain_deadline))
            break;
        int64_t wait = self->next_tick - now;
        if (self->http && self->next_publish - now < wait)
            wait = self->next_publish - now;
        if (self->draining && self->drain_deadline - now < wait)
            wait = self->drain_deadline - now;
        if (router_more || pipe_more)
            wait = 0;
        //  After $TERM nothing more comes on the pipe: only the ROUTER.
        struct pollfd fds[] = {
            {.fd = zsock_fd (self->router), .events = POLLIN},
            {.fd = zsock_fd (pipe), .events = POLLIN},
        };
        int rc = poll (fds, self->draining ? 1 : 2, wait > 0 ? (int) wait : 0);
        if (rc < 0 && errno != EINTR) {
            broker_log ("poll failed: %s", strerror (errno));
            break;
        }
        bool look = pipe_more || (rc > 0 && !self->draining && (fds[1].revents & POLLIN));
        if (look && s_pipe_commands (self, pipe)) {
            broker_log ("the pipe failed: %s", zmq_strerror (zmq_errno ()));
            break;
        }
        pipe_more = false;
        now = zclock_mono ();
        if (now >= self->next_tick)
            s_tick (self, now);
        if (self->http && now >= self->next_publish)
            s_publish (self, now);
        router_more = s_router_burst (self);
        if (router_more < 0) {
            broker_log ("the ROUTER failed: %s", zmq_strerror (zmq_errno ()));
            break;
        }
    }
    s_end_drain (self);
}

//  A broker that could not start: answer every command with the reason
//  until $TERM.
static void
s_refuse (zsock_t *pipe, const char *reason)
{
    while (true) {
        zmsg_t *msg = zmsg_recv (pipe);
        char *command = msg ? zmsg_popstr (msg) : NULL;
        bool term = !msg || (command && streq (command, "$TERM"));
        if (!term)
            zstr_sendf (pipe, "!%s", reason);
        zstr_free (&command);
        zmsg_destroy (&msg);
        if (term)
            return;
    }
}

void
broker_actor (zsock_t *pipe, void *args)
{
    char error[512] = "";
    broker_t *self = s_broker_new (args, error, sizeof error);
    zsock_signal (pipe, 0);
    if (!self) {
        broker_log ("cannot start: %s", error);
        s_refuse (pipe, error);
        return;
    }
    broker_log ("footfall-broker %s on %s, store %s (%zu terrains, %llu bytes)", FF_VERSION,
                self->endpoint, self->config.data_dir, broker_store_count (self->store),
                (unsigned long long) broker_store_bytes (self->store));
    if (self->http)
        broker_log ("dashboard on %s (/status, /metrics)", broker_http_url (self->http));
    s_run (self, pipe);
    s_broker_destroy (&self);
}

zactor_t *
broker_start (const broker_config_t *config, char *error, size_t error_size)
{
    zactor_t *actor = zactor_new (broker_actor, (void *) config);
    if (!actor) {
        snprintf (error, error_size, "cannot start the broker's thread");
        return NULL;
    }
    zstr_send (actor, "ENDPOINT");
    char *reply = zstr_recv (actor);
    if (!reply || reply[0] == '!') {
        snprintf (error, error_size, "%s", reply ? reply + 1 : "the broker did not answer");
        zstr_free (&reply);
        zactor_destroy (&actor);
        return NULL;
    }
    zstr_free (&reply);
    return actor;
}
