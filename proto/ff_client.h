/*  ff_client.h - a Majordomo (MDP/0.2) client of the Footfall broker.

    The thesis' Maya client lost its server and crashed Maya. This one cannot
    hang and cannot crash on a lost broker: every wait has a deadline, a
    request that gets no reply within it is sent again on a new socket (the
    "lazy pirate" recovery of the ZeroMQ guide), with the same job id so the
    broker runs it once, and after the last attempt the call fails with
    FF_EUNAVAILABLE and a message saying what it tried.

    Calls are synchronous (ff_client_call) or, for batches, pipelined
    (ff_client_send, then ff_client_recv matching replies by job id). Bodies
    are built and read with the codec (ff_proto.h); this class moves frames.
*/
#ifndef FF_CLIENT_H_INCLUDED
#define FF_CLIENT_H_INCLUDED

#include "ff_buf.h"
#include "ff_curve.h"
#include "ff_error.h"
#include "ff_proto.h"
#include "ff_terrain.h"

typedef struct ff_client ff_client_t;

//  What a call is waiting for, as ff_client_call sees it: told to a wait
//  callback (below) so that a user at a terminal is not left in silence.
typedef enum
{
    FF_CLIENT_CONNECTING, //  no TCP connection yet, none refused
    FF_CLIENT_REFUSED,    //  the last connection attempt was refused (or failed)
    FF_CLIENT_CONNECTED   //  connected: the broker has the request, no reply yet
} ff_client_state_t;

typedef struct
{
    const char *endpoint, *service;
    int attempt, attempts; //  this attempt (from 1) of how many
    int64_t waited_ms;     //  in this attempt
    int timeout_ms;        //  an attempt's whole wait
    ff_client_state_t state;
    int refusals; //  connection attempts refused in this call
} ff_client_wait_t;

//  Called about every 250 ms while ff_client_call waits (first after 250 ms,
//  and at once when the state changes), and once with wait NULL when the
//  wait is over (to clear a status line).
typedef void (ff_client_wait_fn) (void *arg, const ff_client_wait_t *wait);

typedef struct
{
    const char *endpoint; //  the broker, e.g. tcp://127.0.0.1:5555
    int timeout_ms;       //  wait for a reply this long per attempt (default 10,000)
    int attempts;         //  send a request at most this many times (default 3)
    size_t max_message;   //  the socket's ZMQ_MAXMSGSIZE (default: the protocol's)
    const char *client;   //  the fairness key; NULL: one made for this process
    //  CURVE (docs/security.md): all three, as Z85 text (40 characters), or
    //  all NULL for a plain connection. Every socket the client opens, the
    //  first and each after a reconnect, is a CURVE client with them.
    const char *curve_public_key; //  this client's certificate
    const char *curve_secret_key;
    const char *curve_server_key; //  the broker's public key
    ff_client_wait_fn *on_wait;   //  NULL: wait in silence
    void *wait_arg;
} ff_client_options_t;

ff_client_options_t ff_client_options_default (void);

//  A client connected (lazily: ZeroMQ connects in the background) to the
//  broker. NULL with err filled when the endpoint is malformed (an endpoint
//  without a scheme, "localhost:5555", is told to try "tcp://localhost:5555").
//  A socket monitor watches each socket's connection, so that a refused
//  connection is told as refused.
ff_client_t *ff_client_new (const ff_client_options_t *options, ff_err_t *err);

void ff_client_destroy (ff_client_t **self_p);

//  The fairness key this client sends ("client" in every body).
const char *ff_client_name (const ff_client_t *self);

//  A fresh job id: 32 random hex digits.
void ff_client_new_job (char job[FF_JOB_ID_MAX]);

//  Send `body` to `service` and wait for its FINAL, retrying as described
//  above. job is the request's job id, or NULL for services without one
//  (footfall.terrain, footfall.status, mmi.service): a FINAL for another job
//  is an old reply and is skipped. On success *reply holds the FINAL's body
//  (which may itself be an error body: read it with the codec). -1 with
//  FF_EUNAVAILABLE when no reply came in any attempt, or at once after the
//  first attempt when every connection in it was refused (nothing listens
//  at the endpoint: the message says so; waiting longer would not help).
int ff_client_call (ff_client_t *self, const char *service, const char *job, const ff_buf_t *body,
                    ff_buf_t *reply, ff_err_t *err);

//  Pipelining, for batches: send a request without waiting...
int ff_client_send (ff_client_t *self, const char *service, const ff_buf_t *body, ff_err_t *err);

//  ...and take the next FINAL that arrives within timeout_ms: 0 with *reply
//  and *service (the service it answers), 1 when nothing came, -1 on error.
int ff_client_recv (ff_client_t *self, int timeout_ms, ff_buf_t *reply, char service[64],
                    ff_err_t *err);

//  Drop the socket and open a new one (after a silence: the broker may have
//  restarted). Replies to requests sent on the old socket are lost: resend
//  what is still pending.
void ff_client_reconnect (ff_client_t *self);

//  Make sure the broker's store holds the terrain: ask, and when it does not,
//  upload its canonical binary form in chunks. *uploaded tells which. A
//  progress callback (may be NULL) sees the fraction sent.
typedef void (ff_client_progress_fn) (void *arg, double fraction);
int ff_client_ensure_terrain (ff_client_t *self, const ff_terrain_t *terrain, const char *id,
                              bool *uploaded, ff_client_progress_fn *progress, void *arg,
                              ff_err_t *err);

//  Read an error out of a reply body: 0 and *ok when the body is a reply,
//  with the failure's code and message when !*ok.
int ff_client_reply_status (const ff_buf_t *reply, bool *ok, ff_proto_failure_t *failure,
                            ff_err_t *err);

#endif
