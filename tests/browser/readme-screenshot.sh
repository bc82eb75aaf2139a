#!/usr/bin/env bash
# docs/images/preview.png, the README's picture of `footfall preview`
# (docs/preview.md): a quadruped over generated hills, mid-walk, in headless
# Chromium at 1280 x 800. Run from anywhere, after `make` and `make deps`:
#   tests/browser/readme-screenshot.sh [OUT.png]
set -euo pipefail
cd "$(dirname "$0")/../.."
footfall=${FOOTFALL_BIN:-build/bin/footfall}
out=${1:-docs/images/preview.png}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$footfall" terrain gen hills --size 8 --separation 0.025 -o "$work/hills.ffb"
"$footfall" walk --terrain "$work/hills.ffb" --rig quadruped --steps 12 --turn 4 -o "$work/walk.json"
"$footfall" preview "$work/walk.json" --terrain "$work/hills.ffb" -o "$work/walk.html"
node tests/browser/preview.mjs screenshot "$work/walk.html" "$out" 61
echo "$out"
