#!/usr/bin/env bash
# End-to-end checks of `rgbds_slam run` on a short synthetic sequence: the whole run folder,
# render --map of the saved map database, run --load-map (relocalise and continue), a corrupted
# map refused, and SIGINT in the middle of a run leaving a consistent folder.
# Usage: run_test.sh RGBDS_SLAM_BINARY WORK_DIR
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

poses() { grep -vc '^#' "$1"; }

# 40 frames at 640x480 (tracking needs the full resolution's features), 10 frames per second so
# that --realtime takes 4 s; a coarse seeding grid keeps the mapping short.
data=$work/synth
"$binary" synth --out "$data" --frames 40 --seed 2 --fps 10 >/dev/null 2>&1 || fail "synth exited non-zero"
settings=$work/settings.yaml
grep -v -E '^Gaussian\.(seedStride|seedDetailStride):' "$data/settings.yaml" >"$settings"
printf 'Gaussian.seedStride: 4\nGaussian.seedDetailStride: 0\n' >>"$settings"
budget=(--iterations-per-keyframe 3 --final-iterations 10 --final-ba 5)

run=$work/run
if ! "$binary" run --config "$settings" --dataset "$data" --out "$run" "${budget[@]}" \
  >"$work/run.txt" 2>"$work/run_stderr.txt"; then
  fail "run exited non-zero: $(tail -n 3 "$work/run_stderr.txt")"
fi
for file in trajectory.txt keyframes.txt points.ply gaussians.ply \
  tracking_stats.csv timing.json run.log metrics.json report.html map/manifest.json map/sparse.bin \
  map/gaussians.bin map/source.json renders/rgb_0.png renders/depth_0.png renders/semantic_39.png; do
  [ -s "$run/$file" ] || fail "run did not write $file"
done
[ "$(poses "$run/trajectory.txt")" -eq 40 ] || fail "trajectory.txt does not hold 40 poses"
[ -e "$run/renders/depth_0.exr" ] && fail "run wrote depth_0.exr without --depth-exr"
[ -e "$run/gaussians_semantic.ply" ] && fail "run wrote gaussians_semantic.ply without --semantic-ply"
grep -q '"interrupted": false' "$run/metrics.json" || fail "metrics.json: no run status"
# --device auto (the default) says where it mapped.
if "$binary" devices | grep -q '^auto selects   cpu'; then
  grep -q '"device": "cpu"' "$run/metrics.json" || fail "metrics.json: run.device is not cpu"
else
  grep -q '"device": "cuda' "$run/metrics.json" || fail "metrics.json: run.device is not cuda"
fi
grep -q '"mapping_timeline"' "$run/timing.json" || fail "timing.json: no mapping timeline"
grep -q "^run: 40 frames read, 40 tracked, 0 not tracked" "$work/run.txt" ||
  fail "run summary: not every frame tracked: $(grep '^run: 40' "$work/run.txt")"
grep -q "ATE (cm)" "$work/run.txt" || fail "run printed no metrics table"
# Quality bounds, a margin from what this run reaches (measured 2026-12-24 over 4 runs: ATE
# 0.14-0.18 cm, PSNR every-5 20.39-20.40 dB; the bounds are about 3x the ATE and 1.4 dB below the
# PSNR): a tracker off by centimetres or a map that does not follow its keyframes falls outside.
ate=$(awk '/"ate_cm": \{/ { in_ate = 1 } in_ate && /"rmse":/ { gsub(/[",]/, "", $2); print $2; exit }' \
  "$run/metrics.json")
psnr=$(awk '/"every-5": \{/ { in_e5 = 1 } in_e5 && /"psnr_db":/ { gsub(/[",]/, "", $2); print $2; exit }' \
  "$run/metrics.json")
number_satisfies "$ate" 'x < 0.5' || fail "run: ATE RMSE '$ate' cm, expected a number below 0.5"
number_satisfies "$psnr" 'x > 19.0' || fail "run: PSNR every-5 '$psnr' dB, expected a number above 19.0"
echo "run_test: ATE $ate cm, PSNR every-5 $psnr dB"
grep -q "run: frame [0-9]*/40" "$run/run.log" || fail "run.log has no progress lines"
grep -q "run: 40 frames read" "$run/run.log" || fail "run.log has no summary"
grep -q "^wrote $run/report.html" "$work/run.txt" || fail "run did not announce report.html"
grep -q "^run: wrote .* to $run ([0-9]* MB)$" "$work/run.txt" || fail "run did not state the folder's size"

"$binary" render --map "$run/map" --poses "$run/trajectory.txt" --config "$settings" \
  --out "$work/render" --every 20 >/dev/null 2>&1 || fail "render --map RUN/map exited non-zero"
[ -s "$work/render/rgb_20.png" ] || fail "render --map RUN/map wrote no rgb_20.png"

continued=$work/continued
if ! "$binary" run --config "$settings" --dataset "$data" --out "$continued" --load-map "$run/map" \
  --max-frames 15 "${budget[@]}" >"$work/continued.txt" 2>"$work/continued_stderr.txt"; then
  fail "run --load-map exited non-zero: $(tail -n 3 "$work/continued_stderr.txt")"
fi
grep -q "^run: continuing map $run/map" "$work/continued_stderr.txt" ||
  fail "run --load-map did not say it continues the map"
grep -q "^run: 15 frames read, 15 tracked" "$work/continued.txt" ||
  fail "run --load-map: not every frame tracked: $(grep '^run: 15' "$work/continued.txt")"

cp -r "$run/map" "$work/broken_map"
printf 'XXXX' | dd of="$work/broken_map/sparse.bin" bs=1 seek=200 conv=notrunc 2>/dev/null
expect_error "run --load-map of a corrupted map" "sparse.bin" \
  "$binary" run --config "$settings" --dataset "$data" --out "$work/broken_run" \
  --load-map "$work/broken_map" "${budget[@]}"
# Without a usable GPU (no CUDA back-end, or no device), --device cuda is refused before any work.
if "$binary" devices | grep -q '^auto selects   cpu'; then
  expect_error "run --device cuda without CUDA" "--device cuda" \
    "$binary" run --config "$settings" --dataset "$data" --out "$work/cuda_run" --device cuda
  [ ! -e "$work/cuda_run" ] || fail "run --device cuda without CUDA created its output folder"
fi
expect_error "run --device of an unknown kind" "expected auto, cpu or cuda" \
  "$binary" run --config "$settings" --dataset "$data" --out "$work/cuda_run" --device tpu

# SIGINT half-way through a --realtime run (4 s of frames): exit status 130, a consistent folder
# with the frames read.
interrupted=$work/interrupted
"$binary" run --config "$settings" --dataset "$data" --out "$interrupted" --realtime "${budget[@]}" \
  >"$work/interrupted.txt" 2>"$work/interrupted_stderr.txt" &
pid=$!
sleep 2
kill -INT "$pid"
wait "$pid"
status=$?
[ "$status" -eq 130 ] || fail "interrupted run exited $status, expected 130"
grep -q "SIGINT: stopped reading at frame" "$work/interrupted.txt" ||
  fail "interrupted run did not say where it stopped"
grep -q '"interrupted": true' "$interrupted/metrics.json" || fail "metrics.json does not say interrupted"
frames=$(poses "$interrupted/trajectory.txt")
[ "$frames" -gt 0 ] && [ "$frames" -lt 40 ] || fail "interrupted trajectory holds $frames poses"
[ -s "$interrupted/map/manifest.json" ] || fail "interrupted run saved no map"
"$binary" render --map "$interrupted/map" --poses "$interrupted/trajectory.txt" --config "$settings" \
  --out "$work/render_interrupted" --every 100 >/dev/null 2>&1 ||
  fail "the interrupted run's map does not load"

if [ "$failures" -ne 0 ]; then
  echo "$failures run check(s) failed" >&2
  exit 1
fi
echo "all run checks passed"
