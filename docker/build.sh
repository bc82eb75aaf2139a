#!/usr/bin/env bash
# The build steps of both images, as one script: the Dockerfiles run it, and
# tests/docker runs it on the host, so what the images do is tested here even
# without a Docker engine.
#
#   docker/build.sh SOURCE PREFIX [BUILD]
#
# Installs what the build needs (tools/deps.sh: apt-get, only what is
# missing), builds Footfall from SOURCE in BUILD (default SOURCE/build), and
# installs the programs under PREFIX.
set -euo pipefail
source_dir=$(cd "${1:?usage: build.sh SOURCE PREFIX [BUILD]}" && pwd)
prefix=${2:?usage: build.sh SOURCE PREFIX [BUILD]}
build=${3:-$source_dir/build}

"$source_dir/tools/deps.sh" --build
make -C "$source_dir" -j"$(nproc)" BUILD="$build" all
make -C "$source_dir" BUILD="$build" install PREFIX="$prefix"
for program in footfall footfall-broker footfall-worker; do
    "$prefix/bin/$program" --help > /dev/null
done
echo "build.sh: installed footfall, footfall-broker and footfall-worker in $prefix/bin"
