"""A recording stand-in for the Maya commands the Footfall scripts call,
for melrun.Interpreter: a small scene (transforms with world matrices and
keyable channels, IK handles, locators, analytic NURBS surfaces, polygon
meshes), animation keys and tangents in metres and degrees, Maya's current
units, an undo queue with chunks, and the interface controls as a table of
their values (so a test can fill in a panel and press its buttons).

What it records is what the tests look at: keys, tangents, dialogs shown,
nodes made and moved, undo items. Flags are taken by their long or short
names (maya_commands.txt pairs them), as Maya takes them. Curves are played
back (Maya.played) only where their tangents are linear. It is not Maya: it
models only what the scripts ask of Maya, as Maya's command reference
documents it.
"""

import math
import os

from melrun import Flag, MelArray, MelError, convert, mel_str

METRES = {"mm": 0.001, "cm": 0.01, "m": 1.0, "km": 1000.0, "in": 0.0254, "ft": 0.3048,
          "yd": 0.9144, "mi": 1609.344}
CHANNELS = ("translateX", "translateY", "translateZ", "rotateX", "rotateY", "rotateZ")
IDENTITY = [1.0, 0, 0, 0, 0, 1.0, 0, 0, 0, 0, 1.0, 0, 0, 0, 0, 1.0]

# Values each flag takes, where it is not one (create and edit mode; in
# query mode flags take none). Keyed by flag, or by (command, flag).
ARITY = {
    "query": 0, "edit": 0, "exists": 0, "long": 0, "selection": 0, "worldSpace": 0,
    "relative": 0, "force": 0, "skipSelect": 0, "isDestination": 0, "endProgress": 0,
    "isCancelled": 0, "openChunk": 0, "closeChunk": 0, "shapes": 0, "noIntermediate": 0,
    "fullPath": 0, "parent": 0, "path": 0, "children": 0, "matrix": 0, "userTmpDir": 0,
    "windows": 0, "rootDirectory": 0, "minTime": 0, "faceToVertex": 0, "axis": 0,
    "translation": 3, "aimVector": 3, "upVector": 3, "worldUpVector": 3, "widthHeight": 2,
    "labelArray2": 2, "tabLabel": 2, ("getAttr", "lock"): 0, ("keyTangent", "lock"): 1,
    ("listRelatives", "type"): 1, "objectsOnly": 0, "allDescendents": 0, "rotatePivot": 0,
    ("getAttr", "size"): 0,
}

# What Maya's interface commands give back in query mode, by the flag
# asked: a float field's value is a float, an int field's an int, and so on
# (a test may fill a field with any Python value; Maya would have converted
# it when the artist typed it).
QUERY_TYPES = {
    ("floatFieldGrp", "value1"): "float", ("floatFieldGrp", "value2"): "float",
    ("intFieldGrp", "value1"): "int", ("intFieldGrp", "value2"): "int",
    ("checkBoxGrp", "value1"): "int", ("radioButtonGrp", "select"): "int",
    ("textFieldGrp", "text"): "string", ("textFieldButtonGrp", "text"): "string",
    ("optionMenuGrp", "value"): "string", ("text", "label"): "string",
}


def _long_names(path=os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                  "maya_commands.txt")):
    """{command: {short flag: long flag}} from the commands list melcheck
    checks the scripts against, whose flags come in (long, short) pairs: the
    stand-in takes either name, as Maya does (`-itt linear` is
    `-inTangentType linear`)."""
    names = {}
    with open(path) as f:
        for raw in f:
            words = raw.split("#", 1)[0].split()
            if not words:
                continue
            if len(words) % 2 == 0:
                raise ValueError(f"{path}: {raw.strip()!r}: flags must come in (long, short) "
                                 f"pairs")
            names[words[0]] = {short: long for long, short in zip(words[1::2], words[2::2])}
    return names


LONG_NAMES = _long_names()


def long_flags(command, args):
    """The arguments with every short flag name of `command` made long."""
    names = LONG_NAMES.get(command, {})
    return [Flag(names.get(a.name, a.name)) if isinstance(a, Flag) else a for a in args]


def _arity(command):
    table = {}
    for key, value in ARITY.items():
        if isinstance(key, tuple):
            if key[0] == command:
                table[key[1]] = value
        else:
            table.setdefault(key, value)
    return table


class Node:
    def __init__(self, name, type_, parent=None, matrix=None):
        self.name = name
        self.type = type_
        self.parent = parent
        self.matrix = list(matrix or IDENTITY)      # world matrix, scene units
        self.pivot = [0.0, 0.0, 0.0]                # rotate pivot from translate, world
        self.attrs = {}
        self.locked = set()
        self.drivers = {}                           # channel -> (node, node type)
        if type_ in ("transform", "ikHandle", "joint"):
            for channel in CHANNELS:
                self.attrs[channel] = 0.0
            self.attrs["rotateOrder"] = 0


class Surface:
    """An analytic NURBS surface: point(u, v) in scene units, world space."""

    def __init__(self, name, point, range_u=(0.0, 1.0), range_v=(0.0, 1.0), form=(0, 0),
                 keep=None):
        self.name = name
        self.point = point
        self.range_u = range_u
        self.range_v = range_v
        self.form = form
        self.keep = keep            # keep(u, v): inside what the trims keep; None: untrimmed

    def tessellate(self, cells=24):
        """A polygon copy as nurbsToPoly makes it: quads of a parameter grid,
        only where the trims keep the surface."""
        (u0, u1), (v0, v1) = self.range_u, self.range_v
        points = [self.point(u0 + (u1 - u0) * i / cells, v0 + (v1 - v0) * j / cells)
                  for i in range(cells + 1) for j in range(cells + 1)]
        faces = []
        for i in range(cells):
            for j in range(cells):
                u = u0 + (u1 - u0) * (i + 0.5) / cells
                v = v0 + (v1 - v0) * (j + 0.5) / cells
                if self.keep is None or self.keep(u, v):
                    a = i * (cells + 1) + j
                    faces.append([a, a + 1, a + cells + 2, a + cells + 1])
        return points, faces

    def normal(self, u, v):
        h = 1e-6
        pu = [(a - b) / (2 * h) for a, b in zip(self.point(u + h, v), self.point(u - h, v))]
        pv = [(a - b) / (2 * h) for a, b in zip(self.point(u, v + h), self.point(u, v - h))]
        n = [pu[1] * pv[2] - pu[2] * pv[1], pu[2] * pv[0] - pu[0] * pv[2],
             pu[0] * pv[1] - pu[1] * pv[0]]
        length = math.sqrt(sum(c * c for c in n))
        return [c / length for c in n] if length > 1e-12 else [0.0, 0.0, 0.0]

    def isoparm_length(self, direction, value, pieces=400):
        """The length of the isoparm `direction[value]`: u[...] runs along V."""
        low, high = self.range_v if direction == "u" else self.range_u
        total = 0.0
        previous = None
        for i in range(pieces + 1):
            t = low + (high - low) * i / pieces
            p = self.point(value, t) if direction == "u" else self.point(t, value)
            if previous is not None:
                total += math.dist(p, previous)
            previous = p
        return total


class Mesh:
    def __init__(self, name, points, faces):
        self.name = name
        self.points = points         # [(x, y, z)] world space, scene units
        self.faces = faces           # [[vertex index, ...]]


class Maya:
    """The stand-in, installed into an Interpreter's commands."""

    def __init__(self, interpreter, tmpdir):
        self.it = interpreter
        self.tmpdir = tmpdir
        self.nodes = {}
        self.surfaces = {}
        self.meshes = {}
        self.infos = {}              # pointOnSurfaceInfo -> its attributes
        self.selection = []
        self.units = {"linear": "cm", "angle": "deg", "time": "film"}
        self.current_time = 1.0
        self.keys = {}               # (node, channel) -> {time: value in metres / degrees}
        self.tangents = {}           # (node, channel, time) -> {"in", "out", "lock"}
        self.undo_queue = []
        self.chunks = []
        self.undo_on = True
        self.set_keyframe_calls = 0
        self.fail_after = {}         # command -> calls that succeed before it fails
        self.calls = {}              # command -> how many times it was called
        self.progress_open = False
        self.dialogs = []
        self.dialog_answers = []
        self.file_dialog_answers = []
        self.controls = {}
        self.control_order = []
        self.last_option_menu = None
        self.constraints = []
        self.made = []
        self.counter = 0
        self.playback = [1.0, 120.0]
        commands = {
            "objExists": self.objExists, "ls": self.ls, "attributeQuery": self.attributeQuery,
            "getAttr": self.getAttr, "setAttr": self.setAttr, "currentUnit": self.currentUnit,
            "undoInfo": self.undoInfo, "undo": self.undo, "setKeyframe": self.setKeyframe,
            "keyTangent": self.keyTangent, "nodeType": self.nodeType,
            "connectionInfo": self.connectionInfo, "listConnections": self.listConnections,
            "listRelatives": self.listRelatives, "xform": self.xform,
            "currentTime": self.currentTime, "spaceLocator": self.spaceLocator,
            "parent": self.parent, "normalConstraint": self.normalConstraint,
            "delete": self.delete, "createNode": self.createNode,
            "connectAttr": self.connectAttr, "duplicateCurve": self.duplicateCurve,
            "arclen": self.arclen, "polyInfo": self.polyInfo,
            "progressWindow": self.progressWindow, "upAxis": lambda a: "y",
            "workspace": lambda a: self.tmpdir.rstrip("/") + "/",
            "playbackOptions": self.playbackOptions, "confirmDialog": self.confirmDialog,
            "fileDialog2": self.fileDialog2, "nurbsToPoly": self.nurbsToPoly,
        }
        for name in ("window", "deleteUI", "showWindow", "tabLayout", "frameLayout",
                     "columnLayout", "setParent", "text", "textFieldGrp", "textFieldButtonGrp",
                     "floatFieldGrp", "intFieldGrp", "optionMenuGrp", "menuItem",
                     "checkBoxGrp", "radioButtonGrp", "button"):
            commands[name] = self._control(name)
        for name, command in commands.items():
            interpreter.commands[name] = self._guarded(name, command)

    def _guarded(self, name, command):
        """A command that counts its calls, and fails when a test said so
        (fail_after[name] calls succeed first), as Maya refusing it would.
        Its flags reach it by their long names, whichever name was used."""
        def run(args):
            args = long_flags(name, args)
            self.calls[name] = self.calls.get(name, 0) + 1
            left = self.fail_after.get(name)
            if left is not None:
                if left <= 0:
                    raise MelError(f"{name}: the stand-in was told to fail here")
                self.fail_after[name] = left - 1
            return command(args)
        return run

    # -- building a scene in a test

    def add_node(self, name, type_="transform", translation=(0.0, 0.0, 0.0), matrix=None,
                 parent=None):
        m = list(matrix or IDENTITY)
        m[12:15] = translation
        node = Node(name, type_, parent, m)
        for axis, channel in enumerate(CHANNELS[:3]):
            if channel in node.attrs:
                node.attrs[channel] = float(translation[axis])
        self.nodes[name] = node
        return node

    def drive(self, node, channel, driver, type_):
        """Connect a node of type_ (a constraint, an animation curve) into a
        channel."""
        self.nodes[driver] = Node(driver, type_)
        self.nodes[node].drivers[channel] = (driver, type_)

    def add_surface(self, surface, parent=None):
        self.surfaces[surface.name] = surface
        self.add_shape(surface.name, "nurbsSurface", parent)

    def add_mesh(self, mesh, parent=None):
        self.meshes[mesh.name] = mesh
        self.add_shape(mesh.name, "mesh", parent)

    def add_shape(self, name, type_, parent):
        """A shape, under the transform `parent` (made when missing) or at
        the top (a test may select a shape itself)."""
        if parent is not None and parent not in self.nodes:
            self.add_node(parent)
        self.nodes[name] = Node(name, type_, parent)

    def descendants(self, name):
        found = []
        for node in self.nodes.values():
            up = node.parent
            while up is not None:
                if up == name:
                    found.append(node.name)
                    break
                up = self.nodes[up].parent if up in self.nodes else None
        return found

    def metres(self):
        return METRES[self.units["linear"]]

    # -- undo

    def record(self, undo_action):
        if not self.undo_on:
            return
        if self.chunks:
            self.chunks[-1].append(undo_action)
        else:
            self.undo_queue.append([undo_action])

    def undo(self, args):
        if self.chunks:
            raise MelError("undo: Undo is temporarily unavailable (an undo chunk is open)")
        if not self.undo_queue:
            raise MelError("undo: there are no more commands to undo")
        item = self.undo_queue.pop()
        for action in reversed(item):
            action()

    def undoInfo(self, args):
        flags, _ = self.it.split(args, _arity("undoInfo"))
        if "query" in flags:
            if "state" in flags:
                return int(self.undo_on)
            raise MelError(f"undoInfo {args!r}")
        if "openChunk" in flags:
            self.chunks.append([])
            return None
        if "closeChunk" in flags:
            if not self.chunks:
                raise MelError("undoInfo -closeChunk with no chunk open")
            chunk = self.chunks.pop()
            if chunk and self.undo_on:
                if self.chunks:
                    self.chunks[-1].extend(chunk)
                else:
                    self.undo_queue.append(chunk)
            return None
        if "stateWithoutFlush" in flags:
            self.undo_on = bool(convert(flags["stateWithoutFlush"][0], "int"))
            return None
        if "state" in flags:
            self.undo_on = bool(convert(flags["state"][0], "int"))
            if not self.undo_on:
                self.undo_queue.clear()
            return None
        raise MelError(f"undoInfo {args!r}")

    # -- nodes and attributes

    def node(self, name):
        name = mel_str(name)
        if name not in self.nodes:
            raise MelError(f"No object matches name: {name}")
        return self.nodes[name]

    def plug(self, text):
        text = mel_str(text)
        if "." not in text:
            raise MelError(f"{text} is not a plug")
        name, attr = text.split(".", 1)
        return name, attr

    def objExists(self, args):
        return int(mel_str(args[0]) in self.nodes or mel_str(args[0]) in self.infos)

    def ls(self, args):
        flags, positional = self.it.split(args, _arity("ls"))
        if "selection" in flags:
            selected = list(self.selection)
            if "objectsOnly" in flags:
                selected = [name.split(".", 1)[0] for name in selected]
            return MelArray("string", selected)
        names = []
        for pattern in positional:
            pattern = mel_str(pattern)
            names += [n for n in self.nodes if n == pattern or n.endswith("|" + pattern)]
        return MelArray("string", names)

    def nodeType(self, args):
        name = mel_str(args[0])
        if name in self.infos:
            return "pointOnSurfaceInfo"
        return self.node(name).type

    def attributeQuery(self, args):
        flags, positional = self.it.split(args, _arity("attributeQuery"))
        node = self.node(flags["node"][0])
        return int(mel_str(positional[0]) in node.attrs)

    def getAttr(self, args):
        flags, positional = self.it.split(args, _arity("getAttr"))
        name, attr = self.plug(positional[0])
        if name in self.infos:
            return self.info_value(name, attr)
        if name in self.surfaces:
            surface = self.surfaces[name]
            if "size" in flags:
                if attr != "trimFace":
                    raise MelError(f"getAttr -size {name}.{attr}: not in the stand-in")
                return int(surface.keep is not None)
            values = {"minMaxRangeU": list(surface.range_u), "minMaxRangeV": list(surface.range_v),
                      "formU": surface.form[0], "formV": surface.form[1]}
            value = values[attr]
            return MelArray("float", value) if isinstance(value, list) else value
        node = self.node(name)
        if attr not in node.attrs:
            raise MelError(f"No attribute {attr} on {name}")
        if "lock" in flags:
            return int(attr in node.locked)
        return node.attrs[attr]

    def setAttr(self, args):
        name, attr = self.plug(args[0])
        if name in self.infos:
            if attr not in ("parameterU", "parameterV", "turnOnPercentage"):
                raise MelError(f"setAttr: {name}.{attr} is not an input of pointOnSurfaceInfo")
            info = self.infos[name]
            before = info.get(attr)
            info[attr] = convert(args[1], "float")
            self.record(lambda: info.__setitem__(attr, before))
            return None
        node = self.node(name)
        if attr in node.locked:
            raise MelError(f"The attribute '{name}.{attr}' is locked")
        node.attrs[attr] = args[1]
        return None

    def connectionInfo(self, args):
        flags, positional = self.it.split(args, _arity("connectionInfo"))
        name, attr = self.plug(positional[0])
        return int(attr in self.node(name).drivers)

    def listConnections(self, args):
        flags, positional = self.it.split(args, _arity("listConnections"))
        name, attr = self.plug(positional[0])
        driver = self.node(name).drivers.get(attr)
        return MelArray("string", [driver[0]] if driver else [])

    def listRelatives(self, args):
        flags, positional = self.it.split(args, _arity("listRelatives"))
        name = mel_str(positional[0])
        if "parent" in flags:
            parent = self.node(name).parent
            return MelArray("string", [parent] if parent else [])
        if "shapes" in flags:
            return MelArray("string", [n.name for n in self.nodes.values()
                                       if n.parent == name and n.type in ("nurbsSurface", "mesh")])
        if "allDescendents" in flags:
            kind = mel_str(flags["type"][0]) if "type" in flags else None
            return MelArray("string", [n for n in self.descendants(name)
                                       if kind is None or self.nodes[n].type == kind])
        if "children" in flags:
            kind = mel_str(flags["type"][0]) if "type" in flags else None
            return MelArray("string", [n.name for n in self.nodes.values()
                                       if n.parent == name and (kind is None or n.type == kind)])
        raise MelError(f"listRelatives {args!r}")

    def xform(self, args):
        flags, positional = self.it.split(args, _arity("xform"))
        target = mel_str(positional[0])
        if "query" in flags:
            if target.endswith(".vtx[*]"):
                mesh = self.meshes[target[:-len(".vtx[*]")]]
                return MelArray("float", [c for p in mesh.points for c in p])
            node = self.node(target)
            if "matrix" in flags:
                return MelArray("float", node.matrix)
            if "translation" in flags:
                return MelArray("float", node.matrix[12:15])
            if "rotatePivot" in flags:
                return MelArray("float", [t + p for t, p in zip(node.matrix[12:15], node.pivot)])
            raise MelError(f"xform {args!r}")
        if "translation" in flags:
            node = self.node(target)
            before = list(node.matrix)
            before_attrs = dict(node.attrs)
            position = [convert(v, "float") for v in flags["translation"]]
            node.matrix[12:15] = position
            if "translateX" in node.attrs:
                for axis, channel in enumerate(CHANNELS[:3]):
                    node.attrs[channel] = position[axis]

            def restore():
                node.matrix[:] = before
                node.attrs.update(before_attrs)
            self.record(restore)
            return None
        raise MelError(f"xform {args!r}")

    def playbackOptions(self, args):
        """The playback range: queried (1 until set), or set and kept in
        self.playback as [min, max]."""
        if any(isinstance(a, Flag) and a.name == "query" for a in args):
            flags, _ = self.it.split(args, _arity("playbackOptions"))
            return self.playback[0] if "minTime" in flags else self.playback[1]
        flags, _ = self.it.split(args, dict(_arity("playbackOptions"), minTime=1, maxTime=1))
        for flag, at in (("minTime", 0), ("maxTime", 1)):
            if flag in flags:
                self.playback[at] = convert(flags[flag][0], "float")
        return None

    def currentTime(self, args):
        flags, positional = self.it.split(args, _arity("currentTime"))
        if positional:
            self.current_time = convert(positional[0], "float")
        return self.current_time

    def currentUnit(self, args):
        flags, _ = self.it.split(args, _arity("currentUnit"))
        if "query" in flags:
            for kind in ("linear", "angle", "time"):
                if kind in flags:
                    return self.units[kind]
            raise MelError(f"currentUnit {args!r}")
        for kind in ("linear", "angle", "time"):
            if kind in flags:
                value = mel_str(flags[kind][0])
                if kind == "linear" and value not in METRES:
                    raise MelError(f"currentUnit: {value} is not a linear unit")
                before = self.units[kind]
                self.units[kind] = value
                self.record(lambda kind=kind, before=before: self.units.__setitem__(kind, before))
        return None

    # -- animation

    def setKeyframe(self, args):
        flags, positional = self.it.split(args, _arity("setKeyframe"))
        self.set_keyframe_calls += 1
        name = mel_str(positional[0])
        node = self.node(name)
        attr = mel_str(flags["attribute"][0])
        if attr not in node.attrs or attr in node.locked:
            raise MelError(f"setKeyframe: {name}.{attr} cannot be keyed")
        value = convert(flags["value"][0], "float")
        if attr.startswith("translate"):
            value *= self.metres()
        elif self.units["angle"] != "deg":
            value = math.degrees(value)
        time = convert(flags["time"][0], "float")
        if "inTangentType" not in flags or "outTangentType" not in flags:
            # Maya would use the scene's default tangents (a preference):
            # the scripts always say which they mean.
            raise MelError(f"setKeyframe {name}.{attr}: give -inTangentType and "
                           f"-outTangentType (the stand-in has no default tangents)")
        curve = self.keys.setdefault((name, attr), {})
        had = time in curve
        before = curve.get(time)
        curve[time] = value
        self.tangents[(name, attr, time)] = {"in": mel_str(flags["inTangentType"][0]),
                                             "out": mel_str(flags["outTangentType"][0]),
                                             "lock": True}

        def restore():
            if had:
                curve[time] = before
            else:
                del curve[time]
                self.tangents.pop((name, attr, time), None)
                if not curve:
                    del self.keys[(name, attr)]
        self.record(restore)
        return 1

    def keyTangent(self, args):
        flags, positional = self.it.split(args, _arity("keyTangent"))
        name = mel_str(positional[0])
        time = convert(flags["time"][0], "float")
        for attr in flags["attribute"]:
            key = (name, mel_str(attr), time)
            if key not in self.tangents:
                raise MelError(f"keyTangent: no key at {time} on {name}.{attr}")
            tangent = self.tangents[key]
            before = dict(tangent)
            if "lock" in flags:
                tangent["lock"] = bool(convert(flags["lock"][0], "int"))
            if "inTangentType" in flags:
                tangent["in"] = mel_str(flags["inTangentType"][0])
            if "outTangentType" in flags:
                tangent["out"] = mel_str(flags["outTangentType"][0])
            self.record(lambda tangent=tangent, before=before: tangent.update(before))
        return 1

    def key_count(self):
        return sum(len(curve) for curve in self.keys.values())

    def played(self, node, channel, frames):
        """One channel's curve at `frames`, as Maya plays keys whose facing
        tangents are linear: straight from key to key, held before the first
        and after the last (Maya's constant infinity). A segment with any
        other tangent on either side is not modelled here: asking for it
        raises, so a test cannot mistake a spline for the line it assumed."""
        curve = self.keys[(node, channel)]
        times = sorted(curve)
        for a, b in zip(times, times[1:]):
            out_side = self.tangents[(node, channel, a)]["out"]
            in_side = self.tangents[(node, channel, b)]["in"]
            if (out_side, in_side) != ("linear", "linear"):
                raise ValueError(f"{node}.{channel} from {a} to {b}: tangents {out_side} "
                                 f"and {in_side}, not linear: the stand-in plays only lines")
        values = []
        for frame in frames:
            if frame <= times[0] or frame >= times[-1]:
                values.append(curve[times[0] if frame <= times[0] else times[-1]])
                continue
            i = max(k for k, t in enumerate(times) if t <= frame)
            a, b = times[i], times[i + 1]
            t = (frame - a) / (b - a)
            values.append(curve[a] * (1 - t) + curve[b] * t)
        return values

    # -- making nodes

    def unique(self, name):
        """The name Maya gives a new node asked to be `name`: itself when
        free, else with its trailing number raised ("a_ffCentre1" taken:
        "a_ffCentre2"; "a_ffTarget" taken: "a_ffTarget1")."""
        if name not in self.nodes:
            return name
        stem = name.rstrip("0123456789")
        number = int(name[len(stem):] or 0) + 1
        while f"{stem}{number}" in self.nodes:
            number += 1
        return f"{stem}{number}"

    def make_node(self, name, type_, parent=None):
        """A new node, as a command makes it: undone by removing it."""
        self.nodes[name] = Node(name, type_, parent)
        self.made.append(name)
        self.record(lambda: self.nodes.pop(name, None))
        return self.nodes[name]

    def spaceLocator(self, args):
        flags, _ = self.it.split(args, _arity("spaceLocator"))
        name = self.unique(mel_str(flags.get("name", ["locator"])[0]))
        self.make_node(name, "transform")
        return MelArray("string", [name])

    def parent(self, args):
        flags, positional = self.it.split(args, _arity("parent"))
        child, parent = (mel_str(p) for p in positional)
        node = self.node(child)
        self.node(parent)
        before = node.parent
        node.parent = parent
        if "relative" in flags:
            node.matrix = list(self.node(parent).matrix)
        self.record(lambda: setattr(node, "parent", before))
        return MelArray("string", [child])

    def geometry(self, name):
        """True when `name` is a NURBS surface or mesh, or a transform over one."""
        if name not in self.nodes:
            return False
        if self.nodes[name].type in ("nurbsSurface", "mesh"):
            return True
        return any(n.parent == name and n.type in ("nurbsSurface", "mesh")
                   for n in self.nodes.values())

    def normalConstraint(self, args):
        flags, positional = self.it.split(args, _arity("normalConstraint"))
        names = []
        for p in positional:
            names += p.items if isinstance(p, MelArray) else [mel_str(p)]
        constrained = names[-1]
        for target in names[:-1]:
            if not self.geometry(target):
                raise MelError(f"normalConstraint: {target} is not a surface or mesh")
        self.node(constrained)
        self.constraints.append({"targets": names[:-1], "object": constrained,
                                 "flags": {k: [mel_str(v) for v in vs]
                                           for k, vs in flags.items()}})
        return MelArray("string", [constrained + "_normalConstraint1"])

    def delete(self, args):
        """Delete nodes, and every node under them (as Maya deletes a DAG
        node's children with it); undone by putting them back."""
        gone_nodes = {}
        gone_infos = {}
        for a in args:
            names = a.items if isinstance(a, MelArray) else [mel_str(a)]
            for name in names:
                name = mel_str(name)
                if name in self.infos:
                    gone_infos[name] = self.infos.pop(name)
                    continue
                self.node(name)
                for doomed in [name] + self.descendants(name):
                    if doomed in self.nodes:
                        gone_nodes[doomed] = self.nodes.pop(doomed)

        def restore():
            self.nodes.update(gone_nodes)
            self.infos.update(gone_infos)
        self.record(restore)
        return None

    # -- NURBS surfaces and meshes

    def createNode(self, args):
        flags, positional = self.it.split(args, _arity("createNode"))
        kind = mel_str(positional[0])
        if kind in ("network", "transform"):
            name = self.unique(mel_str(flags.get("name", [kind + "1"])[0]))
            self.make_node(name, kind)
            return name
        if kind != "pointOnSurfaceInfo":
            raise MelError(f"createNode {kind}: not in the stand-in")
        self.counter += 1
        name = f"pointOnSurfaceInfo{self.counter}"
        self.infos[name] = {"surface": None, "parameterU": 0.0, "parameterV": 0.0,
                            "turnOnPercentage": 0.0}
        self.record(lambda: self.infos.pop(name, None))
        return name

    def connectAttr(self, args):
        flags, positional = self.it.split(args, _arity("connectAttr"))
        source, destination = (mel_str(p) for p in positional)
        shape, attr = source.split(".", 1)
        info, input_ = destination.split(".", 1)
        if attr != "worldSpace[0]" or input_ != "inputSurface" or shape not in self.surfaces:
            raise MelError(f"connectAttr {source} {destination}: not in the stand-in")
        self.infos[info]["surface"] = shape
        self.record(lambda: self.infos.get(info, {}).__setitem__("surface", None))
        return None

    def info_value(self, info, attr):
        values = self.infos[info]
        surface = self.surfaces[values["surface"]]
        if values["turnOnPercentage"]:
            raise MelError("the stand-in samples surfaces by parameter only")
        u, v = values["parameterU"], values["parameterV"]
        if attr == "position":
            return MelArray("float", list(surface.point(u, v)))
        if attr == "normalizedNormal":
            return MelArray("float", surface.normal(u, v))
        raise MelError(f"getAttr {info}.{attr}: not in the stand-in")

    def duplicateCurve(self, args):
        flags, positional = self.it.split(args, _arity("duplicateCurve"))
        target = mel_str(positional[0])
        shape, isoparm = target.split(".", 1)
        direction, value = isoparm[0], float(isoparm[2:-1])
        self.counter += 1
        name = f"duplicatedCurve{self.counter}"
        self.make_node(name, "nurbsCurve")
        self.nodes[name].attrs["length"] = self.surfaces[shape].isoparm_length(direction, value)
        return MelArray("string", [name])

    def nurbsToPoly(self, args):
        """A polygon copy of a surface (only what its trims keep), in world
        space, under a new transform."""
        flags, positional = self.it.split(args, _arity("nurbsToPoly"))
        surface = self.surfaces[mel_str(positional[0])]
        self.counter += 1
        transform = self.unique(f"nurbsToPoly{self.counter}")
        shape = transform + "Shape"
        points, faces = surface.tessellate()
        self.make_node(transform, "transform")
        self.make_node(shape, "mesh", parent=transform)
        self.meshes[shape] = Mesh(shape, points, faces)
        return MelArray("string", [transform])

    def arclen(self, args):
        return self.node(args[0]).attrs["length"]

    def polyInfo(self, args):
        flags, positional = self.it.split(args, _arity("polyInfo"))
        mesh = self.meshes[mel_str(positional[0])[:-len(".f[*]")]]
        return MelArray("string", [f"FACE {i:6d}: " + "".join(f"{v:6d} " for v in face) + "\n"
                                   for i, face in enumerate(mesh.faces)])

    def progressWindow(self, args):
        flags, _ = self.it.split(args, _arity("progressWindow"))
        if "query" in flags:
            return 0
        if "endProgress" in flags:
            self.progress_open = False
        elif "edit" in flags:
            if not self.progress_open:
                raise MelError("progressWindow -edit: no progress window is open")
        else:
            if self.progress_open:
                raise MelError("progressWindow: a progress window is already open")
            self.progress_open = True
        return None

    # -- the interface

    def confirmDialog(self, args):
        flags, _ = self.it.split(args, _arity("confirmDialog"))
        record = {k: [mel_str(v) for v in vs] for k, vs in flags.items()}
        self.dialogs.append(record)
        if self.dialog_answers:
            return self.dialog_answers.pop(0)
        return record.get("button", ["OK"])[0]

    def fileDialog2(self, args):
        if self.file_dialog_answers:
            return MelArray("string", [self.file_dialog_answers.pop(0)])
        return MelArray("string", [])

    def _control(self, command):
        def handler(args):
            flags, positional = self.it.split(args, _arity(command))
            if command in ("setParent", "showWindow", "deleteUI"):
                return None
            name = mel_str(positional[-1]) if positional else None
            if "exists" in flags:
                return int(name in self.controls)
            if "query" in flags:
                control = self.controls.get(name)
                if control is None:
                    raise MelError(f"{command}: no control {name}")
                asked = [f for f in flags if f != "query"][0]
                if command == "optionMenuGrp" and asked == "value":
                    return control.get("value", control["items"][:1] or [""])[0]
                values = control.get(asked)
                if values is None:
                    # What Maya gives for a value never set: empty text, zero.
                    defaults = {"text": "", "label": "", "value1": 0, "value2": 0,
                                "select": 0, "enable": 1}
                    if asked not in defaults:
                        raise MelError(f"{command} -query -{asked} {name}: never set")
                    values = [defaults[asked]]
                kind = QUERY_TYPES.get((command, asked))
                if kind is None:
                    raise MelError(f"{command} -query -{asked}: not in the stand-in")
                if len(values) != 1:
                    raise MelError(f"{command} -query -{asked} {name}: holds {values!r}")
                return convert(values[0], kind)
            if "edit" in flags:
                control = self.controls.get(name)
                if control is None:
                    raise MelError(f"{command} -edit: no control {name}")
                for flag, values in flags.items():
                    if flag != "edit":
                        control[flag] = list(values)
                return None
            if command == "menuItem":
                self.controls[self.last_option_menu]["items"].append(mel_str(flags["label"][0]))
                return None
            if name is None:
                self.counter += 1
                name = f"{command}{self.counter}"
            control = {flag: list(values) for flag, values in flags.items()}
            control["type"] = command
            if command == "optionMenuGrp":
                control["items"] = []
                self.last_option_menu = name
            self.controls[name] = control
            self.control_order.append(name)
            return name
        return handler

    def set_field(self, name, flag, *values):
        """Fill in a control as the artist would."""
        if name not in self.controls:
            raise KeyError(f"no control {name}")
        self.controls[name][flag] = list(values)
