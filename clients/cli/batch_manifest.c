/*  batch_manifest.c - what made each output of a batch (batch_manifest.h). */
#include "batch_manifest.h"
#include "cli.h"
#include "ff_buf.h"
#include "ff_error.h"

#include <czmq.h>
#include <errno.h>
#include <limits.h>
#include <sodium.h>
#include <stdlib.h>
#include <string.h>

struct cli_manifest
{
    char path[PATH_MAX];
    zhash_t *entries; //  out -> "request\nterrain\nengine", owned strings
    FILE *file;       //  for appending, once the first entry is recorded
};

//  An entry's value, as kept in entries. NULL when out of memory.
static char *
s_value (const char *request, const char *terrain, const char *engine)
{
    size_t length = strlen (request) + strlen (terrain) + strlen (engine) + 3;
    char *value = malloc (length);
    if (value)
        snprintf (value, length, "%s\n%s\n%s", request, terrain, engine);
    return value;
}

static const char *
s_string (json_t *object, const char *key)
{
    json_t *value = json_object_get (object, key);
    return json_is_string (value) ? json_string_value (value) : NULL;
}

//  Keep one line's entry; false when the line is not one.
static bool
s_read_entry (cli_manifest_t *self, const char *text, size_t length)
{
    json_t *line = json_loadb (text, length, 0, NULL);
    const char *out = s_string (line, "out"), *request = s_string (line, "request");
    const char *terrain = s_string (line, "terrain"), *engine = s_string (line, "engine");
    bool ok = json_is_object (line) && out && request && terrain && engine
              && !strchr (request, '\n') && !strchr (terrain, '\n');
    char *value = ok ? s_value (request, terrain, engine) : NULL;
    if (value) {
        zhash_update (self->entries, out, value);
        zhash_freefn (self->entries, out, free);
    }
    json_decref (line);
    return ok;
}

cli_manifest_t *
cli_manifest_new (const char *directory, int *rc)
{
    cli_manifest_t *self = calloc (1, sizeof *self);
    if (self)
        self->entries = zhash_new ();
    if (!self || !self->entries) {
        free (self);
        *rc = cli_fail (CLI_INTERNAL, "out of memory");
        return NULL;
    }
    snprintf (self->path, sizeof self->path, "%s/%s", directory, CLI_MANIFEST_NAME);
    FILE *file = fopen (self->path, "rb");
    if (!file && errno == ENOENT)
        return self;
    if (!file) {
        *rc = cli_fail (CLI_NOINPUT, "%s: %s", self->path, strerror (errno));
        cli_manifest_destroy (&self);
        return NULL;
    }
    char *line = NULL;
    size_t capacity = 0, number = 0;
    ssize_t length;
    bool warned = false;
    while ((length = getline (&line, &capacity, file)) >= 0) {
        number++;
        if (strspn (line, " \t\r\n") == (size_t) length
            || s_read_entry (self, line, (size_t) length) || warned)
            continue;
        cli_warn ("%s: line %zu is not an entry (out, request, terrain, engine); its output, "
                  "if any, is made again",
                  self->path, number);
        warned = true;
    }
    bool failed = ferror (file);
    free (line);
    fclose (file);
    if (failed) {
        *rc = cli_fail (CLI_NOINPUT, "%s: read error", self->path);
        cli_manifest_destroy (&self);
    }
    return self;
}

void
cli_manifest_destroy (cli_manifest_t **self_p)
{
    if (!self_p || !*self_p)
        return;
    cli_manifest_t *self = *self_p;
    zhash_destroy (&self->entries);
    if (self->file)
        fclose (self->file);
    free (self);
    *self_p = NULL;
}

bool
cli_manifest_matches (cli_manifest_t *self, const char *out, const char *request,
                      const char *terrain, const char *engine)
{
    const char *kept = zhash_lookup (self->entries, out);
    char *value = s_value (request, terrain, engine);
    bool same = kept && value && strcmp (kept, value) == 0;
    free (value);
    return same;
}

int
cli_manifest_record (cli_manifest_t *self, const char *out, const char *request,
                     const char *terrain, const char *engine, char *error)
{
    errno = 0;
    if (!self->file)
        self->file = fopen (self->path, "ab");
    json_t *entry = json_pack ("{s:s, s:s, s:s, s:s}", "out", out, "request", request, "terrain",
                               terrain, "engine", engine);
    char *text = entry ? json_dumps (entry, JSON_COMPACT | JSON_PRESERVE_ORDER) : NULL;
    json_decref (entry);
    int rc = 0;
    if (!self->file || !text || fprintf (self->file, "%s\n", text) < 0 || fflush (self->file)) {
        snprintf (error, FF_ERR_MESSAGE_MAX, "%.400s: cannot record the output: %s", self->path,
                  errno ? strerror (errno) : "out of memory");
        rc = -1;
    } else {
        char *value = s_value (request, terrain, engine);
        if (value) {
            zhash_update (self->entries, out, value);
            zhash_freefn (self->entries, out, free);
        }
    }
    free (text);
    return rc;
}

//  -------------------------------------------------------------------------
//  The canonical request

static int
s_key_order (const void *a, const void *b)
{
    return strcmp (*(const char *const *) a, *(const char *const *) b);
}

static void
s_value_text (ff_buf_t *out, json_t *value)
{
    if (json_is_integer (value))
        ff_buf_printf (out, "%lld", (long long) json_integer_value (value));
    else if (json_is_real (value))
        ff_buf_number (out, json_real_value (value));
    else if (json_is_array (value)) {
        ff_buf_puts (out, "[");
        for (size_t i = 0; i < json_array_size (value); i++) {
            if (i)
                ff_buf_puts (out, ",");
            s_value_text (out, json_array_get (value, i));
        }
        ff_buf_puts (out, "]");
    } else {
        char *text = json_dumps (value, JSON_COMPACT | JSON_ENCODE_ANY);
        ff_buf_puts (out, text ? text : "null");
        free (text);
    }
}

char *
cli_manifest_request (json_t *line, const char *format, const char *terrain, const char *rig_json,
                      size_t rig_length)
{
    uint8_t digest[16];
    char rig[sizeof digest * 2 + 1];
    crypto_generichash (digest, sizeof digest, (const uint8_t *) rig_json, rig_length, NULL, 0);
    sodium_bin2hex (rig, sizeof rig, digest, sizeof digest);
    json_t *fields = json_object ();
    const char *key;
    json_t *value;
    json_object_foreach (line, key, value)
    {
        if (strcmp (key, "out") && strcmp (key, "job") && strcmp (key, "terrain")
            && strcmp (key, "rig") && strcmp (key, "format"))
            json_object_set (fields, key, value);
    }
    json_object_set_new (fields, "format", json_string (format));
    json_object_set_new (fields, "rig", json_string (rig));
    json_object_set_new (fields, "terrain", json_string (terrain));
    size_t count = json_object_size (fields), n = 0;
    const char **keys = calloc (count ? count : 1, sizeof *keys);
    ff_buf_t out;
    ff_buf_init (&out, 0);
    char *text = NULL;
    if (keys) {
        json_object_foreach (fields, key, value) keys[n++] = key;
        qsort (keys, n, sizeof *keys, s_key_order);
        ff_buf_puts (&out, "{");
        for (size_t i = 0; i < n; i++) {
            ff_buf_printf (&out, "%s\"%s\":", i ? "," : "", keys[i]);
            s_value_text (&out, json_object_get (fields, keys[i]));
        }
        ff_buf_puts (&out, "}");
        text = ff_buf_take (&out, NULL);
    }
    ff_buf_free (&out);
    free (keys);
    json_decref (fields);
    return text;
}
