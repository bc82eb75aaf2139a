/*  broker_clients.c - client requests: jobs for workers, the terrain store,
    status and mmi.service. */
#include "broker_internal.h"
#include "broker_log.h"
#include "broker_status.h"

#include <sodium.h>
#include <stdlib.h>
#include <string.h>

//  A service name longer than this is not one (the frame is dropped).
#define S_SERVICE_MAX 255

//  -------------------------------------------------------------------------
//  footfall.walk and footfall.query: jobs for workers

//  What the broker needs of a job request: validated by the codec's own
//  decoder (so a bad body is refused here, with the decoder's message,
//  not by a worker later).
typedef struct
{
    char job[FF_JOB_ID_MAX];
    char client[FF_JOB_ID_MAX];
    char terrain[FF_TERRAIN_ID_HEX];
} s_job_head_t;

//  Decode a walk or query body into head. 0, or -1 with err (head->job
//  keeps the body's job id when it had a valid one).
static int
s_decode_job (broker_t *self, const char *service, const void *body, size_t size,
              s_job_head_t *head, ff_err_t *err)
{
    if (strcmp (service, FF_SERVICE_WALK) == 0) {
        ff_proto_walk_request_t request;
        memset (&request, 0, sizeof request);
        if (ff_proto_walk_request_decode (&request, body, size, &self->limits, err)) {
            memcpy (head->job, request.job, sizeof head->job); //  kept for the refusal
            ff_proto_walk_request_free (&request);
            return -1;
        }
        memcpy (head->job, request.job, sizeof head->job);
        memcpy (head->client, request.client, sizeof head->client);
        memcpy (head->terrain, request.terrain, sizeof head->terrain);
        ff_proto_walk_request_free (&request);
    } else {
        ff_proto_query_request_t request;
        memset (&request, 0, sizeof request);
        if (ff_proto_query_request_decode (&request, body, size, &self->limits, err)) {
            memcpy (head->job, request.job, sizeof head->job); //  kept for the refusal
            ff_proto_query_request_free (&request);
            return -1;
        }
        memcpy (head->job, request.job, sizeof head->job);
        memcpy (head->client, request.client, sizeof head->client);
        memcpy (head->terrain, request.terrain, sizeof head->terrain);
        ff_proto_query_request_free (&request);
    }
    head->job[FF_JOB_ID_MAX - 1] = head->client[FF_JOB_ID_MAX - 1] = 0;
    head->terrain[FF_TERRAIN_ID_HEX - 1] = 0;
    return 0;
}

//  --max-steps and --max-queries, judged on a peek at the body before it
//  is decoded (a batch over the limit is refused without reading its
//  queries). true after answering too_large.
static bool
s_over_limit (broker_t *self, zframe_t *from, const char *service, const void *body, size_t size)
{
    char message[200] = "";
    if (strcmp (service, FF_SERVICE_WALK) == 0) {
        int64_t steps = 0;
        if (ff_proto_peek_steps (body, size, &steps) == 1 && steps > 0
            && (uint64_t) steps > self->config.max_steps)
            snprintf (message, sizeof message,
                      "params.steps: %lld, more than this broker's limit (--max-steps %zu)",
                      (long long) steps, self->config.max_steps);
    } else {
        uint64_t count = 0;
        if (ff_proto_peek_queries (body, size, &count) == 1 && count > self->config.max_queries)
            snprintf (message, sizeof message,
                      "queries: %llu in one batch, more than this broker's limit (--max-queries "
                      "%zu)",
                      (unsigned long long) count, self->config.max_queries);
    }
    if (!message[0])
        return false;
    char job[FF_JOB_ID_MAX];
    ff_proto_peek_job (body, size, job);
    broker_send_error (self, from, service, job, FF_PROTO_TOO_LARGE, message);
    if (self->config.verbose)
        broker_log ("job %s refused: %s", job, message);
    return true;
}

//  The hash that tells a retry (the same request) from a conflict (the same
//  id, another request): BLAKE2b-256 of the service name, a zero, and the
//  body's entries less its `client` entry. Who asks is not part of what is
//  asked: a batch run again from a new process (whose default client name
//  has a new pid) must be answered from the results, not refused as a
//  conflict.
static void
s_request_hash (const char *service, const void *body, size_t size, uint8_t hash[32])
{
    crypto_generichash_state state;
    crypto_generichash_init (&state, NULL, 0, 32);
    crypto_generichash_update (&state, (const uint8_t *) service, strlen (service) + 1);
    size_t entries = 0, from = size, to = size; //  not a map (never decoded): all of it
    if (ff_proto_client_span (body, size, &entries, &from, &to))
        entries = 0, from = to = size;
    const uint8_t *bytes = body;
    crypto_generichash_update (&state, bytes + entries, from - entries);
    crypto_generichash_update (&state, bytes + to, size - to);
    crypto_generichash_final (&state, hash, 32);
}

//  Act on what the job table said of a submitted request.
static void
s_answer_submit (broker_t *self, zframe_t *from, const char *service, const s_job_head_t *head,
                 broker_submit_t outcome, zmq_msg_t *reply, const char *why)
{
    switch (outcome) {
        case BROKER_SUBMIT_QUEUED:
            broker_dispatch (self);
            break;
        case BROKER_SUBMIT_JOINED:
            if (self->config.verbose)
                broker_log ("job %s: a retry joins it", head->job);
            break;
        case BROKER_SUBMIT_CACHED:
            broker_forward_client (self, from, FF_MDPC_FINAL, service, reply);
            if (self->config.verbose)
                broker_log ("job %s: answered from the recent results", head->job);
            break;
        case BROKER_SUBMIT_CONFLICT:
            broker_send_error (self, from, service, head->job, FF_PROTO_CONFLICT,
                               "job: this job id was used for another request");
            break;
        case BROKER_SUBMIT_BUSY:
            broker_send_error (self, from, service, head->job, FF_PROTO_BUSY, why);
            break;
    }
}

//  A footfall.walk or footfall.query request: refused at once while
//  draining, for a bad body or an unknown terrain; otherwise submitted to
//  the job table (queued, joined, answered from the results, or refused as
//  a conflict or busy).
static void
s_job_request (broker_t *self, zframe_t *from, const char *service, const void *body, size_t size)
{
    s_job_head_t head;
    ff_err_t err;
    ff_err_clear (&err);
    if (self->draining) {
        ff_proto_peek_job (body, size, head.job);
        broker_send_error (self, from, service, head.job, FF_PROTO_SHUTTING_DOWN,
                           "the broker is stopping: retry on another, or later");
        return;
    }
    if (s_over_limit (self, from, service, body, size))
        return;
    if (s_decode_job (self, service, body, size, &head, &err)) {
        head.job[FF_JOB_ID_MAX - 1] = 0;
        broker_send_error (self, from, service, head.job, ff_proto_decode_error_code (&err),
                           err.message);
        return;
    }
    char connection[BROKER_CLIENT_KEY_MAX];
    broker_connection_key (from, connection);
    uint64_t unread = broker_unsent_of (self->unsent, connection);
    if (unread >= self->config.max_unsent) {
        char message[200];
        snprintf (message, sizeof message,
                  "replies to this connection hold %llu bytes not yet read (--max-unsent "
                  "%llu): read them, then retry",
                  (unsigned long long) unread, (unsigned long long) self->config.max_unsent);
        broker_send_error (self, from, service, head.job, FF_PROTO_BUSY, message);
        return;
    }
    if (!broker_store_has (self->store, head.terrain, NULL)) {
        char message[160];
        snprintf (message, sizeof message, "terrain: %s is not in the store: upload it first",
                  head.terrain);
        broker_send_error (self, from, service, head.job, FF_PROTO_UNKNOWN_TERRAIN, message);
        return;
    }
    char key[BROKER_CLIENT_KEY_MAX];
    if (head.client[0])
        snprintf (key, sizeof key, "%s", head.client);
    else
        broker_connection_key (from, key);
    broker_request_t request = {head.job, key, head.terrain, service, {0}};
    s_request_hash (service, body, size, request.hash);
    zframe_t *copy = zframe_new (body, size);
    zmq_msg_t *reply = NULL; //  lent by the table for CACHED
    if (!copy) {
        broker_send_error (self, from, service, head.job, FF_PROTO_BUSY,
                           "out of memory: retry later");
        return;
    }
    char why[256] = "";
    broker_submit_t outcome =
        broker_jobs_submit (self->jobs, &request, from, &copy, &reply, why, sizeof why);
    if (self->config.verbose && outcome == BROKER_SUBMIT_QUEUED)
        broker_log ("job %s (%s) queued for %s", head.job, service, key);
    s_answer_submit (self, from, service, &head, outcome, reply, why);
    zframe_destroy (&copy);
}

void
broker_fail_waiters (broker_t *self, broker_job_t *job, ff_proto_error_t code, const char *message)
{
    for (size_t i = 0; i < broker_job_waiters (job); i++)
        broker_send_error (self, broker_job_waiter (job, i), broker_job_service (job),
                           broker_job_id (job), code, message);
}

//  -------------------------------------------------------------------------
//  footfall.terrain: the store

static void
s_send_terrain_reply (broker_t *self, zframe_t *from, const ff_proto_terrain_reply_t *reply)
{
    ff_buf_t out;
    ff_buf_init (&out, self->config.max_message);
    size_t size = 0;
    char *body = NULL;
    if (ff_proto_terrain_reply_encode (reply, &out) == 0 && !out.failed
        && (body = ff_buf_take (&out, &size)))
        broker_send_client_counted (self, from, FF_MDPC_FINAL, FF_SERVICE_TERRAIN, body, size);
    else
        broker_send_error (self, from, FF_SERVICE_TERRAIN, "", FF_PROTO_INTERNAL,
                           "the reply could not be encoded");
    ff_buf_free (&out);
}

_Static_assert(BROKER_STORE_CONNECTION_MAX >= BROKER_CLIENT_KEY_MAX,
               "the store keeps whole connection keys");

//  A get answers with up to length bytes that wait in the broker's send
//  queue until the connection reads them: refused busy when they would
//  take the connection, or the broker, past its bound (a client that asks
//  and never reads cannot fill the broker's memory).
static int
s_over_unsent (broker_t *self, const char *connection, uint64_t length, ff_proto_failure_t *failure)
{
    uint64_t mine = broker_unsent_of (self->unsent, connection);
    uint64_t all = broker_unsent_total (self->unsent);
    bool over_mine = mine + length > self->config.max_unsent;
    if (!over_mine && all + length <= self->config.max_unsent_total)
        return 0;
    return ff_proto_fail (
        failure, FF_PROTO_BUSY,
        "length: replies to %s hold %llu bytes not yet read, and %llu more would pass "
        "%s (%llu): read them, then retry",
        over_mine ? "this connection" : "all connections",
        (unsigned long long) (over_mine ? mine : all), (unsigned long long) length,
        over_mine ? "--max-unsent" : "--max-unsent-total",
        (unsigned long long) (over_mine ? self->config.max_unsent : self->config.max_unsent_total));
}

//  Run one store operation, filling reply (and *chunk, the bytes of a get,
//  which the caller frees). 0, or -1 with reply->failure.
static int
s_terrain_op (broker_t *self, const char *uploader, const char *connection,
              const ff_proto_terrain_request_t *request, ff_proto_terrain_reply_t *reply,
              uint8_t **chunk)
{
    ff_proto_failure_t *failure = &reply->failure;
    uint64_t size = 0;
    switch (request->op) {
        case FF_TERRAIN_OP_HAS:
            reply->has = broker_store_has (self->store, request->terrain, &reply->size);
            return 0;
        case FF_TERRAIN_OP_PUT:
            if (self->draining)
                return ff_proto_fail (failure, FF_PROTO_SHUTTING_DOWN, "the broker is stopping");
            return broker_store_put (self->store, uploader, connection, request->terrain,
                                     request->offset, request->total, request->data,
                                     request->data_length, zclock_mono (), &reply->received,
                                     &reply->complete, failure);
        case FF_TERRAIN_OP_GET:
            if (s_over_unsent (self, connection, request->length, failure))
                return -1;
            if (broker_store_get (self->store, request->terrain, request->offset, request->length,
                                  chunk, &reply->data_length, &size, failure))
                return -1;
            reply->size = size;
            reply->data = *chunk;
            return 0;
    }
    return ff_proto_fail (failure, FF_PROTO_BAD_REQUEST, "op: unknown");
}

//  A footfall.terrain request: has, put or get, answered with the codec's
//  terrain reply or an error body (job "": terrain requests carry none).
static void
s_terrain_request (broker_t *self, zframe_t *from, const void *body, size_t size)
{
    ff_proto_terrain_request_t request;
    memset (&request, 0, sizeof request);
    ff_err_t err;
    ff_err_clear (&err);
    if (ff_proto_terrain_request_decode (&request, body, size, &self->limits, &err)) {
        broker_send_error (self, from, FF_SERVICE_TERRAIN, "", ff_proto_decode_error_code (&err),
                           err.message);
        return;
    }
    char uploader[BROKER_CLIENT_KEY_MAX], connection[BROKER_CLIENT_KEY_MAX];
    broker_connection_key (from, connection);
    if (request.client[0])
        snprintf (uploader, sizeof uploader, "%s", request.client);
    else
        snprintf (uploader, sizeof uploader, "%s", connection);
    ff_proto_terrain_reply_t reply;
    memset (&reply, 0, sizeof reply);
    reply.op = request.op;
    uint8_t *chunk = NULL;
    if (s_terrain_op (self, uploader, connection, &request, &reply, &chunk) == 0) {
        reply.ok = true;
        s_send_terrain_reply (self, from, &reply);
    } else {
        if (request.op == FF_TERRAIN_OP_PUT) //  a bad upload is worth a line, a flood of them not
            broker_note (self, from, "upload of %s by %s refused: %s", request.terrain, uploader,
                         reply.failure.message);
        broker_send_error (self, from, FF_SERVICE_TERRAIN, "", reply.failure.code,
                           reply.failure.message);
    }
    free (chunk);
}

//  -------------------------------------------------------------------------
//  footfall.status and mmi.service

//  footfall.status: {"v":1} in, the status map out.
static void
s_status_request (broker_t *self, zframe_t *from, const void *body, size_t size)
{
    ff_err_t err;
    ff_err_clear (&err);
    if (ff_proto_status_request_decode (body, size, &self->limits, &err)) {
        broker_send_error (self, from, FF_SERVICE_STATUS, "", ff_proto_decode_error_code (&err),
                           err.message);
        return;
    }
    ff_buf_t out;
    if (broker_status_reply (self, &out) == 0)
        broker_send_client (self, from, FF_MDPC_FINAL, FF_SERVICE_STATUS, out.data, out.length);
    else
        broker_send_error (self, from, FF_SERVICE_STATUS, "", FF_PROTO_INTERNAL,
                           "the status is larger than --max-message");
    ff_buf_free (&out);
}

static void
s_mmi_request (broker_t *self, zframe_t *from, const void *body, size_t size)
{
    const char *answer = broker_status_mmi (body, size, broker_workers_count (self->workers));
    broker_send_client (self, from, FF_MDPC_FINAL, FF_SERVICE_MMI, answer, strlen (answer));
}

//  -------------------------------------------------------------------------
//  Framing

//  A peer's name as text every client can read back: printable ASCII kept,
//  any other byte written \xNN (a name is bytes; an error message is UTF-8).
static void
s_printable (const char *name, char *text, size_t text_size)
{
    size_t at = 0;
    for (const unsigned char *c = (const unsigned char *) name; *c && at + 5 <= text_size; c++) {
        if (*c >= 0x20 && *c < 0x7f && *c != '\\')
            text[at++] = (char) *c;
        else
            at += (size_t) snprintf (text + at, text_size - at, "\\x%02x", *c);
    }
    text[at] = 0;
}

void
broker_client_message (broker_t *self, zframe_t *from, broker_msg_t *msg)
{
    //  routing id, "MDPC02", command, service, body
    if (msg->total != 5) {
        char why[64];
        snprintf (why, sizeof why, "%zu frames, not 5", msg->total);
        broker_note (self, from, "client message dropped: %s", why);
        return;
    }
    if (broker_msg_size (msg, 2) != 1 || broker_msg_data (msg, 2)[0] != FF_MDPC_REQUEST) {
        broker_note (self, from, "client message dropped: not a REQUEST (command 0x01)");
        return;
    }
    size_t service_size = broker_msg_size (msg, 3);
    const uint8_t *service_data = broker_msg_data (msg, 3);
    if (service_size == 0 || service_size > S_SERVICE_MAX
        || memchr (service_data, 0, service_size)) {
        broker_note (self, from,
                     "client message dropped: the service name is empty, too long or holds a NUL");
        return;
    }
    char service[S_SERVICE_MAX + 1];
    memcpy (service, service_data, service_size);
    service[service_size] = 0;
    const void *body = broker_msg_data (msg, 4);
    size_t size = broker_msg_size (msg, 4);
    if (self->config.verbose)
        broker_log ("<- %s request, %zu bytes", service, size);

    if (strcmp (service, FF_SERVICE_WALK) == 0 || strcmp (service, FF_SERVICE_QUERY) == 0)
        s_job_request (self, from, service, body, size);
    else if (strcmp (service, FF_SERVICE_TERRAIN) == 0)
        s_terrain_request (self, from, body, size);
    else if (strcmp (service, FF_SERVICE_STATUS) == 0)
        s_status_request (self, from, body, size);
    else if (strcmp (service, FF_SERVICE_MMI) == 0)
        s_mmi_request (self, from, body, size);
    else {
        char job[FF_JOB_ID_MAX], message[320], name[4 * S_SERVICE_MAX + 1];
        ff_proto_peek_job (body, size, job);
        s_printable (service, name, sizeof name);
        snprintf (message, sizeof message, "service: no service named '%.255s'", name);
        broker_send_error (self, from, service, job, FF_PROTO_UNKNOWN_SERVICE, message);
    }
}
