rgbds_library(rgbds_features
  SOURCES orb_extractor.cc brief_pattern.cc quad_tree_distribution.cc feature_matching.cc
  PUBLIC_DEPS rgbds_core opencv_core
  PRIVATE_DEPS opencv_imgproc opencv_features2d)
