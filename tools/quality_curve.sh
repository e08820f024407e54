#!/usr/bin/env bash
# Quality against mapping time (issue 23, item 6): maps each sequence at its ground-truth poses
# with `rgbds_mapping_curve` (keyframes and per-keyframe iterations from the settings, then
# refinement over all keyframes), evaluates PSNR / SSIM / depth L1 on the every-5 frames at each
# checkpoint of mapping wall time, and plots PSNR against time into an SVG.
#
#   bash tools/quality_curve.sh [--out DIR] [--seconds 30,60,120,300,600] [--threads N]
#                               [--only synthetic|tum|wide]
#
# Sequences: the embedded synthetic one (data/synthetic, the main job's settings), TUM fr1/rpy
# (../shared/data/tum_fr1_rpy_250 with config/tum/fr1.yaml; skipped when absent) and the synthetic
# room at 1200x680 (rendered once into data/synthetic_1200x680). Each curve takes its longest
# checkpoint of mapping time plus the evaluations; run it on an otherwise idle machine, since the
# checkpoints are wall time. Writes DIR/<name>.txt (the tables) and DIR/quality_curve.svg
# (default DIR: out/quality_curve).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build_dir=${RGBDS_BUILD_DIR:-$root/build}
out=$root/out/quality_curve
seconds=30,60,120,300,600
threads=0
only=""
while [ $# -gt 0 ]; do
  case "$1" in
    --out) out=$2; shift 2 ;;
    --seconds) seconds=$2; shift 2 ;;
    --threads) threads=$2; shift 2 ;;
    --only) only=$2; shift 2 ;;
    -h|--help) sed -n '2,15p' "$0"; exit 0 ;;
    *) echo "quality_curve.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
curve=$build_dir/bench/rgbds_mapping_curve
slam=$build_dir/rgbds_slam
for binary in "$curve" "$slam"; do
  if [ ! -x "$binary" ]; then
    echo "quality_curve.sh: $binary is missing; build first (bash tools/build.sh)" >&2
    exit 1
  fi
done
mkdir -p "$out"

# A synthetic folder is reused when it holds all its frames (synth writes settings.yaml last).
render_synthetic() {  # folder width height
  if [ ! -s "$1/settings.yaml" ] || [ "$(ls "$1/rgb" 2>/dev/null | wc -l)" -lt 300 ]; then
    "$slam" synth --out "$1" --width "$2" --height "$3"
  fi
}

run_curve() {  # name dataset config
  echo "quality_curve.sh: $1 ($2, $3), checkpoints $seconds s" >&2
  "$curve" --dataset "$2" --config "$3" --checkpoints "$seconds" --threads "$threads" \
    > "$out/$1.txt.partial"
  mv "$out/$1.txt.partial" "$out/$1.txt"
  cat "$out/$1.txt"
}

wanted() { [ -z "$only" ] || [ "$only" = "$1" ]; }

if wanted synthetic; then
  render_synthetic "$root/data/synthetic" 640 480
  run_curve synthetic "$root/data/synthetic" "$root/data/synthetic/settings.yaml"
fi
tum=$root/../shared/data/tum_fr1_rpy_250
if wanted tum; then
  if [ -d "$tum" ]; then
    run_curve tum_fr1_rpy "$tum" "$root/config/tum/fr1.yaml"
  else
    echo "quality_curve.sh: $tum is absent; no TUM curve" >&2
  fi
fi
if wanted wide; then
  render_synthetic "$root/data/synthetic_1200x680" 1200 680
  run_curve synthetic_1200x680 "$root/data/synthetic_1200x680" \
    "$root/data/synthetic_1200x680/settings.yaml"
fi

python3 "$root/tools/plot_quality_curve.py" --out "$out/quality_curve.svg" "$out"/*.txt
echo "quality_curve.sh: wrote $out/quality_curve.svg"
