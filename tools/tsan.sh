#!/usr/bin/env bash
# Builds the threaded tests (rgbds_slam_thread_tests: the Tracking, LocalMapping and LoopClosing
# threads, unit and end to end; rgbds_gaussian_mapping_thread_tests: the GaussianMapping thread;
# rgbds_system_tests: the four-thread System) with ThreadSanitizer
# into ${RGBDS_TSAN_BUILD_DIR:-build-tsan} and runs them; a data race or a lock-order inversion in
# our code fails the run. tools/test.sh calls it (RGBDS_SKIP_TSAN=1 skips it there). Only those
# targets are built, so the run stays short.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build_dir=${RGBDS_TSAN_BUILD_DIR:-$root/build-tsan}
jobs=${RGBDS_JOBS:-$(nproc)}
start=$(date +%s)

# -O1 keeps the instrumented code fast enough, with assertions on; -g1 gives the reports their
# source lines. A unity build (see tools/sanitize.sh) keeps the compile short.
generator=()
if command -v ninja >/dev/null 2>&1; then generator=(-G Ninja); fi
if [ -f "$build_dir/CMakeCache.txt" ] && ! grep -q '^RGBDS_SANITIZE_BUILD:[A-Z]*=2$' "$build_dir/CMakeCache.txt"; then
  rm -rf "$build_dir"  # an older layout of this build (other flags or generator)
fi
cmake "${generator[@]}" -S "$root" -B "$build_dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1" -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g1" \
  -DCMAKE_CXX_FLAGS="-fsanitize=thread" -DCMAKE_C_FLAGS="-fsanitize=thread" \
  -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=thread" -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=thread" \
  -DCMAKE_UNITY_BUILD=ON -DCMAKE_UNITY_BUILD_BATCH_SIZE=16 \
  -DRGBDS_BUILD_BENCHMARKS=OFF -DRGBDS_WITH_CUDA=OFF -DRGBDS_BUILD_BROWSER_TESTS=OFF \
  -DRGBDS_SANITIZE_BUILD=2 >"$build_dir.configure.log" 2>&1 ||
  { cat "$build_dir.configure.log" >&2; exit 1; }
cmake --build "$build_dir" -j "$jobs" --target rgbds_slam_thread_tests \
  rgbds_gaussian_mapping_thread_tests rgbds_system_tests

# tools/tsan.supp names uninstrumented third-party code only; never our own.
export TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 suppressions=$root/tools/tsan.supp ${TSAN_OPTIONS:-}"

# shellcheck source=gtest_run.sh
source "$root/tools/gtest_run.sh"
run_tests() { gtest_run "$@" || exit 1; }

run_tests "$build_dir/tests/slam/rgbds_slam_thread_tests"
# Every test of the GaussianMapping thread (its mappers use one OpenMP thread, so that libgomp's
# uninstrumented synchronisation stays out of the picture).
run_tests "$build_dir/tests/gaussian/rgbds_gaussian_mapping_thread_tests"
# The System's threaded runs (the Gaussian mapper with one OpenMP thread, as above).
run_tests "$build_dir/tests/app/rgbds_system_tests" \
  'SystemTest.Threaded*:SystemTest.DestroyedWithoutFinish*:SystemTest.FinishIsOnce*'
echo "tsan: the SLAM threads, the GaussianMapping thread and the System's threaded tests passed" \
  "under ThreadSanitizer ($(($(date +%s) - start)) s)"
