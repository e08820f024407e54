#!/usr/bin/env bash
# Usage: cli_test.sh RGBDS_SLAM_BINARY WORK_DIR
set -uo pipefail
binary=$1
work=$2
rm -rf "$work"
mkdir -p "$work"
failures=0

# shellcheck source=cli_checks.sh
source "$(dirname "$0")/cli_checks.sh"
# shellcheck source=numbers.sh
source "$(dirname "$0")/numbers.sh"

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
number_satisfies "$rmse" 'x < 1e-6' || fail "eval: ATE of ground truth vs itself is $rmse cm"

# render: a hand-written ascii 3DGS PLY (a red Gaussian 2 m ahead of the first camera of the
# synthetic sequence) rendered at two poses of its trajectory.
first_pose=$(grep -v '^#' "$data/groundtruth.txt" | head -n 1)
read -r _ tx ty tz qx qy qz qw <<<"$first_pose"
centre=$(awk -v tx="$tx" -v ty="$ty" -v tz="$tz" -v qx="$qx" -v qy="$qy" -v qz="$qz" -v qw="$qw" 'BEGIN {
  # third column of the rotation matrix (the camera z axis in the world), times 2 m
  zx = 2 * (qx * qz + qw * qy); zy = 2 * (qy * qz - qw * qx); zz = 1 - 2 * (qx * qx + qy * qy);
  printf "%.6f %.6f %.6f", tx + 2 * zx, ty + 2 * zy, tz + 2 * zz }')
{
  printf 'ply\nformat ascii 1.0\nelement vertex 1\n'
  for p in x y z f_dc_0 f_dc_1 f_dc_2 opacity scale_0 scale_1 scale_2; do printf 'property float %s\n' "$p"; done
  printf 'end_header\n%s 1.7 -1.7 -1.7 4.0 -2.3 -2.3 -2.3\n' "$centre"
} >"$work/one.ply"
"$binary" render --map "$work/one.ply" --poses "$data/groundtruth.txt" --config "$data/settings.yaml" \
  --out "$work/render" --every 6 --depth-exr >/dev/null 2>&1 || fail "render exited non-zero"
for file in rgb_0.png depth_0.png depth_0.exr semantic_0.png rgb_6.png; do
  [ -f "$work/render/$file" ] || fail "render did not write $file"
done
# The Gaussian sits on the optical axis 2 m ahead: the centre pixel's normalised depth is 2 m and
# a corner, far outside its 3-sigma extent, is empty.
centre_depth=$(oiiotool "$work/render/depth_0.exr" --cut 1x1+80+60 --printstats 2>/dev/null | awk '/Stats Avg/ { print $3 }')
corner_depth=$(oiiotool "$work/render/depth_0.exr" --cut 1x1+3+3 --printstats 2>/dev/null | awk '/Stats Avg/ { print $3 }')
number_satisfies "$centre_depth" 'x > 1.999 && x < 2.001' || fail "render: centre depth is '$centre_depth', expected 2 m"
number_satisfies "$corner_depth" 'x == 0' || fail "render: corner depth is '$corner_depth', expected 0"
expect_error "render a missing map" "nothing.ply" "$binary" render --map "$work/nothing.ply" \
  --poses "$data/groundtruth.txt" --config "$data/settings.yaml" --out "$work/render2"

# map: a small synthetic sequence mapped at its ground-truth poses, with few iterations; then the
# same through --poses FILE, and its bad-input cases.
small=$work/small
"$binary" synth --out "$small" --frames 12 --width 80 --height 60 --seed 5 >/dev/null 2>&1 ||
  fail "synth of the small sequence exited non-zero"
# Its 12 frames sweep the whole loop, so the settings' coverage rule (a keyframe every 15 degrees)
# would make every frame a keyframe: off here, keyframes by Gaussian.keyframeEvery alone.
sed -i -E '/^Gaussian\.keyframe(Rotation|Translation):/d' "$small/settings.yaml"
map_run=$work/map_run
"$binary" map --config "$small/settings.yaml" --dataset "$small" --out "$map_run" --poses gt \
  --iterations-per-keyframe 5 --final-iterations 10 --threads 1 --semantic-ply \
  >"$work/map.txt" 2>"$work/map_stderr.txt" ||
  { fail "map exited non-zero"; cat "$work/map_stderr.txt" >&2; }
# Every long phase reports progress; the last line of each says how long it took.
grep -q "^map: frame [0-9]*/[0-9]*  .*done in " "$work/map_stderr.txt" || fail "map: no frame progress"
grep -q "^refine: iteration 10/10  .*done in " "$work/map_stderr.txt" ||
  fail "map: the final refinement printed no progress"
for file in gaussians.ply gaussians_semantic.ply trajectory.txt keyframes.txt timing.json \
  metrics.json renders/rgb_0.png renders/depth_0.png renders/semantic_0.png \
  renders/rgb_11.png; do
  [ -f "$map_run/$file" ] || fail "map did not write $file"
done
[ -e "$map_run/renders/depth_0.exr" ] && fail "map wrote depth_0.exr without --depth-exr"
[ "$(grep -vc '^#' "$map_run/trajectory.txt")" -eq 12 ] || fail "map: trajectory.txt does not hold 12 poses"
# Gaussian.keyframeEvery defaults to 5: frames 0, 5 and 10.
[ "$(grep -vc '^#' "$map_run/keyframes.txt")" -eq 3 ] || fail "map: keyframes.txt does not hold 3 poses"
grep -q '"images": {' "$map_run/metrics.json" || fail "map: metrics.json has no image metrics"
grep -q '"associated_poses": 12' "$map_run/metrics.json" || fail "map: not all poses evaluated"
grep -q '"keyframes_mapped": 3' "$map_run/timing.json" || fail "map: timing.json keyframes"
grep -q '"mapping_iterations": 25' "$map_run/timing.json" || fail "map: timing.json iterations (3 x 5 + 10)"
grep -q '"peak_memory_mb"' "$map_run/timing.json" || fail "map: timing.json has no peak memory"
grep -q "^map: 12 frames mapped, 3 keyframes" "$work/map.txt" || fail "map: summary line missing"
grep -q "bytes per Gaussian" "$work/map.txt" || fail "map: summary has no bytes per Gaussian"
grep -q "PSNR dB" "$work/map.txt" || fail "map: evaluation table missing"

map_file_run=$work/map_file_run
"$binary" map --config "$small/settings.yaml" --dataset "$small" --out "$map_file_run" \
  --poses "$small/groundtruth.txt" --iterations-per-keyframe 2 --final-iterations 0 --threads 1 \
  --no-eval --no-semantic --render-every 4 --max-frames 9 >"$work/map_file.txt" 2>&1 ||
  { fail "map --poses FILE exited non-zero"; cat "$work/map_file.txt" >&2; }
[ "$(grep -vc '^#' "$map_file_run/trajectory.txt")" -eq 9 ] || fail "map --poses FILE: trajectory.txt does not hold 9 poses"
for file in rgb_0.png rgb_4.png rgb_8.png; do
  [ -f "$map_file_run/renders/$file" ] || fail "map --render-every 4 did not write $file"
done
[ -f "$map_file_run/renders/rgb_1.png" ] && fail "map --render-every 4 wrote rgb_1.png"
# Without semantics the map writes no semantic outputs.
[ -e "$map_file_run/gaussians_semantic.ply" ] && fail "map --no-semantic wrote gaussians_semantic.ply"
[ -e "$map_file_run/renders/semantic_0.png" ] && fail "map --no-semantic wrote semantic_0.png"
[ -f "$map_file_run/metrics.json" ] && fail "map --no-eval wrote metrics.json"

expect_error "map with a missing poses file" "no-poses.txt" "$binary" map --config "$small/settings.yaml" \
  --dataset "$small" --out "$work/map_bad" --poses "$work/no-poses.txt"
awk '/^#/ { next } { $1 = $1 + 1000; print }' "$small/groundtruth.txt" >"$work/shifted.txt"
expect_error "map with poses of another sequence" "shifted.txt" "$binary" map --config "$small/settings.yaml" \
  --dataset "$small" --out "$work/map_bad" --poses "$work/shifted.txt"
echo "not a folder" >"$work/map_out_file"
expect_error "map into a regular file" "map_out_file" "$binary" map --config "$small/settings.yaml" \
  --dataset "$small" --out "$work/map_out_file" --poses gt
[ -e "$work/map_bad" ] && fail "map created its output folder before failing"

# track: a short synthetic sequence through the Tracking and LocalMapping threads.
track_data=$work/track_data
"$binary" synth --out "$track_data" --frames 40 --width 320 --height 240 --seed 7 >/dev/null 2>&1 ||
  fail "synth of the tracking sequence exited non-zero"
track_run=$work/track_run
"$binary" track --config "$track_data/settings.yaml" --dataset "$track_data" --out "$track_run" \
  >"$work/track.txt" 2>"$work/track_stderr.txt" ||
  { fail "track exited non-zero"; cat "$work/track_stderr.txt" >&2; }
for file in trajectory.txt keyframes.txt points.ply tracking_stats.csv timing.json metrics.json; do
  [ -f "$track_run/$file" ] || fail "track did not write $file"
done
[ "$(grep -vc '^#' "$track_run/trajectory.txt")" -eq 40 ] || fail "track: trajectory.txt does not hold 40 poses"
[ "$(wc -l <"$track_run/tracking_stats.csv")" -eq 41 ] || fail "track: tracking_stats.csv does not hold 40 frames"
grep -q "^track: 40 frames, 40 tracked" "$work/track.txt" || fail "track: summary line missing or frames lost"
head -n 1 "$track_run/tracking_stats.csv" | grep -q ',dense_points$' ||
  fail "track: tracking_stats.csv has no dense_points column"
awk -F, 'NR > 1 && $13 != 0 { bad = 1 } END { exit bad }' "$track_run/tracking_stats.csv" ||
  fail "track: dense_points non-zero with the dense depth term off"
# The dense depth term on: its point count reaches the statistics once a keyframe exists.
cp "$track_data/settings.yaml" "$work/dense.yaml"
echo "Tracking.denseDepth: true" >>"$work/dense.yaml"
"$binary" track --config "$work/dense.yaml" --dataset "$track_data" --out "$work/track_dense" \
  --max-frames 8 --sequential --no-loop-closing --no-eval >/dev/null 2>&1 || fail "track with denseDepth exited non-zero"
awk -F, 'NR > 2 && $13 < 100 { bad = 1 } NR > 2 { rows++ } END { exit bad || rows != 7 }' \
  "$work/track_dense/tracking_stats.csv" || fail "track: dense_points below 100 with the dense depth term on"
grep -q "ATE (cm)" "$work/track.txt" || fail "track: ATE missing"
grep -q '"tracking_ms"' "$track_run/timing.json" || fail "track: timing.json has no tracking times"
expect_error "track a missing dataset" "does-not-exist" "$binary" track --dataset "$work/does-not-exist" --out "$work/track_bad"
echo "not a folder" >"$work/track_file"
expect_error "track into a file" "track_file" "$binary" track --config "$track_data/settings.yaml" --dataset "$track_data" --out "$work/track_file"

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

# vocab: a small vocabulary from the sequence's rgb images (12 at 160x120), read back by vocab
# info; the same from a list file and with --max-images; bad input.
vocab=$work/vocab.rgbvoc
"$binary" vocab train --images "$data/rgb" --out "$vocab" --branching 4 --depth 3 --features 300 \
  --seed 2 >"$work/vocab_train.txt" 2>"$work/vocab_train_stderr.txt" ||
  { fail "vocab train exited non-zero"; cat "$work/vocab_train_stderr.txt" >&2; }
grep -q "^vocab train: 12 images, [0-9]* descriptors" "$work/vocab_train.txt" || fail "vocab train: image count missing"
grep -q "^vocab train: k=4 L=3, [0-9]* words, [0-9]* nodes, TF-IDF weighting, L1 scoring, trained in" \
  "$work/vocab_train.txt" || fail "vocab train: vocabulary figures missing"
grep -q "^vocab train: wrote .*vocab.rgbvoc ([0-9]* bytes)" "$work/vocab_train.txt" || fail "vocab train: file size missing"
"$binary" vocab info "$vocab" >"$work/vocab_info.txt" || fail "vocab info exited non-zero"
grep -q "^format      binary (RGBDSVOC version 1)" "$work/vocab_info.txt" || fail "vocab info: format"
grep -q "^vocabulary  k=4 L=3, [0-9]* words" "$work/vocab_info.txt" || fail "vocab info: description"
printf '# three frames, relative to this list\nsynth/rgb/rgb_0.png\n\nsynth/rgb/rgb_5.png\nsynth/rgb/rgb_11.png\n' \
  >"$work/vocab_images.txt"
"$binary" vocab train --images "$work/vocab_images.txt" --out "$work/vocab_list.rgbvoc" --branching 4 \
  --depth 2 --features 300 >"$work/vocab_list.txt" 2>&1 || fail "vocab train --images LIST exited non-zero"
grep -q "^vocab train: 3 images" "$work/vocab_list.txt" || fail "vocab train --images LIST: not 3 images"
"$binary" vocab train --images "$data/rgb" --out "$work/vocab_max.rgbvoc" --max-images 4 --branching 4 \
  --depth 2 --features 300 --config "$data/settings.yaml" >"$work/vocab_max.txt" 2>&1 ||
  fail "vocab train --max-images exited non-zero"
grep -q "^vocab train: 4 images" "$work/vocab_max.txt" || fail "vocab train --max-images 4: not 4 images"
mkdir -p "$work/no_images" "$work/broken_images"
expect_error "vocab train on a folder without images" "no_images: no .png, .jpg or .jpeg image" \
  "$binary" vocab train --images "$work/no_images" --out "$work/vocab_bad.rgbvoc"
echo "not an image" >"$work/broken_images/broken.png"
expect_error "vocab train on an unreadable image" "broken.png: cannot read the image" \
  "$binary" vocab train --images "$work/broken_images" --out "$work/vocab_bad.rgbvoc"
expect_error "vocab train into a missing folder" "missing-folder" \
  "$binary" vocab train --images "$data/rgb" --out "$work/missing-folder/vocab.rgbvoc"
[ -e "$work/vocab_bad.rgbvoc" ] && fail "vocab train wrote a file after failing"
expect_error "vocab info of a file that is no vocabulary" "one.ply line 1: expected the header" \
  "$binary" vocab info "$work/one.ply"

if [ "$failures" -ne 0 ]; then
  echo "$failures CLI check(s) failed" >&2
  exit 1
fi
echo "all CLI checks passed"
