#!/usr/bin/env bash
# make demo: a hilly terrain, a biped and a spider walking over it, written as
# JSON, MEL and SVG, the biped also as USD and glTF and as a page that plays it
# in a browser. Everything runs in-process: no server to start.
set -euo pipefail
footfall=${1:-build/bin/footfall}
out=build/demo
mkdir -p "$out"

echo "demo: generating hills (30 m square, a sample every 5 cm)"
"$footfall" terrain gen hills --size 30 --separation 0.05 -o "$out/hills.ffb"
"$footfall" terrain info "$out/hills.ffb" > "$out/hills.json"

echo "demo: rigs"
"$footfall" rig template biped -o "$out/biped.json"
"$footfall" rig template spider --scale 4 -o "$out/spider.json"

echo "demo: a biped, 16 steps turning gently; a spider, 40 steps"
for format in json mel svg; do
    "$footfall" walk --terrain "$out/hills.ffb" --rig "$out/biped.json" --steps 16 --turn 4 \
        --at -2,1,-8 -o "$out/biped-walk.$format"
    "$footfall" walk --terrain "$out/hills.ffb" --rig "$out/spider.json" --steps 40 \
        --at 3,0.3,-6 --facing -0.3,0,1 -o "$out/spider-walk.$format"
done
echo "demo: the biped for the pipeline (USD, glTF) and for a browser (preview)"
"$footfall" export "$out/biped-walk.json" -o "$out/biped-walk.usda"
"$footfall" export "$out/biped-walk.json" -o "$out/biped-walk.glb"
"$footfall" preview "$out/biped-walk.json" --terrain "$out/hills.ffb" -o "$out/biped-walk.html"

cat <<EOM

demo: done. Written in $out/:
  hills.ffb                  the terrain (binary; $(grep -o '"points": [0-9]*' "$out/hills.json" | grep -o '[0-9]*') samples; its id and bounds in hills.json)
  biped.json, spider.json    the rigs
  biped-walk.json            the walk: steps, per-foot and body keys (docs/walk-format.md)
  biped-walk.mel             source it in Maya: keys each foot's IK handle and the body
  biped-walk.svg             the footsteps from above and from the side
  biped-walk.usda, .glb      the same walk as USD and glTF 2.0, for any other tool
  biped-walk.html            open it in a browser: the walk over the terrain, to play and scrub
  spider-walk.{json,mel,svg} the same for the spider
Open the SVGs, or biped-walk.html, in a browser for a look without Maya.
EOM
