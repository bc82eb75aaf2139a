/*  worker_cache.h - the process's built grids, shared by all its threads.

    A map from terrain id to built grid, bounded in bytes (ff_grid_memory),
    least recently used first out. Grids are read-only once built, so any
    number of threads query one grid without locks; only the map itself is
    locked, for the few instructions it takes to find, count and touch an
    entry.

    - Reference counts: a job holds the grid it uses from acquire to release,
      and a grid held is never freed. Eviction takes the least recently used
      grids that no job holds, until the cache is within its limit; while
      jobs hold more than the limit, the cache is over it by what they hold,
      and shrinks as they release.
    - Single flight: the first job to ask for a terrain the cache lacks loads
      it (the loader fetches, parses, checks and builds, outside the lock);
      jobs that ask for it meanwhile wait for that one load (a condition
      variable), and all get its grid or its failure. A failed load is not
      remembered: the next job tries again (the terrain may have been
      uploaded since).
    - A grid larger than the whole cache is refused (too_large) before it
      can evict anything: it would only thrash.
*/
#ifndef WORKER_CACHE_H_INCLUDED
#define WORKER_CACHE_H_INCLUDED

#include "ff_grid.h"
#include "ff_proto.h"

#include <stddef.h>
#include <stdint.h>

typedef struct worker_cache worker_cache_t;

typedef struct
{
    //  Build the grid for terrain `id`, or return NULL with failure filled
    //  (its code is the one the jobs waiting for it answer with). Called
    //  without the cache's lock, by the thread of the job that asked first.
    ff_grid_t *(*load) (void *arg, const char *id, ff_proto_failure_t *failure);
    //  Told of each grid the cache frees to make room (may be NULL). Called
    //  with the cache's lock held: it must not call the cache.
    void (*evicted) (void *arg, const char *id, size_t bytes);
    void *arg;
} worker_cache_hooks_t;

//  A cache of at most `limit` bytes of grids. NULL when out of memory.
worker_cache_t *worker_cache_new (size_t limit, const worker_cache_hooks_t *hooks);

//  Free the cache and every grid in it. No job may hold a grid any more.
void worker_cache_destroy (worker_cache_t **self_p);

//  The grid for terrain `id` (a valid 64-digit id), held for the caller
//  until worker_cache_release. Loads it when the cache lacks it, or waits
//  for the load already under way. NULL with failure filled when the load
//  fails or the grid alone exceeds the cache's limit (too_large).
const ff_grid_t *worker_cache_acquire (worker_cache_t *self, const char *id,
                                       ff_proto_failure_t *failure);

//  Let go of a grid acquire returned; it becomes evictable when no job holds
//  it, and the cache sheds what it holds past its limit.
void worker_cache_release (worker_cache_t *self, const ff_grid_t *grid);

//  The limit given to worker_cache_new.
size_t worker_cache_limit (const worker_cache_t *self);

//  What the cache holds, as the worker report tells it: the bytes of its
//  grids and their terrain ids, most recently used first, at most `max` of
//  them. *ids is allocated (the caller frees it) or NULL when none are
//  listed. -1 when out of memory.
int worker_cache_held (worker_cache_t *self, size_t max, char (**ids)[FF_TERRAIN_ID_HEX],
                       size_t *count, uint64_t *bytes);

//  The loads started so far (each a fetch and a build): for tests and logs.
uint64_t worker_cache_loads (worker_cache_t *self);

#endif
