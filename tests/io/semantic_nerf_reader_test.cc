#include <thread>

#include <gtest/gtest.h>

#include "dataset_writers.h"
#include "io_test_support.h"
#include "rgbds/io/dataset.h"

namespace rgbds {
namespace {

using namespace rgbds::test;

TEST(SemanticNerfReader, ReadsFramesPosesAndSemantics) {
  TempDir dir;
  WriteSemanticNerf(dir.path(), 3);
  const auto dataset = OpenDataset(dir.path());
  EXPECT_EQ(dataset->layout(), DatasetLayout::kReplicaSemanticNerf);
  ASSERT_EQ(dataset->size(), 3u);
  EXPECT_TRUE(dataset->has_semantics());
  // The 90-degree convention: fx = fy = W/2, cx = (W-1)/2, cy = (H-1)/2.
  EXPECT_EQ(dataset->camera().width(), kWidth);
  EXPECT_EQ(dataset->camera().height(), kHeight);
  EXPECT_EQ(dataset->camera().fx(), 16.0);
  EXPECT_EQ(dataset->camera().fy(), 16.0);
  EXPECT_EQ(dataset->camera().cx(), 15.5);
  EXPECT_EQ(dataset->camera().cy(), 11.5);
  EXPECT_DOUBLE_EQ(dataset->timestamp(2), 2.0 / 30.0);
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(dataset->ground_truth(i).has_value());
    ExpectPoseNear(*dataset->ground_truth(i), TestPose(i), 1e-12);
  }

  const FrameData frame = dataset->Load(2);
  EXPECT_EQ(frame.index, 2u);
  EXPECT_EQ(frame.timestamp, dataset->timestamp(2));
  ASSERT_EQ(frame.rgb.type(), CV_8UC3);
  EXPECT_EQ(frame.rgb.at<cv::Vec3b>(7, 5), TestColour(5, 7, 2));
  ASSERT_EQ(frame.depth.type(), CV_32FC1);
  EXPECT_EQ(frame.depth.at<float>(0, 0), 0.0f);
  EXPECT_EQ(frame.depth.at<float>(7, 5), static_cast<float>(TestDepthValue(5, 7, 2) / 1000.0));
  ASSERT_EQ(frame.semantic_ids.type(), CV_16UC1);
  EXPECT_EQ(frame.semantic_ids.at<std::uint16_t>(3, 9), TestLabel(9, 3, 2));
  ASSERT_EQ(frame.semantic_rgb.type(), CV_8UC3);
  const auto colour = dataset->palette().Color(TestLabel(9, 3, 2));
  EXPECT_EQ(frame.semantic_rgb.at<cv::Vec3b>(3, 9), cv::Vec3b(colour[0], colour[1], colour[2]));
  ASSERT_TRUE(frame.T_world_cam.has_value());
  ExpectPoseNear(*frame.T_world_cam, TestPose(2), 1e-12);
}

TEST(SemanticNerfReader, SortsFrameNumbersNumerically) {
  TempDir dir;
  WriteSemanticNerf(dir.path(), 12, /*semantics=*/false);
  const auto dataset = OpenDataset(dir.path());
  ASSERT_EQ(dataset->size(), 12u);
  EXPECT_FALSE(dataset->has_semantics());
  // rgb_10 sorts after rgb_9, not after rgb_1.
  EXPECT_EQ(dataset->Load(10).rgb.at<cv::Vec3b>(0, 0), TestColour(0, 0, 10));
  EXPECT_EQ(dataset->Load(2).rgb.at<cv::Vec3b>(0, 0), TestColour(0, 0, 2));
  EXPECT_TRUE(dataset->Load(3).semantic_ids.empty());
}

TEST(SemanticNerfReader, UsesPaletteFileAndSixteenBitIds) {
  TempDir dir;
  WriteSemanticNerf(dir.path(), 2);
  WriteLabelPattern(dir / "semantic_class/semantic_class_1.png", kWidth, kHeight, 1, CV_16UC1);
  // Ids 0..7 are in the images: the palette lists two, the others take their default colours.
  WriteText(dir / "semantic_palette.txt", "# id r g b name\n3 11 22 33 chair\n7 1 2 3 lamp\n");
  const auto dataset = OpenDataset(dir.path());
  EXPECT_EQ(dataset->palette().at(3).name, "chair");
  const FrameData frame = dataset->Load(1);
  // Columns 8..11 hold class (2 + 1) % 8 = 3 in frame 1.
  ASSERT_EQ(frame.semantic_ids.at<std::uint16_t>(0, 8), 3);
  EXPECT_EQ(frame.semantic_rgb.at<cv::Vec3b>(0, 8), cv::Vec3b(11, 22, 33));
}

TEST(SemanticNerfReader, SettingsOverrideCameraDepthFactorAndResize) {
  TempDir dir;
  WriteSemanticNerf(dir.path(), 2);
  Settings settings = SettingsWithCamera(PinholeCamera(kWidth, kHeight, 20, 21, 15, 11), 2000.0);
  settings.camera.new_width = kWidth / 2;
  settings.camera.new_height = kHeight / 2;
  settings.camera.fps = 10.0;
  DatasetOpenOptions options;
  options.settings = &settings;
  const auto dataset = OpenDataset(dir.path(), options);
  EXPECT_EQ(dataset->camera().width(), kWidth / 2);
  EXPECT_EQ(dataset->camera().fx(), 10.0);
  EXPECT_DOUBLE_EQ(dataset->timestamp(1), 0.1);
  const FrameData frame = dataset->Load(1);
  EXPECT_EQ(frame.rgb.size(), cv::Size(kWidth / 2, kHeight / 2));
  EXPECT_EQ(frame.depth.size(), cv::Size(kWidth / 2, kHeight / 2));
  EXPECT_EQ(frame.semantic_ids.size(), cv::Size(kWidth / 2, kHeight / 2));
  EXPECT_EQ(frame.semantic_rgb.size(), cv::Size(kWidth / 2, kHeight / 2));
  // Nearest-neighbour depth: every value is one of the stored ones, in metres at 2000 per metre.
  const float value = frame.depth.at<float>(3, 4);
  bool found = false;
  for (int y = 0; y < kHeight && !found; ++y) {
    for (int x = 0; x < kWidth && !found; ++x) {
      found = value == static_cast<float>(TestDepthValue(x, y, 1) / 2000.0);
    }
  }
  EXPECT_TRUE(found) << value;
}

TEST(SemanticNerfReader, BgrFilesPerSettings) {
  TempDir dir;
  WriteSemanticNerf(dir.path(), 1);
  Settings settings = SettingsWithCamera(PinholeCamera(kWidth, kHeight, 16, 16, 15.5, 11.5), 1000);
  settings.camera.rgb_order = false;  // Camera.RGB: 0
  DatasetOpenOptions options;
  options.settings = &settings;
  const cv::Vec3b stored = TestColour(5, 6, 0);
  EXPECT_EQ(OpenDataset(dir.path(), options)->Load(0).rgb.at<cv::Vec3b>(6, 5),
            cv::Vec3b(stored[2], stored[1], stored[0]));
}

TEST(SemanticNerfReader, SettingsCameraOfAnotherSizeIsAnError) {
  TempDir dir;
  WriteSemanticNerf(dir.path(), 2);
  const Settings settings =
      SettingsWithCamera(PinholeCamera(640, 480, 320, 320, 319.5, 239.5), 1000);
  DatasetOpenOptions options;
  options.settings = &settings;
  EXPECT_RGBDS_ERROR(OpenDataset(dir.path(), options),
                     "depth_0.png is 32x24, expected 640x480 (the camera from the settings)");
}

TEST(SemanticNerfReader, MissingFrameInTheMiddle) {
  TempDir dir;
  WriteSemanticNerf(dir.path(), 7);
  std::filesystem::remove(dir / "rgb/rgb_5.png");
  EXPECT_RGBDS_ERROR(OpenDataset(dir.path()),
                     "missing rgb image of frame 5: " + (dir / "rgb/rgb_5.png").string());
  WriteRgbPattern(dir / "rgb/rgb_5.png", kWidth, kHeight, 5);
  std::filesystem::remove(dir / "semantic_class/semantic_class_3.png");
  EXPECT_RGBDS_ERROR(OpenDataset(dir.path()), "semantic_class_3.png does not exist");
}

TEST(SemanticNerfReader, FewerPosesThanFramesIsAnError) {
  TempDir dir;
  WriteSemanticNerf(dir.path(), 3);
  WriteText(dir / "traj_w_c.txt", MatrixLine(TestPose(0)) + MatrixLine(TestPose(1)));
  EXPECT_RGBDS_ERROR(OpenDataset(dir.path()), "traj_w_c.txt has 2 poses, expected at least 3");
  std::filesystem::remove(dir / "traj_w_c.txt");
  EXPECT_RGBDS_ERROR(OpenDataset(dir.path()), "traj_w_c.txt does not exist");
}

TEST(SemanticNerfReader, LoadIsThreadSafe) {
  TempDir dir;
  WriteSemanticNerf(dir.path(), 4);
  const auto dataset = OpenDataset(dir.path());
  std::vector<std::thread> threads;
  std::vector<int> failures(4, 0);
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      for (int repeat = 0; repeat < 10; ++repeat) {
        const std::size_t index = static_cast<std::size_t>((t + repeat) % 4);
        const FrameData frame = dataset->Load(index);
        if (frame.rgb.at<cv::Vec3b>(1, 1) != TestColour(1, 1, static_cast<int>(index))) {
          ++failures[t];
        }
      }
    });
  }
  for (std::thread& thread : threads) thread.join();
  for (int t = 0; t < 4; ++t) EXPECT_EQ(failures[t], 0);
  EXPECT_RGBDS_ERROR(dataset->Load(4), "frame index 4 is out of range");
}

}  // namespace
}  // namespace rgbds
