/*  ff_mp.c - msgpack, bounded: the cursor reader, the writer, and JSON.

    The reader is written here rather than taken from msgpack-c because
    msgpack-c's unpacker allocates from the sizes a frame declares. Every
    value starts with a head (the format byte and its big-endian length or
    payload); s_head decodes one without moving the cursor, and the readers
    commit it only when the kind, the limits and the bytes left all agree.
*/
#include "ff_mp.h"
#include "ff_number.h"

#include <inttypes.h>
#include <math.h>
#include <msgpack.h>
#include <stdio.h>
#include <string.h>

//  -------------------------------------------------------------------------
//  Heads

typedef struct
{
    ff_mp_kind_t kind;
    uint8_t format;  //  the first byte
    size_t size;     //  bytes of the head: the format byte and what follows it
    uint64_t length; //  str, bin: bytes after the head; array, map: elements
    bool negative;   //  int: the value is `value` (negative) or `uvalue`
    int64_t value;
    uint64_t uvalue;
    double real; //  float
    bool boolean;
} s_head_t;

static uint64_t
s_be (const uint8_t *bytes, int count)
{
    uint64_t value = 0;
    for (int i = 0; i < count; i++)
        value = value << 8 | bytes[i];
    return value;
}

static const char *
s_kind_name (ff_mp_kind_t kind)
{
    static const char *const names[] = {"nil", "bool",  "int", "float", "str",
                                        "bin", "array", "map", "ext",   "the end of the data"};
    return (unsigned) kind <= FF_MP_END ? names[kind] : "?";
}

//  The kind a format byte announces, and how many bytes of length or payload
//  follow it in the head (before a str's or bin's bytes).
static ff_mp_kind_t
s_kind_of (uint8_t b, int *extra)
{
    *extra = 0;
    if (b <= 0x7f || b >= 0xe0)
        return FF_MP_INT;
    if (b <= 0x8f)
        return FF_MP_MAP;
    if (b <= 0x9f)
        return FF_MP_ARRAY;
    if (b <= 0xbf)
        return FF_MP_STR;
    static const struct
    {
        ff_mp_kind_t kind;
        int extra;
    } table[0x20] = {
        [0x00] = {FF_MP_NIL, 0},  [0x01] = {FF_MP_EXT, 0},   [0x02] = {FF_MP_BOOL, 0},
        [0x03] = {FF_MP_BOOL, 0}, [0x04] = {FF_MP_BIN, 1},   [0x05] = {FF_MP_BIN, 2},
        [0x06] = {FF_MP_BIN, 4},  [0x07] = {FF_MP_EXT, 0},   [0x08] = {FF_MP_EXT, 0},
        [0x09] = {FF_MP_EXT, 0},  [0x0a] = {FF_MP_FLOAT, 4}, [0x0b] = {FF_MP_FLOAT, 8},
        [0x0c] = {FF_MP_INT, 1},  [0x0d] = {FF_MP_INT, 2},   [0x0e] = {FF_MP_INT, 4},
        [0x0f] = {FF_MP_INT, 8},  [0x10] = {FF_MP_INT, 1},   [0x11] = {FF_MP_INT, 2},
        [0x12] = {FF_MP_INT, 4},  [0x13] = {FF_MP_INT, 8},   [0x14] = {FF_MP_EXT, 0},
        [0x15] = {FF_MP_EXT, 0},  [0x16] = {FF_MP_EXT, 0},   [0x17] = {FF_MP_EXT, 0},
        [0x18] = {FF_MP_EXT, 0},  [0x19] = {FF_MP_STR, 1},   [0x1a] = {FF_MP_STR, 2},
        [0x1b] = {FF_MP_STR, 4},  [0x1c] = {FF_MP_ARRAY, 2}, [0x1d] = {FF_MP_ARRAY, 4},
        [0x1e] = {FF_MP_MAP, 2},  [0x1f] = {FF_MP_MAP, 4},
    };
    *extra = table[b - 0xc0].extra;
    return table[b - 0xc0].kind;
}

//  Decode the head of the next value without consuming it. 0, or -1 with err
//  naming `what` when there is no value, the head is cut short, or it is an
//  ext or the never-used byte 0xc1 (neither has a place in Footfall).
static int
s_head (const ff_mp_reader_t *self, s_head_t *head, const char *what, ff_err_t *err)
{
    memset (head, 0, sizeof *head);
    if (self->at >= self->size)
        return ff_err_set (err, FF_EINVAL, "%s: the data ends where a value should be", what);
    const uint8_t *p = self->data + self->at;
    size_t left = self->size - self->at;
    uint8_t b = p[0];
    int extra;
    head->format = b;
    head->kind = s_kind_of (b, &extra);
    head->size = 1 + (size_t) extra;
    if (head->kind == FF_MP_EXT)
        return ff_err_set (err, FF_EINVAL, "%s: %s (0x%02x), which Footfall never uses", what,
                           b == 0xc1 ? "an invalid byte" : "an ext value", b);
    if (left < head->size)
        return ff_err_set (err, FF_EINVAL, "%s: cut short (a %s head needs %zu bytes, %zu left)",
                           what, s_kind_name (head->kind), head->size, left);
    uint64_t n = s_be (p + 1, extra);
    switch (head->kind) {
        case FF_MP_NIL:
            break;
        case FF_MP_BOOL:
            head->boolean = b == 0xc3;
            break;
        case FF_MP_INT:
            if (b <= 0x7f)
                head->uvalue = b;
            else if (b >= 0xe0) {
                head->negative = true;
                head->value = (int64_t) b - 256;
            } else if (b <= 0xcf) //  uint 8 .. 64
                head->uvalue = n;
            else { //  int 8 .. 64: sign-extend from the top bit
                int bits = extra * 8;
                int64_t v = bits == 64 ? (int64_t) n
                                       : (int64_t) (n ^ (UINT64_C (1) << (bits - 1)))
                                             - (INT64_C (1) << (bits - 1));
                head->negative = v < 0;
                head->value = v;
                head->uvalue = v < 0 ? 0 : (uint64_t) v;
            }
            if (!head->negative)
                head->value = head->uvalue <= INT64_MAX ? (int64_t) head->uvalue : INT64_MAX;
            break;
        case FF_MP_FLOAT:
            if (extra == 4) {
                uint32_t bits = (uint32_t) n;
                float f;
                memcpy (&f, &bits, sizeof f);
                head->real = f;
            } else
                memcpy (&head->real, &n, sizeof head->real);
            break;
        case FF_MP_STR:
        case FF_MP_BIN:
            head->length = extra ? n : (uint64_t) (b & 0x1f);
            break;
        case FF_MP_ARRAY:
        case FF_MP_MAP:
            head->length = extra ? n : (uint64_t) (b & 0x0f);
            break;
        default:
            break;
    }
    return 0;
}

static int
s_expected (const s_head_t *head, const char *expected, const char *what, ff_err_t *err)
{
    return ff_err_set (err, FF_EINVAL, "%s: expected %s, found %s", what, expected,
                       s_kind_name (head->kind));
}

//  The head of the next value, which must be of `kind`.
static int
s_head_of (const ff_mp_reader_t *self, ff_mp_kind_t kind, s_head_t *head, const char *what,
           ff_err_t *err)
{
    if (s_head (self, head, what, err))
        return -1;
    if (head->kind != kind)
        return s_expected (head, s_kind_name (kind), what, err);
    return 0;
}

//  -------------------------------------------------------------------------
//  Reading

void
ff_mp_reader_init (ff_mp_reader_t *self, const void *data, size_t size)
{
    self->data = (const uint8_t *) data;
    self->size = data ? size : 0;
    self->at = 0;
    self->depth = 0;
}

ff_mp_kind_t
ff_mp_peek (const ff_mp_reader_t *self)
{
    if (self->at >= self->size)
        return FF_MP_END;
    int extra;
    return s_kind_of (self->data[self->at], &extra);
}

//  A container's count: at most max (a limit: too_large), and no more than
//  the bytes left can hold at `each` bytes an element (a frame that lies).
static int
s_read_count (ff_mp_reader_t *self, ff_mp_kind_t kind, size_t each, size_t max, size_t *count,
              const char *what, ff_err_t *err)
{
    s_head_t head;
    if (s_head_of (self, kind, &head, what, err))
        return -1;
    const char *unit = kind == FF_MP_MAP ? "entries" : "elements";
    if (head.length > max)
        return ff_err_set (err, FF_ELIMIT, "%s: %" PRIu64 " %s, more than the limit (%zu)", what,
                           head.length, unit, max);
    size_t left = self->size - self->at - head.size;
    if (head.length > left / each)
        return ff_err_set (err, FF_EINVAL, "%s: declares %" PRIu64 " %s but only %zu bytes follow",
                           what, head.length, unit, left);
    self->at += head.size;
    *count = (size_t) head.length;
    return 0;
}

int
ff_mp_read_map (ff_mp_reader_t *self, size_t max, size_t *count, const char *what, ff_err_t *err)
{
    return s_read_count (self, FF_MP_MAP, 2, max, count, what, err);
}

int
ff_mp_read_array (ff_mp_reader_t *self, size_t max, size_t *count, const char *what, ff_err_t *err)
{
    return s_read_count (self, FF_MP_ARRAY, 1, max, count, what, err);
}

//  The bytes of a str or bin: at most max, and all of them in the frame.
static int
s_read_bytes (ff_mp_reader_t *self, ff_mp_kind_t kind, size_t max, const uint8_t **data,
              size_t *length, const char *what, ff_err_t *err)
{
    s_head_t head;
    if (s_head_of (self, kind, &head, what, err))
        return -1;
    if (head.length > max)
        return ff_err_set (err, FF_ELIMIT, "%s: %" PRIu64 " bytes, more than the limit (%zu)", what,
                           head.length, max);
    size_t left = self->size - self->at - head.size;
    if (head.length > left)
        return ff_err_set (err, FF_EINVAL, "%s: declares %" PRIu64 " bytes but only %zu follow",
                           what, head.length, left);
    *data = self->data + self->at + head.size;
    *length = (size_t) head.length;
    self->at += head.size + (size_t) head.length;
    return 0;
}

int
ff_mp_read_str (ff_mp_reader_t *self, size_t max, const char **text, size_t *length,
                const char *what, ff_err_t *err)
{
    const uint8_t *bytes;
    if (s_read_bytes (self, FF_MP_STR, max, &bytes, length, what, err))
        return -1;
    *text = (const char *) bytes;
    return 0;
}

int
ff_mp_read_bin (ff_mp_reader_t *self, size_t max, const uint8_t **data, size_t *length,
                const char *what, ff_err_t *err)
{
    return s_read_bytes (self, FF_MP_BIN, max, data, length, what, err);
}

int
ff_mp_read_bool (ff_mp_reader_t *self, bool *value, const char *what, ff_err_t *err)
{
    s_head_t head;
    if (s_head_of (self, FF_MP_BOOL, &head, what, err))
        return -1;
    self->at += head.size;
    *value = head.boolean;
    return 0;
}

int
ff_mp_read_int (ff_mp_reader_t *self, int64_t lo, int64_t hi, int64_t *value, const char *what,
                ff_err_t *err)
{
    s_head_t head;
    if (s_head_of (self, FF_MP_INT, &head, what, err))
        return -1;
    if (!head.negative && head.uvalue > INT64_MAX)
        return ff_err_set (err, FF_EINVAL, "%s: %" PRIu64 " is outside [%" PRId64 ", %" PRId64 "]",
                           what, head.uvalue, lo, hi);
    if (head.value < lo || head.value > hi)
        return ff_err_set (err, FF_EINVAL, "%s: %" PRId64 " is outside [%" PRId64 ", %" PRId64 "]",
                           what, head.value, lo, hi);
    self->at += head.size;
    *value = head.value;
    return 0;
}

int
ff_mp_read_uint (ff_mp_reader_t *self, uint64_t hi, uint64_t *value, const char *what,
                 ff_err_t *err)
{
    s_head_t head;
    if (s_head_of (self, FF_MP_INT, &head, what, err))
        return -1;
    if (head.negative)
        return ff_err_set (err, FF_EINVAL, "%s: %" PRId64 " is outside [0, %" PRIu64 "]", what,
                           head.value, hi);
    if (head.uvalue > hi)
        return ff_err_set (err, FF_EINVAL, "%s: %" PRIu64 " is outside [0, %" PRIu64 "]", what,
                           head.uvalue, hi);
    self->at += head.size;
    *value = head.uvalue;
    return 0;
}

int
ff_mp_read_double (ff_mp_reader_t *self, double *value, const char *what, ff_err_t *err)
{
    s_head_t head;
    if (s_head (self, &head, what, err))
        return -1;
    double v;
    if (head.kind == FF_MP_FLOAT)
        v = head.real;
    else if (head.kind == FF_MP_INT)
        v = head.negative ? (double) head.value : (double) head.uvalue;
    else
        return s_expected (&head, "a number", what, err);
    if (!isfinite (v))
        return ff_err_set (err, FF_EINVAL, "%s: not a finite number", what);
    self->at += head.size;
    *value = v;
    return 0;
}

int
ff_mp_read_float (ff_mp_reader_t *self, float *value, const char *what, ff_err_t *err)
{
    s_head_t head;
    if (s_head (self, &head, what, err))
        return -1;
    if (head.format != 0xca)
        return ff_err_set (err, FF_EINVAL, "%s: expected float 32, found %s", what,
                           head.format == 0xcb ? "float 64" : s_kind_name (head.kind));
    if (!isfinite (head.real))
        return ff_err_set (err, FF_EINVAL, "%s: not a finite number", what);
    self->at += head.size;
    *value = (float) head.real;
    return 0;
}

int
ff_mp_read_cstr (ff_mp_reader_t *self, char *buffer, size_t size, const char *what, ff_err_t *err)
{
    if (!buffer || size == 0)
        return ff_err_set (err, FF_EINTERNAL, "%s: no room for the string", what);
    const char *text;
    size_t length;
    if (ff_mp_read_str (self, size - 1, &text, &length, what, err))
        return -1;
    if (memchr (text, '\0', length))
        return ff_err_set (err, FF_EINVAL, "%s: the string holds a NUL byte", what);
    memcpy (buffer, text, length);
    buffer[length] = '\0';
    return 0;
}

//  Skip one value, nested containers and all. The depth bound keeps the
//  recursion short whatever the frame says; each element consumes at least
//  one byte, so the work is linear in the frame.
static int
s_skip (ff_mp_reader_t *self, int depth, ff_err_t *err)
{
    s_head_t head;
    if (s_head (self, &head, "a value", err))
        return -1;
    size_t left = self->size - self->at - head.size;
    if (head.kind == FF_MP_STR || head.kind == FF_MP_BIN) {
        if (head.length > left)
            return ff_err_set (err, FF_EINVAL,
                               "a %s declares %" PRIu64 " bytes but only %zu follow",
                               s_kind_name (head.kind), head.length, left);
        self->at += head.size + (size_t) head.length;
        return 0;
    }
    self->at += head.size;
    if (head.kind != FF_MP_ARRAY && head.kind != FF_MP_MAP)
        return 0;
    if (depth >= FF_MP_MAX_DEPTH)
        return ff_err_set (err, FF_ELIMIT, "values nested more than %d deep", FF_MP_MAX_DEPTH);
    uint64_t each = head.kind == FF_MP_MAP ? 2 : 1;
    if (head.length > left / each)
        return ff_err_set (err, FF_EINVAL,
                           "%s declares %" PRIu64 " elements but only %zu bytes follow",
                           head.kind == FF_MP_MAP ? "a map" : "an array", head.length, left);
    for (uint64_t i = 0; i < head.length * each; i++)
        if (s_skip (self, depth + 1, err))
            return -1;
    return 0;
}

int
ff_mp_skip (ff_mp_reader_t *self, ff_err_t *err)
{
    return s_skip (self, self->depth, err);
}

//  -------------------------------------------------------------------------
//  Writing

static int
s_append (void *data, const char *bytes, size_t length)
{
    return ff_buf_append ((ff_buf_t *) data, bytes, length);
}

#define S_PACKER(out)                                                                              \
    msgpack_packer pk;                                                                             \
    msgpack_packer_init (&pk, (out), s_append)

//  msgpack lengths and counts are 32-bit: a larger one cannot be written,
//  and the buffer says so rather than writing a truncated length.
static bool
s_fits (ff_buf_t *out, size_t count)
{
    if (count > UINT32_MAX) {
        out->failed = true;
        return false;
    }
    return true;
}

void
ff_mp_write_map (ff_buf_t *out, size_t count)
{
    S_PACKER (out);
    if (s_fits (out, count))
        msgpack_pack_map (&pk, count);
}

void
ff_mp_write_array (ff_buf_t *out, size_t count)
{
    S_PACKER (out);
    if (s_fits (out, count))
        msgpack_pack_array (&pk, count);
}

void
ff_mp_write_str (ff_buf_t *out, const char *text)
{
    ff_mp_write_strn (out, text ? text : "", text ? strlen (text) : 0);
}

void
ff_mp_write_strn (ff_buf_t *out, const char *text, size_t length)
{
    S_PACKER (out);
    if (s_fits (out, length) && msgpack_pack_str (&pk, length) == 0 && length)
        msgpack_pack_str_body (&pk, text, length);
}

void
ff_mp_write_bin (ff_buf_t *out, const void *data, size_t length)
{
    S_PACKER (out);
    if (s_fits (out, length) && msgpack_pack_bin (&pk, length) == 0 && length)
        msgpack_pack_bin_body (&pk, data, length);
}

void
ff_mp_write_bool (ff_buf_t *out, bool value)
{
    S_PACKER (out);
    if (value)
        msgpack_pack_true (&pk);
    else
        msgpack_pack_false (&pk);
}

void
ff_mp_write_nil (ff_buf_t *out)
{
    S_PACKER (out);
    msgpack_pack_nil (&pk);
}

void
ff_mp_write_int (ff_buf_t *out, int64_t value)
{
    S_PACKER (out);
    msgpack_pack_int64 (&pk, value);
}

void
ff_mp_write_uint (ff_buf_t *out, uint64_t value)
{
    S_PACKER (out);
    msgpack_pack_uint64 (&pk, value);
}

void
ff_mp_write_double (ff_buf_t *out, double value)
{
    S_PACKER (out);
    msgpack_pack_double (&pk, value);
}

void
ff_mp_write_float (ff_buf_t *out, float value)
{
    S_PACKER (out);
    msgpack_pack_float (&pk, value);
}

//  -------------------------------------------------------------------------
//  JSON

static void
s_base64 (ff_buf_t *out, const uint8_t *data, size_t length)
{
    static const char alphabet[] =
        "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    ff_buf_append (out, "\"", 1);
    for (size_t i = 0; i < length; i += 3) {
        uint32_t v = (uint32_t) data[i] << 16;
        if (i + 1 < length)
            v |= (uint32_t) data[i + 1] << 8;
        if (i + 2 < length)
            v |= data[i + 2];
        char quad[4] = {alphabet[v >> 18 & 63], alphabet[v >> 12 & 63],
                        i + 1 < length ? alphabet[v >> 6 & 63] : '=',
                        i + 2 < length ? alphabet[v & 63] : '='};
        ff_buf_append (out, quad, 4);
    }
    ff_buf_append (out, "\"", 1);
}

static int s_json_value (ff_mp_reader_t *self, int depth, ff_buf_t *out, ff_err_t *err);

//  A map key as a JSON object key: a string as itself, anything else as the
//  string of its JSON text (JSON keys are strings; msgpack's need not be).
static int
s_json_key (ff_mp_reader_t *self, int depth, ff_buf_t *out, ff_err_t *err)
{
    if (ff_mp_peek (self) == FF_MP_STR)
        return s_json_value (self, depth, out, err);
    ff_buf_t key;
    ff_buf_init (&key, out->limit);
    int rc = s_json_value (self, depth, &key, err);
    if (rc == 0 && key.failed)
        rc = ff_err_set (err, FF_ELIMIT, "the JSON text is larger than %zu bytes", out->limit);
    if (rc == 0)
        ff_buf_json_bytes (out, key.data, key.length);
    ff_buf_free (&key);
    return rc;
}

static int
s_json_value (ff_mp_reader_t *self, int depth, ff_buf_t *out, ff_err_t *err)
{
    s_head_t head;
    if (s_head (self, &head, "a value", err))
        return -1;
    switch (head.kind) {
        case FF_MP_NIL:
            self->at += head.size;
            ff_buf_puts (out, "null");
            return 0;
        case FF_MP_BOOL:
            self->at += head.size;
            ff_buf_puts (out, head.boolean ? "true" : "false");
            return 0;
        case FF_MP_INT:
            self->at += head.size;
            if (head.negative)
                ff_buf_printf (out, "%" PRId64, head.value);
            else
                ff_buf_printf (out, "%" PRIu64, head.uvalue);
            return 0;
        case FF_MP_FLOAT:
            self->at += head.size;
            ff_buf_number (out, head.real);
            return 0;
        case FF_MP_STR:
        case FF_MP_BIN: {
            const uint8_t *bytes;
            size_t length;
            if (s_read_bytes (self, head.kind, SIZE_MAX, &bytes, &length, "a value", err))
                return -1;
            if (head.kind == FF_MP_STR)
                ff_buf_json_bytes (out, bytes, length);
            else
                s_base64 (out, bytes, length);
            return 0;
        }
        case FF_MP_ARRAY:
        case FF_MP_MAP: {
            if (depth >= FF_MP_MAX_DEPTH)
                return ff_err_set (err, FF_ELIMIT, "values nested more than %d deep",
                                   FF_MP_MAX_DEPTH);
            bool map = head.kind == FF_MP_MAP;
            size_t count;
            if (s_read_count (self, head.kind, map ? 2 : 1, SIZE_MAX, &count, "a value", err))
                return -1;
            ff_buf_puts (out, map ? "{" : "[");
            for (size_t i = 0; i < count; i++) {
                if (i)
                    ff_buf_puts (out, ",");
                if (map) {
                    if (s_json_key (self, depth + 1, out, err))
                        return -1;
                    ff_buf_puts (out, ":");
                }
                if (s_json_value (self, depth + 1, out, err))
                    return -1;
            }
            ff_buf_puts (out, map ? "}" : "]");
            return 0;
        }
        default:
            return ff_err_set (err, FF_EINVAL, "a value of kind %s", s_kind_name (head.kind));
    }
}

int
ff_mp_to_json (const void *data, size_t size, ff_buf_t *out, ff_err_t *err)
{
    ff_mp_reader_t reader;
    ff_mp_reader_init (&reader, data, size);
    if (s_json_value (&reader, 0, out, err))
        return -1;
    if (reader.at != reader.size)
        return ff_err_set (err, FF_EINVAL, "%zu bytes after the value", reader.size - reader.at);
    if (out->failed)
        return ff_err_set (err, FF_ELIMIT, "the JSON text is larger than %zu bytes", out->limit);
    return 0;
}
