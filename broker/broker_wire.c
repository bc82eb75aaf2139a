/*  broker_wire.c - the broker's side of the socket: a bounded receive,
    sends that never block, and the MDP/0.2 replies. */
#include "broker_internal.h"
#include "broker_log.h"

#include <errno.h>
#include <sodium.h>
#include <stdarg.h>
#include <string.h>

int
broker_msg_recv (broker_msg_t *self, zsock_t *socket)
{
    void *handle = zsock_resolve (socket);
    self->kept = self->total = 0;
    bool more = true;
    while (more) {
        zmq_msg_t scratch;
        zmq_msg_t *frame = self->kept < BROKER_FRAMES_MAX ? &self->frames[self->kept] : &scratch;
        zmq_msg_init (frame);
        //  Only the first frame may be missing: a message arrives whole.
        if (zmq_msg_recv (frame, handle, self->total == 0 ? ZMQ_DONTWAIT : 0) < 0) {
            int error = errno;
            zmq_msg_close (frame);
            if (self->total > 0 && error == EINTR)
                continue;
            broker_msg_close (self);
            errno = error; //  EAGAIN: nothing waits, and the socket will signal the next
            return -1;
        }
        more = zmq_msg_more (frame);
        self->total++;
        if (frame == &scratch)
            zmq_msg_close (frame);
        else
            self->kept++;
    }
    return 0;
}

void
broker_msg_close (broker_msg_t *self)
{
    for (size_t i = 0; i < self->kept; i++)
        zmq_msg_close (&self->frames[i]);
    self->kept = self->total = 0;
}

const uint8_t *
broker_msg_data (broker_msg_t *self, size_t i)
{
    return zmq_msg_data (&self->frames[i]);
}

size_t
broker_msg_size (broker_msg_t *self, size_t i)
{
    return zmq_msg_size (&self->frames[i]);
}

bool
broker_msg_is (broker_msg_t *self, size_t i, const char *text)
{
    size_t length = strlen (text);
    return i < self->kept && broker_msg_size (self, i) == length
           && memcmp (broker_msg_data (self, i), text, length) == 0;
}

//  Send parts to `to`, and after them `shared` unless it is NULL: a frame
//  received earlier, sent again by reference (zmq_msg_copy shares its bytes
//  instead of copying them).
static int
s_send (broker_t *self, zframe_t *to, const broker_part_t *parts, size_t count, zmq_msg_t *shared)
{
    void *handle = zsock_resolve (self->router);
    //  ROUTER_MANDATORY and DONTWAIT: an unknown peer is EHOSTUNREACH and a
    //  full one EAGAIN, both at the routing id, so either all of the message
    //  goes or none of it.
    int rc;
    do
        rc = zmq_send (handle, zframe_data (to), zframe_size (to), ZMQ_SNDMORE | ZMQ_DONTWAIT);
    while (rc < 0 && errno == EINTR);
    if (rc < 0) {
        int error = errno;
        if (self->config.verbose) {
            char *hex = zframe_strhex (to);
            broker_log ("cannot send to %.40s: %s", hex ? hex : "?", zmq_strerror (error));
            free (hex);
        }
        errno = error;
        return -1;
    }
    for (size_t i = 0; i < count; i++) {
        int flags = ZMQ_DONTWAIT | (i + 1 < count || shared ? ZMQ_SNDMORE : 0);
        do
            rc = zmq_send (handle, parts[i].data, parts[i].size, flags);
        while (rc < 0 && errno == EINTR);
    }
    if (shared) {
        zmq_msg_t copy;
        zmq_msg_init (&copy);
        zmq_msg_copy (&copy, shared);
        do
            rc = zmq_msg_send (&copy, handle, ZMQ_DONTWAIT);
        while (rc < 0 && errno == EINTR);
        if (rc < 0)
            zmq_msg_close (&copy);
    }
    return 0;
}

int
broker_send (broker_t *self, zframe_t *to, const broker_part_t *parts, size_t count)
{
    return s_send (self, to, parts, count, NULL);
}

int
broker_send_client (broker_t *self, zframe_t *to, uint8_t command, const char *service,
                    const void *body, size_t size)
{
    broker_part_t parts[] = {
        {FF_MDP_CLIENT, strlen (FF_MDP_CLIENT)},
        {&command, 1},
        {service, strlen (service)},
        {body, size},
    };
    return s_send (self, to, parts, 4, NULL);
}

//  Send MDPC02, command, service, then the counted body (NULL: body as it
//  is, uncounted), releasing the caller's reference to counted.
static int
s_send_to_client (broker_t *self, zframe_t *to, uint8_t command, const char *service,
                  zmq_msg_t *counted, zmq_msg_t *body)
{
    broker_part_t parts[] = {
        {FF_MDP_CLIENT, strlen (FF_MDP_CLIENT)},
        {&command, 1},
        {service, strlen (service)},
    };
    int rc = s_send (self, to, parts, 3, counted ? counted : body);
    if (counted)
        zmq_msg_close (counted); //  the message sent holds its own reference
    return rc;
}

int
broker_send_client_counted (broker_t *self, zframe_t *to, uint8_t command, const char *service,
                            void *body, size_t size)
{
    char key[BROKER_CLIENT_KEY_MAX];
    broker_connection_key (to, key);
    zmq_msg_t counted;
    if (broker_unsent_msg (self->unsent, key, &counted, body, size))
        return -1;
    return s_send_to_client (self, to, command, service, &counted, NULL);
}

int
broker_forward_client (broker_t *self, zframe_t *to, uint8_t command, const char *service,
                       zmq_msg_t *body)
{
    char key[BROKER_CLIENT_KEY_MAX];
    broker_connection_key (to, key);
    zmq_msg_t counted;
    bool kept = broker_unsent_share (self->unsent, key, &counted, body) == 0;
    //  out of memory for the count: sent uncounted, not lost
    return s_send_to_client (self, to, command, service, kept ? &counted : NULL, body);
}

int
broker_send_error (broker_t *self, zframe_t *to, const char *service, const char *job,
                   ff_proto_error_t code, const char *message)
{
    ff_buf_t body;
    ff_buf_init (&body, 0);
    int rc = -1;
    if (ff_proto_error_encode (job ? job : "", code, message, &body) == 0 && !body.failed)
        rc = broker_send_client (self, to, FF_MDPC_FINAL, service, body.data, body.length);
    else
        broker_log ("cannot encode an error reply (%s: %s)", ff_proto_error_name (code), message);
    if (self->config.verbose)
        broker_log ("-> error %s to job '%s': %s", ff_proto_error_name (code), job ? job : "",
                    message);
    ff_buf_free (&body);
    return rc;
}

int
broker_send_worker (broker_t *self, zframe_t *to, uint8_t command)
{
    broker_part_t parts[] = {
        {FF_MDP_WORKER, strlen (FF_MDP_WORKER)},
        {&command, 1},
    };
    return broker_send (self, to, parts, 2);
}

void
broker_connection_key (zframe_t *routing_id, char key[BROKER_CLIENT_KEY_MAX])
{
    uint8_t digest[32];
    const uint8_t *bytes = zframe_data (routing_id);
    size_t size = zframe_size (routing_id);
    if (size > sizeof digest) {
        crypto_generichash (digest, sizeof digest, bytes, size, NULL, 0);
        bytes = digest;
        size = sizeof digest;
    }
    key[0] = '@';
    sodium_bin2hex (key + 1, BROKER_CLIENT_KEY_MAX - 1, bytes, size);
}

void
broker_note (broker_t *self, zframe_t *peer, const char *format, ...)
{
    int64_t second = zclock_mono () / 1000;
    if (second != self->notes_second) {
        self->notes_second = second;
        self->notes = 0;
    }
    if (self->notes >= BROKER_NOTES_PER_SECOND) {
        self->notes_held++;
        return;
    }
    self->notes++;
    char text[512];
    va_list args;
    va_start (args, format);
    vsnprintf (text, sizeof text, format, args);
    va_end (args);
    char *hex = zframe_strhex (peer);
    if (self->notes_held)
        broker_log ("%.40s: %s (and %llu lines like it held back)", hex ? hex : "?", text,
                    (unsigned long long) self->notes_held);
    else
        broker_log ("%.40s: %s", hex ? hex : "?", text);
    self->notes_held = 0;
    free (hex);
}
