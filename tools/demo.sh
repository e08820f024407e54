#!/usr/bin/env bash
# The README's first command: install, build, generate the synthetic sequence and run the main job
# on it, printing its metrics.
#
# Until the full four-thread system lands, the main job is two steps: tracking with local mapping
# (`rgbds_slam track`, its ATE against the ground truth), then Gaussian mapping at the ground-truth
# poses (`rgbds_slam map --poses gt`) on the first RGBDS_DEMO_FRAMES frames (default 100, a few minutes
# on two cores; 0 = the whole 300-frame sequence): it seeds, trains and densifies the RGB, depth
# and semantic Gaussian map, renders every frame and prints the evaluation (PSNR, SSIM, depth L1,
# mIoU per protocol, mapping speed). The trajectory figures are 0 by construction (the poses are
# the ground truth).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build_dir=${RGBDS_BUILD_DIR:-$root/build}
data_dir=${RGBDS_DEMO_DATA:-$root/data/synthetic}
run_dir=${RGBDS_DEMO_RUN:-$root/out/synthetic_map}
track_dir=${RGBDS_DEMO_TRACK:-$root/out/synthetic_track}
frames=${RGBDS_DEMO_FRAMES:-100}

bash "$root/tools/install_deps.sh"
bash "$root/tools/build.sh"

"$build_dir/rgbds_slam" synth --out "$data_dir" "$@"
"$build_dir/rgbds_slam" info --dataset "$data_dir" --config "$data_dir/settings.yaml"
"$build_dir/rgbds_slam" track --config "$data_dir/settings.yaml" --dataset "$data_dir" \
  --out "$track_dir"
"$build_dir/rgbds_slam" map --config "$data_dir/settings.yaml" --dataset "$data_dir" \
  --out "$run_dir" --poses gt --max-frames "$frames"
