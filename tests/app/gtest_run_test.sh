#!/usr/bin/env bash
# tools/gtest_run.sh (tools/tsan.sh, tools/gpu_check.sh): a filter that matches no test and a
# binary whose selected tests all skip must fail; tests that pass or fail are judged as such.
# Usage: gtest_run_test.sh SOURCE_DIR GTEST_BINARY PASSING_FILTER
set -uo pipefail
source_dir=$1
binary=$2
passing=$3
# shellcheck source=../../tools/gtest_run.sh
source "$source_dir/tools/gtest_run.sh"
failures=0
expect() {
  local want=$1 description=$2
  shift 2
  local output
  if output=$("$@" 2>&1); then got=0; else got=1; fi
  if [ "$got" -ne "$want" ]; then
    echo "FAIL: $description: returned $got, expected $want" >&2
    echo "$output" | tail -n 3 >&2
    failures=$((failures + 1))
  fi
}
expect 0 "passing tests" gtest_run "$binary" "$passing"
expect 1 "a filter that matches nothing" gtest_run "$binary" 'NoSuchSuite.NoSuchTest'
expect 1 "a failing binary" gtest_run false
# GTEST_SKIP through the environment is not available; a fake binary prints what GoogleTest
# prints when every selected test skipped, and exits 0.
work=$(mktemp -d)
cat >"$work/all_skipped" <<'FAKE'
#!/usr/bin/env bash
echo "[==========] 3 tests from 1 test suite ran. (1 ms total)"
echo "[  PASSED  ] 0 tests."
echo "[  SKIPPED ] 3 tests, listed below:"
FAKE
cat >"$work/some_skipped" <<'FAKE'
#!/usr/bin/env bash
echo "[==========] 3 tests from 1 test suite ran. (1 ms total)"
echo "[  PASSED  ] 2 tests."
echo "[  SKIPPED ] 1 test, listed below:"
FAKE
chmod +x "$work/all_skipped" "$work/some_skipped"
expect 1 "every test skipped" gtest_run "$work/all_skipped"
expect 0 "some tests skipped" gtest_run "$work/some_skipped"
rm -rf "$work"
[ "$failures" -eq 0 ] || exit 1
echo "gtest_run_test: PASS"
