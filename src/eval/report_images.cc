#include "report_images.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <optional>
#include <set>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "html_text.h"
#include "rgbds/core/error.h"

namespace rgbds {
namespace {

// N of "<prefix>N.<extension>" for one of the render names RunFolder reads.
std::optional<std::size_t> RenderIndex(const std::string& name) {
  static const char* const kPrefixes[] = {"rgb_", "depth_", "semantic_"};
  for (const char* prefix : kPrefixes) {
    const std::string start = prefix;
    if (name.compare(0, start.size(), start) != 0) continue;
    const std::size_t dot = name.find('.', start.size());
    if (dot == std::string::npos || dot == start.size()) return std::nullopt;
    const std::string digits = name.substr(start.size(), dot - start.size());
    if (digits.size() > 12 ||
        !std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; })) {
      return std::nullopt;
    }
    const std::string extension = name.substr(dot);
    const bool known = start == "depth_"
                           ? (extension == ".exr" || extension == ".tiff" || extension == ".png")
                           : extension == ".png";
    if (!known) return std::nullopt;
    return static_cast<std::size_t>(std::stoull(digits));
  }
  return std::nullopt;
}

}  // namespace

std::vector<std::size_t> RenderedFrames(const RunFolder& run, std::size_t frame_count) {
  const std::filesystem::path folder = run.root() / "renders";
  if (!std::filesystem::is_directory(folder)) return {};
  std::set<std::size_t> frames;
  for (const std::filesystem::directory_entry& entry :
       std::filesystem::directory_iterator(folder)) {
    if (!entry.is_regular_file()) continue;
    const std::optional<std::size_t> index = RenderIndex(entry.path().filename().string());
    if (index && *index < frame_count) frames.insert(*index);
  }
  return {frames.begin(), frames.end()};
}

std::vector<std::size_t> EvenlySpaced(const std::vector<std::size_t>& frames, std::size_t count) {
  if (frames.size() <= count) return frames;
  if (count == 0) return {};
  if (count == 1) return {frames.front()};
  std::vector<std::size_t> chosen;
  for (std::size_t k = 0; k < count; ++k) {
    const double position = static_cast<double>(k) * (frames.size() - 1) / (count - 1);
    chosen.push_back(frames[static_cast<std::size_t>(std::lround(position))]);
  }
  return chosen;
}

cv::Mat Downscaled(const cv::Mat& image, int max_width, Resampling resampling) {
  if (image.cols <= max_width) return image;
  const int height = std::max(
      1, static_cast<int>(std::lround(static_cast<double>(image.rows) * max_width / image.cols)));
  cv::Mat scaled;
  cv::resize(image, scaled, cv::Size(max_width, height), 0.0, 0.0,
             resampling == Resampling::kArea ? cv::INTER_AREA : cv::INTER_NEAREST);
  return scaled;
}

DepthRange ValidDepthRange(const cv::Mat& depth_a, const cv::Mat& depth_b) {
  double low = std::numeric_limits<double>::infinity();
  double high = -std::numeric_limits<double>::infinity();
  for (const cv::Mat* depth : {&depth_a, &depth_b}) {
    for (int v = 0; v < depth->rows; ++v) {
      const float* row = depth->ptr<float>(v);
      for (int u = 0; u < depth->cols; ++u) {
        if (!std::isfinite(row[u]) || row[u] <= 0.0f) continue;
        low = std::min(low, static_cast<double>(row[u]));
        high = std::max(high, static_cast<double>(row[u]));
      }
    }
  }
  if (!(low <= high)) return {};
  return {low, high};
}

cv::Mat ColourMappedDepth(const cv::Mat& depth, const DepthRange& range) {
  const double span = std::max(range.high - range.low, 1e-6);
  cv::Mat levels(depth.size(), CV_8UC1);
  cv::Mat valid(depth.size(), CV_8UC1);
  for (int v = 0; v < depth.rows; ++v) {
    const float* row = depth.ptr<float>(v);
    for (int u = 0; u < depth.cols; ++u) {
      const bool has_depth = std::isfinite(row[u]) && row[u] > 0.0f;
      const double t = has_depth ? std::clamp((row[u] - range.low) / span, 0.0, 1.0) : 0.0;
      levels.at<std::uint8_t>(v, u) = static_cast<std::uint8_t>(std::lround(255.0 * t));
      valid.at<std::uint8_t>(v, u) = has_depth ? 255 : 0;
    }
  }
  cv::Mat bgr;
  cv::applyColorMap(levels, bgr, cv::COLORMAP_TURBO);
  cv::Mat rgb(depth.size(), CV_8UC3, cv::Scalar(0, 0, 0));
  cv::Mat coloured;
  cv::cvtColor(bgr, coloured, cv::COLOR_BGR2RGB);
  coloured.copyTo(rgb, valid);
  return rgb;
}

std::vector<std::string> DepthScaleColours(int stops) {
  cv::Mat levels(1, stops, CV_8UC1);
  for (int k = 0; k < stops; ++k) {
    levels.at<std::uint8_t>(0, k) =
        static_cast<std::uint8_t>(std::lround(255.0 * k / std::max(1, stops - 1)));
  }
  cv::Mat bgr;
  cv::applyColorMap(levels, bgr, cv::COLORMAP_TURBO);
  std::vector<std::string> colours;
  for (int k = 0; k < stops; ++k) {
    const cv::Vec3b colour = bgr.at<cv::Vec3b>(0, k);
    colours.push_back(fmt::format("#{:02x}{:02x}{:02x}", colour[2], colour[1], colour[0]));
  }
  return colours;
}

std::string InlinePngImage(const cv::Mat& rgb, const std::string& alt) {
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  std::vector<std::uint8_t> png;
  RGBDS_CHECK(cv::imencode(".png", bgr, png), "report image '{}' ({}x{}): PNG encoding failed", alt,
              rgb.cols, rgb.rows);
  return fmt::format(R"(<img src="data:image/png;base64,{}" width="{}" height="{}" alt="{}">)",
                     Base64Encode(png), rgb.cols, rgb.rows, HtmlEscape(alt));
}

}  // namespace rgbds
