/*  ff_write_usda.c - the walk as a USD ASCII layer (.usda).

        #usda 1.0
        (
            defaultPrim = "biped"
            endTimeCode = 49
            framesPerSecond = 24
            metersPerUnit = 1
            startTimeCode = 1
            timeCodesPerSecond = 24
            upAxis = "Y"
        )

        def Xform "biped"
        {
            def Xform "L_foot"
            {
                double3 xformOp:translate.timeSamples = {
                    1: (0.05, 0.1566172, 0.05),
                    ...
                }
                float3 xformOp:rotateXYZ.timeSamples = { 1: (2.2582934, 0, 13.795786), ... }
                uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateXYZ"]
            }
            ...
        }

    One root Xform named after the rig (the layer's defaultPrim, so the file
    can be referenced as is), an Xform per foot, one for the body and one
    per upper-body node (pelvis, chest, head, arms, knee pole targets: the
    walk's nodes, in the rig's order) under it, named from the rig and made
    valid, unique USD identifiers. Every one is a child of the root, beside
    the others: their keys are world transforms, so none may inherit
    another's (a pelvis under the body would be moved twice). Time codes
    are the walk's frames (timeCodesPerSecond = its fps). USD's rotateXYZ
    applies X first, then Y, then Z: the walk's Euler xyz order, in degrees,
    so the angles are written as the walk holds them. Numbers are the walk
    JSON's (ff_format_number): positions are the same float32 values.
    The terrain, when given, is a Points prim with a normal per point.
*/
#include "ff_writers.h"

#include <stdlib.h>

static void
s_tuple (ff_buf_t *out, ff_vec3 v)
{
    ff__write_vec3 (out, v, "(", ")");
}

//  One attribute's time samples: the kept keys' positions or rotations.
static void
s_samples (ff_buf_t *out, const char *type_and_name, const ff_track_t *track, bool rotation)
{
    ff_buf_printf (out, "        %s.timeSamples = {\n", type_and_name);
    for (int k = 0; k < track->count && !out->failed; k++) {
        if (!ff__export_key_kept (track, k))
            continue;
        ff_buf_puts (out, "            ");
        ff__write_number (out, track->keys[k].frame);
        ff_buf_puts (out, ": ");
        s_tuple (out, rotation ? track->keys[k].rot : track->keys[k].pos);
        ff_buf_puts (out, ",\n");
    }
    ff_buf_puts (out, "        }\n");
}

//  A node's Xform: its transform ops when its track has keys (a track with
//  none has nothing to say, and an op with no value is an error to USD).
static void
s_xform (ff_buf_t *out, const char *name, const ff_track_t *track)
{
    ff_buf_printf (out, "\n    def Xform \"%s\"\n    {\n", name);
    if (track->count > 0) {
        s_samples (out, "double3 xformOp:translate", track, false);
        s_samples (out, "float3 xformOp:rotateXYZ", track, true);
        ff_buf_puts (out, "        uniform token[] xformOpOrder = [\"xformOp:translate\", "
                          "\"xformOp:rotateXYZ\"]\n");
    }
    ff_buf_puts (out, "    }\n");
}

//  The terrain's samples as a Points prim, in the terrain's order (sample i
//  is point i), with its extent (USD's boundable prims carry one).
static int
s_points (ff_buf_t *out, const char *name, const ff_terrain_t *terrain)
{
    ff_vec3 lo, hi;
    ff_terrain_bounds (terrain, &lo, &hi);
    ff_buf_printf (out, "\n    def Points \"%s\"\n    {\n        float3[] extent = [", name);
    s_tuple (out, lo);
    ff_buf_puts (out, ", ");
    s_tuple (out, hi);
    ff_buf_puts (out, "]\n        normal3f[] normals = [");
    for (size_t i = 0; i < terrain->count && !out->failed; i++) {
        ff_buf_puts (out, i ? ", " : "");
        s_tuple (out, ff_terrain_normal (terrain, i));
    }
    ff_buf_puts (out, "] (\n            interpolation = \"vertex\"\n        )\n"
                      "        point3f[] points = [");
    for (size_t i = 0; i < terrain->count && !out->failed; i++) {
        ff_buf_puts (out, i ? ", " : "");
        s_tuple (out, ff_terrain_point (terrain, i));
    }
    ff_buf_puts (out, "]\n    }\n");
    return out->failed ? -1 : 0;
}

int
ff_write_usda (const ff_walk_t *walk, const ff_terrain_t *terrain, ff_buf_t *out, ff_err_t *err)
{
    const ff_rig_t *rig = &walk->rig;
    char names[FF__EXPORT_NODES_MAX][FF__EXPORT_NAME_MAX];
    ff__export_names (walk, terrain != NULL, true, names);
    int tracks = ff__walk_track_count (walk);
    for (int t = 0; t < tracks; t++)
        if (ff__export_check_track (ff__walk_track (walk, t), names[t], err) < 0)
            return -1;
    //  the root is alone at its level: its name cannot clash with the nodes'
    char root[FF__EXPORT_NAME_MAX];
    ff__export_identifier (rig->name, root);

    ff_buf_printf (out,
                   "#usda 1.0\n(\n    defaultPrim = \"%s\"\n    doc = \"footfall walk over "
                   "terrain %s\"\n    endTimeCode = ",
                   root, walk->terrain);
    ff__write_number (out, walk->end_frame);
    ff_buf_puts (out, "\n    framesPerSecond = ");
    ff__write_number (out, walk->fps);
    ff_buf_puts (out, "\n    metersPerUnit = 1\n    startTimeCode = ");
    ff__write_number (out, walk->start_frame);
    ff_buf_puts (out, "\n    timeCodesPerSecond = ");
    ff__write_number (out, walk->fps);
    ff_buf_printf (out, "\n    upAxis = \"Y\"\n)\n\ndef Xform \"%s\"\n{", root);
    for (int t = 0; t < tracks; t++)
        s_xform (out, names[t], ff__walk_track (walk, t));
    if (terrain && s_points (out, names[tracks], terrain))
        return -1;
    ff_buf_puts (out, "}\n");
    return out->failed ? -1 : 0;
}
