# Google Benchmark programs (figures, not tests).
add_executable(rgbds_rasterizer_benchmark rasterizer_benchmark.cc)
target_link_libraries(rgbds_rasterizer_benchmark PRIVATE rgbds_gaussian rgbds_synth rgbds_io
                      benchmark::benchmark OpenMP::OpenMP_CXX)
# The benchmark reads the CPU back-end's private header for its stats.
target_include_directories(rgbds_rasterizer_benchmark PRIVATE ${PROJECT_SOURCE_DIR}/src/gaussian)
rgbds_target_defaults(rgbds_rasterizer_benchmark)

add_executable(rgbds_training_benchmark training_benchmark.cc)
target_link_libraries(rgbds_training_benchmark PRIVATE rgbds_gaussian benchmark::benchmark)
rgbds_target_defaults(rgbds_training_benchmark)

add_executable(rgbds_mapper_benchmark mapper_benchmark.cc)
target_link_libraries(rgbds_mapper_benchmark PRIVATE rgbds_gaussian rgbds_synth rgbds_io
                      benchmark::benchmark)
rgbds_target_defaults(rgbds_mapper_benchmark)

add_executable(rgbds_mapping_curve mapping_curve.cc)
target_link_libraries(rgbds_mapping_curve PRIVATE rgbds_gaussian rgbds_eval rgbds_io CLI11::CLI11)
rgbds_target_defaults(rgbds_mapping_curve)

add_executable(rgbds_orb_benchmark orb_benchmark.cc)
target_link_libraries(rgbds_orb_benchmark PRIVATE rgbds_features rgbds_synth rgbds_io CLI11::CLI11
                      opencv_imgproc opencv_imgcodecs opencv_features2d)
target_compile_definitions(rgbds_orb_benchmark PRIVATE RGBDS_SHARED_DATA="${RGBDS_SHARED_DATA}")
rgbds_target_defaults(rgbds_orb_benchmark)

add_executable(rgbds_optim_benchmark optim_benchmark.cc)
target_link_libraries(rgbds_optim_benchmark PRIVATE rgbds_slam_optim benchmark::benchmark)
rgbds_target_defaults(rgbds_optim_benchmark)

add_executable(rgbds_tracking_benchmark tracking_benchmark.cc)
target_link_libraries(rgbds_tracking_benchmark PRIVATE rgbds_slam_core rgbds_eval rgbds_io CLI11::CLI11
                      opencv_imgproc opencv_features2d)
rgbds_target_defaults(rgbds_tracking_benchmark)

add_executable(rgbds_vocabulary_benchmark vocabulary_benchmark.cc)
target_link_libraries(rgbds_vocabulary_benchmark PRIVATE rgbds_features rgbds_synth rgbds_io
                      benchmark::benchmark opencv_imgproc)
rgbds_target_defaults(rgbds_vocabulary_benchmark)

add_executable(rgbds_place_recognition place_recognition.cc)
target_link_libraries(rgbds_place_recognition PRIVATE rgbds_slam_core rgbds_features rgbds_io
                      CLI11::CLI11 nlohmann_json::nlohmann_json)
rgbds_target_defaults(rgbds_place_recognition)

# The CUDA back-end against the CPU one (tools/gpu_check.sh runs it on a GPU machine).
if(RGBDS_CUDA)
  add_executable(rgbds_cuda_benchmark cuda_benchmark.cc)
  # Only the libraries it uses (tools/gpu_bundle.sh carries them; see tests/gaussian's note on
  # libfmt's position).
  target_link_libraries(rgbds_cuda_benchmark PRIVATE -Wl,--no-as-needed
                        $<TARGET_LINKER_FILE:fmt::fmt> -Wl,--as-needed rgbds_gaussian
                        rgbds_gaussian_cuda CLI11::CLI11 nlohmann_json::nlohmann_json)
  target_link_options(rgbds_cuda_benchmark PRIVATE -Wl,--as-needed)
  target_include_directories(rgbds_cuda_benchmark PRIVATE ${PROJECT_SOURCE_DIR}/src/gaussian)
  rgbds_target_defaults(rgbds_cuda_benchmark)
endif()

# The browser viewer on a large map in headless Chromium (frame and sort times); needs the test
# tree's DevTools client, so it is built with the tests.
if(TARGET rgbds_headless_chromium)
  add_executable(rgbds_viewer_benchmark viewer_benchmark.cc)
  target_link_libraries(rgbds_viewer_benchmark PRIVATE rgbds_headless_chromium rgbds_viewer
                        rgbds_gaussian rgbds_io CLI11::CLI11)
  rgbds_target_defaults(rgbds_viewer_benchmark)
endif()
