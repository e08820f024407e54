add_subdirectory(optim)

# The map database (and its saved form), geometry, the ORB matcher's searches, local mapper and
# the sequential tracker end to end (the tracker tests render a short synthetic sequence).
rgbds_test(rgbds_slam_tests
  SOURCES geometry_test.cc map_test.cc orb_matcher_test.cc local_mapper_test.cc tracker_test.cc
    loop_closer_test.cc map_folder_test.cc map_database_test.cc dense_depth_test.cc
  DEPS rgbds_slam_core rgbds_synth rgbds_eval rgbds_io nlohmann_json::nlohmann_json Ceres::ceres)
# The Tracking and LocalMapping threads, unit and end to end: their own executable, so that
# tools/tsan.sh builds and runs only these under ThreadSanitizer.
rgbds_test(rgbds_slam_thread_tests
  SOURCES slam_threads_test.cc
  DEPS rgbds_slam_core rgbds_synth rgbds_eval rgbds_io)
# Map consistency for the Gaussians: keyframe corrections from the SLAM back-end reach a
# GaussianMapper as pose updates (its own executable: it links the Gaussian mapping too).
rgbds_test(rgbds_slam_gaussian_tests
  SOURCES gaussian_follow_test.cc
  DEPS rgbds_slam_core rgbds_gaussian rgbds_synth rgbds_eval rgbds_io)
