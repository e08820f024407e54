rgbds_library(rgbds_eval
  SOURCES evaluation_protocol.cc html_report.cc html_text.cc report_images.cc run_evaluation.cc
    run_folder.cc svg_plot.cc timing_summary.cc trajectory_metrics.cc
    trajectory_alignment.cc relative_pose_error.cc trajectory_evaluation.cc
    image_metrics.cc lpips.cc semantic_metrics.cc
  PUBLIC_DEPS rgbds_core rgbds_io nlohmann_json::nlohmann_json
  PRIVATE_DEPS opencv_imgcodecs opencv_imgproc opencv_dnn)
