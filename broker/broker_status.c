/*  broker_status.c - footfall.status and mmi.service. */
#include "broker_status.h"

#include "ff_mp.h"
#include "ff_version.h"

#include <stdio.h>
#include <string.h>

static void
s_key_uint (ff_buf_t *out, const char *key, uint64_t value)
{
    ff_mp_write_str (out, key);
    ff_mp_write_uint (out, value);
}

static void
s_write_broker (const broker_status_source_t *source, ff_buf_t *out)
{
    ff_mp_write_str (out, "broker");
    ff_mp_write_map (out, 7);
    ff_mp_write_str (out, "version");
    ff_mp_write_str (out, FF_VERSION);
    ff_mp_write_str (out, "uptime_s");
    ff_mp_write_double (out, source->uptime_s);
    ff_mp_write_str (out, "endpoint");
    ff_mp_write_str (out, source->endpoint ? source->endpoint : "");
    s_key_uint (out, "store_terrains", broker_store_count (source->store));
    s_key_uint (out, "store_bytes", broker_store_bytes (source->store));
    ff_mp_write_str (out, "shutting_down");
    ff_mp_write_bool (out, source->shutting_down);
    s_key_uint (out, "unsent_bytes", source->unsent_bytes);
}

static void
s_write_jobs (const broker_status_source_t *source, ff_buf_t *out)
{
    broker_jobs_stats_t stats;
    broker_jobs_stats (source->jobs, &stats);
    ff_mp_write_str (out, "jobs");
    ff_mp_write_map (out, 6);
    s_key_uint (out, "queued", stats.queued);
    s_key_uint (out, "running", stats.running);
    s_key_uint (out, "done", stats.done);
    s_key_uint (out, "failed", stats.failed);
    s_key_uint (out, "requeued", stats.requeued);
    s_key_uint (out, "rejected_busy", stats.rejected_busy);
}

static void
s_write_cache (const broker_status_source_t *source, ff_buf_t *out)
{
    uint64_t routed = source->cache_hits + source->cache_misses;
    ff_mp_write_str (out, "cache");
    ff_mp_write_map (out, 3);
    s_key_uint (out, "hits", source->cache_hits);
    s_key_uint (out, "misses", source->cache_misses);
    ff_mp_write_str (out, "hit_rate");
    ff_mp_write_double (out, routed ? (double) source->cache_hits / (double) routed : 0.0);
}

static void
s_write_process (const broker_process_info_t *info, void *arg)
{
    ff_buf_t *out = arg;
    ff_mp_write_map (out, 8 + (info->host[0] != '\0') + (info->name[0] != '\0') + (info->pid > 0));
    ff_mp_write_str (out, "worker");
    ff_mp_write_str (out, info->worker);
    if (info->host[0]) {
        ff_mp_write_str (out, "host");
        ff_mp_write_str (out, info->host);
    }
    if (info->name[0]) {
        ff_mp_write_str (out, "name");
        ff_mp_write_str (out, info->name);
    }
    if (info->pid > 0) {
        ff_mp_write_str (out, "pid");
        ff_mp_write_int (out, info->pid);
    }
    ff_mp_write_str (out, "threads");
    ff_mp_write_int (out, info->threads);
    s_key_uint (out, "connections", info->connections);
    s_key_uint (out, "busy", info->busy);
    s_key_uint (out, "jobs_done", info->jobs_done);
    s_key_uint (out, "cache_bytes", info->cache_bytes);
    s_key_uint (out, "cache_limit", info->cache_limit);
    ff_mp_write_str (out, "cached");
    ff_mp_write_array (out, info->cached_count);
    for (size_t i = 0; i < info->cached_count; i++)
        ff_mp_write_str (out, info->cached[i]);
}

static void
s_write_client (const char *client, size_t queued, size_t running, void *arg)
{
    ff_buf_t *out = arg;
    ff_mp_write_map (out, 3);
    ff_mp_write_str (out, "client");
    ff_mp_write_str (out, client);
    s_key_uint (out, "queued", queued);
    s_key_uint (out, "running", running);
}

int
broker_status_encode (const broker_status_source_t *source, ff_buf_t *out)
{
    ff_mp_write_map (out, 7);
    ff_mp_write_str (out, "v");
    ff_mp_write_int (out, FF_PROTO_VERSION);
    ff_mp_write_str (out, "ok");
    ff_mp_write_bool (out, true);
    s_write_broker (source, out);
    s_write_jobs (source, out);
    s_write_cache (source, out);
    ff_mp_write_str (out, "workers");
    ff_mp_write_array (out, broker_workers_processes (source->workers));
    broker_workers_each_process (source->workers, s_write_process, out);
    ff_mp_write_str (out, "clients");
    ff_mp_write_array (out, broker_jobs_clients (source->jobs));
    broker_jobs_each_client (source->jobs, s_write_client, out);
    return out->failed ? -1 : 0;
}

//  -------------------------------------------------------------------------
//  mmi.service

static bool
s_is (const void *name, size_t length, const char *service)
{
    return length == strlen (service) && memcmp (name, service, length) == 0;
}

const char *
broker_status_mmi (const void *name, size_t length, size_t workers)
{
    if (s_is (name, length, FF_SERVICE_TERRAIN) || s_is (name, length, FF_SERVICE_STATUS)
        || s_is (name, length, FF_SERVICE_MMI))
        return "200";
    if (s_is (name, length, FF_SERVICE_WALK) || s_is (name, length, FF_SERVICE_QUERY))
        return workers ? "200" : "404";
    if (length >= 4 && memcmp (name, "mmi.", 4) == 0)
        return "501";
    return "404";
}
