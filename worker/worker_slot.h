/*  worker_slot.h - one connection to the broker: a connection thread that
    runs the jobs, and a watch thread that keeps the connection while they run.

    The connection thread (this actor) owns the DEALER to the broker: it
    sends READY, heartbeats whenever it has sent nothing else for an
    interval, declares the broker gone after `liveness` silent intervals or
    on its DISCONNECT, and then connects again on a new socket with a new
    READY, so the worker outlives broker restarts by itself. It runs each
    REQUEST itself, as it receives it, and sends the result as FINAL: no
    hand-over to another thread and back (two thread wake-ups a job, on the
    path of every reply). While a job runs, the watch thread does the rest
    of the connection's work (heartbeats, liveness, a second REQUEST refused
    at once, STOP and $TERM), so heartbeats flow however long a job takes.

    Every connection has a generation, and a job remembers the one it came
    on: a result for a connection that has since been replaced is dropped
    (the broker has requeued that job). A replacement connection is opened
    only once the job in hand is done, so the broker never hands work to a
    connection that cannot start it.

    Commands on the actor's pipe: "STOP" says DISCONNECT and closes the
    connection for good (worker_destroy sends it to every slot before
    waiting for any); "$TERM" ends the actor after waiting for the job in
    hand (zactor_destroy).
*/
#ifndef WORKER_SLOT_H_INCLUDED
#define WORKER_SLOT_H_INCLUDED

#include "worker_context.h"

#include <czmq.h>

//  Start connection number `index` of the worker. NULL when the threads
//  cannot start.
zactor_t *worker_slot_new (worker_context_t *ctx, int index);

#endif
