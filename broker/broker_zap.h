/*  broker_zap.h - the broker's ZAP handler (ZeroMQ RFC 27): the actor
    libzmq asks, for every CURVE handshake on the broker's ROUTER, whether
    the client's public key is among --allow's certificates. It replaces
    czmq's zauth, whose certificate store leaks on files that are no
    certificates (broker_allowed.h says how the directory is read now).

        char error[256];
        zactor_t *zap = broker_zap_start ("/etc/footfall/allowed", error, sizeof error);
        zsock_set_zap_domain (router, BROKER_ZAP_DOMAIN);   //  then bind the ROUTER
        ...
        zsock_destroy (&router);
        zactor_destroy (&zap);

    There is one ZAP handler per ZeroMQ context (czmq's, for the whole
    process): a second one cannot bind and does not start. While it runs,
    a CURVE socket of the context with no ZAP handler would let every key
    in, so the handler starts before the ROUTER binds, stops after it is
    closed, and never ends on its own: a failed receive or an interrupted
    poll is waited out, and only $TERM (or the context's end) stops it.

    The handler binds a REP socket at BROKER_ZAP_ENDPOINT and answers each
    request (frames: version "1.0", request id, domain, address, routing
    id, mechanism, credentials) with version "1.0", the request id, a
    status code and text, the user id and empty metadata:
        200 "OK"          domain BROKER_ZAP_DOMAIN, mechanism CURVE, and the
                          one credential a 32-byte key allowed; the user id
                          is the key in Z85
        400 (why)         a well-formed request not allowed: another
                          domain, another mechanism, a key not allowed
        500 (why)         a malformed request: fewer than 6 frames, a
                          version other than "1.0", CURVE without exactly
                          one 32-byte credential (logged, one line each)
    Nothing in a request is trusted: every frame is counted and sized
    before it is read, and none ends in an assert.

    The directory is read when the handler starts. After that its
    fingerprint (broker_allowed_changed) is checked once a second, and at
    once for a key the handler does not hold, so that a certificate just
    copied in lets its owner in at the first try (zauth looked at the
    directory on every request). A change is read in full before the
    request is answered: a key removed is refused within about a second. A
    check is followed by a pause ten times as long as it took, so that a
    huge directory, or a flood of unknown keys, costs at most a tenth of
    the handler's time.

    Commands on the actor's pipe (each a one-frame string):
        "KEYS"   check the directory now (read it when it changed) and
                 reply with the number of keys allowed, as text; "!" and
                 the reason when the handler failed to start
        "$TERM"  unbind and end
*/
#ifndef BROKER_ZAP_H_INCLUDED
#define BROKER_ZAP_H_INCLUDED

#include <czmq.h>

//  Where libzmq looks for a ZAP handler (RFC 27).
#define BROKER_ZAP_ENDPOINT "inproc://zeromq.zap.01"

//  The domain the broker's ROUTER asks for (ZMQ_ZAP_DOMAIN).
#define BROKER_ZAP_DOMAIN "footfall"

//  How often the directory is checked for changes, when no unknown key
//  asks sooner.
#define BROKER_ZAP_CHECK_MS 1000

//  The actor: zactor_new (broker_zap_actor, (void *) allow_dir). The path
//  is copied before zactor_new returns. A handler that cannot start (the
//  endpoint is taken, no memory) answers every command with "!reason"
//  until $TERM.
void broker_zap_actor (zsock_t *pipe, void *allow_dir);

//  Start the handler and read the directory. The actor, or NULL with
//  error (error_size bytes) saying why it could not start.
zactor_t *broker_zap_start (const char *allow_dir, char *error, size_t error_size);

#endif
