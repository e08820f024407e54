#include "rgbds/io/exr_io.h"

#include <memory>
#include <string>

#include <OpenImageIO/imageio.h>

#include "rgbds/core/atomic_file.h"
#include "rgbds/core/error.h"
#include "rgbds/io/image_io.h"

namespace rgbds {

void WriteFloatExr(const std::filesystem::path& path, const cv::Mat& image) {
  const std::string file = path.string();
  RGBDS_CHECK(!image.empty(), "{}: cannot write an empty image", file);
  RGBDS_CHECK(image.type() == CV_32FC1 || image.type() == CV_32FC3,
              "{}: EXR writing takes a 32-bit float image of 1 or 3 channels, got {}", file,
              DescribeImageType(image));
  // OpenImageIO reads the pixels densely packed; a view into a larger Mat is copied first.
  const cv::Mat packed = image.isContinuous() ? image : image.clone();

  std::unique_ptr<OIIO::ImageOutput> output = OIIO::ImageOutput::create(file);
  RGBDS_CHECK(output != nullptr, "{}: cannot write EXR ({})", file, OIIO::geterror());
  OIIO::ImageSpec spec(packed.cols, packed.rows, packed.channels(), OIIO::TypeDesc::FLOAT);
  spec.attribute("compression", "zip");
  RGBDS_CHECK(output->open(file, spec), "{}: cannot write EXR ({}){}", file, output->geterror(),
              DiskFullNote(path));
  const bool written = output->write_image(OIIO::TypeDesc::FLOAT, packed.ptr<float>());
  const std::string write_error = written ? std::string() : output->geterror();
  const bool closed = output->close();
  RGBDS_CHECK(written && closed, "{}: EXR write failed ({}){}", file,
              written ? output->geterror() : write_error, DiskFullNote(path));
}

cv::Mat ReadFloatExr(const std::filesystem::path& path) {
  const std::string file = path.string();
  RGBDS_CHECK(std::filesystem::exists(path), "{}: no such file (expected an EXR image)", file);
  std::unique_ptr<OIIO::ImageInput> input = OIIO::ImageInput::open(file);
  RGBDS_CHECK(input != nullptr, "{}: cannot decode EXR image ({})", file, OIIO::geterror());
  const OIIO::ImageSpec& spec = input->spec();
  RGBDS_CHECK(spec.nchannels == 1 || spec.nchannels >= 3,
              "{}: EXR image has {} channels, expected 1 (depth) or 3 (colour)", file,
              spec.nchannels);
  const int channels = spec.nchannels == 1 ? 1 : 3;
  cv::Mat image(spec.height, spec.width, CV_MAKETYPE(CV_32F, channels));
  RGBDS_CHECK(input->read_image(0, 0, 0, channels, OIIO::TypeDesc::FLOAT, image.ptr<float>()),
              "{}: cannot decode EXR image ({})", file, input->geterror());
  input->close();
  return image;
}

}  // namespace rgbds
