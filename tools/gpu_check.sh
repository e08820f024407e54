#!/usr/bin/env bash
# The CUDA back-end's checks on a machine with an NVIDIA GPU, in one short run (well under 10
# minutes on a 16-core machine with an H100): builds with CUDA for this GPU, runs the GPU tests
# (CUDA against the CPU back-end: forward, gradients, losses, Adam, the device-resident trainer),
# the benchmark (forward + backward at 1200x680 with 300k Gaussians, against the CPU), `map` on a
# 1200x680 synthetic sequence on the GPU (mapping frames per second), and `map` and `run` on a
# small sequence on both back-ends (PSNR within 0.2 dB). Logs and figures go to OUTDIR;
# OUTDIR/summary.txt lists every figure and PASS/FAIL.
#
#   tools/gpu_check.sh OUTDIR          (RGBDS_GPU_BUILD_DIR: build folder, default build-gpu;
#                                       RGBDS_CUDA_ARCH: architectures, default native)
#   tools/gpu_check.sh --bundle DIR OUTDIR
#       uses the binaries and libraries of tools/gpu_bundle.sh instead of building (for a GPU
#       machine without the Debian packages); the map and run checks are then skipped.
set -uo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bundle=""
if [[ "${1:-}" == --bundle ]]; then
  bundle=$(cd "${2:?usage: tools/gpu_check.sh --bundle DIR OUTDIR}" && pwd)
  shift 2
fi
out=${1:?usage: tools/gpu_check.sh [--bundle DIR] OUTDIR}
mkdir -p "$out"
out=$(cd "$out" && pwd)
build=${RGBDS_GPU_BUILD_DIR:-$root/build-gpu}
arch=${RGBDS_CUDA_ARCH:-native}
jobs=${RGBDS_JOBS:-$(nproc)}
summary=$out/summary.txt
: >"$summary"
failures=0
note() { echo "$*" | tee -a "$summary"; }
check() {  # check NAME COMMAND...: runs it with its output in OUTDIR/NAME.log
  local name=$1
  shift
  local start=$SECONDS
  if "$@" >"$out/$name.log" 2>&1; then
    note "PASS $name ($((SECONDS - start)) s)"
  else
    note "FAIL $name ($((SECONDS - start)) s, exit $?; see $name.log)"
    failures=$((failures + 1))
  fi
}

note "gpu_check $(date -u +%FT%TZ) on $(hostname)"
if command -v nvidia-smi >/dev/null; then
  nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader | sed 's/^/gpu: /' |
    tee -a "$summary"
else
  note "gpu: nvidia-smi not found"
fi

if [[ -n "$bundle" ]]; then
  note "bundle: $(head -n 1 "$bundle/README.txt")"
  export LD_LIBRARY_PATH=$bundle/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}
  tests=$bundle/bin/rgbds_gaussian_cuda_tests
  benchmark=$bundle/bin/rgbds_cuda_benchmark
else
  check build bash -c "cmake -S '$root' -B '$build' -DCMAKE_BUILD_TYPE=Release \
    -DRGBDS_WITH_CUDA=ON -DCMAKE_CUDA_ARCHITECTURES='$arch' && cmake --build '$build' -j $jobs \
    --target rgbds_slam rgbds_gaussian_cuda_tests rgbds_cuda_benchmark"
  if [[ ! -x "$build/rgbds_slam" ]]; then
    note "the build failed: nothing else can run"
    exit 1
  fi
  "$build/rgbds_slam" devices | sed 's/^/devices: /' | tee -a "$summary"
  tests=$build/tests/gaussian/rgbds_gaussian_cuda_tests
  benchmark=$build/bench/rgbds_cuda_benchmark
fi

# shellcheck source=gtest_run.sh
source "$root/tools/gtest_run.sh"
# gtest_run fails a binary whose tests all skipped (no usable GPU): that is not a PASS.
check gpu_tests gtest_run "$tests" '*' --gtest_output="xml:$out/gpu_tests.xml"
grep -E '^\[  (PASSED|FAILED)  \]|^\[==========\]|^\[  SKIPPED \] [0-9]+ test|CUDA trainer|CUDA fit' \
  "$out/gpu_tests.log" | sort -u |
  sed 's/^/gpu_tests: /' | tee -a "$summary"

check benchmark "$benchmark" --json "$out/benchmark.json"
sed 's/^/benchmark: /' "$out/benchmark.log" | tee -a "$summary"

if [[ -n "$bundle" ]]; then
  note "SKIP map and run checks: the bundle has no rgbds_slam (build from source for them)"
  note "gpu_check: $failures failure(s)"
  exit $((failures > 0 ? 1 : 0))
fi

# Mapping speed at the paper's resolution, at the default iteration budget.
big=$out/synth_1200
check synth_1200 "$build/rgbds_slam" synth --out "$big" --frames 150 --width 1200 --height 680
# The default budget: without the main job's lighter seeding and refinement that synth writes.
grep -v -E '^Gaussian\.(seed[A-Za-z]*|finalIterations):' "$big/settings.yaml" >"$big/default.yaml"
check map_1200_cuda "$build/rgbds_slam" map --config "$big/default.yaml" --dataset "$big" \
  --out "$out/map_1200_cuda" --poses gt --device cuda
grep -E '^map: ' "$out/map_1200_cuda.log" | sed 's/^/map 1200x680 cuda: /' | tee -a "$summary"

# The same quality on both back-ends (map and run on a small sequence).
small=$out/synth_small
check synth_small "$build/rgbds_slam" synth --out "$small" --frames 120 --width 320 --height 240
for device in cpu cuda; do
  check "map_small_$device" "$build/rgbds_slam" map --config "$small/settings.yaml" \
    --dataset "$small" --out "$out/map_small_$device" --poses gt --device "$device" \
    --final-iterations 300
  check "run_small_$device" "$build/rgbds_slam" run --config "$small/settings.yaml" \
    --dataset "$small" --out "$out/run_small_$device" --device "$device" --sequential
done
psnr() { python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['images']['every-5']['psnr_db'])" \
  "$1" 2>/dev/null || echo n/a; }
for kind in map run; do
  cpu=$(psnr "$out/${kind}_small_cpu/metrics.json")
  cuda=$(psnr "$out/${kind}_small_cuda/metrics.json")
  note "$kind 320x240 PSNR: cpu $cpu dB, cuda $cuda dB"
  if ! python3 -c "import sys; sys.exit(0 if abs(float('$cpu') - float('$cuda')) <= 0.2 else 1)" \
    2>/dev/null; then
    note "FAIL $kind quality: the back-ends differ by more than 0.2 dB (or a run failed)"
    failures=$((failures + 1))
  fi
done
rm -rf "$big" "$small"  # the sequences are regenerated in seconds; keep OUTDIR small

note "gpu_check: $failures failure(s)"
exit $((failures > 0 ? 1 : 0))
