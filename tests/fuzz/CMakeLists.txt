# libFuzzer targets (clang only: -DRGBDS_BUILD_FUZZERS=ON, which tools/sanitize.sh sets together
# with AddressSanitizer and UndefinedBehaviorSanitizer): the settings parser, the PLY reader, the
# trajectory readers, the map-database loader and the vocabulary loader. tools/sanitize.sh runs
# each for a short time with seeds generated from the project's own outputs.
foreach(target settings ply trajectory map_database vocabulary)
  add_executable(rgbds_fuzz_${target} ${target}_fuzz.cc)
  target_link_options(rgbds_fuzz_${target} PRIVATE -fsanitize=fuzzer)
  rgbds_target_defaults(rgbds_fuzz_${target})
endforeach()
target_link_libraries(rgbds_fuzz_settings PRIVATE rgbds_core)
target_link_libraries(rgbds_fuzz_ply PRIVATE rgbds_gaussian)
target_link_libraries(rgbds_fuzz_trajectory PRIVATE rgbds_io)
target_link_libraries(rgbds_fuzz_map_database PRIVATE rgbds_slam_core rgbds_gaussian)
target_link_libraries(rgbds_fuzz_vocabulary PRIVATE rgbds_features)
