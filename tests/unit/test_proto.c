/*  test_proto.c - the farm's bodies: round trips, every refusal, damage.

    Malformed bodies are written as JSON and turned into msgpack by s_pack,
    which also understands a few strings of its own: "@f32:1.5" (a float
    32), "@bin:6869" (a bin of those bytes), "@raw:dd ff ff ff ff" (those
    bytes, spliced in as they are: heads that lie, ext values, duplicates)
    and "@str:N" (a string of N 'x'), so each case reads as the body it is.

    The test also writes proto/examples.md (FF_UPDATE_EXAMPLES=1) or checks
    that the committed one is what the codec writes today.
*/
#include "ff_mp.h"
#include "ff_proto.h"
#include "ff_test.h"

#include <jansson.h>

#define TID "0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef"
#define TID2 "fedcba9876543210fedcba9876543210fedcba9876543210fedcba9876543210"

//  -------------------------------------------------------------------------
//  Writing bodies by hand

static void
s_hex_bytes (const char *hex, ff_buf_t *out)
{
    for (const char *c = hex; *c;) {
        if (*c == ' ') {
            c++;
            continue;
        }
        unsigned byte;
        FF_CHECK_MSG (sscanf (c, "%2x", &byte) == 1, "bad hex at \"%s\"", c);
        uint8_t b = (uint8_t) byte;
        ff_buf_append (out, &b, 1);
        c += 2;
    }
}

static void
s_pack_value (json_t *value, ff_buf_t *out)
{
    switch (json_typeof (value)) {
        case JSON_OBJECT: {
            ff_mp_write_map (out, json_object_size (value));
            const char *key;
            json_t *item;
            json_object_foreach (value, key, item)
            {
                if (strncmp (key, "@raw:", 5) == 0)
                    s_hex_bytes (key + 5, out); //  a key of raw bytes
                else if (strncmp (key, "@str:", 5) == 0) {
                    json_t *text = json_string (key);
                    s_pack_value (text, out);
                    json_decref (text);
                } else
                    ff_mp_write_str (out, key);
                s_pack_value (item, out);
            }
            break;
        }
        case JSON_ARRAY: {
            ff_mp_write_array (out, json_array_size (value));
            size_t i;
            json_t *item;
            json_array_foreach (value, i, item) s_pack_value (item, out);
            break;
        }
        case JSON_STRING: {
            const char *text = json_string_value (value);
            if (strncmp (text, "@f32:", 5) == 0)
                ff_mp_write_float (out, strtof (text + 5, NULL));
            else if (strncmp (text, "@bin:", 5) == 0) {
                ff_buf_t bytes;
                ff_buf_init (&bytes, 0);
                s_hex_bytes (text + 5, &bytes);
                ff_mp_write_bin (out, bytes.data, bytes.length);
                ff_buf_free (&bytes);
            } else if (strncmp (text, "@raw:", 5) == 0)
                s_hex_bytes (text + 5, out);
            else if (strncmp (text, "@str:", 5) == 0) {
                size_t n = strtoul (text + 5, NULL, 10);
                char *s = malloc (n + 1);
                FF_CHECK (s);
                memset (s, 'x', n);
                ff_mp_write_strn (out, s, n);
                free (s);
            } else
                ff_mp_write_strn (out, text, json_string_length (value));
            break;
        }
        case JSON_INTEGER:
            ff_mp_write_int (out, json_integer_value (value));
            break;
        case JSON_REAL:
            ff_mp_write_double (out, json_real_value (value));
            break;
        case JSON_TRUE:
            ff_mp_write_bool (out, true);
            break;
        case JSON_FALSE:
            ff_mp_write_bool (out, false);
            break;
        case JSON_NULL:
            ff_mp_write_nil (out);
            break;
    }
}

//  The msgpack for a JSON text (see the top of the file); the caller frees.
static ff_buf_t
s_pack (const char *text)
{
    json_error_t error;
    json_t *root = json_loads (text, JSON_DECODE_ANY, &error);
    FF_CHECK_MSG (root, "test JSON: %s: %s", error.text, text);
    ff_buf_t out;
    ff_buf_init (&out, 0);
    s_pack_value (root, &out);
    json_decref (root);
    FF_CHECK (!out.failed);
    return out;
}

//  -------------------------------------------------------------------------
//  Every body, decoded through one door

typedef enum
{
    S_WALK_REQUEST,
    S_WALK_REPLY,
    S_QUERY_REQUEST,
    S_QUERY_REPLY,
    S_TERRAIN_REQUEST,
    S_TERRAIN_REPLY,
    S_WORKER_REPORT,
    S_STATUS_REQUEST,
    S_PEEK,
    S_BODY_COUNT
} s_body_t;

static const char *const s_body_names[] = {"walk request",  "walk reply",      "query request",
                                           "query reply",   "terrain request", "terrain reply",
                                           "worker report", "status request",  "reply peek"};

//  Decode data as a body; when it decodes and again is not NULL, encode it
//  back into again (while the frame, which terrain bodies point into, is
//  alive). job gets a request's job id, also after a failure.
static int
s_decode (s_body_t body, const void *data, size_t size, const ff_proto_limits_t *limits,
          ff_err_t *err, ff_buf_t *again, char *job)
{
    int rc = -1, encoded = 0;
    switch (body) {
        case S_WALK_REQUEST: {
            ff_proto_walk_request_t m;
            rc = ff_proto_walk_request_decode (&m, data, size, limits, err);
            if (rc == 0 && again)
                encoded = ff_proto_walk_request_encode (&m, again);
            if (job)
                strcpy (job, m.job);
            ff_proto_walk_request_free (&m);
            ff_proto_walk_request_free (&m);
            break;
        }
        case S_WALK_REPLY: {
            ff_proto_walk_reply_t m;
            rc = ff_proto_walk_reply_decode (&m, data, size, limits, err);
            if (rc == 0 && again)
                encoded = ff_proto_walk_reply_encode (&m, again);
            if (job)
                strcpy (job, m.job);
            ff_proto_walk_reply_free (&m);
            break;
        }
        case S_QUERY_REQUEST: {
            ff_proto_query_request_t m;
            rc = ff_proto_query_request_decode (&m, data, size, limits, err);
            if (rc == 0 && again)
                encoded = ff_proto_query_request_encode (&m, again);
            if (job)
                strcpy (job, m.job);
            ff_proto_query_request_free (&m);
            ff_proto_query_request_free (&m);
            break;
        }
        case S_QUERY_REPLY: {
            ff_proto_query_reply_t m;
            rc = ff_proto_query_reply_decode (&m, data, size, limits, err);
            if (rc == 0 && again)
                encoded = ff_proto_query_reply_encode (&m, again);
            if (job)
                strcpy (job, m.job);
            ff_proto_query_reply_free (&m);
            break;
        }
        case S_TERRAIN_REQUEST: {
            ff_proto_terrain_request_t m;
            rc = ff_proto_terrain_request_decode (&m, data, size, limits, err);
            if (rc == 0 && again)
                encoded = ff_proto_terrain_request_encode (&m, again);
            break;
        }
        case S_TERRAIN_REPLY: {
            ff_proto_terrain_reply_t m;
            rc = ff_proto_terrain_reply_decode (&m, data, size, limits, err);
            if (rc == 0 && again)
                encoded = ff_proto_terrain_reply_encode (&m, again);
            break;
        }
        case S_WORKER_REPORT: {
            ff_proto_worker_report_t m;
            rc = ff_proto_worker_report_decode (&m, data, size, limits, err);
            if (rc == 0 && again)
                encoded = ff_proto_worker_report_encode (&m, again);
            ff_proto_worker_report_free (&m);
            ff_proto_worker_report_free (&m);
            break;
        }
        case S_STATUS_REQUEST:
            rc = ff_proto_status_request_decode (data, size, limits, err);
            if (rc == 0 && again)
                encoded = ff_proto_status_request_encode (again);
            break;
        case S_PEEK: {
            bool ok;
            ff_proto_failure_t failure;
            rc = ff_proto_reply_peek (data, size, &ok, &failure, err);
            ff_proto_query_reply_t none = {.job = "j", .ok = true};
            if (rc == 0 && again)
                encoded = ok ? ff_proto_query_reply_encode (&none, again)
                             : ff_proto_error_encode ("", failure.code, failure.message, again);
            break;
        }
        default:
            break;
    }
    FF_CHECK_MSG (encoded == 0, "%s: decoded but would not encode", s_body_names[body]);
    return rc;
}

//  -------------------------------------------------------------------------
//  Samples: each body with every optional field, and with none

static ff_vec3 s_path[3] = {{0, 0, 0}, {1.5, 0.25, 2}, {-3, 1e-3, 4.125}};
static const char s_rig[] = "{\"template\":\"spider\",\"scale\":0.5}";

static ff_proto_walk_request_t
s_walk_request_full (void)
{
    ff_proto_walk_request_t m = {.job = "walk-0001", .client = "artist.7", .terrain = TID};
    m.rig = (char *) s_rig;
    m.rig_length = strlen (s_rig);
    m.format = FF_FORMAT_MEL;
    m.params = ff_walk_params_default ();
    m.params.steps = 40;
    m.params.step_length = 0.35;
    m.params.step_height = 0.1;
    m.params.frames_per_step = 10;
    m.params.start_frame = 101;
    m.params.fps = 30;
    m.params.turn = -0.0; //  not the default 0: sent, and kept as -0
    m.params.max_turn = 45;
    m.params.slope_adapt = 0.5;
    m.params.has_at = m.params.has_facing = m.params.has_up = true;
    m.params.at = ff_v3 (1, 2, 3);
    m.params.facing = ff_v3 (0, 0, 1);
    m.params.up = ff_v3 (0, 1, 0);
    m.params.path = s_path;
    m.params.path_count = 3;
    m.params.style = FF_STYLE_NATURAL; //  not the default -1 (the rig's): sent by name
    m.params.key_tolerance = 0.005;
    return m;
}

static ff_proto_walk_request_t
s_walk_request_minimal (void)
{
    ff_proto_walk_request_t m = {.job = "w", .terrain = TID, .format = FF_FORMAT_JSON};
    m.rig = (char *) "{\"template\":\"biped\"}";
    m.rig_length = strlen (m.rig);
    m.params = ff_walk_params_default ();
    return m;
}

static bool
s_same_double (double a, double b)
{
    return (isnan (a) && isnan (b)) || memcmp (&a, &b, sizeof a) == 0;
}

static bool
s_same_vec (ff_vec3 a, ff_vec3 b)
{
    return s_same_double (a.x, b.x) && s_same_double (a.y, b.y) && s_same_double (a.z, b.z);
}

static void
s_check_walk_request (const ff_proto_walk_request_t *a, const ff_proto_walk_request_t *b)
{
    FF_CHECK_STR (a->job, b->job);
    FF_CHECK_STR (a->client, b->client);
    FF_CHECK_STR (a->terrain, b->terrain);
    FF_CHECK_INT (a->rig_length, b->rig_length);
    FF_CHECK (memcmp (a->rig, b->rig, a->rig_length) == 0);
    FF_CHECK_INT (a->format, b->format);
    const ff_walk_params_t *p = &a->params, *q = &b->params;
    FF_CHECK_INT (p->steps, q->steps);
    FF_CHECK_INT (p->frames_per_step, q->frames_per_step);
    FF_CHECK (s_same_double (p->step_length, q->step_length));
    FF_CHECK (s_same_double (p->step_height, q->step_height));
    FF_CHECK (s_same_double (p->start_frame, q->start_frame));
    FF_CHECK (s_same_double (p->fps, q->fps));
    FF_CHECK (s_same_double (p->turn, q->turn));
    FF_CHECK (s_same_double (p->max_turn, q->max_turn));
    FF_CHECK (s_same_double (p->slope_adapt, q->slope_adapt));
    FF_CHECK (p->has_at == q->has_at && p->has_facing == q->has_facing && p->has_up == q->has_up);
    FF_CHECK (!p->has_at || s_same_vec (p->at, q->at));
    FF_CHECK (!p->has_facing || s_same_vec (p->facing, q->facing));
    FF_CHECK (!p->has_up || s_same_vec (p->up, q->up));
    FF_CHECK_INT (p->path_count, q->path_count);
    for (int w = 0; w < p->path_count; w++)
        FF_CHECK (s_same_vec (p->path[w], q->path[w]));
    FF_CHECK_INT (p->style, q->style);
    FF_CHECK (s_same_double (p->key_tolerance, q->key_tolerance));
}

//  Encode, decode, compare, and encode again to the same bytes.
static void
s_round_trip_walk_request (const ff_proto_walk_request_t *m, size_t *size)
{
    ff_buf_t out, again;
    ff_buf_init (&out, 0);
    ff_buf_init (&again, 0);
    ff_err_t err;
    FF_CHECK (ff_proto_walk_request_encode (m, &out) == 0);
    ff_proto_walk_request_t back;
    FF_CHECK_MSG (ff_proto_walk_request_decode (&back, out.data, out.length, NULL, &err) == 0, "%s",
                  err.message);
    s_check_walk_request (m, &back);
    FF_CHECK (back.path == back.params.path);
    FF_CHECK_INT (back.rig[back.rig_length], '\0');
    FF_CHECK (ff_proto_walk_request_encode (&back, &again) == 0);
    FF_CHECK (again.length == out.length && memcmp (again.data, out.data, out.length) == 0);
    ff_proto_walk_request_free (&back);
    ff_proto_walk_request_free (&back);
    *size = out.length;
    ff_buf_free (&out);
    ff_buf_free (&again);
}

void
test_proto_walk_round_trips (void)
{
    size_t full, minimal;
    ff_proto_walk_request_t m = s_walk_request_full ();
    s_round_trip_walk_request (&m, &full);
    ff_proto_walk_request_t n = s_walk_request_minimal ();
    s_round_trip_walk_request (&n, &minimal);
    //  defaults are left out: the minimal request carries an empty params map
    FF_CHECK (minimal < 140);
    FF_CHECK (full > minimal + 200);
    //  each parameter on its own, the others at their defaults
    for (int k = 0; k < 16; k++) {
        ff_proto_walk_request_t one = s_walk_request_minimal ();
        ff_walk_params_t *p = &one.params;
        switch (k) {
            case 0:
                p->steps = 0;
                break;
            case 1:
                p->step_length = 1e-3;
                break;
            case 2:
                p->step_height = 0;
                break;
            case 3:
                p->frames_per_step = 1;
                break;
            case 4:
                p->start_frame = -5.5;
                break;
            case 5:
                p->fps = 1000;
                break;
            case 6:
                p->turn = 180;
                break;
            case 7:
                p->max_turn = 1e-6;
                break;
            case 8:
                p->slope_adapt = 10;
                break;
            case 9:
                p->has_at = true, p->at = ff_v3 (-1e9, 0, 1e9);
                break;
            case 10:
                p->has_facing = true, p->facing = ff_v3 (1, 0, 0);
                break;
            case 11:
                p->has_up = true, p->up = ff_v3 (0, 0, -1);
                break;
            case 12:
                p->path = s_path, p->path_count = 1;
                break;
            case 13:
                p->style = FF_STYLE_THESIS;
                break;
            case 14:
                p->style = FF_STYLE_NATURAL;
                break;
            case 15:
                p->key_tolerance = 0;
                break;
        }
        size_t size;
        s_round_trip_walk_request (&one, &size);
        FF_CHECK (size > minimal);
    }
    //  every format by name
    for (int f = 0; f < FF_FORMAT_COUNT; f++) {
        ff_proto_walk_request_t one = s_walk_request_minimal ();
        one.format = (ff_walk_format_t) f;
        size_t size;
        s_round_trip_walk_request (&one, &size);
    }
    //  a style the wire has no name for is not sent as another
    ff_proto_walk_request_t odd = s_walk_request_minimal ();
    odd.params.style = 2;
    ff_buf_t refused;
    ff_buf_init (&refused, 0);
    FF_CHECK (ff_proto_walk_request_encode (&odd, &refused) == -1);
    ff_buf_free (&refused);
    //  a path given only in `path` is sent too
    ff_proto_walk_request_t owned = s_walk_request_minimal ();
    owned.path = s_path;
    owned.params.path_count = 2;
    ff_buf_t out;
    ff_buf_init (&out, 0);
    FF_CHECK (ff_proto_walk_request_encode (&owned, &out) == 0);
    ff_proto_walk_request_t back;
    ff_err_t err;
    FF_CHECK (ff_proto_walk_request_decode (&back, out.data, out.length, NULL, &err) == 0);
    FF_CHECK (back.params.path_count == 2 && s_same_vec (back.path[1], s_path[1]));
    ff_proto_walk_request_free (&back);
    ff_buf_free (&out);

    //  the reply, a success and a failure
    ff_proto_walk_reply_t ok = {.job = "walk-0001", .ok = true, .warnings = 2};
    ok.output = (char *) "setKeyframe -t 1 \"footL\";\n";
    ok.output_length = strlen (ok.output);
    ff_proto_walk_reply_t failed = {.job = "walk-0002", .failure = {FF_PROTO_NO_FOOTHOLD, "x"}};
    snprintf (failed.failure.message, sizeof failed.failure.message,
              "step 3, foot 1: no foothold within reach");
    ff_proto_walk_reply_t empty = {.job = "e", .ok = true};
    const ff_proto_walk_reply_t *replies[] = {&ok, &failed, &empty};
    for (int k = 0; k < 3; k++) {
        const ff_proto_walk_reply_t *a = replies[k];
        ff_buf_t bytes, again;
        ff_buf_init (&bytes, 0);
        ff_buf_init (&again, 0);
        FF_CHECK (ff_proto_walk_reply_encode (a, &bytes) == 0);
        ff_proto_walk_reply_t b;
        FF_CHECK_MSG (ff_proto_walk_reply_decode (&b, bytes.data, bytes.length, NULL, &err) == 0,
                      "%s", err.message);
        FF_CHECK_STR (b.job, a->job);
        FF_CHECK (b.ok == a->ok);
        if (a->ok) {
            FF_CHECK_INT (b.output_length, a->output_length);
            FF_CHECK (b.output && b.output[b.output_length] == '\0');
            FF_CHECK (memcmp (b.output, a->output ? a->output : "", a->output_length) == 0);
            FF_CHECK_INT (b.warnings, a->warnings);
        } else {
            FF_CHECK_INT (b.failure.code, a->failure.code);
            FF_CHECK_STR (b.failure.message, a->failure.message);
            FF_CHECK (b.output == NULL);
        }
        FF_CHECK (ff_proto_walk_reply_encode (&b, &again) == 0);
        FF_CHECK (again.length == bytes.length
                  && memcmp (again.data, bytes.data, bytes.length) == 0);
        ff_proto_walk_reply_free (&b);
        ff_proto_walk_reply_free (&b);
        ff_buf_free (&bytes);
        ff_buf_free (&again);
    }
}

static ff_query_t s_queries[4];

static ff_proto_query_request_t
s_query_request (bool client)
{
    memset (s_queries, 0, sizeof s_queries);
    s_queries[0].op = FF_QUERY_SNAP;
    s_queries[0].p = ff_v3 (0.01, 5, 0.02);
    s_queries[1].op = FF_QUERY_NEXT;
    s_queries[1].p = ff_v3 (0.05, 0, 0.05);
    s_queries[1].dir = ff_v3 (0, 0, 1);
    s_queries[1].length = 1;
    s_queries[1].options.reach = NAN;
    s_queries[1].options.max_angle = NAN;
    s_queries[2] = s_queries[1];
    s_queries[2].options.reach = 2.5;
    s_queries[2].options.max_angle = 60;
    s_queries[3].op = FF_QUERY_NORMAL;
    s_queries[3].p = ff_v3 (1e30, -1e30, 0); //  the engine's to refuse, not the codec's
    ff_proto_query_request_t m = {.job = "q.1", .terrain = TID, .count = 4, .queries = s_queries};
    if (client)
        strcpy (m.client, "farm-batch_3");
    return m;
}

static ff_proto_answer_t s_answers[3];

static ff_proto_query_reply_t
s_query_reply (void)
{
    memset (s_answers, 0, sizeof s_answers);
    s_answers[0].ok = true;
    s_answers[0].hit.index = 820;
    s_answers[0].hit.point = ff_v3 ((float) 0.05, 0, (float) 0.05);
    s_answers[0].hit.normal = ff_v3 (0, 1, 0);
    s_answers[1].failure.code = FF_PROTO_NO_FOOTHOLD;
    strcpy (s_answers[1].failure.message, "no foothold within reach");
    s_answers[2].ok = true;
    s_answers[2].hit.index = UINT32_MAX;
    s_answers[2].hit.point = ff_v3 ((float) 0.1, (float) -1e-7, (float) 3.4e38);
    s_answers[2].hit.normal = ff_v3 ((float) 0.6, (float) 0.8, 0);
    ff_proto_query_reply_t m = {.job = "q.1", .ok = true, .count = 3, .answers = s_answers};
    return m;
}

void
test_proto_query_round_trips (void)
{
    ff_err_t err;
    for (int variant = 0; variant < 3; variant++) {
        ff_proto_query_request_t m = s_query_request (variant == 1);
        if (variant == 2)
            m.count = 0, m.queries = NULL; //  an empty batch
        ff_buf_t out, again;
        ff_buf_init (&out, 0);
        ff_buf_init (&again, 0);
        FF_CHECK (ff_proto_query_request_encode (&m, &out) == 0);
        ff_proto_query_request_t b;
        FF_CHECK_MSG (ff_proto_query_request_decode (&b, out.data, out.length, NULL, &err) == 0,
                      "%s", err.message);
        FF_CHECK_STR (b.job, m.job);
        FF_CHECK_STR (b.client, m.client);
        FF_CHECK_STR (b.terrain, m.terrain);
        FF_CHECK_INT (b.count, m.count);
        for (size_t i = 0; i < m.count; i++) {
            const ff_query_t *x = &m.queries[i], *y = &b.queries[i];
            FF_CHECK_INT (x->op, y->op);
            FF_CHECK (s_same_vec (x->p, y->p));
            if (x->op == FF_QUERY_NEXT) {
                FF_CHECK (s_same_vec (x->dir, y->dir));
                FF_CHECK (s_same_double (x->length, y->length));
                FF_CHECK (s_same_double (x->options.reach, y->options.reach));
                FF_CHECK (s_same_double (x->options.max_angle, y->options.max_angle));
            }
        }
        FF_CHECK (ff_proto_query_request_encode (&b, &again) == 0);
        FF_CHECK (again.length == out.length && memcmp (again.data, out.data, out.length) == 0);
        ff_proto_query_request_free (&b);
        ff_buf_free (&out);
        ff_buf_free (&again);
    }

    ff_proto_query_reply_t ok = s_query_reply ();
    ff_proto_query_reply_t failed = {.job = "q.2", .failure = {FF_PROTO_UNKNOWN_TERRAIN, ""}};
    strcpy (failed.failure.message, "terrain " TID ": upload it first");
    ff_proto_query_reply_t none = {.job = "q.3", .ok = true};
    const ff_proto_query_reply_t *replies[] = {&ok, &failed, &none};
    for (int k = 0; k < 3; k++) {
        const ff_proto_query_reply_t *a = replies[k];
        ff_buf_t out, again;
        ff_buf_init (&out, 0);
        ff_buf_init (&again, 0);
        FF_CHECK (ff_proto_query_reply_encode (a, &out) == 0);
        ff_proto_query_reply_t b;
        FF_CHECK_MSG (ff_proto_query_reply_decode (&b, out.data, out.length, NULL, &err) == 0, "%s",
                      err.message);
        FF_CHECK_STR (b.job, a->job);
        FF_CHECK (b.ok == a->ok);
        FF_CHECK_INT (b.count, a->ok ? a->count : 0);
        if (!a->ok) {
            FF_CHECK_INT (b.failure.code, a->failure.code);
            FF_CHECK_STR (b.failure.message, a->failure.message);
        }
        for (size_t i = 0; i < b.count; i++) {
            const ff_proto_answer_t *x = &a->answers[i], *y = &b.answers[i];
            FF_CHECK (x->ok == y->ok);
            if (x->ok) {
                FF_CHECK (x->hit.index == y->hit.index);
                //  float 32 crosses exactly
                FF_CHECK (s_same_vec (x->hit.point, y->hit.point));
                FF_CHECK (s_same_vec (x->hit.normal, y->hit.normal));
            } else {
                FF_CHECK_INT (x->failure.code, y->failure.code);
                FF_CHECK_STR (x->failure.message, y->failure.message);
            }
        }
        FF_CHECK (ff_proto_query_reply_encode (&b, &again) == 0);
        FF_CHECK (again.length == out.length && memcmp (again.data, out.data, out.length) == 0);
        ff_proto_query_reply_free (&b);
        ff_proto_query_reply_free (&b);
        ff_buf_free (&out);
        ff_buf_free (&again);
    }
    //  points are float 32 on the wire: 12 bytes of values a vector, 5 each
    ff_buf_t out;
    ff_buf_init (&out, 0);
    FF_CHECK (ff_proto_query_reply_encode (&ok, &out) == 0);
    const uint8_t point[] = {0x93, 0xca, 0x3d, 0x4c, 0xcc, 0xcd, 0xca, 0x00,
                             0x00, 0x00, 0x00, 0xca, 0x3d, 0x4c, 0xcc, 0xcd};
    bool found = false;
    for (size_t i = 0; i + sizeof point <= out.length && !found; i++)
        found = memcmp (out.data + i, point, sizeof point) == 0;
    FF_CHECK (found);
    ff_buf_free (&out);
}

static const uint8_t s_chunk[] = "FFTB\x01\x00\x00\x00 chunk of a terrain";

static void
s_terrain_requests (ff_proto_terrain_request_t m[4])
{
    memset (m, 0, 4 * sizeof *m);
    m[0].op = FF_TERRAIN_OP_HAS;
    strcpy (m[0].terrain, TID);
    m[1].op = FF_TERRAIN_OP_PUT;
    strcpy (m[1].terrain, TID);
    strcpy (m[1].client, "artist.7");
    m[1].offset = 4194304;
    m[1].total = 4194304 + sizeof s_chunk;
    m[1].data = s_chunk;
    m[1].data_length = sizeof s_chunk;
    m[2].op = FF_TERRAIN_OP_GET;
    strcpy (m[2].terrain, TID2);
    m[2].offset = 1ULL << 40;
    m[2].length = 4194304;
    m[3] = m[1];
    m[3].offset = 0, m[3].total = 0, m[3].data = NULL, m[3].data_length = 0; //  an empty file
}

static void
s_terrain_replies (ff_proto_terrain_reply_t m[5])
{
    memset (m, 0, 5 * sizeof *m);
    m[0].op = FF_TERRAIN_OP_HAS, m[0].ok = true, m[0].has = true, m[0].size = 1234567;
    m[1].op = FF_TERRAIN_OP_PUT, m[1].ok = true, m[1].received = 4194304, m[1].complete = false;
    m[2].op = FF_TERRAIN_OP_GET, m[2].ok = true, m[2].size = 5000000;
    m[2].data = s_chunk, m[2].data_length = sizeof s_chunk;
    m[3].op = FF_TERRAIN_OP_HAS, m[3].ok = true; //  absent: has false, size 0
    m[4].failure.code = FF_PROTO_BAD_REQUEST;
    strcpy (m[4].failure.message, "the bytes do not hash to the terrain's id");
}

void
test_proto_terrain_round_trips (void)
{
    ff_err_t err;
    ff_proto_terrain_request_t requests[4];
    s_terrain_requests (requests);
    for (int k = 0; k < 4; k++) {
        const ff_proto_terrain_request_t *a = &requests[k];
        ff_buf_t out, again;
        ff_buf_init (&out, 0);
        ff_buf_init (&again, 0);
        FF_CHECK (ff_proto_terrain_request_encode (a, &out) == 0);
        ff_proto_terrain_request_t b;
        FF_CHECK_MSG (ff_proto_terrain_request_decode (&b, out.data, out.length, NULL, &err) == 0,
                      "%d: %s", k, err.message);
        FF_CHECK_INT (b.op, a->op);
        FF_CHECK_STR (b.client, a->client);
        FF_CHECK_STR (b.terrain, a->terrain);
        FF_CHECK (b.offset == a->offset && b.total == a->total && b.length == a->length);
        FF_CHECK_INT (b.data_length, a->data_length);
        if (a->data_length) {
            FF_CHECK (memcmp (b.data, a->data, a->data_length) == 0);
            //  the chunk is not copied: it points into the frame
            FF_CHECK ((const char *) b.data > out.data
                      && (const char *) b.data + b.data_length <= out.data + out.length);
        }
        FF_CHECK (ff_proto_terrain_request_encode (&b, &again) == 0);
        FF_CHECK (again.length == out.length && memcmp (again.data, out.data, out.length) == 0);
        ff_buf_free (&out);
        ff_buf_free (&again);
    }
    ff_proto_terrain_reply_t replies[5];
    s_terrain_replies (replies);
    for (int k = 0; k < 5; k++) {
        const ff_proto_terrain_reply_t *a = &replies[k];
        ff_buf_t out, again;
        ff_buf_init (&out, 0);
        ff_buf_init (&again, 0);
        FF_CHECK (ff_proto_terrain_reply_encode (a, &out) == 0);
        ff_proto_terrain_reply_t b;
        FF_CHECK_MSG (ff_proto_terrain_reply_decode (&b, out.data, out.length, NULL, &err) == 0,
                      "%d: %s", k, err.message);
        FF_CHECK (b.ok == a->ok);
        if (a->ok) {
            FF_CHECK_INT (b.op, a->op);
            FF_CHECK (b.has == a->has && b.size == a->size && b.received == a->received
                      && b.complete == a->complete);
            FF_CHECK_INT (b.data_length, a->data_length);
            FF_CHECK (!a->data_length || memcmp (b.data, a->data, a->data_length) == 0);
        } else {
            FF_CHECK_INT (b.failure.code, a->failure.code);
            FF_CHECK_STR (b.failure.message, a->failure.message);
        }
        FF_CHECK (ff_proto_terrain_reply_encode (&b, &again) == 0);
        FF_CHECK (again.length == out.length && memcmp (again.data, out.data, out.length) == 0);
        ff_buf_free (&out);
        ff_buf_free (&again);
    }
}

static char s_cached[3][FF_TERRAIN_ID_HEX] = {TID, TID2, TID};

static ff_proto_worker_report_t
s_worker_report (bool cached)
{
    ff_proto_worker_report_t m = {.worker = "render-07.4711", .threads = 8};
    m.cache_bytes = 3221225472ULL;
    m.cache_limit = 8589934592ULL;
    if (cached)
        m.cached_count = 2, m.cached = s_cached;
    return m;
}

void
test_proto_worker_report_and_status_round_trip (void)
{
    ff_err_t err;
    for (int k = 0; k < 2; k++) {
        ff_proto_worker_report_t a = s_worker_report (k == 0);
        ff_buf_t out, again;
        ff_buf_init (&out, 0);
        ff_buf_init (&again, 0);
        FF_CHECK (ff_proto_worker_report_encode (&a, &out) == 0);
        ff_proto_worker_report_t b;
        FF_CHECK_MSG (ff_proto_worker_report_decode (&b, out.data, out.length, NULL, &err) == 0,
                      "%s", err.message);
        FF_CHECK_STR (b.worker, a.worker);
        FF_CHECK_INT (b.threads, a.threads);
        FF_CHECK (b.cache_bytes == a.cache_bytes && b.cache_limit == a.cache_limit);
        FF_CHECK_INT (b.cached_count, a.cached_count);
        for (size_t i = 0; i < a.cached_count; i++)
            FF_CHECK_STR (b.cached[i], a.cached[i]);
        FF_CHECK (ff_proto_worker_report_encode (&b, &again) == 0);
        FF_CHECK (again.length == out.length && memcmp (again.data, out.data, out.length) == 0);
        ff_proto_worker_report_free (&b);
        ff_proto_worker_report_free (&b);
        ff_buf_free (&out);
        ff_buf_free (&again);
    }
    ff_buf_t out;
    ff_buf_init (&out, 0);
    FF_CHECK (ff_proto_status_request_encode (&out) == 0);
    FF_CHECK (out.length == 4 && memcmp (out.data, "\x81\xa1v\x01", 4) == 0);
    FF_CHECK (ff_proto_status_request_decode (out.data, out.length, NULL, &err) == 0);
    ff_buf_free (&out);

    //  every _free is safe on a zeroed struct, and twice
    ff_proto_walk_request_t wq = {0};
    ff_proto_walk_reply_t wr = {0};
    ff_proto_query_request_t qq = {0};
    ff_proto_query_reply_t qr = {0};
    ff_proto_worker_report_t rp = {0};
    for (int twice = 0; twice < 2; twice++) {
        ff_proto_walk_request_free (&wq);
        ff_proto_walk_reply_free (&wr);
        ff_proto_query_request_free (&qq);
        ff_proto_query_reply_free (&qr);
        ff_proto_worker_report_free (&rp);
    }
    ff_proto_walk_request_free (NULL);
}

//  A worker report with the identity keys: host, name, pid as given (NULL
//  or a negative pid: the key left out).
static void
s_identity_report (ff_buf_t *out, const char *host, const char *name, int64_t pid)
{
    ff_mp_write_map (out, 6 + (host != NULL) + (name != NULL) + (pid >= 0));
    ff_mp_write_str (out, "v");
    ff_mp_write_int (out, 1);
    ff_mp_write_str (out, "worker");
    ff_mp_write_str (out, "w1");
    ff_mp_write_str (out, "threads");
    ff_mp_write_int (out, 2);
    ff_mp_write_str (out, "cache_bytes");
    ff_mp_write_int (out, 0);
    ff_mp_write_str (out, "cache_limit");
    ff_mp_write_int (out, 100);
    ff_mp_write_str (out, "cached");
    ff_mp_write_array (out, 0);
    if (host) {
        ff_mp_write_str (out, "host");
        ff_mp_write_str (out, host);
    }
    if (name) {
        ff_mp_write_str (out, "name");
        ff_mp_write_str (out, name);
    }
    if (pid >= 0) {
        ff_mp_write_str (out, "pid");
        ff_mp_write_int (out, pid);
    }
}

void
test_proto_worker_report_identity (void)
{
    ff_err_t err;
    ff_proto_worker_report_t m;
    ff_buf_t out;
    //  the encoder sends them, and they come back
    ff_proto_worker_report_t a = s_worker_report (true);
    snprintf (a.host, sizeof a.host, "render-07.farm");
    snprintf (a.name, sizeof a.name, "gpu_box-3");
    a.pid = 4711;
    ff_buf_init (&out, 0);
    FF_CHECK (ff_proto_worker_report_encode (&a, &out) == 0);
    FF_CHECK_MSG (ff_proto_worker_report_decode (&m, out.data, out.length, NULL, &err) == 0, "%s",
                  err.message);
    FF_CHECK_STR (m.host, "render-07.farm");
    FF_CHECK_STR (m.name, "gpu_box-3");
    FF_CHECK_INT (m.pid, 4711);
    ff_proto_worker_report_free (&m);
    ff_buf_free (&out);

    //  an older worker's report, without them: "" and 0
    ff_buf_init (&out, 0);
    s_identity_report (&out, NULL, NULL, -1);
    FF_CHECK (ff_proto_worker_report_decode (&m, out.data, out.length, NULL, &err) == 0);
    FF_CHECK_STR (m.host, "");
    FF_CHECK_STR (m.name, "");
    FF_CHECK_INT (m.pid, 0);
    ff_proto_worker_report_free (&m);
    ff_buf_free (&out);

    //  each bounded: the alphabet, 1 to 64 characters, pid in [1, 2^31 - 1]
    char long_host[80];
    memset (long_host, 'h', 65);
    long_host[65] = '\0';
    struct
    {
        const char *host, *name;
        int64_t pid;
        const char *said;
    } bad[] = {
        {long_host, NULL, -1, "host: "},
        {"a b", NULL, -1, "host: "},
        {"", NULL, -1, "host: "},
        {NULL, "x\ny", -1, "name: "},
        {NULL, "", -1, "name: "},
        {NULL, NULL, 0, "pid"},
        {NULL, NULL, INT64_C (2147483648), "pid"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        ff_buf_init (&out, 0);
        s_identity_report (&out, bad[i].host, bad[i].name, bad[i].pid);
        FF_CHECK_MSG (ff_proto_worker_report_decode (&m, out.data, out.length, NULL, &err) == -1,
                      "case %zu", i);
        FF_CHECK_MSG (strstr (err.message, bad[i].said) != NULL, "case %zu: %s", i, err.message);
        ff_buf_free (&out);
    }
    ff_buf_init (&out, 0);
    s_identity_report (&out, "h", "n", INT64_C (2147483647));
    FF_CHECK (ff_proto_worker_report_decode (&m, out.data, out.length, NULL, &err) == 0);
    FF_CHECK_INT (m.pid, 2147483647);
    ff_proto_worker_report_free (&m);
    ff_buf_free (&out);

    //  a host name made an id
    char id[FF_JOB_ID_MAX];
    ff_proto_safe_id ("my host:1", id);
    FF_CHECK_STR (id, "my_host_1");
    ff_proto_safe_id (NULL, id);
    FF_CHECK_STR (id, "");
    char longer[100];
    memset (longer, 'a', 99);
    longer[99] = '\0';
    ff_proto_safe_id (longer, id);
    FF_CHECK_INT (strlen (id), 64);
}

//  -------------------------------------------------------------------------
//  Errors: the codes, the error reply, the peek

void
test_proto_error_codes_and_replies (void)
{
    //  one list: every code has a name and reads back from it
    for (int code = FF_PROTO_OK + 1; code < FF_PROTO_ERROR_COUNT; code++)
        FF_CHECK_INT (ff_proto_error_from_name (ff_proto_error_name ((ff_proto_error_t) code)),
                      code);
    FF_CHECK_STR (ff_proto_error_name (FF_PROTO_CONFLICT), "job_conflict");
    FF_CHECK_STR (ff_proto_error_name (FF_PROTO_UNSUPPORTED_VERSION), "unsupported_version");
    FF_CHECK_STR (ff_proto_error_name ((ff_proto_error_t) 999), "internal");
    FF_CHECK_INT (ff_proto_error_from_name ("no_such_code"), FF_PROTO_INTERNAL);
    FF_CHECK_INT (ff_proto_error_from_name (NULL), FF_PROTO_INTERNAL);
    FF_CHECK_INT (ff_proto_error_from_status (FF_EINVAL), FF_PROTO_BAD_REQUEST);
    FF_CHECK_INT (ff_proto_error_from_status (FF_ELIMIT), FF_PROTO_TOO_LARGE);
    FF_CHECK_INT (ff_proto_error_from_status (FF_ENOFOOTHOLD), FF_PROTO_NO_FOOTHOLD);
    FF_CHECK_INT (ff_proto_error_from_status (FF_EIO), FF_PROTO_INTERNAL);
    FF_CHECK_INT (ff_proto_error_from_status (FF_ENOMEM), FF_PROTO_INTERNAL);
    FF_CHECK_INT (ff_proto_error_from_status (FF_EUNSUPPORTED), FF_PROTO_INTERNAL);
    ff_err_t err = {FF_EUNSUPPORTED, ""};
    FF_CHECK_INT (ff_proto_decode_error_code (&err), FF_PROTO_UNSUPPORTED_VERSION);
    err.code = FF_ELIMIT;
    FF_CHECK_INT (ff_proto_decode_error_code (&err), FF_PROTO_TOO_LARGE);
    FF_CHECK_INT (ff_proto_decode_error_code (NULL), FF_PROTO_INTERNAL);

    //  job ids
    static const char *const good[] = {
        "a", "A-z_0.9", "walk-0001",
        "0123456789012345678901234567890123456789012345678901234567890123"};
    static const char *const bad[] = {
        "",
        "a b",
        "a/b",
        "caf\xc3\xa9",
        "a\nb",
        "x:y",
        "01234567890123456789012345678901234567890123456789012345678901234"};
    for (size_t i = 0; i < sizeof good / sizeof good[0]; i++)
        FF_CHECK_MSG (ff_proto_job_id_is_valid (good[i]), "%s", good[i]);
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++)
        FF_CHECK_MSG (!ff_proto_job_id_is_valid (bad[i]), "%s", bad[i]);
    FF_CHECK (!ff_proto_job_id_is_valid (NULL));

    //  the error reply, and the client's first look at any reply
    ff_buf_t out;
    ff_buf_init (&out, 0);
    FF_CHECK (ff_proto_error_encode ("job-9", FF_PROTO_BUSY, "the queue is full (10000 jobs)", &out)
              == 0);
    bool ok = true;
    ff_proto_failure_t failure;
    FF_CHECK (ff_proto_reply_peek (out.data, out.length, &ok, &failure, &err) == 0);
    FF_CHECK (!ok);
    FF_CHECK_INT (failure.code, FF_PROTO_BUSY);
    FF_CHECK_STR (failure.message, "the queue is full (10000 jobs)");
    //  every reply decoder takes the error form
    ff_proto_walk_reply_t wr;
    FF_CHECK (ff_proto_walk_reply_decode (&wr, out.data, out.length, NULL, &err) == 0);
    FF_CHECK (!wr.ok && wr.failure.code == FF_PROTO_BUSY && strcmp (wr.job, "job-9") == 0);
    ff_proto_walk_reply_free (&wr);
    ff_proto_query_reply_t qr;
    FF_CHECK (ff_proto_query_reply_decode (&qr, out.data, out.length, NULL, &err) == 0);
    FF_CHECK (!qr.ok && qr.failure.code == FF_PROTO_BUSY && qr.count == 0);
    ff_proto_query_reply_free (&qr);
    ff_proto_terrain_reply_t tr;
    FF_CHECK (ff_proto_terrain_reply_decode (&tr, out.data, out.length, NULL, &err) == 0);
    FF_CHECK (!tr.ok && tr.failure.code == FF_PROTO_BUSY);
    ff_buf_free (&out);

    //  no job, no message: "" and the code's own text
    FF_CHECK (ff_proto_error_encode (NULL, FF_PROTO_SHUTTING_DOWN, NULL, &out) == 0);
    FF_CHECK (ff_proto_reply_peek (out.data, out.length, NULL, &failure, &err) == 0);
    FF_CHECK_STR (failure.message, "the broker is stopping");
    FF_CHECK (ff_proto_walk_reply_decode (&wr, out.data, out.length, NULL, &err) == 0);
    FF_CHECK (!wr.ok && wr.job[0] == '\0' && wr.failure.code == FF_PROTO_SHUTTING_DOWN);
    ff_buf_free (&out);

    //  a message too long for the struct is cut at a character boundary
    char long_message[2000];
    for (size_t i = 0; i + 2 < sizeof long_message; i += 2)
        memcpy (long_message + i, "\xc3\xa9", 2);
    long_message[sizeof long_message - 2] = '\0';
    FF_CHECK (ff_proto_error_encode ("j", FF_PROTO_INTERNAL, long_message, &out) == 0);
    FF_CHECK (out.length < FF_ERR_MESSAGE_MAX + 64);
    FF_CHECK (ff_proto_reply_peek (out.data, out.length, &ok, &failure, &err) == 0);
    FF_CHECK_INT (strlen (failure.message), FF_ERR_MESSAGE_MAX - 2);
    ff_buf_free (&out);

    //  a success: ok true, failure cleared; other keys are not the peek's business
    ff_proto_query_reply_t reply = s_query_reply ();
    FF_CHECK (ff_proto_query_reply_encode (&reply, &out) == 0);
    FF_CHECK (ff_proto_reply_peek (out.data, out.length, &ok, &failure, &err) == 0);
    FF_CHECK (ok && failure.code == FF_PROTO_OK);
    ff_buf_free (&out);

    //  a reply larger than the default message limit (a broker configured
    //  with a larger --max-message forwards it): the peek allocates nothing
    //  and sets no size limit of its own
    size_t big = ff_proto_limits_default ().max_message + 1;
    uint8_t *filler = calloc (1, big);
    FF_CHECK (filler);
    ff_buf_init (&out, 0);
    ff_mp_write_map (&out, 3);
    ff_mp_write_str (&out, "v");
    ff_mp_write_int (&out, FF_PROTO_VERSION);
    ff_mp_write_str (&out, "ok");
    ff_mp_write_bool (&out, true);
    ff_mp_write_str (&out, "output");
    ff_mp_write_bin (&out, filler, big);
    free (filler);
    FF_CHECK (!out.failed && out.length > big);
    FF_CHECK_MSG (ff_proto_reply_peek (out.data, out.length, &ok, &failure, &err) == 0, "%s",
                  err.message);
    FF_CHECK (ok);
    ff_buf_free (&out);

    //  an unknown code from a newer peer reads as internal, its message kept
    ff_buf_t body = s_pack ("{\"v\":1,\"ok\":false,\"job\":\"j\","
                            "\"error\":{\"code\":\"quota\",\"message\":\"over quota\"}}");
    FF_CHECK (ff_proto_reply_peek (body.data, body.length, &ok, &failure, &err) == 0);
    FF_CHECK (failure.code == FF_PROTO_INTERNAL && strcmp (failure.message, "over quota") == 0);
    ff_buf_free (&body);
}

//  -------------------------------------------------------------------------
//  Every refusal, by body

typedef struct
{
    s_body_t body;
    const char *json;
    ff_proto_error_t code;
    const char *fragment; //  the message must name this
} s_refusal_t;

#define WALK_KEYS "\"job\":\"j1\",\"terrain\":\"" TID "\",\"rig\":\"{}\",\"format\":\"json\""
#define WALK(params) "{\"v\":1," WALK_KEYS ",\"params\":{" params "}}"
#define QUERY(queries) "{\"v\":1,\"job\":\"q1\",\"terrain\":\"" TID "\",\"queries\":[" queries "]}"
#define SNAP "{\"op\":\"snap\",\"p\":[1,2,3]}"
#define ANSWER                                                                                     \
    "{\"index\":3,\"point\":[\"@f32:1\",\"@f32:2\",\"@f32:3\"],\"normal\":[\"@f32:0\",\"@f32:1\"," \
    "\"@f32:0\"]}"
#define QREPLY(answers) "{\"v\":1,\"job\":\"q1\",\"ok\":true,\"answers\":[" answers "]}"
#define TERRAIN(op, rest) "{\"v\":1,\"op\":\"" op "\",\"terrain\":\"" TID "\"" rest "}"
#define REPORT(rest)                                                                               \
    "{\"v\":1,\"worker\":\"w1\",\"threads\":4,\"cache_bytes\":0,\"cache_limit\":100" rest "}"
#define F64_INF "@raw:cb 7f f0 00 00 00 00 00 00"
#define F64_NAN "@raw:cb 7f f8 00 00 00 00 00 00"

#define BAD FF_PROTO_BAD_REQUEST
#define BIG FF_PROTO_TOO_LARGE
#define VER FF_PROTO_UNSUPPORTED_VERSION

static const s_refusal_t s_refusals[] = {
    //  the version, judged first wherever it is and whatever else is wrong
    {S_WALK_REQUEST, "{\"v\":2," WALK_KEYS ",\"params\":{}}", VER, "v: version 2 is not supported"},
    {S_WALK_REQUEST, "{\"colour\":1,\"job\":\"j1\",\"v\":7}", VER, "v: version 7"},
    {S_WALK_REQUEST, "{\"job\":\"j1\",\"rig\":\"@bin:00\",\"v\":0}", VER, "v: version 0"},
    {S_WALK_REQUEST, "{\"params\":{\"steps\":1e9},\"v\":-1}", VER, "v: version -1"},
    {S_QUERY_REQUEST, "{\"v\":3,\"queries\":\"@raw:dd ff ff ff ff\"}", VER, "v: version 3"},
    {S_QUERY_REQUEST, "{\"queries\":[{\"op\":\"fly\"}],\"v\":3}", VER, "v: version 3"},
    {S_QUERY_REPLY, "{\"v\":2}", VER, "v: version 2"},
    {S_TERRAIN_REQUEST, "{\"op\":\"burn\",\"v\":9}", VER, "v: version 9"},
    {S_TERRAIN_REPLY, "{\"v\":2,\"ok\":true}", VER, "v: version 2"},
    {S_WORKER_REPORT, "{\"v\":2}", VER, "v: version 2"},
    {S_STATUS_REQUEST, "{\"v\":2}", VER, "v: version 2"},
    {S_PEEK, "{\"v\":2,\"ok\":true}", VER, "v: version 2"},
    {S_WALK_REQUEST, "{\"v\":\"1\"," WALK_KEYS ",\"params\":{}}", BAD,
     "v: expected int, found str"},
    {S_WALK_REQUEST, "{\"v\":1.0," WALK_KEYS ",\"params\":{}}", BAD,
     "v: expected int, found float"},
    {S_WALK_REQUEST, "{" WALK_KEYS ",\"params\":{}}", BAD, "v: missing"},
    {S_STATUS_REQUEST, "{}", BAD, "v: missing"},
    {S_PEEK, "{\"ok\":true}", BAD, "v: missing"},

    //  the body itself
    {S_WALK_REQUEST, "[1,2]", BAD, "the body: expected map, found array"},
    {S_WALK_REQUEST, "\"@raw:df ff ff ff ff 00\"", BIG,
     "the body: 4294967295 entries, more than the limit (64)"},
    {S_WALK_REQUEST, "\"@raw:8f a1 76 01\"", BAD,
     "the body: declares 15 entries but only 3 bytes follow"},
    {S_STATUS_REQUEST, "\"@raw:81 a1 76 01 c0\"", BAD, "the body: 1 bytes after its end"},
    {S_WALK_REQUEST, "{\"v\":1,\"@raw:a3 6a 6f 62\":\"j1\",\"@raw:a36a6f62\":\"j2\"}", BAD,
     "the body: the key \"job\" appears twice"},
    {S_WALK_REQUEST, "{\"v\":1,\"@raw:01\":2}", BAD, "the body: a key: expected str, found int"},
    {S_WALK_REQUEST, "{\"v\":1,\"job\":\"@raw:d4 01 00\"}", BAD, "job: an ext value (0xd4)"},
    {S_WALK_REQUEST, "{\"v\":1,\"job\":\"@raw:c1\"}", BAD, "job: an invalid byte (0xc1)"},

    //  footfall.walk: keys unknown, missing, of the wrong type
    {S_WALK_REQUEST, "{\"v\":1," WALK_KEYS ",\"params\":{},\"colour\":\"red\"}", BAD,
     "the body: unknown key \"colour\""},
    {S_WALK_REQUEST, "{\"v\":1," WALK_KEYS ",\"params\":{},\"@raw:a3 0a 22 ff\":1}", BAD,
     "the body: unknown key \"???\""},
    {S_WALK_REQUEST, WALK ("\"speed\":2"), BAD, "params: unknown key \"speed\""},
    {S_WALK_REQUEST,
     "{\"v\":1,\"terrain\":\"" TID "\",\"rig\":\"{}\",\"format\":\"json\",\"params\":{}}", BAD,
     "job: missing"},
    {S_WALK_REQUEST, "{\"v\":1,\"job\":\"j\",\"rig\":\"{}\",\"format\":\"json\",\"params\":{}}",
     BAD, "terrain: missing"},
    {S_WALK_REQUEST,
     "{\"v\":1,\"job\":\"j\",\"terrain\":\"" TID "\",\"format\":\"json\",\"params\":{}}", BAD,
     "rig: missing"},
    {S_WALK_REQUEST, "{\"v\":1,\"job\":\"j\",\"terrain\":\"" TID "\",\"rig\":\"{}\",\"params\":{}}",
     BAD, "format: missing"},
    {S_WALK_REQUEST, "{\"v\":1," WALK_KEYS "}", BAD, "params: missing"},
    {S_WALK_REQUEST, "{\"v\":1," WALK_KEYS ",\"params\":[]}", BAD,
     "params: expected map, found array"},
    {S_WALK_REQUEST, "{\"v\":1,\"job\":5}", BAD, "job: expected str, found int"},
    {S_WALK_REQUEST, "{\"v\":1,\"job\":\"\"}", BAD,
     "job: \"\" is not 1 to 64 characters of [A-Za-z0-9_.-]"},
    {S_WALK_REQUEST, "{\"v\":1,\"job\":\"a b\"}", BAD, "job: \"a b\" is not"},
    {S_WALK_REQUEST, "{\"v\":1,\"job\":\"@str:65\"}", BAD, "x...\" is not 1 to 64"},
    {S_WALK_REQUEST, "{\"v\":1,\"job\":\"@str:5000\"}", BIG,
     "job: 5000 bytes, more than the limit (4096)"},
    {S_WALK_REQUEST, "{\"v\":1,\"client\":\"caf\\u00e9\"}", BAD, "client: \"caf??\" is not"},
    {S_WALK_REQUEST,
     "{\"v\":1,\"terrain\":\"0123456789ABCDEF0123456789abcdef0123456789abcdef0123456789abcdef\"}",
     BAD, "terrain: \"0123456789ABCDEF"},
    {S_WALK_REQUEST, "{\"v\":1,\"terrain\":\"0123\"}", BAD,
     "terrain: \"0123\" is not a terrain id (64 lowercase hex digits)"},
    {S_WALK_REQUEST, "{\"v\":1,\"terrain\":\"../../etc/passwd\"}", BAD, "is not a terrain id"},
    {S_WALK_REQUEST, "{\"v\":1,\"rig\":\"@bin:7b7d\"}", BAD, "rig: expected str, found bin"},
    {S_WALK_REQUEST, "{\"v\":1,\"format\":\"gif\"}", BAD,
     "format: \"gif\" is not one of json, mel, anim, csv, svg"},
    {S_WALK_REQUEST, "{\"v\":1,\"format\":\"JSON\"}", BAD, "format: \"JSON\""},

    //  footfall.walk: parameters out of range, of the wrong type, non-finite
    {S_WALK_REQUEST, WALK ("\"steps\":-1"), BAD, "params.steps: -1 is outside [0, 100000]"},
    {S_WALK_REQUEST, WALK ("\"steps\":100001"), BIG,
     "params.steps: 100001, more than the limit (100000)"},
    {S_WALK_REQUEST, WALK ("\"steps\":\"@raw:cf ff ff ff ff ff ff ff ff\""), BAD,
     "params.steps: 18446744073709551615 is outside"},
    {S_WALK_REQUEST, WALK ("\"steps\":8.0"), BAD, "params.steps: expected int, found float"},
    {S_WALK_REQUEST, WALK ("\"frames_per_step\":4294967296"), BAD,
     "params.frames_per_step: 4294967296 is outside"},
    {S_WALK_REQUEST, WALK ("\"fps\":\"24\""), BAD, "params.fps: expected a number, found str"},
    {S_WALK_REQUEST, WALK ("\"turn\":\"" F64_INF "\""), BAD, "params.turn: not a finite number"},
    {S_WALK_REQUEST, WALK ("\"step_length\":\"" F64_NAN "\""), BAD,
     "params.step_length: not a finite number"},
    {S_WALK_REQUEST, WALK ("\"step_height\":\"@raw:ca 7f 80 00 00\""), BAD,
     "params.step_height: not a finite number"},
    {S_WALK_REQUEST, WALK ("\"start_frame\":null"), BAD,
     "params.start_frame: expected a number, found nil"},
    {S_WALK_REQUEST, WALK ("\"max_turn\":true"), BAD,
     "params.max_turn: expected a number, found bool"},
    {S_WALK_REQUEST, WALK ("\"slope_adapt\":{}"), BAD,
     "params.slope_adapt: expected a number, found map"},
    {S_WALK_REQUEST, WALK ("\"at\":[1,2]"), BAD, "params.at: expected 3 numbers, found 2"},
    {S_WALK_REQUEST, WALK ("\"facing\":[1,2,\"x\"]"), BAD,
     "params.facing[2]: expected a number, found str"},
    {S_WALK_REQUEST, WALK ("\"up\":[0,\"" F64_INF "\",0]"), BAD,
     "params.up[1]: not a finite number"},
    {S_WALK_REQUEST, WALK ("\"path\":[[0,0,0],[1,1]]"), BAD,
     "params.path[1]: expected 3 numbers, found 2"},
    {S_WALK_REQUEST, WALK ("\"path\":[[0,0,0],[1,1,\"" F64_NAN "\"]]"), BAD,
     "params.path[1][2]: not a finite number"},
    {S_WALK_REQUEST, WALK ("\"path\":\"@raw:dd 00 00 27 11\""), BIG,
     "params.path: 10001 elements, more than the limit (10000)"},
    {S_WALK_REQUEST, WALK ("\"path\":\"@raw:dd ff ff ff ff\""), BIG,
     "params.path: 4294967295 elements, more than the limit (10000)"},
    {S_WALK_REQUEST, WALK ("\"path\":\"@raw:dc 27 10 93 00 00\""), BAD,
     "params.path: declares 10000 elements but only"},
    {S_WALK_REQUEST, WALK ("\"style\":\"brisk\""), BAD,
     "params.style: \"brisk\" is not one of natural, thesis"},
    {S_WALK_REQUEST, WALK ("\"style\":\"Natural\""), BAD, "params.style: \"Natural\" is not one"},
    {S_WALK_REQUEST, WALK ("\"style\":1"), BAD, "params.style: expected str, found int"},
    {S_WALK_REQUEST, WALK ("\"key_tolerance\":\"0.001\""), BAD,
     "params.key_tolerance: expected a number, found str"},
    {S_WALK_REQUEST, WALK ("\"key_tolerance\":\"" F64_NAN "\""), BAD,
     "params.key_tolerance: not a finite number"},
    {S_WALK_REQUEST, WALK ("\"steps\":1,\"@raw:a5 73 74 65 70 73\":2"), BAD,
     "params: the key \"steps\" appears twice"},

    //  footfall.query
    {S_QUERY_REQUEST, "{\"v\":1,\"job\":\"q1\",\"terrain\":\"" TID "\"}", BAD, "queries: missing"},
    {S_QUERY_REQUEST, "{\"v\":1,\"job\":\"q1\",\"terrain\":\"" TID "\",\"queries\":{}}", BAD,
     "queries: expected array, found map"},
    {S_QUERY_REQUEST,
     "{\"v\":1,\"job\":\"q1\",\"terrain\":\"" TID "\",\"queries\":\"@raw:dd ff ff ff ff\"}", BIG,
     "queries: 4294967295 elements, more than the limit (100000)"},
    {S_QUERY_REQUEST,
     "{\"v\":1,\"job\":\"q1\",\"terrain\":\"" TID "\",\"queries\":\"@raw:dd 00 01 86 a1\"}", BIG,
     "queries: 100001 elements, more than the limit (100000)"},
    {S_QUERY_REQUEST, QUERY ("[1,2,3]"), BAD, "queries[0]: expected map, found array"},
    {S_QUERY_REQUEST, QUERY (SNAP "," SNAP ",{\"op\":\"jump\",\"p\":[1,2,3]}"), BAD,
     "queries[2].op: \"jump\" is not one of snap, next, normal"},
    {S_QUERY_REQUEST, QUERY ("{\"p\":[1,2,3]}"), BAD, "queries[0].op: missing"},
    {S_QUERY_REQUEST, QUERY ("{\"op\":\"snap\"}"), BAD, "queries[0].p: missing"},
    {S_QUERY_REQUEST, QUERY ("{\"op\":\"snap\",\"p\":[1,2,3],\"from\":[1,2,3]}"), BAD,
     "queries[0].from: not a key of a snap query"},
    {S_QUERY_REQUEST, QUERY ("{\"op\":\"normal\",\"p\":[1,2,3],\"reach\":1}"), BAD,
     "queries[0].reach: not a key of a normal query"},
    {S_QUERY_REQUEST, QUERY ("{\"op\":\"next\",\"from\":[1,2,3],\"dir\":[0,0,1]}"), BAD,
     "queries[0].length: missing"},
    {S_QUERY_REQUEST, QUERY ("{\"dir\":[0,0,1],\"length\":1,\"op\":\"next\",\"p\":[1,2,3]}"), BAD,
     "queries[0].from: missing"},
    {S_QUERY_REQUEST,
     QUERY ("{\"op\":\"next\",\"from\":[1,2,3],\"dir\":[0,0,1],\"length\":1,\"p\":[0,0,0]}"), BAD,
     "queries[0].p: not a key of a next query"},
    {S_QUERY_REQUEST,
     QUERY ("{\"op\":\"next\",\"from\":[1,2,3],\"dir\":[0,0,1],\"length\":1,\"reach\":\"" F64_INF
            "\"}"),
     BAD, "queries[0].reach: not a finite number"},
    {S_QUERY_REQUEST, QUERY (SNAP ",{\"op\":\"snap\",\"p\":[1,\"" F64_NAN "\",3]}"), BAD,
     "queries[1].p[1]: not a finite number"},
    {S_QUERY_REQUEST, QUERY ("{\"op\":\"snap\",\"p\":[1,2,3],\"color\":1}"), BAD,
     "queries[0]: unknown key \"color\""},
    {S_QUERY_REQUEST, QUERY ("{\"op\":5,\"p\":[1,2,3]}"), BAD,
     "queries[0].op: expected str, found int"},
    {S_QUERY_REPLY, QREPLY (ANSWER ",{\"index\":1,\"point\":[1.0,2.0,3.0],\"normal\":[0,1,0]}"),
     BAD, "answers[1].point[0]: expected float 32, found float 64"},
    {S_QUERY_REPLY, QREPLY ("{\"index\":1,\"point\":[\"@f32:1\",\"@f32:2\",\"@f32:3\"]}"), BAD,
     "answers[0].normal: missing"},
    {S_QUERY_REPLY, QREPLY ("{\"index\":-1,\"point\":[],\"normal\":[]}"), BAD,
     "answers[0].index: -1 is outside [0, 4294967295]"},
    {S_QUERY_REPLY, QREPLY ("{\"index\":4294967296}"), BAD,
     "answers[0].index: 4294967296 is outside"},
    {S_QUERY_REPLY, QREPLY ("{\"index\":1,\"point\":[\"@f32:1\",\"@f32:2\"]}"), BAD,
     "answers[0].point: expected 3 float 32, found 2"},
    {S_QUERY_REPLY,
     QREPLY ("{\"index\":1,\"point\":[\"@f32:1\",\"@f32:2\",\"@raw:ca 7f c0 00 00\"]}"), BAD,
     "answers[0].point[2]: not a finite number"},
    {S_QUERY_REPLY, QREPLY ("{\"error\":{\"code\":\"no_foothold\",\"message\":\"m\"},\"index\":2}"),
     BAD, "answers[0].index: not a key of an answer that is an error"},
    {S_QUERY_REPLY, QREPLY ("{\"error\":{\"code\":\"no_foothold\"}}"), BAD,
     "answers[0].error.message: missing"},
    {S_QUERY_REPLY, QREPLY ("{\"error\":{\"code\":\"no_foothold\",\"message\":\"m\",\"hint\":1}}"),
     BAD, "answers[0].error: unknown key \"hint\""},
    {S_QUERY_REPLY, QREPLY ("{\"error\":\"no_foothold\"}"), BAD,
     "answers[0].error: expected map, found str"},
    {S_QUERY_REPLY, "{\"v\":1,\"job\":\"q1\",\"ok\":true}", BAD, "answers: missing"},
    {S_QUERY_REPLY, "{\"v\":1,\"job\":\"q1\",\"ok\":1,\"answers\":[]}", BAD,
     "ok: expected bool, found int"},
    {S_QUERY_REPLY,
     "{\"v\":1,\"job\":\"q1\",\"ok\":false,\"answers\":[],\"error\":{\"code\":\"busy\",\"message\":"
     "\"\"}}",
     BAD, "answers: not a key when ok is false"},
    {S_QUERY_REPLY, "{\"v\":1,\"job\":\"q1\",\"ok\":false}", BAD, "error: missing"},
    {S_QUERY_REPLY,
     "{\"v\":1,\"job\":\"q1\",\"ok\":true,\"answers\":[],\"error\":{\"code\":\"busy\",\"message\":"
     "\"\"}}",
     BAD, "error: not a key when ok is true"},
    {S_QUERY_REPLY, "{\"v\":1,\"job\":\"q1\",\"ok\":true,\"answers\":\"@raw:dd ff ff ff ff\"}", BIG,
     "answers: 4294967295 elements"},

    //  footfall.walk replies
    {S_WALK_REPLY, "{\"v\":1,\"job\":\"w\",\"ok\":true,\"warnings\":0}", BAD, "output: missing"},
    {S_WALK_REPLY, "{\"v\":1,\"job\":\"w\",\"ok\":true,\"output\":\"text\",\"warnings\":0}", BAD,
     "output: expected bin, found str"},
    {S_WALK_REPLY, "{\"v\":1,\"job\":\"w\",\"ok\":true,\"output\":\"@bin:00\",\"warnings\":-2}",
     BAD, "warnings: -2 is outside [0, 2147483647]"},
    {S_WALK_REPLY,
     "{\"v\":1,\"job\":\"w\",\"ok\":true,\"output\":\"@raw:c6 ff ff ff ff\",\"warnings\":0}", BIG,
     "output: 4294967295 bytes, more than the limit (66060288)"},
    {S_WALK_REPLY, "{\"v\":1,\"ok\":true,\"output\":\"@bin:00\",\"warnings\":0}", BAD,
     "job: missing"},
    {S_WALK_REPLY,
     "{\"v\":1,\"job\":\"w\",\"ok\":false,\"output\":\"@bin:00\",\"error\":{\"code\":\"busy\","
     "\"message\":\"\"}}",
     BAD, "output: not a key when ok is false"},
    {S_WALK_REPLY,
     "{\"v\":1,\"job\":\"w\",\"ok\":false,\"error\":{\"code\":\"busy\",\"message\":\"@str:4097\"}}",
     BIG, "error.message: 4097 bytes, more than the limit (4096)"},
    {S_WALK_REPLY, "{\"v\":1,\"job\":\"w\",\"ok\":false,\"error\":{\"code\":7,\"message\":\"\"}}",
     BAD, "error.code: expected str, found int"},

    //  footfall.terrain
    {S_TERRAIN_REQUEST, "{\"v\":1,\"terrain\":\"" TID "\"}", BAD, "op: missing"},
    {S_TERRAIN_REQUEST, TERRAIN ("del", ""), BAD, "op: \"del\" is not one of has, put, get"},
    {S_TERRAIN_REQUEST, "{\"v\":1,\"op\":\"has\"}", BAD, "terrain: missing"},
    {S_TERRAIN_REQUEST, "{\"v\":1,\"op\":\"has\",\"terrain\":\"" TID "0\"}", BAD,
     "is not a terrain id"},
    {S_TERRAIN_REQUEST, TERRAIN ("has", ",\"offset\":0"), BAD, "offset: not a key of a has"},
    {S_TERRAIN_REQUEST, TERRAIN ("put", ",\"offset\":0,\"data\":\"@bin:00\""), BAD,
     "total: missing"},
    {S_TERRAIN_REQUEST, TERRAIN ("put", ",\"offset\":0,\"total\":1"), BAD, "data: missing"},
    {S_TERRAIN_REQUEST,
     TERRAIN ("put", ",\"offset\":0,\"total\":1,\"data\":\"@bin:00\",\"length\":1"), BAD,
     "length: not a key of a put"},
    {S_TERRAIN_REQUEST, TERRAIN ("put", ",\"offset\":-1,\"total\":1,\"data\":\"@bin:00\""), BAD,
     "offset: -1 is outside [0, 18446744073709551615]"},
    {S_TERRAIN_REQUEST, TERRAIN ("put", ",\"offset\":10,\"total\":12,\"data\":\"@bin:00010203\""),
     BAD, "data: 4 bytes at offset 10 end past total (12)"},
    {S_TERRAIN_REQUEST, TERRAIN ("put", ",\"offset\":13,\"total\":12,\"data\":\"@bin:\""), BAD,
     "data: 0 bytes at offset 13 end past total (12)"},
    {S_TERRAIN_REQUEST,
     TERRAIN ("put", ",\"offset\":0,\"total\":9,\"data\":\"@raw:c6 00 40 00 01\""), BIG,
     "data: 4194305 bytes, more than the limit (4194304)"},
    {S_TERRAIN_REQUEST, TERRAIN ("put", ",\"offset\":0,\"total\":9,\"data\":\"ab\""), BAD,
     "data: expected bin, found str"},
    {S_TERRAIN_REQUEST, TERRAIN ("get", ",\"offset\":0"), BAD, "length: missing"},
    {S_TERRAIN_REQUEST, TERRAIN ("get", ",\"offset\":0,\"length\":5000000"), BIG,
     "length: 5000000 bytes, more than the limit (4194304)"},
    {S_TERRAIN_REQUEST, TERRAIN ("get", ",\"offset\":0,\"length\":1,\"total\":3"), BAD,
     "total: not a key of a get"},
    {S_TERRAIN_REQUEST, TERRAIN ("get", ",\"offset\":0,\"length\":1,\"job\":\"j\""), BAD,
     "the body: unknown key \"job\""},
    {S_TERRAIN_REPLY, "{\"v\":1,\"ok\":true,\"size\":3}", BAD,
     "the body: has, received or data is missing"},
    {S_TERRAIN_REPLY, "{\"v\":1,\"ok\":true,\"has\":true}", BAD, "size: missing"},
    {S_TERRAIN_REPLY, "{\"v\":1,\"ok\":true,\"has\":true,\"size\":3,\"data\":\"@bin:00\"}", BAD,
     "data: not a key of a has reply"},
    {S_TERRAIN_REPLY, "{\"v\":1,\"ok\":true,\"received\":3}", BAD, "complete: missing"},
    {S_TERRAIN_REPLY, "{\"v\":1,\"ok\":true,\"received\":3,\"complete\":\"yes\"}", BAD,
     "complete: expected bool, found str"},
    {S_TERRAIN_REPLY, "{\"v\":1,\"ok\":true,\"data\":\"@bin:00\"}", BAD, "size: missing"},
    {S_TERRAIN_REPLY, "{\"v\":1,\"ok\":true,\"size\":1,\"data\":\"@bin:00\",\"job\":\"\"}", BAD,
     "job: not a key of a get reply"},
    {S_TERRAIN_REPLY,
     "{\"v\":1,\"ok\":false,\"job\":\"a b\",\"error\":{\"code\":\"busy\",\"message\":\"\"}}", BAD,
     "job: \"a b\" is not"},
    {S_TERRAIN_REPLY,
     "{\"v\":1,\"ok\":false,\"size\":1,\"error\":{\"code\":\"busy\",\"message\":\"\"}}", BAD,
     "size: not a key when ok is false"},

    //  the worker report
    {S_WORKER_REPORT, REPORT (""), BAD, "cached: missing"},
    {S_WORKER_REPORT, "{\"v\":1,\"worker\":\"w1\",\"threads\":4,\"cache_bytes\":0,\"cached\":[]}",
     BAD, "cache_limit: missing"},
    {S_WORKER_REPORT, REPORT (",\"cached\":[\"" TID "\",\"" TID "x\"]"), BAD, "cached[1]: \""},
    {S_WORKER_REPORT, REPORT (",\"cached\":[\"" TID "\",5]"), BAD,
     "cached[1]: expected str, found int"},
    {S_WORKER_REPORT, REPORT (",\"cached\":\"@raw:dd 00 00 27 11\""), BIG,
     "cached: 10001 elements, more than the limit (10000)"},
    {S_WORKER_REPORT,
     "{\"v\":1,\"worker\":\"w 1\",\"threads\":4,\"cache_bytes\":0,\"cache_limit\":1,\"cached\":[]}",
     BAD, "worker: \"w 1\" is not"},
    {S_WORKER_REPORT,
     "{\"v\":1,\"worker\":\"w1\",\"threads\":0,\"cache_bytes\":0,\"cache_limit\":1,\"cached\":[]}",
     BAD, "threads: 0 is outside [1, 1024]"},
    {S_WORKER_REPORT,
     "{\"v\":1,\"worker\":\"w1\",\"threads\":4,\"cache_bytes\":-5,\"cache_limit\":1,\"cached\":[]}",
     BAD, "cache_bytes: -5 is outside"},

    //  the status request and the peek
    {S_STATUS_REQUEST, "{\"v\":1,\"job\":\"s\"}", BAD, "the body: unknown key \"job\""},
    {S_STATUS_REQUEST, "\"@raw:82 a1 76 01 a1 76 01\"", BAD, "the key \"v\" appears twice"},
    {S_PEEK, "{\"v\":1}", BAD, "ok: missing"},
    {S_PEEK, "{\"v\":1,\"ok\":false}", BAD, "error: missing"},
    {S_PEEK, "{\"v\":1,\"ok\":\"no\"}", BAD, "ok: expected bool, found str"},
    {S_PEEK, "{\"v\":1,\"ok\":false,\"error\":{\"message\":\"m\"}}", BAD, "error.code: missing"},
    {S_PEEK, "{\"v\":1,\"ok\":true,\"junk\":\"@raw:dd ff ff ff ff\"}", BAD,
     "declares 4294967295 elements"},
};

void
test_proto_refusals_name_the_field (void)
{
    size_t count = sizeof s_refusals / sizeof s_refusals[0];
    for (size_t i = 0; i < count; i++) {
        const s_refusal_t *t = &s_refusals[i];
        ff_buf_t body = s_pack (t->json);
        //  exactly the bytes, on the heap: a read past them is caught
        uint8_t *data = malloc (body.length);
        FF_CHECK (data);
        memcpy (data, body.data, body.length);
        ff_err_t err;
        memset (&err, 0, sizeof err);
        int rc = s_decode (t->body, data, body.length, NULL, &err, NULL, NULL);
        FF_CHECK_MSG (rc == -1, "%s accepted %s", s_body_names[t->body], t->json);
        FF_CHECK_MSG (ff_proto_decode_error_code (&err) == t->code, "%s: %s: got %s (%s)",
                      s_body_names[t->body], t->json,
                      ff_proto_error_name (ff_proto_decode_error_code (&err)), err.message);
        FF_CHECK_MSG (strstr (err.message, t->fragment),
                      "%s: %s:\n      \"%s\" does not name \"%s\"", s_body_names[t->body], t->json,
                      err.message, t->fragment);
        free (data);
        ff_buf_free (&body);
    }
}

//  The limits are the caller's: smaller ones are honoured, before allocating.
void
test_proto_limits_are_the_callers (void)
{
    ff_proto_limits_t limits = ff_proto_limits_default ();
    FF_CHECK (limits.max_message == 64u << 20 && limits.max_rig == 1u << 20);
    FF_CHECK (limits.max_chunk == 4u << 20 && limits.max_queries == 100000);
    FF_CHECK (limits.max_steps == FF_WALK_MAX_STEPS
              && limits.max_waypoints == FF_WALK_MAX_WAYPOINTS);
    FF_CHECK (limits.max_string == 4096 && limits.max_output < limits.max_message);
    limits.max_rig = 8;
    limits.max_steps = 50;
    limits.max_waypoints = 2;
    limits.max_queries = 3;
    limits.max_chunk = 4;
    limits.max_cached = 1;
    limits.max_output = 2;
    limits.max_string = 70;
    static const s_refusal_t cases[] = {
        {S_WALK_REQUEST, "{\"v\":1,\"rig\":\"@str:9\"}", BIG,
         "rig: 9 bytes, more than the limit (8)"},
        {S_WALK_REQUEST, WALK ("\"steps\":51"), BIG, "params.steps: 51, more than the limit (50)"},
        {S_WALK_REQUEST, WALK ("\"path\":[[0,0,0],[0,0,0],[0,0,0]]"), BIG,
         "params.path: 3 elements, more than the limit (2)"},
        {S_QUERY_REQUEST, QUERY (SNAP "," SNAP "," SNAP "," SNAP), BIG,
         "queries: 4 elements, more than the limit (3)"},
        {S_QUERY_REPLY, QREPLY (ANSWER "," ANSWER "," ANSWER "," ANSWER), BIG,
         "answers: 4 elements, more than the limit (3)"},
        {S_TERRAIN_REQUEST,
         TERRAIN ("put", ",\"offset\":0,\"total\":9,\"data\":\"@bin:0001020304\""), BIG,
         "data: 5 bytes, more than the limit (4)"},
        {S_TERRAIN_REQUEST, TERRAIN ("get", ",\"offset\":0,\"length\":5"), BIG,
         "length: 5 bytes, more than the limit (4)"},
        {S_TERRAIN_REPLY, "{\"v\":1,\"ok\":true,\"size\":9,\"data\":\"@bin:0001020304\"}", BIG,
         "data: 5 bytes, more than the limit (4)"},
        {S_WORKER_REPORT, REPORT (",\"cached\":[\"" TID "\",\"" TID "\"]"), BIG,
         "cached: 2 elements, more than the limit (1)"},
        {S_WALK_REPLY,
         "{\"v\":1,\"job\":\"w\",\"ok\":true,\"output\":\"@bin:000102\",\"warnings\":0}", BIG,
         "output: 3 bytes, more than the limit (2)"},
        {S_WALK_REQUEST, "{\"v\":1,\"job\":\"@str:71\"}", BIG,
         "job: 71 bytes, more than the limit (70)"},
        {S_WALK_REQUEST, "{\"v\":1,\"@str:71\":1}", BIG,
         "the body: a key: 71 bytes, more than the limit (70)"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        ff_buf_t body = s_pack (cases[i].json);
        ff_err_t err;
        FF_CHECK_MSG (s_decode (cases[i].body, body.data, body.length, &limits, &err, NULL, NULL)
                          == -1,
                      "accepted %s", cases[i].json);
        FF_CHECK_MSG (ff_proto_decode_error_code (&err) == cases[i].code
                          && strstr (err.message, cases[i].fragment),
                      "%s: %s (%s)", cases[i].json, err.message, ff_status_name (err.code));
        ff_buf_free (&body);
    }
    //  the frame limit, before anything is read
    limits = ff_proto_limits_default ();
    limits.max_message = 16;
    ff_buf_t body = s_pack ("{\"v\":1,\"padding\":\"@str:20\"}");
    ff_err_t err;
    FF_CHECK (s_decode (S_STATUS_REQUEST, body.data, body.length, &limits, &err, NULL, NULL) == -1);
    FF_CHECK_INT (ff_proto_decode_error_code (&err), FF_PROTO_TOO_LARGE);
    FF_CHECK_CONTAINS (err.message, "bytes, more than the limit (16)");
    ff_buf_free (&body);

    //  a count the limit lets through must still fit the bytes: with no
    //  limit on queries, 2^32 - 1 declared in a 100-byte frame allocates
    //  nothing (the sanitizer build would abort on a 377 GB calloc)
    limits = ff_proto_limits_default ();
    limits.max_queries = SIZE_MAX;
    body = s_pack ("{\"v\":1,\"job\":\"q1\",\"terrain\":\"" TID
                   "\",\"queries\":\"@raw:dd ff ff ff ff 80\"}");
    FF_CHECK (s_decode (S_QUERY_REQUEST, body.data, body.length, &limits, &err, NULL, NULL) == -1);
    FF_CHECK_INT (ff_proto_decode_error_code (&err), FF_PROTO_BAD_REQUEST);
    FF_CHECK_CONTAINS (err.message,
                       "queries: declares 4294967295 elements but only 1 bytes follow");
    ff_buf_free (&body);
}

//  A refused request still yields its job id, for the error reply.
void
test_proto_refusals_keep_the_job_id (void)
{
    static const struct
    {
        s_body_t body;
        const char *json, *job;
    } cases[] = {
        {S_WALK_REQUEST, "{\"v\":1,\"terrain\":\"bad\",\"job\":\"j-42\"}", "j-42"},
        {S_WALK_REQUEST, "{\"v\":1,\"job\":\"j-42\",\"params\":{\"steps\":-1}}", "j-42"},
        {S_WALK_REQUEST, "{\"v\":2,\"job\":\"j-43\"}", "j-43"},
        {S_WALK_REQUEST, "{\"v\":1,\"job\":\"not valid\"}", ""},
        {S_WALK_REQUEST, "{\"v\":1,\"x\":\"@raw:c1\",\"job\":\"j-44\"}",
         ""}, //  unreadable before it
        {S_QUERY_REQUEST, "{\"queries\":[{\"op\":\"fly\"}],\"v\":1,\"job\":\"q-1\"}", "q-1"},
        {S_QUERY_REPLY, "{\"v\":1,\"job\":\"q-2\",\"ok\":true,\"answers\":[1]}", "q-2"},
        {S_WALK_REPLY, "{\"v\":1,\"job\":\"w-2\",\"ok\":true}", "w-2"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        ff_buf_t body = s_pack (cases[i].json);
        ff_err_t err;
        char job[FF_JOB_ID_MAX] = "unset";
        FF_CHECK (s_decode (cases[i].body, body.data, body.length, NULL, &err, NULL, job) == -1);
        FF_CHECK_MSG (strcmp (job, cases[i].job) == 0, "%s: job \"%s\"", cases[i].json, job);
        ff_buf_free (&body);
    }
}

//  -------------------------------------------------------------------------
//  Damage: every cut, and random mutations

typedef struct
{
    s_body_t body;
    ff_buf_t bytes;
} s_sample_t;

#define S_SAMPLE_MAX 32

//  Valid encodings of every body, each optional field present and absent.
static int
s_samples (s_sample_t samples[S_SAMPLE_MAX])
{
    int n = 0;
#define S_ADD(kind, call)                                                                          \
    do {                                                                                           \
        samples[n].body = (kind);                                                                  \
        ff_buf_init (&samples[n].bytes, 0);                                                        \
        FF_CHECK ((call) == 0);                                                                    \
        n++;                                                                                       \
    } while (0)
    ff_proto_walk_request_t wq = s_walk_request_full ();
    S_ADD (S_WALK_REQUEST, ff_proto_walk_request_encode (&wq, &samples[n].bytes));
    wq = s_walk_request_minimal ();
    S_ADD (S_WALK_REQUEST, ff_proto_walk_request_encode (&wq, &samples[n].bytes));
    ff_proto_walk_reply_t wr = {.job = "walk-0001", .ok = true, .warnings = 1};
    wr.output = (char *) "{\"walk\":1}\n";
    wr.output_length = strlen (wr.output);
    S_ADD (S_WALK_REPLY, ff_proto_walk_reply_encode (&wr, &samples[n].bytes));
    S_ADD (S_WALK_REPLY,
           ff_proto_error_encode ("walk-0001", FF_PROTO_BAD_REQUEST,
                                  "params.fps: 0 is outside [1, 1000]", &samples[n].bytes));
    ff_proto_query_request_t qq = s_query_request (true);
    S_ADD (S_QUERY_REQUEST, ff_proto_query_request_encode (&qq, &samples[n].bytes));
    qq = s_query_request (false);
    qq.count = 1;
    S_ADD (S_QUERY_REQUEST, ff_proto_query_request_encode (&qq, &samples[n].bytes));
    ff_proto_query_reply_t qr = s_query_reply ();
    S_ADD (S_QUERY_REPLY, ff_proto_query_reply_encode (&qr, &samples[n].bytes));
    S_ADD (S_QUERY_REPLY, ff_proto_error_encode ("", FF_PROTO_UNKNOWN_TERRAIN, "upload it first",
                                                 &samples[n].bytes));
    ff_proto_terrain_request_t tq[4];
    s_terrain_requests (tq);
    for (int k = 0; k < 4; k++)
        S_ADD (S_TERRAIN_REQUEST, ff_proto_terrain_request_encode (&tq[k], &samples[n].bytes));
    ff_proto_terrain_reply_t tr[5];
    s_terrain_replies (tr);
    for (int k = 0; k < 5; k++)
        S_ADD (S_TERRAIN_REPLY, ff_proto_terrain_reply_encode (&tr[k], &samples[n].bytes));
    ff_proto_worker_report_t rp = s_worker_report (true);
    S_ADD (S_WORKER_REPORT, ff_proto_worker_report_encode (&rp, &samples[n].bytes));
    rp = s_worker_report (false);
    S_ADD (S_WORKER_REPORT, ff_proto_worker_report_encode (&rp, &samples[n].bytes));
    S_ADD (S_STATUS_REQUEST, ff_proto_status_request_encode (&samples[n].bytes));
    S_ADD (S_PEEK, ff_proto_error_encode ("j", FF_PROTO_BUSY, "later", &samples[n].bytes));
    S_ADD (S_PEEK, ff_proto_query_reply_encode (&qr, &samples[n].bytes));
#undef S_ADD
    FF_CHECK (n <= S_SAMPLE_MAX);
    return n;
}

static void
s_samples_free (s_sample_t *samples, int count)
{
    for (int i = 0; i < count; i++)
        ff_buf_free (&samples[i].bytes);
}

void
test_proto_truncated_frames_fail_cleanly (void)
{
    s_sample_t samples[S_SAMPLE_MAX];
    int count = s_samples (samples);
    for (int s = 0; s < count; s++) {
        const ff_buf_t *b = &samples[s].bytes;
        ff_err_t err;
        FF_CHECK_MSG (s_decode (samples[s].body, b->data, b->length, NULL, &err, NULL, NULL) == 0,
                      "sample %d: %s", s, err.message);
        for (size_t cut = 0; cut < b->length; cut++) {
            uint8_t *prefix = malloc (cut ? cut : 1);
            FF_CHECK (prefix);
            memcpy (prefix, b->data, cut);
            memset (&err, 0, sizeof err);
            FF_CHECK_MSG (
                s_decode (samples[s].body, cut ? prefix : NULL, cut, NULL, &err, NULL, NULL) == -1,
                "sample %d (%s) cut at %zu of %zu decoded", s, s_body_names[samples[s].body], cut,
                b->length);
            FF_CHECK (err.code == FF_EINVAL && err.message[0]);
            free (prefix);
        }
    }
    s_samples_free (samples, count);
}

//  Damage a copy of the bytes: flip bits, overwrite, insert, delete, cut,
//  repeat a slice. Returns the new size (data has room for size + 64).
static size_t
s_mutate (ff_rng_t *rng, uint8_t *data, size_t size)
{
    static const uint8_t interesting[] = {0x00, 0x7f, 0x80, 0xc0, 0xc1, 0xc2, 0xc3, 0xca, 0xcb,
                                          0xcc, 0xcf, 0xd3, 0xd4, 0xd9, 0xdb, 0xdc, 0xdd, 0xde,
                                          0xdf, 0xe0, 0xff, 0x90, 0xa0, 0x01, 0x02};
    int edits = 1 + (int) (ff_rng_next (rng) % 4);
    for (int e = 0; e < edits && size > 0; e++) {
        size_t at = ff_rng_next (rng) % size;
        switch (ff_rng_next (rng) % 6) {
            case 0:
                data[at] ^= (uint8_t) (1u << (ff_rng_next (rng) % 8));
                break;
            case 1:
                data[at] = interesting[ff_rng_next (rng) % sizeof interesting];
                break;
            case 2:
                if (size < 4096 + 48) {
                    memmove (data + at + 1, data + at, size - at);
                    data[at] = (uint8_t) ff_rng_next (rng);
                    size++;
                }
                break;
            case 3:
                memmove (data + at, data + at + 1, size - at - 1);
                size--;
                break;
            case 4:
                size = at;
                break;
            default: {
                size_t length = 1 + ff_rng_next (rng) % 8;
                if (at + length <= size && size + length < 4096 + 48) {
                    memmove (data + at + length, data + at, size - at);
                    size += length;
                }
                break;
            }
        }
    }
    return size;
}

//  Whatever decodes re-encodes, and its encoding decodes to the same bytes
//  again (decode . encode is the identity on what the codec writes).
void
test_proto_mutation_fuzz (void)
{
    s_sample_t samples[S_SAMPLE_MAX];
    int count = s_samples (samples);
    ff_rng_t rng = {0x5eed};
    int rounds = ff_test_quick () ? 3000 : 60000, decoded = 0;
    uint8_t *data = malloc (4096 + 64);
    FF_CHECK (data);
    for (int round = 0; round < rounds; round++) {
        const s_sample_t *s = &samples[ff_rng_next (&rng) % (uint64_t) count];
        FF_CHECK (s->bytes.length <= 4096);
        memcpy (data, s->bytes.data, s->bytes.length);
        size_t size = s_mutate (&rng, data, s->bytes.length);
        //  an exact heap copy, so any read past the end is caught
        uint8_t *frame = malloc (size ? size : 1);
        FF_CHECK (frame);
        memcpy (frame, data, size);
        //  each body's decoder, not only the sample's own, sees the damage
        s_body_t body =
            ff_rng_next (&rng) % 4 ? s->body : (s_body_t) (ff_rng_next (&rng) % S_BODY_COUNT);
        ff_err_t err;
        ff_buf_t once, twice;
        ff_buf_init (&once, 0);
        ff_buf_init (&twice, 0);
        if (s_decode (body, frame, size, NULL, &err, &once, NULL) == 0) {
            decoded++;
            FF_CHECK_MSG (s_decode (body, once.data, once.length, NULL, &err, &twice, NULL) == 0,
                          "round %d: %s re-encoded does not decode: %s", round, s_body_names[body],
                          err.message);
            FF_CHECK_MSG (
                once.length == twice.length && memcmp (once.data, twice.data, once.length) == 0,
                "round %d: %s: encode (decode (x)) is not stable", round, s_body_names[body]);
        } else
            FF_CHECK (err.message[0] && err.code != FF_OK);
        ff_buf_free (&once);
        ff_buf_free (&twice);
        free (frame);
    }
    free (data);
    //  the damage must not all be fatal, or this tests only the refusals
    FF_CHECK_MSG (decoded > rounds / 50, "only %d of %d mutants decoded", decoded, rounds);
    s_samples_free (samples, count);
}

//  The same struct gives the same bytes; the bytes of a walk request are
//  these (the key order is part of the contract, not an accident).
void
test_proto_encoding_is_deterministic (void)
{
    s_sample_t a[S_SAMPLE_MAX], b[S_SAMPLE_MAX];
    int count = s_samples (a);
    FF_CHECK_INT (s_samples (b), count);
    for (int i = 0; i < count; i++)
        FF_CHECK (a[i].bytes.length == b[i].bytes.length
                  && memcmp (a[i].bytes.data, b[i].bytes.data, a[i].bytes.length) == 0);
    s_samples_free (a, count);
    s_samples_free (b, count);

    ff_proto_walk_request_t m = s_walk_request_minimal ();
    strcpy (m.job, "j");
    m.rig = (char *) "{}";
    m.rig_length = 2;
    m.params.steps = 3;
    ff_buf_t out;
    ff_buf_init (&out, 0);
    FF_CHECK (ff_proto_walk_request_encode (&m, &out) == 0);
    ff_buf_t want = s_pack ("{\"v\":1,\"job\":\"j\",\"terrain\":\"" TID "\",\"rig\":\"{}\","
                            "\"format\":\"json\",\"params\":{\"steps\":3}}");
    FF_CHECK (out.length == want.length && memcmp (out.data, want.data, out.length) == 0);
    ff_buf_free (&out);
    ff_buf_free (&want);
    //  an encoder given a count with no array, or a full buffer, fails
    ff_proto_query_request_t q = {.job = "q", .terrain = TID, .count = 2};
    FF_CHECK (ff_proto_query_request_encode (&q, &out) == -1);
    ff_buf_free (&out);
    ff_buf_t small;
    ff_buf_init (&small, 40);
    ff_proto_walk_request_t full = s_walk_request_full ();
    FF_CHECK (ff_proto_walk_request_encode (&full, &small) == -1);
    ff_buf_free (&small);
}

//  -------------------------------------------------------------------------
//  proto/examples.md

//  Indent compact JSON for people: objects and arrays one member a line,
//  except arrays and objects short enough to stay on one.
static void
s_pretty (const char *json, ff_buf_t *out)
{
    int depth = 0;
    size_t length = strlen (json);
    for (size_t i = 0; i < length; i++) {
        char c = json[i];
        if (c == '"') {
            size_t j = i + 1;
            while (j < length && json[j] != '"')
                j += json[j] == '\\' ? 2 : 1;
            ff_buf_append (out, json + i, j + 1 - i);
            i = j;
        } else if (c == '{' || c == '[') {
            //  the container's extent, and whether it holds a container
            size_t j = i + 1;
            int level = 1;
            bool nested = false;
            for (; j < length && level > 0; j++) {
                if (json[j] == '"') {
                    j++;
                    while (j < length && json[j] != '"')
                        j += json[j] == '\\' ? 2 : 1;
                } else if (json[j] == '{' || json[j] == '[')
                    level++, nested = true;
                else if (json[j] == '}' || json[j] == ']')
                    level--;
            }
            if (!nested && j - i <= 72) {
                for (size_t k = i; k < j; k++) {
                    if (json[k] == '"') {
                        size_t e = k + 1;
                        while (e < j && json[e] != '"')
                            e += json[e] == '\\' ? 2 : 1;
                        ff_buf_append (out, json + k, e + 1 - k);
                        k = e;
                    } else if (json[k] == ',' || json[k] == ':')
                        ff_buf_printf (out, "%c ", json[k]);
                    else
                        ff_buf_append (out, json + k, 1);
                }
                i = j - 1;
            } else {
                depth++;
                ff_buf_printf (out, "%c\n%*s", c, 2 * depth, "");
            }
        } else if (c == '}' || c == ']') {
            depth--;
            ff_buf_printf (out, "\n%*s%c", 2 * depth, "", c);
        } else if (c == ',')
            ff_buf_printf (out, ",\n%*s", 2 * depth, "");
        else if (c == ':')
            ff_buf_puts (out, ": ");
        else
            ff_buf_append (out, &c, 1);
    }
}

static void
s_example (ff_buf_t *doc, const char *title, const char *note, const ff_buf_t *body)
{
    FF_CHECK_MSG (!body->failed && body->length, "%s: not encoded", title);
    ff_buf_t json;
    ff_buf_init (&json, 0);
    ff_err_t err;
    FF_CHECK_MSG (ff_mp_to_json (body->data, body->length, &json, &err) == 0, "%s: %s", title,
                  err.message);
    ff_buf_printf (doc, "### %s\n\n", title);
    if (note)
        ff_buf_printf (doc, "%s\n\n", note);
    ff_buf_puts (doc, "```json\n");
    s_pretty (json.data, doc);
    ff_buf_printf (doc, "\n```\n\n%zu bytes:\n\n```\n", body->length);
    for (size_t i = 0; i < body->length; i++)
        ff_buf_printf (doc, "%s%02x%s", i % 16 ? " " : "", (uint8_t) body->data[i],
                       i % 16 == 15 || i + 1 == body->length ? "\n" : "");
    ff_buf_puts (doc, "```\n\n");
    ff_buf_free (&json);
}

//  The footfall.status reply as the broker writes it with ff_mp_write_*.
static void
s_status_reply (ff_buf_t *out)
{
    ff_mp_write_map (out, 7);
    ff_mp_write_str (out, "v");
    ff_mp_write_int (out, 1);
    ff_mp_write_str (out, "ok");
    ff_mp_write_bool (out, true);
    ff_mp_write_str (out, "broker");
    ff_mp_write_map (out, 6);
    ff_mp_write_str (out, "version");
    ff_mp_write_str (out, "0.1.0");
    ff_mp_write_str (out, "uptime_s");
    ff_mp_write_double (out, 3600.5);
    ff_mp_write_str (out, "endpoint");
    ff_mp_write_str (out, "tcp://127.0.0.1:5555");
    ff_mp_write_str (out, "store_terrains");
    ff_mp_write_int (out, 2);
    ff_mp_write_str (out, "store_bytes");
    ff_mp_write_int (out, 10485760);
    ff_mp_write_str (out, "shutting_down");
    ff_mp_write_bool (out, false);
    ff_mp_write_str (out, "jobs");
    ff_mp_write_map (out, 6);
    static const char *const jobs[] = {"queued", "running",  "done",
                                       "failed", "requeued", "rejected_busy"};
    static const int counts[] = {3, 8, 1520, 4, 1, 0};
    for (int i = 0; i < 6; i++) {
        ff_mp_write_str (out, jobs[i]);
        ff_mp_write_int (out, counts[i]);
    }
    ff_mp_write_str (out, "cache");
    ff_mp_write_map (out, 3);
    ff_mp_write_str (out, "hits");
    ff_mp_write_int (out, 1400);
    ff_mp_write_str (out, "misses");
    ff_mp_write_int (out, 120);
    ff_mp_write_str (out, "hit_rate");
    ff_mp_write_double (out, 1400.0 / 1520.0);
    ff_mp_write_str (out, "workers");
    ff_mp_write_array (out, 1);
    ff_mp_write_map (out, 8);
    ff_mp_write_str (out, "worker");
    ff_mp_write_str (out, "render-07.4711");
    static const char *const worker[] = {"threads",   "connections", "busy",
                                         "jobs_done", "cache_bytes", "cache_limit"};
    static const int64_t values[] = {8, 8, 7, 1520, 3221225472LL, 8589934592LL};
    for (int i = 0; i < 6; i++) {
        ff_mp_write_str (out, worker[i]);
        ff_mp_write_int (out, values[i]);
    }
    ff_mp_write_str (out, "cached");
    ff_mp_write_array (out, 1);
    ff_mp_write_str (out, TID);
    ff_mp_write_str (out, "clients");
    ff_mp_write_array (out, 1);
    ff_mp_write_map (out, 3);
    ff_mp_write_str (out, "client");
    ff_mp_write_str (out, "artist.7");
    ff_mp_write_str (out, "queued");
    ff_mp_write_int (out, 3);
    ff_mp_write_str (out, "running");
    ff_mp_write_int (out, 8);
}

static void
s_examples (ff_buf_t *doc)
{
    ff_buf_puts (doc,
                 "# The Footfall farm protocol: examples\n\n"
                 "Every body of [PROTOCOL.md](PROTOCOL.md), as the C codec (`proto/ff_proto.c`) "
                 "writes it: a\nreadable JSON rendering (`ff_mp_to_json`: binaries as base64, "
                 "numbers as Footfall writes\nthem) and the exact msgpack bytes, 16 a line. "
                 "Generated by `tests/unit/test_proto.c`;\ndo not edit. After a change to the "
                 "codec, regenerate it with\n\n"
                 "    FF_UPDATE_EXAMPLES=1 build/bin/footfall-unit proto_examples\n\n"
                 "and the unit tests fail until it is committed.\n\n");
    ff_buf_t b;
    ff_buf_init (&b, 0);
#define S_EXAMPLE(title, note, call)                                                               \
    do {                                                                                           \
        FF_CHECK ((call) == 0);                                                                    \
        s_example (doc, title, note, &b);                                                          \
        ff_buf_free (&b);                                                                          \
    } while (0)

    ff_buf_puts (doc, "## footfall.walk\n\n");
    ff_proto_walk_request_t wq = s_walk_request_minimal ();
    strcpy (wq.job, "walk-0001");
    S_EXAMPLE ("Request, every parameter at its default",
               "Parameters equal to their defaults are left out, so `params` is empty.",
               ff_proto_walk_request_encode (&wq, &b));
    wq = s_walk_request_full ();
    wq.params.turn = 5;
    S_EXAMPLE ("Request, every key", NULL, ff_proto_walk_request_encode (&wq, &b));
    ff_proto_walk_reply_t wr = {.job = "walk-0001", .ok = true, .warnings = 0};
    wr.output = (char *) "setKeyframe -t 1 -at translateX -v 0.25 \"footL_ik\";\n";
    wr.output_length = strlen (wr.output);
    S_EXAMPLE ("Reply", "`output` is binary (base64 in the rendering).",
               ff_proto_walk_reply_encode (&wr, &b));

    ff_buf_puts (doc, "## footfall.query\n\n");
    ff_proto_query_request_t qq = s_query_request (false);
    qq.count = 3;
    S_EXAMPLE ("Request", "A snap, a next with the default reach and angle, a next with both.",
               ff_proto_query_request_encode (&qq, &b));
    ff_proto_query_reply_t qr = s_query_reply ();
    qr.count = 2;
    S_EXAMPLE ("Reply", "Points and normals are float 32 (`ca` and four bytes).",
               ff_proto_query_reply_encode (&qr, &b));

    ff_buf_puts (doc, "## footfall.terrain\n\n");
    ff_proto_terrain_request_t tq[4];
    s_terrain_requests (tq);
    ff_proto_terrain_reply_t tr[5];
    s_terrain_replies (tr);
    S_EXAMPLE ("has: request", NULL, ff_proto_terrain_request_encode (&tq[0], &b));
    S_EXAMPLE ("has: reply", NULL, ff_proto_terrain_reply_encode (&tr[0], &b));
    tq[1].offset = 0;
    tq[1].total = 1234567;
    S_EXAMPLE ("put: request", "The first chunk of an upload (a real one is up to 4 MiB).",
               ff_proto_terrain_request_encode (&tq[1], &b));
    tr[1].received = sizeof s_chunk;
    S_EXAMPLE ("put: reply", NULL, ff_proto_terrain_reply_encode (&tr[1], &b));
    tq[2].offset = 0;
    S_EXAMPLE ("get: request", NULL, ff_proto_terrain_request_encode (&tq[2], &b));
    tr[2].size = 1234567;
    S_EXAMPLE ("get: reply", NULL, ff_proto_terrain_reply_encode (&tr[2], &b));

    ff_buf_puts (doc, "## footfall.status\n\n");
    S_EXAMPLE ("Request", NULL, ff_proto_status_request_encode (&b));
    s_status_reply (&b);
    S_EXAMPLE ("Reply",
               "Written by the broker with `ff_mp_write_*`; `footfall status --json` "
               "prints this rendering.",
               b.failed ? -1 : 0);

    ff_buf_puts (doc, "## The worker report\n\n");
    ff_proto_worker_report_t rp = s_worker_report (true);
    S_EXAMPLE ("After a FINAL", NULL, ff_proto_worker_report_encode (&rp, &b));

    ff_buf_puts (doc, "## Errors\n\n");
    S_EXAMPLE ("An error reply (any service)", NULL,
               ff_proto_error_encode ("walk-0001", FF_PROTO_BAD_REQUEST,
                                      "params.steps: -1 is outside [0, 100000]", &b));
    S_EXAMPLE ("A request too broken to have a job id", NULL,
               ff_proto_error_encode ("", FF_PROTO_UNSUPPORTED_VERSION,
                                      "v: version 2 is not supported (this peer speaks 1)", &b));
#undef S_EXAMPLE
}

void
test_proto_examples_are_up_to_date (void)
{
    ff_buf_t doc;
    ff_buf_init (&doc, 0);
    s_examples (&doc);
    FF_CHECK (!doc.failed);
    const char *path = ff_test_data ("../../proto/examples.md");
    if (getenv ("FF_UPDATE_EXAMPLES") && strcmp (getenv ("FF_UPDATE_EXAMPLES"), "1") == 0) {
        FILE *f = fopen (path, "wb");
        FF_CHECK_MSG (f, "cannot write %s", path);
        FF_CHECK (fwrite (doc.data, 1, doc.length, f) == doc.length);
        FF_CHECK (fclose (f) == 0);
        printf ("    wrote %s\n", path);
    } else {
        FILE *f = fopen (path, "rb");
        FF_CHECK_MSG (f,
                      "cannot read %s: run FF_UPDATE_EXAMPLES=1 build/bin/footfall-unit "
                      "proto_examples",
                      path);
        char *text = malloc (doc.length + 2);
        FF_CHECK (text);
        size_t n = fread (text, 1, doc.length + 1, f);
        fclose (f);
        FF_CHECK_MSG (n == doc.length && memcmp (text, doc.data, n) == 0,
                      "%s is not what the codec writes: run FF_UPDATE_EXAMPLES=1 "
                      "build/bin/footfall-unit proto_examples, and commit it",
                      path);
        free (text);
    }
    ff_buf_free (&doc);
}

//  What a request asks less who asks, which the broker hashes to tell a
//  retry from a conflict: the entries after the map's header, less exactly
//  the client's key and value.
void
test_proto_client_span_is_the_client_entry (void)
{
    static const struct
    {
        const char *body, *entry; //  entry: {key: value} of the expected span, or NULL
        bool map;
    } cases[] = {
        {"{\"v\": 1, \"job\": \"a\", \"client\": \"me\", \"terrain\": \"t\"}",
         "{\"client\": \"me\"}", true},
        {"{\"client\": {\"deep\": [1, 2.5, \"x\"]}, \"v\": 1}",
         "{\"client\": {\"deep\": [1, 2.5, \"x\"]}}", true},
        {"{\"v\": 1, \"job\": \"a\", \"clients\": \"me\"}", NULL, true},
        {"{\"v\": 1, \"job\": \"a\"}", NULL, true},
        {"[\"client\", \"me\"]", NULL, false},
        {"{\"@raw:c1\": 1, \"client\": \"me\"}", NULL, false},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        ff_buf_t body = s_pack (cases[i].body);
        size_t entries = 99, from = 99, to = 99;
        int rc = ff_proto_client_span (body.data, body.length, &entries, &from, &to);
        FF_CHECK_MSG (rc == (cases[i].map ? 0 : -1), "%s: rc %d", cases[i].body, rc);
        if (cases[i].map)
            FF_CHECK_MSG (entries == 1, "%s: entries at %zu", cases[i].body, entries);
        if (cases[i].map && !cases[i].entry)
            FF_CHECK_MSG (from == body.length && to == body.length, "%s: span [%zu, %zu)",
                          cases[i].body, from, to);
        if (cases[i].entry) {
            ff_buf_t entry = s_pack (cases[i].entry); //  a one-entry map: its header is 1 byte
            FF_CHECK_MSG (to - from == entry.length - 1 && to <= body.length
                              && memcmp (body.data + from, entry.data + 1, to - from) == 0,
                          "%s: span [%zu, %zu)", cases[i].body, from, to);
            ff_buf_free (&entry);
        }
        //  Every prefix is a body cut short: what is found lies within it.
        for (size_t n = 0; n < body.length; n++) {
            uint8_t *copy = malloc (n ? n : 1);
            FF_CHECK (copy);
            memcpy (copy, body.data, n);
            if (ff_proto_client_span (copy, n, &entries, &from, &to) == 0)
                FF_CHECK (entries <= from && from <= to && to <= n);
            free (copy);
        }
        ff_buf_free (&body);
    }
}

//  The job id a refusal names, read from bodies that never get decoded.
void
test_proto_peek_job_reads_what_it_can (void)
{
    static const struct
    {
        const char *body, *job;
    } cases[] = {
        {"{\"v\": 1, \"job\": \"a-1\", \"terrain\": 3}", "a-1"},
        {"{\"steps\": [1, {\"x\": 2}], \"job\": \"late.key_9\"}", "late.key_9"},
        {"{\"v\": 7, \"job\": \"old-peer\"}", "old-peer"},
        {"{\"job\": \"has space\"}", ""},
        {"{\"job\": 12}", ""},
        {"{\"job\": \"@str:65\"}", ""},
        {"{\"job\": \"@str:64\"}",
         "xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx"},
        {"[\"job\", \"x\"]", ""},
        {"{\"@raw:c1\": 1, \"job\": \"after-bad-key\"}", ""},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        ff_buf_t body = s_pack (cases[i].body);
        char job[FF_JOB_ID_MAX] = "junk";
        ff_proto_peek_job (body.data, body.length, job);
        FF_CHECK_MSG (strcmp (job, cases[i].job) == 0, "%s: got \"%s\", expected \"%s\"",
                      cases[i].body, job, cases[i].job);
        //  Every prefix is a body cut short: never read past it.
        for (size_t n = 0; n < body.length; n++) {
            uint8_t *copy = malloc (n ? n : 1);
            FF_CHECK (copy);
            memcpy (copy, body.data, n);
            ff_proto_peek_job (copy, n, job);
            FF_CHECK (strlen (job) < FF_JOB_ID_MAX);
            free (copy);
        }
        ff_buf_free (&body);
    }
}
