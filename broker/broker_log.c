/*  broker_log.c - timestamped log lines on stderr. */
#include "broker_log.h"

#include <stdarg.h>
#include <stdio.h>
#include <time.h>

void
broker_log (const char *format, ...)
{
    char text[1024];
    va_list args;
    va_start (args, format);
    vsnprintf (text, sizeof text, format, args);
    va_end (args);
    for (char *c = text; *c; c++)
        if ((unsigned char) *c < 0x20 || *c == 0x7f)
            *c = '?';

    struct timespec now;
    clock_gettime (CLOCK_REALTIME, &now);
    struct tm utc;
    gmtime_r (&now.tv_sec, &utc);
    char stamp[32];
    strftime (stamp, sizeof stamp, "%Y-%m-%dT%H:%M:%S", &utc);
    //  One fprintf, so lines from two brokers in one process do not mix.
    fprintf (stderr, "%s.%03ldZ footfall-broker: %s\n", stamp, now.tv_nsec / 1000000L, text);
}
