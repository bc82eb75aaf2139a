/*  broker_http.h - footfall-broker --http: the farm's dashboard, served by
    libmicrohttpd on a thread of its own.

        /         the status page (broker/dashboard.html, embedded), which
                  reads /status every second
        /status   the status as JSON, the very text `footfall status --json`
                  prints (ff_mp_to_json of the footfall.status reply)
        /metrics  the same values in Prometheus' text format 0.0.4

    The broker's loop never waits on HTTP, and the HTTP thread never reads
    the broker's state: the loop publishes the status reply it would send a
    client (an immutable snapshot, every BROKER_HTTP_PUBLISH_MS), and the
    HTTP thread serves whichever snapshot is the latest. The mutex between
    them is held for a pointer swap or a reference count, never for I/O, so
    a slow or stalled HTTP client can cost the broker nothing but its own
    connection (bounded in number and time: BROKER_HTTP_MAX_CONNECTIONS,
    BROKER_HTTP_PER_IP, BROKER_HTTP_TIMEOUT_S).

    The dashboard has no authentication: whoever reaches the port reads the
    status (workers, clients, terrain ids). It binds loopback unless told
    otherwise, and while bound to loopback it answers only requests whose
    Host is a loopback name, so a web page elsewhere cannot read it through
    DNS rebinding.
*/
#ifndef BROKER_HTTP_H_INCLUDED
#define BROKER_HTTP_H_INCLUDED

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

typedef struct _broker_http_t broker_http_t;

//  How often the broker's loop publishes a snapshot (less often when the
//  status takes longer than a tenth of this to write: broker.c).
#define BROKER_HTTP_PUBLISH_MS 250
//  Connections served at once, in all and from one address.
#define BROKER_HTTP_MAX_CONNECTIONS 128
#define BROKER_HTTP_PER_IP 32
//  A connection idle this long is closed.
#define BROKER_HTTP_TIMEOUT_S 10
//  The longest --http text.
#define BROKER_HTTP_ADDRESS_MAX 128

//  Check an --http value: PORT (on 127.0.0.1), IPV4:PORT, localhost:PORT
//  or [IPV6]:PORT, the port from 0 (any free one) to 65535. 0 with *local
//  (when local is not NULL) true for a loopback address, or -1 with error
//  naming what is wrong.
int broker_http_address_check (const char *address, bool *local, char *error, size_t error_size);

//  Listen on address (as broker_http_address_check takes it) and serve on
//  a new thread. /status and /metrics answer 503 until the first snapshot.
//  NULL with error ("--http 127.0.0.1:8080: Address already in use") when
//  the address is bad or will not bind.
broker_http_t *broker_http_new (const char *address, char *error, size_t error_size);

//  Stop serving (the thread joined, connections closed), free the latest
//  snapshot, null the pointer. Safe on NULL and twice.
void broker_http_destroy (broker_http_t **self_p);

//  The port listened on (the one chosen when the address said 0).
uint16_t broker_http_port (const broker_http_t *self);

//  The address listened on, as a URL ("http://127.0.0.1:8080/").
const char *broker_http_url (const broker_http_t *self);

//  True when the address is loopback.
bool broker_http_is_local (const broker_http_t *self);

//  Publish a status reply (the footfall.status body, msgpack): its bytes
//  are copied, the copy becomes what the next requests see, and the one it
//  replaces is freed once no request holds it. -1 when out of memory (the
//  previous snapshot stays).
int broker_http_publish (broker_http_t *self, const void *status, size_t size);

#endif
