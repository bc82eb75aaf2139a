/*  ff_proto.c - the farm's bodies, to msgpack and back (PROTOCOL.md).

    Every decoder has the same shape: open the body (one map, within
    max_message), then for each entry find its key in the body's table of
    known keys (unknown and repeated keys are refused by name) and read its
    value with the bounded reader, then check that the required keys came
    and that nothing follows the map. A failure anywhere frees what was
    built and looks once more through the top-level keys, as far as they
    can be read, for "v" (a version other than 1 outranks every other
    error) and for the job id (so the refusal can carry it).
*/
#include "ff_proto.h"
#include "ff_mp.h"

#include <inttypes.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

//  A map with more entries than this is refused before its keys are read:
//  no body has more than a dozen keys.
#define S_MAP_MAX 64
#define S_FIELD_MAX 96 //  "queries[99999].max_angle" and the like
#define S_KEY_SHOWN 40 //  bytes of an unknown key quoted in an error

//  -------------------------------------------------------------------------
//  Error codes

static const char *const s_error_names[] = {
#define S_NAME(code, name, text) name,
    FF_PROTO_ERROR_LIST (S_NAME)
#undef S_NAME
};

static const char *const s_error_texts[] = {
#define S_TEXT(code, name, text) text,
    FF_PROTO_ERROR_LIST (S_TEXT)
#undef S_TEXT
};

int
ff_proto_fail (ff_proto_failure_t *failure, ff_proto_error_t code, const char *format, ...)
{
    failure->code = code;
    va_list args;
    va_start (args, format);
    vsnprintf (failure->message, sizeof failure->message, format, args);
    va_end (args);
    return -1;
}

const char *
ff_proto_error_name (ff_proto_error_t code)
{
    if (code == FF_PROTO_OK)
        return "ok";
    if (code > FF_PROTO_OK && code < FF_PROTO_ERROR_COUNT)
        return s_error_names[code - 1];
    return "internal";
}

static const char *
s_error_text (ff_proto_error_t code)
{
    if (code > FF_PROTO_OK && code < FF_PROTO_ERROR_COUNT)
        return s_error_texts[code - 1];
    return "internal error";
}

ff_proto_error_t
ff_proto_error_from_name (const char *name)
{
    for (int code = FF_PROTO_OK + 1; name && code < FF_PROTO_ERROR_COUNT; code++)
        if (strcmp (name, s_error_names[code - 1]) == 0)
            return (ff_proto_error_t) code;
    return FF_PROTO_INTERNAL;
}

ff_proto_error_t
ff_proto_error_from_status (ff_status_t status)
{
    switch (status) {
        case FF_EINVAL:
            return FF_PROTO_BAD_REQUEST;
        case FF_ELIMIT:
            return FF_PROTO_TOO_LARGE;
        case FF_ENOFOOTHOLD:
            return FF_PROTO_NO_FOOTHOLD;
        default:
            return FF_PROTO_INTERNAL;
    }
}

ff_proto_error_t
ff_proto_decode_error_code (const ff_err_t *err)
{
    if (!err)
        return FF_PROTO_INTERNAL;
    if (err->code == FF_EUNSUPPORTED)
        return FF_PROTO_UNSUPPORTED_VERSION;
    return ff_proto_error_from_status (err->code);
}

//  -------------------------------------------------------------------------
//  Limits and ids

ff_proto_limits_t
ff_proto_limits_default (void)
{
    ff_proto_limits_t limits = {.max_message = (size_t) 64 << 20,
                                .max_rig = (size_t) 1 << 20,
                                .max_output = (size_t) 63 << 20,
                                .max_chunk = (size_t) 4 << 20,
                                .max_queries = 100000,
                                .max_steps = FF_WALK_MAX_STEPS,
                                .max_waypoints = FF_WALK_MAX_WAYPOINTS,
                                .max_string = 4096,
                                .max_cached = 10000};
    return limits;
}

static const ff_proto_limits_t *
s_limits (const ff_proto_limits_t *limits, ff_proto_limits_t *defaults)
{
    if (limits)
        return limits;
    *defaults = ff_proto_limits_default ();
    return defaults;
}

static bool
s_id_char (char c)
{
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_'
           || c == '.' || c == '-';
}

//  Job ids, client names and worker ids share one alphabet and bound.
static bool
s_id_is_valid (const char *text, size_t length)
{
    if (length < 1 || length > FF_JOB_ID_MAX - 1)
        return false;
    for (size_t i = 0; i < length; i++)
        if (!s_id_char (text[i]))
            return false;
    return true;
}

bool
ff_proto_job_id_is_valid (const char *text)
{
    return text && s_id_is_valid (text, strnlen (text, FF_JOB_ID_MAX));
}

//  -------------------------------------------------------------------------
//  Decoding helpers

//  A field's full name: "where.key", or "key" at the top.
static const char *
s_name (char buffer[S_FIELD_MAX], const char *where, const char *key)
{
    int length = snprintf (buffer, S_FIELD_MAX, "%s%s%s", where, *where ? "." : "", key);
    if (length < 0 || length >= S_FIELD_MAX)
        strcpy (buffer + S_FIELD_MAX - 4, "..."); //  never with Footfall's own names
    return buffer;
}

//  Wire text for an error message: printable ASCII as itself, anything else
//  as '?', at most S_KEY_SHOWN bytes (then "...").
static const char *
s_shown (char buffer[S_KEY_SHOWN + 4], const char *text, size_t length)
{
    size_t n = length < S_KEY_SHOWN ? length : S_KEY_SHOWN;
    for (size_t i = 0; i < n; i++)
        buffer[i] = text[i] >= 0x20 && text[i] < 0x7f && text[i] != '"' ? text[i] : '?';
    strcpy (buffer + n, length > n ? "..." : "");
    return buffer;
}

//  Copy wire text into a fixed buffer, cut at the first NUL and to fit (at
//  a UTF-8 character boundary), always terminated.
static void
s_copy_text (char *buffer, size_t size, const char *text, size_t length)
{
    const char *nul = memchr (text, '\0', length);
    if (nul)
        length = (size_t) (nul - text);
    if (length > size - 1) {
        length = size - 1;
        while (length > 0 && ((unsigned char) text[length] & 0xC0) == 0x80)
            length--;
    }
    memcpy (buffer, text, length);
    buffer[length] = '\0';
}

//  Open a body: it must be one map, within max_message.
static int
s_open (ff_mp_reader_t *r, const void *data, size_t size, const ff_proto_limits_t *limits,
        size_t *count, ff_err_t *err)
{
    if (size > limits->max_message)
        return ff_err_set (err, FF_ELIMIT, "the body: %zu bytes, more than the limit (%zu)", size,
                           limits->max_message);
    ff_mp_reader_init (r, data, size);
    return ff_mp_read_map (r, S_MAP_MAX, count, "the body", err);
}

//  Read one key of a map and find it among keys (NULL-terminated, at most
//  32). Its index, or -1 with err naming the key when it is not a string,
//  not a key of this map, or seen before in it.
static int
s_key (ff_mp_reader_t *r, const char *const *keys, uint32_t *seen, const char *where,
       const ff_proto_limits_t *limits, ff_err_t *err)
{
    char what[S_FIELD_MAX], shown[S_KEY_SHOWN + 4];
    snprintf (what, sizeof what, "%s: a key", *where ? where : "the body");
    const char *text;
    size_t length;
    if (ff_mp_read_str (r, limits->max_string, &text, &length, what, err))
        return -1;
    for (int i = 0; keys[i]; i++)
        if (strlen (keys[i]) == length && memcmp (keys[i], text, length) == 0) {
            if (*seen & (UINT32_C (1) << i))
                return ff_err_set (err, FF_EINVAL, "%s: the key \"%s\" appears twice",
                                   *where ? where : "the body", keys[i]);
            *seen |= UINT32_C (1) << i;
            return i;
        }
    return ff_err_set (err, FF_EINVAL, "%s: unknown key \"%s\"", *where ? where : "the body",
                       s_shown (shown, text, length));
}

#define S_BIT(key) (UINT32_C (1) << (key))

//  The first key of `required` not in `seen`, named as missing.
static int
s_required (uint32_t seen, uint32_t required, const char *const *keys, const char *where,
            ff_err_t *err)
{
    char name[S_FIELD_MAX];
    for (int i = 0; keys[i]; i++)
        if ((required & S_BIT (i)) && !(seen & S_BIT (i)))
            return ff_err_set (err, FF_EINVAL, "%s: missing", s_name (name, where, keys[i]));
    return 0;
}

//  The first key of `forbidden` in `seen`, refused with why.
static int
s_forbidden (uint32_t seen, uint32_t forbidden, const char *const *keys, const char *where,
             const char *why, ff_err_t *err)
{
    char name[S_FIELD_MAX];
    for (int i = 0; keys[i]; i++)
        if ((forbidden & S_BIT (i)) && (seen & S_BIT (i)))
            return ff_err_set (err, FF_EINVAL, "%s: not a key %s", s_name (name, where, keys[i]),
                               why);
    return 0;
}

//  The end of a body: the map was all of it.
static int
s_close (const ff_mp_reader_t *r, ff_err_t *err)
{
    if (r->at != r->size)
        return ff_err_set (err, FF_EINVAL, "the body: %zu bytes after its end", r->size - r->at);
    return 0;
}

static int
s_version (ff_mp_reader_t *r, ff_err_t *err)
{
    int64_t v;
    if (ff_mp_read_int (r, INT64_MIN, INT64_MAX, &v, "v", err))
        return -1;
    if (v != FF_PROTO_VERSION)
        return ff_err_set (err, FF_EUNSUPPORTED,
                           "v: version %" PRId64 " is not supported (this peer speaks %d)", v,
                           FF_PROTO_VERSION);
    return 0;
}

//  A job id, client name or worker id: 1 to 64 of [A-Za-z0-9_.-].
static int
s_id (ff_mp_reader_t *r, const char *what, char out[FF_JOB_ID_MAX], const ff_proto_limits_t *limits,
      ff_err_t *err)
{
    const char *text;
    size_t length;
    char shown[S_KEY_SHOWN + 4];
    if (ff_mp_read_str (r, limits->max_string, &text, &length, what, err))
        return -1;
    if (!s_id_is_valid (text, length))
        return ff_err_set (err, FF_EINVAL, "%s: \"%s\" is not 1 to 64 characters of [A-Za-z0-9_.-]",
                           what, s_shown (shown, text, length));
    memcpy (out, text, length);
    out[length] = '\0';
    return 0;
}

//  A reply's job: a job id, or "" in an error reply to a request too
//  broken to have one (the caller refuses "" in a success).
static int
s_reply_job (ff_mp_reader_t *r, char out[FF_JOB_ID_MAX], const ff_proto_limits_t *limits,
             ff_err_t *err)
{
    if (r->at < r->size && r->data[r->at] == 0xa0) {
        r->at++;
        out[0] = '\0';
        return 0;
    }
    return s_id (r, "job", out, limits, err);
}

//  A success must name its job.
static int
s_success_job (const char *job, ff_err_t *err)
{
    if (!job[0])
        return ff_err_set (err, FF_EINVAL,
                           "job: \"\" is not 1 to 64 characters of [A-Za-z0-9_.-] (a success "
                           "names its job)");
    return 0;
}

static int
s_terrain_id (ff_mp_reader_t *r, const char *what, char out[FF_TERRAIN_ID_HEX],
              const ff_proto_limits_t *limits, ff_err_t *err)
{
    const char *text;
    size_t length;
    char shown[S_KEY_SHOWN + 4];
    if (ff_mp_read_str (r, limits->max_string, &text, &length, what, err))
        return -1;
    char id[FF_TERRAIN_ID_HEX] = "";
    if (length == FF_TERRAIN_ID_HEX - 1) {
        memcpy (id, text, length);
        id[length] = '\0';
    }
    if (!ff_terrain_id_is_valid (id))
        return ff_err_set (err, FF_EINVAL,
                           "%s: \"%s\" is not a terrain id (64 lowercase hex digits)", what,
                           s_shown (shown, text, length));
    memcpy (out, id, sizeof id);
    return 0;
}

//  One of a few words (names, NULL-terminated): its index, or -1 with err
//  naming the field, what was there and what may be.
static int
s_choice (ff_mp_reader_t *r, const char *what, const char *const *names,
          const ff_proto_limits_t *limits, ff_err_t *err)
{
    const char *text;
    size_t length;
    if (ff_mp_read_str (r, limits->max_string, &text, &length, what, err))
        return -1;
    char choices[128] = "";
    for (int i = 0; names[i]; i++) {
        if (strlen (names[i]) == length && memcmp (names[i], text, length) == 0)
            return i;
        size_t used = strlen (choices);
        snprintf (choices + used, sizeof choices - used, "%s%s", i ? ", " : "", names[i]);
    }
    char shown[S_KEY_SHOWN + 4];
    return ff_err_set (err, FF_EINVAL, "%s: \"%s\" is not one of %s", what,
                       s_shown (shown, text, length), choices);
}

static int
s_vec3 (ff_mp_reader_t *r, const char *what, ff_vec3 *out, ff_err_t *err)
{
    size_t count;
    if (ff_mp_read_array (r, SIZE_MAX, &count, what, err))
        return -1;
    if (count != 3)
        return ff_err_set (err, FF_EINVAL, "%s: expected 3 numbers, found %zu", what, count);
    double v[3];
    char name[S_FIELD_MAX];
    for (int a = 0; a < 3; a++) {
        snprintf (name, sizeof name, "%s[%d]", what, a);
        if (ff_mp_read_double (r, &v[a], name, err))
            return -1;
    }
    *out = ff_v3 (v[0], v[1], v[2]);
    return 0;
}

//  Sample coordinates: three float 32, exactly.
static int
s_vec3f (ff_mp_reader_t *r, const char *what, ff_vec3 *out, ff_err_t *err)
{
    size_t count;
    if (ff_mp_read_array (r, SIZE_MAX, &count, what, err))
        return -1;
    if (count != 3)
        return ff_err_set (err, FF_EINVAL, "%s: expected 3 float 32, found %zu values", what,
                           count);
    float v[3];
    char name[S_FIELD_MAX];
    for (int a = 0; a < 3; a++) {
        snprintf (name, sizeof name, "%s[%d]", what, a);
        if (ff_mp_read_float (r, &v[a], name, err))
            return -1;
    }
    *out = ff_v3 (v[0], v[1], v[2]);
    return 0;
}

static int
s_int (ff_mp_reader_t *r, const char *what, int lo, int hi, int *out, ff_err_t *err)
{
    int64_t v;
    if (ff_mp_read_int (r, lo, hi, &v, what, err))
        return -1;
    *out = (int) v;
    return 0;
}

//  A count that is a limit: negative is bad_request, above max too_large.
static int
s_limited (ff_mp_reader_t *r, const char *what, size_t max, int64_t *out, ff_err_t *err)
{
    if (ff_mp_read_int (r, INT64_MIN, INT64_MAX, out, what, err))
        return -1;
    if (*out < 0)
        return ff_err_set (err, FF_EINVAL, "%s: %" PRId64 " is outside [0, %zu]", what, *out, max);
    if ((uint64_t) *out > max)
        return ff_err_set (err, FF_ELIMIT, "%s: %" PRId64 ", more than the limit (%zu)", what, *out,
                           max);
    return 0;
}

//  An error map {"code": str, "message": str}. An unknown code is read as
//  internal (a newer peer's), its message kept.
static int
s_failure (ff_mp_reader_t *r, const char *where, ff_proto_failure_t *failure,
           const ff_proto_limits_t *limits, ff_err_t *err)
{
    static const char *const keys[] = {"code", "message", NULL};
    enum
    {
        K_CODE,
        K_MESSAGE
    };
    size_t count;
    uint32_t seen = 0;
    char name[S_FIELD_MAX];
    if (ff_mp_read_map (r, S_MAP_MAX, &count, where, err))
        return -1;
    for (size_t i = 0; i < count; i++) {
        int key = s_key (r, keys, &seen, where, limits, err);
        if (key < 0)
            return -1;
        const char *text;
        size_t length;
        if (ff_mp_read_str (r, limits->max_string, &text, &length, s_name (name, where, keys[key]),
                            err))
            return -1;
        if (key == K_CODE) {
            char code[32];
            s_copy_text (code, sizeof code, text, length < sizeof code ? length : 0);
            failure->code = ff_proto_error_from_name (code);
        } else
            s_copy_text (failure->message, sizeof failure->message, text, length);
    }
    return s_required (seen, S_BIT (K_CODE) | S_BIT (K_MESSAGE), keys, where, err);
}

//  After a failure: look through the body's top-level keys, as far as they
//  can be read, for "v" and the job id. A "v" other than 1 replaces the
//  error (the version is judged first: to a newer peer the rest may be
//  fine); a valid job id is copied into job (when not NULL) for the refusal.
static void
s_rescue (const void *data, size_t size, ff_err_t *err, char *job)
{
    ff_mp_reader_t r;
    ff_mp_reader_init (&r, data, size);
    size_t count;
    bool wrong_version = false;
    int64_t version = 0;
    if (ff_mp_read_map (&r, SIZE_MAX, &count, "", NULL) == 0)
        for (size_t i = 0; i < count; i++) {
            const char *key;
            size_t length;
            if (ff_mp_read_str (&r, SIZE_MAX, &key, &length, "", NULL))
                break;
            int rc = -1;
            if (length == 1 && key[0] == 'v' && ff_mp_peek (&r) == FF_MP_INT) {
                rc = ff_mp_read_int (&r, INT64_MIN, INT64_MAX, &version, "", NULL);
                if (rc == 0 && version != FF_PROTO_VERSION)
                    wrong_version = true;
            } else if (job && length == 3 && memcmp (key, "job", 3) == 0
                       && ff_mp_peek (&r) == FF_MP_STR) {
                const char *text;
                size_t n;
                rc = ff_mp_read_str (&r, SIZE_MAX, &text, &n, "", NULL);
                if (rc == 0 && s_id_is_valid (text, n)) {
                    memcpy (job, text, n);
                    job[n] = '\0';
                }
            }
            if (rc != 0 && ff_mp_skip (&r, NULL))
                break;
        }
    if (wrong_version && err && err->code != FF_EUNSUPPORTED)
        ff_err_set (err, FF_EUNSUPPORTED,
                    "v: version %" PRId64 " is not supported (this peer speaks %d)", version,
                    FF_PROTO_VERSION);
}

void
ff_proto_peek_job (const void *data, size_t size, char job[FF_JOB_ID_MAX])
{
    job[0] = '\0';
    s_rescue (data, size, NULL, job);
}

//  Find key `name` among the next map's entries and leave the reader at its
//  value: 1, 0 when the map has no such key, -1 when unreadable.
static int
s_peek_key (ff_mp_reader_t *r, const char *name)
{
    size_t count;
    if (ff_mp_read_map (r, SIZE_MAX, &count, "", NULL))
        return -1;
    size_t want = strlen (name);
    for (size_t i = 0; i < count && i < FF_PROTO_PEEK_KEYS; i++) {
        const char *key;
        size_t length;
        if (ff_mp_read_str (r, SIZE_MAX, &key, &length, "", NULL))
            return -1;
        if (length == want && memcmp (key, name, want) == 0)
            return 1;
        if (ff_mp_skip (r, NULL))
            return -1;
    }
    return count > FF_PROTO_PEEK_KEYS ? -1 : 0;
}

int
ff_proto_peek_steps (const void *data, size_t size, int64_t *value)
{
    ff_mp_reader_t r;
    ff_mp_reader_init (&r, data, size);
    int rc = s_peek_key (&r, "params");
    if (rc == 1)
        rc = s_peek_key (&r, "steps");
    if (rc == 1 && ff_mp_read_int (&r, INT64_MIN, INT64_MAX, value, "", NULL))
        rc = -1;
    return rc;
}

int
ff_proto_peek_queries (const void *data, size_t size, uint64_t *value)
{
    ff_mp_reader_t r;
    ff_mp_reader_init (&r, data, size);
    int rc = s_peek_key (&r, "queries");
    size_t count = 0;
    if (rc == 1 && ff_mp_read_array (&r, SIZE_MAX, &count, "", NULL))
        rc = -1;
    if (rc == 1)
        *value = count;
    return rc;
}

int
ff_proto_client_span (const void *data, size_t size, size_t *entries, size_t *from, size_t *to)
{
    ff_mp_reader_t r;
    ff_mp_reader_init (&r, data, size);
    ff_err_t err;
    size_t count;
    if (ff_mp_read_map (&r, SIZE_MAX, &count, "body", &err))
        return -1;
    *entries = r.at;
    *from = *to = size;
    for (size_t i = 0; i < count; i++) {
        size_t entry = r.at;
        const char *key;
        size_t length;
        if (ff_mp_read_str (&r, SIZE_MAX, &key, &length, "key", &err) || ff_mp_skip (&r, &err))
            return -1;
        if (length == 6 && memcmp (key, "client", 6) == 0) {
            *from = entry;
            *to = r.at;
        }
    }
    return 0;
}

//  -------------------------------------------------------------------------
//  Encoding helpers

static int
s_done (const ff_buf_t *out)
{
    return out->failed ? -1 : 0;
}

static void
s_write_key (ff_buf_t *out, const char *key)
{
    ff_mp_write_str (out, key);
}

//  A number the way PROTOCOL.md allows it to cross: an integral value (not
//  -0, within 2^53, where a double holds every integer) as the smallest
//  integer, which reads back as the same double; anything else as float 64.
//  Parameters and points are mostly small integers, and 1 byte beats 9.
static void
s_write_number (ff_buf_t *out, double v)
{
    if (v == floor (v) && fabs (v) <= 9007199254740992.0 && !(v == 0 && signbit (v)))
        ff_mp_write_int (out, (int64_t) v);
    else
        ff_mp_write_double (out, v);
}

static void
s_write_vec3 (ff_buf_t *out, ff_vec3 v)
{
    ff_mp_write_array (out, 3);
    s_write_number (out, v.x);
    s_write_number (out, v.y);
    s_write_number (out, v.z);
}

static void
s_write_vec3f (ff_buf_t *out, ff_vec3 v)
{
    ff_mp_write_array (out, 3);
    ff_mp_write_float (out, (float) v.x);
    ff_mp_write_float (out, (float) v.y);
    ff_mp_write_float (out, (float) v.z);
}

//  A message cut to what every decoder takes (FF_ERR_MESSAGE_MAX - 1 bytes,
//  at a character boundary).
static void
s_write_message (ff_buf_t *out, const char *message)
{
    char text[FF_ERR_MESSAGE_MAX];
    s_copy_text (text, sizeof text, message, strlen (message));
    ff_mp_write_str (out, text);
}

static void
s_write_failure (ff_buf_t *out, ff_proto_error_t code, const char *message)
{
    ff_mp_write_map (out, 2);
    s_write_key (out, "code");
    ff_mp_write_str (out, ff_proto_error_name (code));
    s_write_key (out, "message");
    s_write_message (out, message ? message : s_error_text (code));
}

int
ff_proto_error_encode (const char *job, ff_proto_error_t code, const char *message, ff_buf_t *out)
{
    ff_mp_write_map (out, 4);
    s_write_key (out, "v");
    ff_mp_write_int (out, FF_PROTO_VERSION);
    s_write_key (out, "ok");
    ff_mp_write_bool (out, false);
    s_write_key (out, "job");
    ff_mp_write_str (out, job ? job : "");
    s_write_key (out, "error");
    s_write_failure (out, code, message);
    return s_done (out);
}

//  Doubles equal bit for bit: -0 is not 0, so leaving out a "default" never
//  changes what the walk gets.
static bool
s_same (double a, double b)
{
    return memcmp (&a, &b, sizeof a) == 0;
}

//  -------------------------------------------------------------------------
//  footfall.walk: the request

enum
{
    P_STEPS,
    P_STEP_LENGTH,
    P_STEP_HEIGHT,
    P_FRAMES_PER_STEP,
    P_START_FRAME,
    P_FPS,
    P_TURN,
    P_MAX_TURN,
    P_SLOPE_ADAPT,
    P_AT,
    P_FACING,
    P_UP,
    P_PATH,
    P_STYLE,
    P_KEY_TOLERANCE,
    P_COUNT
};

static const char *const s_param_keys[] = {
    "steps",       "step_length", "step_height",   "frames_per_step",
    "start_frame", "fps",         "turn",          "max_turn",
    "slope_adapt", "at",          "facing",        "up",
    "path",        "style",       "key_tolerance", NULL};

//  The styles by their wire names, in ff_style_t's order.
static const char *const s_style_names[] = {"natural", "thesis", NULL};

//  Which parameters differ from their defaults (those are the ones sent).
static int
s_params_present (const ff_walk_params_t *p, bool present[P_COUNT])
{
    ff_walk_params_t d = ff_walk_params_default ();
    present[P_STEPS] = p->steps != d.steps;
    present[P_STEP_LENGTH] = !isnan (p->step_length);
    present[P_STEP_HEIGHT] = !isnan (p->step_height);
    present[P_FRAMES_PER_STEP] = p->frames_per_step != d.frames_per_step;
    present[P_START_FRAME] = !s_same (p->start_frame, d.start_frame);
    present[P_FPS] = !s_same (p->fps, d.fps);
    present[P_TURN] = !s_same (p->turn, d.turn);
    present[P_MAX_TURN] = !s_same (p->max_turn, d.max_turn);
    present[P_SLOPE_ADAPT] = !s_same (p->slope_adapt, d.slope_adapt);
    present[P_AT] = p->has_at;
    present[P_FACING] = p->has_facing;
    present[P_UP] = p->has_up;
    present[P_PATH] = p->path_count > 0;
    present[P_STYLE] = p->style != d.style;
    present[P_KEY_TOLERANCE] = !isnan (p->key_tolerance);
    int count = 0;
    for (int i = 0; i < P_COUNT; i++)
        count += present[i];
    return count;
}

static int
s_write_params (ff_buf_t *out, const ff_walk_params_t *p, const ff_vec3 *path)
{
    bool present[P_COUNT];
    ff_mp_write_map (out, (size_t) s_params_present (p, present));
    for (int i = 0; i < P_COUNT; i++) {
        if (!present[i])
            continue;
        s_write_key (out, s_param_keys[i]);
        switch (i) {
            case P_STEPS:
                ff_mp_write_int (out, p->steps);
                break;
            case P_STEP_LENGTH:
                s_write_number (out, p->step_length);
                break;
            case P_STEP_HEIGHT:
                s_write_number (out, p->step_height);
                break;
            case P_FRAMES_PER_STEP:
                ff_mp_write_int (out, p->frames_per_step);
                break;
            case P_START_FRAME:
                s_write_number (out, p->start_frame);
                break;
            case P_FPS:
                s_write_number (out, p->fps);
                break;
            case P_TURN:
                s_write_number (out, p->turn);
                break;
            case P_MAX_TURN:
                s_write_number (out, p->max_turn);
                break;
            case P_SLOPE_ADAPT:
                s_write_number (out, p->slope_adapt);
                break;
            case P_AT:
                s_write_vec3 (out, p->at);
                break;
            case P_FACING:
                s_write_vec3 (out, p->facing);
                break;
            case P_UP:
                s_write_vec3 (out, p->up);
                break;
            case P_PATH:
                if (!path)
                    return -1;
                ff_mp_write_array (out, (size_t) p->path_count);
                for (int w = 0; w < p->path_count; w++)
                    s_write_vec3 (out, path[w]);
                break;
            case P_STYLE:
                if (p->style != FF_STYLE_NATURAL && p->style != FF_STYLE_THESIS)
                    return -1; //  no name to send it by
                ff_mp_write_str (out, s_style_names[p->style]);
                break;
            case P_KEY_TOLERANCE:
                s_write_number (out, p->key_tolerance);
                break;
            default:
                break;
        }
    }
    return 0;
}

int
ff_proto_walk_request_encode (const ff_proto_walk_request_t *self, ff_buf_t *out)
{
    if (!self->rig && self->rig_length)
        return -1;
    bool client = self->client[0] != '\0';
    ff_mp_write_map (out, client ? 7 : 6);
    s_write_key (out, "v");
    ff_mp_write_int (out, FF_PROTO_VERSION);
    s_write_key (out, "job");
    ff_mp_write_str (out, self->job);
    if (client) {
        s_write_key (out, "client");
        ff_mp_write_str (out, self->client);
    }
    s_write_key (out, "terrain");
    ff_mp_write_str (out, self->terrain);
    s_write_key (out, "rig");
    ff_mp_write_strn (out, self->rig ? self->rig : "", self->rig_length);
    s_write_key (out, "format");
    ff_mp_write_str (out, ff_walk_format_name (self->format));
    s_write_key (out, "params");
    const ff_vec3 *path = self->params.path ? self->params.path : self->path;
    if (s_write_params (out, &self->params, path))
        return -1;
    return s_done (out);
}

static int
s_read_path (ff_mp_reader_t *r, ff_proto_walk_request_t *self, const ff_proto_limits_t *limits,
             ff_err_t *err)
{
    size_t count;
    if (ff_mp_read_array (r, limits->max_waypoints, &count, "params.path", err))
        return -1;
    if (count > INT_MAX)
        return ff_err_set (err, FF_ELIMIT, "params.path: %zu waypoints, more than the limit (%d)",
                           count, INT_MAX);
    if (count == 0)
        return 0;
    self->path = calloc (count, sizeof *self->path);
    if (!self->path)
        return ff_err_set (err, FF_ENOMEM, "params.path: out of memory for %zu waypoints", count);
    char name[S_FIELD_MAX];
    for (size_t w = 0; w < count; w++) {
        snprintf (name, sizeof name, "params.path[%zu]", w);
        if (s_vec3 (r, name, &self->path[w], err))
            return -1;
    }
    self->params.path = self->path;
    self->params.path_count = (int) count;
    return 0;
}

static int
s_read_param (ff_mp_reader_t *r, int key, ff_proto_walk_request_t *self,
              const ff_proto_limits_t *limits, ff_err_t *err)
{
    ff_walk_params_t *p = &self->params;
    char name[S_FIELD_MAX];
    const char *what = s_name (name, "params", s_param_keys[key]);
    int64_t steps;
    switch (key) {
        case P_STEPS: {
            size_t max = limits->max_steps < INT_MAX ? limits->max_steps : INT_MAX;
            if (s_limited (r, what, max, &steps, err))
                return -1;
            p->steps = (int) steps;
            return 0;
        }
        case P_STEP_LENGTH:
            return ff_mp_read_double (r, &p->step_length, what, err);
        case P_STEP_HEIGHT:
            return ff_mp_read_double (r, &p->step_height, what, err);
        case P_FRAMES_PER_STEP:
            return s_int (r, what, INT_MIN, INT_MAX, &p->frames_per_step, err);
        case P_START_FRAME:
            return ff_mp_read_double (r, &p->start_frame, what, err);
        case P_FPS:
            return ff_mp_read_double (r, &p->fps, what, err);
        case P_TURN:
            return ff_mp_read_double (r, &p->turn, what, err);
        case P_MAX_TURN:
            return ff_mp_read_double (r, &p->max_turn, what, err);
        case P_SLOPE_ADAPT:
            return ff_mp_read_double (r, &p->slope_adapt, what, err);
        case P_AT:
            p->has_at = true;
            return s_vec3 (r, what, &p->at, err);
        case P_FACING:
            p->has_facing = true;
            return s_vec3 (r, what, &p->facing, err);
        case P_UP:
            p->has_up = true;
            return s_vec3 (r, what, &p->up, err);
        case P_PATH:
            return s_read_path (r, self, limits, err);
        case P_STYLE: {
            int style = s_choice (r, what, s_style_names, limits, err);
            if (style < 0)
                return -1;
            p->style = style;
            return 0;
        }
        case P_KEY_TOLERANCE:
            return ff_mp_read_double (r, &p->key_tolerance, what, err);
        default:
            return ff_err_set (err, FF_EINTERNAL, "params: key %d", key);
    }
}

static int
s_read_params (ff_mp_reader_t *r, ff_proto_walk_request_t *self, const ff_proto_limits_t *limits,
               ff_err_t *err)
{
    size_t count;
    uint32_t seen = 0;
    if (ff_mp_read_map (r, S_MAP_MAX, &count, "params", err))
        return -1;
    for (size_t i = 0; i < count; i++) {
        int key = s_key (r, s_param_keys, &seen, "params", limits, err);
        if (key < 0 || s_read_param (r, key, self, limits, err))
            return -1;
    }
    return 0;
}

static int
s_read_rig (ff_mp_reader_t *r, ff_proto_walk_request_t *self, const ff_proto_limits_t *limits,
            ff_err_t *err)
{
    const char *text;
    size_t length;
    if (ff_mp_read_str (r, limits->max_rig, &text, &length, "rig", err))
        return -1;
    self->rig = malloc (length + 1);
    if (!self->rig)
        return ff_err_set (err, FF_ENOMEM, "rig: out of memory for %zu bytes", length);
    memcpy (self->rig, text, length);
    self->rig[length] = '\0';
    self->rig_length = length;
    return 0;
}

static int
s_read_format (ff_mp_reader_t *r, ff_walk_format_t *format, const ff_proto_limits_t *limits,
               ff_err_t *err)
{
    const char *names[FF_FORMAT_COUNT + 1];
    for (int i = 0; i < FF_FORMAT_COUNT; i++)
        names[i] = ff_walk_format_name ((ff_walk_format_t) i);
    names[FF_FORMAT_COUNT] = NULL;
    int choice = s_choice (r, "format", names, limits, err);
    if (choice < 0)
        return -1;
    *format = (ff_walk_format_t) choice;
    return 0;
}

static int
s_walk_request (ff_proto_walk_request_t *self, const void *data, size_t size,
                const ff_proto_limits_t *limits, ff_err_t *err)
{
    static const char *const keys[] = {"v",   "job",    "client", "terrain",
                                       "rig", "format", "params", NULL};
    enum
    {
        K_V,
        K_JOB,
        K_CLIENT,
        K_TERRAIN,
        K_RIG,
        K_FORMAT,
        K_PARAMS
    };
    ff_mp_reader_t r;
    size_t count;
    uint32_t seen = 0;
    if (s_open (&r, data, size, limits, &count, err))
        return -1;
    for (size_t i = 0; i < count; i++) {
        int key = s_key (&r, keys, &seen, "", limits, err), rc = -1;
        switch (key) {
            case K_V:
                rc = s_version (&r, err);
                break;
            case K_JOB:
                rc = s_id (&r, "job", self->job, limits, err);
                break;
            case K_CLIENT:
                rc = s_id (&r, "client", self->client, limits, err);
                break;
            case K_TERRAIN:
                rc = s_terrain_id (&r, "terrain", self->terrain, limits, err);
                break;
            case K_RIG:
                rc = s_read_rig (&r, self, limits, err);
                break;
            case K_FORMAT:
                rc = s_read_format (&r, &self->format, limits, err);
                break;
            case K_PARAMS:
                rc = s_read_params (&r, self, limits, err);
                break;
            default:
                break;
        }
        if (rc)
            return -1;
    }
    uint32_t required = S_BIT (K_V) | S_BIT (K_JOB) | S_BIT (K_TERRAIN) | S_BIT (K_RIG)
                        | S_BIT (K_FORMAT) | S_BIT (K_PARAMS);
    if (s_required (seen, required, keys, "", err))
        return -1;
    return s_close (&r, err);
}

int
ff_proto_walk_request_decode (ff_proto_walk_request_t *self, const void *data, size_t size,
                              const ff_proto_limits_t *limits, ff_err_t *err)
{
    ff_proto_limits_t defaults;
    memset (self, 0, sizeof *self);
    self->params = ff_walk_params_default ();
    if (s_walk_request (self, data, size, s_limits (limits, &defaults), err) == 0)
        return 0;
    ff_proto_walk_request_free (self);
    s_rescue (data, size, err, self->job);
    return -1;
}

void
ff_proto_walk_request_free (ff_proto_walk_request_t *self)
{
    if (!self)
        return;
    free (self->rig);
    free (self->path);
    memset (self, 0, sizeof *self);
}

//  -------------------------------------------------------------------------
//  footfall.walk: the reply

int
ff_proto_walk_reply_encode (const ff_proto_walk_reply_t *self, ff_buf_t *out)
{
    if (!self->ok)
        return ff_proto_error_encode (self->job, self->failure.code, self->failure.message, out);
    if (!self->output && self->output_length)
        return -1;
    ff_mp_write_map (out, 5);
    s_write_key (out, "v");
    ff_mp_write_int (out, FF_PROTO_VERSION);
    s_write_key (out, "job");
    ff_mp_write_str (out, self->job);
    s_write_key (out, "ok");
    ff_mp_write_bool (out, true);
    s_write_key (out, "output");
    ff_mp_write_bin (out, self->output, self->output_length);
    s_write_key (out, "warnings");
    ff_mp_write_int (out, self->warnings);
    return s_done (out);
}

static int
s_read_output (ff_mp_reader_t *r, ff_proto_walk_reply_t *self, const ff_proto_limits_t *limits,
               ff_err_t *err)
{
    const uint8_t *bytes;
    size_t length;
    if (ff_mp_read_bin (r, limits->max_output, &bytes, &length, "output", err))
        return -1;
    self->output = malloc (length + 1);
    if (!self->output)
        return ff_err_set (err, FF_ENOMEM, "output: out of memory for %zu bytes", length);
    memcpy (self->output, bytes, length);
    self->output[length] = '\0';
    self->output_length = length;
    return 0;
}

static int
s_walk_reply (ff_proto_walk_reply_t *self, const void *data, size_t size,
              const ff_proto_limits_t *limits, ff_err_t *err)
{
    static const char *const keys[] = {"v", "job", "ok", "output", "warnings", "error", NULL};
    enum
    {
        K_V,
        K_JOB,
        K_OK,
        K_OUTPUT,
        K_WARNINGS,
        K_ERROR
    };
    ff_mp_reader_t r;
    size_t count;
    uint32_t seen = 0;
    if (s_open (&r, data, size, limits, &count, err))
        return -1;
    for (size_t i = 0; i < count; i++) {
        int key = s_key (&r, keys, &seen, "", limits, err), rc = -1;
        switch (key) {
            case K_V:
                rc = s_version (&r, err);
                break;
            case K_JOB:
                rc = s_reply_job (&r, self->job, limits, err);
                break;
            case K_OK:
                rc = ff_mp_read_bool (&r, &self->ok, "ok", err);
                break;
            case K_OUTPUT:
                rc = s_read_output (&r, self, limits, err);
                break;
            case K_WARNINGS:
                rc = s_int (&r, "warnings", 0, INT_MAX, &self->warnings, err);
                break;
            case K_ERROR:
                rc = s_failure (&r, "error", &self->failure, limits, err);
                break;
            default:
                break;
        }
        if (rc)
            return -1;
    }
    if (s_required (seen, S_BIT (K_V) | S_BIT (K_JOB) | S_BIT (K_OK), keys, "", err))
        return -1;
    uint32_t success = S_BIT (K_OUTPUT) | S_BIT (K_WARNINGS), failure = S_BIT (K_ERROR);
    if (self->ok ? s_success_job (self->job, err) || s_required (seen, success, keys, "", err)
                       || s_forbidden (seen, failure, keys, "", "when ok is true", err)
                 : s_required (seen, failure, keys, "", err)
                       || s_forbidden (seen, success, keys, "", "when ok is false", err))
        return -1;
    return s_close (&r, err);
}

int
ff_proto_walk_reply_decode (ff_proto_walk_reply_t *self, const void *data, size_t size,
                            const ff_proto_limits_t *limits, ff_err_t *err)
{
    ff_proto_limits_t defaults;
    memset (self, 0, sizeof *self);
    if (s_walk_reply (self, data, size, s_limits (limits, &defaults), err) == 0)
        return 0;
    ff_proto_walk_reply_free (self);
    s_rescue (data, size, err, self->job);
    return -1;
}

void
ff_proto_walk_reply_free (ff_proto_walk_reply_t *self)
{
    if (!self)
        return;
    free (self->output);
    memset (self, 0, sizeof *self);
}

//  -------------------------------------------------------------------------
//  footfall.query: the request

enum
{
    Q_OP,
    Q_P,
    Q_FROM,
    Q_DIR,
    Q_LENGTH,
    Q_REACH,
    Q_MAX_ANGLE
};

static const char *const s_query_keys[] = {"op",     "p",     "from",      "dir",
                                           "length", "reach", "max_angle", NULL};

static const char *
s_op_name (ff_query_op_t op)
{
    return op == FF_QUERY_SNAP ? "snap" : op == FF_QUERY_NEXT ? "next" : "normal";
}

static void
s_write_query (ff_buf_t *out, const ff_query_t *q)
{
    if (q->op != FF_QUERY_NEXT) {
        ff_mp_write_map (out, 2);
        s_write_key (out, "op");
        ff_mp_write_str (out, s_op_name (q->op));
        s_write_key (out, "p");
        s_write_vec3 (out, q->p);
        return;
    }
    bool reach = !isnan (q->options.reach), max_angle = !isnan (q->options.max_angle);
    ff_mp_write_map (out, 4 + (size_t) reach + (size_t) max_angle);
    s_write_key (out, "op");
    ff_mp_write_str (out, "next");
    s_write_key (out, "from");
    s_write_vec3 (out, q->p);
    s_write_key (out, "dir");
    s_write_vec3 (out, q->dir);
    s_write_key (out, "length");
    s_write_number (out, q->length);
    if (reach) {
        s_write_key (out, "reach");
        s_write_number (out, q->options.reach);
    }
    if (max_angle) {
        s_write_key (out, "max_angle");
        s_write_number (out, q->options.max_angle);
    }
}

int
ff_proto_query_request_encode (const ff_proto_query_request_t *self, ff_buf_t *out)
{
    if (!self->queries && self->count)
        return -1;
    bool client = self->client[0] != '\0';
    ff_mp_write_map (out, client ? 5 : 4);
    s_write_key (out, "v");
    ff_mp_write_int (out, FF_PROTO_VERSION);
    s_write_key (out, "job");
    ff_mp_write_str (out, self->job);
    if (client) {
        s_write_key (out, "client");
        ff_mp_write_str (out, self->client);
    }
    s_write_key (out, "terrain");
    ff_mp_write_str (out, self->terrain);
    s_write_key (out, "queries");
    ff_mp_write_array (out, self->count);
    for (size_t i = 0; i < self->count && !out->failed; i++)
        s_write_query (out, &self->queries[i]);
    return s_done (out);
}

static int
s_read_op (ff_mp_reader_t *r, const char *what, ff_query_op_t *op, const ff_proto_limits_t *limits,
           ff_err_t *err)
{
    static const char *const names[] = {"snap", "next", "normal", NULL};
    static const ff_query_op_t ops[] = {FF_QUERY_SNAP, FF_QUERY_NEXT, FF_QUERY_NORMAL};
    int choice = s_choice (r, what, names, limits, err);
    if (choice < 0)
        return -1;
    *op = ops[choice];
    return 0;
}

//  One query. The keys may come in any order, so which of them belong is
//  judged once the map is read and the op known.
static int
s_read_query (ff_mp_reader_t *r, const char *where, ff_query_t *q, const ff_proto_limits_t *limits,
              ff_err_t *err)
{
    size_t count;
    uint32_t seen = 0;
    char name[S_FIELD_MAX];
    memset (q, 0, sizeof *q);
    q->options.reach = q->options.max_angle = NAN;
    if (ff_mp_read_map (r, S_MAP_MAX, &count, where, err))
        return -1;
    for (size_t i = 0; i < count; i++) {
        int key = s_key (r, s_query_keys, &seen, where, limits, err), rc = -1;
        const char *what = key >= 0 ? s_name (name, where, s_query_keys[key]) : "";
        switch (key) {
            case Q_OP:
                rc = s_read_op (r, what, &q->op, limits, err);
                break;
            case Q_P:
            case Q_FROM:
                rc = s_vec3 (r, what, &q->p, err);
                break;
            case Q_DIR:
                rc = s_vec3 (r, what, &q->dir, err);
                break;
            case Q_LENGTH:
                rc = ff_mp_read_double (r, &q->length, what, err);
                break;
            case Q_REACH:
                rc = ff_mp_read_double (r, &q->options.reach, what, err);
                break;
            case Q_MAX_ANGLE:
                rc = ff_mp_read_double (r, &q->options.max_angle, what, err);
                break;
            default:
                break;
        }
        if (rc)
            return -1;
    }
    if (s_required (seen, S_BIT (Q_OP), s_query_keys, where, err))
        return -1;
    uint32_t point = S_BIT (Q_P);
    uint32_t next =
        S_BIT (Q_FROM) | S_BIT (Q_DIR) | S_BIT (Q_LENGTH) | S_BIT (Q_REACH) | S_BIT (Q_MAX_ANGLE);
    if (q->op == FF_QUERY_NEXT)
        return s_required (seen, next & ~(S_BIT (Q_REACH) | S_BIT (Q_MAX_ANGLE)), s_query_keys,
                           where, err)
               || s_forbidden (seen, point, s_query_keys, where, "of a next query", err);
    return s_required (seen, point, s_query_keys, where, err)
           || s_forbidden (seen, next, s_query_keys, where,
                           q->op == FF_QUERY_SNAP ? "of a snap query" : "of a normal query", err);
}

static int
s_read_queries (ff_mp_reader_t *r, ff_proto_query_request_t *self, const ff_proto_limits_t *limits,
                ff_err_t *err)
{
    size_t count;
    if (ff_mp_read_array (r, limits->max_queries, &count, "queries", err))
        return -1;
    if (count == 0)
        return 0;
    self->queries = calloc (count, sizeof *self->queries);
    if (!self->queries)
        return ff_err_set (err, FF_ENOMEM, "queries: out of memory for %zu queries", count);
    self->count = count;
    char where[S_FIELD_MAX];
    for (size_t i = 0; i < count; i++) {
        snprintf (where, sizeof where, "queries[%zu]", i);
        if (s_read_query (r, where, &self->queries[i], limits, err))
            return -1;
    }
    return 0;
}

static int
s_query_request (ff_proto_query_request_t *self, const void *data, size_t size,
                 const ff_proto_limits_t *limits, ff_err_t *err)
{
    static const char *const keys[] = {"v", "job", "client", "terrain", "queries", NULL};
    enum
    {
        K_V,
        K_JOB,
        K_CLIENT,
        K_TERRAIN,
        K_QUERIES
    };
    ff_mp_reader_t r;
    size_t count;
    uint32_t seen = 0;
    if (s_open (&r, data, size, limits, &count, err))
        return -1;
    for (size_t i = 0; i < count; i++) {
        int key = s_key (&r, keys, &seen, "", limits, err), rc = -1;
        switch (key) {
            case K_V:
                rc = s_version (&r, err);
                break;
            case K_JOB:
                rc = s_id (&r, "job", self->job, limits, err);
                break;
            case K_CLIENT:
                rc = s_id (&r, "client", self->client, limits, err);
                break;
            case K_TERRAIN:
                rc = s_terrain_id (&r, "terrain", self->terrain, limits, err);
                break;
            case K_QUERIES:
                rc = s_read_queries (&r, self, limits, err);
                break;
            default:
                break;
        }
        if (rc)
            return -1;
    }
    uint32_t required = S_BIT (K_V) | S_BIT (K_JOB) | S_BIT (K_TERRAIN) | S_BIT (K_QUERIES);
    if (s_required (seen, required, keys, "", err))
        return -1;
    return s_close (&r, err);
}

int
ff_proto_query_request_decode (ff_proto_query_request_t *self, const void *data, size_t size,
                               const ff_proto_limits_t *limits, ff_err_t *err)
{
    ff_proto_limits_t defaults;
    memset (self, 0, sizeof *self);
    if (s_query_request (self, data, size, s_limits (limits, &defaults), err) == 0)
        return 0;
    ff_proto_query_request_free (self);
    s_rescue (data, size, err, self->job);
    return -1;
}

void
ff_proto_query_request_free (ff_proto_query_request_t *self)
{
    if (!self)
        return;
    free (self->queries);
    memset (self, 0, sizeof *self);
}

//  -------------------------------------------------------------------------
//  footfall.query: the reply

static void
s_write_answer (ff_buf_t *out, const ff_proto_answer_t *a)
{
    if (!a->ok) {
        ff_mp_write_map (out, 1);
        s_write_key (out, "error");
        s_write_failure (out, a->failure.code, a->failure.message);
        return;
    }
    ff_mp_write_map (out, 3);
    s_write_key (out, "index");
    ff_mp_write_uint (out, a->hit.index);
    s_write_key (out, "point");
    s_write_vec3f (out, a->hit.point);
    s_write_key (out, "normal");
    s_write_vec3f (out, a->hit.normal);
}

int
ff_proto_query_reply_encode (const ff_proto_query_reply_t *self, ff_buf_t *out)
{
    if (!self->ok)
        return ff_proto_error_encode (self->job, self->failure.code, self->failure.message, out);
    if (!self->answers && self->count)
        return -1;
    ff_mp_write_map (out, 4);
    s_write_key (out, "v");
    ff_mp_write_int (out, FF_PROTO_VERSION);
    s_write_key (out, "job");
    ff_mp_write_str (out, self->job);
    s_write_key (out, "ok");
    ff_mp_write_bool (out, true);
    s_write_key (out, "answers");
    ff_mp_write_array (out, self->count);
    for (size_t i = 0; i < self->count && !out->failed; i++)
        s_write_answer (out, &self->answers[i]);
    return s_done (out);
}

static int
s_read_answer (ff_mp_reader_t *r, const char *where, ff_proto_answer_t *a,
               const ff_proto_limits_t *limits, ff_err_t *err)
{
    static const char *const keys[] = {"index", "point", "normal", "error", NULL};
    enum
    {
        K_INDEX,
        K_POINT,
        K_NORMAL,
        K_ERROR
    };
    size_t count;
    uint32_t seen = 0;
    char name[S_FIELD_MAX];
    if (ff_mp_read_map (r, S_MAP_MAX, &count, where, err))
        return -1;
    for (size_t i = 0; i < count; i++) {
        int key = s_key (r, keys, &seen, where, limits, err), rc = -1;
        const char *what = key >= 0 ? s_name (name, where, keys[key]) : "";
        uint64_t index;
        switch (key) {
            case K_INDEX:
                rc = ff_mp_read_uint (r, UINT32_MAX, &index, what, err);
                a->hit.index = (uint32_t) index;
                break;
            case K_POINT:
                rc = s_vec3f (r, what, &a->hit.point, err);
                break;
            case K_NORMAL:
                rc = s_vec3f (r, what, &a->hit.normal, err);
                break;
            case K_ERROR:
                rc = s_failure (r, what, &a->failure, limits, err);
                break;
            default:
                break;
        }
        if (rc)
            return -1;
    }
    uint32_t hit = S_BIT (K_INDEX) | S_BIT (K_POINT) | S_BIT (K_NORMAL);
    a->ok = !(seen & S_BIT (K_ERROR));
    if (a->ok)
        return s_required (seen, hit, keys, where, err);
    return s_forbidden (seen, hit, keys, where, "of an answer that is an error", err);
}

static int
s_read_answers (ff_mp_reader_t *r, ff_proto_query_reply_t *self, const ff_proto_limits_t *limits,
                ff_err_t *err)
{
    size_t count;
    if (ff_mp_read_array (r, limits->max_queries, &count, "answers", err))
        return -1;
    if (count == 0)
        return 0;
    self->answers = calloc (count, sizeof *self->answers);
    if (!self->answers)
        return ff_err_set (err, FF_ENOMEM, "answers: out of memory for %zu answers", count);
    self->count = count;
    char where[S_FIELD_MAX];
    for (size_t i = 0; i < count; i++) {
        snprintf (where, sizeof where, "answers[%zu]", i);
        if (s_read_answer (r, where, &self->answers[i], limits, err))
            return -1;
    }
    return 0;
}

static int
s_query_reply (ff_proto_query_reply_t *self, const void *data, size_t size,
               const ff_proto_limits_t *limits, ff_err_t *err)
{
    static const char *const keys[] = {"v", "job", "ok", "answers", "error", NULL};
    enum
    {
        K_V,
        K_JOB,
        K_OK,
        K_ANSWERS,
        K_ERROR
    };
    ff_mp_reader_t r;
    size_t count;
    uint32_t seen = 0;
    if (s_open (&r, data, size, limits, &count, err))
        return -1;
    for (size_t i = 0; i < count; i++) {
        int key = s_key (&r, keys, &seen, "", limits, err), rc = -1;
        switch (key) {
            case K_V:
                rc = s_version (&r, err);
                break;
            case K_JOB:
                rc = s_reply_job (&r, self->job, limits, err);
                break;
            case K_OK:
                rc = ff_mp_read_bool (&r, &self->ok, "ok", err);
                break;
            case K_ANSWERS:
                rc = s_read_answers (&r, self, limits, err);
                break;
            case K_ERROR:
                rc = s_failure (&r, "error", &self->failure, limits, err);
                break;
            default:
                break;
        }
        if (rc)
            return -1;
    }
    if (s_required (seen, S_BIT (K_V) | S_BIT (K_JOB) | S_BIT (K_OK), keys, "", err))
        return -1;
    uint32_t success = S_BIT (K_ANSWERS), failure = S_BIT (K_ERROR);
    if (self->ok ? s_success_job (self->job, err) || s_required (seen, success, keys, "", err)
                       || s_forbidden (seen, failure, keys, "", "when ok is true", err)
                 : s_required (seen, failure, keys, "", err)
                       || s_forbidden (seen, success, keys, "", "when ok is false", err))
        return -1;
    return s_close (&r, err);
}

int
ff_proto_query_reply_decode (ff_proto_query_reply_t *self, const void *data, size_t size,
                             const ff_proto_limits_t *limits, ff_err_t *err)
{
    ff_proto_limits_t defaults;
    memset (self, 0, sizeof *self);
    if (s_query_reply (self, data, size, s_limits (limits, &defaults), err) == 0)
        return 0;
    ff_proto_query_reply_free (self);
    s_rescue (data, size, err, self->job);
    return -1;
}

void
ff_proto_query_reply_free (ff_proto_query_reply_t *self)
{
    if (!self)
        return;
    free (self->answers);
    memset (self, 0, sizeof *self);
}

//  -------------------------------------------------------------------------
//  footfall.terrain: the request

static const char *
s_terrain_op_name (ff_terrain_op_t op)
{
    return op == FF_TERRAIN_OP_HAS ? "has" : op == FF_TERRAIN_OP_PUT ? "put" : "get";
}

int
ff_proto_terrain_request_encode (const ff_proto_terrain_request_t *self, ff_buf_t *out)
{
    if ((unsigned) self->op > FF_TERRAIN_OP_GET || (!self->data && self->data_length))
        return -1;
    bool client = self->client[0] != '\0';
    size_t extra = self->op == FF_TERRAIN_OP_PUT ? 3 : self->op == FF_TERRAIN_OP_GET ? 2 : 0;
    ff_mp_write_map (out, 3 + (size_t) client + extra);
    s_write_key (out, "v");
    ff_mp_write_int (out, FF_PROTO_VERSION);
    s_write_key (out, "op");
    ff_mp_write_str (out, s_terrain_op_name (self->op));
    if (client) {
        s_write_key (out, "client");
        ff_mp_write_str (out, self->client);
    }
    s_write_key (out, "terrain");
    ff_mp_write_str (out, self->terrain);
    if (self->op != FF_TERRAIN_OP_HAS) {
        s_write_key (out, "offset");
        ff_mp_write_uint (out, self->offset);
    }
    if (self->op == FF_TERRAIN_OP_PUT) {
        s_write_key (out, "total");
        ff_mp_write_uint (out, self->total);
        s_write_key (out, "data");
        ff_mp_write_bin (out, self->data ? self->data : (const uint8_t *) "", self->data_length);
    }
    if (self->op == FF_TERRAIN_OP_GET) {
        s_write_key (out, "length");
        ff_mp_write_uint (out, self->length);
    }
    return s_done (out);
}

static int
s_read_terrain_op (ff_mp_reader_t *r, ff_terrain_op_t *op, const ff_proto_limits_t *limits,
                   ff_err_t *err)
{
    static const char *const names[] = {"has", "put", "get", NULL};
    static const ff_terrain_op_t ops[] = {FF_TERRAIN_OP_HAS, FF_TERRAIN_OP_PUT, FF_TERRAIN_OP_GET};
    int choice = s_choice (r, "op", names, limits, err);
    if (choice < 0)
        return -1;
    *op = ops[choice];
    return 0;
}

static int
s_terrain_request (ff_proto_terrain_request_t *self, const void *data, size_t size,
                   const ff_proto_limits_t *limits, ff_err_t *err)
{
    static const char *const keys[] = {"v",     "op",   "client", "terrain", "offset",
                                       "total", "data", "length", NULL};
    enum
    {
        K_V,
        K_OP,
        K_CLIENT,
        K_TERRAIN,
        K_OFFSET,
        K_TOTAL,
        K_DATA,
        K_LENGTH
    };
    ff_mp_reader_t r;
    size_t count;
    uint32_t seen = 0;
    uint64_t length = 0;
    size_t max_chunk = limits->max_chunk < UINT32_MAX ? limits->max_chunk : UINT32_MAX;
    if (s_open (&r, data, size, limits, &count, err))
        return -1;
    for (size_t i = 0; i < count; i++) {
        int key = s_key (&r, keys, &seen, "", limits, err), rc = -1;
        switch (key) {
            case K_V:
                rc = s_version (&r, err);
                break;
            case K_OP:
                rc = s_read_terrain_op (&r, &self->op, limits, err);
                break;
            case K_CLIENT:
                rc = s_id (&r, "client", self->client, limits, err);
                break;
            case K_TERRAIN:
                rc = s_terrain_id (&r, "terrain", self->terrain, limits, err);
                break;
            case K_OFFSET:
                rc = ff_mp_read_uint (&r, UINT64_MAX, &self->offset, "offset", err);
                break;
            case K_TOTAL:
                rc = ff_mp_read_uint (&r, UINT64_MAX, &self->total, "total", err);
                break;
            case K_DATA:
                rc = ff_mp_read_bin (&r, max_chunk, &self->data, &self->data_length, "data", err);
                break;
            case K_LENGTH:
                rc = ff_mp_read_uint (&r, UINT64_MAX, &length, "length", err);
                if (rc == 0 && length > max_chunk)
                    rc = ff_err_set (err, FF_ELIMIT,
                                     "length: %" PRIu64 " bytes, more than the limit (%zu)", length,
                                     max_chunk);
                self->length = (uint32_t) length;
                break;
            default:
                break;
        }
        if (rc)
            return -1;
    }
    if (s_required (seen, S_BIT (K_V) | S_BIT (K_OP) | S_BIT (K_TERRAIN), keys, "", err))
        return -1;
    uint32_t put = S_BIT (K_OFFSET) | S_BIT (K_TOTAL) | S_BIT (K_DATA);
    uint32_t get = S_BIT (K_OFFSET) | S_BIT (K_LENGTH);
    uint32_t wanted = self->op == FF_TERRAIN_OP_PUT ? put : self->op == FF_TERRAIN_OP_GET ? get : 0;
    const char *why = self->op == FF_TERRAIN_OP_PUT   ? "of a put"
                      : self->op == FF_TERRAIN_OP_GET ? "of a get"
                                                      : "of a has";
    if (s_required (seen, wanted, keys, "", err)
        || s_forbidden (seen, (put | get) & ~wanted, keys, "", why, err))
        return -1;
    if (self->op == FF_TERRAIN_OP_PUT
        && (self->offset > self->total || self->data_length > self->total - self->offset))
        return ff_err_set (err, FF_EINVAL,
                           "data: %zu bytes at offset %" PRIu64 " end past total (%" PRIu64 ")",
                           self->data_length, self->offset, self->total);
    return s_close (&r, err);
}

int
ff_proto_terrain_request_decode (ff_proto_terrain_request_t *self, const void *data, size_t size,
                                 const ff_proto_limits_t *limits, ff_err_t *err)
{
    ff_proto_limits_t defaults;
    memset (self, 0, sizeof *self);
    if (s_terrain_request (self, data, size, s_limits (limits, &defaults), err) == 0)
        return 0;
    memset (self, 0, sizeof *self);
    s_rescue (data, size, err, NULL);
    return -1;
}

//  -------------------------------------------------------------------------
//  footfall.terrain: the reply

int
ff_proto_terrain_reply_encode (const ff_proto_terrain_reply_t *self, ff_buf_t *out)
{
    if (!self->ok)
        return ff_proto_error_encode ("", self->failure.code, self->failure.message, out);
    if ((unsigned) self->op > FF_TERRAIN_OP_GET || (!self->data && self->data_length))
        return -1;
    ff_mp_write_map (out, 4);
    s_write_key (out, "v");
    ff_mp_write_int (out, FF_PROTO_VERSION);
    s_write_key (out, "ok");
    ff_mp_write_bool (out, true);
    switch (self->op) {
        case FF_TERRAIN_OP_HAS:
            s_write_key (out, "has");
            ff_mp_write_bool (out, self->has);
            s_write_key (out, "size");
            ff_mp_write_uint (out, self->size);
            break;
        case FF_TERRAIN_OP_PUT:
            s_write_key (out, "received");
            ff_mp_write_uint (out, self->received);
            s_write_key (out, "complete");
            ff_mp_write_bool (out, self->complete);
            break;
        case FF_TERRAIN_OP_GET:
            s_write_key (out, "size");
            ff_mp_write_uint (out, self->size);
            s_write_key (out, "data");
            ff_mp_write_bin (out, self->data ? self->data : (const uint8_t *) "",
                             self->data_length);
            break;
    }
    return s_done (out);
}

static int
s_terrain_reply (ff_proto_terrain_reply_t *self, const void *data, size_t size,
                 const ff_proto_limits_t *limits, ff_err_t *err)
{
    static const char *const keys[] = {"v",    "ok",       "job",      "error", "has",
                                       "size", "received", "complete", "data",  NULL};
    enum
    {
        K_V,
        K_OK,
        K_JOB,
        K_ERROR,
        K_HAS,
        K_SIZE,
        K_RECEIVED,
        K_COMPLETE,
        K_DATA
    };
    ff_mp_reader_t r;
    size_t count;
    uint32_t seen = 0;
    char job[FF_JOB_ID_MAX]; //  terrain requests have no job: kept nowhere
    if (s_open (&r, data, size, limits, &count, err))
        return -1;
    for (size_t i = 0; i < count; i++) {
        int key = s_key (&r, keys, &seen, "", limits, err), rc = -1;
        switch (key) {
            case K_V:
                rc = s_version (&r, err);
                break;
            case K_OK:
                rc = ff_mp_read_bool (&r, &self->ok, "ok", err);
                break;
            case K_JOB:
                rc = s_reply_job (&r, job, limits, err);
                break;
            case K_ERROR:
                rc = s_failure (&r, "error", &self->failure, limits, err);
                break;
            case K_HAS:
                rc = ff_mp_read_bool (&r, &self->has, "has", err);
                break;
            case K_SIZE:
                rc = ff_mp_read_uint (&r, UINT64_MAX, &self->size, "size", err);
                break;
            case K_RECEIVED:
                rc = ff_mp_read_uint (&r, UINT64_MAX, &self->received, "received", err);
                break;
            case K_COMPLETE:
                rc = ff_mp_read_bool (&r, &self->complete, "complete", err);
                break;
            case K_DATA:
                rc = ff_mp_read_bin (&r, limits->max_chunk, &self->data, &self->data_length, "data",
                                     err);
                break;
            default:
                break;
        }
        if (rc)
            return -1;
    }
    if (s_required (seen, S_BIT (K_V) | S_BIT (K_OK), keys, "", err))
        return -1;
    uint32_t has = S_BIT (K_HAS) | S_BIT (K_SIZE), put = S_BIT (K_RECEIVED) | S_BIT (K_COMPLETE),
             get = S_BIT (K_SIZE) | S_BIT (K_DATA), failure = S_BIT (K_JOB) | S_BIT (K_ERROR);
    if (!self->ok)
        return s_required (seen, S_BIT (K_ERROR), keys, "", err)
               || s_forbidden (seen, has | put | get, keys, "", "when ok is false", err)
               || s_close (&r, err);
    if (seen & S_BIT (K_HAS))
        self->op = FF_TERRAIN_OP_HAS;
    else if (seen & put)
        self->op = FF_TERRAIN_OP_PUT;
    else if (seen & S_BIT (K_DATA))
        self->op = FF_TERRAIN_OP_GET;
    else
        return ff_err_set (err, FF_EINVAL, "the body: has, received or data is missing");
    uint32_t wanted = self->op == FF_TERRAIN_OP_HAS   ? has
                      : self->op == FF_TERRAIN_OP_PUT ? put
                                                      : get;
    const char *why = self->op == FF_TERRAIN_OP_HAS   ? "of a has reply"
                      : self->op == FF_TERRAIN_OP_PUT ? "of a put reply"
                                                      : "of a get reply";
    if (s_required (seen, wanted, keys, "", err)
        || s_forbidden (seen, (has | put | get | failure) & ~wanted, keys, "", why, err))
        return -1;
    return s_close (&r, err);
}

int
ff_proto_terrain_reply_decode (ff_proto_terrain_reply_t *self, const void *data, size_t size,
                               const ff_proto_limits_t *limits, ff_err_t *err)
{
    ff_proto_limits_t defaults;
    memset (self, 0, sizeof *self);
    if (s_terrain_reply (self, data, size, s_limits (limits, &defaults), err) == 0)
        return 0;
    memset (self, 0, sizeof *self);
    s_rescue (data, size, err, NULL);
    return -1;
}

//  -------------------------------------------------------------------------
//  The worker report

int
ff_proto_worker_report_encode (const ff_proto_worker_report_t *self, ff_buf_t *out)
{
    if (!self->cached && self->cached_count)
        return -1;
    ff_mp_write_map (out, 6 + (self->host[0] != '\0') + (self->name[0] != '\0') + (self->pid > 0));
    s_write_key (out, "v");
    ff_mp_write_int (out, FF_PROTO_VERSION);
    s_write_key (out, "worker");
    ff_mp_write_str (out, self->worker);
    if (self->host[0]) {
        s_write_key (out, "host");
        ff_mp_write_str (out, self->host);
    }
    if (self->name[0]) {
        s_write_key (out, "name");
        ff_mp_write_str (out, self->name);
    }
    if (self->pid > 0) {
        s_write_key (out, "pid");
        ff_mp_write_int (out, self->pid);
    }
    s_write_key (out, "threads");
    ff_mp_write_int (out, self->threads);
    s_write_key (out, "cache_bytes");
    ff_mp_write_uint (out, self->cache_bytes);
    s_write_key (out, "cache_limit");
    ff_mp_write_uint (out, self->cache_limit);
    s_write_key (out, "cached");
    ff_mp_write_array (out, self->cached_count);
    for (size_t i = 0; i < self->cached_count && !out->failed; i++)
        ff_mp_write_str (out, self->cached[i]);
    return s_done (out);
}

static int
s_read_cached (ff_mp_reader_t *r, ff_proto_worker_report_t *self, const ff_proto_limits_t *limits,
               ff_err_t *err)
{
    size_t count;
    if (ff_mp_read_array (r, limits->max_cached, &count, "cached", err))
        return -1;
    if (count == 0)
        return 0;
    self->cached = calloc (count, sizeof *self->cached);
    if (!self->cached)
        return ff_err_set (err, FF_ENOMEM, "cached: out of memory for %zu ids", count);
    self->cached_count = count;
    char name[S_FIELD_MAX];
    for (size_t i = 0; i < count; i++) {
        snprintf (name, sizeof name, "cached[%zu]", i);
        if (s_terrain_id (r, name, self->cached[i], limits, err))
            return -1;
    }
    return 0;
}

static int
s_worker_report (ff_proto_worker_report_t *self, const void *data, size_t size,
                 const ff_proto_limits_t *limits, ff_err_t *err)
{
    static const char *const keys[] = {"v",      "worker", "threads", "cache_bytes", "cache_limit",
                                       "cached", "host",   "name",    "pid",         NULL};
    enum
    {
        K_V,
        K_WORKER,
        K_THREADS,
        K_CACHE_BYTES,
        K_CACHE_LIMIT,
        K_CACHED,
        K_HOST, //  the three optional keys
        K_NAME,
        K_PID
    };
    ff_mp_reader_t r;
    size_t count;
    uint32_t seen = 0;
    if (s_open (&r, data, size, limits, &count, err))
        return -1;
    for (size_t i = 0; i < count; i++) {
        int key = s_key (&r, keys, &seen, "", limits, err), rc = -1;
        switch (key) {
            case K_V:
                rc = s_version (&r, err);
                break;
            case K_WORKER:
                rc = s_id (&r, "worker", self->worker, limits, err);
                break;
            case K_THREADS:
                rc = s_int (&r, "threads", 1, FF_PROTO_MAX_THREADS, &self->threads, err);
                break;
            case K_CACHE_BYTES:
                rc = ff_mp_read_uint (&r, UINT64_MAX, &self->cache_bytes, "cache_bytes", err);
                break;
            case K_CACHE_LIMIT:
                rc = ff_mp_read_uint (&r, UINT64_MAX, &self->cache_limit, "cache_limit", err);
                break;
            case K_CACHED:
                rc = s_read_cached (&r, self, limits, err);
                break;
            case K_HOST:
                rc = s_id (&r, "host", self->host, limits, err);
                break;
            case K_NAME:
                rc = s_id (&r, "name", self->name, limits, err);
                break;
            case K_PID:
                rc = s_int (&r, "pid", 1, INT32_MAX, &self->pid, err);
                break;
            default:
                break;
        }
        if (rc)
            return -1;
    }
    if (s_required (seen, S_BIT (K_CACHED + 1) - 1, keys, "", err))
        return -1;
    return s_close (&r, err);
}

int
ff_proto_worker_report_decode (ff_proto_worker_report_t *self, const void *data, size_t size,
                               const ff_proto_limits_t *limits, ff_err_t *err)
{
    ff_proto_limits_t defaults;
    memset (self, 0, sizeof *self);
    if (s_worker_report (self, data, size, s_limits (limits, &defaults), err) == 0)
        return 0;
    ff_proto_worker_report_free (self);
    s_rescue (data, size, err, NULL);
    return -1;
}

void
ff_proto_safe_id (const char *text, char out[FF_JOB_ID_MAX])
{
    size_t i = 0;
    for (; text && text[i] && i < FF_JOB_ID_MAX - 1; i++)
        out[i] = s_id_char (text[i]) ? text[i] : '_';
    out[i] = '\0';
}

void
ff_proto_worker_report_free (ff_proto_worker_report_t *self)
{
    if (!self)
        return;
    free (self->cached);
    memset (self, 0, sizeof *self);
}

//  -------------------------------------------------------------------------
//  Any reply, peeked at; the status request

static int
s_peek (const void *data, size_t size, bool *ok, ff_proto_failure_t *failure, ff_err_t *err)
{
    //  A peek allocates nothing, and the bytes are in memory already (their
    //  socket's ZMQ_MAXMSGSIZE bounded them): no size limit of its own, so a
    //  broker or client configured for larger messages can peek at them.
    ff_proto_limits_t limits = ff_proto_limits_default ();
    limits.max_message = SIZE_MAX;
    ff_mp_reader_t r;
    size_t count;
    bool seen_v = false, seen_ok = false, seen_error = false;
    if (s_open (&r, data, size, &limits, &count, err))
        return -1;
    for (size_t i = 0; i < count; i++) {
        const char *key;
        size_t length;
        int rc;
        if (ff_mp_read_str (&r, limits.max_string, &key, &length, "the body: a key", err))
            return -1;
        if (length == 1 && key[0] == 'v' && !seen_v) {
            seen_v = true;
            rc = s_version (&r, err);
        } else if (length == 2 && memcmp (key, "ok", 2) == 0 && !seen_ok) {
            seen_ok = true;
            rc = ff_mp_read_bool (&r, ok, "ok", err);
        } else if (length == 5 && memcmp (key, "error", 5) == 0 && !seen_error) {
            seen_error = true;
            rc = s_failure (&r, "error", failure, &limits, err);
        } else
            rc = ff_mp_skip (&r, err);
        if (rc)
            return -1;
    }
    if (!seen_v)
        return ff_err_set (err, FF_EINVAL, "v: missing");
    if (!seen_ok)
        return ff_err_set (err, FF_EINVAL, "ok: missing");
    if (!*ok && !seen_error)
        return ff_err_set (err, FF_EINVAL, "error: missing");
    return s_close (&r, err);
}

int
ff_proto_reply_peek (const void *data, size_t size, bool *ok, ff_proto_failure_t *failure,
                     ff_err_t *err)
{
    ff_proto_failure_t scratch;
    bool value = false;
    if (!failure)
        failure = &scratch;
    memset (failure, 0, sizeof *failure);
    int rc = s_peek (data, size, &value, failure, err);
    if (rc) {
        memset (failure, 0, sizeof *failure);
        value = false;
        s_rescue (data, size, err, NULL);
    } else if (value)
        memset (failure, 0, sizeof *failure);
    if (ok)
        *ok = value;
    return rc;
}

int
ff_proto_status_request_encode (ff_buf_t *out)
{
    ff_mp_write_map (out, 1);
    s_write_key (out, "v");
    ff_mp_write_int (out, FF_PROTO_VERSION);
    return s_done (out);
}

int
ff_proto_status_request_decode (const void *data, size_t size, const ff_proto_limits_t *limits,
                                ff_err_t *err)
{
    static const char *const keys[] = {"v", NULL};
    ff_proto_limits_t defaults;
    limits = s_limits (limits, &defaults);
    ff_mp_reader_t r;
    size_t count;
    uint32_t seen = 0;
    int rc = s_open (&r, data, size, limits, &count, err);
    for (size_t i = 0; rc == 0 && i < count; i++)
        rc = s_key (&r, keys, &seen, "", limits, err) < 0 || s_version (&r, err) ? -1 : 0;
    if (rc == 0)
        rc = s_required (seen, S_BIT (0), keys, "", err) || s_close (&r, err) ? -1 : 0;
    if (rc)
        s_rescue (data, size, err, NULL);
    return rc;
}
