# libFuzzer targets (clang only: -DRGBDS_BUILD_FUZZERS=ON, which tools/sanitize.sh sets together
# with AddressSanitizer and UndefinedBehaviorSanitizer): the settings parser, the PLY reader, the
# trajectory readers, the map-database loader and the vocabulary loader. tools/sanitize.sh runs
# each for a short time with seeds generated from the project's own outputs.
#
# libFuzzer's coverage instrumentation (every comparison traced) goes on the parsers' own sources
# only, not on the whole build: the same libraries run the test suite under ASan + UBSan, and the
# renderer, rasterizer and tracker ran about twice as slowly with it. These files are compiled on
# their own (outside the unity batches) with -fsanitize=fuzzer-no-link.
set(rgbds_fuzzed_sources
  src/core/settings.cc
  src/gaussian/gaussian_ply.cc src/gaussian/ply_header.cc src/gaussian/gaussian_map_io.cc
  src/io/trajectory_io.cc src/io/text_lines.cc
  src/slam/map_database.cc src/slam/map_folder.cc
  src/features/vocabulary.cc src/features/vocabulary_io.cc src/features/vocabulary_text.cc)
foreach(source ${rgbds_fuzzed_sources})
  get_filename_component(folder ${PROJECT_SOURCE_DIR}/${source} DIRECTORY)
  set_source_files_properties(${PROJECT_SOURCE_DIR}/${source} DIRECTORY ${folder}
    PROPERTIES COMPILE_OPTIONS -fsanitize=fuzzer-no-link SKIP_UNITY_BUILD_INCLUSION ON)
endforeach()

foreach(target settings ply trajectory map_database vocabulary)
  add_executable(rgbds_fuzz_${target} ${target}_fuzz.cc)
  target_compile_options(rgbds_fuzz_${target} PRIVATE -fsanitize=fuzzer-no-link)
  target_link_options(rgbds_fuzz_${target} PRIVATE -fsanitize=fuzzer)
  rgbds_target_defaults(rgbds_fuzz_${target})
endforeach()
target_link_libraries(rgbds_fuzz_settings PRIVATE rgbds_core)
target_link_libraries(rgbds_fuzz_ply PRIVATE rgbds_gaussian)
target_link_libraries(rgbds_fuzz_trajectory PRIVATE rgbds_io)
target_link_libraries(rgbds_fuzz_map_database PRIVATE rgbds_slam_core rgbds_gaussian)
target_link_libraries(rgbds_fuzz_vocabulary PRIVATE rgbds_features)
