/*  test_broker.c - the broker, in-process: the actor on tcp://127.0.0.1:*
    with a scratch data directory, spoken to by raw DEALERs that play
    clients and workers in MDP/0.2 with the codec. Every wait has a
    deadline; fake workers keep heartbeating while a test waits on anything,
    unless a test silences them on purpose.

    The modules below the actor (jobs, workers, store) have their own tests
    at the end, without sockets.
*/
#include "ff_test.h"

#include "broker.h"
#include "broker_jobs.h"
#include "broker_store.h"
#include "broker_workers.h"
#include "ff_bytes.h"
#include "ff_mp.h"
#include "ff_proto.h"
#include "ff_terrain.h"
#include "ff_terrain_io.h"

#include <czmq.h>
#include <dirent.h>
#include <sys/stat.h>
#include <unistd.h>

//  Every wait's deadline: generous, for valgrind.
#define S_DEADLINE_MS 8000
//  How long a test listens to be sure that nothing comes.
#define S_QUIET_MS 400

//  -------------------------------------------------------------------------
//  The broker

static void
s_config (broker_config_t *config, const char *dir)
{
    broker_config_defaults (config);
    snprintf (config->endpoint, sizeof config->endpoint, "tcp://127.0.0.1:*");
    snprintf (config->data_dir, sizeof config->data_dir, "%s", ff_test_path (dir));
    config->heartbeat_ms = 200;
    config->liveness = 5;
    config->drain_timeout_ms = 5000;
}

static zactor_t *
s_start (const broker_config_t *config, char endpoint[256])
{
    char error[256] = "";
    zactor_t *broker = broker_start (config, error, sizeof error);
    FF_CHECK_MSG (broker, "broker_start: %s", error);
    zstr_send (broker, "ENDPOINT");
    char *text = zstr_recv (broker);
    FF_CHECK (text && strncmp (text, "tcp://127.0.0.1:", 16) == 0);
    snprintf (endpoint, 256, "%s", text);
    zstr_free (&text);
    return broker;
}

//  -------------------------------------------------------------------------
//  Fake workers keep beating while the test waits

typedef struct
{
    zsock_t *sock;
    bool beating;
    int64_t next_beat;
} s_fake_t;

static s_fake_t s_fakes[8];
static size_t s_fake_count;

static void
s_beat (void)
{
    int64_t now = zclock_mono ();
    for (size_t i = 0; i < s_fake_count; i++)
        if (s_fakes[i].sock && s_fakes[i].beating && now >= s_fakes[i].next_beat) {
            zsock_send (s_fakes[i].sock, "sb", FF_MDP_WORKER, "\x05", (size_t) 1);
            s_fakes[i].next_beat = now + 50;
        }
}

//  The next message on sock within timeout_ms, or NULL.
static zmsg_t *
s_recv (zsock_t *sock, int timeout_ms)
{
    int64_t deadline = zclock_mono () + timeout_ms;
    while (true) {
        s_beat ();
        zmq_pollitem_t item = {zsock_resolve (sock), 0, ZMQ_POLLIN, 0};
        int64_t left = deadline - zclock_mono ();
        if (left < 0)
            return NULL;
        if (zmq_poll (&item, 1, left < 20 ? (long) left : 20) > 0)
            return zmsg_recv (sock);
    }
}

static zsock_t *
s_dealer (const char *endpoint)
{
    zsock_t *sock = zsock_new (ZMQ_DEALER);
    FF_CHECK (sock);
    zsock_set_linger (sock, 0);
    FF_CHECK (zsock_connect (sock, "%s", endpoint) == 0);
    return sock;
}

//  True when the bytes hold text somewhere.
static bool
s_holds (const uint8_t *data, size_t size, const char *text)
{
    size_t length = strlen (text);
    for (size_t i = 0; i + length <= size; i++)
        if (memcmp (data + i, text, length) == 0)
            return true;
    return false;
}

static bool
s_frame_is (zframe_t *frame, const void *data, size_t size)
{
    return frame && zframe_size (frame) == size && memcmp (zframe_data (frame), data, size) == 0;
}

//  -------------------------------------------------------------------------
//  Clients

static void
s_request (zsock_t *client, const char *service, const void *body, size_t size)
{
    zmsg_t *msg = zmsg_new ();
    zmsg_addstr (msg, FF_MDP_CLIENT);
    zmsg_addmem (msg, "\x01", 1);
    zmsg_addstr (msg, service);
    zmsg_addmem (msg, body, size);
    FF_CHECK (zmsg_send (&msg, client) == 0);
}

static void
s_request_buf (zsock_t *client, const char *service, ff_buf_t *body)
{
    s_request (client, service, body->data, body->length);
    ff_buf_free (body);
}

//  The next FINAL for a client (PARTIALs skipped): exactly MDPC02, 0x03,
//  service, body. NULL on timeout.
static zmsg_t *
s_final (zsock_t *client, int timeout_ms)
{
    int64_t deadline = zclock_mono () + timeout_ms;
    while (true) {
        int64_t left = deadline - zclock_mono ();
        zmsg_t *msg = left > 0 ? s_recv (client, (int) left) : NULL;
        if (!msg)
            return NULL;
        FF_CHECK_INT (zmsg_size (msg), 4);
        FF_CHECK (s_frame_is (zmsg_first (msg), FF_MDP_CLIENT, 6));
        zframe_t *command = zmsg_next (msg);
        FF_CHECK (zframe_size (command) == 1);
        if (zframe_data (command)[0] == FF_MDPC_FINAL)
            return msg;
        FF_CHECK (zframe_data (command)[0] == FF_MDPC_PARTIAL);
        zmsg_destroy (&msg);
    }
}

static zframe_t *
s_body (zmsg_t *msg)
{
    return zmsg_last (msg);
}

//  The error code of a FINAL ("" when ok), and its message.
static const char *
s_code (zmsg_t *msg, char message[FF_ERR_MESSAGE_MAX])
{
    zframe_t *body = s_body (msg);
    bool ok = false;
    ff_proto_failure_t failure;
    ff_err_t err;
    FF_CHECK_MSG (ff_proto_reply_peek (zframe_data (body), zframe_size (body), &ok, &failure, &err)
                      == 0,
                  "not a reply: %s", err.message);
    if (message)
        snprintf (message, FF_ERR_MESSAGE_MAX, "%s", ok ? "" : failure.message);
    return ok ? "" : ff_proto_error_name (failure.code);
}

//  Wait for a FINAL and check its error code ("" for ok).
static void
s_expect_code (zsock_t *client, const char *code, const char *fragment)
{
    zmsg_t *msg = s_final (client, S_DEADLINE_MS);
    FF_CHECK_MSG (msg, "no FINAL (expected '%s')", code);
    char message[FF_ERR_MESSAGE_MAX];
    FF_CHECK_STR (s_code (msg, message), code);
    if (fragment)
        FF_CHECK_CONTAINS (message, fragment);
    zmsg_destroy (&msg);
}

static int s_worker_next (zsock_t *worker, int timeout_ms, zmsg_t **request);

//  A fake worker gets nothing but heartbeats for a while.
static void
s_expect_no_job (zsock_t *worker)
{
    zmsg_t *request = NULL;
    int code = s_worker_next (worker, S_QUIET_MS, &request);
    FF_CHECK_MSG (code == 0, "the worker got command %d", code);
}

static void
s_expect_nothing (zsock_t *sock)
{
    zmsg_t *msg = s_recv (sock, S_QUIET_MS);
    FF_CHECK_MSG (!msg, "an unexpected message of %zu frames", msg ? zmsg_size (msg) : 0);
}

//  A footfall.query body for job `job` of client `client` ("" for none).
static void
s_query_body (ff_buf_t *out, const char *job, const char *client, const char *terrain, double x)
{
    ff_query_t query;
    memset (&query, 0, sizeof query);
    query.op = FF_QUERY_SNAP;
    query.p = ff_v3 (x, 0, 0);
    query.options.reach = query.options.max_angle = NAN;
    ff_proto_query_request_t request = {.count = 1, .queries = &query};
    snprintf (request.job, sizeof request.job, "%s", job);
    snprintf (request.client, sizeof request.client, "%s", client);
    snprintf (request.terrain, sizeof request.terrain, "%s", terrain);
    ff_buf_init (out, 0);
    FF_CHECK (ff_proto_query_request_encode (&request, out) == 0);
}

static void
s_send_query (zsock_t *client, const char *job, const char *who, const char *terrain, double x)
{
    ff_buf_t body;
    s_query_body (&body, job, who, terrain, x);
    s_request_buf (client, FF_SERVICE_QUERY, &body);
}

//  -------------------------------------------------------------------------
//  Terrains and the store

typedef struct
{
    uint8_t *bytes;
    size_t size;
    char id[FF_TERRAIN_ID_HEX];
} s_terrain_t;

//  A small canonical terrain: `count` samples on a slope, seeded.
static void
s_terrain_make (s_terrain_t *self, size_t count, double seed)
{
    ff_terrain_t *terrain = ff_terrain_new (0);
    for (size_t i = 0; i < count; i++) {
        double x = (double) (i % 10) * 0.1 + seed, z = (double) (i / 10) * 0.1;
        FF_CHECK (ff_terrain_append (terrain, ff_v3 (x, 0.5 * x, z), ff_v3 (-0.3, 1, 0.1), NULL)
                  == 0);
    }
    self->bytes = ff_terrain_encode_binary (terrain, &self->size);
    FF_CHECK (self->bytes);
    ff_terrain_id_hex (terrain, self->id);
    ff_terrain_destroy (&terrain);
}

static void
s_terrain_free (s_terrain_t *self)
{
    free (self->bytes);
    self->bytes = NULL;
}

//  A footfall.terrain request, encoded and sent.
static void
s_send_terrain_request (zsock_t *client, const ff_proto_terrain_request_t *request)
{
    ff_buf_t body;
    ff_buf_init (&body, 0);
    FF_CHECK (ff_proto_terrain_request_encode (request, &body) == 0);
    s_request_buf (client, FF_SERVICE_TERRAIN, &body);
}

static void
s_send_put (zsock_t *client, const char *id, const uint8_t *data, size_t offset, size_t length,
            size_t total)
{
    ff_proto_terrain_request_t request = {
        .op = FF_TERRAIN_OP_PUT,
        .offset = offset,
        .total = total,
        .data = data + offset,
        .data_length = length,
    };
    snprintf (request.terrain, sizeof request.terrain, "%s", id);
    s_send_terrain_request (client, &request);
}

//  The terrain reply in a FINAL; the caller keeps msg alive while it reads
//  reply->data.
static void
s_terrain_reply (zmsg_t *msg, ff_proto_terrain_reply_t *reply)
{
    zframe_t *body = s_body (msg);
    ff_err_t err;
    memset (reply, 0, sizeof *reply);
    FF_CHECK_MSG (
        ff_proto_terrain_reply_decode (reply, zframe_data (body), zframe_size (body), NULL, &err)
            == 0,
        "terrain reply: %s", err.message);
}

//  Upload bytes as id in chunks of `chunk`; the last reply's message (or
//  "" when complete and ok).
static void
s_upload (zsock_t *client, const char *id, const uint8_t *data, size_t size, size_t chunk,
          char message[FF_ERR_MESSAGE_MAX])
{
    message[0] = 0;
    for (size_t offset = 0; offset < size; offset += chunk) {
        size_t length = size - offset < chunk ? size - offset : chunk;
        s_send_put (client, id, data, offset, length, size);
        zmsg_t *msg = s_final (client, S_DEADLINE_MS);
        FF_CHECK_MSG (msg, "no answer to a put at %zu", offset);
        ff_proto_terrain_reply_t reply;
        s_terrain_reply (msg, &reply);
        zmsg_destroy (&msg);
        if (!reply.ok) {
            snprintf (message, FF_ERR_MESSAGE_MAX, "%s: %.400s",
                      ff_proto_error_name (reply.failure.code), reply.failure.message);
            return;
        }
        FF_CHECK_INT (reply.received, offset + length);
        FF_CHECK (reply.complete == (offset + length == size));
    }
}

static void
s_upload_ok (zsock_t *client, const s_terrain_t *terrain)
{
    char message[FF_ERR_MESSAGE_MAX];
    s_upload (client, terrain->id, terrain->bytes, terrain->size, 4096, message);
    FF_CHECK_STR (message, "");
}

//  has: true or false, and the size.
static bool
s_has (zsock_t *client, const char *id, uint64_t *size)
{
    ff_proto_terrain_request_t request = {.op = FF_TERRAIN_OP_HAS};
    snprintf (request.terrain, sizeof request.terrain, "%s", id);
    ff_buf_t body;
    ff_buf_init (&body, 0);
    FF_CHECK (ff_proto_terrain_request_encode (&request, &body) == 0);
    s_request_buf (client, FF_SERVICE_TERRAIN, &body);
    zmsg_t *msg = s_final (client, S_DEADLINE_MS);
    FF_CHECK (msg);
    ff_proto_terrain_reply_t reply;
    s_terrain_reply (msg, &reply);
    zmsg_destroy (&msg);
    FF_CHECK (reply.ok);
    if (size)
        *size = reply.size;
    return reply.has;
}

//  Files in a directory, "." and ".." aside.
static size_t
s_files_in (const char *path)
{
    DIR *dir = opendir (path);
    FF_CHECK_MSG (dir, "cannot open %s", path);
    size_t count = 0;
    struct dirent *entry;
    while ((entry = readdir (dir)))
        if (strcmp (entry->d_name, ".") && strcmp (entry->d_name, ".."))
            count++;
    closedir (dir);
    return count;
}

//  -------------------------------------------------------------------------
//  Fake workers

//  A fake worker: a DEALER that said READY (with a report frame after the
//  service when report is not NULL) and beats until silenced.
static zsock_t *
s_worker_reporting (const char *endpoint, const void *report, size_t report_size)
{
    zsock_t *sock = s_dealer (endpoint);
    zmsg_t *msg = zmsg_new ();
    zmsg_addstr (msg, FF_MDP_WORKER);
    zmsg_addmem (msg, "\x01", 1);
    zmsg_addstr (msg, FF_SERVICE_WORKER);
    if (report)
        zmsg_addmem (msg, report, report_size);
    FF_CHECK (zmsg_send (&msg, sock) == 0);
    FF_CHECK (s_fake_count < sizeof s_fakes / sizeof s_fakes[0]);
    s_fakes[s_fake_count++] = (s_fake_t){sock, true, 0};
    return sock;
}

static zsock_t *
s_worker (const char *endpoint)
{
    return s_worker_reporting (endpoint, NULL, 0);
}

static void
s_worker_silence (zsock_t *sock)
{
    for (size_t i = 0; i < s_fake_count; i++)
        if (s_fakes[i].sock == sock)
            s_fakes[i].beating = false;
}

static void
s_worker_destroy (zsock_t **sock_p)
{
    for (size_t i = 0; i < s_fake_count; i++)
        if (s_fakes[i].sock == *sock_p)
            s_fakes[i].sock = NULL;
    zsock_destroy (sock_p);
}

//  The next command to a fake worker other than HEARTBEAT: its command
//  byte (0 on timeout) and, for a REQUEST, the message.
static int
s_worker_next (zsock_t *worker, int timeout_ms, zmsg_t **request)
{
    int64_t deadline = zclock_mono () + timeout_ms;
    while (true) {
        int64_t left = deadline - zclock_mono ();
        zmsg_t *msg = left > 0 ? s_recv (worker, (int) left) : NULL;
        if (!msg)
            return 0;
        FF_CHECK (zmsg_size (msg) >= 2);
        FF_CHECK (s_frame_is (zmsg_first (msg), FF_MDP_WORKER, 6));
        zframe_t *command = zmsg_next (msg);
        FF_CHECK (zframe_size (command) == 1);
        int code = zframe_data (command)[0];
        if (code == FF_MDPW_HEARTBEAT) {
            FF_CHECK_INT (zmsg_size (msg), 2);
            zmsg_destroy (&msg);
            continue;
        }
        if (code == FF_MDPW_REQUEST) {
            FF_CHECK_INT (zmsg_size (msg), 6);
            *request = msg;
        } else {
            FF_CHECK_INT (zmsg_size (msg), 2);
            zmsg_destroy (&msg);
        }
        return code;
    }
}

//  Wait for a REQUEST; check its service. The message: MDPW02, 0x02,
//  address, empty, service, body.
static zmsg_t *
s_worker_job (zsock_t *worker, const char *service)
{
    zmsg_t *request = NULL;
    int code = s_worker_next (worker, S_DEADLINE_MS, &request);
    FF_CHECK_MSG (code == FF_MDPW_REQUEST, "the worker got command %d, not a REQUEST", code);
    zframe_t *frame = zmsg_first (request);
    frame = zmsg_next (request);
    frame = zmsg_next (request); //  address
    FF_CHECK (zframe_size (frame) > 0);
    FF_CHECK_INT (zframe_size (zmsg_next (request)), 0);
    FF_CHECK (s_frame_is (zmsg_next (request), service, strlen (service)));
    return request;
}

static zframe_t *
s_request_address (zmsg_t *request)
{
    zmsg_first (request);
    zmsg_next (request);
    return zmsg_next (request);
}

//  How many answers the fake workers' replies carry (a test may want big ones).
static size_t s_reply_answers = 1;

//  A query reply body for job.
static void
s_reply_body (ff_buf_t *out, const char *job)
{
    ff_proto_answer_t *answers = calloc (s_reply_answers, sizeof *answers);
    FF_CHECK (answers);
    for (size_t i = 0; i < s_reply_answers; i++) {
        answers[i].ok = true;
        answers[i].hit.index = 7;
        answers[i].hit.point = ff_v3 (1, 2, 3);
        answers[i].hit.normal = ff_v3 (0, 1, 0);
    }
    ff_proto_query_reply_t reply = {.ok = true, .count = s_reply_answers, .answers = answers};
    snprintf (reply.job, sizeof reply.job, "%s", job);
    ff_buf_init (out, 0);
    FF_CHECK (ff_proto_query_reply_encode (&reply, out) == 0);
    free (answers);
}

//  Answer a REQUEST with FINAL: address, empty, reply body (of
//  s_reply_answers answers), a report from
//  process `process` holding `cached` (may be NULL).
static void
s_worker_final (zsock_t *worker, zmsg_t **request_p, const char *process, const char *cached)
{
    zmsg_t *request = *request_p;
    zframe_t *body = zmsg_last (request);
    ff_proto_query_request_t asked;
    memset (&asked, 0, sizeof asked);
    FF_CHECK (
        ff_proto_query_request_decode (&asked, zframe_data (body), zframe_size (body), NULL, NULL)
        == 0);
    ff_buf_t reply;
    s_reply_body (&reply, asked.job);
    ff_proto_query_request_free (&asked);

    char ids[1][FF_TERRAIN_ID_HEX];
    ff_proto_worker_report_t report = {.threads = 2, .cache_bytes = 100, .cache_limit = 1000};
    snprintf (report.worker, sizeof report.worker, "%s", process);
    if (cached) {
        snprintf (ids[0], sizeof ids[0], "%s", cached);
        report.cached = ids;
        report.cached_count = 1;
    }
    ff_buf_t report_body;
    ff_buf_init (&report_body, 0);
    FF_CHECK (ff_proto_worker_report_encode (&report, &report_body) == 0);

    zmsg_t *msg = zmsg_new ();
    zmsg_addstr (msg, FF_MDP_WORKER);
    zmsg_addmem (msg, "\x04", 1);
    zframe_t *address = s_request_address (request);
    zmsg_addmem (msg, zframe_data (address), zframe_size (address));
    zmsg_addmem (msg, "", 0);
    zmsg_addmem (msg, reply.data, reply.length);
    zmsg_addmem (msg, report_body.data, report_body.length);
    FF_CHECK (zmsg_send (&msg, worker) == 0);
    ff_buf_free (&reply);
    ff_buf_free (&report_body);
    zmsg_destroy (request_p);
}

//  -------------------------------------------------------------------------
//  Status

//  The status reply as JSON text (the caller frees it).
static char *
s_status_json (zsock_t *client)
{
    ff_buf_t body;
    ff_buf_init (&body, 0);
    FF_CHECK (ff_proto_status_request_encode (&body) == 0);
    s_request_buf (client, FF_SERVICE_STATUS, &body);
    zmsg_t *msg = s_final (client, S_DEADLINE_MS);
    FF_CHECK_MSG (msg, "no status");
    FF_CHECK_STR (s_code (msg, NULL), "");
    zframe_t *reply = s_body (msg);
    ff_buf_t json;
    ff_buf_init (&json, 0);
    FF_CHECK (ff_mp_to_json (zframe_data (reply), zframe_size (reply), &json, NULL) == 0);
    zmsg_destroy (&msg);
    return ff_buf_take (&json, NULL);
}

//  A number from the status JSON: the value after the first `"key": `
//  found after `section` (e.g. "jobs", "queued").
static long long
s_status_number (zsock_t *client, const char *section, const char *key)
{
    char *json = s_status_json (client);
    char pattern[64];
    snprintf (pattern, sizeof pattern, "\"%s\"", section);
    const char *at = strstr (json, pattern);
    FF_CHECK_MSG (at, "no %s in %s", section, json);
    snprintf (pattern, sizeof pattern, "\"%s\":", key);
    at = strstr (at, pattern);
    FF_CHECK_MSG (at, "no %s.%s in %s", section, key, json);
    at += strlen (pattern);
    while (*at == ' ')
        at++;
    long long value = atoll (at);
    free (json);
    return value;
}

//  Wait until a status number reaches want.
static void
s_status_until (zsock_t *client, const char *section, const char *key, long long want)
{
    int64_t deadline = zclock_mono () + S_DEADLINE_MS;
    long long value;
    while ((value = s_status_number (client, section, key)) != want) {
        FF_CHECK_MSG (zclock_mono () < deadline, "status %s.%s is %lld, not %lld", section, key,
                      value, want);
        zmsg_t *nothing = s_recv (client, 20);
        FF_CHECK (!nothing);
    }
}

//  Wait until the broker counts `connections` worker connections.
static void
s_workers_until (zsock_t *client, long long connections)
{
    int64_t deadline = zclock_mono () + S_DEADLINE_MS;
    while (true) {
        char *json = s_status_json (client);
        long long total = 0;
        for (const char *at = json; (at = strstr (at, "\"connections\":"));) {
            at += strlen ("\"connections\":");
            total += atoll (at);
        }
        free (json);
        if (total == connections)
            return;
        FF_CHECK_MSG (zclock_mono () < deadline, "%lld worker connections, not %lld", total,
                      connections);
        zmsg_t *nothing = s_recv (client, 20);
        FF_CHECK (!nothing);
    }
}

//  -------------------------------------------------------------------------
//  A broker with a terrain in its store, a client, and nothing else

typedef struct
{
    broker_config_t config;
    zactor_t *broker;
    char endpoint[256];
    zsock_t *client;
    s_terrain_t terrain;
} s_setup_t;

static void
s_setup (s_setup_t *self, const char *dir, void (*tweak) (broker_config_t *))
{
    s_config (&self->config, dir);
    if (tweak)
        tweak (&self->config);
    self->broker = s_start (&self->config, self->endpoint);
    self->client = s_dealer (self->endpoint);
    s_terrain_make (&self->terrain, 40, 0);
    s_upload_ok (self->client, &self->terrain);
}

static void
s_teardown (s_setup_t *self)
{
    zsock_destroy (&self->client);
    for (size_t i = 0; i < s_fake_count; i++)
        zsock_destroy (&s_fakes[i].sock);
    s_fake_count = 0;
    zactor_destroy (&self->broker);
    s_terrain_free (&self->terrain);
    //  The runner ends a test with _exit: join libzmq's threads here, so
    //  valgrind sees no thread left holding memory.
    zsys_shutdown ();
}

//  -------------------------------------------------------------------------
//  The tests

void
test_broker_mmi_service_answers (void)
{
    s_setup_t setup;
    s_setup (&setup, "mmi", NULL);
    static const struct
    {
        const char *service, *answer;
    } cases[] = {
        {FF_SERVICE_WALK, "404"},    {FF_SERVICE_QUERY, "404"},  {FF_SERVICE_STATUS, "200"},
        {FF_SERVICE_TERRAIN, "200"}, {FF_SERVICE_MMI, "200"},    {"mmi.other", "501"},
        {"no.such.service", "404"},  {FF_SERVICE_WORKER, "404"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        s_request (setup.client, FF_SERVICE_MMI, cases[i].service, strlen (cases[i].service));
        zmsg_t *msg = s_final (setup.client, S_DEADLINE_MS);
        FF_CHECK (msg);
        zmsg_first (msg);
        zmsg_next (msg);
        FF_CHECK (s_frame_is (zmsg_next (msg), FF_SERVICE_MMI, strlen (FF_SERVICE_MMI)));
        FF_CHECK_MSG (s_frame_is (s_body (msg), cases[i].answer, 3), "%s: not %s", cases[i].service,
                      cases[i].answer);
        zmsg_destroy (&msg);
    }
    //  Once a worker is registered the job services exist.
    s_worker (setup.endpoint);
    s_workers_until (setup.client, 1);
    s_request (setup.client, FF_SERVICE_MMI, FF_SERVICE_WALK, strlen (FF_SERVICE_WALK));
    zmsg_t *msg = s_final (setup.client, S_DEADLINE_MS);
    FF_CHECK (msg && s_frame_is (s_body (msg), "200", 3));
    zmsg_destroy (&msg);
    s_teardown (&setup);
}

void
test_broker_status_answers (void)
{
    s_setup_t setup;
    s_setup (&setup, "status", NULL);
    char *json = s_status_json (setup.client);
    FF_CHECK_CONTAINS (json, "\"broker\"");
    FF_CHECK_CONTAINS (json, setup.endpoint);
    FF_CHECK_CONTAINS (json, "\"store_terrains\":1");
    FF_CHECK_CONTAINS (json, "\"shutting_down\":false");
    FF_CHECK_CONTAINS (json, "\"jobs\"");
    FF_CHECK_CONTAINS (json, "\"rejected_busy\":0");
    FF_CHECK_CONTAINS (json, "\"hit_rate\"");
    FF_CHECK_CONTAINS (json, "\"workers\":[]");
    FF_CHECK_CONTAINS (json, "\"clients\":[]");
    free (json);
    //  A status request with a key it does not know is refused, naming it.
    ff_buf_t body;
    ff_buf_init (&body, 0);
    ff_mp_write_map (&body, 2);
    ff_mp_write_str (&body, "v");
    ff_mp_write_int (&body, 1);
    ff_mp_write_str (&body, "colour");
    ff_mp_write_str (&body, "red");
    s_request_buf (setup.client, FF_SERVICE_STATUS, &body);
    s_expect_code (setup.client, "bad_request", "colour");
    s_teardown (&setup);
}

//  A READY carrying a report: the process, its threads and its grids are
//  known before any job; a report that does not decode gets DISCONNECT.
void
test_broker_ready_with_a_report_names_the_process (void)
{
    s_setup_t setup;
    s_setup (&setup, "ready-report", NULL);
    char ids[1][FF_TERRAIN_ID_HEX];
    snprintf (ids[0], sizeof ids[0], "%s", setup.terrain.id);
    ff_proto_worker_report_t report = {.threads = 3,
                                       .cache_bytes = 4096,
                                       .cache_limit = 1 << 20,
                                       .cached = ids,
                                       .cached_count = 1};
    snprintf (report.worker, sizeof report.worker, "process-a");
    ff_buf_t body;
    ff_buf_init (&body, 0);
    FF_CHECK (ff_proto_worker_report_encode (&report, &body) == 0);
    for (int i = 0; i < 3; i++)
        s_worker_reporting (setup.endpoint, body.data, body.length);
    s_workers_until (setup.client, 3);
    char *json = s_status_json (setup.client);
    FF_CHECK_CONTAINS (json, "\"worker\":\"process-a\"");
    FF_CHECK_CONTAINS (json, "\"threads\":3");
    FF_CHECK_CONTAINS (json, "\"connections\":3");
    FF_CHECK_CONTAINS (json, setup.terrain.id);
    FF_CHECK (!strstr (json, "\"worker\":\"\""));
    free (json);
    ff_buf_free (&body);

    static const uint8_t garbage[] = {0x81, 0xa1, 'v', 0xc1};
    zsock_t *bad = s_worker_reporting (setup.endpoint, garbage, sizeof garbage);
    FF_CHECK_INT (s_worker_next (bad, S_DEADLINE_MS, NULL), FF_MDPW_DISCONNECT);
    s_workers_until (setup.client, 3);
    s_teardown (&setup);
}

void
test_broker_job_reaches_worker_and_final_reaches_client (void)
{
    s_setup_t setup;
    s_setup (&setup, "job", NULL);
    zsock_t *worker = s_worker (setup.endpoint);
    ff_buf_t body;
    s_query_body (&body, "job-1", "", setup.terrain.id, 0.5);
    s_request (setup.client, FF_SERVICE_QUERY, body.data, body.length);

    zmsg_t *request = s_worker_job (worker, FF_SERVICE_QUERY);
    FF_CHECK (s_frame_is (zmsg_last (request), body.data, body.length)); //  unchanged
    s_worker_final (worker, &request, "proc-a", setup.terrain.id);

    zmsg_t *final = s_final (setup.client, S_DEADLINE_MS);
    FF_CHECK_MSG (final, "no FINAL");
    FF_CHECK_INT (zmsg_size (final), 4); //  the worker's report is not forwarded
    zmsg_first (final);
    zmsg_next (final);
    FF_CHECK (s_frame_is (zmsg_next (final), FF_SERVICE_QUERY, strlen (FF_SERVICE_QUERY)));
    ff_buf_t expected;
    s_reply_body (&expected, "job-1");
    FF_CHECK (s_frame_is (s_body (final), expected.data, expected.length));
    zmsg_destroy (&final);

    //  A retry of the finished job is answered from the recent results.
    s_request (setup.client, FF_SERVICE_QUERY, body.data, body.length);
    final = s_final (setup.client, S_DEADLINE_MS);
    FF_CHECK (final && s_frame_is (s_body (final), expected.data, expected.length));
    zmsg_destroy (&final);
    s_expect_no_job (worker);
    FF_CHECK_INT (s_status_number (setup.client, "jobs", "done"), 1);
    char *json = s_status_json (setup.client);
    FF_CHECK_CONTAINS (json, "\"worker\":\"proc-a\"");
    FF_CHECK_CONTAINS (json, setup.terrain.id);
    free (json);
    ff_buf_free (&expected);
    ff_buf_free (&body);
    s_teardown (&setup);
}

void
test_broker_duplicate_job_runs_once (void)
{
    s_setup_t setup;
    s_setup (&setup, "duplicate", NULL);
    zsock_t *worker = s_worker (setup.endpoint);
    zsock_t *other = s_dealer (setup.endpoint);
    s_send_query (setup.client, "same-job", "artist", setup.terrain.id, 1);
    zmsg_t *request = s_worker_job (worker, FF_SERVICE_QUERY);
    //  The same request again from another connection, and from the first:
    //  both join the running job.
    s_send_query (other, "same-job", "artist", setup.terrain.id, 1);
    s_send_query (setup.client, "same-job", "artist", setup.terrain.id, 1);
    s_status_until (setup.client, "jobs", "running", 1);
    s_worker_final (worker, &request, "proc", NULL);
    s_expect_code (setup.client, "", NULL);
    s_expect_code (setup.client, "", NULL);
    s_expect_code (other, "", NULL);
    s_expect_nothing (setup.client);
    s_expect_nothing (other);
    s_expect_no_job (worker); //  it ran once
    FF_CHECK_INT (s_status_number (setup.client, "jobs", "done"), 1);
    zsock_destroy (&other);
    s_teardown (&setup);
}

//  Who asks is not part of what is asked: the same job under another
//  client name (a batch run again from a new process) joins the running job
//  or is answered from the results, never refused as a conflict.
void
test_broker_same_job_from_another_client_name_is_not_a_conflict (void)
{
    s_setup_t setup;
    s_setup (&setup, "rename", NULL);
    zsock_t *worker = s_worker (setup.endpoint);
    s_send_query (setup.client, "k", "batch-101", setup.terrain.id, 1);
    zmsg_t *request = s_worker_job (worker, FF_SERVICE_QUERY);
    s_send_query (setup.client, "k", "batch-102", setup.terrain.id, 1);
    s_status_until (setup.client, "jobs", "running", 1);
    s_worker_final (worker, &request, "proc", NULL);
    s_expect_code (setup.client, "", NULL);
    s_expect_code (setup.client, "", NULL);
    s_send_query (setup.client, "k", "batch-103", setup.terrain.id, 1);
    s_expect_code (setup.client, "", NULL);
    s_send_query (setup.client, "k", "", setup.terrain.id, 1); //  no name at all
    s_expect_code (setup.client, "", NULL);
    s_expect_no_job (worker); //  it ran once
    FF_CHECK_INT (s_status_number (setup.client, "jobs", "done"), 1);
    //  Another request under the same id is still a conflict, whoever asks.
    s_send_query (setup.client, "k", "batch-101", setup.terrain.id, 2);
    s_expect_code (setup.client, "job_conflict", "job");
    s_teardown (&setup);
}

void
test_broker_job_conflict (void)
{
    s_setup_t setup;
    s_setup (&setup, "conflict", NULL);
    //  Queued (no worker yet), then the same id for another request.
    s_send_query (setup.client, "j", "", setup.terrain.id, 1);
    s_send_query (setup.client, "j", "", setup.terrain.id, 2);
    s_expect_code (setup.client, "job_conflict", "job");
    //  Done, then the same id for another request.
    zsock_t *worker = s_worker (setup.endpoint);
    zmsg_t *request = s_worker_job (worker, FF_SERVICE_QUERY);
    s_worker_final (worker, &request, "proc", NULL);
    s_expect_code (setup.client, "", NULL);
    s_send_query (setup.client, "j", "", setup.terrain.id, 3);
    s_expect_code (setup.client, "job_conflict", NULL);
    s_expect_no_job (worker);
    s_teardown (&setup);
}

static void
s_small_queues (broker_config_t *config)
{
    config->max_queue = 3;
    config->max_per_client = 2;
}

void
test_broker_busy_past_the_limits (void)
{
    s_setup_t setup;
    s_setup (&setup, "busy", s_small_queues);
    s_send_query (setup.client, "a1", "a", setup.terrain.id, 1);
    s_send_query (setup.client, "a2", "a", setup.terrain.id, 1);
    s_send_query (setup.client, "a3", "a", setup.terrain.id, 1); //  a has 2: busy
    s_expect_code (setup.client, "busy", "--max-per-client");
    s_send_query (setup.client, "b1", "b", setup.terrain.id, 1);
    s_send_query (setup.client, "c1", "c", setup.terrain.id, 1); //  3 queued: busy
    s_expect_code (setup.client, "busy", "--max-queue");
    FF_CHECK_INT (s_status_number (setup.client, "jobs", "queued"), 3);
    FF_CHECK_INT (s_status_number (setup.client, "jobs", "rejected_busy"), 2);
    char *json = s_status_json (setup.client);
    FF_CHECK_CONTAINS (json, "\"client\":\"a\"");
    FF_CHECK_CONTAINS (json, "\"client\":\"b\"");
    free (json);
    s_expect_nothing (setup.client);
    s_teardown (&setup);
}

static void
s_fast_heartbeat (broker_config_t *config)
{
    config->heartbeat_ms = 100;
    config->liveness = 3;
}

void
test_broker_silent_worker_job_is_requeued (void)
{
    s_setup_t setup;
    s_setup (&setup, "requeue", s_fast_heartbeat);
    zsock_t *first = s_worker (setup.endpoint);
    s_workers_until (setup.client, 1);
    s_send_query (setup.client, "long-job", "", setup.terrain.id, 1);
    zmsg_t *stale = s_worker_job (first, FF_SERVICE_QUERY);
    s_worker_silence (first); //  it stops heartbeating: dead to the broker
    zsock_t *second = s_worker (setup.endpoint);
    zmsg_t *request = s_worker_job (second, FF_SERVICE_QUERY);
    FF_CHECK (s_frame_is (zmsg_last (request), zframe_data (zmsg_last (stale)),
                          zframe_size (zmsg_last (stale))));
    FF_CHECK_INT (s_status_number (setup.client, "jobs", "requeued"), 1);
    //  The first comes back late with its FINAL: dropped, and DISCONNECT.
    s_worker_final (first, &stale, "late", NULL);
    zmsg_t *ignored = NULL;
    FF_CHECK_INT (s_worker_next (first, S_DEADLINE_MS, &ignored), FF_MDPW_DISCONNECT);
    s_expect_nothing (setup.client);
    s_worker_final (second, &request, "alive", NULL);
    s_expect_code (setup.client, "", NULL);
    s_expect_nothing (setup.client); //  exactly one FINAL
    FF_CHECK_INT (s_status_number (setup.client, "jobs", "done"), 1);
    s_teardown (&setup);
}

void
test_broker_closed_worker_job_is_requeued (void)
{
    s_setup_t setup;
    s_setup (&setup, "closed", NULL);
    zsock_t *first = s_worker (setup.endpoint);
    s_workers_until (setup.client, 1);
    s_send_query (setup.client, "job", "", setup.terrain.id, 1);
    zmsg_t *request = s_worker_job (first, FF_SERVICE_QUERY);
    zmsg_destroy (&request);
    s_worker_destroy (&first); //  the connection closes: found at the next heartbeat
    zsock_t *second = s_worker (setup.endpoint);
    request = s_worker_job (second, FF_SERVICE_QUERY);
    s_worker_final (second, &request, "alive", NULL);
    s_expect_code (setup.client, "", NULL);
    FF_CHECK_INT (s_status_number (setup.client, "jobs", "requeued"), 1);
    s_teardown (&setup);
}

void
test_broker_is_fair_between_clients (void)
{
    s_setup_t setup;
    s_setup (&setup, "fair", NULL);
    zsock_t *worker = s_worker (setup.endpoint);
    s_workers_until (setup.client, 1);
    zsock_t *other = s_dealer (setup.endpoint);
    char job[32];
    for (int i = 0; i < 100; i++) {
        snprintf (job, sizeof job, "a-%d", i);
        s_send_query (setup.client, job, "batch", setup.terrain.id, i);
    }
    s_status_until (other, "jobs", "queued", 99); //  one runs, 99 wait
    s_send_query (other, "b-0", "artist", setup.terrain.id, 1);
    s_status_until (other, "jobs", "queued", 100);
    int position = -1;
    for (int i = 0; i < 5 && position < 0; i++) {
        zmsg_t *request = s_worker_job (worker, FF_SERVICE_QUERY);
        zframe_t *body = zmsg_last (request);
        ff_proto_query_request_t asked;
        memset (&asked, 0, sizeof asked);
        FF_CHECK (ff_proto_query_request_decode (&asked, zframe_data (body), zframe_size (body),
                                                 NULL, NULL)
                  == 0);
        if (strcmp (asked.job, "b-0") == 0)
            position = i;
        ff_proto_query_request_free (&asked);
        s_worker_final (worker, &request, "proc", NULL);
    }
    FF_CHECK_MSG (position >= 0 && position <= 2, "the single job ran at place %d", position);
    s_expect_code (other, "", NULL);
    zsock_destroy (&other);
    s_teardown (&setup);
}

void
test_broker_routes_to_the_worker_holding_the_terrain (void)
{
    s_setup_t setup;
    s_setup (&setup, "affinity", NULL);
    zsock_t *workers[2] = {s_worker (setup.endpoint), NULL};
    s_workers_until (setup.client, 1);
    workers[1] = s_worker (setup.endpoint);
    s_workers_until (setup.client, 2);
    //  The first job goes to the worker idle longest (the first); it then
    //  reports holding the terrain, and the second worker holds nothing.
    s_send_query (setup.client, "t-1", "", setup.terrain.id, 1);
    zmsg_t *request = s_worker_job (workers[0], FF_SERVICE_QUERY);
    s_worker_final (workers[0], &request, "holder", setup.terrain.id);
    s_expect_code (setup.client, "", NULL);
    //  Now the second has been idle longer, but the first holds the grid.
    for (int i = 2; i <= 4; i++) {
        char job[16];
        snprintf (job, sizeof job, "t-%d", i);
        s_send_query (setup.client, job, "", setup.terrain.id, i);
        request = s_worker_job (workers[0], FF_SERVICE_QUERY);
        s_worker_final (workers[0], &request, "holder", setup.terrain.id);
        s_expect_code (setup.client, "", NULL);
    }
    s_expect_no_job (workers[1]);
    FF_CHECK_INT (s_status_number (setup.client, "cache", "hits"), 3);
    FF_CHECK_INT (s_status_number (setup.client, "cache", "misses"), 1);
    //  While the holder is busy, a job on the terrain goes to the other.
    s_send_query (setup.client, "busy-1", "", setup.terrain.id, 10);
    zmsg_t *held = s_worker_job (workers[0], FF_SERVICE_QUERY);
    s_send_query (setup.client, "busy-2", "", setup.terrain.id, 11);
    request = s_worker_job (workers[1], FF_SERVICE_QUERY);
    s_worker_final (workers[1], &request, "other", NULL);
    s_worker_final (workers[0], &held, "holder", setup.terrain.id);
    s_expect_code (setup.client, "", NULL);
    s_expect_code (setup.client, "", NULL);
    s_teardown (&setup);
}

void
test_broker_store_put_has_get_round_trip (void)
{
    s_setup_t setup;
    s_setup (&setup, "store", NULL);
    s_terrain_t terrain;
    s_terrain_make (&terrain, 50, 3);
    FF_CHECK (!s_has (setup.client, terrain.id, NULL));
    //  Chunks of 100 bytes: records and the checksum straddle chunks.
    char message[FF_ERR_MESSAGE_MAX];
    s_upload (setup.client, terrain.id, terrain.bytes, terrain.size, 100, message);
    FF_CHECK_STR (message, "");
    uint64_t size = 0;
    FF_CHECK (s_has (setup.client, terrain.id, &size));
    FF_CHECK_INT (size, terrain.size);
    //  get, in chunks of 500 bytes
    uint8_t *copy = malloc (terrain.size);
    for (size_t offset = 0; offset < terrain.size; offset += 500) {
        ff_proto_terrain_request_t request = {
            .op = FF_TERRAIN_OP_GET, .offset = offset, .length = 500};
        snprintf (request.terrain, sizeof request.terrain, "%s", terrain.id);
        ff_buf_t body;
        ff_buf_init (&body, 0);
        FF_CHECK (ff_proto_terrain_request_encode (&request, &body) == 0);
        s_request_buf (setup.client, FF_SERVICE_TERRAIN, &body);
        zmsg_t *msg = s_final (setup.client, S_DEADLINE_MS);
        FF_CHECK (msg);
        ff_proto_terrain_reply_t reply;
        s_terrain_reply (msg, &reply);
        FF_CHECK (reply.ok);
        FF_CHECK_INT (reply.size, terrain.size);
        size_t want = terrain.size - offset < 500 ? terrain.size - offset : 500;
        FF_CHECK_INT (reply.data_length, want);
        memcpy (copy + offset, reply.data, want);
        zmsg_destroy (&msg);
    }
    FF_CHECK (memcmp (copy, terrain.bytes, terrain.size) == 0);
    free (copy);
    //  A put of a terrain the store holds is complete at once.
    s_send_put (setup.client, terrain.id, terrain.bytes, 0, 10, terrain.size);
    zmsg_t *msg = s_final (setup.client, S_DEADLINE_MS);
    ff_proto_terrain_reply_t reply;
    s_terrain_reply (msg, &reply);
    FF_CHECK (reply.ok && reply.complete);
    zmsg_destroy (&msg);
    //  A chunk out of place names both offsets.
    s_terrain_t another;
    s_terrain_make (&another, 20, 9);
    s_send_put (setup.client, another.id, another.bytes, 0, 30, another.size);
    s_expect_code (setup.client, "", NULL);
    s_send_put (setup.client, another.id, another.bytes, 60, 30, another.size);
    s_expect_code (setup.client, "bad_request", "60, but 30");
    //  A get of a terrain the store lacks.
    ff_proto_terrain_request_t get = {.op = FF_TERRAIN_OP_GET, .length = 10};
    snprintf (get.terrain, sizeof get.terrain, "%s", another.id);
    ff_buf_t body;
    ff_buf_init (&body, 0);
    FF_CHECK (ff_proto_terrain_request_encode (&get, &body) == 0);
    s_request_buf (setup.client, FF_SERVICE_TERRAIN, &body);
    s_expect_code (setup.client, "unknown_terrain", NULL);
    //  The file is in terrains/, named by its id.
    char path[1200];
    snprintf (path, sizeof path, "%s/terrains/%s.ffb", setup.config.data_dir, terrain.id);
    struct stat info;
    FF_CHECK (stat (path, &info) == 0 && (size_t) info.st_size == terrain.size);
    s_terrain_free (&another);
    s_terrain_free (&terrain);
    s_teardown (&setup);
}

void
test_broker_store_refuses_a_corrupt_upload (void)
{
    s_setup_t setup;
    s_setup (&setup, "corrupt", NULL);
    char dir[1200], message[FF_ERR_MESSAGE_MAX];
    snprintf (dir, sizeof dir, "%s/terrains", setup.config.data_dir);
    size_t stored = s_files_in (dir);
    s_terrain_t terrain;
    s_terrain_make (&terrain, 30, 5);
    //  One bit of one record: still a canonical sample, but the bytes no
    //  longer hash to the id.
    terrain.bytes[40] ^= 0x01;
    s_upload (setup.client, terrain.id, terrain.bytes, terrain.size, 256, message);
    FF_CHECK_CONTAINS (message, "bad_request");
    FF_CHECK_CONTAINS (message, "hash to");
    FF_CHECK_CONTAINS (message, terrain.id);
    FF_CHECK (!s_has (setup.client, terrain.id, NULL));
    terrain.bytes[40] ^= 0x01;
    //  Right bytes, wrong checksum at the end.
    terrain.bytes[terrain.size - 1] ^= 0x80;
    s_upload (setup.client, terrain.id, terrain.bytes, terrain.size, 256, message);
    FF_CHECK_CONTAINS (message, "checksum");
    terrain.bytes[terrain.size - 1] ^= 0x80;
    //  A normal that is not unit: not canonical, refused as it arrives.
    ff_put_f32le (terrain.bytes + 16 + 24 * 3 + 16, 2.0f);
    s_upload (setup.client, terrain.id, terrain.bytes, terrain.size, 256, message);
    FF_CHECK_CONTAINS (message, "sample 3");
    //  A header that lies about the count.
    ff_put_u64le (terrain.bytes + 8, 31);
    s_upload (setup.client, terrain.id, terrain.bytes, terrain.size, 256, message);
    FF_CHECK_CONTAINS (message, "31 samples");
    //  Nothing stored, nothing left behind.
    FF_CHECK (!s_has (setup.client, terrain.id, NULL));
    FF_CHECK_INT (s_files_in (dir), stored);
    snprintf (dir, sizeof dir, "%s/incoming", setup.config.data_dir);
    FF_CHECK_INT (s_files_in (dir), 0);
    s_terrain_free (&terrain);
    s_teardown (&setup);
}

void
test_broker_store_refuses_bad_terrain_ids (void)
{
    s_setup_t setup;
    s_setup (&setup, "badid", NULL);
    static const char *ids[] = {
        "../../etc", "../../etc/passwd", "", "ABC",
        "0000000000000000000000000000000000000000000000000000000000000000/"};
    for (size_t i = 0; i < sizeof ids / sizeof ids[0]; i++) {
        static const char *ops[] = {"has", "get", "put"};
        for (int op = 0; op < 3; op++) {
            ff_buf_t body;
            ff_buf_init (&body, 0);
            ff_mp_write_map (&body, op == 2 ? 6 : op == 1 ? 5 : 3);
            ff_mp_write_str (&body, "v");
            ff_mp_write_int (&body, 1);
            ff_mp_write_str (&body, "op");
            ff_mp_write_str (&body, ops[op]);
            ff_mp_write_str (&body, "terrain");
            ff_mp_write_str (&body, ids[i]);
            if (op >= 1) {
                ff_mp_write_str (&body, "offset");
                ff_mp_write_int (&body, 0);
                ff_mp_write_str (&body, op == 1 ? "length" : "total");
                ff_mp_write_int (&body, 100);
            }
            if (op == 2) {
                ff_mp_write_str (&body, "data");
                ff_mp_write_bin (&body, "FFTB", 4);
            }
            s_request_buf (setup.client, FF_SERVICE_TERRAIN, &body);
            s_expect_code (setup.client, "bad_request", "terrain");
        }
    }
    //  The store checks on its own too, whoever calls it.
    broker_store_config_t config = broker_store_config_default ();
    broker_store_t *store = broker_store_new (ff_test_path ("badid-direct"), &config, NULL);
    FF_CHECK (store);
    ff_proto_failure_t failure;
    uint64_t received, size;
    bool complete;
    uint8_t *data;
    size_t length;
    FF_CHECK (broker_store_put (store, "c", "@c", "../../etc/passwd", 0, 72,
                                (const uint8_t *) "FFTB", 4, 0, &received, &complete, &failure)
              == -1);
    FF_CHECK_INT (failure.code, FF_PROTO_BAD_REQUEST);
    FF_CHECK (broker_store_get (store, "../x", 0, 10, &data, &length, &size, &failure) == -1);
    FF_CHECK (!broker_store_has (store, "..", NULL));
    broker_store_destroy (&store);
    broker_store_destroy (&store);
    s_teardown (&setup);
}

void
test_broker_store_survives_a_restart (void)
{
    broker_config_t config;
    s_config (&config, "restart");
    char endpoint[256];
    zactor_t *broker = s_start (&config, endpoint);
    zsock_t *client = s_dealer (endpoint);
    s_terrain_t terrain;
    s_terrain_make (&terrain, 25, 1);
    s_upload_ok (client, &terrain);
    //  An upload in progress when the broker stops does not survive it.
    s_terrain_t partial;
    s_terrain_make (&partial, 25, 2);
    s_send_put (client, partial.id, partial.bytes, 0, 50, partial.size);
    s_expect_code (client, "", NULL);
    zsock_destroy (&client);
    zactor_destroy (&broker);

    //  Junk an operator left in terrains/: ignored, never deleted.
    char path[1200];
    snprintf (path, sizeof path, "%s/terrains/junk.ffb", config.data_dir);
    FILE *junk = fopen (path, "w");
    FF_CHECK (junk);
    fputs ("junk", junk);
    fclose (junk);
    snprintf (path, sizeof path, "%s/terrains/%s.ffb", config.data_dir, partial.id);
    junk = fopen (path, "w");
    FF_CHECK (junk);
    fwrite (terrain.bytes, 1, terrain.size, junk); //  another terrain's bytes
    fclose (junk);

    broker = s_start (&config, endpoint);
    client = s_dealer (endpoint);
    uint64_t size = 0;
    FF_CHECK (s_has (client, terrain.id, &size));
    FF_CHECK_INT (size, terrain.size);
    FF_CHECK (!s_has (client, partial.id, NULL));
    FF_CHECK_INT (s_status_number (client, "broker", "store_terrains"), 1);
    snprintf (path, sizeof path, "%s/terrains/junk.ffb", config.data_dir);
    FF_CHECK (access (path, F_OK) == 0);
    snprintf (path, sizeof path, "%s/incoming", config.data_dir);
    FF_CHECK_INT (s_files_in (path), 0);
    //  And a job on the stored terrain is accepted.
    s_send_query (client, "after-restart", "", terrain.id, 1);
    s_expect_nothing (client); //  queued: no worker
    FF_CHECK_INT (s_status_number (client, "jobs", "queued"), 1);
    zsock_destroy (&client);
    zactor_destroy (&broker);
    s_terrain_free (&terrain);
    s_terrain_free (&partial);
    zsys_shutdown ();
}

//  Send raw frames from sock.
static void
s_send_frames (zsock_t *sock, size_t count, const char *const *frames, const size_t *sizes)
{
    zmsg_t *msg = zmsg_new ();
    for (size_t i = 0; i < count; i++)
        zmsg_addmem (msg, frames[i], sizes[i]);
    FF_CHECK (zmsg_send (&msg, sock) == 0);
}

void
test_broker_malformed_traffic_is_dropped_or_answered (void)
{
    s_setup_t setup;
    s_setup (&setup, "malformed", NULL);
    zsock_t *bad = s_dealer (setup.endpoint);
    //  Not well-formed REQUESTs: dropped without an answer.
    static const char *const hello[] = {"hello"};
    static const char *const old[] = {"MDPC01", "\x01", "footfall.status", "x"};
    static const char *const command[] = {"MDPC02", "\x09", "footfall.status", "x"};
    static const char *const short_[] = {"MDPC02", "\x01"};
    static const char *const long_[] = {
        "MDPC02", "\x01", "footfall.status", "a", "b", "c", "d", "e", "f", "g", "h", "i"};
    static const char *const empty[] = {"MDPC02", "\x01", "", "x"};
    size_t sizes[12];
    for (size_t i = 0; i < 12; i++)
        sizes[i] = strlen (long_[i]);
    s_send_frames (bad, 1, hello, (size_t[]){5});
    s_send_frames (bad, 4, old, (size_t[]){6, 1, 15, 1});
    s_send_frames (bad, 4, command, (size_t[]){6, 1, 15, 1});
    s_send_frames (bad, 2, short_, (size_t[]){6, 1});
    s_send_frames (bad, 12, long_, sizes);
    s_send_frames (bad, 4, empty, (size_t[]){6, 1, 0, 1});
    s_expect_nothing (bad);
    //  Well-formed REQUESTs with bad bodies: answered with errors.
    static const struct
    {
        const char *service;
        const char *body;
        size_t size;
        const char *code;
    } cases[] = {
        {FF_SERVICE_WALK, "\xc1\xff\x00", 3, "bad_request"},
        {FF_SERVICE_WALK, "\x93\x01\x02\x03", 4, "bad_request"},
        {FF_SERVICE_WALK, "\x82\xa1v\x63\xa3job\xa1\x61", 10, "unsupported_version"},
        {FF_SERVICE_QUERY, "", 0, "bad_request"},
        {FF_SERVICE_TERRAIN, "\x81\xa1v\x01", 4, "bad_request"},
        {FF_SERVICE_STATUS, "garbage", 7, "bad_request"},
        {"no.such.service", "\x81\xa1v\x01", 4, "unknown_service"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        s_request (bad, cases[i].service, cases[i].body, cases[i].size);
        s_expect_code (bad, cases[i].code, NULL);
    }
    //  A job request whose body is bad but has a job id: the error names it.
    s_request (bad, FF_SERVICE_WALK, "\x82\xa1v\x01\xa3job\xa4kept", 13);
    zmsg_t *msg = s_final (bad, S_DEADLINE_MS);
    FF_CHECK (msg);
    FF_CHECK_STR (s_code (msg, NULL), "bad_request");
    zframe_t *body = s_body (msg);
    FF_CHECK (s_holds (zframe_data (body), zframe_size (body), "kept"));
    zmsg_destroy (&msg);
    //  A job on a terrain the store lacks.
    s_send_query (bad, "q", "", "0000000000000000000000000000000000000000000000000000000000000000",
                  1);
    s_expect_code (bad, "unknown_terrain", NULL);

    //  Workers speaking nonsense: DISCONNECT, and forgotten.
    zsock_t *worker = s_worker (setup.endpoint);
    s_workers_until (setup.client, 1);
    static const char *const unknown[] = {"MDPW02", "\x09"};
    s_send_frames (worker, 2, unknown, (size_t[]){6, 1});
    zmsg_t *ignored = NULL;
    FF_CHECK_INT (s_worker_next (worker, S_DEADLINE_MS, &ignored), FF_MDPW_DISCONNECT);
    s_workers_until (setup.client, 0);
    zsock_t *stranger = s_dealer (setup.endpoint);
    static const char *const final[] = {"MDPW02", "\x04", "addr", "", "x", "y"};
    s_send_frames (stranger, 6, final, (size_t[]){6, 1, 4, 0, 1, 1});
    FF_CHECK_INT (s_worker_next (stranger, S_DEADLINE_MS, &ignored), FF_MDPW_DISCONNECT);
    static const char *const beat[] = {"MDPW02", "\x05"};
    s_send_frames (stranger, 2, beat, (size_t[]){6, 1});
    FF_CHECK_INT (s_worker_next (stranger, S_DEADLINE_MS, &ignored), FF_MDPW_DISCONNECT);
    static const char *const no_command[] = {"MDPW02"};
    s_send_frames (stranger, 1, no_command, (size_t[]){6});
    FF_CHECK_INT (s_worker_next (stranger, S_DEADLINE_MS, &ignored), FF_MDPW_DISCONNECT);
    //  A registered worker whose FINAL is malformed (a bad report).
    zsock_t *sloppy = s_worker (setup.endpoint);
    s_send_query (setup.client, "sloppy", "", setup.terrain.id, 1);
    zmsg_t *request = s_worker_job (sloppy, FF_SERVICE_QUERY);
    zmsg_t *reply = zmsg_new ();
    zmsg_addstr (reply, FF_MDP_WORKER);
    zmsg_addmem (reply, "\x04", 1);
    zframe_t *address = s_request_address (request);
    zmsg_addmem (reply, zframe_data (address), zframe_size (address));
    zmsg_addmem (reply, "", 0);
    zmsg_addmem (reply, "\x81\xa1v\x01", 4);
    zmsg_addmem (reply, "not a report", 12);
    FF_CHECK (zmsg_send (&reply, sloppy) == 0);
    FF_CHECK_INT (s_worker_next (sloppy, S_DEADLINE_MS, &ignored), FF_MDPW_DISCONNECT);
    //  Its job went back to the queue; a good worker does it.
    zsock_t *good = s_worker (setup.endpoint);
    zmsg_destroy (&request);
    request = s_worker_job (good, FF_SERVICE_QUERY);
    s_worker_final (good, &request, "good", NULL);
    s_expect_code (setup.client, "", NULL);

    //  And the good client is served all along.
    char *json = s_status_json (setup.client);
    FF_CHECK_CONTAINS (json, "\"done\":1");
    free (json);
    zsock_destroy (&stranger);
    zsock_destroy (&bad);
    s_teardown (&setup);
}

void
test_broker_term_drains_in_flight_jobs (void)
{
    s_setup_t setup;
    s_setup (&setup, "drain", NULL);
    zsock_t *worker = s_worker (setup.endpoint);
    zsock_t *other = s_dealer (setup.endpoint);
    s_send_query (setup.client, "in-flight", "", setup.terrain.id, 1);
    zmsg_t *request = s_worker_job (worker, FF_SERVICE_QUERY);
    s_send_query (other, "queued", "", setup.terrain.id, 2); //  waits: the worker is busy
    s_status_until (setup.client, "jobs", "queued", 1);

    zstr_send (setup.broker, "$TERM");
    s_expect_code (other, "shutting_down", NULL); //  the queued job will not run
    s_send_query (other, "new", "", setup.terrain.id, 3);
    s_expect_code (other, "shutting_down", NULL);
    char *json = s_status_json (other);
    FF_CHECK_CONTAINS (json, "\"shutting_down\":true");
    free (json);
    //  The job in flight finishes and is answered...
    s_worker_final (worker, &request, "proc", NULL);
    s_expect_code (setup.client, "", NULL);
    //  ...and the worker is told to go.
    zmsg_t *ignored = NULL;
    FF_CHECK_INT (s_worker_next (worker, S_DEADLINE_MS, &ignored), FF_MDPW_DISCONNECT);
    zsock_destroy (&other);
    s_teardown (&setup);
}

static void
s_short_drain (broker_config_t *config)
{
    config->drain_timeout_ms = 300;
}

void
test_broker_drain_is_bounded_by_its_timeout (void)
{
    s_setup_t setup;
    s_setup (&setup, "drain-timeout", s_short_drain);
    zsock_t *worker = s_worker (setup.endpoint);
    s_send_query (setup.client, "never-ends", "", setup.terrain.id, 1);
    zmsg_t *request = s_worker_job (worker, FF_SERVICE_QUERY);
    int64_t started = zclock_mono ();
    zstr_send (setup.broker, "$TERM");
    s_expect_code (setup.client, "shutting_down", NULL);
    zmsg_t *ignored = NULL;
    FF_CHECK_INT (s_worker_next (worker, S_DEADLINE_MS, &ignored), FF_MDPW_DISCONNECT);
    FF_CHECK (zclock_mono () - started < S_DEADLINE_MS);
    zmsg_destroy (&request);
    s_teardown (&setup);
}

void
test_broker_start_fails_cleanly (void)
{
    broker_config_t config;
    s_config (&config, "fails");
    snprintf (config.endpoint, sizeof config.endpoint, "nonsense://here");
    char error[256] = "";
    FF_CHECK (broker_start (&config, error, sizeof error) == NULL);
    FF_CHECK_CONTAINS (error, "--bind");
    s_config (&config, "fails");
    config.data_dir[0] = 0;
    FF_CHECK (broker_start (&config, error, sizeof error) == NULL);
    FF_CHECK_CONTAINS (error, "--data");
    s_config (&config, "fails");
    config.max_chunk = config.max_message;
    FF_CHECK (broker_config_check (&config, error, sizeof error) == -1);
    FF_CHECK_CONTAINS (error, "--max-chunk");
    //  A data directory that is a file.
    s_config (&config, "fails-file");
    FILE *file = fopen (config.data_dir, "w");
    FF_CHECK (file);
    fclose (file);
    FF_CHECK (broker_start (&config, error, sizeof error) == NULL);
    FF_CHECK_CONTAINS (error, "not a directory");
    //  The PORT command.
    s_config (&config, "fails");
    char endpoint[256];
    zactor_t *broker = s_start (&config, endpoint);
    zstr_send (broker, "PORT");
    char *port = zstr_recv (broker);
    FF_CHECK (port && strstr (endpoint, port) && atoi (port) > 0);
    zstr_free (&port);
    zactor_destroy (&broker);
    zsys_shutdown ();
}

void
test_broker_gives_up_a_job_its_workers_die_on (void)
{
    s_setup_t setup;
    s_setup (&setup, "poison", NULL);
    s_send_query (setup.client, "poison", "", setup.terrain.id, 1);
    for (int run = 0; run < 5; run++) {
        zsock_t *worker = s_worker (setup.endpoint);
        zmsg_t *request = s_worker_job (worker, FF_SERVICE_QUERY);
        zmsg_destroy (&request);
        zsock_send (worker, "sb", FF_MDP_WORKER, "\x06", (size_t) 1); //  DISCONNECT: it "dies"
        if (run < 4)
            s_expect_nothing (setup.client);
    }
    s_expect_code (setup.client, "internal", "5 times");
    FF_CHECK_INT (s_status_number (setup.client, "jobs", "requeued"), 4);
    FF_CHECK_INT (s_status_number (setup.client, "jobs", "running"), 0);
    FF_CHECK_INT (s_status_number (setup.client, "jobs", "queued"), 0);
    s_teardown (&setup);
}

static void
s_quick_uploads (broker_config_t *config)
{
    config->upload_timeout_ms = 300;
    config->heartbeat_ms = 100;
}

//  An upload that no chunk of bytes reaches for longer than the timeout is
//  forgotten: left alone, or (poke) sent empty chunks all the while, which
//  must not hold it open (no slot held forever for nothing).
static void
s_check_upload_expires (const char *dir, bool poke)
{
    s_setup_t setup;
    s_setup (&setup, dir, s_quick_uploads);
    s_terrain_t terrain;
    s_terrain_make (&terrain, 30, 7);
    s_send_put (setup.client, terrain.id, terrain.bytes, 0, 100, terrain.size);
    s_expect_code (setup.client, "", NULL);
    char incoming[1200];
    snprintf (incoming, sizeof incoming, "%s/incoming", setup.config.data_dir);
    FF_CHECK_INT (s_files_in (incoming), 1);
    int64_t deadline = zclock_mono () + S_DEADLINE_MS;
    while (s_files_in (incoming) > 0) {
        FF_CHECK_MSG (zclock_mono () < deadline, "the stale upload is still there");
        if (poke) {
            s_send_put (setup.client, terrain.id, terrain.bytes, 100, 0, terrain.size);
            zmsg_t *reply = s_final (setup.client, S_DEADLINE_MS);
            FF_CHECK (reply);
            zmsg_destroy (&reply);
        }
        zclock_sleep (20);
    }
    s_send_put (setup.client, terrain.id, terrain.bytes, 100, 100, terrain.size);
    s_expect_code (setup.client, "bad_request", "no upload");
    s_terrain_free (&terrain);
    s_teardown (&setup);
}

void
test_broker_store_drops_stale_uploads (void)
{
    s_check_upload_expires ("stale", false);
}

void
test_broker_store_empty_chunks_do_not_hold_an_upload (void)
{
    s_check_upload_expires ("empty-chunks", true);
}

//  A client that reads one message at a time into a small kernel buffer,
//  in a libzmq context of its own with its own I/O thread, as in a
//  process of its own (czmq's calls take a plain libzmq socket too).
static zsock_t *
s_slow_reader (const char *endpoint, void **context_p)
{
    void *context = zmq_ctx_new ();
    void *socket = context ? zmq_socket (context, ZMQ_DEALER) : NULL;
    FF_CHECK (socket);
    int one = 1, small = 16 << 10, zero = 0;
    FF_CHECK (zmq_setsockopt (socket, ZMQ_RCVHWM, &one, sizeof one) == 0);
    FF_CHECK (zmq_setsockopt (socket, ZMQ_RCVBUF, &small, sizeof small) == 0);
    FF_CHECK (zmq_setsockopt (socket, ZMQ_LINGER, &zero, sizeof zero) == 0);
    FF_CHECK (zmq_connect (socket, endpoint) == 0);
    *context_p = context;
    return (zsock_t *) socket;
}

static void
s_slow_reader_close (zsock_t *reader, void *context)
{
    zmq_close (reader);
    zmq_ctx_term (context);
}

//  Read count replies from a slow reader: each is ok or busy naming
//  --max-unsent. How many of each, in *ok and *refused.
static void
s_read_ok_or_refused (zsock_t *reader, int count, int *ok, int *refused)
{
    *ok = *refused = 0;
    for (int i = 0; i < count; i++) {
        zmsg_t *msg = s_final (reader, S_DEADLINE_MS);
        FF_CHECK_MSG (msg, "reply %d of %d missing", i + 1, count);
        char message[FF_ERR_MESSAGE_MAX];
        const char *code = s_code (msg, message);
        if (strcmp (code, "busy") == 0) {
            FF_CHECK_MSG (strstr (message, "--max-unsent"), "%s", message);
            (*refused)++;
        } else {
            FF_CHECK_STR (code, "");
            (*ok)++;
        }
        zmsg_destroy (&msg);
    }
}

static void
s_small_unsent (broker_config_t *config)
{
    config->max_chunk = 64 << 10;
    config->max_unsent = 256 << 10;
    config->max_unsent_total = 512 << 10;
}

//  A get of one chunk.
static void
s_send_get (zsock_t *client, const char *id, uint64_t offset, uint64_t length)
{
    ff_proto_terrain_request_t request = {
        .op = FF_TERRAIN_OP_GET, .offset = offset, .length = length};
    snprintf (request.terrain, sizeof request.terrain, "%s", id);
    s_send_terrain_request (client, &request);
}

void
test_broker_unread_replies_are_bounded_per_connection (void)
{
    s_setup_t setup;
    s_setup (&setup, "unsent", s_small_unsent);
    s_terrain_t big;
    s_terrain_make (&big, 4000, 3); //  about 100 KB: every get below is a full 64 KiB chunk
    s_upload_ok (setup.client, &big);
    FF_CHECK (big.size > 64 << 10);
    //  A client that asks for chunk after chunk and does not read: its
    //  socket takes one message, its kernel buffer a little, and the rest
    //  would wait in the broker. 400 chunks are 25 MiB.
    //  The broker takes the reader's gets in turn with other peers' requests,
    //  so before anything is read the test waits until the broker is seen
    //  near the bound, or its unread bytes stop changing (it took them all):
    //  reading sooner, a slow ASan broker could serve every get as the test
    //  read. Now and then the reader's own libzmq takes in every reply,
    //  RCVHWM 1 or not, and nothing is refused: the broker held nothing, and
    //  a new reader tries again (three at most).
    const int gets = 400;
    void *reader_context = NULL;
    zsock_t *reader = NULL;
    int chunks = 0, refused = 0;
    for (int attempt = 0; attempt < 3 && refused == 0; attempt++) {
        if (reader)
            s_slow_reader_close (reader, reader_context);
        reader = s_slow_reader (setup.endpoint, &reader_context);
        s_send_get (reader, big.id, 0, 64 << 10); //  connected, and served
        s_expect_code (reader, "", NULL);
        for (int i = 0; i < gets; i++)
            s_send_get (reader, big.id, 0, 64 << 10);
        int64_t deadline = zclock_mono () + S_DEADLINE_MS;
        long long unsent = -1, last = -2;
        for (int same = 0; same < 10 && unsent < (192 << 10) && zclock_mono () < deadline;) {
            unsent = s_status_number (setup.client, "broker", "unsent_bytes");
            same = unsent == last ? same + 1 : 0;
            last = unsent;
            zmsg_t *nothing = s_recv (setup.client, 20);
            FF_CHECK (!nothing);
        }
        //  What the broker holds for it never passes the bound (what ZeroMQ
        //  has written out, the kernel holds: a few MiB at most). The status
        //  counts every connection's unread bytes; only this one's can be
        //  unread here.
        for (int i = 0; i < 20; i++)
            FF_CHECK (s_status_number (setup.client, "broker", "unsent_bytes") <= (256 << 10));
        //  Meanwhile another connection is served (the broker's bound is per
        //  connection, and the slow one's share leaves room for others).
        s_send_get (setup.client, big.id, 0, 64 << 10);
        s_expect_code (setup.client, "", NULL);
        //  Every get is answered: the chunk, or busy naming the bound once
        //  the unread replies reached it.
        s_read_ok_or_refused (reader, gets, &chunks, &refused);
    }
    FF_CHECK_MSG (refused > 0 && chunks > 0, "%d chunks, %d refused", chunks, refused);
    //  Once read, the connection's share is free again.
    int64_t deadline = zclock_mono () + S_DEADLINE_MS;
    const char *code = "busy";
    while (strcmp (code, "busy") == 0) {
        FF_CHECK_MSG (zclock_mono () < deadline, "the connection's replies were read, still busy");
        s_send_get (reader, big.id, 0, 64 << 10);
        zmsg_t *msg = s_final (reader, S_DEADLINE_MS);
        FF_CHECK (msg);
        code = s_code (msg, NULL);
        FF_CHECK (strcmp (code, "busy") == 0 || strcmp (code, "") == 0);
        zmsg_destroy (&msg);
    }
    s_slow_reader_close (reader, reader_context);
    s_terrain_free (&big);
    s_teardown (&setup);
}

void
test_broker_unread_job_replies_stop_new_jobs_from_that_connection (void)
{
    s_setup_t setup;
    s_setup (&setup, "unsent-jobs", s_small_unsent);
    zsock_t *worker = s_worker (setup.endpoint);
    void *reader_context;
    zsock_t *reader = s_slow_reader (setup.endpoint, &reader_context);
    //  One job with a large reply (about 70 KB), then the same request again
    //  and again, never read: each retry is answered from the results.
    s_reply_answers = 1200;
    ff_buf_t body;
    s_query_body (&body, "big", "", setup.terrain.id, 0.5);
    s_request (reader, FF_SERVICE_QUERY, body.data, body.length);
    zmsg_t *request = s_worker_job (worker, FF_SERVICE_QUERY);
    s_worker_final (worker, &request, "proc-a", NULL);
    s_reply_answers = 1;
    s_expect_code (reader, "", NULL); //  the job is done: retries now find its result
    const int retries = 400;
    for (int i = 0; i < retries; i++)
        s_request (reader, FF_SERVICE_QUERY, body.data, body.length);
    //  Another connection's job is served meanwhile.
    ff_buf_t other;
    s_query_body (&other, "other", "", setup.terrain.id, 0.5);
    s_request (setup.client, FF_SERVICE_QUERY, other.data, other.length);
    request = s_worker_job (worker, FF_SERVICE_QUERY);
    s_worker_final (worker, &request, "proc-a", NULL);
    s_expect_code (setup.client, "", NULL);
    //  Every request of the reader is answered: the reply, or busy naming
    //  the bound once its unread replies reached it.
    int replies, refused;
    s_read_ok_or_refused (reader, retries, &replies, &refused);
    FF_CHECK_MSG (refused > 0 && replies > 0, "%d replies, %d refused", replies, refused);
    ff_buf_free (&body);
    ff_buf_free (&other);
    s_slow_reader_close (reader, reader_context);
    s_teardown (&setup); //  and the fake worker
}

//  A put naming a client (the name its sender chooses).
static void
s_send_put_as (zsock_t *client, const char *name, const s_terrain_t *terrain, size_t length)
{
    ff_proto_terrain_request_t request = {
        .op = FF_TERRAIN_OP_PUT,
        .total = terrain->size,
        .data = terrain->bytes,
        .data_length = length,
    };
    snprintf (request.terrain, sizeof request.terrain, "%s", terrain->id);
    snprintf (request.client, sizeof request.client, "%s", name);
    s_send_terrain_request (client, &request);
}

void
test_broker_store_counts_uploads_by_connection (void)
{
    s_setup_t setup;
    s_setup (&setup, "uploads-each", NULL);
    enum
    {
        EACH = 8
    }; //  the store's default max_uploads_each
    s_terrain_t terrains[EACH + 2];
    for (int i = 0; i < EACH + 2; i++)
        s_terrain_make (&terrains[i], 30, 100 + i);
    //  One connection, a new client name for every upload: the names do
    //  not buy it more than its connection's share.
    for (int i = 0; i < EACH; i++) {
        char name[16];
        snprintf (name, sizeof name, "x%d", i);
        s_send_put_as (setup.client, name, &terrains[i], 100);
        s_expect_code (setup.client, "", NULL);
    }
    s_send_put_as (setup.client, "x-extra", &terrains[EACH], 100);
    s_expect_code (setup.client, "busy", "too many uploads");
    //  Another connection still uploads.
    zsock_t *other = s_dealer (setup.endpoint);
    s_send_put_as (other, "x-extra", &terrains[EACH + 1], 100);
    s_expect_code (other, "", NULL);
    zsock_destroy (&other);
    for (int i = 0; i < EACH + 2; i++)
        s_terrain_free (&terrains[i]);
    s_teardown (&setup);
}

//  Lines in a file holding fragment.
static int
s_lines_with (const char *path, const char *fragment)
{
    FILE *file = fopen (path, "r");
    FF_CHECK (file);
    char line[2048];
    int count = 0;
    while (fgets (line, sizeof line, file))
        if (strstr (line, fragment))
            count++;
    fclose (file);
    return count;
}

void
test_broker_survives_a_flood_of_nonsense (void)
{
    //  The broker's log goes to a file for this test: it must stay short.
    const char *log = ff_test_path ("flood.log");
    fflush (stderr);
    int saved = dup (2);
    FILE *file = fopen (log, "w");
    FF_CHECK (file && saved >= 0);
    dup2 (fileno (file), 2);
    fclose (file);

    s_setup_t setup;
    s_setup (&setup, "flood", NULL);
    zsock_t *bad = s_dealer (setup.endpoint);
    int64_t started = zclock_mono ();
    for (int i = 0; i < 2000; i++)
        zstr_send (bad, "nonsense");
    //  A good client is still answered, at once.
    char *json = s_status_json (setup.client);
    free (json);
    zsock_t *other = s_dealer (setup.endpoint);
    for (int i = 0; i < 2000; i++)
        zsock_send (other, "ss", "MDPC02", "junk");
    json = s_status_json (setup.client);
    free (json);
    s_status_number (setup.client, "jobs", "queued"); //  the flood has been read
    double seconds = (double) (zclock_mono () - started) / 1000.0;
    zsock_destroy (&other);
    zsock_destroy (&bad);
    s_teardown (&setup);

    fflush (stderr);
    dup2 (saved, 2);
    close (saved);
    int dropped = s_lines_with (log, "dropped");
    FF_CHECK_MSG (dropped >= 1 && dropped <= 20 * ((int) seconds + 2),
                  "%d lines about dropped messages in %.1f s", dropped, seconds);
}

//  -------------------------------------------------------------------------
//  The modules alone

static broker_request_t
s_plain_request (const char *id, const char *client, uint8_t hash)
{
    broker_request_t request = {id, client, "", FF_SERVICE_QUERY, {0}};
    memset (request.hash, hash, sizeof request.hash);
    return request;
}

void
test_broker_jobs_round_robin_and_bounds (void)
{
    broker_jobs_config_t config = broker_jobs_config_default ();
    config.max_results = 600;
    broker_jobs_t *jobs = broker_jobs_new (&config);
    zframe_t *waiter = zframe_new ("w", 1);
    char why[128];
    //  Client a queues five, b two, c one: served a b c a b a a a.
    const char *order[][2] = {{"a1", "a"}, {"a2", "a"}, {"a3", "a"}, {"a4", "a"},
                              {"a5", "a"}, {"b1", "b"}, {"b2", "b"}, {"c1", "c"}};
    for (size_t i = 0; i < 8; i++) {
        broker_request_t request = s_plain_request (order[i][0], order[i][1], 1);
        zframe_t *body = zframe_new ("body", 4);
        zmq_msg_t *reply = NULL;
        FF_CHECK_INT (broker_jobs_submit (jobs, &request, waiter, &body, &reply, why, sizeof why),
                      BROKER_SUBMIT_QUEUED);
        FF_CHECK (!body);
    }
    const char *expected[] = {"a1", "b1", "c1", "a2", "b2", "a3", "a4"};
    broker_job_t *running[8];
    for (size_t i = 0; i < 7; i++) {
        running[i] = broker_jobs_next (jobs);
        FF_CHECK_STR (broker_job_id (running[i]), expected[i]);
    }
    //  a4's worker died: a4 runs next, before a5.
    broker_jobs_requeue (jobs, running[6]);
    FF_CHECK (broker_jobs_next (jobs) == running[6]);
    FF_CHECK_STR (broker_job_id (broker_jobs_next (jobs)), "a5");
    FF_CHECK (broker_jobs_next (jobs) == NULL);
    broker_jobs_stats_t stats;
    broker_jobs_stats (jobs, &stats);
    FF_CHECK_INT (stats.running, 8);
    FF_CHECK_INT (stats.requeued, 1);
    //  Finished jobs go to the results cache, bounded by bytes: the oldest
    //  leave first.
    static const uint8_t zeros[100];
    zframe_t *reply = zframe_new (zeros, sizeof zeros);
    for (size_t i = 0; i < 3; i++)
        broker_jobs_finish (jobs, &running[i], reply, true);
    broker_jobs_stats (jobs, &stats);
    FF_CHECK_INT (stats.results, 1); //  600 bytes hold one 100-byte reply and its overhead
    broker_request_t retry = s_plain_request ("c1", "c", 1);
    zframe_t *body = zframe_new ("body", 4);
    zmq_msg_t *cached = NULL; //  lent: the table's own
    FF_CHECK_INT (broker_jobs_submit (jobs, &retry, waiter, &body, &cached, why, sizeof why),
                  BROKER_SUBMIT_CACHED);
    FF_CHECK (cached && zmq_msg_size (cached) == 100);
    broker_request_t conflict = s_plain_request ("c1", "c", 2);
    FF_CHECK_INT (broker_jobs_submit (jobs, &conflict, waiter, &body, &cached, why, sizeof why),
                  BROKER_SUBMIT_CONFLICT);
    broker_request_t evicted = s_plain_request ("a1", "a", 1);
    FF_CHECK_INT (broker_jobs_submit (jobs, &evicted, waiter, &body, &cached, why, sizeof why),
                  BROKER_SUBMIT_QUEUED);
    zframe_destroy (&reply);
    zframe_destroy (&waiter);
    broker_jobs_destroy (&jobs);
    broker_jobs_destroy (&jobs);
}

void
test_broker_jobs_cached_reply_is_shared_not_copied (void)
{
    broker_jobs_config_t config = broker_jobs_config_default ();
    broker_jobs_t *jobs = broker_jobs_new (&config);
    zframe_t *waiter = zframe_new ("w", 1);
    char why[128];
    broker_request_t request = s_plain_request ("big", "x", 1);
    zframe_t *body = zframe_new ("b", 1);
    zmq_msg_t *cached = NULL;
    FF_CHECK_INT (broker_jobs_submit (jobs, &request, waiter, &body, &cached, why, sizeof why),
                  BROKER_SUBMIT_QUEUED);
    broker_job_t *job = broker_jobs_next (jobs);
    //  A reply as a worker's FINAL brings it, shared as the broker keeps it.
    zmq_msg_t received, kept;
    FF_CHECK (zmq_msg_init_size (&received, 1 << 20) == 0);
    memset (zmq_msg_data (&received), 7, 1 << 20);
    zmq_msg_init (&kept);
    FF_CHECK (zmq_msg_copy (&kept, &received) == 0);
    broker_jobs_finish_taking (jobs, &job, &kept, true);
    FF_CHECK (!job);
    zmq_msg_close (&kept);
    //  Every retry is answered with those same bytes: no copy of a megabyte
    //  a request, however many retries pile up unread.
    for (int i = 0; i < 3; i++) {
        body = zframe_new ("b", 1);
        FF_CHECK_INT (broker_jobs_submit (jobs, &request, waiter, &body, &cached, why, sizeof why),
                      BROKER_SUBMIT_CACHED);
        FF_CHECK (zmq_msg_size (cached) == 1 << 20);
        FF_CHECK (zmq_msg_data (cached) == zmq_msg_data (&received));
        zframe_destroy (&body);
    }
    zmq_msg_close (&received);
    zframe_destroy (&waiter);
    broker_jobs_destroy (&jobs);
}

void
test_broker_jobs_waiters_are_bounded (void)
{
    broker_jobs_config_t config = broker_jobs_config_default ();
    config.max_waiters = 3;
    broker_jobs_t *jobs = broker_jobs_new (&config);
    zframe_t *waiter = zframe_new ("w", 1);
    char why[128];
    broker_request_t request = s_plain_request ("j", "x", 1);
    zframe_t *body = zframe_new ("b", 1);
    zmq_msg_t *reply = NULL;
    FF_CHECK_INT (broker_jobs_submit (jobs, &request, waiter, &body, &reply, why, sizeof why),
                  BROKER_SUBMIT_QUEUED);
    for (int i = 0; i < 2; i++) {
        body = zframe_new ("b", 1);
        FF_CHECK_INT (broker_jobs_submit (jobs, &request, waiter, &body, &reply, why, sizeof why),
                      BROKER_SUBMIT_JOINED);
        zframe_destroy (&body);
    }
    body = zframe_new ("b", 1);
    FF_CHECK_INT (broker_jobs_submit (jobs, &request, waiter, &body, &reply, why, sizeof why),
                  BROKER_SUBMIT_BUSY);
    zframe_destroy (&body);
    broker_job_t *job = broker_jobs_next (jobs);
    FF_CHECK_INT (broker_job_waiters (job), 3);
    broker_jobs_abandon (jobs, &job);
    FF_CHECK (!job);
    broker_jobs_stats_t stats;
    broker_jobs_stats (jobs, &stats);
    FF_CHECK_INT (stats.failed, 1);
    FF_CHECK_INT (broker_jobs_clients (jobs), 0);
    zframe_destroy (&waiter);
    broker_jobs_destroy (&jobs);
}

static void
s_count_purged (void *arg, zframe_t *routing_id, broker_job_t *job)
{
    (void) routing_id;
    (void) job;
    (*(int *) arg)++;
}

void
test_broker_workers_purge_every_expired_one (void)
{
    broker_workers_t *workers = broker_workers_new (100);
    //  Expiries out of order: a purge that stopped at the first live one
    //  (in any order) would leave some of the dead.
    int64_t expiries[] = {50, 500, 10, 700, 20, 900, 30};
    for (int i = 0; i < 7; i++) {
        char id[8];
        snprintf (id, sizeof id, "w%d", i);
        zframe_t *routing_id = zframe_new (id, strlen (id));
        FF_CHECK (broker_workers_add (workers, routing_id, expiries[i]));
        zframe_destroy (&routing_id);
    }
    int purged = 0;
    FF_CHECK_INT (broker_workers_purge (workers, 100, s_count_purged, &purged), 4);
    FF_CHECK_INT (purged, 4);
    FF_CHECK_INT (broker_workers_count (workers), 3);
    FF_CHECK_INT (broker_workers_purge (workers, 100, s_count_purged, &purged), 0);
    zframe_t *w1 = zframe_new ("w1", 2);
    FF_CHECK (broker_workers_lookup (workers, w1));
    zframe_destroy (&w1);
    broker_workers_destroy (&workers);
    broker_workers_destroy (&workers);
}

void
test_broker_workers_prefer_holders_then_the_least_loaded (void)
{
    broker_workers_t *workers = broker_workers_new (10);
    broker_worker_t *w[4];
    const char *names[4] = {"a1", "a2", "b1", "c1"};
    for (int i = 0; i < 4; i++) {
        zframe_t *routing_id = zframe_new (names[i], 2);
        w[i] = broker_workers_add (workers, routing_id, 1000);
        zframe_destroy (&routing_id);
    }
    //  Process A (a1, a2) holds T, process B (b1) holds nothing; c1 has not
    //  reported.
    char terrain[FF_TERRAIN_ID_HEX];
    memset (terrain, 'a', 64);
    terrain[64] = 0;
    char ids[1][FF_TERRAIN_ID_HEX];
    memcpy (ids[0], terrain, sizeof ids[0]);
    ff_proto_worker_report_t a = {.worker = "A",
                                  .threads = 2,
                                  .cache_bytes = 10,
                                  .cache_limit = 100,
                                  .cached_count = 1,
                                  .cached = ids};
    ff_proto_worker_report_t b = {.worker = "B", .threads = 1, .cache_limit = 100};
    broker_workers_report (workers, w[0], &a);
    broker_workers_report (workers, w[1], &a);
    broker_workers_report (workers, w[2], &b);
    bool holds;
    int dummy;
    broker_job_t *job = (broker_job_t *) &dummy; //  never dereferenced
    FF_CHECK (broker_workers_choose (workers, terrain, &holds) == w[0] && holds);
    broker_workers_assign (workers, w[0], job);
    FF_CHECK (broker_workers_choose (workers, terrain, &holds) == w[1] && holds);
    broker_workers_assign (workers, w[1], job);
    //  A is all busy: the least loaded of the rest, the longest idle first.
    FF_CHECK (broker_workers_choose (workers, terrain, &holds) == w[2] && !holds);
    broker_workers_release (workers, w[0]);
    //  A is half busy now, B idle: B for another terrain.
    FF_CHECK (broker_workers_choose (workers, "", &holds) == w[2] && !holds);
    FF_CHECK_INT (broker_workers_processes (workers), 3); //  A, B and the unreported
    FF_CHECK (broker_workers_remove (workers, &w[1]) == job);
    FF_CHECK (!w[1]);
    broker_workers_destroy (&workers);
}
