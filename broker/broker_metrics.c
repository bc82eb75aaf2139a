/*  broker_metrics.c - the status JSON as Prometheus text (format 0.0.4). */
#include "broker_metrics.h"

#include <jansson.h>
#include <stdio.h>
#include <stdlib.h>
#include <stdbool.h>
#include <string.h>

//  A number of the status: which object (NULL for a worker's or a client's
//  own), which field, and what Prometheus calls it.
typedef struct
{
    const char *section;
    const char *field;
    const char *name;
    const char *type;
    const char *help;
} s_metric_t;

static const s_metric_t s_farm[] = {
    {"broker", "uptime_s", "footfall_broker_uptime_seconds", "gauge",
     "Seconds since the broker started."},
    {"broker", "shutting_down", "footfall_broker_shutting_down", "gauge",
     "1 while the broker drains after SIGTERM, else 0."},
    {"broker", "unsent_bytes", "footfall_broker_unsent_bytes", "gauge",
     "Reply bytes given to ZeroMQ and not yet written out."},
    {"broker", "store_terrains", "footfall_store_terrains", "gauge",
     "Terrains in the broker's store."},
    {"broker", "store_bytes", "footfall_store_bytes", "gauge",
     "Bytes of terrains in the broker's store."},
    {"jobs", "queued", "footfall_jobs_queued", "gauge", "Jobs waiting for a worker."},
    {"jobs", "running", "footfall_jobs_running", "gauge", "Jobs a worker runs now."},
    {"jobs", "done", "footfall_jobs_done_total", "counter", "Jobs answered by a worker."},
    {"jobs", "failed", "footfall_jobs_failed_total", "counter",
     "Jobs answered with an error, or given up after their workers died."},
    {"jobs", "requeued", "footfall_jobs_requeued_total", "counter",
     "Jobs queued again because their worker died or went silent."},
    {"jobs", "rejected_busy", "footfall_jobs_rejected_busy_total", "counter",
     "Jobs refused busy because a queue was full."},
    {"cache", "hits", "footfall_cache_hits_total", "counter",
     "Jobs routed to a worker already holding their terrain's grid."},
    {"cache", "misses", "footfall_cache_misses_total", "counter",
     "Jobs routed to a worker that had to load their terrain."},
    {"cache", "hit_rate", "footfall_cache_hit_ratio", "gauge",
     "Cache hits over jobs routed (0 before the first)."},
};

static const s_metric_t s_worker[] = {
    {NULL, "threads", "footfall_worker_threads", "gauge",
     "Threads of a worker process (its connections to the broker)."},
    {NULL, "connections", "footfall_worker_connections", "gauge",
     "A worker process's connections to the broker."},
    {NULL, "busy", "footfall_worker_busy_connections", "gauge",
     "A worker process's connections running a job."},
    {NULL, "jobs_done", "footfall_worker_jobs_done_total", "counter",
     "Jobs a worker process finished."},
    {NULL, "cache_bytes", "footfall_worker_cache_bytes", "gauge",
     "Bytes of terrain grids a worker process holds."},
    {NULL, "cache_limit", "footfall_worker_cache_limit_bytes", "gauge",
     "The most bytes of grids a worker process may hold."},
    {NULL, "cached", "footfall_worker_cached_terrains", "gauge",
     "Terrains whose grids a worker process holds."},
};

static const s_metric_t s_client[] = {
    {NULL, "queued", "footfall_client_jobs_queued", "gauge", "A client's jobs waiting."},
    {NULL, "running", "footfall_client_jobs_running", "gauge", "A client's jobs running."},
};

#define S_COUNT(array) (sizeof (array) / sizeof (array)[0])

static void
s_header (ff_buf_t *out, const char *name, const char *type, const char *help)
{
    ff_buf_printf (out, "# HELP %s %s\n# TYPE %s %s\n", name, help, name, type);
}

//  A label value as the format wants it: backslash, double quote and line
//  feed escaped; everything else (UTF-8) as it is.
static void
s_label_value (ff_buf_t *out, const char *value)
{
    for (const char *c = value; *c; c++) {
        if (*c == '\\')
            ff_buf_puts (out, "\\\\");
        else if (*c == '"')
            ff_buf_puts (out, "\\\"");
        else if (*c == '\n')
            ff_buf_puts (out, "\\n");
        else
            ff_buf_append (out, c, 1);
    }
}

//  A double in the fewest digits that read back as the same double (1.007,
//  not 1.0069999999999999), as the JSON shows it.
static void
s_real (ff_buf_t *out, double value)
{
    char text[40];
    for (int digits = 15; digits <= 17; digits++) {
        snprintf (text, sizeof text, "%.*g", digits, value);
        if (strtod (text, NULL) == value)
            break;
    }
    ff_buf_puts (out, text);
}

//  A field's value as a sample's number: integers exactly, reals with
//  enough digits to read back the same double, booleans 1 and 0; an array
//  counts its items. -1 with err naming the field when it is none of those.
static int
s_value (ff_buf_t *out, json_t *object, const char *where, const char *field, ff_err_t *err)
{
    json_t *value = json_object_get (object, field);
    if (json_is_integer (value))
        ff_buf_printf (out, "%lld", (long long) json_integer_value (value));
    else if (json_is_real (value))
        s_real (out, json_real_value (value));
    else if (json_is_boolean (value))
        ff_buf_puts (out, json_is_true (value) ? "1" : "0");
    else if (json_is_array (value))
        ff_buf_printf (out, "%zu", json_array_size (value));
    else
        return ff_err_set (err, FF_EINVAL, "the status's %s.%s: %s", where, field,
                           value ? "not a number" : "missing");
    ff_buf_puts (out, "\n");
    return 0;
}

static int
s_farm_metrics (json_t *status, ff_buf_t *out, ff_err_t *err)
{
    json_t *broker = json_object_get (status, "broker");
    json_t *version = json_object_get (broker, "version");
    if (!json_is_string (version))
        return ff_err_set (err, FF_EINVAL, "the status's broker.version: not a string");
    s_header (out, "footfall_broker_info", "gauge", "The broker's version, as a label.");
    ff_buf_puts (out, "footfall_broker_info{version=\"");
    s_label_value (out, json_string_value (version));
    ff_buf_puts (out, "\"} 1\n");
    for (size_t i = 0; i < S_COUNT (s_farm); i++) {
        const s_metric_t *m = &s_farm[i];
        json_t *section = json_object_get (status, m->section);
        if (!json_is_object (section))
            return ff_err_set (err, FF_EINVAL, "the status's %s: not an object", m->section);
        s_header (out, m->name, m->type, m->help);
        ff_buf_printf (out, "%s ", m->name);
        if (s_value (out, section, m->section, m->field, err))
            return -1;
    }
    return 0;
}

//  The labels a worker's samples carry beside its id: who it is, "" for
//  what an older worker does not report (so every sample has the same set).
static const char *const s_worker_labels[] = {"name", "host", "pid", NULL};

static void
s_extra_labels (ff_buf_t *out, json_t *item, const char *const *extra)
{
    for (size_t k = 0; extra && extra[k]; k++) {
        json_t *value = json_object_get (item, extra[k]);
        ff_buf_printf (out, ",%s=\"", extra[k]);
        if (json_is_string (value))
            s_label_value (out, json_string_value (value));
        else if (json_is_integer (value))
            ff_buf_printf (out, "%lld", (long long) json_integer_value (value));
        ff_buf_puts (out, "\"");
    }
}

//  One family for every item of an array of objects (workers or clients),
//  each sample labelled with the item's `label` field, and `extra` ones.
static int
s_labelled_metrics (json_t *items, const char *what, const char *label, const char *const *extra,
                    const s_metric_t *metrics, size_t count, ff_buf_t *out, ff_err_t *err)
{
    size_t i;
    json_t *item;
    json_array_foreach (items, i, item)
    {
        if (!json_is_string (json_object_get (item, label)))
            return ff_err_set (err, FF_EINVAL, "the status's %s[%zu].%s: not a string", what, i,
                               label);
    }
    for (size_t m = 0; m < count; m++) {
        s_header (out, metrics[m].name, metrics[m].type, metrics[m].help);
        json_array_foreach (items, i, item)
        {
            ff_buf_printf (out, "%s{%s=\"", metrics[m].name, label);
            s_label_value (out, json_string_value (json_object_get (item, label)));
            ff_buf_puts (out, "\"");
            s_extra_labels (out, item, extra);
            ff_buf_puts (out, "} ");
            char where[64];
            snprintf (where, sizeof where, "%s[%zu]", what, i);
            if (s_value (out, item, where, metrics[m].field, err))
                return -1;
        }
    }
    return 0;
}

int
broker_metrics_render (const char *json, size_t size, double age_s, ff_buf_t *out, ff_err_t *err)
{
    json_error_t error;
    json_t *status = json_loadb (json, size, 0, &error);
    if (!status)
        return ff_err_set (err, FF_EINVAL, "the status is not JSON: line %d: %s", error.line,
                           error.text);
    json_t *workers = json_object_get (status, "workers");
    json_t *clients = json_object_get (status, "clients");
    int rc = -1;
    if (!json_is_array (workers) || !json_is_array (clients))
        ff_err_set (err, FF_EINVAL, "the status's workers and clients: not arrays");
    else if (s_farm_metrics (status, out, err) == 0
             && s_labelled_metrics (workers, "workers", "worker", s_worker_labels, s_worker,
                                    S_COUNT (s_worker), out, err)
                    == 0
             && s_labelled_metrics (clients, "clients", "client", NULL, s_client,
                                    S_COUNT (s_client), out, err)
                    == 0) {
        s_header (out, "footfall_workers", "gauge",
                  "Worker processes (connections not yet reported count as one).");
        ff_buf_printf (out, "footfall_workers %zu\n", json_array_size (workers));
        s_header (out, "footfall_clients", "gauge", "Clients with jobs queued or running.");
        ff_buf_printf (out, "footfall_clients %zu\n", json_array_size (clients));
        s_header (out, "footfall_dashboard_snapshot_age_seconds", "gauge",
                  "How long ago the broker took the status these metrics show.");
        ff_buf_printf (out, "footfall_dashboard_snapshot_age_seconds %.3f\n", age_s);
        rc = 0;
        if (out->failed)
            rc = ff_err_set (err, FF_ELIMIT, "the metrics are larger than %zu bytes", out->limit);
    }
    json_decref (status);
    return rc;
}
