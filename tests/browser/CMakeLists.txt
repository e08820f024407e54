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
