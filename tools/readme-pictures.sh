#!/usr/bin/env bash
# Remake the pictures of README.md and docs/how-walks-are-made.md from what
# the engine writes now (make pictures):
#   docs/images/biped-on-stairs.svg   a biped climbing a flight, natural over thesis
#   docs/images/turn-from-above.svg   a biped turning 30 degrees a step, both styles
#   docs/images/swing-profile.svg     one swing's speed and height, both styles
#   docs/images/biped-on-hills.svg    make demo's biped (footfall walk --format svg)
#   docs/images/spider-on-hills.svg   make demo's spider
#   docs/images/reach-on-a-slope.svg  a biped's standing legs' reach, ramp and hills, both styles
#   docs/images/quadruped-support.svg a quadruped's centre of mass over its feet, both styles
#   docs/images/gait-diagram.svg      when each foot stands: biped both styles, quadruped
#   docs/images/preview.png           footfall preview in headless Chromium
# Each is measured as it is drawn (tools/walk-pictures.py, tools/body-pictures.py,
# which prints its figures); read the diff, and
# the figures the pictures print, before committing them.
#
#   tools/readme-pictures.sh [BUILD]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
footfall=$build/bin/footfall
python=/usr/bin/python3
images=docs/images
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

echo "pictures: a flight of stairs (0.15 m rises, 0.3 m treads), 10 steps up it"
"$footfall" terrain gen stairs --size 6 --separation 0.02 -o "$work/stairs.ffb"
"$footfall" rig template biped -o "$work/biped.json"
for style in natural thesis; do
    "$footfall" walk --terrain "$work/stairs.ffb" --rig "$work/biped.json" --steps 10 \
        --step-length 0.6 --at 0,0,-1.5 --facing 0,0,1 --style "$style" \
        -o "$work/stairs-$style.json"
done
$python tools/walk-pictures.py stairs "$work/stairs.ffb" "$work/biped.json" \
    "$work/stairs-natural.json" "$work/stairs-thesis.json" -o "$images/biped-on-stairs.svg"

echo "pictures: 9 steps turning 30 degrees a step on a floor"
"$footfall" terrain gen plane --size 30 --separation 0.05 -o "$work/plane.ffb"
for style in natural thesis; do
    "$footfall" walk --terrain "$work/plane.ffb" --rig "$work/biped.json" --steps 9 \
        --turn 30 --style "$style" -o "$work/turn-$style.json" 2>/dev/null
done
$python tools/walk-pictures.py turn "$work/biped.json" "$work/turn-natural.json" \
    "$work/turn-thesis.json" -o "$images/turn-from-above.svg"

echo "pictures: one swing's profile"
for style in natural thesis; do
    "$footfall" walk --terrain "$work/plane.ffb" --rig biped --steps 4 --style "$style" \
        -o "$work/swing-$style.json"
done
$python tools/swing-profile.py "$work/swing-natural.json" "$work/swing-thesis.json" \
    R_foot 0 -o "$images/swing-profile.svg"

echo "pictures: make demo's biped and spider over its hills"
"$footfall" terrain gen hills --size 30 --separation 0.05 -o "$work/hills.ffb"
"$footfall" rig template spider --scale 4 -o "$work/spider.json"
"$footfall" walk --terrain "$work/hills.ffb" --rig biped --steps 16 --turn 4 \
    --at -2,1,-8 -o "$images/biped-on-hills.svg"
"$footfall" walk --terrain "$work/hills.ffb" --rig "$work/spider.json" --steps 40 \
    --at 3,0.3,-6 --facing -0.3,0,1 -o "$images/spider-on-hills.svg"

echo "pictures: the body that walks (tools/body-pictures.py makes its own walks)"
for picture in reach:reach-on-a-slope support:quadruped-support gait:gait-diagram; do
    $python tools/body-pictures.py "${picture%%:*}" "$images/${picture#*:}.svg" \
        --footfall "$footfall"
done

echo "pictures: footfall preview"
FOOTFALL_BIN=$footfall tests/browser/readme-screenshot.sh "$images/preview.png" >/dev/null

git status --short -- "$images"
