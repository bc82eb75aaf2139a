/*  farm_bench.h - `make bench`, the farm's part: the broker, workers and
    client measured beside a raw ZeroMQ round trip, in one run, on loopback
    TCP. farm_bench.c says what each row measures.
*/
#ifndef FARM_BENCH_H_INCLUDED
#define FARM_BENCH_H_INCLUDED

#include <stdbool.h>

//  Run every farm row once in this process: an echo peer, a broker (its
//  store in a temporary directory, removed at the end) and in-process
//  workers, all on tcp://127.0.0.1 with ports the system picks. Prints
//  progress on stderr and the table on stdout, and writes the JSON to
//  json_path when it is not NULL (a failed row's values are null there).
//  quick: a smaller terrain and shorter rows. Returns 0 when every row
//  measured, 1 when a row failed (each failure is named on stderr) or the
//  JSON could not be written. Missed targets never fail a run.
int farm_bench_run (const char *json_path, bool quick);

#endif
