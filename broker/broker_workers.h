/*  broker_workers.h - worker connections, their liveness, the worker
    processes behind them, and the choice of a worker for a job.

    A worker connection is one DEALER that sent READY, known by the routing
    id the broker's ROUTER gave it. It takes one job at a time. Every
    message from it pushes its expiry forward (heartbeat x liveness); a
    connection past its expiry is purged, all of them at every tick.

    A worker process is what the `worker` id of the reports names: all the
    connections of one footfall-worker, which share one grid cache. Its last
    report says which terrains' grids it holds, and that is what routing
    uses: a job goes to an idle connection whose process holds its terrain
    (a hit), otherwise to an idle connection of the least loaded process
    (busy connections over connections; a miss). Among equals, the one idle
    longest goes first.

    The module holds the jobs its connections run but never frees them:
    whoever removes a connection gets its job back, to requeue.
*/
#ifndef BROKER_WORKERS_H_INCLUDED
#define BROKER_WORKERS_H_INCLUDED

#include "broker_jobs.h"
#include "ff_proto.h"

#include <czmq.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

typedef struct _broker_workers_t broker_workers_t;
typedef struct _broker_worker_t broker_worker_t;

//  A new, empty set that admits at most max_connections connections.
//  NULL when out of memory.
broker_workers_t *broker_workers_new (size_t max_connections);

//  Free every connection and process record (not their jobs), null the
//  pointer. Safe on NULL and twice.
void broker_workers_destroy (broker_workers_t **self_p);

//  The connection with this routing id, or NULL when there is none.
broker_worker_t *broker_workers_lookup (broker_workers_t *self, zframe_t *routing_id);

//  Register a new connection (it sent READY), idle, alive until expiry.
//  The routing id is copied. NULL when the set is full or out of memory.
broker_worker_t *broker_workers_add (broker_workers_t *self, zframe_t *routing_id, int64_t expiry);

//  Forget a connection, null the pointer, and return the job it was
//  running (NULL when it was idle): the caller requeues or ends it.
broker_job_t *broker_workers_remove (broker_workers_t *self, broker_worker_t **worker_p);

//  The connection was heard from: alive until expiry.
void broker_workers_refresh (broker_workers_t *self, broker_worker_t *worker, int64_t expiry);

//  For each connection whose expiry is before now (every one, not only the
//  oldest), call fn with its routing id and its job (NULL when idle), then
//  forget it. Returns how many were purged.
typedef void (broker_workers_purge_fn) (void *arg, zframe_t *routing_id, broker_job_t *job);
size_t broker_workers_purge (broker_workers_t *self, int64_t now, broker_workers_purge_fn *fn,
                             void *arg);

//  The idle connection to run a job on terrain (may be NULL or ""): one
//  whose process holds the terrain (*holds true), else one of the least
//  loaded process (*holds false). NULL when no connection is idle.
broker_worker_t *broker_workers_choose (broker_workers_t *self, const char *terrain, bool *holds);

//  The connection runs job from now on (it must be idle).
void broker_workers_assign (broker_workers_t *self, broker_worker_t *worker, broker_job_t *job);

//  The connection's job is over: it is idle again (last in the idle order)
//  and its process counts one more job done.
void broker_workers_release (broker_workers_t *self, broker_worker_t *worker);

//  Take a report from the connection: it belongs to the process the report
//  names (moving it when it named another before), and that process's
//  threads, cache use and cached terrains become the report's.
//  -1 when out of memory (the report is then ignored).
int broker_workers_report (broker_workers_t *self, broker_worker_t *worker,
                           const ff_proto_worker_report_t *report);

//  Who a connection belongs to, for a log line: "ID (name N, host H, pid
//  P)" from its process's last report ("-" and "?" for what an older worker
//  does not report), or "connection HEX (not reported yet ...)".
#define BROKER_WORKER_DESCRIPTION_MAX 256
void broker_worker_describe (const broker_worker_t *worker, char *out, size_t size);

//  A connection's routing id and job (NULL when idle).
zframe_t *broker_worker_routing_id (const broker_worker_t *worker);
//  When the connection expires unless it is heard from (zclock_mono ms).
int64_t broker_worker_expiry (const broker_worker_t *worker);
broker_job_t *broker_worker_job (const broker_worker_t *worker);

//  Connections in all, and those running a job.
size_t broker_workers_count (broker_workers_t *self);
size_t broker_workers_busy (broker_workers_t *self);

//  Iterate over every connection (no adding or removing meanwhile).
broker_worker_t *broker_workers_first (broker_workers_t *self);
broker_worker_t *broker_workers_next (broker_workers_t *self);

//  What footfall.status shows of a worker process. Connections that have
//  not sent a report yet are shown together as one process named "", with
//  a thread for each (a worker opens one connection per thread).
typedef struct
{
    const char *worker;
    const char *host, *name; //  "" when not reported
    int pid;                 //  0 when not reported
    int threads;
    size_t connections, busy;
    uint64_t jobs_done, cache_bytes, cache_limit;
    size_t cached_count;
    const char (*cached)[FF_TERRAIN_ID_HEX];
} broker_process_info_t;

typedef void (broker_workers_process_fn) (const broker_process_info_t *info, void *arg);

//  Call fn for every worker process; returns how many there were.
size_t broker_workers_each_process (broker_workers_t *self, broker_workers_process_fn *fn,
                                    void *arg);

//  How many entries broker_workers_each_process will report.
size_t broker_workers_processes (broker_workers_t *self);

#endif
