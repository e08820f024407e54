rgbds_library(rgbds_core
  SOURCES atomic_file.cc camera.cc logging.cc pose.cc settings.cc thread_priority.cc
  PUBLIC_DEPS Eigen3::Eigen opencv_core fmt::fmt spdlog::spdlog
  PRIVATE_DEPS yaml-cpp)
