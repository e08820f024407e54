#!/usr/bin/env bash
# The test suite under AddressSanitizer + UndefinedBehaviorSanitizer, and short runs of the
# libFuzzer targets, from one clang build in ${RGBDS_ASAN_BUILD_DIR:-build-asan}: every library is
# compiled with ASan, UBSan (no recovery: the first report fails) and LeakSanitizer at exit, the
# parsers also with libFuzzer's coverage instrumentation, so the tests and the fuzzers share it.
# tools/test.sh (CI) calls it after the plain suite (RGBDS_SKIP_ASAN=1 skips it there); docs/user-guide.md
# "Failure behaviour" lists what it found.
#
#   bash tools/sanitize.sh            build, ctest (all but the browser, `long` and `real-data` tests), then each fuzzer
#   RGBDS_FUZZ_SECONDS=600 bash tools/sanitize.sh    longer fuzzing (default 60 s per target)
#
# -O2 (the synthetic renderer's tests ran 1.6x slower at -O1), assertions on (Eigen's index
# checks included), line tables only; a unity build (each library's and test program's sources
# compiled together), which parses the heavy headers (Eigen, OpenCV, Ceres, GoogleTest) once per
# batch instead of once per file. Benchmarks, CUDA and the browser tests' programs are not built:
# nothing here runs them.
#
# A fuzzer's crash input is kept in build-asan/fuzz/<target>/crash-*; turn it into a regression
# test (see docs/user-guide.md "Failure behaviour").
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build_dir=${RGBDS_ASAN_BUILD_DIR:-$root/build-asan}
jobs=${RGBDS_JOBS:-$(nproc)}
fuzz_seconds=${RGBDS_FUZZ_SECONDS:-60}
start=$(date +%s)

cc=$(command -v clang-14 || command -v clang)
cxx=$(command -v clang++-14 || command -v clang++)
generator=()
if command -v ninja >/dev/null 2>&1; then generator=(-G Ninja); fi
if [ -f "$build_dir/CMakeCache.txt" ] && ! grep -q '^RGBDS_SANITIZE_BUILD:[A-Z]*=2$' "$build_dir/CMakeCache.txt"; then
  rm -rf "$build_dir"  # an older layout of this build (other flags or generator)
fi
# (tests/fuzz/CMakeLists.txt adds libFuzzer's coverage instrumentation to the parsers' sources.)
# Eigen switches to its own over-allocating aligned_malloc under ASan (__SANITIZE_ADDRESS__), while
# Debian's uninstrumented Ceres frees Eigen blocks with plain free(): both sides must use malloc
# (ASan's is 16-byte aligned, as EIGEN_MAX_ALIGN_BYTES=16 needs; see cmake/RgbdsHelpers.cmake).
flags="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
flags="$flags -DEIGEN_MALLOC_ALREADY_ALIGNED=1"
cmake "${generator[@]}" -S "$root" -B "$build_dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -gline-tables-only" \
  -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O2 -gline-tables-only" \
  -DCMAKE_C_COMPILER="$cc" -DCMAKE_CXX_COMPILER="$cxx" \
  -DCMAKE_CXX_FLAGS="$flags" -DCMAKE_C_FLAGS="$flags" \
  -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" \
  -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=address,undefined" \
  -DCMAKE_UNITY_BUILD=ON -DCMAKE_UNITY_BUILD_BATCH_SIZE=16 \
  -DRGBDS_BUILD_BENCHMARKS=OFF -DRGBDS_WITH_CUDA=OFF -DRGBDS_BUILD_BROWSER_TESTS=OFF \
  -DRGBDS_BUILD_FUZZERS=ON -DRGBDS_SANITIZE_BUILD=2 >"$build_dir.configure.log" 2>&1 ||
  { cat "$build_dir.configure.log" >&2; exit 1; }
cmake --build "$build_dir" -j "$jobs"
built=$(date +%s)

# The suite runs without ASan's fake stacks (detect_stack_use_after_return: 1.5x slower on the
# SLAM tests); the fuzzers, whose inputs reach the parsers' stack buffers, run with them.
asan_options="detect_leaks=1:abort_on_error=1:strict_init_order=1:check_initialization_order=1"
user_asan_options=${ASAN_OPTIONS:-}
export ASAN_OPTIONS="$asan_options:detect_stack_use_after_return=0 $user_asan_options"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1 ${UBSAN_OPTIONS:-}"
export LSAN_OPTIONS="suppressions=$root/tools/lsan.supp ${LSAN_OPTIONS:-}"
# The browser tests run Chromium, which is not instrumented; tests labelled `long` (the soft-scene
# tracking test renders 300 frames: 36 s plain, 330 s under ASan; the System's loop and pacing
# runs, 265 s for the pacing one) and `real-data` (accuracy on the TUM excerpt) reach no code the
# other tests do not and run in the plain suite only. Everything else runs here.
ctest --test-dir "$build_dir" --output-on-failure -j "$jobs" -LE 'browser|long|real-data'
tested=$(date +%s)

ASAN_OPTIONS="$asan_options:detect_stack_use_after_return=1 $user_asan_options" \
  RGBDS_JOBS=$jobs bash "$root/tools/fuzz.sh" "$build_dir" "$fuzz_seconds"
echo "sanitize: build $((built - start)) s; the test suite passed under ASan + UBSan" \
  "($((tested - built)) s); the fuzzers ran ${fuzz_seconds} s each without a finding" \
  "($(($(date +%s) - tested)) s)"
