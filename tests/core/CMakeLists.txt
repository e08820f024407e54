rgbds_test(rgbds_core_tests
  SOURCES atomic_file_test.cc binary_file_test.cc camera_test.cc pose_test.cc settings_test.cc
  DEPS rgbds_core)
