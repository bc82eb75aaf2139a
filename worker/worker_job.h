/*  worker_job.h - one job: a request body in, a reply body out.

    The transport-free heart of the worker: decode the client's body through
    the codec, run it on the engine over a grid from the cache, encode the
    reply. Every failure is a reply too (PROTOCOL.md §3: a code and a message
    naming the field or the limit), so a job is never dropped and nothing a
    client sends can crash the process.
*/
#ifndef WORKER_JOB_H_INCLUDED
#define WORKER_JOB_H_INCLUDED

#include "worker_context.h"

//  Answer the body sent to `service` (footfall.walk or footfall.query; the
//  service frame's bytes, not NUL-terminated) into *reply, which is
//  initialised here: the caller frees it. Always leaves a body to send.
void worker_job_run (worker_context_t *ctx, const void *service, size_t service_size,
                     const void *body, size_t size, ff_buf_t *reply);

//  An error reply to `body` (its job id when it has a readable one) into
//  *reply, initialised here.
void worker_job_refuse (const worker_context_t *ctx, const void *body, size_t size,
                        ff_proto_error_t code, const char *message, ff_buf_t *reply);

//  The worker report (PROTOCOL.md §4.4) for the frame after a FINAL's body,
//  into *report, initialised here.
void worker_job_report (worker_context_t *ctx, ff_buf_t *report);

#endif
