"""A walk measured as a character TD would measure it, from its JSON and its
terrain: where the soles stand, what the swings pass through as each format
plays them back, how fast a foot moves through its swing, how wide the steps
are. The figures the natural style's tests assert (issue "Feet an animator
keeps"), computed here from the files alone, not from the engine's own
bookkeeping.

    walk = Walk.load("w.json"); terrain = Ground.load("t.ffb", separation=0.05)
    figures.toes_in_risers(walk, rig, terrain)    # landings with ground inside the sole

Rotations are Euler XYZ degrees (R = Rz Ry Rx); the rig's rest frame maps
its forward/up/side to the foot's. Playback is linear between keys:
position and each Euler angle (JSON, USD, the preview, MEL and .anim with
linear tangents), or position and the quaternion slerp (glTF).
"""

import math

import numpy as np

#: The foot is its sole and half its length above it (the engine's
#: FF__FOOT_HEIGHT): ground higher over the sole is the leg's to pass.
FOOT_HEIGHT = 0.5


# ---------------------------------------------------------------------------
# Rotations

def euler_matrix(e):
    a, b, c = (math.radians(x) for x in e)
    ca, sa, cb, sb, cc, sc = math.cos(a), math.sin(a), math.cos(b), math.sin(b), math.cos(c), \
        math.sin(c)
    rx = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
    ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    rz = np.array([[cc, -sc, 0], [sc, cc, 0], [0, 0, 1]])
    return rz @ ry @ rx


def matrix_quat(m):
    t = m[0, 0] + m[1, 1] + m[2, 2]
    if t > 0:
        s = math.sqrt(t + 1) * 2
        q = np.array([0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s,
                      (m[1, 0] - m[0, 1]) / s])
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        q = np.array([(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s,
                      (m[0, 2] + m[2, 0]) / s])
    elif m[1, 1] > m[2, 2]:
        s = math.sqrt(1 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        q = np.array([(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s,
                      (m[1, 2] + m[2, 1]) / s])
    else:
        s = math.sqrt(1 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
        q = np.array([(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s,
                      (m[1, 2] + m[2, 1]) / s, 0.25 * s])
    return q / np.linalg.norm(q)


def quat_matrix(q):
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def slerp(a, b, t):
    d = float(np.dot(a, b))
    if d < 0:
        b, d = -b, -d
    if d > 0.9995:
        q = a + t * (b - a)
        return q / np.linalg.norm(q)
    th = math.acos(min(1.0, d))
    return (math.sin((1 - t) * th) * a + math.sin(t * th) * b) / math.sin(th)


def angle_between(ma, mb):
    c = (np.trace(ma.T @ mb) - 1) / 2
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


# ---------------------------------------------------------------------------
# Playback

def keys_of(track):
    """(frames, positions, rotations) arrays of a Track's keys."""
    frames = np.array([k[0] for k in track.keys], dtype=float)
    pos = np.array([k[1] for k in track.keys], dtype=float)
    rot = np.array([k[2] for k in track.keys], dtype=float)
    return frames, pos, rot


def play(track, frame, slerped=False):
    """(position, rotation matrix) linear playback gives at `frame`."""
    frames, pos, rot = keys_of(track) if not isinstance(track, tuple) else track
    if frame <= frames[0]:
        return pos[0], euler_matrix(rot[0])
    if frame >= frames[-1]:
        return pos[-1], euler_matrix(rot[-1])
    i = int(np.searchsorted(frames, frame, side="right")) - 1
    a, b = frames[i], frames[i + 1]
    t = 0.0 if b == a else (frame - a) / (b - a)
    p = pos[i] * (1 - t) + pos[i + 1] * t
    if slerped:
        q = slerp(matrix_quat(euler_matrix(rot[i])), matrix_quat(euler_matrix(rot[i + 1])), t)
        return p, quat_matrix(q)
    return p, euler_matrix(rot[i] * (1 - t) + rot[i + 1] * t)


class RigFrame:
    """The rig's rest axes (forward, up, side = up x forward) and its sole,
    from the rig's JSON as a dict (`footfall rig template KIND`)."""

    def __init__(self, rig):
        self.forward = np.array(rig.get("forward", (0, 0, 1)), dtype=float)
        self.up = np.array(rig.get("up", (0, 1, 0)), dtype=float)
        self.side = np.cross(self.up, self.forward)
        sole = rig["sole"]
        self.length, self.width, self.heel, self.ball = (sole["length"], sole["width"],
                                                         sole["heel"], sole["ball"])

    def axes(self, m):
        return m @ self.forward, m @ self.up, m @ self.side


# ---------------------------------------------------------------------------
# The ground

class Ground:
    """A terrain's samples with a bucket grid for near queries."""

    def __init__(self, points, normals, cell):
        self.points = np.asarray(points, dtype=float)
        self.normals = np.asarray(normals, dtype=float)
        self.cell = cell
        self.buckets = {}
        keys = np.floor(self.points / cell).astype(np.int64)
        for i, k in enumerate(map(tuple, keys)):
            self.buckets.setdefault(k, []).append(i)

    @classmethod
    def load(cls, path, cell=0.1):
        from footfall import Terrain
        t = Terrain.load(path)
        return cls(t.points, t.normals, cell)

    def near(self, p, radius):
        """Indices of the samples within radius of p."""
        lo = np.floor((np.asarray(p) - radius) / self.cell).astype(np.int64)
        hi = np.floor((np.asarray(p) + radius) / self.cell).astype(np.int64)
        out = []
        for x in range(lo[0], hi[0] + 1):
            for y in range(lo[1], hi[1] + 1):
                for z in range(lo[2], hi[2] + 1):
                    out.extend(self.buckets.get((x, y, z), ()))
        if not out:
            return np.array([], dtype=np.int64)
        idx = np.array(out)
        d = np.linalg.norm(self.points[idx] - p, axis=1)
        return idx[d <= radius]


def under_sole(ground, frame_axes, pos, rf, margin=0.0, flat_up=None):
    """(along, across, height) of the samples under the sole at pose
    (pos, axes): heights above the sole plane (negative below). The sole is
    rigid from heel to ball; beyond the ball the toes may bend up as far as
    flat (a plane through the ball square to `flat_up`, the ground's up),
    as a foot rig's toe joint lets them when the heel is up."""
    fwd, up, side = frame_axes
    reach = math.hypot(max(rf.heel, rf.length - rf.heel), rf.width / 2) + margin + rf.length
    idx = ground.near(pos, reach)
    if len(idx) == 0:
        return np.zeros((0, 3))
    r = ground.points[idx] - pos
    a, c, d = r @ fwd, r @ side, r @ up
    toe = rf.length - rf.heel
    keep = (a >= -rf.heel - margin) & (a <= toe + margin) & (np.abs(c) <= rf.width / 2 + margin)
    if flat_up is not None and np.dot(fwd, flat_up) < 0:
        # heel up: the toes lie flat from the ball, along the ground
        flat_up = np.asarray(flat_up)
        flat_fwd = fwd - flat_up * np.dot(fwd, flat_up)
        flat_fwd /= np.linalg.norm(flat_fwd)
        rb = ground.points[idx] - (pos + fwd * rf.ball)
        along, height = rb @ flat_fwd, rb @ flat_up
        rigid = a <= rf.ball
        toes = ~rigid & (along > 0) & (along <= toe - rf.ball + margin) & \
            (np.abs(c) <= rf.width / 2 + margin)
        keep = (keep & rigid) | toes
        a = np.where(rigid, a, rf.ball + along)
        d = np.where(rigid, d, height)
    keep &= d <= FOOT_HEIGHT * rf.length   # higher than the foot: the leg's to pass
    return np.stack([a[keep], c[keep], d[keep]], axis=1)


# ---------------------------------------------------------------------------
# Figures

def plants(walk):
    """Every foot-flat hold: (foot, frame_from, frame_to, pos, rot) where two
    consecutive keys of a foot are the same pose."""
    out = []
    for t in walk.feet:
        for a, b in zip(t.keys, t.keys[1:]):
            if tuple(a[1]) == tuple(b[1]) and tuple(a[2]) == tuple(b[2]) and b[0] > a[0]:
                out.append((t.name, a[0], b[0], np.array(a[1]), np.array(a[2])))
    return out


def landing_figures(walk, rig, ground, contact=0.01):
    """Per foot-flat hold: the highest sample inside the sole above its plane
    (positive: ground inside the sole, a toe in a riser), the sole plane's
    error (the RMS distance of the samples carrying it, those within twice
    the contact tolerance below it, from their least-squares plane: how far
    the ground there is from flat), and the part of the sole's length with
    nothing under it."""
    rf = RigFrame(rig)
    sep = ground.cell
    out = []
    for foot, f0, f1, pos, rot in plants(walk):
        axes = rf.axes(euler_matrix(rot))
        u = under_sole(ground, axes, pos, rf)
        inside = float(u[:, 2].max()) if len(u) else -math.inf
        carrying = u[u[:, 2] >= -2 * contact] if len(u) else u
        error = math.inf
        if len(carrying) >= 3:
            # the least-squares plane of what carries the sole: RMS distance from it
            a = np.column_stack([np.ones(len(carrying)), carrying[:, 0], carrying[:, 1]])
            coef, *_ = np.linalg.lstsq(a, carrying[:, 2], rcond=None)
            error = float(np.sqrt(np.mean((carrying[:, 2] - a @ coef) ** 2)))
        elif len(carrying):
            error = 0.0
        covered = np.zeros(64, dtype=bool)
        for a in (carrying[:, 0] if len(carrying) else []):
            lo = (a - 0.75 * sep + rf.heel) / rf.length * 64
            hi = (a + 0.75 * sep + rf.heel) / rf.length * 64
            covered[max(0, int(math.floor(lo))):max(0, min(64, int(math.ceil(hi))))] = True
        out.append({"foot": foot, "from": f0, "to": f1, "inside": inside, "plane_error": error,
                    "overhang": 1 - covered.mean()})
    return out


def swing_intervals(walk):
    """(foot, lift frame, land frame) of every step."""
    return [(s.foot, s.start_frame, s.end_frame) for s in walk.steps]


def swing_clearance(walk, rig, ground, slerped=False, per_frame=1):
    """For every swing, the least gap between the played-back sole and the
    ground under it over the swing's inner frames (negative: the sole is
    inside the ground), excluding the samples the foot stands on at its lift
    and its landing. [(foot, lift, land, least gap, frame of it)]"""
    rf = RigFrame(rig)
    tracks = {t.name: keys_of(t) for t in walk.feet}
    out = []
    for foot, f0, f1 in swing_intervals(walk):
        track = tracks[foot]
        # the ground's up at either end: the foot-flat rotation nearest before and after
        ups = []
        for f in (f0, f1):
            hold = [h for h in plants(walk) if h[0] == foot]
            near = min(hold, key=lambda h: min(abs(h[1] - f), abs(h[2] - f)))
            ups.append(euler_matrix(near[4]) @ rf.up)
        least, at = math.inf, None
        # the frames a renderer plays (whole frames, or per_frame of them a
        # frame) strictly inside the swing: a swing's ends need not be whole
        # frames (a duty factor centres the swing in its step)
        first = math.floor(f0 * per_frame) + 1
        last = math.ceil(f1 * per_frame) - 1
        inner = [k / per_frame for k in range(first, last + 1)]
        for f in inner:
            p, m = play(track, f, slerped)
            fwd, up, side = rf.axes(m)
            # judged against the ground's up at the nearer end
            u = under_sole(ground, (fwd, up, side), p, rf,
                           flat_up=ups[0] if f - f0 < (f1 - f0) / 2 else ups[1])
            if not len(u):
                continue
            gap = float(-u[:, 2].max())
            if gap < least:
                least, at = gap, f
        out.append((foot, f0, f1, least, at))
    return out


def swing_speeds(walk, forward=True):
    """Per swing: the key point's speed per frame through it, from the
    linear playback at whole frames; with `forward`, its motion along the
    step (from where it lifted to where it landed) only, the rise left out:
    (foot, [speeds])."""
    tracks = {t.name: keys_of(t) for t in walk.feet}
    out = []
    for s in walk.steps:
        foot, f0, f1 = s.foot, s.start_frame, s.end_frame
        frames = [f0] + [f for f in range(int(math.floor(f0)) + 1, int(math.ceil(f1)))] + [f1]
        pts = [play(tracks[foot], f)[0] for f in frames]
        # along the step, square to the ground's up there (the rise is not forward)
        up = np.array(s.normal_start) + np.array(s.normal_end)
        up = up / np.linalg.norm(up) if np.linalg.norm(up) > 1e-9 else np.array(s.normal_start)
        chord = np.array(s.end) - np.array(s.start)
        chord = chord - up * np.dot(chord, up)
        unit = chord / np.linalg.norm(chord) if np.linalg.norm(chord) > 1e-9 else None
        speeds = []
        for a, b, fa, fb in zip(pts, pts[1:], frames, frames[1:]):
            move = b - a
            if forward and unit is not None:
                move = unit * np.dot(move, unit)
            speeds.append(float(np.linalg.norm(move)) / (fb - fa))
        out.append((foot, speeds))
    return out


def step_widths(walk, rig):
    """For every landing, how far it lies beside each foot of the other side
    standing then, along the body's side axis at the landing (its rest
    frame's side carried by the body's rotation), signed so that positive is
    the correct side. [(foot, other, width)]"""
    rf = RigFrame(rig)
    rest_x = {f["name"]: np.dot(np.array(f["rest"], dtype=float), rf.side) for f in rig["feet"]}
    body = keys_of(walk.body)
    tracks = {t.name: keys_of(t) for t in walk.feet}
    out = []
    for s in walk.steps:
        _, m = play(body, s.end_frame)
        side = m @ rf.side
        for other, x in rest_x.items():
            if other == s.foot or x * rest_x[s.foot] >= 0:
                continue
            p, _ = play(tracks[other], s.end_frame)
            sign = 1 if rest_x[s.foot] > x else -1
            out.append((s.foot, other, sign * float(np.dot(np.array(s.end) - p, side))))
    return out
