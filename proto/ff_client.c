/*  ff_client.c - the MDP/0.2 client: deadlines, retries, reconnection. */
#include "ff_client.h"
#include "ff_mp.h"
#include "ff_terrain_io.h"

#include <czmq.h>
#include <errno.h>
#include <sodium.h>
#include <string.h>
#include <unistd.h>

//  Bytes of terrain sent in one put: well under the protocol's chunk limit.
//  A broker configured with a smaller --max-chunk answers too_large: the
//  chunk is halved and sent again, down to S_CHUNK_MIN.
#define S_CHUNK (1 << 20)
#define S_CHUNK_MIN (64 << 10)
//  Messages a socket holds each way before a send fails (a batch in flight).
#define S_QUEUE_MAX 100000
//  What a CURVE client that hears nothing should check.
#define S_CURVE_HINT                                                                               \
    " (its public certificate in the broker's --allow directory, and --server-key the broker's "   \
    "public certificate)"

struct ff_client
{
    ff_client_options_t options;
    char endpoint[1024];
    char name[FF_JOB_ID_MAX];
    zsock_t *socket;
    zsock_t *monitor;    //  the socket's monitor (NULL when it could not be made)
    unsigned sockets;    //  opened so far: names each monitor's endpoint
    bool connected;      //  the socket's connection is up
    bool ever_connected; //  it was, at some time since the socket opened
    bool refused;        //  its last connection attempt was refused
    int refusals;        //  connection attempts refused since the socket opened
    bool curve;
    ff_curve_cert_t cert;
    char server_key[FF_CURVE_KEY_TXT];
};

ff_client_options_t
ff_client_options_default (void)
{
    ff_client_options_t options = {
        .endpoint = "tcp://127.0.0.1:5555", .timeout_ms = 10000, .attempts = 3};
    return options;
}

//  A fairness key for this process: its host and pid, in the job id alphabet.
static void
s_default_name (char name[FF_JOB_ID_MAX])
{
    char host[64] = "host";
    gethostname (host, sizeof host - 1);
    host[sizeof host - 1] = '\0';
    snprintf (name, FF_JOB_ID_MAX, "%.40s-%ld", host, (long) getpid ());
    for (char *c = name; *c; c++)
        if (!((*c >= 'a' && *c <= 'z') || (*c >= 'A' && *c <= 'Z') || (*c >= '0' && *c <= '9')
              || *c == '-' || *c == '_' || *c == '.'))
            *c = '_';
}

//  Watch the socket's connection: its monitor's events say whether a TCP
//  connection is up, or its attempts are refused (libzmq reports a failed
//  connect as ZMQ_EVENT_CONNECT_RETRIED, before the next try). Without a
//  monitor the client still works; it only cannot tell refused from silent.
static void
s_monitor_open (ff_client_t *self)
{
    char endpoint[96];
    snprintf (endpoint, sizeof endpoint, "inproc://ff-client-monitor-%p-%u", (void *) self,
              ++self->sockets);
    self->connected = self->ever_connected = self->refused = false;
    self->refusals = 0;
    int events = ZMQ_EVENT_CONNECTED | ZMQ_EVENT_CONNECT_RETRIED | ZMQ_EVENT_DISCONNECTED;
    if (zmq_socket_monitor (zsock_resolve (self->socket), endpoint, events) != 0)
        return;
    self->monitor = zsock_new (ZMQ_PAIR);
    if (self->monitor && zsock_connect (self->monitor, "%s", endpoint) != 0)
        zsock_destroy (&self->monitor);
    if (self->monitor)
        zsock_set_linger (self->monitor, 0);
    else
        zmq_socket_monitor (zsock_resolve (self->socket), NULL, 0);
}

//  Read the monitor's events so far. Each is two frames: 6 bytes (the
//  event, 16 bits, and a value, 32 bits, in host order) and the endpoint.
static void
s_monitor_read (ff_client_t *self)
{
    if (!self->monitor)
        return;
    void *handle = zsock_resolve (self->monitor);
    for (;;) {
        zmq_msg_t frame;
        zmq_msg_init (&frame);
        if (zmq_msg_recv (&frame, handle, ZMQ_DONTWAIT) < 0) {
            zmq_msg_close (&frame);
            return;
        }
        uint16_t event = 0;
        if (zmq_msg_size (&frame) == 6)
            memcpy (&event, zmq_msg_data (&frame), sizeof event);
        bool more = zmq_msg_more (&frame);
        zmq_msg_close (&frame);
        while (more) { //  the endpoint frame, not needed
            zmq_msg_init (&frame);
            more = zmq_msg_recv (&frame, handle, ZMQ_DONTWAIT) >= 0 && zmq_msg_more (&frame);
            zmq_msg_close (&frame);
        }
        if (event == ZMQ_EVENT_CONNECT_RETRIED) {
            self->refused = !self->connected;
            self->refusals++;
        } else if (event == ZMQ_EVENT_CONNECTED) {
            self->connected = self->ever_connected = true;
            self->refused = false;
        } else if (event == ZMQ_EVENT_DISCONNECTED)
            self->connected = false;
    }
}

static void
s_close (ff_client_t *self)
{
    if (self->socket && self->monitor)
        zmq_socket_monitor (zsock_resolve (self->socket), NULL, 0);
    zsock_destroy (&self->monitor);
    zsock_destroy (&self->socket);
}

//  An endpoint with no scheme ("localhost:5555") is most likely a TCP one.
static int
s_bad_endpoint (ff_client_t *self, ff_err_t *err)
{
    if (!strstr (self->endpoint, "://"))
        return ff_err_set (err, FF_EINVAL,
                           "cannot connect to '%s': not a ZeroMQ endpoint (no scheme): did you "
                           "mean tcp://%s?",
                           self->endpoint, self->endpoint);
    return ff_err_set (err, FF_EINVAL, "cannot connect to '%s': not a ZeroMQ endpoint",
                       self->endpoint);
}

static int
s_open (ff_client_t *self, ff_err_t *err)
{
    self->socket = zsock_new (ZMQ_DEALER);
    if (!self->socket)
        return ff_err_set (err, FF_EINTERNAL, "cannot create a socket");
    zsock_set_linger (self->socket, 0);
    zsock_set_maxmsgsize (self->socket, (int) self->options.max_message);
    zsock_set_rcvhwm (self->socket, S_QUEUE_MAX);
    zsock_set_sndhwm (self->socket, S_QUEUE_MAX);
    //  A DEALER queues while the broker is away, up to its high-water mark;
    //  past it a send would block for ever: fail at once instead.
    zsock_set_sndtimeo (self->socket, 0);
    if (self->curve)
        ff_curve_client_apply (self->socket, &self->cert, self->server_key);
    s_monitor_open (self);
    if (zsock_connect (self->socket, "%s", self->endpoint) != 0) {
        s_close (self);
        return s_bad_endpoint (self, err);
    }
    return 0;
}

ff_client_t *
ff_client_new (const ff_client_options_t *options, ff_err_t *err)
{
    ff_client_t *self = calloc (1, sizeof *self);
    if (!self) {
        ff_err_set (err, FF_ENOMEM, "out of memory");
        return NULL;
    }
    self->options = options ? *options : ff_client_options_default ();
    if (self->options.timeout_ms <= 0)
        self->options.timeout_ms = 10000;
    if (self->options.attempts <= 0)
        self->options.attempts = 1;
    if (!self->options.max_message)
        self->options.max_message = ff_proto_limits_default ().max_message;
    snprintf (self->endpoint, sizeof self->endpoint, "%s",
              self->options.endpoint ? self->options.endpoint : "tcp://127.0.0.1:5555");
    if (self->options.client && ff_proto_job_id_is_valid (self->options.client))
        snprintf (self->name, sizeof self->name, "%s", self->options.client);
    else
        s_default_name (self->name);
    self->options.endpoint = self->endpoint;
    self->options.client = self->name;
    const char *keys[] = {self->options.curve_public_key, self->options.curve_secret_key,
                          self->options.curve_server_key};
    int given = 0;
    for (int i = 0; i < 3; i++)
        given += keys[i] != NULL;
    for (int i = 0; i < 3 && given == 3; i++)
        if (strlen (keys[i]) != FF_CURVE_KEY_TXT - 1 || !zmq_z85_decode ((uint8_t[32]){0}, keys[i]))
            given = -1;
    if (given != 0 && given != 3) {
        ff_err_set (err, FF_EINVAL,
                    "CURVE: a public key, a secret key and the server's key, each 40 Z85 "
                    "characters, are needed");
        free (self);
        return NULL;
    }
    self->curve = given == 3;
    if (self->curve) {
        snprintf (self->cert.public_key, sizeof self->cert.public_key, "%s", keys[0]);
        snprintf (self->cert.secret_key, sizeof self->cert.secret_key, "%s", keys[1]);
        snprintf (self->server_key, sizeof self->server_key, "%s", keys[2]);
    }
    self->options.curve_public_key = self->options.curve_secret_key =
        self->options.curve_server_key = NULL;
    if (s_open (self, err)) {
        ff_curve_cert_wipe (&self->cert);
        free (self);
        return NULL;
    }
    return self;
}

void
ff_client_destroy (ff_client_t **self_p)
{
    if (self_p && *self_p) {
        ff_client_t *self = *self_p;
        s_close (self);
        ff_curve_cert_wipe (&self->cert);
        free (self);
        *self_p = NULL;
    }
}

const char *
ff_client_name (const ff_client_t *self)
{
    return self->name;
}

void
ff_client_new_job (char job[FF_JOB_ID_MAX])
{
    if (sodium_init () < 0)
        abort (); //  no randomness at all: nothing safe can be done
    uint8_t random[16];
    randombytes_buf (random, sizeof random);
    sodium_bin2hex (job, FF_JOB_ID_MAX, random, sizeof random);
}

void
ff_client_reconnect (ff_client_t *self)
{
    s_close (self);
    s_open (self, NULL);
}

int
ff_client_send (ff_client_t *self, const char *service, const ff_buf_t *body, ff_err_t *err)
{
    if (!self->socket && s_open (self, err))
        return -1;
    zmsg_t *msg = zmsg_new ();
    zmsg_addstr (msg, FF_MDP_CLIENT);
    uint8_t command = FF_MDPC_REQUEST;
    zmsg_addmem (msg, &command, 1);
    zmsg_addstr (msg, service);
    zmsg_addmem (msg, body->data ? body->data : "", body->length);
    if (zmsg_send (&msg, self->socket) != 0) {
        int why = errno;
        zmsg_destroy (&msg);
        //  With CURVE, a refused handshake leaves no connection to queue on.
        if (why == EAGAIN && self->curve)
            return ff_err_set (err, FF_EUNAVAILABLE,
                               "%s: the request cannot be sent: the broker refused this client's "
                               "CURVE handshake%s, or %d requests already wait",
                               self->endpoint, S_CURVE_HINT, S_QUEUE_MAX);
        //  EAGAIN also when no connection has completed: a plain client of a
        //  CURVE broker is refused at its greeting, and can be before it sends.
        if (why == EAGAIN)
            return ff_err_set (err, FF_EUNAVAILABLE,
                               "%s: the request cannot be sent: no connection to the broker "
                               "completed (a broker run with --curve answers only CURVE "
                               "clients: docs/security.md), or %d requests already wait",
                               self->endpoint, S_QUEUE_MAX);
        return ff_err_set (err, FF_EUNAVAILABLE, "cannot send to %s: %s", self->endpoint,
                           zmq_strerror (why));
    }
    return 0;
}

//  Wait up to timeout_ms for one message; a well-formed FINAL fills reply and
//  service and returns 0; PARTIALs and malformed messages are skipped (and
//  the wait goes on); 1 when the time ran out.
//
//  It waits inside the receive (a receive timeout), not in zmq_poll and then
//  a receive: zmq_poll asks the socket for ZMQ_EVENTS before and after it
//  waits, two system calls each, and the receive then finds what it found.
int
ff_client_recv (ff_client_t *self, int timeout_ms, ff_buf_t *reply, char service[64], ff_err_t *err)
{
    (void) err;
    int64_t deadline = zclock_mono () + timeout_ms;
    for (;;) {
        int64_t left = deadline - zclock_mono ();
        if (left < 0)
            return 1;
        zsock_set_rcvtimeo (self->socket, (int) left);
        zmsg_t *msg = zmsg_recv (self->socket);
        if (!msg && errno != EAGAIN && errno != EINTR)
            return 1; //  the context is gone
        if (!msg)
            continue; //  the time ran out (the loop's next look says so), or a signal
        zframe_t *header = zmsg_first (msg), *command = zmsg_next (msg);
        zframe_t *name = zmsg_next (msg), *body = zmsg_next (msg);
        bool final = zmsg_size (msg) == 4 && zframe_streq (header, FF_MDP_CLIENT)
                     && zframe_size (command) == 1 && zframe_data (command)[0] == FF_MDPC_FINAL
                     && zframe_size (name) > 0 && zframe_size (name) < 64;
        if (final) {
            memcpy (service, zframe_data (name), zframe_size (name));
            service[zframe_size (name)] = '\0';
            reply->length = 0;
            reply->failed = false;
            ff_buf_append (reply, zframe_data (body), zframe_size (body));
        }
        zmsg_destroy (&msg);
        if (final)
            return reply->failed ? -1 : 0;
    }
}

//  The "job" of a reply body, or "" when it has none.
static void
s_reply_job (const ff_buf_t *reply, char job[FF_JOB_ID_MAX])
{
    job[0] = '\0';
    ff_mp_reader_t reader;
    ff_mp_reader_init (&reader, reply->data, reply->length);
    size_t count;
    if (ff_mp_read_map (&reader, 64, &count, "reply", NULL))
        return;
    for (size_t i = 0; i < count; i++) {
        const char *key;
        size_t length;
        if (ff_mp_read_str (&reader, 64, &key, &length, "key", NULL))
            return;
        if (length == 3 && memcmp (key, "job", 3) == 0) {
            ff_mp_read_cstr (&reader, job, FF_JOB_ID_MAX, "job", NULL);
            return;
        }
        if (ff_mp_skip (&reader, NULL))
            return;
    }
}

//  How often a waiting call reads its monitor and tells its wait callback.
#define S_WAIT_SLICE_MS 250

//  What the socket's connection is doing now.
static ff_client_state_t
s_state (const ff_client_t *self)
{
    return self->connected ? FF_CLIENT_CONNECTED
           : self->refused ? FF_CLIENT_REFUSED
                           : FF_CLIENT_CONNECTING;
}

//  Wait for the FINAL that answers service (and job), in slices, reading the
//  monitor and telling the wait callback between them: 0 with the reply, 1
//  after timeout_ms of silence, -1 when out of memory.
static int
s_wait_reply (ff_client_t *self, const char *service, const char *job, ff_client_wait_t *wait,
              ff_buf_t *reply, ff_err_t *err)
{
    int64_t start = zclock_mono (), deadline = start + self->options.timeout_ms;
    for (;;) {
        int64_t now = zclock_mono (), left = deadline - now;
        s_monitor_read (self);
        wait->waited_ms = now - start;
        wait->state = s_state (self);
        if (self->options.on_wait && wait->waited_ms >= S_WAIT_SLICE_MS)
            self->options.on_wait (self->options.wait_arg, wait);
        if (left <= 0)
            return 1;
        char answered[64];
        int rc = ff_client_recv (self, (int) (left < S_WAIT_SLICE_MS ? left : S_WAIT_SLICE_MS),
                                 reply, answered, err);
        if (rc < 0)
            return -1;
        if (rc == 1 || strcmp (answered, service) != 0)
            continue; //  a slice of silence, or an old reply to something else
        if (job) {
            char replied[FF_JOB_ID_MAX];
            s_reply_job (reply, replied);
            if (strcmp (replied, job) != 0 && replied[0])
                continue;
        }
        return 0;
    }
}

int
ff_client_call (ff_client_t *self, const char *service, const char *job, const ff_buf_t *body,
                ff_buf_t *reply, ff_err_t *err)
{
    ff_client_wait_t wait = {.endpoint = self->endpoint,
                             .service = service,
                             .attempts = self->options.attempts,
                             .timeout_ms = self->options.timeout_ms};
    int refusals = 0, rc = 1;
    bool refused_only = false;
    for (int attempt = 1; attempt <= self->options.attempts && rc == 1; attempt++) {
        if (ff_client_send (self, service, body, err)) {
            rc = -2;
            break;
        }
        wait.attempt = attempt;
        rc = s_wait_reply (self, service, job, &wait, reply, err);
        refusals += self->refusals;
        wait.refusals = refusals;
        //  Refused all along: nothing listens there, and more attempts will
        //  not change that (the broker, once started, is heard at once).
        refused_only = rc == 1 && !self->ever_connected && self->refusals > 0;
        if (rc == 1)
            ff_client_reconnect (self);
        if (refused_only)
            break;
    }
    if (self->options.on_wait)
        self->options.on_wait (self->options.wait_arg, NULL);
    if (rc == 0)
        return 0;
    if (rc == -2)
        return -1;
    if (rc < 0)
        return ff_err_set (err, FF_ENOMEM, "out of memory for a reply");
    if (refused_only)
        return ff_err_set (err, FF_EUNAVAILABLE,
                           "%s refused the connection (attempt %d of %d): nothing listens "
                           "there; is footfall-broker running, bound to that address and port?",
                           self->endpoint, wait.attempt, self->options.attempts);
    return ff_err_set (err, FF_EUNAVAILABLE,
                       "no reply from %s to %s after %d attempt%s of %.3g s each: is the broker "
                       "running%s",
                       self->endpoint, service, self->options.attempts,
                       self->options.attempts == 1 ? "" : "s", self->options.timeout_ms / 1000.0,
                       self->curve ? ", and with CURVE, does it allow this client" S_CURVE_HINT "?"
                                   : "? (A broker run with --curve answers only CURVE clients: "
                                     "docs/security.md)");
}

int
ff_client_reply_status (const ff_buf_t *reply, bool *ok, ff_proto_failure_t *failure, ff_err_t *err)
{
    return ff_proto_reply_peek (reply->data, reply->length, ok, failure, err);
}

//  One footfall.terrain request and its decoded reply; -1 with FF_EREMOTE
//  naming the broker's error when it refused.
static int
s_terrain_call (ff_client_t *self, const ff_proto_terrain_request_t *request,
                ff_proto_terrain_reply_t *answer, ff_buf_t *reply, ff_err_t *err)
{
    ff_buf_t body;
    ff_buf_init (&body, 0);
    int rc = ff_proto_terrain_request_encode (request, &body);
    if (rc == 0)
        rc = ff_client_call (self, FF_SERVICE_TERRAIN, NULL, &body, reply, err);
    ff_buf_free (&body);
    if (rc)
        return -1;
    ff_proto_limits_t limits = ff_proto_limits_default ();
    if (ff_proto_terrain_reply_decode (answer, reply->data, reply->length, &limits, err))
        return ff_err_prefix (err, "the broker's reply: ");
    if (!answer->ok)
        return ff_err_set (err, FF_EREMOTE, "%s: %s", ff_proto_error_name (answer->failure.code),
                           answer->failure.message);
    return 0;
}

int
ff_client_ensure_terrain (ff_client_t *self, const ff_terrain_t *terrain, const char *id,
                          bool *uploaded, ff_client_progress_fn *progress, void *arg, ff_err_t *err)
{
    *uploaded = false;
    ff_buf_t reply;
    ff_buf_init (&reply, 0);
    ff_proto_terrain_request_t request = {.op = FF_TERRAIN_OP_HAS};
    snprintf (request.client, sizeof request.client, "%s", self->name);
    snprintf (request.terrain, sizeof request.terrain, "%s", id);
    ff_proto_terrain_reply_t answer;
    int rc = s_terrain_call (self, &request, &answer, &reply, err);
    if (rc || answer.has) {
        ff_buf_free (&reply);
        return rc;
    }
    size_t size;
    uint8_t *bytes = ff_terrain_encode_binary (terrain, &size);
    if (!bytes) {
        ff_buf_free (&reply);
        return ff_err_set (err, FF_ENOMEM, "out of memory encoding the terrain");
    }
    request.op = FF_TERRAIN_OP_PUT;
    request.total = size;
    size_t chunk = S_CHUNK;
    for (size_t offset = 0; rc == 0 && offset < size; offset += request.data_length) {
        request.offset = offset;
        request.data = bytes + offset;
        request.data_length = size - offset < chunk ? size - offset : chunk;
        rc = s_terrain_call (self, &request, &answer, &reply, err);
        if (rc && err->code == FF_EREMOTE && answer.failure.code == FF_PROTO_TOO_LARGE
            && chunk > S_CHUNK_MIN && request.data_length > S_CHUNK_MIN) {
            chunk /= 2; //  the chunk was refused before anything was kept: send less
            request.data_length = 0;
            rc = 0;
            continue;
        }
        if (progress)
            progress (arg, (double) (offset + request.data_length) / (double) size);
        if (rc == 0 && offset + request.data_length == size && !answer.complete)
            rc = ff_err_set (err, FF_EREMOTE,
                             "the broker took every byte of terrain %s but did "
                             "not complete it",
                             id);
    }
    free (bytes);
    ff_buf_free (&reply);
    if (rc == 0)
        *uploaded = true;
    return rc;
}
