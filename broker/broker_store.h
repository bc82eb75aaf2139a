/*  broker_store.h - the terrain store: content-addressed files on disk,
    uploaded and fetched in chunks (the footfall.terrain service).

    Layout under the data directory:
        DIR/terrains/<id>.ffb   one verified terrain (FFTB, version 1), named
                                by its content id; kept across restarts
        DIR/incoming/<n>-<id>.part
                                an upload in progress; never survives a
                                restart (the directory is emptied at start)

    A terrain joins terrains/ only by an atomic rename, once every byte has
    arrived and been checked: the header (magic, version, flags, a count that
    matches the upload's total, within --max-points and the store's limit),
    every record canonical (finite coordinates within FF_COORD_LIMIT, unit
    normals within 1e-6, no negative zero: what the engine's reader stores
    unchanged, so the file's checksum is also the cloud's content id), the
    BLAKE2b-256 of all but the last 32 bytes equal to the id, and the last 32
    bytes equal to it too. Anything else is refused and deleted: a wrong
    upload can never poison the store.

    Work is bounded per call: a put hashes, checks and writes one chunk; a
    get reads one chunk. No call reads a whole file. Ids are checked with
    ff_terrain_id_is_valid before they are ever turned into a path.

    Failures come back as an ff_proto_failure_t: the wire code and a message
    naming the field or limit, ready for ff_proto_error_encode.
*/
#ifndef BROKER_STORE_H_INCLUDED
#define BROKER_STORE_H_INCLUDED

#include "ff_proto.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

//  The longest connection key broker_store_put keeps (BROKER_CLIENT_KEY_MAX).
#define BROKER_STORE_CONNECTION_MAX 80

typedef struct _broker_store_t broker_store_t;

typedef struct
{
    uint64_t limit;            //  bytes of stored terrains and uploads in progress
    size_t max_points;         //  samples in one terrain
    size_t max_chunk;          //  bytes of one put or get chunk
    size_t max_uploads;        //  uploads in progress, in all
    size_t max_uploads_each;   //  uploads in progress started on one connection
    int64_t upload_timeout_ms; //  an upload without a chunk of bytes this long is dropped
    bool verbose;              //  log every chunk
} broker_store_config_t;

//  The defaults: a 20 GiB store, FF_DEFAULT_MAX_POINTS samples, 4 MiB
//  chunks, 64 uploads at once (8 for one uploader), a 10 minute timeout.
broker_store_config_t broker_store_config_default (void);

//  Open the store under dir (made when missing, with terrains/ and
//  incoming/ inside), empty incoming/ and index terrains/. A file in
//  terrains/ is indexed when its name is a valid id + ".ffb", it is a
//  regular file of a size the format allows, its header is sound and its
//  last 32 bytes are its id; anything else is logged and ignored (never
//  deleted: it may be an operator's). Returns NULL with err set when the
//  directories cannot be made or read.
broker_store_t *broker_store_new (const char *dir, const broker_store_config_t *config,
                                  ff_err_t *err);

//  Close the store, delete the partial files of uploads in progress, and
//  null the pointer. Safe on NULL and twice.
void broker_store_destroy (broker_store_t **self_p);

//  True when the store holds the terrain; *size is its size in bytes (0
//  when absent; size may be NULL). An invalid id is simply absent.
bool broker_store_has (broker_store_t *self, const char *id, uint64_t *size);

//  Take one chunk of an upload. uploader names who uploads (a client name,
//  or a connection), so two clients uploading the same id do not mix;
//  connection is the connection's own key, by which uploads in progress
//  are counted against max_uploads_each (a client name is the sender's to
//  choose, so it cannot be what a limit counts). An upload stays open while
//  chunks bring bytes, upload_timeout_ms at most without. An
//  upload is the chunks of one file in order from offset 0 (a chunk at
//  offset 0 starts the upload again). Returns 0 with *received and
//  *complete filled (complete at once, received = size, when the store
//  already holds the terrain), or -1 with failure filled: bad_request for a
//  bad id, offset, total, header, record or hash; too_large for a chunk, a
//  count or a total past the limits; busy when too many uploads are in
//  progress. A refused upload whose bytes were wrong is deleted; one that
//  was only sent a chunk at the wrong offset is kept.
int broker_store_put (broker_store_t *self, const char *uploader, const char *connection,
                      const char *id, uint64_t offset, uint64_t total, const uint8_t *data,
                      size_t length, int64_t now, uint64_t *received, bool *complete,
                      ff_proto_failure_t *failure);

//  Read up to length bytes of a terrain from offset (fewer at its end).
//  Returns 0 with *data (the caller frees it; NULL when no byte was read),
//  *data_length and *size (the whole file's) filled; -1 with failure:
//  unknown_terrain, bad_request (an offset past the end, a bad id),
//  too_large (a length past --max-chunk), internal (the file cannot be read).
int broker_store_get (broker_store_t *self, const char *id, uint64_t offset, uint64_t length,
                      uint8_t **data, size_t *data_length, uint64_t *size,
                      ff_proto_failure_t *failure);

//  Drop every upload that has had no chunk of bytes since now - upload_timeout_ms.
//  Returns how many were dropped.
size_t broker_store_expire (broker_store_t *self, int64_t now);

//  How many terrains the store holds, and their bytes.
size_t broker_store_count (broker_store_t *self);
uint64_t broker_store_bytes (broker_store_t *self);

//  How many uploads are in progress.
size_t broker_store_uploads (broker_store_t *self);

#endif
