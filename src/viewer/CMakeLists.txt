# The browser viewer: the page of web/viewer/ built into the library (no file beside the binary,
# no network at run time), the run folder converted for it, and a loopback HTTP server.
set(viewer_web_root ${PROJECT_SOURCE_DIR}/web/viewer)
file(GLOB_RECURSE viewer_web_files CONFIGURE_DEPENDS RELATIVE ${viewer_web_root}
     ${viewer_web_root}/*.html ${viewer_web_root}/*.css ${viewer_web_root}/js/*.js)
list(SORT viewer_web_files)
set(viewer_assets_cc ${CMAKE_CURRENT_BINARY_DIR}/viewer_assets.cc)
list(TRANSFORM viewer_web_files PREPEND ${viewer_web_root}/ OUTPUT_VARIABLE viewer_web_paths)
add_custom_command(
  OUTPUT ${viewer_assets_cc}
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${viewer_assets_cc} -DROOT=${viewer_web_root}
          "-DFILES=${viewer_web_files}" -P ${PROJECT_SOURCE_DIR}/cmake/EmbedFiles.cmake
  DEPENDS ${viewer_web_paths} ${PROJECT_SOURCE_DIR}/cmake/EmbedFiles.cmake
  COMMENT "Embedding the viewer page (${viewer_web_root})"
  VERBATIM)

rgbds_library(rgbds_viewer
  SOURCES viewer_site.cc viewer_server.cc ${viewer_assets_cc}
  PUBLIC_DEPS rgbds_core rgbds_io rgbds_gaussian nlohmann_json::nlohmann_json
  PRIVATE_DEPS rgbds_eval rgbds_slam_core opencv_imgcodecs opencv_imgproc PkgConfig::HTTPLIB
    Threads::Threads)
# viewer_assets.h beside the sources; ply_header.h, the PLY header parser of rgbds_gaussian.
target_include_directories(rgbds_viewer PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
                                                ${PROJECT_SOURCE_DIR}/src/gaussian)
