/*  broker_jobs.c - jobs by id, waiters, fair queues, the results cache. */
#include "broker_jobs.h"

#include "ff_proto.h"

#include <stdlib.h>
#include <string.h>

//  What a cached result costs beyond its reply's bytes (the record, the
//  hash table's entry), so that a flood of tiny replies is bounded too.
#define S_RESULT_OVERHEAD 256

#define S_SERVICE_MAX 32

typedef struct _s_client_t s_client_t;

typedef enum
{
    S_QUEUED,
    S_RUNNING
} s_state_t;

struct _broker_job_t
{
    char id[FF_JOB_ID_MAX];
    char service[S_SERVICE_MAX];
    char terrain[FF_TERRAIN_ID_HEX];
    uint8_t hash[32];
    zframe_t *body;
    zframe_t **waiters;
    size_t waiter_count, waiter_capacity;
    s_state_t state;
    uint64_t serial;
    unsigned requeues; //  times its worker died under it
    s_client_t *client;
    broker_job_t *prev, *next; //  in the client's queue, while queued
};

struct _s_client_t
{
    char key[BROKER_CLIENT_KEY_MAX];
    broker_job_t *head, *tail; //  queued jobs, oldest first
    size_t queued, running;
    bool in_round;
    s_client_t *prev, *next; //  in the round, while it has queued jobs
};

typedef struct _s_result_t s_result_t;
struct _s_result_t
{
    char id[FF_JOB_ID_MAX];
    uint8_t hash[32];
    zmq_msg_t reply; //  may share its bytes with the FINAL it came in
    uint64_t bytes;
    s_result_t *newer, *older;
};

struct _broker_jobs_t
{
    broker_jobs_config_t config;
    zhashx_t *jobs;    //  id -> broker_job_t, queued or running
    zhashx_t *clients; //  key -> s_client_t, with work queued or running
    s_client_t *round_head, *round_tail;
    zhashx_t *results; //  id -> s_result_t
    s_result_t *newest, *oldest;
    uint64_t results_bytes;
    uint64_t body_bytes;
    uint64_t serial;
    broker_jobs_stats_t stats;
};

broker_jobs_config_t
broker_jobs_config_default (void)
{
    broker_jobs_config_t config = {
        .max_queue = 10000,
        .max_per_client = 2000,
        .max_queue_bytes = (uint64_t) 1 << 30,
        .max_waiters = 64,
        .max_results = (uint64_t) 64 << 20,
    };
    return config;
}

broker_jobs_t *
broker_jobs_new (const broker_jobs_config_t *config)
{
    broker_jobs_t *self = calloc (1, sizeof *self);
    if (!self)
        return NULL;
    self->config = *config;
    self->jobs = zhashx_new ();
    self->clients = zhashx_new ();
    self->results = zhashx_new ();
    if (!self->jobs || !self->clients || !self->results)
        broker_jobs_destroy (&self);
    return self;
}

static void
s_job_free (broker_job_t *job)
{
    for (size_t i = 0; i < job->waiter_count; i++)
        zframe_destroy (&job->waiters[i]);
    free (job->waiters);
    zframe_destroy (&job->body);
    free (job);
}

void
broker_jobs_destroy (broker_jobs_t **self_p)
{
    if (self_p && *self_p) {
        broker_jobs_t *self = *self_p;
        if (self->jobs)
            for (broker_job_t *job = zhashx_first (self->jobs); job; job = zhashx_next (self->jobs))
                s_job_free (job);
        if (self->clients)
            for (s_client_t *c = zhashx_first (self->clients); c; c = zhashx_next (self->clients))
                free (c);
        for (s_result_t *result = self->newest, *older; result; result = older) {
            older = result->older;
            zmq_msg_close (&result->reply);
            free (result);
        }
        zhashx_destroy (&self->jobs);
        zhashx_destroy (&self->clients);
        zhashx_destroy (&self->results);
        free (self);
        *self_p = NULL;
    }
}

//  -------------------------------------------------------------------------
//  The round of clients with queued work, and each client's queue

//  The round is a doubly linked list of the clients with queued jobs;
//  broker_jobs_next serves its head and moves it to the back.
static void
s_round_remove (broker_jobs_t *self, s_client_t *client)
{
    if (!client->in_round)
        return;
    if (client->prev)
        client->prev->next = client->next;
    else
        self->round_head = client->next;
    if (client->next)
        client->next->prev = client->prev;
    else
        self->round_tail = client->prev;
    client->prev = client->next = NULL;
    client->in_round = false;
}

static void
s_round_append (broker_jobs_t *self, s_client_t *client)
{
    s_round_remove (self, client);
    client->prev = self->round_tail;
    client->next = NULL;
    if (self->round_tail)
        self->round_tail->next = client;
    else
        self->round_head = client;
    self->round_tail = client;
    client->in_round = true;
}

static void
s_round_prepend (broker_jobs_t *self, s_client_t *client)
{
    s_round_remove (self, client);
    client->prev = NULL;
    client->next = self->round_head;
    if (self->round_head)
        self->round_head->prev = client;
    else
        self->round_tail = client;
    self->round_head = client;
    client->in_round = true;
}

static void
s_queue_unlink (s_client_t *client, broker_job_t *job)
{
    if (job->prev)
        job->prev->next = job->next;
    else
        client->head = job->next;
    if (job->next)
        job->next->prev = job->prev;
    else
        client->tail = job->prev;
    job->prev = job->next = NULL;
}

//  The client's record, made when it has none. NULL when out of memory.
static s_client_t *
s_client_require (broker_jobs_t *self, const char *key)
{
    s_client_t *client = zhashx_lookup (self->clients, key);
    if (!client) {
        client = calloc (1, sizeof *client);
        if (!client)
            return NULL;
        snprintf (client->key, sizeof client->key, "%s", key);
        zhashx_insert (self->clients, client->key, client);
    }
    return client;
}

//  Forget a client once it has nothing queued or running.
static void
s_client_release (broker_jobs_t *self, s_client_t *client)
{
    if (client->queued == 0 && client->running == 0) {
        s_round_remove (self, client);
        zhashx_delete (self->clients, client->key);
        free (client);
    }
}

//  -------------------------------------------------------------------------
//  The results cache: least recently used out first

static void
s_result_unlink (broker_jobs_t *self, s_result_t *result)
{
    if (result->newer)
        result->newer->older = result->older;
    else
        self->newest = result->older;
    if (result->older)
        result->older->newer = result->newer;
    else
        self->oldest = result->newer;
    result->newer = result->older = NULL;
}

static void
s_result_push (broker_jobs_t *self, s_result_t *result)
{
    result->older = self->newest;
    result->newer = NULL;
    if (self->newest)
        self->newest->newer = result;
    else
        self->oldest = result;
    self->newest = result;
}

static void
s_result_drop (broker_jobs_t *self, s_result_t *result)
{
    s_result_unlink (self, result);
    zhashx_delete (self->results, result->id);
    self->results_bytes -= result->bytes;
    zmq_msg_close (&result->reply);
    free (result);
}

//  Keep a finished job's reply (its content moved out of *reply), evicting
//  the oldest results until it fits. A reply larger than the whole cache is
//  not kept.
static void
s_result_add (broker_jobs_t *self, const broker_job_t *job, zmq_msg_t *reply)
{
    uint64_t bytes = zmq_msg_size (reply) + S_RESULT_OVERHEAD;
    if (bytes > self->config.max_results)
        return;
    s_result_t *stale = zhashx_lookup (self->results, job->id);
    if (stale)
        s_result_drop (self, stale);
    while (self->oldest && self->results_bytes + bytes > self->config.max_results)
        s_result_drop (self, self->oldest);
    s_result_t *result = calloc (1, sizeof *result);
    if (!result)
        return;
    zmq_msg_init (&result->reply);
    zmq_msg_move (&result->reply, reply);
    memcpy (result->id, job->id, sizeof result->id);
    memcpy (result->hash, job->hash, sizeof result->hash);
    result->bytes = bytes;
    zhashx_insert (self->results, result->id, result);
    s_result_push (self, result);
    self->results_bytes += bytes;
}

//  -------------------------------------------------------------------------
//  Submitting

//  Add a copy of a waiter's routing id to a job. -1 past max_waiters or
//  when out of memory.
static int
s_add_waiter (broker_jobs_t *self, broker_job_t *job, zframe_t *waiter)
{
    if (job->waiter_count == job->waiter_capacity) {
        if (job->waiter_capacity >= self->config.max_waiters)
            return -1;
        size_t capacity = job->waiter_capacity ? job->waiter_capacity * 2 : 2;
        if (capacity > self->config.max_waiters)
            capacity = self->config.max_waiters;
        zframe_t **waiters = realloc (job->waiters, capacity * sizeof *waiters);
        if (!waiters)
            return -1;
        job->waiters = waiters;
        job->waiter_capacity = capacity;
    }
    zframe_t *copy = zframe_dup (waiter);
    if (!copy)
        return -1;
    job->waiters[job->waiter_count++] = copy;
    return 0;
}

//  Say why a new job may not be queued, or return false when it may.
static bool
s_over_bounds (broker_jobs_t *self, const broker_request_t *request, size_t body_size, char *why,
               size_t why_size)
{
    const s_client_t *client = zhashx_lookup (self->clients, request->client);
    if (self->stats.queued >= self->config.max_queue)
        snprintf (why, why_size, "the queue is full (--max-queue %zu jobs): retry later",
                  self->config.max_queue);
    else if (client && client->queued + client->running >= self->config.max_per_client)
        snprintf (why, why_size,
                  "this client has %zu jobs queued or running (--max-per-client): retry later",
                  client->queued + client->running);
    else if (self->body_bytes + body_size > self->config.max_queue_bytes)
        snprintf (why, why_size,
                  "the queued requests hold %llu bytes (--max-queue-bytes): retry later",
                  (unsigned long long) self->body_bytes);
    else
        return false;
    return true;
}

//  Make and queue a new job; the body is taken. -1 when out of memory.
static int
s_job_create (broker_jobs_t *self, const broker_request_t *request, zframe_t *waiter,
              zframe_t **body_p)
{
    broker_job_t *job = calloc (1, sizeof *job);
    s_client_t *client = s_client_require (self, request->client);
    if (!job || !client || s_add_waiter (self, job, waiter)) {
        if (job)
            s_job_free (job);
        if (client)
            s_client_release (self, client);
        return -1;
    }
    snprintf (job->id, sizeof job->id, "%s", request->id);
    snprintf (job->service, sizeof job->service, "%s", request->service);
    snprintf (job->terrain, sizeof job->terrain, "%s", request->terrain);
    memcpy (job->hash, request->hash, sizeof job->hash);
    job->body = *body_p;
    *body_p = NULL;
    job->client = client;
    job->state = S_QUEUED;
    job->prev = client->tail;
    if (client->tail)
        client->tail->next = job;
    else
        client->head = job;
    client->tail = job;
    client->queued++;
    if (!client->in_round)
        s_round_append (self, client);
    zhashx_insert (self->jobs, job->id, job);
    self->stats.queued++;
    self->body_bytes += zframe_size (job->body);
    return 0;
}

broker_submit_t
broker_jobs_submit (broker_jobs_t *self, const broker_request_t *request, zframe_t *waiter,
                    zframe_t **body_p, zmq_msg_t **reply_p, char *why, size_t why_size)
{
    broker_job_t *job = zhashx_lookup (self->jobs, request->id);
    if (job) {
        if (memcmp (job->hash, request->hash, sizeof job->hash) != 0)
            return BROKER_SUBMIT_CONFLICT;
        if (s_add_waiter (self, job, waiter) == 0)
            return BROKER_SUBMIT_JOINED;
        snprintf (why, why_size, "%zu requests already wait for job %s: retry later",
                  job->waiter_count, job->id);
        self->stats.rejected_busy++;
        return BROKER_SUBMIT_BUSY;
    }
    s_result_t *result = zhashx_lookup (self->results, request->id);
    if (result) {
        if (memcmp (result->hash, request->hash, sizeof result->hash) != 0)
            return BROKER_SUBMIT_CONFLICT;
        s_result_unlink (self, result);
        s_result_push (self, result);
        *reply_p = &result->reply;
        return BROKER_SUBMIT_CACHED;
    }
    if (s_over_bounds (self, request, zframe_size (*body_p), why, why_size)) {
        self->stats.rejected_busy++;
        return BROKER_SUBMIT_BUSY;
    }
    if (s_job_create (self, request, waiter, body_p)) {
        snprintf (why, why_size, "out of memory: retry later");
        self->stats.rejected_busy++;
        return BROKER_SUBMIT_BUSY;
    }
    return BROKER_SUBMIT_QUEUED;
}

//  -------------------------------------------------------------------------
//  Running and ending

broker_job_t *
broker_jobs_next (broker_jobs_t *self)
{
    s_client_t *client = self->round_head;
    if (!client)
        return NULL;
    broker_job_t *job = client->head;
    s_queue_unlink (client, job);
    client->queued--;
    client->running++;
    if (client->queued)
        s_round_append (self, client); //  to the back of the round
    else
        s_round_remove (self, client);
    job->state = S_RUNNING;
    job->serial = ++self->serial;
    self->stats.queued--;
    self->stats.running++;
    return job;
}

void
broker_jobs_requeue (broker_jobs_t *self, broker_job_t *job)
{
    s_client_t *client = job->client;
    if (job->state != S_RUNNING)
        return;
    job->state = S_QUEUED;
    job->requeues++;
    job->prev = NULL;
    job->next = client->head;
    if (client->head)
        client->head->prev = job;
    else
        client->tail = job;
    client->head = job;
    client->running--;
    client->queued++;
    s_round_prepend (self, client);
    self->stats.running--;
    self->stats.queued++;
    self->stats.requeued++;
}

//  Take a job out of the table, its queue and its client's counts.
static void
s_job_remove (broker_jobs_t *self, broker_job_t *job)
{
    s_client_t *client = job->client;
    if (job->state == S_QUEUED) {
        s_queue_unlink (client, job);
        client->queued--;
        self->stats.queued--;
        if (!client->queued)
            s_round_remove (self, client);
    } else {
        client->running--;
        self->stats.running--;
    }
    self->body_bytes -= zframe_size (job->body);
    zhashx_delete (self->jobs, job->id);
    s_client_release (self, client);
}

void
broker_jobs_finish_taking (broker_jobs_t *self, broker_job_t **job_p, zmq_msg_t *reply, bool ok)
{
    broker_job_t *job = *job_p;
    if (ok && reply)
        s_result_add (self, job, reply);
    if (ok)
        self->stats.done++;
    else
        self->stats.failed++;
    s_job_remove (self, job);
    s_job_free (job);
    *job_p = NULL;
}

void
broker_jobs_finish (broker_jobs_t *self, broker_job_t **job_p, zframe_t *reply, bool ok)
{
    zmq_msg_t copy;
    bool kept = ok && zmq_msg_init_size (&copy, zframe_size (reply)) == 0;
    if (kept)
        memcpy (zmq_msg_data (&copy), zframe_data (reply), zframe_size (reply));
    broker_jobs_finish_taking (self, job_p, kept ? &copy : NULL, ok);
    if (kept)
        zmq_msg_close (&copy);
}

void
broker_jobs_abandon (broker_jobs_t *self, broker_job_t **job_p)
{
    broker_job_t *job = *job_p;
    self->stats.failed++;
    s_job_remove (self, job);
    s_job_free (job);
    *job_p = NULL;
}

//  -------------------------------------------------------------------------
//  Reading

const char *
broker_job_id (const broker_job_t *job)
{
    return job->id;
}

const char *
broker_job_service (const broker_job_t *job)
{
    return job->service;
}

const char *
broker_job_terrain (const broker_job_t *job)
{
    return job->terrain;
}

const char *
broker_job_client (const broker_job_t *job)
{
    return job->client->key;
}

zframe_t *
broker_job_body (const broker_job_t *job)
{
    return job->body;
}

uint64_t
broker_job_serial (const broker_job_t *job)
{
    return job->serial;
}

unsigned
broker_job_requeues (const broker_job_t *job)
{
    return job->requeues;
}

size_t
broker_job_waiters (const broker_job_t *job)
{
    return job->waiter_count;
}

zframe_t *
broker_job_waiter (const broker_job_t *job, size_t index)
{
    return index < job->waiter_count ? job->waiters[index] : NULL;
}

void
broker_jobs_stats (broker_jobs_t *self, broker_jobs_stats_t *stats)
{
    *stats = self->stats;
    stats->results = zhashx_size (self->results);
    stats->results_bytes = self->results_bytes;
    stats->body_bytes = self->body_bytes;
}

void
broker_jobs_each_client (broker_jobs_t *self, broker_jobs_client_fn *fn, void *arg)
{
    for (s_client_t *c = zhashx_first (self->clients); c; c = zhashx_next (self->clients))
        fn (c->key, c->queued, c->running, arg);
}

size_t
broker_jobs_clients (broker_jobs_t *self)
{
    return zhashx_size (self->clients);
}
