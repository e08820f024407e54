#include "rgbds/eval/run_folder.h"

#include <cmath>
#include <fstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "rgbds/core/error.h"
#include "rgbds/io/exr_io.h"
#include "rgbds/io/image_io.h"

namespace rgbds {
namespace {

std::optional<double> OptionalNumber(const nlohmann::json& json, const char* key,
                                     const std::filesystem::path& path) {
  if (!json.contains(key) || json[key].is_null()) return std::nullopt;
  RGBDS_CHECK(json[key].is_number(), "{}: '{}' is {}, expected a number", path.string(), key,
              json[key].dump());
  return json[key].get<double>();
}

std::vector<MappingTimelineSample> ReadMappingTimeline(const nlohmann::json& values,
                                                       const std::filesystem::path& path) {
  RGBDS_CHECK(values.is_array(),
              "{}: 'mapping_timeline' is {}, expected an array of {{\"seconds\", \"frames\", "
              "\"keyframes\", \"gaussians\", \"iterations\"}} objects",
              path.string(), values.dump().substr(0, 40));
  std::vector<MappingTimelineSample> timeline;
  for (std::size_t k = 0; k < values.size(); ++k) {
    const nlohmann::json& entry = values[k];
    RGBDS_CHECK(entry.is_object(), "{}: 'mapping_timeline' entry {} is {}, expected an object",
                path.string(), k, entry.dump().substr(0, 40));
    const auto field = [&](const char* key) {
      RGBDS_CHECK(entry.contains(key), "{}: 'mapping_timeline' entry {} has no '{}'", path.string(),
                  k, key);
      const nlohmann::json& value = entry[key];
      RGBDS_CHECK(
          value.is_number() && std::isfinite(value.get<double>()) && value.get<double>() >= 0.0,
          "{}: 'mapping_timeline' entry {}: '{}' is {}, expected a non-negative number",
          path.string(), k, key, value.dump().substr(0, 40));
      return value.get<double>();
    };
    MappingTimelineSample sample;
    sample.seconds = field("seconds");
    sample.frames = field("frames");
    sample.keyframes = field("keyframes");
    sample.gaussians = field("gaussians");
    sample.iterations = field("iterations");
    RGBDS_CHECK(timeline.empty() || sample.seconds >= timeline.back().seconds,
                "{}: 'mapping_timeline' entry {} is at {} s, before entry {} at {} s, expected "
                "the samples in time order",
                path.string(), k, sample.seconds, k - 1, timeline.back().seconds);
    timeline.push_back(sample);
  }
  return timeline;
}

RunTiming ReadTiming(const std::filesystem::path& path) {
  std::ifstream file(path);
  RGBDS_CHECK(static_cast<bool>(file), "{}: cannot open the timing file", path.string());
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(file);
  } catch (const nlohmann::json::exception& error) {
    ThrowError("{}: not valid JSON ({})", path.string(), error.what());
  }
  RGBDS_CHECK(json.is_object(), "{}: expected a JSON object of timing figures", path.string());
  RunTiming timing;
  if (json.contains("tracking_ms")) {
    const nlohmann::json& values = json["tracking_ms"];
    RGBDS_CHECK(values.is_array(), "{}: 'tracking_ms' is {}, expected an array of milliseconds",
                path.string(), values.dump().substr(0, 40));
    for (const nlohmann::json& value : values) {
      RGBDS_CHECK(value.is_number() && value.get<double>() >= 0.0,
                  "{}: 'tracking_ms' holds {}, expected non-negative numbers", path.string(),
                  value.dump());
      timing.tracking_ms.push_back(value.get<double>());
    }
  }
  timing.mapping_iterations = OptionalNumber(json, "mapping_iterations", path);
  timing.mapping_seconds = OptionalNumber(json, "mapping_seconds", path);
  timing.keyframes_mapped = OptionalNumber(json, "keyframes_mapped", path);
  timing.frames = OptionalNumber(json, "frames", path);
  timing.wall_seconds = OptionalNumber(json, "wall_seconds", path);
  timing.peak_memory_mb = OptionalNumber(json, "peak_memory_mb", path);
  if (json.contains("exposure") && !json["exposure"].is_null()) {
    const nlohmann::json& exposure = json["exposure"];
    RGBDS_CHECK(exposure.is_string() &&
                    (exposure == "off" || exposure == "global" || exposure == "channel"),
                "{}: 'exposure' is {}, expected \"off\", \"global\" or \"channel\"", path.string(),
                exposure.dump());
    timing.exposure = exposure.get<std::string>();
  }
  if (json.contains("mapping_timeline") && !json["mapping_timeline"].is_null()) {
    timing.mapping_timeline = ReadMappingTimeline(json["mapping_timeline"], path);
  }
  return timing;
}

}  // namespace

RunFolder RunFolder::Read(const std::filesystem::path& root) {
  RGBDS_CHECK(std::filesystem::is_directory(root), "{}: no such run folder", root.string());
  RunFolder run;
  run.root_ = root;
  const std::filesystem::path trajectory = root / "trajectory.txt";
  RGBDS_CHECK(std::filesystem::is_regular_file(trajectory),
              "{}: no trajectory file (expected the TUM-format trajectory of the run)",
              trajectory.string());
  run.trajectory_ = ReadTumTrajectory(trajectory);
  RGBDS_CHECK(!run.trajectory_.empty(), "{}: the trajectory holds no poses", trajectory.string());
  if (std::filesystem::is_regular_file(root / "keyframes.txt")) {
    run.keyframes_ = ReadTumTrajectory(root / "keyframes.txt");
  }
  if (std::filesystem::is_regular_file(root / "timing.json")) {
    run.timing_ = ReadTiming(root / "timing.json");
  }
  return run;
}

cv::Mat RunFolder::LoadRgbRender(std::size_t index) const {
  const std::filesystem::path path = root_ / "renders" / fmt::format("rgb_{}.png", index);
  if (!std::filesystem::exists(path)) return {};
  return ReadRgbImage(path);
}

cv::Mat RunFolder::LoadDepthRender(std::size_t index, double png_depth_factor) const {
  const std::filesystem::path exr = root_ / "renders" / fmt::format("depth_{}.exr", index);
  if (std::filesystem::exists(exr)) {
    const cv::Mat depth = ReadFloatExr(exr);
    RGBDS_CHECK(depth.type() == CV_32FC1, "depth render {} has 3 channels, expected one (metres)",
                exr.string());
    return depth;
  }
  const std::filesystem::path tiff = root_ / "renders" / fmt::format("depth_{}.tiff", index);
  if (std::filesystem::exists(tiff)) {
    cv::Mat depth = ReadImageUnchanged(tiff, "depth render");
    RGBDS_CHECK(depth.type() == CV_32FC1,
                "depth render {} is {}, expected 32-bit float single-channel metres", tiff.string(),
                DescribeImageType(depth));
    return depth;
  }
  const std::filesystem::path png = root_ / "renders" / fmt::format("depth_{}.png", index);
  if (std::filesystem::exists(png)) return ReadDepthImage(png, png_depth_factor);
  return {};
}

cv::Mat RunFolder::LoadSemanticRender(std::size_t index) const {
  const std::filesystem::path path = root_ / "renders" / fmt::format("semantic_{}.png", index);
  if (!std::filesystem::exists(path)) return {};
  return ReadRgbImage(path);
}

}  // namespace rgbds
