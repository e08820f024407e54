#include "rgbds/io/semantic_palette.h"

#include <algorithm>
#include <cstdio>
#include <memory>

#include <fmt/format.h>
#include <opencv2/core.hpp>

#include "rgbds/core/error.h"
#include "text_lines.h"

namespace rgbds {
namespace {

// Lowest bit of each channel from the highest bits of the id: the PASCAL VOC colour map for ids
// below 256, extended to 24 bits so that every id up to 2^24 - 1 gets its own colour. Consecutive
// ids differ in the most significant bits, which is what keeps small ids far apart.
std::array<std::uint8_t, 3> GeneratedColor(int id) {
  unsigned red = 0, green = 0, blue = 0;
  unsigned bits = static_cast<unsigned>(id);
  for (int shift = 7; shift >= 0; --shift) {
    red |= (bits & 1u) << shift;
    green |= ((bits >> 1) & 1u) << shift;
    blue |= ((bits >> 2) & 1u) << shift;
    bits >>= 3;
  }
  return {static_cast<std::uint8_t>(red), static_cast<std::uint8_t>(green),
          static_cast<std::uint8_t>(blue)};
}

int ParseChannel(const std::string& field, const std::filesystem::path& path, int line) {
  const double value =
      io_internal::ParseNumber(field, path, line, "a colour channel 0..255 (id r g b name)");
  RGBDS_CHECK(value >= 0.0 && value <= 255.0 && value == static_cast<int>(value),
              "{}:{}: colour channel '{}' is not an integer in 0..255", path.string(), line, field);
  return static_cast<int>(value);
}

}  // namespace

SemanticPalette SemanticPalette::Default(int num_classes) {
  RGBDS_CHECK(num_classes >= 1 && num_classes <= (1 << 24),
              "semantic palette size {} is out of range, expected 1..16777216", num_classes);
  SemanticPalette palette;
  palette.entries_.resize(static_cast<std::size_t>(num_classes));
  for (int id = 0; id < num_classes; ++id) palette.entries_[id].rgb = GeneratedColor(id);
  return palette;
}

SemanticPalette SemanticPalette::Load(const std::filesystem::path& path) {
  SemanticPalette palette;
  for (const io_internal::TextLine& line : io_internal::ReadTextLines(path, "semantic palette")) {
    RGBDS_CHECK(line.fields.size() >= 4, "{}:{}: found {} fields, expected 'id r g b [name]'",
                path.string(), line.number, line.fields.size());
    const double id = io_internal::ParseNumber(line.fields[0], path, line.number, "a class id");
    RGBDS_CHECK(id >= 0.0 && id < (1 << 24) && id == static_cast<int>(id),
                "{}:{}: class id '{}' is not an integer in 0..16777215", path.string(), line.number,
                line.fields[0]);
    const std::array<std::uint8_t, 3> rgb = {
        static_cast<std::uint8_t>(ParseChannel(line.fields[1], path, line.number)),
        static_cast<std::uint8_t>(ParseChannel(line.fields[2], path, line.number)),
        static_cast<std::uint8_t>(ParseChannel(line.fields[3], path, line.number))};
    std::string name;
    for (std::size_t i = 4; i < line.fields.size(); ++i) {
      if (!name.empty()) name += ' ';
      name += line.fields[i];
    }
    palette.Set(static_cast<int>(id), rgb, name);
  }
  return palette;
}

void SemanticPalette::Save(const std::filesystem::path& path) const {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> file(std::fopen(path.c_str(), "w"), &std::fclose);
  RGBDS_CHECK(file != nullptr, "cannot write semantic palette {} (cannot open the file)",
              path.string());
  fmt::print(file.get(), "# semantic palette: id r g b [name]\n");
  for (int id = 0; id < size(); ++id) {
    const Entry& entry = entries_[id];
    fmt::print(file.get(), "{} {} {} {}{}{}\n", id, entry.rgb[0], entry.rgb[1], entry.rgb[2],
               entry.name.empty() ? "" : " ", entry.name);
  }
  RGBDS_CHECK(std::fflush(file.get()) == 0 && !std::ferror(file.get()),
              "cannot write semantic palette {} (write error)", path.string());
}

void SemanticPalette::Set(int id, const std::array<std::uint8_t, 3>& rgb, const std::string& name) {
  RGBDS_CHECK(id >= 0 && id < (1 << 24), "semantic class id {} is out of range 0..16777215", id);
  while (size() <= id) entries_.push_back({GeneratedColor(size()), ""});
  entries_[id] = {rgb, name};
}

const SemanticPalette::Entry& SemanticPalette::at(int id) const {
  RGBDS_CHECK(id >= 0 && id < size(), "semantic class id {} is not in the palette (ids 0..{})", id,
              size() - 1);
  return entries_[id];
}

std::array<std::uint8_t, 3> SemanticPalette::Color(int id) const {
  RGBDS_CHECK(id >= 0, "semantic class id {} is negative", id);
  return id < size() ? entries_[id].rgb : GeneratedColor(id);
}

cv::Mat SemanticPalette::Colorize(const cv::Mat& semantic_ids) const {
  RGBDS_CHECK(semantic_ids.channels() == 1 &&
                  (semantic_ids.depth() == CV_16U || semantic_ids.depth() == CV_8U),
              "semantic ids must be CV_16UC1 or CV_8UC1, got OpenCV type {}", semantic_ids.type());
  cv::Mat colours(semantic_ids.size(), CV_8UC3);
  if (semantic_ids.empty()) return colours;
  double max_id = 0.0;
  cv::minMaxLoc(semantic_ids, nullptr, &max_id);
  // One table lookup per pixel; the table only spans the ids present.
  std::vector<cv::Vec3b> table(static_cast<std::size_t>(max_id) + 1);
  for (std::size_t id = 0; id < table.size(); ++id) {
    const std::array<std::uint8_t, 3> rgb = Color(static_cast<int>(id));
    table[id] = cv::Vec3b(rgb[0], rgb[1], rgb[2]);
  }
  const bool sixteen_bit = semantic_ids.depth() == CV_16U;
  for (int row = 0; row < semantic_ids.rows; ++row) {
    cv::Vec3b* out = colours.ptr<cv::Vec3b>(row);
    if (sixteen_bit) {
      const std::uint16_t* ids = semantic_ids.ptr<std::uint16_t>(row);
      for (int col = 0; col < semantic_ids.cols; ++col) out[col] = table[ids[col]];
    } else {
      const std::uint8_t* ids = semantic_ids.ptr<std::uint8_t>(row);
      for (int col = 0; col < semantic_ids.cols; ++col) out[col] = table[ids[col]];
    }
  }
  return colours;
}

}  // namespace rgbds
