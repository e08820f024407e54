# RGBDS_WITH_CUDA=AUTO|ON|OFF decides whether the build has the CUDA back-end
# (src/gaussian/cuda, target rgbds_gaussian_cuda). RGBDS_CUDA is ON when it is built.
#
# Architectures: CMAKE_CUDA_ARCHITECTURES, default 86 (RTX 30xx, the paper's RTX 3060), 89
# (RTX 40xx, L4) and 90 (H100/H200); override with -DCMAKE_CUDA_ARCHITECTURES="80;90" or "native".
set(RGBDS_CUDA OFF)
string(TOUPPER "${RGBDS_WITH_CUDA}" _rgbds_cuda_mode)
if(NOT _rgbds_cuda_mode MATCHES "^(AUTO|ON|OFF)$")
  message(FATAL_ERROR "RGBDS_WITH_CUDA is '${RGBDS_WITH_CUDA}', expected AUTO, ON or OFF")
endif()
if(NOT _rgbds_cuda_mode STREQUAL "OFF")
  include(CheckLanguage)
  if(NOT CMAKE_CUDA_COMPILER AND EXISTS /usr/local/cuda/bin/nvcc)
    set(CMAKE_CUDA_COMPILER /usr/local/cuda/bin/nvcc)
  endif()
  check_language(CUDA)
  if(CMAKE_CUDA_COMPILER)
    if(NOT DEFINED CMAKE_CUDA_ARCHITECTURES)
      set(CMAKE_CUDA_ARCHITECTURES 86 89 90 CACHE STRING "CUDA architectures of the back-end")
    endif()
    enable_language(CUDA)
    find_package(CUDAToolkit REQUIRED)
    set(CMAKE_CUDA_STANDARD 17)
    set(CMAKE_CUDA_STANDARD_REQUIRED ON)
    if(CCACHE_PROGRAM)
      set(CMAKE_CUDA_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
    endif()
    set(RGBDS_CUDA ON)
    message(STATUS "RGBDS: CUDA back-end enabled (nvcc ${CMAKE_CUDA_COMPILER_VERSION}, "
                   "architectures ${CMAKE_CUDA_ARCHITECTURES})")
  elseif(_rgbds_cuda_mode STREQUAL "ON")
    message(FATAL_ERROR "RGBDS_WITH_CUDA=ON but no CUDA compiler (nvcc) was found; set CMAKE_CUDA_COMPILER or use AUTO/OFF")
  else()
    message(STATUS "RGBDS: no nvcc found; building the CPU back-end only")
  endif()
endif()

# rgbds_cuda_defaults(TARGET): flags of every CUDA translation unit of the project.
function(rgbds_cuda_defaults target)
  target_compile_options(${target} PRIVATE
    $<$<COMPILE_LANGUAGE:CUDA>:-Xcompiler=-Wall,-Wextra,-Wno-unused-parameter>)
endfunction()
