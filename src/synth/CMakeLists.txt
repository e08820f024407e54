rgbds_library(rgbds_synth
  SOURCES synthetic_sequence.cc
  PUBLIC_DEPS rgbds_core rgbds_io
  PRIVATE_DEPS opencv_imgcodecs OpenMP::OpenMP_CXX)
