/*  ff_write_mel.c - the walk as a MEL script an artist sources in Maya.

    The script is a single block, so none of its variables leaks into the
    artist's session. Before it keys anything it checks every node it will
    key (each foot, the body and each upper-body node with keys): the node
    exists (objExists), its name is unique, and each of its six channels
    exists and is unlocked. Every problem is collected and reported
    in one `error`, which stops the script: a walk is applied whole or not at
    all. The keys then go into one undo chunk, so one undo removes the walk.

    Values are metres and degrees, whatever units the scene uses: the chunk
    sets Maya's current linear and angular units, keys, and restores them
    (Maya reads every numeric command argument in the current units). Frames
    stay frames; the script warns when the scene's time unit is not the
    walk's. A natural walk's keys all get linear tangents, in and out
    (setKeyframe's -inTangentType/-outTangentType): its keys were chosen
    for linear playback (ff_walk_keys.h), so Maya then plays the engine's
    path within the walk's key_tolerance. A thesis walk's keys get spline
    tangents, except around planted holds: between two identical keys the
    facing tangents are made linear (and unlocked from their other side),
    which keeps the hold exactly flat in Maya's interpolation. The walk's
    own warnings come last, as `warning` lines.

    Numbers are ff_format_number's digits spelled without an exponent
    (1.5e-07 is written 0.00000015, 1e+01 is written 10), so that no MEL
    parser has to guess.
*/
#include "ff_version.h"
#include "ff_writers.h"
#include "ff_number.h"

#include <stdlib.h>
#include <string.h>


//  The channels keyed on every node, in the order they are written.
static const char *s_channels[6] = {"translateX", "translateY", "translateZ",
                                    "rotateX",    "rotateY",    "rotateZ"};

//  A key's six channel values, in s_channels' order, snapped as every
//  writer snaps them (ff_number_snap).
static double
s_channel (const ff_key_t *key, int channel)
{
    const ff_vec3 *v = channel < 3 ? &key->pos : &key->rot;
    int axis = channel % 3;
    return ff_number_snap (axis == 0 ? v->x : axis == 1 ? v->y : v->z);
}

//  True when two keys are the same pose as written (float32 precision):
//  the segment between them is a planted hold and must stay flat.
static bool
s_same_pose (const ff_key_t *a, const ff_key_t *b)
{
    for (int c = 0; c < 6; c++)
        if ((float) s_channel (a, c) != (float) s_channel (b, c))
            return false;
    return true;
}

//  Write a number as ff_format_number spells it, but with any exponent
//  expanded into plain digits: "1.5e-07" becomes "0.00000015". Returns the
//  buffer's status.
static int
s_number (ff_buf_t *out, double value)
{
    char text[FF_NUMBER_MAX];
    ff_format_number (text, value);
    char *e = strchr (text, 'e');
    if (!e)
        return ff_buf_puts (out, text);
    *e = '\0';
    int exponent = atoi (e + 1);
    const char *mantissa = text;
    if (*mantissa == '-') {
        ff_buf_puts (out, "-");
        mantissa++;
    }
    //  The mantissa's digits without the point, and where the point goes.
    char digits[FF_NUMBER_MAX];
    int count = 0, point = 0;
    for (const char *c = mantissa; *c; c++) {
        if (*c == '.')
            point = count;
        else
            digits[count++] = *c;
    }
    if (!strchr (mantissa, '.'))
        point = count;
    point += exponent;
    if (point <= 0) {
        ff_buf_puts (out, "0.");
        for (int z = 0; z < -point; z++)
            ff_buf_puts (out, "0");
        return ff_buf_append (out, digits, (size_t) count);
    }
    for (int i = 0; i < point || i < count; i++) {
        if (i == point)
            ff_buf_puts (out, ".");
        ff_buf_append (out, i < count ? &digits[i] : "0", 1);
    }
    return out->failed ? -1 : 0;
}

//  Write text as a MEL string literal: quoted, with quotes and backslashes
//  escaped and control characters spelled out or replaced by spaces, so that
//  no warning text can end the string or the line early.
static void
s_string (ff_buf_t *out, const char *text)
{
    ff_buf_puts (out, "\"");
    for (const unsigned char *c = (const unsigned char *) text; *c; c++) {
        if (*c == '"')
            ff_buf_puts (out, "\\\"");
        else if (*c == '\\')
            ff_buf_puts (out, "\\\\");
        else if (*c == '\n')
            ff_buf_puts (out, "\\n");
        else if (*c == '\t')
            ff_buf_puts (out, "\\t");
        else if (*c < 0x20 || *c == 0x7f)
            ff_buf_puts (out, " ");
        else
            ff_buf_append (out, c, 1);
    }
    ff_buf_puts (out, "\"");
}

//  Write text inside a // comment: control characters become spaces, so the
//  comment cannot spill onto a line of code.
static void
s_comment_text (ff_buf_t *out, const char *text)
{
    for (const unsigned char *c = (const unsigned char *) text; *c; c++)
        ff_buf_append (out, *c < 0x20 || *c == 0x7f ? (const unsigned char *) " " : c, 1);
}

//  Maya's name for a time unit of fps frames a second: the named units, or
//  the "<N>fps" form Maya uses for the others.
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
    s_number (out, fps);
    ff_buf_puts (out, "fps");
}

//  Whether Maya has a drop-frame time unit of this rate too ("29.97df" and
//  "59.94df", beside "29.97fps" and "59.94fps"): a broadcast scene set to
//  it runs at the walk's rate, and is not warned about.
static bool
s_has_drop_frame (double fps)
{
    return (float) fps == 29.97f || (float) fps == 59.94f;
}

//  The node a track keys: the feet, the body, then the upper body's nodes
//  (ff__walk_track's order).
static const char *
s_node_name (const ff_walk_t *walk, int node)
{
    return ff__walk_track_name (walk, node);
}

static const ff_track_t *
s_node_track (const ff_walk_t *walk, int node)
{
    return ff__walk_track (walk, node);
}

//  The comment block that names the walk: version, terrain, rig, timing,
//  and the units and rotation convention an artist needs to read the keys.
static void
s_header (const ff_walk_t *walk, ff_buf_t *out)
{
    const ff_rig_t *rig = &walk->rig;
    ff_buf_puts (out, "// Footfall " FF_VERSION " walk (MEL format 1)\n// terrain ");
    s_comment_text (out, walk->terrain);
    ff_buf_puts (out, "\n// rig ");
    s_comment_text (out, rig->name);
    ff_buf_puts (out, ": body ");
    s_comment_text (out, rig->body_name);
    ff_buf_puts (out, ", feet");
    for (int f = 0; f < rig->foot_count; f++) {
        ff_buf_puts (out, " ");
        s_comment_text (out, rig->feet[f].name);
    }
    //  on the same line: tools read the fourth line as the walk's summary
    for (int n = rig->foot_count + 1; n < ff__walk_track_count (walk); n++) {
        ff_buf_puts (out, n == rig->foot_count + 1 ? ", nodes " : " ");
        s_comment_text (out, s_node_name (walk, n));
    }
    ff_buf_puts (out, "\n// ");
    s_number (out, walk->fps);
    ff_buf_puts (out, " fps, frames ");
    s_number (out, walk->start_frame);
    ff_buf_puts (out, " to ");
    s_number (out, walk->end_frame);
    ff_buf_printf (out, ", %d steps\n", walk->steps_done);
    ff_buf_puts (out,
                 "// translate in metres; rotate as Euler XYZ angles in degrees (rotate order\n"
                 "// xyz, Maya's default). Source this file in Maya (File > Source Script).\n");
}

//  The rig fields that declare the walk's upper-body nodes, for the hint
//  below: "pelvis, head and arms fields and each foot's knee".
static void
s_node_fields (const ff_walk_t *walk, ff_buf_t *out)
{
    const ff_rig_t *rig = &walk->rig;
    const char *fields[FF_NODE_ROLE_COUNT];
    int count = 0;
    bool knees = false;
    for (int n = 0; n < walk->node_count && n < rig->node_count; n++) {
        ff_node_role_t role = rig->nodes[n].role;
        const char *field = role == FF_NODE_ARM ? "arms" : ff_node_role_name (role);
        if (role == FF_NODE_KNEE)
            knees = true;
        else if (count == 0 || strcmp (fields[count - 1], field) != 0)
            fields[count++] = field;
    }
    for (int f = 0; f < count; f++)
        ff_buf_printf (out, "%s%s", f == 0 ? "" : f + 1 < count ? ", " : " and ", fields[f]);
    ff_buf_puts (out, count == 0 ? "" : count == 1 ? " field" : " fields");
    ff_buf_puts (out, !knees ? "" : count ? " and each foot's knee" : "each foot's knee");
}

//  A walk that keys upper-body nodes: when one of them is not in the scene,
//  the error says how to have them, or how to do without them (a template
//  walk keys its template's nodes, which a scene set up before them lacks).
//  The nodes come from the MEL tool's Character Setup (its Upper body boxes,
//  for a body and feet of the rig's names); a rig without its node fields,
//  or the thesis style, keys the feet and the body only.
static void
s_upper_hint (const ff_walk_t *walk, ff_buf_t *out)
{
    const ff_rig_t *rig = &walk->rig;
    int listed = 0;
    for (int n = rig->foot_count + 1; n < ff__walk_track_count (walk); n++) {
        if (s_node_track (walk, n)->count == 0)
            continue;
        ff_buf_puts (out, listed++ ? ", " : "    string $ffUpper[] = {");
        s_string (out, s_node_name (walk, n));
    }
    if (listed == 0)
        return;
    ff_rig_template_t kind;
    bool from_template = ff_rig_template_from_name (rig->name, &kind) == 0;
    ff_buf_puts (out, "};\n"
                      "    int $ffUpperMissing = 0;\n"
                      "    for ($ffNode in $ffUpper)\n"
                      "        if (!`objExists $ffNode`)\n"
                      "            $ffUpperMissing = 1;\n"
                      "    if ($ffUpperMissing)\n"
                      "        $ffProblems += ");
    ff_buf_t hint;
    ff_buf_init (&hint, 0);
    ff_buf_puts (&hint, "\nThe rig's upper-body nodes are missing (a natural walk keys them too)."
                        " Make them with the Footfall tool's Character Setup: its Upper body "
                        "boxes build a locator for each, named after the body or its foot as "
                        "the rig names them. Or walk a rig without them: ");
    if (from_template)
        ff_buf_printf (&hint, "footfall rig template %s -o rig.json, delete its ", rig->name);
    else
        ff_buf_puts (&hint, "delete the rig file's ");
    s_node_fields (walk, &hint);
    ff_buf_puts (&hint, from_template ? ", and walk with --rig rig.json" : ", and walk again");
    ff_buf_puts (&hint, " (or with --style thesis, which keys the feet and the body only).");
    if (hint.failed)
        out->failed = true;
    else
        s_string (out, hint.data);
    ff_buf_free (&hint);
    ff_buf_puts (out, ";\n");
}

//  The checks that run before anything is keyed: every node exists and is
//  unique, every channel exists and is unlocked. One error lists them all,
//  and when an upper-body node is missing, how to have it or do without.
static void
s_checks (const ff_walk_t *walk, ff_buf_t *out)
{
    ff_buf_puts (out, "{\n    string $ffNodes[] = {");
    int listed = 0;
    for (int n = 0; n < ff__walk_track_count (walk); n++) {
        if (s_node_track (walk, n)->count == 0)
            continue;
        ff_buf_puts (out, listed++ ? ", " : "");
        s_string (out, s_node_name (walk, n));
    }
    ff_buf_puts (out, "};\n    string $ffAttrs[] = {");
    for (int c = 0; c < 6; c++)
        ff_buf_printf (out, "%s\"%s\"", c ? ", " : "", s_channels[c]);
    ff_buf_puts (out,
                 "};\n"
                 "    string $ffNode;\n"
                 "    string $ffAttr;\n"
                 "    string $ffPlug;\n"
                 "    string $ffProblems = \"\";\n"
                 "    for ($ffNode in $ffNodes) {\n"
                 "        if (!`objExists $ffNode`) {\n"
                 "            $ffProblems += \"\\n  \" + $ffNode + \" does not exist\";\n"
                 "            continue;\n"
                 "        }\n"
                 "        if (size (`ls $ffNode`) > 1) {\n"
                 "            $ffProblems += \"\\n  \" + $ffNode + \" names more than one node\";\n"
                 "            continue;\n"
                 "        }\n"
                 "        for ($ffAttr in $ffAttrs) {\n"
                 "            $ffPlug = $ffNode + \".\" + $ffAttr;\n"
                 "            if (!`attributeQuery -node $ffNode -exists $ffAttr`)\n"
                 "                $ffProblems += \"\\n  \" + $ffPlug + \" does not exist\";\n"
                 "            else if (`getAttr -lock $ffPlug`)\n"
                 "                $ffProblems += \"\\n  \" + $ffPlug + \" is locked\";\n"
                 "        }\n"
                 "    }\n");
    s_upper_hint (walk, out);
    ff_buf_puts (out,
                 "    if ($ffProblems != \"\")\n"
                 "        error (\"Footfall: nothing was keyed:\" + $ffProblems);\n"
                 "    for ($ffNode in $ffNodes)\n"
                 "        if (`attributeQuery -node $ffNode -exists \"rotateOrder\"`)\n"
                 "            if (`getAttr ($ffNode + \".rotateOrder\")` != 0)\n"
                 "                warning (\"Footfall: \" + $ffNode + \" has a rotate order other "
                 "than xyz;\"\n"
                 "                         + \" the walk's rotations are Euler XYZ\");\n");
    ff_buf_puts (out, "    if (`currentUnit -query -time` != \"");
    s_time_unit (out, walk->fps);
    if (s_has_drop_frame (walk->fps)) {
        ff_buf_puts (out, "\" && `currentUnit -query -time` != \"");
        s_number (out, walk->fps);
        ff_buf_puts (out, "df");
    }
    ff_buf_puts (out, "\")\n        warning (\"Footfall: the walk is keyed at ");
    s_number (out, walk->fps);
    ff_buf_puts (out, " fps (");
    s_time_unit (out, walk->fps);
    ff_buf_puts (out,
                 ") but the scene's time unit is \"\n"
                 "                 + `currentUnit -query -time` + \"; key times are frames\");\n");
}

//  The tangent type every key of a walk is set with: linear for a natural
//  walk (it plays linearly), spline for a thesis walk (Maya's curve through
//  its three keys a swing).
static const char *
s_key_tangent (const ff_walk_t *walk)
{
    return walk->style == FF_STYLE_NATURAL ? "linear" : "spline";
}

//  One setKeyframe per channel of a key, with `tangent` in and out.
static void
s_key (ff_buf_t *out, const char *node, const ff_key_t *key, const char *tangent)
{
    for (int c = 0; c < 6; c++) {
        ff_buf_puts (out, "    setKeyframe -time ");
        s_number (out, key->frame);
        ff_buf_puts (out, " -attribute \"");
        ff_buf_puts (out, s_channels[c]);
        ff_buf_puts (out, "\" -value ");
        s_number (out, s_channel (key, c));
        ff_buf_printf (out, " -inTangentType %s -outTangentType %s ", tangent, tangent);
        s_string (out, node);
        ff_buf_puts (out, ";\n");
    }
}

//  Make one side ("in" or "out") of a key's tangents linear on all channels.
static void
s_linear_side (ff_buf_t *out, const char *node, double frame, const char *side)
{
    ff_buf_puts (out, "    keyTangent -edit -time ");
    s_number (out, frame);
    for (int c = 0; c < 6; c++) {
        ff_buf_puts (out, " -attribute \"");
        ff_buf_puts (out, s_channels[c]);
        ff_buf_puts (out, "\"");
    }
    ff_buf_puts (out, " -lock false -");
    ff_buf_puts (out, side);
    ff_buf_puts (out, "TangentType linear ");
    s_string (out, node);
    ff_buf_puts (out, ";\n");
}

//  All of one node's keys, then (thesis) the linear tangents of its planted
//  holds: the out side of a key followed by an identical key, and the in
//  side of that next key. Tangents are set after every key exists, so Maya
//  computes them from the final neighbours. A natural walk's keys are
//  linear already, holds included.
static void
s_node (const ff_walk_t *walk, int node, ff_buf_t *out)
{
    const ff_track_t *track = s_node_track (walk, node);
    const char *name = s_node_name (walk, node);
    ff_buf_puts (out, "    // ");
    s_comment_text (out, name);
    ff_buf_printf (out, ": %d keys\n", track->count);
    for (int k = 0; k < track->count && !out->failed; k++)
        s_key (out, name, &track->keys[k], s_key_tangent (walk));
    for (int k = 0; k + 1 < track->count && walk->style != FF_STYLE_NATURAL && !out->failed; k++)
        if (s_same_pose (&track->keys[k], &track->keys[k + 1])) {
            s_linear_side (out, name, track->keys[k].frame, "out");
            s_linear_side (out, name, track->keys[k + 1].frame, "in");
        }
}

//  The keys, in one undo chunk with metres and degrees as current units.
static void
s_keys (const ff_walk_t *walk, ff_buf_t *out)
{
    ff_buf_puts (out, "    undoInfo -openChunk -chunkName \"Footfall walk\";\n"
                      "    string $ffLinear = `currentUnit -query -linear`;\n"
                      "    string $ffAngle = `currentUnit -query -angle`;\n"
                      "    currentUnit -linear \"m\";\n"
                      "    currentUnit -angle \"deg\";\n");
    for (int n = 0; n < ff__walk_track_count (walk) && !out->failed; n++)
        if (s_node_track (walk, n)->count > 0)
            s_node (walk, n, out);
    ff_buf_puts (out, "    currentUnit -linear $ffLinear;\n"
                      "    currentUnit -angle $ffAngle;\n"
                      "    undoInfo -closeChunk;\n");
}

//  Returns 0, or -1 when the buffer's limit was reached (out->failed).
int
ff_write_mel (const ff_walk_t *walk, ff_buf_t *out)
{
    s_header (walk, out);
    s_checks (walk, out);
    s_keys (walk, out);
    //  The scene plays the walk's frames, from its first to the whole frame
    //  that holds its last key, unless the artist keeps their own range
    //  (optionVar -intValue footfallKeepPlaybackRange 1: docs/clients/maya-mel.md)
    ff_buf_puts (out, "    if (!`optionVar -exists \"footfallKeepPlaybackRange\"`\n"
                      "        || !`optionVar -query \"footfallKeepPlaybackRange\"`)\n"
                      "        playbackOptions -minTime ");
    s_number (out, floor (walk->start_frame));
    ff_buf_puts (out, " -maxTime ");
    s_number (out, fmax (floor (walk->start_frame), ceil (walk->end_frame)));
    ff_buf_puts (out, ";\n");
    for (int w = 0; w < walk->warning_count && !out->failed; w++) {
        ff_buf_puts (out, "    warning ");
        s_string (out, walk->warnings[w]);
        ff_buf_puts (out, ";\n");
    }
    int keys = 0;
    for (int n = 0; n < ff__walk_track_count (walk); n++)
        keys += s_node_track (walk, n)->count;
    ff_buf_printf (out, "    print \"Footfall: keyed %d keys, frames ", keys);
    s_number (out, walk->start_frame);
    ff_buf_puts (out, " to ");
    s_number (out, walk->end_frame);
    ff_buf_puts (out, "\\n\";\n}\n");
    return out->failed ? -1 : 0;
}
