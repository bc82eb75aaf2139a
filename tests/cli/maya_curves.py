"""Animation curves decoded from what each format writes, and evaluated as
the program that reads it would: the MEL script's setKeyframe and
keyTangent lines and the .anim file's key lines as Maya builds their
curves, the CSV's rows and the walk JSON's keys as linear playback.

    curves = mel_curves(text)          # {(node, channel): Curve}
    pos, rot = pose(curves, node, 12.5)

Maya's tangent rules, as far as a walk needs them: a key has an in and an
out tangent type; the segment between two keys is the straight line when
the first key's out tangent and the second key's in tangent are both
`linear` (a linear tangent points at the neighbouring key, so the segment's
Hermite handles lie on the line between them). Any other pair (spline,
clamped, auto, flat, ...) bends the segment by rules this evaluator does not
implement, and evaluating it raises NotLinear, naming the key: a natural
walk must never need them. Before the first key and after the last a curve
holds (preInfinity and postInfinity constant). Values are metres and
degrees (the MEL sets Maya's units to m and deg; the .anim declares them).

Independent of Footfall's writers: written from Maya's documentation of
setKeyframe, keyTangent and the .anim format (animImportExport).
"""

import bisect
import csv
import io
import json
import re

CHANNELS = ("translateX", "translateY", "translateZ", "rotateX", "rotateY", "rotateZ")

SET_KEYFRAME = re.compile(
    r'^\s*setKeyframe -time (?P<time>-?[0-9.]+) -attribute "(?P<attr>\w+)" '
    r'-value (?P<value>-?[0-9.]+) -inTangentType (?P<in>\w+) -outTangentType (?P<out>\w+) '
    r'"(?P<node>[^"]+)";$')
KEY_TANGENT = re.compile(
    r'^\s*keyTangent -edit -time (?P<time>-?[0-9.]+)(?P<rest>.*) "(?P<node>[^"]+)";$')
ANIM_CURVE = re.compile(r"^anim (?P<full>[\w.]+) (?P<leaf>\w+) (?P<node>\S+) 0 0 (?P<index>\d+);$")
ANIM_KEY = re.compile(r"^\s*(?P<time>\S+) (?P<value>\S+) (?P<in>\w+) (?P<out>\w+) "
                      r"(?P<locked>[01]) (?P<weight>[01]) (?P<breakdown>[01]);$")


class NotLinear(AssertionError):
    """A segment whose tangents are not linear on both of its sides."""


class Curve:
    """One channel's keys: times ascending, with values and tangent types."""

    def __init__(self):
        self.keys = {}   # time -> [value, in, out]

    def set(self, time, value, in_type, out_type):
        # a second key at a time replaces the first (setKeyframe does)
        self.keys[time] = [value, in_type, out_type]

    def done(self):
        self.times = sorted(self.keys)
        self.values = [self.keys[t][0] for t in self.times]
        return self

    def tangent_types(self):
        return {side for key in self.keys.values() for side in key[1:]}

    def at(self, time):
        """The curve's value at time, under Maya's rules for linear
        tangents; NotLinear for a segment that is not."""
        times, values = self.times, self.values
        if time <= times[0]:
            return values[0]
        if time >= times[-1]:
            return values[-1]
        i = bisect.bisect_right(times, time) - 1
        if times[i] == time:
            return values[i]
        a, b = times[i], times[i + 1]
        out_type, in_type = self.keys[a][2], self.keys[b][1]
        if out_type != "linear" or in_type != "linear":
            raise NotLinear(f"the segment from time {a} to {b} has tangents {out_type!r} out "
                            f"and {in_type!r} in: only linear is evaluated")
        u = (time - a) / (b - a)
        return values[i] + (values[i + 1] - values[i]) * u


def _finish(curves):
    return {key: curve.done() for key, curve in curves.items()}


def mel_curves(text):
    """The curves the walk MEL keys: every setKeyframe (in its units, metres
    and degrees), then every keyTangent edit of the tangent types."""
    curves = {}
    edits = []
    for line in text.splitlines():
        match = SET_KEYFRAME.match(line)
        if match:
            curve = curves.setdefault((match["node"], match["attr"]), Curve())
            curve.set(float(match["time"]), float(match["value"]), match["in"], match["out"])
            continue
        match = KEY_TANGENT.match(line)
        if match:
            edits.append(match)
        elif "setKeyframe" in line or "keyTangent" in line:
            raise ValueError(f"a key line this reader does not know: {line.strip()}")
    for match in edits:
        rest = match["rest"]
        attrs = re.findall(r'-attribute "(\w+)"', rest)
        in_type = re.search(r"-inTangentType (\w+)", rest)
        out_type = re.search(r"-outTangentType (\w+)", rest)
        for attr in attrs:
            key = curves[(match["node"], attr)].keys[float(match["time"])]
            if in_type:
                key[1] = in_type.group(1)
            if out_type:
                key[2] = out_type.group(1)
    return _finish(curves)


def anim_curves(text):
    """The curves of a .anim file: each `anim` line's animData keys, with
    the file's units checked (metres and degrees)."""
    assert "\nlinearUnit m;\n" in text and "\nangularUnit deg;\n" in text
    curves = {}
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        match = ANIM_CURVE.match(lines[i])
        i += 1
        if not match:
            continue
        assert CHANNELS[int(match["index"])] == match["leaf"], lines[i - 1]
        curve = curves.setdefault((match["node"], match["leaf"]), Curve())
        while lines[i].strip() != "keys {":
            assert lines[i].strip() in ("animData {", "input time;", "output linear;",
                                        "output angular;", "weighted 0;",
                                        "preInfinity constant;", "postInfinity constant;"), \
                lines[i]
            i += 1
        i += 1
        while lines[i].strip() != "}":
            key = ANIM_KEY.match(lines[i])
            assert key, f"not a key line: {lines[i]}"
            curve.set(float(key["time"]), float(key["value"]), key["in"], key["out"])
            i += 1
    return _finish(curves)


def csv_curves(text):
    """The CSV's rows as curves played linearly (the format has no
    tangents: a natural walk's JSON says it plays linearly)."""
    curves = {}
    rows = list(csv.reader(io.StringIO(text)))
    assert rows[0] == ["kind", "name", "frame", "tx", "ty", "tz", "rx", "ry", "rz"]
    for row in rows[1:]:
        for c, channel in enumerate(CHANNELS):
            curves.setdefault((row[1], channel), Curve()).set(
                float(row[2]), float(row[3 + c]), "linear", "linear")
    return _finish(curves)


def json_curves(text):
    """The walk JSON's keys as curves (the feet's, the body's and the upper
    body's nodes'), played as its "interpolation" says (a walk that says
    none is refused)."""
    walk = json.loads(text)
    assert walk.get("interpolation") == "linear", "the walk does not say it plays linearly"
    curves = {}
    for track in walk["feet"] + [walk["body"]] + walk.get("nodes", []):
        for key in track["keys"]:
            for c, channel in enumerate(CHANNELS):
                value = (key["pos"] + key["rot"])[c]
                curves.setdefault((track["name"], channel), Curve()).set(
                    float(key["frame"]), value, "linear", "linear")
    return _finish(curves)


def pose(curves, node, time):
    """(position, Euler XYZ degrees) of a node at time: each channel's curve
    evaluated on its own, as Maya and every linear player do."""
    values = [curves[(node, channel)].at(time) for channel in CHANNELS]
    return values[:3], values[3:]
