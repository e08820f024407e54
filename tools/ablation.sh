#!/usr/bin/env bash
# The mapping ablation of docs/benchmarks.md (issue 23, item 5): each row maps the first FRAMES
# frames of a sequence at ground-truth poses with one setting changed, for the same number of
# iterations (the keyframes' own, then FINAL refinement steps), and evaluates the every-5 frames; the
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

# Settings $1 = the base settings with keys $2 (comma-separated) set to the values $3 (as many,
# comma-separated), every earlier value of them removed.
with_key() {
  local keys values k
  IFS=',' read -r -a keys <<<"$2"
  IFS=',' read -r -a values <<<"$3"
  cp "$config" "$1"
  for k in "${!keys[@]}"; do
    grep -v "^${keys[$k]}:" "$1" >"$1.tmp" || true
    echo "${keys[$k]}: ${values[$k]}" >>"$1.tmp"
    mv "$1.tmp" "$1"
  done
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
  "lr_3dgs|3DGS's rates: radiusLr 5e-3, colourLr 2.5e-3 (the defaults before)|Gaussian.radiusLr,Gaussian.colourLr|5e-3,2.5e-3|"
  "lr_3dgs_position_x4|3DGS's rates, positionLr 6.4e-4 (x4)|Gaussian.radiusLr,Gaussian.colourLr,Gaussian.positionLr|5e-3,2.5e-3,6.4e-4|"
  "lr_3dgs_position_x0.25|3DGS's rates, positionLr 4e-5 (x1/4)|Gaussian.radiusLr,Gaussian.colourLr,Gaussian.positionLr|5e-3,2.5e-3,4e-5|"
  "lr_3dgs_colour_x2|3DGS's rates, colourLr 5e-3 (x2)|Gaussian.radiusLr,Gaussian.colourLr|5e-3,5e-3|"
  "lr_3dgs_colour_x4|3DGS's rates, colourLr 1e-2 (x4)|Gaussian.radiusLr,Gaussian.colourLr|5e-3,1e-2|"
  "lr_3dgs_opacity_x0.5|3DGS's rates, opacityLr 2.5e-2 (x1/2)|Gaussian.radiusLr,Gaussian.colourLr,Gaussian.opacityLr|5e-3,2.5e-3,2.5e-2|"
  "lr_3dgs_opacity_x2|3DGS's rates, opacityLr 0.1 (x2)|Gaussian.radiusLr,Gaussian.colourLr,Gaussian.opacityLr|5e-3,2.5e-3,0.1|"
  "lr_3dgs_radius_x0.5|3DGS's rates, radiusLr 2.5e-3 (x1/2)|Gaussian.radiusLr,Gaussian.colourLr|2.5e-3,2.5e-3|"
  "lr_3dgs_radius_x2|3DGS's rates, radiusLr 1e-2 (x2)|Gaussian.radiusLr,Gaussian.colourLr|1e-2,2.5e-3|"
  "lr_3dgs_radius_x4|3DGS's rates, radiusLr 2e-2 (x4)|Gaussian.radiusLr,Gaussian.colourLr|2e-2,2.5e-3|"
  "lr_3dgs_radius_x8|3DGS's rates, radiusLr 4e-2 (x8)|Gaussian.radiusLr,Gaussian.colourLr|4e-2,2.5e-3|"
  "lr_3dgs_semantic_x4|3DGS's rates, semanticLr 1e-2 (x4)|Gaussian.radiusLr,Gaussian.colourLr,Gaussian.semanticLr|5e-3,2.5e-3,1e-2|"
  "position_lr_x2|positionLr 3.2e-4 (x2)|Gaussian.positionLr|3.2e-4|"
  "prune_contribution_0.5|Gaussian.pruneContribution 0.5|Gaussian.pruneContribution|0.5|"
  "prune_contribution_2|Gaussian.pruneContribution 2|Gaussian.pruneContribution|2|"
  "prune_contribution_8|Gaussian.pruneContribution 8|Gaussian.pruneContribution|8|"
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
