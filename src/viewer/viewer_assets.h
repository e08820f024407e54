#pragma once

#include <string_view>
#include <vector>

namespace rgbds::viewer {

// A file of the viewer page (web/viewer/), built into the binary by cmake/EmbedFiles.cmake.
struct EmbeddedFile {
  const char* path;        // relative to web/viewer/, '/'-separated ("js/main.js")
  std::string_view bytes;  // the file's contents
};

// The page's files: index.html, style.css and js/*.js (tests and documentation excluded).
const std::vector<EmbeddedFile>& EmbeddedFiles();

}  // namespace rgbds::viewer
