rgbds_library(rgbds_io
  SOURCES dataset.cc semantic_palette.cc trajectory_io.cc
  PUBLIC_DEPS rgbds_core opencv_core
  PRIVATE_DEPS opencv_imgcodecs opencv_imgproc nlohmann_json::nlohmann_json)
