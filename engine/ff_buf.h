/*  ff_buf.h - a growable byte buffer that carries its size limit from birth.

    Writers produce their output into one, the command writes it to a file,
    a worker sends it on the wire: the same bytes either way. Appending past
    the limit fails (and the buffer remembers that it failed), so an output
    can never grow without bound.
*/
#ifndef FF_BUF_H_INCLUDED
#define FF_BUF_H_INCLUDED

#include <stdbool.h>
#include <stddef.h>

typedef struct
{
    char *data;    //  always NUL-terminated when not NULL
    size_t length; //  bytes held, without the terminator
    size_t capacity;
    size_t limit; //  most bytes it may hold
    bool failed;  //  an append failed: the contents are incomplete
} ff_buf_t;

#define FF_BUF_DEFAULT_LIMIT ((size_t) 1 << 30)

//  An empty buffer (no allocation yet). limit 0 means FF_BUF_DEFAULT_LIMIT.
void ff_buf_init (ff_buf_t *self, size_t limit);

//  Free the contents and return to empty.
void ff_buf_free (ff_buf_t *self);

//  Append bytes, text, or formatted text. 0, or -1 past the limit or when out
//  of memory (then every later append fails too).
int ff_buf_append (ff_buf_t *self, const void *data, size_t length);
int ff_buf_puts (ff_buf_t *self, const char *text);
int ff_buf_printf (ff_buf_t *self, const char *format, ...) __attribute__ ((format (printf, 2, 3)));

//  Append a number as ff_format_number writes it.
int ff_buf_number (ff_buf_t *self, double value);

//  Append a JSON string literal (quoted, escaped): of a C string, or of
//  length bytes, NULs and all. Control bytes become \u00XX and bytes that
//  are not UTF-8 U+FFFD, so the result always parses.
int ff_buf_json_string (ff_buf_t *self, const char *text);
int ff_buf_json_bytes (ff_buf_t *self, const void *text, size_t length);

//  Append text escaped for XML and HTML content and attribute values (& < >
//  " ' as entities); control characters (not allowed in XML 1.0) become
//  spaces.
int ff_buf_xml_text (ff_buf_t *self, const char *text);

//  Hand the contents over: the caller frees the returned text; the buffer is
//  left empty. NULL when nothing was ever appended.
char *ff_buf_take (ff_buf_t *self, size_t *length);

#endif
