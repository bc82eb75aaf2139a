/*  ff_terrain_io.c - the ASCII and binary terrain formats. */
#include "ff_terrain_io.h"
#include "ff_bytes.h"
#include "ff_number.h"

#include <errno.h>
#include <sodium.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

//  -------------------------------------------------------------------------
//  Canonical encoding, shared with the content id

void
ff__terrain_binary_header (uint8_t header[FF_BINARY_HEADER_SIZE], size_t count)
{
    memcpy (header, FF_BINARY_MAGIC, 4);
    ff_put_u16le (header + 4, FF_BINARY_VERSION);
    ff_put_u16le (header + 6, 0); //  flags: none defined in version 1
    ff_put_u64le (header + 8, (uint64_t) count);
}

void
ff__terrain_binary_record (uint8_t record[FF_BINARY_RECORD_SIZE], const ff_terrain_t *self,
                           size_t i)
{
    for (int a = 0; a < 3; a++) {
        ff_put_f32le (record + 4 * a, self->xyz[3 * i + a]);
        ff_put_f32le (record + 12 + 4 * a, self->nrm[3 * i + a]);
    }
}

size_t
ff_terrain_binary_size (size_t count)
{
    return FF_BINARY_HEADER_SIZE + count * FF_BINARY_RECORD_SIZE + FF_BINARY_CHECKSUM_SIZE;
}

uint8_t *
ff_terrain_encode_binary (const ff_terrain_t *self, size_t *size)
{
    size_t total = ff_terrain_binary_size (self->count);
    uint8_t *data = malloc (total);
    if (!data)
        return NULL;
    ff__terrain_binary_header (data, self->count);
    uint8_t *record = data + FF_BINARY_HEADER_SIZE;
    for (size_t i = 0; i < self->count; i++, record += FF_BINARY_RECORD_SIZE)
        ff__terrain_binary_record (record, self, i);
    crypto_generichash (record, FF_BINARY_CHECKSUM_SIZE, data, total - FF_BINARY_CHECKSUM_SIZE,
                        NULL, 0);
    *size = total;
    return data;
}

ff_terrain_format_t
ff_terrain_format_for_path (const char *path)
{
    size_t length = strlen (path);
    if (length >= 4 && strcmp (path + length - 4, ".ffb") == 0)
        return FF_TERRAIN_BINARY;
    return FF_TERRAIN_ASCII;
}

//  -------------------------------------------------------------------------
//  Input: a stream whose first bytes were already read to tell the format.

typedef struct
{
    FILE *stream;
    uint8_t pending[4]; //  the bytes read to recognise the format
    size_t pending_length;
    size_t pending_at;
} s_input_t;

static int
s_input_getc (s_input_t *self)
{
    if (self->pending_at < self->pending_length)
        return self->pending[self->pending_at++];
    return getc_unlocked (self->stream);
}

static size_t
s_input_read (s_input_t *self, void *buffer, size_t size)
{
    uint8_t *out = buffer;
    size_t done = 0;
    while (done < size && self->pending_at < self->pending_length)
        out[done++] = self->pending[self->pending_at++];
    if (done < size)
        done += fread (out + done, 1, size - done, self->stream);
    return done;
}

//  -------------------------------------------------------------------------
//  Binary reader. The header's count is checked against the limit, and
//  against the size of the input when it is known, before any allocation;
//  for a stream of unknown size the terrain grows as records really arrive,
//  so a lying header costs nothing.

static ff_terrain_t *
s_read_binary (s_input_t *input, const char *name, size_t max_points, long long known_size,
               ff_err_t *err)
{
    uint8_t header[FF_BINARY_HEADER_SIZE];
    size_t got = s_input_read (input, header, sizeof header);
    if (got < sizeof header) {
        ff_err_set (err, FF_EINVAL, "%s: truncated binary terrain: %zu of %d header bytes", name,
                    got, FF_BINARY_HEADER_SIZE);
        return NULL;
    }
    uint16_t version = ff_get_u16le (header + 4);
    uint16_t flags = ff_get_u16le (header + 6);
    uint64_t count = ff_get_u64le (header + 8);
    if (version != FF_BINARY_VERSION) {
        ff_err_set (err, FF_EINVAL,
                    "%s: binary terrain version %u is not supported (this build "
                    "reads version %d)",
                    name, version, FF_BINARY_VERSION);
        return NULL;
    }
    if (flags != 0) {
        ff_err_set (err, FF_EINVAL, "%s: binary terrain flags 0x%04x are not defined in version %d",
                    name, flags, FF_BINARY_VERSION);
        return NULL;
    }
    if (count == 0) {
        ff_err_set (err, FF_EINVAL, "%s: the terrain has no samples", name);
        return NULL;
    }
    size_t limit = max_points ? max_points : FF_DEFAULT_MAX_POINTS;
    if (count > limit) {
        ff_err_set (err, FF_ELIMIT, "%s: %llu samples exceed the limit of %zu", name,
                    (unsigned long long) count, limit);
        return NULL;
    }
    if (known_size >= 0) {
        unsigned long long want = ff_terrain_binary_size ((size_t) count);
        if ((unsigned long long) known_size != want) {
            ff_err_set (err, FF_EINVAL,
                        "%s: %s binary terrain: the header declares %llu samples "
                        "(%llu bytes) but the input has %lld bytes",
                        name, (unsigned long long) known_size < want ? "truncated" : "oversized",
                        (unsigned long long) count, want, known_size);
            return NULL;
        }
    }
    ff_terrain_t *self = ff_terrain_new (limit);
    if (!self || (known_size >= 0 && ff_terrain_reserve (self, (size_t) count, err))) {
        if (!self)
            ff_err_set (err, FF_ENOMEM, "%s: out of memory", name);
        ff_terrain_destroy (&self);
        return NULL;
    }
    crypto_generichash_state state;
    crypto_generichash_init (&state, NULL, 0, FF_BINARY_CHECKSUM_SIZE);
    crypto_generichash_update (&state, header, sizeof header);

    enum
    {
        CHUNK = 4096
    };
    uint8_t *chunk = malloc (CHUNK * FF_BINARY_RECORD_SIZE);
    if (!chunk) {
        ff_err_set (err, FF_ENOMEM, "%s: out of memory", name);
        ff_terrain_destroy (&self);
        return NULL;
    }
    for (uint64_t done = 0; done < count;) {
        size_t want = count - done < CHUNK ? (size_t) (count - done) : CHUNK;
        size_t records =
            s_input_read (input, chunk, want * FF_BINARY_RECORD_SIZE) / FF_BINARY_RECORD_SIZE;
        if (records < want) {
            ff_err_set (err, FF_EINVAL,
                        "%s: truncated binary terrain: the header declares %llu "
                        "samples but the data ends after %llu",
                        name, (unsigned long long) count, (unsigned long long) (done + records));
            free (chunk);
            ff_terrain_destroy (&self);
            return NULL;
        }
        crypto_generichash_update (&state, chunk, records * FF_BINARY_RECORD_SIZE);
        for (size_t i = 0; i < records; i++) {
            const uint8_t *r = chunk + i * FF_BINARY_RECORD_SIZE;
            ff_vec3 p = ff_v3 (ff_get_f32le (r), ff_get_f32le (r + 4), ff_get_f32le (r + 8));
            ff_vec3 n = ff_v3 (ff_get_f32le (r + 12), ff_get_f32le (r + 16), ff_get_f32le (r + 20));
            if (ff_terrain_append (self, p, n, err)) {
                ff_err_prefix (err, "%s: sample %llu: ", name, (unsigned long long) (done + i));
                free (chunk);
                ff_terrain_destroy (&self);
                return NULL;
            }
        }
        done += records;
    }
    free (chunk);
    uint8_t expected[FF_BINARY_CHECKSUM_SIZE], stored[FF_BINARY_CHECKSUM_SIZE];
    crypto_generichash_final (&state, expected, sizeof expected);
    if (s_input_read (input, stored, sizeof stored) != sizeof stored) {
        ff_err_set (err, FF_EINVAL, "%s: truncated binary terrain: the checksum is missing", name);
        ff_terrain_destroy (&self);
        return NULL;
    }
    if (sodium_memcmp (expected, stored, sizeof stored) != 0) {
        ff_err_set (err, FF_EINVAL, "%s: checksum mismatch: the binary terrain is corrupt", name);
        ff_terrain_destroy (&self);
        return NULL;
    }
    if (s_input_getc (input) != EOF) {
        ff_err_set (err, FF_EINVAL, "%s: unexpected bytes after the checksum", name);
        ff_terrain_destroy (&self);
        return NULL;
    }
    return self;
}

//  -------------------------------------------------------------------------
//  ASCII reader. Lines are read into a bounded buffer; a longer line is an
//  error, not a silent split.

typedef struct
{
    s_input_t *input;
    const char *name;
    size_t line_number;
    char line[FF_ASCII_LINE_MAX + 2];
    size_t length;
} s_lines_t;

//  Read the next line without its terminator. 1: a line, 0: end of input,
//  -1: error (line too long, read error).
static int
s_next_line (s_lines_t *self, ff_err_t *err)
{
    self->length = 0;
    int c;
    bool any = false;
    while ((c = s_input_getc (self->input)) != EOF) {
        any = true;
        if (c == '\n')
            break;
        if (self->length >= FF_ASCII_LINE_MAX) {
            ff_err_set (err, FF_EINVAL, "%s:%zu: line longer than %d bytes", self->name,
                        self->line_number + 1, FF_ASCII_LINE_MAX);
            return -1;
        }
        self->line[self->length++] = (char) c;
    }
    if (ferror (self->input->stream)) {
        ff_err_set (err, FF_EIO, "%s: read error: %s", self->name, strerror (errno));
        return -1;
    }
    if (!any)
        return 0;
    if (self->length && self->line[self->length - 1] == '\r')
        self->length--;
    self->line[self->length] = '\0';
    self->line_number++;
    return 1;
}

static bool
s_is_space (char c)
{
    return c == ' ' || c == '\t' || c == '\v' || c == '\f';
}

//  Parse one line into the terrain. Blank and comment-only lines add nothing.
static int
s_parse_line (s_lines_t *lines, ff_terrain_t *self, ff_err_t *err)
{
    const char *text = lines->line;
    size_t length = lines->length;
    if (lines->line_number == 1 && length >= 3 && memcmp (text, "\xEF\xBB\xBF", 3) == 0) {
        text += 3; //  a UTF-8 byte order mark, as some editors write
        length -= 3;
    }
    double values[6];
    int columns = 0;
    size_t at = 0;
    while (at < length) {
        while (at < length && s_is_space (text[at]))
            at++;
        if (at == length || text[at] == '#')
            break;
        size_t start = at;
        while (at < length && !s_is_space (text[at]) && text[at] != '#')
            at++;
        double v;
        if (columns < 6 && !ff_parse_double (text + start, at - start, &v)) {
            //  show the token, its unprintable bytes as '?', so the message stays one line
            char shown[41];
            size_t n = at - start < 40 ? at - start : 40;
            for (size_t i = 0; i < n; i++) {
                unsigned char ch = (unsigned char) text[start + i];
                shown[i] = ch >= 0x20 && ch < 0x7f ? (char) ch : '?';
            }
            shown[n] = '\0';
            return ff_err_set (err, FF_EINVAL, "%s:%zu: column %d: '%s' is not a number",
                               lines->name, lines->line_number, columns + 1, shown);
        }
        if (columns < 6)
            values[columns] = v;
        columns++;
    }
    if (columns == 0)
        return 0;
    if (columns != 6)
        return ff_err_set (err, FF_EINVAL, "%s:%zu: expected 6 numbers (x y z nx ny nz), found %d",
                           lines->name, lines->line_number, columns);
    ff_vec3 p = ff_v3 (values[0], values[1], values[2]);
    ff_vec3 n = ff_v3 (values[3], values[4], values[5]);
    if (ff_terrain_append (self, p, n, err))
        return ff_err_prefix (err, "%s:%zu: ", lines->name, lines->line_number);
    return 0;
}

static ff_terrain_t *
s_read_ascii (s_input_t *input, const char *name, size_t max_points, ff_err_t *err)
{
    ff_terrain_t *self = ff_terrain_new (max_points);
    s_lines_t *lines = calloc (1, sizeof *lines);
    if (!self || !lines) {
        ff_err_set (err, FF_ENOMEM, "%s: out of memory", name);
        goto failed;
    }
    lines->input = input;
    lines->name = name;
    int rc;
    while ((rc = s_next_line (lines, err)) == 1)
        if (s_parse_line (lines, self, err))
            goto failed;
    if (rc < 0)
        goto failed;
    if (self->count == 0) {
        ff_err_set (err, FF_EINVAL, "%s: no samples (the file is empty or only comments)", name);
        goto failed;
    }
    free (lines);
    return self;
failed:
    free (lines);
    ff_terrain_destroy (&self);
    return NULL;
}

//  -------------------------------------------------------------------------
//  Entry points

static ff_terrain_t *
s_read (FILE *stream, const char *name, size_t max_points, long long known_size, ff_err_t *err)
{
    s_input_t input = {.stream = stream};
    input.pending_length = fread (input.pending, 1, 4, stream);
    if (input.pending_length == 4 && memcmp (input.pending, FF_BINARY_MAGIC, 4) == 0)
        return s_read_binary (&input, name, max_points, known_size, err);
    return s_read_ascii (&input, name, max_points, err);
}

ff_terrain_t *
ff_terrain_read_stream (FILE *stream, const char *name, size_t max_points, ff_err_t *err)
{
    return s_read (stream, name, max_points, -1, err);
}

ff_terrain_t *
ff_terrain_read (const char *path, size_t max_points, ff_err_t *err)
{
    if (strcmp (path, "-") == 0)
        return ff_terrain_read_stream (stdin, "<stdin>", max_points, err);
    FILE *stream = fopen (path, "rb");
    if (!stream) {
        ff_err_set (err, FF_EIO, "%s: %s", path, strerror (errno));
        return NULL;
    }
    struct stat info;
    long long known_size = -1;
    if (fstat (fileno (stream), &info) == 0) {
        if (S_ISDIR (info.st_mode)) {
            fclose (stream);
            ff_err_set (err, FF_EIO, "%s: is a directory", path);
            return NULL;
        }
        if (S_ISREG (info.st_mode))
            known_size = (long long) info.st_size;
    }
    ff_terrain_t *self = s_read (stream, path, max_points, known_size, err);
    fclose (stream);
    return self;
}

ff_terrain_t *
ff_terrain_read_buffer (const void *data, size_t size, const char *name, size_t max_points,
                        ff_err_t *err)
{
    if (size == 0) {
        ff_err_set (err, FF_EINVAL, "%s: no samples (the input is empty)", name);
        return NULL;
    }
    FILE *stream = fmemopen ((void *) data, size, "rb");
    if (!stream) {
        ff_err_set (err, FF_ENOMEM, "%s: cannot open the buffer: %s", name, strerror (errno));
        return NULL;
    }
    ff_terrain_t *self = s_read (stream, name, max_points, (long long) size, err);
    fclose (stream);
    return self;
}

static int
s_write_ascii (const ff_terrain_t *self, FILE *stream)
{
    char id[FF_TERRAIN_ID_HEX];
    ff_terrain_id_hex (self, id);
    fprintf (stream, "# footfall terrain: %zu sample%s, id %s\n# x y z nx ny nz\n", self->count,
             self->count == 1 ? "" : "s", id);
    for (size_t i = 0; i < self->count; i++) {
        char v[6][FF_NUMBER_MAX];
        for (int a = 0; a < 3; a++) {
            ff_format_number (v[a], self->xyz[3 * i + a]);
            ff_format_number (v[3 + a], self->nrm[3 * i + a]);
        }
        if (fprintf (stream, "%s %s %s %s %s %s\n", v[0], v[1], v[2], v[3], v[4], v[5]) < 0)
            return -1;
    }
    return 0;
}

static int
s_write_binary (const ff_terrain_t *self, FILE *stream)
{
    uint8_t header[FF_BINARY_HEADER_SIZE];
    ff__terrain_binary_header (header, self->count);
    crypto_generichash_state state;
    crypto_generichash_init (&state, NULL, 0, FF_BINARY_CHECKSUM_SIZE);
    crypto_generichash_update (&state, header, sizeof header);
    if (fwrite (header, sizeof header, 1, stream) != 1)
        return -1;
    enum
    {
        CHUNK = 4096
    };
    uint8_t *chunk = malloc (CHUNK * FF_BINARY_RECORD_SIZE);
    if (!chunk)
        return -1;
    for (size_t done = 0; done < self->count;) {
        size_t n = self->count - done < CHUNK ? self->count - done : CHUNK;
        for (size_t i = 0; i < n; i++)
            ff__terrain_binary_record (chunk + i * FF_BINARY_RECORD_SIZE, self, done + i);
        crypto_generichash_update (&state, chunk, n * FF_BINARY_RECORD_SIZE);
        if (fwrite (chunk, FF_BINARY_RECORD_SIZE, n, stream) != n) {
            free (chunk);
            return -1;
        }
        done += n;
    }
    free (chunk);
    uint8_t checksum[FF_BINARY_CHECKSUM_SIZE];
    crypto_generichash_final (&state, checksum, sizeof checksum);
    return fwrite (checksum, sizeof checksum, 1, stream) == 1 ? 0 : -1;
}

int
ff_terrain_write_stream (const ff_terrain_t *self, FILE *stream, ff_terrain_format_t format,
                         ff_err_t *err)
{
    int rc =
        format == FF_TERRAIN_BINARY ? s_write_binary (self, stream) : s_write_ascii (self, stream);
    if (rc || fflush (stream))
        return ff_err_set (err, FF_EIO, "write failed: %s", strerror (errno));
    return 0;
}

int
ff_terrain_write (const ff_terrain_t *self, const char *path, ff_terrain_format_t format,
                  ff_err_t *err)
{
    if (strcmp (path, "-") == 0)
        return ff_terrain_write_stream (self, stdout, format, err);
    //  A device or a FIFO is written to as it is: renaming over it would
    //  replace the node (as root, -o /dev/null left a regular file in /dev).
    struct stat info;
    if (stat (path, &info) == 0 && !S_ISREG (info.st_mode) && !S_ISDIR (info.st_mode)) {
        FILE *node = fopen (path, "wb");
        if (!node)
            return ff_err_set (err, FF_EIO, "%s: %s", path, strerror (errno));
        int rc = ff_terrain_write_stream (self, node, format, err);
        if (rc)
            ff_err_prefix (err, "%s: ", path);
        if (fclose (node) != 0 && rc == 0)
            rc = ff_err_set (err, FF_EIO, "%s: %s", path, strerror (errno));
        return rc ? -1 : 0;
    }
    //  Write beside the target and rename, so a failed write never leaves a
    //  half terrain under the real name.
    char temp[4096];
    if (snprintf (temp, sizeof temp, "%s.tmp.%ld", path, (long) getpid ()) >= (int) sizeof temp)
        return ff_err_set (err, FF_EINVAL, "%s: path too long", path);
    FILE *stream = fopen (temp, "wb");
    if (!stream)
        return ff_err_set (err, FF_EIO, "%s: %s", path, strerror (errno));
    int rc = ff_terrain_write_stream (self, stream, format, err);
    if (rc)
        ff_err_prefix (err, "%s: ", path);
    if (fclose (stream) != 0 && rc == 0)
        rc = ff_err_set (err, FF_EIO, "%s: %s", path, strerror (errno));
    if (rc == 0 && rename (temp, path) != 0)
        rc = ff_err_set (err, FF_EIO, "%s: %s", path, strerror (errno));
    if (rc)
        remove (temp);
    return rc ? -1 : 0;
}
