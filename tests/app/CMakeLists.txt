# End-to-end checks of the command line: synth -> info -> eval on a small sequence, and the exit
# status and one-line message for bad input.
add_test(NAME cli_end_to_end
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE:rgbds_slam>
                 ${CMAKE_CURRENT_BINARY_DIR}/cli_test_work)
set_tests_properties(cli_end_to_end PROPERTIES TIMEOUT 300)
# The shell tests' numeric checks refuse empty and non-numeric values.
add_test(NAME shell_number_checks COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/numbers_test.sh)
# tools/gtest_run.sh (tsan.sh, gpu_check.sh) fails an empty filter and an all-skipped binary.
add_test(NAME gtest_run_checks
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/gtest_run_test.sh ${PROJECT_SOURCE_DIR}
                 $<TARGET_FILE:rgbds_core_tests> "Settings.ReadsTheTrackingKeys")

# The full system (the four threads over one map database) on the synthetic loop.
rgbds_test(rgbds_system_tests
  SOURCES system_test.cc map_store_test.cc
  DEPS rgbds_system rgbds_synth rgbds_eval rgbds_io)
target_include_directories(rgbds_system_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/slam)
# Its longer runs (a loop closed in the Gaussian map, the offline pace): label `long`.
rgbds_test(rgbds_system_long_tests
  SOURCES system_long_test.cc
  DEPS rgbds_system rgbds_synth rgbds_eval rgbds_io
  LABELS long)
target_include_directories(rgbds_system_long_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/slam)

# The command line's progress line (src/app/progress.cc, compiled in: it belongs to the
# executable, not to a library).
rgbds_test(rgbds_progress_tests
  SOURCES progress_test.cc ${PROJECT_SOURCE_DIR}/src/app/progress.cc
  DEPS rgbds_system rgbds_eval CLI11::CLI11 nlohmann_json::nlohmann_json)
target_include_directories(rgbds_progress_tests PRIVATE ${PROJECT_SOURCE_DIR}/src/app)

# `rgbds_slam run` end to end: the run folder, render --map, --load-map, a corrupted map, SIGINT.
add_test(NAME run_end_to_end
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run_test.sh $<TARGET_FILE:rgbds_slam>
                 ${CMAKE_CURRENT_BINARY_DIR}/run_test_work)
set_tests_properties(run_end_to_end PROPERTIES TIMEOUT 600)

# Faults that need root (a tmpfs): a full disk while saving, a read-only output folder, SIGTERM in
# the middle of a run. Skipped (exit 77) where tmpfs cannot be mounted.
add_test(NAME faults
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/faults_test.sh $<TARGET_FILE:rgbds_slam>
                 ${CMAKE_CURRENT_BINARY_DIR}/faults_work)
set_tests_properties(faults PROPERTIES LABELS faults SKIP_RETURN_CODE 77 TIMEOUT 600)

# A corpus of broken inputs (WORK_DIR/cases/<name>/, seeds for the fuzzers), each with its
# expected one-line error or documented recovery, and nothing that existed before changed.
add_test(NAME broken_inputs
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/broken_inputs_test.sh $<TARGET_FILE:rgbds_slam>
                 ${CMAKE_CURRENT_BINARY_DIR}/broken_inputs_work)
set_tests_properties(broken_inputs PROPERTIES LABELS corpus TIMEOUT 600)

# Tracking accuracy on real data: `track --sequential` on ../shared/data/tum_fr1_rpy_250, the ATE
# bounded a little above what it reaches (issue 24). Skipped (exit 77) where the data is absent.
add_test(NAME tum_fr1_rpy_tracking
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/real_data_test.sh $<TARGET_FILE:rgbds_slam>
                 ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/real_data_work)
set_tests_properties(tum_fr1_rpy_tracking PROPERTIES LABELS real-data SKIP_RETURN_CODE 77
                     TIMEOUT 300)
# Tracking on a noise-free scene with non-default intrinsics and soft textures: ATE and Sim(3)
# scale bounded, with a control run that must still show the drift the depth weights fixed.
add_test(NAME soft_scene_tracking
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/soft_scene_test.sh $<TARGET_FILE:rgbds_slam>
                 ${CMAKE_CURRENT_BINARY_DIR}/soft_scene_work)
# Label `long`: tools/sanitize.sh leaves it out (its renderer runs 9x slower under ASan).
set_tests_properties(soft_scene_tracking PROPERTIES LABELS long TIMEOUT 900)
