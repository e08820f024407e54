rgbds_test(rgbds_gaussian_tests
  SOURCES
    gaussian_model_test.cc
  DEPS rgbds_gaussian)
