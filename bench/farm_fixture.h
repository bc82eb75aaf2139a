/*  farm_fixture.h - the farm the benchmark measures, in this process: a
    broker actor on a free loopback port with its store in a temporary
    directory, worker instances of one compute thread each, the main
    terrain uploaded and cached, the calls the rows time, and a raw ZeroMQ
    echo peer (the floor under them).

    Every call has a deadline (FARM_TIMEOUT_MS a reply unless said
    otherwise) and is tried once: a retry would hide a loss and double a
    time. Failures come back as -1 with err naming what failed; nothing
    asserts on what a socket brings.
*/
#ifndef FARM_FIXTURE_H_INCLUDED
#define FARM_FIXTURE_H_INCLUDED

#include "ff_client.h"
#include "ff_grid.h"
#include "ff_rig.h"
#include "ff_walk.h"
#include "worker.h"

#include <czmq.h>
#include <stdbool.h>
#include <stddef.h>

#define FARM_TIMEOUT_MS 5000
//  A cold walk fetches and builds a terrain before it walks.
#define FARM_COLD_TIMEOUT_MS 30000
#define FARM_WORKERS_MAX 4

typedef struct
{
    char store[1024]; //  the broker's --data, made for this run ("" when none)
    zactor_t *broker;
    char endpoint[256]; //  tcp://127.0.0.1:PORT
    worker_t *workers[FARM_WORKERS_MAX];
    int worker_count;
    ff_grid_t *grid; //  the main terrain, in-process
    char terrain_id[FF_TERRAIN_ID_HEX];
    size_t points; //  its samples
    ff_rig_t rig;  //  the biped
    ff_buf_t rig_json;
    //  100 steps turning 3.6 degrees each, in the thesis style: the walk
    //  the chatty row can repeat query by query (a natural walk's sole fits
    //  ask hundreds), and the one every farm row measured before the
    //  natural style, so the transport's figures compare across runs
    ff_walk_params_t walk;
    ff_walk_params_t natural; //  the same walk in the natural style (the default)
    ff_walk_params_t small;   //  the thesis walk, fewer steps: a throughput job
    ff_walk_t *record;      //  the walk in-process: its placements drive the chatty row
    ff_buf_t expected;      //  its JSON: what the farm must answer, byte for byte
} farm_fixture_t;

//  Seconds on the monotonic clock.
double farm_now (void);

//  Hills of about `points` samples at 5 cm, from `seed`. NULL with err.
ff_terrain_t *farm_hills (size_t points, uint64_t seed, ff_err_t *err);

//  Start the farm into *self (zeroed first): the main terrain (hills of
//  `points`, seed 1: the engine benchmark's), its grid, the walk in-process,
//  the broker, the terrain uploaded, one worker holding its grid, and one
//  remote walk checked to be the in-process bytes. 0, or -1 with err (then
//  farm_fixture_stop still cleans up what did start).
int farm_fixture_start (farm_fixture_t *self, size_t points, int small_steps, ff_err_t *err);

//  Stop the workers and the broker, remove the store, free the rest. Safe
//  on a fixture that did not start, and twice.
void farm_fixture_stop (farm_fixture_t *self);

//  Start one more worker instance of one compute thread. -1 with err.
int farm_add_worker (farm_fixture_t *self, ff_err_t *err);

//  Wait until the broker counts `connections` worker connections and at
//  least `holding` worker processes hold the main terrain's grid, sending
//  small walks meanwhile so that each worker gets one; `seconds` at most.
//  0, or -1 with err saying how far it got.
int farm_wait_workers (const farm_fixture_t *self, ff_client_t *client, int connections,
                       int holding, double seconds, ff_err_t *err);

//  A client of the farm's broker, tried once per call, under the fairness
//  key `name`. NULL with err.
ff_client_t *farm_client (const farm_fixture_t *self, const char *name, int timeout_ms,
                          ff_err_t *err);

//  The walk in-process, as the worker makes it: parse the rig JSON,
//  generate, write the JSON into output. *total and *generate get the
//  seconds (all of it; ff_walk_generate alone). NULL with err.
ff_walk_t *farm_engine_walk (const farm_fixture_t *self, const ff_walk_params_t *params,
                             ff_buf_t *output, double *total,
                             double *generate, ff_err_t *err);

//  One footfall.walk job on `terrain`, synchronously, the reply decoded: 0
//  (the output appended to `output` unless NULL), or -1 with err.
int farm_walk_call (const farm_fixture_t *self, ff_client_t *client, const char *terrain,
                    const ff_walk_params_t *params, ff_buf_t *output, ff_err_t *err);

//  One query alone in a footfall.query request on the main terrain: 0 with
//  *answered (false for a per-query error such as no_foothold) and *hit, or
//  -1 with err when the call or the whole request failed.
int farm_query_call (const farm_fixture_t *self, ff_client_t *client, const ff_query_t *query,
                     bool *answered, ff_hit_t *hit, ff_err_t *err);

//  From footfall.status: the worker connections, and how many worker
//  processes hold `terrain`'s grid. 0, or -1 with err.
int farm_status (ff_client_t *client, const char *terrain, int *connections, int *holding,
                 ff_err_t *err);

//  -------------------------------------------------------------------------
//  Pipelining: many requests in flight on one client

//  Writes the next request's body (emptying it first); -1 when it cannot.
typedef int (farm_body_fn) (const farm_fixture_t *self, ff_client_t *client, ff_buf_t *body);
//  Judges a reply: 0 for a success, -1 with err otherwise.
typedef int (farm_check_fn) (const ff_buf_t *reply, ff_err_t *err);

typedef struct
{
    const char *service;
    farm_body_fn *make;
    farm_check_fn *check;
    int window;     //  requests in flight
    long count;     //  send at most this many...
    double seconds; //  ...and none after this long
} farm_batch_t;

//  Keep batch->window requests in flight until batch->count are sent or
//  batch->seconds have passed, then take the replies still owed. 0 with
//  *answered (each reply checked) and *elapsed (first send to last reply),
//  or -1 with err at the first failure: an error reply, or FARM_TIMEOUT_MS
//  without any reply. A FINAL from another service (an old reply) is skipped.
int farm_pipeline (const farm_fixture_t *self, ff_client_t *client, const farm_batch_t *batch,
                   long *answered, double *elapsed, ff_err_t *err);

//  Bodies and checks: a small walk on the main terrain (any success
//  reply), and mmi.service asking for footfall.walk (the reply "200").
farm_body_fn farm_small_walk_body;
farm_check_fn farm_reply_ok;
farm_body_fn farm_mmi_body;
farm_check_fn farm_mmi_ok;

//  -------------------------------------------------------------------------
//  The echo peer: a thread whose ROUTER sends back every message as it came

typedef struct
{
    zactor_t *actor;
    zsock_t *dealer; //  connected to it, the handshake done
} farm_echo_t;

//  Start the peer on a free loopback port and connect to it, with a few
//  untimed round trips. 0, or -1 with err (farm_echo_close cleans up).
int farm_echo_open (farm_echo_t *self, ff_err_t *err);

//  One round trip of a 1-byte body. 0, or -1 with err.
int farm_echo_trip (farm_echo_t *self, ff_err_t *err);

void farm_echo_close (farm_echo_t *self);

#endif
