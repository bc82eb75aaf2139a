/*  ff_rig.h - the character: its body, its feet, its gait.

    A rig is what the thesis' Character Setup built in Maya, as data (the JSON
    form is documented in docs/rig-format.md): the body's pivot, the rig's
    forward and up, any number of feet each with a name, a rest position and
    a gait group, the order the groups step in, step length and height, and
    the body mode: `upright` (bipeds stay upright) or `aligned` to the
    average foot normal (insects and spiders, on walls and ceilings too).
    The style says how a walk is made of it: `natural` (the default: soles
    fitted to the ground, designed swings, rolling stance, turns that never
    cross the feet) or `thesis` (the 2005 tool's walk: a foot is a point,
    three keys a swing). The sole is the foot's footprint about its key
    point (the IK handle's ground point): `heel` back to the heel, `ball`
    forward to the ball, `length` heel to toe, `width` across.

    Names become Maya node names in MEL output, so they follow Maya's rule:
    letters, digits and '_', not starting with a digit, in parts joined by
    ':' (namespaces) or '|' (DAG paths).
*/
#ifndef FF_RIG_H_INCLUDED
#define FF_RIG_H_INCLUDED

#include "ff_buf.h"
#include "ff_error.h"
#include "ff_vec.h"

#define FF_RIG_NAME_MAX 64 //  bytes of a name, with the terminator
#define FF_RIG_MAX_FEET 64
#define FF_RIG_MAX_FILE (1 << 20)

typedef enum
{
    FF_BODY_UPRIGHT,
    FF_BODY_ALIGNED
} ff_body_mode_t;

typedef enum
{
    FF_STYLE_NATURAL,
    FF_STYLE_THESIS
} ff_style_t;

//  The foot's footprint, from its key point along the foot's forward: the
//  heel lies `heel` behind it, the ball `ball` in front, the toe `length -
//  heel` in front; `width` across.
typedef struct
{
    double length, width, heel, ball;
} ff_sole_t;

typedef struct
{
    char name[FF_RIG_NAME_MAX];
    ff_vec3 rest;      //  rest position, in the rig's own coordinates
    int group;         //  index into the rig's groups
    ff_vec3 hip;       //  (natural) the leg's root, in the rig's coordinates
    double leg_length; //  (natural) hip to foot, straight
} ff_foot_t;

//  (natural) The upper body's nodes a rig may declare, each keyed in a
//  natural walk: the pelvis (its yaw with the stride, its roll and tilt with
//  the stance), the chest (counter-rotating it), the head (steady, looking
//  along the heading), the shoulders and the tail (a quadruped's), an arm
//  (swinging opposite its side's leg), a knee's pole target (in front of the
//  knee, where the IK knee should point).
typedef enum
{
    FF_NODE_PELVIS,
    FF_NODE_CHEST,
    FF_NODE_HEAD,
    FF_NODE_SHOULDERS,
    FF_NODE_TAIL,
    FF_NODE_ARM,
    FF_NODE_KNEE,
    FF_NODE_ROLE_COUNT
} ff_node_role_t;

#define FF_RIG_MAX_ARMS 8
#define FF_RIG_MAX_NODES (5 + FF_RIG_MAX_ARMS + FF_RIG_MAX_FEET)

typedef struct
{
    char name[FF_RIG_NAME_MAX];
    ff_node_role_t role;
    int side;     //  an arm's: +1 left (the rig's side axis), -1 right
    int foot;     //  a knee's foot
    ff_vec3 rest; //  where it sits at rest, in the rig's coordinates (a knee: unused)
} ff_rig_node_t;

typedef struct
{
    char name[FF_RIG_NAME_MAX];
    char body_name[FF_RIG_NAME_MAX];
    ff_vec3 pivot;
    ff_vec3 forward, up; //  unit, perpendicular (normalised on load)
    int foot_count;
    ff_foot_t feet[FF_RIG_MAX_FEET];
    int group_count; //  groups, in gait order: group 0 steps first
    char groups[FF_RIG_MAX_FEET][FF_RIG_NAME_MAX];
    double step_length; //  how far a foot travels each time it steps
    double step_height; //  how high the swing rises at mid-step
    double foot_radius; //  half the width of the swing's clearance check
    double clearance;   //  the least gap between a swinging foot and the ground, over the
                        //  middle 80% of the swing (the ends are lift-off and landing)
    double max_angle;   //  the most a landing's normal may turn from the lift's (degrees)
    ff_body_mode_t body_mode;
    ff_style_t style;
    ff_sole_t sole;        //  (natural style) the footprint each landing is fitted by
    double min_step_width; //  (natural) the least a landing lies beside the feet of the other
                           //  side, as a fraction of their rest spacing
    //  (natural) the body: every standing leg's hip-to-foot distance within
    //  [reach_min, reach_max] of its length; the centre of mass kept over the
    //  standing feet; the body's bob and sway (metres); the fraction of a
    //  gait cycle a foot stands
    double reach_min, reach_max;
    ff_vec3 com;
    double bob, sway;
    double duty_factor;
    //  (natural) the upper body's nodes, in the order roles are listed
    //  above (arms in the rig's order, knees in the feet's)
    int node_count;
    ff_rig_node_t nodes[FF_RIG_MAX_NODES];
} ff_rig_t;

//  A role's name in rig and walk files ("pelvis", ..., "arm", "knee").
const char *ff_node_role_name (ff_node_role_t role);

typedef enum
{
    FF_RIG_BIPED,
    FF_RIG_QUADRUPED,
    FF_RIG_HEXAPOD,
    FF_RIG_SPIDER,
    FF_RIG_TEMPLATE_COUNT
} ff_rig_template_t;

//  Parse a rig from JSON text; name is used in messages (the file's path).
//  Every field is validated and a bad one named ("feet[2].rest: ...").
//  Returns 0 or -1.
int ff_rig_parse (ff_rig_t *rig, const char *text, size_t length, const char *name, ff_err_t *err);

//  Read and parse a rig file (at most FF_RIG_MAX_FILE bytes).
int ff_rig_load (ff_rig_t *rig, const char *path, ff_err_t *err);

//  One of the templates, sized in metres and multiplied by scale: a biped with
//  hips about 1 m up, a quadruped about 1 m long, a hexapod and a spider about
//  0.3 m across, each with a sole of its feet' size (the biped's 0.26 x 0.10 m,
//  heel 0.06, ball 0.14) and an upper body, named as the MEL tool's Character
//  Setup names its locators: the biped's pelvis, chest, head and two arms
//  (biped_body_ffPelvis, ..., biped_body_ffL_arm), the quadruped's pelvis,
//  head, shoulders and tail, the hexapod's and the spider's head, and a knee
//  pole target on every foot (L_foot_ffPole, ...). -1 when scale is not
//  positive and finite.
int ff_rig_template (ff_rig_t *rig, ff_rig_template_t kind, double scale, ff_err_t *err);

//  "natural" or "thesis" (the style's name in rig and walk files), and back:
//  -1 for any other name.
const char *ff_style_name (ff_style_t style);
int ff_style_from_name (const char *name, ff_style_t *style);

//  The template for a name ("biped", ...); -1 when there is none.
int ff_rig_template_from_name (const char *name, ff_rig_template_t *kind);

//  Write the rig as JSON, in the form ff_rig_parse reads.
int ff_rig_write_json (const ff_rig_t *rig, ff_buf_t *out);

//  Check a rig built in code (the same rules the parser applies).
int ff_rig_validate (ff_rig_t *rig, const char *name, ff_err_t *err);

//  True when text is an acceptable node name.
bool ff_rig_name_is_valid (const char *text);

#endif
