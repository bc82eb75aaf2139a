/*  ff_mp.h - msgpack, bounded: a cursor that reads a frame without trusting
    it, and a writer that appends to an ff_buf_t.

    The reader never allocates: strings and binaries come back as pointers
    into the frame with their lengths, checked against the bytes that remain
    and against a limit the caller gives. Nested containers are walked, not
    materialised, so a frame that declares four billion elements costs
    nothing before it is refused. Every failure names what was expected.

    The writer packs with msgpack-c's packer into the buffer.
*/
#ifndef FF_MP_H_INCLUDED
#define FF_MP_H_INCLUDED

#include "ff_buf.h"
#include "ff_error.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

//  -------------------------------------------------------------------------
//  Reading

//  The deepest nesting ff_mp_skip and ff_mp_to_json follow.
#define FF_MP_MAX_DEPTH 32

typedef struct
{
    const uint8_t *data;
    size_t size;
    size_t at; //  the next byte to read
    int depth; //  nesting, for ff_mp_skip's bound
} ff_mp_reader_t;

//  The kinds of value, as the next byte announces them.
typedef enum
{
    FF_MP_NIL,
    FF_MP_BOOL,
    FF_MP_INT,   //  any integer, signed or not
    FF_MP_FLOAT, //  float 32 or float 64
    FF_MP_STR,
    FF_MP_BIN,
    FF_MP_ARRAY,
    FF_MP_MAP,
    FF_MP_EXT, //  never used by Footfall (nor is the invalid byte 0xc1): refused
    FF_MP_END  //  no bytes left
} ff_mp_kind_t;

void ff_mp_reader_init (ff_mp_reader_t *self, const void *data, size_t size);

//  The kind of the next value, without consuming it.
ff_mp_kind_t ff_mp_peek (const ff_mp_reader_t *self);

//  Each reader consumes one value of its kind and returns 0, or returns -1
//  with err naming `what` (the field) and what was there instead. Counts
//  (array, map) are checked against `max` and against the bytes left (an
//  element takes at least one byte, a map entry two). A count or length
//  above `max` is FF_ELIMIT (the wire's too_large); any other failure (the
//  wrong kind, a value cut short, an ext, out of range) is FF_EINVAL. A
//  reader that fails leaves the cursor where it was.
int ff_mp_read_map (ff_mp_reader_t *self, size_t max, size_t *count, const char *what,
                    ff_err_t *err);
int ff_mp_read_array (ff_mp_reader_t *self, size_t max, size_t *count, const char *what,
                      ff_err_t *err);
int ff_mp_read_str (ff_mp_reader_t *self, size_t max, const char **text, size_t *length,
                    const char *what, ff_err_t *err);
int ff_mp_read_bin (ff_mp_reader_t *self, size_t max, const uint8_t **data, size_t *length,
                    const char *what, ff_err_t *err);
int ff_mp_read_bool (ff_mp_reader_t *self, bool *value, const char *what, ff_err_t *err);
//  Any integer that fits; out of [lo, hi] is an error naming the range.
int ff_mp_read_int (ff_mp_reader_t *self, int64_t lo, int64_t hi, int64_t *value, const char *what,
                    ff_err_t *err);
int ff_mp_read_uint (ff_mp_reader_t *self, uint64_t hi, uint64_t *value, const char *what,
                     ff_err_t *err);
//  A float (32 or 64) or an integer, as a double; non-finite is an error.
int ff_mp_read_double (ff_mp_reader_t *self, double *value, const char *what, ff_err_t *err);
//  A float 32 and nothing else (sample coordinates cross the wire as float
//  32, exactly); non-finite is an error.
int ff_mp_read_float (ff_mp_reader_t *self, float *value, const char *what, ff_err_t *err);
//  A string copied into a fixed buffer (NUL-terminated), at most size - 1
//  bytes, with no NUL inside.
int ff_mp_read_cstr (ff_mp_reader_t *self, char *buffer, size_t size, const char *what,
                     ff_err_t *err);
//  Skip one value of any kind (nesting at most FF_MP_MAX_DEPTH deep: deeper
//  is too_large).
int ff_mp_skip (ff_mp_reader_t *self, ff_err_t *err);

//  -------------------------------------------------------------------------
//  Writing (appends to a buffer; a failure shows as out->failed)

void ff_mp_write_map (ff_buf_t *out, size_t count);
void ff_mp_write_array (ff_buf_t *out, size_t count);
void ff_mp_write_str (ff_buf_t *out, const char *text);
void ff_mp_write_strn (ff_buf_t *out, const char *text, size_t length);
void ff_mp_write_bin (ff_buf_t *out, const void *data, size_t length);
void ff_mp_write_bool (ff_buf_t *out, bool value);
void ff_mp_write_nil (ff_buf_t *out);
void ff_mp_write_int (ff_buf_t *out, int64_t value);
void ff_mp_write_uint (ff_buf_t *out, uint64_t value);
void ff_mp_write_double (ff_buf_t *out, double value);
void ff_mp_write_float (ff_buf_t *out, float value);

//  -------------------------------------------------------------------------
//  For people: any msgpack value as JSON text (maps with string keys as
//  objects, binaries as base64 strings). -1 when the bytes are not msgpack.
int ff_mp_to_json (const void *data, size_t size, ff_buf_t *out, ff_err_t *err);

#endif
