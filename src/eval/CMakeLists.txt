rgbds_library(rgbds_eval
  SOURCES trajectory_metrics.cc
  PUBLIC_DEPS rgbds_core rgbds_io)
