/*  broker_status.h - the services the broker answers about itself:
    footfall.status (PROTOCOL.md §4.5) and mmi.service (RFC 8, §4.6).

    The status reply is written from what the other modules say of
    themselves (jobs, workers, the store) with ff_mp_write_*; nothing here
    keeps state.
*/
#ifndef BROKER_STATUS_H_INCLUDED
#define BROKER_STATUS_H_INCLUDED

#include "broker_jobs.h"
#include "broker_store.h"
#include "broker_workers.h"
#include "ff_buf.h"
#include "ff_proto.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

//  What the status reply is made of.
typedef struct
{
    const char *endpoint; //  the bound endpoint
    double uptime_s;
    bool shutting_down;
    uint64_t cache_hits;   //  jobs routed to a worker holding their terrain
    uint64_t cache_misses; //  jobs routed elsewhere
    uint64_t unsent_bytes; //  reply bytes given to ZeroMQ, not yet written out
    broker_jobs_t *jobs;
    broker_workers_t *workers;
    broker_store_t *store;
} broker_status_source_t;

//  Write the status reply: v, ok, broker, jobs, cache, workers, clients.
//  -1 when the buffer refused the bytes (its limit, or out of memory).
int broker_status_encode (const broker_status_source_t *source, ff_buf_t *out);

//  The mmi.service answer for a service name (length bytes, not
//  terminated): "200" for the broker's own services, and for the job
//  services when at least one worker is connected; "501" for another mmi.
//  name; "404" for anything else.
const char *broker_status_mmi (const void *name, size_t length, size_t workers);

#endif
