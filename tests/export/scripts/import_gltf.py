"""Run by tests/export inside Blender 3.4 (headless):

    blender -b --factory-startup --python-exit-code 1 --python import_gltf.py -- CONFIG OUT

CONFIG is JSON: {"files": [{"path", "fps", "names", "frames"}, ...]}. Each
file is imported by Blender's own glTF importer into an empty scene whose
frame rate is the walk's (the importer turns seconds into frames at the
scene's rate), then at every frame asked (fractions as subframes) the named
objects' world matrices are read from the evaluated depsgraph. OUT gets, per
file: the objects (name -> type), and per frame the named objects' world
translation and 3x3 rotation, and each mesh's vertex coordinates. Nothing of
Footfall runs here: the numbers are Blender's reading of the files.
"""

import json
import math
import sys

import bpy
import numpy

# Blender 3.4's glTF add-on still says np.bool, which NumPy 1.24 removed
# (Debian's NumPy is newer than the Blender it ships): without this alias,
# importing any mesh fails inside the add-on.
if not hasattr(numpy, "bool"):
    numpy.bool = numpy.bool_


def import_one(item):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.fps = int(item["fps"])
    scene.render.fps_base = item["fps"] / int(item["fps"])
    result = bpy.ops.import_scene.gltf(filepath=item["path"])
    record = {"result": sorted(result), "objects": {}, "frames": {}, "meshes": {}}
    for obj in scene.objects:
        record["objects"][obj.name] = obj.type
        if obj.type == "MESH":
            mesh = obj.data
            record["meshes"][obj.name] = [list(obj.matrix_world @ v.co) for v in mesh.vertices]
    for frame in item["frames"]:
        whole = math.floor(frame)
        scene.frame_set(int(whole), subframe=frame - whole)
        graph = bpy.context.evaluated_depsgraph_get()
        poses = {}
        for name in item["names"]:
            obj = scene.objects.get(name)
            if obj is None:
                continue
            matrix = obj.evaluated_get(graph).matrix_world
            poses[name] = {"pos": list(matrix.translation),
                           "rot": [list(row) for row in matrix.to_3x3()]}
        record["frames"][repr(frame)] = poses
    return record


def main():
    argv = sys.argv[sys.argv.index("--") + 1:]
    config = json.loads(open(argv[0]).read())
    results = {item["path"]: import_one(item) for item in config["files"]}
    with open(argv[1], "w") as out:
        json.dump(results, out)


main()
