#!/usr/bin/env bash
# The README's second command (and what .ci/run calls): install, build, run the whole test suite.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build_dir=${RGBDS_BUILD_DIR:-$root/build}

bash "$root/tools/install_deps.sh" --browser
bash "$root/tools/build.sh" "$@"
ctest --test-dir "$build_dir" --output-on-failure -j "${RGBDS_JOBS:-$(nproc)}"
# The threaded SLAM tests under ThreadSanitizer (own build dir; RGBDS_SKIP_TSAN=1 skips them).
if [[ "${RGBDS_SKIP_TSAN:-0}" != 1 ]]; then bash "$root/tools/tsan.sh"; fi
