/*  ff_proto.h - the farm's wire protocol: the one C codec every part shares.

    PROTOCOL.md beside this file is the specification (framing, services,
    every body field by field, hex examples). This header is its C face: a
    struct, an encode and a decode for every body, and the MDP/0.2 framing
    constants. Nothing else in Footfall knows the wire format.

    Bodies are msgpack maps with string keys, "v" (the protocol version) in
    every one. Encoders append to an ff_buf_t. Decoders read a frame's bytes
    through a bounded cursor (ff_mp.h): every length is checked against the
    bytes that remain and against the limits before anything is allocated;
    an unknown version, a missing field, a field of the wrong type, a value
    out of range or an unknown key is an error naming the field, never a
    crash. What a decoder fills it owns; free it with the matching _free.

    Every decoder works the same way:
    - it overwrites self (which must hold nothing to free) and returns 0, or
      -1 with err filled and self holding nothing to free: everything it
      had allocated is freed and self is zeroed, except that a request's
      `job` keeps the body's job id when it had a valid one, so that the
      refusal can carry it;
    - limits may be NULL (the defaults);
    - "v" is judged first, wherever it sits in the map (so long as the
      entries before it can be read): a body of another version fails with
      FF_EUNSUPPORTED, whatever else is wrong with it;
    - err->code is FF_ELIMIT for a limit exceeded, FF_EUNSUPPORTED for a
      version, FF_ENOMEM when out of memory, FF_EINVAL for anything else;
      ff_proto_decode_error_code turns it into the code to answer with;
    - it checks what the wire can check: types, required and unknown keys,
      job and terrain ids, the limits, finite numbers, values that fit their
      C fields. Whether a walk's fps or a query's reach make sense is the
      engine's to say (ff_walk_generate, ff_query_run), so that the farm and
      the in-process command refuse with the same words.
    Every encoder writes its keys in one fixed order (the same struct gives
    the same bytes) and returns 0, or -1 when the buffer failed (its limit,
    out of memory) or the struct cannot be written (a count with no array).
    Encoders do not validate: they write what they are given.
*/
#ifndef FF_PROTO_H_INCLUDED
#define FF_PROTO_H_INCLUDED

#include "ff_buf.h"
#include "ff_error.h"
#include "ff_grid.h"
#include "ff_query_line.h"
#include "ff_terrain.h"
#include "ff_walk.h"
#include "ff_writers.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define FF_PROTO_VERSION 1

//  -------------------------------------------------------------------------
//  MDP/0.2 framing (ZeroMQ RFC 18)

#define FF_MDP_CLIENT "MDPC02"
#define FF_MDP_WORKER "MDPW02"

//  client commands
#define FF_MDPC_REQUEST 0x01
#define FF_MDPC_PARTIAL 0x02
#define FF_MDPC_FINAL 0x03

//  worker commands
#define FF_MDPW_READY 0x01
#define FF_MDPW_REQUEST 0x02
#define FF_MDPW_PARTIAL 0x03
#define FF_MDPW_FINAL 0x04
#define FF_MDPW_HEARTBEAT 0x05
#define FF_MDPW_DISCONNECT 0x06

//  Services. Workers register the one service FF_SERVICE_WORKER and take
//  both kinds of job; the broker itself answers the others.
#define FF_SERVICE_WALK "footfall.walk"
#define FF_SERVICE_QUERY "footfall.query"
#define FF_SERVICE_TERRAIN "footfall.terrain"
#define FF_SERVICE_STATUS "footfall.status"
#define FF_SERVICE_MMI "mmi.service"
#define FF_SERVICE_WORKER "footfall.worker"

//  Heartbeats (RFC 6 / the Majordomo guidance): every interval, and a peer
//  silent for liveness intervals is gone.
#define FF_HEARTBEAT_INTERVAL_MS 2500
#define FF_HEARTBEAT_LIVENESS 3

//  -------------------------------------------------------------------------
//  Error codes: stable names on the wire, one list

//  X (constant, name on the wire, what it means)
#define FF_PROTO_ERROR_LIST(X)                                                                     \
    X (FF_PROTO_BAD_REQUEST, "bad_request", "the request is malformed or invalid")                 \
    X (FF_PROTO_UNSUPPORTED_VERSION, "unsupported_version", "unknown protocol version")            \
    X (FF_PROTO_UNKNOWN_SERVICE, "unknown_service", "no such service")                             \
    X (FF_PROTO_UNKNOWN_TERRAIN, "unknown_terrain", "the store has no such terrain")               \
    X (FF_PROTO_TOO_LARGE, "too_large", "a limit was exceeded")                                    \
    X (FF_PROTO_BUSY, "busy", "the queue is full: try again later")                                \
    X (FF_PROTO_NO_FOOTHOLD, "no_foothold", "no foothold within reach")                            \
    X (FF_PROTO_CONFLICT, "job_conflict", "a job id was reused for another request")               \
    X (FF_PROTO_SHUTTING_DOWN, "shutting_down", "the broker is stopping")                          \
    X (FF_PROTO_INTERNAL, "internal", "internal error")

typedef enum
{
    FF_PROTO_OK = 0,
#define FF__PROTO_ENUM(code, name, text) code,
    FF_PROTO_ERROR_LIST (FF__PROTO_ENUM)
#undef FF__PROTO_ENUM
        FF_PROTO_ERROR_COUNT
} ff_proto_error_t;

//  The wire name of a code, and the code for a wire name (FF_PROTO_INTERNAL
//  for a name this build does not know).
const char *ff_proto_error_name (ff_proto_error_t code);
ff_proto_error_t ff_proto_error_from_name (const char *name);

//  The wire code for an engine status: FF_EINVAL -> bad_request, FF_ELIMIT
//  -> too_large, FF_ENOFOOTHOLD -> no_foothold, anything else -> internal.
ff_proto_error_t ff_proto_error_from_status (ff_status_t status);

//  The wire code to answer a decoder's failure with: unsupported_version
//  for FF_EUNSUPPORTED (a decoder uses it only for "v"), otherwise as
//  ff_proto_error_from_status. FF_PROTO_INTERNAL for a NULL err.
ff_proto_error_t ff_proto_decode_error_code (const ff_err_t *err);

//  -------------------------------------------------------------------------
//  Limits: every decoder checks against them before allocating

typedef struct
{
    size_t max_message; //  bytes of one frame (also the sockets' ZMQ_MAXMSGSIZE)
    size_t max_rig;     //  bytes of a rig's JSON
    size_t max_output;  //  bytes of a walk's output
    size_t max_chunk;   //  bytes of one terrain chunk
    size_t max_queries; //  queries in one batch
    size_t max_steps;   //  steps in one walk job
    size_t max_waypoints;
    size_t max_string; //  bytes of any other string
    size_t max_cached; //  terrain ids in a worker report
} ff_proto_limits_t;

//  The defaults: 64 MiB frames, 1 MiB rigs, 63 MiB outputs (a frame less
//  room for the rest of the reply), 4 MiB chunks, 100,000 queries,
//  FF_WALK_MAX_STEPS steps, FF_WALK_MAX_WAYPOINTS waypoints, 4 KiB strings,
//  10,000 cached terrain ids.
ff_proto_limits_t ff_proto_limits_default (void);

//  A job id: 1 to 64 characters of [A-Za-z0-9_.-], chosen by the client.
#define FF_JOB_ID_MAX 65
bool ff_proto_job_id_is_valid (const char *text);

//  The job id of a request body, read as far as the body can be read: what
//  a refusal names when the rest of the body is broken or never decoded
//  (busy, unknown_service). job is "" when the body has no valid one.
void ff_proto_peek_job (const void *data, size_t size, char job[FF_JOB_ID_MAX]);

//  The counts a broker limits before it queues a job, read without
//  decoding the body (a map's keys are skipped, at most FF_PROTO_PEEK_KEYS
//  of them at each level): a walk's params.steps and a query batch's
//  number of queries. 1 with *value when found, 0 when the body has none
//  (the default then holds), -1 when the body cannot be read that far (the
//  full decoder then says what is wrong).
#define FF_PROTO_PEEK_KEYS 64
int ff_proto_peek_steps (const void *data, size_t size, int64_t *value);
int ff_proto_peek_queries (const void *data, size_t size, uint64_t *value);

//  What a request asks, less who asks: the broker hashes it to tell a retry
//  from a conflict, and who asks is not part of what is asked. A body is a
//  map; its entries begin at *entries (after the map's header, whose count
//  differs with and without a client), and its `client` entry (key and
//  value) is bytes [*from, *to), empty (*from == *to) when it has none.
//  0, or -1 when the body is not a map with string keys.
int ff_proto_client_span (const void *data, size_t size, size_t *entries, size_t *from, size_t *to);

//  A decoded error, in a reply.
typedef struct
{
    ff_proto_error_t code;
    char message[FF_ERR_MESSAGE_MAX];
} ff_proto_failure_t;

//  Fill a failure with a code and a printf-style message (cut to fit).
//  Always -1, so a failing path can end in `return ff_proto_fail (...)`.
int ff_proto_fail (ff_proto_failure_t *failure, ff_proto_error_t code, const char *format, ...)
    __attribute__ ((format (printf, 3, 4)));

//  -------------------------------------------------------------------------
//  footfall.walk

typedef struct
{
    char job[FF_JOB_ID_MAX];
    char client[FF_JOB_ID_MAX]; //  who asks, for fair queueing ("" when not given)
    char terrain[FF_TERRAIN_ID_HEX];
    char *rig; //  the rig's JSON (docs/rig-format.md), owned
    size_t rig_length;
    ff_walk_params_t params; //  params.path points into `path`
    ff_vec3 *path;           //  owned; NULL when there is no path
    ff_walk_format_t format;
} ff_proto_walk_request_t;

typedef struct
{
    char job[FF_JOB_ID_MAX];
    bool ok;
    ff_proto_failure_t failure; //  when !ok
    char *output;               //  the walk in the format asked: the same bytes
    size_t output_length;       //  as the in-process command writes; owned
    int warnings;               //  how many warnings the walk carries
} ff_proto_walk_reply_t;

//  The request's params are written from params (params.path and
//  params.path_count, or `path` when params.path is NULL); a parameter
//  equal to its ff_walk_params_default () value is left out, and the
//  decoder puts the default back (params.style -1, the rig's own, and
//  key_tolerance NAN are left out; a style goes by its name, "natural" or
//  "thesis", and encoding any other style than those and -1 returns -1).
//  `client` is left out when "". The decoder
//  copies the rig into a NUL-terminated buffer it owns (at most max_rig
//  bytes: too_large), points params.path at `path`, and checks steps
//  against max_steps and the path against max_waypoints.
int ff_proto_walk_request_encode (const ff_proto_walk_request_t *self, ff_buf_t *out);
int ff_proto_walk_request_decode (ff_proto_walk_request_t *self, const void *data, size_t size,
                                  const ff_proto_limits_t *limits, ff_err_t *err);
void ff_proto_walk_request_free (ff_proto_walk_request_t *self);

//  A reply with ok false is written as ff_proto_error_encode writes it
//  (job and failure). The decoder takes both forms; it copies the output
//  (at most max_output bytes) into a NUL-terminated buffer it owns. In
//  every reply decoder, job may be "" in the error form (never in a
//  success), and a failure message longer than FF_ERR_MESSAGE_MAX - 1
//  bytes is cut (at a character boundary).
int ff_proto_walk_reply_encode (const ff_proto_walk_reply_t *self, ff_buf_t *out);
int ff_proto_walk_reply_decode (ff_proto_walk_reply_t *self, const void *data, size_t size,
                                const ff_proto_limits_t *limits, ff_err_t *err);
void ff_proto_walk_reply_free (ff_proto_walk_reply_t *self);

//  -------------------------------------------------------------------------
//  footfall.query

typedef struct
{
    char job[FF_JOB_ID_MAX];
    char client[FF_JOB_ID_MAX];
    char terrain[FF_TERRAIN_ID_HEX];
    size_t count;
    ff_query_t *queries; //  owned
} ff_proto_query_request_t;

//  One answer: a sample, or a failure (bad_request, no_foothold, ...).
typedef struct
{
    bool ok;
    ff_hit_t hit; //  index, point, normal (float32 values)
    ff_proto_failure_t failure;
} ff_proto_answer_t;

typedef struct
{
    char job[FF_JOB_ID_MAX];
    bool ok; //  false: the whole batch failed (unknown terrain, ...)
    ff_proto_failure_t failure;
    size_t count;
    ff_proto_answer_t *answers; //  owned, one per query, in order
} ff_proto_query_reply_t;

//  A next query's reach and max_angle are written only when not NAN, and
//  decoded as NAN when absent (the engine's defaults). Coordinates are only
//  checked to be finite: a point out of the engine's range is the engine's
//  per-query bad_request answer, as in-process. At most max_queries.
int ff_proto_query_request_encode (const ff_proto_query_request_t *self, ff_buf_t *out);
int ff_proto_query_request_decode (ff_proto_query_request_t *self, const void *data, size_t size,
                                   const ff_proto_limits_t *limits, ff_err_t *err);
void ff_proto_query_request_free (ff_proto_query_request_t *self);

//  Points and normals cross as float 32 (the encoder rounds to float; the
//  decoder takes float 32 only); hit.slot is not sent (decoded as 0). A
//  reply with ok false is written as ff_proto_error_encode writes it.
int ff_proto_query_reply_encode (const ff_proto_query_reply_t *self, ff_buf_t *out);
int ff_proto_query_reply_decode (ff_proto_query_reply_t *self, const void *data, size_t size,
                                 const ff_proto_limits_t *limits, ff_err_t *err);
void ff_proto_query_reply_free (ff_proto_query_reply_t *self);

//  -------------------------------------------------------------------------
//  footfall.terrain: the content-addressed store, in chunks

typedef enum
{
    FF_TERRAIN_OP_HAS,
    FF_TERRAIN_OP_PUT,
    FF_TERRAIN_OP_GET
} ff_terrain_op_t;

typedef struct
{
    ff_terrain_op_t op;
    char client[FF_JOB_ID_MAX];
    char terrain[FF_TERRAIN_ID_HEX];
    uint64_t offset;     //  put, get: where the chunk starts
    uint64_t total;      //  put: the whole file's size
    uint32_t length;     //  get: how many bytes are wanted
    const uint8_t *data; //  put: the chunk (points into the decoded frame;
    size_t data_length;  //  valid while the frame is)
} ff_proto_terrain_request_t;

typedef struct
{
    bool ok;
    ff_proto_failure_t failure;
    bool has;            //  has: the store holds it
    uint64_t size;       //  has: its size in bytes; get: the whole file's
    uint64_t received;   //  put: bytes received so far
    bool complete;       //  put: the upload is whole and verified
    const uint8_t *data; //  get: the chunk (points into the frame, or, when
    size_t data_length;  //  encoding, into the caller's buffer)
    ff_terrain_op_t op;  //  the request it answers: the keys the encoder writes
                         //  (the decoder sets it from the keys it finds)
} ff_proto_terrain_reply_t;

//  A request carries only its op's keys (PROTOCOL.md 4.3). The decoder
//  checks a chunk against max_chunk (put's data, get's length: too_large)
//  and that a put's chunk ends within total.
int ff_proto_terrain_request_encode (const ff_proto_terrain_request_t *self, ff_buf_t *out);
int ff_proto_terrain_request_decode (ff_proto_terrain_request_t *self, const void *data,
                                     size_t size, const ff_proto_limits_t *limits, ff_err_t *err);

//  A reply with ok false is written as ff_proto_error_encode writes it,
//  with job "" (terrain requests carry none); otherwise with op's keys.
int ff_proto_terrain_reply_encode (const ff_proto_terrain_reply_t *self, ff_buf_t *out);
int ff_proto_terrain_reply_decode (ff_proto_terrain_reply_t *self, const void *data, size_t size,
                                   const ff_proto_limits_t *limits, ff_err_t *err);

//  -------------------------------------------------------------------------
//  A worker's report, the frame after each FINAL body: what it caches

typedef struct
{
    char worker[FF_JOB_ID_MAX]; //  the worker process's id (shared by its threads)
    //  Who it is, for people: optional (older workers send none of them).
    char host[FF_JOB_ID_MAX]; //  its host name, "" when not sent
    char name[FF_JOB_ID_MAX]; //  footfall-worker --name, "" when not sent
    int pid;                  //  its process id, 0 when not sent
    int threads;
    uint64_t cache_bytes, cache_limit;
    size_t cached_count;
    char (*cached)[FF_TERRAIN_ID_HEX]; //  owned: the terrain ids whose grids it holds
} ff_proto_worker_report_t;

//  The decoder takes a worker id in the job id alphabet (1 to 64 of
//  [A-Za-z0-9_.-]), threads in [1, FF_PROTO_MAX_THREADS], and at most
//  max_cached terrain ids, each a valid id; host and name, when present, in
//  the same alphabet and bound, pid in [1, 2^31 - 1]. The encoder writes
//  host, name and pid only when set ("" and 0 are not sent). A host name
//  made safe for the alphabet: ff_proto_safe_id.
#define FF_PROTO_MAX_THREADS 1024
int ff_proto_worker_report_encode (const ff_proto_worker_report_t *self, ff_buf_t *out);
int ff_proto_worker_report_decode (ff_proto_worker_report_t *self, const void *data, size_t size,
                                   const ff_proto_limits_t *limits, ff_err_t *err);
void ff_proto_worker_report_free (ff_proto_worker_report_t *self);

//  Copy text into out (FF_JOB_ID_MAX bytes) as an id: at most 64 characters,
//  each outside [A-Za-z0-9_.-] as '_'. "" stays "".
void ff_proto_safe_id (const char *text, char out[FF_JOB_ID_MAX]);

//  -------------------------------------------------------------------------
//  Errors and status

//  A reply that is only an error: {"v":1,"ok":false,"job":..,"error":{..}}.
//  Any service may answer with one. job may be "" or NULL (a request too
//  broken to have one); a NULL message is the code's own text; a message is
//  cut to FF_ERR_MESSAGE_MAX - 1 bytes (at a character boundary) so that
//  every decoder takes it. -1 when the buffer failed.
int ff_proto_error_encode (const char *job, ff_proto_error_t code, const char *message,
                           ff_buf_t *out);

//  Read just "ok" and, when false, "error" from any reply (the client's
//  first look at a FINAL). 0 when the body is a map with "v" 1, a boolean
//  "ok" and, when ok is false, a well-formed "error"; other keys are
//  skipped unread. failure may be NULL.
int ff_proto_reply_peek (const void *data, size_t size, bool *ok, ff_proto_failure_t *failure,
                         ff_err_t *err);

//  footfall.status: the request is {"v":1}; the reply is a map the broker
//  writes with ff_mp_writer (PROTOCOL.md lists its fields), which a client
//  prints as a table or, through ff_mp_to_json, as JSON. The request's
//  codec: the decoder refuses any key but "v".
int ff_proto_status_request_encode (ff_buf_t *out);
int ff_proto_status_request_decode (const void *data, size_t size, const ff_proto_limits_t *limits,
                                    ff_err_t *err);

#endif
