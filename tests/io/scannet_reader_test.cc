#include <gtest/gtest.h>

#include "dataset_writers.h"
#include "io_test_support.h"
#include "rgbds/io/dataset.h"

namespace rgbds {
namespace {

using namespace rgbds::test;

TEST(ScanNetReader, ReadsDepthIntrinsicsResizesColourAndSkipsInfPoses) {
  TempDir dir;
  WriteScanNet(dir.path(), 3, /*labels=*/false);
  const auto dataset = OpenDataset(dir.path());
  EXPECT_EQ(dataset->layout(), DatasetLayout::kScanNet);
  ASSERT_EQ(dataset->size(), 3u);
  EXPECT_FALSE(dataset->has_semantics());
  EXPECT_EQ(dataset->camera().width(), kWidth);
  EXPECT_EQ(dataset->camera().height(), kHeight);
  EXPECT_EQ(dataset->camera().fx(), 28.5);
  EXPECT_EQ(dataset->camera().fy(), 29.5);
  EXPECT_EQ(dataset->camera().cx(), 15.25);
  EXPECT_EQ(dataset->camera().cy(), 11.75);
  // Frame numbers 0, 10, 20 at 30 Hz.
  EXPECT_DOUBLE_EQ(dataset->timestamp(2), 20.0 / 30.0);
  ExpectPoseNear(*dataset->ground_truth(0), TestPose(0), 1e-12);
  EXPECT_FALSE(dataset->ground_truth(1).has_value());
  ExpectPoseNear(*dataset->ground_truth(2), TestPose(2), 1e-12);

  const FrameData frame = dataset->Load(2);
  ASSERT_EQ(frame.rgb.size(), cv::Size(kWidth, kHeight));
  // INTER_AREA at 1/2 averages each 2x2 block of the colour image.
  const cv::Vec3b a = TestColour(8, 6, 2), b = TestColour(9, 7, 2);
  EXPECT_EQ(frame.rgb.at<cv::Vec3b>(3, 4)[0], a[0]);
  EXPECT_NEAR(frame.rgb.at<cv::Vec3b>(3, 4)[1], (a[1] + b[1]) / 2.0, 1.0);
  EXPECT_NEAR(frame.rgb.at<cv::Vec3b>(3, 4)[2], (a[2] + b[2]) / 2.0, 1.0);
  EXPECT_EQ(frame.depth.at<float>(3, 4), static_cast<float>(TestDepthValue(4, 3, 2) / 1000.0));
  EXPECT_FALSE(dataset->Load(1).T_world_cam.has_value());
}

TEST(ScanNetReader, MapsLabelsToNyu40ThroughTheTsv) {
  TempDir dir;
  WriteScanNet(dir.path(), 2);
  // ScanNet ids 1..8 -> NYU40 ids 10 * id; id 5 has no nyu40id (void).
  std::string tsv = "id\traw_category\tcategory\tcount\tnyu40id\tnyu40class\n";
  for (int id = 1; id <= 8; ++id) {
    tsv += id == 5 ? fmt::format("{}\tthing\tthing\t3\t\t\n", id)
                   : fmt::format("{}\tthing\tthing\t3\t{}\tclass\n", id, 10 * id);
  }
  WriteText(dir / "scannetv2-labels.combined.tsv", tsv);
  const auto dataset = OpenDataset(dir.path());
  ASSERT_TRUE(dataset->has_semantics());
  const FrameData frame = dataset->Load(1);
  ASSERT_EQ(frame.semantic_ids.size(), cv::Size(kWidth, kHeight));
  for (const int x : {1, 5, 9, 13, 17, 21}) {
    const int scannet_id = TestLabel(x, 2, 1) + 1;
    EXPECT_EQ(frame.semantic_ids.at<std::uint16_t>(2, x), scannet_id == 5 ? 0 : 10 * scannet_id)
        << x;
  }
  EXPECT_EQ(frame.semantic_rgb.size(), cv::Size(kWidth, kHeight));
}

TEST(ScanNetReader, LabelMapFromSettingsAndRawIdsWithout) {
  TempDir dir;
  WriteScanNet(dir / "scans" / "scene0000_00", 2);
  const auto raw = OpenDataset(dir / "scans" / "scene0000_00");
  EXPECT_EQ(raw->Load(0).semantic_ids.at<std::uint16_t>(0, 0), TestLabel(0, 0, 0) + 1);

  WriteText(dir / "labels.tsv", "nyu40id\tid\n7\t1\n");
  Settings settings;
  settings.dataset.scannet_label_map = (dir / "labels.tsv").string();
  DatasetOpenOptions options;
  options.settings = &settings;
  const auto mapped = OpenDataset(dir / "scans" / "scene0000_00", options);
  EXPECT_EQ(mapped->Load(0).semantic_ids.at<std::uint16_t>(0, 0), 7);  // id 1 -> 7
  EXPECT_EQ(mapped->Load(0).semantic_ids.at<std::uint16_t>(0, 4), 0);  // id 2: not listed

  settings.dataset.scannet_label_map = "absent.tsv";
  EXPECT_RGBDS_ERROR(OpenDataset(dir / "scans" / "scene0000_00", options),
                     "missing ScanNet label map");
  WriteText(dir / "bad.tsv", "identifier\tnyu40id\n1\t2\n");
  settings.dataset.scannet_label_map = (dir / "bad.tsv").string();
  EXPECT_RGBDS_ERROR(OpenDataset(dir / "scans" / "scene0000_00", options),
                     "bad.tsv:1: the header row has no column 'id'");
}

TEST(ScanNetReader, MissingPoseAndBadPose) {
  TempDir dir;
  WriteScanNet(dir.path(), 3, false);
  std::filesystem::remove(dir / "pose/10.txt");
  EXPECT_RGBDS_ERROR(OpenDataset(dir.path()),
                     "missing pose file of frame 10: " + (dir / "pose/10.txt").string());
  WriteText(dir / "pose/10.txt", "1 0 0 0\n0 1 0 0\n0 0 3 0\n0 0 0 1\n");
  EXPECT_RGBDS_ERROR(OpenDataset(dir.path()), "10.txt: pose is not a rigid transform");
  std::filesystem::remove(dir / "intrinsic/intrinsic_depth.txt");
  WriteText(dir / "pose/10.txt", MatrixBlock(TestPose(1)));
  EXPECT_RGBDS_ERROR(OpenDataset(dir.path()), "intrinsic_depth.txt does not exist");
}

}  // namespace
}  // namespace rgbds
