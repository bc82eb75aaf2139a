"""A Footfall rig built from the scene: the feet's and the body's rest
positions in world space, Blender's Z up, the body's facing as forward, and
the upper body's nodes the panel lists (each an object, a pose bone of an
armature, or nothing: declared at the engine's default place, not keyed).

No axis conversion: the engine takes any up, so the rig says up (0, 0, 1) and
the walk comes back in Blender's own coordinates.

Blender names ("Foot.L", "Empty.001") are not all valid rig names (letters,
digits, _, : and |; docs/rig-format.md), so each node gets a rig name made
from its object's name, and the walk's tracks are matched back to objects by
that name.
"""

import re

import numpy as np

from .transforms import NodeRest, euler_xyz_matrix

UP = (0.0, 0.0, 1.0)
AXES = {'NEG_Y': (0.0, -1.0, 0.0), 'POS_Y': (0.0, 1.0, 0.0),
        'POS_X': (1.0, 0.0, 0.0), 'NEG_X': (-1.0, 0.0, 0.0)}
REST_KEY = "footfall_rest"


class SetupError(Exception):
    """The scene cannot make a rig; the message names what to fix."""


def rig_name(text, taken):
    """A valid rig name made from an object's name, unique among `taken`."""
    name = re.sub(r"[^A-Za-z0-9_:|]", "_", text) or "node"
    if name[0].isdigit():
        name = "n" + name
    name = name[:63]
    unique, n = name, 2
    while unique in taken:
        suffix = f"_{n}"
        unique, n = name[:63 - len(suffix)] + suffix, n + 1
    taken.add(unique)
    return unique


def _matrix(m):
    return np.array([[m[r][c] for c in range(4)] for r in range(4)], dtype=np.float64)


def is_bone(node):
    """Whether a keyed node is a pose bone (its ID is the armature object),
    not an object."""
    return getattr(node, "id_data", node) is not node


def label(node):
    """How messages name a keyed node: the object's name, or the armature's
    and the bone's."""
    return f"{node.id_data.name} bone {node.name}" if is_bone(node) else node.name


def node_rest(obj):
    """The node's rest: its world matrix when it was first walked (kept in
    the object's, or the pose bone's, "footfall_rest" property, so walking
    again starts from the same pose), else its world matrix now; and the
    matrix its local transform lives in (matrix_world = that .
    matrix_basis). A pose bone's world matrix is its armature's times its
    pose matrix (the armature's space), its basis its location, rotation
    and scale channels: the parent matrix is then its parent bone's pose
    and its rest offset, in the world."""
    if is_bone(obj):
        world = _matrix(obj.id_data.matrix_world) @ _matrix(obj.matrix)
        basis = _matrix(obj.matrix_basis)
        parent = world @ np.linalg.inv(basis)
        stored = obj.get(REST_KEY)
        if stored is not None and len(stored) == 16:
            world = np.array(list(stored), dtype=np.float64).reshape(4, 4)
        return NodeRest(world, parent)
    world = _matrix(obj.matrix_world)
    basis = _matrix(obj.matrix_basis)
    parent = world @ np.linalg.inv(basis)
    stored = obj.get(REST_KEY)
    if stored is not None and len(stored) == 16:
        world = np.array(list(stored), dtype=np.float64).reshape(4, 4)
    # The keys go on rotation_euler in mode XYZ, under which Blender applies
    # delta_rotation_euler (not the quaternion's delta).
    return NodeRest(world, parent, tuple(obj.delta_location),
                    euler_xyz_matrix(tuple(obj.delta_rotation_euler)))


def remember_rest(obj, rest):
    if obj.get(REST_KEY) is None:
        obj[REST_KEY] = [float(v) for v in rest.world.reshape(-1)]


def forget_rest(obj):
    if REST_KEY in obj:
        del obj[REST_KEY]


def feet_groups(settings):
    """The gait group of each foot, in list order."""
    count = len(settings.feet)
    if settings.gait == 'EACH':
        return [f"G{i + 1}" for i in range(count)]
    if settings.gait == 'PAIRS':
        return [f"P{i // 2 + 1}" for i in range(count)]
    groups = []
    for i, item in enumerate(settings.feet):
        group = item.group.strip()
        if not re.fullmatch(r"[A-Za-z_:|][A-Za-z0-9_:|]{0,62}", group):
            raise SetupError(f"foot {i + 1} ({item.target.name if item.target else 'empty'}): "
                             f"custom gait group {group!r} is not a valid name (letters, "
                             f"digits, _, not starting with a digit)")
        groups.append(group)
    return groups


#: Each role's name in rig and walk files (footfall.rig.NODE_ROLES).
ROLE_NAMES = {'PELVIS': "pelvis", 'CHEST': "chest", 'HEAD': "head", 'SHOULDERS': "shoulders",
              'TAIL': "tail", 'ARM': "arm", 'KNEE': "knee"}
_SINGLE = ('PELVIS', 'CHEST', 'HEAD', 'SHOULDERS', 'TAIL')
MAX_ARMS = 8


def node_role(item):
    """How the panel and messages name an upper-body row: "pelvis", "arm
    (left)", "knee of foot 2"."""
    if item.role == 'ARM':
        return f"arm ({item.side.lower()})"
    if item.role == 'KNEE':
        return f"knee of foot {item.foot}"
    return ROLE_NAMES[item.role]


def node_target(item):
    """The object or pose bone an upper-body row's keys go to, or None (no
    object chosen, or a bone its armature lacks: check_objects says so)."""
    if item.target is None:
        return None
    if not item.bone:
        return item.target
    if item.target.type != 'ARMATURE' or item.target.pose is None:
        return None
    return item.target.pose.bones.get(item.bone)


class UpperNode:
    """One of the rig's upper-body nodes: its rig name and role (a
    footfall.rig.DeclaredNode), what it keys (an object, a pose bone, or
    None: skipped) and its rest, and how messages name it."""

    def __init__(self, name, declared, node, rest, role):
        self.name, self.declared, self.node, self.rest, self.role = \
            name, declared, node, rest, role

    def describe(self):
        return f"the {self.role} ({self.name})"


class SceneRig:
    """The rig and, for each of its nodes, the object (or pose bone) and its
    rest."""

    def __init__(self, rig, feet, body, upper=()):
        self.rig = rig
        self.feet = feet     # [(rig name, object, NodeRest)] in rig order
        self.body = body     # (rig name, object, NodeRest)
        self.upper = list(upper)  # [UpperNode] in the rig's node order

    def nodes(self):
        """The feet and the body: the nodes every walk keys."""
        return self.feet + [self.body]

    def keyed(self):
        """Every node with something to key: the feet, the body, and the
        upper body's mapped nodes, as (rig name, object or pose bone, rest)."""
        return self.nodes() + [(u.name, u.node, u.rest) for u in self.upper
                               if u.node is not None]


def check_objects(settings):
    """Every problem with the chosen objects, as sentences."""
    problems = []
    if settings.terrain is None:
        problems.append("no terrain mesh is chosen")
    if settings.body is None:
        problems.append("no body object is chosen")
    if len(settings.feet) == 0:
        problems.append("no feet are listed (select the feet's objects and press Add selected)")
    seen = {}
    for i, item in enumerate(settings.feet):
        if item.target is None:
            problems.append(f"foot {i + 1} has no object")
            continue
        if item.target.name in seen:
            problems.append(f"{item.target.name} is listed as foot {seen[item.target.name]} "
                            f"and foot {i + 1}")
        seen.setdefault(item.target.name, i + 1)
        if item.target == settings.body:
            problems.append(f"{item.target.name} is both a foot and the body")
        if item.target == settings.terrain:
            problems.append(f"{item.target.name} is both a foot and the terrain")
    if settings.body is not None and settings.body == settings.terrain:
        problems.append(f"{settings.body.name} is both the body and the terrain")
    return problems + _check_upper(settings)


def _check_upper(settings):
    """The upper body's rows: one of each single role, at most 8 arms, a
    knee's foot in the list and one knee a foot; a bone its armature has;
    no object or bone keyed twice, nor the terrain."""
    problems = []
    roles, knees, targets, arms = {}, {}, {}, 0
    feet = [item.target for item in settings.feet]
    for i, item in enumerate(settings.nodes):
        number, role = i + 1, node_role(item)
        if item.role in _SINGLE:
            if item.role in roles:
                problems.append(f"the {role} is listed twice (nodes {roles[item.role]} and "
                                f"{number})")
            roles.setdefault(item.role, number)
        elif item.role == 'ARM':
            arms += 1
        elif not 1 <= item.foot <= len(settings.feet):
            problems.append(f"node {number} ({role}): there is no foot {item.foot}")
        elif item.foot in knees:
            problems.append(f"foot {item.foot} has two knee targets (nodes {knees[item.foot]} "
                            f"and {number})")
        else:
            knees[item.foot] = number
        if item.target is None:
            continue
        if item.bone and item.target.type != 'ARMATURE':
            problems.append(f"node {number} ({role}): {item.target.name} is not an armature, "
                            f"so it has no bone {item.bone!r}")
            continue
        node = node_target(item)
        if node is None:
            problems.append(f"node {number} ({role}): {item.target.name} has no bone "
                            f"{item.bone!r}")
            continue
        key = label(node)
        if key in targets:
            problems.append(f"{key} is listed as node {targets[key]} and node {number}")
        targets.setdefault(key, number)
        if is_bone(node):
            continue
        if node == settings.terrain:
            problems.append(f"{node.name} is both a node ({role}) and the terrain")
        if node == settings.body:
            problems.append(f"{node.name} is both a node ({role}) and the body")
        if node in feet:
            problems.append(f"{node.name} is both a node ({role}) and a foot")
    if arms > MAX_ARMS:
        problems.append(f"{arms} arms are listed, more than the {MAX_ARMS} a rig may have")
    return problems


def _walked(settings):
    """Everything the walk moves: the feet's and the body's objects, and the
    upper body's objects and pose bones."""
    objects = [item.target for item in settings.feet if item.target is not None]
    if settings.body is not None:
        objects.append(settings.body)
    for item in settings.nodes:
        node = node_target(item)
        if node is not None:
            objects.append(node)
    return objects


def _ancestors(node):
    """What moves a node: an object's parent (or the bone it is parented
    to), a pose bone's parent bones then its armature, and theirs, nearest
    first."""
    for _ in range(10000):  # a parent chain is finite; bound it all the same
        if is_bone(node):
            node = node.parent if node.parent is not None else node.id_data
        elif node.parent is None:
            return
        elif node.parent_type == 'BONE' and node.parent_bone and node.parent.pose is not None \
                and node.parent.pose.bones.get(node.parent_bone) is not None:
            node = node.parent.pose.bones[node.parent_bone]
        else:
            node = node.parent
        yield node


def check_scene(settings, depsgraph):
    """Every way the chosen objects' place in the scene keeps the walk from
    landing where it says, as sentences: an object Blender does not
    evaluate (its world matrix is stale), a walked node moved by another
    walked node (a foot parented to the body would move twice)."""
    problems = []
    chosen = ([settings.terrain] if settings.terrain is not None else []) + \
        [node.id_data for node in _walked(settings)]
    for obj in dict.fromkeys(chosen):
        if not obj.evaluated_get(depsgraph).is_evaluated:
            problems.append(f"{obj.name} is not in the view layer (its collection is "
                            f"excluded, or it is disabled in viewports): Blender does not "
                            f"evaluate it, so where it stands is unknown")
    walked = _walked(settings)
    for obj in walked:
        for ancestor in _ancestors(obj):
            if ancestor in walked:
                fix = ("map a bone that is not its child, or an empty" if is_bone(obj)
                       else "clear its parent with Keep Transform")
                problems.append(f"{label(obj)} is a child of {label(ancestor)}, which the "
                                f"walk also moves: its keys would move it twice ({fix})")
                break
        for constraint in obj.constraints:
            target = getattr(constraint, "target", None)
            subtarget = getattr(constraint, "subtarget", "")
            if target is not None and subtarget and target.type == 'ARMATURE' \
                    and target.pose is not None and target.pose.bones.get(subtarget):
                target = target.pose.bones[subtarget]
            if constraint.enabled and constraint.influence > 0 and target in walked:
                problems.append(f"{label(obj)}'s constraint {constraint.name} follows "
                                f"{label(target)}, which the walk also moves: its keys would "
                                f"move it twice (disable the constraint)")
    return problems


def build_rig(settings):
    """A footfall.Rig from the scene's settings. Raises SetupError."""
    from footfall import Rig, RigBody, RigFoot, RigNode
    problems = check_objects(settings)
    if problems:
        raise SetupError("; ".join(problems))
    groups = feet_groups(settings)
    taken = set()
    feet = []
    for item, group in zip(settings.feet, groups):
        rest = node_rest(item.target)
        feet.append((rig_name(item.target.name, taken), item.target, rest, group))
    body_rest = node_rest(settings.body)
    body_name = rig_name(settings.body.name, set())
    taken.add(body_name)
    upper = _upper_nodes(settings, taken, [name for name, _o, _r, _g in feet])
    axis = np.array(AXES[settings.forward_axis])
    forward = body_rest.rotation @ axis
    forward[2] = 0.0  # made perpendicular to up
    if np.linalg.norm(forward) < 1e-6:
        raise SetupError(f"{settings.body.name}'s forward axis "
                         f"({settings.forward_axis.replace('NEG_', '-').replace('POS_', '+')}) "
                         f"points straight up or down: rotate the body or pick another "
                         f"forward axis")
    forward /= np.linalg.norm(forward)
    fields = {}
    knees = {}
    for node in upper:
        declared = node.declared
        rest = node.rest.position if node.rest is not None else None
        if declared.role == "arm":
            fields.setdefault("arms", []).append(RigNode(declared.name, rest, declared.side))
        elif declared.role == "knee":
            knees[declared.foot] = RigNode(declared.name)
        else:
            fields[declared.role] = RigNode(declared.name, rest)
    try:
        rig = Rig(name=body_name, body=RigBody(body_name, body_rest.position),
                  forward=tuple(float(v) for v in forward), up=UP,
                  feet=[RigFoot(name, rest.position, group, knee=knees.get(name))
                        for name, _, rest, group in feet],
                  step_length=settings.step_length, step_height=settings.step_height,
                  body_mode=settings.body_mode.lower(), **fields)
    except Exception as error:  # FootfallError: a field out of range
        raise SetupError(getattr(error, "message", str(error))) from None
    order = {(n.role, n.name): i for i, n in enumerate(rig.nodes())}
    upper.sort(key=lambda u: order[(u.declared.role, u.name)])
    return SceneRig(rig, [(n, o, r) for n, o, r, _ in feet],
                    (body_name, settings.body, body_rest), upper)


def _upper_nodes(settings, taken, feet):
    """The upper body's rows as UpperNodes: each named after its object or
    bone (or, unmapped, its role), unique among `taken`; its rest the
    object's or bone's, or None (the engine's default place)."""
    from footfall.rig import DeclaredNode
    upper = []
    for item in settings.nodes:
        node = node_target(item)
        role = ROLE_NAMES[item.role]
        side = item.side.lower() if item.role == 'ARM' else None
        foot = feet[item.foot - 1] if item.role == 'KNEE' else None
        if node is not None:
            name = rig_name(node.name, taken)
        elif item.role == 'ARM':
            name = rig_name(f"{'L' if side == 'left' else 'R'}_arm", taken)
        elif item.role == 'KNEE':
            name = rig_name(f"{foot}_pole", taken)
        else:
            name = rig_name(role, taken)
        rest = node_rest(node) if node is not None else None
        upper.append(UpperNode(name, DeclaredNode(name, role, side, foot), node, rest,
                               node_role(item)))
    return upper
