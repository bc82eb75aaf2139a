/*  footfall_bench.c - `make bench`: the engine measured beside its peer.

    Every number comes from this run, on this machine, beside nanoflann's
    KD-tree built on the same points and asked the same queries: a claim that
    the grid is fast means nothing without the peer measured under the same
    noise. The machine is shared, so each timing is the best of a few passes
    (CLOCK_MONOTONIC; "passes" in the report), and the grid's and the peer's
    passes alternate so that a burst of noise falls on both alike.

    A run is a table of rows. A row is a function that measures one thing and
    records its values in the report; rows share the terrains they build
    (the fixtures), so the 1M-point terrain is generated once for the build,
    snap and next rows. Before any query is timed, a subset of its answers is
    checked against nanoflann's: a benchmark that measures a wrong answer
    measures nothing, so any mismatch ends the run with a failure.

    Targets (the PASS/MISS column, "targets" in the JSON) never fail a run:
    the benchmark measures, it does not judge.

    The farm's rows (farm_bench.c, --farm-json) run after the engine's, in
    the same process once the engine's terrains are freed; --farm-only runs
    them alone, --engine-only leaves them out.
*/
#include "bench_report.h"
#include "farm_bench.h"
#include "nanoflann_peer.h"

#include "ff_grid.h"
#include "ff_terrain_gen.h"
#include "ff_walk.h"
#include "ff_writers.h"

#include <errno.h>
#include <malloc.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

//  The terrain's point separation, metres: a fine scan's density.
#define S_SEPARATION 0.05
//  At most this many terrains are built in one run.
#define S_FIXTURES_MAX 8
//  A distance the peer reports that is larger than the grid's by no more than
//  this (relative) is a tie nanoflann's float arithmetic cannot break.
#define S_FLOAT_TIE 1e-6
//  Mismatches printed in full before the rest are only counted.
#define S_MISMATCHES_SHOWN 5

//  How big and how long: the full run, or the smoke test (--quick).
typedef struct
{
    bool quick;
    bool skip_10m;
    size_t points;       //  the main terrain ("1M")
    size_t points_10m;   //  the large one ("10M")
    size_t by_points[4]; //  the curve of snap cost against point count
    size_t queries;      //  queries per pass
    size_t guard_mix;    //  queries of the mix checked against the peer
    size_t guard_far;    //  far queries checked besides (the octree path)
    int reps;            //  timed passes over the queries; the best counts
    int build_reps;      //  timed builds of the main terrains; the best counts
} s_plan_t;

//  One set of queries on a terrain: the foot-placement case and
//  snap-from-anywhere, mixed 99:1, and each part on its own.
typedef struct
{
    size_t count, near_count, far_count;
    float *mix;  //  count * 3, the two kinds shuffled together
    float *near; //  near_count * 3: samples displaced along their normal
    float *far;  //  far_count * 3: anywhere around the terrain
} s_queries_t;

//  A terrain, its grid and its peer, with what building them cost.
typedef struct
{
    size_t target;     //  the point count asked for
    size_t count;      //  the point count generated
    double separation; //  the grid's estimate
    ff_grid_t *grid;
    ff_terrain_t *terrain;  //  a copy in the original order: the peer's points
    nanoflann_peer_t *peer; //  built on first use
    s_queries_t queries;
    double generate_s;      //  generating the terrain
    double hash_s;          //  its content id, best of the repetitions
    double build_s;         //  ff_grid_new given the id, best of the repetitions
    double peer_build_s;    //  nanoflann's build, best of its repetitions
    double resident_bytes;  //  RSS growth over generation and build
    size_t accounted_bytes; //  ff_grid_memory
    bool guarded;           //  its answers were checked against the peer
    double snap_qps;        //  on the mix, once measured (NAN before)
    double peer_qps;
} s_fixture_t;

//  What the rows share: the plan, the values measured so far, the fixtures,
//  and the correctness guard's tally.
typedef struct
{
    s_plan_t plan;
    bench_report_t *values;
    s_fixture_t *fixtures[S_FIXTURES_MAX];
    size_t fixture_count;
    size_t guard_checked;
    size_t guard_rounding; //  ties nanoflann's float distances could not break
    size_t guard_mismatches;
    bool failed; //  a row could not measure: stop the run
    double started;
} s_report_t;

//  -------------------------------------------------------------------------
//  Clock, memory, random numbers

static double
s_now (void)
{
    struct timespec ts;
    clock_gettime (CLOCK_MONOTONIC, &ts);
    return (double) ts.tv_sec + (double) ts.tv_nsec * 1e-9;
}

//  The process's resident set in bytes (from /proc/self/statm), or NAN when
//  it cannot be read.
static double
s_resident (void)
{
    FILE *file = fopen ("/proc/self/statm", "r");
    if (!file)
        return NAN;
    unsigned long size = 0, resident = 0;
    int got = fscanf (file, "%lu %lu", &size, &resident);
    fclose (file);
    if (got != 2)
        return NAN;
    return (double) resident * (double) sysconf (_SC_PAGESIZE);
}

//  Free memory handed back to the system, so that a resident measurement
//  counts what is held and not what malloc keeps for later.
static void
s_trim (void)
{
    malloc_trim (0);
}

typedef struct
{
    uint64_t state;
} s_rng_t;

//  splitmix64: fast, and the same sequence on every machine.
static uint64_t
s_rng_next (s_rng_t *rng)
{
    uint64_t z = (rng->state += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

//  Uniform in [0, 1).
static double
s_rng_uniform (s_rng_t *rng)
{
    return (double) (s_rng_next (rng) >> 11) * 0x1.0p-53;
}

//  Uniform in [0, n).
static size_t
s_rng_below (s_rng_t *rng, size_t n)
{
    return (size_t) (s_rng_uniform (rng) * (double) n);
}

//  Normal with mean 0 and standard deviation 1 (Box-Muller).
static double
s_rng_normal (s_rng_t *rng)
{
    double u = 1.0 - s_rng_uniform (rng); //  in (0, 1]: the log is finite
    double v = s_rng_uniform (rng);
    return sqrt (-2.0 * log (u)) * cos (2 * FF_PI * v);
}

//  -------------------------------------------------------------------------
//  Progress, on stderr while the table waits for the end

static void s_progress (const s_report_t *report, const char *format, ...)
    __attribute__ ((format (printf, 2, 3)));

static void
s_progress (const s_report_t *report, const char *format, ...)
{
    fprintf (stderr, "bench [%6.1fs] ", s_now () - report->started);
    va_list args;
    va_start (args, format);
    vfprintf (stderr, format, args);
    va_end (args);
    fputc ('\n', stderr);
}

static void
s_fail (s_report_t *report, const char *what, const ff_err_t *err)
{
    fprintf (stderr, "footfall-bench: %s: %s\n", what, err ? err->message : strerror (errno));
    report->failed = true;
}

//  -------------------------------------------------------------------------
//  Queries

static void
s_queries_free (s_queries_t *self)
{
    free (self->mix);
    free (self->near);
    free (self->far);
    memset (self, 0, sizeof *self);
}

//  The query mix on a terrain, the same recipe at every size. 99% are the
//  foot-placement case: a sample moved along its normal by N(0, 2 x the
//  separation), as a foot above or below the scanned surface. 1% snap from
//  anywhere: uniform over the bounding box grown by a quarter of its extent
//  on each side, and by 2 m above and below. Queries are rounded to float,
//  so the grid and the peer (which takes float) answer the same question.
//  Returns 0, or -1 when out of memory.
static int
s_queries_make (s_queries_t *self, const ff_grid_t *grid, const ff_terrain_t *terrain, size_t count,
                uint64_t seed)
{
    memset (self, 0, sizeof *self);
    self->count = count;
    self->far_count = count / 100;
    self->near_count = count - self->far_count;
    self->mix = malloc (count * 3 * sizeof (float));
    self->near = malloc ((self->near_count + 1) * 3 * sizeof (float));
    self->far = malloc ((self->far_count + 1) * 3 * sizeof (float));
    bool *is_far = calloc (count + 1, sizeof (bool));
    if (!self->mix || !self->near || !self->far || !is_far) {
        free (is_far);
        s_queries_free (self);
        return -1;
    }
    s_rng_t rng = {seed};
    //  Exactly 1% far, at shuffled places (Fisher-Yates).
    for (size_t k = 0; k < self->far_count; k++)
        is_far[k] = true;
    for (size_t k = count; k > 1; k--) {
        size_t j = s_rng_below (&rng, k);
        bool swap = is_far[k - 1];
        is_far[k - 1] = is_far[j];
        is_far[j] = swap;
    }
    ff_vec3 lo, hi;
    ff_grid_bounds (grid, &lo, &hi);
    ff_vec3 extent = ff_v3_sub (hi, lo);
    double sigma = 2 * ff_grid_separation (grid);
    size_t near_at = 0, far_at = 0;
    for (size_t k = 0; k < count; k++) {
        ff_vec3 p;
        if (is_far[k]) {
            p.x = lo.x - 0.25 * extent.x + s_rng_uniform (&rng) * 1.5 * extent.x;
            p.y = lo.y - 2.0 + s_rng_uniform (&rng) * (extent.y + 4.0);
            p.z = lo.z - 0.25 * extent.z + s_rng_uniform (&rng) * 1.5 * extent.z;
        } else {
            size_t i = s_rng_below (&rng, terrain->count);
            p = ff_v3_madd (ff_terrain_point (terrain, i), ff_terrain_normal (terrain, i),
                            s_rng_normal (&rng) * sigma);
        }
        float *q = self->mix + 3 * k;
        q[0] = (float) p.x, q[1] = (float) p.y, q[2] = (float) p.z;
        float *part = is_far[k] ? self->far + 3 * far_at++ : self->near + 3 * near_at++;
        memcpy (part, q, 3 * sizeof (float));
    }
    free (is_far);
    return 0;
}

//  -------------------------------------------------------------------------
//  Fixtures

static void
s_fixture_destroy (s_fixture_t **self_p)
{
    if (self_p && *self_p) {
        s_fixture_t *self = *self_p;
        nanoflann_peer_destroy (&self->peer);
        ff_grid_destroy (&self->grid);
        ff_terrain_destroy (&self->terrain);
        s_queries_free (&self->queries);
        free (self);
        *self_p = NULL;
    }
}

//  Generate hills of about `target` points, hash them, build the grid, and
//  measure each step. The resident measurement spans generation and build,
//  and is read once the grid has consumed the terrain: what a process holds
//  to serve this terrain. The build is timed `build_reps` times (the later
//  ones on copies of the terrain) and the best kept; the id is passed in, so
//  hashing is timed on its own. Returns NULL with err filled on failure.
static s_fixture_t *
s_fixture_new (size_t target, const s_plan_t *plan, int build_reps, ff_err_t *err)
{
    s_fixture_t *self = calloc (1, sizeof *self);
    if (!self) {
        ff_err_set (err, FF_ENOMEM, "out of memory");
        return NULL;
    }
    self->target = target;
    self->snap_qps = self->peer_qps = NAN;
    ff_gen_options_t options = ff_gen_options_default ();
    options.separation = S_SEPARATION;
    options.size = sqrt ((double) target) * S_SEPARATION;
    options.seed = 1;

    s_trim ();
    double resident_before = s_resident ();
    double start = s_now ();
    ff_terrain_t *terrain = ff_terrain_generate (FF_GEN_HILLS, &options, err);
    if (!terrain)
        goto failed;
    self->generate_s = s_now () - start;
    self->count = terrain->count;

    char id[FF_TERRAIN_ID_HEX];
    self->hash_s = INFINITY;
    for (int rep = 0; rep < build_reps; rep++) {
        start = s_now ();
        ff_terrain_id_hex (terrain, id);
        self->hash_s = fmin (self->hash_s, s_now () - start);
    }
    start = s_now ();
    self->grid = ff_grid_new (&terrain, id, err);
    self->build_s = s_now () - start;
    if (!self->grid)
        goto failed;
    s_trim ();
    self->resident_bytes = s_resident () - resident_before;
    self->accounted_bytes = ff_grid_memory (self->grid);
    self->separation = ff_grid_separation (self->grid);

    self->terrain = ff_grid_terrain (self->grid);
    if (!self->terrain) {
        ff_err_set (err, FF_ENOMEM, "out of memory copying the terrain");
        goto failed;
    }
    for (int rep = 1; rep < build_reps; rep++) {
        ff_terrain_t *copy = ff_grid_terrain (self->grid);
        if (!copy) {
            ff_err_set (err, FF_ENOMEM, "out of memory copying the terrain");
            goto failed;
        }
        start = s_now ();
        ff_grid_t *again = ff_grid_new (&copy, id, err);
        double took = s_now () - start;
        if (!again)
            goto failed;
        ff_grid_destroy (&again);
        self->build_s = fmin (self->build_s, took);
    }
    if (s_queries_make (&self->queries, self->grid, self->terrain, plan->queries,
                        0x5EED0000 + target)) {
        ff_err_set (err, FF_ENOMEM, "out of memory making the queries");
        goto failed;
    }
    return self;

failed:
    ff_terrain_destroy (&terrain);
    s_fixture_destroy (&self);
    return NULL;
}

//  Run every step a fixture takes once, on a small terrain, before anything
//  is measured: the first run of the generator, the hash, the build and the
//  peer faults their code in and lets the libraries set themselves up, and a
//  resident measurement should count the index, not that one-time cost
//  (about 0.8 MB, which is 0.8 bytes a point at 1M points). Returns 0, or -1
//  with the run marked failed.
static int
s_warm_up (s_report_t *report)
{
    s_plan_t plan = report->plan;
    plan.queries = 1000;
    ff_err_t err;
    s_fixture_t *fixture = s_fixture_new (10000, &plan, 1, &err);
    if (!fixture) {
        s_fail (report, "warming up", &err);
        return -1;
    }
    fixture->peer = nanoflann_peer_new (fixture->terrain->xyz, fixture->count);
    s_fixture_destroy (&fixture);
    s_trim ();
    return 0;
}

//  The fixture of about `target` points, built on first use (and its build
//  measured then, with `build_reps` timed builds). NULL, with the run marked
//  failed, when it cannot be built.
static s_fixture_t *
s_fixture_get (s_report_t *report, size_t target, int build_reps)
{
    for (size_t i = 0; i < report->fixture_count; i++)
        if (report->fixtures[i]->target == target)
            return report->fixtures[i];
    if (report->fixture_count == S_FIXTURES_MAX) {
        ff_err_t err;
        ff_err_set (&err, FF_ELIMIT, "more than %d terrains in one run", S_FIXTURES_MAX);
        s_fail (report, "fixture", &err);
        return NULL;
    }
    s_progress (report, "terrain: hills of about %zu points: generate, hash, build the grid",
                target);
    ff_err_t err;
    s_fixture_t *fixture = s_fixture_new (target, &report->plan, build_reps, &err);
    if (!fixture) {
        s_fail (report, "building the terrain", &err);
        return NULL;
    }
    s_progress (report,
                "terrain: %zu points, separation %.4f m, generated in %.2f s, grid built "
                "in %.3f s, %zu cells of %.4f m",
                fixture->count, fixture->separation, fixture->generate_s, fixture->build_s,
                ff_grid_cell_count (fixture->grid), ff_grid_cell_size (fixture->grid));
    report->fixtures[report->fixture_count++] = fixture;
    return fixture;
}

//  The fixture's nanoflann tree, built on first use `reps` times (the best
//  time kept, the last tree kept). NULL, with the run marked failed, when out
//  of memory.
static nanoflann_peer_t *
s_fixture_peer (s_report_t *report, s_fixture_t *fixture, int reps)
{
    if (fixture->peer)
        return fixture->peer;
    fixture->peer_build_s = INFINITY;
    for (int rep = 0; rep < reps; rep++) {
        nanoflann_peer_destroy (&fixture->peer);
        double start = s_now ();
        fixture->peer = nanoflann_peer_new (fixture->terrain->xyz, fixture->count);
        double took = s_now () - start;
        if (!fixture->peer) {
            errno = ENOMEM;
            s_fail (report, "building nanoflann's tree", NULL);
            return NULL;
        }
        fixture->peer_build_s = fmin (fixture->peer_build_s, took);
    }
    s_progress (report, "nanoflann: %zu points, tree built in %.3f s", fixture->count,
                fixture->peer_build_s);
    return fixture->peer;
}

//  -------------------------------------------------------------------------
//  The correctness guard

static double
s_dist2 (const float *a, const float *b)
{
    double dx = (double) a[0] - (double) b[0];
    double dy = (double) a[1] - (double) b[1];
    double dz = (double) a[2] - (double) b[2];
    return dx * dx + dy * dy + dz * dz;
}

//  Check ff_grid_snap against nanoflann on `count` queries, in double on the
//  points each names. The grid claims the exact nearest sample, so its
//  distance must equal the peer's. Two outcomes are not mismatches: equal
//  distances at different samples (ties), and a peer answer farther by no
//  more than float rounding (nanoflann compares distances in float and
//  cannot break such near-ties). Anything else, or an answer that misnames
//  its sample, is a mismatch. Returns the mismatches; the tally goes into
//  the report.
static size_t
s_guard (s_report_t *report, s_fixture_t *fixture, const float *queries, size_t count)
{
    size_t mismatches = 0, rounding = 0;
    const float *xyz = fixture->terrain->xyz;
    for (size_t k = 0; k < count; k++) {
        const float *q = queries + 3 * k;
        ff_hit_t hit = {0};
        ff_err_t err;
        float peer_d2;
        uint32_t peer = nanoflann_peer_nearest (fixture->peer, q, &peer_d2);
        double want = s_dist2 (xyz + 3 * (size_t) peer, q);
        const char *wrong = NULL;
        double got = NAN;
        if (ff_grid_snap (fixture->grid, ff_v3 (q[0], q[1], q[2]), &hit, &err))
            wrong = err.message;
        else if (hit.index >= fixture->count)
            wrong = "index out of range";
        else {
            const float *named = xyz + 3 * (size_t) hit.index;
            float point[3] = {(float) hit.point.x, (float) hit.point.y, (float) hit.point.z};
            got = s_dist2 (point, q);
            if (memcmp (named, point, sizeof point) != 0)
                wrong = "the answer's point is not its index's";
            else if (got == want)
                continue;
            else if (got < want && want <= got * (1 + S_FLOAT_TIE)) {
                rounding++;
                continue;
            } else
                wrong =
                    got > want ? "the grid's sample is farther" : "the peer's sample is farther";
        }
        if (mismatches++ < S_MISMATCHES_SHOWN)
            fprintf (stderr,
                     "guard: mismatch at query %zu (%.9g %.9g %.9g): grid d2 %.17g index "
                     "%u, nanoflann d2 %.17g index %u: %s\n",
                     k, q[0], q[1], q[2], got, hit.index, want, peer, wrong);
    }
    report->guard_checked += count;
    report->guard_rounding += rounding;
    report->guard_mismatches += mismatches;
    return mismatches;
}

//  Guard the fixture's mix (its first guard_mix queries) and its far queries
//  (the first guard_far), so the octree path is checked as well as the box
//  path; once per fixture. Returns 0, or -1 with the run marked failed on
//  any mismatch.
static int
s_guard_fixture (s_report_t *report, s_fixture_t *fixture)
{
    if (fixture->guarded)
        return 0;
    fixture->guarded = true;
    const s_queries_t *queries = &fixture->queries;
    size_t mix = report->plan.guard_mix < queries->count ? report->plan.guard_mix : queries->count;
    size_t far =
        report->plan.guard_far < queries->far_count ? report->plan.guard_far : queries->far_count;
    size_t rounding = report->guard_rounding;
    size_t mismatches =
        s_guard (report, fixture, queries->mix, mix) + s_guard (report, fixture, queries->far, far);
    s_progress (report,
                "guard: %zu points, %zu snaps (%zu of the mix, %zu far) against nanoflann: "
                "%zu mismatches, %zu ties only float rounding separates",
                fixture->count, mix + far, mix, far, mismatches, report->guard_rounding - rounding);
    if (mismatches) {
        fprintf (stderr,
                 "footfall-bench: ff_grid_snap disagrees with nanoflann on %zu of %zu "
                 "queries: the timings would measure wrong answers\n",
                 mismatches, mix + far);
        report->failed = true;
        return -1;
    }
    return 0;
}

//  -------------------------------------------------------------------------
//  Timed passes

//  Seconds for one pass of ff_grid_snap over the queries. A failed snap is
//  counted in *failures (it should never happen: the guard ran first).
static double
s_pass_snap (const ff_grid_t *grid, const float *queries, size_t count, size_t *failures)
{
    double start = s_now ();
    for (size_t k = 0; k < count; k++) {
        const float *q = queries + 3 * k;
        ff_hit_t hit;
        if (ff_grid_snap (grid, ff_v3 (q[0], q[1], q[2]), &hit, NULL))
            (*failures)++;
    }
    return s_now () - start;
}

//  Seconds for one pass of nanoflann's nearest over the queries.
static double
s_pass_peer (const nanoflann_peer_t *peer, const float *queries, size_t count)
{
    volatile uint32_t sink; //  the answers are used, so no compiler drops the calls
    double start = s_now ();
    uint32_t sum = 0;
    for (size_t k = 0; k < count; k++)
        sum += nanoflann_peer_nearest (peer, queries + 3 * k, NULL);
    double took = s_now () - start;
    sink = sum;
    (void) sink;
    return took;
}

//  Queries per second of the grid and of the peer over the same queries,
//  each the best of reps passes. The passes alternate, grid then peer, so
//  that a burst of noise on the shared machine falls on both alike rather
//  than on whichever happened to be running. Returns 0, or -1 with the run
//  marked failed when a snap failed.
static int
s_time_both (s_report_t *report, const s_fixture_t *fixture, const float *queries, size_t count,
             double *grid_qps, double *peer_qps)
{
    double grid_best = INFINITY, peer_best = INFINITY;
    size_t failures = 0;
    for (int rep = 0; rep < report->plan.reps; rep++) {
        grid_best = fmin (grid_best, s_pass_snap (fixture->grid, queries, count, &failures));
        peer_best = fmin (peer_best, s_pass_peer (fixture->peer, queries, count));
    }
    *grid_qps = count && grid_best > 0 ? (double) count / grid_best : NAN;
    *peer_qps = count && peer_best > 0 ? (double) count / peer_best : NAN;
    if (failures) {
        ff_err_t err;
        ff_err_set (&err, FF_EINTERNAL, "%zu snaps failed on valid queries", failures);
        s_fail (report, "snap", &err);
        return -1;
    }
    return 0;
}

//  Measure snap and the peer on the fixture's mix (once per fixture: rows
//  that need it again reuse it). Returns 0, or -1 with the run failed.
static int
s_time_mix (s_report_t *report, s_fixture_t *fixture)
{
    if (!isnan (fixture->snap_qps))
        return 0;
    const s_queries_t *queries = &fixture->queries;
    if (s_time_both (report, fixture, queries->mix, queries->count, &fixture->snap_qps,
                     &fixture->peer_qps))
        return -1;
    s_progress (report, "snap: %zu points, %zu queries: grid %.0f q/s, nanoflann %.0f q/s",
                fixture->count, queries->count, fixture->snap_qps, fixture->peer_qps);
    return 0;
}

//  -------------------------------------------------------------------------
//  The rows

//  Building the 1M-point index: the grid (given the id) and nanoflann's tree
//  on the same points, the content-id hash on its own, and the memory held,
//  both as the grid accounts for it and as the process grew.
static void
s_bench_build (s_report_t *report)
{
    s_fixture_t *fixture = s_fixture_get (report, report->plan.points, report->plan.build_reps);
    if (!fixture || !s_fixture_peer (report, fixture, report->plan.build_reps))
        return;
    double points = (double) fixture->count;
    bench_report_t *values = report->values;
    bench_report_number (values, "points", points, "pts");
    bench_report_number (values, "separation_m", fixture->separation, "m");
    bench_report_number (values, "build_mpts_per_s", points / fixture->build_s / 1e6, "Mpts/s");
    bench_report_number (values, "nanoflann_build_mpts_per_s", points / fixture->peer_build_s / 1e6,
                         "Mpts/s");
    bench_report_number (values, "hash_mpts_per_s", points / fixture->hash_s / 1e6, "Mpts/s");
    bench_report_number (values, "bytes_per_point", fixture->resident_bytes / points, "B/pt");
    bench_report_number (values, "bytes_per_point_accounted",
                         (double) fixture->accounted_bytes / points, "B/pt");
    //  The tree borrows its points: count them, 12 bytes each, to compare
    //  like with like (the grid holds its points, normals and indices).
    bench_report_number (values, "nanoflann_bytes_per_point_accounted",
                         ((double) nanoflann_peer_memory (fixture->peer) + 12 * points) / points,
                         "B/pt");
}

//  Snap on the 1M-point terrain: the mix, and its near and far parts, for the
//  grid and for nanoflann, after the guard has checked the answers agree.
static void
s_bench_snap (s_report_t *report)
{
    const s_plan_t *plan = &report->plan;
    s_fixture_t *fixture = s_fixture_get (report, plan->points, plan->build_reps);
    if (!fixture || !s_fixture_peer (report, fixture, plan->build_reps))
        return;
    if (s_guard_fixture (report, fixture) || s_time_mix (report, fixture))
        return;
    const s_queries_t *queries = &fixture->queries;
    double near, far, peer_near, peer_far;
    if (s_time_both (report, fixture, queries->near, queries->near_count, &near, &peer_near)
        || s_time_both (report, fixture, queries->far, queries->far_count, &far, &peer_far))
        return;
    s_progress (report, "snap: near %.0f q/s (nanoflann %.0f), far %.0f q/s (nanoflann %.0f)", near,
                peer_near, far, peer_far);
    bench_report_t *values = report->values;
    bench_report_number (values, "queries", (double) queries->count, "");
    bench_report_number (values, "snap_qps", fixture->snap_qps, "q/s");
    bench_report_number (values, "snap_qps_near", near, "q/s");
    bench_report_number (values, "snap_qps_far", far, "q/s");
    bench_report_number (values, "nanoflann_qps", fixture->peer_qps, "q/s");
    bench_report_number (values, "nanoflann_qps_near", peer_near, "q/s");
    bench_report_number (values, "nanoflann_qps_far", peer_far, "q/s");
    bench_report_number (values, "snap_vs_nanoflann", fixture->snap_qps / fixture->peer_qps, "x");
}

//  The next foothold on the 1M-point terrain: from a sample, a random
//  horizontal direction, a step of 10 separations, default reach and angle.
//  nanoflann has no such query, so this row has no peer.
static void
s_bench_next (s_report_t *report)
{
    const s_plan_t *plan = &report->plan;
    s_fixture_t *fixture = s_fixture_get (report, plan->points, plan->build_reps);
    if (!fixture)
        return;
    size_t count = plan->queries;
    float *from = malloc (count * 3 * sizeof (float));
    float *dir = malloc (count * 2 * sizeof (float));
    if (!from || !dir) {
        free (from);
        free (dir);
        errno = ENOMEM;
        s_fail (report, "next queries", NULL);
        return;
    }
    s_rng_t rng = {0x0E7700 + fixture->count};
    for (size_t k = 0; k < count; k++) {
        size_t i = s_rng_below (&rng, fixture->count);
        memcpy (from + 3 * k, fixture->terrain->xyz + 3 * i, 3 * sizeof (float));
        double angle = s_rng_uniform (&rng) * 2 * FF_PI;
        dir[2 * k] = (float) cos (angle);
        dir[2 * k + 1] = (float) sin (angle);
    }
    double length = 10 * fixture->separation;
    double best = INFINITY;
    size_t failures = 0;
    for (int rep = 0; rep < plan->reps; rep++) {
        failures = 0;
        double start = s_now ();
        for (size_t k = 0; k < count; k++) {
            const float *f = from + 3 * k;
            ff_hit_t hit;
            if (ff_grid_next (fixture->grid, ff_v3 (f[0], f[1], f[2]),
                              ff_v3 (dir[2 * k], 0, dir[2 * k + 1]), length, NULL, &hit, NULL))
                failures++;
        }
        best = fmin (best, s_now () - start);
    }
    free (from);
    free (dir);
    s_progress (report, "next: %zu queries, step %.3f m: %.0f q/s, %zu without a foothold", count,
                length, (double) count / best, failures);
    bench_report_number (report->values, "next_qps", (double) count / best, "q/s");
    bench_report_number (report->values, "next_no_foothold", (double) failures, "");
}

//  Building the 10M-point index: the same measurements as the build row, to
//  show that build rate and memory per point hold at scale.
static void
s_bench_build_10m (s_report_t *report)
{
    const s_plan_t *plan = &report->plan;
    bench_report_t *values = report->values;
    const char *keys[] = {"points_10m", "build_mpts_per_s_10m", "nanoflann_build_mpts_per_s_10m",
                          "bytes_per_point_10m", "bytes_per_point_accounted_10m"};
    const char *units[] = {"pts", "Mpts/s", "Mpts/s", "B/pt", "B/pt"};
    double measured[5] = {NAN, NAN, NAN, NAN, NAN};
    if (!plan->skip_10m) {
        //  Two builds, not three: at this size one pass is long enough that
        //  noise is a smaller part of it.
        int reps = plan->build_reps < 2 ? plan->build_reps : 2;
        s_fixture_t *fixture = s_fixture_get (report, plan->points_10m, reps);
        if (!fixture || !s_fixture_peer (report, fixture, 1))
            return;
        double points = (double) fixture->count;
        measured[0] = points;
        measured[1] = points / fixture->build_s / 1e6;
        measured[2] = points / fixture->peer_build_s / 1e6;
        measured[3] = fixture->resident_bytes / points;
        measured[4] = (double) fixture->accounted_bytes / points;
    }
    for (int k = 0; k < 5; k++)
        bench_report_number (values, keys[k], measured[k], units[k]);
}

//  How snap's cost grows with the terrain: the same query mix on terrains
//  of 10^4 to 10^7 points, beside nanoflann on each. The grid's curve
//  should stay nearly flat (a near query looks at a few cells whatever the
//  terrain's size); a tree's falls with its depth.
static void
s_bench_snap_by_points (s_report_t *report)
{
    const s_plan_t *plan = &report->plan;
    for (size_t s = 0; s < sizeof plan->by_points / sizeof plan->by_points[0]; s++) {
        size_t target = plan->by_points[s];
        if (plan->skip_10m && target > plan->points)
            continue;
        int reps = target > plan->points ? 2 : plan->build_reps;
        s_fixture_t *fixture = s_fixture_get (report, target, reps);
        if (!fixture || !s_fixture_peer (report, fixture, 1))
            return;
        if (s_guard_fixture (report, fixture) || s_time_mix (report, fixture))
            return;
        char name[32];
        snprintf (name, sizeof name, "%zu", fixture->count);
        bench_report_member (report->values, "snap_qps_by_points", name, fixture->snap_qps, "q/s");
        bench_report_member (report->values, "nanoflann_qps_by_points", name, fixture->peer_qps,
                             "q/s");
    }
}

typedef struct
{
    const char *name;
    void (*run) (s_report_t *report);
} s_row_t;

//  The rows, in the order they run. Each adds its values to the report.
//  A walk of 100 steps on the main terrain, engine time only (no output
//  written), in the style asked: the best of the passes. Steps turn gently
//  so the walk stays on the terrain whatever its size. Returns the best
//  seconds, or NAN; *json_bytes the size of its walk JSON.
static double
s_time_walk (s_report_t *report, s_fixture_t *fixture, ff_rig_template_t kind, double scale,
             ff_style_t style, const char *name, double *json_bytes)
{
    ff_rig_t rig;
    ff_err_t err;
    if (ff_rig_template (&rig, kind, scale, &err)) {
        s_fail (report, "walk rig", NULL);
        return NAN;
    }
    ff_walk_params_t params = ff_walk_params_default ();
    params.steps = 100;
    params.turn = 3.6;
    params.has_at = true;
    params.at = ff_v3 (0, rig.pivot.y, 0);
    params.style = (int) style;
    double best = INFINITY;
    int done = 0, warnings = 0;
    for (int rep = 0; rep < 5 * report->plan.reps; rep++) {
        double start = s_now ();
        ff_walk_t *walk = ff_walk_generate (fixture->grid, &rig, &params, &err);
        double took = s_now () - start;
        if (!walk) {
            s_fail (report, "walk", NULL);
            return NAN;
        }
        done = walk->steps_done;
        warnings = walk->warning_count;
        if (json_bytes && rep == 0) {
            ff_buf_t out;
            ff_buf_init (&out, 1 << 30);
            *json_bytes = ff_write_json (walk, &out) == 0 ? (double) out.length : NAN;
            ff_buf_free (&out);
        }
        ff_walk_destroy (&walk);
        best = fmin (best, took);
    }
    s_progress (report, "walk: %s (scale %g, %s), %d of 100 steps, %d warnings: %.1f us", name,
                scale, ff_style_name (style), done, warnings, best * 1e6);
    return best;
}

static void
s_bench_walk (s_report_t *report)
{
    const s_plan_t *plan = &report->plan;
    s_fixture_t *fixture = s_fixture_get (report, plan->points, plan->build_reps);
    if (!fixture)
        return;
    //  The hexapod at 1.2 m across (scale 4), so that its 0.4 m steps span
    //  several of the terrain's 5 cm samples, as they would on a real scan.
    //  The natural style (the default) and the thesis' beside it, on the
    //  same terrain in the same run: what the soles, the designed swings
    //  and their every-frame checks cost.
    double natural_bytes = NAN, thesis_bytes = NAN;
    double biped = s_time_walk (report, fixture, FF_RIG_BIPED, 1, FF_STYLE_NATURAL, "biped",
                                &natural_bytes);
    double biped_thesis = s_time_walk (report, fixture, FF_RIG_BIPED, 1, FF_STYLE_THESIS, "biped",
                                       &thesis_bytes);
    double hexapod = s_time_walk (report, fixture, FF_RIG_HEXAPOD, 4, FF_STYLE_NATURAL, "hexapod",
                                  NULL);
    double hexapod_thesis =
        s_time_walk (report, fixture, FF_RIG_HEXAPOD, 4, FF_STYLE_THESIS, "hexapod", NULL);
    if (isnan (biped) || isnan (hexapod) || isnan (biped_thesis) || isnan (hexapod_thesis))
        return;
    bench_report_number (report->values, "walk_biped_100_us", biped * 1e6, "us");
    bench_report_number (report->values, "walk_biped_100_us_thesis", biped_thesis * 1e6, "us");
    bench_report_number (report->values, "natural_vs_thesis", biped / biped_thesis, "x");
    bench_report_number (report->values, "walk_hexapod_100_us", hexapod * 1e6, "us");
    bench_report_number (report->values, "walk_hexapod_100_us_thesis", hexapod_thesis * 1e6, "us");
    bench_report_number (report->values, "walk_json_bytes", natural_bytes, "B");
    bench_report_number (report->values, "walk_json_bytes_thesis", thesis_bytes, "B");
    //  100 steps of 12 frames at 24 fps: 50 s of animation
    bench_report_number (report->values, "realtime_factor", 50.0 / biped, "x");
}

static const s_row_t s_rows[] = {
    {"build", s_bench_build},         {"snap", s_bench_snap},
    {"next", s_bench_next},           {"walk", s_bench_walk},
    {"build_10m", s_bench_build_10m}, {"snap_by_points", s_bench_snap_by_points},
};

//  What the grid is held to. Missing one is printed and written, never fatal.
static const bench_target_t s_targets[] = {
    {"snap_vs_nanoflann", "snap_vs_nanoflann", NULL, 2.0, false},
    {"build_mpts_per_s", "build_mpts_per_s", "nanoflann_build_mpts_per_s", 0, false},
    {"bytes_per_point", "bytes_per_point", NULL, 32.0, true},
    {"walk_biped_100_us", "walk_biped_100_us", NULL, 100.0, true},
    {"walk_hexapod_100_us", "walk_hexapod_100_us", NULL, 100.0, true},
    //  the natural style at most twice the thesis' (issue 13)
    {"natural_vs_thesis", "natural_vs_thesis", NULL, 2.0, true},
};

//  -------------------------------------------------------------------------

static const char *s_usage =
    "usage: footfall-bench [--json PATH] [--farm-json PATH] [--quick] [--skip-10m]\n"
    "                      [--farm-only | --engine-only]\n"
    "\n"
    "The engine benchmark, measured beside nanoflann's KD-tree in the same run:\n"
    "index build rate and memory per point (1M and 10M points), snap and\n"
    "next-foothold queries per second, and snap's cost as the terrain grows.\n"
    "Prints a table; a correctness guard checks snap against nanoflann first\n"
    "and fails the run (exit 1) on any disagreement. Missed targets do not fail.\n"
    "\n"
    "Then the farm benchmark, beside a raw ZeroMQ round trip: a broker, workers\n"
    "and clients in this process on loopback TCP (walk round trips, the thesis'\n"
    "chatty queries, cold and warm terrains, jobs a second by worker count, the\n"
    "broker's messages a second). A row that gets no reply or an error fails\n"
    "(exit 1), its values null; the other rows still run.\n"
    "\n"
    "  --json PATH       also write the engine's values as JSON to PATH\n"
    "  --farm-json PATH  also write the farm's values as JSON to PATH\n"
    "  --quick           small sizes (100k and 1M points): a smoke test of seconds\n"
    "  --skip-10m        leave out the 10M-point terrain (for machines with little memory)\n"
    "  --farm-only       run the farm rows alone (under a minute)\n"
    "  --engine-only     run the engine rows alone\n"
    "  --help            this text\n";

//  The plan for a full run or a quick one.
static s_plan_t
s_plan (bool quick, bool skip_10m)
{
    s_plan_t plan = {.quick = quick, .skip_10m = skip_10m};
    if (quick) {
        plan.points = 100000;
        plan.points_10m = 1000000;
        size_t by_points[4] = {1000, 10000, 100000, 1000000};
        memcpy (plan.by_points, by_points, sizeof by_points);
        plan.queries = 100000;
        plan.reps = 2;
        plan.build_reps = 2;
    } else {
        plan.points = 1000000;
        plan.points_10m = 10000000;
        size_t by_points[4] = {10000, 100000, 1000000, 10000000};
        memcpy (plan.by_points, by_points, sizeof by_points);
        plan.queries = 1000000;
        plan.reps = 5;
        plan.build_reps = 3;
    }
    plan.guard_mix = 10000;
    plan.guard_far = 1000;
    return plan;
}

//  The engine's rows, their table, and their JSON when json is not NULL.
//  Returns the exit status: 0, or 1 when the run failed (no JSON then).
static int
s_engine_run (const char *json, bool quick, bool skip_10m)
{
    s_report_t report = {.plan = s_plan (quick, skip_10m), .started = s_now ()};
    report.values = bench_report_new (s_targets, sizeof s_targets / sizeof s_targets[0]);
    if (!report.values) {
        fprintf (stderr, "footfall-bench: out of memory\n");
        return 1;
    }
    bench_report_text (report.values, "benchmark", "footfall engine");
    bench_report_text (report.values, "mode",
                       quick ? (skip_10m ? "quick, skip-10m" : "quick")
                             : (skip_10m ? "full, skip-10m" : "full"));
    bench_report_text (report.values, "terrain", "hills");
    bench_report_text (report.values, "nanoflann_version", nanoflann_peer_version ());
    bench_report_number (report.values, "passes", report.plan.reps, "");

    s_warm_up (&report);
    for (size_t r = 0; r < sizeof s_rows / sizeof s_rows[0] && !report.failed; r++) {
        s_progress (&report, "row %s", s_rows[r].name);
        s_rows[r].run (&report);
    }
    bench_report_number (report.values, "guard_checked", (double) report.guard_checked, "");
    bench_report_number (report.values, "guard_mismatches", (double) report.guard_mismatches, "");
    bench_report_number (report.values, "guard_float_ties", (double) report.guard_rounding, "");
    bench_report_number (report.values, "seconds", s_now () - report.started, "s");

    printf ("\n");
    bench_report_print (report.values, stdout);
    int status = 0;
    if (report.failed) {
        //  No JSON from a failed run: a stale file must not pass for its result.
        if (json)
            remove (json);
        fprintf (stderr, "footfall-bench: the run failed; %s\n",
                 json ? "no JSON written" : "the values above are incomplete");
        status = 1;
    } else if (json) {
        if (bench_report_write_json (report.values, json)) {
            fprintf (stderr, "footfall-bench: cannot write %s: %s\n", json, strerror (errno));
            status = 1;
        } else
            printf ("\nwrote %s\n", json);
    }
    for (size_t i = 0; i < report.fixture_count; i++)
        s_fixture_destroy (&report.fixtures[i]);
    bench_report_destroy (&report.values);
    return status;
}

int
main (int argc, char *argv[])
{
    const char *json = NULL, *farm_json = NULL;
    bool quick = false, skip_10m = false, engine = true, farm = true;
    for (int i = 1; i < argc; i++) {
        if (strcmp (argv[i], "--help") == 0 || strcmp (argv[i], "-h") == 0) {
            fputs (s_usage, stdout);
            return 0;
        } else if (strcmp (argv[i], "--json") == 0 && i + 1 < argc)
            json = argv[++i];
        else if (strcmp (argv[i], "--farm-json") == 0 && i + 1 < argc)
            farm_json = argv[++i];
        else if (strcmp (argv[i], "--quick") == 0)
            quick = true;
        else if (strcmp (argv[i], "--skip-10m") == 0)
            skip_10m = true;
        else if (strcmp (argv[i], "--farm-only") == 0)
            engine = false;
        else if (strcmp (argv[i], "--engine-only") == 0)
            farm = false;
        else {
            fprintf (stderr, "footfall-bench: unknown or incomplete option '%s'\n\n%s", argv[i],
                     s_usage);
            return 2;
        }
    }
    if (!engine && !farm) {
        fprintf (stderr, "footfall-bench: --farm-only and --engine-only leave nothing to run\n");
        return 2;
    }
    //  The engine first, its terrains freed before the farm starts.
    int status = engine ? s_engine_run (json, quick, skip_10m) : 0;
    if (farm && farm_bench_run (farm_json, quick))
        status = 1;
    return status;
}
