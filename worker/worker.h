/*  worker.h - footfall-worker: the farm's hands, as an object a test can run.

    A worker is one process's share of the farm: `threads` connections to the
    broker (MDP/0.2 workers, PROTOCOL.md §1), each taking one job at a time,
    over one cache of built grids that all of them share. A job names its
    terrain by content id; a terrain the process lacks is fetched from the
    broker's store, checked against its id and built once, however many jobs
    ask for it at the same moment.

    Each connection is two threads: one that runs the jobs as they arrive
    and sends their replies, and a watch thread that, while a job runs,
    heartbeats, watches the broker's liveness and answers the pipe, so a long
    fetch or walk never makes the broker think the worker is dead
    (worker_slot.h). worker_new returns with every thread running;
    worker_destroy says DISCONNECT on every connection, waits for the running
    jobs and frees it all.
*/
#ifndef WORKER_H_INCLUDED
#define WORKER_H_INCLUDED

#include "ff_error.h"

#include <stdbool.h>
#include <stddef.h>

typedef struct worker worker_t;

//  How chatty the log (stderr) is.
typedef enum
{
    WORKER_LOG_QUIET,   //  warnings and errors only
    WORKER_LOG_NORMAL,  //  also start, stop, connections, builds, evictions
    WORKER_LOG_VERBOSE, //  also every job and every discarded result
} worker_log_level_t;

typedef struct
{
    const char *endpoint;   //  the broker, e.g. tcp://127.0.0.1:5555 (copied)
    int threads;            //  connections (one job each at a time); 0: the cores
    size_t cache_limit;     //  bytes of built grids the cache may hold
    int heartbeat_ms;       //  heartbeat interval: must agree with the broker's
    int liveness;           //  a broker silent this many intervals is gone
    int fetch_timeout_ms;   //  the most one terrain chunk may take to arrive
    size_t max_points;      //  samples in a fetched terrain (0: the engine's limit)
    size_t max_steps;       //  steps in one walk job (0: the protocol's limit)
    size_t max_queries;     //  queries in one batch (0: the protocol's limit)
    bool curve;             //  CURVE on every connection to the broker (docs/security.md)
    const char *cert;       //  with curve: this worker's certificate (with its secret key)
    const char *server_key; //  with curve: the broker's public certificate
    const char *name;       //  --name: reported beside host and pid; NULL: none (copied)
    worker_log_level_t log_level;
} worker_config_t;

//  Bounds on the configuration (worker_new refuses anything outside them).
#define WORKER_MAX_THREADS 256
#define WORKER_MIN_HEARTBEAT_MS 10
#define WORKER_MAX_HEARTBEAT_MS 3600000
#define WORKER_MAX_LIVENESS 100
#define WORKER_ENDPOINT_MAX 256
#define WORKER_MAX_QUERIES 10000000

//  The defaults: tcp://127.0.0.1:5555, the cores, 1024 MB, the protocol's
//  heartbeat (2,500 ms x 3), 30 s a chunk, normal logging.
#define WORKER_DEFAULT_CACHE_MB 1024
worker_config_t worker_config_default (void);

//  Start a worker: every connection's threads are running when it returns,
//  each connecting to the broker in the background (ZeroMQ retries on its
//  own until the broker is there). NULL with err naming the option when the
//  configuration is out of bounds or the endpoint is malformed.
worker_t *worker_new (const worker_config_t *config, ff_err_t *err);

//  Stop: DISCONNECT on every connection first (so the broker requeues at
//  once what was running here), then wait for the running jobs, whose
//  results are dropped, and free everything. Safe on NULL and twice.
void worker_destroy (worker_t **self_p);

//  footfall-worker's help page: its options, their bounds and defaults.
const char *worker_help (void);

//  The process's id (32 random hex digits, made once per worker), as every
//  report to the broker carries it.
const char *worker_id (const worker_t *self);

//  The connections it runs (the configuration's, with 0 resolved).
int worker_threads (const worker_t *self);

#endif
