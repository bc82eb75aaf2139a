/*  worker_context.h - what every thread of one worker process shares.

    The context is made by worker_new before any thread starts and freed by
    worker_destroy after every thread has stopped; in between its fields are
    read-only except `stopping` (atomic), the stop signal's pipe (written
    once, by worker_destroy) and the cache (which locks itself).
*/
#ifndef WORKER_CONTEXT_H_INCLUDED
#define WORKER_CONTEXT_H_INCLUDED

#include "ff_proto.h"
#include "worker.h"
#include "worker_cache.h"

#include <stdatomic.h>

#define WORKER_ID_HEX 33 //  16 random bytes as hex, and the terminator

typedef struct
{
    worker_config_t config; //  config.endpoint points at `endpoint`
    char endpoint[WORKER_ENDPOINT_MAX];
    char id[WORKER_ID_HEX];
    ff_proto_limits_t limits;
    worker_cache_t *cache;
    atomic_bool stopping; //  set first by worker_destroy: long waits give up on it
    int stop_signal[2];   //  a pipe, readable once the connections have been told to stop
} worker_context_t;

//  Print "footfall-worker: " + the message to stderr when the context's log
//  level is at least `level`.
void worker_log (const worker_context_t *ctx, worker_log_level_t level, const char *format, ...)
    __attribute__ ((format (printf, 3, 4)));

//  Bytes as megabytes (2^20) for messages.
static inline double
worker_mb (size_t bytes)
{
    return (double) bytes / (1024.0 * 1024.0);
}

#endif
