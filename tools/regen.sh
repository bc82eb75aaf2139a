#!/usr/bin/env bash
# Rewrite the expected files from what the code writes now (make regen):
# the writers' goldens (tests/data/golden), the protocol's hex examples
# (proto/examples.md), and the MEL tool's goldens and tutorial picture.
#
#   tools/regen.sh [BUILD]
#
# Regeneration is not a test run: tests/run refuses the switches used here,
# and this prints no "N passed" line that could be read as one. It ends by
# listing what changed; read that diff before committing it.
set -u
cd "$(dirname "$0")/.."
build=${1:-build}
log=$(mktemp)
trap 'rm -f "$log"' EXIT
status=0
export FF_TEST_DATA=tests/data
FF_UPDATE_GOLDEN=1 "$build/bin/footfall-unit" writers_golden >>"$log" 2>&1 || status=1
FF_UPDATE_EXAMPLES=1 "$build/bin/footfall-unit" proto_examples >>"$log" 2>&1 || status=1
FF_REGEN=1 FOOTFALL_BIN="$build/bin/footfall" FF_BUILD_DIR="$build" \
    /usr/bin/python3 -m pytest -q -p no:cacheprovider tests/mel >>"$log" 2>&1 || status=1
if [ "$status" -ne 0 ]; then
    echo "regen: a regeneration failed; its output (summary lines left out):" >&2
    grep -Ev '^[0-9]+ passed|[0-9]+ (passed|failed).* in [0-9.]+s' "$log" >&2
fi
changed=$(git status --short -- tests/data proto/examples.md docs/clients)
if [ -n "$changed" ]; then
    echo "regen: rewrote (read the diff before committing):"
    echo "$changed"
else
    echo "regen: every expected file already matches"
fi
exit "$status"
