/*  ff_terrain_io.h - reading and writing terrain files.

    Two formats, both documented in docs/terrain-format.md:
    - ASCII, the thesis' format: one sample a line, `x y z nx ny nz`, blank
      lines and `#` comments allowed;
    - binary: "FFTB", a version, the count, float32 little-endian records and
      a BLAKE2b-256 checksum, for terrains too large to parse as text.
    Readers detect the format from the first bytes. Every error names the file
    and, for ASCII, the line.
*/
#ifndef FF_TERRAIN_IO_H_INCLUDED
#define FF_TERRAIN_IO_H_INCLUDED

#include "ff_terrain.h"

#include <stdio.h>

#define FF_BINARY_MAGIC "FFTB"
#define FF_BINARY_VERSION 1
#define FF_BINARY_HEADER_SIZE 16
#define FF_BINARY_RECORD_SIZE 24
#define FF_BINARY_CHECKSUM_SIZE 32

//  The longest ASCII line accepted, in bytes: a line is six numbers.
#define FF_ASCII_LINE_MAX 1024

typedef enum
{
    FF_TERRAIN_ASCII,
    FF_TERRAIN_BINARY
} ff_terrain_format_t;

//  Read a terrain file of either format. name is used in messages (pass the
//  path); max_points bounds the samples (0: FF_DEFAULT_MAX_POINTS) and is
//  checked before anything is allocated for a binary file's declared count.
//  An empty cloud is an error. Returns NULL on error.
ff_terrain_t *ff_terrain_read (const char *path, size_t max_points, ff_err_t *err);

//  The same from an open stream (e.g. stdin); name is used in messages.
ff_terrain_t *ff_terrain_read_stream (FILE *stream, const char *name, size_t max_points,
                                      ff_err_t *err);

//  The same from bytes in memory (an upload, a cache entry).
ff_terrain_t *ff_terrain_read_buffer (const void *data, size_t size, const char *name,
                                      size_t max_points, ff_err_t *err);

//  Write the terrain to path in the given format ("-" writes to stdout).
int ff_terrain_write (const ff_terrain_t *self, const char *path, ff_terrain_format_t format,
                      ff_err_t *err);

//  Write to an open stream.
int ff_terrain_write_stream (const ff_terrain_t *self, FILE *stream, ff_terrain_format_t format,
                             ff_err_t *err);

//  The exact size of the binary encoding of a terrain of `count` samples.
size_t ff_terrain_binary_size (size_t count);

//  Encode the terrain in the binary format into a new buffer of
//  ff_terrain_binary_size (count) bytes, which the caller frees.
//  NULL when out of memory.
uint8_t *ff_terrain_encode_binary (const ff_terrain_t *self, size_t *size);

//  The format a path's name suggests: ".ffb" is binary, anything else ASCII.
ff_terrain_format_t ff_terrain_format_for_path (const char *path);

//  Internal: the canonical header and one canonical record, shared with the
//  content id so that both always hash the same bytes.
void ff__terrain_binary_header (uint8_t header[FF_BINARY_HEADER_SIZE], size_t count);
void ff__terrain_binary_record (uint8_t record[FF_BINARY_RECORD_SIZE], const ff_terrain_t *self,
                                size_t i);

#endif
