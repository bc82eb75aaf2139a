/*  broker_jobs.h - the jobs: by id, their waiters, fair queues across
    clients, the results cache, and the bounds on all of them.

    A job is one request for a worker (footfall.walk or footfall.query),
    named by the job id its client chose. The table holds every job queued
    or running; a request whose id is already there joins the job (it runs
    once, and every request waiting on it gets the one reply). When a job
    finishes well its reply goes to the results cache (bounded by bytes,
    least recently used out first), so a retry of a job just done is
    answered without running it again. A request with a known id but
    another body (another hash) is a conflict.

    Queues are per client (the fairness key: the body's "client", else the
    connection), served round-robin, so one client's ten thousand jobs do
    not starve another's one. A job taken back from a dead worker goes to
    the head of its client's queue, and that client is served next.

    Everything is bounded: jobs queued in all, jobs queued or running per
    client, bytes of request bodies held, requests waiting on one job, bytes
    of cached results. Past a bound, submit says BUSY at once.

    The module knows nothing of sockets or workers: the broker asks it for
    the next job to run and tells it how jobs end.
*/
#ifndef BROKER_JOBS_H_INCLUDED
#define BROKER_JOBS_H_INCLUDED

#include <czmq.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

//  The longest fairness key, with its terminator: a client name, or "@" and
//  a connection's routing id in hex (hashed first when it is long).
#define BROKER_CLIENT_KEY_MAX 80

typedef struct _broker_jobs_t broker_jobs_t;
typedef struct _broker_job_t broker_job_t;

typedef struct
{
    size_t max_queue;         //  jobs queued, in all
    size_t max_per_client;    //  jobs queued or running, for one client
    uint64_t max_queue_bytes; //  bytes of request bodies held (queued and running)
    size_t max_waiters;       //  requests waiting on one job
    uint64_t max_results;     //  bytes of the results cache
} broker_jobs_config_t;

//  The defaults: PROTOCOL.md's 10,000 queued and 2,000 per client, 1 GiB of
//  bodies, 64 waiters a job, 64 MiB of results.
broker_jobs_config_t broker_jobs_config_default (void);

//  One request, as the broker read it from a valid body.
typedef struct
{
    const char *id;      //  the job id
    const char *client;  //  the fairness key, shorter than BROKER_CLIENT_KEY_MAX
    const char *terrain; //  the terrain's id (for routing)
    const char *service; //  footfall.walk or footfall.query
    uint8_t hash[32];    //  of the service name and the body: tells retries from conflicts
} broker_request_t;

typedef enum
{
    BROKER_SUBMIT_QUEUED,   //  a new job, queued; the body was taken
    BROKER_SUBMIT_JOINED,   //  the request joined the job queued or running with its id
    BROKER_SUBMIT_CACHED,   //  the job has just finished: *reply_p is its reply, lent
    BROKER_SUBMIT_CONFLICT, //  the id names another request
    BROKER_SUBMIT_BUSY      //  a bound was reached; why names it
} broker_submit_t;

//  A new job table. NULL when out of memory.
broker_jobs_t *broker_jobs_new (const broker_jobs_config_t *config);

//  Free every job, queue and cached result, null the pointer. Safe on NULL
//  and twice.
void broker_jobs_destroy (broker_jobs_t **self_p);

//  Submit a request from the connection `waiter` (a routing id, copied when
//  the request joins or makes a job). body_p is taken (and nulled) only when
//  the answer is QUEUED; *reply_p is set only for CACHED: the cached reply
//  itself, lent until the next call on the table (send it with zmq_msg_copy,
//  which shares its bytes: a retry costs no copy of a large reply). why
//  (why_size bytes) names the bound for BUSY.
broker_submit_t broker_jobs_submit (broker_jobs_t *self, const broker_request_t *request,
                                    zframe_t *waiter, zframe_t **body_p, zmq_msg_t **reply_p,
                                    char *why, size_t why_size);

//  The next job to run, fairly: the head of the queue of the next client in
//  the round. It is running from now on, with a new serial (the address its
//  worker must answer with). NULL when nothing is queued.
broker_job_t *broker_jobs_next (broker_jobs_t *self);

//  Put a running job back at the head of its client's queue (its worker
//  died), and serve that client next. Counted as requeued.
void broker_jobs_requeue (broker_jobs_t *self, broker_job_t *job);

//  A running job's worker answered: cache a copy of the reply when ok, count
//  it done (ok) or failed, free the job and null the pointer. The caller has
//  sent the reply to every waiter first.
void broker_jobs_finish (broker_jobs_t *self, broker_job_t **job_p, zframe_t *reply, bool ok);

//  The same, keeping the reply itself (NULL: nothing is cached): its
//  content moves into the cache, and *reply is left empty for the caller to
//  close.
void broker_jobs_finish_taking (broker_jobs_t *self, broker_job_t **job_p, zmq_msg_t *reply,
                                bool ok);

//  A job (queued or running) that will never run: the caller has answered
//  its waiters with an error. Counted failed; freed, the pointer nulled.
//  A queued job is unlinked from its queue.
void broker_jobs_abandon (broker_jobs_t *self, broker_job_t **job_p);

//  A job's parts, valid while the job lives.
const char *broker_job_id (const broker_job_t *job);
const char *broker_job_service (const broker_job_t *job);
const char *broker_job_terrain (const broker_job_t *job);
const char *broker_job_client (const broker_job_t *job);
zframe_t *broker_job_body (const broker_job_t *job);
uint64_t broker_job_serial (const broker_job_t *job);
//  How many times the job was requeued (its worker died under it).
unsigned broker_job_requeues (const broker_job_t *job);
size_t broker_job_waiters (const broker_job_t *job);
zframe_t *broker_job_waiter (const broker_job_t *job, size_t index);

typedef struct
{
    size_t queued, running;
    uint64_t done, failed, requeued, rejected_busy;
    size_t results; //  replies in the results cache
    uint64_t results_bytes;
    uint64_t body_bytes; //  bytes of request bodies held
} broker_jobs_stats_t;

void broker_jobs_stats (broker_jobs_t *self, broker_jobs_stats_t *stats);

//  Call fn for every client with work queued or running.
typedef void (broker_jobs_client_fn) (const char *client, size_t queued, size_t running, void *arg);
void broker_jobs_each_client (broker_jobs_t *self, broker_jobs_client_fn *fn, void *arg);

//  How many clients have work queued or running.
size_t broker_jobs_clients (broker_jobs_t *self);

#endif
