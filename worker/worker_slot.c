/*  worker_slot.c - one broker connection: heartbeats here, work elsewhere. */
#include "worker_slot.h"

#include "worker_job.h"

#include <errno.h>

//  How long a closing connection may take to deliver its DISCONNECT.
#define S_LINGER_MS 500

typedef struct
{
    worker_context_t *ctx;
    int index;
    zsock_t *pipe;       //  to worker_destroy
    zactor_t *compute;   //  the compute thread
    zsock_t *broker;     //  NULL between connections
    uint32_t generation; //  of the connection; results carry the one they were asked on
    bool busy;           //  the compute thread has a job
    bool stopped;        //  STOP: no more connections
    bool terminated;     //  $TERM: end the actor
    int64_t connected_at;
    int64_t heartbeat_at; //  the next HEARTBEAT, unless something else goes out first
    int64_t expiry;       //  the broker is gone when silent until then
    int64_t connect_at;   //  while broker is NULL: when to connect again
} s_slot_t;

//  -------------------------------------------------------------------------
//  The compute thread: jobs in, results out, on its pipe

//  A job is [generation, address, service, body]; its result
//  [generation, address, reply body, worker report].
static void
s_compute (worker_context_t *ctx, zmsg_t **job_p, zsock_t *pipe)
{
    zmsg_t *job = *job_p;
    zframe_t *generation = zmsg_pop (job);
    zframe_t *address = zmsg_pop (job);
    zframe_t *service = zmsg_first (job);
    zframe_t *body = zmsg_next (job);
    ff_buf_t reply, report;
    worker_job_run (ctx, zframe_data (service), zframe_size (service), zframe_data (body),
                    zframe_size (body), &reply);
    zmsg_destroy (job_p); //  the request's memory goes before the reply's is copied
    worker_job_report (ctx, &report);
    zmsg_t *result = zmsg_new ();
    zmsg_append (result, &generation);
    zmsg_append (result, &address);
    zmsg_addmem (result, reply.data, reply.length);
    zmsg_addmem (result, report.data, report.length);
    ff_buf_free (&reply);
    ff_buf_free (&report);
    zmsg_send (&result, pipe);
}

static void
s_compute_actor (zsock_t *pipe, void *args)
{
    worker_context_t *ctx = args;
    zsock_signal (pipe, 0);
    while (true) {
        zmsg_t *msg = zmsg_recv (pipe);
        if (!msg || zmsg_size (msg) != 4) { //  $TERM (the socket thread sends nothing else)
            zmsg_destroy (&msg);
            break;
        }
        s_compute (ctx, &msg, pipe);
    }
}

//  -------------------------------------------------------------------------
//  The connection

static int
s_interval (const s_slot_t *self)
{
    return self->ctx->config.heartbeat_ms;
}

//  Send [MDPW02, command, frames...] to the broker, taking the frames'
//  message (may be NULL). Anything sent counts as a heartbeat.
static void
s_send (s_slot_t *self, byte command, zmsg_t **frames_p)
{
    zmsg_t *msg = frames_p && *frames_p ? *frames_p : zmsg_new ();
    if (frames_p)
        *frames_p = NULL;
    zmsg_pushmem (msg, &command, 1);
    zmsg_pushstr (msg, FF_MDP_WORKER);
    if (zmsg_send (&msg, self->broker))
        zmsg_destroy (&msg); //  the broker is unreachable: liveness will tell
    self->heartbeat_at = zclock_mono () + s_interval (self);
}

static void
s_connect (s_slot_t *self)
{
    worker_context_t *ctx = self->ctx;
    self->broker = zsock_new (ZMQ_DEALER);
    if (!self->broker) {
        worker_log (ctx, WORKER_LOG_QUIET, "connection %d: no socket: %s", self->index,
                    zmq_strerror (errno));
        self->connect_at = zclock_mono () + s_interval (self);
        return;
    }
    zsock_set_maxmsgsize (self->broker, (int) ctx->limits.max_message);
    zsock_set_sndtimeo (self->broker, 0); //  a full queue to a lost broker drops, never blocks
    zsock_connect (self->broker, "%s", ctx->endpoint); //  checked once by worker_new
    //  READY carries a worker report after the service name (PROTOCOL.md
    //  §1), so the broker knows this connection's process, its threads and
    //  the grids it holds before its first job.
    zmsg_t *ready = zmsg_new ();
    zmsg_addstr (ready, FF_SERVICE_WORKER);
    ff_buf_t report;
    worker_job_report (ctx, &report);
    if (!report.failed)
        zmsg_addmem (ready, report.data, report.length);
    ff_buf_free (&report);
    s_send (self, FF_MDPW_READY, &ready);
    self->connected_at = zclock_mono ();
    self->expiry = self->connected_at + (int64_t) s_interval (self) * ctx->config.liveness;
    worker_log (ctx, WORKER_LOG_VERBOSE, "connection %d: READY to %s", self->index, ctx->endpoint);
}

//  Close the connection (saying DISCONNECT first when asked) and let the
//  next one wait: at once, unless this one lasted less than an interval (a
//  broker that keeps refusing us is not flooded with READYs).
static void
s_disconnect (s_slot_t *self, bool say_disconnect)
{
    if (!self->broker)
        return;
    if (say_disconnect)
        s_send (self, FF_MDPW_DISCONNECT, NULL);
    zsock_set_linger (self->broker, say_disconnect ? S_LINGER_MS : 0);
    zsock_destroy (&self->broker);
    self->generation++;
    int64_t now = zclock_mono ();
    bool brief = now - self->connected_at < s_interval (self);
    self->connect_at = brief ? now + s_interval (self) : now;
}

//  A well-formed REQUEST, [address, empty, service, body] once the header
//  and command are off, goes to the compute thread as
//  [generation, address, service, body].
static void
s_start_job (s_slot_t *self, zmsg_t *request)
{
    zmsg_t *job = zmsg_new ();
    zmsg_addmem (job, &self->generation, sizeof self->generation);
    zframe_t *address = zmsg_pop (request);
    zframe_t *empty = zmsg_pop (request);
    zframe_t *service = zmsg_pop (request);
    zframe_t *body = zmsg_pop (request);
    zmsg_append (job, &address);
    zmsg_append (job, &service);
    zmsg_append (job, &body);
    zframe_destroy (&empty);
    zactor_send (self->compute, &job);
    self->busy = true;
}

//  FINAL: [address, empty, reply body, worker report].
static void
s_send_final (s_slot_t *self, zframe_t **address_p, const void *reply, size_t reply_size,
              const void *report, size_t report_size)
{
    zmsg_t *final = zmsg_new ();
    zmsg_append (final, address_p);
    zmsg_addmem (final, "", 0);
    zmsg_addmem (final, reply, reply_size);
    zmsg_addmem (final, report, report_size);
    s_send (self, FF_MDPW_FINAL, &final);
}

//  A second REQUEST while a job runs breaks MDP's one job a connection; it
//  gets an error FINAL at once rather than waiting unseen.
static void
s_refuse_job (s_slot_t *self, zmsg_t *request)
{
    zframe_t *address = zmsg_pop (request);
    zframe_t *body = zmsg_last (request);
    ff_buf_t reply, report;
    worker_job_refuse (self->ctx, zframe_data (body), zframe_size (body), FF_PROTO_BUSY,
                       "this worker connection is running another job", &reply);
    worker_job_report (self->ctx, &report);
    s_send_final (self, &address, reply.data, reply.length, report.data, report.length);
    ff_buf_free (&reply);
    ff_buf_free (&report);
    worker_log (self->ctx, WORKER_LOG_QUIET, "connection %d: a REQUEST while busy: refused",
                self->index);
}

static void
s_on_request (s_slot_t *self, zmsg_t *request)
{
    zframe_t *address = zmsg_first (request);
    zframe_t *empty = zmsg_next (request);
    if (zmsg_size (request) != 4 || zframe_size (address) == 0 || zframe_size (empty) != 0) {
        worker_log (self->ctx, WORKER_LOG_QUIET,
                    "connection %d: a malformed REQUEST (%zu frames after the command): dropped",
                    self->index, zmsg_size (request));
        return;
    }
    if (self->busy)
        s_refuse_job (self, request);
    else
        s_start_job (self, request);
}

//  A message from the broker: any well-formed one proves it alive.
static void
s_on_broker (s_slot_t *self)
{
    zmsg_t *msg = zmsg_recv (self->broker);
    if (!msg)
        return;
    zframe_t *header = zmsg_pop (msg);
    zframe_t *command = zmsg_pop (msg);
    if (!header || !command || !zframe_streq (header, FF_MDP_WORKER) || zframe_size (command) != 1)
        worker_log (self->ctx, WORKER_LOG_QUIET,
                    "connection %d: a message from the broker that is not MDP/0.2: dropped",
                    self->index);
    else {
        self->expiry = zclock_mono () + (int64_t) s_interval (self) * self->ctx->config.liveness;
        byte code = zframe_data (command)[0];
        if (code == FF_MDPW_REQUEST)
            s_on_request (self, msg);
        else if (code == FF_MDPW_DISCONNECT) {
            worker_log (self->ctx, WORKER_LOG_NORMAL,
                        "connection %d: DISCONNECT from the broker: connecting again", self->index);
            s_disconnect (self, false);
        } else if (code != FF_MDPW_HEARTBEAT)
            worker_log (self->ctx, WORKER_LOG_QUIET,
                        "connection %d: command 0x%02x from the broker: ignored", self->index,
                        code);
    }
    zframe_destroy (&header);
    zframe_destroy (&command);
    zmsg_destroy (&msg);
}

//  A result from the compute thread: a FINAL, when its connection is still
//  the one open.
static void
s_on_result (s_slot_t *self)
{
    zmsg_t *result = zactor_recv (self->compute);
    if (!result)
        return;
    self->busy = false;
    zframe_t *generation = zmsg_pop (result);
    zframe_t *address = zmsg_pop (result);
    zframe_t *reply = zmsg_pop (result);
    zframe_t *report = zmsg_pop (result);
    uint32_t asked_on = 0;
    memcpy (&asked_on, zframe_data (generation), sizeof asked_on);
    if (self->broker && asked_on == self->generation)
        s_send_final (self, &address, zframe_data (reply), zframe_size (reply),
                      zframe_data (report), zframe_size (report));
    else
        worker_log (self->ctx, WORKER_LOG_VERBOSE,
                    "connection %d: a result for a connection since replaced: dropped",
                    self->index);
    zframe_destroy (&generation);
    zframe_destroy (&address);
    zframe_destroy (&reply);
    zframe_destroy (&report);
    zmsg_destroy (&result);
}

static void
s_on_pipe (s_slot_t *self)
{
    char *command = zstr_recv (self->pipe);
    if (!command || streq (command, "$TERM"))
        self->terminated = true;
    else if (streq (command, "STOP")) {
        self->stopped = true;
        s_disconnect (self, true);
    }
    zstr_free (&command);
}

//  Heartbeat, liveness and reconnection, whatever else happened.
static void
s_on_timers (s_slot_t *self)
{
    int64_t now = zclock_mono ();
    if (self->broker && now >= self->expiry) {
        worker_log (self->ctx, WORKER_LOG_NORMAL,
                    "connection %d: the broker has been silent for %d ms: connecting again",
                    self->index, s_interval (self) * self->ctx->config.liveness);
        s_disconnect (self, false);
    } else if (self->broker && now >= self->heartbeat_at)
        s_send (self, FF_MDPW_HEARTBEAT, NULL);
    if (!self->broker && !self->busy && !self->stopped && now >= self->connect_at)
        s_connect (self);
}

//  Milliseconds until the next timer, or -1 when only a message can wake us.
static long
s_timeout (const s_slot_t *self)
{
    int64_t next;
    if (self->broker)
        next = self->heartbeat_at < self->expiry ? self->heartbeat_at : self->expiry;
    else if (!self->busy && !self->stopped)
        next = self->connect_at;
    else
        return -1;
    int64_t left = next - zclock_mono ();
    return left > 0 ? (long) left : 0;
}

static void
s_poll (s_slot_t *self)
{
    zmq_pollitem_t items[3] = {
        {zsock_resolve (self->pipe), 0, ZMQ_POLLIN, 0},
        {zsock_resolve (zactor_sock (self->compute)), 0, ZMQ_POLLIN, 0},
        {self->broker ? zsock_resolve (self->broker) : NULL, 0, ZMQ_POLLIN, 0},
    };
    int rc = zmq_poll (items, self->broker ? 3 : 2, s_timeout (self));
    if (rc < 0 && errno != EINTR) {
        worker_log (self->ctx, WORKER_LOG_QUIET, "connection %d: poll: %s", self->index,
                    zmq_strerror (errno));
        self->terminated = true; //  the context is gone: nothing more can be done
        return;
    }
    if (rc > 0 && items[0].revents & ZMQ_POLLIN)
        s_on_pipe (self);
    if (rc > 0 && items[1].revents & ZMQ_POLLIN)
        s_on_result (self);
    if (rc > 0 && self->broker && items[2].revents & ZMQ_POLLIN)
        s_on_broker (self);
    if (!self->terminated)
        s_on_timers (self);
}

static void
s_slot_actor (zsock_t *pipe, void *args)
{
    s_slot_t self = *(s_slot_t *) args;
    self.pipe = pipe;
    self.compute = zactor_new (s_compute_actor, self.ctx);
    zsock_signal (pipe, 0);
    while (!self.terminated)
        s_poll (&self);
    s_disconnect (&self, !self.stopped);
    zactor_destroy (&self.compute); //  waits for the job in hand; its result is dropped
}

zactor_t *
worker_slot_new (worker_context_t *ctx, int index)
{
    s_slot_t seed = {.ctx = ctx, .index = index, .connect_at = zclock_mono ()};
    return zactor_new (s_slot_actor, &seed); //  the actor copies seed before it signals
}
