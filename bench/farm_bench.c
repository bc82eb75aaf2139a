/*  farm_bench.c - `make bench`, the farm's rows (build/bench/farm.json).

    Everything runs in this one process, in one run, on loopback TCP
    (tcp://127.0.0.1, ports the system picks): a raw ZeroMQ echo peer, a
    broker actor (broker.h) whose store is a temporary directory removed at
    the end, and workers (worker.h), each a worker instance of one compute
    thread (and its socket thread); see farm_fixture.h. The terrain is hills
    of 1M points at 5 cm (100k with --quick), the walk the engine
    benchmark's: a biped, 100 steps turning 3.6 degrees each, JSON output,
    in the thesis style (the walk the chatty row can repeat query by query,
    and the one these rows measured before the natural style existed, so
    the transport's figures compare across runs); walk_natural_* are the
    same walk in the natural style, the default.
    Every call and every wait has a deadline; a row that gets no reply or an
    error reply fails on its own (a message on stderr, its values null) and
    the rows after it still run. Each row is bounded in count and in time.
    The machine may be shared: a row that compares two figures measures
    them interleaved, so that a burst of noise falls on both alike.

    The rows, in the order they run:

    echo_rtt_us_p50, _p99    a raw DEALER -> ROUTER round trip of a 1-byte
                             body to an echo thread (zmq_msg in, the same
                             frames out): the floor under every farm call.
                             Measured inside the walk row: 10 round trips
                             before each pair of walks.
    walk_engine_us           the walk in-process, timed as the worker computes
                             it: parse the rig JSON, ff_walk_generate, write
                             the JSON (median); walk_generate_us is
                             ff_walk_generate alone, walk_write_us the rest.
    walk_rtt_us_p50, _p99    the walk as one footfall.walk job, client ->
                             broker -> worker -> broker -> client, the grid
                             cached: from encoding the request to the decoded
                             reply, its output copied out. Each remote walk
                             follows an in-process one. The farm's first
                             answer was checked to be the in-process bytes.
                             walk_rtt_bound_us = 2 x echo p50 + walk_engine_us
                             (two hops each way, plus the work);
                             walk_overhead_us = walk_rtt p50 - walk_engine_us;
                             walk_ms = walk_rtt_us_p50 / 1000. Every
                             remote answer is compared with the in-process
                             bytes, after its clock stops.
    walk_natural_*           the same pairs for the natural walk:
                             _engine_us, _generate_us, _write_us,
                             _output_bytes, _rtt_us_p50, _p99, _overhead_us.
    chatty_ms                the same walk the thesis' way: one synchronous
                             footfall.query round trip per question, point
                             and normal asked apart. For each foot placement
                             of the in-process walk (each foot's start, then
                             each step's landing): a snap (start) or a next
                             (from the lift point towards the landing, its
                             distance) for the point, then a normal at that
                             point: chatty_requests a pass, median of passes.
    batched_vs_chatty        chatty_ms / walk_ms.
    cold_ms                  a terrain neither the store nor a worker has seen
                             (the same size, a new seed each run): `has`, the
                             upload in 1 MiB chunks, then the walk (the worker
                             fetches the terrain from the store and builds the
                             grid). Terrain ids are hashed before any clock
                             starts.
    warm_ms                  the same client again: `has` (true), the walk
                             (median of the passes).
    second_client_first_ms   a new ff_client's first walk on that terrain:
                             connect, `has` (true: it must not upload, and
                             second_client_uploads counts any), the walk;
                             the median over several new clients.
                             second_client_bound_ms = 1.2 x warm_ms.
    jobs_per_s_w1, _w2, _w4  10-step walk jobs a second with 1, 2 and 4 worker
                             instances of one compute thread each,
                             jobs_in_flight of them pipelined on one client,
                             every worker holding the grid before the clock
                             starts. `cores` is the machine's CPUs, shared by
                             the workers, the broker and the client.
    broker_msgs_per_s        what the broker alone moves: mmi.service requests
                             (the broker answers them, no worker) pipelined on
                             one client. A msg is one MDP message through the
                             broker's socket; each request is two (REQUEST in,
                             FINAL out): broker_msgs_per_s = 2 x
                             broker_requests_per_s.

    Targets: walk_rtt_us_p50 <= walk_rtt_bound_us; batched_vs_chatty >= 20;
    second_client_first_ms <= second_client_bound_ms; no second-client upload.
*/
#include "farm_bench.h"
#include "bench_report.h"
#include "farm_fixture.h"

#include "ff_proto.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

//  Echo round trips before each pair of walks in the walk row.
#define S_ECHO_PER_WALK 10
//  Samples kept for the small medians (passes, clients).
#define S_PASSES_MAX 16
//  How long new workers may take to register and build the grid.
#define S_WARM_UP_S 20.0

//  How many and how long, per row: the full run, or --quick.
typedef struct
{
    size_t points;      //  the main terrain and the cold one
    int walk_max;       //  walk pairs (in-process, remote) at most...
    double walk_s;      //  ...and seconds at most
    int chatty_passes;  //  walks done the chatty way
    int warm_reps;      //  warm walks
    int second_clients; //  new clients, each timed on its first walk
    int small_steps;    //  steps of a throughput job
    int jobs_window;    //  jobs in flight
    long jobs_max;      //  jobs per worker count at most...
    double jobs_s;      //  ...and seconds at most
    int msgs_window;    //  mmi.service requests in flight
    long msgs_max;
    double msgs_s;
} s_plan_t;

typedef struct
{
    s_plan_t plan;
    bench_report_t *values;
    double started;
    farm_fixture_t farm;
    bool ready; //  the fixture started
    int failed_rows;
    char failed[64]; //  the failed rows' names, for the JSON
} s_bench_t;

//  -------------------------------------------------------------------------
//  Progress, failures, percentiles

static void s_progress (const s_bench_t *bench, const char *format, ...)
    __attribute__ ((format (printf, 2, 3)));

static void
s_progress (const s_bench_t *bench, const char *format, ...)
{
    fprintf (stderr, "bench farm [%6.1fs] ", farm_now () - bench->started);
    va_list args;
    va_start (args, format);
    vfprintf (stderr, format, args);
    va_end (args);
    fputc ('\n', stderr);
}

//  A row could not measure: say why, and count it. Its values stay NAN.
static void
s_row_fail (s_bench_t *bench, const char *row, const char *why)
{
    fprintf (stderr, "footfall-bench: farm row %s failed: %s\n", row, why);
    bench->failed_rows++;
    size_t used = strlen (bench->failed);
    snprintf (bench->failed + used, sizeof bench->failed - used, "%s%s", used ? " " : "", row);
}

//  True when a row may start: the farm is up and no ^C came. Otherwise the
//  row has failed.
static bool
s_row_may_run (s_bench_t *bench, const char *row)
{
    if (zsys_interrupted)
        s_row_fail (bench, row, "interrupted");
    else if (!bench->ready)
        s_row_fail (bench, row, "the farm did not start (see above)");
    else
        return true;
    return false;
}

static int
s_compare (const void *a, const void *b)
{
    double x = *(const double *) a, y = *(const double *) b;
    return (x > y) - (x < y);
}

//  The nearest-rank percentile of count samples (sorted in place); NAN
//  when there are none.
static double
s_percentile (double *samples, size_t count, double fraction)
{
    if (count == 0)
        return NAN;
    qsort (samples, count, sizeof *samples, s_compare);
    size_t rank = (size_t) ceil (fraction * (double) count);
    return samples[rank ? rank - 1 : 0];
}

//  -------------------------------------------------------------------------
//  walk: the echo floor, the walk in-process, the walk as one job

typedef struct
{
    size_t count, echo_count;
    double *echo;     //  us, count x S_ECHO_PER_WALK
    double *engine;   //  us, parse + generate + write
    double *generate; //  us
    double *remote;   //  us
    double output_bytes;
} s_walk_samples_t;

//  One turn of the walk row: the echo round trips, the walk in-process,
//  the walk on the farm. 0, or -1 with err.
static int
s_walk_turn (const farm_fixture_t *farm, farm_echo_t *echo, ff_client_t *client,
             const ff_walk_params_t *params, s_walk_samples_t *samples, ff_err_t *err)
{
    for (int k = 0; k < S_ECHO_PER_WALK; k++) {
        double start = farm_now ();
        if (farm_echo_trip (echo, err))
            return -1;
        samples->echo[samples->echo_count++] = (farm_now () - start) * 1e6;
    }
    ff_buf_t output;
    ff_buf_init (&output, 0);
    double total, generate;
    ff_walk_t *walk = farm_engine_walk (farm, params, &output, &total, &generate, err);
    samples->output_bytes = (double) output.length;
    if (!walk) {
        ff_buf_free (&output);
        return -1;
    }
    ff_walk_destroy (&walk);
    ff_buf_t remote;
    ff_buf_init (&remote, 0);
    double start = farm_now ();
    int rc = farm_walk_call (farm, client, farm->terrain_id, params, &remote, err);
    double took = farm_now () - start;
    //  (the reply is copied out, as the walk's other callers do; compared
    //  after the clock stops: the farm answers the in-process bytes)
    if (rc == 0 && (remote.length != output.length
                    || memcmp (remote.data, output.data, output.length) != 0))
        rc = ff_err_set (err, FF_EINTERNAL,
                         "the farm's walk is not the in-process bytes (%zu bytes, expected %zu)",
                         remote.length, output.length);
    ff_buf_free (&remote);
    ff_buf_free (&output);
    if (rc)
        return -1;
    size_t at = samples->count++;
    samples->remote[at] = took * 1e6;
    samples->engine[at] = total * 1e6;
    samples->generate[at] = generate * 1e6;
    return 0;
}

//  The turns, after a few untimed remote walks (this client's connection).
static int
s_walk_measure (s_bench_t *bench, ff_client_t *client, const ff_walk_params_t *params,
                s_walk_samples_t *samples, ff_err_t *err)
{
    farm_echo_t echo;
    int rc = farm_echo_open (&echo, err);
    for (int k = 0; k < 5 && rc == 0; k++)
        rc = farm_walk_call (&bench->farm, client, bench->farm.terrain_id, params, NULL, err);
    double stop = farm_now () + bench->plan.walk_s;
    while (rc == 0 && samples->count < (size_t) bench->plan.walk_max && farm_now () < stop) {
        if (zsys_interrupted)
            rc = ff_err_set (err, FF_EUNAVAILABLE, "interrupted");
        else
            rc = s_walk_turn (&bench->farm, &echo, client, params, samples, err);
    }
    farm_echo_close (&echo);
    return rc;
}

//  The walk row (the thesis walk: the transport's figures, compared across
//  runs and with the chatty row) or the walk_natural row (the default
//  style's walk, the same 100 steps: its figures prefixed walk_natural_).
static void
s_row_walk (s_bench_t *bench, bool natural)
{
    const char *row = natural ? "walk_natural" : "walk";
    const ff_walk_params_t *params = natural ? &bench->farm.natural : &bench->farm.walk;
    size_t max = (size_t) bench->plan.walk_max;
    s_walk_samples_t samples = {.echo = calloc (max * S_ECHO_PER_WALK, sizeof (double)),
                                .engine = calloc (max, sizeof (double)),
                                .generate = calloc (max, sizeof (double)),
                                .remote = calloc (max, sizeof (double)),
                                .output_bytes = NAN};
    double echo50 = NAN, echo99 = NAN, engine = NAN, generate = NAN, p50 = NAN, p99 = NAN;
    ff_err_t err;
    ff_client_t *client = NULL;
    if (!samples.echo || !samples.engine || !samples.generate || !samples.remote)
        s_row_fail (bench, row, "out of memory");
    else if (!s_row_may_run (bench, row))
        ;
    else if (!(client = farm_client (&bench->farm, "bench-walk", FARM_TIMEOUT_MS, &err))
             || s_walk_measure (bench, client, params, &samples, &err))
        s_row_fail (bench, row, err.message);
    else {
        echo50 = s_percentile (samples.echo, samples.echo_count, 0.50);
        echo99 = s_percentile (samples.echo, samples.echo_count, 0.99);
        engine = s_percentile (samples.engine, samples.count, 0.50);
        generate = s_percentile (samples.generate, samples.count, 0.50);
        p50 = s_percentile (samples.remote, samples.count, 0.50);
        p99 = s_percentile (samples.remote, samples.count, 0.99);
        s_progress (bench,
                    "%s: %zu pairs: echo p50 %.1f us; in-process %.1f us (generate %.1f); "
                    "farm p50 %.1f us, p99 %.1f us",
                    row, samples.count, echo50, engine, generate, p50, p99);
    }
    ff_client_destroy (&client);
    bench_report_t *values = bench->values;
    char name[64];
#define S_NAMED(suffix) (snprintf (name, sizeof name, "%s_%s", row, suffix), name)
    if (!natural) {
        bench_report_number (values, "echo_round_trips", (double) samples.echo_count, "");
        bench_report_number (values, "echo_rtt_us_p50", echo50, "us");
        bench_report_number (values, "echo_rtt_us_p99", echo99, "us");
    }
    bench_report_number (values, S_NAMED ("engine_us"), engine, "us");
    bench_report_number (values, S_NAMED ("generate_us"), generate, "us");
    bench_report_number (values, S_NAMED ("write_us"), engine - generate, "us");
    bench_report_number (values, S_NAMED ("output_bytes"), samples.output_bytes, "B");
    bench_report_number (values, S_NAMED ("round_trips"), (double) samples.count, "");
    bench_report_number (values, S_NAMED ("rtt_us_p50"), p50, "us");
    bench_report_number (values, S_NAMED ("rtt_us_p99"), p99, "us");
    if (!natural) {
        bench_report_number (values, "walk_rtt_bound_us", 2 * echo50 + engine, "us");
        bench_report_number (values, "walk_overhead_us", p50 - engine, "us");
        bench_report_number (values, "walk_ms", p50 / 1000, "ms");
    } else
        bench_report_number (values, S_NAMED ("overhead_us"), p50 - engine, "us");
#undef S_NAMED
    free (samples.echo);
    free (samples.engine);
    free (samples.generate);
    free (samples.remote);
}

//  -------------------------------------------------------------------------
//  chatty: the walk's foot questions, one round trip each

//  The point of one placement (a snap at a foot's start, or the next
//  foothold from a step's lift towards its landing), then the normal there:
//  two round trips. *missed counts answers that were errors (no foothold).
static int
s_chatty_placement (const farm_fixture_t *farm, ff_client_t *client, ff_vec3 from, ff_vec3 to,
                    bool start, int *missed, ff_err_t *err)
{
    ff_query_t query = {.op = FF_QUERY_SNAP, .p = to, .options = {NAN, NAN}};
    ff_vec3 way = ff_v3_sub (to, from);
    double length = ff_v3_len (way);
    if (!start && length > 1e-6) {
        query.op = FF_QUERY_NEXT;
        query.p = from;
        query.dir = ff_v3_scale (way, 1 / length);
        query.length = length;
    }
    bool answered;
    ff_hit_t hit;
    if (farm_query_call (farm, client, &query, &answered, &hit, err))
        return -1;
    *missed += !answered;
    ff_query_t normal = {.op = FF_QUERY_NORMAL, .p = answered ? hit.point : to};
    if (farm_query_call (farm, client, &normal, &answered, &hit, err))
        return -1;
    *missed += !answered;
    return 0;
}

//  One pass over the in-process walk's placements: 0 with the seconds and
//  the requests it took, or -1 with err.
static int
s_chatty_pass (const farm_fixture_t *farm, ff_client_t *client, double *seconds, int *requests,
               int *missed, ff_err_t *err)
{
    const ff_walk_t *walk = farm->record;
    *requests = *missed = 0;
    double start = farm_now ();
    for (int f = 0; f < walk->rig.foot_count; f++) {
        if (walk->feet[f].count == 0)
            continue;
        ff_vec3 at = walk->feet[f].keys[0].pos;
        if (s_chatty_placement (farm, client, at, at, true, missed, err))
            return -1;
        *requests += 2;
    }
    for (int s = 0; s < walk->step_count; s++) {
        if (zsys_interrupted)
            return ff_err_set (err, FF_EUNAVAILABLE, "interrupted");
        const ff_step_t *step = &walk->steps[s];
        if (s_chatty_placement (farm, client, step->start, step->end, false, missed, err))
            return -1;
        *requests += 2;
    }
    *seconds = farm_now () - start;
    return 0;
}

static void
s_row_chatty (s_bench_t *bench)
{
    double chatty = NAN, passes[S_PASSES_MAX];
    int requests = 0, missed = 0, count = 0;
    int want = bench->plan.chatty_passes < S_PASSES_MAX ? bench->plan.chatty_passes : S_PASSES_MAX;
    ff_err_t err;
    ff_client_t *client = NULL;
    if (!s_row_may_run (bench, "chatty"))
        ;
    else if (!(client = farm_client (&bench->farm, "bench-chatty", FARM_TIMEOUT_MS, &err)))
        s_row_fail (bench, "chatty", err.message);
    else {
        int rc = 0;
        while (rc == 0 && count < want)
            rc = s_chatty_pass (&bench->farm, client, &passes[count++], &requests, &missed, &err);
        if (rc)
            s_row_fail (bench, "chatty", err.message);
        else {
            chatty = s_percentile (passes, (size_t) count, 0.5) * 1000;
            s_progress (bench, "chatty: %d requests a pass (%d without an answer): %.2f ms",
                        requests, missed, chatty);
        }
    }
    ff_client_destroy (&client);
    double walk_ms = bench_report_get (bench->values, "walk_ms");
    bench_report_number (bench->values, "chatty_requests", requests, "");
    bench_report_number (bench->values, "chatty_no_answer", missed, "");
    bench_report_number (bench->values, "chatty_ms", chatty, "ms");
    bench_report_number (bench->values, "batched_vs_chatty", chatty / walk_ms, "x");
}

//  -------------------------------------------------------------------------
//  cold, warm, a second client

//  What a client does to walk on a terrain: make sure the store has it
//  (`has`, and the upload when it lacks it), then the walk. 0 with the
//  seconds and *uploaded, or -1 with err.
static int
s_client_walk (const farm_fixture_t *farm, ff_client_t *client, const ff_terrain_t *terrain,
               const char *id, bool *uploaded, double *seconds, ff_err_t *err)
{
    double start = farm_now ();
    if (ff_client_ensure_terrain (client, terrain, id, uploaded, NULL, NULL, err)
        || farm_walk_call (farm, client, id, &farm->walk, NULL, err))
        return -1;
    *seconds = farm_now () - start;
    return 0;
}

typedef struct
{
    double cold, warm, second; //  ms
    int uploads;               //  by the second clients
    size_t points;
} s_cold_t;

//  The warm walks of the first client, then each new client's first.
static int
s_warm_measure (const s_bench_t *bench, ff_client_t *client, const ff_terrain_t *terrain,
                const char *id, s_cold_t *out, ff_err_t *err)
{
    const farm_fixture_t *farm = &bench->farm;
    double samples[S_PASSES_MAX], seconds;
    bool uploaded;
    int reps = bench->plan.warm_reps < S_PASSES_MAX ? bench->plan.warm_reps : S_PASSES_MAX;
    for (int k = 0; k < reps; k++) {
        if (s_client_walk (farm, client, terrain, id, &uploaded, &samples[k], err))
            return -1;
        if (uploaded)
            return ff_err_set (err, FF_EINTERNAL, "the first client uploaded its terrain again");
    }
    out->warm = s_percentile (samples, (size_t) reps, 0.5) * 1000;
    int clients =
        bench->plan.second_clients < S_PASSES_MAX ? bench->plan.second_clients : S_PASSES_MAX;
    for (int k = 0; k < clients; k++) {
        char name[32];
        snprintf (name, sizeof name, "bench-second-%d", k);
        double start = farm_now ();
        ff_client_t *second = farm_client (farm, name, FARM_TIMEOUT_MS, err);
        int rc = second ? s_client_walk (farm, second, terrain, id, &uploaded, &seconds, err) : -1;
        samples[k] = farm_now () - start;
        ff_client_destroy (&second);
        if (rc)
            return -1;
        out->uploads += uploaded;
    }
    out->second = s_percentile (samples, (size_t) clients, 0.5) * 1000;
    return 0;
}

//  The cold walk on a terrain made for it, then the warm ones. -1 with err.
static int
s_cold_measure (const s_bench_t *bench, s_cold_t *out, ff_err_t *err)
{
    //  a seed of this moment: content no store has seen
    uint64_t seed =
        ((uint64_t) time (NULL) << 20) ^ (uint64_t) getpid () ^ (uint64_t) (farm_now () * 1e6);
    ff_terrain_t *terrain = farm_hills (bench->plan.points, seed, err);
    if (!terrain)
        return -1;
    out->points = terrain->count;
    char id[FF_TERRAIN_ID_HEX];
    ff_terrain_id_hex (terrain, id);
    ff_client_t *client = farm_client (&bench->farm, "bench-cold", FARM_COLD_TIMEOUT_MS, err);
    double seconds = NAN;
    bool uploaded = false;
    int rc =
        client ? s_client_walk (&bench->farm, client, terrain, id, &uploaded, &seconds, err) : -1;
    if (rc == 0 && !uploaded)
        rc = ff_err_set (err, FF_EINTERNAL, "the store already held the new terrain %s", id);
    out->cold = seconds * 1000;
    if (rc == 0)
        rc = s_warm_measure (bench, client, terrain, id, out, err);
    ff_client_destroy (&client);
    ff_terrain_destroy (&terrain);
    return rc;
}

static void
s_row_cold (s_bench_t *bench)
{
    s_cold_t cold = {NAN, NAN, NAN, 0, 0};
    bool measured = false;
    ff_err_t err;
    if (!s_row_may_run (bench, "cold"))
        ;
    else if (s_cold_measure (bench, &cold, &err)) {
        s_row_fail (bench, "cold", err.message);
        cold.cold = cold.warm = cold.second = NAN;
    } else {
        measured = true;
        s_progress (bench,
                    "cold: %zu points: %.1f ms; warm %.2f ms; a new client's first %.2f ms, "
                    "%d uploads",
                    cold.points, cold.cold, cold.warm, cold.second, cold.uploads);
        if (cold.uploads)
            s_row_fail (bench, "cold", "a new client uploaded a terrain the store held");
    }
    bench_report_number (bench->values, "cold_points", (double) cold.points, "pts");
    bench_report_number (bench->values, "cold_ms", cold.cold, "ms");
    bench_report_number (bench->values, "warm_ms", cold.warm, "ms");
    bench_report_number (bench->values, "second_client_first_ms", cold.second, "ms");
    bench_report_number (bench->values, "second_client_bound_ms", 1.2 * cold.warm, "ms");
    bench_report_number (bench->values, "second_client_uploads", measured ? cold.uploads : NAN, "");
}

//  -------------------------------------------------------------------------
//  jobs: throughput by worker count; broker: its messages

//  Jobs a second with `workers` worker instances, each holding the grid
//  before the clock starts. NAN after a failure (named on stderr).
static double
s_jobs_per_s (s_bench_t *bench, ff_client_t *client, int workers)
{
    farm_fixture_t *farm = &bench->farm;
    ff_err_t err;
    char row[32];
    snprintf (row, sizeof row, "jobs_w%d", workers);
    while (farm->worker_count < workers)
        if (farm_add_worker (farm, &err)) {
            s_row_fail (bench, row, err.message);
            return NAN;
        }
    if (farm_wait_workers (farm, client, workers, workers, S_WARM_UP_S, &err)) {
        s_row_fail (bench, row, err.message);
        return NAN;
    }
    const s_plan_t *plan = &bench->plan;
    farm_batch_t batch = {FF_SERVICE_WALK,   farm_small_walk_body, farm_reply_ok,
                          plan->jobs_window, plan->jobs_max,       plan->jobs_s};
    long answered;
    double elapsed;
    if (farm_pipeline (farm, client, &batch, &answered, &elapsed, &err)) {
        s_row_fail (bench, row, err.message);
        return NAN;
    }
    s_progress (bench, "jobs: %d worker%s: %ld jobs of %d steps in %.2f s: %.0f jobs/s", workers,
                workers == 1 ? "" : "s", answered, farm->small.steps, elapsed,
                (double) answered / elapsed);
    return (double) answered / elapsed;
}

static void
s_row_jobs (s_bench_t *bench)
{
    static const int counts[] = {1, 2, 4};
    double rates[3] = {NAN, NAN, NAN};
    ff_err_t err;
    ff_client_t *client = NULL;
    if (!s_row_may_run (bench, "jobs"))
        ;
    else if (!(client = farm_client (&bench->farm, "bench-jobs", FARM_TIMEOUT_MS, &err)))
        s_row_fail (bench, "jobs", err.message);
    else
        for (int k = 0; k < 3 && !zsys_interrupted; k++)
            rates[k] = s_jobs_per_s (bench, client, counts[k]);
    ff_client_destroy (&client);
    bench_report_number (bench->values, "jobs_steps", bench->plan.small_steps, "");
    bench_report_number (bench->values, "jobs_in_flight", bench->plan.jobs_window, "");
    bench_report_number (bench->values, "jobs_per_s_w1", rates[0], "jobs/s");
    bench_report_number (bench->values, "jobs_per_s_w2", rates[1], "jobs/s");
    bench_report_number (bench->values, "jobs_per_s_w4", rates[2], "jobs/s");
}

static void
s_row_broker (s_bench_t *bench)
{
    double requests = NAN;
    ff_err_t err;
    ff_client_t *client = NULL;
    const s_plan_t *plan = &bench->plan;
    farm_batch_t batch = {FF_SERVICE_MMI,    farm_mmi_body,  farm_mmi_ok,
                          plan->msgs_window, plan->msgs_max, plan->msgs_s};
    long answered;
    double elapsed;
    if (!s_row_may_run (bench, "broker"))
        ;
    else if (!(client = farm_client (&bench->farm, "bench-broker", FARM_TIMEOUT_MS, &err))
             || farm_pipeline (&bench->farm, client, &batch, &answered, &elapsed, &err))
        s_row_fail (bench, "broker", err.message);
    else {
        requests = (double) answered / elapsed;
        s_progress (bench, "broker: %ld mmi.service requests in %.2f s: %.0f requests/s", answered,
                    elapsed, requests);
    }
    ff_client_destroy (&client);
    bench_report_number (bench->values, "broker_requests_per_s", requests, "req/s");
    bench_report_number (bench->values, "broker_msgs_per_s", 2 * requests, "msg/s");
}

//  -------------------------------------------------------------------------

static const bench_target_t s_targets[] = {
    {"walk_rtt_us_p50", "walk_rtt_us_p50", "walk_rtt_bound_us", 0, true},
    {"batched_vs_chatty", "batched_vs_chatty", NULL, 20.0, false},
    {"second_client_first_ms", "second_client_first_ms", "second_client_bound_ms", 0, true},
    {"second_client_uploads", "second_client_uploads", NULL, 0, true},
};

static s_plan_t
s_plan (bool quick)
{
    s_plan_t plan = {.points = 1000000,
                     .walk_max = 1000,
                     .walk_s = 8,
                     .chatty_passes = 5,
                     .warm_reps = 9,
                     .second_clients = 9,
                     .small_steps = 10,
                     .jobs_window = 32,
                     .jobs_max = 100000,
                     .jobs_s = 4,
                     .msgs_window = 256,
                     .msgs_max = 1000000,
                     .msgs_s = 3};
    if (quick) {
        plan.points = 100000;
        plan.walk_s = 2;
        plan.chatty_passes = plan.warm_reps = plan.second_clients = 3;
        plan.jobs_s = plan.msgs_s = 1;
    }
    return plan;
}

//  The farm, started; the run is marked not ready when it cannot start.
static void
s_start (s_bench_t *bench)
{
    s_progress (bench, "setup: terrain, broker, a worker; the terrain uploaded and cached");
    ff_err_t err;
    if (farm_fixture_start (&bench->farm, bench->plan.points, bench->plan.small_steps, &err)) {
        fprintf (stderr, "footfall-bench: the farm cannot start: %s\n", err.message);
        return;
    }
    bench->ready = true;
    const farm_fixture_t *farm = &bench->farm;
    s_progress (bench,
                "broker on %s, store %s; terrain %.12s...: %zu points; the farm's walk "
                "(%d steps done) is the in-process bytes",
                farm->endpoint, farm->store, farm->terrain_id, farm->points,
                farm->record->steps_done);
}

int
farm_bench_run (const char *json_path, bool quick)
{
    s_bench_t bench = {.plan = s_plan (quick), .started = farm_now ()};
    bench.values = bench_report_new (s_targets, sizeof s_targets / sizeof s_targets[0]);
    if (!bench.values) {
        fprintf (stderr, "footfall-bench: out of memory\n");
        return 1;
    }
    bench_report_t *values = bench.values;
    bench_report_text (values, "benchmark", "footfall farm");
    bench_report_text (values, "mode", quick ? "quick" : "full");
    bench_report_text (values, "transport", "tcp://127.0.0.1, all in one process");
    bench_report_text (values, "workers", "instances of 1 compute thread each");
    bench_report_number (values, "cores", (double) sysconf (_SC_NPROCESSORS_ONLN), "");

    s_start (&bench);
    bench_report_number (values, "points", bench.ready ? (double) bench.farm.points : NAN, "pts");
    bench_report_number (values, "walk_steps_done",
                         bench.ready ? bench.farm.record->steps_done : NAN, "");
    s_row_walk (&bench, false);
    s_row_walk (&bench, true);
    s_row_chatty (&bench);
    s_row_cold (&bench);
    s_row_jobs (&bench);
    s_row_broker (&bench);
    farm_fixture_stop (&bench.farm);

    bench_report_number (values, "failed_rows", bench.failed_rows, "");
    bench_report_text (values, "failed", bench.failed[0] ? bench.failed : "none");
    bench_report_number (values, "seconds", farm_now () - bench.started, "s");
    printf ("\n");
    bench_report_print (values, stdout);
    int status = bench.failed_rows ? 1 : 0;
    if (json_path) {
        if (bench_report_write_json (values, json_path)) {
            fprintf (stderr, "footfall-bench: cannot write %s: %s\n", json_path, strerror (errno));
            status = 1;
        } else
            printf ("\nwrote %s\n", json_path);
    }
    bench_report_destroy (&bench.values);
    return status;
}
