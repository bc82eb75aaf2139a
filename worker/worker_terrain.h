/*  worker_terrain.h - a terrain the process lacks: fetched from the broker's
    store, checked against its id, built into a grid.

    The fetch is an MDP client of footfall.terrain (PROTOCOL.md §4.3) on a
    DEALER socket of its own, made for the fetch and closed after it: "get"
    in chunks of the protocol's chunk size (halved, down to 64 KiB, while
    the store refuses them as too_large), one at a time, each
    awaited with a deadline (fetch_timeout_ms) and given up as soon as the
    worker stops. The file's declared size is checked against the sample
    limit and against the cache (a grid takes at least 28 bytes a sample)
    before anything is allocated for it.
*/
#ifndef WORKER_TERRAIN_H_INCLUDED
#define WORKER_TERRAIN_H_INCLUDED

#include "worker_context.h"

//  The cache's load hook (worker_cache_hooks_t.load); arg is the worker's
//  context. Fetches terrain `id`, parses it (ff_terrain_read_buffer), builds
//  its grid and checks that the grid's content id is `id`. NULL with failure
//  filled: unknown_terrain when the store lacks it, too_large past a limit,
//  shutting_down when the worker stops, internal for a store that does not
//  answer or sends what does not parse or hash to `id`.
ff_grid_t *worker_terrain_load (void *arg, const char *id, ff_proto_failure_t *failure);

//  The least a grid of a terrain file of `size` bytes takes: each sample's
//  float32 point and normal and its index.
size_t worker_terrain_grid_floor (size_t size);

#endif
