/*  broker_zap.c - the ZAP handler: a REP socket at inproc://zeromq.zap.01
    answering libzmq's requests from the keys of broker_allowed.c. The
    shape is czmq's zauth's; every frame is checked here before use.
*/
#include "broker_zap.h"
#include "broker_allowed.h"
#include "broker_log.h"

#include <errno.h>
#include <string.h>

typedef struct
{
    zsock_t *pipe;
    zsock_t *handler;
    broker_allowed_t *allowed;
    int64_t next_check;      //  the once-a-second check, in zclock_usecs
    int64_t next_miss_check; //  the earliest check for a key not held
    char error[256];         //  why the handler did not start; "" when it did
} s_zap_t;

//  -------------------------------------------------------------------------
//  The directory

//  When a check of the directory is made.
typedef enum
{
    S_WHEN_DUE,  //  once a second: new keys, keys removed, and their notes
    S_ON_A_MISS, //  for a key not held: a certificate just copied in lets
                 //  its owner in at the first try, as zauth did
    S_NOW        //  the "KEYS" command, and the start
} s_when_t;

//  Read the directory again when it changed. Each check is followed by a
//  pause ten times as long as it took (a check for a miss waits that
//  long, the periodic one at least a second), so that a huge directory,
//  or a flood of handshakes with unknown keys, costs at most a tenth of
//  the handler's time.
static void
s_check (s_zap_t *self, s_when_t when)
{
    int64_t start = zclock_usecs ();
    if ((when == S_WHEN_DUE && start < self->next_check)
        || (when == S_ON_A_MISS && start < self->next_miss_check))
        return;
    if (broker_allowed_changed (self->allowed))
        broker_allowed_read (self->allowed);
    int64_t pause = (zclock_usecs () - start) * 10;
    self->next_miss_check = start + pause;
    self->next_check =
        start + (pause > BROKER_ZAP_CHECK_MS * 1000 ? pause : BROKER_ZAP_CHECK_MS * 1000);
}

//  -------------------------------------------------------------------------
//  Requests

//  True when the frame holds exactly the text.
static bool
s_frame_is (zframe_t *frame, const char *text)
{
    size_t length = strlen (text);
    return frame && zframe_size (frame) == length
           && memcmp (zframe_data (frame), text, length) == 0;
}

//  The answer to one request (RFC 27 §"ZAP request"): its status code, the
//  text, and the user id when allowed (user, 41 bytes).
static const char *
s_judge (s_zap_t *self, zmsg_t *request, const char **text, char user[41])
{
    enum
    {
        S_VERSION,    //  "1.0"
        S_ID,         //  echoed in the reply
        S_DOMAIN,     //  the socket's ZMQ_ZAP_DOMAIN
        S_ADDRESS,    //  the peer's IP address (not used)
        S_ROUTING_ID, //  the peer's ZMQ_ROUTING_ID (not used)
        S_MECHANISM,  //  "NULL", "PLAIN", "CURVE" or "GSSAPI"
        S_CREDENTIALS //  CURVE: one frame, the client's 32-byte public key
    };
    zframe_t *frames[S_CREDENTIALS + 1] = {NULL};
    size_t count = zmsg_size (request);
    zframe_t *frame = zmsg_first (request);
    for (size_t i = 0; frame && i < S_CREDENTIALS + 1; i++, frame = zmsg_next (request))
        frames[i] = frame;
    user[0] = '\0';
    if (count < S_CREDENTIALS) {
        *text = "a ZAP request has at least 6 frames";
        return "500";
    }
    if (!s_frame_is (frames[S_VERSION], "1.0")) {
        *text = "ZAP version 1.0 only";
        return "500";
    }
    if (!s_frame_is (frames[S_MECHANISM], "CURVE")) {
        *text = "only CURVE clients are allowed";
        return "400";
    }
    if (count != S_CREDENTIALS + 1 || zframe_size (frames[S_CREDENTIALS]) != 32) {
        *text = "a CURVE request has one credential, a 32-byte key";
        return "500";
    }
    if (!s_frame_is (frames[S_DOMAIN], BROKER_ZAP_DOMAIN)) {
        *text = "not the " BROKER_ZAP_DOMAIN " domain";
        return "400";
    }
    s_check (self, S_WHEN_DUE);
    const uint8_t *key = zframe_data (frames[S_CREDENTIALS]);
    if (!broker_allowed_has (self->allowed, key))
        s_check (self, S_ON_A_MISS);
    if (!broker_allowed_has (self->allowed, key)) {
        *text = "its key is not among --allow's certificates";
        return "400";
    }
    zmq_z85_encode (user, key, 32);
    *text = "OK";
    return "200";
}

//  Receive one request and answer it. A REP socket must answer each
//  request before it takes the next, so even nonsense gets its 500 (with
//  its request id when it had one); libzmq drops a reply it did not ask.
static void
s_answer (s_zap_t *self)
{
    zmsg_t *request = zmsg_recv (self->handler);
    if (!request)
        return; //  interrupted: the request, if any, is still there
    const char *text = "";
    char user[41];
    const char *code = s_judge (self, request, &text, user);
    if (streq (code, "500"))
        broker_log ("ZAP: a malformed request (%zu frames) answered 500: %s", zmsg_size (request),
                    text);
    zframe_t *id = zmsg_first (request) ? zmsg_next (request) : NULL;
    zmsg_t *reply = zmsg_new ();
    if (reply) {
        zmsg_addstr (reply, "1.0");
        zmsg_addmem (reply, id ? zframe_data (id) : NULL, id ? zframe_size (id) : 0);
        zmsg_addstr (reply, code);
        zmsg_addstr (reply, text);
        zmsg_addstr (reply, user);
        zmsg_addmem (reply, NULL, 0); //  no metadata
        if (zmsg_send (&reply, self->handler))
            zmsg_destroy (&reply);
    }
    zmsg_destroy (&request);
}

//  -------------------------------------------------------------------------
//  The actor

//  One command from the pipe; -1 at $TERM (or when the pipe is gone).
static int
s_command (s_zap_t *self)
{
    zmsg_t *msg = zmsg_recv (self->pipe);
    if (!msg)
        return zmq_errno () == ETERM ? -1 : 0;
    char *command = zmsg_popstr (msg);
    int rc = 0;
    if (command && streq (command, "$TERM"))
        rc = -1;
    else if (self->error[0])
        zstr_sendf (self->pipe, "!%s", self->error);
    else if (command && streq (command, "KEYS")) {
        s_check (self, S_NOW);
        zstr_sendf (self->pipe, "%zu", broker_allowed_size (self->allowed));
    } else
        zstr_sendf (self->pipe, "!unknown command");
    zstr_free (&command);
    zmsg_destroy (&msg);
    return rc;
}

//  Answer requests and commands until $TERM. A poll that returns nothing
//  (a timeout, a signal) is only a chance to check the directory: ending
//  here would leave the ROUTER with no handler, which lets every key in.
static void
s_run (s_zap_t *self)
{
    zpoller_t *poller = zpoller_new (self->pipe, self->error[0] ? NULL : self->handler, NULL);
    if (!poller) {
        //  Still bound, answering nothing: handshakes wait and fail, none
        //  is let in unasked.
        broker_log ("ZAP: cannot poll: %s: no CURVE handshake will finish",
                    zmq_strerror (zmq_errno ()));
        while (s_command (self) == 0)
            ;
        return;
    }
    zpoller_set_nonstop (poller, true);
    while (true) {
        int64_t wait = (self->next_check - zclock_usecs () + 999) / 1000;
        void *which = zpoller_wait (poller, self->error[0] ? -1 : wait > 0 ? (int) wait : 0);
        if (which == self->pipe) {
            if (s_command (self))
                break;
        } else if (which == self->handler)
            s_answer (self);
        else if (!zpoller_expired (poller) && zmq_errno () == ETERM)
            break; //  the context is ending: nothing is left to guard
        if (!self->error[0])
            s_check (self, S_WHEN_DUE);
    }
    zpoller_destroy (&poller);
}

void
broker_zap_actor (zsock_t *pipe, void *allow_dir)
{
    s_zap_t self = {.pipe = pipe};
    self.allowed = broker_allowed_new ((const char *) allow_dir, 0, NULL, NULL);
    self.handler = zsock_new (ZMQ_REP);
    if (!self.allowed || !self.handler)
        snprintf (self.error, sizeof self.error, "the ZAP handler: out of memory");
    else if (zsock_bind (self.handler, "%s", BROKER_ZAP_ENDPOINT))
        snprintf (self.error, sizeof self.error,
                  "the ZAP handler cannot bind %s: %s (another one runs in this process)",
                  BROKER_ZAP_ENDPOINT, zmq_strerror (zmq_errno ()));
    else
        s_check (&self, S_NOW); //  the keys are there before the first handshake
    zsock_signal (pipe, 0);
    s_run (&self);
    if (self.handler && !self.error[0])
        zsock_unbind (self.handler, "%s", BROKER_ZAP_ENDPOINT);
    zsock_destroy (&self.handler);
    broker_allowed_destroy (&self.allowed);
}

zactor_t *
broker_zap_start (const char *allow_dir, char *error, size_t error_size)
{
    zactor_t *actor = zactor_new (broker_zap_actor, (void *) allow_dir);
    if (!actor) {
        snprintf (error, error_size, "cannot start the ZAP handler's thread");
        return NULL;
    }
    zstr_send (actor, "KEYS");
    char *reply = zstr_recv (actor);
    if (!reply || reply[0] == '!') {
        snprintf (error, error_size, "%s", reply ? reply + 1 : "the ZAP handler did not answer");
        zstr_free (&reply);
        zactor_destroy (&actor);
        return NULL;
    }
    zstr_free (&reply);
    return actor;
}
