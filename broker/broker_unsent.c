/*  broker_unsent.c - the reply bytes each connection has not taken yet. */
#include "broker_unsent.h"

#include <czmq.h>
#include <stdatomic.h>
#include <stdlib.h>

//  A count shared by the table (one reference) and every message counted
//  against it (one each); whoever drops the last frees it.
typedef struct
{
    atomic_uint_fast64_t bytes;
    atomic_uint refs;
} s_count_t;

//  What a message's free function needs: its counts, its size, and the
//  received message whose bytes it shares (NULL: its bytes are malloc'ed).
typedef struct
{
    s_count_t *connection, *total;
    size_t size;
    zmq_msg_t *shared;
} s_given_t;

struct _broker_unsent_t
{
    zhashx_t *connections; //  key -> s_count_t (the table's reference)
    s_count_t *total;      //  the table's reference
};

static s_count_t *
s_count_new (void)
{
    s_count_t *count = malloc (sizeof *count);
    if (count) {
        atomic_init (&count->bytes, 0);
        atomic_init (&count->refs, 1);
    }
    return count;
}

static void
s_count_drop (s_count_t *count)
{
    if (count && atomic_fetch_sub (&count->refs, 1) == 1)
        free (count);
}

//  The hash table's destructor: the table's reference goes.
static void
s_count_destroy (void **item_p)
{
    s_count_drop (*item_p);
    *item_p = NULL;
}

//  Called by ZeroMQ, on its I/O thread, when a counted message is done.
static void
s_free_given (void *data, void *hint)
{
    s_given_t *given = hint;
    if (given->shared) {
        zmq_msg_close (given->shared); //  a reference count, atomic in libzmq
        free (given->shared);
    } else
        free (data);
    atomic_fetch_sub (&given->connection->bytes, given->size);
    atomic_fetch_sub (&given->total->bytes, given->size);
    s_count_drop (given->connection);
    s_count_drop (given->total);
    free (given);
}

broker_unsent_t *
broker_unsent_new (void)
{
    broker_unsent_t *self = calloc (1, sizeof *self);
    if (!self || !(self->connections = zhashx_new ()) || !(self->total = s_count_new ())) {
        broker_unsent_destroy (&self);
        return NULL;
    }
    zhashx_set_destructor (self->connections, s_count_destroy);
    return self;
}

void
broker_unsent_destroy (broker_unsent_t **self_p)
{
    if (!self_p || !*self_p)
        return;
    broker_unsent_t *self = *self_p;
    zhashx_destroy (&self->connections);
    s_count_drop (self->total);
    free (self);
    *self_p = NULL;
}

uint64_t
broker_unsent_of (broker_unsent_t *self, const char *key)
{
    s_count_t *count = zhashx_lookup (self->connections, key);
    return count ? atomic_load (&count->bytes) : 0;
}

uint64_t
broker_unsent_total (const broker_unsent_t *self)
{
    return atomic_load (&self->total->bytes);
}

//  Make *msg of data, counted against key; shared is the message data
//  belongs to, or NULL when data is malloc'ed. Either is released on
//  failure too.
static int
s_counted (broker_unsent_t *self, const char *key, zmq_msg_t *msg, void *data, size_t size,
           zmq_msg_t *shared)
{
    zmq_msg_init (msg);
    s_count_t *count = zhashx_lookup (self->connections, key);
    if (!count && (count = s_count_new ()) && zhashx_insert (self->connections, key, count)) {
        s_count_drop (count);
        count = NULL;
    }
    s_given_t *given = count ? malloc (sizeof *given) : NULL;
    if (!given) {
        if (shared) {
            zmq_msg_close (shared);
            free (shared);
        } else
            free (data);
        return -1;
    }
    *given = (s_given_t){count, self->total, size, shared};
    //  The references and bytes are the message's before ZeroMQ may free it.
    atomic_fetch_add (&count->refs, 1);
    atomic_fetch_add (&self->total->refs, 1);
    atomic_fetch_add (&count->bytes, size);
    atomic_fetch_add (&self->total->bytes, size);
    zmq_msg_close (msg);
    if (zmq_msg_init_data (msg, data, size, s_free_given, given) == 0)
        return 0;
    s_free_given (data, given);
    zmq_msg_init (msg);
    return -1;
}

int
broker_unsent_msg (broker_unsent_t *self, const char *key, zmq_msg_t *msg, void *data, size_t size)
{
    return s_counted (self, key, msg, data, size, NULL);
}

int
broker_unsent_share (broker_unsent_t *self, const char *key, zmq_msg_t *msg, zmq_msg_t *frame)
{
    zmq_msg_t *shared = malloc (sizeof *shared);
    if (!shared || zmq_msg_init (shared) || zmq_msg_copy (shared, frame)) {
        free (shared);
        zmq_msg_init (msg);
        return -1;
    }
    //  The bytes stay where they are (a heap message's do not move; a
    //  short one's are inside *shared, which does not move either).
    return s_counted (self, key, msg, zmq_msg_data (shared), zmq_msg_size (shared), shared);
}

void
broker_unsent_sweep (broker_unsent_t *self)
{
    //  Deleting while iterating a zhashx is not allowed: gather, then delete.
    enum
    {
        S_BATCH = 64
    };
    const char *idle[S_BATCH];
    size_t found;
    do {
        found = 0;
        for (s_count_t *count = zhashx_first (self->connections); count && found < S_BATCH;
             count = zhashx_next (self->connections))
            if (atomic_load (&count->bytes) == 0)
                idle[found++] = zhashx_cursor (self->connections);
        for (size_t i = 0; i < found; i++)
            zhashx_delete (self->connections, idle[i]);
    } while (found == S_BATCH);
}
