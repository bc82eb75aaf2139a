/*  test_rig.c - rigs: templates, JSON round trip, every validation error. */
#include "ff_test.h"
#include "ff_rig.h"

void
test_rig_templates_are_sized_and_round_trip (void)
{
    static const char *names[] = {"biped", "quadruped", "hexapod", "spider"};
    for (int k = 0; k < FF_RIG_TEMPLATE_COUNT; k++) {
        ff_rig_template_t kind;
        FF_CHECK (ff_rig_template_from_name (names[k], &kind) == 0);
        ff_rig_t rig, back;
        ff_err_t err;
        FF_CHECK (ff_rig_template (&rig, kind, 1, &err) == 0);
        double across = 0, length = 0;
        for (int i = 0; i < rig.foot_count; i++)
            for (int j = 0; j < rig.foot_count; j++) {
                across = fmax (across, fabs (rig.feet[i].rest.x - rig.feet[j].rest.x));
                length = fmax (length, fabs (rig.feet[i].rest.z - rig.feet[j].rest.z));
            }
        if (kind == FF_RIG_BIPED)
            FF_CHECK (rig.pivot.y > 0.9 && rig.pivot.y < 1.1 && rig.foot_count == 2);
        if (kind == FF_RIG_QUADRUPED)
            FF_CHECK (length > 0.7 && length < 1.1 && rig.foot_count == 4);
        if (kind == FF_RIG_HEXAPOD)
            FF_CHECK (across > 0.25 && across < 0.35 && rig.foot_count == 6
                      && rig.group_count == 2);
        if (kind == FF_RIG_SPIDER)
            FF_CHECK (across > 0.2 && across < 0.35 && rig.foot_count == 8 && rig.group_count == 2);
        ff_buf_t out;
        ff_buf_init (&out, 0);
        FF_CHECK (ff_rig_write_json (&rig, &out) == 0);
        FF_CHECK_MSG (ff_rig_parse (&back, out.data, out.length, names[k], &err) == 0, "%s",
                      err.message);
        FF_CHECK (memcmp (&rig, &back, sizeof rig) == 0);
        //  the upper body each declares (the MEL tool's names): the single
        //  roles and arms, then a knee pole target a foot
        static const char *const upper[FF_RIG_TEMPLATE_COUNT] = {
            "pelvis:_ffPelvis chest:_ffChest head:_ffHead arm:_ffL_arm arm:_ffR_arm",
            "pelvis:_ffPelvis head:_ffHead shoulders:_ffShoulders tail:_ffTail", "head:_ffHead",
            "head:_ffHead"};
        char listed[512] = "";
        int singles = rig.node_count - rig.foot_count;
        for (int n = 0; n < singles; n++) {
            const ff_rig_node_t *node = &rig.nodes[n];
            const char *suffix = node->name + strlen (rig.body_name);
            FF_CHECK (strncmp (node->name, rig.body_name, strlen (rig.body_name)) == 0);
            snprintf (listed + strlen (listed), sizeof listed - strlen (listed), "%s%s:%s",
                      n ? " " : "", ff_node_role_name (node->role), suffix);
            FF_CHECK (node->role == FF_NODE_ARM ? node->side == (suffix[3] == 'L' ? 1 : -1)
                                                : node->side == 0);
        }
        FF_CHECK_MSG (strcmp (listed, upper[k]) == 0, "%s: %s", names[k], listed);
        for (int i = 0; i < rig.foot_count; i++) {
            const ff_rig_node_t *knee = &rig.nodes[singles + i];
            char want[FF_RIG_NAME_MAX];
            snprintf (want, sizeof want, "%s_ffPole", rig.feet[i].name);
            FF_CHECK (knee->role == FF_NODE_KNEE && knee->foot == i);
            FF_CHECK_MSG (strcmp (knee->name, want) == 0, "%s", knee->name);
        }
        if (kind == FF_RIG_QUADRUPED) //  its pelvis at its hind hips
            FF_CHECK (rig.nodes[0].rest.y == rig.pivot.y && rig.nodes[0].rest.z == (float) -0.4);
        //  scaled: every length scales
        ff_rig_t big;
        FF_CHECK (ff_rig_template (&big, kind, 3, &err) == 0);
        FF_CHECK_NEAR (big.step_length, 3 * rig.step_length, 1e-6);
        FF_CHECK_NEAR (big.pivot.y, 3 * rig.pivot.y, 1e-6);
        ff_buf_free (&out);
    }
    ff_rig_t rig;
    ff_err_t err;
    FF_CHECK (ff_rig_template (&rig, FF_RIG_BIPED, -1, &err) == -1);
    FF_CHECK_CONTAINS (err.message, "--scale");
    ff_rig_template_t kind;
    FF_CHECK (ff_rig_template_from_name ("octopus", &kind) == -1);
}

static const char *s_good =
    "{\"body\": {\"pivot\": [0, 1, 0]}, \"feet\": ["
    "{\"name\": \"L\", \"rest\": [0.1, 0, 0], \"group\": \"a\"},"
    "{\"name\": \"R\", \"rest\": [-0.1, 0, 0], \"group\": \"b\"}], \"step_length\": 0.5}";

void
test_rig_parse_defaults (void)
{
    ff_rig_t rig;
    ff_err_t err;
    FF_CHECK_MSG (ff_rig_parse (&rig, s_good, strlen (s_good), "r.json", &err) == 0, "%s",
                  err.message);
    FF_CHECK_STR (rig.name, "rig");
    FF_CHECK_STR (rig.body_name, "body");
    FF_CHECK_INT (rig.group_count, 2);
    FF_CHECK_STR (rig.groups[0], "a"); //  gait: the order feet name their groups
    FF_CHECK (rig.body_mode == FF_BODY_UPRIGHT);
    FF_CHECK_NEAR (rig.step_height, 0.1, 1e-7);
    FF_CHECK_NEAR (rig.max_angle, 60, 1e-12);
    FF_CHECK (rig.forward.z == 1 && rig.up.y == 1);
}

void
test_rig_errors_name_the_field (void)
{
    static const struct
    {
        const char *json;
        const char *expect;
    } cases[] = {
        {"{", "r.json:1:"},
        {"[]", "r.json: expected a JSON object"},
        {"{\"body\": {\"pivot\": [0, 1]}}", "body.pivot: expected an array of 3 numbers"},
        {"{\"body\": {\"pivot\": [0, 1, \"x\"]}}", "body.pivot[2]: expected a number"},
        {"{\"body\": {\"pivot\": [0,1,0]}, \"feet\": []}", "feet: expected a non-empty array"},
        {"{\"body\": {\"pivot\": [0,1,0]}, \"feet\": [{\"name\": \"1x\", \"rest\": [0,0,0], "
         "\"group\": \"a\"}], \"step_length\": 1}",
         "feet[0].name: '1x' is not a valid name"},
        {"{\"body\": {\"pivot\": [0,1,0]}, \"feet\": [{\"name\": \"a;b\", \"rest\": [0,0,0], "
         "\"group\": \"a\"}], \"step_length\": 1}",
         "feet[0].name: 'a;b' is not a valid name"},
        {"{\"body\": {\"pivot\": [0,1,0]}, \"feet\": [{\"name\": \"f\", \"rest\": [0,0,0], "
         "\"group\": \"a\", \"size\": 3}], \"step_length\": 1}",
         "feet[0]: 'size' is not a rig field"},
        {"{\"body\": {\"pivot\": [0,1,0]}, \"feet\": [{\"name\": \"f\", \"rest\": [0,0,0], "
         "\"group\": \"a\"}], \"step_lenght\": 1}",
         "'step_lenght' is not a rig field"},
        {"{\"body\": {\"pivot\": [0,1,0]}, \"feet\": [{\"name\": \"f\", \"rest\": [0,0,0], "
         "\"group\": \"a\"}]}",
         "step_length: expected a number"},
        {"{\"body\": {\"pivot\": [0,1,0]}, \"feet\": [{\"name\": \"f\", \"rest\": [0,0,0], "
         "\"group\": \"a\"}], \"step_length\": 1, \"reach\": {\"max\": 0.5, \"min\": 0.7}}",
         "reach: min 0.7 and max 0.5 must be 0 <= min < max <= 1.5"},
        {"{\"body\": {\"pivot\": [0,1,0]}, \"feet\": [{\"name\": \"f\", \"rest\": [0,0,0], "
         "\"group\": \"a\"}], \"step_length\": 1, \"reach\": {\"most\": 0.9}}",
         "reach: 'most' is not a rig field"},
        {"{\"body\": {\"pivot\": [0,1,0]}, \"feet\": [{\"name\": \"f\", \"rest\": [0,0,0], "
         "\"group\": \"a\", \"leg_length\": -1}], \"step_length\": 1}",
         "feet[0].leg_length"},
        {"{\"body\": {\"pivot\": [0,0,0]}, \"feet\": [{\"name\": \"f\", \"rest\": [0,0,0], "
         "\"group\": \"a\"}], \"step_length\": 1}",
         "feet[0].leg_length: 0 must be in (0, 1000]"},
        {"{\"body\": {\"pivot\": [0,1,0]}, \"feet\": [{\"name\": \"f\", \"rest\": [0,0,0], "
         "\"group\": \"a\"}, {\"name\": \"g\", \"rest\": [0,0,1], \"group\": \"b\"}], "
         "\"step_length\": 1, \"duty_factor\": 0.3}",
         "duty_factor: 0.3, but with 2 gait groups"},
        {"{\"body\": {\"pivot\": [0,1,0]}, \"feet\": [{\"name\": \"f\", \"rest\": [0,0,0], "
         "\"group\": \"a\"}], \"step_length\": 1, \"bob\": 2}",
         "bob, sway: at most the leg's length"},
        {"{\"body\": {\"pivot\": [0,1,0]}, \"feet\": [{\"name\": \"f\", \"rest\": [0,0,0], "
         "\"group\": \"a\"}], \"step_length\": 1, \"com\": [0, 1]}",
         "com: expected an array of 3 numbers"},
        {"{\"body\": {\"pivot\": [0,1,0]}, \"feet\": [{\"name\": \"f\", \"rest\": [0,0,0], "
         "\"group\": \"a\"}], \"step_length\": -1}",
         "step_length: -1 is outside"},
        {"{\"body\": {\"pivot\": [0,1,0]}, \"feet\": [{\"name\": \"f\", \"rest\": [0,0,0], "
         "\"group\": \"a\"}], \"step_length\": 1, \"gait\": [\"b\"]}",
         "feet[0].group: 'a' is not in the gait"},
        {"{\"body\": {\"pivot\": [0,1,0]}, \"feet\": [{\"name\": \"f\", \"rest\": [0,0,0], "
         "\"group\": \"a\"}], \"step_length\": 1, \"gait\": [\"a\", \"a\"]}",
         "gait[1]: group 'a' appears twice"},
        {"{\"body\": {\"pivot\": [0,1,0]}, \"feet\": [{\"name\": \"f\", \"rest\": [0,0,0], "
         "\"group\": \"a\"}], \"step_length\": 1, \"gait\": [\"a\", \"z\"]}",
         "gait: group 'z' has no feet"},
        {"{\"body\": {\"pivot\": [0,1,0]}, \"feet\": [{\"name\": \"f\", \"rest\": [0,0,0], "
         "\"group\": \"a\"}, {\"name\": \"f\", \"rest\": [1,0,0], \"group\": \"a\"}], "
         "\"step_length\": 1}",
         "feet[1].name: 'f' is used twice"},
        {"{\"body\": {\"pivot\": [0,1,0]}, \"feet\": [{\"name\": \"f\", \"rest\": [0,0,0], "
         "\"group\": \"a\"}], \"step_length\": 1, \"forward\": [0, 2, 0]}",
         "forward: must not be zero or parallel to up"},
        {"{\"body\": {\"pivot\": [0,1,0]}, \"feet\": [{\"name\": \"f\", \"rest\": [0,0,0], "
         "\"group\": \"a\"}], \"step_length\": 1, \"body_mode\": \"floating\"}",
         "body_mode: expected \"upright\" or \"aligned\""},
        {"{\"body\": {\"pivot\": [0,1,0]}, \"feet\": [{\"name\": \"f\", \"rest\": [0,0,0], "
         "\"group\": \"a\"}], \"step_length\": 1, \"version\": 2}",
         "version: this build reads"},
        {"{\"body\": {\"pivot\": [0,1,1e12]}}", "body.pivot[2]: 1e+12 is out of range"},
        {"{\"name\": \"a\", \"name\": \"b\"}", "r.json:1:"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        ff_rig_t rig;
        ff_err_t err;
        FF_CHECK_MSG (ff_rig_parse (&rig, cases[i].json, strlen (cases[i].json), "r.json", &err)
                          == -1,
                      "case %zu accepted", i);
        FF_CHECK_CONTAINS (err.message, cases[i].expect);
        FF_CHECK_CONTAINS (err.message, "r.json");
    }
    //  too many feet
    ff_buf_t big;
    ff_buf_init (&big, 0);
    ff_buf_puts (&big, "{\"body\": {\"pivot\": [0,1,0]}, \"step_length\": 1, \"feet\": [");
    for (int i = 0; i <= FF_RIG_MAX_FEET; i++)
        ff_buf_printf (&big, "%s{\"name\": \"f%d\", \"rest\": [%d,0,0], \"group\": \"a\"}",
                       i ? "," : "", i, i);
    ff_buf_puts (&big, "]}");
    ff_rig_t rig;
    ff_err_t err;
    FF_CHECK (ff_rig_parse (&rig, big.data, big.length, "r.json", &err) == -1);
    FF_CHECK_INT (err.code, FF_ELIMIT);
    ff_buf_free (&big);
    FF_CHECK (ff_rig_load (&rig, "/nonexistent/rig.json", &err) == -1);
    FF_CHECK_INT (err.code, FF_EIO);
}

//  Found by tests/fuzz/fuzz_rig (its corpus keeps the input): a forward
//  that is not unit, normalised and rounded to float32, normalised again
//  when the rig written was read back, moved by an ulp, so the rig that
//  crossed the wire was not the rig sent. A parsed rig written, read back
//  and validated again is now the same rig, to the bit.
void
test_rig_frame_is_a_fixed_point (void)
{
    static const char *frames[] = {
        "\"forward\": [5, 0, 1], \"up\": [0, 1, 0]",
        "\"forward\": [1, 2, 3], \"up\": [0.3, 1, -0.2]",
        "\"forward\": [0, 0.1, 7], \"up\": [0, 3, 0.01]",
    };
    for (size_t k = 0; k < sizeof frames / sizeof frames[0]; k++) {
        char json[1024];
        snprintf (json, sizeof json, "{%s, %s", frames[k], s_good + 1);
        ff_rig_t rig, back, again;
        ff_err_t err;
        FF_CHECK_MSG (ff_rig_parse (&rig, json, strlen (json), "r.json", &err) == 0, "%s",
                      err.message);
        ff_buf_t out;
        ff_buf_init (&out, 0);
        FF_CHECK (ff_rig_write_json (&rig, &out) == 0);
        FF_CHECK_MSG (ff_rig_parse (&back, out.data, out.length, "back", &err) == 0, "%s",
                      err.message);
        FF_CHECK (memcmp (&rig.forward, &back.forward, sizeof rig.forward) == 0);
        FF_CHECK (memcmp (&rig.up, &back.up, sizeof rig.up) == 0);
        again = back;
        FF_CHECK (ff_rig_validate (&again, "again", &err) == 0);
        FF_CHECK (memcmp (&again, &back, sizeof again) == 0);
        ff_buf_free (&out);
    }
}
