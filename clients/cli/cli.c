/*  cli.c - shared helpers of the footfall command. */
#include "cli.h"
#include "ff_help_text.h"
#include "ff_number.h"

#include <errno.h>
#include <getopt.h>
#include <limits.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

int
cli_fail (int code, const char *format, ...)
{
    fprintf (stderr, "footfall: ");
    va_list args;
    va_start (args, format);
    vfprintf (stderr, format, args);
    va_end (args);
    fprintf (stderr, "\n");
    return code;
}

int
cli_fail_err (const ff_err_t *err)
{
    int code;
    switch (err->code) {
        case FF_EIO:
            code = CLI_NOINPUT;
            break;
        case FF_ENOMEM:
        case FF_EINTERNAL:
        case FF_EUNSUPPORTED:
            code = CLI_INTERNAL;
            break;
        default:
            code = CLI_DATA;
            break;
    }
    return cli_fail (code, "%s", err->message);
}

void
cli_warn (const char *format, ...)
{
    fprintf (stderr, "footfall: warning: ");
    va_list args;
    va_start (args, format);
    vfprintf (stderr, format, args);
    va_end (args);
    fprintf (stderr, "\n");
}

int
cli_help (const char *command, FILE *out)
{
    for (const ff_help_page_t *page = ff_help_pages; page->command; page++)
        if (strcmp (page->command, command) == 0) {
            fputs (page->text, out);
            return 0;
        }
    return -1;
}

int
cli_usage (const char *command, const char *format, ...)
{
    fprintf (stderr, "footfall %s: ", command);
    va_list args;
    va_start (args, format);
    vfprintf (stderr, format, args);
    va_end (args);
    fprintf (stderr, "\nRun 'footfall %s --help' for its options.\n", command);
    return CLI_USAGE;
}

size_t
cli_edit_distance (const char *a, size_t a_length, const char *b)
{
    //  Damerau-Levenshtein's (optimal string alignment: a swap of two
    //  neighbours is one edit, as "wlak" is one from "walk"), three rows at
    //  a time; names past 63 characters are far from anything meant
    size_t b_length = strlen (b);
    if (a_length > 63 || b_length > 63)
        return SIZE_MAX;
    size_t rows[3][64];
    size_t *before = rows[0], *last = rows[1], *row = rows[2];
    for (size_t j = 0; j <= b_length; j++)
        last[j] = j;
    for (size_t i = 1; i <= a_length; i++) {
        row[0] = i;
        for (size_t j = 1; j <= b_length; j++) {
            size_t best = last[j - 1] + (a[i - 1] != b[j - 1]);
            if (last[j] + 1 < best)
                best = last[j] + 1;
            if (row[j - 1] + 1 < best)
                best = row[j - 1] + 1;
            if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]
                && before[j - 2] + 1 < best)
                best = before[j - 2] + 1;
            row[j] = best;
        }
        size_t *spare = before;
        before = last;
        last = row;
        row = spare;
    }
    return last[b_length];
}

const char *
cli_nearest (const char *word, size_t length, const char *const *names, size_t count)
{
    //  a third of the word's letters, at least one and at most three, may
    //  be wrong: "wlak" is walk, "stpes" steps, but "x" is nothing
    size_t limit = length / 3 < 1 ? 1 : length / 3 > 3 ? 3 : length / 3;
    const char *best = NULL;
    size_t best_distance = limit + 1;
    for (size_t i = 0; i < count; i++) {
        size_t d = cli_edit_distance (word, length, names[i]);
        if (d < best_distance) {
            best = names[i];
            best_distance = d;
        }
    }
    return best;
}

int
cli_unknown_option (const char *command, const struct option *table, const char *arg)
{
    const char *name = arg && strncmp (arg, "--", 2) == 0 ? arg + 2 : "";
    size_t length = strcspn (name, "=");
    char matches[512] = "";
    int count = 0;
    for (int i = 0; length && table[i].name; i++) {
        if (strncmp (table[i].name, name, length) != 0)
            continue;
        if (strlen (table[i].name) == length) {
            count = 0; //  the option exists: not one this command takes here
            break;
        }
        size_t used = strlen (matches);
        snprintf (matches + used, sizeof matches - used, "%s--%s", count++ ? ", " : "",
                  table[i].name);
    }
    if (count > 1)
        return cli_usage (command, "ambiguous option '%.*s': %s? (write the whole name)",
                          (int) (length + 2), arg, matches);
    const char *names[128];
    size_t count_names = 0;
    for (int i = 0; table[i].name && count_names < 128; i++)
        names[count_names++] = table[i].name;
    const char *nearest = length ? cli_nearest (name, length, names, count_names) : NULL;
    if (nearest)
        return cli_usage (command, "unknown option '%s': did you mean --%s?", arg, nearest);
    return cli_usage (command, "unknown option '%s'", arg ? arg : "");
}

int
cli_parse_double (const char *command, const char *option, const char *text, double *value)
{
    if (!text || !ff_parse_double (text, strlen (text), value) || !isfinite (*value)) {
        cli_usage (command, "%s: '%s' is not a finite number", option, text ? text : "");
        return -1;
    }
    return 0;
}

int
cli_parse_int (const char *command, const char *option, const char *text, long lo, long hi,
               long *value)
{
    char *end = NULL;
    errno = 0;
    long v = text ? strtol (text, &end, 10) : 0;
    if (!text || !*text || *end || errno) {
        cli_usage (command, "%s: '%s' is not a whole number", option, text ? text : "");
        return -1;
    }
    if (v < lo || v > hi) {
        cli_usage (command, "%s: %ld is outside [%ld, %ld]", option, v, lo, hi);
        return -1;
    }
    *value = v;
    return 0;
}

int
cli_parse_vector (const char *command, const char *option, const char *text, ff_vec3 *value)
{
    double v[3];
    const char *at = text ? text : "";
    for (int i = 0; i < 3; i++) {
        const char *comma = strchr (at, ',');
        size_t length = i < 2 ? (comma ? (size_t) (comma - at) : strlen (at)) : strlen (at);
        if ((i < 2 && !comma) || !ff_parse_double (at, length, &v[i]) || !isfinite (v[i])) {
            cli_usage (command, "%s: '%s' is not X,Y,Z (three finite numbers)", option,
                       text ? text : "");
            return -1;
        }
        at += length + 1;
    }
    *value = ff_v3 (v[0], v[1], v[2]);
    return 0;
}

//  The extension of an output name's last part, without the dot, or NULL.
static const char *
s_extension (const char *output)
{
    if (!output || strcmp (output, "-") == 0)
        return NULL;
    const char *slash = strrchr (output, '/');
    const char *dot = strrchr (slash ? slash : output, '.');
    return dot ? dot + 1 : NULL;
}

int
cli_format_of_output (const char *output, ff_walk_format_t *format)
{
    const char *extension = s_extension (output);
    if (!extension)
        return 0;
    if (strcmp (extension, "usdc") == 0 || strcmp (extension, "usdz") == 0)
        return -1;
    if (strcmp (extension, "usd") == 0) {
        *format = FF_FORMAT_USDA;
        return 1;
    }
    return ff_walk_format_from_name (extension, format) == 0 ? 1 : 0;
}

int
cli_output_format (const char *command, const ff_walk_format_t *given, const char *output,
                   int fallback, ff_walk_format_t *format)
{
    const char *extension = s_extension (output);
    ff_walk_format_t named;
    int found = cli_format_of_output (output, &named);
    if (found < 0)
        return cli_usage (command, "-o %s: %s", output, CLI_USD_AS_TEXT);
    bool has_named = found > 0;
    if (given) {
        *format = *given;
        const char *name = ff_walk_format_name (*format);
        if (has_named && named != *format)
            cli_warn ("-o %s ends in .%s, but --format %s writes %s there", output, extension, name,
                      name);
        return 0;
    }
    if (has_named) {
        *format = named;
        return 0;
    }
    //  walk.ma once got JSON, exit 0: a name promising a format Footfall
    //  does not write is refused rather than filled with another
    if (extension)
        return cli_usage (
            command,
            "-o %s: the extension '.%s' names no format Footfall writes (" CLI_EXTENSIONS
            "): give --format F, or an -o ending in one of them",
            output, extension);
    if (fallback < 0)
        return 1;
    *format = (ff_walk_format_t) fallback;
    return 0;
}

int
cli_write_output (const char *path, const ff_buf_t *buf)
{
    if (!path || strcmp (path, "-") == 0) {
        if (fwrite (buf->data ? buf->data : "", 1, buf->length, stdout) != buf->length
            || fflush (stdout))
            return cli_fail (CLI_CANTCREAT, "cannot write to stdout: %s", strerror (errno));
        return CLI_OK;
    }
    //  A device, a FIFO or a socket is written to as it is: renaming a file
    //  over it would replace the node itself (as root, -o /dev/null once left
    //  a regular file in /dev).
    struct stat info;
    if (stat (path, &info) == 0 && !S_ISREG (info.st_mode)) {
        if (S_ISDIR (info.st_mode))
            return cli_fail (CLI_CANTCREAT, "%s: is a directory", path);
        FILE *node = fopen (path, "wb");
        if (!node)
            return cli_fail (CLI_CANTCREAT, "%s: %s", path, strerror (errno));
        bool written = fwrite (buf->data ? buf->data : "", 1, buf->length, node) == buf->length;
        if (fclose (node) != 0 || !written)
            return cli_fail (CLI_CANTCREAT, "%s: %s", path, strerror (errno));
        return CLI_OK;
    }
    char temp[PATH_MAX];
    if (snprintf (temp, sizeof temp, "%s.tmp.%ld", path, (long) getpid ()) >= (int) sizeof temp)
        return cli_fail (CLI_CANTCREAT, "%s: path too long", path);
    FILE *file = fopen (temp, "wb");
    if (!file)
        return cli_fail (CLI_CANTCREAT, "%s: %s", path, strerror (errno));
    bool ok = fwrite (buf->data ? buf->data : "", 1, buf->length, file) == buf->length;
    ok = fclose (file) == 0 && ok;
    if (!ok || rename (temp, path) != 0) {
        int saved = errno;
        remove (temp);
        return cli_fail (CLI_CANTCREAT, "%s: %s", path, strerror (saved));
    }
    return CLI_OK;
}

void
cli_progress_init (cli_progress_t *self, const char *label)
{
    self->label = label;
    self->enabled = isatty (STDERR_FILENO);
    self->drawn = -1;
}

void
cli_progress_update (cli_progress_t *self, double fraction)
{
    if (!self->enabled)
        return;
    int percent = (int) (fraction * 100);
    if (percent < 0)
        percent = 0;
    if (percent > 100)
        percent = 100;
    if (percent == self->drawn)
        return;
    self->drawn = percent;
    char bar[41];
    int filled = percent * 40 / 100;
    for (int i = 0; i < 40; i++)
        bar[i] = i < filled ? '#' : '-';
    bar[40] = '\0';
    fprintf (stderr, "\r%s [%s] %3d%%", self->label, bar, percent);
    fflush (stderr);
}

void
cli_progress_done (cli_progress_t *self)
{
    if (self->enabled && self->drawn >= 0)
        fprintf (stderr, "\n");
    self->drawn = -1;
}

int
cli_load_rig (const char *spec, ff_rig_t *rig, ff_err_t *err)
{
    struct stat info;
    ff_rig_template_t kind;
    bool is_template = ff_rig_template_from_name (spec, &kind) == 0;
    if (stat (spec, &info) != 0) {
        if (is_template)
            return ff_rig_template (rig, kind, 1.0, err);
        return ff_rig_load (rig, spec, err);
    }
    //  a path that is also a template's name: a rig file there is what was
    //  meant (said, in case it was not); anything else there is refused by
    //  name rather than read as a file and failed ("spider: read error")
    const char *what = S_ISDIR (info.st_mode)    ? "a directory"
                       : !S_ISREG (info.st_mode) ? "not a regular file"
                       : access (spec, R_OK)     ? "a file that cannot be read"
                                                 : NULL;
    if (what && is_template)
        return ff_err_set (err, FF_EIO,
                           "--rig %s: %s here is %s, and shadows the template %s: rename it, or "
                           "run from another directory, to walk the template",
                           spec, spec, what, spec);
    if (what && S_ISDIR (info.st_mode))
        return ff_err_set (err, FF_EIO, "--rig %s: is a directory, not a rig file", spec);
    if (is_template)
        cli_warn ("--rig %s: reading the rig file %s here, not the template %s (give ./%s to "
                  "say so, or rename the file to walk the template)",
                  spec, spec, spec, spec);
    return ff_rig_load (rig, spec, err);
}
