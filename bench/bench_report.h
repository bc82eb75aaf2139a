/*  bench_report.h - what a benchmark run measured: named values in the order
    they were measured, the targets they are held to, the table printed for a
    reader and the JSON written for tools.

    A value is a number (NAN when it was not measured, written as null), a
    short text, or an object of named numbers (a curve, such as queries per
    second by point count). The report only records: rows (see
    footfall_bench.c) do the measuring, and a missed target never fails a
    run.
*/
#ifndef BENCH_REPORT_H_INCLUDED
#define BENCH_REPORT_H_INCLUDED

#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>

typedef struct bench_report bench_report_t;

//  A target: the value under `key` compared with `bound_key`'s value, or with
//  `bound` when bound_key is NULL. Missing either value, the target is missed.
typedef struct
{
    const char *name;      //  its name in the JSON's "targets" object
    const char *key;       //  the measured value
    const char *bound_key; //  a peer's value to compare with, or NULL
    double bound;          //  the constant to compare with when bound_key is NULL
    bool at_most;          //  true: key <= bound; false: key >= bound
} bench_target_t;

//  A new, empty report held to `targets` (count of them; the array is
//  borrowed and must outlive the report). NULL when out of memory.
bench_report_t *bench_report_new (const bench_target_t *targets, size_t target_count);

//  Free the report and set *self_p to NULL. Safe on NULL and twice.
void bench_report_destroy (bench_report_t **self_p);

//  Record a number under key (NAN: not measured). unit is a short label for
//  the table ("q/s", "B/pt"), or "" for a plain count; it is borrowed and
//  must be a literal. Setting a key again replaces its value.
void bench_report_number (bench_report_t *self, const char *key, double value, const char *unit);

//  Record a text value under key.
void bench_report_text (bench_report_t *self, const char *key, const char *text);

//  Record one member, name -> value, of the object under key (made on first
//  use; members keep the order they were first set in).
void bench_report_member (bench_report_t *self, const char *key, const char *name, double value,
                          const char *unit);

//  The number under key, or NAN when there is none (or it is not a number).
double bench_report_get (const bench_report_t *self, const char *key);

//  Print the table: one line per value (and per member of an object), with
//  the target each value is held to and PASS or MISS beside it.
void bench_report_print (const bench_report_t *self, FILE *out);

//  Write the report as one JSON object, the values in the order recorded and
//  then "targets": {name: true or false}. Writes to a temporary file beside
//  path and renames it into place, so a reader never sees half a file.
//  Returns 0, or -1 with errno set when the file cannot be written.
int bench_report_write_json (const bench_report_t *self, const char *path);

#endif
