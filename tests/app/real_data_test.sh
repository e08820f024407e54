#!/usr/bin/env bash
# Tracking accuracy on real data (issue 24, item 4): `track --sequential` (deterministic) on the
# 250-frame TUM fr1/rpy excerpt in ../shared/data, with the committed config. Fails when a frame
# is lost or the ATE RMSE rises above the bound; skipped (exit 77) when the data is absent.
#
#   real_data_test.sh RGBDS_SLAM SOURCE_DIR WORK_DIR
#
# The bound: 1.94 cm measured 2026-12-24 with the depth-aware weights (2.46 cm before them;
# ORB-SLAM3 v1.0 RGB-D: 2.62 cm on the same frames), plus ~11 % for floating-point differences
# between machines. Lower it when tracking improves; never raise it to let a change pass.
set -euo pipefail
slam=$1
source_dir=$2
work=$3
data=$source_dir/../shared/data/tum_fr1_rpy_250
bound_cm=2.15
fail() { echo "real_data_test: FAIL: $*" >&2; exit 1; }
# shellcheck source=numbers.sh
source "$(dirname "$0")/numbers.sh"
if [ ! -d "$data" ]; then
  echo "real_data_test: $data is absent; skipped (it needs the shared test data beside the clone)"
  exit 77
fi
rm -rf "$work"
mkdir -p "$work"
"$slam" track --config "$source_dir/config/tum/fr1.yaml" --dataset "$data" --out "$work/run" \
  --sequential >"$work/track.log" 2>&1 || { tail -5 "$work/track.log" >&2; fail "track exited non-zero"; }
summary=$(grep -E '^track: [0-9]+ frames, ' "$work/track.log" || true)
[ -n "$summary" ] || fail "no 'track:' summary line in $work/track.log"
echo "$summary"
grep -q ', 250 tracked, 0 not tracked' <<<"$summary" || fail "not every frame was tracked: $summary"
metrics=$work/run/metrics.json
[ -s "$metrics" ] || fail "$metrics is missing"
rmse=$(grep -A8 '"ate_cm"' "$metrics" | grep '"rmse"' | sed 's/.*"rmse": *\([^,}]*\).*/\1/' | head -1)
is_number "$rmse" || fail "ate_cm.rmse in $metrics is '$rmse', not a number"
echo "real_data_test: ATE RMSE $rmse cm (bound $bound_cm cm)"
number_satisfies "$rmse" "x <= $bound_cm" ||
  fail "ATE RMSE $rmse cm is above the bound of $bound_cm cm"
echo "real_data_test: PASS"
