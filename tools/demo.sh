#!/usr/bin/env bash
# The README's first command: install, build, generate the synthetic sequence and run the main job
# on it — the full system (`rgbds_slam run`: Tracking, LocalMapping, LoopClosing and
# GaussianMapping) — printing its metrics (ATE/RPE, PSNR, SSIM, depth L1, mIoU per protocol,
# tracking and mapping speed). The run folder (out/synthetic by default) also holds the maps,
# renders, timing, run.log and report.html. Extra arguments go to `run`, e.g. --sequential.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build_dir=${RGBDS_BUILD_DIR:-$root/build}
data_dir=${RGBDS_DEMO_DATA:-$root/data/synthetic}
run_dir=${RGBDS_DEMO_RUN:-$root/out/synthetic}

bash "$root/tools/install_deps.sh"
bash "$root/tools/build.sh"

# The sequence is rendered once (about a minute); a complete folder from an earlier call is reused
# when its settings carry the main job's Gaussian budget (written by this version of synth).
if [ ! -s "$data_dir/settings.yaml" ] || ! grep -q '^Gaussian.keyframeRotation' "$data_dir/settings.yaml" ||
  [ "$(ls "$data_dir/rgb" 2>/dev/null | wc -l)" -lt 300 ]; then
  "$build_dir/rgbds_slam" synth --out "$data_dir"
fi
"$build_dir/rgbds_slam" info --dataset "$data_dir" --config "$data_dir/settings.yaml"
"$build_dir/rgbds_slam" run --config "$data_dir/settings.yaml" --dataset "$data_dir" \
  --out "$run_dir" "$@"
echo "demo: report at $run_dir/report.html; see the map in the browser: $build_dir/rgbds_slam view $run_dir"
