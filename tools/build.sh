#!/usr/bin/env bash
# Configures and builds RGBDS-SLAM (Release) into ${RGBDS_BUILD_DIR:-build}. Extra arguments go to
# CMake's configure step, e.g. tools/build.sh -DRGBDS_NATIVE=OFF.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build_dir=${RGBDS_BUILD_DIR:-$root/build}
jobs=${RGBDS_JOBS:-$(nproc)}
cmake -S "$root" -B "$build_dir" -DCMAKE_BUILD_TYPE=Release "$@"
cmake --build "$build_dir" -j "$jobs"
