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
#define FF_PROTO_ERROR_LIST(X)                                                        \
    X (FF_PROTO_BAD_REQUEST, "bad_request", "the request is malformed or invalid")    \
    X (FF_PROTO_UNSUPPORTED_VERSION, "unsupported_version", "unknown protocol version") \
    X (FF_PROTO_UNKNOWN_SERVICE, "unknown_service", "no such service")                \
    X (FF_PROTO_UNKNOWN_TERRAIN, "unknown_terrain", "the store has no such terrain")  \
    X (FF_PROTO_TOO_LARGE, "too_large", "a limit was exceeded")                       \
    X (FF_PROTO_BUSY, "busy", "the queue is full: try again later")                   \
    X (FF_PROTO_NO_FOOTHOLD, "no_foothold", "no foothold within reach")               \
    X (FF_PROTO_CONFLICT, "job_conflict", "a job id was reused for another request")  \
    X (FF_PROTO_SHUTTING_DOWN, "shutting_down", "the broker is stopping")             \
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
const char *
    ff_proto_error_name (ff_proto_error_t code);
ff_proto_error_t
    ff_proto_error_from_name (const char *name);

//  The wire code for an engine status (FF_EINVAL -> bad_request, ...).
ff_proto_error_t
    ff_proto_error_from_status (ff_status_t status);

//  -------------------------------------------------------------------------
//  Limits: every decoder checks against them before allocating

typedef struct
{
    size_t max_message;  //  bytes of one frame (also the sockets' ZMQ_MAXMSGSIZE)
    size_t max_rig;      //  bytes of a rig's JSON
    size_t max_output;   //  bytes of a walk's output
    size_t max_chunk;    //  bytes of one terrain chunk
    size_t max_queries;  //  queries in one batch
    size_t max_steps;    //  steps in one walk job
    size_t max_waypoints;
    size_t max_string;   //  bytes of any other string
    size_t max_cached;   //  terrain ids in a worker report
} ff_proto_limits_t;

//  The defaults: 64 MiB frames, 1 MiB rigs, 4 MiB chunks, 100,000 queries,
//  FF_WALK_MAX_STEPS steps, FF_WALK_MAX_WAYPOINTS waypoints, 4 KiB strings.
ff_proto_limits_t
    ff_proto_limits_default (void);

//  A job id: 1 to 64 characters of [A-Za-z0-9_.-], chosen by the client.
#define FF_JOB_ID_MAX 65
bool
    ff_proto_job_id_is_valid (const char *text);

//  A decoded error, in a reply.
typedef struct
{
    ff_proto_error_t code;
    char message[FF_ERR_MESSAGE_MAX];
} ff_proto_failure_t;

//  -------------------------------------------------------------------------
//  footfall.walk

typedef struct
{
    char job[FF_JOB_ID_MAX];
    char client[FF_JOB_ID_MAX];    //  who asks, for fair queueing ("" when not given)
    char terrain[FF_TERRAIN_ID_HEX];
    char *rig;                     //  the rig's JSON (docs/rig-format.md), owned
    size_t rig_length;
    ff_walk_params_t params;       //  params.path points into `path`
    ff_vec3 *path;                 //  owned; NULL when there is no path
    ff_walk_format_t format;
} ff_proto_walk_request_t;

typedef struct
{
    char job[FF_JOB_ID_MAX];
    bool ok;
    ff_proto_failure_t failure;    //  when !ok
    char *output;                  //  the walk in the format asked: the same bytes
    size_t output_length;          //  as the in-process command writes; owned
    int warnings;                  //  how many warnings the walk carries
} ff_proto_walk_reply_t;

int
    ff_proto_walk_request_encode (const ff_proto_walk_request_t *self, ff_buf_t *out);
int
    ff_proto_walk_request_decode (ff_proto_walk_request_t *self, const void *data, size_t size,
                                  const ff_proto_limits_t *limits, ff_err_t *err);
void
    ff_proto_walk_request_free (ff_proto_walk_request_t *self);

int
    ff_proto_walk_reply_encode (const ff_proto_walk_reply_t *self, ff_buf_t *out);
int
    ff_proto_walk_reply_decode (ff_proto_walk_reply_t *self, const void *data, size_t size,
                                const ff_proto_limits_t *limits, ff_err_t *err);
void
    ff_proto_walk_reply_free (ff_proto_walk_reply_t *self);

//  -------------------------------------------------------------------------
//  footfall.query

typedef struct
{
    char job[FF_JOB_ID_MAX];
    char client[FF_JOB_ID_MAX];
    char terrain[FF_TERRAIN_ID_HEX];
    size_t count;
    ff_query_t *queries;           //  owned
} ff_proto_query_request_t;

//  One answer: a sample, or a failure (bad_request, no_foothold, ...).
typedef struct
{
    bool ok;
    ff_hit_t hit;                  //  index, point, normal (float32 values)
    ff_proto_failure_t failure;
} ff_proto_answer_t;

typedef struct
{
    char job[FF_JOB_ID_MAX];
    bool ok;                       //  false: the whole batch failed (unknown terrain, ...)
    ff_proto_failure_t failure;
    size_t count;
    ff_proto_answer_t *answers;    //  owned, one per query, in order
} ff_proto_query_reply_t;

int
    ff_proto_query_request_encode (const ff_proto_query_request_t *self, ff_buf_t *out);
int
    ff_proto_query_request_decode (ff_proto_query_request_t *self, const void *data, size_t size,
                                   const ff_proto_limits_t *limits, ff_err_t *err);
void
    ff_proto_query_request_free (ff_proto_query_request_t *self);

int
    ff_proto_query_reply_encode (const ff_proto_query_reply_t *self, ff_buf_t *out);
int
    ff_proto_query_reply_decode (ff_proto_query_reply_t *self, const void *data, size_t size,
                                 const ff_proto_limits_t *limits, ff_err_t *err);
void
    ff_proto_query_reply_free (ff_proto_query_reply_t *self);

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
    uint64_t offset;               //  put, get: where the chunk starts
    uint64_t total;                //  put: the whole file's size
    uint32_t length;               //  get: how many bytes are wanted
    const uint8_t *data;           //  put: the chunk (points into the decoded frame;
    size_t data_length;            //  valid while the frame is)
} ff_proto_terrain_request_t;

typedef struct
{
    bool ok;
    ff_proto_failure_t failure;
    bool has;                      //  has: the store holds it
    uint64_t size;                 //  has: its size in bytes; get: the whole file's
    uint64_t received;             //  put: bytes received so far
    bool complete;                 //  put: the upload is whole and verified
    const uint8_t *data;           //  get: the chunk (points into the frame, or, when
    size_t data_length;            //  encoding, into the caller's buffer)
} ff_proto_terrain_reply_t;

int
    ff_proto_terrain_request_encode (const ff_proto_terrain_request_t *self, ff_buf_t *out);
int
    ff_proto_terrain_request_decode (ff_proto_terrain_request_t *self, const void *data,
                                     size_t size, const ff_proto_limits_t *limits, ff_err_t *err);

int
    ff_proto_terrain_reply_encode (const ff_proto_terrain_reply_t *self, ff_buf_t *out);
int
    ff_proto_terrain_reply_decode (ff_proto_terrain_reply_t *self, const void *data, size_t size,
                                   const ff_proto_limits_t *limits, ff_err_t *err);

//  -------------------------------------------------------------------------
//  A worker's report, the frame after each FINAL body: what it caches

typedef struct
{
    char worker[FF_JOB_ID_MAX];    //  the worker process's id (shared by its threads)
    int threads;
    uint64_t cache_bytes, cache_limit;
    size_t cached_count;
    char (*cached)[FF_TERRAIN_ID_HEX]; //  owned: the terrain ids whose grids it holds
} ff_proto_worker_report_t;

int
    ff_proto_worker_report_encode (const ff_proto_worker_report_t *self, ff_buf_t *out);
int
    ff_proto_worker_report_decode (ff_proto_worker_report_t *self, const void *data, size_t size,
                                   const ff_proto_limits_t *limits, ff_err_t *err);
void
    ff_proto_worker_report_free (ff_proto_worker_report_t *self);

//  -------------------------------------------------------------------------
//  Errors and status

//  A reply that is only an error: {"v":1,"ok":false,"job":..,"error":{..}}.
//  Any service may answer with one. job may be "" (a request too broken to
//  have one).
int
    ff_proto_error_encode (const char *job, ff_proto_error_t code, const char *message,
                           ff_buf_t *out);

//  Read just "ok" and, when false, "error" from any reply (the client's
//  first look at a FINAL). 0 when the body is a well-formed reply.
int
    ff_proto_reply_peek (const void *data, size_t size, bool *ok, ff_proto_failure_t *failure,
                         ff_err_t *err);

//  footfall.status: the request is {"v":1}; the reply is a map the broker
//  writes with ff_mp_writer (PROTOCOL.md lists its fields), which a client
//  prints as a table or, through ff_mp_to_json, as JSON.

#endif
