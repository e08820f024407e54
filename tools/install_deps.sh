#!/usr/bin/env bash
# Installs the Debian 12 packages RGBDS-SLAM builds against. Idempotent: apt-get skips what is
# already installed, and the package index is refreshed only when it is missing or a day old.
# Used by the README's commands, by .ci/run and by docker/Dockerfile, so they cannot drift apart.
#
#   bash tools/install_deps.sh [--browser]
#
# --browser also installs Chromium, which the headless-browser tests of report.html and of the
# map viewer need (ctest -L browser; skipped without /usr/bin/chromium), and Node.js, which runs
# the viewer's JavaScript unit tests (ctest viewer_js_unit; not configured without it).
set -euo pipefail

browser=0
for argument in "$@"; do
  case "$argument" in
    --browser) browser=1 ;;
    *)
      echo "install_deps.sh: unknown option '$argument' (expected --browser)" >&2
      exit 2
      ;;
  esac
done

packages=(
  build-essential cmake ninja-build ccache pkg-config git
  libeigen3-dev libglm-dev
  libopencv-dev
  libceres-dev libsuitesparse-dev
  libyaml-cpp-dev
  libspdlog-dev libfmt-dev
  libcli11-dev
  nlohmann-json3-dev
  libomp-dev
  libgtest-dev libgmock-dev
  libbenchmark-dev
  libopenimageio-dev openimageio-tools
  libcpp-httplib-dev
  clang-14 libclang-rt-14-dev
)
if [ "$browser" -eq 1 ]; then packages+=(chromium nodejs); fi

if [ "$(id -u)" -eq 0 ]; then
  sudo_cmd=()
elif command -v sudo >/dev/null 2>&1; then
  sudo_cmd=(sudo)
else
  echo "install_deps.sh: run as root or install sudo (apt-get needs root)" >&2
  exit 1
fi

missing=()
for package in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$package")
  fi
done

if [ "${#missing[@]}" -eq 0 ]; then
  echo "install_deps.sh: all ${#packages[@]} packages already installed"
  exit 0
fi

echo "install_deps.sh: installing ${missing[*]}"
lists=/var/lib/apt/lists
if [ -z "$(find "$lists" -maxdepth 1 -name '*Packages*' -mtime -1 2>/dev/null | head -n 1)" ]; then
  "${sudo_cmd[@]}" apt-get update -q
fi
install() {
  "${sudo_cmd[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends \
    "${missing[@]}"
}
# A recent but incomplete package index (or a mirror that moved on) is refreshed once and retried.
if ! install; then
  "${sudo_cmd[@]}" apt-get update -q
  install
fi
