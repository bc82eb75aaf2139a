/*  broker_metrics.h - the farm's status in Prometheus' text exposition
    format 0.0.4, for the dashboard's /metrics.

    It is written from the status JSON (what /status serves and `footfall
    status --json` prints), so the two can never disagree: every metric is
    a field of the status, renamed with the footfall_ prefix and the units
    Prometheus expects (counters end _total, bytes _bytes, seconds
    _seconds). Per worker process and per client the same names carry a
    `worker` or `client` label, its value escaped as the format says.
*/
#ifndef BROKER_METRICS_H_INCLUDED
#define BROKER_METRICS_H_INCLUDED

#include "ff_buf.h"
#include "ff_error.h"

#include <stddef.h>

//  The content type /metrics answers with.
#define BROKER_METRICS_CONTENT_TYPE "text/plain; version=0.0.4; charset=utf-8"

//  Append the metrics of a status (JSON text, size bytes) to out, and
//  footfall_dashboard_snapshot_age_seconds = age_s. 0, or -1 with err when
//  the text is not a status (not JSON, or a field missing or of the wrong
//  type: err names it) or out refused the bytes.
int broker_metrics_render (const char *json, size_t size, double age_s, ff_buf_t *out,
                           ff_err_t *err);

#endif
