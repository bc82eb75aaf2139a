"""A strict reader of the USD ASCII subset Footfall writes, written from the
USD documentation (the .usda grammar: layer metadata, prims, typed
attributes, time samples; UsdGeomXformable's op order; UsdGeomPoints) and
not from Footfall's writer, for the export tests.

Why our own: Debian's Blender 3.4 is built without USD
(bpy.app.build_options.usd is False, there is no wm.usd_import), Debian has
no OpenUSD package, and PyPI's usd-core cannot be reached from here. So this
reader does what an importer would and refuses what USD would refuse:
anything outside the grammar below, a prim name that is not an identifier, a
name used twice under one parent, an op in xformOpOrder with no attribute, a
value of the wrong arity, time samples out of order or repeated.

    layer     := "#usda 1.0" [ "(" metadata* ")" ] prim*
    prim      := "def" [TypeName] "name" [ "(" metadata* ")" ] "{" (prim | attribute)* "}"
    attribute := ["uniform" | "custom"] type name ["." "timeSamples"] "=" value
                 [ "(" metadata* ")" ]
    value     := number | "string" | "(" value, ... ")" | "[" value, ... "]"
                 | "{" (number ":" value ",")* "}"   (time samples)
"""

import math
import re

IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
TOKEN = re.compile(r"""
    (?P<space>[ \t\r\n]+)
  | (?P<comment>\#[^\n]*)
  | (?P<string>"(?:[^"\\\n]|\\.)*")
  | (?P<number>[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)
  | (?P<name>[A-Za-z_][A-Za-z0-9_:.\[\]]*)
  | (?P<punct>[()\[\]{}=,:])
""", re.VERBOSE)
ARITY = {"double3": 3, "float3": 3, "point3f": 3, "normal3f": 3, "vector3f": 3, "double": 1,
         "float": 1, "token": 1}


class UsdaError(ValueError):
    pass


class Prim:
    def __init__(self, type_name, name, parent):
        self.type_name, self.name, self.parent = type_name, name, parent
        self.metadata, self.attributes, self.children = {}, {}, {}

    @property
    def path(self):
        return f"{self.parent.path if self.parent else ''}/{self.name}"


class Attribute:
    def __init__(self, type_name, uniform):
        self.type_name, self.uniform = type_name, uniform
        self.default = None
        self.samples = None  # [(time, value)] in increasing time
        self.metadata = {}


def _tokens(text):
    position, line = 0, 1
    while position < len(text):
        match = TOKEN.match(text, position)
        if not match:
            raise UsdaError(f"line {line}: unexpected {text[position:position + 20]!r}")
        kind = match.lastgroup
        if kind not in ("space", "comment"):
            yield kind, match.group(), line
        line += match.group().count("\n")
        position = match.end()
    yield "end", "", line


class _Parser:
    def __init__(self, text):
        if not text.startswith("#usda 1.0\n"):
            raise UsdaError("line 1: not a USD ASCII layer ('#usda 1.0')")
        self.tokens = list(_tokens(text[len("#usda 1.0\n"):]))
        self.at = 0

    def peek(self):
        return self.tokens[self.at]

    def take(self, kind=None, value=None):
        token = self.tokens[self.at]
        if (kind and token[0] != kind) or (value is not None and token[1] != value):
            raise UsdaError(f"line {token[2] + 1}: expected {value or kind}, found {token[1]!r}")
        self.at += 1
        return token[1]

    def accept(self, value):
        if self.peek()[1] == value and self.peek()[0] in ("punct", "name"):
            self.at += 1
            return True
        return False

    def value(self):
        kind, text, line = self.peek()
        if kind == "number":
            self.at += 1
            return float(text)
        if kind == "string":
            self.at += 1
            return text[1:-1].encode().decode("unicode_escape")
        for opening, closing, make in (("(", ")", tuple), ("[", "]", list)):
            if self.accept(opening):
                items = []
                while not self.accept(closing):
                    items.append(self.value())
                    if not self.accept(","):
                        self.take("punct", closing)
                        break
                return make(items)
        raise UsdaError(f"line {line + 1}: expected a value, found {text!r}")

    def metadata(self):
        entries = {}
        while not self.accept(")"):
            key = self.take("name")
            self.take("punct", "=")
            if key in entries:
                raise UsdaError(f"metadata {key} given twice")
            entries[key] = self.value()
        return entries

    def samples(self, arity):
        self.take("punct", "{")
        samples = []
        while not self.accept("}"):
            time = float(self.take("number"))
            self.take("punct", ":")
            value = self.value()
            _check_arity(value, arity)
            if samples and not time > samples[-1][0]:
                raise UsdaError(f"time sample {time} after {samples[-1][0]}: not increasing")
            samples.append((time, value))
            if not self.accept(","):
                self.take("punct", "}")
                break
        return samples

    def prim(self, parent):
        self.take("name", "def")
        type_name = self.take("name") if self.peek()[0] == "name" else None
        name = self.value()
        if not isinstance(name, str) or not IDENTIFIER.match(name):
            raise UsdaError(f"prim name {name!r} is not an identifier")
        prim = Prim(type_name, name, parent)
        if self.accept("("):
            prim.metadata = self.metadata()
        self.take("punct", "{")
        while not self.accept("}"):
            if self.peek()[1] == "def":
                child = self.prim(prim)
                if child.name in prim.children or child.name in prim.attributes:
                    raise UsdaError(f"{prim.path}: {child.name} defined twice")
                prim.children[child.name] = child
            else:
                self.attribute(prim)
        return prim

    def attribute(self, prim):
        uniform = self.accept("uniform")
        self.accept("custom")
        type_name = self.take("name")
        name = self.take("name")
        base = type_name[:-2] if type_name.endswith("[]") else type_name
        if base not in ARITY:
            raise UsdaError(f"{prim.path}.{name}: unknown type {type_name}")
        self.take("punct", "=")
        timed = name.endswith(".timeSamples")
        name = name[: -len(".timeSamples")] if timed else name
        attribute = prim.attributes.setdefault(name, Attribute(type_name, uniform))
        if attribute.type_name != type_name:
            raise UsdaError(f"{prim.path}.{name}: declared as {attribute.type_name} and {type_name}")
        if timed:
            if attribute.samples is not None:
                raise UsdaError(f"{prim.path}.{name}: time samples given twice")
            attribute.samples = self.samples(ARITY[base] if base == type_name else None)
        else:
            value = self.value()
            if type_name.endswith("[]"):
                if not isinstance(value, list):
                    raise UsdaError(f"{prim.path}.{name}: an array type needs [...]")
                for item in value:
                    _check_arity(item, ARITY[base])
            else:
                _check_arity(value, ARITY[base])
            attribute.default = value
        if self.accept("("):
            attribute.metadata = self.metadata()


def _check_arity(value, arity):
    if arity is None:
        return
    if arity == 1:
        ok = isinstance(value, (float, str))
    else:
        ok = isinstance(value, tuple) and len(value) == arity and all(
            isinstance(v, float) and math.isfinite(v) for v in value)
    if not ok:
        raise UsdaError(f"{value!r}: expected {arity} number(s)")


class Layer:
    """A parsed layer: metadata (dict) and root prims (name -> Prim)."""

    def __init__(self, text):
        parser = _Parser(text)
        self.metadata = parser.metadata() if parser.accept("(") else {}
        self.prims = {}
        while parser.peek()[0] != "end":
            prim = parser.prim(None)
            if prim.name in self.prims:
                raise UsdaError(f"/{prim.name} defined twice")
            self.prims[prim.name] = prim
        for prim in self.walk():
            _check_ops(prim)

    def walk(self, prims=None):
        for prim in (prims or self.prims).values():
            yield prim
            yield from self.walk(prim.children) if prim.children else ()

    def prim(self, path):
        parts = path.strip("/").split("/")
        prim = self.prims[parts[0]]
        for part in parts[1:]:
            prim = prim.children[part]
        return prim


def _check_ops(prim):
    order = prim.attributes.get("xformOpOrder")
    ops = [name for name in prim.attributes if name.startswith("xformOp:")]
    if order is None:
        if ops:
            raise UsdaError(f"{prim.path}: xform ops without xformOpOrder")
        return
    if not order.uniform or order.type_name != "token[]":
        raise UsdaError(f"{prim.path}: xformOpOrder must be a uniform token[]")
    for op in order.default:
        if op not in prim.attributes:
            raise UsdaError(f"{prim.path}: xformOpOrder names {op}, which has no value")


def value_at(attribute, time):
    """An attribute's value at a time code, as USD resolves it: a default
    alone; else the time samples held before the first and after the last,
    and linear between (the stage's default interpolation)."""
    if not attribute.samples:
        return attribute.default
    samples = attribute.samples
    if time <= samples[0][0]:
        return samples[0][1]
    if time >= samples[-1][0]:
        return samples[-1][1]
    for t, v in samples:
        if t == time:
            return v
    for (t0, v0), (t1, v1) in zip(samples, samples[1:]):
        if t0 < time < t1:
            u = (time - t0) / (t1 - t0)
            return tuple(a + (b - a) * u for a, b in zip(v0, v1))
    raise AssertionError("unreachable")


def _rotation(axis, degrees):
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    if axis == "X":
        return [[1, 0, 0], [0, c, -s], [0, s, c]]
    if axis == "Y":
        return [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    return [[c, -s, 0], [s, c, 0], [0, 0, 1]]


def _mul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def local_transform(prim, time):
    """(translation, 3x3 rotation acting on column vectors) of a prim's ops
    at a time code. USD's xformOpOrder lists ops outermost first: the last
    op applies to a point first; rotateXYZ rotates about X first, then Y,
    then Z."""
    translation = [0.0, 0.0, 0.0]
    rotation = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
    order = prim.attributes.get("xformOpOrder")
    for op in (order.default if order else []):
        value = value_at(prim.attributes[op], time)
        kind = op.split(":")[1]
        if kind == "translate":
            # a translate after (outside) the rotations moves the frame
            moved = [sum(rotation[i][k] * value[k] for k in range(3)) for i in range(3)]
            translation = [translation[i] + moved[i] for i in range(3)]
        elif kind == "rotateXYZ":
            for axis, angle in (("Z", value[2]), ("Y", value[1]), ("X", value[0])):
                rotation = _mul(rotation, _rotation(axis, angle))
        else:
            raise UsdaError(f"{prim.path}: op {op} is not one Footfall's reader knows")
    return translation, rotation
