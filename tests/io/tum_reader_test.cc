#include <gtest/gtest.h>

#include "dataset_writers.h"
#include "io_test_support.h"
#include "rgbds/io/dataset.h"

namespace rgbds {
namespace {

using namespace rgbds::test;

Settings TumTestSettings() {
  return SettingsWithCamera(PinholeCamera(kWidth, kHeight, 25, 26, 15, 11), 5000.0);
}

TEST(TumReader, AssociatesListsAndGroundTruth) {
  TempDir dir;
  WriteTum(dir.path(), 4);
  const Settings settings = TumTestSettings();
  DatasetOpenOptions options;
  options.settings = &settings;
  const auto dataset = OpenDataset(dir.path(), options);
  EXPECT_EQ(dataset->layout(), DatasetLayout::kTum);
  ASSERT_EQ(dataset->size(), 4u);
  EXPECT_EQ(dataset->camera().fx(), 25.0);
  for (int i = 0; i < 4; ++i) {
    // Timestamps come from rgb.txt (6 decimals).
    EXPECT_NEAR(dataset->timestamp(i), TumRgbTime(i), 5e-7);
    ASSERT_TRUE(dataset->ground_truth(i).has_value());
    ExpectPoseNear(*dataset->ground_truth(i), TestPose(i), 1e-9);
  }
  const FrameData frame = dataset->Load(3);
  EXPECT_EQ(frame.rgb.at<cv::Vec3b>(2, 3), TestColour(3, 2, 3));
  EXPECT_EQ(frame.depth.at<float>(2, 3), static_cast<float>(TestDepthValue(3, 2, 3) / 5000.0));
}

TEST(TumReader, ReferenceTrajectoryIsEveryGroundTruthPose) {
  TempDir dir;
  WriteTum(dir.path(), 4);  // two ground-truth poses per frame: +2 ms and +15 ms
  const Settings settings = TumTestSettings();
  DatasetOpenOptions options;
  options.settings = &settings;
  const auto dataset = OpenDataset(dir.path(), options);
  const Trajectory reference = dataset->ReferenceTrajectory();
  ASSERT_EQ(reference.size(), 8u);
  for (int i = 0; i < 4; ++i) {
    // groundtruth.txt stores 6 decimals.
    EXPECT_NEAR(reference[2 * i].timestamp, TumRgbTime(i) + 0.002, 5e-7);
    ExpectPoseNear(reference[2 * i].T_world_cam, TestPose(i), 1e-9);
    EXPECT_NEAR(reference[2 * i + 1].timestamp, TumRgbTime(i) + 0.015, 5e-7);
    ExpectPoseNear(reference[2 * i + 1].T_world_cam, TestPose(i + 100), 1e-9);
    // The per-frame ground truth stays the nearest pose.
    ExpectPoseNear(*dataset->ground_truth(i), TestPose(i), 1e-9);
  }
  // Frames dropped for lack of depth do not shrink the reference.
  WriteText(dir / "depth.txt", fmt::format("{0:.6f} depth/{0:.6f}.png\n", TumDepthTime(0)));
  const auto one_frame = OpenDataset(dir.path(), options);
  ASSERT_EQ(one_frame->size(), 1u);
  EXPECT_EQ(one_frame->ReferenceTrajectory().size(), 8u);

  std::filesystem::remove(dir / "groundtruth.txt");
  EXPECT_TRUE(OpenDataset(dir.path(), options)->ReferenceTrajectory().empty());
}

TEST(TumReader, DropsRgbWithoutDepthWithinTheLimit) {
  TempDir dir;
  WriteTum(dir.path(), 4);
  // The depth of frame 2 moves to 15 ms after its rgb.
  std::string depth_list;
  for (int i = 0; i < 4; ++i) {
    const double t = i == 2 ? TumRgbTime(2) + 0.015 : TumDepthTime(i);
    depth_list += fmt::format("{:.6f} depth/{:.6f}.png\n", t, TumDepthTime(i));
  }
  WriteText(dir / "depth.txt", depth_list);
  const Settings settings = TumTestSettings();
  DatasetOpenOptions options;
  options.settings = &settings;
  EXPECT_EQ(OpenDataset(dir.path(), options)->size(), 4u);  // 15 ms: within 20 ms

  Settings strict = settings;
  strict.dataset.max_time_difference = 0.01;
  options.settings = &strict;
  const auto dataset = OpenDataset(dir.path(), options);
  ASSERT_EQ(dataset->size(), 3u);
  EXPECT_NEAR(dataset->timestamp(2), TumRgbTime(3), 5e-7);
  EXPECT_EQ(dataset->Load(2).rgb.at<cv::Vec3b>(0, 0), TestColour(0, 0, 3));
}

TEST(TumReader, GroundTruthBeyondTheLimitIsAbsent) {
  TempDir dir;
  WriteTum(dir.path(), 3);
  WriteText(dir / "groundtruth.txt", TumQuaternionLine(TumRgbTime(0) + 0.001, TestPose(0)) +
                                         TumQuaternionLine(TumRgbTime(2) + 0.05, TestPose(2)));
  const Settings settings = TumTestSettings();
  DatasetOpenOptions options;
  options.settings = &settings;
  const auto dataset = OpenDataset(dir.path(), options);
  ASSERT_EQ(dataset->size(), 3u);
  EXPECT_TRUE(dataset->ground_truth(0).has_value());
  EXPECT_FALSE(dataset->ground_truth(1).has_value());
  EXPECT_FALSE(dataset->ground_truth(2).has_value());
  std::filesystem::remove(dir / "groundtruth.txt");
  EXPECT_FALSE(OpenDataset(dir.path(), options)->ground_truth(0).has_value());
}

TEST(TumReader, AssociationFileWins) {
  TempDir dir;
  WriteTum(dir.path(), 3);
  // Pairs rgb 0 with depth 1 on purpose: the file is used as given.
  WriteText(dir / "associations.txt",
            fmt::format("{0:.6f} rgb/{0:.6f}.png {1:.6f} depth/{1:.6f}.png\n"
                        "{2:.6f} rgb/{2:.6f}.png {3:.6f} depth/{3:.6f}.png\n",
                        TumRgbTime(0), TumDepthTime(1), TumRgbTime(2), TumDepthTime(2)));
  const Settings settings = TumTestSettings();
  DatasetOpenOptions options;
  options.settings = &settings;
  const auto dataset = OpenDataset(dir.path(), options);
  ASSERT_EQ(dataset->size(), 2u);
  EXPECT_EQ(dataset->Load(0).depth.at<float>(1, 1),
            static_cast<float>(TestDepthValue(1, 1, 1) / 5000.0));

  Settings named = settings;
  named.dataset.association_file = "my_assoc.txt";
  options.settings = &named;
  EXPECT_RGBDS_ERROR(OpenDataset(dir.path(), options), "my_assoc.txt (Dataset.associationFile)");
  WriteText(dir / "my_assoc.txt",
            fmt::format("{0:.6f} rgb/{0:.6f}.png {1:.6f}\n", TumRgbTime(0), TumDepthTime(0)));
  EXPECT_RGBDS_ERROR(OpenDataset(dir.path(), options), "my_assoc.txt:1: found 3 fields");
}

TEST(TumReader, UnsortedOrDuplicatedTimestamps) {
  TempDir dir;
  WriteTum(dir.path(), 3);
  const Settings settings = TumTestSettings();
  DatasetOpenOptions options;
  options.settings = &settings;
  const std::string rgb0 = fmt::format("{0:.6f} rgb/{0:.6f}.png\n", TumRgbTime(0));
  const std::string rgb1 = fmt::format("{0:.6f} rgb/{0:.6f}.png\n", TumRgbTime(1));
  WriteText(dir / "rgb.txt", "# header\n" + rgb1 + rgb0);
  EXPECT_RGBDS_ERROR(OpenDataset(dir.path(), options),
                     "rgb.txt:3: timestamp 100.000000 is before the one at line 2");
  WriteText(dir / "rgb.txt", rgb0 + rgb0);
  EXPECT_RGBDS_ERROR(OpenDataset(dir.path(), options), "rgb.txt:2: timestamp 100.000000 is equal");
  WriteText(dir / "rgb.txt", rgb0 + rgb1);
  WriteText(dir / "groundtruth.txt",
            TumQuaternionLine(5.0, TestPose(0)) + TumQuaternionLine(4.0, TestPose(0)));
  EXPECT_RGBDS_ERROR(OpenDataset(dir.path(), options), "groundtruth.txt:2: timestamp 4.000000");
}

TEST(TumReader, MalformedListsAndMissingFiles) {
  TempDir dir;
  WriteTum(dir.path(), 2);
  const Settings settings = TumTestSettings();
  DatasetOpenOptions options;
  options.settings = &settings;
  WriteText(dir / "depth.txt", "100.005 depth/100.005000.png extra\n");
  EXPECT_RGBDS_ERROR(OpenDataset(dir.path(), options), "depth.txt:1: found 3 fields, expected 2");
  WriteText(dir / "depth.txt", "abc depth/100.005000.png\n");
  EXPECT_RGBDS_ERROR(OpenDataset(dir.path(), options), "depth.txt:1: 'abc' is not a number");
  WriteText(dir / "depth.txt", "100.005 depth/nothing.png\n");
  EXPECT_RGBDS_ERROR(OpenDataset(dir.path(), options),
                     "depth.txt:1: listed file " + (dir / "depth/nothing.png").string());
  WriteText(dir / "depth.txt", "200.0 depth/100.005000.png\n");
  EXPECT_RGBDS_ERROR(OpenDataset(dir.path(), options), "no rgb.txt entry has a depth.txt entry");
  std::filesystem::remove(dir / "depth.txt");
  EXPECT_RGBDS_ERROR(OpenDataset(dir.path(), {DatasetLayout::kTum, &settings}),
                     "depth.txt does not exist");
}

TEST(TumReader, PublishedIntrinsicsFromFolderName) {
  TempDir dir;
  const std::filesystem::path root = dir / "rgbd_dataset_freiburg2_desk";
  WriteText(root / "rgb.txt", "1.0 rgb/1.png\n");
  WriteText(root / "depth.txt", "1.0 depth/1.png\n");
  WriteRgbPattern(root / "rgb/1.png", 640, 480, 0);
  WriteDepthPattern(root / "depth/1.png", 640, 480, 0);
  const auto dataset = OpenDataset(root);
  EXPECT_EQ(dataset->camera().fx(), 520.9);
  EXPECT_EQ(dataset->camera().cy(), 249.7);
  EXPECT_EQ(dataset->camera().distortion().k1, 0.2312);
  EXPECT_FALSE(dataset->ground_truth(0).has_value());

  const std::filesystem::path unnamed = dir / "my_sequence";
  std::filesystem::rename(root, unnamed);
  EXPECT_RGBDS_ERROR(OpenDataset(unnamed), "cannot tell which TUM camera recorded");
  const std::filesystem::path fr3 = dir / "tum_fr3_office";
  std::filesystem::rename(unnamed, fr3);
  EXPECT_EQ(OpenDataset(fr3)->camera().fx(), 535.4);
  const std::filesystem::path fr10 = dir / "tum_fr10";
  std::filesystem::rename(fr3, fr10);
  EXPECT_RGBDS_ERROR(OpenDataset(fr10), "cannot tell which TUM camera recorded");
}

class TumSharedData : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = std::filesystem::path(RGBDS_SHARED_DATA) / "tum_fr1_rpy_250";
    if (!std::filesystem::is_directory(root_)) {
      GTEST_SKIP() << "shared data " << root_ << " is absent";
    }
  }
  std::filesystem::path root_;
};

TEST_F(TumSharedData, Fr1Rpy250) {
  const auto dataset = OpenDataset(root_);
  EXPECT_EQ(dataset->layout(), DatasetLayout::kTum);
  ASSERT_EQ(dataset->size(), 250u);
  EXPECT_DOUBLE_EQ(dataset->timestamp(0), 1305031229.528748);
  // fr1 intrinsics from the folder name.
  EXPECT_EQ(dataset->camera().fx(), 517.3);
  EXPECT_EQ(dataset->camera().cy(), 255.3);
  for (std::size_t i = 0; i < dataset->size(); ++i) {
    EXPECT_TRUE(dataset->ground_truth(i).has_value()) << i;
    if (i > 0) {
      EXPECT_GT(dataset->timestamp(i), dataset->timestamp(i - 1));
    }
  }
  const FrameData frame = dataset->Load(0);
  ASSERT_EQ(frame.depth.size(), cv::Size(640, 480));
  int valid = 0;
  double sum = 0.0;
  for (int y = 0; y < frame.depth.rows; ++y) {
    for (int x = 0; x < frame.depth.cols; ++x) {
      const float depth = frame.depth.at<float>(y, x);
      if (depth > 0.0f) {
        ++valid;
        sum += depth;
        EXPECT_LT(depth, 10.0f);
      }
    }
  }
  EXPECT_GT(valid, 640 * 480 / 2);
  EXPECT_GT(sum / valid, 0.5);  // a desk scene at 0.5 .. 5 m
  EXPECT_LT(sum / valid, 5.0);

  // The same sequence through nearest-timestamp association of rgb.txt and depth.txt.
  TempDir dir;
  const std::filesystem::path copy = dir / "tum_fr1_rpy_lists";
  std::filesystem::create_directories(copy);
  for (const char* name : {"rgb.txt", "depth.txt", "groundtruth.txt"}) {
    std::filesystem::copy_file(root_ / name, copy / name);
  }
  std::filesystem::create_directory_symlink(root_ / "rgb", copy / "rgb");
  std::filesystem::create_directory_symlink(root_ / "depth", copy / "depth");
  const auto associated = OpenDataset(copy);
  EXPECT_EQ(associated->size(), 250u);
  EXPECT_DOUBLE_EQ(associated->timestamp(0), 1305031229.528748);
}

TEST_F(TumSharedData, Fr1Rpy250ReferenceIsTheWholeGroundTruthFile) {
  const auto dataset = OpenDataset(root_);
  // groundtruth.txt of fr1/rpy: 2742 motion-capture poses (3 comment lines), the first and last
  // as in the file.
  const Trajectory reference = dataset->ReferenceTrajectory();
  ASSERT_EQ(reference.size(), 2742u);
  EXPECT_DOUBLE_EQ(reference.front().timestamp, 1305031225.9334);
  EXPECT_NEAR(reference.front().T_world_cam.translation().x(), 1.3357, 1e-12);
  for (std::size_t k = 1; k < reference.size(); ++k) {
    ASSERT_GT(reference[k].timestamp, reference[k - 1].timestamp) << k;
  }
  EXPECT_EQ(GroundTruthTrajectory(*dataset).size(), 250u);
}

}  // namespace
}  // namespace rgbds
