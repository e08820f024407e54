include(${PROJECT_SOURCE_DIR}/cmake/RgbdsEmbed.cmake)
rgbds_embed_file(default_vocabulary_source
                 ${PROJECT_SOURCE_DIR}/data/vocabulary/synthetic_k10_l4.rgbvoc
                 default_vocabulary)

rgbds_library(rgbds_features
  SOURCES orb_extractor.cc brief_pattern.cc quad_tree_distribution.cc feature_matching.cc
          vocabulary.cc vocabulary_io.cc vocabulary_text.cc vocabulary_training.cc
          vocabulary_default.cc ${default_vocabulary_source}
  PUBLIC_DEPS rgbds_core opencv_core
  PRIVATE_DEPS opencv_imgproc opencv_features2d OpenMP::OpenMP_CXX)
