"""A walk's body measured as a character TD would, from the walk JSON and
the rig alone (issue "A body that walks"): how far each standing leg
reaches, how the body's height accelerates, how much it bobs and sways,
whether a multiped's centre of mass stays over its standing feet, how the
walk starts and stops.

    walk = Walk.load("w.json"); rig = json.loads(footfall rig template biped)
    f = bodyfigures.figures(walk, rig)    # a dict of the figures below

Playback is linear between keys (walkfigures.play), at every whole frame.
A foot stands at a frame unless the frame lies strictly inside one of its
swings (a step's start_frame to end_frame). A leg's hip is the rig's
`feet[i].hip`, carried by the body: body position + body rotation x (hip -
pivot); its reach is |hip - foot key| / leg_length.
"""

import math

import numpy as np

import walkfigures


def _hull(points):
    pts = sorted(set(map(tuple, points)))
    if len(pts) < 3:
        return pts

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return lower[:-1] + upper[:-1]


def _inside(hull, p):
    if len(hull) < 3:
        return None
    for a, b in zip(hull, hull[1:] + hull[:1]):
        if (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) < -1e-9:
            return False
    return True


def frames_of(walk):
    start, end = walk.start_frame, walk.end_frame
    return np.arange(math.ceil(start), math.floor(end) + 1, dtype=float)


def standing(walk, foot, frame):
    return not any(s.foot == foot and s.start_frame < frame < s.end_frame for s in walk.steps)


def double_support(walk, rig):
    """The part of the walking time (the first lift to the last landing:
    not the standing start or stop) when every foot but at most len(feet) -
    2 stands: for a biped, both feet down. Exact, from the steps' frames."""
    events = []
    for s in walk.steps:
        events += [(s.start_frame, 1), (s.end_frame, -1)]
    if not events:
        return 1.0
    events.sort()
    start, end = min(s.start_frame for s in walk.steps), max(s.end_frame for s in walk.steps)
    feet = len(rig["feet"])
    swinging, t, down = 0, start, 0.0
    for frame, change in events:
        if feet - swinging >= 2:
            down += frame - t
        swinging += change
        t = frame
    return down / (end - start) if end > start else 1.0


def _rhythm(h, cycle):
    """The bob: the height's rise and fall within a gait cycle, the median
    over the cycles of the walk's middle (the slow settling as it sets off
    and comes to rest is not the gait's)."""
    if len(h) == 0:
        return 0.0
    if cycle < 2 or len(h) < 2 * cycle:
        return float(h.max() - h.min())
    ranges = [h[k:k + cycle].max() - h[k:k + cycle].min()
              for k in range(0, len(h) - cycle + 1, cycle)]
    return float(np.median(ranges))


def figures(walk, rig, frames_per_step=12, gravity_up=(0, 1, 0), walk_axis=None):
    """Per-walk figures: reach (max, fraction of standing-leg frames over
    reach.max, min), the body height's acceleration (m/s^2, the largest),
    bob and sway (peak to peak, metres, over the walk's middle: a cycle in
    from either end), double support (fraction of frames with two or more
    feet of a biped down), support (fraction of a multiped's frames, with
    three or more feet down and its body's up within 60 degrees of gravity's,
    whose centre of mass lies over their polygon, seen along gravity), and the largest frame-to-frame change of the
    body's velocity (m/s) over the first and the last cycle."""
    up = np.array(gravity_up, dtype=float)
    up /= np.linalg.norm(up)
    pivot = np.array(rig["body"]["pivot"], dtype=float)
    com = np.array(rig.get("com", rig["body"]["pivot"]), dtype=float) - pivot
    feet = rig["feet"]
    names = [f["name"] for f in feet]
    hips = [np.array(f["hip"], dtype=float) - pivot for f in feet]
    legs = [float(f["leg_length"]) for f in feet]
    reach_max = rig["reach"]["max"]
    body = walkfigures.keys_of(walk.body)
    tracks = {t.name: walkfigures.keys_of(t) for t in walk.feet}
    frames = frames_of(walk)
    fps = walk.fps
    cycle = frames_per_step * len(rig["gait"])
    # a plane across gravity for the support polygon
    e1 = np.cross(up, [0, 0, 1.0])
    if np.linalg.norm(e1) < 1e-6:
        e1 = np.cross(up, [1.0, 0, 0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(up, e1)

    ratios, over, positions, heights, doubles, supported, polygons = [], 0, [], [], 0, 0, 0
    for frame in frames:
        pos, rot = walkfigures.play(body, frame)
        positions.append(pos)
        heights.append(float(pos @ up))
        down = []
        for i, name in enumerate(names):
            foot, _ = walkfigures.play(tracks[name], frame)
            if not standing(walk, name, frame):
                continue
            down.append(foot)
            r = np.linalg.norm(pos + rot @ hips[i] - foot) / legs[i]
            ratios.append(r)
            over += r > reach_max + 1e-6
        doubles += len(down) >= 2
        # (on floors and slopes: on a wall or round a ball the feet hold on)
        if len(feet) >= 3 and len(down) >= 3 and (rot @ [0, 1.0, 0]) @ up > 0.5:
            hull = _hull([(float(p @ e1), float(p @ e2)) for p in down])
            mass = pos + rot @ com
            inside = _inside(hull, (float(mass @ e1), float(mass @ e2)))
            if inside is not None:
                polygons += 1
                supported += inside
    positions = np.array(positions)
    heights = np.array(heights)
    accel = np.diff(heights, 2) * fps * fps if len(heights) > 2 else np.zeros(1)
    # the walk's middle: a cycle in from its start and from its last landing
    # (after which a natural biped closes its feet and its body comes to rest)
    last_landing = max((s.end_frame for s in walk.steps), default=frames[-1])
    stop = int(np.searchsorted(frames, last_landing)) - cycle
    middle = slice(cycle, stop) if stop - cycle > cycle else slice(None)
    h = heights[middle]
    if walk_axis is None:
        span = positions[-1] - positions[0]
        walk_axis = span / (np.linalg.norm(span) or 1)
    across = np.cross(up, walk_axis)
    across /= np.linalg.norm(across) or 1
    lateral = positions[middle] @ across
    velocity = np.diff(positions, axis=0) * fps
    change = np.linalg.norm(np.diff(velocity, axis=0), axis=1) if len(velocity) > 1 else [0]
    ends = list(change[:cycle]) + list(change[-cycle:])
    return {
        "reach_max": max(ratios) if ratios else 0.0,
        "reach_min": min(ratios) if ratios else 0.0,
        "reach_over": over / len(ratios) if ratios else 0.0,
        "acceleration": float(np.abs(accel).max()),
        "bob": _rhythm(h, cycle),
        "sway": float(lateral.max() - lateral.min()) if len(lateral) else 0.0,
        "double_support": double_support(walk, rig),
        "support": supported / polygons if polygons else 1.0,
        "end_velocity_change": float(max(ends)) if ends else 0.0,
        "frames": len(frames),
    }
