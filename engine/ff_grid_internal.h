/*  ff_grid_internal.h - the grid's layout, shared by its build (ff_grid.c)
    and its queries (ff_query.c). Nothing outside those two files uses it.
*/
#ifndef FF_GRID_INTERNAL_H_INCLUDED
#define FF_GRID_INTERNAL_H_INCLUDED

#include "ff_grid.h"

//  Cells per axis are bounded so that a cell's three coordinates interleave
//  into one 63-bit Morton key.
#define FF__GRID_AXIS_BITS 21
#define FF__GRID_AXIS_MAX (1 << FF__GRID_AXIS_BITS)
//  Cells under one leaf of the box hierarchy, and children per node.
#define FF__GRID_FANOUT 8
//  Enough levels for 2^32 cells at a fan-out of 8.
#define FF__GRID_BOX_LEVELS_MAX 12

struct ff_grid
{
    size_t count;    //  samples
    float *xyz;      //  count * 3, sorted by cell
    float *nrm;      //  count * 3, in the same order
    uint32_t *index; //  count: each slot's place in the terrain as given

    size_t cell_count;    //  occupied cells
    uint64_t *cell_key;   //  cell_count Morton keys, ascending
    uint32_t *cell_start; //  cell_count + 1 offsets into the sample arrays
    uint8_t *cell_box;    //  cell_count * 6: where the cell's samples lie inside it, lo xyz
                          //  then hi xyz, in 255ths of the cell (rounded outwards)
    uint32_t *slots;      //  hash of cell key -> cell number + 1 (0: empty)
    uint64_t slot_mask;   //  slot count - 1 (a power of two)

    double origin[3]; //  the corner of cell (0, 0, 0)
    double cell;      //  cell edge
    double inv_cell;  //  1 / cell, the one way coordinates become cells
    double pad;       //  how far a sample may sit outside its cell's box by rounding
    int dims[3];      //  cells per axis
    int levels;       //  octree levels: 2^levels >= every dims[a]

    //  A box hierarchy over the cells in Morton order: level 0 node i bounds
    //  the samples of cells [8i, 8i + 8), and a node of level l > 0 bounds its
    //  eight children of level l - 1, nodes [8i, 8i + 8). Boxes are tight
    //  (the samples' own float extremes), so a far query prunes as well as a
    //  KD-tree does, and the tree needs no pointers: its shape is arithmetic.
    int box_levels;                            //  levels; the last holds the root alone
    size_t box_count[FF__GRID_BOX_LEVELS_MAX]; //  nodes per level
    float *boxes[FF__GRID_BOX_LEVELS_MAX];     //  6 floats a node: lo xyz, hi xyz

    double separation;  //  estimated point separation
    float lo[3], hi[3]; //  bounds of the points
    char id[FF_TERRAIN_ID_HEX];
};

//  The cell coordinate of x along axis a, clamped into the grid. Monotonic in
//  x, which is what makes box searches exact.
static inline int
ff__grid_axis_cell (const ff_grid_t *self, int a, double x)
{
    double f = (x - self->origin[a]) * self->inv_cell;
    if (!(f >= 0))
        return 0;
    if (f >= self->dims[a])
        return self->dims[a] - 1;
    return (int) f; //  truncation is floor here, and far cheaper than floor ()
}

//  Spread the low 21 bits of v so that two zero bits follow each.
static inline uint64_t
ff__morton_spread (uint64_t v)
{
    v &= 0x1fffff;
    v = (v | v << 32) & 0x1f00000000ffffULL;
    v = (v | v << 16) & 0x1f0000ff0000ffULL;
    v = (v | v << 8) & 0x100f00f00f00f00fULL;
    v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
    v = (v | v << 2) & 0x1249249249249249ULL;
    return v;
}

static inline uint64_t
ff__morton_key (int ix, int iy, int iz)
{
    return ff__morton_spread ((uint64_t) ix) | ff__morton_spread ((uint64_t) iy) << 1
           | ff__morton_spread ((uint64_t) iz) << 2;
}

static inline int
ff__morton_compact (uint64_t v)
{
    v &= 0x1249249249249249ULL;
    v = (v | v >> 2) & 0x10c30c30c30c30c3ULL;
    v = (v | v >> 4) & 0x100f00f00f00f00fULL;
    v = (v | v >> 8) & 0x1f0000ff0000ffULL;
    v = (v | v >> 16) & 0x1f00000000ffffULL;
    v = (v | v >> 32) & 0x1fffffULL;
    return (int) v;
}

static inline uint64_t
ff__grid_hash (uint64_t key)
{
    return (key * 0x9E3779B97F4A7C15ULL) >> 17;
}

//  The cell number (into cell_start) of an occupied cell, or -1.
static inline int64_t
ff__grid_find_cell (const ff_grid_t *self, uint64_t key)
{
    uint64_t at = ff__grid_hash (key) & self->slot_mask;
    for (;;) {
        uint32_t entry = self->slots[at];
        if (entry == 0)
            return -1;
        if (self->cell_key[entry - 1] == key)
            return (int64_t) entry - 1;
        at = (at + 1) & self->slot_mask;
    }
}

//  Nearest neighbour of sample slot `slot` among the others (used for the
//  separation estimate at build). Returns the squared distance, or -1 when
//  the grid holds one sample.
double ff__grid_nearest_other (const ff_grid_t *self, uint32_t slot);

#endif
