#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace rgbds {

// Colours (and optional names) of semantic class ids. Id 0 is void and black.
//
// File format (`semantic_palette.txt`, written by `rgbds_slam synth`): one class per line,
// `id r g b name`, '#' starts a comment. Ids not listed get the default colour.
class SemanticPalette {
 public:
  struct Entry {
    std::array<std::uint8_t, 3> rgb{};
    std::string name;
  };

  // The deterministic default palette: well-separated colours for ids 1..num_classes-1.
  static SemanticPalette Default(int num_classes = 256);
  // Throws rgbds::Error naming the file and line for a malformed file.
  static SemanticPalette Load(const std::filesystem::path& path);
  void Save(const std::filesystem::path& path) const;

  int size() const { return static_cast<int>(entries_.size()); }
  void Set(int id, const std::array<std::uint8_t, 3>& rgb, const std::string& name = "");
  const Entry& at(int id) const;
  std::array<std::uint8_t, 3> Color(int id) const;

  // CV_16UC1 class ids -> CV_8UC3 RGB colours.
  cv::Mat Colorize(const cv::Mat& semantic_ids) const;

 private:
  std::vector<Entry> entries_;
};

}  // namespace rgbds
