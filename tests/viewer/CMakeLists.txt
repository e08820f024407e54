# The viewer's site (conversion of a run folder, export) and its HTTP server (loopback binding,
# path traversal); the page itself is tested in a browser by tests/browser.
rgbds_test(rgbds_viewer_tests
  SOURCES viewer_site_test.cc viewer_server_test.cc
  DEPS rgbds_viewer rgbds_synth rgbds_io rgbds_gaussian opencv_imgcodecs opencv_imgproc)
target_include_directories(rgbds_viewer_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/io
                                                      ${PROJECT_SOURCE_DIR}/tests/eval)

# The page's JavaScript modules (sorting, camera maths, file decoding) under Node's own test
# runner: optional, like the page's tooling, and skipped with a message without Node.js.
find_program(RGBDS_NODE NAMES node nodejs)
if(RGBDS_NODE)
  file(GLOB viewer_js_tests CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/web/viewer/test/*.test.mjs)
  add_test(NAME viewer_js_unit COMMAND ${RGBDS_NODE} --test ${viewer_js_tests})
  set_tests_properties(viewer_js_unit PROPERTIES LABELS viewer TIMEOUT 120)
else()
  message(STATUS "Node.js not found: the viewer's JavaScript unit tests (ctest viewer_js_unit) are "
                 "skipped; the viewer itself needs no Node.js")
endif()

# `rgbds_slam view` on the command line: export, refusals, serving, SIGINT / SIGTERM.
add_test(NAME view_cli
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/view_cli_test.sh $<TARGET_FILE:rgbds_slam>
                 ${CMAKE_CURRENT_BINARY_DIR}/view_cli_work)
set_tests_properties(view_cli PROPERTIES TIMEOUT 300)
