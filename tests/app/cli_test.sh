#!/usr/bin/env bash
# Usage: cli_test.sh RGBDS_SLAM_BINARY WORK_DIR
set -uo pipefail
binary=$1
work=$2
rm -rf "$work"
mkdir -p "$work"
failures=0

fail() {
  echo "FAIL: $*" >&2
  failures=$((failures + 1))
}

# expect_error DESCRIPTION PATTERN COMMAND...: the command must exit non-zero with one
# "rgbds_slam: error:" line on stderr that matches PATTERN.
expect_error() {
  local description=$1 pattern=$2
  shift 2
  local stderr_file=$work/stderr.txt
  if "$@" >/dev/null 2>"$stderr_file"; then
    fail "$description: exited 0"
    return
  fi
  if ! grep -q "^rgbds_slam: error: .*$pattern" "$stderr_file"; then
    fail "$description: message does not match '$pattern':"
    cat "$stderr_file" >&2
  fi
}

data=$work/synth
"$binary" synth --out "$data" --frames 12 --width 160 --height 120 --seed 3 >"$work/synth.txt" ||
  fail "synth exited non-zero"
grep -q "wrote 12 frames of 160x120" "$work/synth.txt" || fail "synth summary missing"
for file in settings.yaml groundtruth.txt traj_w_c.txt semantic_palette.txt rgb/rgb_11.png \
  depth/depth_11.png semantic_class/semantic_class_11.png; do
  [ -f "$data/$file" ] || fail "synth did not write $file"
done

"$binary" info --dataset "$data" --config "$data/settings.yaml" >"$work/info.txt" || fail "info exited non-zero"
grep -q "layout       replica-semantic-nerf" "$work/info.txt" || fail "info: wrong layout"
grep -q "frames       12" "$work/info.txt" || fail "info: wrong frame count"
grep -q "ground truth 12 of 12 frames" "$work/info.txt" || fail "info: ground truth missing"
grep -q "semantics    yes" "$work/info.txt" || fail "info: semantics missing"

run=$work/run
mkdir -p "$run"
cp "$data/groundtruth.txt" "$run/trajectory.txt"
"$binary" eval --run "$run" --dataset "$data" >"$work/eval.txt" || fail "eval exited non-zero"
[ -f "$run/metrics.json" ] || fail "eval did not write metrics.json"
grep -q '"associated_poses": 12' "$run/metrics.json" || fail "eval: not all poses associated"
grep -Eq '"rmse": [0-9.e-]+' "$run/metrics.json" || fail "eval: no rmse"
rmse=$(grep -A8 '"ate_cm"' "$run/metrics.json" | grep '"rmse"' | sed 's/.*: \([0-9.e-]*\).*/\1/')
awk -v value="$rmse" 'BEGIN { exit !(value < 1e-6) }' || fail "eval: ATE of ground truth vs itself is $rmse cm"

# Bad input: one clear line and a non-zero exit, nothing written over.
expect_error "missing dataset" "does-not-exist" "$binary" info --dataset "$work/does-not-exist"
expect_error "missing config" "missing.yaml" "$binary" info --dataset "$data" --config "$work/missing.yaml"
printf '%%YAML:1.0\nCamera1.fx: -1.0\n' >"$work/bad.yaml"
expect_error "bad config" "bad.yaml" "$binary" info --dataset "$data" --config "$work/bad.yaml"
expect_error "unknown layout" "kitti" "$binary" info --dataset "$data" --layout kitti
mkdir -p "$work/empty_run"
expect_error "run without trajectory" "trajectory.txt" "$binary" eval --run "$work/empty_run" --dataset "$data"
expect_error "bad protocol" "every-0" "$binary" eval --run "$run" --dataset "$data" --protocol every-0
expect_error "bad alignment" "affine" "$binary" eval --run "$run" --dataset "$data" --alignment affine
"$binary" eval --run "$run" --dataset "$data" --alignment sim3 >"$work/eval_sim3.txt" || fail "eval --alignment sim3 exited non-zero"
grep -q '"alignment": "sim3"' "$run/metrics.json" || fail "eval: sim3 alignment not recorded"
expect_error "synth with zero width" "width" "$binary" synth --out "$work/synth_bad" --width 0
mkdir -p "$work/unrelated"
echo "keep me" >"$work/unrelated/notes.txt"
expect_error "synth into an unrelated folder" "unrelated" "$binary" synth --out "$work/unrelated" --frames 2 --width 64 --height 48
grep -q "keep me" "$work/unrelated/notes.txt" || fail "synth overwrote an unrelated file"
if "$binary" >/dev/null 2>&1; then fail "no subcommand exited 0"; fi

if [ "$failures" -ne 0 ]; then
  echo "$failures CLI check(s) failed" >&2
  exit 1
fi
echo "all CLI checks passed"
