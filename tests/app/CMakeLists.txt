# End-to-end checks of the command line: synth -> info -> eval on a small sequence, and the exit
# status and one-line message for bad input.
add_test(NAME cli_end_to_end
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE:rgbds_slam>
                 ${CMAKE_CURRENT_BINARY_DIR}/cli_test_work)
set_tests_properties(cli_end_to_end PROPERTIES TIMEOUT 300)
