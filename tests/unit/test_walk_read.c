/*  test_walk_read.c - walk JSON read back: the same walk, or an error that
    names the field. Walks generated on real terrains are written, read and
    written again (the same bytes, so an export made later from the JSON is
    the export made at once); then one field at a time is spoilt.
*/
#include "ff_test.h"
#include "ff_terrain_gen.h"
#include "ff_walk.h"
#include "ff_walk_read.h"
#include "ff_writers.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static ff_grid_t *
s_grid_at (ff_gen_kind_t kind, double size, double separation)
{
    ff_gen_options_t options = ff_gen_options_default ();
    options.size = size;
    options.separation = separation;
    ff_err_t err;
    ff_terrain_t *terrain = ff_terrain_generate (kind, &options, &err);
    FF_CHECK_MSG (terrain, "%s", err.message);
    ff_grid_t *grid = ff_grid_new (&terrain, NULL, &err);
    FF_CHECK_MSG (grid, "%s", err.message);
    return grid;
}

static ff_grid_t *
s_grid (ff_gen_kind_t kind, double size)
{
    return s_grid_at (kind, size, 0.05);
}

static char *
s_json (const ff_walk_t *walk)
{
    ff_buf_t out;
    ff_buf_init (&out, 0);
    FF_CHECK_INT (ff_write_json (walk, &out), 0);
    return out.data;
}

void
test_walk_read_gives_back_the_walk_written (void)
{
    ff_grid_t *hills = s_grid (FF_GEN_HILLS, 8);
    struct
    {
        ff_rig_template_t rig;
        int steps;
        double turn;
    } cases[] = {{FF_RIG_BIPED, 6, 0},
                 {FF_RIG_QUADRUPED, 5, 8},
                 {FF_RIG_HEXAPOD, 4, -5},
                 {FF_RIG_SPIDER, 3, 0},
                 {FF_RIG_BIPED, 0, 0}};
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        ff_rig_t rig;
        ff_err_t err;
        FF_CHECK (ff_rig_template (&rig, cases[c].rig, 1, &err) == 0);
        ff_walk_params_t params = ff_walk_params_default ();
        params.style = FF_STYLE_THESIS; //  the thesis walk these cases were written from
        params.steps = cases[c].steps;
        params.turn = cases[c].turn;
        params.frames_per_step = 11; //  half frames at mid-swing
        ff_walk_t *walk = ff_walk_generate (hills, &rig, &params, &err);
        FF_CHECK_MSG (walk, "%s", err.message);
        char *json = s_json (walk);
        ff_walk_t *again = ff_walk_read_json (json, strlen (json), "walk.json", &err);
        FF_CHECK_MSG (again, "case %zu: %s", c, err.message);
        char *json_again = s_json (again);
        FF_CHECK_STR (json_again, json);
        FF_CHECK_STR (again->terrain, walk->terrain);
        FF_CHECK_INT (again->rig.foot_count, walk->rig.foot_count);
        FF_CHECK_INT (again->step_count, walk->step_count);
        FF_CHECK_INT (again->frames_per_step, cases[c].steps ? 11 : 0);
        //  the groups that stepped, in the rig's gait order
        if (cases[c].steps >= walk->rig.group_count) {
            FF_CHECK_INT (again->rig.group_count, walk->rig.group_count);
            for (int g = 0; g < walk->rig.group_count; g++)
                FF_CHECK_STR (again->rig.groups[g], walk->rig.groups[g]);
            for (int f = 0; f < walk->rig.foot_count; f++)
                FF_CHECK_INT (again->rig.feet[f].group, walk->rig.feet[f].group);
        }
        //  every foot's group is one of the rig's, stepped or not (none
        //  stepped in a walk of 0 steps): a rig writer indexes groups by it
        FF_CHECK (again->rig.group_count >= 1);
        for (int f = 0; f < again->rig.foot_count; f++)
            FF_CHECK_MSG (again->rig.feet[f].group >= 0
                              && again->rig.feet[f].group < again->rig.group_count,
                          "case %zu: feet[%d].group %d", c, f, again->rig.feet[f].group);
        free (json);
        free (json_again);
        ff_walk_destroy (&walk);
        ff_walk_destroy (&again);
    }
    ff_grid_destroy (&hills);
}

//  Replace the first `from` in text by `to`.
static char *
s_spoil (const char *text, const char *from, const char *to)
{
    const char *at = strstr (text, from);
    FF_CHECK_MSG (at, "'%s' is not in the walk", from);
    size_t head = (size_t) (at - text), from_length = strlen (from), to_length = strlen (to);
    char *spoilt = malloc (strlen (text) - from_length + to_length + 1);
    FF_CHECK (spoilt);
    memcpy (spoilt, text, head);
    memcpy (spoilt + head, to, to_length);
    strcpy (spoilt + head + to_length, at + from_length);
    return spoilt;
}

void
test_walk_read_names_what_is_wrong (void)
{
    ff_grid_t *plane = s_grid (FF_GEN_PLANE, 6);
    ff_rig_t rig;
    ff_err_t err;
    FF_CHECK (ff_rig_template (&rig, FF_RIG_BIPED, 1, &err) == 0);
    ff_walk_params_t params = ff_walk_params_default ();
    params.style = FF_STYLE_THESIS; //  the thesis walk these cases were written from
    params.steps = 3;
    ff_walk_t *walk = ff_walk_generate (plane, &rig, &params, &err);
    FF_CHECK (walk);
    char *json = s_json (walk);
    struct
    {
        const char *from, *to, *message;
    } cases[] = {
        {"{\n", "{\n,", "walk.json:2:1: string or '}' expected"},
        {"\"footfall.walk\"", "\"footfall.rig\"", "format: expected \"footfall.walk\""},
        {"\"version\": 1", "\"version\": 2", "version: 2, and this footfall reads walk version 1"},
        {"\"version\": 1", "\"version\": 1, \"colour\": 3", "'colour' is not a walk field"},
        {"\"version\": 1", "\"version\": 1, \"fps\": 3", "duplicate object key"},
        {"\"terrain\": \"", "\"terrain\": \"A", "terrain: expected a terrain id"},
        {"\"fps\": 24", "\"fps\": 0", "fps: 0 is outside [1, 1000]"},
        {"\"fps\": 24", "\"fps\": \"24\"", "fps: expected a number"},
        {"\"steps_done\": 3", "\"steps_done\": 3.5", "steps_done: expected an integer"},
        {"\"steps_done\": 3", "\"steps_done\": 100001", "steps_done: 100001 is outside"},
        {"\"rotation_order\": \"xyz\"", "\"rotation_order\": \"zyx\"",
         "rotation_order: expected \"xyz\""},
        {"\"end_frame\": 37", "\"end_frame\": 0", "end_frame: 0 is before start_frame 1"},
        {"{\"foot\": \"L_foot\"", "{\"foot\": \"T_foot\"",
         "steps[0].foot: 'T_foot' is not one of the walk's feet"},
        {"{\"foot\": \"L_foot\"", "{\"foot\": \"L_foot\\\"; system(\\\"rm\\\")\"",
         "steps[0].foot: 'L_foot\"; system(\"rm\")' is not a valid name"},
        {"\"group\": \"L\"", "\"group\": \"R\"",
         "steps[2].group: 'L_foot' steps in group 'L' here and 'R' before"},
        {"\"mid\": [", "\"mid\": [1e10, ", "steps[0].mid: expected an array of 3 numbers"},
        {"\"mid\": [0.075", "\"mid\": [1e10", "steps[0].mid[0]: 1e+10 is outside"},
        {"\"start_frame\": 1, \"end_frame\": 13", "\"start_frame\": 13, \"end_frame\": 13",
         "steps[0]: end_frame 13 is not after start_frame 13"},
        {"{\"frame\": 7,", "{\"frame\": 0.5,",
         "feet[0].keys[1].frame: frame 0.5 comes before the previous key's (1)"},
        {"\"rot\": [0, 0, 0]}", "\"rot\": [0, 0, 0], \"scale\": 1}",
         "feet[0].keys[0]: 'scale' is not a walk field"},
        {"\"rot\": [0, 0, 0]}", "\"rot\": [0, 0, 36000361]}",
         "feet[0].keys[0].rot[2]: 36000361 is outside [-36000360, 36000360]"},
        {"{\"name\": \"R_foot\"", "{\"name\": \"L_foot\"",
         "feet[1].name: 'L_foot' is also the name of feet[0]"},
        {"{\"name\": \"R_foot\", \"keys\": [", "{\"name\": \"R_foot\", \"keys\": [], \"k\": [",
         "feet[1]: 'k' is not a walk field"},
        {"\"feet\": [", "\"feet\": [], \"f\": [", "'f' is not a walk field"},
        {"\"body\": {\"name\": \"biped_body\", \"keys\": [",
         "\"body\": {\"name\": \"biped_body\", \"keys\": [], \"k\": [", "body: 'k' is not"},
        {"\"body\": {\"name\": \"biped_body\"", "\"body\": {\"name\": \"9body\"",
         "body.name: '9body' is not a valid name"},
        {"\"body\": {\"name\": \"biped_body\"", "\"body\": {\"name\": \"L_foot\"",
         "body.name: 'L_foot' is also the name of feet["},
        {"\"warnings\": []", "\"warnings\": [3]", "warnings[0]: expected a string"},
    };
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        char *spoilt = s_spoil (json, cases[c].from, cases[c].to);
        ff_walk_t *bad = ff_walk_read_json (spoilt, strlen (spoilt), "walk.json", &err);
        FF_CHECK_MSG (!bad, "case %zu was read: %s", c, cases[c].to);
        FF_CHECK_MSG (strstr (err.message, cases[c].message), "case %zu: '%s' has no '%s'", c,
                      err.message, cases[c].message);
        FF_CHECK_MSG (strncmp (err.message, "walk.json:", 10) == 0, "case %zu: '%s'", c,
                      err.message);
        free (spoilt);
    }
    //  a warning longer than the walk holds, and more feet than a rig has
    char *long_warning = malloc (400);
    FF_CHECK (long_warning);
    memset (long_warning, 'w', 399);
    memcpy (long_warning, "[\"", 2);
    strcpy (long_warning + 300, "\"]\n}");
    char *spoilt = s_spoil (json, "[]\n}", long_warning);
    FF_CHECK (!ff_walk_read_json (spoilt, strlen (spoilt), "walk.json", &err));
    FF_CHECK_CONTAINS (err.message, "warnings[0]: longer than 255 bytes");
    free (spoilt);
    free (long_warning);
    ff_buf_t many;
    ff_buf_init (&many, 0);
    ff_buf_puts (&many, "\"feet\": [");
    for (int f = 2; f <= FF_RIG_MAX_FEET; f++) //  before the biped's own two
        ff_buf_printf (&many, "{\"name\": \"f%d\", \"keys\": []}, ", f);
    spoilt = s_spoil (json, "\"feet\": [", many.data);
    FF_CHECK (!ff_walk_read_json (spoilt, strlen (spoilt), "walk.json", &err));
    FF_CHECK_CONTAINS (err.message, "feet: 65 entries, more than the limit of 64");
    free (spoilt);
    ff_buf_free (&many);
    //  not JSON at all, nothing, and past the size limit
    FF_CHECK (!ff_walk_read_json ("", 0, "walk.json", &err));
    FF_CHECK_CONTAINS (err.message, "walk.json:");
    FF_CHECK (!ff_walk_read_json ("[1]", 3, "walk.json", &err));
    FF_CHECK_CONTAINS (err.message, "walk.json: expected a JSON object (a walk)");
    FF_CHECK (!ff_walk_read_json (json, (size_t) FF_WALK_JSON_MAX + 1, "walk.json", &err));
    FF_CHECK_CONTAINS (err.message, "more than the 67108864-byte limit");
    FF_CHECK (!ff_walk_load_json ("/nonexistent/walk.json", &err));
    FF_CHECK_CONTAINS (err.message, "/nonexistent/walk.json: No such file or directory");
    //  a directory opens, and its read says why it failed
    FF_CHECK (!ff_walk_load_json (".", &err));
    FF_CHECK_CONTAINS (err.message, ".: read error: Is a directory");
    free (json);
    ff_walk_destroy (&walk);
    ff_grid_destroy (&plane);
}

//  The largest angle of a walk's keys.
static double
s_largest_angle (const ff_walk_t *walk)
{
    double largest = 0;
    for (int t = 0; t <= walk->rig.foot_count; t++) {
        const ff_track_t *track = t < walk->rig.foot_count ? &walk->feet[t] : &walk->body;
        for (int k = 0; k < track->count; k++)
            largest = fmax (largest, fmax (fabs (track->keys[k].rot.x),
                                           fmax (fabs (track->keys[k].rot.y),
                                                 fabs (track->keys[k].rot.z))));
    }
    return largest;
}

//  Angles are unwrapped from key to key, so a walk that turns or rolls for
//  long goes past a whole turn (issue 13: its own readers refused it). It is
//  read back, and written again the same bytes; so are angles at the limit.
void
test_walk_read_takes_angles_unwrapped_past_a_turn (void)
{
    ff_grid_t *plane = s_grid (FF_GEN_PLANE, 6);
    ff_grid_t *ball = s_grid_at (FF_GEN_SPHERE, 2, 0.02);
    struct
    {
        const ff_grid_t *grid;
        ff_rig_template_t rig;
        int steps;
        double turn;
        bool has_at;
        ff_vec3 at;
        double past; //  the walk's angles go beyond this
    } cases[] = {{plane, FF_RIG_QUADRUPED, 300, 30, false, {0, 0, 0}, 4000},
                 //  the walk of issue 13, rolling round the ball
                 {ball, FF_RIG_SPIDER, 200, 0, true, {0, 1.06, 0}, 400}};
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        ff_rig_t rig;
        ff_err_t err;
        FF_CHECK (ff_rig_template (&rig, cases[c].rig, 1, &err) == 0);
        ff_walk_params_t params = ff_walk_params_default ();
        params.style = FF_STYLE_THESIS; //  the thesis walk these cases were written from
        params.steps = cases[c].steps;
        params.turn = cases[c].turn;
        params.has_at = cases[c].has_at;
        params.at = cases[c].at;
        ff_walk_t *walk = ff_walk_generate (cases[c].grid, &rig, &params, &err);
        FF_CHECK_MSG (walk, "%s", err.message);
        FF_CHECK_INT (walk->steps_done, cases[c].steps);
        FF_CHECK_MSG (s_largest_angle (walk) > cases[c].past, "case %zu: angles within %g", c,
                      s_largest_angle (walk));
        FF_CHECK (s_largest_angle (walk) <= FF_EULER_LIMIT);
        char *json = s_json (walk);
        ff_walk_t *again = ff_walk_read_json (json, strlen (json), "walk.json", &err);
        FF_CHECK_MSG (again, "case %zu: %s", c, err.message);
        char *json_again = s_json (again);
        FF_CHECK_STR (json_again, json);
        ff_walk_destroy (&again);
        //  and angles at the limit itself: read, and written again as they were
        if (c == 0) {
            char at_limit[64];
            snprintf (at_limit, sizeof at_limit, "\"rot\": [%d, %d, 0]}", FF_EULER_LIMIT,
                      -FF_EULER_LIMIT);
            char *edge = s_spoil (json, "\"rot\": [0, 0, 0]}", at_limit);
            again = ff_walk_read_json (edge, strlen (edge), "edge.json", &err);
            FF_CHECK_MSG (again, "%s", err.message);
            char *edge_again = s_json (again);
            FF_CHECK_STR (edge_again, edge);
            free (edge);
            free (edge_again);
            ff_walk_destroy (&again);
        }
        free (json);
        free (json_again);
        ff_walk_destroy (&walk);
    }
    ff_grid_destroy (&plane);
    ff_grid_destroy (&ball);
}
