/*  test_writers.c - the MEL, Maya .anim, CSV and SVG writers.

    Golden files: one small hand-built walk (two feet, two steps, planted
    holds, warnings with a quote, a backslash, '<' and '&') is written as MEL,
    .anim and CSV and compared byte for byte with
    tests/data/golden/walk_small.{mel,anim,csv}. The goldens are the spec:
    read them by eye against Maya's documentation before committing.

    To regenerate them after an intended change, run

        FF_UPDATE_GOLDEN=1 build/bin/footfall-unit writers_golden

    from the repository's root: the tests then write the files instead of
    comparing (and pass). A failing comparison leaves what was written in
    the run's scratch directory and names the first line that differs.

    Beyond the goldens, property checks run on synthetic walks of many shapes
    and scales (lift, mid and land keys, identical keys while planted): MEL
    is balanced and checks nodes before keying inside one undo chunk; every
    .anim curve has as many key lines as its track, in ascending time; CSV
    has one row per key and reads back to the keys; SVG is well-formed, has
    one circle per landing in each panel, names every foot, caps its terrain
    dots and fills its panels at any scale; and every writer given too small
    a buffer fails cleanly. A walk with an upper body carries its nodes'
    tracks after the body's in every check above, and a thesis walk of a
    rig that declares one writes the bytes of a rig without.
*/
#include "ff_test.h"
#include "ff_number.h"
#include "ff_terrain_gen.h"
#include "ff_writers.h"

#include <errno.h>

#define S_SVG_MAX_DOTS 20000 //  documented in docs/output-formats.md

//  -------------------------------------------------------------------------
//  Building walks by hand

static void
s_track_add (ff_track_t *track, double frame, ff_vec3 pos, ff_vec3 rot)
{
    if (track->count == track->capacity) {
        track->capacity = track->capacity ? 2 * track->capacity : 8;
        track->keys = (ff_key_t *) realloc (track->keys, sizeof (ff_key_t) * track->capacity);
        FF_CHECK (track->keys);
    }
    track->keys[track->count++] = (ff_key_t){frame, pos, rot};
}

static void
s_step_add (ff_walk_t *walk, int foot, ff_vec3 start, ff_vec3 mid, ff_vec3 end, double from,
            double to)
{
    if (walk->step_count == walk->step_capacity) {
        walk->step_capacity = walk->step_capacity ? 2 * walk->step_capacity : 8;
        walk->steps = (ff_step_t *) realloc (walk->steps, sizeof (ff_step_t) * walk->step_capacity);
        FF_CHECK (walk->steps);
    }
    ff_vec3 up = ff_v3 (0, 1, 0);
    walk->steps[walk->step_count++] =
        (ff_step_t){foot, walk->rig.feet[foot].group, start, mid, end, up, up, from, to};
}

static void
s_warning_add (ff_walk_t *walk, const char *text)
{
    FF_CHECK (walk->warning_count < FF_WALK_MAX_WARNINGS);
    snprintf (walk->warnings[walk->warning_count++], sizeof walk->warnings[0], "%s", text);
}

static void
s_walk_free (ff_walk_t **walk_p)
{
    ff_walk_t *walk = *walk_p;
    if (!walk)
        return;
    for (int f = 0; f < FF_RIG_MAX_FEET; f++)
        free (walk->feet[f].keys);
    free (walk->body.keys);
    for (int n = 0; n < FF_RIG_MAX_NODES; n++)
        free (walk->nodes[n].keys);
    free (walk->steps);
    free (walk);
    *walk_p = NULL;
}

//  A walk's tracks as the writers order them (docs/output-formats.md): the
//  feet, the body, the upper body's nodes. Written here, not taken from the
//  writers, so the tests say the order themselves.
static int
s_tracks (const ff_walk_t *walk)
{
    return walk->rig.foot_count + 1 + walk->node_count;
}

static const ff_track_t *
s_track (const ff_walk_t *walk, int t)
{
    int feet = walk->rig.foot_count;
    return t < feet ? &walk->feet[t] : t == feet ? &walk->body : &walk->nodes[t - feet - 1];
}

static const char *
s_track_name (const ff_walk_t *walk, int t)
{
    int feet = walk->rig.foot_count;
    return t < feet    ? walk->rig.feet[t].name
           : t == feet ? walk->rig.body_name
                       : walk->rig.nodes[t - feet - 1].name;
}

//  Give a walk an upper body, as a natural walk of a rig declaring one has
//  it: a pelvis riding on the body, a left arm swinging, a chest with no
//  keys (written as a keyless foot is) and a knee target per foot, each
//  keyed at every `every` frames of the body's range.
static void
s_add_upper_body (ff_walk_t *walk, int every)
{
    ff_rig_t *rig = &walk->rig;
    static const struct
    {
        const char *name;
        ff_node_role_t role;
        int side;
    } parts[] = {
        {"pelvis", FF_NODE_PELVIS, 0}, {"rig:chest", FF_NODE_CHEST, 0}, {"L_arm", FF_NODE_ARM, 1}};
    rig->node_count = 0;
    for (size_t p = 0; p < sizeof parts / sizeof parts[0]; p++) {
        ff_rig_node_t *node = &rig->nodes[rig->node_count++];
        *node = (ff_rig_node_t){.role = parts[p].role, .side = parts[p].side, .foot = -1};
        snprintf (node->name, sizeof node->name, "%s", parts[p].name);
    }
    for (int f = 0; f < rig->foot_count && f < 4; f++) {
        ff_rig_node_t *node = &rig->nodes[rig->node_count++];
        *node = (ff_rig_node_t){.role = FF_NODE_KNEE, .foot = f};
        snprintf (node->name, sizeof node->name, "knee_%d", f);
    }
    walk->node_count = rig->node_count;
    for (int n = 0; n < walk->node_count; n++) {
        if (rig->nodes[n].role == FF_NODE_CHEST)
            continue;
        for (double frame = walk->start_frame; frame <= walk->end_frame; frame += every) {
            double u = (frame - walk->start_frame) / (walk->end_frame - walk->start_frame);
            ff_vec3 pos = ff_v3 (0.1 * n, 1 + 0.01 * n + 0.02 * sin (7 * u), u + 0.001 * n);
            s_track_add (&walk->nodes[n], frame, pos, ff_v3 (3 * sin (5 * u) + n, 10 * u, -n));
        }
    }
}

static void
s_rig_foot (ff_rig_t *rig, const char *name, ff_vec3 rest, int group)
{
    ff_foot_t *foot = &rig->feet[rig->foot_count++];
    snprintf (foot->name, sizeof foot->name, "%s", name);
    foot->rest = rest;
    foot->group = group;
}

//  The golden walk: a biped on a gentle slope (height 0.05 z). The left foot
//  lifts at 1, peaks at 7, lands at 13 and stays planted to 25; the right
//  foot stands from 1 to 13 (a planted hold), then swings, turning 5
//  degrees, and lands at 25.
static ff_walk_t *
s_walk_small (void)
{
    ff_walk_t *walk = (ff_walk_t *) calloc (1, sizeof (ff_walk_t));
    FF_CHECK (walk);
    //  the thesis' key pattern (lift, mid, land; spline tangents in MEL and
    //  .anim): the natural style's keys are tested on generated walks
    walk->style = FF_STYLE_THESIS;
    snprintf (walk->terrain, sizeof walk->terrain, "%s",
              "9c1f0e2b7d4a6358e1b0c9d8f7a6e5d4c3b2a1908f7e6d5c4b3a291807f6e5d4");
    ff_rig_t *rig = &walk->rig;
    snprintf (rig->name, sizeof rig->name, "biped_test");
    snprintf (rig->body_name, sizeof rig->body_name, "hips");
    rig->pivot = ff_v3 (0, 0.95, 0);
    rig->forward = ff_v3 (0, 0, 1);
    rig->up = ff_v3 (0, 1, 0);
    s_rig_foot (rig, "foot_l", ff_v3 (0.1, 0, 0), 0);
    s_rig_foot (rig, "foot_r", ff_v3 (-0.1, 0, 0), 1);
    rig->group_count = 2;
    snprintf (rig->groups[0], sizeof rig->groups[0], "left");
    snprintf (rig->groups[1], sizeof rig->groups[1], "right");
    rig->step_length = 0.5;
    rig->step_height = 0.125;
    rig->foot_radius = 0.05;
    rig->clearance = 0.02;
    rig->max_angle = 60;
    walk->fps = 24;
    walk->start_frame = 1;
    walk->end_frame = 25;
    walk->frames_per_step = 12;
    walk->steps_done = 2;

    ff_vec3 tilt = ff_v3 (-2.8624, 0, 0);
    ff_track_t *left = &walk->feet[0], *right = &walk->feet[1];
    s_track_add (left, 1, ff_v3 (0.1, 0, 0), tilt);
    s_track_add (left, 7, ff_v3 (0.1, 0.1375, 0.25), tilt);
    s_track_add (left, 13, ff_v3 (0.1, 0.025, 0.5), tilt);
    s_track_add (left, 25, ff_v3 (0.1, 0.025, 0.5), tilt);
    s_track_add (right, 1, ff_v3 (-0.1, 0, 0), tilt);
    s_track_add (right, 13, ff_v3 (-0.1, 0, 0), tilt);
    s_track_add (right, 19, ff_v3 (-0.1, 0.15, 0.5), ff_v3 (-2.8624, 2.5, 0));
    s_track_add (right, 25, ff_v3 (-0.1, 0.05, 1), ff_v3 (-2.8624, 5, 0));
    s_track_add (&walk->body, 1, ff_v3 (0, 0.95, 0), ff_v3 (0, 0, 0));
    s_track_add (&walk->body, 13, ff_v3 (0, 0.9625, 0.25), ff_v3 (0, 0, 0));
    s_track_add (&walk->body, 25, ff_v3 (0, 0.9875, 0.75), ff_v3 (0, 2.5, 0));
    s_step_add (walk, 0, ff_v3 (0.1, 0, 0), ff_v3 (0.1, 0.1375, 0.25), ff_v3 (0.1, 0.025, 0.5), 1,
                13);
    s_step_add (walk, 1, ff_v3 (-0.1, 0, 0), ff_v3 (-0.1, 0.15, 0.5), ff_v3 (-0.1, 0.05, 1), 13,
                25);
    s_warning_add (walk, "step 2: foot \"foot_r\" landed 0.031 m from its target");
    s_warning_add (walk, "step 2: 3 samples < 0.02 m under the swing & mid raised (C:\\walks)");
    return walk;
}

//  A synthetic walk the way the generator keys one: `feet` feet on a circle
//  of diameter `size` around `origin`, in two alternating groups; each step
//  moves one group `stride` along +Z with a lift, a mid and a land key, and
//  a planted foot keeps identical keys. Heights follow the hills of `hills`
//  when given. Frames per step is odd on purpose (mid keys at half frames).
typedef struct
{
    int feet, steps;
    double size, stride;
    ff_vec3 origin;
    const ff_gen_options_t *hills;
    uint64_t seed;
} s_synth_t;

static double
s_ground (const s_synth_t *synth, double x, double z)
{
    return synth->hills ? ff_gen_hills_height (synth->hills, x, z) : 0.02 * sin (3 * x + z);
}

static ff_walk_t *
s_walk_synth (const s_synth_t *synth)
{
    ff_rng_t rng = {synth->seed};
    ff_walk_t *walk = (ff_walk_t *) calloc (1, sizeof (ff_walk_t));
    FF_CHECK (walk);
    walk->style = FF_STYLE_THESIS; //  three keys a swing, as the thesis keys them
    snprintf (walk->terrain, sizeof walk->terrain, "%064x", 0xabc);
    ff_rig_t *rig = &walk->rig;
    snprintf (rig->name, sizeof rig->name, "synth_%d", synth->feet);
    snprintf (rig->body_name, sizeof rig->body_name, "rig:body");
    rig->forward = ff_v3 (0, 0, 1);
    rig->up = ff_v3 (0, 1, 0);
    rig->step_length = synth->stride;
    rig->group_count = 2;
    ff_vec3 pos[FF_RIG_MAX_FEET];
    for (int f = 0; f < synth->feet; f++) {
        char name[32];
        snprintf (name, sizeof name, "rig:leg_%d|ik", f);
        double angle = 2 * FF_PI * (f + 0.5) / synth->feet;
        ff_vec3 rest = ff_v3 (0.5 * synth->size * cos (angle), 0, 0.5 * synth->size * sin (angle));
        s_rig_foot (rig, name, rest, f % 2);
        pos[f] = ff_v3_add (synth->origin, rest);
        pos[f].y = synth->origin.y + s_ground (synth, pos[f].x, pos[f].z);
        s_track_add (&walk->feet[f], 1, pos[f], ff_v3 (0, 0, 0));
    }
    int frames = 9;
    walk->fps = 30;
    walk->start_frame = 1;
    walk->frames_per_step = frames;
    walk->end_frame = 1 + frames * synth->steps;
    walk->steps_done = synth->steps;
    for (int s = 0; s < synth->steps; s++) {
        double from = 1 + frames * s, to = from + frames;
        ff_vec3 centre = ff_v3 (0, 0, 0);
        for (int f = 0; f < synth->feet; f++) {
            ff_track_t *track = &walk->feet[f];
            if (f % 2 == s % 2) {
                if (track->keys[track->count - 1].frame < from)
                    s_track_add (track, from, pos[f], track->keys[track->count - 1].rot);
                ff_vec3 end =
                    ff_v3_add (pos[f], ff_v3 (ff_rng_range (&rng, -0.05, 0.05) * synth->stride, 0,
                                              synth->stride));
                end.y = synth->origin.y + s_ground (synth, end.x, end.z);
                ff_vec3 mid = ff_v3_lerp (pos[f], end, 0.5);
                mid.y += 0.25 * synth->stride;
                ff_vec3 rot = ff_v3 (ff_rng_range (&rng, -10, 10), ff_rng_range (&rng, -5, 5), 0);
                s_track_add (track, (from + to) / 2, mid, rot);
                s_track_add (track, to, end, rot);
                s_step_add (walk, f, pos[f], mid, end, from, to);
                pos[f] = end;
            }
            centre = ff_v3_madd (centre, pos[f], 1.0 / synth->feet);
        }
        if (s == 0)
            s_track_add (&walk->body, 1, ff_v3_add (synth->origin, ff_v3 (0, synth->size, 0)),
                         ff_v3 (0, 0, 0));
        s_track_add (&walk->body, to, ff_v3_add (centre, ff_v3 (0, synth->size, 0)),
                     ff_v3 (0, 0.5 * s, 0));
    }
    for (int f = 0; f < synth->feet; f++) {
        ff_track_t *track = &walk->feet[f];
        if (track->keys[track->count - 1].frame < walk->end_frame)
            s_track_add (track, walk->end_frame, pos[f], track->keys[track->count - 1].rot);
    }
    return walk;
}

static int
s_total_keys (const ff_walk_t *walk)
{
    int keys = 0;
    for (int t = 0; t < s_tracks (walk); t++)
        keys += s_track (walk, t)->count;
    return keys;
}

//  -------------------------------------------------------------------------
//  Writing, and golden files

typedef enum
{
    S_MEL,
    S_ANIM,
    S_CSV,
    S_SVG
} s_kind_t;

static int
s_write_into (s_kind_t kind, const ff_walk_t *walk, const ff_grid_t *grid, ff_buf_t *out)
{
    switch (kind) {
        case S_MEL:
            return ff_write_mel (walk, out);
        case S_ANIM:
            return ff_write_anim (walk, out);
        case S_CSV:
            return ff_write_csv (walk, out);
        default:
            return ff_write_svg (walk, grid, out);
    }
}

//  The whole output (the caller frees it).
static char *
s_write (s_kind_t kind, const ff_walk_t *walk, const ff_grid_t *grid)
{
    ff_buf_t out;
    ff_buf_init (&out, 0);
    FF_CHECK_INT (s_write_into (kind, walk, grid, &out), 0);
    FF_CHECK (!out.failed && out.data);
    FF_CHECK_INT (strlen (out.data), out.length);
    return ff_buf_take (&out, NULL);
}

static char *
s_read_file (const char *path, size_t *length)
{
    FILE *file = fopen (path, "rb");
    FF_CHECK_MSG (file, "cannot open %s: %s (regenerate with FF_UPDATE_GOLDEN=1)", path,
                  strerror (errno));
    FF_CHECK (fseek (file, 0, SEEK_END) == 0);
    long size = ftell (file);
    FF_CHECK (size >= 0 && fseek (file, 0, SEEK_SET) == 0);
    char *data = (char *) malloc ((size_t) size + 1);
    FF_CHECK (data && fread (data, 1, (size_t) size, file) == (size_t) size);
    data[size] = '\0';
    fclose (file);
    *length = (size_t) size;
    return data;
}

static void
s_write_file (const char *path, const char *text)
{
    FILE *file = fopen (path, "wb");
    FF_CHECK_MSG (file, "cannot write %s: %s", path, strerror (errno));
    FF_CHECK (fwrite (text, 1, strlen (text), file) == strlen (text));
    FF_CHECK (fclose (file) == 0);
}

//  Compare text with tests/data/golden/NAME byte for byte, or write the
//  golden when FF_UPDATE_GOLDEN is set.
static void
s_golden (const char *name, const char *text)
{
    char relative[128];
    snprintf (relative, sizeof relative, "golden/%s", name);
    const char *path = ff_test_data (relative);
    const char *update = getenv ("FF_UPDATE_GOLDEN");
    if (update && *update && strcmp (update, "0") != 0) {
        s_write_file (path, text);
        fprintf (stderr, "    wrote %s\n", path);
        return;
    }
    size_t length;
    char *golden = s_read_file (path, &length);
    if (length != strlen (text) || memcmp (golden, text, length) != 0) {
        const char *scratch = ff_test_path (name);
        s_write_file (scratch, text);
        int line = 1;
        size_t i = 0;
        while (golden[i] && golden[i] == text[i]) {
            if (golden[i] == '\n')
                line++;
            i++;
        }
        ff_test_fail (__FILE__, __LINE__,
                      "%s differs from the golden at line %d (written: %s; regenerate with "
                      "FF_UPDATE_GOLDEN=1 if the change is intended)",
                      name, line, scratch);
    }
    free (golden);
}

static size_t
s_count (const char *text, const char *fragment)
{
    size_t count = 0, length = strlen (fragment);
    for (const char *p = strstr (text, fragment); p; p = strstr (p + length, fragment))
        count++;
    return count;
}

//  -------------------------------------------------------------------------
//  Goldens

void
test_writers_golden_mel (void)
{
    ff_walk_t *walk = s_walk_small ();
    char *mel = s_write (S_MEL, walk, NULL);
    s_golden ("walk_small.mel", mel);
    free (mel);
    s_walk_free (&walk);
}

void
test_writers_golden_anim (void)
{
    ff_walk_t *walk = s_walk_small ();
    char *anim = s_write (S_ANIM, walk, NULL);
    s_golden ("walk_small.anim", anim);
    free (anim);
    s_walk_free (&walk);
}

void
test_writers_golden_csv (void)
{
    ff_walk_t *walk = s_walk_small ();
    char *csv = s_write (S_CSV, walk, NULL);
    s_golden ("walk_small.csv", csv);
    free (csv);
    s_walk_free (&walk);
}

//  -------------------------------------------------------------------------
//  MEL

//  NULL when the MEL's brackets, braces, parens and backticks balance and
//  every string literal closes on its own line; else what is wrong.
static const char *
s_mel_unbalanced (const char *text)
{
    char stack[256];
    int depth = 0, backticks = 0;
    for (const char *p = text; *p; p++) {
        if (p[0] == '/' && p[1] == '/') {
            while (*p && *p != '\n')
                p++;
            if (!*p)
                break;
            continue;
        }
        if (*p == '"') {
            for (p++; *p != '"'; p++) {
                if (*p == '\0' || *p == '\n')
                    return "a string literal does not close on its line";
                if (*p == '\\' && p[1])
                    p++;
            }
            continue;
        }
        if (*p == '`')
            backticks++;
        else if (*p == '(' || *p == '[' || *p == '{') {
            if (depth == (int) sizeof stack)
                return "nesting too deep";
            stack[depth++] = *p;
        } else if (*p == ')' || *p == ']' || *p == '}') {
            char open = *p == ')' ? '(' : *p == ']' ? '[' : '{';
            if (depth == 0 || stack[--depth] != open)
                return "a closing bracket does not match";
        } else if ((unsigned char) *p < 0x20 && *p != '\n' && *p != '\t')
            return "a control character outside a string";
    }
    if (depth != 0)
        return "brackets left open";
    return backticks % 2 ? "an odd number of backticks" : NULL;
}

//  Where fragment first (or last) occurs; -1 when it does not.
static long
s_first (const char *text, const char *fragment)
{
    const char *p = strstr (text, fragment);
    return p ? p - text : -1;
}

static long
s_last (const char *text, const char *fragment)
{
    long last = -1;
    for (const char *p = strstr (text, fragment); p; p = strstr (p + 1, fragment))
        last = p - text;
    return last;
}

//  The shape every MEL output must have, whatever the walk.
static void
s_check_mel_shape (const ff_walk_t *walk, const char *mel)
{
    const char *problem = s_mel_unbalanced (mel);
    FF_CHECK_MSG (!problem, "MEL is not balanced: %s", problem);
    FF_CHECK_INT (s_count (mel, "undoInfo -openChunk"), 1);
    FF_CHECK_INT (s_count (mel, "undoInfo -closeChunk"), 1);
    long exists = s_first (mel, "objExists"), error = s_first (mel, "error (");
    long open = s_first (mel, "undoInfo -openChunk"), close = s_first (mel, "undoInfo -closeChunk");
    long first_key = s_first (mel, "setKeyframe"), last_key = s_last (mel, "setKeyframe");
    long units = s_first (mel, "currentUnit -linear \"m\"");
    FF_CHECK (exists >= 0 && error > exists && open > error);
    FF_CHECK (units > open && first_key > units && last_key < close);
    FF_CHECK (s_last (mel, "keyTangent") < close);
    FF_CHECK (s_first (mel, "currentUnit -linear $ffLinear") < close);
    FF_CHECK (mel[0] == '/' && strstr (mel, "\n{\n") && strstr (mel, "\n}\n"));
    FF_CHECK_INT (s_count (mel, "setKeyframe -time"), 6 * s_total_keys (walk));
    //  Every node keyed is in the existence check, and keyed in the chunk
    //  six times a key; a node without keys is neither checked nor keyed.
    for (int n = 0; n < s_tracks (walk); n++) {
        const ff_track_t *track = s_track (walk, n);
        char quoted[80];
        snprintf (quoted, sizeof quoted, "\"%s\"", s_track_name (walk, n));
        long listed = s_first (mel, quoted);
        FF_CHECK (track->count == 0 || (listed >= 0 && listed < exists));
        const char *tangent = walk->style == FF_STYLE_NATURAL ? "linear" : "spline";
        char keyed[128];
        snprintf (keyed, sizeof keyed, "-inTangentType %s -outTangentType %s \"%s\";\n", tangent,
                  tangent, s_track_name (walk, n));
        FF_CHECK_INT (s_count (mel, keyed), 6 * track->count);
    }
}

static bool
s_same_key (const ff_key_t *a, const ff_key_t *b)
{
    const double va[6] = {a->pos.x, a->pos.y, a->pos.z, a->rot.x, a->rot.y, a->rot.z};
    const double vb[6] = {b->pos.x, b->pos.y, b->pos.z, b->rot.x, b->rot.y, b->rot.z};
    for (int c = 0; c < 6; c++)
        if ((float) ff_number_snap (va[c]) != (float) ff_number_snap (vb[c]))
            return false; //  as the writers compare them: snapped (ff_number_snap)
    return true;
}

//  The tangent line the MEL must hold for one side of a planted hold.
static void
s_hold_line (char *line, size_t size, double frame, const char *side, const char *node)
{
    snprintf (line, size,
              "    keyTangent -edit -time %g -attribute \"translateX\" -attribute \"translateY\" "
              "-attribute \"translateZ\" -attribute \"rotateX\" -attribute \"rotateY\" "
              "-attribute \"rotateZ\" -lock false -%sTangentType linear \"%s\";\n",
              frame, side, node);
}

//  Every planted hold (two identical keys in a row) has linear facing
//  tangents, and nothing else is made linear.
static void
s_check_mel_holds (const ff_walk_t *walk, const char *mel)
{
    size_t holds = 0;
    for (int f = 0; f < walk->rig.foot_count; f++) {
        const ff_track_t *track = &walk->feet[f];
        for (int k = 0; k + 1 < track->count; k++) {
            if (!s_same_key (&track->keys[k], &track->keys[k + 1]))
                continue;
            char line[512];
            s_hold_line (line, sizeof line, track->keys[k].frame, "out", walk->rig.feet[f].name);
            FF_CHECK_CONTAINS (mel, line);
            s_hold_line (line, sizeof line, track->keys[k + 1].frame, "in", walk->rig.feet[f].name);
            FF_CHECK_CONTAINS (mel, line);
            holds++;
        }
    }
    for (int k = 0; k + 1 < walk->body.count; k++)
        holds += s_same_key (&walk->body.keys[k], &walk->body.keys[k + 1]);
    FF_CHECK_INT (s_count (mel, "keyTangent -edit"), 2 * holds);
}

void
test_writers_mel_checks_before_keying_in_one_undo (void)
{
    ff_walk_t *walk = s_walk_small ();
    char *mel = s_write (S_MEL, walk, NULL);
    s_check_mel_shape (walk, mel);
    s_check_mel_holds (walk, mel);
    //  Both holds of the golden walk: left planted 13..25, right 1..13.
    FF_CHECK_CONTAINS (mel, "-time 13 -attribute \"translateX\"");
    FF_CHECK_INT (s_count (mel, "keyTangent -edit"), 4);
    //  The warnings, escaped, after the keys; the header names the walk.
    FF_CHECK_CONTAINS (mel, "    warning \"step 2: foot \\\"foot_r\\\" landed 0.031 m from its "
                            "target\";\n");
    FF_CHECK_CONTAINS (mel, "(C:\\\\walks)\";\n");
    FF_CHECK (s_first (mel, "warning \"step 2") > s_first (mel, "undoInfo -closeChunk"));
    FF_CHECK_CONTAINS (mel, "// terrain 9c1f0e2b7d4a6358");
    FF_CHECK_CONTAINS (mel, "24 fps, frames 1 to 25, 2 steps");
    FF_CHECK_CONTAINS (mel, "Euler XYZ");
    FF_CHECK_CONTAINS (mel, "`currentUnit -query -time` != \"film\"");
    free (mel);
    s_walk_free (&walk);

    //  Synthetic walks of every size keep the same shape.
    for (int feet = 1; feet <= 8; feet++) {
        s_synth_t synth = {feet, 1 + feet, 1.0, 0.4, ff_v3 (0, 0, 0), NULL, (uint64_t) feet};
        walk = s_walk_synth (&synth);
        mel = s_write (S_MEL, walk, NULL);
        s_check_mel_shape (walk, mel);
        s_check_mel_holds (walk, mel);
        FF_CHECK_CONTAINS (mel, "!= \"ntsc\"");
        free (mel);
        s_walk_free (&walk);
    }
}

//  The scene's time unit is checked against the walk's rate under every
//  name Maya has for it: a 29.97 fps walk in a drop-frame scene is not
//  warned about; a 23.976 fps one has one name only.
void
test_writers_mel_accepts_drop_frame_time_units (void)
{
    ff_walk_t *walk = s_walk_small ();
    walk->fps = (float) 29.97;
    char *mel = s_write (S_MEL, walk, NULL);
    FF_CHECK_CONTAINS (mel, "if (`currentUnit -query -time` != \"29.97fps\" && "
                            "`currentUnit -query -time` != \"29.97df\")\n");
    free (mel);
    walk->fps = (float) 59.94;
    mel = s_write (S_MEL, walk, NULL);
    FF_CHECK_CONTAINS (mel, "!= \"59.94fps\" && `currentUnit -query -time` != \"59.94df\")");
    free (mel);
    walk->fps = (float) 23.976;
    mel = s_write (S_MEL, walk, NULL);
    FF_CHECK_CONTAINS (mel, "if (`currentUnit -query -time` != \"23.976fps\")\n");
    FF_CHECK (!strstr (mel, "df\""));
    free (mel);
    s_walk_free (&walk);
}

//  Numbers in MEL never use an exponent, and read back to the keys' float32
//  values; hostile warning text cannot break the script.
void
test_writers_mel_numbers_and_hostile_text (void)
{
    ff_walk_t *walk = s_walk_small ();
    walk->feet[0].keys[1].pos = ff_v3 (1.5e-07, -3e-05, 2.5e+12);
    walk->feet[0].keys[1].rot = ff_v3 (-1e+20, 1e-30, 0.5);
    walk->warning_count = 0;
    s_warning_add (walk, "new\nline \"quoted\" back\\slash\ttab \x01 end");
    s_warning_add (walk, "\"); deleteUI -all; print (\"");
    char *mel = s_write (S_MEL, walk, NULL);
    s_check_mel_shape (walk, mel);
    const double expect[6] = {1.5e-07, -3e-05, 2.5e+12, -1e+20, 1e-30, 0.5};
    const char *attrs[6] = {"translateX", "translateY", "translateZ",
                            "rotateX",    "rotateY",    "rotateZ"};
    for (int c = 0; c < 6; c++) {
        char prefix[96];
        snprintf (prefix, sizeof prefix, "setKeyframe -time 7 -attribute \"%s\" -value ", attrs[c]);
        const char *at = strstr (mel, prefix);
        FF_CHECK_MSG (at, "no key for %s at frame 7", attrs[c]);
        const char *number = at + strlen (prefix);
        size_t length = strcspn (number, " ");
        FF_CHECK_MSG (memchr (number, 'e', length) == NULL, "%.*s has an exponent", (int) length,
                      number);
        double value;
        FF_CHECK (ff_parse_double (number, length, &value));
        FF_CHECK_MSG ((float) value == (float) ff_number_snap (expect[c]), "%.*s != %g",
                      (int) length, number, expect[c]);
    }
    FF_CHECK_CONTAINS (mel,
                       "    warning \"new\\nline \\\"quoted\\\" back\\\\slash\\ttab   end\";\n");
    FF_CHECK_CONTAINS (mel, "    warning \"\\\"); deleteUI -all; print (\\\"\";\n");
    free (mel);
    s_walk_free (&walk);
}

//  -------------------------------------------------------------------------
//  .anim

//  Check every anim curve against the walk: the line's fields, an animData
//  block, one key line per key in ascending time with the key's value, and
//  tangents linear exactly on the facing sides of planted holds (thesis) or
//  everywhere (natural).
static void
s_check_anim (const ff_walk_t *walk, const char *anim)
{
    FF_CHECK (strncmp (anim, "animVersion 1.1;\nmayaVersion ", 29) == 0);
    FF_CHECK_CONTAINS (anim, "\nlinearUnit m;\nangularUnit deg;\nstartTime ");
    static const char *leaves[6] = {"translateX", "translateY", "translateZ",
                                    "rotateX",    "rotateY",    "rotateZ"};
    int curves = 0;
    const char *p = anim;
    while ((p = strstr (p, "\nanim "))) {
        p++;
        char full[64], leaf[64], node[80];
        int depth, children, index, used = 0;
        if (sscanf (p, "anim %63s %63s %79s %d %d %d;%n", full, leaf, node, &depth, &children,
                    &index, &used)
            != 6) {
            FF_CHECK_MSG (sscanf (p, "anim %79s 0 0 0;", node) == 1, "bad anim line: %.60s", p);
            continue;
        }
        FF_CHECK (used > 0 && depth == 0 && children == 0 && index >= 0 && index < 6);
        FF_CHECK_STR (leaf, leaves[index]);
        FF_CHECK (strstr (full, leaf) && strchr (full, '.'));
        const ff_track_t *track = NULL;
        for (int n = 0; n < s_tracks (walk) && !track; n++)
            if (strcmp (node, s_track_name (walk, n)) == 0)
                track = s_track (walk, n);
        FF_CHECK_MSG (track, "anim line for an unknown node %s", node);
        const char *block = strchr (p, '\n') + 1;
        FF_CHECK (strncmp (block, "animData {\n  input time;\n  output ", 34) == 0);
        FF_CHECK (strncmp (block + 34, index < 3 ? "linear;" : "angular;", index < 3 ? 7 : 8) == 0);
        const char *keys = strstr (block, "  keys {\n");
        FF_CHECK (keys && keys < strstr (block, "\n}\n"));
        const char *line = keys + 9;
        double last_time = -INFINITY;
        for (int k = 0; k < track->count; k++) {
            double time, value;
            char in[16], out[16];
            int locked, weight, breakdown;
            FF_CHECK_MSG (sscanf (line, " %lf %lf %15s %15s %d %d %d;", &time, &value, in, out,
                                  &locked, &weight, &breakdown)
                              == 7,
                          "%s %s: key line %d is malformed: %.40s", node, leaf, k, line);
            FF_CHECK (time > last_time);
            last_time = time;
            const ff_key_t *key = &track->keys[k];
            const double v[6] = {key->pos.x, key->pos.y, key->pos.z,
                                 key->rot.x, key->rot.y, key->rot.z};
            FF_CHECK ((float) time == (float) key->frame
                      && (float) value == (float) ff_number_snap (v[index]));
            //  a natural walk is linear everywhere, as if held on both sides
            bool natural = walk->style == FF_STYLE_NATURAL;
            bool hold_before = natural || (k > 0 && s_same_key (&track->keys[k - 1], key));
            bool hold_after =
                natural || (k + 1 < track->count && s_same_key (key, &track->keys[k + 1]));
            FF_CHECK_STR (in, hold_before ? "linear" : "spline");
            FF_CHECK_STR (out, hold_after ? "linear" : "spline");
            FF_CHECK_INT (locked, hold_before == hold_after);
            FF_CHECK (weight == 1 && breakdown == 0);
            line = strchr (line, '\n') + 1;
        }
        FF_CHECK_MSG (strncmp (line, "  }\n}\n", 6) == 0, "%s %s: more key lines than keys", node,
                      leaf);
        curves++;
    }
    int expect = 0;
    for (int n = 0; n < s_tracks (walk); n++)
        expect += 6 * (s_track (walk, n)->count > 0);
    FF_CHECK_INT (curves, expect);
}

void
test_writers_anim_curves_match_tracks (void)
{
    ff_walk_t *walk = s_walk_small ();
    char *anim = s_write (S_ANIM, walk, NULL);
    s_check_anim (walk, anim);
    FF_CHECK_CONTAINS (anim, "\ntimeUnit film;\n");
    FF_CHECK_CONTAINS (anim, "\nstartTime 1;\nendTime 25;\n");
    FF_CHECK_CONTAINS (anim, "anim rotate.rotateZ rotateZ hips 0 0 5;\n");
    free (anim);
    s_walk_free (&walk);

    static const struct
    {
        double fps;
        const char *unit;
    } units[] = {{24, "film"},    {25, "pal"},          {30, "ntsc"}, {48, "show"},
                 {50, "palf"},    {60, "ntscf"},        {15, "game"}, {12, "12fps"},
                 {120, "120fps"}, {23.976, "23.976fps"}};
    for (size_t u = 0; u < sizeof units / sizeof units[0]; u++) {
        s_synth_t synth = {2 + (int) u, 5, 0.5, 0.3, ff_v3 (1, 2, 3), NULL, u};
        walk = s_walk_synth (&synth);
        walk->fps = units[u].fps;
        anim = s_write (S_ANIM, walk, NULL);
        s_check_anim (walk, anim);
        char line[64];
        snprintf (line, sizeof line, "\ntimeUnit %s;\n", units[u].unit);
        FF_CHECK_CONTAINS (anim, line);
        free (anim);
        s_walk_free (&walk);
    }
    //  A node without keys keeps its place in the paste order.
    s_synth_t synth = {3, 2, 0.5, 0.3, ff_v3 (0, 0, 0), NULL, 7};
    walk = s_walk_synth (&synth);
    walk->feet[1].count = 0;
    anim = s_write (S_ANIM, walk, NULL);
    s_check_anim (walk, anim);
    FF_CHECK_CONTAINS (anim, "\nanim rig:leg_1|ik 0 0 0;\nanim translate.translateX");
    free (anim);
    s_walk_free (&walk);
}

//  -------------------------------------------------------------------------
//  CSV

//  Split a CSV row into fields (no quoting needed for rig names); returns
//  the count.
static int
s_csv_fields (char *row, char *fields[], int most)
{
    int count = 0;
    for (char *field = row;; count++) {
        if (count == most)
            return -1;
        fields[count] = field;
        char *comma = strchr (field, ',');
        if (!comma)
            return count + 1;
        *comma = '\0';
        field = comma + 1;
    }
}

static void
s_check_csv (const ff_walk_t *walk, char *csv)
{
    const char *header = "kind,name,frame,tx,ty,tz,rx,ry,rz\n";
    FF_CHECK (strncmp (csv, header, strlen (header)) == 0);
    FF_CHECK_INT (s_count (csv, "\n"), s_total_keys (walk) + 1);
    FF_CHECK (csv[strlen (csv) - 1] == '\n');
    char *row = csv + strlen (header);
    for (int n = 0; n < s_tracks (walk); n++) {
        bool body = n == walk->rig.foot_count;
        const ff_track_t *track = s_track (walk, n);
        const ff_rig_node_t *node =
            n > walk->rig.foot_count ? &walk->rig.nodes[n - walk->rig.foot_count - 1] : NULL;
        for (int k = 0; k < track->count; k++) {
            char *end = strchr (row, '\n');
            FF_CHECK (end);
            *end = '\0';
            char *fields[16];
            FF_CHECK_INT (s_csv_fields (row, fields, 16), 9);
            FF_CHECK_STR (fields[0], node   ? ff_node_role_name (node->role)
                                     : body ? "body"
                                            : "foot");
            FF_CHECK_STR (fields[1], s_track_name (walk, n));
            const ff_key_t *key = &track->keys[k];
            const double v[7] = {key->frame, key->pos.x, key->pos.y, key->pos.z,
                                 key->rot.x, key->rot.y, key->rot.z};
            for (int i = 0; i < 7; i++) {
                double value;
                FF_CHECK_MSG (ff_parse_double (fields[2 + i], strlen (fields[2 + i]), &value),
                              "field %d is not a number: %s", 2 + i, fields[2 + i]);
                FF_CHECK_MSG ((float) value == (float) ff_number_snap (v[i]), "%s != %.9g",
                              fields[2 + i], v[i]);
            }
            row = end + 1;
        }
    }
    FF_CHECK (*row == '\0');
}

void
test_writers_csv_rows_read_back (void)
{
    ff_walk_t *walk = s_walk_small ();
    char *csv = s_write (S_CSV, walk, NULL);
    s_check_csv (walk, csv);
    free (csv);
    s_walk_free (&walk);
    for (int feet = 1; feet <= 12; feet += 3) {
        s_synth_t synth = {feet, 7, 2.0, 1.1, ff_v3 (-50, 3, 1000), NULL, 100 + (uint64_t) feet};
        walk = s_walk_synth (&synth);
        csv = s_write (S_CSV, walk, NULL);
        s_check_csv (walk, csv);
        free (csv);
        s_walk_free (&walk);
    }
}

//  -------------------------------------------------------------------------
//  SVG

static bool
s_name_char (char c)
{
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-'
           || c == '_' || c == ':' || c == '.';
}

//  Check one entity reference at p (just after '&'); returns its length.
static size_t
s_entity (const char *p)
{
    static const char *named[] = {"amp;", "lt;", "gt;", "quot;", "apos;"};
    for (size_t i = 0; i < 5; i++)
        if (strncmp (p, named[i], strlen (named[i])) == 0)
            return strlen (named[i]);
    if (p[0] == '#') {
        size_t n = 1;
        while (p[n] >= '0' && p[n] <= '9')
            n++;
        if (n > 1 && p[n] == ';')
            return n + 1;
    }
    return 0;
}

//  A tiny well-formedness checker: NULL when every tag closes in order,
//  attribute values are quoted, '&' starts an entity, no control
//  characters, one root element named svg. Else what is wrong.
static const char *
s_xml_malformed (const char *text)
{
    char stack[32][32];
    int depth = 0, roots = 0;
    const char *p = text;
    if (strncmp (p, "<?xml ", 6) == 0) {
        p = strstr (p, "?>");
        if (!p)
            return "unterminated XML declaration";
        p += 2;
    }
    while (*p) {
        unsigned char c = (unsigned char) *p;
        if (c < 0x20 && c != '\n' && c != '\t' && c != '\r')
            return "a control character";
        if (c == '&') {
            size_t n = s_entity (p + 1);
            if (!n)
                return "a bare '&'";
            p += 1 + n;
            continue;
        }
        if (c != '<') {
            if (depth == 0 && c != '\n' && c != ' ')
                return "text outside the root";
            p++;
            continue;
        }
        if (strncmp (p, "<!--", 4) == 0) {
            p = strstr (p, "-->");
            if (!p)
                return "unterminated comment";
            p += 3;
            continue;
        }
        bool closing = p[1] == '/';
        const char *name = p + (closing ? 2 : 1);
        size_t length = 0;
        while (s_name_char (name[length]))
            length++;
        if (length == 0 || length >= sizeof stack[0])
            return "a bad tag name";
        const char *q = name + length;
        bool quoted = false;
        while (*q && (quoted || *q != '>')) {
            if (*q == '"')
                quoted = !quoted;
            else if (*q == '<')
                return "'<' inside a tag";
            else if (*q == '&' && quoted && !s_entity (q + 1))
                return "a bare '&' in an attribute";
            else if (!quoted && *q == '=' && q[1] != '"')
                return "an unquoted attribute";
            q++;
        }
        if (!*q)
            return "an unterminated tag";
        bool empty = q[-1] == '/';
        if (closing) {
            if (depth == 0 || strncmp (stack[depth - 1], name, length) != 0
                || stack[depth - 1][length] != '\0')
                return "a closing tag that does not match";
            depth--;
        } else if (!empty) {
            if (depth == 32)
                return "too deep";
            if (depth == 0 && (roots++ || length != 3 || strncmp (name, "svg", 3) != 0))
                return "not one svg root";
            memcpy (stack[depth], name, length);
            stack[depth++][length] = '\0';
        }
        p = q + 1;
    }
    return depth ? "elements left open" : roots == 1 ? NULL : "no root";
}

//  The text of the element starting with `start` up to its first "</g>".
static char *
s_group (const char *svg, const char *start)
{
    const char *from = strstr (svg, start);
    FF_CHECK_MSG (from, "no %s", start);
    const char *to = strstr (from, "</g>");
    FF_CHECK (to);
    char *group = strndup (from, (size_t) (to - from));
    FF_CHECK (group);
    return group;
}

//  Terrain dots: zero-length segments in the terrain paths.
static size_t
s_terrain_dots (const char *svg)
{
    size_t dots = 0;
    for (const char *p = strstr (svg, "<path class=\"t\""); p;
         p = strstr (p + 1, "<path class=\"t\"")) {
        const char *end = strstr (p, "/>");
        FF_CHECK (end);
        for (const char *d = strstr (p, "h0"); d && d < end; d = strstr (d + 2, "h0"))
            dots++;
    }
    return dots;
}

//  The cx, cy of every circle in a group; returns how many.
static int
s_circles (const char *group, double *xs, double *ys, int most)
{
    int count = 0;
    for (const char *p = strstr (group, "<circle"); p; p = strstr (p + 1, "<circle")) {
        FF_CHECK (count < most);
        FF_CHECK (sscanf (strstr (p, "cx=\""), "cx=\"%lf\"", &xs[count]) == 1);
        FF_CHECK (sscanf (strstr (p, "cy=\""), "cy=\"%lf\"", &ys[count]) == 1);
        count++;
    }
    return count;
}

//  What every SVG must hold: well-formed, self-contained, one circle per
//  landing in each panel, a legend naming every foot.
static void
s_check_svg (const ff_walk_t *walk, const char *svg)
{
    const char *problem = s_xml_malformed (svg);
    FF_CHECK_MSG (!problem, "SVG is not well-formed: %s", problem);
    FF_CHECK (!strstr (svg, "href") && !strstr (svg, "<script") && !strstr (svg, "url(http"));
    FF_CHECK (!strstr (svg, "<image") && !strstr (svg, "@import"));
    static const char *panels[2] = {"<g id=\"top\"", "<g id=\"side\""};
    for (int i = 0; i < 2; i++) {
        char *group = s_group (svg, panels[i]);
        FF_CHECK_INT (s_count (group, "<circle"), walk->step_count);
        FF_CHECK_INT (s_count (group, "<path class=\"s\""), walk->step_count);
        free (group);
    }
    char *legend = s_group (svg, "<g id=\"legend\"");
    for (int f = 0; f < walk->rig.foot_count; f++) {
        char name[80];
        snprintf (name, sizeof name, ">%s</text>", walk->rig.feet[f].name);
        FF_CHECK_CONTAINS (legend, name);
    }
    free (legend);
    FF_CHECK_CONTAINS (svg, walk->rig.name);
}

void
test_writers_svg_is_well_formed (void)
{
    ff_walk_t *walk = s_walk_small ();
    char *svg = s_write (S_SVG, walk, NULL);
    s_check_svg (walk, svg);
    FF_CHECK_INT (s_terrain_dots (svg), 0);
    FF_CHECK_CONTAINS (svg, "2 warnings");
    FF_CHECK_CONTAINS (svg, "3 samples &lt; 0.02 m under the swing &amp; mid raised");
    FF_CHECK_CONTAINS (svg, "foot &quot;foot_r&quot;");
    FF_CHECK_CONTAINS (svg, "terrain 9c1f0e2b7d4a,");
    FF_CHECK_CONTAINS (svg, "<polyline class=\"b\"");
    FF_CHECK_INT (s_count (svg, "<rect class=\"o\""), 2 * walk->rig.foot_count);
    free (svg);

    //  Hostile warnings, many of them, and 64 feet: still well-formed.
    walk->warning_count = 0;
    for (int w = 0; w < FF_WALK_MAX_WARNINGS; w++)
        s_warning_add (walk, "<script>alert('x')</script> & ]]> \x01\x1f \"q\"");
    svg = s_write (S_SVG, walk, NULL);
    s_check_svg (walk, svg);
    FF_CHECK_CONTAINS (svg, "and 92 more");
    free (svg);
    s_walk_free (&walk);
    s_synth_t synth = {FF_RIG_MAX_FEET, 4, 1.0, 0.3, ff_v3 (0, 0, 0), NULL, 64};
    walk = s_walk_synth (&synth);
    svg = s_write (S_SVG, walk, NULL);
    s_check_svg (walk, svg);
    free (svg);
    s_walk_free (&walk);

    //  A walk with no keys at all, or a single point, still draws.
    walk = (ff_walk_t *) calloc (1, sizeof (ff_walk_t));
    FF_CHECK (walk);
    svg = s_write (S_SVG, walk, NULL);
    s_check_svg (walk, svg);
    free (svg);
    s_rig_foot (&walk->rig, "alone", ff_v3 (0, 0, 0), 0);
    s_track_add (&walk->feet[0], 1, ff_v3 (5, 5, 5), ff_v3 (0, 0, 0));
    svg = s_write (S_SVG, walk, NULL);
    s_check_svg (walk, svg);
    free (svg);
    s_walk_free (&walk);
}

//  Hills of a given size, sampled at a given separation, and their grid.
static ff_grid_t *
s_hills_grid (ff_gen_options_t *options, double size, double separation)
{
    *options = ff_gen_options_default ();
    options->size = size;
    options->separation = separation;
    options->height = 0.04 * size;
    options->seed = 5;
    ff_err_t err;
    ff_terrain_t *terrain = ff_terrain_generate (FF_GEN_HILLS, options, &err);
    FF_CHECK_MSG (terrain, "%s", err.message);
    ff_grid_t *grid = ff_grid_new (&terrain, NULL, &err);
    FF_CHECK_MSG (grid, "%s", err.message);
    return grid;
}

//  A natural walk as the engine makes one: a biped over small hills.
static ff_walk_t *
s_walk_natural (ff_grid_t **grid)
{
    ff_gen_options_t hills;
    *grid = s_hills_grid (&hills, 12, 0.05);
    ff_rig_t rig;
    ff_err_t err;
    FF_CHECK_MSG (ff_rig_template (&rig, FF_RIG_BIPED, 1.0, &err) == 0, "%s", err.message);
    ff_walk_params_t params = ff_walk_params_default ();
    params.steps = 4;
    params.has_at = true;
    params.at = ff_v3 (0, 2, -3);
    ff_walk_t *walk = ff_walk_generate (*grid, &rig, &params, &err);
    FF_CHECK_MSG (walk, "%s", err.message);
    FF_CHECK (walk->style == FF_STYLE_NATURAL && walk->steps_done == 4);
    return walk;
}

//  A natural walk plays linearly in Maya: every key of every channel has
//  linear tangents on both sides, from setKeyframe itself (no keyTangent
//  edits after), and in .anim; nothing is spline.
void
test_writers_natural_keys_linear_in_maya (void)
{
    ff_grid_t *grid;
    ff_walk_t *walk = s_walk_natural (&grid);
    int keys = s_total_keys (walk);
    char *mel = s_write (S_MEL, walk, NULL);
    s_check_mel_shape (walk, mel);
    FF_CHECK_INT (s_count (mel, "setKeyframe "), 6 * keys);
    FF_CHECK_INT (s_count (mel, " -inTangentType linear -outTangentType linear \""), 6 * keys);
    FF_CHECK (!strstr (mel, "spline") && !strstr (mel, "keyTangent"));
    free (mel);
    char *anim = s_write (S_ANIM, walk, NULL);
    s_check_anim (walk, anim);
    FF_CHECK_INT (s_count (anim, " linear linear 1 1 0;\n"), 6 * keys);
    FF_CHECK (!strstr (anim, "spline"));
    free (anim);
    ff_walk_destroy (&walk);
    ff_grid_destroy (&grid);
}

//  A natural walk's SVG: in each panel a polyline per swing (its played
//  path) and a sole's outline per landing, no thesis curves or circles.
void
test_writers_svg_draws_natural_soles (void)
{
    ff_grid_t *grid;
    ff_walk_t *walk = s_walk_natural (&grid);
    char *svg = s_write (S_SVG, walk, grid);
    const char *problem = s_xml_malformed (svg);
    FF_CHECK_MSG (!problem, "SVG is not well-formed: %s", problem);
    static const char *panels[2] = {"<g id=\"top\"", "<g id=\"side\""};
    for (int i = 0; i < 2; i++) {
        char *group = s_group (svg, panels[i]);
        FF_CHECK_INT (s_count (group, "<polygon class=\"l\""), walk->step_count);
        FF_CHECK_INT (s_count (group, "<polyline class=\"s\""), walk->step_count);
        FF_CHECK_INT (s_count (group, "<circle"), 0);
        FF_CHECK_INT (s_count (group, "<path class=\"s\""), 0);
        free (group);
    }
    FF_CHECK_CONTAINS (svg, "outlines are the soles at landings");
    free (svg);
    ff_walk_destroy (&walk);
    ff_grid_destroy (&grid);
}

void
test_writers_svg_caps_terrain_dots (void)
{
    bool quick = ff_test_quick ();
    double size = quick ? 20 : 50, separation = quick ? 0.1 : 0.05;
    ff_gen_options_t hills;
    ff_grid_t *grid = s_hills_grid (&hills, size, separation);
    s_synth_t synth = {4, 16, 0.6, 0.05 * size, ff_v3 (0, 0, -0.4 * size), &hills, 9};
    ff_walk_t *walk = s_walk_synth (&synth);
    char *svg = s_write (S_SVG, walk, grid);
    s_check_svg (walk, svg);
    size_t dots = s_terrain_dots (svg);
    FF_CHECK_MSG (dots <= S_SVG_MAX_DOTS && dots > S_SVG_MAX_DOTS / 2,
                  "%zu terrain dots from %zu samples", dots, ff_grid_count (grid));
    FF_CHECK_CONTAINS (svg, ">terrain height along up</text>");
    FF_CHECK_MSG (strlen (svg) < 600 * 1024, "the SVG is %zu bytes", strlen (svg));
    free (svg);
    s_walk_free (&walk);
    ff_grid_destroy (&grid);
}

//  The landings spread across most of the top panel, inside it, whether the
//  walk is a 0.3 m hexapod's or crosses a 50 m hill.
void
test_writers_svg_fills_the_panel_at_any_scale (void)
{
    ff_gen_options_t hills;
    ff_grid_t *grid = s_hills_grid (&hills, 60, ff_test_quick () ? 0.5 : 0.25);
    static const struct
    {
        double size, stride;
        ff_vec3 origin;
        bool on_hills;
    } cases[] = {
        {0.3, 0.05, {0, 0, 0}, false},
        {0.3, 0.05, {1e4, -200, 3e4}, false},
        {1.0, 2.5, {0, 0, -20}, true},
    };
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        s_synth_t synth = {6,
                           16,
                           cases[c].size,
                           cases[c].stride,
                           cases[c].origin,
                           cases[c].on_hills ? &hills : NULL,
                           c};
        ff_walk_t *walk = s_walk_synth (&synth);
        char *svg = s_write (S_SVG, walk, cases[c].on_hills ? grid : NULL);
        s_check_svg (walk, svg);
        char *top = s_group (svg, "<g id=\"top\"");
        double xs[256], ys[256];
        int count = s_circles (top, xs, ys, 256);
        double lo = INFINITY, hi = -INFINITY;
        for (int i = 0; i < count; i++) {
            FF_CHECK (xs[i] >= 24 && xs[i] <= 24 + 564 && ys[i] >= 72 && ys[i] <= 72 + 520);
            lo = fmin (lo, xs[i]);
            hi = fmax (hi, xs[i]);
        }
        FF_CHECK_MSG (hi - lo > 0.6 * 564, "case %zu: landings span %.1f px of 564", c, hi - lo);
        free (top);
        free (svg);
        s_walk_free (&walk);
    }
    ff_grid_destroy (&grid);
}

//  -------------------------------------------------------------------------
//  The upper body's nodes

//  A walk whose rig declares an upper body carries each node's track after
//  the body's: in MEL checked and keyed in the one chunk, linear; in .anim a
//  curve set per node (a keyless node listed, as a keyless foot is); in CSV
//  rows whose kind is the node's role. The SVG draws no node. A thesis walk
//  has no node tracks, whatever its rig declares: every writer writes what
//  it writes for the rig without nodes.
void
test_writers_upper_body_nodes (void)
{
    static const s_kind_t kinds[4] = {S_MEL, S_ANIM, S_CSV, S_SVG};
    ff_walk_t *walk = s_walk_small ();
    walk->style = FF_STYLE_NATURAL;
    char *plain[4], *upper[4];
    for (int k = 0; k < 4; k++)
        plain[k] = s_write (kinds[k], walk, NULL);
    s_add_upper_body (walk, 2);
    FF_CHECK_INT (walk->node_count, 5);
    for (int k = 0; k < 4; k++)
        upper[k] = s_write (kinds[k], walk, NULL);
    const char *mel = upper[0], *anim = upper[1];
    s_check_mel_shape (walk, mel);
    s_check_anim (walk, anim);
    char *rows = strdup (upper[2]); //  s_check_csv cuts its rows apart
    FF_CHECK (rows);
    s_check_csv (walk, rows);
    free (rows);
    //  MEL: the header names the nodes on the rig's line (the fourth line
    //  stays the summary), the check lists every keyed node, the nodes are
    //  keyed after the body, all in the chunk, and the count says them
    FF_CHECK_CONTAINS (mel, "\n// rig biped_test: body hips, feet foot_l foot_r, nodes pelvis "
                            "rig:chest L_arm knee_0 knee_1\n// 24 fps, frames 1 to 25, 2 steps\n");
    FF_CHECK_CONTAINS (mel,
                       "    string $ffNodes[] = {\"foot_l\", \"foot_r\", \"hips\", \"pelvis\", "
                       "\"L_arm\", \"knee_0\", \"knee_1\"};\n");
    FF_CHECK (!strstr (mel, "-value 0 -inTangentType linear -outTangentType linear \"rig:chest\""));
    FF_CHECK (s_first (mel, "linear \"pelvis\";") > s_last (mel, "linear \"hips\";"));
    FF_CHECK (s_first (mel, "linear \"knee_0\";") > s_last (mel, "linear \"L_arm\";"));
    FF_CHECK (s_last (mel, "linear \"knee_1\";") < s_first (mel, "undoInfo -closeChunk"));
    FF_CHECK (!strstr (mel, "keyTangent"));
    char keyed[64];
    snprintf (keyed, sizeof keyed, "print \"Footfall: keyed %d keys, frames 1 to 25",
              s_total_keys (walk));
    FF_CHECK_CONTAINS (mel, keyed);
    //  .anim: after the body's curves, the nodes' in the rig's order
    FF_CHECK_CONTAINS (anim, "\nanim rig:chest 0 0 0;\nanim translate.translateX translateX "
                             "L_arm 0 0 0;\n");
    FF_CHECK (s_first (anim, " pelvis 0 0 0;") > s_last (anim, " hips 0 0 5;"));
    FF_CHECK (s_first (anim, " knee_1 0 0 0;") > s_last (anim, " knee_0 0 0 5;"));
    //  CSV: the role is the kind
    FF_CHECK_CONTAINS (upper[2], "\nbody,hips,25,");
    FF_CHECK_CONTAINS (upper[2], "\npelvis,pelvis,1,");
    FF_CHECK_CONTAINS (upper[2], "\narm,L_arm,25,");
    FF_CHECK_CONTAINS (upper[2], "\nknee,knee_1,1,");
    FF_CHECK (!strstr (upper[2], "rig:chest"));
    //  SVG: no node drawn
    FF_CHECK_STR (upper[3], plain[3]);
    //  A thesis walk: no node tracks, the bytes of the rig without nodes
    walk->style = FF_STYLE_THESIS;
    walk->node_count = 0;
    ff_walk_t *bare = s_walk_small ();
    for (int k = 0; k < 4; k++) {
        char *with = s_write (kinds[k], walk, NULL), *without = s_write (kinds[k], bare, NULL);
        FF_CHECK_STR (with, without);
        free (with);
        free (without);
        free (plain[k]);
        free (upper[k]);
    }
    s_walk_free (&bare);
    s_walk_free (&walk);

    //  Walks of every size, with an upper body keyed every third frame
    for (int feet = 1; feet <= 6; feet++) {
        s_synth_t synth = {feet, 2 + feet, 1.0, 0.4, ff_v3 (0, 0, 0), NULL, 40 + (uint64_t) feet};
        walk = s_walk_synth (&synth);
        s_add_upper_body (walk, 3);
        char *text = s_write (S_MEL, walk, NULL);
        s_check_mel_shape (walk, text);
        s_check_mel_holds (walk, text);
        free (text);
        text = s_write (S_ANIM, walk, NULL);
        s_check_anim (walk, text);
        free (text);
        text = s_write (S_CSV, walk, NULL);
        s_check_csv (walk, text);
        //  too small a buffer for the nodes' rows fails cleanly
        ff_buf_t out;
        ff_buf_init (&out, strlen (text) - 1);
        FF_CHECK_INT (ff_write_csv (walk, &out), -1);
        FF_CHECK (out.failed);
        ff_buf_free (&out);
        free (text);
        s_walk_free (&walk);
    }
}

//  -------------------------------------------------------------------------
//  Limits

//  Every writer, given a buffer too small for its output, returns -1 and
//  holds no more than the limit; given exactly enough, the same bytes.
void
test_writers_fail_cleanly_when_the_limit_is_small (void)
{
    ff_gen_options_t hills;
    ff_grid_t *grid = s_hills_grid (&hills, 4, 0.1);
    ff_walk_t *walk = s_walk_small ();
    for (int kind = S_MEL; kind <= S_SVG; kind++) {
        char *full = s_write ((s_kind_t) kind, walk, grid);
        size_t length = strlen (full);
        size_t limits[] = {1, 2, 17, 100, length / 3, length / 2, length - 1};
        for (size_t l = 0; l < sizeof limits / sizeof limits[0]; l++) {
            ff_buf_t out;
            ff_buf_init (&out, limits[l]);
            FF_CHECK_INT (s_write_into ((s_kind_t) kind, walk, grid, &out), -1);
            FF_CHECK (out.failed && out.length <= limits[l]);
            ff_buf_free (&out);
        }
        ff_buf_t out;
        ff_buf_init (&out, length);
        FF_CHECK_INT (s_write_into ((s_kind_t) kind, walk, grid, &out), 0);
        FF_CHECK (out.length == length && memcmp (out.data, full, length) == 0);
        ff_buf_free (&out);
        free (full);
    }
    //  Through the dispatcher, the error names the limit.
    ff_buf_t out;
    ff_buf_init (&out, 64);
    ff_err_t err;
    FF_CHECK_INT (ff_walk_write (walk, FF_FORMAT_MEL, NULL, &out, &err), -1);
    FF_CHECK_INT (err.code, FF_ELIMIT);
    FF_CHECK_CONTAINS (err.message, "mel");
    ff_buf_free (&out);
    s_walk_free (&walk);
    ff_grid_destroy (&grid);
}
