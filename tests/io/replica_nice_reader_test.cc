#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "dataset_writers.h"
#include "io_test_support.h"
#include "rgbds/io/dataset.h"
#include "rgbds/io/trajectory_io.h"

namespace rgbds {
namespace {

using namespace rgbds::test;

TEST(ReplicaNiceReader, ReadsSceneWithCamParamsInParent) {
  TempDir dir;
  WriteReplicaNice(dir / "office9", 3, /*poses=*/10, dir.path());
  for (const std::filesystem::path& root : {dir.path(), dir / "office9"}) {
    SCOPED_TRACE(root.string());
    const auto dataset = OpenDataset(root);
    EXPECT_EQ(dataset->layout(), DatasetLayout::kReplicaNice);
    EXPECT_EQ(dataset->root().filename(), "office9");
    ASSERT_EQ(dataset->size(), 3u);  // frames = images present; extra poses are fine
    EXPECT_EQ(dataset->camera().fx(), 16.0);
    EXPECT_EQ(dataset->camera().fy(), 17.0);
    EXPECT_EQ(dataset->camera().cx(), 15.5);
    EXPECT_EQ(dataset->camera().cy(), 11.5);
    EXPECT_DOUBLE_EQ(dataset->timestamp(1), 1.0 / 30.0);
    ExpectPoseNear(*dataset->ground_truth(2), TestPose(2), 1e-12);
    const FrameData frame = dataset->Load(1);
    EXPECT_EQ(frame.rgb.at<cv::Vec3b>(4, 6), TestColour(6, 4, 1));
    EXPECT_EQ(frame.depth.at<float>(4, 6), static_cast<float>(TestDepthValue(6, 4, 1) / 6553.5));
    EXPECT_TRUE(frame.semantic_ids.empty());
    EXPECT_FALSE(dataset->has_semantics());
  }
}

TEST(ReplicaNiceReader, CamParamsInSceneFolder) {
  TempDir dir;
  WriteReplicaNice(dir.path(), 2, 2, dir.path());
  EXPECT_EQ(OpenDataset(dir.path())->size(), 2u);
}

TEST(ReplicaNiceReader, SettingsReplaceCamParams) {
  TempDir dir;
  WriteReplicaNice(dir.path(), 2, 2, dir / "unused");
  EXPECT_RGBDS_ERROR(OpenDataset(dir.path()), "cam_params.json");
  const Settings settings =
      SettingsWithCamera(PinholeCamera(kWidth, kHeight, 30, 30, 16, 12), 1000.0);
  DatasetOpenOptions options;
  options.settings = &settings;
  const auto dataset = OpenDataset(dir.path(), options);
  EXPECT_EQ(dataset->camera().fx(), 30.0);
  EXPECT_EQ(dataset->Load(0).depth.at<float>(2, 3),
            static_cast<float>(TestDepthValue(3, 2, 0) / 1000.0));
}

TEST(ReplicaNiceReader, ErrorsNameTheFile) {
  TempDir dir;
  WriteReplicaNice(dir.path(), 3, 2, dir.path());
  EXPECT_RGBDS_ERROR(OpenDataset(dir.path()), "traj.txt has 2 poses, expected at least 3");
  WriteText(dir / "cam_params.json", R"({"camera": {"w": 32, "h": 24, "fx": 16.0}})");
  EXPECT_RGBDS_ERROR(OpenDataset(dir.path()), "cam_params.json: key 'camera.fy' is missing");
  WriteText(dir / "cam_params.json", R"({"camera": {"w": 32,)");
  EXPECT_RGBDS_ERROR(OpenDataset(dir.path()), "cam_params.json: invalid JSON");
}

TEST(ReplicaNiceReader, SeveralScenesAreAmbiguous) {
  TempDir dir;
  WriteReplicaNice(dir / "room0", 1, 1, dir.path());
  WriteReplicaNice(dir / "room1", 1, 1, dir.path());
  EXPECT_RGBDS_ERROR(OpenDataset(dir.path(), {DatasetLayout::kReplicaNice, nullptr}),
                     "holds 2 NICE-SLAM Replica scenes (room0, room1)");
  EXPECT_EQ(OpenDataset(dir / "room1")->size(), 1u);
}

class ReplicaSharedData : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = std::filesystem::path(RGBDS_SHARED_DATA) / "replica_office0_4frames";
    if (!std::filesystem::is_directory(root_)) {
      GTEST_SKIP() << "shared data " << root_ << " is absent";
    }
  }
  std::filesystem::path root_;
};

TEST_F(ReplicaSharedData, OpensTopFolderAndScene) {
  for (const std::filesystem::path& root : {root_, root_ / "office0"}) {
    SCOPED_TRACE(root.string());
    const auto dataset = OpenDataset(root);
    EXPECT_EQ(dataset->layout(), DatasetLayout::kReplicaNice);
    ASSERT_EQ(dataset->size(), 4u);
    EXPECT_EQ(dataset->camera().width(), 1200);
    EXPECT_EQ(dataset->camera().height(), 680);
    EXPECT_EQ(dataset->camera().fx(), 600.0);
    EXPECT_EQ(dataset->camera().cy(), 339.5);

    // Ground truth of frame 0 = the first line of traj.txt.
    std::ifstream stream(root_ / "office0" / "traj.txt");
    std::string first_line;
    std::getline(stream, first_line);
    std::istringstream fields(first_line);
    Eigen::Matrix4d expected;
    for (int i = 0; i < 16; ++i) fields >> expected(i / 4, i % 4);
    ASSERT_TRUE(dataset->ground_truth(0).has_value());
    EXPECT_LT(MaxAbsDifference(dataset->ground_truth(0)->matrix(), expected), 1e-12);

    const FrameData frame = dataset->Load(3);
    EXPECT_EQ(frame.rgb.size(), cv::Size(1200, 680));
    EXPECT_EQ(frame.depth.size(), cv::Size(1200, 680));
    // Depth factor 6553.5: every value is a multiple of 1/6553.5 m, and an office is 0..10 m.
    double min_depth = 0.0, max_depth = 0.0;
    cv::minMaxLoc(frame.depth, &min_depth, &max_depth);
    EXPECT_GE(min_depth, 0.0);
    EXPECT_LE(max_depth, 10.0);
    EXPECT_GT(max_depth, 1.0);
    const float sample = frame.depth.at<float>(340, 600);
    EXPECT_NEAR(sample * 6553.5, std::round(sample * 6553.5), 1e-2);
  }
}

}  // namespace
}  // namespace rgbds
