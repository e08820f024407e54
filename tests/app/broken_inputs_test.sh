#!/usr/bin/env bash
# A corpus of broken inputs, each made here from a small synthetic sequence and a small run, and
# the command that reads it: bad input must give one "rgbds_slam: error:" line naming the file and
# the problem with exit status 1 (or, where docs/user-guide.md documents one, the recovery), within 120 s,
# and leave every file that existed before (inputs and an earlier output) as it was.
# Each case's broken files stay in WORK_DIR/cases/<name>/ (seeds for the fuzzers); its stderr is
# WORK_DIR/logs/<name>.stderr and the table of results WORK_DIR/results.tsv.
# Cases that cli_test.sh and run_test.sh already check are listed at the end of the table, not
# repeated.
# Usage: broken_inputs_test.sh RGBDS_SLAM_BINARY WORK_DIR
set -uo pipefail
binary=$(cd "$(dirname "$1")" && pwd)/$(basename "$1")
work=$2
rm -rf "$work"
mkdir -p "$work/cases" "$work/out" "$work/logs"
work=$(cd "$work" && pwd)
failures=0

# shellcheck source=cli_checks.sh
source "$(dirname "$0")/cli_checks.sh"

# The good inputs everything is broken from: 8 frames at 64x48, their Gaussian map at the
# ground-truth poses (gaussians.ply) and a run's map database (map/, with gaussians.bin).
base=$work/base
synth=$base/synth
budget=(--iterations-per-keyframe 5 --final-iterations 10 --device cpu)
"$binary" synth --out "$synth" --frames 8 --width 64 --height 48 >/dev/null 2>&1 || fail "synth exited non-zero"
"$binary" map --config "$synth/settings.yaml" --dataset "$synth" --out "$base/map_run" --poses gt \
  "${budget[@]}" --no-eval >/dev/null 2>&1 || fail "map of the good sequence exited non-zero"
"$binary" run --config "$synth/settings.yaml" --dataset "$synth" --out "$base/run" "${budget[@]}" \
  --no-eval >/dev/null 2>&1 || fail "run of the good sequence exited non-zero"
# A sequence the tracker starts a map on (64x48 has too few corners), for the error in the middle
# of a run that saves what was tracked.
tracked=$base/tracked
"$binary" synth --out "$tracked" --frames 150 --width 160 --height 120 >/dev/null 2>&1 ||
  fail "synth of the tracked sequence exited non-zero"
for file in "$base/map_run/gaussians.ply" "$base/map_run/trajectory.txt" "$base/run/map/gaussians.bin"; do
  [ -s "$file" ] || fail "the good inputs lack $file"
done
if [ "$failures" -ne 0 ]; then
  echo "cannot make the good inputs" >&2
  exit 1
fi

# --- Building blocks of the broken inputs ---------------------------------------------------------

copy_synth() { cp -r "$synth" "$1/dataset" && cp "$synth/settings.yaml" "$1/"; }

# Replaces line $2 (1-based) of file $1 by $3.
replace_line() { awk -v n="$2" -v text="$3" 'NR == n { print text; next } { print }' "$1" >"$1.new" && mv "$1.new" "$1"; }

# Settings $1/settings.yaml: the synthetic one with the key $2 set to $3 (appended when absent),
# or removed when $3 is empty.
settings_with() {
  grep -v "^$2:" "$synth/settings.yaml" >"$1/settings.yaml"
  [ -z "$3" ] || echo "$2: $3" >>"$1/settings.yaml"
}

# $1/dataset in the TUM layout (rgb.txt, depth.txt, groundtruth.txt, rgb/T.png, depth/T.png) with
# the synthetic frames at their ground-truth timestamps, and $1/settings.yaml for it.
tum_layout() {
  local dataset=$1/dataset
  mkdir -p "$dataset/rgb" "$dataset/depth"
  printf '# timestamp filename\n' >"$dataset/rgb.txt"
  printf '# timestamp filename\n' >"$dataset/depth.txt"
  local i=0 timestamp
  for timestamp in $(grep -v '^#' "$synth/groundtruth.txt" | awk '{ print $1 }'); do
    cp "$synth/rgb/rgb_$i.png" "$dataset/rgb/$timestamp.png"
    cp "$synth/depth/depth_$i.png" "$dataset/depth/$timestamp.png"
    echo "$timestamp rgb/$timestamp.png" >>"$dataset/rgb.txt"
    echo "$timestamp depth/$timestamp.png" >>"$dataset/depth.txt"
    i=$((i + 1))
  done
  cp "$synth/groundtruth.txt" "$dataset/groundtruth.txt"
  settings_with "$1" Dataset.layout '"tum"'
}

# $1/dataset in the NICE-SLAM Replica layout (results/frameN.jpg, results/depthN.png, traj.txt,
# cam_params.json): the layout that reads JPEG colour images.
nice_layout() {
  local results=$1/dataset/results i
  mkdir -p "$results"
  for i in $(seq 0 7); do
    oiiotool "$synth/rgb/rgb_$i.png" -o "$results/$(printf 'frame%06d.jpg' "$i")"
    cp "$synth/depth/depth_$i.png" "$results/$(printf 'depth%06d.png' "$i")"
  done
  cp "$synth/traj_w_c.txt" "$1/dataset/traj.txt"
  printf '{"camera": {"w": 64, "h": 48, "fx": 32.0, "fy": 32.0, "cx": 31.5, "cy": 23.5, "scale": 1000.0}}\n' \
    >"$1/dataset/cam_params.json"
}

# An ascii 3DGS PLY of one Gaussian with the vertex properties $2... (the values are those of
# cli_test.sh's one.ply).
ascii_ply() {
  local path=$1 property
  shift
  {
    printf 'ply\nformat ascii 1.0\nelement vertex 1\n'
    for property in "$@"; do printf 'property float %s\n' "$property"; done
    printf 'end_header\n'
    for property in "$@"; do printf '0.5 '; done
    printf '\n'
  } >"$path"
}

truncate_to() { head -c "$2" "$1" >"$1.cut" && mv "$1.cut" "$1"; }

# A run folder $1/run (the good map run's outputs) whose gaussians.ply is replaced by $2.
run_folder_with_ply() {
  mkdir -p "$1/run"
  cp "$base/map_run/trajectory.txt" "$base/map_run/keyframes.txt" "$1/run/"
  cp "$2" "$1/run/gaussians.ply"
}

# --- How each case is broken: make_<name> CASE_DIR ---------------------------------------------------

make_missing_dataset() { cp "$synth/settings.yaml" "$1/"; }
make_empty_folder() { mkdir -p "$1/dataset"; }
make_empty_folder_with_settings() { mkdir -p "$1/dataset" && cp "$synth/settings.yaml" "$1/"; }
make_missing_middle_frame() { copy_synth "$1" && rm "$1/dataset/rgb/rgb_4.png"; }
make_truncated_png() {
  cp -r "$tracked" "$1/dataset" && cp "$tracked/settings.yaml" "$1/" &&
    truncate_to "$1/dataset/rgb/rgb_6.png" 300
}
make_truncated_depth_png() { copy_synth "$1" && truncate_to "$1/dataset/depth/depth_0.png" 200; }
make_truncated_jpeg() {
  nice_layout "$1" && cp "$synth/settings.yaml" "$1/"
  truncate_to "$1/dataset/results/frame000003.jpg" 600
  settings_with "$1" Dataset.layout '"replica-nice"'
}
make_depth_8bit() { copy_synth "$1" && oiiotool "$synth/depth/depth_5.png" -d uint8 -o "$1/dataset/depth/depth_5.png"; }
make_depth_3channel() { copy_synth "$1" && oiiotool "$synth/depth/depth_0.png" --ch 0,0,0 -o "$1/dataset/depth/depth_0.png"; }
make_rgb_depth_size_mismatch() {
  copy_synth "$1" && oiiotool "$synth/rgb/rgb_5.png" --resize 32x24 -o "$1/dataset/rgb/rgb_5.png"
}
make_semantic_size_mismatch() {
  copy_synth "$1"
  oiiotool "$synth/semantic_class/semantic_class_5.png" --resize:filter=box 32x24 -d uint8 \
    -o "$1/dataset/semantic_class/semantic_class_5.png"
}
make_semantic_colour_image() { copy_synth "$1" && cp "$synth/rgb/rgb_5.png" "$1/dataset/semantic_class/semantic_class_5.png"; }
make_semantic_unknown_ids() {
  copy_synth "$1"
  oiiotool --pattern constant:color=0.784 64x48 1 -d uint8 -o "$1/dataset/semantic_class/semantic_class_5.png"
}
make_nan_in_traj_w_c() {
  copy_synth "$1"
  replace_line "$1/dataset/traj_w_c.txt" 3 "$(sed -n 3p "$synth/traj_w_c.txt" | awk '{ $4 = "nan"; print }')"
}
make_non_orthonormal_pose() {
  copy_synth "$1"
  replace_line "$1/dataset/traj_w_c.txt" 2 "$(sed -n 2p "$synth/traj_w_c.txt" | awk '{ $1 = $1 * 1.5; print }')"
}
make_inf_in_groundtruth() {
  tum_layout "$1"
  replace_line "$1/dataset/groundtruth.txt" 4 "$(sed -n 4p "$synth/groundtruth.txt" | awk '{ $3 = "inf"; print }')"
}
make_neg_inf_in_poses_file() {
  copy_synth "$1"
  cp "$synth/groundtruth.txt" "$1/poses.txt"
  replace_line "$1/poses.txt" 5 "$(sed -n 5p "$synth/groundtruth.txt" | awk '{ $8 = "-inf"; print }')"
}
make_nan_in_run_trajectory() {
  mkdir -p "$1/run"
  cp "$base/map_run/trajectory.txt" "$1/run/"
  replace_line "$1/run/trajectory.txt" 3 "$(sed -n 3p "$base/map_run/trajectory.txt" | awk '{ $2 = "nan"; print }')"
}
make_nan_in_render_poses() {
  cp "$synth/settings.yaml" "$base/map_run/gaussians.ply" "$1/"
  cp "$synth/groundtruth.txt" "$1/poses.txt"
  replace_line "$1/poses.txt" 2 "$(sed -n 2p "$synth/groundtruth.txt" | awk '{ $5 = "NaN"; print }')"
}
make_unsorted_rgb_list() {
  tum_layout "$1"
  awk 'NR == 4 { held = $0; next } { print } NR == 5 { print held }' "$1/dataset/rgb.txt" >"$1/rgb.txt"
  mv "$1/rgb.txt" "$1/dataset/rgb.txt"
}
make_duplicated_groundtruth_timestamp() {
  tum_layout "$1"
  awk '{ print } NR == 3 { print }' "$synth/groundtruth.txt" >"$1/dataset/groundtruth.txt"
}
make_unsorted_run_trajectory() {
  mkdir -p "$1/run"
  awk 'NR == 4 { held = $0; next } { print } NR == 5 { print held }' "$base/map_run/trajectory.txt" \
    >"$1/run/trajectory.txt"
}
make_settings_missing_key() { copy_synth "$1" && settings_with "$1" Camera1.fy ""; }
make_settings_wrong_type() { copy_synth "$1" && settings_with "$1" Camera.width 64.0; }
make_settings_negative_focal() { copy_synth "$1" && settings_with "$1" Camera1.fx -32.0; }
make_settings_zero_depth_factor() { copy_synth "$1" && settings_with "$1" RGBD.DepthMapFactor 0.0; }
make_settings_key_is_a_list() { copy_synth "$1" && printf '? [Camera1.fx, Camera1.fy]\n: 32.0\n' >>"$1/settings.yaml"; }
make_settings_unknown_key() { copy_synth "$1" && settings_with "$1" Gaussian.iterationPerKeyframe 5; }
make_ply_missing_properties() {
  cp "$synth/settings.yaml" "$synth/groundtruth.txt" "$1/"
  ascii_ply "$1/missing.ply" x y z f_dc_0 f_dc_1 f_dc_2 scale_0 scale_1 scale_2
}
make_ply_missing_properties_view() {
  ascii_ply "$1/gaussians.ply" x y z f_dc_0 f_dc_1 f_dc_2 opacity
  run_folder_with_ply "$1" "$1/gaussians.ply"
}
make_ply_truncated_body() {
  cp "$synth/settings.yaml" "$synth/groundtruth.txt" "$base/map_run/gaussians.ply" "$1/"
  truncate_to "$1/gaussians.ply" $(($(stat -c %s "$1/gaussians.ply") / 2))
}
make_ply_truncated_body_view() {
  cp "$base/map_run/gaussians.ply" "$1/"
  truncate_to "$1/gaussians.ply" $(($(stat -c %s "$1/gaussians.ply") - 7))
  run_folder_with_ply "$1" "$1/gaussians.ply"
}
# One byte of gaussians.bin changed, its size kept (run_test.sh breaks sparse.bin for --load-map).
corrupt_gaussians_bin() {
  cp -r "$base/run/map" "$1/map"
  printf '\x5a' | dd of="$1/map/gaussians.bin" bs=1 seek=100 conv=notrunc 2>/dev/null
}
make_map_bad_checksum_render() { cp "$synth/settings.yaml" "$synth/groundtruth.txt" "$1/" && corrupt_gaussians_bin "$1"; }
make_map_bad_checksum_load() { copy_synth "$1" && corrupt_gaussians_bin "$1"; }
newer_map() {
  cp -r "$base/run/map" "$1/map"
  sed -i 's/"version": 1,/"version": 2,/' "$1/map/manifest.json"
}
make_map_newer_version_render() { cp "$synth/settings.yaml" "$synth/groundtruth.txt" "$1/" && newer_map "$1"; }
make_map_newer_version_load() { copy_synth "$1" && newer_map "$1"; }
make_vocabulary_truncated_binary() { printf 'RGBDSVOC\001\000\000\000\012\000' >"$1/vocabulary.rgbvoc"; }
make_vocabulary_text_garbage() { printf '10 6 0 0\n0 0 12 34 not-a-descriptor\n' >"$1/ORBvoc.txt"; }
make_vocabulary_wrong_format_run() { copy_synth "$1" && cp "$synth/rgb/rgb_0.png" "$1/vocabulary.txt"; }
make_vocabulary_wrong_format_track() { copy_synth "$1" && cp "$synth/traj_w_c.txt" "$1/vocabulary.txt"; }
make_frame_without_pose() {
  tum_layout "$1"
  # No motion-capture pose near frames 3 and 4 (lines 5 and 6 after the comment).
  awk 'NR != 5 && NR != 6' "$synth/groundtruth.txt" >"$1/dataset/groundtruth.txt"
}

# --- Recovery checks: check_<name> CASE_DIR OUT_DIR STDERR ---------------------------------------------

check_frame_without_pose() {
  [ "$(grep -vc '^#' "$2/trajectory.txt")" -eq 6 ] || { echo "trajectory.txt does not hold the 6 frames with a pose"; return 1; }
  grep -q "warning.* 2 of 8 frames of .*frame_without_pose/dataset have no ground-truth pose; they are skipped" "$3" || { echo "no warning about the frames without a pose"; return 1; }
}
make_too_few_tracked_frames() { cp -r "$tracked" "$1/dataset" && cp "$tracked/settings.yaml" "$1/"; }
check_too_few_tracked_frames() {
  [ "$(grep -vc '^#' "$2/trajectory.txt")" -eq 2 ] || { echo "trajectory.txt does not hold the 2 frames"; return 1; }
  grep -q '"evaluated": false' "$2/metrics.json" || { echo "metrics.json does not say the run was not evaluated"; return 1; }
  grep -q '"not_evaluated": "2 frames in the trajectory, the se3 alignment needs 3"' "$2/metrics.json" ||
    { echo "metrics.json does not say why"; return 1; }
  grep -q '"interrupted": false' "$2/metrics.json" || { echo "metrics.json lacks the run's status"; return 1; }
  grep -q "warning.*run not evaluated: 2 frames in the trajectory" "$3" || { echo "no warning"; return 1; }
}
check_settings_unknown_key() {
  grep -q "warning.*settings.yaml: unknown key 'Gaussian.iterationPerKeyframe' ignored" "$3" ||
    { echo "no warning naming the unknown key"; return 1; }
}

# --- Running one case -------------------------------------------------------------------------------

# guarded ARGS...: the binary under `timeout 120`; its status goes to $status.
guarded() {
  timeout -k 5 120 "$binary" "$@"
  status=$?
  return "$status"
}

# Checksums of every file under the folders given (path relative to $work).
# A run stopped by an error in the middle saves what it tracked in partial/: every file, a
# status.json that names the error printed, and a trajectory of as many poses as it says.
check_partial() {
  local name=$1 partial=$2 log=$3 file
  for file in trajectory.txt keyframes.txt points.ply status.json; do
    [ -s "$partial/$file" ] || [ "$file" = trajectory.txt ] || [ "$file" = keyframes.txt ] ||
      fail "$name: partial/$file missing or empty"
  done
  grep -q '"failed": true' "$partial/status.json" || fail "$name: partial/status.json does not say failed"
  local error
  error=$(sed -n 's/^rgbds_slam: error: //p' "$log" | head -n 1)
  grep -qF "\"error\": $(printf '%s' "$error" | sed 's/[\"]/\\&/g; s/^/"/; s/$/"/')" "$partial/status.json" ||
    fail "$name: partial/status.json does not hold the error printed ($error)"
  local poses expected_poses
  poses=$(grep -vc '^#' "$partial/trajectory.txt")
  expected_poses=$(sed -n 's/^ *"frames_in_trajectory": \([0-9]*\).*/\1/p' "$partial/status.json")
  [ "$poses" = "$expected_poses" ] || fail "$name: partial/trajectory.txt has $poses poses, status.json says $expected_poses"
  grep -qF "are in $partial" "$log" || fail "$name: no line says where partial/ is"
}

snapshot() { (cd "$work" && find "${@#"$work"/}" -type f -print0 2>/dev/null | sort -z | xargs -0 -r md5sum); }

printf 'name\tcommand\texpected\tresult\n' >"$work/results.tsv"

# row NAME HOW_BROKEN COMMAND EXPECTED
#   COMMAND: rgbds_slam's arguments; {} is the case folder, {out} an output folder that holds an
#            earlier run's files (marker.txt, trajectory.txt, renders/rgb_0.png).
#   EXPECTED: "error REGEX" (status 1, one error line matching REGEX, nothing that existed changed)
#             or "recovers" (status 0 and check_NAME passes; the inputs and marker.txt unchanged).
row() {
  local name=$1 how=$2 command=$3 expected=$4
  local case_dir=$work/cases/$name out_dir=$work/out/$name stderr_log=$work/logs/$name.stderr
  local before=$work/logs/$name.before after=$work/logs/$name.after result=PASS
  local failures_before=$failures
  mkdir -p "$case_dir" "$out_dir/renders"
  "make_$name" "$case_dir" || fail "$name: cannot make the broken input ($how)"
  echo "an earlier run's file" >"$out_dir/marker.txt"
  cp "$base/map_run/trajectory.txt" "$out_dir/trajectory.txt"
  cp "$base/map_run/renders/rgb_0.png" "$out_dir/renders/rgb_0.png"
  snapshot "$case_dir" "$out_dir" >"$before"

  command=${command//\{out\}/$out_dir}
  command=${command//\{\}/$case_dir}
  local -a arguments
  read -ra arguments <<<"$command"
  status=0
  if [ "${expected%% *}" = error ]; then
    expect_error "$name" "${expected#error }" guarded "${arguments[@]}"
    cp "$work/stderr.txt" "$stderr_log"
    [ "$status" -eq 1 ] || fail "$name: exit status $status, expected 1"
    [ "$(grep -c '^rgbds_slam: error:' "$stderr_log")" -le 1 ] || fail "$name: more than one error line"
    snapshot "$case_dir" "$out_dir" >"$after"
    # Nothing that existed is changed or removed, and nothing is added but the log that `run`
    # starts when it starts reading frames and, for an error found after that (a bad frame in the
    # middle), what was tracked before it, in partial/.
    local changes
    changes=$(diff "$before" "$after" | grep '^[<>]' |
      grep -v "^>  *[0-9a-f]*  out/$name/\(run.log\|partial/\(trajectory.txt\|keyframes.txt\|points.ply\|status.json\)\)$")
    [ -z "$changes" ] || fail "$name: the files changed: $(echo "$changes" | tr '\n' ' ')"
    if [ -e "$out_dir/partial" ]; then
      check_partial "$name" "$out_dir/partial" "$stderr_log"
      # rgb_6.png is the seventh frame: the six before it are tracked and saved.
      [ "$name" != truncated_png ] || [ "$(grep -vc '^#' "$out_dir/partial/trajectory.txt")" = 6 ] ||
        fail "$name: partial/trajectory.txt does not hold frames 0 to 5"
    elif [ "$name" = truncated_png ]; then
      fail "$name: no partial/ with the frames tracked before the bad frame"
    fi
  else
    guarded "${arguments[@]}" >"$stderr_log" 2>&1
    [ "$status" -eq 0 ] || fail "$name: exit status $status, expected 0: $(tail -n 2 "$stderr_log")"
    local problem
    problem=$("check_$name" "$case_dir" "$out_dir" "$stderr_log") || fail "$name: $problem"
    snapshot "$case_dir" "$out_dir" >"$after"
    # The inputs and the unrelated marker survive; the run's own outputs are replaced.
    if grep -v "out/$name/\(trajectory.txt\|renders/\)" "$before" | grep -vxFf "$after" | grep -q .; then
      fail "$name: files changed: $(grep -v "out/$name/\(trajectory.txt\|renders/\)" "$before" | grep -vxFf "$after" | tr '\n' ' ')"
    fi
  fi
  [ "$status" -ne 124 ] && [ "$status" -ne 137 ] || fail "$name: timed out (120 s)"
  [ "$status" -lt 128 ] || fail "$name: killed by signal $((status - 128))"
  grep -q "internal error" "$stderr_log" && fail "$name: internal error: $(grep 'internal error' "$stderr_log")"
  [ "$failures" -eq "$failures_before" ] || result=FAIL
  printf '%s\t%s\t%s\t%s\n' "$name" "${3}" "$expected" "$result" >>"$work/results.tsv"
}

# --- The table ----------------------------------------------------------------------------------------
S='--config {}/settings.yaml'
D='--dataset {}/dataset'
MAP="map $S $D --out {out} --poses gt --iterations-per-keyframe 5 --final-iterations 10 --device cpu --no-eval"
RENDER="render --poses {}/groundtruth.txt $S --out {out}"
RUN="run $S $D --out {out} --iterations-per-keyframe 5 --final-iterations 10 --device cpu --no-eval"
EVAL="eval --run {}/run --dataset $synth"
VIEW="view {}/run --export {out}/export"

#   name                               how it is broken
#     command
#     expected
row missing_dataset                   "no folder at the dataset path" \
  "run $S --dataset {}/absent --out {out} --no-eval" \
  "error absent does not exist"
row empty_folder                      "the dataset folder is empty (layout detected)" \
  "info --dataset {}/dataset" \
  "error cannot detect the dataset layout of .*empty_folder/dataset"
row empty_folder_with_settings        "the dataset folder is empty (layout from the settings)" \
  "$MAP" \
  "error missing folder .*empty_folder_with_settings/dataset/rgb (expected rgb images"
row missing_middle_frame              "rgb/rgb_4.png deleted" \
  "$MAP" \
  "error missing rgb image of frame 4: .*rgb/rgb_4.png does not exist"
row truncated_png                     "rgb/rgb_6.png of a 160x120 sequence cut to 300 bytes (frames 0-5 go to partial/)" \
  "run $S $D --out {out} --no-gaussian --no-eval --max-frames 12" \
  "error cannot decode rgb image .*rgb_6.png (truncated or not an image)"
row truncated_depth_png               "depth/depth_0.png cut to 200 bytes" \
  "info $S $D" \
  "error cannot decode depth image .*depth_0.png (truncated or not an image)"
row truncated_jpeg                    "replica-nice layout, results/frame000003.jpg cut to 600 bytes" \
  "track $S $D --out {out} --no-eval" \
  "error cannot decode rgb image .*frame000003.jpg (truncated JPEG: no end-of-image marker)"
row depth_8bit                        "depth/depth_5.png (a keyframe) stored as 8-bit" \
  "$MAP" \
  "error depth image .*depth_5.png is 8-bit single-channel, expected 16-bit single-channel"
row depth_3channel                    "depth/depth_0.png stored as 16-bit 3-channel" \
  "info $S $D" \
  "error depth image .*depth_0.png is 16-bit 3-channel, expected 16-bit single-channel"
row rgb_depth_size_mismatch           "rgb/rgb_5.png (a keyframe) resized to 32x24 (depth 64x48)" \
  "$MAP" \
  "error rgb image .*rgb_5.png is 32x24, expected 64x48 like depth image .*depth_5.png"
row semantic_size_mismatch            "semantic_class/semantic_class_5.png (a keyframe) resized to 32x24" \
  "$MAP" \
  "error semantic image .*semantic_class_5.png is 32x24, expected 64x48"
row semantic_colour_image             "semantic_class/semantic_class_5.png is an RGB picture, not ids" \
  "$MAP" \
  "error semantic image .*semantic_class_5.png is 8-bit 3-channel, expected 8- or 16-bit single-channel class ids"
row semantic_unknown_ids              "semantic_class/semantic_class_5.png holds id 200 (palette 0..10)" \
  "$MAP" \
  "error semantic image .*semantic_class_5.png holds class id 200 (at x 0, y 0), expected a class id 0..10 of the palette .*semantic_palette.txt"
row nan_in_traj_w_c                   "traj_w_c.txt line 3: an entry is nan" \
  "info $S $D" \
  "error traj_w_c.txt:3: pose has non-finite entries"
row non_orthonormal_pose              "traj_w_c.txt line 2: first rotation entry times 1.5" \
  "info $S $D" \
  "error traj_w_c.txt:2: pose is not a rigid transform .*expected an orthonormal rotation"
row inf_in_groundtruth                "TUM layout, groundtruth.txt line 4: ty is inf" \
  "info $S $D" \
  "error groundtruth.txt:4: 'inf' is not finite, expected a finite pose value"
row neg_inf_in_poses_file             "map --poses FILE, line 5: qx is -inf" \
  "map $S $D --out {out} --poses {}/poses.txt --no-eval" \
  "error poses.txt:5: '-inf' is not finite"
row nan_in_render_poses               "render --poses FILE, line 2: qx is NaN" \
  "render --map {}/gaussians.ply --poses {}/poses.txt $S --out {out}" \
  "error poses.txt:2: 'NaN' is not finite"
row nan_in_run_trajectory             "eval: the run's trajectory.txt line 3 has tx nan" \
  "$EVAL" \
  "error trajectory.txt:3: 'nan' is not finite"
row unsorted_rgb_list                 "TUM layout, rgb.txt lines 4 and 5 swapped" \
  "info $S $D" \
  "error rgb.txt:5: timestamp .* is before the one at line 4 .*expected sorted, unique timestamps"
row duplicated_groundtruth_timestamp  "TUM layout, groundtruth.txt line 3 twice" \
  "info $S $D" \
  "error groundtruth.txt:4: timestamp .* is equal to the one at line 3"
row unsorted_run_trajectory           "eval: the run's trajectory.txt lines 4 and 5 swapped" \
  "$EVAL" \
  "error trajectory.txt: pose 3 has timestamp .*, before pose 2 .*expected strictly increasing timestamps"
row settings_missing_key              "settings without Camera1.fy" \
  "$MAP" \
  "error settings.yaml: required key 'Camera1.fy' is missing"
row settings_wrong_type               "settings Camera.width: 64.0" \
  "$MAP" \
  "error settings.yaml:[0-9]*: key 'Camera.width' is '64.0', expected an integer"
row settings_negative_focal           "settings Camera1.fx: -32.0" \
  "$RUN" \
  "error settings.yaml: .*fx.*-32.*expected"
row settings_zero_depth_factor        "settings RGBD.DepthMapFactor: 0.0" \
  "$MAP" \
  "error settings.yaml: key 'RGBD.DepthMapFactor' is 0, expected a positive"
row settings_key_is_a_list            "settings with a YAML list as a key (? [Camera1.fx, Camera1.fy])" \
  "$MAP" \
  "error settings.yaml:[0-9]*: a key is a list or map, expected a single 'Key.name'"
row settings_unknown_key              "settings with a misspelt Gaussian.iterationPerKeyframe (recovery: a warning)" \
  "info $S $D" \
  "recovers"
row ply_missing_properties            "ascii PLY without opacity and rotation" \
  "$RENDER --map {}/missing.ply" \
  "error missing.ply: .*opacity"
row ply_missing_properties_view       "a run's gaussians.ply without scales and rotation" \
  "$VIEW" \
  "error gaussians.ply: .*scale_0"
row ply_truncated_body                "binary gaussians.ply cut to half its size" \
  "$RENDER --map {}/gaussians.ply" \
  "error gaussians.ply: body holds [0-9]* of [0-9]* vertices (truncated file)"
row ply_truncated_body_view           "a run's binary gaussians.ply less its last 7 bytes" \
  "$VIEW" \
  "error gaussians.ply: body holds [0-9]* of [0-9]* vertices (truncated file)"
row map_bad_checksum_render           "map/gaussians.bin: byte 100 changed, size kept" \
  "$RENDER --map {}/map" \
  "error gaussians.bin: FNV-1a 64 checksum [0-9a-f]* differs from the manifest's"
row map_bad_checksum_load             "map/gaussians.bin: byte 100 changed, size kept" \
  "$RUN --load-map {}/map" \
  "error gaussians.bin: FNV-1a 64 checksum [0-9a-f]* differs from the manifest's"
row map_newer_version_render          "map/manifest.json version 2" \
  "$RENDER --map {}/map" \
  "error manifest.json: map format version 2 is newer than this build reads (up to 1)"
row map_newer_version_load            "map/manifest.json version 2" \
  "$RUN --load-map {}/map" \
  "error manifest.json: map format version 2 is newer than this build reads (up to 1)"
row vocabulary_truncated_binary       "RGBDSVOC magic and version, then 2 bytes" \
  "vocab info {}/vocabulary.rgbvoc" \
  "error vocabulary.rgbvoc: truncated"
row vocabulary_text_garbage           "ORB-SLAM text header, then a node line with a word for a number" \
  "vocab info {}/ORBvoc.txt" \
  "error ORBvoc.txt line 2: "
row vocabulary_wrong_format_run       "run --vocabulary of a PNG image" \
  "$RUN --vocabulary {}/vocabulary.txt" \
  "error vocabulary.txt"
row vocabulary_wrong_format_track     "track --vocabulary of a pose file" \
  "track $S $D --out {out} --no-eval --vocabulary {}/vocabulary.txt" \
  "error vocabulary.txt"
row frame_without_pose                "TUM layout, no ground-truth pose near frames 3 and 4 (recovery: skipped)" \
  "$MAP" \
  "recovers"
row too_few_tracked_frames            "a run of 2 frames (--max-frames 2): too few poses to align (recovery: metrics.json says not evaluated)" \
  "run $S $D --out {out} --iterations-per-keyframe 5 --final-iterations 10 --device cpu --max-frames 2" \
  "recovers"
# Checked elsewhere, not repeated here: a missing dataset for info and track, a missing or bad
# config, an unknown layout, a run folder without trajectory.txt, poses of another sequence,
# --out naming a file, a missing PLY, vocab train on no or unreadable images, vocab info of a PLY
# (cli_test.sh); run --load-map of a map with a corrupted sparse.bin, --device cuda without
# CUDA, SIGINT during a run (run_test.sh).

echo
column -t -s $'\t' "$work/results.tsv"
if [ "$failures" -ne 0 ]; then
  echo "$failures broken-input check(s) failed" >&2
  exit 1
fi
echo "all broken-input checks passed"
