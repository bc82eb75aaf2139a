/*  ff_query.c - the grid's queries: nearest sample, next foothold, normal.

    One search serves them all: the sample nearest a target point, optionally
    restricted to a ball (within reach of the foot) and to normals within an
    angle of a reference (no stepping onto the underside of a sheet). It is
    exact: equal to a scan of every sample, ties to the lower index.

    It runs in two phases. The box phase scans the cells overlapping a box
    around the target, widening the box until the best sample found is nearer
    than the box's half-width, so no unscanned sample can beat it; this is
    what nearly every foot-placement query needs. When the box would cover
    too many cells (a query far from every sample, or an enormous reach), the
    octree phase takes over: Morton order makes every aligned block of cells
    a contiguous run of the cell table, so the cells form an implicit octree
    that a depth-first branch-and-bound search descends, nearest child first.
*/
#include "ff_grid_internal.h"

#include <float.h>
#include <stdlib.h>
#include <string.h>

//  The box phase hands over to the box hierarchy past this many cells.
#define S_BOX_CELL_LIMIT 343

typedef struct
{
    const ff_grid_t *grid;
    double p[3];  //  the target: the answer is the eligible sample nearest it
    bool in_ball; //  restrict to samples within sqrt(reach2) of from
    double from[3];
    double reach2;
    bool facing; //  restrict to normals with dot (normal, n) >= cos_min
    double n[3];
    double cos_min;
    int64_t exclude; //  a slot to skip (a sample's own), or -1
    double pad;      //  how far a sample may sit outside its cell's box by rounding
    double best_d2;
    int64_t best_slot;
    uint32_t best_index;
} s_search_t;

static void
s_search_init (s_search_t *self, const ff_grid_t *grid, ff_vec3 target)
{
    self->in_ball = false;
    self->facing = false;
    self->grid = grid;
    self->p[0] = target.x, self->p[1] = target.y, self->p[2] = target.z;
    self->exclude = -1;
    self->best_d2 = INFINITY;
    self->best_slot = -1;
    self->best_index = UINT32_MAX;
    self->pad = grid->pad;
}

static inline void
s_consider (s_search_t *self, uint32_t slot)
{
    const ff_grid_t *grid = self->grid;
    const float *q = grid->xyz + 3 * (size_t) slot;
    double dx = q[0] - self->p[0], dy = q[1] - self->p[1], dz = q[2] - self->p[2];
    double d2 = dx * dx + dy * dy + dz * dz;
    if (d2 > self->best_d2)
        return;
    uint32_t index = grid->index[slot];
    if (d2 == self->best_d2 && index >= self->best_index)
        return;
    if ((int64_t) slot == self->exclude)
        return;
    if (self->in_ball) {
        double fx = q[0] - self->from[0], fy = q[1] - self->from[1], fz = q[2] - self->from[2];
        if (fx * fx + fy * fy + fz * fz > self->reach2)
            return;
    }
    if (self->facing) {
        const float *m = grid->nrm + 3 * (size_t) slot;
        if (m[0] * self->n[0] + m[1] * self->n[1] + m[2] * self->n[2] < self->cos_min)
            return;
    }
    self->best_d2 = d2;
    self->best_slot = slot;
    self->best_index = index;
}

static inline void
s_scan_cell (s_search_t *self, size_t cell)
{
    const ff_grid_t *grid = self->grid;
    uint32_t end = grid->cell_start[cell + 1];
    for (uint32_t slot = grid->cell_start[cell]; slot < end; slot++)
        s_consider (self, slot);
}

//  Squared distance from point x to the octree node c of `span` cells per
//  axis (span 1: the cell c), grown by the rounding pad.
static inline double
s_box_d2 (const s_search_t *self, const int c[3], double span, const double x[3])
{
    const ff_grid_t *grid = self->grid;
    double d2 = 0;
    for (int a = 0; a < 3; a++) {
        double lo = grid->origin[a] + c[a] * span * grid->cell - self->pad;
        double hi = grid->origin[a] + (c[a] + 1) * span * grid->cell + self->pad;
        double d = x[a] < lo ? lo - x[a] : x[a] > hi ? x[a] - hi : 0;
        d2 += d * d;
    }
    return d2;
}

//  Squared distance from x to where cell `cell` (at cell coordinates c) has
//  its samples: the quantised box, rounded outwards, grown by the pad.
static inline double
s_cell_samples_d2 (const s_search_t *self, size_t cell, const int c[3], const double x[3])
{
    const ff_grid_t *grid = self->grid;
    const uint8_t *box = grid->cell_box + 6 * cell;
    double step = grid->cell * (1.0 / 255);
    double d2 = 0;
    for (int a = 0; a < 3; a++) {
        double corner = grid->origin[a] + c[a] * grid->cell;
        double lo = corner + box[a] * step - self->pad;
        double hi = corner + box[3 + a] * step + self->pad;
        double d = x[a] < lo ? lo - x[a] : x[a] > hi ? x[a] - hi : 0;
        d2 += d * d;
    }
    return d2;
}

//  Scan a cell found occupied at coordinates c, unless its samples' own box
//  shows that none can beat the best or be in the ball.
static inline void
s_scan_cell_at (s_search_t *self, size_t cell, const int c[3])
{
    if (s_cell_samples_d2 (self, cell, c, self->p) > self->best_d2)
        return;
    if (self->in_ball && s_cell_samples_d2 (self, cell, c, self->from) > self->reach2)
        return;
    s_scan_cell (self, cell);
}

//  Can a box of cells hold an eligible sample better than the best so far?
static inline bool
s_box_worth (const s_search_t *self, const int c[3], double span)
{
    if (s_box_d2 (self, c, span, self->p) > self->best_d2)
        return false;
    if (self->in_ball && s_box_d2 (self, c, span, self->from) > self->reach2)
        return false;
    return true;
}

//  -------------------------------------------------------------------------
//  Box-hierarchy phase

//  Squared distance from x to a float box; 0 inside. Exact as a bound: for a
//  sample inside the box every rounded difference is at least the box's.
static inline double
s_node_d2 (const float *box, const double x[3])
{
    double d2 = 0;
    for (int a = 0; a < 3; a++) {
        double d = x[a] < box[a] ? box[a] - x[a] : x[a] > box[3 + a] ? x[a] - box[3 + a] : 0;
        d2 += d * d;
    }
    return d2;
}

typedef struct
{
    double d2;
    size_t node;
} s_child_t;

static void
s_descend (s_search_t *self, int level, size_t node)
{
    const ff_grid_t *grid = self->grid;
    size_t first = node * FF__GRID_FANOUT, last = first + FF__GRID_FANOUT;
    if (level == 0) {
        if (last > grid->cell_count)
            last = grid->cell_count;
        for (size_t cell = first; cell < last; cell++) {
            uint64_t key = grid->cell_key[cell];
            int cc[3] = {ff__morton_compact (key), ff__morton_compact (key >> 1),
                         ff__morton_compact (key >> 2)};
            s_scan_cell_at (self, cell, cc);
        }
        return;
    }
    const float *boxes = grid->boxes[level - 1];
    if (last > grid->box_count[level - 1])
        last = grid->box_count[level - 1];
    s_child_t children[FF__GRID_FANOUT];
    int count = 0;
    for (size_t child = first; child < last; child++) {
        const float *box = boxes + 6 * child;
        double d2 = s_node_d2 (box, self->p);
        if (d2 > self->best_d2 || (self->in_ball && s_node_d2 (box, self->from) > self->reach2))
            continue;
        //  nearest first, so the best answer so far prunes the rest early
        int at = count++;
        while (at > 0 && children[at - 1].d2 > d2) {
            children[at] = children[at - 1];
            at--;
        }
        children[at] = (s_child_t){d2, child};
    }
    for (int k = 0; k < count; k++)
        if (children[k].d2 <= self->best_d2)
            s_descend (self, level - 1, children[k].node);
}

static void
s_search_boxes (s_search_t *self)
{
    const ff_grid_t *grid = self->grid;
    int top = grid->box_levels - 1;
    const float *root = grid->boxes[top];
    if (self->in_ball && s_node_d2 (root, self->from) > self->reach2)
        return;
    s_descend (self, top + 1, 0);
}

//  -------------------------------------------------------------------------
//  Box phase

//  The near path, which nearly every foot placement takes: the target's own
//  cell, then those of its 26 neighbours that lie nearer than the best found
//  so far. Returns true when that settles the answer: the best is nearer
//  than the boundary of the block of 27 cells (where cells lie beyond it), so
//  nothing outside can beat it. Otherwise centre is the block's middle cell
//  and the general path goes on from there.
static bool
s_search_near (s_search_t *self, int centre[3])
{
    const ff_grid_t *grid = self->grid;
    int c[3];
    double gap2[3][3]; //  squared gap to the cell before, at, after the target's, per axis
    double margin2 = INFINITY;
    uint64_t spread[3][3];
    //  Morton keys step by one along an axis with "dilated" arithmetic: the
    //  other axes' bits are set (or cleared) so the carry passes over them.
    static const uint64_t mask[3] = {0x1249249249249249ULL, 0x2492492492492492ULL,
                                     0x4924924924924924ULL};
    int octant = 0;
    for (int a = 0; a < 3; a++) {
        double x = self->p[a];
        c[a] = ff__grid_axis_cell (grid, a, x);
        for (int d = 0; d < 3; d++) {
            int at = c[a] + d - 1;
            if (at < 0 || at >= grid->dims[a]) {
                gap2[a][d] = INFINITY; //  no cells there at all
                continue;
            }
            double lo = grid->origin[a] + at * grid->cell - self->pad;
            double hi = grid->origin[a] + (at + 1) * grid->cell + self->pad;
            double gap = x < lo ? lo - x : x > hi ? x - hi : 0;
            gap2[a][d] = gap * gap;
        }
        if (gap2[a][2] < gap2[a][0])
            octant |= 1 << a;
        //  how far the block of 27 reaches on each side, where cells lie beyond it
        double corner = grid->origin[a] + c[a] * grid->cell;
        double below = c[a] >= 2 ? x - (corner - grid->cell) - self->pad : INFINITY;
        double above =
            c[a] + 2 < grid->dims[a] ? corner + 2 * grid->cell - x - self->pad : INFINITY;
        double reach = below < above ? below : above;
        reach = reach > 0 ? reach : 0;
        margin2 = reach * reach < margin2 ? reach * reach : margin2;
        uint64_t own = ff__morton_spread ((uint64_t) c[a]) << a;
        spread[a][1] = own;
        spread[a][0] = ((own & mask[a]) - 1) & mask[a];
        spread[a][2] = ((own | ~mask[a]) + 1) & mask[a];
    }
    memcpy (centre, c, sizeof c);
    int64_t own = ff__grid_find_cell (grid, spread[0][1] | spread[1][1] | spread[2][1]);
    if (own >= 0 && gap2[0][1] + gap2[1][1] + gap2[2][1] <= self->best_d2)
        s_scan_cell_at (self, (size_t) own, c);
    //  The neighbours on the target's nearer side of every axis come first
    //  (faces, edges, the corner), then the rest: the nearer ones tighten the
    //  bound so that the farther ones fail its test without a lookup.
    static const unsigned char order[8][26][3] = {
        {{1, 1, 0}, {1, 0, 1}, {0, 1, 1}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {0, 0, 0},
         {2, 1, 1}, {1, 2, 1}, {1, 1, 2}, {2, 1, 0}, {1, 2, 0}, {2, 0, 1}, {0, 2, 1},
         {2, 2, 1}, {1, 0, 2}, {0, 1, 2}, {2, 1, 2}, {1, 2, 2}, {2, 0, 0}, {0, 2, 0},
         {2, 2, 0}, {0, 0, 2}, {2, 0, 2}, {0, 2, 2}, {2, 2, 2}},
        {{1, 1, 0}, {1, 0, 1}, {2, 1, 1}, {1, 0, 0}, {2, 1, 0}, {2, 0, 1}, {2, 0, 0},
         {0, 1, 1}, {1, 2, 1}, {1, 1, 2}, {0, 1, 0}, {1, 2, 0}, {0, 0, 1}, {0, 2, 1},
         {2, 2, 1}, {1, 0, 2}, {0, 1, 2}, {2, 1, 2}, {1, 2, 2}, {0, 0, 0}, {0, 2, 0},
         {2, 2, 0}, {0, 0, 2}, {2, 0, 2}, {0, 2, 2}, {2, 2, 2}},
        {{1, 1, 0}, {0, 1, 1}, {1, 2, 1}, {0, 1, 0}, {1, 2, 0}, {0, 2, 1}, {0, 2, 0},
         {1, 0, 1}, {2, 1, 1}, {1, 1, 2}, {1, 0, 0}, {2, 1, 0}, {0, 0, 1}, {2, 0, 1},
         {2, 2, 1}, {1, 0, 2}, {0, 1, 2}, {2, 1, 2}, {1, 2, 2}, {0, 0, 0}, {2, 0, 0},
         {2, 2, 0}, {0, 0, 2}, {2, 0, 2}, {0, 2, 2}, {2, 2, 2}},
        {{1, 1, 0}, {2, 1, 1}, {1, 2, 1}, {2, 1, 0}, {1, 2, 0}, {2, 2, 1}, {2, 2, 0},
         {1, 0, 1}, {0, 1, 1}, {1, 1, 2}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {2, 0, 1},
         {0, 2, 1}, {1, 0, 2}, {0, 1, 2}, {2, 1, 2}, {1, 2, 2}, {0, 0, 0}, {2, 0, 0},
         {0, 2, 0}, {0, 0, 2}, {2, 0, 2}, {0, 2, 2}, {2, 2, 2}},
        {{1, 0, 1}, {0, 1, 1}, {1, 1, 2}, {0, 0, 1}, {1, 0, 2}, {0, 1, 2}, {0, 0, 2},
         {1, 1, 0}, {2, 1, 1}, {1, 2, 1}, {1, 0, 0}, {0, 1, 0}, {2, 1, 0}, {1, 2, 0},
         {2, 0, 1}, {0, 2, 1}, {2, 2, 1}, {2, 1, 2}, {1, 2, 2}, {0, 0, 0}, {2, 0, 0},
         {0, 2, 0}, {2, 2, 0}, {2, 0, 2}, {0, 2, 2}, {2, 2, 2}},
        {{1, 0, 1}, {2, 1, 1}, {1, 1, 2}, {2, 0, 1}, {1, 0, 2}, {2, 1, 2}, {2, 0, 2},
         {1, 1, 0}, {0, 1, 1}, {1, 2, 1}, {1, 0, 0}, {0, 1, 0}, {2, 1, 0}, {1, 2, 0},
         {0, 0, 1}, {0, 2, 1}, {2, 2, 1}, {0, 1, 2}, {1, 2, 2}, {0, 0, 0}, {2, 0, 0},
         {0, 2, 0}, {2, 2, 0}, {0, 0, 2}, {0, 2, 2}, {2, 2, 2}},
        {{0, 1, 1}, {1, 2, 1}, {1, 1, 2}, {0, 2, 1}, {0, 1, 2}, {1, 2, 2}, {0, 2, 2},
         {1, 1, 0}, {1, 0, 1}, {2, 1, 1}, {1, 0, 0}, {0, 1, 0}, {2, 1, 0}, {1, 2, 0},
         {0, 0, 1}, {2, 0, 1}, {2, 2, 1}, {1, 0, 2}, {2, 1, 2}, {0, 0, 0}, {2, 0, 0},
         {0, 2, 0}, {2, 2, 0}, {0, 0, 2}, {2, 0, 2}, {2, 2, 2}},
        {{2, 1, 1}, {1, 2, 1}, {1, 1, 2}, {2, 2, 1}, {2, 1, 2}, {1, 2, 2}, {2, 2, 2},
         {1, 1, 0}, {1, 0, 1}, {0, 1, 1}, {1, 0, 0}, {0, 1, 0}, {2, 1, 0}, {1, 2, 0},
         {0, 0, 1}, {2, 0, 1}, {0, 2, 1}, {1, 0, 2}, {0, 1, 2}, {0, 0, 0}, {2, 0, 0},
         {0, 2, 0}, {2, 2, 0}, {0, 0, 2}, {2, 0, 2}, {0, 2, 2}},
    };
    for (int k = 0; k < 26; k++) {
        const unsigned char *o = order[octant][k];
        double d2 = gap2[0][o[0]] + gap2[1][o[1]] + gap2[2][o[2]];
        if (!(d2 <= self->best_d2))
            continue; //  beyond the best, or off the grid (infinite)
        int n[3] = {c[0] + o[0] - 1, c[1] + o[1] - 1, c[2] + o[2] - 1};
        if (self->in_ball && s_box_d2 (self, n, 1, self->from) > self->reach2)
            continue;
        int64_t cell =
            ff__grid_find_cell (grid, spread[0][o[0]] | spread[1][o[1]] | spread[2][o[2]]);
        if (cell >= 0)
            s_scan_cell_at (self, (size_t) cell, n);
    }
    return self->best_slot >= 0 && self->best_d2 <= margin2 * (1 - 1e-9);
}

static void
s_search (s_search_t *self)
{
    const ff_grid_t *grid = self->grid;
    int centre[3];
    if (s_search_near (self, centre))
        return;
    //  Cells outside the ball's box can hold nothing eligible.
    int limit_lo[3] = {0, 0, 0};
    int limit_hi[3] = {grid->dims[0] - 1, grid->dims[1] - 1, grid->dims[2] - 1};
    if (self->in_ball) {
        double reach = sqrt (self->reach2) + self->pad;
        for (int a = 0; a < 3; a++) {
            limit_lo[a] = ff__grid_axis_cell (grid, a, self->from[a] - reach);
            limit_hi[a] = ff__grid_axis_cell (grid, a, self->from[a] + reach);
        }
    }
    int prev_lo[3] = {1, 1, 1}, prev_hi[3] = {0, 0, 0}; //  an empty box
    double r = 0.5 * grid->cell;
    {
        //  The near path scanned the 27 cells about the target (the parts
        //  within reach of the ball): go on from the best it found.
        if (self->best_slot < 0) {
            s_search_boxes (self);
            return;
        }
        for (int a = 0; a < 3; a++) {
            prev_lo[a] = centre[a] - 1;
            prev_hi[a] = centre[a] + 1;
        }
        r = sqrt (self->best_d2) * (1 + 1e-6);
    }
    for (;;) {
        int lo[3], hi[3];
        double cells = 1;
        bool covers_limit = true, meets_limit = true;
        double half = r * (1 + 1e-9) + self->pad;
        for (int a = 0; a < 3; a++) {
            lo[a] = ff__grid_axis_cell (grid, a, self->p[a] - half);
            hi[a] = ff__grid_axis_cell (grid, a, self->p[a] + half);
            if (lo[a] < limit_lo[a])
                lo[a] = limit_lo[a];
            if (hi[a] > limit_hi[a])
                hi[a] = limit_hi[a];
            meets_limit = meets_limit && lo[a] <= hi[a];
            cells *= hi[a] - lo[a] + 1;
            covers_limit = covers_limit && lo[a] == limit_lo[a] && hi[a] == limit_hi[a];
        }
        if (meets_limit && cells > S_BOX_CELL_LIMIT) {
            s_search_boxes (self);
            return;
        }
        int c[3];
        if (meets_limit)
            for (c[2] = lo[2]; c[2] <= hi[2]; c[2]++)
                for (c[1] = lo[1]; c[1] <= hi[1]; c[1]++)
                    for (c[0] = lo[0]; c[0] <= hi[0]; c[0]++) {
                        bool seen = c[0] >= prev_lo[0] && c[0] <= prev_hi[0] && c[1] >= prev_lo[1]
                                    && c[1] <= prev_hi[1] && c[2] >= prev_lo[2]
                                    && c[2] <= prev_hi[2];
                        if (seen || !s_box_worth (self, c, 1))
                            continue;
                        int64_t cell = ff__grid_find_cell (grid, ff__morton_key (c[0], c[1], c[2]));
                        if (cell >= 0)
                            s_scan_cell_at (self, (size_t) cell, c);
                    }
        if ((meets_limit && covers_limit) || self->best_d2 <= r * r * (1 - 1e-9))
            return;
        if (meets_limit && self->best_slot < 0) {
            //  Nothing eligible near the target: widening shell by shell is
            //  how a naive grid loses; the box hierarchy finds it at once.
            s_search_boxes (self);
            return;
        }
        if (meets_limit) {
            memcpy (prev_lo, lo, sizeof lo);
            memcpy (prev_hi, hi, sizeof hi);
        }
        if (self->best_slot >= 0 && sqrt (self->best_d2) > r)
            r = sqrt (self->best_d2) * (1 + 1e-6);
        else
            r *= 2;
    }
}

static void
s_fill_hit (const ff_grid_t *grid, uint32_t slot, ff_hit_t *hit)
{
    const float *q = grid->xyz + 3 * (size_t) slot;
    const float *m = grid->nrm + 3 * (size_t) slot;
    hit->index = grid->index[slot];
    hit->slot = slot;
    hit->point = ff_v3 (q[0], q[1], q[2]);
    hit->normal = ff_v3 (m[0], m[1], m[2]);
}

double
ff__grid_nearest_other (const ff_grid_t *self, uint32_t slot)
{
    const float *q = self->xyz + 3 * (size_t) slot;
    s_search_t search;
    s_search_init (&search, self, ff_v3 (q[0], q[1], q[2]));
    search.exclude = slot;
    s_search (&search);
    return search.best_slot >= 0 ? search.best_d2 : -1;
}

//  -------------------------------------------------------------------------
//  The queries

static int
s_check_point (ff_vec3 p, const char *what, ff_err_t *err)
{
    if (!ff_v3_is_finite (p))
        return ff_err_set (err, FF_EINVAL, "%s (%g %g %g) is not finite", what, p.x, p.y, p.z);
    if (fabs (p.x) > FF_QUERY_COORD_LIMIT || fabs (p.y) > FF_QUERY_COORD_LIMIT
        || fabs (p.z) > FF_QUERY_COORD_LIMIT)
        return ff_err_set (err, FF_EINVAL, "%s (%g %g %g) is beyond the query limit of +/-%g", what,
                           p.x, p.y, p.z, FF_QUERY_COORD_LIMIT);
    return 0;
}

int
ff_grid_snap (const ff_grid_t *self, ff_vec3 p, ff_hit_t *hit, ff_err_t *err)
{
    if (s_check_point (p, "p", err))
        return -1;
    s_search_t search;
    s_search_init (&search, self, p);
    s_search (&search);
    if (search.best_slot < 0)
        return ff_err_set (err, FF_EINTERNAL, "snap found no sample in a non-empty grid");
    s_fill_hit (self, (uint32_t) search.best_slot, hit);
    return 0;
}

int
ff_grid_next_ideal (const ff_hit_t *start, ff_vec3 dir, double length, ff_vec3 *ideal,
                    ff_err_t *err)
{
    double dir_length = ff_v3_len (dir);
    if (!(dir_length > 0))
        return ff_err_set (err, FF_EINVAL, "dir has zero length");
    ff_vec3 n = ff_v3_normalize (start->normal);
    ff_vec3 tangent = ff_v3_reject (ff_v3_scale (dir, 1.0 / dir_length), n);
    double tangent_length = ff_v3_len (tangent);
    if (!(tangent_length > 1e-9))
        return ff_err_set (err, FF_EINVAL,
                           "dir (%g %g %g) is parallel to the surface normal at "
                           "sample %u: there is no direction along the surface to step in",
                           dir.x, dir.y, dir.z, start->index);
    *ideal = ff_v3_madd (start->point, tangent, length / tangent_length);
    return 0;
}

int
ff_grid_next_from (const ff_grid_t *self, const ff_hit_t *start, ff_vec3 dir, double length,
                   const ff_next_options_t *options, ff_hit_t *hit, ff_err_t *err)
{
    if (s_check_point (dir, "dir", err))
        return -1;
    if (!(isfinite (length) && length > 0 && length <= FF_QUERY_COORD_LIMIT))
        return ff_err_set (err, FF_EINVAL, "length must be positive and finite (got %g)", length);
    double reach = FF_NEXT_DEFAULT_REACH_FACTOR * length;
    double max_angle = FF_NEXT_DEFAULT_MAX_ANGLE;
    if (options && !isnan (options->reach))
        reach = options->reach;
    if (options && !isnan (options->max_angle))
        max_angle = options->max_angle;
    if (!(isfinite (reach) && reach > 0 && reach <= FF_QUERY_COORD_LIMIT))
        return ff_err_set (err, FF_EINVAL, "reach must be positive and finite (got %g)", reach);
    if (!(max_angle >= 0 && max_angle <= 180))
        return ff_err_set (err, FF_EINVAL, "max_angle must be between 0 and 180 degrees (got %g)",
                           max_angle);
    ff_vec3 ideal;
    if (ff_grid_next_ideal (start, dir, length, &ideal, err))
        return -1;
    ff_next_options_t resolved = {reach, max_angle};
    return ff_grid_foothold_near (self, start, ideal, &resolved, hit, err);
}

int
ff_grid_foothold_near (const ff_grid_t *self, const ff_hit_t *start, ff_vec3 ideal,
                       const ff_next_options_t *options, ff_hit_t *hit, ff_err_t *err)
{
    double reach = options ? options->reach : NAN;
    double max_angle =
        options && !isnan (options->max_angle) ? options->max_angle : FF_NEXT_DEFAULT_MAX_ANGLE;
    if (s_check_point (ideal, "ideal", err) || s_check_point (start->point, "from", err))
        return -1;
    if (!(isfinite (reach) && reach > 0 && reach <= FF_QUERY_COORD_LIMIT))
        return ff_err_set (err, FF_EINVAL, "reach must be positive and finite (got %g)", reach);
    if (!(max_angle >= 0 && max_angle <= 180))
        return ff_err_set (err, FF_EINVAL, "max_angle must be between 0 and 180 degrees (got %g)",
                           max_angle);
    s_search_t search;
    s_search_init (&search, self, ideal);
    search.in_ball = true;
    search.from[0] = start->point.x, search.from[1] = start->point.y;
    search.from[2] = start->point.z;
    search.reach2 = reach * reach;
    if (max_angle < 180) {
        search.facing = true;
        search.n[0] = start->normal.x, search.n[1] = start->normal.y, search.n[2] = start->normal.z;
        search.cos_min = cos (max_angle * FF_DEG);
    }
    s_search (&search);
    if (search.best_slot < 0)
        return ff_err_set (err, FF_ENOFOOTHOLD, "no foothold within reach %g of (%g %g %g)", reach,
                           start->point.x, start->point.y, start->point.z);
    s_fill_hit (self, (uint32_t) search.best_slot, hit);
    return 0;
}

int
ff_grid_next (const ff_grid_t *self, ff_vec3 from, ff_vec3 dir, double length,
              const ff_next_options_t *options, ff_hit_t *hit, ff_err_t *err)
{
    if (s_check_point (from, "from", err))
        return -1;
    ff_hit_t start;
    if (ff_grid_snap (self, from, &start, err))
        return -1;
    start.point = from; //  the step starts where the foot is, its normal the nearest sample's
    return ff_grid_next_from (self, &start, dir, length, options, hit, err);
}

int
ff_grid_normal (const ff_grid_t *self, ff_vec3 p, ff_hit_t *hit, ff_err_t *err)
{
    if (ff_grid_snap (self, p, hit, err))
        return -1;
    double h = 2 * self->separation;
    if (!(h > 0))
        h = self->cell;
    ff_vec3 centre = hit->point, own = hit->normal;
    double reach = h + 1e-9 * h;
    int lo[3], hi[3];
    double c[3] = {centre.x, centre.y, centre.z};
    for (int a = 0; a < 3; a++) {
        lo[a] = ff__grid_axis_cell (self, a, c[a] - reach);
        hi[a] = ff__grid_axis_cell (self, a, c[a] + reach);
    }
    ff_vec3 sum = ff_v3 (0, 0, 0);
    int cc[3];
    for (cc[2] = lo[2]; cc[2] <= hi[2]; cc[2]++)
        for (cc[1] = lo[1]; cc[1] <= hi[1]; cc[1]++)
            for (cc[0] = lo[0]; cc[0] <= hi[0]; cc[0]++) {
                int64_t cell = ff__grid_find_cell (self, ff__morton_key (cc[0], cc[1], cc[2]));
                if (cell < 0)
                    continue;
                for (uint32_t slot = self->cell_start[cell]; slot < self->cell_start[cell + 1];
                     slot++) {
                    const float *q = self->xyz + 3 * (size_t) slot;
                    const float *m = self->nrm + 3 * (size_t) slot;
                    ff_vec3 normal = ff_v3 (m[0], m[1], m[2]);
                    double d2 = ff_v3_dist2 (ff_v3 (q[0], q[1], q[2]), centre);
                    if (d2 >= h * h || ff_v3_dot (normal, own) <= 0)
                        continue;
                    double w = 1 - d2 / (h * h);
                    sum = ff_v3_madd (sum, normal, w * w);
                }
            }
    ff_vec3 blended = ff_v3_normalize (sum);
    if (ff_v3_len2 (blended) > 0.5)
        hit->normal = blended;
    return 0;
}

//  -------------------------------------------------------------------------
//  Box visits

typedef struct
{
    const ff_grid_t *grid;
    double lo[3], hi[3];
    ff_grid_visit_fn *visit;
    ff_grid_cells_fn *visit_cells; //  when set, whole cells go to it instead
    void *arg;
    size_t visited;
    bool stopped;
} s_visit_t;

static void
s_visit_cell (s_visit_t *self, size_t cell)
{
    const ff_grid_t *grid = self->grid;
    if (self->visit_cells) {
        uint32_t start = grid->cell_start[cell], count = grid->cell_start[cell + 1] - start;
        uint64_t key = grid->cell_key[cell];
        int c[3] = {ff__morton_compact (key), ff__morton_compact (key >> 1),
                    ff__morton_compact (key >> 2)};
        const uint8_t *q = grid->cell_box + 6 * cell;
        double step = grid->cell * (1.0 / 255);
        float box[6];
        for (int a = 0; a < 3; a++) {
            double corner = grid->origin[a] + c[a] * grid->cell;
            box[a] = (float) (corner + q[a] * step - grid->pad - grid->cell * 1e-6);
            box[3 + a] = (float) (corner + q[3 + a] * step + grid->pad + grid->cell * 1e-6);
        }
        if (self->visit_cells (self->arg, box, grid->xyz + 3 * (size_t) start,
                               grid->nrm + 3 * (size_t) start, grid->index + start, count))
            self->stopped = true;
        self->visited += count;
        return;
    }
    for (uint32_t slot = grid->cell_start[cell];
         slot < grid->cell_start[cell + 1] && !self->stopped; slot++) {
        const float *q = grid->xyz + 3 * (size_t) slot;
        if (q[0] < self->lo[0] || q[0] > self->hi[0] || q[1] < self->lo[1] || q[1] > self->hi[1]
            || q[2] < self->lo[2] || q[2] > self->hi[2])
            continue;
        ff_hit_t sample;
        s_fill_hit (grid, slot, &sample);
        self->visited++;
        if (self->visit (self->arg, &sample))
            self->stopped = true;
    }
}

static void
s_visit_node (s_visit_t *self, int level, size_t node)
{
    const ff_grid_t *grid = self->grid;
    size_t first = node * FF__GRID_FANOUT, last = first + FF__GRID_FANOUT;
    if (level == 0) {
        if (last > grid->cell_count)
            last = grid->cell_count;
        for (size_t cell = first; cell < last && !self->stopped; cell++)
            s_visit_cell (self, cell);
        return;
    }
    const float *boxes = grid->boxes[level - 1];
    if (last > grid->box_count[level - 1])
        last = grid->box_count[level - 1];
    for (size_t child = first; child < last && !self->stopped; child++) {
        const float *box = boxes + 6 * child;
        bool apart = false;
        for (int a = 0; a < 3; a++)
            apart = apart || box[3 + a] < self->lo[a] || box[a] > self->hi[a];
        if (!apart)
            s_visit_node (self, level - 1, child);
    }
}

static size_t
s_visit_box (s_visit_t visitor, ff_vec3 lo, ff_vec3 hi)
{
    const ff_grid_t *self = visitor.grid;
    visitor.lo[0] = lo.x, visitor.lo[1] = lo.y, visitor.lo[2] = lo.z;
    visitor.hi[0] = hi.x, visitor.hi[1] = hi.y, visitor.hi[2] = hi.z;
    if (!ff_v3_is_finite (lo) || !ff_v3_is_finite (hi))
        return 0;
    int clo[3], chi[3];
    double cells = 1;
    for (int a = 0; a < 3; a++) {
        if (visitor.lo[a] > visitor.hi[a])
            return 0;
        clo[a] = ff__grid_axis_cell (self, a, visitor.lo[a] - self->cell * 1e-6);
        chi[a] = ff__grid_axis_cell (self, a, visitor.hi[a] + self->cell * 1e-6);
        cells *= chi[a] - clo[a] + 1;
    }
    if (cells > 4096) {
        s_visit_node (&visitor, self->box_levels, 0);
        return visitor.visited;
    }
    int c[3];
    for (c[2] = clo[2]; c[2] <= chi[2] && !visitor.stopped; c[2]++)
        for (c[1] = clo[1]; c[1] <= chi[1] && !visitor.stopped; c[1]++)
            for (c[0] = clo[0]; c[0] <= chi[0] && !visitor.stopped; c[0]++) {
                int64_t cell = ff__grid_find_cell (self, ff__morton_key (c[0], c[1], c[2]));
                if (cell >= 0)
                    s_visit_cell (&visitor, (size_t) cell);
            }
    return visitor.visited;
}

size_t
ff_grid_visit_box (const ff_grid_t *self, ff_vec3 lo, ff_vec3 hi, ff_grid_visit_fn *visit,
                   void *arg)
{
    s_visit_t visitor = {.grid = self, .visit = visit, .arg = arg};
    return s_visit_box (visitor, lo, hi);
}

void
ff_grid_visit_cells (const ff_grid_t *self, ff_vec3 lo, ff_vec3 hi, ff_grid_cells_fn *visit,
                     void *arg)
{
    s_visit_t visitor = {.grid = self, .visit_cells = visit, .arg = arg};
    s_visit_box (visitor, lo, hi);
}
