#!/usr/bin/env bash
# The README's first command: install, build, generate the synthetic sequence and run the main job
# on it, printing its metrics.
#
# Until the SLAM threads land, the main job is Gaussian mapping at the ground-truth poses
# (`rgbds_slam map --poses gt`) on the first RGBDS_DEMO_FRAMES frames (default 100, a few minutes
# on two cores; 0 = the whole 300-frame sequence): it seeds, trains and densifies the RGB, depth
# and semantic Gaussian map, renders every frame and prints the evaluation (PSNR, SSIM, depth L1,
# mIoU per protocol, mapping speed). The trajectory figures are 0 by construction (the poses are
# the ground truth).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build_dir=${RGBDS_BUILD_DIR:-$root/build}
data_dir=${RGBDS_DEMO_DATA:-$root/data/synthetic}
run_dir=${RGBDS_DEMO_RUN:-$root/out/synthetic_map}
frames=${RGBDS_DEMO_FRAMES:-100}

bash "$root/tools/install_deps.sh"
bash "$root/tools/build.sh"

"$build_dir/rgbds_slam" synth --out "$data_dir" "$@"
"$build_dir/rgbds_slam" info --dataset "$data_dir" --config "$data_dir/settings.yaml"
"$build_dir/rgbds_slam" map --config "$data_dir/settings.yaml" --dataset "$data_dir" \
  --out "$run_dir" --poses gt --max-frames "$frames"
