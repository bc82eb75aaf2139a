/*  ff_write_gltf.c - the walk as glTF 2.0: .gltf (JSON, the buffer embedded
    as a base64 data: URI) or .glb (the binary container: a JSON chunk, then
    a BIN chunk).

    The scene has a node per foot, one for the body and one per upper-body
    node of the walk (pelvis, chest, head, arms, knee pole targets, in the
    rig's order; each with extras.footfall naming its role, and an arm's
    side or a knee's foot), all named from the rig and made unique and all
    roots of the scene (their keys are world transforms), and the terrain's
    node with one POINTS primitive (POSITION and NORMAL) when it is given.
    No skin: a skin binds a mesh to joints, and there is no mesh to bind;
    the nodes are what a rig's controls are constrained to. One animation
    has, per node with keys, a translation and a rotation sampler over the
    same input:
    - input: each kept key's frame / fps in seconds (float32). glTF wants
      them strictly increasing: of two keys at one frame the later is kept
      (ff__export_key_kept); a walk starting before frame 0 is shifted so its
      start frame is time 0 (glTF times are never negative), and the shift
      is in asset.extras.footfall.time_zero_frame;
    - translation: the key's position, float32 (the walk's values exactly);
    - rotation: the key's Euler xyz angles as a unit quaternion (x, y, z, w),
      each on the same side as the one before so LINEAR (slerp) turns the
      short way between keys;
    - interpolation LINEAR.
    Every accessor has its own buffer view (all data are float32, so every
    view starts on a multiple of 4); the animation inputs and POSITION carry
    min and max, written as the exact float32 values. The node's own
    translation and rotation are its first key's, so a reader that ignores
    the animation still sees the first pose. The document is Y-up and in
    metres, as glTF is and the walk is.
*/
#include "ff_bytes.h"
#include "ff_number.h"
#include "ff_version.h"
#include "ff_writers.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#define S_ARRAY_BUFFER 34962
#define S_FLOAT 5126
#define S_GLB_MAGIC 0x46546C67u //  "glTF"
#define S_GLB_JSON 0x4E4F534Au  //  "JSON"
#define S_GLB_BIN 0x004E4942u   //  "BIN\0"

typedef struct
{
    ff_buf_t bin;       //  the buffer's bytes
    ff_buf_t views;     //  the bufferViews array's items
    ff_buf_t accessors; //  the accessors array's items
    int accessor_count; //  = buffer views
    const ff_walk_t *walk;
    double time_zero; //  the frame at time 0
} s_gltf_t;

static void
s_u32 (ff_buf_t *out, uint32_t v)
{
    uint8_t b[4];
    ff_put_u32le (b, v);
    ff_buf_append (out, b, 4);
}

//  A float32, little-endian whatever the host.
static void
s_f32 (ff_buf_t *out, float value)
{
    uint8_t b[4];
    ff_put_f32le (b, value);
    ff_buf_append (out, b, 4);
}

//  The exact value of a float32, so a reader's min/max check compares
//  equal values (the shortest decimal would read back as another double).
static void
s_exact (ff_buf_t *out, float value)
{
    ff_buf_printf (out, "%.17g", (double) value);
}

//  Start an accessor over what was appended to bin since `start`: its buffer
//  view and the accessor itself, min and max (components values each) when
//  given. Returns the accessor's index.
static int
s_accessor (s_gltf_t *self, size_t start, size_t count, const char *type, int components,
            const float *min, const float *max, bool vertex)
{
    int index = self->accessor_count++;
    ff_buf_printf (&self->views, "%s\n    {\"buffer\": 0, \"byteOffset\": %zu, \"byteLength\": %zu",
                   index ? "," : "", start, self->bin.length - start);
    if (vertex)
        ff_buf_printf (&self->views, ", \"target\": %d", S_ARRAY_BUFFER);
    ff_buf_puts (&self->views, "}");
    ff_buf_printf (&self->accessors,
                   "%s\n    {\"bufferView\": %d, \"componentType\": %d, \"count\": %zu, "
                   "\"type\": \"%s\"",
                   index ? "," : "", index, S_FLOAT, count, type);
    for (int bound = 0; min && bound < 2; bound++) {
        ff_buf_puts (&self->accessors, bound ? ", \"max\": [" : ", \"min\": [");
        for (int c = 0; c < components; c++) {
            ff_buf_puts (&self->accessors, c ? ", " : "");
            s_exact (&self->accessors, bound ? max[c] : min[c]);
        }
        ff_buf_puts (&self->accessors, "]");
    }
    ff_buf_puts (&self->accessors, "}");
    return index;
}

//  A value as the walk JSON holds it (float32, snapped: ff_number_snap), so
//  that a walk written here and one read back from its JSON give the same
//  bytes.
static double
s_f (double v)
{
    return (double) (float) ff_number_snap (v);
}

//  The unit quaternion of a key's rotation (its angles as float32, as the
//  JSON has them), on the same side as prev's.
static void
s_quat (ff_vec3 degrees, float prev[4], bool first, float q[4])
{
    ff_quat_t r = ff_euler_xyz_to_quat (ff_v3 (s_f (degrees.x), s_f (degrees.y), s_f (degrees.z)));
    double len = sqrt (r.w * r.w + r.x * r.x + r.y * r.y + r.z * r.z);
    double v[4] = {r.x / len, r.y / len, r.z / len, r.w / len};
    double dot = 0;
    for (int c = 0; c < 4; c++)
        dot += v[c] * prev[c];
    for (int c = 0; c < 4; c++)
        q[c] = (float) ff_number_snap (!first && dot < 0 ? -v[c] : v[c]);
    memcpy (prev, q, sizeof (float) * 4);
}

//  A node's three accessors (times, translations, rotations) into the
//  buffer; their indices into acc. -1 with err filled when two kept keys
//  fall on the same float32 time.
static int
s_track_data (s_gltf_t *self, const ff_track_t *track, const char *name, int acc[3], ff_err_t *err)
{
    size_t start = self->bin.length;
    size_t count = 0;
    float first = 0, last = 0;
    for (int k = 0; k < track->count; k++) {
        if (!ff__export_key_kept (track, k))
            continue;
        float t =
            (float) ((s_f (track->keys[k].frame) - s_f (self->time_zero)) / s_f (self->walk->fps));
        if (count > 0 && !(t > last))
            return ff_err_set (err, FF_EINVAL,
                               "%s: key %d's frame %g is not after the previous key's in glTF's "
                               "float32 seconds (%.9g s)",
                               name, k, track->keys[k].frame, (double) t);
        first = count ? first : t;
        last = t;
        s_f32 (&self->bin, t);
        count++;
    }
    acc[0] = s_accessor (self, start, count, "SCALAR", 1, &first, &last, false);
    start = self->bin.length;
    for (int k = 0; k < track->count; k++)
        if (ff__export_key_kept (track, k)) {
            s_f32 (&self->bin, (float) s_f (track->keys[k].pos.x));
            s_f32 (&self->bin, (float) s_f (track->keys[k].pos.y));
            s_f32 (&self->bin, (float) s_f (track->keys[k].pos.z));
        }
    acc[1] = s_accessor (self, start, count, "VEC3", 3, NULL, NULL, false);
    start = self->bin.length;
    float prev[4] = {0, 0, 0, 1}, q[4];
    bool at_first = true;
    for (int k = 0; k < track->count; k++)
        if (ff__export_key_kept (track, k)) {
            s_quat (track->keys[k].rot, prev, at_first, q);
            at_first = false;
            for (int c = 0; c < 4; c++)
                s_f32 (&self->bin, q[c]);
        }
    acc[2] = s_accessor (self, start, count, "VEC4", 4, NULL, NULL, false);
    return 0;
}

//  The terrain's samples (in its order) as POSITION and NORMAL accessors.
static void
s_terrain_data (s_gltf_t *self, const ff_terrain_t *terrain, int acc[2])
{
    float min[3] = {INFINITY, INFINITY, INFINITY}, max[3] = {-INFINITY, -INFINITY, -INFINITY};
    size_t start = self->bin.length;
    for (size_t i = 0; i < terrain->count * 3 && !self->bin.failed; i++) {
        float v = terrain->xyz[i];
        min[i % 3] = v < min[i % 3] ? v : min[i % 3];
        max[i % 3] = v > max[i % 3] ? v : max[i % 3];
        s_f32 (&self->bin, v);
    }
    acc[0] = s_accessor (self, start, terrain->count, "VEC3", 3, min, max, true);
    start = self->bin.length;
    for (size_t i = 0; i < terrain->count * 3 && !self->bin.failed; i++)
        s_f32 (&self->bin, terrain->nrm[i]);
    acc[1] = s_accessor (self, start, terrain->count, "VEC3", 3, NULL, NULL, true);
}

//  An upper-body node's extras: {"footfall": {"role": ..., "side" (an
//  arm's) or "foot" (a knee's)}}, as the walk JSON has them.
static void
s_node_extras (ff_buf_t *json, const ff_rig_t *rig, const ff_rig_node_t *node)
{
    ff_buf_printf (json, ", \"extras\": {\"footfall\": {\"role\": \"%s\"",
                   ff_node_role_name (node->role));
    if (node->role == FF_NODE_ARM)
        ff_buf_puts (json, node->side > 0 ? ", \"side\": \"left\"" : ", \"side\": \"right\"");
    if (node->role == FF_NODE_KNEE && node->foot >= 0 && node->foot < rig->foot_count) {
        ff_buf_puts (json, ", \"foot\": ");
        ff_buf_json_string (json, rig->feet[node->foot].name);
    }
    ff_buf_puts (json, "}}");
}

//  A node: its name, and its first kept key's pose when it has one (the
//  animation's first sample: of two keys at the first frame, the later;
//  numbers that read back as the same float32 values as the buffer's);
//  an upper-body node's extras (rig_node, else NULL).
static void
s_node (ff_buf_t *json, int index, const char *name, const ff_track_t *track, const ff_rig_t *rig,
        const ff_rig_node_t *rig_node)
{
    ff_buf_puts (json, index ? ",\n    {\"name\": " : "\n    {\"name\": ");
    ff_buf_json_string (json, name);
    int first = 0;
    while (track && first < track->count && !ff__export_key_kept (track, first))
        first++;
    if (track && first < track->count) {
        const ff_key_t *key = &track->keys[first];
        float prev[4] = {0, 0, 0, 1}, q[4];
        s_quat (key->rot, prev, true, q);
        ff__write_vec3 (json, key->pos, ", \"translation\": [", "]");
        ff_buf_puts (json, ", \"rotation\": [");
        for (int c = 0; c < 4; c++) {
            ff_buf_puts (json, c ? ", " : "");
            ff__write_number (json, q[c]);
        }
        ff_buf_puts (json, "]");
    }
    if (!track)
        ff_buf_puts (json, ", \"mesh\": 0");
    if (rig_node)
        s_node_extras (json, rig, rig_node);
    ff_buf_puts (json, "}");
}

//  The JSON document: everything but the buffer's bytes, which the .gltf
//  embeds (uri) and the .glb carries in its BIN chunk.
static void
s_document (s_gltf_t *self, const ff_terrain_t *terrain, const int (*acc)[3],
            const int *terrain_acc, char names[FF__EXPORT_NODES_MAX][FF__EXPORT_NAME_MAX],
            bool binary, ff_buf_t *json)
{
    const ff_walk_t *walk = self->walk;
    const ff_rig_t *rig = &walk->rig;
    int tracks = ff__walk_track_count (walk);
    int nodes = tracks + (terrain ? 1 : 0);
    ff_buf_puts (json,
                 "{\n  \"asset\": {\"version\": \"2.0\", \"generator\": \"footfall " FF_VERSION
                 "\", \"extras\": {\"footfall\": {\"terrain\": ");
    ff_buf_json_string (json, walk->terrain);
    ff_buf_puts (json, ", \"rig\": ");
    ff_buf_json_string (json, rig->name);
    ff_buf_puts (json, ", \"fps\": ");
    ff__write_number (json, walk->fps);
    ff_buf_puts (json, ", \"start_frame\": ");
    ff__write_number (json, walk->start_frame);
    ff_buf_puts (json, ", \"end_frame\": ");
    ff__write_number (json, walk->end_frame);
    ff_buf_puts (json, ", \"time_zero_frame\": ");
    ff__write_number (json, self->time_zero);
    ff_buf_puts (json, "}}},\n  \"scene\": 0,\n  \"scenes\": [{\"nodes\": [");
    for (int n = 0; n < nodes; n++)
        ff_buf_printf (json, n ? ", %d" : "%d", n);
    ff_buf_puts (json, "]}],\n  \"nodes\": [");
    for (int n = 0; n < nodes; n++)
        s_node (json, n, names[n], n < tracks ? ff__walk_track (walk, n) : NULL, rig,
                n < tracks ? ff__walk_track_node (walk, n) : NULL);
    //  each member after this one starts with its comma
    ff_buf_puts (json, "\n  ]");
    if (terrain)
        ff_buf_printf (
            json,
            ",\n  \"meshes\": [{\"name\": \"terrain\", \"primitives\": [{\"attributes\": "
            "{\"POSITION\": %d, \"NORMAL\": %d}, \"mode\": 0}]}]",
            terrain_acc[0], terrain_acc[1]);
    //  an animation must have a channel: none when no node has a key
    int channels = 0;
    for (int n = 0; n < tracks; n++)
        channels += acc[n][0] >= 0;
    if (channels) {
        ff_buf_puts (json, ",\n  \"animations\": [{\"name\": ");
        ff_buf_json_string (json, rig->name);
        ff_buf_puts (json, ", \"samplers\": [");
        int sampler = 0;
        for (int n = 0; n < tracks; n++)
            for (int path = 0; acc[n][0] >= 0 && path < 2; path++)
                ff_buf_printf (json,
                               "%s\n      {\"input\": %d, \"output\": %d, \"interpolation\": "
                               "\"LINEAR\"}",
                               sampler++ ? "," : "", acc[n][0], acc[n][1 + path]);
        ff_buf_puts (json, "\n    ], \"channels\": [");
        sampler = 0;
        for (int n = 0; n < tracks; n++)
            for (int path = 0; acc[n][0] >= 0 && path < 2; path++, sampler++)
                ff_buf_printf (json,
                               "%s\n      {\"sampler\": %d, \"target\": {\"node\": %d, "
                               "\"path\": \"%s\"}}",
                               sampler ? "," : "", sampler, n, path ? "rotation" : "translation");
        ff_buf_puts (json, "\n    ]}]");
    }
    //  glTF arrays are never empty and a buffer has at least a byte: a walk
    //  with no key at all (and no terrain) has none of the three
    if (self->accessor_count == 0) {
        ff_buf_puts (json, "\n}\n");
        return;
    }
    ff_buf_puts (json, ",\n  \"accessors\": [");
    ff_buf_append (json, self->accessors.data ? self->accessors.data : "", self->accessors.length);
    ff_buf_puts (json, "\n  ],\n  \"bufferViews\": [");
    ff_buf_append (json, self->views.data ? self->views.data : "", self->views.length);
    ff_buf_printf (json, "\n  ],\n  \"buffers\": [{\"byteLength\": %zu", self->bin.length);
    if (!binary) {
        ff_buf_puts (json, ", \"uri\": \"data:application/octet-stream;base64,");
        ff_write_base64 (json, self->bin.data, self->bin.length);
        ff_buf_puts (json, "\"");
    }
    ff_buf_puts (json, "}]\n}\n");
}

//  The .glb container: header, JSON chunk padded with spaces, BIN chunk
//  padded with zeros (chunks are 4-byte aligned). -1 with err when it
//  would pass the 32-bit length a glb's header holds (a buffer limit past
//  4 GiB lets it be reached: this is glTF's own limit, not the buffer's).
static int
s_glb (const ff_buf_t *json, const ff_buf_t *bin, ff_buf_t *out, ff_err_t *err)
{
    size_t json_padded = (json->length + 3) & ~(size_t) 3;
    size_t bin_padded = (bin->length + 3) & ~(size_t) 3;
    size_t total = 12 + 8 + json_padded + (bin->length ? 8 + bin_padded : 0);
    if (total > UINT32_MAX)
        return ff_err_set (err, FF_ELIMIT,
                           "the glb would be %zu bytes, past the %lu a glb's 32-bit length can "
                           "say (write gltf, or fewer terrain samples)",
                           total, (unsigned long) UINT32_MAX);
    s_u32 (out, S_GLB_MAGIC);
    s_u32 (out, 2);
    s_u32 (out, (uint32_t) total);
    s_u32 (out, (uint32_t) json_padded);
    s_u32 (out, S_GLB_JSON);
    ff_buf_append (out, json->data, json->length);
    ff_buf_append (out, "   ", json_padded - json->length);
    if (bin->length) {
        s_u32 (out, (uint32_t) bin_padded);
        s_u32 (out, S_GLB_BIN);
        ff_buf_append (out, bin->data, bin->length);
        ff_buf_append (out, "\0\0\0", bin_padded - bin->length);
    }
    return 0;
}

int
ff_write_gltf (const ff_walk_t *walk, const ff_terrain_t *terrain, bool binary, ff_buf_t *out,
               ff_err_t *err)
{
    char names[FF__EXPORT_NODES_MAX][FF__EXPORT_NAME_MAX];
    ff__export_names (walk, terrain != NULL, false, names);
    int tracks = ff__walk_track_count (walk);
    s_gltf_t self = {.walk = walk, .time_zero = walk->start_frame < 0 ? walk->start_frame : 0};
    ff_buf_init (&self.bin, out->limit);
    ff_buf_init (&self.views, out->limit);
    ff_buf_init (&self.accessors, out->limit);
    //  the glb's JSON chunk; a .gltf's document goes straight into out
    //  (with a large terrain it is most of the output: no second copy)
    ff_buf_t json;
    ff_buf_init (&json, out->limit);
    ff_buf_t *document = binary ? &json : out;
    int acc[FF__EXPORT_NODES_MAX][3];
    int terrain_acc[2] = {-1, -1};
    int rc = -1;
    for (int n = 0; n < tracks; n++) {
        const ff_track_t *track = ff__walk_track (walk, n);
        int kept = ff__export_check_track (track, names[n], err);
        if (kept < 0)
            goto done;
        acc[n][0] = acc[n][1] = acc[n][2] = -1;
        //  a frame before time zero would be a negative time: the reader
        //  may hold keys before the start frame
        if (kept > 0 && track->keys[0].frame < self.time_zero)
            self.time_zero = track->keys[0].frame;
    }
    for (int n = 0; n < tracks; n++) {
        const ff_track_t *track = ff__walk_track (walk, n);
        if (track->count > 0 && s_track_data (&self, track, names[n], acc[n], err))
            goto done;
    }
    if (terrain)
        s_terrain_data (&self, terrain, terrain_acc);
    s_document (&self, terrain, (const int (*)[3]) acc, terrain_acc, names, binary, document);
    if (self.bin.failed || self.views.failed || self.accessors.failed || document->failed) {
        out->failed = true;
        goto done;
    }
    if (binary && s_glb (&json, &self.bin, out, err))
        goto done;
    rc = out->failed ? -1 : 0;
done:
    ff_buf_free (&json);
    ff_buf_free (&self.accessors);
    ff_buf_free (&self.views);
    ff_buf_free (&self.bin);
    return rc;
}
