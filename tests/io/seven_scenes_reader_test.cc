#include <gtest/gtest.h>

#include "dataset_writers.h"
#include "io_test_support.h"
#include "rgbds/io/dataset.h"

namespace rgbds {
namespace {

using namespace rgbds::test;

TEST(SevenScenesReader, ReadsFramesWithPublishedIntrinsics) {
  TempDir dir;
  WriteSevenScenes(dir / "seq-01", 3);
  const auto dataset = OpenDataset(dir / "seq-01");
  EXPECT_EQ(dataset->layout(), DatasetLayout::kSevenScenes);
  ASSERT_EQ(dataset->size(), 3u);
  EXPECT_EQ(dataset->camera().fx(), 585.0);
  EXPECT_EQ(dataset->camera().fy(), 585.0);
  EXPECT_EQ(dataset->camera().cx(), 320.0);
  EXPECT_EQ(dataset->camera().cy(), 240.0);
  EXPECT_DOUBLE_EQ(dataset->timestamp(2), 2.0 / 30.0);
  ExpectPoseNear(*dataset->ground_truth(1), TestPose(1), 1e-12);
  const FrameData frame = dataset->Load(1);
  EXPECT_EQ(frame.rgb.at<cv::Vec3b>(10, 20), TestColour(20, 10, 1));
  EXPECT_EQ(frame.depth.at<float>(5, 5), 1.001f);
  EXPECT_EQ(frame.depth.at<float>(1, 2), 0.0f);  // 65535: invalid
  EXPECT_EQ(frame.depth.at<float>(1, 3), 0.0f);
}

TEST(SevenScenesReader, FpsFromSettings) {
  TempDir dir;
  WriteSevenScenes(dir.path(), 2);
  Settings settings;  // no camera: only the frame rate matters here
  settings.camera.fps = 15.0;
  DatasetOpenOptions options;
  options.settings = &settings;
  EXPECT_DOUBLE_EQ(OpenDataset(dir.path(), options)->timestamp(1), 1.0 / 15.0);
}

TEST(SevenScenesReader, NonFinitePoseIsAnError) {
  TempDir dir;
  WriteSevenScenes(dir.path(), 2);
  WriteText(dir / "frame-000001.pose.txt", "1 0 0 0\n0 1 0 0\n0 0 1 nan\n0 0 0 1\n");
  EXPECT_RGBDS_ERROR(OpenDataset(dir.path()), "frame-000001.pose.txt: pose has non-finite");
}

}  // namespace
}  // namespace rgbds
