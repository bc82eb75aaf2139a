/*  ff_error.c - status names and error records. */
#include "ff_error.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>

static const char *s_names[] = {
#define FF__STATUS_NAME(code, name, text) name,
    FF_STATUS_LIST (FF__STATUS_NAME)
#undef FF__STATUS_NAME
};

static const char *s_texts[] = {
#define FF__STATUS_TEXT(code, name, text) text,
    FF_STATUS_LIST (FF__STATUS_TEXT)
#undef FF__STATUS_TEXT
};

const char *
ff_status_name (ff_status_t code)
{
    if ((unsigned) code >= FF_STATUS_COUNT)
        return "internal";
    return s_names[code];
}

const char *
ff_status_text (ff_status_t code)
{
    if ((unsigned) code >= FF_STATUS_COUNT)
        return "unknown status";
    return s_texts[code];
}

int
ff_err_set (ff_err_t *err, ff_status_t code, const char *format, ...)
{
    if (!err)
        return -1;
    err->code = code;
    va_list args;
    va_start (args, format);
    vsnprintf (err->message, sizeof err->message, format, args);
    va_end (args);
    return -1;
}

int
ff_err_prefix (ff_err_t *err, const char *format, ...)
{
    if (!err)
        return -1;
    char prefix[FF_ERR_MESSAGE_MAX];
    va_list args;
    va_start (args, format);
    vsnprintf (prefix, sizeof prefix, format, args);
    va_end (args);
    //  Shift the old message right and copy the prefix in front, truncating
    //  the tail when the two together do not fit.
    size_t head = strlen (prefix);
    size_t tail = strnlen (err->message, sizeof err->message - 1);
    if (head > sizeof err->message - 1)
        head = sizeof err->message - 1;
    if (head + tail > sizeof err->message - 1)
        tail = sizeof err->message - 1 - head;
    memmove (err->message + head, err->message, tail);
    memcpy (err->message, prefix, head);
    err->message[head + tail] = '\0';
    return -1;
}

void
ff_err_clear (ff_err_t *err)
{
    if (err) {
        err->code = FF_OK;
        err->message[0] = '\0';
    }
}
