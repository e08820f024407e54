# Cost functions (against autodiff), pose-only optimisation, local bundle adjustment, essential-
# graph optimisation and 3D-3D rigid registration. Links Ceres directly for the autodiff
# references and reads the module's private headers.
rgbds_test(rgbds_slam_optim_tests
  SOURCES cost_functions_test.cc pose_optimization_test.cc local_bundle_adjustment_test.cc
          relative_pose_cost_test.cc pose_graph_optimization_test.cc rigid_registration_test.cc
  DEPS rgbds_slam_optim Ceres::ceres)
target_include_directories(rgbds_slam_optim_tests PRIVATE ${PROJECT_SOURCE_DIR}/src/slam/optim)
