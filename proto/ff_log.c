/*  ff_log.c - the farm programs' log lines. */
#include "ff_log.h"

#include <stdio.h>
#include <time.h>

void
ff_log_line (const char *program, const char *format, va_list args)
{
    char text[1024];
    vsnprintf (text, sizeof text, format, args);
    for (char *c = text; *c; c++)
        if ((unsigned char) *c < 0x20 || *c == 0x7f)
            *c = '?';
    struct timespec now;
    clock_gettime (CLOCK_REALTIME, &now);
    struct tm utc;
    gmtime_r (&now.tv_sec, &utc);
    char stamp[32];
    strftime (stamp, sizeof stamp, "%Y-%m-%dT%H:%M:%S", &utc);
    fprintf (stderr, "%s.%03ldZ %s: %s\n", stamp, now.tv_nsec / 1000000L, program, text);
}
