/*  broker_log.c - timestamped log lines on stderr. */
#include "broker_log.h"

#include "ff_log.h"

void
broker_log (const char *format, ...)
{
    va_list args;
    va_start (args, format);
    ff_log_line ("footfall-broker", format, args);
    va_end (args);
}
