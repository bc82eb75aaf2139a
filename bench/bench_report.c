/*  bench_report.c - the benchmark's values, its table and its JSON. */
#include "bench_report.h"

#include <assert.h>
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

//  A run records a few dozen values; these bounds are for programmers, and
//  going past one is an assert, not an input error.
#define S_ENTRIES_MAX 128
#define S_MEMBERS_MAX 16
#define S_NAME_MAX 48
#define S_TEXT_MAX 64

typedef enum
{
    S_NUMBER,
    S_TEXT,
    S_OBJECT
} s_kind_t;

typedef struct
{
    char name[S_NAME_MAX];
    double value;
} s_member_t;

typedef struct
{
    char key[S_NAME_MAX];
    s_kind_t kind;
    const char *unit;
    double value;
    char text[S_TEXT_MAX];
    size_t member_count;
    s_member_t members[S_MEMBERS_MAX];
} s_entry_t;

struct bench_report
{
    const bench_target_t *targets;
    size_t target_count;
    size_t entry_count;
    s_entry_t entries[S_ENTRIES_MAX];
};

bench_report_t *
bench_report_new (const bench_target_t *targets, size_t target_count)
{
    bench_report_t *self = calloc (1, sizeof *self);
    if (!self)
        return NULL;
    self->targets = targets;
    self->target_count = target_count;
    return self;
}

void
bench_report_destroy (bench_report_t **self_p)
{
    if (self_p && *self_p) {
        free (*self_p);
        *self_p = NULL;
    }
}

//  The entry under key, or NULL.
static s_entry_t *
s_find (const bench_report_t *self, const char *key)
{
    for (size_t i = 0; i < self->entry_count; i++)
        if (strcmp (self->entries[i].key, key) == 0)
            return (s_entry_t *) &self->entries[i];
    return NULL;
}

//  The entry under key, made (of the given kind) at the end when it is new.
//  A key keeps its place when it is set again.
static s_entry_t *
s_find_or_add (bench_report_t *self, const char *key, s_kind_t kind)
{
    s_entry_t *entry = s_find (self, key);
    if (!entry) {
        assert (self->entry_count < S_ENTRIES_MAX);
        assert (strlen (key) < S_NAME_MAX);
        entry = &self->entries[self->entry_count++];
        memset (entry, 0, sizeof *entry);
        snprintf (entry->key, sizeof entry->key, "%s", key);
    }
    entry->kind = kind;
    return entry;
}

void
bench_report_number (bench_report_t *self, const char *key, double value, const char *unit)
{
    s_entry_t *entry = s_find_or_add (self, key, S_NUMBER);
    entry->value = value;
    entry->unit = unit;
}

void
bench_report_text (bench_report_t *self, const char *key, const char *text)
{
    s_entry_t *entry = s_find_or_add (self, key, S_TEXT);
    snprintf (entry->text, sizeof entry->text, "%s", text);
    entry->unit = "";
}

void
bench_report_member (bench_report_t *self, const char *key, const char *name, double value,
                     const char *unit)
{
    s_entry_t *entry = s_find (self, key);
    if (!entry || entry->kind != S_OBJECT) {
        entry = s_find_or_add (self, key, S_OBJECT);
        entry->member_count = 0;
    }
    entry->unit = unit;
    for (size_t i = 0; i < entry->member_count; i++)
        if (strcmp (entry->members[i].name, name) == 0) {
            entry->members[i].value = value;
            return;
        }
    assert (entry->member_count < S_MEMBERS_MAX);
    assert (strlen (name) < S_NAME_MAX);
    s_member_t *member = &entry->members[entry->member_count++];
    snprintf (member->name, sizeof member->name, "%s", name);
    member->value = value;
}

double
bench_report_get (const bench_report_t *self, const char *key)
{
    const s_entry_t *entry = s_find (self, key);
    return entry && entry->kind == S_NUMBER ? entry->value : NAN;
}

//  -------------------------------------------------------------------------
//  Targets

//  Whether the target is met. A value that was not measured misses it: a
//  target nobody measured has not been reached.
static bool
s_target_met (const bench_report_t *self, const bench_target_t *target, double *bound)
{
    double value = bench_report_get (self, target->key);
    *bound = target->bound_key ? bench_report_get (self, target->bound_key) : target->bound;
    if (isnan (value) || isnan (*bound))
        return false;
    return target->at_most ? value <= *bound : value >= *bound;
}

static const bench_target_t *
s_target_of (const bench_report_t *self, const char *key)
{
    for (size_t t = 0; t < self->target_count; t++)
        if (strcmp (self->targets[t].key, key) == 0)
            return &self->targets[t];
    return NULL;
}

//  -------------------------------------------------------------------------
//  The table

//  value for a reader: four significant digits, with k or M in front of the
//  unit for rates and counts in the thousands and millions.
static void
s_format_human (char *buffer, size_t size, double value, const char *unit)
{
    if (isnan (value)) {
        snprintf (buffer, size, "%12s %-8s", "-", "");
        return;
    }
    const char *prefix = "";
    double shown = value;
    bool scalable = strcmp (unit, "q/s") == 0 || strcmp (unit, "") == 0;
    if (scalable && fabs (value) >= 1e6) {
        shown = value / 1e6;
        prefix = "M";
    } else if (scalable && fabs (value) >= 1e4) {
        shown = value / 1e3;
        prefix = "k";
    }
    char label[24];
    snprintf (label, sizeof label, "%s%s", prefix, unit);
    if (shown == floor (shown) && fabs (shown) < 1e9 && !*prefix)
        snprintf (buffer, size, "%12.0f %-8s", shown, label);
    else
        snprintf (buffer, size, "%12.4g %-8s", shown, label);
}

void
bench_report_print (const bench_report_t *self, FILE *out)
{
    fprintf (out, "%-36s %21s  %-44s %s\n", "metric", "value", "target", "status");
    fprintf (out, "%-36s %21s  %-44s %s\n", "------", "-----", "------", "------");
    for (size_t i = 0; i < self->entry_count; i++) {
        const s_entry_t *entry = &self->entries[i];
        char value[64];
        if (entry->kind == S_TEXT) {
            fprintf (out, "%-36s %21s\n", entry->key, entry->text);
            continue;
        }
        if (entry->kind == S_OBJECT) {
            fprintf (out, "%-36s\n", entry->key);
            for (size_t m = 0; m < entry->member_count; m++) {
                char name[S_NAME_MAX + 8];
                snprintf (name, sizeof name, "  %s", entry->members[m].name);
                s_format_human (value, sizeof value, entry->members[m].value, entry->unit);
                fprintf (out, "%-36s %s\n", name, value);
            }
            continue;
        }
        s_format_human (value, sizeof value, entry->value, entry->unit);
        const bench_target_t *target = s_target_of (self, entry->key);
        if (!target) {
            fprintf (out, "%-36s %s\n", entry->key, value);
            continue;
        }
        double bound;
        bool met = s_target_met (self, target, &bound);
        char against[64];
        if (target->bound_key)
            snprintf (against, sizeof against, "%s %s (%.4g)",
                      target->at_most ? "<=" : ">=", target->bound_key, bound);
        else
            snprintf (against, sizeof against, "%s %g", target->at_most ? "<=" : ">=", bound);
        fprintf (out, "%-36s %s  %-44s %s\n", entry->key, value, against, met ? "PASS" : "MISS");
    }
}

//  -------------------------------------------------------------------------
//  JSON

//  A JSON number with six significant digits and no exponent (null when not
//  finite, which JSON cannot say otherwise): integers as integers, others
//  with their trailing zeros dropped.
static void
s_json_number (FILE *out, double value)
{
    if (!isfinite (value)) {
        fputs ("null", out);
        return;
    }
    if (value == floor (value) && fabs (value) < 1e15) {
        fprintf (out, "%.0f", value);
        return;
    }
    int magnitude = value != 0 ? (int) floor (log10 (fabs (value))) : 0;
    int decimals = 5 - magnitude;
    if (decimals < 0)
        decimals = 0;
    if (decimals > 12)
        decimals = 12;
    char text[64];
    snprintf (text, sizeof text, "%.*f", decimals, value);
    if (strchr (text, '.')) {
        size_t end = strlen (text);
        while (end > 0 && text[end - 1] == '0')
            text[--end] = 0;
        if (end > 0 && text[end - 1] == '.')
            text[--end] = 0;
    }
    if (strcmp (text, "-0") == 0)
        strcpy (text, "0");
    fputs (text, out);
}

static void
s_json_string (FILE *out, const char *text)
{
    fputc ('"', out);
    for (const unsigned char *c = (const unsigned char *) text; *c; c++) {
        if (*c == '"' || *c == '\\')
            fprintf (out, "\\%c", *c);
        else if (*c < 0x20)
            fprintf (out, "\\u%04x", *c);
        else
            fputc (*c, out);
    }
    fputc ('"', out);
}

static void
s_json_write (const bench_report_t *self, FILE *out)
{
    fputs ("{\n", out);
    for (size_t i = 0; i < self->entry_count; i++) {
        const s_entry_t *entry = &self->entries[i];
        fputs ("  ", out);
        s_json_string (out, entry->key);
        fputs (": ", out);
        if (entry->kind == S_NUMBER)
            s_json_number (out, entry->value);
        else if (entry->kind == S_TEXT)
            s_json_string (out, entry->text);
        else {
            fputc ('{', out);
            for (size_t m = 0; m < entry->member_count; m++) {
                fputs (m ? ", " : "", out);
                s_json_string (out, entry->members[m].name);
                fputs (": ", out);
                s_json_number (out, entry->members[m].value);
            }
            fputc ('}', out);
        }
        fputs (",\n", out);
    }
    fputs ("  \"targets\": {", out);
    for (size_t t = 0; t < self->target_count; t++) {
        double bound;
        fputs (t ? ", " : "", out);
        s_json_string (out, self->targets[t].name);
        fputs (s_target_met (self, &self->targets[t], &bound) ? ": true" : ": false", out);
    }
    fputs ("}\n}\n", out);
}

int
bench_report_write_json (const bench_report_t *self, const char *path)
{
    size_t length = strlen (path) + 5;
    char *temporary = malloc (length);
    if (!temporary) {
        errno = ENOMEM;
        return -1;
    }
    snprintf (temporary, length, "%s.tmp", path);
    FILE *out = fopen (temporary, "w");
    if (!out) {
        free (temporary);
        return -1;
    }
    s_json_write (self, out);
    int failed = ferror (out);
    if (fclose (out) != 0 || failed || rename (temporary, path) != 0) {
        int saved = errno ? errno : EIO;
        remove (temporary);
        free (temporary);
        errno = saved;
        return -1;
    }
    free (temporary);
    return 0;
}
