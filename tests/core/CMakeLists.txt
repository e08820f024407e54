rgbds_test(rgbds_core_tests
  SOURCES camera_test.cc pose_test.cc settings_test.cc
  DEPS rgbds_core)
