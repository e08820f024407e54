#!/usr/bin/env bash
# Usage: view_cli_test.sh RGBDS_SLAM_BINARY WORK_DIR
#
# `rgbds_slam view` from the command line on a small run: the export's files, refusal of a
# folder that is not an earlier export, bad arguments, a busy port failing at once, serving on
# loopback (a request through bash's /dev/tcp), and SIGINT / SIGTERM stopping the server with
# exit status 0.
set -uo pipefail
binary=$1
work=$2
rm -rf "$work"
mkdir -p "$work"
failures=0
# shellcheck source=../app/cli_checks.sh
source "$(dirname "$0")/../app/cli_checks.sh"

data=$work/synth
run=$work/run
"$binary" synth --out "$data" --frames 8 --width 96 --height 72 --seed 2 >"$work/synth.txt" 2>&1 ||
  fail "synth exited non-zero"
"$binary" map --config "$data/settings.yaml" --dataset "$data" --out "$run" --poses gt \
  --iterations-per-keyframe 5 --final-iterations 10 --threads 2 --device cpu >"$work/map.txt" 2>&1 ||
  fail "map exited non-zero: $(tail -n 3 "$work/map.txt")"

# --export: the page, the data, the keyframe images.
"$binary" view "$run" --export "$work/export" >"$work/export.txt" 2>&1 || fail "view --export exited non-zero"
for file in index.html style.css js/main.js js/sort_worker.js scene.json gaussians.splat \
  semantic.rgba keyframes/0.png; do
  [ -s "$work/export/$file" ] || fail "the export has no $file"
done
grep -q '"format": "rgbds-viewer"' "$work/export/scene.json" || fail "the export's scene.json is not a viewer scene"
grep -q "^view: wrote .* files .* to $work/export" "$work/export.txt" || fail "view --export printed no summary"
# Again over it: an earlier export is replaced.
"$binary" view "$run" --export "$work/export" >/dev/null 2>&1 || fail "view --export over an earlier export failed"
mkdir -p "$work/mine"
echo "keep me" >"$work/mine/notes.txt"
expect_error "export into another folder" "not an earlier viewer export" \
  "$binary" view "$run" --export "$work/mine"
[ "$(cat "$work/mine/notes.txt")" = "keep me" ] || fail "the refused folder was changed"

expect_error "a missing run folder" "does not exist" "$binary" view "$work/nothing" --export "$work/x"
mkdir -p "$work/empty_run"
expect_error "a run folder without a map" "no Gaussian map" "$binary" view "$work/empty_run" --export "$work/x"
expect_error "a port out of range" "expected 0..65535" "$binary" view "$run" --port 70000

# Serving: the address printed, a request answered, SIGINT stops it with status 0.
"$binary" view "$run" --port 0 >"$work/serve.txt" 2>"$work/serve.err" &
server=$!
url=""
for _ in $(seq 1 100); do
  url=$(grep -o 'http://127\.0\.0\.1:[0-9]*/' "$work/serve.txt" | head -n 1)
  [ -n "$url" ] && break
  sleep 0.1
done
[ -n "$url" ] || fail "view printed no http://127.0.0.1:PORT/ address: $(cat "$work/serve.txt" "$work/serve.err")"
port=${url#http://127.0.0.1:}
port=${port%/}
grep -q "loopback only" "$work/serve.txt" || fail "view does not say it serves loopback only"
if [ -n "$url" ]; then
  exec 3<>"/dev/tcp/127.0.0.1/$port"
  printf 'GET /scene.json HTTP/1.1\r\nHost: 127.0.0.1:%s\r\nConnection: close\r\n\r\n' "$port" >&3
  reply=$(timeout 10 cat <&3)
  exec 3<&-
  grep -q "^HTTP/1.1 200" <<<"$reply" || fail "GET /scene.json: $(head -n 1 <<<"$reply")"
  grep -q '"rgbds-viewer"' <<<"$reply" || fail "GET /scene.json did not return the scene"
  # A second server on the same port fails at once, before converting the map.
  expect_error "a busy port" "127.0.0.1:$port: the port is in use" "$binary" view "$run" --port "$port"
fi
kill -INT "$server"
wait "$server"
status=$?
[ "$status" -eq 0 ] || fail "view exited $status after SIGINT, expected 0"
grep -q "^view: stopped (SIGINT)" "$work/serve.txt" || fail "view did not report stopping on SIGINT"

"$binary" view "$run" --port 0 >"$work/serve2.txt" 2>&1 &
server=$!
for _ in $(seq 1 100); do grep -q "http://" "$work/serve2.txt" && break; sleep 0.1; done
kill -TERM "$server"
wait "$server"
status=$?
[ "$status" -eq 0 ] || fail "view exited $status after SIGTERM, expected 0"
grep -q "^view: stopped (SIGTERM)" "$work/serve2.txt" || fail "view did not report stopping on SIGTERM"

if [ "$failures" -gt 0 ]; then
  echo "$failures check(s) failed"
  exit 1
fi
echo "all view command-line checks passed"
