#!/usr/bin/env bash
# Prepares the GPU checks for a GPU machine that has the CUDA driver but none of this project's
# Debian packages (no OpenCV, no yaml-cpp, no network to install them): builds the CUDA tests and
# benchmark here with CUDA, and copies them with the shared libraries they load into DIR
# (DIR/bin, DIR/lib; about 35 MB). Then, on the GPU machine, from a copy of the repository:
#   tools/gpu_check.sh --bundle DIR OUTDIR
# Those two binaries link neither image codecs nor dataset readers (see tests/gaussian's
# CMakeLists), so the `map` and `run` checks of gpu_check.sh need a full build there instead.
#
#   tools/gpu_bundle.sh [DIR]     (default .gpu-bundle; RGBDS_CUDA_ARCH: architectures, default 90)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bundle=${1:-$root/.gpu-bundle}
build=${RGBDS_GPU_BUNDLE_BUILD_DIR:-$root/build-gpu-bundle}
arch=${RGBDS_CUDA_ARCH:-90}
jobs=${RGBDS_JOBS:-$(nproc)}

cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DRGBDS_WITH_CUDA=ON \
  -DCMAKE_CUDA_ARCHITECTURES="$arch" -DRGBDS_NATIVE=OFF >/dev/null
cmake --build "$build" -j "$jobs" --target rgbds_gaussian_cuda_tests rgbds_cuda_benchmark

rm -rf "$bundle"
mkdir -p "$bundle/bin" "$bundle/lib"
binaries=("$build/tests/gaussian/rgbds_gaussian_cuda_tests" "$build/bench/rgbds_cuda_benchmark")
cp "${binaries[@]}" "$bundle/bin/"
# Every shared library they load except glibc's own (the GPU machine's C library is used).
for binary in "${binaries[@]}"; do
  ldd "$binary" | awk '/=> \//{print $3}'
done | sort -u | grep -v -E '/(libc|libm|libdl|libpthread|librt|ld-linux-x86-64)\.so' |
  while read -r library; do cp -L "$library" "$bundle/lib/"; done
{
  echo "RGBDS-SLAM GPU check bundle, built $(date -u +%FT%TZ) from $(git -C "$root" rev-parse --short HEAD)"
  echo "CUDA architectures: $arch; run: tools/gpu_check.sh --bundle $bundle OUTDIR"
} >"$bundle/README.txt"
du -sh "$bundle"
