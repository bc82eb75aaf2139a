"""Keys of a walk on Blender objects and pose bones.

Every node is checked before anything is keyed (the walk lands whole or not
at all, as the MEL output does in Maya). Keys go on ``location`` and
``rotation_euler`` (rotation mode XYZ, the walk's convention) at the walk's
frames: an object's own, or a pose bone's (``pose.bones["NAME"].location``
in its armature's action, the values in the bone's own space, worked out
from the armature's). The upper body's nodes are keyed like the feet and the
body; one the panel maps to nothing, or that the walk has no track for, is
skipped and said. How Blender plays between keys is the walk's style's:

- a natural walk (``walk.style == "natural"``): every segment is linear.
  Its keys are what linear playback needs to stay within the walk's
  key_tolerance of the engine's path (each swing sampled every frame and
  reduced), so Blender plays the swing the engine designed and checked
  against the ground; Bezier handles through the same keys would make
  another curve of it, bulging and dipping between keys;
- a thesis walk (three keys a swing): the segment between two identical
  keys (a planted foot) is linear, so the foot stays exactly still; every
  other segment is Bezier with auto-clamped handles, which neither
  overshoots the lift nor the landing.

Keys the walk's channels had inside the walk's frame range are replaced;
keys outside it are kept.
"""


from .scene_rig import forget_rest, is_bone, label, remember_rest

CHANNELS = (("location", 0), ("location", 1), ("location", 2),
            ("rotation_euler", 0), ("rotation_euler", 1), ("rotation_euler", 2))
_AXIS = "XYZ"


def _channel_name(obj, path, index):
    return f"{label(obj)}.{path}[{_AXIS[index]}]"


def data_path(node, path):
    """A channel's data path in its ID's action: the object's own
    ("location"), a pose bone's from its armature ('pose.bones["hips"].location')."""
    return node.path_from_id(path) if is_bone(node) else path


def _group(node):
    return node.name if is_bone(node) else "Object Transforms"


def linked(objects):
    """The objects, or their actions, linked from a library, as sentences."""
    problems = []
    for obj in objects:
        if obj.library is not None:
            problems.append(f"{obj.name} is linked from {obj.library.filepath} (make it "
                            f"local or add a library override)")
        elif (obj.animation_data is not None and obj.animation_data.action is not None
              and obj.animation_data.action.library is not None):
            problems.append(f"{obj.name}'s action {obj.animation_data.action.name} is linked "
                            f"from a library")
    return problems


def check_nodes(nodes):
    """Every reason the objects cannot take the walk's keys, as sentences.
    nodes: [(rig name, object, rest)]."""
    problems = []
    for _name, obj, _rest in nodes:
        owner = obj.id_data
        if owner.library is not None:
            problems.append(f"{owner.name} is linked from {owner.library.filepath} (make it "
                            f"local or add a library override)")
            continue
        for index in range(3):
            if obj.lock_location[index]:
                problems.append(f"{_channel_name(obj, 'location', index)} is locked")
            if obj.lock_rotation[index]:
                problems.append(f"{_channel_name(obj, 'rotation_euler', index)} is locked")
        animation = owner.animation_data
        if animation is None:
            continue
        if animation.action is not None and animation.action.library is not None:
            problems.append(f"{owner.name}'s action {animation.action.name} is linked from a "
                            f"library")
        for path, index in CHANNELS:
            if animation.drivers.find(data_path(obj, path), index=index) is not None:
                problems.append(f"{_channel_name(obj, path, index)} is driven")
            if animation.action is not None:
                curve = animation.action.fcurves.find(data_path(obj, path), index=index)
                if curve is not None and curve.lock:
                    problems.append(f"{_channel_name(obj, path, index)}'s F-curve is locked")
    return problems


def scene_warnings(nodes):
    """What the walk will change beyond its keys, for the artist to know."""
    warnings = []
    for _name, obj, _rest in nodes:
        if obj.rotation_mode != 'XYZ':
            warnings.append(f"{label(obj)}: rotation mode {obj.rotation_mode} was set to XYZ "
                            f"(the walk's rotations are Euler XYZ)")
    return warnings


def _staged_action(obj, bpy_data):
    """The action the node's keys are made in: a copy of its own (so a
    failure part-way leaves the scene's untouched, and an action shared
    with another node is not keyed twice), or a new one."""
    animation = obj.animation_data
    if animation is not None and animation.action is not None:
        return animation.action.copy()
    return bpy_data.actions.new(name=f"{obj.name}Action")


def _curves(action, node):
    curves = []
    for path, index in CHANNELS:
        path = data_path(node, path)
        curve = action.fcurves.find(path, index=index)
        if curve is None:
            curve = action.fcurves.new(path, index=index, action_group=_group(node))
        curves.append(curve)
    return curves


def _install(obj, action, bpy_data):
    """Give the object (a node, or the armature of bones) its keyed action
    (the copy takes the name of the action it replaces when nothing else
    uses that one)."""
    if obj.animation_data is None:
        obj.animation_data_create()
    old = obj.animation_data.action
    obj.animation_data.action = action
    if old is not None and old.users == 0:
        name = old.name
        bpy_data.actions.remove(old)
        action.name = name


def _pose(node, values):
    """Rotation mode XYZ, and the pose at the first frame until the frame
    changes."""
    node.rotation_mode = 'XYZ'
    if values:
        node.location = values[0][:3]
        node.rotation_euler = values[0][3:]


def _same_pose(a, b):
    return tuple(a.pos) == tuple(b.pos) and tuple(a.rot) == tuple(b.rot)


def local_values(track, rest):
    """Each key's six channel values (location, rotation_euler radians)."""
    values, previous = [], None
    for key in track.keys:
        location, euler = rest.local(key.pos, key.rot, previous)
        previous = euler
        values.append(tuple(location) + tuple(euler))
    return values


def key_track(action, rest, track, first, last, linear=False, node=None):
    """Key one node's track in `action` (an object's, or a pose bone's
    channels in its armature's action when `node` is the bone), every
    segment linear when `linear` (a natural walk), else Bezier but for the
    planted holds; returns its channel values."""
    values = local_values(track, rest)
    curves = _curves(action, node)
    for curve in curves:
        for point in reversed(list(curve.keyframe_points)):
            if first - 1e-6 <= point.co[0] <= last + 1e-6:
                curve.keyframe_points.remove(point, fast=True)
    keys = track.keys
    # A key's interpolation is that of the segment after it.
    straight = [linear or (k + 1 < len(keys) and _same_pose(keys[k], keys[k + 1]))
                for k in range(len(keys))]
    for c, curve in enumerate(curves):
        for k, key in enumerate(keys):
            point = curve.keyframe_points.insert(key.frame, values[k][c], options={'FAST'})
            point.interpolation = 'LINEAR' if straight[k] else 'BEZIER'
            point.handle_left_type = 'AUTO_CLAMPED'
            point.handle_right_type = 'AUTO_CLAMPED'
        curve.update()
    return values


def keyed_tracks(scene_rig, walk):
    """What the walk keys: [(rig name, object or pose bone, rest, track)],
    the feet, the body, then each upper-body node the panel maps and the
    walk has keys for; and a sentence for each node skipped (mapped to
    nothing, not in the walk, or the walk's but not the rig's)."""
    plan = [(name, obj, rest, track) for (name, obj, rest), track
            in zip(scene_rig.nodes(), list(walk.feet) + [walk.body])]
    skipped = []
    tracks = {track.name: track for track in walk.nodes}
    for upper in scene_rig.upper:
        track = tracks.pop(upper.name, None)
        if upper.node is None:
            skipped.append(f"{upper.describe()} has no object or bone to key: its keys were "
                           f"skipped (choose one in the Upper body list)")
        elif track is None:
            why = "a thesis walk keys no upper body" if walk.style != "natural" \
                else "it is not in the walk"
            skipped.append(f"{upper.describe()} on {label(upper.node)}: the walk has no keys "
                           f"for it ({why}), so it was not keyed")
        else:
            plan.append((upper.name, upper.node, upper.rest, track))
    for track in tracks.values():
        skipped.append(f"the walk's {track.role} {track.name} is not one of the rig's nodes: "
                       f"skipped")
    return plan, skipped


def apply_walk(scene_rig, walk, bpy_data):
    """Key the walk on the scene rig's objects and pose bones. Returns
    (keys, warnings): the warnings name every node skipped too.

    The caller has checked the nodes (check_nodes) and that the walk's
    tracks are the rig's. The keys are made in staged actions first (one
    for each object, an armature's bones sharing its one); only when every
    node's are made do the objects get them, so an exception part-way
    leaves the scene as it was (and is raised)."""
    plan, skipped = keyed_tracks(scene_rig, walk)
    warnings = scene_warnings([(name, node, rest) for name, node, rest, _t in plan]) + skipped
    linear = walk.style == "natural"
    staged = []   # [(object, action)]
    keyed = []    # [(node, rest, values)]
    try:
        for _name, node, rest, track in plan:
            owner = node.id_data
            action = next((a for o, a in staged if o == owner), None)
            if action is None:
                action = _staged_action(owner, bpy_data)
                staged.append((owner, action))
            values = key_track(action, rest, track, walk.start_frame, walk.end_frame, linear,
                               node)
            keyed.append((node, rest, values))
    except Exception:
        for _owner, action in staged:
            bpy_data.actions.remove(action)
        raise
    for owner, action in staged:
        _install(owner, action, bpy_data)
    for node, rest, values in keyed:
        remember_rest(node, rest)
        _pose(node, values)
    return sum(len(track.keys) for _n, _o, _r, track in plan), warnings


def check_tracks(scene_rig, walk):
    """The walk's tracks must be the rig's nodes, in order."""
    names = [name for name, _obj, _rest in scene_rig.feet]
    got = [track.name for track in walk.feet]
    problems = []
    if got != names:
        problems.append(f"the walk's feet {got} are not the rig's {names}")
    if walk.body.name != scene_rig.body[0]:
        problems.append(f"the walk's body {walk.body.name} is not the rig's "
                        f"{scene_rig.body[0]}")
    return problems


def check_standing(scene_rig, walk, separation):
    """Every foot whose standing pose (the walk's first key) is more than
    twice the point separation beside where it stands. The engine snaps a
    foot along up to a sample within 1.5 separations of that line, and only
    a foot off the terrain's edge to the nearest sample in 3D, which the
    walk would carry it to."""
    problems = []
    reach = 2.0 * separation
    for (_name, obj, rest), track in zip(scene_rig.feet, walk.feet):
        if not track.keys:
            continue
        here, there = rest.position, tuple(track.keys[0].pos)
        beside = ((here[0] - there[0]) ** 2 + (here[1] - there[1]) ** 2) ** 0.5  # up is Z
        if beside > reach:
            problems.append(f"{obj.name} is not over the terrain: its nearest ground, at "
                            f"({there[0]:.4g}, {there[1]:.4g}, {there[2]:.4g}), is "
                            f"{beside:.4g} beside it; move it over the terrain")
    return problems


def pose_now(obj, rest, key, frame):
    """Put a node (an object or a pose bone) at one key's pose (Snap): set
    it, and key it at `frame` when its channels are animated (else the next
    frame change undoes it)."""
    location, euler = rest.local(key.pos, key.rot)
    obj.rotation_mode = 'XYZ'
    obj.location = location
    obj.rotation_euler = euler
    animation = obj.id_data.animation_data
    if animation is not None and animation.action is not None:
        for path, index in CHANNELS:
            if animation.action.fcurves.find(data_path(obj, path), index=index) is not None:
                obj.keyframe_insert(path, index=index, frame=frame,
                                    **({"group": obj.name} if is_bone(obj) else {}))


def clear(obj):
    """Remove the walk's channels' keys and put the node (an object or a
    pose bone) back at its rest."""
    from mathutils import Matrix
    removed = 0
    animation = obj.id_data.animation_data
    if animation is not None and animation.action is not None:
        for path, index in CHANNELS:
            curve = animation.action.fcurves.find(data_path(obj, path), index=index)
            if curve is not None:
                removed += len(curve.keyframe_points)
                animation.action.fcurves.remove(curve)
    stored = obj.get("footfall_rest")
    if stored is not None and len(stored) == 16:
        values = list(stored)
        world = Matrix([values[r * 4:r * 4 + 4] for r in range(4)])
        if is_bone(obj):
            obj.matrix = obj.id_data.matrix_world.inverted() @ world
        else:
            obj.matrix_world = world
    forget_rest(obj)
    return removed


__all__ = ["check_nodes", "check_tracks", "check_standing", "apply_walk", "keyed_tracks",
           "pose_now", "clear", "data_path", "CHANNELS", "local_values"]
