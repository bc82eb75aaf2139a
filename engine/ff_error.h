/*  ff_error.h - status codes and the error record every fallible call fills.

    Every code and its stable name come from one list, FF_STATUS_LIST, so the
    names printed by the command, written in JSON and (later) sent on the wire
    can never drift from the codes the engine returns.

    Convention: a fallible function returns 0 on success and -1 on failure, and
    when the caller passed an ff_err_t it holds the code and a message naming
    what was wrong (file and line, field, limit). err may always be NULL.
*/
#ifndef FF_ERROR_H_INCLUDED
#define FF_ERROR_H_INCLUDED

#include <stddef.h>

//  X (constant, stable name, what it means)
#define FF_STATUS_LIST(X)                                                                          \
    X (FF_OK, "ok", "success")                                                                     \
    X (FF_EINVAL, "bad_request", "invalid input")                                                  \
    X (FF_ELIMIT, "too_large", "a limit was exceeded")                                             \
    X (FF_ENOFOOTHOLD, "no_foothold", "no foothold within reach")                                  \
    X (FF_EIO, "io_error", "a file could not be read or written")                                  \
    X (FF_ENOMEM, "out_of_memory", "out of memory")                                                \
    X (FF_EUNSUPPORTED, "unsupported", "not supported by this build")                              \
    X (FF_EUNAVAILABLE, "unavailable", "the server could not be reached")                          \
    X (FF_EREMOTE, "remote", "the server refused the request")                                     \
    X (FF_EINTERNAL, "internal", "internal error")

typedef enum
{
#define FF__STATUS_ENUM(code, name, text) code,
    FF_STATUS_LIST (FF__STATUS_ENUM)
#undef FF__STATUS_ENUM
        FF_STATUS_COUNT
} ff_status_t;

#define FF_ERR_MESSAGE_MAX 512

typedef struct
{
    ff_status_t code;
    char message[FF_ERR_MESSAGE_MAX];
} ff_err_t;

//  The stable, machine-readable name of a code ("bad_request", ...).
const char *ff_status_name (ff_status_t code);

//  A short human description of a code.
const char *ff_status_text (ff_status_t code);

//  Fill err (when not NULL) with code and a printf-style message. Always
//  returns -1, so a failing path can end with `return ff_err_set (...)`.
int ff_err_set (ff_err_t *err, ff_status_t code, const char *format, ...)
    __attribute__ ((format (printf, 3, 4)));

//  Put context in front of an existing message: "FILE: " + old message.
//  Returns -1 like ff_err_set. A NULL err is ignored.
int ff_err_prefix (ff_err_t *err, const char *format, ...) __attribute__ ((format (printf, 2, 3)));

//  Reset err to FF_OK with an empty message.
void ff_err_clear (ff_err_t *err);

#endif
