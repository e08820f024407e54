# Optimisation problems (Ceres): plain-data inputs, no map access; one file per problem.
add_subdirectory(optim)

rgbds_library(rgbds_slam_core
  SOURCES
    map_point.cc keyframe.cc frame.cc map.cc
    orb_matcher.cc triangulation.cc
    tracker.cc local_mapper.cc slam_threads.cc
    bundle_window.cc global_bundle_adjustment.cc
    keyframe_database.cc loop_closer.cc
    map_folder.cc map_database.cc dense_depth_sampler.cc
  PUBLIC_DEPS rgbds_core rgbds_io rgbds_features rgbds_slam_optim opencv_core
  PRIVATE_DEPS opencv_imgproc opencv_calib3d nlohmann_json::nlohmann_json)
