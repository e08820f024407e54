#!/usr/bin/env bash
# The shell tests' numeric checks (numbers.sh) refuse what is not a number.
set -uo pipefail
# shellcheck source=numbers.sh
source "$(dirname "$0")/numbers.sh"
failures=0
expect() {
  local want=$1
  shift
  if "$@"; then got=0; else got=1; fi
  [ "$got" -eq "$want" ] || { echo "FAIL: '$*' returned $got, expected $want" >&2; failures=$((failures + 1)); }
}
for value in 0 1.5 -2 +3.25 .5 1e-6 2.5E+3 7.; do expect 0 is_number "$value"; done
for value in "" nan inf -inf abc 1.2.3 "1 2" e5 - "0x10"; do expect 1 is_number "$value"; done
expect 0 number_satisfies 0.5 'x < 1'
expect 1 number_satisfies 1.5 'x < 1'
expect 1 number_satisfies "" 'x < 1'
expect 1 number_satisfies "" 'x <= 1.0'
expect 1 number_satisfies nan 'x < 1'
expect 1 number_satisfies null 'x >= 0.99 && x <= 1.01'
expect 0 number_satisfies 1.004 'x >= 0.99 && x <= 1.01'
[ "$failures" -eq 0 ] || exit 1
echo "numbers_test: PASS"
