"""Rigs: the character as data (docs/rig-format.md).

A ``Rig`` names the body and its pivot, the way the rig faces and its up,
every foot with its rest position and gait group, the order the groups step
in, the step's length and height, the body mode, and how its walks are made:
the style (``natural`` or ``thesis``), the sole each landing is fitted by and
the least step width, and the natural body: each leg's hip and length, the
reach its standing legs keep, the centre of mass, the bob and sway and the
duty factor; and the upper body's nodes a natural walk keys (pelvis, chest,
head, shoulders, tail, arms, each foot's knee pole target). It is checked,
filled
with the engine's defaults and rounded to float32 when it is made (whether
in code, from JSON or from a template), exactly as ``ff_rig_parse`` and
``ff_rig_validate`` do, with the same messages; ``to_json`` then writes what
``ff_rig_write_json`` writes, so ``Rig.template("spider").to_json()`` is the
text of ``footfall rig template spider``.
"""

import math
from dataclasses import dataclass, field
from typing import NamedTuple

from . import jsontext
from .errors import FootfallError
from .files import write_file
from .number import f32, format_number

__all__ = ["Rig", "RigBody", "RigFoot", "RigNode", "RigReach", "RigSole", "DeclaredNode",
           "TEMPLATES", "STYLES", "NODE_ROLES", "SINGLE_ROLES", "MAX_ARMS", "is_valid_name"]

TEMPLATES = ("biped", "quadruped", "hexapod", "spider")
#: The walk styles, by their names in rig and walk files (ff_style_name).
STYLES = ("natural", "thesis")
MAX_FEET = 64
#: The upper body's node roles, in the order a rig declares them and a walk
#: lists them (ff_node_role_name): the single ones, then each arm, then each
#: foot's knee pole target.
NODE_ROLES = ("pelvis", "chest", "head", "shoulders", "tail", "arm", "knee")
#: The roles a rig has at most one of, each its own rig field.
SINGLE_ROLES = NODE_ROLES[:5]
MAX_ARMS = 8
MAX_FILE = 1 << 20
_NAME_MAX = 63
_COORD_LIMIT = 1e9
_FIELDS = ("format", "version", "name", "body", "forward", "up", "feet", "gait", "step_length",
           "step_height", "foot_radius", "clearance", "max_angle", "body_mode", "style", "sole",
           "min_step_width", "reach", "com", "bob", "sway", "duty_factor") + SINGLE_ROLES \
    + ("arms",)
_FOOT_FIELDS = ("name", "rest", "group", "hip", "leg_length", "knee")
_SOLE_FIELDS = ("length", "width", "heel", "ball")
_REACH_FIELDS = ("max", "min")


def is_valid_name(text):
    """Maya's rule for node names (and the ``:``/``|`` separated parts of a
    longer one): letters, digits and ``_``, never a digit first, 1 to 63
    bytes; a single leading ``|`` or ``:`` is the root."""
    if not isinstance(text, str) or not 0 < len(text.encode("utf-8")) <= _NAME_MAX:
        return False
    i = 1 if text[0] in "|:" else 0
    if i == len(text):
        return False
    part_start = True
    for c in text[i:]:
        if c in ":|":
            if part_start:
                return False
            part_start = True
            continue
        letter = ("a" <= c <= "z") or ("A" <= c <= "Z") or c == "_"
        digit = "0" <= c <= "9"
        if not (letter or digit) or (part_start and digit):
            return False
        part_start = False
    return not part_start


# ---------------------------------------------------------------------------
# Double-precision vector arithmetic in the engine's order (engine/ff_vec.h):
# the same operations give the same bits, hence the same float32 rig.

def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _normalize(a):
    length = math.sqrt(_dot(a, a))
    if not length > 1e-300:
        return (0.0, 0.0, 0.0)
    s = 1.0 / length
    return (a[0] * s, a[1] * s, a[2] * s)


def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _madd(a, b, s):
    return (a[0] + b[0] * s, a[1] + b[1] * s, a[2] + b[2] * s)


def _is_finite(a):
    return all(math.isfinite(v) for v in a)


def _add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def _scale(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _reject(a, n):
    s = -_dot(a, n)
    return (a[0] + n[0] * s, a[1] + n[1] * s, a[2] + n[2] * s)


# How far from unit length, or from perpendicular, a vector rounded to
# float32 may be (ff_rig.c's S_F32_SLACK).
_F32_SLACK = 1e-6


def _unit(a):
    """ff_rig.c's s_unit: a at unit length, or a itself when it is unit to
    float32 precision, so that validating a canonical rig changes nothing."""
    if abs(math.sqrt(_dot(a, a)) - 1.0) < _F32_SLACK:
        return (float(a[0]), float(a[1]), float(a[2]))
    return _normalize(a)


def _f32_vector(v):
    return (f32(v[0]), f32(v[1]), f32(v[2]))


def _bad(message):
    return FootfallError("bad_input", message)


def _cut(text, limit):
    return text.encode("utf-8")[:limit].decode("utf-8", "replace")


def _vector(value, where):
    if isinstance(value, (str, bytes, dict)) or not hasattr(value, "__len__") or len(value) != 3:
        raise _bad(f"{where}: expected an array of 3 numbers")
    out = []
    for i, item in enumerate(value):
        if hasattr(item, "item") and not isinstance(item, (list, tuple)):
            item = item.item()  # a numpy scalar
        if not jsontext.is_number(item):
            raise _bad(f"{where}[{i}]: expected a number")
        v = float(item)
        if not math.isfinite(v) or abs(v) > _COORD_LIMIT:
            raise _bad(f"{where}[{i}]: %g is out of range" % v)
        out.append(v)
    return tuple(out)


def _number(value, where, lo, hi):
    if hasattr(value, "item") and not isinstance(value, (list, tuple)):
        value = value.item()
    if not jsontext.is_number(value):
        raise _bad(f"{where}: expected a number")
    v = float(value)
    if not lo <= v <= hi:
        raise _bad(f"{where}: %g is outside [%g, %g]" % (v, lo, hi))
    return v


def _name(value, where):
    if not isinstance(value, str):
        raise _bad(f"{where}: expected a string")
    if not is_valid_name(value):
        raise _bad(f"{where}: '{_cut(value, 80)}' is not a valid name (1 to {_NAME_MAX} letters, "
                   "digits, '_', ':' or '|', not starting with a digit)")
    return value


def _unknown_keys(obj, known, where):
    for key in obj:
        if key not in known:
            prefix = f"{where}: " if where else ""
            raise _bad(f"{prefix}'{_cut(key, 60)}' is not a rig field")


_NODE_FIELDS = {"arm": ("name", "side", "rest"), "knee": ("name",)}


def _parse_node(value, where, role):
    """ff_rig.c's s_parse_node: one node's object (a RigNode or a dict of its
    fields), checked; a RigNode of its name, rest (None: the default, filled
    in by _validate_nodes) and an arm's side."""
    if isinstance(value, RigNode):
        value = {k: getattr(value, k) for k in ("name", "rest", "side")
                 if getattr(value, k) is not None}
    if not isinstance(value, dict):
        raise _bad(f"{where}: expected an object with a name")
    _unknown_keys(value, _NODE_FIELDS.get(role, ("name", "rest")), where)
    name = _name(value.get("name"), f"{where}.name")
    rest = _vector(value["rest"], f"{where}.rest") if "rest" in value else None
    side = None
    if role == "arm":
        side = value.get("side")
        if not (isinstance(side, str) and side in ("left", "right")):
            raise _bad(f'{where}.side: expected "left" or "right"')
    return RigNode(name, rest, side)


# ---------------------------------------------------------------------------

@dataclass
class RigBody:
    """The body: the node its keys go to (``name``) and its ``pivot``, in the
    rig's own coordinates."""
    name: str = "body"
    pivot: tuple = None


@dataclass
class RigFoot:
    """A foot: the node its keys go to, its rest position in the rig's
    coordinates, and its gait group; for the natural body, the leg's ``hip``
    (its root, in the rig's coordinates, carried by the body) and its
    ``leg_length`` (hip to foot, straight). Left out, the hip is the rest
    position raised along up to the pivot's height and the length the hip's
    distance from the rest position."""
    name: str
    rest: tuple
    group: str
    hip: tuple = None
    leg_length: float = None
    #: (natural) the leg's knee pole target, a node of its own: a RigNode
    #: with only a name (or {"name": ...}); None: the rig declares none
    knee: "RigNode" = None


@dataclass
class RigNode:
    """(natural) An upper-body node the rig declares, which a natural walk
    keys: the node its keys go to (``name``, unique among the feet, the body
    and the nodes) and where it sits at rest (``rest``, in the rig's
    coordinates; None: the engine's default place for its role, filled in
    when the rig is made). An arm has a ``side``, "left" or "right"; a knee
    pole target (``RigFoot.knee``) has only its name."""
    name: str
    rest: tuple = None
    side: str = None


class DeclaredNode(NamedTuple):
    """One of a rig's nodes as ``Rig.nodes()`` lists them: its ``name``, its
    ``role`` (one of NODE_ROLES), an arm's ``side`` ("left" or "right"), a
    knee's ``foot`` (the foot's name) and, but for a knee, its ``rest``."""
    name: str
    role: str
    side: str = None
    foot: str = None
    rest: tuple = None


@dataclass
class RigSole:
    """The foot's footprint about its key point (the IK handle's ground
    point), along the foot's forward: the heel lies ``heel`` behind it, the
    ball ``ball`` in front, the toe ``length - heel`` in front; ``width``
    across. The natural style fits each landing by it."""
    length: float
    width: float
    heel: float
    ball: float


@dataclass
class RigReach:
    """(natural) How far every standing leg's hip lies from its foot, as a
    fraction of the leg's length: at most ``max`` (default 0.97), at least
    ``min`` (0.6). Either may be left out (None)."""
    max: float = None
    min: float = None


@dataclass
class Rig:
    """A character rig (docs/rig-format.md), checked and canonical.

    Make one from a template, ``Rig.template("quadruped", scale=0.5)``; from
    a file, ``Rig.load("dog.json")``; from text, ``Rig.from_json(text)``; or
    in code::

        Rig(body=RigBody("hips", (0, 1, 0)),
            feet=[RigFoot("L_ik", (0.1, 0, 0), "L"), RigFoot("R_ik", (-0.1, 0, 0), "R")],
            step_length=0.8)

    Omitted fields take the engine's defaults (``step_height`` 0.2 x the step
    length, ``foot_radius`` 1/8 of it, ``clearance`` a quarter of the step
    height, ``max_angle`` 60 upright or 120 aligned, ``gait`` the groups in
    the order the feet name them, ``style`` natural, ``sole`` the size the
    foot_radius suggests: a width of 5/3 foot_radius, 2.6 widths long, heel
    0.6 and ball 1.4 widths, ``min_step_width`` 0.5; a ``RigSole`` or a dict
    gives all four of its fields; each foot's ``hip`` and ``leg_length`` as
    ``RigFoot`` says, ``reach`` (a ``RigReach`` or a dict with ``max`` and
    ``min``, either left out) 0.97 and 0.6, ``com`` the pivot, ``bob`` 3.5%
    of the mean leg for two feet or fewer and 1% for more, ``sway`` 3% and
    none, ``duty_factor`` the larger of 0.6 and 1 - 1/groups, at most 0.95);
    the upper body's nodes, each a ``RigNode`` (or a dict of its fields) and
    none unless given (a template declares its own, named as the MEL tool's
    Character Setup names them: ``Rig.template("biped").nodes()``):
    ``pelvis`` (at rest, by default, at the body's
    pivot), ``chest`` (0.35 of the mean leg above it), ``head`` (a biped's
    0.7 of the leg above it; with more feet a quarter leg in front of the
    fore hips and 0.2 of the leg up), ``shoulders`` (the mean of the fore
    hips), ``tail`` (a quarter leg behind the hind hips), ``arms`` (up to 8,
    each with its ``side``; 0.45 of the leg up and out beside the hips) and
    each foot's ``knee`` (a pole target, a name only); ``nodes()`` lists
    them in the engine's order. ``forward`` and ``up`` are normalised and
    every number rounded to float32. A bad field raises
    ``FootfallError("bad_input", "NAME: field: what")`` in the engine's words.
    Change a rig by making a new one (``dataclasses.replace``): the defaults
    are worked out when it is made.
    """
    name: str = "rig"
    body: RigBody = None
    forward: tuple = (0.0, 0.0, 1.0)
    up: tuple = (0.0, 1.0, 0.0)
    feet: list = field(default_factory=list)
    gait: list = None
    step_length: float = None
    step_height: float = None
    foot_radius: float = None
    clearance: float = None
    max_angle: float = None
    body_mode: str = "upright"
    style: str = "natural"
    sole: RigSole = None
    min_step_width: float = None
    reach: RigReach = None
    com: tuple = None
    bob: float = None
    sway: float = None
    duty_factor: float = None
    pelvis: RigNode = None
    chest: RigNode = None
    head: RigNode = None
    shoulders: RigNode = None
    tail: RigNode = None
    arms: list = None

    def __post_init__(self):
        self._check("rig")

    # -- checking ----------------------------------------------------------

    def _check(self, source):
        try:
            self._parse_fields()
            self._validate()
        except FootfallError as e:
            raise FootfallError(e.code, f"{source}: {e.message}") from None

    def _parse_fields(self):
        """The checks ff_rig_parse makes, in its order."""
        self.name = _name(self.name, "name")
        body = self.body
        if isinstance(body, dict):
            _unknown_keys(body, ("name", "pivot"), "body")
            body = RigBody(body.get("name", "body"), body.get("pivot"))
        if not isinstance(body, RigBody):
            raise _bad("body: expected an object with a pivot")
        self.body = RigBody(_name(body.name, "body.name"), _vector(body.pivot, "body.pivot"))
        self.forward = _vector(self.forward, "forward")
        self.up = _vector(self.up, "up")
        feet = self.feet
        if isinstance(feet, (str, bytes, dict)) or not hasattr(feet, "__len__") or not feet:
            raise _bad("feet: expected a non-empty array")
        if len(feet) > MAX_FEET:
            raise _bad(f"feet: {len(feet)} feet, more than the limit of {MAX_FEET}")
        parsed = []
        for i, foot in enumerate(feet):
            if isinstance(foot, dict):
                _unknown_keys(foot, _FOOT_FIELDS, f"feet[{i}]")
                foot = RigFoot(*(_given(foot, key) for key in _FOOT_FIELDS))
            elif not isinstance(foot, RigFoot):
                raise _bad(f"feet[{i}]: expected an object")
            parsed.append(RigFoot(
                _name(foot.name, f"feet[{i}].name"), _vector(foot.rest, f"feet[{i}].rest"),
                _name(foot.group, f"feet[{i}].group"),
                None if foot.hip is None else _vector(foot.hip, f"feet[{i}].hip"),
                None if foot.leg_length is None
                else _number(foot.leg_length, f"feet[{i}].leg_length", 1e-6, 1000),
                getattr(foot, "knee", None)))
        self.feet = parsed
        self.gait = self._parse_gait()
        if self.body_mode not in ("upright", "aligned"):
            raise _bad('body_mode: expected "upright" or "aligned"')
        self.step_length = _number(self.step_length, "step_length", 1e-6, 1000)
        for key, hi in (("step_height", 1000), ("foot_radius", 1000), ("clearance", 1000),
                        ("max_angle", 180)):
            value = getattr(self, key)
            if value is not None:
                setattr(self, key, _number(value, key, 0, hi))
        self._parse_style()
        self._parse_nodes()

    def _parse_nodes(self):
        """ff_rig.c's s_parse_nodes: pelvis, chest, head, shoulders, tail,
        the arms, then each foot's knee, each an object with a name and (but
        for a knee) an optional rest, an arm's side."""
        for role in SINGLE_ROLES:
            value = getattr(self, role)
            if value is not None:
                setattr(self, role, _parse_node(value, role, role))
        arms = self.arms
        if arms is not None:
            if isinstance(arms, (str, bytes, dict, RigNode)) or not hasattr(arms, "__len__"):
                raise _bad("arms: expected an array")
            if len(arms) > MAX_ARMS:
                raise _bad(f"arms: {len(arms)} arms, more than the limit of {MAX_ARMS}")
            arms = [_parse_node(arm, f"arms[{i}]", "arm") for i, arm in enumerate(arms)]
        self.arms = arms or []
        for i, foot in enumerate(self.feet):
            if foot.knee is not None:
                foot.knee = _parse_node(foot.knee, f"feet[{i}].knee", "knee")

    def _parse_style(self):
        """ff_rig.c's s_parse_style: the style, the sole (all four fields or
        none), min_step_width."""
        if not (isinstance(self.style, str) and self.style in STYLES):
            raise _bad('style: expected "natural" or "thesis"')
        sole = self.sole
        if sole is not None:
            if isinstance(sole, RigSole):
                sole = {k: getattr(sole, k) for k in _SOLE_FIELDS if getattr(sole, k) is not None}
            if not isinstance(sole, dict):
                raise _bad("sole: expected an object with length, width, heel and ball")
            _unknown_keys(sole, _SOLE_FIELDS, "sole")
            values = []
            for key in _SOLE_FIELDS:
                if key not in sole:
                    raise _bad(f"sole.{key}: missing (a sole gives all four of length, width, "
                               "heel and ball)")
                values.append(_number(sole[key], f"sole.{key}", 0, 1000))
            sole = RigSole(*values)
        self.sole = sole
        if self.min_step_width is not None:
            self.min_step_width = _number(self.min_step_width, "min_step_width", 0, 1)
        self._parse_body_fields()

    def _parse_body_fields(self):
        """ff_rig.c's s_parse_body_fields: reach (max and min, either left
        out), com, bob, sway, duty_factor."""
        reach = self.reach
        if reach is not None:
            if isinstance(reach, RigReach):
                reach = {k: getattr(reach, k) for k in _REACH_FIELDS
                         if getattr(reach, k) is not None}
            if not isinstance(reach, dict):
                raise _bad("reach: expected an object with max and min")
            _unknown_keys(reach, _REACH_FIELDS, "reach")
            reach = RigReach(
                _number(reach["max"], "reach.max", 0.05, 1.5) if "max" in reach else None,
                _number(reach["min"], "reach.min", 0, 1.5) if "min" in reach else None)
        self.reach = reach
        if self.com is not None:
            self.com = _vector(self.com, "com")
        for key, hi in (("bob", 1000), ("sway", 1000), ("duty_factor", 0.99)):
            value = getattr(self, key)
            if value is not None:
                setattr(self, key, _number(value, key, 0, hi))

    def _parse_gait(self):
        groups = []
        given = self.gait is not None
        if given:
            gait = self.gait
            if isinstance(gait, (str, bytes, dict)) or not hasattr(gait, "__len__") or not gait:
                raise _bad("gait: expected a non-empty array of group names")
            if len(gait) > MAX_FEET:
                raise _bad(f"gait: more than {MAX_FEET} groups")
            for g, name in enumerate(gait):
                name = _name(name, f"gait[{g}]")
                if name in groups:
                    raise _bad(f"gait[{g}]: group '{name}' appears twice")
                groups.append(name)
        for i, foot in enumerate(self.feet):
            if foot.group not in groups:
                if given:
                    raise _bad(f"feet[{i}].group: '{foot.group}' is not in the gait")
                groups.append(foot.group)
        return groups

    def _validate(self):
        """ff_rig_validate: normalise the axes, the rules between fields, the
        defaults, float32."""
        up = _unit(self.up)
        if _dot(up, up) < 0.5:
            raise _bad("up: must not be zero")
        # forward less its part along up, unless already perpendicular to
        # float32 precision (the same reason as _unit's)
        forward = _unit(self.forward)
        if not abs(_dot(forward, up)) < _F32_SLACK:
            forward = _reject(forward, up)
        if not math.sqrt(_dot(forward, forward)) >= 1e-3:
            raise _bad("forward: must not be zero or parallel to up")
        self.up = up
        self.forward = _unit(forward)
        for i, foot in enumerate(self.feet):
            for other in self.feet[:i]:
                if other.name == foot.name:
                    raise _bad(f"feet[{i}].name: '{foot.name}' is used twice")
            if foot.name == self.body.name:
                raise _bad(f"feet[{i}].name: '{foot.name}' is also the body's name")
        used = {foot.group for foot in self.feet}
        for group in self.gait:
            if group not in used:
                raise _bad(f"gait: group '{group}' has no feet")
        if self.step_height is None:
            self.step_height = 0.2 * self.step_length
        if self.foot_radius is None:
            self.foot_radius = self.step_length / 8
        if self.clearance is None:
            self.clearance = self.step_height / 4
        if self.max_angle is None:
            self.max_angle = 60.0 if self.body_mode == "upright" else 120.0
        self._validate_sole()
        if self.min_step_width is None:
            self.min_step_width = 0.5
        if not 0 <= self.min_step_width <= 1:
            raise _bad("min_step_width: %g is outside [0, 1]" % self.min_step_width)
        self._validate_body()
        self._validate_nodes()
        self.body = RigBody(self.body.name, _f32_vector(self.body.pivot))
        self.forward = _f32_vector(self.forward)
        self.up = _f32_vector(self.up)
        self.feet = [RigFoot(f.name, _f32_vector(f.rest), f.group, _f32_vector(f.hip),
                             f32(f.leg_length), f.knee) for f in self.feet]
        for key in ("step_length", "step_height", "foot_radius", "clearance", "max_angle",
                    "min_step_width", "bob", "sway", "duty_factor"):
            setattr(self, key, f32(getattr(self, key)))
        self.sole = RigSole(*(f32(getattr(self.sole, k)) for k in _SOLE_FIELDS))
        self.reach = RigReach(f32(self.reach.max), f32(self.reach.min))
        self.com = _f32_vector(self.com)
        for role in SINGLE_ROLES:
            node = getattr(self, role)
            if node is not None:
                setattr(self, role, RigNode(node.name, _f32_vector(node.rest)))
        self.arms = [RigNode(arm.name, _f32_vector(arm.rest), arm.side) for arm in self.arms]

    def _validate_nodes(self):
        """ff_rig.c's s_validate_nodes: every node's name unique among the
        feet, the body and the nodes (in the engine's order: pelvis, chest,
        head, shoulders, tail, the arms, the knees), and the rest places
        left out: the pelvis at the pivot, the chest 0.35 and a biped's head
        0.7 of the mean leg above it, a multiped's head a quarter leg in
        front of its fore hips (and 0.2 up), the shoulders at the fore hips
        (a quarter leg in front of the pivot without any), the tail a
        quarter leg behind the hind hips, an arm 0.45 of the leg up and out
        beside the hips (1.8 times their mean distance from the middle, at
        least 0.15 of the leg)."""
        up = _normalize(self.up)
        forward = _normalize(_reject(self.forward, up))
        side = _cross(up, forward)
        count = len(self.feet)
        legs = fore = hind = across = 0.0
        shoulders, fores = (0.0, 0.0, 0.0), 0
        for foot in self.feet:
            r = _sub(foot.hip, self.body.pivot)
            z = _dot(r, forward)
            legs += foot.leg_length / count
            fore = max(fore, z)
            hind = min(hind, z)
            across += abs(_dot(r, side)) / count
            if z > 0:
                shoulders, fores = _add(shoulders, foot.hip), fores + 1
        taken = {self.body.name} | {foot.name for foot in self.feet}
        biped = count <= 2
        pivot = self.body.pivot
        nodes = [(role, getattr(self, role), role) for role in SINGLE_ROLES
                 if getattr(self, role) is not None]
        nodes += [("arm", arm, f"arms[{i}]") for i, arm in enumerate(self.arms)]
        nodes += [("knee", foot.knee, f"feet[{i}].knee") for i, foot in enumerate(self.feet)
                  if foot.knee is not None]
        for role, node, where in nodes:
            if node.name in taken:
                raise _bad(f"{where}.name: '{node.name}' already names a foot, the body or a "
                           "node")
            taken.add(node.name)
            if role == "knee" or node.rest is not None:
                continue
            if role == "pelvis":
                p = pivot
            elif role == "chest":
                p = _madd(pivot, up, 0.35 * legs)
            elif role == "head":
                p = _madd(pivot, up, 0.7 * legs) if biped else \
                    _madd(_madd(pivot, forward, fore + 0.25 * legs), up, 0.2 * legs)
            elif role == "shoulders":
                p = _scale(shoulders, 1.0 / fores) if fores else \
                    _madd(pivot, forward, 0.25 * legs)
            elif role == "tail":
                p = _madd(pivot, forward, hind - 0.25 * legs)
            else:  # an arm
                sign = 1.0 if node.side == "left" else -1.0
                p = _madd(_madd(pivot, up, 0.45 * legs), side,
                          sign * max(1.8 * across, 0.15 * legs))
            node.rest = p

    def nodes(self):
        """The upper body's nodes, in the engine's order (the walk's
        ``nodes``): pelvis, chest, head, shoulders, tail when declared, the
        arms in the rig's order, then the knees in the feet's."""
        out = [DeclaredNode(getattr(self, role).name, role, rest=getattr(self, role).rest)
               for role in SINGLE_ROLES if getattr(self, role) is not None]
        out += [DeclaredNode(arm.name, "arm", side=arm.side, rest=arm.rest) for arm in self.arms]
        out += [DeclaredNode(foot.knee.name, "knee", foot=foot.name) for foot in self.feet
                if foot.knee is not None]
        return out

    def _validate_body(self):
        """ff_rig.c's s_validate_body: each leg's hip (the rest position
        raised to the pivot's height along up) and length (the hip's distance
        from the rest position), unless given; reach 0.6 to 0.97; the centre
        of mass at the pivot; bob and sway from the mean leg; the duty factor
        the larger of 0.6 and 1 - 1/groups. As in the engine, a hip of zeros
        without a leg_length, a duty_factor of 0 and a reach of zeros count
        as left out."""
        nan = math.nan
        legs = 0.0
        feet = []
        for i, foot in enumerate(self.feet):
            hip = (nan, nan, nan) if foot.hip is None else foot.hip
            leg = nan if foot.leg_length is None else foot.leg_length
            if not _is_finite(hip) or (hip[0] == 0 and hip[1] == 0 and hip[2] == 0
                                       and not leg > 0):
                hip = _madd(foot.rest, self.up, _dot(_sub(self.body.pivot, foot.rest), self.up))
            if not leg > 0:
                d = _sub(hip, foot.rest)
                leg = math.sqrt(_dot(d, d))
            if not (leg > 1e-6 and leg <= 1000):
                raise _bad("feet[%d].leg_length: %g must be in (0, 1000] (give the leg's hip "
                           "above its rest position, or its length)" % (i, leg))
            legs += leg / len(self.feet)
            feet.append(RigFoot(foot.name, foot.rest, foot.group, hip, leg, foot.knee))
        self.feet = feet
        reach_max, reach_min = (nan, nan) if self.reach is None else (
            nan if self.reach.max is None else self.reach.max,
            nan if self.reach.min is None else self.reach.min)
        if reach_max == 0 and reach_min == 0:
            reach_max = reach_min = nan
        if math.isnan(reach_max):
            reach_max = 0.97
        if math.isnan(reach_min):
            reach_min = 0.6
        if not (reach_min >= 0 and reach_min < reach_max and reach_max <= 1.5):
            raise _bad("reach: min %g and max %g must be 0 <= min < max <= 1.5"
                       % (reach_min, reach_max))
        self.reach = RigReach(reach_max, reach_min)
        if self.com is None or not _is_finite(self.com):
            self.com = self.body.pivot
        two = len(self.feet) <= 2
        if self.bob is None:
            self.bob = (0.035 if two else 0.01) * legs
        if self.sway is None:
            self.sway = (0.03 if two else 0.0) * legs
        # (the bounds with a float32's rounding in hand: 1 - 1/6 rounds below)
        thesis = 1 - 1.0 / len(self.gait)
        most = max(0.95, thesis)
        if self.duty_factor is None or self.duty_factor == 0:
            self.duty_factor = max(0.6, thesis)
        if not (thesis - 1e-6 <= self.duty_factor <= most + 1e-6):
            raise _bad("duty_factor: %g, but with %d gait groups a foot stands at least %g of "
                       "the cycle (one group in the air at a time) and at most %g"
                       % (self.duty_factor, len(self.gait), thesis, most))
        if not (self.bob <= legs and self.sway <= legs):
            raise _bad("bob, sway: at most the leg's length (%g)" % legs)

    def _validate_sole(self):
        """ff_rig.c's s_validate_sole: a rig without a sole (or with one all
        zero) gets the one its foot_radius suggests; a sole given must hold
        the key point, and the ball in front of it, no further than the toe."""
        sole = self.sole
        if sole is None or all(getattr(sole, k) == 0 for k in _SOLE_FIELDS):
            width = self.foot_radius * 5.0 / 3.0
            sole = self.sole = RigSole(2.6 * width, width, 0.6 * width, 1.4 * width)
        if not 0 < sole.length <= 1000:
            raise _bad("sole.length: %g must be in (0, 1000]" % sole.length)
        if not 0 < sole.width <= 1000:
            raise _bad("sole.width: %g must be in (0, 1000]" % sole.width)
        if not 0 <= sole.heel < sole.length:
            raise _bad("sole.heel: %g must be in [0, sole.length %g): the key point lies on "
                       "the sole" % (sole.heel, sole.length))
        if not (sole.ball > 0 and sole.heel + sole.ball <= sole.length):
            raise _bad("sole.ball: %g must be in (0, sole.length - sole.heel = %g]: the ball "
                       "lies in front of the key point, not past the toe"
                       % (sole.ball, sole.length - sole.heel))

    # -- reading -----------------------------------------------------------

    @classmethod
    def from_json(cls, text, name="rig"):
        """A rig from its JSON text (str or bytes); ``name`` (the file's path,
        say) starts every error message."""
        root = jsontext.load(text, name)
        try:
            if not isinstance(root, dict):
                raise _bad("expected a JSON object")
            _unknown_keys(root, _FIELDS, "")
            if "format" in root and root["format"] != "footfall.rig":
                raise _bad('format: expected "footfall.rig"')
            if "version" in root and not (jsontext.is_number(root["version"])
                                          and root["version"] == 1):
                raise _bad("version: this build reads rig version 1")
            body = root.get("body")
            if not isinstance(body, dict):
                raise _bad("body: expected an object with a pivot")
            values = {k: v for k, v in root.items() if k not in ("format", "version")}
            rig = cls.__new__(cls)
            rig.name = "rig"
            rig.forward, rig.up = (0.0, 0.0, 1.0), (0.0, 1.0, 0.0)
            rig.feet, rig.gait = values.get("feet"), None
            rig.step_length = rig.step_height = rig.foot_radius = None
            rig.clearance = rig.max_angle = None
            rig.body_mode, rig.style, rig.sole, rig.min_step_width = "upright", "natural", None, \
                None
            rig.reach = rig.com = rig.bob = rig.sway = rig.duty_factor = None
            rig.pelvis = rig.chest = rig.head = rig.shoulders = rig.tail = rig.arms = None
            for key, value in values.items():
                setattr(rig, key, _Null if value is None else value)
            rig._parse_fields()
            rig._validate()
        except FootfallError as e:
            raise FootfallError(e.code, f"{name}: {e.message}") from None
        return rig

    @classmethod
    def load(cls, path):
        """A rig file (at most 1 MiB); errors name the path."""
        path = str(path)
        try:
            with open(path, "rb") as f:
                text = f.read(MAX_FILE + 1)
        except IsADirectoryError:
            raise FootfallError("io_error", f"{path}: is a directory") from None
        except OSError as e:
            raise FootfallError("io_error", f"{path}: {e.strerror}") from None
        if len(text) > MAX_FILE:
            raise FootfallError("bad_input", f"{path}: larger than the {MAX_FILE}-byte limit "
                                "for a rig")
        return cls.from_json(text, path)

    @classmethod
    def template(cls, kind, scale=1.0):
        """One of the templates (biped, quadruped, hexapod, spider), every
        length multiplied by ``scale``, with its upper body (``nodes()``): the
        rig ``footfall rig template KIND --scale S`` prints."""
        if kind not in TEMPLATES:
            raise FootfallError("bad_input", f"'{kind}' is not a template (biped, quadruped, "
                                "hexapod, spider)")
        if not (jsontext.is_number(scale) and math.isfinite(scale) and 0 < scale <= 1000):
            raise FootfallError("bad_input", "--scale must be in (0, 1000] (got %g)" % scale
                                if jsontext.is_number(scale) else "scale: expected a number")
        return _template(cls, kind, float(scale))

    # -- writing -----------------------------------------------------------

    def to_json(self):
        """The rig as the engine writes it (``ff_rig_write_json``)."""
        def vector(v):
            return "[%s, %s, %s]" % (format_number(v[0]), format_number(v[1]),
                                     format_number(v[2]))
        s = jsontext.json_string
        out = ['{\n  "format": "footfall.rig",\n  "version": 1,\n  "name": ', s(self.name),
               ',\n  "body": {"name": ', s(self.body.name), ', "pivot": ', vector(self.body.pivot),
               '},\n  "forward": ', vector(self.forward), ',\n  "up": ', vector(self.up),
               ',\n  "feet": [\n']
        for i, foot in enumerate(self.feet):
            out += ['    {"name": ', s(foot.name), ', "rest": ', vector(foot.rest),
                    ', "group": ', s(foot.group), ', "hip": ', vector(foot.hip),
                    ', "leg_length": ', format_number(foot.leg_length)]
            if foot.knee is not None:
                out += [', "knee": {"name": ', s(foot.knee.name), "}"]
            out.append("},\n" if i + 1 < len(self.feet) else "}\n")
        out += ['  ],\n  "gait": [', ", ".join(s(g) for g in self.gait), "]"]
        for key in ("step_length", "step_height", "foot_radius", "clearance", "max_angle"):
            out += [',\n  "', key, '": ', format_number(getattr(self, key))]
        out += [',\n  "body_mode": "', self.body_mode, '",\n  "style": "', self.style,
                '",\n  "sole": {']
        out += [", ".join(f'"{k}": {format_number(getattr(self.sole, k))}' for k in _SOLE_FIELDS)]
        out += ['},\n  "min_step_width": ', format_number(self.min_step_width),
                ',\n  "reach": {"max": ', format_number(self.reach.max), ', "min": ',
                format_number(self.reach.min), '},\n  "com": ', vector(self.com)]
        for key in ("bob", "sway", "duty_factor"):
            out += [',\n  "', key, '": ', format_number(getattr(self, key))]
        for role in SINGLE_ROLES:
            node = getattr(self, role)
            if node is not None:
                out += [',\n  "', role, '": {"name": ', s(node.name), ', "rest": ',
                        vector(node.rest), "}"]
        for i, arm in enumerate(self.arms):
            out += [",\n    " if i else ',\n  "arms": [\n    ', '{"name": ', s(arm.name),
                    ', "side": "', arm.side, '", "rest": ', vector(arm.rest), "}"]
        if self.arms:
            out.append("\n  ]")
        out += ["\n}\n"]
        return "".join(out)

    def save(self, path):
        """Write ``to_json()`` to ``path``, whole or not at all."""
        write_file(path, [self.to_json().encode("utf-8")])

    def group_of(self, foot_name):
        """The gait group of the foot called ``foot_name``."""
        for foot in self.feet:
            if foot.name == foot_name:
                return foot.group
        raise KeyError(foot_name)


class _NullType:
    """A field given as JSON null: present, so not defaulted, and of no
    type any check accepts (the parser says 'expected a number', ...)."""

    def __repr__(self):
        return "null"


_Null = _NullType()


def _given(obj, key):
    """obj[key] from parsed JSON: None when absent, _Null when null."""
    if key not in obj:
        return None
    return _Null if obj[key] is None else obj[key]


def _template(cls, kind, scale):
    """ff_rig_template: the same doubles, scaled the same way, then checked."""
    feet = []
    if kind == "biped":
        pivot = (0.0, 1.0, 0.0)
        feet = [("L_foot", (0.1, 0.0, 0.0), "L"), ("R_foot", (-0.1, 0.0, 0.0), "R")]
        step_length, step_height, foot_radius, mode = 1.2, 0.15, 0.06, "upright"
        sole = (0.26, 0.10, 0.06, 0.14)
        bob, sway, duty_factor = 0.045, 0.03, 0.6
    elif kind == "quadruped":
        pivot = (0.0, 0.6, 0.0)
        feet = [("LH_foot", (0.15, 0.0, -0.4), "LH"), ("LF_foot", (0.15, 0.0, 0.4), "LF"),
                ("RH_foot", (-0.15, 0.0, -0.4), "RH"), ("RF_foot", (-0.15, 0.0, 0.4), "RF")]
        step_length, step_height, foot_radius, mode = 0.6, 0.1, None, "aligned"
        sole = (0.09, 0.07, 0.03, 0.04)  # a paw
        bob, sway, duty_factor = 0.01, 0.005, 0.75
    elif kind == "hexapod":
        pivot = (0.0, 0.08, 0.0)
        feet = [("L1_foot", (0.15, 0.0, 0.1), "A"), ("R1_foot", (-0.15, 0.0, 0.1), "B"),
                ("L2_foot", (0.15, 0.0, 0.0), "B"), ("R2_foot", (-0.15, 0.0, 0.0), "A"),
                ("L3_foot", (0.15, 0.0, -0.1), "A"), ("R3_foot", (-0.15, 0.0, -0.1), "B")]
        step_length, step_height, foot_radius, mode = 0.1, 0.03, None, "aligned"
        sole = (0.02, 0.012, 0.005, 0.01)  # the tarsus' tip
        bob, sway, duty_factor = 0.002, 0.0, 0.5  # alternating tripods
    else:
        pivot = (0.0, 0.06, 0.0)
        for k, degrees in enumerate((40.0, 75.0, 105.0, 140.0)):
            a = degrees * (3.14159265358979323846 / 180.0)
            feet.append((f"L{k + 1}_foot", (0.15 * math.sin(a), 0.0, 0.15 * math.cos(a)),
                         "B" if k % 2 else "A"))
            feet.append((f"R{k + 1}_foot", (-0.15 * math.sin(a), 0.0, 0.15 * math.cos(a)),
                         "A" if k % 2 else "B"))
        step_length, step_height, foot_radius, mode = 0.08, 0.03, None, "aligned"
        sole = (0.016, 0.01, 0.004, 0.008)
        bob, sway, duty_factor = 0.002, 0.0, 0.5  # alternating tetrapods

    def scaled(v):
        return (v[0] * scale, v[1] * scale, v[2] * scale)

    rig = cls.__new__(cls)
    rig.name = kind
    rig.body = RigBody(f"{kind}_body", scaled(pivot))
    rig.forward, rig.up = (0.0, 0.0, 1.0), (0.0, 1.0, 0.0)
    rig.feet = []
    for n, rest, g in feet:
        rest = scaled(rest)
        hip = leg_length = None
        if kind in ("hexapod", "spider"):
            # legs splayed from hips near the body's middle, the rest pose at
            # 85% of the leg's reach: a foot on a bump bends the leg
            hip = (0.3 * rest[0], rig.body.pivot[1], 0.6 * rest[2])
            d = _sub(hip, rest)
            leg_length = math.sqrt(_dot(d, d)) / 0.85
        rig.feet.append(RigFoot(n, rest, g, hip, leg_length))
    rig.gait = None
    rig.step_length = step_length * scale
    rig.step_height = step_height * scale
    rig.foot_radius = foot_radius * scale if foot_radius is not None else None
    rig.clearance = rig.max_angle = None
    rig.body_mode = mode
    rig.style, rig.min_step_width = "natural", None
    rig.sole = RigSole(*(x * scale for x in sole))
    rig.reach = rig.com = None
    rig.bob, rig.sway, rig.duty_factor = bob * scale, sway * scale, duty_factor
    _template_nodes(rig, kind, scale)
    rig._check(kind)
    return rig


def _template_nodes(rig, kind, scale):
    """ff_rig.c's s_template_nodes: the upper body a template declares,
    named as the MEL tool's Character Setup names its locators (the body's
    name and "_ffPelvis", "_ffChest", "_ffHead", "_ffShoulders", "_ffTail",
    "_ffL_arm", "_ffR_arm"; a knee pole target its foot's name and
    "_ffPole"): the biped's pelvis, chest, head and arms; the quadruped's
    pelvis (at its hind hips), head, shoulders and tail; the hexapod's and
    the spider's head; every template's knees. The rests are the
    defaults, but for the quadruped's pelvis."""
    body = rig.body.name
    rig.pelvis = rig.chest = rig.head = rig.shoulders = rig.tail = None
    rig.arms = None
    if kind == "biped":
        rig.pelvis = RigNode(body + "_ffPelvis")
        rig.chest = RigNode(body + "_ffChest")
        rig.head = RigNode(body + "_ffHead")
        rig.arms = [RigNode(body + "_ffL_arm", side="left"),
                    RigNode(body + "_ffR_arm", side="right")]
    elif kind == "quadruped":
        rig.pelvis = RigNode(body + "_ffPelvis", (0.0 * scale, 0.6 * scale, -0.4 * scale))
        rig.head = RigNode(body + "_ffHead")
        rig.shoulders = RigNode(body + "_ffShoulders")
        rig.tail = RigNode(body + "_ffTail")
    else:
        rig.head = RigNode(body + "_ffHead")
    for foot in rig.feet:
        foot.knee = RigNode(foot.name + "_ffPole")
