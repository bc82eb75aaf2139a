/*  worker_job.c - walks and query batches, from body to body. */
#include "worker_job.h"

#include "ff_rig.h"

#include <czmq.h>

//  A job's outcome while it runs: ok, or the failure to answer with.
typedef struct
{
    char job[FF_JOB_ID_MAX];
    ff_proto_failure_t failure; //  code FF_PROTO_OK while all is well
    int64_t start;
} s_job_t;

//  An engine or codec error, with the part of the request it concerns.
static int
s_fail_err (s_job_t *self, const ff_err_t *err, const char *part)
{
    return ff_proto_fail (&self->failure, ff_proto_error_from_status (err->code), "%s%s", part,
                          err->message);
}

static size_t
s_reply_limit (const worker_context_t *ctx)
{
    return ctx->limits.max_message;
}

//  An error body, replacing whatever *reply held.
static void
s_error_body (const worker_context_t *ctx, const char *job, const ff_proto_failure_t *failure,
              ff_buf_t *reply)
{
    ff_buf_free (reply);
    ff_buf_init (reply, s_reply_limit (ctx));
    ff_proto_error_encode (job, failure->code, failure->message, reply);
}

void
worker_job_refuse (const worker_context_t *ctx, const void *body, size_t size,
                   ff_proto_error_t code, const char *message, ff_buf_t *reply)
{
    char job[FF_JOB_ID_MAX];
    ff_proto_peek_job (body, size, job);
    ff_proto_failure_t failure = {.code = code};
    snprintf (failure.message, sizeof failure.message, "%s", message);
    ff_buf_init (reply, s_reply_limit (ctx));
    s_error_body (ctx, job, &failure, reply);
}

//  The last word on a job: the error body when it failed, and the log line.
static void
s_finish (const worker_context_t *ctx, s_job_t *self, const char *service, ff_buf_t *reply)
{
    int64_t ms = zclock_mono () - self->start;
    if (self->failure.code == FF_PROTO_OK && reply->failed)
        ff_proto_fail (&self->failure, FF_PROTO_TOO_LARGE,
                       "the reply is more than the %zu-byte frame limit", s_reply_limit (ctx));
    if (self->failure.code == FF_PROTO_OK) {
        worker_log (ctx, WORKER_LOG_VERBOSE, "job %s: %s: ok, %zu bytes in %lld ms", self->job,
                    service, reply->length, (long long) ms);
        return;
    }
    s_error_body (ctx, self->job, &self->failure, reply);
    worker_log (ctx, WORKER_LOG_VERBOSE, "job %s: %s: %s: %s (%lld ms)",
                self->job[0] ? self->job : "(none)", service,
                ff_proto_error_name (self->failure.code), self->failure.message, (long long) ms);
}

//  -------------------------------------------------------------------------
//  footfall.walk: parse the rig, generate, write, exactly as `footfall walk`

static int
s_walk_output (s_job_t *self, const ff_proto_walk_request_t *request, const ff_grid_t *grid,
               ff_buf_t *output, int *warnings)
{
    ff_err_t err;
    ff_rig_t *rig = calloc (1, sizeof *rig);
    if (!rig)
        return ff_proto_fail (&self->failure, FF_PROTO_INTERNAL, "out of memory for the rig");
    int rc = -1;
    ff_walk_t *walk = NULL;
    if (ff_rig_parse (rig, request->rig, request->rig_length, "rig", &err))
        ff_proto_fail (&self->failure, FF_PROTO_BAD_REQUEST, "%s", err.message);
    else if (!(walk = ff_walk_generate (grid, rig, &request->params, &err)))
        s_fail_err (self, &err, "params: ");
    else if (ff_walk_write (walk, request->format, grid, output, &err))
        s_fail_err (self, &err, "output: ");
    else {
        *warnings = walk->warning_count;
        rc = 0;
    }
    ff_walk_destroy (&walk);
    free (rig);
    return rc;
}

static void
s_walk (worker_context_t *ctx, s_job_t *self, const void *body, size_t size, ff_buf_t *reply)
{
    ff_proto_walk_request_t request;
    ff_err_t err;
    if (ff_proto_walk_request_decode (&request, body, size, &ctx->limits, &err)) {
        memcpy (self->job, request.job, sizeof self->job); //  kept when it was valid
        ff_proto_fail (&self->failure, ff_proto_decode_error_code (&err), "%s", err.message);
        return;
    }
    memcpy (self->job, request.job, sizeof self->job);
    ff_buf_t output;
    ff_buf_init (&output, ctx->limits.max_output ? ctx->limits.max_output : s_reply_limit (ctx));
    int warnings = 0;
    const ff_grid_t *grid = worker_cache_acquire (ctx->cache, request.terrain, &self->failure);
    if (grid && s_walk_output (self, &request, grid, &output, &warnings) == 0) {
        ff_proto_walk_reply_t answer = {.ok = true,
                                        .output = output.data,
                                        .output_length = output.length,
                                        .warnings = warnings};
        memcpy (answer.job, request.job, sizeof answer.job);
        if (ff_proto_walk_reply_encode (&answer, reply) && !reply->failed)
            ff_proto_fail (&self->failure, FF_PROTO_INTERNAL,
                           "the walk's reply could not be encoded");
    }
    worker_cache_release (ctx->cache, grid);
    ff_buf_free (&output);
    ff_proto_walk_request_free (&request);
}

//  -------------------------------------------------------------------------
//  footfall.query: one answer per query; a query's failure is its answer

static void
s_answer (const ff_grid_t *grid, const ff_query_t *query, ff_proto_answer_t *answer)
{
    ff_err_t err;
    answer->ok = ff_query_run (grid, query, &answer->hit, &err) == 0;
    if (!answer->ok) {
        answer->failure.code = ff_proto_error_from_status (err.code);
        memcpy (answer->failure.message, err.message, sizeof answer->failure.message);
    }
}

static void
s_query (worker_context_t *ctx, s_job_t *self, const void *body, size_t size, ff_buf_t *reply)
{
    ff_proto_query_request_t request;
    ff_err_t err;
    if (ff_proto_query_request_decode (&request, body, size, &ctx->limits, &err)) {
        memcpy (self->job, request.job, sizeof self->job); //  kept when it was valid
        ff_proto_fail (&self->failure, ff_proto_decode_error_code (&err), "%s", err.message);
        return;
    }
    memcpy (self->job, request.job, sizeof self->job);
    ff_proto_query_reply_t answer = {.ok = true, .count = request.count};
    memcpy (answer.job, request.job, sizeof answer.job);
    const ff_grid_t *grid = worker_cache_acquire (ctx->cache, request.terrain, &self->failure);
    if (grid && !(answer.answers = calloc (request.count + 1, sizeof *answer.answers)))
        ff_proto_fail (&self->failure, FF_PROTO_INTERNAL, "out of memory for %zu answers",
                       request.count);
    if (grid && answer.answers) {
        for (size_t i = 0; i < request.count; i++)
            s_answer (grid, &request.queries[i], &answer.answers[i]);
        if (ff_proto_query_reply_encode (&answer, reply) && !reply->failed)
            ff_proto_fail (&self->failure, FF_PROTO_INTERNAL, "the answers could not be encoded");
    }
    worker_cache_release (ctx->cache, grid);
    free (answer.answers);
    ff_proto_query_request_free (&request);
}

//  -------------------------------------------------------------------------

static bool
s_is (const void *service, size_t size, const char *name)
{
    return size == strlen (name) && memcmp (service, name, size) == 0;
}

//  A service name for messages: printable ASCII only, bounded.
static void
s_printable (const void *service, size_t size, char *text, size_t capacity)
{
    const unsigned char *bytes = service;
    size_t n = 0;
    for (size_t i = 0; i < size && n + 1 < capacity; i++)
        text[n++] = bytes[i] >= 0x20 && bytes[i] < 0x7f && bytes[i] != '"' ? (char) bytes[i] : '?';
    text[n] = 0;
}

void
worker_job_run (worker_context_t *ctx, const void *service, size_t service_size, const void *body,
                size_t size, ff_buf_t *reply)
{
    s_job_t self = {.start = zclock_mono ()};
    ff_buf_init (reply, s_reply_limit (ctx));
    char name[68];
    s_printable (service, service_size, name, sizeof name);
    if (ctx->config.log_level >= WORKER_LOG_VERBOSE) {
        //  Before the work, so that a job this process never finishes (it
        //  crashed, or was killed) is still seen to have run: the tests count
        //  executions at the source from these lines (tests/fault/README.md).
        char job[FF_JOB_ID_MAX];
        ff_proto_peek_job (body, size, job);
        worker_log (ctx, WORKER_LOG_VERBOSE, "job %s: %s: running", job[0] ? job : "(none)",
                    name);
    }
    if (s_is (service, service_size, FF_SERVICE_WALK))
        s_walk (ctx, &self, body, size, reply);
    else if (s_is (service, service_size, FF_SERVICE_QUERY))
        s_query (ctx, &self, body, size, reply);
    else {
        ff_proto_peek_job (body, size, self.job);
        ff_proto_fail (&self.failure, FF_PROTO_UNKNOWN_SERVICE,
                       "unknown service \"%s\": a worker serves " FF_SERVICE_WALK
                       " and " FF_SERVICE_QUERY,
                       name);
    }
    s_finish (ctx, &self, name, reply);
}

void
worker_job_report (worker_context_t *ctx, ff_buf_t *report)
{
    ff_proto_worker_report_t self = {.threads = ctx->config.threads,
                                     .cache_limit = worker_cache_limit (ctx->cache)};
    snprintf (self.worker, sizeof self.worker, "%s", ctx->id);
    snprintf (self.host, sizeof self.host, "%s", ctx->host);
    snprintf (self.name, sizeof self.name, "%s", ctx->name);
    self.pid = ctx->pid;
    size_t most = ctx->limits.max_cached ? ctx->limits.max_cached : SIZE_MAX;
    if (worker_cache_held (ctx->cache, most, &self.cached, &self.cached_count, &self.cache_bytes))
        self.cached_count = 0; //  out of memory: the report says less, the job still answers
    ff_buf_init (report, s_reply_limit (ctx));
    ff_proto_worker_report_encode (&self, report);
    free (self.cached);
}
