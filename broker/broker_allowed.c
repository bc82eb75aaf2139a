/*  broker_allowed.c - the keys of the --allow directory: each file checked
    before it is read, bounded in size and in number, and a signature of
    the directory to tell when it must be read again.
*/
#include "broker_allowed.h"
#include "broker_log.h"

#include "ff_buf.h"
#include "ff_curve.h"

#include <czmq.h>
#include <dirent.h>
#include <errno.h>
#include <limits.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

struct _broker_allowed_t
{
    char *dir;
    size_t max_keys;
    broker_allowed_note_fn *note;
    void *arg;
    uint8_t (*keys)[32]; //  sorted, no duplicates
    size_t count;
    size_t skipped;     //  by the last read
    bool read;          //  read at least once
    uint64_t signature; //  of the directory as it was when last read
    bool racy;          //  a file changed so lately that a change since may not show
    uint64_t outcome;   //  a hash of the last read's notes and keys
};

broker_allowed_t *
broker_allowed_new (const char *dir, size_t max_keys, broker_allowed_note_fn *note, void *arg)
{
    broker_allowed_t *self = calloc (1, sizeof *self);
    if (!self || !(self->dir = strdup (dir))) {
        free (self);
        return NULL;
    }
    self->max_keys = max_keys ? max_keys : BROKER_ALLOWED_MAX_KEYS;
    self->note = note;
    self->arg = arg;
    return self;
}

void
broker_allowed_destroy (broker_allowed_t **self_p)
{
    if (self_p && *self_p) {
        broker_allowed_t *self = *self_p;
        free (self->keys);
        free (self->dir);
        free (self);
        *self_p = NULL;
    }
}

//  A note for the caller's function or the broker's log.
static void
s_note_write (broker_allowed_t *self, const char *line)
{
    if (self->note)
        self->note (self->arg, line);
    else
        broker_log ("%s", line);
}

//  True for a name the reader passes over without a word: hidden files
//  (".", "..", editors' and cp's temporaries) and the secret halves of
//  pairs, which zauth passed over too.
static bool
s_is_passed_over (const char *name)
{
    size_t length = strlen (name);
    return name[0] == '.' || (length >= 7 && streq (name + length - 7, "_secret"));
}

//  -------------------------------------------------------------------------
//  Has it changed?

//  FNV-1a over bytes, continuing from hash.
static uint64_t
s_fnv (uint64_t hash, const void *data, size_t size)
{
    const uint8_t *bytes = data;
    for (size_t i = 0; i < size; i++)
        hash = (hash ^ bytes[i]) * 0x100000001b3ULL;
    return hash;
}

//  A fingerprint of what the reader would read: the names and, for each,
//  what stat says of its identity, size and times. The entries' hashes are
//  added, so readdir's order does not matter. A directory that cannot be
//  opened has a fingerprint of its errno, so that its return is a change.
//  The newest modification or change time seen, in seconds, in *newest
//  (when not NULL).
static uint64_t
s_signature (const broker_allowed_t *self, int64_t *newest)
{
    if (newest)
        *newest = 0;
    const uint64_t basis = 0xcbf29ce484222325ULL;
    DIR *dir = opendir (self->dir);
    if (!dir) {
        int error = errno;
        return s_fnv (s_fnv (basis, "!", 1), &error, sizeof error);
    }
    uint64_t sum = 0, count = 0;
    struct dirent *entry;
    while ((entry = readdir (dir))) {
        if (s_is_passed_over (entry->d_name))
            continue;
        uint64_t hash = s_fnv (basis, entry->d_name, strlen (entry->d_name) + 1);
        char path[PATH_MAX];
        struct stat info;
        if (snprintf (path, sizeof path, "%s/%s", self->dir, entry->d_name) < (int) sizeof path
            && stat (path, &info) == 0) {
            int64_t fields[] = {(int64_t) info.st_ino,         (int64_t) info.st_dev,
                                (int64_t) info.st_mode,        (int64_t) info.st_size,
                                (int64_t) info.st_mtim.tv_sec, (int64_t) info.st_mtim.tv_nsec,
                                (int64_t) info.st_ctim.tv_sec, (int64_t) info.st_ctim.tv_nsec};
            hash = s_fnv (hash, fields, sizeof fields);
            int64_t latest =
                (int64_t) (info.st_mtim.tv_sec > info.st_ctim.tv_sec ? info.st_mtim.tv_sec
                                                                     : info.st_ctim.tv_sec);
            if (newest && latest > *newest)
                *newest = latest;
        }
        sum += hash;
        count++;
    }
    closedir (dir);
    return s_fnv (s_fnv (basis, &sum, sizeof sum), &count, sizeof count);
}

bool
broker_allowed_changed (broker_allowed_t *self)
{
    return !self->read || self->racy || s_signature (self, NULL) != self->signature;
}

//  -------------------------------------------------------------------------
//  Reading

//  How recent, in seconds, a file's time must be for its change to be
//  possibly hidden: a second write within the file system's clock tick
//  leaves the same size and times (git's "racily clean" entries). Such a
//  directory is read again at the next check, until its times are older.
#define S_RACY_SECONDS 2

//  The state of one read: the keys found so far, and its notes.
typedef struct
{
    uint8_t (*keys)[32];
    size_t count, capacity;
    size_t skipped, past_limit, named;
    bool out_of_memory;
    ff_buf_t notes; //  lines, each ending in '\n'
} s_read_t;

//  A line for the read's notes; written once the read is done.
static void s_note (s_read_t *read, const char *format, ...)
    __attribute__ ((format (printf, 2, 3)));

static void
s_note (s_read_t *read, const char *format, ...)
{
    char line[1536];
    va_list args;
    va_start (args, format);
    vsnprintf (line, sizeof line, format, args);
    va_end (args);
    //  A file's name may hold a newline: a note stays one line.
    for (char *c = line; *c; c++)
        if ((unsigned char) *c < 0x20 || *c == 0x7f)
            *c = '?';
    ff_buf_printf (&read->notes, "%s\n", line);
}

//  A file that gave no key: counted, and named with why while the read
//  has notes left.
static void
s_skip (s_read_t *read, const char *path, const char *why)
{
    read->skipped++;
    if (read->named++ < BROKER_ALLOWED_NOTES)
        s_note (read, "CURVE: --allow: skipped %s: %s", path, why);
}

//  The key of the entry `name`, or a note why there is none. Only a
//  regular file within the size limit is opened; the reader of
//  proto/ff_curve.c reads its public key (never a secret).
static void
s_read_entry (broker_allowed_t *self, s_read_t *read, const char *name)
{
    char path[PATH_MAX];
    if (snprintf (path, sizeof path, "%s/%s", self->dir, name) >= (int) sizeof path) {
        s_skip (read, name, "its path is too long");
        return;
    }
    struct stat info;
    const char *why = NULL;
    if (stat (path, &info))
        why = strerror (errno);
    else if (S_ISDIR (info.st_mode))
        why = "a directory (certificates are read from --allow itself, not from its "
              "subdirectories)";
    else if (!S_ISREG (info.st_mode))
        why = "not a regular file";
    else if (info.st_size > FF_CURVE_CERT_MAX)
        why = "larger than a certificate can be (64 KiB)";
    else if (info.st_size == 0)
        why = "an empty file";
    if (why) {
        s_skip (read, path, why);
        return;
    }
    ff_curve_cert_t cert;
    ff_err_t err;
    ff_err_clear (&err);
    uint8_t key[32];
    if (ff_curve_cert_load (path, false, &cert, &err) || !zmq_z85_decode (key, cert.public_key)) {
        //  err.message starts with the path: the note names the file once.
        size_t length = strlen (path);
        why = strncmp (err.message, path, length) == 0 && err.message[length] == ':'
                  ? err.message + length + 2
                  : err.message;
        s_skip (read, path, why);
        return;
    }
    if (read->count == read->capacity) {
        size_t capacity = read->capacity ? read->capacity * 2 : 64;
        if (capacity > self->max_keys)
            capacity = self->max_keys;
        void *keys = realloc (read->keys, capacity * sizeof *read->keys);
        if (!keys) {
            read->out_of_memory = true;
            read->skipped++;
            return;
        }
        read->keys = keys;
        read->capacity = capacity;
    }
    memcpy (read->keys[read->count++], key, 32);
}

static int
s_compare_keys (const void *a, const void *b)
{
    return memcmp (a, b, 32);
}

//  Every entry of the directory read, or counted once the limit is
//  reached. -1 when the directory cannot be opened (noted).
static int
s_read_dir (broker_allowed_t *self, s_read_t *read)
{
    DIR *dir = opendir (self->dir);
    if (!dir) {
        s_note (read, "CURVE: --allow %s: %s: no key is allowed until it can be read", self->dir,
                strerror (errno));
        return -1;
    }
    struct dirent *entry;
    while ((entry = readdir (dir))) {
        if (s_is_passed_over (entry->d_name))
            continue;
        if (read->count == self->max_keys || read->out_of_memory) {
            read->past_limit++;
            read->skipped++;
        } else
            s_read_entry (self, read, entry->d_name);
    }
    closedir (dir);
    if (read->named > BROKER_ALLOWED_NOTES)
        s_note (read, "CURVE: --allow %s: %zu more files skipped, not named (at most %d a read)",
                self->dir, read->named - BROKER_ALLOWED_NOTES, BROKER_ALLOWED_NOTES);
    if (read->past_limit)
        s_note (read, "CURVE: --allow %s: %zu more files not read: %s %zu keys", self->dir,
                read->past_limit, read->out_of_memory ? "out of memory after" : "at most",
                read->count);
    return 0;
}

size_t
broker_allowed_read (broker_allowed_t *self)
{
    //  The fingerprint first: a change made while the files are read
    //  makes the next check see a difference, and read them again.
    int64_t newest = 0;
    uint64_t signature = s_signature (self, &newest);
    s_read_t read = {0};
    ff_buf_init (&read.notes, 64 * 1024);
    int rc = s_read_dir (self, &read);
    if (read.count)
        qsort (read.keys, read.count, sizeof *read.keys, s_compare_keys);
    size_t unique = 0;
    for (size_t i = 0; i < read.count; i++)
        if (unique == 0 || memcmp (read.keys[unique - 1], read.keys[i], 32) != 0)
            memmove (read.keys[unique++], read.keys[i], 32);
    if (rc == 0)
        s_note (&read, "CURVE: --allow %s: %zu key%s allowed, %zu file%s skipped", self->dir,
                unique, unique == 1 ? "" : "s", read.skipped, read.skipped == 1 ? "" : "s");

    //  The notes are written once a change: a read again of a racy
    //  directory that finds the same files says nothing.
    uint64_t outcome =
        s_fnv (0xcbf29ce484222325ULL, read.notes.data ? read.notes.data : "", read.notes.length);
    outcome = s_fnv (outcome, read.keys ? (const void *) read.keys : "", unique * 32);
    if (!self->read || signature != self->signature || outcome != self->outcome)
        for (char *line = read.notes.data; line && *line;) {
            char *end = strchr (line, '\n');
            if (end)
                *end = '\0';
            s_note_write (self, line);
            line = end ? end + 1 : line + strlen (line);
        }
    ff_buf_free (&read.notes);
    free (self->keys);
    self->keys = read.keys;
    self->count = unique;
    self->skipped = read.skipped;
    self->signature = signature;
    self->outcome = outcome;
    self->read = true;
    self->racy = newest + S_RACY_SECONDS >= (int64_t) time (NULL);
    return self->count;
}

bool
broker_allowed_has (broker_allowed_t *self, const uint8_t key[32])
{
    return self->count && bsearch (key, self->keys, self->count, 32, s_compare_keys) != NULL;
}

size_t
broker_allowed_size (broker_allowed_t *self)
{
    return self->count;
}

size_t
broker_allowed_skipped (broker_allowed_t *self)
{
    return self->skipped;
}
