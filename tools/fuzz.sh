#!/usr/bin/env bash
# Usage: fuzz.sh BUILD_DIR [SECONDS]
#
# Runs each libFuzzer target of BUILD_DIR (a tools/sanitize.sh build) for SECONDS (default 60)
# from seeds made here: the project's own outputs on a tiny synthetic run (settings, PLY maps,
# trajectories, the map database's files, a vocabulary in both formats) and, when the broken-input
# corpus test ran in BUILD_DIR, its broken files. New inputs accumulate in BUILD_DIR/fuzz/<target>/
# corpus (kept between runs); a crash, an uncaught exception, a sanitizer report, a timeout or an
# out-of-memory stops the script with the input's path (BUILD_DIR/fuzz/<target>/crash-*, ...):
# once fixed, copy the input into tests/fuzz/regressions/<target>/, replayed here before fuzzing.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build_dir=$(cd "$1" && pwd)
seconds=${2:-60}
work=$build_dir/fuzz
binary=$build_dir/rgbds_slam
mkdir -p "$work"

# Seeds: a tiny run made by this build's own binary.
seeds=$work/seeds
rm -rf "$seeds"
mkdir -p "$seeds"/{settings,ply,trajectory,map_database,vocabulary}
# 640x480: tracking needs the full resolution's features for the map database to hold keyframes.
"$binary" synth --out "$work/synth" --frames 6 --threads 1 >/dev/null 2>&1
sed -i -E '/^Gaussian\.(seedStride|seedDetailStride|maxGaussians):/d' "$work/synth/settings.yaml"
printf 'Gaussian.seedStride: 8\nGaussian.seedDetailStride: 0\nGaussian.maxGaussians: 3000\n' >>"$work/synth/settings.yaml"
"$binary" run --config "$work/synth/settings.yaml" --dataset "$work/synth" --out "$work/run" \
  --iterations-per-keyframe 2 --final-iterations 2 --final-ba 2 --threads 1 --device cpu \
  --render-every 100 --no-eval >"$work/seed_run.log" 2>&1
cp "$work/synth/settings.yaml" "$seeds/settings/synthetic.yaml"
find "$root/config" -name '*.yaml' -exec cp {} "$seeds/settings/" \;
cp "$work/run/gaussians.ply" "$seeds/ply/gaussians.ply"
cp "$work/run/points.ply" "$seeds/ply/points.ply" 2>/dev/null || true
printf 'ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nproperty float f_dc_0\nproperty float f_dc_1\nproperty float f_dc_2\nproperty float opacity\nproperty float scale_0\nproperty float scale_1\nproperty float scale_2\nend_header\n0 0 1 0.1 0.2 0.3 0 -3 -3 -3\n' \
  >"$seeds/ply/ascii.ply"
cp "$work/run/trajectory.txt" "$seeds/trajectory/trajectory.txt"
cp "$work/synth/traj_w_c.txt" "$seeds/trajectory/traj_w_c.txt"
cp "$work/synth/groundtruth.txt" "$seeds/trajectory/groundtruth.txt"
# map_database: a selector byte (0 manifest.json, 1 sparse.bin, 2 gaussians.bin), then the file;
# for the binary files their payload only (the target wraps it in a valid header and trailer).
payload() { tail -c +17 "$1" | head -c -16; }
{ printf '\x00'; cat "$work/run/map/manifest.json"; } >"$seeds/map_database/manifest"
if [ -f "$work/run/map/sparse.bin" ]; then
  { printf '\x01'; payload "$work/run/map/sparse.bin"; } >"$seeds/map_database/sparse"
fi
{ printf '\x02'; payload "$work/run/map/gaussians.bin"; } >"$seeds/map_database/gaussians"
"$binary" vocab train --images "$work/synth/rgb" --out "$seeds/vocabulary/small.rgbvoc" \
  --branching 2 --depth 2 --features 100 --threads 1 >/dev/null 2>&1
# ORB-SLAM's text format: k = 2, L = 1, L1 scoring, TF-IDF weighting, two leaves.
zeros=$(printf '0 %.0s' $(seq 1 32))
ones=$(printf '255 %.0s' $(seq 1 32))
printf '2 1 0 0\n0 1 %s1.0\n0 1 %s1.0\n' "$zeros" "$ones" >"$seeds/vocabulary/text.txt"
# The broken-input corpus, when its test ran in this build.
cases=$build_dir/tests/app/broken_inputs_work/cases
if [ -d "$cases" ]; then
  find "$cases" -name '*.yaml' -exec cp --backup=numbered {} "$seeds/settings/" \;
  find "$cases" -name '*.ply' -exec cp --backup=numbered {} "$seeds/ply/" \;
  find "$cases" \( -name 'traj*.txt' -o -name 'groundtruth*.txt' -o -name 'keyframes*.txt' \) \
    -exec cp --backup=numbered {} "$seeds/trajectory/" \;
  find "$cases" \( -name '*.rgbvoc' -o -name '*voc*.txt' \) -exec cp --backup=numbered {} "$seeds/vocabulary/" \;
  find "$cases" -name 'manifest.json' | while read -r manifest; do
    { printf '\x00'; cat "$manifest"; } >"$seeds/map_database/manifest_$(echo "$manifest" | md5sum | cut -c1-8)"
  done
fi

# One target's run: its earlier findings first (tests/fuzz/regressions/<target>/ holds each one's
# input), then SECONDS of fuzzing. Its report goes to $out/summary.txt, its failure to stderr.
fuzz_target() {
  local target=$1 out=$work/$1
  mkdir -p "$out/corpus"
  rm -f "$out"/crash-* "$out"/timeout-* "$out"/oom-* "$out"/leak-* "$out/summary.txt"
  local regressions=$root/tests/fuzz/regressions/$target
  if [ -d "$regressions" ] && [ -n "$(ls "$regressions")" ]; then
    if ! "$build_dir/tests/fuzz/rgbds_fuzz_$target" "$regressions"/* >"$out/regressions.txt" 2>&1; then
      tail -n 40 "$out/regressions.txt" >&2
      echo "fuzz: rgbds_fuzz_$target fails on an earlier finding in $regressions" >&2
      return 1
    fi
  fi
  if ! "$build_dir/tests/fuzz/rgbds_fuzz_$target" -max_total_time="$seconds" -max_len=65536 \
    -timeout=20 -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix="$out/" \
    "$out/corpus" "$seeds/$target" >"$out/log.txt" 2>&1; then
    tail -n 60 "$out/log.txt" >&2
    echo "fuzz: rgbds_fuzz_$target found a failing input: $(ls "$out"/crash-* "$out"/timeout-* "$out"/oom-* "$out"/leak-* 2>/dev/null | head -n 1)" >&2
    return 1
  fi
  echo "fuzz: rgbds_fuzz_$target, $seconds s from $(ls "$seeds/$target" | wc -l) seeds:" \
    "$(grep -aE '^stat::number_of_executed_units|^stat::peak_rss_mb' "$out/log.txt" | tr '\n' ' ')" \
    >"$out/summary.txt"
}

# The targets side by side, RGBDS_JOBS (default: the cores) at a time: each fuzzer uses one core.
targets=(settings ply trajectory map_database vocabulary)
jobs=${RGBDS_JOBS:-$(nproc)}
echo "fuzz: ${#targets[@]} targets, $seconds s each, $jobs at a time"
running=0
failed=0
for target in "${targets[@]}"; do
  if [ "$running" -ge "$jobs" ]; then
    wait -n || failed=1
    running=$((running - 1))
  fi
  fuzz_target "$target" &
  running=$((running + 1))
done
while [ "$running" -gt 0 ]; do
  wait -n || failed=1
  running=$((running - 1))
done
for target in "${targets[@]}"; do cat "$work/$target/summary.txt" 2>/dev/null || true; done
exit "$failed"
