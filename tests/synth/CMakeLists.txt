rgbds_test(rgbds_synth_tests
  SOURCES synthetic_sequence_test.cc synthetic_readback_test.cc renderer_test.cc
          sequence_writer_test.cc
  DEPS rgbds_synth rgbds_io opencv_imgcodecs opencv_imgproc opencv_features2d)
# renderer_test.cc and sequence_writer_test.cc test internals through the private headers.
target_include_directories(rgbds_synth_tests PRIVATE ${PROJECT_SOURCE_DIR}/src/synth)
