/*  ff_write.c - choosing a writer by format, and what the exporters share. */
#include "ff_number.h"
#include "ff_writers.h"

#include <stdint.h>
#include <stdio.h>
#include <string.h>

static const char *s_names[FF_FORMAT_COUNT] = {"json", "mel",  "anim", "csv",
                                               "svg",  "usda", "gltf", "glb"};

int
ff_walk_format_from_name (const char *name, ff_walk_format_t *format)
{
    for (int f = 0; f < FF_FORMAT_COUNT; f++)
        if (strcmp (name, s_names[f]) == 0) {
            *format = (ff_walk_format_t) f;
            return 0;
        }
    return -1;
}

const char *
ff_walk_format_name (ff_walk_format_t format)
{
    return (unsigned) format < FF_FORMAT_COUNT ? s_names[format] : "unknown";
}

bool
ff_walk_format_takes_terrain (ff_walk_format_t format)
{
    return format == FF_FORMAT_USDA || format == FF_FORMAT_GLTF || format == FF_FORMAT_GLB;
}

//  The fewest bytes a terrain sample takes in a format: its position and
//  normal as 6 float32 (glb), those in base64 (gltf), or as two tuples of
//  one-digit numbers at the least, "(0, 1, 0), " (usda).
static size_t
s_sample_bytes (ff_walk_format_t format)
{
    return format == FF_FORMAT_GLB ? 24 : format == FF_FORMAT_GLTF ? 32 : 18;
}

//  A terrain too large for out's limit is refused before anything is
//  written: with tens of millions of samples the writer would fill a
//  gigabyte (and take its time) only to fail at the limit. 0 when it may
//  fit, else -1 with err naming the samples and the limit.
static int
s_terrain_fits (ff_walk_format_t format, const ff_terrain_t *terrain, const ff_buf_t *out,
                ff_err_t *err)
{
    size_t count = terrain->count;
    size_t room = out->limit > out->length ? out->limit - out->length : 0;
    size_t per = s_sample_bytes (format);
    if (count <= room / per)
        return 0;
    //  count * per: a terrain has fewer than 2^32 samples, so no overflow
    return ff_err_set (err, FF_ELIMIT,
                       "the %s output exceeds its size limit of %zu bytes: the terrain's %zu "
                       "samples alone take at least %zu",
                       ff_walk_format_name (format), out->limit, count, count * per);
}

//  grid: what svg draws; terrain: what usda/gltf/glb include (NULL: none).
static int
s_write (const ff_walk_t *walk, ff_walk_format_t format, const ff_grid_t *grid,
         const ff_terrain_t *terrain, ff_buf_t *out, ff_err_t *err)
{
    int rc;
    ff_err_t writer_err = {0};
    if (terrain && s_terrain_fits (format, terrain, out, err))
        return -1;
    switch (format) {
        case FF_FORMAT_JSON:
            rc = ff_write_json (walk, out);
            break;
        case FF_FORMAT_MEL:
            rc = ff_write_mel (walk, out);
            break;
        case FF_FORMAT_ANIM:
            rc = ff_write_anim (walk, out);
            break;
        case FF_FORMAT_CSV:
            rc = ff_write_csv (walk, out);
            break;
        case FF_FORMAT_SVG:
            rc = ff_write_svg (walk, grid, out);
            break;
        case FF_FORMAT_USDA:
            rc = ff_write_usda (walk, terrain, out, &writer_err);
            break;
        case FF_FORMAT_GLTF:
        case FF_FORMAT_GLB:
            rc = ff_write_gltf (walk, terrain, format == FF_FORMAT_GLB, out, &writer_err);
            break;
        default:
            return ff_err_set (err, FF_EINVAL, "unknown output format %d", (int) format);
    }
    //  a writer's own reason (a track it cannot write) comes first; a full
    //  buffer is said the same way for every format
    if (rc && !out->failed && writer_err.code != FF_OK) {
        *err = writer_err;
        return -1;
    }
    if (rc || out->failed)
        return ff_err_set (err, FF_ELIMIT, "the %s output exceeds its size limit of %zu bytes",
                           ff_walk_format_name (format), out->limit);
    return 0;
}

int
ff_walk_write (const ff_walk_t *walk, ff_walk_format_t format, const ff_grid_t *grid, ff_buf_t *out,
               ff_err_t *err)
{
    return s_write (walk, format, grid, NULL, out, err);
}

int
ff_walk_write_with_terrain (const ff_walk_t *walk, ff_walk_format_t format,
                            const ff_terrain_t *terrain, ff_buf_t *out, ff_err_t *err)
{
    return s_write (walk, format, NULL, ff_walk_format_takes_terrain (format) ? terrain : NULL, out,
                    err);
}

static const char s_base64[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

int
ff_write_base64 (ff_buf_t *out, const void *data, size_t size)
{
    //  encoded a kilobyte at a time: an append per 4 characters would be
    //  hundreds of millions of calls for a large terrain's buffer
    const unsigned char *bytes = data;
    char text[1024];
    size_t used = 0;
    for (size_t i = 0; i < size && !out->failed; i += 3) {
        size_t left = size - i;
        uint32_t v = (uint32_t) bytes[i] << 16;
        if (left > 1)
            v |= (uint32_t) bytes[i + 1] << 8;
        if (left > 2)
            v |= bytes[i + 2];
        text[used++] = s_base64[(v >> 18) & 63];
        text[used++] = s_base64[(v >> 12) & 63];
        text[used++] = left > 1 ? s_base64[(v >> 6) & 63] : '=';
        text[used++] = left > 2 ? s_base64[v & 63] : '=';
        if (used + 4 > sizeof text) {
            ff_buf_append (out, text, used);
            used = 0;
        }
    }
    ff_buf_append (out, text, used);
    return out->failed ? -1 : 0;
}

//  A rig name as a USD identifier: ':' and '|' (namespaces, DAG paths) and
//  anything else outside [A-Za-z0-9_] become '_'; a leading digit gets '_'.
void
ff__export_identifier (const char *name, char id[FF__EXPORT_NAME_MAX])
{
    size_t size = FF_RIG_NAME_MAX + 1;
    size_t n = 0;
    if (!(*name >= 'A' && *name <= 'Z') && !(*name >= 'a' && *name <= 'z') && *name != '_')
        id[n++] = '_';
    for (const char *c = name; *c && n + 1 < size; c++) {
        bool ok = (*c >= 'A' && *c <= 'Z') || (*c >= 'a' && *c <= 'z') || (*c >= '0' && *c <= '9')
                  || *c == '_';
        id[n++] = ok ? *c : '_';
    }
    id[n] = '\0';
}

static bool
s_taken (char names[FF__EXPORT_NODES_MAX][FF__EXPORT_NAME_MAX], int count, const char *name)
{
    for (int i = 0; i < count; i++)
        if (strcmp (names[i], name) == 0)
            return true;
    return false;
}

int
ff__walk_track_count (const ff_walk_t *walk)
{
    int nodes = walk->node_count;
    if (nodes < 0 || nodes > walk->rig.node_count)
        nodes = 0; //  never read past the rig's nodes (a walk built by hand)
    return walk->rig.foot_count + 1 + nodes;
}

const ff_track_t *
ff__walk_track (const ff_walk_t *walk, int t)
{
    int feet = walk->rig.foot_count;
    return t < feet ? &walk->feet[t] : t == feet ? &walk->body : &walk->nodes[t - feet - 1];
}

const char *
ff__walk_track_name (const ff_walk_t *walk, int t)
{
    int feet = walk->rig.foot_count;
    return t < feet    ? walk->rig.feet[t].name
           : t == feet ? walk->rig.body_name
                       : walk->rig.nodes[t - feet - 1].name;
}

const ff_rig_node_t *
ff__walk_track_node (const ff_walk_t *walk, int t)
{
    int feet = walk->rig.foot_count;
    return t > feet ? &walk->rig.nodes[t - feet - 1] : NULL;
}

int
ff__export_names (const ff_walk_t *walk, bool with_terrain, bool identifiers,
                  char names[FF__EXPORT_NODES_MAX][FF__EXPORT_NAME_MAX])
{
    int count = 0;
    int tracks = ff__walk_track_count (walk);
    int wanted = tracks + (with_terrain ? 1 : 0);
    for (int i = 0; i < wanted; i++) {
        const char *name = i < tracks ? ff__walk_track_name (walk, i) : "terrain";
        char base[FF__EXPORT_NAME_MAX];
        if (identifiers)
            ff__export_identifier (name, base);
        else
            snprintf (base, sizeof base, "%s", name);
        //  at most FF__EXPORT_NODES_MAX names, so a free suffix is found
        //  within that many tries
        snprintf (names[count], FF__EXPORT_NAME_MAX, "%s", base);
        for (int n = 2; s_taken (names, count, names[count]) && n <= FF__EXPORT_NODES_MAX + 1; n++)
            snprintf (names[count], FF__EXPORT_NAME_MAX, "%.*s_%d", FF_RIG_NAME_MAX, base, n);
        count++;
    }
    return count;
}

void
ff__write_number (ff_buf_t *out, double v)
{
    ff_buf_number (out, ff_number_snap (v));
}

void
ff__write_vec3 (ff_buf_t *out, ff_vec3 v, const char *open, const char *close)
{
    ff_buf_puts (out, open);
    ff__write_number (out, v.x);
    ff_buf_puts (out, ", ");
    ff__write_number (out, v.y);
    ff_buf_puts (out, ", ");
    ff__write_number (out, v.z);
    ff_buf_puts (out, close);
}

bool
ff__export_key_kept (const ff_track_t *track, int k)
{
    return k + 1 >= track->count || track->keys[k + 1].frame != track->keys[k].frame;
}

int
ff__export_check_track (const ff_track_t *track, const char *name, ff_err_t *err)
{
    int kept = 0;
    for (int k = 0; k < track->count; k++) {
        if (k > 0 && track->keys[k].frame < track->keys[k - 1].frame)
            return ff_err_set (err, FF_EINVAL,
                               "%s: key %d's frame %g is before the previous key's (%g): an "
                               "animation's keys go forward in time",
                               name, k, track->keys[k].frame, track->keys[k - 1].frame);
        kept += ff__export_key_kept (track, k);
    }
    return kept;
}
