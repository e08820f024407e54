#!/usr/bin/env bash
# Configures and builds RGBDS-SLAM (Release) into ${RGBDS_BUILD_DIR:-build}. Extra arguments go to
# CMake's configure step, e.g. tools/build.sh -DRGBDS_NATIVE=OFF.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build_dir=${RGBDS_BUILD_DIR:-$root/build}
jobs=${RGBDS_JOBS:-$(nproc)}
# A unity build: CMake compiles each target's sources in batches of 16, so the heavy headers
# (Eigen, OpenCV, Ceres, GoogleTest) are parsed once per batch. From scratch on 2 cores, without
# ccache, rgbds_slam took 196 s instead of 491 s. RGBDS_UNITY=0 builds file by file, which rebuilds
# faster after editing one file (docs/user-guide.md "Building by hand" does that).
unity=ON
if [[ "${RGBDS_UNITY:-1}" == 0 ]]; then unity=OFF; fi
cmake -S "$root" -B "$build_dir" -DCMAKE_BUILD_TYPE=Release -DCMAKE_UNITY_BUILD=$unity \
  -DCMAKE_UNITY_BUILD_BATCH_SIZE=16 "$@"
cmake --build "$build_dir" -j "$jobs"
