#!/usr/bin/env bash
# Rebuilds data/vocabulary/synthetic_k10_l4.rgbvoc, the vocabulary embedded as DefaultVocabulary():
# synthetic sequences of seeds 2, 3 and 4, plus seed 2 again with --noise, FRAMES frames each
# (default 100), their rgb images only, k = 10, L = 4. Seed 1 is left out on purpose: it is the
# sequence the tests and benchmarks measure on.
#   tools/train_default_vocabulary.sh [FRAMES]
# The binary comes from ${RGBDS_BUILD_DIR:-build}; rebuild the library afterwards to embed the
# new file (CMake re-runs on its own when the file changes).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
binary=${RGBDS_BUILD_DIR:-$root/build}/rgbds_slam
frames=${1:-100}
out=$root/data/vocabulary/synthetic_k10_l4.rgbvoc
[ -x "$binary" ] || { echo "no $binary: build the project first (tools/build.sh)" >&2; exit 1; }

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for sequence in "2" "3" "4" "2 --noise"; do
  read -r seed noise <<<"$sequence"
  folder=$work/seed$seed${noise:+_noise}
  "$binary" synth --out "$folder" --seed "$seed" --frames "$frames" ${noise:+"$noise"} >/dev/null
  find "$folder/rgb" -name '*.png' | sort >>"$work/images.txt"
done
"$binary" vocab train --images "$work/images.txt" --out "$out" --branching 10 --depth 4 --seed 1
"$binary" vocab info "$out"
