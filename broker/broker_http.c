/*  broker_http.c - the dashboard's HTTP server (libmicrohttpd) and the
    snapshot the broker's loop hands it. */
#include "broker_http.h"
#include "broker_log.h"
#include "broker_metrics.h"

#include "ff_buf.h"
#include "ff_dashboard_assets.h"
#include "ff_mp.h"

#include <arpa/inet.h>
#include <ctype.h>
#include <errno.h>
#include <microhttpd.h>
#include <netinet/in.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

//  Bytes of one connection's request (headers): libmicrohttpd refuses a
//  request whose headers do not fit (431), so headers sent without end
//  cannot grow a connection's memory.
#define S_CONNECTION_MEMORY 32768
//  Connections waiting to be accepted.
#define S_BACKLOG 64
//  libmicrohttpd's log lines let through a second (a flood of refused
//  connections must not flood the broker's log).
#define S_LOG_LINES_PER_SECOND 5

//  A published status: immutable once made, freed by its last holder.
typedef struct
{
    atomic_int refs;
    double taken_s; //  CLOCK_MONOTONIC
    size_t size;
    unsigned char data[];
} s_snapshot_t;

struct _broker_http_t
{
    struct MHD_Daemon *daemon;
    pthread_mutex_t lock; //  guards latest: held for a swap or a reference only
    s_snapshot_t *latest;
    bool local;
    uint16_t port;
    char url[BROKER_HTTP_ADDRESS_MAX + 16];
    char hosts[3][BROKER_HTTP_ADDRESS_MAX + 16]; //  Host values accepted when local
    pthread_mutex_t log_lock;                    //  guards the log's rate limit
    time_t log_second;
    unsigned log_lines;
    unsigned long log_held;
};

static double
s_now_s (void)
{
    struct timespec now;
    clock_gettime (CLOCK_MONOTONIC, &now);
    return (double) now.tv_sec + (double) now.tv_nsec / 1e9;
}

//  -------------------------------------------------------------------------
//  The address

typedef struct
{
    struct sockaddr_storage addr;
    socklen_t length;
    char host[BROKER_HTTP_ADDRESS_MAX]; //  as written in a URL: 127.0.0.1, [::1]
    uint16_t port;
    bool local;
} s_address_t;

//  Parse an --http value. 0, or -1 with error.
static int
s_address_parse (const char *text, s_address_t *address, char *error, size_t error_size)
{
    memset (address, 0, sizeof *address);
    size_t length = strlen (text);
    if (length == 0 || length >= BROKER_HTTP_ADDRESS_MAX) {
        snprintf (error, error_size, "--http: %s", length ? "too long" : "an address is needed");
        return -1;
    }
    char host[BROKER_HTTP_ADDRESS_MAX] = "127.0.0.1";
    const char *port = text;
    bool v6 = false;
    if (text[0] == '[') {
        const char *close = strstr (text, "]:");
        if (!close || close == text + 1)
            goto bad;
        snprintf (host, sizeof host, "%.*s", (int) (close - text - 1), text + 1);
        port = close + 2;
        v6 = true;
    } else if (strchr (text, ':')) {
        const char *colon = strrchr (text, ':');
        snprintf (host, sizeof host, "%.*s", (int) (colon - text), text);
        port = colon + 1;
        if (strcasecmp (host, "localhost") == 0)
            snprintf (host, sizeof host, "127.0.0.1");
    }
    size_t digits = strspn (port, "0123456789");
    if (digits == 0 || digits > 5 || port[digits] || atol (port) > 65535)
        goto bad;
    address->port = (uint16_t) atol (port);
    if (v6) {
        struct sockaddr_in6 *in6 = (struct sockaddr_in6 *) &address->addr;
        if (inet_pton (AF_INET6, host, &in6->sin6_addr) != 1)
            goto bad;
        in6->sin6_family = AF_INET6;
        in6->sin6_port = htons (address->port);
        address->length = sizeof *in6;
        address->local = IN6_IS_ADDR_LOOPBACK (&in6->sin6_addr);
        snprintf (address->host, sizeof address->host, "[%s]", host);
    } else {
        struct sockaddr_in *in4 = (struct sockaddr_in *) &address->addr;
        if (inet_pton (AF_INET, host, &in4->sin_addr) != 1)
            goto bad;
        in4->sin_family = AF_INET;
        in4->sin_port = htons (address->port);
        address->length = sizeof *in4;
        address->local = (ntohl (in4->sin_addr.s_addr) >> 24) == 127;
        snprintf (address->host, sizeof address->host, "%s", host);
    }
    return 0;
bad:
    snprintf (error, error_size,
              "--http '%s': not PORT, HOST:PORT or [IPV6]:PORT (HOST a numeric address or "
              "localhost, PORT from 0 to 65535)",
              text);
    return -1;
}

int
broker_http_address_check (const char *address, bool *local, char *error, size_t error_size)
{
    s_address_t parsed;
    if (s_address_parse (address, &parsed, error, error_size))
        return -1;
    if (local)
        *local = parsed.local;
    return 0;
}

//  A listening socket on the address; its port read back (the address may
//  say 0). The socket, or -1 with error naming the address and the reason.
static int
s_listen (s_address_t *address, const char *text, char *error, size_t error_size)
{
    //  Non-blocking, as libmicrohttpd wants a listening socket it is given:
    //  an accept of a connection already gone must fail, not wait for the next.
    int fd = socket (address->addr.ss_family, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
    int on = 1;
    if (fd < 0)
        goto failed;
    setsockopt (fd, SOL_SOCKET, SO_REUSEADDR, &on, sizeof on);
    if (address->addr.ss_family == AF_INET6)
        setsockopt (fd, IPPROTO_IPV6, IPV6_V6ONLY, &on, sizeof on);
    if (bind (fd, (struct sockaddr *) &address->addr, address->length) || listen (fd, S_BACKLOG))
        goto failed;
    struct sockaddr_storage bound;
    socklen_t length = sizeof bound;
    if (getsockname (fd, (struct sockaddr *) &bound, &length))
        goto failed;
    address->port = ntohs (bound.ss_family == AF_INET6 ? ((struct sockaddr_in6 *) &bound)->sin6_port
                                                       : ((struct sockaddr_in *) &bound)->sin_port);
    return fd;
failed:
    snprintf (error, error_size, "--http %s: %s", text, strerror (errno));
    if (fd >= 0)
        close (fd);
    return -1;
}

//  -------------------------------------------------------------------------
//  Snapshots

static void
s_snapshot_release (s_snapshot_t *snapshot)
{
    if (snapshot && atomic_fetch_sub (&snapshot->refs, 1) == 1)
        free (snapshot);
}

//  The latest snapshot, held (release it), or NULL before the first.
static s_snapshot_t *
s_snapshot_acquire (broker_http_t *self)
{
    pthread_mutex_lock (&self->lock);
    s_snapshot_t *snapshot = self->latest;
    if (snapshot)
        atomic_fetch_add (&snapshot->refs, 1);
    pthread_mutex_unlock (&self->lock);
    return snapshot;
}

int
broker_http_publish (broker_http_t *self, const void *status, size_t size)
{
    s_snapshot_t *snapshot = malloc (sizeof *snapshot + size);
    if (!snapshot)
        return -1;
    atomic_init (&snapshot->refs, 1);
    snapshot->taken_s = s_now_s ();
    snapshot->size = size;
    memcpy (snapshot->data, status, size);
    pthread_mutex_lock (&self->lock);
    s_snapshot_t *old = self->latest;
    self->latest = snapshot;
    pthread_mutex_unlock (&self->lock);
    s_snapshot_release (old);
    return 0;
}

//  -------------------------------------------------------------------------
//  Requests (on libmicrohttpd's thread: nothing here touches the broker)

typedef enum
{
    S_PLAIN,
    S_PAGE,   //  the page: a policy that lets it talk to its own origin only
    S_METHOD, //  405: says which methods are allowed
} s_kind_t;

//  Whose the bytes of a response are.
typedef enum
{
    S_STATIC, //  the program's: used where they are
    S_COPY,   //  the caller's: copied
    S_TAKE,   //  malloc'ed, taken: freed by libmicrohttpd once sent (or here on failure)
} s_body_t;

//  Queue a response of size bytes.
static enum MHD_Result
s_respond (struct MHD_Connection *connection, unsigned status, const char *type, const void *data,
           size_t size, s_body_t body, s_kind_t kind)
{
    struct MHD_Response *response =
        body == S_TAKE
            ? MHD_create_response_from_buffer_with_free_callback (size, (void *) data, free)
            : MHD_create_response_from_buffer (size, (void *) data,
                                               body == S_STATIC ? MHD_RESPMEM_PERSISTENT
                                                                : MHD_RESPMEM_MUST_COPY);
    if (!response) {
        if (body == S_TAKE)
            free ((void *) data);
        return MHD_NO;
    }
    MHD_add_response_header (response, MHD_HTTP_HEADER_CONTENT_TYPE, type);
    MHD_add_response_header (response, MHD_HTTP_HEADER_CACHE_CONTROL, "no-store");
    MHD_add_response_header (response, "X-Content-Type-Options", "nosniff");
    if (kind == S_PAGE)
        MHD_add_response_header (response, "Content-Security-Policy",
                                 "default-src 'none'; connect-src 'self'; script-src "
                                 "'unsafe-inline'; style-src 'unsafe-inline'; base-uri 'none'; "
                                 "form-action 'none'; frame-ancestors 'none'");
    if (kind == S_METHOD)
        MHD_add_response_header (response, MHD_HTTP_HEADER_ALLOW, "GET, HEAD");
    enum MHD_Result rc = MHD_queue_response (connection, status, response);
    MHD_destroy_response (response);
    return rc;
}

static enum MHD_Result
s_text (struct MHD_Connection *connection, unsigned status, const char *text, s_kind_t kind)
{
    return s_respond (connection, status, "text/plain; charset=utf-8", text, strlen (text), S_COPY,
                      kind);
}

//  True when a request to a loopback dashboard names it by a loopback name,
//  with any port or none (or names nothing, as HTTP/1.0 may). A page on
//  another site that made its name resolve to 127.0.0.1 still sends its own
//  name, and is refused; the port is not what tells them apart, and an ssh
//  tunnel from another local port sends that port.
static bool
s_host_allowed (broker_http_t *self, struct MHD_Connection *connection)
{
    const char *host =
        MHD_lookup_connection_value (connection, MHD_HEADER_KIND, MHD_HTTP_HEADER_HOST);
    if (!host)
        return true;
    for (size_t i = 0; i < sizeof self->hosts / sizeof self->hosts[0]; i++) {
        size_t length = strlen (self->hosts[i]);
        if (!length || strncasecmp (host, self->hosts[i], length))
            continue;
        //  "HOST", or "HOST:PORT" with a port of 1 to 5 digits
        const char *rest = host + length;
        if (*rest == 0)
            return true;
        size_t digits = rest[0] == ':' ? strspn (rest + 1, "0123456789") : 0;
        if (digits >= 1 && digits <= 5 && rest[1 + digits] == 0)
            return true;
    }
    return false;
}

static enum MHD_Result
s_count_host (void *cls, enum MHD_ValueKind kind, const char *key, const char *value)
{
    (void) kind;
    (void) value;
    if (strcasecmp (key, MHD_HTTP_HEADER_HOST) == 0)
        (*(int *) cls)++;
    return MHD_YES;
}

//  Whether the request names one Host at most. libmicrohttpd looks up the
//  first of several, so "Host: 127.0.0.1:P" then "Host: other" would pass
//  the loopback check while a proxy or cache beside it may go by the
//  other: RFC 9112 3.2 says to refuse such a request (400).
static bool
s_one_host (struct MHD_Connection *connection)
{
    int hosts = 0;
    MHD_get_connection_values (connection, MHD_HEADER_KIND, s_count_host, &hosts);
    return hosts <= 1;
}

//  /status and /metrics: the latest snapshot as JSON, and as metrics.
static enum MHD_Result
s_status (broker_http_t *self, struct MHD_Connection *connection, bool metrics)
{
    s_snapshot_t *snapshot = s_snapshot_acquire (self);
    if (!snapshot)
        return s_text (connection, MHD_HTTP_SERVICE_UNAVAILABLE,
                       "the broker has not published its status yet: retry in a moment\n", S_PLAIN);
    ff_buf_t json, text;
    ff_buf_init (&json, 0);
    ff_buf_init (&text, 0);
    ff_err_t err;
    ff_err_clear (&err);
    int rc = ff_mp_to_json (snapshot->data, snapshot->size, &json, &err);
    if (rc == 0 && metrics)
        rc = broker_metrics_render (json.data, json.length, s_now_s () - snapshot->taken_s, &text,
                                    &err);
    else if (rc == 0)
        rc = ff_buf_puts (&json, "\n"); //  as `footfall status --json` ends it
    s_snapshot_release (snapshot);
    enum MHD_Result answer;
    if (rc) {
        char message[FF_ERR_MESSAGE_MAX + 64];
        snprintf (message, sizeof message, "the status cannot be shown: %s\n", err.message);
        answer = s_text (connection, MHD_HTTP_INTERNAL_SERVER_ERROR, message, S_PLAIN);
    } else {
        ff_buf_t *body = metrics ? &text : &json;
        size_t length = body->length;
        char *data = ff_buf_take (body, &length);
        answer = s_respond (connection, MHD_HTTP_OK,
                            metrics ? BROKER_METRICS_CONTENT_TYPE : "application/json", data,
                            length, S_TAKE, S_PLAIN);
    }
    ff_buf_free (&json);
    ff_buf_free (&text);
    return answer;
}

//  libmicrohttpd's access handler: called once a request's headers are in,
//  then again for its body, if any, and once more at its end. No route
//  takes a body: another method than GET or HEAD is answered 405 at the
//  first call, a GET that declares a body 400 (either way libmicrohttpd
//  closes the connection rather than read on); a GET is answered at the
//  second call, when libmicrohttpd knows its request was whole and can
//  keep the connection alive for the next.
static enum MHD_Result
s_answer (void *cls, struct MHD_Connection *connection, const char *url, const char *method,
          const char *version, const char *upload_data, size_t *upload_data_size, void **request)
{
    (void) version;
    (void) upload_data;
    static int headers_seen;
    broker_http_t *self = cls;
    if (strcmp (method, MHD_HTTP_METHOD_GET) && strcmp (method, MHD_HTTP_METHOD_HEAD))
        return s_text (connection, MHD_HTTP_METHOD_NOT_ALLOWED,
                       "only GET and HEAD are served here\n", S_METHOD);
    if (*request == NULL) {
        const char *length = MHD_lookup_connection_value (connection, MHD_HEADER_KIND,
                                                          MHD_HTTP_HEADER_CONTENT_LENGTH);
        if ((length && strcmp (length, "0"))
            || MHD_lookup_connection_value (connection, MHD_HEADER_KIND,
                                            MHD_HTTP_HEADER_TRANSFER_ENCODING))
            return s_text (connection, MHD_HTTP_BAD_REQUEST, "a GET or HEAD takes no body\n",
                           S_PLAIN);
        *request = &headers_seen;
        return MHD_YES;
    }
    if (*upload_data_size)
        return MHD_NO; //  a body after all: close the connection unread
    if (!s_one_host (connection))
        return s_text (connection, MHD_HTTP_BAD_REQUEST, "more than one Host header\n", S_PLAIN);
    if (self->local && !s_host_allowed (self, connection))
        return s_text (connection, MHD_HTTP_FORBIDDEN,
                       "this dashboard answers only to a loopback name (127.0.0.1, localhost, "
                       "[::1]) in Host\n",
                       S_PLAIN);
    if (strcmp (url, "/") == 0)
        return s_respond (connection, MHD_HTTP_OK, "text/html; charset=utf-8",
                          ff_asset_dashboard_html, ff_asset_dashboard_html_size, S_STATIC, S_PAGE);
    if (strcmp (url, "/status") == 0)
        return s_status (self, connection, false);
    if (strcmp (url, "/metrics") == 0)
        return s_status (self, connection, true);
    return s_text (connection, MHD_HTTP_NOT_FOUND,
                   "not found: the dashboard serves /, /status "
                   "and /metrics\n",
                   S_PLAIN);
}

//  libmicrohttpd's log lines, into the broker's log, at most
//  S_LOG_LINES_PER_SECOND a second (the next line says how many were held).
static void
s_log (void *cls, const char *format, va_list args)
{
    broker_http_t *self = cls;
    char line[512];
    vsnprintf (line, sizeof line, format, args);
    line[strcspn (line, "\r\n")] = 0;
    pthread_mutex_lock (&self->log_lock);
    time_t second = time (NULL);
    if (second != self->log_second) {
        self->log_second = second;
        self->log_lines = 0;
    }
    bool write = self->log_lines++ < S_LOG_LINES_PER_SECOND;
    unsigned long held = write ? self->log_held : 0;
    if (write)
        self->log_held = 0;
    else
        self->log_held++;
    pthread_mutex_unlock (&self->log_lock);
    if (write && held)
        broker_log ("dashboard: %s (and %lu lines held back)", line, held);
    else if (write)
        broker_log ("dashboard: %s", line);
}

//  -------------------------------------------------------------------------
//  Start and stop

broker_http_t *
broker_http_new (const char *text, char *error, size_t error_size)
{
    s_address_t address;
    if (s_address_parse (text, &address, error, error_size))
        return NULL;
    broker_http_t *self = calloc (1, sizeof *self);
    if (!self) {
        snprintf (error, error_size, "out of memory");
        return NULL;
    }
    pthread_mutex_init (&self->lock, NULL);
    pthread_mutex_init (&self->log_lock, NULL);
    int fd = s_listen (&address, text, error, error_size);
    if (fd < 0) {
        broker_http_destroy (&self);
        return NULL;
    }
    self->local = address.local;
    self->port = address.port;
    snprintf (self->url, sizeof self->url, "http://%s:%u/", address.host, (unsigned) self->port);
    if (self->local) {
        snprintf (self->hosts[0], sizeof self->hosts[0], "%s", address.host);
        snprintf (self->hosts[1], sizeof self->hosts[1], "localhost");
        snprintf (self->hosts[2], sizeof self->hosts[2], "%s",
                  address.addr.ss_family == AF_INET6 ? "[::1]" : "127.0.0.1");
    }
    //  AUTO is epoll on Linux: a broker with thousands of ZeroMQ peers has
    //  descriptors past select's FD_SETSIZE.
    unsigned flags = MHD_USE_AUTO_INTERNAL_THREAD | MHD_USE_ERROR_LOG;
    if (address.addr.ss_family == AF_INET6)
        flags |= MHD_USE_IPv6;
    self->daemon = MHD_start_daemon (
        flags, 0, NULL, NULL, s_answer, self, MHD_OPTION_EXTERNAL_LOGGER, s_log, self,
        MHD_OPTION_LISTEN_SOCKET, (MHD_socket) fd, MHD_OPTION_CONNECTION_LIMIT,
        (unsigned) BROKER_HTTP_MAX_CONNECTIONS, MHD_OPTION_PER_IP_CONNECTION_LIMIT,
        (unsigned) BROKER_HTTP_PER_IP, MHD_OPTION_CONNECTION_TIMEOUT,
        (unsigned) BROKER_HTTP_TIMEOUT_S, MHD_OPTION_CONNECTION_MEMORY_LIMIT,
        (size_t) S_CONNECTION_MEMORY, MHD_OPTION_END);
    if (!self->daemon) {
        snprintf (error, error_size, "--http %s: libmicrohttpd would not start", text);
        close (fd);
        broker_http_destroy (&self);
        return NULL;
    }
    return self;
}

void
broker_http_destroy (broker_http_t **self_p)
{
    if (self_p && *self_p) {
        broker_http_t *self = *self_p;
        if (self->daemon)
            MHD_stop_daemon (self->daemon); //  joins its thread, closes every socket
        s_snapshot_release (self->latest);
        pthread_mutex_destroy (&self->lock);
        pthread_mutex_destroy (&self->log_lock);
        free (self);
        *self_p = NULL;
    }
}

uint16_t
broker_http_port (const broker_http_t *self)
{
    return self->port;
}

const char *
broker_http_url (const broker_http_t *self)
{
    return self->url;
}

bool
broker_http_is_local (const broker_http_t *self)
{
    return self->local;
}
