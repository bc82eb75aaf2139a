"""Run inside Blender (blender -b --python walk_scene.py -- CONFIG.json OUT.json).

Builds the scene CONFIG describes (a grid mesh, the feet's and the body's
empties, other empties and armatures with bones for the upper body's
nodes), registers the add-on from clients/blender, sets the panel's
properties (the upper body's rows too), runs the operators it lists (or
keys a walk file as Generate keys its walk: "apply_walk"), and writes what
it finds as JSON: each object's F-curves (frames, values, interpolation)
and, with "play", their values at every frame of the walk; each mapped
node's F-curves (a bone's in its armature's action), its rest and, with
"play", its world matrix at every frame; the walk the operator kept, the terrain
and rig it used (so the test can make the same walk with the C command), and
where the feet stand while they hold still (their distance to the mesh,
their up axis, their drift)."""

import json
import math
import sys
import time
import traceback
from pathlib import Path

import bpy
import numpy as np
from mathutils.bvhtree import BVHTree

CONFIG_PATH, OUT_PATH = sys.argv[sys.argv.index("--") + 1:][:2]
config = json.load(open(CONFIG_PATH))
sys.path.insert(0, config["addon_dir"])
sys.path.insert(0, config["python_dir"])

import footfall_blender  # noqa: E402
from footfall_blender import mesh_import, scene_rig, scene_terrain  # noqa: E402
from footfall import Walk  # noqa: E402


def grid_mesh(spec):
    n, size = spec["n"], spec["size"]
    xs = np.linspace(-size / 2, size / 2, n + 1)
    x, y = np.meshgrid(xs, xs, indexing="ij")
    if spec["kind"] == "hills":
        z = spec["height"] * np.sin(x * 1.1 + 0.3) * np.cos(y * 0.8)
    else:  # tilted: the plane through the origin facing `normal`
        nx, ny, nz = spec["normal"]
        z = -(nx * x + ny * y) / nz
    vertices = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)
    index = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    faces = np.stack([index[:-1, :-1].ravel(), index[1:, :-1].ravel(), index[1:, 1:].ravel(),
                      index[:-1, 1:].ravel()], axis=1)
    if spec.get("no_faces"):  # loose vertices only: not ground
        faces = np.zeros((0, 4), dtype=int)
    mesh = bpy.data.meshes.new("Ground")
    mesh.from_pydata(vertices.tolist(), [], faces.tolist())
    mesh.update()
    obj = bpy.data.objects.new("Ground", mesh)
    obj.location = spec.get("location", (0, 0, 0))
    obj.rotation_euler = [math.radians(a) for a in spec.get("rotation", (0, 0, 0))]
    obj.scale = spec.get("scale", (1, 1, 1))
    if spec.get("exclude"):  # in a collection excluded from the view layer
        collection = bpy.data.collections.new("Excluded")
        bpy.context.scene.collection.children.link(collection)
        collection.objects.link(obj)
        bpy.context.view_layer.layer_collection.children[collection.name].exclude = True
    else:
        bpy.context.scene.collection.objects.link(obj)
    return obj


def empty(spec):
    obj = bpy.data.objects.new(spec["name"], None)
    obj.empty_display_type = 'SPHERE'
    obj.empty_display_size = 0.05
    obj.location = spec["location"]
    obj.rotation_euler = [math.radians(a) for a in spec.get("rotation", (0, 0, 0))]
    bpy.context.scene.collection.objects.link(obj)
    for axis in spec.get("lock_location", []):
        obj.lock_location["XYZ".index(axis)] = True
    obj.delta_location = spec.get("delta_location", (0, 0, 0))
    obj.delta_rotation_euler = [math.radians(a) for a in spec.get("delta_rotation", (0, 0, 0))]
    obj.hide_viewport = spec.get("hide_viewport", False)
    if "key_at" in spec:  # a key of the artist's, outside the walk
        obj.keyframe_insert("location", frame=spec["key_at"])
    return obj


def armature(spec):
    """An armature object with bones {"name", "head", "tail", "roll",
    "parent"} (in the armature's space), moved and turned as the spec says."""
    data = bpy.data.armatures.new(spec["name"] + "Data")
    obj = bpy.data.objects.new(spec["name"], data)
    bpy.context.scene.collection.objects.link(obj)
    obj.location = spec.get("location", (0, 0, 0))
    obj.rotation_euler = [math.radians(a) for a in spec.get("rotation", (0, 0, 0))]
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode='EDIT')
    for bone in spec["bones"]:
        edit = data.edit_bones.new(bone["name"])
        edit.head, edit.tail = bone["head"], bone["tail"]
        edit.roll = math.radians(bone.get("roll", 0))
    for bone in spec["bones"]:
        if bone.get("parent"):
            data.edit_bones[bone["name"]].parent = data.edit_bones[bone["parent"]]
    bpy.ops.object.mode_set(mode='OBJECT')
    for bone in spec["bones"]:
        pose = obj.pose.bones[bone["name"]]
        pose.location = bone.get("pose_location", (0, 0, 0))
        for axis in bone.get("lock_rotation", []):
            pose.lock_rotation["XYZ".index(axis)] = True
    return obj


def linked_from_library(obj):
    """The object written to a library .blend (with its action) and linked
    back in its place."""
    path = str(Path(OUT_PATH).parent / "library.blend")
    name = obj.name
    bpy.data.libraries.write(path, {obj})
    action = obj.animation_data.action if obj.animation_data else None
    bpy.data.objects.remove(obj)
    if action is not None:
        bpy.data.actions.remove(action)
    with bpy.data.libraries.load(path, link=True) as (source, target):
        target.objects = [name]
    linked = target.objects[0]
    bpy.context.scene.collection.objects.link(linked)
    return linked


def fail_keying_at(call):
    """Make keying raise at its `call`-th node, as Blender refusing a key would."""
    from footfall_blender import keying
    real, calls = keying.local_values, [0]

    def failing(track, rest):
        calls[0] += 1
        if calls[0] == call:
            raise RuntimeError(f"the test's failure at node {call}")
        return real(track, rest)
    keying.local_values = failing


def parent_all(specs, objects):
    """Parent the objects whose spec names a parent, keeping their world
    pose (Ctrl+P's parent inverse), then move the parents to "moved_to": the
    parent inverse is then not the parent's inverse."""
    bpy.context.view_layer.update()
    for spec in specs:
        if spec.get("parent"):
            obj, parent = objects[spec["name"]], objects[spec["parent"]]
            obj.parent = parent
            obj.matrix_parent_inverse = parent.matrix_world.inverted()
    for spec in specs:
        if spec.get("moved_to"):
            objects[spec["name"]].location = spec["moved_to"]


def build():
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj)
    scene = bpy.context.scene
    scene.frame_start = config.get("scene_start", 1)
    scene.render.fps = config.get("fps", 24)
    scene.render.fps_base = config.get("fps_base", 1.0)
    ground = grid_mesh(config["terrain"])
    feet = [empty(spec) for spec in config["feet"]]
    body = empty(config["body"])
    if config.get("link_body"):
        body = linked_from_library(body)
    extra = [empty(spec) for spec in config.get("others", [])]
    extra += [armature(spec) for spec in config.get("armatures", [])]
    specs = config["feet"] + [config["body"]] + config.get("others", [])
    parent_all(specs, {obj.name: obj for obj in feet + [body] + extra})
    for _ in range(config.get("register_cycles", 0)):  # a session that turned it off and on
        footfall_blender.register()
        footfall_blender.unregister()
    footfall_blender.register()
    if config.get("fail_keying_at"):
        fail_keying_at(config["fail_keying_at"])
    settings = scene.footfall
    settings.terrain = ground
    settings.body = body
    for foot in feet:
        item = settings.feet.add()
        item.target = foot
    for key, value in config["settings"].items():
        setattr(settings, key, value)
    for spec in config.get("nodes", []):
        item = settings.nodes.add()
        item.role = spec["role"]
        item.side = spec.get("side", 'LEFT')
        item.foot = spec.get("foot", 1)
        if spec.get("target"):
            item.target = bpy.data.objects[spec["target"]]
        item.bone = spec.get("bone", "")
    bpy.context.view_layer.update()
    return ground, feet, body


def node_targets(settings):
    """{label: object or pose bone} of the upper body's mapped rows."""
    return {scene_rig.label(node): node for node in map(scene_rig.node_target, settings.nodes)
            if node is not None}


def node_world(node):
    if scene_rig.is_bone(node):
        return node.id_data.matrix_world @ node.matrix
    return node.matrix_world


def node_state(node):
    """A mapped node's F-curves (a bone's, in its armature's action, by the
    channel's own path), rotation mode, stored rest and world matrix."""
    prefix = node.path_from_id() + "." if scene_rig.is_bone(node) else ""
    curves = {path[len(prefix):]: keys for path, keys in fcurves(node.id_data).items()
              if path.startswith(prefix) and (prefix or not path.startswith("pose."))}
    return {"fcurves": curves, "rotation_mode": node.rotation_mode,
            "rest": list(node.get("footfall_rest", [])) or None,
            "matrix_world": [list(r) for r in node_world(node)]}


def played_worlds(nodes, first, last):
    """Each node's world matrix at every frame from first to last, as Blender
    evaluates the scene there."""
    scene = bpy.context.scene
    frames = list(range(int(math.ceil(first)), int(math.floor(last)) + 1))
    out = {name: [] for name in nodes}
    for frame in frames:
        scene.frame_set(frame)
        for name, node in nodes.items():
            out[name].append([list(r) for r in node_world(node)])
    return out


def fcurves(obj):
    out = {}
    if obj.animation_data is None or obj.animation_data.action is None:
        return out
    for curve in obj.animation_data.action.fcurves:
        out[f"{curve.data_path}[{curve.array_index}]"] = [
            [p.co[0], p.co[1], p.interpolation] for p in curve.keyframe_points]
    return out


def holds(walk, track):
    """(from, to, step index or -1, key) where the foot's keys hold still:
    each run of identical keys (the planted foot, in either style; a natural
    walk rolls the foot over the heel and the ball around them), and the
    foot's last step that landed by then."""
    intervals = []
    keys = track.keys
    k = 0
    while k + 1 < len(keys):
        m = k
        while m + 1 < len(keys) and keys[m + 1].pos == keys[k].pos \
                and keys[m + 1].rot == keys[k].rot:
            m += 1
        if m > k:
            landed = [i for i, s in enumerate(walk.steps)
                      if s.foot == track.name and s.end_frame <= keys[k].frame + 1e-6]
            intervals.append((keys[k].frame, keys[m].frame, landed[-1] if landed else -1,
                              keys[k]))
        k = m + 1
    return intervals


def measure(walk, ground, nodes):
    """Where each foot stands at frames inside its holds: its position, its
    distance to the mesh, its up axis, and the key's position it holds."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    tree = BVHTree.FromObject(ground, depsgraph)
    scene = bpy.context.scene
    result = {}
    for (_rig_name, obj, _rest), track in zip(nodes[:-1], walk.feet):
        rows = []
        for begin, end, step, key in holds(walk, track):
            samples = []
            frames = sorted(set([begin, end] + [begin + (end - begin) * t / 6 for t in range(7)]))
            for frame in frames:
                scene.frame_set(int(math.floor(frame)), subframe=frame - math.floor(frame))
                world = obj.matrix_world
                position = world.translation.copy()
                nearest = tree.find_nearest(position)
                samples.append({"frame": frame, "position": list(position),
                                "distance": nearest[3],
                                "up": [world[0][2], world[1][2], world[2][2]]})
            rows.append({"from": begin, "to": end, "step": step, "key": list(key.pos),
                         "samples": samples})
        result[obj.name] = rows
    return result


def played(objects, first, last):
    """Each object's F-curves evaluated at every frame from first to last:
    {object: {"location[0]": [value at each frame], ...}}, and the frames."""
    frames = [float(f) for f in range(int(math.ceil(first)), int(math.floor(last)) + 1)]
    out = {}
    for obj in objects:
        curves = obj.animation_data.action.fcurves
        out[obj.name] = {f"{c.data_path}[{c.array_index}]": [c.evaluate(f) for f in frames]
                         for c in curves}
    return {"frames": frames, "curves": out}


def apply_walk_file(path, settings, out):
    """Key a walk file on the scene's rig as Generate keys the walk it makes
    (keying.apply_walk, on the rig Generate would build): a walk made by the
    footfall command, in a style Generate does not ask for."""
    from footfall_blender import keying
    walk = Walk.load(path)
    rig = scene_rig.build_rig(settings)
    problems = keying.check_tracks(rig, walk)
    if problems:
        raise RuntimeError("; ".join(problems))
    out["apply_warnings"] = keying.apply_walk(rig, walk, bpy.data)[1]
    return walk


def export(directory, settings, ground, out):
    """What the test needs to make the same walk with the C command: the
    rig, the terrain mesh as the add-on hands it to footfall terrain import,
    and the same mesh as Blender's own PLY exporter writes it."""
    rig_path = f"{directory}/rig.json"
    open(rig_path, "w").write(scene_rig.build_rig(settings).rig.to_json())
    depsgraph = bpy.context.evaluated_depsgraph_get()
    vertices, triangles = scene_terrain.mesh_arrays(ground, depsgraph)
    mesh_path = f"{directory}/terrain.ply"
    mesh_import.write_ply(mesh_path, vertices, triangles)
    blender_path = f"{directory}/blender.ply"
    for obj in bpy.context.scene.objects:
        obj.select_set(obj == ground)
    bpy.context.view_layer.objects.active = ground
    bpy.ops.export_mesh.ply(filepath=blender_path, use_selection=True, use_mesh_modifiers=True)
    separation = scene_terrain.panel_separation(settings.separation)
    out.update(rig=rig_path, mesh=mesh_path, blender_mesh=blender_path,
               separation=mesh_import.separation_option(separation))


def main():
    out = {"operations": [], "objects": {}}
    ground, feet, body = build()
    settings = bpy.context.scene.footfall
    if config.get("export_dir"):
        export(config["export_dir"], settings, ground, out)
    bpy.ops.ed.undo_push(message="scene built")
    for operation in config["operations"]:
        began = time.monotonic()
        entry = {"operation": operation}
        try:
            # undo=True: push an undo step, as pressing the button does
            entry["result"] = sorted(getattr(bpy.ops.footfall, operation)("EXEC_DEFAULT", True))
        except RuntimeError as error:  # an ERROR report raises here
            entry["result"] = ["CANCELLED"]
            entry["error"] = str(error)
        entry["seconds"] = time.monotonic() - began
        out["operations"].append(entry)
    if config.get("undo_after"):
        bpy.ops.ed.undo()
    settings = bpy.context.scene.footfall
    applied = apply_walk_file(config["apply_walk"], settings, out) if config.get("apply_walk") \
        else None
    objects = [item.target for item in settings.feet] + [settings.body]
    for obj in objects:
        out["objects"][obj.name] = {"fcurves": fcurves(obj),
                                    "rotation_mode": obj.rotation_mode,
                                    "rest": list(obj.get("footfall_rest", [])) or None,
                                    "matrix_world": [list(r) for r in obj.matrix_world]}
    text = bpy.data.texts.get("Footfall walk.json")
    out["walk"] = text.as_string() if text else None
    if applied is not None:
        out["walk"] = applied.to_json()
    nodes = node_targets(settings)
    out["nodes"] = {name: node_state(node) for name, node in nodes.items()}
    out["last_result"] = settings.last_result
    out["frame_range"] = [bpy.context.scene.frame_start, bpy.context.scene.frame_end]
    out["actions"] = sorted(action.name for action in bpy.data.actions)
    last = scene_terrain.last_terrain()
    out["sampled"] = last and {"sampler": last[1], "samples": len(last[0]), "id": last[0].id}
    walk = Walk.from_json(out["walk"]) if out["walk"] else None
    if walk and config.get("play"):
        out["played"] = played(objects, walk.start_frame, walk.end_frame)
        if nodes:
            out["played_nodes"] = played_worlds(nodes, walk.start_frame, walk.end_frame)
    if walk and config.get("measure", True):
        nodes = scene_rig.build_rig(settings).nodes()
        out["planted"] = measure(walk, bpy.data.objects["Ground"], nodes)
    json.dump(out, open(OUT_PATH, "w"), indent=1)


try:
    main()
except Exception:
    traceback.print_exc()
    sys.exit(1)
