/*  test_write_export.c - the USD (usda) and glTF (gltf, glb) writers.

    One hand-built walk with awkward names (a namespace, a clash once made an
    identifier, a leading digit), a foot with no keys, two keys at one frame,
    a fractional frame and rotations on every axis is written in each
    format, and the output is read back here: the usda's layer metadata,
    prims and time samples as text; the glTF's JSON with jansson and its
    buffer decoded from base64 (gltf) or taken from the BIN chunk (glb), so
    every animation input, translation and rotation is checked against the
    walk's keys (exact float32 positions, unit quaternions equal to the
    keys' Euler angles). Then the terrain's samples, the refusals (frames
    going back, a full buffer), a walk starting before frame 0, and the
    same walk with an upper body (its nodes beside the body).
*/
#include "ff_test.h"
#include "ff_terrain_gen.h"
#include "ff_writers.h"

#include <jansson.h>

//  -------------------------------------------------------------------------
//  A walk by hand

static void
s_key (ff_track_t *track, double frame, ff_vec3 pos, ff_vec3 rot)
{
    if (track->count == track->capacity) {
        track->capacity = track->capacity ? 2 * track->capacity : 8;
        track->keys = (ff_key_t *) realloc (track->keys, sizeof (ff_key_t) * track->capacity);
        FF_CHECK (track->keys);
    }
    track->keys[track->count++] = (ff_key_t){frame, pos, rot};
}

static ff_walk_t *
s_walk (void)
{
    ff_walk_t *walk = (ff_walk_t *) calloc (1, sizeof *walk);
    FF_CHECK (walk);
    snprintf (walk->terrain, sizeof walk->terrain, "%064d", 7);
    snprintf (walk->rig.name, sizeof walk->rig.name, "crowd:spider");
    snprintf (walk->rig.body_name, sizeof walk->rig.body_name, "crowd:body");
    walk->rig.foot_count = 3;
    snprintf (walk->rig.feet[0].name, FF_RIG_NAME_MAX, "a:foot");
    snprintf (walk->rig.feet[1].name, FF_RIG_NAME_MAX, "a_foot");
    snprintf (walk->rig.feet[2].name, FF_RIG_NAME_MAX, "9toe");
    walk->rig.group_count = 1;
    snprintf (walk->rig.groups[0], FF_RIG_NAME_MAX, "all");
    walk->fps = 30;
    walk->start_frame = 1;
    walk->end_frame = 25;
    walk->frames_per_step = 12;
    ff_track_t *a = &walk->feet[0];
    s_key (a, 1, ff_v3 (0.1, 0, 0.2), ff_v3 (0, 0, 0));
    s_key (a, 7, ff_v3 (0.25, 0.125, 0.5), ff_v3 (10, -20, 30));
    s_key (a, 13, ff_v3 (0.4, 0.3, 0.9), ff_v3 (5, 5, 5)); //  replaced by the next
    s_key (a, 13, ff_v3 (0.4, 0, 0.8), ff_v3 (170, 80, -170));
    s_key (a, 19.5, ff_v3 (1.0 / 3, 0.2, 1.1), ff_v3 (-170, -80, 170));
    s_key (a, 25, ff_v3 (0.4, 0, 1.4), ff_v3 (0, 90, 0));
    ff_track_t *b = &walk->feet[1];
    s_key (b, 1, ff_v3 (-0.1, 0, 0.2), ff_v3 (0, 45, 0));
    s_key (b, 25, ff_v3 (-0.1, 0, 0.2), ff_v3 (0, 45, 0));
    s_key (&walk->body, 1, ff_v3 (0, 1, 0.2), ff_v3 (0, 0, 0));
    s_key (&walk->body, 13, ff_v3 (0, 1, 0.5), ff_v3 (0, 10, 0));
    s_key (&walk->body, 25, ff_v3 (0, 1, 0.8), ff_v3 (0, 20, 0));
    return walk;
}

static void
s_walk_free (ff_walk_t **walk_p)
{
    ff_walk_t *walk = *walk_p;
    for (int f = 0; f < FF_RIG_MAX_FEET; f++)
        free (walk->feet[f].keys);
    free (walk->body.keys);
    for (int n = 0; n < FF_RIG_MAX_NODES; n++)
        free (walk->nodes[n].keys);
    free (walk->steps);
    free (walk);
    *walk_p = NULL;
}

//  The walk's tracks in the exports' order: the feet, the body, then the
//  upper body's nodes.
static int
s_tracks (const ff_walk_t *walk)
{
    return walk->rig.foot_count + 1 + walk->node_count;
}

static ff_track_t *
s_track (ff_walk_t *walk, int t)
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

//  An upper body for s_walk's: a pelvis named so that its identifier is the
//  body's ("crowd|body"), a chest with no keys, a left arm, a head named
//  "terrain" (the terrain's prim then gives way), a knee target of foot 0.
static void
s_add_upper_body (ff_walk_t *walk)
{
    static const struct
    {
        const char *name;
        ff_node_role_t role;
        int side, foot;
    } parts[] = {{"crowd|body", FF_NODE_PELVIS, 0, -1},
                 {"chest", FF_NODE_CHEST, 0, -1},
                 {"terrain", FF_NODE_HEAD, 0, -1},
                 {"L_arm", FF_NODE_ARM, 1, -1},
                 {"a:knee", FF_NODE_KNEE, 0, 0}};
    ff_rig_t *rig = &walk->rig;
    rig->node_count = (int) (sizeof parts / sizeof parts[0]);
    for (int n = 0; n < rig->node_count; n++) {
        rig->nodes[n] =
            (ff_rig_node_t){.role = parts[n].role, .side = parts[n].side, .foot = parts[n].foot};
        snprintf (rig->nodes[n].name, FF_RIG_NAME_MAX, "%s", parts[n].name);
        if (parts[n].role == FF_NODE_CHEST)
            continue;
        for (int k = 0; k < 5; k++) {
            double frame = 1 + 6 * k;
            s_key (&walk->nodes[n], frame, ff_v3 (0.1 * n, 1 + 0.05 * k, 0.2 * k + 0.01 * n),
                   ff_v3 (5 * k - n, 20 * n, 3 * k));
        }
    }
    walk->node_count = rig->node_count;
}

static ff_grid_t *
s_plane (void)
{
    ff_gen_options_t options = ff_gen_options_default ();
    options.size = 1;
    options.separation = 0.1;
    ff_err_t err;
    ff_terrain_t *terrain = ff_terrain_generate (FF_GEN_HILLS, &options, &err);
    FF_CHECK_MSG (terrain, "%s", err.message);
    ff_grid_t *grid = ff_grid_new (&terrain, NULL, &err);
    FF_CHECK_MSG (grid, "%s", err.message);
    return grid;
}

//  The walk in a format (with the terrain when grid is given).
static ff_buf_t
s_write (const ff_walk_t *walk, ff_walk_format_t format, const ff_grid_t *grid)
{
    ff_buf_t out;
    ff_buf_init (&out, 0);
    ff_err_t err;
    ff_terrain_t *terrain = grid ? ff_grid_terrain (grid) : NULL;
    FF_CHECK (terrain || !grid);
    int rc = grid ? ff_walk_write_with_terrain (walk, format, terrain, &out, &err)
                  : ff_walk_write (walk, format, NULL, &out, &err);
    ff_terrain_destroy (&terrain);
    FF_CHECK_MSG (rc == 0, "%s: %s", ff_walk_format_name (format), err.message);
    return out;
}

static size_t
s_count (const char *text, const char *fragment)
{
    size_t n = 0;
    for (const char *p = strstr (text, fragment); p; p = strstr (p + 1, fragment))
        n++;
    return n;
}

//  -------------------------------------------------------------------------
//  usda

void
test_export_usda_layer_prims_and_samples (void)
{
    ff_walk_t *walk = s_walk ();
    ff_buf_t out = s_write (walk, FF_FORMAT_USDA, NULL);
    const char *usda = out.data;
    FF_CHECK (strncmp (usda, "#usda 1.0\n(\n", 12) == 0);
    FF_CHECK_CONTAINS (usda, "    defaultPrim = \"crowd_spider\"\n");
    FF_CHECK_CONTAINS (usda, "    timeCodesPerSecond = 30\n");
    FF_CHECK_CONTAINS (usda, "    framesPerSecond = 30\n");
    FF_CHECK_CONTAINS (usda, "    startTimeCode = 1\n");
    FF_CHECK_CONTAINS (usda, "    endTimeCode = 25\n");
    FF_CHECK_CONTAINS (usda, "    upAxis = \"Y\"\n");
    FF_CHECK_CONTAINS (usda, "    metersPerUnit = 1\n");
    FF_CHECK_CONTAINS (usda, "\ndef Xform \"crowd_spider\"\n{\n");
    //  identifiers, made unique in rig order: the namespace's ':' clashes
    FF_CHECK_CONTAINS (usda, "    def Xform \"a_foot\"\n");
    FF_CHECK_CONTAINS (usda, "    def Xform \"a_foot_2\"\n");
    FF_CHECK_CONTAINS (usda, "    def Xform \"_9toe\"\n    {\n    }\n");
    FF_CHECK_CONTAINS (usda, "    def Xform \"crowd_body\"\n");
    FF_CHECK (s_count (usda, "def Xform") == 5);
    //  three nodes have keys; each has both ops and their order
    FF_CHECK (s_count (usda, "double3 xformOp:translate.timeSamples = {") == 3);
    FF_CHECK (s_count (usda, "float3 xformOp:rotateXYZ.timeSamples = {") == 3);
    FF_CHECK (s_count (usda, "uniform token[] xformOpOrder = [\"xformOp:translate\", "
                             "\"xformOp:rotateXYZ\"]")
              == 3);
    //  a key's values as the JSON writes them; of two keys at frame 13 the
    //  later one, once; a fractional frame as is
    FF_CHECK_CONTAINS (usda, "            7: (0.25, 0.125, 0.5),\n");
    FF_CHECK_CONTAINS (usda, "            7: (10, -20, 30),\n");
    FF_CHECK_CONTAINS (usda, "            13: (0.4, 0, 0.8),\n");
    FF_CHECK (!strstr (usda, "(0.4, 0.3, 0.9)") && !strstr (usda, "(5, 5, 5)"));
    FF_CHECK (s_count (usda, "            13: ") == 4); //  foot a's two attributes, the body's
    FF_CHECK_CONTAINS (usda, "            19.5: (0.33333334, 0.2, 1.1),\n");
    //  braces balance
    FF_CHECK (s_count (usda, "{") == s_count (usda, "}"));
    FF_CHECK (s_count (usda, "(") == s_count (usda, ")"));
    FF_CHECK (!strstr (usda, "Points"));
    ff_buf_free (&out);
    s_walk_free (&walk);
}

void
test_export_usda_terrain_points (void)
{
    ff_walk_t *walk = s_walk ();
    ff_grid_t *grid = s_plane ();
    ff_buf_t out = s_write (walk, FF_FORMAT_USDA, grid);
    const char *points = strstr (out.data, "    def Points \"terrain\"\n    {\n");
    FF_CHECK (points);
    FF_CHECK_CONTAINS (points, "        float3[] extent = [(");
    const char *normals = strstr (points, "        normal3f[] normals = [(");
    const char *xyz = strstr (points, "        point3f[] points = [(");
    FF_CHECK (normals && xyz);
    FF_CHECK_CONTAINS (normals, "] (\n            interpolation = \"vertex\"\n        )\n");
    //  one tuple per sample in each array, the first sample's point first
    size_t n = ff_grid_count (grid);
    normals += strlen ("        normal3f[] normals = [");
    xyz += strlen ("        point3f[] points = [");
    const char *end_normals = strchr (normals, ']');
    size_t tuples = 0;
    for (const char *p = normals; p < end_normals; p++)
        tuples += *p == '(';
    FF_CHECK_MSG (tuples == n, "%zu normals for %zu samples", tuples, n);
    tuples = 0;
    for (const char *p = xyz; *p && *p != ']'; p++)
        tuples += *p == '(';
    FF_CHECK_MSG (tuples == n, "%zu points for %zu samples", tuples, n);
    ff_terrain_t *terrain = ff_grid_terrain (grid);
    FF_CHECK (terrain);
    float v[3];
    FF_CHECK (sscanf (xyz, "(%f, %f, %f)", &v[0], &v[1], &v[2]) == 3);
    for (int c = 0; c < 3; c++)
        FF_CHECK (v[c] == terrain->xyz[c]);
    ff_terrain_destroy (&terrain);
    //  without the terrain: the same layer, less the Points prim
    ff_buf_t plain = s_write (walk, FF_FORMAT_USDA, NULL);
    size_t head = (size_t) (points - out.data) - 1; //  the blank line before the prim
    FF_CHECK (plain.length == head + 2 && memcmp (plain.data, out.data, head) == 0);
    FF_CHECK (strcmp (plain.data + head, "}\n") == 0);
    ff_buf_free (&plain);
    ff_buf_free (&out);
    ff_grid_destroy (&grid);
    s_walk_free (&walk);
}

//  -------------------------------------------------------------------------
//  glTF read back

typedef struct
{
    json_t *root;
    unsigned char *bin;
    size_t bin_length;
} s_gltf_t;

static int
s_base64_value (int c)
{
    const char *alphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    const char *at = c ? strchr (alphabet, c) : NULL;
    return at ? (int) (at - alphabet) : -1;
}

static unsigned char *
s_base64_decode (const char *text, size_t *length)
{
    size_t n = strlen (text);
    FF_CHECK (n % 4 == 0);
    unsigned char *out = (unsigned char *) malloc (n / 4 * 3 + 1);
    FF_CHECK (out);
    size_t o = 0;
    for (size_t i = 0; i < n; i += 4) {
        int v[4];
        for (int j = 0; j < 4; j++) {
            v[j] = text[i + j] == '=' ? 0 : s_base64_value (text[i + j]);
            FF_CHECK (v[j] >= 0);
        }
        uint32_t bits =
            (uint32_t) v[0] << 18 | (uint32_t) v[1] << 12 | (uint32_t) v[2] << 6 | (uint32_t) v[3];
        out[o++] = (unsigned char) (bits >> 16);
        if (text[i + 2] != '=')
            out[o++] = (unsigned char) (bits >> 8);
        if (text[i + 3] != '=')
            out[o++] = (unsigned char) bits;
    }
    *length = o;
    return out;
}

static uint32_t
s_u32 (const unsigned char *p)
{
    return (uint32_t) p[0] | (uint32_t) p[1] << 8 | (uint32_t) p[2] << 16 | (uint32_t) p[3] << 24;
}

static float
s_f32 (const unsigned char *p)
{
    uint32_t bits = s_u32 (p);
    float value;
    memcpy (&value, &bits, 4);
    return value;
}

static s_gltf_t
s_read_gltf (const ff_buf_t *out)
{
    s_gltf_t g = {0};
    json_error_t error;
    g.root = json_loadb (out->data, out->length, JSON_REJECT_DUPLICATES, &error);
    FF_CHECK_MSG (g.root, "line %d: %s", error.line, error.text);
    json_t *buffer = json_array_get (json_object_get (g.root, "buffers"), 0);
    const char *uri = json_string_value (json_object_get (buffer, "uri"));
    const char *prefix = "data:application/octet-stream;base64,";
    FF_CHECK (uri && strncmp (uri, prefix, strlen (prefix)) == 0);
    g.bin = s_base64_decode (uri + strlen (prefix), &g.bin_length);
    FF_CHECK ((size_t) json_integer_value (json_object_get (buffer, "byteLength")) == g.bin_length);
    return g;
}

//  The glb's chunks, checked as the container says: header, a JSON chunk
//  padded with spaces, a BIN chunk padded with zeros, every length a
//  multiple of 4 and the total the file's.
static s_gltf_t
s_read_glb (const ff_buf_t *out)
{
    const unsigned char *p = (const unsigned char *) out->data;
    FF_CHECK (out->length >= 28 && out->length % 4 == 0);
    FF_CHECK (memcmp (p, "glTF", 4) == 0 && s_u32 (p + 4) == 2 && s_u32 (p + 8) == out->length);
    uint32_t json_length = s_u32 (p + 12);
    FF_CHECK (json_length % 4 == 0 && memcmp (p + 16, "JSON", 4) == 0);
    FF_CHECK (20 + (size_t) json_length + 8 <= out->length);
    const unsigned char *bin_chunk = p + 20 + json_length;
    uint32_t bin_length = s_u32 (bin_chunk);
    FF_CHECK (memcmp (bin_chunk + 4, "BIN\0", 4) == 0);
    FF_CHECK (28 + (size_t) json_length + bin_length == out->length);
    s_gltf_t g = {0};
    json_error_t error;
    g.root = json_loadb ((const char *) p + 20, json_length, JSON_REJECT_DUPLICATES, &error);
    FF_CHECK_MSG (g.root, "JSON chunk: %s", error.text);
    json_t *buffer = json_array_get (json_object_get (g.root, "buffers"), 0);
    FF_CHECK (!json_object_get (buffer, "uri"));
    g.bin_length = (size_t) json_integer_value (json_object_get (buffer, "byteLength"));
    FF_CHECK (g.bin_length <= bin_length && bin_length - g.bin_length < 4);
    g.bin = (unsigned char *) malloc (g.bin_length + 1);
    FF_CHECK (g.bin);
    memcpy (g.bin, bin_chunk + 8, g.bin_length);
    return g;
}

static void
s_gltf_free (s_gltf_t *g)
{
    json_decref (g->root);
    free (g->bin);
}

static json_t *
s_at (json_t *root, const char *array, json_int_t index)
{
    json_t *item = json_array_get (json_object_get (root, array), (size_t) index);
    FF_CHECK_MSG (item, "%s[%lld]", array, (long long) index);
    return item;
}

//  Accessor `index`'s floats (count x components), after checking its view
//  lies in the buffer on a 4-byte boundary and min/max, when present, are
//  the exact extremes.
static float *
s_floats (const s_gltf_t *g, json_int_t index, const char *type, size_t *count)
{
    json_t *accessor = s_at (g->root, "accessors", index);
    FF_CHECK (json_integer_value (json_object_get (accessor, "componentType")) == 5126);
    FF_CHECK (strcmp (json_string_value (json_object_get (accessor, "type")), type) == 0);
    int components = strcmp (type, "SCALAR") == 0 ? 1 : strcmp (type, "VEC3") == 0 ? 3 : 4;
    *count = (size_t) json_integer_value (json_object_get (accessor, "count"));
    json_t *view = s_at (g->root, "bufferViews",
                         json_integer_value (json_object_get (accessor, "bufferView")));
    size_t offset = (size_t) json_integer_value (json_object_get (view, "byteOffset"));
    size_t length = (size_t) json_integer_value (json_object_get (view, "byteLength"));
    FF_CHECK (offset % 4 == 0 && offset + length <= g->bin_length);
    FF_CHECK (length == *count * components * 4);
    float *values = (float *) malloc (length + 4);
    FF_CHECK (values);
    for (size_t i = 0; i < *count * components; i++)
        values[i] = s_f32 (g->bin + offset + 4 * i);
    json_t *min = json_object_get (accessor, "min"), *max = json_object_get (accessor, "max");
    FF_CHECK ((min == NULL) == (max == NULL));
    for (int c = 0; min && c < components; c++) {
        float lo = INFINITY, hi = -INFINITY;
        for (size_t i = 0; i < *count; i++) {
            lo = fminf (lo, values[i * components + c]);
            hi = fmaxf (hi, values[i * components + c]);
        }
        FF_CHECK (json_number_value (json_array_get (min, (size_t) c)) == (double) lo);
        FF_CHECK (json_number_value (json_array_get (max, (size_t) c)) == (double) hi);
    }
    return values;
}

//  Each node's channels against its track: the kept keys' times, exact
//  float32 positions, and unit quaternions that rotate as the Euler angles
//  do, each on the side of the one before.
static void
s_check_animation (const s_gltf_t *g, const ff_walk_t *walk, double time_zero)
{
    json_t *animation = s_at (g->root, "animations", 0);
    json_t *channels = json_object_get (animation, "channels");
    json_t *samplers = json_object_get (animation, "samplers");
    int animated = 0;
    for (int n = 0; n < s_tracks (walk); n++) {
        const ff_track_t *track = s_track ((ff_walk_t *) walk, n);
        json_t *node = s_at (g->root, "nodes", n);
        const char *name = s_track_name (walk, n);
        FF_CHECK (strcmp (json_string_value (json_object_get (node, "name")), name) == 0);
        int seen = 0;
        size_t c;
        json_t *channel;
        json_array_foreach (channels, c, channel)
        {
            json_t *target = json_object_get (channel, "target");
            if (json_integer_value (json_object_get (target, "node")) != n)
                continue;
            seen++;
            bool rotation =
                strcmp (json_string_value (json_object_get (target, "path")), "rotation") == 0;
            json_t *sampler = json_array_get (
                samplers, (size_t) json_integer_value (json_object_get (channel, "sampler")));
            FF_CHECK (
                strcmp (json_string_value (json_object_get (sampler, "interpolation")), "LINEAR")
                == 0);
            size_t times_n, values_n;
            float *times = s_floats (g, json_integer_value (json_object_get (sampler, "input")),
                                     "SCALAR", &times_n);
            float *values = s_floats (g, json_integer_value (json_object_get (sampler, "output")),
                                      rotation ? "VEC4" : "VEC3", &values_n);
            FF_CHECK (times_n == values_n);
            size_t i = 0;
            for (int k = 0; k < track->count; k++) {
                const ff_key_t *key = &track->keys[k];
                if (k + 1 < track->count && track->keys[k + 1].frame == key->frame)
                    continue; //  the later key at a frame is the one written
                FF_CHECK (i < times_n);
                FF_CHECK (times[i]
                          == (float) (((double) (float) key->frame - time_zero) / walk->fps));
                FF_CHECK (times[i] >= 0 && (i == 0 || times[i] > times[i - 1]));
                if (!rotation) {
                    FF_CHECK (values[3 * i] == (float) key->pos.x);
                    FF_CHECK (values[3 * i + 1] == (float) key->pos.y);
                    FF_CHECK (values[3 * i + 2] == (float) key->pos.z);
                } else {
                    float *q = &values[4 * i];
                    double len = sqrt ((double) q[0] * q[0] + (double) q[1] * q[1]
                                       + (double) q[2] * q[2] + (double) q[3] * q[3]);
                    FF_CHECK_NEAR (len, 1, 1e-6);
                    ff_quat_t want = ff_euler_xyz_to_quat (key->rot);
                    double dot = want.x * q[0] + want.y * q[1] + want.z * q[2] + want.w * q[3];
                    FF_CHECK_NEAR (fabs (dot), 1, 1e-6);
                    if (i > 0)
                        FF_CHECK (q[0] * q[-4] + q[1] * q[-3] + q[2] * q[-2] + q[3] * q[-1] >= 0);
                }
                i++;
            }
            FF_CHECK_MSG (i == times_n, "%s: %zu keys written, %zu kept", name, times_n, i);
            free (times);
            free (values);
        }
        FF_CHECK_MSG (seen == (track->count ? 2 : 0), "%s: %d channels", name, seen);
        animated += seen > 0;
    }
    FF_CHECK (json_array_size (channels) == (size_t) animated * 2);
}

static void s_check_nothing_to_animate (void);

void
test_export_gltf_nodes_and_animation (void)
{
    ff_walk_t *walk = s_walk ();
    ff_buf_t out = s_write (walk, FF_FORMAT_GLTF, NULL);
    s_gltf_t g = s_read_gltf (&out);
    FF_CHECK (
        strcmp (json_string_value (json_object_get (json_object_get (g.root, "asset"), "version")),
                "2.0")
        == 0);
    FF_CHECK (json_array_size (json_object_get (g.root, "nodes")) == 4);
    FF_CHECK (!json_object_get (g.root, "meshes"));
    json_t *scene = s_at (g.root, "scenes", json_integer_value (json_object_get (g.root, "scene")));
    FF_CHECK (json_array_size (json_object_get (scene, "nodes")) == 4);
    //  the foot with no keys: a node without a pose or a channel
    json_t *toe = s_at (g.root, "nodes", 2);
    FF_CHECK (!json_object_get (toe, "translation") && !json_object_get (toe, "rotation"));
    //  a keyed node's own pose is its first key's
    json_t *foot = s_at (g.root, "nodes", 0);
    FF_CHECK ((float) json_number_value (json_array_get (json_object_get (foot, "translation"), 0))
              == 0.1f);
    s_check_animation (&g, walk, 0);
    s_gltf_free (&g);
    ff_buf_free (&out);
    //  two keys at the first frame: the node's pose is the later one's, the
    //  animation's first sample (not the key dropped)
    walk->body.keys[1].frame = 1;
    out = s_write (walk, FF_FORMAT_GLTF, NULL);
    g = s_read_gltf (&out);
    json_t *body = s_at (g.root, "nodes", 3);
    json_t *translation = json_object_get (body, "translation");
    FF_CHECK ((float) json_number_value (json_array_get (translation, 2)) == 0.5f);
    ff_quat_t want = ff_euler_xyz_to_quat (ff_v3 (0, 10, 0));
    json_t *rotation = json_object_get (body, "rotation");
    FF_CHECK_NEAR (json_number_value (json_array_get (rotation, 1)), want.y, 1e-7);
    FF_CHECK_NEAR (json_number_value (json_array_get (rotation, 3)), want.w, 1e-7);
    s_check_animation (&g, walk, 0);
    s_gltf_free (&g);
    ff_buf_free (&out);
    s_walk_free (&walk);
    s_check_nothing_to_animate ();
}

//  A walk with no key at all (and no terrain) has nothing for a buffer:
//  glTF wants no empty accessors, bufferViews or buffers array and no
//  buffer of 0 bytes, so there are none, and the glb has no BIN chunk.
static void
s_check_nothing_to_animate (void)
{
    ff_walk_t *walk = s_walk ();
    for (int n = 0; n <= walk->rig.foot_count; n++) {
        ff_track_t *track = n < walk->rig.foot_count ? &walk->feet[n] : &walk->body;
        track->count = 0;
    }
    ff_buf_t text = s_write (walk, FF_FORMAT_GLTF, NULL);
    json_error_t error;
    json_t *root = json_loadb (text.data, text.length, JSON_REJECT_DUPLICATES, &error);
    FF_CHECK_MSG (root, "line %d: %s", error.line, error.text);
    FF_CHECK (json_array_size (json_object_get (root, "nodes")) == 4);
    static const char *const absent[] = {"accessors", "bufferViews", "buffers", "animations"};
    for (size_t a = 0; a < sizeof absent / sizeof absent[0]; a++)
        FF_CHECK_MSG (!json_object_get (root, absent[a]), "%s is there", absent[a]);
    ff_buf_t binary = s_write (walk, FF_FORMAT_GLB, NULL);
    const unsigned char *p = (const unsigned char *) binary.data;
    FF_CHECK (binary.length >= 20 && s_u32 (p + 8) == binary.length);
    FF_CHECK (20 + (size_t) s_u32 (p + 12) == binary.length); //  the JSON chunk alone
    json_t *chunk = json_loadb ((const char *) p + 20, s_u32 (p + 12), 0, &error);
    FF_CHECK_MSG (chunk && json_equal (chunk, root), "%s", error.text);
    json_decref (chunk);
    json_decref (root);
    ff_buf_free (&binary);
    ff_buf_free (&text);
    s_walk_free (&walk);
}

//  ff_write_base64 against RFC 4648's vectors, and across its kilobyte
//  chunks (the decoder here reads it back).
static void
s_check_base64 (void)
{
    static const char *const vectors[][2] = {{"", ""},
                                             {"f", "Zg=="},
                                             {"fo", "Zm8="},
                                             {"foo", "Zm9v"},
                                             {"foob", "Zm9vYg=="},
                                             {"fooba", "Zm9vYmE="},
                                             {"foobar", "Zm9vYmFy"}};
    for (size_t v = 0; v < sizeof vectors / sizeof vectors[0]; v++) {
        ff_buf_t out;
        ff_buf_init (&out, 0);
        FF_CHECK (ff_write_base64 (&out, vectors[v][0], strlen (vectors[v][0])) == 0);
        FF_CHECK_STR (out.data ? out.data : "", vectors[v][1]);
        ff_buf_free (&out);
    }
    unsigned char bytes[3001];
    for (size_t i = 0; i < sizeof bytes; i++)
        bytes[i] = (unsigned char) (i * 7 + 3);
    for (size_t size = 760; size < sizeof bytes; size += 113) {
        ff_buf_t out;
        ff_buf_init (&out, 0);
        FF_CHECK (ff_write_base64 (&out, bytes, size) == 0);
        size_t length;
        unsigned char *back = s_base64_decode (out.data, &length);
        FF_CHECK (length == size && memcmp (back, bytes, size) == 0);
        free (back);
        ff_buf_free (&out);
    }
    //  and a limit: refused, not cut
    ff_buf_t small;
    ff_buf_init (&small, 7);
    FF_CHECK (ff_write_base64 (&small, "foobar", 6) == -1 && small.failed);
    ff_buf_free (&small);
}

void
test_export_glb_is_the_gltf_in_a_container (void)
{
    ff_walk_t *walk = s_walk ();
    ff_grid_t *grid = s_plane ();
    s_check_base64 ();
    for (int terrain = 0; terrain < 2; terrain++) {
        ff_buf_t text = s_write (walk, FF_FORMAT_GLTF, terrain ? grid : NULL);
        ff_buf_t binary = s_write (walk, FF_FORMAT_GLB, terrain ? grid : NULL);
        s_gltf_t a = s_read_gltf (&text);
        s_gltf_t b = s_read_glb (&binary);
        //  the same buffer, and the same document but for the uri
        FF_CHECK (a.bin_length == b.bin_length && memcmp (a.bin, b.bin, a.bin_length) == 0);
        json_object_del (json_array_get (json_object_get (a.root, "buffers"), 0), "uri");
        FF_CHECK (json_equal (a.root, b.root));
        s_check_animation (&b, walk, 0);
        s_gltf_free (&a);
        s_gltf_free (&b);
        ff_buf_free (&text);
        ff_buf_free (&binary);
    }
    ff_grid_destroy (&grid);
    s_walk_free (&walk);
}

void
test_export_gltf_terrain_points (void)
{
    ff_walk_t *walk = s_walk ();
    ff_grid_t *grid = s_plane ();
    ff_buf_t out = s_write (walk, FF_FORMAT_GLTF, grid);
    s_gltf_t g = s_read_gltf (&out);
    json_t *node = s_at (g.root, "nodes", 4);
    FF_CHECK (strcmp (json_string_value (json_object_get (node, "name")), "terrain") == 0);
    json_t *mesh = s_at (g.root, "meshes", json_integer_value (json_object_get (node, "mesh")));
    json_t *primitive = json_array_get (json_object_get (mesh, "primitives"), 0);
    FF_CHECK (json_integer_value (json_object_get (primitive, "mode")) == 0); //  POINTS
    json_t *attributes = json_object_get (primitive, "attributes");
    size_t n_points, n_normals;
    float *points = s_floats (&g, json_integer_value (json_object_get (attributes, "POSITION")),
                              "VEC3", &n_points);
    float *normals = s_floats (&g, json_integer_value (json_object_get (attributes, "NORMAL")),
                               "VEC3", &n_normals);
    FF_CHECK (json_object_get (
        s_at (g.root, "accessors", json_integer_value (json_object_get (attributes, "POSITION"))),
        "min"));
    ff_terrain_t *terrain = ff_grid_terrain (grid);
    FF_CHECK (terrain && n_points == terrain->count && n_normals == terrain->count);
    FF_CHECK (memcmp (points, terrain->xyz, sizeof (float) * 3 * terrain->count) == 0);
    FF_CHECK (memcmp (normals, terrain->nrm, sizeof (float) * 3 * terrain->count) == 0);
    //  the vertex views say so
    json_t *view = s_at (
        g.root, "bufferViews",
        json_integer_value (json_object_get (
            s_at (g.root, "accessors", json_integer_value (json_object_get (attributes, "NORMAL"))),
            "bufferView")));
    FF_CHECK (json_integer_value (json_object_get (view, "target")) == 34962);
    ff_terrain_destroy (&terrain);
    free (points);
    free (normals);
    s_check_animation (&g, walk, 0);
    s_gltf_free (&g);
    ff_buf_free (&out);
    ff_grid_destroy (&grid);
    s_walk_free (&walk);
}

void
test_export_gltf_times_never_negative (void)
{
    ff_walk_t *walk = s_walk ();
    //  the walk moved to start at frame -10: time 0 is frame -10
    for (int n = 0; n <= walk->rig.foot_count; n++) {
        ff_track_t *track = n < walk->rig.foot_count ? &walk->feet[n] : &walk->body;
        for (int k = 0; k < track->count; k++)
            track->keys[k].frame -= 11;
    }
    walk->start_frame = -10;
    walk->end_frame = 14;
    ff_buf_t out = s_write (walk, FF_FORMAT_GLTF, NULL);
    s_gltf_t g = s_read_gltf (&out);
    json_t *extras =
        json_object_get (json_object_get (json_object_get (g.root, "asset"), "extras"), "footfall");
    FF_CHECK (json_number_value (json_object_get (extras, "time_zero_frame")) == -10);
    s_check_animation (&g, walk, -10);
    s_gltf_free (&g);
    ff_buf_free (&out);
    s_walk_free (&walk);
}

//  -------------------------------------------------------------------------
//  The upper body's nodes

//  A walk with an upper body: its nodes are prims beside the body in the
//  usda (named, made identifiers and unique with the feet's and the body's,
//  before the terrain's), and glTF nodes with their channels and extras.
void
test_export_upper_body_nodes (void)
{
    ff_walk_t *walk = s_walk ();
    s_add_upper_body (walk);
    ff_buf_t out = s_write (walk, FF_FORMAT_USDA, NULL);
    const char *usda = out.data;
    FF_CHECK (s_count (usda, "def Xform") == 1 + 4 + 5);
    FF_CHECK (s_count (usda, "double3 xformOp:translate.timeSamples = {") == 3 + 4);
    FF_CHECK (s_count (usda, "float3 xformOp:rotateXYZ.timeSamples = {") == 3 + 4);
    //  after the body, in the rig's order, each a child of the root
    const char *body = strstr (usda, "\n    def Xform \"crowd_body\"\n");
    const char *pelvis = strstr (usda, "\n    def Xform \"crowd_body_2\"\n");
    const char *chest = strstr (usda, "\n    def Xform \"chest\"\n    {\n    }\n");
    const char *head = strstr (usda, "\n    def Xform \"terrain\"\n");
    const char *arm = strstr (usda, "\n    def Xform \"L_arm\"\n");
    const char *knee = strstr (usda, "\n    def Xform \"a_knee\"\n");
    FF_CHECK (body && pelvis > body && chest > pelvis && head > chest && arm > head && knee > arm);
    FF_CHECK (!strstr (usda, "\n        def "));
    FF_CHECK_CONTAINS (knee, "            25: (0.4, 1.2, 0.84),\n");
    FF_CHECK_CONTAINS (knee, "            25: (16, 80, 12),\n");
    FF_CHECK (s_count (usda, "{") == s_count (usda, "}"));
    ff_buf_free (&out);
    //  with the terrain, its Points prim gives way to the head's name
    ff_grid_t *grid = s_plane ();
    out = s_write (walk, FF_FORMAT_USDA, grid);
    FF_CHECK_CONTAINS (out.data, "\n    def Points \"terrain_2\"\n");
    ff_buf_free (&out);

    //  glTF and glb: a node per track (names as the rig has them), every
    //  keyed one with its two channels, the nodes' extras
    for (int binary = 0; binary < 2; binary++) {
        out = s_write (walk, binary ? FF_FORMAT_GLB : FF_FORMAT_GLTF, NULL);
        s_gltf_t g = binary ? s_read_glb (&out) : s_read_gltf (&out);
        FF_CHECK (json_array_size (json_object_get (g.root, "nodes")) == 9);
        s_check_animation (&g, walk, 0);
        static const char *const extras[9] = {
            NULL,
            NULL,
            NULL,
            NULL,
            "{\"footfall\": {\"role\": \"pelvis\"}}",
            "{\"footfall\": {\"role\": \"chest\"}}",
            "{\"footfall\": {\"role\": \"head\"}}",
            "{\"footfall\": {\"role\": \"arm\", \"side\": \"left\"}}",
            "{\"footfall\": {\"role\": \"knee\", \"foot\": \"a:foot\"}}"};
        for (int n = 0; n < 9; n++) {
            json_t *got = json_object_get (s_at (g.root, "nodes", n), "extras");
            FF_CHECK_MSG ((got == NULL) == (extras[n] == NULL), "node %d's extras", n);
            if (!got)
                continue;
            json_t *want = json_loads (extras[n], 0, NULL);
            FF_CHECK_MSG (want && json_equal (got, want), "node %d's extras", n);
            json_decref (want);
        }
        FF_CHECK (!json_object_get (g.root, "skins"));
        s_gltf_free (&g);
        ff_buf_free (&out);
    }
    out = s_write (walk, FF_FORMAT_GLTF, grid);
    s_gltf_t g = s_read_gltf (&out);
    FF_CHECK (strcmp (json_string_value (json_object_get (s_at (g.root, "nodes", 9), "name")),
                      "terrain_2")
              == 0);
    s_gltf_free (&g);
    ff_buf_free (&out);

    //  a node's key before frame 0 moves time 0 to it
    walk->nodes[3].keys[0].frame = -2;
    out = s_write (walk, FF_FORMAT_GLTF, NULL);
    g = s_read_gltf (&out);
    json_t *footfall =
        json_object_get (json_object_get (json_object_get (g.root, "asset"), "extras"), "footfall");
    FF_CHECK (json_number_value (json_object_get (footfall, "time_zero_frame")) == -2);
    s_check_animation (&g, walk, -2);
    s_gltf_free (&g);
    ff_buf_free (&out);

    //  a node's keys going back in time: refused, the node named
    walk->nodes[3].keys[2].frame = 3;
    static const ff_walk_format_t formats[] = {FF_FORMAT_USDA, FF_FORMAT_GLTF, FF_FORMAT_GLB};
    for (size_t f = 0; f < sizeof formats / sizeof formats[0]; f++) {
        ff_buf_init (&out, 0);
        ff_err_t err;
        FF_CHECK (ff_walk_write (walk, formats[f], NULL, &out, &err) == -1);
        FF_CHECK (err.code == FF_EINVAL);
        FF_CHECK_CONTAINS (err.message, "L_arm: key 2's frame 3 is before the previous key's (7)");
        ff_buf_free (&out);
    }
    ff_grid_destroy (&grid);
    s_walk_free (&walk);
}

//  -------------------------------------------------------------------------
//  Refusals

void
test_export_refuses_what_it_cannot_write (void)
{
    static const ff_walk_format_t formats[] = {FF_FORMAT_USDA, FF_FORMAT_GLTF, FF_FORMAT_GLB};
    ff_walk_t *walk = s_walk ();
    ff_grid_t *grid = s_plane ();
    ff_terrain_t *terrain = ff_grid_terrain (grid);
    FF_CHECK (terrain);
    for (size_t f = 0; f < sizeof formats / sizeof formats[0]; f++) {
        //  a buffer too small, by a little or by much
        ff_buf_t whole = s_write (walk, formats[f], grid);
        size_t full = whole.length;
        ff_buf_free (&whole);
        size_t limits[] = {0, 16, full / 3, full / 2, full - 1};
        for (size_t l = 1; l < sizeof limits / sizeof limits[0]; l++) {
            size_t limit = limits[l];
            ff_buf_t out;
            ff_buf_init (&out, limit);
            ff_err_t err;
            FF_CHECK (ff_walk_write_with_terrain (walk, formats[f], terrain, &out, &err) == -1);
            FF_CHECK (err.code == FF_ELIMIT);
            FF_CHECK_CONTAINS (err.message, "exceeds its size limit");
            ff_buf_free (&out);
        }
        //  a terrain whose samples alone are past the limit: refused at
        //  once, the samples named (nothing written)
        size_t samples = ff_grid_count (grid);
        size_t per = formats[f] == FF_FORMAT_GLB ? 24 : formats[f] == FF_FORMAT_GLTF ? 32 : 18;
        ff_buf_t out;
        ff_buf_init (&out, samples * per - 1);
        ff_err_t err;
        FF_CHECK (ff_walk_write_with_terrain (walk, formats[f], terrain, &out, &err) == -1);
        FF_CHECK (err.code == FF_ELIMIT && out.length == 0);
        char message[160];
        snprintf (message, sizeof message,
                  "size limit of %zu bytes: the terrain's %zu samples alone take at least %zu",
                  samples * per - 1, samples, samples * per);
        FF_CHECK_CONTAINS (err.message, message);
        //  and one byte more may fit them: the writer is the judge then
        ff_buf_free (&out);
        ff_buf_init (&out, samples * per);
        FF_CHECK (ff_walk_write_with_terrain (walk, formats[f], terrain, &out, &err) == -1);
        FF_CHECK (!strstr (err.message, "samples alone"));
        ff_buf_free (&out);
    }
    //  a key before the one before it
    walk->feet[1].keys[1].frame = 0;
    for (size_t f = 0; f < sizeof formats / sizeof formats[0]; f++) {
        ff_buf_t out;
        ff_buf_init (&out, 0);
        ff_err_t err;
        FF_CHECK (ff_walk_write (walk, formats[f], NULL, &out, &err) == -1);
        FF_CHECK (err.code == FF_EINVAL);
        FF_CHECK_CONTAINS (err.message, "key 1's frame 0 is before the previous key's (1)");
        FF_CHECK_CONTAINS (err.message, formats[f] == FF_FORMAT_USDA ? "a_foot_2" : "a_foot");
        ff_buf_free (&out);
    }
    ff_terrain_destroy (&terrain);
    ff_grid_destroy (&grid);
    s_walk_free (&walk);
}

void
test_export_formats_by_name (void)
{
    const char *names[] = {"usda", "gltf", "glb"};
    for (int i = 0; i < 3; i++) {
        ff_walk_format_t format;
        FF_CHECK (ff_walk_format_from_name (names[i], &format) == 0);
        FF_CHECK (strcmp (ff_walk_format_name (format), names[i]) == 0);
        FF_CHECK (ff_walk_format_takes_terrain (format));
    }
    FF_CHECK (!ff_walk_format_takes_terrain (FF_FORMAT_JSON));
    FF_CHECK (!ff_walk_format_takes_terrain (FF_FORMAT_SVG));
    //  the generator's walks, written in-process: ff_walk_write never adds
    //  the terrain (the farm's bytes), with_terrain only for the three
    ff_walk_t *walk = s_walk ();
    ff_grid_t *grid = s_plane ();
    ff_buf_t plain = s_write (walk, FF_FORMAT_GLB, NULL);
    ff_buf_t grid_given;
    ff_buf_init (&grid_given, 0);
    ff_err_t err;
    FF_CHECK (ff_walk_write (walk, FF_FORMAT_GLB, grid, &grid_given, &err) == 0);
    FF_CHECK (plain.length == grid_given.length
              && memcmp (plain.data, grid_given.data, plain.length) == 0);
    ff_buf_t json_a = s_write (walk, FF_FORMAT_JSON, NULL),
             json_b = s_write (walk, FF_FORMAT_JSON, grid);
    FF_CHECK (json_a.length == json_b.length
              && memcmp (json_a.data, json_b.data, json_a.length) == 0);
    ff_buf_free (&json_a);
    ff_buf_free (&json_b);
    ff_buf_free (&plain);
    ff_buf_free (&grid_given);
    ff_grid_destroy (&grid);
    s_walk_free (&walk);
}
