#!/usr/bin/env bash
# The test suite under AddressSanitizer + UndefinedBehaviorSanitizer, and short runs of the
# libFuzzer targets, from one clang build in ${RGBDS_ASAN_BUILD_DIR:-build-asan}: every library is
# compiled with ASan, UBSan (no recovery: the first report fails) and libFuzzer's coverage
# instrumentation, so the tests and the fuzzers share it. Not yet called by tools/test.sh (CI):
# the instrumented build takes about 40 minutes on a 2-core machine.
#
#   bash tools/sanitize.sh            build, ctest (all but the browser tests), then each fuzzer
#   RGBDS_FUZZ_SECONDS=600 bash tools/sanitize.sh    longer fuzzing (default 60 s per target)
#
# A fuzzer's crash input is kept in build-asan/fuzz/<target>/crash-*; turn it into a regression
# test (see README "Failure behaviour").
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build_dir=${RGBDS_ASAN_BUILD_DIR:-$root/build-asan}
jobs=${RGBDS_JOBS:-$(nproc)}
fuzz_seconds=${RGBDS_FUZZ_SECONDS:-60}
start=$(date +%s)

flags="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fsanitize=fuzzer-no-link"
flags="$flags -fno-omit-frame-pointer -O1 -g"
cmake -S "$root" -B "$build_dir" -DCMAKE_BUILD_TYPE= \
  -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
  -DCMAKE_CXX_FLAGS="$flags" -DCMAKE_C_FLAGS="$flags" \
  -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" \
  -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=address,undefined" \
  -DRGBDS_BUILD_BENCHMARKS=OFF -DRGBDS_WITH_CUDA=OFF -DRGBDS_BUILD_FUZZERS=ON
cmake --build "$build_dir" -j "$jobs"

export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:detect_stack_use_after_return=1:strict_init_order=1:check_initialization_order=1 ${ASAN_OPTIONS:-}"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1 ${UBSAN_OPTIONS:-}"
export LSAN_OPTIONS="suppressions=$root/tools/lsan.supp ${LSAN_OPTIONS:-}"
# The browser tests run Chromium, which is not instrumented; everything else runs here.
ctest --test-dir "$build_dir" --output-on-failure -j "$jobs" -LE browser
tested=$(date +%s)

bash "$root/tools/fuzz.sh" "$build_dir" "$fuzz_seconds"
echo "sanitize: the test suite passed under ASan + UBSan ($((tested - start)) s with the build)," \
  "the fuzzers ran ${fuzz_seconds} s each without a finding ($(($(date +%s) - tested)) s)"
