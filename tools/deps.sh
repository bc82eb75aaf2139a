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
)
if [ "${1:-}" != "--build" ]; then
    packages+=(
        libnanoflann-dev                            # the benchmark's peer
        valgrind clang-format
        clang libclang-rt-14-dev                    # the libFuzzer targets (make fuzz)
        python3 python3-pytest python3-zmq python3-msgpack python3-numpy python3-yaml
        blender                                     # the Blender add-on's headless tests
        iproute2 nftables                           # the fault tests' namespaces and packet loss
    )
fi

missing=()
for p in "${packages[@]}"; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
        missing+=("$p")
    fi
done
[ ${#missing[@]} -eq 0 ] && exit 0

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
