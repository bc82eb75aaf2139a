#!/usr/bin/env bash
# The reliability figures: faults, load, fuzzing and malformed traffic.
#
#   tools/reliability.sh [--build DIR] [--scale short|full] [--fuzz-seconds N]
#
# Runs tests/fault, tests/load and tests/hostile at the scale given (each
# scenario writes its figures to DIR/reliability/fragments/), the libFuzzer
# targets for N seconds each (full scale; the short scale reads the fuzz.json
# that make fuzz or tests/run left, when there is one), then
# tools/reliability_report.py: the table on stdout, DIR/reliability.json.
# Full scale measures the plain builds (the figures); the short scale, which
# `make test` runs, the ASan + UBSan builds (a memory error fails it). The
# hostile corpus always runs against the ASan builds: surviving it there is
# the stronger claim. Ends with "N passed, N failed, N skipped" (pytest's
# skips listed with their reasons, -rs, for tests/run to judge).
set -u
cd "$(dirname "$0")/.."
build=build
scale=full
fuzz_seconds=${FUZZ_SECONDS:-60}
while [ $# -gt 0 ]; do
    case "$1" in
        --build) build=$2; shift 2 ;;
        --scale) scale=$2; shift 2 ;;
        --fuzz-seconds) fuzz_seconds=$2; shift 2 ;;
        *) echo "usage: tools/reliability.sh [--build DIR] [--scale short|full] [--fuzz-seconds N]" >&2
           exit 64 ;;
    esac
done
case "$scale" in short|full) ;; *) echo "tools/reliability.sh: --scale short or full" >&2; exit 64 ;; esac

python=/usr/bin/python3
fragments="$build/reliability/fragments"
rm -rf "$fragments"
mkdir -p "$fragments"
passed=0
failed=0
skipped=0

plain="$build/bin"
san="$build/san/bin"
measured=$plain
[ "$scale" = short ] && measured=$san

# One pytest suite; its counts are added to the totals.
suite() {
    local name=$1 bin=$2 log status p f
    shift 2
    log=$(mktemp)
    echo "== reliability: $name ($scale, $bin)"
    env FF_RELIABILITY_OUT="$PWD/$fragments" FF_RELIABILITY_SCALE="$scale" \
        FF_FARM_BIN="$bin" FOOTFALL_BIN="$bin/footfall" FF_BUILD_DIR="$build" \
        PYTHONPATH="$PWD/clients/python" ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1}" \
        "$python" -m pytest -q -rs -p no:cacheprovider "$@" 2>&1 | tee "$log"
    status=${PIPESTATUS[0]}
    # pytest's last line: "N failed, N passed, N skipped, N errors in T s"
    last=$(grep -E ' in [0-9.]+s' "$log" | tail -n 1)
    p=$(echo "$last" | grep -Eo '[0-9]+ passed' | grep -Eo '[0-9]+' || true)
    f=$(echo "$last" | grep -Eo '[0-9]+ (failed|errors?)' | awk '{n += $1} END {print n + 0}')
    s=$(echo "$last" | grep -Eo '[0-9]+ skipped' | grep -Eo '[0-9]+' || true)
    p=${p:-0}
    f=${f:-0}
    s=${s:-0}
    [ "$status" -ne 0 ] && [ "$f" -eq 0 ] && f=1
    passed=$((passed + p))
    failed=$((failed + f))
    skipped=$((skipped + s))
    rm -f "$log"
}

suite "faults" "$measured" tests/fault
suite "load" "$measured" tests/load
suite "malformed traffic" "$san" tests/hostile

fuzz_json="$build/fuzz/fuzz.json"
if [ "$scale" = full ]; then
    echo "== reliability: fuzzing, $fuzz_seconds s a target"
    if make --no-print-directory fuzz BUILD="$build" FUZZ_SECONDS="$fuzz_seconds"; then
        passed=$((passed + 1))
    else
        failed=$((failed + 1))
    fi
fi

echo "== reliability: figures"
if "$python" tools/reliability_report.py --fragments "$fragments" --fuzz "$fuzz_json" \
    --scale "$scale" --out "$build/reliability.json"; then
    passed=$((passed + 1))
else
    failed=$((failed + 1))
fi
echo "$passed passed, $failed failed, $skipped skipped"
[ "$failed" -eq 0 ]
