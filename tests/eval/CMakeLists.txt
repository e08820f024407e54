rgbds_test(rgbds_eval_tests
  SOURCES evaluation_protocol_test.cc run_evaluation_test.cc run_folder_test.cc timing_summary_test.cc trajectory_metrics_test.cc
    trajectory_alignment_test.cc relative_pose_error_test.cc trajectory_evaluation_test.cc
    image_metrics_test.cc lpips_test.cc onnx_test_model.cc semantic_metrics_test.cc
    html_report_test.cc
  DEPS rgbds_eval opencv_imgcodecs)
