"""tools/walk-pictures.py, which draws the README's pictures and prints on
them the figures it measures: on a fresh flight and a fresh turn its
figures say what the natural style promises (nothing inside a sole, no
crossing) and what the thesis style does (toes in risers, feet crossing),
so the pictures cannot quietly start saying something else."""

import re
import subprocess

from cli_helpers import REPO, run_ok

TOOL = REPO / "tools" / "walk-pictures.py"


def picture(*args):
    done = subprocess.run(["/usr/bin/python3", str(TOOL), *map(str, args)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr


def figures(svg):
    return re.findall(r">([^<]*(?:standing flat|step width)[^<]*)<", svg.read_text())


def test_stairs(terrain, tmp_path):
    stairs = terrain("stairs", 6, 0.02)
    rig = tmp_path / "biped.json"
    run_ok(["rig", "template", "biped", "-o", rig])
    walks = {}
    for style in ("natural", "thesis"):
        walks[style] = tmp_path / f"{style}.json"
        run_ok(["walk", "--terrain", stairs, "--rig", rig, "--steps", 10, "--step-length", 0.6,
                "--at", "0,0,-1.5", "--facing", "0,0,1", "--style", style, "-o", walks[style]])
    out = tmp_path / "stairs.svg"
    picture("stairs", stairs, rig, walks["natural"], walks["thesis"], "-o", out)
    natural, thesis = figures(out)
    assert natural.startswith("0 of "), natural
    inside = int(thesis.split(" of ")[0])
    assert inside >= 3, thesis
    assert "no swinging sole goes into the ground" in out.read_text()
    assert re.search(r"a swinging sole goes [0-9.]+ cm into the ground", out.read_text())


def test_turn(terrain, tmp_path):
    plane = terrain("plane", 30, 0.05)
    rig = tmp_path / "biped.json"
    run_ok(["rig", "template", "biped", "-o", rig])
    walks = {}
    for style in ("natural", "thesis"):
        walks[style] = tmp_path / f"{style}.json"
        run_ok(["walk", "--terrain", plane, "--rig", rig, "--steps", 9, "--turn", 30,
                "--style", style, "-o", walks[style]])
    out = tmp_path / "turn.svg"
    picture("turn", rig, walks["natural"], walks["thesis"], "-o", out)
    natural, thesis = figures(out)
    width = lambda line: float(re.search(r"least step width (-?[0-9.]+) cm", line).group(1))  # noqa: E731
    assert width(natural) >= 10 and "; 0 of 9 landings" in natural, natural
    assert width(thesis) < 0, thesis
