#!/usr/bin/env bash
# The README's second command (and what .ci/run calls): install, build, run the whole test suite,
# then the threaded tests under ThreadSanitizer (tools/tsan.sh, its own build folder;
# RGBDS_SKIP_TSAN=1 skips it), then the suite under AddressSanitizer + UndefinedBehaviorSanitizer
# and short runs of the fuzzers (tools/sanitize.sh, its own build folder; RGBDS_SKIP_ASAN=1 skips
# it). See docs/user-guide.md "Failure behaviour".
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build_dir=${RGBDS_BUILD_DIR:-$root/build}
start=$(date +%s)

bash "$root/tools/install_deps.sh" --browser
bash "$root/tools/build.sh" "$@"
ctest --test-dir "$build_dir" --output-on-failure -j "${RGBDS_JOBS:-$(nproc)}"
echo "test: the suite passed ($(($(date +%s) - start)) s with the install and the build)"
if [[ "${RGBDS_SKIP_TSAN:-0}" != 1 ]]; then bash "$root/tools/tsan.sh"; fi
if [[ "${RGBDS_SKIP_ASAN:-0}" != 1 ]]; then bash "$root/tools/sanitize.sh"; fi
echo "test: all passed ($(($(date +%s) - start)) s)"
