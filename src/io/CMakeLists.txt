rgbds_library(rgbds_io
  SOURCES
    association.cc
    dataset.cc
    exr_io.cc
    file_sequence_dataset.cc
    image_io.cc
    numbered_files.cc
    replica_nice_reader.cc
    scannet_reader.cc
    semantic_nerf_reader.cc
    semantic_palette.cc
    seven_scenes_reader.cc
    sgs_reader.cc
    text_lines.cc
    trajectory_io.cc
    tum_reader.cc
    undistortion.cc
  PUBLIC_DEPS rgbds_core opencv_core
  PRIVATE_DEPS opencv_imgcodecs opencv_imgproc nlohmann_json::nlohmann_json fmt::fmt spdlog::spdlog
    OpenImageIO::OpenImageIO)
