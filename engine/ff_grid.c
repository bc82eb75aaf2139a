/*  ff_grid.c - building the grid: cell size from density, Morton sort,
    the occupied-cell table and its hash.
*/
#include "ff_grid_internal.h"

#include <stdlib.h>
#include <string.h>

//  The mean samples per occupied cell the build aims for: enough that a
//  near query finds its answer in the few cells around it, few enough that
//  a cell's scan is short. Outside [S_OCCUPANCY_LOW, S_OCCUPANCY_HIGH] the
//  first guess is corrected and the sort redone (at most twice).
#define S_OCCUPANCY_TARGET 12.0
#define S_OCCUPANCY_LOW 4.0
#define S_OCCUPANCY_HIGH 36.0

//  Samples used to estimate the point separation.
#define S_SEPARATION_SAMPLES 1024

//  -------------------------------------------------------------------------
//  Cell size

//  The first guess assumes the samples lie on a surface (what a terrain is):
//  the sum of the bounding box's face areas approximates its area well for
//  planes, heightfields, walls and spheres alike. A line or a point cloud
//  gets a guess from its length; the occupancy check corrects any guess.
static double
s_guess_cell (const double extent[3], size_t count)
{
    double area = extent[0] * extent[1] + extent[1] * extent[2] + extent[0] * extent[2];
    double longest = fmax (extent[0], fmax (extent[1], extent[2]));
    double cell = 0;
    if (area > longest * longest * 1e-9)
        cell = sqrt (area * S_OCCUPANCY_TARGET / (double) count);
    else if (longest > 0)
        cell = longest * S_OCCUPANCY_TARGET / (double) count;
    if (!(cell > 0))
        cell = 1.0; //  every sample at one place: one cell holds them all
    return cell;
}

//  Fix the origin, cell edge and cells per axis for a given edge. The edge
//  grows when the extent would need more cells than a key can address.
static void
s_set_geometry (ff_grid_t *self, double cell)
{
    double extent[3];
    for (int a = 0; a < 3; a++)
        extent[a] = (double) self->hi[a] - (double) self->lo[a];
    double longest = fmax (extent[0], fmax (extent[1], extent[2]));
    double floor_cell = longest / (FF__GRID_AXIS_MAX - 2);
    if (cell < floor_cell)
        cell = floor_cell;
    //  Keep the cell well above the coordinates' own resolution, so that cell
    //  arithmetic is never lost in rounding.
    double magnitude = 0;
    for (int a = 0; a < 3; a++)
        magnitude = fmax (magnitude, fmax (fabs (self->lo[a]), fabs (self->hi[a])));
    if (cell < magnitude * 1e-6)
        cell = magnitude * 1e-6;
    if (!(cell > 0))
        cell = 1.0;
    self->cell = cell;
    self->inv_cell = 1.0 / cell;
    int largest = 1;
    for (int a = 0; a < 3; a++) {
        self->origin[a] = self->lo[a];
        double cells = floor (extent[a] * self->inv_cell) + 1;
        self->dims[a] = cells < FF__GRID_AXIS_MAX ? (int) cells : FF__GRID_AXIS_MAX;
        if (self->dims[a] > largest)
            largest = self->dims[a];
    }
    self->levels = 0;
    while ((1 << self->levels) < largest)
        self->levels++;
    double reach = 0;
    for (int a = 0; a < 3; a++)
        reach = fmax (reach, fabs (self->origin[a]) + self->dims[a] * self->cell);
    self->pad = self->cell * 1e-6 + reach * 1e-15;
}

//  -------------------------------------------------------------------------
//  Sorting samples by cell key: a stable LSD radix sort on as many bits as
//  the keys use. Stability keeps a cell's samples in their original order.

static int
s_sort_by_key (uint64_t *keys, uint32_t *order, size_t count, int key_bits)
{
    enum
    {
        DIGIT = 11,
        BUCKETS = 1 << DIGIT
    };
    uint64_t *keys2 = malloc (count * sizeof *keys2);
    uint32_t *order2 = malloc (count * sizeof *order2);
    size_t *histogram = malloc (BUCKETS * sizeof *histogram);
    if (!keys2 || !order2 || !histogram) {
        free (keys2);
        free (order2);
        free (histogram);
        return -1;
    }
    uint64_t *src_k = keys, *dst_k = keys2;
    uint32_t *src_o = order, *dst_o = order2;
    for (int shift = 0; shift < key_bits; shift += DIGIT) {
        memset (histogram, 0, BUCKETS * sizeof *histogram);
        for (size_t i = 0; i < count; i++)
            histogram[(src_k[i] >> shift) & (BUCKETS - 1)]++;
        size_t sum = 0;
        for (int b = 0; b < BUCKETS; b++) {
            size_t n = histogram[b];
            histogram[b] = sum;
            sum += n;
        }
        for (size_t i = 0; i < count; i++) {
            size_t at = histogram[(src_k[i] >> shift) & (BUCKETS - 1)]++;
            dst_k[at] = src_k[i];
            dst_o[at] = src_o[i];
        }
        uint64_t *tk = src_k;
        src_k = dst_k;
        dst_k = tk;
        uint32_t *to = src_o;
        src_o = dst_o;
        dst_o = to;
    }
    if (src_k != keys) {
        memcpy (keys, src_k, count * sizeof *keys);
        memcpy (order, src_o, count * sizeof *order);
    }
    free (keys2);
    free (order2);
    free (histogram);
    return 0;
}

//  Sort keys whose index fits beside them in one 64-bit word, on `bits` bits
//  from bit `low`: one array to scatter instead of two, half the memory
//  traffic of the build's sort.
static int
s_sort_packed (uint64_t *packed, size_t count, int low, int bits)
{
    enum
    {
        DIGIT = 11,
        BUCKETS = 1 << DIGIT
    };
    uint64_t *other = malloc (count * sizeof *other);
    size_t *histogram = malloc (BUCKETS * sizeof *histogram);
    if (!other || !histogram) {
        free (other);
        free (histogram);
        return -1;
    }
    uint64_t *src = packed, *dst = other;
    for (int shift = low; shift < low + bits; shift += DIGIT) {
        memset (histogram, 0, BUCKETS * sizeof *histogram);
        for (size_t i = 0; i < count; i++)
            histogram[(src[i] >> shift) & (BUCKETS - 1)]++;
        size_t sum = 0;
        for (int b = 0; b < BUCKETS; b++) {
            size_t n = histogram[b];
            histogram[b] = sum;
            sum += n;
        }
        for (size_t i = 0; i < count; i++)
            dst[histogram[(src[i] >> shift) & (BUCKETS - 1)]++] = src[i];
        uint64_t *swap = src;
        src = dst;
        dst = swap;
    }
    if (src != packed)
        memcpy (packed, src, count * sizeof *packed);
    free (other);
    free (histogram);
    return 0;
}

//  Key every sample for the current geometry and sort. Returns the number of
//  distinct cells, or 0 when out of memory.
static size_t
s_key_and_sort (ff_grid_t *self, const ff_terrain_t *terrain, uint64_t *keys, uint32_t *order)
{
    size_t count = terrain->count;
    int key_bits = 3 * self->levels, index_bits = 1;
    while (index_bits < 32 && ((size_t) 1 << index_bits) < count)
        index_bits++;
    bool packed = key_bits + index_bits <= 64;
    for (size_t i = 0; i < count; i++) {
        const float *p = terrain->xyz + 3 * i;
        uint64_t key =
            ff__morton_key (ff__grid_axis_cell (self, 0, p[0]), ff__grid_axis_cell (self, 1, p[1]),
                            ff__grid_axis_cell (self, 2, p[2]));
        if (packed)
            keys[i] = key << index_bits | i; //  the index below: ties keep their order
        else {
            keys[i] = key;
            order[i] = (uint32_t) i;
        }
    }
    if (packed) {
        //  LSD radix is stable, and the words start in index order: sorting
        //  on the key bits alone keeps every cell's samples in that order.
        if (s_sort_packed (keys, count, index_bits, key_bits))
            return 0;
        uint64_t mask = ((uint64_t) 1 << index_bits) - 1;
        for (size_t i = 0; i < count; i++) {
            order[i] = (uint32_t) (keys[i] & mask);
            keys[i] >>= index_bits;
        }
    } else if (s_sort_by_key (keys, order, count, key_bits))
        return 0;
    size_t cells = 1;
    for (size_t i = 1; i < count; i++)
        cells += keys[i] != keys[i - 1];
    return cells;
}

//  -------------------------------------------------------------------------
//  Layout

static int
s_lay_out (ff_grid_t *self, const ff_terrain_t *terrain, const uint64_t *keys,
           const uint32_t *order, size_t cells)
{
    size_t n = terrain->count;
    self->count = n;
    self->xyz = malloc (n * 3 * sizeof (float));
    self->nrm = malloc (n * 3 * sizeof (float));
    self->index = malloc (n * sizeof (uint32_t));
    self->cell_count = cells;
    self->cell_key = malloc (cells * sizeof (uint64_t));
    self->cell_start = malloc ((cells + 1) * sizeof (uint32_t));
    //  Linear probing stays short below two thirds full.
    uint64_t slot_count = 16;
    while (slot_count * 2 < cells * 3)
        slot_count <<= 1;
    self->slot_mask = slot_count - 1;
    self->slots = calloc (slot_count, sizeof (uint32_t));
    if (!self->xyz || !self->nrm || !self->index || !self->cell_key || !self->cell_start
        || !self->slots)
        return -1;

    size_t cell = 0;
    for (size_t i = 0; i < n; i++) {
        uint32_t from = order[i];
        if (i + 16 < n) {
            //  the samples arrive from all over the terrain: ask for them early
            __builtin_prefetch (terrain->xyz + 3 * (size_t) order[i + 16]);
            __builtin_prefetch (terrain->nrm + 3 * (size_t) order[i + 16]);
        }
        memcpy (self->xyz + 3 * i, terrain->xyz + 3 * (size_t) from, 3 * sizeof (float));
        memcpy (self->nrm + 3 * i, terrain->nrm + 3 * (size_t) from, 3 * sizeof (float));
        self->index[i] = from;
        if (i == 0 || keys[i] != keys[i - 1]) {
            self->cell_key[cell] = keys[i];
            self->cell_start[cell] = (uint32_t) i;
            cell++;
        }
    }
    self->cell_start[cells] = (uint32_t) n;
    for (size_t c = 0; c < cells; c++) {
        uint64_t at = ff__grid_hash (self->cell_key[c]) & self->slot_mask;
        while (self->slots[at])
            at = (at + 1) & self->slot_mask;
        self->slots[at] = (uint32_t) c + 1;
    }
    return 0;
}

//  The float box of each cell's samples (cells * 6: lo xyz, hi xyz), a
//  build-time helper from which both the quantised cell boxes and the
//  hierarchy's leaves are made. NULL when out of memory.
static float *
s_cell_extents (const ff_grid_t *self)
{
    float *extents = malloc (self->cell_count * 6 * sizeof (float));
    if (!extents)
        return NULL;
    for (size_t c = 0; c < self->cell_count; c++) {
        const float *p = self->xyz + 3 * (size_t) self->cell_start[c];
        float lx = p[0], ly = p[1], lz = p[2], hx = p[0], hy = p[1], hz = p[2];
        for (uint32_t i = self->cell_start[c] + 1; i < self->cell_start[c + 1]; i++) {
            p += 3;
            lx = p[0] < lx ? p[0] : lx;
            ly = p[1] < ly ? p[1] : ly;
            lz = p[2] < lz ? p[2] : lz;
            hx = p[0] > hx ? p[0] : hx;
            hy = p[1] > hy ? p[1] : hy;
            hz = p[2] > hz ? p[2] : hz;
        }
        float *e = extents + 6 * c;
        e[0] = lx, e[1] = ly, e[2] = lz, e[3] = hx, e[4] = hy, e[5] = hz;
    }
    return extents;
}

//  Each cell's samples' own box, in 255ths of the cell: 6 bytes that let a
//  query skip a cell whose samples lie on its far side.
static int
s_build_cell_boxes (ff_grid_t *self, const float *extents)
{
    self->cell_box = malloc (self->cell_count * 6);
    if (!self->cell_box)
        return -1;
    for (size_t c = 0; c < self->cell_count; c++) {
        uint64_t key = self->cell_key[c];
        int at[3] = {ff__morton_compact (key), ff__morton_compact (key >> 1),
                     ff__morton_compact (key >> 2)};
        const float *e = extents + 6 * c;
        uint8_t *box = self->cell_box + 6 * c;
        for (int a = 0; a < 3; a++) {
            double corner = self->origin[a] + at[a] * self->cell;
            double qlo = floor ((e[a] - corner) * self->inv_cell * 255);
            double qhi = ceil ((e[3 + a] - corner) * self->inv_cell * 255);
            box[a] = (uint8_t) (qlo < 0 ? 0 : qlo > 255 ? 255 : qlo);
            box[3 + a] = (uint8_t) (qhi < 0 ? 0 : qhi > 255 ? 255 : qhi);
        }
    }
    return 0;
}

//  The box hierarchy, bottom up: leaves from the samples, then each level
//  from the one below, until one node bounds everything.
static int
s_build_boxes (ff_grid_t *self, const float *extents)
{
    size_t nodes = (self->cell_count + FF__GRID_FANOUT - 1) / FF__GRID_FANOUT;
    int level = 0;
    for (;;) {
        if (level == FF__GRID_BOX_LEVELS_MAX)
            return -1;
        float *boxes = malloc (nodes * 6 * sizeof (float));
        if (!boxes)
            return -1;
        self->boxes[level] = boxes;
        self->box_count[level] = nodes;
        self->box_levels = level + 1;
        for (size_t n = 0; n < nodes; n++) {
            float *box = boxes + 6 * n;
            box[0] = box[1] = box[2] = INFINITY;
            box[3] = box[4] = box[5] = -INFINITY;
            {
                //  a leaf bounds its cells' extents; a node its children's boxes
                const float *below = level ? self->boxes[level - 1] : extents;
                size_t below_count = level ? self->box_count[level - 1] : self->cell_count;
                size_t first = n * FF__GRID_FANOUT, last = first + FF__GRID_FANOUT;
                if (last > below_count)
                    last = below_count;
                for (size_t c = first; c < last; c++)
                    for (int a = 0; a < 3; a++) {
                        box[a] = fminf (box[a], below[6 * c + a]);
                        box[3 + a] = fmaxf (box[3 + a], below[6 * c + 3 + a]);
                    }
            }
        }
        if (nodes == 1)
            return 0;
        nodes = (nodes + FF__GRID_FANOUT - 1) / FF__GRID_FANOUT;
        level++;
    }
}

//  The median nearest-neighbour distance over a spread of samples.
static int
s_compare_double (const void *a, const void *b)
{
    double x = *(const double *) a, y = *(const double *) b;
    return (x > y) - (x < y);
}

//  The samples are chosen by their index in the terrain as given, never by
//  their place in the grid, so the estimate (and all that uses it) does not
//  change when the grid's layout does.
static double
s_estimate_separation (const ff_grid_t *self)
{
    if (self->count < 2)
        return 0;
    size_t samples = self->count < S_SEPARATION_SAMPLES ? self->count : S_SEPARATION_SAMPLES;
    //  sample k is index k * count / samples: find their slots in one pass
    uint32_t *slots = malloc (samples * sizeof *slots);
    if (!slots)
        return 0;
    for (size_t slot = 0; slot < self->count; slot++) {
        size_t i = self->index[slot];
        size_t k = (i * samples) / self->count;
        if (k < samples && (k * self->count + samples - 1) / samples == i)
            slots[k] = (uint32_t) slot;
    }
    double distances[S_SEPARATION_SAMPLES];
    size_t got = 0;
    for (size_t k = 0; k < samples; k++) {
        double d2 = ff__grid_nearest_other (self, slots[k]);
        if (d2 >= 0)
            distances[got++] = sqrt (d2);
    }
    free (slots);
    if (got == 0)
        return 0;
    qsort (distances, got, sizeof (double), s_compare_double);
    return distances[got / 2];
}

//  -------------------------------------------------------------------------

ff_grid_t *
ff_grid_new (ff_terrain_t **terrain_p, const char *id_hex, ff_err_t *err)
{
    ff_terrain_t *terrain = *terrain_p;
    *terrain_p = NULL;
    ff_grid_t *self = NULL;
    uint64_t *keys = NULL;
    uint32_t *order = NULL;
    if (!terrain || terrain->count == 0) {
        ff_err_set (err, FF_EINVAL, "the terrain has no samples");
        goto failed;
    }
    if (terrain->count >= UINT32_MAX) {
        ff_err_set (err, FF_ELIMIT, "%zu samples: a grid holds at most 2^32 - 2", terrain->count);
        goto failed;
    }
    self = calloc (1, sizeof *self);
    keys = malloc (terrain->count * sizeof *keys);
    order = malloc (terrain->count * sizeof *order);
    if (!self || !keys || !order)
        goto out_of_memory;
    if (id_hex && ff_terrain_id_is_valid (id_hex))
        memcpy (self->id, id_hex, FF_TERRAIN_ID_HEX);
    else
        ff_terrain_id_hex (terrain, self->id);

    ff_vec3 lo, hi;
    ff_terrain_bounds (terrain, &lo, &hi);
    self->lo[0] = (float) lo.x, self->lo[1] = (float) lo.y, self->lo[2] = (float) lo.z;
    self->hi[0] = (float) hi.x, self->hi[1] = (float) hi.y, self->hi[2] = (float) hi.z;
    double extent[3] = {hi.x - lo.x, hi.y - lo.y, hi.z - lo.z};

    double cell = s_guess_cell (extent, terrain->count);
    size_t cells = 0;
    for (int attempt = 0; attempt < 3; attempt++) {
        s_set_geometry (self, cell);
        cells = s_key_and_sort (self, terrain, keys, order);
        if (cells == 0)
            goto out_of_memory;
        double occupancy = (double) terrain->count / (double) cells;
        if (occupancy >= S_OCCUPANCY_LOW && occupancy <= S_OCCUPANCY_HIGH)
            break;
        //  A surface's occupancy scales as the square of the cell edge.
        cell = self->cell * sqrt (S_OCCUPANCY_TARGET / occupancy);
    }
    if (s_lay_out (self, terrain, keys, order, cells))
        goto out_of_memory;
    float *extents = s_cell_extents (self);
    int built = extents ? s_build_cell_boxes (self, extents) || s_build_boxes (self, extents) : -1;
    free (extents);
    if (built)
        goto out_of_memory;
    free (keys);
    free (order);
    ff_terrain_destroy (&terrain);
    self->separation = s_estimate_separation (self);
    return self;

out_of_memory:
    ff_err_set (err, FF_ENOMEM, "out of memory building the grid for %zu samples", terrain->count);
failed:
    free (keys);
    free (order);
    ff_terrain_destroy (&terrain);
    ff_grid_destroy (&self);
    return NULL;
}

void
ff_grid_destroy (ff_grid_t **self_p)
{
    if (self_p && *self_p) {
        ff_grid_t *self = *self_p;
        free (self->xyz);
        free (self->nrm);
        free (self->index);
        free (self->cell_key);
        free (self->cell_start);
        free (self->slots);
        free (self->cell_box);
        for (int level = 0; level < self->box_levels; level++)
            free (self->boxes[level]);
        free (self);
        *self_p = NULL;
    }
}

size_t
ff_grid_count (const ff_grid_t *self)
{
    return self->count;
}

const char *
ff_grid_terrain_id (const ff_grid_t *self)
{
    return self->id;
}

void
ff_grid_bounds (const ff_grid_t *self, ff_vec3 *min, ff_vec3 *max)
{
    *min = ff_v3 (self->lo[0], self->lo[1], self->lo[2]);
    *max = ff_v3 (self->hi[0], self->hi[1], self->hi[2]);
}

double
ff_grid_separation (const ff_grid_t *self)
{
    return self->separation;
}

double
ff_grid_cell_size (const ff_grid_t *self)
{
    return self->cell;
}

size_t
ff_grid_cell_count (const ff_grid_t *self)
{
    return self->cell_count;
}

size_t
ff_grid_memory (const ff_grid_t *self)
{
    size_t boxes = 0;
    for (int level = 0; level < self->box_levels; level++)
        boxes += self->box_count[level] * 6 * sizeof (float);
    return sizeof *self + self->count * (6 * sizeof (float) + sizeof (uint32_t))
           + self->cell_count * (sizeof (uint64_t) + sizeof (uint32_t) + 6) + sizeof (uint32_t)
           + (self->slot_mask + 1) * sizeof (uint32_t) + boxes;
}

ff_terrain_t *
ff_grid_terrain (const ff_grid_t *self)
{
    ff_terrain_t *terrain = ff_terrain_new (self->count);
    if (!terrain || ff_terrain_reserve (terrain, self->count, NULL)) {
        ff_terrain_destroy (&terrain);
        return NULL;
    }
    for (size_t slot = 0; slot < self->count; slot++) {
        size_t i = self->index[slot];
        memcpy (terrain->xyz + 3 * i, self->xyz + 3 * slot, 3 * sizeof (float));
        memcpy (terrain->nrm + 3 * i, self->nrm + 3 * slot, 3 * sizeof (float));
    }
    terrain->count = self->count;
    return terrain;
}
