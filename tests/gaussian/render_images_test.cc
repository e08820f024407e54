#include "rgbds/gaussian/render_images.h"

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <OpenImageIO/imageio.h>
#include <fmt/format.h>
#include <gtest/gtest.h>

#include "rgbds/core/error.h"
#include "rgbds/io/exr_io.h"
#include "rgbds/io/image_io.h"

namespace rgbds {
namespace {

class RenderImagesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const ::testing::TestInfo* test = ::testing::UnitTest::GetInstance()->current_test_info();
    folder_ = std::filesystem::temp_directory_path() /
              fmt::format("rgbds_render_images_{}_{}", test->name(), static_cast<long>(::getpid()));
    std::filesystem::remove_all(folder_);
    std::filesystem::create_directories(folder_);
  }
  void TearDown() override {
    std::error_code ignored;
    std::filesystem::remove_all(folder_, ignored);
  }

  std::filesystem::path folder_;
};

// A 3x2 render whose pixels exercise the depth rule: alpha above, at and below 0.5.
RenderOutput MakeOutput() {
  RenderOutput output;
  output.rgb.Reset(3, 2, 3, 0.25f);
  output.semantic.Reset(3, 2, 3, 0.0f);
  output.depth.Reset(3, 2, 1);
  output.alpha.Reset(3, 2, 1);
  const float alpha[6] = {1.0f, 0.6f, 0.5f, 0.2f, 0.0f, 0.9f};
  const float depth[6] = {2.0f, 1.2f, 1.0f, 0.3f, 0.0f, 4.5f};
  for (int i = 0; i < 6; ++i) {
    output.alpha.data[i] = alpha[i];
    output.depth.data[i] = depth[i];
  }
  output.rgb.at(0, 0, 0) = 1.5f;   // clamped to 255
  output.rgb.at(1, 0, 0) = -0.1f;  // clamped to 0
  output.rgb.at(2, 0, 0) = 0.5f;   // 127.5 rounds to 128
  output.rgb.at(0, 1, 2) = std::numeric_limits<float>::quiet_NaN();
  output.semantic.at(2, 1, 1) = 1.0f;
  return output;
}

TEST_F(RenderImagesTest, DepthIsNormalisedWhereAlphaExceedsOneHalf) {
  const cv::Mat depth = NormalisedDepthMetres(MakeOutput());
  ASSERT_EQ(depth.type(), CV_32FC1);
  ASSERT_EQ(depth.size(), cv::Size(3, 2));
  EXPECT_EQ(depth.at<float>(0, 0), 2.0f);
  EXPECT_FLOAT_EQ(depth.at<float>(0, 1), 2.0f);  // 1.2 / 0.6
  EXPECT_EQ(depth.at<float>(0, 2), 0.0f);        // alpha exactly 0.5: not above the threshold
  EXPECT_EQ(depth.at<float>(1, 0), 0.0f);
  EXPECT_EQ(depth.at<float>(1, 1), 0.0f);
  EXPECT_FLOAT_EQ(depth.at<float>(1, 2), 5.0f);  // 4.5 / 0.9
}

TEST_F(RenderImagesTest, ColourIsClampedAndRounded) {
  const cv::Mat rgb = ToRgb8(MakeOutput().rgb);
  ASSERT_EQ(rgb.type(), CV_8UC3);
  EXPECT_EQ(rgb.at<cv::Vec3b>(0, 0), cv::Vec3b(255, 0, 128));
  EXPECT_EQ(rgb.at<cv::Vec3b>(0, 1), cv::Vec3b(64, 64, 64));  // 0.25 * 255 = 63.75
  EXPECT_EQ(rgb.at<cv::Vec3b>(1, 2)[0], 0);                   // NaN
}

TEST_F(RenderImagesTest, TheDefaultsLeaveOutTheFloatDepth) {
  WriteRenderedFrame(folder_, 3, MakeOutput(), 5000.0);
  for (const char* name : {"rgb_3.png", "depth_3.png", "semantic_3.png"}) {
    EXPECT_TRUE(std::filesystem::exists(folder_ / name)) << name;
  }
  EXPECT_FALSE(std::filesystem::exists(folder_ / "depth_3.exr"));
  WriteRenderedFrame(folder_, 4, MakeOutput(), 5000.0, RenderedFiles{false, /*semantic=*/false});
  EXPECT_TRUE(std::filesystem::exists(folder_ / "rgb_4.png"));
  EXPECT_FALSE(std::filesystem::exists(folder_ / "semantic_4.png"));
}

TEST_F(RenderImagesTest, WritesTheFourImagesOfAFrame) {
  const RenderOutput output = MakeOutput();
  WriteRenderedFrame(folder_, 12, output, 5000.0, RenderedFiles{/*depth_exr=*/true, true});
  for (const char* name : {"rgb_12.png", "depth_12.png", "depth_12.exr", "semantic_12.png"}) {
    EXPECT_TRUE(std::filesystem::exists(folder_ / name)) << name;
  }
  const cv::Mat expected_depth = NormalisedDepthMetres(output);
  const cv::Mat png_depth = ReadDepthImage(folder_ / "depth_12.png", 5000.0);
  for (int y = 0; y < 2; ++y) {
    for (int x = 0; x < 3; ++x) {
      EXPECT_NEAR(png_depth.at<float>(y, x), expected_depth.at<float>(y, x), 0.5 / 5000.0);
    }
  }
  EXPECT_EQ(cv::norm(ReadFloatExr(folder_ / "depth_12.exr"), expected_depth, cv::NORM_INF), 0.0);
  const cv::Mat semantic = ReadRgbImage(folder_ / "semantic_12.png");
  EXPECT_EQ(semantic.at<cv::Vec3b>(1, 1), cv::Vec3b(0, 0, 255));
  EXPECT_EQ(semantic.at<cv::Vec3b>(0, 0), cv::Vec3b(0, 0, 0));
  const cv::Mat rgb = ReadRgbImage(folder_ / "rgb_12.png");
  EXPECT_EQ(rgb.at<cv::Vec3b>(0, 0), cv::Vec3b(255, 0, 128));
}

TEST_F(RenderImagesTest, ExrRoundTripKeepsFloatDepthExactly) {
  cv::Mat depth(37, 53, CV_32FC1);
  for (int y = 0; y < depth.rows; ++y) {
    for (int x = 0; x < depth.cols; ++x) {
      depth.at<float>(y, x) = (x + 1) * 0.0137f + y * 1.234567f;  // not 16-bit representable
    }
  }
  depth.at<float>(3, 4) = 0.0f;
  depth.at<float>(5, 6) = 1234.5f;  // beyond a 16-bit PNG's 13.1 m at 5000 per metre
  const std::filesystem::path path = folder_ / "depth.exr";
  WriteFloatExr(path, depth);

  // Read with OpenImageIO directly: the file is a standard one-channel float EXR.
  std::unique_ptr<OIIO::ImageInput> input = OIIO::ImageInput::open(path.string());
  ASSERT_NE(input, nullptr) << OIIO::geterror();
  const OIIO::ImageSpec& spec = input->spec();
  EXPECT_EQ(spec.width, 53);
  EXPECT_EQ(spec.height, 37);
  ASSERT_EQ(spec.nchannels, 1);
  EXPECT_EQ(spec.format, OIIO::TypeDesc::FLOAT);
  EXPECT_EQ(std::string(input->format_name()), "openexr");
  std::vector<float> pixels(53 * 37);
  ASSERT_TRUE(input->read_image(0, 0, 0, 1, OIIO::TypeDesc::FLOAT, pixels.data()));
  input->close();
  for (int y = 0; y < depth.rows; ++y) {
    for (int x = 0; x < depth.cols; ++x) {
      ASSERT_EQ(pixels[y * 53 + x], depth.at<float>(y, x)) << x << "," << y;
    }
  }
  EXPECT_EQ(cv::norm(ReadFloatExr(path), depth, cv::NORM_INF), 0.0);
}

TEST_F(RenderImagesTest, ExrErrorsNameTheFile) {
  const std::filesystem::path path = folder_ / "bad.exr";
  try {
    WriteFloatExr(path, cv::Mat(2, 2, CV_8UC1, cv::Scalar(0)));
    ADD_FAILURE() << "expected rgbds::Error";
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find(path.string()), std::string::npos) << error.what();
  }
  const std::filesystem::path absent = folder_ / "absent.exr";
  try {
    ReadFloatExr(absent);
    ADD_FAILURE() << "expected rgbds::Error";
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find(absent.string()), std::string::npos) << error.what();
  }
}

}  // namespace
}  // namespace rgbds
