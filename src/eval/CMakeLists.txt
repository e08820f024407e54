rgbds_library(rgbds_eval
  SOURCES evaluation_protocol.cc run_folder.cc timing_summary.cc trajectory_metrics.cc
  PUBLIC_DEPS rgbds_core rgbds_io
  PRIVATE_DEPS nlohmann_json::nlohmann_json opencv_imgcodecs)
