/*  ff_walk_sole.c - laying a sole on the ground (ff_walk_sole.h). */
#include "ff_walk_sole.h"
#include "ff_rotation.h"

#include <stdlib.h>
#include <string.h>

//  Candidates a landing looks at, nearest the ideal point first.
#define S_CANDIDATES_MAX 256
//  Samples under one footprint that are kept for the fit; past this many (a
//  terrain far denser than the sole) the rest are skipped, every other one.
#define S_UNDER_MAX 2048

typedef struct
{
    double a, c, d; //  along the foot, across it, off the plane (up)
} s_local_t;

typedef struct
{
    ff_vec3 origin, forward, side, up;
    double a_lo, a_hi, c_half; //  the footprint, with its margin
    double d_lo, d_hi;         //  how far below and above the plane a sample may be and count
    int count;
    s_local_t under[S_UNDER_MAX];
    int stride, seen; //  thinning when there are too many
} s_footprint_t;

typedef struct
{
    ff_vec3 ideal, from, up;
    double radius2, reach2, cos_max;
    int count;
    ff_hit_t hits[S_CANDIDATES_MAX];
    double distance[S_CANDIDATES_MAX];
} s_candidates_t;

struct ff__sole_work
{
    s_footprint_t footprint;
    double along[S_UNDER_MAX];
    s_candidates_t candidates;
};

ff__sole_work_t *
ff__sole_work_new (void)
{
    return malloc (sizeof (ff__sole_work_t));
}

void
ff__sole_work_destroy (ff__sole_work_t **self_p)
{
    if (self_p) {
        free (*self_p);
        *self_p = NULL;
    }
}

static int
s_under_visit (void *arg, const ff_hit_t *sample)
{
    s_footprint_t *self = arg;
    ff_vec3 r = ff_v3_sub (sample->point, self->origin);
    double a = ff_v3_dot (r, self->forward), c = ff_v3_dot (r, self->side);
    if (a < self->a_lo || a > self->a_hi || fabs (c) > self->c_half)
        return 0;
    double d = ff_v3_dot (r, self->up);
    if (d < self->d_lo || d > self->d_hi)
        return 0;
    if (self->seen++ % self->stride)
        return 0;
    if (self->count == S_UNDER_MAX) {
        //  keep every other one from here on: the fit needs a fair spread, not all
        int kept = 0;
        for (int k = 0; k < self->count; k += 2)
            self->under[kept++] = self->under[k];
        self->count = kept;
        self->stride *= 2;
    }
    self->under[self->count++] = (s_local_t){a, c, d};
    return 0;
}

//  Least squares d = p0 + p1 a + p2 c over the supports (|d - plane| within
//  contact), fitting a tilt only in a direction the supports span (along,
//  a quarter of the sole's length; across, a quarter of its width): on a
//  terrain as coarse as the sole is wide one column of samples lies under
//  it, and the tilt across fitted to that column is noise, not ground (a
//  plane 77 degrees off the sample's normal was fitted so). A direction not
//  spanned keeps the candidate's tangent plane's tilt (0). False when the
//  supports are fewer than three.
static bool
s_fit_plane (const s_local_t *under, int count, double contact, const ff_sole_t *sole,
             const double plane[3], double out[3])
{
    double s[3][3] = {{0}}, r[3] = {0};
    double a_lo = INFINITY, a_hi = -INFINITY, c_lo = INFINITY, c_hi = -INFINITY;
    int n = 0;
    for (int k = 0; k < count; k++) {
        const s_local_t *u = &under[k];
        double off = u->d - (plane[0] + plane[1] * u->a + plane[2] * u->c);
        if (fabs (off) > contact)
            continue;
        double x[3] = {1, u->a, u->c};
        for (int i = 0; i < 3; i++) {
            for (int j = 0; j < 3; j++)
                s[i][j] += x[i] * x[j];
            r[i] += x[i] * u->d;
        }
        a_lo = fmin (a_lo, u->a);
        a_hi = fmax (a_hi, u->a);
        c_lo = fmin (c_lo, u->c);
        c_hi = fmax (c_hi, u->c);
        n++;
    }
    if (n < 3)
        return false;
    //  the unknowns fitted: the height always, each tilt the supports span
    int var[3] = {0}, vars = 1;
    if (a_hi - a_lo >= 0.25 * sole->length)
        var[vars++] = 1;
    if (c_hi - c_lo >= 0.25 * sole->width)
        var[vars++] = 2;
    //  Gaussian elimination with partial pivoting on the normal equations
    double m[3][4];
    for (int i = 0; i < vars; i++) {
        for (int j = 0; j < vars; j++)
            m[i][j] = s[var[i]][var[j]];
        m[i][vars] = r[var[i]];
    }
    for (int col = 0; col < vars; col++) {
        int pivot = col;
        for (int i = col + 1; i < vars; i++)
            if (fabs (m[i][col]) > fabs (m[pivot][col]))
                pivot = i;
        if (!(fabs (m[pivot][col]) > 1e-12 * fabs (s[var[col]][var[col]]))
            || !(fabs (m[pivot][col]) > 0))
            return false;
        if (pivot != col)
            for (int j = 0; j <= vars; j++) {
                double t = m[col][j];
                m[col][j] = m[pivot][j];
                m[pivot][j] = t;
            }
        for (int i = col + 1; i < vars; i++) {
            double f = m[i][col] / m[col][col];
            for (int j = col; j <= vars; j++)
                m[i][j] -= f * m[col][j];
        }
    }
    double x[3] = {0, 0, 0};
    for (int i = vars - 1; i >= 0; i--) {
        double v = m[i][vars];
        for (int j = i + 1; j < vars; j++)
            v -= m[i][j] * x[j];
        x[i] = v / m[i][i];
    }
    out[0] = out[1] = out[2] = 0;
    for (int i = 0; i < vars; i++)
        out[var[i]] = x[i];
    return isfinite (out[0]) && isfinite (out[1]) && isfinite (out[2]);
}

static int
s_by_value (const void *x, const void *y)
{
    double a = *(const double *) x, b = *(const double *) y;
    return a < b ? -1 : a > b;
}

void
ff__sole_fit_at (ff__sole_work_t *work, const ff_grid_t *grid, const ff_sole_t *sole,
                 const ff_hit_t *at, ff_vec3 heading, ff__sole_fit_t *fit)
{
    s_footprint_t *fp = &work->footprint;
    ff_frame_t frame = ff_frame_make (at->normal, heading, heading);
    double separation = fmax (ff_grid_separation (grid), 1e-9);
    double contact = FF__SOLE_CONTACT * sole->length / FF__SOLE_CONTACT_LENGTH;
    double toe = sole->length - sole->heel;
    //  Samples are apart by a separation: one within half of it of the
    //  sole's outline may be under it.
    double margin = 0.5 * separation;
    fp->origin = at->point;
    fp->forward = frame.forward;
    fp->side = frame.side;
    fp->up = frame.up;
    fp->a_lo = -sole->heel - fmax (margin, contact);
    fp->a_hi = toe + fmax (margin, contact);
    fp->c_half = sole->width / 2 + margin;
    //  below: as far as a tilted fit may reach (the sole's slope over its
    //  length, a quarter); above: as high as the foot (higher is the leg's)
    fp->d_lo = -fmax (0.25 * sole->length, 4 * contact);
    fp->d_hi = fmax (FF__FOOT_HEIGHT * sole->length, 4 * contact);
    fp->count = 0;
    fp->stride = 1;
    fp->seen = 0;
    ff_vec3 lo = ff_v3 (INFINITY, INFINITY, INFINITY), hi = ff_v3 (-INFINITY, -INFINITY, -INFINITY);
    for (int corner = 0; corner < 8; corner++) {
        ff_vec3 c = ff_v3_madd (at->point, fp->forward, corner & 1 ? fp->a_hi : fp->a_lo);
        c = ff_v3_madd (c, fp->side, corner & 2 ? fp->c_half : -fp->c_half);
        c = ff_v3_madd (c, fp->up, corner & 4 ? fp->d_hi : fp->d_lo);
        lo = ff_v3 (fmin (lo.x, c.x), fmin (lo.y, c.y), fmin (lo.z, c.z));
        hi = ff_v3 (fmax (hi.x, c.x), fmax (hi.y, c.y), fmax (hi.z, c.z));
    }
    ff_grid_visit_box (grid, lo, hi, s_under_visit, fp);

    //  The tangent plane first, then the plane of what it finds near it.
    double plane[3] = {0, 0, 0}, fitted[3];
    if (s_fit_plane (fp->under, fp->count, contact, sole, plane, fitted))
        memcpy (plane, fitted, sizeof plane);
    if (s_fit_plane (fp->under, fp->count, contact, sole, plane, fitted))
        memcpy (plane, fitted, sizeof plane);

    //  A rigid sole rests on the highest of what carries it, not through
    //  it: the plane is raised until no supporting sample is above it. How
    //  well a plane fits the ground there is the supports' RMS distance from
    //  the least-squares plane, before it was raised.
    double raise = 0, squares = 0;
    int fitted_count = 0;
    for (int k = 0; k < fp->count; k++) {
        const s_local_t *u = &fp->under[k];
        double off = u->d - (plane[0] + plane[1] * u->a + plane[2] * u->c);
        if (fabs (off) <= contact) {
            raise = fmax (raise, off);
            squares += off * off;
            fitted_count++;
        }
    }
    plane[0] += raise;

    //  Judge the sole on that plane: what is inside it, what carries it.
    double *along = work->along;
    int supports = 0;
    bool inside = false;
    double error = fitted_count ? sqrt (squares / fitted_count) : 0;
    for (int k = 0; k < fp->count; k++) {
        const s_local_t *u = &fp->under[k];
        double off = u->d - (plane[0] + plane[1] * u->a + plane[2] * u->c);
        bool in_outline = u->a >= -sole->heel - contact && u->a <= toe + contact
                          && fabs (u->c) <= sole->width / 2 + contact;
        if (off > contact && off <= FF__FOOT_HEIGHT * sole->length && in_outline)
            inside = true;
        else if (off >= -contact && off <= contact)
            along[supports++] = u->a;
    }
    qsort (along, (size_t) supports, sizeof along[0], s_by_value);
    //  A support carries the sole for half a separation either side of it.
    double reach = fmax (0.75 * separation, 1e-9), covered = 0, edge = -sole->heel;
    bool heel = false, ball = false, tip = false;
    for (int k = 0; k < supports; k++) {
        double from = fmax (along[k] - reach, edge), to = fmin (along[k] + reach, toe);
        if (to > from) {
            covered += to - from;
            edge = to;
        }
        heel = heel || fabs (along[k] + sole->heel) <= reach;
        ball = ball || fabs (along[k] - sole->ball) <= reach;
        tip = tip || fabs (along[k] - toe) <= reach;
    }
    double overhang = fmax (0, 1 - covered / sole->length);

    memset (fit, 0, sizeof *fit);
    fit->hit = *at;
    ff_vec3 normal =
        ff_v3_normalize (ff_v3_madd (ff_v3_madd (frame.up, frame.forward, -plane[1]), frame.side,
                                     -plane[2]));
    if (ff_v3_len2 (normal) < 0.5)
        normal = frame.up;
    fit->normal = normal;
    fit->hit.normal = normal;
    fit->point = ff_v3_madd (at->point, frame.up, plane[0]);
    fit->forward = ff_frame_make (normal, heading, frame.forward).forward;
    fit->plane_error = error;
    fit->overhang = overhang;
    //  The ball carries the weight; one end may hang over an edge (the toe
    //  over a nosing going down, the heel off a short tread going up), so
    //  long as no more than FF__SOLE_OVERHANG of the sole does.
    fit->supported = !inside && ball && ((heel && tip) || overhang <= FF__SOLE_OVERHANG);
}

//  -------------------------------------------------------------------------
//  Candidates

static int
s_candidate_visit (void *arg, const ff_hit_t *sample)
{
    s_candidates_t *self = arg;
    double d2 = ff_v3_dist2 (sample->point, self->ideal);
    if (d2 > self->radius2 || ff_v3_dist2 (sample->point, self->from) > self->reach2
        || ff_v3_dot (sample->normal, self->up) < self->cos_max)
        return 0;
    //  keep the nearest S_CANDIDATES_MAX: replace the farthest kept
    int slot = self->count;
    if (self->count == S_CANDIDATES_MAX) {
        slot = 0;
        for (int k = 1; k < self->count; k++)
            if (self->distance[k] > self->distance[slot])
                slot = k;
        if (d2 >= self->distance[slot])
            return 0;
    } else
        self->count++;
    self->hits[slot] = *sample;
    self->distance[slot] = d2;
    return 0;
}

//  Worse fits sort after better ones: inside the sole first, then overhang.
static bool
s_better (const ff__sole_fit_t *a, const ff__sole_fit_t *b)
{
    if (a->supported != b->supported)
        return a->supported;
    return a->overhang < b->overhang;
}

int
ff__sole_land (ff__sole_work_t *work, const ff_grid_t *grid, const ff_sole_t *sole,
               const ff_hit_t *from, const ff_hit_t *first, ff_vec3 ideal, ff_vec3 heading,
               double radius, double reach, double max_angle, ff__sole_allowed_fn *allowed,
               void *arg, ff__sole_fit_t *fit)
{
    ff__sole_fit_at (work, grid, sole, first, heading, fit);
    bool first_allowed = !allowed || allowed (arg, fit->point);
    if (fit->supported && first_allowed)
        return 0;
    s_candidates_t *c = &work->candidates;
    c->ideal = ideal;
    c->from = from->point;
    c->up = from->normal;
    c->radius2 = radius * radius;
    c->reach2 = reach * reach;
    c->cos_max = cos (max_angle * FF_DEG);
    c->count = 0;
    ff_vec3 r = ff_v3 (radius, radius, radius);
    ff_grid_visit_box (grid, ff_v3_sub (ideal, r), ff_v3_add (ideal, r), s_candidate_visit, c);
    //  nearest the ideal first (ties: the lower index, so answers are stable)
    for (int i = 1; i < c->count; i++) {
        ff_hit_t hit = c->hits[i];
        double d = c->distance[i];
        int j = i;
        while (j > 0 && (c->distance[j - 1] > d
                         || (c->distance[j - 1] == d && c->hits[j - 1].index > hit.index))) {
            c->hits[j] = c->hits[j - 1];
            c->distance[j] = c->distance[j - 1];
            j--;
        }
        c->hits[j] = hit;
        c->distance[j] = d;
    }
    ff__sole_fit_t best = *fit, trial;
    bool have = first_allowed;
    for (int k = 0; k < c->count; k++) {
        if (c->hits[k].index == first->index)
            continue;
        ff__sole_fit_at (work, grid, sole, &c->hits[k], heading, &trial);
        if (allowed && !allowed (arg, trial.point))
            continue;
        if (trial.supported) {
            *fit = trial;
            return 0;
        }
        if (!have || s_better (&trial, &best)) {
            best = trial;
            have = true;
        }
    }
    *fit = best; //  (the first one, refused or not, when nothing else was found)
    return 1;
}
