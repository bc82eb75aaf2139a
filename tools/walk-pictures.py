#!/usr/bin/python3
"""The pictures of README.md and docs/how-walks-are-made.md that compare the
natural style with the thesis style on the same ground, measured from the
walks and the terrain by tests/lib/walkfigures.py (the figures the tests
assert):

    tools/walk-pictures.py stairs TERRAIN RIG.json NATURAL.json THESIS.json -o OUT.svg
    tools/walk-pictures.py turn RIG.json NATURAL.json THESIS.json -o OUT.svg

stairs: a biped climbing a flight, from the side: the flight's profile, each
foot standing flat as the rig's sole (heel to toe), each swing's toe and
heel as the keys play back (linearly: as every format plays a natural walk,
and as USD, glTF and the preview play the thesis' three keys a swing). The
natural walk above, the thesis walk below, each with its toes-in-risers
count and deepest, its most overhang and its deepest swing.

turn: a turning walk from above: each landing as the rig's sole outline, the
body's path, and the landings that come nearer the other foot's line than
min_step_width of their rest spacing (or cross it). Natural left, thesis
right.

Writes self-contained SVG (no plotting library: Debian's python3 only).
tools/readme-pictures.sh makes the pictures in docs/images/ with these.
"""

import argparse
import json
import math
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "lib"))
sys.path.insert(0, str(REPO / "clients" / "python"))

import numpy as np  # noqa: E402

import walkfigures as wf  # noqa: E402
from footfall import Walk  # noqa: E402

COLOURS = ("#4e79a7", "#f28e2b", "#59a14f", "#e15759", "#76b7b2", "#edc948", "#b07aa1",
           "#ff9da7")
BAD = "#d62728"
MARGIN = 40
UP = np.array([0.0, 1.0, 0.0])


def svg_open(width, height):
    return [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
            f'viewBox="0 0 {width} {height}" font-family="sans-serif">',
            f'<rect width="{width}" height="{height}" fill="white"/>']


def text(x, y, words, size=12, weight="normal", fill="#222", anchor="start"):
    return (f'<text x="{x:.1f}" y="{y:.1f}" font-size="{size}" font-weight="{weight}" '
            f'fill="{fill}" text-anchor="{anchor}">{words}</text>')


def scale_bar(x, y, px):
    return (f'<line x1="{x:.1f}" x2="{x + px:.1f}" y1="{y:.1f}" y2="{y:.1f}" stroke="#222" '
            f'stroke-width="1.5"/>' + text(x + px / 2, y + 14, "1 m", 11, anchor="middle"))


def sole_ends(rf, pos, m):
    """Heel and toe of the sole at key point `pos`, rotation matrix `m`."""
    fwd, _, _ = rf.axes(m)
    return pos - fwd * rf.heel, pos + fwd * (rf.length - rf.heel)


def stands(walk):
    """Every pose a foot stands in: its foot-flat holds (walkfigures.plants),
    and its first and last keys when they are not holds (a foot that lifts
    on the first frame; a thesis walk's last landing, one key): (foot,
    frame, pos, rot)."""
    out = [(foot, f0, pos, rot) for foot, f0, _f1, pos, rot in wf.plants(walk)]
    for track in walk.feet:
        for key in (track.keys[0], track.keys[-1]):
            if not any(h[0] == track.name and tuple(h[2]) == tuple(key.pos) for h in out):
                out.append((track.name, key.frame, np.array(key.pos), np.array(key.rot)))
    return out


def colour_of(walk, foot):
    return COLOURS[[t.name for t in walk.feet].index(foot) % len(COLOURS)]


# ---------------------------------------------------------------------------
# Stairs, from the side

class SideView:
    """World to picture: across the page the walk's travel, up the page the
    world's up, `px` pixels a metre, `origin` drawn at (x0, y0)."""

    def __init__(self, forward, origin, px, x0, y0):
        self.forward, self.origin, self.px, self.x0, self.y0 = forward, origin, px, x0, y0
        self.side = np.cross(UP, forward)

    def xy(self, p):
        r = np.asarray(p, dtype=float) - self.origin
        return self.x0 + float(r @ self.forward) * self.px, self.y0 - float(r @ UP) * self.px


def ground_profile(ground, view, across, lo, hi, bin_size=0.01):
    """The ground's top along the travel, from the samples within 3 cm of
    the line the feet walk: the highest sample in each bin."""
    r = ground.points - view.origin
    keep = np.abs(r @ view.side - across) <= 0.03
    bins = {}
    for a, h in zip(r[keep] @ view.forward, r[keep] @ UP):
        if lo <= a <= hi:
            k = int(math.floor(a / bin_size))
            bins[k] = max(bins.get(k, -math.inf), float(h))
    return sorted((k * bin_size, h) for k, h in bins.items())


def stairs_figures(walk, rig, ground, contact):
    landings = wf.landing_figures(walk, rig, ground, contact=contact)
    inside = [x["inside"] for x in landings if x["inside"] > contact]
    gaps = [g[3] for g in wf.swing_clearance(walk, rig, ground) if math.isfinite(g[3])]
    return {"landings": len(landings), "inside": len(inside),
            "deepest": max(inside, default=0.0),
            "overhang": max((x["overhang"] for x in landings), default=0.0),
            "least_gap": min(gaps, default=math.inf),
            "bad": {(x["foot"], x["from"]) for x in landings if x["inside"] > contact}}


def stairs_panel(walk, rig, ground, view, top, title, facts, run):
    rf = wf.RigFrame(rig)
    lines = [f'{facts["inside"]} of {facts["landings"]} feet standing flat with ground inside '
             f'the sole' + (f' (up to {100 * facts["deepest"]:.1f} cm)' if facts["inside"] else "")
             + f'; at most {100 * facts["overhang"]:.0f}% of a sole over an edge;',
             'no swinging sole goes into the ground' if facts["least_gap"] >= -1e-4 else
             f'a swinging sole goes {100 * -facts["least_gap"]:.1f} cm into the ground']
    out = [text(MARGIN, top + 24, title, 15, "bold")]
    out += [text(MARGIN, top + 42 + 16 * k, line, 12, fill="#444") for k, line in enumerate(lines)]
    across = float(np.mean([(np.asarray(t.keys[0].pos) - view.origin) @ view.side
                            for t in walk.feet]))
    profile = ground_profile(ground, view, across, -0.4, run)
    if profile:
        pts = [view.xy(view.origin + view.forward * a + UP * h + view.side * across)
               for a, h in profile]
        floor = view.y0 + 30
        poly = " ".join(f"{x:.1f},{y:.1f}" for x, y in pts)
        out.append(f'<polygon fill="#e4e2dc" stroke="#8a877e" stroke-width="1" '
                   f'points="{pts[0][0]:.1f},{floor} {poly} {pts[-1][0]:.1f},{floor}"/>')
    for track in walk.feet:
        keys = wf.keys_of(track)
        colour = colour_of(walk, track.name)
        for s in (s for s in walk.steps if s.foot == track.name):
            frames = np.arange(s.start_frame, s.end_frame + 1e-9, 0.25)
            ends = [sole_ends(rf, *wf.play(keys, f)) for f in frames]
            for k, dash in ((1, ""), (0, "3 3")):
                line = " ".join("{:.1f},{:.1f}".format(*view.xy(e[k])) for e in ends)
                out.append(f'<polyline fill="none" stroke="{colour}" stroke-width="1.3" '
                           f'stroke-dasharray="{dash}" opacity=".85" points="{line}"/>')
    for foot, frame, pos, rot in stands(walk):
        heel, toe = sole_ends(rf, pos, wf.euler_matrix(rot))
        (x1, y1), (x2, y2) = view.xy(heel), view.xy(toe)
        out.append(f'<line x1="{x1:.1f}" y1="{y1:.1f}" x2="{x2:.1f}" y2="{y2:.1f}" '
                   f'stroke="{colour_of(walk, foot)}" stroke-width="5"/>')
        if (foot, frame) in facts["bad"]:
            out.append(f'<circle cx="{x2:.1f}" cy="{y2:.1f}" r="7" fill="none" stroke="{BAD}" '
                       f'stroke-width="2"/>')
    return out


def stairs(args):
    rig = json.loads(Path(args.rig).read_text())
    ground = wf.Ground.load(args.terrain, cell=0.05)
    contact = 0.01 * rig["sole"]["length"] / 0.26
    walks = [(Walk.load(args.natural), "natural (the default): the whole sole on a tread, "
              "the swing lifts before it moves"),
             (Walk.load(args.thesis), "thesis (--style thesis): the foot is a point; "
              "its toes go into the risers")]
    first = walks[0][0]
    start = np.mean([np.asarray(t.keys[0].pos) for t in first.feet], axis=0)
    end = np.mean([np.asarray(t.keys[-1].pos) for t in first.feet], axis=0)
    travel = end - start
    forward = travel - UP * (travel @ UP)
    forward /= np.linalg.norm(forward)
    run = float(travel @ forward) + 0.6
    rise = max(float(travel @ UP), 0.0) + 0.5
    panel_h = 360
    px = min((1000 - 2 * MARGIN - 40) / run, (panel_h - 140) / rise)
    width = max(760, int(math.ceil(2 * MARGIN + 40 + run * px)))
    height = 2 * panel_h + 40
    svg = svg_open(width, height)
    for k, (walk, title) in enumerate(walks):
        view = SideView(forward, start, px, MARGIN + 40, (k + 1) * panel_h - 50)
        svg += stairs_panel(walk, rig, ground, view, k * panel_h, title,
                            stairs_figures(walk, rig, ground, contact), run)
    svg.append(f'<line x1="{MARGIN}" x2="{MARGIN + 24}" y1="{2 * panel_h + 4}" '
               f'y2="{2 * panel_h + 4}" stroke="#555" stroke-width="5"/>')
    svg.append(text(MARGIN + 30, 2 * panel_h + 8, "a sole where a foot stands (left foot blue, "
                    "right orange); a red circle: ground inside it"))
    svg.append(text(MARGIN + 30, 2 * panel_h + 24, "lines: the toe (solid) and the heel "
                    "(dashed) through each swing, as the keys play"))
    svg.append(scale_bar(width - MARGIN - px, 2 * panel_h - 10, px))
    svg.append("</svg>\n")
    return svg


# ---------------------------------------------------------------------------
# A turn, from above

class TopView:
    """World to picture, looking down the world's up: across the page the
    walk's first heading, up the page its left (the rig's side axis)."""

    def __init__(self, forward, origin, px, x0, y0):
        self.forward, self.origin, self.px, self.x0, self.y0 = forward, origin, px, x0, y0
        self.side = np.cross(UP, forward)

    def coords(self, p):
        r = np.asarray(p, dtype=float) - self.origin
        return float(r @ self.forward), float(r @ self.side)

    def xy(self, p):
        a, c = self.coords(p)
        return self.x0 + a * self.px, self.y0 - c * self.px


def crossings(walk, rig):
    """The landings nearer a foot of the other side than min_step_width of
    their rest spacing (walkfigures.step_widths' measure): the least width,
    where those landings are, and how many widths were measured."""
    rf = wf.RigFrame(rig)
    rest_x = {f["name"]: float(np.dot(np.array(f["rest"], dtype=float), rf.side))
              for f in rig["feet"]}
    least, bad, count = math.inf, [], 0
    for s in walk.steps:
        for foot, other, width in wf.step_widths(_one_step(walk, s), rig):
            count += 1
            least = min(least, width)
            if width < rig.get("min_step_width", 0.5) * abs(rest_x[foot] - rest_x[other]) - 1e-6:
                bad.append(np.asarray(s.end, dtype=float))
    return least, bad, count


def _one_step(walk, step):
    """The walk with only `step` in its steps (step_widths measures each)."""
    class One:
        pass
    one = One()
    one.steps, one.body, one.feet = [step], walk.body, walk.feet
    return one


def turn_panel(walk, rig, view, left, title, note):
    rf = wf.RigFrame(rig)
    least, bad, count = crossings(walk, rig)
    lines = [f'least step width {100 * least:.1f} cm; {len(bad)} of {count} landings nearer the',
             f'other foot than {100 * rig.get("min_step_width", 0.5):.0f}% of the rest width'
             + (f'; {note}' if note else '')]
    out = [text(left, 40, title, 15, "bold")]
    out += [text(left, 58 + 16 * k, line, 12, fill="#444") for k, line in enumerate(lines)]
    body = wf.keys_of(walk.body)
    line = " ".join("{:.1f},{:.1f}".format(*view.xy(p)) for p in body[1])
    out.append(f'<polyline fill="none" stroke="#222" stroke-width="1.2" stroke-dasharray="5 3" '
               f'points="{line}"/>')
    for foot, _frame, pos, rot in stands(walk):
        m = wf.euler_matrix(rot)
        _, _, side = rf.axes(m)
        heel, toe = sole_ends(rf, pos, m)
        half = side * rf.width / 2
        corners = [heel - half, toe - half, toe + half, heel + half]
        pts = " ".join("{:.1f},{:.1f}".format(*view.xy(c)) for c in corners)
        colour = colour_of(walk, foot)
        out.append(f'<polygon points="{pts}" fill="{colour}" fill-opacity=".35" '
                   f'stroke="{colour}" stroke-width="1.3"/>')
    for pos in bad:
        x, y = view.xy(pos)
        out.append(f'<circle cx="{x:.1f}" cy="{y:.1f}" r="{0.16 * view.px:.1f}" fill="none" '
                   f'stroke="{BAD}" stroke-width="2"/>')
    return out


def turn(args):
    rig = json.loads(Path(args.rig).read_text())
    natural, thesis = Walk.load(args.natural), Walk.load(args.thesis)
    capped = [w for w in natural.warnings if "turned less than asked" in w]
    first = natural.body.keys[0]
    heading = wf.euler_matrix(first.rot) @ wf.RigFrame(rig).forward
    forward = heading - UP * (heading @ UP)
    forward /= np.linalg.norm(forward)
    origin = np.asarray(first.pos, dtype=float)
    # both walks' extent, so the two panels share a scale: of what is drawn,
    # the feet and the body (not the upper body's nodes a template's walk has)
    view0 = TopView(forward, origin, 1.0, 0, 0)
    pts = [view0.coords(k.pos) for w in (natural, thesis) for t in list(w.feet) + [w.body]
           for k in t.keys]
    a_lo, a_hi = min(p[0] for p in pts) - 0.3, max(p[0] for p in pts) + 0.3
    c_lo, c_hi = min(p[1] for p in pts) - 0.3, max(p[1] for p in pts) + 0.3
    panel_w = 440
    px = min(panel_w / (a_hi - a_lo), 420 / (c_hi - c_lo))
    height = int(110 + (c_hi - c_lo) * px + 60)
    svg = svg_open(2 * panel_w + 3 * MARGIN, height)
    steps = sorted({int(x) for w in capped for x in
                    w.split(" turned")[0].replace("step ", "").replace("steps ", "").split(", ")})
    note = f"{len(steps)} turns capped" if steps else ""
    for k, (walk, title, note) in enumerate(
            ((natural, "natural: the feet keep their width", note),
             (thesis, "thesis: the inside foot crosses over", ""))):
        left = MARGIN + k * (panel_w + MARGIN)
        x0 = left - a_lo * px
        y0 = 110 + c_hi * px
        svg += turn_panel(walk, rig, TopView(forward, origin, px, x0, y0), left, title, note)
    svg.append(text(MARGIN, height - 14, "from above: soles where the feet stand (left foot "
                    "blue, right orange), the body's path dashed, a red circle a landing too "
                    "near the other foot's line"))
    svg.append(scale_bar(2 * panel_w + 2 * MARGIN - px, height - 40, px))
    svg.append("</svg>\n")
    return svg


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="picture", required=True)
    p = sub.add_parser("stairs", help="a flight climbed, from the side")
    p.add_argument("terrain")
    p.add_argument("rig")
    p.add_argument("natural")
    p.add_argument("thesis")
    p.add_argument("-o", "--output", required=True)
    p = sub.add_parser("turn", help="a turning walk, from above")
    p.add_argument("rig")
    p.add_argument("natural")
    p.add_argument("thesis")
    p.add_argument("-o", "--output", required=True)
    args = parser.parse_args()
    svg = stairs(args) if args.picture == "stairs" else turn(args)
    Path(args.output).write_text("\n".join(svg))
    return 0


if __name__ == "__main__":
    sys.exit(main())
