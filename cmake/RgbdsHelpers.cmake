# Warnings and optimisation flags shared by every target of the project.
function(rgbds_target_defaults target)
  target_compile_options(${target} PRIVATE
    $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wpedantic -Wno-unused-parameter>
    # GCC's spelling; clang (the sanitizer and fuzzer build) has no -Wshadow=local.
    $<$<AND:$<COMPILE_LANGUAGE:CXX>,$<CXX_COMPILER_ID:GNU>>:-Wshadow=local>)
  # Eigen aligns its heap blocks and fixed-size members to the widest vector the compiler may use
  # (64 bytes with -march=native on AVX-512), Debian's Ceres to 16 (baseline x86-64). Both copies
  # of Eigen's inline allocator end up in one program, and the linker keeps one: ASan caught
  # Ceres's sparse Cholesky freeing with plain free() a block our aligned_malloc had offset (a
  # "bad free", i.e. heap corruption in a release build). One alignment for all: Ceres's.
  target_compile_definitions(${target} PRIVATE EIGEN_MAX_ALIGN_BYTES=16)
  if(RGBDS_NATIVE)
    target_compile_options(${target} PRIVATE $<$<COMPILE_LANGUAGE:CXX>:-march=native>)
    # GCC 12 reports '__Y may be used uninitialized' and 'array subscript __m512d_u[0] is partly
    # outside array bounds' inside its own AVX-512 intrinsics when it inlines Eigen's kernels on
    # small fixed-size matrices: false positives of its middle end on Eigen's masked loads. Both
    # stay on in portable (-DRGBDS_NATIVE=OFF) builds.
    if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
      target_compile_options(${target} PRIVATE
        $<$<COMPILE_LANGUAGE:CXX>:-Wno-maybe-uninitialized -Wno-array-bounds>)
    endif()
  endif()
endfunction()

# rgbds_library(NAME SOURCES ... PUBLIC_DEPS ... PRIVATE_DEPS ...)
# One module = one library target; its public headers live in include/rgbds/<module>/.
function(rgbds_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR}/include)
  target_link_libraries(${name} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  rgbds_target_defaults(${name})
  if(RGBDS_NATIVE)
    # Public, like the alignment below: whatever links these libraries compiles the same inline
    # code (Eigen's kernels, our headers) and must do so for the same instruction set.
    target_compile_options(${name} INTERFACE $<$<COMPILE_LANGUAGE:CXX>:-march=native>)
  endif()
  target_compile_definitions(${name} INTERFACE EIGEN_MAX_ALIGN_BYTES=16)
endfunction()

# rgbds_test(NAME SOURCES ... DEPS ...): one GoogleTest executable registered with ctest.
# Tests find the shared data through RGBDS_SHARED_DATA (skipped with a message when absent).
function(rgbds_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  rgbds_target_defaults(${name})
  target_compile_definitions(${name} PRIVATE
    RGBDS_SHARED_DATA="${RGBDS_SHARED_DATA}" RGBDS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  # LABELS (optional) label every test of the executable (tools/sanitize.sh leaves out `long`).
  if(ARG_LABELS)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 LABELS "${ARG_LABELS}")
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
  endif()
endfunction()
