/*  broker_curve.c - --curve: the ROUTER made a CURVE server, our ZAP
    handler (broker_zap.h) allowing the public certificates in --allow, and
    the refused handshakes logged from the socket monitor. Also which
    endpoints reach only this host (a bind beyond them without --curve is
    warned about).
*/
#include "broker_internal.h"
#include "broker_log.h"
#include "broker_zap.h"

#include "ff_curve.h"

#include <dirent.h>
#include <errno.h>
#include <inttypes.h>
#include <string.h>
#include <sys/stat.h>

int
broker_curve_check (const broker_config_t *config, ff_curve_cert_t *cert, char *error,
                    size_t error_size)
{
    if (!config->curve) {
        if (!config->cert[0] && !config->allow[0])
            return 0;
        snprintf (error, error_size, "%s: only with --curve",
                  config->cert[0] ? "--cert" : "--allow");
        return -1;
    }
    if (!config->cert[0] || !config->allow[0]) {
        snprintf (error, error_size, "--curve: needs %s",
                  !config->cert[0] ? "--cert BROKER_CERT (footfall keygen writes one)"
                                   : "--allow DIR (the clients' and workers' public certificates)");
        return -1;
    }
    ff_curve_cert_t mine;
    ff_err_t err;
    ff_err_clear (&err);
    int rc = ff_curve_cert_load (config->cert, true, cert ? cert : &mine, &err);
    ff_curve_cert_wipe (&mine);
    if (rc) {
        snprintf (error, error_size, "--cert %.900s", err.message);
        return -1;
    }
    struct stat info;
    DIR *dir = NULL;
    if (stat (config->allow, &info))
        snprintf (error, error_size, "--allow %.900s: %s", config->allow, strerror (errno));
    else if (!S_ISDIR (info.st_mode))
        snprintf (error, error_size, "--allow %.900s: not a directory", config->allow);
    else if (!(dir = opendir (config->allow)))
        snprintf (error, error_size, "--allow %.900s: %s", config->allow, strerror (errno));
    if (!dir) {
        if (cert)
            ff_curve_cert_wipe (cert);
        return -1;
    }
    closedir (dir);
    return 0;
}

bool
broker_endpoint_is_local (const char *endpoint)
{
    static const char *const local[] = {"tcp://127.", "tcp://[::1]:", "ipc://", "inproc://", NULL};
    for (int i = 0; local[i]; i++)
        if (strncmp (endpoint, local[i], strlen (local[i])) == 0)
            return true;
    return false;
}

//  -------------------------------------------------------------------------
//  Refusals

//  One monitor event (zmq_socket_monitor(3): a frame of a native-endian
//  u16 event and u32 value, then the endpoint) as a log line, or nothing
//  when it is no refusal: a peer that connects and goes (a worker's
//  endpoint probe) ends its handshake with ECONNRESET. 0 when a line was
//  written into `line`.
static int
s_refusal_line (zmsg_t *msg, char *line, size_t line_size)
{
    zframe_t *head = msg ? zmsg_first (msg) : NULL;
    zframe_t *address = msg ? zmsg_next (msg) : NULL;
    if (!head || zframe_size (head) != 6)
        return -1;
    uint16_t event;
    uint32_t value;
    memcpy (&event, zframe_data (head), sizeof event);
    memcpy (&value, zframe_data (head) + sizeof event, sizeof value);
    if (event == ZMQ_EVENT_HANDSHAKE_FAILED_NO_DETAIL && value == ECONNRESET)
        return -1;
    const char *why = event == ZMQ_EVENT_HANDSHAKE_FAILED_AUTH
                          ? "its key is not among --allow's certificates"
                      : event == ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL
                          ? "not a CURVE client of this broker's key"
                          : "the CURVE handshake did not finish (a plain client, a wrong "
                            "--server-key, or a peer that left)";
    char *where = address ? zframe_strdup (address) : NULL;
    snprintf (line, line_size, "CURVE: refused a connection on %.200s: %s (code 0x%x)",
              where ? where : "?", why, (unsigned) value);
    free (where);
    return 0;
}

//  The ROUTER's failed handshakes, logged as they come: an actor reading
//  the socket monitor's events. At most BROKER_NOTES_PER_SECOND lines a
//  second; how many were held back is logged with the next line, or a
//  second after the last refusal when none follows.
static void
s_refusals_actor (zsock_t *pipe, void *endpoint)
{
    zsock_t *events = zsock_new (ZMQ_PAIR);
    int rc = events ? zsock_connect (events, "%s", (const char *) endpoint) : -1;
    zsock_signal (pipe, rc == 0 ? 0 : 1);
    zpoller_t *poller = rc == 0 ? zpoller_new (pipe, events, NULL) : NULL;
    int64_t second = 0;
    unsigned lines = 0;
    uint64_t held = 0;
    while (poller) {
        //  Refusals held back are counted once their second is over, even
        //  when no other refusal follows.
        void *which = zpoller_wait (poller, held ? 1000 : -1);
        if (!which && held && !zpoller_terminated (poller)) {
            broker_log ("CURVE: %" PRIu64 " more refusals not logged", held);
            held = 0;
            continue;
        }
        if (which != events)
            break; //  $TERM, or the context is gone
        zmsg_t *msg = zmsg_recv (events);
        char line[400];
        if (s_refusal_line (msg, line, sizeof line) == 0) {
            int64_t now = zclock_mono () / 1000;
            if (now != second)
                second = now, lines = 0;
            if (lines++ < BROKER_NOTES_PER_SECOND) {
                broker_log ("%s", line);
                if (held)
                    broker_log ("CURVE: %" PRIu64 " more refusals not logged", held);
                held = 0;
            } else
                held++;
        }
        zmsg_destroy (&msg);
    }
    zpoller_destroy (&poller);
    zsock_destroy (&events);
}

//  -------------------------------------------------------------------------
//  Setup and teardown

int
broker_curve_setup (broker_t *self, char *error, size_t error_size)
{
    ff_curve_cert_t cert;
    if (broker_curve_check (&self->config, &cert, error, error_size))
        return -1;
    //  The handler first: a CURVE socket with no ZAP handler in its
    //  context lets every key in. The directory is opened by its path as
    //  given, so a directory named "*" is one like any other (czmq's zauth
    //  read that name as "allow any key").
    self->zap = broker_zap_start (self->config.allow, error, error_size);
    if (!self->zap) {
        ff_curve_cert_wipe (&cert);
        return -1;
    }
    zsock_set_curve_server (self->router, 1);
    zsock_set_curve_publickey (self->router, cert.public_key);
    zsock_set_curve_secretkey (self->router, cert.secret_key);
    ff_curve_cert_wipe (&cert);
    zsock_set_zap_domain (self->router, BROKER_ZAP_DOMAIN);
    char endpoint[64];
    snprintf (endpoint, sizeof endpoint, "inproc://footfall-broker-refusals-%p", (void *) self);
    if (zmq_socket_monitor (zsock_resolve (self->router), endpoint,
                            ZMQ_EVENT_HANDSHAKE_FAILED_AUTH | ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL
                                | ZMQ_EVENT_HANDSHAKE_FAILED_NO_DETAIL)
        == 0)
        self->refusals = zactor_new (s_refusals_actor, endpoint);
    if (!self->refusals)
        broker_log ("CURVE: refusals will not be logged: %s", zmq_strerror (zmq_errno ()));
    return 0;
}

void
broker_curve_stop (broker_t *self)
{
    //  The monitor stopped first: it must never wait on a reader that is gone.
    if (self->refusals && self->router)
        zmq_socket_monitor (zsock_resolve (self->router), NULL, 0);
    zactor_destroy (&self->refusals);
}
