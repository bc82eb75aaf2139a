/*  ff_terrain.c - the sample cloud: validation, canonical form, content id. */
#include "ff_terrain.h"
#include "ff_terrain_io.h"
#include "ff_bytes.h"

#include <sodium.h>
#include <stdlib.h>
#include <string.h>

//  A normal within this distance of unit length is already canonical and is
//  stored as given; normalising it again could move it by one ulp and change
//  the id of a cloud that was written and read back.
#define S_UNIT_TOLERANCE 1e-6

ff_terrain_t *
ff_terrain_new (size_t max_points)
{
    ff_terrain_t *self = calloc (1, sizeof *self);
    if (self)
        self->limit = max_points ? max_points : FF_DEFAULT_MAX_POINTS;
    return self;
}

void
ff_terrain_destroy (ff_terrain_t **self_p)
{
    if (self_p && *self_p) {
        ff_terrain_t *self = *self_p;
        free (self->xyz);
        free (self->nrm);
        free (self);
        *self_p = NULL;
    }
}

int
ff_terrain_reserve (ff_terrain_t *self, size_t count, ff_err_t *err)
{
    if (count <= self->capacity)
        return 0;
    if (count > self->limit)
        return ff_err_set (err, FF_ELIMIT, "more than %zu samples (the terrain limit)",
                           self->limit);
    float *xyz = realloc (self->xyz, count * 3 * sizeof (float));
    if (!xyz)
        return ff_err_set (err, FF_ENOMEM, "out of memory for %zu samples", count);
    self->xyz = xyz;
    float *nrm = realloc (self->nrm, count * 3 * sizeof (float));
    if (!nrm)
        return ff_err_set (err, FF_ENOMEM, "out of memory for %zu samples", count);
    self->nrm = nrm;
    self->capacity = count;
    return 0;
}

static int
s_check_coordinate (double v, const char *what, ff_err_t *err)
{
    if (!isfinite (v))
        return ff_err_set (err, FF_EINVAL, "%s is not finite (%g)", what, v);
    if (fabs (v) > FF_COORD_LIMIT)
        return ff_err_set (err, FF_EINVAL, "%s %g is beyond the coordinate limit of +/-%g", what, v,
                           FF_COORD_LIMIT);
    return 0;
}

int
ff_terrain_append (ff_terrain_t *self, ff_vec3 point, ff_vec3 normal, ff_err_t *err)
{
    static const char *names[6] = {"x", "y", "z", "nx", "ny", "nz"};
    double values[6] = {point.x, point.y, point.z, normal.x, normal.y, normal.z};
    for (int i = 0; i < 3; i++)
        if (s_check_coordinate (values[i], names[i], err))
            return -1;
    for (int i = 3; i < 6; i++)
        if (!isfinite (values[i]))
            return ff_err_set (err, FF_EINVAL, "normal %s is not finite (%g)", names[i], values[i]);
    //  Scale by the largest component first: (1e200 1e200 0) is a fine
    //  direction whose length a double cannot hold.
    double largest = fmax (fabs (normal.x), fmax (fabs (normal.y), fabs (normal.z)));
    if (!(largest > 1e-12))
        return ff_err_set (err, FF_EINVAL, "normal (%g %g %g) has zero length", normal.x, normal.y,
                           normal.z);
    if (largest > 1e30)
        normal = ff_v3_scale (normal, 1.0 / largest);
    //  Judge the length on the float values that will be stored, not on the
    //  doubles given: a normal from text within the tolerance in double can
    //  be beyond it once rounded, and would be normalised when its canonical
    //  file is read back (another id for the same terrain; found by
    //  fuzz_terrain_ascii).
    normal = ff_v3 ((float) normal.x, (float) normal.y, (float) normal.z);
    double length = ff_v3_len (normal);
    if (fabs (length - 1.0) > S_UNIT_TOLERANCE)
        normal = ff_v3_scale (normal, 1.0 / length);

    if (self->count == self->capacity) {
        size_t want = self->capacity ? self->capacity * 2 : 1024;
        if (want > self->limit)
            want = self->limit;
        if (want <= self->count)
            return ff_err_set (err, FF_ELIMIT, "more than %zu samples (the terrain limit)",
                               self->limit);
        if (ff_terrain_reserve (self, want, err))
            return -1;
    }
    //  Adding +0 turns -0 into +0: the two are one value to every reader, and
    //  must be one value to the content id too.
    float *p = self->xyz + 3 * self->count;
    float *n = self->nrm + 3 * self->count;
    p[0] = (float) point.x + 0.0f;
    p[1] = (float) point.y + 0.0f;
    p[2] = (float) point.z + 0.0f;
    n[0] = (float) normal.x + 0.0f;
    n[1] = (float) normal.y + 0.0f;
    n[2] = (float) normal.z + 0.0f;
    self->count++;
    return 0;
}

ff_vec3
ff_terrain_point (const ff_terrain_t *self, size_t i)
{
    const float *p = self->xyz + 3 * i;
    return ff_v3 (p[0], p[1], p[2]);
}

ff_vec3
ff_terrain_normal (const ff_terrain_t *self, size_t i)
{
    const float *n = self->nrm + 3 * i;
    return ff_v3 (n[0], n[1], n[2]);
}

void
ff_terrain_bounds (const ff_terrain_t *self, ff_vec3 *min, ff_vec3 *max)
{
    if (self->count == 0) {
        *min = *max = ff_v3 (0, 0, 0);
        return;
    }
    const float *p = self->xyz;
    float lx = p[0], ly = p[1], lz = p[2], hx = p[0], hy = p[1], hz = p[2];
    for (size_t i = 1; i < self->count; i++) {
        float x = p[3 * i], y = p[3 * i + 1], z = p[3 * i + 2];
        lx = x < lx ? x : lx;
        ly = y < ly ? y : ly;
        lz = z < lz ? z : lz;
        hx = x > hx ? x : hx;
        hy = y > hy ? y : hy;
        hz = z > hz ? z : hz;
    }
    float lo[3] = {lx, ly, lz}, hi[3] = {hx, hy, hz};
    *min = ff_v3 (lo[0], lo[1], lo[2]);
    *max = ff_v3 (hi[0], hi[1], hi[2]);
}

void
ff_terrain_id (const ff_terrain_t *self, uint8_t id[FF_TERRAIN_ID_SIZE])
{
    //  The id is the hash of exactly the bytes a canonical binary file holds
    //  before its trailing checksum, so for such a file the two are equal.
    if (sodium_init () < 0)
        abort (); //  libsodium cannot run here at all: no id can be trusted
    crypto_generichash_state state;
    crypto_generichash_init (&state, NULL, 0, FF_TERRAIN_ID_SIZE);
    uint8_t header[FF_BINARY_HEADER_SIZE];
    ff__terrain_binary_header (header, self->count);
    crypto_generichash_update (&state, header, sizeof header);

    enum
    {
        CHUNK = 2048
    };
    uint8_t records[CHUNK * FF_BINARY_RECORD_SIZE];
    for (size_t done = 0; done < self->count;) {
        size_t n = self->count - done < CHUNK ? self->count - done : CHUNK;
        for (size_t i = 0; i < n; i++)
            ff__terrain_binary_record (records + i * FF_BINARY_RECORD_SIZE, self, done + i);
        crypto_generichash_update (&state, records, n * FF_BINARY_RECORD_SIZE);
        done += n;
    }
    crypto_generichash_final (&state, id, FF_TERRAIN_ID_SIZE);
}

void
ff_terrain_id_hex (const ff_terrain_t *self, char hex[FF_TERRAIN_ID_HEX])
{
    uint8_t id[FF_TERRAIN_ID_SIZE];
    ff_terrain_id (self, id);
    sodium_bin2hex (hex, FF_TERRAIN_ID_HEX, id, sizeof id);
}

bool
ff_terrain_id_is_valid (const char *text)
{
    if (!text)
        return false;
    size_t i = 0;
    for (; text[i]; i++) {
        char c = text[i];
        if (i >= 64 || !((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f')))
            return false;
    }
    return i == 64;
}
