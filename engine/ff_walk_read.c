/*  ff_walk_read.c - the walk JSON, read back and checked field by field. */
#include "ff_walk_read.h"
#include "ff_json_fields.h"
#include "ff_terrain.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <jansson.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define S_FORMAT "footfall.walk"
#define S_VERSION 1
//  A foot is keyed at most three times a step, plus its first key and a hold.
#define S_MAX_KEYS (3 * FF_WALK_MAX_STEPS + 2)
#define S_MAX_STEP_RECORDS (FF_WALK_MAX_STEPS * FF_RIG_MAX_FEET)
#define S_FIELD_MAX 96

//  Angles are read within what the longest walk can unwrap (ff_rotation.h):
//  a walk of more steps could pass FF_EULER_LIMIT, and its curves would then
//  jump by a turn where they met it.
_Static_assert (FF_EULER_LIMIT >= 360LL * FF_WALK_MAX_STEPS + 180,
                "FF_EULER_LIMIT is less than FF_WALK_MAX_STEPS steps can unwrap: raise it, "
                "and footfall.walk.EULER_LIMIT with it");

typedef struct
{
    const char *source;
    ff_walk_t *walk;
    ff_err_t *err;
} s_reader_t;

//  -------------------------------------------------------------------------
//  Field readers: each names the field (its path in the document).

static int s_fail (s_reader_t *self, ff_status_t code, const char *format, ...)
    __attribute__ ((format (printf, 3, 4)));

static int
s_fail (s_reader_t *self, ff_status_t code, const char *format, ...)
{
    char message[FF_ERR_MESSAGE_MAX];
    va_list args;
    va_start (args, format);
    vsnprintf (message, sizeof message, format, args);
    va_end (args);
    return ff_err_set (self->err, code, "%s: %s", self->source, message);
}

static int
s_known_keys (s_reader_t *self, json_t *object, const char *const *known, const char *where)
{
    const char *key = ff_json_unknown_key (object, known);
    if (key)
        return s_fail (self, FF_EINVAL, "%s%s'%.60s' is not a walk field", where,
                       *where ? ": " : "", key);
    return 0;
}

static int
s_object (s_reader_t *self, json_t *value, const char *field)
{
    if (!json_is_object (value))
        return s_fail (self, FF_EINVAL, "%s: %s", field, value ? "expected an object" : "missing");
    return 0;
}

static int
s_array (s_reader_t *self, json_t *value, const char *field, size_t limit)
{
    if (!json_is_array (value))
        return s_fail (self, FF_EINVAL, "%s: %s", field, value ? "expected an array" : "missing");
    if (json_array_size (value) > limit)
        return s_fail (self, FF_ELIMIT, "%s: %zu entries, more than the limit of %zu", field,
                       json_array_size (value), limit);
    return 0;
}

static int
s_number (s_reader_t *self, json_t *value, const char *field, double lo, double hi, double *out)
{
    if (!json_is_number (value))
        return s_fail (self, FF_EINVAL, "%s: %s", field, value ? "expected a number" : "missing");
    double v = json_number_value (value);
    if (!(v >= lo && v <= hi))
        return s_fail (self, FF_EINVAL, "%s: %.9g is outside [%.9g, %.9g]", field, v, lo, hi);
    *out = v;
    return 0;
}

static int
s_integer (s_reader_t *self, json_t *value, const char *field, int lo, int hi, int *out)
{
    if (!json_is_integer (value))
        return s_fail (self, FF_EINVAL, "%s: %s", field, value ? "expected an integer" : "missing");
    json_int_t v = json_integer_value (value);
    if (v < lo || v > hi)
        return s_fail (self, FF_EINVAL, "%s: %lld is outside [%d, %d]", field, (long long) v, lo,
                       hi);
    *out = (int) v;
    return 0;
}

static int
s_vector (s_reader_t *self, json_t *value, const char *field, double limit, ff_vec3 *out)
{
    if (!json_is_array (value) || json_array_size (value) != 3)
        return s_fail (self, FF_EINVAL, "%s: %s", field,
                       value ? "expected an array of 3 numbers" : "missing");
    double v[3];
    for (int i = 0; i < 3; i++) {
        json_t *item = json_array_get (value, (size_t) i);
        if (!json_is_number (item))
            return s_fail (self, FF_EINVAL, "%s[%d]: expected a number", field, i);
        v[i] = json_number_value (item);
        if (!(fabs (v[i]) <= limit))
            return s_fail (self, FF_EINVAL, "%s[%d]: %.9g is outside [-%.9g, %.9g]", field, i, v[i],
                           limit, limit);
    }
    *out = ff_v3 (v[0], v[1], v[2]);
    return 0;
}

//  Names go into MEL commands and USD prim paths: the rig's rule for them.
static int
s_name (s_reader_t *self, json_t *value, const char *field, char out[FF_RIG_NAME_MAX])
{
    if (!json_is_string (value))
        return s_fail (self, FF_EINVAL, "%s: %s", field, value ? "expected a string" : "missing");
    const char *text = json_string_value (value);
    if (!ff_rig_name_is_valid (text))
        return s_fail (self, FF_EINVAL,
                       "%s: '%.80s' is not a valid name (1 to %d letters, digits, '_', ':' or "
                       "'|', not starting with a digit)",
                       field, text, FF_RIG_NAME_MAX - 1);
    snprintf (out, FF_RIG_NAME_MAX, "%s", text);
    return 0;
}

static int
s_string_is (s_reader_t *self, json_t *value, const char *field, const char *expected)
{
    if (!json_is_string (value) || strcmp (json_string_value (value), expected) != 0)
        return s_fail (self, FF_EINVAL, "%s: expected \"%s\"", field, expected);
    return 0;
}

static int
s_frame (s_reader_t *self, json_t *value, const char *field, double *out)
{
    return s_number (self, value, field, -FF_WALK_LAST_FRAME, FF_WALK_LAST_FRAME, out);
}

//  -------------------------------------------------------------------------
//  The parts of a walk

static int
s_read_track (s_reader_t *self, json_t *keys, const char *where, ff_track_t *track)
{
    char field[S_FIELD_MAX];
    snprintf (field, sizeof field, "%s.keys", where);
    if (s_array (self, keys, field, S_MAX_KEYS))
        return -1;
    size_t count = json_array_size (keys);
    if (count == 0)
        return s_fail (self, FF_EINVAL, "%s: a track has at least its first key", field);
    track->keys = calloc (count, sizeof *track->keys);
    if (!track->keys)
        return s_fail (self, FF_ENOMEM, "out of memory for %zu keys", count);
    track->capacity = (int) count;
    static const char *const known[] = {"frame", "pos", "rot", NULL};
    for (size_t k = 0; k < count; k++) {
        json_t *record = json_array_get (keys, k);
        ff_key_t *key = &track->keys[k];
        snprintf (field, sizeof field, "%s.keys[%zu]", where, k);
        if (s_object (self, record, field) || s_known_keys (self, record, known, field))
            return -1;
        char item[S_FIELD_MAX + 8];
        snprintf (item, sizeof item, "%s.frame", field);
        if (s_frame (self, json_object_get (record, "frame"), item, &key->frame))
            return -1;
        snprintf (item, sizeof item, "%s.pos", field);
        if (s_vector (self, json_object_get (record, "pos"), item, FF_COORD_LIMIT, &key->pos))
            return -1;
        snprintf (item, sizeof item, "%s.rot", field);
        if (s_vector (self, json_object_get (record, "rot"), item, FF_EULER_LIMIT, &key->rot))
            return -1;
        //  Equal frames happen (a lift on the frame of the previous landing is
        //  left out, never doubled); frames going back never do.
        if (k > 0 && key->frame < track->keys[k - 1].frame)
            return s_fail (self, FF_EINVAL,
                           "%s.frame: frame %.9g comes before the previous key's (%.9g)", field,
                           key->frame, track->keys[k - 1].frame);
        track->count++;
    }
    return 0;
}

//  The upper body's nodes: each its name (unique among the feet, the body
//  and the nodes), its role ("arm" with a side, "knee" with its foot's
//  name), its track; one of each single role, in the roles' order, as a rig
//  declares them.
static int
s_read_nodes (s_reader_t *self, json_t *nodes)
{
    ff_walk_t *walk = self->walk;
    ff_rig_t *rig = &walk->rig;
    if (s_array (self, nodes, "nodes", FF_RIG_MAX_NODES))
        return -1;
    if (json_array_size (nodes) == 0)
        return s_fail (self, FF_EINVAL, "nodes: empty (a walk without nodes leaves it out)");
    static const char *const plain[] = {"name", "role", "keys", NULL};
    static const char *const arm[] = {"name", "role", "side", "keys", NULL};
    static const char *const knee[] = {"name", "role", "foot", "keys", NULL};
    char field[S_FIELD_MAX], item[S_FIELD_MAX + 8];
    int arms = 0, last_foot = -1;
    for (size_t n = 0; n < json_array_size (nodes); n++) {
        json_t *record = json_array_get (nodes, n);
        ff_rig_node_t *node = &rig->nodes[n];
        snprintf (field, sizeof field, "nodes[%zu]", n);
        if (s_object (self, record, field))
            return -1;
        json_t *role = json_object_get (record, "role");
        const char *text = json_is_string (role) ? json_string_value (role) : "";
        node->role = FF_NODE_ROLE_COUNT;
        for (int r = 0; r < FF_NODE_ROLE_COUNT; r++)
            if (strcmp (text, ff_node_role_name ((ff_node_role_t) r)) == 0)
                node->role = (ff_node_role_t) r;
        if (node->role == FF_NODE_ROLE_COUNT)
            return s_fail (self, FF_EINVAL,
                           "%s.role: expected pelvis, chest, head, shoulders, tail, arm or knee",
                           field);
        if (n && (node->role < rig->nodes[n - 1].role
                  || (node->role == rig->nodes[n - 1].role && node->role < FF_NODE_ARM)))
            return s_fail (self, FF_EINVAL,
                           "%s.role: '%s' out of order (one of each, pelvis, chest, head, "
                           "shoulders, tail, then the arms and the knees)",
                           field, text);
        if (s_known_keys (self, record,
                          node->role == FF_NODE_ARM ? arm : node->role == FF_NODE_KNEE ? knee : plain,
                          field))
            return -1;
        snprintf (item, sizeof item, "%s.name", field);
        if (s_name (self, json_object_get (record, "name"), item, node->name))
            return -1;
        bool taken = strcmp (node->name, rig->body_name) == 0;
        for (int f = 0; f < rig->foot_count && !taken; f++)
            taken = strcmp (node->name, rig->feet[f].name) == 0;
        for (size_t m = 0; m < n && !taken; m++)
            taken = strcmp (node->name, rig->nodes[m].name) == 0;
        if (taken)
            return s_fail (self, FF_EINVAL, "%s: '%s' already names a foot, the body or a node",
                           item, node->name);
        node->foot = -1;
        node->side = 0;
        if (node->role == FF_NODE_ARM) {
            json_t *side = json_object_get (record, "side");
            const char *which = json_is_string (side) ? json_string_value (side) : "";
            node->side = strcmp (which, "left") == 0 ? 1 : strcmp (which, "right") == 0 ? -1 : 0;
            if (!node->side)
                return s_fail (self, FF_EINVAL, "%s.side: expected \"left\" or \"right\"",
                               field);
            if (++arms > FF_RIG_MAX_ARMS)
                return s_fail (self, FF_ELIMIT, "%s: more than %d arms", field, FF_RIG_MAX_ARMS);
        }
        if (node->role == FF_NODE_KNEE) {
            json_t *foot = json_object_get (record, "foot");
            const char *name = json_is_string (foot) ? json_string_value (foot) : "";
            for (int f = 0; f < rig->foot_count; f++)
                if (strcmp (name, rig->feet[f].name) == 0)
                    node->foot = f;
            if (node->foot < 0)
                return s_fail (self, FF_EINVAL, "%s.foot: expected the name of one of the feet",
                               field);
            if (node->foot <= last_foot)
                return s_fail (self, FF_EINVAL,
                               "%s.foot: '%s' out of order (the knees come in the feet's order, "
                               "one each)",
                               field, name);
            last_foot = node->foot;
        }
        node->rest = ff_v3 (0, 0, 0);
        rig->node_count = (int) n + 1;
        walk->node_count = (int) n + 1;
        if (s_read_track (self, json_object_get (record, "keys"), field, &walk->nodes[n]))
            return -1;
    }
    return 0;
}

static int
s_read_feet (s_reader_t *self, json_t *feet)
{
    ff_walk_t *walk = self->walk;
    if (s_array (self, feet, "feet", FF_RIG_MAX_FEET))
        return -1;
    if (json_array_size (feet) == 0)
        return s_fail (self, FF_EINVAL, "feet: a walk has at least one foot");
    static const char *const known[] = {"name", "keys", NULL};
    char field[S_FIELD_MAX];
    for (size_t f = 0; f < json_array_size (feet); f++) {
        json_t *foot = json_array_get (feet, f);
        snprintf (field, sizeof field, "feet[%zu]", f);
        if (s_object (self, foot, field) || s_known_keys (self, foot, known, field))
            return -1;
        char item[S_FIELD_MAX + 8];
        snprintf (item, sizeof item, "%s.name", field);
        if (s_name (self, json_object_get (foot, "name"), item, walk->rig.feet[f].name))
            return -1;
        for (size_t g = 0; g < f; g++)
            if (strcmp (walk->rig.feet[g].name, walk->rig.feet[f].name) == 0)
                return s_fail (self, FF_EINVAL, "%s: '%s' is also the name of feet[%zu]", item,
                               walk->rig.feet[f].name, g);
        walk->rig.feet[f].group = -1;
        walk->rig.foot_count = (int) f + 1;
        if (s_read_track (self, json_object_get (foot, "keys"), field, &walk->feet[f]))
            return -1;
    }
    return 0;
}

static int
s_foot_index (const ff_rig_t *rig, const char *name)
{
    for (int f = 0; f < rig->foot_count; f++)
        if (strcmp (rig->feet[f].name, name) == 0)
            return f;
    return -1;
}

//  A step names its foot and its group; the groups are learnt in the order
//  they first step, which is the rig's gait order.
static int
s_step_group (s_reader_t *self, json_t *value, const char *field, int foot, int *group)
{
    ff_rig_t *rig = &self->walk->rig;
    char name[FF_RIG_NAME_MAX];
    if (s_name (self, value, field, name))
        return -1;
    int g = 0;
    while (g < rig->group_count && strcmp (rig->groups[g], name) != 0)
        g++;
    if (g == rig->group_count) {
        if (rig->group_count == FF_RIG_MAX_FEET)
            return s_fail (self, FF_ELIMIT, "%s: more than %d gait groups", field, FF_RIG_MAX_FEET);
        snprintf (rig->groups[g], FF_RIG_NAME_MAX, "%s", name);
        rig->group_count++;
    }
    if (rig->feet[foot].group < 0)
        rig->feet[foot].group = g;
    else if (rig->feet[foot].group != g)
        return s_fail (self, FF_EINVAL, "%s: '%s' steps in group '%s' here and '%s' before", field,
                       rig->feet[foot].name, name, rig->groups[rig->feet[foot].group]);
    *group = g;
    return 0;
}

static int
s_read_steps (s_reader_t *self, json_t *steps)
{
    ff_walk_t *walk = self->walk;
    if (s_array (self, steps, "steps", S_MAX_STEP_RECORDS))
        return -1;
    size_t count = json_array_size (steps);
    if (count) {
        walk->steps = calloc (count, sizeof *walk->steps);
        if (!walk->steps)
            return s_fail (self, FF_ENOMEM, "out of memory for %zu steps", count);
        walk->step_capacity = (int) count;
    }
    static const char *const known[] = {
        "foot",         "group",      "start",       "mid",       "end",
        "normal_start", "normal_end", "start_frame", "end_frame", NULL};
    char field[S_FIELD_MAX], item[S_FIELD_MAX + 16];
    for (size_t s = 0; s < count; s++) {
        json_t *record = json_array_get (steps, s);
        ff_step_t *step = &walk->steps[s];
        snprintf (field, sizeof field, "steps[%zu]", s);
        if (s_object (self, record, field) || s_known_keys (self, record, known, field))
            return -1;
        char foot[FF_RIG_NAME_MAX];
        snprintf (item, sizeof item, "%s.foot", field);
        if (s_name (self, json_object_get (record, "foot"), item, foot))
            return -1;
        step->foot = s_foot_index (&walk->rig, foot);
        if (step->foot < 0)
            return s_fail (self, FF_EINVAL, "%s: '%s' is not one of the walk's feet", item, foot);
        snprintf (item, sizeof item, "%s.group", field);
        if (s_step_group (self, json_object_get (record, "group"), item, step->foot, &step->group))
            return -1;
        struct
        {
            const char *key;
            ff_vec3 *out;
            double limit;
        } vectors[] = {{"start", &step->start, FF_COORD_LIMIT},
                       {"mid", &step->mid, FF_COORD_LIMIT},
                       {"end", &step->end, FF_COORD_LIMIT},
                       {"normal_start", &step->normal_start, 1.001},
                       {"normal_end", &step->normal_end, 1.001}};
        for (size_t v = 0; v < sizeof vectors / sizeof vectors[0]; v++) {
            snprintf (item, sizeof item, "%s.%s", field, vectors[v].key);
            if (s_vector (self, json_object_get (record, vectors[v].key), item, vectors[v].limit,
                          vectors[v].out))
                return -1;
        }
        snprintf (item, sizeof item, "%s.start_frame", field);
        if (s_frame (self, json_object_get (record, "start_frame"), item, &step->start_frame))
            return -1;
        snprintf (item, sizeof item, "%s.end_frame", field);
        if (s_frame (self, json_object_get (record, "end_frame"), item, &step->end_frame))
            return -1;
        if (step->end_frame <= step->start_frame)
            return s_fail (self, FF_EINVAL, "%s: end_frame %.9g is not after start_frame %.9g",
                           field, step->end_frame, step->start_frame);
        walk->step_count++;
    }
    //  A foot that never stepped is in group 0, and a walk with no steps has
    //  one group named after nothing (as the header says): every foot's
    //  group indexes rig->groups, so a writer of the rig cannot read
    //  groups[-1].
    ff_rig_t *rig = &walk->rig;
    if (rig->group_count == 0) {
        rig->groups[0][0] = '\0';
        rig->group_count = 1;
    }
    for (int f = 0; f < rig->foot_count; f++)
        if (rig->feet[f].group < 0)
            rig->feet[f].group = 0;
    //  The frames per step are not written out: any step's length is it.
    if (count) {
        double length = walk->steps[0].end_frame - walk->steps[0].start_frame;
        walk->frames_per_step = length <= 100000 ? (int) length : 0;
    }
    return 0;
}

static int
s_read_warnings (s_reader_t *self, json_t *warnings)
{
    ff_walk_t *walk = self->walk;
    if (s_array (self, warnings, "warnings", FF_WALK_MAX_WARNINGS))
        return -1;
    for (size_t w = 0; w < json_array_size (warnings); w++) {
        json_t *value = json_array_get (warnings, w);
        if (!json_is_string (value))
            return s_fail (self, FF_EINVAL, "warnings[%zu]: expected a string", w);
        size_t length = json_string_length (value);
        if (length >= sizeof walk->warnings[0] || memchr (json_string_value (value), 0, length))
            return s_fail (self, FF_EINVAL, "warnings[%zu]: longer than %zu bytes, or holds NUL", w,
                           sizeof walk->warnings[0] - 1);
        memcpy (walk->warnings[w], json_string_value (value), length + 1);
        walk->warning_count++;
    }
    return 0;
}

//  A natural walk says so, and that it is played linearly within its key
//  tolerance; a walk without them is a thesis walk (the DCC interpolates).
static int
s_read_style (s_reader_t *self, json_t *root)
{
    ff_walk_t *walk = self->walk;
    json_t *style = json_object_get (root, "style");
    walk->style = FF_STYLE_THESIS;
    walk->key_tolerance = FF_WALK_KEY_TOLERANCE;
    if (!style) {
        if (json_object_get (root, "interpolation") || json_object_get (root, "key_tolerance"))
            return s_fail (self, FF_EINVAL,
                           "interpolation, key_tolerance: only in a walk with a style");
        return 0;
    }
    if (s_string_is (self, style, "style", "natural")
        || s_string_is (self, json_object_get (root, "interpolation"), "interpolation", "linear")
        || s_number (self, json_object_get (root, "key_tolerance"), "key_tolerance", 0, 1000,
                     &walk->key_tolerance))
        return -1;
    walk->style = FF_STYLE_NATURAL;
    return 0;
}

static int
s_read_walk (s_reader_t *self, json_t *root)
{
    ff_walk_t *walk = self->walk;
    static const char *const known[] = {
        "format",     "version",        "terrain", "rig",  "fps",  "start_frame", "end_frame",
        "steps_done", "rotation_order", "steps",   "feet", "body", "warnings",    "style",
        "interpolation", "key_tolerance", "nodes", NULL};
    if (!json_is_object (root))
        return s_fail (self, FF_EINVAL, "expected a JSON object (a walk)");
    if (s_string_is (self, json_object_get (root, "format"), "format", S_FORMAT))
        return -1;
    json_t *version = json_object_get (root, "version");
    if (!json_is_integer (version))
        return s_fail (self, FF_EINVAL, "version: expected an integer");
    if (json_integer_value (version) != S_VERSION)
        return s_fail (self, FF_EINVAL, "version: %lld, and this footfall reads walk version %d",
                       (long long) json_integer_value (version), S_VERSION);
    if (s_known_keys (self, root, known, ""))
        return -1;
    json_t *terrain = json_object_get (root, "terrain");
    if (!json_is_string (terrain) || !ff_terrain_id_is_valid (json_string_value (terrain)))
        return s_fail (self, FF_EINVAL, "terrain: expected a terrain id (64 lowercase hex digits)");
    snprintf (walk->terrain, sizeof walk->terrain, "%s", json_string_value (terrain));
    if (s_name (self, json_object_get (root, "rig"), "rig", walk->rig.name)
        || s_number (self, json_object_get (root, "fps"), "fps", 1, 1000, &walk->fps)
        || s_frame (self, json_object_get (root, "start_frame"), "start_frame", &walk->start_frame)
        || s_frame (self, json_object_get (root, "end_frame"), "end_frame", &walk->end_frame)
        || s_integer (self, json_object_get (root, "steps_done"), "steps_done", 0,
                      FF_WALK_MAX_STEPS, &walk->steps_done)
        || s_string_is (self, json_object_get (root, "rotation_order"), "rotation_order", "xyz"))
        return -1;
    if (walk->end_frame < walk->start_frame)
        return s_fail (self, FF_EINVAL, "end_frame: %.9g is before start_frame %.9g",
                       walk->end_frame, walk->start_frame);
    if (s_read_style (self, root))
        return -1;
    //  The feet first: the steps refer to them by name.
    if (s_read_feet (self, json_object_get (root, "feet"))
        || s_read_steps (self, json_object_get (root, "steps")))
        return -1;
    json_t *body = json_object_get (root, "body");
    static const char *const body_keys[] = {"name", "keys", NULL};
    if (s_object (self, body, "body") || s_known_keys (self, body, body_keys, "body")
        || s_name (self, json_object_get (body, "name"), "body.name", walk->rig.body_name)
        || s_read_track (self, json_object_get (body, "keys"), "body", &walk->body))
        return -1;
    //  as a rig refuses it: MEL would key one node from two tracks
    for (int f = 0; f < walk->rig.foot_count; f++)
        if (strcmp (walk->rig.feet[f].name, walk->rig.body_name) == 0)
            return s_fail (self, FF_EINVAL, "body.name: '%s' is also the name of feet[%d]",
                           walk->rig.body_name, f);
    json_t *nodes = json_object_get (root, "nodes");
    if (nodes && s_read_nodes (self, nodes))
        return -1;
    return s_read_warnings (self, json_object_get (root, "warnings"));
}

ff_walk_t *
ff_walk_read_json (const char *text, size_t size, const char *source, ff_err_t *err)
{
    if (size > FF_WALK_JSON_MAX) {
        ff_err_set (err, FF_ELIMIT, "%s: %zu bytes, more than the %u-byte limit for a walk", source,
                    size, FF_WALK_JSON_MAX);
        return NULL;
    }
    json_error_t parse_error;
    json_t *root = json_loadb (text, size, JSON_REJECT_DUPLICATES, &parse_error);
    if (!root) {
        ff_err_set (err, FF_EINVAL, "%s:%d:%d: %s", source, parse_error.line, parse_error.column,
                    parse_error.text);
        return NULL;
    }
    s_reader_t reader = {.source = source, .walk = calloc (1, sizeof (ff_walk_t)), .err = err};
    if (!reader.walk)
        ff_err_set (err, FF_ENOMEM, "out of memory");
    else if (s_read_walk (&reader, root))
        ff_walk_destroy (&reader.walk);
    json_decref (root);
    return reader.walk;
}

ff_walk_t *
ff_walk_load_json (const char *path, ff_err_t *err)
{
    bool use_stdin = strcmp (path, "-") == 0;
    FILE *file = use_stdin ? stdin : fopen (path, "rb");
    if (!file) {
        ff_err_set (err, FF_EIO, "%s: %s", path, strerror (errno));
        return NULL;
    }
    //  Grow as the file is read: most walks are far smaller than the limit.
    ff_buf_t text;
    ff_buf_init (&text, FF_WALK_JSON_MAX);
    char chunk[65536];
    size_t got, total = 0;
    while (total <= FF_WALK_JSON_MAX && (got = fread (chunk, 1, sizeof chunk, file)) > 0) {
        total += got;
        if (total <= FF_WALK_JSON_MAX)
            ff_buf_append (&text, chunk, got);
    }
    //  errno as fread left it: a directory opens, and fails here (EISDIR)
    int read_errno = ferror (file) ? errno : 0;
    bool failed = ferror (file);
    if (!use_stdin)
        fclose (file);
    ff_walk_t *walk = NULL;
    if (failed)
        ff_err_set (err, FF_EIO, "%s: read error: %s", path,
                    read_errno ? strerror (read_errno) : "unknown");
    else if (total > FF_WALK_JSON_MAX)
        ff_err_set (err, FF_ELIMIT, "%s: larger than the %u-byte limit for a walk", path,
                    FF_WALK_JSON_MAX);
    else if (text.failed)
        ff_err_set (err, FF_ENOMEM, "%s: out of memory", path);
    else
        walk = ff_walk_read_json (text.data ? text.data : "", text.length, path, err);
    ff_buf_free (&text);
    return walk;
}
