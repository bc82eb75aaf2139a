/*  broker.h - footfall-broker: the farm's Majordomo (MDP/0.2) broker, as an
    actor a program or a test starts in-process.

    One ROUTER socket serves clients and workers (proto/PROTOCOL.md §1).
    Clients ask for footfall.walk and footfall.query, which are jobs for
    workers, queued fairly per client and routed to a worker that already
    holds the terrain's grid when one is free; footfall.terrain (the
    content-addressed store under --data), footfall.status and mmi.service
    the broker answers itself. Workers register with READY, heartbeat both
    ways, and take one job per connection; a dead worker's job is requeued
    at once and answered exactly once.

        broker_config_t config;
        broker_config_defaults (&config);
        snprintf (config.endpoint, sizeof config.endpoint, "tcp://127.0.0.1:*");
        snprintf (config.data_dir, sizeof config.data_dir, "/var/lib/footfall");
        char error[256];
        zactor_t *broker = broker_start (&config, error, sizeof error);
        ...
        zactor_destroy (&broker);   //  $TERM: drains, then returns

    Commands on the actor's pipe (each a one-frame string):
        "ENDPOINT"  replies with the bound endpoint (tcp://127.0.0.1:PORT),
                    or "!" and the reason when the broker failed to start
        "PORT"      replies with the bound TCP port as text ("0" when none),
                    or "!" and the reason
        "HTTP_PORT" replies with the dashboard's port as text ("0" when
                    --http is off), or "!" and the reason
        "$TERM"     stop taking work (new jobs are answered shutting_down,
                    queued ones too), let running jobs finish for at most
                    drain_timeout_ms, answer what is left shutting_down, send
                    DISCONNECT to every worker, and end the actor
*/
#ifndef BROKER_H_INCLUDED
#define BROKER_H_INCLUDED

#include <czmq.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define BROKER_DEFAULT_ENDPOINT "tcp://127.0.0.1:5555"

typedef struct
{
    char endpoint[256];        //  --bind: where the ROUTER binds
    char data_dir[1024];       //  --data: the terrain store's directory (required)
    int heartbeat_ms;          //  --heartbeat: interval of heartbeats, both ways
    int liveness;              //  --liveness: intervals of silence before a worker is gone
    size_t max_queue;          //  --max-queue: jobs queued, in all
    size_t max_per_client;     //  --max-per-client: jobs queued or running, one client
    size_t max_message;        //  --max-message: bytes of one frame (ZMQ_MAXMSGSIZE)
    size_t max_chunk;          //  --max-chunk: bytes of one terrain chunk
    size_t max_points;         //  --max-points: samples in one stored terrain
    uint64_t store_limit;      //  --store-limit: bytes of the terrain store
    int drain_timeout_ms;      //  --drain-timeout: how long $TERM waits for running jobs
    uint64_t results_cache;    //  --results-cache: bytes of recent replies kept for retries
    uint64_t max_queue_bytes;  //  --max-queue-bytes: bytes of request bodies held
    size_t max_workers;        //  --max-workers: worker connections
    uint64_t max_unsent;       //  --max-unsent: reply bytes one connection has not taken
    uint64_t max_unsent_total; //  --max-unsent-total: the same, all connections
    int64_t upload_timeout_ms; //  an upload without a chunk this long is dropped
    size_t max_steps;          //  --max-steps: steps in one walk job
    size_t max_queries;        //  --max-queries: queries in one batch
    bool curve;                //  --curve: CURVE encryption and authentication
    char cert[1024];           //  --cert: the broker's certificate (with its secret key)
    char allow[1024];          //  --allow: the directory of allowed public certificates
    bool verbose;              //  --verbose: a log line per message
    char http[128];            //  --http: the dashboard's address (broker_http.h); "" is off
} broker_config_t;

//  The defaults: loopback port 5555, no data directory (it must be given),
//  FF_HEARTBEAT_INTERVAL_MS and FF_HEARTBEAT_LIVENESS, PROTOCOL.md §5's
//  limits, a 30 s drain, 64 MiB of results, 1 GiB of queued bodies, 4096
//  worker connections, 64 MiB of unsent replies a connection and 1 GiB in
//  all, 10 minute uploads, the protocol's steps and queries, no CURVE,
//  quiet, no dashboard.
void broker_config_defaults (broker_config_t *config);

//  Check a configuration's values against each other and their ranges,
//  and with --curve that the certificate holds a secret key and the allowed
//  directory is one. 0 when it is usable; -1 with error naming the option
//  (and the file).
int broker_config_check (const broker_config_t *config, char *error, size_t error_size);

//  The actor: zactor_new (broker_actor, &config). The configuration is
//  copied before zactor_new returns. A broker that cannot start (the
//  endpoint will not bind, the data directory cannot be opened) still
//  starts as an actor, answers ENDPOINT and PORT with "!reason", and ends
//  at $TERM; broker_start turns that into NULL.
void broker_actor (zsock_t *pipe, void *config);

//  Start a broker actor and wait until it listens. Returns the actor, or
//  NULL with error (error_size bytes) saying why it could not start.
zactor_t *broker_start (const broker_config_t *config, char *error, size_t error_size);

#endif
