/*  ff_write_json.c - the walk JSON: the contract every client reads.

    The layout is fixed (key order, one step or key per line) so that the
    same walk is the same bytes everywhere; numbers are written by
    ff_format_number. See docs/walk-format.md.
*/
#include "ff_writers.h"

static void
s_vector (ff_buf_t *out, ff_vec3 v)
{
    ff__write_vec3 (out, v, "[", "]");
}

static void
s_track (ff_buf_t *out, const ff_track_t *track)
{
    ff_buf_puts (out, "\"keys\": [");
    for (int k = 0; k < track->count; k++) {
        const ff_key_t *key = &track->keys[k];
        ff_buf_puts (out, k ? ",\n      {\"frame\": " : "\n      {\"frame\": ");
        ff__write_number (out, key->frame);
        ff_buf_puts (out, ", \"pos\": ");
        s_vector (out, key->pos);
        ff_buf_puts (out, ", \"rot\": ");
        s_vector (out, key->rot);
        ff_buf_puts (out, "}");
    }
    ff_buf_puts (out, track->count ? "\n    ]" : "]");
}

int
ff_write_json (const ff_walk_t *walk, ff_buf_t *out)
{
    const ff_rig_t *rig = &walk->rig;
    ff_buf_puts (out, "{\n  \"format\": \"footfall.walk\",\n  \"version\": 1,\n  \"terrain\": ");
    ff_buf_json_string (out, walk->terrain);
    ff_buf_puts (out, ",\n  \"rig\": ");
    ff_buf_json_string (out, rig->name);
    ff_buf_puts (out, ",\n  \"fps\": ");
    ff__write_number (out, walk->fps);
    ff_buf_puts (out, ",\n  \"start_frame\": ");
    ff__write_number (out, walk->start_frame);
    ff_buf_puts (out, ",\n  \"end_frame\": ");
    ff__write_number (out, walk->end_frame);
    ff_buf_printf (out, ",\n  \"steps_done\": %d,\n  \"rotation_order\": \"xyz\",", walk->steps_done);
    //  A natural walk says how it means to be played: linearly, within its
    //  key tolerance of the path the engine made. A thesis walk's lines are
    //  as they always were (the DCC's default interpolation).
    if (walk->style == FF_STYLE_NATURAL) {
        ff_buf_puts (out, "\n  \"style\": \"natural\",\n  \"interpolation\": \"linear\",\n  "
                          "\"key_tolerance\": ");
        ff__write_number (out, walk->key_tolerance);
        ff_buf_puts (out, ",");
    }
    ff_buf_puts (out, "\n  \"steps\": [");
    for (int s = 0; s < walk->step_count; s++) {
        const ff_step_t *step = &walk->steps[s];
        ff_buf_puts (out, s ? ",\n    {\"foot\": " : "\n    {\"foot\": ");
        ff_buf_json_string (out, rig->feet[step->foot].name);
        ff_buf_puts (out, ", \"group\": ");
        ff_buf_json_string (out, rig->groups[step->group]);
        ff_buf_puts (out, ", \"start\": ");
        s_vector (out, step->start);
        ff_buf_puts (out, ", \"mid\": ");
        s_vector (out, step->mid);
        ff_buf_puts (out, ", \"end\": ");
        s_vector (out, step->end);
        ff_buf_puts (out, ", \"normal_start\": ");
        s_vector (out, step->normal_start);
        ff_buf_puts (out, ", \"normal_end\": ");
        s_vector (out, step->normal_end);
        ff_buf_puts (out, ", \"start_frame\": ");
        ff__write_number (out, step->start_frame);
        ff_buf_puts (out, ", \"end_frame\": ");
        ff__write_number (out, step->end_frame);
        ff_buf_puts (out, "}");
    }
    ff_buf_puts (out, walk->step_count ? "\n  ],\n  \"feet\": [" : "],\n  \"feet\": [");
    for (int f = 0; f < rig->foot_count; f++) {
        ff_buf_puts (out, f ? ",\n    {\"name\": " : "\n    {\"name\": ");
        ff_buf_json_string (out, rig->feet[f].name);
        ff_buf_puts (out, ", ");
        s_track (out, &walk->feet[f]);
        ff_buf_puts (out, "}");
    }
    ff_buf_puts (out, "\n  ],\n  \"body\": {\"name\": ");
    ff_buf_json_string (out, rig->body_name);
    ff_buf_puts (out, ", ");
    s_track (out, &walk->body);
    //  the upper body's nodes: only when there are (a thesis walk, or a rig
    //  without them, writes what it always wrote)
    for (int n = 0; n < walk->node_count; n++) {
        const ff_rig_node_t *node = &rig->nodes[n];
        ff_buf_puts (out, n ? "},\n    {\"name\": " : "},\n  \"nodes\": [\n    {\"name\": ");
        ff_buf_json_string (out, node->name);
        ff_buf_printf (out, ", \"role\": \"%s\", ", ff_node_role_name (node->role));
        if (node->role == FF_NODE_ARM)
            ff_buf_puts (out, node->side > 0 ? "\"side\": \"left\", " : "\"side\": \"right\", ");
        if (node->role == FF_NODE_KNEE) {
            ff_buf_puts (out, "\"foot\": ");
            ff_buf_json_string (out, rig->feet[node->foot].name);
            ff_buf_puts (out, ", ");
        }
        s_track (out, &walk->nodes[n]);
    }
    ff_buf_puts (out, walk->node_count ? "}\n  ],\n  \"warnings\": [" : "},\n  \"warnings\": [");
    for (int w = 0; w < walk->warning_count; w++) {
        ff_buf_puts (out, w ? ",\n    " : "\n    ");
        ff_buf_json_string (out, walk->warnings[w]);
    }
    ff_buf_puts (out, walk->warning_count ? "\n  ]\n}\n" : "]\n}\n");
    return out->failed ? -1 : 0;
}
