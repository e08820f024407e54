# report.html of a small run opened in headless Chromium: the page renders (its screenshot is
# not blank), its images and plots are in the DOM and the browser logs no console error. Label
# "browser"; skipped (exit 77) where /usr/bin/chromium is absent (tools/install_deps.sh --browser
# installs it).
add_executable(rgbds_screenshot_check screenshot_check.cc)
target_link_libraries(rgbds_screenshot_check PRIVATE opencv_core opencv_imgcodecs)
rgbds_target_defaults(rgbds_screenshot_check)

add_test(NAME report_browser
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/report_browser_test.sh
                 $<TARGET_FILE:rgbds_slam> $<TARGET_FILE:rgbds_screenshot_check>
                 ${CMAKE_CURRENT_BINARY_DIR}/report_browser_work)
set_tests_properties(report_browser PROPERTIES LABELS browser SKIP_RETURN_CODE 77 TIMEOUT 120)

# A Chrome DevTools Protocol client over --remote-debugging-pipe, for tests that drive a page in
# headless Chromium (WebGL2 on SwiftShader), and its own tests. Label "browser"; they skip where
# Chromium is absent.
add_library(rgbds_headless_chromium STATIC headless_chromium.cc)
target_include_directories(rgbds_headless_chromium PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(rgbds_headless_chromium
  PUBLIC nlohmann_json::nlohmann_json opencv_core
  PRIVATE opencv_imgcodecs)
rgbds_target_defaults(rgbds_headless_chromium)
# One source: a unity build gains nothing, and GCC warns (-Wsubobject-linkage) when Impl's fields
# of anonymous-namespace types are compiled outside their own main file.
set_target_properties(rgbds_headless_chromium PROPERTIES UNITY_BUILD OFF)

add_executable(rgbds_headless_chromium_test headless_chromium_test.cc)
target_link_libraries(rgbds_headless_chromium_test
  PRIVATE rgbds_headless_chromium GTest::gmock GTest::gtest GTest::gtest_main)
rgbds_target_defaults(rgbds_headless_chromium_test)
gtest_discover_tests(rgbds_headless_chromium_test DISCOVERY_TIMEOUT 60
                     PROPERTIES LABELS browser TIMEOUT 300)

# The map viewer (`rgbds_slam view`) in headless Chromium, on a small synthetic run the test makes
# once in its work folder: the map is drawn, the semantic switch, "go to keyframe 0" and its PSNR,
# the static export from another server, no console error. One ctest entry (the run is shared by
# its tests); skipped where Chromium is absent. It also writes viewer.png, the README's screenshot.
add_executable(rgbds_viewer_browser_test viewer_browser_test.cc)
target_link_libraries(rgbds_viewer_browser_test
  PRIVATE rgbds_headless_chromium rgbds_viewer rgbds_io PkgConfig::HTTPLIB opencv_imgcodecs
          opencv_imgproc GTest::gtest Threads::Threads)
rgbds_target_defaults(rgbds_viewer_browser_test)
add_test(NAME viewer_browser
         COMMAND rgbds_viewer_browser_test --rgbds_slam=$<TARGET_FILE:rgbds_slam>
                 --work=${CMAKE_CURRENT_BINARY_DIR}/viewer_browser_work)
set_tests_properties(viewer_browser PROPERTIES LABELS browser TIMEOUT 600
                     SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
