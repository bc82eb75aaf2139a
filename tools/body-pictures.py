#!/usr/bin/python3
"""The pictures of docs/how-walks-are-made.md ("The body that walks") that
compare the natural style's body with the thesis style's on the same ground
and the same steps, measured from the walk JSON and the rig by
tests/lib/bodyfigures.py (the figures tests/cli/test_natural_body.py
asserts). Each makes its own terrains and walks with `footfall` and prints
the figures it draws, one a line, as the picture shows them:

    tools/body-pictures.py reach OUT.svg [--footfall BIN]
    tools/body-pictures.py support OUT.svg [--footfall BIN]
    tools/body-pictures.py gait OUT.svg [--footfall BIN]

reach: a biped walking 10 steps across a 30 degree ramp, and 10 steps over
hills: each standing leg's reach (its hip, carried by the body, to its foot,
over its leg length) frame by frame, thesis against natural, with the rig's
reach.max (0.97) and the straight leg (1.0) marked.

support: a quadruped walking 12 steps over hills, seen from above (along
gravity's up, +Y): the polygon of its standing feet in the middle of every
third step's swing, and its centre of mass's track, red where it leaves the
polygon. Thesis left, natural right.

gait: a gait diagram, one row a foot, a bar where the foot stands, over the
frames: the biped of the ramp, natural (duty factor 0.6: both feet down,
shaded, a tenth of the cycle either side of each swing) and thesis (duty
0.5: the swings fill their steps), and the quadruped of the hills.

The terrains and walks (the commands the pictures' captions give):

    footfall terrain gen tilted --size 10 --separation 0.03 --normal 0,0.866,-0.5
    footfall walk --rig biped --facing 1,0,0 --steps 10 --at -3,1,0 --style S
    footfall terrain gen hills --size 8 --separation 0.03
    footfall walk --rig biped --steps 10 --at 0,1,-3 --style S
    footfall walk --rig quadruped --steps 12 --style S

(--at keeps the biped's 10 steps on the 10 m ramp and the 8 m hills.)
Writes self-contained SVG (no plotting library: Debian's python3 only).
tools/readme-pictures.sh makes the pictures in docs/images/ with these.
"""

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from xml.sax.saxutils import escape

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "lib"))
sys.path.insert(0, str(REPO / "clients" / "python"))

import numpy as np  # noqa: E402

import bodyfigures as bf  # noqa: E402
import walkfigures as wf  # noqa: E402
from footfall import Walk  # noqa: E402

COLOURS = ("#4e79a7", "#f28e2b", "#59a14f", "#e15759", "#76b7b2", "#edc948", "#b07aa1",
           "#ff9da7")
STYLE_COLOUR = {"natural": "#1f77b4", "thesis": "#d62728"}
BAD = "#d62728"
MARGIN = 40
STYLES = ("natural", "thesis")

RAMP = ("tilted", "--size", 10, "--separation", 0.03, "--normal", "0,0.866,-0.5")
HILLS = ("hills", "--size", 8, "--separation", 0.03)
WALKS = {
    # name: (terrain, rig, walk options)
    "ramp": (RAMP, "biped", ("--facing", "1,0,0", "--steps", 10, "--at", "-3,1,0")),
    "hills": (HILLS, "biped", ("--steps", 10, "--at", "0,1,-3")),
    "quadruped": (HILLS, "quadruped", ("--steps", 12)),
}


# ---------------------------------------------------------------------------
# SVG

def svg_open(width, height):
    return [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
            f'viewBox="0 0 {width} {height}" font-family="sans-serif">',
            f'<rect width="{width}" height="{height}" fill="white"/>']


def text(x, y, words, size=12, weight="normal", fill="#222", anchor="start", extra=""):
    return (f'<text x="{x:.1f}" y="{y:.1f}" font-size="{size}" font-weight="{weight}" '
            f'fill="{fill}" text-anchor="{anchor}"{extra}>{escape(words)}</text>')


def line(x1, y1, x2, y2, stroke="#222", width=1.0, dash="", opacity=1.0):
    extra = f' stroke-dasharray="{dash}"' if dash else ""
    extra += f' opacity="{opacity}"' if opacity != 1.0 else ""
    return (f'<line x1="{x1:.1f}" y1="{y1:.1f}" x2="{x2:.1f}" y2="{y2:.1f}" stroke="{stroke}" '
            f'stroke-width="{width}"{extra}/>')


def polyline(points, stroke, width=1.5, dash="", opacity=1.0):
    pts = " ".join(f"{x:.1f},{y:.1f}" for x, y in points)
    extra = f' stroke-dasharray="{dash}"' if dash else ""
    extra += f' opacity="{opacity}"' if opacity != 1.0 else ""
    return (f'<polyline fill="none" stroke="{stroke}" stroke-width="{width}"{extra} '
            f'points="{pts}"/>')


def scale_bar(x, y, px):
    return line(x, y, x + px, y, width=1.5) + text(x + px / 2, y + 14, "1 m", 11,
                                                   anchor="middle")


def legend(x, y, entries, gap=22):
    """entries: (stroke, dash, width, words) in a row from x; returns the
    elements and the x after them."""
    out = []
    for stroke, dash, width, words in entries:
        out.append(line(x, y - 4, x + 28, y - 4, stroke, width, dash))
        out.append(text(x + 34, y, words, 11))
        x += 34 + 6.2 * len(words) + gap
    return out, x


# ---------------------------------------------------------------------------
# Walks

class Walks:
    """Terrains, rigs and walks made with `footfall` in a scratch
    directory, each once."""

    def __init__(self, footfall, directory):
        self.footfall, self.dir, self.made = str(footfall), Path(directory), {}

    def run(self, *args):
        done = subprocess.run([self.footfall, *map(str, args)], capture_output=True, text=True,
                              timeout=120)
        if done.returncode != 0:
            sys.exit(f"footfall {' '.join(map(str, args))}: {done.stderr.strip()}")
        return done

    def terrain(self, spec):
        path = self.dir / ("_".join(str(s).strip("-").replace(",", "_") for s in spec) + ".ffb")
        if not path.exists():
            self.run("terrain", "gen", *spec, "-o", path)
        return path

    def rig(self, kind):
        if kind not in self.made:
            self.made[kind] = json.loads(self.run("rig", "template", kind).stdout)
        return self.made[kind]

    def walk(self, name, style):
        key = (name, style)
        if key not in self.made:
            spec, kind, options = WALKS[name]
            path = self.dir / f"{name}-{style}.json"
            self.run("walk", "--terrain", self.terrain(spec), "--rig", kind, *options,
                     "--style", style, "-o", path)
            walk = Walk.load(path)
            if walk.warnings:
                sys.exit(f"{name} ({style}): the walk warns: {walk.warnings}")
            self.made[key] = walk
        return self.made[key]


def leg_frame(rig):
    """(names, hips relative to the pivot, leg lengths, com relative to the pivot)."""
    pivot = np.array(rig["body"]["pivot"], dtype=float)
    names = [f["name"] for f in rig["feet"]]
    hips = [np.array(f["hip"], dtype=float) - pivot for f in rig["feet"]]
    legs = [float(f["leg_length"]) for f in rig["feet"]]
    com = np.array(rig.get("com", rig["body"]["pivot"]), dtype=float) - pivot
    return names, hips, legs, com


def reach_series(walk, rig):
    """{foot: [(frame, reach or None while it swings)]}, at every whole
    frame, as bodyfigures.figures measures it."""
    names, hips, legs, _ = leg_frame(rig)
    body = wf.keys_of(walk.body)
    tracks = {t.name: wf.keys_of(t) for t in walk.feet}
    out = {n: [] for n in names}
    for frame in bf.frames_of(walk):
        pos, rot = wf.play(body, frame)
        for i, name in enumerate(names):
            if not bf.standing(walk, name, frame):
                out[name].append((frame, None))
                continue
            foot, _ = wf.play(tracks[name], frame)
            out[name].append((frame, float(np.linalg.norm(pos + rot @ hips[i] - foot) / legs[i])))
    return out


def feet_down(walk, rig):
    """The walking time (the first lift to the last landing: not a
    natural biped's standing start and stop) by how many feet stand, exact
    from the steps' frames (bodyfigures.double_support's measure):
    {count: fraction}, and the intervals [(from, to, count)]."""
    events = sorted([(s.start_frame, 1) for s in walk.steps] +
                    [(s.end_frame, -1) for s in walk.steps])
    feet = len(rig["feet"])
    start, end = min(s.start_frame for s in walk.steps), max(s.end_frame for s in walk.steps)
    swinging, t, spans = 0, start, []
    for frame, change in events:
        if frame > t:
            spans.append((t, frame, feet - swinging))
        swinging += change
        t = frame
    total = end - start
    share = {}
    for a, b, n in spans:
        share[n] = share.get(n, 0.0) + (b - a) / total
    return share, spans


def duty_factor(walk, rig):
    """The part of a gait cycle a foot stands, measured: 1 - the mean swing
    over the cycle (the gait's groups x the steps' slot, the median time
    from one lift to the next)."""
    starts = sorted(s.start_frame for s in walk.steps)
    slot = float(np.median(np.diff(starts)))
    swing = float(np.mean([s.end_frame - s.start_frame for s in walk.steps]))
    return 1 - swing / (len(rig["gait"]) * slot)


# ---------------------------------------------------------------------------
# reach: each standing leg's reach over the frames

def reach_panel(walks, rig, x0, y0, w, h, lo, hi, last, title):
    reach_max = rig["reach"]["max"]
    out = [text(x0 - 50, y0 - 52, title, 15, "bold")]
    lines = []
    for style in ("thesis", "natural"):
        f = bf.figures(walks[style], rig)
        lines.append(f"{style}: longest standing leg {f['reach_max']:.4f} of its length; "
                     f"{100 * f['reach_over']:.1f}% of the standing legs' frames beyond "
                     f"{reach_max:g}")
    for k, words in enumerate(lines):
        out.append(text(x0 - 50, y0 - 34 + 16 * k, words, 12, fill="#444"))

    def xy(frame, r):
        return x0 + (frame - 1) / (last - 1) * w, y0 + h - (r - lo) / (hi - lo) * h

    out.append(f'<rect x="{x0}" y="{y0}" width="{w}" height="{h}" fill="#f6f6f4" '
               f'stroke="#ccc"/>')
    ticks = np.arange(math.ceil(lo / 0.05) * 0.05, hi + 1e-9, 0.05)
    for r in ticks:
        _, y = xy(1, r)
        out.append(line(x0, y, x0 + w, y, "#e2e2e2"))
        out.append(text(x0 - 6, y + 4, f"{r:.2f}", 10, anchor="end"))
    for frame in range(1, int(last) + 1):
        if frame % 12 == 1:
            x, _ = xy(frame, lo)
            out.append(line(x, y0 + h, x, y0 + h + 4, "#888"))
            out.append(text(x, y0 + h + 16, f"{frame}", 10, anchor="middle"))
    _, y = xy(1, 1.0)
    out.append(line(x0, y, x0 + w, y, "#222", 1.2))
    out.append(text(x0 + w + 6, y + 4, "1.0: straight", 10))
    _, y = xy(1, reach_max)
    out.append(line(x0, y, x0 + w, y, "#222", 1.2, "6 3"))
    out.append(text(x0 + w + 6, y + 4, f"{reach_max:g}: reach.max", 10))
    out.append(text(x0 + w / 2, y0 + h + 32, "frame (each foot's line breaks while it "
                    "swings)", 11, anchor="middle"))
    cy = y0 + h / 2
    out.append(text(x0 - 42, cy, "hip to foot / leg length", 11, anchor="middle",
                    extra=f' transform="rotate(-90 {x0 - 42} {cy})"'))
    for style in ("thesis", "natural"):
        series = reach_series(walks[style], rig)
        for k, (foot, values) in enumerate(series.items()):
            run = []
            for frame, r in values + [(None, None)]:
                if r is None:
                    if run:
                        out.append(polyline([xy(*p) for p in run], STYLE_COLOUR[style], 1.8,
                                             "" if k == 0 else "5 3"))
                    run = []
                else:
                    run.append((frame, r))
    return out, lines


def reach(args, made):
    rig = made.rig("biped")
    cases = [("ramp", "across a 30° ramp (facing +X, the slope rising along +Z)"),
             ("hills", "over hills (8 m, the biped from 0,1,-3 along +Z)")]
    walks = {name: {s: made.walk(name, s) for s in STYLES} for name, _ in cases}
    values = [r for name, _ in cases for s in STYLES
              for series in reach_series(walks[name][s], rig).values() for _, r in series
              if r is not None]
    lo = math.floor(min(values) / 0.05) * 0.05
    hi = max(math.ceil(max(values) / 0.05) * 0.05, 1.05)
    last = max(w.end_frame for name, _ in cases for w in walks[name].values())
    width, w, h, top = 960, 760, 250, 110
    panel = h + 150
    height = top + 2 * panel - 40
    svg = svg_open(width, height)
    svg.append(text(MARGIN, 30, "A biped's standing legs, hip to foot over the leg's length: "
                    "thesis and natural", 16, "bold"))
    printed = []
    for k, (name, where) in enumerate(cases):
        out, lines = reach_panel(walks[name], rig, MARGIN + 60, top + k * panel, w, h, lo, hi,
                                 last, f"10 steps {where}")
        svg += out
        printed += [f"{name}, {words}" for words in lines]
    entries = [(STYLE_COLOUR["natural"], "", 1.8, "natural, left leg"),
               (STYLE_COLOUR["natural"], "5 3", 1.8, "natural, right leg"),
               (STYLE_COLOUR["thesis"], "", 1.8, "thesis, left leg"),
               (STYLE_COLOUR["thesis"], "5 3", 1.8, "thesis, right leg")]
    out, _ = legend(MARGIN + 60, height - 16, entries)
    svg += out
    svg.append("</svg>\n")
    return svg, printed


# ---------------------------------------------------------------------------
# support: the quadruped's standing feet and centre of mass, from above

def top(p):
    """World to the view from above with the walk (+Z) up the page: (page
    right, page up) in metres; the animal's left (+X) on the left."""
    return -float(p[0]), float(p[2])


def support_track(walk, rig):
    """Per whole frame: (frame, centre of mass seen from above, the standing
    feet's hull from above or None when fewer than three stand, inside)."""
    names, _, _, com = leg_frame(rig)
    body = wf.keys_of(walk.body)
    tracks = {t.name: wf.keys_of(t) for t in walk.feet}
    out = []
    for frame in bf.frames_of(walk):
        pos, rot = wf.play(body, frame)
        down = [top(wf.play(tracks[n], frame)[0]) for n in names if bf.standing(walk, n, frame)]
        mass = top(pos + rot @ com)
        hull = bf._hull(down) if len(down) >= 3 else None
        inside = bf._inside(hull, mass) if hull else None
        out.append((frame, mass, hull, inside))
    return out


def support_panel(walk, rig, view, left, title, caption):
    out = [text(left, 62, title, 15, "bold")]
    out += [text(left, 80 + 16 * k, words, 12, fill="#444") for k, words in enumerate(caption)]
    track = support_track(walk, rig)
    # every foothold, faintly
    for step in walk.steps:
        for p in (step.start, step.end):
            x, y = view(top(p))
            out.append(f'<circle cx="{x:.1f}" cy="{y:.1f}" r="2" fill="#bbb"/>')
    # every third step, from the second: the middle of its swing
    names = [f["name"] for f in rig["feet"]]
    for step in walk.steps[1::3]:
        frame = float(round((step.start_frame + step.end_frame) / 2))
        row = next(r for r in track if r[0] == frame)
        colour = COLOURS[names.index(step.foot) % len(COLOURS)]
        pts = " ".join("{:.1f},{:.1f}".format(*view(p)) for p in row[2])
        out.append(f'<polygon points="{pts}" fill="{colour}" fill-opacity=".10" '
                   f'stroke="{colour}" stroke-width="1.5"/>')
        for p in row[2]:
            x, y = view(p)
            out.append(f'<circle cx="{x:.1f}" cy="{y:.1f}" r="3.5" fill="{colour}"/>')
        x, y = view(row[1])
        out.append(f'<circle cx="{x:.1f}" cy="{y:.1f}" r="5" fill="white" '
                   f'stroke="{colour}" stroke-width="2"/>')
        where = "inside" if row[3] else "outside"
        out.append(text(x + 10, y + 4, f"frame {int(frame)}: {step.foot} swings; {where}", 10,
                        fill=colour))
    # the centre of mass's track: red where it leaves the standing feet's polygon
    run, state = [], None
    for frame, mass, hull, inside in track + [(None, None, None, "end")]:
        bad = inside is False
        if state is not None and (inside == "end" or bad != state):
            if mass is not None:
                run.append(view(mass))
            out.append(polyline(run, BAD if state else "#222", 2.4 if state else 1.4))
            run = run[-1:]
        if mass is None:
            break
        run.append(view(mass))
        state = bad
    return out


def support(args, made):
    rig = made.rig("quadruped")
    walks = {s: made.walk("quadruped", s) for s in STYLES}
    pts = [top(p) for w in walks.values() for s in w.steps for p in (s.start, s.end)]
    pts += [r[1] for w in walks.values() for r in support_track(w, rig)]
    a_lo, a_hi = min(p[0] for p in pts), max(p[0] for p in pts)
    c_lo, c_hi = min(p[1] for p in pts) - 0.05, max(p[1] for p in pts) + 0.05
    px = 290
    panel_w = 430
    top_y = 120
    height = int(top_y + (c_hi - c_lo) * px + 110)
    width = 2 * panel_w + 2 * MARGIN
    svg = svg_open(width, height)
    svg.append(text(MARGIN, 30, "A quadruped over hills, from above: its centre of mass "
                    "over its standing feet", 16, "bold"))
    printed = []
    for k, (style, title) in enumerate((("thesis", "thesis: a key a step at the feet's "
                                         "centroid"),
                                        ("natural", "natural: solved each frame over "
                                         "the feet"))):
        f = bf.figures(walks[style], rig)
        caption = [f"centre of mass over the standing feet in {100 * f['support']:.1f}% "
                   f"of frames", f"(of {f['frames']} frames, three or more feet down)"]
        track = support_track(walks[style], rig)
        polys = [r for r in track if r[3] is not None]
        mine = sum(r[3] for r in polys) / len(polys)
        assert abs(mine - f["support"]) < 1e-9, (mine, f["support"])
        left = MARGIN + k * panel_w
        mid = left + 130
        x0 = mid - (a_lo + a_hi) / 2 * px
        y0 = top_y + c_hi * px

        def view(p, x0=x0, y0=y0):
            return x0 + p[0] * px, y0 - p[1] * px
        svg += support_panel(walks[style], rig, view, left, title, caption)
        printed.append(f"quadruped, {style}: {caption[0]}")
    svg.append(f'<polygon points="{MARGIN},{height - 58} {MARGIN + 20},{height - 58} '
               f'{MARGIN + 10},{height - 44}" fill="#4e79a7" fill-opacity=".12" '
               f'stroke="#4e79a7" stroke-width="1.5"/>')
    svg.append(text(MARGIN + 28, height - 46, "the standing feet and their polygon mid-swing "
                    "in every third step, coloured by the swinging foot; a ring: the centre "
                    "of mass then", 11))
    svg.append(line(MARGIN, height - 26, MARGIN + 20, height - 26, "#222", 1.4))
    svg.append(line(MARGIN + 20, height - 26, MARGIN + 40, height - 26, BAD, 2.4))
    svg.append(text(MARGIN + 48, height - 22, "the centre of mass's track, every frame; red "
                    "where it is outside the standing feet's polygon; grey dots: every "
                    "foothold", 11))
    svg.append(text(width - MARGIN, height - 70, "walking up the page (+Z); left (+X) on "
                    "the left", 11, anchor="end"))
    svg.append(scale_bar(width - MARGIN - 0.5 * px, height - 96, 0.5 * px).replace(
        ">1 m<", ">0.5 m<"))
    svg.append("</svg>\n")
    return svg, printed


# ---------------------------------------------------------------------------
# gait: which feet stand when

def gait_panel(walk, rig, x0, y0, w, last, title, notes, shade):
    names = [f["name"] for f in rig["feet"]]
    row, bar = 22, 14
    h = row * len(names)
    _, spans = feet_down(walk, rig)
    out = [text(MARGIN, y0 - 10 - 16 * len(notes), title, 14, "bold")]
    out += [text(MARGIN, y0 - 8 - 16 * (len(notes) - 1 - k), words, 12, fill="#444")
            for k, words in enumerate(notes)]

    def x(frame):
        return x0 + (frame - 1) / (last - 1) * w

    out.append(f'<rect x="{x0}" y="{y0}" width="{w}" height="{h}" fill="#fafaf8" '
               f'stroke="#ccc"/>')
    for a, b, n in spans:
        if n >= shade:
            out.append(f'<rect x="{x(a):.1f}" y="{y0}" width="{x(b) - x(a):.1f}" '
                       f'height="{h}" fill="#9a9a9a" fill-opacity=".35"/>')
    for k, name in enumerate(names):
        cy = y0 + k * row + (row - bar) / 2
        colour = COLOURS[k % len(COLOURS)]
        out.append(text(x0 - 8, cy + bar - 3, name, 11, anchor="end"))
        swings = sorted((s.start_frame, s.end_frame) for s in walk.steps if s.foot == name)
        t = walk.start_frame
        for a, b in swings + [(walk.end_frame, walk.end_frame)]:
            if a > t:
                out.append(f'<rect x="{x(t):.1f}" y="{cy:.1f}" width="{x(a) - x(t):.1f}" '
                           f'height="{bar}" fill="{colour}"/>')
            elif a == t and b > a:
                # standing for an instant only (the walk's first frame, a lift at once)
                out.append(line(x(t), cy, x(t), cy + bar, colour, 2))
            t = max(t, b)
    for frame in range(1, int(last) + 1):
        if frame % 12 == 1:
            out.append(line(x(frame), y0 + h, x(frame), y0 + h + 4, "#888"))
            out.append(text(x(frame), y0 + h + 15, f"{frame}", 10, anchor="middle"))
    return out, h


def same_swings(a, b):
    return [(s.foot, s.start_frame, s.end_frame) for s in a.steps] == \
        [(s.foot, s.start_frame, s.end_frame) for s in b.steps]


def gait(args, made):
    biped, quad = made.rig("biped"), made.rig("quadruped")
    panels, printed = [], []
    for style in STYLES:
        walk = made.walk("ramp", style)
        share, _ = feet_down(walk, biped)
        both = share.get(2, 0.0)
        assert abs(both - bf.double_support(walk, biped)) < 1e-9
        words = (f"both feet down {100 * both:.1f}% of the time (shaded); "
                 f"duty factor {duty_factor(walk, biped):.2f}")
        printed.append(f"biped, {style}: {words}")
        panels.append((walk, biped, f"biped, {style}: 10 steps across the ramp", [words], 2))
    quads = {s: made.walk("quadruped", s) for s in STYLES}
    notes = []
    for style in STYLES:
        share, _ = feet_down(quads[style], quad)
        three = sum(v for n, v in share.items() if n >= 3)
        words = (f"three or more feet down {100 * three:.1f}% of the time, all four "
                 f"{100 * share.get(4, 0.0):.1f}%; duty factor "
                 f"{duty_factor(quads[style], quad):.2f}")
        printed.append(f"quadruped, {style}: {words}")
        notes.append(words if style == "natural" else f"thesis: {words}")
    # the thesis' duty factor, 1 - 1/groups, is the rig's 0.75: one panel for both
    same = same_swings(quads["natural"], quads["thesis"])
    notes[1] += ": the same swings" if same else ": other swings (not drawn)"
    panels.append((quads["natural"], quad, "quadruped, natural: 12 steps over the hills",
                   notes, 4))
    last = max(p[0].end_frame for p in panels)
    width, x0 = 960, MARGIN + 70
    w = width - x0 - MARGIN
    y, svg_body = 60, []
    for walk, rig, title, notes, shade in panels:
        y += 16 * len(notes) + 34
        out, h = gait_panel(walk, rig, x0, y, w, last, title, notes, shade)
        svg_body += out
        y += h + 34
    svg_body.append(text(x0 + w / 2, y - 3, "frame", 11, anchor="middle"))
    height = int(y + 46)
    svg = svg_open(width, height)
    svg.append(text(MARGIN, 30, "Gait diagrams: a bar where a foot stands, over the frames",
                    16, "bold"))
    svg.append(text(MARGIN, 50, "natural: the rig's duty factor (biped 0.6, quadruped 0.75), "
                    "each swing centred in its step; thesis: the swings fill their steps",
                    12, fill="#444"))
    svg += svg_body
    svg.append(f'<rect x="{MARGIN}" y="{height - 32}" width="20" height="12" fill="#9a9a9a" '
               f'fill-opacity=".35"/>')
    svg.append(text(MARGIN + 28, height - 22, "shaded: every foot down (a biped's double "
                    "support; the quadruped's four, which its gait never has for longer "
                    "than an instant)", 11))
    svg.append("</svg>\n")
    return svg, printed


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("picture", choices=("reach", "support", "gait"))
    parser.add_argument("output")
    parser.add_argument("--footfall", default=os.environ.get(
        "FOOTFALL_BIN", str(REPO / "build" / "bin" / "footfall")),
        help="the footfall binary (default: $FOOTFALL_BIN or build/bin/footfall)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="body-pictures.") as work:
        made = Walks(args.footfall, work)
        svg, printed = {"reach": reach, "support": support, "gait": gait}[args.picture](args,
                                                                                       made)
    Path(args.output).write_text("\n".join(svg))
    for words in printed:
        print(words)
    return 0


if __name__ == "__main__":
    sys.exit(main())
