"""Walks: the walk JSON every client reads (docs/walk-format.md).

``Walk.from_json`` reads what ``footfall walk`` (or the farm) wrote and
``to_json`` writes it back byte for byte: the same key order and layout as
``ff_write_json``, every number the shortest text that reads back as the same
float32 (``footfall.number``). Values are float32-rounded Python floats;
positions are (x, y, z) tuples in the terrain's units, rotations Euler angles
in degrees, rotate order xyz, unwrapped from key to key and so within
``EULER_LIMIT``. A natural walk whose rig declares upper-body nodes (pelvis,
chest, head, shoulders, tail, arms, knee pole targets) has a ``NodeTrack`` of
keys for each, in ``nodes``.
"""

import math
import operator
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

from . import jsontext
from .errors import FootfallError
from .files import write_file
from .number import f32, format_walk_number
from .rig import MAX_ARMS, MAX_FEET, NODE_ROLES, SINGLE_ROLES, is_valid_name

__all__ = ["Walk", "Step", "Track", "NodeTrack", "Key", "EULER_LIMIT", "MAX_NODES"]

#: The largest angle (degrees) of a walk, as the engine's FF_EULER_LIMIT
#: (engine/ff_rotation.h, where it is derived): 360 x (100,000 steps + 1),
#: more than the longest walk unwraps. Readers of walks, the engine's and
#: this one, accept every ``rot`` within it and refuse one past it, and
#: ``to_json`` will not write one past it.
EULER_LIMIT = 36_000_360
#: The coordinate bound of every position (the engine's FF_COORD_LIMIT) and
#: the frame bound (FF_WALK_LAST_FRAME), as the engine's walk reader has them.
COORD_LIMIT = 1e9
LAST_FRAME = 4_000_000
#: The most nodes a walk has (FF_RIG_MAX_NODES): the five single roles, the
#: arms and a knee a foot.
MAX_NODES = len(SINGLE_ROLES) + MAX_ARMS + MAX_FEET


class Key(NamedTuple):
    """One key of a track: its ``frame``, ``pos`` (x, y, z) and ``rot``
    (degrees about x, y, z; rotate order xyz)."""
    frame: float
    pos: tuple
    rot: tuple


@dataclass
class Track:
    """The keys of one node (a foot or the body), in frame order."""
    name: str
    keys: list = field(default_factory=list)

    def frames(self):
        """The frames of the keys."""
        return [k.frame for k in self.keys]


@dataclass
class NodeTrack(Track):
    """(natural) The keys of one of the upper body's nodes the rig declares:
    its ``role`` (one of pelvis, chest, head, shoulders, tail, arm, knee:
    ``footfall.rig.NODE_ROLES``), an arm's ``side`` ("left" or "right") and
    a knee pole target's ``foot`` (the foot's name). Its keys are like the
    feet's and the body's: world positions, and the rotation taking the
    rig's rest frame onto the node's (a knee's: the body's)."""
    role: str = None
    side: str = None
    foot: str = None


@dataclass
class Step:
    """One foot moving: where it lifted (``start``), the swing's apex
    (``mid``), where it landed (``end``), the terrain's normals at both
    ends, and the frames it lifted and landed on."""
    foot: str
    group: str
    start: tuple
    mid: tuple
    end: tuple
    normal_start: tuple
    normal_end: tuple
    start_frame: float
    end_frame: float


_TOP = ("format", "version", "terrain", "rig", "fps", "start_frame", "end_frame", "steps_done",
        "rotation_order", "steps", "feet", "body", "warnings")
#: A natural walk's own fields (docs/walk-format.md): absent, a thesis walk.
_STYLE = ("style", "interpolation", "key_tolerance")
_STEP = ("foot", "group", "start", "mid", "end", "normal_start", "normal_end", "start_frame",
         "end_frame")
_VECTORS = ("start", "mid", "end", "normal_start", "normal_end")


def _said(v):
    """A number as an error message quotes it (an integer no double holds,
    cut short)."""
    try:
        return format(float(v), ".9g")
    except OverflowError:
        return str(v)[:12] + "..."


class _Reader:
    """Checks the walk JSON's shape and the engine reader's bounds, naming
    the field that is wrong."""

    def __init__(self, name):
        self.name = name

    def fail(self, where, what):
        raise FootfallError("bad_input", f"{self.name}: {where}: {what}")

    def keys(self, obj, known, where, optional=()):
        if not isinstance(obj, dict):
            self.fail(where or "walk", "expected an object")
        for key in obj:
            if key not in known and key not in optional:
                self.fail(where or "walk", f"'{key[:60]}' is not a walk field")
        for key in known:
            if key not in obj:
                self.fail(f"{where}.{key}" if where else key, "is missing")

    def string(self, value, where):
        if not isinstance(value, str):
            self.fail(where, "expected a string")
        return value

    def number(self, value, where, lo=-math.inf, hi=math.inf):
        """A number within [lo, hi] as the engine's reader bounds it
        (engine/ff_walk_read.c), checked as written, before float32."""
        if not jsontext.is_number(value):
            self.fail(where, "expected a number")
        if not lo <= value <= hi:
            self.fail(where, f"{_said(value)} is outside [{lo:.9g}, {hi:.9g}]")
        return f32(value)

    def vector(self, value, where, limit=COORD_LIMIT):
        """Three numbers, each within ±limit (coordinates: COORD_LIMIT, the
        engine's FF_COORD_LIMIT)."""
        if (not isinstance(value, list) or len(value) != 3
                or not all(jsontext.is_number(v) for v in value)):
            self.fail(where, "expected an array of 3 numbers")
        for i, v in enumerate(value):
            if not abs(v) <= limit:
                self.fail(f"{where}[{i}]", f"{_said(v)} is outside [-{limit:.9g}, {limit:.9g}]")
        return (f32(value[0]), f32(value[1]), f32(value[2]))

    def rotation(self, value, where):
        """A ``rot``: each angle, as written, within EULER_LIMIT (as the
        engine checks it, before rounding to float32)."""
        if isinstance(value, list) and len(value) == 3 \
                and all(jsontext.is_number(v) for v in value):
            for i, v in enumerate(value):
                if not abs(v) <= EULER_LIMIT:
                    self.fail(f"{where}[{i}]",
                              f"{_said(v)} is outside [-{EULER_LIMIT}, {EULER_LIMIT}]")
        return self.vector(value, where, EULER_LIMIT)

    def array(self, value, where):
        if not isinstance(value, list):
            self.fail(where, "expected an array")
        return value

    def track(self, value, where):
        self.keys(value, ("name", "keys"), where)
        return Track(self.string(value["name"], f"{where}.name"),
                     self.key_list(value["keys"], where))

    def key_list(self, value, where):
        keys = []
        for k, key in enumerate(self.array(value, f"{where}.keys")):
            at = f"{where}.keys[{k}]"
            self.keys(key, ("frame", "pos", "rot"), at)
            keys.append(Key(self.number(key["frame"], f"{at}.frame", -LAST_FRAME, LAST_FRAME),
                            self.vector(key["pos"], f"{at}.pos"),
                            self.rotation(key["rot"], f"{at}.rot")))
        return keys

    def nodes(self, value, feet, body):
        """The upper body's node tracks, checked as the engine's reader
        checks them (engine/ff_walk_read.c): at most MAX_NODES, none empty;
        each role known, one of each single role and in the roles' order;
        names valid and unique among the feet, the body and the nodes; an
        arm's side, at most MAX_ARMS arms; a knee's foot one of the walk's
        feet, in the feet's order."""
        nodes = self.array(value, "nodes")
        if len(nodes) > MAX_NODES:
            self.fail("nodes", f"{len(nodes)} entries, more than the limit of {MAX_NODES}")
        if not nodes:
            self.fail("nodes", "empty (a walk without nodes leaves it out)")
        taken = set(feet) | {body}
        out, arms, last_foot, previous = [], 0, -1, None
        for n, record in enumerate(nodes):
            at = f"nodes[{n}]"
            if not isinstance(record, dict):
                self.fail(at, "expected an object")
            role = record.get("role")
            if not (isinstance(role, str) and role in NODE_ROLES):
                self.fail(f"{at}.role", "expected pelvis, chest, head, shoulders, tail, arm or "
                          "knee")
            rank = NODE_ROLES.index(role)
            if previous is not None and (rank < previous
                                         or (rank == previous and role in SINGLE_ROLES)):
                self.fail(f"{at}.role", f"'{role}' out of order (one of each, pelvis, chest, "
                          "head, shoulders, tail, then the arms and the knees)")
            previous = rank
            extra = {"arm": ("side",), "knee": ("foot",)}.get(role, ())
            self.keys(record, ("name", "role") + extra + ("keys",), at)
            name = self.string(record["name"], f"{at}.name")
            if not is_valid_name(name):
                self.fail(f"{at}.name", f"'{name[:80]}' is not a valid name (1 to 63 letters, "
                          "digits, '_', ':' or '|', not starting with a digit)")
            if name in taken:
                self.fail(f"{at}.name", f"'{name}' already names a foot, the body or a node")
            taken.add(name)
            side = foot = None
            if role == "arm":
                side = record["side"]
                if side not in ("left", "right") or not isinstance(side, str):
                    self.fail(f"{at}.side", 'expected "left" or "right"')
                arms += 1
                if arms > MAX_ARMS:
                    self.fail(at, f"more than {MAX_ARMS} arms")
            if role == "knee":
                foot = record["foot"]
                if not (isinstance(foot, str) and foot in feet):
                    self.fail(f"{at}.foot", "expected the name of one of the feet")
                index = len(feet) - 1 - feet[::-1].index(foot)  # the engine's: the last
                if index <= last_foot:
                    self.fail(f"{at}.foot", f"'{foot}' out of order (the knees come in the "
                              "feet's order, one each)")
                last_foot = index
            out.append(NodeTrack(name, self.key_list(record["keys"], at), role, side, foot))
        return out


@dataclass
class Walk:
    """A generated walk: the steps (foot contacts), a track of keys per foot
    and one for the body, and the warnings, as in docs/walk-format.md.

    ``walk.foot("L_foot")`` is one foot's Track; a natural walk whose rig
    declares upper-body nodes has a ``NodeTrack`` for each in ``nodes`` (in
    the rig's order: pelvis, chest, head, shoulders, tail, the arms, the
    knees; an empty list otherwise), ``walk.node("L_arm")`` one of them.
    ``walk.tracks()`` lists every track: the feet's, the body's, then the
    nodes'. ``walk.to_json()`` is the engine's JSON text of it, byte for
    byte (with no "nodes" key when there are none).
    """
    terrain: str
    rig: str
    fps: float
    start_frame: float
    end_frame: float
    steps_done: int
    steps: list
    feet: list
    body: Track
    warnings: list = field(default_factory=list)
    rotation_order: str = "xyz"
    #: "natural" (played back linearly, within key_tolerance of the engine's
    #: path) or "thesis" (the DCC interpolates)
    style: str = "thesis"
    key_tolerance: float = None
    #: (natural) the upper body's NodeTracks, in the rig's order
    nodes: list = field(default_factory=list)

    @classmethod
    def from_json(cls, text, name="walk"):
        """A walk from its JSON text (str or bytes), checked field by field;
        errors name ``name`` and the field."""
        root = jsontext.load(text, name)
        r = _Reader(name)
        r.keys(root, _TOP, "", optional=_STYLE + ("nodes",))
        style, key_tolerance = "thesis", None
        if "style" in root:
            if root["style"] != "natural":
                r.fail("style", 'expected "natural"')
            if root.get("interpolation") != "linear":
                r.fail("interpolation", 'expected "linear"')
            key_tolerance = r.number(root.get("key_tolerance"), "key_tolerance")
            if not 0 <= key_tolerance <= 1000:
                r.fail("key_tolerance", f"{key_tolerance:.9g} is outside [0, 1000]")
            style = "natural"
        elif "interpolation" in root or "key_tolerance" in root:
            r.fail("interpolation, key_tolerance", "only in a walk with a style")
        if root["format"] != "footfall.walk":
            r.fail("format", 'expected "footfall.walk"')
        if not (jsontext.is_number(root["version"]) and root["version"] == 1):
            r.fail("version", "this build reads walk version 1")
        steps_done = root["steps_done"]
        if not isinstance(steps_done, int) or isinstance(steps_done, bool):
            r.fail("steps_done", "expected an integer")
        if root["rotation_order"] != "xyz":
            r.fail("rotation_order", 'expected "xyz"')
        steps = []
        for s, step in enumerate(r.array(root["steps"], "steps")):
            at = f"steps[{s}]"
            r.keys(step, _STEP, at)
            vectors = [r.vector(step[k], f"{at}.{k}", 1.001 if k.startswith("normal") else
                                COORD_LIMIT) for k in _VECTORS]
            steps.append(Step(r.string(step["foot"], f"{at}.foot"),
                              r.string(step["group"], f"{at}.group"), *vectors,
                              r.number(step["start_frame"], f"{at}.start_frame", -LAST_FRAME,
                                       LAST_FRAME),
                              r.number(step["end_frame"], f"{at}.end_frame", -LAST_FRAME,
                                       LAST_FRAME)))
        feet = [r.track(t, f"feet[{f}]") for f, t in enumerate(r.array(root["feet"], "feet"))]
        body = r.track(root["body"], "body")
        nodes = r.nodes(root["nodes"], [t.name for t in feet], body.name) \
            if "nodes" in root else []
        warnings = [r.string(w, f"warnings[{i}]")
                    for i, w in enumerate(r.array(root["warnings"], "warnings"))]
        return cls(terrain=r.string(root["terrain"], "terrain"),
                   rig=r.string(root["rig"], "rig"),
                   fps=r.number(root["fps"], "fps", 1, 1000),
                   start_frame=r.number(root["start_frame"], "start_frame", -LAST_FRAME,
                                        LAST_FRAME),
                   end_frame=r.number(root["end_frame"], "end_frame", -LAST_FRAME, LAST_FRAME),
                   steps_done=steps_done, steps=steps, feet=feet,
                   body=body, warnings=warnings, style=style, key_tolerance=key_tolerance,
                   nodes=nodes)

    @classmethod
    def load(cls, path):
        """A walk JSON file; errors name the path."""
        try:
            data = Path(path).read_bytes()
        except OSError as e:
            raise FootfallError("io_error", f"{path}: {e.strerror}") from None
        return cls.from_json(data, str(path))

    def foot(self, name):
        """The Track of the foot called ``name`` (KeyError when there is none)."""
        for track in self.feet:
            if track.name == name:
                return track
        raise KeyError(name)

    def node(self, name):
        """The NodeTrack of the upper-body node called ``name`` (KeyError
        when there is none)."""
        for track in self.nodes or ():
            if track.name == name:
                return track
        raise KeyError(name)

    def tracks(self):
        """Every track, in the file's order: the feet's (in the rig's
        order), the body's, then the upper body's nodes' (NodeTracks; none
        in a thesis walk or for a rig without nodes). Each is a node of the
        scene to key."""
        return list(self.feet) + [self.body] + list(self.nodes or ())

    def to_json(self):
        """The walk as the engine writes it (``ff_write_json``), as text.

        A walk made or changed in code is checked as it is written: what a
        reader of walks would refuse (a number that is not one, or not
        finite at float32, an angle past ``EULER_LIMIT`` at float32, a
        vector not of 3 numbers, ``steps_done`` not a whole number, a
        rotation order but ``xyz``, text that is not Unicode, a track that
        is not a Track) raises
        ``FootfallError("bad_input", "walk: FIELD: what")``. A key may be a
        ``Key`` or any (frame, pos, rot) triple.
        """
        _Writing(self).head()
        try:
            text = self._text()
            text.encode("utf-8")  # a lone surrogate would fail the file, not here
        except (TypeError, ValueError, AttributeError, IndexError, struct.error) as e:
            _Writing(self).everything()  # raises, naming the field
            raise FootfallError("bad_input", f"walk: cannot be written ({e})") from None
        if "null" in text:  # a number not finite at float32 (or the word in a string)
            _Writing(self).everything()
        return text

    def _text(self):
        s = jsontext.json_string
        n = format_walk_number

        def vector(v):
            x, y, z = v
            return f"[{n(x)}, {n(y)}, {n(z)}]"

        def rotation(v):
            x, y, z = v
            if not (abs(x) <= EULER_LIMIT and abs(y) <= EULER_LIMIT and abs(z) <= EULER_LIMIT) \
                    and not all(abs(f32(c)) <= EULER_LIMIT for c in v):
                raise ValueError("an angle past EULER_LIMIT")  # _Writing names it
            return vector(v)

        def track(t):
            if not t.keys:
                return '"keys": []'
            keys = ",\n".join(f'      {{"frame": {n(k[0])}, "pos": {vector(k[1])}, '
                              f'"rot": {rotation(k[2])}}}' for k in t.keys)
            return f'"keys": [\n{keys}\n    ]'

        out = ['{\n  "format": "footfall.walk",\n  "version": 1,\n  "terrain": ', s(self.terrain),
               ',\n  "rig": ', s(self.rig), ',\n  "fps": ', n(self.fps),
               ',\n  "start_frame": ', n(self.start_frame), ',\n  "end_frame": ', n(self.end_frame),
               ',\n  "steps_done": %d,\n  "rotation_order": "xyz",' % operator.index(self.steps_done)]
        if self.style == "natural":
            out += ['\n  "style": "natural",\n  "interpolation": "linear",\n  "key_tolerance": ',
                    n(self.key_tolerance), ","]
        out.append('\n  "steps": [')
        out.append(",".join(
            f'\n    {{"foot": {s(p.foot)}, "group": {s(p.group)}, "start": {vector(p.start)}, '
            f'"mid": {vector(p.mid)}, "end": {vector(p.end)}, '
            f'"normal_start": {vector(p.normal_start)}, "normal_end": {vector(p.normal_end)}, '
            f'"start_frame": {n(p.start_frame)}, "end_frame": {n(p.end_frame)}}}'
            for p in self.steps))
        out.append('\n  ],\n  "feet": [' if self.steps else '],\n  "feet": [')
        out.append(",".join(f'\n    {{"name": {s(t.name)}, {track(t)}}}' for t in self.feet))
        out += ['\n  ],\n  "body": {"name": ', s(self.body.name), ", ", track(self.body)]
        if self.nodes:
            out.append('},\n  "nodes": [')
            out.append(",".join(
                f'\n    {{"name": {s(t.name)}, "role": "{t.role}", '
                + (f'"side": "{t.side}", ' if t.role == "arm" else "")
                + (f'"foot": {s(t.foot)}, ' if t.role == "knee" else "")
                + f"{track(t)}}}" for t in self.nodes))
            out.append('\n  ],\n  "warnings": [')
        else:
            out.append('},\n  "warnings": [')
        out.append(",".join("\n    " + s(w) for w in self.warnings))
        out.append("\n  ]\n}\n" if self.warnings else "]\n}\n")
        return "".join(out)

    def save(self, path):
        """Write ``to_json()`` to ``path``, whole or not at all."""
        write_file(path, [self.to_json().encode("utf-8")])


class _Writing:
    """The checks of a walk about to be written, naming the field (only run
    in full when writing failed: the text is made first, quickly)."""

    def __init__(self, walk):
        self.walk = walk

    def fail(self, where, what):
        raise FootfallError("bad_input", f"walk: {where}: {what}")

    def head(self):
        """The checks writing would not catch by failing."""
        w = self.walk
        if w.rotation_order != "xyz":
            self.fail("rotation_order", f"{w.rotation_order!r}: only xyz is written")
        if isinstance(w.steps_done, bool):
            self.fail("steps_done", "expected a whole number")
        for key in ("steps", "feet", "warnings"):
            self.items(getattr(w, key), key)
        if w.nodes is not None:
            self.node_fields(self.items(w.nodes, "nodes"))

    def node_fields(self, nodes):
        """What a reader of walks checks of each node but its keys: a
        NodeTrack, its role (one of each single role, in the roles' order),
        an arm's side, a knee's foot one of the walk's feet."""
        feet = [getattr(t, "name", None) for t in self.walk.feet]
        previous = None
        for n, node in enumerate(nodes):
            at = f"nodes[{n}]"
            if not isinstance(node, NodeTrack):
                self.fail(at, "expected a NodeTrack")
            if not (isinstance(node.role, str) and node.role in NODE_ROLES):
                self.fail(f"{at}.role", f"{node.role!r} is not one of {', '.join(NODE_ROLES)}")
            rank = NODE_ROLES.index(node.role)
            if previous is not None and (rank < previous
                                         or (rank == previous and node.role in SINGLE_ROLES)):
                self.fail(f"{at}.role", f"'{node.role}' out of order (one of each, pelvis, "
                          "chest, head, shoulders, tail, then the arms and the knees)")
            previous = rank
            if node.role == "arm" and node.side not in ("left", "right"):
                self.fail(f"{at}.side", f"{node.side!r}: an arm's is \"left\" or \"right\"")
            if node.role != "arm" and node.side is not None:
                self.fail(f"{at}.side", "only an arm has a side")
            if node.role == "knee" and not (isinstance(node.foot, str) and node.foot in feet):
                self.fail(f"{at}.foot", f"{node.foot!r} is not one of the walk's feet")
            if node.role != "knee" and node.foot is not None:
                self.fail(f"{at}.foot", "only a knee has a foot")

    def items(self, value, where):
        """A list's items (a string is not a list of its characters)."""
        if isinstance(value, (str, bytes, dict)) or not hasattr(value, "__iter__"):
            self.fail(where, "expected a list")
        return value

    def everything(self):
        w = self.walk
        self.text(w.terrain, "terrain")
        self.text(w.rig, "rig")
        for key in ("fps", "start_frame", "end_frame"):
            self.number(getattr(w, key), key)
        try:
            operator.index(w.steps_done)
        except TypeError:
            self.fail("steps_done", "expected a whole number")
        for i, step in enumerate(self.items(w.steps, "steps")):
            at = f"steps[{i}]"
            if not isinstance(step, Step):
                self.fail(at, "expected a Step")
            self.text(step.foot, f"{at}.foot")
            self.text(step.group, f"{at}.group")
            for key in _VECTORS:
                self.vector(getattr(step, key), f"{at}.{key}")
            self.number(step.start_frame, f"{at}.start_frame")
            self.number(step.end_frame, f"{at}.end_frame")
        for f, track in enumerate(self.items(w.feet, "feet")):
            self.track(track, f"feet[{f}]")
        self.track(w.body, "body")
        for n, node in enumerate(w.nodes or ()):
            self.track(node, f"nodes[{n}]")
        for i, warning in enumerate(self.items(w.warnings, "warnings")):
            self.text(warning, f"warnings[{i}]")

    def text(self, value, where):
        if not isinstance(value, str):
            self.fail(where, "expected a string")
        try:
            value.encode("utf-8")
        except UnicodeEncodeError as e:
            self.fail(where, f"character {e.start} is not Unicode text (a lone surrogate)")

    def number(self, value, where):
        if hasattr(value, "item") and getattr(value, "ndim", 1) == 0:
            value = value.item()  # a numpy scalar
        if not jsontext.is_number(value):
            self.fail(where, "expected a number")
        if not math.isfinite(f32(value)):
            self.fail(where, f"{value!r} is not finite as a float32")

    def vector(self, value, where):
        if isinstance(value, (str, bytes, dict)) or not hasattr(value, "__len__") \
                or len(value) != 3:
            self.fail(where, "expected (x, y, z)")
        for i, item in enumerate(value):
            self.number(item, f"{where}[{i}]")

    def rotation(self, value, where):
        self.vector(value, where)
        for i, item in enumerate(value):
            if hasattr(item, "item") and getattr(item, "ndim", 1) == 0:
                item = item.item()
            if abs(f32(item)) > EULER_LIMIT:
                self.fail(f"{where}[{i}]", f"{item!r} is past ±{EULER_LIMIT} degrees "
                          "(EULER_LIMIT), which readers of walks refuse")

    def track(self, track, where):
        if not isinstance(track, Track):
            self.fail(where, "expected a Track")
        self.text(track.name, f"{where}.name")
        for k, key in enumerate(self.items(track.keys, f"{where}.keys")):
            if isinstance(key, (str, bytes, dict)) or not hasattr(key, "__len__") \
                    or len(key) != 3:
                self.fail(f"{where}.keys[{k}]", "expected a Key(frame, pos, rot)")
            self.number(key[0], f"{where}.keys[{k}].frame")
            self.vector(key[1], f"{where}.keys[{k}].pos")
            self.rotation(key[2], f"{where}.keys[{k}].rot")
