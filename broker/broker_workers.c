/*  broker_workers.c - worker connections, liveness, processes, routing. */
#include "broker_workers.h"

#include <stdlib.h>
#include <string.h>

typedef struct
{
    char id[FF_JOB_ID_MAX];
    char host[FF_JOB_ID_MAX], name[FF_JOB_ID_MAX]; //  "" when not reported
    int pid;                                       //  0 when not reported
    int threads;
    uint64_t cache_bytes, cache_limit, jobs_done;
    size_t connections, busy;
    size_t cached_count;
    char (*cached)[FF_TERRAIN_ID_HEX]; //  as reported, in order
    zhashx_t *holds;                   //  the same ids, to look up
} s_process_t;

struct _broker_worker_t
{
    char *key; //  the routing id in hex
    zframe_t *routing_id;
    int64_t expiry;
    broker_job_t *job;
    s_process_t *process; //  NULL until its first report
    void *idle_handle;    //  in the idle list, while idle
};

struct _broker_workers_t
{
    size_t max_connections;
    zhashx_t *connections; //  key -> broker_worker_t
    zhashx_t *processes;   //  worker id -> s_process_t
    zlistx_t *idle;        //  idle connections, idle longest first
    size_t busy;
    size_t unreported, unreported_busy;
    uint64_t unreported_done;
};

broker_workers_t *
broker_workers_new (size_t max_connections)
{
    broker_workers_t *self = calloc (1, sizeof *self);
    if (!self)
        return NULL;
    self->max_connections = max_connections;
    self->connections = zhashx_new ();
    self->processes = zhashx_new ();
    self->idle = zlistx_new ();
    if (!self->connections || !self->processes || !self->idle)
        broker_workers_destroy (&self);
    return self;
}

static void
s_process_free (s_process_t *process)
{
    zhashx_destroy (&process->holds);
    free (process->cached);
    free (process);
}

static void
s_worker_free (broker_worker_t *worker)
{
    zframe_destroy (&worker->routing_id);
    free (worker->key);
    free (worker);
}

void
broker_workers_destroy (broker_workers_t **self_p)
{
    if (self_p && *self_p) {
        broker_workers_t *self = *self_p;
        if (self->connections)
            for (broker_worker_t *w = zhashx_first (self->connections); w;
                 w = zhashx_next (self->connections))
                s_worker_free (w);
        if (self->processes)
            for (s_process_t *p = zhashx_first (self->processes); p;
                 p = zhashx_next (self->processes))
                s_process_free (p);
        zhashx_destroy (&self->connections);
        zhashx_destroy (&self->processes);
        zlistx_destroy (&self->idle);
        free (self);
        *self_p = NULL;
    }
}

//  The routing id as text, the key of the connection table. The caller
//  frees it; NULL when out of memory.
static char *
s_key_for (zframe_t *routing_id)
{
    return zframe_strhex (routing_id);
}

broker_worker_t *
broker_workers_lookup (broker_workers_t *self, zframe_t *routing_id)
{
    char *key = s_key_for (routing_id);
    broker_worker_t *worker = key ? zhashx_lookup (self->connections, key) : NULL;
    free (key);
    return worker;
}

broker_worker_t *
broker_workers_add (broker_workers_t *self, zframe_t *routing_id, int64_t expiry)
{
    if (zhashx_size (self->connections) >= self->max_connections)
        return NULL;
    broker_worker_t *worker = calloc (1, sizeof *worker);
    if (!worker)
        return NULL;
    worker->key = s_key_for (routing_id);
    worker->routing_id = zframe_dup (routing_id);
    worker->idle_handle = zlistx_add_end (self->idle, worker);
    if (!worker->key || !worker->routing_id || !worker->idle_handle
        || zhashx_insert (self->connections, worker->key, worker) != 0) {
        if (worker->idle_handle)
            zlistx_delete (self->idle, worker->idle_handle);
        s_worker_free (worker);
        return NULL;
    }
    worker->expiry = expiry;
    self->unreported++;
    return worker;
}

//  Take the connection out of its process's counts (freeing a process left
//  with no connection), or out of the unreported ones.
static void
s_detach (broker_workers_t *self, broker_worker_t *worker)
{
    s_process_t *process = worker->process;
    if (!process) {
        self->unreported--;
        self->unreported_busy -= worker->job ? 1 : 0;
        return;
    }
    process->connections--;
    process->busy -= worker->job ? 1 : 0;
    worker->process = NULL;
    if (process->connections == 0) {
        zhashx_delete (self->processes, process->id);
        s_process_free (process);
    }
}

broker_job_t *
broker_workers_remove (broker_workers_t *self, broker_worker_t **worker_p)
{
    broker_worker_t *worker = *worker_p;
    broker_job_t *job = worker->job;
    s_detach (self, worker);
    if (worker->idle_handle)
        zlistx_delete (self->idle, worker->idle_handle);
    if (job)
        self->busy--;
    zhashx_delete (self->connections, worker->key);
    s_worker_free (worker);
    *worker_p = NULL;
    return job;
}

void
broker_workers_refresh (broker_workers_t *self, broker_worker_t *worker, int64_t expiry)
{
    (void) self;
    worker->expiry = expiry;
}

size_t
broker_workers_purge (broker_workers_t *self, int64_t now, broker_workers_purge_fn *fn, void *arg)
{
    //  Collect first: a zhashx may not change while it is walked.
    zlistx_t *expired = zlistx_new ();
    if (!expired)
        return 0;
    for (broker_worker_t *w = zhashx_first (self->connections); w;
         w = zhashx_next (self->connections))
        if (w->expiry < now)
            zlistx_add_end (expired, w);
    size_t count = zlistx_size (expired);
    for (broker_worker_t *w = zlistx_first (expired); w; w = zlistx_next (expired)) {
        fn (arg, w->routing_id, w->job);
        broker_worker_t *gone = w;
        broker_workers_remove (self, &gone);
    }
    zlistx_destroy (&expired);
    return count;
}

//  A process's load: the share of its connections that are busy. A
//  connection that has not reported yet counts as a process of its own.
static double
s_load (const broker_worker_t *worker)
{
    const s_process_t *process = worker->process;
    if (!process || process->connections == 0)
        return 0;
    return (double) process->busy / (double) process->connections;
}

broker_worker_t *
broker_workers_choose (broker_workers_t *self, const char *terrain, bool *holds)
{
    broker_worker_t *best = NULL;
    double best_load = 0;
    *holds = false;
    for (broker_worker_t *w = zlistx_first (self->idle); w; w = zlistx_next (self->idle)) {
        if (terrain && *terrain && w->process && zhashx_lookup (w->process->holds, terrain)) {
            *holds = true;
            return w;
        }
        double load = s_load (w);
        if (!best || load < best_load) {
            best = w;
            best_load = load;
        }
    }
    return best;
}

void
broker_workers_assign (broker_workers_t *self, broker_worker_t *worker, broker_job_t *job)
{
    if (worker->idle_handle) {
        zlistx_delete (self->idle, worker->idle_handle);
        worker->idle_handle = NULL;
    }
    worker->job = job;
    self->busy++;
    if (worker->process)
        worker->process->busy++;
    else
        self->unreported_busy++;
}

void
broker_workers_release (broker_workers_t *self, broker_worker_t *worker)
{
    if (!worker->job)
        return;
    worker->job = NULL;
    self->busy--;
    if (worker->process) {
        worker->process->busy--;
        worker->process->jobs_done++;
    } else {
        self->unreported_busy--;
        self->unreported_done++;
    }
    worker->idle_handle = zlistx_add_end (self->idle, worker);
}

//  The process record for a worker id, made when new. NULL when out of memory.
static s_process_t *
s_process_require (broker_workers_t *self, const char *id)
{
    s_process_t *process = zhashx_lookup (self->processes, id);
    if (process)
        return process;
    process = calloc (1, sizeof *process);
    if (!process || !(process->holds = zhashx_new ())) {
        free (process);
        return NULL;
    }
    snprintf (process->id, sizeof process->id, "%s", id);
    zhashx_insert (self->processes, process->id, process);
    return process;
}

//  Replace what a process holds with what its report says.
static int
s_process_update (s_process_t *process, const ff_proto_worker_report_t *report)
{
    char (*cached)[FF_TERRAIN_ID_HEX] = NULL;
    if (report->cached_count) {
        cached = calloc (report->cached_count, sizeof *cached);
        if (!cached)
            return -1;
        memcpy (cached, report->cached, report->cached_count * sizeof *cached);
    }
    free (process->cached);
    process->cached = cached;
    process->cached_count = report->cached_count;
    zhashx_purge (process->holds);
    for (size_t i = 0; i < process->cached_count; i++)
        zhashx_update (process->holds, process->cached[i], process->cached[i]);
    snprintf (process->host, sizeof process->host, "%s", report->host);
    snprintf (process->name, sizeof process->name, "%s", report->name);
    process->pid = report->pid;
    process->threads = report->threads;
    process->cache_bytes = report->cache_bytes;
    process->cache_limit = report->cache_limit;
    return 0;
}

int
broker_workers_report (broker_workers_t *self, broker_worker_t *worker,
                       const ff_proto_worker_report_t *report)
{
    s_process_t *process = s_process_require (self, report->worker);
    if (!process)
        return -1;
    if (worker->process != process) {
        //  Attach before detaching, so a process that only changes its
        //  connection's record is not freed in between.
        process->connections++;
        process->busy += worker->job ? 1 : 0;
        s_detach (self, worker);
        worker->process = process;
    }
    return s_process_update (process, report);
}

void
broker_worker_describe (const broker_worker_t *worker, char *out, size_t size)
{
    const s_process_t *p = worker->process;
    if (!p) {
        snprintf (out, size, "connection %.40s (not reported yet: an older worker, or new)",
                  worker->key);
        return;
    }
    char pid[24] = "?";
    if (p->pid > 0)
        snprintf (pid, sizeof pid, "%d", p->pid);
    snprintf (out, size, "%s (name %s, host %s, pid %s)", p->id, p->name[0] ? p->name : "-",
              p->host[0] ? p->host : "?", pid);
}

zframe_t *
broker_worker_routing_id (const broker_worker_t *worker)
{
    return worker->routing_id;
}

int64_t
broker_worker_expiry (const broker_worker_t *worker)
{
    return worker->expiry;
}

broker_job_t *
broker_worker_job (const broker_worker_t *worker)
{
    return worker->job;
}

size_t
broker_workers_count (broker_workers_t *self)
{
    return zhashx_size (self->connections);
}

size_t
broker_workers_busy (broker_workers_t *self)
{
    return self->busy;
}

broker_worker_t *
broker_workers_first (broker_workers_t *self)
{
    return zhashx_first (self->connections);
}

broker_worker_t *
broker_workers_next (broker_workers_t *self)
{
    return zhashx_next (self->connections);
}

size_t
broker_workers_each_process (broker_workers_t *self, broker_workers_process_fn *fn, void *arg)
{
    size_t count = 0;
    for (s_process_t *p = zhashx_first (self->processes); p; p = zhashx_next (self->processes)) {
        broker_process_info_t info = {
            .worker = p->id,
            .host = p->host,
            .name = p->name,
            .pid = p->pid,
            .threads = p->threads,
            .connections = p->connections,
            .busy = p->busy,
            .jobs_done = p->jobs_done,
            .cache_bytes = p->cache_bytes,
            .cache_limit = p->cache_limit,
            .cached_count = p->cached_count,
            .cached = (const char (*)[FF_TERRAIN_ID_HEX]) p->cached,
        };
        fn (&info, arg);
        count++;
    }
    if (self->unreported) {
        //  A worker process opens one connection per thread (PROTOCOL.md
        //  §1), so until they report, each connection stands for a thread.
        broker_process_info_t info = {
            .worker = "",
            .host = "",
            .name = "",
            .threads = (int) self->unreported,
            .connections = self->unreported,
            .busy = self->unreported_busy,
            .jobs_done = self->unreported_done,
        };
        fn (&info, arg);
        count++;
    }
    return count;
}

size_t
broker_workers_processes (broker_workers_t *self)
{
    return zhashx_size (self->processes) + (self->unreported ? 1 : 0);
}
