"""The add-on's settings, kept on the scene (``scene.footfall``) so they are
saved with the .blend file and undone with it."""

import bpy
from bpy.props import (BoolProperty, CollectionProperty, EnumProperty, FloatProperty,
                       IntProperty, PointerProperty, StringProperty)


def _is_mesh(_self, obj):
    return obj.type == 'MESH'


class FootfallFoot(bpy.types.PropertyGroup):
    """One foot: the object its keys go to (an empty, or the object a leg's
    IK constraint targets) and, in custom gaits, its gait group."""
    target: PointerProperty(name="Foot", type=bpy.types.Object,
                            description="The object the foot's keys go to: an empty or an "
                                        "IK target")
    group: StringProperty(name="Group", default="",
                          description="Custom gait: the foot's gait group (feet of one group "
                                      "step together; groups step in the order first named)")


#: The upper body's roles (footfall.rig.NODE_ROLES), as the panel names them.
NODE_ROLES = [
    ('PELVIS', "Pelvis", "Yaws with the stride, rolls with the stance"),
    ('CHEST', "Chest", "Counter-rotates the pelvis"),
    ('HEAD', "Head", "Steady: upright, facing the heading"),
    ('SHOULDERS', "Shoulders", "A quadruped's: as the pelvis, from the fore feet"),
    ('TAIL', "Tail", "A quadruped's: yaws against the hind feet's stride"),
    ('ARM', "Arm", "Swings opposite its side's legs"),
    ('KNEE', "Knee", "A foot's knee pole target, in front of the knee")]


def _node_target_changed(self, _context):
    if self.target is None or self.target.type != 'ARMATURE':
        self.bone = ""


class FootfallNode(bpy.types.PropertyGroup):
    """One upper-body node the rig declares (a natural walk keys it): its
    role, an arm's side, a knee's foot, and what its keys go to: an object,
    or a pose bone of an armature (keyed in the armature's space). Without
    an object the rig still declares it (at the engine's default place) and
    its keys are skipped, with a message."""
    role: EnumProperty(name="Role", items=NODE_ROLES, default='PELVIS')
    side: EnumProperty(name="Side", default='LEFT', items=[
        ('LEFT', "Left", "The body's left (the rig's side axis)"),
        ('RIGHT', "Right", "The body's right")])
    foot: IntProperty(name="Foot", default=1, min=1,
                      description="Knee: the foot (its number in the feet list) whose knee "
                                  "this pole target is")
    target: PointerProperty(name="Object", type=bpy.types.Object, update=_node_target_changed,
                            description="The object the node's keys go to, or the armature "
                                        "whose bone they go to")
    bone: StringProperty(name="Bone", default="",
                         description="The pose bone of the armature the keys go to (its "
                                     "location and rotation, in the armature's space); "
                                     "empty: the object itself")


class FootfallSettings(bpy.types.PropertyGroup):
    terrain: PointerProperty(name="Terrain", type=bpy.types.Object, poll=_is_mesh,
                             description="The mesh the character walks on (sampled as "
                                         "evaluated, in world space)")
    separation: FloatProperty(name="Point separation", default=0.1, min=1e-4, soft_max=1.0,
                              precision=3, unit='LENGTH',
                              description="Distance between the terrain's samples: feet land "
                                          "on samples, so keep it at or below half the "
                                          "shortest step")
    feet: CollectionProperty(type=FootfallFoot)
    foot_index: IntProperty(name="Foot", default=0)
    gait: EnumProperty(name="Gait", default='EACH', items=[
        ('EACH', "Each foot", "Every foot is its own group, stepping in list order"),
        ('PAIRS', "Pairs", "Feet 1 and 2 step together, then 3 and 4, ... (list order)"),
        ('CUSTOM', "Custom", "Each foot's group as set in the list; groups step in the "
                             "order first named")])
    nodes: CollectionProperty(type=FootfallNode)
    node_index: IntProperty(name="Node", default=0)
    body: PointerProperty(name="Body", type=bpy.types.Object,
                          description="The object the body's keys go to; its facing is "
                                      "the walk's forward")
    forward_axis: EnumProperty(name="Forward", default='NEG_Y', items=[
        ('NEG_Y', "-Y", "The body faces its local -Y (Blender's front view)"),
        ('POS_Y', "+Y", "The body faces its local +Y"),
        ('POS_X', "+X", "The body faces its local +X"),
        ('NEG_X', "-X", "The body faces its local -X")],
        description="Which of the body's local axes it faces along")
    body_mode: EnumProperty(name="Body", default='UPRIGHT', items=[
        ('UPRIGHT', "Upright", "The body stays upright (bipeds)"),
        ('ALIGNED', "Aligned", "The body leans with the ground (insects, spiders)")])
    steps: IntProperty(name="Steps", default=8, min=0, soft_max=200, max=100000,
                       description="Group moves to make")
    frames_per_step: FloatProperty(name="Frames per step", default=12, min=1, soft_max=100,
                                   precision=1, description="Frames from lift to landing")
    use_scene_start: BoolProperty(name="Scene start", default=True,
                                  description="Start at the scene's first frame")
    start_frame: FloatProperty(name="Start frame", default=1, precision=1,
                               description="The first frame: the standing pose")
    set_frame_range: BoolProperty(name="Set frame range", default=True,
                                  description="After a walk is keyed, set the scene's frame "
                                              "range to the walk's frames, so playback shows "
                                              "all of it and nothing after")
    step_length: FloatProperty(name="Step length", default=0.8, min=1e-4, soft_max=5,
                               unit='LENGTH', description="How far a foot travels each step")
    step_height: FloatProperty(name="Step height", default=0.15, min=0, soft_max=2,
                               unit='LENGTH', description="How high a swing rises at mid-step")
    turn: FloatProperty(name="Turn per step", default=0, soft_min=-45, soft_max=45,
                        description="Degrees the heading turns each step (positive: "
                                    "anticlockwise seen from above)")
    mode: EnumProperty(name="Engine", default='LOCAL', items=[
        ('LOCAL', "In-process (footfall command)", "Run the footfall command on this machine"),
        ('FARM', "Farm", "Walk on a Footfall farm (a broker and its workers)")])
    command: StringProperty(name="Command", default="", subtype='FILE_PATH',
                            description="The footfall command; empty: $FOOTFALL_BIN, else "
                                        "footfall on PATH")
    endpoint: StringProperty(name="Endpoint", default="tcp://127.0.0.1:5555",
                             description="The farm's broker")
    timeout: FloatProperty(name="Timeout (s)", default=10, min=0.05, soft_max=120,
                           description="Seconds to wait for each attempt")
    retries: IntProperty(name="Retries", default=2, min=0, max=20,
                         description="Attempts after the first, with the same job")
    last_result: StringProperty(name="Last walk", default="",
                                description="What the last Generate did")


CLASSES = (FootfallFoot, FootfallNode, FootfallSettings)


_register_classes, _unregister_classes = bpy.utils.register_classes_factory(CLASSES)


def register():
    _register_classes()
    bpy.types.Scene.footfall = PointerProperty(type=FootfallSettings)


def unregister():
    del bpy.types.Scene.footfall
    _unregister_classes()
