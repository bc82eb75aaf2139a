/*  worker_context.h - what every thread of one worker process shares.

    The context is made by worker_new before any thread starts and freed by
    worker_destroy after every thread has stopped; in between its fields are
    read-only except `stopping` (atomic), the stop signal's pipe (written
    once, by worker_destroy) and the cache (which locks itself).
*/
#ifndef WORKER_CONTEXT_H_INCLUDED
#define WORKER_CONTEXT_H_INCLUDED

#include "ff_client.h"
#include "ff_proto.h"
#include "worker.h"
#include "worker_cache.h"

#include <czmq.h>
#include <stdatomic.h>

#define WORKER_ID_HEX 33 //  16 random bytes as hex, and the terminator

typedef struct
{
    worker_config_t config; //  config.endpoint points at `endpoint`
    char endpoint[WORKER_ENDPOINT_MAX];
    char id[WORKER_ID_HEX];
    char host[FF_JOB_ID_MAX]; //  the host name, made an id (reported)
    char name[FF_JOB_ID_MAX]; //  --name, or "" (config.name points here)
    int pid;
    ff_proto_limits_t limits;
    bool curve; //  every socket to the broker is a CURVE client with these keys
    ff_curve_cert_t cert;
    char server_key[FF_CURVE_KEY_TXT];
    worker_cache_t *cache;
    atomic_bool stopping; //  set first by worker_destroy: long waits give up on it
    int stop_signal[2];   //  a pipe, readable once the connections have been told to stop
} worker_context_t;

//  Print "footfall-worker: " + the message to stderr when the context's log
//  level is at least `level`.
void worker_log (const worker_context_t *ctx, worker_log_level_t level, const char *format, ...)
    __attribute__ ((format (printf, 3, 4)));

//  A new DEALER to the broker made a CURVE client when the worker runs with
//  --curve (before it connects).
static inline void
worker_curve_apply (const worker_context_t *ctx, zsock_t *socket)
{
    if (ctx->curve)
        ff_curve_client_apply (socket, &ctx->cert, ctx->server_key);
}

//  Bytes as megabytes (2^20) for messages.
static inline double
worker_mb (size_t bytes)
{
    return (double) bytes / (1024.0 * 1024.0);
}

#endif
