/*  cmd_batch.c - footfall batch JOBS.jsonl --server E -o DIR.

    One walk job a line:
      {"terrain": "hills.ffb", "rig": "biped", "out": "a.mel", "steps": 12, "turn": 3}
    keys: terrain (a file), rig (a file or a template name; relative paths
    are the jobs file's directory's), out (the output's
    name in DIR; default JOB.FORMAT), format (default: from out, else json),
    job (an id; default: one derived from the line), and the walk's
    parameters as in the protocol (steps, step_length, step_height,
    frames_per_step, start_frame, fps, turn, max_turn, slope_adapt, at,
    facing, up, path, style, key_tolerance).

    A line that cannot be run (bad JSON or keys, a terrain or rig that does
    not read) fails alone. Many jobs are in flight at once; replies are
    matched by job id; a job that gets no reply in time is sent again with
    the same id; `busy` puts it back in the queue. The jobs in flight share
    one clock: a broker silent for timeout x attempts ends the batch (69).
    Outputs are written whole (beside, then renamed) and recorded in the
    directory's manifest (batch_manifest.h): a run again skips only a job
    whose output was made from that very job. ^C ends it with the summary
    (130).
*/
#include "batch_manifest.h"
#include "cli.h"
#include "cli_remote.h"
#include "ff_mp.h"
#include "ff_rig.h"
#include "ff_terrain_io.h"

#include <czmq.h>
#include <errno.h>
#include <getopt.h>
#include <jansson.h>
#include <limits.h>
#include <signal.h>
#include <sodium.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#define S_COMMAND "batch"
#define S_MAX_JOBS 1000000
#define S_BUSY_DELAY_MS 500
#define S_INTERRUPTED 130 //  128 + SIGINT, as a shell reports a ^C

//  Set by SIGINT (^C): the batch stops sending, fails what is not done,
//  and ends with its summary.
static volatile sig_atomic_t s_interrupted;

static void
s_on_interrupt (int signal_number)
{
    (void) signal_number;
    s_interrupted = 1;
}

typedef enum
{
    S_PENDING,
    S_IN_FLIGHT,
    S_DONE,
    S_SKIPPED,
    S_FAILED
} s_state_t;

typedef struct
{
    size_t line;
    char job[FF_JOB_ID_MAX];
    char *out_path;
    const char *out_name; //  out_path's file name, in DIR
    char *request;        //  the canonical request (batch_manifest.h)
    char terrain[FF_TERRAIN_ID_HEX];
    ff_buf_t body;      //  the encoded request
    int attempts;       //  sends so far that counted (see s_run)
    int64_t sent_at;    //  the last send
    int64_t deadline;   //  when an in-flight job is given up on this attempt
    int64_t not_before; //  a job the broker was too busy for waits until then
    int64_t busy_since; //  the first of the farm's busy answers in a row, or 0
    s_state_t state;
    char error[FF_ERR_MESSAGE_MAX];
} s_job_t;

//  What the lines share: terrains read and uploaded once, rigs loaded once.
typedef struct
{
    char path[PATH_MAX];
    char id[FF_TERRAIN_ID_HEX];
    char error[FF_ERR_MESSAGE_MAX]; //  why it cannot be read ("" when it was)
} s_terrain_t;

typedef struct
{
    char spec[PATH_MAX];
    char *json;
    size_t length;
} s_rig_t;

typedef struct
{
    ff_client_t *client;
    const char *endpoint;
    const char *directory;
    char base[PATH_MAX]; //  the jobs file's directory, "" for stdin
    s_job_t *jobs;
    size_t count;
    s_terrain_t *terrains;
    size_t terrain_count;
    s_rig_t *rigs;
    size_t rig_count;
    int attempts;
    int timeout_ms;
    int64_t last_reply; //  when the farm last answered any job
    int64_t last_life;  //  the broker's last sign of life: any reply, or the run's start
    cli_manifest_t *manifest;
    char engine[64]; //  the farm's version, as its broker reports it ("" until asked)
} s_batch_t;

//  A path from a jobs file: relative ones are the jobs file's directory's,
//  so a jobs file and its terrains move together. Truncated paths are
//  refused by the reader they go to (no such file).
static void
s_resolve (const s_batch_t *self, const char *path, char out[PATH_MAX])
{
    if (path[0] == '/' || !self->base[0])
        snprintf (out, PATH_MAX, "%s", path);
    else
        snprintf (out, PATH_MAX, "%s/%s", self->base, path);
}

//  -------------------------------------------------------------------------
//  Reading the jobs

static int
s_vector (json_t *value, const char *key, ff_vec3 *v, char *error)
{
    if (!json_is_array (value) || json_array_size (value) != 3) {
        snprintf (error, FF_ERR_MESSAGE_MAX, "\"%s\" must be [x, y, z]", key);
        return -1;
    }
    double c[3];
    for (int a = 0; a < 3; a++) {
        json_t *item = json_array_get (value, (size_t) a);
        if (!json_is_number (item)) {
            snprintf (error, FF_ERR_MESSAGE_MAX, "\"%s\"[%d] must be a number", key, a);
            return -1;
        }
        c[a] = json_number_value (item);
    }
    *v = ff_v3 (c[0], c[1], c[2]);
    return 0;
}

static void
s_upload_progress (void *arg, double fraction)
{
    cli_progress_update ((cli_progress_t *) arg, fraction);
}

//  The terrain's id, reading and uploading the file the first time a line
//  names it (path as the line gives it, resolved here). A file that cannot
//  be read fails the lines that name it (-1, error naming the file and
//  why), not the batch; only a farm that cannot take the upload stops the
//  batch (its CLI exit code in *rc, after printing why).
static int
s_terrain (s_batch_t *self, const char *given, char id[FF_TERRAIN_ID_HEX], char *error, int *rc)
{
    char path[PATH_MAX];
    s_resolve (self, given, path);
    for (size_t i = 0; i < self->terrain_count; i++)
        if (strcmp (self->terrains[i].path, path) == 0) {
            if (self->terrains[i].error[0]) {
                snprintf (error, FF_ERR_MESSAGE_MAX, "%s", self->terrains[i].error);
                return -1;
            }
            memcpy (id, self->terrains[i].id, FF_TERRAIN_ID_HEX);
            return 0;
        }
    s_terrain_t *grown = realloc (self->terrains, (self->terrain_count + 1) * sizeof *grown);
    if (!grown) {
        snprintf (error, FF_ERR_MESSAGE_MAX, "out of memory");
        return -1;
    }
    self->terrains = grown;
    s_terrain_t *t = &self->terrains[self->terrain_count++];
    memset (t, 0, sizeof *t);
    snprintf (t->path, sizeof t->path, "%s", path);
    ff_err_t err;
    ff_terrain_t *terrain = ff_terrain_read (path, 0, &err);
    if (!terrain) {
        //  the reader's message names the file when it got as far as its
        //  contents; an open failure may name only the errno
        if (strstr (err.message, path))
            snprintf (t->error, sizeof t->error, "terrain: %.480s", err.message);
        else
            snprintf (t->error, sizeof t->error, "terrain %.200s: %.280s", path, err.message);
        snprintf (error, FF_ERR_MESSAGE_MAX, "%s", t->error);
        return -1;
    }
    ff_terrain_id_hex (terrain, t->id);
    cli_progress_t progress;
    cli_progress_init (&progress, "uploading");
    bool uploaded;
    int failed = ff_client_ensure_terrain (self->client, terrain, t->id, &uploaded,
                                           s_upload_progress, &progress, &err);
    cli_progress_done (&progress);
    ff_terrain_destroy (&terrain);
    if (failed) {
        self->terrain_count--;
        *rc = cli_farm_fail (&err);
        snprintf (error, FF_ERR_MESSAGE_MAX, "not run: the terrain could not be uploaded");
        return -1;
    }
    self->last_life = zclock_mono ();
    memcpy (id, t->id, FF_TERRAIN_ID_HEX);
    return 0;
}

//  The farm's version (its broker's, in footfall.status), asked once: what
//  the manifest records as the engine that made an output. A CLI exit code.
static int
s_engine (s_batch_t *self)
{
    if (self->engine[0])
        return CLI_OK;
    ff_buf_t body, reply, text;
    ff_buf_init (&body, 0);
    ff_buf_init (&reply, 0);
    ff_buf_init (&text, 0);
    ff_err_t err;
    bool ok = false;
    ff_proto_failure_t failure;
    int rc = CLI_OK;
    if (ff_proto_status_request_encode (&body)
        || ff_client_call (self->client, FF_SERVICE_STATUS, NULL, &body, &reply, &err))
        rc = cli_farm_fail (&err);
    else if (ff_client_reply_status (&reply, &ok, &failure, &err)
             || ff_mp_to_json (reply.data, reply.length, &text, &err))
        rc = cli_fail (CLI_INTERNAL, "the farm's status is malformed: %s", err.message);
    else if (!ok)
        rc = cli_farm_refused (&failure);
    else {
        json_t *status = json_loadb (text.data, text.length, 0, NULL);
        json_t *version = json_object_get (json_object_get (status, "broker"), "version");
        snprintf (self->engine, sizeof self->engine, "%s",
                  json_is_string (version) && *json_string_value (version)
                      ? json_string_value (version)
                      : "?");
        json_decref (status);
    }
    ff_buf_free (&body);
    ff_buf_free (&reply);
    ff_buf_free (&text);
    self->last_life = zclock_mono ();
    return rc;
}

//  The rig's canonical JSON, loading it the first time a line names it.
static const s_rig_t *
s_rig (s_batch_t *self, const char *spec, char *error)
{
    for (size_t i = 0; i < self->rig_count; i++)
        if (strcmp (self->rigs[i].spec, spec) == 0)
            return &self->rigs[i];
    ff_rig_t *rig = calloc (1, sizeof *rig);
    s_rig_t *grown = realloc (self->rigs, (self->rig_count + 1) * sizeof *grown);
    if (!rig || !grown) {
        free (rig);
        snprintf (error, FF_ERR_MESSAGE_MAX, "out of memory");
        return NULL;
    }
    self->rigs = grown;
    ff_err_t err;
    struct stat info;
    ff_rig_template_t kind;
    char path[PATH_MAX];
    s_resolve (self, spec, path);
    int rc = stat (path, &info) != 0 && ff_rig_template_from_name (spec, &kind) == 0
                 ? ff_rig_template (rig, kind, 1.0, &err)
                 : ff_rig_load (rig, path, &err);
    if (rc) {
        snprintf (error, FF_ERR_MESSAGE_MAX, "%s", err.message);
        free (rig);
        return NULL;
    }
    ff_buf_t json;
    ff_buf_init (&json, 0);
    ff_rig_write_json (rig, &json);
    free (rig);
    s_rig_t *r = &self->rigs[self->rig_count++];
    snprintf (r->spec, sizeof r->spec, "%s", spec);
    r->json = ff_buf_take (&json, &r->length);
    return r;
}

//  Fill a walk request's parameters from a line's keys. -1 with error naming
//  the key.
static int
s_params (json_t *line, ff_proto_walk_request_t *request, ff_vec3 **path, char *error)
{
    ff_walk_params_t *p = &request->params;
    const char *key;
    json_t *value;
    json_object_foreach (line, key, value)
    {
        if (!strcmp (key, "terrain") || !strcmp (key, "rig") || !strcmp (key, "out")
            || !strcmp (key, "format") || !strcmp (key, "job"))
            continue;
        bool number = json_is_number (value);
        double v = number ? json_number_value (value) : 0;
        if (!strcmp (key, "steps") && json_is_integer (value))
            p->steps = (int) json_integer_value (value);
        else if (!strcmp (key, "frames_per_step") && json_is_integer (value))
            p->frames_per_step = (int) json_integer_value (value);
        else if (number && !strcmp (key, "step_length"))
            p->step_length = v;
        else if (number && !strcmp (key, "step_height"))
            p->step_height = v;
        else if (number && !strcmp (key, "start_frame"))
            p->start_frame = v;
        else if (number && !strcmp (key, "fps"))
            p->fps = v;
        else if (number && !strcmp (key, "turn"))
            p->turn = v;
        else if (number && !strcmp (key, "max_turn"))
            p->max_turn = v;
        else if (number && !strcmp (key, "slope_adapt"))
            p->slope_adapt = v;
        else if (number && !strcmp (key, "key_tolerance"))
            p->key_tolerance = v;
        else if (!strcmp (key, "style") && json_is_string (value)) {
            ff_style_t style;
            if (ff_style_from_name (json_string_value (value), &style)) {
                snprintf (error, FF_ERR_MESSAGE_MAX, "\"style\": '%.20s' is not natural or thesis",
                          json_string_value (value));
                return -1;
            }
            p->style = (int) style;
        } else if (!strcmp (key, "at")) {
            if (s_vector (value, key, &p->at, error))
                return -1;
            p->has_at = true;
        } else if (!strcmp (key, "facing")) {
            if (s_vector (value, key, &p->facing, error))
                return -1;
            p->has_facing = true;
        } else if (!strcmp (key, "up")) {
            if (s_vector (value, key, &p->up, error))
                return -1;
            p->has_up = true;
        } else if (!strcmp (key, "path") && json_is_array (value)
                   && json_array_size (value) <= FF_WALK_MAX_WAYPOINTS) {
            size_t n = json_array_size (value);
            *path = calloc (n ? n : 1, sizeof **path);
            if (!*path) {
                snprintf (error, FF_ERR_MESSAGE_MAX, "out of memory");
                return -1;
            }
            for (size_t w = 0; w < n; w++)
                if (s_vector (json_array_get (value, w), "path", &(*path)[w], error))
                    return -1;
            p->path = *path;
            p->path_count = (int) n;
            if (!json_object_get (line, "steps"))
                p->steps = 10000;
        } else {
            snprintf (error, FF_ERR_MESSAGE_MAX, "\"%.60s\" is not a job key, or not of its type",
                      key);
            return -1;
        }
    }
    return 0;
}

static const char *
s_string (json_t *line, const char *key)
{
    json_t *value = json_object_get (line, key);
    return json_is_string (value) ? json_string_value (value) : NULL;
}

//  Turn one line into a job (or a failed job, with its error). A CLI exit
//  code only for what stops the whole batch (the farm unreachable).
static int
s_read_job (s_batch_t *self, s_job_t *job, const char *text, size_t length)
{
    json_error_t parse_error;
    json_t *line = json_loadb (text, length, JSON_REJECT_DUPLICATES, &parse_error);
    ff_proto_walk_request_t request = {.params = ff_walk_params_default ()};
    ff_vec3 *path = NULL;
    int rc = CLI_OK;
    const char *terrain = line ? s_string (line, "terrain") : NULL;
    const char *rig_spec = line ? s_string (line, "rig") : NULL;
    const char *format_name = line ? s_string (line, "format") : NULL;
    const char *out = line ? s_string (line, "out") : NULL;
    const char *given = line ? s_string (line, "job") : NULL;
    const s_rig_t *rig = NULL;
    job->state = S_FAILED;
    if (!line)
        snprintf (job->error, sizeof job->error, "not JSON: %s", parse_error.text);
    else if (!json_is_object (line))
        snprintf (job->error, sizeof job->error, "a job must be a JSON object");
    else if (!terrain || !rig_spec)
        snprintf (job->error, sizeof job->error, "\"terrain\" and \"rig\" (strings) are required");
    else if (given && !ff_proto_job_id_is_valid (given))
        snprintf (job->error, sizeof job->error, "\"job\": '%.64s' is not a job id", given);
    else if (format_name && ff_walk_format_from_name (format_name, &request.format))
        snprintf (job->error, sizeof job->error,
                  "\"format\": '%.20s' is not json, mel, anim, csv, svg, usda, gltf or glb",
                  format_name);
    else if (!format_name && out && cli_format_of_output (out, &request.format) < 0)
        snprintf (job->error, sizeof job->error, "\"out\": '%.60s': %s", out, CLI_USD_AS_TEXT);
    else if (out && (strchr (out, '/') || !strcmp (out, "..") || !*out))
        snprintf (job->error, sizeof job->error, "\"out\": '%.60s' must be a plain file name", out);
    else if (out && !strcmp (out, CLI_MANIFEST_NAME))
        snprintf (job->error, sizeof job->error, "\"out\": '%s' is the batch's manifest",
                  CLI_MANIFEST_NAME);
    else if (s_params (line, &request, &path, job->error) == 0
             && (rig = s_rig (self, rig_spec, job->error))
             && s_terrain (self, terrain, request.terrain, job->error, &rc) == 0
             && (rc = s_engine (self)) == CLI_OK) {
        if (!format_name && out && cli_format_of_output (out, &request.format) == 0)
            request.format = FF_FORMAT_JSON;
        //  the id: given, or the hash of what the job is, so a run again
        //  asks for the same job and finds the broker's recent result
        if (given)
            snprintf (job->job, sizeof job->job, "%s", given);
        else {
            uint8_t digest[16];
            crypto_generichash_state state;
            crypto_generichash_init (&state, NULL, 0, sizeof digest);
            crypto_generichash_update (&state, (const uint8_t *) text, length);
            crypto_generichash_update (&state, (const uint8_t *) request.terrain, 64);
            crypto_generichash_update (&state, (const uint8_t *) rig->json, rig->length);
            crypto_generichash_final (&state, digest, sizeof digest);
            sodium_bin2hex (job->job, sizeof job->job, digest, sizeof digest);
        }
        char name[PATH_MAX];
        if (out)
            snprintf (name, sizeof name, "%s/%s", self->directory, out);
        else
            snprintf (name, sizeof name, "%s/%s.%s", self->directory, job->job,
                      ff_walk_format_name (request.format));
        job->out_path = strdup (name);
        job->out_name = job->out_path ? job->out_path + strlen (self->directory) + 1 : NULL;
        job->request = cli_manifest_request (line, ff_walk_format_name (request.format),
                                             request.terrain, rig->json, rig->length);
        memcpy (job->terrain, request.terrain, FF_TERRAIN_ID_HEX);
        memcpy (request.job, job->job, FF_JOB_ID_MAX);
        snprintf (request.client, sizeof request.client, "%s", ff_client_name (self->client));
        request.rig = rig->json;
        request.rig_length = rig->length;
        request.path = path;
        ff_buf_init (&job->body, 0);
        struct stat info;
        if (!job->out_path || !job->request)
            snprintf (job->error, sizeof job->error, "out of memory");
        else if (stat (job->out_path, &info) == 0
                 && cli_manifest_matches (self->manifest, job->out_name, job->request, job->terrain,
                                          self->engine))
            job->state = S_SKIPPED; //  made from this very job: nothing to do
        else if (ff_proto_walk_request_encode (&request, &job->body))
            snprintf (job->error, sizeof job->error, "the job is too large to send");
        else
            job->state = S_PENDING;
    }
    free (path);
    json_decref (line);
    return rc;
}

static int
s_read_jobs (s_batch_t *self, const char *path)
{
    FILE *file = strcmp (path, "-") == 0 ? stdin : fopen (path, "rb");
    if (!file)
        return cli_fail (CLI_NOINPUT, "%s: %s", path, strerror (errno));
    char *line = NULL;
    size_t capacity = 0, number = 0;
    ssize_t length;
    int rc = CLI_OK;
    while (rc == CLI_OK && !s_interrupted && (length = getline (&line, &capacity, file)) >= 0) {
        number++;
        if (strspn (line, " \t\r\n") == (size_t) length)
            continue;
        if (self->count == S_MAX_JOBS) {
            rc = cli_fail (CLI_DATA, "%s: more than %d jobs", path, S_MAX_JOBS);
            break;
        }
        if (self->count % 1024 == 0) {
            s_job_t *grown = realloc (self->jobs, (self->count + 1024) * sizeof *grown);
            if (!grown) {
                rc = cli_fail (CLI_INTERNAL, "out of memory");
                break;
            }
            self->jobs = grown;
        }
        s_job_t *job = &self->jobs[self->count++];
        memset (job, 0, sizeof *job);
        job->line = number;
        rc = s_read_job (self, job, line, (size_t) length);
    }
    bool failed = ferror (file);
    free (line);
    if (file != stdin)
        fclose (file);
    if (rc == CLI_OK && failed)
        rc = cli_fail (CLI_NOINPUT, "%s: read error", path);
    return rc;
}

//  -------------------------------------------------------------------------
//  Running them

static s_job_t *
s_find (s_batch_t *self, const char *id)
{
    for (size_t i = 0; i < self->count; i++)
        if (self->jobs[i].state == S_IN_FLIGHT && strcmp (self->jobs[i].job, id) == 0)
            return &self->jobs[i];
    return NULL;
}

static void
s_settle (s_batch_t *self, const ff_buf_t *reply)
{
    ff_proto_walk_reply_t answer = {0};
    ff_proto_limits_t limits = ff_proto_limits_default ();
    ff_err_t err;
    if (ff_proto_walk_reply_decode (&answer, reply->data, reply->length, &limits, &err)) {
        ff_proto_walk_reply_free (&answer);
        return; //  not a walk reply we can read: its job will time out and be sent again
    }
    s_job_t *job = s_find (self, answer.job);
    int64_t now = zclock_mono ();
    self->last_reply = now;
    if (job && answer.ok) {
        ff_buf_t output = {.data = answer.output, .length = answer.output_length};
        if (cli_write_output (job->out_path, &output) != CLI_OK) {
            job->state = S_FAILED;
            snprintf (job->error, sizeof job->error, "%s: cannot write", job->out_path);
        } else if (cli_manifest_record (self->manifest, job->out_name, job->request, job->terrain,
                                        self->engine, job->error))
            job->state = S_FAILED; //  written, but a run again could not trust it
        else
            job->state = S_DONE;
    } else if (job
               && (answer.failure.code == FF_PROTO_BUSY
                   || answer.failure.code == FF_PROTO_SHUTTING_DOWN)) {
        //  Again, a little later, with the same id; but a farm that stays
        //  busy as long as every attempt's time put together is failed.
        if (!job->busy_since)
            job->busy_since = now;
        if (now - job->busy_since > (int64_t) self->timeout_ms * self->attempts) {
            job->state = S_FAILED;
            snprintf (job->error, sizeof job->error, "%.40s for %.3g s: %.400s",
                      ff_proto_error_name (answer.failure.code), (now - job->busy_since) / 1000.0,
                      answer.failure.message);
        } else {
            job->state = S_PENDING;
            job->not_before = now + S_BUSY_DELAY_MS;
            job->attempts = 0;
        }
    } else if (job) {
        job->state = S_FAILED;
        snprintf (job->error, sizeof job->error, "%.40s: %.400s",
                  ff_proto_error_name (answer.failure.code), answer.failure.message);
    }
    ff_proto_walk_reply_free (&answer);
}

static size_t
s_count (const s_batch_t *self, s_state_t state)
{
    size_t n = 0;
    for (size_t i = 0; i < self->count; i++)
        n += self->jobs[i].state == state;
    return n;
}

//  Fail every job not settled yet with why, and count them.
static size_t
s_fail_unsettled (s_batch_t *self, const char *why)
{
    size_t left = 0;
    for (size_t i = 0; i < self->count; i++) {
        s_job_t *job = &self->jobs[i];
        if (job->state != S_IN_FLIGHT && job->state != S_PENDING)
            continue;
        job->state = S_FAILED;
        snprintf (job->error, sizeof job->error, "%s", why);
        left++;
    }
    return left;
}

//  The broker has answered nothing for a whole timeout x attempts: every
//  job not yet settled fails, the batch says why once, and it ends (69).
//  The in-flight jobs share this one clock, so a gone broker costs one
//  timeout x attempts, not that for each job or each window of jobs.
static int
s_give_up (s_batch_t *self, int64_t silence_ms)
{
    size_t left = s_fail_unsettled (self, "not done: the broker is silent");
    return cli_fail (CLI_UNAVAILABLE,
                     "batch: the broker at %s has answered nothing for %.1f s (--timeout %.3g s "
                     "x %d attempts); giving up on the %zu job%s not done",
                     self->endpoint, silence_ms / 1000.0, self->timeout_ms / 1000.0, self->attempts,
                     left, left == 1 ? "" : "s");
}

//  Send what may be sent, take the replies that come, resend what timed
//  out, until every job is done, skipped or failed. A job late while the
//  farm has answered others since it was sent is queued behind them on a
//  live farm: it is sent again (a retry joins the queued job, so it still
//  runs once) without using up an attempt. Only a farm silent for a whole
//  timeout uses attempts up, so a deep queue is not mistaken for a dead
//  farm.
static int
s_run (s_batch_t *self, size_t in_flight)
{
    cli_progress_t progress;
    cli_progress_init (&progress, "batch");
    ff_buf_t reply;
    ff_buf_init (&reply, 0);
    int rc = CLI_OK;
    size_t total = self->count;
    self->last_life = zclock_mono ();
    for (;;) {
        int64_t now = zclock_mono ();
        size_t flying = s_count (self, S_IN_FLIGHT), pending = 0;
        int64_t silence = now - self->last_life;
        if (flying && silence >= (int64_t) self->timeout_ms * self->attempts) {
            rc = s_give_up (self, silence);
            break;
        }
        if (s_interrupted)
            break;
        bool silent = flying > 0;
        for (size_t i = 0; i < self->count; i++) {
            s_job_t *job = &self->jobs[i];
            if (job->state == S_IN_FLIGHT && now >= job->deadline) {
                if (self->last_reply > job->sent_at) {
                    job->attempts--; //  counted again when it is sent below
                    job->state = S_PENDING;
                } else if (job->attempts >= self->attempts) {
                    job->state = S_FAILED;
                    snprintf (job->error, sizeof job->error, "no reply after %d attempts of %.3g s",
                              job->attempts, self->timeout_ms / 1000.0);
                    flying--;
                } else
                    job->state = S_PENDING; //  sent again below
            } else if (job->state == S_IN_FLIGHT)
                silent = false;
        }
        if (silent && flying && now - self->last_reply >= self->timeout_ms)
            ff_client_reconnect (self->client); //  nothing came back at all: a new socket
        for (size_t i = 0; i < self->count && flying < in_flight; i++) {
            s_job_t *job = &self->jobs[i];
            if (job->state != S_PENDING || job->not_before > now)
                continue;
            ff_err_t err;
            if (ff_client_send (self->client, FF_SERVICE_WALK, &job->body, &err) == 0) {
                job->state = S_IN_FLIGHT;
                job->attempts++;
                job->sent_at = now;
                job->deadline = now + self->timeout_ms;
                flying++;
            }
        }
        for (size_t i = 0; i < self->count; i++)
            pending += self->jobs[i].state == S_PENDING;
        size_t settled = total - flying - pending;
        cli_progress_update (&progress, total ? (double) settled / (double) total : 1);
        if (flying == 0 && pending == 0)
            break;
        char service[64];
        ff_err_t err;
        int got =
            ff_client_recv (self->client, flying ? 100 : S_BUSY_DELAY_MS, &reply, service, &err);
        if (got == 0)
            self->last_life = zclock_mono (); //  any reply: the broker is there
        if (got == 0 && strcmp (service, FF_SERVICE_WALK) == 0)
            s_settle (self, &reply);
    }
    cli_progress_done (&progress);
    ff_buf_free (&reply);
    return rc;
}

int
cli_cmd_batch (int argc, char **argv)
{
    static const struct option options[] = {
        {"server", required_argument, 0, 's'},  {"timeout", required_argument, 0, 'T'},
        {"retries", required_argument, 0, 'R'}, {"in-flight", required_argument, 0, 'n'},
        {"output", required_argument, 0, 'o'},  CLI_CURVE_OPTIONS,
        {"help", no_argument, 0, 'h'},          {0, 0, 0, 0}};
    cli_server_t server = CLI_SERVER_DEFAULTS;
    const char *directory = NULL;
    long in_flight = 16;
    int c;
    opterr = 0;
    optind = 1;
    while ((c = getopt_long (argc, argv, ":o:h", options, NULL)) != -1) {
        switch (c) {
            case 's':
                server.endpoint = optarg;
                break;
            case 'T':
                if (cli_server_timeout (S_COMMAND, optarg, &server))
                    return CLI_USAGE;
                break;
            case 'R':
                if (cli_server_retries (S_COMMAND, optarg, &server))
                    return CLI_USAGE;
                break;
            case 'n':
                if (cli_parse_int (S_COMMAND, "--in-flight", optarg, 1, 10000, &in_flight))
                    return CLI_USAGE;
                break;
            case 'o':
                directory = optarg;
                break;
            case 'h':
                cli_help (S_COMMAND, stdout);
                return CLI_OK;
            case ':':
                return cli_usage (S_COMMAND, "%s needs a value", argv[optind - 1]);
            default:
                if (cli_server_curve_option (c, optarg, &server))
                    break;
                return cli_unknown_option (S_COMMAND, options, argv[optind - 1]);
        }
    }
    if (optind + 1 != argc)
        return cli_usage (S_COMMAND, "expected one JOBS.jsonl file");
    if (!server.endpoint)
        return cli_usage (S_COMMAND, "--server ENDPOINT is required");
    if (!directory)
        return cli_usage (S_COMMAND, "-o DIR is required");
    if (mkdir (directory, 0777) != 0 && errno != EEXIST)
        return cli_fail (CLI_CANTCREAT, "%s: %s", directory, strerror (errno));
    int rc = CLI_OK;
    s_batch_t batch = {.directory = directory,
                       .endpoint = server.endpoint,
                       .attempts = server.attempts,
                       .timeout_ms = cli_timeout_ms (&server)};
    const char *jobs_path = argv[optind];
    const char *slash = strrchr (jobs_path, '/');
    if (strcmp (jobs_path, "-") == 0)
        batch.base[0] = 0;
    else if (!slash)
        snprintf (batch.base, sizeof batch.base, ".");
    else if (slash == jobs_path)
        snprintf (batch.base, sizeof batch.base, "/");
    else
        snprintf (batch.base, sizeof batch.base, "%.*s", (int) (slash - jobs_path), jobs_path);
    //  ^C ends the batch with its summary (after cli_connect, which puts
    //  the default action back)
    struct sigaction on_interrupt = {.sa_handler = s_on_interrupt}, before;
    sigemptyset (&on_interrupt.sa_mask);
    batch.manifest = cli_manifest_new (directory, &rc);
    if (batch.manifest)
        batch.client = cli_connect (&server, &rc);
    s_interrupted = 0;
    sigaction (SIGINT, &on_interrupt, &before);
    if (batch.client)
        rc = s_read_jobs (&batch, argv[optind]);
    if (batch.client && rc == CLI_OK)
        rc = s_run (&batch, (size_t) in_flight);
    if (s_interrupted) {
        size_t left = s_fail_unsettled (&batch, "not done: interrupted");
        rc = cli_fail (S_INTERRUPTED, "batch: interrupted; %zu job%s not done", left,
                       left == 1 ? "" : "s");
    }
    sigaction (SIGINT, &before, NULL);
    size_t done = s_count (&batch, S_DONE), skipped = s_count (&batch, S_SKIPPED);
    size_t failed = s_count (&batch, S_FAILED);
    if (batch.client)
        fprintf (stderr,
                 "footfall batch: %zu job%s: %zu written, %zu skipped (already there), "
                 "%zu failed\n",
                 batch.count, batch.count == 1 ? "" : "s", done, skipped, failed);
    for (size_t i = 0; i < batch.count; i++)
        if (batch.jobs[i].state == S_FAILED)
            fprintf (stderr, "  line %zu%s%s: %s\n", batch.jobs[i].line,
                     batch.jobs[i].job[0] ? " job " : "", batch.jobs[i].job, batch.jobs[i].error);
    for (size_t i = 0; i < batch.count; i++) {
        free (batch.jobs[i].out_path);
        free (batch.jobs[i].request);
        ff_buf_free (&batch.jobs[i].body);
    }
    for (size_t i = 0; i < batch.rig_count; i++)
        free (batch.rigs[i].json);
    free (batch.jobs);
    free (batch.rigs);
    free (batch.terrains);
    ff_client_destroy (&batch.client);
    cli_manifest_destroy (&batch.manifest);
    if (rc == CLI_OK && failed)
        rc = CLI_DATA;
    return rc;
}
