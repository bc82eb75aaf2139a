/*  worker_terrain.c - fetch a terrain from the broker's store, build its grid. */
#include "worker_terrain.h"

#include "ff_terrain_io.h"

#include <czmq.h>
#include <errno.h>

//  How often a wait for the store looks at `stopping`: the bound on how
//  long a fetch delays worker_destroy.
#define S_POLL_SLICE_MS 50

//  The smallest chunk asked for of a store that refuses the protocol's.
#define S_MIN_CHUNK (64 * 1024)

//  One fetch in progress.
typedef struct
{
    worker_context_t *ctx;
    const char *id;
    zsock_t *store;
    uint8_t *data; //  size bytes, once the first reply has said how many
    size_t size;
    size_t received;
    bool refused; //  the store refused the last get as too_large: its chunks are smaller
    ff_proto_failure_t *failure;
} s_fetch_t;

size_t
worker_terrain_grid_floor (size_t size)
{
    size_t overhead = FF_BINARY_HEADER_SIZE + FF_BINARY_CHECKSUM_SIZE;
    size_t samples = size > overhead ? (size - overhead) / FF_BINARY_RECORD_SIZE : 0;
    return samples * (6 * sizeof (float) + sizeof (uint32_t));
}

static size_t
s_max_points (const worker_context_t *ctx)
{
    return ctx->config.max_points ? ctx->config.max_points : FF_DEFAULT_MAX_POINTS;
}

//  Ask the store for the chunk [offset, offset + length).
static int
s_send_get (s_fetch_t *self, uint64_t offset, uint32_t length)
{
    ff_proto_terrain_request_t request = {
        .op = FF_TERRAIN_OP_GET, .offset = offset, .length = length};
    snprintf (request.terrain, sizeof request.terrain, "%s", self->id);
    ff_buf_t body;
    ff_buf_init (&body, 0);
    int rc = ff_proto_terrain_request_encode (&request, &body);
    zmsg_t *msg = zmsg_new ();
    byte command = FF_MDPC_REQUEST;
    zmsg_addstr (msg, FF_MDP_CLIENT);
    zmsg_addmem (msg, &command, 1);
    zmsg_addstr (msg, FF_SERVICE_TERRAIN);
    zmsg_addmem (msg, body.data, body.length);
    ff_buf_free (&body);
    if (rc || zmsg_send (&msg, self->store)) {
        zmsg_destroy (&msg);
        return ff_proto_fail (self->failure, FF_PROTO_INTERNAL, "terrain %s: cannot ask the store",
                              self->id);
    }
    return 0;
}

//  True for a well-formed MDP client reply from footfall.terrain; *final
//  tells a FINAL from a PARTIAL.
static bool
s_is_reply (zmsg_t *msg, bool *final)
{
    if (zmsg_size (msg) != 4)
        return false;
    zframe_t *header = zmsg_first (msg);
    zframe_t *command = zmsg_next (msg);
    zframe_t *service = zmsg_next (msg);
    if (!zframe_streq (header, FF_MDP_CLIENT) || zframe_size (command) != 1
        || !zframe_streq (service, FF_SERVICE_TERRAIN))
        return false;
    byte code = zframe_data (command)[0];
    *final = code == FF_MDPC_FINAL;
    return code == FF_MDPC_FINAL || code == FF_MDPC_PARTIAL;
}

//  Wait for the store's FINAL, skipping PARTIALs, until the deadline or
//  until the worker stops. The reply, or NULL with the failure filled.
static zmsg_t *
s_await (s_fetch_t *self)
{
    worker_context_t *ctx = self->ctx;
    int64_t deadline = zclock_mono () + ctx->config.fetch_timeout_ms;
    zmq_pollitem_t item = {zsock_resolve (self->store), 0, ZMQ_POLLIN, 0};
    while (true) {
        if (atomic_load (&ctx->stopping)) {
            ff_proto_fail (self->failure, FF_PROTO_SHUTTING_DOWN, "the worker is stopping");
            return NULL;
        }
        int64_t left = deadline - zclock_mono ();
        if (left <= 0) {
            ff_proto_fail (self->failure, FF_PROTO_INTERNAL,
                           "terrain %s: the store did not answer within %d ms", self->id,
                           ctx->config.fetch_timeout_ms);
            return NULL;
        }
        int rc = zmq_poll (&item, 1, left < S_POLL_SLICE_MS ? left : S_POLL_SLICE_MS);
        if (rc < 0 && errno != EINTR) {
            ff_proto_fail (self->failure, FF_PROTO_INTERNAL, "terrain %s: %s", self->id,
                           zmq_strerror (errno));
            return NULL;
        }
        if (rc <= 0)
            continue;
        zmsg_t *msg = zmsg_recv (self->store);
        bool final = false;
        if (msg && s_is_reply (msg, &final) && final)
            return msg;
        zmsg_destroy (&msg); //  a PARTIAL (services may send them) or noise: not an answer
    }
}

//  The first reply tells the file's size: bound it before allocating.
static int
s_start (s_fetch_t *self, uint64_t size)
{
    worker_context_t *ctx = self->ctx;
    size_t least = ff_terrain_binary_size (1);
    size_t most = ff_terrain_binary_size (s_max_points (ctx));
    if (size < least)
        return ff_proto_fail (self->failure, FF_PROTO_INTERNAL,
                              "terrain %s: the store says it is %llu bytes, less than one sample",
                              self->id, (unsigned long long) size);
    if (size > most)
        return ff_proto_fail (self->failure, FF_PROTO_TOO_LARGE,
                              "terrain %s is %llu bytes, more than %zu samples (%zu bytes)",
                              self->id, (unsigned long long) size, s_max_points (ctx), most);
    size_t floor = worker_terrain_grid_floor ((size_t) size);
    size_t limit = worker_cache_limit (ctx->cache);
    if (floor > limit)
        return ff_proto_fail (self->failure, FF_PROTO_TOO_LARGE,
                              "terrain %s needs at least %.1f MB, the cache holds %.1f MB",
                              self->id, worker_mb (floor), worker_mb (limit));
    self->size = (size_t) size;
    self->data = malloc (self->size);
    if (!self->data)
        return ff_proto_fail (self->failure, FF_PROTO_INTERNAL,
                              "terrain %s: out of memory for %zu bytes", self->id, self->size);
    return 0;
}

//  Take one chunk out of a FINAL: an error reply is the store's failure,
//  anything else must be the bytes that follow those received, no more.
static int
s_take (s_fetch_t *self, zmsg_t *msg, uint32_t asked)
{
    zframe_t *body = zmsg_last (msg);
    const void *data = zframe_data (body);
    size_t size = zframe_size (body);
    ff_proto_terrain_reply_t reply;
    ff_err_t err;
    if (ff_proto_terrain_reply_decode (&reply, data, size, &self->ctx->limits, &err))
        return ff_proto_fail (self->failure, FF_PROTO_INTERNAL, "terrain %s: the store's reply: %s",
                              self->id, err.message);
    self->refused = !reply.ok && reply.failure.code == FF_PROTO_TOO_LARGE;
    if (!reply.ok)
        return ff_proto_fail (self->failure, reply.failure.code, "terrain %s: %s", self->id,
                              reply.failure.message);
    if (!self->data && s_start (self, reply.size))
        return -1;
    if (reply.size != self->size || reply.data_length > asked
        || reply.data_length > self->size - self->received
        || (reply.data_length == 0 && self->received < self->size))
        return ff_proto_fail (
            self->failure, FF_PROTO_INTERNAL,
            "terrain %s: the store sent %zu bytes at offset %zu of %llu (asked %u of %zu)",
            self->id, reply.data_length, self->received, (unsigned long long) reply.size, asked,
            self->size);
    memcpy (self->data + self->received, reply.data, reply.data_length);
    self->received += reply.data_length;
    return 0;
}

//  The whole file, chunk after chunk. A store run with a smaller chunk
//  limit (the broker's --max-chunk) refuses the protocol's 4 MiB as
//  too_large: ask it for half as much, down to S_MIN_CHUNK. 0 with
//  self->data holding the file.
static int
s_fetch_all (s_fetch_t *self)
{
    size_t chunk = self->ctx->limits.max_chunk;
    if (chunk == 0 || chunk > UINT32_MAX)
        chunk = UINT32_MAX;
    while (!self->data || self->received < self->size) {
        size_t left = self->data ? self->size - self->received : chunk;
        uint32_t asked = (uint32_t) (left < chunk ? left : chunk);
        if (s_send_get (self, self->received, asked))
            return -1;
        zmsg_t *msg = s_await (self);
        int rc = msg ? s_take (self, msg, asked) : -1;
        zmsg_destroy (&msg);
        if (rc && self->refused && asked / 2 >= S_MIN_CHUNK)
            chunk = asked / 2;
        else if (rc)
            return -1;
    }
    return 0;
}

//  Fetch terrain `id`: *data (allocated) and *size, or -1 with the failure.
static int
s_fetch (worker_context_t *ctx, const char *id, uint8_t **data, size_t *size,
         ff_proto_failure_t *failure)
{
    s_fetch_t self = {.ctx = ctx, .id = id, .failure = failure};
    self.store = zsock_new (ZMQ_DEALER);
    if (!self.store)
        return ff_proto_fail (failure, FF_PROTO_INTERNAL, "terrain %s: no socket for the store",
                              id);
    zsock_set_maxmsgsize (self.store, (int) ctx->limits.max_message);
    zsock_set_linger (self.store, 0);
    zsock_set_sndtimeo (self.store, ctx->config.fetch_timeout_ms);
    worker_curve_apply (ctx, self.store);
    int rc = zsock_connect (self.store, "%s", ctx->endpoint) == 0 ? s_fetch_all (&self) : -1;
    if (rc && !failure->message[0])
        ff_proto_fail (failure, FF_PROTO_INTERNAL, "terrain %s: cannot connect to %s", id,
                       ctx->endpoint);
    zsock_destroy (&self.store);
    if (rc) {
        free (self.data);
        return -1;
    }
    *data = self.data;
    *size = self.size;
    return 0;
}

//  Parse the fetched file and build its grid; the grid's content id must
//  be the one the job asked for (the store is trusted with nothing).
static ff_grid_t *
s_build (worker_context_t *ctx, const char *id, const uint8_t *data, size_t size,
         ff_proto_failure_t *failure)
{
    char name[FF_TERRAIN_ID_HEX + 16];
    snprintf (name, sizeof name, "terrain %s", id);
    ff_err_t err;
    ff_terrain_t *terrain = ff_terrain_read_buffer (data, size, name, s_max_points (ctx), &err);
    ff_grid_t *grid = terrain ? ff_grid_new (&terrain, NULL, &err) : NULL;
    if (!grid) {
        ff_proto_error_t code = err.code == FF_ELIMIT ? FF_PROTO_TOO_LARGE : FF_PROTO_INTERNAL;
        ff_proto_fail (failure, code, "the store's copy of %s: %s", name, err.message);
        return NULL;
    }
    if (strcmp (ff_grid_terrain_id (grid), id) != 0) {
        ff_proto_fail (failure, FF_PROTO_INTERNAL, "the store's copy of %s hashes to %s", name,
                       ff_grid_terrain_id (grid));
        ff_grid_destroy (&grid);
    }
    return grid;
}

ff_grid_t *
worker_terrain_load (void *arg, const char *id, ff_proto_failure_t *failure)
{
    worker_context_t *ctx = arg;
    int64_t start = zclock_mono ();
    failure->message[0] = 0;
    uint8_t *data = NULL;
    size_t size = 0;
    ff_grid_t *grid = NULL;
    if (s_fetch (ctx, id, &data, &size, failure) == 0) {
        int64_t fetched = zclock_mono ();
        grid = s_build (ctx, id, data, size, failure);
        free (data);
        if (grid)
            worker_log (ctx, WORKER_LOG_NORMAL,
                        "terrain %s: %zu samples, fetched %.1f MB in %lld ms, "
                        "built a %.1f MB grid in %lld ms",
                        id, ff_grid_count (grid), worker_mb (size), (long long) (fetched - start),
                        worker_mb (ff_grid_memory (grid)), (long long) (zclock_mono () - fetched));
    }
    if (!grid)
        worker_log (ctx, failure->code == FF_PROTO_INTERNAL ? WORKER_LOG_QUIET : WORKER_LOG_NORMAL,
                    "terrain %s not loaded: %s: %s", id, ff_proto_error_name (failure->code),
                    failure->message);
    return grid;
}
