/*  fuzz_proto.c - every decoder of proto/ff_proto.h on untrusted bytes.

    The first byte picks the decoder, the rest is the body. A body that
    decodes is encoded again, and that encoding must decode to the same
    encoding (the codec's round trip). Nothing may crash, leak or read out
    of bounds, whatever the bytes.
*/
#include "ff_proto.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput (const uint8_t *data, size_t size);

//  Small limits, so that the fuzzer reaches the bounds' checks quickly
//  and never allocates much.
static ff_proto_limits_t
s_limits (void)
{
    ff_proto_limits_t limits = ff_proto_limits_default ();
    limits.max_message = 1 << 20;
    limits.max_rig = 1 << 16;
    limits.max_output = 1 << 16;
    limits.max_chunk = 1 << 16;
    limits.max_queries = 1000;
    limits.max_steps = 10000;
    limits.max_waypoints = 1000;
    limits.max_cached = 100;
    return limits;
}

//  A second encoding must equal the first: abort (a crash the fuzzer
//  reports) when it does not.
static void
s_same (const ff_buf_t *a, const ff_buf_t *b)
{
    if (a->failed || b->failed)
        return;
    if (a->length != b->length || memcmp (a->data, b->data, a->length) != 0)
        abort ();
}

#define S_ROUND_TRIP(kind, free_fn)                                                                \
    static void s_##kind (const uint8_t *data, size_t size, const ff_proto_limits_t *limits)       \
    {                                                                                              \
        ff_proto_##kind##_t first, second;                                                         \
        ff_err_t err;                                                                              \
        memset (&first, 0, sizeof first);                                                          \
        memset (&second, 0, sizeof second);                                                        \
        if (ff_proto_##kind##_decode (&first, data, size, limits, &err) == 0) {                    \
            ff_buf_t one, two;                                                                     \
            ff_buf_init (&one, 0);                                                                 \
            ff_buf_init (&two, 0);                                                                 \
            if (ff_proto_##kind##_encode (&first, &one) == 0) {                                    \
                if (ff_proto_##kind##_decode (&second, one.data, one.length, limits, &err) != 0)   \
                    abort ();                                                                      \
                if (ff_proto_##kind##_encode (&second, &two) != 0)                                 \
                    abort ();                                                                      \
                s_same (&one, &two);                                                               \
                free_fn (&second);                                                                 \
            }                                                                                      \
            ff_buf_free (&one);                                                                    \
            ff_buf_free (&two);                                                                    \
        }                                                                                          \
        free_fn (&first);                                                                          \
    }

static void
s_no_free (const void *self)
{
    (void) self;
}

S_ROUND_TRIP (walk_request, ff_proto_walk_request_free)
S_ROUND_TRIP (walk_reply, ff_proto_walk_reply_free)
S_ROUND_TRIP (query_request, ff_proto_query_request_free)
S_ROUND_TRIP (query_reply, ff_proto_query_reply_free)
S_ROUND_TRIP (terrain_request, s_no_free)
S_ROUND_TRIP (terrain_reply, s_no_free)
S_ROUND_TRIP (worker_report, ff_proto_worker_report_free)

//  The decoders that have no encoder of a decoded value to compare.
static void
s_others (const uint8_t *data, size_t size, const ff_proto_limits_t *limits)
{
    ff_err_t err;
    (void) ff_proto_status_request_decode (data, size, limits, &err);
    bool ok = false;
    ff_proto_failure_t failure;
    (void) ff_proto_reply_peek (data, size, &ok, &failure, &err);
    char job[FF_JOB_ID_MAX];
    ff_proto_peek_job (data, size, job);
    if (strlen (job) >= FF_JOB_ID_MAX)
        abort ();
    int64_t steps = 0;
    int rc = ff_proto_peek_steps (data, size, &steps);
    if (rc < -1 || rc > 1)
        abort ();
    uint64_t queries = 0;
    rc = ff_proto_peek_queries (data, size, &queries);
    if (rc < -1 || rc > 1 || (rc == 1 && queries > size))
        abort (); //  a count the body's bytes cannot hold was read, not reported
    size_t entries = 0, from = 0, to = 0;
    if (ff_proto_client_span (data, size, &entries, &from, &to) == 0) {
        if (entries > size || from > to || to > size || (from != to && from < entries))
            abort ();
    }
}

//  The broker judges --max-steps and --max-queries on a peek: on a body the
//  decoder takes, a peek that finds the count finds the decoder's.
static void
s_peeks_agree (const uint8_t *data, size_t size, const ff_proto_limits_t *limits)
{
    ff_err_t err;
    ff_proto_walk_request_t walk;
    memset (&walk, 0, sizeof walk);
    int64_t steps = 0;
    if (ff_proto_walk_request_decode (&walk, data, size, limits, &err) == 0
        && ff_proto_peek_steps (data, size, &steps) == 1 && steps != walk.params.steps)
        abort ();
    ff_proto_walk_request_free (&walk);
    ff_proto_query_request_t query;
    memset (&query, 0, sizeof query);
    uint64_t count = 0;
    if (ff_proto_query_request_decode (&query, data, size, limits, &err) == 0
        && ff_proto_peek_queries (data, size, &count) == 1 && count != query.count)
        abort ();
    ff_proto_query_request_free (&query);
}

int
LLVMFuzzerTestOneInput (const uint8_t *data, size_t size)
{
    if (size < 1)
        return 0;
    ff_proto_limits_t limits = s_limits ();
    //  The body is copied to a buffer of its own size, so that the
    //  sanitizer sees any read past its end.
    size_t length = size - 1;
    uint8_t *body = malloc (length ? length : 1);
    if (!body)
        return 0;
    memcpy (body, data + 1, length);
    switch (data[0] % 8) {
        case 0:
            s_walk_request (body, length, &limits);
            s_peeks_agree (body, length, &limits);
            break;
        case 1:
            s_walk_reply (body, length, &limits);
            break;
        case 2:
            s_query_request (body, length, &limits);
            s_peeks_agree (body, length, &limits);
            break;
        case 3:
            s_query_reply (body, length, &limits);
            break;
        case 4:
            s_terrain_request (body, length, &limits);
            break;
        case 5:
            s_terrain_reply (body, length, &limits);
            break;
        case 6:
            s_worker_report (body, length, &limits);
            break;
        default:
            s_others (body, length, &limits);
            break;
    }
    free (body);
    return 0;
}
