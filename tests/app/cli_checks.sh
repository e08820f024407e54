# Shared by the command-line test scripts (sourced after `work` and `failures=0` are set):
# fail MESSAGE counts a failed check; expect_error DESCRIPTION PATTERN COMMAND... requires the
# command to exit non-zero with one "rgbds_slam: error:" line on stderr that matches PATTERN.

fail() {
  echo "FAIL: $*" >&2
  failures=$((failures + 1))
}

expect_error() {
  local description=$1 pattern=$2
  shift 2
  local stderr_file=$work/stderr.txt
  if "$@" >/dev/null 2>"$stderr_file"; then
    fail "$description: exited 0"
    return
  fi
  if ! grep -q "^rgbds_slam: error: .*$pattern" "$stderr_file"; then
    fail "$description: message does not match '$pattern':"
    cat "$stderr_file" >&2
  fi
}
