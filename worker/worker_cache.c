/*  worker_cache.c - the shared grid cache: LRU, reference counts, single flight.

    The entries form one doubly linked list in recency order (most recent at
    the head). Lookups walk it: a cache holds tens of grids, each megabytes
    to gigabytes, so a list beats a hash table for simplicity and gives the
    eviction order for free.
*/
#include "worker_cache.h"

#include <pthread.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef enum
{
    S_LOADING,
    S_READY,
    S_FAILED
} s_state_t;

typedef struct s_entry
{
    char id[FF_TERRAIN_ID_HEX];
    s_state_t state;
    ff_grid_t *grid;            //  when READY
    size_t bytes;               //  ff_grid_memory (grid), when READY
    int refs;                   //  jobs holding the grid, and jobs waiting for its load
    bool linked;                //  in the list (a failed entry leaves it, waiters still hold it)
    ff_proto_failure_t failure; //  when FAILED
    struct s_entry *prev, *next;
} s_entry_t;

struct worker_cache
{
    pthread_mutex_t lock;
    pthread_cond_t loaded; //  broadcast when any load ends
    worker_cache_hooks_t hooks;
    size_t limit;
    size_t bytes; //  of the READY grids
    uint64_t loads;
    s_entry_t *head, *tail;
};

worker_cache_t *
worker_cache_new (size_t limit, const worker_cache_hooks_t *hooks)
{
    worker_cache_t *self = calloc (1, sizeof *self);
    if (!self)
        return NULL;
    pthread_mutex_init (&self->lock, NULL);
    pthread_cond_init (&self->loaded, NULL);
    self->hooks = *hooks;
    self->limit = limit;
    return self;
}

void
worker_cache_destroy (worker_cache_t **self_p)
{
    if (!self_p || !*self_p)
        return;
    worker_cache_t *self = *self_p;
    //  Taken like everywhere else, so the grids' last users (other threads)
    //  visibly happen before their freeing, to a race detector too.
    pthread_mutex_lock (&self->lock);
    for (s_entry_t *entry = self->head, *next; entry; entry = next) {
        next = entry->next;
        ff_grid_destroy (&entry->grid);
        free (entry);
    }
    pthread_mutex_unlock (&self->lock);
    pthread_cond_destroy (&self->loaded);
    pthread_mutex_destroy (&self->lock);
    free (self);
    *self_p = NULL;
}

//  List surgery, with the lock held.
static void
s_unlink (worker_cache_t *self, s_entry_t *entry)
{
    if (entry->prev)
        entry->prev->next = entry->next;
    else
        self->head = entry->next;
    if (entry->next)
        entry->next->prev = entry->prev;
    else
        self->tail = entry->prev;
    entry->prev = entry->next = NULL;
    entry->linked = false;
}

static void
s_push_front (worker_cache_t *self, s_entry_t *entry)
{
    entry->prev = NULL;
    entry->next = self->head;
    if (self->head)
        self->head->prev = entry;
    else
        self->tail = entry;
    self->head = entry;
    entry->linked = true;
}

static s_entry_t *
s_find (worker_cache_t *self, const char *id)
{
    for (s_entry_t *entry = self->head; entry; entry = entry->next)
        if (strcmp (entry->id, id) == 0)
            return entry;
    return NULL;
}

//  Free the least recently used grids no job holds until the cache is
//  within its limit (or nothing more can go). Lock held.
static void
s_shed (worker_cache_t *self)
{
    s_entry_t *entry = self->tail;
    while (self->bytes > self->limit && entry) {
        s_entry_t *prev = entry->prev;
        if (entry->state == S_READY && entry->refs == 0) {
            s_unlink (self, entry);
            self->bytes -= entry->bytes;
            if (self->hooks.evicted)
                self->hooks.evicted (self->hooks.arg, entry->id, entry->bytes);
            ff_grid_destroy (&entry->grid);
            free (entry);
        }
        entry = prev;
    }
}

//  Let go of one reference. A failed entry, out of the list, is freed by
//  the last job that waited on it. Lock held.
static void
s_unref (worker_cache_t *self, s_entry_t *entry)
{
    entry->refs--;
    if (entry->refs > 0)
        return;
    if (!entry->linked)
        free (entry);
    else
        s_shed (self);
}

//  Run the loader for a new entry, without the lock, and publish what it
//  gave. A grid larger than the whole cache is refused here, before it is
//  counted, so it cannot push anything else out. Lock held on entry and on
//  return.
static void
s_load (worker_cache_t *self, s_entry_t *entry)
{
    self->loads++;
    pthread_mutex_unlock (&self->lock);
    ff_proto_failure_t failure = {.code = FF_PROTO_INTERNAL};
    ff_grid_t *grid = self->hooks.load (self->hooks.arg, entry->id, &failure);
    size_t bytes = grid ? ff_grid_memory (grid) : 0;
    if (grid && bytes > self->limit) {
        ff_proto_fail (&failure, FF_PROTO_TOO_LARGE,
                       "terrain %s needs %.1f MB, the cache holds %.1f MB", entry->id,
                       (double) bytes / 1048576.0, (double) self->limit / 1048576.0);
        ff_grid_destroy (&grid);
    }
    pthread_mutex_lock (&self->lock);
    if (grid) {
        entry->grid = grid;
        entry->bytes = bytes;
        entry->state = S_READY;
        self->bytes += bytes;
    } else {
        entry->failure = failure;
        entry->state = S_FAILED;
        s_unlink (self, entry); //  not remembered: the next job tries again
    }
    pthread_cond_broadcast (&self->loaded);
}

const ff_grid_t *
worker_cache_acquire (worker_cache_t *self, const char *id, ff_proto_failure_t *failure)
{
    pthread_mutex_lock (&self->lock);
    s_entry_t *entry = s_find (self, id);
    if (entry) {
        entry->refs++;
        while (entry->state == S_LOADING)
            pthread_cond_wait (&self->loaded, &self->lock);
    } else if ((entry = calloc (1, sizeof *entry))) {
        snprintf (entry->id, sizeof entry->id, "%s", id);
        entry->state = S_LOADING;
        entry->refs = 1;
        s_push_front (self, entry);
        s_load (self, entry);
    } else {
        pthread_mutex_unlock (&self->lock);
        ff_proto_fail (failure, FF_PROTO_INTERNAL, "out of memory");
        return NULL;
    }
    const ff_grid_t *grid = NULL;
    if (entry->state == S_READY) {
        grid = entry->grid;
        s_unlink (self, entry); //  touch: to the front
        s_push_front (self, entry);
        s_shed (self); //  a new grid may have taken the cache past its limit
    } else {
        *failure = entry->failure;
        s_unref (self, entry);
    }
    pthread_mutex_unlock (&self->lock);
    return grid;
}

void
worker_cache_release (worker_cache_t *self, const ff_grid_t *grid)
{
    if (!grid)
        return;
    pthread_mutex_lock (&self->lock);
    for (s_entry_t *entry = self->head; entry; entry = entry->next)
        if (entry->grid == grid) {
            s_unref (self, entry);
            break;
        }
    pthread_mutex_unlock (&self->lock);
}

size_t
worker_cache_limit (const worker_cache_t *self)
{
    return self->limit;
}

int
worker_cache_held (worker_cache_t *self, size_t max, char (**ids)[FF_TERRAIN_ID_HEX], size_t *count,
                   uint64_t *bytes)
{
    pthread_mutex_lock (&self->lock);
    size_t ready = 0;
    for (s_entry_t *entry = self->head; entry; entry = entry->next)
        ready += entry->state == S_READY;
    if (ready > max)
        ready = max;
    *ids = ready ? calloc (ready, sizeof **ids) : NULL;
    *count = 0;
    *bytes = self->bytes;
    if (ready && !*ids) {
        pthread_mutex_unlock (&self->lock);
        return -1;
    }
    for (s_entry_t *entry = self->head; entry && *count < ready; entry = entry->next)
        if (entry->state == S_READY)
            memcpy ((*ids)[(*count)++], entry->id, FF_TERRAIN_ID_HEX);
    pthread_mutex_unlock (&self->lock);
    return 0;
}

uint64_t
worker_cache_loads (worker_cache_t *self)
{
    pthread_mutex_lock (&self->lock);
    uint64_t loads = self->loads;
    pthread_mutex_unlock (&self->lock);
    return loads;
}
