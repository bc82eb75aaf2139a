/*  worker_slot.c - one broker connection: jobs run on its thread, a watch
    thread keeps the connection alive while they do. */
#include "worker_slot.h"

#include "worker_job.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <poll.h>
#include <pthread.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

//  How long a closing connection may take to deliver its DISCONNECT.
#define S_LINGER_MS 500

//  The slot's state. The connection thread (the actor) owns all of it while
//  no job runs. While one runs (busy), the watch thread owns the sockets and
//  every field but the job's own, and uses them only with `lock` held; the
//  connection thread sets and clears busy under the same lock, and touches
//  nothing else until the job is over. Nothing wakes the watch as a job
//  begins (a thread wake-up a job, measured at a fifth of a small job's
//  round trip): it looks at busy whenever its timer says a heartbeat may be
//  due, so a job that outlasts that gets its heartbeats, and a short one
//  never meets the watch. ZeroMQ sockets are not thread-safe,
//  but may pass from one thread to another across a full memory barrier:
//  the lock is that barrier, and no two threads ever use a socket at once.
typedef struct
{
    worker_context_t *ctx;
    int index;
    zsock_t *pipe;       //  to worker_destroy
    zsock_t *broker;     //  NULL between connections
    uint32_t generation; //  of the connection; a job's FINAL goes only on the one it came on
    bool busy;           //  a job runs: the watch thread has the sockets
    bool stopped;        //  STOP: no more connections
    bool terminated;     //  $TERM: end the actor
    bool started;        //  the loop has looked at the pipe once
    int64_t connected_at;
    int64_t heartbeat_at; //  the next HEARTBEAT, unless something else goes out first
    int64_t expiry;       //  the broker is gone when silent until then
    int64_t connect_at;   //  while broker is NULL: when to connect again

    pthread_t watch;
    pthread_mutex_t lock;
    uint64_t jobs; //  started on this slot (under lock): tells the watch which job it looked in
    int wake[2];   //  a pipe: a byte in it wakes the watch thread to end
    bool ending;   //  the watch thread ends (under lock)
} s_slot_t;

//  -------------------------------------------------------------------------
//  Sending

//  One frame to send: bytes to copy, or (give) malloc'ed bytes that ZeroMQ
//  takes as they are and frees once they are sent.
typedef struct
{
    const void *data;
    size_t size;
    bool give;
} s_part_t;

static void
s_free_given (void *data, void *hint)
{
    (void) hint;
    free (data);
}

//  Send one frame (flags: ZMQ_SNDMORE or 0). 0, or -1 when it could not go.
static int
s_send_part (void *handle, const s_part_t *part, int flags)
{
    int rc;
    if (!part->give) {
        do
            rc = zmq_send (handle, part->data, part->size, flags);
        while (rc < 0 && errno == EINTR);
        return rc < 0 ? -1 : 0;
    }
    zmq_msg_t frame;
    if (zmq_msg_init_data (&frame, (void *) part->data, part->size, s_free_given, NULL)) {
        free ((void *) part->data);
        return -1;
    }
    do
        rc = zmq_msg_send (&frame, handle, flags);
    while (rc < 0 && errno == EINTR);
    if (rc < 0)
        zmq_msg_close (&frame); //  frees the bytes
    return rc < 0 ? -1 : 0;
}

static int
s_interval (const s_slot_t *self)
{
    return self->ctx->config.heartbeat_ms;
}

//  Send [MDPW02, command, parts...] to the broker. The socket's send timeout
//  is 0, so a full queue to a lost broker fails at the first frame and the
//  message is dropped (liveness will tell); ZeroMQ takes the rest of a
//  message whose first frame it took. Given parts are freed either way.
//  Anything sent counts as a heartbeat.
static void
s_send (s_slot_t *self, byte command, const s_part_t *parts, size_t count)
{
    void *handle = zsock_resolve (self->broker);
    const s_part_t header[] = {{FF_MDP_WORKER, strlen (FF_MDP_WORKER), false},
                               {&command, 1, false}};
    size_t total = 2 + count;
    bool sending = true;
    for (size_t i = 0; i < total; i++) {
        const s_part_t *part = i < 2 ? &header[i] : &parts[i - 2];
        if (sending)
            sending = s_send_part (handle, part, i + 1 < total ? ZMQ_SNDMORE : 0) == 0;
        else if (part->give)
            free ((void *) part->data);
    }
    self->heartbeat_at = zclock_mono () + s_interval (self);
}

//  FINAL: [address, empty, reply body, worker report]. The reply (a walk's
//  output is tens of kilobytes) is given to ZeroMQ, not copied.
static void
s_send_final (s_slot_t *self, zframe_t *address, ff_buf_t *reply, const ff_buf_t *report)
{
    size_t size = 0;
    char *body = ff_buf_take (reply, &size);
    s_part_t parts[] = {
        {zframe_data (address), zframe_size (address), false},
        {"", 0, false},
        {body ? body : "", body ? size : 0, body != NULL},
        {report->data ? report->data : "", report->length, false},
    };
    s_send (self, FF_MDPW_FINAL, parts, 4);
}

//  -------------------------------------------------------------------------
//  The connection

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
    zsock_set_rcvtimeo (self->broker, 0); //  the loops read until nothing waits
    worker_curve_apply (ctx, self->broker);
    zsock_connect (self->broker, "%s", ctx->endpoint); //  checked once by worker_new
    //  READY carries a worker report after the service name (PROTOCOL.md
    //  §1), so the broker knows this connection's process, its threads and
    //  the grids it holds before its first job.
    ff_buf_t report;
    worker_job_report (ctx, &report);
    s_part_t parts[] = {{FF_SERVICE_WORKER, strlen (FF_SERVICE_WORKER), false},
                        {report.data, report.length, false}};
    s_send (self, FF_MDPW_READY, parts, report.failed ? 1 : 2);
    ff_buf_free (&report);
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
        s_send (self, FF_MDPW_DISCONNECT, NULL, 0);
    zsock_set_linger (self->broker, say_disconnect ? S_LINGER_MS : 0);
    zsock_destroy (&self->broker);
    self->generation++;
    int64_t now = zclock_mono ();
    bool brief = now - self->connected_at < s_interval (self);
    self->connect_at = brief ? now + s_interval (self) : now;
}

//  True when the socket holds a message (ZMQ_EVENTS). When it cannot say,
//  the context is gone: nothing more can be done, and the actor ends.
static bool
s_holds_message (s_slot_t *self, zsock_t *socket)
{
    int events = 0;
    size_t size = sizeof events;
    if (zmq_getsockopt (zsock_resolve (socket), ZMQ_EVENTS, &events, &size) == 0)
        return (events & ZMQ_POLLIN) != 0;
    worker_log (self->ctx, WORKER_LOG_QUIET, "connection %d: %s", self->index,
                zmq_strerror (zmq_errno ()));
    self->terminated = true;
    return false;
}

//  -------------------------------------------------------------------------
//  Jobs

//  A second REQUEST while a job runs breaks MDP's one job a connection; it
//  gets an error FINAL at once rather than waiting unseen. (The watch
//  thread is the one that sees it.)
static void
s_refuse_job (s_slot_t *self, zmsg_t *request)
{
    zframe_t *address = zmsg_pop (request);
    zframe_t *body = zmsg_last (request);
    ff_buf_t reply, report;
    worker_job_refuse (self->ctx, zframe_data (body), zframe_size (body), FF_PROTO_BUSY,
                       "this worker connection is running another job", &reply);
    worker_job_report (self->ctx, &report);
    s_send_final (self, address, &reply, &report);
    zframe_destroy (&address);
    ff_buf_free (&reply);
    ff_buf_free (&report);
    worker_log (self->ctx, WORKER_LOG_QUIET, "connection %d: a REQUEST while busy: refused",
                self->index);
}

//  True when the job failed only because this worker is stopping (a fetch
//  gives up then). That is no answer for the client: the FINAL is not sent,
//  the DISCONNECT that follows has the broker requeue the job elsewhere.
static bool
s_cut_short_by_stop (s_slot_t *self, const ff_buf_t *reply)
{
    if (!atomic_load (&self->ctx->stopping))
        return false;
    bool ok = true;
    ff_proto_failure_t failure;
    ff_err_t err;
    return ff_proto_reply_peek (reply->data, reply->length, &ok, &failure, &err) == 0 && !ok
           && failure.code == FF_PROTO_SHUTTING_DOWN;
}

//  A well-formed REQUEST, [address, empty, service, body] once the header
//  and command are off, runs here, on the thread that received it: handing
//  it to another thread and its result back would cost two thread wake-ups
//  a job. Meanwhile the watch thread keeps the connection. The FINAL goes
//  only on the connection the job came on: when that one has been replaced,
//  the broker has requeued the job, and the result is dropped.
static void
s_run_job (s_slot_t *self, zmsg_t *request)
{
    zframe_t *address = zmsg_pop (request);
    zframe_t *empty = zmsg_pop (request);
    zframe_t *service = zmsg_pop (request);
    zframe_t *body = zmsg_pop (request);
    zframe_destroy (&empty);
    uint32_t asked_on = self->generation;

    pthread_mutex_lock (&self->lock);
    self->busy = true;
    self->jobs++;
    pthread_mutex_unlock (&self->lock);

    ff_buf_t reply, report;
    worker_job_run (self->ctx, zframe_data (service), zframe_size (service), zframe_data (body),
                    zframe_size (body), &reply);
    zframe_destroy (&service);
    zframe_destroy (&body); //  the request's memory goes before the report's is made
    worker_job_report (self->ctx, &report);

    pthread_mutex_lock (&self->lock);
    self->busy = false;
    pthread_mutex_unlock (&self->lock);

    if (s_cut_short_by_stop (self, &reply))
        worker_log (self->ctx, WORKER_LOG_VERBOSE,
                    "connection %d: a job cut short by the stop: left for the broker to requeue",
                    self->index);
    else if (self->broker && asked_on == self->generation)
        s_send_final (self, address, &reply, &report);
    else
        worker_log (self->ctx, WORKER_LOG_VERBOSE,
                    "connection %d: a result for a connection since replaced: dropped",
                    self->index);
    zframe_destroy (&address);
    ff_buf_free (&reply);
    ff_buf_free (&report);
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
        s_run_job (self, request);
}

//  A message from the broker, if one waits: any well-formed one proves it
//  alive. False when none waited (the socket's receive timeout is 0).
static bool
s_on_broker (s_slot_t *self)
{
    zmsg_t *msg = zmsg_recv (self->broker);
    if (!msg)
        return false;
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
    return true;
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

//  Heartbeat, liveness and reconnection, whatever else happened. No new
//  connection is opened while a job runs, so the broker never hands work to
//  a connection that cannot start it.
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
        s_send (self, FF_MDPW_HEARTBEAT, NULL, 0);
    if (!self->broker && !self->busy && !self->stopped && now >= self->connect_at)
        s_connect (self);
}

//  Milliseconds until the next timer, or -1 when only a message can wake us.
static int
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
    return left <= 0 ? 0 : left < INT_MAX ? (int) left : INT_MAX;
}

//  -------------------------------------------------------------------------
//  The watch thread

//  While a job runs: what the connection's loop would do, with the lock
//  held. Each socket is read until ZMQ_EVENTS says it holds nothing more,
//  after anything else was done with it: only then will its file
//  descriptor (ZMQ_FD) signal the next message.
static void
s_watch_turn (s_slot_t *self)
{
    s_on_timers (self);
    while (!self->terminated && s_holds_message (self, self->pipe))
        s_on_pipe (self);
    while (self->broker && s_holds_message (self, self->broker))
        s_on_broker (self);
}

//  The watch thread runs at the lowest priority (nice 19; Linux gives each
//  thread its own), so that its wake-ups never preempt a job's thread. Its
//  work is a heartbeat every few seconds, which still finds a CPU within
//  milliseconds however busy the jobs keep the cores; the lock it holds
//  meanwhile is held for a few system calls. Failing to lower it costs
//  nothing but that.
static void
s_lowest_priority (void)
{
#ifdef SYS_gettid
    setpriority (PRIO_PROCESS, (id_t) syscall (SYS_gettid), 19);
#endif
}

//  Empty the wake pipe (what one read leaves, the next poll finds).
static void
s_drain_wake (s_slot_t *self)
{
    char bytes[64];
    if (read (self->wake[0], bytes, sizeof bytes) < 0 && errno != EAGAIN && errno != EINTR)
        worker_log (self->ctx, WORKER_LOG_QUIET, "connection %d: the watch's pipe: %s", self->index,
                    strerror (errno));
}

//  When the watch next looks at the slot, in milliseconds. While it follows
//  a job's connection, at the connection's timers. Otherwise it cannot know
//  better: nothing wakes it as a job begins, and until then the
//  connection's fields are the connection thread's, not to be read. Half an
//  interval, so a job begun meanwhile has its heartbeat at most half an
//  interval late (and an idle connection costs two wake-ups an interval).
static int
s_watch_timeout (const s_slot_t *self, bool following)
{
    if (self->busy && following && self->broker)
        return s_timeout (self);
    int half = s_interval (self) / 2;
    return half > 0 ? half : 1;
}

//  Asleep on its timer, the wake pipe (which says only: end) and, until it
//  has seen it once, the worker's stop signal. It reads nothing but busy,
//  jobs and ending until it finds a job running. Then a turn: the
//  heartbeat, the broker's messages, the pipe's commands (a STOP says
//  DISCONNECT at once, so the broker requeues the job). After that first
//  look at the sockets during the job it waits on their file descriptors
//  too, without the lock and never inside ZeroMQ, and takes a turn whenever
//  one of them, the stop signal or a timer calls. Before that look it must
//  not wait on them: ZMQ_FD signals only what comes after a look, and the
//  connection thread's last use may have left messages unsignalled.
static void *
s_watch (void *args)
{
    s_slot_t *self = args;
    s_lowest_priority ();
    uint64_t looked_in = 0; //  the job (self->jobs) during which the watch last took a turn
    bool called = false;    //  the last poll ended for a socket, the stop signal or the timer
    bool stop_seen = false; //  the stop signal was readable (it stays so: no more waits on it)
    pthread_mutex_lock (&self->lock);
    while (!self->ending) {
        if (self->busy && called) {
            s_watch_turn (self);
            looked_in = self->jobs;
        }
        struct pollfd fds[4] = {{.fd = self->wake[0], .events = POLLIN}};
        nfds_t count = 1, stop_at = 0;
        if (!stop_seen) {
            stop_at = count;
            fds[count++] = (struct pollfd){.fd = self->ctx->stop_signal[0], .events = POLLIN};
        }
        bool following = self->busy && looked_in == self->jobs;
        if (following) {
            if (!self->terminated)
                fds[count++] = (struct pollfd){.fd = zsock_fd (self->pipe), .events = POLLIN};
            if (self->broker)
                fds[count++] = (struct pollfd){.fd = zsock_fd (self->broker), .events = POLLIN};
        }
        int timeout = s_watch_timeout (self, following);
        pthread_mutex_unlock (&self->lock);
        int rc = poll (fds, count, timeout);
        called = rc == 0;
        for (nfds_t i = 1; rc > 0 && i < count; i++)
            called = called || fds[i].revents != 0;
        if (rc > 0 && stop_at && fds[stop_at].revents)
            stop_seen = true;
        if (rc > 0 && (fds[0].revents & POLLIN))
            s_drain_wake (self);
        pthread_mutex_lock (&self->lock);
    }
    pthread_mutex_unlock (&self->lock);
    return NULL;
}

//  -------------------------------------------------------------------------
//  The actor

//  One turn of the connection's loop: wait for the pipe, the broker or a
//  timer, then look at each. It waits with poll(2) on the sockets' ZMQ_FD
//  descriptors, not with zmq_poll, which asks each socket for ZMQ_EVENTS
//  before and after the wait, two system calls a socket each time (more
//  than the message itself costs). What keeps it correct (zmq_getsockopt(3),
//  ZMQ_FD): a socket's descriptor signals only what changed since the
//  socket was last used, so before each wait each socket was last used by
//  a look that found nothing. The pipe's last use is a ZMQ_EVENTS without
//  ZMQ_POLLIN, here or in the watch thread; the broker's a receive that
//  failed, after the timers' sends and after each job's FINAL.
static void
s_poll (s_slot_t *self)
{
    struct pollfd fds[2] = {
        {.fd = zsock_fd (self->pipe), .events = POLLIN},
        {.fd = self->broker ? zsock_fd (self->broker) : -1, .events = POLLIN},
    };
    int rc = poll (fds, self->broker ? 2 : 1, self->started ? s_timeout (self) : 0);
    if (rc < 0 && errno != EINTR) {
        worker_log (self->ctx, WORKER_LOG_QUIET, "connection %d: poll: %s", self->index,
                    strerror (errno));
        self->terminated = true; //  nothing more can be done
        return;
    }
    if (!self->started || (rc > 0 && (fds[0].revents & POLLIN)))
        while (!self->terminated && s_holds_message (self, self->pipe))
            s_on_pipe (self);
    self->started = true;
    if (!self->terminated)
        s_on_timers (self);
    while (!self->terminated && self->broker && s_on_broker (self))
        ; //  a REQUEST runs its job to its end here
}

//  Wake the watch thread (to end).
static void
s_wake_watch (s_slot_t *self)
{
    ssize_t rc;
    do
        rc = write (self->wake[1], "", 1);
    while (rc < 0 && errno == EINTR);
    //  EAGAIN: the pipe is full of wake-ups already, and one is enough.
}

static void
s_slot_destroy (s_slot_t **self_p)
{
    s_slot_t *self = *self_p;
    if (!self)
        return;
    pthread_mutex_lock (&self->lock);
    self->ending = true;
    pthread_mutex_unlock (&self->lock);
    s_wake_watch (self);
    pthread_join (self->watch, NULL);
    pthread_mutex_destroy (&self->lock);
    close (self->wake[0]);
    close (self->wake[1]);
    free (self);
    *self_p = NULL;
}

static void
s_slot_actor (zsock_t *pipe, void *args)
{
    s_slot_t *self = args;
    self->pipe = pipe;
    zsock_signal (pipe, 0);
    while (!self->terminated)
        s_poll (self);
    s_disconnect (self, !self->stopped);
    s_slot_destroy (&self);
}

//  The slot with its watch thread running (asleep), or NULL.
static s_slot_t *
s_slot_new (worker_context_t *ctx, int index)
{
    s_slot_t *self = calloc (1, sizeof *self);
    if (!self)
        return NULL;
    self->ctx = ctx;
    self->index = index;
    self->connect_at = zclock_mono ();
    if (pipe (self->wake)) {
        free (self);
        return NULL;
    }
    for (int i = 0; i < 2; i++)
        fcntl (self->wake[i], F_SETFL, fcntl (self->wake[i], F_GETFL) | O_NONBLOCK);
    pthread_mutex_init (&self->lock, NULL);
    if (pthread_create (&self->watch, NULL, s_watch, self)) {
        pthread_mutex_destroy (&self->lock);
        close (self->wake[0]);
        close (self->wake[1]);
        free (self);
        return NULL;
    }
    return self;
}

zactor_t *
worker_slot_new (worker_context_t *ctx, int index)
{
    s_slot_t *self = s_slot_new (ctx, index);
    if (!self)
        return NULL;
    zactor_t *actor = zactor_new (s_slot_actor, self); //  the actor frees self at its end
    if (!actor)
        s_slot_destroy (&self);
    return actor;
}
