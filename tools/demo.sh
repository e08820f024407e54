#!/usr/bin/env bash
# The README's first command: install, build, generate the synthetic sequence and run the main job
# on it, printing its metrics.
#
# Until the SLAM system lands, the "main job" is honest about what exists: it renders the synthetic
# sequence and evaluates its ground-truth trajectory against itself (ATE is 0 by construction), which
# exercises the generator, the dataset reader, trajectory I/O and the evaluation end to end.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build_dir=${RGBDS_BUILD_DIR:-$root/build}
data_dir=${RGBDS_DEMO_DATA:-$root/data/synthetic}
run_dir=${RGBDS_DEMO_RUN:-$root/out/synthetic_groundtruth}

bash "$root/tools/install_deps.sh"
bash "$root/tools/build.sh"

"$build_dir/rgbds_slam" synth --out "$data_dir" "$@"
"$build_dir/rgbds_slam" info --dataset "$data_dir" --config "$data_dir/settings.yaml"
mkdir -p "$run_dir"
cp "$data_dir/groundtruth.txt" "$run_dir/trajectory.txt"
"$build_dir/rgbds_slam" eval --run "$run_dir" --dataset "$data_dir" --config "$data_dir/settings.yaml"
