/*  broker_unsent.h - the reply bytes each connection has not taken yet.

    MDP has no flow control: a client that asks and never reads leaves its
    replies in the broker's send queue, and ZeroMQ bounds that queue in
    messages, not bytes. So every large reply body to a client (a terrain
    chunk is megabytes for a request of a hundred bytes; a walk, tens of
    kilobytes to tens of megabytes) is given to ZeroMQ with a free
    function, and counted against its connection and against the whole
    broker until ZeroMQ has written it out and frees it. The broker refuses
    new work from a connection past its bound, and terrain chunks past the
    broker's.

    The counts are the only state the I/O thread touches (atomics); the
    table is the broker thread's. A count outlives the table while a message
    of its connection is still queued.
*/
#ifndef BROKER_UNSENT_H_INCLUDED
#define BROKER_UNSENT_H_INCLUDED

#include <stddef.h>
#include <stdint.h>
#include <zmq.h>

typedef struct _broker_unsent_t broker_unsent_t;

//  An empty table. NULL when out of memory.
broker_unsent_t *broker_unsent_new (void);

//  Free the table, null the pointer; messages still queued keep their
//  counts alive until they are freed. Safe on NULL and twice.
void broker_unsent_destroy (broker_unsent_t **self_p);

//  Bytes given for the connection `key` (broker_connection_key) and not
//  yet freed by ZeroMQ; and for every connection.
uint64_t broker_unsent_of (broker_unsent_t *self, const char *key);
uint64_t broker_unsent_total (const broker_unsent_t *self);

//  Make *msg (initialised here) of size bytes of data, malloc'ed and taken:
//  counted against key until ZeroMQ frees the message. 0, or -1 when out of
//  memory (data is freed, *msg is an empty message).
int broker_unsent_msg (broker_unsent_t *self, const char *key, zmq_msg_t *msg, void *data,
                       size_t size);

//  The same for the bytes of a received message (a worker's FINAL, a
//  cached result): *msg shares them (zmq_msg_copy: no copy) and is counted
//  the same way. frame is left as it was.
int broker_unsent_share (broker_unsent_t *self, const char *key, zmq_msg_t *msg, zmq_msg_t *frame);

//  Forget the connections with nothing unsent (a tick's work, so the table
//  holds only connections that are behind).
void broker_unsent_sweep (broker_unsent_t *self);

#endif
