"""The walk JSON's keys as docs/walk-format.md defines them, for comparing
what importers read: positions linear between keys (held before the first
and after the last), rotations as Euler xyz degrees, R = Rz Ry Rx."""

import math


def position_at(keys, frame):
    if frame <= keys[0]["frame"]:
        return keys[0]["pos"]
    for a, b in zip(keys, keys[1:]):
        if a["frame"] <= frame <= b["frame"]:
            if b["frame"] == a["frame"]:
                return b["pos"]
            u = (frame - a["frame"]) / (b["frame"] - a["frame"])
            return [p + (q - p) * u for p, q in zip(a["pos"], b["pos"])]
    return keys[-1]["pos"]


def euler_at(keys, frame):
    """The Euler angles linear playback gives at frame: each angle lerped
    between the keys, as positions are (a natural walk plays so)."""
    if frame <= keys[0]["frame"]:
        return keys[0]["rot"]
    for a, b in zip(keys, keys[1:]):
        if a["frame"] <= frame <= b["frame"]:
            if b["frame"] == a["frame"]:
                return b["rot"]
            u = (frame - a["frame"]) / (b["frame"] - a["frame"])
            return [p + (q - p) * u for p, q in zip(a["rot"], b["rot"])]
    return keys[-1]["rot"]


def angle_between(a, b):
    """The angle in degrees of the rotation taking matrix a to matrix b."""
    trace = sum(a[k][i] * b[k][i] for i in range(3) for k in range(3))
    return math.degrees(math.acos(max(-1.0, min(1.0, (trace - 1) / 2))))


def key_at(keys, frame):
    """The key at exactly this frame (the last one there), or None."""
    found = [key for key in keys if key["frame"] == frame]
    return found[-1] if found else None


def euler_xyz_matrix(degrees):
    x, y, z = (math.radians(d) for d in degrees)
    cx, sx, cy, sy, cz, sz = math.cos(x), math.sin(x), math.cos(y), math.sin(y), math.cos(z), \
        math.sin(z)
    rx = [[1, 0, 0], [0, cx, -sx], [0, sx, cx]]
    ry = [[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]]
    rz = [[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]]
    return mul(rz, mul(ry, rx))


def mul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def transpose(a):
    return [list(row) for row in zip(*a)]


# glTF and the walk are Y-up; Blender is Z-up. Its glTF importer maps a
# point (x, y, z) to (x, -z, y): p_blender = C p.
Y_UP_TO_Z_UP = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]


def from_blender(point):
    x, y, z = point
    return [x, z, -y]


def max_difference(a, b):
    if isinstance(a[0], list):
        return max(max_difference(r, s) for r, s in zip(a, b))
    return max(abs(p - q) for p, q in zip(a, b))
