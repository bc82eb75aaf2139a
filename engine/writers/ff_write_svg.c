/*  ff_write_svg.c - the walk drawn for a look without Maya.

    Two panels side by side: from above (looking down the rig's up) and from
    the side (the horizontal is the body's overall travel, projected off the
    up, falling back to the rig's forward; the vertical is up). Each shows
    the terrain's samples as dots coloured by height along up, each foot's
    starting stance as a hollow square, and the body's path as a dashed
    polyline. The steps are drawn as each style makes them:
    - thesis: every landing a filled circle in its foot's colour, every
      swing the quadratic curve through its start, mid and end (control
      point 2 mid - (start + end) / 2);
    - natural: every swing the polyline of its foot's linear playback from
      its lift to its landing (the keys between, which every format plays
      linearly), and every landing its sole's outline, filled in its foot's
      colour: the rectangle heel to toe by the sole's width about the key
      point, posed as the foot stands flat after that landing (the rig's
      rest frame, up and forward, turned by the key's Euler XYZ rotation).
    Below: a legend naming every foot, the height ramp, and the walk's
    warnings.

    The drawing is fitted to the walk, not to the terrain: the bounds of
    every key and step, padded, then widened to the panel's shape, so a
    0.3 m hexapod and a 50 m hill both fill their panels. Terrain samples
    are clipped to that region and decimated to at most FF_SVG_MAX_SAMPLES,
    each drawn once per panel: at most 2 x FF_SVG_MAX_SAMPLES dots. Which
    samples are kept is a pseudo-random choice seeded by each sample's index
    in the terrain, so it is the same every time and, unlike every k-th in
    grid order, leaves no stripes. Coordinates are rounded to 0.1 px and the
    dots of one colour share one path, so the file stays small. The file is
    self-contained: no scripts, no external references.
*/
#include "ff_writers.h"
#include "ff_rotation.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define FF_SVG_MAX_SAMPLES 10000

#define S_WIDTH 1200
#define S_PANEL_Y 72
#define S_PANEL_W 564
#define S_PANEL_H 520
#define S_INSET 10
#define S_LEGEND_Y (S_PANEL_Y + S_PANEL_H + 34)
#define S_LEGEND_COLUMNS 6
#define S_LEGEND_COLUMN_W 188
#define S_MAX_WARNING_LINES 8
#define S_RAMP 11

static const char *s_foot_colours[10] = {"#4e79a7", "#f28e2b", "#e15759", "#76b7b2", "#59a14f",
                                         "#edc948", "#b07aa1", "#ff9da7", "#9c755f", "#bab0ac"};

//  Low to high: a perceptual ramp (viridis), readable on white.
static const char *s_ramp[S_RAMP] = {"#440154", "#482475", "#414487", "#355f8d",
                                     "#2a788e", "#21918c", "#22a884", "#44bf70",
                                     "#7ad151", "#bddf26", "#fde725"};

//  One panel: which view axes it shows (0 along, 1 left, 2 up), the region
//  of those axes it shows, and where it sits on the page.
typedef struct
{
    int axis_x, axis_y;
    double lo[2], hi[2];
    double x, y;  //  top-left corner on the page
    double scale; //  px per metre
    const char *id, *label;
} s_panel_t;

//  The view: the three axes, the padded region of the walk along them, and
//  the two panels.
typedef struct
{
    ff_vec3 axis[3]; //  along (travel), left (up x along), up
    double lo[3], hi[3];
    s_panel_t panel[2];
} s_view_t;

//  -------------------------------------------------------------------------
//  Numbers and text

//  A page coordinate rounded to 0.1 px, without a trailing ".0".
static void
s_px (ff_buf_t *out, double v)
{
    if (!isfinite (v))
        v = 0;
    v = fmax (-1e7, fmin (1e7, v));
    long tenths = lround (v * 10);
    //  the digits written back to front: a page has tens of thousands of
    //  these, and printf was most of the writer's time
    char text[24], *p = text + sizeof text;
    unsigned long magnitude = (unsigned long) (tenths < 0 ? -tenths : tenths);
    if (magnitude % 10) {
        *--p = (char) ('0' + magnitude % 10);
        *--p = '.';
    }
    unsigned long whole = magnitude / 10;
    do {
        *--p = (char) ('0' + whole % 10);
        whole /= 10;
    } while (whole);
    if (tenths < 0)
        *--p = '-';
    ff_buf_append (out, p, (size_t) (text + sizeof text - p));
}

//  A foot's colour: a fixed palette, repeating after ten feet.
static const char *
s_foot_colour (int foot)
{
    return s_foot_colours[(unsigned) foot % 10];
}

//  -------------------------------------------------------------------------
//  The view: axes, region, panels

typedef void (s_point_fn) (void *arg, ff_vec3 p);

static bool s_draws_soles (const ff_walk_t *walk);
static const ff_key_t *s_flat_after (const ff_track_t *track, double frame);
static void s_sole_corners (const ff_walk_t *walk, const ff_key_t *key, ff_vec3 corners[4]);

//  Visit every point the drawing must contain: every key and every step's
//  start, mid and end, and the corners of the soles drawn at landings.
static void
s_walk_points (const ff_walk_t *walk, s_point_fn *fn, void *arg)
{
    for (int f = 0; f < walk->rig.foot_count; f++)
        for (int k = 0; k < walk->feet[f].count; k++)
            fn (arg, walk->feet[f].keys[k].pos);
    for (int k = 0; k < walk->body.count; k++)
        fn (arg, walk->body.keys[k].pos);
    for (int s = 0; s < walk->step_count; s++) {
        fn (arg, walk->steps[s].start);
        fn (arg, walk->steps[s].mid);
        fn (arg, walk->steps[s].end);
    }
    for (int s = 0; s < walk->step_count && s_draws_soles (walk); s++) {
        const ff_step_t *step = &walk->steps[s];
        const ff_key_t *flat = s_flat_after (&walk->feet[step->foot], step->end_frame);
        ff_vec3 corners[4];
        if (!flat)
            continue;
        s_sole_corners (walk, flat, corners);
        for (int c = 0; c < 4; c++)
            fn (arg, corners[c]);
    }
}

typedef struct
{
    const ff_vec3 *axis; //  NULL: world axes
    double lo[3], hi[3];
    int count;
} s_bounds_t;

//  Grow the bounds by a point (in view axes when axis is set); non-finite
//  points are left out so one bad key cannot blow the drawing up.
static void
s_bounds_add (void *arg, ff_vec3 p)
{
    s_bounds_t *b = (s_bounds_t *) arg;
    if (!ff_v3_is_finite (p))
        return;
    double v[3] = {p.x, p.y, p.z};
    if (b->axis)
        for (int a = 0; a < 3; a++)
            v[a] = ff_v3_dot (p, b->axis[a]);
    for (int a = 0; a < 3; a++) {
        b->lo[a] = b->count ? fmin (b->lo[a], v[a]) : v[a];
        b->hi[a] = b->count ? fmax (b->hi[a], v[a]) : v[a];
    }
    b->count++;
}

//  The axes: up is the rig's; along is the body's travel from its first key
//  to its last, off the up, unless that travel is too small to mean a
//  direction (then the rig's forward, then any perpendicular).
static void
s_axes (const ff_walk_t *walk, s_view_t *view)
{
    s_bounds_t world = {NULL, {0}, {0}, 0};
    s_walk_points (walk, s_bounds_add, &world);
    double diagonal = 0;
    for (int a = 0; a < 3; a++)
        diagonal += (world.hi[a] - world.lo[a]) * (world.hi[a] - world.lo[a]);
    diagonal = sqrt (diagonal);

    ff_vec3 up = ff_v3_normalize (walk->rig.up);
    if (ff_v3_len2 (up) < 0.5)
        up = ff_v3 (0, 1, 0);
    ff_vec3 travel = ff_v3 (0, 0, 0);
    if (walk->body.count >= 2) {
        travel = ff_v3_sub (walk->body.keys[walk->body.count - 1].pos, walk->body.keys[0].pos);
        travel = ff_v3_reject (travel, up);
        if (!ff_v3_is_finite (travel) || !(ff_v3_len (travel) > 1e-3 * diagonal))
            travel = ff_v3 (0, 0, 0);
    }
    ff_frame_t frame = ff_frame_make (up, travel, walk->rig.forward);
    view->axis[0] = frame.forward;
    view->axis[1] = frame.side;
    view->axis[2] = frame.up;
}

//  The region: the walk's bounds along the view axes, padded. A walk with
//  no extent gets a region the size of a step around it.
static void
s_region (const ff_walk_t *walk, s_view_t *view)
{
    s_bounds_t b = {view->axis, {0}, {0}, 0};
    s_walk_points (walk, s_bounds_add, &b);
    double extent = 0;
    for (int a = 0; a < 3; a++)
        extent = fmax (extent, b.hi[a] - b.lo[a]);
    double pad = 0.08 * extent;
    if (!(extent > 0)) {
        double step = walk->rig.step_length;
        pad = isfinite (step) && step > 0 ? step : 1.0;
    }
    for (int a = 0; a < 3; a++) {
        view->lo[a] = b.lo[a] - pad;
        view->hi[a] = b.hi[a] + pad;
    }
}

//  Fit a panel to the region: widen the narrower of its two ranges to the
//  panel's shape, then one scale for both (no distortion).
static void
s_panel_fit (const s_view_t *view, s_panel_t *panel)
{
    double width = S_PANEL_W - 2 * S_INSET, height = S_PANEL_H - 2 * S_INSET;
    int axes[2] = {panel->axis_x, panel->axis_y};
    double range[2], centre[2];
    for (int i = 0; i < 2; i++) {
        range[i] = view->hi[axes[i]] - view->lo[axes[i]];
        centre[i] = (view->hi[axes[i]] + view->lo[axes[i]]) / 2;
    }
    if (range[0] * height < range[1] * width)
        range[0] = range[1] * width / height;
    else
        range[1] = range[0] * height / width;
    for (int i = 0; i < 2; i++) {
        panel->lo[i] = centre[i] - range[i] / 2;
        panel->hi[i] = centre[i] + range[i] / 2;
    }
    panel->scale = width / range[0];
}

//  Everything the drawing needs to place a point: axes, region, panels.
//  The labels are plain text (no escaping needed).
static void
s_view (const ff_walk_t *walk, s_view_t *view)
{
    s_axes (walk, view);
    s_region (walk, view);
    s_panel_t top = {.axis_x = 0, .axis_y = 1, .x = 24, .y = S_PANEL_Y, .id = "top"};
    s_panel_t side = {.axis_x = 0, .axis_y = 2, .x = 612, .y = S_PANEL_Y, .id = "side"};
    top.label = "From above (looking down the rig's up; travel to the right)";
    side.label = "From the side (travel to the right, up is up)";
    view->panel[0] = top;
    view->panel[1] = side;
    s_panel_fit (view, &view->panel[0]);
    s_panel_fit (view, &view->panel[1]);
}

//  Page coordinates of view coordinates v (along, left, up) in a panel.
static double
s_page_x (const s_panel_t *panel, const double v[3])
{
    return panel->x + S_INSET + (v[panel->axis_x] - panel->lo[0]) * panel->scale;
}

static double
s_page_y (const s_panel_t *panel, const double v[3])
{
    return panel->y + S_PANEL_H - S_INSET - (v[panel->axis_y] - panel->lo[1]) * panel->scale;
}

//  A world point's coordinates along the view axes (along, left, up).
static void
s_view_coords (const s_view_t *view, ff_vec3 p, double v[3])
{
    for (int a = 0; a < 3; a++)
        v[a] = ff_v3_dot (p, view->axis[a]);
}

//  "x y" of a world point in a panel.
static void
s_point (ff_buf_t *out, const s_view_t *view, const s_panel_t *panel, ff_vec3 p)
{
    double v[3];
    s_view_coords (view, p, v);
    s_px (out, s_page_x (panel, v));
    ff_buf_puts (out, " ");
    s_px (out, s_page_y (panel, v));
}

//  -------------------------------------------------------------------------
//  Terrain samples

typedef struct
{
    const s_view_t *view;
    size_t eligible;   //  samples inside the region so far
    double keep;       //  the chance of keeping each one
    size_t taken, cap; //  kept, and the most to keep
    float *coords;     //  3 view coordinates per kept sample
    unsigned char *in; //  bit 0: in the top panel, bit 1: in the side panel
    double up_lo, up_hi;
} s_terrain_t;

//  Which panels show a sample at view coordinates v: 1 top, 2 side, 0 none.
//  A panel shows what lies inside its two ranges, and inside the other
//  panel's range of the third axis (so the top view leaves out terrain far
//  above or below the walk, and the side view terrain far to its sides).
static int
s_panels_showing (const s_view_t *view, const double v[3])
{
    const s_panel_t *top = &view->panel[0], *side = &view->panel[1];
    bool left_in = v[1] >= top->lo[1] && v[1] <= top->hi[1];
    bool up_in = v[2] >= side->lo[1] && v[2] <= side->hi[1];
    int in = 0;
    if (left_in && up_in && v[0] >= top->lo[0] && v[0] <= top->hi[0])
        in |= 1;
    if (left_in && up_in && v[0] >= side->lo[0] && v[0] <= side->hi[0])
        in |= 2;
    return in;
}

//  A number in [0, 1) that depends only on a sample's index (splitmix64).
static double
s_sample_chance (uint32_t index)
{
    uint64_t z = (uint64_t) index + 0x9E3779B97F4A7C15ULL;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return (double) ((z ^ (z >> 31)) >> 11) * 0x1.0p-53;
}

//  Pass one: count the samples inside and find their height range. Pass
//  two (coords set): keep each with chance `keep`, never more than cap.
static int
s_terrain_visit (void *arg, const ff_hit_t *sample)
{
    s_terrain_t *t = (s_terrain_t *) arg;
    double v[3];
    s_view_coords (t->view, sample->point, v);
    int in = s_panels_showing (t->view, v);
    if (!in)
        return 0;
    size_t index = t->eligible++;
    if (!t->coords) {
        t->up_lo = index ? fmin (t->up_lo, v[2]) : v[2];
        t->up_hi = index ? fmax (t->up_hi, v[2]) : v[2];
        return 0;
    }
    if (s_sample_chance (sample->index) < t->keep) {
        for (int a = 0; a < 3; a++)
            t->coords[3 * t->taken + a] = (float) v[a];
        t->in[t->taken++] = (unsigned char) in;
    }
    return t->taken >= t->cap;
}

//  The world box holding the region (the bounding box of its 8 corners).
static void
s_region_box (const s_view_t *view, ff_vec3 *lo, ff_vec3 *hi)
{
    const s_panel_t *top = &view->panel[0], *side = &view->panel[1];
    double range_lo[3] = {fmin (top->lo[0], side->lo[0]), top->lo[1], side->lo[1]};
    double range_hi[3] = {fmax (top->hi[0], side->hi[0]), top->hi[1], side->hi[1]};
    for (int corner = 0; corner < 8; corner++) {
        ff_vec3 p = ff_v3 (0, 0, 0);
        for (int a = 0; a < 3; a++)
            p = ff_v3_madd (p, view->axis[a], corner & (1 << a) ? range_hi[a] : range_lo[a]);
        *lo = corner ? ff_v3 (fmin (lo->x, p.x), fmin (lo->y, p.y), fmin (lo->z, p.z)) : p;
        *hi = corner ? ff_v3 (fmax (hi->x, p.x), fmax (hi->y, p.y), fmax (hi->z, p.z)) : p;
    }
}

//  The colour bin of a height.
static int
s_ramp_bin (const s_terrain_t *t, double up)
{
    if (!(t->up_hi > t->up_lo))
        return S_RAMP / 2;
    int bin = (int) ((up - t->up_lo) / (t->up_hi - t->up_lo) * S_RAMP);
    return bin < 0 ? 0 : bin >= S_RAMP ? S_RAMP - 1 : bin;
}

//  One path per colour and panel: a zero-length segment with a round cap
//  is a dot, about 12 bytes each. Low bins first, so that from above the
//  higher terrain covers the lower.
static void
s_terrain_paths (ff_buf_t *out, const s_terrain_t *t, int panel_index)
{
    const s_panel_t *panel = &t->view->panel[panel_index];
    for (int bin = 0; bin < S_RAMP && !out->failed; bin++) {
        bool open = false;
        for (size_t s = 0; s < t->taken; s++) {
            const float *c = &t->coords[3 * s];
            double v[3] = {c[0], c[1], c[2]};
            if (!(t->in[s] & (1 << panel_index)) || s_ramp_bin (t, v[2]) != bin)
                continue;
            if (!open)
                ff_buf_printf (out, "<path class=\"t\" stroke=\"%s\" d=\"", s_ramp[bin]);
            open = true;
            ff_buf_puts (out, "M");
            s_px (out, s_page_x (panel, v));
            ff_buf_puts (out, " ");
            s_px (out, s_page_y (panel, v));
            ff_buf_puts (out, "h0");
        }
        if (open)
            ff_buf_puts (out, "\"/>\n");
    }
}

//  Collect the decimated samples inside the region. Returns 0, or -1 when
//  out of memory (the buffer is marked failed, as for any append). With no
//  grid, or no sample inside, nothing is kept.
static int
s_terrain_collect (const ff_grid_t *grid, s_terrain_t *t, ff_buf_t *out)
{
    if (!grid)
        return 0;
    ff_vec3 lo, hi;
    s_region_box (t->view, &lo, &hi);
    ff_grid_visit_box (grid, lo, hi, s_terrain_visit, t);
    if (t->eligible == 0)
        return 0;
    //  Aim a little under the cap, so that chance rarely meets it.
    t->cap = FF_SVG_MAX_SAMPLES;
    t->keep = fmin (1.0, 0.97 * (double) t->cap / (double) t->eligible);
    t->coords = (float *) malloc (3 * sizeof (float) * t->cap);
    t->in = (unsigned char *) malloc (t->cap);
    if (!t->coords || !t->in) {
        out->failed = true;
        return -1;
    }
    t->eligible = 0;
    ff_grid_visit_box (grid, lo, hi, s_terrain_visit, t);
    return 0;
}

//  -------------------------------------------------------------------------
//  The walk in one panel

//  The body's keys, as one dashed polyline.
static void
s_body_path (ff_buf_t *out, const ff_walk_t *walk, const s_view_t *view, const s_panel_t *panel)
{
    if (walk->body.count == 0)
        return;
    ff_buf_puts (out, "<polyline class=\"b\" points=\"");
    for (int k = 0; k < walk->body.count && !out->failed; k++) {
        ff_buf_puts (out, k ? " " : "");
        s_point (out, view, panel, walk->body.keys[k].pos);
    }
    ff_buf_puts (out, "\"/>\n");
}

//  -------------------------------------------------------------------------
//  The natural style's feet: played swings and soles

//  Whether the walk's steps are drawn as the natural style makes them
//  (played swings, soles at landings): a natural walk with a sole to draw.
static bool
s_draws_soles (const ff_walk_t *walk)
{
    const ff_sole_t *sole = &walk->rig.sole;
    return walk->style == FF_STYLE_NATURAL && isfinite (sole->length) && sole->length > 0
           && isfinite (sole->width) && sole->width > 0 && isfinite (sole->heel);
}

//  The position linear playback gives a track at `frame`: the first key's
//  before it, the last key's after, the line between two keys in between.
//  The track has keys.
static ff_vec3
s_played (const ff_track_t *track, double frame)
{
    int lo = 0, hi = track->count - 1;
    if (frame <= track->keys[0].frame)
        return track->keys[0].pos;
    if (frame >= track->keys[hi].frame)
        return track->keys[hi].pos;
    while (hi - lo > 1) { //  keys[lo].frame <= frame < keys[hi].frame
        int m = (lo + hi) / 2;
        if (track->keys[m].frame <= frame)
            lo = m;
        else
            hi = m;
    }
    const ff_key_t *a = &track->keys[lo], *b = &track->keys[hi];
    double t = (frame - a->frame) / (b->frame - a->frame);
    return ff_v3_madd (a->pos, ff_v3_sub (b->pos, a->pos), t);
}

//  True when two vectors are the same as written (float32 precision).
static bool
s_same_f32 (ff_vec3 a, ff_vec3 b)
{
    return (float) a.x == (float) b.x && (float) a.y == (float) b.y && (float) a.z == (float) b.z;
}

//  True when two keys are the same pose as written: a planted hold.
static bool
s_same_pose (const ff_key_t *a, const ff_key_t *b)
{
    return s_same_f32 (a->pos, b->pos) && s_same_f32 (a->rot, b->rot);
}

//  The foot's pose standing flat after a landing at `frame`: the first of
//  two identical keys (a planted hold) at or after it; NULL when the track
//  holds no more (a walk cut short).
static const ff_key_t *
s_flat_after (const ff_track_t *track, double frame)
{
    for (int k = 0; k + 1 < track->count; k++)
        if (track->keys[k].frame >= frame && s_same_pose (&track->keys[k], &track->keys[k + 1]))
            return &track->keys[k];
    return NULL;
}

//  The sole's four corners at a key: heel left, heel right, toe right, toe
//  left. The foot's forward and side are the rig's rest frame's, turned by
//  the key's rotation.
static void
s_sole_corners (const ff_walk_t *walk, const ff_key_t *key, ff_vec3 corners[4])
{
    const ff_sole_t *sole = &walk->rig.sole;
    ff_frame_t rest = ff_frame_make (walk->rig.up, walk->rig.forward, walk->rig.forward);
    ff_quat_t q = ff_euler_xyz_to_quat (key->rot);
    ff_vec3 forward = ff_quat_apply (q, rest.forward), side = ff_quat_apply (q, rest.side);
    ff_vec3 heel = ff_v3_madd (key->pos, forward, -sole->heel);
    ff_vec3 toe = ff_v3_madd (key->pos, forward, sole->length - sole->heel);
    corners[0] = ff_v3_madd (heel, side, sole->width / 2);
    corners[1] = ff_v3_madd (heel, side, -sole->width / 2);
    corners[2] = ff_v3_madd (toe, side, -sole->width / 2);
    corners[3] = ff_v3_madd (toe, side, sole->width / 2);
}

//  Each step's swing as its foot plays it: the played position at the
//  lift, every key strictly between, the played position at the landing.
static void
s_played_swings (ff_buf_t *out, const ff_walk_t *walk, const s_view_t *view, const s_panel_t *panel)
{
    for (int s = 0; s < walk->step_count && !out->failed; s++) {
        const ff_step_t *step = &walk->steps[s];
        const ff_track_t *track = &walk->feet[step->foot];
        if (track->count == 0)
            continue;
        ff_buf_printf (out, "<polyline class=\"s\" stroke=\"%s\" points=\"",
                       s_foot_colour (step->foot));
        s_point (out, view, panel, s_played (track, step->start_frame));
        for (int k = 0; k < track->count; k++) {
            double frame = track->keys[k].frame;
            if (frame > step->start_frame && frame < step->end_frame) {
                ff_buf_puts (out, " ");
                s_point (out, view, panel, track->keys[k].pos);
            }
        }
        ff_buf_puts (out, " ");
        s_point (out, view, panel, s_played (track, step->end_frame));
        ff_buf_puts (out, "\"/>\n");
    }
}

//  Each step's landing as its sole's outline, filled in its foot's colour,
//  where the foot stands flat after it.
static void
s_sole_landings (ff_buf_t *out, const ff_walk_t *walk, const s_view_t *view, const s_panel_t *panel)
{
    for (int s = 0; s < walk->step_count && !out->failed; s++) {
        const ff_step_t *step = &walk->steps[s];
        const ff_key_t *flat = s_flat_after (&walk->feet[step->foot], step->end_frame);
        if (!flat)
            continue;
        ff_vec3 corners[4];
        s_sole_corners (walk, flat, corners);
        ff_buf_puts (out, "<polygon class=\"l\" points=\"");
        for (int c = 0; c < 4; c++) {
            ff_buf_puts (out, c ? " " : "");
            s_point (out, view, panel, corners[c]);
        }
        ff_buf_printf (out, "\" fill=\"%s\" fill-opacity=\".8\"/>\n", s_foot_colour (step->foot));
    }
}

//  -------------------------------------------------------------------------
//  The thesis' steps

//  Each step's swing: the quadratic Bezier from start to end whose control
//  point is 2 mid - (start + end) / 2, so that at t = 1/2 it passes through
//  mid (B(1/2) = start / 4 + control / 2 + end / 4).
static void
s_swings (ff_buf_t *out, const ff_walk_t *walk, const s_view_t *view, const s_panel_t *panel)
{
    for (int s = 0; s < walk->step_count && !out->failed; s++) {
        const ff_step_t *step = &walk->steps[s];
        ff_vec3 control = ff_v3_sub (ff_v3_scale (step->mid, 2),
                                     ff_v3_scale (ff_v3_add (step->start, step->end), 0.5));
        ff_buf_printf (out, "<path class=\"s\" stroke=\"%s\" d=\"M", s_foot_colour (step->foot));
        s_point (out, view, panel, step->start);
        ff_buf_puts (out, "Q");
        s_point (out, view, panel, control);
        ff_buf_puts (out, " ");
        s_point (out, view, panel, step->end);
        ff_buf_puts (out, "\"/>\n");
    }
}

//  Each foot's first key, as a hollow square: where it stood before walking.
static void
s_stances (ff_buf_t *out, const ff_walk_t *walk, const s_view_t *view, const s_panel_t *panel)
{
    for (int f = 0; f < walk->rig.foot_count; f++) {
        if (walk->feet[f].count == 0)
            continue;
        double v[3];
        s_view_coords (view, walk->feet[f].keys[0].pos, v);
        ff_buf_puts (out, "<rect class=\"o\" x=\"");
        s_px (out, s_page_x (panel, v) - 3.5);
        ff_buf_puts (out, "\" y=\"");
        s_px (out, s_page_y (panel, v) - 3.5);
        ff_buf_printf (out, "\" width=\"7\" height=\"7\" stroke=\"%s\"/>\n", s_foot_colour (f));
    }
}

//  Each step's landing, as a filled circle in its foot's colour.
static void
s_landings (ff_buf_t *out, const ff_walk_t *walk, const s_view_t *view, const s_panel_t *panel)
{
    for (int s = 0; s < walk->step_count && !out->failed; s++) {
        double v[3];
        s_view_coords (view, walk->steps[s].end, v);
        ff_buf_puts (out, "<circle class=\"l\" cx=\"");
        s_px (out, s_page_x (panel, v));
        ff_buf_puts (out, "\" cy=\"");
        s_px (out, s_page_y (panel, v));
        ff_buf_printf (out, "\" r=\"3.5\" fill=\"%s\"/>\n", s_foot_colour (walk->steps[s].foot));
    }
}

//  The largest 1, 2 or 5 times a power of ten not above limit.
static double
s_nice_length (double limit)
{
    double power = pow (10, floor (log10 (limit)));
    return limit >= 5 * power ? 5 * power : limit >= 2 * power ? 2 * power : power;
}

//  A scale bar in the panel's bottom-left corner, so sizes can be read.
static void
s_scale_bar (ff_buf_t *out, const s_panel_t *panel)
{
    double metres = s_nice_length (0.25 * (panel->hi[0] - panel->lo[0]));
    if (!isfinite (metres) || !(metres > 0))
        return;
    double x = panel->x + 14, y = panel->y + S_PANEL_H - 14, length = metres * panel->scale;
    ff_buf_puts (out, "<path class=\"k\" d=\"M");
    s_px (out, x);
    ff_buf_puts (out, " ");
    s_px (out, y - 4);
    ff_buf_puts (out, "v4h");
    s_px (out, length);
    ff_buf_puts (out, "v-4\"/>\n<text x=\"");
    s_px (out, x);
    ff_buf_puts (out, "\" y=\"");
    s_px (out, y - 8);
    ff_buf_printf (out, "\" class=\"h\">%g m</text>\n", metres);
}

//  One panel, clipped to its frame: background, terrain, body, swings,
//  stances, landings, in that order (later ones on top); then its label
//  and scale bar outside the clip.
static void
s_panel (ff_buf_t *out, const ff_walk_t *walk, const s_view_t *view, const s_terrain_t *terrain,
         int index)
{
    const s_panel_t *panel = &view->panel[index];
    ff_buf_printf (out, "<g id=\"%s\" clip-path=\"url(#clip-%s)\">\n", panel->id, panel->id);
    ff_buf_puts (out, "<rect class=\"p\" x=\"");
    s_px (out, panel->x);
    ff_buf_puts (out, "\" y=\"");
    s_px (out, panel->y);
    ff_buf_printf (out, "\" width=\"%d\" height=\"%d\"/>\n", S_PANEL_W, S_PANEL_H);
    s_terrain_paths (out, terrain, index);
    s_body_path (out, walk, view, panel);
    if (s_draws_soles (walk)) {
        s_played_swings (out, walk, view, panel);
        s_stances (out, walk, view, panel);
        s_sole_landings (out, walk, view, panel);
    } else {
        s_swings (out, walk, view, panel);
        s_stances (out, walk, view, panel);
        s_landings (out, walk, view, panel);
    }
    ff_buf_puts (out, "</g>\n<text x=\"");
    s_px (out, panel->x);
    ff_buf_puts (out, "\" y=\"");
    s_px (out, panel->y - 8);
    ff_buf_printf (out, "\" font-weight=\"bold\">%s</text>\n", panel->label);
    s_scale_bar (out, panel);
}

//  -------------------------------------------------------------------------
//  The page: head, legend, warnings

//  Rows of the foot legend, S_LEGEND_COLUMNS names to a row.
static int
s_legend_rows (const ff_walk_t *walk)
{
    return (walk->rig.foot_count + S_LEGEND_COLUMNS - 1) / S_LEGEND_COLUMNS;
}

//  Lines of the warnings note: a heading, at most S_MAX_WARNING_LINES
//  warnings, and a count of the rest.
static int
s_warning_lines (const ff_walk_t *walk)
{
    if (walk->warning_count == 0)
        return 0;
    int shown =
        walk->warning_count < S_MAX_WARNING_LINES ? walk->warning_count : S_MAX_WARNING_LINES;
    return 1 + shown + (walk->warning_count > shown);
}

//  The page height: the panels, then as many rows as the legend and the
//  warnings need.
static int
s_page_height (const ff_walk_t *walk)
{
    return S_LEGEND_Y + 20 * s_legend_rows (walk) + 24 + 18 * s_warning_lines (walk) + 16;
}

//  The XML declaration, the svg element with its fixed width and viewBox,
//  the styles, and the two panels' clip paths.
static void
s_head (ff_buf_t *out, const ff_walk_t *walk, const s_view_t *view, int height)
{
    ff_buf_printf (out,
                   "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
                   "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%d\" height=\"%d\" "
                   "viewBox=\"0 0 %d %d\" font-family=\"sans-serif\" font-size=\"12\">\n",
                   S_WIDTH, height, S_WIDTH, height);
    ff_buf_puts (out, "<title>Footfall walk: ");
    ff_buf_xml_text (out, walk->rig.name);
    ff_buf_puts (out, "</title>\n<style>.t{fill:none;stroke-width:2.2;stroke-linecap:round;"
                      "opacity:.7}.s{fill:none;stroke-width:1.4}.b{fill:none;stroke:#222;"
                      "stroke-width:1.4;stroke-dasharray:5 3}.o{fill:none;stroke-width:1.4}"
                      ".l{stroke:#fff;stroke-width:.8}.p{fill:#f6f6f4;stroke:#bbb}"
                      ".k{fill:none;stroke:#222;stroke-width:1.2}"
                      ".h{paint-order:stroke;stroke:#fff;stroke-width:3}</style>\n<defs>\n");
    for (int i = 0; i < 2; i++) {
        const s_panel_t *panel = &view->panel[i];
        ff_buf_printf (out, "<clipPath id=\"clip-%s\"><rect x=\"", panel->id);
        s_px (out, panel->x);
        ff_buf_puts (out, "\" y=\"");
        s_px (out, panel->y);
        ff_buf_printf (out, "\" width=\"%d\" height=\"%d\"/></clipPath>\n", S_PANEL_W, S_PANEL_H);
    }
    ff_buf_printf (out, "</defs>\n<rect width=\"%d\" height=\"%d\" fill=\"#fff\"/>\n", S_WIDTH,
                   height);
}

//  The title (rig, the terrain id's first 12 hex digits, steps) and a
//  line of timing and a key to the symbols.
static void
s_titles (ff_buf_t *out, const ff_walk_t *walk)
{
    //  The id's first 12 hex digits name it well enough on a page.
    char terrain[13] = {0};
    memcpy (terrain, walk->terrain, strnlen (walk->terrain, 12));
    ff_buf_puts (out, "<text x=\"24\" y=\"30\" font-size=\"20\" font-weight=\"bold\">");
    ff_buf_xml_text (out, walk->rig.name);
    ff_buf_puts (out, " on terrain ");
    ff_buf_xml_text (out, terrain[0] ? terrain : "(none)");
    ff_buf_printf (out, ", %d steps</text>\n<text x=\"24\" y=\"50\" fill=\"#555\">",
                   walk->steps_done);
    ff_buf_printf (out, "%d landings, ", walk->step_count);
    ff_buf_printf (out, "%g", walk->fps);
    ff_buf_puts (out, " fps, frames ");
    ff_buf_printf (out, "%g", walk->start_frame);
    ff_buf_puts (out, " to ");
    ff_buf_printf (out, "%g", walk->end_frame);
    ff_buf_puts (out, s_draws_soles (walk)
                          ? "; outlines are the soles at landings, lines the swings as played, "
                            "squares starting stances, the dashed line the body</text>\n"
                          : "; circles are landings, squares starting stances, the dashed line "
                            "the body</text>\n");
}

//  Every foot's colour and name, and the terrain height ramp with its
//  range when terrain was drawn.
static void
s_legend (ff_buf_t *out, const ff_walk_t *walk, const s_terrain_t *terrain)
{
    ff_buf_printf (out, "<g id=\"legend\">\n");
    for (int f = 0; f < walk->rig.foot_count && !out->failed; f++) {
        int x = 24 + (f % S_LEGEND_COLUMNS) * S_LEGEND_COLUMN_W;
        int y = S_LEGEND_Y + (f / S_LEGEND_COLUMNS) * 20;
        ff_buf_printf (out, "<rect x=\"%d\" y=\"%d\" width=\"12\" height=\"12\" fill=\"%s\"/>", x,
                       y - 10, s_foot_colour (f));
        ff_buf_printf (out, "<text x=\"%d\" y=\"%d\">", x + 18, y);
        ff_buf_xml_text (out, walk->rig.feet[f].name);
        ff_buf_puts (out, "</text>\n");
    }
    int y = S_LEGEND_Y + 20 * s_legend_rows (walk) + 4;
    if (terrain->taken > 0) {
        ff_buf_printf (out, "<text x=\"24\" y=\"%d\">terrain height along up</text>\n", y);
        ff_buf_printf (out, "<text x=\"%d\" y=\"%d\" text-anchor=\"end\">%.3g m</text>\n", 224, y,
                       terrain->up_lo);
        for (int bin = 0; bin < S_RAMP; bin++)
            ff_buf_printf (out, "<rect x=\"%d\" y=\"%d\" width=\"16\" height=\"12\" fill=\"%s\"/>",
                           230 + 16 * bin, y - 10, s_ramp[bin]);
        ff_buf_printf (out, "\n<text x=\"%d\" y=\"%d\">", 236 + 16 * S_RAMP, y);
        ff_buf_printf (out, "%.3g m</text>\n", terrain->up_hi);
    }
    ff_buf_puts (out, "</g>\n");
}

//  The walk's warnings, escaped, in red under the legend.
static void
s_warnings (ff_buf_t *out, const ff_walk_t *walk)
{
    if (walk->warning_count == 0)
        return;
    int y = S_LEGEND_Y + 20 * s_legend_rows (walk) + 24 + 14;
    ff_buf_printf (out,
                   "<g id=\"warnings\" fill=\"#a33\">\n<text x=\"24\" y=\"%d\" "
                   "font-weight=\"bold\">%d warning%s</text>\n",
                   y, walk->warning_count, walk->warning_count == 1 ? "" : "s");
    int shown =
        walk->warning_count < S_MAX_WARNING_LINES ? walk->warning_count : S_MAX_WARNING_LINES;
    for (int w = 0; w < shown && !out->failed; w++) {
        ff_buf_printf (out, "<text x=\"24\" y=\"%d\">", y + 18 * (w + 1));
        ff_buf_xml_text (out, walk->warnings[w]);
        ff_buf_puts (out, "</text>\n");
    }
    if (walk->warning_count > shown)
        ff_buf_printf (out, "<text x=\"24\" y=\"%d\">and %d more (see the walk's JSON)</text>\n",
                       y + 18 * (shown + 1), walk->warning_count - shown);
    ff_buf_puts (out, "</g>\n");
}

//  Returns 0, or -1 when the buffer's limit was reached or the samples'
//  scratch memory could not be had (out->failed either way).
int
ff_write_svg (const ff_walk_t *walk, const ff_grid_t *grid, ff_buf_t *out)
{
    s_view_t view;
    s_view (walk, &view);
    s_terrain_t terrain = {&view, 0, 1.0, 0, 0, NULL, NULL, 0, 0};
    if (s_terrain_collect (grid, &terrain, out) == 0) {
        int height = s_page_height (walk);
        s_head (out, walk, &view, height);
        s_titles (out, walk);
        s_panel (out, walk, &view, &terrain, 0);
        s_panel (out, walk, &view, &terrain, 1);
        s_legend (out, walk, &terrain);
        s_warnings (out, walk);
        ff_buf_puts (out, "</svg>\n");
    }
    free (terrain.coords);
    free (terrain.in);
    return out->failed ? -1 : 0;
}
