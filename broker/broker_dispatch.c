/*  broker_dispatch.c - worker traffic (READY, heartbeats, PARTIAL, FINAL,
    DISCONNECT) and the dispatch of queued jobs to idle workers. */
#include "broker_internal.h"
#include "broker_log.h"

#include "ff_bytes.h"

#include <errno.h>
#include <string.h>

//  The address frame of a REQUEST: the job's dispatch serial, 8 bytes LE.
//  A FINAL must bring back the serial of the job its connection runs.
#define S_ADDRESS_SIZE 8

//  Replies from this size up are kept in the results cache by reference:
//  above libzmq's 8 KiB read buffer, a received frame has bytes of its own.
#define S_SHARE_MIN (16 * 1024)

bool
broker_requeue (broker_t *self, broker_job_t *job)
{
    if (!job)
        return false;
    if (self->draining) {
        broker_fail_waiters (self, job, FF_PROTO_SHUTTING_DOWN,
                             "the broker stopped before the job could run again: retry");
        broker_jobs_abandon (self->jobs, &job);
        return false;
    }
    if (broker_job_requeues (job) + 1 >= BROKER_MAX_RUNS) {
        //  A job that every worker dies on must not take the farm down one
        //  worker after another.
        char message[128];
        snprintf (message, sizeof message,
                  "the job's worker died or went silent %d times: it is not run again",
                  BROKER_MAX_RUNS);
        broker_log ("job %s: %s", broker_job_id (job), message);
        broker_fail_waiters (self, job, FF_PROTO_INTERNAL, message);
        broker_jobs_abandon (self->jobs, &job);
        return false;
    }
    if (self->config.verbose)
        broker_log ("job %s requeued", broker_job_id (job));
    broker_jobs_requeue (self->jobs, job);
    return true;
}

//  Forget a worker that spoke nonsense or left: DISCONNECT it (when it is
//  not leaving by itself), requeue its job.
static void
s_forget (broker_t *self, broker_worker_t *worker, bool disconnect, const char *why)
{
    zframe_t *routing_id = zframe_dup (broker_worker_routing_id (worker));
    if (disconnect && routing_id)
        broker_send_worker (self, routing_id, FF_MDPW_DISCONNECT);
    if (routing_id && (disconnect || self->config.verbose))
        broker_note (self, routing_id, "worker %s", why);
    zframe_destroy (&routing_id);
    broker_requeue (self, broker_workers_remove (self->workers, &worker));
}

//  Send a job to a worker: MDPW02, REQUEST, address, empty, service, body.
static int
s_send_request (broker_t *self, broker_worker_t *worker, broker_job_t *job)
{
    uint8_t command = FF_MDPW_REQUEST, address[S_ADDRESS_SIZE];
    ff_put_u64le (address, broker_job_serial (job));
    zframe_t *body = broker_job_body (job);
    const char *service = broker_job_service (job);
    broker_part_t parts[] = {
        {FF_MDP_WORKER, strlen (FF_MDP_WORKER)},
        {&command, 1},
        {address, sizeof address},
        {"", 0},
        {service, strlen (service)},
        {zframe_data (body), zframe_size (body)},
    };
    return broker_send (self, broker_worker_routing_id (worker), parts, 6);
}

void
broker_dispatch (broker_t *self)
{
    if (self->draining)
        return;
    while (broker_workers_count (self->workers) > broker_workers_busy (self->workers)) {
        broker_job_t *job = broker_jobs_next (self->jobs);
        if (!job)
            return;
        bool holds = false;
        broker_worker_t *worker =
            broker_workers_choose (self->workers, broker_job_terrain (job), &holds);
        if (holds)
            self->cache_hits++;
        else
            self->cache_misses++;
        broker_workers_assign (self->workers, worker, job);
        if (s_send_request (self, worker, job) != 0) {
            s_forget (self, worker, false, "gone before its job could be sent");
            continue;
        }
        if (self->config.verbose)
            broker_log ("job %s -> worker (%s)", broker_job_id (job),
                        holds ? "holds the terrain" : "least loaded");
    }
}

//  -------------------------------------------------------------------------
//  Worker commands

//  Forward a PARTIAL to every waiter of the job.
static void
s_partial (broker_t *self, broker_job_t *job, broker_msg_t *msg)
{
    for (size_t i = 0; i < broker_job_waiters (job); i++)
        broker_forward_client (self, broker_job_waiter (job, i), FF_MDPC_PARTIAL,
                               broker_job_service (job), &msg->frames[5]);
}

//  The reply as the results cache keeps it, in *kept (initialised here).
//  A large one shares the received frame's bytes (zmq_msg_copy: no copy, and
//  a retry answered from the cache shares them again). A small one is
//  copied: libzmq may have received it into a part of its 8 KiB read
//  buffer, which sharing would keep alive whole. 0, or -1 out of memory.
static int
s_keep_reply (zmq_msg_t *kept, zmq_msg_t *frame)
{
    size_t size = zmq_msg_size (frame);
    if (size >= S_SHARE_MIN) {
        zmq_msg_init (kept);
        return zmq_msg_copy (kept, frame);
    }
    if (zmq_msg_init_size (kept, size))
        return -1;
    memcpy (zmq_msg_data (kept), zmq_msg_data (frame), size);
    return 0;
}

//  Decode a worker's reply as the job's client will, and check it answers
//  this job: a worker that is broken or lies (a reply the codec refuses, a
//  success without its output, another job's id) must not reach the client,
//  nor the results kept for its retries. *ok tells success from failure.
//  0, or -1 with err saying what was wrong.
static int
s_check_reply (broker_t *self, broker_job_t *job, const void *body, size_t size, bool *ok,
               ff_err_t *err)
{
    char answers[FF_JOB_ID_MAX];
    if (strcmp (broker_job_service (job), FF_SERVICE_WALK) == 0) {
        ff_proto_walk_reply_t reply;
        if (ff_proto_walk_reply_decode (&reply, body, size, &self->limits, err))
            return -1;
        *ok = reply.ok;
        snprintf (answers, sizeof answers, "%s", reply.job);
        ff_proto_walk_reply_free (&reply);
    } else {
        ff_proto_query_reply_t reply;
        if (ff_proto_query_reply_decode (&reply, body, size, &self->limits, err))
            return -1;
        *ok = reply.ok;
        snprintf (answers, sizeof answers, "%s", reply.job);
        ff_proto_query_reply_free (&reply);
    }
    //  The error form may leave the job out (a request too broken to have one).
    if (strcmp (answers, broker_job_id (job)) != 0 && (*ok || *answers))
        return ff_err_set (err, FF_EINVAL, "FINAL for job %s answers job '%s'", broker_job_id (job),
                           answers);
    return 0;
}

//  A FINAL: the reply goes to every waiter (once each), the report to the
//  worker's process, the job to the results; the worker is idle again.
//  -1 when the message is not a valid FINAL for this job (the caller drops
//  the worker, and the job is requeued).
static int
s_final (broker_t *self, broker_worker_t *worker, broker_job_t *job, broker_msg_t *msg)
{
    const void *body = broker_msg_data (msg, 5), *report_data = broker_msg_data (msg, 6);
    size_t size = broker_msg_size (msg, 5), report_size = broker_msg_size (msg, 6);
    bool ok = false;
    ff_proto_worker_report_t report;
    memset (&report, 0, sizeof report);
    ff_err_t err;
    if (s_check_reply (self, job, body, size, &ok, &err)
        || ff_proto_worker_report_decode (&report, report_data, report_size, &self->limits, &err)) {
        ff_proto_worker_report_free (&report);
        broker_note (self, broker_worker_routing_id (worker), "worker %s", err.message);
        return -1;
    }
    for (size_t i = 0; i < broker_job_waiters (job); i++)
        broker_forward_client (self, broker_job_waiter (job, i), FF_MDPC_FINAL,
                               broker_job_service (job), &msg->frames[5]);
    if (self->config.verbose)
        broker_log ("job %s done (%s) by worker %s", broker_job_id (job), ok ? "ok" : "failed",
                    report.worker);
    broker_workers_report (self->workers, worker, &report);
    ff_proto_worker_report_free (&report);
    broker_workers_release (self->workers, worker);
    zmq_msg_t kept;
    bool keep = ok && s_keep_reply (&kept, &msg->frames[5]) == 0;
    broker_jobs_finish_taking (self->jobs, &job, keep ? &kept : NULL, ok);
    if (keep)
        zmq_msg_close (&kept);
    return 0;
}

//  Check the address and empty frames of a PARTIAL or FINAL against the job
//  the worker runs. The job, or NULL when they do not match.
static broker_job_t *
s_addressed_job (broker_worker_t *worker, broker_msg_t *msg)
{
    broker_job_t *job = broker_worker_job (worker);
    if (!job || broker_msg_size (msg, 3) != S_ADDRESS_SIZE || broker_msg_size (msg, 4) != 0)
        return NULL;
    if (ff_get_u64le (broker_msg_data (msg, 3)) != broker_job_serial (job))
        return NULL;
    return job;
}

//  A message from a worker the broker does not know: READY registers it;
//  anything else is a late worker (from before a restart, or declared dead)
//  and gets DISCONNECT; its stale FINAL is dropped.
static void
s_stranger (broker_t *self, zframe_t *from, uint8_t command, broker_msg_t *msg)
{
    if (command == FF_MDPW_READY && (msg->total == 4 || msg->total == 5)
        && broker_msg_is (msg, 3, FF_SERVICE_WORKER)) {
        //  After the service a worker report may follow (PROTOCOL.md §1):
        //  the connection's process is then known before its first FINAL.
        ff_proto_worker_report_t report;
        memset (&report, 0, sizeof report);
        ff_err_t err;
        if (msg->total == 5
            && ff_proto_worker_report_decode (&report, broker_msg_data (msg, 4),
                                              broker_msg_size (msg, 4), &self->limits, &err)) {
            ff_proto_worker_report_free (&report);
            broker_note (self, from, "worker READY: %s: sent DISCONNECT", err.message);
            broker_send_worker (self, from, FF_MDPW_DISCONNECT);
            return;
        }
        int64_t expiry =
            zclock_mono () + (int64_t) self->config.heartbeat_ms * self->config.liveness;
        broker_worker_t *worker = broker_workers_add (self->workers, from, expiry);
        if (!worker) {
            ff_proto_worker_report_free (&report);
            broker_note (self, from, "worker refused: --max-workers connections are registered");
            broker_send_worker (self, from, FF_MDPW_DISCONNECT);
            return;
        }
        if (msg->total == 5)
            broker_workers_report (self->workers, worker, &report);
        ff_proto_worker_report_free (&report);
        if (self->config.verbose)
            broker_note (self, from, "worker ready");
        broker_dispatch (self);
        return;
    }
    if (command == FF_MDPW_DISCONNECT)
        return; //  leaving anyway
    if (self->config.verbose || command == FF_MDPW_FINAL)
        broker_note (self, from, "worker %s",
                     command == FF_MDPW_FINAL
                         ? "unknown (late, or declared dead): its FINAL is dropped"
                         : "unknown: sent DISCONNECT");
    broker_send_worker (self, from, FF_MDPW_DISCONNECT);
}

//  One command from a registered worker. 0, or -1 with why when the worker
//  spoke nonsense.
static int
s_command (broker_t *self, broker_worker_t *worker, uint8_t command, broker_msg_t *msg,
           const char **why)
{
    broker_job_t *job;
    switch (command) {
        case FF_MDPW_HEARTBEAT:
            *why = "a HEARTBEAT with extra frames";
            return msg->total == 3 ? 0 : -1;
        case FF_MDPW_PARTIAL:
            *why = "a PARTIAL for no job of its own";
            if (msg->total != 6 || !(job = s_addressed_job (worker, msg)))
                return -1;
            s_partial (self, job, msg);
            return 0;
        case FF_MDPW_FINAL:
            *why = "a FINAL for no job of its own, or malformed";
            if (msg->total != 7 || !(job = s_addressed_job (worker, msg)))
                return -1;
            if (s_final (self, worker, job, msg))
                return -1;
            broker_dispatch (self);
            return 0;
        case FF_MDPW_READY:
            *why = "READY twice";
            return -1;
        default:
            *why = "an unknown command";
            return -1;
    }
}

void
broker_worker_message (broker_t *self, zframe_t *from, broker_msg_t *msg)
{
    //  routing id, "MDPW02", command, ...
    if (msg->total < 3 || broker_msg_size (msg, 2) != 1) {
        broker_note (self, from, "worker sent a message without a command byte: DISCONNECT");
        broker_worker_t *known = broker_workers_lookup (self->workers, from);
        if (known)
            s_forget (self, known, true, "forgotten");
        else
            broker_send_worker (self, from, FF_MDPW_DISCONNECT);
        return;
    }
    uint8_t command = broker_msg_data (msg, 2)[0];
    broker_worker_t *worker = broker_workers_lookup (self->workers, from);
    if (!worker) {
        s_stranger (self, from, command, msg);
        return;
    }
    broker_workers_refresh (self->workers, worker,
                            zclock_mono ()
                                + (int64_t) self->config.heartbeat_ms * self->config.liveness);
    if (command == FF_MDPW_DISCONNECT) {
        s_forget (self, worker, false, "disconnected");
        broker_dispatch (self);
        return;
    }
    const char *why = "";
    if (s_command (self, worker, command, msg, &why)) {
        char text[128];
        snprintf (text, sizeof text, "%s: sent DISCONNECT, forgotten", why);
        s_forget (self, worker, true, text);
        broker_dispatch (self);
    }
}

//  -------------------------------------------------------------------------
//  Liveness
//
//  A worker process that dies loses all its connections at one tick (their
//  sockets close, or they all go silent), so the losses are summed per
//  process and why, and each sum is one log line: who it was, and what
//  became of its jobs. Always logged, not only with --verbose: an operator
//  must see a worker die.

typedef struct
{
    char who[BROKER_WORKER_DESCRIPTION_MAX];
    const char *why;
    size_t connections, requeued, ended;
} s_loss_t;

typedef struct
{
    broker_t *self;
    zlistx_t *losses; //  s_loss_t, in the order first seen
} s_losses_t;

//  Forget a lost connection (its routing id from the table's record) and
//  count it, with its job, under its process.
static void
s_lose (s_losses_t *losses, broker_worker_t *worker, const char *why)
{
    char who[BROKER_WORKER_DESCRIPTION_MAX];
    broker_worker_describe (worker, who, sizeof who);
    s_loss_t *loss = NULL;
    for (s_loss_t *l = zlistx_first (losses->losses); l; l = zlistx_next (losses->losses))
        if (l->why == why && streq (l->who, who))
            loss = l;
    if (!loss && (loss = calloc (1, sizeof *loss))) {
        snprintf (loss->who, sizeof loss->who, "%s", who);
        loss->why = why;
        if (!zlistx_add_end (losses->losses, loss)) {
            free (loss);
            loss = NULL;
        }
    }
    broker_job_t *job = broker_workers_remove (losses->self->workers, &worker);
    bool had_job = job != NULL;
    bool requeued = broker_requeue (losses->self, job);
    if (loss) {
        loss->connections++;
        loss->requeued += requeued ? 1 : 0;
        loss->ended += had_job && !requeued ? 1 : 0;
    }
}

static void
s_losses_log (s_losses_t *losses)
{
    for (s_loss_t *l = zlistx_first (losses->losses); l; l = zlistx_next (losses->losses)) {
        char ended[64] = "";
        if (l->ended)
            snprintf (ended, sizeof ended, ", %zu ended (not run again)", l->ended);
        broker_log ("worker %s lost: %s: %zu connection%s, %zu job%s requeued%s", l->who, l->why,
                    l->connections, l->connections == 1 ? "" : "s", l->requeued,
                    l->requeued == 1 ? "" : "s", ended);
        free (l);
    }
    zlistx_purge (losses->losses);
}

void
broker_tick_workers (broker_t *self, int64_t now)
{
    s_losses_t losses = {self, zlistx_new ()};
    zlistx_t *gone = zlistx_new ();
    if (!losses.losses || !gone) {
        zlistx_destroy (&losses.losses);
        zlistx_destroy (&gone);
        return;
    }
    //  The silent ones first: past their expiry (heartbeat x liveness). One
    //  may only be stalled: if it comes back it must register again.
    for (broker_worker_t *w = broker_workers_first (self->workers); w;
         w = broker_workers_next (self->workers))
        if (broker_worker_expiry (w) < now)
            zlistx_add_end (gone, w);
    for (broker_worker_t *w = zlistx_first (gone); w; w = zlistx_next (gone)) {
        broker_send_worker (self, broker_worker_routing_id (w), FF_MDPW_DISCONNECT);
        s_lose (&losses, w, "silent too long (expired)");
    }
    zlistx_purge (gone);
    //  Heartbeat the living; a send the socket refuses means the peer has
    //  gone (its connection closed: the process died or was killed), so its
    //  job need not wait for expiry.
    for (broker_worker_t *w = broker_workers_first (self->workers); w;
         w = broker_workers_next (self->workers))
        if (broker_send_worker (self, broker_worker_routing_id (w), FF_MDPW_HEARTBEAT) != 0
            && errno == EHOSTUNREACH)
            zlistx_add_end (gone, w);
    for (broker_worker_t *w = zlistx_first (gone); w; w = zlistx_next (gone))
        s_lose (&losses, w, "its connection closed (the process died, or its host is gone)");
    zlistx_destroy (&gone);
    s_losses_log (&losses);
    zlistx_destroy (&losses.losses);
    broker_dispatch (self);
}

void
broker_disconnect_all (broker_t *self)
{
    broker_worker_t *w;
    while ((w = broker_workers_first (self->workers))) {
        broker_send_worker (self, broker_worker_routing_id (w), FF_MDPW_DISCONNECT);
        broker_job_t *job = broker_workers_remove (self->workers, &w);
        if (job) {
            broker_fail_waiters (self, job, FF_PROTO_SHUTTING_DOWN,
                                 "the broker stopped before the job finished: retry");
            broker_jobs_abandon (self->jobs, &job);
        }
    }
}
