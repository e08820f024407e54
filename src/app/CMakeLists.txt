# The full system (the four threads over one map database), a library so that tests drive it.
rgbds_library(rgbds_system
  SOURCES system.cc map_store.cc
  PUBLIC_DEPS rgbds_core rgbds_io rgbds_gaussian rgbds_slam_core rgbds_features)

add_executable(rgbds_slam main.cc dataset_arguments.cc progress.cc evaluation_summary.cc
                          command_synth.cc command_eval.cc command_info.cc command_render.cc
                          command_map.cc command_track.cc command_run.cc command_table.cc command_view.cc command_vocab.cc
                          output_folder.cc run_outputs.cc)
target_link_libraries(rgbds_slam PRIVATE rgbds_system rgbds_core rgbds_io rgbds_synth rgbds_eval rgbds_gaussian
                                         rgbds_slam_core rgbds_features rgbds_viewer opencv_imgcodecs
                                         CLI11::CLI11 nlohmann_json::nlohmann_json)
rgbds_target_defaults(rgbds_slam)
set_target_properties(rgbds_slam PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
