# The CUDA back-end (built when RGBDS_CUDA is ON, see cmake/RgbdsCuda.cmake). Kernels only take
# device pointers; the host wrappers that check shapes and upload (the Rasterizer interface, the
# device-resident trainer) are in rgbds_gaussian, which links this target privately.
add_library(rgbds_gaussian_cuda STATIC
  cuda_runtime.cc
  raster_project.cu raster_forward.cu raster_backward.cu
  loss_kernels.cu
  optimizer_kernels.cu)
target_include_directories(rgbds_gaussian_cuda
  PUBLIC ${PROJECT_SOURCE_DIR}/include ${PROJECT_SOURCE_DIR}/src/gaussian)
# Static runtime: a binary built with CUDA still starts (and uses the CPU) where no CUDA toolkit
# is installed; only the driver is needed to use a GPU.
target_link_libraries(rgbds_gaussian_cuda PUBLIC CUDA::cudart_static glm::glm PRIVATE rgbds_core)
rgbds_target_defaults(rgbds_gaussian_cuda)
rgbds_cuda_defaults(rgbds_gaussian_cuda)
# The rasterizer kernels compute every decision-relevant expression with the explicit fma calls
# the CPU back-end also writes (GCC may contract the CPU's other expressions, nvcc would contract
# the kernels' differently): no contraction here, so the only fused operations are the written ones.
set_source_files_properties(raster_forward.cu raster_backward.cu raster_project.cu
                            PROPERTIES COMPILE_OPTIONS --fmad=false)
