#!/usr/bin/python3
"""Plot one swing of a walk as docs/how-walks-are-made.md shows it: the key
point's forward speed along the step and its height above the ground it
left, frame by frame, for the natural style and the thesis style side by
side (each played back as its format plays it: the natural keys linearly,
the thesis' three keys linearly too, as USD, glTF and the preview do).

    tools/swing-profile.py NATURAL.json THESIS.json FOOT STEP -o OUT.svg

FOOT is a foot's name, STEP which of its swings (0 is its first). Writes a
self-contained SVG (no plotting library: Debian's python3 only). The
picture in docs/how-walks-are-made.md:

    footfall terrain gen plane --size 30 -o plane.ffb
    footfall walk --terrain plane.ffb --rig biped --steps 4 -o natural.json
    footfall walk --terrain plane.ffb --rig biped --steps 4 --style thesis -o thesis.json
    tools/swing-profile.py natural.json thesis.json R_foot 0 -o docs/images/swing-profile.svg
"""

import argparse
import math
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "lib"))
sys.path.insert(0, str(REPO / "clients" / "python"))

import numpy as np  # noqa: E402

import walkfigures as wf  # noqa: E402
from footfall import Walk  # noqa: E402


def profile(walk, foot, index):
    steps = [s for s in walk.steps if s.foot == foot]
    s = steps[index]
    keys = wf.keys_of(walk.foot(foot))
    up = np.array(s.normal_start) + np.array(s.normal_end)
    up /= np.linalg.norm(up)
    chord = np.array(s.end) - np.array(s.start)
    chord -= up * np.dot(chord, up)
    unit = chord / np.linalg.norm(chord)
    # as a DCC plays it: at each frame (speeds between frames, at their middle)
    frames = np.arange(s.start_frame, s.end_frame + 1e-9, 1.0)
    pts = [wf.play(keys, f)[0] for f in frames]
    speed = [float(np.dot(b - a, unit)) / (fb - fa)
             for a, b, fa, fb in zip(pts, pts[1:], frames, frames[1:])]
    height = [float(np.dot(p - np.array(s.start), up)) for p in pts]
    span = s.end_frame - s.start_frame
    t = [(f - s.start_frame) / span for f in frames]
    mids = [((a + b) / 2 - s.start_frame) / span for a, b in zip(frames, frames[1:])]
    return t, mids, speed, height


def polyline(xs, ys, x0, y0, w, h, ymax, colour, dash=""):
    pts = " ".join(f"{x0 + x * w:.1f},{y0 + h - (y / ymax) * h:.1f}" for x, y in zip(xs, ys))
    extra = f' stroke-dasharray="{dash}"' if dash else ""
    return (f'<polyline fill="none" stroke="{colour}" stroke-width="2"{extra} '
            f'points="{pts}"/>')


def panel(title, x0, y0, w, h, series, ymax, unit):
    out = [f'<text x="{x0}" y="{y0 - 8}" font-size="13" font-weight="bold">{title}</text>',
           f'<rect x="{x0}" y="{y0}" width="{w}" height="{h}" fill="#f6f6f4" stroke="#ccc"/>']
    for k in range(5):
        y = y0 + h - k * h / 4
        out.append(f'<line x1="{x0}" x2="{x0 + w}" y1="{y:.1f}" y2="{y:.1f}" stroke="#ddd"/>')
        out.append(f'<text x="{x0 - 6}" y="{y + 4:.1f}" font-size="10" text-anchor="end">'
                   f'{ymax * k / 4:.2g}</text>')
    for k in range(6):
        x = x0 + k * w / 5
        out.append(f'<text x="{x:.1f}" y="{y0 + h + 14}" font-size="10" '
                   f'text-anchor="middle">{k * 20}%</text>')
    out.append(f'<text x="{x0 + w / 2}" y="{y0 + h + 30}" font-size="11" '
               f'text-anchor="middle">through the swing (lift to landing)</text>')
    out.append(f'<text x="{x0 - 40}" y="{y0 + h / 2}" font-size="11" text-anchor="middle" '
               f'transform="rotate(-90 {x0 - 40} {y0 + h / 2})">{unit}</text>')
    for xs, ys, colour, dash in series:
        out.append(polyline(xs, ys, x0, y0, w, h, ymax, colour, dash))
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("natural")
    parser.add_argument("thesis")
    parser.add_argument("foot")
    parser.add_argument("step", type=int)
    parser.add_argument("-o", "--output", required=True)
    args = parser.parse_args()
    nt, nm, ns, nh = profile(Walk.load(args.natural), args.foot, args.step)
    tt, tm, ts, th = profile(Walk.load(args.thesis), args.foot, args.step)
    smax = max(max(ns), max(ts)) * 1.1
    hmax = max(max(nh), max(th)) * 1.1
    svg = ['<svg xmlns="http://www.w3.org/2000/svg" width="860" height="330" '
           'font-family="sans-serif">',
           '<rect width="860" height="330" fill="white"/>']
    svg += panel("Forward speed along the step", 70, 40, 330, 220,
                 [(nm, ns, "#1f77b4", ""), (tm, ts, "#d62728", "6 4")], smax,
                 "m per frame")
    svg += panel("Height above the lift's ground", 500, 40, 330, 220,
                 [(nt, nh, "#1f77b4", ""), (tt, th, "#d62728", "6 4")], hmax, "m")
    svg.append('<line x1="70" x2="100" y1="316" y2="316" stroke="#1f77b4" stroke-width="2"/>'
               '<text x="106" y="320" font-size="11">natural: eased, one peak, early rise, '
               'heel-first landing</text>'
               '<line x1="470" x2="500" y1="316" y2="316" stroke="#d62728" stroke-width="2" '
               'stroke-dasharray="6 4"/><text x="506" y="320" font-size="11">thesis: lift, mid, '
               'land played linearly (a V)</text>')
    svg.append("</svg>\n")
    Path(args.output).write_text("\n".join(svg))
    return 0


if __name__ == "__main__":
    sys.exit(main())
