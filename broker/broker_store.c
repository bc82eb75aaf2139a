/*  broker_store.c - the content-addressed terrain store. */
#include "broker_store.h"
#include "broker_log.h"

#include "ff_bytes.h"
#include "ff_terrain.h"
#include "ff_terrain_io.h"

#include <czmq.h>
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <math.h>
#include <sodium.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

//  The smallest and largest files the format allows: one sample, and the
//  sample limit. The header and checksum around the records.
#define S_FRAME_BYTES (FF_BINARY_HEADER_SIZE + FF_BINARY_CHECKSUM_SIZE)
#define S_NAME_MAX 160
//  An upload's bytes are flushed to disk at least this often, so that the
//  fdatasync before the final rename (on the poll loop) has little left to
//  do, whatever the terrain's size.
#define S_SYNC_EVERY ((uint64_t) 32 << 20)

//  One upload in progress. The hash state must be 64-byte aligned
//  (libsodium declares it so), hence aligned_alloc for the whole record.
typedef struct
{
    crypto_generichash_state hash; //  over bytes [0, total - 32)
    char key[FF_JOB_ID_MAX + FF_TERRAIN_ID_HEX + 4];
    char id[FF_TERRAIN_ID_HEX];
    uint8_t id_bytes[FF_TERRAIN_ID_SIZE];
    char path[PATH_MAX];
    int fd;
    uint64_t total;
    uint64_t received;
    uint64_t unsynced; //  bytes written since the last fdatasync
    uint8_t header[FF_BINARY_HEADER_SIZE];
    uint8_t record[FF_BINARY_RECORD_SIZE]; //  a record split across chunks
    size_t record_fill;
    uint64_t record_index;
    uint8_t trailer[FF_BINARY_CHECKSUM_SIZE];
    int64_t touched; //  when a chunk last brought bytes (an empty one does not count)
    char connection[BROKER_STORE_CONNECTION_MAX]; //  the connection that started it
} s_upload_t;

struct _broker_store_t
{
    broker_store_config_t config;
    char terrains[PATH_MAX - S_NAME_MAX];
    char incoming[PATH_MAX - S_NAME_MAX];
    zhashx_t *index;   //  id -> uint64_t size
    zhashx_t *uploads; //  uploader/id -> s_upload_t
    uint64_t bytes;    //  of the indexed terrains
    uint64_t reserved; //  the totals of uploads in progress
    uint64_t serial;   //  names partial files
};

broker_store_config_t
broker_store_config_default (void)
{
    broker_store_config_t config = {
        .limit = (uint64_t) 20 << 30,
        .max_points = FF_DEFAULT_MAX_POINTS,
        .max_chunk = (size_t) 4 << 20,
        .max_uploads = 64,
        .max_uploads_each = 8,
        .upload_timeout_ms = 10 * 60 * 1000,
        .verbose = false,
    };
    return config;
}

//  Fill failure and return -1, so a refusal is one line.
static void
s_free_item (void **item_p)
{
    free (*item_p);
    *item_p = NULL;
}

//  The file size that `count` samples take, or 0 when it would overflow.
static uint64_t
s_size_for (uint64_t count)
{
    if (count > (UINT64_MAX - S_FRAME_BYTES) / FF_BINARY_RECORD_SIZE)
        return 0;
    return S_FRAME_BYTES + count * FF_BINARY_RECORD_SIZE;
}

//  Check a 16-byte header against the size the file has (or will have).
//  0 when it is sound; -1 with failure naming the field.
static int
s_check_header (const broker_store_t *self, const uint8_t header[FF_BINARY_HEADER_SIZE],
                uint64_t total, ff_proto_failure_t *failure)
{
    if (memcmp (header, FF_BINARY_MAGIC, 4) != 0)
        return ff_proto_fail (failure, FF_PROTO_BAD_REQUEST,
                              "data: not a binary terrain (no FFTB magic)");
    uint16_t version = ff_get_u16le (header + 4), flags = ff_get_u16le (header + 6);
    if (version != FF_BINARY_VERSION)
        return ff_proto_fail (failure, FF_PROTO_BAD_REQUEST,
                              "data: binary terrain version %u is not supported (version 1 is)",
                              version);
    if (flags != 0)
        return ff_proto_fail (failure, FF_PROTO_BAD_REQUEST,
                              "data: binary terrain flags 0x%04x are not defined in version 1",
                              flags);
    uint64_t count = ff_get_u64le (header + 8);
    if (count == 0)
        return ff_proto_fail (failure, FF_PROTO_BAD_REQUEST, "data: the terrain has no samples");
    if (count > self->config.max_points)
        return ff_proto_fail (failure, FF_PROTO_TOO_LARGE,
                              "data: %llu samples exceed --max-points (%zu)",
                              (unsigned long long) count, self->config.max_points);
    if (s_size_for (count) != total)
        return ff_proto_fail (
            failure, FF_PROTO_BAD_REQUEST,
            "total: the header declares %llu samples (%llu bytes), not %llu bytes",
            (unsigned long long) count, (unsigned long long) s_size_for (count),
            (unsigned long long) total);
    return 0;
}

//  Check one 24-byte record is canonical: what the engine's reader keeps
//  unchanged (finite coordinates within the limit, a unit normal, no -0), so
//  that the file's checksum is the cloud's content id.
static int
s_check_record (const uint8_t record[FF_BINARY_RECORD_SIZE], uint64_t index,
                ff_proto_failure_t *failure)
{
    static const char *names[6] = {"x", "y", "z", "nx", "ny", "nz"};
    double v[6];
    for (int i = 0; i < 6; i++) {
        if (ff_get_u32le (record + 4 * i) == 0x80000000u)
            return ff_proto_fail (failure, FF_PROTO_BAD_REQUEST,
                                  "data: sample %llu: %s is -0 (not canonical)",
                                  (unsigned long long) index, names[i]);
        v[i] = ff_get_f32le (record + 4 * i);
        if (!isfinite (v[i]))
            return ff_proto_fail (failure, FF_PROTO_BAD_REQUEST,
                                  "data: sample %llu: %s is not finite", (unsigned long long) index,
                                  names[i]);
        if (i < 3 && fabs (v[i]) > FF_COORD_LIMIT)
            return ff_proto_fail (
                failure, FF_PROTO_BAD_REQUEST,
                "data: sample %llu: %s %g is beyond the coordinate limit of +/-%g",
                (unsigned long long) index, names[i], v[i], FF_COORD_LIMIT);
    }
    double length = sqrt (v[3] * v[3] + v[4] * v[4] + v[5] * v[5]);
    if (!(fabs (length - 1.0) <= 1e-6))
        return ff_proto_fail (
            failure, FF_PROTO_BAD_REQUEST,
            "data: sample %llu: the normal's length is %.9g, not 1 (not canonical)",
            (unsigned long long) index, length);
    return 0;
}

//  -------------------------------------------------------------------------
//  Opening: directories, the cleanup of incoming/, the index of terrains/

static int
s_make_dir (const char *path, ff_err_t *err)
{
    if (mkdir (path, 0755) == 0 || errno == EEXIST) {
        struct stat info;
        if (stat (path, &info) == 0 && S_ISDIR (info.st_mode))
            return 0;
        return ff_err_set (err, FF_EIO, "%s: not a directory", path);
    }
    return ff_err_set (err, FF_EIO, "%s: %s", path, strerror (errno));
}

//  Remove every file left in incoming/ by an earlier run: uploads do not
//  survive a restart (a client starts again from offset 0).
static void
s_empty_incoming (broker_store_t *self)
{
    DIR *dir = opendir (self->incoming);
    if (!dir)
        return;
    struct dirent *entry;
    while ((entry = readdir (dir))) {
        if (strcmp (entry->d_name, ".") == 0 || strcmp (entry->d_name, "..") == 0)
            continue;
        if (unlinkat (dirfd (dir), entry->d_name, 0) != 0)
            broker_log ("store: cannot remove incoming/%s: %s", entry->d_name, strerror (errno));
    }
    closedir (dir);
}

//  Read exactly length bytes at offset. 0, or -1 with errno set (EIO for a
//  short file).
static int
s_pread_all (int fd, void *buffer, size_t length, uint64_t offset)
{
    uint8_t *at = buffer;
    while (length > 0) {
        ssize_t got = pread (fd, at, length, (off_t) offset);
        if (got < 0 && errno == EINTR)
            continue;
        if (got <= 0) {
            if (got == 0)
                errno = EIO;
            return -1;
        }
        at += got;
        length -= (size_t) got;
        offset += (uint64_t) got;
    }
    return 0;
}

//  Check a stored file cheaply (its size, header and trailer: what was
//  hashed when it was uploaded is not hashed again at every start). 0 with
//  *size when it belongs in the index; -1 with a reason.
static int
s_check_stored (broker_store_t *self, int dirfd_, const char *name, uint64_t *size,
                ff_proto_failure_t *failure)
{
    char id[FF_TERRAIN_ID_HEX];
    size_t length = strlen (name);
    if (length != 64 + 4 || strcmp (name + 64, ".ffb") != 0)
        return ff_proto_fail (failure, FF_PROTO_BAD_REQUEST, "not named <id>.ffb");
    memcpy (id, name, 64);
    id[64] = 0;
    if (!ff_terrain_id_is_valid (id))
        return ff_proto_fail (failure, FF_PROTO_BAD_REQUEST, "not named <id>.ffb");
    int fd = openat (dirfd_, name, O_RDONLY | O_CLOEXEC | O_NOFOLLOW);
    if (fd < 0)
        return ff_proto_fail (failure, FF_PROTO_INTERNAL, "%s", strerror (errno));
    struct stat info;
    uint8_t header[FF_BINARY_HEADER_SIZE], trailer[FF_BINARY_CHECKSUM_SIZE], id_bytes[32];
    int rc = -1;
    if (fstat (fd, &info) != 0 || !S_ISREG (info.st_mode))
        ff_proto_fail (failure, FF_PROTO_BAD_REQUEST, "not a regular file");
    else if ((uint64_t) info.st_size < s_size_for (1))
        ff_proto_fail (failure, FF_PROTO_BAD_REQUEST, "too short (%lld bytes)",
                       (long long) info.st_size);
    else if (s_pread_all (fd, header, sizeof header, 0)
             || s_pread_all (fd, trailer, sizeof trailer, (uint64_t) info.st_size - sizeof trailer))
        ff_proto_fail (failure, FF_PROTO_INTERNAL, "%s", strerror (errno));
    else if (s_check_header (self, header, (uint64_t) info.st_size, failure) == 0) {
        sodium_hex2bin (id_bytes, sizeof id_bytes, id, 64, NULL, NULL, NULL);
        if (memcmp (trailer, id_bytes, sizeof id_bytes) != 0)
            ff_proto_fail (failure, FF_PROTO_BAD_REQUEST, "its last 32 bytes are not its id");
        else {
            *size = (uint64_t) info.st_size;
            rc = 0;
        }
    }
    close (fd);
    return rc;
}

//  Add a verified terrain to the index.
static void
s_index_add (broker_store_t *self, const char *id, uint64_t size)
{
    if (zhashx_lookup (self->index, id))
        return;
    uint64_t *value = malloc (sizeof *value);
    if (!value)
        return; //  out of memory: the terrain stays on disk, unindexed until a restart
    *value = size;
    zhashx_insert (self->index, id, value);
    self->bytes += size;
}

//  Index every sound file of terrains/, logging the others. -1 with err
//  only when the directory cannot be read.
static int
s_scan_terrains (broker_store_t *self, ff_err_t *err)
{
    DIR *dir = opendir (self->terrains);
    if (!dir)
        return ff_err_set (err, FF_EIO, "%s: %s", self->terrains, strerror (errno));
    struct dirent *entry;
    while ((entry = readdir (dir))) {
        if (strcmp (entry->d_name, ".") == 0 || strcmp (entry->d_name, "..") == 0)
            continue;
        uint64_t size = 0;
        ff_proto_failure_t failure;
        if (s_check_stored (self, dirfd (dir), entry->d_name, &size, &failure) == 0) {
            char id[FF_TERRAIN_ID_HEX];
            snprintf (id, sizeof id, "%.64s", entry->d_name);
            s_index_add (self, id, size);
        } else
            broker_log ("store: ignoring terrains/%.200s: %s", entry->d_name, failure.message);
    }
    closedir (dir);
    if (self->bytes > self->config.limit)
        broker_log ("store: %llu bytes stored exceed --store-limit (%llu): uploads are refused",
                    (unsigned long long) self->bytes, (unsigned long long) self->config.limit);
    return 0;
}

static void s_upload_destroy (void **item_p);

broker_store_t *
broker_store_new (const char *dir, const broker_store_config_t *config, ff_err_t *err)
{
    if (strlen (dir) > PATH_MAX - S_NAME_MAX - 32) {
        ff_err_set (err, FF_EINVAL, "--data: the path is too long");
        return NULL;
    }
    broker_store_t *self = calloc (1, sizeof *self);
    if (!self) {
        ff_err_set (err, FF_ENOMEM, "out of memory");
        return NULL;
    }
    self->config = *config;
    snprintf (self->terrains, sizeof self->terrains, "%s/terrains", dir);
    snprintf (self->incoming, sizeof self->incoming, "%s/incoming", dir);
    self->index = zhashx_new ();
    self->uploads = zhashx_new ();
    if (!self->index || !self->uploads) {
        ff_err_set (err, FF_ENOMEM, "out of memory");
        broker_store_destroy (&self);
        return NULL;
    }
    zhashx_set_destructor (self->index, s_free_item);
    zhashx_set_destructor (self->uploads, s_upload_destroy);
    if (s_make_dir (dir, err) || s_make_dir (self->terrains, err)
        || s_make_dir (self->incoming, err)) {
        broker_store_destroy (&self);
        return NULL;
    }
    s_empty_incoming (self);
    if (s_scan_terrains (self, err)) {
        broker_store_destroy (&self);
        return NULL;
    }
    return self;
}

void
broker_store_destroy (broker_store_t **self_p)
{
    if (self_p && *self_p) {
        broker_store_t *self = *self_p;
        zhashx_destroy (&self->uploads);
        zhashx_destroy (&self->index);
        free (self);
        *self_p = NULL;
    }
}

bool
broker_store_has (broker_store_t *self, const char *id, uint64_t *size)
{
    const uint64_t *value = ff_terrain_id_is_valid (id) ? zhashx_lookup (self->index, id) : NULL;
    if (size)
        *size = value ? *value : 0;
    return value != NULL;
}

//  -------------------------------------------------------------------------
//  Uploads

//  The hash table's destructor: close and delete the partial file.
static void
s_upload_destroy (void **item_p)
{
    s_upload_t *upload = *item_p;
    if (upload) {
        if (upload->fd >= 0) {
            close (upload->fd);
            unlink (upload->path);
        }
        free (upload);
        *item_p = NULL;
    }
}

//  Forget an upload: its file is deleted, its reservation released.
static void
s_upload_drop (broker_store_t *self, s_upload_t *upload)
{
    self->reserved -= upload->total;
    zhashx_delete (self->uploads, upload->key);
}

//  Uploads started on one connection. Counted by connection, not by the
//  client name a request carries, which its sender chooses freely.
static size_t
s_uploads_on (broker_store_t *self, const char *connection)
{
    size_t count = 0;
    for (s_upload_t *upload = zhashx_first (self->uploads); upload;
         upload = zhashx_next (self->uploads))
        count += strcmp (upload->connection, connection) == 0;
    return count;
}

//  Check an upload's declared total before anything is written for it.
static int
s_check_total (broker_store_t *self, uint64_t total, uint64_t already, ff_proto_failure_t *failure)
{
    if (total < s_size_for (1) || (total - S_FRAME_BYTES) % FF_BINARY_RECORD_SIZE != 0)
        return ff_proto_fail (failure, FF_PROTO_BAD_REQUEST,
                              "total: %llu bytes is not the size of a binary terrain (48 + 24 x N)",
                              (unsigned long long) total);
    if ((total - S_FRAME_BYTES) / FF_BINARY_RECORD_SIZE > self->config.max_points)
        return ff_proto_fail (failure, FF_PROTO_TOO_LARGE,
                              "total: %llu bytes exceed --max-points (%zu)",
                              (unsigned long long) total, self->config.max_points);
    uint64_t used = self->bytes + self->reserved - already;
    if (used > self->config.limit || total > self->config.limit - used)
        return ff_proto_fail (
            failure, FF_PROTO_TOO_LARGE,
            "total: %llu bytes do not fit in --store-limit (%llu bytes, %llu in use)",
            (unsigned long long) total, (unsigned long long) self->config.limit,
            (unsigned long long) used);
    return 0;
}

//  Start (or start again) the upload of id by uploader: a new partial file.
static s_upload_t *
s_upload_start (broker_store_t *self, const char *key, const char *id, uint64_t total,
                ff_proto_failure_t *failure)
{
    s_upload_t *upload = aligned_alloc (_Alignof(s_upload_t), sizeof (s_upload_t));
    if (!upload) {
        ff_proto_fail (failure, FF_PROTO_INTERNAL, "out of memory for an upload");
        return NULL;
    }
    memset (upload, 0, sizeof *upload);
    snprintf (upload->key, sizeof upload->key, "%s", key);
    snprintf (upload->id, sizeof upload->id, "%s", id);
    sodium_hex2bin (upload->id_bytes, sizeof upload->id_bytes, id, 64, NULL, NULL, NULL);
    snprintf (upload->path, sizeof upload->path, "%s/%llu-%s.part", self->incoming,
              (unsigned long long) ++self->serial, id);
    upload->total = total;
    upload->fd = open (upload->path, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC | O_NOFOLLOW, 0644);
    if (upload->fd < 0) {
        ff_proto_fail (failure, FF_PROTO_INTERNAL, "cannot make an upload file: %s",
                       strerror (errno));
        free (upload);
        return NULL;
    }
    crypto_generichash_init (&upload->hash, NULL, 0, FF_TERRAIN_ID_SIZE);
    zhashx_insert (self->uploads, key, upload);
    self->reserved += total;
    return upload;
}

static int
s_write_all (int fd, const uint8_t *data, size_t length)
{
    while (length > 0) {
        ssize_t put = write (fd, data, length);
        if (put < 0 && errno == EINTR)
            continue;
        if (put <= 0)
            return -1;
        data += put;
        length -= (size_t) put;
    }
    return 0;
}

//  Take the record bytes of a chunk (they may start or end inside a record)
//  and check every record they complete.
static int
s_feed_records (s_upload_t *upload, const uint8_t *data, size_t length, ff_proto_failure_t *failure)
{
    while (length > 0) {
        size_t take = FF_BINARY_RECORD_SIZE - upload->record_fill;
        if (take > length)
            take = length;
        memcpy (upload->record + upload->record_fill, data, take);
        upload->record_fill += take;
        data += take;
        length -= take;
        if (upload->record_fill == FF_BINARY_RECORD_SIZE) {
            if (s_check_record (upload->record, upload->record_index, failure))
                return -1;
            upload->record_fill = 0;
            upload->record_index++;
        }
    }
    return 0;
}

//  Take one chunk's bytes, placed at upload->received: hash what is hashed,
//  check the header once it is whole and each record as it completes, keep
//  the trailer, write everything to the partial file.
static int
s_upload_feed (broker_store_t *self, s_upload_t *upload, const uint8_t *data, size_t length,
               ff_proto_failure_t *failure)
{
    if (length == 0)
        return 0;
    const uint64_t body_end = upload->total - FF_BINARY_CHECKSUM_SIZE;
    uint64_t at = upload->received;
    if (at < body_end)
        crypto_generichash_update (&upload->hash, data,
                                   length < body_end - at ? length : (size_t) (body_end - at));
    const uint8_t *next = data;
    size_t left = length;
    while (left > 0) {
        size_t take;
        if (at < FF_BINARY_HEADER_SIZE) {
            take = FF_BINARY_HEADER_SIZE - (size_t) at;
            take = take < left ? take : left;
            memcpy (upload->header + at, next, take);
            if (at + take == FF_BINARY_HEADER_SIZE
                && s_check_header (self, upload->header, upload->total, failure))
                return -1;
        } else if (at < body_end) {
            take = body_end - at < left ? (size_t) (body_end - at) : left;
            if (s_feed_records (upload, next, take, failure))
                return -1;
        } else {
            take = left;
            memcpy (upload->trailer + (at - body_end), next, take);
        }
        next += take;
        left -= take;
        at += take;
    }
    if (s_write_all (upload->fd, data, length))
        return ff_proto_fail (failure, FF_PROTO_INTERNAL, "cannot write the upload: %s",
                              strerror (errno));
    upload->received = at;
    upload->unsynced += length;
    if (upload->unsynced >= S_SYNC_EVERY && fdatasync (upload->fd) == 0)
        upload->unsynced = 0;
    return 0;
}

//  fsync a directory, so a rename into it survives a crash.
static void
s_sync_dir (const char *path)
{
    int fd = open (path, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd >= 0) {
        fsync (fd);
        close (fd);
    }
}

//  The last chunk is in: verify the hash and the trailer, then move the file
//  into terrains/ under its id (an atomic rename, so a reader never sees half
//  a terrain). On any refusal the caller deletes the upload.
static int
s_upload_finish (broker_store_t *self, s_upload_t *upload, ff_proto_failure_t *failure)
{
    uint8_t digest[FF_TERRAIN_ID_SIZE];
    crypto_generichash_final (&upload->hash, digest, sizeof digest);
    char hex[FF_TERRAIN_ID_HEX];
    if (memcmp (digest, upload->id_bytes, sizeof digest) != 0) {
        sodium_bin2hex (hex, sizeof hex, digest, sizeof digest);
        return ff_proto_fail (failure, FF_PROTO_BAD_REQUEST,
                              "terrain: the bytes hash to %s, not %s", hex, upload->id);
    }
    if (memcmp (upload->trailer, upload->id_bytes, sizeof digest) != 0) {
        sodium_bin2hex (hex, sizeof hex, upload->trailer, sizeof upload->trailer);
        return ff_proto_fail (failure, FF_PROTO_BAD_REQUEST,
                              "data: the checksum (the last 32 bytes) is %s, not %s", hex,
                              upload->id);
    }
    char final[PATH_MAX];
    snprintf (final, sizeof final, "%s/%s.ffb", self->terrains, upload->id);
    if (fdatasync (upload->fd) != 0 || rename (upload->path, final) != 0)
        return ff_proto_fail (failure, FF_PROTO_INTERNAL, "cannot store the terrain: %s",
                              strerror (errno));
    s_sync_dir (self->terrains);
    close (upload->fd);
    upload->fd = -1; //  the file is in the store now: the destructor must not delete it
    s_index_add (self, upload->id, upload->total);
    broker_log ("store: terrain %s stored (%llu bytes)", upload->id,
                (unsigned long long) upload->total);
    return 0;
}

//  Check a chunk against its upload's state; the upload itself is kept when
//  the chunk is merely out of place.
static int
s_check_chunk (const s_upload_t *upload, uint64_t offset, uint64_t total, size_t length,
               ff_proto_failure_t *failure)
{
    if (total != upload->total)
        return ff_proto_fail (failure, FF_PROTO_BAD_REQUEST,
                              "total: %llu, but the upload began with %llu",
                              (unsigned long long) total, (unsigned long long) upload->total);
    if (offset != upload->received)
        return ff_proto_fail (failure, FF_PROTO_BAD_REQUEST,
                              "offset: %llu, but %llu bytes have been received",
                              (unsigned long long) offset, (unsigned long long) upload->received);
    if (length > total - offset)
        return ff_proto_fail (failure, FF_PROTO_BAD_REQUEST,
                              "data: %zu bytes at offset %llu run past the total of %llu", length,
                              (unsigned long long) offset, (unsigned long long) total);
    return 0;
}

//  Find the upload a chunk belongs to, starting one for a chunk at offset 0.
static s_upload_t *
s_upload_for (broker_store_t *self, const char *connection, const char *key, const char *id,
              uint64_t offset, uint64_t total, ff_proto_failure_t *failure)
{
    s_upload_t *upload = zhashx_lookup (self->uploads, key);
    if (offset != 0) {
        if (!upload)
            ff_proto_fail (
                failure, FF_PROTO_BAD_REQUEST,
                "offset: %llu, but no upload of this terrain is in progress (start at 0)",
                (unsigned long long) offset);
        return upload;
    }
    uint64_t already = upload ? upload->total : 0;
    if (s_check_total (self, total, already, failure))
        return NULL;
    if (upload)
        s_upload_drop (self, upload);
    else if (zhashx_size (self->uploads) >= self->config.max_uploads
             || s_uploads_on (self, connection) >= self->config.max_uploads_each) {
        ff_proto_fail (failure, FF_PROTO_BUSY, "too many uploads in progress: retry later");
        return NULL;
    }
    s_upload_t *started = s_upload_start (self, key, id, total, failure);
    if (started)
        snprintf (started->connection, sizeof started->connection, "%s", connection);
    return started;
}

int
broker_store_put (broker_store_t *self, const char *uploader, const char *connection,
                  const char *id, uint64_t offset, uint64_t total, const uint8_t *data,
                  size_t length, int64_t now, uint64_t *received, bool *complete,
                  ff_proto_failure_t *failure)
{
    if (!ff_terrain_id_is_valid (id))
        return ff_proto_fail (failure, FF_PROTO_BAD_REQUEST,
                              "terrain: not 64 lowercase hex digits");
    if (length > self->config.max_chunk)
        return ff_proto_fail (failure, FF_PROTO_TOO_LARGE,
                              "data: %zu bytes exceed --max-chunk (%zu)", length,
                              self->config.max_chunk);
    char key[FF_JOB_ID_MAX + FF_TERRAIN_ID_HEX + 4];
    snprintf (key, sizeof key, "%.*s/%s", FF_JOB_ID_MAX, uploader, id);
    uint64_t size;
    if (broker_store_has (self, id, &size)) {
        s_upload_t *stale = zhashx_lookup (self->uploads, key);
        if (stale)
            s_upload_drop (self, stale);
        *received = size;
        *complete = true;
        return 0;
    }
    s_upload_t *upload = s_upload_for (self, connection, key, id, offset, total, failure);
    if (!upload || s_check_chunk (upload, offset, total, length, failure))
        return -1;
    if (length > 0 || offset == 0)
        upload->touched = now; //  empty chunks cannot hold an upload open
    if (s_upload_feed (self, upload, data, length, failure)
        || (upload->received == upload->total && s_upload_finish (self, upload, failure))) {
        s_upload_drop (self, upload); //  the caller logs the refusal, rate-limited
        return -1;
    }
    *received = upload->received;
    *complete = upload->received == upload->total;
    if (self->config.verbose)
        broker_log ("store: %s: %zu bytes at %llu of %llu from %s", id, length,
                    (unsigned long long) offset, (unsigned long long) total, uploader);
    if (*complete)
        s_upload_drop (self, upload);
    return 0;
}

size_t
broker_store_expire (broker_store_t *self, int64_t now)
{
    size_t dropped = 0;
    bool again = true;
    //  Deleting while iterating a zhashx is not allowed: find one, drop it,
    //  look again.
    while (again) {
        again = false;
        for (s_upload_t *upload = zhashx_first (self->uploads); upload;
             upload = zhashx_next (self->uploads))
            if (now - upload->touched >= self->config.upload_timeout_ms) {
                broker_log ("store: upload %s dropped: no chunk for %lld s", upload->key,
                            (long long) (self->config.upload_timeout_ms / 1000));
                s_upload_drop (self, upload);
                dropped++;
                again = true;
                break;
            }
    }
    return dropped;
}

//  -------------------------------------------------------------------------
//  Reading

int
broker_store_get (broker_store_t *self, const char *id, uint64_t offset, uint64_t length,
                  uint8_t **data, size_t *data_length, uint64_t *size, ff_proto_failure_t *failure)
{
    *data = NULL;
    *data_length = 0;
    if (!ff_terrain_id_is_valid (id))
        return ff_proto_fail (failure, FF_PROTO_BAD_REQUEST,
                              "terrain: not 64 lowercase hex digits");
    if (length > self->config.max_chunk)
        return ff_proto_fail (failure, FF_PROTO_TOO_LARGE,
                              "length: %llu bytes exceed --max-chunk (%zu)",
                              (unsigned long long) length, self->config.max_chunk);
    if (!broker_store_has (self, id, size))
        return ff_proto_fail (failure, FF_PROTO_UNKNOWN_TERRAIN, "terrain: %s is not in the store",
                              id);
    if (offset > *size)
        return ff_proto_fail (failure, FF_PROTO_BAD_REQUEST,
                              "offset: %llu is past the end of the terrain (%llu bytes)",
                              (unsigned long long) offset, (unsigned long long) *size);
    size_t want = (size_t) (length < *size - offset ? length : *size - offset);
    if (want == 0)
        return 0;
    char path[PATH_MAX];
    snprintf (path, sizeof path, "%s/%s.ffb", self->terrains, id);
    int fd = open (path, O_RDONLY | O_CLOEXEC | O_NOFOLLOW);
    if (fd < 0 && errno == ENOENT) {
        //  Removed behind the store's back (by an operator): forget it.
        self->bytes -= *size;
        zhashx_delete (self->index, id);
        broker_log ("store: terrains/%s.ffb has gone: forgotten", id);
        return ff_proto_fail (failure, FF_PROTO_UNKNOWN_TERRAIN, "terrain: %s is not in the store",
                              id);
    }
    uint8_t *buffer = fd >= 0 ? malloc (want) : NULL;
    if (!buffer || s_pread_all (fd, buffer, want, offset)) {
        ff_proto_fail (failure, FF_PROTO_INTERNAL, "cannot read terrain %s: %s", id,
                       strerror (errno));
        broker_log ("store: %s", failure->message);
        free (buffer);
        if (fd >= 0)
            close (fd);
        return -1;
    }
    close (fd);
    *data = buffer;
    *data_length = want;
    return 0;
}

size_t
broker_store_count (broker_store_t *self)
{
    return zhashx_size (self->index);
}

uint64_t
broker_store_bytes (broker_store_t *self)
{
    return self->bytes;
}

size_t
broker_store_uploads (broker_store_t *self)
{
    return zhashx_size (self->uploads);
}
