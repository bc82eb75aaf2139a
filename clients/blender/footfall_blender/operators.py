"""The add-on's operators: Generate, Snap to terrain, Clear keys, the
feet list's Add selected / Remove / Move, and the upper body list's Add node
/ Remove node.

Generate and Snap do all their work (sampling, the rig, the walk) before they
touch the scene, and check every node before the first key: a failure (a
bad setting, the command's error, a farm that does not answer within its
timeout) is reported with what went wrong and leaves nothing keyed. Each is
one undo step."""

import math

import bpy

from . import engine, keying, scene_rig, scene_terrain
from .scene_rig import SetupError

WALK_TEXT = "Footfall walk.json"
_SHOWN_WARNINGS = 5


class _Plan:
    """What a walk needs, worked out without changing the scene."""

    def __init__(self, context, settings, steps=None, start_frame=None):
        problems = scene_rig.check_objects(settings)
        if problems:
            raise SetupError("; ".join(problems))
        problems = scene_rig.check_scene(settings, context.evaluated_depsgraph_get())
        if problems:
            raise SetupError("; ".join(problems))
        self.scene_rig = scene_rig.build_rig(settings)
        problems = keying.check_nodes(self.scene_rig.keyed())
        if problems:
            raise SetupError("; ".join(problems))
        self.params = engine.walk_params(settings, context.scene, steps, start_frame)
        self.command = engine.import_command(settings)
        self.terrain, self.sampler = _sample(context, settings, self.command)

    def walk(self, settings):
        walk = engine.run_walk(settings, self.terrain, self.scene_rig.rig, self.params,
                               self.command)
        problems = keying.check_tracks(self.scene_rig, walk) \
            or keying.check_standing(self.scene_rig, walk, settings.separation)
        if not problems and self.params["steps"] > 0 and walk.steps_done == 0:
            problems = [f"the walk made 0 of {self.params['steps']} steps"] + list(walk.warnings)
        if problems:
            raise SetupError("; ".join(problems))
        return walk


def _sample(context, settings, command):
    manager = context.window_manager
    manager.progress_begin(0, 1)
    try:
        return scene_terrain.terrain_of(settings.terrain, context.evaluated_depsgraph_get(),
                                        settings.separation, command=command,
                                        progress=manager.progress_update)
    finally:
        manager.progress_end()


def _failure(operator, settings, error):
    """Report why nothing was keyed; returns {'CANCELLED'}."""
    from footfall import FootfallError, FootfallTimeout
    if isinstance(error, FootfallTimeout):
        text = f"the farm did not answer ({error.message})"
    elif isinstance(error, FootfallError):
        text = f"{error.message} ({error.code})"
    else:
        text = str(error)
    operator.report({'ERROR'}, f"Footfall: nothing was keyed: {text}")
    return {'CANCELLED'}


def _coarse_warning(settings, rig):
    groups = len(set(foot.group for foot in rig.feet))
    shortest = rig.step_length / max(1, groups)
    if settings.separation > shortest / 2:
        return (f"the point separation {settings.separation:g} is coarse for a first step of "
                f"{shortest:g} ({groups} groups): at most {shortest / 2:g} keeps walks from "
                f"ending early")
    return None


def _frame_range(scene, walk):
    """The scene's frame range set to the walk's frames (whole frames that
    hold every key: a walk may end between frames)."""
    scene.frame_start = int(math.floor(walk.start_frame))
    scene.frame_end = max(scene.frame_start, int(math.ceil(walk.end_frame)))


def _report_warnings(operator, warnings):
    for text in warnings[:_SHOWN_WARNINGS]:
        operator.report({'WARNING'}, f"Footfall: {text}")
    if len(warnings) > _SHOWN_WARNINGS:
        operator.report({'WARNING'}, f"Footfall: {len(warnings) - _SHOWN_WARNINGS} more "
                                     f"warnings in the text {WALK_TEXT}")


class FOOTFALL_OT_generate(bpy.types.Operator):
    """Walk the feet and the body over the terrain and key them"""
    bl_idname = "footfall.generate"
    bl_label = "Generate"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        settings = context.scene.footfall
        window = context.window
        if window is not None:
            window.cursor_set('WAIT')
        try:
            plan = _Plan(context, settings)
            walk = plan.walk(settings)
        except Exception as error:  # SetupError, FootfallError: reported, nothing keyed
            return _failure(self, settings, error)
        finally:
            if window is not None:
                window.cursor_set('DEFAULT')
        try:
            keys, warnings = keying.apply_walk(plan.scene_rig, walk, bpy.data)
        except Exception as error:  # Blender refused a key: the staged keys are dropped
            return _failure(self, settings, RuntimeError(f"keying failed: {error}"))
        text = bpy.data.texts.get(WALK_TEXT) or bpy.data.texts.new(WALK_TEXT)
        text.from_string(walk.to_json())
        if settings.set_frame_range:
            _frame_range(context.scene, walk)
        coarse = _coarse_warning(settings, plan.scene_rig.rig)
        all_warnings = warnings + ([coarse] if coarse and walk.warnings else []) \
            + list(walk.warnings)
        skipped = len(keying.keyed_tracks(plan.scene_rig, walk)[1])
        settings.last_result = (f"{walk.steps_done} of {plan.params['steps']} steps, frames "
                                f"{walk.start_frame:g} to {walk.end_frame:g}, {keys} keys, "
                                f"{len(walk.warnings)} warnings; terrain {walk.terrain[:12]} "
                                f"({len(plan.terrain)} samples, {plan.sampler})"
                                + (f"; {skipped} node{'s' if skipped != 1 else ''} not keyed "
                                   f"(see the warnings)" if skipped else ""))
        _report_warnings(self, all_warnings)
        self.report({'INFO'}, f"Footfall: {settings.last_result}")
        return {'FINISHED'}


class FOOTFALL_OT_snap(bpy.types.Operator):
    """Put the feet and the body on the terrain at the current frame"""
    bl_idname = "footfall.snap"
    bl_label = "Snap to terrain"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        settings = context.scene.footfall
        frame = context.scene.frame_current
        try:
            plan = _Plan(context, settings, steps=0, start_frame=frame)
            walk = plan.walk(settings)
        except Exception as error:
            return _failure(self, settings, error)
        tracks, skipped = keying.keyed_tracks(plan.scene_rig, walk)
        for _name, obj, rest, track in tracks:
            if track.keys:
                scene_rig.remember_rest(obj, rest)
                keying.pose_now(obj, rest, track.keys[0], frame)
        _report_warnings(self, skipped)
        self.report({'INFO'}, f"Footfall: snapped {len(tracks)} objects to the terrain")
        return {'FINISHED'}


class FOOTFALL_OT_clear(bpy.types.Operator):
    """Remove the feet's, the body's and the upper body's location and rotation keys and put them back where they stood before the first walk"""
    bl_idname = "footfall.clear"
    bl_label = "Clear keys"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        settings = context.scene.footfall
        objects = [item.target for item in settings.feet if item.target is not None]
        if settings.body is not None:
            objects.append(settings.body)
        objects += [node for node in map(scene_rig.node_target, settings.nodes)
                    if node is not None]
        linked = keying.linked(list(dict.fromkeys(node.id_data for node in objects)))
        if linked:  # a library's object or action cannot be changed here
            self.report({'ERROR'}, "Footfall: no keys were cleared: " + "; ".join(linked))
            return {'CANCELLED'}
        removed = sum(keying.clear(obj) for obj in objects)
        self.report({'INFO'}, f"Footfall: removed {removed} keys from {len(objects)} objects")
        return {'FINISHED'}


class FOOTFALL_OT_add_selected(bpy.types.Operator):
    """Add the selected objects to the feet (by name), leaving out the terrain and the body"""
    bl_idname = "footfall.add_selected"
    bl_label = "Add selected"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        settings = context.scene.footfall
        listed = {item.target.name for item in settings.feet if item.target is not None}
        listed |= {item.target.name for item in settings.nodes
                   if item.target is not None and not item.bone}
        added = 0
        for obj in sorted(context.selected_objects, key=lambda o: o.name):
            if obj in (settings.terrain, settings.body) or obj.name in listed:
                continue
            item = settings.feet.add()
            item.target = obj
            item.group = scene_rig.rig_name(obj.name, set())
            added += 1
        settings.foot_index = len(settings.feet) - 1
        if not added:
            self.report({'WARNING'}, "Footfall: no selected object to add (the terrain, the "
                                     "body, listed feet and nodes are left out)")
        return {'FINISHED'}


_NODE_KINDS = [('PELVIS', "Pelvis", ""), ('CHEST', "Chest", ""), ('HEAD', "Head", ""),
               ('SHOULDERS', "Shoulders", "A quadruped's"), ('TAIL', "Tail", ""),
               ('ARM_LEFT', "Left arm", ""), ('ARM_RIGHT', "Right arm", ""),
               ('KNEE', "Knee target", "The pole target of the next foot without one")]


class FOOTFALL_OT_add_node(bpy.types.Operator):
    """Add an upper-body node to the rig, mapped to the active object (or, in Pose Mode, the active bone) unless that is the terrain, the body or a foot"""
    bl_idname = "footfall.add_node"
    bl_label = "Add node"
    bl_options = {'REGISTER', 'UNDO'}
    kind: bpy.props.EnumProperty(name="Node", items=_NODE_KINDS)

    def execute(self, context):
        settings = context.scene.footfall
        item = settings.nodes.add()
        item.role = 'ARM' if self.kind.startswith('ARM') else self.kind
        item.side = 'RIGHT' if self.kind == 'ARM_RIGHT' else 'LEFT'
        if self.kind == 'KNEE':
            taken = {node.foot for node in settings.nodes if node.role == 'KNEE' and node != item}
            item.foot = next((i for i in range(1, len(settings.feet) + 1) if i not in taken),
                             max(1, len(settings.feet)))
        obj = context.active_object
        feet = [foot.target for foot in settings.feet]
        if obj is not None and obj not in (settings.terrain, settings.body) and obj not in feet:
            bone = context.active_pose_bone
            bone = bone.name if obj.type == 'ARMATURE' and obj.mode == 'POSE' and bone else ""
            mapped = {(node.target, node.bone) for node in settings.nodes if node != item}
            if (obj, bone) not in mapped:  # the active object (or bone) maps one node only
                item.target = obj
                item.bone = bone
        settings.node_index = len(settings.nodes) - 1
        return {'FINISHED'}


class FOOTFALL_OT_remove_node(bpy.types.Operator):
    """Remove the highlighted node from the upper body"""
    bl_idname = "footfall.remove_node"
    bl_label = "Remove node"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        settings = context.scene.footfall
        if 0 <= settings.node_index < len(settings.nodes):
            settings.nodes.remove(settings.node_index)
            settings.node_index = min(settings.node_index, len(settings.nodes) - 1)
        return {'FINISHED'}


class FOOTFALL_OT_remove_foot(bpy.types.Operator):
    """Remove the highlighted foot from the list"""
    bl_idname = "footfall.remove_foot"
    bl_label = "Remove foot"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        settings = context.scene.footfall
        if 0 <= settings.foot_index < len(settings.feet):
            settings.feet.remove(settings.foot_index)
            settings.foot_index = min(settings.foot_index, len(settings.feet) - 1)
        return {'FINISHED'}


class FOOTFALL_OT_move_foot(bpy.types.Operator):
    """Move the highlighted foot up or down the list (the list's order is the gait's)"""
    bl_idname = "footfall.move_foot"
    bl_label = "Move foot"
    bl_options = {'REGISTER', 'UNDO'}
    direction: bpy.props.EnumProperty(items=[('UP', "Up", ""), ('DOWN', "Down", "")])

    def execute(self, context):
        settings = context.scene.footfall
        i = settings.foot_index
        j = i - 1 if self.direction == 'UP' else i + 1
        if 0 <= i < len(settings.feet) and 0 <= j < len(settings.feet):
            settings.feet.move(i, j)
            settings.foot_index = j
        return {'FINISHED'}


CLASSES = (FOOTFALL_OT_generate, FOOTFALL_OT_snap, FOOTFALL_OT_clear, FOOTFALL_OT_add_selected,
           FOOTFALL_OT_remove_foot, FOOTFALL_OT_move_foot, FOOTFALL_OT_add_node,
           FOOTFALL_OT_remove_node)


# Blender's own pair: registers in order, unregisters in reverse.
register, unregister = bpy.utils.register_classes_factory(CLASSES)
