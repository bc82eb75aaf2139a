/*  broker_internal.h - what the broker's own files share: the actor's
    state, the wire helpers, and the handlers of each kind of traffic.
    Nothing outside broker/ includes this.

    broker.c           the actor: start, the poll loop, ticks, the pipe, drain
    broker_wire.c      a bounded receive, non-blocking sends, MDP replies
    broker_clients.c   client requests: jobs, the store, status, mmi
    broker_dispatch.c  worker traffic, and the dispatch of jobs to workers
    broker_curve.c     --curve: the CURVE server, the ZAP handler, refusals logged
*/
#ifndef BROKER_INTERNAL_H_INCLUDED
#define BROKER_INTERNAL_H_INCLUDED

#include "broker.h"
#include "broker_http.h"
#include "broker_jobs.h"
#include "broker_store.h"
#include "broker_unsent.h"
#include "broker_workers.h"
#include "ff_buf.h"
#include "ff_curve.h"
#include "ff_proto.h"

#include <czmq.h>
#include <stdbool.h>
#include <stdint.h>

typedef struct
{
    broker_config_t config;
    ff_proto_limits_t limits;
    zsock_t *router;
    zactor_t *zap;      //  --curve: the ZAP handler (broker_zap.h), allowing --allow's keys
    zactor_t *refusals; //  --curve: logs the peers whose handshake failed
    char endpoint[256];
    broker_store_t *store;
    broker_jobs_t *jobs;
    broker_workers_t *workers;
    broker_unsent_t *unsent; //  reply bytes given to ZeroMQ, by connection
    int64_t started;
    int64_t next_tick;
    bool draining;
    int64_t drain_deadline;
    uint64_t cache_hits, cache_misses;
    int64_t notes_second; //  broker_note's rate limit: the current second,
    unsigned notes;       //  the lines written in it,
    uint64_t notes_held;  //  and the lines held back since the last one written
    broker_http_t *http;  //  --http: the dashboard, fed a snapshot at next_publish
    int64_t next_publish;
    bool publish_failed; //  the last snapshot could not be made
} broker_t;

//  The footfall.status reply (PROTOCOL.md §4.5) as it is now: what a
//  client asking gets, and what the dashboard shows. out is initialised
//  here (bounded by --max-message) and the caller frees it, also after -1,
//  which says the reply did not fit.
int broker_status_reply (broker_t *self, ff_buf_t *out);

//  -------------------------------------------------------------------------
//  broker_wire.c

//  A message read from the ROUTER, at most BROKER_FRAMES_MAX frames kept:
//  a message with more is read to its end and its count noted, so the
//  broker's own tables never hold more. (libzmq itself holds a multipart
//  message whole before the broker can read any of it: docs/broker.md.)
#define BROKER_FRAMES_MAX 8

typedef struct
{
    zmq_msg_t frames[BROKER_FRAMES_MAX];
    size_t kept;  //  frames held in `frames`
    size_t total; //  frames the message had
} broker_msg_t;

//  Read one whole message without waiting. 0, or -1 with errno EAGAIN when
//  there was none (another errno when the socket failed, EINTR when a
//  signal cut the read short); the message is then empty.
int broker_msg_recv (broker_msg_t *self, zsock_t *socket);

//  Release the frames.
void broker_msg_close (broker_msg_t *self);

//  Frame i's bytes and size (i < kept).
const uint8_t *broker_msg_data (broker_msg_t *self, size_t i);
size_t broker_msg_size (broker_msg_t *self, size_t i);

//  True when frame i is exactly `text` (no terminator on the wire).
bool broker_msg_is (broker_msg_t *self, size_t i, const char *text);

//  One frame to send.
typedef struct
{
    const void *data;
    size_t size;
} broker_part_t;

//  Send parts to the peer `to` (a routing id) without blocking. 0, or -1
//  with errno EHOSTUNREACH when the peer is gone, EAGAIN when its queue is
//  full: nothing was sent, and the broker carries on.
int broker_send (broker_t *self, zframe_t *to, const broker_part_t *parts, size_t count);

//  A PARTIAL or FINAL to a client: MDPC02, command, service, body.
int broker_send_client (broker_t *self, zframe_t *to, uint8_t command, const char *service,
                        const void *body, size_t size);

//  The same with a body the broker made (malloc'ed, taken): given to
//  ZeroMQ uncopied and counted against the connection (broker_unsent.h)
//  until it is written out.
int broker_send_client_counted (broker_t *self, zframe_t *to, uint8_t command, const char *service,
                                void *body, size_t size);

//  The same with a body received from a worker (a frame of a broker_msg_t)
//  or kept in the results cache, sent on without copying it (a walk's
//  output is tens of kilobytes, and every waiter of the job gets it), and
//  counted against the connection like the above.
int broker_forward_client (broker_t *self, zframe_t *to, uint8_t command, const char *service,
                           zmq_msg_t *body);

//  A FINAL carrying an error body (ff_proto_error_encode).
int broker_send_error (broker_t *self, zframe_t *to, const char *service, const char *job,
                       ff_proto_error_t code, const char *message);

//  A command without frames to a worker (HEARTBEAT, DISCONNECT).
int broker_send_worker (broker_t *self, zframe_t *to, uint8_t command);

//  Log a line about a peer (its routing id in hex, then the text): a peer
//  dropped, refused or declared dead. At most BROKER_NOTES_PER_SECOND lines
//  a second, so a peer that floods nonsense cannot flood the log too; the
//  next line written says how many were held back.
#define BROKER_NOTES_PER_SECOND 20
void broker_note (broker_t *self, zframe_t *peer, const char *format, ...)
    __attribute__ ((format (printf, 3, 4)));

//  The fairness and upload key of a connection that names no client: "@"
//  and its routing id in hex (the hash of it, when long).
void broker_connection_key (zframe_t *routing_id, char key[BROKER_CLIENT_KEY_MAX]);

//  -------------------------------------------------------------------------
//  broker_clients.c

//  A message whose first frame after the routing id is "MDPC02". A
//  malformed one is dropped with a log line; a REQUEST is answered.
void broker_client_message (broker_t *self, zframe_t *from, broker_msg_t *msg);

//  Answer every waiter of a job with an error FINAL.
void broker_fail_waiters (broker_t *self, broker_job_t *job, ff_proto_error_t code,
                          const char *message);

//  -------------------------------------------------------------------------
//  broker_dispatch.c

//  A message whose first frame after the routing id is "MDPW02".
void broker_worker_message (broker_t *self, zframe_t *from, broker_msg_t *msg);

//  Give queued jobs to idle workers, while there are both (not when draining).
void broker_dispatch (broker_t *self);

//  A job whose worker is gone: back to the head of its queue, or, while
//  draining, answered shutting_down and dropped. A job whose workers died
//  under it BROKER_MAX_RUNS times is answered `internal` and dropped.
#define BROKER_MAX_RUNS 5
//  true when the job was queued again (false: none, or it was ended: the
//  broker is stopping, or its workers died on it too often).
bool broker_requeue (broker_t *self, broker_job_t *job);

//  The heartbeat tick: purge every expired worker (their jobs requeued),
//  heartbeat the rest (forgetting those the socket says are gone).
void broker_tick_workers (broker_t *self, int64_t now);

//  Send DISCONNECT to every worker and forget them (the end of a drain).
//  Running jobs must have been ended first.
void broker_disconnect_all (broker_t *self);

//  -------------------------------------------------------------------------
//  CURVE (broker_curve.c)

//  --curve's options checked: the certificate with its secret key (into
//  *cert when not NULL; wiped on failure), and --allow a directory. 0, or
//  -1 with why (naming the option and the file) in error.
int broker_curve_check (const broker_config_t *config, ff_curve_cert_t *cert, char *error,
                        size_t error_size);

//  Make the unbound ROUTER a CURVE server with the broker's certificate,
//  with the ZAP handler (broker_zap.h) allowing the public certificates in
//  --allow (read again within a second of a change; an empty directory
//  allows no one), and the refusals logged. 0, or -1 with error.
int broker_curve_setup (broker_t *self, char *error, size_t error_size);

//  Stop logging refusals (before the ROUTER and the ZAP handler are
//  destroyed: the ROUTER first, so that it is never without a handler).
void broker_curve_stop (broker_t *self);

//  True when a bound endpoint (as zsock_last_endpoint resolves it) reaches
//  only this host: loopback TCP, ipc, inproc.
bool broker_endpoint_is_local (const char *endpoint);

#endif
