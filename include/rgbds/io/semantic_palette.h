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
// The default colours are the PASCAL VOC colour map (the bits of the id spread over the channels
// from the most significant bit down: 1 = (128, 0, 0), 2 = (0, 128, 0), 3 = (128, 128, 0), ...),
// extended to 24 bits, so every id below 2^24 has its own colour and small ids are far apart.
//
// File format (`semantic_palette.txt`, written by `rgbds_slam synth`): one class per line,
// `id r g b [name]` (integers, r g b in 0..255, the name is the rest of the line and may contain
// spaces), '#' starts a comment line. Ids not listed get the default colour. Save() writes every
// id of the palette; Load() gives a palette of size (largest id listed + 1).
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
  // Sets one id, growing the palette (new ids in between get their default colours).
  void Set(int id, const std::array<std::uint8_t, 3>& rgb, const std::string& name = "");
  // The entry of an id in 0..size()-1; throws rgbds::Error otherwise.
  const Entry& at(int id) const;
  // The colour of any id >= 0: its entry, or the default colour beyond size().
  std::array<std::uint8_t, 3> Color(int id) const;

  // CV_16UC1 or CV_8UC1 class ids -> CV_8UC3 RGB colours (throws rgbds::Error for other types).
  cv::Mat Colorize(const cv::Mat& semantic_ids) const;

 private:
  std::vector<Entry> entries_;
};

}  // namespace rgbds
