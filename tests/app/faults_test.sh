#!/usr/bin/env bash
# Usage: faults_test.sh RGBDS_SLAM_BINARY WORK_DIR
#
# Faults around `rgbds_slam run` that need root: a full disk while saving (a small tmpfs) leaves
# the previous run's map intact and gives a clear error; an output folder on a read-only file
# system is refused before any work starts; SIGTERM in the middle of a run leaves a consistent
# folder (SIGINT: run_test.sh). Exits 77 (skipped) where tmpfs cannot be mounted (not root, or a
# container without CAP_SYS_ADMIN).
set -uo pipefail
binary=$1
work=$2
failures=0
# shellcheck source=cli_checks.sh
source "$(dirname "$0")/cli_checks.sh"

mounts=()
cleanup() {
  for mount_point in "${mounts[@]}"; do umount "$mount_point" 2>/dev/null; done
}
trap cleanup EXIT
umount "$work"/disk "$work"/readonly 2>/dev/null
rm -rf "$work"
mkdir -p "$work/disk" "$work/readonly"
if ! mount -t tmpfs -o size=64m tmpfs "$work/disk" 2>/dev/null; then
  echo "SKIP: cannot mount a tmpfs here (needs root with CAP_SYS_ADMIN)"
  exit 77
fi
mounts+=("$work/disk")

poses() { grep -vc '^#' "$1"; }
data=$work/synth
"$binary" synth --out "$data" --frames 30 --seed 2 --fps 10 >/dev/null 2>&1 || fail "synth exited non-zero"
settings=$work/settings.yaml
# A small Gaussian budget keeps the run folder (two PLY maps, the map database) a few MB.
grep -v -E '^Gaussian\.(seedStride|seedDetailStride|maxGaussians):' "$data/settings.yaml" >"$settings"
printf 'Gaussian.seedStride: 4\nGaussian.seedDetailStride: 0\nGaussian.maxGaussians: 20000\n' >>"$settings"
budget=(--iterations-per-keyframe 3 --final-iterations 10 --final-ba 5 --no-eval)

# A first run on the small disk, then the disk filled to leave 32 KiB, then the run again into the
# same folder: it must fail with a message that says the disk is full and names a file, and leave
# the first run's map loadable (map/ is replaced only once the new one is complete) and no
# temporary file behind.
run=$work/disk/run
"$binary" run --config "$settings" --dataset "$data" --out "$run" "${budget[@]}" >"$work/first.txt" 2>&1 ||
  fail "the first run exited non-zero: $(tail -n 3 "$work/first.txt")"
manifest_before=$(md5sum <"$run/map/manifest.json")
free_kb=$(df -k --output=avail "$work/disk" | tail -n 1)
fallocate -l "$(((free_kb - 32) * 1024))" "$work/disk/filler" 2>/dev/null ||
  dd if=/dev/zero of="$work/disk/filler" bs=1024 count="$((free_kb - 32))" 2>/dev/null
if "$binary" run --config "$settings" --dataset "$data" --out "$run" "${budget[@]}" \
  >"$work/full.txt" 2>"$work/full_stderr.txt"; then
  fail "run on a full disk exited 0"
fi
grep -Eq "^rgbds_slam: error: .*(disk full|No space left|free space)" "$work/full_stderr.txt" ||
  fail "run on a full disk: no clear error: $(tail -n 2 "$work/full_stderr.txt")"
grep -q "^rgbds_slam: error: .*$run/" "$work/full_stderr.txt" || fail "run on a full disk: the error does not name the file with its path"
[ "$(md5sum <"$run/map/manifest.json")" = "$manifest_before" ] || fail "the previous map's manifest changed"
rm -f "$work/disk/filler"
"$binary" render --map "$run/map" --poses "$run/trajectory.txt" --config "$settings" \
  --out "$work/render_after_full" --every 100 >/dev/null 2>&1 ||
  fail "the previous run's map does not load after the full-disk run"
leftovers=$(find "$work/disk" -name '*.tmp*' -o -name '*.old-*' | head -n 3)
[ -z "$leftovers" ] || fail "temporary files left behind: $leftovers"

# An output folder on a read-only file system: refused before any work (no frame read, so the
# refusal comes within a second), with the folder named.
mount -t tmpfs -o size=1m,ro tmpfs "$work/readonly" 2>/dev/null && mounts+=("$work/readonly")
start=$(date +%s%N)
expect_error "run into a read-only folder" "$work/readonly/run" \
  "$binary" run --config "$settings" --dataset "$data" --out "$work/readonly/run" "${budget[@]}"
elapsed_ms=$((($(date +%s%N) - start) / 1000000))
[ "$elapsed_ms" -lt 5000 ] || fail "the read-only output folder was refused only after $elapsed_ms ms"

# SIGTERM half-way through a --realtime run: exit status 143, the frames read tracked, a loadable
# map and metrics.json saying interrupted.
term=$work/term
"$binary" run --config "$settings" --dataset "$data" --out "$term" --realtime \
  --iterations-per-keyframe 3 --final-iterations 10 --final-ba 5 >"$work/term.txt" 2>&1 &
pid=$!
# In the middle of the run: once it reports tracked frames.
for _ in $(seq 1 300); do
  grep -Eq "frame [1-9][0-9]*/" "$work/term.txt" && break
  sleep 0.1
done
kill -TERM "$pid"
wait "$pid"
status=$?
[ "$status" -eq 143 ] || fail "the run stopped by SIGTERM exited $status, expected 143"
grep -q "SIGTERM: stopped reading at frame" "$work/term.txt" || fail "the SIGTERM run did not say where it stopped"
grep -q '"interrupted": true' "$term/metrics.json" || fail "metrics.json of the SIGTERM run does not say interrupted"
frames=$(poses "$term/trajectory.txt")
[ "$frames" -gt 0 ] && [ "$frames" -lt 30 ] || fail "the SIGTERM run's trajectory holds $frames poses"
"$binary" render --map "$term/map" --poses "$term/trajectory.txt" --config "$settings" \
  --out "$work/render_term" --every 100 >/dev/null 2>&1 || fail "the SIGTERM run's map does not load"

if [ "$failures" -ne 0 ]; then
  echo "$failures fault check(s) failed" >&2
  exit 1
fi
echo "all fault checks passed"
