# Sourced by tools/tsan.sh and tools/gpu_check.sh: runs a GoogleTest binary and judges the result.
#
# gtest_run BINARY [GTEST_FILTER [ARGS...]]: runs the tests the filter selects (all by default;
# ARGS go to the binary too), prints
# their output and returns 0 only when they passed and at least one test ran and was not
# skipped: a filter that matches nothing, or a binary whose tests all skip (no GPU), exits 0
# from GoogleTest but has checked nothing. Prints one "gtest_run:" line with the verdict.
gtest_run() {
  local binary=$1 filter=${2:-*} log status=0
  shift $(($# < 2 ? $# : 2))
  log=$(mktemp)
  "$binary" --gtest_filter="$filter" "$@" >"$log" 2>&1 || status=$?
  cat "$log"
  local ran skipped name
  name=$(basename "$binary")
  ran=$(sed -n 's/^\[==========\] \([0-9][0-9]*\) tests\{0,1\} from .* ran\..*/\1/p' "$log" | tail -n 1)
  skipped=$(sed -n 's/^\[  SKIPPED \] \([0-9][0-9]*\) tests\{0,1\},.*/\1/p' "$log" | tail -n 1)
  rm -f "$log"
  ran=${ran:-0}
  skipped=${skipped:-0}
  if [ "$status" -ne 0 ]; then
    echo "gtest_run: $name FAILED (exit $status)"
    return 1
  fi
  if [ "$ran" -eq 0 ]; then
    echo "gtest_run: $name ran no test (filter '$filter'): nothing was checked"
    return 1
  fi
  if [ "$skipped" -ge "$ran" ]; then
    echo "gtest_run: $name skipped all $ran tests: nothing was checked"
    return 1
  fi
  echo "gtest_run: $name passed ($((ran - skipped)) tests, $skipped skipped)"
}
