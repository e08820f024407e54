#!/usr/bin/env bash
# Tracking on a scene unlike the generator's default (issue 24, item 0): noise-free, fx = fy =
# 420 at 640x480 (not W/2), soft low-contrast textures (`synth --textures soft`). With ORB-SLAM's
# weighting of keypoint depths, local BA let the map's scale follow the keypoints' small
# systematic offsets there: ATE 1.73 cm, Sim(3) scale 1.0094 (`track --sequential
# --no-loop-closing`, 2026-12-24). The depth-aware weights (Tracking.depthWeights) hold it.
#
#   soft_scene_test.sh RGBDS_SLAM WORK_DIR
#
# Bounds (the issue's targets): ATE RMSE <= 1.0 cm and |Sim(3) scale - 1| <= 1 %, sequential with
# and without loop closing (measured 0.27 and 0.40 cm, scales 1.0025 and 1.0035). The control run
# with Tracking.depthWeights false must still drift beyond 1 cm, so that the scene keeps testing
# what it was made for.
set -euo pipefail
slam=$1
work=$2
fail() { echo "soft_scene_test: FAIL: $*" >&2; exit 1; }
# shellcheck source=numbers.sh
source "$(dirname "$0")/numbers.sh"
rm -rf "$work"
mkdir -p "$work"
"$slam" synth --out "$work/scene" --fx 420 --textures soft >"$work/synth.log" 2>&1 ||
  { tail -5 "$work/synth.log" >&2; fail "synth exited non-zero"; }

# metric FILE KEY: a number from metrics.json's trajectory block, or a failure.
metric() {
  local value
  value=$(grep -A40 '"trajectory"' "$1" | grep "\"$2\"" | head -1 | sed 's/.*"'"$2"'": *\([^,}]*\).*/\1/')
  [[ "$value" =~ ^-?[0-9]+(\.[0-9]+)?([eE][-+]?[0-9]+)?$ ]] ||
    fail "$2 in $1 is '$value', not a number"
  echo "$value"
}

# track NAME EXTRA_KEY_LINE TRACK_OPTIONS...: runs track with Sim(3) alignment; prints "ATE SCALE".
track() {
  local name=$1 extra=$2
  shift 2
  local config=$work/$name.yaml
  grep -v -E '^(Eval\.alignment|Tracking\.depthWeights):' "$work/scene/settings.yaml" >"$config"
  echo "Eval.alignment: sim3" >>"$config"
  [ -n "$extra" ] && echo "$extra" >>"$config"
  "$slam" track --config "$config" --dataset "$work/scene" --out "$work/$name" "$@" \
    >"$work/$name.log" 2>&1 || { tail -5 "$work/$name.log" >&2; fail "$name: track exited non-zero"; }
  grep -q ', 300 tracked, 0 not tracked' "$work/$name.log" ||
    fail "$name: not every frame was tracked: $(grep -E '^track: [0-9]+ frames' "$work/$name.log")"
  local metrics=$work/$name/metrics.json
  [ -s "$metrics" ] || fail "$name: $metrics is missing"
  echo "$(metric "$metrics" rmse) $(metric "$metrics" alignment_scale)"
}

check() {
  local name=$1 ate=$2 scale=$3
  echo "soft_scene_test: $name: ATE RMSE $ate cm, Sim(3) scale $scale"
  number_satisfies "$ate" 'x <= 1.0' || fail "$name: ATE $ate cm is above 1.0 cm"
  number_satisfies "$scale" 'x >= 0.99 && x <= 1.01' ||
    fail "$name: Sim(3) scale $scale is more than 1 % from 1"
}

read -r ate scale < <(track no_loop_closing "" --sequential --no-loop-closing)
check "sequential, no loop closing" "$ate" "$scale"
read -r ate scale < <(track loop_closing "" --sequential)
check "sequential, loop closing" "$ate" "$scale"
read -r ate scale < <(track control "Tracking.depthWeights: false" --sequential --no-loop-closing)
echo "soft_scene_test: control (ORB-SLAM weighting): ATE RMSE $ate cm, Sim(3) scale $scale"
number_satisfies "$ate" 'x > 1.0' ||
  fail "the control run without depth-aware weights no longer drifts (ATE $ate cm <= 1.0): the scene does not test the drift any more"
echo "soft_scene_test: PASS"
