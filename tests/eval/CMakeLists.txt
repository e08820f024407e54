rgbds_test(rgbds_eval_tests
  SOURCES evaluation_protocol_test.cc run_folder_test.cc timing_summary_test.cc trajectory_metrics_test.cc
  DEPS rgbds_eval opencv_imgcodecs)
