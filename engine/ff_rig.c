/*  ff_rig.c - rigs: JSON in and out, validation, templates. */
#include "ff_rig.h"
#include "ff_json_fields.h"
#include "ff_terrain.h"

#include <assert.h>
#include <errno.h>
#include <jansson.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define S_FORMAT "footfall.rig"
#define S_VERSION 1

//  Maya's rule for node names, and for the ':' (namespace) and '|' (DAG
//  path) separated parts of a longer one: letters, digits and '_', never a
//  digit first, never empty. A single leading '|' or ':' (the root) is allowed.
bool
ff_rig_name_is_valid (const char *text)
{
    size_t length = strlen (text);
    if (length == 0 || length >= FF_RIG_NAME_MAX)
        return false;
    size_t i = (text[0] == '|' || text[0] == ':') ? 1 : 0;
    bool part_start = true;
    if (i == length)
        return false;
    for (; i < length; i++) {
        char c = text[i];
        bool letter = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_';
        bool digit = c >= '0' && c <= '9';
        if (c == ':' || c == '|') {
            if (part_start)
                return false; //  an empty part
            part_start = true;
            continue;
        }
        if (!(letter || digit) || (part_start && digit))
            return false;
        part_start = false;
    }
    return !part_start;
}

//  -------------------------------------------------------------------------
//  Field readers: each names the field in its error.

static int
s_vector (json_t *value, const char *field, ff_vec3 *out, ff_err_t *err)
{
    if (!json_is_array (value) || json_array_size (value) != 3)
        return ff_err_set (err, FF_EINVAL, "%s: expected an array of 3 numbers", field);
    double v[3];
    for (int i = 0; i < 3; i++) {
        json_t *item = json_array_get (value, (size_t) i);
        if (!json_is_number (item))
            return ff_err_set (err, FF_EINVAL, "%s[%d]: expected a number", field, i);
        v[i] = json_number_value (item);
        if (!isfinite (v[i]) || fabs (v[i]) > FF_COORD_LIMIT)
            return ff_err_set (err, FF_EINVAL, "%s[%d]: %g is out of range", field, i, v[i]);
    }
    *out = ff_v3 (v[0], v[1], v[2]);
    return 0;
}

static int
s_number (json_t *value, const char *field, double lo, double hi, double *out, ff_err_t *err)
{
    if (!json_is_number (value))
        return ff_err_set (err, FF_EINVAL, "%s: expected a number", field);
    double v = json_number_value (value);
    if (!(v >= lo && v <= hi))
        return ff_err_set (err, FF_EINVAL, "%s: %g is outside [%g, %g]", field, v, lo, hi);
    *out = v;
    return 0;
}

static int
s_name (json_t *value, const char *field, char out[FF_RIG_NAME_MAX], ff_err_t *err)
{
    if (!json_is_string (value))
        return ff_err_set (err, FF_EINVAL, "%s: expected a string", field);
    const char *text = json_string_value (value);
    if (!ff_rig_name_is_valid (text))
        return ff_err_set (err, FF_EINVAL,
                           "%s: '%.80s' is not a valid name (1 to %d letters, "
                           "digits, '_', ':' or '|', not starting with a digit)",
                           field, text, FF_RIG_NAME_MAX - 1);
    snprintf (out, FF_RIG_NAME_MAX, "%s", text);
    return 0;
}

//  Refuse any key not in `known`: a misspelt field must not be ignored.
static int
s_known_keys (json_t *object, const char *const *known, const char *where, ff_err_t *err)
{
    const char *key = ff_json_unknown_key (object, known);
    if (key)
        return ff_err_set (err, FF_EINVAL, "%s%s'%.60s' is not a rig field", where,
                           *where ? ": " : "", key);
    return 0;
}

static int
s_group_index (ff_rig_t *rig, const char *name)
{
    for (int g = 0; g < rig->group_count; g++)
        if (strcmp (rig->groups[g], name) == 0)
            return g;
    return -1;
}

static int
s_parse_feet (ff_rig_t *rig, json_t *feet, char (*foot_groups)[FF_RIG_NAME_MAX], ff_err_t *err)
{
    static const char *const known[] = {"name", "rest", "group", "hip", "leg_length", "knee",
                                        NULL};
    if (!json_is_array (feet) || json_array_size (feet) == 0)
        return ff_err_set (err, FF_EINVAL, "feet: expected a non-empty array");
    if (json_array_size (feet) > FF_RIG_MAX_FEET)
        return ff_err_set (err, FF_ELIMIT, "feet: %zu feet, more than the limit of %d",
                           json_array_size (feet), FF_RIG_MAX_FEET);
    rig->foot_count = (int) json_array_size (feet);
    for (int i = 0; i < rig->foot_count; i++) {
        json_t *foot = json_array_get (feet, (size_t) i);
        char field[64];
        snprintf (field, sizeof field, "feet[%d]", i);
        if (!json_is_object (foot))
            return ff_err_set (err, FF_EINVAL, "%s: expected an object", field);
        if (s_known_keys (foot, known, field, err))
            return -1;
        snprintf (field, sizeof field, "feet[%d].name", i);
        if (s_name (json_object_get (foot, "name"), field, rig->feet[i].name, err))
            return -1;
        snprintf (field, sizeof field, "feet[%d].rest", i);
        if (s_vector (json_object_get (foot, "rest"), field, &rig->feet[i].rest, err))
            return -1;
        snprintf (field, sizeof field, "feet[%d].group", i);
        if (s_name (json_object_get (foot, "group"), field, foot_groups[i], err))
            return -1;
        rig->feet[i].hip = ff_v3 (NAN, NAN, NAN);
        rig->feet[i].leg_length = NAN;
        json_t *value = json_object_get (foot, "hip");
        snprintf (field, sizeof field, "feet[%d].hip", i);
        if (value && s_vector (value, field, &rig->feet[i].hip, err))
            return -1;
        value = json_object_get (foot, "leg_length");
        snprintf (field, sizeof field, "feet[%d].leg_length", i);
        if (value && s_number (value, field, 1e-6, 1000, &rig->feet[i].leg_length, err))
            return -1;
    }
    return 0;
}

//  -------------------------------------------------------------------------
//  The upper body's nodes

static const char *const s_role_names[FF_NODE_ROLE_COUNT] = {
    "pelvis", "chest", "head", "shoulders", "tail", "arm", "knee"};

const char *
ff_node_role_name (ff_node_role_t role)
{
    return role >= 0 && role < FF_NODE_ROLE_COUNT ? s_role_names[role] : "?";
}

//  One node's object: {"name": NAME} and, but for a knee, "rest" (and an
//  arm's "side"). Appends it to the rig's nodes.
static int
s_parse_node (ff_rig_t *rig, json_t *value, const char *field, ff_node_role_t role, int foot,
              ff_err_t *err)
{
    static const char *const plain[] = {"name", "rest", NULL};
    static const char *const arm[] = {"name", "side", "rest", NULL};
    static const char *const knee[] = {"name", NULL};
    if (!json_is_object (value))
        return ff_err_set (err, FF_EINVAL, "%s: expected an object with a name", field);
    if (s_known_keys (value, role == FF_NODE_ARM ? arm : role == FF_NODE_KNEE ? knee : plain,
                      field, err))
        return -1;
    if (rig->node_count >= FF_RIG_MAX_NODES)
        return ff_err_set (err, FF_ELIMIT, "%s: more than %d nodes", field, FF_RIG_MAX_NODES);
    ff_rig_node_t *node = &rig->nodes[rig->node_count];
    *node = (ff_rig_node_t){.role = role, .foot = foot, .rest = ff_v3 (NAN, NAN, NAN)};
    char where[96];
    snprintf (where, sizeof where, "%s.name", field);
    if (s_name (json_object_get (value, "name"), where, node->name, err))
        return -1;
    json_t *rest = json_object_get (value, "rest");
    snprintf (where, sizeof where, "%s.rest", field);
    if (rest && s_vector (rest, where, &node->rest, err))
        return -1;
    if (role == FF_NODE_ARM) {
        json_t *side = json_object_get (value, "side");
        const char *text = json_is_string (side) ? json_string_value (side) : "";
        if (strcmp (text, "left") == 0)
            node->side = 1;
        else if (strcmp (text, "right") == 0)
            node->side = -1;
        else
            return ff_err_set (err, FF_EINVAL, "%s.side: expected \"left\" or \"right\"",
                               field);
    }
    rig->node_count++;
    return 0;
}

//  The nodes a rig declares, in the roles' order: pelvis, chest, head,
//  shoulders, tail, the arms, the feet's knees.
static int
s_parse_nodes (ff_rig_t *rig, json_t *root, ff_err_t *err)
{
    rig->node_count = 0;
    for (ff_node_role_t role = FF_NODE_PELVIS; role < FF_NODE_ARM; role++) {
        json_t *value = json_object_get (root, s_role_names[role]);
        if (value && s_parse_node (rig, value, s_role_names[role], role, -1, err))
            return -1;
    }
    json_t *arms = json_object_get (root, "arms");
    if (arms) {
        if (!json_is_array (arms))
            return ff_err_set (err, FF_EINVAL, "arms: expected an array");
        if (json_array_size (arms) > FF_RIG_MAX_ARMS)
            return ff_err_set (err, FF_ELIMIT, "arms: %zu arms, more than the limit of %d",
                               json_array_size (arms), FF_RIG_MAX_ARMS);
        for (size_t i = 0; i < json_array_size (arms); i++) {
            char field[32];
            snprintf (field, sizeof field, "arms[%zu]", i);
            if (s_parse_node (rig, json_array_get (arms, i), field, FF_NODE_ARM, -1, err))
                return -1;
        }
    }
    json_t *feet = json_object_get (root, "feet");
    for (int i = 0; i < rig->foot_count; i++) {
        json_t *knee = json_object_get (json_array_get (feet, (size_t) i), "knee");
        char field[32];
        snprintf (field, sizeof field, "feet[%d].knee", i);
        if (knee && s_parse_node (rig, knee, field, FF_NODE_KNEE, i, err))
            return -1;
    }
    return 0;
}

//  The gait: the groups in stepping order. When absent, groups step in the
//  order the feet first name them.
static int
s_parse_gait (ff_rig_t *rig, json_t *gait, char (*foot_groups)[FF_RIG_NAME_MAX], ff_err_t *err)
{
    rig->group_count = 0;
    if (gait) {
        if (!json_is_array (gait) || json_array_size (gait) == 0)
            return ff_err_set (err, FF_EINVAL, "gait: expected a non-empty array of group names");
        if (json_array_size (gait) > FF_RIG_MAX_FEET)
            return ff_err_set (err, FF_ELIMIT, "gait: more than %d groups", FF_RIG_MAX_FEET);
        for (size_t g = 0; g < json_array_size (gait); g++) {
            char field[32], name[FF_RIG_NAME_MAX] = "";
            snprintf (field, sizeof field, "gait[%zu]", g);
            if (s_name (json_array_get (gait, g), field, name, err))
                return -1;
            if (s_group_index (rig, name) >= 0)
                return ff_err_set (err, FF_EINVAL, "%s: group '%s' appears twice", field, name);
            memcpy (rig->groups[rig->group_count++], name, FF_RIG_NAME_MAX);
        }
    }
    for (int i = 0; i < rig->foot_count; i++) {
        int g = s_group_index (rig, foot_groups[i]);
        if (g < 0 && gait)
            return ff_err_set (err, FF_EINVAL, "feet[%d].group: '%s' is not in the gait", i,
                               foot_groups[i]);
        if (g < 0) {
            g = rig->group_count++;
            memcpy (rig->groups[g], foot_groups[i], FF_RIG_NAME_MAX);
        }
        rig->feet[i].group = g;
    }
    return 0;
}

const char *
ff_style_name (ff_style_t style)
{
    return style == FF_STYLE_THESIS ? "thesis" : "natural";
}

int
ff_style_from_name (const char *name, ff_style_t *style)
{
    if (strcmp (name, "natural") == 0)
        *style = FF_STYLE_NATURAL;
    else if (strcmp (name, "thesis") == 0)
        *style = FF_STYLE_THESIS;
    else
        return -1;
    return 0;
}

//  The natural body's fields: reach, com, bob, sway, duty_factor. Absent
//  ones are left NAN for ff_rig_validate to default.
static int
s_parse_body_fields (ff_rig_t *rig, json_t *root, ff_err_t *err)
{
    rig->reach_min = rig->reach_max = rig->bob = rig->sway = rig->duty_factor = NAN;
    rig->com = ff_v3 (NAN, NAN, NAN);
    json_t *reach = json_object_get (root, "reach");
    if (reach) {
        static const char *const keys[] = {"max", "min", NULL};
        if (!json_is_object (reach))
            return ff_err_set (err, FF_EINVAL, "reach: expected an object with max and min");
        if (s_known_keys (reach, keys, "reach", err))
            return -1;
        json_t *value;
        if ((value = json_object_get (reach, "max"))
            && s_number (value, "reach.max", 0.05, 1.5, &rig->reach_max, err))
            return -1;
        if ((value = json_object_get (reach, "min"))
            && s_number (value, "reach.min", 0, 1.5, &rig->reach_min, err))
            return -1;
    }
    json_t *value;
    if ((value = json_object_get (root, "com")) && s_vector (value, "com", &rig->com, err))
        return -1;
    if ((value = json_object_get (root, "bob")) && s_number (value, "bob", 0, 1000, &rig->bob, err))
        return -1;
    if ((value = json_object_get (root, "sway"))
        && s_number (value, "sway", 0, 1000, &rig->sway, err))
        return -1;
    if ((value = json_object_get (root, "duty_factor"))
        && s_number (value, "duty_factor", 0, 0.99, &rig->duty_factor, err))
        return -1;
    return 0;
}

//  The natural style's fields: style, sole, min_step_width. Absent ones are
//  left NAN (the style: natural) for ff_rig_validate to default.
static int
s_parse_style (ff_rig_t *rig, json_t *root, ff_err_t *err)
{
    rig->style = FF_STYLE_NATURAL;
    json_t *value = json_object_get (root, "style");
    if (value && !(json_is_string (value)
                   && ff_style_from_name (json_string_value (value), &rig->style) == 0))
        return ff_err_set (err, FF_EINVAL, "style: expected \"natural\" or \"thesis\"");
    rig->sole = (ff_sole_t){NAN, NAN, NAN, NAN};
    rig->min_step_width = NAN;
    json_t *sole = json_object_get (root, "sole");
    if (sole) {
        static const char *const keys[] = {"length", "width", "heel", "ball", NULL};
        if (!json_is_object (sole))
            return ff_err_set (err, FF_EINVAL,
                               "sole: expected an object with length, width, heel and ball");
        if (s_known_keys (sole, keys, "sole", err))
            return -1;
        double *fields[4] = {&rig->sole.length, &rig->sole.width, &rig->sole.heel,
                             &rig->sole.ball};
        for (int k = 0; k < 4; k++) {
            char field[32];
            snprintf (field, sizeof field, "sole.%s", keys[k]);
            if (!json_object_get (sole, keys[k]))
                return ff_err_set (err, FF_EINVAL, "%s: missing (a sole gives all four of "
                                   "length, width, heel and ball)", field);
            if (s_number (json_object_get (sole, keys[k]), field, 0, 1000, fields[k], err))
                return -1;
        }
    }
    if ((value = json_object_get (root, "min_step_width"))
        && s_number (value, "min_step_width", 0, 1, &rig->min_step_width, err))
        return -1;
    return s_parse_body_fields (rig, root, err);
}

int
ff_rig_parse (ff_rig_t *rig, const char *text, size_t length, const char *name, ff_err_t *err)
{
    static const char *const known[] = {"format",      "version",     "name",        "body",
                                        "forward",     "up",          "feet",        "gait",
                                        "step_length", "step_height", "foot_radius", "clearance",
                                        "max_angle",   "body_mode",   "style",
                                        "sole",        "min_step_width", "reach",
                                        "com",         "bob",         "sway",
                                        "duty_factor", "pelvis",      "chest",
                                        "head",        "shoulders",   "tail",
                                        "arms",        NULL};
    memset (rig, 0, sizeof *rig);
    json_error_t parse_error;
    json_t *root = json_loadb (text, length, JSON_REJECT_DUPLICATES, &parse_error);
    if (!root)
        return ff_err_set (err, FF_EINVAL, "%s:%d:%d: %s", name, parse_error.line,
                           parse_error.column, parse_error.text);
    char (*foot_groups)[FF_RIG_NAME_MAX] = calloc (FF_RIG_MAX_FEET, FF_RIG_NAME_MAX);
    int rc = -1;
    if (!foot_groups) {
        ff_err_set (err, FF_ENOMEM, "out of memory");
        goto done;
    }
    if (!json_is_object (root)) {
        ff_err_set (err, FF_EINVAL, "expected a JSON object");
        goto done;
    }
    if (s_known_keys (root, known, "", err))
        goto done;
    json_t *value = json_object_get (root, "format");
    if (value && !(json_is_string (value) && strcmp (json_string_value (value), S_FORMAT) == 0)) {
        ff_err_set (err, FF_EINVAL, "format: expected \"%s\"", S_FORMAT);
        goto done;
    }
    value = json_object_get (root, "version");
    if (value && !(json_is_number (value) && json_number_value (value) == S_VERSION)) {
        ff_err_set (err, FF_EINVAL, "version: this build reads rig version %d", S_VERSION);
        goto done;
    }
    snprintf (rig->name, sizeof rig->name, "rig");
    if ((value = json_object_get (root, "name")) && s_name (value, "name", rig->name, err))
        goto done;

    json_t *body = json_object_get (root, "body");
    static const char *const body_keys[] = {"name", "pivot", NULL};
    if (!json_is_object (body)) {
        ff_err_set (err, FF_EINVAL, "body: expected an object with a pivot");
        goto done;
    }
    if (s_known_keys (body, body_keys, "body", err))
        goto done;
    snprintf (rig->body_name, sizeof rig->body_name, "body");
    if ((value = json_object_get (body, "name"))
        && s_name (value, "body.name", rig->body_name, err))
        goto done;
    if (s_vector (json_object_get (body, "pivot"), "body.pivot", &rig->pivot, err))
        goto done;

    rig->forward = ff_v3 (0, 0, 1);
    rig->up = ff_v3 (0, 1, 0);
    if ((value = json_object_get (root, "forward"))
        && s_vector (value, "forward", &rig->forward, err))
        goto done;
    if ((value = json_object_get (root, "up")) && s_vector (value, "up", &rig->up, err))
        goto done;
    if (s_parse_feet (rig, json_object_get (root, "feet"), foot_groups, err)
        || s_parse_gait (rig, json_object_get (root, "gait"), foot_groups, err))
        goto done;

    rig->body_mode = FF_BODY_UPRIGHT;
    if ((value = json_object_get (root, "body_mode"))) {
        const char *mode = json_is_string (value) ? json_string_value (value) : "";
        if (strcmp (mode, "upright") == 0)
            rig->body_mode = FF_BODY_UPRIGHT;
        else if (strcmp (mode, "aligned") == 0)
            rig->body_mode = FF_BODY_ALIGNED;
        else {
            ff_err_set (err, FF_EINVAL, "body_mode: expected \"upright\" or \"aligned\"");
            goto done;
        }
    }
    if (s_number (json_object_get (root, "step_length"), "step_length", 1e-6, 1000,
                  &rig->step_length, err))
        goto done;
    rig->step_height = rig->clearance = rig->foot_radius = rig->max_angle = NAN;
    if ((value = json_object_get (root, "step_height"))
        && s_number (value, "step_height", 0, 1000, &rig->step_height, err))
        goto done;
    if ((value = json_object_get (root, "foot_radius"))
        && s_number (value, "foot_radius", 0, 1000, &rig->foot_radius, err))
        goto done;
    if ((value = json_object_get (root, "clearance"))
        && s_number (value, "clearance", 0, 1000, &rig->clearance, err))
        goto done;
    if ((value = json_object_get (root, "max_angle"))
        && s_number (value, "max_angle", 0, 180, &rig->max_angle, err))
        goto done;
    if (s_parse_style (rig, root, err) || s_parse_nodes (rig, root, err))
        goto done;
    rc = ff_rig_validate (rig, "", err);
done:
    if (rc)
        ff_err_prefix (err, "%s: ", name);
    free (foot_groups);
    json_decref (root);
    return rc;
}

//  Every number at float32 precision, the precision rig JSON is written in:
//  a rig built in code, one parsed from a file and one that crossed the wire
//  are then the same rig, and make the same walk to the byte.
static double
s_f32 (double v)
{
    return (double) (float) v;
}

static ff_vec3
s_f32_vector (ff_vec3 v)
{
    return ff_v3 (s_f32 (v.x), s_f32 (v.y), s_f32 (v.z));
}

static void
s_canonicalise (ff_rig_t *rig)
{
    rig->pivot = s_f32_vector (rig->pivot);
    rig->forward = s_f32_vector (rig->forward);
    rig->up = s_f32_vector (rig->up);
    for (int i = 0; i < rig->foot_count; i++)
        rig->feet[i].rest = s_f32_vector (rig->feet[i].rest);
    rig->step_length = s_f32 (rig->step_length);
    rig->step_height = s_f32 (rig->step_height);
    rig->foot_radius = s_f32 (rig->foot_radius);
    rig->clearance = s_f32 (rig->clearance);
    rig->max_angle = s_f32 (rig->max_angle);
    rig->sole.length = s_f32 (rig->sole.length);
    rig->sole.width = s_f32 (rig->sole.width);
    rig->sole.heel = s_f32 (rig->sole.heel);
    rig->sole.ball = s_f32 (rig->sole.ball);
    rig->min_step_width = s_f32 (rig->min_step_width);
    for (int i = 0; i < rig->foot_count; i++) {
        rig->feet[i].hip = s_f32_vector (rig->feet[i].hip);
        rig->feet[i].leg_length = s_f32 (rig->feet[i].leg_length);
    }
    rig->reach_min = s_f32 (rig->reach_min);
    rig->reach_max = s_f32 (rig->reach_max);
    rig->com = s_f32_vector (rig->com);
    rig->bob = s_f32 (rig->bob);
    rig->sway = s_f32 (rig->sway);
    rig->duty_factor = s_f32 (rig->duty_factor);
    for (int n = 0; n < rig->node_count; n++)
        rig->nodes[n].rest = s_f32_vector (rig->nodes[n].rest);
}

//  How far from unit length, or from perpendicular, a vector rounded to
//  float32 may be (each component moves by at most 2^-24 of itself).
#define S_F32_SLACK 1e-6

//  v at unit length, or v itself when it is unit to float32 precision. A
//  unit vector rounded to float32 is not unit in double, and normalising it
//  again can round to a different float: the frame of a rig written and
//  read back (or validated again before a walk) would move by an ulp, and
//  its walk by more. Keeping such a vector as it is makes validating a
//  canonical rig change nothing.
static ff_vec3
s_unit (ff_vec3 v)
{
    if (fabs (ff_v3_len (v) - 1.0) < S_F32_SLACK)
        return v;
    return ff_v3_normalize (v);
}

//  A rig without a sole gets one the size its foot_radius suggests (the
//  biped template's proportions: a width of 5/3 foot_radius, 2.6 widths
//  long, the key point 0.6 widths in front of the heel, the ball 1.4 in
//  front of the key point); so does one built in code with it all zero. A
//  sole given is checked: the key point on it,
//  the ball in front of it and no further than the toe.
static int
s_validate_sole (ff_rig_t *rig, const char *name, const char *colon, ff_err_t *err)
{
    ff_sole_t *sole = &rig->sole;
    bool unset = isnan (sole->length) && isnan (sole->width) && isnan (sole->heel)
                 && isnan (sole->ball);
    bool zero = sole->length == 0 && sole->width == 0 && sole->heel == 0 && sole->ball == 0;
    if (unset || zero) { //  (zero: a rig built in code that left it out)
        double width = rig->foot_radius * 5.0 / 3.0;
        *sole = (ff_sole_t){2.6 * width, width, 0.6 * width, 1.4 * width};
    }
    if (!(sole->length > 0 && sole->length <= 1000))
        return ff_err_set (err, FF_EINVAL, "%s%ssole.length: %g must be in (0, 1000]", name,
                           colon, sole->length);
    if (!(sole->width > 0 && sole->width <= 1000))
        return ff_err_set (err, FF_EINVAL, "%s%ssole.width: %g must be in (0, 1000]", name, colon,
                           sole->width);
    if (!(sole->heel >= 0 && sole->heel < sole->length))
        return ff_err_set (err, FF_EINVAL,
                           "%s%ssole.heel: %g must be in [0, sole.length %g): the key point "
                           "lies on the sole",
                           name, colon, sole->heel, sole->length);
    if (!(sole->ball > 0 && sole->heel + sole->ball <= sole->length))
        return ff_err_set (err, FF_EINVAL,
                           "%s%ssole.ball: %g must be in (0, sole.length - sole.heel = %g]: the "
                           "ball lies in front of the key point, not past the toe",
                           name, colon, sole->ball, sole->length - sole->heel);
    return 0;
}

//  The natural body's fields, defaulted and checked. A leg's hip is its rest
//  position raised to the pivot's height (along up) and its length the
//  hip's height above the rest position, unless given; reach 0.6 to 0.97 of
//  it; the centre of mass at the pivot; a bob of 3.5% of the mean leg and a
//  sway of 3% for two feet (1% and none for more); the duty factor the
//  larger of 0.6 and the thesis' 1 - 1/groups (the least that keeps one
//  group in the air at a time). A rig built in code with zeros there gets
//  the same defaults.
static int
s_validate_body (ff_rig_t *rig, const char *name, const char *colon, ff_err_t *err)
{
    double legs = 0;
    for (int i = 0; i < rig->foot_count; i++) {
        ff_foot_t *foot = &rig->feet[i];
        bool hip_unset = !ff_v3_is_finite (foot->hip)
                         || (foot->hip.x == 0 && foot->hip.y == 0 && foot->hip.z == 0
                             && !(foot->leg_length > 0));
        if (hip_unset) {
            double raise = ff_v3_dot (ff_v3_sub (rig->pivot, foot->rest), rig->up);
            foot->hip = ff_v3_madd (foot->rest, rig->up, raise);
        }
        if (!(foot->leg_length > 0))
            foot->leg_length = ff_v3_len (ff_v3_sub (foot->hip, foot->rest));
        if (!(foot->leg_length > 1e-6 && foot->leg_length <= 1000))
            return ff_err_set (err, FF_EINVAL,
                               "%s%sfeet[%d].leg_length: %g must be in (0, 1000] (give the "
                               "leg's hip above its rest position, or its length)",
                               name, colon, i, foot->leg_length);
        legs += foot->leg_length / rig->foot_count;
    }
    if (rig->reach_max == 0 && rig->reach_min == 0) //  a rig built in code without them
        rig->reach_max = rig->reach_min = NAN;
    if (isnan (rig->reach_max))
        rig->reach_max = 0.97;
    if (isnan (rig->reach_min))
        rig->reach_min = 0.6;
    if (!(rig->reach_min >= 0 && rig->reach_min < rig->reach_max && rig->reach_max <= 1.5))
        return ff_err_set (err, FF_EINVAL,
                           "%s%sreach: min %g and max %g must be 0 <= min < max <= 1.5", name,
                           colon, rig->reach_min, rig->reach_max);
    if (!ff_v3_is_finite (rig->com))
        rig->com = rig->pivot;
    bool two = rig->foot_count <= 2;
    if (isnan (rig->bob))
        rig->bob = (two ? 0.035 : 0.01) * legs;
    if (isnan (rig->sway))
        rig->sway = (two ? 0.03 : 0) * legs;
    //  (the bounds with a float32's rounding in hand: 1 - 1/6 rounds below)
    double thesis = 1 - 1.0 / rig->group_count, most = fmax (0.95, thesis);
    if (isnan (rig->duty_factor) || rig->duty_factor == 0)
        rig->duty_factor = fmax (0.6, thesis);
    if (!(rig->duty_factor >= thesis - 1e-6 && rig->duty_factor <= most + 1e-6))
        return ff_err_set (err, FF_EINVAL,
                           "%s%sduty_factor: %g, but with %d gait groups a foot stands at least "
                           "%g of the cycle (one group in the air at a time) and at most %g",
                           name, colon, rig->duty_factor, rig->group_count, thesis, most);
    if (!(rig->bob <= legs && rig->sway <= legs))
        return ff_err_set (err, FF_EINVAL, "%s%sbob, sway: at most the leg's length (%g)", name,
                           colon, legs);
    return 0;
}

//  The upper body's nodes, checked (in the roles' order, each single role
//  once, names unique among the nodes, the feet and the body) and given
//  their rest places where a rig leaves them out: the pelvis at the pivot,
//  the chest 0.35 and a biped's head 0.7 of the mean leg above it, a
//  multiped's head a quarter leg in front of its fore hips, the shoulders
//  at the fore hips and the tail a quarter leg behind the hind ones, arms
//  0.45 of the leg up and out beside the hips. A knee has no rest place:
//  it is placed in front of its leg's knee at every frame.
static int
s_validate_nodes (ff_rig_t *rig, const char *name, const char *colon, ff_err_t *err)
{
    if (rig->node_count < 0 || rig->node_count > FF_RIG_MAX_NODES)
        return ff_err_set (err, FF_EINVAL, "%s%snodes: %d is not a count of nodes", name, colon,
                           rig->node_count);
    ff_vec3 up = ff_v3_normalize (rig->up), forward = ff_v3_normalize (ff_v3_reject (rig->forward, up));
    ff_vec3 side = ff_v3_cross (up, forward);
    double legs = 0, fore = 0, hind = 0, across = 0;
    ff_vec3 shoulders = ff_v3 (0, 0, 0);
    int fores = 0;
    for (int i = 0; i < rig->foot_count; i++) {
        ff_vec3 r = ff_v3_sub (rig->feet[i].hip, rig->pivot);
        double z = ff_v3_dot (r, forward);
        legs += rig->feet[i].leg_length / rig->foot_count;
        fore = fmax (fore, z);
        hind = fmin (hind, z);
        across += fabs (ff_v3_dot (r, side)) / rig->foot_count;
        if (z > 0)
            shoulders = ff_v3_add (shoulders, rig->feet[i].hip), fores++;
    }
    int arms = 0, previous_foot = -1;
    for (int n = 0; n < rig->node_count; n++) {
        ff_rig_node_t *node = &rig->nodes[n];
        char field[48];
        if (node->role == FF_NODE_ARM)
            snprintf (field, sizeof field, "arms[%d]", arms++);
        else if (node->role == FF_NODE_KNEE)
            snprintf (field, sizeof field, "feet[%d].knee", node->foot);
        else
            snprintf (field, sizeof field, "%s", ff_node_role_name (node->role));
        if (!(node->role >= 0 && node->role < FF_NODE_ROLE_COUNT)
            || (n && (node->role < rig->nodes[n - 1].role
                      || (node->role == rig->nodes[n - 1].role && node->role < FF_NODE_ARM))))
            return ff_err_set (err, FF_EINVAL,
                               "%s%s%s: nodes come one of each role, in the roles' order", name,
                               colon, field);
        if (node->role == FF_NODE_ARM && node->side != 1 && node->side != -1)
            return ff_err_set (err, FF_EINVAL, "%s%s%s.side: not left or right", name, colon,
                               field);
        if (node->role == FF_NODE_KNEE
            && !(node->foot > previous_foot && node->foot < rig->foot_count))
            return ff_err_set (err, FF_EINVAL, "%s%s%s: not a foot's knee, in the feet's order",
                               name, colon, field);
        if (node->role == FF_NODE_KNEE)
            previous_foot = node->foot;
        if (!ff_rig_name_is_valid (node->name))
            return ff_err_set (err, FF_EINVAL, "%s%s%s.name: '%s' is not a valid name", name,
                               colon, field, node->name);
        bool taken = strcmp (node->name, rig->body_name) == 0;
        for (int i = 0; i < rig->foot_count && !taken; i++)
            taken = strcmp (node->name, rig->feet[i].name) == 0;
        for (int m = 0; m < n && !taken; m++)
            taken = strcmp (node->name, rig->nodes[m].name) == 0;
        if (taken)
            return ff_err_set (err, FF_EINVAL,
                               "%s%s%s.name: '%s' already names a foot, the body or a node", name,
                               colon, field, node->name);
        if (node->role == FF_NODE_KNEE) {
            node->rest = ff_v3 (0, 0, 0);
            continue;
        }
        if (ff_v3_is_finite (node->rest)) {
            if (!(fabs (node->rest.x) <= 1e9 && fabs (node->rest.y) <= 1e9
                  && fabs (node->rest.z) <= 1e9))
                return ff_err_set (err, FF_EINVAL, "%s%s%s.rest: out of range", name, colon,
                                   field);
            continue;
        }
        bool biped = rig->foot_count <= 2;
        ff_vec3 p = rig->pivot;
        switch (node->role) {
            case FF_NODE_PELVIS:
                break;
            case FF_NODE_CHEST:
                p = ff_v3_madd (p, up, 0.35 * legs);
                break;
            case FF_NODE_HEAD:
                p = biped ? ff_v3_madd (p, up, 0.7 * legs)
                          : ff_v3_madd (ff_v3_madd (p, forward, fore + 0.25 * legs), up,
                                        0.2 * legs);
                break;
            case FF_NODE_SHOULDERS:
                p = fores ? ff_v3_scale (shoulders, 1.0 / fores) : ff_v3_madd (p, forward, 0.25 * legs);
                break;
            case FF_NODE_TAIL:
                p = ff_v3_madd (p, forward, hind - 0.25 * legs);
                break;
            case FF_NODE_ARM:
                p = ff_v3_madd (ff_v3_madd (p, up, 0.45 * legs), side,
                                node->side * fmax (1.8 * across, 0.15 * legs));
                break;
            default:
                break;
        }
        node->rest = p;
    }
    return 0;
}

int
ff_rig_validate (ff_rig_t *rig, const char *name, ff_err_t *err)
{
    const char *colon = *name ? ": " : "";
    ff_vec3 up = s_unit (rig->up);
    if (ff_v3_len2 (up) < 0.5)
        return ff_err_set (err, FF_EINVAL, "%s%sup: must not be zero", name, colon);
    //  forward less its part along up, unless it is already perpendicular
    //  to float32 precision (the same reason as s_unit's)
    ff_vec3 forward = s_unit (rig->forward);
    if (!(fabs (ff_v3_dot (forward, up)) < S_F32_SLACK))
        forward = ff_v3_reject (forward, up);
    if (!(ff_v3_len (forward) >= 1e-3))
        return ff_err_set (err, FF_EINVAL, "%s%sforward: must not be zero or parallel to up", name,
                           colon);
    rig->up = up;
    rig->forward = s_unit (forward);
    if (rig->foot_count < 1 || rig->foot_count > FF_RIG_MAX_FEET)
        return ff_err_set (err, FF_EINVAL, "%s%sfeet: between 1 and %d feet", name, colon,
                           FF_RIG_MAX_FEET);
    for (int i = 0; i < rig->foot_count; i++) {
        for (int j = 0; j < i; j++)
            if (strcmp (rig->feet[i].name, rig->feet[j].name) == 0)
                return ff_err_set (err, FF_EINVAL, "%s%sfeet[%d].name: '%s' is used twice", name,
                                   colon, i, rig->feet[i].name);
        if (strcmp (rig->feet[i].name, rig->body_name) == 0)
            return ff_err_set (err, FF_EINVAL, "%s%sfeet[%d].name: '%s' is also the body's name",
                               name, colon, i, rig->feet[i].name);
    }
    for (int g = 0; g < rig->group_count; g++) {
        bool used = false;
        for (int i = 0; i < rig->foot_count; i++)
            used = used || rig->feet[i].group == g;
        if (!used)
            return ff_err_set (err, FF_EINVAL, "%s%sgait: group '%s' has no feet", name, colon,
                               rig->groups[g]);
    }
    if (!(rig->step_length >= 1e-6 && rig->step_length <= 1000))
        return ff_err_set (err, FF_EINVAL, "%s%sstep_length: %g is outside [1e-06, 1000]", name,
                           colon, rig->step_length);
    if (isnan (rig->step_height))
        rig->step_height = 0.2 * rig->step_length;
    if (isnan (rig->foot_radius))
        rig->foot_radius = rig->step_length / 8;
    if (isnan (rig->clearance))
        rig->clearance = rig->step_height / 4;
    if (isnan (rig->max_angle))
        rig->max_angle = rig->body_mode == FF_BODY_UPRIGHT ? 60 : 120;
    if (s_validate_sole (rig, name, colon, err))
        return -1;
    if (isnan (rig->min_step_width))
        rig->min_step_width = 0.5;
    if (!(rig->min_step_width >= 0 && rig->min_step_width <= 1))
        return ff_err_set (err, FF_EINVAL, "%s%smin_step_width: %g is outside [0, 1]", name, colon,
                           rig->min_step_width);
    if (rig->style != FF_STYLE_NATURAL && rig->style != FF_STYLE_THESIS)
        return ff_err_set (err, FF_EINVAL, "%s%sstyle: not a style", name, colon);
    if (s_validate_body (rig, name, colon, err) || s_validate_nodes (rig, name, colon, err))
        return -1;
    s_canonicalise (rig);
    return 0;
}

int
ff_rig_load (ff_rig_t *rig, const char *path, ff_err_t *err)
{
    FILE *file = strcmp (path, "-") == 0 ? stdin : fopen (path, "rb");
    if (!file)
        return ff_err_set (err, FF_EIO, "%s: %s", path, strerror (errno));
    char *text = malloc (FF_RIG_MAX_FILE + 1);
    if (!text) {
        if (file != stdin)
            fclose (file);
        return ff_err_set (err, FF_ENOMEM, "out of memory");
    }
    size_t length = fread (text, 1, FF_RIG_MAX_FILE + 1, file);
    bool failed = ferror (file);
    if (file != stdin)
        fclose (file);
    int rc;
    if (failed)
        rc = ff_err_set (err, FF_EIO, "%s: read error", path);
    else if (length > FF_RIG_MAX_FILE)
        rc = ff_err_set (err, FF_ELIMIT, "%s: larger than the %d-byte limit for a rig", path,
                         FF_RIG_MAX_FILE);
    else
        rc = ff_rig_parse (rig, text, length, path, err);
    free (text);
    return rc;
}

//  -------------------------------------------------------------------------
//  Templates

static const char *s_template_names[FF_RIG_TEMPLATE_COUNT] = {"biped", "quadruped", "hexapod",
                                                              "spider"};

int
ff_rig_template_from_name (const char *name, ff_rig_template_t *kind)
{
    for (int k = 0; k < FF_RIG_TEMPLATE_COUNT; k++)
        if (strcmp (name, s_template_names[k]) == 0) {
            *kind = (ff_rig_template_t) k;
            return 0;
        }
    return -1;
}

static void
s_add_foot (ff_rig_t *rig, const char *name, ff_vec3 rest, const char *group)
{
    ff_foot_t *foot = &rig->feet[rig->foot_count++];
    snprintf (foot->name, sizeof foot->name, "%s", name);
    foot->rest = rest;
    int g = s_group_index (rig, group);
    if (g < 0) {
        g = rig->group_count++;
        snprintf (rig->groups[g], FF_RIG_NAME_MAX, "%s", group);
    }
    foot->group = g;
}

//  One of a template's upper-body nodes, named as the MEL tool's Character
//  Setup names its locators (ffUpperNodeNames in
//  clients/mel/footfallCharacter.mel): the body's name and `suffix`
//  ("_ffPelvis", "_ffL_arm", ...), a knee pole target its foot's name and
//  "_ffPole"; so a scene set up with the template's names has exactly the
//  nodes its walk keys. `foot` is a knee's foot (-1 for the others, as
//  parsed); the rest is the default (ff_rig_validate's) unless given.
static void
s_add_node (ff_rig_t *rig, ff_node_role_t role, const char *suffix, int side, int foot,
            ff_vec3 rest)
{
    ff_rig_node_t *node = &rig->nodes[rig->node_count++];
    *node = (ff_rig_node_t){.role = role, .side = side, .foot = foot, .rest = rest};
    const char *stem = role == FF_NODE_KNEE ? rig->feet[foot].name : rig->body_name;
    int length = snprintf (node->name, sizeof node->name, "%s%s", stem, suffix);
    assert (length > 0 && length < (int) sizeof node->name); //  a template's names are short
}

//  The upper body each template declares: the biped's pelvis, chest, head,
//  arms; the quadruped's pelvis (at its hind hips, where a four-legged
//  character's pelvis is: the default, the pivot, is the middle of its
//  back), head, shoulders and tail; the hexapod's and the spider's head
//  (their legs hang from one rigid body, the body node itself: a pelvis
//  would be that node again); and every template a knee pole target a foot.
static void
s_template_nodes (ff_rig_t *rig, ff_rig_template_t kind, double scale)
{
    ff_vec3 unset = ff_v3 (NAN, NAN, NAN);
    rig->node_count = 0;
    if (kind == FF_RIG_BIPED) {
        s_add_node (rig, FF_NODE_PELVIS, "_ffPelvis", 0, -1, unset);
        s_add_node (rig, FF_NODE_CHEST, "_ffChest", 0, -1, unset);
        s_add_node (rig, FF_NODE_HEAD, "_ffHead", 0, -1, unset);
        s_add_node (rig, FF_NODE_ARM, "_ffL_arm", 1, -1, unset);
        s_add_node (rig, FF_NODE_ARM, "_ffR_arm", -1, -1, unset);
    } else if (kind == FF_RIG_QUADRUPED) {
        s_add_node (rig, FF_NODE_PELVIS, "_ffPelvis", 0, -1,
                    ff_v3_scale (ff_v3 (0, 0.6, -0.4), scale));
        s_add_node (rig, FF_NODE_HEAD, "_ffHead", 0, -1, unset);
        s_add_node (rig, FF_NODE_SHOULDERS, "_ffShoulders", 0, -1, unset);
        s_add_node (rig, FF_NODE_TAIL, "_ffTail", 0, -1, unset);
    } else
        s_add_node (rig, FF_NODE_HEAD, "_ffHead", 0, -1, unset);
    for (int i = 0; i < rig->foot_count; i++)
        s_add_node (rig, FF_NODE_KNEE, "_ffPole", 0, i, unset);
}

int
ff_rig_template (ff_rig_t *rig, ff_rig_template_t kind, double scale, ff_err_t *err)
{
    if (!(isfinite (scale) && scale > 0 && scale <= 1000))
        return ff_err_set (err, FF_EINVAL, "--scale must be in (0, 1000] (got %g)", scale);
    memset (rig, 0, sizeof *rig);
    rig->forward = ff_v3 (0, 0, 1);
    rig->up = ff_v3 (0, 1, 0);
    rig->step_height = rig->clearance = rig->foot_radius = rig->max_angle = NAN;
    rig->min_step_width = NAN;
    rig->reach_min = rig->reach_max = rig->bob = rig->sway = rig->duty_factor = NAN;
    rig->com = ff_v3 (NAN, NAN, NAN);
    snprintf (rig->name, sizeof rig->name, "%s", s_template_names[kind]);
    snprintf (rig->body_name, sizeof rig->body_name, "%s_body", s_template_names[kind]);
    switch (kind) {
        case FF_RIG_BIPED:
            //  hips 1 m up, feet 0.2 m apart; a 1.2 m stride is a brisk walk
            rig->pivot = ff_v3 (0, 1.0, 0);
            s_add_foot (rig, "L_foot", ff_v3 (0.1, 0, 0), "L");
            s_add_foot (rig, "R_foot", ff_v3 (-0.1, 0, 0), "R");
            rig->step_length = 1.2;
            rig->step_height = 0.15;
            rig->foot_radius = 0.06; //  half a shoe's width
            rig->sole = (ff_sole_t){0.26, 0.10, 0.06, 0.14};
            rig->bob = 0.045, rig->sway = 0.03, rig->duty_factor = 0.6;
            rig->body_mode = FF_BODY_UPRIGHT;
            break;
        case FF_RIG_QUADRUPED:
            //  1 m nose to tail; a lateral-sequence walk, hind leg first
            rig->pivot = ff_v3 (0, 0.6, 0);
            s_add_foot (rig, "LH_foot", ff_v3 (0.15, 0, -0.4), "LH");
            s_add_foot (rig, "LF_foot", ff_v3 (0.15, 0, 0.4), "LF");
            s_add_foot (rig, "RH_foot", ff_v3 (-0.15, 0, -0.4), "RH");
            s_add_foot (rig, "RF_foot", ff_v3 (-0.15, 0, 0.4), "RF");
            rig->step_length = 0.6;
            rig->step_height = 0.1;
            rig->sole = (ff_sole_t){0.09, 0.07, 0.03, 0.04}; //  a paw
            rig->bob = 0.01, rig->sway = 0.005, rig->duty_factor = 0.75;
            rig->body_mode = FF_BODY_ALIGNED;
            break;
        case FF_RIG_HEXAPOD:
            //  0.3 m across; the alternating tripod of insects
            rig->pivot = ff_v3 (0, 0.08, 0);
            s_add_foot (rig, "L1_foot", ff_v3 (0.15, 0, 0.1), "A");
            s_add_foot (rig, "R1_foot", ff_v3 (-0.15, 0, 0.1), "B");
            s_add_foot (rig, "L2_foot", ff_v3 (0.15, 0, 0), "B");
            s_add_foot (rig, "R2_foot", ff_v3 (-0.15, 0, 0), "A");
            s_add_foot (rig, "L3_foot", ff_v3 (0.15, 0, -0.1), "A");
            s_add_foot (rig, "R3_foot", ff_v3 (-0.15, 0, -0.1), "B");
            rig->step_length = 0.1;
            rig->step_height = 0.03;
            rig->sole = (ff_sole_t){0.02, 0.012, 0.005, 0.01}; //  the tarsus' tip
            rig->bob = 0.002, rig->sway = 0, rig->duty_factor = 0.5; //  alternating tripods
            rig->body_mode = FF_BODY_ALIGNED;
            break;
        case FF_RIG_SPIDER:
        default: {
            //  0.3 m across; eight legs in two alternating tetrapods
            rig->pivot = ff_v3 (0, 0.06, 0);
            static const double angles[4] = {40, 75, 105, 140}; //  from forward, degrees
            for (int k = 0; k < 4; k++) {
                double a = angles[k] * FF_DEG;
                char left[16], right[16];
                snprintf (left, sizeof left, "L%d_foot", k + 1);
                snprintf (right, sizeof right, "R%d_foot", k + 1);
                s_add_foot (rig, left, ff_v3 (0.15 * sin (a), 0, 0.15 * cos (a)),
                            k % 2 ? "B" : "A");
                s_add_foot (rig, right, ff_v3 (-0.15 * sin (a), 0, 0.15 * cos (a)),
                            k % 2 ? "A" : "B");
            }
            rig->step_length = 0.08;
            rig->step_height = 0.03;
            rig->sole = (ff_sole_t){0.016, 0.01, 0.004, 0.008};
            rig->bob = 0.002, rig->sway = 0, rig->duty_factor = 0.5; //  alternating tetrapods
            rig->body_mode = FF_BODY_ALIGNED;
            break;
        }
    }
    rig->bob *= scale;
    rig->sway *= scale;
    rig->sole.length *= scale;
    rig->sole.width *= scale;
    rig->sole.heel *= scale;
    rig->sole.ball *= scale;
    if (!isnan (rig->foot_radius))
        rig->foot_radius *= scale;
    rig->pivot = ff_v3_scale (rig->pivot, scale);
    for (int i = 0; i < rig->foot_count; i++) {
        ff_foot_t *foot = &rig->feet[i];
        foot->rest = ff_v3_scale (foot->rest, scale);
        foot->hip = ff_v3 (NAN, NAN, NAN);
        foot->leg_length = NAN;
        if (kind == FF_RIG_HEXAPOD || kind == FF_RIG_SPIDER) {
            //  legs splayed from hips near the body's middle, the rest pose
            //  at 85% of the leg's reach: a foot on a bump bends the leg,
            //  not the body
            foot->hip = ff_v3 (0.3 * foot->rest.x, rig->pivot.y, 0.6 * foot->rest.z);
            foot->leg_length = ff_v3_len (ff_v3_sub (foot->hip, foot->rest)) / 0.85;
        }
    }
    rig->step_length *= scale;
    rig->step_height *= scale;
    s_template_nodes (rig, kind, scale);
    return ff_rig_validate (rig, rig->name, err);
}

//  -------------------------------------------------------------------------

static void
s_write_vector (ff_buf_t *out, ff_vec3 v)
{
    ff_buf_puts (out, "[");
    ff_buf_number (out, v.x);
    ff_buf_puts (out, ", ");
    ff_buf_number (out, v.y);
    ff_buf_puts (out, ", ");
    ff_buf_number (out, v.z);
    ff_buf_puts (out, "]");
}

int
ff_rig_write_json (const ff_rig_t *rig, ff_buf_t *out)
{
    ff_buf_printf (out, "{\n  \"format\": \"%s\",\n  \"version\": %d,\n  \"name\": ", S_FORMAT,
                   S_VERSION);
    ff_buf_json_string (out, rig->name);
    ff_buf_puts (out, ",\n  \"body\": {\"name\": ");
    ff_buf_json_string (out, rig->body_name);
    ff_buf_puts (out, ", \"pivot\": ");
    s_write_vector (out, rig->pivot);
    ff_buf_puts (out, "},\n  \"forward\": ");
    s_write_vector (out, rig->forward);
    ff_buf_puts (out, ",\n  \"up\": ");
    s_write_vector (out, rig->up);
    ff_buf_puts (out, ",\n  \"feet\": [\n");
    for (int i = 0; i < rig->foot_count; i++) {
        ff_buf_puts (out, "    {\"name\": ");
        ff_buf_json_string (out, rig->feet[i].name);
        ff_buf_puts (out, ", \"rest\": ");
        s_write_vector (out, rig->feet[i].rest);
        ff_buf_puts (out, ", \"group\": ");
        ff_buf_json_string (out, rig->groups[rig->feet[i].group]);
        ff_buf_puts (out, ", \"hip\": ");
        s_write_vector (out, rig->feet[i].hip);
        ff_buf_puts (out, ", \"leg_length\": ");
        ff_buf_number (out, rig->feet[i].leg_length);
        for (int n = 0; n < rig->node_count; n++)
            if (rig->nodes[n].role == FF_NODE_KNEE && rig->nodes[n].foot == i) {
                ff_buf_puts (out, ", \"knee\": {\"name\": ");
                ff_buf_json_string (out, rig->nodes[n].name);
                ff_buf_puts (out, "}");
            }
        ff_buf_puts (out, i + 1 < rig->foot_count ? "},\n" : "}\n");
    }
    ff_buf_puts (out, "  ],\n  \"gait\": [");
    for (int g = 0; g < rig->group_count; g++) {
        ff_buf_json_string (out, rig->groups[g]);
        if (g + 1 < rig->group_count)
            ff_buf_puts (out, ", ");
    }
    ff_buf_puts (out, "],\n  \"step_length\": ");
    ff_buf_number (out, rig->step_length);
    ff_buf_puts (out, ",\n  \"step_height\": ");
    ff_buf_number (out, rig->step_height);
    ff_buf_puts (out, ",\n  \"foot_radius\": ");
    ff_buf_number (out, rig->foot_radius);
    ff_buf_puts (out, ",\n  \"clearance\": ");
    ff_buf_number (out, rig->clearance);
    ff_buf_puts (out, ",\n  \"max_angle\": ");
    ff_buf_number (out, rig->max_angle);
    ff_buf_printf (out, ",\n  \"body_mode\": \"%s\",\n  \"style\": \"%s\",\n  \"sole\": {\"length\": ",
                   rig->body_mode == FF_BODY_UPRIGHT ? "upright" : "aligned",
                   ff_style_name (rig->style));
    ff_buf_number (out, rig->sole.length);
    ff_buf_puts (out, ", \"width\": ");
    ff_buf_number (out, rig->sole.width);
    ff_buf_puts (out, ", \"heel\": ");
    ff_buf_number (out, rig->sole.heel);
    ff_buf_puts (out, ", \"ball\": ");
    ff_buf_number (out, rig->sole.ball);
    ff_buf_puts (out, "},\n  \"min_step_width\": ");
    ff_buf_number (out, rig->min_step_width);
    ff_buf_puts (out, ",\n  \"reach\": {\"max\": ");
    ff_buf_number (out, rig->reach_max);
    ff_buf_puts (out, ", \"min\": ");
    ff_buf_number (out, rig->reach_min);
    ff_buf_puts (out, "},\n  \"com\": ");
    s_write_vector (out, rig->com);
    ff_buf_puts (out, ",\n  \"bob\": ");
    ff_buf_number (out, rig->bob);
    ff_buf_puts (out, ",\n  \"sway\": ");
    ff_buf_number (out, rig->sway);
    ff_buf_puts (out, ",\n  \"duty_factor\": ");
    ff_buf_number (out, rig->duty_factor);
    int arms = 0;
    for (int n = 0; n < rig->node_count; n++) {
        const ff_rig_node_t *node = &rig->nodes[n];
        if (node->role == FF_NODE_KNEE)
            continue;
        if (node->role == FF_NODE_ARM)
            ff_buf_puts (out, arms++ ? ",\n    {\"name\": " : ",\n  \"arms\": [\n    {\"name\": ");
        else
            ff_buf_printf (out, ",\n  \"%s\": {\"name\": ", ff_node_role_name (node->role));
        ff_buf_json_string (out, node->name);
        if (node->role == FF_NODE_ARM)
            ff_buf_puts (out, node->side > 0 ? ", \"side\": \"left\"" : ", \"side\": \"right\"");
        ff_buf_puts (out, ", \"rest\": ");
        s_write_vector (out, node->rest);
        ff_buf_puts (out, "}");
        if (node->role == FF_NODE_ARM
            && (n + 1 >= rig->node_count || rig->nodes[n + 1].role != FF_NODE_ARM))
            ff_buf_puts (out, "\n  ]");
    }
    ff_buf_puts (out, "\n}\n");
    return out->failed ? -1 : 0;
}
