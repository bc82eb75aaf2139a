/*  ff_write_anim.c - the walk in Maya's ASCII .anim format (animImportExport).

    The grammar is Autodesk's "anim file format" (version 1.1): a header
    (animVersion, mayaVersion, timeUnit, linearUnit, angularUnit, startTime,
    endTime), then one curve per animated attribute:

        anim translate.translateX translateX foot_l 0 0 0;
        animData {
          input time;
          output linear;
          weighted 0;
          preInfinity constant;
          postInfinity constant;
          keys {
            1 0.1 spline linear 0 1 0;
          }
        }

    The three numbers after the node are the clipboard's addressing info
    (MAnimCurveClipboardItem): the node's row in its hierarchy, its number of
    children, and the attribute's index among the node's curves. Footfall's
    nodes (IK handles or foot controls, the body, the upper body's locators)
    are independent: each is a root (row 0) with no animated children (0),
    and its six channels are indexed 0..5. The importer pastes the curves
    onto the selected objects in the order the nodes appear here: feet in
    rig order, then the body, then the upper body's nodes in the rig's order
    (a curve set per node, as for the body). A node without keys is still
    listed (`anim NODE 0 0 0;`) so the order holds.

    Key lines are "time value inTangent outTangent tanLocked weightLocked
    breakdown". A natural walk's tangents are linear on every key, both
    sides (its keys were chosen for linear playback, ff_walk_keys.h, so the
    imported curves play the engine's path within its key_tolerance). A
    thesis walk's are spline, except linear on both facing sides of a
    planted hold (two identical keys), which keeps the hold flat; a key
    whose two sides differ is written unlocked. Values are metres and
    degrees (linearUnit m, angularUnit deg), numbers as ff_format_number
    writes them.
*/
#include "ff_number.h"
#include "ff_version.h"
#include "ff_writers.h"

#include <math.h>
#include <string.h>


typedef struct
{
    const char *full, *leaf, *output;
} s_channel_t;

static const s_channel_t s_channels[6] = {{"translate.translateX", "translateX", "linear"},
                                          {"translate.translateY", "translateY", "linear"},
                                          {"translate.translateZ", "translateZ", "linear"},
                                          {"rotate.rotateX", "rotateX", "angular"},
                                          {"rotate.rotateY", "rotateY", "angular"},
                                          {"rotate.rotateZ", "rotateZ", "angular"}};

//  A key's value on one channel, in s_channels' order, snapped as every
//  writer snaps it (ff_number_snap).
static double
s_channel (const ff_key_t *key, int channel)
{
    const ff_vec3 *v = channel < 3 ? &key->pos : &key->rot;
    int axis = channel % 3;
    return ff_number_snap (axis == 0 ? v->x : axis == 1 ? v->y : v->z);
}

//  True when two keys are the same pose as written (float32 precision).
static bool
s_same_pose (const ff_key_t *a, const ff_key_t *b)
{
    for (int c = 0; c < 6; c++)
        if ((float) s_channel (a, c) != (float) s_channel (b, c))
            return false;
    return true;
}

//  Maya's name for a time unit of fps frames a second: the named units, or
//  the "<N>fps" form Maya uses for the others ("12fps", "23.976fps"; whole
//  numbers spelled as integers, never "1.2e+02fps").
static void
s_time_unit (ff_buf_t *out, double fps)
{
    static const struct
    {
        double fps;
        const char *name;
    } units[] = {{15, "game"}, {24, "film"}, {25, "pal"},  {30, "ntsc"},
                 {48, "show"}, {50, "palf"}, {60, "ntscf"}};
    for (size_t u = 0; u < sizeof units / sizeof units[0]; u++)
        if (fps == units[u].fps) {
            ff_buf_puts (out, units[u].name);
            return;
        }
    if (fps == floor (fps) && fps >= 1 && fps <= 1e6)
        ff_buf_printf (out, "%.0ffps", fps);
    else {
        ff__write_number (out, fps);
        ff_buf_puts (out, "fps");
    }
}

//  Comment text: control characters become spaces so a comment stays on
//  its line.
static void
s_comment_text (ff_buf_t *out, const char *text)
{
    for (const unsigned char *c = (const unsigned char *) text; *c; c++)
        ff_buf_append (out, *c < 0x20 || *c == 0x7f ? (const unsigned char *) " " : c, 1);
}

//  The header lines Maya requires (animVersion first), then comments naming
//  the walk. Units are metres and degrees; time is the walk's frame rate.
static void
s_header (const ff_walk_t *walk, ff_buf_t *out)
{
    ff_buf_puts (out, "animVersion 1.1;\nmayaVersion 2020;\ntimeUnit ");
    s_time_unit (out, walk->fps);
    ff_buf_puts (out, ";\nlinearUnit m;\nangularUnit deg;\nstartTime ");
    ff__write_number (out, walk->start_frame);
    ff_buf_puts (out, ";\nendTime ");
    ff__write_number (out, walk->end_frame);
    ff_buf_puts (out, ";\n// Footfall " FF_VERSION " walk: terrain ");
    s_comment_text (out, walk->terrain);
    ff_buf_puts (out, ", rig ");
    s_comment_text (out, walk->rig.name);
    ff_buf_printf (out, ", %d steps\n", walk->steps_done);
    ff_buf_puts (out, "// rotations are Euler XYZ angles in degrees (rotate order xyz)\n");
}

//  The tangent type of one side of key k: linear for a natural walk; for a
//  thesis walk linear when the neighbour on that side is the same pose (a
//  planted hold), spline otherwise.
static const char *
s_tangent (const ff_walk_t *walk, const ff_track_t *track, int k, int side)
{
    if (walk->style == FF_STYLE_NATURAL)
        return "linear";
    int other = k + side;
    if (other < 0 || other >= track->count)
        return "spline";
    return s_same_pose (&track->keys[k], &track->keys[other]) ? "linear" : "spline";
}

//  One curve: the anim line, then its animData block with every key.
static void
s_curve (ff_buf_t *out, const ff_walk_t *walk, const char *node, const ff_track_t *track,
         int channel)
{
    const s_channel_t *ch = &s_channels[channel];
    ff_buf_printf (out,
                   "anim %s %s %s 0 0 %d;\nanimData {\n  input time;\n  output %s;\n"
                   "  weighted 0;\n  preInfinity constant;\n  postInfinity constant;\n"
                   "  keys {\n",
                   ch->full, ch->leaf, node, channel, ch->output);
    for (int k = 0; k < track->count && !out->failed; k++) {
        const char *in = s_tangent (walk, track, k, -1);
        const char *outside = s_tangent (walk, track, k, +1);
        ff_buf_puts (out, "    ");
        ff__write_number (out, track->keys[k].frame);
        ff_buf_puts (out, " ");
        ff__write_number (out, s_channel (&track->keys[k], channel));
        ff_buf_puts (out, " ");
        ff_buf_puts (out, in);
        ff_buf_puts (out, " ");
        ff_buf_puts (out, outside);
        ff_buf_puts (out, strcmp (in, outside) == 0 ? " 1 1 0;\n" : " 0 1 0;\n");
    }
    ff_buf_puts (out, "  }\n}\n");
}

//  Returns 0, or -1 when the buffer's limit was reached (out->failed).
int
ff_write_anim (const ff_walk_t *walk, ff_buf_t *out)
{
    s_header (walk, out);
    for (int n = 0; n < ff__walk_track_count (walk) && !out->failed; n++) {
        const char *node = ff__walk_track_name (walk, n);
        const ff_track_t *track = ff__walk_track (walk, n);
        if (track->count == 0)
            ff_buf_printf (out, "anim %s 0 0 0;\n", node);
        for (int c = 0; c < 6 && track->count > 0; c++)
            s_curve (out, walk, node, track, c);
    }
    return out->failed ? -1 : 0;
}
