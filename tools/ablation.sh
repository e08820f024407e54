#!/usr/bin/env bash
# The mapping ablation of the README (issue 23, item 5): each row maps the first FRAMES frames of
# a sequence at ground-truth poses with one setting changed, for the same number of iterations
# (the keyframes' own, then FINAL refinement steps), and evaluates the every-5 frames; the
# mapping seconds are printed beside the quality, so rows compare per iteration and per second.
#
#   bash tools/ablation.sh [--dataset DIR] [--config FILE] [--frames 50] [--final 500]
#                          [--out DIR] [--rows REGEX]
#
# Defaults: data/synthetic with its own settings (the main job's). Writes DIR/ablation.md (a
# Markdown table) and DIR/<row>.txt (each rgbds_mapping_curve output); default DIR
# out/ablation. --rows runs only the rows whose name matches the (grep -E) pattern, e.g.
# --rows 'default|_lr_' for the learning-rate rows. Run it on an otherwise idle machine: the seconds are wall time.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build_dir=${RGBDS_BUILD_DIR:-$root/build}
dataset=$root/data/synthetic
config=""
frames=50
final=500
out=$root/out/ablation
row_pattern=""
while [ $# -gt 0 ]; do
  case "$1" in
    --dataset) dataset=$2; shift 2 ;;
    --config) config=$2; shift 2 ;;
    --frames) frames=$2; shift 2 ;;
    --final) final=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --rows) row_pattern=$2; shift 2 ;;
    -h|--help) sed -n '2,14p' "$0"; exit 0 ;;
    *) echo "ablation.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
config=${config:-$dataset/settings.yaml}
curve=$build_dir/bench/rgbds_mapping_curve
[ -x "$curve" ] || { echo "ablation.sh: $curve is missing; build first (bash tools/build.sh)" >&2; exit 1; }
[ -s "$config" ] || { echo "ablation.sh: settings file $config is missing" >&2; exit 1; }
mkdir -p "$out"

# Settings $1 = the base settings with key $2 set to $3 (every earlier value of it removed).
with_key() {
  grep -v "^$2:" "$config" >"$1"
  echo "$2: $3" >>"$1"
}

# name | description | key | value | extra flags of rgbds_mapping_curve
rows=(
  "default|the settings as they are|||"
  "no_depth|without the depth loss|||--no-depth"
  "no_semantic|without the semantic loss|||--no-semantic"
  "depth_weight_0.3|Gaussian.depthWeight 0.3|Gaussian.depthWeight|0.3|"
  "lambda_rgb_0|RGB loss L1 only (Gaussian.lambdaRgb 0)|Gaussian.lambdaRgb|0.0|"
  "sh_degree_1|Gaussian.shDegree 1|Gaussian.shDegree|1|"
  "no_pyramid|pyramid off (every iteration at full resolution)|||--no-pyramid"
  "seed_stride_2_plain|plain stride-2 seeding (no detail, flat or colour-error seeds)|Gaussian.seedDetailStride|0|"
  "position_lr_x4|Gaussian.positionLr 6.4e-4 (x4)|Gaussian.positionLr|6.4e-4|"
  "position_lr_x0.25|Gaussian.positionLr 4e-5 (x1/4)|Gaussian.positionLr|4e-5|"
  "colour_lr_x2|Gaussian.colourLr 5e-3 (x2)|Gaussian.colourLr|5e-3|"
  "colour_lr_x4|Gaussian.colourLr 1e-2 (x4)|Gaussian.colourLr|1e-2|"
  "opacity_lr_x0.5|Gaussian.opacityLr 2.5e-2 (x1/2)|Gaussian.opacityLr|2.5e-2|"
  "opacity_lr_x2|Gaussian.opacityLr 0.1 (x2)|Gaussian.opacityLr|0.1|"
  "radius_lr_x2|Gaussian.radiusLr 1e-2 (x2)|Gaussian.radiusLr|1e-2|"
  "radius_lr_x0.5|Gaussian.radiusLr 2.5e-3 (x1/2)|Gaussian.radiusLr|2.5e-3|"
  "semantic_lr_x4|Gaussian.semanticLr 1e-2 (x4)|Gaussian.semanticLr|1e-2|"
)
{
  echo "| row | PSNR dB | SSIM | depth L1 cm | mIoU | iterations | Gaussians | mapping s |"
  echo "| --- | --- | --- | --- | --- | --- | --- | --- |"
} >"$out/ablation.md"
for row in "${rows[@]}"; do
  IFS='|' read -r name description key value flags <<<"$row"
  if [ -n "$row_pattern" ] && ! grep -qE "$row_pattern" <<<"$name"; then continue; fi
  settings=$config
  if [ -n "$key" ]; then
    settings=$out/$name.yaml
    with_key "$settings" "$key" "$value"
    if [ "$name" = seed_stride_2_plain ]; then
      grep -v -E '^Gaussian\.(seedFlatContrast|seedColourError):' "$settings" >"$settings.tmp"
      mv "$settings.tmp" "$settings"
    fi
  fi
  echo "ablation.sh: $name ($description)" >&2
  # shellcheck disable=SC2086
  "$curve" --dataset "$dataset" --config "$settings" --frames "$frames" --final-iterations "$final" \
    $flags >"$out/$name.txt"
  awk -v name="$description" '$1 ~ /^[0-9.]+$/ && NF >= 8 {
      printf "| %s | %.2f | %.4f | %.3f | %s | %d | %d | %.1f |\n", name, $5, $6, $7, $8, $2, $3, $1 }' \
    "$out/$name.txt" >>"$out/ablation.md"
done
cat "$out/ablation.md"
