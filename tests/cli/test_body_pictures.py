"""tools/body-pictures.py, which draws the pictures of the body that walks
(docs/how-walks-are-made.md) and prints the figures it draws on them: on
fresh walks those figures say what the natural style promises (every
standing leg within reach.max, a quadruped's centre of mass over its feet,
a biped on both feet a fifth of the time) and what the thesis style does
(legs past straight, the centre of mass off its feet, no double support),
so the pictures cannot quietly start saying something else."""

import re
import subprocess
import xml.etree.ElementTree as ET

import cli_helpers
from cli_helpers import REPO

TOOL = REPO / "tools" / "body-pictures.py"
REACH_MAX = 0.97


def picture(kind, out):
    """Runs the subcommand into `out`; the figures it printed, one a line,
    each of which the picture shows."""
    done = subprocess.run(["/usr/bin/python3", str(TOOL), kind, str(out),
                           "--footfall", str(cli_helpers.FOOTFALL)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    root = ET.parse(out).getroot()   # well-formed XML
    assert root.tag == "{http://www.w3.org/2000/svg}svg"
    shown = {"".join(t.itertext()) for t in root.iter("{http://www.w3.org/2000/svg}text")}
    lines = done.stdout.splitlines()
    assert lines, "the tool printed no figures"
    for words in lines:
        # "walk, style: figures": the picture shows the figures
        said = words.split(": ", 1)[1]
        assert any(said in t for t in shown), (words, shown)
    return lines


def figure(lines, prefix, pattern):
    line = next(x for x in lines if x.startswith(prefix))
    match = re.search(pattern, line)
    assert match, line
    return [float(g) for g in match.groups()]


def test_reach(tmp_path):
    lines = picture("reach", tmp_path / "reach.svg")
    assert len(lines) == 4, lines
    pattern = r"longest standing leg ([0-9.]+) of its length; ([0-9.]+)% of .* beyond 0.97"
    for where in ("ramp", "hills"):
        longest, over = figure(lines, f"{where}, natural:", pattern)
        assert longest <= REACH_MAX + 1e-4 and over == 0, lines
        longest, over = figure(lines, f"{where}, thesis:", pattern)
        assert longest > 1.0 and over > 0, lines


def test_support(tmp_path):
    lines = picture("support", tmp_path / "support.svg")
    assert len(lines) == 2, lines
    pattern = r"centre of mass over the standing feet in ([0-9.]+)% of frames"
    natural, = figure(lines, "quadruped, natural:", pattern)
    thesis, = figure(lines, "quadruped, thesis:", pattern)
    assert natural >= 95, lines
    assert thesis < natural, lines


def test_gait(tmp_path):
    lines = picture("gait", tmp_path / "gait.svg")
    assert len(lines) == 4, lines
    pattern = r"both feet down ([0-9.]+)% of the time .*duty factor ([0-9.]+)"
    both, duty = figure(lines, "biped, natural:", pattern)
    assert abs(both / 100 - 0.2) <= 0.02 and abs(duty - 0.6) < 0.005, lines
    both, duty = figure(lines, "biped, thesis:", pattern)
    assert both / 100 < 0.05 and abs(duty - 0.5) < 0.005, lines
    pattern = r"three or more feet down ([0-9.]+)% of the time, all four ([0-9.]+)%"
    for style in ("natural", "thesis"):
        three, four = figure(lines, f"quadruped, {style}:", pattern)
        assert three == 100 and four == 0, lines
