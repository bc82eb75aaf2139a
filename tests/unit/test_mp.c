/*  test_mp.c - the bounded msgpack reader, the writer, and JSON.

    The reader is checked against hand-written bytes for every format of the
    msgpack specification (https://github.com/msgpack/msgpack/blob/master/
    spec.md), each cut short at every byte, in buffers exactly the size of
    the bytes so that the sanitizers see any read past them.
*/
#include "ff_mp.h"
#include "ff_test.h"

#include <inttypes.h>

//  Bytes from a hex string ("c4 02 01 02"); spaces are ignored.
static size_t
s_hex (const char *hex, uint8_t *out, size_t size)
{
    size_t n = 0;
    for (const char *c = hex; *c;) {
        if (*c == ' ') {
            c++;
            continue;
        }
        unsigned byte;
        FF_CHECK_MSG (sscanf (c, "%2x", &byte) == 1 && n < size, "bad hex at \"%s\"", c);
        out[n++] = (uint8_t) byte;
        c += 2;
    }
    return n;
}

//  A heap copy of exactly the bytes, so reading one past them is caught.
static uint8_t *
s_exact (const uint8_t *data, size_t size)
{
    uint8_t *copy = malloc (size ? size : 1);
    FF_CHECK (copy);
    if (size)
        memcpy (copy, data, size);
    return copy;
}

static char *
s_to_hex (const char *data, size_t size)
{
    static char text[4096];
    text[0] = '\0';
    for (size_t i = 0; i < size && 3 * i + 3 < sizeof text; i++)
        snprintf (text + 3 * i, 4, "%s%02x", i ? " " : "", (uint8_t) data[i]);
    return text;
}

#define S_CHECK_BYTES(buf, hex)                                                                    \
    do {                                                                                           \
        uint8_t ff__want[256];                                                                     \
        size_t ff__n = s_hex (hex, ff__want, sizeof ff__want);                                     \
        FF_CHECK_MSG ((buf)->length == ff__n && memcmp ((buf)->data, ff__want, ff__n) == 0,        \
                      "wrote %s, expected %s", s_to_hex ((buf)->data, (buf)->length), hex);        \
    } while (0)

//  -------------------------------------------------------------------------
//  Golden vectors: one value each, and what the reader must make of it

typedef struct
{
    const char *hex;
    ff_mp_kind_t kind;
    const char *json; //  what ff_mp_to_json writes, NULL when refused
} s_vector_t;

static const s_vector_t s_vectors[] = {
    {"c0", FF_MP_NIL, "null"},
    {"c2", FF_MP_BOOL, "false"},
    {"c3", FF_MP_BOOL, "true"},
    {"00", FF_MP_INT, "0"},
    {"7f", FF_MP_INT, "127"},
    {"e0", FF_MP_INT, "-32"},
    {"ff", FF_MP_INT, "-1"},
    {"cc ff", FF_MP_INT, "255"},
    {"cd 01 00", FF_MP_INT, "256"},
    {"ce 00 01 00 00", FF_MP_INT, "65536"},
    {"cf 00 00 00 01 00 00 00 00", FF_MP_INT, "4294967296"},
    {"cf ff ff ff ff ff ff ff ff", FF_MP_INT, "18446744073709551615"},
    {"d0 80", FF_MP_INT, "-128"},
    {"d0 7f", FF_MP_INT, "127"},
    {"d1 80 00", FF_MP_INT, "-32768"},
    {"d2 80 00 00 00", FF_MP_INT, "-2147483648"},
    {"d3 80 00 00 00 00 00 00 00", FF_MP_INT, "-9223372036854775808"},
    {"d3 ff ff ff ff ff ff ff ff", FF_MP_INT, "-1"},
    {"ca 3f c0 00 00", FF_MP_FLOAT, "1.5"},
    {"cb 3f f8 00 00 00 00 00 00", FF_MP_FLOAT, "1.5"},
    {"a0", FF_MP_STR, "\"\""},
    {"a3 61 62 63", FF_MP_STR, "\"abc\""},
    {"d9 03 61 62 63", FF_MP_STR, "\"abc\""},
    {"da 00 03 61 62 63", FF_MP_STR, "\"abc\""},
    {"db 00 00 00 03 61 62 63", FF_MP_STR, "\"abc\""},
    {"c4 02 68 69", FF_MP_BIN, "\"aGk=\""},
    {"c5 00 03 68 69 21", FF_MP_BIN, "\"aGkh\""},
    {"c6 00 00 00 01 68", FF_MP_BIN, "\"aA==\""},
    {"90", FF_MP_ARRAY, "[]"},
    {"92 01 a1 78", FF_MP_ARRAY, "[1,\"x\"]"},
    {"dc 00 02 01 02", FF_MP_ARRAY, "[1,2]"},
    {"dd 00 00 00 02 01 02", FF_MP_ARRAY, "[1,2]"},
    {"80", FF_MP_MAP, "{}"},
    {"81 a1 61 01", FF_MP_MAP, "{\"a\":1}"},
    {"de 00 01 a1 61 c0", FF_MP_MAP, "{\"a\":null}"},
    {"df 00 00 00 01 a1 61 90", FF_MP_MAP, "{\"a\":[]}"},
    {"81 01 02", FF_MP_MAP, "{\"1\":2}"}, //  JSON keys are strings
    {"d4 01 00", FF_MP_EXT, NULL},        //  fixext 1
    {"d5 01 00 00", FF_MP_EXT, NULL},
    {"d6 01 00 00 00 00", FF_MP_EXT, NULL},
    {"d7 01 00 00 00 00 00 00 00 00", FF_MP_EXT, NULL},
    {"d8 01 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00", FF_MP_EXT, NULL},
    {"c7 01 05 00", FF_MP_EXT, NULL}, //  ext 8
    {"c8 00 01 05 00", FF_MP_EXT, NULL},
    {"c9 00 00 00 01 05 00", FF_MP_EXT, NULL},
    {"c1", FF_MP_EXT, NULL}, //  never used
};

void
test_mp_reader_reads_every_format (void)
{
    for (size_t v = 0; v < sizeof s_vectors / sizeof s_vectors[0]; v++) {
        const s_vector_t *vector = &s_vectors[v];
        uint8_t bytes[64];
        size_t size = s_hex (vector->hex, bytes, sizeof bytes);
        uint8_t *data = s_exact (bytes, size);
        ff_mp_reader_t r;
        ff_err_t err;
        ff_mp_reader_init (&r, data, size);
        FF_CHECK_MSG (ff_mp_peek (&r) == vector->kind, "%s: kind %d", vector->hex,
                      (int) ff_mp_peek (&r));
        int rc = ff_mp_skip (&r, &err);
        FF_CHECK_MSG ((rc == 0) == (vector->json != NULL), "%s: skip %d", vector->hex, rc);
        if (rc == 0)
            FF_CHECK_INT (r.at, size);
        else
            FF_CHECK_CONTAINS (err.message, vector->hex[1] == '1' ? "invalid byte" : "ext");
        ff_buf_t json;
        ff_buf_init (&json, 0);
        rc = ff_mp_to_json (data, size, &json, &err);
        if (vector->json) {
            FF_CHECK_MSG (rc == 0, "%s: %s", vector->hex, err.message);
            FF_CHECK_STR (json.data, vector->json);
        } else
            FF_CHECK (rc == -1);
        ff_buf_free (&json);
        //  every prefix is refused, and no reader looks past it
        for (size_t cut = 0; cut < size; cut++) {
            uint8_t *prefix = s_exact (bytes, cut);
            ff_mp_reader_init (&r, prefix, cut);
            FF_CHECK_MSG (ff_mp_skip (&r, &err) == -1, "%s cut at %zu", vector->hex, cut);
            FF_CHECK_INT (err.code, FF_EINVAL);
            ff_buf_init (&json, 0);
            FF_CHECK (ff_mp_to_json (prefix, cut, &json, &err) == -1);
            ff_buf_free (&json);
            free (prefix);
        }
        free (data);
    }
}

//  Each typed reader on its own kind, with the values the spec's bytes mean.
void
test_mp_reader_typed_values (void)
{
    uint8_t bytes[64];
    ff_mp_reader_t r;
    ff_err_t err;
    int64_t i;
    uint64_t u;
    double d;
    float f;
    bool b;

    static const struct
    {
        const char *hex;
        int64_t value;
    } ints[] = {{"00", 0},
                {"7f", 127},
                {"e0", -32},
                {"ff", -1},
                {"cc 80", 128},
                {"cd ff ff", 65535},
                {"ce ff ff ff ff", 4294967295LL},
                {"cf 7f ff ff ff ff ff ff ff", INT64_MAX},
                {"d0 ff", -1},
                {"d0 01", 1},
                {"d1 ff 7f", -129},
                {"d2 ff ff 7f ff", -32769},
                {"d3 ff ff ff ff 7f ff ff ff", -2147483649LL},
                {"d3 80 00 00 00 00 00 00 00", INT64_MIN}};
    for (size_t k = 0; k < sizeof ints / sizeof ints[0]; k++) {
        size_t n = s_hex (ints[k].hex, bytes, sizeof bytes);
        ff_mp_reader_init (&r, bytes, n);
        FF_CHECK_MSG (ff_mp_read_int (&r, INT64_MIN, INT64_MAX, &i, "x", &err) == 0, "%s: %s",
                      ints[k].hex, err.message);
        FF_CHECK_MSG (i == ints[k].value, "%s: %" PRId64, ints[k].hex, i);
        FF_CHECK_INT (r.at, n);
        ff_mp_reader_init (&r, bytes, n);
        FF_CHECK (ff_mp_read_double (&r, &d, "x", &err) == 0 && d == (double) ints[k].value);
        ff_mp_reader_init (&r, bytes, n);
        int rc = ff_mp_read_uint (&r, UINT64_MAX, &u, "x", &err);
        FF_CHECK_INT (rc, ints[k].value < 0 ? -1 : 0);
        if (rc == 0)
            FF_CHECK ((int64_t) u == ints[k].value);
    }
    //  uint 64 above INT64_MAX: a uint, never an int
    size_t n = s_hex ("cf ff ff ff ff ff ff ff ff", bytes, sizeof bytes);
    ff_mp_reader_init (&r, bytes, n);
    FF_CHECK (ff_mp_read_int (&r, INT64_MIN, INT64_MAX, &i, "count", &err) == -1);
    FF_CHECK_CONTAINS (err.message, "count: 18446744073709551615 is outside");
    FF_CHECK_INT (r.at, 0); //  a failed read leaves the cursor
    FF_CHECK (ff_mp_read_uint (&r, UINT64_MAX, &u, "count", &err) == 0 && u == UINT64_MAX);

    //  ranges name the field and the range
    n = s_hex ("cd 01 00", bytes, sizeof bytes);
    ff_mp_reader_init (&r, bytes, n);
    FF_CHECK (ff_mp_read_int (&r, 0, 255, &i, "params.steps", &err) == -1);
    FF_CHECK_INT (err.code, FF_EINVAL);
    FF_CHECK_CONTAINS (err.message, "params.steps: 256 is outside [0, 255]");
    FF_CHECK (ff_mp_read_uint (&r, 255, &u, "index", &err) == -1);
    FF_CHECK_CONTAINS (err.message, "index: 256 is outside [0, 255]");
    n = s_hex ("ff", bytes, sizeof bytes);
    ff_mp_reader_init (&r, bytes, n);
    FF_CHECK (ff_mp_read_uint (&r, 10, &u, "offset", &err) == -1);
    FF_CHECK_CONTAINS (err.message, "offset: -1 is outside [0, 10]");

    //  floats: 32 and 64; read_float takes float 32 only
    n = s_hex ("ca 3f c0 00 00", bytes, sizeof bytes);
    ff_mp_reader_init (&r, bytes, n);
    FF_CHECK (ff_mp_read_float (&r, &f, "point[0]", &err) == 0 && f == 1.5f);
    ff_mp_reader_init (&r, bytes, n);
    FF_CHECK (ff_mp_read_double (&r, &d, "x", &err) == 0 && d == 1.5);
    n = s_hex ("cb 3f f8 00 00 00 00 00 00", bytes, sizeof bytes);
    ff_mp_reader_init (&r, bytes, n);
    FF_CHECK (ff_mp_read_float (&r, &f, "point[0]", &err) == -1);
    FF_CHECK_CONTAINS (err.message, "point[0]: expected float 32, found float 64");
    FF_CHECK (ff_mp_read_double (&r, &d, "x", &err) == 0 && d == 1.5);
    n = s_hex ("01", bytes, sizeof bytes);
    ff_mp_reader_init (&r, bytes, n);
    FF_CHECK (ff_mp_read_float (&r, &f, "normal[2]", &err) == -1);
    FF_CHECK_CONTAINS (err.message, "normal[2]: expected float 32, found int");
    //  non-finite numbers are refused by name
    static const char *const non_finite[] = {"ca 7f c0 00 00", "ca ff 80 00 00",
                                             "cb 7f f0 00 00 00 00 00 00",
                                             "cb 7f f8 00 00 00 00 00 01"};
    for (int k = 0; k < 4; k++) {
        n = s_hex (non_finite[k], bytes, sizeof bytes);
        ff_mp_reader_init (&r, bytes, n);
        FF_CHECK (ff_mp_read_double (&r, &d, "fps", &err) == -1);
        FF_CHECK_CONTAINS (err.message, "fps: not a finite number");
        if (bytes[0] == 0xca) {
            FF_CHECK (ff_mp_read_float (&r, &f, "p[1]", &err) == -1);
            FF_CHECK_CONTAINS (err.message, "p[1]: not a finite number");
        }
    }

    //  booleans, strings, binaries, and the wrong kind named
    n = s_hex ("c3 c2", bytes, sizeof bytes);
    ff_mp_reader_init (&r, bytes, n);
    FF_CHECK (ff_mp_read_bool (&r, &b, "ok", &err) == 0 && b);
    FF_CHECK (ff_mp_read_bool (&r, &b, "ok", &err) == 0 && !b);
    FF_CHECK_INT (ff_mp_peek (&r), FF_MP_END);
    FF_CHECK (ff_mp_read_bool (&r, &b, "ok", &err) == -1);
    FF_CHECK_CONTAINS (err.message, "ok: the data ends");

    n = s_hex ("a3 61 62 63 c4 02 68 69", bytes, sizeof bytes);
    ff_mp_reader_init (&r, bytes, n);
    const char *text;
    const uint8_t *blob;
    size_t length;
    FF_CHECK (ff_mp_read_bin (&r, 10, &blob, &length, "output", &err) == -1);
    FF_CHECK_CONTAINS (err.message, "output: expected bin, found str");
    FF_CHECK (ff_mp_read_str (&r, 2, &text, &length, "job", &err) == -1);
    FF_CHECK_INT (err.code, FF_ELIMIT);
    FF_CHECK_CONTAINS (err.message, "job: 3 bytes, more than the limit (2)");
    FF_CHECK (ff_mp_read_str (&r, 3, &text, &length, "job", &err) == 0);
    FF_CHECK (length == 3 && memcmp (text, "abc", 3) == 0 && text == (const char *) bytes + 1);
    FF_CHECK (ff_mp_read_str (&r, 10, &text, &length, "rig", &err) == -1);
    FF_CHECK_CONTAINS (err.message, "rig: expected str, found bin");
    FF_CHECK (ff_mp_read_bin (&r, 2, &blob, &length, "data", &err) == 0);
    FF_CHECK (length == 2 && memcmp (blob, "hi", 2) == 0);

    //  cstr: copied and terminated, bounded by the buffer, no NUL inside
    char small[4];
    n = s_hex ("a3 61 62 63 a4 61 62 63 64 a2 61 00", bytes, sizeof bytes);
    ff_mp_reader_init (&r, bytes, n);
    FF_CHECK (ff_mp_read_cstr (&r, small, sizeof small, "op", &err) == 0);
    FF_CHECK_STR (small, "abc");
    FF_CHECK (ff_mp_read_cstr (&r, small, sizeof small, "op", &err) == -1);
    FF_CHECK_INT (err.code, FF_ELIMIT);
    FF_CHECK_CONTAINS (err.message, "op: 4 bytes, more than the limit (3)");
    FF_CHECK (ff_mp_skip (&r, &err) == 0);
    FF_CHECK (ff_mp_read_cstr (&r, small, sizeof small, "op", &err) == -1);
    FF_CHECK_CONTAINS (err.message, "op: the string holds a NUL byte");
}

//  Counts and lengths are judged before anything follows them: against the
//  caller's limit (too_large) and against the bytes left (a frame that lies).
void
test_mp_reader_bounds_declared_sizes (void)
{
    uint8_t bytes[64];
    ff_mp_reader_t r;
    ff_err_t err;
    size_t count, length;
    const char *text;

    //  a 10-byte frame declaring 2^32 - 1 elements
    size_t n = s_hex ("dd ff ff ff ff 01 02 03 04 05", bytes, sizeof bytes);
    FF_CHECK_INT (n, 10);
    uint8_t *frame = s_exact (bytes, n);
    ff_mp_reader_init (&r, frame, n);
    FF_CHECK (ff_mp_read_array (&r, 100000, &count, "queries", &err) == -1);
    FF_CHECK_INT (err.code, FF_ELIMIT);
    FF_CHECK_CONTAINS (err.message, "queries: 4294967295 elements, more than the limit (100000)");
    FF_CHECK (ff_mp_read_array (&r, SIZE_MAX, &count, "queries", &err) == -1);
    FF_CHECK_INT (err.code, FF_EINVAL);
    FF_CHECK_CONTAINS (err.message, "declares 4294967295 elements but only 5 bytes follow");
    FF_CHECK (ff_mp_skip (&r, &err) == -1);
    ff_buf_t json;
    ff_buf_init (&json, 0);
    FF_CHECK (ff_mp_to_json (frame, n, &json, &err) == -1);
    ff_buf_free (&json);
    free (frame);

    //  five elements fit in five bytes; six do not
    n = s_hex ("95 01 02 03 04 05", bytes, sizeof bytes);
    ff_mp_reader_init (&r, bytes, n);
    FF_CHECK (ff_mp_read_array (&r, 5, &count, "a", &err) == 0 && count == 5);
    n = s_hex ("96 01 02 03 04 05", bytes, sizeof bytes);
    ff_mp_reader_init (&r, bytes, n);
    FF_CHECK (ff_mp_read_array (&r, 100, &count, "a", &err) == -1);

    //  a map entry needs two bytes
    n = s_hex ("df 00 00 00 03 a1 61 01 a1 62", bytes, sizeof bytes);
    ff_mp_reader_init (&r, bytes, n);
    FF_CHECK (ff_mp_read_map (&r, 100, &count, "params", &err) == -1);
    FF_CHECK_CONTAINS (err.message, "params: declares 3 entries but only 5 bytes follow");
    FF_CHECK (ff_mp_read_map (&r, 2, &count, "params", &err) == -1);
    FF_CHECK_INT (err.code, FF_ELIMIT);

    //  strings and binaries: a 4 GiB declaration in a short frame
    n = s_hex ("db ff ff ff ff 61 62", bytes, sizeof bytes);
    ff_mp_reader_init (&r, bytes, n);
    FF_CHECK (ff_mp_read_str (&r, 1 << 20, &text, &length, "rig", &err) == -1);
    FF_CHECK_INT (err.code, FF_ELIMIT);
    FF_CHECK_CONTAINS (err.message, "rig: 4294967295 bytes, more than the limit (1048576)");
    FF_CHECK (ff_mp_read_str (&r, SIZE_MAX, &text, &length, "rig", &err) == -1);
    FF_CHECK_CONTAINS (err.message, "rig: declares 4294967295 bytes but only 2 follow");
    n = s_hex ("c6 80 00 00 00", bytes, sizeof bytes);
    ff_mp_reader_init (&r, bytes, n);
    const uint8_t *blob;
    FF_CHECK (ff_mp_read_bin (&r, SIZE_MAX, &blob, &length, "data", &err) == -1);
    FF_CHECK (ff_mp_skip (&r, &err) == -1);

    //  nesting: skip and JSON follow FF_MP_MAX_DEPTH levels, no more
    uint8_t nested[FF_MP_MAX_DEPTH + 2];
    for (int depth = FF_MP_MAX_DEPTH; depth <= FF_MP_MAX_DEPTH + 1; depth++) {
        memset (nested, 0x91, (size_t) depth);
        nested[depth] = 0xc0;
        ff_mp_reader_init (&r, nested, (size_t) depth + 1);
        int rc = ff_mp_skip (&r, &err);
        ff_buf_init (&json, 0);
        int json_rc = ff_mp_to_json (nested, (size_t) depth + 1, &json, &err);
        if (depth <= FF_MP_MAX_DEPTH)
            FF_CHECK (rc == 0 && json_rc == 0 && json.length == 2 * (size_t) depth + 4);
        else {
            FF_CHECK (rc == -1 && json_rc == -1);
            FF_CHECK_INT (err.code, FF_ELIMIT);
            FF_CHECK_CONTAINS (err.message, "nested more than 32 deep");
        }
        ff_buf_free (&json);
    }

    //  a NULL frame is an empty one
    ff_mp_reader_init (&r, NULL, 10);
    FF_CHECK_INT (ff_mp_peek (&r), FF_MP_END);
    FF_CHECK (ff_mp_read_map (&r, 10, &count, "the body", &err) == -1);
    FF_CHECK_CONTAINS (err.message, "the body: the data ends where a value should be");
}

//  The writer picks the smallest form, as the spec asks, and the reader
//  reads back every value it writes.
void
test_mp_writer_writes_the_smallest_form (void)
{
    static const struct
    {
        int64_t value;
        const char *hex;
    } ints[] = {{0, "00"},
                {127, "7f"},
                {128, "cc 80"},
                {255, "cc ff"},
                {256, "cd 01 00"},
                {65535, "cd ff ff"},
                {65536, "ce 00 01 00 00"},
                {4294967295LL, "ce ff ff ff ff"},
                {4294967296LL, "cf 00 00 00 01 00 00 00 00"},
                {-1, "ff"},
                {-32, "e0"},
                {-33, "d0 df"},
                {-128, "d0 80"},
                {-129, "d1 ff 7f"},
                {-32768, "d1 80 00"},
                {-32769, "d2 ff ff 7f ff"},
                {INT64_MIN, "d3 80 00 00 00 00 00 00 00"}};
    ff_mp_reader_t r;
    ff_err_t err;
    for (size_t k = 0; k < sizeof ints / sizeof ints[0]; k++) {
        ff_buf_t out;
        ff_buf_init (&out, 0);
        ff_mp_write_int (&out, ints[k].value);
        S_CHECK_BYTES (&out, ints[k].hex);
        int64_t back;
        ff_mp_reader_init (&r, out.data, out.length);
        FF_CHECK (ff_mp_read_int (&r, INT64_MIN, INT64_MAX, &back, "x", &err) == 0);
        FF_CHECK (back == ints[k].value);
        ff_buf_free (&out);
    }
    ff_buf_t out;
    ff_buf_init (&out, 0);
    ff_mp_write_uint (&out, UINT64_MAX);
    S_CHECK_BYTES (&out, "cf ff ff ff ff ff ff ff ff");
    ff_buf_free (&out);
    ff_mp_write_nil (&out);
    ff_mp_write_bool (&out, true);
    ff_mp_write_bool (&out, false);
    ff_mp_write_float (&out, 1.5f);
    ff_mp_write_double (&out, 1.5);
    S_CHECK_BYTES (&out, "c0 c3 c2 ca 3f c0 00 00 cb 3f f8 00 00 00 00 00 00");
    ff_buf_free (&out);

    //  container and string heads at each boundary
    ff_mp_write_array (&out, 15);
    ff_mp_write_array (&out, 16);
    ff_mp_write_array (&out, 65536);
    ff_mp_write_map (&out, 15);
    ff_mp_write_map (&out, 16);
    ff_mp_write_map (&out, 65536);
    S_CHECK_BYTES (&out, "9f dc 00 10 dd 00 01 00 00 8f de 00 10 df 00 01 00 00");
    ff_buf_free (&out);
    static char text[70000];
    memset (text, 'a', sizeof text);
    static const struct
    {
        size_t length;
        const char *str, *bin;
    } heads[] = {{0, "a0", "c4 00"},
                 {31, "bf", "c4 1f"},
                 {32, "d9 20", "c4 20"},
                 {255, "d9 ff", "c4 ff"},
                 {256, "da 01 00", "c5 01 00"},
                 {65535, "da ff ff", "c5 ff ff"},
                 {65536, "db 00 01 00 00", "c6 00 01 00 00"}};
    for (size_t k = 0; k < sizeof heads / sizeof heads[0]; k++) {
        for (int bin = 0; bin < 2; bin++) {
            if (bin)
                ff_mp_write_bin (&out, text, heads[k].length);
            else
                ff_mp_write_strn (&out, text, heads[k].length);
            uint8_t want[8];
            size_t n = s_hex (bin ? heads[k].bin : heads[k].str, want, sizeof want);
            FF_CHECK_INT (out.length, n + heads[k].length);
            FF_CHECK_MSG (memcmp (out.data, want, n) == 0, "%zu: %s", heads[k].length,
                          s_to_hex (out.data, n));
            ff_mp_reader_init (&r, out.data, out.length);
            const uint8_t *bytes;
            size_t length;
            FF_CHECK (ff_mp_skip (&r, &err) == 0 && r.at == out.length);
            ff_mp_reader_init (&r, out.data, out.length);
            if (bin)
                FF_CHECK (ff_mp_read_bin (&r, SIZE_MAX, &bytes, &length, "b", &err) == 0);
            else
                FF_CHECK (ff_mp_read_str (&r, SIZE_MAX, (const char **) &bytes, &length, "s", &err)
                          == 0);
            FF_CHECK (length == heads[k].length && bytes == (const uint8_t *) out.data + n);
            ff_buf_free (&out);
        }
    }
    ff_mp_write_str (&out, NULL);
    ff_mp_write_str (&out, "v");
    S_CHECK_BYTES (&out, "a0 a1 76");
    ff_buf_free (&out);

    //  a buffer's limit shows as failed, never as a truncated value
    ff_buf_t small;
    ff_buf_init (&small, 4);
    ff_mp_write_str (&small, "abcdef");
    FF_CHECK (small.failed);
    ff_buf_free (&small);
}

void
test_mp_to_json_renders_every_kind (void)
{
    ff_buf_t in, json;
    ff_buf_init (&in, 0);
    ff_buf_init (&json, 0);
    ff_err_t err;
    ff_mp_write_map (&in, 7);
    ff_mp_write_str (&in, "ints");
    ff_mp_write_array (&in, 3);
    ff_mp_write_int (&in, INT64_MIN);
    ff_mp_write_uint (&in, UINT64_MAX);
    ff_mp_write_int (&in, 0);
    ff_mp_write_str (&in, "floats");
    ff_mp_write_array (&in, 4);
    ff_mp_write_double (&in, 0.1);
    ff_mp_write_float (&in, -2.5f);
    ff_mp_write_double (&in, -0.0);
    ff_mp_write_double (&in, INFINITY);
    ff_mp_write_str (&in, "text");
    ff_mp_write_strn (&in, "q\"b\\s/\n\t\x01\0\xff\xc3\xa9\xe2\x82", 15);
    ff_mp_write_str (&in, "bin");
    ff_mp_write_bin (&in, "\x00\xff\x10", 3);
    ff_mp_write_str (&in, "empty");
    ff_mp_write_map (&in, 0);
    ff_mp_write_strn (&in, "k\xffy", 3);
    ff_mp_write_nil (&in);
    ff_mp_write_bool (&in, true);
    ff_mp_write_array (&in, 2);
    ff_mp_write_bool (&in, false);
    ff_mp_write_bin (&in, "", 0);
    FF_CHECK (ff_mp_to_json (in.data, in.length, &json, &err) == 0);
    FF_CHECK_STR (json.data, "{\"ints\":[-9223372036854775808,18446744073709551615,0],"
                             "\"floats\":[0.1,-2.5,0,null],"
                             "\"text\":\"q\\\"b\\\\s/\\u000a\\u0009\\u0001\\u0000\xEF\xBF\xBD"
                             "\xc3\xa9\xEF\xBF\xBD\xEF\xBF\xBD\","
                             "\"bin\":\"AP8Q\",\"empty\":{},\"k\xEF\xBF\xBDy\":null,"
                             "\"true\":[false,\"\"]}");
    ff_buf_free (&json);

    //  what follows the value, and a limit on the text, are refused
    ff_buf_append (&in, "\xc0", 1);
    FF_CHECK (ff_mp_to_json (in.data, in.length, &json, &err) == -1);
    FF_CHECK_CONTAINS (err.message, "1 bytes after the value");
    ff_buf_free (&json);
    ff_buf_t small;
    ff_buf_init (&small, 16);
    FF_CHECK (ff_mp_to_json (in.data, in.length - 1, &small, &err) == -1);
    FF_CHECK_INT (err.code, FF_ELIMIT);
    ff_buf_free (&small);
    ff_buf_free (&in);
}

//  Random bytes, and random damage to valid values: the reader and the JSON
//  writer refuse or accept, and never read past the frame.
void
test_mp_random_bytes_never_escape_the_frame (void)
{
    ff_rng_t rng = {20250611};
    int rounds = ff_test_quick () ? 2000 : 50000;
    for (int round = 0; round < rounds; round++) {
        size_t size = ff_rng_next (&rng) % 40;
        uint8_t *data = malloc (size ? size : 1);
        FF_CHECK (data);
        //  bias towards heads, so containers and lengths are common
        static const uint8_t heads[] = {0x92, 0x83, 0xdc, 0xdd, 0xde, 0xdf, 0xd9, 0xda, 0xdb,
                                        0xc4, 0xc5, 0xc6, 0xca, 0xcb, 0xcf, 0xd3, 0xa3, 0xff};
        for (size_t i = 0; i < size; i++) {
            uint64_t pick = ff_rng_next (&rng);
            data[i] = pick % 3 == 0 ? heads[(pick >> 8) % sizeof heads] : (uint8_t) (pick >> 16);
        }
        ff_mp_reader_t r;
        ff_err_t err;
        ff_mp_reader_init (&r, data, size);
        if (ff_mp_skip (&r, &err) == 0)
            FF_CHECK (r.at <= size);
        ff_buf_t json;
        ff_buf_init (&json, 1 << 20);
        ff_mp_to_json (data, size, &json, &err);
        ff_buf_free (&json);
        free (data);
    }
}
