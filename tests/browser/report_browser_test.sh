#!/usr/bin/env bash
# Usage: report_browser_test.sh RGBDS_SLAM_BINARY SCREENSHOT_CHECK_BINARY WORK_DIR
#
# Makes a small run (synth, then map at the ground-truth poses, then eval), opens its report.html
# in headless Chromium and checks that the page renders (a screenshot with plots and images, not
# blank), that its sections and images are in the DOM and that the browser logged no console
# message: the page has no script, so any message is an error or a blocked outside resource.
# A page made to fail first shows that such messages are caught. Exits 77 (skipped) without
# /usr/bin/chromium.
set -uo pipefail
binary=$1
screenshot_check=$2
work=$3
chromium=${RGBDS_CHROMIUM:-/usr/bin/chromium}

if [ ! -x "$chromium" ]; then
  echo "SKIP: $chromium not found (bash tools/install_deps.sh --browser installs Chromium)"
  exit 77
fi

rm -rf "$work"
mkdir -p "$work"
failures=0
fail() {
  echo "FAIL: $*" >&2
  failures=$((failures + 1))
}

# open_page NAME FILE.html [CHROMIUM OPTIONS...]: runs headless Chromium on the file, its stdout
# in NAME.out and its log in NAME.log.
open_page() {
  local name=$1 page=$2
  shift 2
  timeout 40 "$chromium" --headless=new --no-sandbox --disable-gpu --disable-dev-shm-usage \
    --no-first-run --disable-extensions --disable-background-networking --disable-sync \
    --user-data-dir="$work/profile_$name" --enable-logging=stderr --v=0 \
    "$@" "file://$page" >"$work/$name.out" 2>"$work/$name.log"
}

# Chromium writes each console message as one "...:CONSOLE..." log line.
console_messages() {
  grep -E ':CONSOLE[:(]' "$work/$1.log"
}

# The check itself first: a page with an uncaught error and an outside image must be caught.
cat >"$work/broken.html" <<'EOF'
<!DOCTYPE html>
<html><head><meta charset="utf-8">
<meta http-equiv="Content-Security-Policy" content="default-src 'none'; img-src data:; script-src 'unsafe-inline'">
</head><body><img src="http://example.invalid/outside.png" alt="outside">
<script>undefined_function();</script></body></html>
EOF
open_page broken "$work/broken.html" --dump-dom || fail "chromium exited non-zero on the broken page"
console_messages broken | grep -q "Uncaught" ||
  fail "the broken page's uncaught error is not in the log: the console check would miss errors"
console_messages broken | grep -q "outside.png" ||
  fail "the broken page's blocked image is not in the log: the check would miss outside resources"

data=$work/synth
run=$work/run
"$binary" synth --out "$data" --frames 12 --width 160 --height 120 --seed 3 >"$work/synth.txt" 2>&1 ||
  fail "synth exited non-zero"
"$binary" map --config "$data/settings.yaml" --dataset "$data" --out "$run" --poses gt \
  --iterations-per-keyframe 5 --final-iterations 20 --threads 2 --no-eval >"$work/map.txt" 2>&1 ||
  fail "map exited non-zero: $(tail -n 3 "$work/map.txt")"
# A mapping timeline and tracking times as `rgbds_slam run` records them, so that every plot of
# the page is drawn.
timeline='"mapping_timeline": [{"seconds": 0.5, "frames": 3, "keyframes": 1, "gaussians": 800, "iterations": 5}, {"seconds": 1.5, "frames": 7, "keyframes": 2, "gaussians": 1900, "iterations": 12}, {"seconds": 2.5, "frames": 12, "keyframes": 3, "gaussians": 2600, "iterations": 40}],'
grep -q '"tracking_ms"' "$run/timing.json" ||
  timeline="$timeline"' "tracking_ms": [12.5, 9.1, 10.4, 11.0, 9.8, 10.2, 14.9, 10.1, 9.7, 10.6, 10.0, 9.9],'
sed -i "1s/^{/{$timeline/" "$run/timing.json" || fail "could not add a mapping timeline to timing.json"
"$binary" eval --run "$run" --dataset "$data" --config "$data/settings.yaml" >"$work/eval.txt" 2>&1 ||
  fail "eval exited non-zero: $(tail -n 3 "$work/eval.txt")"
report=$run/report.html
grep -q "^wrote $report\$" "$work/eval.txt" || fail "eval did not print 'wrote $report'"
[ -s "$report" ] || { fail "eval wrote no report.html"; exit 1; }

open_page report "$report" --window-size=1280,4000 --screenshot="$work/report.png" ||
  fail "chromium exited non-zero on report.html (screenshot)"
open_page report_dom "$report" --dump-dom || fail "chromium exited non-zero on report.html (DOM)"
for name in report report_dom; do
  if console_messages "$name" >"$work/$name.console"; then
    fail "the browser logged console messages for report.html:"
    cat "$work/$name.console" >&2
  fi
done
"$screenshot_check" "$work/report.png" 1000 10 || fail "the screenshot of report.html looks blank"
dom=$work/report_dom.out
for section in metrics trajectory timing images; do
  grep -q "<section id=\"$section\">" "$dom" || fail "the DOM has no '$section' section"
done
images=$(grep -o '<img src="data:image/png;base64,' "$dom" | wc -l)
[ "$images" -eq 36 ] || fail "the DOM has $images inline images, expected 6 frames x 6"
plots=$(grep -o '<svg class="plot"' "$dom" | wc -l)
[ "$plots" -eq 5 ] || fail "the DOM has $plots plots, expected 5"
if grep -Eq '(src|href)="https?://' "$dom"; then fail "report.html refers to an outside resource"; fi

if [ "$failures" -gt 0 ]; then
  echo "$failures check(s) failed; files in $work" >&2
  exit 1
fi
echo "report browser test passed: $work/report.png"
