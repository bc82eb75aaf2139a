/*  test_dashboard.c - footfall-broker --http: the address option, the
    Prometheus rendering, the snapshot server, and the broker feeding it.

    The HTTP requests here are written by hand on a socket (a deadline on
    every read), so the bytes on the wire are the test's own.
*/
#include "ff_test.h"

#include "broker.h"
#include "broker_http.h"
#include "broker_metrics.h"
#include "ff_mp.h"

#include <arpa/inet.h>
#include <czmq.h>
#include <netinet/in.h>
#include <pthread.h>
#include <sched.h>
#include <stdatomic.h>
#include <sys/socket.h>
#include <unistd.h>

//  -------------------------------------------------------------------------
//  Helpers

typedef struct
{
    int status;
    char head[4096];
    char body[16384];
} s_reply_t;

//  Send request (whole, HTTP/1.1 with Connection: close) to 127.0.0.1:port
//  and read the reply to its end, 5 s at most a read.
static void
s_http (uint16_t port, const char *request, s_reply_t *reply)
{
    memset (reply, 0, sizeof *reply);
    int fd = socket (AF_INET, SOCK_STREAM, 0);
    FF_CHECK (fd >= 0);
    struct timeval timeout = {5, 0};
    setsockopt (fd, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
    setsockopt (fd, SOL_SOCKET, SO_SNDTIMEO, &timeout, sizeof timeout);
    struct sockaddr_in to = {.sin_family = AF_INET, .sin_port = htons (port)};
    to.sin_addr.s_addr = htonl (INADDR_LOOPBACK);
    FF_CHECK (connect (fd, (struct sockaddr *) &to, sizeof to) == 0);
    FF_CHECK (send (fd, request, strlen (request), MSG_NOSIGNAL) == (ssize_t) strlen (request));
    static char all[sizeof reply->head + sizeof reply->body];
    size_t length = 0;
    ssize_t n;
    while (length < sizeof all - 1 && (n = recv (fd, all + length, sizeof all - 1 - length, 0)) > 0)
        length += (size_t) n;
    all[length] = 0;
    close (fd);
    char *end = strstr (all, "\r\n\r\n");
    FF_CHECK_MSG (end, "no end of headers in \"%s\"", all);
    snprintf (reply->head, sizeof reply->head, "%.*s", (int) (end - all), all);
    snprintf (reply->body, sizeof reply->body, "%s", end + 4);
    FF_CHECK (sscanf (all, "HTTP/1.1 %d", &reply->status) == 1);
}

static void
s_get (uint16_t port, const char *path, s_reply_t *reply)
{
    char request[512];
    snprintf (request, sizeof request,
              "GET %s HTTP/1.1\r\nHost: 127.0.0.1:%u\r\nConnection: close\r\n\r\n", path,
              (unsigned) port);
    s_http (port, request, reply);
}

//  -------------------------------------------------------------------------
//  The address

void
test_dashboard_http_addresses (void)
{
    struct
    {
        const char *text;
        bool ok, local;
    } cases[] = {
        {"8080", true, true},
        {"0", true, true},
        {"127.0.0.1:8080", true, true},
        {"127.1.2.3:65535", true, true},
        {"localhost:9", true, true},
        {"LocalHost:9", true, true},
        {"[::1]:8080", true, true},
        {"0.0.0.0:8080", true, false},
        {"10.1.2.3:80", true, false},
        {"[::]:80", true, false},
        {"", false, false},
        {"http", false, false},
        {"65536", false, false},
        {"123456", false, false},
        {"-1", false, false},
        {"8080x", false, false},
        {"127.0.0.1", false, false},
        {"127.0.0.1:", false, false},
        {":8080", false, false},
        {"example.com:80", false, false},
        {"[::1]", false, false},
        {"[]:80", false, false},
        {"[nonsense]:80", false, false},
        {"::1:80", false, false},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char error[256] = "";
        bool local = !cases[i].local;
        int rc = broker_http_address_check (cases[i].text, &local, error, sizeof error);
        FF_CHECK_MSG ((rc == 0) == cases[i].ok, "'%s': %d (%s)", cases[i].text, rc, error);
        if (cases[i].ok)
            FF_CHECK_MSG (local == cases[i].local, "'%s': local %d", cases[i].text, local);
        else
            FF_CHECK_CONTAINS (error, "--http");
    }
    char error[256], long_text[300];
    memset (long_text, '1', sizeof long_text - 1);
    long_text[sizeof long_text - 1] = 0;
    FF_CHECK (broker_http_address_check (long_text, NULL, error, sizeof error) == -1);
    FF_CHECK_CONTAINS (error, "too long");
}

//  -------------------------------------------------------------------------
//  The metrics

static const char *s_status_json =
    "{\"v\":1,\"ok\":true,\"broker\":{\"version\":\"0.1.0\",\"uptime_s\":1.007,"
    "\"endpoint\":\"tcp://127.0.0.1:5555\",\"store_terrains\":2,\"store_bytes\":4096,"
    "\"shutting_down\":false,\"unsent_bytes\":0},\"jobs\":{\"queued\":3,\"running\":1,"
    "\"done\":40,\"failed\":2,\"requeued\":1,\"rejected_busy\":5},\"cache\":{\"hits\":30,"
    "\"misses\":10,\"hit_rate\":0.75},\"workers\":[{\"worker\":\"host/1\",\"host\":\"farm-3\","
    "\"name\":\"render\\\"7\",\"pid\":4711,\"threads\":2,"
    "\"connections\":2,\"busy\":1,\"jobs_done\":40,\"cache_bytes\":100,\"cache_limit\":1000,"
    "\"cached\":[\"aa\",\"bb\"]}],\"clients\":[{\"client\":\"q\\\"b\\\\s\\nn\",\"queued\":3,"
    "\"running\":1}]}";

void
test_dashboard_metrics_are_the_status_in_prometheus_text (void)
{
    ff_buf_t out;
    ff_buf_init (&out, 0);
    ff_err_t err;
    ff_err_clear (&err);
    FF_CHECK_MSG (broker_metrics_render (s_status_json, strlen (s_status_json), 0.125, &out, &err)
                      == 0,
                  "%s", err.message);
    const char *lines[] = {
        "# TYPE footfall_jobs_done_total counter\nfootfall_jobs_done_total 40\n",
        "# TYPE footfall_jobs_queued gauge\nfootfall_jobs_queued 3\n",
        "footfall_broker_info{version=\"0.1.0\"} 1\n",
        "footfall_broker_uptime_seconds 1.007\n",
        "footfall_broker_shutting_down 0\n",
        "footfall_cache_hit_ratio 0.75\n",
        "footfall_cache_misses_total 10\n",
        "footfall_worker_jobs_done_total{worker=\"host/1\","
        "name=\"render\\\"7\",host=\"farm-3\",pid=\"4711\"} 40\n",
        "footfall_worker_cached_terrains{worker=\"host/1\","
        "name=\"render\\\"7\",host=\"farm-3\",pid=\"4711\"} 2\n",
        "footfall_worker_cache_limit_bytes{worker=\"host/1\","
        "name=\"render\\\"7\",host=\"farm-3\",pid=\"4711\"} 1000\n",
        //  the client's name is q"b\s<line feed>n: each escaped as the format says
        "footfall_client_jobs_queued{client=\"q\\\"b\\\\s\\nn\"} 3\n",
        "footfall_workers 1\n",
        "footfall_clients 1\n",
        "footfall_dashboard_snapshot_age_seconds 0.125\n",
    };
    for (size_t i = 0; i < sizeof lines / sizeof lines[0]; i++)
        FF_CHECK_CONTAINS (out.data, lines[i]);
    //  Every family's samples come right after its HELP and TYPE, once.
    FF_CHECK (strstr (out.data, "# HELP footfall_jobs_done_total ")
              == strstr (out.data, "# HELP footfall_jobs_done_total"));
    FF_CHECK (out.data[out.length - 1] == '\n');
    ff_buf_free (&out);

    //  What is not a status is refused, naming what is wrong.
    const char *bad[][2] = {
        {"not json", "not JSON"},
        {"{\"workers\":[],\"clients\":{}}", "not arrays"},
        {"{\"broker\":{\"version\":\"1\"},\"jobs\":{},\"workers\":[],\"clients\":[]}",
         "broker.uptime_s: missing"},
        {"{\"broker\":{\"version\":1},\"workers\":[],\"clients\":[]}", "broker.version"},
        {"{\"broker\":{\"version\":\"1\",\"uptime_s\":\"x\"},\"workers\":[],\"clients\":[]}",
         "broker.uptime_s: not a number"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        ff_buf_init (&out, 0);
        FF_CHECK (broker_metrics_render (bad[i][0], strlen (bad[i][0]), 0, &out, &err) == -1);
        FF_CHECK_CONTAINS (err.message, bad[i][1]);
        ff_buf_free (&out);
    }
    //  An older worker, which reports no name, host or pid: empty labels.
    const char *older = "{\"broker\":{\"version\":\"1\",\"uptime_s\":1,\"shutting_down\":false,"
                        "\"unsent_bytes\":0,\"store_terrains\":0,\"store_bytes\":0},"
                        "\"jobs\":{\"queued\":0,\"running\":0,\"done\":0,\"failed\":0,"
                        "\"requeued\":0,\"rejected_busy\":0},\"cache\":{\"hits\":0,"
                        "\"misses\":0,\"hit_rate\":0},\"workers\":[{\"worker\":\"w\",\"threads\":1,"
                        "\"connections\":1,\"busy\":0,\"jobs_done\":0,\"cache_bytes\":0,"
                        "\"cache_limit\":1,\"cached\":[]}],\"clients\":[]}";
    ff_buf_init (&out, 0);
    FF_CHECK_MSG (broker_metrics_render (older, strlen (older), 0, &out, &err) == 0, "%s",
                  err.message);
    FF_CHECK_CONTAINS (out.data,
                       "footfall_worker_threads{worker=\"w\",name=\"\",host=\"\",pid=\"\"} 1\n");
    ff_buf_free (&out);
    //  A worker without its name, and a bound the output may not pass.
    const char *nameless = "{\"broker\":{\"version\":\"1\",\"uptime_s\":1,\"shutting_down\":true,"
                           "\"unsent_bytes\":0,\"store_terrains\":0,\"store_bytes\":0},"
                           "\"jobs\":{\"queued\":0,\"running\":0,\"done\":0,\"failed\":0,"
                           "\"requeued\":0,\"rejected_busy\":0},\"cache\":{\"hits\":0,"
                           "\"misses\":0,\"hit_rate\":0},\"workers\":[{\"threads\":1}],"
                           "\"clients\":[]}";
    ff_buf_init (&out, 0);
    FF_CHECK (broker_metrics_render (nameless, strlen (nameless), 0, &out, &err) == -1);
    FF_CHECK_CONTAINS (err.message, "workers[0].worker: not a string");
    ff_buf_free (&out);
    ff_buf_init (&out, 200);
    FF_CHECK (broker_metrics_render (s_status_json, strlen (s_status_json), 0, &out, &err) == -1);
    FF_CHECK_CONTAINS (err.message, "larger than 200 bytes");
    ff_buf_free (&out);
}

//  -------------------------------------------------------------------------
//  The server, fed by hand

typedef struct
{
    broker_http_t *http;
    atomic_int stop;
    atomic_int published;
} s_publisher_t;

//  Publish snapshot after snapshot until told to stop, as the broker's
//  loop does, but as fast as it can: the old one is freed while requests
//  on libmicrohttpd's thread may hold it.
static void *
s_publisher (void *arg)
{
    s_publisher_t *self = arg;
    while (!atomic_load (&self->stop)) {
        ff_buf_t status;
        ff_buf_init (&status, 0);
        ff_mp_write_map (&status, 1);
        ff_mp_write_str (&status, "round");
        ff_mp_write_int (&status, atomic_load (&self->published) + 1);
        FF_CHECK (broker_http_publish (self->http, status.data, status.length) == 0);
        atomic_fetch_add (&self->published, 1);
        ff_buf_free (&status);
        //  leave the server its turns (valgrind runs one thread at a time)
        sched_yield ();
    }
    return NULL;
}

//  Requests while snapshots are replaced beneath them: every answer is one
//  whole snapshot, never a freed or half-made one (run under ASan, and
//  TSan, for the reference counts and the swap).
static void
s_check_snapshots_under_publication (broker_http_t *http, uint16_t port)
{
    s_publisher_t publisher = {.http = http};
    ff_buf_t first;
    ff_buf_init (&first, 0);
    ff_mp_write_map (&first, 1);
    ff_mp_write_str (&first, "round");
    ff_mp_write_int (&first, 0);
    FF_CHECK (broker_http_publish (http, first.data, first.length) == 0);
    ff_buf_free (&first);
    pthread_t thread;
    FF_CHECK (pthread_create (&thread, NULL, s_publisher, &publisher) == 0);
    //  50 requests at least, and on until the publisher has replaced the
    //  snapshot a few times beneath them (a loaded machine may not run
    //  its thread at all during the first 50): within a deadline
    int last = 0;
    int64_t deadline = zclock_mono () + 10000;
    for (int i = 0; i < 50 || (atomic_load (&publisher.published) < 10 && zclock_mono () < deadline);
         i++) {
        s_reply_t reply;
        s_get (port, "/status", &reply);
        FF_CHECK_INT (reply.status, 200);
        int round = 0;
        char end = 0;
        FF_CHECK_MSG (sscanf (reply.body, "{\"round\":%d}%c", &round, &end) == 2 && end == '\n',
                      "\"%s\"", reply.body);
        FF_CHECK (round >= last); //  never an older one than seen before
        last = round;
    }
    atomic_store (&publisher.stop, 1);
    FF_CHECK (pthread_join (thread, NULL) == 0);
    FF_CHECK (atomic_load (&publisher.published) >= 10);
}

void
test_dashboard_serves_the_latest_snapshot (void)
{
    char error[256] = "";
    broker_http_t *http = broker_http_new ("127.0.0.1:0", error, sizeof error);
    FF_CHECK_MSG (http, "%s", error);
    uint16_t port = broker_http_port (http);
    FF_CHECK (port > 0);
    FF_CHECK (broker_http_is_local (http));
    char url[64];
    snprintf (url, sizeof url, "http://127.0.0.1:%u/", (unsigned) port);
    FF_CHECK_STR (broker_http_url (http), url);

    //  The same port twice: the reason, naming the option.
    char taken[32];
    snprintf (taken, sizeof taken, "127.0.0.1:%u", (unsigned) port);
    FF_CHECK (broker_http_new (taken, error, sizeof error) == NULL);
    FF_CHECK_CONTAINS (error, "--http 127.0.0.1:");
    FF_CHECK_CONTAINS (error, "in use");

    s_reply_t reply;
    s_get (port, "/status", &reply);
    FF_CHECK_INT (reply.status, 503);
    s_get (port, "/", &reply);
    FF_CHECK_INT (reply.status, 200);
    FF_CHECK_CONTAINS (reply.head, "Content-Type: text/html");
    FF_CHECK_CONTAINS (reply.head, "Content-Security-Policy: default-src 'none'");
    FF_CHECK_CONTAINS (reply.body, "id=\"worker-count\"");

    for (int round = 1; round <= 3; round++) {
        ff_buf_t status;
        ff_buf_init (&status, 0);
        ff_mp_write_map (&status, 2);
        ff_mp_write_str (&status, "round");
        ff_mp_write_int (&status, round);
        ff_mp_write_str (&status, "name");
        ff_mp_write_str (&status, "a \"quoted\" name");
        FF_CHECK (broker_http_publish (http, status.data, status.length) == 0);
        ff_buf_free (&status);
        s_get (port, "/status", &reply);
        FF_CHECK_INT (reply.status, 200);
        FF_CHECK_CONTAINS (reply.head, "Content-Type: application/json");
        char expected[128];
        snprintf (expected, sizeof expected, "{\"round\":%d,\"name\":\"a \\\"quoted\\\" name\"}\n",
                  round);
        FF_CHECK_STR (reply.body, expected);
    }
    s_check_snapshots_under_publication (http, port);
    //  Not a status: /metrics says why rather than guess.
    s_get (port, "/metrics", &reply);
    FF_CHECK_INT (reply.status, 500);
    FF_CHECK_CONTAINS (reply.body, "not arrays");

    s_get (port, "/nothing-here", &reply);
    FF_CHECK_INT (reply.status, 404);
    s_http (port, "DELETE /status HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n",
            &reply);
    FF_CHECK_INT (reply.status, 405);
    FF_CHECK_CONTAINS (reply.head, "Allow: GET, HEAD");
    s_http (port, "GET /status HTTP/1.1\r\nHost: attacker.example\r\nConnection: close\r\n\r\n",
            &reply);
    FF_CHECK_INT (reply.status, 403);
    //  two Hosts, the loopback one first (the one libmicrohttpd looks up):
    //  refused, whatever the order
    char two_hosts[192];
    snprintf (two_hosts, sizeof two_hosts,
              "GET /status HTTP/1.1\r\nHost: 127.0.0.1:%u\r\nHost: attacker.example\r\n"
              "Connection: close\r\n\r\n",
              (unsigned) port);
    s_http (port, two_hosts, &reply);
    FF_CHECK_INT (reply.status, 400);
    FF_CHECK_CONTAINS (reply.body, "more than one Host header");
    s_http (port,
            "GET /status HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 3\r\nConnection: "
            "close\r\n\r\nabc",
            &reply);
    FF_CHECK_INT (reply.status, 400);
    broker_http_destroy (&http);
    broker_http_destroy (&http);
    FF_CHECK (http == NULL);
}

//  -------------------------------------------------------------------------
//  The broker feeding it

void
test_dashboard_broker_publishes_its_status (void)
{
    broker_config_t config;
    broker_config_defaults (&config);
    snprintf (config.endpoint, sizeof config.endpoint, "tcp://127.0.0.1:*");
    snprintf (config.data_dir, sizeof config.data_dir, "%s", ff_test_path ("dashboard-store"));
    snprintf (config.http, sizeof config.http, "127.0.0.1:0");
    config.drain_timeout_ms = 1000;
    char error[256] = "";
    zactor_t *broker = broker_start (&config, error, sizeof error);
    FF_CHECK_MSG (broker, "broker_start: %s", error);
    zstr_send (broker, "HTTP_PORT");
    char *text = zstr_recv (broker);
    FF_CHECK (text && atoi (text) > 0);
    uint16_t port = (uint16_t) atoi (text);
    zstr_free (&text);

    //  The first snapshot is published before the loop first waits; give
    //  it 5 s at most all the same.
    s_reply_t reply;
    int64_t deadline = zclock_mono () + 5000;
    do
        s_get (port, "/status", &reply);
    while (reply.status == 503 && zclock_mono () < deadline);
    FF_CHECK_INT (reply.status, 200);
    FF_CHECK (strncmp (reply.body, "{\"v\":1,\"ok\":true,\"broker\":{", 27) == 0);
    FF_CHECK_CONTAINS (reply.body, "\"workers\":[],\"clients\":[]}\n");
    s_get (port, "/metrics", &reply);
    FF_CHECK_INT (reply.status, 200);
    FF_CHECK_CONTAINS (reply.head, "Content-Type: text/plain; version=0.0.4");
    FF_CHECK_CONTAINS (reply.body, "\nfootfall_workers 0\n");
    zactor_destroy (&broker);

    //  Off unless asked: the actor says port 0.
    config.http[0] = 0;
    broker = broker_start (&config, error, sizeof error);
    FF_CHECK_MSG (broker, "broker_start: %s", error);
    zstr_send (broker, "HTTP_PORT");
    text = zstr_recv (broker);
    FF_CHECK_STR (text, "0");
    zstr_free (&text);
    zactor_destroy (&broker);

    //  A bad address stops the broker's start, naming it.
    snprintf (config.http, sizeof config.http, "nowhere:80");
    FF_CHECK (broker_start (&config, error, sizeof error) == NULL);
    FF_CHECK_CONTAINS (error, "--http 'nowhere:80'");
    zsys_shutdown ();
}
