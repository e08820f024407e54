rgbds_test(rgbds_features_tests
  SOURCES orb_extractor_test.cc brief_pattern_test.cc quad_tree_distribution_test.cc
          feature_matching_test.cc vocabulary_test.cc
  DEPS rgbds_features opencv_imgproc opencv_imgcodecs opencv_features2d)
# The pattern and quad-tree tests reach the module's private headers.
target_include_directories(rgbds_features_tests PRIVATE ${PROJECT_SOURCE_DIR}/src/features)
