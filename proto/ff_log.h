/*  ff_log.h - the farm programs' log lines: a UTC timestamp, the program's
    name, one line of text, on stderr.

    The broker (broker_log.h) and the worker (worker_log) write through
    this one function, so their lines read alike and can be merged by time.
*/
#ifndef FF_LOG_H_INCLUDED
#define FF_LOG_H_INCLUDED

#include <stdarg.h>

//  Write one log line for `program` ("footfall-broker"). The text is cut at
//  1 KiB, and control characters in it (a peer's bytes quoted in a message)
//  are written as '?', so a log line is always one line. One fprintf, so
//  lines from two threads, or two brokers in one process, do not mix.
void ff_log_line (const char *program, const char *format, va_list args);

#endif
