# Sources of the module, one line per engineer's area (model/rasterizer; losses/pyramid/optimiser;
# PLY I/O).
rgbds_library(rgbds_gaussian
  SOURCES
    gaussian_model.cc
  PUBLIC_DEPS rgbds_core rgbds_io
  PRIVATE_DEPS OpenMP::OpenMP_CXX)
