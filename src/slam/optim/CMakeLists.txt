rgbds_library(rgbds_slam_optim
  SOURCES rgbd_observation.cc pose_optimization.cc local_bundle_adjustment.cc
          pose_graph_optimization.cc rigid_registration.cc dense_depth_alignment.cc
  PUBLIC_DEPS rgbds_core Eigen3::Eigen
  PRIVATE_DEPS Ceres::ceres)
