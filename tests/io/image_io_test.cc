#include "rgbds/io/image_io.h"

#include <filesystem>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "io_test_support.h"

namespace rgbds {
namespace {

using test::TempDir;
using test::TestColour;
using test::TestDepthValue;
using test::TruncateFile;
using test::WriteDepthPattern;
using test::WriteRgbPattern;

TEST(ImageIo, ReadsRgbInRgbOrder) {
  TempDir dir;
  WriteRgbPattern(dir / "rgb.png", 8, 6, 1);
  const cv::Mat rgb = ReadRgbImage(dir / "rgb.png");
  ASSERT_EQ(rgb.type(), CV_8UC3);
  ASSERT_EQ(rgb.size(), cv::Size(8, 6));
  EXPECT_EQ(rgb.at<cv::Vec3b>(5, 7), TestColour(7, 5, 1));
}

TEST(ImageIo, BgrFilesAreSwapped) {
  TempDir dir;
  WriteRgbPattern(dir / "rgb.png", 8, 6, 1);
  // Camera.RGB: 0 says the data in the file is B, G, R.
  const cv::Mat rgb = ReadRgbImage(dir / "rgb.png", /*stored_rgb=*/false);
  const cv::Vec3b expected = TestColour(7, 5, 1);
  EXPECT_EQ(rgb.at<cv::Vec3b>(5, 7), cv::Vec3b(expected[2], expected[1], expected[0]));
}

TEST(ImageIo, GreyAndAlphaImagesBecomeRgb) {
  TempDir dir;
  cv::Mat grey(4, 4, CV_8UC1, cv::Scalar(77));
  ASSERT_TRUE(cv::imwrite((dir / "grey.png").string(), grey));
  EXPECT_EQ(ReadRgbImage(dir / "grey.png").at<cv::Vec3b>(1, 1), cv::Vec3b(77, 77, 77));
  cv::Mat bgra(4, 4, CV_8UC4, cv::Scalar(10, 20, 30, 255));
  ASSERT_TRUE(cv::imwrite((dir / "alpha.png").string(), bgra));
  EXPECT_EQ(ReadRgbImage(dir / "alpha.png").at<cv::Vec3b>(1, 1), cv::Vec3b(30, 20, 10));
}

TEST(ImageIo, ReadsDepthInMetres) {
  TempDir dir;
  WriteDepthPattern(dir / "depth.png", 8, 6, 2);
  const cv::Mat depth = ReadDepthImage(dir / "depth.png", 1000.0);
  ASSERT_EQ(depth.type(), CV_32FC1);
  EXPECT_EQ(depth.at<float>(0, 0), 0.0f);
  EXPECT_EQ(depth.at<float>(3, 5), static_cast<float>(TestDepthValue(5, 3, 2) / 1000.0));
  const cv::Mat tum = ReadDepthImage(dir / "depth.png", 5000.0);
  EXPECT_EQ(tum.at<float>(3, 5), static_cast<float>(TestDepthValue(5, 3, 2) / 5000.0));
}

TEST(ImageIo, InvalidDepthValueBecomesMissing) {
  TempDir dir;
  cv::Mat stored = (cv::Mat_<std::uint16_t>(1, 3) << 65535, 1500, 0);
  ASSERT_TRUE(cv::imwrite((dir / "d.png").string(), stored));
  const cv::Mat depth = ReadDepthImage(dir / "d.png", 1000.0, 65535);
  EXPECT_EQ(depth.at<float>(0, 0), 0.0f);
  EXPECT_EQ(depth.at<float>(0, 1), 1.5f);
  EXPECT_EQ(depth.at<float>(0, 2), 0.0f);
  EXPECT_EQ(ReadDepthImage(dir / "d.png", 6553.5).at<float>(0, 0), 10.0f);
}

TEST(ImageIo, DepthOfWrongTypeIsAnError) {
  TempDir dir;
  ASSERT_TRUE(cv::imwrite((dir / "eight.png").string(), cv::Mat(4, 4, CV_8UC1, cv::Scalar(9))));
  EXPECT_RGBDS_ERROR(ReadDepthImage(dir / "eight.png", 1000.0),
                     "eight.png is 8-bit single-channel, expected 16-bit single-channel");
  ASSERT_TRUE(cv::imwrite((dir / "colour.png").string(), cv::Mat(4, 4, CV_8UC3, cv::Scalar(9))));
  EXPECT_RGBDS_ERROR(ReadDepthImage(dir / "colour.png", 1000.0),
                     "depth image " + (dir / "colour.png").string() +
                         " is 8-bit 3-channel, expected 16-bit single-channel");
  ASSERT_TRUE(cv::imwrite((dir / "colour16.png").string(), cv::Mat(4, 4, CV_16UC3, cv::Scalar(9))));
  EXPECT_RGBDS_ERROR(ReadDepthImage(dir / "colour16.png", 1000.0), "is 16-bit 3-channel");
}

TEST(ImageIo, MissingTruncatedAndNonImageFiles) {
  TempDir dir;
  EXPECT_RGBDS_ERROR(ReadRgbImage(dir / "absent.png"), "absent.png does not exist");
  WriteRgbPattern(dir / "cut.png", 64, 48, 0);
  TruncateFile(dir / "cut.png");
  EXPECT_RGBDS_ERROR(
      ReadRgbImage(dir / "cut.png"),
      "cannot decode rgb image " + (dir / "cut.png").string() + " (truncated or not an image)");
  WriteDepthPattern(dir / "cut_depth.png", 64, 48, 0);
  TruncateFile(dir / "cut_depth.png");
  EXPECT_RGBDS_ERROR(ReadDepthImage(dir / "cut_depth.png", 1000.0), "cut_depth.png");
  WriteRgbPattern(dir / "cut.jpg", 64, 48, 0);
  TruncateFile(dir / "cut.jpg", 0.6);
  EXPECT_RGBDS_ERROR(ReadRgbImage(dir / "cut.jpg"), "cut.jpg (truncated JPEG");
  test::WriteText(dir / "text.png", "not an image");
  EXPECT_RGBDS_ERROR(ReadRgbImage(dir / "text.png"), "text.png (truncated or not an image)");
  test::WriteText(dir / "empty.png", "");
  EXPECT_RGBDS_ERROR(ReadRgbImage(dir / "empty.png"), "empty.png (the file is empty)");
}

TEST(ImageIo, LabelsOfEightAndSixteenBits) {
  TempDir dir;
  test::WriteLabelPattern(dir / "l8.png", 16, 4, 1, CV_8UC1);
  test::WriteLabelPattern(dir / "l16.png", 16, 4, 1, CV_16UC1);
  for (const char* name : {"l8.png", "l16.png"}) {
    const cv::Mat ids = ReadLabelImage(dir / name);
    ASSERT_EQ(ids.type(), CV_16UC1);
    EXPECT_EQ(ids.at<std::uint16_t>(2, 9), test::TestLabel(9, 2, 1)) << name;
  }
  ASSERT_TRUE(cv::imwrite((dir / "c.png").string(), cv::Mat(4, 4, CV_8UC3, cv::Scalar(1))));
  EXPECT_RGBDS_ERROR(ReadLabelImage(dir / "c.png"), "c.png is 8-bit 3-channel");
}

TEST(ImageIo, WritersRoundTrip) {
  TempDir dir;
  cv::Mat rgb(3, 4, CV_8UC3, cv::Scalar(10, 20, 30));
  WriteRgbImage(dir / "rgb.png", rgb);
  EXPECT_EQ(ReadRgbImage(dir / "rgb.png").at<cv::Vec3b>(2, 3), cv::Vec3b(10, 20, 30));
  cv::Mat depth = (cv::Mat_<float>(1, 4) << 1.5f, 0.0f, -1.0f, 100.0f);
  WriteDepthImage(dir / "depth.png", depth, 1000.0);
  const cv::Mat read = ReadDepthImage(dir / "depth.png", 1000.0);
  EXPECT_EQ(read.at<float>(0, 0), 1.5f);
  EXPECT_EQ(read.at<float>(0, 1), 0.0f);
  EXPECT_EQ(read.at<float>(0, 2), 0.0f);  // negative: missing
  EXPECT_EQ(read.at<float>(0, 3), 0.0f);  // beyond 65.535 m at 1000 per metre: missing
  EXPECT_RGBDS_ERROR(WriteRgbImage(dir / "no_such_folder" / "x.png", rgb), "x.png");
  cv::Mat labels = (cv::Mat_<std::uint16_t>(1, 3) << 0, 7, 1234);
  WriteLabelImage(dir / "labels.png", labels);
  const cv::Mat labels_read = ReadLabelImage(dir / "labels.png");
  EXPECT_EQ(labels_read.at<std::uint16_t>(0, 1), 7);
  EXPECT_EQ(labels_read.at<std::uint16_t>(0, 2), 1234);
  EXPECT_RGBDS_ERROR(WriteLabelImage(dir / "bad.png", rgb), "expected 8- or 16-bit");
}

TEST(ImageIo, AFailedWriteLeavesTheEarlierFileWhole) {
  TempDir dir;
  const cv::Mat earlier(3, 4, CV_8UC3, cv::Scalar(10, 20, 30));
  WriteRgbImage(dir / "rgb.png", earlier);
  // A folder where the temporary file would go: the write fails after encoding.
  std::filesystem::create_directory(dir / "rgb.png.tmp");
  const cv::Mat later(3, 4, CV_8UC3, cv::Scalar(1, 2, 3));
  EXPECT_RGBDS_ERROR(WriteRgbImage(dir / "rgb.png", later), "rgb.png");
  EXPECT_EQ(ReadRgbImage(dir / "rgb.png").at<cv::Vec3b>(2, 3), cv::Vec3b(10, 20, 30));
  std::filesystem::remove(dir / "rgb.png.tmp");
  // An extension OpenCV cannot encode is refused before anything is written.
  EXPECT_RGBDS_ERROR(WriteRgbImage(dir / "rgb.xyz", later), "cannot encode as '.xyz'");
  EXPECT_FALSE(std::filesystem::exists(dir / "rgb.xyz"));
  EXPECT_FALSE(std::filesystem::exists(dir / "rgb.xyz.tmp"));
  WriteRgbImage(dir / "rgb.png", later);
  EXPECT_EQ(ReadRgbImage(dir / "rgb.png").at<cv::Vec3b>(2, 3), cv::Vec3b(1, 2, 3));
  EXPECT_FALSE(std::filesystem::exists(dir / "rgb.png.tmp"));
}

}  // namespace
}  // namespace rgbds
