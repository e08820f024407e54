rgbds_test(rgbds_eval_tests
  SOURCES trajectory_metrics_test.cc
  DEPS rgbds_eval)
