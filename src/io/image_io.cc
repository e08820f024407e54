#include "rgbds/io/image_io.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "rgbds/core/atomic_file.h"
#include "rgbds/core/error.h"

namespace rgbds {
namespace {

std::vector<std::uint8_t> ReadFileBytes(const std::filesystem::path& path,
                                        const std::string& role) {
  std::error_code error;
  RGBDS_CHECK(std::filesystem::is_regular_file(path, error), "missing {}: {} does not exist", role,
              path.string());
  std::ifstream stream(path, std::ios::binary);
  RGBDS_CHECK(stream.good(), "cannot read {} {}", role, path.string());
  std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(stream)),
                                  std::istreambuf_iterator<char>());
  RGBDS_CHECK(!stream.bad(), "cannot read {} {} (I/O error)", role, path.string());
  return bytes;
}

// libjpeg decodes a truncated JPEG with a warning and grey rows instead of failing, so truncation
// is detected from the missing end-of-image marker. Entropy-coded data stuffs every 0xFF byte, so
// FF D9 near the end can only be the marker itself.
bool IsTruncatedJpeg(const std::vector<std::uint8_t>& bytes) {
  if (bytes.size() < 2 || bytes[0] != 0xFF || bytes[1] != 0xD8) return false;
  const std::size_t tail = std::min<std::size_t>(bytes.size(), 256);
  for (std::size_t i = bytes.size() - tail; i + 1 < bytes.size(); ++i) {
    if (bytes[i] == 0xFF && bytes[i + 1] == 0xD9) return false;
  }
  return true;
}

}  // namespace

std::string DescribeImageType(const cv::Mat& image) {
  std::string depth;
  switch (image.depth()) {
    case CV_8U:
      depth = "8-bit";
      break;
    case CV_8S:
      depth = "8-bit signed";
      break;
    case CV_16U:
      depth = "16-bit";
      break;
    case CV_16S:
      depth = "16-bit signed";
      break;
    case CV_32S:
      depth = "32-bit integer";
      break;
    case CV_32F:
      depth = "32-bit float";
      break;
    case CV_64F:
      depth = "64-bit float";
      break;
    default:
      depth = "16-bit float";
      break;
  }
  const int channels = image.channels();
  return channels == 1 ? depth + " single-channel" : fmt::format("{} {}-channel", depth, channels);
}

cv::Mat ReadImageUnchanged(const std::filesystem::path& path, const std::string& role) {
  const std::vector<std::uint8_t> bytes = ReadFileBytes(path, role);
  RGBDS_CHECK(!bytes.empty(), "cannot decode {} {} (the file is empty)", role, path.string());
  RGBDS_CHECK(!IsTruncatedJpeg(bytes),
              "cannot decode {} {} (truncated JPEG: no end-of-image marker)", role, path.string());
  cv::Mat image;
  try {
    image = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& exception) {
    ThrowError("cannot decode {} {} ({})", role, path.string(), exception.what());
  }
  RGBDS_CHECK(!image.empty(), "cannot decode {} {} (truncated or not an image)", role,
              path.string());
  return image;
}

cv::Mat ReadRgbImage(const std::filesystem::path& path, bool stored_rgb) {
  const cv::Mat stored = ReadImageUnchanged(path, "rgb image");
  RGBDS_CHECK(stored.depth() == CV_8U &&
                  (stored.channels() == 1 || stored.channels() == 3 || stored.channels() == 4),
              "rgb image {} is {}, expected 8-bit colour (3-channel)", path.string(),
              DescribeImageType(stored));
  // OpenCV decodes to B, G, R order; a file whose data is BGR (Camera.RGB: 0) therefore decodes
  // to R, G, B already.
  cv::Mat rgb;
  switch (stored.channels()) {
    case 1:
      cv::cvtColor(stored, rgb, cv::COLOR_GRAY2RGB);
      break;
    case 3:
      if (stored_rgb) {
        cv::cvtColor(stored, rgb, cv::COLOR_BGR2RGB);
      } else {
        rgb = stored;
      }
      break;
    default:
      cv::cvtColor(stored, rgb, stored_rgb ? cv::COLOR_BGRA2RGB : cv::COLOR_BGRA2BGR);
      break;
  }
  return rgb;
}

cv::Mat ReadDepthImage(const std::filesystem::path& path, double depth_factor,
                       std::uint16_t invalid_value) {
  RGBDS_CHECK(std::isfinite(depth_factor) && depth_factor > 0.0,
              "reading depth image {}: depth factor {} must be positive", path.string(),
              depth_factor);
  const cv::Mat stored = ReadImageUnchanged(path, "depth image");
  RGBDS_CHECK(stored.type() == CV_16UC1, "depth image {} is {}, expected 16-bit single-channel",
              path.string(), DescribeImageType(stored));
  cv::Mat metres(stored.size(), CV_32FC1);
  for (int row = 0; row < stored.rows; ++row) {
    const std::uint16_t* values = stored.ptr<std::uint16_t>(row);
    float* out = metres.ptr<float>(row);
    for (int col = 0; col < stored.cols; ++col) {
      const std::uint16_t value = values[col];
      const bool missing = value == 0 || (invalid_value != 0 && value == invalid_value);
      out[col] = missing ? 0.0f : static_cast<float>(value / depth_factor);
    }
  }
  return metres;
}

cv::Mat ReadLabelImage(const std::filesystem::path& path) {
  const cv::Mat stored = ReadImageUnchanged(path, "semantic image");
  RGBDS_CHECK(stored.type() == CV_8UC1 || stored.type() == CV_16UC1,
              "semantic image {} is {}, expected 8- or 16-bit single-channel class ids",
              path.string(), DescribeImageType(stored));
  if (stored.type() == CV_16UC1) return stored;
  cv::Mat ids;
  stored.convertTo(ids, CV_16U);
  return ids;
}

namespace {

// Encodes in memory, then writes through a temporary file and a rename (WriteFileAtomically): a
// failed write (a full disk) leaves an earlier file of that name whole, and libpng never writes
// the file itself (it printed "libpng error: Write Error" to stderr beside our error line).
// cv::imencode reports failure by a false return or an exception, depending on the codec.
void WriteImageFile(const std::filesystem::path& path, const cv::Mat& image, const char* what) {
  const std::string extension = path.extension().string();
  std::vector<std::uint8_t> encoded;
  bool ok = false;
  std::string detail;
  try {
    ok = !extension.empty() && cv::imencode(extension, image, encoded);
  } catch (const cv::Exception& exception) {
    detail = " (OpenCV: " + exception.err + ")";
  }
  RGBDS_CHECK(ok, "cannot write {} {}: cannot encode as '{}'{}, expected .png, .jpg or .tiff", what,
              path.string(), extension, detail);
  WriteFileAtomically(path, [&](std::ostream& out) {
    out.write(reinterpret_cast<const char*>(encoded.data()),
              static_cast<std::streamsize>(encoded.size()));
  });
}

}  // namespace

void WriteRgbImage(const std::filesystem::path& path, const cv::Mat& rgb) {
  RGBDS_CHECK(rgb.type() == CV_8UC3, "cannot write {}: image is {}, expected 8-bit 3-channel RGB",
              path.string(), DescribeImageType(rgb));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  WriteImageFile(path, bgr, "image");
}

void WriteDepthImage(const std::filesystem::path& path, const cv::Mat& depth_metres,
                     double depth_factor) {
  RGBDS_CHECK(depth_metres.type() == CV_32FC1,
              "cannot write depth image {}: image is {}, expected 32-bit float single-channel",
              path.string(), DescribeImageType(depth_metres));
  RGBDS_CHECK(std::isfinite(depth_factor) && depth_factor > 0.0,
              "cannot write depth image {}: depth factor {} must be positive", path.string(),
              depth_factor);
  cv::Mat stored(depth_metres.size(), CV_16UC1);
  for (int row = 0; row < depth_metres.rows; ++row) {
    const float* metres = depth_metres.ptr<float>(row);
    std::uint16_t* out = stored.ptr<std::uint16_t>(row);
    for (int col = 0; col < depth_metres.cols; ++col) {
      const double value = std::round(static_cast<double>(metres[col]) * depth_factor);
      const bool representable = std::isfinite(value) && value > 0.0 && value <= 65535.0;
      out[col] = representable ? static_cast<std::uint16_t>(value) : 0;
    }
  }
  WriteImageFile(path, stored, "depth image");
}

void WriteLabelImage(const std::filesystem::path& path, const cv::Mat& class_ids) {
  RGBDS_CHECK(class_ids.type() == CV_8UC1 || class_ids.type() == CV_16UC1,
              "cannot write label image {}: image is {}, expected 8- or 16-bit single-channel",
              path.string(), DescribeImageType(class_ids));
  WriteImageFile(path, class_ids, "label image");
}

}  // namespace rgbds
