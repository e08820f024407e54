#include <gtest/gtest.h>

#include "dataset_writers.h"
#include "io_test_support.h"
#include "rgbds/io/dataset.h"

namespace rgbds {
namespace {

using namespace rgbds::test;

TEST(SgsReader, NeedsSettingsWithCamera) {
  TempDir dir;
  WriteSgs(dir.path(), 2);
  EXPECT_EQ(DetectLayout(dir.path()), DatasetLayout::kReplicaSgs);
  EXPECT_RGBDS_ERROR(OpenDataset(dir.path()),
                     "SGS-SLAM layout needs a settings file with camera intrinsics");
  Settings dataset_only;
  DatasetOpenOptions options;
  options.settings = &dataset_only;
  EXPECT_RGBDS_ERROR(OpenDataset(dir.path(), options),
                     "SGS-SLAM layout needs a settings file with camera intrinsics");
}

TEST(SgsReader, DepthFactorAndCameraFromSettings) {
  TempDir dir;
  WriteSgs(dir.path(), 3);
  const Settings settings =
      SettingsWithCamera(PinholeCamera(kWidth, kHeight, 20, 20, 15.5, 11.5), 6553.5);
  DatasetOpenOptions options;
  options.settings = &settings;
  const auto dataset = OpenDataset(dir.path(), options);
  EXPECT_EQ(dataset->layout(), DatasetLayout::kReplicaSgs);
  ASSERT_EQ(dataset->size(), 3u);
  EXPECT_TRUE(dataset->has_semantics());
  EXPECT_EQ(dataset->camera().fx(), 20.0);
  ExpectPoseNear(*dataset->ground_truth(1), TestPose(1), 1e-12);
  const FrameData frame = dataset->Load(2);
  EXPECT_EQ(frame.rgb.at<cv::Vec3b>(3, 4), TestColour(4, 3, 2));
  EXPECT_EQ(frame.depth.at<float>(3, 4), static_cast<float>(TestDepthValue(4, 3, 2) / 6553.5));
  EXPECT_EQ(frame.semantic_ids.at<std::uint16_t>(3, 20), TestLabel(20, 3, 2));
}

TEST(SgsReader, MissingDepthInTheMiddle) {
  TempDir dir;
  WriteSgs(dir.path(), 4);
  std::filesystem::remove(dir / "depths/depth000002.png");
  const Settings settings =
      SettingsWithCamera(PinholeCamera(kWidth, kHeight, 20, 20, 15.5, 11.5), 1000);
  DatasetOpenOptions options;
  options.settings = &settings;
  EXPECT_RGBDS_ERROR(
      OpenDataset(dir.path(), options),
      "missing depth image of frame 2: " + (dir / "depths/depth000002.png").string());
}

}  // namespace
}  // namespace rgbds
