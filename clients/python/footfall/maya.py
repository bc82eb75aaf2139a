"""footfall.maya: walks applied in Maya through maya.cmds, and rigs and
terrains taken from a Maya scene.

``apply_walk`` does through maya.cmds what the MEL output of ``footfall walk
--format mel`` does (docs/output-formats.md), in the same order:

1. every node is checked before anything is keyed: it exists, its name
   matches one node, and its six channels (translateX/Y/Z, rotateX/Y/Z)
   exist and are unlocked. All the problems are collected and raised in one
   ``FootfallError`` (code ``bad_input``) naming each: nothing is keyed.
   The upper body's nodes (a natural walk's pelvis, chest, head, arms, knee
   pole targets, ...: ``walk.nodes``) are keyed like the feet and the body
   on the transform or joint of their name (or as ``nodes`` maps them); one
   the scene does not have (and ``nodes`` does not name), or that ``nodes``
   maps to None, is skipped with a warning, where the MEL output would
   refuse the walk;
2. warnings about the scene: a node whose rotate order is not xyz, a scene
   time unit other than the walk's rate;
3. one undo chunk ("Footfall walk"), inside which the current units are set
   to metres and degrees (Maya reads every numeric argument in the current
   units), the keys are set, and the units restored, whatever happens;
4. the keys' tangents, as the MEL sets them for the walk's style:
   - a natural walk (``walk.style == "natural"``): every key linear in and
     out. Its keys are what linear playback needs to stay within the walk's
     key_tolerance of the engine's path (each swing sampled every frame and
     reduced), so Maya plays that path; a spline through them would bend
     the designed swing into another curve, dipping and bulging between
     keys the engine never checked against the ground;
   - a thesis walk: spline keys (Maya's curve through its lift, mid and
     land keys, as before), with linear tangents on the facing sides of
     every planted hold (two identical keys), set after all the keys exist;
5. the walk's own warnings, through ``cmds.warning``.

Should Maya fail part-way through the keys (a command raising), the units
are restored, the chunk is closed and undone, so no walk is left half
keyed, and a ``FootfallError`` with code ``maya_error`` says where it
failed.

Every function takes ``cmds`` (the maya.cmds module, or anything with its
functions and signatures, as the tests' stand-in); ``None`` imports
maya.cmds, which exists only inside Maya.
"""

from contextlib import contextmanager

from .errors import FootfallError
from .number import f32, format_number

__all__ = ["apply_walk", "snap_to_terrain", "check_nodes", "rig_from_scene",
           "terrain_from_meshes", "mesh_arrays", "time_unit", "ApplyResult", "CHANNELS"]

CHANNELS = ("translateX", "translateY", "translateZ", "rotateX", "rotateY", "rotateZ")
_NAMED_RATES = {15: "game", 24: "film", 25: "pal", 30: "ntsc", 48: "show", 50: "palf",
                60: "ntscf"}


def _maya(cmds):
    if cmds is None:
        import maya.cmds as cmds  # only inside Maya
    return cmds


def time_unit(fps):
    """Maya's name for a time unit of `fps` frames a second, as the MEL output
    names it: film, pal, ntsc, ... or the "<N>fps" form for the others."""
    if fps in _NAMED_RATES:
        return _NAMED_RATES[fps]
    return format_number(fps) + "fps"


class ApplyResult:
    """What apply_walk did: ``keys`` (keys set, each on six channels),
    ``nodes`` (the scene's node names, the feet, the body, then the upper
    body's nodes keyed), ``skipped`` (the rig names of the upper body's
    nodes not keyed), ``first`` and ``last`` frames, and every ``warning``
    it gave."""

    def __init__(self, keys, nodes, first, last, warnings, skipped=()):
        self.keys, self.nodes, self.first, self.last = keys, nodes, first, last
        self.warnings = warnings
        self.skipped = list(skipped)

    def __repr__(self):
        return (f"<Footfall: keyed {self.keys} keys on {len(self.nodes)} nodes, frames "
                f"{format_number(self.first)} to {format_number(self.last)}, "
                f"{len(self.warnings)} warnings>")


def _node_name(name, namespace, nodes):
    if nodes and name in nodes:
        return nodes[name]
    namespace = (namespace or "").rstrip(":")
    return f"{namespace}:{name}" if namespace else name


def _scene_nodes(walk, namespace, nodes, cmds):
    """[(scene node, track)]: the feet in the rig's order, the body, then
    the upper body's nodes the scene has (or `nodes` maps); and a warning
    for each of those skipped, with its rig name."""
    scene = [(_node_name(track.name, namespace, nodes), track)
             for track in list(walk.feet) + [walk.body]]
    skipped = []
    for track in walk.nodes or ():
        if nodes and track.name in nodes:
            if nodes[track.name] is None:
                skipped.append((track.name, f"Footfall: the walk's {track.role} {track.name} "
                                            f"is mapped to no node: its keys were skipped"))
            else:
                scene.append((nodes[track.name], track))  # checked: a typo is refused
            continue
        node = _node_name(track.name, namespace, None)
        if cmds.objExists(node):
            scene.append((node, track))
        else:
            skipped.append((track.name, f"Footfall: the walk's {track.role} {track.name} has no "
                                        f"node in the scene ({node} does not exist; map it "
                                        f"with nodes={{{track.name!r}: ...}}): its keys were "
                                        f"skipped"))
    return scene, skipped


def check_nodes(names, cmds=None):
    """Every problem that keeps the nodes from taking keys, as the MEL
    script words them: "NODE does not exist", "NODE names more than one
    node", "NODE.ATTR does not exist", "NODE.ATTR is locked"."""
    cmds = _maya(cmds)
    problems = []
    for node in dict.fromkeys(names):
        if not cmds.objExists(node):
            problems.append(f"{node} does not exist")
            continue
        if len(cmds.ls(node) or []) > 1:
            problems.append(f"{node} names more than one node")
            continue
        for attribute in CHANNELS:
            plug = f"{node}.{attribute}"
            if not cmds.attributeQuery(attribute, node=node, exists=True):
                problems.append(f"{plug} does not exist")
            elif cmds.getAttr(plug, lock=True):
                problems.append(f"{plug} is locked")
    return problems


def _refuse(problems):
    raise FootfallError("bad_input", "Footfall: nothing was keyed:"
                        + "".join(f"\n  {p}" for p in problems))


def _scene_warnings(cmds, names, fps):
    warnings = []
    for node in dict.fromkeys(names):
        if cmds.attributeQuery("rotateOrder", node=node, exists=True):
            if cmds.getAttr(f"{node}.rotateOrder") != 0:
                warnings.append(f"Footfall: {node} has a rotate order other than xyz; the "
                                f"walk's rotations are Euler XYZ")
    unit = time_unit(fps)
    scene_unit = cmds.currentUnit(query=True, time=True)
    if scene_unit != unit:
        warnings.append(f"Footfall: the walk is keyed at {format_number(fps)} fps ({unit}) but "
                        f"the scene's time unit is {scene_unit}; key times are frames")
    return warnings


@contextmanager
def _undo_chunk(cmds, name):
    cmds.undoInfo(openChunk=True, chunkName=name)
    try:
        yield
    finally:
        cmds.undoInfo(closeChunk=True)


@contextmanager
def metres_and_degrees(cmds=None):
    """Maya's current units set to metres and degrees inside the block and
    restored after it, even when it raises."""
    cmds = _maya(cmds)
    linear = cmds.currentUnit(query=True, linear=True)
    angle = cmds.currentUnit(query=True, angle=True)
    try:
        cmds.currentUnit(linear="m")
        cmds.currentUnit(angle="deg")
        yield
    finally:
        cmds.currentUnit(linear=linear)
        cmds.currentUnit(angle=angle)


def _values(key):
    return tuple(key.pos) + tuple(key.rot)


def _same_pose(a, b):
    """Two keys with the same pose as written (float32): a planted hold."""
    return all(f32(x) == f32(y) for x, y in zip(_values(a), _values(b)))


def _key_node(cmds, node, track, linear):
    """Key one node's track: every key linear in and out when `linear` (a
    natural walk: its holds are flat with it), else spline keys with the
    planted holds' facing sides made linear."""
    tangent = "linear" if linear else "spline"
    for key in track.keys:
        for attribute, value in zip(CHANNELS, _values(key)):
            cmds.setKeyframe(node, time=key.frame, attribute=attribute, value=value,
                             inTangentType=tangent, outTangentType=tangent)
    if linear:
        return
    # Tangents after every key exists, so Maya computes them from their final
    # neighbours; unlocked so that editing the spline side later does not
    # tilt the flat one.
    for a, b in zip(track.keys, track.keys[1:]):
        if _same_pose(a, b):
            cmds.keyTangent(node, edit=True, time=(a.frame, a.frame), attribute=list(CHANNELS),
                            lock=False, outTangentType="linear")
            cmds.keyTangent(node, edit=True, time=(b.frame, b.frame), attribute=list(CHANNELS),
                            lock=False, inTangentType="linear")


@contextmanager
def _all_or_nothing(cmds, chunk):
    """One undo chunk in metres and degrees; a failure inside undoes it."""
    where = {"at": "the start"}
    try:
        with _undo_chunk(cmds, chunk), metres_and_degrees(cmds):
            yield where
    except FootfallError:
        raise
    except Exception as error:
        undone = ("; undo is off in this Maya, so what was set before it stays: "
                  "delete those keys by hand")
        try:
            if cmds.undoInfo(query=True, state=True):
                cmds.undo()
                undone = "; what was set before was undone"
        except Exception as undo_error:  # Maya could not undo: say so
            undone = f"; undoing it failed too ({undo_error})"
        raise FootfallError("maya_error", f"Footfall: Maya failed at {where['at']}: "
                                          f"{error}{undone}") from error


def _checked_scene(walk, cmds, namespace, nodes):
    """The (node, track) pairs a walk moves, their node names and the
    upper body's nodes skipped ([(rig name, warning)]), once every node and
    channel has been checked; FootfallError naming each problem otherwise
    (nothing changed)."""
    scene, skipped = _scene_nodes(walk, namespace, nodes, cmds)
    names = [node for node, _track in scene]
    problems = check_nodes(names, cmds)
    if problems:
        _refuse(problems)
    return scene, names, skipped


def apply_walk(walk, cmds=None, namespace="", nodes=None):
    """Key `walk` (a footfall.Walk) on the scene's nodes, as the MEL output
    would. Node names are the walk's, in `namespace` when given ("dog01" or
    "dog01:"), or as `nodes` maps them ({rig name: scene node}; a transform
    or a joint). The upper body's nodes the scene lacks, or that `nodes`
    maps to None, are skipped with a warning (step 1 above). A natural
    walk's keys are linear, a thesis walk's spline with flat holds (step 4
    above), all in one undo chunk.

    Returns an ApplyResult. Raises FootfallError: ``bad_input`` naming every
    missing node, ambiguous name, missing or locked channel (nothing keyed);
    ``maya_error`` when a Maya command fails part-way (the keys set before
    are undone)."""
    cmds = _maya(cmds)
    scene, names, skipped = _checked_scene(walk, cmds, namespace, nodes)
    warnings = [text for _name, text in skipped] + _scene_warnings(cmds, names, walk.fps)
    for text in warnings:
        cmds.warning(text)
    keys = 0
    linear = walk.style == "natural"
    with _all_or_nothing(cmds, "Footfall walk") as where:
        for node, track in scene:
            if track.keys:
                where["at"] = node
                _key_node(cmds, node, track, linear)
                keys += len(track.keys)
    for text in walk.warnings:
        cmds.warning(text)
    return ApplyResult(keys, names, walk.start_frame, walk.end_frame,
                       warnings + list(walk.warnings), [name for name, _text in skipped])


def snap_to_terrain(walk, cmds=None, namespace="", nodes=None):
    """Put every node at its track's first key (the standing pose snapped to
    the terrain: a walk of 0 steps), without keying, with the same checks,
    undo chunk and units as apply_walk (the upper body's nodes the scene
    lacks skipped, with a warning). Returns the scene's node names."""
    cmds = _maya(cmds)
    scene, names, skipped = _checked_scene(walk, cmds, namespace, nodes)
    for _name, text in skipped:
        cmds.warning(text)
    with _all_or_nothing(cmds, "Footfall snap") as where:
        for node, track in scene:
            if track.keys:
                where["at"] = node
                for attribute, value in zip(CHANNELS, _values(track.keys[0])):
                    cmds.setAttr(f"{node}.{attribute}", value)
    return names


# -- from the scene ---------------------------------------------------------------


_AXES = {"+X": (1, 0, 0), "-X": (-1, 0, 0), "+Y": (0, 1, 0), "-Y": (0, -1, 0),
         "+Z": (0, 0, 1), "-Z": (0, 0, -1)}


def _short(node, namespace):
    namespace = (namespace or "").rstrip(":")
    if namespace and node.startswith(namespace + ":"):
        return node[len(namespace) + 1:]
    return node


def scene_up(cmds=None):
    """The scene's up axis as a vector: (0, 1, 0) or (0, 0, 1)."""
    cmds = _maya(cmds)
    return (0.0, 0.0, 1.0) if cmds.upAxis(query=True, axis=True) == "z" else (0.0, 1.0, 0.0)


def rig_from_scene(feet, body, step_length, cmds=None, groups=None, gait=None,
                   forward_axis=None, up=None, namespace="", name=None, pelvis=None,
                   chest=None, head=None, shoulders=None, tail=None, arms=(), knees=None,
                   **fields):
    """A footfall.Rig from the scene: the feet (IK handles or foot controls)
    and the body, at their world-space pivots in metres, whatever the scene's
    units; and the upper body's nodes the rig declares for a natural walk to
    key, each a scene node (a transform or a joint) whose world pivot is its
    rest: `pelvis`, `chest`, `head`, `shoulders`, `tail` (a node's name),
    `arms` ([(node, "left" or "right")], or {node: side}) and `knees` (each
    foot's pole target: a list beside `feet`, None for a foot without, or
    {foot node: pole node}). Any of them may instead be a footfall.RigNode
    (a node at the engine's default place: one the scene lacks).

    groups: each foot's gait group (default: each foot its own, "G1", "G2",
    ... stepping in list order). up: default the scene's up axis.
    forward_axis: which of the body's local axes it faces ("+Z", Maya's
    default for Y-up scenes, or "-Y" for Z-up ones, when not given), made
    perpendicular to up. Node names lose `namespace`, so that apply_walk(...,
    namespace=...) finds them again. Other rig fields (step_height,
    body_mode, max_angle, ...) pass through to Rig. Raises FootfallError."""
    import numpy as np
    from .rig import Rig, RigBody, RigFoot, RigNode
    cmds = _maya(cmds)
    feet = list(feet)
    if not feet:
        raise FootfallError("bad_input", "rig_from_scene: no feet given")
    upper = {role: value for role, value in (("pelvis", pelvis), ("chest", chest),
                                              ("head", head), ("shoulders", shoulders),
                                              ("tail", tail)) if value is not None}
    arms = list(arms.items()) if isinstance(arms, dict) else list(arms or ())
    if isinstance(knees, dict):
        knees = [knees.get(node) for node in feet]
    knees = list(knees) if knees is not None else [None] * len(feet)
    if len(knees) != len(feet):
        raise FootfallError("bad_input", f"rig_from_scene: knees: {len(knees)} for "
                                         f"{len(feet)} feet")
    scene_nodes = [v for v in upper.values() if isinstance(v, str)]
    scene_nodes += [a[0] for a in arms if isinstance(a, (tuple, list))]
    scene_nodes += [k for k in knees if isinstance(k, str)]
    problems = [f"{node} does not exist" for node in feet + [body] + scene_nodes
                if not cmds.objExists(node)]
    if problems:
        raise FootfallError("bad_input", "rig_from_scene: " + "; ".join(problems))
    up = np.asarray(up if up is not None else scene_up(cmds), dtype=np.float64)
    if forward_axis is None:
        forward_axis = "-Y" if up[2] > up[1] else "+Z"
    if forward_axis not in _AXES:
        raise FootfallError("bad_input", f"forward_axis: {forward_axis!r} is not one of "
                                         f"{', '.join(_AXES)}")
    with metres_and_degrees(cmds):
        pivots = [cmds.xform(node, query=True, worldSpace=True, rotatePivot=True)
                  for node in feet + [body]]
        rests = {node: tuple(cmds.xform(node, query=True, worldSpace=True, rotatePivot=True))
                 for node in scene_nodes}
        matrix = cmds.xform(body, query=True, worldSpace=True, matrix=True)
    # Maya's matrices are row-major with row vectors: rows 0-2 are the local
    # axes in world space.
    axes = np.asarray(matrix, dtype=np.float64).reshape(4, 4)[:3, :3]
    forward = np.asarray(_AXES[forward_axis], dtype=np.float64) @ axes
    unit_up = up / np.linalg.norm(up)
    forward = forward - unit_up * (forward @ unit_up)
    if np.linalg.norm(forward) < 1e-6:
        raise FootfallError("bad_input", f"rig_from_scene: {body}'s {forward_axis} axis points "
                                         f"along up; give another forward_axis")
    if groups is None:
        groups = [f"G{i + 1}" for i in range(len(feet))]

    def node(value, knee=False, side=None):
        if not isinstance(value, str):
            return value  # a RigNode or a dict of its fields: as it is
        short = _short(value, namespace)
        if knee:
            return RigNode(short)
        return RigNode(short, rests[value], side)
    for role, value in upper.items():
        fields[role] = node(value)
    if arms:
        fields["arms"] = [node(arm[0], side=arm[1]) if isinstance(arm, (tuple, list)) else arm
                          for arm in arms]
    return Rig(name=name or _short(body, namespace).split("|")[-1].split(":")[-1],
               body=RigBody(_short(body, namespace), tuple(pivots[-1])),
               forward=tuple(float(v) for v in forward), up=tuple(float(v) for v in up),
               feet=[RigFoot(_short(foot, namespace), tuple(p), g,
                             knee=None if k is None else node(k, knee=True))
                     for foot, p, g, k in zip(feet, pivots[:-1], groups, knees)],
               gait=gait, step_length=step_length, **fields)


def _faces(info, mesh):
    """Vertex indices of each face, from polyInfo's faceToVertex lines
    ("FACE      0:      0      1     12     11 ")."""
    faces = []
    for line in info or []:
        head, _, rest = line.partition(":")
        if not head.strip().startswith("FACE") or not rest.strip():
            raise FootfallError("bad_input", f"{mesh}: polyInfo gave {line!r}, not a face")
        faces.append([int(v) for v in rest.split()])
    return faces


def mesh_arrays(meshes, cmds=None):
    """World-space vertices (metres) and triangles of polygon meshes (names
    of transforms or shapes), fan-triangulated, all meshes in one array."""
    import numpy as np
    from .sampling import triangulate_polygons
    cmds = _maya(cmds)
    all_vertices, all_triangles, offset = [], [], 0
    with metres_and_degrees(cmds):
        for mesh in meshes:
            if not cmds.objExists(mesh):
                raise FootfallError("bad_input", f"{mesh} does not exist")
            try:
                flat = cmds.xform(f"{mesh}.vtx[*]", query=True, worldSpace=True,
                                  translation=True)
                info = cmds.polyInfo(mesh, faceToVertex=True)
            except Exception as error:  # Maya's RuntimeError: not a mesh, no vertices
                raise FootfallError("bad_input", f"{mesh} is not a polygon mesh with vertices "
                                                 f"(Maya: {str(error).strip()})") from None
            vertices = np.asarray(flat or [], dtype=np.float64).reshape(-1, 3)
            triangles = triangulate_polygons(_faces(info, mesh))
            if len(triangles) == 0:
                raise FootfallError("bad_input", f"{mesh} has no faces (points and edges are "
                                                 f"not ground)")
            if triangles.max() >= len(vertices):
                raise FootfallError("bad_input", f"{mesh}: polyInfo names vertex "
                                                 f"{int(triangles.max())} of "
                                                 f"{len(vertices)}")
            all_vertices.append(vertices)
            all_triangles.append(triangles + offset)
            offset += len(vertices)
    if not all_vertices:
        raise FootfallError("bad_input", "no meshes given")
    return np.concatenate(all_vertices), np.concatenate(all_triangles)


def terrain_from_meshes(meshes, separation, cmds=None, up=None, **options):
    """A footfall.Terrain sampled from polygon meshes at `separation` metres
    (footfall.sampling; `up` default the scene's up axis)."""
    from .sampling import terrain_from_mesh
    cmds = _maya(cmds)
    vertices, triangles = mesh_arrays(meshes, cmds)
    return terrain_from_mesh(vertices, triangles, separation,
                             up=up if up is not None else scene_up(cmds), **options)
