/*  broker_log.h - the broker's log lines: a UTC timestamp, the program's
    name, one line of text, on stderr.

    The broker is quiet by default: it logs what an operator must see
    (start, stop, a peer dropped for speaking nonsense, an upload refused).
    Per-message lines are written only when the module that logs them was
    made verbose (--verbose); each module keeps its own flag, so there is no
    global switch.
*/
#ifndef BROKER_LOG_H_INCLUDED
#define BROKER_LOG_H_INCLUDED

//  Write one log line (ff_log_line: cut at 1 KiB, control characters as
//  '?', so a log line is always one line).
void broker_log (const char *format, ...) __attribute__ ((format (printf, 1, 2)));

#endif
