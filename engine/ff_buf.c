/*  ff_buf.c - bounded growable buffer. */
#include "ff_buf.h"
#include "ff_number.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void
ff_buf_init (ff_buf_t *self, size_t limit)
{
    memset (self, 0, sizeof *self);
    self->limit = limit ? limit : FF_BUF_DEFAULT_LIMIT;
}

void
ff_buf_free (ff_buf_t *self)
{
    size_t limit = self->limit;
    free (self->data);
    ff_buf_init (self, limit);
}

static int
s_reserve (ff_buf_t *self, size_t extra)
{
    if (self->failed)
        return -1;
    if (extra > self->limit || self->length > self->limit - extra) {
        self->failed = true;
        return -1;
    }
    size_t want = self->length + extra + 1;
    if (want <= self->capacity)
        return 0;
    size_t capacity = self->capacity ? self->capacity : 256;
    while (capacity < want)
        capacity *= 2;
    char *data = realloc (self->data, capacity);
    if (!data) {
        self->failed = true;
        return -1;
    }
    self->data = data;
    self->capacity = capacity;
    return 0;
}

int
ff_buf_append (ff_buf_t *self, const void *data, size_t length)
{
    if (s_reserve (self, length))
        return -1;
    if (length)
        memcpy (self->data + self->length, data, length);
    self->length += length;
    self->data[self->length] = '\0';
    return 0;
}

int
ff_buf_puts (ff_buf_t *self, const char *text)
{
    return ff_buf_append (self, text, strlen (text));
}

int
ff_buf_printf (ff_buf_t *self, const char *format, ...)
{
    va_list args;
    va_start (args, format);
    int needed = vsnprintf (NULL, 0, format, args);
    va_end (args);
    if (needed < 0 || s_reserve (self, (size_t) needed))
        return -1;
    va_start (args, format);
    vsnprintf (self->data + self->length, (size_t) needed + 1, format, args);
    va_end (args);
    self->length += (size_t) needed;
    return 0;
}

int
ff_buf_number (ff_buf_t *self, double value)
{
    char text[FF_NUMBER_MAX];
    int length = ff_format_number (text, value);
    return ff_buf_append (self, text, (size_t) length);
}

//  The length of the valid UTF-8 sequence at c (1 to 4) within left bytes, or
//  0 when the bytes there are not one (a stray continuation byte, a sequence
//  cut short, an overlong or surrogate form).
static int
s_utf8_length (const unsigned char *c, size_t left)
{
    if (c[0] < 0x80)
        return 1;
    int length = c[0] >= 0xF0 ? 4 : c[0] >= 0xE0 ? 3 : c[0] >= 0xC2 ? 2 : 0;
    if (length == 0 || c[0] > 0xF4 || (size_t) length > left)
        return 0;
    for (int i = 1; i < length; i++)
        if ((c[i] & 0xC0) != 0x80)
            return 0;
    if ((c[0] == 0xE0 && c[1] < 0xA0) || (c[0] == 0xED && c[1] >= 0xA0)
        || (c[0] == 0xF0 && c[1] < 0x90) || (c[0] == 0xF4 && c[1] >= 0x90))
        return 0;
    return length;
}

int
ff_buf_json_bytes (ff_buf_t *self, const void *text, size_t length)
{
    if (ff_buf_append (self, "\"", 1))
        return -1;
    const unsigned char *c = text, *end = c + length;
    while (c < end) {
        if (*c == '"' || *c == '\\') {
            char escaped[2] = {'\\', (char) *c};
            ff_buf_append (self, escaped, 2);
            c++;
        } else if (*c < 0x20) {
            ff_buf_printf (self, "\\u%04x", *c);
            c++;
        } else {
            //  JSON is UTF-8: bytes that are not (a message quoting bad input)
            //  become U+FFFD, so the line stays parseable
            int n = s_utf8_length (c, (size_t) (end - c));
            if (n)
                ff_buf_append (self, c, (size_t) n);
            else
                ff_buf_puts (self, "\xEF\xBF\xBD");
            c += n ? n : 1;
        }
    }
    return ff_buf_append (self, "\"", 1);
}

int
ff_buf_json_string (ff_buf_t *self, const char *text)
{
    return ff_buf_json_bytes (self, text, strlen (text));
}

int
ff_buf_xml_text (ff_buf_t *self, const char *text)
{
    for (const unsigned char *c = (const unsigned char *) text; *c; c++) {
        if (*c == '&')
            ff_buf_puts (self, "&amp;");
        else if (*c == '<')
            ff_buf_puts (self, "&lt;");
        else if (*c == '>')
            ff_buf_puts (self, "&gt;");
        else if (*c == '"')
            ff_buf_puts (self, "&quot;");
        else if (*c == '\'')
            ff_buf_puts (self, "&apos;");
        else if (*c < 0x20 || *c == 0x7f)
            ff_buf_puts (self, " ");
        else
            ff_buf_append (self, c, 1);
    }
    return self->failed ? -1 : 0;
}

char *
ff_buf_take (ff_buf_t *self, size_t *length)
{
    char *data = self->data;
    if (length)
        *length = self->length;
    size_t limit = self->limit;
    ff_buf_init (self, limit);
    return data;
}
