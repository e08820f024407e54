cmake_minimum_required(VERSION 3.22)
project(rgbds_slam VERSION 0.1.0 LANGUAGES CXX)

# Release unless the user asks otherwise: every figure this tool prints is a timing or a metric.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(RGBDS_NATIVE "Optimise for this machine's CPU (-march=native); turn off for portable binaries" ON)
option(RGBDS_BUILD_TESTS "Build the GoogleTest suite" ON)
option(RGBDS_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(RGBDS_BUILD_BROWSER_TESTS "Build the headless-Chromium tests (ctest -L browser)" ON)
option(RGBDS_BUILD_FUZZERS "Build the libFuzzer targets (clang; tools/sanitize.sh)" OFF)
set(RGBDS_WITH_CUDA "AUTO" CACHE STRING "Build the CUDA back-end: AUTO (when nvcc is found), ON or OFF")
set_property(CACHE RGBDS_WITH_CUDA PROPERTY STRINGS AUTO ON OFF)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

set(RGBDS_SHARED_DATA "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Folder with the shared test data (tests that need it skip when absent)")

include(cmake/RgbdsHelpers.cmake)
include(cmake/RgbdsCuda.cmake)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs dnn features2d calib3d)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(OpenImageIO REQUIRED)
find_package(Ceres 2 REQUIRED)
find_package(Threads REQUIRED)
# GLM (header-only): the rasterizer maths both back-ends share (src/gaussian/rasterizer_math.h).
find_package(glm CONFIG REQUIRED)
# cpp-httplib (Debian's libcpp-httplib-dev), the viewer's HTTP server: its pkg-config file carries
# the defines (OpenSSL, zlib, brotli) its compiled library was built with, which the header needs.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

if(RGBDS_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()
if(RGBDS_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

add_subdirectory(src/core)
add_subdirectory(src/io)
add_subdirectory(src/synth)
add_subdirectory(src/eval)
add_subdirectory(src/gaussian)
add_subdirectory(src/features)
add_subdirectory(src/slam)
add_subdirectory(src/viewer)
add_subdirectory(src/app)

if(RGBDS_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(RGBDS_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
if(RGBDS_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "RGBDS_BUILD_FUZZERS needs clang (libFuzzer): configure with "
                        "-DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang, as tools/sanitize.sh does")
  endif()
  add_subdirectory(tests/fuzz)
endif()
