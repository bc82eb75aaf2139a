#!/usr/bin/env bash
# Install the Debian packages Footfall needs that this machine lacks.
# Runs apt-get only when something is missing, so `make test` on a machine
# that has everything never touches the network.
set -euo pipefail

#   tools/deps.sh          everything: building, testing, benchmarking
#   tools/deps.sh --build  only what building needs (the Docker images)
packages=(
    build-essential pkg-config
    libsodium-dev libjansson-dev libassimp-dev      # the engine
    libczmq-dev libzmq3-dev libmsgpack-dev          # the farm
    libmicrohttpd-dev                               # the broker's dashboard (--http)
)
if [ "${1:-}" != "--build" ]; then
    packages+=(
        libnanoflann-dev                            # the benchmark's peer
        valgrind clang-format
        clang libclang-rt-14-dev                    # the libFuzzer targets (make fuzz)
        python3 python3-pytest python3-zmq python3-msgpack python3-numpy python3-yaml
        blender                                     # the Blender add-on's headless tests
        iproute2 nftables                           # the fault tests' namespaces and packet loss
        chromium python3-prometheus-client          # the preview's and dashboard's tests
    )
fi
# three.js (bundled into `footfall preview` pages) and the browser tests' tools
# come from the npm registry, pinned by their package-lock.json files.
npm_dirs=(clients/preview)
[ "${1:-}" != "--build" ] && npm_dirs+=(tests/browser)
command -v npm >/dev/null || packages+=(npm)

# `npm ci` only where node_modules is missing or older than its lock file.
s_npm() {
    local dir
    for dir in "${npm_dirs[@]}"; do
        if [ ! -f "$dir/node_modules/.package-lock.json" ] ||
           [ "$dir/package-lock.json" -nt "$dir/node_modules/.package-lock.json" ]; then
            echo "deps: npm ci in $dir"
            (cd "$dir" && npm ci --no-audit --no-fund --ignore-scripts --loglevel=error) ||
                { echo "deps: npm ci failed in $dir (is the npm registry reachable?)" >&2; exit 1; }
        fi
    done
}

missing=()
for p in "${packages[@]}"; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
        missing+=("$p")
    fi
done
if [ ${#missing[@]} -eq 0 ]; then
    s_npm
    exit 0
fi

echo "deps: installing ${missing[*]}"
sudo=""
if [ "$(id -u)" -ne 0 ]; then
    command -v sudo >/dev/null || { echo "deps: need root (or sudo) to install: ${missing[*]}" >&2; exit 1; }
    sudo="sudo"
fi
export DEBIAN_FRONTEND=noninteractive
# Refresh the package lists when they are missing or a day old.
if [ -z "$(find /var/lib/apt/lists -maxdepth 1 -name '*Packages*' -mmin -1440 2>/dev/null | head -n 1)" ]; then
    $sudo apt-get update -qq
fi
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
s_npm
